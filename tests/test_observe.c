/* test_observe.c - the bending rows' hoop-curvature observables and the
 * theory basis (src/run/bend_observe.c, issue 4):
 *  - kappa_thth on the innermost line of the central half, computed as
 *    bend_observe.c does (about the smoothed medial axis of tp_geom_axis, with its
 *    central-difference tangents): 1/R for a circular tube, b/a^2 for the
 *    elliptic section (a x, b y) (the ovalized tube's inner line, y = -b);
 *  - theta_w of a synthetic state against its reference: two radial bumps at
 *    +-psi0 from the innermost line give the extent psi0;
 *  - a tiny bending run: the columns exist, are finite, theta_w is 0 before
 *    any instability, theta_w_tft is TFT's pi - theta0 at the row's K_hat,
 *    and analysis.curvature = false removes them;
 *  - analysis.p_hat_basis = E_eff: the theory moves by exactly the factors
 *    the basis change implies, the measurements not at all; without a
 *    pressure the key is refused before the run.
 * The bending runs take a few seconds each. */
#include <string.h>

#include "testrun.h"
#include "analysis/geometry.h"
#include "analysis/surface.h"
#include "analysis/theory.h"

/* bend_observe.c's choices (CURV_FRAC, THW_WINDOW there) */
#define FRAC 0.5
#define WINDOW 3

static tp_mesh *tube(double L, double edge)
{
    tp_mesh_opts mo = { .R0 = 1, .L0 = L, .edge = edge };
    tp_mesh *m = tp_mesh_create(&mo);
    assert_non_null(m);
    return m;
}

/* kappa_thth of x exactly as bend_observe.c's hoop(): the axis is the smoothed ring
 * centroids, the tangents their central differences. */
static void hoop_like_bend(const tp_mesh *m, const double *x, double *kth)
{
    tp_geom_profile *p = tp_geom_profile_create(m->nring);
    assert_non_null(p);
    tp_geom_opts go;
    tp_geom_opts_default(&go);
    tp_geom_axis_out ax;
    assert_int_equal(tp_geom_axis(m, x, &go, &ax, p), TP_OK);
    double *t = malloc(sizeof *t * 3 * m->nring);
    for (int i = 0; i < m->nring; i++) {
        const int lo = i > 0 ? i - 1 : 0, hi = i < m->nring - 1 ? i + 1 : m->nring - 1;
        for (int d = 0; d < 3; d++) t[3 * i + d] = p->c[3 * hi + d] - p->c[3 * lo + d];
    }
    tp_curvature_out co = { .kthth = kth };
    assert_int_equal(tp_surface_curvature(m, x, p->c, t, &co), TP_OK);
    free(t);
    tp_geom_profile_free(&p);
}

/* Circle of radius R and the ellipse (a x, b y). The quadric fit's error is
 * O((h kappa)^2) (tests/test_surface.c measures (h/R)^2 / 4 on the circle,
 * 0.26% on a 1.1 : 0.9 ellipse at edge 0.1, where h kappa is larger than on
 * the inner line here): asserted at (h/R)^2 / 2 and 1%. The inner line of
 * the ellipse is at parameter -90 deg, curvature a b / a^3 = b / a^2. */
