/* arclength.c - predictor, bordered corrector, tangent and step control of
 * the pseudo-arclength continuation (the maths is in cont.h).
 *
 * Failure modes: a corrector that does not converge within corr_maxit
 * iterations, whose residual grows tenfold, or that meets a non-finite
 * value, or a factorization error, rejects the step; the step is halved and
 * retried from the last accepted point ("cont.rejected" counts them). Only
 * when ds would fall below ds_min does the branch stop (TP_STEP_TOO_SMALL).
 */
#include "cont/cont_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

double tpc_dot(const double *a, const double *b, int n)
{
    double s = 0;
    for (int i = 0; i < n; i++) s += a[i] * b[i];
    return s;
}

double tpc_rms(const tp_cont *c, const double *v)
{
    return sqrt(tpc_dot(v, v, c->n) / c->ops.nnode);
}

/* The tangent from the bordered system solved whole: [H, g_l; w txo^T,
 * tlo] [z; zl] = [0; 1], normalised. Its first row says (z, zl) is in the
 * kernel of [H g_l]; the second that it points along (txo, tlo). Without a
 * previous tangent the border row is a fixed pseudo-random vector (any row
 * not orthogonal to the kernel will do) and dir orients lambda. */
static int tangent_bordered(tp_cont *c, const double *x, double lam, const double *txo, double tlo, double *tx,
                            double *tl)
{
    const int n = c->n;
    double *row = c->a, *zero = c->xk, zl;
    uint64_t st = 0x2545f4914f6cdd1dull;
    for (int i = 0; i < n; i++) {
        if (txo) row[i] = c->w * txo[i];
        else {
            st ^= st << 13; st ^= st >> 7; st ^= st << 17;
            row[i] = ((double)(st >> 11) / 9007199254740992.0 - 0.5) / sqrt((double)n);
        }
        zero[i] = 0;
    }
    int rc = c->ops.bsolve(c->ops.ctx, x, lam, c->dg, row, txo ? tlo : 0.5, zero, 1.0, c->b, &zl);
    if (rc) return rc;
    tp_count("cont.bordered_tangent", 1);
    double nrm = sqrt(c->w * tpc_dot(c->b, c->b, n) + zl * zl);
    if (!(nrm > 0) || !isfinite(nrm)) {
        tp_error_set(TP_ERR_NUMERIC, "continuation: degenerate bordered tangent at lambda = %.10g", lam);
        return TP_ERR_NUMERIC;
    }
    for (int i = 0; i < n; i++) tx[i] = c->b[i] / nrm;
    *tl = zl / nrm;
    double orient = txo ? c->w * tpc_dot(tx, txo, n) + *tl * tlo : *tl * c->o.direction;
    if (orient < 0) {
        for (int i = 0; i < n; i++) tx[i] = -tx[i];
        *tl = -*tl;
    }
    return TP_OK;
}

/* Unit tangent at (x, lam), using the factorization just made there:
 * H b = g_lam, t = (-b, 1)/norm, oriented along (txo, tlo) if given, else
 * with sign(tl) = dir. Sets c->w on the first call. Where that fails (H
 * singular: a failed or non-finite solve) or is unreliable, the bordered
 * system is solved whole (tangent_bordered) when the problem offers it.
 * Unreliable means tl below TP_NEAR_FOLD_TL: the point is near a fold, H^-1
 * g_l is dominated by the nearly singular mode, and the problem's
 * factorization is of H + s I with a floor shift s (the tube's, run.h)
 * that is no longer small beside H's smallest eigenvalue; the tangent then
 * follows s / lambda_min rather than the branch (at p_hat 0.026 the
 * tangents of points 1e-5 apart differed by 0.5 rad near the wrinkled
 * branch's fold). The bordered matrix stays regular at a fold, and the
 * problem solves it with H unshifted. */
