/* topology.c - edges, hinges, lid sets, rest lengths, quality and volume of a
 * closed oriented triangle mesh (generated or read from a file).
 *
 * Edges: the 3 nt directed half-edges (tri[3t+k] -> tri[3t+(k+1)%3]) are
 * sorted by the key (min, max) with two counting-sort passes (by max, then
 * stably by min): O(nt + nv), no hashing, and the edges come out sorted.
 * Each key must hold exactly two half-edges of opposite directions; then
 * the edge (i < j) has the triangle a holding i -> j and b holding j -> i,
 * so a = (i, j, k) and b = (j, i, l) as cyclic rotations of tri[] (mesh.h).
 * A walk around every vertex (crossing to the other triangle of the edge that
 * ends at the vertex) must visit all its triangles: one fan, not several.
 * Together these make the surface a closed, consistently oriented 2-manifold;
 * V = 1/6 sum x0 . (x1 x x2) > 0 then says the orientation is outward.
 *
 * R0 and L0, when not positive, are taken as the largest distance from the
 * axis and the largest z. Lids: tri_lid is kept when present (the generator
 * sets it) and otherwise derived from z: a triangle with its three vertices
 * on z = 0 (z = L0, to 1e-9 max(R0, L0)) belongs to the left (right) lid.
 * vert_lid follows from tri_lid, hinge kinds from the lids of the two
 * triangles. Rings: kept when present; otherwise the vertices touching a
 * body triangle are grouped by z level (same tolerance; nring, nper = the
 * size of hoop 0 are set) and lid-interior vertices get -1.
 *
 * Volume: positions relative to their centroid, so the sum does not lose the
 * digits a far-off origin would cost (the result is translation invariant).
 *
 * Failure modes (TP_ERR_INPUT, with the first offending item named): index
 * out of range, repeated vertex in a triangle, non-finite coordinate, unused
 * vertex, boundary edge, non-manifold edge or vertex, inconsistent or inward
 * orientation, zero-length edge, coordinates so large that a length or the
 * volume overflows, a vertex or hinge shared by the two lids.
 * TP_ERR_NOMEM on allocation failure. On error the mesh keeps whatever
 * arrays it had, so tp_mesh_free still works. tp_mesh_volume records
 * TP_ERR_NUMERIC (and returns the NaN) when positions are not finite, and
 * TP_ERR_INPUT (returning NaN) without a mesh. tp_mesh_quality_get leaves
 * zeros for a mesh without topology.
 */
#include "mesh/mesh.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int he_from(const int *tri, int h) { return tri[h]; }
static int he_to(const int *tri, int h) { return tri[h - h % 3 + (h % 3 + 1) % 3]; }

static int check_input(const tp_mesh *m)
{
    if (!m || !m->x0 || !m->tri || m->nv < 4 || m->nt < 4) {
        tp_error_set(TP_ERR_INPUT, "mesh topology: need at least 4 vertices and 4 triangles");
        return TP_ERR_INPUT;
    }
    if (m->nt % 2 != 0 || (long)m->nt * 3 > 0x7fffffffL) {
        tp_error_set(TP_ERR_INPUT, "mesh topology: %d triangles cannot close a surface", m->nt);
        return TP_ERR_INPUT;
    }
    for (long i = 0; i < 3L * m->nv; i++)
        if (!isfinite(m->x0[i])) {
            tp_error_set(TP_ERR_INPUT, "mesh topology: vertex %ld has a non-finite coordinate", i / 3);
            return TP_ERR_INPUT;
        }
    for (int t = 0; t < m->nt; t++) {
        const int *v = m->tri + 3 * t;
        for (int k = 0; k < 3; k++)
            if (v[k] < 0 || v[k] >= m->nv) {
                tp_error_set(TP_ERR_INPUT, "mesh topology: triangle %d has vertex %d outside [0, %d)", t, v[k], m->nv);
                return TP_ERR_INPUT;
            }
        if (v[0] == v[1] || v[1] == v[2] || v[2] == v[0]) {
            tp_error_set(TP_ERR_INPUT, "mesh topology: triangle %d repeats a vertex (%d %d %d)", t, v[0], v[1], v[2]);
            return TP_ERR_INPUT;
        }
    }
    return TP_OK;
}

/* Stable counting sort of the ids in `in` by key(id) in [0, nkey). */
static void counting_sort(const int *in, int *out, int n, const int *key, int nkey, int *cnt)
{
    memset(cnt, 0, (size_t)(nkey + 1) * sizeof *cnt);
    for (int i = 0; i < n; i++) cnt[key[in[i]] + 1]++;
    for (int k = 0; k < nkey; k++) cnt[k + 1] += cnt[k];
    for (int i = 0; i < n; i++) out[cnt[key[in[i]]]++] = in[i];
}

