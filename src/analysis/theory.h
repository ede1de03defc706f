/* theory.h - closed-form and semi-analytic predictions for pressurized bent
 * tubes (NOTES.md section 4; the paper's main text and SI sections VI-VIII),
 * in dimensionless form:
 *   p_hat = p R / (E t),  K_hat = K R (medial axis),  kappa_hat = kappa R
 *   (innermost line),  M_hat = M / (E t R^2),  n = N / (E t),
 *   alpha = (t/R) sqrt(1 / (12 (1 - nu^2))),  so that B / (E t R^2) = alpha^2.
 * Shell units (p = 0): kappa_bar = kappa_hat / alpha, M_bar = M_hat / alpha.
 *
 * Models:
 *  - tension-field theory (TFT): circular section, N_z = 0 in the wrinkled
 *    region |theta| > theta0 (theta measured from the outermost line);
 *  - TFT with the critical compressive resultant N_c = 2 sqrt(B Y) / R;
 *  - Qiu's model with ovalization (one Fourier mode a2 of the section);
 *  - Brazier (p = 0), the pressurized straight tube, Seide-Weingarten's
 *    wavelength and the inextensibility estimate of A^2 / lambda^2.
 * Derivations, root choices and the paper's typos are in theory.c.
 *
 * Domain: p_hat in [0, 2), alpha >= 0 with alpha^2 + p_hat > 0, K_hat in
 * [0, 1), kappa_hat >= 0. Functions returning int return TP_OK or
 * TP_ERR_INPUT (out of domain, message recorded) / TP_ERR_NUMERIC (no root,
 * non-convergence); they never leave a NaN in an output. Functions returning
 * double are total on their documented domain. Root solves count their calls
 * and iterations ("theory.tft_solve", "theory.qiu_solve", "theory.root_iter"):
 * call them from serial code. */
#ifndef TP_THEORY_H
#define TP_THEORY_H

#include "core/core.h"

/* ---- curvature of the innermost line vs the medial axis ---------------- */
/* K_hat = kappa_hat / (1 + kappa_hat), kappa_hat >= 0. */
int tp_theory_K_from_kappa(double kappa_hat, double *K_hat);
/* kappa_hat = K_hat / (1 - K_hat), K_hat in [0, 1). */
int tp_theory_kappa_from_K(double K_hat, double *kappa_hat);

/* ---- tension-field theory ---------------------------------------------- */
/* Innermost axial resultant of the unwrinkled (linear) tube: p_hat/2 - K_hat. */
double tp_theory_n_z_linear(double p_hat, double K_hat);
/* Onset: K_hat_w = p_hat / 2, M_hat_w = pi p_hat / 2. */
double tp_theory_tft_K_w(double p_hat);
double tp_theory_tft_M_w(double p_hat);
/* Unwrinkled half-angle theta0 in (0, pi], root of
 *   2 K_hat (sin th0 - th0 cos th0) = pi p_hat        (K_hat > p_hat / 2),
 * theta0 = pi for K_hat <= p_hat / 2; *theta_w = pi - theta0 (may be NULL),
 * computed without the cancellation of pi - theta0 near onset. */
int tp_theory_tft_theta0(double p_hat, double K_hat, double *theta0, double *theta_w);
/* TFT torque: pi K_hat before wrinkling, (th0 - sin(2 th0)/2) K_hat after;
 * increases to pi p_hat as K_hat -> infinity. theta_w may be NULL. */
int tp_theory_tft_M(double p_hat, double K_hat, double *M_hat, double *theta_w);

/* ---- critical resultant and wavelength --------------------------------- */
/* N_c / (E t) = 2 sqrt(B Y) / (R Y) = 2 alpha, with R_theta = R. */
double tp_theory_N_c(double alpha);
/* Seide-Weingarten: lambda / R = 2 pi (B / (Y R^2))^(1/4) = 2 pi sqrt(alpha). */
double tp_theory_lambda_sw(double alpha);

/* ---- Qiu's model --------------------------------------------------------- */
/* Left side of the onset cubic (eq. kappa_w) at kappa_hat = k:
 *   8 (alpha^2 + p/3)(p/2 + 2 alpha - k) + (2k/3 - 4 alpha) k^2. */
double tp_theory_qiu_cubic(double p_hat, double alpha, double k);
/* Onset curvature of the innermost line: the smallest positive root of the
 * cubic. TP_ERR_NUMERIC if there is none (p_hat above about 64/27). */
int tp_theory_qiu_kappa_w(double p_hat, double alpha, double *kappa_w);
/* Torque, typo corrected: M_hat = pi [k - k^3 / (8 (alpha^2 + p/3))]. */
double tp_theory_qiu_M(double p_hat, double alpha, double kappa_hat);
/* Ovalization mode: a2 = -k^2 / (8 (alpha^2 + p/3)) (<= 0). */
double tp_theory_qiu_a2(double p_hat, double alpha, double kappa_hat);
/* Semi-axes / R of the section with tangent angle mu + a2 sin(2 mu) (the SI's
 * eqs. rx_integral, ry_integral with their integrands corrected), exactly:
 *   Rx = sum_n (-1)^n J_n(a2) / (2n + 1),  Ry = sum_n J_n(a2) / (2n + 1).
 * TP_ERR_INPUT for |a2| > 1 (the section has long lost convexity, at 1/2). */
