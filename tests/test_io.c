/* test_io.c - VTU write/read, CSV tables, and tools/energy_from_files.py.
 *
 * The mesh is hand-built (independent of the generator): a square tube of
 * three hoops of 4 vertices (z = 0, L/2, L), each end closed by a 4-triangle
 * fan around a centre vertex, so it has body, rim and lid-interior edges and
 * hinges, lid-interior vertices (ring -1) and body-only vertices:
 * 14 vertices, 24 triangles, 36 edges = 36 hinges (8 lid, 8 rim, 20 body).
 *
 * The energy test recomputes every term of NOTES.md section 1 here by direct
 * formulas, with edges and hinges found by brute-force triangle pairing (not
 * the script's edge map, not src/model), and compares with the script.
 */
#include "testutil.h"

#include <cjson/cJSON.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "io/output.h"

#define NV 14
#define NT 24
#define LEN 2.5

static char g_dir[256];

static const char *tmp_path(const char *name)
{
    static char buf[4][512];
    static int k;
    k = (k + 1) % 4;
    snprintf(buf[k], sizeof buf[k], "%s/%s", g_dir, name);
    return buf[k];
}

static int vid(int r, int j) { return 4 * r + (j & 3); }

/* Fills a mesh with the hand-built tube (x0, tri, lid flags, ring, phi0 and
 * metadata; no topology: the writer does not need it). */
static void build(tp_mesh *m)
{
    memset(m, 0, sizeof *m);
    m->nv = NV;
    m->nt = NT;
    m->x0 = calloc(3 * NV, sizeof(double));
    m->tri = calloc(3 * NT, sizeof(int));
    m->tri_lid = calloc(NT, 1);
    m->vert_lid = calloc(NV, 1);
    m->ring = calloc(NV, sizeof(int));
    m->phi0 = calloc(NV, sizeof(double));
    for (int r = 0; r < 3; r++)
        for (int j = 0; j < 4; j++) {
            int v = vid(r, j);
            double phi = 0.3 + 2 * M_PI * j / 4;
            m->x0[3 * v] = cos(phi);
            m->x0[3 * v + 1] = sin(phi);
            m->x0[3 * v + 2] = LEN * r / 2;
            m->ring[v] = r;
            m->phi0[v] = phi;
            m->vert_lid[v] = r == 0 ? 1 : r == 2 ? 2 : 0;
        }
    m->x0[3 * 13 + 2] = LEN;
    m->ring[12] = m->ring[13] = -1;
    m->vert_lid[12] = 1;
    m->vert_lid[13] = 2;
    int t = 0;
    /* Outward orientation: e_phi x e_z = e_r on the body; the left fan
     * turns clockwise seen from +z (normal -z), the right one anticlockwise. */
    for (int r = 0; r < 2; r++)
        for (int j = 0; j < 4; j++) {
            int a = vid(r, j), b = vid(r, j + 1), c = vid(r + 1, j + 1), d = vid(r + 1, j);
            int q[6] = { a, b, c, a, c, d };
            memcpy(m->tri + 3 * t, q, sizeof q);
            t += 2;
        }
    for (int j = 0; j < 4; j++, t++) {
        int q[3] = { 12, vid(0, j + 1), vid(0, j) };
        memcpy(m->tri + 3 * t, q, sizeof q);
        m->tri_lid[t] = 1;
    }
    for (int j = 0; j < 4; j++, t++) {
        int q[3] = { 13, vid(2, j), vid(2, j + 1) };
        memcpy(m->tri + 3 * t, q, sizeof q);
        m->tri_lid[t] = 2;
    }
    m->R0 = 1;
    m->L0 = LEN;
    m->edge_mean = 1.2345678901234567;
    m->hoop_dz = LEN / 2;
    m->nring = 3;
    m->nper = 4;
    m->align = 1;
}

static void unbuild(tp_mesh *m)
{
    free(m->x0); free(m->tri); free(m->tri_lid); free(m->vert_lid); free(m->ring); free(m->phi0);
}

static int file_exists(const char *p) { return access(p, F_OK) == 0; }

static char *slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *s = malloc((size_t)n + 1);
    assert_int_equal(fread(s, 1, (size_t)n, f), n);
    s[n] = 0;
    fclose(f);
    return s;
}

static void spit(const char *path, const char *s, size_t n)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(s, 1, n, f), n);
    fclose(f);
}

