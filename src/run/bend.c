/* bend.c - the bending scene: pressurize, then follow the equilibria in the
 * lid target angle theta by arclength continuation (cont.h), with stability
 * at every point, events located and classified, critical modes exported,
 * and branch switching onto the stable state nearby at each instability
 * (the physical loading path, NOTES.md section 6).
 *
 * Rows (branch.csv, one per accepted point, flushed per row) carry the
 * branch label: "fundamental" for the branch from the straight tube, then
 * "b1", "b2", ... for each branch entered by a switch. Stops: theta beyond
 * protocol.theta_max_deg, K_hat (from the lids) beyond protocol.kappa_max,
 * protocol.max_steps points, a step below ds_min, or a state whose
 * innermost line folded (a kink beyond which the model is not physical);
 * each stop is stated in summary.json ("stop").
 *
 * Classification of an instability (documented in README.md):
 *  - on the fundamental branch, the first one is the wrinkling bifurcation
 *    if the stable state reached past it keeps the torque (drop < 5%), and
 *    a direct collapse (kink) if the torque drops by more;
 *  - on a wrinkled branch, an instability after which the torque drops by
 *    more than 5% is the kink; one after which the dominant wavelength of the
 *    compressed line changes by more than 15%, or a second spectral peak
 *    appears, is the sinusoidal-to-multi-wavelength transition;
 *  - anything else is reported as a secondary bifurcation or a fold.
 *
 * Hoop curvature and wrinkle extent (analysis.curvature; NOTES.md section 3,
 * the SI's "Extent of wrinkles"): per row kappa_thth (surface.h, about the
 * smoothed medial axis) is averaged along the innermost line of the central
 * half of the rings (times R: 1 for the circle, below 1 as the section
 * flattens), and theta_w = argmax over the angle of kappa_thth(state) -
 * kappa_thth(reference), per angular column over the same rings (smoothed
 * over 3 columns), with the reference the first instability's located state
 * (kappa_w, "immediately before the onset"). Before that reference exists
 * theta_w is 0. On resume the reference is recomputed from that state as
 * written in modes/event_NN.vtu (bit for bit: %.17g), so resumed rows are
 * those of an uninterrupted run; a resume without that file fails.
 *
 * Profiles (analysis.profiles): before each row of branch.csv goes out,
 * profiles/row_NNNN.csv (per ring: s, K_hat, R_y) and, when the wrinkle
 * region has the 8 rings tp_geom_wrinkles needs, spectrum_NNNN.csv (its
 * power spectrum), NNNN the row's 0-based index in branch.csv. Written
 * before the row, so that a kill between the two leaves a file the resumed
 * run rewrites (same index, same state) rather than a row without one. A
 * row whose state folded has no profile (the axis is not defined).
 *
 * Theory basis (analysis.p_hat_basis): with E_eff, every dimensionless group
 * of the theory that carries the modulus uses Y_eff = E_eff t, the tangent
 * modulus of this run's ramp at the target pressure (pressurize.c):
 * p_hat_eff = p R / Y_eff and alpha_eff^2 = B / (Y_eff R^2) = alpha^2 Y/Y_eff
 * (the hinges' B is not rescaled: the lattice's nonlinearity is in its
 * springs). Torques and resultants the theory returns in units of Y_eff are
 * multiplied by Y_eff/Y, so that every theory column stays in the units of
 * the measured ones (E t R^2, E t); curvatures and angles carry no modulus.
 */
#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "analysis/geometry.h"
#include "analysis/intersect.h"
#include "analysis/surface.h"
#include "analysis/modes.h"
#include "analysis/theory.h"
#include "io/output.h"
#include "run/checkpoint.h"
#include "run/run.h"
#include "run/tube_ops.h"

#define DEG (M_PI / 180.0)
#define MAXEV 16
#define CURV_FRAC 0.5  /* rings of kappa_thth_inner and theta_w: the central half, as N_z */
#define THW_WINDOW 3   /* theta_w: moving average over 3 angular columns against lattice noise */

typedef struct obs {
    double gamma, kappa_lids, K_lids, K_med, kappa_med, M, Rx, Ry, lambda, A;
    double K_fit;      /* K_hat of the medial axis's turning-rate fit, central half (geometry.h) */
    double N_z;        /* axial stress resultant / (E t) on the innermost line, central half */
    double kthth_inner;/* R kappa_thth on the innermost line, central half (analysis.curvature) */
    double theta_w;    /* wrinkle extent (radians); 0 until the reference exists */
    long isect;        /* self-intersecting triangle pairs (0: none) */
    double isect_z0;   /* reference z / L0 of the first ones */
    int multi, folded;
} obs;

/* The switch relaxes one sign where the mode's parity is below -this and
 * the state's mirror defect below TP_MIRROR_DEFECT times the perturbation,
 * from the state's symmetric part and the mode's antisymmetric part; a
 * follow (which starts from the state itself) asks TP_MIRROR_DEFECT_FOLLOW. */
#define TP_MIRROR_PARITY 0.99
#define TP_MIRROR_DEFECT 0.2
#define TP_MIRROR_DEFECT_FOLLOW 0.02

typedef struct bend {
    tp_run *r;
    tube_ctx tc;
    tp_cont_ops ops;
    tp_cont_opts co;
    tp_csv *csv;
    cJSON *events;
    tp_theory_onset on;
    double p_hat;
    int nev, nevent, step;
    tp_geom_profile *prof;
    tp_wrinkle_ws *ws;
    tp_isect_ws *isect;
    double *Nzz;       /* nv: per-vertex N_zz of the current row */
    int curv;          /* analysis.curvature: the kappa_thth_inner and theta_w columns */
    double *kth, *kref;/* nv: kappa_thth of the current state and of the reference */
    double *axt;       /* 3 nring: medial-axis tangents for kappa_thth */
    int have_ref;      /* kref holds the first instability's located state */
    int sinus;         /* the first instability was wrinkling: b1 is the sinusoidal branch */
    double ye;         /* Y_eff / Y of the theory basis (1 with analysis.p_hat_basis = E) */
    int profiles;      /* analysis.profiles: profiles/row_NNNN.csv per row */
    int fold_w;        /* tp_geom_opts.fold_window: rings per Seide-Weingarten wavelength, odd */
    long rows0;        /* rows branch.csv held before this process (resume) */
    int *mirror;       /* the mesh's mirror map z -> L0 - z (mirror.c), NULL without the symmetry */
} bend;

/* kappa_thth of x into kth, about the medial axis b->prof holds for x:
 * the smoothed centroids, and their central differences as tangents (the
 * bent rings tilt; e_z would mix in the axial curvature). */
static int hoop(bend *b, const double *x, double *kth)
{
    const tp_geom_profile *p = b->prof;
    const int n = p->n;
    for (int i = 0; i < n; i++) {
        const int lo = i > 0 ? i - 1 : 0, hi = i < n - 1 ? i + 1 : n - 1;
        for (int d = 0; d < 3; d++) b->axt[3 * i + d] = p->c[3 * hi + d] - p->c[3 * lo + d];
    }
    tp_curvature_out co = { .kthth = kth };
    return tp_surface_curvature(b->r->mesh, x, p->c, b->axt, &co);
}

/* The switch's reference follows the known branch in TP_REF_STEPS equal
 * steps of theta (h each) from the branch's last point; each step's Newton
 * starts from a prediction instead of the last state: step 1 along the
 * branch's tangent there (dx/dtheta = tx / tl, arclength.c), unless the
 * point is near a fold (|tl| < TP_NEAR_FOLD_TL, cont.h, where the tangent
 * comes from the bordered system and says little about x),
 * then the secant through the last two states (x_k = 2 x_{k-1} - x_{k-2}).
 * x holds x_{k-1} on entry and the prediction on return; prev keeps x_{k-1}
 * for the next step. The prediction's error is O(h^2), the plain restart's
 * O(h): on the quick start, eight plain steps took 21 factorizations, eight
 * predicted ones 16, four predicted ones 8, and 6 once tp_cont_newton
 * stopped at the round-off floor without refactoring; the reference the
 * same to 1e-10 (bench item 14). */
#define TP_REF_STEPS 4
/* Newton iterations per step. From an O(h^2) start Newton converges in two
 * or three where it converges at all (the quick start: 6 factorizations
 * for the four steps); where it does not, the known branch is nearly
 * singular past a many-fold onset and the residual creeps (bend_p026 at
 * 26k: 3.7e-8 against ftol 1e-9 after 30 iterations, at both bifurcations,
 * 23 and 30 factorizations, each an LDL^T on that unstable branch). Ten
 * iterations tell the two apart. */
#define TP_REF_MAXIT 10

static void reference_predict(const tp_cont *c, int n, int k, double h, double *x, double *prev)
{
    if (k == 1) {
        tp_cont_state s;
        tp_cont_snapshot(c, &s);
        memcpy(prev, x, sizeof(double) * n);
        if (s.tx && fabs(s.tl) >= TP_NEAR_FOLD_TL)
            for (int i = 0; i < n; i++) x[i] += h * s.tx[i] / s.tl;
        return;
    }
    for (int i = 0; i < n; i++) {
        const double xi = x[i];
        x[i] = 2 * xi - prev[i];
        prev[i] = xi;
    }
}

