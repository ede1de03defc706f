/* smw.c - solves with the factorization of factor.c: the low-rank columns
 * (the model's terms and the active lifts) by Sherman-Morrison-Woodbury,
 * the capacitance matrix whose inertia completes factor.c's count, the
 * deflation of A's near-null space, and residual refinement against the
 * exact operator.
 *
 * Low-rank terms, H + shift I = A + U C U^T, C = diag(c) > 0. With
 * W = A^-1 U and S = C^-1 + U^T W (r x r, Bunch-Kaufman dsytrf):
 *   (A + U C U^T)^-1 b = y - W S^-1 U^T y,  y = A^-1 b          (SMW)
 *   neg(A + U C U^T) = neg(A) + pos(S) - r                      (Haynsworth)
 * the second from the two Schur complements of [[A, U], [U^T, -C^-1]]. The
 * full matrix is singular exactly when S is (given A nonsingular). The
 * inertia of S is read off the 1x1 and 2x2 blocks of its dsytrf factor.
 * With lifts in place (factor.c) A is the lifted B, U has the lifts' unit
 * vectors as extra columns and C their coefficients -k < 0: the same
 * formulas, S indefinite in general, hence Bunch-Kaufman.
 *
 * Near-singular A. A gauge term exists to lift a zero mode of the sparse
 * part, so A is often singular to round-off along U: y and W z are then of
 * size 1/lambda_min(A) and cancel (plain SMW lost 2 of 16 digits per
 * refinement step in the test). When ||A||_1 |A^-1 u| / |u| > 1e6 and no
 * roll lift is in place (with one, a large B^-1 u comes from H's own soft
 * modes, which B shares: y and x are alike and nothing cancels), the
 * near-null directions Vn of A are taken from W (QR + SVD, one inverse
 * iteration), A is replaced by At = A + Vn (mu I - Lambda) Vn^T, whose
 * inverse P A^-1 P + Vn Vn^T / mu (P = I - Vn Vn^T) is well conditioned,
 * and SMW runs on At with the extra columns Vn and coefficients
 * -(mu - Lambda): the same matrix, no cancellation. The inertia still comes
 * from A and the original S, where the huge entries only carry signs. A
 * residual check against the exact operator, with iterative refinement,
 * backs this up whenever cancellation is detected (solve_free).
 *
 * Failure modes. A singular S: no solve (factor.c marks the factorization
 * unusable); a solve without a usable factorization (none, a failed or
 * indefinite LL^T, a zero pivot, a singular S): TP_ERR_NUMERIC. Non-finite
 * capacitance entries, right-hand side or solution entries: TP_ERR_NUMERIC.
 * LAPACK failures (dsytrf arguments, dsytrs, QR, SVD, dsyev): TP_ERR_INTERNAL;
 * CHOLMOD's solve: TP_ERR_NOMEM or TP_ERR_INTERNAL with its status; out of
 * memory: TP_ERR_NOMEM. A deflated S that round-off made singular is not an
 * error: plain SMW is used instead.
 *
 * Counters. "hess.solve" (calls), "hess.smw_deflate" (factorizations whose
 * SMW data were deflated), "hess.refine" (refinement steps); timer
 * "linalg.solve".
 */
#include "linalg/hess_impl.h"

#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------------------ */
/* setup: capacitance, deflation                                            */
/* ------------------------------------------------------------------------ */

static double norm2(const double *x, int n)
{
    double s = 0;
    for (int k = 0; k < n; k++) s += x[k] * x[k];
    return sqrt(s);
}

/* Wraps a caller's array as a CHOLMOD dense matrix (no copy). */
static cholmod_dense dense_view(double *x, int nrow, int ncol)
{
    cholmod_dense B;
    memset(&B, 0, sizeof B);
    B.nrow = (size_t)nrow;
    B.ncol = (size_t)ncol;
    B.nzmax = (size_t)nrow * (size_t)ncol;
    B.d = (size_t)nrow;
    B.x = x;
    B.xtype = CHOLMOD_REAL;
    B.dtype = CHOLMOD_DOUBLE;
    return B;
}

