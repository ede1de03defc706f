/* tube_ops.c - the tube as a continuation problem (cont.h): lambda is the
 * lid target angle theta, x the vertex positions; the fixed vertex of the
 * Hessian (linalg.h) is the constrained coordinate (its gradient entries are
 * zeroed, so the corrector never moves it), and the gradient and its
 * derivative in lambda are taken modulo the roll (gauge.c: the lattice's
 * roll torque of asymmetric states is not a force Newton can balance).
 *
 * Factorization: of H + s I with the floor shift s (run.h, TP_SHIFT_FLOOR):
 * a supernodal LL^T of the sparse part lifted by a few one-vertex terms
 * (factor.c), which factors an indefinite nonsingular H and gives its exact
 * inertia at Cholesky's price, whether or not the caller asks for the
 * inertia (the chord corrector and the switch's reference do not; describe,
 * event location and switching do: counted apart). Where the lifts do not
 * make the sparse part definite (an unstable branch), linalg falls back by
 * itself to MUMPS's pivoted LDL^T ("hess.ldlt_fallback"), inertia included.
 * Eigenpairs: ARPACK
 * shift-invert at sigma slightly below zero (minus the floor shift), so the
 * eigenvalues nearest zero, negative ones included, converge first; where
 * that factorization is definite it stands for the point's (op_factored); no deflation is needed because the translations are removed by the
 * fixed vertex and the axial rotation at theta = 0 by the gauge term of the
 * model.
 */
#include "run/tube_ops.h"
#include "run/checkpoint.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* Sets the load parameter lambda on the model. */
static void set_load(tube_ctx *t, double lam)
{
    tp_model_params *p = tp_model_params_of(t->r->model);
    if (t->param == TP_PARAM_P) p->p = lam;
    else p->theta = lam;
}

static void zero_fixed(tube_ctx *t, double *g)
{
    int f = tp_hess_fixed_vertex(t->r->H);
    g[3 * f] = g[3 * f + 1] = g[3 * f + 2] = 0;
}

static double op_energy(void *ctx, const double *x, double lam)
{
    tube_ctx *t = ctx;
    set_load(t, lam);
    return tp_model_energy(t->r->model, x, NULL);
}
static int op_grad(void *ctx, const double *x, double lam, double *g)
{
    tube_ctx *t = ctx;
    set_load(t, lam);
    (void)tp_model_gradient(t->r->model, x, g, NULL);
    zero_fixed(t, g);
    return tp_model_unroll(t->r->model, x, tp_hess_fixed_vertex(t->r->H), g);
}
static int op_gl(void *ctx, const double *x, double lam, double *dg)
{
    tube_ctx *t = ctx;
    set_load(t, lam);
    if (t->param == TP_PARAM_P) tp_model_dgrad_dp(t->r->model, x, dg);
    else tp_model_dgrad_dtheta(t->r->model, x, dg);
    zero_fixed(t, dg);
    return tp_model_unroll(t->r->model, x, tp_hess_fixed_vertex(t->r->H), dg);
}
static double op_El(void *ctx, const double *x, double lam)
{
    tube_ctx *t = ctx;
    set_load(t, lam);
    if (t->param == TP_PARAM_P) return -tp_mesh_volume(t->r->mesh, x); /* dE/dp = -V */
    return tp_model_dE_dtheta(t->r->model, x);
}
static int op_factor(void *ctx, const double *x, double lam, int want_inertia, tp_factor_info *fi)
{
    tube_ctx *t = ctx;
    set_load(t, lam);
    const double s = TP_SHIFT_FLOOR * t->r->u.ks;
    int rc = tp_model_hessian(t->r->model, x, t->r->H);
    if (!rc) rc = tp_hess_factor(t->r->H, s, TP_FACTOR_LLT, fi);
    tp_count(want_inertia ? "tube.factor_inertia" : "tube.factor_solve", 1);
    if (!rc && fi->posdef) fi->neg = 0;
    return rc;
}
static int op_solve(void *ctx, const double *b, double *y)
{
    tube_ctx *t = ctx;
    return tp_hess_solve(t->r->H, b, y);
}
static int op_eigs(void *ctx, const double *x, double lam, int k, const double *warm, double *ev, double *vec)
{
    tube_ctx *t = ctx;
    set_load(t, lam);
    int rc = tp_model_hessian(t->r->model, x, t->r->H);
    if (rc) return -rc;
    tp_eig_opts eo = { .k = k, .sigma = -TP_SHIFT_FLOOR * t->r->u.ks, .tol = t->r->cs.eig_tol, .maxiter = 3000,
                       .ncv = 0 };
    return tp_eigs_smallest(t->r->H, &eo, NULL, 0, warm, ev, vec);
}
/* The eigen-solve's shift is the floor shift op_factor uses: where its
 * first factorization, H + s I with the roll lift, is definite, it is what
 * op_factor makes (but for coordinate lifts an earlier factorization left,
 * which change only round-off), and the point's own factorization is saved. */
