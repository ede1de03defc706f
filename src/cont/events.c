/* events.c - location of a bifurcation or a fold between the previous and
 * the current accepted point (cont.h).
 *
 * The arclength s in [0, ds_taken] from the previous point parametrises the
 * segment; its ends are the two accepted points, and every evaluation
 * inside corrects the predictor from the previous point at s. Test
 * functions:
 *  - bifurcation: the k-th smallest eigenvalue of H, k = min(neg_before,
 *    neg_after) + 1, the one that crossed zero; when the problem has no
 *    eigen-solver, the inertia alone (a sign), i.e. bisection;
 *  - fold: the lambda part of the tangent, tl(s).
 * Illinois regula falsi keeps a bracket [s_lo, s_hi] with opposite signs and
 * stops when the lambdas at its ends, or the ends' s, differ by less than
 * event_tol max(|lambda|, 1e-8), or after 60 evaluations
 * ("cont.locate_iter"); the located point is the inner sample of smallest
 * |f| (the latest of equals), or the nearer end where there is none. Where
 * the same end has been replaced TP_LOCATE_CREEP times in a row despite
 * Illinois's halving of the other's f, the next sample bisects
 * ("cont.locate_bisect"): the secant creeps there, as it does from an end
 * whose f is an outlier (113k's soft phase mode: a sample on a nearby
 * family of states, f 2.5e-8 between ends of 8e-10 and -4.8e-9) or across
 * a jump of f (the corrector landing on one family of states on one side
 * and another on the other, where f never passes zero: then the located
 * point is the jump, to the tolerance, and ev->jump says so).
 *
 * Failure modes: a corrector failure inside the bracket (no convergence, or
 * a numerical failure such as a singular bordered system) is retried aside,
 * up to 6 times, and then stops the location with the bracket found so far
 * (ev->located = 0; ev->iterations and lam_bracket say how far it got);
 * errors are returned, among them TP_ERR_INTERRUPTED when opts.stop is set
 * before an evaluation.
 */
#include "cont/cont_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct { double f, lam; int neg; int ok; int j; } sample;

/* Same-end replacements in a row after which the next sample bisects. In a
 * smooth crossing Illinois changes ends after two (the quick start's and
 * bend_p026's locations, 113k's tail); a third is creeping. */
#define TP_LOCATE_CREEP 3

/* vref (may be NULL): the crossing mode at the far end of the bracket; the
 * test function is then the eigenvalue whose eigenvector overlaps it most,
 * which follows the crossing eigenvalue through the bracket even where
 * another, flat eigenvalue lies below it (min over eigenvalues would stall
 * the secant on the flat one). */
