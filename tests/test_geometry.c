/* test_geometry.c - geometric observables (analysis/geometry.h) on
 * synthetic tubes whose geometry is known in closed form.
 *
 * The tube is built by hand with only the mesh fields the analysis reads:
 * nring staggered rings of nper vertices (odd rings turned by half a
 * spacing, as in the generated mesh), two lid centres, and the lid fans.
 * A state is a map from (ring, generated angle) to a point: stretched
 * cylinders, torus arcs of curvature K, elliptic sections and rippled
 * radii. Round-off tolerances are multiples of eps times the coordinate
 * scale (L0 = 12); discretisation tolerances are derived where used. */
#include "testutil.h"

#include <string.h>

#include "analysis/geometry.h"

#define EPS 2.220446049250313e-16

typedef struct synth {
    tp_mesh m;
    double *x; /* the state, 3 nv */
} synth;

/* Section and axis of a state: medial arc of curvature K (0: straight)
 * through the origin's ring plane at its middle, section semi-axes a (x)
 * and b (in the bending plane), radius ripple A sin(2 pi s / lambda) added
 * to both, axial stretch sz of a straight tube. */
typedef struct shape {
    double K, a, b, A, lambda, sz;
} shape;

static void synth_free(synth *S)
{
    tp_mesh *m = &S->m;
    free(m->x0);
    free(m->tri);
    free(m->tri_lid);
    free(m->vert_lid);
    free(m->ring);
    free(m->phi0);
    free(m->lid_tri[0]);
    free(m->lid_tri[1]);
    free(m->lid_vert[0]);
    free(m->lid_vert[1]);
    free(S->x);
}

/* Point of ring i (arc coordinate s from the middle) at section angle psi:
 * medial point c, tangent t = (0, -sin phi, cos phi), inward normal
 * nb = (0, -cos phi, -sin phi), phi = K s; the section is
 * c + a' cos psi e_x - b' sin psi nb, so psi = -pi/2 is the innermost point. */
static void shape_point(const shape *sh, double s, double smid, int centre, double psi, double *p)
{
    double u = s - smid, rip = sh->lambda > 0 ? sh->A * sin(2 * M_PI * u / sh->lambda) : 0;
    double a = centre ? 0 : sh->a + rip, b = centre ? 0 : sh->b + rip;
    double c[3], nb[3];
    if (sh->K == 0) {
        c[0] = 0;
        c[1] = 0;
        c[2] = smid + sh->sz * u;
        nb[0] = 0;
        nb[1] = -1;
        nb[2] = 0;
    } else {
        double rho = 1 / sh->K, phi = sh->K * u;
        c[0] = 0;
        c[1] = -rho + rho * cos(phi);
        c[2] = smid + rho * sin(phi);
        nb[0] = 0;
        nb[1] = -cos(phi);
        nb[2] = -sin(phi);
    }
    p[0] = c[0] + a * cos(psi);
    p[1] = c[1] - b * sin(psi) * nb[1];
    p[2] = c[2] - b * sin(psi) * nb[2];
}

static void synth_state(synth *S, const shape *sh)
{
    tp_mesh *m = &S->m;
    int nr = m->nring, np = m->nper;
    double h = m->hoop_dz, smid = 0.5 * m->L0;
    for (int i = 0; i < nr; i++)
        for (int k = 0; k < np; k++) {
            int v = i * np + k;
            shape_point(sh, i * h, smid, 0, m->phi0[v], S->x + 3 * v);
        }
    shape_point(sh, 0, smid, 1, 0, S->x + 3 * (nr * np));
    shape_point(sh, (nr - 1) * h, smid, 1, 0, S->x + 3 * (nr * np + 1));
}