static int op_factored(void *ctx, tp_factor_info *fi)
{
    tube_ctx *t = ctx;
    if (!tp_hess_definite_at(t->r->H, TP_SHIFT_FLOOR * t->r->u.ks)) return 0;
    *fi = (tp_factor_info){ .posdef = 1, .neg = 0, .nnzL = 0, .minor = tp_hess_n(t->r->H) };
    tp_count("tube.factor_reused", 1);
    return 1;
}

/* The natural-parameter fallback of the continuation (cont.h): Newton with
 * the energy line search at fixed lambda, stopping where H is not positive
 * definite (the point would not be on the stable branch). */
static int op_minimize(void *ctx, double *x, double lam, int *iters, double *res, int *ok)
{
    tube_ctx *t = ctx;
    tp_run *r = t->r;
    set_load(t, lam);
    tp_solve_opts o = { .ftol = r->cs.ftol, .xtol = r->cs.xtol, .maxiter = r->cs.maxiter,
                        .indefinite = TP_INDEF_STOP, .shift0 = TP_SHIFT_FLOOR * r->u.ks, .quiet = 1 };
    tp_solve_stats st;
    int rc = tp_newton(r->model, r->H, x, &o, &st);
    *iters = st.iter;
    *res = st.frms;
    *ok = !rc && st.reason == TP_CONVERGED;
    tp_log(2, "  continuation: natural-parameter step at lambda %.10g: %d Newton iterations, rms force %.3e (%s)\n",
           lam, st.iter, st.frms, tp_reason_name(st.reason));
    return rc;
}

/* The bordered system solved whole (bordered.c), with H unshifted: the
 * continuation's fallback where H is singular or nearly so (near a fold the
 * floor shift is not small beside H's smallest eigenvalue, cont.h), where
 * the bordered matrix is still regular. Reassembles H at (x, lam); the last
 * factorization stays as it was. */
static int op_bsolve(void *ctx, const double *x, double lam, const double *col, const double *row, double d,
                     const double *rhs, double rhs_l, double *y, double *yl)
{
    tube_ctx *t = ctx;
    set_load(t, lam);
    int rc = tp_model_hessian(t->r->model, x, t->r->H);
    if (!rc) rc = tp_hess_bordered_solve(t->r->H, 0.0, col, row, d, rhs, rhs_l, y, yl);
    return rc;
}

tp_cont_ops tp_tube_ops(tube_ctx *t)
{
    tp_cont_ops o = { .n = 3 * t->r->mesh->nv, .nnode = t->r->mesh->nv, .ctx = t, .energy = op_energy,
                      .gradient = op_grad, .dgrad_dlam = op_gl, .dE_dlam = op_El, .factor = op_factor,
                      .solve = op_solve, .eigs = t->r->cs.eigen_on ? op_eigs : NULL,
                      .factored = t->r->cs.eigen_on ? op_factored : NULL, .bsolve = op_bsolve,
                      .minimize = op_minimize };
    return o;
}

/* A relaxation's progress on a terminal (issue 5: a long run shows its
 * progress): at 113k vertices one L-BFGS descent runs for 30 - 50 minutes,
 * during which the bending progress line would stand still. One line,
 * rewritten in place at the first iteration and then at most once a
 * second, cleared when the solver returns (before its log line); nothing
 * when stderr is not a terminal or with --verbose (whose iteration lines
 * say more) or --quiet. */
typedef struct relax_line {
    const char *solver;
    double t0, last;
    int shown;
} relax_line;

static void relax_progress(void *ctx, int iter, double energy, double frms)
{
    relax_line *l = ctx;
    const double now = tp_wtime();
    if (iter > 1 && now - l->last < 1.0) return;
    l->last = now;
    l->shown = 1;
    fprintf(stderr, "\r  relax: %s iteration %d  rms force %.3e  energy %.12g  %.0f s   ", l->solver, iter, frms,
            energy, now - l->t0);
}

