/* gauge.c - the roll gauge term of the Hessian.
 *
 * The reference tube is a homogeneous, isotropic cylinder with round lids:
 * turning the material about the tube axis (composing the deformation with a
 * rotation of the reference configuration) leaves the continuum energy
 * unchanged, bent or not. Its generator at a state x is the "roll"
 *     r_v = dx_v / dpsi,
 * approximated on ring vertices by the centred difference along their ring,
 * (x_next - x_prev) / (2 sin((phi_next - phi_prev) / 2)) (the chord of a
 * circle, so that on a round ring it is exactly the rotation e_z x (x - axis)
 * of unit rate), and on lid-interior vertices by
 * the spin of the lid about its mean outward normal n_l,
 * s_l n_l x (x_v - c_l) (s_l = -1 on the left lid, whose outward normal is
 * -z, so that both ends turn the same way). Minus its value at the fixed
 * vertex (the fixed vertex does not move) and normalised.
 *
 * At theta = 0 the roll of an axisymmetric state is the rotation about the
 * axis, an exact symmetry of the discrete energy too: a zero mode of the
 * Hessian that the fixed vertex does not remove. When bent, the lattice
 * breaks the symmetry only weakly (the mode's eigenvalue is ~1e-10 of the
 * Hessian scale on test meshes, of either sign): a near-zero mode that would
 * be counted as an instability and that slows Newton. tp_model_hessian adds
 *     c r r^T,  c = ks,
 * flagged gauge, to the Hessian only, never to E or g. Newton and the
 * corrector therefore stop moving along the roll, and the inertia and the
 * eigen-solver (which deflates gauge vectors) see only the physical modes.
 * The gradient is orthogonal to r exactly for mirror-symmetric (x -> -x)
 * states, as r is mirror-antisymmetric. On asymmetric ones (a collapsed
 * tube) the lattice leaves a roll torque g.r, an artefact of the
 * discretisation, at times above the force tolerance: there the step along
 * r is g.r / ks, which does not change g.r, and Newton drifts along the roll
 * at a constant rate without converging (test_collapse_p0's switch stalled
 * so at an RMS force of 1.37e-9 against ftol 1e-9, all of it along r). The
 * discrete equilibrium along r lies where the lattice's corrugation of the
 * roll balances that torque, a turn of the whole state by an arbitrary
 * angle, which the continuum does not know. So the continuation seeks
 * equilibria modulo the roll: its gradient (tube_ops.c) is g with its
 * component along r removed, tp_model_unroll, as if the roll were held by
 * a constraint whose reaction is the lattice's torque; H + ks r r^T is that
 * gradient's Jacobian but for terms of the order of g.r. Energy
 * minimisers (solve/) still see the whole gradient: they descend along r
 * too, and their end is polished by the continuation's Newton. A
 * relaxation's minimisers stop on the force modulo the roll
 * (solve.h, opts.unroll), the one that polish solves for.
 *
 * Failure modes: a zero or non-finite generator (degenerate state) gives
 * TP_ERR_NUMERIC; allocation failure TP_ERR_NOMEM.
 */
#include "model/terms.h"

#include <stdlib.h>
#include <string.h>

typedef struct { double phi; int v; } ang_t;

static int cmp_ang(const void *a, const void *b)
{
    const ang_t *x = a, *y = b;
    return (x->phi > y->phi) - (x->phi < y->phi);
}

/* Ring neighbours by angle: counting sort by ring, then a sort by angle
 * within each ring. */
static int build_neighbours(tp_model *M)
{
    const tp_mesh *m = M->m;
    const int nv = m->nv, nr = m->nring;
    M->roll_nb = tp_malloc(sizeof(int) * 2 * (size_t)nv);
    M->roll_dphi = tp_calloc((size_t)nv, sizeof(double));
    int *start = tp_calloc((size_t)nr + 1, sizeof(int));
    ang_t *a = tp_malloc(sizeof(ang_t) * (size_t)nv);
    if (!M->roll_nb || !M->roll_dphi || !start || !a) { free(start); free(a); return TP_ERR_NOMEM; }
    for (int v = 0; v < nv; v++) {
        M->roll_nb[2 * v] = M->roll_nb[2 * v + 1] = -1;
        if (m->ring[v] >= 0 && m->ring[v] < nr) start[m->ring[v] + 1]++;
    }
    for (int i = 0; i < nr; i++) start[i + 1] += start[i];
    int *fill = tp_malloc(sizeof(int) * (size_t)nr);
    if (!fill) { free(start); free(a); return TP_ERR_NOMEM; }
    memcpy(fill, start, sizeof(int) * nr);
    for (int v = 0; v < nv; v++)
        if (m->ring[v] >= 0 && m->ring[v] < nr) a[fill[m->ring[v]]++] = (ang_t){ m->phi0[v], v };
    for (int i = 0; i < nr; i++) {
        const int k0 = start[i], n = start[i + 1] - k0;
        if (n < 3) continue;
        qsort(a + k0, (size_t)n, sizeof(ang_t), cmp_ang);
        for (int k = 0; k < n; k++) {
            const ang_t *p = &a[k0 + (k + n - 1) % n], *q = &a[k0 + (k + 1) % n];
            const int v = a[k0 + k].v;
            M->roll_nb[2 * v] = p->v;
            M->roll_nb[2 * v + 1] = q->v;
            double d = q->phi - p->phi;
            if (d <= 0) d += 2 * M_PI;
            M->roll_dphi[v] = 2 * sin(0.5 * d);
        }
    }
    free(start); free(a); free(fill);
    return TP_OK;
}