static void synth_make(synth *S, int nring, int nper, double L0)
{
    memset(S, 0, sizeof *S);
    tp_mesh *m = &S->m;
    m->nring = nring;
    m->nper = nper;
    m->nv = nring * nper + 2;
    m->nt = 2 * nper;
    m->R0 = 1;
    m->L0 = L0;
    m->hoop_dz = L0 / (nring - 1);
    m->x0 = calloc(3 * (size_t)m->nv, sizeof(double));
    S->x = calloc(3 * (size_t)m->nv, sizeof(double));
    m->ring = malloc((size_t)m->nv * sizeof(int));
    m->phi0 = calloc((size_t)m->nv, sizeof(double));
    m->vert_lid = calloc((size_t)m->nv, 1);
    m->tri = malloc(3 * (size_t)m->nt * sizeof(int));
    m->tri_lid = malloc((size_t)m->nt);
    for (int i = 0; i < nring; i++)
        for (int k = 0; k < nper; k++) {
            int v = i * nper + k;
            m->ring[v] = i;
            m->phi0[v] = 2 * M_PI * k / nper + (i % 2 ? M_PI / nper : 0);
        }
    int cl = nring * nper, cr = cl + 1;
    m->ring[cl] = m->ring[cr] = -1;
    for (int lid = 0; lid < 2; lid++) {
        m->nlid_tri[lid] = nper;
        m->nlid_vert[lid] = nper + 1;
        m->lid_tri[lid] = malloc((size_t)nper * sizeof(int));
        m->lid_vert[lid] = malloc((size_t)(nper + 1) * sizeof(int));
        int base = lid ? (nring - 1) * nper : 0, c = lid ? cr : cl;
        for (int k = 0; k < nper; k++) {
            int t = lid * nper + k, v0 = base + k, v1 = base + (k + 1) % nper;
            /* Outward: -z on the left (c, v1, v0), +z on the right (c, v0, v1). */
            m->tri[3 * t] = c;
            m->tri[3 * t + 1] = lid ? v0 : v1;
            m->tri[3 * t + 2] = lid ? v1 : v0;
            m->tri_lid[t] = (unsigned char)(lid + 1);
            m->lid_tri[lid][k] = t;
            m->lid_vert[lid][k] = v0;
            m->vert_lid[v0] = (unsigned char)(lid + 1);
        }
        m->lid_vert[lid][nper] = c;
        m->vert_lid[c] = (unsigned char)(lid + 1);
    }
    shape ref = {0, 1, 1, 0, 0, 1};
    synth_state(S, &ref);
    memcpy(m->x0, S->x, 3 * (size_t)m->nv * sizeof(double));
}

/* ---- 1. straight tube ------------------------------------------------ */

/* Radius 1.1, axial stretch 1.05, then a rigid rotation and translation:
 * R, eps and lengths are exact up to round-off (a few eps of L0 = 12). */
static void test_central_stretched(void **st)
{
    synth S;
    synth_make(&S, 121, 40, 12);
    shape sh = {0, 1.1, 1.1, 0, 0, 1.05};
    synth_state(&S, &sh);
    /* Rotation by 0.7 rad about (1, 2, 2)/3, then a shift. */
    double ax[3] = {1 / 3.0, 2 / 3.0, 2 / 3.0}, th = 0.7, c = cos(th), s = sin(th), Q[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) Q[i][j] = (i == j) * c + (1 - c) * ax[i] * ax[j];
    Q[0][1] -= s * ax[2]; Q[0][2] += s * ax[1]; Q[1][0] += s * ax[2];
    Q[1][2] -= s * ax[0]; Q[2][0] -= s * ax[1]; Q[2][1] += s * ax[0];
    for (int v = 0; v < S.m.nv; v++) {
        double p[3];
        memcpy(p, S.x + 3 * v, sizeof p);
        for (int i = 0; i < 3; i++) S.x[3 * v + i] = Q[i][0] * p[0] + Q[i][1] * p[1] + Q[i][2] * p[2] + 0.3 * (i + 1);
    }
    tp_geom_central_out o;
    assert_int_equal(tp_geom_central(&S.m, S.x, 0.5, &o), TP_OK);
    double tol = 64 * EPS * 12;
    assert_int_equal(o.ring0, 30);
    assert_int_equal(o.ring1, 90);
    assert_close(o.R, 1.1, tol);
    assert_close(o.eps_thth, 0.1, tol);
    assert_close(o.eps_zz, 0.05, tol);
    assert_close(o.L, 12 * 1.05, tol);
    assert_close(o.L_lids, 12 * 1.05, tol);
    assert_close(o.L_lids_ref, 12, tol);
    assert_close(o.frac, 0.5, 0);

    assert_int_equal(tp_geom_central(&S.m, S.x, 0.001, &o), TP_ERR_INPUT);
    assert_int_equal(tp_geom_central(&S.m, S.x, 1.5, &o), TP_ERR_INPUT);
    S.x[3 * 60 * 40] = NAN;
    assert_int_equal(tp_geom_central(&S.m, S.x, 0.5, &o), TP_ERR_NUMERIC);
    synth_free(&S);
}

