/* ldlt.c - MUMPS's multifrontal LDL^T of the lifted sparse part B = A + K
 * (factor.c), where the lifted LL^T does not complete: an unstable branch,
 * whose negative modes coordinate lifts do not clear. MUMPS (SYM = 2:
 * symmetric indefinite) pivots with 1x1 and 2x2 pivots under a threshold
 * test and runs its fronts on BLAS-3, so the factor is backward stable and
 * costs 1.5 supernodal LL^Ts (bench item 14), where
 * CHOLMOD's simplicial LDL^T without pivoting ran at about 1 GFlop/s (149 s
 * against 6.2 s at 113k vertices) and UMFPACK's LU, 3.7 LL^Ts, gave no
 * inertia. By Sylvester's law of inertia the number of negative pivots
 * (INFOG(12), of D's 1x1 and 2x2 blocks) is neg(B); factor.c adds the
 * low-rank side by Haynsworth's additivity.
 *
 * The pattern of B is fixed: the coordinate entries (1-based rows and
 * columns of the upper CSC of hess.c) are built once and MUMPS reads the
 * values straight from A's array. The pivot order is the fill-reducing
 * permutation CHOLMOD chose for the LL^T (METIS from about 1e4 vertices,
 * bench item 3), given to MUMPS (ICNTL(7) = 1), so the two factors have
 * the same fill before MUMPS delays pivots. Null-pivot detection (ICNTL(24)
 * = 1) reports a singular B: then *ok = 0 and the factorization is
 * unusable, as for a zero pivot.
 *
 * Memory. At 1e5 vertices the factor is about 1 GB. MUMPS 5.5 cannot free
 * its factor and keep its analysis (JOB = -4 came later), so releasing the
 * factor ends the instance; the next factorization analyses again, from
 * the given order (a symbolic pass, small against the numeric one: the
 * timer linalg.ldlt_analysis shows it). When MUMPS finds its estimated
 * workspace too small (delayed pivots), the factorization is repeated with
 * twice the relaxation ICNTL(14), at most TPH_LDL_GROW times.
 *
 * Timers "linalg.ldlt" (the numeric factorizations, inside linalg.factor)
 * and "linalg.ldlt_analysis"; counter "hess.ldlt_regrow" (a repeat with a
 * larger workspace).
 *
 * Failure modes: out of memory (TP_ERR_NOMEM: the pattern, or MUMPS's
 * INFO(1) = -13); a workspace still too small after the repeats, and any
 * other MUMPS error (TP_ERR_INTERNAL naming INFO(1) and INFO(2)); a
 * singular B is not an error (*ok = 0).
 */
#include "linalg/hess_impl.h"

#include <dmumps_c.h>
#include <stdlib.h>
#include <string.h>

#define TPH_LDL_COMM_WORLD (-987654) /* MUMPS's "use MPI_COMM_WORLD": the sequential library */
#define TPH_LDL_GROW 4

struct tph_ldl {
    DMUMPS_STRUC_C id;
    int live;          /* id initialised (JOB = -1) and analysed (JOB = 1) */
    int factored;      /* a factor is held (JOB = 2 succeeded) */
    int *irn, *jcn, *perm;
};

static int mumps_error(const char *what, const DMUMPS_STRUC_C *id)
{
    int code = id->info[0] == -13 ? TP_ERR_NOMEM : TP_ERR_INTERNAL;
    tp_error_set(code, "hess: MUMPS %s failed (INFO(1) = %d, INFO(2) = %d)", what, id->info[0], id->info[1]);
    return code;
}

static void call(struct tph_ldl *L, int job)
{
    L->id.job = job;
    dmumps_c(&L->id);
}

static void terminate(struct tph_ldl *L)
{
    if (L->live) call(L, -2);
    L->live = L->factored = 0;
}

/* The coordinate pattern of B (1-based) and the inverse of CHOLMOD's
 * permutation (MUMPS's PERM_IN(i) is the position of variable i). */
static int build(tp_hess *H, const SuiteSparse_long *perm)
{
    struct tph_ldl *L = calloc(1, sizeof *L);
    const int n = H->n;
    const SuiteSparse_long *Ap = H->A->p, *Ai = H->A->i;
    const long nnz = (long)Ap[n];
    if (L) {
        L->irn = malloc(sizeof(int) * (size_t)nnz);
        L->jcn = malloc(sizeof(int) * (size_t)nnz);
        L->perm = perm ? malloc(sizeof(int) * (size_t)n) : NULL;
    }
    if (!L || !L->irn || !L->jcn || (perm && !L->perm)) {
        if (L) { free(L->irn); free(L->jcn); free(L->perm); }
        free(L);
        tp_error_set(TP_ERR_NOMEM, "hess: out of memory for the LDL^T's pattern");
        return TP_ERR_NOMEM;
    }
    for (int c = 0; c < n; c++)
        for (SuiteSparse_long p = Ap[c]; p < Ap[c + 1]; p++) {
            L->irn[p] = (int)Ai[p] + 1;
            L->jcn[p] = c + 1;
        }
    if (perm)
        for (int k = 0; k < n; k++) L->perm[perm[k]] = k + 1;
    H->ldl = L;
    return TP_OK;
}

