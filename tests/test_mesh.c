/* test_mesh.c - the capped tube generator and the topology builder.
 *
 * Closedness and orientation are checked independently of topology.c (sorted
 * directed-edge keys), volumes against closed forms of the polyhedra the
 * generator builds, and qualities against the lattice's own closed forms.
 */
#include "testutil.h"

#include <string.h>

#include "mesh/mesh.h"

static tp_mesh *make(double R0, double L0, double edge, long nvert, int align)
{
    tp_mesh_opts o = { R0, L0, edge, nvert, align };
    tp_mesh *m = tp_mesh_create(&o);
    if (!m) fail_msg("tp_mesh_create: %s", tp_error_msg());
    return m;
}

static int cmp_ll(const void *a, const void *b)
{
    long long x = *(const long long *)a, y = *(const long long *)b;
    return (x > y) - (x < y);
}

static int is_rotation(const int *t, int a, int b, int c)
{
    for (int r = 0; r < 3; r++)
        if (t[r] == a && t[(r + 1) % 3] == b && t[(r + 2) % 3] == c) return 1;
    return 0;
}

/* A closed, consistently oriented surface: every directed edge once, its
 * reverse present; V - E + F = 2; the header's edge and hinge conventions. */
static void check_closed(const tp_mesh *m)
{
    assert_int_equal(m->nv - m->ne + m->nt, 2);
    assert_int_equal(m->nh, m->ne);
    assert_int_equal(2 * m->ne, 3 * m->nt);
    long long n = m->nv, nd = 3L * m->nt;
    long long *key = malloc((size_t)nd * sizeof *key);
    assert_non_null(key);
    for (int t = 0; t < m->nt; t++)
        for (int k = 0; k < 3; k++) key[3 * t + k] = m->tri[3 * t + k] * n + m->tri[3 * t + (k + 1) % 3];
    qsort(key, (size_t)nd, sizeof *key, cmp_ll);
    for (long long i = 0; i < nd; i++) {
        if (i > 0 && key[i] == key[i - 1]) fail_msg("directed edge %lld -> %lld twice", key[i] / n, key[i] % n);
        long long rev = (key[i] % n) * n + key[i] / n;
        if (!bsearch(&rev, key, (size_t)nd, sizeof *key, cmp_ll))
            fail_msg("edge %lld -> %lld has no reverse", key[i] / n, key[i] % n);
    }
    free(key);
    for (int e = 0; e < m->ne; e++) {
        int i = m->edge[2 * e], j = m->edge[2 * e + 1];
        assert_true(i < j);
        if (e > 0) {
            int pi = m->edge[2 * e - 2], pj = m->edge[2 * e - 1];
            assert_true(pi < i || (pi == i && pj < j));
        }
        const int *h = m->hinge + 4 * e;
        assert_int_equal(h[0], i);
        assert_int_equal(h[1], j);
        assert_true(is_rotation(m->tri + 3 * m->hinge_tri[2 * e], i, j, h[2]));
        assert_true(is_rotation(m->tri + 3 * m->hinge_tri[2 * e + 1], j, i, h[3]));
        const double *a = m->x0 + 3 * i, *b = m->x0 + 3 * j;
        double l = sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
        assert_true(m->l0[e] == l);
    }
}

static void tri_normal(const tp_mesh *m, int t, double n[3])
{
    const double *a = m->x0 + 3 * m->tri[3 * t], *b = m->x0 + 3 * m->tri[3 * t + 1], *c = m->x0 + 3 * m->tri[3 * t + 2];
    double u[3] = { b[0] - a[0], b[1] - a[1], b[2] - a[2] }, w[3] = { c[0] - a[0], c[1] - a[1], c[2] - a[2] };
    n[0] = u[1] * w[2] - u[2] * w[1], n[1] = u[2] * w[0] - u[0] * w[2], n[2] = u[0] * w[1] - u[1] * w[0];
}

/* ---- hand-made meshes ---------------------------------------------------- */

static tp_mesh *raw_mesh(int nv, const double *x, int nt, const int *tri)
{
    tp_mesh *m = tp_calloc(1, sizeof *m);
    m->nv = nv, m->nt = nt, m->R0 = 1.0, m->L0 = 1.0;
    m->x0 = malloc((size_t)nv * 3 * sizeof *m->x0);
    m->tri = malloc((size_t)nt * 3 * sizeof *m->tri);
    memcpy(m->x0, x, (size_t)nv * 3 * sizeof *x);
    memcpy(m->tri, tri, (size_t)nt * 3 * sizeof *tri);
    return m;
}

/* The outward faces of a positively oriented tetrahedron (a, b, c, d). */
static void tet_faces(int a, int b, int c, int d, int *t)
{
    int f[12] = { a, c, b, a, b, d, a, d, c, b, c, d };
    memcpy(t, f, sizeof f);
}

static const double tet_x[12] = { 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1 };