/* A perturbed state with values that a lossy printer would not reproduce. */
static void state(const tp_mesh *m, double *x, uint64_t seed)
{
    for (int i = 0; i < 3 * NV; i++) x[i] = m->x0[i] + 0.1 * tu_rand(&seed);
    for (int v = 0; v < NV; v++)
        if (m->vert_lid[v] == 2) { x[3 * v] += 0.3; x[3 * v + 1] -= 0.2; }
}

/* ---- VTU ---------------------------------------------------------------- */

static void test_vtu_roundtrip_exact(void **st)
{
    tp_mesh m;
    build(&m);
    double x[3 * NV], y[3 * NV], f1[NV], f3[3 * NV];
    state(&m, x, 7);
    x[0] = 0.1 + 0.2;       /* 0.30000000000000004: needs all 17 digits */
    x[1] = 5e-324;          /* smallest subnormal */
    x[2] = -0.0;
    x[3] = 1.7976931348623157e308;
    x[4] = 1.0 / 3.0;
    for (int v = 0; v < NV; v++) f1[v] = exp(-v) / 7;
    for (int i = 0; i < 3 * NV; i++) f3[i] = sin(i);
    tp_vtu_field fl[2] = { { "energy density", 1, f1 }, { "force", 3, f3 } };
    const char *p = tmp_path("rt.vtu");
    assert_int_equal(tp_vtu_write(p, &m, x, fl, 2), TP_OK);
    assert_false(file_exists(tmp_path("rt.vtu.tmp")));
    memset(y, 0xff, sizeof y);
    assert_int_equal(tp_vtu_read_points(p, NV, y), TP_OK);
    assert_memory_equal(x, y, sizeof x); /* bitwise, -0.0 and subnormal included */
    char *s = slurp(p);
    assert_non_null(strstr(s, "Name=\"force\" NumberOfComponents=\"3\""));
    assert_non_null(strstr(s, "<DataArray type=\"Int32\" Name=\"ring\""));
    free(s);
    unbuild(&m);
}

static void test_vtu_read_mesh(void **st)
{
    tp_mesh m;
    build(&m);
    const char *p = tmp_path("mesh.vtu");
    assert_int_equal(tp_vtu_write(p, &m, m.x0, NULL, 0), TP_OK);
    tp_mesh *r = NULL;
    int rc = tp_vtu_read_mesh(p, &r);
    if (rc) fail_msg("%s", tp_error_msg());
    assert_int_equal(r->nv, NV);
    assert_int_equal(r->nt, NT);
    assert_memory_equal(r->x0, m.x0, 3 * NV * sizeof(double));
    assert_memory_equal(r->tri, m.tri, 3 * NT * sizeof(int));
    assert_memory_equal(r->tri_lid, m.tri_lid, NT);
    assert_memory_equal(r->vert_lid, m.vert_lid, NV);
    assert_memory_equal(r->ring, m.ring, NV * sizeof(int));
    assert_memory_equal(r->phi0, m.phi0, NV * sizeof(double));
    assert_true(r->R0 == m.R0 && r->L0 == m.L0 && r->edge_mean == m.edge_mean && r->hoop_dz == m.hoop_dz);
    assert_true(r->nring == 3 && r->nper == 4 && r->align == 1);
    /* Topology (tp_mesh_build_topology): Euler 14 - 36 + 24 = 2. */
    assert_int_equal(r->ne, 36);
    assert_int_equal(r->nh, 36);
    int kinds[3] = { 0, 0, 0 };
    for (int h = 0; h < r->nh; h++) kinds[r->hinge_kind[h]]++;
    assert_int_equal(kinds[TP_HINGE_BODY], 20);
    assert_int_equal(kinds[TP_HINGE_LID], 8);
    assert_int_equal(kinds[TP_HINGE_RIM], 8);
    /* Rest lengths are distances in x0; a sqrt of a sum of three squares
     * is within a few ulps however it is ordered. */
    for (int e = 0; e < r->ne; e++) {
        const double *a = m.x0 + 3 * r->edge[2 * e], *b = m.x0 + 3 * r->edge[2 * e + 1];
        double d = sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1])
                        + (a[2] - b[2]) * (a[2] - b[2]));
        assert_rel(r->l0[e], d, 1e-15);
    }
    tp_mesh_free(&r);
    assert_null(r);
    unbuild(&m);
}