/* JOB = -1 and JOB = 1: an instance, silent, analysed in the given order. */
static int start(tp_hess *H)
{
    struct tph_ldl *L = H->ldl;
    const double t0 = tp_wtime();
    memset(&L->id, 0, sizeof L->id);
    L->id.par = 1;
    L->id.sym = 2;
    L->id.comm_fortran = TPH_LDL_COMM_WORLD;
    call(L, -1);
    if (L->id.info[0] < 0) return mumps_error("initialisation", &L->id);
    L->live = 1;
    L->id.icntl[0] = L->id.icntl[1] = L->id.icntl[2] = -1; /* no output: errors come back as codes */
    L->id.icntl[3] = 0;
    if (L->perm) {
        L->id.icntl[6] = 1; /* ICNTL(7): the given order */
        L->id.perm_in = L->perm;
    }
    L->id.icntl[23] = 1; /* ICNTL(24): detect null pivots */
    L->id.n = H->n;
    L->id.nnz = (MUMPS_INT8)((const SuiteSparse_long *)H->A->p)[H->n];
    L->id.irn = L->irn;
    L->id.jcn = L->jcn;
    L->id.a = (double *)H->A->x;
    call(L, 1);
    tp_time_add("linalg.ldlt_analysis", tp_wtime() - t0);
    if (L->id.info[0] < 0) {
        int rc = mumps_error("analysis", &L->id);
        terminate(L);
        return rc;
    }
    return TP_OK;
}

int tph_ldl_factor(tp_hess *H, const SuiteSparse_long *perm, int *ok, int *neg)
{
    *ok = 0;
    *neg = -1;
    int rc = TP_OK;
    if (!H->ldl && (rc = build(H, perm)) != TP_OK) return rc;
    struct tph_ldl *L = H->ldl;
    if (!L->live && (rc = start(H)) != TP_OK) return rc;
    const double t0 = tp_wtime();
    L->factored = 0;
    L->id.a = (double *)H->A->x;
    for (int g = 0;; g++) {
        call(L, 2);
        const int e = L->id.info[0];
        if (e >= 0) break;
        if (e == -10) return TP_OK; /* numerically singular */
        if ((e == -8 || e == -9 || e == -14 || e == -15 || e == -17 || e == -20) && g < TPH_LDL_GROW) {
            L->id.icntl[13] = 2 * (L->id.icntl[13] > 0 ? L->id.icntl[13] : 20); /* ICNTL(14) */
            tp_count("hess.ldlt_regrow", 1);
            continue;
        }
        rc = mumps_error("factorization", &L->id);
        terminate(L);
        return rc;
    }
    L->factored = 1;
    const int ef = L->id.infog[28]; /* INFOG(29): entries of the factor, millions if negative */
    H->ldl_nnz = ef < 0 ? -1e6 * ef : (double)ef;
    tp_time_add("linalg.ldlt", tp_wtime() - t0);
    if (L->id.infog[27] > 0) return TP_OK; /* INFOG(28): null pivots, B singular */
    *ok = 1;
    *neg = L->id.infog[11]; /* INFOG(12): negative pivots */
    return TP_OK;
}

int tph_ldl_solve(tp_hess *H, const double *b, int ncol, double *x)
{
    struct tph_ldl *L = H->ldl;
    if (!L || !L->factored) {
        tp_error_set(TP_ERR_INTERNAL, "hess: LDL^T solve without a factor");
        return TP_ERR_INTERNAL;
    }
    if (x != b) memcpy(x, b, sizeof(double) * (size_t)H->n * (size_t)ncol);
    L->id.rhs = x;
    L->id.nrhs = ncol;
    L->id.lrhs = H->n;
    call(L, 3);
    if (L->id.info[0] < 0) return mumps_error("solve", &L->id);
    return TP_OK;
}

void tph_ldl_release(tp_hess *H)
{
    if (H->ldl) terminate(H->ldl);
}

void tph_ldl_free(tp_hess *H)
{
    struct tph_ldl *L = H->ldl;
    if (!L) return;
    terminate(L);
    free(L->irn); free(L->jcn); free(L->perm);
    free(L);
    H->ldl = NULL;
}
