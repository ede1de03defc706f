/* bend.c - the hinges: E_b = sum_h kb_h (1 - na . nb).
 *
 * Hinge h: edge (i, j) shared by a = (i, j, k) and b = (j, i, l) (mesh.h).
 * kb_h = kb (body), kb lid_factor (lid), and for the rim fold kb if rim_stiff
 * else 0; hinges with kb_h = 0 are skipped entirely.
 *
 * With Ja = dna/dx, Jb = dnb/dx (normal.c):
 *   grad = -kb_h (Ja^T nb + Jb^T na),
 *   Hess = -kb_h (Ja^T Jb + Jb^T Ja + d2(na . c)|_{c = nb} + d2(nb . c)|_{c = na}).
 * The last two terms (each normal's second derivative contracted with the
 * other normal) are kept: the hinges of a tube are bent at rest, so they are
 * not small, and Newton needs the exact matrix. A single hinge's 12x12 block
 * may be indefinite even at a stable state; only the assembled sum matters.
 *
 * Failure modes: a zero-area triangle in an active hinge (TP_ERR_NUMERIC).
 */
#include "model/terms.h"

static double hinge_k(const tp_model *M, int h)
{
    const tp_model_params *p = &M->par;
    switch (M->m->hinge_kind[h]) {
    case TP_HINGE_LID: return p->kb * p->lid_factor;
    case TP_HINGE_RIM: return p->rim_stiff ? p->kb : 0.0;
    default: return p->kb;
    }
}

/* The two triangles of hinge h; 0 if either is degenerate. */
static int hinge_geom(const tp_mesh *m, const double *x, int h, tp_tri_geom *ta, tp_tri_geom *tb)
{
    const int *v = m->hinge + 4 * h; /* i, j, k, l */
    const double *xi = x + 3 * v[0], *xj = x + 3 * v[1], *xk = x + 3 * v[2], *xl = x + 3 * v[3];
    return tp_tri_geom_make(xi, xj, xk, ta) & tp_tri_geom_make(xj, xi, xl, tb);
}

int tp_bend_energy(tp_model *M, const double *x, double *E)
{
    const tp_mesh *m = M->m;
    int bad = INT_MAX;
#pragma omp parallel for schedule(static) reduction(min : bad)
    for (int h = 0; h < m->nh; h++) {
        const double kh = hinge_k(M, h);
        tp_tri_geom ta, tb;
        M->ework[h] = 0;
        if (kh == 0) continue;
        if (!hinge_geom(m, x, h, &ta, &tb)) {
            bad = h < bad ? h : bad;
            continue;
        }
        M->ework[h] = kh * (1.0 - tp_dot3(ta.n, tb.n));
    }
    if (bad != INT_MAX) return tp_model_bad("bend", "hinge", bad);
    *E = tp_model_sum(M, M->ework, m->nh);
    return TP_OK;
}

int tp_bend_grad(tp_model *M, const double *x, double *g, double *E)
{
    const tp_mesh *m = M->m;
    const tp_colour *C = &M->ch;
    int bad = INT_MAX;
#pragma omp parallel reduction(min : bad)
    for (int c = 0; c < C->ncolour; c++) {
#pragma omp for schedule(static)
        for (int q = C->cptr[c]; q < C->cptr[c + 1]; q++) {
            const int h = C->order[q];
            const int *v = m->hinge + 4 * h;
            const double kh = hinge_k(M, h);
            tp_tri_geom ta, tb;
            M->ework[h] = 0;
            if (kh == 0) continue;
            if (!hinge_geom(m, x, h, &ta, &tb)) {
                bad = h < bad ? h : bad;
                continue;
            }
            double ga[3][3] = {{0}}, gb[3][3] = {{0}};
            tp_tri_grad_cn(&ta, tb.n, -kh, ga); /* on i, j, k */
            tp_tri_grad_cn(&tb, ta.n, -kh, gb); /* on j, i, l */
            for (int k = 0; k < 3; k++) {
                g[3 * v[0] + k] += ga[0][k] + gb[1][k];
                g[3 * v[1] + k] += ga[1][k] + gb[0][k];
                g[3 * v[2] + k] += ga[2][k];
                g[3 * v[3] + k] += gb[2][k];
            }
            M->ework[h] = kh * (1.0 - tp_dot3(ta.n, tb.n));
        }
    }
    if (bad != INT_MAX) return tp_model_bad("bend", "hinge", bad);
    *E = tp_model_sum(M, M->ework, m->nh);
    return TP_OK;
}

int tp_bend_hess(tp_model *M, const double *x, double *blocks)
{
    static const int loca[3] = {0, 1, 2}, locb[3] = {1, 0, 3};
    const tp_mesh *m = M->m;
    const tp_colour *C = &M->ch;
    int bad = INT_MAX;
#pragma omp parallel reduction(min : bad)
    for (int c = 0; c < C->ncolour; c++) {
#pragma omp for schedule(static)
        for (int q = C->cptr[c]; q < C->cptr[c + 1]; q++) {
            const int h = C->order[q];
            const double kh = hinge_k(M, h);
            tp_tri_geom ta, tb;
            if (kh == 0) continue;
            if (!hinge_geom(m, x, h, &ta, &tb)) {
                bad = h < bad ? h : bad;
                continue;
            }
            double Hl[144] = {0}, Ma[3][9], Mb[3][9];
            for (int a = 0; a < 3; a++) {
                tp_tri_dn(&ta, a, Ma[a]);
                tp_tri_dn(&tb, a, Mb[a]);
            }
            /* -kb (Ja^T Jb + Jb^T Ja): the (P, Q) block and its transpose */
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++) {
                    double B[9];
                    tp_mul33tn(Ma[a], Mb[b], B);
                    int P = loca[a], Q = locb[b];
                    for (int r = 0; r < 3; r++)
                        for (int k = 0; k < 3; k++) {
                            Hl[(3 * P + r) * 12 + 3 * Q + k] -= kh * B[3 * r + k];
                            Hl[(3 * Q + k) * 12 + 3 * P + r] -= kh * B[3 * r + k];
                        }
                }
            tp_tri_hess_cn(&ta, tb.n, -kh, loca, Hl, 12);
            tp_tri_hess_cn(&tb, ta.n, -kh, locb, Hl, 12);
            double s = 0;
            for (int k = 0; k < 144; k++) s += Hl[k];
            if (!isfinite(s)) {
                bad = h < bad ? h : bad;
                continue;
            }
            tp_scatter_local(blocks, M->hblk + 10 * h, m->hinge + 4 * h, 4, Hl);
        }
    }
    if (bad != INT_MAX) return tp_model_bad("bend", "hinge", bad);
    return TP_OK;
}
