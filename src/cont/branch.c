/* branch.c - Newton at fixed load for any equilibrium, and branch
 * switching at a located bifurcation (cont.h).
 *
 * Newton here solves g(x, lam) = 0 whatever the inertia of H (an unstable
 * equilibrium is as valid a root as a stable one): the step is the plain
 * Newton step, halved (up to 30 times) while it does not lower the RMS
 * residual. It is the polishing step after a relaxation and the corrector's
 * fixed-load sibling. With `chord` an iteration first tries the last
 * factorization (of an earlier iterate) and keeps that step when it halves
 * the residual; only otherwise is H refactored at the iterate. That is for
 * the switch's reference on the unstable known branch (bend_switch.c), whose
 * factorizations fall back to the simplicial LDL^T (10-16 LL^Ts each): a
 * chord step costs one solve and one gradient.
 *
 * Switching: the two perturbed states x* +- amp phi are relaxed at
 * lam* + dlam (past the event, where the known branch is unstable) and
 * polished; a candidate is accepted only if it converged, is stable (no
 * negative eigenvalue, counted as everywhere by tp_cont_count_negative),
 * lies lower in energy than the known branch at the same lambda (E_ref,
 * minus a round-off margin), and is farther than min_dist from it (so it
 * did not fall back onto the known branch). The rejection reasons are
 * counted ("switch.rejected_*") and logged. Where
 * the caller knows the two signs to be mirror images (ev->mirror_signs:
 * a symmetric state, an antisymmetric mode), the + sign alone. With
 * ev->follow_steps a sign's perturbed state comes from following the
 * bifurcated branch (follow, below) rather than from the relaxation, which
 * remains the fallback.
 */
#include "cont/cont_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static double rmsn(const double *v, int n, double nnode)
{
    double s = 0;
    for (int i = 0; i < n; i++) s += v[i] * v[i];
    return sqrt(s / nnode);
}

/* A full Newton step that the line search had to cut to TP_STALL_A or less
 * and that lowered the residual by under TP_STALL_GAIN (relative) is the
 * sign of a stall: the next iteration, refactored next to the same point,
 * repeats it. The switch's reference on the unstable known branch past a
 * secondary event did so for all its iterations: at 113k vertices the
 * residual 1.876e-9 (ftol 1e-9) unchanged to four digits for seven
 * iterations at a = 1.5e-5, at bend_p026's onset 3.715e-8 -> 3.711e-8 in
 * nine at a = 4e-3 - 4e-6, each a factorization of an indefinite H and up
 * to 30 gradients, and the stalled state is discarded (bend_switch.c). */
#define TP_STALL_A (1.0 / 64)
#define TP_STALL_GAIN 0.01

