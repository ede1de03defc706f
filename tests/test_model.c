/* test_model.c - the energy model against derivations.
 *
 * A small generated tube (R0 = 1, L0 = 3, edge 0.35: 236 vertices) is bent by
 * an exact bend map (curvature 0.25, so the hinges and springs are far from
 * rest) and perturbed randomly (amplitude 0.02); theta = 0.3, p = 0.05, lid
 * factor 1.7 (so lid weights are exercised). On it:
 *  - each term alone: gradient by central differences of the energy, Hessian
 *    (through tp_hess_matvec, so the low-rank terms count) by central
 *    differences of the analytic gradient along random directions;
 *  - dE/dtheta, d(grad)/dtheta and d(grad)/dp by differences in the load;
 *  - invariances: translations (all terms), rotation about z at theta = 0;
 *  - the gauge term; bitwise determinism for 1 and 2 threads;
 *  - the colouring; counters; degenerate input;
 *  - lattice moduli: uniform axial and radial strain and the straight tube's
 *    bending energy against the continuum (Y = 2 ks/sqrt3, nu = 1/3,
 *    B = sqrt3/2 kb).
 *
 * Difference tolerances. With step h the central difference has truncation
 * error h^2 |f'''| / 6 ~ 1e-12 (third derivatives are O(ks / l^2) ~ 10 here)
 * and round-off ~ c eps |f| / h, c ~ 10 for the few-term sums involved, i.e.
 * ~2e-9 |f|. For h = 1e-6 both are far below 1e-7 of the gradient's (or
 * H v's) largest entry, the tolerance used: an error in a derivative formula
 * shows up at O(1) relative, a missing second-derivative term at 1e-2 or more.
 */
#include "linalg/linalg.h"
#include "mesh/mesh.h"
#include "model/model.h"
#include "testutil.h"

#include <float.h>
#include <omp.h>
#include <string.h>

#define ALL_TERMS ((1u << TP_NTERMS) - 1u)

static tp_mesh *tube(int align, double edge)
{
    tp_mesh_opts o = {.R0 = 1.0, .L0 = 3.0, .edge = edge, .nvert = 0, .align = align};
    tp_mesh *m = tp_mesh_create(&o);
    if (!m) fail_msg("tp_mesh_create: %s", tp_error_msg());
    return m;
}

/* Exact bend of the straight tube about the axis x = 0, y = -1/K, z = L0/2:
 * the inner side y < 0 is compressed. */
static void bend_map(const tp_mesh *m, double K, double *x)
{
    const double zc = 0.5 * m->L0;
    for (int v = 0; v < m->nv; v++) {
        const double *p = m->x0 + 3 * v;
        double phi = K * (p[2] - zc), rho = 1.0 / K + p[1];
        x[3 * v] = p[0];
        x[3 * v + 1] = -1.0 / K + rho * cos(phi);
        x[3 * v + 2] = zc + rho * sin(phi);
    }
}

static double *deformed(const tp_mesh *m, uint64_t seed)
{
    double *x = malloc(sizeof *x * 3 * (size_t)m->nv);
    assert_non_null(x);
    bend_map(m, 0.25, x);
    for (int k = 0; k < 3 * m->nv; k++) x[k] += 0.02 * tu_rand(&seed);
    return x;
}

static tp_model_params params(unsigned terms, int rim_stiff)
{
    const double ks = sqrt(3.0) / 2.0; /* Y = 1 */
    tp_model_params p = {.ks = ks, .kb = 0.05, .p = 0.05, .ktau = 14.0 * ks * 0.35 * 0.35,
                         .kcm = 0.5 * ks, .theta = 0.3, .lid_factor = 1.7,
                         .rim_stiff = rim_stiff, .terms = terms, .gauge_rotation = 0};
    return p;
}

static double vmax(const double *v, int n)
{
    double s = 0;
    for (int k = 0; k < n; k++) s = fmax(s, fabs(v[k]));
    return s;
}

/* Central differences of E against the analytic gradient, every coordinate. */
static void check_gradient(tp_model *M, const double *x0, int n, const char *what)
{
    const double h = 1e-6;
    double *x = malloc(sizeof *x * n), *g = malloc(sizeof *g * n);
    memcpy(x, x0, sizeof *x * n);
    double E = tp_model_gradient(M, x, g, NULL);
    assert_true(isfinite(E));
    double err = 0, gm = vmax(g, n);
    for (int k = 0; k < n; k++) {
        x[k] = x0[k] + h;
        double Ep = tp_model_energy(M, x, NULL);
        x[k] = x0[k] - h;
        double Em = tp_model_energy(M, x, NULL);
        x[k] = x0[k];
        err = fmax(err, fabs((Ep - Em) / (2 * h) - g[k]));
    }
    double tol = 1e-7 * gm + 20 * DBL_EPSILON * fabs(E) / h;
    if (!(err <= tol)) fail_msg("%s: gradient FD error %.3g > %.3g (|g| %.3g)", what, err, tol, gm);
    assert_true(gm > 0); /* the term is exercised */
    free(x);
    free(g);
}