int tpc_tangent(tp_cont *c, const double *x, double lam, const double *txo, double tlo, double *tx,
                double *tl)
{
    const int n = c->n;
    int rc = c->ops.dgrad_dlam(c->ops.ctx, x, lam, c->dg);
    if (rc) return rc;
    rc = c->ops.solve(c->ops.ctx, c->dg, c->b);
    double bb = rc ? INFINITY : tpc_dot(c->b, c->b, n);
    const int first = c->w <= 0;
    if (first && isfinite(bb)) c->w = bb > 1e-300 ? 1.0 / bb : 1.0 / c->ops.nnode;
    const double nrm = isfinite(bb) ? sqrt(c->w * bb + 1.0) : INFINITY;
    if (!(1.0 / nrm >= TP_NEAR_FOLD_TL) && c->ops.bsolve) {
        if (first && !(c->w > 0)) c->w = 1.0 / c->ops.nnode; /* no scale from a singular start */
        tp_error_clear();
        return tangent_bordered(c, x, lam, txo, tlo, tx, tl);
    }
    if (rc) return rc;
    if (!isfinite(bb)) {
        tp_error_set(TP_ERR_NUMERIC, "continuation: non-finite tangent at lambda = %.10g", lam);
        return TP_ERR_NUMERIC;
    }
    for (int i = 0; i < n; i++) tx[i] = -c->b[i] / nrm;
    *tl = 1.0 / nrm;
    double orient = txo ? c->w * tpc_dot(tx, txo, n) + *tl * tlo : *tl * c->o.direction;
    if (orient < 0) {
        for (int i = 0; i < n; i++) tx[i] = -tx[i];
        *tl = -*tl;
    }
    return TP_OK;
}

/* A step's corrector that fails after an iterate of its own met ftol
 * returns that iterate (the lowest force of those), converged: the iterate
 * was stepped from only because its step was still above xtol, and along a
 * soft mode the full steps after it left the quadratic model (the 113k
 * wrinkles' phase mode: 1.2e-10 -> 1.7e-6, then corr_maxit and a
 * natural-parameter fallback of 50 iterations, docs/DECISIONS.md). Only on
 * failure: where the corrector goes on to converge it ends where it always
 * did (next to a bifurcation, where the soft mode is the critical one, the
 * steps after such a rise converge towards the branch, and keeping the
 * iterate at once moved bend_p026's sinusoidal branch off its path). Not
 * the predictor (an uncorrected point), and not in the event location
 * (TPC_KEEP_CONVERGED), whose located state is an output. */
static int keep_best(tp_cont *c, int flags, double *x, double *lam, double *res, int *ok)
{
    if (!(flags & TPC_KEEP_CONVERGED) || !(c->rbest < c->o.ftol)) return TP_OK;
    tp_log(2, "  corrector failed at rms force %.3e: its iterate at %.3e below ftol kept\n", *res, c->rbest);
    memcpy(x, c->xbest, sizeof(double) * c->n);
    *lam = c->lbest;
    *res = c->rbest;
    *ok = 1;
    tp_count("cont.corrector_stalled", 1);
    tp_count("cont.corrector_returned", 1);
    return TP_OK;
}

/* Below ftol the chord steps go on from a step within this many xtol: at a
 * contraction between 1/4 (below it the chord rule keeps the factorization
 * anyway) and 1/2 (above it the corrector stops, stalled) they reach xtol
 * in at most 7 iterations, 2 - 4 where the contraction is the round-off
 * floor's; each costs a gradient and two solves, a factorization 20 - 60
 * solves at 113k vertices. */
#define TP_FLOOR_CHORD 100.0

/* Corrector from the predictor (xp, lp) = (x0 + s tx0, l0 + s tl0) on the
 * hyperplane orthogonal to (tx0, tl0). On success x, *lam hold the
 * corrected point, *iters the iterations; returns TP_OK and sets *ok. */
