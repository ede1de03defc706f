/* test_solve.c - the equilibrium solvers and the pressure ramp:
 *  - Newton and nonlinear CG, from the same start with the same stopping
 *    criteria, reach the same equilibrium;
 *  - the strains of a pressurized tube far from the lids against linear
 *    elasticity, eps_thth = 5/6 p_hat and eps_zz = 1/6 p_hat;
 *  - the pressure scene's files alone reproduce its energy
 *    (tools/energy_from_files.py);
 *  - the convergence measure leaves the fixed vertex's reaction out;
 *  - shifted Newton's lift probe: unshifted quadratic steps at a stable
 *    state whose sparse part is indefinite; no doubling below round-off;
 *  - expansion reaches plain Newton's minimum;
 *  - L-BFGS on the factored Hessian reaches it too, at a quarter of the
 *    factorizations; with the negative curvature flipped, without a shift;
 *  - the escape step off an unstable state, on closed-form mode energies;
 *  - the natural pressure ramp's predictor: no shifted iteration, at most 3
 *    per step, the same end as the arclength ramp. */
#include <string.h>

#include "testrun.h"
#include "analysis/geometry.h"
#include "solve/solve.h"

static tp_model *make_model(tp_mesh *m, double alpha, double p)
{
    const double ks = sqrt(3.0) / 2;
    tp_model_params par = { .ks = ks, .kb = 2 / sqrt(3.0) * alpha * alpha, .p = p,
                            .ktau = 14 * ks * m->edge_mean * m->edge_mean, .kcm = 0.5 * ks, .theta = 0,
                            .lid_factor = 1, .gauge_rotation = 1, .terms = 31 };
    return tp_model_create(m, &par);
}

static int top_vertex(const tp_mesh *m)
{
    for (int v = 0; v < m->nv; v++)
        if (m->ring[v] == m->nring / 2 && fabs(m->x0[3 * v]) < 1e-12 && m->x0[3 * v + 1] > 0) return v;
    return 0;
}

/* A short thick pressurized tube (L = 2.5 R0, edges 0.3 R0, alpha = p =
 * 0.05) at theta = 0, on its straight reference state. */
static tp_model *small_scene(tp_mesh **m)
{
    tp_mesh_opts mo = { .R0 = 1, .L0 = 2.5, .edge = 0.3 };
    *m = tp_mesh_create(&mo);
    assert_non_null(*m);
    return make_model(*m, 0.05, 0.05);
}

/* Both solvers stop at RMS force below ftol. Two such states differ by at
 * most about f / lambda_min per vertex (the force over the softest
 * stiffness): the test asserts the RMS distance below 10 ftol / lambda_min,
 * with lambda_min the smallest eigenvalue from ARPACK. */
static void test_newton_cg_same(void **s)
{
    tp_mesh *m;
    tp_model *M = small_scene(&m);
    const int fv = top_vertex(m), n = 3 * m->nv;
    tp_hess *H = tp_hess_create(m, fv, 4);
    double *xn = malloc(sizeof(double) * n), *xc = malloc(sizeof(double) * n);
    memcpy(xn, m->x0, sizeof(double) * n);
    memcpy(xc, m->x0, sizeof(double) * n);
    const double ftol = 1e-9;
    tp_solve_opts o = { .ftol = ftol, .xtol = 1e-9, .maxiter = 50, .indefinite = TP_INDEF_SHIFT };
    tp_solve_stats sn, sc;
    assert_int_equal(tp_newton(M, H, xn, &o, &sn), TP_OK);
    assert_int_equal(sn.reason, TP_CONVERGED);
    o.maxiter = 400000;
    assert_int_equal(tp_nlcg(M, fv, xc, &o, &sc), TP_OK);
    assert_int_equal(sc.reason, TP_CONVERGED);
    assert_true(sc.frms < ftol && sn.frms < ftol);
    double d = 0;
    for (int i = 0; i < n; i++) d += (xn[i] - xc[i]) * (xn[i] - xc[i]);
    d = sqrt(d / m->nv);
    assert_int_equal(tp_model_hessian(M, xn, H), TP_OK);
    double ev[1];
    tp_eig_opts eo = { .k = 1, .sigma = -1e-6, .tol = 0, .maxiter = 1000 };
    assert_int_equal(tp_eigs_smallest(H, &eo, NULL, 0, NULL, ev, NULL), 1);
    assert_true(ev[0] > 0);
    assert_true(d < 10 * ftol / ev[0]);
    assert_close(sn.energy, sc.energy, 1e-12 * fabs(sn.energy));
    free(xn); free(xc);
    tp_hess_free(&H);
    tp_model_free(&M);
    tp_mesh_free(&m);
}

/* Linear elasticity of a long closed membrane cylinder: N_thth = p R,
 * N_zz = p R / 2 give eps_thth = p_hat (1 - nu/2), eps_zz = p_hat (1/2 - nu),
 * 5/6 and 1/6 of p_hat for the lattice's nu = 1/3. It neglects bending,
 * whose relative effect is alpha^2 / p_hat: alpha = 0.002 makes it 0.2%
 * (with alpha = 0.02 it is 20%, and the hinges of the pre-bent lattice then
 * hold the radius back by 11%). The springs' nonlinearity is O(p_hat) =
 * 0.2%; the lids' influence is excluded by measuring over the central half
 * of an L = 8 R0 tube. The lattice's Y and nu match the continuum to about
 * 1% on this mesh (test_model's modulus checks): 2% on eps_thth; eps_zz is
 * proportional to 1/2 - nu, which amplifies an error in nu sixfold: 3%. */