/* H v against (g(x + h v) - g(x - h v)) / 2h for a few random directions. */
static void check_hessian(tp_model *M, const double *x0, int n, tp_hess *H, const char *what)
{
    const double h = 1e-6;
    uint64_t seed = 0x9e3779b97f4a7c15ull;
    double *x = malloc(sizeof *x * n), *v = malloc(sizeof *v * n), *Hv = malloc(sizeof *Hv * n);
    double *gp = malloc(sizeof *gp * n), *gm = malloc(sizeof *gm * n);
    assert_int_equal(tp_model_hessian(M, x0, H), TP_OK);
    tp_model_gradient(M, x0, gp, NULL);
    const double g0 = vmax(gp, n);
    for (int d = 0; d < 4; d++) {
        for (int k = 0; k < n; k++) v[k] = tu_rand(&seed);
        tp_hess_matvec(H, v, Hv);
        for (int k = 0; k < n; k++) x[k] = x0[k] + h * v[k];
        tp_model_gradient(M, x, gp, NULL);
        for (int k = 0; k < n; k++) x[k] = x0[k] - h * v[k];
        tp_model_gradient(M, x, gm, NULL);
        double err = 0;
        for (int k = 0; k < n; k++) err = fmax(err, fabs((gp[k] - gm[k]) / (2 * h) - Hv[k]));
        double hm = vmax(Hv, n), tol = 1e-7 * hm + 20 * DBL_EPSILON * g0 / h;
        if (!(err <= tol)) fail_msg("%s: Hessian FD error %.3g > %.3g (|Hv| %.3g)", what, err, tol, hm);
        assert_true(hm > 0);
    }
    free(x);
    free(v);
    free(Hv);
    free(gp);
    free(gm);
}

static void check_term(unsigned terms, int rim_stiff, const char *what)
{
    tp_mesh *m = tube(TP_ALIGN_CIRCUMFERENTIAL, 0.35);
    double *x = deformed(m, 12345);
    tp_model_params p = params(terms, rim_stiff);
    tp_model *M = tp_model_create(m, &p);
    assert_non_null(M);
    tp_hess *H = tp_hess_create(m, 7, 4);
    assert_non_null(H);
    check_gradient(M, x, 3 * m->nv, what);
    check_hessian(M, x, 3 * m->nv, H, what);
    tp_hess_free(&H);
    tp_model_free(&M);
    free(x);
    tp_mesh_free(&m);
}

static void test_stretch(void **s) { (void)s; check_term(TP_TERM_BIT(TP_TERM_STRETCH), 0, "stretch"); }
static void test_bend_rim_free(void **s) { (void)s; check_term(TP_TERM_BIT(TP_TERM_BEND), 0, "bend"); }
static void test_bend_rim_stiff(void **s) { (void)s; check_term(TP_TERM_BIT(TP_TERM_BEND), 1, "bend rim"); }
static void test_pressure(void **s) { (void)s; check_term(TP_TERM_BIT(TP_TERM_PRESSURE), 0, "pressure"); }
static void test_hands(void **s) { (void)s; check_term(TP_TERM_BIT(TP_TERM_HANDS), 0, "hands"); }
static void test_cm(void **s) { (void)s; check_term(TP_TERM_BIT(TP_TERM_CM), 0, "cm"); }
static void test_all_terms(void **s) { (void)s; check_term(ALL_TERMS, 1, "all"); }

/* The longitudinal lattice has other triangle shapes (30-60-90 at the rims). */
static void test_all_terms_longitudinal(void **s)
{
    (void)s;
    tp_mesh *m = tube(TP_ALIGN_LONGITUDINAL, 0.35);
    double *x = deformed(m, 777);
    tp_model_params p = params(ALL_TERMS, 1);
    tp_model *M = tp_model_create(m, &p);
    tp_hess *H = tp_hess_create(m, 0, 4);
    assert_non_null(M);
    assert_non_null(H);
    check_gradient(M, x, 3 * m->nv, "longitudinal");
    check_hessian(M, x, 3 * m->nv, H, "longitudinal");
    tp_hess_free(&H);
    tp_model_free(&M);
    free(x);
    tp_mesh_free(&m);
}

/* E's parts: -p V matches the mesh's own volume; energy() and gradient()
 * return bitwise the same value (line searches compare them). */
static void test_terms_and_volume(void **s)
{
    (void)s;
    tp_mesh *m = tube(TP_ALIGN_CIRCUMFERENTIAL, 0.35);
    double *x = deformed(m, 4);
    tp_model_params p = params(ALL_TERMS, 0);
    tp_model *M = tp_model_create(m, &p);
    double T[TP_NTERMS], T2[TP_NTERMS], *g = malloc(sizeof *g * 3 * m->nv);
    double E = tp_model_energy(M, x, T), E2 = tp_model_gradient(M, x, g, T2);
    assert_true(E == E2);
    assert_memory_equal(T, T2, sizeof T);
    double sum = 0;
    for (int t = 0; t < TP_NTERMS; t++) sum += T[t];
    assert_true(sum == E);
    /* V is a sum of ~nt terms of size V/nt: relative round-off ~ nt eps */
    assert_rel(T[TP_TERM_PRESSURE], -p.p * tp_mesh_volume(m, x), 1e-12);
    for (int t = 0; t < TP_NTERMS; t++) assert_true(T[t] != 0);
    /* an inactive term is exactly 0 and its counter does not move */
    tp_model_params_of(M)->terms = ALL_TERMS & ~TP_TERM_BIT(TP_TERM_BEND);
    long nb = tp_counter_get("bend.energy");
    double Tb[TP_NTERMS];
    tp_model_energy(M, x, Tb);
    assert_true(Tb[TP_TERM_BEND] == 0.0);
    assert_int_equal(tp_counter_get("bend.energy"), nb);
    free(g);
    tp_model_free(&M);
    free(x);
    tp_mesh_free(&m);
}

