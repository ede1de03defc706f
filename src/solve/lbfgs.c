/* lbfgs.c - L-BFGS preconditioned by a factored Hessian, for the long
 * descents of a relaxation through a snap.
 *
 * Shifted Newton pays one sparse factorization (and a shift ladder on
 * negative curvature) for every step. Through a snap the steps are short
 * and many: at 113k vertices one relaxation took 277 shifted-Newton
 * iterations, about 9 s each, and had not converged after 43 minutes. Here
 * the factorization is kept and used as the initial inverse Hessian of
 * L-BFGS (Nocedal and Wright, Numerical Optimization, 2nd ed., algorithm
 * 7.4, with H_0 = P^-1 in place of gamma I):
 *
 *   P = H(x_r) + mu I, factored at x_r, definite (mu the floor shift, or
 *       the shifted-Newton ladder's on negative curvature, solve.h; or,
 *       with opts.flip, H + shift0 I with its negative eigenvalues
 *       reflected, linalg/flip.c),
 *   d = -H_k g by the two-loop recursion over the last TP_LBFGS_PAIRS
 *       pairs s = x_{k+1} - x_k, y = g_{k+1} - g_k, with P^-1 in the middle.
 *
 * An iteration costs one solve with the factor and one or two gradients; P
 * is refactored at the current iterate every TP_LBFGS_REFRESH iterations
 * (the stiff stretching directions, which set the conditioning, hardly
 * change; the soft ones the pairs learn), and at once when d is not a
 * descent direction or the line search fails with a stale P. Pairs with
 * s.y <= 1e-10 |s| |y| (negative curvature along the step, common in a
 * snap) are skipped, so H_k stays definite. A direction ten times the last
 * step and longer than a quarter edge (RMS per vertex) is the pairs'
 * amplification along one of small curvature, not the factor's: the pairs
 * are dropped and the factor's own step taken ("lbfgs.long_step_reset").
 *
 * Line search: Newton's (tp_line_search, solve.h): backtracking on
 * Armijo (c1 = 1e-4) from a = 1, a step whose decrease is below the
 * energy's round-off accepted when it lowers the RMS force. Where the step
 * at a = 1 passes Armijo but the slope is still steep there (g(x + d).d <
 * 0.9 g.d, the curvature condition fails: a flat valley, or the first steps
 * with P alone), a = 2, 4, ... 64 are tried while the energy keeps falling
 * and no vertex moves more than a quarter of the mean edge (TP_EXPAND_STEEP).
 *
 * Stopping: the criteria of solve.h (force below ftol and the last step
 * below xtol, or a force below ftol that stopped falling; with opts.unroll
 * the force modulo the roll, tp_stop_force), TP_MAXITER, or
 * TP_LINESEARCH_FAILED right after a refactorization. It gives no stability
 * information: a caller that needs a minimum finishes with Newton, whose
 * first factorization tests H (tube_ops.c).
 */
#include "solve/solve.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static double dot(const double *a, const double *b, int n)
{
    double s = 0;
    for (int i = 0; i < n; i++) s += a[i] * b[i];
    return s;
}

typedef struct pairs {
    int n, count, head; /* ring buffer: the newest pair at head - 1 */
    double *s, *y, rho[TP_LBFGS_PAIRS], al[TP_LBFGS_PAIRS];
} pairs;

/* d = -H_k g: the two-loop recursion with P^-1 (the factor in H) in the
 * middle. */
static int direction(tp_hess *H, pairs *p, const double *g, double *d)
{
    const int n = p->n;
    for (int i = 0; i < n; i++) d[i] = -g[i];
    for (int k = 0; k < p->count; k++) {
        int j = (p->head - 1 - k + 2 * TP_LBFGS_PAIRS) % TP_LBFGS_PAIRS;
        const double *s = p->s + (size_t)j * n, *y = p->y + (size_t)j * n;
        p->al[j] = p->rho[j] * dot(s, d, n);
        for (int i = 0; i < n; i++) d[i] -= p->al[j] * y[i];
    }
    int rc = tp_hess_solve(H, d, d);
    if (rc) return rc;
    for (int k = p->count - 1; k >= 0; k--) {
        int j = (p->head - 1 - k + 2 * TP_LBFGS_PAIRS) % TP_LBFGS_PAIRS;
        const double *s = p->s + (size_t)j * n, *y = p->y + (size_t)j * n;
        double b = p->rho[j] * dot(y, d, n);
        for (int i = 0; i < n; i++) d[i] += (p->al[j] - b) * s[i];
    }
    return TP_OK;
}

