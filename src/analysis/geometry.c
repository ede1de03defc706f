/* geometry.c - central radius and strains, lid angle, medial axis,
 * cross-section radii and the innermost line of a tube state.
 *
 * Maths (definitions in geometry.h):
 *  - rings are grouped from ring[v] by a counting pass (O(nv) per call,
 *    negligible beside a Newton step, and no state is kept between calls);
 *  - ring centroids are vertex means; the medial axis is their centred
 *    moving average; K_i = |t^_i - t^_{i-1}| / mean spacing;
 *  - a ring's plane and principal axes come from the eigenvectors of its
 *    3x3 covariance (cyclic Jacobi: 3x3 symmetric, a handful of sweeps to
 *    full accuracy, no dependence on LAPACK workspaces);
 *  - the innermost distance is r(psi) interpolated to the bending direction;
 *  - the lid angle uses 1 - cos = |n - a|^2 / 2 to keep small angles exact.
 *
 * Failure modes: malformed rings (TP_ERR_INPUT); NaN positions, coincident
 * centroids, zero-area lid triangles, a bending direction along x (the
 * tube turned out of the y-z plane by 90 degrees), a fold K Rin >= 1 in the
 * central region (TP_ERR_NUMERIC); allocation (TP_ERR_NOMEM). */
#include "analysis/geometry.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- small vector helpers ------------------------------------------- */

static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static double norm3(const double *a) { return sqrt(dot3(a, a)); }
static void cross3(const double *a, const double *b, double *c)
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}
static int finite3(const double *a) { return isfinite(a[0]) && isfinite(a[1]) && isfinite(a[2]); }

/* ---- rings ---------------------------------------------------------- */

typedef struct rings {
    int n;
    int *start; /* n + 1 */
    int *vert;  /* body vertices grouped by ring */
} rings;

static void rings_free(rings *r)
{
    TP_FREE(r->start);
    TP_FREE(r->vert);
}

static int rings_build(const tp_mesh *m, rings *r)
{
    memset(r, 0, sizeof *r);
    if (!m || !m->ring || !m->nv) {
        tp_error_set(TP_ERR_INPUT, "geometry: mesh without ring indices");
        return TP_ERR_INPUT;
    }
    if (m->nring < 3) {
        tp_error_set(TP_ERR_INPUT, "geometry: %d rings (need at least 3)", m->nring);
        return TP_ERR_INPUT;
    }
    int n = m->nring;
    r->n = n;
    r->start = tp_calloc((size_t)n + 1, sizeof *r->start);
    if (!r->start) return TP_ERR_NOMEM;
    int nb = 0;
    for (int v = 0; v < m->nv; v++) {
        int k = m->ring[v];
        if (k < 0) continue;
        if (k >= n) {
            tp_error_set(TP_ERR_INPUT, "geometry: vertex %d has ring %d >= nring %d", v, k, n);
            rings_free(r);
            return TP_ERR_INPUT;
        }
        r->start[k + 1]++;
        nb++;
    }
    for (int k = 0; k < n; k++) {
        if (r->start[k + 1] < 3) {
            tp_error_set(TP_ERR_INPUT, "geometry: ring %d has %d vertices (need at least 3)", k,
                         r->start[k + 1]);
            rings_free(r);
            return TP_ERR_INPUT;
        }
        r->start[k + 1] += r->start[k];
    }
    r->vert = tp_malloc((size_t)nb * sizeof *r->vert);
    int *fill = tp_malloc((size_t)n * sizeof *fill);
    if (!r->vert || !fill) {
        free(fill);
        rings_free(r);
        return TP_ERR_NOMEM;
    }
    memcpy(fill, r->start, (size_t)n * sizeof *fill);
    for (int v = 0; v < m->nv; v++)
        if (m->ring[v] >= 0) r->vert[fill[m->ring[v]]++] = v;
    free(fill);
    return TP_OK;
}

static int ring_centroid(const rings *r, const double *x, int k, double c[3])
{
    c[0] = c[1] = c[2] = 0;
    for (int q = r->start[k]; q < r->start[k + 1]; q++)
        for (int d = 0; d < 3; d++) c[d] += x[3 * r->vert[q] + d];
    double inv = 1.0 / (double)(r->start[k + 1] - r->start[k]);
    for (int d = 0; d < 3; d++) c[d] *= inv;
    if (!finite3(c)) {
        tp_error_set(TP_ERR_NUMERIC, "geometry: non-finite positions in ring %d", k);
        return TP_ERR_NUMERIC;
    }
    return TP_OK;
}

