/* test_theory.c - analysis/theory against independent derivations.
 *
 * Reference values come from NOTES.md section 4 and from computations done
 * here independently of theory.c: long-double residuals, a bisection of the
 * p = 0 cubic in shell units, Simpson quadrature of the section integrals,
 * and the asymptotic expansions derived in the comments of each test.
 * Tolerances are stated where used, as rounding bounds or as the size of the
 * first neglected term of an expansion.
 */
#include "testutil.h"

#include <float.h>
#include <string.h>
#include <sys/wait.h>

#include <cjson/cJSON.h>

#include "analysis/theory.h"

#define PI 3.14159265358979323846
#define PIL 3.141592653589793238462643383279502884L

/* ---- independent helpers -------------------------------------------------- */

/* 2 K (sin th - th cos th) - pi p, in long double (64-bit mantissa): its
 * rounding, ~ LDBL_EPSILON * 2K (1 + th), is far below double precision. */
static long double tft_residual(double p, double K, double th)
{
    long double t = th;
    return 2.0L * K * (sinl(t) - t * cosl(t)) - PIL * p;
}

/* Smallest positive root of kb^3 - 6 kb^2 - 12 kb + 24 (Qiu's cubic at p = 0
 * divided by alpha^3 * 2/3), by plain bisection on [0, 2] where it changes
 * sign once (value 24 at 0, -32 at 2). */
static double kb_w_bisect(void)
{
    double lo = 0.0, hi = 2.0;
    for (int i = 0; i < 200; i++) {
        double m = 0.5 * (lo + hi), f = ((m - 6.0) * m - 12.0) * m + 24.0;
        if (f > 0) lo = m; else hi = m;
    }
    return 0.5 * (lo + hi);
}

/* Composite Simpson of the corrected section integrals. With 4000 intervals
 * h = 7.9e-4 and |f''''| <= (1 + 2|a2|)^4 ~ 10: error <= pi h^4 10 / 180 ~ 7e-14. */
static void radii_simpson(double a2, double *Rx, double *Ry)
{
    const int n = 4000;
    double h = PI / n, sx = 0.0, sy = 0.0;
    for (int i = 0; i <= n; i++) {
        double w = (i == 0 || i == n) ? 1.0 : (i & 1) ? 4.0 : 2.0;
        double mx = -0.5 * PI + i * h, my = i * h;
        sx += w * cos(mx + a2 * sin(2.0 * mx));
        sy += w * sin(my + a2 * sin(2.0 * my));
    }
    *Rx = 0.5 * sx * h / 3.0;
    *Ry = 0.5 * sy * h / 3.0;
}

/* ---- conversions ------------------------------------------------------------ */

static void test_conversions(void **state)
{
    (void)state;
    double K, k;
    assert_int_equal(tp_theory_K_from_kappa(1.0, &K), TP_OK);
    assert_close(K, 0.5, 0.0); /* exact in binary */
    assert_int_equal(tp_theory_kappa_from_K(0.5, &k), TP_OK);
    assert_close(k, 1.0, 0.0);
    uint64_t s = 12345;
    for (int i = 0; i < 100; i++) {
        double K0 = 0.5 * (tu_rand(&s) + 1.0) * 0.99, K1;
        assert_int_equal(tp_theory_kappa_from_K(K0, &k), TP_OK);
        assert_int_equal(tp_theory_K_from_kappa(k, &K1), TP_OK);
        /* two divisions and two additions: a few ulps, amplified by 1/(1-K) <= 100 */
        assert_close(K1, K0, 400 * DBL_EPSILON);
    }
    assert_int_equal(tp_theory_kappa_from_K(1.0, &k), TP_ERR_INPUT);
    assert_int_equal(tp_theory_kappa_from_K(-0.1, &k), TP_ERR_INPUT);
    assert_int_equal(tp_theory_K_from_kappa(NAN, &K), TP_ERR_INPUT);
}

/* ---- TFT ------------------------------------------------------------------------ */

