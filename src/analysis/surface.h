/* surface.h - per-vertex observables of a tube state x (3 nv) on the
 * triangulated surface (NOTES.md section 3; the paper's SI sections "Stress
 * resultants" and "Extent of wrinkles"). Mesh conventions of mesh/mesh.h:
 * axis z, bending in the y-z plane, compressed side y < 0 (phi0 = -90 deg).
 *
 * Discrete geometry (curvature.c), Meyer, Desbrun, Schroeder & Barr 2003:
 *  - A_i, the mixed Voronoi area: per triangle the Voronoi part of corner i,
 *    (|x_i x_j|^2 cot(angle k) + |x_i x_k|^2 cot(angle j)) / 8, unless the
 *    triangle is obtuse, when the obtuse corner gets half the triangle's
 *    area and the others a quarter. sum_i A_i is the surface area.
 *  - n_i, the outward vertex normal: the sum of the unit triangle normals
 *    weighted by the corner's mixed area (the SI's Voronoi weighting).
 *  - the mean-curvature normal Kv_i = (1/2A_i) sum_j (cot a_ij + cot b_ij)
 *    (x_i - x_j); H = |Kv|/2, positive when Kv . n > 0 (outward-convex:
 *    a cylinder of radius R has H = 1/(2R), H = (k1 + k2)/2);
 *  - K = (2 pi - sum of the corner angles) / A_i (angle deficit);
 *  - k1,2 = H +- sqrt(max(H^2 - K, 0)) (k1 >= k2);
 *  - kappa_thth, the normal curvature along e_phi, the tangent-plane
 *    projection of t x (x_i - c): t, c the axis direction and axis point of
 *    the vertex's ring. Choice: a least-squares quadric
 *    h = a u^2 + b u v + c v^2 + d u + e v fitted to the one-ring in the
 *    frame (u along e_phi x n, v along e_phi, h along n), read as the exact
 *    normal curvature of that graph along v. H and K alone cannot give the
 *    curvature along a prescribed direction without the principal
 *    directions (the Euler formula needs them); the fit yields it directly
 *    and is second-order accurate. The linear terms absorb the O(edge^2)
 *    tilt of n_i. Sign as H (positive for the convex hoop).
 *
 * Stress resultants (stress.c): the per-vertex virial tensor on the
 * tangent plane, N_i = (1/(2 A_i)) sum_j f_ij l_ij u_ij (x) u_ij, f_ij =
 * ks w_e (l_ij - l0_e) the spring tension (positive when stretched). The
 * SI's S = sum over the vertex's triangles of their Voronoi parts S_t is
 * exactly A_i; the 1/2 splits each spring's virial between its two ends
 * (the SI formula without it counts every spring twice and gives twice the
 * continuum stress of a uniformly strained lattice). Components in
 * (m1, m2): m1 = the tangent-plane projection of the ring's axis tangent
 * (e_z when none is given), m2 = m1 x n.
 *
 * Errors: TP_ERR_INPUT (NULL or inconsistent arguments), TP_ERR_NOMEM,
 * TP_ERR_NUMERIC (non-finite x, a degenerate triangle or vertex normal, a
 * singular quadric fit, a degenerate axial or circumferential direction).
 * No output is NaN on TP_OK. Serial code (it counts and times). */
#ifndef TP_SURFACE_H
#define TP_SURFACE_H

#include "mesh/mesh.h"

/* Rings r with |r - (nring-1)/2| <= frac (nring-1)/2 (at least the middle
 * ring or two): the same central region as geometry.h. frac in (0, 1]. */
int tp_surface_central_rings(const tp_mesh *m, double frac, int *r0, int *r1);

/* Mixed Voronoi areas A (nv) and unit outward vertex normals n (3 nv; may
 * be NULL). */
int tp_surface_areas(const tp_mesh *m, const double *x, double *A, double *n);

/* Caller-owned per-vertex arrays (nv each); a NULL member is not computed. */
typedef struct tp_curvature_out {
    double *H, *K, *k1, *k2;
    double *kthth;  /* body vertices (ring >= 0); 0 on lid-interior vertices */
} tp_curvature_out;

/* axis_c, axis_t (3 nring each, may be NULL): per ring an axis point and
 * direction (e.g. tp_geom_profile's smoothed centroids and the medial
 * tangent). NULL axis_c: the ring's vertex mean; NULL axis_t: e_z. */
int tp_surface_curvature(const tp_mesh *m, const double *x, const double *axis_c,
                         const double *axis_t, tp_curvature_out *out);

/* The wrinkle extent theta_w (radians): kappa_thth (state) minus
 * kappa_thth_ref (the state at wrinkling onset), each averaged per angular
 * column over the rings of tp_surface_central_rings(frac). Columns: nper
 * bins of width 2 pi/nper in phi0, aligned so that the staggered hoops'
 * vertices (offset by half a step) share a bin; a column's angle is the
 * circular mean of its vertices' phi0. Smoothing: a circular moving average
 * over `window` columns (odd; 1 = none). The argmax is the largest column
 * over the whole circumference (both sides of the bending plane), refined
 * by the vertex of the parabola through it and its two neighbours;
 * theta_w = its angular distance from phi0 = -90 deg, in [0, pi]. Ties go
 * to the lowest bin (bins count up from phi0 ~ -pi). kappa_off and phi (nper each,
 * may be NULL) receive the smoothed column profile and column angles. */
int tp_surface_theta_w(const tp_mesh *m, const double *kthth, const double *kthth_ref,
                       double frac, int window, double *theta_w, double *kappa_off, double *phi);

/* Caller-owned per-vertex arrays (nv each); a NULL member is not written. */
typedef struct tp_stress_out {
    double *Nzz, *Nthth, *Nzth;
} tp_stress_out;

/* Spring constant ks and per-edge weights w (ne; NULL = all 1, else e.g.
 * lid_factor on lid-interior edges), rest lengths m->l0. axis_t (3 nring,
 * may be NULL = e_z) gives m1. Lid-interior vertices use their rim ring's
 * axis; where the projection of t degenerates (a lid face normal to t),
 * m1 = the projection of e_x: lid components are then Cartesian. */
int tp_surface_stress(const tp_mesh *m, const double *x, double ks, const double *w,
                      const double *axis_t, tp_stress_out *out);

/* Mean of a per-vertex field f (e.g. N_zz) over the innermost line: per
 * ring of the central region (frac) the vertex with phi0 nearest -90 deg
 * (the mean of the two when a staggered ring straddles it symmetrically).
 * count (may be NULL) receives the rings averaged. */
int tp_surface_inner_mean(const tp_mesh *m, const double *f, double frac, double *mean, int *count);

#endif
