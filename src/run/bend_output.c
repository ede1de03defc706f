/* bend_output.c - what the bending scene writes: branch.csv's rows (one
 * per accepted point, flushed per row, labelled "fundamental", "b1", ...),
 * the profiles/ files of each row, events.json and the critical modes
 * (modes/event_NN.vtu).
 *
 * Profiles (analysis.profiles): before each row of branch.csv goes out,
 * profiles/row_NNNN.csv (per ring: s, K_hat, R_y) and, when the wrinkle
 * region has the 8 rings tp_geom_wrinkles needs, spectrum_NNNN.csv (its
 * power spectrum), NNNN the row's 0-based index in branch.csv. Written
 * before the row, so that a kill between the two leaves a file the resumed
 * run rewrites (same index, same state) rather than a row without one. A
 * row whose state folded has no profile (the axis is not defined).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "run/bend_internal.h"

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

int bend_open_csv(bend *b, int append)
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
    if (tw_tft > 0) cJSON_AddNumberToObject(t, "rel_vs_tft", bend_rel(o->theta_w, tw_tft));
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

int bend_write_row(bend *b, const char *label, const double *x, const tp_cont_point *pt, const obs *o)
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

int bend_write_events(bend *b)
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

int bend_write_mode(bend *b, int id, const double *x, const double *mode)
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