static void test_tft_before_wrinkling(void **state)
{
    (void)state;
    const double p = 0.026;
    assert_close(tp_theory_tft_K_w(p), 0.013, 1e-17);
    assert_close(tp_theory_tft_M_w(p), PI * 0.013, 1e-17);
    for (int i = 0; i <= 10; i++) {
        double K = tp_theory_tft_K_w(p) * (i / 10.0), M, tw, th0; /* <= K_w exactly */
        assert_int_equal(tp_theory_tft_M(p, K, &M, &tw), TP_OK);
        assert_int_equal(tp_theory_tft_theta0(p, K, &th0, NULL), TP_OK);
        assert_close(M, PI * K, 0.0);
        assert_close(tw, 0.0, 0.0);
        assert_close(th0, PI, 0.0);
        assert_close(tp_theory_n_z_linear(p, K), 0.013 - K, 1e-17);
    }
}

/* The root of 2 K (sin th0 - th0 cos th0) = pi p from onset to collapse.
 * Solved to 1e-14 relative in th0 (or in theta_w near onset), where f ~ th0^3
 * (collapse side): residual <= 3e-14 pi p; near onset f is flat and the
 * residual is smaller still. Budget: 1e-13 pi p + the long-double rounding. */
static void test_tft_theta0_residual(void **state)
{
    (void)state;
    const double ps[] = { 0.026, 0.088, 0.164, 0.6 };
    const double r[] = { 1 + 1e-12, 1 + 1e-8, 1 + 1e-4, 1.01, 1.2, 1.5, 2.0, 3.0,
                         10.0, 1e2, 1e4, 1e6, 1e9 };
    for (size_t i = 0; i < sizeof ps / sizeof ps[0]; i++)
        for (size_t j = 0; j < sizeof r / sizeof r[0]; j++) {
            double p = ps[i], K = 0.5 * p * r[j], th0, tw;
            assert_int_equal(tp_theory_tft_theta0(p, K, &th0, &tw), TP_OK);
            assert_true(th0 > 0.0 && th0 < PI);
            assert_close(th0 + tw, PI, 4 * DBL_EPSILON);
            double res = (double)tft_residual(p, K, th0);
            double tol = 1e-13 * PI * p + 64 * LDBL_EPSILON * 2 * K * (1 + th0);
            assert_close(res, 0.0, tol);
            /* Near onset the residual is blind to theta_w (f'(pi) = 0): check
             * the equation in d = theta_w instead, pi - f(pi - d) =
             * 2 pi sin^2(d/2) - f(d) = pi (2K - p) / (2K), relative 1e-13. */
            if (tw < 0.5 * PI) {
                long double d = tw, sd = sinl(0.5L * d);
                long double h = 2 * PIL * sd * sd - (sinl(d) - d * cosl(d));
                long double q = PIL * (2.0L * K - p) / (2.0L * K);
                assert_close((double)((h - q) / q), 0.0, 1e-13);
            }
        }
}

/* Near onset, K = K_w (1 + e): with d = theta_w, pi - f(pi - d) = pi d^2/2 -
 * d^3/3 - pi d^4/24 + ..., so d = sqrt(2e/(1+e)) (1 + d/(3 pi) + 0.058 d^2 +
 * ...): the remainder is bounded by d^2. The torque is M = K (pi - g(d)) with
 * g(d) = 2d^3/3 - 2d^5/15 + ...: pi K - M = 2 K d^3/3 to within K d^5/7. M is
 * therefore continuous with slope pi at K_w. */
static void test_tft_continuity_at_onset(void **state)
{
    (void)state;
    const double p = 0.088, Kw = 0.5 * p, Mw = PI * Kw;
    const double es[] = { 1e-10, 1e-8, 1e-6, 1e-4, 1e-2 };
    for (size_t i = 0; i < sizeof es / sizeof es[0]; i++) {
        double e = es[i], K = Kw * (1 + e), M, d, Mb;
        assert_int_equal(tp_theory_tft_M(p, K, &M, &d), TP_OK);
        /* K carries a rounding error of 1e-16 relative, i.e. 1e-6 of e = 1e-10:
         * use the e that K represents, (2K - p)/p (exact by Sterbenz). The
         * solver's 1e-14 adds to the d^2 remainder. */
        double ee = (2 * K - p) / p, d0 = sqrt(2 * ee / (1 + ee));
        assert_close(d / d0, 1 + d / (3 * PI), d * d + 1e-13);
        /* plus the rounding of pi K and of M (~ 2 eps pi K) */
        assert_close(PI * K - M, 2 * K * d * d * d / 3, K * pow(d, 5) / 7 + 4 * DBL_EPSILON * PI * K);
        /* continuity: |M - M_w| <= pi |K - K_w| on both sides */
        assert_true(fabs(M - Mw) <= PI * (K - Kw) * (1 + 1e-12));
        double Kb = Kw * (1 - e);
        assert_int_equal(tp_theory_tft_M(p, Kb, &Mb, NULL), TP_OK);
        assert_close(Mb, PI * Kb, 0.0);
    }
}

