/* test_bend.c - the bending scene end to end on small tubes (thick shells
 * whose wrinkles a coarse mesh resolves, NOTES.md section 6):
 *  - the torque M = (1/2) dE/dtheta of each row against the derivative of
 *    the equilibrium energy along the branch (envelope theorem);
 *  - a pressurized tube's wrinkling bifurcation found, located, classified
 *    and switched, with kappa_w compared with Qiu's cubic and TFT, and
 *    switched to the same state when the known-branch reference is skipped,
 *    and when the switch follows the bifurcated branch instead of relaxing.
 * These runs take tens of seconds; under the sanitizer build (TP_ASAN set)
 * only the first, shortest one runs.
 */
#include <string.h>
#include <unistd.h>

#include "testrun.h"
#include "analysis/theory.h"

static void run_case(tp_case *c, const char *dir) { assert_int_equal(tu_run_case(c, dir, "test"), 0); }

static void small_tube(tp_case *c, double alpha, double p_hat, double edge, double L)
{
    tp_case_defaults(c);
    c->scene = TP_SCENE_BEND;
    c->alpha = alpha;
    c->p_hat = p_hat;
    c->pressure_on = p_hat > 0;
    c->edge = edge;
    c->L_over_R0 = L;
    c->p_steps = 3;
    c->write_states = 0;
}

/* M_hat = (1/2) dE/dtheta / R^2 in each row; the envelope theorem makes it
 * the total derivative of E_total along the branch. The derivative of the
 * parabola through three consecutive rows is exact for a quadratic E(theta)
 * and errs by |E'''| h1 h2 / 6 otherwise; with steps of 0.3 deg at theta of a
 * few degrees and E''' of order E'/theta^2 (the tube's response is nearly
 * linear there), that is below 1e-3 of E'. */
static void test_torque_envelope(void **s)
{
    tp_case c;
    small_tube(&c, 0.02, 0.05, 0.25, 3);
    c.eigen_on = 0;
    c.switch_on = 0;
    c.ds0 = c.ds_max = 0.3;
    c.max_steps = 8;
    run_case(&c, "build/test-runs/envelope");
    table t = read_csv("build/test-runs/envelope/branch.csv");
    cJSON *sum = read_json("build/test-runs/envelope/summary.json");
    const double R = cJSON_GetObjectItem(cJSON_GetObjectItem(sum, "results"), "R_pressurized")->valuedouble;
    assert_true(t.nrow >= 6);
    for (int i = 2; i + 1 < t.nrow; i++) {
        double t0 = at(&t, i - 1, "theta_deg") * M_PI / 180, t1 = at(&t, i, "theta_deg") * M_PI / 180,
               t2 = at(&t, i + 1, "theta_deg") * M_PI / 180;
        double e0 = at(&t, i - 1, "E_total"), e1 = at(&t, i, "E_total"), e2 = at(&t, i + 1, "E_total");
        double h1 = t1 - t0, h2 = t2 - t1;
        double d = -h2 / (h1 * (h1 + h2)) * e0 + (h2 - h1) / (h1 * h2) * e1 + h1 / (h2 * (h1 + h2)) * e2;
        double M = 0.5 * d / (R * R);
        assert_rel(at(&t, i, "M_hat"), M, 1e-3);
    }
    free_table(&t);
    cJSON_Delete(sum);
}

/* Runs the case into dir and reads its events.json and summary.json (*ev,
 * *sum: the caller frees them); returns the first event, checked to be a
 * bifurcation classified wrinkling whose switch found a stable state. */
static cJSON *run_wrinkling(tp_case *c, const char *dir, cJSON **ev, cJSON **sum)
{
    char p[1200];
    run_case(c, dir);
    snprintf(p, sizeof p, "%s/events.json", dir);
    *ev = read_json(p);
    snprintf(p, sizeof p, "%s/summary.json", dir);
    *sum = read_json(p);
    cJSON *e = cJSON_GetArrayItem(*ev, 0);
    assert_non_null(e);
    assert_string_equal(cJSON_GetObjectItem(e, "kind")->valuestring, "bifurcation");
    assert_string_equal(cJSON_GetObjectItem(e, "classification")->valuestring, "wrinkling");
    assert_true(cJSON_IsTrue(cJSON_GetObjectItem(cJSON_GetObjectItem(e, "switch"), "found")));
    return e;
}