/* Keeps the pair (x1 - x0, g1 - g0) when its curvature is positive. */
static void remember(pairs *p, const double *x0, const double *x1, const double *g0, const double *g1)
{
    const int n = p->n;
    double *s = p->s + (size_t)p->head * n, *y = p->y + (size_t)p->head * n;
    for (int i = 0; i < n; i++) {
        s[i] = x1[i] - x0[i];
        y[i] = g1[i] - g0[i];
    }
    double sy = dot(s, y, n), ss = dot(s, s, n), yy = dot(y, y, n);
    if (!(sy > 1e-10 * sqrt(ss * yy))) { tp_count("lbfgs.skipped_pair", 1); return; }
    p->rho[p->head] = 1 / sy;
    p->head = (p->head + 1) % TP_LBFGS_PAIRS;
    if (p->count < TP_LBFGS_PAIRS) p->count++;
}

/* The flip's eigenpairs, kept between refreshes: the lowest vector warms
 * the next eigen-solve. */
typedef struct flip_work {
    int have;            /* ev[0], V's first column from an earlier solve */
    double ev[TP_LBFGS_FLIP], *V;
} flip_work;

/* P at x: H + shift0 I where it is definite; else, with o->flip, H's
 * negative curvatures flipped (tp_hess_flip), as many as the inertia
 * counts up to TP_LBFGS_FLIP; else, or where the flip falls short (more
 * negative eigenvalues than that, or vectors too rough), the shift ladder
 * from a tenth of the last shift, on top of the flip's terms. Without the
 * flip, definiteness is asked as Newton asks it, with the lift probe's
 * back-off (tp_factor_probed): on a snap's indefinite stretch a probe at
 * every refresh failed nearly every time, at TP_LIFT_TRIES LL^Ts each. The
 * flip needs the count, so it factors with TP_FACTOR_LLT (exact inertia,
 * MUMPS where the lifts do not make the sparse part definite): a probe
 * that fails does not say whether H is indefinite, and an eigen-solve on a
 * definite H would be wasted.
 *
 * Without the flip, a shifted P's shift is kept: the next refreshes factor
 * at the last mu first, one LL^T, where asking down (the shift floor, then
 * the ladder from mu / 10) costs three on a snap's indefinite stretch. Any
 * definite P is a valid L-BFGS start; only Newton needs the least shift.
 * The search down runs again after `keep->gap` kept refreshes (a back-off
 * of the lift probe's shape, in its struct): 1 after a search that lowered
 * the shift (or found the first), doubled up to TP_LBFGS_KEEP_MAX after
 * one that could not, so a shift that could fall is asked down every other
 * refresh. A kept mu that no longer suffices climbs the ladder from 10 mu,
 * and the next refresh searches down. */
