/* test_collapse.c - an unpressurized tube bent until it collapses (issue
 * "at p = 0 the result must be a direct collapse"), small enough for make
 * test: a thick shell (alpha = 0.05, wavelength 2 pi sqrt(alpha) R0 = 1.41
 * R0, 6.1 edges) of length 16 R0 (about 2,300 vertices).
 *
 * Checked against Brazier's closed forms (NOTES.md section 4):
 *  - along the fundamental branch the torque follows the Brazier curve
 *    M_bar = pi (k - k^3 / 8), k = K_hat / alpha. Tolerance 5%: the curve is
 *    the infinitely long thin tube's; the lids restrain ovalization over a
 *    length of order R0 / sqrt(alpha) = 4.5 R0 at each end, and the wall's
 *    own bending stiffness adds 2 alpha^2 = 0.5% to the slope;
 *  - the first instability is a bifurcation at k = K_hat_lids / alpha within
 *    10% of kappa_bar_w = 1.320: for a shell this thick the theory's
 *    curvature is ambiguous to O(kappa_hat_w) = 1.32 alpha = 6.6% (medial
 *    against innermost line, K = kappa / (1 + kappa R)), plus the ends;
 *  - the branch is not followed past it: the switch's relaxation
 *    (CG, L-BFGS on the factored Hessian, Newton: analysis.relax_descent =
 *    lbfgs) reaches the collapsed tube, a stable state at the same lid
 *    angle with the torque halved (measured: 0.164 -> 0.082 M_hat); any
 *    drop of more than 5% is classified "collapse", and the run goes on
 *    along the collapsed branch, stable, its torque below 95% of the
 *    event's. Which collapsed state each sign's 300 CG iterations reach
 *    is decided by round-off (that CG is chaotic in its start), so no check
 *    depends on it: with CHOLMOD's default supernodes the first sign ended
 *    on an asymmetric state whose whole force the lattice's roll torque
 *    holds above ftol (its Newton finish stopped on the force modulo the
 *    roll, solve.h tp_stop_force); with tubepath's larger supernodes
 *    (linalg.h TP_NRELAX) on one whose whole force converges.
 * test_collapse_p0_flip repeats it with L-BFGS's factor flipping the
 * negative curvature (analysis.relax_precond = flip): the same checks, and
 * the flip must have run and sufficed (no shift ladder on top). Whether a
 * sign's L-BFGS then ends stable by itself within its 200 iterations is
 * not checked: session 17 measured 195, and a path changed in round-off
 * (session 21's cut on several crossings) took both signs to the cap and
 * to the Newton finish, on the same collapsed state.
 * test_collapse_runaway repeats the scene with shifted Newton alone
 * (relax_descent = newton) on the cut budget (solver.maxiter 5: 50
 * iterations): it does not reach the collapsed state, the relaxation runs
 * away downhill (torque drop above 5%, "collapse"), and the run stops
 * there with that reason: the runaway path of the switch (bend_switch.c). Before
 * L-BFGS every relaxation of this scene ran away, whatever its budget. Both
 * are skipped under the sanitizer build (TP_ASAN).
 */
#include <math.h>

#include "testrun.h"

static void collapse_case(tp_case *cp, int descent, int precond, const char *dir)
{
    tp_case c;
    tp_case_defaults(&c);
    c.scene = TP_SCENE_BEND;
    c.pressure_on = 0;
    c.alpha = 0.05;
    c.edge = 0.23;
    c.L_over_R0 = 16;
    c.theta_max_deg = 34;
    c.ds0 = 2;
    c.ds_max = 4;
    c.max_steps = 40;
    c.nev = 4;
    c.relax_maxiter = 300;
    c.relax_descent = descent;
    c.relax_precond = precond;
    c.maxiter = 5;
    c.write_states = 0;
    assert_int_equal(tu_run_case(&c, dir, "collapse"), 0);
    *cp = c;
}