/* dE/dtheta, d(grad)/dtheta and d(grad)/dp by central differences in the load.
 * E and g are smooth in theta (sin, cos) and linear in p: the same error
 * analysis as above, with the load step h = 1e-6. */
static void test_load_derivatives(void **s)
{
    (void)s;
    tp_mesh *m = tube(TP_ALIGN_CIRCUMFERENTIAL, 0.35);
    const int n = 3 * m->nv;
    const double h = 1e-6;
    double *x = deformed(m, 99);
    tp_model_params p = params(ALL_TERMS, 0);
    tp_model *M = tp_model_create(m, &p);
    tp_model_params *mp = tp_model_params_of(M);
    double *dg = malloc(sizeof *dg * n), *gp = malloc(sizeof *gp * n), *gm = malloc(sizeof *gm * n);

    double dE = tp_model_dE_dtheta(M, x);
    tp_model_dgrad_dtheta(M, x, dg);
    mp->theta = p.theta + h;
    double Ep = tp_model_gradient(M, x, gp, NULL);
    mp->theta = p.theta - h;
    double Em = tp_model_gradient(M, x, gm, NULL);
    mp->theta = p.theta;
    assert_close(dE, (Ep - Em) / (2 * h), 1e-7 * fabs(dE) + 20 * DBL_EPSILON * fabs(Ep) / h);
    double err = 0;
    for (int k = 0; k < n; k++) err = fmax(err, fabs((gp[k] - gm[k]) / (2 * h) - dg[k]));
    assert_true(err <= 1e-7 * vmax(dg, n) + 20 * DBL_EPSILON * vmax(gp, n) / h);
    assert_true(fabs(dE) > 1e-3);

    tp_model_dgrad_dp(M, x, dg);
    mp->p = p.p + h;
    tp_model_gradient(M, x, gp, NULL);
    mp->p = p.p - h;
    tp_model_gradient(M, x, gm, NULL);
    mp->p = p.p;
    err = 0;
    for (int k = 0; k < n; k++) err = fmax(err, fabs((gp[k] - gm[k]) / (2 * h) - dg[k]));
    assert_true(err <= 1e-7 * vmax(dg, n) + 20 * DBL_EPSILON * vmax(gp, n) / h);

    /* d(grad)/dp is -dV/dx whether or not the pressure term is on; without
     * the hands nothing depends on theta */
    double *dg2 = malloc(sizeof *dg2 * n);
    mp->terms = TP_TERM_BIT(TP_TERM_STRETCH);
    tp_model_dgrad_dp(M, x, dg2);
    assert_memory_equal(dg, dg2, sizeof *dg * n);
    assert_true(tp_model_dE_dtheta(M, x) == 0.0);
    tp_model_dgrad_dtheta(M, x, dg2);
    assert_true(vmax(dg2, n) == 0.0);
    free(dg2);
    free(dg);
    free(gp);
    free(gm);
    tp_model_free(&M);
    free(x);
    tp_mesh_free(&m);
}

/* Translating the whole mesh changes E only by round-off (~eps times the sum
 * of the term magnitudes, a few hundred operations deep: 1e-12 relative), and
 * the total force vanishes: each component of sum_i g_i is a sum of nv entries
 * whose exact value is 0, so it is bounded by ~nv eps max|g_i contributions|;
 * we allow 1e-12 of sum_i |g_i|. */
static void test_translation(void **s)
{
    (void)s;
    tp_mesh *m = tube(TP_ALIGN_CIRCUMFERENTIAL, 0.35);
    const int n = 3 * m->nv;
    double *x = deformed(m, 5), *y = malloc(sizeof *y * n), *g = malloc(sizeof *g * n);
    tp_model_params p = params(ALL_TERMS, 1);
    tp_model *M = tp_model_create(m, &p);
    double T[TP_NTERMS], scale = 0;
    double E = tp_model_gradient(M, x, g, T);
    for (int t = 0; t < TP_NTERMS; t++) scale += fabs(T[t]);
    const double c[3] = {0.31, -0.27, 0.73};
    for (int k = 0; k < n; k++) y[k] = x[k] + c[k % 3];
    assert_close(tp_model_energy(M, y, NULL), E, 1e-12 * scale);
    for (int a = 0; a < 3; a++) {
        double sum = 0, abs = 0;
        for (int v = 0; v < m->nv; v++) {
            sum += g[3 * v + a];
            abs += fabs(g[3 * v + a]);
        }
        assert_close(sum, 0.0, 1e-12 * abs);
    }
    free(y);
    free(g);
    tp_model_free(&M);
    free(x);
    tp_mesh_free(&m);
}

/* At theta = 0, E is invariant under rotation about the z axis (to the same
 * round-off as above) and g is orthogonal to the generator e_z x x_i; at
 * theta != 0 the hands break the symmetry, which the test must see. */