/* Collapse limit. With c = pi p / (2K) -> 0: f = th^3/3 - th^5/30 + th^7/840,
 * g = 2th^3/3 - 2th^5/15 + 4th^7/315, so g - 2f = -th^5/15 + 13 th^7/1260 and
 *   pi p - M = K (2f - g) = K th^5/15 (1 - 13 th^2/84),
 *   th^3 (1 - th^2/10 + ...) = 3c  =>  th^5 = (3c)^(5/3) (1 + th^2/6 + ...).
 * Relative defect: (pi p - M)/(pi p) = L (1 + th^2/84 + O(th^4)), with
 * L = K (3c)^(5/3) / (15 pi p) = 0.2811 (K/p)^(-2/3). At K = 1e4 p that is
 * 6.1e-4, not 1e-6: a relative 1e-6 needs K > 1.5e8 p, checked at 1e9 p
 * (defect 2.8e-7). The O(th^4) remainder is bounded by th^4 (coefficients of
 * these series are all below 1; measured, it is about 4e-4 th^4). */
static void test_tft_collapse_limit(void **state)
{
    (void)state;
    const double p = 0.026;
    const double r[] = { 1e2, 1e3, 1e4, 1e6, 1e8 };
    for (size_t i = 0; i < sizeof r / sizeof r[0]; i++) {
        double K = r[i] * p, M, tw;
        assert_int_equal(tp_theory_tft_M(p, K, &M, &tw), TP_OK);
        double th = PI - tw, c = PI * p / (2 * K);
        double L = K * pow(3 * c, 5.0 / 3.0) / (15 * PI * p);
        double dev = (PI * p - M) / (PI * p);
        assert_true(M < PI * p);
        /* + rounding: M carries ~2 eps relative, dev = 1 - M/(pi p) then
         * carries 2 eps / dev ~ 2 eps / L in dev / L */
        assert_close(dev / L, 1 + th * th / 84, pow(th, 4) + 8 * DBL_EPSILON / L);
    }
    double M;
    assert_int_equal(tp_theory_tft_M(p, 1e4 * p, &M, NULL), TP_OK);
    assert_close((PI * p - M) / (PI * p), 6.06e-4, 0.01e-4);
    assert_int_equal(tp_theory_tft_M(p, 1e9 * p, &M, NULL), TP_OK);
    assert_rel(M, PI * p, 1e-6);
}

/* Torque increases with K, stays below both pi K and pi p after onset. */
static void test_tft_monotone(void **state)
{
    (void)state;
    const double p = 0.164;
    double Mprev = 0.0;
    for (int i = 1; i <= 400; i++) {
        double K = 0.002 * i, M;
        assert_int_equal(tp_theory_tft_M(p, K, &M, NULL), TP_OK);
        assert_true(M > Mprev);
        assert_true(M <= PI * K && M < PI * p);
        Mprev = M;
    }
    /* p = 0: TFT has no stiffness once bent (the whole circumference but one
     * point wrinkles), M = 0. */
    double M, tw;
    assert_int_equal(tp_theory_tft_M(0.0, 0.01, &M, &tw), TP_OK);
    assert_close(M, 0.0, 0.0);
    assert_close(tw, PI, 0.0);
    assert_int_equal(tp_theory_tft_M(-0.1, 0.01, &M, NULL), TP_ERR_INPUT);
    assert_int_equal(tp_theory_tft_M(0.1, NAN, &M, NULL), TP_ERR_INPUT);
}

/* ---- Qiu ------------------------------------------------------------------------ */