/* The quick-start scene (cases/quickstart.ini: alpha = 0.005, p_hat = 0.08,
 * p_hat/2 = 4 x 2 alpha, L = 6 R0, 6.3 edges per wavelength): the
 * fundamental branch loses stability by wrinkling on the compressed side;
 * the event is located to the requested tolerance, the switch finds a stable
 * wrinkled state of lower energy, and kappa_w lies between TFT's onset and
 * 1.5 times Qiu's (coarse short tubes overshoot theory: NOTES.md section 6
 * reports 0.12-0.13 against 0.065 for L = 4 R0 and edge 0.15 R0; this scene
 * gives about 1.2 times Qiu's value). */
static void test_wrinkling(void **s)
{
    if (getenv("TP_ASAN")) skip();
    tp_case c;
    tp_case_defaults(&c);
    assert_int_equal(tp_case_read(&c, "cases/quickstart.ini"), TP_OK);
    c.write_states = 0;
    c.theta_max_deg = 12.5;
    cJSON *ev, *sum, *e = run_wrinkling(&c, "build/test-runs/wrinkling", &ev, &sum);
    double lo = cJSON_GetObjectItem(e, "theta_bracket_deg_lo")->valuedouble;
    double hi = cJSON_GetObjectItem(e, "theta_bracket_deg_hi")->valuedouble;
    assert_true(fabs(hi - lo) <= 1e-6 * hi * 1.0001 + 1e-12);
    /* a crossing, not a jump (events.c): the test function of opposite
     * signs at the bracket's ends, and no test_function_jump */
    const cJSON *fb = cJSON_GetObjectItem(e, "test_function_bracket");
    assert_int_equal(cJSON_GetArraySize(fb), 2);
    assert_true(cJSON_GetArrayItem(fb, 0)->valuedouble * cJSON_GetArrayItem(fb, 1)->valuedouble <= 0);
    assert_null(cJSON_GetObjectItem(e, "test_function_jump"));
    cJSON *m = cJSON_GetObjectItem(e, "mode");
    assert_true(fabs(cJSON_GetObjectItem(m, "phi_peak_deg")->valuedouble + 90) < 30); /* compressed side */
    cJSON *sw = cJSON_GetObjectItem(e, "switch");
    cJSON *res = cJSON_GetObjectItem(sum, "results");
    double p_hat = cJSON_GetObjectItem(res, "p_hat")->valuedouble;
    double alpha = cJSON_GetObjectItem(cJSON_GetObjectItem(res, "theory"), "alpha")->valuedouble;
    double K_w = cJSON_GetObjectItem(res, "K_hat_w_medial")->valuedouble, kq, Kq;
    assert_int_equal(tp_theory_qiu_kappa_w(p_hat, alpha, &kq), TP_OK);
    assert_int_equal(tp_theory_K_from_kappa(kq, &Kq), TP_OK);
    assert_true(K_w > tp_theory_tft_K_w(p_hat));
    assert_true(K_w < 1.5 * Kq);
    assert_string_equal(cJSON_GetObjectItem(e, "reference")->valuestring, "followed");
    assert_true(cJSON_GetObjectItem(e, "reference_negative_eigenvalues")->valueint > 0);
    /* Following it costs at most two factorizations per step (bend_switch.c's 4
     * predicted steps; 6 in all here, where eight steps from the last state
     * cost 21). */
    assert_true(cJSON_GetObjectItem(e, "reference_factorizations")->valueint <= 8);
    /* The reference is timed as part of the switch: both timers lie inside
     * the "branch switching" phase's wall time. */
    cJSON *tm = cJSON_GetObjectItem(sum, "timers"), *ph, *sw_ph = NULL;
    cJSON_ArrayForEach(ph, cJSON_GetObjectItem(sum, "phases"))
        if (!strcmp(cJSON_GetObjectItem(ph, "name")->valuestring, "branch switching")) sw_ph = ph;
    assert_non_null(sw_ph);
    const double t_ref = cJSON_GetObjectItem(tm, "events.switch_reference")->valuedouble,
                 t_sw = cJSON_GetObjectItem(tm, "events.switch")->valuedouble;
    assert_true(t_ref > 0 && t_sw > 0);
    assert_true(t_ref + t_sw <= cJSON_GetObjectItem(sw_ph, "wall_seconds")->valuedouble * (1 + 1e-9));

    /* The same run with the known-branch reference skipped (as where many
     * modes cross at once): the relaxation does not depend on the
     * reference, only the acceptance does, so the switch must take the same
     * wrinkled state - the same torque to round-off of the Newton polish
     * (ftol 1e-9 on forces of order 1e-3: far below 1e-7) - and say why it
     * had no reference, in the event and in the summary's warnings. */
    const int ref_max_neg = c.switch_ref_max_neg;
    c.switch_ref_max_neg = 0;
    cJSON *ev2, *sum2, *e2 = run_wrinkling(&c, "build/test-runs/wrinkling_noref", &ev2, &sum2);
    assert_string_equal(cJSON_GetObjectItem(e2, "reference")->valuestring, "skipped");
    assert_null(cJSON_GetObjectItem(e2, "reference_negative_eigenvalues"));
    cJSON *sw2 = cJSON_GetObjectItem(e2, "switch");
    assert_rel(cJSON_GetObjectItem(sw2, "M_hat")->valuedouble, cJSON_GetObjectItem(sw, "M_hat")->valuedouble, 1e-7);
    int warned = 0;
    cJSON *w;
    cJSON_ArrayForEach(w, cJSON_GetObjectItem(sum2, "warnings"))
        warned |= strstr(w->valuestring, "switch_reference_max_neg = 0") != NULL;
    assert_true(warned);

    /* The same run switching by following the bifurcated branch
     * (analysis.switch_follow): the wrinkling bifurcation is supercritical
     * here, so the branch leaves along the mode, forward and stable, and
     * the follow stops at its first stable point past the switch angle
     * (theta* + 0.5 deg); the polish at that angle must land on the state
     * the relaxation found, M_hat to the polish's round-off as above, with
     * no relaxation (no CG iteration in the switching phase). */
    c.switch_ref_max_neg = ref_max_neg;
    c.switch_follow = 40;
    cJSON *ev3, *sum3, *e3 = run_wrinkling(&c, "build/test-runs/wrinkling_follow", &ev3, &sum3);
    cJSON *sw3 = cJSON_GetObjectItem(e3, "switch");
    /* one sign where the critical mode is antisymmetric (its signs mirror
     * images, at the fundamental branch's symmetric state), else both:
     * which of the onset's nearly degenerate pair is critical is round-off */
    cJSON *res3 = cJSON_GetObjectItem(e3, "mode_resolved");
    const double par3 = cJSON_GetObjectItem(res3 ? res3 : e3, res3 ? "parity" : "mode_parity")->valuedouble;
    assert_int_equal(cJSON_GetObjectItem(sw3, "signs_followed")->valueint, par3 < -0.99 ? 1 : 2);
    assert_int_equal(cJSON_GetObjectItem(sw3, "signs_relaxed")->valueint, 0);
    assert_true(cJSON_GetObjectItem(sw3, "follow_points")->valueint >= 1);
    assert_rel(cJSON_GetObjectItem(sw3, "M_hat")->valuedouble, cJSON_GetObjectItem(sw, "M_hat")->valuedouble, 1e-7);
    assert_rel(cJSON_GetObjectItem(sw3, "A")->valuedouble, cJSON_GetObjectItem(sw, "A")->valuedouble, 1e-6);
    cJSON *ph3, *sw_ph3 = NULL;
    cJSON_ArrayForEach(ph3, cJSON_GetObjectItem(sum3, "phases"))
        if (!strcmp(cJSON_GetObjectItem(ph3, "name")->valuestring, "branch switching")) sw_ph3 = ph3;
    assert_non_null(sw_ph3);
    cJSON *cnt3 = cJSON_GetObjectItem(sw_ph3, "counters");
    assert_null(cJSON_GetObjectItem(cnt3, "relax.calls"));
    cJSON_Delete(ev3);
    cJSON_Delete(sum3);
    cJSON_Delete(ev2);
    cJSON_Delete(sum2);
    cJSON_Delete(ev);
    cJSON_Delete(sum);
}

int main(void)
{
    const struct CMUnitTest t[] = {
        cmocka_unit_test(test_torque_envelope),
        cmocka_unit_test(test_wrinkling),
    };
    return cmocka_run_group_tests(t, NULL, NULL);
}
