/* stress.c - per-vertex stress resultants of the spring lattice (surface.h):
 *   N_i = (1 / (2 A_i)) sum_{j in one-ring} f_ij l_ij u_ij (x) u_ij,
 *   f_ij = ks w_e (l_ij - l0_e),  u_ij = (x_j - x_i) / l_ij,
 * the virial of the springs at vertex i (F_ij (x) r_ij with the spring
 * force F_ij on i and r_ij = x_j - x_i, so tension is positive), each
 * spring shared between its two ends. For the equilateral lattice of edge
 * a under a uniform strain this is the continuum law
 * N = Y/(1 - nu^2) [[1, nu], [nu, 1]] eps, Y = 2 ks/sqrt3, nu = 1/3 (e.g.
 * isotropic strain e: 3 f a / (2 A_i) = sqrt3 ks e = Y e / (1 - nu)).
 * The tensor is symmetric; it is read in the tangent frame (m1, m2):
 * N_zz = m1.N.m1, N_thth = m2.N.m2, N_zth = m1.N.m2. Using m1, m2 in the
 * tangent plane is the SI's projection of the edge vectors onto that plane
 * (the normal parts of r_ij do not enter these components).
 *
 * Failure modes: NaN in x or a zero-length edge (TP_ERR_NUMERIC), a
 * degenerate axial direction (falls back to e_x, documented in surface.h),
 * the area and normal failures of tp_surface_areas. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/surface.h"

static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* m1 = unit projection of t on the plane normal to n; 0 if degenerate. */
static int project(const double *t, const double *n, double *m1)
{
    const double p = dot3(t, n);
    for (int d = 0; d < 3; d++) m1[d] = t[d] - p * n[d];
    const double l = sqrt(dot3(m1, m1));
    if (!(l > 1e-6 * sqrt(dot3(t, t)))) return 0;
    for (int d = 0; d < 3; d++) m1[d] /= l;
    return 1;
}

/* Symmetric 3x3 in 6 entries: xx, yy, zz, xy, xz, yz. */
static double quad(const double *T, const double *a, const double *b)
{
    return T[0] * a[0] * b[0] + T[1] * a[1] * b[1] + T[2] * a[2] * b[2] + T[3] * (a[0] * b[1] + a[1] * b[0]) +
           T[4] * (a[0] * b[2] + a[2] * b[0]) + T[5] * (a[1] * b[2] + a[2] * b[1]);
}

