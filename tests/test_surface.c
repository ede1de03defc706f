/* test_surface.c - discrete curvatures, the wrinkle extent and the stress
 * resultants (analysis/surface.h) against closed forms:
 *  - a cylinder of radius R: H = 1/(2R), K = 0, k1 = 1/R, k2 = 0,
 *    kappa_thth = 1/R; the same mesh mapped to an elliptic cylinder: the
 *    hoop curvature ab / (a^2 sin^2 t + b^2 cos^2 t)^(3/2) at parameter t;
 *  - theta_w of a synthetic curvature pair with a known peak;
 *  - a cylinder strained uniformly against the lattice's continuum law;
 *  - a pressurized tube at equilibrium: N_thth = p R, N_zz = p R / 2. */
#include <string.h>

#include "testutil.h"
#include "analysis/surface.h"
#include "io/case.h"
#include "model/model.h"
#include "solve/solve.h"

static tp_mesh *cylinder(double edge)
{
    tp_mesh_opts mo = { .R0 = 1, .L0 = 4, .edge = edge };
    tp_mesh *m = tp_mesh_create(&mo);
    assert_non_null(m);
    return m;
}

/* body vertices at least 4 rings from either rim: their one-rings (and
 * the vertex normals' one-rings) see only the smooth body */
static int interior(const tp_mesh *m, int v) { return m->ring[v] >= 4 && m->ring[v] <= m->nring - 5; }

/* Errors of the body interior's curvatures on a cylinder of radius R.
 * Tolerances, from the O(h^2) truncation of each estimate with h the edge
 * (h/R = 0.103 here, (h/R)^2 = 0.0106):
 *  - H: Meyer's cotangent operator on the inscribed polyhedron is second
 *    order on this near-equilateral lattice; measured relative error
 *    (h/R)^2 / 50, asserted at (h/R)^2 / 10;
 *  - K: the body lattice is a flat strip of triangles folded along its
 *    hoop-diagonal edges (a developable polyhedron), so every interior
 *    vertex's angles sum to 2 pi exactly: K = 0 to round-off (measured
 *    2e-13 / R^2: a few ulps of 2 pi over A ~ h^2); asserted below 1e-10;
 *  - k1 = H + sqrt(H^2 - K) inherits H's error; k2 = H - sqrt(H^2 - K) is
 *    then round-off like K;
 *  - kappa_thth from the quadric fit: the fourth-order term of the circle
 *    (u^4 / (8 R^3)) leaks into the fitted second derivative at relative
 *    O((h/R)^2); measured (h/R)^2 / 4, asserted at (h/R)^2 / 2.
 * And sum_i A_i equals the polyhedron's area in every branch of the mixed
 * rule (each triangle's shares sum to its area): asserted to 1e-12. */
