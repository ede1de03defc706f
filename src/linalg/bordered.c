/* bordered.c - the bordered system of pseudo-arclength continuation solved
 * whole, by sparse LU (UMFPACK), for where bordering on H's factorization
 * breaks down: at a fold H is singular while the bordered matrix is not.
 *
 * Maths. On the free coordinates (n = 3 nv - 3), with H + shift I =
 * A + U C U^T (A the block-sparse part, C = diag(c) over the r low-rank
 * terms), the system
 *     [ H + shift I   col ] [x ]   [rhs  ]
 *     [ row^T         d   ] [xl] = [rhs_l]
 * is solved through the sparse extended matrix of order n + r + 1
 *     [ A + shift I   U        col ]
 *     [ U^T          -C^-1     0   ]
 *     [ row^T         0        d   ]
 * whose first block row, with y = C U^T x from the second, is the first
 * row above: no dense n x r product is ever formed, and the low-rank terms
 * stay exact. UMFPACK (unsymmetric LU with partial pivoting and its default
 * iterative refinement) needs neither definiteness nor a nonsingular A.
 *
 * Order and memory. The LU is given the LL^T's fill-reducing order
 * (CHOLMOD's METIS Perm of A, the same free coordinates) with the border's
 * r + 1 rows last, and UMFPACK's symmetric strategy, which takes diagonal
 * pivots where they pass its threshold: the fill is then about twice the
 * LL^T's (L and U), where UMFPACK's own order (AMD on this pattern) made
 * the 113k run's peak memory 5.8 GB against 1.9 GB without it (bench
 * item 20). The triplets are freed before the LU, and the last
 * factorization's values (the LL^T's, 8 bytes per entry of L: 1 GB at 113k;
 * or MUMPS's LDL^T) are released during it and refactored from the same A
 * after it (factor.c tph_factor_suspend): one numeric factorization more
 * per call, about a fifth of the LU.
 *
 * Cost: one symbolic and one numeric LU per call, several times a CHOLMOD
 * factorization; the continuation calls this only where bordering fails
 * (counted "bordered.solves", the LU's nonzeros "bordered.lu_nnz", timed
 * "linalg.bordered").
 *
 * Failure modes: TP_ERR_NOMEM; a singular extended matrix or any UMFPACK
 * error: TP_ERR_NUMERIC naming the UMFPACK status; non-finite input or
 * output: TP_ERR_NUMERIC. The fixed vertex's entries of x are set to 0.
 */
#include "linalg/hess_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <umfpack.h>

/* Free index of full coordinate k, or -1 for the fixed vertex's. */
static long free_index(int fv, int k)
{
    int v = k / 3;
    if (v == fv) return -1;
    return 3L * (v - (v > fv)) + k % 3;
}

typedef struct { SuiteSparse_long *i, *j; double *x; long n, cap; } triplets;

static void put(triplets *t, long i, long j, double v)
{
    if (v == 0 || i < 0 || j < 0) return;
    t->i[t->n] = i;
    t->j[t->n] = j;
    t->x[t->n] = v;
    t->n++;
}

