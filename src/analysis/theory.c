/* theory.c - the predictions of theory.h: tension-field theory, Qiu's model,
 * Brazier, the pressurized straight tube, Seide-Weingarten, A^2/lambda^2.
 * Units as in theory.h (R = 1, E t = 1).
 *
 * TFT (SI section VI). With N_z = 0 for theta0 < |theta| <= pi, axial force
 * balance and the moment about the section centre give
 *   f(th0) := sin th0 - th0 cos th0 = pi p / (2 K) =: c,
 *   M = g(th0) K,  g(x) := x - sin(2x) / 2,
 * for K > p/2; f' = x sin x > 0 on (0, pi), f(0) = 0, f(pi) = pi, so the root
 * is unique. Two cancellations are avoided rather than suffered:
 *  - near the collapse limit (th0 -> 0) f ~ x^3/3 and g ~ 2x^3/3 lose digits
 *    when evaluated as differences: power series are used for x < 1/2;
 *  - near onset (th0 -> pi) f is flat (f'(pi) = 0) and theta_w = pi - th0 is
 *    what users want. With d = pi - th0,
 *      pi - f(pi - d) = 2 pi sin^2(d/2) - f(d) =: h(d),  h' = (pi - d) sin d,
 *      g(pi - d) = pi - g(d),
 *    so for c > 1 (th0 > pi/2) we solve h(d) = pi (2K - p) / (2K), whose
 *    right side has no cancellation, and M = K (pi - g(d)).
 * Each branch is a monotone function on [0, pi/2]: bracketed Newton with a
 * bisection fallback, relative tolerance 1e-14 (f and h are evaluated to a
 * few eps relative, and x phi'/phi >= 2 keeps x as well conditioned).
 * Asymptotics (used by the tests): for K -> inf, th0 -> (3c)^(1/3) and
 *   pi p - M = K th0^5 / 15 (1 - 13 th0^2 / 84) + ...
 * so M -> pi p from below with relative defect 0.2811 (p / K)^(2/3); near
 * onset, theta_w ~ sqrt(2 (K - K_w) / K_w) and M = pi K - 2 K theta_w^3 / 3:
 * M and dM/dK are continuous at K_w.
 *
 * Qiu's onset (eq. kappa_w), s := alpha^2 + p/3 > 0:
 *   F(k) = 8 s (p/2 + 2 alpha - k) + (2k/3 - 4 alpha) k^2.
 * F(0) = 8 s (p/2 + 2 alpha) > 0 and F'(k) = 2k^2 - 8 alpha k - 8 s < 0 on
 * [0, k*), k* = 2 alpha + 2 sqrt(alpha^2 + s): F decreases to its only local
 * minimum and then grows. The wrinkling curvature is the first k at which F
 * changes sign along the loading (k grows from 0): the smallest positive
 * root, the unique root in (0, k*]. Larger roots lie beyond an instability
 * that has already happened. No root exists when F(k*) > 0 (at alpha = 0 for
 * p > 64/27, strains far outside the model): reported as TP_ERR_NUMERIC.
 * First order: k = p/2 + 2 alpha + (2k/3 - 4 alpha) k^2 / (8 s) + ...
 * At p = 0, k = alpha kb with kb^3 - 6 kb^2 - 12 kb + 24 = 0: kb = 1.3202.
 *
 * Qiu's section: tangent angle mu + a2 sin(2 mu) around a section of
 * perimeter 2 pi R (SI Eqs. S26-S27 of Qiu et al.); Rx = (1/2) int_{-pi/2}^
 * {pi/2} cos(mu + a2 sin 2mu) dmu, Ry = (1/2) int_0^pi sin(mu + a2 sin 2mu) dmu.
 * Expanding exp(i a sin 2mu) = sum_n J_n(a) exp(2 i n mu) integrates these
 * exactly into the Bessel series of theory.h (terms ~ (a/2)^|n| / |n|!).
 *
 * Effective moduli. The straight tube under p has N_thth = p R, N_zz = p R/2,
 * so eps_thth = (p R / Y)(1 - nu/2), eps_zz = (p R / Y)(1/2 - nu). With
 * a = d eps_thth / dp and b = d eps_zz / dp, u = R / Y:
 *   2a - b = u (2 - nu - 1/2 + nu) = 3u/2          =>  Y = 3 R / (2 (2a - b)),
 *   a (1 - 2 nu) = b (2 - nu)                      =>  nu = (2b - a) / (b - 2a).
 *
 * Typos in the paper that this file corrects (see also NOTES.md section 4):
 *  - eq. E_eff prints E_eff = 3 R0 a / (2 t (2a - b)): the extra factor a makes
 *    it dimensionless; the derivation above gives E_eff = 3 R0 / (2 t (2a - b)).
 *    Eq. nu_eff agrees with the derivation.
 *  - eq. torque_curv_qiu prints pi [k + k^3 / (alpha^2 + p/3)]; the form that
 *    reduces to eq. torque_shell at p = 0 is pi [k - k^3 / (8 (alpha^2 + p/3))].
 *  - eqs. rx_integral, ry_integral print the integrands cos mu + a2 sin 2mu and
 *    sin mu + a2 sin 2mu, whose integrals are exactly R (the a2 terms are odd
 *    about the interval's centre). The integrands that reproduce the printed
 *    first-order eqs. rx, ry and the figure's 1.1318 / 0.8430 at kb_w are
 *    cos(mu + a2 sin 2mu) and sin(mu + a2 sin 2mu). The first-order signs are
 *    right (a2 < 0 so Rx > R), but at p = 0, kb_w they give 1.1453 / 0.8547:
 *    1.2% off, hence both are offered.
 */