/* One descent of the relaxation, tp_lbfgs or tp_newton (the same
 * signature), timed under `timer`, with its progress line. */
typedef int (*descent_fn)(tp_model *M, tp_hess *H, double *x, const tp_solve_opts *o, tp_solve_stats *st);
static int descend(tp_run *r, descent_fn f, const char *solver, const char *timer, double *x, tp_solve_opts o,
                   tp_solve_stats *st)
{
    relax_line l = { .solver = solver, .t0 = tp_wtime() };
    if (tp_log_level == 1 && isatty(STDERR_FILENO)) {
        o.progress = relax_progress;
        o.progress_ctx = &l;
    }
    int rc = f(r->model, r->H, x, &o, st);
    tp_time_add(timer, tp_wtime() - l.t0);
    if (l.shown) fprintf(stderr, "\r%100s\r", "");
    return rc;
}

/* A stop signal (SIGINT, SIGTERM) during a relaxation: it can run for an
 * hour on a fine mesh, so it stops at its next iteration and the error
 * travels up to the bending loop, which stops the run there (bend.c). */
static int interrupted(const char *solver, int iter)
{
    tp_error_set(TP_ERR_INTERRUPTED, "relaxation interrupted by signal %d after %d %s iterations", (int)tp_stop_signal,
                 iter, solver);
    return TP_ERR_INTERRUPTED;
}