static int chol_solve(tp_hess *H, double *b, int ncol, double *x, cholmod_dense **X,
                      cholmod_dense **Y, cholmod_dense **E)
{
    if (H->mode == TP_FACTOR_LDLT) return tph_ldl_solve(H, b, ncol, x);
    cholmod_dense B = dense_view(b, H->n, ncol);
    if (!cholmod_l_solve2(CHOLMOD_A, H->L, &B, NULL, X, NULL, Y, E, &H->cc)) {
        int code = H->cc.status == CHOLMOD_OUT_OF_MEMORY ? TP_ERR_NOMEM : TP_ERR_INTERNAL;
        tp_error_set(code, "hess: cholmod_solve2 failed (status %d)", H->cc.status);
        return code;
    }
    memcpy(x, (*X)->x, (size_t)H->n * ncol * sizeof *x);
    return TP_OK;
}

/* Sylvester's inertia of the dsytrf factor (lower, LAPACK 1-based ipiv). */
static void sytrf_inertia(const double *F, const int *ipiv, int r, int *pos, int *neg, int *zero)
{
    *pos = *neg = *zero = 0;
    for (int k = 0; k < r; k++) {
        if (ipiv[k] > 0) {
            double d = F[k + r * k];
            *pos += d > 0;
            *neg += d < 0;
            *zero += d == 0;
            continue;
        }
        double a = F[k + r * k], b = F[k + 1 + r * k], e = F[k + 1 + r * (k + 1)];
        double det = a * e - b * b, tr = a + e;
        if (det < 0) { (*pos)++; (*neg)++; }
        else if (det > 0) { *pos += 2 * (tr > 0); *neg += 2 * (tr < 0); }
        else { (*zero)++; *pos += tr > 0; *neg += tr < 0; *zero += tr == 0; }
        k++;
    }
}

/* y = A x on the free coordinates, A as last filled (shift included). */
static void sparse_matvec(const tp_hess *H, const double *x, double *y)
{
    int n = H->n;
    const SuiteSparse_long *Ap = H->A->p, *Ai = H->A->i;
    const double *Ax = H->A->x;
    memset(y, 0, (size_t)n * sizeof *y);
    for (int c = 0; c < n; c++) {
        double s = 0;
        for (SuiteSparse_long p = Ap[c]; p < Ap[c + 1] - 1; p++) {
            s += Ax[p] * x[Ai[p]];
            y[Ai[p]] += Ax[p] * x[c];
        }
        y[c] += s + Ax[Ap[c + 1] - 1] * x[c];
    }
}

/* x <- x - V (V^T x), V orthonormal n x s. */
static void project_out(const double *V, int s, int n, double *x)
{
    for (int q = 0; q < s; q++) {
        const double *v = V + (size_t)n * q;
        double d = 0;
        for (int k = 0; k < n; k++) d += v[k] * x[k];
        for (int k = 0; k < n; k++) x[k] -= d * v[k];
    }
}

/* y = At^-1 b, where At = A + Vn (mu I - Lambda) Vn^T equals A with its
 * near-null invariant subspace Vn (A Vn = Vn Lambda) moved to mu:
 *   At^-1 b = P A^-1 P b + Vn Vn^T b / mu,  P = I - Vn Vn^T.
 * The solve amplifies only the round-off left along Vn by P, and the second
 * P removes it. With nothing deflated this is A^-1 b. b is preserved. */
static int atilde_solve(tp_hess *H, const double *b, double *y)
{
    int n = H->n, ns = H->ns;
    const double *Vn = H->Uf + (size_t)n * H->r0;
    memcpy(H->tf, b, (size_t)n * sizeof *b);
    if (ns == 0) return chol_solve(H, H->tf, 1, y, &H->X1, &H->Y1, &H->E1);
    project_out(Vn, ns, n, H->tf);
    int rc = chol_solve(H, H->tf, 1, y, &H->X1, &H->Y1, &H->E1);
    if (rc) return rc;
    project_out(Vn, ns, n, y);
    for (int q = 0; q < ns; q++) {
        const double *v = Vn + (size_t)n * q;
        double d = 0;
        for (int k = 0; k < n; k++) d += v[k] * b[k];
        d /= H->mu;
        for (int k = 0; k < n; k++) y[k] += d * v[k];
    }
    return TP_OK;
}