static void test_inner_hoop_curvature(void **s)
{
    (void)s;
    tp_mesh *m = tube(3, 0.1);
    double *x = malloc(sizeof *x * 3 * m->nv), *k = malloc(sizeof *k * m->nv), mean;
    const double R = 1.05, h = R * m->edge_mean;
    for (int v = 0; v < m->nv; v++) {
        x[3 * v] = R * m->x0[3 * v], x[3 * v + 1] = R * m->x0[3 * v + 1], x[3 * v + 2] = m->x0[3 * v + 2];
    }
    hoop_like_bend(m, x, k);
    int n;
    assert_int_equal(tp_surface_inner_mean(m, k, FRAC, &mean, &n), TP_OK);
    fprintf(stderr, "circle: R kappa_thth_inner = %.6f over %d rings ((h/R)^2 = %.4f)\n", R * mean, n,
            (h / R) * (h / R));
    assert_true(n >= 10);
    assert_close(R * mean, 1, 0.5 * (h / R) * (h / R));
    const double a = 1.08, b = 0.93;
    for (int v = 0; v < m->nv; v++) {
        x[3 * v] = a * m->x0[3 * v], x[3 * v + 1] = b * m->x0[3 * v + 1], x[3 * v + 2] = m->x0[3 * v + 2];
    }
    hoop_like_bend(m, x, k);
    assert_int_equal(tp_surface_inner_mean(m, k, FRAC, &mean, NULL), TP_OK);
    fprintf(stderr, "ellipse: kappa_thth_inner = %.6f, b/a^2 = %.6f\n", mean, b / (a * a));
    assert_rel(mean, b / (a * a), 0.01);
    free(x), free(k);
    tp_mesh_free(&m);
}

/* The reference is the circle r = R; the state adds radial bumps
 *   dr = eps(z) R [G(psi - psi0) + G(psi + psi0)],  G(u) = exp(-u^2 / (2 sigma^2)),
 * psi the angle from the innermost line, eps(z) = eps0 (1 + cos(2 pi z / l) / 2)
 * (a band modulated along the axis, as wrinkles are). Each ring's section is
 * then mirror-symmetric about psi0 (up to the other bump's tail at 2 psi0 =
 * 7 sigma, e^-24), so its exact hoop curvature is too, and to first order
 * kappa - 1/R = (eps/R) G (1/sigma^2 - 1 - u^2/sigma^4), u = psi - psi0, is
 * largest at u = 0: theta_w = psi0 exactly, for every ring and so for their
 * mean. (The SI's wrinkle u = A sin(2 pi z / lambda) cos(...) is no closed
 * form for this test: its first-order curvature averages to zero along z.)
 * What remains is the lattice: columns of width d = 2 pi / nper, sampled
 * bumps (sigma = 2.5 columns) and the parabola refinement, which leave the
 * peak within d / 25 here (measured 0.21 deg of a 5.8 deg column at 30 deg,
 * where the two bumps are nearest); asserted at d / 4, well inside the one
 * column that is the definition's resolution. */
static void test_theta_w_bumps(void **s)
{
    (void)s;
    tp_mesh *m = tube(3, 0.1);
    const double R = 1.05, eps0 = 0.01, sig = 0.25, lw = 0.7;
    const double d = 2 * M_PI / m->nper;
    double *x = malloc(sizeof *x * 3 * m->nv), *x0 = malloc(sizeof *x0 * 3 * m->nv);
    double *k = malloc(sizeof *k * m->nv), *kr = malloc(sizeof *kr * m->nv);
    const double psi0s[] = { 30 * M_PI / 180, 50 * M_PI / 180, 75 * M_PI / 180 };
    for (int c = 0; c < 3; c++) {
        const double psi0 = psi0s[c];
        for (int v = 0; v < m->nv; v++) {
            double f = R;
            if (m->ring[v] >= 0) {
                const double psi = remainder(m->phi0[v] + M_PI / 2, 2 * M_PI);
                const double u1 = remainder(psi - psi0, 2 * M_PI), u2 = remainder(psi + psi0, 2 * M_PI);
                const double e = eps0 * (1 + 0.5 * cos(2 * M_PI * m->x0[3 * v + 2] / lw));
                f = R * (1 + e * (exp(-u1 * u1 / (2 * sig * sig)) + exp(-u2 * u2 / (2 * sig * sig))));
            }
            x0[3 * v] = R * m->x0[3 * v], x0[3 * v + 1] = R * m->x0[3 * v + 1], x0[3 * v + 2] = m->x0[3 * v + 2];
            x[3 * v] = f * m->x0[3 * v], x[3 * v + 1] = f * m->x0[3 * v + 1], x[3 * v + 2] = m->x0[3 * v + 2];
        }
        hoop_like_bend(m, x0, kr);
        hoop_like_bend(m, x, k);
        double tw;
        assert_int_equal(tp_surface_theta_w(m, k, kr, FRAC, WINDOW, &tw, NULL, NULL), TP_OK);
        fprintf(stderr, "bumps at %.1f deg: theta_w %.3f deg (column %.2f deg)\n", psi0 * 180 / M_PI,
                tw * 180 / M_PI, d * 180 / M_PI);
        assert_close(tw, psi0, d / 4);
        /* the state against itself: no offset, no preferred angle, but a
         * finite answer (the flat profile's tie goes to the first column) */
        assert_int_equal(tp_surface_theta_w(m, k, k, FRAC, WINDOW, &tw, NULL, NULL), TP_OK);
        assert_true(isfinite(tw));
    }
    free(x), free(x0), free(k), free(kr);
    tp_mesh_free(&m);
}