/* A generated tube survives write -> read_mesh bit for bit, topology
 * included: a run can be recomputed from its files alone. */
static void test_vtu_generated_mesh(void **st)
{
    tp_mesh_opts o = { .R0 = 1, .L0 = 3, .edge = 0.3, .nvert = 0, .align = TP_ALIGN_CIRCUMFERENTIAL };
    tp_mesh *m = tp_mesh_create(&o), *r = NULL;
    if (!m) fail_msg("tp_mesh_create: %s", tp_error_msg());
    const char *p = tmp_path("gen.vtu");
    assert_int_equal(tp_vtu_write(p, m, m->x0, NULL, 0), TP_OK);
    if (tp_vtu_read_mesh(p, &r)) fail_msg("%s", tp_error_msg());
    assert_true(r->nv == m->nv && r->nt == m->nt && r->ne == m->ne && r->nh == m->nh);
#define SAME(a, n) assert_memory_equal(r->a, m->a, (size_t)(n) * sizeof *m->a)
    SAME(x0, 3 * m->nv); SAME(tri, 3 * m->nt); SAME(edge, 2 * m->ne); SAME(l0, m->ne);
    SAME(hinge, 4 * m->nh); SAME(hinge_tri, 2 * m->nh); SAME(hinge_kind, m->nh);
    SAME(tri_lid, m->nt); SAME(vert_lid, m->nv); SAME(ring, m->nv); SAME(phi0, m->nv);
    for (int s = 0; s < 2; s++) {
        assert_true(r->nlid_tri[s] == m->nlid_tri[s] && r->nlid_vert[s] == m->nlid_vert[s]);
        SAME(lid_tri[s], m->nlid_tri[s]); SAME(lid_vert[s], m->nlid_vert[s]);
    }
#undef SAME
    assert_true(r->R0 == m->R0 && r->L0 == m->L0 && r->edge_mean == m->edge_mean
                && r->hoop_dz == m->hoop_dz && r->nring == m->nring && r->nper == m->nper
                && r->align == m->align);
    tp_mesh_free(&r);
    tp_mesh_free(&m);
}

static void test_vtu_refuses_nonfinite(void **st)
{
    tp_mesh m;
    build(&m);
    double x[3 * NV], f1[NV];
    memcpy(x, m.x0, sizeof x);
    for (int v = 0; v < NV; v++) f1[v] = v;
    const char *p = tmp_path("nan.vtu");
    assert_int_equal(tp_vtu_write(p, &m, x, NULL, 0), TP_OK);
    double good[3 * NV];
    memcpy(good, x, sizeof x);

    x[3 * 5 + 1] = NAN;
    assert_int_equal(tp_vtu_write(p, &m, x, NULL, 0), TP_ERR_NUMERIC);
    assert_non_null(strstr(tp_error_msg(), p));
    assert_non_null(strstr(tp_error_msg(), "Points"));
    assert_non_null(strstr(tp_error_msg(), "point 5"));
    x[3 * 5 + 1] = good[3 * 5 + 1];

    f1[9] = -INFINITY;
    tp_vtu_field fl = { "pressure_force", 1, f1 };
    assert_int_equal(tp_vtu_write(p, &m, x, &fl, 1), TP_ERR_NUMERIC);
    assert_non_null(strstr(tp_error_msg(), "pressure_force"));
    f1[9] = 0;

    /* Reserved and malformed names, bad component counts. */
    tp_vtu_field bad[3] = { { "lid", 1, f1 }, { "a<b", 1, f1 }, { "v", 2, f1 } };
    for (int k = 0; k < 3; k++) assert_int_equal(tp_vtu_write(p, &m, x, &bad[k], 1), TP_ERR_INPUT);

    /* The good file survived every refusal, and no temporary was left. */
    double y[3 * NV];
    assert_int_equal(tp_vtu_read_points(p, NV, y), TP_OK);
    assert_memory_equal(y, good, sizeof y);
    assert_false(file_exists(tmp_path("nan.vtu.tmp")));
    unbuild(&m);
}