static int test_fn(tp_cont *c, int kind, int kidx, const double *vref, double s, double *x, double *evals,
                   double *evecs, sample *out)
{
    double lam, res;
    int iters, ok, rc;
    out->ok = 0;
    out->j = kidx;
    if (s <= 0) {
        memcpy(x, c->x_prev, sizeof(double) * c->n);
        lam = c->lam_prev;
    } else if (s >= c->ds_taken) {
        /* The bracket's far end is the accepted point itself. Correcting to
         * it again costs a Newton solve, and it can fail where the step's
         * own corrector, which starts from the stale (chord) factorization,
         * succeeded: on an indefinite Hessian the two part ways, and the
         * bracket was left without an end (docs/DECISIONS.md). */
        memcpy(x, c->x, sizeof(double) * c->n);
        lam = c->lam;
    } else {
        rc = tpc_correct(c, c->x_prev, c->lam_prev, c->tx_prev, c->tl_prev, s, TPC_FRESH, x, &lam, &iters, &res, &ok);
        /* A numerical failure here is most often the bordered system's
         * singularity at the bifurcation point itself (below), met by a
         * sample that lands on it (a perfect pitchfork's secant does): a
         * failed sample, retried aside, not a failed run. */
        if (rc == TP_ERR_NUMERIC) {
            tp_log(2, "  locate: corrector failed at s = %.6g: %s\n", s, tp_error_msg());
            tp_error_clear();
            tp_count("cont.locate_corrector_failed", 1);
            return TP_OK;
        }
        if (rc) return rc;
        /* Next to a bifurcation point the bordered Jacobian itself is
         * singular (both branches pass through it) and the corrector
         * converges only linearly: a point whose residual stalled within
         * 100 ftol is accurate enough to evaluate the test function. */
        if (!ok && res < 100 * c->o.ftol) {
            ok = 1;
            tp_count("cont.locate_loose", 1);
        }
        if (!ok) {
            tp_log(2, "  locate: corrector failed at s = %.6g (%d iterations, residual %.3e)\n", s, iters, res);
            tp_count("cont.locate_corrector_failed", 1);
            return TP_OK;
        }
    }
    out->lam = lam;
    tp_count("cont.locate_iter", 1);
    tp_factor_info fi;
    /* The inertia, where the test function is not an eigenvalue (a fold,
     * or no eigen-solver). With eigenpairs it is only logged: from the
     * eigen-solve's own factorization where that is the point's
     * (ops.factored), else counted from the eigenvalues, which lie above
     * the eigen-solve's shift and so are the smallest (-1 when all those
     * computed are negative). A factorization for it alone cost an LDL^T
     * at every sample past the crossing, where H is indefinite
     * (docs/DECISIONS.md, "A location's samples take no inertia"). Every
     * inner sample's corrector starts fresh (TPC_FRESH), so nothing
     * depends on the factorization a sample leaves. */
    const int eig_first = kind != TP_EVENT_FOLD && c->ops.eigs;
    if (!eig_first) {
        if ((rc = c->ops.factor(c->ops.ctx, x, lam, 1, &fi)) != TP_OK) return rc;
        out->neg = fi.neg;
    }
    if (kind == TP_EVENT_FOLD) {
        double tl, *tx = c->txn;
        if ((rc = tpc_tangent(c, x, lam, c->tx_prev, c->tl_prev, tx, &tl)) != TP_OK) return rc;
        out->f = tl;
    } else if (c->ops.eigs) {
        /* A few more eigenpairs than a point's nev: the crossing mode can
         * come down from above the nev lowest (a steeply falling pair). */
        int k = (kidx + 1 > c->o.nev ? kidx + 1 : c->o.nev) + 4;
        if (k > 16) k = 16;
        int got = c->ops.eigs(c->ops.ctx, x, lam, k, c->warm, evals, evecs);
        if (got < 0) return -got;
        if (c->ops.factored && c->ops.factored(c->ops.ctx, &fi)) {
            out->neg = fi.neg;
        } else {
            int neg = 0;
            while (neg < got && evals[neg] < 0) neg++;
            out->neg = neg < got ? neg : -1;
        }
        if (got <= kidx) {
            tp_log(2, "  locate: %d of %d eigenvalues converged at lambda = %.10g\n", got, k, lam);
            tp_count("cont.locate_eigs_failed", 1);
            return TP_OK;
        }
        int j0 = kidx;
        double fval = evals[kidx];
        if (vref && evecs) {
            double best = -1;
            for (int j = 0; j < got; j++) {
                double o = fabs(tpc_dot(evecs + (size_t)j * c->n, vref, c->n));
                if (o > best) { best = o; j0 = j; }
            }
            /* No computed mode resembles it: the crossing eigenvalue lies
             * above all those computed, and the largest is a lower bound. */
            fval = best >= 0.5 ? evals[j0] : evals[got - 1];
        }
        out->f = fval;
        out->j = j0;
        if (evecs) memcpy(c->warm, evecs + (size_t)j0 * c->n, sizeof(double) * c->n);
    } else {
        out->f = fi.neg > kidx ? -1.0 : 1.0;
    }
    out->ok = 1;
    tp_log(2, "  locate: s = %.6g lambda = %.12g f = %.6e (inertia %d)\n", s, lam, out->f, out->neg);
    return TP_OK;
}

void tp_event_clear(tp_event *ev)
{
    free(ev->x);
    free(ev->mode);
    memset(ev, 0, sizeof *ev);
}