/* p = 0: the cubic scales as alpha^3 (2/3)(kb^3 - 6 kb^2 - 12 kb + 24), kb =
 * k / alpha, so kappa_bar_w is independent of alpha: 1.320 (NOTES), and
 * matches the bisection to the solver's 1e-14 (times a few for rounding). */
static void test_qiu_unpressurized(void **state)
{
    (void)state;
    const double kb_ref = kb_w_bisect();
    const double as[] = { 1e-4, 0.00245, 0.02 };
    for (size_t i = 0; i < 3; i++) {
        double a = as[i], k;
        assert_int_equal(tp_theory_qiu_kappa_w(0.0, a, &k), TP_OK);
        assert_close(k / a, 1.320, 1e-3);
        assert_rel(k / a, kb_ref, 1e-13);
        /* smallest positive root: F > 0 on (0, k) */
        for (int j = 0; j < 100; j++) assert_true(tp_theory_qiu_cubic(0.0, a, k * j / 100.0) > 0);
        /* Qiu's torque reduces to Brazier's in shell units */
        for (int j = 0; j <= 20; j++) {
            double kb = 0.15 * j;
            assert_close(tp_theory_qiu_M(0.0, a, kb * a) / a, tp_theory_brazier_M_bar(kb),
                         1e-13 * (1 + fabs(tp_theory_brazier_M_bar(kb))));
        }
    }
    /* The section at onset: NOTES' Rx = 1.1318, Ry = 0.8430 (to 1e-3, the
     * figures quoted), and the Bessel series against Simpson (7e-14 budget). */
    tp_theory_onset on;
    assert_int_equal(tp_theory_onset_compute(0.0, 0.00245, &on), TP_OK);
    assert_close(on.qiu_a2_w, -kb_ref * kb_ref / 8, 1e-13);
    assert_close(on.qiu_Rx_w, 1.1318, 1e-3);
    assert_close(on.qiu_Ry_w, 0.8430, 1e-3);
    double sx, sy;
    radii_simpson(on.qiu_a2_w, &sx, &sy);
    assert_close(on.qiu_Rx_w, sx, 1e-12);
    assert_close(on.qiu_Ry_w, sy, 1e-12);
    /* First order: signs right (Rx > R > Ry), off by the second-order term
     * Rx_lin - Rx = Ry_lin - Ry = (4/15) a2^2 + O(a2^3) (from cos(mu + e) =
     * cos mu - e sin mu - e^2 cos mu / 2 and int sin^2(2mu) cos mu = 16/15). */
    double a2 = on.qiu_a2_w;
    assert_true(on.qiu_Rx_lin_w > 1.0 && on.qiu_Ry_lin_w < 1.0);
    assert_close(on.qiu_Rx_lin_w, 1 - 2 * a2 / 3, 1e-15);
    assert_close(on.qiu_Rx_lin_w - on.qiu_Rx_w, 4 * a2 * a2 / 15, fabs(a2 * a2 * a2));
    assert_close(on.qiu_Ry_lin_w - on.qiu_Ry_w, 4 * a2 * a2 / 15, fabs(a2 * a2 * a2));
    /* Series against Simpson over the whole allowed range of a2 */
    for (int j = -10; j <= 10; j++) {
        double rx, ry;
        assert_int_equal(tp_theory_section_radii(0.1 * j, &rx, &ry), TP_OK);
        radii_simpson(0.1 * j, &sx, &sy);
        assert_close(rx, sx, 1e-12);
        assert_close(ry, sy, 1e-12);
    }
    assert_int_equal(tp_theory_section_radii(1.5, &sx, &sy), TP_ERR_INPUT);
}

/* k = k1 + x, k1 = p/2 + 2 alpha, G(k) = (2k/3 - 4 alpha) k^2, s = alpha^2 +
 * p/3: 8 s x = G(k1 + x) = G(k1) + G'(k1) x + ..., so x = delta (1 + c1 + ...)
 * with delta = G(k1)/(8s), c1 = G'(k1)/(8s) ~ 3p/16: |k - k1 - delta| is of
 * order |c1 delta|, bounded by 2 |c1 delta| plus the O(delta^2/k1) rest. */
