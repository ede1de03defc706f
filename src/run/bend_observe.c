/* bend_observe.c - the observables of a bending state, per row and per
 * event (bend_internal.h's obs): the lids' and the medial axis's curvature,
 * the torque, the radii, the wrinkles' wavelength and amplitude, N_z, the
 * hoop curvature and the wrinkle extent, and self-intersection.
 *
 * Hoop curvature and wrinkle extent (analysis.curvature; NOTES.md section 3,
 * the SI's "Extent of wrinkles"): per row kappa_thth (surface.h, about the
 * smoothed medial axis) is averaged along the innermost line of the central
 * half of the rings (times R: 1 for the circle, below 1 as the section
 * flattens), and theta_w = argmax over the angle of kappa_thth(state) -
 * kappa_thth(reference), per angular column over the same rings (smoothed
 * over 3 columns), with the reference the first instability's located state
 * (kappa_w, "immediately before the onset"). Before that reference exists
 * theta_w is 0. On resume the reference is recomputed from that state as
 * written in modes/event_NN.vtu (bit for bit: %.17g, bend.c), so resumed
 * rows are those of an uninterrupted run.
 */
#include <math.h>
#include <string.h>

#include "analysis/surface.h"
#include "run/bend_internal.h"

#define CURV_FRAC 0.5  /* rings of kappa_thth_inner and theta_w: the central half, as N_z */
#define THW_WINDOW 3   /* theta_w: moving average over 3 angular columns against lattice noise */

/* kappa_thth of x into kth, about the medial axis b->prof holds for x:
 * the smoothed centroids, and their central differences as tangents (the
 * bent rings tilt; e_z would mix in the axial curvature). */
static int hoop(bend *b, const double *x, double *kth)
{
    const tp_geom_profile *p = b->prof;
    const int n = p->n;
    for (int i = 0; i < n; i++) {
        const int lo = i > 0 ? i - 1 : 0, hi = i < n - 1 ? i + 1 : n - 1;
        for (int d = 0; d < 3; d++) b->axt[3 * i + d] = p->c[3 * hi + d] - p->c[3 * lo + d];
    }
    tp_curvature_out co = { .kthth = kth };
    return tp_surface_curvature(b->r->mesh, x, p->c, b->axt, &co);
}

int bend_set_reference(bend *b, const double *x)
{
    tp_geom_opts go;
    tp_geom_opts_default(&go);
    go.fold_window = b->fold_w;
    tp_geom_axis_out ax;
    int rc = tp_geom_axis(b->r->mesh, x, &go, &ax, b->prof);
    if (!rc) rc = hoop(b, x, b->kref);
    if (!rc) b->have_ref = 1;
    return rc;
}

int bend_observe(bend *b, const double *x, double dEdl, obs *o)
{
    tp_run *r = b->r;
    memset(o, 0, sizeof *o);
    tp_geom_lids_out lo;
    int rc = tp_geom_kappa_from_lids(r->mesh, x, r->L_p, r->R_p, &lo);
    if (rc == TP_ERR_NUMERIC) { o->folded = 1; tp_error_clear(); return TP_OK; }
    if (rc) return rc;
    o->gamma = lo.gamma;
    o->kappa_lids = lo.kappa * r->R_p;
    o->K_lids = o->kappa_lids / (1 + o->kappa_lids);
    o->M = 0.5 * dEdl / (r->R_p * r->R_p);
    tp_geom_opts go;
    tp_geom_opts_default(&go);
    go.fold_window = b->fold_w;
    tp_geom_axis_out ax;
    rc = tp_geom_axis(r->mesh, x, &go, &ax, b->prof);
    if (rc == TP_ERR_NUMERIC) { o->folded = 1; tp_error_clear(); return TP_OK; }
    if (rc) return rc;
    o->K_med = ax.K * r->R_p;
    o->K_fit = ax.K_fit * r->R_p;
    o->kappa_med = ax.kappa * r->R_p;
    o->Rx = ax.Rx;
    o->Ry = ax.Ry;
    tp_wrinkle_opts wo;
    tp_wrinkle_opts_default(&wo);
    tp_wrinkle_out wr;
    if (tp_geom_wrinkles(b->prof, go.end_frac, b->ws, &wo, &wr, NULL) == TP_OK && wr.found) {
        o->lambda = wr.lambda;
        o->A = wr.A;
        o->multi = wr.multi;
    } else {
        tp_error_clear(); /* no wrinkle signal: lambda = A = 0 */
    }
    if (b->curv) {
        double km;
        if ((rc = hoop(b, x, b->kth)) != TP_OK) return rc;
        if ((rc = tp_surface_inner_mean(r->mesh, b->kth, CURV_FRAC, &km, NULL)) != TP_OK) return rc;
        o->kthth_inner = km * r->R_p;
        if (b->have_ref &&
            (rc = tp_surface_theta_w(r->mesh, b->kth, b->kref, CURV_FRAC, THW_WINDOW, &o->theta_w, NULL, NULL)) != TP_OK)
            return rc;
    }
    /* N_z: the springs' virial stress (surface.h), rotated to the local
     * axis of each ring, averaged along the innermost line over the central
     * half of the rings (away from the lids, as the paper does). */
    tp_stress_out so = { .Nzz = b->Nzz };
    if ((rc = tp_surface_stress(r->mesh, x, r->u.ks, NULL, NULL, &so)) != TP_OK) return rc;
    if ((rc = tp_surface_inner_mean(r->mesh, b->Nzz, 0.5, &o->N_z, NULL)) != TP_OK) return rc;
    /* Self-intersection: the first pairs of triangles that cross. */
    tp_isect_out io;
    if ((rc = tp_isect_find(b->isect, x, NULL, &io)) != TP_OK) return rc;
    o->isect = io.npairs;
    o->isect_z0 = io.npairs ? 0.5 * (io.z0_min + io.z0_max) / r->mesh->L0 : 0;
    return TP_OK;
}

