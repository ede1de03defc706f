/* normal.c - the unit normal of a triangle and its first and second
 * derivatives, as used by the bending hinges and the virtual hands.
 *
 * Triangle (x1, x2, x3), z = (x2 - x1) x (x3 - x1) = x1 x x2 + x2 x x3 + x3 x x1,
 * A = |z|, n = z / A, P = I - n n^T. With e_1 = x3 - x2, e_2 = x1 - x3,
 * e_3 = x2 - x1 (the edge opposite each vertex, cyclically oriented):
 *
 *   dz = sum_a e_a x dx_a = sum_a [e_a]x dx_a,       dn = P dz / A.
 *
 * For f = c . n with c held constant:
 *   df/dz   = g_z = q / A,  q = P c,
 *   d2f/dz2 = H_z = -[(n.c) P + n q^T + q n^T] / A^2   (differentiate q/A: dn
 *             enters through P and through 1/A = 1/|z|),
 *   df/dx_a = [e_a]x^T g_z = g_z x e_a,
 * and since z is bilinear in the vertices its second variation is
 * 2 (dx1 x dx2 + dx2 x dx3 + dx3 x dx1), which contributes to the Hessian
 *   d2f/dx_a dx_b = [e_a]x^T H_z [e_b]x + S_ab,
 *   S_ab = -[g_z]x for (a, b) = (1,2), (2,3), (3,1), +[g_z]x for the reverse
 *   pairs, 0 on the diagonal (from g . (dx1 x dx2) = -dx1^T [g]x dx2).
 * This S term is what a Gauss-Newton Hessian drops; it does not vanish for
 * pre-bent hinges, so it is kept.
 *
 * Failure modes: a zero-area triangle has no normal (tp_tri_geom_make returns
 * 0 and the caller reports it); near-degenerate triangles give derivatives of
 * size 1/A and 1/A^2, finite but large, which is the true behaviour of n.
 */
#include "model/terms.h"

int tp_tri_geom_make(const double *x1, const double *x2, const double *x3, tp_tri_geom *t)
{
    double z[3];
    tp_sub3(x3, x2, t->e[0]);
    tp_sub3(x1, x3, t->e[1]);
    tp_sub3(x2, x1, t->e[2]);
    /* (x2 - x1) x (x3 - x1) = e_3 x (-e_2) = e_2 x e_3: differences only, for round-off */
    tp_cross3(t->e[1], t->e[2], z);
    double A = sqrt(tp_dot3(z, z));
    t->A = A;
    if (!(A > 0) || !isfinite(A)) return 0;
    for (int c = 0; c < 3; c++) t->n[c] = z[c] / A;
    return 1;
}

void tp_tri_dn(const tp_tri_geom *t, int a, double J[9])
{
    /* P [e]x = [e]x - n (n^T [e]x), and n^T [e]x = (n x e)^T */
    double S[9], ne[3];
    tp_skew3(t->e[a], S);
    tp_cross3(t->n, t->e[a], ne);
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) J[3 * r + c] = (S[3 * r + c] - t->n[r] * ne[c]) / t->A;
}

void tp_tri_grad_cn(const tp_tri_geom *t, const double c[3], double s, double g[3][3])
{
    double nc = tp_dot3(t->n, c), w[3], gw[3];
    for (int k = 0; k < 3; k++) w[k] = (c[k] - nc * t->n[k]) / t->A;
    for (int a = 0; a < 3; a++) {
        tp_cross3(w, t->e[a], gw);
        for (int k = 0; k < 3; k++) g[a][k] += s * gw[k];
    }
}

void tp_tri_hess_cn(const tp_tri_geom *t, const double c[3], double s, const int loc[3],
                    double *Hl, int ld)
{
    const double *n = t->n;
    double nc = tp_dot3(n, c), q[3], gz[3], Hz[9], G[9];
    double A2 = t->A * t->A;
    for (int k = 0; k < 3; k++) {
        q[k] = c[k] - nc * n[k];
        gz[k] = q[k] / t->A;
    }
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 3; k++)
            Hz[3 * r + k] = -(nc * ((r == k) - n[r] * n[k]) + n[r] * q[k] + q[r] * n[k]) / A2;
    tp_skew3(gz, G);

    double Se[3][9], T[3][9];
    for (int a = 0; a < 3; a++) {
        tp_skew3(t->e[a], Se[a]);
        tp_mul33(Hz, Se[a], T[a]); /* H_z [e_a]x */
    }
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) {
            double B[9];
            tp_mul33tn(Se[a], T[b], B); /* [e_a]x^T H_z [e_b]x */
            double sg = (b == (a + 1) % 3) ? -1.0 : (a == (b + 1) % 3) ? 1.0 : 0.0;
            double *dst = Hl + (size_t)(3 * loc[a]) * ld + 3 * loc[b];
            for (int r = 0; r < 3; r++)
                for (int k = 0; k < 3; k++)
                    dst[r * ld + k] += s * (B[3 * r + k] + sg * G[3 * r + k]);
        }
}

void tp_scatter_local(double *blocks, const int *blk, const int *v, int nloc, const double *Hl)
{
    int ld = 3 * nloc, idx = nloc;
    for (int P = 0; P < nloc; P++) {
        double *B = blocks + 9 * (size_t)blk[P];
        const double *src = Hl + (size_t)(3 * P) * ld + 3 * P;
        for (int r = 0; r < 3; r++)
            for (int k = 0; k < 3; k++) B[3 * r + k] += src[r * ld + k];
    }
    for (int P = 0; P < nloc; P++)
        for (int Q = P + 1; Q < nloc; Q++) {
            double *B = blocks + 9 * (size_t)blk[idx++];
            /* the stored block has the smaller vertex as its row */
            int a = v[P] < v[Q] ? P : Q, b = v[P] < v[Q] ? Q : P;
            const double *src = Hl + (size_t)(3 * a) * ld + 3 * b;
            for (int r = 0; r < 3; r++)
                for (int k = 0; k < 3; k++) B[3 * r + k] += src[r * ld + k];
        }
}