static void test_cylinder_curvatures(void **s)
{
    (void)s;
    tp_mesh *m = cylinder(0.1);
    const double R = 1.5;
    double *x = malloc(sizeof *x * 3 * m->nv);
    for (int i = 0; i < 3 * m->nv; i++) x[i] = R * m->x0[i];
    double *H = malloc(sizeof *H * m->nv), *K = malloc(sizeof *K * m->nv), *k1 = malloc(sizeof *k1 * m->nv),
           *k2 = malloc(sizeof *k2 * m->nv), *kt = malloc(sizeof *kt * m->nv);
    tp_curvature_out co = { .H = H, .K = K, .k1 = k1, .k2 = k2, .kthth = kt };
    assert_int_equal(tp_surface_curvature(m, x, NULL, NULL, &co), TP_OK);
    const double h = R * m->edge_mean, e2 = (h / R) * (h / R);
    double eH = 0, eK = 0, e1 = 0, ek2 = 0, et = 0;
    int n = 0;
    for (int v = 0; v < m->nv; v++) {
        if (!interior(m, v)) continue;
        eH = fmax(eH, fabs(H[v] * 2 * R - 1));
        eK = fmax(eK, fabs(K[v]) * R * R);
        e1 = fmax(e1, fabs(k1[v] * R - 1));
        ek2 = fmax(ek2, fabs(k2[v]) * R);
        et = fmax(et, fabs(kt[v] * R - 1));
        n++;
    }
    fprintf(stderr, "cylinder (h/R)^2 %.3g: H %.3g K %.3g k1 %.3g k2 %.3g kthth %.3g (%d vertices)\n", e2, eH,
            eK, e1, ek2, et, n);
    assert_true(n > 1000);
    assert_true(eH < e2 / 10);
    assert_true(eK < 1e-10);
    assert_true(e1 < e2 / 10);
    assert_true(ek2 < 1e-10);
    assert_true(et < e2 / 2);
    double *A = malloc(sizeof *A * m->nv), SA = 0, St = 0;
    assert_int_equal(tp_surface_areas(m, x, A, NULL), TP_OK);
    for (int v = 0; v < m->nv; v++) SA += A[v];
    for (int t = 0; t < m->nt; t++) {
        const double *p0 = x + 3 * m->tri[3 * t], *p1 = x + 3 * m->tri[3 * t + 1], *p2 = x + 3 * m->tri[3 * t + 2];
        const double u[3] = { p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2] };
        const double w[3] = { p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2] };
        St += 0.5 * sqrt(pow(u[1] * w[2] - u[2] * w[1], 2) + pow(u[2] * w[0] - u[0] * w[2], 2) +
                         pow(u[0] * w[1] - u[1] * w[0], 2));
    }
    assert_rel(SA, St, 1e-12);
    free(A);
    free(x), free(H), free(K), free(k1), free(k2), free(kt);
    tp_mesh_free(&m);
}

/* The ellipse (a cos t, b sin t) has curvature ab / (a^2 sin^2 t + b^2
 * cos^2 t)^(3/2): a / b^2 at t = 0 (phi0 = 0) and b / a^2 at t = 90 deg.
 * (The task text pairs them the other way round; this is the closed form.)
 * The map x -> (a x, b y) sends the vertex at phi0 to parameter t = phi0,
 * and on any cylinder e_phi is exactly the cross-section tangent, so every
 * interior vertex can be checked. The mapped lattice is sheared (edges up to
 * a/b = 1.22 longer hoopwise) and the fit's error is O(h^2 kappa'' / kappa +
 * h^2 kappa^2), h kappa <= 0.11 * 1.36 = 0.15: measured 0.26% at worst
 * (phi0 = 0, the sharpest point), asserted at 1%. Meyer's H gives k1 = the
 * hoop curvature on any cylinder (k2 = 0): measured 0.1%, asserted at 1%. */
static void test_ellipse_hoop_curvature(void **s)
{
    (void)s;
    tp_mesh *m = cylinder(0.1);
    const double a = 1.1, b = 0.9;
    double *x = malloc(sizeof *x * 3 * m->nv), *kt = malloc(sizeof *kt * m->nv), *k1 = malloc(sizeof *k1 * m->nv);
    for (int v = 0; v < m->nv; v++) {
        x[3 * v] = a * m->x0[3 * v];
        x[3 * v + 1] = b * m->x0[3 * v + 1];
        x[3 * v + 2] = m->x0[3 * v + 2];
    }
    tp_curvature_out co = { .k1 = k1, .kthth = kt };
    assert_int_equal(tp_surface_curvature(m, x, NULL, NULL, &co), TP_OK);
    double et = 0, e1 = 0, k0 = 0, k90 = 0;
    for (int v = 0; v < m->nv; v++) {
        if (!interior(m, v)) continue;
        const double t = m->phi0[v], st = sin(t), ct = cos(t);
        const double kap = a * b / pow(a * a * st * st + b * b * ct * ct, 1.5);
        et = fmax(et, fabs(kt[v] / kap - 1));
        e1 = fmax(e1, fabs(k1[v] / kap - 1));
        if (fabs(t) < 1e-9) k0 = kt[v];
        if (fabs(t - M_PI / 2) < 1e-9) k90 = kt[v];
    }
    fprintf(stderr, "ellipse: kthth rel err %.3g, k1 %.3g; phi 0: %.6f vs %.6f, 90: %.6f vs %.6f\n", et, e1, k0,
            a / (b * b), k90, b / (a * a));
    assert_rel(k0, a / (b * b), 0.01);
    assert_rel(k90, b / (a * a), 0.01);
    assert_true(et < 0.01);
    assert_true(e1 < 0.01);
    free(x), free(kt), free(k1);
    tp_mesh_free(&m);
}

