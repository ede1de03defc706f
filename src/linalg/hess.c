/* hess.c - the Hessian H = (block-sparse part) + U C U^T: its fixed pattern,
 * its CHOLMOD factorization (analyze once, factorize many), inertia, solves
 * by Sherman-Morrison-Woodbury, the full-coordinate product and the
 * MatrixMarket dump.
 *
 * Pattern. Blocks (i, j), i <= j, are kept in block-row CSR with sorted
 * columns, built by a two-pass counting sort of the pairs (diagonal, edges,
 * hinge-opposite pairs): linear in nv + ne + nh. The free coordinates are
 * 3 v' + a with v' = v - (v > fixed); the sparse part A is stored as a
 * CHOLMOD upper-triangular CSC (stype = 1) with sorted rows, and src[p] maps
 * CSC slot p to its block entry so that refilling the values is a gather
 * (parallel, no reduction: bitwise identical for any thread count).
 *
 * Factorization of A = sparse + shift I. TP_FACTOR_LLT_ONLY: one
 * supernodal LL^T with quick return; it only tells whether A > 0 (minor =
 * failing column of the permuted matrix). TP_FACTOR_LDLT: simplicial LDL^T
 * without pivoting; by Sylvester's law the number of negative D(j) is the
 * number of negative eigenvalues of A (10-16 times an LL^T at 2-4e4
 * vertices). TP_FACTOR_LLT: LL^T of the lifted sparse part (below), which
 * gives the exact inertia and a usable factorization for any nonsingular H;
 * LDL^T only when TP_LIFT_TRIES LL^T attempts do not make it definite
 * ("hess.ldlt_fallback"). The supernodal and the simplicial factor each
 * have their own cholmod_factor, analysed on first use only.
 *
 * Low-rank terms, H + shift I = A + U C U^T, C = diag(c) > 0. With
 * W = A^-1 U and S = C^-1 + U^T W (r x r, Bunch-Kaufman dsytrf):
 *   (A + U C U^T)^-1 b = y - W S^-1 U^T y,  y = A^-1 b          (SMW)
 *   neg(A + U C U^T) = neg(A) + pos(S) - r                      (Haynsworth)
 * the second from the two Schur complements of [[A, U], [U^T, -C^-1]]. The
 * full matrix is singular exactly when S is (given A nonsingular). The
 * inertia of S is read off the 1x1 and 2x2 blocks of its dsytrf factor.
 *
 * Lifting (TP_FACTOR_LLT). A's roll mode is near zero (the gauge term that
 * lifts it is low-rank, not in A) with a sign that changes from state to
 * state, and on an unstable branch A has H's negative modes too; the LL^T of
 * A then fails although H may be definite. A term K = sum_l k_l w_l w_l^T
 * (k_l > 0, w_l a unit vector on the three coordinates of one vertex: in
 * the diagonal block, so the pattern and its analysis stand) moves between
 * the parts without changing the matrix:
 *     H + shift I = B + V D V^T,  B = A + K,  V = [U W_K],  D = diag(C, -k).
 * The roll lift. With a gauge term u (the generator of the near-null roll
 * mode v), w = u_p / |u_p| at the vertex p of largest |u_p| and k = ||A||_1:
 * it pins the roll at p. If A > 0, so is B. If the roll's lambda_1 < 0 is
 * A's only negative eigenvalue, the formula above with r = 1 gives
 * neg(B) = pos(1/k + w^T A^-1 w), i.e. B > 0 iff w^T A^-1 w < -1/k, where
 * w^T A^-1 w ~ (v^T w)^2 / lambda_1 dominates: (v^T w)^2 ~ |u_p|^2 / |u|^2
 * >= 1/nv against |lambda_1| ~ 1e-10 ks. The mode rises to about
 * min(k (v^T w)^2, the pinned tube's lowest mode), every other eigenvalue
 * stays between its old value and the next (Cauchy interlacing), so on a
 * stable state B > 0 at the first attempt and B is as well conditioned as
 * H: no near-null direction is left for the deflation below, and the
 * solves need no refinement.
 * Coordinate lifts. When the LL^T of B fails at column j of the permuted
 * matrix (a physical negative mode: an unstable branch), its leading block
 * of order j is positive definite and its pivot j is d_j <= 0. Lifting that
 * coordinate (w = e_j) leaves the leading block and changes d_j to d_j + k:
 * with k > -d_j the failure moves strictly later. The first k is ||A||_1
 * rounded up to a power of 4 (d_j is not returned by CHOLMOD); a second
 * failure at the same column multiplies it by 4^5. Each lift is one more
 * LL^T; a rank-one lift removes at most one negative eigenvalue (Cauchy
 * interlacing), so A with m negative modes needs at least m lifts, more
 * where a coordinate sees a mode weakly. They are kept for later
 * factorizations (at most TP_LIFT_MAX; the list is cleared when full),
 * since along a branch the failing coordinates stay the same.
 * Inertia, exactly. With B > 0 (its LL^T completed) and D nonsingular, let
 * S = D^-1 + V^T B^-1 V and M = [[B, V], [V^T, -D^-1]]. The Schur
 * complement of B in M is -S, that of -D^-1 is B + V D V^T = H + shift I,
 * so Haynsworth's additivity gives In(B) + In(-S) = In(M) =
 * In(-D^-1) + In(H + shift I). Counting negative eigenvalues, with
 * neg(B) = 0, neg(-S) = pos(S) and neg(-D^-1) = pos(D) = r (C > 0, -k < 0):
 *     neg(H + shift I) = pos(S) - r,   zero(H + shift I) = zero(S),
 * the formula above with neg(A) replaced by neg(B) = 0, whatever K (the
 * choice of K only decides whether the LL^T completes). S is
 * (r + m) x (r + m) for m lifts. The completed LL^T is backward stable (it
 * is exactly the factor of B + dB, |dB| ~ eps |B|), which LDL^T without
 * pivoting is not; the count of S is then as sharp as H's eigenvalues are
 * clear of its rounding, the limit of every inertia count next to a
 * singular H. SMW on (B, V, D) solves with the same matrix, and the
 * residual check below uses it too.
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
 * Failure modes. Non-finite block or shift values: TP_ERR_NUMERIC
 * (non-finite or non-positive low-rank input: TP_ERR_INPUT from
 * add_lowrank). An indefinite matrix is not an error (info->posdef = 0). A
 * zero pivot in LDL^T (CHOLMOD stops there and zeroes the rest of D) leaves
 * the inertia unknown: neg = -1, no solve possible; with low-rank terms the
 * same holds even if they would make H regular (a zero pivot of the LL^T,
 * in TP_FACTOR_LLT, is lifted like a negative one). A NaN pivot:
 * TP_ERR_NUMERIC. A singular S: neg exact, posdef = 0, no solve. A solve
 * after a failed or indefinite LL^T: TP_ERR_NUMERIC. CHOLMOD never prints
 * (print = 0). The object is not thread-safe: one factor/solve at a time.
 *
 * Counters. "hess.factor" (calls), "hess.lift" (coordinate lifts added or
 * raised: one more LL^T each), "hess.lifted" (factorizations completed with
 * coordinate lifts in place), "hess.ldlt_fallback" (TP_FACTOR_LLT ending in
 * simplicial LDL^T), "hess.smw_deflate", "hess.refine".
 */