static void test_vtu_reader_errors(void **st)
{
    tp_mesh m;
    build(&m);
    double y[3 * NV];
    const char *p = tmp_path("err.vtu"), *q = tmp_path("err2.vtu");
    assert_int_equal(tp_vtu_write(p, &m, m.x0, NULL, 0), TP_OK);
    char *s = slurp(p);
    size_t n = strlen(s);

    assert_int_equal(tp_vtu_read_points(tmp_path("missing.vtu"), NV, y), TP_ERR_IO);
    assert_non_null(strstr(tp_error_msg(), "missing.vtu"));

    assert_int_equal(tp_vtu_read_points(p, NV + 1, y), TP_ERR_INPUT);
    assert_non_null(strstr(tp_error_msg(), "expected 15"));

    /* Truncated in the middle of the Points. */
    char *pts = strstr(s, "Name=\"Points\"");
    assert_non_null(pts);
    spit(q, s, (size_t)(pts - s) + 200);
    assert_int_equal(tp_vtu_read_points(q, NV, y), TP_ERR_INPUT);
    assert_non_null(strstr(tp_error_msg(), "truncated"));
    assert_non_null(strstr(tp_error_msg(), q));

    /* A malformed number, then a NaN, in place of the second Points value. */
    {
        char *t = strdup(s);
        char *v = strchr(strstr(t, "Name=\"Points\""), '\n') + 1;
        while (*v == ' ') v++;
        v = strchr(v, ' ') + 1;
        size_t len = strcspn(v, " \n");
        assert_true(len > 4);
        char *dot = strchr(v, '.');
        assert_true(dot && dot + 2 < v + len);
        dot[2] = '.';                     /* e.g. 0.29552 -> 0.2.552 */
        spit(q, t, n);
        assert_int_equal(tp_vtu_read_points(q, NV, y), TP_ERR_INPUT);
        assert_non_null(strstr(tp_error_msg(), "bad number"));
        assert_non_null(strstr(tp_error_msg(), "Points"));
        memset(v, ' ', len);
        memcpy(v, "nan", 3);
        spit(q, t, n);
        assert_int_equal(tp_vtu_read_points(q, NV, y), TP_ERR_NUMERIC);
        assert_non_null(strstr(tp_error_msg(), "non-finite"));
        free(t);
    }

    /* Count mismatch: the Piece claims one point fewer than the array holds. */
    {
        char *t = strdup(s);
        char *np = strstr(t, "NumberOfPoints=\"14\"");
        assert_non_null(np);
        memcpy(np, "NumberOfPoints=\"13\"", 19);
        spit(q, t, n);
        assert_int_equal(tp_vtu_read_points(q, NV - 1, y), TP_ERR_INPUT);
        assert_non_null(strstr(tp_error_msg(), "more than the expected 39"));
        free(t);
    }

    /* Inconsistent lid flags are caught by the mesh reader. */
    {
        char *t = strdup(s);
        char *pl = strstr(strstr(t, "<PointData>"), "Name=\"lid\"");
        char *d = strchr(pl, '\n') + 1;  /* first entry: vertex 0, lid 1 */
        while (*d == ' ') d++;
        assert_int_equal(*d, '1');
        *d = '0';
        spit(q, t, n);
        tp_mesh dummy, *r = &dummy;
        assert_int_equal(tp_vtu_read_mesh(q, &r), TP_ERR_INPUT);
        assert_null(r);
        assert_non_null(strstr(tp_error_msg(), "point 0"));
        free(t);
    }
    free(s);
    unbuild(&m);
}

/* ---- CSV ---------------------------------------------------------------- */