/* ---- end to end ------------------------------------------------------- */

static void tiny(tp_case *c)
{
    tp_case_defaults(c);
    c->scene = TP_SCENE_BEND;
    c->L_over_R0 = 3;
    c->edge = 0.25;
    c->alpha = 0.02;
    c->p_hat = 0.05;
    c->p_steps = 2;
    c->ds0 = c->ds_max = 1;
    c->max_steps = 3;
    c->nev = 2;
    c->write_states = 0;
}

static int has_col(const table *t, const char *name)
{
    for (int j = 0; j < t->ncol; j++)
        if (!strcmp(t->names[j], name)) return 1;
    return 0;
}

static cJSON *jget(cJSON *o, const char *a, const char *b)
{
    cJSON *r = cJSON_GetObjectItem(o, a);
    if (b) r = cJSON_GetObjectItem(r, b);
    if (!r) fail_msg("summary: no %s%s%s", a, b ? "." : "", b ? b : "");
    return r;
}

/* The columns on the tiny tube (K_hat up to ~0.036, past TFT's onset p/2 =
 * 0.026 but before any instability: events.json is empty, so every theta_w
 * is "before onset"). kappa_thth_inner at the straight row: 1 within the
 * fit's (h/R)^2 / 2 (h/R = 0.24 here); it falls as the section ovalizes
 * (the inner line flattens: Brazier). theta_w_tft is recomputed from the
 * row's K_hat_lids with the library's TFT solver (1e-12: the same code). */
