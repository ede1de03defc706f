/* newton.c - Newton's method for an equilibrium at fixed load.
 *
 * Each iteration assembles the exact Hessian, factors it with CHOLMOD (the
 * symbolic analysis was done once when H was created) and solves
 * H dx = -g. The step is globalised by a backtracking line search on the
 * energy (Armijo, c1 = 1e-4). Close to convergence the energy change of a
 * step, |g.dx|, falls to the round-off level of E itself; there the energy
 * cannot rank two iterates, so a step is accepted when it lowers the RMS
 * force instead.
 *
 * Indefinite Hessians: a stable equilibrium has H positive definite on the
 * free coordinates, but the iterates on the way there need not. The
 * factorizations are Cholesky only (the roll lift keeps the gauge mode's
 * round-off sign from failing them): Newton needs a definite matrix, never
 * the inertia, so the slow LDL^T fallback is skipped. The sparse part A of
 * a bent tube is indefinite where H is not: the load's geometric stiffness
 * makes a rigid rotation negative in A, and the lid terms (low rank, not in
 * A) make it up. A factorization of A + roll lift alone then fails on a
 * definite H, and the step was shifted at every iteration, converging
 * linearly at the rate mu / (lambda_min + mu): at p_hat 0.164 a
 * relaxation's 500 iterations were all shifted, and on test_solve's
 * expansion scene 331 of 336 (mu stuck at 0.008 against lambda_min 2.7e-4).
 * So the first factorization of an iteration is a lift probe
 * (TP_FACTOR_LLT_TRY: the lifts earlier factorizations left, and up to
 * three more, which SMW takes back out, factor.c), which answers for H
 * itself; once the lifts are found it costs one LL^T. On a stretch where H
 * is indefinite the probe fails at the price of three more LL^Ts, so after a
 * failure the next probes wait 1, 2, 4, ... 16 iterations, factoring
 * meanwhile with the lifts the probes left (TP_FACTOR_LLT_KEPT: one LL^T,
 * none added, which still answers for H where those lifts suffice): a
 * definite H is found at most 16 iterations late, an indefinite one costs a
 * few percent more. With
 * TP_INDEF_SHIFT the solver factors H + mu I (TP_FACTOR_LLT_KEPT, so that
 * mu need only make H + mu I definite, not the sparse part), raising mu tenfold from a
 * small multiple of the diagonal scale until the factorization succeeds:
 * the step is then a descent direction (Levenberg-Marquardt style). Later
 * iterations start from a tenth of the last shift, so the shift dies away
 * once the iterate is back in the convex region and the final convergence is
 * quadratic. With TP_INDEF_STOP the solver stops with TP_NOT_POSDEF and the
 * caller decides (e.g. the continuation, which then locates an instability).
 *
 * Expansion (opts.expand): on negative curvature the shift that makes
 * H + mu I definite exceeds |lambda_min|, and the step, g / (mu - |lambda|)
 * along the lowest mode, is a short Levenberg step however far the energy
 * keeps falling; on a soft, non-quadratic valley even the unshifted step is
 * short. A relaxation through a snap then crawls: at bend_p026's kink, 500
 * iterations of steps 1e-5 to 1e-4 R0, first with mu stuck between two
 * rungs of its tenfold ladder, then unshifted along the wrinkles' soft
 * rearrangement. So a step that passes Armijo at a = 1 is tried at a = 2, 4,
 * ... 64, each trial one gradient evaluation (a factorization costs about a
 * hundred), keeping the last one that still lowers the energy and passes
 * Armijo, while no vertex moves more than a quarter of the mean edge. Near a
 * minimum the model is quadratic, E(2 dx) is about E(0) > E(dx), and the
 * first trial is rejected: quadratic convergence is kept at the price of one
 * gradient per iteration. Both the step's own decrease and each doubling's
 * gain must exceed the energy's round-off (1e3 eps |E|): below it the
 * comparisons are noise, and a doubling that noise accepted reflects the
 * error through the minimum (x + 2 dx - x* = x* - x), so the force cannot
 * fall (at p_hat 0.013 two relaxations that ended at the iteration cap had
 * taken 556 and 683 doublings; what held their force at 7.574e-9 was most
 * likely the fixed vertex's reaction, solve.h).
 *
 * Failure modes, all reported through st->reason: TP_MAXITER,
 * TP_LINESEARCH_FAILED (no acceptable step after 40 halvings),
 * TP_DIVERGED (non-finite energy or force at the current iterate),
 * TP_NOT_POSDEF, TP_INTERRUPTED (opts.stop set).
 */