/* S = diag(1/cf) + U^T W over the r SMW columns, then dsytrf. */
static int capacitance(tp_hess *H, int r)
{
    int n = H->n;
    for (int a = 0; a < r; a++)
        for (int b = 0; b <= a; b++) {
            const double *ua = H->Uf + (size_t)n * a, *ub = H->Uf + (size_t)n * b;
            const double *wa = H->W + (size_t)n * a, *wb = H->W + (size_t)n * b;
            double s1 = 0, s2 = 0;
            for (int k = 0; k < n; k++) { s1 += ua[k] * wb[k]; s2 += ub[k] * wa[k]; }
            double s = 0.5 * (s1 + s2) + (a == b ? 1.0 / H->cf[a] : 0.0);
            if (!isfinite(s)) {
                tp_error_set(TP_ERR_NUMERIC, "hess: SMW capacitance S(%d, %d) = %g", a, b, s);
                return TP_ERR_NUMERIC;
            }
            H->S[a + r * b] = H->S[b + r * a] = s;
        }
    int info = LAPACKE_dsytrf(LAPACK_COL_MAJOR, 'L', r, H->S, r, H->ipiv);
    if (info < 0) {
        tp_error_set(TP_ERR_INTERNAL, "hess: dsytrf argument %d invalid", -info);
        return TP_ERR_INTERNAL;
    }
    return TP_OK;
}

/* Orthonormalises the n x s matrix Q in place (Householder QR); R, if not
 * NULL, receives the s x s triangle. */
static int orthonormalise(double *Q, int n, int s, double *R, double *tau)
{
    int info = LAPACKE_dgeqrf(LAPACK_COL_MAJOR, n, s, Q, n, tau);
    if (!info && R)
        for (int j = 0; j < s; j++)
            for (int i = 0; i < s; i++) R[i + s * j] = i <= j ? Q[i + (size_t)n * j] : 0.0;
    if (!info) info = LAPACKE_dorgqr(LAPACK_COL_MAJOR, n, s, s, Q, n, tau);
    if (info) {
        tp_error_set(TP_ERR_INTERNAL, "hess: QR of the SMW columns failed (info %d)", info);
        return TP_ERR_INTERNAL;
    }
    return TP_OK;
}

#define TP_NEAR_NULL 1e6 /* amplification ||A|| |A^-1 u| / |u| that triggers deflation */

/* A is nearly singular along U: W = A^-1 U is dominated by A's near-null
 * vectors, and SMW would cancel huge terms. The dominant directions of the
 * scaled W (QR, then SVD of R), sharpened by one inverse iteration, give
 * Vn; Lambda = Vn^T A Vn is diagonalised, and the SMW is redone exactly on
 *   A + U C U^T = At + [U Vn] diag(C, -(mu - theta)) [U Vn]^T
 * with the well-conditioned At of atilde_solve (mu = ||A||_1). */
static int deflate_work(tp_hess *H, double *R, double *X, double *sig, double *tau,
                        double *sup, double *L, double *theta);

static int deflate(tp_hess *H)
{
    int r0 = H->r0;
    size_t r2 = (size_t)r0 * r0;
    double *w = tp_malloc((3 * r2 + 5 * (size_t)r0) * sizeof *w);
    if (!w) return TP_ERR_NOMEM;
    int rc = deflate_work(H, w, w + r2, w + 2 * r2, w + 2 * r2 + r0, w + 2 * r2 + 2 * r0,
                          w + 2 * r2 + 3 * r0, w + 3 * r2 + 3 * r0);
    free(w);
    return rc;
}