/* The normalised roll generator at x into r (3 nv), zero at the fixed
 * vertex f. */
static int roll_generator(tp_model *M, const double *x, int f, double *r)
{
    const tp_mesh *m = M->m;
    const int nv = m->nv;
    if (f < 0 || f >= nv) {
        tp_error_set(TP_ERR_INPUT, "model: gauge: fixed vertex %d out of range", f);
        return TP_ERR_INPUT;
    }
    int rc;
    if (!M->roll_nb && (rc = build_neighbours(M)) != TP_OK) return rc;
    for (int v = 0; v < nv; v++) {
        const int p = M->roll_nb[2 * v], q = M->roll_nb[2 * v + 1];
        for (int c = 0; c < 3; c++) r[3 * v + c] = p >= 0 ? (x[3 * q + c] - x[3 * p + c]) / M->roll_dphi[v] : 0;
    }
    for (int l = 0; l < 2; l++) {
        double cen[3] = { 0, 0, 0 }, nn[3] = { 0, 0, 0 };
        for (int k = 0; k < m->nlid_vert[l]; k++)
            for (int c = 0; c < 3; c++) cen[c] += x[3 * m->lid_vert[l][k] + c] / m->nlid_vert[l];
        for (int k = 0; k < m->nlid_tri[l]; k++) {
            const int *t = m->tri + 3 * m->lid_tri[l][k];
            double a[3], b[3];
            for (int c = 0; c < 3; c++) { a[c] = x[3 * t[1] + c] - x[3 * t[0] + c]; b[c] = x[3 * t[2] + c] - x[3 * t[0] + c]; }
            nn[0] += a[1] * b[2] - a[2] * b[1];
            nn[1] += a[2] * b[0] - a[0] * b[2];
            nn[2] += a[0] * b[1] - a[1] * b[0];
        }
        const double nl = sqrt(nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]), s = l == 0 ? -1.0 : 1.0;
        if (!(nl > 0)) continue;
        for (int k = 0; k < m->nlid_vert[l]; k++) {
            const int v = m->lid_vert[l][k];
            if (M->roll_nb[2 * v] >= 0) continue; /* rim ring: already a ring difference */
            double d[3];
            for (int c = 0; c < 3; c++) d[c] = x[3 * v + c] - cen[c];
            r[3 * v] = s * (nn[1] * d[2] - nn[2] * d[1]) / nl;
            r[3 * v + 1] = s * (nn[2] * d[0] - nn[0] * d[2]) / nl;
            r[3 * v + 2] = s * (nn[0] * d[1] - nn[1] * d[0]) / nl;
        }
    }
    const double rf[3] = { r[3 * f], r[3 * f + 1], r[3 * f + 2] };
    double nrm = 0;
    for (int v = 0; v < nv; v++)
        for (int c = 0; c < 3; c++) { r[3 * v + c] -= rf[c]; nrm += r[3 * v + c] * r[3 * v + c]; }
    nrm = sqrt(nrm);
    if (!(nrm > 0) || !isfinite(nrm)) {
        tp_error_set(TP_ERR_NUMERIC, "model: gauge: roll generator has norm %g", nrm);
        return TP_ERR_NUMERIC;
    }
    for (int k = 0; k < 3 * nv; k++) r[k] /= nrm;
    return TP_OK;
}

int tp_model_add_gauge(tp_model *M, const double *x, tp_hess *H)
{
    int rc = roll_generator(M, x, tp_hess_fixed_vertex(H), M->vec);
    if (rc) return rc;
    tp_count("model.gauge", 1);
    return tp_hess_add_lowrank(H, M->vec, M->par.ks > 0 ? M->par.ks : 1.0, 1);
}

int tp_model_unroll(tp_model *M, const double *x, int f, double *g)
{
    if (!M->par.gauge_rotation) return TP_OK;
    double *r = M->vec;
    int rc = roll_generator(M, x, f, r);
    if (rc) return rc;
    const int n = 3 * M->m->nv;
    double gr = 0;
    for (int k = 0; k < n; k++) gr += g[k] * r[k];
    for (int k = 0; k < n; k++) g[k] -= gr * r[k];
    return TP_OK;
}
