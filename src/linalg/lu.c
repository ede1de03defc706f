/* lu.c - UMFPACK's LU of the lifted sparse part B = A + K, for the solves
 * that need no inertia (TP_FACTOR_SOLVE, factor.c) where the lifted LL^T
 * does not complete: an unstable branch, whose negative modes coordinate
 * lifts do not clear. The alternative there, CHOLMOD's simplicial LDL^T,
 * runs at about 1 GFlop/s (10-16 LL^Ts at 2-4e4 vertices, and the ratio
 * grows with N); UMFPACK's multifrontal LU runs on BLAS-3 fronts. It gives
 * no inertia (pivoting by magnitude breaks Sylvester's law), only a
 * backward-stable factor of any nonsingular B, which smw.c then uses as it
 * uses a Cholesky factor (the SMW formulas hold for any A).
 *
 * B's pattern is fixed, so the full (both-triangle) CSC that UMFPACK wants
 * is built once from the upper CSC of hess.c, with a map from each of its
 * entries to A's values; the symbolic analysis is done once too, with the
 * symmetric strategy (diagonal pivots preferred) and, as column order, the
 * fill-reducing permutation CHOLMOD chose for the LL^T (METIS from about
 * 1e4 vertices, bench item 3). Each factorization refills the values and
 * runs the numeric phase.
 *
 * Timer "linalg.lu" (the numeric factorizations, inside linalg.factor).
 *
 * Failure modes: out of memory (TP_ERR_NOMEM); UMFPACK's errors
 * (TP_ERR_INTERNAL with its status); a singular B is not an error: *ok = 0,
 * and the factorization is unusable.
 */
#include "linalg/hess_impl.h"

#include <stdlib.h>
#include <string.h>
#include <umfpack.h>

/* The full pattern of the symmetric A (upper CSC: rows <= column, sorted),
 * column c holding its upper entries, then the entries (c, j) of the
 * columns j > c in ascending j: sorted, as UMFPACK asks. */
static int build_pattern(tp_hess *H)
{
    const int n = H->n;
    const SuiteSparse_long *Ap = H->A->p, *Ai = H->A->i;
    const long nnz = (long)Ap[n];
    SuiteSparse_long *cnt = calloc((size_t)n + 1, sizeof *cnt);
    H->lu_p = malloc(sizeof(SuiteSparse_long) * ((size_t)n + 1));
    H->lu_i = malloc(sizeof(SuiteSparse_long) * (size_t)(2 * nnz));
    H->lu_src = malloc(sizeof(long) * (size_t)(2 * nnz));
    H->lu_x = malloc(sizeof(double) * (size_t)(2 * nnz));
    if (!cnt || !H->lu_p || !H->lu_i || !H->lu_src || !H->lu_x) {
        free(cnt);
        tp_error_set(TP_ERR_NOMEM, "hess: out of memory for the LU's pattern");
        return TP_ERR_NOMEM;
    }
    for (int c = 0; c < n; c++)
        for (SuiteSparse_long p = Ap[c]; p < Ap[c + 1]; p++) {
            cnt[c]++;
            if (Ai[p] != c) cnt[Ai[p]]++;
        }
    H->lu_p[0] = 0;
    for (int c = 0; c < n; c++) H->lu_p[c + 1] = H->lu_p[c] + cnt[c];
    for (int c = 0; c < n; c++) cnt[c] = H->lu_p[c];
    for (int c = 0; c < n; c++) /* the upper entries first, in their order */
        for (SuiteSparse_long p = Ap[c]; p < Ap[c + 1]; p++) {
            H->lu_i[cnt[c]] = Ai[p];
            H->lu_src[cnt[c]++] = (long)p;
        }
    for (int c = 0; c < n; c++) /* then the mirrored ones, columns ascending */
        for (SuiteSparse_long p = Ap[c]; p < Ap[c + 1]; p++) {
            const SuiteSparse_long r = Ai[p];
            if (r == c) continue;
            H->lu_i[cnt[r]] = c;
            H->lu_src[cnt[r]++] = (long)p;
        }
    free(cnt);
    return TP_OK;
}

static int umf_error(const char *what, int status)
{
    int code = status == UMFPACK_ERROR_out_of_memory ? TP_ERR_NOMEM : TP_ERR_INTERNAL;
    tp_error_set(code, "hess: umfpack %s failed (status %d)", what, status);
    return code;
}

int tph_lu_factor(tp_hess *H, int *ok)
{
    const double t0 = tp_wtime();
    *ok = 0;
    int rc = TP_OK;
    if (!H->lu_p && (rc = build_pattern(H)) != TP_OK) return rc;
    const double *Ax = H->A->x;
    const long nz = (long)H->lu_p[H->n];
    for (long p = 0; p < nz; p++) H->lu_x[p] = Ax[H->lu_src[p]];
    double control[UMFPACK_CONTROL], info[UMFPACK_INFO];
    umfpack_dl_defaults(control);
    control[UMFPACK_STRATEGY] = UMFPACK_STRATEGY_SYMMETRIC;
    control[UMFPACK_IRSTEP] = 0; /* smw.c checks and refines against the exact operator */
    if (!H->lu_sym) {
        const cholmod_factor *L = H->L[TP_FACTOR_LLT];
        SuiteSparse_long *q = NULL;
        if (L && L->Perm) {
            control[UMFPACK_ORDERING] = UMFPACK_ORDERING_GIVEN;
            q = L->Perm;
        }
        SuiteSparse_long st = umfpack_dl_qsymbolic(H->n, H->n, H->lu_p, H->lu_i, H->lu_x, q, &H->lu_sym, control, info);
        if (st != UMFPACK_OK) return umf_error("symbolic", (int)st);
    }
    if (H->lu_num) umfpack_dl_free_numeric(&H->lu_num);
    SuiteSparse_long st = umfpack_dl_numeric(H->lu_p, H->lu_i, H->lu_x, H->lu_sym, &H->lu_num, control, info);
    if (st == UMFPACK_WARNING_singular_matrix) return TP_OK;
    if (st != UMFPACK_OK) return umf_error("numeric", (int)st);
    H->lu_nnz = info[UMFPACK_LNZ] + info[UMFPACK_UNZ];
    *ok = 1;
    tp_time_add("linalg.lu", tp_wtime() - t0);
    return TP_OK;
}

int tph_lu_solve(tp_hess *H, const double *b, int ncol, double *x)
{
    double control[UMFPACK_CONTROL], info[UMFPACK_INFO];
    umfpack_dl_defaults(control);
    control[UMFPACK_IRSTEP] = 0;
    for (int j = 0; j < ncol; j++) {
        const size_t o = (size_t)H->n * j;
        SuiteSparse_long st = umfpack_dl_solve(UMFPACK_A, H->lu_p, H->lu_i, H->lu_x, x + o, b + o, H->lu_num,
                                               control, info);
        if (st != UMFPACK_OK) return umf_error("solve", (int)st);
    }
    return TP_OK;
}

void tph_lu_release(tp_hess *H)
{
    if (H->lu_num) umfpack_dl_free_numeric(&H->lu_num);
}

void tph_lu_free(tp_hess *H)
{
    if (H->lu_num) umfpack_dl_free_numeric(&H->lu_num);
    if (H->lu_sym) umfpack_dl_free_symbolic(&H->lu_sym);
    free(H->lu_p); free(H->lu_i); free(H->lu_src); free(H->lu_x);
    H->lu_p = H->lu_i = NULL;
    H->lu_src = NULL;
    H->lu_x = NULL;
}
