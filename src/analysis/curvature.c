/* curvature.c - discrete curvatures of a triangulated state (surface.h):
 * mixed Voronoi areas and vertex normals, Meyer et al.'s mean-curvature
 * normal and angle deficit, principal curvatures, the hoop curvature
 * kappa_thth by a one-ring quadric fit, and the wrinkle extent theta_w.
 *
 * Accuracy on a smooth surface sampled by a near-regular lattice of edge h:
 * H, K and the quadric's second derivatives are O(h^2) accurate (Meyer's
 * operator is second order on regular valence-6 lattices, not in general).
 * K is read at the same order: on a cylinder the angle deficits of the
 * inscribed polyhedron are O(h^2)/R^2, not round-off.
 *
 * Failure modes: a zero-area triangle (cotangents infinite), a vertex whose
 * weighted normal vanishes, a quadric fit whose normal equations are
 * singular (a one-ring collapsed onto a line), a ring axis parallel to the
 * vertex's radius (e_phi undefined), NaN in x: all TP_ERR_NUMERIC. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/surface.h"

static void sub3(const double *a, const double *b, double *c)
{
    c[0] = a[0] - b[0], c[1] = a[1] - b[1], c[2] = a[2] - b[2];
}
static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static void cross3(const double *a, const double *b, double *c)
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

int tp_surface_central_rings(const tp_mesh *m, double frac, int *r0, int *r1)
{
    if (!m || !r0 || !r1 || !(frac > 0 && frac <= 1) || m->nring < 1) {
        tp_error_set(TP_ERR_INPUT, "surface: central fraction %g outside (0, 1] or no rings", frac);
        return TP_ERR_INPUT;
    }
    const double mid = 0.5 * (m->nring - 1), half = frac * mid;
    *r0 = (int)ceil(mid - half - 1e-12);
    *r1 = (int)floor(mid + half + 1e-12);
    if (*r0 > *r1) *r0 = (int)floor(mid), *r1 = (int)ceil(mid); /* the middle ring or two */
    return TP_OK;
}

/* Per triangle: corner angles, cotangents and mixed-area shares. Returns 0
 * for a degenerate triangle. */
static int tri_geom(const double *p[3], double ang[3], double cot[3], double share[3])
{
    double e[3][3], c[3];
    for (int k = 0; k < 3; k++) sub3(p[(k + 2) % 3], p[(k + 1) % 3], e[k]); /* edge opposite corner k */
    cross3(e[2], e[1], c);
    const double twoA = sqrt(dot3(c, c));
    if (!(twoA > 0) || !isfinite(twoA)) return 0;
    int obtuse = -1;
    for (int k = 0; k < 3; k++) {
        double a[3], b[3];
        sub3(p[(k + 1) % 3], p[k], a);
        sub3(p[(k + 2) % 3], p[k], b);
        const double d = dot3(a, b);
        ang[k] = atan2(twoA, d);
        cot[k] = d / twoA;
        if (d < 0) obtuse = k;
    }
    const double A = 0.5 * twoA;
    for (int k = 0; k < 3; k++) {
        if (obtuse < 0) {
            const int j = (k + 1) % 3, l = (k + 2) % 3;
            /* |x_k x_j|^2 = |e_l|^2 is seen under angle l; |x_k x_l|^2 = |e_j|^2 under angle j */
            share[k] = (dot3(e[l], e[l]) * cot[l] + dot3(e[j], e[j]) * cot[j]) / 8;
        } else {
            share[k] = obtuse == k ? A / 2 : A / 4;
        }
    }
    return 1;
}

/* Accumulates A, n (may be NULL), the mean-curvature vector kv (3 nv, may
 * be NULL) and the angle sums (may be NULL) over all triangles. */