#include "linalg/linalg.h"

#include <cholmod.h>
#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define TP_LIFT_MAX 8   /* coordinate lifts remembered: a few negative modes */
#define TP_LIFT_TRIES 4 /* LL^T attempts per factorization before LDL^T */
#define TP_LIFT_GROW 1024.0 /* k's factor (4^5) when the lifted column fails again */
#define TP_LIFT_KMAX 1e9 /* k / ||A||_1 beyond which the lift is given up */

/* One term k w w^T of K: w a unit vector on the three free coordinates
 * base, base + 1, base + 2 of one vertex (its diagonal block: in the
 * pattern), k > 0. */
typedef struct { int base; double w[3], k; } lift;

struct tp_hess {
    int nv, fv, n, nb;
    int *rowptr, *col;      /* block CSR (upper, sorted columns) */
    int *brow;              /* row of each block */
    int *colptr, *colblk;   /* block columns: blocks of column j, rows ascending */
    double *blk;            /* 9 nb */
    int *map;               /* 9 nb: block entry -> CSC slot, -1 if not stored
                               (the inverse of src, kept for inspection) */
    int *src;               /* nnz(A): CSC slot -> block entry */

    int max_rank, rank;
    double *u, *c;          /* u: 3 nv x max_rank (full coordinates) */
    int *gauge;

    /* lifts: the coordinate lifts kept across factorizations, and those of
     * the last factorization (the roll lift first, if any, then these) */
    int nlift, nlift_act, roll_act; /* roll_act: act[0] is the roll lift */
    lift lifts[TP_LIFT_MAX], act[TP_LIFT_MAX + 1];
    int fell_back;          /* the last TP_FACTOR_LLT ended in LDL^T, H indefinite */
    double anorm0;          /* ||A||_1 without the lifts */
    int cap;                /* SMW columns allocated in Uf, W (Qw: cap / 2) */

    cholmod_common cc;
    cholmod_sparse *A;
    cholmod_factor *L[2];   /* indexed by TP_FACTOR_* */
    double lnz[2];
    int lnz_reported;

    /* the last factorization */
    int mode;               /* factor holding A's factorization, -1 none */
    int usable;             /* solves allowed */
    /* SMW data: r = r0 low-rank terms + ns deflated near-null vectors of A */
    int r0, ns, r;
    double *Uf, *W, *S, *z; /* n x r: [U Vn], At^-1 [U Vn]; r x r (dsytrf); r */
    double *cf, mu;         /* the r coefficients (negative for Vn); mu of At */
    double *Qw;             /* n x r0 work for the deflation */
    int *ipiv;
    double anorm1, hnorm1;  /* ||A||_1 and a bound on ||A + U C U^T||_1 */

    cholmod_dense *X1, *Y1, *E1, *Xr, *Yr, *Er;
    double *bf, *xf, *rf, *df, *pf, *tf; /* free-coordinate work vectors */
};

/* ------------------------------------------------------------------------ */
/* pattern                                                                  */
/* ------------------------------------------------------------------------ */

/* Sorts pairs (pi, pj) by (i, j) with two stable counting sorts (by j, then
 * by i) and removes duplicates into the CSR arrays. */