/* The reference of theta_w: kappa_thth of the first instability's state. */
static int set_reference(bend *b, const double *x)
{
    tp_geom_opts go;
    tp_geom_opts_default(&go);
    go.fold_window = b->fold_w;
    tp_geom_axis_out ax;
    int rc = tp_geom_axis(b->r->mesh, x, &go, &ax, b->prof);
    if (!rc) rc = hoop(b, x, b->kref);
    if (!rc) b->have_ref = 1;
    return rc;
}

/* Observables of a state at theta (the model's theta must be set). */
static int observe(bend *b, const double *x, double dEdl, obs *o)
{
    tp_run *r = b->r;
    memset(o, 0, sizeof *o);
    tp_geom_lids_out lo;
    int rc = tp_geom_kappa_from_lids(r->mesh, x, r->L_p, r->R_p, &lo);
    if (rc == TP_ERR_NUMERIC) { o->folded = 1; tp_error_clear(); return TP_OK; }
    if (rc) return rc;
    o->gamma = lo.gamma;
    o->kappa_lids = lo.kappa * r->R_p;
    o->K_lids = o->kappa_lids / (1 + o->kappa_lids);
    o->M = 0.5 * dEdl / (r->R_p * r->R_p);
    tp_geom_opts go;
    tp_geom_opts_default(&go);
    go.fold_window = b->fold_w;
    tp_geom_axis_out ax;
    rc = tp_geom_axis(r->mesh, x, &go, &ax, b->prof);
    if (rc == TP_ERR_NUMERIC) { o->folded = 1; tp_error_clear(); return TP_OK; }
    if (rc) return rc;
    o->K_med = ax.K * r->R_p;
    o->K_fit = ax.K_fit * r->R_p;
    o->kappa_med = ax.kappa * r->R_p;
    o->Rx = ax.Rx;
    o->Ry = ax.Ry;
    tp_wrinkle_opts wo;
    tp_wrinkle_opts_default(&wo);
    tp_wrinkle_out wr;
    if (tp_geom_wrinkles(b->prof, go.end_frac, b->ws, &wo, &wr, NULL) == TP_OK && wr.found) {
        o->lambda = wr.lambda;
        o->A = wr.A;
        o->multi = wr.multi;
    } else {
        tp_error_clear(); /* no wrinkle signal: lambda = A = 0 */
    }
    if (b->curv) {
        double km;
        if ((rc = hoop(b, x, b->kth)) != TP_OK) return rc;
        if ((rc = tp_surface_inner_mean(r->mesh, b->kth, CURV_FRAC, &km, NULL)) != TP_OK) return rc;
        o->kthth_inner = km * r->R_p;
        if (b->have_ref &&
            (rc = tp_surface_theta_w(r->mesh, b->kth, b->kref, CURV_FRAC, THW_WINDOW, &o->theta_w, NULL, NULL)) != TP_OK)
            return rc;
    }
    /* N_z: the springs' virial stress (surface.h), rotated to the local
     * axis of each ring, averaged along the innermost line over the central
     * half of the rings (away from the lids, as the paper does). */
    tp_stress_out so = { .Nzz = b->Nzz };
    if ((rc = tp_surface_stress(r->mesh, x, r->u.ks, NULL, NULL, &so)) != TP_OK) return rc;
    if ((rc = tp_surface_inner_mean(r->mesh, b->Nzz, 0.5, &o->N_z, NULL)) != TP_OK) return rc;
    /* Self-intersection: the first pairs of triangles that cross. */
    tp_isect_out io;
    if ((rc = tp_isect_find(b->isect, x, NULL, &io)) != TP_OK) return rc;
    o->isect = io.npairs;
    o->isect_z0 = io.npairs ? 0.5 * (io.z0_min + io.z0_max) / r->mesh->L0 : 0;
    return TP_OK;
}

static double rel(double a, double b) { return b != 0 ? (a - b) / b : 0; }

static const char *const base_cols[] = {
    "step", "theta_deg", "gamma_deg", "kappa_hat_lids", "K_hat_lids", "K_hat_medial", "kappa_hat_medial",
    "K_hat_medial_fit", "M_hat", "M_hat_tft", "M_hat_qiu", "E_stretch", "E_bend", "E_pV", "E_hands", "E_cm",
    "E_total", "Rx", "Ry", "lambda", "A", "N_z", "N_z_tft" };
#define NBASE ((int)(sizeof base_cols / sizeof base_cols[0]))
/* Only with analysis.curvature (absent otherwise: the header says which). */
static const char *const curv_cols[] = { "kappa_thth_inner", "theta_w_deg", "theta_w_tft_deg" };
#define NCURV 3
static const char *const eig_cols[] = { "neg", "n_eig" };
#define NEIGC 2
static const char *const tail_cols[] = { "newton_iter", "ds_deg", "residual", "wall_s" };
#define NTAIL 4
#define NCOLS (NBASE + NCURV + NEIGC + MAXEV + NTAIL)

static int open_csv(bend *b, int append)
{
    const char *names[NCOLS];
    static char eign[MAXEV][16];
    int k = 0;
    for (int i = 0; i < NBASE; i++) names[k++] = base_cols[i];
    for (int i = 0; b->curv && i < NCURV; i++) names[k++] = curv_cols[i];
    for (int i = 0; i < NEIGC; i++) names[k++] = eig_cols[i];
    for (int i = 0; i < b->nev; i++) { snprintf(eign[i], sizeof eign[i], "eig%d", i + 1); names[k++] = eign[i]; }
    for (int i = 0; i < NTAIL; i++) names[k++] = tail_cols[i];
    char p[1200];
    int rc = tp_run_path(b->r, "branch.csv", p, sizeof p);
    if (rc) return rc;
    b->csv = tp_csv_open_labelled(p, "branch", k, names, append);
    return b->csv ? TP_OK : (tp_error_code() ? tp_error_code() : TP_ERR_IO);
}

/* results.theta_w_deg_at_K: theta_w beside TFT's at the last row of the
 * sinusoidal regime (the branch b1 entered by the wrinkling switch), the
 * extent the paper follows up to the multi-wavelength transition. Kept in
 * the summary as rows come, so that a checkpoint carries it. */
static void note_sinusoidal(bend *b, const obs *o, double tw_tft)
{
    cJSON *res = cJSON_GetObjectItem(b->r->summary, "results");
    cJSON_DeleteItemFromObject(res, "theta_w_deg_at_K");
    cJSON *t = cJSON_AddObjectToObject(res, "theta_w_deg_at_K");
    cJSON_AddNumberToObject(t, "step", b->step);
    cJSON_AddNumberToObject(t, "K_hat_lids", o->K_lids);
    cJSON_AddNumberToObject(t, "K_hat_medial", o->K_med);
    cJSON_AddNumberToObject(t, "measured", o->theta_w / DEG);
    cJSON_AddNumberToObject(t, "tft", tw_tft / DEG);
    if (tw_tft > 0) cJSON_AddNumberToObject(t, "rel_vs_tft", rel(o->theta_w, tw_tft));
}

/* One profiles/ file: either the per-ring profile (sp NULL) or the
 * spectrum. Lengths in R0 (internal units), K_hat = K R with R the
 * pressurized radius, as in branch.csv. The DC bin is left out: the signal
 * is detrended, and its wavelength would be infinite. */
typedef struct prof_file {
    const char *path;
    const tp_geom_profile *p;
    const tp_wrinkle_spec *sp;
    double R;
} prof_file;

static int fill_prof(FILE *f, void *ctx)
{
    const prof_file *pf = ctx;
    if (!pf->sp) {
        const tp_geom_profile *p = pf->p;
        fputs("ring,s,K_hat,R_y\n", f);
        for (int i = 0; i < p->n; i++) {
            const double K = p->K[i] * pf->R;
            if (!isfinite(p->s[i]) || !isfinite(K) || !isfinite(p->Rin[i])) {
                tp_error_set(TP_ERR_NUMERIC, "%s: ring %d: non-finite profile value", pf->path, i);
                return TP_ERR_NUMERIC;
            }
            fprintf(f, "%d,%.17g,%.17g,%.17g\n", i, p->s[i], K, p->Rin[i]);
        }
    } else {
        const tp_wrinkle_spec *sp = pf->sp;
        fputs("f,wavelength,power\n", f);
        for (int j = 1; j < sp->nf; j++) {
            if (!(sp->f[j] > 0) || !isfinite(sp->f[j]) || !isfinite(sp->P[j])) {
                tp_error_set(TP_ERR_NUMERIC, "%s: bin %d: non-finite or zero frequency or power", pf->path, j);
                return TP_ERR_NUMERIC;
            }
            fprintf(f, "%.17g,%.17g,%.17g\n", sp->f[j], 1.0 / sp->f[j], sp->P[j]);
        }
    }
    if (ferror(f)) {
        tp_error_set(TP_ERR_IO, "%s: write failed", pf->path);
        return TP_ERR_IO;
    }
    return TP_OK;
}