static int deflate_work(tp_hess *H, double *R, double *X, double *sig, double *tau,
                        double *sup, double *L, double *theta)
{
    int n = H->n, r0 = H->r0;
    double *Q = H->Qw;
    for (int q = 0; q < r0; q++) {
        const double *u = H->Uf + (size_t)n * q, *w = H->W + (size_t)n * q;
        double un = norm2(u, n), sc = un > 0 ? H->anorm1 / un : 0;
        for (int k = 0; k < n; k++) Q[(size_t)n * q + k] = w[k] * sc;
    }
    int rc = orthonormalise(Q, n, r0, R, tau);
    if (rc) return rc;
    int info = LAPACKE_dgesvd(LAPACK_COL_MAJOR, 'A', 'N', r0, r0, R, r0, sig, X, r0, NULL, 1, sup);
    if (info) {
        tp_error_set(TP_ERR_INTERNAL, "hess: SVD of the SMW columns failed (info %d)", info);
        return TP_ERR_INTERNAL;
    }
    int s = 0;
    while (s < r0 && sig[s] > TP_NEAR_NULL) s++;
    if (s == 0) return TP_OK;

    double *Vn = H->Uf + (size_t)n * r0, *T = H->W + (size_t)n * r0;
    for (int j = 0; j < s; j++)
        for (int k = 0; k < n; k++) {
            double v = 0;
            for (int q = 0; q < r0; q++) v += Q[(size_t)n * q + k] * X[q + r0 * j];
            T[(size_t)n * j + k] = v;
        }
    rc = chol_solve(H, T, s, Vn, &H->Xr, &H->Yr, &H->Er);
    if (!rc) rc = orthonormalise(Vn, n, s, NULL, tau);
    if (rc) return rc;
    for (int j = 0; j < s; j++) {
        sparse_matvec(H, Vn + (size_t)n * j, H->tf);
        for (int i = 0; i <= j; i++) {
            double d = 0;
            for (int k = 0; k < n; k++) d += Vn[(size_t)n * i + k] * H->tf[k];
            L[i + s * j] = L[j + s * i] = d;
        }
    }
    info = LAPACKE_dsyev(LAPACK_COL_MAJOR, 'V', 'U', s, L, s, theta);
    if (info) {
        tp_error_set(TP_ERR_INTERNAL, "hess: eigen-decomposition of Vn^T A Vn failed (info %d)",
                     info);
        return TP_ERR_INTERNAL;
    }
    double mu = H->anorm1;
    for (int j = 0; j < s; j++)
        if (!(fabs(theta[j]) < 0.5 * mu)) return TP_OK; /* not near-null after all */
    for (int j = 0; j < s; j++) /* Vn <- Vn X: Lambda diagonal */
        for (int k = 0; k < n; k++) {
            double v = 0;
            for (int i = 0; i < s; i++) v += Vn[(size_t)n * i + k] * L[i + s * j];
            T[(size_t)n * j + k] = v;
        }
    memcpy(Vn, T, (size_t)n * s * sizeof *Vn);

    H->ns = s;
    H->mu = mu;
    H->r = r0 + s;
    for (int j = 0; j < s; j++) H->cf[r0 + j] = -(mu - theta[j]);
    for (int q = 0; q < r0 && !rc; q++)
        rc = atilde_solve(H, H->Uf + (size_t)n * q, H->W + (size_t)n * q);
    if (rc) return rc;
    for (int j = 0; j < s; j++)
        for (int k = 0; k < n; k++) H->W[(size_t)n * (r0 + j) + k] = Vn[(size_t)n * j + k] / mu;
    tp_count("hess.smw_deflate", 1);
    return capacitance(H, H->r);
}

/* Room for q SMW columns (q / 2 of them before deflation). The arrays are
 * work space, refilled by every tph_smw_setup: nothing to copy. */
static int ensure_cap(tp_hess *H, int q)
{
    if (q <= H->cap) return TP_OK;
    size_t n = (size_t)H->n, c = (size_t)q, h = (c + 1) / 2;
    double *Uf = tp_calloc(n * c, sizeof *Uf), *W = tp_calloc(n * c, sizeof *W);
    double *Qw = tp_calloc(n * h, sizeof *Qw), *S = tp_calloc(c * c, sizeof *S);
    double *z = tp_calloc(c, sizeof *z), *cf = tp_calloc(c, sizeof *cf);
    int *ipiv = tp_calloc(c, sizeof *ipiv);
    if (!Uf || !W || !Qw || !S || !z || !cf || !ipiv) {
        free(Uf); free(W); free(Qw); free(S); free(z); free(cf); free(ipiv);
        return TP_ERR_NOMEM;
    }
    free(H->Uf); free(H->W); free(H->Qw); free(H->S); free(H->z); free(H->cf); free(H->ipiv);
    H->Uf = Uf; H->W = W; H->Qw = Qw; H->S = S; H->z = z; H->cf = cf; H->ipiv = ipiv;
    H->cap = q;
    return TP_OK;
}