static void test_rotation(void **s)
{
    (void)s;
    tp_mesh *m = tube(TP_ALIGN_CIRCUMFERENTIAL, 0.35);
    const int n = 3 * m->nv;
    double *x = deformed(m, 6), *y = malloc(sizeof *y * n), *g = malloc(sizeof *g * n);
    tp_model_params p = params(ALL_TERMS, 1);
    p.theta = 0;
    tp_model *M = tp_model_create(m, &p);
    double T[TP_NTERMS], scale = 0;
    double E = tp_model_gradient(M, x, g, T);
    for (int t = 0; t < TP_NTERMS; t++) scale += fabs(T[t]);
    const double a = 0.4, ca = cos(a), sa = sin(a);
    for (int v = 0; v < m->nv; v++) {
        y[3 * v] = ca * x[3 * v] - sa * x[3 * v + 1];
        y[3 * v + 1] = sa * x[3 * v] + ca * x[3 * v + 1];
        y[3 * v + 2] = x[3 * v + 2];
    }
    assert_close(tp_model_energy(M, y, NULL), E, 1e-12 * scale);
    double dot = 0, rr = 0, gg = 0;
    for (int v = 0; v < m->nv; v++) {
        double r0 = -x[3 * v + 1], r1 = x[3 * v];
        dot += g[3 * v] * r0 + g[3 * v + 1] * r1;
        rr += r0 * r0 + r1 * r1;
        gg += g[3 * v] * g[3 * v] + g[3 * v + 1] * g[3 * v + 1];
    }
    assert_close(dot, 0.0, 1e-12 * sqrt(rr * gg));
    tp_model_params_of(M)->theta = 0.3;
    double E1 = tp_model_energy(M, x, NULL);
    assert_true(fabs(tp_model_energy(M, y, NULL) - E1) > 1e-6 * scale);
    free(y);
    free(g);
    tp_model_free(&M);
    free(x);
    tp_mesh_free(&m);
}

/* The roll gauge term (gauge.c): one extra low-rank term (flagged gauge,
 * unit vector, zero at the fixed vertex, weight ks) at every theta, with E,
 * g and the blocks unchanged. On a mirror-symmetric (x -> -x) state with the
 * fixed vertex on the mirror plane the roll is mirror-antisymmetric, so the
 * gradient is orthogonal to it to round-off: the term never moves an
 * equilibrium there. On the reference (axisymmetric) state the roll is the
 * rotation about the axis; with the terms for which that state is an
 * equilibrium at theta = 0 (springs at rest, flat lids on target, lids
 * aligned) it is a zero mode of the true Hessian, to round-off. The
 * gradient modulo the roll (tp_model_unroll) is orthogonal to it. */
