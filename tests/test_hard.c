/* test_hard.c - hard cases stay numerically stable (small sizes): each run
 * completes, or stops with a stated reason, and writes only finite numbers
 * (the CSV writer refuses anything else, so a completed run proves it).
 *  - a mesh too coarse for its wrinkles is warned about;
 *  - p_hat 1e-4 (between the shell and balloon limits) and p_hat 0.16
 *    (strains near 0.17, the lattice far from linear) pressurize;
 *  - K_tau = 1 (soft hands: the lids lag the targets) and 100 (nearly
 *    prescribed rotation) bend. */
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

int main(void)
{
    const struct CMUnitTest t[] = {
        cmocka_unit_test(test_coarse_mesh_warned),
        cmocka_unit_test(test_tiny_and_large_pressure),
        cmocka_unit_test(test_k_tau_range),
    };
    return cmocka_run_group_tests(t, NULL, NULL);
}