int tp_theory_section_radii(double a2, double *Rx, double *Ry);
/* Their first-order forms (eqs. rx, ry): 1 - 2 a2 / 3 and 1 + 2 a2 / 3. */
void tp_theory_section_radii_lin(double a2, double *Rx, double *Ry);

/* ---- Brazier (p = 0, shell units) --------------------------------------- */
/* M_bar = pi (kappa_bar - kappa_bar^3 / 8). */
double tp_theory_brazier_M_bar(double kappa_bar);
/* Its maximum: kappa_bar = sqrt(8/3) = 1.633, M_bar = (2 pi / 3) sqrt(8/3) = 3.42. */
void tp_theory_brazier_max(double *kappa_bar, double *M_bar);

/* ---- pressurized straight tube and the mesh's effective moduli ---------- */
/* eps_thth = p_hat (1 - nu/2), eps_zz = p_hat (1/2 - nu). */
void tp_theory_pressurized_strains(double p_hat, double nu, double *eps_thth, double *eps_zz);
/* Inverts the strain law from the slopes d eps_thth / dp, d eps_zz / dp (p in
 * internal units, R0 = 1): Y_eff = E_eff t in units of Y and nu_eff.
 * TP_ERR_INPUT unless the slopes are finite, 2 d_thth - d_zz > 0 and
 * nu_eff lies in (-1, 1). */
int tp_theory_effective_moduli(double deps_thth_dp, double deps_zz_dp, double *Y_eff,
                               double *nu_eff);

/* ---- wrinkle geometry (eq. amp_lambda_sq) -------------------------------- */
/* A^2 / lambda^2 = 2 sin(theta_w) / (pi^2 theta_w) (K_hat - K_hat_w); 0 for
 * K_hat <= K_hat_w; the limit 2 (K - K_w) / pi^2 at theta_w = 0. */
double tp_theory_amp_lambda_sq(double theta_w, double K_hat, double K_hat_w);

/* ---- everything at once --------------------------------------------------- */
typedef struct tp_theory_onset {
    double p_hat, alpha;
    double tft_K_w, tft_kappa_w, tft_M_w; /* p/2, its innermost curvature, pi p/2 */
    double tft_nc_K_w, tft_nc_M_w;        /* N_z = -N_c: p/2 + 2 alpha, pi K_w */
    double tft_M_collapse;                /* pi p: TFT torque as K -> infinity */
    double qiu_kappa_w, qiu_K_w, qiu_M_w; /* Qiu's onset */
    double qiu_a2_w;                      /* ovalization at Qiu's onset */
    double qiu_Rx_w, qiu_Ry_w;            /* semi-axes / R there (exact integrals) */
    double qiu_Rx_lin_w, qiu_Ry_lin_w;    /* the same, first order in a2 */
    double lambda_sw;                     /* lambda / R, Seide-Weingarten */
    double N_c;                           /* N_c / (E t) */
} tp_theory_onset;

typedef struct tp_theory_point {
    double p_hat, alpha;
    double K_hat, kappa_hat;  /* medial and innermost curvature */
    int tft_wrinkled;         /* K_hat > p_hat / 2 */
    double tft_M;             /* TFT torque */
    double tft_theta0;        /* unwrinkled half-angle (pi before wrinkling) */
    double tft_theta_w;       /* wrinkle extent pi - theta0 */
    double n_z_linear;        /* p/2 - K: innermost N_z / (E t) of the linear tube */
    double tft_n_z;           /* TFT: n_z_linear before wrinkling, 0 after */
    double amp_lambda_sq;     /* A^2 / lambda^2 with TFT's theta_w and K_w */
    int qiu_past_onset;       /* kappa_hat > Qiu's kappa_w: the Qiu values below
                                 are continued past their range of validity */
    double qiu_M, qiu_a2;     /* Qiu's torque and ovalization */
    int qiu_section_ok;       /* |a2| <= 1: the four radii below are set; else
                                 they are 0 (one-mode section meaningless) */
    double qiu_Rx, qiu_Ry;    /* semi-axes / R, exact integrals */
    double qiu_Rx_lin, qiu_Ry_lin;
} tp_theory_point;

/* Onset predictions for (p_hat, alpha). */
int tp_theory_onset_compute(double p_hat, double alpha, tp_theory_onset *on);
/* All predictions at medial curvature K_hat, given the onset of its (p, alpha). */
int tp_theory_point_compute(const tp_theory_onset *on, double K_hat, tp_theory_point *pt);

/* `tubepath theory [--p_hat X] [--alpha A] [--K K]... [--curve Kmin:Kmax:n]
 * [--json] [--help]` (src/cli/cmd_theory.c): 0 on success, 2 on bad
 * arguments, 1 on other failures. */
int tp_cmd_theory(int argc, char **argv);

#endif