static void test_columns(void **s)
{
    (void)s;
    tp_case c;
    tiny(&c);
    assert_int_equal(tu_run_case(&c, "build/test-runs/observe-cols", "observe"), 0);
    table t = read_csv("build/test-runs/observe-cols/branch.csv");
    cJSON *ev = read_json("build/test-runs/observe-cols/events.json");
    cJSON *sum = read_json("build/test-runs/observe-cols/summary.json");
    assert_int_equal(cJSON_GetArraySize(ev), 0);
    assert_int_equal(t.nrow, 4);
    const double p = jget(jget(sum, "results", "theory"), "p_hat_used", NULL)->valuedouble;
    const double R = jget(sum, "results", "R_pressurized")->valuedouble, h = 0.25 / R;
    int past_tft = 0;
    for (int i = 0; i < t.nrow; i++) {
        const double kt = at(&t, i, "kappa_thth_inner"), tw = at(&t, i, "theta_w_deg");
        const double twt = at(&t, i, "theta_w_tft_deg"), K = at(&t, i, "K_hat_lids");
        assert_true(isfinite(kt) && isfinite(tw) && isfinite(twt));
        assert_true(tw == 0);
        double th0, twr;
        assert_int_equal(tp_theory_tft_theta0(p, K, &th0, &twr), TP_OK);
        assert_close(twt, twr * 180 / M_PI, 1e-12 * 180);
        if (K <= p / 2) {
            assert_true(twt == 0);
        } else {
            past_tft++;
            assert_true(twt > 0);
        }
    }
    assert_true(past_tft >= 1);
    assert_close(at(&t, 0, "kappa_thth_inner"), 1, 0.5 * h * h);
    assert_true(at(&t, t.nrow - 1, "kappa_thth_inner") < at(&t, 0, "kappa_thth_inner"));
    assert_non_null(cJSON_GetObjectItem(jget(sum, "results", NULL), "p_hat_eff"));
    assert_string_equal(jget(sum, "results", "p_hat_basis")->valuestring, "E");
    free_table(&t);
    cJSON_Delete(ev);
    cJSON_Delete(sum);

    /* analysis.curvature = false: the columns are absent */
    tiny(&c);
    c.curvature_on = 0;
    c.eigen_on = 0;
    c.max_steps = 1;
    assert_int_equal(tu_run_case(&c, "build/test-runs/observe-off", "observe"), 0);
    t = read_csv("build/test-runs/observe-off/branch.csv");
    assert_false(has_col(&t, "kappa_thth_inner") || has_col(&t, "theta_w_deg") || has_col(&t, "theta_w_tft_deg"));
    assert_true(has_col(&t, "N_z_tft") && has_col(&t, "neg"));
    free_table(&t);
}

/* E -> E_eff: the theory is evaluated at p_hat_eff = p_hat / f, f = Y_eff/Y
 * (the ramp's value at the target pressure), with alpha_eff = alpha /
 * sqrt(f), and its torques and resultants are put back in units of E t R^2,
 * E t (times f). So, exactly (to rounding, 1e-12):
 *  - TFT onset K_hat_w = p/2 moves by 1/f;
 *  - TFT onset torque pi p_hat / 2, linear in p_hat, moves by 1/f in units
 *    of Y_eff, i.e. not at all in units of Y (M_w = pi p R^3 / 2 has no
 *    modulus in it);
 *  - M_hat_tft = pi K_hat before both onsets moves by f (the tube's
 *    bending stiffness is E_eff t pi R^3);
 *  - N_z_tft = p/2 - f K_hat (E units) before both onsets;
 *  - the measured columns and the p_hat of the results do not move.
 * Eigenvalues are off: the theory is what is compared, and it is cheaper. */
