/* geometry.h - geometric observables of a tube state x (3 nv), internal
 * units (R0 = 1), mesh conventions of mesh/mesh.h: axis z, bending in the
 * y-z plane, inner (compressed) side at y < 0, body rings ring[v] >= 0.
 *
 * What is measured (NOTES.md section 3; the paper's SI section "Estimation
 * of mechanical and geometrical properties"):
 *  - tp_geom_central: radius and length strains of a straight tube, from a
 *    central fraction of the rings (the pressure ramp: eps_thth, eps_zz).
 *  - tp_geom_kappa_from_lids: lid angle gamma and the paper's
 *    eq. kappa_from_lids.
 *  - tp_geom_axis: per ring, the medial axis (smoothed ring centroids), its
 *    curvature K, the innermost-line curvature kappa = K / (1 - K R_y), the
 *    cross-section radii Rx, Ry and the innermost distance R_y(s); central
 *    10% means.
 *  - tp_geom_wrinkles (wrinkles.c): spectrum of R_y(s) away from the lids:
 *    wavelength, amplitude, multi-wavelength flag.
 *
 * Every function uses only nv, ring, nring, R0, L0, lid_vert, lid_tri, tri
 * of the mesh; phi0 is not needed (polar angles are measured on the state).
 * Every function returns TP_OK or a TP_ERR_* code with tp_error_set():
 * TP_ERR_INPUT for bad arguments or a mesh whose rings are unusable (fewer
 * than 3 rings, a ring with fewer than 3 vertices, ring index out of range),
 * TP_ERR_NOMEM, TP_ERR_NUMERIC when a result would be non-finite (NaN in x,
 * coincident ring centroids, degenerate lid triangles, a tube folded over
 * itself). No result is NaN on TP_OK. Serial code: the wrinkle workspace
 * holds an FFTW plan, and FFTW's planner is not thread safe.
 */
#ifndef TP_GEOMETRY_H
#define TP_GEOMETRY_H

#include "mesh/mesh.h"

/* ---- 1. straight tube: central radius and strains ------------------- */

typedef struct tp_geom_central_out {
    double frac;        /* central fraction of the rings actually asked for */
    int ring0, ring1;   /* first and last ring of the central region */
    double R;           /* mean radius over the central rings */
    double eps_thth;    /* R / R0 - 1 */
    double eps_zz;      /* dz / dz_ref - 1, dz = |c(ring1) - c(ring0)| */
    double L;           /* pressurized length L0 (1 + eps_zz) */
    double L_lids;      /* |C_right - C_left|, lid vertex centroids, state x */
    double L_lids_ref;  /* the same in the reference x0 */
} tp_geom_central_out;

/* Rings i with |i - (nring-1)/2| <= frac (nring-1)/2 form the central
 * region (frac in (0, 1]; 0.5 for the pressure ramp). c(i) is the centroid
 * (vertex mean) of ring i. The axis is the line through c(ring0) and
 * c(ring1); R is the mean over the central rings of the mean distance of a
 * ring's vertices from the parallel to that axis through the ring's own
 * centroid. For a straight tube this is the distance from the axis in the
 * ring plane; for a bent tube it is not a cross-section radius (use
 * tp_geom_axis). The length measure is scaled to the whole tube: the
 * central region stands for the body away from the lids.
 * Errors: TP_ERR_INPUT if frac is outside (0, 1] or the central region has
 * fewer than 2 rings; TP_ERR_NUMERIC on a non-finite result or coincident
 * end centroids. */
int tp_geom_central(const tp_mesh *m, const double *x, double frac, tp_geom_central_out *out);

/* ---- 2. lid angle and curvature from the lids ----------------------- */

typedef struct tp_geom_lids_out {
    double gamma_left, gamma_right; /* each lid's angle (radians) */
    double gamma;       /* angle from both lids' triangles pooled */
    double K;           /* medial-axis curvature 2 gamma / L */
    double kappa;       /* innermost-line curvature 2 gamma / (L - 2 R gamma) */
} tp_geom_lids_out;