/* Sorted half-edges -> edges and hinges; fills he_edge (half-edge -> edge). */
static int pair_half_edges(tp_mesh *m, const int *order, int *he_edge)
{
    const int *tri = m->tri;
    int nh = 3 * m->nt, e = 0;
    for (int s = 0; s < nh;) {
        int h = order[s], lo = he_from(tri, h), hi = he_to(tri, h);
        if (lo > hi) { int t = lo; lo = hi; hi = t; }
        int g = s + 1;
        while (g < nh) {
            int h2 = order[g], a = he_from(tri, h2), b = he_to(tri, h2);
            if ((a < b ? a : b) != lo || (a < b ? b : a) != hi) break;
            g++;
        }
        if (g - s == 1) {
            tp_error_set(TP_ERR_INPUT, "mesh topology: boundary edge (%d, %d) of triangle %d", lo, hi, h / 3);
            return TP_ERR_INPUT;
        }
        if (g - s > 2) {
            tp_error_set(TP_ERR_INPUT, "mesh topology: non-manifold edge (%d, %d) shared by %d triangles", lo, hi, g - s);
            return TP_ERR_INPUT;
        }
        int h1 = order[s], h2 = order[s + 1];
        if (he_from(tri, h1) == he_from(tri, h2)) {
            tp_error_set(TP_ERR_INPUT, "mesh topology: inconsistent orientation of triangles %d and %d at edge (%d, %d)",
                         h1 / 3, h2 / 3, lo, hi);
            return TP_ERR_INPUT;
        }
        if (he_from(tri, h1) != lo) { int t = h1; h1 = h2; h2 = t; }
        m->edge[2 * e] = lo, m->edge[2 * e + 1] = hi;
        int *hg = m->hinge + 4 * e;
        hg[0] = lo, hg[1] = hi;
        hg[2] = tri[h1 - h1 % 3 + (h1 % 3 + 2) % 3];
        hg[3] = tri[h2 - h2 % 3 + (h2 % 3 + 2) % 3];
        m->hinge_tri[2 * e] = h1 / 3, m->hinge_tri[2 * e + 1] = h2 / 3;
        he_edge[h1] = he_edge[h2] = e;
        e++;
        s = g;
    }
    return TP_OK;
}

/* Every vertex must be used and its triangles must form one fan. */
static int check_vertex_fans(const tp_mesh *m, const int *he_edge, int *deg, int *first)
{
    const int *tri = m->tri;
    for (int v = 0; v < m->nv; v++) deg[v] = 0, first[v] = -1;
    for (int h = 0; h < 3 * m->nt; h++) {
        int v = tri[h];
        deg[v]++;
        if (first[v] < 0) first[v] = h;
    }
    for (int v = 0; v < m->nv; v++) {
        if (deg[v] == 0) {
            tp_error_set(TP_ERR_INPUT, "mesh topology: vertex %d belongs to no triangle", v);
            return TP_ERR_INPUT;
        }
        int h = first[v], steps = 0;
        do {
            /* the half-edge of this triangle that ends at v; its twin starts at v */
            int t = h / 3, hin = 3 * t + (h % 3 + 2) % 3, e = he_edge[hin];
            int t2 = m->hinge_tri[2 * e] == t ? m->hinge_tri[2 * e + 1] : m->hinge_tri[2 * e];
            int k = 0;
            while (tri[3 * t2 + k] != v) k++;
            h = 3 * t2 + k;
            steps++;
        } while (h != first[v] && steps <= deg[v]);
        if (steps != deg[v]) {
            tp_error_set(TP_ERR_INPUT, "mesh topology: non-manifold vertex %d (%d triangles, a fan of %d)", v, deg[v], steps);
            return TP_ERR_INPUT;
        }
    }
    return TP_OK;
}

/* External meshes may come without R0 and L0: the largest distance from the
 * axis and the largest z (the body spans [0, L0] by convention). */
static void dims_derive(tp_mesh *m)
{
    if (m->R0 > 0 && m->L0 > 0) return;
    double r = 0, z = 0;
    for (int v = 0; v < m->nv; v++) {
        const double *x = m->x0 + 3 * v;
        r = fmax(r, hypot(x[0], x[1]));
        z = fmax(z, x[2]);
    }
    if (!(m->R0 > 0)) m->R0 = r;
    if (!(m->L0 > 0)) m->L0 = z;
}