#include "solve/solve.h"

#include "io/case.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

double tp_rms_per_vertex(const double *g, int nv)
{
    double s = 0;
    for (int i = 0; i < 3 * nv; i++) s += g[i] * g[i];
    return sqrt(s / nv);
}

static double fixed_force(const double *g, int fv)
{
    return sqrt(g[3 * fv] * g[3 * fv] + g[3 * fv + 1] * g[3 * fv + 1] + g[3 * fv + 2] * g[3 * fv + 2]);
}

double tp_rms_free(const double *g, int nv, int fv, double *ffix)
{
    double s = 0;
    for (int v = 0; v < nv; v++)
        if (v != fv) s += g[3 * v] * g[3 * v] + g[3 * v + 1] * g[3 * v + 1] + g[3 * v + 2] * g[3 * v + 2];
    if (ffix) *ffix = fixed_force(g, fv);
    return sqrt(s / nv);
}

int tp_stop_force(tp_model *M, const tp_solve_opts *o, int fv, const double *x, const double *g, double *buf,
                  double *f)
{
    const int nv = tp_model_mesh(M)->nv;
    if (!o->unroll) {
        *f = tp_rms_free(g, nv, fv, NULL);
        return TP_OK;
    }
    memcpy(buf, g, sizeof(double) * 3 * nv);
    for (int c = 0; c < 3; c++) buf[3 * fv + c] = 0;
    int rc = tp_model_unroll(M, x, fv, buf);
    if (rc) return rc;
    *f = tp_rms_free(buf, nv, fv, NULL);
    return TP_OK;
}

static double dot(const double *a, const double *b, int n)
{
    double s = 0;
    for (int i = 0; i < n; i++) s += a[i] * b[i];
    return s;
}

static double diag_scale(tp_hess *H, const tp_mesh *m)
{
    /* The mean absolute diagonal of the block part: the natural unit of a
     * shift (ks ~ 1 times the coordination). */
    double s = 0;
    const double *b = tp_hess_blocks(H);
    for (int v = 0; v < m->nv; v++) {
        int k = tp_hess_block_index(H, v, v);
        if (k >= 0) s += fabs(b[9 * k]) + fabs(b[9 * k + 4]) + fabs(b[9 * k + 8]);
    }
    return s / (3.0 * m->nv);
}

int tp_line_search(tp_model *M, int fv, const double *x, const double *d, double E, double frms, double slope,
                   tp_expand expand, const char *expand_counter, double **xt, double **gt, double **xe, double **ge,
                   double *a_out, double *Et_out, double *ft_out, tp_solve_stats *st)
{
    const tp_mesh *m = tp_model_mesh(M);
    const int n = 3 * m->nv;
    double a = 1.0, Et = E, ft = frms;
    int ok = 0, armijo = 0;
    const double roundoff = 1e3 * 2.2e-16 * (fabs(E) + 1e-300);
    for (int ls = 0; ls < 40; ls++) {
        for (int i = 0; i < n; i++) (*xt)[i] = x[i] + a * d[i];
        Et = tp_model_gradient(M, *xt, *gt, NULL);
        st->ngrad++;
        ft = tp_rms_free(*gt, m->nv, fv, NULL);
        if (isfinite(Et) && isfinite(ft)) {
            if (Et <= E + 1e-4 * a * slope) { ok = armijo = 1; break; }
            if (-a * slope < roundoff && ft < frms) { ok = 1; break; }
        }
        a *= 0.5;
        st->nls++;
    }
    if (ok && armijo && a == 1.0 && E - Et > roundoff &&
        (expand == TP_EXPAND_YES || (expand == TP_EXPAND_STEEP && dot(*gt, d, n) < 0.9 * slope))) {
        /* Local moves only: no vertex moves more than a quarter edge in a
         * doubled step, so the triangulation stays valid (without the
         * cap, from the straight tube with the hands at 40 degrees,
         * doublings went into crumpled states Newton never left). */
        double dmax = 0;
        for (int v = 0; v < m->nv; v++) {
            const double *dv = d + 3 * v;
            double q = dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2];
            if (q > dmax) dmax = q;
        }
        dmax = sqrt(dmax);
        for (double ae = 2.0; ae <= 64.0 && ae * dmax <= 0.25 * m->edge_mean; ae *= 2) {
            for (int i = 0; i < n; i++) (*xe)[i] = x[i] + ae * d[i];
            double Ee = tp_model_gradient(M, *xe, *ge, NULL);
            st->ngrad++;
            double fe = tp_rms_free(*ge, m->nv, fv, NULL);
            if (!(isfinite(Ee) && isfinite(fe) && Ee < Et - roundoff && Ee <= E + 1e-4 * ae * slope)) break;
            double *sw = *xt; *xt = *xe; *xe = sw;
            sw = *gt; *gt = *ge; *ge = sw;
            a = ae; Et = Ee; ft = fe;
            st->nexpand++;
            tp_count(expand_counter, 1);
        }
    }
    *a_out = a;
    *Et_out = Et;
    *ft_out = ft;
    return ok;
}