static int accumulate(const tp_mesh *m, const double *x, double *A, double *n, double *kv, double *angsum)
{
    memset(A, 0, sizeof *A * (size_t)m->nv);
    if (n) memset(n, 0, sizeof *n * 3 * (size_t)m->nv);
    if (kv) memset(kv, 0, sizeof *kv * 3 * (size_t)m->nv);
    if (angsum) memset(angsum, 0, sizeof *angsum * (size_t)m->nv);
    for (int t = 0; t < m->nt; t++) {
        const int *v = m->tri + 3 * t;
        const double *p[3] = { x + 3 * v[0], x + 3 * v[1], x + 3 * v[2] };
        double ang[3], cot[3], share[3];
        if (!tri_geom(p, ang, cot, share)) {
            tp_error_set(TP_ERR_NUMERIC, "surface: triangle %d (%d %d %d) is degenerate or not finite", t,
                         v[0], v[1], v[2]);
            return TP_ERR_NUMERIC;
        }
        double nt[3], a[3], b[3];
        sub3(p[1], p[0], a);
        sub3(p[2], p[0], b);
        cross3(a, b, nt);
        const double s = 1 / sqrt(dot3(nt, nt));
        for (int k = 0; k < 3; k++) {
            A[v[k]] += share[k];
            if (n)
                for (int d = 0; d < 3; d++) n[3 * v[k] + d] += share[k] * s * nt[d];
            if (angsum) angsum[v[k]] += ang[k];
            if (kv) {
                /* the edge opposite corner k joins i = k+1 and j = k+2 */
                const int i = v[(k + 1) % 3], j = v[(k + 2) % 3];
                for (int d = 0; d < 3; d++) {
                    const double dx = cot[k] * (x[3 * i + d] - x[3 * j + d]);
                    kv[3 * i + d] += dx;
                    kv[3 * j + d] -= dx;
                }
            }
        }
    }
    for (int i = 0; i < m->nv; i++) {
        if (!(A[i] > 0) || !isfinite(A[i])) {
            tp_error_set(TP_ERR_NUMERIC, "surface: vertex %d has mixed area %g", i, A[i]);
            return TP_ERR_NUMERIC;
        }
        if (n) {
            double *ni = n + 3 * i, l = sqrt(dot3(ni, ni));
            if (!(l > 1e-14 * A[i]) || !isfinite(l)) {
                tp_error_set(TP_ERR_NUMERIC, "surface: vertex %d has no normal", i);
                return TP_ERR_NUMERIC;
            }
            for (int d = 0; d < 3; d++) ni[d] /= l;
        }
    }
    return TP_OK;
}

int tp_surface_areas(const tp_mesh *m, const double *x, double *A, double *n)
{
    if (!m || !x || !A) {
        tp_error_set(TP_ERR_INPUT, "tp_surface_areas: NULL argument");
        return TP_ERR_INPUT;
    }
    return accumulate(m, x, A, n, NULL, NULL);
}

/* Vertex adjacency (CSR) from the edge list. */
static int adjacency(const tp_mesh *m, int **ptr_out, int **adj_out)
{
    int *ptr = tp_calloc((size_t)m->nv + 1, sizeof *ptr), *adj = tp_malloc(sizeof *adj * 2 * (size_t)m->ne);
    if (!ptr || !adj) {
        free(ptr), free(adj);
        return TP_ERR_NOMEM;
    }
    for (int e = 0; e < m->ne; e++) ptr[m->edge[2 * e] + 1]++, ptr[m->edge[2 * e + 1] + 1]++;
    for (int i = 0; i < m->nv; i++) ptr[i + 1] += ptr[i];
    int *fill = tp_malloc(sizeof *fill * (size_t)m->nv);
    if (!fill) {
        free(ptr), free(adj);
        return TP_ERR_NOMEM;
    }
    memcpy(fill, ptr, sizeof *fill * (size_t)m->nv);
    for (int e = 0; e < m->ne; e++) {
        const int i = m->edge[2 * e], j = m->edge[2 * e + 1];
        adj[fill[i]++] = j;
        adj[fill[j]++] = i;
    }
    free(fill);
    *ptr_out = ptr, *adj_out = adj;
    return TP_OK;
}

/* Solves the symmetric n x n system M s = r (n <= 5) by Gaussian
 * elimination with partial pivoting; 0 if a pivot falls below 1e-10 of the
 * largest diagonal (the one-ring does not determine the quadric). */