static void test_tetrahedron(void **state)
{
    int tri[12];
    tet_faces(0, 1, 2, 3, tri);
    tp_mesh *m = raw_mesh(4, tet_x, 4, tri);
    assert_int_equal(tp_mesh_build_topology(m), TP_OK);
    check_closed(m);
    static const int edges[12] = { 0, 1, 0, 2, 0, 3, 1, 2, 1, 3, 2, 3 };
    assert_memory_equal(m->edge, edges, sizeof edges);
    /* the unit corner tetrahedron: V = 1/6; round-off of a few operations */
    assert_close(tp_mesh_volume(m, m->x0), 1.0 / 6.0, 1e-15);
    /* face (0, 2, 1) lies on z = 0: the left lid; its edges are rim hinges */
    assert_int_equal(m->nlid_tri[0], 1);
    assert_int_equal(m->lid_tri[0][0], 0);
    assert_int_equal(m->nlid_tri[1], 0);
    assert_int_equal(m->nlid_vert[0], 3);
    for (int e = 0; e < m->ne; e++) {
        int on_lid = m->edge[2 * e + 1] != 3;
        assert_int_equal(m->hinge_kind[e], on_lid ? TP_HINGE_RIM : TP_HINGE_BODY);
    }
    static const unsigned char vl[4] = { 1, 1, 1, 0 };
    assert_memory_equal(m->vert_lid, vl, 4);
    /* derived hoops: z levels 0 and 1 */
    static const int ring[4] = { 0, 0, 0, 1 };
    assert_memory_equal(m->ring, ring, sizeof ring);
    assert_int_equal(m->nring, 2);
    assert_int_equal(m->nper, 3);
    assert_close(m->edge_mean, (3.0 + 3.0 * sqrt(2.0)) / 6.0, 1e-15);
    tp_mesh_free(&m);
    assert_null(m);
}

static const double oct_x[21] = { 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 5, 5, 5 };
static const int oct_t[24] = { 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5 };

static void expect_error(tp_mesh *m, const char *word)
{
    tp_error_clear();
    int rc = tp_mesh_build_topology(m);
    if (rc != TP_ERR_INPUT || !strstr(tp_error_msg(), word))
        fail_msg("expected TP_ERR_INPUT mentioning '%s', got %d: %s", word, rc, tp_error_msg());
    tp_mesh_free(&m);
}

static void test_topology_errors(void **state)
{
    tp_mesh *m = raw_mesh(6, oct_x, 8, oct_t);
    assert_int_equal(tp_mesh_build_topology(m), TP_OK);
    check_closed(m);
    /* regular octahedron of circumradius 1: V = 4/3 */
    assert_close(tp_mesh_volume(m, m->x0), 4.0 / 3.0, 1e-15);
    tp_mesh_free(&m);

    expect_error(raw_mesh(6, oct_x, 6, oct_t + 6), "boundary edge");
    int t[48];
    memcpy(t, oct_t, sizeof oct_t);
    t[1] = oct_t[2], t[2] = oct_t[1];
    expect_error(raw_mesh(6, oct_x, 8, t), "inconsistent orientation");
    for (int i = 0; i < 8; i++) t[3 * i] = oct_t[3 * i], t[3 * i + 1] = oct_t[3 * i + 2], t[3 * i + 2] = oct_t[3 * i + 1];
    expect_error(raw_mesh(6, oct_x, 8, t), "not positive");
    expect_error(raw_mesh(7, oct_x, 8, oct_t), "no triangle");
    memcpy(t, oct_t, sizeof oct_t);
    t[4] = 9;
    expect_error(raw_mesh(6, oct_x, 8, t), "outside");
    t[4] = t[3];
    expect_error(raw_mesh(6, oct_x, 8, t), "repeats");

    /* two tetrahedra on one edge (0, 1), and on one vertex 0 */
    double x[21] = { 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, -1, 0, 0, 0, -1, -1, 0, 0 };
    tet_faces(0, 1, 2, 3, t);
    tet_faces(0, 1, 4, 5, t + 12);
    expect_error(raw_mesh(6, x, 8, t), "non-manifold edge");
    double y[21] = { 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, -1, 0, 0, 0, -1, 0, 0, 0, -1 };
    tet_faces(0, 5, 4, 6, t + 12);
    expect_error(raw_mesh(7, y, 8, t), "non-manifold vertex");
}

/* ---- the generated tube -------------------------------------------------- */

/* Closed, outward, and with the enclosed volume of the polyhedron built.
 * Circumferential: hoops alternately turned by pi/n make every band between
 * hoops an antiprism band; the prismatoid formula h/6 (A1 + A2 + 4 Amid) is
 * exact for it (Amid: the regular 2n-gon of circumradius R cos(pi/2n)):
 * V = L0 n R0^2 sin(pi/n) (1 + 2 cos(pi/n)) / 3. Longitudinal: the vertices
 * lie on n generator lines, so the body is the prism over the n-gon:
 * V = L0 (n/2) R0^2 sin(2 pi/n). Flat lids add nothing. Summation error of
 * 1e4 terms of O(R0^2 a): ~1e-13 relative, so 1e-10. Both lie between the
 * inscribed prism (n/2) R0^2 sin(2 pi/n) L0 and the cylinder pi R0^2 L0. */