static void test_gauge(void **s)
{
    (void)s;
    tp_mesh *m = tube(TP_ALIGN_CIRCUMFERENTIAL, 0.35);
    const int n = 3 * m->nv;
    int fv = -1;
    for (int v = 0; v < m->nv && fv < 0; v++)
        if (m->ring[v] == m->nring / 2 && fabs(m->x0[3 * v]) < 1e-12 && m->x0[3 * v + 1] > 0) fv = v;
    assert_true(fv >= 0);
    double *x = malloc(sizeof *x * n), *g0 = malloc(sizeof *g0 * n), *g1 = malloc(sizeof *g1 * n);
    double *Hr = malloc(sizeof *Hr * n);
    bend_map(m, 0.25, x); /* mirror-symmetric */
    tp_model_params p = params(ALL_TERMS, 0);
    tp_model *M = tp_model_create(m, &p);
    tp_hess *H = tp_hess_create(m, fv, 4);
    assert_int_equal(tp_model_hessian(M, x, H), TP_OK);
    assert_int_equal(tp_hess_rank(H), 2); /* the cm term */
    size_t nbv = sizeof(double) * 9 * (size_t)tp_hess_nblocks(H);
    double *B0 = malloc(nbv);
    memcpy(B0, tp_hess_blocks(H), nbv);
    double E0 = tp_model_gradient(M, x, g0, NULL);

    tp_model_params_of(M)->gauge_rotation = 1;
    assert_true(tp_model_gradient(M, x, g1, NULL) == E0);
    assert_memory_equal(g0, g1, sizeof *g0 * n);
    assert_int_equal(tp_model_hessian(M, x, H), TP_OK);
    assert_memory_equal(B0, tp_hess_blocks(H), nbv);
    assert_int_equal(tp_hess_rank(H), 3);
    double c;
    int gauge;
    const double *r = tp_hess_lowrank(H, 2, &c, &gauge);
    assert_int_equal(gauge, 1);
    assert_true(c == p.ks);
    double rr = 0, gr = 0;
    for (int k = 0; k < n; k++) {
        rr += r[k] * r[k];
        gr += r[k] * g0[k];
    }
    assert_close(rr, 1.0, 1e-14);
    assert_true(r[3 * fv] == 0 && r[3 * fv + 1] == 0 && r[3 * fv + 2] == 0);
    /* n terms of size |g| |r_k| cancel in pairs: round-off n eps |g|_max. */
    assert_close(gr, 0.0, 64 * n * 2.2e-16 * vmax(g0, n));
    /* Modulo the roll (tp_model_unroll): on the symmetric state a change
     * of round-off only; on an asymmetric one the roll torque removed,
     * g - (g.r) r with the r of the Hessian's term at that state. */
    for (int c3 = 0; c3 < 3; c3++) g0[3 * fv + c3] = 0;
    memcpy(g1, g0, sizeof *g0 * n);
    assert_int_equal(tp_model_unroll(M, x, fv, g1), TP_OK);
    for (int k = 0; k < n; k++) assert_close(g1[k], g0[k], 64 * n * 2.2e-16 * vmax(g0, n));
    double *xa = deformed(m, 10), *ra = malloc(sizeof *ra * n);
    tp_model_gradient(M, xa, g0, NULL);
    for (int c3 = 0; c3 < 3; c3++) g0[3 * fv + c3] = 0;
    assert_int_equal(tp_model_hessian(M, xa, H), TP_OK);
    memcpy(ra, tp_hess_lowrank(H, 2, &c, &gauge), sizeof *ra * n);
    double gra = 0, gn = 0;
    for (int k = 0; k < n; k++) { gra += ra[k] * g0[k]; gn += g0[k] * g0[k]; }
    fprintf(stderr, "gauge: roll torque %.3e of an asymmetric state, |g| %.3e\n", gra, sqrt(gn));
    assert_true(fabs(gra) > 1e-8 * sqrt(gn)); /* far above round-off (seen: 3.3e-5 |g|) */
    memcpy(g1, g0, sizeof *g0 * n);
    assert_int_equal(tp_model_unroll(M, xa, fv, g1), TP_OK);
    double g1r = 0;
    for (int k = 0; k < n; k++) {
        assert_close(g1[k], g0[k] - gra * ra[k], 1e-14 * sqrt(gn));
        g1r += g1[k] * ra[k];
    }
    assert_close(g1r, 0.0, 1e-14 * sqrt(gn));
    tp_model_params_of(M)->gauge_rotation = 0; /* off: unchanged */
    memcpy(g1, g0, sizeof *g0 * n);
    assert_int_equal(tp_model_unroll(M, xa, fv, g1), TP_OK);
    assert_memory_equal(g1, g0, sizeof *g0 * n);
    tp_model_params_of(M)->gauge_rotation = 1;
    free(xa);
    free(ra);

    /* Axisymmetric reference at theta = 0: the roll is a zero mode. */
    tp_model_params_of(M)->theta = 0;
    tp_model_params_of(M)->terms = TP_TERM_BIT(TP_TERM_STRETCH) | TP_TERM_BIT(TP_TERM_HANDS) | TP_TERM_BIT(TP_TERM_CM);
    assert_int_equal(tp_model_hessian(M, m->x0, H), TP_OK);
    r = tp_hess_lowrank(H, 2, &c, &gauge);
    double *rc = malloc(sizeof *rc * n);
    memcpy(rc, r, sizeof *rc * n);
    tp_model_params_of(M)->gauge_rotation = 0; /* the true Hessian */
    assert_int_equal(tp_model_hessian(M, m->x0, H), TP_OK);
    tp_hess_matvec(H, rc, Hr);
    double rHr = 0, diag = 0;
    for (int k = 0; k < n; k++) rHr += rc[k] * Hr[k];
    for (int v = 0; v < m->nv; v++) diag = fmax(diag, tp_hess_blocks(H)[9 * tp_hess_block_index(H, v, v)]);
    assert_close(rHr, 0.0, 1e-10 * diag);
    free(rc);
    free(B0);
    free(g0);
    free(g1);
    free(Hr);
    tp_hess_free(&H);
    tp_model_free(&M);
    free(x);
    tp_mesh_free(&m);
}

/* Bitwise the same E, g and Hessian blocks with 1 and 2 threads. */
static void test_determinism(void **s)
{
    (void)s;
    tp_mesh *m = tube(TP_ALIGN_CIRCUMFERENTIAL, 0.35);
    const int n = 3 * m->nv;
    double *x = deformed(m, 10);
    tp_model_params p = params(ALL_TERMS, 1);
    tp_model *M = tp_model_create(m, &p);
    tp_hess *H = tp_hess_create(m, 0, 4);
    size_t nbv = sizeof(double) * 9 * (size_t)tp_hess_nblocks(H);
    double *g[2], *B[2], E[2], Eg[2], dth[2];
    const int nthr = omp_get_max_threads();
    for (int r = 0; r < 2; r++) {
        omp_set_num_threads(r + 1);
        g[r] = malloc(sizeof(double) * n);
        B[r] = malloc(nbv);
        E[r] = tp_model_energy(M, x, NULL);
        Eg[r] = tp_model_gradient(M, x, g[r], NULL);
        dth[r] = tp_model_dE_dtheta(M, x);
        assert_int_equal(tp_model_hessian(M, x, H), TP_OK);
        memcpy(B[r], tp_hess_blocks(H), nbv);
    }
    omp_set_num_threads(nthr);
    assert_true(E[0] == E[1] && Eg[0] == Eg[1] && dth[0] == dth[1]);
    assert_memory_equal(g[0], g[1], sizeof(double) * n);
    assert_memory_equal(B[0], B[1], nbv);
    for (int r = 0; r < 2; r++) {
        free(g[r]);
        free(B[r]);
    }
    tp_hess_free(&H);
    tp_model_free(&M);
    free(x);
    tp_mesh_free(&m);
}

/* The colouring is a partition into vertex-disjoint classes, deterministic,
 * and rejects bad vertex ids. */
