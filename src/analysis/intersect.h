/* intersect.h - self-intersection of the tube surface (issue 3): past the
 * first state whose surface passes through itself the model is not
 * physical, so a branch stops there and reports an event.
 *
 * What is detected: a pair of triangles (t, u) that share no vertex and
 * whose closed interiors cross transversally, i.e. an edge of one passes
 * through the other (tp_isect_tri_tri). Triangles sharing a vertex are
 * neighbours on a manifold surface and always "touch"; they are skipped.
 * Contact within the tolerance and exactly coplanar overlap are not
 * reported: a genuine penetration always has a transversal crossing deeper
 * than the tolerance, so it is found at the latest one load step later.
 *
 * How: a uniform spatial hash of the triangles' bounding boxes (cell size
 * the mean edge of the current state, ~2 buckets per searched triangle),
 * expected time linear in the searched triangles. Only the fields nv, nt,
 * tri and x0 of the mesh are read, so a hand-built tp_mesh (several tubes'
 * worth of triangles) works as well.
 *
 * Determinism: the reported pairs are the lexicographically smallest
 * intersecting pairs (t < u), independent of the hash layout; serial code.
 */
#ifndef TP_INTERSECT_H
#define TP_INTERSECT_H

#include "mesh/mesh.h"

enum { TP_ISECT_NSTORE = 16, /* pairs stored in tp_isect_out */
       TP_ISECT_KMAX_DEFAULT = 16 };

typedef struct tp_isect_ws tp_isect_ws;

typedef struct tp_isect_out {
    /* Intersecting pairs (t, u), t < u, with t <= the last triangle
     * processed: the search stops after the first triangle t at which this
     * count reaches kmax, so npairs may exceed kmax by the hits of that t. */
    long npairs;
    int complete;            /* 1: every searched triangle processed (npairs is the total) */
    int nstored;             /* min(npairs, TP_ISECT_NSTORE) */
    int pair[TP_ISECT_NSTORE][2];      /* lexicographic order */
    double point[TP_ISECT_NSTORE][3];  /* a point of each stored pair's intersection (state x) */
    int tri_a, tri_b;        /* the first pair, -1 when none */
    double z0_min, z0_max;   /* reference z (x0) range of the vertices of all npairs pairs; 0 when none */
    int nactive;             /* triangles searched (mask applied) */
    long ncand;              /* candidate pairs given the exact test */
    double cell;             /* hash cell size used */
} tp_isect_out;

/* Workspace for one mesh (sized from nt; reusable for any state and mask).
 * NULL with tp_error_set on a bad mesh (TP_ERR_INPUT) or TP_ERR_NOMEM. */
tp_isect_ws *tp_isect_create(const tp_mesh *m);
void tp_isect_free(tp_isect_ws **w);

/* Stop after this many intersecting pairs (>= 1; default 16). Asking only
 * "is there one?" is kmax = 1; a full count is kmax = LONG_MAX. */
int tp_isect_set_kmax(tp_isect_ws *w, long kmax);

/* Searches the state x (3 nv). mask (nv, may be NULL): a triangle is
 * searched when any of its vertices is flagged, and only pairs of searched
 * triangles are tested. Returns TP_OK (out filled, npairs == 0 meaning no
 * intersection), TP_ERR_NUMERIC for non-finite positions (or a state whose
 * searched triangles all have zero size), TP_ERR_INPUT for NULL arguments,
 * TP_ERR_NOMEM. */
int tp_isect_find(tp_isect_ws *w, const double *x, const unsigned char *mask, tp_isect_out *out);

/* The exact-enough triangle-triangle test used by the search: returns 1
 * when an edge of one triangle crosses the other's plane with both ends
 * farther than tol = 1e-10 max edge from it, at a point inside the other
 * triangle (barycentrics >= -1e-12), and writes that point to p (may be
 * NULL); 0 otherwise (disjoint, touching within tol, coplanar, or a
 * degenerate triangle). a, b: three points of 3 doubles each. */
int tp_isect_tri_tri(const double *const a[3], const double *const b[3], double p[3]);

#endif