int tpc_correct(tp_cont *c, const double *x0, double l0, const double *tx0, double tl0, double s, int flags,
                double *x, double *lam, int *iters, double *res, int *ok)
{
    const int fresh = flags & TPC_FRESH;
    const int n = c->n;
    const double w = c->w;
    double *xp = c->xp, *g = c->g, *a = c->a, *b = c->b, *xk = c->xk;
    for (int i = 0; i < n; i++) xp[i] = x[i] = x0[i] + s * tx0[i];
    const double lp = l0 + s * tl0;
    double l = lp, lk = lp, res0 = -1, rprev = INFINITY, step = INFINITY;
    int stale = !fresh, undone = 0;
    *ok = 0;
    c->rbest = INFINITY;
    c->corr_neg = -1;
    c->corr_crossed = 0;
    *lam = lp;
    for (int it = 0; it <= c->o.corr_maxit; it++) {
        if (c->o.stop && *c->o.stop) {
            tp_error_set(TP_ERR_INTERRUPTED, "continuation interrupted by signal %d in a corrector at lambda %.10g",
                         (int)*c->o.stop, l);
            return TP_ERR_INTERRUPTED;
        }
        int rc = c->ops.gradient(c->ops.ctx, x, l, g);
        if (rc) return rc;
        double r = tpc_rms(c, g);
        *lam = l; /* the iterate's lambda, also when the corrector gives up */
        /* A chord step that raised the residual: undo it and refactor at the
         * iterate it started from (near a singular point a stale
         * factorization sends the step far along the critical mode). */
        if (stale && !undone && it > 0 && !(r < rprev)) {
            memcpy(x, xk, sizeof(double) * n);
            l = lk;
            *lam = l;
            if ((rc = c->ops.gradient(c->ops.ctx, x, l, g)) != TP_OK) return rc;
            r = rprev;
            rprev = INFINITY;
            undone = 1;
            tp_count("cont.chord_undone", 1);
        }
        *res = r;
        *iters = it;
        if (!isfinite(r)) return keep_best(c, flags, x, lam, res, ok);
        if (res0 < 0) res0 = r;
        /* Converged: force and step below tolerance, or a force below
         * tolerance that no longer decreases (cont.h: the round-off floor,
         * or a soft mode; counted). */
        if (r < c->o.ftol && (step < c->o.xtol || r > 0.5 * rprev)) {
            if (!(step < c->o.xtol)) tp_count("cont.corrector_stalled", 1);
            *ok = 1;
            *lam = l;
            return TP_OK;
        }
        if (it > 0 && r < c->rbest && r < c->o.ftol) {
            memcpy(c->xbest, x, sizeof(double) * n);
            c->lbest = l;
            c->rbest = r;
        }
        const double r_before = rprev;
        rprev = r;
        if (it == c->o.corr_maxit || (it >= 2 && r > 10 * res0 && r > c->o.ftol))
            return keep_best(c, flags, x, lam, res, ok);
        /* Chord steps: keep the factorization in place (from the last point
         * described, or from the previous iteration) while the residual
         * falls at least fourfold per iteration; refactor at the iterate
         * otherwise. The residual is always the exact one, so the corrector
         * converges to the same point, only with fewer factorizations.
         * Below ftol, with the last step within TP_FLOOR_CHORD xtol, the
         * factorization in place stays whatever the residual does: all that
         * is left is a step below xtol, and a residual near its round-off
         * floor falls slowly with any factorization (at 113k vertices every
         * fundamental point refactored at a force of 1.4e-14, ftol 1e-9,
         * after a step of 1.1e-9: one factorization in two of its
         * corrector's). Counted "cont.floor_chord". */
        tp_factor_info fi = { 0 };
        const int slow = it > 0 && r > 0.25 * r_before;
        const int near = r < c->o.ftol && step < TP_FLOOR_CHORD * c->o.xtol;
        if (slow && near) tp_count("cont.floor_chord", 1);
        if ((it == 0 && fresh) || undone == 1 || (slow && !near)) {
            if ((rc = c->ops.factor(c->ops.ctx, x, l, 0, &fi)) != TP_OK) return rc;
            tp_count("cont.corrector_factor", 1);
            c->corr_neg = fi.neg;
            stale = 0;
            if (undone == 1) undone = 2;
            if ((flags & TPC_STOP_ON_CROSSINGS) && fi.neg >= 0 && abs(fi.neg - c->cur.neg) > 1) {
                c->corr_crossed = 1;
                return TP_OK;
            }
        } else if (it > 0) {
            stale = 1;
        }
        memcpy(xk, x, sizeof(double) * n);
        lk = l;
        if ((rc = c->ops.dgrad_dlam(c->ops.ctx, x, l, c->dg)) != TP_OK) return rc;
        double N = 0;
        for (int i = 0; i < n; i++) N += tx0[i] * (x[i] - xp[i]);
        N = w * N + tl0 * (l - lp);
        /* Bordering: H a = g, H b = g_l, then the Schur complement. */
        int brc = c->ops.solve(c->ops.ctx, g, a);
        if (!brc) brc = c->ops.solve(c->ops.ctx, c->dg, b);
        /* A factorization in place that cannot solve (most often the failed
         * LL^T a natural-parameter fallback's descent stopped on) says
         * nothing of H here: refactor at the iterate before taking H as
         * singular (the bordered system whole, an LU that at 113k vertices
         * costs 4 - 5 factorizations). Counted "cont.refactor_unusable". */
        if (brc && stale) {
            tp_error_clear();
            if ((rc = c->ops.factor(c->ops.ctx, x, l, 0, &fi)) != TP_OK) return rc;
            tp_count("cont.corrector_factor", 1);
            tp_count("cont.refactor_unusable", 1);
            c->corr_neg = fi.neg;
            stale = 0;
            brc = c->ops.solve(c->ops.ctx, g, a);
            if (!brc) brc = c->ops.solve(c->ops.ctx, c->dg, b);
        }
        double den = brc ? NAN : tl0 - w * tpc_dot(tx0, b, n);
        double dl = brc ? NAN : (-N + w * tpc_dot(tx0, a, n)) / den;
        double ss = 0;
        if (isfinite(dl) && fabs(den) >= 1e-300) {
            for (int i = 0; i < n; i++) {
                double d = -a[i] - b[i] * dl;
                x[i] += d;
                ss += d * d;
            }
        } else if (c->ops.bsolve) {
            /* H singular here: [H g_l; w tx0^T tl0] [dx; dl] = [-g; -N]. */
            tp_error_clear();
            for (int i = 0; i < n; i++) { a[i] = -g[i]; b[i] = w * tx0[i]; }
            /* g is free until the next iteration recomputes it */
            if ((rc = c->ops.bsolve(c->ops.ctx, x, l, c->dg, b, tl0, a, -N, g, &dl)) != TP_OK) return rc;
            tp_count("cont.bordered_corrector", 1);
            for (int i = 0; i < n; i++) {
                x[i] += g[i];
                ss += g[i] * g[i];
            }
        } else {
            if (brc) tp_error_clear();
            return keep_best(c, flags, x, lam, res, ok); /* else rejected: the step is cut */
        }
        l += dl;
        step = sqrt(ss / c->ops.nnode) + fabs(dl);
        tp_log(2, "  corrector %2d  residual %.3e  %s  step %.3e  dlambda %.3e\n", it + 1, r,
               stale ? "chord" : "fresh", step, dl);
        tp_count("cont.corrector_iter", 1);
    }
    return TP_OK;
}