/* ---- 2. lids ---------------------------------------------------------- */

/* A torus arc of medial length L0 = 12 and curvature K turns by K L0, so
 * each flat lid is tilted by gamma = K L0 / 2 exactly, and with L = L0,
 * R = 1 eq. kappa_from_lids gives the innermost curvature 1 / (1/K - 1). */
static void test_lid_angle(void **st)
{
    synth S;
    synth_make(&S, 121, 40, 12);
    tp_geom_lids_out o;
    /* Straight: normals are exactly +-z. */
    assert_int_equal(tp_geom_kappa_from_lids(&S.m, S.x, 12, 1, &o), TP_OK);
    assert_close(o.gamma, 0, 4 * EPS);
    assert_close(o.kappa, 0, 4 * EPS);

    double Ks[3] = {0.1, 1e-7, 0.25};
    for (int q = 0; q < 3; q++) {
        shape sh = {Ks[q], 1, 1, 0, 0, 1};
        synth_state(&S, &sh);
        double g = Ks[q] * 6;
        assert_int_equal(tp_geom_kappa_from_lids(&S.m, S.x, 12, 1, &o), TP_OK);
        /* Relative 1e-12: normals are cross products of edges of length
         * ~0.15 at coordinates ~10 (1e-14 each); through 1 - cos = |n-a|^2/2
         * the angle keeps that relative accuracy even at gamma = 6e-7,
         * where acos(cos gamma) would keep only 1e-8 absolute (2%). */
        assert_rel(o.gamma_left, g, 1e-9);
        assert_rel(o.gamma_right, g, 1e-9);
        assert_rel(o.gamma, g, 1e-9);
        assert_rel(o.K, Ks[q], 1e-9);
        assert_rel(o.kappa, 1 / (1 / Ks[q] - 1), 1e-9);
    }
    /* gamma = 1.5 with L = 12, R = 5: L - 2 R gamma < 0: folded. */
    assert_int_equal(tp_geom_kappa_from_lids(&S.m, S.x, 12, 5, &o), TP_ERR_NUMERIC);
    assert_int_equal(tp_geom_kappa_from_lids(&S.m, S.x, 0, 1, &o), TP_ERR_INPUT);
    synth_free(&S);
}

/* ---- 3.-5. medial axis ------------------------------------------------ */

/* Torus arc, K = 0.1, ring spacing h = 0.05 (241 rings), 48 per ring.
 * Without smoothing the discrete K of equally spaced points on a circle is
 * exactly 1/rho; round-off: tangent differences of size K h = 5e-3 carry
 * absolute errors ~ eps * 10 / h = 4e-14, so K is good to ~1e-11 relative:
 * test 1e-9. With window 3 the smoothed points lie on a circle shrunk by
 * (1 + 2 cos(K h)) / 3, so K = K_true * 3 / (1 + 2 cos(K h)), an
 * overestimate of (K h)^2 / 3 = 8.3e-6: that is the discretisation error
 * of the ring spacing, and the formula holds to round-off. Rin = 1: the
 * section is a circle about the ring centroid. */