/* profiles/row_NNNN.csv and spectrum_NNNN.csv of row `row` from b->prof,
 * which observe() has just filled for this row's state. The spectrum is
 * computed again (one FFT, against a Newton solve per row) rather than
 * kept from observe(): the workspace's arrays live only until its next
 * use, and observe() also runs on states that are not rows. */
static int write_profiles(bend *b, long row)
{
    tp_run *r = b->r;
    const double t0 = tp_wtime();
    char name[64], p[1200];
    snprintf(name, sizeof name, "profiles/row_%04ld.csv", row);
    int rc = tp_run_path(r, name, p, sizeof p);
    prof_file pf = { .path = p, .p = b->prof, .R = r->R_p };
    if (!rc) rc = tp_write_atomic(p, fill_prof, &pf);
    int nw = !rc;
    if (!rc) {
        tp_geom_opts go;
        tp_geom_opts_default(&go);
        tp_wrinkle_opts wo;
        tp_wrinkle_opts_default(&wo);
        tp_wrinkle_out wr;
        tp_wrinkle_spec sp;
        rc = tp_geom_wrinkles(b->prof, go.end_frac, b->ws, &wo, &wr, &sp);
        if (rc == TP_ERR_INPUT) {
            /* fewer than 8 rings between the end cuts: no spectrum (README) */
            tp_error_clear();
            rc = TP_OK;
        } else if (!rc) {
            snprintf(name, sizeof name, "profiles/spectrum_%04ld.csv", row);
            pf.sp = &sp;
            if (!(rc = tp_run_path(r, name, p, sizeof p))) rc = tp_write_atomic(p, fill_prof, &pf);
            nw += !rc;
        }
    }
    tp_count("profiles.writes", nw);
    tp_time_add("output.profiles", tp_wtime() - t0);
    return rc;
}

static int write_row(bend *b, const char *label, const double *x, const tp_cont_point *pt, const obs *o)
{
    tp_run *r = b->r;
    double term[TP_NTERMS], v[NCOLS];
    tp_model_params_of(r->model)->theta = pt->lam;
    double E = tp_model_energy(r->model, x, term);
    tp_theory_point th;
    double mt = 0, mq = 0, nt = 0, twt = 0;
    if (tp_theory_point_compute(&b->on, o->K_lids, &th) == TP_OK) {
        mt = b->ye * th.tft_M, mq = b->ye * th.qiu_M, nt = b->ye * th.tft_n_z, twt = th.tft_theta_w;
    } else tp_error_clear();
    double base[NBASE] = { b->step, pt->lam / DEG, o->gamma / DEG, o->kappa_lids, o->K_lids, o->K_med,
                           o->kappa_med, o->K_fit, o->M, mt, mq, term[TP_TERM_STRETCH], term[TP_TERM_BEND],
                           term[TP_TERM_PRESSURE], term[TP_TERM_HANDS], term[TP_TERM_CM], E, o->Rx, o->Ry,
                           o->lambda, o->A, o->N_z, nt };
    int k = 0;
    for (int i = 0; i < NBASE; i++) v[k++] = base[i];
    if (b->curv) {
        v[k++] = o->kthth_inner;
        v[k++] = o->theta_w / DEG;
        v[k++] = twt / DEG;
        if (b->sinus && !strcmp(label, "b1")) note_sinusoidal(b, o, twt);
    }
    v[k++] = pt->neg;
    v[k++] = pt->nevals;
    /* Eigenvalues that ARPACK did not deliver are written as 0; n_eig says
     * how many of eig1.. are meaningful. */
    for (int i = 0; i < b->nev; i++) v[k++] = i < pt->nevals ? pt->evals[i] : 0.0;
    v[k++] = pt->iters;
    v[k++] = pt->ds / (M_SQRT2 * DEG);
    v[k++] = pt->res;
    v[k++] = tp_wtime() - r->t_start;
    if (b->profiles && !o->folded) {
        int rc = write_profiles(b, b->rows0 + tp_csv_nrows(b->csv));
        if (rc) return rc;
    }
    tp_count("bend.rows", 1);
    return tp_csv_row_mixed(b->csv, label, v);
}

static int write_events(bend *b)
{
    char p[1200];
    int rc = tp_run_path(b->r, "events.json", p, sizeof p);
    if (rc) return rc;
    char *s = cJSON_Print(b->events);
    if (!s) { tp_error_set(TP_ERR_NOMEM, "events.json: out of memory"); return TP_ERR_NOMEM; }
    rc = tp_write_text_atomic(p, s);
    free(s);
    return rc;
}

static int write_mode(bend *b, int id, const double *x, const double *mode)
{
    tp_run *r = b->r;
    const int nv = r->mesh->nv;
    double *mag = tp_malloc(sizeof(double) * nv), *u = tp_malloc(sizeof(double) * 3 * nv);
    if (!mag || !u) { free(mag); free(u); return TP_ERR_NOMEM; }
    for (int v = 0; v < nv; v++) {
        mag[v] = sqrt(mode[3 * v] * mode[3 * v] + mode[3 * v + 1] * mode[3 * v + 1] + mode[3 * v + 2] * mode[3 * v + 2]);
        for (int c = 0; c < 3; c++) u[3 * v + c] = x[3 * v + c] - r->mesh->x0[3 * v + c];
    }
    tp_vtu_field f[3] = { { "mode", 3, mode }, { "mode_magnitude", 1, mag }, { "displacement", 3, u } };
    char name[64], p[1200];
    snprintf(name, sizeof name, "modes/event_%02d.vtu", id);
    int rc = tp_run_path(r, name, p, sizeof p);
    if (!rc) rc = tp_vtu_write(p, r->mesh, x, f, 3);
    free(mag); free(u);
    return rc;
}

/* Handles an event detected by the last step: locate, describe, export,
 * and (for an instability) switch. On a switch, *xs receives the new state
 * at *lam_s and *switched = 1. */
