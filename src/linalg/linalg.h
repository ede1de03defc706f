/* linalg.h - the Hessian: a fixed block-sparse pattern, its CHOLMOD
 * factorization (analyze once, factorize many; MUMPS's LDL^T where the
 * Cholesky factor cannot be made definite), low-rank terms applied by
 * Sherman-Morrison-Woodbury, inertia, and the ARPACK shift-invert driver.
 *
 * The matrix represented is, on the full 3 nv coordinates,
 *     H = sum of 3x3 blocks (pattern: diagonal, mesh edges, hinge-opposite
 *         pairs) + sum_r c_r u_r u_r^T
 * restricted to the free coordinates: the 3 coordinates of one vertex (the
 * "fixed vertex") are removed, which takes the three translation zero modes
 * out without changing any equilibrium (the energy is translation invariant,
 * so the total force vanishes and the force on the removed vertex is minus
 * the sum of the others: zero when they are zero).
 *
 * Block storage: block b covers rows 3i..3i+2 and columns 3j..3j+2 with
 * i <= j, stored row-major as 9 doubles. A term adding a block for (i, j) with
 * i > j adds its transpose to block (j, i). Diagonal blocks are stored full.
 */
#ifndef TP_LINALG_H
#define TP_LINALG_H

#include "mesh/mesh.h"

typedef struct tp_hess tp_hess;

/* The threads OpenBLAS (the factorizations' BLAS) runs with. */
int tp_blas_threads(void);

/* CHOLMOD's supernodal amalgamation (Common->nrelax) as the analysis sets it
 * (factor.c): supernodes of up to 16 columns merge whatever zeros they add,
 * up to 64 and 256 columns within zrelax's bounds (CHOLMOD's defaults 4, 16,
 * 48 and its zrelax kept). Larger supernodes run BLAS-3 longer: at 113k
 * vertices the LL^T is 1.14 times faster for 5% more memory
 * (docs/DECISIONS.md, "Larger supernodes"). */
enum { TP_NRELAX_0 = 16, TP_NRELAX_1 = 64, TP_NRELAX_2 = 256 };

enum { TP_FACTOR_LLT = 0,   /* supernodal Cholesky of the sparse part plus a few
                               one-vertex terms that SMW takes back out ("lifts",
                               factor.c): the exact inertia and a usable factorization
                               of any nonsingular H; where the lifts do not make the
                               sparse part definite (an unstable branch), MUMPS's
                               pivoted LDL^T (ldlt.c, "hess.ldlt_fallback"), which
                               gives both as well */
       TP_FACTOR_LDLT = 1,  /* MUMPS's LDL^T alone (1.5 LL^Ts): the inertia and the solves */
       TP_FACTOR_LLT_ONLY = 2, /* one LLT of the sparse part with the roll lift only:
                                  neither coordinate lifts nor LDL^T when that is not
                                  posdef (then posdef = 0, neg = -1), the exact inertia
                                  when it is: for callers that only need a definite
                                  matrix, such as shifted Newton's trials and the
                                  eigen-solver's shift */
       TP_FACTOR_LLT_TRY = 3,    /* TP_FACTOR_LLT's lifted LLT, new lifts included, but no
                                    LDL^T: posdef = 0, neg = -1 when the lifts do not
                                    make it definite (shifted Newton's probe of H) */
       TP_FACTOR_LLT_KEPT = 5 }; /* one LLT with the roll lift and the coordinate lifts kept
                                    from earlier factorizations, none added, no LDL^T:
                                    TP_FACTOR_LLT_ONLY's price, but it answers for H (exact
                                    inertia when it completes) wherever the kept lifts make
                                    the sparse part definite (shifted Newton between probes) */

typedef struct tp_factor_info {
    int posdef;     /* 1 if H + shift I (restricted) is positive definite */
    int neg;        /* number of negative eigenvalues of H + shift I; -1 if unknown (LLT failed) */
    long nnzL;      /* nonzeros of the factor */
    int minor;      /* failing column of a non-posdef LLT, else n */
} tp_factor_info;

/* Builds the block pattern from the mesh (diagonal, edges, hinge-opposite
 * pairs), the CSC pattern of the free coordinates and its CHOLMOD symbolic
 * analysis. max_rank bounds the number of low-rank terms. */
tp_hess *tp_hess_create(const tp_mesh *m, int fixed_vertex, int max_rank);
void tp_hess_free(tp_hess **H);

int tp_hess_n(const tp_hess *H);            /* free coordinates: 3 nv - 3 */
int tp_hess_fixed_vertex(const tp_hess *H);
int tp_hess_nblocks(const tp_hess *H);
/* Index of block (i, j), i <= j, or -1 if (i, j) is not in the pattern. */
int tp_hess_block_index(const tp_hess *H, int i, int j);
double *tp_hess_blocks(tp_hess *H);         /* 9 * nblocks values */
/* The vertices (i <= j) of block b; its entry (a, c) is blocks[9 b + 3 a + c]. */
void tp_hess_block_ij(const tp_hess *H, int b, int *i, int *j);
void tp_hess_zero(tp_hess *H);              /* blocks and low-rank terms */
/* H += c u u^T, u of length 3 nv (copied). gauge = 1 marks a term that fixes
 * a gauge mode rather than physics (reported separately, deflated in eigen
 * solves). Returns TP_OK or TP_ERR_INTERNAL when max_rank is exceeded. */
int tp_hess_add_lowrank(tp_hess *H, const double *u, double c, int gauge);
/* The low-rank terms held: their number, and term r's vector (3 nv, full
 * coordinates; NULL if r is out of range) with its c and gauge flag. */
