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
 * the switch's reference on the unstable known branch (bend.c), whose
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
 * a symmetric state, an antisymmetric mode), the + sign alone.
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

int tp_cont_newton(const tp_cont_ops *ops, double *x, double lam, double ftol, double xtol, int maxit, int chord,
                   int *iters, double *res)
{
    const int n = ops->n;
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
        r = rt;
        *iters = it + 1;
        tp_count("cont.newton_iter", 1);
    }
    *res = r;
    free(g); free(d); free(xt); free(g0);
    return rc;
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
    if (!x || !dx) { free(x); free(dx); return TP_ERR_NOMEM; }
    const double lam = ev->lam + dlam;
    /* Scale the mode to unit RMS per node, so amp is a displacement. */
    double mr = rmsn(ev->mode, n, ops->nnode);
    int rc = TP_OK;
    double bestE = INFINITY, runE = INFINITY;
    const int last = ev->mirror_signs ? 1 : -1;
    if (ev->mirror_signs) tp_count("switch.mirror_one_sign", 1);
    for (int sgn = 1; sgn >= last && !rc; sgn -= 2) {
        for (int i = 0; i < n; i++) x[i] = ev->x[i] + sgn * amp * ev->mode[i] / mr;
        if (relax && (rc = relax(ops->ctx, x, lam)) != TP_OK) break;
        int it;
        double res;
        if ((rc = tp_cont_newton(ops, x, lam, o->ftol, o->xtol, 50, 0, &it, &res)) != TP_OK) break;
        tp_count("switch.tries", 1);
        double E = ops->energy(ops->ctx, x, lam);
        for (int i = 0; i < n; i++) dx[i] = x[i] - x_ref[i];
        double dist = rmsn(dx, n, ops->nnode);
        const double margin = isfinite(E_ref) ? 1e-12 * fabs(E_ref) : 0; /* E_ref = inf: no reference (a fold) */
        const int runaway = *found != TP_SWITCH_FOUND && E < E_ref - margin && dist > min_dist && E < runE;
        int neg = 0, nev = 0;
        double ev1 = NAN;
        if (res < o->ftol && (rc = tp_cont_count_negative(ops, x, lam, 1, &ev1, NULL, &nev, &neg)) != TP_OK) break;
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
    free(x); free(dx);
    return rc;
}