static void test_p_hat_basis(void **s)
{
    (void)s;
    tp_case c;
    tiny(&c);
    c.eigen_on = 0;
    assert_int_equal(tu_run_case(&c, "build/test-runs/observe-E", "observe"), 0);
    tiny(&c);
    c.eigen_on = 0;
    c.p_hat_basis = TP_PBASIS_E_EFF;
    assert_int_equal(tu_run_case(&c, "build/test-runs/observe-Eeff", "observe"), 0);
    table a = read_csv("build/test-runs/observe-E/branch.csv"), b = read_csv("build/test-runs/observe-Eeff/branch.csv");
    cJSON *sa = read_json("build/test-runs/observe-E/summary.json");
    cJSON *sb = read_json("build/test-runs/observe-Eeff/summary.json");
    const double f = jget(jget(sb, "pressure_ramp", "effective_moduli"), "Y_eff_over_Y_at_target", NULL)->valuedouble;
    fprintf(stderr, "Y_eff/Y at the target pressure: %.6f\n", f);
    assert_true(f > 0.5 && f < 1.5 && fabs(f - 1) > 1e-3); /* a visible correction at p_hat 0.05 */
    assert_close(jget(jget(sb, "results", "theory"), "Y_eff_over_Y", NULL)->valuedouble, f, 0);
    assert_string_equal(jget(sb, "results", "p_hat_basis")->valuestring, "E_eff");
    const double pa = jget(sa, "results", "p_hat")->valuedouble, pb = jget(sb, "results", "p_hat")->valuedouble;
    assert_close(pb, pa, 0);
    assert_rel(jget(sb, "results", "p_hat_eff")->valuedouble, pa / f, 1e-15);
    assert_rel(jget(jget(sb, "results", "theory"), "p_hat_used", NULL)->valuedouble, pa / f, 1e-15);
    cJSON *ta = jget(sa, "results", "theory"), *tb = jget(sb, "results", "theory");
    assert_rel(jget(tb, "tft_K_hat_w", NULL)->valuedouble, jget(ta, "tft_K_hat_w", NULL)->valuedouble / f, 1e-12);
    assert_rel(jget(tb, "tft_M_hat_w", NULL)->valuedouble, jget(ta, "tft_M_hat_w", NULL)->valuedouble, 1e-12);
    assert_rel(jget(tb, "alpha_used", NULL)->valuedouble, jget(ta, "alpha", NULL)->valuedouble / sqrt(f), 1e-12);
    assert_int_equal(a.nrow, b.nrow);
    const double kw = fmin(pa, pa / f) / 2;
    int pre = 0;
    for (int i = 0; i < a.nrow; i++) {
        static const char *const measured[] = { "theta_deg", "K_hat_lids", "K_hat_medial", "M_hat", "E_total",
                                                "N_z", "kappa_thth_inner", "theta_w_deg" };
        for (size_t j = 0; j < sizeof measured / sizeof measured[0]; j++)
            assert_close(at(&b, i, measured[j]), at(&a, i, measured[j]), 0);
        const double K = at(&a, i, "K_hat_lids");
        if (K > 0 && K <= kw) {
            pre++;
            assert_rel(at(&b, i, "M_hat_tft"), f * at(&a, i, "M_hat_tft"), 1e-12);
            assert_rel(at(&b, i, "N_z_tft"), pa / 2 - f * K, 1e-12);
        }
    }
    assert_true(pre >= 2);
    free_table(&a), free_table(&b);
    cJSON_Delete(sa), cJSON_Delete(sb);
}

/* No pressure, no ramp to fit E_eff from: refused by validation, naming
 * the key (exit status 2 before any work). */
static void test_p_hat_basis_needs_ramp(void **s)
{
    (void)s;
    tp_case c;
    tiny(&c);
    c.p_hat_basis = TP_PBASIS_E_EFF;
    assert_int_equal(tp_case_validate(&c), TP_OK);
    c.pressure_on = 0;
    assert_int_equal(tp_case_validate(&c), TP_ERR_INPUT);
    assert_non_null(strstr(tp_error_msg(), "analysis.p_hat_basis"));
    tp_error_clear();
    c.pressure_on = 1;
    c.p_hat = 0;
    c.p_atm = 0;
    assert_int_equal(tp_case_validate(&c), TP_ERR_INPUT);
    assert_non_null(strstr(tp_error_msg(), "analysis.p_hat_basis"));
    tp_error_clear();
    c.p_hat_basis = TP_PBASIS_E;
    assert_int_equal(tp_case_validate(&c), TP_OK);
    assert_int_equal(tp_case_set(&c, "analysis.p_hat_basis=E_eff"), TP_OK);
    assert_int_equal(c.p_hat_basis, TP_PBASIS_E_EFF);
    assert_int_equal(tp_case_set(&c, "analysis.p_hat_basis=Eeff"), TP_ERR_INPUT);
    tp_error_clear();
}

int main(void)
{
    const struct CMUnitTest t[] = {
        cmocka_unit_test(test_inner_hoop_curvature),
        cmocka_unit_test(test_theta_w_bumps),
        cmocka_unit_test(test_p_hat_basis_needs_ramp),
        cmocka_unit_test(test_columns),
        cmocka_unit_test(test_p_hat_basis),
    };
    return cmocka_run_group_tests(t, NULL, NULL);
}