static void test_axis_torus(void **st)
{
    synth S;
    synth_make(&S, 241, 48, 12);
    double K = 0.1, h = 0.05;
    shape sh = {K, 1, 1, 0, 0, 1};
    synth_state(&S, &sh);
    tp_geom_opts go;
    tp_geom_opts_default(&go);
    tp_geom_axis_out o;
    tp_geom_profile *p = tp_geom_profile_create(241);
    assert_non_null(p);

    go.window = 1;
    assert_int_equal(tp_geom_axis(&S.m, S.x, &go, &o, p), TP_OK);
    assert_int_equal(o.ring0, 108);
    assert_int_equal(o.ring1, 132);
    assert_rel(o.K, K, 1e-9);
    assert_rel(o.kappa, 1 / (1 / K - 1), 1e-9);
    assert_close(o.Rin, 1, 1e-12);
    assert_close(o.Rx, 1, 1e-12);
    assert_close(o.Ry, 1, 1e-12);
    for (int i = 1; i < 240; i++) assert_rel(p->K[i], K, 1e-9);
    /* K_fit: equal turning K h per chord 2 rho sin(K h / 2). */
    assert_rel(o.K_fit, K * h / (2 / K * sin(K * h / 2)), 1e-9);
    /* Arc length along the chords: 240 * 2 rho sin(K h / 2). */
    assert_rel(p->s[240], 240 * 2 / K * sin(K * h / 2), 1e-12);
    assert_int_equal(o.nfold, 0);

    go.window = 3;
    double Kw = K * 3 / (1 + 2 * cos(K * h));
    assert_int_equal(tp_geom_axis(&S.m, S.x, &go, &o, p), TP_OK);
    assert_rel(o.K, Kw, 1e-9);
    assert_true(fabs(o.K / K - 1) <= 1.01 * (K * h) * (K * h) / 3);
    assert_rel(o.kappa, Kw / (1 - Kw), 1e-9);
    /* The 3-ring average keeps the central points on a circle of radius
     * rho (1 + 2 cos(K h)) / 3, at the same angles. */
    assert_rel(o.K_fit, K * h / (2 / Kw * sin(K * h / 2)), 1e-9);
    /* Against the exact innermost curvature: the same (K h)^2 / 3 error,
     * amplified by 1 / (1 - K R) = 1.11. */
    assert_rel(o.kappa, 1 / (1 / K - 1), 1.2 * (K * h) * (K * h) / 3);
    assert_close(o.Rin, 1, 1e-12);

    /* Without a profile the summary is the same. */
    tp_geom_axis_out o2;
    assert_int_equal(tp_geom_axis(&S.m, S.x, &go, &o2, NULL), TP_OK);
    assert_close(o2.kappa, o.kappa, 0);

    go.window = 2;
    assert_int_equal(tp_geom_axis(&S.m, S.x, &go, &o, p), TP_ERR_INPUT);
    tp_geom_profile_free(&p);
    assert_null(p);
    synth_free(&S);
}

/* Elliptic sections x = a cos u, y = b sin u at N = 48 equally spaced u
 * (staggered rings): Rx = a, Ry = b to round-off, straight or bent, and
 * whichever of a, b is larger. Rin = b exactly on even rings (a vertex on
 * the bending direction, its neighbours symmetric). On odd rings the
 * nearest vertices sit at u = -pi/2 +- d, +-3d (d = pi/48), i.e. at polar
 * angles delta ~ +-(a/b) d, +-3 (a/b) d; with r(delta) = b (1 - e sin^2
 * delta)^(-1/2) = b + c2 delta^2 + c4 delta^4 + ..., e = 1 - b^2/a^2,
 * c4 = b (3 e^2 / 8 - e / 6), the parabola through +-delta and 3 delta
 * leaves 9 c4 delta^4 (1e-4 for a/b = 1.86): tolerance twice that. */