/* A synthetic pair: kappa_ref(phi) an ellipse-like cos(2 phi) profile and
 * kappa = kappa_ref + a Gaussian bump centred at theta* = 50 deg from the
 * compressed side on the x > 0 side (phi* = -40 deg), plus a smaller bump
 * on the other side and garbage outside the central rings (which must not
 * count). The parabolic refinement of a Gaussian of width sigma sampled at
 * spacing d = 2 pi / nper errs by O(d^3 / sigma^2): asserted at d / 10. */
static void test_theta_w(void **s)
{
    (void)s;
    tp_mesh *m = cylinder(0.1);
    double *k = malloc(sizeof *k * m->nv), *kr = malloc(sizeof *kr * m->nv);
    const double ts = 50 * M_PI / 180, ps = -M_PI / 2 + ts, sig = 0.3;
    int r0, r1;
    assert_int_equal(tp_surface_central_rings(m, 0.1, &r0, &r1), TP_OK);
    for (int v = 0; v < m->nv; v++) {
        const double p = m->phi0[v];
        kr[v] = 1 + 0.05 * cos(2 * p);
        double d1 = remainder(p - ps, 2 * M_PI), d2 = remainder(p - (-M_PI / 2 - ts), 2 * M_PI);
        k[v] = kr[v] + 0.2 * exp(-d1 * d1 / (2 * sig * sig)) + 0.1 * exp(-d2 * d2 / (2 * sig * sig));
        if (m->ring[v] < r0 || m->ring[v] > r1) k[v] += (m->phi0[v] > 2) ? 5 : 0;
    }
    double tw, *prof = malloc(sizeof *prof * m->nper), *phi = malloc(sizeof *phi * m->nper);
    assert_int_equal(tp_surface_theta_w(m, k, kr, 0.1, 1, &tw, prof, phi), TP_OK);
    const double d = 2 * M_PI / m->nper;
    fprintf(stderr, "theta_w %.5f rad (%.3f deg), expected %.5f, column step %.4f\n", tw, tw * 180 / M_PI, ts, d);
    assert_close(tw, ts, d / 10);
    /* smoothing over 3 columns keeps a symmetric peak in place */
    assert_int_equal(tp_surface_theta_w(m, k, kr, 0.1, 3, &tw, NULL, NULL), TP_OK);
    assert_close(tw, ts, d / 10);
    assert_int_equal(tp_surface_theta_w(m, k, kr, 0.1, 2, &tw, NULL, NULL), TP_ERR_INPUT);
    free(k), free(kr), free(prof), free(phi);
    tp_mesh_free(&m);
}

static double body_mean(const tp_mesh *m, const double *f, int r0, int r1)
{
    double s = 0;
    int n = 0;
    for (int v = 0; v < m->nv; v++)
        if (m->ring[v] >= r0 && m->ring[v] <= r1) s += f[v], n++;
    return s / n;
}

/* Uniform strain of the tube, (x, y) -> (1 + e)(x, y), z -> (1 + f) z,
 * against N = Y/(1 - nu^2) [[1, nu], [nu, 1]] (eps_zz, eps_thth) with
 * Y = 2 ks/sqrt3, nu = 1/3. The lattice on the tube is not exactly
 * equilateral: test_model's modulus check bounds the energy mismatch by
 * (h/R)^2 / 4 + 3 |dz stretch - 1| (2.9% here); stresses, the energy's
 * first derivative, carry the same relative error. Asserted per interior
 * vertex at that bound plus 0.5% (measured worst: 1.3%, N_zz under axial
 * strain); strains of 1e-4 keep the spring nonlinearity (relative O(e))
 * out. N_zth vanishes by the mirror symmetry (z -> -z about the vertex) of
 * each body vertex's one-ring: round-off, asserted below 1e-8 of N. */