static void test_colouring(void **s)
{
    (void)s;
    tp_mesh *m = tube(TP_ALIGN_CIRCUMFERENTIAL, 0.35);
    int *order, *cptr, *order2, *cptr2;
    int nc = tp_colouring(m->nh, 4, m->hinge, 4, m->nv, &order, &cptr);
    assert_true(nc > 1 && nc < 64);
    int nc2 = tp_colouring(m->nh, 4, m->hinge, 4, m->nv, &order2, &cptr2);
    assert_int_equal(nc, nc2);
    assert_memory_equal(order, order2, sizeof(int) * m->nh);
    assert_memory_equal(cptr, cptr2, sizeof(int) * (nc + 1));
    assert_int_equal(cptr[0], 0);
    assert_int_equal(cptr[nc], m->nh);
    int *seen = calloc(m->nh, sizeof *seen), *mark = malloc(sizeof *mark * m->nv);
    for (int v = 0; v < m->nv; v++) mark[v] = -1;
    for (int c = 0; c < nc; c++) {
        assert_true(cptr[c + 1] > cptr[c]);
        for (int q = cptr[c]; q < cptr[c + 1]; q++) {
            int h = order[q];
            assert_true(h >= 0 && h < m->nh && !seen[h]);
            seen[h] = 1;
            for (int a = 0; a < 4; a++) {
                assert_int_not_equal(mark[m->hinge[4 * h + a]], c);
                mark[m->hinge[4 * h + a]] = c;
            }
        }
    }
    /* a stride larger than k: the hinges' edges (i, j); a vertex of degree 6
     * needs at least 6 colours */
    free(order2);
    free(cptr2);
    assert_true(tp_colouring(m->nh, 2, m->hinge, 4, m->nv, &order2, &cptr2) >= 6);
    free(order2);
    free(cptr2);
    int bad[2] = {0, m->nv};
    assert_int_equal(tp_colouring(1, 2, bad, 2, m->nv, &order2, &cptr2), -1);
    assert_int_equal(tp_error_code(), TP_ERR_INPUT);
    assert_null(order2);
    free(seen);
    free(mark);
    free(order);
    free(cptr);
    tp_mesh_free(&m);
}

/* Counters declared at creation (zero for every term), counted per call of
 * active terms only; timers recorded. */
/* Phases: increments between boundaries accumulate per name (a phase
 * entered twice sums both visits), a counter registered mid-phase counts
 * from zero, the phases' values add up to the totals since the first
 * boundary, and tp_phase_enter returns the phase it left. */
static void test_phases(void **s)
{
    (void)s;
    tp_counters_reset();
    tp_phases_reset();
    tp_count("ph.a", 5);                       /* before any phase: not counted */
    assert_null(tp_phase_enter("one"));
    tp_count("ph.a", 2);
    const char *prev = tp_phase_enter("two");
    assert_string_equal(prev, "one");
    tp_count("ph.a", 3);
    tp_count("ph.b", 7);                       /* registered mid-phase */
    tp_time_add("ph.t", 0.25);
    assert_string_equal(tp_phase_enter(prev), "two");
    tp_count("ph.a", 4);
    tp_phase_enter(NULL);
    tp_count("ph.a", 100);                     /* after the last: not counted */
    assert_int_equal(tp_phases_n(), 2);
    int ia = -1, ib = -1, it = -1;
    for (int i = 0; i < tp_counters_n(); i++) {
        int timer;
        double v;
        const char *n = tp_counter_name(i, &timer, &v);
        if (!strcmp(n, "ph.a")) ia = i;
        if (!strcmp(n, "ph.b")) ib = i;
        if (!strcmp(n, "ph.t")) it = i;
    }
    int e1, e2;
    double w1, w2;
    assert_string_equal(tp_phase_info(0, &w1, &e1), "one");
    assert_string_equal(tp_phase_info(1, &w2, &e2), "two");
    assert_int_equal(e1, 2);
    assert_int_equal(e2, 1);
    assert_true(w1 >= 0 && w2 >= 0);
    assert_true(tp_phase_value(0, ia) == 6 && tp_phase_value(1, ia) == 3);
    assert_true(tp_phase_value(0, ib) == 0 && tp_phase_value(1, ib) == 7);
    assert_true(tp_phase_value(1, it) == 0.25 && tp_phase_value(0, it) == 0);
    assert_true(tp_phase_value(0, ia) + tp_phase_value(1, ia) == tp_counter_get("ph.a") - 105);
    tp_phases_reset();
    tp_counters_reset();
}

static void test_counters(void **s)
{
    (void)s;
    static const char *const kinds[3] = {"energy", "grad", "hess"};
    tp_counters_reset();
    tp_mesh *m = tube(TP_ALIGN_CIRCUMFERENTIAL, 0.35);
    double *x = deformed(m, 11), *g = malloc(sizeof *g * 3 * m->nv);
    tp_model_params p = params(TP_TERM_BIT(TP_TERM_STRETCH) | TP_TERM_BIT(TP_TERM_CM), 0);
    tp_model *M = tp_model_create(m, &p);
    tp_hess *H = tp_hess_create(m, 0, 4);
    int found = 0;
    for (int i = 0; i < tp_counters_n(); i++) {
        int timer;
        double val;
        const char *name = tp_counter_name(i, &timer, &val);
        for (int t = 0; t < TP_NTERMS; t++)
            for (int k = 0; k < 3; k++) {
                char buf[64];
                snprintf(buf, sizeof buf, "%s.%s", tp_term_names[t], kinds[k]);
                if (!timer && strcmp(name, buf) == 0) {
                    found++;
                    assert_true(val == 0);
                }
            }
    }
    assert_int_equal(found, 3 * TP_NTERMS);
    tp_model_energy(M, x, NULL);
    tp_model_gradient(M, x, g, NULL);
    tp_model_gradient(M, x, g, NULL);
    assert_int_equal(tp_model_hessian(M, x, H), TP_OK);
    assert_int_equal(tp_counter_get("stretch.energy"), 1);
    assert_int_equal(tp_counter_get("stretch.grad"), 2);
    assert_int_equal(tp_counter_get("cm.hess"), 1);
    assert_int_equal(tp_counter_get("bend.grad"), 0);
    assert_int_equal(tp_counter_get("hands.hess"), 0);
    assert_true(tp_timer_get("model.hess") > 0);
    tp_hess_free(&H);
    free(g);
    tp_model_free(&M);
    free(x);
    tp_mesh_free(&m);
}

