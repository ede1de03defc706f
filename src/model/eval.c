/* eval.c - evaluation of the model: energy, gradient and Hessian dispatch
 * over the active terms with their counters and timers, the Hessian
 * block-index cache, and the derivatives with respect to the loads.
 *
 * The terms are summed in a fixed order (stretch, bend, pressure, hands, cm),
 * each term's value itself being a deterministic sum (terms.h), so E is
 * bitwise the same for any thread count, and tp_model_energy and
 * tp_model_gradient return bitwise the same E (line searches compare them).
 *
 * Failure modes: a degenerate element or a non-finite result is reported
 * (TP_ERR_NUMERIC): the energy functions then return NaN *with* the error
 * set, tp_model_hessian returns the code, and the load derivatives fill NaN.
 * A Hessian pattern lacking a needed block is TP_ERR_INPUT.
 */
#include "model/terms.h"

#include <stdlib.h>
#include <string.h>

/* Sums the terms in a fixed order, reports a failure or a non-finite total. */
static double finish(int rc, const double T[TP_NTERMS], double term[TP_NTERMS])
{
    double E = 0;
    for (int t = 0; t < TP_NTERMS; t++) E += T[t];
    if (term) memcpy(term, T, sizeof(double) * TP_NTERMS);
    if (rc) return NAN;
    if (!isfinite(E)) {
        tp_error_set(TP_ERR_NUMERIC, "model: non-finite energy");
        return NAN;
    }
    return E;
}

double tp_model_energy(tp_model *M, const double *x, double term[TP_NTERMS])
{
    const double t0 = tp_wtime();
    double T[TP_NTERMS] = {0};
    int rc = TP_OK;
    for (int t = 0; t < TP_NTERMS && !rc; t++) {
        if (!tp_model_active(M, t)) continue;
        tp_count(tp_model_cnt[0][t], 1);
        switch (t) {
        case TP_TERM_STRETCH: rc = tp_stretch_energy(M, x, &T[t]); break;
        case TP_TERM_BEND: rc = tp_bend_energy(M, x, &T[t]); break;
        case TP_TERM_PRESSURE: {
            double V = 0;
            rc = tp_volume(M, x, &V);
            T[t] = -M->par.p * V;
            break;
        }
        case TP_TERM_HANDS: rc = tp_hands_energy(M, x, &T[t]); break;
        case TP_TERM_CM: rc = tp_cm_energy(M, x, &T[t]); break;
        }
        if (rc) T[t] = NAN;
    }
    double E = finish(rc, T, term);
    tp_time_add("model.energy", tp_wtime() - t0);
    return E;
}

double tp_model_gradient(tp_model *M, const double *x, double *g, double term[TP_NTERMS])
{
    const double t0 = tp_wtime();
    const int n = 3 * M->m->nv;
    double T[TP_NTERMS] = {0};
    int rc = TP_OK;
    memset(g, 0, sizeof *g * (size_t)n);
    for (int t = 0; t < TP_NTERMS && !rc; t++) {
        if (!tp_model_active(M, t)) continue;
        tp_count(tp_model_cnt[1][t], 1);
        switch (t) {
        case TP_TERM_STRETCH: rc = tp_stretch_grad(M, x, g, &T[t]); break;
        case TP_TERM_BEND: rc = tp_bend_grad(M, x, g, &T[t]); break;
        case TP_TERM_PRESSURE: {
            double V = 0;
            rc = tp_volume_grad(M, x, -M->par.p, g, &V);
            T[t] = -M->par.p * V;
            break;
        }
        case TP_TERM_HANDS: rc = tp_hands_grad(M, x, g, &T[t]); break;
        case TP_TERM_CM: rc = tp_cm_grad(M, x, g, &T[t]); break;
        }
        if (rc) T[t] = NAN;
    }
    for (int k = 0; k < n && !rc; k++)
        if (!isfinite(g[k])) {
            tp_error_set(TP_ERR_NUMERIC, "model: non-finite gradient at vertex %d", k / 3);
            rc = TP_ERR_NUMERIC;
        }
    double E = finish(rc, T, term);
    tp_time_add("model.grad", tp_wtime() - t0);
    return E;
}

/* Block indices of every element in H's pattern, cached on H. The spot check
 * catches a different tp_hess that happens to reuse a freed one's address. */