static int lids_derive(tp_mesh *m)
{
    double tol = 1e-9 * fmax(m->R0, m->L0);
    if (!m->tri_lid) {
        m->tri_lid = tp_malloc((size_t)m->nt);
        if (!m->tri_lid) return TP_ERR_NOMEM;
        for (int t = 0; t < m->nt; t++) {
            int on0 = 1, on1 = 1;
            for (int k = 0; k < 3; k++) {
                double z = m->x0[3 * m->tri[3 * t + k] + 2];
                on0 &= fabs(z) <= tol;
                on1 &= fabs(z - m->L0) <= tol;
            }
            m->tri_lid[t] = on0 ? 1 : on1 ? 2 : 0;
        }
    }
    if (!m->vert_lid) {
        m->vert_lid = tp_malloc((size_t)m->nv);
        if (!m->vert_lid) return TP_ERR_NOMEM;
    }
    memset(m->vert_lid, 0, (size_t)m->nv);
    for (int t = 0; t < m->nt; t++) {
        int s = m->tri_lid[t];
        if (s > 2) {
            tp_error_set(TP_ERR_INPUT, "mesh topology: triangle %d has lid id %d", t, s);
            return TP_ERR_INPUT;
        }
        for (int k = 0; s && k < 3; k++) {
            int v = m->tri[3 * t + k];
            if (m->vert_lid[v] && m->vert_lid[v] != s) {
                tp_error_set(TP_ERR_INPUT, "mesh topology: vertex %d belongs to both lids", v);
                return TP_ERR_INPUT;
            }
            m->vert_lid[v] = (unsigned char)s;
        }
    }
    for (int s = 0; s < 2; s++) {
        TP_FREE(m->lid_tri[s]);
        TP_FREE(m->lid_vert[s]);
        int nt = 0, nv = 0;
        for (int t = 0; t < m->nt; t++) nt += m->tri_lid[t] == s + 1;
        for (int v = 0; v < m->nv; v++) nv += m->vert_lid[v] == s + 1;
        m->lid_tri[s] = tp_malloc((size_t)nt * sizeof(int));
        m->lid_vert[s] = tp_malloc((size_t)nv * sizeof(int));
        if (!m->lid_tri[s] || !m->lid_vert[s]) return TP_ERR_NOMEM;
        m->nlid_tri[s] = m->nlid_vert[s] = 0;
        for (int t = 0; t < m->nt; t++)
            if (m->tri_lid[t] == s + 1) m->lid_tri[s][m->nlid_tri[s]++] = t;
        for (int v = 0; v < m->nv; v++)
            if (m->vert_lid[v] == s + 1) m->lid_vert[s][m->nlid_vert[s]++] = v;
    }
    for (int h = 0; h < m->nh; h++) {
        int a = m->tri_lid[m->hinge_tri[2 * h]], b = m->tri_lid[m->hinge_tri[2 * h + 1]];
        if (a && b && a != b) {
            tp_error_set(TP_ERR_INPUT, "mesh topology: hinge (%d, %d) joins the two lids", m->hinge[4 * h], m->hinge[4 * h + 1]);
            return TP_ERR_INPUT;
        }
        m->hinge_kind[h] = (unsigned char)(a == b ? (a ? TP_HINGE_LID : TP_HINGE_BODY) : TP_HINGE_RIM);
    }
    return TP_OK;
}

typedef struct { double z; int v; } zkey;
static int cmp_z(const void *a, const void *b)
{
    const zkey *p = a, *q = b;
    int c = (p->z > q->z) - (p->z < q->z);
    return c ? c : (p->v > q->v) - (p->v < q->v);
}

/* External meshes: hoops are the z levels of vertices touching the body. */
static int rings_derive(tp_mesh *m)
{
    if (!m->phi0) {
        m->phi0 = tp_calloc((size_t)m->nv, sizeof *m->phi0);
        if (!m->phi0) return TP_ERR_NOMEM;
        for (int t = 0; t < m->nt; t++)
            if (!m->tri_lid[t])
                for (int k = 0; k < 3; k++) {
                    const double *x = m->x0 + 3 * m->tri[3 * t + k];
                    m->phi0[m->tri[3 * t + k]] = atan2(x[1], x[0]);
                }
    }
    if (m->ring) return TP_OK;
    m->ring = tp_malloc((size_t)m->nv * sizeof *m->ring);
    zkey *ids = tp_malloc((size_t)m->nv * sizeof *ids);
    if (!m->ring || !ids) { free(ids); return TP_ERR_NOMEM; }
    for (int v = 0; v < m->nv; v++) m->ring[v] = -1;
    for (int t = 0; t < m->nt; t++)
        if (!m->tri_lid[t])
            for (int k = 0; k < 3; k++) m->ring[m->tri[3 * t + k]] = 0;
    int n = 0;
    for (int v = 0; v < m->nv; v++)
        if (m->ring[v] == 0) ids[n].z = m->x0[3 * v + 2], ids[n++].v = v;
    qsort(ids, (size_t)n, sizeof *ids, cmp_z);
    double tol = 1e-9 * fmax(m->R0, m->L0);
    int r = 0, nfirst = 0;
    for (int i = 0; i < n; i++) {
        if (i > 0 && ids[i].z - ids[i - 1].z > tol) r++;
        if (r == 0) nfirst++;
        m->ring[ids[i].v] = r;
    }
    m->nring = n ? r + 1 : 0;
    m->nper = nfirst;
    free(ids);
    return TP_OK;
}