static void test_qiu_first_order(void **state)
{
    (void)state;
    const double pa[][2] = { { 0.01, 1e-4 }, { 0.026, 0.00245 }, { 0.002, 1e-5 }, { 0.05, 1e-3 } };
    for (size_t i = 0; i < sizeof pa / sizeof pa[0]; i++) {
        double p = pa[i][0], a = pa[i][1], k;
        assert_int_equal(tp_theory_qiu_kappa_w(p, a, &k), TP_OK);
        double s = a * a + p / 3, k1 = 0.5 * p + 2 * a;
        double delta = (2 * k1 / 3 - 4 * a) * k1 * k1 / (8 * s);
        double c1 = (2 * k1 * k1 - 8 * a * k1) / (8 * s);
        assert_true(fabs(delta) < 0.02 * k1); /* the regime the expansion is for */
        assert_close(k, k1, 1.1 * fabs(delta));
        assert_close(k - k1, delta, 2 * fabs(c1 * delta) + 4 * delta * delta / k1);
        assert_close(tp_theory_qiu_cubic(p, a, k), 0.0, 64 * DBL_EPSILON * 8 * s * k1);
    }
    /* No root: at alpha = 0 the cubic is (2/3)(k^3 - 4pk + 2p^2), with a
     * double root k = 16/9 at p = 64/27 and no positive root beyond; that lies
     * outside p_hat in [0, 2), so inside the domain a root always exists. */
    const double pc = 64.0 / 27.0;
    assert_close(tp_theory_qiu_cubic(pc, 0.0, 16.0 / 9.0), 0.0, 1e-14);
    assert_true(tp_theory_qiu_cubic(2.5, 0.0, 2 * sqrt(2.5 / 3)) > 0); /* minimum > 0 */
    double k = -1;
    assert_int_equal(tp_theory_qiu_kappa_w(1.99, 0.0, &k), TP_OK);
    assert_true(k > 0 && k <= 2 * sqrt(1.99 / 3));
    assert_close(tp_theory_qiu_cubic(1.99, 0.0, k), 0.0, 1e-13);
}

/* ---- Brazier -------------------------------------------------------------------- */

static void test_brazier(void **state)
{
    (void)state;
    double kb, M;
    tp_theory_brazier_max(&kb, &M);
    assert_close(kb, 1.633, 5e-4);
    assert_close(M, 3.42, 5e-3);
    assert_close(tp_theory_brazier_M_bar(kb), M, 1e-14);
    /* central difference of a cubic: M'(kb) + M''' h^2 / 6 = -pi h^2 / 8 exactly */
    double h = 1e-3;
    double cd = (tp_theory_brazier_M_bar(kb + h) - tp_theory_brazier_M_bar(kb - h)) / (2 * h);
    assert_close(cd, -PI * h * h / 8, 1e-11);
    assert_true(tp_theory_brazier_M_bar(kb + h) < M && tp_theory_brazier_M_bar(kb - h) < M);
    /* wrinkling (1.320) comes before the Brazier maximum */
    assert_true(kb_w_bisect() < kb);
}

/* ---- straight tube ----------------------------------------------------------------- */

static void test_strains_and_moduli(void **state)
{
    (void)state;
    double et, ez;
    tp_theory_pressurized_strains(0.026, 1.0 / 3.0, &et, &ez);
    assert_rel(et, 5.0 / 6.0 * 0.026, 4 * DBL_EPSILON);
    assert_rel(ez, 1.0 / 6.0 * 0.026, 8 * DBL_EPSILON);

    /* Synthetic slopes from known (Y, nu): a = (1 - nu/2)/Y, b = (1/2 - nu)/Y
     * (R0 = 1). The inversion is a handful of operations: 32 eps relative. */
    const double cases[][2] = { { 1.0, 1.0 / 3.0 }, { 0.87, 0.29 }, { 1.3, 0.45 },
                                { 0.6, -0.2 }, { 1.0, 0.5 } };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        double Y = cases[i][0], nu = cases[i][1], Ye, nue;
        double a = (1 - nu / 2) / Y, b = (0.5 - nu) / Y;
        assert_int_equal(tp_theory_effective_moduli(a, b, &Ye, &nue), TP_OK);
        assert_rel(Ye, Y, 32 * DBL_EPSILON);
        assert_close(nue, nu, 32 * DBL_EPSILON);
        /* The paper's printed eq. E_eff carries an extra factor a: it would
         * return a Y_eff = 3a / (2(2a - b)), wrong unless a = 1. */
        if (fabs(a - 1) > 0.1) assert_true(fabs(1.5 * a / (2 * a - b) - Y) > 1e-3);
    }
    double Ye = -7, nue = -7;
    assert_int_equal(tp_theory_effective_moduli(0.1, 0.3, &Ye, &nue), TP_ERR_INPUT);
    assert_int_equal(tp_theory_effective_moduli(NAN, 0.1, &Ye, &nue), TP_ERR_INPUT);
    assert_int_equal(tp_theory_effective_moduli(1.0, -1.1, &Ye, &nue), TP_ERR_INPUT); /* nu < -1 */
    assert_close(Ye, -7, 0);
}