static void test_csv_rows_and_append(void **st)
{
    const char *p = tmp_path("t.csv");
    const char *names[3] = { "theta", "E", "neg" };
    tp_csv *c = tp_csv_open(p, 3, names, 0);
    assert_non_null(c);
    double r1[3] = { 0.1 + 0.2, -1.0 / 3.0, 0 }, r2[3] = { 1e-310, 6.02214076e23, 2 };
    assert_int_equal(tp_csv_row(c, r1), TP_OK);
    /* Flushed per row: another reader sees it before close (a killed run
     * keeps it). */
    char *s = slurp(p);
    assert_string_equal(s, "theta,E,neg\n0.30000000000000004,-0.33333333333333331,0\n");
    free(s);
    assert_int_equal(tp_csv_row(c, r2), TP_OK);
    double bad[3] = { 1, NAN, 3 };
    assert_int_equal(tp_csv_row(c, bad), TP_ERR_NUMERIC);
    assert_non_null(strstr(tp_error_msg(), "'E'"));
    assert_non_null(strstr(tp_error_msg(), p));
    assert_int_equal(tp_csv_nrows(c), 2);
    assert_int_equal(tp_csv_close(&c), TP_OK);
    assert_null(c);

    /* Append with the same header; values read back exactly. */
    c = tp_csv_open(p, 3, names, 1);
    assert_non_null(c);
    double r3[3] = { M_PI, INFINITY, 1 };
    assert_int_equal(tp_csv_row(c, r3), TP_ERR_NUMERIC);
    r3[1] = -M_E;
    assert_int_equal(tp_csv_row(c, r3), TP_OK);
    assert_int_equal(tp_csv_close(&c), TP_OK);
    s = slurp(p);
    char *line = strchr(s, '\n') + 1;
    const double *want[3] = { r1, r2, r3 };
    for (int r = 0; r < 3; r++) {
        char *e;
        for (int k = 0; k < 3; k++) {
            double v = strtod(line, &e);
            assert_memory_equal(&v, &want[r][k], sizeof v);
            assert_int_equal(*e, k < 2 ? ',' : '\n');
            line = e + 1;
        }
    }
    assert_int_equal(*line, 0);
    free(s);

    /* A different header, a missing file, an incomplete last row: refused. */
    const char *other[3] = { "theta", "E", "pos" };
    assert_null(tp_csv_open(p, 3, other, 1));
    assert_int_equal(tp_error_code(), TP_ERR_INPUT);
    assert_non_null(strstr(tp_error_msg(), "header"));
    assert_null(tp_csv_open(p, 2, names, 1));
    assert_null(tp_csv_open(tmp_path("none.csv"), 3, names, 1));
    assert_int_equal(tp_error_code(), TP_ERR_IO);
    spit(tmp_path("cut.csv"), "theta,E,neg\n1,2", 15);
    assert_null(tp_csv_open(tmp_path("cut.csv"), 3, names, 1));
    assert_non_null(strstr(tp_error_msg(), "incomplete"));
    const char *comma[1] = { "a,b" };
    assert_null(tp_csv_open(tmp_path("x.csv"), 1, comma, 0));
}

static void test_csv_labelled(void **st)
{
    const char *p = tmp_path("lab.csv");
    const char *names[2] = { "s", "K" };
    tp_csv *c = tp_csv_open_labelled(p, "branch", 2, names, 0);
    assert_non_null(c);
    double v[2] = { 1.5, -2 };
    assert_int_equal(tp_csv_row_mixed(c, "main", v), TP_OK);
    assert_int_equal(tp_csv_row(c, v), TP_ERR_INTERNAL);          /* label required */
    assert_int_equal(tp_csv_row_mixed(c, "a,b", v), TP_ERR_INPUT); /* would need quoting */
    assert_int_equal(tp_csv_close(&c), TP_OK);
    c = tp_csv_open_labelled(p, "branch", 2, names, 1);
    assert_non_null(c);
    assert_int_equal(tp_csv_row_mixed(c, "b1", v), TP_OK);
    assert_int_equal(tp_csv_close(&c), TP_OK);
    assert_null(tp_csv_open(p, 2, names, 1)); /* the header has the label column */
    char *s = slurp(p);
    assert_string_equal(s, "branch,s,K\nmain,1.5,-2\nb1,1.5,-2\n");
    free(s);
}

/* ---- energy_from_files.py ----------------------------------------------- */

typedef struct par {
    double ks, kb, p, ktau, kcm, theta, lid_factor;
    int rim_stiff;
    unsigned terms; /* bit i: term i in the order stretch, bend, pressure, hands, cm */
} par;

static const char *const term_name[5] = { "stretch", "bend", "pressure", "hands", "cm" };

static void normal(const double *x, const int *t, double n[3])
{
    const double *a = x + 3 * t[0], *b = x + 3 * t[1], *c = x + 3 * t[2];
    double u[3] = { b[0] - a[0], b[1] - a[1], b[2] - a[2] };
    double w[3] = { c[0] - a[0], c[1] - a[1], c[2] - a[2] };
    n[0] = u[1] * w[2] - u[2] * w[1];
    n[1] = u[2] * w[0] - u[0] * w[2];
    n[2] = u[0] * w[1] - u[1] * w[0];
    double s = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int k = 0; k < 3; k++) n[k] /= s;
}

