/* mirror.c - the tube's mirror symmetry z -> L0 - z.
 *
 * mesh.c builds hoops r and nring-1-r on the same angles and both lids
 * alike, so the reference positions are mirror images to round-off, and the
 * energy (lids and hands turned alike, the fixed vertex on the middle hoop)
 * is invariant under the mirror M: (M x)_v = (x, y, 2 zc - z) of the vertex
 * m(v), zc the mirror plane. A displacement u maps as (M u)_v = (u_x, u_y,
 * -u_z) of m(v).
 *
 * Use: at a bifurcation of a mirror-symmetric state whose critical mode is
 * antisymmetric (M phi = -phi), the two perturbed states x* +- a phi are
 * mirror images, and so is everything relaxed from them: one sign is enough
 * (bend_switch.c). A state near symmetric is made exactly so by its
 * symmetric part (x + M x) / 2, a mode by its antisymmetric part
 * (u - M u) / 2 (tp_mirror_symmetrize, tp_mirror_antisymmetrize; in place,
 * pair by pair).
 * A mode of mixed parity at a symmetric state (an eigenvector of a nearly
 * degenerate pair, one symmetric and one antisymmetric, which the
 * eigen-solver mixes by round-off) is resolved into the part of lower
 * Rayleigh quotient (tp_mirror_resolve), so that the switch's direction
 * does not depend on that round-off.
 *
 * Failure modes: a mesh without the symmetry (a vertex whose mirror point is
 * no vertex within 1e-9 of the mean edge) gives NULL and TP_ERR_INTERNAL;
 * allocation failure NULL and TP_ERR_NOMEM.
 */
#include "mesh/mesh.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct { double z; int v; } zkey;
static int cmp_z(const void *a, const void *b)
{
    const double za = ((const zkey *)a)->z, zb = ((const zkey *)b)->z;
    return (za > zb) - (za < zb);
}

int *tp_mesh_mirror_map(const tp_mesh *m)
{
    const int nv = m->nv;
    const double tol = 1e-9 * m->edge_mean;
    zkey *ord = tp_malloc(sizeof(zkey) * nv);
    int *mir = tp_malloc(sizeof(int) * nv);
    if (!ord || !mir) { free(ord); free(mir); return NULL; }
    for (int v = 0; v < nv; v++) ord[v] = (zkey){ m->x0[3 * v + 2], v };
    qsort(ord, nv, sizeof(zkey), cmp_z);
    for (int v = 0; v < nv; v++) {
        const double *p = m->x0 + 3 * v, zm = m->L0 - p[2];
        /* first vertex in z order at or above zm - tol */
        int lo = 0, hi = nv;
        while (lo < hi) {
            int mid = (lo + hi) / 2;
            if (ord[mid].z < zm - tol) lo = mid + 1;
            else hi = mid;
        }
        mir[v] = -1;
        for (int k = lo; k < nv && ord[k].z <= zm + tol; k++) {
            const double *q = m->x0 + 3 * ord[k].v;
            if (fabs(q[0] - p[0]) <= tol && fabs(q[1] - p[1]) <= tol) { mir[v] = ord[k].v; break; }
        }
        if (mir[v] < 0) {
            tp_error_set(TP_ERR_INTERNAL, "mesh: vertex %d at z = %.17g has no mirror image about z = L0/2", v, p[2]);
            free(ord); free(mir);
            return NULL;
        }
    }
    free(ord);
    return mir;
}

double tp_mirror_defect(const tp_mesh *m, const int *mir, const double *x, int fv)
{
    const double zc = x[3 * fv + 2];
    double ss = 0;
    for (int v = 0; v < m->nv; v++) {
        const double *a = x + 3 * v, *b = x + 3 * mir[v];
        const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - (2 * zc - b[2]);
        ss += dx * dx + dy * dy + dz * dz;
    }
    return sqrt(ss / m->nv) / m->edge_mean;
}

double tp_mirror_parity(const tp_mesh *m, const int *mir, const double *u)
{
    double um = 0, uu = 0;
    for (int v = 0; v < m->nv; v++) {
        const double *a = u + 3 * v, *b = u + 3 * mir[v];
        um += a[0] * b[0] + a[1] * b[1] - a[2] * b[2];
        uu += a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
    }
    return uu > 0 ? um / uu : 0;
}

/* The pair (v, w = m(v)) once: v <= w. A vertex on the plane (v = w) is
 * its own image. */
void tp_mirror_symmetrize(const tp_mesh *m, const int *mir, double *x, int fv)
{
    const double zc = x[3 * fv + 2];
    for (int v = 0; v < m->nv; v++) {
        const int w = mir[v];
        if (w < v) continue;
        double *a = x + 3 * v, *b = x + 3 * w;
        const double sx = 0.5 * (a[0] + b[0]), sy = 0.5 * (a[1] + b[1]), dz = 0.5 * (a[2] - b[2]);
        a[0] = b[0] = sx;
        a[1] = b[1] = sy;
        a[2] = zc + dz;
        b[2] = zc - dz;
    }
}

void tp_mirror_antisymmetrize(const tp_mesh *m, const int *mir, double *u)
{
    for (int v = 0; v < m->nv; v++) {
        const int w = mir[v];
        if (w < v) continue;
        double *a = u + 3 * v, *b = u + 3 * w;
        const double dx = 0.5 * (a[0] - b[0]), dy = 0.5 * (a[1] - b[1]), sz = 0.5 * (a[2] + b[2]);
        a[0] = dx; b[0] = -dx;
        a[1] = dy; b[1] = -dy;
        a[2] = b[2] = sz;
    }
}

static double dot(const double *a, const double *b, int n)
{
    double s = 0;
    for (int i = 0; i < n; i++) s += a[i] * b[i];
    return s;
}

int tp_mirror_resolve(const tp_mesh *m, const int *mir, double *u, void (*apply)(void *ctx, const double *p, double *Hp),
                      void *ctx, double q[2], int *parity)
{
    const int n = 3 * m->nv;
    double *ps = tp_malloc(sizeof(double) * n), *pa = tp_malloc(sizeof(double) * n);
    double *hp = tp_malloc(sizeof(double) * n);
    if (!ps || !pa || !hp) { free(ps); free(pa); free(hp); return TP_ERR_NOMEM; }
    /* the symmetric part is u less its antisymmetric part */
    memcpy(pa, u, sizeof(double) * n);
    tp_mirror_antisymmetrize(m, mir, pa);
    for (int i = 0; i < n; i++) ps[i] = u[i] - pa[i];
    const double ss = dot(ps, ps, n), sa = dot(pa, pa, n), uu = dot(u, u, n);
    *parity = 0;
    q[0] = q[1] = 0;
    if (ss > 1e-20 * uu && sa > 1e-20 * uu) { /* each part above round-off (1e-10 of u's norm) */
        apply(ctx, ps, hp);
        q[0] = dot(ps, hp, n) / ss;
        apply(ctx, pa, hp);
        q[1] = dot(pa, hp, n) / sa;
        *parity = q[1] < q[0] ? -1 : 1;
        const double *keep = *parity < 0 ? pa : ps, scale = sqrt(uu / (*parity < 0 ? sa : ss));
        for (int i = 0; i < n; i++) u[i] = scale * keep[i];
    }
    free(ps); free(pa); free(hp);
    return TP_OK;
}