int tp_factor_probed(tp_hess *H, double shift0, tp_lift_probe *pb, tp_factor_info *fi, tp_solve_stats *st)
{
    const int ask = pb->wait == 0;
    int rc = tp_hess_factor(H, shift0, ask ? TP_FACTOR_LLT_TRY : TP_FACTOR_LLT_KEPT, fi);
    if (rc != TP_OK) return rc;
    st->nfactor++;
    if (ask) {
        pb->gap = fi->posdef ? 1 : (pb->gap < 16 ? 2 * pb->gap : 16);
        pb->wait = fi->posdef ? 0 : pb->gap;
    } else {
        pb->wait--;
    }
    return TP_OK;
}

int tp_shift_until_definite(tp_hess *H, const tp_mesh *m, double shift0, double mu_last, double *mu,
                            tp_solve_stats *st)
{
    const double scale = diag_scale(H, m);
    double s = fmax(fmax(mu_last * 0.1, 1e-8 * scale), 10 * shift0);
    for (;;) {
        tp_factor_info fi;
        int rc = tp_hess_factor(H, s, TP_FACTOR_LLT_KEPT, &fi);
        if (rc != TP_OK) return rc;
        st->nfactor++;
        if (fi.posdef) break;
        s *= 10;
        if (s > 1e8 * scale) {
            tp_error_set(TP_ERR_NUMERIC, "no shift up to %.3g makes the Hessian positive definite", s);
            return TP_ERR_NUMERIC;
        }
    }
    *mu = s;
    st->nshift++;
    if (s > st->shift_max) st->shift_max = s;
    return TP_OK;
}

