/* test_hard.c - hard cases stay numerically stable (small sizes): each run
 * completes, or stops with a stated reason, and writes only finite numbers
 * (the CSV writer refuses anything else, so a completed run proves it).
 *  - a mesh too coarse for its wrinkles is warned about;
 *  - p_hat 1e-4 (between the shell and balloon limits) and p_hat 0.16
 *    (strains near 0.17, the lattice far from linear) pressurize;
 *  - K_tau = 1 (soft hands: the lids lag the targets) and 100 (nearly
 *    prescribed rotation) bend;
 *  - a very fine mesh for its shell (ill-conditioned Hessian) bends with
 *    every row converged and the linear torque law kept. */
#include <math.h>
#include <string.h>

#include "testrun.h"

/* Runs the case into dir and returns its summary.json. */
static const char *run(tp_case *c, const char *dir)
{
    assert_int_equal(tu_run_case(c, dir, "hard"), 0);
    char p[1200];
    snprintf(p, sizeof p, "%s/summary.json", dir);
    return tu_read_file(p);
}

static void base(tp_case *c, int scene)
{
    tp_case_defaults(c);
    c->scene = scene;
    c->L_over_R0 = 3;
    c->edge = 0.25;
    c->alpha = 0.02;
    c->p_hat = 0.05;
    c->p_steps = 3;
    c->write_states = 0;
}

static void test_coarse_mesh_warned(void **s)
{
    tp_case c;
    base(&c, TP_SCENE_PRESSURIZE);
    c.alpha = 0.001; /* wavelength 2 pi sqrt(alpha) = 0.2 R0: under one edge */
    const char *sum = run(&c, "build/test-runs/hard-coarse");
    assert_non_null(strstr(sum, "the mesh cannot resolve wrinkles"));
    assert_non_null(strstr(sum, "\"status\":\t\"completed\""));
}

static void test_tiny_and_large_pressure(void **s)
{
    tp_case c;
    base(&c, TP_SCENE_PRESSURIZE);
    c.p_hat = 1e-4;
    assert_non_null(strstr(run(&c, "build/test-runs/hard-p1e-4"), "\"status\":\t\"completed\""));
    base(&c, TP_SCENE_PRESSURIZE);
    c.p_hat = 0.16;
    c.p_steps = 8;
    const char *sum = run(&c, "build/test-runs/hard-p016");
    assert_non_null(strstr(sum, "\"status\":\t\"completed\""));
    /* The hoop strain is large (linear theory: 5/6 0.16 R/R0 = 0.15 and
     * more): check it is there and finite rather than its value. */
    const char *e = strstr(sum, "\"eps_thth\":");
    assert_non_null(e);
    double eps = strtod(strchr(e, ':') + 1, NULL);
    assert_true(eps > 0.12 && eps < 0.3);
}

static void test_k_tau_range(void **s)
{
    const double K[2] = { 1, 100 };
    for (int k = 0; k < 2; k++) {
        tp_case c;
        base(&c, TP_SCENE_BEND);
        c.K_tau = K[k];
        c.max_steps = 4;
        c.ds0 = c.ds_max = 1;
        c.nev = 2;
        const char *sum = run(&c, k ? "build/test-runs/hard-ktau100" : "build/test-runs/hard-ktau1");
        assert_non_null(strstr(sum, "\"status\":\t\"completed\""));
        assert_non_null(strstr(sum, "\"stop\":"));
    }
}

/* A very fine mesh for its shell: edge 0.04 R0 on a thin shell (alpha
 * 0.002), about 13,000 vertices on a 2 R0 tube. The Hessian's stretching
 * part grows like ks and its bending part like kb / edge^2, so its condition
 * number is of order (L / edge)^2 ks / kb ~ 1e8 here. Newton must still
 * reach the force tolerance at every row, the eigen-solver must return
 * finite positive values, and the torque must be the derivative of the
 * equilibrium energy along the branch (envelope theorem; test_bend.c does
 * the same on a coarse tube): E(theta_2) - E(theta_0) against the exact
 * integral of dE/dtheta = 2 M_hat R^2 fitted as a theta + c theta^3 through
 * the two bent rows (the torque is odd in theta). The neglected theta^5 term
 * is of relative size (c theta^2 / a)^2, 3e-4 at theta = 1 deg on this tube
 * (the Brazier softening c theta^2 / a is 1.7% there): tolerance 5e-4. */
static void test_fine_mesh(void **s)
{
    if (getenv("TP_ASAN")) skip(); /* a minute under the sanitizers for no new code path */
    tp_case c;
    base(&c, TP_SCENE_BEND);
    c.L_over_R0 = 2;
    c.edge = 0.04;
    c.alpha = 0.002;
    c.p_hat = 0.05;
    c.max_steps = 2;
    c.ds0 = c.ds_max = 0.5;
    c.nev = 2;
    const char *dir = "build/test-runs/hard-fine";
    const char *sum = run(&c, dir);
    assert_non_null(strstr(sum, "\"status\":\t\"completed\""));
    const char *rp = strstr(sum, "\"R_pressurized\":");
    assert_non_null(rp);
    const double R = strtod(strchr(rp, ':') + 1, NULL);
    char p[1200];
    snprintf(p, sizeof p, "%s/branch.csv", dir);
    table t = read_csv(p);
    assert_int_equal(t.nrow, 3);
    double th[3], dE[3];
    for (int i = 0; i < t.nrow; i++) {
        assert_true(at(&t, i, "residual") < c.ftol);
        assert_true(isfinite(at(&t, i, "eig1")) && at(&t, i, "eig1") > 0);
        th[i] = at(&t, i, "theta_deg") * M_PI / 180;
        dE[i] = 2 * R * R * at(&t, i, "M_hat");
    }
    assert_true(th[0] == 0 && th[1] > 0 && th[2] > th[1]);
    /* a th + c th^3 through (th1, dE1), (th2, dE2) */
    const double det = th[1] * th[2] * th[2] * th[2] - th[2] * th[1] * th[1] * th[1];
    const double a = (dE[1] * th[2] * th[2] * th[2] - dE[2] * th[1] * th[1] * th[1]) / det;
    const double cc = (th[1] * dE[2] - th[2] * dE[1]) / det;
    const double work = a * th[2] * th[2] / 2 + cc * th[2] * th[2] * th[2] * th[2] / 4;
    const double rise = at(&t, 2, "E_total") - at(&t, 0, "E_total");
    assert_true(rise > 0 && fabs(work / rise - 1) < 5e-4);
    free_table(&t);
}

int main(void)
{
    const struct CMUnitTest t[] = {
        cmocka_unit_test(test_coarse_mesh_warned),
        cmocka_unit_test(test_tiny_and_large_pressure),
        cmocka_unit_test(test_k_tau_range),
        cmocka_unit_test(test_fine_mesh),
    };
    return cmocka_run_group_tests(t, NULL, NULL);
}