/* W = A^-1 U, S = C^-1 + U^T W: the inertia of S (for Haynsworth), then the
 * SMW data, deflated when A is nearly singular along U. */
int tph_smw_setup(tp_hess *H, int *posS, int *zeroS)
{
    int n = H->n, r = H->rank + H->nlift_act, n3 = 3 * H->nv;
    int rc = ensure_cap(H, 2 * r);
    if (rc) return rc;
    H->r0 = H->r = r;
    H->ns = 0;
    for (int q = 0; q < H->rank; q++) {
        const double *u = H->u + (size_t)n3 * q;
        double *uf = H->Uf + (size_t)n * q;
        for (int v = 0, k = 0; v < H->nv; v++) {
            if (v == H->fv) continue;
            uf[k++] = u[3 * v];
            uf[k++] = u[3 * v + 1];
            uf[k++] = u[3 * v + 2];
        }
        H->cf[q] = H->c[q];
    }
    for (int l = 0; l < H->nlift_act; l++) { /* V = [U W_K], D = diag(C, -k) */
        const tph_lift *L = &H->act[l];
        double *e = H->Uf + (size_t)n * (H->rank + l);
        memset(e, 0, (size_t)n * sizeof *e);
        for (int a = 0; a < 3; a++) e[L->base + a] = L->w[a];
        H->cf[H->rank + l] = -L->k;
    }
    rc = chol_solve(H, H->Uf, r, H->W, &H->Xr, &H->Yr, &H->Er);
    if (!rc) rc = capacitance(H, r);
    if (rc) return rc;
    int negS;
    sytrf_inertia(H->S, H->ipiv, r, posS, &negS, zeroS);
    if (*zeroS) return TP_OK;
    double gmax = 0;
    for (int q = 0; q < r; q++) {
        double un = norm2(H->Uf + (size_t)n * q, n);
        if (un > 0) gmax = fmax(gmax, norm2(H->W + (size_t)n * q, n) * H->anorm1 / un);
    }
    /* With the roll lifted, a large A^-1 u comes from H's own soft modes,
     * which B shares with H: y and x = H^-1 b are alike, nothing cancels, and
     * deflating them would only send every solve through refinement (the
     * growth check in solve_free stays the safeguard). */
    if (gmax > TP_NEAR_NULL && !H->roll_act) {
        rc = deflate(H);
        int p2, n2, z2 = 0;
        if (!rc && H->ns > 0) sytrf_inertia(H->S, H->ipiv, H->r, &p2, &n2, &z2);
        if (!rc && z2) { /* round-off made the deflated S singular: plain SMW */
            H->r = r;
            H->ns = 0;
            rc = chol_solve(H, H->Uf, r, H->W, &H->Xr, &H->Yr, &H->Er);
            if (!rc) rc = capacitance(H, r);
        }
    }
    return rc;
}

/* ------------------------------------------------------------------------ */
/* solves                                                                   */
/* ------------------------------------------------------------------------ */

/* x = (A + U C U^T)^-1 b on the free coordinates by SMW (b is preserved).
 * *growth = ||y|| / ||x|| with y = At^-1 b measures the cancellation in
 * x = y - W z: about log10(growth) digits of x are lost to it. */
static int smw_apply(tp_hess *H, const double *b, double *x, double *growth)
{
    *growth = 1;
    int rc = atilde_solve(H, b, x);
    if (rc || H->r == 0) return rc;
    int n = H->n, r = H->r;
    double yn = norm2(x, n);
    for (int q = 0; q < r; q++) {
        const double *uq = H->Uf + (size_t)n * q;
        double s = 0;
        for (int k = 0; k < n; k++) s += uq[k] * x[k];
        H->z[q] = s;
    }
    int info = LAPACKE_dsytrs(LAPACK_COL_MAJOR, 'L', r, 1, H->S, r, H->ipiv, H->z, r);
    if (info != 0) {
        tp_error_set(TP_ERR_INTERNAL, "hess: dsytrs failed (info %d)", info);
        return TP_ERR_INTERNAL;
    }
    for (int q = 0; q < r; q++) {
        const double *wq = H->W + (size_t)n * q;
        double zq = H->z[q];
        for (int k = 0; k < n; k++) x[k] -= wq[k] * zq;
    }
    double xn = norm2(x, n);
    *growth = xn > 0 ? yn / xn : (yn > 0 ? INFINITY : 1);
    return TP_OK;
}