int tp_hess_bordered_solve(tp_hess *H, double shift, const double *col, const double *row, double d,
                           const double *rhs, double rhs_l, double *x, double *xl)
{
    const double t0 = tp_wtime();
    const int n = tp_hess_n(H), nv = n / 3 + 1, fv = tp_hess_fixed_vertex(H), nb = tp_hess_nblocks(H);
    const int r = tp_hess_rank(H);
    const long m = n + r + 1;
    const double *blk = tp_hess_blocks(H);
    triplets t = { 0 };
    t.cap = 18L * nb + (long)n + 2L * (3L * nv) * r + r + 2L * 3 * nv + 1;
    t.i = tp_malloc(sizeof *t.i * (size_t)t.cap);
    t.j = tp_malloc(sizeof *t.j * (size_t)t.cap);
    t.x = tp_malloc(sizeof *t.x * (size_t)t.cap);
    SuiteSparse_long *Ap = tp_malloc(sizeof *Ap * (size_t)(m + 1));
    SuiteSparse_long *Ai = tp_malloc(sizeof *Ai * (size_t)t.cap);
    double *Ax = tp_malloc(sizeof *Ax * (size_t)t.cap);
    double *b = tp_calloc((size_t)m, sizeof *b), *sol = tp_calloc((size_t)m, sizeof *sol);
    void *sym = NULL, *num = NULL;
    SuiteSparse_long *qinit = NULL;
    int suspended = 0;
    int rc = TP_OK;
    if (!t.i || !t.j || !t.x || !Ap || !Ai || !Ax || !b || !sol) { rc = TP_ERR_NOMEM; goto out; }
    for (int q = 0; q < nb; q++) {
        int vi, vj;
        tp_hess_block_ij(H, q, &vi, &vj);
        for (int a = 0; a < 3; a++)
            for (int c = 0; c < 3; c++) {
                if (vi == vj && c < a) continue; /* the stored upper triangle, mirrored below */
                double v = blk[9L * q + 3 * a + c];
                long i = free_index(fv, 3 * vi + a), j = free_index(fv, 3 * vj + c);
                put(&t, i, j, v);
                if (i != j) put(&t, j, i, v);
            }
    }
    for (long k = 0; k < n; k++) put(&t, k, k, shift);
    for (int q = 0; q < r; q++) {
        double c;
        const double *u = tp_hess_lowrank(H, q, &c, NULL);
        for (int k = 0; k < 3 * nv; k++) {
            long i = free_index(fv, k);
            put(&t, i, n + q, u[k]);
            put(&t, n + q, i, u[k]);
        }
        put(&t, n + q, n + q, -1.0 / c);
    }
    for (int k = 0; k < 3 * nv; k++) {
        long i = free_index(fv, k);
        if (i < 0) continue;
        put(&t, i, m - 1, col[k]);
        put(&t, m - 1, i, row[k]);
        b[i] = rhs[k];
    }
    put(&t, m - 1, m - 1, d);
    b[m - 1] = rhs_l;
    for (long k = 0; k < t.n; k++)
        if (!isfinite(t.x[k])) {
            tp_error_set(TP_ERR_NUMERIC, "bordered solve: non-finite matrix entry (%ld, %ld)", (long)t.i[k], (long)t.j[k]);
            rc = TP_ERR_NUMERIC;
            goto out;
        }
    for (long k = 0; k < m; k++)
        if (!isfinite(b[k])) {
            tp_error_set(TP_ERR_NUMERIC, "bordered solve: non-finite right-hand side");
            rc = TP_ERR_NUMERIC;
            goto out;
        }
    double control[UMFPACK_CONTROL], info[UMFPACK_INFO];
    umfpack_dl_defaults(control);
    SuiteSparse_long st = umfpack_dl_triplet_to_col(m, m, t.n, t.i, t.j, t.x, Ap, Ai, Ax, NULL);
    free(t.i); free(t.j); free(t.x);
    t.i = t.j = NULL;
    t.x = NULL;
    const SuiteSparse_long *perm = H->L && H->L->Perm && (long)H->L->n == (long)n ? H->L->Perm : NULL;
    if (perm && !(qinit = tp_malloc(sizeof *qinit * (size_t)m))) { rc = TP_ERR_NOMEM; goto out; }
    if (perm) {
        for (long k = 0; k < n; k++) qinit[k] = perm[k];
        for (long k = n; k < m; k++) qinit[k] = k;
        control[UMFPACK_STRATEGY] = UMFPACK_STRATEGY_SYMMETRIC;
        control[UMFPACK_ORDERING] = UMFPACK_ORDERING_GIVEN;
    }
    if (st == UMFPACK_OK) st = umfpack_dl_qsymbolic(m, m, Ap, Ai, Ax, qinit, &sym, control, info);
    suspended = st == UMFPACK_OK ? tph_factor_suspend(H) : 0;
    if (st == UMFPACK_OK) st = umfpack_dl_numeric(Ap, Ai, Ax, sym, &num, control, info);
    if (st == UMFPACK_OK) tp_count("bordered.lu_nnz", (long)(info[UMFPACK_LNZ] + info[UMFPACK_UNZ]));
    if (st == UMFPACK_OK) st = umfpack_dl_solve(UMFPACK_A, Ap, Ai, Ax, sol, b, num, control, info);
    if (st != UMFPACK_OK) {
        tp_error_set(st == UMFPACK_ERROR_out_of_memory ? TP_ERR_NOMEM : TP_ERR_NUMERIC,
                     "bordered solve: UMFPACK status %ld%s", (long)st,
                     st == UMFPACK_WARNING_singular_matrix ? " (singular bordered matrix)" : "");
        rc = st == UMFPACK_ERROR_out_of_memory ? TP_ERR_NOMEM : TP_ERR_NUMERIC;
        goto out;
    }
    for (long k = 0; k < m; k++)
        if (!isfinite(sol[k])) {
            tp_error_set(TP_ERR_NUMERIC, "bordered solve: non-finite solution");
            rc = TP_ERR_NUMERIC;
            goto out;
        }
    for (int k = 0; k < 3 * nv; k++) {
        long i = free_index(fv, k);
        x[k] = i < 0 ? 0 : sol[i];
    }
    *xl = sol[m - 1];
out:
    if (num) umfpack_dl_free_numeric(&num);
    if (sym) umfpack_dl_free_symbolic(&sym);
    free(t.i); free(t.j); free(t.x); free(Ap); free(Ai); free(Ax); free(b); free(sol); free(qinit);
    if (suspended == 1) {
        int rr = tph_factor_resume(H);
        if (!rc) rc = rr;
    }
    tp_count("bordered.solves", 1);
    tp_time_add("linalg.bordered", tp_wtime() - t0);
    return rc;
}