static void check_tube(const tp_mesh *m, double R, double L)
{
    check_closed(m);
    int n = m->nper;
    double V = tp_mesh_volume(m, m->x0);
    double prism = 0.5 * n * R * R * sin(2.0 * M_PI / n) * L, cyl = M_PI * R * R * L;
    double exact = m->align == TP_ALIGN_CIRCUMFERENTIAL ? L * n * R * R * sin(M_PI / n) * (1.0 + 2.0 * cos(M_PI / n)) / 3.0
                                                       : prism;
    assert_rel(V, exact, 1e-10);
    assert_true(V < cyl);
    assert_true(V >= prism * (1.0 - 1e-10));

    for (int t = 0; t < m->nt; t++) {
        double nrm[3];
        tri_normal(m, t, nrm);
        const double *a = m->x0 + 3 * m->tri[3 * t], *b = m->x0 + 3 * m->tri[3 * t + 1], *c = m->x0 + 3 * m->tri[3 * t + 2];
        if (m->tri_lid[t] == 0) {
            double cx = a[0] + b[0] + c[0], cy = a[1] + b[1] + c[1];
            if (!(nrm[0] * cx + nrm[1] * cy > 0)) fail_msg("body triangle %d not outward", t);
        } else {
            /* all three on one plane z = const: the normal is exactly along z */
            double sgn = m->tri_lid[t] == 1 ? -1.0 : 1.0;
            assert_true(nrm[0] == 0 && nrm[1] == 0 && sgn * nrm[2] > 0);
            assert_true(a[2] == (m->tri_lid[t] == 1 ? 0.0 : L));
        }
    }
}

/* Lid sets, hinge kinds, rings: each lid is a triangulated disc with V
 * vertices, B = nper of them on the rim, so 2 V - B - 2 triangles; its edges
 * are the rim hinges (2 nper in all, the ~90 deg fold) and flat lid hinges. */
static void check_lids(const tp_mesh *m)
{
    int n = m->nper;
    for (int s = 0; s < 2; s++) {
        double z = s ? m->L0 : 0.0;
        int nv = 0;
        for (int v = 0; v < m->nv; v++) {
            int on = m->x0[3 * v + 2] == z;
            nv += on;
            assert_int_equal(m->vert_lid[v] == s + 1, on);
        }
        assert_int_equal(m->nlid_vert[s], nv);
        assert_int_equal(m->nlid_tri[s], 2 * nv - n - 2);
        for (int i = 0; i < m->nlid_tri[s]; i++) assert_int_equal(m->tri_lid[m->lid_tri[s][i]], s + 1);
        for (int i = 0; i < m->nlid_vert[s]; i++) {
            int v = m->lid_vert[s][i];
            assert_int_equal(m->vert_lid[v], s + 1);
            if (i > 0) assert_true(v > m->lid_vert[s][i - 1]);
        }
    }
    int nrim = 0;
    for (int h = 0; h < m->nh; h++) {
        double na[3], nb[3];
        tri_normal(m, m->hinge_tri[2 * h], na);
        tri_normal(m, m->hinge_tri[2 * h + 1], nb);
        double c = (na[0] * nb[0] + na[1] * nb[1] + na[2] * nb[2]) /
                   sqrt((na[0] * na[0] + na[1] * na[1] + na[2] * na[2]) * (nb[0] * nb[0] + nb[1] * nb[1] + nb[2] * nb[2]));
        int ka = m->tri_lid[m->hinge_tri[2 * h]], kb = m->tri_lid[m->hinge_tri[2 * h + 1]];
        int kind = ka == kb ? (ka ? TP_HINGE_LID : TP_HINGE_BODY) : TP_HINGE_RIM;
        assert_int_equal(m->hinge_kind[h], kind);
        if (kind == TP_HINGE_RIM) nrim++, assert_true(fabs(c) < 0.2);
        if (kind == TP_HINGE_LID) assert_close(c, 1.0, 1e-15);
    }
    assert_int_equal(nrim, 2 * n);
    for (int v = 0; v < m->nv; v++) {
        const double *x = m->x0 + 3 * v;
        int interior = m->vert_lid[v] && fabs(hypot(x[0], x[1]) - m->R0) > 1e-12;
        if (interior) {
            assert_int_equal(m->ring[v], -1);
            assert_true(m->phi0[v] == 0.0);
        } else {
            assert_true(m->ring[v] >= 0 && m->ring[v] < m->nring);
            assert_close(x[2], m->ring[v] * m->hoop_dz, 1e-12 * m->L0);
            assert_true(m->phi0[v] == atan2(x[1], x[0]));
            if (m->vert_lid[v]) assert_int_equal(m->ring[v], m->vert_lid[v] == 1 ? 0 : m->nring - 1);
        }
    }
}

static double lid_min_angle_deg(const tp_mesh *m)
{
    double amin = 180.0;
    for (int t = 0; t < m->nt; t++) {
        if (!m->tri_lid[t]) continue;
        for (int k = 0; k < 3; k++) {
            const double *o = m->x0 + 3 * m->tri[3 * t + k], *p = m->x0 + 3 * m->tri[3 * t + (k + 1) % 3],
                         *q = m->x0 + 3 * m->tri[3 * t + (k + 2) % 3];
            double u0 = p[0] - o[0], u1 = p[1] - o[1], w0 = q[0] - o[0], w1 = q[1] - o[1];
            double a = atan2(fabs(u0 * w1 - u1 * w0), u0 * w0 + u1 * w1) * 180.0 / M_PI;
            amin = fmin(amin, a);
        }
    }
    return amin;
}