static int event_body(bend *b, tp_cont *c, int kind, int branch, int *nfirst, double *lam_prev_lambda,
                      double *xs, double *lam_s, int *switched, const char **why_stop)
{
    tp_run *r = b->r;
    const int n = 3 * r->mesh->nv;
    *switched = 0;
    tp_event ev;
    if (tp_log_level == 1 && isatty(STDERR_FILENO)) fputc('\n', stderr); /* end the progress line */
    tp_log(1, "tubepath: locating the %s detected at theta %.6f deg\n",
           kind == TP_EVENT_FOLD ? "fold" : "bifurcation", tp_cont_lambda(c) / DEG);
    double t0 = tp_wtime();
    int rc = tp_cont_locate(c, kind, &ev);
    tp_time_add("events.locate", tp_wtime() - t0);
    if (rc) return rc;
    const int id = ++b->nevent;
    tp_model_params_of(r->model)->theta = ev.lam;
    obs o;
    const int had_ref = b->have_ref;
    if ((rc = observe(b, ev.x, ev.dEdl, &o)) != TP_OK) { tp_event_clear(&ev); return rc; }
    cJSON *e = cJSON_CreateObject();
    cJSON_AddItemToArray(b->events, e);
    cJSON_AddNumberToObject(e, "id", id);
    cJSON_AddStringToObject(e, "kind", kind == TP_EVENT_FOLD ? "fold" : "bifurcation");
    cJSON_AddStringToObject(e, "branch", branch == 0 ? "fundamental" : "switched");
    cJSON_AddNumberToObject(e, "branch_index", branch);
    cJSON_AddNumberToObject(e, "theta_deg", ev.lam / DEG);
    cJSON_AddNumberToObject(e, "theta_bracket_deg_lo", ev.lam_bracket[0] / DEG);
    cJSON_AddNumberToObject(e, "theta_bracket_deg_hi", ev.lam_bracket[1] / DEG);
    cJSON_AddNumberToObject(e, "location_evaluations", ev.iterations);
    cJSON_AddBoolToObject(e, "located", ev.located);
    if (!ev.located)
        tp_run_warn(r, "event %d: located only to within %.3g deg (analysis.event_tol %.3g relative asks for %.3g deg): "
                       "the location stopped inside the bracket [%.6f, %.6f] deg",
                    id, fabs(ev.lam_bracket[1] - ev.lam_bracket[0]) / DEG, r->cs.event_tol,
                    r->cs.event_tol * fabs(ev.lam) / DEG, ev.lam_bracket[0] / DEG, ev.lam_bracket[1] / DEG);
    cJSON_AddNumberToObject(e, "gamma_deg", o.gamma / DEG);
    cJSON_AddNumberToObject(e, "kappa_hat_lids", o.kappa_lids);
    cJSON_AddNumberToObject(e, "K_hat_lids", o.K_lids);
    cJSON_AddNumberToObject(e, "K_hat_medial", o.K_med);
    cJSON_AddNumberToObject(e, "kappa_hat_medial", o.kappa_med);
    cJSON_AddNumberToObject(e, "K_hat_medial_fit", o.K_fit);
    cJSON_AddNumberToObject(e, "M_hat", o.M);
    if (b->curv) {
        cJSON_AddNumberToObject(e, "kappa_thth_inner", o.kthth_inner);
        if (had_ref) cJSON_AddNumberToObject(e, "theta_w_deg", o.theta_w / DEG);
    }
    cJSON_AddNumberToObject(e, "neg_before", ev.neg_before);
    cJSON_AddNumberToObject(e, "neg_after", ev.neg_after);
    cJSON_AddNumberToObject(e, "multiplicity", ev.multiplicity);
    cJSON *ea = cJSON_AddArrayToObject(e, "eigenvalues");
    for (int i = 0; i < ev.nevals; i++) cJSON_AddItemToArray(ea, cJSON_CreateNumber(ev.evals[i]));
    if (ev.mode) {
        tp_mode_char mc;
        if (tp_mode_character(r->mesh, ev.mode, &mc) == TP_OK) {
            cJSON *m = cJSON_AddObjectToObject(e, "mode");
            cJSON_AddNumberToObject(m, "z_center_over_L", mc.z_center);
            cJSON_AddNumberToObject(m, "z_width_over_L", mc.z_width);
            cJSON_AddNumberToObject(m, "phi_peak_deg", mc.phi_peak_deg);
            cJSON_AddNumberToObject(m, "angular_extent_deg", mc.extent_deg);
            cJSON_AddNumberToObject(m, "axial_wavelength", mc.lambda);
            cJSON_AddNumberToObject(m, "axial_wavenumber", mc.wavenumber);
            cJSON_AddBoolToObject(m, "multi_wavelength", mc.multi);
        } else tp_error_clear();
        if ((rc = write_mode(b, id, ev.x, ev.mode)) != TP_OK) { tp_event_clear(&ev); return rc; }
        char f[64];
        snprintf(f, sizeof f, "modes/event_%02d.vtu", id);
        cJSON_AddStringToObject(e, "file", f);
    }
    /* Both medial curvatures: on a wrinkled branch the paper's (a mean of
     * the local curvature's norm) rectifies the wrinkles' ripple, and only
     * the turning-rate fit follows the bend (docs/DECISIONS.md). */
    tp_log(1, "tubepath: event %d: %s at theta %.6f deg, K_hat %.5f (medial %.5f, fit %.5f), M_hat %.5f, "
           "%d -> %d negative eigenvalues\n", id, kind == TP_EVENT_FOLD ? "fold" : "bifurcation", ev.lam / DEG,
           o.K_lids, o.K_med, o.K_fit, o.M, ev.neg_before, ev.neg_after);
    const int instability = ev.neg_after > ev.neg_before || kind == TP_EVENT_FOLD;
    /* The first instability's located state is theta_w's reference (kappa_w);
     * the mark lets a resume find it again (modes/event_NN.vtu). */
    if (instability && *nfirst == 0) {
        cJSON_AddBoolToObject(e, "first_instability", 1);
        if (b->curv && (rc = set_reference(b, ev.x)) != TP_OK) { tp_event_clear(&ev); return rc; }
    }
    const char *cls = kind == TP_EVENT_FOLD ? "fold" : (instability ? "secondary bifurcation" : "restabilisation");
    /* Switch only off a stable branch: past an event on an already unstable
     * one the other negative directions remain, and no stable state is near. */
    if (instability && ev.neg_before > 0) cls = kind == TP_EVENT_FOLD ? "fold (unstable branch)" : "bifurcation (unstable branch)";
    if (instability && ev.neg_before == 0 && r->cs.switch_on && ev.mode) {
        const double dl = r->cs.switch_dtheta_deg * DEG;
        double *xref = tp_malloc(sizeof(double) * n);
        if (!xref) { tp_event_clear(&ev); return TP_ERR_NOMEM; }
        /* The known branch at the relaxation angle, followed from the
         * branch's last accepted point (past the event, where H is regular:
         * from the event state itself, where H is singular along the mode,
         * Newton's step along the mode is round-off over round-off and can
         * land on the new stable branch, which then equals every candidate
         * and the switch rejects them all - seen at p_hat 0.026) in
         * TP_REF_STEPS equal steps of theta, each started from a prediction
         * (reference_predict) and corrected by plain Newton (which converges
         * to the unstable equilibrium as readily as to a stable one). It must come out unstable. If it comes out stable, Newton
         * left the known branch for another stable state (the branch folds
         * before the relaxation angle, as the sinusoidal branch does at p_hat
         * 0.026, or the step along the soft mode carried it off): that is no
         * reference, which is reported, and the switch then treats the event
         * like a fold. At a fold there is no known state past it: any stable
         * state counts, and the distance is measured from the event's state.
         * (Comparing with the stable state instead rejected both candidates
         * at p_hat 0.026, which relaxed to a state 3e-8 above it, and left
         * the run on the unstable branch.) The same holds, reported, when a
         * step's Newton does not converge (then xref is no equilibrium), and
         * when the branch past the event has more than switch_ref_max_neg
         * negative eigenvalues: past a few, every factorization of the known
         * branch is the simplicial LDL^T (the lifted LL^T keeps TP_LIFT_MAX
         * = 8 lifts), 10-16 times an LL^T, and at p_hat 0.013, where 16
         * modes cross in one step, the reference took over 30 minutes. Any
         * stable state is off so unstable a branch; the reference would only
         * add the energy comparison. The reference is the switch's cost,
         * not the location's: its phase and its own timer (at p_hat 0.164 it took 29 of the 31 minutes the
         * report had put under "event location"). */
        tp_phase_enter("branch switching");
        t0 = tp_wtime();
        memcpy(xref, kind == TP_EVENT_FOLD ? ev.x : tp_cont_x(c), sizeof(double) * n);
        double Eref = INFINITY;
        if (kind != TP_EVENT_FOLD) {
            const char *noref = NULL; /* why there is no reference, or NULL */
            if (ev.neg_after > r->cs.switch_ref_max_neg) {
                noref = "skipped";
                tp_run_warn(r, "event %d: the known branch has %d negative eigenvalues past the event, more than "
                               "analysis.switch_reference_max_neg = %d: the switch follows no reference and takes "
                               "any stable state, as at a fold",
                            id, ev.neg_after, r->cs.switch_ref_max_neg);
            } else {
                int it;
                double res = 0;
                const double l0 = tp_cont_lambda(c);
                const long f0 = tp_counter_get("hess.factor");
                double *xp = tp_malloc(sizeof(double) * n);
                if (!xp) rc = TP_ERR_NOMEM;
                for (int k = 1; k <= TP_REF_STEPS && !rc && !noref; k++) {
                    const double lk = l0 + (ev.lam + dl - l0) * k / TP_REF_STEPS;
                    if (tp_stop_signal) {
                        tp_error_set(TP_ERR_INTERRUPTED, "following the known branch interrupted by signal %d at "
                                     "theta %.6f deg", (int)tp_stop_signal, lk / DEG);
                        rc = TP_ERR_INTERRUPTED;
                        break;
                    }
                    reference_predict(c, n, k, (ev.lam + dl - l0) / TP_REF_STEPS, xref, xp);
                    rc = tp_cont_newton(&b->ops, xref, lk, b->co.ftol, b->co.xtol, TP_REF_MAXIT, 1, &it, &res);
                    if (!rc && !(res < b->co.ftol)) {
                        noref = "unconverged";
                        tp_run_warn(r, "event %d: following the known branch, Newton stalled at theta %.6f deg "
                                       "(rms force %.3g, solver.ftol %.3g): the switch has no reference and takes "
                                       "any stable state, as at a fold",
                                    id, lk / DEG, res, b->co.ftol);
                    }
                }
                free(xp);
                cJSON_AddNumberToObject(e, "reference_factorizations", (double)(tp_counter_get("hess.factor") - f0));
                int fneg = -1, fnev;
                double fev;
                if (!rc && !noref) rc = tp_cont_count_negative(&b->ops, xref, ev.lam + dl, 1, &fev, NULL, &fnev, &fneg);
                if (rc) { free(xref); tp_event_clear(&ev); return rc; }
                if (!noref) {
                    Eref = b->ops.energy(b->ops.ctx, xref, ev.lam + dl);
                    cJSON_AddNumberToObject(e, "reference_negative_eigenvalues", fneg);
                    if (fneg == 0) {
                        noref = "stable";
                        tp_run_warn(r, "event %d: the known branch at theta %.6f deg came out stable (Newton left "
                                       "it): the switch has no reference and takes any stable state, as at a fold",
                                    id, (ev.lam + dl) / DEG);
                        cJSON_AddNumberToObject(e, "reference_energy_discarded", Eref);
                        Eref = INFINITY;
                    }
                }
            }
            /* how the switch judged its candidates: against the known
             * branch ("followed"), or as at a fold (why there was none) */
            cJSON_AddStringToObject(e, "reference", noref ? noref : "followed");
            if (noref) memcpy(xref, ev.x, sizeof(double) * n);
        }
        tp_time_add("events.switch_reference", tp_wtime() - t0);
        /* at a bifurcation only: at a fold the mode is the known branch's own
         * direction, and there is no other branch to follow */
        ev.follow_steps = kind == TP_EVENT_BIFURCATION ? r->cs.switch_follow : 0;
        /* A mirror-symmetric state and an antisymmetric mode: the two signs'
         * states are mirror images (mirror.c), of the same energy; one is
         * relaxed. The soft phase mode of a wrinkled branch leaves its
         * states off symmetric (4e-5 - 2.8e-3 edges measured), so the
         * relaxations start from the state's symmetric part and the mode's
         * antisymmetric part, whose two signs are exact images. That moves
         * the start by half the defect, which TP_MIRROR_DEFECT keeps within
         * a tenth of the perturbation itself (docs/DECISIONS.md). A follow
         * starts on the branch from the state as located, and keeps the
         * tighter TP_MIRROR_DEFECT_FOLLOW (at 1.2e-3 edges, 1.2% of the
         * perturbation, 113k's two relaxations ended 1.5e-13 apart in
         * energy without the symmetrization). */
        const int fv = tp_run_fixed_vertex(r);
        if (b->mirror && b->mirror[fv] == fv) {
            const double def = tp_mirror_defect(r->mesh, b->mirror, ev.x, fv);
            const double par = tp_mirror_parity(r->mesh, b->mirror, ev.mode);
            cJSON_AddNumberToObject(e, "mirror_defect_edges", def);
            cJSON_AddNumberToObject(e, "mode_parity", par);
            const int follow = ev.follow_steps > 0;
            ev.mirror_signs = par < -TP_MIRROR_PARITY &&
                              def < (follow ? TP_MIRROR_DEFECT_FOLLOW : TP_MIRROR_DEFECT) * r->cs.switch_amp;
            if (ev.mirror_signs && !follow) {
                tp_mirror_symmetrize(r->mesh, b->mirror, ev.x, fv);
                tp_mirror_antisymmetrize(r->mesh, b->mirror, ev.mode);
                tp_count("switch.mirror_symmetrized", 1);
            }
            tp_log(1, "  switch: state %.2e edges from mirror-symmetric, mode parity %+.6f%s\n", def, par,
                   !ev.mirror_signs ? ""
                   : follow         ? ": the signs are mirror images, one is followed"
                                    : ": the signs are mirror images, one is relaxed from the symmetric parts");
        }
        int found = 0;
        double Es = 0;
        t0 = tp_wtime();
        const long fp0 = tp_counter_get("switch.follow_points"), fr0 = tp_counter_get("switch.follow_reached");
        rc = tp_cont_switch(&b->ops, &b->co, &ev, dl, r->cs.switch_amp * r->mesh->edge_mean, tp_tube_relax, xref,
                            Eref, 0.01 * r->cs.switch_amp * r->mesh->edge_mean, xs, &found, &Es);
        tp_time_add("events.switch", tp_wtime() - t0);
        free(xref);
        if (rc) { tp_event_clear(&ev); return rc; }
        cJSON *sw = cJSON_AddObjectToObject(e, "switch");
        cJSON_AddBoolToObject(sw, "found", found == TP_SWITCH_FOUND);
        /* the signs tried, less those that reached a stable state along
         * the bifurcated branch (switch_follow), which were not relaxed */
        const long followed = tp_counter_get("switch.follow_reached") - fr0;
        cJSON_AddNumberToObject(sw, "signs_relaxed", (ev.mirror_signs ? 1 : 2) - (double)followed);
        if (ev.follow_steps > 0) {
            cJSON_AddNumberToObject(sw, "signs_followed", (double)followed);
            cJSON_AddNumberToObject(sw, "follow_points", (double)(tp_counter_get("switch.follow_points") - fp0));
        }
        cJSON_AddNumberToObject(sw, "theta_deg", (ev.lam + dl) / DEG);
        if (found == TP_SWITCH_RUNAWAY) {
            /* No stable state near the branch, but the relaxation ran
             * downhill away from it: a snap. Its torque (the hands' 1/2
             * dE/dtheta is defined off equilibrium too) says how much load
             * the tube lost on the way; the state is kept for inspection,
             * never continued from. */
            const double lr = ev.lam + dl;
            tp_model_params_of(r->model)->theta = lr;
            obs os;
            if ((rc = observe(b, xs, b->ops.dE_dlam(b->ops.ctx, xs, lr), &os)) != TP_OK) { tp_event_clear(&ev); return rc; }
            tp_model_params_of(r->model)->theta = ev.lam;
            const double drop = (o.M - os.M) / fabs(o.M);
            cJSON_AddBoolToObject(sw, "runaway", 1);
            cJSON_AddNumberToObject(sw, "energy_below_known_branch", isfinite(Eref) ? Eref - Es : 0);
            cJSON_AddNumberToObject(sw, "M_hat", os.M);
            cJSON_AddNumberToObject(sw, "torque_drop", drop);
            if (drop > 0.05) {
                cls = (*nfirst == 0) ? "collapse" : "kink";
                *why_stop = (*nfirst == 0) ? "the tube collapsed (no stable state near the branch; the branch beyond is unstable)"
                                           : "the tube kinked (no stable state near the branch; the branch beyond is unstable)";
            } else if (*nfirst == 0) cls = "instability (no stable state found nearby)";
            char f[64], p[1200];
            snprintf(f, sizeof f, "states/event_%02d_runaway.vtu", id);
            if (r->cs.write_states && !tp_run_path(r, f, p, sizeof p)) {
                if ((rc = tp_run_write_state(r, f, xs)) != TP_OK) { tp_event_clear(&ev); return rc; }
                cJSON_AddStringToObject(sw, "file", f);
            }
            tp_log(1, "tubepath: event %d: no stable state nearby; the relaxation ran away (torque drop %.0f%%)\n", id,
                   100 * drop);
        } else if (found) {
            *switched = 1;
            *lam_s = ev.lam + dl;
            tp_model_params_of(r->model)->theta = *lam_s;
            obs os;
            if ((rc = observe(b, xs, b->ops.dE_dlam(b->ops.ctx, xs, *lam_s), &os)) != TP_OK) { tp_event_clear(&ev); return rc; }
            double drop = (o.M - os.M) / fabs(o.M);
            cJSON_AddNumberToObject(sw, "energy_below_known_branch", isfinite(Eref) ? Eref - Es : 0);
            cJSON_AddNumberToObject(sw, "M_hat", os.M);
            cJSON_AddNumberToObject(sw, "torque_drop", drop);
            cJSON_AddNumberToObject(sw, "lambda", os.lambda);
            cJSON_AddNumberToObject(sw, "A", os.A);
            if (b->curv && b->have_ref) {
                cJSON_AddNumberToObject(sw, "kappa_thth_inner", os.kthth_inner);
                cJSON_AddNumberToObject(sw, "theta_w_deg", os.theta_w / DEG);
            }
            if (os.folded || drop > 0.05) cls = (*nfirst == 0) ? "collapse" : "kink";
            else if (*nfirst == 0) cls = "wrinkling", b->sinus = 1;
            else if ((*lam_prev_lambda > 0 && os.lambda > 0 && fabs(os.lambda / *lam_prev_lambda - 1) > 0.15) || os.multi)
                cls = "multi-wavelength";
            if (os.lambda > 0) *lam_prev_lambda = os.lambda;
            char f[64], p[1200];
            snprintf(f, sizeof f, "states/event_%02d_switched.vtu", id);
            if (r->cs.write_states && !tp_run_path(r, f, p, sizeof p)) {
                if ((rc = tp_run_write_state(r, f, xs)) != TP_OK) { tp_event_clear(&ev); return rc; }
                cJSON_AddStringToObject(sw, "file", f);
            }
            if (os.folded) *why_stop = "the state past the event has a folded innermost line (kink): the model is not physical beyond it";
        } else if (*nfirst == 0) {
            cls = "instability (no stable state found nearby)";
        }
    }
    if (instability) (*nfirst)++;
    cJSON_AddStringToObject(e, "classification", cls);
    /* Theory beside the measurement, for the first instability. */
    if (instability && *nfirst == 1) {
        cJSON *th = cJSON_AddObjectToObject(e, "theory");
        const double Mt = b->ye * b->on.tft_M_w, Mq = b->ye * b->on.qiu_M_w; /* units of E t R^2 */
        cJSON_AddNumberToObject(th, "tft_K_hat_w", b->on.tft_K_w);
        cJSON_AddNumberToObject(th, "tft_M_hat_w", Mt);
        cJSON_AddNumberToObject(th, "tft_nc_K_hat_w", b->on.tft_nc_K_w);
        cJSON_AddNumberToObject(th, "qiu_kappa_hat_w", b->on.qiu_kappa_w);
        cJSON_AddNumberToObject(th, "qiu_K_hat_w", b->on.qiu_K_w);
        cJSON_AddNumberToObject(th, "qiu_M_hat_w", Mq);
        cJSON_AddNumberToObject(th, "rel_K_medial_vs_qiu", rel(o.K_med, b->on.qiu_K_w));
        cJSON_AddNumberToObject(th, "rel_K_medial_vs_tft", rel(o.K_med, b->on.tft_K_w));
        cJSON_AddNumberToObject(th, "rel_M_vs_tft", rel(o.M, Mt));
        cJSON_AddNumberToObject(th, "rel_M_vs_qiu", rel(o.M, Mq));
        cJSON *res = cJSON_GetObjectItem(r->summary, "results");
        cJSON_AddNumberToObject(res, "K_hat_w_medial", o.K_med);
        cJSON_AddNumberToObject(res, "K_hat_w_lids", o.K_lids);
        cJSON_AddNumberToObject(res, "M_hat_w", o.M);
        /* the lid target angle of the onset (not the SI's wrinkle extent
         * theta_w: that is theta_w_deg_at_K and the branch.csv column) */
        cJSON_AddNumberToObject(res, "theta_onset_deg", ev.lam / DEG);
    }
    tp_log(1, "tubepath: event %d classified: %s\n", id, cls);
    tp_event_clear(&ev);
    return write_events(b);
}