static void test_sections(void **st)
{
    synth S;
    synth_make(&S, 121, 48, 12);
    const double ab[3][2] = {{1.3, 0.7}, {0.7, 1.3}, {1.2, 0.8}};
    const double Ks[3] = {0, 0, 0.15};
    tp_geom_opts go;
    tp_geom_opts_default(&go);
    tp_geom_profile *p = tp_geom_profile_create(121);
    for (int q = 0; q < 3; q++) {
        shape sh = {Ks[q], ab[q][0], ab[q][1], 0, 0, 1};
        synth_state(&S, &sh);
        tp_geom_axis_out o;
        assert_int_equal(tp_geom_axis(&S.m, S.x, &go, &o, p), TP_OK);
        assert_close(o.Rx, ab[q][0], 1e-12);
        assert_close(o.Ry, ab[q][1], 1e-12);
        double a = ab[q][0], b = ab[q][1], e = 1 - b * b / (a * a), del = a / b * M_PI / 48;
        double tol_odd = 2 * 9 * fabs(b * (3 * e * e / 8 - e / 6)) * pow(del, 4);
        for (int i = 0; i < 121; i++) {
            assert_close(p->Rx[i], ab[q][0], 1e-12);
            assert_close(p->Ry[i], ab[q][1], 1e-12);
            assert_close(p->Rin[i], b, i % 2 ? tol_odd : 1e-12);
        }
        if (Ks[q] == 0) {
            assert_close(o.K, 0, 1e-12);
            assert_close(o.K_fit, 0, 1e-12);
            assert_close(o.kappa, 0, 1e-12);
        }
    }
    tp_geom_profile_free(&p);
    synth_free(&S);
}

/* Wrinkles move the ring centroids: a ripple d sin(2 pi u / lambda) of the
 * whole ring along the inward normal (the torus arc above, K = 0.1, h =
 * 0.05, lambda = 0.3 = 6 rings) gives the centroid curve a curvature ripple
 * d (2 pi / lambda)^2 = 438.6 d, times (1 + 2 cos(2 pi h / lambda)) / 3 =
 * 2/3 after the 3-ring average: with d = 0.006, K Rin reaches 0.1 + 1.75 >
 * 1, a "fold" that is not one. Averaged over 7 rings (more than a
 * wavelength) the ripple keeps 1/7 of its amplitude (six consecutive
 * samples of the sinusoid sum to zero): K_f <= 0.1 + 0.38 < 1, no fold,
 * and kappa of those rings comes from K_f. */
static void test_axis_fold_window(void **st)
{
    synth S;
    synth_make(&S, 241, 48, 12);
    const double K = 0.1, h = 0.05, lam = 0.3, d = 0.006;
    shape sh = {K, 1, 1, 0, 0, 1};
    synth_state(&S, &sh);
    for (int i = 0; i < 241; i++) {
        double u = i * h - 6, phi = K * u, rip = d * sin(2 * M_PI * u / lam);
        for (int k = 0; k < 48; k++) { /* inward normal (0, -cos phi, -sin phi) */
            double *x = S.x + 3 * (i * 48 + k);
            x[1] -= rip * cos(phi);
            x[2] -= rip * sin(phi);
        }
    }
    tp_geom_opts go;
    tp_geom_opts_default(&go);
    tp_geom_axis_out o;
    tp_geom_profile *p = tp_geom_profile_create(241);
    assert_int_equal(tp_geom_axis(&S.m, S.x, &go, &o, p), TP_ERR_NUMERIC);
    tp_error_clear();
    long c0 = tp_counter_get("geom.fold_smoothed");
    go.fold_window = 7;
    assert_int_equal(tp_geom_axis(&S.m, S.x, &go, &o, p), TP_OK);
    assert_true(tp_counter_get("geom.fold_smoothed") > c0);
    double kf_max = 0;
    for (int i = 10; i < 231; i++) {
        assert_true(isfinite(p->kappa[i]) && p->kappa[i] > 0);
        /* K_f <= K + 438.6 d / 7 (+ the 3-ring O((K h)^2) bias): kappa <= K_f / (1 - K_f) */
        kf_max = fmax(kf_max, p->kappa[i] / (1 + p->kappa[i] * p->Rin[i]));
    }
    assert_true(kf_max < 1);
    go.fold_window = 6;
    assert_int_equal(tp_geom_axis(&S.m, S.x, &go, &o, p), TP_ERR_INPUT);
    tp_error_clear();
    tp_geom_profile_free(&p);
    synth_free(&S);
}