static void test_circumferential(void **state)
{
    tp_mesh *m = make(1.0, 10.0, 0.1, 0, TP_ALIGN_CIRCUMFERENTIAL);
    check_tube(m, 1.0, 10.0);
    check_lids(m);
    assert_int_equal(m->nper % 2, 0);
    assert_int_equal(m->nv, 2 * m->nlid_vert[0] + m->nper * (m->nring - 2));

    /* every body triangle is the isosceles one with base the hoop chord c and
     * legs l = sqrt(cd^2 + dz^2), cd the chord of pi/n: the body quality is
     * that closed form (to rounding of the positions, 1e-9). It is within 1%
     * of equilateral since dz was stretched by at most one hoop (nring is
     * odd) over L0/dz ~ 115 hoops: edges within 1.05, angles above 59 deg. */
    tp_mesh_quality q;
    tp_mesh_quality_get(m, &q);
    int n = m->nper;
    double c = 2.0 * sin(M_PI / n), cd = 2.0 * sin(M_PI / (2.0 * n)), l = hypot(cd, m->hoop_dz);
    double base = acos(c / (2.0 * l)) * 180.0 / M_PI, apex = 180.0 - 2.0 * base;
    assert_close(q.body_edge_ratio, fmax(c, l) / fmin(c, l), 1e-9);
    assert_true(q.body_edge_ratio < 1.05);
    assert_close(q.body_angle_min_deg, fmin(base, apex), 1e-9);
    assert_true(q.body_angle_min_deg > 59.0);
    /* lids: the hexagonal disc on circles; its worst triangles, next to the
     * spokes (radial edge h = R0/Q, tangential steps ~1.05 h), have ~44 deg
     * and edges up to ~1.45 h: bounds 40 deg and 1.6 */
    assert_true(lid_min_angle_deg(m) > 40.0);
    assert_true(q.angle_min_deg > 40.0);
    assert_true(q.edge_ratio < 1.6);
    tp_mesh_free(&m);
}

static void test_longitudinal(void **state)
{
    /* edges 0.1 and 0.105: 72 and 70 lines (n/2 even and odd, the two mirror
     * placements of the lines) */
    for (int pass = 0; pass < 2; pass++) {
        tp_mesh *m = make(1.0, 10.0, pass ? 0.105 : 0.1, 0, TP_ALIGN_LONGITUDINAL);
        assert_int_equal((m->nper / 2) % 2, pass);
        check_tube(m, 1.0, 10.0);
        check_lids(m);
        /* rows alternate lines; both rims are full rows */
        assert_int_equal(m->nv, 2 * m->nlid_vert[0] + (m->nring - 2) * (m->nper / 2));

        /* closed forms of the lattice: line edges a = 2 dz, diagonals d =
         * sqrt(c^2 + dz^2), rim chords c and half edges dz; the smallest
         * angle is in the right triangle (c, dz) at a rim (~30 deg) unless
         * the isosceles (a, d, d) has a smaller one */
        tp_mesh_quality q;
        tp_mesh_quality_get(m, &q);
        double c = 2.0 * sin(M_PI / m->nper), dz = m->hoop_dz, a = 2.0 * dz, d = hypot(c, dz);
        double rim = atan2(fmin(c, dz), fmax(c, dz)) * 180.0 / M_PI;
        double apex = 2.0 * asin(dz / d) * 180.0 / M_PI, base = (180.0 - apex) / 2.0;
        double emax = fmax(fmax(a, d), c), emin = fmin(dz, c);
        assert_close(q.body_edge_ratio, emax / emin, 1e-9);
        assert_close(q.body_angle_min_deg, fmin(rim, fmin(apex, base)), 1e-9);
        assert_true(q.body_angle_min_deg > 29.0);
        assert_true(lid_min_angle_deg(m) > 40.0);
        tp_mesh_free(&m);
    }
}

/* The paper's sizes (L0 = 24 R0) within 0.5%, closed. */
static void test_paper_sizes(void **state)
{
    const long target[3] = { 113117, 113117, 230534 };
    const int align[3] = { TP_ALIGN_CIRCUMFERENTIAL, TP_ALIGN_LONGITUDINAL, TP_ALIGN_CIRCUMFERENTIAL };
    for (int i = 0; i < 3; i++) {
        tp_mesh *m = make(1.0, 24.0, 0, target[i], align[i]);
        assert_true(fabs((double)m->nv - target[i]) <= 0.005 * target[i]);
        check_closed(m);
        assert_int_equal(m->nt, 2 * m->nv - 4);
        tp_mesh_quality q;
        tp_mesh_quality_get(m, &q);
        if (align[i] == TP_ALIGN_CIRCUMFERENTIAL) assert_true(q.body_edge_ratio < 1.05);
        assert_true(q.angle_min_deg > 29.0);
        tp_mesh_free(&m);
    }
}