#include "analysis/theory.h"

#include <math.h>

#define PI 3.14159265358979323846
#define ROOT_RTOL 1e-14
#define ROOT_MAXIT 200

/* ---- small elementary functions, cancellation-free -------------------- */

/* sin x - x cos x = sum_{n>=1} (-1)^(n+1) 2n x^(2n+1) / (2n+1)! */
static double tft_f(double x)
{
    if (fabs(x) >= 0.5) return sin(x) - x * cos(x);
    double x2 = x * x, u = x * x2 / 6.0, s = 0.0;
    for (int n = 1; n < 30; n++) {
        double t = (n & 1 ? 2.0 : -2.0) * n * u;
        s += t;
        if (fabs(t) <= 1e-17 * fabs(s)) break;
        u *= x2 / ((2.0 * n + 2.0) * (2.0 * n + 3.0));
    }
    return s;
}

/* x - sin(2x)/2 = (1/2) sum_{n>=1} (-1)^(n+1) (2x)^(2n+1) / (2n+1)! */
static double tft_g(double x)
{
    if (fabs(x) >= 0.5) return x - 0.5 * sin(2.0 * x);
    double y = 2.0 * x, y2 = y * y, v = y * y2 / 6.0, s = 0.0;
    for (int n = 1; n < 30; n++) {
        double t = (n & 1) ? v : -v;
        s += t;
        if (fabs(t) <= 1e-17 * fabs(s)) break;
        v *= y2 / ((2.0 * n + 2.0) * (2.0 * n + 3.0));
    }
    return 0.5 * s;
}

/* ---- bracketed Newton for an increasing function ----------------------- */

typedef double (*phi_fn)(double x, const double *par, double *dphi);

/* Root of phi(x) = 0 with phi increasing on [lo, hi]. Endpoints are returned
 * when the sign condition fails by rounding (phi(lo) >= 0 or phi(hi) <= 0). */