static void topology_free(tp_mesh *m)
{
    TP_FREE(m->edge);
    TP_FREE(m->l0);
    TP_FREE(m->hinge);
    TP_FREE(m->hinge_tri);
    TP_FREE(m->hinge_kind);
    m->ne = m->nh = 0;
}

static int topology(tp_mesh *m, int *order, int *tmp, int *key, int *cnt)
{
    int nh3 = 3 * m->nt;
    /* key: max vertex, then min vertex (LSD order) */
    for (int h = 0; h < nh3; h++) {
        int a = he_from(m->tri, h), b = he_to(m->tri, h);
        key[h] = a > b ? a : b;
        tmp[h] = h;
    }
    counting_sort(tmp, order, nh3, key, m->nv, cnt);
    for (int h = 0; h < nh3; h++) {
        int a = he_from(m->tri, h), b = he_to(m->tri, h);
        key[h] = a < b ? a : b;
    }
    counting_sort(order, tmp, nh3, key, m->nv, cnt);

    topology_free(m);
    m->ne = m->nh = nh3 / 2;
    m->edge = tp_malloc((size_t)m->ne * 2 * sizeof *m->edge);
    m->l0 = tp_malloc((size_t)m->ne * sizeof *m->l0);
    m->hinge = tp_malloc((size_t)m->nh * 4 * sizeof *m->hinge);
    m->hinge_tri = tp_malloc((size_t)m->nh * 2 * sizeof *m->hinge_tri);
    m->hinge_kind = tp_malloc((size_t)m->nh);
    if (!m->edge || !m->l0 || !m->hinge || !m->hinge_tri || !m->hinge_kind) return TP_ERR_NOMEM;
    int *he_edge = order; /* the sorted order lives on in tmp */
    int rc = pair_half_edges(m, tmp, he_edge);
    if (rc == TP_OK) rc = check_vertex_fans(m, he_edge, key, cnt);
    if (rc != TP_OK) return rc;

    double sum = 0;
    for (int e = 0; e < m->ne; e++) {
        const double *xi = m->x0 + 3 * m->edge[2 * e], *xj = m->x0 + 3 * m->edge[2 * e + 1];
        double d0 = xi[0] - xj[0], d1 = xi[1] - xj[1], d2 = xi[2] - xj[2];
        m->l0[e] = sqrt(d0 * d0 + d1 * d1 + d2 * d2);
        if (!(m->l0[e] > 0)) {
            tp_error_set(TP_ERR_INPUT, "mesh topology: edge (%d, %d) has zero length", m->edge[2 * e], m->edge[2 * e + 1]);
            return TP_ERR_INPUT;
        }
        sum += m->l0[e];
        /* finite coordinates can still overflow in the difference or the squares */
        if (!isfinite(sum)) {
            tp_error_set(TP_ERR_INPUT, "mesh topology: edge lengths overflow at edge (%d, %d) (coordinates too large)",
                         m->edge[2 * e], m->edge[2 * e + 1]);
            return TP_ERR_INPUT;
        }
    }
    m->edge_mean = sum / m->ne;

    double V = tp_mesh_volume(m, m->x0);
    if (!(V > 0)) {
        tp_error_set(TP_ERR_INPUT, "mesh topology: enclosed volume %g is not positive (triangles oriented inward?)", V);
        return TP_ERR_INPUT;
    }
    if (!isfinite(V)) {
        tp_error_set(TP_ERR_INPUT, "mesh topology: enclosed volume overflows (coordinates too large)");
        return TP_ERR_INPUT;
    }
    dims_derive(m);
    if ((rc = lids_derive(m)) != TP_OK) return rc;
    return rings_derive(m);
}

