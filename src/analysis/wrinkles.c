/* wrinkles.c - wavelength, amplitude and multi-wavelength flag of the
 * innermost-line signal R_y(s) (geometry.h, item 6).
 *
 * Maths: the least-squares quadratic in s is removed from the samples
 * (modified Gram-Schmidt on 1, t, t^2 with t = s mapped onto [-1, 1],
 * which keeps the fit well conditioned for any n); the amplitude is read
 * from these detrended samples. For the spectrum they are resampled
 * linearly onto n equally spaced points, multiplied by a Hann window and
 * zero-padded to nfft = pad n; X = r2c FFT (FFTW), P_j = |X_j|^2 / (sum w)^2
 * at f_j = j / (nfft ds). The main peak is the largest local maximum with
 * at least two periods in the window, refined on ln P by a parabola; zero
 * padding makes the bins a quarter as wide so the parabola is fitted near
 * the top of the lobe, where it is accurate to well below 1% of the
 * wavelength even for a few periods. Linear resampling damps a wrinkle of
 * ten samples per wavelength by up to 5% between samples: it does not move
 * the peak, but it is why A is not taken from the resampled signal.
 *
 * Plan once per length: the workspace keeps the FFTW plan and buffers and
 * replans only when nfft changes (along a run it never does: the ring
 * count and the end cut are fixed). FFTW's planner is not thread safe:
 * call from serial code.
 *
 * Failure modes: fewer than 8 samples or non-increasing s (TP_ERR_INPUT);
 * NaN or Inf samples (TP_ERR_NUMERIC); allocation or a failed plan
 * (TP_ERR_NOMEM). A signal without a peak (flat, or round-off only) is not
 * an error: found = 0. */
#include "analysis/geometry.h"

#include <fftw3.h>
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

struct tp_wrinkle_ws {
    int n, nfft;
    double *sd, *yd;   /* n: the caller's arc lengths, detrended signal */
    double *su, *yu;   /* n: uniform arc lengths, resampled detrended signal */
    double *q;         /* 3n: orthonormal quadratic basis */
    double *ext;       /* n: refined extrema, then half-swings */
    double *in;        /* nfft: windowed, zero-padded signal */
    fftw_complex *X;   /* nfft / 2 + 1 */
    double *f, *P;     /* nfft / 2 + 1 */
    fftw_plan plan;
};

void tp_wrinkle_opts_default(tp_wrinkle_opts *o)
{
    o->pad = 4;
    o->second_frac = 0.25;
    o->band_lo = 0.8;
    o->band_hi = 1.25;
    o->top_frac = 0.10;
}

tp_wrinkle_ws *tp_wrinkle_ws_create(void) { return tp_calloc(1, sizeof(tp_wrinkle_ws)); }

static void ws_release(tp_wrinkle_ws *w)
{
    if (w->plan) fftw_destroy_plan(w->plan);
    w->plan = NULL;
    TP_FREE(w->sd);
    TP_FREE(w->yd);
    TP_FREE(w->su);
    TP_FREE(w->yu);
    TP_FREE(w->q);
    TP_FREE(w->ext);
    TP_FREE(w->in);
    TP_FREE(w->X);
    TP_FREE(w->f);
    TP_FREE(w->P);
    w->n = w->nfft = 0;
}

void tp_wrinkle_ws_free(tp_wrinkle_ws **w)
{
    if (!w || !*w) return;
    ws_release(*w);
    TP_FREE(*w);
}

static int ws_size(tp_wrinkle_ws *w, int n, int nfft)
{
    if (w->n == n && w->nfft == nfft) return TP_OK;
    ws_release(w);
    size_t nf = (size_t)nfft / 2 + 1;
    w->sd = tp_malloc((size_t)n * sizeof(double));
    w->yd = tp_malloc((size_t)n * sizeof(double));
    w->su = tp_malloc((size_t)n * sizeof(double));
    w->yu = tp_malloc((size_t)n * sizeof(double));
    w->q = tp_malloc((size_t)3 * n * sizeof(double));
    w->ext = tp_malloc((size_t)n * sizeof(double));
    w->in = tp_malloc((size_t)nfft * sizeof(double));
    w->X = tp_malloc(nf * sizeof(fftw_complex));
    w->f = tp_malloc(nf * sizeof(double));
    w->P = tp_malloc(nf * sizeof(double));
    if (!w->sd || !w->yd || !w->su || !w->yu || !w->q || !w->ext || !w->in || !w->X || !w->f || !w->P) {
        ws_release(w);
        return TP_ERR_NOMEM;
    }
    /* FFTW_ESTIMATE does not touch the arrays while planning. */
    w->plan = fftw_plan_dft_r2c_1d(nfft, w->in, w->X, FFTW_ESTIMATE);
    if (!w->plan) {
        ws_release(w);
        tp_error_set(TP_ERR_NOMEM, "wrinkles: FFTW could not plan an r2c transform of length %d", nfft);
        return TP_ERR_NOMEM;
    }
    w->n = n;
    w->nfft = nfft;
    tp_count("wrinkle.plan", 1);
    return TP_OK;
}