static int refactor(tp_model *M, tp_hess *H, const double *x, const tp_solve_opts *o, tp_lift_probe *pb,
                    tp_lift_probe *keep, flip_work *fw, double *mu, tp_solve_stats *st)
{
    const tp_mesh *m = tp_model_mesh(M);
    double ta = tp_wtime();
    int rc = tp_model_hessian(M, x, H);
    if (rc) return rc;
    tp_time_add("lbfgs.assemble", tp_wtime() - ta);
    tp_count("lbfgs.factor", 1);
    tp_factor_info fi;
    if (!o->flip && *mu > 0 && keep->wait > 0) {
        /* The kept shift: one factorization where it still suffices. */
        keep->wait--;
        if ((rc = tp_hess_factor(H, *mu, TP_FACTOR_LLT_KEPT, &fi)) != TP_OK) return rc;
        st->nfactor++;
        if (fi.posdef) {
            st->nshift++;
            tp_count("lbfgs.shift_kept", 1);
            return TP_OK;
        }
        keep->gap = keep->wait = 0;
        return tp_shift_until_definite(H, m, o->shift0, 100 * *mu, mu, st);
    }
    const double mu_was = *mu;
    if (!o->flip) {
        if ((rc = tp_factor_probed(H, o->shift0, pb, &fi, st)) != TP_OK) return rc;
    } else {
        if ((rc = tp_hess_factor(H, o->shift0, TP_FACTOR_LLT, &fi)) != TP_OK) return rc;
        st->nfactor++;
    }
    if (fi.posdef) { *mu = 0; return TP_OK; }
    if (o->flip && fi.neg > 0) {
        const int k = fi.neg < TP_LBFGS_FLIP ? fi.neg : TP_LBFGS_FLIP;
        int nflip;
        double te = tp_wtime();
        int got = tp_hess_flip(H, o->shift0, k, 1e-6, fw->have ? fw->V : NULL, fw->ev, fw->V, &nflip, &fi);
        tp_time_add("lbfgs.flip", tp_wtime() - te);
        if (got < 0) return -got;
        st->nfactor++;
        fw->have = got > 0;
        tp_log(2, "  lbfgs: flipped %d of %d negative eigenvalues (lowest %.3e): P %s\n", nflip, k,
               got > 0 ? fw->ev[0] : NAN, fi.posdef ? "definite" : "not definite");
        if (fi.posdef) { *mu = 0; return TP_OK; }
    }
    if ((rc = tp_shift_until_definite(H, m, o->shift0, *mu, mu, st)) != TP_OK) return rc;
    if (!o->flip) {
        const int stuck = mu_was > 0 && *mu >= mu_was; /* the search down found no lower shift */
        keep->gap = stuck && keep->gap ? 2 * keep->gap : 1;
        if (keep->gap > TP_LBFGS_KEEP_MAX) keep->gap = TP_LBFGS_KEEP_MAX;
        keep->wait = keep->gap;
    }
    return TP_OK;
}