static void test_pressurized_strains(void **s)
{
    tp_mesh_opts mo = { .R0 = 1, .L0 = 8, .edge = 0.15 };
    tp_mesh *m = tp_mesh_create(&mo);
    const double p = 2e-3;
    tp_model *M = make_model(m, 0.002, p);
    const int n = 3 * m->nv;
    tp_hess *H = tp_hess_create(m, top_vertex(m), 4);
    double *x = malloc(sizeof(double) * n);
    memcpy(x, m->x0, sizeof(double) * n);
    tp_solve_opts o = { .ftol = 1e-12, .xtol = 1e-10, .maxiter = 50, .indefinite = TP_INDEF_SHIFT };
    tp_solve_stats st;
    assert_int_equal(tp_newton(M, H, x, &o, &st), TP_OK);
    assert_int_equal(st.reason, TP_CONVERGED);
    tp_geom_central_out gc;
    assert_int_equal(tp_geom_central(m, x, 0.5, &gc), TP_OK);
    const double p_hat = p * gc.R;
    assert_rel(gc.eps_thth, 5.0 / 6 * p_hat, 0.02);
    assert_rel(gc.eps_zz, 1.0 / 6 * p_hat, 0.03);
    free(x);
    tp_hess_free(&H);
    tp_model_free(&M);
    tp_mesh_free(&m);
}

/* The convergence measure (solve.h): the RMS over the free vertices, divided
 * by nv, with the fixed vertex's force apart as its reaction. Two vertices
 * of forces (3, 4, 0) and (0, 0, 12), the second fixed: 5 / sqrt(2) and 12. */
static void test_rms_free(void **s)
{
    const double g[6] = { 3, 4, 0, 0, 0, 12 };
    double ffix = 0;
    assert_close(tp_rms_free(g, 2, 1, &ffix), 5 / sqrt(2.0), 1e-15);
    assert_close(ffix, 12, 1e-15);
    assert_close(tp_rms_free(g, 2, 0, NULL), 12 / sqrt(2.0), 1e-15);
    assert_close(tp_rms_per_vertex(g, 2), 13 / sqrt(2.0), 1e-15);
}

/* The lift probe (newton.c): the straight tube with the hands' targets at
 * 22 degrees relaxes to a stable state (ARPACK's lowest eigenvalue > 0)
 * whose sparse part A is indefinite: there the Cholesky-only LL^T (roll
 * lift alone) fails, the lifted probe completes (here at the second: 6
 * lifts, 3 per probe), and the next probe completes with the lifts it
 * remembered, adding none. Newton from that state (rms force below 1e-10) to ftol 1e-14 must
 * take unshifted steps and converge quadratically: 1e-10 -> 1e-20 in one
 * exact step, so 3 iterations allow for the round-off floor (about 1e-15
 * here) and the stall check. Before the
 * probe, 60 iterations there were all shifted (mu 0.008 against
 * lambda_min 2.7e-4) and took the force only from 1e-10 to 7e-12. With
 * expansion on, no doubling may be taken at that state: its gains are
 * below the energy's round-off. */
/* The 22-degree scene of the next two tests: the straight tube (L 3 R0,
 * edge 0.25 R0, alpha 0.02, p 0.02) with the hands' targets at 22 deg. */
static tp_model *tilted_scene(tp_mesh **m)
{
    tp_mesh_opts mo = { .R0 = 1, .L0 = 3, .edge = 0.25 };
    *m = tp_mesh_create(&mo);
    assert_non_null(*m);
    tp_model *M = make_model(*m, 0.02, 0.02);
    tp_model_params_of(M)->theta = 22 * M_PI / 180;
    return M;
}

/* Newton's minimum of test_lbfgs's scene from the straight tube, into x. */
static void newton_minimum(tp_model *M, tp_hess *H, const tp_mesh *m, double *x)
{
    memcpy(x, m->x0, sizeof(double) * 3 * m->nv);
    tp_solve_opts o = { .ftol = 1e-10, .xtol = 1e-10, .maxiter = 500, .indefinite = TP_INDEF_SHIFT, .quiet = 1 };
    tp_solve_stats st;
    assert_int_equal(tp_newton(M, H, x, &o, &st), TP_OK);
    assert_int_equal(st.reason, TP_CONVERGED);
}

static void test_newton_lift_probe(void **s)
{
    tp_mesh *m;
    tp_model *M = tilted_scene(&m);
    const int n = 3 * m->nv, fv = top_vertex(m);
    tp_hess *H = tp_hess_create(m, fv, 4);
    double *x = malloc(sizeof(double) * n), *x1 = malloc(sizeof(double) * n);
    memcpy(x, m->x0, sizeof(double) * n);
    tp_solve_opts o = { .ftol = 1e-10, .xtol = 1e-10, .maxiter = 500, .indefinite = TP_INDEF_SHIFT, .quiet = 1 };
    tp_solve_stats st;
    assert_int_equal(tp_newton(M, H, x, &o, &st), TP_OK);
    assert_int_equal(st.reason, TP_CONVERGED);
    /* stable, with an indefinite sparse part */
    tp_hess *Hf = tp_hess_create(m, fv, 4);
    assert_int_equal(tp_model_hessian(M, x, Hf), TP_OK);
    double ev[1];
    tp_eig_opts eo = { .k = 1, .sigma = -1e-3, .tol = 0, .maxiter = 1000 };
    assert_int_equal(tp_eigs_smallest(Hf, &eo, NULL, 0, NULL, ev, NULL), 1);
    assert_true(ev[0] > 0);
    tp_hess_free(&Hf);
    Hf = tp_hess_create(m, fv, 4);
    assert_int_equal(tp_model_hessian(M, x, Hf), TP_OK);
    tp_factor_info fi;
    assert_int_equal(tp_hess_factor(Hf, 0, TP_FACTOR_LLT_ONLY, &fi), TP_OK);
    assert_int_equal(fi.posdef, 0);
    fi.posdef = 0;
    for (int k = 0; k < 2 && !fi.posdef; k++) assert_int_equal(tp_hess_factor(Hf, 0, TP_FACTOR_LLT_TRY, &fi), TP_OK);
    assert_int_equal(fi.posdef, 1);
    const long lifts = tp_counter_get("hess.lift");
    assert_int_equal(tp_hess_factor(Hf, 0, TP_FACTOR_LLT_TRY, &fi), TP_OK);
    assert_int_equal(fi.posdef, 1);
    assert_int_equal(tp_counter_get("hess.lift"), lifts);
    tp_hess_free(&Hf);
    /* unshifted, quadratic, no doubling */
    for (int e = 0; e <= 1; e++) {
        memcpy(x1, x, sizeof(double) * n);
        tp_solve_opts o2 = { .ftol = 1e-14, .xtol = 1e-30, .maxiter = 60, .indefinite = TP_INDEF_SHIFT, .quiet = 1,
                             .expand = e };
        assert_int_equal(tp_newton(M, H, x1, &o2, &st), TP_OK);
        fprintf(stderr, "from rms %.3e: expand %d, %d iterations, %d shifted, %d doublings, rms %.3e\n", o.ftol, e,
                st.iter, st.nshift, st.nexpand, st.frms);
        assert_int_equal(st.reason, TP_CONVERGED);
        assert_true(st.iter <= 3);
        assert_int_equal(st.nshift, 0);
        assert_int_equal(st.nexpand, 0);
    }
    free(x); free(x1);
    tp_hess_free(&H);
    tp_model_free(&M);
    tp_mesh_free(&m);
}