static int build_blocks(tp_hess *H, const int *pi, const int *pj, long np)
{
    int nv = H->nv;
    int *cnt = tp_calloc((size_t)nv + 1, sizeof *cnt);
    int *ti = tp_malloc((size_t)np * sizeof *ti), *tj = tp_malloc((size_t)np * sizeof *tj);
    int *si = tp_malloc((size_t)np * sizeof *si), *sj = tp_malloc((size_t)np * sizeof *sj);
    int rc = TP_ERR_NOMEM;
    if (!cnt || !ti || !tj || !si || !sj) goto done;

    for (long k = 0; k < np; k++) cnt[pj[k] + 1]++;
    for (int v = 0; v < nv; v++) cnt[v + 1] += cnt[v];
    for (long k = 0; k < np; k++) {
        int q = cnt[pj[k]]++;
        ti[q] = pi[k];
        tj[q] = pj[k];
    }
    memset(cnt, 0, ((size_t)nv + 1) * sizeof *cnt);
    for (long k = 0; k < np; k++) cnt[ti[k] + 1]++;
    for (int v = 0; v < nv; v++) cnt[v + 1] += cnt[v];
    for (long k = 0; k < np; k++) {
        int q = cnt[ti[k]]++;
        si[q] = ti[k];
        sj[q] = tj[k];
    }

    long nb = 0;
    for (long k = 0; k < np; k++)
        if (k == 0 || si[k] != si[k - 1] || sj[k] != sj[k - 1]) nb++;
    if (nb > (long)(INT32_MAX / 9)) {
        tp_error_set(TP_ERR_INPUT, "hess: %ld blocks exceed the index range", nb);
        rc = TP_ERR_INPUT;
        goto done;
    }
    H->nb = (int)nb;
    H->rowptr = tp_calloc((size_t)nv + 1, sizeof *H->rowptr);
    H->col = tp_malloc((size_t)nb * sizeof *H->col);
    H->brow = tp_malloc((size_t)nb * sizeof *H->brow);
    if (!H->rowptr || !H->col || !H->brow) goto done;
    nb = 0;
    for (long k = 0; k < np; k++)
        if (k == 0 || si[k] != si[k - 1] || sj[k] != sj[k - 1]) {
            H->col[nb] = sj[k];
            H->brow[nb] = si[k];
            H->rowptr[si[k] + 1]++;
            nb++;
        }
    for (int v = 0; v < nv; v++) H->rowptr[v + 1] += H->rowptr[v];

    /* block columns; visiting blocks in row order keeps each column sorted */
    H->colptr = tp_calloc((size_t)nv + 1, sizeof *H->colptr);
    H->colblk = tp_malloc((size_t)H->nb * sizeof *H->colblk);
    if (!H->colptr || !H->colblk) goto done;
    for (int b = 0; b < H->nb; b++) H->colptr[H->col[b] + 1]++;
    for (int v = 0; v < nv; v++) H->colptr[v + 1] += H->colptr[v];
    memcpy(cnt, H->colptr, ((size_t)nv + 1) * sizeof *cnt);
    for (int b = 0; b < H->nb; b++) H->colblk[cnt[H->col[b]]++] = b;
    rc = TP_OK;
done:
    free(cnt); free(ti); free(tj); free(si); free(sj);
    return rc;
}

static int free_index(const tp_hess *H, int v) { return v - (v > H->fv); }

/* The upper CSC of the free coordinates. Column 3 j' + b holds, for every
 * block (i, j) of block column j with i not fixed, rows 3 i' + a (all a for
 * i < j, a <= b on the diagonal block, which comes last): rows ascending. */
static int build_csc(tp_hess *H)
{
    int nv = H->nv, n = H->n;
    long nnz = 0;
    for (int j = 0; j < nv; j++) {
        if (j == H->fv) continue;
        long noff = 0;
        for (int q = H->colptr[j]; q < H->colptr[j + 1]; q++) {
            int i = H->brow[H->colblk[q]];
            if (i != H->fv && i != j) noff++;
        }
        nnz += 3 * (3 * noff) + 6;
    }
    if (nnz > (long)INT32_MAX) {
        tp_error_set(TP_ERR_INPUT, "hess: %ld nonzeros exceed the index range", nnz);
        return TP_ERR_INPUT;
    }
    H->A = cholmod_l_allocate_sparse((size_t)n, (size_t)n, (size_t)nnz, 1, 1, 1, CHOLMOD_REAL,
                                     &H->cc);
    H->map = tp_malloc((size_t)H->nb * 9 * sizeof *H->map);
    H->src = tp_malloc((size_t)(nnz > 0 ? nnz : 1) * sizeof *H->src);
    if (!H->A) {
        tp_error_set(TP_ERR_NOMEM, "hess: CHOLMOD could not allocate %ld nonzeros", nnz);
        return TP_ERR_NOMEM;
    }
    if (!H->map || !H->src) return TP_ERR_NOMEM;
    for (long e = 0; e < 9L * H->nb; e++) H->map[e] = -1;

    SuiteSparse_long *Ap = H->A->p, *Ai = H->A->i;
    long p = 0;
    Ap[0] = 0;
    for (int j = 0; j < nv; j++) {
        if (j == H->fv) continue;
        int jf = free_index(H, j);
        for (int b = 0; b < 3; b++) {
            for (int q = H->colptr[j]; q < H->colptr[j + 1]; q++) {
                int blk = H->colblk[q], i = H->brow[blk];
                if (i == H->fv) continue;
                int amax = (i == j) ? b : 2, i3 = 3 * free_index(H, i);
                for (int a = 0; a <= amax; a++) {
                    Ai[p] = i3 + a;
                    H->src[p] = 9 * blk + 3 * a + b;
                    H->map[9 * blk + 3 * a + b] = (int)p;
                    p++;
                }
            }
            Ap[3 * jf + b + 1] = p;
        }
    }
    return TP_OK;
}