tp_cont *tp_cont_create(const tp_cont_ops *ops, const tp_cont_opts *o, const double *x0, double lam0)
{
    tp_cont *c = tp_calloc(1, sizeof *c);
    if (!c) return NULL;
    c->ops = *ops;
    c->o = *o;
    if (c->o.direction == 0) c->o.direction = 1;
    c->n = ops->n;
    const size_t sz = sizeof(double) * (size_t)ops->n;
    double **bufs[] = { &c->x, &c->tx, &c->x_prev, &c->tx_prev, &c->xn, &c->txn, &c->g, &c->dg, &c->a,
                        &c->b, &c->xp, &c->xk, &c->xbest, &c->warm };
    for (size_t k = 0; k < sizeof bufs / sizeof bufs[0]; k++)
        if (!(*bufs[k] = tp_malloc(sz))) { tp_cont_free(&c); return NULL; }
    memcpy(c->x, x0, sz);
    memset(c->warm, 0, sz);
    c->lam = lam0;
    c->ds = o->ds0;
    return c;
}

void tp_cont_free(tp_cont **cp)
{
    tp_cont *c = *cp;
    if (!c) return;
    free(c->x); free(c->tx); free(c->x_prev); free(c->tx_prev); free(c->xn); free(c->txn);
    free(c->g); free(c->dg); free(c->a); free(c->b); free(c->xp); free(c->xk); free(c->xbest); free(c->warm);
    free(c);
    *cp = NULL;
}

const double *tp_cont_x(const tp_cont *c) { return c->x; }
double tp_cont_lambda(const tp_cont *c) { return c->lam; }
const tp_cont_point *tp_cont_current(const tp_cont *c) { return &c->cur; }