/* Expansion of shifted steps (tp_solve_opts.expand, newton.c): from a start
 * far from its minimum on negative curvature, the straight tube with the
 * hands' targets tilted to 22 degrees at once, expansion must take doubled
 * steps and reach the same equilibrium as plain Newton (force below ftol,
 * the same energy to 1e-10 relative: one basin). It no longer saves
 * factorizations here: the crawl it was measured on (331 of 336 iterations
 * shifted, 1011 factorizations; 430 with expansion) was the lift probe's
 * (test_newton_lift_probe), and with the probe plain Newton takes about 37
 * iterations and 108 factorizations, expansion about 70 and 210. What it
 * was meant to save is on a snap's flat descent (DECISIONS.md: at
 * bend_p026's kink, 500 iterations ended at rms 3.7e-9 with it and 1.9e-8
 * without, before the solvers' force left the pin's reaction out). At
 * 25 degrees the two end in different minima and at 40 the uncapped
 * doublings crumpled the mesh: starts that far are not what relaxations
 * see, and not tested. */
static void test_newton_expand(void **s)
{
    tp_mesh *m;
    tp_model *M = tilted_scene(&m);
    const int n = 3 * m->nv;
    tp_hess *H = tp_hess_create(m, top_vertex(m), 4);
    double *x0 = malloc(sizeof(double) * n), *x1 = malloc(sizeof(double) * n);
    memcpy(x0, m->x0, sizeof(double) * n);
    memcpy(x1, m->x0, sizeof(double) * n);
    tp_solve_opts o = { .ftol = 1e-10, .xtol = 1e-10, .maxiter = 500, .indefinite = TP_INDEF_SHIFT, .quiet = 1 };
    tp_solve_stats s0, s1;
    assert_int_equal(tp_newton(M, H, x0, &o, &s0), TP_OK);
    o.expand = 1;
    assert_int_equal(tp_newton(M, H, x1, &o, &s1), TP_OK);
    fprintf(stderr, "plain: %d iterations, %d shifted, %d factorizations, E %.15g; expanded: %d, %d, %d (%d doublings), E %.15g\n",
            s0.iter, s0.nshift, s0.nfactor, s0.energy, s1.iter, s1.nshift, s1.nfactor, s1.nexpand, s1.energy);
    assert_int_equal(s0.reason, TP_CONVERGED);
    assert_int_equal(s1.reason, TP_CONVERGED);
    assert_true(s0.nshift > 0);
    assert_int_equal(s0.nexpand, 0);
    assert_true(s1.nexpand > 0);
    assert_close(s1.energy, s0.energy, 1e-10 * fabs(s0.energy));
    free(x0); free(x1);
    tp_hess_free(&H);
    tp_model_free(&M);
    tp_mesh_free(&m);
}

/* y = x displaced by a smooth field of amplitude amp (R0), the fixed
 * vertex left in place. */
static void displaced(const tp_mesh *m, int fv, const double *x, double amp, double *y)
{
    for (int v = 0; v < m->nv; v++)
        for (int d = 0; d < 3; d++) {
            const double *p = m->x0 + 3 * v;
            const double u = v == fv ? 0 : amp * sin(1.3 * p[0] + 0.7 * d) * cos(0.9 * p[2] - 0.4 * p[1] + d);
            y[3 * v + d] = x[3 * v + d] + u;
        }
}

/* The stopping test's force (tp_stop_force): the free RMS of g, or with
 * opts.unroll that of g modulo the roll, g - (g.r) r with r the unit roll
 * vector of the Hessian's gauge term at x (zero at the fixed vertex). So
 * on an asymmetric state f0^2 - f1^2 = (g.r)^2 / nv exactly: the RMS
 * divides by nv, and r is orthogonal to what is left. The roll torque of
 * this displaced state is far above round-off (test_model's check of
 * tp_model_unroll saw 3.3e-5 |g|). */
static void test_stop_force(void **s)
{
    tp_mesh *m;
    tp_model *M = small_scene(&m);
    const int fv = top_vertex(m), n = 3 * m->nv;
    tp_hess *H = tp_hess_create(m, fv, 4);
    double *x = malloc(sizeof(double) * n), *g = malloc(sizeof(double) * n), *buf = malloc(sizeof(double) * n);
    displaced(m, fv, m->x0, 0.03, x);
    tp_model_gradient(M, x, g, NULL);
    assert_int_equal(tp_model_hessian(M, x, H), TP_OK);
    const double *r = NULL;
    for (int q = 0; q < tp_hess_rank(H) && !r; q++) {
        int gauge;
        const double *u = tp_hess_lowrank(H, q, NULL, &gauge);
        if (gauge) r = u;
    }
    assert_non_null(r);
    double gr = 0;
    for (int k = 0; k < n; k++)
        if (k / 3 != fv) gr += g[k] * r[k];
    tp_solve_opts o = { .ftol = 1e-9, .xtol = 1e-9, .maxiter = 50 };
    double f0, f1;
    assert_int_equal(tp_stop_force(M, &o, fv, x, g, buf, &f0), TP_OK);
    assert_true(f0 == tp_rms_free(g, m->nv, fv, NULL));
    o.unroll = 1;
    assert_int_equal(tp_stop_force(M, &o, fv, x, g, buf, &f1), TP_OK);
    fprintf(stderr, "stop force: whole %.6e, modulo the roll %.6e, roll torque %.3e\n", f0, f1, gr);
    assert_true(fabs(gr) > 1e-6 * f0 * sqrt((double)m->nv));
    assert_true(f1 < f0);
    assert_close(f0 * f0 - f1 * f1, gr * gr / m->nv, 1e-10 * f0 * f0);
    free(x); free(g); free(buf);
    tp_hess_free(&H);
    tp_model_free(&M);
    tp_mesh_free(&m);
}

