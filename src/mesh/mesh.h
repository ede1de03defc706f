/* mesh.h - the capped tube: geometry, topology, lid sets, quality.
 *
 * Coordinates: the tube axis is z, the body spans z in [0, L0], radius R0.
 * The left lid is the flat disc at z = 0 (outward normal -z), the right lid
 * the disc at z = L0 (outward normal +z). Bending happens in the y-z plane;
 * the compressed (inner) side is y < 0 ("bottom").
 *
 * Conventions every module relies on:
 *  - tri[3t..3t+2] is oriented so that (x1-x0) x (x2-x0) points out of the
 *    enclosed volume (V = 1/6 sum x0 . (x1 x x2) > 0).
 *  - edge[2e] < edge[2e+1]; l0[e] is the rest length (generated geometry).
 *  - hinge h shares edge (i, j) = (hinge[4h], hinge[4h+1]) between triangle
 *    a = (i, j, k) and triangle b = (j, i, l), both oriented as in tri[], with
 *    k = hinge[4h+2], l = hinge[4h+3]; hinge_tri[2h], hinge_tri[2h+1] are a, b.
 *  - hinge_kind: TP_HINGE_BODY, TP_HINGE_LID (both triangles in one lid),
 *    TP_HINGE_RIM (one body and one lid triangle: the 90-degree fold).
 *  - tri_lid[t]: 0 body, 1 left lid, 2 right lid. vert_lid[v]: 0 body-only,
 *    1/2 vertex of a left/right lid triangle (the rim ring belongs to its lid).
 *  - Body vertices carry ring[v] (hoop index along z, 0 at the left rim) and
 *    their generated angle phi0[v]; lid-interior vertices have ring[v] = -1.
 */
#ifndef TP_MESH_H
#define TP_MESH_H

#include "core/core.h"

enum { TP_HINGE_BODY = 0, TP_HINGE_LID = 1, TP_HINGE_RIM = 2 };
enum { TP_ALIGN_CIRCUMFERENTIAL = 0, TP_ALIGN_LONGITUDINAL = 1 };

typedef struct tp_mesh_opts {
    double R0, L0;     /* radius and body length (internal units: R0 = 1) */
    double edge;       /* target edge length; ignored when nvert > 0 */
    long nvert;        /* target vertex count (0 = use edge) */
    int align;         /* TP_ALIGN_* */
} tp_mesh_opts;

typedef struct tp_mesh {
    int nv, nt, ne, nh;
    double *x0;        /* 3 nv, reference (undeformed) positions */
    int *tri;          /* 3 nt */
    int *edge;         /* 2 ne */
    double *l0;        /* ne */
    int *hinge;        /* 4 nh */
    int *hinge_tri;    /* 2 nh */
    unsigned char *hinge_kind; /* nh */
    unsigned char *tri_lid;    /* nt */
    unsigned char *vert_lid;   /* nv */
    int *ring;         /* nv */
    double *phi0;      /* nv (body vertices; 0 for lid interior) */
    int nlid_tri[2], *lid_tri[2];   /* triangles of the left [0] / right [1] lid */
    int nlid_vert[2], *lid_vert[2]; /* vertices of each lid, rim included */
    int nring, nper;   /* body: number of hoops and vertices per hoop */
    double R0, L0, edge_mean, hoop_dz;
    int align;
} tp_mesh;

typedef struct tp_mesh_quality {
    double edge_min, edge_max, edge_ratio; /* max/min rest edge length */
    double angle_min_deg;                   /* smallest triangle angle */
    double body_edge_ratio, body_angle_min_deg; /* the same over the body only */
} tp_mesh_quality;

/* Generates the capped tube. Returns NULL (with tp_error_set) on bad options
 * or allocation failure. Linear time in the vertex count. */
tp_mesh *tp_mesh_create(const tp_mesh_opts *o);
void tp_mesh_free(tp_mesh **m);
void tp_mesh_quality_get(const tp_mesh *m, tp_mesh_quality *q);

/* Builds edges, hinges, lid sets and rest lengths from x0 and tri (which must
 * describe a closed, consistently oriented, manifold surface). Used by the
 * generator and by readers of external meshes. Returns TP_OK or an error. */
int tp_mesh_build_topology(tp_mesh *m);

/* The mirror z -> L0 - z (mirror.c): the vertex map m(v) (nv, malloc'd;
 * NULL with an error where the mesh lacks the symmetry); the RMS distance of
 * x (3 nv) from its mirror image about the plane through the fixed vertex
 * fv, in mean edges; the parity u.Mu / u.u of a displacement u (3 nv): +1
 * symmetric, -1 antisymmetric. In place: x replaced by its symmetric part
 * (x + M x) / 2 about that plane (the fixed vertex, on it, stays), u by its
 * antisymmetric part (u - M u) / 2. */
int *tp_mesh_mirror_map(const tp_mesh *m);
double tp_mirror_defect(const tp_mesh *m, const int *mir, const double *x, int fv);
double tp_mirror_parity(const tp_mesh *m, const int *mir, const double *u);
void tp_mirror_symmetrize(const tp_mesh *m, const int *mir, double *x, int fv);
void tp_mirror_antisymmetrize(const tp_mesh *m, const int *mir, double *u);
/* A mode u of mixed parity at a mirror-symmetric state, resolved: there H
 * commutes with M, and u mixes a symmetric and an antisymmetric eigenvector
 * of (nearly) equal eigenvalues. u is replaced by the part, (u + M u) / 2
 * or (u - M u) / 2, of the lower Rayleigh quotient p.Hp / p.p (apply(ctx,
 * p, Hp) the product with H), scaled to u's norm; q[0] and q[1] receive the
 * symmetric and antisymmetric parts' quotients, *parity +1 or -1 for the
 * part kept (0, u unchanged, where a part is below 1e-10 of u's norm:
 * round-off of a mode of one parity). Returns TP_OK or
 * TP_ERR_NOMEM. */
int tp_mirror_resolve(const tp_mesh *m, const int *mir, double *u, void (*apply)(void *ctx, const double *p, double *Hp),
                      void *ctx, double q[2], int *parity);

/* Enclosed volume of positions x (3 nv) over the mesh's triangles. */
double tp_mesh_volume(const tp_mesh *m, const double *x);

#endif
