/* nlcg.c - Polak-Ribiere+ nonlinear conjugate gradients (the paper's and the
 * reference code's method), kept as a relaxation step (branch switching) and
 * as the baseline that Newton is measured against.
 *
 *   d_0 = -g_0,  x_{k+1} = x_k + a_k d_k,
 *   beta = max(0, g_{k+1}.(g_{k+1} - g_k) / g_k.g_k),  d_{k+1} = -g_{k+1} + beta d_k
 * restarted (beta = 0) every n iterations and whenever d is not a descent
 * direction. The step a_k comes from a secant iteration on the directional
 * derivative phi'(a) = g(x + a d).d, which needs gradients only (as in the
 * reference code); it stops when |phi'(a)| <= 0.1 |phi'(0)| (a strong-Wolfe-
 * like curvature condition) or after 12 secant steps. A secant step that
 * leaves the bracket or is not finite is replaced by bisection or by an
 * expansion of at most 4x.
 *
 * Stopping: the same criteria as Newton (solve.h). CG converges linearly
 * at a rate set by the condition number of the Hessian, which for a thin
 * shell grows like (edge)^-4 alpha^-2: it is expected to hit maxiter on fine
 * meshes at tight tolerances, and reports TP_MAXITER then.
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

/* g at x + a d into gt with the fixed vertex's entries zeroed (the RMS
 * force is over the free vertices, solve.h); returns phi'(a). */
static double dphi(tp_model *M, int fv, const double *x, const double *d, double a, double *xt,
                   double *gt, int n, tp_solve_stats *st)
{
    for (int i = 0; i < n; i++) xt[i] = x[i] + a * d[i];
    (void)tp_model_gradient(M, xt, gt, NULL);
    st->ngrad++;
    for (int c = 0; c < 3; c++) gt[3 * fv + c] = 0;
    return dot(gt, d, n);
}

int tp_nlcg(tp_model *M, int fv, double *x, const tp_solve_opts *o, tp_solve_stats *st)
{
    const tp_mesh *m = tp_model_mesh(M);
    const int n = 3 * m->nv;
    double *g = tp_malloc(sizeof(double) * n), *d = tp_malloc(sizeof(double) * n);
    double *xt = tp_malloc(sizeof(double) * n), *gt = tp_malloc(sizeof(double) * n);
    if (!g || !d || !xt || !gt) { free(g); free(d); free(xt); free(gt); return TP_ERR_NOMEM; }
    memset(st, 0, sizeof *st);
    double t0 = tp_wtime();
    (void)tp_model_gradient(M, x, g, NULL);
    st->ngrad++;
    double fr = tp_rms_free(g, m->nv, fv, NULL);
    for (int c = 0; c < 3; c++) g[3 * fv + c] = 0;
    for (int i = 0; i < n; i++) d[i] = -g[i];
    double gg = dot(g, g, n);
    /* First trial step: move the fastest vertex by a hundredth of an edge. */
    double dmax = 0;
    for (int i = 0; i < n; i++) dmax = fmax(dmax, fabs(d[i]));
    double a_prev = dmax > 0 ? 0.01 * m->edge_mean / dmax : 0, slope_prev = -gg;
    st->reason = TP_MAXITER;
    int since_restart = 0;
    for (int it = 0; it < o->maxiter; it++) {
        st->frms = fr;
        if (!isfinite(fr)) { st->reason = TP_DIVERGED; break; }
        if (o->stop && *o->stop) { st->reason = TP_INTERRUPTED; break; }
        double s0 = dot(g, d, n);
        if (s0 >= 0) { /* not a descent direction: restart */
            for (int i = 0; i < n; i++) d[i] = -g[i];
            s0 = -gg;
            since_restart = 0;
            tp_count("nlcg.restart", 1);
        }
        if (s0 == 0) { st->reason = TP_CONVERGED; break; }
        /* Secant line search on phi'(a). */
        double a0 = 0, p0 = s0;
        double a1 = a_prev * slope_prev / s0;
        if (!(a1 > 0) || !isfinite(a1)) a1 = a_prev > 0 ? a_prev : 1e-6;
        double p1 = dphi(M, fv, x, d, a1, xt, gt, n, st);
        double lo = 0, hi = INFINITY; /* bracket of the root of phi' */
        for (int ls = 0; ls < 12 && isfinite(p1) && fabs(p1) > 0.1 * fabs(s0); ls++) {
            if (p1 < 0) lo = a1; else hi = a1;
            double a2 = a1 - p1 * (a1 - a0) / (p1 - p0);
            if (!isfinite(a2) || a2 <= lo || a2 >= hi)
                a2 = isfinite(hi) ? 0.5 * (lo + hi) : 4 * a1;
            a2 = fmin(a2, isfinite(hi) ? hi : 4 * a1);
            a0 = a1; p0 = p1;
            a1 = a2;
            p1 = dphi(M, fv, x, d, a1, xt, gt, n, st);
            st->nls++;
        }
        if (!isfinite(p1)) { st->reason = TP_LINESEARCH_FAILED; break; }
        /* xt, gt hold x + a1 d and its gradient. */
        double step = 0;
        for (int i = 0; i < n; i++) step += a1 * a1 * d[i] * d[i];
        step = sqrt(step / m->nv);
        double ggn = dot(gt, gt, n), ggmix = dot(gt, g, n);
        double beta = fmax(0.0, (ggn - ggmix) / gg);
        if (++since_restart >= n) { beta = 0; since_restart = 0; }
        memcpy(x, xt, sizeof(double) * n);
        memcpy(g, gt, sizeof(double) * n);
        for (int i = 0; i < n; i++) d[i] = -g[i] + beta * d[i];
        gg = ggn;
        fr = sqrt(ggn / m->nv);
        a_prev = a1;
        slope_prev = s0;
        st->iter = it + 1;
        st->xrms = step;
        tp_count("nlcg.iter", 1);
        if (fr < o->ftol && step < o->xtol) { st->reason = TP_CONVERGED; break; }
    }
    /* The energy of the final iterate, its force and the fixed vertex's
     * reaction (solve.h). */
    st->energy = tp_model_gradient(M, x, gt, NULL);
    st->frms = tp_rms_free(gt, m->nv, fv, &st->ffix);
    tp_time_add("nlcg", tp_wtime() - t0);
    free(g); free(d); free(xt); free(gt);
    return TP_OK;
}