/* The ripple of test_axis_fold_window, smaller (d = 0.001: no fold, but
 * a curvature ripple of 438.6 d (2/3) = 0.29 after the 3-ring average,
 * three times K): the mean of the norm K_i over the central rings is
 * rectified far above K, while K_fit, the least-squares slope of the signed
 * turning angle over the central half (segments from ring 60 to 180, W =
 * 119 h between the first and last midpoints), keeps the torus's value up
 * to the projection of the angle ripple dphi sin(k u), dphi = (2/3) d k,
 * on the line: 12 dphi |sin(k W/2) / k^2 - (W/2) cos(k W/2) / k| / (W^3 /
 * 6) <= dphi (24 / (k^2 W^3) + 12 / (k W^2)) = 2.3e-4 for the integral.
 * The sums sample 6 points per wavelength, not the integral: twice that. */
static void test_axis_fit_ripple(void **st)
{
    synth S;
    synth_make(&S, 241, 48, 12);
    const double K = 0.1, h = 0.05, lam = 0.3, d = 0.001, k = 2 * M_PI / lam, W = 119 * h;
    shape sh = {K, 1, 1, 0, 0, 1};
    synth_state(&S, &sh);
    tp_geom_opts go;
    tp_geom_opts_default(&go);
    tp_geom_axis_out o0, o;
    assert_int_equal(tp_geom_axis(&S.m, S.x, &go, &o0, NULL), TP_OK);
    for (int i = 0; i < 241; i++) {
        double u = i * h - 6, phi = K * u, rip = d * sin(k * u);
        for (int q = 0; q < 48; q++) {
            double *x = S.x + 3 * (i * 48 + q);
            x[1] -= rip * cos(phi);
            x[2] -= rip * sin(phi);
        }
    }
    assert_int_equal(tp_geom_axis(&S.m, S.x, &go, &o, NULL), TP_OK);
    assert_true(o.K > 1.5 * K);
    const double dphi = 2.0 / 3 * d * k, bound = dphi * (24 / (k * k * W * W * W) + 12 / (k * W * W));
    assert_close(o.K_fit, o0.K_fit, 2 * bound);
    assert_true(fabs(o.K_fit - o0.K_fit) > 0); /* the ripple is there */
    go.fit_frac = 0;
    assert_int_equal(tp_geom_axis(&S.m, S.x, &go, &o, NULL), TP_ERR_INPUT);
    tp_error_clear();
    synth_free(&S);
}

/* A tube folded over itself (K R > 1 at the centre) is an error, not a
 * silent infinite curvature, also with the fold test's wider average; a
 * ring with too few vertices is bad input. */
static void test_axis_errors(void **st)
{
    synth S;
    synth_make(&S, 41, 12, 2);
    shape sh = {1.2, 1, 1, 0, 0, 1};
    synth_state(&S, &sh);
    tp_geom_axis_out o;
    assert_int_equal(tp_geom_axis(&S.m, S.x, NULL, &o, NULL), TP_ERR_NUMERIC);
    tp_geom_opts go;
    tp_geom_opts_default(&go);
    go.fold_window = 9;
    assert_int_equal(tp_geom_axis(&S.m, S.x, &go, &o, NULL), TP_ERR_NUMERIC);
    /* Move ten of ring 1's twelve vertices to ring 7. */
    for (int v = 12; v < 22; v++) S.m.ring[v] = 7;
    assert_int_equal(tp_geom_axis(&S.m, S.x, NULL, &o, NULL), TP_ERR_INPUT);
    synth_free(&S);
}

/* ---- 6. wrinkles ------------------------------------------------------ */

