/* hess.c - the Hessian H = (block-sparse part) + U C U^T as an object: its
 * fixed pattern, the block values and low-rank terms the model writes into
 * it, the full-coordinate product and the MatrixMarket dump. Its numeric
 * factorization and inertia (the lifted LL^T) are in factor.c, its solves
 * (Sherman-Morrison-Woodbury, deflation, refinement) in smw.c; the struct
 * the three share is in hess_impl.h.
 *
 * Pattern. Blocks (i, j), i <= j, are kept in block-row CSR with sorted
 * columns, built by a two-pass counting sort of the pairs (diagonal, edges,
 * hinge-opposite pairs): linear in nv + ne + nh. The free coordinates are
 * 3 v' + a with v' = v - (v > fixed); the sparse part A is stored as a
 * CHOLMOD upper-triangular CSC (stype = 1) with sorted rows, and src[p] maps
 * CSC slot p to its block entry so that refilling the values is a gather
 * (parallel, no reduction: bitwise identical for any thread count).
 *
 * Product. y = H x on the full 3 nv coordinates: row i gathers its upper
 * blocks and the transposes of the blocks above it in column i, so no entry
 * of y is written by two threads; the low-rank terms c u (u^T x) follow.
 *
 * MatrixMarket. The sparse part (without shift) on the free coordinates as
 * a symmetric coordinate file; with low-rank terms, the columns sqrt(c) u
 * in a companion path.lowrank, which is removed when there are none.
 *
 * Failure modes. Bad arguments at create (vertex indices out of range, more
 * blocks or nonzeros than an int indexes): NULL, TP_ERR_INPUT recorded; out
 * of memory: NULL, TP_ERR_NOMEM recorded. add_lowrank: TP_ERR_INTERNAL
 * beyond max_rank, TP_ERR_INPUT for a non-finite or non-positive c or a
 * non-finite entry of u. write_mm: TP_ERR_IO. CHOLMOD never prints
 * (print = 0, set here for the whole object). The object is not
 * thread-safe: one factor/solve at a time.
 *
 * Counters. Every counter of the object is declared at create, so that a
 * run reports it even at zero: "hess.factor", "hess.lift", "hess.lifted",
 * "hess.ldlt_fallback" (factor.c), "hess.solve", "hess.smw_deflate",
 * "hess.refine" (smw.c).
 */
#include "linalg/hess_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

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
        int jf = tph_free_index(H, j);
        for (int b = 0; b < 3; b++) {
            for (int q = H->colptr[j]; q < H->colptr[j + 1]; q++) {
                int blk = H->colblk[q], i = H->brow[blk];
                if (i == H->fv) continue;
                int amax = (i == j) ? b : 2, i3 = 3 * tph_free_index(H, i);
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

int openblas_get_num_threads(void); /* OpenBLAS's own interface (its cblas.h declares it beside CBLAS) */

int tp_blas_threads(void) { return openblas_get_num_threads(); }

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
    tp_count_declare("hess.ldlt_regrow");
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
    cholmod_l_free_factor(&H->L, &H->cc);
    tph_ldl_free(H);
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
/* product                                                                  */
/* ------------------------------------------------------------------------ */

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