/* cos gamma = mean over a lid's triangles (unweighted, as the paper's
 * particle average) of n_t . a, with n_t the unit outward triangle normal
 * and a the outward initial axis (-z left, +z right); gamma pools both
 * lids' triangles. gamma is computed from 1 - cos gamma = mean |n_t - a|^2 / 2
 * (exact for unit vectors) so that small angles do not lose half their
 * digits to acos near 1. For a domed (pressurized) lid gamma > 0 even
 * unbent: the paper notes the method overestimates kappa at high pressure.
 * Geometry behind eq. kappa_from_lids: the medial axis of length L (the
 * pressurized length) is an arc turning by 2 gamma, so K = 2 gamma / L, and
 * the innermost line, at distance R inside, has curvature
 * kappa = K / (1 - K R) = 2 gamma / (L - 2 R gamma): this kappa is the
 * innermost (concave-side) curvature the paper plots, K its medial one
 * (K R = kappa R / (1 + kappa R)).
 * Errors: TP_ERR_INPUT if L <= 0, R < 0 or a lid has no triangles;
 * TP_ERR_NUMERIC for a degenerate lid triangle or L - 2 R gamma <= 0 (the
 * innermost line would have folded). */
int tp_geom_kappa_from_lids(const tp_mesh *m, const double *x, double L, double R,
                            tp_geom_lids_out *out);

/* ---- 3.-5. medial axis, curvature, cross sections, innermost line --- */

typedef struct tp_geom_opts {
    int window;          /* moving average over this many rings, odd >= 1 (3) */
    int fold_window;     /* rings (odd) of the wider average behind the fold test, at
                            least a wrinkle wavelength; <= window: the same average (0) */
    double central_frac; /* rings averaged for the summary (0.10) */
    double end_frac;     /* arc length excluded at each end for wrinkles (0.10) */
    double fit_frac;     /* rings of the turning-rate fit K_fit (0.5) */
} tp_geom_opts;
void tp_geom_opts_default(tp_geom_opts *o);

/* Per-ring profiles, i = 0 .. n-1 (n = nring), for plots and the wrinkle
 * analysis. Owned by the caller (tp_geom_profile_create / _free). */
typedef struct tp_geom_profile {
    int n;
    double *c;      /* 3n: smoothed ring centroids (the medial axis) */
    double *s;      /* arc length along the smoothed medial axis, s[0] = 0 */
    double *K;      /* medial curvature; K[0], K[n-1] copy their neighbours */
    double *kappa;  /* K / (1 - K Rin); INFINITY where K Rin >= 1 (folded) */
    double *Rx, *Ry;/* cross-section radii (sqrt(2 x principal second moment)) */
    double *Rin;    /* innermost distance R_y(s) from the ring centroid */
} tp_geom_profile;
tp_geom_profile *tp_geom_profile_create(int n);
void tp_geom_profile_free(tp_geom_profile **p);

typedef struct tp_geom_axis_out {
    int ring0, ring1;   /* central rings averaged (central_frac) */
    double K, kappa;    /* means of K and kappa over those rings */
    double K_fit;       /* least-squares turning rate over the central fit_frac */
    double Rx, Ry, Rin; /* means of Rx, Ry, Rin over those rings */
    double length;      /* arc length of the smoothed medial axis */
    int nfold;          /* rings outside the centre with K Rin >= 1 */
} tp_geom_axis_out;