static int root_increasing(phi_fn phi, const double *par, double lo, double hi, double x0,
                           double *root)
{
    double d;
    if (phi(lo, par, &d) >= 0.0) { *root = lo; return TP_OK; }
    if (phi(hi, par, &d) <= 0.0) { *root = hi; return TP_OK; }
    double x = (x0 > lo && x0 < hi) ? x0 : 0.5 * (lo + hi);
    for (int it = 1; it <= ROOT_MAXIT; it++) {
        double r = phi(x, par, &d);
        if (!isfinite(r) || !isfinite(d)) break;
        if (r == 0.0) { *root = x; tp_count("theory.root_iter", it); return TP_OK; }
        if (r < 0.0) lo = x; else hi = x;
        double dx = d > 0.0 ? r / d : INFINITY;
        /* A Newton correction this small is at the rounding level of phi: accept
         * it before the bracket test, which it may fail by one ulp. */
        if (fabs(dx) <= ROOT_RTOL * fabs(x)) {
            *root = x - dx;
            tp_count("theory.root_iter", it);
            return TP_OK;
        }
        double xn = x - dx;
        if (!(xn > lo && xn < hi)) xn = 0.5 * (lo + hi);
        x = xn;
        if (hi - lo <= ROOT_RTOL * fabs(x)) {
            *root = x;
            tp_count("theory.root_iter", it);
            return TP_OK;
        }
    }
    tp_error_set(TP_ERR_NUMERIC, "theory: root solve did not converge in [%.17g, %.17g]", lo, hi);
    return TP_ERR_NUMERIC;
}

static double phi_tft_f(double x, const double *c, double *d)
{
    *d = x * sin(x);
    return tft_f(x) - c[0];
}
static double phi_tft_h(double x, const double *q, double *d)
{
    double s = sin(0.5 * x);
    *d = (PI - x) * sin(x);
    return 2.0 * PI * s * s - tft_f(x) - q[0];
}
/* -F of Qiu's cubic: increasing on [0, k*]. par = {p, alpha, s}. */
static double phi_qiu(double k, const double *par, double *d)
{
    double a = par[1], s = par[2];
    *d = 8.0 * s - 2.0 * k * k + 8.0 * a * k;
    return -tp_theory_qiu_cubic(par[0], a, k);
}

/* ---- domain checks ----------------------------------------------------- */

static int check_p(double p_hat)
{
    if (!isfinite(p_hat) || p_hat < 0.0 || p_hat >= 2.0) {
        tp_error_set(TP_ERR_INPUT, "theory: p_hat = %g outside [0, 2)", p_hat);
        return TP_ERR_INPUT;
    }
    return TP_OK;
}
static int check_p_alpha(double p_hat, double alpha)
{
    int rc = check_p(p_hat);
    if (rc) return rc;
    if (!isfinite(alpha) || alpha < 0.0 || alpha * alpha + p_hat <= 0.0) {
        tp_error_set(TP_ERR_INPUT,
                     "theory: alpha = %g must be finite, >= 0, and > 0 when p_hat = 0", alpha);
        return TP_ERR_INPUT;
    }
    return TP_OK;
}

/* ---- conversions --------------------------------------------------------- */

int tp_theory_K_from_kappa(double kappa_hat, double *K_hat)
{
    if (!isfinite(kappa_hat) || kappa_hat < 0.0) {
        tp_error_set(TP_ERR_INPUT, "theory: kappa_hat = %g must be finite and >= 0", kappa_hat);
        return TP_ERR_INPUT;
    }
    *K_hat = kappa_hat / (1.0 + kappa_hat);
    return TP_OK;
}

int tp_theory_kappa_from_K(double K_hat, double *kappa_hat)
{
    /* K R >= 1 puts the innermost line on or past the centre of curvature. */
    if (!isfinite(K_hat) || K_hat < 0.0 || K_hat >= 1.0) {
        tp_error_set(TP_ERR_INPUT, "theory: K_hat = %g outside [0, 1)", K_hat);
        return TP_ERR_INPUT;
    }
    *kappa_hat = K_hat / (1.0 - K_hat);
    return TP_OK;
}

/* ---- TFT ------------------------------------------------------------------- */

double tp_theory_n_z_linear(double p_hat, double K_hat) { return 0.5 * p_hat - K_hat; }
double tp_theory_tft_K_w(double p_hat) { return 0.5 * p_hat; }
double tp_theory_tft_M_w(double p_hat) { return 0.5 * PI * p_hat; }