/* x is a minimum: Newton from it converges within 3 iterations (x is
 * inside a minimum's quadratic basin) and ARPACK's lowest eigenvalue there
 * is positive; returns that eigenvalue. x is left where Newton ends. */
static double confirmed_minimum(tp_model *M, tp_hess *H, double *x)
{
    tp_solve_opts o = { .ftol = 1e-10, .xtol = 1e-10, .maxiter = 3, .indefinite = TP_INDEF_SHIFT, .quiet = 1 };
    tp_solve_stats st;
    assert_int_equal(tp_newton(M, H, x, &o, &st), TP_OK);
    assert_int_equal(st.reason, TP_CONVERGED);
    assert_int_equal(tp_model_hessian(M, x, H), TP_OK);
    double ev[1];
    tp_eig_opts eo = { .k = 1, .sigma = -1e-3, .tol = 0, .maxiter = 1000 };
    assert_int_equal(tp_eigs_smallest(H, &eo, NULL, 0, NULL, ev, NULL), 1);
    assert_true(ev[0] > 0);
    return ev[0];
}

/* L-BFGS on the factored Hessian (lbfgs.c).
 * From the far start of test_newton_expand (the straight tube, lids at 22
 * deg) it must converge (force below ftol) to a minimum: Newton from its
 * end confirms it in at most 3 iterations (the end is inside a minimum's
 * quadratic basin) and ARPACK's lowest eigenvalue there is positive
 * (L-BFGS itself gives no stability verdict). Which minimum a descent
 * that far reaches is not the method's to promise: the landscape has more
 * than one, and the path follows round-off (with the same code, one machine's
 * L-BFGS ended at Newton's E = -0.0908525 after 85 iterations, another's
 * at E = -0.0914831 after 168). The method's point is to factor once per
 * TP_LBFGS_REFRESH iterations instead of once or more per step: at most
 * one per TP_LBFGS_REFRESH iterations plus, per refactorization, the shift
 * ladder's rungs (each at most 10 here: a shift from 1e-8 of the diagonal
 * to 100 times it), and fewer than half of plain Newton's (about 100 here;
 * measured 21 and 29 before long steps were refused, 15 since).
 * Then off Newton's minimum (below), and back to a minimum from 0.02 R0
 * off it: energy to 1e-10 relative, every coordinate to 1e-6 R0 (its
 * lowest eigenvalue is about 2.5e-4, so a force below ftol = 1e-10 leaves
 * the state within about 4e-7 of it). */
static void test_lbfgs(void **s)
{
    tp_mesh *m;
    tp_model *M = tilted_scene(&m);
    const int n = 3 * m->nv, fv = top_vertex(m);
    tp_hess *H = tp_hess_create(m, fv, 4);
    double *x0 = malloc(sizeof(double) * n), *x1 = malloc(sizeof(double) * n);
    double *y1 = malloc(sizeof(double) * n);
    memcpy(x0, m->x0, sizeof(double) * n);
    memcpy(x1, m->x0, sizeof(double) * n);
    tp_solve_opts o = { .ftol = 1e-10, .xtol = 1e-10, .maxiter = 500, .indefinite = TP_INDEF_SHIFT, .quiet = 1 };
    tp_solve_stats s0, s1;
    assert_int_equal(tp_newton(M, H, x0, &o, &s0), TP_OK);
    o.maxiter = 2000;
    assert_int_equal(tp_lbfgs(M, H, x1, &o, &s1), TP_OK);
    const int refresh = s1.iter / TP_LBFGS_REFRESH + 1;
    fprintf(stderr, "far start: newton %d iterations, %d factorizations, E %.15g; lbfgs %d iterations, %d "
                    "factorizations (%d shifted), %d doublings, %ld gradients, E %.15g\n",
            s0.iter, s0.nfactor, s0.energy, s1.iter, s1.nfactor, s1.nshift, s1.nexpand, s1.ngrad, s1.energy);
    assert_int_equal(s0.reason, TP_CONVERGED);
    assert_int_equal(s1.reason, TP_CONVERGED);
    assert_true(s1.frms < o.ftol);
    assert_true(2 * s1.nfactor < s0.nfactor);
    assert_true(s1.nfactor <= refresh + 10 * s1.nshift);
    (void)confirmed_minimum(M, H, x1);

    /* Off Newton's end of the far descent by a smooth field of 0.02 R0: out
     * of that shallow minimum's basin (ARPACK's lowest eigenvalue there
     * 2.7e-4; even 0.002 R0 off it L-BFGS goes downhill), to the one 6.3e-4
     * lower. L-BFGS's pairs once made a step of 5.6e4 R0 on the way, which
     * the line search took (the pressure's work is unbounded below once the
     * mesh blows up) before the shift ladder gave up; long steps are now
     * the factor's alone (lbfgs.c). The descent must end at a minimum,
     * confirmed as above. */
    displaced(m, fv, x0, 0.02, x1);
    assert_int_equal(tp_lbfgs(M, H, x1, &o, &s1), TP_OK);
    fprintf(stderr, "off Newton's end: lbfgs %d iterations, %d factorizations, E %.15g, %ld long steps refused\n",
            s1.iter, s1.nfactor, s1.energy, tp_counter_get("lbfgs.long_step_reset"));
    assert_int_equal(s1.reason, TP_CONVERGED);
    const double ev0 = confirmed_minimum(M, H, x1);

    /* Near start: that minimum displaced by the field again. */
    const double Emin = tp_model_energy(M, x1, NULL);
    displaced(m, fv, x1, 0.02, y1);
    assert_int_equal(tp_lbfgs(M, H, y1, &o, &s1), TP_OK);
    double dmax = 0;
    for (int i = 0; i < n; i++) dmax = fmax(dmax, fabs(y1[i] - x1[i]));
    fprintf(stderr, "near start: lbfgs %d iterations, %d factorizations, E %.15g against %.15g, max distance %.3g "
                    "(lowest eigenvalue %.3g)\n", s1.iter, s1.nfactor, s1.energy, Emin, dmax, ev0);
    assert_int_equal(s1.reason, TP_CONVERGED);
    assert_close(s1.energy, Emin, 1e-10 * fabs(Emin));
    assert_true(dmax < 1e-6);
    free(x0); free(x1); free(y1);
    tp_hess_free(&H);
    tp_model_free(&M);
    tp_mesh_free(&m);
}