static double dist(const double *x, int i, int j)
{
    double d[3] = { x[3 * i] - x[3 * j], x[3 * i + 1] - x[3 * j + 1], x[3 * i + 2] - x[3 * j + 2] };
    return sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

/* NOTES.md section 1 with the conventions of model.h, by direct formulas:
 * each pair of triangles sharing two vertices is one edge and one hinge. */
static void energy_direct(const tp_mesh *m, const double *x, const par *P, double E[5])
{
    memset(E, 0, 5 * sizeof *E);
    int npairs = 0;
    for (int t = 0; t < m->nt; t++)
        for (int u = t + 1; u < m->nt; u++) {
            int sh[3], ns = 0;
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++)
                    if (m->tri[3 * t + a] == m->tri[3 * u + b]) sh[ns++] = m->tri[3 * t + a];
            if (ns != 2) continue;
            npairs++;
            int nlid = (m->tri_lid[t] != 0) + (m->tri_lid[u] != 0);
            double ks = nlid == 2 ? P->ks * P->lid_factor : P->ks;
            double kb = nlid == 2 ? P->kb * P->lid_factor : nlid == 1 ? (P->rim_stiff ? P->kb : 0) : P->kb;
            double dl = dist(x, sh[0], sh[1]) - dist(m->x0, sh[0], sh[1]);
            E[0] += 0.5 * ks * dl * dl;
            double na[3], nb[3];
            normal(x, m->tri + 3 * t, na);
            normal(x, m->tri + 3 * u, nb);
            E[1] += kb * (1 - (na[0] * nb[0] + na[1] * nb[1] + na[2] * nb[2]));
        }
    assert_int_equal(npairs, 36);
    double V = 0;
    for (int t = 0; t < m->nt; t++) {
        const double *a = x + 3 * m->tri[3 * t], *b = x + 3 * m->tri[3 * t + 1], *c = x + 3 * m->tri[3 * t + 2];
        V += a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2])
             + a[2] * (b[0] * c[1] - b[1] * c[0]);
        if (m->tri_lid[t]) {
            double n[3], sg = m->tri_lid[t] == 1 ? -1 : 1;
            normal(x, m->tri + 3 * t, n);
            E[3] += 1 - (-sin(P->theta) * n[1] + sg * cos(P->theta) * n[2]);
        }
    }
    E[2] = -P->p * V / 6;
    E[3] *= P->ktau;
    double C[2][2] = { { 0, 0 }, { 0, 0 } };
    int nl[2] = { 0, 0 };
    for (int v = 0; v < m->nv; v++)
        if (m->vert_lid[v]) {
            int l = m->vert_lid[v] - 1;
            C[l][0] += x[3 * v];
            C[l][1] += x[3 * v + 1];
            nl[l]++;
        }
    double dx = C[0][0] / nl[0] - C[1][0] / nl[1], dy = C[0][1] / nl[0] - C[1][1] / nl[1];
    E[4] = 0.5 * P->kcm * (dx * dx + dy * dy);
    for (int k = 0; k < 5; k++)
        if (!(P->terms >> k & 1)) E[k] = 0;
}

static const char *script(void)
{
    static const char *cand[2] = { "tools/energy_from_files.py", "../tools/energy_from_files.py" };
    for (int k = 0; k < 2; k++)
        if (access(cand[k], R_OK) == 0) return cand[k];
    fail_msg("tools/energy_from_files.py not found: run the test from the repository root");
    return NULL;
}