/* TFT for any K >= 0 (the K -> inf limit is a property of the formula). */
static int tft_solve(double p, double K, double *th0, double *tw, double *M)
{
    int rc = check_p(p);
    if (rc) return rc;
    if (!isfinite(K) || K < 0.0) {
        tp_error_set(TP_ERR_INPUT, "theory: K_hat = %g must be finite and >= 0", K);
        return TP_ERR_INPUT;
    }
    if (K <= 0.5 * p) { *th0 = PI; *tw = 0.0; *M = PI * K; return TP_OK; }
    if (p == 0.0) { *th0 = 0.0; *tw = PI; *M = 0.0; return TP_OK; }
    tp_count("theory.tft_solve", 1);
    double c = PI * p / (2.0 * K), x;
    if (c <= 1.0) { /* th0 <= pi/2, f(pi/2) = 1 */
        rc = root_increasing(phi_tft_f, &c, 0.0, 0.5 * PI, cbrt(3.0 * c), &x);
        if (rc) return rc;
        *th0 = x;
        *tw = PI - x;
        *M = K * tft_g(x);
    } else { /* th0 > pi/2: work with d = pi - th0 */
        double q = PI * (2.0 * K - p) / (2.0 * K);
        rc = root_increasing(phi_tft_h, &q, 0.0, 0.5 * PI, sqrt(2.0 * q / PI), &x);
        if (rc) return rc;
        *th0 = PI - x;
        *tw = x;
        *M = K * (PI - tft_g(x));
    }
    return TP_OK;
}

int tp_theory_tft_theta0(double p_hat, double K_hat, double *theta0, double *theta_w)
{
    double th0, tw, M;
    int rc = tft_solve(p_hat, K_hat, &th0, &tw, &M);
    if (rc) return rc;
    *theta0 = th0;
    if (theta_w) *theta_w = tw;
    return TP_OK;
}

int tp_theory_tft_M(double p_hat, double K_hat, double *M_hat, double *theta_w)
{
    double th0, tw, M;
    int rc = tft_solve(p_hat, K_hat, &th0, &tw, &M);
    if (rc) return rc;
    *M_hat = M;
    if (theta_w) *theta_w = tw;
    return TP_OK;
}

/* ---- N_c, wavelength ---------------------------------------------------- */

double tp_theory_N_c(double alpha) { return 2.0 * alpha; }
double tp_theory_lambda_sw(double alpha) { return 2.0 * PI * sqrt(alpha); }

/* ---- Qiu ------------------------------------------------------------------ */

double tp_theory_qiu_cubic(double p_hat, double alpha, double k)
{
    double s = alpha * alpha + p_hat / 3.0;
    return 8.0 * s * (0.5 * p_hat + 2.0 * alpha - k) + (2.0 * k / 3.0 - 4.0 * alpha) * k * k;
}

int tp_theory_qiu_kappa_w(double p_hat, double alpha, double *kappa_w)
{
    int rc = check_p_alpha(p_hat, alpha);
    if (rc) return rc;
    tp_count("theory.qiu_solve", 1);
    double s = alpha * alpha + p_hat / 3.0;
    double kstar = 2.0 * alpha + 2.0 * sqrt(alpha * alpha + s);
    if (tp_theory_qiu_cubic(p_hat, alpha, kstar) > 0.0) {
        tp_error_set(TP_ERR_NUMERIC,
                     "theory: Qiu's onset cubic has no positive root at p_hat = %g, alpha = %g "
                     "(pressure beyond the model's range)", p_hat, alpha);
        return TP_ERR_NUMERIC;
    }
    double par[3] = { p_hat, alpha, s };
    double k1 = 0.5 * p_hat + 2.0 * alpha;
    return root_increasing(phi_qiu, par, 0.0, kstar, k1 < kstar ? k1 : 0.5 * kstar, kappa_w);
}

double tp_theory_qiu_M(double p_hat, double alpha, double kappa_hat)
{
    double s = alpha * alpha + p_hat / 3.0, k = kappa_hat;
    return PI * (k - k * k * k / (8.0 * s));
}

double tp_theory_qiu_a2(double p_hat, double alpha, double kappa_hat)
{
    double s = alpha * alpha + p_hat / 3.0;
    return -kappa_hat * kappa_hat / (8.0 * s);
}