/* A state between two minima of test_lbfgs's scene: Newton's from the
 * straight tube, and the one below it that L-BFGS reaches from 0.02 R0 off
 * it. On the segment between them, the first point (t = 0.15, 0.85, 0.1,
 * ...) where H + shift0 I has from 1 to TP_LBFGS_FLIP negative eigenvalues
 * (by the exact inertia; the test fails if there is none). Returns that
 * count; x is the point. */
static int indefinite_start(tp_model *M, tp_hess *H, const tp_mesh *m, int fv, tp_solve_opts *o, double *x)
{
    const int n = 3 * m->nv;
    double *x0 = malloc(sizeof(double) * n), *x1 = malloc(sizeof(double) * n);
    newton_minimum(M, H, m, x0);
    tp_solve_stats st;
    displaced(m, fv, x0, 0.02, x1);
    o->maxiter = 2000;
    assert_int_equal(tp_lbfgs(M, H, x1, o, &st), TP_OK);
    assert_int_equal(st.reason, TP_CONVERGED);
    const double ts[] = { 0.15, 0.85, 0.1, 0.9, 0.05, 0.95 };
    int neg = 0;
    double tt = NAN;
    for (size_t k = 0; k < sizeof ts / sizeof ts[0] && !(neg >= 1 && neg <= TP_LBFGS_FLIP); k++) {
        tt = ts[k];
        for (int i = 0; i < n; i++) x[i] = (1 - tt) * x0[i] + tt * x1[i];
        assert_int_equal(tp_model_hessian(M, x, H), TP_OK);
        tp_factor_info fi;
        assert_int_equal(tp_hess_factor(H, o->shift0, TP_FACTOR_LLT, &fi), TP_OK);
        neg = fi.neg;
        fprintf(stderr, "t %.2f: %d negative eigenvalues\n", tt, neg);
    }
    assert_true(neg >= 1 && neg <= TP_LBFGS_FLIP);
    free(x0); free(x1);
    return neg;
}

/* L-BFGS with the flip (opts.flip, flip.c) from indefinite_start's state:
 * the flip alone must make every indefinite refresh definite (no shift
 * ladder, no "flip.short"), and the descent end at a minimum
 * (confirmed_minimum). */
static void test_lbfgs_flip(void **s)
{
    tp_mesh *m;
    tp_model *M = tilted_scene(&m);
    const int n = 3 * m->nv, fv = top_vertex(m);
    tp_hess *H = tp_hess_create(m, fv, 4 + TP_LBFGS_FLIP);
    double *x = malloc(sizeof(double) * n);
    tp_solve_opts o = { .ftol = 1e-10, .xtol = 1e-10, .indefinite = TP_INDEF_SHIFT, .quiet = 1, .shift0 = 1e-8 };
    const int neg = indefinite_start(M, H, m, fv, &o, x);
    tp_solve_stats st;
    o.flip = 1;
    const long calls0 = tp_counter_get("flip.calls"), short0 = tp_counter_get("flip.short");
    const long modes0 = tp_counter_get("flip.modes");
    assert_int_equal(tp_lbfgs(M, H, x, &o, &st), TP_OK);
    const long calls = tp_counter_get("flip.calls") - calls0, modes = tp_counter_get("flip.modes") - modes0;
    fprintf(stderr, "from %d negative, flipped: lbfgs %d iterations, %d factorizations, %d shifted, "
                    "%ld flips of %ld modes, E %.15g\n", neg, st.iter, st.nfactor, st.nshift, calls, modes,
            st.energy);
    assert_int_equal(st.reason, TP_CONVERGED);
    assert_true(calls >= 1);
    assert_true(modes >= neg);
    assert_int_equal(tp_counter_get("flip.short"), short0);
    assert_int_equal(st.nshift, 0);
    (void)confirmed_minimum(M, H, x);
    free(x);
    tp_hess_free(&H);
    tp_model_free(&M);
    tp_mesh_free(&m);
}

/* L-BFGS with the shift (the default) from indefinite_start's state: the
 * first refreshes are shifted, and a shifted P's shift is kept (lbfgs.c,
 * refactor): a kept refresh is one LL^T, at the last shift. The descent
 * must still end at a minimum (confirmed_minimum), the shift must have
 * been kept at least once (else this scene does not test the rule), and
 * the factorizations must be what the rule allows: one per kept refresh,
 * and for every other refresh the floor's LL^T and the ladder's rungs (at
 * most 10 here, as in test_lbfgs), so at most R + 10 (R - K) for R
 * refreshes of which K kept. */
static void test_lbfgs_kept_shift(void **s)
{
    tp_mesh *m;
    tp_model *M = tilted_scene(&m);
    const int n = 3 * m->nv, fv = top_vertex(m);
    tp_hess *H = tp_hess_create(m, fv, 4);
    double *x = malloc(sizeof(double) * n);
    tp_solve_opts o = { .ftol = 1e-10, .xtol = 1e-10, .indefinite = TP_INDEF_SHIFT, .quiet = 1, .shift0 = 1e-8 };
    const int neg = indefinite_start(M, H, m, fv, &o, x);
    tp_solve_stats st;
    const long kept0 = tp_counter_get("lbfgs.shift_kept"), ref0 = tp_counter_get("lbfgs.factor");
    assert_int_equal(tp_lbfgs(M, H, x, &o, &st), TP_OK);
    const long kept = tp_counter_get("lbfgs.shift_kept") - kept0, R = tp_counter_get("lbfgs.factor") - ref0;
    fprintf(stderr, "from %d negative, shifted: lbfgs %d iterations, %d factorizations, %ld refreshes, %d shifted, "
                    "%ld kept, E %.15g\n", neg, st.iter, st.nfactor, R, st.nshift, kept, st.energy);
    assert_int_equal(st.reason, TP_CONVERGED);
    assert_true(kept >= 1);
    assert_true(st.nfactor <= R + 10 * (R - kept));
    (void)confirmed_minimum(M, H, x);
    free(x);
    tp_hess_free(&H);
    tp_model_free(&M);
    tp_mesh_free(&m);
}

