/* terms.h - private to src/model: the model object, the per-term kernels and
 * the small dense helpers they share.
 *
 * Every term follows one pattern. Energies are written per element into
 * M->ework[e] and summed by tp_model_sum (fixed blocks, partial sums added in
 * block order), so the value does not depend on the thread count. Gradients
 * and Hessian blocks are accumulated element by element over a vertex-
 * disjoint colouring: colours in sequence, the elements of one colour in
 * parallel. Two elements of one colour never touch the same gradient entry or
 * block, and every entry receives its contributions in colour order, so the
 * result is bitwise the same for any thread count.
 *
 * Kernels return TP_OK, or TP_ERR_NUMERIC (with tp_error_set naming the
 * smallest offending element) when an element is degenerate (zero-length
 * edge, zero-area triangle) or produces a non-finite value.
 *
 * A model serves one call at a time (its scratch arrays are shared).
 */
#ifndef TP_MODEL_TERMS_H
#define TP_MODEL_TERMS_H

#include "model/model.h"

#include <limits.h>
#include <math.h>

typedef struct tp_colour {
    int ncolour;
    int *order; /* element ids grouped by colour */
    int *cptr;  /* ncolour + 1 offsets into order */
} tp_colour;

struct tp_model {
    const tp_mesh *m;
    tp_model_params par;
    unsigned char *edge_lid; /* ne: 1 if both triangles of the edge are lid triangles */
    int nlt;                 /* number of lid triangles */
    int *lt;                 /* nlt: lid triangle ids (left lid first) */
    int *lt_vert;            /* 3 nlt: their vertices, for the colouring */
    tp_colour ce, ch, ct, clt; /* edges, hinges, all triangles, lid triangles */
    double *ework;           /* per-element energies, max(ne, nh, nt) */
    double *part;            /* partial sums of tp_model_sum */
    double *vec;             /* 3 nv scratch (low-rank vectors) */
    /* Hessian block indices, valid for the tp_hess `hc` with `hc_nblocks`:
     * edges (ii, jj, ij), triangles (3 diagonal, then pairs 01 02 12),
     * hinges (4 diagonal, then pairs 01 02 03 12 13 23). */
    const tp_hess *hc;
    int hc_nblocks;
    int *eblk, *tblk, *hblk;
    /* Roll generator (gauge.c), built on first use: for ring vertices the
     * previous and next vertex of the ring by angle and their angular gap. */
    int *roll_nb;            /* 2 nv (-1 for lid-interior vertices) */
    double *roll_dphi;       /* nv: chord factor 2 sin(gap / 2) */
};

/* Counter names: [0] energy, [1] grad, [2] hess, per term. */
extern const char *const tp_model_cnt[3][TP_NTERMS];

static inline int tp_model_active(const tp_model *M, int t)
{
    return (M->par.terms & TP_TERM_BIT(t)) != 0;
}

/* Deterministic sum of v[0..n-1] (fixed blocks, block order). */
double tp_model_sum(tp_model *M, const double *v, int n);
/* Records TP_ERR_NUMERIC for element `bad` of the kind `what` ("edge", ...). */
int tp_model_bad(const char *term, const char *what, int bad);
/* Adds the roll gauge term to H (gauge.c). */
int tp_model_add_gauge(tp_model *M, const double *x, tp_hess *H);

/* Per-term kernels: E receives the term's energy (the sign it enters E with). */
int tp_stretch_energy(tp_model *M, const double *x, double *E);
int tp_stretch_grad(tp_model *M, const double *x, double *g, double *E);
int tp_stretch_hess(tp_model *M, const double *x, double *blocks);

int tp_bend_energy(tp_model *M, const double *x, double *E);
int tp_bend_grad(tp_model *M, const double *x, double *g, double *E);
int tp_bend_hess(tp_model *M, const double *x, double *blocks);

/* V with positions relative to the centroid; dV/dx added times s. */
int tp_volume(tp_model *M, const double *x, double *V);
int tp_volume_grad(tp_model *M, const double *x, double s, double *g, double *V);
int tp_pressure_hess(tp_model *M, const double *x, double *blocks);

int tp_hands_energy(tp_model *M, const double *x, double *E);
int tp_hands_grad(tp_model *M, const double *x, double *g, double *E);
int tp_hands_hess(tp_model *M, const double *x, double *blocks);
int tp_hands_dtheta(tp_model *M, const double *x, double *dE, double *dg);

int tp_cm_energy(tp_model *M, const double *x, double *E);
int tp_cm_grad(tp_model *M, const double *x, double *g, double *E);
int tp_cm_hess(tp_model *M, tp_hess *H);

/* Target normal of lid (0 left, 1 right) at angle theta, and its theta-derivative. */
void tp_hands_target(int lid, double theta, double n0[3], double dn0[3]);

/* ---- one triangle's unit normal and its derivatives (normal.c) ----
 * Vertices x1, x2, x3; z = (x2 - x1) x (x3 - x1), A = |z|, n = z / A.
 * dz = sum_a e_a x dx_a with e_1 = x3 - x2, e_2 = x1 - x3, e_3 = x2 - x1. */
typedef struct tp_tri_geom {
    double e[3][3]; /* edge opposite each vertex */
    double n[3];
    double A;       /* |z| = twice the area */
} tp_tri_geom;

/* Returns 0 for a degenerate (A == 0 or non-finite) triangle. */
int tp_tri_geom_make(const double *x1, const double *x2, const double *x3, tp_tri_geom *t);
/* J = dn/dx_a = P [e_a]x / A, 3x3 row-major. */
void tp_tri_dn(const tp_tri_geom *t, int a, double J[9]);
/* g[a] += s d(c.n)/dx_a = s (w x e_a), w = P c / A. */
void tp_tri_grad_cn(const tp_tri_geom *t, const double c[3], double s, double g[3][3]);
/* Hl += s d2(c.n)/dx dx at constant c, on the local vertices loc[0..2] of a
 * row-major dense matrix with leading dimension ld. */
void tp_tri_hess_cn(const tp_tri_geom *t, const double c[3], double s, const int loc[3],
                    double *Hl, int ld);
/* Scatters the symmetric local matrix Hl (nloc vertices, ld = 3 nloc) into the
 * blocks: blk[0..nloc-1] diagonal, then the pairs P < Q in lexicographic order. */
void tp_scatter_local(double *blocks, const int *blk, const int *v, int nloc, const double *Hl);

/* ---- small vector helpers ---- */
static inline double tp_dot3(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static inline void tp_sub3(const double *a, const double *b, double *c)
{
    c[0] = a[0] - b[0];
    c[1] = a[1] - b[1];
    c[2] = a[2] - b[2];
}
static inline void tp_cross3(const double *a, const double *b, double *c)
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}
/* S = [a]x, the matrix with S y = a x y. */
static inline void tp_skew3(const double *a, double *S)
{
    S[0] = 0;     S[1] = -a[2]; S[2] = a[1];
    S[3] = a[2];  S[4] = 0;     S[5] = -a[0];
    S[6] = -a[1]; S[7] = a[0];  S[8] = 0;
}
/* C = A B (3x3 row-major). */
static inline void tp_mul33(const double *A, const double *B, double *C)
{
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            C[3 * r + c] = A[3 * r] * B[c] + A[3 * r + 1] * B[3 + c] + A[3 * r + 2] * B[6 + c];
}
/* C = A^T B (3x3 row-major). */
static inline void tp_mul33tn(const double *A, const double *B, double *C)
{
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            C[3 * r + c] = A[r] * B[c] + A[3 + r] * B[3 + c] + A[6 + r] * B[6 + c];
}

#endif