/* Rings |i - (n-1)/2| <= frac (n-1)/2; at least the middle ring (n odd) or
 * the middle two (n even). The 1e-9 keeps exact fractions from losing an
 * end ring to round-off. */
static void central_range(int n, double frac, int *i0, int *i1)
{
    double c = 0.5 * (n - 1), h = 0.5 * frac * (n - 1);
    *i0 = (int)ceil(c - h - 1e-9);
    *i1 = (int)floor(c + h + 1e-9);
    if (*i0 > *i1) {
        *i0 = (int)floor(c);
        *i1 = (int)ceil(c);
    }
    if (*i0 < 0) *i0 = 0;
    if (*i1 > n - 1) *i1 = n - 1;
}

/* ---- 3x3 symmetric eigenproblem (cyclic Jacobi) ---------------------- */

/* a (overwritten) = V diag(w) V^T, w ascending, eigenvectors in the
 * columns of v. Each rotation zeroes a_pq exactly; convergence is
 * quadratic, so 32 sweeps is a guard, never the stopping rule. */
static void sym3_eig(double a[3][3], double w[3], double v[3][3])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) v[i][j] = (i == j);
    static const int P[3] = {0, 0, 1}, Q[3] = {1, 2, 2};
    for (int sweep = 0; sweep < 32; sweep++) {
        double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        double diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
        if (off <= 1e-36 * diag || off == 0) break;
        for (int r = 0; r < 3; r++) {
            int p = P[r], q = Q[r];
            if (a[p][q] == 0) continue;
            double th = (a[q][q] - a[p][p]) / (2 * a[p][q]);
            double t = (th >= 0 ? 1.0 : -1.0) / (fabs(th) + sqrt(th * th + 1));
            double cs = 1 / sqrt(t * t + 1), sn = t * cs;
            for (int k = 0; k < 3; k++) {
                double akp = a[k][p], akq = a[k][q];
                a[k][p] = cs * akp - sn * akq;
                a[k][q] = sn * akp + cs * akq;
            }
            for (int k = 0; k < 3; k++) {
                double apk = a[p][k], aqk = a[q][k];
                a[p][k] = cs * apk - sn * aqk;
                a[q][k] = sn * apk + cs * aqk;
            }
            for (int k = 0; k < 3; k++) {
                double vkp = v[k][p], vkq = v[k][q];
                v[k][p] = cs * vkp - sn * vkq;
                v[k][q] = sn * vkp + cs * vkq;
            }
        }
    }
    int idx[3] = {0, 1, 2};
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++)
            if (a[idx[j]][idx[j]] < a[idx[i]][idx[i]]) {
                int t = idx[i];
                idx[i] = idx[j];
                idx[j] = t;
            }
    double vs[3][3];
    for (int j = 0; j < 3; j++) {
        w[j] = a[idx[j]][idx[j]];
        for (int k = 0; k < 3; k++) vs[k][j] = v[k][idx[j]];
    }
    memcpy(v, vs, sizeof vs);
}

/* ---- 1. central radius and strains ---------------------------------- */

static int lid_centroid(const tp_mesh *m, const double *x, int lid, double c[3])
{
    if (!m->lid_vert[lid] || m->nlid_vert[lid] <= 0) {
        tp_error_set(TP_ERR_INPUT, "geometry: %s lid has no vertices", lid ? "right" : "left");
        return TP_ERR_INPUT;
    }
    c[0] = c[1] = c[2] = 0;
    for (int q = 0; q < m->nlid_vert[lid]; q++)
        for (int d = 0; d < 3; d++) c[d] += x[3 * m->lid_vert[lid][q] + d];
    for (int d = 0; d < 3; d++) c[d] /= m->nlid_vert[lid];
    if (!finite3(c)) {
        tp_error_set(TP_ERR_NUMERIC, "geometry: non-finite positions in the %s lid", lid ? "right" : "left");
        return TP_ERR_NUMERIC;
    }
    return TP_OK;
}