/* Linear resampling of (s, y) onto su (uniform, same end points). */
static void resample(int n, const double *s, const double *y, const double *su, double *yu)
{
    int j = 0;
    for (int k = 0; k < n; k++) {
        while (j < n - 2 && s[j + 1] < su[k]) j++;
        double t = (su[k] - s[j]) / (s[j + 1] - s[j]);
        yu[k] = y[j] + t * (y[j + 1] - y[j]);
    }
}

/* y -= its least-squares quadratic in s, via an orthonormal basis q of
 * {1, t, t^2}, t = s mapped onto [-1, 1], built by modified Gram-Schmidt. */
static void detrend(int n, const double *s, double *q, double *y)
{
    double a = s[0], b = s[n - 1];
    for (int k = 0; k < n; k++) {
        double t = (2 * s[k] - a - b) / (b - a);
        q[k] = 1;
        q[n + k] = t;
        q[2 * n + k] = t * t;
    }
    for (int i = 0; i < 3; i++) {
        double *qi = q + (size_t)i * n;
        for (int j = 0; j < i; j++) {
            const double *qj = q + (size_t)j * n;
            double c = 0;
            for (int k = 0; k < n; k++) c += qj[k] * qi[k];
            for (int k = 0; k < n; k++) qi[k] -= c * qj[k];
        }
        double nn = 0;
        for (int k = 0; k < n; k++) nn += qi[k] * qi[k];
        nn = 1 / sqrt(nn);
        for (int k = 0; k < n; k++) qi[k] *= nn;
    }
    for (int i = 0; i < 3; i++) {
        const double *qi = q + (size_t)i * n;
        double c = 0;
        for (int k = 0; k < n; k++) c += qi[k] * y[k];
        for (int k = 0; k < n; k++) y[k] -= c * qi[k];
    }
}

/* Sub-bin offset of a peak at j from the parabola through ln P. */
static double peak_offset(const double *P, int j)
{
    if (!(P[j - 1] > 0 && P[j] > 0 && P[j + 1] > 0)) return 0;
    double a = log(P[j - 1]), b = log(P[j]), c = log(P[j + 1]), den = a - 2 * b + c;
    if (!(den < 0)) return 0;
    double d = 0.5 * (a - c) / den;
    return d > 0.5 ? 0.5 : (d < -0.5 ? -0.5 : d);
}

static int cmp_desc(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x < y) - (x > y);
}

/* Mean of the largest top_frac of the half-swings between consecutive
 * extrema of d(s), each refined by the parabola through its sample and its
 * two neighbours at their true s; (max - min) / 2 with fewer than two. */
static double amplitude(int n, const double *s, const double *d, double top_frac, double *ext, int *nswing)
{
    int ne = 0;
    for (int k = 1; k < n - 1; k++) {
        int isext = (d[k] > d[k - 1] && d[k] >= d[k + 1]) || (d[k] < d[k - 1] && d[k] <= d[k + 1]);
        if (!isext) continue;
        /* p(u) = d_k + beta u + c2 u^2 through the three samples, u = s - s_k. */
        double h1 = s[k] - s[k - 1], h2 = s[k + 1] - s[k];
        double m1 = (d[k] - d[k - 1]) / h1, m2 = (d[k + 1] - d[k]) / h2;
        double c2 = (m2 - m1) / (h1 + h2), beta = m1 + c2 * h1, e = d[k];
        if (c2 != 0) e -= beta * beta / (4 * c2);
        ext[ne++] = e;
    }
    *nswing = ne > 1 ? ne - 1 : 0;
    if (ne < 2) {
        double lo = d[0], hi = d[0];
        for (int k = 1; k < n; k++) {
            lo = fmin(lo, d[k]);
            hi = fmax(hi, d[k]);
        }
        return 0.5 * (hi - lo);
    }
    for (int k = 0; k < ne - 1; k++) ext[k] = 0.5 * fabs(ext[k + 1] - ext[k]);
    int ns = ne - 1, top = (int)ceil(top_frac * ns);
    if (top < 1) top = 1;
    if (top > ns) top = ns;
    qsort(ext, (size_t)ns, sizeof *ext, cmp_desc);
    double A = 0;
    for (int k = 0; k < top; k++) A += ext[k];
    return A / top;
}

