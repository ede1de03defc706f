/* hands.c - the virtual hands: E_tau = ktau sum_{lid triangles t} (1 - n_t . n0).
 *
 * Targets (model.h): n0_left = (0, -sin theta, -cos theta), n0_right =
 * (0, -sin theta, cos theta); at theta = 0 they are the outward lid normals.
 *   grad = -ktau dn^T n0            (normal.c, c = n0),
 *   Hess = -ktau d2(n . c)|_{c = n0}  (exact second derivative of the unit normal),
 *   dE/dtheta = -ktau sum n . dn0/dtheta, d(grad)/dtheta = -ktau dn^T dn0/dtheta.
 * E_tau is the only term that depends on theta.
 *
 * Failure modes: a zero-area lid triangle (TP_ERR_NUMERIC).
 */
#include "model/terms.h"

void tp_hands_target(int lid, double theta, double n0[3], double dn0[3])
{
    const double s = sin(theta), c = cos(theta);
    const double sg = lid == 0 ? -1.0 : 1.0; /* the z component points out of the lid */
    n0[0] = 0;
    n0[1] = -s;
    n0[2] = sg * c;
    dn0[0] = 0;
    dn0[1] = -c;
    dn0[2] = -sg * s;
}

static int lid_geom(const tp_model *M, const double *x, int q, tp_tri_geom *t, double n0[3],
                    double dn0[3])
{
    const tp_mesh *m = M->m;
    const int *v = M->lt_vert + 3 * q;
    tp_hands_target(m->tri_lid[M->lt[q]] - 1, M->par.theta, n0, dn0);
    return tp_tri_geom_make(x + 3 * v[0], x + 3 * v[1], x + 3 * v[2], t);
}

int tp_hands_energy(tp_model *M, const double *x, double *E)
{
    const double kt = M->par.ktau;
    int bad = INT_MAX;
#pragma omp parallel for schedule(static) reduction(min : bad)
    for (int q = 0; q < M->nlt; q++) {
        tp_tri_geom t;
        double n0[3], dn0[3];
        M->ework[q] = 0;
        if (!lid_geom(M, x, q, &t, n0, dn0)) {
            bad = M->lt[q] < bad ? M->lt[q] : bad;
            continue;
        }
        M->ework[q] = kt * (1.0 - tp_dot3(t.n, n0));
    }
    if (bad != INT_MAX) return tp_model_bad("hands", "triangle", bad);
    *E = tp_model_sum(M, M->ework, M->nlt);
    return TP_OK;
}

/* g += s grad(n . n0) (use_dn0 = 0) or s grad(n . dn0/dtheta) (use_dn0 = 1),
 * g may be NULL; ework[q] receives n . n0 or n . dn0. */
static int lid_grad(tp_model *M, const double *x, double s, int use_dn0, double *g)
{
    const tp_colour *C = &M->clt;
    int bad = INT_MAX;
#pragma omp parallel reduction(min : bad)
    for (int c = 0; c < C->ncolour; c++) {
#pragma omp for schedule(static)
        for (int p = C->cptr[c]; p < C->cptr[c + 1]; p++) {
            const int q = C->order[p];
            const int *v = M->lt_vert + 3 * q;
            tp_tri_geom t;
            double n0[3], dn0[3], gl[3][3] = {{0}};
            M->ework[q] = 0;
            if (!lid_geom(M, x, q, &t, n0, dn0)) {
                bad = M->lt[q] < bad ? M->lt[q] : bad;
                continue;
            }
            const double *cv = use_dn0 ? dn0 : n0;
            if (g) {
                tp_tri_grad_cn(&t, cv, s, gl);
                for (int a = 0; a < 3; a++)
                    for (int k = 0; k < 3; k++) g[3 * v[a] + k] += gl[a][k];
            }
            M->ework[q] = tp_dot3(t.n, cv);
        }
    }
    if (bad != INT_MAX) return tp_model_bad("hands", "triangle", bad);
    return TP_OK;
}

int tp_hands_grad(tp_model *M, const double *x, double *g, double *E)
{
    const double kt = M->par.ktau;
    int rc = lid_grad(M, x, -kt, 0, g);
    if (rc) return rc;
    /* E = ktau (nlt - sum n . n0), summed per element for determinism */
    for (int q = 0; q < M->nlt; q++) M->ework[q] = kt * (1.0 - M->ework[q]);
    *E = tp_model_sum(M, M->ework, M->nlt);
    return TP_OK;
}

/* dg (may be NULL) += d(grad)/dtheta; *dE = dE/dtheta. */
int tp_hands_dtheta(tp_model *M, const double *x, double *dE, double *dg)
{
    const double kt = M->par.ktau;
    int rc = lid_grad(M, x, -kt, 1, dg);
    if (rc) return rc;
    *dE = -kt * tp_model_sum(M, M->ework, M->nlt);
    return TP_OK;
}

int tp_hands_hess(tp_model *M, const double *x, double *blocks)
{
    static const int loc[3] = {0, 1, 2};
    const tp_colour *C = &M->clt;
    const double kt = M->par.ktau;
    int bad = INT_MAX;
#pragma omp parallel reduction(min : bad)
    for (int c = 0; c < C->ncolour; c++) {
#pragma omp for schedule(static)
        for (int p = C->cptr[c]; p < C->cptr[c + 1]; p++) {
            const int q = C->order[p];
            tp_tri_geom t;
            double n0[3], dn0[3], Hl[81] = {0};
            if (!lid_geom(M, x, q, &t, n0, dn0)) {
                bad = M->lt[q] < bad ? M->lt[q] : bad;
                continue;
            }
            tp_tri_hess_cn(&t, n0, -kt, loc, Hl, 9);
            double s = 0;
            for (int k = 0; k < 81; k++) s += Hl[k];
            if (!isfinite(s)) {
                bad = M->lt[q] < bad ? M->lt[q] : bad;
                continue;
            }
            tp_scatter_local(blocks, M->tblk + 6 * M->lt[q], M->lt_vert + 3 * q, 3, Hl);
        }
    }
    if (bad != INT_MAX) return tp_model_bad("hands", "triangle", bad);
    return TP_OK;
}