int tp_tube_relax(void *ctx, double *x, double lam)
{
    tube_ctx *t = ctx;
    tp_run *r = t->r;
    set_load(t, lam);
    tp_solve_opts o = { .ftol = 1e3 * r->cs.ftol, .xtol = 1e3 * r->cs.xtol, .maxiter = (int)r->cs.relax_maxiter,
                        .indefinite = TP_INDEF_SHIFT, .shift0 = TP_SHIFT_FLOOR * r->u.ks, .quiet = 1,
                        .stop = &tp_stop_signal };
    tp_solve_stats st;
    double t0 = tp_wtime();
    int rc = tp_nlcg(r->model, tp_hess_fixed_vertex(r->H), x, &o, &st);
    tp_time_add("relax.nlcg", tp_wtime() - t0);
    tp_count("relax.calls", 1);
    tp_log(1, "  relax: %d CG iterations, rms force %.3e (%s)\n", st.iter, st.frms, tp_reason_name(st.reason));
    if (!rc && st.reason == TP_INTERRUPTED) return interrupted("CG", st.iter);
    if (rc) return rc;
    /* Then minimise: L-BFGS on the factored Hessian (analysis.relax_descent
     * = lbfgs, solve/lbfgs.c: one factorization per TP_LBFGS_REFRESH steps
     * through the snap's long descent), then, where L-BFGS stopped short
     * (its reason is logged), shifted Newton, which descends off a saddle.
     * Both only accept steps that lower the energy, unlike the plain Newton
     * polish, so a state that CG left near the unstable branch (the energy
     * landscape is flat just past a bifurcation) moves down along the
     * negative curvature instead of back onto the saddle. */
    o.ftol = r->cs.ftol;
    o.xtol = r->cs.xtol;
    o.maxiter = 10 * r->cs.maxiter;
    o.expand = 1;
    /* They stop on the force modulo the roll, the one the polish and the
     * continuation solve for (tp_stop_force, solve.h; model/gauge.c): on an
     * asymmetric state the lattice's roll torque holds the whole force
     * above ftol, and the Newton finish drifted along the roll to its cap
     * (test_collapse's scene: 50 iterations at 3.217e-9). */
    o.unroll = 1;
    /* A minimiser can still converge to a saddle (approaching it along its
     * stable manifold), or stop below ftol on the unstable slope of a valley
     * so flat that the force is that small there. Then step off along the
     * lowest eigenvector (tp_escape_step, solve.h: toward lower energy, or
     * into the quartic well of a pitchfork) and minimise again (at most 4
     * times). */
    const int n = 3 * r->mesh->nv;
    double *v = tp_malloc(sizeof(double) * n), *xt = tp_malloc(sizeof(double) * n);
    if (!v || !xt) { free(v); free(xt); return TP_ERR_NOMEM; }
    tp_cont_ops ops = tp_tube_ops(t);
    for (int round = 0; round < 5 && !rc; round++) {
        int neg = 0, got = 0, newton = 0;
        double ev = NAN;
        if (r->cs.relax_descent == TP_DESCENT_LBFGS) {
            tp_solve_opts ol = o;
            ol.maxiter = 40 * r->cs.maxiter;
            ol.flip = r->cs.relax_precond == TP_PRECOND_FLIP;
            rc = descend(r, tp_lbfgs, "L-BFGS", "relax.lbfgs", x, ol, &st);
            tp_log(1, "  relax: %d L-BFGS iterations (%d factorizations, %d shifted, %d step doublings), "
                      "rms force %.3e (modulo the roll %.3e) (%s)\n",
                   st.iter, st.nfactor, st.nshift, st.nexpand, st.frms, st.fstop, tp_reason_name(st.reason));
            if (!rc && st.reason == TP_INTERRUPTED) { rc = interrupted("L-BFGS", st.iter); break; }
            if (rc) break;
            /* A converged L-BFGS end that is already stable is the minimum:
             * Newton would only polish it (the switch's own Newton polish
             * follows), and where the end sits in a valley softer than the
             * floor shift it crawled along it (bend_p026's first switch: 189
             * iterations, about 200 s, for an energy 9e-11 lower). A
             * converged end that is not stable is stepped off at once:
             * shifted Newton from there crawled (bend_p026's second switch
             * with the flip: 184 iterations at 1e-12 each in energy, the
             * lowest eigenvalue -1e-8, inside the valley). An end that did
             * not converge goes on to shifted Newton. */
            if (st.reason == TP_CONVERGED) {
                if (!(st.frms < ol.ftol)) tp_count("relax.stopped_modulo_roll", 1);
                if ((rc = tp_cont_count_negative(&ops, x, lam, 1, &ev, v, &got, &neg)) != TP_OK) break;
                if (neg == 0) {
                    tp_count("relax.lbfgs_stable", 1);
                    tp_log(1, "  relax: the L-BFGS end is stable (no Newton finish)\n");
                    break;
                }
            }
        }
        if (neg == 0) {
            newton = 1;
            rc = descend(r, tp_newton, "shifted-Newton", "relax.newton", x, o, &st);
            tp_log(1, "  relax: %d shifted-Newton iterations (%d shifted, %d step doublings), rms force %.3e "
                      "(modulo the roll %.3e), fixed vertex's reaction %.2e (%s)\n",
                   st.iter, st.nshift, st.nexpand, st.frms, st.fstop, st.ffix, tp_reason_name(st.reason));
            if (!rc && st.reason == TP_INTERRUPTED) { rc = interrupted("shifted Newton", st.iter); break; }
            if (rc || st.reason != TP_CONVERGED) break;
            if (!(st.frms < o.ftol)) tp_count("relax.stopped_modulo_roll", 1);
            /* Counted as the switch counts its candidates (stability.c): a
             * state the floor-shifted inertia calls stable can still have an
             * eigenvalue in (-s, 0), a saddle the shifted Newton cannot leave
             * (it converges onto it where the force vanishes). */
            if ((rc = tp_cont_count_negative(&ops, x, lam, 1, &ev, v, &got, &neg)) != TP_OK) break;
            if (neg == 0) break;
        }
        if (round == 4) break;
        if (got < 1) got = op_eigs(t, x, lam, 1, NULL, &ev, v); /* eigenvalues off at the points */
        if (got < 1) { rc = got < 0 ? -got : TP_OK; break; }
        tp_count("relax.saddle_escape", 1);
        static const char *const regime[] = { "fixed", "descent", "quartic" };
        const double unit = r->mesh->edge_mean * sqrt((double)r->mesh->nv); /* a step of 1: this many edges RMS */
        tp_escape how;
        const double step = tp_escape_step(r->model, x, v, ev, r->cs.switch_amp * unit, xt, &how);
        if (how.regime == TP_ESCAPE_QUARTIC) tp_count("relax.escape_quartic", 1);
        for (int i = 0; i < n; i++) x[i] += step * v[i];
        tp_log(1, "  relax: %s (%d negative eigenvalues, lowest %.3e): stepping off along its mode by %.3g "
                  "edges RMS (%s step, %d doublings), energy change %.3e\n",
               newton ? "saddle" : "unstable L-BFGS end", neg, ev, fabs(step) / unit, regime[how.regime],
               how.doublings, -how.drop);
    }
    free(v);
    free(xt);
    return rc;
}