/* Definitions, per ring i with centroid c_i (vertex mean):
 *  - medial axis: c~_i = mean of c_j over the centred window of `window`
 *    rings, shrunk symmetrically near the ends (so the end points are the
 *    raw centroids, and no end is biased to one side);
 *  - t_i = c~_{i+1} - c~_i, s_i = |t_i|; at interior node i
 *    K_i = |t^_i - t^_{i-1}| / ((s_{i-1} + s_i) / 2). The paper prints the
 *    denominator as s_{i+1} - s_i, a typo for the spacing: with the mean
 *    spacing, equally spaced points on a circle of radius rho give exactly
 *    1 / rho. A centred window of 3 on such points shrinks the circle by
 *    (1 + 2 cos(K h)) / 3, h the spacing: K is overestimated by (K h)^2 / 3;
 *  - the bending direction b_i = e_x x T_i, with T_i the unit central-
 *    difference tangent of the medial axis: the inward normal of an axis
 *    bending in the y-z plane towards -y, for any turning angle (also past
 *    90 degrees), and -y for a straight tube;
 *  - the ring's best-fit plane (normal: the eigenvector of the smallest
 *    eigenvalue of the vertices' 3x3 covariance about c_i); in it, the two
 *    other eigenvectors are the principal axes of the 2x2 second-moment
 *    tensor I of the projected vertices. Ry = sqrt(2 I) along the principal
 *    axis nearer to b_i (projected on the plane), Rx = sqrt(2 I) along the
 *    other. For an ellipse (a cos u, b sin u) sampled at N >= 3 equally
 *    spaced u the mean of cos^2 is exactly 1/2, so Rx = a, Ry = b to
 *    round-off; for non-uniform sampling they are RMS estimates;
 *  - Rin: the distance from c_i, in the ring plane, to the ring's surface
 *    along b_i: the in-plane radius r(psi) of the vertices as a function of
 *    their polar angle psi about c_i (psi = 0 along b_i), interpolated to
 *    psi = 0 by the parabola through the three vertices of smallest |psi|
 *    (the nearest vertex if they do not bracket psi = 0). Why not the
 *    innermost vertex or a chord: consecutive rings of the mesh are
 *    staggered by half a vertex spacing d, and taking a vertex or a chord
 *    point makes R_y zigzag between rings by O(R d^2), as large as young
 *    wrinkles; the parabola leaves O(d^4) for a smooth oval section.
 *  - kappa_i = K_i / (1 - K_i Rin_i), the curvature of the innermost line
 *    (eq. mean_kappa), averaged with K, Rx, Ry, Rin over the central rings
 *    |i - (n-1)/2| <= central_frac (n-1)/2 (at least the middle ring or
 *    two), clipped to the interior nodes 1 .. n-2.
 *  - K_fit: the slope of the least-squares line through (s_k, phi_k) over
 *    the segments k (c~_k to c~_k+1) of the central fit_frac of the rings,
 *    phi_k = atan2(-t_y, t_z) the segment's turning angle in the bending
 *    plane (unwrapped), s_k its midpoint's arc length: the mean of the
 *    signed curvature under a parabolic weight vanishing at the window's
 *    ends. On a circular arc it is K itself (equal turning per equal chord).
 *    Why: K_i is a norm, so the centroids' wrinkle ripple d sin(2 pi u /
 *    lambda) rectifies into it (K_hat 0.16-0.6 on the quick start's and
 *    the series' wrinkled branches, twice the lids' value and more), while
 *    in the signed turning angle it cancels, up to 12 dphi / (k W^2) for
 *    a window W holding many wavelengths (k = 2 pi / lambda, dphi = d k
 *    the ripple's tangent angle): the projection of a sinusoid on the line.
 * prof may be NULL; if not, prof->n must equal m->nring.
 *  - the fold test: with fold_window > window, K_f is K of the centroids
 *    averaged over fold_window rings. Wrinkles move the ring centroids, and
 *    since K_i is a norm of a second difference their ripple rectifies into
 *    K; over a few rings per wavelength a large localized wrinkle reaches
 *    K Rin >= 1 although nothing folds (bend_p026's multi-wavelength state).
 *    Averaged over a wavelength the ripple cancels, a real kink (curvature
 *    concentrated over about a tube radius) does not. A ring folds when
 *    both K Rin and K_f Rin are >= 1; where K Rin >= 1 but K_f Rin < 1,
 *    kappa_i is K_f / (1 - K_f Rin) ("geom.fold_smoothed").
 * Errors: TP_ERR_INPUT for bad options (even window or fold_window > window
 * even, fractions outside (0, 1)) or rings; TP_ERR_NUMERIC for coincident
 * consecutive centroids, a non-finite value, or a fold (above) inside the
 * central region. */
int tp_geom_axis(const tp_mesh *m, const double *x, const tp_geom_opts *o,
                 tp_geom_axis_out *out, tp_geom_profile *prof);

/* Rings whose arc length lies in [e S, (1 - e) S], S = prof->s[n-1]: the
 * wrinkle signal region away from the lids. Writes its first ring and
 * count. TP_ERR_INPUT if e is outside [0, 0.5) or fewer than 8 rings
 * remain. */
int tp_geom_wrinkle_range(const tp_geom_profile *p, double end_frac, int *i0, int *count);

/* ---- 6. wrinkle spectrum (wrinkles.c) ------------------------------- */

typedef struct tp_wrinkle_opts {
    int pad;             /* zero padding factor of the FFT (4) */
    double second_frac;  /* second peak power threshold / main peak (0.25) */
    double band_lo, band_hi; /* wavelength ratio band counted as the main peak (0.8, 1.25) */
    double top_frac;     /* fraction of the largest swings averaged into A (0.10) */
} tp_wrinkle_opts;
void tp_wrinkle_opts_default(tp_wrinkle_opts *o);