static void check_collapsed(int precond, const char *dir)
{
    tp_case c;
    collapse_case(&c, TP_DESCENT_LBFGS, precond, dir);
    char p[1200];
    snprintf(p, sizeof p, "%s/summary.json", dir);
    cJSON *sum = read_json(p);
    assert_string_equal(cJSON_GetObjectItem(sum, "status")->valuestring, "completed");
    const double alpha =
        cJSON_GetObjectItem(cJSON_GetObjectItem(cJSON_GetObjectItem(sum, "results"), "theory"), "alpha")->valuedouble;
    assert_true(fabs(alpha / 0.05 - 1) < 0.01);

    snprintf(p, sizeof p, "%s/events.json", dir);
    cJSON *ev = read_json(p);
    cJSON *e = cJSON_GetArrayItem(ev, 0);
    assert_non_null(e);
    assert_string_equal(cJSON_GetObjectItem(e, "kind")->valuestring, "bifurcation");
    assert_string_equal(cJSON_GetObjectItem(e, "classification")->valuestring, "collapse");
    const double th_w = cJSON_GetObjectItem(e, "theta_deg")->valuedouble;
    const double kw = cJSON_GetObjectItem(e, "K_hat_lids")->valuedouble / alpha;
    assert_true(fabs(kw / 1.320 - 1) < 0.10);
    cJSON *sw = cJSON_GetObjectItem(e, "switch");
    assert_true(cJSON_IsTrue(cJSON_GetObjectItem(sw, "found")));
    assert_null(cJSON_GetObjectItem(sw, "runaway"));
    assert_true(cJSON_GetObjectItem(sw, "torque_drop")->valuedouble > 0.05);
    const double M_w = cJSON_GetObjectItem(e, "M_hat")->valuedouble;

    snprintf(p, sizeof p, "%s/branch.csv", dir);
    table t = read_csv(p);
    int nbr = 0;
    for (int i = 1; i < t.nrow && at(&t, i, "theta_deg") < th_w; i++, nbr++) {
        const double k = at(&t, i, "K_hat_lids") / alpha, M = at(&t, i, "M_hat") / alpha;
        const double brazier = M_PI * (k - k * k * k / 8);
        assert_true(fabs(M / brazier - 1) < 0.05);
    }
    assert_true(nbr >= 5);
    int ncol = 0;
    for (int i = 0; i < t.nrow; i++)
        if (at(&t, i, "theta_deg") > th_w && at(&t, i, "neg") == 0 && at(&t, i, "M_hat") < 0.95 * M_w) ncol++;
    print_message("collapsed branch: %d stable rows below 95%% of the event's torque %.4f\n", ncol, M_w);
    assert_true(ncol >= 1);
    if (precond == TP_PRECOND_FLIP) {
        /* the flip ran and sufficed: no refresh needed the shift ladder on
         * top of it */
        cJSON *cnt = cJSON_GetObjectItem(sum, "counters"), *fc = cJSON_GetObjectItem(cnt, "flip.calls");
        assert_non_null(fc);
        assert_true(fc->valuedouble >= 1);
        assert_null(cJSON_GetObjectItem(cnt, "flip.short"));
    }

    free_table(&t);
    cJSON_Delete(ev);
    cJSON_Delete(sum);
}

static void test_collapse_p0(void **s)
{
    if (getenv("TP_ASAN")) skip(); /* minutes under the sanitizers; the solver paths it takes are covered there */
    check_collapsed(TP_PRECOND_SHIFT, "build/test-runs/collapse");
}

/* The same with L-BFGS's factor flipping the negative curvature
 * (analysis.relax_precond = flip, linalg/flip.c). */
static void test_collapse_p0_flip(void **s)
{
    if (getenv("TP_ASAN")) skip();
    check_collapsed(TP_PRECOND_FLIP, "build/test-runs/collapse-flip");
}

static void test_collapse_runaway(void **s)
{
    if (getenv("TP_ASAN")) skip();
    tp_case c;
    const char *dir = "build/test-runs/collapse-runaway";
    collapse_case(&c, TP_DESCENT_NEWTON, TP_PRECOND_SHIFT, dir);
    char p[1200];
    snprintf(p, sizeof p, "%s/summary.json", dir);
    cJSON *sum = read_json(p);
    assert_string_equal(cJSON_GetObjectItem(sum, "status")->valuestring, "completed");
    assert_non_null(strstr(cJSON_GetObjectItem(sum, "stop")->valuestring, "collapsed"));
    snprintf(p, sizeof p, "%s/events.json", dir);
    cJSON *ev = read_json(p);
    cJSON *e = cJSON_GetArrayItem(ev, 0);
    assert_non_null(e);
    assert_string_equal(cJSON_GetObjectItem(e, "classification")->valuestring, "collapse");
    cJSON *sw = cJSON_GetObjectItem(e, "switch");
    assert_true(cJSON_IsTrue(cJSON_GetObjectItem(sw, "runaway")));
    assert_true(cJSON_GetObjectItem(sw, "torque_drop")->valuedouble > 0.05);
    cJSON_Delete(ev);
    cJSON_Delete(sum);
}

int main(void)
{
    const struct CMUnitTest t[] = { cmocka_unit_test(test_collapse_p0), cmocka_unit_test(test_collapse_p0_flip),
                                    cmocka_unit_test(test_collapse_runaway) };
    return cmocka_run_group_tests(t, NULL, NULL);
}