int tp_surface_stress(const tp_mesh *m, const double *x, double ks, const double *w, const double *axis_t,
                      tp_stress_out *out)
{
    if (!m || !x || !out || !isfinite(ks)) {
        tp_error_set(TP_ERR_INPUT, "tp_surface_stress: NULL argument or non-finite ks");
        return TP_ERR_INPUT;
    }
    const double t0 = tp_wtime();
    const size_t nv = (size_t)m->nv;
    double *A = tp_malloc(sizeof *A * nv), *n = tp_malloc(sizeof *n * 3 * nv);
    double *T = tp_calloc(6 * nv, sizeof *T);
    int rc = (A && n && T) ? TP_OK : TP_ERR_NOMEM;
    if (rc == TP_OK) rc = tp_surface_areas(m, x, A, n);
    for (int e = 0; rc == TP_OK && e < m->ne; e++) {
        const int i = m->edge[2 * e], j = m->edge[2 * e + 1];
        double d[3];
        for (int k = 0; k < 3; k++) d[k] = x[3 * j + k] - x[3 * i + k];
        const double l = sqrt(dot3(d, d));
        if (!(l > 0) || !isfinite(l)) {
            tp_error_set(TP_ERR_NUMERIC, "tp_surface_stress: edge %d (%d, %d) has length %g", e, i, j, l);
            rc = TP_ERR_NUMERIC;
            break;
        }
        /* half of f l u u^T = f/l d d^T to each end */
        const double c = 0.5 * ks * (w ? w[e] : 1.0) * (l - m->l0[e]) / l;
        const double v[6] = { c * d[0] * d[0], c * d[1] * d[1], c * d[2] * d[2],
                              c * d[0] * d[1], c * d[0] * d[2], c * d[1] * d[2] };
        for (int k = 0; k < 6; k++) T[6 * i + k] += v[k], T[6 * j + k] += v[k];
    }
    for (int i = 0; rc == TP_OK && i < m->nv; i++) {
        const double *ni = n + 3 * i;
        int r = m->ring[i];
        if (r < 0) r = m->vert_lid[i] == 2 ? m->nring - 1 : 0;
        double t[3] = { 0, 0, 1 }, m1[3], m2[3];
        if (axis_t) memcpy(t, axis_t + 3 * r, sizeof t);
        if (!project(t, ni, m1)) {
            const double ex[3] = { 1, 0, 0 };
            if (!project(ex, ni, m1)) {
                tp_error_set(TP_ERR_NUMERIC, "tp_surface_stress: vertex %d: no axial direction", i);
                rc = TP_ERR_NUMERIC;
                break;
            }
        }
        m2[0] = m1[1] * ni[2] - m1[2] * ni[1];
        m2[1] = m1[2] * ni[0] - m1[0] * ni[2];
        m2[2] = m1[0] * ni[1] - m1[1] * ni[0];
        const double *Ti = T + 6 * i, zz = quad(Ti, m1, m1) / A[i], tt = quad(Ti, m2, m2) / A[i],
                     zt = quad(Ti, m1, m2) / A[i];
        if (!isfinite(zz) || !isfinite(tt) || !isfinite(zt)) {
            tp_error_set(TP_ERR_NUMERIC, "tp_surface_stress: vertex %d: non-finite stress", i);
            rc = TP_ERR_NUMERIC;
            break;
        }
        if (out->Nzz) out->Nzz[i] = zz;
        if (out->Nthth) out->Nthth[i] = tt;
        if (out->Nzth) out->Nzth[i] = zt;
    }
    free(A), free(n), free(T);
    tp_count("surface.stress", 1);
    tp_time_add("surface.stress", tp_wtime() - t0);
    return rc;
}

int tp_surface_inner_mean(const tp_mesh *m, const double *f, double frac, double *mean, int *count)
{
    if (!m || !f || !mean) {
        tp_error_set(TP_ERR_INPUT, "tp_surface_inner_mean: NULL argument");
        return TP_ERR_INPUT;
    }
    int r0, r1, rc = tp_surface_central_rings(m, frac, &r0, &r1);
    if (rc) return rc;
    const int nr = r1 - r0 + 1;
    /* per ring: the nearest vertex, or the mean of the two mirror vertices
     * equally near (staggered hoops straddle phi0 = -90 deg) */
    double *fs = tp_calloc(3 * (size_t)nr, sizeof *fs);
    if (!fs) return TP_ERR_NOMEM;
    double *dist = fs + nr, *cnt = fs + 2 * nr;
    for (int k = 0; k < nr; k++) dist[k] = INFINITY;
    for (int v = 0; v < m->nv; v++) {
        const int r = m->ring[v];
        if (r < r0 || r > r1) continue;
        double a = m->phi0[v] + M_PI / 2;
        a = fabs(a - 2 * M_PI * floor((a + M_PI) / (2 * M_PI)));
        const int k = r - r0;
        if (a < dist[k] - 1e-9) dist[k] = a, fs[k] = f[v], cnt[k] = 1;
        else if (a < dist[k] + 1e-9) fs[k] += f[v], cnt[k] += 1;
    }
    double s = 0;
    int c = 0;
    for (int k = 0; k < nr; k++) {
        if (cnt[k] == 0) continue;
        s += fs[k] / cnt[k], c++;
    }
    free(fs);
    if (c == 0 || !isfinite(s)) {
        tp_error_set(c ? TP_ERR_NUMERIC : TP_ERR_INPUT, "tp_surface_inner_mean: %s",
                     c ? "non-finite field on the innermost line" : "no ring in the central region");
        return c ? TP_ERR_NUMERIC : TP_ERR_INPUT;
    }
    *mean = s / c;
    if (count) *count = c;
    return TP_OK;
}