int tp_wrinkle_analyze(tp_wrinkle_ws *w, int n, const double *s, const double *y, const tp_wrinkle_opts *o,
                       tp_wrinkle_out *out, tp_wrinkle_spec *spec)
{
    tp_wrinkle_opts def;
    if (!o) {
        tp_wrinkle_opts_default(&def);
        o = &def;
    }
    if (!w || !s || !y || !out || n < 8 || o->pad < 1 || !(o->second_frac > 0) || !(o->band_lo > 0) ||
        !(o->band_hi > o->band_lo) || !(o->top_frac > 0 && o->top_frac <= 1)) {
        tp_error_set(TP_ERR_INPUT, "tp_wrinkle_analyze: need a workspace, n >= 8 samples (got %d) and valid "
                     "options (pad >= 1, second_frac > 0, 0 < band_lo < band_hi, top_frac in (0, 1])", n);
        return TP_ERR_INPUT;
    }
    if ((long)o->pad * n > (1L << 28)) {
        tp_error_set(TP_ERR_INPUT, "tp_wrinkle_analyze: pad %d x n %d is too long a transform", o->pad, n);
        return TP_ERR_INPUT;
    }
    double ymax = 0;
    for (int k = 0; k < n; k++) {
        if (!isfinite(s[k]) || !isfinite(y[k])) {
            tp_error_set(TP_ERR_NUMERIC, "tp_wrinkle_analyze: sample %d is not finite (s %g, y %g)", k, s[k], y[k]);
            return TP_ERR_NUMERIC;
        }
        if (k && !(s[k] > s[k - 1])) {
            tp_error_set(TP_ERR_INPUT, "tp_wrinkle_analyze: s not increasing at sample %d", k);
            return TP_ERR_INPUT;
        }
        ymax = fmax(ymax, fabs(y[k]));
    }
    double t0 = tp_wtime();
    int nfft = o->pad * n, rc = ws_size(w, n, nfft);
    if (rc) return rc;
    memset(out, 0, sizeof *out);
    out->n = n;
    out->s0 = s[0];
    out->s1 = s[n - 1];
    out->ds = (s[n - 1] - s[0]) / (n - 1);
    memcpy(w->sd, s, (size_t)n * sizeof *s);
    memcpy(w->yd, y, (size_t)n * sizeof *y);
    detrend(n, s, w->q, w->yd);
    /* The amplitude from the samples themselves: resampling a wrinkle of
     * ten samples per wavelength would cut its crests by up to 5%. */
    out->A = amplitude(n, s, w->yd, o->top_frac, w->ext, &out->nswing);
    for (int k = 0; k < n; k++) w->su[k] = s[0] + k * out->ds;
    w->su[n - 1] = s[n - 1];
    resample(n, s, w->yd, w->su, w->yu);

    double wsum = 0;
    for (int k = 0; k < n; k++) {
        double hann = 0.5 * (1 - cos(2 * M_PI * k / (n - 1)));
        w->in[k] = hann * w->yu[k];
        wsum += hann;
    }
    for (int k = n; k < nfft; k++) w->in[k] = 0;
    fftw_execute(w->plan);
    int nf = nfft / 2 + 1;
    double norm = 1 / (wsum * wsum);
    for (int j = 0; j < nf; j++) {
        w->f[j] = j / (nfft * out->ds);
        w->P[j] = (w->X[j][0] * w->X[j][0] + w->X[j][1] * w->X[j][1]) * norm;
    }

    /* Two periods in the window at least; the Nyquist bin has no right
     * neighbour and holds the ring-stagger zigzag, not wrinkles. */
    int jmin = 2 * o->pad, jmax = nf - 2, jm = -1;
    for (int j = jmin; j <= jmax; j++)
        if (w->P[j] > w->P[j - 1] && w->P[j] >= w->P[j + 1] && (jm < 0 || w->P[j] > w->P[jm])) jm = j;
    if (jm >= 0 && out->A > 64 * DBL_EPSILON * ymax) {
        out->found = 1;
        out->f = (jm + peak_offset(w->P, jm)) / (nfft * out->ds);
        out->lambda = 1 / out->f;
        out->power = w->P[jm];
        int j2 = -1;
        for (int j = jmin; j <= jmax; j++) {
            if (j == jm || !(w->P[j] > w->P[j - 1] && w->P[j] >= w->P[j + 1])) continue;
            double ratio = (double)jm / j; /* lambda_j / lambda_main */
            if (ratio >= o->band_lo && ratio <= o->band_hi) continue;
            if (j2 < 0 || w->P[j] > w->P[j2]) j2 = j;
        }
        if (j2 >= 0) {
            out->lambda2 = nfft * out->ds / (j2 + peak_offset(w->P, j2));
            out->ratio2 = w->P[j2] / w->P[jm];
            out->multi = out->ratio2 >= o->second_frac;
        }
    }
    if (!isfinite(out->A) || !isfinite(out->lambda) || !isfinite(out->power) || !isfinite(out->lambda2)) {
        tp_error_set(TP_ERR_NUMERIC, "tp_wrinkle_analyze: non-finite spectrum result");
        return TP_ERR_NUMERIC;
    }
    if (spec) {
        spec->nf = nf;
        spec->f = w->f;
        spec->P = w->P;
        spec->n = n;
        spec->s = w->sd;
        spec->y = w->yd;
    }
    tp_count("wrinkle.analyze", 1);
    tp_time_add("wrinkle.analyze", tp_wtime() - t0);
    return TP_OK;
}

int tp_geom_wrinkles(const tp_geom_profile *prof, double end_frac, tp_wrinkle_ws *w, const tp_wrinkle_opts *o,
                     tp_wrinkle_out *out, tp_wrinkle_spec *spec)
{
    int i0, cnt, rc = tp_geom_wrinkle_range(prof, end_frac, &i0, &cnt);
    if (rc) return rc;
    return tp_wrinkle_analyze(w, cnt, prof->s + i0, prof->Rin + i0, o, out, spec);
}
