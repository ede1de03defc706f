/* eigs.c - the smallest eigenpairs of the Hessian by ARPACK's symmetric
 * Lanczos (dsaupd/dseupd) in shift-invert mode.
 *
 * Maths. On the free coordinates (n = 3 nv - 3), with Q an orthonormal basis
 * of the deflation space and P = I - Q Q^T, ARPACK iterates on
 *     OP = P (H - sigma I)^-1 P        (mode 3, bmat "I", which "LM"),
 * whose eigenvalues nu = 1/(lambda - sigma) of largest modulus belong to the
 * eigenvalues lambda of H nearest sigma; dseupd maps them back. For sigma
 * below the spectrum these are the smallest, so sigma is first lowered until
 * H - sigma I is positive definite (factor_below_spectrum). H includes its low-rank terms
 * (the solve applies them by SMW). The deflation space is the caller's
 * vectors plus the vectors of every low-rank term marked gauge (the mode a
 * gauge term lifts is not physics); dependent vectors are dropped. The
 * result is exact when that space is invariant under H (zero modes, gauge
 * modes); otherwise it is the spectrum of the Schur complement of H on it.
 * The start vector is P warm (warm start) or P times a fixed pseudo-random
 * vector, always in range(P) and always the same: repeated runs agree.
 *
 * Side effect. The solves use tp_hess_factor(H, -sigma, ...) on the
 * caller's H: it overwrites the caller's last factorization (of H - sigma I
 * with the lowered sigma, always definite). Refactor before solving again.
 *
 * Counters. "eigs.calls", "eigs.opx" (operator applications). The
 * factorization and the solves are counted and timed as such ("hess.factor",
 * "hess.solve", "linalg.factor", "linalg.solve"); the timer "linalg.eigs"
 * takes the remainder, so that phase timers add up to the wall time.
 *
 * Failure modes. Bad options: -TP_ERR_INPUT. H - sigma I indefinite down to
 * 1e30 |sigma|, or a failed solve: that error, negated. ARPACK info < 0:
 * -TP_ERR_NUMERIC with the code in the message. Not all k converged (max
 * iterations, or no shifts could be applied): the number converged is
 * returned and evals/evecs hold those. Non-finite results: -TP_ERR_NUMERIC.
 *
 * ARPACK keeps state in Fortran SAVE variables and is not thread-safe or
 * reentrant: one eigen-solve at a time per process.
 */
#include "linalg/linalg.h"

#include <arpack/arpack.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static double dot(const double *a, const double *b, int n)
{
    double s = 0;
    for (int k = 0; k < n; k++) s += a[k] * b[k];
    return s;
}

static void gather(const tp_hess *H, const double *full, double *f)
{
    int nv = tp_hess_n(H) / 3 + 1, fv = tp_hess_fixed_vertex(H);
    for (int v = 0, k = 0; v < nv; v++) {
        if (v == fv) continue;
        for (int a = 0; a < 3; a++) f[k++] = full[3 * v + a];
    }
}

static void scatter(const tp_hess *H, const double *f, double *full)
{
    int nv = tp_hess_n(H) / 3 + 1, fv = tp_hess_fixed_vertex(H);
    for (int v = 0, k = 0; v < nv; v++)
        for (int a = 0; a < 3; a++) full[3 * v + a] = (v == fv) ? 0.0 : f[k++];
}

/* x <- P x, classical Gram-Schmidt applied twice ("twice is enough"). */
static void project(const double *Q, int nq, int n, double *x)
{
    for (int pass = 0; pass < 2; pass++)
        for (int q = 0; q < nq; q++) {
            const double *e = Q + (size_t)n * q;
            double s = dot(e, x, n);
            for (int k = 0; k < n; k++) x[k] -= s * e[k];
        }
}

/* Appends x (free coordinates, overwritten) to the orthonormal basis Q
 * unless it is numerically in span(Q). Returns the new size. */