/* Degenerate geometry and bad parameters are reported, never silent NaN. */
static void test_errors(void **s)
{
    (void)s;
    tp_mesh *m = tube(TP_ALIGN_CIRCUMFERENTIAL, 0.35);
    const int n = 3 * m->nv;
    tp_model_params p = params(ALL_TERMS, 0);
    p.ks = NAN;
    assert_null(tp_model_create(m, &p));
    assert_int_equal(tp_error_code(), TP_ERR_INPUT);
    p = params(1u << TP_NTERMS, 0);
    assert_null(tp_model_create(m, &p));
    p = params(ALL_TERMS, 0);
    tp_model *M = tp_model_create(m, &p);
    tp_hess *H = tp_hess_create(m, 0, 4);
    double *x = malloc(sizeof *x * n), *g = malloc(sizeof *g * n);
    /* collapse a body triangle: vertex 1 of triangle 0 onto vertex 0 */
    memcpy(x, m->x0, sizeof *x * n);
    const int *t = m->tri;
    memcpy(x + 3 * t[1], x + 3 * t[0], 3 * sizeof *x);
    tp_error_clear();
    assert_true(isnan(tp_model_gradient(M, x, g, NULL)));
    assert_int_equal(tp_error_code(), TP_ERR_NUMERIC);
    tp_error_clear();
    assert_int_equal(tp_model_hessian(M, x, H), TP_ERR_NUMERIC);
    /* a non-finite coordinate */
    memcpy(x, m->x0, sizeof *x * n);
    x[5] = INFINITY;
    tp_error_clear();
    assert_true(isnan(tp_model_energy(M, x, NULL)));
    assert_int_equal(tp_error_code(), TP_ERR_NUMERIC);
    tp_error_clear();
    tp_model_dgrad_dp(M, x, g);
    assert_int_equal(tp_error_code(), TP_ERR_NUMERIC);
    assert_true(isnan(g[0]));
    tp_hess_free(&H);
    free(x);
    free(g);
    tp_model_free(&M);
    tp_mesh_free(&m);
}

/* Area of the body (tri_lid == 0) at rest. */
static double body_area(const tp_mesh *m)
{
    double A = 0;
    for (int t = 0; t < m->nt; t++) {
        if (m->tri_lid[t]) continue;
        const double *a = m->x0 + 3 * m->tri[3 * t], *b = m->x0 + 3 * m->tri[3 * t + 1],
                     *c = m->x0 + 3 * m->tri[3 * t + 2];
        double u[3], v[3], z[3];
        for (int k = 0; k < 3; k++) {
            u[k] = b[k] - a[k];
            v[k] = c[k] - a[k];
        }
        z[0] = u[1] * v[2] - u[2] * v[1];
        z[1] = u[2] * v[0] - u[0] * v[2];
        z[2] = u[0] * v[1] - u[1] * v[0];
        A += 0.5 * sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2]);
    }
    return A;
}

/* The circumferential generator spaces its hoops by hoop_dz instead of the
 * ideal dz0 = sqrt(c_h^2 - (2 R0 sin(pi/2n))^2) (equal diagonals and hoop
 * chords c_h = 2 R0 sin(pi/n), mesh.c) so that they fit L0: the triangles are
 * stretched along z by s = hoop_dz/dz0. Per unit area the lattice energies
 * below move by d ln E / d s = 3/2 (axial strain: diagonals only, dz^4/l^2
 * over an area ~ s), -7/6 (radial: hoops fixed, diagonals 1/9 of it) and
 * -5/3 (bending, from the dihedral angles' axial parts ~ 1/s), so the
 * tolerances include 3 |s - 1|. */
static double dz_stretch(const tp_mesh *m)
{
    const double ch = 2 * m->R0 * sin(M_PI / m->nper), cd = 2 * m->R0 * sin(M_PI / (2 * m->nper));
    return m->hoop_dz / sqrt(ch * ch - cd * cd);
}

/* The stretching moduli of the triangular lattice: Y = 2 ks/sqrt3, nu = 1/3,
 * so a uniform uniaxial strain e (the other in-plane strain 0) stores
 * (1/2) Y/(1 - nu^2) e^2 = (9/16) Y e^2 per area. For the equilateral flat
 * lattice this is exact at O(e^2) with the triangle-based edge count (each
 * edge shared by two triangles). On the tube the triangles are chords of the
 * cylinder: the diagonals' hoop projections are 2 R0 sin(pi/2n) instead of
 * half the hoop chord, a relative change of O((pi/n)^2) ~ (edge/R0)^2/4 =
 * 3%; e = 1e-4 makes the O(e) nonlinearity negligible. */