static int solve_small(int n, double M[5][5], double r[5], double s[5])
{
    double dmax = 0;
    for (int i = 0; i < n; i++) dmax = fmax(dmax, fabs(M[i][i]));
    for (int c = 0; c < n; c++) {
        int p = c;
        for (int i = c + 1; i < n; i++)
            if (fabs(M[i][c]) > fabs(M[p][c])) p = i;
        if (!(fabs(M[p][c]) > 1e-10 * dmax)) return 0;
        if (p != c) {
            for (int j = 0; j < n; j++) {
                double t = M[c][j];
                M[c][j] = M[p][j], M[p][j] = t;
            }
            double t = r[c];
            r[c] = r[p], r[p] = t;
        }
        for (int i = c + 1; i < n; i++) {
            const double f = M[i][c] / M[c][c];
            for (int j = c; j < n; j++) M[i][j] -= f * M[c][j];
            r[i] -= f * r[c];
        }
    }
    for (int i = n - 1; i >= 0; i--) {
        double t = r[i];
        for (int j = i + 1; j < n; j++) t -= M[i][j] * s[j];
        s[i] = t / M[i][i];
    }
    return 1;
}

/* Normal curvature along e_phi at vertex i (outward-convex positive). */
static int hoop_curvature(const tp_mesh *m, const double *x, const double *n, const int *ptr, const int *adj,
                          const double *c, const double *t, int i, double *kap)
{
    const double *xi = x + 3 * i, *ni = n + 3 * i;
    double r[3], ephi[3], eu[3];
    sub3(xi, c, r);
    cross3(t, r, ephi);
    const double pn = dot3(ephi, ni);
    for (int d = 0; d < 3; d++) ephi[d] -= pn * ni[d];
    const double le = sqrt(dot3(ephi, ephi));
    if (!(le > 1e-10 * sqrt(dot3(r, r)))) {
        tp_error_set(TP_ERR_NUMERIC, "surface: vertex %d: circumferential direction undefined", i);
        return TP_ERR_NUMERIC;
    }
    for (int d = 0; d < 3; d++) ephi[d] /= le;
    cross3(ephi, ni, eu);
    const int deg = ptr[i + 1] - ptr[i], np = deg >= 5 ? 5 : 3;
    double scale = 0;
    for (int k = ptr[i]; k < ptr[i + 1]; k++) {
        double d[3];
        sub3(x + 3 * adj[k], xi, d);
        scale += sqrt(dot3(d, d));
    }
    scale /= deg;
    double M[5][5] = { { 0 } }, rhs[5] = { 0 }, s[5] = { 0 };
    for (int k = ptr[i]; k < ptr[i + 1]; k++) {
        double d[3];
        sub3(x + 3 * adj[k], xi, d);
        const double u = dot3(d, eu) / scale, v = dot3(d, ephi) / scale, h = dot3(d, ni) / scale;
        const double b[5] = { u * u, u * v, v * v, u, v };
        for (int a = 0; a < np; a++) {
            rhs[a] += b[a] * h;
            for (int q = 0; q < np; q++) M[a][q] += b[a] * b[q];
        }
    }
    if (deg < 3 || !solve_small(np, M, rhs, s)) {
        tp_error_set(TP_ERR_NUMERIC, "surface: vertex %d: one-ring quadric fit is singular", i);
        return TP_ERR_NUMERIC;
    }
    /* graph h(u, v): normal curvature along the surface tangent over (0, 1)
     * is h_vv / (sqrt(1 + |grad h|^2) (1 + h_v^2)); outward h, so negate */
    const double gu = s[3], gv = s[4], hvv = 2 * s[2] / scale;
    *kap = -hvv / (sqrt(1 + gu * gu + gv * gv) * (1 + gv * gv));
    return isfinite(*kap) ? TP_OK : TP_ERR_NUMERIC;
}

/* Per-ring axis points: given, or the vertex means of the rings. */
static int ring_centres(const tp_mesh *m, const double *x, double *c)
{
    int *cnt = tp_calloc((size_t)m->nring, sizeof *cnt);
    if (!cnt) return TP_ERR_NOMEM;
    memset(c, 0, sizeof *c * 3 * (size_t)m->nring);
    for (int v = 0; v < m->nv; v++) {
        const int r = m->ring[v];
        if (r < 0) continue;
        if (r >= m->nring) {
            free(cnt);
            tp_error_set(TP_ERR_INPUT, "surface: vertex %d has ring %d >= nring %d", v, r, m->nring);
            return TP_ERR_INPUT;
        }
        cnt[r]++;
        for (int d = 0; d < 3; d++) c[3 * r + d] += x[3 * v + d];
    }
    for (int r = 0; r < m->nring; r++)
        for (int d = 0; d < 3; d++) c[3 * r + d] /= cnt[r] ? cnt[r] : 1;
    free(cnt);
    return TP_OK;
}