int tp_cont_newton(const tp_cont_ops *ops, double *x, double lam, double ftol, double xtol, int maxit, int flags,
                   int *iters, double *res)
{
    const int n = ops->n, chord = flags & TP_NEWTON_CHORD;
    double *g = tp_malloc(sizeof(double) * n), *d = tp_malloc(sizeof(double) * n);
    double *xt = tp_malloc(sizeof(double) * n), *g0 = chord ? tp_malloc(sizeof(double) * n) : NULL;
    if (!g || !d || !xt || (chord && !g0)) { free(g); free(d); free(xt); free(g0); return TP_ERR_NOMEM; }
    int rc = ops->gradient(ops->ctx, x, lam, g);
    double r = rc ? INFINITY : rmsn(g, n, ops->nnode), step = INFINITY, rprev = INFINITY;
    int have = 0; /* a factorization exists (chord: possibly of an earlier iterate) */
    *iters = 0;
    for (int it = 0; !rc && it < maxit; it++) {
        if (r < ftol && (step < xtol || r > 0.5 * rprev)) break; /* the round-off floor: see arclength.c */
        rprev = r;
        tp_factor_info fi = { .neg = 0 };
        if (chord && have) {
            /* A chord step on the last factorization: taken whole when it
             * halves the residual, otherwise H is refactored here. */
            if ((rc = ops->solve(ops->ctx, g, d)) != TP_OK) break;
            memcpy(g0, g, sizeof(double) * n);
            for (int i = 0; i < n; i++) xt[i] = x[i] - d[i];
            if ((rc = ops->gradient(ops->ctx, xt, lam, g)) != TP_OK) break;
            double rt = rmsn(g, n, ops->nnode);
            const double dc = rmsn(d, n, ops->nnode);
            if (isfinite(rt) && rt < 0.5 * r) {
                step = dc;
                memcpy(x, xt, sizeof(double) * n);
                r = rt;
                *iters = it + 1;
                tp_count("cont.newton_iter", 1);
                tp_count("cont.chord_steps", 1);
                continue;
            }
            memcpy(g, g0, sizeof(double) * n);
            /* The round-off floor: the force is below ftol and the chord
             * step, which estimates the Newton correction left, below xtol,
             * yet it no longer halves the residual. x meets both tests; a
             * refactorization would only confirm it (it did, once per step
             * of the switch's reference). */
            if (r < ftol && dc < xtol) {
                tp_count("cont.newton_floor", 1);
                break;
            }
        }
        if ((rc = ops->factor(ops->ctx, x, lam, 0, &fi)) != TP_OK) break;
        have = 1;
        if ((rc = ops->solve(ops->ctx, g, d)) != TP_OK) break;
        double a = 1, rt = INFINITY;
        for (int ls = 0; ls < 30; ls++, a *= 0.5) {
            for (int i = 0; i < n; i++) xt[i] = x[i] - a * d[i];
            if ((rc = ops->gradient(ops->ctx, xt, lam, g)) != TP_OK) break;
            rt = rmsn(g, n, ops->nnode);
            if (isfinite(rt) && rt < r) break;
        }
        if (rc) break;
        if (!(rt < r)) { /* no decrease: restore the gradient at x and stop */
            rc = ops->gradient(ops->ctx, x, lam, g);
            break;
        }
        step = a * rmsn(d, n, ops->nnode);
        tp_log(2, "  cont newton %3d  residual %.3e -> %.3e  step %.3e  a %.3g  neg %d\n", it + 1, r, rt, step, a,
               fi.neg);
        memcpy(x, xt, sizeof(double) * n);
        const double gain = (r - rt) / r;
        r = rt;
        *iters = it + 1;
        tp_count("cont.newton_iter", 1);
        if ((flags & TP_NEWTON_STOP_STALLED) && !(r < ftol) && a <= TP_STALL_A && gain < TP_STALL_GAIN) {
            tp_log(2, "  cont newton: stalled (step cut to %.3g for a residual %.2g%% lower)\n", a, 100 * gain);
            tp_count("cont.newton_stalled", 1);
            break;
        }
    }
    *res = r;
    free(g); free(d); free(xt); free(g0);
    return rc;
}

/* The follow: the bifurcated branch from (ev->x, ev->lam), left along
 * sgn times the critical mode by a first step of RMS length amp, traced by
 * the continuation until a stable point (no negative eigenvalue) at lambda
 * >= lam_t; x then holds the secant between that point and the one before
 * it at lam_t (the point itself where lam_t is not between them), for the
 * polish. A subcritical pitchfork's branch runs back in lambda, unstable,
 * to its fold and then forward, stable: the state a relaxation reaches only
 * through a long descent at fixed lambda.
 *
 * The first step is taken alone, on the hyperplane of the mode's amplitude
 * (predictor along the mode, lambda free), with no limit on the tangent's
 * turn: the branch leaves the bifurcation point along the mode but turns
 * towards lambda within a small amplitude (lambda - lambda* ~ c a^2 with c
 * large in the arc-length units: at the quick start's wrinkling, 1.5 rad
 * at a tenth of an edge), and the turn limit would cut that step to round-
 * off. The branch is then continued from that point with its own tangent,
 * oriented away from the bifurcation, under the usual step control; so the
 * tangent rule keeps it on the branch and off the known one through the
 * bifurcation point.
 *
 * *ok = 0 (x unchanged) when it reaches no such point within
 * ev->follow_steps points, or the continuation gives up or fails
 * numerically (logged; the caller relaxes instead); other errors (a stop
 * signal, memory) are returned. */