static int block_indices(tp_model *M, const tp_hess *H)
{
    const tp_mesh *m = M->m;
    const int nb = tp_hess_nblocks(H);
    if (M->hc == H && M->hc_nblocks == nb &&
        M->eblk[2] == tp_hess_block_index(H, m->edge[0], m->edge[1]))
        return TP_OK;
    M->hc = NULL;
    if (!M->eblk) M->eblk = tp_malloc(sizeof(int) * 3 * (size_t)m->ne);
    if (!M->tblk) M->tblk = tp_malloc(sizeof(int) * 6 * (size_t)m->nt);
    if (!M->hblk) M->hblk = tp_malloc(sizeof(int) * 10 * ((size_t)m->nh + 1));
    if (!M->eblk || !M->tblk || !M->hblk) return TP_ERR_NOMEM;

    struct { int n, k; const int *v; int *blk; } el[3] = {
        {m->ne, 2, m->edge, M->eblk}, {m->nt, 3, m->tri, M->tblk}, {m->nh, 4, m->hinge, M->hblk}};
    for (int s = 0; s < 3; s++) {
        const int k = el[s].k, nblk = k + k * (k - 1) / 2;
        int bad = INT_MAX;
        /* tp_hess_block_index only reads the pattern: safe to call in parallel */
#pragma omp parallel for schedule(static) reduction(min : bad)
        for (int e = 0; e < el[s].n; e++) {
            const int *v = el[s].v + (size_t)k * e;
            int *blk = el[s].blk + (size_t)nblk * e, q = 0;
            for (int a = 0; a < k; a++) blk[q++] = tp_hess_block_index(H, v[a], v[a]);
            for (int a = 0; a < k; a++)
                for (int b = a + 1; b < k; b++)
                    blk[q++] = tp_hess_block_index(H, v[a] < v[b] ? v[a] : v[b],
                                                   v[a] < v[b] ? v[b] : v[a]);
            for (q = 0; q < nblk; q++)
                if (blk[q] < 0 || blk[q] >= nb) bad = e < bad ? e : bad;
        }
        if (bad != INT_MAX) {
            tp_error_set(TP_ERR_INPUT, "model: Hessian pattern lacks a block of %s %d",
                         s == 0 ? "edge" : s == 1 ? "triangle" : "hinge", bad);
            return TP_ERR_INPUT;
        }
    }
    M->hc = H;
    M->hc_nblocks = nb;
    return TP_OK;
}

int tp_model_hessian(tp_model *M, const double *x, tp_hess *H)
{
    if (!M || !x || !H) {
        tp_error_set(TP_ERR_INPUT, "tp_model_hessian: NULL argument");
        return TP_ERR_INPUT;
    }
    const double t0 = tp_wtime();
    int rc = block_indices(M, H);
    if (!rc) {
        tp_hess_zero(H);
        double *blocks = tp_hess_blocks(H);
        for (int t = 0; t < TP_NTERMS && !rc; t++) {
            if (!tp_model_active(M, t)) continue;
            tp_count(tp_model_cnt[2][t], 1);
            switch (t) {
            case TP_TERM_STRETCH: rc = tp_stretch_hess(M, x, blocks); break;
            case TP_TERM_BEND: rc = tp_bend_hess(M, x, blocks); break;
            case TP_TERM_PRESSURE: rc = tp_pressure_hess(M, x, blocks); break;
            case TP_TERM_HANDS: rc = tp_hands_hess(M, x, blocks); break;
            case TP_TERM_CM: rc = tp_cm_hess(M, H); break;
            }
        }
    }
    if (!rc && M->par.gauge_rotation) rc = tp_model_add_gauge(M, x, H);
    tp_time_add("model.hess", tp_wtime() - t0);
    return rc;
}

static void fill_nan(double *v, int n)
{
    for (int k = 0; k < n; k++) v[k] = NAN;
}

double tp_model_dE_dtheta(tp_model *M, const double *x)
{
    if (!tp_model_active(M, TP_TERM_HANDS)) return 0.0;
    double dE = 0;
    tp_count("model.dtheta", 1);
    if (tp_hands_dtheta(M, x, &dE, NULL)) return NAN;
    if (!isfinite(dE)) {
        tp_error_set(TP_ERR_NUMERIC, "model: non-finite dE/dtheta");
        return NAN;
    }
    return dE;
}

static void check_vec(double *v, int n, const char *what)
{
    for (int k = 0; k < n; k++)
        if (!isfinite(v[k])) {
            tp_error_set(TP_ERR_NUMERIC, "model: non-finite %s at vertex %d", what, k / 3);
            fill_nan(v, n);
            return;
        }
}

void tp_model_dgrad_dtheta(tp_model *M, const double *x, double *dg)
{
    const int n = 3 * M->m->nv;
    double dE;
    memset(dg, 0, sizeof *dg * (size_t)n);
    if (!tp_model_active(M, TP_TERM_HANDS)) return;
    tp_count("model.dtheta", 1);
    if (tp_hands_dtheta(M, x, &dE, dg)) {
        fill_nan(dg, n);
        return;
    }
    check_vec(dg, n, "d(grad)/dtheta");
}

void tp_model_dgrad_dp(tp_model *M, const double *x, double *dg)
{
    const int n = 3 * M->m->nv;
    double V;
    memset(dg, 0, sizeof *dg * (size_t)n);
    tp_count("model.dp", 1);
    /* d(grad E)/dp = -dV/dx whether or not the pressure term is active: it is
     * the derivative of the gradient of E = ... - p V with respect to p. */
    if (tp_volume_grad(M, x, -1.0, dg, &V)) {
        fill_nan(dg, n);
        return;
    }
    check_vec(dg, n, "d(grad)/dp");
}