static void test_uniform_strain(void **s)
{
    (void)s;
    tp_mesh *m = cylinder(0.1);
    const double ks = 0.8, Y = 2 * ks / sqrt(3.0), nu = 1.0 / 3, C = Y / (1 - nu * nu);
    const double ch = 2 * sin(M_PI / m->nper), cd = 2 * sin(M_PI / (2 * m->nper));
    const double dzs = m->hoop_dz / sqrt(ch * ch - cd * cd);
    const double tol = 0.25 * m->edge_mean * m->edge_mean + 3 * fabs(dzs - 1) + 0.005;
    double *x = malloc(sizeof *x * 3 * m->nv), *zz = malloc(sizeof *zz * m->nv), *tt = malloc(sizeof *tt * m->nv),
           *zt = malloc(sizeof *zt * m->nv);
    const double cases[2][2] = { { 1e-4, 0 }, { 0, 1e-4 } };
    for (int c = 0; c < 2; c++) {
        const double e = cases[c][0], f = cases[c][1];
        for (int v = 0; v < m->nv; v++) {
            x[3 * v] = (1 + e) * m->x0[3 * v];
            x[3 * v + 1] = (1 + e) * m->x0[3 * v + 1];
            x[3 * v + 2] = (1 + f) * m->x0[3 * v + 2];
        }
        tp_stress_out so = { .Nzz = zz, .Nthth = tt, .Nzth = zt };
        assert_int_equal(tp_surface_stress(m, x, ks, NULL, NULL, &so), TP_OK);
        const double Ezz = C * (f + nu * e), Ett = C * (e + nu * f), big = fmax(Ezz, Ett);
        double dzz = 0, dtt = 0, dzt = 0;
        for (int v = 0; v < m->nv; v++) {
            if (!interior(m, v)) continue;
            dzz = fmax(dzz, fabs(zz[v] - Ezz) / big);
            dtt = fmax(dtt, fabs(tt[v] - Ett) / big);
            dzt = fmax(dzt, fabs(zt[v]) / big);
        }
        fprintf(stderr, "strain e %g f %g: Nzz %.6g (%.6g) Nthth %.6g (%.6g); max dev %.3g %.3g zth %.3g tol %.3g\n",
                e, f, body_mean(m, zz, 4, m->nring - 5), Ezz, body_mean(m, tt, 4, m->nring - 5), Ett, dzz, dtt, dzt,
                tol);
        assert_true(dzz < tol);
        assert_true(dtt < tol);
        assert_true(dzt < 1e-8);
    }
    free(x), free(zz), free(tt), free(zt);
    tp_mesh_free(&m);
}

static int top_vertex(const tp_mesh *m)
{
    for (int v = 0; v < m->nv; v++)
        if (m->ring[v] == m->nring / 2 && fabs(m->x0[3 * v]) < 1e-12 && m->x0[3 * v + 1] > 0) return v;
    return 0;
}

/* A closed membrane tube at pressure p: N_thth = p R, N_zz = p R / 2
 * (hoop and end-cap force balance), R the deformed radius. Bending
 * perturbs this by alpha^2 / p_hat = 0.2% (alpha = 0.002, p = 2e-3, as in
 * test_solve), the lids are excluded by the central half of an L = 8 tube.
 * The virial of the discrete lattice matches the continuum stress to the
 * lattice's O(h^2) geometric error (see test_uniform_strain; ~1% at
 * h = 0.15): measured N_thth -0.8%, N_zz -0.1%; asserted at 2% on the
 * central means, and likewise for the innermost-line mean of N_zz. */
