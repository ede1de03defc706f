/* stretch.c - the springs: E_s = ks/2 sum_e w_e (l_e - l0_e)^2.
 *
 * l = |xi - xj|, u = (xi - xj) / l; w_e = lid_factor for an edge whose two
 * triangles both belong to a lid, 1 otherwise (body and rim edges).
 *   dE/dxi = ks w (l - l0) u = -dE/dxj,
 *   K = d2E/dxi2 = ks w [u u^T + (1 - l0/l)(I - u u^T)]
 *     = ks w [(l0/l) u u^T + (1 - l0/l) I],   blocks [[K, -K], [-K, K]].
 * The transverse part (1 - l0/l) is negative under compression: K is then
 * indefinite, which is physics (the assembled matrix decides stability).
 *
 * Failure modes: a zero-length edge has no direction u; the gradient and the
 * Hessian report it (TP_ERR_NUMERIC). Edges with w = 0 are skipped.
 */
#include "model/terms.h"

static double edge_weight(const tp_model *M, int e)
{
    return M->edge_lid[e] ? M->par.lid_factor : 1.0;
}

int tp_stretch_energy(tp_model *M, const double *x, double *E)
{
    const tp_mesh *m = M->m;
    const double ks = M->par.ks;
    int bad = INT_MAX;
#pragma omp parallel for schedule(static) reduction(min : bad)
    for (int e = 0; e < m->ne; e++) {
        const int i = m->edge[2 * e], j = m->edge[2 * e + 1];
        double d[3];
        tp_sub3(x + 3 * i, x + 3 * j, d);
        const double w = ks * edge_weight(M, e);
        double dl = sqrt(tp_dot3(d, d)) - m->l0[e];
        double v = 0.5 * w * dl * dl; /* the same expression as in the gradient: bitwise equal E */
        if (!isfinite(v)) bad = e < bad ? e : bad;
        M->ework[e] = v;
    }
    if (bad != INT_MAX) return tp_model_bad("stretch", "edge", bad);
    *E = tp_model_sum(M, M->ework, m->ne);
    return TP_OK;
}

int tp_stretch_grad(tp_model *M, const double *x, double *g, double *E)
{
    const tp_mesh *m = M->m;
    const tp_colour *C = &M->ce;
    const double ks = M->par.ks;
    int bad = INT_MAX;
#pragma omp parallel reduction(min : bad)
    for (int c = 0; c < C->ncolour; c++) {
#pragma omp for schedule(static)
        for (int q = C->cptr[c]; q < C->cptr[c + 1]; q++) {
            const int e = C->order[q], i = m->edge[2 * e], j = m->edge[2 * e + 1];
            const double w = ks * edge_weight(M, e);
            M->ework[e] = 0;
            if (w == 0) continue;
            double d[3];
            tp_sub3(x + 3 * i, x + 3 * j, d);
            double l = sqrt(tp_dot3(d, d)), dl = l - m->l0[e];
            double f = w * dl / l; /* force magnitude over l: f d = ks w (l - l0) u */
            if (!(l > 0) || !isfinite(f)) {
                bad = e < bad ? e : bad;
                continue;
            }
            for (int k = 0; k < 3; k++) {
                g[3 * i + k] += f * d[k];
                g[3 * j + k] -= f * d[k];
            }
            M->ework[e] = 0.5 * w * dl * dl;
        }
    }
    if (bad != INT_MAX) return tp_model_bad("stretch", "edge", bad);
    *E = tp_model_sum(M, M->ework, m->ne);
    return TP_OK;
}

int tp_stretch_hess(tp_model *M, const double *x, double *blocks)
{
    const tp_mesh *m = M->m;
    const tp_colour *C = &M->ce;
    const double ks = M->par.ks;
    int bad = INT_MAX;
#pragma omp parallel reduction(min : bad)
    for (int c = 0; c < C->ncolour; c++) {
#pragma omp for schedule(static)
        for (int q = C->cptr[c]; q < C->cptr[c + 1]; q++) {
            const int e = C->order[q], i = m->edge[2 * e], j = m->edge[2 * e + 1];
            const double w = ks * edge_weight(M, e);
            if (w == 0) continue;
            double d[3];
            tp_sub3(x + 3 * i, x + 3 * j, d);
            double l = sqrt(tp_dot3(d, d));
            double r = m->l0[e] / l; /* l0 / l */
            if (!(l > 0) || !isfinite(r)) {
                bad = e < bad ? e : bad;
                continue;
            }
            double K[9];
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++)
                    K[3 * a + b] = w * (r * d[a] * d[b] / (l * l) + (a == b ? 1.0 - r : 0.0));
            double *Bii = blocks + 9 * (size_t)M->eblk[3 * e];
            double *Bjj = blocks + 9 * (size_t)M->eblk[3 * e + 1];
            double *Bij = blocks + 9 * (size_t)M->eblk[3 * e + 2];
            for (int k = 0; k < 9; k++) {
                Bii[k] += K[k];
                Bjj[k] += K[k];
                Bij[k] -= K[k];
            }
        }
    }
    if (bad != INT_MAX) return tp_model_bad("stretch", "edge", bad);
    return TP_OK;
}