/* A solver stopped by a signal (TP_ERR_INTERRUPTED, its message set): the
 * run stops there as interrupted, saying why and how to resume. */
static void stop_on_signal(tp_run *r, const char **why_stop, const char *why)
{
    tp_log(1, "tubepath: %s\n", tp_error_msg());
    tp_error_clear();
    *why_stop = why;
    r->interrupted = tp_stop_signal;
}

/* An event: located, described, switched from (event_body), accounted as
 * the phases "event location" and "branch switching"; then back to the
 * branch's phase. */
static int handle_event(bend *b, tp_cont *c, int kind, int branch, int *nfirst, double *lam_prev_lambda,
                        double *xs, double *lam_s, int *switched, const char **why_stop)
{
    const char *prev = tp_phase_enter("event location");
    int rc = event_body(b, c, kind, branch, nfirst, lam_prev_lambda, xs, lam_s, switched, why_stop);
    tp_phase_enter(prev);
    return rc;
}

/* Progress: on a terminal one line rewritten in place (step, theta, K_hat,
 * M_hat, events so far, the time left to theta_max at the mean rate so
 * far); nothing when stderr is not a terminal; a full line per step with
 * --verbose. */
static void progress(bend *b, const char *label, const tp_cont_point *pt, const obs *o, double t0)
{
    const double th = pt->lam / DEG, tmax = b->r->cs.theta_max_deg, el = tp_wtime() - t0;
    if (tp_log_level >= 2) {
        tp_log(2, "  [%s] step %4d  theta %8.4f deg  K_hat %.5f  M_hat %.6f  neg %d  newton %d  ds %.3g deg\n", label,
               b->step, th, o->K_lids, o->M, pt->neg, pt->iters, pt->ds / (M_SQRT2 * DEG));
    } else if (tp_log_level == 1 && isatty(STDERR_FILENO)) {
        double left = th > 0 ? el * (tmax - th) / th : 0;
        fprintf(stderr, "\r  [%s] step %d  theta %.3f deg  K_hat %.5f  M_hat %.5f  events %d  ~%.0f s left   ",
                label, b->step, th, o->K_lids, o->M, b->nevent, left > 0 ? left : 0);
    }
}