/* Samples over ~9.8 with spacing growing by 8% along the signal (as ring
 * spacing drifts along a bent tube), a quadratic trend, and
 * A sin(2 pi s / lambda + 0.3), lambda = 0.5 (19 periods, ~10 samples per
 * period). The brief's tolerances, lambda 1% and A 2%, hold with a wide
 * margin, and why: the log-parabola on the 4x padded Hann lobe is good to
 * ~1e-3 of a padded bin (2e-5 of lambda here, also measured); the
 * quadratic fit removes ~3 / (omega L) = 5% of A as a slow tilt, which
 * changes a half-swing by that tilt over half a period (0.1%), and the
 * 3-point crest refinement errs by O((omega ds)^4) ~ 0.2% (measured: A
 * within 0.4% over phases). */
static void make_signal(int n, double *s, double *y, double A1, double l1, double A2, double l2)
{
    double ds = 9.6 / (n - 1) / 1.02;
    for (int k = 0; k < n; k++) {
        s[k] = 1.5 + ds * k * (1 + 0.02 * k / (n - 1.0) * 2);
        double u = s[k];
        y[k] = 1 + 0.01 * u - 0.002 * u * u + A1 * sin(2 * M_PI * u / l1 + 0.3) +
               (A2 > 0 ? A2 * sin(2 * M_PI * u / l2 + 1.0) : 0);
    }
}

static void test_wrinkle_single(void **st)
{
    int n = 193;
    double s[193], y[193];
    make_signal(n, s, y, 3e-3, 0.5, 0, 0);
    tp_wrinkle_ws *w = tp_wrinkle_ws_create();
    tp_wrinkle_opts wo;
    tp_wrinkle_opts_default(&wo);
    tp_wrinkle_out o;
    tp_wrinkle_spec sp;
    assert_int_equal(tp_wrinkle_analyze(w, n, s, y, &wo, &o, &sp), TP_OK);
    assert_int_equal(o.found, 1);
    assert_rel(o.lambda, 0.5, 0.01);
    assert_rel(o.A, 3e-3, 0.02);
    assert_int_equal(o.multi, 0);
    assert_int_equal(sp.nf, 4 * n / 2 + 1);
    assert_int_equal(sp.n, n);
    /* A pure sinusoid's peak power is a^2 / 4 less the Hann scalloping of
     * the 4x padded grid (<= 2%) and the linear resampling's damping of a
     * ten-samples-per-period wave (mean amplitude loss (omega ds)^2 / 12 ~
     * 3%, 6% in power): measured 0.92 a^2 / 4; tolerance 12%. */
    assert_rel(o.power, 3e-3 * 3e-3 / 4, 0.12);

    /* A second call with the same length reuses the plan. */
    long plans = tp_counter_get("wrinkle.plan");
    assert_int_equal(tp_wrinkle_analyze(w, n, s, y, &wo, &o, NULL), TP_OK);
    assert_int_equal(tp_counter_get("wrinkle.plan"), plans);

    /* A weak second wavelength (power ratio 0.09) does not set the flag. */
    make_signal(n, s, y, 3e-3, 0.5, 0.9e-3, 0.8);
    assert_int_equal(tp_wrinkle_analyze(w, n, s, y, &wo, &o, NULL), TP_OK);
    assert_rel(o.lambda, 0.5, 0.01);
    assert_int_equal(o.multi, 0);
    assert_rel(o.ratio2, 0.09, 0.2);

    /* No wrinkle: a pure quadratic leaves round-off only. */
    make_signal(n, s, y, 0, 0.5, 0, 0);
    assert_int_equal(tp_wrinkle_analyze(w, n, s, y, &wo, &o, NULL), TP_OK);
    assert_int_equal(o.found, 0);
    assert_close(o.lambda, 0, 0);
    assert_close(o.A, 0, 1e-13);

    y[3] = NAN;
    assert_int_equal(tp_wrinkle_analyze(w, n, s, y, &wo, &o, NULL), TP_ERR_NUMERIC);
    assert_int_equal(tp_wrinkle_analyze(w, 5, s, y, &wo, &o, NULL), TP_ERR_INPUT);
    s[4] = s[3];
    y[3] = 1;
    assert_int_equal(tp_wrinkle_analyze(w, n, s, y, &wo, &o, NULL), TP_ERR_INPUT);
    tp_wrinkle_ws_free(&w);
    assert_null(w);
}