int tp_surface_curvature(const tp_mesh *m, const double *x, const double *axis_c, const double *axis_t,
                         tp_curvature_out *out)
{
    if (!m || !x || !out) {
        tp_error_set(TP_ERR_INPUT, "tp_surface_curvature: NULL argument");
        return TP_ERR_INPUT;
    }
    const double t0 = tp_wtime();
    const size_t nv = (size_t)m->nv;
    double *A = tp_malloc(sizeof *A * nv), *n = tp_malloc(sizeof *n * 3 * nv);
    double *kv = tp_malloc(sizeof *kv * 3 * nv), *ang = tp_malloc(sizeof *ang * nv);
    double *c = tp_malloc(sizeof *c * 3 * ((size_t)m->nring + 1));
    int *ptr = NULL, *adj = NULL;
    int rc = (A && n && kv && ang && c) ? TP_OK : TP_ERR_NOMEM;
    if (rc == TP_OK) rc = accumulate(m, x, A, n, kv, ang);
    for (int i = 0; rc == TP_OK && i < m->nv; i++) {
        const double *k = kv + 3 * i;
        const double H = 0.5 * sqrt(dot3(k, k)) / (2 * A[i]) * (dot3(k, n + 3 * i) >= 0 ? 1 : -1);
        const double K = (2 * M_PI - ang[i]) / A[i], disc = sqrt(fmax(H * H - K, 0));
        if (!isfinite(H) || !isfinite(K)) {
            tp_error_set(TP_ERR_NUMERIC, "surface: vertex %d: non-finite curvature", i);
            rc = TP_ERR_NUMERIC;
            break;
        }
        if (out->H) out->H[i] = H;
        if (out->K) out->K[i] = K;
        if (out->k1) out->k1[i] = H + disc;
        if (out->k2) out->k2[i] = H - disc;
    }
    if (rc == TP_OK && out->kthth) {
        if (axis_c) memcpy(c, axis_c, sizeof *c * 3 * (size_t)m->nring);
        else rc = ring_centres(m, x, c);
        if (rc == TP_OK) rc = adjacency(m, &ptr, &adj);
        for (int i = 0; rc == TP_OK && i < m->nv; i++) {
            const int r = m->ring[i];
            if (r < 0) {
                out->kthth[i] = 0;
                continue;
            }
            double t[3] = { 0, 0, 1 };
            if (axis_t) {
                memcpy(t, axis_t + 3 * r, sizeof t);
                const double l = sqrt(dot3(t, t));
                if (!(l > 0) || !isfinite(l)) {
                    tp_error_set(TP_ERR_INPUT, "surface: axis tangent of ring %d is zero or not finite", r);
                    rc = TP_ERR_INPUT;
                    break;
                }
                for (int d = 0; d < 3; d++) t[d] /= l;
            }
            rc = hoop_curvature(m, x, n, ptr, adj, c + 3 * r, t, i, &out->kthth[i]);
        }
    }
    free(A), free(n), free(kv), free(ang), free(c), free(ptr), free(adj);
    tp_count("surface.curvature", 1);
    tp_time_add("surface.curvature", tp_wtime() - t0);
    return rc;
}

static double wrap_pi(double a) { return a - 2 * M_PI * floor((a + M_PI) / (2 * M_PI)); }