/* Runs the script; returns its exit status and its stdout in out. */
static int run_script(const char *args, char *out, size_t cap)
{
    char cmd[2048];
    snprintf(cmd, sizeof cmd, "/usr/bin/python3 %s %s 2>%s", script(), args, tmp_path("py.err"));
    FILE *f = popen(cmd, "r");
    assert_non_null(f);
    size_t n = fread(out, 1, cap - 1, f);
    out[n] = 0;
    int st = pclose(f);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static void check_script(const tp_mesh *m, const double *x, const par *P)
{
    FILE *f = fopen(tmp_path("summary.json"), "w");
    assert_non_null(f);
    fprintf(f, "{\"case\": \"test\", \"internal\": {\"ks\": %.17g, \"kb\": %.17g, \"p\": %.17g, "
            "\"ktau\": %.17g, \"kcm\": %.17g, \"theta\": %.17g, \"lid_factor\": %.17g, "
            "\"rim_stiff\": %d, \"terms\": [", P->ks, P->kb, P->p, P->ktau, P->kcm, P->theta,
            P->lid_factor, P->rim_stiff);
    int first = 1;
    for (int k = 0; k < 5; k++)
        if (P->terms >> k & 1) { fprintf(f, "%s\"%s\"", first ? "" : ", ", term_name[k]); first = 0; }
    fprintf(f, "]}}\n");
    fclose(f);
    assert_int_equal(tp_vtu_write(tmp_path("state.vtu"), m, x, NULL, 0), TP_OK);

    char args[1024], out[4096];
    snprintf(args, sizeof args, "%s %s %s", tmp_path("ref.vtu"), tmp_path("state.vtu"),
             tmp_path("summary.json"));
    int st = run_script(args, out, sizeof out);
    if (st != 0) {
        char *err = slurp(tmp_path("py.err"));
        fail_msg("script exit %d: %s", st, err);
    }
    cJSON *j = cJSON_Parse(out);
    if (!j) fail_msg("script output is not JSON: %s", out);
    double E[5], tot = 0;
    energy_direct(m, x, P, E);
    /* Both sides evaluate the same closed forms on bit-identical inputs
     * (%.17g round trip); they differ only in summation order and in how
     * sums of three squares are grouped: a few ulps per element over 36
     * elements. Every term here is O(0.01-1) with no cancellation below
     * 1e-2 of its size (differences of lengths, 1 - cos of ~0.1 rad angles),
     * so 1e-12 relative leaves a margin of ~1e2 over the worst case. */
    for (int k = 0; k < 5; k++) {
        cJSON *v = cJSON_GetObjectItemCaseSensitive(j, term_name[k]);
        assert_true(cJSON_IsNumber(v));
        if (P->terms >> k & 1) {
            assert_true(fabs(E[k]) > 1e-3); /* the term is really exercised */
            assert_rel(v->valuedouble, E[k], 1e-12);
        } else {
            assert_true(v->valuedouble == 0);
        }
        tot += E[k];
    }
    cJSON *t = cJSON_GetObjectItemCaseSensitive(j, "total");
    assert_true(cJSON_IsNumber(t));
    assert_rel(t->valuedouble, tot, 1e-12);
    cJSON_Delete(j);
}

static void test_energy_script(void **st)
{
    tp_mesh m;
    build(&m);
    assert_int_equal(tp_vtu_write(tmp_path("ref.vtu"), &m, m.x0, NULL, 0), TP_OK);
    double x[3 * NV];
    state(&m, x, 12345);
    par all = { 1.3, 0.7, 0.45, 2.1, 0.9, 0.35, 3.0, 0, 0x1f };
    check_script(&m, x, &all);
    /* Stiff rims change only the bending term; inactive terms report 0. */
    par some = { 0.6, 1.9, 0.2, 5.0, 4.0, -0.8, 0.25, 1, 0x1 | 0x2 | 0x10 };
    check_script(&m, x, &some);
    par rest = { 0.6, 1.9, 0.2, 5.0, 4.0, -0.8, 0.25, 1, 0x4 | 0x8 };
    check_script(&m, x, &rest);

    char out[8192];
    assert_int_equal(run_script("--help", out, sizeof out), 0);
    assert_non_null(strstr(out, "usage:"));
    assert_non_null(strstr(out, "summary"));
    /* Bad input: exit 2, not a traceback or a number. */
    char args[1024];
    snprintf(args, sizeof args, "%s %s %s", tmp_path("ref.vtu"), tmp_path("state.vtu"),
             tmp_path("ref.vtu"));
    assert_int_equal(run_script(args, out, sizeof out), 2);
    unbuild(&m);
}

static int setup(void **st)
{
    snprintf(g_dir, sizeof g_dir, "/tmp/tp_test_io_XXXXXX");
    return mkdtemp(g_dir) ? 0 : -1;
}

static int teardown(void **st)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
    return system(cmd) == 0 ? 0 : -1;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_vtu_roundtrip_exact),
        cmocka_unit_test(test_vtu_read_mesh),
        cmocka_unit_test(test_vtu_generated_mesh),
        cmocka_unit_test(test_vtu_refuses_nonfinite),
        cmocka_unit_test(test_vtu_reader_errors),
        cmocka_unit_test(test_csv_rows_and_append),
        cmocka_unit_test(test_csv_labelled),
        cmocka_unit_test(test_energy_script),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