/* x -> -x maps the mesh onto itself bitwise (vertices and oriented
 * triangles, orientation reversed by the reflection); the two lids are
 * mirror images under z -> L0 - z, vertex for vertex. */
typedef struct { double z, y, x; int v; } vkey;
static int cmp_vert(const void *a, const void *b)
{
    const vkey *p = a, *q = b;
    if (p->z != q->z) return p->z < q->z ? -1 : 1;
    if (p->y != q->y) return p->y < q->y ? -1 : 1;
    if (p->x != q->x) return p->x < q->x ? -1 : 1;
    return 0;
}
static int cmp_tri(const void *a, const void *b) { return memcmp(a, b, 3 * sizeof(int)); }
static void canon(int *t)
{
    while (t[0] > t[1] || t[0] > t[2]) { int s = t[0]; t[0] = t[1], t[1] = t[2], t[2] = s; }
}

static void check_mirror(const tp_mesh *m)
{
    int nv = m->nv, *mir = malloc((size_t)nv * sizeof *mir);
    vkey *ord = malloc((size_t)nv * sizeof *ord);
    int *ts = malloc((size_t)m->nt * 3 * sizeof *ts);
    for (int v = 0; v < nv; v++) ord[v] = (vkey){ m->x0[3 * v + 2], m->x0[3 * v + 1], m->x0[3 * v], v };
    qsort(ord, (size_t)nv, sizeof *ord, cmp_vert);
    for (int v = 0; v < nv; v++) {
        vkey probe = { m->x0[3 * v + 2], m->x0[3 * v + 1], -m->x0[3 * v], -1 };
        vkey *hit = bsearch(&probe, ord, (size_t)nv, sizeof *ord, cmp_vert);
        if (!hit) fail_msg("vertex %d has no mirror image", v);
        mir[v] = hit->v;
    }
    memcpy(ts, m->tri, (size_t)m->nt * 3 * sizeof *ts);
    for (int t = 0; t < m->nt; t++) canon(ts + 3 * t);
    qsort(ts, (size_t)m->nt, 3 * sizeof *ts, cmp_tri);
    for (int t = 0; t < m->nt; t++) {
        int im[3] = { mir[m->tri[3 * t]], mir[m->tri[3 * t + 2]], mir[m->tri[3 * t + 1]] };
        canon(im);
        if (!bsearch(im, ts, (size_t)m->nt, 3 * sizeof *ts, cmp_tri))
            fail_msg("triangle %d (%d %d %d, lid %d) has no mirror image", t, m->tri[3 * t], m->tri[3 * t + 1], m->tri[3 * t + 2], m->tri_lid[t]);
    }
    /* lids: same (x, y), vertex for vertex, and the same triangles reversed */
    assert_int_equal(m->nlid_vert[0], m->nlid_vert[1]);
    assert_int_equal(m->nlid_tri[0], m->nlid_tri[1]);
    for (int i = 0; i < m->nlid_vert[0]; i++) {
        const double *a = m->x0 + 3 * m->lid_vert[0][i], *b = m->x0 + 3 * m->lid_vert[1][i];
        assert_true(a[0] == b[0] && a[1] == b[1] && a[2] == 0.0 && b[2] == m->L0);
        mir[m->lid_vert[0][i]] = m->lid_vert[1][i];
    }
    for (int i = 0; i < m->nlid_tri[0]; i++) {
        const int *a = m->tri + 3 * m->lid_tri[0][i], *b = m->tri + 3 * m->lid_tri[1][i];
        assert_true(is_rotation(b, mir[a[0]], mir[a[2]], mir[a[1]]));
    }
    free(ord), free(mir), free(ts);
}

/* A sweep of sizes, so that both placements of the longitudinal lines
 * (n/2 even, odd) and ties of the zipper are met: the rim (n, offset 0) and
 * the ring 6(Q-1) inside it have coinciding edge midpoints when n = 20 mod
 * 24 (n = 140 from edge 0.0449, n = 20 from edge ~0.31). */
static void test_mirror_symmetry(void **state)
{
    int seen[2][2] = { { 0, 0 }, { 0, 0 } }, ties = 0;
    for (int al = 0; al < 2; al++)
        for (double e = 0.0449; e < 0.6; e *= 1.12) {
            tp_mesh *m = make(1.0, 2.5, e, 0, al);
            check_mirror(m);
            seen[al][(m->nper / 2) % 2] = 1;
            ties += al == 0 && m->nper % 24 == 20;
            tp_mesh_free(&m);
        }
    assert_true(seen[1][0] && seen[1][1]);
    assert_true(ties >= 2);
}

/* An external mesh (positions and triangles only, not even R0 and L0) gets
 * the same lids, hoops and angles from topology as the generator gave. */