int tp_lbfgs(tp_model *M, tp_hess *H, double *x, const tp_solve_opts *o, tp_solve_stats *st)
{
    const tp_mesh *m = tp_model_mesh(M);
    const int n = 3 * m->nv, fv = tp_hess_fixed_vertex(H);
    pairs p = { .n = n };
    flip_work fw = { 0 };
    if (o->flip) fw.V = tp_malloc(sizeof(double) * n * TP_LBFGS_FLIP);
    p.s = tp_malloc(sizeof(double) * n * TP_LBFGS_PAIRS);
    p.y = tp_malloc(sizeof(double) * n * TP_LBFGS_PAIRS);
    double *g = tp_malloc(sizeof(double) * n), *d = tp_malloc(sizeof(double) * n);
    double *xt = tp_malloc(sizeof(double) * n), *gt = tp_malloc(sizeof(double) * n);
    double *xe = tp_malloc(sizeof(double) * n), *ge = tp_malloc(sizeof(double) * n);
    int rc = TP_OK;
    if (!p.s || !p.y || !g || !d || !xt || !gt || !xe || !ge || (o->flip && !fw.V)) { rc = TP_ERR_NOMEM; goto done; }
    memset(st, 0, sizeof *st);
    double t0 = tp_wtime(), mu = 0;
    tp_lift_probe pb = { 0, 1 }, keep = { 0, 0 };
    double E = tp_model_gradient(M, x, g, NULL);
    st->ngrad++;
    for (int c = 0; c < 3; c++) g[3 * fv + c] = 0;
    st->reason = TP_MAXITER;
    double fs = 0; /* the stopping test's force at x (tp_stop_force; ge is its scratch outside the line search) */
    if ((rc = tp_stop_force(M, o, fv, x, g, ge, &fs)) != TP_OK) goto done;
    st->fstop = fs;
    int since = -1; /* iterations since P was factored; -1: factor now */
    double last_step = 0; /* the last accepted step's RMS per vertex */
    for (int it = 0; it < o->maxiter; it++) {
        double frms = tp_rms_free(g, m->nv, fv, NULL);
        st->energy = E;
        st->frms = frms;
        if (o->stop && *o->stop) { st->reason = TP_INTERRUPTED; break; }
        if (!isfinite(E) || !isfinite(frms)) { st->reason = TP_DIVERGED; break; }
        if (since < 0 || since >= TP_LBFGS_REFRESH) {
            if ((rc = refactor(M, H, x, o, &pb, &keep, &fw, &mu, st)) != TP_OK) break;
            since = 0;
        }
        double ts = tp_wtime();
        if ((rc = direction(H, &p, g, d)) != TP_OK) break;
        double xrms = tp_rms_per_vertex(d, m->nv);
        /* A step ten times the last and longer than a quarter edge is the
         * pairs' doing (a pair of tiny positive curvature amplifies the
         * step along it by P's curvature over its own), not P's: forget
         * them and take P's step. From test_lbfgs's scene, 0.02 R0 off a
         * shallow minimum, a step of 2.4e-2 (doubled) was followed by one
         * of 5.6e4 that the line search accepted, the pressure's work
         * unbounded below once the mesh blew up (E -9e10), and the run
         * died in the shift ladder. */
        if (p.count > 0 && xrms > 10 * last_step && xrms > 0.25 * m->edge_mean) {
            p.count = 0;
            tp_count("lbfgs.long_step_reset", 1);
            if ((rc = direction(H, &p, g, d)) != TP_OK) break;
            xrms = tp_rms_per_vertex(d, m->nv);
        }
        tp_time_add("lbfgs.direction", tp_wtime() - ts);
        double slope = dot(g, d, n);
        if (!(slope < 0) || !isfinite(xrms)) {
            if (since > 0) { /* a stale P: refactor and forget */
                p.count = 0;
                since = -1;
                tp_count("lbfgs.restart", 1);
                continue;
            }
            tp_error_set(TP_ERR_NUMERIC, "lbfgs: step is not a descent direction (g.d = %.3g)", slope);
            rc = TP_ERR_NUMERIC;
            break;
        }
        double tl = tp_wtime(), a, Et, ft;
        const int ok = tp_line_search(M, fv, x, d, E, frms, slope, TP_EXPAND_STEEP, "lbfgs.expanded", &xt, &gt, &xe,
                                      &ge, &a, &Et, &ft, st);
        for (int c = 0; c < 3; c++) gt[3 * fv + c] = 0; /* the fixed vertex does not move */
        tp_time_add("lbfgs.linesearch", tp_wtime() - tl);
        if (!ok) {
            if (since > 0) {
                p.count = 0;
                since = -1;
                tp_count("lbfgs.restart", 1);
                continue;
            }
            st->reason = TP_LINESEARCH_FAILED;
            break;
        }
        remember(&p, x, xt, g, gt);
        memcpy(x, xt, sizeof(double) * n);
        memcpy(g, gt, sizeof(double) * n);
        E = Et;
        since++;
        st->iter = it + 1;
        st->xrms = a * xrms;
        last_step = a * xrms;
        st->energy = E;
        st->frms = ft;
        if (mu > st->shift_max) st->shift_max = mu;
        tp_count("lbfgs.iter", 1);
        const double fs_prev = fs;
        if ((rc = tp_stop_force(M, o, fv, x, g, ge, &fs)) != TP_OK) break;
        st->fstop = fs;
        if (fs < o->ftol && (a * xrms < o->xtol || fs > 0.5 * fs_prev)) {
            st->reason = TP_CONVERGED;
            break;
        }
        tp_log(2, "  lbfgs %4d  E %.15g  frms %.3e  step %.3e  a %.3g  shift %.2g  pairs %d\n", it + 1, E, ft,
               a * xrms, a, mu, p.count);
        if (o->progress) o->progress(o->progress_ctx, it + 1, E, ft);
    }
    /* The fixed vertex's reaction at the final iterate (solve.h). */
    if (!rc) {
        double Ef = tp_model_gradient(M, x, gt, NULL);
        st->ngrad++;
        st->frms = tp_rms_free(gt, m->nv, fv, &st->ffix);
        st->energy = Ef;
    }
    tp_time_add("lbfgs", tp_wtime() - t0);
done:
    free(fw.V);
    free(p.s); free(p.y); free(g); free(d); free(xt); free(gt); free(xe); free(ge);
    return rc;
}