int tp_geom_central(const tp_mesh *m, const double *x, double frac, tp_geom_central_out *out)
{
    double t0 = tp_wtime();
    if (!x || !out || !(frac > 0 && frac <= 1)) {
        tp_error_set(TP_ERR_INPUT, "tp_geom_central: need x, out and frac in (0, 1] (got %g)", frac);
        return TP_ERR_INPUT;
    }
    rings r;
    int rc = rings_build(m, &r);
    if (rc) return rc;
    memset(out, 0, sizeof *out);
    out->frac = frac;
    central_range(r.n, frac, &out->ring0, &out->ring1);
    if (out->ring1 <= out->ring0) {
        tp_error_set(TP_ERR_INPUT, "tp_geom_central: frac %g leaves fewer than 2 of %d rings", frac, r.n);
        rings_free(&r);
        return TP_ERR_INPUT;
    }
    double c0[3], c1[3], r0[3], r1[3], a[3], ar[3];
    if ((rc = ring_centroid(&r, x, out->ring0, c0)) || (rc = ring_centroid(&r, x, out->ring1, c1)) ||
        (rc = ring_centroid(&r, m->x0, out->ring0, r0)) || (rc = ring_centroid(&r, m->x0, out->ring1, r1)))
        goto done;
    for (int d = 0; d < 3; d++) {
        a[d] = c1[d] - c0[d];
        ar[d] = r1[d] - r0[d];
    }
    double dz = norm3(a), dz_ref = norm3(ar);
    if (!(dz > 0) || !(dz_ref > 0)) {
        tp_error_set(TP_ERR_NUMERIC, "tp_geom_central: rings %d and %d have coincident centroids",
                     out->ring0, out->ring1);
        rc = TP_ERR_NUMERIC;
        goto done;
    }
    for (int d = 0; d < 3; d++) a[d] /= dz;

    double Rsum = 0;
    for (int k = out->ring0; k <= out->ring1; k++) {
        double c[3], rs = 0;
        if ((rc = ring_centroid(&r, x, k, c))) goto done;
        for (int q = r.start[k]; q < r.start[k + 1]; q++) {
            const double *p = x + 3 * r.vert[q];
            double dv[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
            double al = dot3(dv, a);
            for (int d = 0; d < 3; d++) dv[d] -= al * a[d];
            rs += norm3(dv);
        }
        Rsum += rs / (r.start[k + 1] - r.start[k]);
    }
    out->R = Rsum / (out->ring1 - out->ring0 + 1);
    out->eps_thth = out->R / m->R0 - 1;
    out->eps_zz = dz / dz_ref - 1;
    out->L = m->L0 * (1 + out->eps_zz);

    double cl[3], cr[3];
    if ((rc = lid_centroid(m, x, 0, cl)) || (rc = lid_centroid(m, x, 1, cr))) goto done;
    for (int d = 0; d < 3; d++) cr[d] -= cl[d];
    out->L_lids = norm3(cr);
    if ((rc = lid_centroid(m, m->x0, 0, cl)) || (rc = lid_centroid(m, m->x0, 1, cr))) goto done;
    for (int d = 0; d < 3; d++) cr[d] -= cl[d];
    out->L_lids_ref = norm3(cr);

    if (!isfinite(out->R) || !isfinite(out->L) || !isfinite(out->L_lids) || !isfinite(out->eps_thth)) {
        tp_error_set(TP_ERR_NUMERIC, "tp_geom_central: non-finite radius or length");
        rc = TP_ERR_NUMERIC;
    }
done:
    rings_free(&r);
    tp_count("geom.central", 1);
    tp_time_add("geom.central", tp_wtime() - t0);
    return rc;
}

/* ---- 2. lid angle ---------------------------------------------------- */

int tp_geom_kappa_from_lids(const tp_mesh *m, const double *x, double L, double R, tp_geom_lids_out *out)
{
    if (!m || !x || !out || !m->tri || !(L > 0) || !(R >= 0) || !isfinite(L) || !isfinite(R)) {
        tp_error_set(TP_ERR_INPUT, "tp_geom_kappa_from_lids: need a mesh, x, L > 0 and R >= 0 (L %g, R %g)",
                     L, R);
        return TP_ERR_INPUT;
    }
    memset(out, 0, sizeof *out);
    double sum_all = 0;
    long n_all = 0;
    for (int lid = 0; lid < 2; lid++) {
        const double a[3] = {0, 0, lid ? 1.0 : -1.0};
        if (!m->lid_tri[lid] || m->nlid_tri[lid] <= 0) {
            tp_error_set(TP_ERR_INPUT, "tp_geom_kappa_from_lids: %s lid has no triangles", lid ? "right" : "left");
            return TP_ERR_INPUT;
        }
        double sum = 0;
        for (int q = 0; q < m->nlid_tri[lid]; q++) {
            int t = m->lid_tri[lid][q];
            const double *p0 = x + 3 * m->tri[3 * t], *p1 = x + 3 * m->tri[3 * t + 1],
                         *p2 = x + 3 * m->tri[3 * t + 2];
            double e1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
            double e2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
            double nt[3];
            cross3(e1, e2, nt);
            double len = norm3(nt);
            if (!(len > 0) || !isfinite(len)) {
                tp_error_set(TP_ERR_NUMERIC, "tp_geom_kappa_from_lids: lid triangle %d is degenerate or non-finite", t);
                return TP_ERR_NUMERIC;
            }
            double dv[3] = {nt[0] / len - a[0], nt[1] / len - a[1], nt[2] / len - a[2]};
            sum += dot3(dv, dv);
        }
        /* 1 - cos g = mean|n - a|^2 / 2 = 2 sin^2(g / 2). */
        double h = sqrt(sum / m->nlid_tri[lid]) / 2;
        double g = 2 * asin(h < 1 ? h : 1);
        if (lid) out->gamma_right = g;
        else out->gamma_left = g;
        sum_all += sum;
        n_all += m->nlid_tri[lid];
    }
    double h = sqrt(sum_all / (double)n_all) / 2;
    out->gamma = 2 * asin(h < 1 ? h : 1);
    double den = L - 2 * R * out->gamma;
    if (!(den > 0)) {
        tp_error_set(TP_ERR_NUMERIC, "tp_geom_kappa_from_lids: L - 2 R gamma = %g <= 0 (gamma %g, L %g, R %g): "
                     "the innermost line would fold", den, out->gamma, L, R);
        return TP_ERR_NUMERIC;
    }
    out->K = 2 * out->gamma / L;
    out->kappa = 2 * out->gamma / den;
    tp_count("geom.lids", 1);
    return TP_OK;
}

/* ---- 3.-5. medial axis and sections ---------------------------------- */

void tp_geom_opts_default(tp_geom_opts *o)
{
    o->window = 3;
    o->fold_window = 0;
    o->central_frac = 0.10;
    o->end_frac = 0.10;
    o->fit_frac = 0.5;
}

tp_geom_profile *tp_geom_profile_create(int n)
{
    if (n < 1) {
        tp_error_set(TP_ERR_INPUT, "tp_geom_profile_create: n = %d", n);
        return NULL;
    }
    tp_geom_profile *p = tp_calloc(1, sizeof *p);
    if (!p) return NULL;
    p->n = n;
    p->c = tp_malloc((size_t)9 * n * sizeof(double));
    if (!p->c) {
        free(p);
        return NULL;
    }
    /* One block: c (3n) then s, K, kappa, Rx, Ry, Rin (n each). */
    p->s = p->c + 3 * n;
    p->K = p->s + n;
    p->kappa = p->K + n;
    p->Rx = p->kappa + n;
    p->Ry = p->Rx + n;
    p->Rin = p->Ry + n;
    return p;
}

void tp_geom_profile_free(tp_geom_profile **p)
{
    if (!p || !*p) return;
    free((*p)->c);
    TP_FREE(*p);
}

/* Distance from c along e1 to the ring surface: the parabola through
 * (psi, r) of the three vertices of smallest |psi| on the e1 side,
 * evaluated at psi = 0; the nearest vertex's r when they do not bracket 0
 * or two share an angle. */
static int innermost_distance(const rings *r, const double *x, int k, const double c[3], const double e1[3],
                              const double e2[3], double *rin)
{
    double bp[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, br[3] = {0, 0, 0}; /* sorted by |psi| */
    int nb = 0;
    for (int q = r->start[k]; q < r->start[k + 1]; q++) {
        const double *p = x + 3 * r->vert[q];
        double d[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
        double u1 = dot3(d, e1), u2 = dot3(d, e2);
        if (!(u1 > 0)) continue;
        double psi = atan2(u2, u1), rr = hypot(u1, u2);
        int j = nb < 3 ? nb : 3;
        if (j == 3 && fabs(psi) >= fabs(bp[2])) continue;
        if (j == 3) j = 2;
        while (j > 0 && fabs(bp[j - 1]) > fabs(psi)) {
            bp[j] = bp[j - 1];
            br[j] = br[j - 1];
            j--;
        }
        bp[j] = psi;
        br[j] = rr;
        if (nb < 3) nb++;
    }
    if (nb == 0) {
        tp_error_set(TP_ERR_NUMERIC, "geometry: ring %d has no vertex on its inner side", k);
        return TP_ERR_NUMERIC;
    }
    *rin = br[0];
    if (nb < 3) return TP_OK;
    double lo = fmin(bp[0], fmin(bp[1], bp[2])), hi = fmax(bp[0], fmax(bp[1], bp[2]));
    double sep = fmin(fabs(bp[0] - bp[1]), fmin(fabs(bp[0] - bp[2]), fabs(bp[1] - bp[2])));
    if (lo > 0 || hi < 0 || sep < 1e-12) return TP_OK;
    double v = 0;
    for (int a = 0; a < 3; a++) {
        double l = 1;
        for (int b = 0; b < 3; b++)
            if (b != a) l *= (0 - bp[b]) / (bp[a] - bp[b]);
        v += l * br[a];
    }
    *rin = v;
    return TP_OK;
}

/* Plane, principal radii and innermost distance of ring k about its raw
 * centroid c, with b the bending direction of the medial axis there. */
static int ring_section(const rings *r, const double *x, int k, const double c[3], const double b[3],
                        double *Rx, double *Ry, double *Rin)
{
    double A[3][3] = {{0}}, w[3], V[3][3];
    int cnt = r->start[k + 1] - r->start[k];
    for (int q = r->start[k]; q < r->start[k + 1]; q++) {
        const double *p = x + 3 * r->vert[q];
        double d[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) A[i][j] += d[i] * d[j];
    }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) A[i][j] /= cnt;
    sym3_eig(A, w, V);
    double nrm[3] = {V[0][0], V[1][0], V[2][0]};
    double u1[3] = {V[0][2], V[1][2], V[2][2]}, u2[3] = {V[0][1], V[1][1], V[2][1]};
    double e1[3], e2[3], bn = dot3(b, nrm);
    for (int d = 0; d < 3; d++) e1[d] = b[d] - bn * nrm[d];
    double le = norm3(e1);
    if (!(le > 1e-8)) {
        tp_error_set(TP_ERR_NUMERIC, "geometry: ring %d lies across the bending direction", k);
        return TP_ERR_NUMERIC;
    }
    for (int d = 0; d < 3; d++) e1[d] /= le;
    cross3(nrm, e1, e2);
    /* The axis nearer to the bending direction carries Ry. */
    double r1 = sqrt(2 * fmax(w[2], 0)), r2 = sqrt(2 * fmax(w[1], 0));
    if (fabs(dot3(u1, e1)) >= fabs(dot3(u2, e1))) {
        *Ry = r1;
        *Rx = r2;
    } else {
        *Ry = r2;
        *Rx = r1;
    }
    return innermost_distance(r, x, k, c, e1, e2, Rin);
}

static int axis_check_opts(const tp_geom_opts *o)
{
    if (o->window < 1 || o->window % 2 == 0 || (o->fold_window > o->window && o->fold_window % 2 == 0) ||
        !(o->central_frac > 0 && o->central_frac <= 1) || !(o->end_frac >= 0 && o->end_frac < 0.5) ||
        !(o->fit_frac > 0 && o->fit_frac <= 1)) {
        tp_error_set(TP_ERR_INPUT, "tp_geom_axis: window %d must be odd >= 1, fold_window %d odd when above it, "
                     "central_frac %g and fit_frac %g in (0, 1], end_frac %g in [0, 0.5)", o->window,
                     o->fold_window, o->central_frac, o->fit_frac, o->end_frac);
        return TP_ERR_INPUT;
    }
    return TP_OK;
}

/* Centred moving average of n points over w (odd) of them, the window
 * shrunk symmetrically at the ends. */
static void smooth(const double *c, int n, int w, double *out)
{
    int hw = w / 2;
    for (int i = 0; i < n; i++) {
        int h = hw < i ? hw : i;
        if (h > n - 1 - i) h = n - 1 - i;
        for (int d = 0; d < 3; d++) {
            double sum = 0;
            for (int j = i - h; j <= i + h; j++) sum += c[3 * j + d];
            out[3 * i + d] = sum / (2 * h + 1);
        }
    }
}

/* Arc length s and curvature K (the second difference over the arc length)
 * of the polyline c. TP_ERR_NUMERIC for coincident points. */
static int arc_and_curvature(const double *c, int n, double *s, double *K)
{
    s[0] = 0;
    for (int i = 1; i < n; i++) {
        double t[3] = {c[3 * i] - c[3 * i - 3], c[3 * i + 1] - c[3 * i - 2], c[3 * i + 2] - c[3 * i - 1]};
        double si = norm3(t);
        if (!(si > 0)) {
            tp_error_set(TP_ERR_NUMERIC, "tp_geom_axis: medial axis points %d and %d coincide", i - 1, i);
            return TP_ERR_NUMERIC;
        }
        s[i] = s[i - 1] + si;
    }
    for (int i = 1; i < n - 1; i++) {
        const double *a = c + 3 * (i - 1), *b = c + 3 * i, *e = c + 3 * (i + 1);
        double sa = s[i] - s[i - 1], sb = s[i + 1] - s[i], dt[3];
        for (int d = 0; d < 3; d++) dt[d] = (e[d] - b[d]) / sb - (b[d] - a[d]) / sa;
        K[i] = norm3(dt) / (0.5 * (sa + sb));
    }
    K[0] = K[1];
    K[n - 1] = K[n - 2];
    return TP_OK;
}

/* K_fit (geometry.h): the least-squares slope of the segments' unwrapped
 * turning angle phi against their midpoints' arc length, over the segments
 * between rings i0 .. i1 (at least two). */
static double turning_rate(const double *c, const double *s, int i0, int i1)
{
    double n = 0, S = 0, P = 0, SP = 0, SS = 0, prev = 0, off = 0;
    for (int k = i0; k < i1; k++) {
        const double *a = c + 3 * k, *b = a + 3;
        double phi = atan2(-(b[1] - a[1]), b[2] - a[2]) + off, sk = 0.5 * (s[k] + s[k + 1]) - s[i0];
        if (k > i0) { /* unwrap: consecutive segments turn by far less than pi */
            while (phi - prev > M_PI) phi -= 2 * M_PI, off -= 2 * M_PI;
            while (phi - prev < -M_PI) phi += 2 * M_PI, off += 2 * M_PI;
        }
        prev = phi;
        n += 1, S += sk, P += phi, SP += sk * phi, SS += sk * sk;
    }
    return (n * SP - S * P) / (n * SS - S * S);
}

int tp_geom_axis(const tp_mesh *m, const double *x, const tp_geom_opts *o, tp_geom_axis_out *out,
                 tp_geom_profile *prof)
{
    double t0 = tp_wtime();
    tp_geom_opts def;
    if (!o) {
        tp_geom_opts_default(&def);
        o = &def;
    }
    if (!x || !out) {
        tp_error_set(TP_ERR_INPUT, "tp_geom_axis: need x and out");
        return TP_ERR_INPUT;
    }
    int rc = axis_check_opts(o);
    if (rc) return rc;
    rings r;
    if ((rc = rings_build(m, &r))) return rc;
    int n = r.n;
    tp_geom_profile *p = prof;
    if (p && p->n != n) {
        tp_error_set(TP_ERR_INPUT, "tp_geom_axis: profile has %d rings, mesh %d", p->n, n);
        rings_free(&r);
        return TP_ERR_INPUT;
    }
    if (!p && !(p = tp_geom_profile_create(n))) {
        rings_free(&r);
        return TP_ERR_NOMEM;
    }
    /* raw centroids, then (fold test) their wider average, its arc length and K */
    double *craw = tp_malloc((size_t)8 * n * sizeof *craw);
    if (!craw) {
        rc = TP_ERR_NOMEM;
        goto done;
    }
    memset(out, 0, sizeof *out);
    for (int k = 0; k < n; k++)
        if ((rc = ring_centroid(&r, x, k, craw + 3 * k))) goto done;

    smooth(craw, n, o->window, p->c);
    if ((rc = arc_and_curvature(p->c, n, p->s, p->K))) goto done;
    /* The fold test's curvature (header): K itself, or that of the wider
     * average, computed in the scratch after craw. */
    const double *Kf = p->K;
    if (o->fold_window > o->window) {
        double *cf = craw + 3 * n, *sf = cf + 3 * n, *Kw = sf + n;
        smooth(craw, n, o->fold_window, cf);
        if ((rc = arc_and_curvature(cf, n, sf, Kw))) goto done;
        Kf = Kw;
    }

    int c0, c1;
    central_range(n, o->central_frac, &c0, &c1);
    if (c0 < 1) c0 = 1;
    if (c1 > n - 2) c1 = n - 2;
    for (int i = 0; i < n; i++) {
        int lo = i > 0 ? i - 1 : 0, hi = i < n - 1 ? i + 1 : n - 1;
        double T[3], b[3];
        for (int d = 0; d < 3; d++) T[d] = p->c[3 * hi + d] - p->c[3 * lo + d];
        double lt = norm3(T);
        /* b = e_x x T: the inward normal of an axis curving towards -y in
         * the y-z plane, whatever angle it has turned through. */
        b[0] = 0;
        b[1] = -T[2] / lt;
        b[2] = T[1] / lt;
        if (!(norm3(b) > 1e-8)) {
            tp_error_set(TP_ERR_NUMERIC, "tp_geom_axis: medial tangent at ring %d is along x", i);
            rc = TP_ERR_NUMERIC;
            goto done;
        }
        if ((rc = ring_section(&r, x, i, craw + 3 * i, b, p->Rx + i, p->Ry + i, p->Rin + i))) goto done;
        double kr = p->K[i] * p->Rin[i];
        const double krf = Kf[i] * p->Rin[i];
        if (kr < 1) {
            p->kappa[i] = p->K[i] / (1 - kr);
        } else if (krf < 1) {
            p->kappa[i] = Kf[i] / (1 - krf);
            tp_count("geom.fold_smoothed", 1);
        } else if (i >= c0 && i <= c1) {
            tp_error_set(TP_ERR_NUMERIC, "tp_geom_axis: central ring %d folded (K Rin = %g >= 1)", i, krf);
            rc = TP_ERR_NUMERIC;
            goto done;
        } else {
            p->kappa[i] = INFINITY;
            out->nfold++;
        }
    }

    out->ring0 = c0;
    out->ring1 = c1;
    double nc = c1 - c0 + 1;
    for (int i = c0; i <= c1; i++) {
        out->K += p->K[i] / nc;
        out->kappa += p->kappa[i] / nc;
        out->Rx += p->Rx[i] / nc;
        out->Ry += p->Ry[i] / nc;
        out->Rin += p->Rin[i] / nc;
    }
    int f0, f1;
    central_range(n, o->fit_frac, &f0, &f1);
    if (f1 - f0 < 2) f0 = f0 > 0 ? f0 - 1 : f0, f1 = f1 < n - 1 ? f1 + 1 : f1; /* two segments at least */
    out->K_fit = turning_rate(p->c, p->s, f0, f1);
    out->length = p->s[n - 1];
    if (!isfinite(out->K) || !isfinite(out->K_fit) || !isfinite(out->kappa) || !isfinite(out->Rx) ||
        !isfinite(out->Ry) || !isfinite(out->Rin) || !isfinite(out->length)) {
        tp_error_set(TP_ERR_NUMERIC, "tp_geom_axis: non-finite central curvature or radii");
        rc = TP_ERR_NUMERIC;
    }
done:
    free(craw);
    if (p != prof) tp_geom_profile_free(&p);
    rings_free(&r);
    tp_count("geom.axis", 1);
    tp_time_add("geom.axis", tp_wtime() - t0);
    return rc;
}

int tp_geom_wrinkle_range(const tp_geom_profile *p, double end_frac, int *i0, int *count)
{
    if (!p || !i0 || !count || !(end_frac >= 0 && end_frac < 0.5)) {
        tp_error_set(TP_ERR_INPUT, "tp_geom_wrinkle_range: end_frac %g must be in [0, 0.5)", end_frac);
        return TP_ERR_INPUT;
    }
    double S = p->s[p->n - 1], a = end_frac * S, b = (1 - end_frac) * S;
    /* Relative slack so that a ring exactly at the cut is kept. */
    double tol = 1e-12 * S;
    int lo = 0, hi = p->n - 1;
    while (lo < p->n && p->s[lo] < a - tol) lo++;
    while (hi >= 0 && p->s[hi] > b + tol) hi--;
    if (hi - lo + 1 < 8) {
        tp_error_set(TP_ERR_INPUT, "tp_geom_wrinkle_range: %d rings left after excluding %g at each end (need 8)",
                     hi - lo + 1 > 0 ? hi - lo + 1 : 0, end_frac);
        return TP_ERR_INPUT;
    }
    *i0 = lo;
    *count = hi - lo + 1;
    return TP_OK;
}