static void test_external_mesh(void **state)
{
    tp_mesh *g = make(1.0, 4.0, 0.2, 0, TP_ALIGN_CIRCUMFERENTIAL);
    tp_mesh *m = raw_mesh(g->nv, g->x0, g->nt, g->tri);
    m->R0 = m->L0 = 0; /* unknown: derived from the extent */
    assert_int_equal(tp_mesh_build_topology(m), TP_OK);
    assert_true(m->L0 == g->L0);
    assert_close(m->R0, g->R0, 1e-15);
    assert_int_equal(m->ne, g->ne);
    assert_memory_equal(m->edge, g->edge, (size_t)g->ne * 2 * sizeof(int));
    assert_memory_equal(m->hinge, g->hinge, (size_t)g->nh * 4 * sizeof(int));
    assert_memory_equal(m->tri_lid, g->tri_lid, (size_t)g->nt);
    assert_memory_equal(m->vert_lid, g->vert_lid, (size_t)g->nv);
    assert_memory_equal(m->hinge_kind, g->hinge_kind, (size_t)g->nh);
    assert_memory_equal(m->ring, g->ring, (size_t)g->nv * sizeof(int));
    assert_memory_equal(m->phi0, g->phi0, (size_t)g->nv * sizeof(double));
    assert_int_equal(m->nring, g->nring);
    assert_int_equal(m->nper, g->nper);
    /* a second build (rebuilding arrays in place) gives the same */
    assert_int_equal(tp_mesh_build_topology(m), TP_OK);
    assert_memory_equal(m->edge, g->edge, (size_t)g->ne * 2 * sizeof(int));
    tp_mesh_free(&m);
    tp_mesh_free(&g);
}

/* The volume is translation invariant: the centroid shift leaves only the
 * rounding of coordinates of size 1e3 (1e3 eps relative to O(1) differences,
 * ~1e-13), so 1e-11. A NaN is reported, not returned silently. */
static void test_volume(void **state)
{
    tp_mesh *m = make(1.0, 3.0, 0.25, 0, TP_ALIGN_LONGITUDINAL);
    double V = tp_mesh_volume(m, m->x0);
    double *x = malloc((size_t)m->nv * 3 * sizeof *x);
    for (int v = 0; v < m->nv; v++) x[3 * v] = m->x0[3 * v] + 1e3, x[3 * v + 1] = m->x0[3 * v + 1] - 2e3, x[3 * v + 2] = m->x0[3 * v + 2] + 5e2;
    assert_rel(tp_mesh_volume(m, x), V, 1e-11);
    /* uniform scaling by s scales V by s^3 (exactly for s = 2) */
    for (int i = 0; i < 3 * m->nv; i++) x[i] = 2.0 * m->x0[i];
    assert_rel(tp_mesh_volume(m, x), 8.0 * V, 1e-14);
    tp_error_clear();
    x[7] = NAN;
    assert_true(isnan(tp_mesh_volume(m, x)));
    assert_int_equal(tp_error_code(), TP_ERR_NUMERIC);
    free(x);
    tp_mesh_free(&m);
}

static void test_bad_options(void **state)
{
    const tp_mesh_opts bad[] = {
        { 0.0, 10.0, 0.1, 0, 0 },   { -1.0, 10.0, 0.1, 0, 0 }, { NAN, 10.0, 0.1, 0, 0 },
        { 1.0, 1.9, 0.1, 0, 0 },    { 1.0, INFINITY, 0.1, 0, 0 }, { 1.0, 10.0, 1.0, 0, 0 },
        { 1.0, 10.0, 2.0, 0, 1 },   { 1.0, 10.0, 0.0, 0, 0 },  { 1.0, 10.0, -0.1, 0, 0 },
        { 1.0, 10.0, 0.1, -5, 0 },  { 1.0, 10.0, 0.1, 10, 0 }, { 1.0, 10.0, 0.1, 0, 7 },
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        tp_error_clear();
        tp_mesh *m = tp_mesh_create(&bad[i]);
        if (m) fail_msg("bad options %zu accepted", i);
        assert_int_equal(tp_error_code(), TP_ERR_INPUT);
        assert_true(strlen(tp_error_msg()) > 0);
    }
    tp_error_clear();
    assert_null(tp_mesh_create(NULL));
    assert_int_equal(tp_error_code(), TP_ERR_INPUT);
    /* nvert overrides edge (even an invalid one) */
    tp_mesh_opts o = { 1.0, 4.0, 5.0, 2000, 0 };
    long before = tp_counter_get("mesh.create");
    tp_mesh *m = tp_mesh_create(&o);
    assert_non_null(m);
    assert_int_equal(tp_counter_get("mesh.create"), before + 1);
    tp_mesh_free(&m);
    tp_mesh_free(&m); /* NULL is fine */
}

/* The mirror z -> L0 - z (mirror.c): an involution onto the vertices whose
 * reference positions are mirror images, mapping triangles to triangles;
 * the reference state is at zero defect about the middle hoop; a field
 * u_y odd in z - L0/2 has parity -1, one even in it +1; a mesh whose one
 * vertex moved has no map. */
/* The symmetric and antisymmetric parts (tp_mirror_symmetrize,
 * tp_mirror_antisymmetrize), with u the even field of test_z_mirror_map and
 * w an odd one (a bend in y, odd in z): for the mode u + 0.3 w the
 * antisymmetric part is 0.3 w to round-off, parity -1, and a second pass
 * changes nothing; the even u alone goes to 0. For the state x0 + 0.01
 * (u + w) the symmetric part is x0 + 0.01 u: defect 0, fv (on the plane)
 * unchanged, and x moved by half its defect (RMS, in edges: x - Mx =
 * 0.02 w). */