static void test_stretch_moduli(void **s)
{
    (void)s;
    tp_mesh *m = tube(TP_ALIGN_CIRCUMFERENTIAL, 0.35);
    const int n = 3 * m->nv;
    const double e = 1e-4, ks = 0.8, Y = 2 * ks / sqrt(3.0), A = body_area(m);
    double *x = malloc(sizeof *x * n);
    tp_model_params p = params(TP_TERM_BIT(TP_TERM_STRETCH), 0);
    p.ks = ks;
    p.lid_factor = 0; /* the lid interiors carry no springs */
    tp_model *M = tp_model_create(m, &p);
    const double a = m->edge_mean / m->R0, tol = 0.25 * a * a + 3 * fabs(dz_stretch(m) - 1);

    /* axial: z -> (1 + e) z. The left lid stays at z = 0, the right one
     * translates: only body edges change length. */
    for (int v = 0; v < m->nv; v++) {
        x[3 * v] = m->x0[3 * v];
        x[3 * v + 1] = m->x0[3 * v + 1];
        x[3 * v + 2] = (1 + e) * m->x0[3 * v + 2];
    }
    double Ez = tp_model_energy(M, x, NULL), Cz = 9.0 / 16.0 * Y * e * e * A;
    fprintf(stderr, "axial: E %.6g continuum %.6g ratio %.5f (tol %.3g)\n", Ez, Cz, Ez / Cz, tol);
    assert_rel(Ez, Cz, tol);

    /* radial: (x, y) -> (1 + e)(x, y). The rim ring's edges (hoop chords,
     * lengthened by exactly e l0) sit between a body and a lid triangle: the
     * triangle-based count gives the body half of each. */
    double rim = 0;
    for (int k = 0; k < m->ne; k++) {
        int i = m->edge[2 * k], j = m->edge[2 * k + 1];
        if (m->vert_lid[i] && m->vert_lid[j] && m->ring[i] >= 0 && m->ring[j] >= 0)
            rim += 0.5 * ks * (e * m->l0[k]) * (e * m->l0[k]);
    }
    for (int v = 0; v < m->nv; v++) {
        x[3 * v] = (1 + e) * m->x0[3 * v];
        x[3 * v + 1] = (1 + e) * m->x0[3 * v + 1];
        x[3 * v + 2] = m->x0[3 * v + 2];
    }
    double Er = tp_model_energy(M, x, NULL), Cr = 9.0 / 16.0 * Y * e * e * A + 0.5 * rim;
    fprintf(stderr, "radial: E %.6g continuum %.6g ratio %.5f (tol %.3g)\n", Er, Cr, Er / Cr, tol);
    assert_rel(Er, Cr, tol);
    free(x);
    tp_model_free(&M);
    tp_mesh_free(&m);
}

/* The straight tube's bending energy: kb sum (1 - cos dihedral) over the body
 * hinges against B/2 (1/R0^2) area with B = sqrt3/2 kb. The discrete energy of
 * the inscribed lattice differs at O(edge^2/R0^2) (chords, 1 - cos against
 * theta^2/2: measured 2% at edge 0.35, within (edge/R0)^2/4), by the hoop
 * stretch s (d ln E/ds = -5/3, see dz_stretch) and by the hoop hinges on the
 * rims, which are free (rim_stiff = 0): in this lattice a hoop hinge carries
 * 1/9 of a hoop row's bending energy, so the triangle-based count misses
 * 1/(9 (nring - 1)) of the body's energy per rim; that is corrected for. */
static void test_bend_modulus(void **s)
{
    (void)s;
    tp_mesh *m = tube(TP_ALIGN_CIRCUMFERENTIAL, 0.35);
    const double kb = 0.3, B = sqrt(3.0) / 2 * kb, A = body_area(m);
    tp_model_params p = params(TP_TERM_BIT(TP_TERM_BEND), 0);
    p.kb = kb;
    p.lid_factor = 0; /* the flat lids store nothing anyway */
    tp_model *M = tp_model_create(m, &p);
    double E = tp_model_energy(M, m->x0, NULL);
    double C = 0.5 * B / (m->R0 * m->R0) * A * (1.0 - 2.0 / (9.0 * (m->nring - 1)));
    const double a = m->edge_mean / m->R0, tol = 0.25 * a * a + 3 * fabs(dz_stretch(m) - 1);
    fprintf(stderr, "bend: E %.6g continuum %.6g ratio %.5f (tol %.3g)\n", E, C, E / C, tol);
    assert_rel(E, C, tol);
    tp_model_free(&M);
    tp_mesh_free(&m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_stretch),
        cmocka_unit_test(test_bend_rim_free),
        cmocka_unit_test(test_bend_rim_stiff),
        cmocka_unit_test(test_pressure),
        cmocka_unit_test(test_hands),
        cmocka_unit_test(test_cm),
        cmocka_unit_test(test_all_terms),
        cmocka_unit_test(test_all_terms_longitudinal),
        cmocka_unit_test(test_terms_and_volume),
        cmocka_unit_test(test_load_derivatives),
        cmocka_unit_test(test_translation),
        cmocka_unit_test(test_rotation),
        cmocka_unit_test(test_gauge),
        cmocka_unit_test(test_determinism),
        cmocka_unit_test(test_colouring),
        cmocka_unit_test(test_counters),
        cmocka_unit_test(test_phases),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_stretch_moduli),
        cmocka_unit_test(test_bend_modulus),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