int tp_cont_locate(tp_cont *c, int kind, tp_event *ev)
{
    const int n = c->n;
    memset(ev, 0, sizeof *ev);
    ev->kind = kind;
    ev->neg_before = c->prev.neg;
    ev->neg_after = c->cur.neg;
    ev->multiplicity = abs(c->cur.neg - c->prev.neg);
    if (ev->multiplicity == 0) ev->multiplicity = 1;
    const int kidx = (c->prev.neg < c->cur.neg ? c->prev.neg : c->cur.neg);
    double *x = tp_malloc(sizeof(double) * n), *xb = tp_malloc(sizeof(double) * n);
    double *evals = tp_malloc(sizeof(double) * 16), *evecs = tp_malloc(sizeof(double) * 16 * (size_t)n);
    double *best_vec = tp_malloc(sizeof(double) * n);
    if (!x || !xb || !evals || !evecs || !best_vec) {
        free(x); free(xb); free(evals); free(evecs); free(best_vec);
        return TP_ERR_NOMEM;
    }
    int rc;
    sample lo = { 0 }, hi = { 0 }, mid = { 0 }; /* zeroed: slope0 reads the ends' f before they are known ok */
    double slo = 0, shi = c->ds_taken;
    double *vref = NULL;
    if ((rc = test_fn(c, kind, kidx, NULL, shi, x, evals, evecs, &hi)) != TP_OK) goto out;
    if (kind == TP_EVENT_BIFURCATION && c->ops.eigs && hi.ok) {
        if (!(vref = tp_malloc(sizeof(double) * n))) { rc = TP_ERR_NOMEM; goto out; }
        memcpy(vref, evecs + (size_t)hi.j * n, sizeof(double) * n);
    }
    if ((rc = test_fn(c, kind, kidx, vref, slo, x, evals, evecs, &lo)) != TP_OK) goto out;
    double best = INFINITY;
    double flo = lo.f, fhi = hi.f; /* the ends' f, without Illinois's halving */
    const double slope0 = fabs(hi.f - lo.f) / (shi - slo);
    const int continuous = kind == TP_EVENT_FOLD || c->ops.eigs != NULL; /* else f is a sign */
    int side = 0, same = 0, it; /* same: replacements of the end `side` in a row */
    for (it = 0; it < 60 && lo.ok && hi.ok; it++) {
        if (c->o.stop && *c->o.stop) {
            tp_error_set(TP_ERR_INTERRUPTED, "event location interrupted by signal %d after %d evaluations "
                         "(bracket lambda %.10g to %.10g)", (int)*c->o.stop, it + 2, lo.lam, hi.lam);
            rc = TP_ERR_INTERRUPTED;
            goto out;
        }
        /* The lambdas within the tolerance, or the bracket in s (whose
         * predictors differ by at most tl ds <= ds in lambda): on a smooth
         * branch the first comes first; the second ends a location whose
         * two sides lie on different families of states, where the samples'
         * lambda next to an end does not tend to that end's (113k's b4 at
         * 23.07 deg: samples 8.8e-7 short of the accepted point's lambda
         * as s reached it to 1e-9, f +4.57e-8 against -2.39e-7: 33 of
         * the 60 evaluations in 22 minutes when it was stopped). */
        const double ltol = c->o.event_tol * fmax(fabs(hi.lam), 1e-8);
        if ((fabs(hi.lam - lo.lam) <= ltol || shi - slo <= ltol) && it > 0) {
            ev->located = 1;
            break;
        }
        double s;
        const int creep = continuous && same >= TP_LOCATE_CREEP;
        if (continuous && lo.f * hi.f < 0 && !creep)
            s = shi - hi.f * (shi - slo) / (hi.f - lo.f);
        else
            s = 0.5 * (slo + shi);
        if (creep) tp_count("cont.locate_bisect", 1);
        if (!(s > slo && s < shi)) s = 0.5 * (slo + shi);
        if ((rc = test_fn(c, kind, kidx, vref, s, x, evals, evecs, &mid)) != TP_OK) goto out;
        /* A failed evaluation (most often a sample next to the singular
         * point of the floor-shifted Hessian, see run.h): try a point a
         * little aside, towards the middle of the bracket, up to 6 times. */
        for (int retry = 0; !mid.ok && retry < 6; retry++) {
            s = 0.5 * (s + 0.5 * (slo + shi)) + (retry % 2 ? 1e-3 : -1e-3) * (shi - slo);
            tp_count("cont.locate_retry", 1);
            if ((rc = test_fn(c, kind, kidx, vref, s, x, evals, evecs, &mid)) != TP_OK) goto out;
        }
        if (!mid.ok) break;
        /* The sample nearest the crossing, the latest of equals (across a
         * change of family f can be the same at every sample: the latest
         * is next to the change); with f a sign (no eigenvalues) the
         * latest, each lying inside the bracket left by the last. */
        if (fabs(mid.f) <= best || !ev->x || !continuous) {
            best = fabs(mid.f);
            memcpy(xb, x, sizeof(double) * n);
            ev->lam = mid.lam;
            ev->nevals = 0;
            if (kind == TP_EVENT_BIFURCATION && c->ops.eigs) {
                int k = kidx + 1 > c->o.nev ? kidx + 1 : c->o.nev;
                ev->nevals = k > 16 ? 16 : k;
                memcpy(ev->evals, evals, sizeof(double) * ev->nevals);
                memcpy(best_vec, evecs + (size_t)mid.j * n, sizeof(double) * n);
            }
            ev->x = xb; /* marks "have a point" */
        }
        /* Illinois: halve the retained end's value when the same side is kept twice. */
        const int prev_side = side;
        if ((mid.f < 0) == (lo.f < 0)) {
            slo = s; lo = mid; flo = mid.f;
            if (side == -1) hi.f *= 0.5;
            side = -1;
        } else {
            shi = s; hi = mid; fhi = mid.f;
            if (side == 1) lo.f *= 0.5;
            side = 1;
        }
        same = side == prev_side ? same + 1 : 1;
    }
    ev->iterations = it;
    ev->lam_bracket[0] = lo.lam;
    ev->lam_bracket[1] = hi.lam;
    ev->f_bracket[0] = flo;
    ev->f_bracket[1] = fhi;
    /* A crossing leaves |f| at the ends within slope x width, the slope
     * hardly 100 times the first bracket's; a jump leaves both where they
     * were (113k's wrinkled branch: -8.2e-10 and 2.3e-8 across 1e-6 of
     * the step). */
    ev->jump = ev->located && continuous && fmin(fabs(flo), fabs(fhi)) > 100 * slope0 * (shi - slo);
    if (!ev->x) { /* no interior sample: take the nearer end */
        const int use_hi = fabs(hi.f) < fabs(lo.f);
        if (use_hi) memcpy(xb, c->x, sizeof(double) * n);
        else memcpy(xb, c->x_prev, sizeof(double) * n);
        ev->lam = use_hi ? c->lam : c->lam_prev;
        ev->x = xb;
    }
    ev->w = c->w;
    ev->E = c->ops.energy(c->ops.ctx, ev->x, ev->lam);
    ev->dEdl = c->ops.dE_dlam(c->ops.ctx, ev->x, ev->lam);
    /* The critical mode: for a bifurcation the eigenvector of the crossing
     * eigenvalue; for a fold the eigenvector nearest zero. */
    if (c->ops.eigs) {
        if (kind == TP_EVENT_FOLD || ev->nevals == 0) {
            int k = c->o.nev > 0 ? (c->o.nev > 16 ? 16 : c->o.nev) : 4;
            tp_factor_info fi;
            if ((rc = c->ops.factor(c->ops.ctx, ev->x, ev->lam, 1, &fi)) != TP_OK) goto out;
            int got = c->ops.eigs(c->ops.ctx, ev->x, ev->lam, k, NULL, evals, evecs);
            if (got < 0) { rc = -got; goto out; }
            int j0 = 0;
            for (int j = 1; j < got; j++) if (fabs(evals[j]) < fabs(evals[j0])) j0 = j;
            ev->nevals = got;
            memcpy(ev->evals, evals, sizeof(double) * got);
            if (got > 0) memcpy(best_vec, evecs + (size_t)j0 * n, sizeof(double) * n);
            else { free(best_vec); best_vec = NULL; }
        }
        ev->mode = best_vec;
        best_vec = NULL;
    }
    xb = NULL;
    rc = TP_OK;
out:
    if (rc) { ev->x = NULL; free(xb); }
    free(x); free(evals); free(evecs); free(best_vec); free(vref);
    return rc;
}