/* Energy, torque, eigenvalues and the count of negative eigenvalues, with
 * the factorization at the point left in place (stability.c). */
int tpc_describe_at(tp_cont *c, const double *x, double lam, tp_cont_point *pt)
{
    int k = c->o.nev > 16 ? 16 : c->o.nev;
    int rc = tp_cont_count_negative(&c->ops, x, lam, k, pt->evals, NULL, &pt->nevals, &pt->neg);
    if (rc) return rc;
    pt->lam = lam;
    pt->E = c->ops.energy(c->ops.ctx, x, lam);
    pt->dEdl = c->ops.dE_dlam(c->ops.ctx, x, lam);
    if (!isfinite(pt->E) || !isfinite(pt->dEdl)) {
        tp_error_set(TP_ERR_NUMERIC, "continuation: non-finite energy or dE/dlambda at lambda = %.10g", lam);
        return TP_ERR_NUMERIC;
    }
    return TP_OK;
}

int tp_cont_describe(tp_cont *c, tp_cont_point *pt)
{
    int rc = tpc_describe_at(c, c->x, c->lam, &c->cur);
    if (rc) return rc;
    rc = c->ops.gradient(c->ops.ctx, c->x, c->lam, c->g);
    if (rc) return rc;
    c->cur.res = tpc_rms(c, c->g);
    rc = tpc_tangent(c, c->x, c->lam, c->have_tangent ? c->tx : NULL, c->tl, c->tx, &c->tl);
    if (rc) return rc;
    c->cur.tl = c->tl;
    c->have_tangent = 1;
    *pt = c->cur;
    return TP_OK;
}

int tp_cont_start_along(tp_cont *c, const double *tx, double tl, double w, tp_cont_point *pt)
{
    int rc = tpc_describe_at(c, c->x, c->lam, &c->cur);
    if (!rc) rc = c->ops.gradient(c->ops.ctx, c->x, c->lam, c->g);
    if (rc) return rc;
    c->cur.res = tpc_rms(c, c->g);
    c->w = w;
    memcpy(c->tx, tx, sizeof(double) * c->n);
    c->tl = tl;
    c->cur.tl = tl;
    c->have_tangent = 1;
    *pt = c->cur;
    return TP_OK;
}

void tp_cont_snapshot(const tp_cont *c, tp_cont_state *s)
{
    *s = (tp_cont_state){ .tx = c->tx, .warm = c->warm, .tl = c->tl, .w = c->w, .ds = c->ds, .ds_cap = c->ds_cap };
}

int tp_cont_resume(tp_cont *c, const tp_cont_state *s, tp_cont_point *pt)
{
    const size_t sz = sizeof(double) * c->n;
    const double tl = s->tl;
    c->w = s->w;
    /* The saved step within this run's [ds_min, ds_max] (a resume may
     * change them), as grow_capped keeps it after every step. */
    c->ds = fmax(c->o.ds_min, fmin(s->ds, c->o.ds_max));
    c->ds_cap = s->ds_cap >= c->o.ds_max ? 0 : s->ds_cap;
    memcpy(c->warm, s->warm, sz);
    memcpy(c->txn, s->tx, sz); /* the saved tangent orients the recomputed one */
    int rc = tpc_describe_at(c, c->x, c->lam, &c->cur);
    if (!rc) rc = c->ops.gradient(c->ops.ctx, c->x, c->lam, c->g);
    if (rc) return rc;
    c->cur.res = tpc_rms(c, c->g);
    if ((rc = tpc_tangent(c, c->x, c->lam, c->txn, tl, c->tx, &c->tl)) != TP_OK) return rc;
    c->cur.tl = c->tl;
    c->have_tangent = 1;
    *pt = c->cur;
    return TP_OK;
}

/* The memory of a failed corrector. The corrector's basin has an edge:
 * where a step of D failed (the corrector and the natural-parameter
 * fallback, each a run of factorizations), D/2 is accepted easily and the
 * growth by 1.5 per easy step reaches 1.125 D two points later and fails
 * again, a 2-cycle that at 113k vertices spent 2434 of the sinusoidal
 * branch's 3336 s (bench/RESULTS.md item 17). So a failure at D caps the
 * accepted steps at TP_CAP_FAILED D; each easy step taken at the cap
 * raises it by TP_CAP_RELAX (a branch that grows easier regains its
 * steps), and a cap above ds_max is dropped. Counted "cont.step_capped"
 * where it holds a step back. */