/* On resume past the first instability: theta_w's reference again, from
 * the event's state as written (the points of modes/event_NN.vtu, exact to
 * the bit), and whether b1 is the sinusoidal branch. The file name is built
 * from the event id, not read from events.json. */
static int resume_reference(bend *b)
{
    tp_run *r = b->r;
    const cJSON *e = NULL, *it;
    cJSON_ArrayForEach(it, b->events) {
        if (cJSON_IsTrue(cJSON_GetObjectItem(it, "first_instability"))) { e = it; break; }
    }
    const cJSON *id = cJSON_GetObjectItem(e, "id");
    if (!e || !cJSON_IsNumber(id) || !(id->valuedouble >= 1 && id->valuedouble <= cJSON_GetArraySize(b->events))) {
        tp_error_set(TP_ERR_INPUT, "--resume %s: the checkpoint is past the first instability, but events.json "
                     "marks none (\"first_instability\"): theta_w's reference curvature (analysis.curvature) "
                     "cannot be recomputed; rerun from the start", r->dir);
        return TP_ERR_INPUT;
    }
    const cJSON *cls = cJSON_GetObjectItem(e, "classification");
    b->sinus = cJSON_IsString(cls) && !strcmp(cls->valuestring, "wrinkling");
    char f[64], p[1200];
    snprintf(f, sizeof f, "modes/event_%02d.vtu", (int)id->valuedouble);
    int rc = tp_run_path(r, f, p, sizeof p);
    if (rc) return rc;
    double *x = tp_malloc(sizeof(double) * 3 * r->mesh->nv);
    if (!x) return TP_ERR_NOMEM;
    if (access(p, F_OK) != 0) {
        tp_error_set(TP_ERR_INPUT, "--resume %s: %s is missing: it holds the first instability's state, from "
                     "which theta_w's reference curvature (analysis.curvature) is recomputed; without it the "
                     "resumed rows would differ: rerun from the start", r->dir, f);
        rc = TP_ERR_INPUT;
    } else if ((rc = tp_vtu_read_points(p, r->mesh->nv, x)) != TP_OK) {
        char why[600];
        snprintf(why, sizeof why, "%s", tp_error_msg());
        tp_error_set(rc, "--resume %s: the first instability's state: %s", r->dir, why);
    } else {
        rc = set_reference(b, x);
    }
    free(x);
    return rc;
}