typedef struct tp_wrinkle_out {
    int n;               /* samples analysed */
    double s0, s1, ds;   /* arc length range and the uniform resampling step */
    int found;           /* 1 if a spectral peak was found and A is above round-off */
    double f, lambda;    /* refined peak frequency (cycles per length) and 1 / f */
    double power;        /* peak power (normalisation: see tp_wrinkle_spec) */
    double A;            /* amplitude: mean of the largest top_frac half-swings */
    int nswing;          /* half-swings between consecutive extrema found */
    int multi;           /* 1: a second peak qualifies (multi-wavelength state) */
    double lambda2;      /* wavelength of the strongest peak outside the band (0: none) */
    double ratio2;       /* its power / main peak power (0: none) */
} tp_wrinkle_out;

/* Arrays owned by the workspace, valid until its next use or its free. */
typedef struct tp_wrinkle_spec {
    int nf;              /* nfft / 2 + 1 frequencies */
    const double *f;     /* f_j = j / (nfft ds) */
    const double *P;     /* |X_j|^2 / (sum of the window)^2: a sinusoid of
                            amplitude a on a bin gives a^2 / 4 */
    int n;               /* samples */
    const double *s;     /* the samples' arc lengths (a copy) */
    const double *y;     /* the detrended samples */
} tp_wrinkle_spec;

typedef struct tp_wrinkle_ws tp_wrinkle_ws; /* FFTW plan + buffers, one length at a time */
tp_wrinkle_ws *tp_wrinkle_ws_create(void);
void tp_wrinkle_ws_free(tp_wrinkle_ws **w);

/* Spectrum of a signal y(s), n >= 8 samples, s strictly increasing:
 *  1. subtraction of the least-squares quadratic in s (the slow variation
 *     of the section along the tube, not a wrinkle);
 *  2. linear resampling onto n equally spaced points over [s0, s_{n-1}]
 *     (ring spacing varies a little along a bent tube);
 *  3. Hann window, zero padding to nfft = pad n, r2c FFT (FFTW_ESTIMATE;
 *     planned again only when nfft changes), power P_j;
 *  4. main peak: the largest local maximum of P with at least two periods
 *     in the window (j >= 2 pad) and below the Nyquist bin; refined by the
 *     vertex of the parabola through ln P at j-1, j, j+1 (the Hann main
 *     lobe is near Gaussian, so ln P is near parabolic);
 *  5. A: local extrema of the detrended samples (before resampling, which
 *     would clip crests), each refined by the parabola through it and its
 *     neighbours at their true s; half-swings |e_{k+1} - e_k| / 2 between
 *     consecutive extrema; A = mean of the largest max(1, ceil(top_frac *
 *     count)) (the largest wrinkles, as the paper measures them; a ripple
 *     riding on a large wrinkle does not reduce it). With fewer than two
 *     extrema, A = (max - min) / 2 of the detrended signal;
 *  6. multi = 1 if some other local maximum of P with wavelength ratio to
 *     the main outside [band_lo, band_hi] has power >= second_frac times
 *     the main's (Hann side lobes are 31 dB down and never qualify).
 * found = 0 (lambda = f = 0) when there is no qualifying local maximum or
 * A <= 64 eps max|y|: then the signal holds no wrinkle above round-off.
 * spec may be NULL. Errors: TP_ERR_INPUT (n < 8, s not increasing, bad
 * options), TP_ERR_NUMERIC (non-finite samples), TP_ERR_NOMEM. */
int tp_wrinkle_analyze(tp_wrinkle_ws *w, int n, const double *s, const double *y,
                       const tp_wrinkle_opts *o, tp_wrinkle_out *out, tp_wrinkle_spec *spec);

/* The wrinkle signal of a state: R_y(s) = prof->Rin over the rings of
 * tp_geom_wrinkle_range(prof, end_frac), analysed as above. s is the arc
 * length of the medial axis; the wavelength along the innermost line is
 * shorter by the factor (1 - K Rin). */
int tp_geom_wrinkles(const tp_geom_profile *prof, double end_frac, tp_wrinkle_ws *w,
                     const tp_wrinkle_opts *o, tp_wrinkle_out *out, tp_wrinkle_spec *spec);

#endif