/* ---- wrinkle geometry and the onset table --------------------------------------- */

static void test_amp_lambda(void **state)
{
    (void)state;
    /* theta_w = pi/2 recovers Mahadevan's 4 / pi^3 (SI section VIII) */
    assert_rel(tp_theory_amp_lambda_sq(0.5 * PI, 0.03, 0.01), 4 / (PI * PI * PI) * 0.02, 1e-15);
    assert_rel(tp_theory_amp_lambda_sq(0.0, 0.03, 0.01), 2 / (PI * PI) * 0.02, 1e-15);
    assert_close(tp_theory_amp_lambda_sq(1.0, 0.01, 0.01), 0.0, 0.0);
    assert_close(tp_theory_amp_lambda_sq(1.0, 0.005, 0.01), 0.0, 0.0);
    /* both sides of the small-angle branch (t = 1e-4) against long-double
     * sin(t)/t: a few roundings, 8 eps */
    const double ts[] = { 0.99999e-4, 1.00001e-4, 3e-5, 0.3 };
    for (int i = 0; i < 4; i++) {
        long double t = ts[i];
        double ref = (double)(2.0L * sinl(t) / t / (PIL * PIL));
        assert_rel(tp_theory_amp_lambda_sq(ts[i], 1, 0), ref, 8 * DBL_EPSILON);
    }
}

static void test_onset_and_point(void **state)
{
    (void)state;
    const double p = 0.026, a = 0.00245;
    tp_theory_onset on;
    assert_int_equal(tp_theory_onset_compute(p, a, &on), TP_OK);
    assert_close(on.tft_K_w, 0.013, 1e-17);
    assert_close(on.tft_M_w, PI * 0.013, 1e-16);
    assert_close(on.tft_nc_K_w, 0.0179, 1e-16);
    assert_close(on.N_c, 0.0049, 1e-17);
    assert_close(on.lambda_sw, 0.311, 1e-3); /* NOTES: 0.31 R, 78 nm at R0 = 250 nm */
    assert_close(on.tft_M_collapse, PI * p, 1e-16);
    /* N_c moves the onset by 38% of p/2 here (NOTES) */
    assert_close((on.tft_nc_K_w - on.tft_K_w) / on.tft_K_w, 0.38, 0.005);
    assert_close(on.qiu_K_w, on.qiu_kappa_w / (1 + on.qiu_kappa_w), 1e-17);
    assert_close(on.qiu_M_w, tp_theory_qiu_M(p, a, on.qiu_kappa_w), 0.0);

    tp_theory_point pt;
    assert_int_equal(tp_theory_point_compute(&on, 0.02, &pt), TP_OK);
    assert_true(pt.tft_wrinkled && pt.qiu_past_onset && pt.qiu_section_ok);
    assert_close(pt.kappa_hat, 0.02 / 0.98, 1e-17);
    assert_close(pt.n_z_linear, -0.007, 1e-16);
    assert_close(pt.tft_n_z, 0.0, 0.0);
    assert_close(pt.tft_theta0 + pt.tft_theta_w, PI, 4e-16);
    assert_rel(pt.amp_lambda_sq, 2 * sin(pt.tft_theta_w) / (PI * PI * pt.tft_theta_w) * 0.007,
               1e-14);
    assert_int_equal(tp_theory_point_compute(&on, 0.01, &pt), TP_OK);
    assert_true(!pt.tft_wrinkled && !pt.qiu_past_onset);
    assert_close(pt.tft_M, PI * 0.01, 0.0);
    assert_close(pt.tft_n_z, 0.003, 1e-16);
    assert_close(pt.amp_lambda_sq, 0.0, 0.0);

    /* out of domain: reported, outputs untouched */
    pt.tft_M = 42;
    assert_int_equal(tp_theory_point_compute(&on, 1.0, &pt), TP_ERR_INPUT);
    assert_close(pt.tft_M, 42, 0);
    assert_int_equal(tp_theory_point_compute(NULL, 0.1, &pt), TP_ERR_INPUT);
    assert_int_equal(tp_theory_onset_compute(-0.01, a, &on), TP_ERR_INPUT);
    assert_int_equal(tp_theory_onset_compute(2.0, a, &on), TP_ERR_INPUT);
    assert_int_equal(tp_theory_onset_compute(0.0, 0.0, &on), TP_ERR_INPUT);
    assert_int_equal(tp_theory_onset_compute(0.1, NAN, &on), TP_ERR_INPUT);
    assert_true(strlen(tp_error_msg()) > 0);
}