static void check_mirror_parts(const tp_mesh *m, const int *mir, int fv, const double *u)
{
    const int n = 3 * m->nv;
    double *w = malloc(sizeof(double) * n), *a = malloc(sizeof(double) * n), *x = malloc(sizeof(double) * n);
    for (int v = 0; v < m->nv; v++) {
        const double d = m->x0[3 * v + 2] - 0.5 * m->L0;
        w[3 * v] = 0;
        w[3 * v + 1] = d * d * d; /* odd in z, in y */
        w[3 * v + 2] = m->x0[3 * v + 1] * d * d; /* even in z, along z: odd under M (u_z -> -u_z) */
    }
    assert_close(tp_mirror_parity(m, mir, w), -1, 1e-12);
    for (int i = 0; i < n; i++) a[i] = u[i] + 0.3 * w[i];
    tp_mirror_antisymmetrize(m, mir, a);
    double e = 0, wn = 0;
    for (int i = 0; i < n; i++) { e = fmax(e, fabs(a[i] - 0.3 * w[i])); wn = fmax(wn, fabs(w[i])); }
    assert_true(e < 1e-13 * wn);
    assert_close(tp_mirror_parity(m, mir, a), -1, 1e-12);
    memcpy(x, a, sizeof(double) * n);
    tp_mirror_antisymmetrize(m, mir, x);
    for (int i = 0; i < n; i++) assert_true(x[i] == a[i]);
    memcpy(a, u, sizeof(double) * n);
    tp_mirror_antisymmetrize(m, mir, a);
    for (int i = 0; i < n; i++) assert_true(fabs(a[i]) < 1e-13 * wn);
    /* the state (u and w vanish on the middle plane, so fv does not move) */
    for (int c = 0; c < 3; c++) assert_true(u[3 * fv + c] == 0 && w[3 * fv + c] == 0);
    for (int i = 0; i < n; i++) x[i] = m->x0[i] + 0.01 * (u[i] + w[i]);
    const double def = tp_mirror_defect(m, mir, x, fv);
    assert_true(def > 1e-4);
    memcpy(a, x, sizeof(double) * n);
    tp_mirror_symmetrize(m, mir, a, fv);
    assert_true(tp_mirror_defect(m, mir, a, fv) < 1e-12);
    for (int c = 0; c < 3; c++) assert_true(a[3 * fv + c] == x[3 * fv + c]);
    for (int i = 0; i < n; i++) assert_true(fabs(a[i] - (m->x0[i] + 0.01 * u[i])) < 1e-12);
    double ss = 0;
    for (int i = 0; i < n; i++) ss += (a[i] - x[i]) * (a[i] - x[i]);
    assert_close(sqrt(ss / m->nv) / m->edge_mean, 0.5 * def, 1e-10 * def);
    free(w); free(a); free(x);
}

/* tp_mirror_resolve on an operator that commutes with the mirror,
 * H p = D p + c M p, D diagonal with d_v = 1 + (z_v - L0/2)^2 (even, the
 * same for v and m(v)): a symmetric p has p.Hp / p.p = p.Dp / p.p + c, an
 * antisymmetric one that less c. For the mixed mode u + w (u even, w odd)
 * with c = +-1 the part kept is w or u, scaled to |u + w|, of parity -1 or
 * +1, the quotients exact; a mode of one parity is left alone. */
typedef struct { const tp_mesh *m; const int *mir; double c; } mirror_op;

static void mirror_apply(void *ctx, const double *p, double *hp)
{
    const mirror_op *o = ctx;
    for (int v = 0; v < o->m->nv; v++) {
        const double d = o->m->x0[3 * v + 2] - 0.5 * o->m->L0, *pm = p + 3 * o->mir[v];
        for (int k = 0; k < 3; k++) hp[3 * v + k] = (1 + d * d) * p[3 * v + k] + o->c * (k == 2 ? -pm[k] : pm[k]);
    }
}

static double quotient(const tp_mesh *m, const double *p, double c)
{
    double pdp = 0, pp = 0;
    for (int v = 0; v < m->nv; v++) {
        const double d = m->x0[3 * v + 2] - 0.5 * m->L0;
        for (int k = 0; k < 3; k++) { pdp += (1 + d * d) * p[3 * v + k] * p[3 * v + k]; pp += p[3 * v + k] * p[3 * v + k]; }
    }
    return pdp / pp + c;
}