int tp_surface_theta_w(const tp_mesh *m, const double *kthth, const double *kthth_ref, double frac, int window,
                       double *theta_w, double *kappa_off, double *phi)
{
    if (!m || !kthth || !kthth_ref || !theta_w || window < 1 || window % 2 == 0 || m->nper < 3) {
        tp_error_set(TP_ERR_INPUT, "tp_surface_theta_w: NULL argument, window %d not odd >= 1 or nper %d < 3",
                     window, m ? m->nper : 0);
        return TP_ERR_INPUT;
    }
    int r0, r1, rc = tp_surface_central_rings(m, frac, &r0, &r1);
    if (rc) return rc;
    const int nc = m->nper;
    const double step = 2 * M_PI / nc;
    /* bin origin: the smallest phi0 (mod step) on ring r0, so that its hoop
     * sits a quarter step into each bin and the staggered one (half a step
     * on) three quarters */
    double org = INFINITY;
    for (int v = 0; v < m->nv; v++)
        if (m->ring[v] == r0) org = fmin(org, fmod(m->phi0[v] + 2 * M_PI, step));
    double *sum = tp_calloc(4 * (size_t)nc, sizeof *sum);
    if (!sum || !isfinite(org)) {
        free(sum);
        if (isfinite(org)) return TP_ERR_NOMEM;
        tp_error_set(TP_ERR_INPUT, "tp_surface_theta_w: ring %d has no vertices", r0);
        return TP_ERR_INPUT;
    }
    double *ks = sum, *cs = sum + nc, *sn = sum + 2 * nc, *cnt = sum + 3 * nc;
    for (int v = 0; v < m->nv; v++) {
        if (m->ring[v] < r0 || m->ring[v] > r1) continue;
        const double d = kthth[v] - kthth_ref[v];
        if (!isfinite(d)) {
            free(sum);
            tp_error_set(TP_ERR_NUMERIC, "tp_surface_theta_w: kappa_thth of vertex %d is not finite", v);
            return TP_ERR_NUMERIC;
        }
        int b = (int)floor((wrap_pi(m->phi0[v] - org + step / 4) + M_PI) / step);
        b = ((b % nc) + nc) % nc;
        ks[b] += d, cs[b] += cos(m->phi0[v]), sn[b] += sin(m->phi0[v]), cnt[b] += 1;
    }
    double *prof = tp_malloc(sizeof *prof * (size_t)nc), *ang = tp_malloc(sizeof *ang * (size_t)nc);
    if (!prof || !ang) rc = TP_ERR_NOMEM;
    for (int b = 0; rc == TP_OK && b < nc; b++) {
        if (cnt[b] == 0) {
            tp_error_set(TP_ERR_INPUT, "tp_surface_theta_w: angular column %d is empty", b);
            rc = TP_ERR_INPUT;
            break;
        }
        ang[b] = atan2(sn[b], cs[b]);
    }
    for (int b = 0; rc == TP_OK && b < nc; b++) {
        double s = 0, w = 0;
        for (int k = -window / 2; k <= window / 2; k++) {
            const int q = ((b + k) % nc + nc) % nc;
            s += ks[q] / cnt[q], w += 1;
        }
        prof[b] = s / w;
    }
    if (rc == TP_OK) {
        int best = 0;
        /* strict > : a tie goes to the lowest bin (bins count from phi0 ~ -pi) */
        for (int b = 1; b < nc; b++)
            if (prof[b] > prof[best]) best = b;
        const double ym = prof[(best + nc - 1) % nc], y0 = prof[best], yp = prof[(best + 1) % nc];
        const double den = ym - 2 * y0 + yp;
        double off = den < 0 ? 0.5 * (ym - yp) / den : 0; /* in steps, |off| <= 1/2 at a maximum */
        if (off > 0.5) off = 0.5;
        if (off < -0.5) off = -0.5;
        /* neighbour spacing from the column angles (uniform up to stagger balance) */
        const double dphi = wrap_pi(ang[(best + 1) % nc] - ang[(best + nc - 1) % nc]) / 2;
        const double pk = ang[best] + off * dphi;
        *theta_w = fabs(wrap_pi(pk + M_PI / 2));
        if (kappa_off) memcpy(kappa_off, prof, sizeof *prof * (size_t)nc);
        if (phi) memcpy(phi, ang, sizeof *ang * (size_t)nc);
        if (!isfinite(*theta_w)) {
            tp_error_set(TP_ERR_NUMERIC, "tp_surface_theta_w: non-finite peak");
            rc = TP_ERR_NUMERIC;
        }
    }
    free(sum), free(prof), free(ang);
    tp_count("surface.theta_w", 1);
    return rc;
}