int tp_theory_section_radii(double a2, double *Rx, double *Ry)
{
    if (!isfinite(a2) || fabs(a2) > 1.0) {
        tp_error_set(TP_ERR_INPUT, "theory: ovalization a2 = %g outside [-1, 1]", a2);
        return TP_ERR_INPUT;
    }
    /* |J_n(a)| <= (|a|/2)^n / n!: n <= 24 leaves < 1e-30 for |a| <= 1.
     * Summed from the smallest terms up. J_{-n} = (-1)^n J_n. */
    double rx = 0.0, ry = 0.0;
    for (int n = 24; n >= 1; n--) {
        double J = jn(n, a2), sg = (n & 1) ? -1.0 : 1.0;
        double up = J / (2.0 * n + 1.0), dn = J / (1.0 - 2.0 * n);
        rx += sg * up + dn;
        ry += up + sg * dn;
    }
    double J0 = j0(a2);
    *Rx = J0 + rx;
    *Ry = J0 + ry;
    return TP_OK;
}

void tp_theory_section_radii_lin(double a2, double *Rx, double *Ry)
{
    *Rx = 1.0 - 2.0 * a2 / 3.0;
    *Ry = 1.0 + 2.0 * a2 / 3.0;
}

/* ---- Brazier --------------------------------------------------------------- */

double tp_theory_brazier_M_bar(double kb) { return PI * (kb - kb * kb * kb / 8.0); }

void tp_theory_brazier_max(double *kappa_bar, double *M_bar)
{
    /* dM/dkb = pi (1 - 3 kb^2 / 8) = 0. */
    double kb = sqrt(8.0 / 3.0);
    *kappa_bar = kb;
    *M_bar = 2.0 * PI / 3.0 * kb;
}

/* ---- straight tube, effective moduli -------------------------------------- */

void tp_theory_pressurized_strains(double p_hat, double nu, double *eps_thth, double *eps_zz)
{
    *eps_thth = p_hat * (1.0 - 0.5 * nu);
    *eps_zz = p_hat * (0.5 - nu);
}

int tp_theory_effective_moduli(double a, double b, double *Y_eff, double *nu_eff)
{
    double den = 2.0 * a - b;
    if (!isfinite(a) || !isfinite(b) || !(den > 0.0)) {
        tp_error_set(TP_ERR_INPUT,
                     "theory: strain slopes d_thth = %g, d_zz = %g imply no positive modulus "
                     "(need 2 d_thth - d_zz > 0)", a, b);
        return TP_ERR_INPUT;
    }
    double nu = (a - 2.0 * b) / den;
    if (!(nu > -1.0 && nu < 1.0)) {
        tp_error_set(TP_ERR_INPUT, "theory: strain slopes imply nu_eff = %g outside (-1, 1)", nu);
        return TP_ERR_INPUT;
    }
    *Y_eff = 1.5 / den;
    *nu_eff = nu;
    return TP_OK;
}

/* ---- A^2 / lambda^2 ------------------------------------------------------ */

double tp_theory_amp_lambda_sq(double theta_w, double K_hat, double K_hat_w)
{
    if (!(K_hat > K_hat_w)) return 0.0;
    double t = fabs(theta_w);
    /* sin t / t to full precision: the next term is t^4/120 < 1e-18 there. */
    double sinc = t < 1e-4 ? 1.0 - t * t / 6.0 : sin(t) / t;
    return 2.0 * sinc / (PI * PI) * (K_hat - K_hat_w);
}

/* ---- everything at once ------------------------------------------------- */

static int all_finite(const double *v, int n, const char *what)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i])) {
            tp_error_set(TP_ERR_NUMERIC, "theory: non-finite %s value (entry %d)", what, i);
            return TP_ERR_NUMERIC;
        }
    return TP_OK;
}