static int follow(const tp_cont_ops *ops, const tp_cont_opts *o, const tp_event *ev, int sgn, double lam_t,
                  double amp, double *x, int *ok)
{
    const int n = ops->n;
    *ok = 0;
    double *tx = tp_malloc(sizeof(double) * n), *xp = tp_malloc(sizeof(double) * n);
    if (!tx || !xp) { free(tx); free(xp); return TP_ERR_NOMEM; }
    const double mm = sqrt(ev->w * tpc_dot(ev->mode, ev->mode, n));
    for (int i = 0; i < n; i++) tx[i] = sgn * ev->mode[i] / mm;
    /* |dx| = ds / sqrt(w) for a step along tx: RMS amp is ds = amp sqrt(w nnode) */
    tp_cont_opts fo = *o, f1;
    fo.ds0 = amp * sqrt(ev->w * ops->nnode);
    fo.ds_max = fmax(o->ds_max, fo.ds0);
    fo.ds_min = fmin(o->ds_min, fo.ds0);
    f1 = fo;
    f1.max_angle = M_PI;
    tp_cont *c1 = tp_cont_create(ops, &f1, ev->x, ev->lam), *c = NULL;
    tp_cont_point pt;
    tp_reason reason = TP_CONVERGED;
    int evk, rc = c1 ? tp_cont_start_along(c1, tx, 0, ev->w, &pt) : TP_ERR_NOMEM;
    if (!rc) rc = tp_cont_step(c1, &pt, &evk, &reason);
    const double ds1 = pt.ds;
    if (!rc && reason != TP_STEP_TOO_SMALL) {
        tp_cont_state st;
        tp_cont_snapshot(c1, &st);
        c = tp_cont_create(ops, &fo, tp_cont_x(c1), tp_cont_lambda(c1));
        rc = c ? tp_cont_resume(c, &st, &pt) : TP_ERR_NOMEM;
    }
    tp_cont_free(&c1);
    double lam_lo = ev->lam, lp = ev->lam;
    const char *why = "no stable point past the switch angle";
    if (!rc && reason == TP_STEP_TOO_SMALL) why = tp_error_msg();
    memcpy(xp, ev->x, sizeof(double) * n);
    int k = 0;
    /* TP_MAXITER: the point is accepted but past lambda's range; it still
     * counts, and ends the follow. */
    while (!rc && reason != TP_STEP_TOO_SMALL) {
        tp_count("switch.follow_points", 1);
        k++;
        lam_lo = fmin(lam_lo, pt.lam);
        tp_log(1, "  follow (%+d) %3d: lambda %.10g, %d negative eigenvalues, ds %.3g, E %.12g\n", sgn, k, pt.lam,
               pt.neg, k == 1 ? ds1 : pt.ds, pt.E);
        if (pt.neg == 0 && pt.lam >= lam_t) {
            const double *xc = tp_cont_x(c);
            const double t = lp < lam_t ? (lam_t - lp) / (pt.lam - lp) : 1;
            for (int i = 0; i < n; i++) x[i] = xp[i] + t * (xc[i] - xp[i]);
            *ok = 1;
            break;
        }
        if (reason == TP_MAXITER) { why = "lambda left its range"; break; }
        if (k >= ev->follow_steps) break;
        memcpy(xp, tp_cont_x(c), sizeof(double) * n);
        lp = tp_cont_lambda(c);
        if ((rc = tp_cont_step(c, &pt, &evk, &reason)) != TP_OK) break;
        if (reason == TP_STEP_TOO_SMALL) why = tp_error_msg();
    }
    if (rc == TP_ERR_NUMERIC) { /* the continuation's own failure: relax instead */
        why = tp_error_msg();
        rc = TP_OK;
    }
    if (!rc) {
        if (*ok) {
            tp_count("switch.follow_reached", 1);
            tp_log(1, "  follow (%+d): stable at lambda %.10g after %d points (lowest lambda %.10g)\n", sgn, pt.lam,
                   k, lam_lo);
        } else {
            tp_count("switch.follow_failed", 1);
            tp_log(1, "  follow (%+d): gave up after %d points (lowest lambda %.10g): %s; relaxing instead\n", sgn, k,
                   lam_lo, why);
        }
        tp_error_clear();
    }
    tp_cont_free(&c);
    free(tx); free(xp);
    return rc;
}

/* A switch candidate whose Newton polish ended unstable: the state before
 * the polish (xr, the relaxed or followed one) is taken instead where it
 * already met ftol and is stable by the same count. Next to a degenerate
 * pair of modes (the symmetric and antisymmetric wrinkles of a finite
 * tube) the relaxed state sits in a valley whose softest curvature is of
 * order 1e-11, far below the floor shift s, and the polish's floor-shifted
 * steps along it reach a saddle: at 113k vertices, after a switch along
 * the symmetric mode of the onset's pair, both signs' relaxations ended
 * stable and both polishes ended with an eigenvalue of -3e-11, and the run
 * found no stable state (docs/DECISIONS.md, "A polish that loses
 * stability is undone"). g: n doubles of scratch. Counted
 * "switch.polish_undone". */
static int keep_relaxed(const tp_cont_ops *ops, const tp_cont_opts *o, double lam, int sgn, const double *xr,
                        double *g, double *x, double *res, double *ev1, int *nev, int *neg)
{
    int rc = ops->gradient(ops->ctx, xr, lam, g);
    if (rc) return rc;
    const double rr = rmsn(g, ops->n, ops->nnode);
    if (!(rr < o->ftol)) return TP_OK;
    int negr = 0, nevr = 0;
    double evr = NAN;
    if ((rc = tp_cont_count_negative(ops, xr, lam, 1, &evr, NULL, &nevr, &negr)) != TP_OK) return rc;
    if (negr != 0) return TP_OK;
    tp_log(1, "  switch (%+d): the polish ended unstable (lowest eigenvalue %.3e); the relaxed state before it "
              "is stable (lowest %.3e, rms force %.3e) and is kept\n", sgn, *ev1, evr, rr);
    tp_count("switch.polish_undone", 1);
    memcpy(x, xr, sizeof(double) * ops->n);
    *res = rr;
    *ev1 = evr;
    *nev = nevr;
    *neg = 0;
    return TP_OK;
}