int tp_mesh_build_topology(tp_mesh *m)
{
    double t0 = tp_wtime();
    int rc = check_input(m);
    if (rc != TP_OK) return rc;
    size_t nh3 = 3 * (size_t)m->nt;
    int *order = tp_malloc(nh3 * sizeof *order), *tmp = tp_malloc(nh3 * sizeof *tmp);
    int *key = tp_malloc((nh3 > (size_t)m->nv ? nh3 : (size_t)m->nv) * sizeof *key);
    int *cnt = tp_malloc(((size_t)m->nv + 1) * sizeof *cnt);
    rc = (order && tmp && key && cnt) ? topology(m, order, tmp, key, cnt) : TP_ERR_NOMEM;
    free(order), free(tmp), free(key), free(cnt);
    if (rc != TP_OK) topology_free(m);
    tp_count("mesh.topology", 1);
    tp_time_add("mesh.topology", tp_wtime() - t0);
    return rc;
}

double tp_mesh_volume(const tp_mesh *m, const double *x)
{
    if (!m || !x || m->nv <= 0 || !m->tri) {
        tp_error_set(TP_ERR_INPUT, "mesh volume: no mesh or positions");
        return NAN;
    }
    double c[3] = { 0, 0, 0 };
    for (int v = 0; v < m->nv; v++)
        for (int d = 0; d < 3; d++) c[d] += x[3 * v + d];
    for (int d = 0; d < 3; d++) c[d] /= m->nv;
    double V = 0;
    for (int t = 0; t < m->nt; t++) {
        const double *p = x + 3 * m->tri[3 * t], *q = x + 3 * m->tri[3 * t + 1], *r = x + 3 * m->tri[3 * t + 2];
        double a0 = p[0] - c[0], a1 = p[1] - c[1], a2 = p[2] - c[2];
        double b0 = q[0] - c[0], b1 = q[1] - c[1], b2 = q[2] - c[2];
        double d0 = r[0] - c[0], d1 = r[1] - c[1], d2 = r[2] - c[2];
        V += a0 * (b1 * d2 - b2 * d1) + a1 * (b2 * d0 - b0 * d2) + a2 * (b0 * d1 - b1 * d0);
    }
    V /= 6.0;
    if (!isfinite(V)) tp_error_set(TP_ERR_NUMERIC, "mesh volume: not finite (%g); positions contain NaN or Inf", V);
    return V;
}

/* Smallest angle of triangle t (radians), atan2(|u x w|, u . w) at each corner. */
static double tri_min_angle(const tp_mesh *m, int t)
{
    double best = M_PI;
    for (int k = 0; k < 3; k++) {
        const double *o = m->x0 + 3 * m->tri[3 * t + k];
        const double *p = m->x0 + 3 * m->tri[3 * t + (k + 1) % 3], *q = m->x0 + 3 * m->tri[3 * t + (k + 2) % 3];
        double u[3] = { p[0] - o[0], p[1] - o[1], p[2] - o[2] }, w[3] = { q[0] - o[0], q[1] - o[1], q[2] - o[2] };
        double cx = u[1] * w[2] - u[2] * w[1], cy = u[2] * w[0] - u[0] * w[2], cz = u[0] * w[1] - u[1] * w[0];
        double a = atan2(sqrt(cx * cx + cy * cy + cz * cz), u[0] * w[0] + u[1] * w[1] + u[2] * w[2]);
        if (a < best) best = a;
    }
    return best;
}

void tp_mesh_quality_get(const tp_mesh *m, tp_mesh_quality *q)
{
    if (!q) return;
    memset(q, 0, sizeof *q);
    if (!m || !m->l0 || !m->hinge_tri || m->ne <= 0) return;
    double emin = HUGE_VAL, emax = 0, bmin = HUGE_VAL, bmax = 0, amin = M_PI, bamin = M_PI;
    for (int e = 0; e < m->ne; e++) {
        double l = m->l0[e];
        emin = fmin(emin, l), emax = fmax(emax, l);
        /* a body edge touches a body triangle (the rim hoop included) */
        int body = !m->tri_lid || !m->tri_lid[m->hinge_tri[2 * e]] || !m->tri_lid[m->hinge_tri[2 * e + 1]];
        if (body) bmin = fmin(bmin, l), bmax = fmax(bmax, l);
    }
    for (int t = 0; t < m->nt; t++) {
        double a = tri_min_angle(m, t);
        amin = fmin(amin, a);
        if (!m->tri_lid || !m->tri_lid[t]) bamin = fmin(bamin, a);
    }
    q->edge_min = emin, q->edge_max = emax, q->edge_ratio = emax / emin;
    q->angle_min_deg = amin * 180.0 / M_PI;
    q->body_edge_ratio = bmax / bmin;
    q->body_angle_min_deg = bamin * 180.0 / M_PI;
}
