/* cm.c - lid alignment: E_cm = kcm/2 [(Cx_l - Cx_r)^2 + (Cy_l - Cy_r)^2].
 *
 * C = mean of a lid's vertices (rim included). Both differences are linear in
 * x: d_x = a_x . x with a_x = 1/n_l on the x-coordinates of the left lid's
 * vertices and -1/n_r on the right's (a_y likewise on y). Hence
 *   grad = kcm (d_x a_x + d_y a_y),   Hess = kcm (a_x a_x^T + a_y a_y^T),
 * a rank-2 matrix coupling every lid vertex with every other. It is never
 * assembled: it goes to the Hessian as two low-rank terms (linalg.h).
 * The work is O(lid vertices), done serially (deterministic by construction).
 *
 * Failure modes: a mesh without lid vertices (rejected at model creation when
 * the term is active, and again here), non-finite positions (TP_ERR_NUMERIC).
 */
#include "model/terms.h"

#include <string.h>

static int lid_diff(const tp_model *M, const double *x, double d[2])
{
    const tp_mesh *m = M->m;
    double C[2][2] = {{0, 0}, {0, 0}};
    for (int s = 0; s < 2; s++) {
        if (m->nlid_vert[s] <= 0) {
            tp_error_set(TP_ERR_INPUT, "cm: the %s lid has no vertices", s ? "right" : "left");
            return TP_ERR_INPUT;
        }
        for (int q = 0; q < m->nlid_vert[s]; q++) {
            const int v = m->lid_vert[s][q];
            C[s][0] += x[3 * v];
            C[s][1] += x[3 * v + 1];
        }
        C[s][0] /= m->nlid_vert[s];
        C[s][1] /= m->nlid_vert[s];
    }
    d[0] = C[0][0] - C[1][0];
    d[1] = C[0][1] - C[1][1];
    if (!isfinite(d[0]) || !isfinite(d[1])) {
        tp_error_set(TP_ERR_NUMERIC, "cm: non-finite lid centre of mass");
        return TP_ERR_NUMERIC;
    }
    return TP_OK;
}

int tp_cm_energy(tp_model *M, const double *x, double *E)
{
    double d[2];
    int rc = lid_diff(M, x, d);
    if (rc) return rc;
    *E = 0.5 * M->par.kcm * (d[0] * d[0] + d[1] * d[1]);
    return TP_OK;
}

int tp_cm_grad(tp_model *M, const double *x, double *g, double *E)
{
    const tp_mesh *m = M->m;
    double d[2];
    int rc = lid_diff(M, x, d);
    if (rc) return rc;
    const double k = M->par.kcm;
    for (int s = 0; s < 2; s++) {
        const double w = (s ? -k : k) / m->nlid_vert[s];
        for (int q = 0; q < m->nlid_vert[s]; q++) {
            const int v = m->lid_vert[s][q];
            g[3 * v] += w * d[0];
            g[3 * v + 1] += w * d[1];
        }
    }
    *E = 0.5 * k * (d[0] * d[0] + d[1] * d[1]);
    return TP_OK;
}

int tp_cm_hess(tp_model *M, tp_hess *H)
{
    const tp_mesh *m = M->m;
    if (M->par.kcm == 0) return TP_OK; /* a zero low-rank weight would break SMW (1/c) */
    for (int dir = 0; dir < 2; dir++) {
        memset(M->vec, 0, sizeof *M->vec * 3 * (size_t)m->nv);
        for (int s = 0; s < 2; s++) {
            if (m->nlid_vert[s] <= 0) {
                tp_error_set(TP_ERR_INPUT, "cm: the %s lid has no vertices", s ? "right" : "left");
                return TP_ERR_INPUT;
            }
            const double w = (s ? -1.0 : 1.0) / m->nlid_vert[s];
            for (int q = 0; q < m->nlid_vert[s]; q++) M->vec[3 * m->lid_vert[s][q] + dir] = w;
        }
        int rc = tp_hess_add_lowrank(H, M->vec, M->par.kcm, 0);
        if (rc) return rc;
    }
    return TP_OK;
}