/* (M x)_v = (x, y, 2 zc - z) of vertex mir[v], zc the fixed vertex's z
 * (mirror.c). */
static void mirror_state(const tp_mesh *m, const int *mir, int fv, const double *x, double *y)
{
    const double zc = x[3 * fv + 2];
    for (int v = 0; v < m->nv; v++) {
        const double *a = x + 3 * mir[v];
        y[3 * v] = a[0];
        y[3 * v + 1] = a[1];
        y[3 * v + 2] = 2 * zc - a[2];
    }
}

/* M u of a displacement u: (u_x, u_y, -u_z) of the mirror vertex */
static void mirror_disp(const tp_mesh *m, const int *mir, const double *u, double *y)
{
    for (int v = 0; v < m->nv; v++) {
        const double *a = u + 3 * mir[v];
        y[3 * v] = a[0];
        y[3 * v + 1] = a[1];
        y[3 * v + 2] = -a[2];
    }
}

static double max_diff(const double *a, const double *b, int n)
{
    double d = 0;
    for (int i = 0; i < n; i++) d = fmax(d, fabs(a[i] - b[i]));
    return d;
}

/* tp_mirror_resolve's product with H */
static void hess_apply(void *ctx, const double *p, double *hp) { tp_hess_matvec(ctx, p, hp); }

/* The premise of the switch's one sign (bend_switch.c, mirror.c) on test_lbfgs's
 * scene (lids and hands turned alike, the fixed vertex on the middle
 * plane):
 *  - the energy is mirror invariant: E(M x) = E(x) and g(M x) = M g(x) at
 *    an asymmetric x, to round-off (1e-12 of E, 1e-10 of |g|);
 *  - from the symmetric part xs of an asymmetric state and the
 *    antisymmetric part phi of a mixed mode, the two signs xs +- a phi are
 *    exact images (to 1e-14 R0, round-off), and L-BFGS relaxes them to
 *    images of each other: energies to 1e-12 relative, positions to 1e-6
 *    R0 (force below 1e-10 against a lowest eigenvalue of about 2.5e-4,
 *    test_lbfgs). The start is Newton's (symmetric) minimum moved by 0.01
 *    R0 of asymmetry, the perturbation 0.02 R0 RMS, from which L-BFGS
 *    leaves that shallow minimum for the lower one (test_lbfgs). That one
 *    is symmetric too: both signs end on it (1.8e-7 R0 apart, after 176
 *    and 108 iterations, 136 and 131 before the kept shift: the paths are
 *    images only to round-off), so here
 *    the last check asks that the two signs reach the same minimum, not
 *    two distinct images. */