/* r = b - (A + U C U^T) x on the free coordinates (the exact operator, with
 * the low-rank terms of the factorization); returns ||r||. */
static double residual(const tp_hess *H, const double *b, const double *x, double *r)
{
    int n = H->n;
    sparse_matvec(H, x, r);
    for (int q = 0; q < H->r0; q++) { /* the low-rank terms and the lifts' -k */
        const double *uq = H->Uf + (size_t)n * q;
        double s = 0;
        for (int k = 0; k < n; k++) s += uq[k] * x[k];
        s *= H->cf[q];
        for (int k = 0; k < n; k++) r[k] += s * uq[k];
    }
    for (int k = 0; k < n; k++) r[k] = b[k] - r[k];
    return norm2(r, n);
}

/* Solve on the free coordinates, x != b. Without low-rank terms this is one
 * backward-stable CHOLMOD solve. With them, SMW is accurate while the
 * cancellation in y - W z is mild; a large growth ratio (O(n) to check), or
 * a deflated near-null space, triggers a residual check against the exact
 * operator (O(nnz(A))) and iterative refinement down to the backward error
 * a stable solve leaves, as long as each step halves the residual. */
static int solve_free(tp_hess *H, const double *b, double *x)
{
    double growth;
    int rc = smw_apply(H, b, x, &growth);
    if (rc) return rc;
    int n = H->n;
    if (H->r0 > 0 && (H->ns > 0 || growth > 1e3)) {
        double bn = norm2(b, n), rn = residual(H, b, x, H->rf);
        for (int it = 0; it < 4; it++) {
            if (!(rn > 16 * DBL_EPSILON * (H->hnorm1 * norm2(x, n) + bn))) break;
            tp_count("hess.refine", 1);
            rc = smw_apply(H, H->rf, H->df, &growth);
            if (rc) return rc;
            for (int k = 0; k < n; k++) H->pf[k] = x[k] + H->df[k];
            double rnew = residual(H, b, H->pf, H->df);
            if (!(rnew < rn)) break;
            memcpy(x, H->pf, (size_t)n * sizeof *x);
            memcpy(H->rf, H->df, (size_t)n * sizeof *x);
            if (!(rnew < 0.5 * rn)) break; /* stagnation */
            rn = rnew;
        }
    }
    for (int k = 0; k < n; k++)
        if (!isfinite(x[k])) {
            tp_error_set(TP_ERR_NUMERIC, "hess_solve: solution entry %d is %g", k, x[k]);
            return TP_ERR_NUMERIC;
        }
    return TP_OK;
}

int tp_hess_solve(tp_hess *H, const double *b, double *x)
{
    double t0 = tp_wtime();
    tp_count("hess.solve", 1);
    int rc = TP_OK;
    if (!H->usable || H->mode < 0) {
        tp_error_set(TP_ERR_NUMERIC, "hess_solve: no usable factorization (%s)",
                     H->mode < 0 ? "none"
                                 : "not positive definite in LL^T mode, or singular");
        rc = TP_ERR_NUMERIC;
    }
    for (int v = 0, k = 0; v < H->nv && !rc; v++) {
        if (v == H->fv) continue;
        for (int a = 0; a < 3; a++, k++) {
            H->bf[k] = b[3 * v + a];
            if (!isfinite(H->bf[k])) {
                tp_error_set(TP_ERR_NUMERIC, "hess_solve: right-hand side entry %d is %g",
                             3 * v + a, H->bf[k]);
                rc = TP_ERR_NUMERIC;
            }
        }
    }
    if (!rc) rc = solve_free(H, H->bf, H->xf);
    if (!rc)
        for (int v = 0, k = 0; v < H->nv; v++)
            for (int a = 0; a < 3; a++) x[3 * v + a] = (v == H->fv) ? 0.0 : H->xf[k++];
    tp_time_add("linalg.solve", tp_wtime() - t0);
    return rc;
}