tp_hess *tp_hess_create(const tp_mesh *m, int fixed_vertex, int max_rank)
{
    if (!m || m->nv < 2 || fixed_vertex < 0 || fixed_vertex >= m->nv || max_rank < 0 ||
        m->ne < 0 || m->nh < 0 || (m->ne > 0 && !m->edge) || (m->nh > 0 && !m->hinge)) {
        tp_error_set(TP_ERR_INPUT, "hess_create: bad arguments (nv %d, fixed vertex %d, max_rank %d)",
                     m ? m->nv : -1, fixed_vertex, max_rank);
        return NULL;
    }
    if (m->nv > INT32_MAX / 3) {
        tp_error_set(TP_ERR_INPUT, "hess_create: %d vertices exceed the index range", m->nv);
        return NULL;
    }
    tp_hess *H = tp_calloc(1, sizeof *H);
    if (!H) return NULL;
    H->nv = m->nv;
    H->fv = fixed_vertex;
    H->n = 3 * (m->nv - 1);
    H->max_rank = max_rank;
    H->mode = -1;
    cholmod_l_start(&H->cc);
    H->cc.print = 0;
    H->cc.error_handler = NULL;
    H->cc.quick_return_if_not_posdef = 1;
    tp_count_declare("hess.factor");
    tp_count_declare("hess.solve");
    tp_count_declare("hess.ldlt_fallback");
    tp_count_declare("hess.smw_deflate");
    tp_count_declare("hess.refine");
    tp_count_declare("hess.lift");
    tp_count_declare("hess.lifted");

    long np = (long)m->nv + m->ne + m->nh;
    int *pi = tp_malloc((size_t)np * sizeof *pi), *pj = tp_malloc((size_t)np * sizeof *pj);
    int rc = (pi && pj) ? TP_OK : TP_ERR_NOMEM;
    long k = 0;
    for (int v = 0; v < m->nv && !rc; v++, k++) pi[k] = pj[k] = v;
    for (int e = 0; e < m->ne && !rc; e++, k++) {
        int a = m->edge[2 * e], b = m->edge[2 * e + 1];
        if (a < 0 || b < 0 || a >= m->nv || b >= m->nv) {
            tp_error_set(TP_ERR_INPUT, "hess_create: edge %d (%d, %d) out of range", e, a, b);
            rc = TP_ERR_INPUT;
        }
        pi[k] = a < b ? a : b;
        pj[k] = a < b ? b : a;
    }
    for (int h = 0; h < m->nh && !rc; h++, k++) {
        for (int q = 0; q < 4; q++) {
            int v = m->hinge[4 * h + q];
            if (v < 0 || v >= m->nv) {
                tp_error_set(TP_ERR_INPUT, "hess_create: hinge %d vertex %d out of range", h, v);
                rc = TP_ERR_INPUT;
            }
        }
        int a = m->hinge[4 * h + 2], b = m->hinge[4 * h + 3];
        pi[k] = a < b ? a : b;
        pj[k] = a < b ? b : a;
    }
    if (!rc) rc = build_blocks(H, pi, pj, np);
    free(pi);
    free(pj);
    if (!rc) rc = build_csc(H);
    if (!rc) {
        int n = H->n, r = max_rank;
        H->blk = tp_calloc((size_t)H->nb * 9, sizeof *H->blk);
        H->u = tp_calloc((size_t)3 * H->nv * (r ? r : 1), sizeof *H->u);
        H->c = tp_calloc((size_t)(r ? r : 1), sizeof *H->c);
        H->gauge = tp_calloc((size_t)(r ? r : 1), sizeof *H->gauge);
        size_t r1 = r ? (size_t)r : 1, r2 = 2 * r1; /* deflation at most doubles r */
        H->Uf = tp_calloc((size_t)n * r2, sizeof *H->Uf);
        H->W = tp_calloc((size_t)n * r2, sizeof *H->W);
        H->Qw = tp_calloc((size_t)n * r1, sizeof *H->Qw);
        H->S = tp_calloc(r2 * r2, sizeof *H->S);
        H->z = tp_calloc(r2, sizeof *H->z);
        H->cf = tp_calloc(r2, sizeof *H->cf);
        H->ipiv = tp_calloc(r2, sizeof *H->ipiv);
        H->cap = (int)r2;
        H->bf = tp_malloc((size_t)n * sizeof *H->bf);
        H->xf = tp_malloc((size_t)n * sizeof *H->xf);
        H->rf = tp_malloc((size_t)n * sizeof *H->rf);
        H->df = tp_malloc((size_t)n * sizeof *H->df);
        H->pf = tp_malloc((size_t)n * sizeof *H->pf);
        H->tf = tp_malloc((size_t)n * sizeof *H->tf);
        if (!H->blk || !H->u || !H->c || !H->gauge || !H->Uf || !H->W || !H->S || !H->z ||
            !H->ipiv || !H->bf || !H->xf || !H->rf || !H->df || !H->pf || !H->tf ||
            !H->Qw || !H->cf)
            rc = TP_ERR_NOMEM;
    }
    if (rc) tp_hess_free(&H);
    return H;
}

void tp_hess_free(tp_hess **Hp)
{
    if (!Hp || !*Hp) return;
    tp_hess *H = *Hp;
    cholmod_l_free_sparse(&H->A, &H->cc);
    for (int m = 0; m < 2; m++) cholmod_l_free_factor(&H->L[m], &H->cc);
    cholmod_l_free_dense(&H->X1, &H->cc);
    cholmod_l_free_dense(&H->Y1, &H->cc);
    cholmod_l_free_dense(&H->E1, &H->cc);
    cholmod_l_free_dense(&H->Xr, &H->cc);
    cholmod_l_free_dense(&H->Yr, &H->cc);
    cholmod_l_free_dense(&H->Er, &H->cc);
    cholmod_l_finish(&H->cc);
    free(H->rowptr); free(H->col); free(H->brow); free(H->colptr); free(H->colblk);
    free(H->blk); free(H->map); free(H->src);
    free(H->u); free(H->c); free(H->gauge);
    free(H->Uf); free(H->W); free(H->S); free(H->z); free(H->ipiv); free(H->Qw); free(H->cf);
    free(H->bf); free(H->xf); free(H->rf); free(H->df); free(H->pf); free(H->tf);
    free(H);
    *Hp = NULL;
}