#define TP_CAP_FAILED 0.8
#define TP_CAP_RELAX 1.1
static void grow_capped(tp_cont *c, int iters)
{
    if (c->ds_cap > 0) {
        if (c->ds_taken >= c->ds_cap && iters <= c->o.corr_target - 2) c->ds_cap *= TP_CAP_RELAX;
        if (c->ds_cap >= c->o.ds_max) c->ds_cap = 0;
        else if (c->ds > c->ds_cap) {
            c->ds = c->ds_cap;
            tp_count("cont.step_capped", 1);
        }
    }
    /* Within [ds_min, ds_max]: the step control may shrink an accepted
     * step's successor, but only rejections end a branch at ds_min. */
    c->ds = fmax(c->o.ds_min, fmin(c->o.ds_max, c->ds));
}

int tp_cont_step(tp_cont *c, tp_cont_point *pt, int *event, tp_reason *reason)
{
    const int n = c->n;
    int rc;
    *event = TP_EVENT_NONE;
    if (!c->have_tangent && (rc = tp_cont_describe(c, pt)) != TP_OK) return rc;
    for (;;) {
        if (c->ds < c->o.ds_min) {
            *reason = TP_STEP_TOO_SMALL;
            tp_error_set(TP_ERR_NUMERIC,
                         "continuation: step fell below ds_min = %.3g at lambda = %.10g; last rejection: %s",
                         c->o.ds_min, c->lam, c->why);
            return TP_OK;
        }
        double ln, res;
        int iters, ok;
        const int retry_crossings = c->ds > c->o.ds0 / 4 && c->ds > 2 * c->o.ds_min;
        const int cflags = TPC_KEEP_CONVERGED | (retry_crossings ? TPC_STOP_ON_CROSSINGS : 0);
        rc = tpc_correct(c, c->x, c->lam, c->tx, c->tl, c->ds, cflags, c->xn, &ln, &iters, &res, &ok);
        if (rc) return rc;
        /* Several crossings in the corrector's own fresh factorization, at
         * an iterate near the point: the rule on several crossings (below)
         * applied at its first sight of them, without the rest of the
         * corrector on an indefinite H (at 113k vertices one LDL^T or
         * more), the point's own factorization for its inertia, or its
         * eigen-solve (docs/DECISIONS.md, "A corrector that sees several
         * crossings stops"). The step is cut, not failed. Counted
         * "cont.rejected_in_corrector". */
        const int cut = c->corr_crossed;
        if (cut) {
            tp_count("cont.rejected_crossings", 1);
            tp_count("cont.rejected_in_corrector", 1);
            snprintf(c->why, sizeof c->why, "%d eigenvalues crossed zero in one step (corrector iteration %d)",
                     abs(c->corr_neg - c->cur.neg), iters);
        }
        if (!ok && !cut) {
            snprintf(c->why, sizeof c->why, "corrector stopped after %d iterations at rms force %.3g (ftol %.3g)",
                     iters, res, c->o.ftol);
            if (c->ops.minimize && c->cur.neg == 0) {
                /* Natural-parameter fallback (cont.h): from the predictor, at its lambda. */
                c->corr_neg = -1; /* its factorizations are the descent's own */
                ln = c->lam + c->ds * c->tl;
                for (int i = 0; i < n; i++) c->xn[i] = c->x[i] + c->ds * c->tx[i];
                if ((rc = c->ops.minimize(c->ops.ctx, c->xn, ln, &iters, &res, &ok)) != TP_OK) return rc;
                tp_count("cont.natural", 1);
                /* Stopped below ftol by its own limit (its last step above
                 * xtol, the one more step its rule asks for not taken):
                 * accepted, as the corrector's converged iterate is. At 113k
                 * a step was lost so, its force 3.96e-10 at the 50th
                 * iteration of 50 (bench/RESULTS.md item 22). */
                if (!ok && res < c->o.ftol) {
                    ok = 1;
                    tp_count("cont.natural_force_met", 1);
                }
                if (ok) tp_count("cont.natural_ok", 1);
                else {
                    const size_t k = strlen(c->why);
                    snprintf(c->why + k, sizeof c->why - k, "; at fixed lambda, %d descent iterations reached %.3g",
                             iters, res);
                }
            }
        }
        const int failed = !ok && !cut; /* the corrector, and the fallback if any, failed */
        tp_cont_point np;
        double tln = 0;
        if (ok) {
            rc = tpc_describe_at(c, c->xn, ln, &np);
            if (rc == TP_ERR_NUMERIC) {
                ok = 0;
                snprintf(c->why, sizeof c->why, "%s", tp_error_msg());
                tp_error_clear();
            } else if (rc) return rc;
            /* Unknown inertia (a zero pivot: the point sits on a singular H
             * to working precision) would hide or invent an event: cut. */
            if (ok && np.neg < 0) {
                ok = 0;
                tp_count("cont.rejected_inertia", 1);
                snprintf(c->why, sizeof c->why, "inertia unknown (zero pivot) at lambda %.10g", ln);
            }
        }
        if (ok) {
            rc = tpc_tangent(c, c->xn, ln, c->tx, c->tl, c->txn, &tln);
            if (rc) return rc;
            const double cosang = c->w * tpc_dot(c->txn, c->tx, n) + tln * c->tl;
            const double angle = acos(fmax(-1.0, fmin(1.0, cosang)));
            if (angle > c->o.max_angle && c->ds > 2 * c->o.ds_min) {
                ok = 0;
                tp_count("cont.rejected_angle", 1);
                snprintf(c->why, sizeof c->why, "tangent turned %.3g rad (max_angle %.3g)", angle, c->o.max_angle);
            }
            /* Several eigenvalues crossing zero in one step: retry shorter so
             * that each crossing is bracketed alone, down to ds0/4 (below
             * that they are reported together, as a multiple event: the
             * wrinkle modes of a finite tube come in nearly degenerate
             * pairs, symmetric and antisymmetric about its middle). */
            if (ok && abs(np.neg - c->cur.neg) > 1 && retry_crossings) {
                ok = 0;
                tp_count("cont.rejected_crossings", 1);
                snprintf(c->why, sizeof c->why, "%d eigenvalues crossed zero in one step", abs(np.neg - c->cur.neg));
            }
        } else if (!cut) {
            tp_count("cont.rejected_corrector", 1);
        }
        if (!ok) {
            tp_log(2, "  continuation: step %.3g rejected at lambda %.10g: %s\n", c->ds, c->lam, c->why);
            if (failed) c->ds_cap = TP_CAP_FAILED * c->ds;
            c->ds *= 0.5;
            tp_count("cont.rejected", 1);
            continue;
        }
        /* Accept. */
        memcpy(c->x_prev, c->x, sizeof(double) * n);
        memcpy(c->tx_prev, c->tx, sizeof(double) * n);
        c->lam_prev = c->lam;
        c->tl_prev = c->tl;
        c->prev = c->cur;
        memcpy(c->x, c->xn, sizeof(double) * n);
        memcpy(c->tx, c->txn, sizeof(double) * n);
        c->why[0] = 0; /* a later ds_min stop names its own rejections only */
        c->lam = ln;
        c->tl = tln;
        np.tl = tln;
        np.iters = iters;
        np.ds = c->ds;
        np.res = res;
        c->cur = np;
        c->ds_taken = c->ds;
        *pt = np;
        tp_count("cont.steps", 1);
        if ((c->prev.tl > 0) != (tln > 0)) *event = TP_EVENT_FOLD;
        else if (np.neg != c->prev.neg) *event = TP_EVENT_BIFURCATION;
        /* Step control on the corrector's effort: grow by 1.5 when it took
         * at most corr_target - 2 iterations, shrink by 0.7 beyond
         * corr_target + 2 (chord iterations are cheap: the band is wide). */
        if (iters <= c->o.corr_target - 2) c->ds *= 1.5;
        else if (iters > c->o.corr_target + 2) c->ds *= 0.7;
        grow_capped(c, iters);
        *reason = (ln > c->o.lam_max || ln < c->o.lam_min) ? TP_MAXITER : TP_CONVERGED;
        return TP_OK;
    }
}
