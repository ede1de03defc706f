/* hess_impl.h - the inside of tp_hess, private to src/linalg: shared by the
 * three files that implement the object and by no other module (they see
 * tp_hess only through linalg.h).
 *
 *   hess.c    the pattern (block CSR, the CSC of the free coordinates and
 *             its map to the blocks), storage, accessors, the low-rank
 *             terms' store, the full-coordinate product, MatrixMarket;
 *   factor.c  A's values, the CHOLMOD factorizations, the lifted LL^T and
 *             the inertia by Haynsworth's additivity;
 *   ldlt.c    MUMPS's LDL^T of the lifted sparse part, where the lifted
 *             LL^T fails (an unstable branch) or TP_FACTOR_LDLT asks;
 *   smw.c     the low-rank columns (the model's terms and the lifts) by
 *             Sherman-Morrison-Woodbury: capacitance, deflation of A's
 *             near-null space, the solve and its residual refinement.
 *
 * What they rely on of each other. The CSC A (stype 1, sorted rows, the
 * diagonal entry last in each column) has the pattern fixed by
 * tp_hess_create; its values are those of factor.c's last fill (shift and
 * active lifts included), which smw.c's products and solves use as they
 * are. mode/usable describe the last factorization, and the SMW data (r0,
 * ns, r, Uf, W, S, ipiv, cf, mu) belong to it: tph_smw_setup writes them,
 * tp_hess_solve reads them.
 *
 * Failure modes: none here (declarations only); see each function.
 */
#ifndef TP_HESS_IMPL_H
#define TP_HESS_IMPL_H

#include "linalg/linalg.h"

#include <cholmod.h>

#define TP_LIFT_MAX 8   /* coordinate lifts remembered: a few negative modes */

/* One term k w w^T of K: w a unit vector on the three free coordinates
 * base, base + 1, base + 2 of one vertex (its diagonal block: in the
 * pattern), k > 0. */
typedef struct { int base; double w[3], k; } tph_lift;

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
    tph_lift lifts[TP_LIFT_MAX], act[TP_LIFT_MAX + 1];
    int fell_back;          /* the last TP_FACTOR_LLT ended in LDL^T, H indefinite */
    double anorm0;          /* ||A||_1 without the lifts */
    int cap;                /* SMW columns allocated in Uf, W (Qw: cap / 2) */

    cholmod_common cc;
    cholmod_sparse *A;
    cholmod_factor *L;      /* the supernodal LL^T (analysed on first use) */
    double lnz;
    int lnz_reported;

    /* the LDL^T (ldlt.c): MUMPS's instance, nnz of its last factor */
    struct tph_ldl *ldl;
    double ldl_nnz;

    /* the last factorization */
    int mode;               /* factor holding A's factorization: TP_FACTOR_LLT
                               (CHOLMOD's L) or TP_FACTOR_LDLT (MUMPS), -1 none */
    int usable;             /* solves allowed */
    double shift;           /* its shift */
    int posdef;             /* H + shift I found positive definite */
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

/* The free index of vertex v: the fixed vertex's three coordinates are
 * removed, so free coordinate 3 v' + a belongs to v' = v - (v > fixed). */
static inline int tph_free_index(const tp_hess *H, int v) { return v - (v > H->fv); }

/* smw.c: W = A^-1 U, S = C^-1 + U^T W over the model's low-rank terms and
 * the active lifts (A as factor.c last filled and factored it); the inertia
 * of S (*posS, *zeroS: for Haynsworth) and, unless S is singular, the SMW
 * data, deflated when A is nearly singular along U. */
int tph_smw_setup(tp_hess *H, int *posS, int *zeroS);

/* factor.c: where the last factorization is a completed LL^T or an LDL^T
 * (usable or not), release its numeric values (CHOLMOD's, or MUMPS's
 * instance) and return 1; the symbolic analysis, A's values, the lifts and
 * the SMW data stay. A failed LL^T's values are released with nothing to
 * restore: 2. Else 0. After 1, resume refactors the same A into the same
 * factor, bit for bit. For a large transient such as bordered.c's LU. */
int tph_factor_suspend(tp_hess *H);
int tph_factor_resume(tp_hess *H);

/* ldlt.c: MUMPS's LDL^T of H->A as filled, in the order perm (CHOLMOD's
 * Perm of the LL^T, or NULL); *ok = 0: singular (no solve), else *neg =
 * neg(B). Release ends the instance (frees its factor); free ends it all. */
int tph_ldl_factor(tp_hess *H, const SuiteSparse_long *perm, int *ok, int *neg);
int tph_ldl_solve(tp_hess *H, const double *b, int ncol, double *x);
void tph_ldl_release(tp_hess *H);
void tph_ldl_free(tp_hess *H);

#endif