static void test_mirror_relaxations(void **s)
{
    tp_mesh *m;
    tp_model *M = tilted_scene(&m);
    const int n = 3 * m->nv, fv = top_vertex(m);
    int *mir = tp_mesh_mirror_map(m);
    assert_non_null(mir);
    assert_int_equal(mir[fv], fv);
    tp_hess *H = tp_hess_create(m, fv, 4);
    double *x = malloc(sizeof(double) * n), *y = malloc(sizeof(double) * n), *g = malloc(sizeof(double) * n);
    double *gy = malloc(sizeof(double) * n), *phi = malloc(sizeof(double) * n);
    double *xp = malloc(sizeof(double) * n), *xm = malloc(sizeof(double) * n);
    newton_minimum(M, H, m, x);
    tp_solve_opts o = { .ftol = 1e-10, .xtol = 1e-10, .maxiter = 2000, .indefinite = TP_INDEF_SHIFT, .quiet = 1 };
    fprintf(stderr, "mirror: Newton's minimum %.3g edges from symmetric\n", tp_mirror_defect(m, mir, x, fv));
    /* an asymmetric state: odd and even fields in z, zero on the middle plane */
    for (int v = 0; v < m->nv; v++) {
        const double d = (m->x0[3 * v + 2] - 0.5 * m->L0) / m->L0, c = m->x0[3 * v], b = m->x0[3 * v + 1];
        phi[3 * v] = d * c * b + 0.1 * d * d;
        phi[3 * v + 1] = d * d * d + 0.3 * d * c;
        phi[3 * v + 2] = b * d * d + 0.2 * c * d;
    }
    const double pr = tp_rms_per_vertex(phi, m->nv);
    for (int i = 0; i < n; i++) x[i] += 0.01 * phi[i] / pr;
    const double E = tp_model_gradient(M, x, g, NULL);
    mirror_state(m, mir, fv, x, y);
    const double Ey = tp_model_gradient(M, y, gy, NULL);
    mirror_disp(m, mir, g, xp); /* M g(x) */
    double gn = 0;
    for (int i = 0; i < n; i++) gn = fmax(gn, fabs(g[i]));
    const double gd = max_diff(gy, xp, n);
    fprintf(stderr, "mirror: defect %.3g edges, E %.15g against %.15g, |g(Mx) - M g(x)| %.3g of %.3g\n",
            tp_mirror_defect(m, mir, x, fv), E, Ey, gd, gn);
    assert_true(tp_mirror_defect(m, mir, x, fv) > 1e-3);
    assert_close(Ey, E, 1e-12 * fabs(E));
    assert_true(gd < 1e-10 * gn);
    /* the two signs from the symmetric parts */
    tp_mirror_symmetrize(m, mir, x, fv);
    /* There H commutes with M (tp_mirror_resolve's premise): H M phi = M H
     * phi to round-off of H phi; and the resolution of the mixed phi gives
     * the Rayleigh quotients of its parts (phi +- M phi) / 2, keeping the
     * lower, of parity -+1. */
    assert_int_equal(tp_model_hessian(M, x, H), TP_OK);
    double *mu = malloc(sizeof(double) * n), *hu = malloc(sizeof(double) * n), *hm = malloc(sizeof(double) * n);
    mirror_disp(m, mir, phi, mu);
    tp_hess_matvec(H, mu, hm);
    tp_hess_matvec(H, phi, hu);
    mirror_disp(m, mir, hu, y);
    double hn = 0;
    for (int i = 0; i < n; i++) hn = fmax(hn, fabs(hu[i]));
    fprintf(stderr, "mirror: |H M phi - M H phi| %.3g of |H phi| %.3g\n", max_diff(hm, y, n), hn);
    assert_true(max_diff(hm, y, n) < 1e-12 * hn);
    double qd[2];
    for (int k = 0; k < 2; k++) {
        const double sg = k ? -1 : 1;
        for (int i = 0; i < n; i++) xp[i] = 0.5 * (phi[i] + sg * mu[i]);
        tp_hess_matvec(H, xp, hu);
        double pp = 0, php = 0;
        for (int i = 0; i < n; i++) { pp += xp[i] * xp[i]; php += xp[i] * hu[i]; }
        qd[k] = php / pp;
    }
    memcpy(xm, phi, sizeof(double) * n);
    double q[2];
    int par;
    assert_int_equal(tp_mirror_resolve(m, mir, xm, hess_apply, H, q, &par), TP_OK);
    fprintf(stderr, "mirror: Rayleigh quotients %.6g (symmetric part), %.6g (antisymmetric): parity %+d kept\n", q[0],
            q[1], par);
    for (int k = 0; k < 2; k++) assert_close(q[k], qd[k], 1e-10 * fabs(qd[k]));
    assert_int_equal(par, q[1] < q[0] ? -1 : 1);
    assert_close(tp_mirror_parity(m, mir, xm), par, 1e-12);
    free(mu); free(hu); free(hm);
    tp_mirror_antisymmetrize(m, mir, phi);
    const double ar = 0.02 / tp_rms_per_vertex(phi, m->nv);
    for (int i = 0; i < n; i++) { xp[i] = x[i] + ar * phi[i]; xm[i] = x[i] - ar * phi[i]; }
    mirror_state(m, mir, fv, xp, y);
    assert_true(max_diff(y, xm, n) < 1e-14); /* a few ulps of z <= L0 = 3 */
    tp_solve_stats sp, sm;
    assert_int_equal(tp_lbfgs(M, H, xp, &o, &sp), TP_OK);
    assert_int_equal(tp_lbfgs(M, H, xm, &o, &sm), TP_OK);
    mirror_state(m, mir, fv, xp, y);
    const double dimg = max_diff(y, xm, n);
    fprintf(stderr, "mirror: + %d iterations, E %.15g; - %d iterations, E %.15g; |M x+ - x-| %.3g, |x+ - x-| %.3g\n",
            sp.iter, sp.energy, sm.iter, sm.energy, dimg, max_diff(xp, xm, n));
    assert_int_equal(sp.reason, TP_CONVERGED);
    assert_int_equal(sm.reason, TP_CONVERGED);
    assert_close(sm.energy, sp.energy, 1e-12 * fabs(sp.energy));
    assert_true(dimg < 1e-6);
    free(x); free(y); free(g); free(gy); free(phi); free(xp); free(xm); free(mir);
    tp_hess_free(&H);
    tp_model_free(&M);
    tp_mesh_free(&m);
}

/* The escape step (escape.c) on energies along the mode known in closed
 * form, E(t) = g t + lambda t^2 / 2 + b t^4 (+ c |t|^3):
 *  - bend_p026's pitchfork (lambda -9.4e-9, b 3.7e-2, amp 0.8, g 1e-14):
 *    quartic, |t| = sqrt(-lambda / (4 b)) and the depth lambda^2 / (16 b)
 *    to 1e-9 (b is measured from exact even parts: round-off only), on the
 *    side g lowers (t < 0);
 *  - lambda -1, b 1, amp 0.1: descent, doubled twice to 0.4 (0.8 would
 *    rise: -0.32 + 0.41), the minimum being at 0.5;
 *  - a cubic well (c 1, lambda -1e-9): no regime within the halvings, the
 *    fixed step amp. */
typedef struct { double g, lambda, b, c; } mode_energy;

static double mode_E(void *ctx, double t)
{
    const mode_energy *q = ctx;
    return q->g * t + 0.5 * q->lambda * t * t + q->c * fabs(t) * t * t + q->b * t * t * t * t;
}

static void test_escape_step(void **s)
{
    tp_escape how;
    mode_energy q = { 1e-14, -9.4e-9, 3.7e-2, 0 };
    double t = tp_escape_step_1d(mode_E, &q, q.lambda, 0.8, &how);
    assert_int_equal(how.regime, TP_ESCAPE_QUARTIC);
    assert_true(t < 0);
    assert_rel(fabs(t), sqrt(-q.lambda / (4 * q.b)), 1e-9);
    assert_rel(how.drop, q.lambda * q.lambda / (16 * q.b), 1e-9);

    q = (mode_energy){ 0, -1, 1, 0 };
    t = tp_escape_step_1d(mode_E, &q, q.lambda, 0.1, &how);
    assert_int_equal(how.regime, TP_ESCAPE_DESCENT);
    assert_int_equal(how.doublings, 2);
    assert_rel(fabs(t), 0.4, 1e-15);
    assert_rel(how.drop, -mode_E(&q, t), 1e-15);

    q = (mode_energy){ 0, -1e-9, 0, 1 };
    t = tp_escape_step_1d(mode_E, &q, q.lambda, 0.8, &how);
    assert_int_equal(how.regime, TP_ESCAPE_FIXED);
    assert_rel(fabs(t), 0.8, 1e-15);
}

/* The short tube (L = 3 R0, edge 0.3 R0) the pressure-scene tests run, without
 * eigenvalues. */