/* Two wavelengths, 0.5 and 0.8 (ratio 1.6, outside [0.8, 1.25]), the
 * second with 0.7 of the amplitude (power ratio 0.49 >= 0.25): flagged,
 * main lambda 0.5 to 1%, second to 2% (12 periods: its lobe overlaps the
 * main's side lobes a little). */
static void test_wrinkle_two(void **st)
{
    int n = 193;
    double s[193], y[193];
    make_signal(n, s, y, 3e-3, 0.5, 2.1e-3, 0.8);
    tp_wrinkle_ws *w = tp_wrinkle_ws_create();
    tp_wrinkle_out o;
    assert_int_equal(tp_wrinkle_analyze(w, n, s, y, NULL, &o, NULL), TP_OK);
    assert_int_equal(o.found, 1);
    assert_rel(o.lambda, 0.5, 0.01);
    assert_int_equal(o.multi, 1);
    assert_rel(o.lambda2, 0.8, 0.02);
    assert_rel(o.ratio2, 0.49, 0.1);
    tp_wrinkle_ws_free(&w);
}

/* End to end: a torus arc (K = 0.05) whose radius ripples with
 * A = 4e-3, lambda = 0.6 along the medial arc: R_y(s) = 1 + A sin(...)
 * exactly on every ring (the ripple is axisymmetric, so ring centroids
 * stay on the arc), s is the chord length along the arc (relative error
 * (K h)^2 / 24, negligible), so the brief's 1% and 2% apply as above. */
static void test_wrinkle_tube(void **st)
{
    synth S;
    synth_make(&S, 241, 48, 12);
    shape sh = {0.05, 1, 1, 4e-3, 0.6, 1};
    synth_state(&S, &sh);
    tp_geom_opts go;
    tp_geom_opts_default(&go);
    tp_geom_profile *p = tp_geom_profile_create(241);
    tp_geom_axis_out ao;
    assert_int_equal(tp_geom_axis(&S.m, S.x, &go, &ao, p), TP_OK);
    int i0, cnt;
    assert_int_equal(tp_geom_wrinkle_range(p, go.end_frac, &i0, &cnt), TP_OK);
    /* 10% of 240 spacings at each end: ring 24 or 25 first (the cut falls
     * on ring 24 up to the end rings' unsmoothed spacing), 191-193 rings. */
    assert_true(i0 == 24 || i0 == 25);
    assert_true(cnt >= 191 && cnt <= 193);
    tp_wrinkle_ws *w = tp_wrinkle_ws_create();
    tp_wrinkle_out o;
    tp_wrinkle_spec sp;
    assert_int_equal(tp_geom_wrinkles(p, go.end_frac, w, NULL, &o, &sp), TP_OK);
    assert_int_equal(o.found, 1);
    assert_rel(o.lambda, 0.6, 0.01);
    assert_rel(o.A, 4e-3, 0.02);
    assert_int_equal(o.multi, 0);
    /* An unrippled tube has no wrinkle. */
    sh.A = 0;
    synth_state(&S, &sh);
    assert_int_equal(tp_geom_axis(&S.m, S.x, &go, &ao, p), TP_OK);
    assert_int_equal(tp_geom_wrinkles(p, go.end_frac, w, NULL, &o, NULL), TP_OK);
    assert_int_equal(o.found, 0);
    assert_int_equal(tp_geom_wrinkles(p, 0.6, w, NULL, &o, NULL), TP_ERR_INPUT);
    tp_wrinkle_ws_free(&w);
    tp_geom_profile_free(&p);
    synth_free(&S);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_central_stretched), cmocka_unit_test(test_lid_angle),
        cmocka_unit_test(test_axis_torus),        cmocka_unit_test(test_sections),
        cmocka_unit_test(test_axis_fold_window),
        cmocka_unit_test(test_axis_fit_ripple),
        cmocka_unit_test(test_axis_errors),       cmocka_unit_test(test_wrinkle_single),
        cmocka_unit_test(test_wrinkle_two),       cmocka_unit_test(test_wrinkle_tube),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