/* ---- the CLI, through the built program when the test runner provides it ------ */

static int run(const char *bin, const char *args, char *out, size_t nout)
{
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "'%s' theory %s 2>/dev/null", bin, args);
    FILE *f = popen(cmd, "r");
    if (!f) return -1;
    size_t n = fread(out, 1, nout - 1, f);
    out[n] = '\0';
    int st = pclose(f);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static void test_cli(void **state)
{
    (void)state;
    const char *bin = getenv("TP_BIN");
    static char out[1 << 16];
    if (!bin || run(bin, "--help", out, sizeof out) != 0 || !strstr(out, "--curve")) {
        print_message("TP_BIN not set or without a theory subcommand: CLI test skipped\n");
        skip();
    }
    assert_int_equal(run(bin, "--p_hat abc", out, sizeof out), 2);
    assert_int_equal(run(bin, "--p_hat -1", out, sizeof out), 2);
    assert_int_equal(run(bin, "--bogus 1", out, sizeof out), 2);
    assert_int_equal(run(bin, "--curve 0:0.1", out, sizeof out), 2);
    assert_int_equal(run(bin, "--K 1.5", out, sizeof out), 2);
    assert_int_equal(run(bin, "--alpha", out, sizeof out), 2);
    assert_int_equal(run(bin, "--K 0.02", out, sizeof out), 0);
    assert_int_equal(run(bin, "--json --p_hat=0.026 --curve 0:0.04:5", out, sizeof out), 0);
    cJSON *j = cJSON_Parse(out);
    assert_non_null(j);
    cJSON *on = cJSON_GetObjectItem(j, "onset"), *pts = cJSON_GetObjectItem(j, "points");
    assert_non_null(on);
    assert_close(cJSON_GetObjectItem(on, "tft_K_w")->valuedouble, 0.013, 1e-15);
    assert_int_equal(cJSON_GetArraySize(pts), 5);
    cJSON *last = cJSON_GetArrayItem(pts, 4);
    double M;
    assert_int_equal(tp_theory_tft_M(0.026, 0.04, &M, NULL), TP_OK);
    assert_close(cJSON_GetObjectItem(last, "tft_M")->valuedouble, M, 1e-14);
    cJSON_Delete(j);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_conversions),
        cmocka_unit_test(test_tft_before_wrinkling),
        cmocka_unit_test(test_tft_theta0_residual),
        cmocka_unit_test(test_tft_continuity_at_onset),
        cmocka_unit_test(test_tft_collapse_limit),
        cmocka_unit_test(test_tft_monotone),
        cmocka_unit_test(test_qiu_unpressurized),
        cmocka_unit_test(test_qiu_first_order),
        cmocka_unit_test(test_brazier),
        cmocka_unit_test(test_strains_and_moduli),
        cmocka_unit_test(test_amp_lambda),
        cmocka_unit_test(test_onset_and_point),
        cmocka_unit_test(test_cli),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