int tp_theory_onset_compute(double p_hat, double alpha, tp_theory_onset *on)
{
    int rc = check_p_alpha(p_hat, alpha);
    if (rc) return rc;
    tp_count("theory.onset", 1);
    tp_theory_onset o;
    o.p_hat = p_hat;
    o.alpha = alpha;
    o.tft_K_w = tp_theory_tft_K_w(p_hat);
    if ((rc = tp_theory_kappa_from_K(o.tft_K_w, &o.tft_kappa_w))) return rc;
    o.tft_M_w = tp_theory_tft_M_w(p_hat);
    o.tft_nc_K_w = o.tft_K_w + tp_theory_N_c(alpha);
    o.tft_nc_M_w = PI * o.tft_nc_K_w;
    o.tft_M_collapse = PI * p_hat;
    if ((rc = tp_theory_qiu_kappa_w(p_hat, alpha, &o.qiu_kappa_w))) return rc;
    if ((rc = tp_theory_K_from_kappa(o.qiu_kappa_w, &o.qiu_K_w))) return rc;
    o.qiu_M_w = tp_theory_qiu_M(p_hat, alpha, o.qiu_kappa_w);
    o.qiu_a2_w = tp_theory_qiu_a2(p_hat, alpha, o.qiu_kappa_w);
    if ((rc = tp_theory_section_radii(o.qiu_a2_w, &o.qiu_Rx_w, &o.qiu_Ry_w))) return rc;
    tp_theory_section_radii_lin(o.qiu_a2_w, &o.qiu_Rx_lin_w, &o.qiu_Ry_lin_w);
    o.lambda_sw = tp_theory_lambda_sw(alpha);
    o.N_c = tp_theory_N_c(alpha);
    double v[] = { o.tft_kappa_w, o.qiu_kappa_w, o.qiu_K_w, o.qiu_M_w, o.qiu_a2_w,
                   o.qiu_Rx_w, o.qiu_Ry_w, o.lambda_sw };
    if ((rc = all_finite(v, (int)(sizeof v / sizeof v[0]), "onset"))) return rc;
    *on = o;
    return TP_OK;
}

int tp_theory_point_compute(const tp_theory_onset *on, double K_hat, tp_theory_point *pt)
{
    if (!on) {
        tp_error_set(TP_ERR_INPUT, "theory: point needs the onset of its (p_hat, alpha)");
        return TP_ERR_INPUT;
    }
    int rc = check_p_alpha(on->p_hat, on->alpha);
    if (rc) return rc;
    tp_count("theory.point", 1);
    tp_theory_point q = { 0 };
    double p = on->p_hat, a = on->alpha;
    q.p_hat = p;
    q.alpha = a;
    q.K_hat = K_hat;
    if ((rc = tp_theory_kappa_from_K(K_hat, &q.kappa_hat))) return rc;
    if ((rc = tft_solve(p, K_hat, &q.tft_theta0, &q.tft_theta_w, &q.tft_M))) return rc;
    q.tft_wrinkled = K_hat > on->tft_K_w;
    q.n_z_linear = tp_theory_n_z_linear(p, K_hat);
    q.tft_n_z = q.tft_wrinkled ? 0.0 : q.n_z_linear;
    q.amp_lambda_sq = tp_theory_amp_lambda_sq(q.tft_theta_w, K_hat, on->tft_K_w);
    q.qiu_past_onset = q.kappa_hat > on->qiu_kappa_w;
    q.qiu_M = tp_theory_qiu_M(p, a, q.kappa_hat);
    q.qiu_a2 = tp_theory_qiu_a2(p, a, q.kappa_hat);
    q.qiu_section_ok = fabs(q.qiu_a2) <= 1.0;
    if (q.qiu_section_ok) {
        if ((rc = tp_theory_section_radii(q.qiu_a2, &q.qiu_Rx, &q.qiu_Ry))) return rc;
        tp_theory_section_radii_lin(q.qiu_a2, &q.qiu_Rx_lin, &q.qiu_Ry_lin);
    }
    double v[] = { q.kappa_hat, q.tft_M, q.tft_theta0, q.tft_theta_w, q.amp_lambda_sq,
                   q.qiu_M, q.qiu_a2, q.qiu_Rx, q.qiu_Ry };
    if ((rc = all_finite(v, (int)(sizeof v / sizeof v[0]), "point"))) return rc;
    *pt = q;
    return TP_OK;
}
