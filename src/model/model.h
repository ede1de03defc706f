/* model.h - the energy E(x; theta, p) of NOTES.md section 1 and its exact
 * gradient and Hessian:
 *   E = E_s + E_b - p V + E_tau + E_cm
 * Only the terms set in params.terms are evaluated or assembled; every term
 * counts its calls ("stretch.energy", "stretch.grad", "stretch.hess", ...)
 * and declares its counters at model creation so that switched-off terms
 * show zero calls.
 *
 * Lid targets (mesh.h conventions; both tilt by theta in the y-z plane so
 * the tube bends symmetrically with its inner side at y < 0):
 *   n0_left  = (0, -sin theta, -cos theta),  n0_right = (0, -sin theta, cos theta).
 * E_tau = ktau * sum_{lid triangles t} (1 - n_t . n0_lid(t)).
 * E_cm  = kcm/2 * [(Cx_l - Cx_r)^2 + (Cy_l - Cy_r)^2], C = mean of a lid's
 * vertices: a rank-2 Hessian k_cm a a^T per direction, added as low-rank terms.
 *
 * Assembly is parallel over elements with a greedy colouring (no two
 * elements of a colour share a vertex), colours in sequence: the result is
 * bitwise identical for any thread count.
 */
#ifndef TP_MODEL_H
#define TP_MODEL_H

#include "linalg/linalg.h"
#include "mesh/mesh.h"

enum { TP_TERM_STRETCH = 0, TP_TERM_BEND, TP_TERM_PRESSURE, TP_TERM_HANDS, TP_TERM_CM, TP_NTERMS };
#define TP_TERM_BIT(t) (1u << (t))
extern const char *const tp_term_names[TP_NTERMS]; /* "stretch","bend","pressure","hands","cm" */

typedef struct tp_model_params {
    double ks, kb;        /* spring and hinge constants (internal units) */
    double p;             /* pressure (internal units, Y = R0 = 1) */
    double ktau, kcm;     /* virtual hands and lid alignment constants */
    double theta;         /* lid target tilt angle (radians) */
    double lid_factor;    /* multiplies ks and kb of lid-interior edges and hinges */
    int rim_stiff;        /* 0: rim hinges free (reference code); 1: stiffness kb */
    unsigned terms;       /* TP_TERM_BIT mask of active terms */
    int gauge_rotation;   /* 1: add the roll gauge term (gauge.c) to the Hessian
                             at every theta; never to E or g */
} tp_model_params;

typedef struct tp_model tp_model;

tp_model *tp_model_create(const tp_mesh *m, const tp_model_params *par);
void tp_model_free(tp_model **M);
tp_model_params *tp_model_params_of(tp_model *M); /* mutable: theta, p change along a run */
const tp_mesh *tp_model_mesh(const tp_model *M);

/* Energy; term[] (may be NULL) receives each term's value (p V enters as -pV). */
double tp_model_energy(tp_model *M, const double *x, double term[TP_NTERMS]);
/* Gradient (3 nv, overwritten); returns the energy, term[] as above. */
double tp_model_gradient(tp_model *M, const double *x, double *g, double term[TP_NTERMS]);
/* Zeroes H and assembles the Hessian blocks and low-rank terms at x. */
int tp_model_hessian(tp_model *M, const double *x, tp_hess *H);
/* Partial derivatives with respect to the load parameters at fixed x:
 * dE/dtheta (scalar) and d(grad E)/dtheta (3 nv); d(grad E)/dp = -dV/dx. */
double tp_model_dE_dtheta(tp_model *M, const double *x);
void tp_model_dgrad_dtheta(tp_model *M, const double *x, double *dg);
void tp_model_dgrad_dp(tp_model *M, const double *x, double *dg);
/* Removes from g (3 nv, zero at the fixed vertex f) its component along the
 * roll generator at x (gauge.c), where the gauge is on: the continuation's
 * equilibria are equilibria modulo the roll. */
int tp_model_unroll(tp_model *M, const double *x, int f, double *g);

/* Greedy vertex-disjoint colouring of nelem elements of k vertices each
 * (elem[k*e + a]). Fills order (nelem, element ids grouped by colour) and
 * cptr (ncolour + 1 offsets into order); returns ncolour or -1 on error.
 * Deterministic. */
int tp_colouring(int nelem, int k, const int *elem, int stride, int nv, int **order, int **cptr);

#endif