int tp_hess_n(const tp_hess *H) { return H->n; }
int tp_hess_fixed_vertex(const tp_hess *H) { return H->fv; }
int tp_hess_nblocks(const tp_hess *H) { return H->nb; }
double *tp_hess_blocks(tp_hess *H) { return H->blk; }
int tp_hess_rank(const tp_hess *H) { return H->rank; }

void tp_hess_block_ij(const tp_hess *H, int b, int *i, int *j)
{
    *i = H->brow[b];
    *j = H->col[b];
}

const double *tp_hess_lowrank(const tp_hess *H, int r, double *c, int *gauge)
{
    if (r < 0 || r >= H->rank) return NULL;
    if (c) *c = H->c[r];
    if (gauge) *gauge = H->gauge[r];
    return H->u + (size_t)3 * H->nv * r;
}

int tp_hess_block_index(const tp_hess *H, int i, int j)
{
    if (i < 0 || j >= H->nv || i > j) return -1;
    int lo = H->rowptr[i], hi = H->rowptr[i + 1];
    while (lo < hi) {
        int mid = lo + (hi - lo) / 2;
        if (H->col[mid] < j) lo = mid + 1;
        else hi = mid;
    }
    return (lo < H->rowptr[i + 1] && H->col[lo] == j) ? lo : -1;
}

void tp_hess_zero(tp_hess *H)
{
    memset(H->blk, 0, (size_t)H->nb * 9 * sizeof *H->blk);
    H->rank = 0;
}

int tp_hess_add_lowrank(tp_hess *H, const double *u, double c, int gauge)
{
    if (H->rank >= H->max_rank) {
        tp_error_set(TP_ERR_INTERNAL, "hess: more than max_rank = %d low-rank terms", H->max_rank);
        return TP_ERR_INTERNAL;
    }
    if (!(c > 0) || !isfinite(c)) {
        tp_error_set(TP_ERR_INPUT, "hess: low-rank coefficient %g must be positive and finite", c);
        return TP_ERR_INPUT;
    }
    size_t n3 = (size_t)3 * H->nv;
    for (size_t q = 0; q < n3; q++)
        if (!isfinite(u[q])) {
            tp_error_set(TP_ERR_INPUT, "hess: low-rank vector entry %zu is not finite", q);
            return TP_ERR_INPUT;
        }
    memcpy(H->u + n3 * H->rank, u, n3 * sizeof *u);
    H->c[H->rank] = c;
    H->gauge[H->rank] = gauge ? 1 : 0;
    H->rank++;
    return TP_OK;
}

/* ------------------------------------------------------------------------ */
/* factorization                                                            */
/* ------------------------------------------------------------------------ */

/* A = sparse part + shift I. Rejects non-finite values: CHOLMOD would turn
 * them into a silent "not positive definite" in LL^T mode. */
static int fill_values(tp_hess *H, double shift)
{
    double *Ax = H->A->x;
    const SuiteSparse_long *Ap = H->A->p;
    const double *blk = H->blk;
    const int *src = H->src;
    long nnz = (long)Ap[H->n];
    int bad = 0;
#pragma omp parallel for schedule(static) reduction(| : bad)
    for (long p = 0; p < nnz; p++) {
        double v = blk[src[p]];
        Ax[p] = v;
        bad |= !isfinite(v);
    }
    if (bad) {
        for (long p = 0; p < nnz; p++)
            if (!isfinite(Ax[p])) {
                int e = src[p], b = e / 9;
                tp_error_set(TP_ERR_NUMERIC, "hess: block (%d, %d) entry (%d, %d) is %g",
                             H->brow[b], H->col[b], (e % 9) / 3, e % 3, Ax[p]);
                break;
            }
        return TP_ERR_NUMERIC;
    }
    for (int c = 0; c < H->n; c++) Ax[Ap[c + 1] - 1] += shift;

    /* ||A||_1 (both triangles), the scale of the deflation and refinement */
    const SuiteSparse_long *Ai = H->A->i;
    double *cs = H->tf, an = 0;
    memset(cs, 0, (size_t)H->n * sizeof *cs);
    for (int c = 0; c < H->n; c++)
        for (SuiteSparse_long p = Ap[c]; p < Ap[c + 1]; p++) {
            cs[c] += fabs(Ax[p]);
            if (Ai[p] != c) cs[Ai[p]] += fabs(Ax[p]);
        }
    for (int c = 0; c < H->n; c++) an = fmax(an, cs[c]);
    H->anorm0 = an;
    H->anorm1 = an;
    H->hnorm1 = an;
    H->nlift_act = H->roll_act = 0;
    size_t n3 = (size_t)3 * H->nv;
    for (int q = 0; q < H->rank; q++) {
        const double *u = H->u + n3 * q;
        double l1 = 0, li = 0; /* ||u u^T||_1 = |u|_1 |u|_inf */
        for (size_t k = 0; k < n3; k++) { l1 += fabs(u[k]); li = fmax(li, fabs(u[k])); }
        H->hnorm1 += H->c[q] * l1 * li;
    }
    return TP_OK;
}