static void test_pressurized(void **s)
{
    (void)s;
    tp_mesh_opts mo = { .R0 = 1, .L0 = 8, .edge = 0.15 };
    tp_mesh *m = tp_mesh_create(&mo);
    assert_non_null(m);
    const double p = 2e-3, alpha = 0.002, ks = sqrt(3.0) / 2;
    tp_model_params par = { .ks = ks, .kb = 2 / sqrt(3.0) * alpha * alpha, .p = p,
                            .ktau = 14 * ks * m->edge_mean * m->edge_mean, .kcm = 0.5 * ks, .theta = 0,
                            .lid_factor = 1, .gauge_rotation = 1, .terms = 31 };
    tp_model *M = tp_model_create(m, &par);
    assert_non_null(M);
    tp_hess *Hs = tp_hess_create(m, top_vertex(m), 4);
    double *x = malloc(sizeof *x * 3 * m->nv);
    memcpy(x, m->x0, sizeof *x * 3 * m->nv);
    tp_solve_opts o = { .ftol = 1e-12, .xtol = 1e-10, .maxiter = 50, .indefinite = TP_INDEF_SHIFT };
    tp_solve_stats st;
    assert_int_equal(tp_newton(M, Hs, x, &o, &st), TP_OK);
    assert_int_equal(st.reason, TP_CONVERGED);
    int r0, r1;
    assert_int_equal(tp_surface_central_rings(m, 0.5, &r0, &r1), TP_OK);
    double R = 0;
    int n = 0;
    for (int v = 0; v < m->nv; v++)
        if (m->ring[v] >= r0 && m->ring[v] <= r1) R += hypot(x[3 * v], x[3 * v + 1]), n++;
    R /= n;
    double *zz = malloc(sizeof *zz * m->nv), *tt = malloc(sizeof *tt * m->nv);
    tp_stress_out so = { .Nzz = zz, .Nthth = tt };
    assert_int_equal(tp_surface_stress(m, x, ks, NULL, NULL, &so), TP_OK);
    const double Nzz = body_mean(m, zz, r0, r1), Ntt = body_mean(m, tt, r0, r1);
    double Nin;
    int cnt;
    assert_int_equal(tp_surface_inner_mean(m, zz, 0.5, &Nin, &cnt), TP_OK);
    fprintf(stderr, "pressurized: R %.6f Nthth/pR %.5f Nzz/(pR/2) %.5f inner Nzz/(pR/2) %.5f (%d rings)\n", R,
            Ntt / (p * R), Nzz / (p * R / 2), Nin / (p * R / 2), cnt);
    assert_rel(Ntt, p * R, 0.02);
    assert_rel(Nzz, p * R / 2, 0.02);
    assert_rel(Nin, p * R / 2, 0.02);
    assert_int_equal(cnt, r1 - r0 + 1);
    free(x), free(zz), free(tt);
    tp_hess_free(&Hs);
    tp_model_free(&M);
    tp_mesh_free(&m);
}

/* NaN in x is reported, never returned. */
static void test_errors(void **s)
{
    (void)s;
    tp_mesh *m = cylinder(0.3);
    double *x = malloc(sizeof *x * 3 * m->nv), *H = malloc(sizeof *H * m->nv);
    memcpy(x, m->x0, sizeof *x * 3 * m->nv);
    x[7] = NAN;
    tp_curvature_out co = { .H = H };
    assert_int_equal(tp_surface_curvature(m, x, NULL, NULL, &co), TP_ERR_NUMERIC);
    tp_stress_out so = { .Nzz = H };
    assert_int_equal(tp_surface_stress(m, x, 1, NULL, NULL, &so), TP_ERR_NUMERIC);
    int r0, r1;
    assert_int_equal(tp_surface_central_rings(m, 0, &r0, &r1), TP_ERR_INPUT);
    free(x), free(H);
    tp_mesh_free(&m);
}

int main(void)
{
    const struct CMUnitTest t[] = {
        cmocka_unit_test(test_cylinder_curvatures), cmocka_unit_test(test_ellipse_hoop_curvature),
        cmocka_unit_test(test_theta_w),             cmocka_unit_test(test_uniform_strain),
        cmocka_unit_test(test_pressurized),         cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests(t, NULL, NULL);
}