static void check_mirror_resolve(const tp_mesh *m, const int *mir, const double *u)
{
    const int n = 3 * m->nv;
    double *w = malloc(sizeof(double) * n), *a = malloc(sizeof(double) * n);
    for (int v = 0; v < m->nv; v++) {
        const double d = m->x0[3 * v + 2] - 0.5 * m->L0;
        w[3 * v] = m->x0[3 * v] * d;
        w[3 * v + 1] = d * d * d;
        w[3 * v + 2] = m->x0[3 * v + 1] * d * d;
    }
    assert_close(tp_mirror_parity(m, mir, w), -1, 1e-12);
    double uu = 0;
    for (int i = 0; i < n; i++) uu += (u[i] + w[i]) * (u[i] + w[i]);
    for (int sgn = -1; sgn <= 1; sgn += 2) {
        mirror_op o = { m, mir, sgn };
        for (int i = 0; i < n; i++) a[i] = u[i] + w[i];
        double q[2];
        int par;
        assert_int_equal(tp_mirror_resolve(m, mir, a, mirror_apply, &o, q, &par), TP_OK);
        const double qs = quotient(m, u, sgn), qa = quotient(m, w, -sgn);
        assert_close(q[0], qs, 1e-12 * fabs(qs));
        assert_close(q[1], qa, 1e-12 * fabs(qa));
        assert_int_equal(par, qa < qs ? -1 : 1);
        assert_int_equal(par, -sgn); /* c = +1 lifts the symmetric part */
        const double *kept = par < 0 ? w : u;
        double kk = 0, e = 0, aa = 0;
        for (int i = 0; i < n; i++) kk += kept[i] * kept[i];
        for (int i = 0; i < n; i++) {
            e = fmax(e, fabs(a[i] - sqrt(uu / kk) * kept[i]));
            aa += a[i] * a[i];
        }
        assert_true(e < 1e-12 * sqrt(uu));
        assert_close(aa, uu, 1e-12 * uu);
        assert_close(tp_mirror_parity(m, mir, a), par, 1e-12);
        /* one parity already: unchanged */
        memcpy(a, w, sizeof(double) * n);
        assert_int_equal(tp_mirror_resolve(m, mir, a, mirror_apply, &o, q, &par), TP_OK);
        assert_int_equal(par, 0);
        assert_memory_equal(a, w, sizeof(double) * n);
    }
    free(w); free(a);
}

static void test_z_mirror_map(void **state)
{
    for (int al = 0; al < 2; al++)
        for (double e = 0.09; e < 0.5; e *= 1.37) {
            tp_mesh *m = make(1.0, 3.0, e, 0, al);
            int *mir = tp_mesh_mirror_map(m);
            if (!mir) fail_msg("alignment %d, edge %g: %s", al, e, tp_error_msg());
            int fv = -1;
            for (int v = 0; v < m->nv; v++) {
                assert_int_equal(mir[mir[v]], v);
                const double *p = m->x0 + 3 * v, *q = m->x0 + 3 * mir[v];
                assert_true(fabs(q[0] - p[0]) < 1e-12 && fabs(q[1] - p[1]) < 1e-12 && fabs(q[2] - (m->L0 - p[2])) < 1e-12);
                if (mir[v] == v && fv < 0 && m->vert_lid[v] == 0) fv = v;
            }
            assert_true(fv >= 0); /* a vertex on the middle plane */
            /* triangles map onto triangles, orientation reversed (canon, cmp_tri
             * as check_mirror uses them) */
            int *ts = malloc((size_t)m->nt * 3 * sizeof *ts);
            memcpy(ts, m->tri, (size_t)m->nt * 3 * sizeof *ts);
            for (int t = 0; t < m->nt; t++) canon(ts + 3 * t);
            qsort(ts, (size_t)m->nt, 3 * sizeof *ts, cmp_tri);
            for (int t = 0; t < m->nt; t++) {
                int im[3] = { mir[m->tri[3 * t]], mir[m->tri[3 * t + 2]], mir[m->tri[3 * t + 1]] };
                canon(im);
                assert_non_null(bsearch(im, ts, (size_t)m->nt, 3 * sizeof *ts, cmp_tri));
            }
            free(ts);
            assert_true(tp_mirror_defect(m, mir, m->x0, fv) < 1e-12);
            double *u = calloc(3 * (size_t)m->nv, sizeof(double));
            for (int v = 0; v < m->nv; v++) u[3 * v + 1] = m->x0[3 * v + 2] - 0.5 * m->L0;
            assert_close(tp_mirror_parity(m, mir, u), -1, 1e-12);
            for (int v = 0; v < m->nv; v++) {
                const double d = m->x0[3 * v + 2] - 0.5 * m->L0;
                u[3 * v + 1] = d * d;
                u[3 * v + 2] = d; /* an axial stretch: even */
            }
            assert_close(tp_mirror_parity(m, mir, u), 1, 1e-12);
            check_mirror_parts(m, mir, fv, u);
            check_mirror_resolve(m, mir, u);
            free(u);
            free(mir);
            m->x0[3 * (m->nv / 3)] += 1e-6 * e; /* one vertex off its mirror image */
            assert_null(tp_mesh_mirror_map(m));
            assert_int_equal(tp_error_code(), TP_ERR_INTERNAL);
            tp_error_clear();
            tp_mesh_free(&m);
        }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tetrahedron),     cmocka_unit_test(test_topology_errors),
        cmocka_unit_test(test_circumferential), cmocka_unit_test(test_longitudinal),
        cmocka_unit_test(test_paper_sizes),     cmocka_unit_test(test_mirror_symmetry),
        cmocka_unit_test(test_external_mesh),   cmocka_unit_test(test_volume),
        cmocka_unit_test(test_bad_options),     cmocka_unit_test(test_z_mirror_map),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
