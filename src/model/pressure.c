/* pressure.c - the enclosed volume V and the pressure term -p V.
 *
 * V = 1/6 sum_t y1 . (y2 x y3) over all triangles (oriented outward, mesh.h),
 * y = x - c. For a closed surface V does not depend on c, so V(x) = V_c(x)
 * identically in x for any fixed c: the gradient and Hessian of the true V are
 * those of V_c at fixed c, and c is taken as the centroid of x only to keep the
 * triple products small (round-off). Per triangle (1, 2, 3):
 *   dV/dy1 = (y2 x y3)/6 (cyclically),
 *   d2V/dy1 dy2 = -[y3]x / 6, d2V/dy2 dy3 = -[y1]x / 6, d2V/dy3 dy1 = -[y2]x / 6,
 *   (from y3 . (y1 x y2) = -y1^T [y3]x y2), the reverse pairs the transposes
 *   (+[.]x / 6), diagonal blocks zero.
 * Summed over the two triangles of an edge, the c-dependence of the blocks
 * cancels; translation invariance of the assembled V needs the whole closed
 * surface, lids included.
 *
 * Failure modes: non-finite positions give a non-finite V (TP_ERR_NUMERIC).
 * V may be negative for an inverted surface; that is a state, not an error.
 */
#include "model/terms.h"

static void centroid(const tp_mesh *m, const double *x, double c[3])
{
    double s[3] = {0, 0, 0};
    for (int v = 0; v < m->nv; v++)
        for (int k = 0; k < 3; k++) s[k] += x[3 * v + k];
    for (int k = 0; k < 3; k++) c[k] = s[k] / m->nv;
}

int tp_volume(tp_model *M, const double *x, double *V)
{
    const tp_mesh *m = M->m;
    double c[3];
    centroid(m, x, c);
    int bad = INT_MAX;
#pragma omp parallel for schedule(static) reduction(min : bad)
    for (int t = 0; t < m->nt; t++) {
        const int *v = m->tri + 3 * t;
        double y[3][3], yx[3];
        for (int a = 0; a < 3; a++) tp_sub3(x + 3 * v[a], c, y[a]);
        tp_cross3(y[1], y[2], yx);
        double vt = tp_dot3(y[0], yx) / 6.0;
        if (!isfinite(vt)) bad = t < bad ? t : bad;
        M->ework[t] = vt;
    }
    if (bad != INT_MAX) return tp_model_bad("pressure", "triangle", bad);
    *V = tp_model_sum(M, M->ework, m->nt);
    return TP_OK;
}

int tp_volume_grad(tp_model *M, const double *x, double s, double *g, double *V)
{
    const tp_mesh *m = M->m;
    const tp_colour *C = &M->ct;
    double c[3];
    centroid(m, x, c);
    int bad = INT_MAX;
#pragma omp parallel reduction(min : bad)
    for (int col = 0; col < C->ncolour; col++) {
#pragma omp for schedule(static)
        for (int q = C->cptr[col]; q < C->cptr[col + 1]; q++) {
            const int t = C->order[q];
            const int *v = m->tri + 3 * t;
            double y[3][3], gx[3][3];
            for (int a = 0; a < 3; a++) tp_sub3(x + 3 * v[a], c, y[a]);
            for (int a = 0; a < 3; a++) tp_cross3(y[(a + 1) % 3], y[(a + 2) % 3], gx[a]);
            double vt = tp_dot3(y[0], gx[0]) / 6.0;
            if (!isfinite(vt)) {
                bad = t < bad ? t : bad;
                continue;
            }
            for (int a = 0; a < 3; a++)
                for (int k = 0; k < 3; k++) g[3 * v[a] + k] += s * gx[a][k] / 6.0;
            M->ework[t] = vt;
        }
    }
    if (bad != INT_MAX) return tp_model_bad("pressure", "triangle", bad);
    *V = tp_model_sum(M, M->ework, m->nt);
    return TP_OK;
}

int tp_pressure_hess(tp_model *M, const double *x, double *blocks)
{
    const tp_mesh *m = M->m;
    const tp_colour *C = &M->ct;
    const double s = -M->par.p / 6.0;
    double c[3];
    centroid(m, x, c);
    int bad = INT_MAX;
#pragma omp parallel reduction(min : bad)
    for (int col = 0; col < C->ncolour; col++) {
#pragma omp for schedule(static)
        for (int q = C->cptr[col]; q < C->cptr[col + 1]; q++) {
            const int t = C->order[q];
            const int *v = m->tri + 3 * t;
            double y[3][3], Hl[81] = {0};
            for (int a = 0; a < 3; a++) tp_sub3(x + 3 * v[a], c, y[a]);
            for (int a = 0; a < 3; a++) {
                /* pair (a, a+1) gets -[y_{a+2}]x, (a+1, a) its transpose */
                int b = (a + 1) % 3;
                double S[9];
                tp_skew3(y[(a + 2) % 3], S);
                for (int r = 0; r < 3; r++)
                    for (int k = 0; k < 3; k++) {
                        Hl[(3 * a + r) * 9 + 3 * b + k] -= s * S[3 * r + k];
                        Hl[(3 * b + k) * 9 + 3 * a + r] -= s * S[3 * r + k];
                    }
            }
            double sum = 0;
            for (int k = 0; k < 81; k++) sum += fabs(Hl[k]);
            if (!isfinite(sum)) {
                bad = t < bad ? t : bad;
                continue;
            }
            tp_scatter_local(blocks, M->tblk + 6 * t, v, 3, Hl);
        }
    }
    if (bad != INT_MAX) return tp_model_bad("pressure", "triangle", bad);
    return TP_OK;
}