int tp_newton(tp_model *M, tp_hess *H, double *x, const tp_solve_opts *o, tp_solve_stats *st)
{
    const tp_mesh *m = tp_model_mesh(M);
    const int n = 3 * m->nv, fv = tp_hess_fixed_vertex(H);
    double *g = tp_malloc(sizeof(double) * n), *dx = tp_malloc(sizeof(double) * n);
    double *xt = tp_malloc(sizeof(double) * n), *gt = tp_malloc(sizeof(double) * n);
    double *xe = o->expand ? tp_malloc(sizeof(double) * n) : NULL;
    double *ge = o->expand ? tp_malloc(sizeof(double) * n) : NULL;
    double *gu = o->unroll ? tp_malloc(sizeof(double) * n) : NULL;
    if (!g || !dx || !xt || !gt || (o->expand && (!xe || !ge)) || (o->unroll && !gu)) {
        free(g); free(dx); free(xt); free(gt); free(xe); free(ge); free(gu);
        return TP_ERR_NOMEM;
    }
    memset(st, 0, sizeof *st);
    double t0 = tp_wtime();
    int rc = TP_OK;
    tp_lift_probe pb = { 0, 1 };
    double mu_last = 0;
    double E = tp_model_gradient(M, x, g, NULL);
    st->ngrad++;
    st->reason = TP_MAXITER;
    double fs = 0; /* the stopping test's force at x (tp_stop_force) */
    if ((rc = tp_stop_force(M, o, fv, x, g, gu, &fs)) != TP_OK) goto done;
    st->fstop = fs;
    for (int it = 0; it < o->maxiter; it++) {
        double frms = tp_rms_free(g, m->nv, fv, &st->ffix);
        st->energy = E;
        st->frms = frms;
        if (o->stop && *o->stop) { st->reason = TP_INTERRUPTED; break; }
        if (!isfinite(E) || !isfinite(frms)) { st->reason = TP_DIVERGED; break; }
        double ta = tp_wtime();
        if ((rc = tp_model_hessian(M, x, H)) != TP_OK) break;
        tp_time_add("newton.assemble", tp_wtime() - ta);
        tp_factor_info fi;
        double mu = 0;
        if ((rc = tp_factor_probed(H, o->shift0, &pb, &fi, st)) != TP_OK) break;
        if (!fi.posdef) {
            if (o->indefinite == TP_INDEF_STOP) { st->reason = TP_NOT_POSDEF; break; }
            if ((rc = tp_shift_until_definite(H, m, o->shift0, mu_last, &mu, st)) != TP_OK) break;
            if (st->nshift == 1 && !o->quiet)
                tp_log(1, "  newton: the Hessian is not positive definite at iteration %d (energy %.12g); "
                          "shifted Newton with mu = %.3g\n", it + 1, E, mu);
            tp_count("newton.shifted", 1);
        }
        mu_last = mu;
        for (int c = 0; c < 3; c++) g[3 * fv + c] = 0; /* the fixed vertex does not move */
        double ts = tp_wtime();
        for (int i = 0; i < n; i++) dx[i] = -g[i];
        if ((rc = tp_hess_solve(H, dx, dx)) != TP_OK) break;
        tp_time_add("newton.solve", tp_wtime() - ts);
        double xrms = tp_rms_per_vertex(dx, m->nv);
        double slope = dot(g, dx, n);
        if (!isfinite(xrms) || slope >= 0) {
            tp_error_set(TP_ERR_NUMERIC, "newton: step is not a descent direction (g.dx = %.3g)", slope);
            rc = TP_ERR_NUMERIC;
            break;
        }
        double tl = tp_wtime(), a, Et, ft;
        const int ok = tp_line_search(M, fv, x, dx, E, frms, slope, o->expand ? TP_EXPAND_YES : TP_EXPAND_NO,
                                      "newton.expanded", &xt, &gt, &xe, &ge, &a, &Et, &ft, st);
        tp_time_add("newton.linesearch", tp_wtime() - tl);
        if (!ok) { st->reason = TP_LINESEARCH_FAILED; break; }
        memcpy(x, xt, sizeof(double) * n);
        memcpy(g, gt, sizeof(double) * n);
        E = Et;
        st->iter = it + 1;
        st->xrms = a * xrms;
        st->energy = E;
        st->frms = ft;
        st->ffix = fixed_force(gt, fv);
        tp_count("newton.iter", 1);
        /* Both criteria on the iterate just reached: its force (modulo the
         * roll with opts.unroll), and the size of the correction that led
         * to it (a force below tolerance reached by a large step gets one
         * more, small, step). A force below tolerance that stopped
         * decreasing is the round-off floor, or a soft mode along which
         * Newton stalls (src/cont/cont.h; counted "newton.stalled"). */
        const double fs_prev = fs;
        if ((rc = tp_stop_force(M, o, fv, x, g, gu, &fs)) != TP_OK) break;
        st->fstop = fs;
        if (fs < o->ftol && (a * xrms < o->xtol || fs > 0.5 * fs_prev)) {
            if (!(a * xrms < o->xtol)) tp_count("newton.stalled", 1);
            st->reason = TP_CONVERGED;
            break;
        }
        tp_log(2, "  newton %3d  E %.15g  frms %.3e  step %.3e  a %.3g  shift %.2g  ls %d\n", it + 1, E, ft, a * xrms, a, mu, st->nls);
        if (o->progress) o->progress(o->progress_ctx, it + 1, E, ft);
    }
done:
    tp_time_add("newton", tp_wtime() - t0);
    free(g); free(dx); free(xt); free(gt); free(xe); free(ge); free(gu);
    return rc;
}