static int append_basis(double *Q, int nq, int n, double *x)
{
    double n0 = sqrt(dot(x, x, n));
    if (!(n0 > 0)) return nq;
    project(Q, nq, n, x);
    double n1 = sqrt(dot(x, x, n));
    if (!(n1 > 1e-10 * n0)) return nq;
    double *e = Q + (size_t)n * nq;
    for (int k = 0; k < n; k++) e[k] = x[k] / n1;
    return nq + 1;
}

typedef struct {
    tp_hess *H;
    const double *Q;
    int nq, n;
    double *full_in, *full_out;
} op_ctx;

/* y = P (H - sigma I)^-1 P x with the factorization already in H. */
static int apply_op(op_ctx *o, const double *x, double *y)
{
    memcpy(y, x, (size_t)o->n * sizeof *y);
    project(o->Q, o->nq, o->n, y);
    scatter(o->H, y, o->full_in);
    int rc = tp_hess_solve(o->H, o->full_in, o->full_out);
    if (rc) return rc;
    gather(o->H, o->full_out, y);
    project(o->Q, o->nq, o->n, y);
    return TP_OK;
}

/* Factors H - sigma I, first lowering sigma below the spectrum: ARPACK
 * returns the eigenvalues nearest sigma, which are the k smallest only when
 * no eigenvalue lies below sigma. With sigma a tiny negative shift and H
 * indefinite (an unstable branch, just past a bifurcation) the negative
 * eigenvalues, farther from sigma than the small positive ones, would be
 * missed. So while H - sigma I is not found positive definite sigma moves
 * down by decades (at most 30), each try one supernodal LL^T of the sparse
 * part with the roll lift (TP_FACTOR_LLT_ONLY, factor.c), quick return and
 * no LDL^T fallback. When that LL^T completes the inertia of H - sigma I is
 * exact; the roll lift keeps A's round-off roll mode from failing it, and
 * leaves no near-null direction for the solves to deflate and refine. A
 * failure is taken as "not definite" (an H with physical negative modes
 * below sigma): it costs a lower sigma and a few ARPACK iterations, never
 * the simplicial LDL^T (10x an LL^T) that the inertia would. Counted as
 * "eigs.sigma_lowered". */
static int factor_below_spectrum(tp_hess *H, double *sigma)
{
    const double s0 = *sigma;
    tp_factor_info fi;
    for (int j = 0; j <= 30; j++) {
        int rc = tp_hess_factor(H, -*sigma, TP_FACTOR_LLT_ONLY, &fi);
        if (rc) return rc;
        if (fi.posdef || fi.neg == 0) return TP_OK; /* neg 0: no eigenvalue below sigma (a singular S aside) */
        tp_count("eigs.sigma_lowered", 1);
        *sigma = *sigma < 0 ? 10 * *sigma : -(fabs(*sigma) + 1e-12);
    }
    tp_error_set(TP_ERR_NUMERIC, "eigs: H - sigma I stays indefinite from sigma = %g down to %g", s0, *sigma);
    return TP_ERR_NUMERIC;
}

static void sort_pairs(double *d, double *Z, int m, int n, double *tmp)
{
    for (int a = 1; a < m; a++)
        for (int b = a; b > 0 && d[b] < d[b - 1]; b--) {
            double t = d[b]; d[b] = d[b - 1]; d[b - 1] = t;
            if (Z) {
                double *zb = Z + (size_t)n * b, *za = Z + (size_t)n * (b - 1);
                memcpy(tmp, zb, (size_t)n * sizeof *tmp);
                memcpy(zb, za, (size_t)n * sizeof *tmp);
                memcpy(za, tmp, (size_t)n * sizeof *tmp);
            }
        }
}

typedef struct {
    double *Q, *resid, *V, *workd, *workl, *d, *Z, *full_in, *full_out, *tmp;
    int *select;
} eig_work;

static void work_free(eig_work *w)
{
    free(w->Q); free(w->resid); free(w->V); free(w->workd); free(w->workl); free(w->d);
    free(w->Z); free(w->full_in); free(w->full_out); free(w->tmp); free(w->select);
}