int tp_hess_rank(const tp_hess *H);
const double *tp_hess_lowrank(const tp_hess *H, int r, double *c, int *gauge);

/* Factors H + shift I on the free coordinates (values copied from the
 * blocks into the CSC matrix, then CHOLMOD numeric factorization). With
 * low-rank terms, the sparse part A is factored and the inertia of the full
 * matrix follows from Haynsworth's additivity:
 *   neg(A + U C U^T) = neg(A) + pos(C^-1 + U^T A^-1 U) - rank.
 * Returns TP_OK whenever the factorization ran (posdef or not, see info);
 * an error only for memory/internal failures. */
int tp_hess_factor(tp_hess *H, double shift, int mode, tp_factor_info *info);
/* What a factorization carries over from the earlier ones (factor.c): the
 * coordinate lifts kept and whether the last TP_FACTOR_LLT fell back. It decides the next factorization's path (how
 * many LL^T attempts, with which lifts), hence its round-off, so a resumed
 * run restores it (checkpoint.h) to repeat the uninterrupted run's
 * factorizations. A lift is k e e^T on free coordinate base + dir. */
#define TP_HESS_MEMORY_LIFTS 8
typedef struct tp_hess_memory {
    int nlift, fell_back;
    int base[TP_HESS_MEMORY_LIFTS], dir[TP_HESS_MEMORY_LIFTS];
    double k[TP_HESS_MEMORY_LIFTS];
} tp_hess_memory;
void tp_hess_memory_get(const tp_hess *H, tp_hess_memory *m);
/* TP_ERR_INPUT, naming the field, when m does not fit H (count, coordinate
 * range, a base not a vertex's first coordinate, k not finite and > 0,
 * fell_back not 0 or 1); H is then unchanged. */
int tp_hess_memory_set(tp_hess *H, const tp_hess_memory *m);
/* 1 if the factorization in place is of H + shift I (this shift exactly),
 * positive definite, with the roll lift alone: what TP_FACTOR_LLT_ONLY at
 * that shift gives, and what TP_FACTOR_LLT gives there too, up to the
 * coordinate lifts an earlier factorization may have left (factor.c). A
 * caller that needs H + shift I factored and definite can use it as it is
 * (the continuation's describe, after the eigen-solve). */
int tp_hess_definite_at(const tp_hess *H, double shift);
/* Solves (H + shift I) x = b with the last factorization (SMW for the
 * low-rank part). b and x have length 3 nv; the fixed vertex's entries of b
 * are ignored and those of x set to 0. x may alias b. */
int tp_hess_solve(tp_hess *H, const double *b, double *x);
/* y = H x over the full 3 nv coordinates (blocks + low-rank, no shift). */
void tp_hess_matvec(const tp_hess *H, const double *x, double *y);
/* Writes the free-coordinate matrix (blocks + low rank expanded densely only
 * if rank 0; otherwise the sparse part and the low-rank vectors in a second
 * file path.lowrank) in MatrixMarket coordinate symmetric format. */
int tp_hess_write_mm(const tp_hess *H, const char *path);

/* The bordered system [H + shift I, col; row^T, d] [x; xl] = [rhs; rhs_l]
 * (vectors of length 3 nv, full coordinates; the fixed vertex's entries are
 * ignored and x's set to 0) by sparse LU of the extended matrix with the
 * low-rank terms as extra rows and columns (bordered.c): correct where H
 * itself is singular, as at a fold. Uses the current blocks and low-rank
 * terms, not the last factorization, which it leaves in place: its values
 * are released during the LU and refactored after it, the same factor bit
 * for bit. */
int tp_hess_bordered_solve(tp_hess *H, double shift, const double *col, const double *row, double d,
                           const double *rhs, double rhs_l, double *x, double *xl);

/* The k smallest eigenpairs of H (full matrix including low-rank terms) by
 * ARPACK dsaupd/dseupd in shift-invert mode around sigma, with the vectors of
 * `defl` (ndefl columns of length 3 nv, orthonormalised inside) projected
 * out. warm (length 3 nv, may be NULL) starts the iteration. evals ascending;
 * evecs (k x 3 nv, may be NULL) unit vectors on the full coordinates (fixed
 * vertex 0). Returns the number converged (< k means ARPACK did not converge
 * all; reported by the caller) or a negative error code. The vectors of
 * gauge-marked low-rank terms are deflated as well. Side effect: H is
 * refactored as H - sigma I, overwriting the caller's last factorization.
 * ARPACK is not thread-safe: one eigen-solve at a time per process. */
typedef struct tp_eig_opts { int k; double sigma; double tol; int maxiter; int ncv; } tp_eig_opts;
int tp_eigs_smallest(tp_hess *H, const tp_eig_opts *o, const double *defl, int ndefl,
                     const double *warm, double *evals, double *evecs);

/* H's negative curvatures reflected (flip.c): the k smallest eigenpairs
 * (tp_eigs_smallest at sigma = -shift, tolerance tol, warm start warm; ev
 * k eigenvalues of H ascending, V k x 3 nv), a low-rank term c v_i v_i^T
 * for each with mu_i = lambda_i + shift < 0, c = |shift| - 2 mu_i (P's
 * eigenvalue |mu_i| + |shift| there; *nflip of them, added after H's own
 * terms), then H + shift I factored with them (TP_FACTOR_LLT, *fi: posdef
 * says whether the flip made it definite). H must have room for k more
 * low-rank terms (tp_hess_create's max_rank); they stay until the next
 * tp_hess_zero (assembly). Returns the eigenpairs converged, or a negative
 * error code. */
int tp_hess_flip(tp_hess *H, double shift, int k, double tol, const double *warm, double *ev, double *V,
                 int *nflip, tp_factor_info *fi);

#endif