/* B = A + K with K the lifts H->act[0 .. nact), on values just filled (a
 * refill before every attempt removes an old lift exactly, without the
 * rounding of (a + k) - k): k w w^T goes into the upper diagonal block,
 * whose entry (a, b), a <= b, is the (b - a)-th last of column base + b.
 * D's -k enters the bound on ||H||_1 as well. */
static void apply_lifts(tp_hess *H, int nact)
{
    double *Ax = H->A->x;
    const SuiteSparse_long *Ap = H->A->p;
    H->nlift_act = nact;
    for (int l = 0; l < nact; l++) {
        const lift *L = &H->act[l];
        double l1 = 0, li = 0;
        for (int b = 0; b < 3; b++) {
            for (int a = 0; a <= b; a++) Ax[Ap[L->base + b + 1] - 1 - (b - a)] += L->k * L->w[a] * L->w[b];
            l1 += fabs(L->w[b]);
            li = fmax(li, fabs(L->w[b]));
        }
        H->anorm1 += L->k * l1 * li;
        H->hnorm1 += 2 * L->k * l1 * li;
    }
}

typedef struct { int ok, posdef, zero_pivot, neg, minor; } fact_result;

/* Numeric factorization of A in the given mode (analysing on first use). */
static int factor_A(tp_hess *H, int mode, fact_result *res)
{
    cholmod_common *cc = &H->cc;
    res->ok = res->posdef = res->zero_pivot = 0;
    res->neg = -1;
    res->minor = H->n;
    if (!H->L[mode]) {
        cc->supernodal = (mode == TP_FACTOR_LLT) ? CHOLMOD_SUPERNODAL : CHOLMOD_SIMPLICIAL;
        H->L[mode] = cholmod_l_analyze(H->A, cc);
        if (!H->L[mode]) {
            int code = cc->status == CHOLMOD_OUT_OF_MEMORY ? TP_ERR_NOMEM : TP_ERR_INTERNAL;
            tp_error_set(code, "hess: cholmod_analyze failed (status %d)", cc->status);
            return code;
        }
        H->lnz[mode] = cc->lnz;
        if (!H->lnz_reported) {
            tp_count("hess.nnzL", (long)cc->lnz);
            H->lnz_reported = 1;
        }
    }
    cholmod_factor *L = H->L[mode];
    cc->final_asis = 1;
    cc->final_ll = 0;
    cc->quick_return_if_not_posdef = 1;
    cholmod_l_factorize(H->A, L, cc);
    if (cc->status < CHOLMOD_OK) {
        int code = cc->status == CHOLMOD_OUT_OF_MEMORY ? TP_ERR_NOMEM : TP_ERR_INTERNAL;
        tp_error_set(code, "hess: cholmod_factorize failed (status %d)", cc->status);
        return code;
    }
    int n = H->n;
    res->minor = (int)L->minor;
    int failed = cc->status == CHOLMOD_NOT_POSDEF || (int)L->minor < n;
    if (mode == TP_FACTOR_LLT) {
        res->posdef = !failed;
        res->ok = !failed;
        if (!failed) res->neg = 0;
        return TP_OK;
    }
    if (failed) { /* D(minor) == 0; CHOLMOD zeroed the rest of D */
        res->zero_pivot = 1;
        return TP_OK;
    }
    const SuiteSparse_long *Lp = L->p;
    const double *Lx = L->x;
    int neg = 0;
    for (int j = 0; j < n; j++) {
        double d = Lx[Lp[j]];
        if (!isfinite(d)) {
            tp_error_set(TP_ERR_NUMERIC, "hess: LDL^T pivot %d of %d is %g", j, n, d);
            return TP_ERR_NUMERIC;
        }
        neg += d < 0;
    }
    res->ok = 1;
    res->neg = neg;
    res->posdef = neg == 0;
    return TP_OK;
}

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
    cholmod_dense B = dense_view(b, H->n, ncol);
    if (!cholmod_l_solve2(CHOLMOD_A, H->L[H->mode], &B, NULL, X, NULL, Y, E, &H->cc)) {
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
 * work space, refilled by every smw_setup: nothing to copy. */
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
static int smw_setup(tp_hess *H, int *posS, int *zeroS)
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
        const lift *L = &H->act[l];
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

/* The smallest power of 4 >= x > 0. A lift's k is one: sqrt(k) and 1/k are
 * then exact, so a coordinate that A does not couple at all (H singular by
 * structure) gives an exactly zero entry of S, reported as singular, not as
 * a sign drawn from rounding. */
static double pow4_above(double x)
{
    int e;
    double f = frexp(x, &e); /* x = f 2^e, f in [0.5, 1) */
    int l2 = f == 0.5 ? e - 1 : e; /* ceil(log2 x) */
    int m = l2 >= 0 ? (l2 + 1) / 2 : -((-l2) / 2);
    return ldexp(1.0, 2 * m);
}

/* After an LL^T of B = A + K that failed at permuted column `minor`: lifts
 * that coordinate (k = ||A||_1, rounded up), or raises its k if it is lifted
 * already (k was below -d_j). Returns 0 when no lift is left to try: the
 * list is full (it is then cleared, so that the next factorization starts
 * afresh), or k reached TP_LIFT_KMAX ||A||_1, where d_j < -k means a leading
 * block so nearly singular that the lifted factor would be useless anyway. */
static int add_lift(tp_hess *H, int minor)
{
    if (minor < 0 || minor >= H->n) return 0;
    const SuiteSparse_long *perm = H->L[TP_FACTOR_LLT]->Perm;
    int col = perm ? (int)perm[minor] : minor;
    double k0 = pow4_above(H->anorm0 > 0 ? H->anorm0 : 1);
    for (int l = 0; l < H->nlift; l++) {
        lift *L = &H->lifts[l];
        if (L->base == col - col % 3 && L->w[col % 3] == 1) {
            if (!(L->k * TP_LIFT_GROW <= TP_LIFT_KMAX * k0)) return 0;
            L->k *= TP_LIFT_GROW;
            tp_count("hess.lift", 1);
            return 1;
        }
    }
    if (H->nlift == TP_LIFT_MAX) {
        H->nlift = 0;
        return 0;
    }
    lift *L = &H->lifts[H->nlift++];
    L->base = col - col % 3;
    L->w[0] = L->w[1] = L->w[2] = 0;
    L->w[col % 3] = 1;
    L->k = k0;
    tp_count("hess.lift", 1);
    return 1;
}

/* The roll lift (header): with a gauge term u, k w w^T with w = u_p / |u_p|
 * at the vertex p of largest |u_p| (the first, on ties) and k = ||A||_1.
 * Returns the number of lifts written to H->act (0 or 1). */
static int roll_lift(tp_hess *H)
{
    int g = -1;
    for (int q = 0; q < H->rank && g < 0; q++)
        if (H->gauge[q]) g = q;
    if (g < 0) return 0;
    const double *u = H->u + (size_t)3 * H->nv * g;
    int best = -1;
    double bn = 0;
    for (int v = 0; v < H->nv; v++) {
        if (v == H->fv) continue;
        double s = u[3 * v] * u[3 * v] + u[3 * v + 1] * u[3 * v + 1] + u[3 * v + 2] * u[3 * v + 2];
        if (s > bn) { bn = s; best = v; }
    }
    if (best < 0) return 0;
    lift *L = &H->act[0];
    L->base = 3 * free_index(H, best);
    for (int a = 0; a < 3; a++) L->w[a] = u[3 * best + a] / sqrt(bn);
    L->k = H->anorm0 > 0 ? H->anorm0 : 1;
    return 1;
}

/* LL^T of B = A + K (the roll lift, then the remembered coordinate lifts).
 * TP_FACTOR_LLT: lifting the failing coordinate and refactoring (at most
 * TP_LIFT_TRIES attempts in all), then LDL^T of A itself. The coordinate
 * lifts stay remembered after a fallback: the next factorization starts
 * with them and adds the rest (approaching an instability, where A's soft
 * modes dip below 0 one after the other, the lifts of two or three
 * factorizations add up to a set that works for the rest). Right after a
 * fallback, though, the first attempt is the only one: on an unstable stretch
 * (H itself indefinite, its negative modes soft and many-fold: a wrinkling
 * band) coordinate lifts do not converge and every attempt would be lost;
 * that one failed LL^T is the probe that notices the return to a stable
 * branch (a fallback at a definite H lets the lifts try again next time). */
static int factor_lifted(tp_hess *H, double shift, fact_result *res, int *used)
{
    const int tries = H->fell_back ? 1 : TP_LIFT_TRIES;
    int rc = fill_values(H, shift); /* ||A||_1 first: it scales the lifts */
    int nroll = rc ? 0 : roll_lift(H);
    *used = TP_FACTOR_LLT;
    res->posdef = 0;
    res->minor = H->n;
    int fm = -1;
    for (int t = 0; !rc && t < tries; t++) {
        if (t > 0 && !add_lift(H, res->minor)) break;
        if (t > 0) rc = fill_values(H, shift);
        if (rc) break;
        memcpy(H->act + nroll, H->lifts, (size_t)H->nlift * sizeof *H->lifts);
        apply_lifts(H, nroll + H->nlift);
        H->roll_act = nroll;
        rc = factor_A(H, TP_FACTOR_LLT, res);
        if (fm < 0) fm = res->minor;
        if (res->posdef) break;
    }
    if (!rc && !res->posdef) {
        tp_count("hess.ldlt_fallback", 1);
        *used = TP_FACTOR_LDLT;
        rc = fill_values(H, shift);
        if (!rc) rc = factor_A(H, TP_FACTOR_LDLT, res);
    } else if (!rc && H->nlift > 0) {
        tp_count("hess.lifted", 1);
    }
    res->minor = fm < 0 ? H->n : fm; /* the first attempt's failing column */
    return rc;
}

int tp_hess_factor(tp_hess *H, double shift, int mode, tp_factor_info *info)
{
    double t0 = tp_wtime();
    tp_count("hess.factor", 1);
    tp_factor_info fi = { 0, -1, 0, H->n };
    H->usable = 0;
    H->mode = -1;
    int rc = TP_OK;
    if (mode != TP_FACTOR_LLT && mode != TP_FACTOR_LDLT && mode != TP_FACTOR_LLT_ONLY) {
        tp_error_set(TP_ERR_INPUT, "hess_factor: unknown mode %d", mode);
        rc = TP_ERR_INPUT;
    } else if (!isfinite(shift)) {
        tp_error_set(TP_ERR_NUMERIC, "hess_factor: shift %g is not finite", shift);
        rc = TP_ERR_NUMERIC;
    }

    fact_result res = { 0 };
    int used = mode == TP_FACTOR_LDLT ? TP_FACTOR_LDLT : TP_FACTOR_LLT;
    if (!rc && mode == TP_FACTOR_LLT) {
        rc = factor_lifted(H, shift, &res, &used);
    } else if (!rc) {
        rc = fill_values(H, shift);
        if (!rc) rc = factor_A(H, used, &res);
    }
    if (!rc) {
        fi.nnzL = (long)H->lnz[used];
        fi.minor = res.minor;
        H->mode = used;
        if (!res.ok) {
            fi.posdef = 0;
            fi.neg = res.neg; /* -1: zero pivot or LL^T failure */
        } else if (H->rank + H->nlift_act == 0) {
            H->r = H->r0 = H->ns = 0;
            fi.posdef = res.posdef;
            fi.neg = res.neg;
            H->usable = 1;
        } else {
            int posS = 0, zeroS = 0;
            rc = smw_setup(H, &posS, &zeroS);
            if (!rc) {
                /* Haynsworth: pos(D) = rank, the lifts' -k being negative */
                fi.neg = res.neg + posS - H->rank;
                fi.posdef = fi.neg == 0 && zeroS == 0;
                H->usable = zeroS == 0;
                if (fi.posdef) fi.minor = H->n;
            }
        }
    }
    if (rc) {
        H->usable = 0;
        H->mode = -1;
        fi.posdef = 0;
        fi.neg = -1;
    }
    if (mode == TP_FACTOR_LLT) H->fell_back = used == TP_FACTOR_LDLT && fi.neg != 0;
    if (info) *info = fi;
    tp_time_add("linalg.factor", tp_wtime() - t0);
    return rc;
}

/* ------------------------------------------------------------------------ */
/* solves and products                                                      */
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

void tp_hess_matvec(const tp_hess *H, const double *x, double *y)
{
    int nv = H->nv;
    const double *blk = H->blk;
    /* row i gathers its upper blocks and the transposes of the blocks above
     * it in column i: no scatter, so the loop is race-free and deterministic */
#pragma omp parallel for schedule(static)
    for (int i = 0; i < nv; i++) {
        double s0 = 0, s1 = 0, s2 = 0;
        for (int b = H->rowptr[i]; b < H->rowptr[i + 1]; b++) {
            const double *B = blk + 9 * (size_t)b, *xj = x + 3 * (size_t)H->col[b];
            s0 += B[0] * xj[0] + B[1] * xj[1] + B[2] * xj[2];
            s1 += B[3] * xj[0] + B[4] * xj[1] + B[5] * xj[2];
            s2 += B[6] * xj[0] + B[7] * xj[1] + B[8] * xj[2];
        }
        for (int q = H->colptr[i]; q < H->colptr[i + 1]; q++) {
            int b = H->colblk[q], r = H->brow[b];
            if (r == i) continue;
            const double *B = blk + 9 * (size_t)b, *xr = x + 3 * (size_t)r;
            s0 += B[0] * xr[0] + B[3] * xr[1] + B[6] * xr[2];
            s1 += B[1] * xr[0] + B[4] * xr[1] + B[7] * xr[2];
            s2 += B[2] * xr[0] + B[5] * xr[1] + B[8] * xr[2];
        }
        y[3 * i] = s0;
        y[3 * i + 1] = s1;
        y[3 * i + 2] = s2;
    }
    size_t n3 = (size_t)3 * nv;
    for (int q = 0; q < H->rank; q++) {
        const double *u = H->u + n3 * q;
        double s = 0;
        for (size_t k = 0; k < n3; k++) s += u[k] * x[k];
        s *= H->c[q];
        for (size_t k = 0; k < n3; k++) y[k] += s * u[k];
    }
}

/* ------------------------------------------------------------------------ */
/* MatrixMarket                                                             */
/* ------------------------------------------------------------------------ */

static int write_sparse(FILE *f, void *ctx)
{
    const tp_hess *H = ctx;
    const SuiteSparse_long *Ap = H->A->p, *Ai = H->A->i;
    fprintf(f, "%%%%MatrixMarket matrix coordinate real symmetric\n");
    fprintf(f, "%% tubepath Hessian, sparse part on the free coordinates (vertex %d removed)\n",
            H->fv);
    fprintf(f, "%d %d %ld\n", H->n, H->n, (long)Ap[H->n]);
    /* CSC upper (r <= c) is the lower triangle (c, r) the format stores */
    for (int c = 0; c < H->n; c++)
        for (SuiteSparse_long p = Ap[c]; p < Ap[c + 1]; p++)
            fprintf(f, "%d %ld %.17g\n", c + 1, (long)Ai[p] + 1, H->blk[H->src[p]]);
    return ferror(f) ? TP_ERR_IO : TP_OK;
}

static int write_lowrank(FILE *f, void *ctx)
{
    const tp_hess *H = ctx;
    fprintf(f, "%%%%MatrixMarket matrix array real general\n");
    fprintf(f, "%% columns sqrt(c_r) u_r on the free coordinates: H = A + V V^T\n");
    fprintf(f, "%d %d\n", H->n, H->rank);
    for (int q = 0; q < H->rank; q++) {
        const double *u = H->u + (size_t)3 * H->nv * q;
        double s = sqrt(H->c[q]);
        for (int v = 0; v < H->nv; v++) {
            if (v == H->fv) continue;
            for (int a = 0; a < 3; a++) fprintf(f, "%.17g\n", s * u[3 * v + a]);
        }
    }
    return ferror(f) ? TP_ERR_IO : TP_OK;
}

int tp_hess_write_mm(const tp_hess *H, const char *path)
{
    int rc = tp_write_atomic(path, write_sparse, (void *)H);
    if (rc) return rc;
    char lr[4096];
    if (snprintf(lr, sizeof lr, "%s.lowrank", path) >= (int)sizeof lr) {
        tp_error_set(TP_ERR_IO, "%s: path too long", path);
        return TP_ERR_IO;
    }
    if (H->rank > 0) return tp_write_atomic(lr, write_lowrank, (void *)H);
    unlink(lr); /* a stale companion would describe another matrix */
    return TP_OK;
}