static void short_tube(tp_case *c, double alpha, double p_hat, int steps)
{
    tp_case_defaults(c);
    c->L_over_R0 = 3;
    c->edge = 0.3;
    c->alpha = alpha;
    c->p_hat = p_hat;
    c->p_steps = steps;
    c->eigen_on = 0;
}

/* The pressure scene end to end: the energy recomputed by
 * tools/energy_from_files.py from reference.vtu, state_final.vtu and
 * summary.json equals the run's own final E_total (both sum the same terms
 * in double precision; 1e-10 relative). */
static void test_energy_from_files(void **s)
{
    tp_case c;
    short_tube(&c, 0.03, 0.05, 2);
    assert_int_equal(tu_run_case(&c, "build/test-runs/pressure", "pressure"), 0);
    FILE *f = popen("/usr/bin/python3 tools/energy_from_files.py build/test-runs/pressure/reference.vtu "
                    "build/test-runs/pressure/state_final.vtu build/test-runs/pressure/summary.json", "r");
    assert_non_null(f);
    char buf[4096];
    size_t k = fread(buf, 1, sizeof buf - 1, f);
    buf[k] = 0;
    assert_int_equal(pclose(f), 0);
    const char *t = strstr(buf, "\"total\"");
    assert_non_null(t);
    double Epy = strtod(strchr(t, ':') + 1, NULL);
    FILE *csv = fopen("build/test-runs/pressure/pressure.csv", "r");
    assert_non_null(csv);
    char line[8192], last[8192] = "", head[8192];
    assert_non_null(fgets(head, sizeof head, csv));
    while (fgets(line, sizeof line, csv)) strcpy(last, line);
    fclose(csv);
    int col = 0, want = -1;
    for (char *h = strtok(head, ",\n"); h; h = strtok(NULL, ",\n"), col++) if (!strcmp(h, "E_total")) want = col;
    assert_true(want >= 0);
    char *v = strtok(last, ",");
    for (int j = 0; j < want; j++) v = strtok(NULL, ",");
    assert_close(Epy, strtod(v, NULL), 1e-10 * fabs(Epy));
}

/* The pressure ramp by arclength continuation in p (the code that follows
 * theta when bending) and by Newton at equal steps end at the same
 * equilibrium: both converge to rms force 1e-9 at the same p, and the
 * straight tube's equilibrium is unique and well conditioned there
 * (test_newton_cg_same bounds the distance by ftol / lambda_min): the radii
 * agree to 1e-9 relative. */
static double ramp_R(int method, const char *dir)
{
    tp_case c;
    short_tube(&c, 0.03, 0.05, 3);
    c.p_method = method;
    c.write_states = 0;
    assert_int_equal(tu_run_case(&c, dir, "ramp"), 0);
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "/usr/bin/python3 -c \"import json; print(repr(json.load(open('%s/summary.json'))"
             "['pressure_ramp']['R']))\"", dir);
    FILE *f = popen(cmd, "r");
    assert_non_null(f);
    double R = 0;
    assert_int_equal(fscanf(f, "%lf", &R), 1);
    assert_int_equal(pclose(f), 0);
    return R;
}

/* The natural ramp's predictor (pressurize.c): linear theory for the first
 * step, then extrapolation from the ramp's own states. Without it a step
 * starts under-stretched for its pressure; on this thin tube (alpha 0.003,
 * p_hat 0.026 in 4 steps, the production cases' ramp) every step took 4
 * iterations, the first a step of 6.5e-3 R0 (RMS per vertex; binary of
 * 225f9dc), and on the finer meshes of the cases the first was shifted.
 * From the extrapolated states (steps 2-4) the first step is 1.5e-4 R0 and
 * less, inside Newton's quadratic basin: 1e-4 -> 1e-7 -> round-off, so the
 * force passes ftol at the second iteration and the size check (newton.c)
 * asks at most one more. Step 1 starts from the linear closed-end response,
 * which the short tube's lids hold back (its first step is still 2.3e-3 R0,
 * 4 iterations allowed). The equal-step ramp ends where the arclength ramp
 * does (test_ramp_arclength). */
static void test_ramp_predictor(void **s)
{
    tp_case c;
    short_tube(&c, 0.003, 0.026, 4);
    c.write_states = 0;
    tp_counters_reset(); /* the tests before shifted */
    assert_int_equal(tu_run_case(&c, "build/test-runs/ramp-predicted", "ramp"), 0);
    assert_int_equal(tp_counter_get("newton.shifted"), 0);
    assert_int_equal(tp_counter_get("pressurize.predicted"), 4);
    table t = read_csv("build/test-runs/ramp-predicted/pressure.csv");
    assert_int_equal(t.nrow, 4);
    for (int i = 0; i < t.nrow; i++) {
        print_message("step %d: %g iterations\n", i + 1, at(&t, i, "iterations"));
        assert_true(at(&t, i, "iterations") <= (i == 0 ? 4 : 3));
    }
    free_table(&t);
}

static void test_ramp_arclength(void **s)
{
    double Rs = ramp_R(TP_PMETHOD_STEPS, "build/test-runs/ramp-steps");
    double Ra = ramp_R(TP_PMETHOD_ARCLENGTH, "build/test-runs/ramp-arclength");
    assert_true(Rs > 1.01);
    assert_rel(Ra, Rs, 1e-9);
}

int main(void)
{
    const struct CMUnitTest t[] = {
        cmocka_unit_test(test_newton_cg_same),
        cmocka_unit_test(test_pressurized_strains),
        cmocka_unit_test(test_rms_free),
        cmocka_unit_test(test_stop_force),
        cmocka_unit_test(test_newton_lift_probe),
        cmocka_unit_test(test_newton_expand),
        cmocka_unit_test(test_lbfgs),
        cmocka_unit_test(test_lbfgs_flip),
        cmocka_unit_test(test_lbfgs_kept_shift),
        cmocka_unit_test(test_mirror_relaxations),
        cmocka_unit_test(test_escape_step),
        cmocka_unit_test(test_energy_from_files),
        cmocka_unit_test(test_ramp_predictor),
        cmocka_unit_test(test_ramp_arclength),
    };
    return cmocka_run_group_tests(t, NULL, NULL);
}