int tp_cont_switch(const tp_cont_ops *ops, const tp_cont_opts *o, const tp_event *ev, double dlam,
                   double amp, tp_relax_fn relax, const double *x_ref, double E_ref, double min_dist,
                   double *x_out, int *found, double *E_out)
{
    const int n = ops->n;
    *found = 0;
    if (!ev->mode) {
        tp_error_set(TP_ERR_INTERNAL, "branch switching needs the critical mode of the event");
        return TP_ERR_INTERNAL;
    }
    double *x = tp_malloc(sizeof(double) * n), *dx = tp_malloc(sizeof(double) * n);
    double *xr = tp_malloc(sizeof(double) * n);
    if (!x || !dx || !xr) { free(x); free(dx); free(xr); return TP_ERR_NOMEM; }
    const double lam = ev->lam + dlam;
    /* Scale the mode to unit RMS per node, so amp is a displacement. */
    double mr = rmsn(ev->mode, n, ops->nnode);
    int rc = TP_OK;
    double bestE = INFINITY, runE = INFINITY;
    const int last = ev->mirror_signs ? 1 : -1;
    if (ev->mirror_signs) tp_count("switch.mirror_one_sign", 1);
    for (int sgn = 1; sgn >= last && !rc; sgn -= 2) {
        int followed = 0;
        if (ev->follow_steps > 0 && ev->w > 0 && (rc = follow(ops, o, ev, sgn, lam, amp, x, &followed)) != TP_OK) break;
        if (!followed) {
            for (int i = 0; i < n; i++) x[i] = ev->x[i] + sgn * amp * ev->mode[i] / mr;
            if (relax && (rc = relax(ops->ctx, x, lam)) != TP_OK) break;
        }
        int it;
        double res;
        memcpy(xr, x, sizeof(double) * n);
        if ((rc = tp_cont_newton(ops, x, lam, o->ftol, o->xtol, 50, 0, &it, &res)) != TP_OK) break;
        tp_count("switch.tries", 1);
        int neg = 0, nev = 0;
        double ev1 = NAN;
        if (res < o->ftol && (rc = tp_cont_count_negative(ops, x, lam, 1, &ev1, NULL, &nev, &neg)) != TP_OK) break;
        if (res < o->ftol && neg != 0 &&
            (rc = keep_relaxed(ops, o, lam, sgn, xr, dx, x, &res, &ev1, &nev, &neg)) != TP_OK)
            break;
        double E = ops->energy(ops->ctx, x, lam);
        for (int i = 0; i < n; i++) dx[i] = x[i] - x_ref[i];
        double dist = rmsn(dx, n, ops->nnode);
        const double margin = isfinite(E_ref) ? 1e-12 * fabs(E_ref) : 0; /* E_ref = inf: no reference (a fold) */
        const int runaway = *found != TP_SWITCH_FOUND && E < E_ref - margin && dist > min_dist && E < runE;
        if (!(res < o->ftol) || neg != 0) {
            if (runaway) {
                runE = E;
                memcpy(x_out, x, sizeof(double) * n);
                *found = TP_SWITCH_RUNAWAY;
                *E_out = E;
            }
        }
        if (!(res < o->ftol)) {
            tp_count("switch.rejected_unconverged", 1);
            tp_log(1, "  switch (%+d): Newton polish did not converge (rms force %.3e, energy %.6g below the "
                      "branch, distance %.3g)\n", sgn, res, E_ref - E, dist);
        } else if (neg != 0) {
            tp_count("switch.rejected_unstable", 1);
            tp_log(1, "  switch (%+d): state has %d negative eigenvalues (lowest %.3e)\n", sgn, neg,
                   nev > 0 ? ev1 : NAN);
        } else if (!(E < E_ref - margin)) {
            tp_count("switch.rejected_energy", 1);
            tp_log(1, "  switch (%+d): energy %.12g not below the known branch's %.12g\n", sgn, E, E_ref);
        } else if (!(dist > min_dist)) {
            tp_count("switch.rejected_same_branch", 1);
            tp_log(1, "  switch (%+d): fell back onto the known branch (distance %.3g)\n", sgn, dist);
        } else if (E < bestE) {
            bestE = E;
            memcpy(x_out, x, sizeof(double) * n);
            *found = TP_SWITCH_FOUND;
            *E_out = E;
        }
    }
    free(x); free(dx); free(xr);
    return rc;
}