static int run(tp_hess *H, const tp_eig_opts *o, const double *defl, int ndefl,
               const double *warm, double *evals, double *evecs, eig_work *w)
{
    int n = tp_hess_n(H), n3 = n + 3, k = o->k;
    int ng = tp_hess_rank(H), nqmax = ndefl + ng;
    if (k < 1 || k >= n || ndefl < 0 || (ndefl > 0 && !defl) || !evals || !isfinite(o->sigma)) {
        tp_error_set(TP_ERR_INPUT, "eigs: bad arguments (k %d, n %d, ndefl %d, sigma %g)", k, n,
                     ndefl, o->sigma);
        return -TP_ERR_INPUT;
    }
    w->Q = tp_malloc((size_t)n * (nqmax ? nqmax : 1) * sizeof *w->Q);
    w->tmp = tp_malloc((size_t)n * sizeof *w->tmp);
    w->full_in = tp_malloc((size_t)n3 * sizeof *w->full_in);
    w->full_out = tp_malloc((size_t)n3 * sizeof *w->full_out);
    w->resid = tp_malloc((size_t)n * sizeof *w->resid);
    if (!w->Q || !w->tmp || !w->full_in || !w->full_out || !w->resid) return -TP_ERR_NOMEM;

    int nq = 0;
    for (int q = 0; q < ndefl; q++) {
        gather(H, defl + (size_t)n3 * q, w->tmp);
        nq = append_basis(w->Q, nq, n, w->tmp);
    }
    for (int q = 0; q < ng; q++) {
        int gauge;
        const double *u = tp_hess_lowrank(H, q, NULL, &gauge);
        if (!gauge) continue;
        gather(H, u, w->tmp);
        nq = append_basis(w->Q, nq, n, w->tmp);
    }
    int nfree = n - nq; /* dimension of range(P) */
    int ncv = o->ncv > 0 ? o->ncv : (2 * k + 1 > 20 ? 2 * k + 1 : 20);
    if (ncv > nfree) ncv = nfree;
    if (k >= ncv) {
        tp_error_set(TP_ERR_INPUT, "eigs: k = %d needs more than the %d dimensions left "
                     "after deflating %d vectors (ncv %d)", k, nfree, nq, ncv);
        return -TP_ERR_INPUT;
    }
    int lworkl = ncv * (ncv + 8);
    w->V = tp_malloc((size_t)n * ncv * sizeof *w->V);
    w->workd = tp_malloc((size_t)3 * n * sizeof *w->workd);
    w->workl = tp_malloc((size_t)lworkl * sizeof *w->workl);
    w->d = tp_malloc((size_t)ncv * sizeof *w->d);
    w->select = tp_calloc((size_t)ncv, sizeof *w->select);
    w->Z = evecs ? tp_malloc((size_t)n * k * sizeof *w->Z) : NULL;
    if (!w->V || !w->workd || !w->workl || !w->d || !w->select || (evecs && !w->Z))
        return -TP_ERR_NOMEM;

    /* the start vector, in range(P) so that the Krylov space stays there */
    double wn = 0;
    if (warm) {
        gather(H, warm, w->resid);
        double w0 = sqrt(dot(w->resid, w->resid, n));
        project(w->Q, nq, n, w->resid);
        wn = sqrt(dot(w->resid, w->resid, n));
        if (!(wn > 1e-10 * w0)) wn = 0; /* warm lies in the deflated space */
    }
    if (!(wn > 0)) {
        uint64_t s = 0x9e3779b97f4a7c15ull;
        for (int i = 0; i < n; i++) {
            s ^= s << 13; s ^= s >> 7; s ^= s << 17;
            w->resid[i] = (double)(s >> 11) / (double)(1ull << 52) - 1.0;
        }
        project(w->Q, nq, n, w->resid);
    }

    double sigma = o->sigma;
    int rc = factor_below_spectrum(H, &sigma);
    if (rc) return -rc;

    op_ctx op = { H, w->Q, nq, n, w->full_in, w->full_out };
    a_int iparam[11] = { 0 }, ipntr[14] = { 0 };
    iparam[0] = 1;
    iparam[2] = o->maxiter > 0 ? o->maxiter : 300;
    iparam[6] = 3;
    a_int ido = 0, info = 1;
    double tol = o->tol > 0 ? o->tol : 0.0;
    for (;;) {
        dsaupd_c(&ido, "I", n, "LM", k, tol, w->resid, ncv, w->V, n, iparam, ipntr, w->workd,
                 w->workl, lworkl, &info);
        if (ido == -1 || ido == 1) {
            tp_count("eigs.opx", 1);
            rc = apply_op(&op, w->workd + ipntr[0] - 1, w->workd + ipntr[1] - 1);
            if (rc) return -rc;
        } else if (ido == 2) { /* B x with B = I */
            memcpy(w->workd + ipntr[1] - 1, w->workd + ipntr[0] - 1, (size_t)n * sizeof(double));
        } else {
            break;
        }
    }
    if (info < 0) {
        tp_error_set(TP_ERR_NUMERIC, "eigs: ARPACK dsaupd failed, info = %d", (int)info);
        return -TP_ERR_NUMERIC;
    }
    int nconv = iparam[4];
    if (nconv > k) nconv = k;
    if (nconv <= 0) return 0;

    a_int ierr = 0;
    dseupd_c(evecs ? 1 : 0, "A", w->select, w->d, evecs ? w->Z : w->V, n, sigma, "I", n, "LM",
             k, tol, w->resid, ncv, w->V, n, iparam, ipntr, w->workd, w->workl, lworkl, &ierr);
    if (ierr < 0) {
        tp_error_set(TP_ERR_NUMERIC, "eigs: ARPACK dseupd failed, info = %d", (int)ierr);
        return -TP_ERR_NUMERIC;
    }
    sort_pairs(w->d, w->Z, nconv, n, w->tmp);
    for (int q = 0; q < nconv; q++) {
        if (!isfinite(w->d[q])) {
            tp_error_set(TP_ERR_NUMERIC, "eigs: eigenvalue %d is %g", q, w->d[q]);
            return -TP_ERR_NUMERIC;
        }
        evals[q] = w->d[q];
        if (!evecs) continue;
        double *z = w->Z + (size_t)n * q;
        /* unit length, and a sign fixed by the largest entry: reproducible */
        double zn = sqrt(dot(z, z, n)), big = 0;
        for (int i = 0; i < n; i++)
            if (fabs(z[i]) > fabs(big)) big = z[i];
        if (!(zn > 0) || !isfinite(zn)) {
            tp_error_set(TP_ERR_NUMERIC, "eigs: eigenvector %d has norm %g", q, zn);
            return -TP_ERR_NUMERIC;
        }
        double s = (big < 0 ? -1.0 : 1.0) / zn;
        for (int i = 0; i < n; i++) z[i] *= s;
        scatter(H, z, evecs + (size_t)n3 * q);
    }
    return nconv;
}

int tp_eigs_smallest(tp_hess *H, const tp_eig_opts *o, const double *defl, int ndefl,
                     const double *warm, double *evals, double *evecs)
{
    double t0 = tp_wtime();
    double inner0 = tp_timer_get("linalg.factor") + tp_timer_get("linalg.solve");
    tp_count("eigs.calls", 1);
    tp_count_declare("eigs.opx");
    eig_work w;
    memset(&w, 0, sizeof w);
    int rc;
    if (!H || !o) {
        tp_error_set(TP_ERR_INPUT, "eigs: NULL Hessian or options");
        rc = -TP_ERR_INPUT;
    } else {
        rc = run(H, o, defl, ndefl, warm, evals, evecs, &w);
    }
    work_free(&w);
    double inner = tp_timer_get("linalg.factor") + tp_timer_get("linalg.solve") - inner0;
    tp_time_add("linalg.eigs", tp_wtime() - t0 - inner);
    return rc;
}