int tp_scene_bend(tp_run *r)
{
    const tp_case *cs = &r->cs;
    if (!r->H) {
        tp_error_set(TP_ERR_INPUT, "protocol.scene = bend needs the Hessian: solver.method = newton or analysis.eigen = true");
        return TP_ERR_INPUT;
    }
    const int n3 = 3 * r->mesh->nv;
    tp_ckpt ck = { 0 };
    double *ck_tx = NULL, *ck_warm = NULL;
    cJSON *saved = NULL;
    int rc = TP_OK;
    tp_model_params *par = tp_model_params_of(r->model);
    if (r->resume) {
        ck_tx = tp_malloc(sizeof(double) * n3);
        ck_warm = tp_malloc(sizeof(double) * n3);
        if (!ck_tx || !ck_warm) { free(ck_tx); free(ck_warm); return TP_ERR_NOMEM; }
        const char *json = r->flags.previous ? TP_CKPT_PREV : "checkpoint.json";
        if ((rc = tp_ckpt_read_from(r->dir, json, r->mesh->nv, &ck, r->x, ck_tx, ck_warm, (void **)&saved)) != TP_OK) {
            free(ck_tx); free(ck_warm);
            return rc;
        }
        /* --previous: the pair read is whole, and it becomes the last (one
         * rename; the later checkpoint is dropped, as asked, and its rows
         * are truncated below as any resume truncates them). The next
         * checkpoint then goes to the later one's slot (checkpoint.h). */
        if (r->flags.previous) {
            char pp[1200], pc[1200];
            rc = tp_run_path(r, TP_CKPT_PREV, pp, sizeof pp);
            if (!rc) rc = tp_run_path(r, "checkpoint.json", pc, sizeof pc);
            if (!rc && rename(pp, pc) != 0) {
                tp_error_set(TP_ERR_IO, "--resume --previous: cannot move %s to %s: %s", pp, pc, strerror(errno));
                rc = TP_ERR_IO;
            }
            if (rc) {
                free(ck_tx); free(ck_warm);
                cJSON_Delete(saved);
                return rc;
            }
            tp_log(1, "tubepath: resuming from the checkpoint before the last (step %d)\n", ck.step);
        }
        if (r->H && (rc = tp_hess_memory_set(r->H, &ck.hm)) != TP_OK) {
            char msg[512];
            snprintf(msg, sizeof msg, "%s", tp_error_msg());
            tp_error_set(rc, "%s/checkpoint.json: %s", r->dir, msg);
            free(ck_tx); free(ck_warm);
            cJSON_Delete(saved);
            return rc;
        }
        par->p = ck.p;
        par->terms = ck.terms;
        par->theta = ck.lam;
        r->R_p = ck.R_p;
        r->L_p = ck.L_p;
        /* What the interrupted run had reported: its ramp, results, warnings. */
        cJSON *it = cJSON_DetachItemFromObject(saved, "pressure_ramp");
        if (it) cJSON_AddItemToObject(r->summary, "pressure_ramp", it);
        cJSON *w = cJSON_GetObjectItem(saved, "warnings"), *wi;
        cJSON_ArrayForEach(wi, w) cJSON_AddItemToArray(r->warnings, cJSON_Duplicate(wi, 1));
        if ((rc = tp_case_json_resumed(r, ck.step, ck.lam / DEG, saved)) != TP_OK) {
            free(ck_tx); free(ck_warm);
            cJSON_Delete(saved);
            return rc;
        }
        tp_log(1, "tubepath: resuming %s at step %d (theta %.6f deg, branch %s)\n", r->dir, ck.step, ck.lam / DEG, ck.label);
    } else {
        if ((rc = tp_ramp_pressure(r)) != TP_OK) return rc;
        par->terms |= TP_TERM_BIT(TP_TERM_HANDS);
    }
    if (!r->resume && cs->hands_protocol == TP_HANDS_AFTER_RAMP) {
        /* The reference protocol turns the hands on now, at theta = 0: a
         * large non-convex step (the domed lids are pulled flat), solved by
         * shifted Newton whatever the scene's choice. */
        tp_solve_opts o = { .ftol = cs->ftol, .xtol = cs->xtol, .maxiter = 10 * cs->maxiter,
                            .indefinite = TP_INDEF_SHIFT, .shift0 = TP_SHIFT_FLOOR * r->u.ks };
        tp_solve_stats st;
        par->theta = 0;
        if ((rc = tp_newton(r->model, r->H, r->x, &o, &st)) != TP_OK) return rc;
        if (st.reason != TP_CONVERGED) {
            tp_error_set(TP_ERR_NUMERIC, "switching the hands on after the ramp: newton stopped: %s (rms force %.3e)",
                         tp_reason_name(st.reason), st.frms);
            return TP_ERR_NUMERIC;
        }
    }
    bend b;
    memset(&b, 0, sizeof b);
    b.r = r;
    b.tc.r = r;
    b.ops = tp_tube_ops(&b.tc);
    b.nev = cs->eigen_on ? (cs->nev > MAXEV ? MAXEV : cs->nev) : 0;
    b.p_hat = par->p * r->R_p;
    b.curv = cs->curvature_on;
    b.profiles = cs->profiles_on;
    b.rows0 = r->resume ? ck.nrows : 0;
    const double alpha_R = r->u.alpha / r->R_p; /* alpha ~ t / R with the pressurized radius */
    /* The ramp's tangent modulus at the target pressure (the paper's SI:
     * "the resulting d eps/dp for each pressure is inserted in eqs. E_eff,
     * nu_eff"): the stiffness of the lattice at the pressure the tube is
     * bent at. On resume it comes back with the saved pressure_ramp. */
    const cJSON *yv = cJSON_GetObjectItem(cJSON_GetObjectItem(cJSON_GetObjectItem(r->summary, "pressure_ramp"),
                                                              "effective_moduli"), "Y_eff_over_Y_at_target");
    const int have_ye = cJSON_IsNumber(yv) && isfinite(yv->valuedouble) && yv->valuedouble > 0;
    b.ye = 1;
    if (cs->p_hat_basis == TP_PBASIS_E_EFF) {
        if (!have_ye) {
            tp_error_set(TP_ERR_INPUT, "analysis.p_hat_basis = E_eff: the pressure ramp gave no effective modulus "
                         "E_eff (see the warnings); set analysis.p_hat_basis = E");
            rc = TP_ERR_INPUT;
            goto out;
        }
        b.ye = yv->valuedouble;
    }
    const double p_th = b.p_hat / b.ye, alpha_th = alpha_R / sqrt(b.ye);
    if ((rc = tp_theory_onset_compute(p_th, alpha_th, &b.on)) != TP_OK) goto out;
    {
        /* The fold test averages the axis over one wrinkle wavelength (geometry.h):
         * lambda_SW (the theory's, above) in rings of the pressurized length. */
        const double spacing = r->L_p / (r->mesh->nring > 1 ? r->mesh->nring - 1 : 1);
        const double w = b.on.lambda_sw * r->R_p / spacing;
        b.fold_w = isfinite(w) && w < r->mesh->nring ? 2 * (int)ceil(0.5 * (w - 1)) + 1 : 0;
    }
    b.co = (tp_cont_opts){ .ds0 = cs->ds0 * DEG * M_SQRT2, .ds_min = cs->ds_min * DEG * M_SQRT2,
                           .ds_max = cs->ds_max * DEG * M_SQRT2, .lam_min = -10 * DEG,
                           .lam_max = cs->theta_max_deg * DEG, .corr_maxit = 15, .corr_target = 6,
                           .ftol = cs->ftol, .xtol = cs->xtol, .max_angle = 0.3, .event_tol = cs->event_tol,
                           .nev = b.nev, .direction = 1, .stop = &tp_stop_signal };
    cJSON *res = saved ? cJSON_DetachItemFromObject(saved, "results") : NULL;
    if (res) cJSON_AddItemToObject(r->summary, "results", res);
    else res = cJSON_AddObjectToObject(r->summary, "results");
    static const char *const recomputed[] = { "theory", "p_hat", "p_hat_eff", "p_hat_basis", "R_pressurized",
                                              "L_pressurized" };
    for (size_t i = 0; i < sizeof recomputed / sizeof recomputed[0]; i++) /* below, identically */
        cJSON_DeleteItemFromObject(res, recomputed[i]);
    cJSON_AddNumberToObject(res, "p_hat", b.p_hat);
    if (have_ye) cJSON_AddNumberToObject(res, "p_hat_eff", b.p_hat / yv->valuedouble);
    cJSON_AddStringToObject(res, "p_hat_basis", cs->p_hat_basis == TP_PBASIS_E_EFF ? "E_eff" : "E");
    cJSON_AddNumberToObject(res, "R_pressurized", r->R_p);
    cJSON_AddNumberToObject(res, "L_pressurized", r->L_p);
    cJSON *tho = cJSON_AddObjectToObject(res, "theory");
    cJSON_AddNumberToObject(tho, "alpha", alpha_R);
    cJSON_AddStringToObject(tho, "basis", cs->p_hat_basis == TP_PBASIS_E_EFF ? "E_eff" : "E");
    cJSON_AddNumberToObject(tho, "Y_eff_over_Y", b.ye);
    cJSON_AddNumberToObject(tho, "p_hat_used", p_th);
    cJSON_AddNumberToObject(tho, "alpha_used", alpha_th);
    cJSON_AddNumberToObject(tho, "tft_K_hat_w", b.on.tft_K_w);
    cJSON_AddNumberToObject(tho, "tft_M_hat_w", b.ye * b.on.tft_M_w);
    cJSON_AddNumberToObject(tho, "qiu_kappa_hat_w", b.on.qiu_kappa_w);
    cJSON_AddNumberToObject(tho, "qiu_K_hat_w", b.on.qiu_K_w);
    cJSON_AddNumberToObject(tho, "qiu_M_hat_w", b.ye * b.on.qiu_M_w);
    cJSON_AddNumberToObject(tho, "lambda_sw", b.on.lambda_sw);
    b.events = cJSON_CreateArray();
    if (r->resume) {
        /* The events the checkpoint had seen; a later one is located again. */
        char p[1200];
        if (!(rc = tp_run_path(r, "events.json", p, sizeof p))) {
            cJSON_Delete(b.events);
            b.events = NULL;
            rc = tp_events_read(p, ck.nevent, (void **)&b.events);
        }
        if (!rc && !(rc = tp_run_path(r, "branch.csv", p, sizeof p))) rc = tp_csv_truncate(p, ck.nrows);
        b.nevent = ck.nevent;
        b.step = ck.step;
        if (rc) goto out;
    }
    if (!(b.mirror = tp_mesh_mirror_map(r->mesh))) {
        if (tp_error_code() == TP_ERR_NOMEM) { rc = TP_ERR_NOMEM; goto out; }
        tp_log(1, "tubepath: %s: every switch relaxes both signs\n", tp_error_msg());
        tp_error_clear();
    }
    b.prof = tp_geom_profile_create(r->mesh->nring);
    b.ws = tp_wrinkle_ws_create();
    b.isect = tp_isect_create(r->mesh);
    b.Nzz = tp_malloc(sizeof(double) * r->mesh->nv);
    if (b.curv) {
        b.kth = tp_malloc(sizeof(double) * r->mesh->nv);
        b.kref = tp_malloc(sizeof(double) * r->mesh->nv);
        b.axt = tp_malloc(sizeof(double) * 3 * r->mesh->nring);
        if (!b.kth || !b.kref || !b.axt) { rc = TP_ERR_NOMEM; goto out; }
    }
    if (b.curv && r->resume && ck.nfirst > 0 && b.prof && (rc = resume_reference(&b)) != TP_OK) goto out;
    char dirs[1200];
    tp_run_path(r, "modes", dirs, sizeof dirs);
    mkdir(dirs, 0777);
    tp_run_path(r, "states", dirs, sizeof dirs);
    mkdir(dirs, 0777);
    if (b.profiles) {
        tp_run_path(r, "profiles", dirs, sizeof dirs);
        mkdir(dirs, 0777);
    }
    if (!b.events || !b.prof || !b.ws || !b.isect || !b.Nzz || (rc = open_csv(&b, r->resume)) != TP_OK) {
        rc = rc ? rc : TP_ERR_NOMEM;
        goto out;
    }
    rc = write_events(&b);
    double *xs = tp_malloc(sizeof(double) * 3 * r->mesh->nv);
    if (!xs) { rc = TP_ERR_NOMEM; goto out; }
    const char *why_stop = NULL;
    const double t_bend = tp_wtime();
    int branch = r->resume ? ck.branch : 0, nfirst = r->resume ? ck.nfirst : 0, resuming = r->resume;
    double lam0 = r->resume ? ck.lam : 0, last_lambda = r->resume ? ck.last_lambda : 0;
    const double *x_start = r->x;
    const long rows0 = r->resume ? ck.nrows : 0; /* rows already in branch.csv */
    char label[32] = "fundamental";
    if (r->resume) snprintf(label, sizeof label, "%s", ck.label);
    while (!rc && !why_stop) {
        char phase[48];
        snprintf(phase, sizeof phase, "branch %s", label);
        tp_phase_enter(phase);
        tp_cont *c = tp_cont_create(&b.ops, &b.co, x_start, lam0);
        if (!c) { rc = TP_ERR_NOMEM; break; }
        tp_cont_point pt;
        obs o;
        if (resuming) {
            resuming = 0;
            const tp_cont_state s = { .tx = ck_tx, .warm = ck_warm, .tl = ck.tl, .w = ck.w, .ds = ck.ds,
                                      .ds_cap = ck.ds_cap };
            if ((rc = tp_cont_resume(c, &s, &pt)) != TP_OK) { tp_cont_free(&c); break; }
            par->theta = pt.lam;
        } else {
            if ((rc = tp_cont_describe(c, &pt)) != TP_OK) { tp_cont_free(&c); break; }
            par->theta = pt.lam;
            if ((rc = observe(&b, tp_cont_x(c), pt.dEdl, &o)) != TP_OK || (rc = write_row(&b, label, tp_cont_x(c), &pt, &o))) {
                tp_cont_free(&c);
                break;
            }
        }
        int switched = 0;
        while (!rc && !why_stop && !switched) {
            if (b.step >= cs->max_steps) { why_stop = "protocol.max_steps reached"; break; }
            int ev;
            tp_reason why;
            double t0 = tp_wtime();
            rc = tp_cont_step(c, &pt, &ev, &why);
            tp_time_add("cont.step", tp_wtime() - t0);
            if (rc == TP_ERR_INTERRUPTED) {
                /* A signal inside a step (a step costs a minute at 1e5
                 * vertices): stop there. The last checkpoint is the last
                 * accepted row's, from which a resume repeats the step. */
                rc = TP_OK;
                stop_on_signal(r, &why_stop, "interrupted by a signal during a continuation step: tubepath run "
                                             "--resume DIR repeats that step from the last checkpoint");
                break;
            }
            if (rc) break;
            if (why == TP_STEP_TOO_SMALL) {
                tp_run_warn(r, "%s", tp_error_msg());
                tp_error_clear();
                why_stop = "the continuation step fell below protocol.ds_min (see warnings)";
                break;
            }
            b.step++;
            par->theta = pt.lam;
            if ((rc = observe(&b, tp_cont_x(c), pt.dEdl, &o)) != TP_OK) break;
            if ((rc = write_row(&b, label, tp_cont_x(c), &pt, &o)) != TP_OK) break;
            progress(&b, label, &pt, &o, t_bend);
            if (ev != TP_EVENT_NONE) {
                double ls;
                const int nev0 = cJSON_GetArraySize(b.events);
                rc = handle_event(&b, c, ev, branch, &nfirst, &last_lambda, xs, &ls, &switched, &why_stop);
                if (rc == TP_ERR_INTERRUPTED) {
                    /* A signal during the event's location or its switch
                     * (relaxations, the known branch's reference): stop now
                     * rather than after it. The last checkpoint is the row
                     * before the event's, so a resume repeats the event in
                     * full; the rows and events written since are dropped by
                     * it (checkpoint.h). Past the location the event being
                     * handled is the last entry. */
                    const int located = cJSON_GetArraySize(b.events) > nev0;
                    if (located) {
                        cJSON *last = cJSON_GetArrayItem(b.events, cJSON_GetArraySize(b.events) - 1);
                        cJSON_AddBoolToObject(last, "interrupted", 1);
                    }
                    rc = TP_OK;
                    stop_on_signal(r, &why_stop,
                                   located ? "interrupted by a signal during an event's branch switching: tubepath "
                                             "run --resume DIR repeats that event from the checkpoint before it"
                                           : "interrupted by a signal during an event's location: tubepath run "
                                             "--resume DIR repeats that event from the checkpoint before it");
                    break;
                }
                if (rc) break;
                if (switched) {
                    branch++;
                    snprintf(label, sizeof label, "b%d", branch);
                    lam0 = ls;
                    x_start = xs;
                }
            }
            if (o.isect) {
                cJSON *e = cJSON_CreateObject();
                cJSON_AddNumberToObject(e, "id", ++b.nevent);
                cJSON_AddStringToObject(e, "kind", "self-intersection");
                cJSON_AddStringToObject(e, "classification", "self-intersection");
                cJSON_AddNumberToObject(e, "theta_deg", pt.lam / DEG);
                cJSON_AddNumberToObject(e, "K_hat_lids", o.K_lids);
                cJSON_AddNumberToObject(e, "pairs", (double)o.isect);
                cJSON_AddNumberToObject(e, "z_over_L", o.isect_z0);
                cJSON_AddItemToArray(b.events, e);
                if ((rc = write_events(&b)) != TP_OK) break;
                why_stop = "the surface intersects itself: the model is not physical beyond it";
            } else if (o.folded) why_stop = "the innermost line folded (kink): the model is not physical beyond it";
            else if (why == TP_MAXITER) why_stop = "theta reached protocol.theta_max_deg";
            else if (o.K_lids > cs->kappa_max) why_stop = "K_hat reached protocol.kappa_max";
            if (!switched && !why_stop) {
                /* A checkpoint after every row (a switch checkpoints from the
                 * new branch's first step on). */
                tp_ckpt k = { .step = b.step, .branch = branch, .nevent = b.nevent, .nfirst = nfirst,
                              .nrows = rows0 + tp_csv_nrows(b.csv), .last_lambda = last_lambda, .R_p = r->R_p,
                              .L_p = r->L_p, .p = par->p, .terms = par->terms, .lam = tp_cont_lambda(c) };
                snprintf(k.label, sizeof k.label, "%s", label);
                tp_cont_state s;
                tp_cont_snapshot(c, &s);
                k.tl = s.tl;
                k.w = s.w;
                k.ds = s.ds;
                k.ds_cap = s.ds_cap;
                if ((rc = tp_ckpt_write(r, &k, tp_cont_x(c), s.tx, s.warm)) != TP_OK) break;
                if (tp_stop_signal) {
                    why_stop = "interrupted by a signal after a checkpoint: continue with tubepath run --resume DIR";
                    r->interrupted = tp_stop_signal;
                }
            }
        }
        if (!switched) memcpy(r->x, tp_cont_x(c), sizeof(double) * 3 * r->mesh->nv);
        tp_cont_free(&c);
    }
    if (!rc && !why_stop) why_stop = "unknown";
    if (tp_log_level == 1 && isatty(STDERR_FILENO)) fputc('\n', stderr);
    if (why_stop) {
        cJSON_AddStringToObject(r->summary, "stop", why_stop);
        tp_log(1, "tubepath: branch stopped: %s\n", why_stop);
    }
    cJSON_AddNumberToObject(res, "events", b.nevent);
    cJSON_AddNumberToObject(res, "steps", b.step);
    if (!rc && cs->write_states) rc = tp_run_write_state(r, "state_final.vtu", r->x);
    if (!rc && cs->write_hessian) {
        char p[1200];
        if (!(rc = tp_run_path(r, "hessian_final.mtx", p, sizeof p))) {
            tp_factor_info fi;
            rc = b.ops.factor(b.ops.ctx, r->x, par->theta, 0, &fi);
            if (!rc) rc = tp_hess_write_mm(r->H, p);
        }
    }
    free(xs);
out:
    free(ck_tx);
    free(ck_warm);
    cJSON_Delete(saved);
    if (b.csv) { int crc = tp_csv_close(&b.csv); if (!rc) rc = crc; }
    if (b.events) { if (!rc) rc = write_events(&b); cJSON_Delete(b.events); }
    tp_geom_profile_free(&b.prof);
    tp_wrinkle_ws_free(&b.ws);
    tp_isect_free(&b.isect);
    free(b.Nzz);
    free(b.kth);
    free(b.kref);
    free(b.axt);
    free(b.mirror);
    return rc;
}
