/* run.c - the life of a run (run.h): directory, set-up, solver dispatch,
 * report. */
#include "run/run.h"
#include "run/checkpoint.h"

#include "analysis/surface.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <omp.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include "io/output.h"
#include "run/checkpoint.h"

static int mkdir_p(const char *path)
{
    char buf[1100];
    snprintf(buf, sizeof buf, "%s", path);
    for (char *p = buf + 1; *p; p++) {
        if (*p != '/') continue;
        *p = 0;
        if (mkdir(buf, 0777) != 0 && errno != EEXIST) return -1;
        *p = '/';
    }
    return mkdir(buf, 0777) != 0 && errno != EEXIST ? -1 : 0;
}

/* Creates the run directory; an existing one is an error unless force, in
 * which case it is renamed aside (never deleted). */
static int make_rundir(tp_run *r)
{
    struct stat sb;
    if (stat(r->dir, &sb) == 0) {
        if (!r->flags.force) {
            tp_error_set(TP_ERR_INPUT, "output directory '%s' already exists (key output.dir): choose another "
                         "with --set output.dir=PATH, or pass --force to move it aside", r->dir);
            return TP_ERR_INPUT;
        }
        char old[1200];
        for (int k = 1;; k++) {
            snprintf(old, sizeof old, "%s.old.%d", r->dir, k);
            if (stat(old, &sb) != 0) break;
        }
        if (rename(r->dir, old) != 0) {
            tp_error_set(TP_ERR_IO, "cannot move existing '%s' aside to '%s': %s", r->dir, old, strerror(errno));
            return TP_ERR_IO;
        }
        tp_log(1, "tubepath: moved the existing %s to %s\n", r->dir, old);
    }
    if (mkdir_p(r->dir) != 0) {
        tp_error_set(TP_ERR_IO, "cannot create output directory '%s' (key output.dir): %s", r->dir, strerror(errno));
        return TP_ERR_IO;
    }
    char p[1200];
    snprintf(p, sizeof p, "%s/RUNNING", r->dir);
    FILE *f = fopen(p, "w");
    if (!f) {
        tp_error_set(TP_ERR_IO, "output directory '%s' is not writable: %s", r->dir, strerror(errno));
        return TP_ERR_IO;
    }
    fprintf(f, "tubepath run in progress (pid %ld); summary.json appears when it ends\n", (long)getpid());
    fclose(f);
    return TP_OK;
}

int tp_run_path(const tp_run *r, const char *file, char *out, size_t n)
{
    if ((size_t)snprintf(out, n, "%s/%s", r->dir, file) >= n) {
        tp_error_set(TP_ERR_IO, "path too long: %s/%s", r->dir, file);
        return TP_ERR_IO;
    }
    return TP_OK;
}

void tp_run_warn(tp_run *r, const char *fmt, ...)
{
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    tp_log(0, "tubepath: warning: %s\n", msg);
    cJSON_AddItemToArray(r->warnings, cJSON_CreateString(msg));
}

/* The fixed vertex: a body vertex of the middle ring on the top line
 * (y > 0, away from the compressed side where wrinkles form). Any vertex
 * would do for the physics (see linalg.h); this one keeps the tube's middle
 * in place in the written states. */
static int pick_fixed_vertex(const tp_mesh *m)
{
    int best = 0;
    double bd = INFINITY;
    const int mid = m->nring / 2;
    for (int v = 0; v < m->nv; v++) {
        if (m->ring[v] != mid) continue;
        double d = fabs(m->phi0[v] - M_PI / 2);
        if (d < bd) { bd = d; best = v; }
    }
    return best;
}

int tp_run_setup(tp_run *r)
{
    const tp_case *c = &r->cs;
    tp_mesh_opts mo = { .R0 = 1.0, .L0 = c->L_over_R0, .edge = c->edge, .nvert = c->nvert, .align = c->align };
    double t0 = tp_wtime();
    r->mesh = tp_mesh_create(&mo);
    if (!r->mesh) return tp_error_code() ? tp_error_code() : TP_ERR_INTERNAL;
    tp_time_add("setup.mesh", tp_wtime() - t0);
    tp_units_from_case(c, r->mesh->edge_mean, &r->u);
    tp_mesh_quality q;
    tp_mesh_quality_get(r->mesh, &q);

    cJSON *ms = cJSON_AddObjectToObject(r->summary, "mesh");
    cJSON_AddNumberToObject(ms, "vertices", r->mesh->nv);
    cJSON_AddNumberToObject(ms, "triangles", r->mesh->nt);
    cJSON_AddNumberToObject(ms, "edges", r->mesh->ne);
    cJSON_AddNumberToObject(ms, "hinges", r->mesh->nh);
    cJSON_AddNumberToObject(ms, "rings", r->mesh->nring);
    cJSON_AddNumberToObject(ms, "per_ring", r->mesh->nper);
    cJSON_AddNumberToObject(ms, "edge_mean", r->mesh->edge_mean);
    cJSON_AddNumberToObject(ms, "edge_ratio", q.edge_ratio);
    cJSON_AddNumberToObject(ms, "angle_min_deg", q.angle_min_deg);
    cJSON_AddNumberToObject(ms, "body_edge_ratio", q.body_edge_ratio);
    cJSON_AddNumberToObject(ms, "body_angle_min_deg", q.body_angle_min_deg);
    cJSON_AddStringToObject(ms, "align", c->align == TP_ALIGN_LONGITUDINAL ? "longitudinal" : "circumferential");
    tp_units_to_json(&r->u, cJSON_AddObjectToObject(r->summary, "units"));

    tp_log(1, "tubepath: %s: %d vertices, %d triangles, edge %.4g R0 (ratio %.3f, min angle %.1f deg)\n",
           c->name, r->mesh->nv, r->mesh->nt, r->mesh->edge_mean, q.edge_ratio, q.angle_min_deg);
    tp_log(1, "tubepath: alpha %.5g, Foppl-von Karman %.4g, p_hat(R0) %.5g (%.4g atm), wrinkle wavelength "
           "%.4g R0 = %.3g edges\n", r->u.alpha, r->u.fvk, r->u.p_hat0, r->u.p_atm, r->u.lambda,
           r->u.edges_per_lambda);
    if (r->u.edges_per_lambda < 6)
        tp_run_warn(r, "the mesh cannot resolve wrinkles: %.2f edges per predicted wavelength "
                    "(2 pi sqrt(alpha) R0 = %.4g R0), fewer than 6; refine mesh.edge or raise material.alpha",
                    r->u.edges_per_lambda, r->u.lambda);

    tp_model_params par = {
        .ks = r->u.ks, .kb = r->u.kb, .p = 0, .ktau = r->u.ktau, .kcm = r->u.kcm, .theta = 0,
        .lid_factor = c->lid_factor, .rim_stiff = c->rim_stiff, .gauge_rotation = 1,
        .terms = TP_TERM_BIT(TP_TERM_STRETCH) | TP_TERM_BIT(TP_TERM_BEND),
    };
    if (c->pressure_on) par.terms |= TP_TERM_BIT(TP_TERM_PRESSURE);
    if (c->cm_on && c->K_cm > 0) par.terms |= TP_TERM_BIT(TP_TERM_CM);
    /* Analyses a scene may skip are declared, so that the report shows
     * their zero calls rather than nothing. */
    static const char *const analyses[] = { "eigs.calls", "eigs.opx", "cont.steps", "relax.calls", "bend.rows" };
    for (size_t k = 0; k < sizeof analyses / sizeof analyses[0]; k++) tp_count_declare(analyses[k]);
    /* The hands are switched on by the scene (protocol), not here. */
    t0 = tp_wtime();
    r->model = tp_model_create(r->mesh, &par);
    if (!r->model) return tp_error_code() ? tp_error_code() : TP_ERR_INTERNAL;
    if (c->solver == TP_SOLVER_NEWTON || c->eigen_on) {
        /* the model's low-rank terms, and room for the flip's (solve.h) */
        const int rank = 4 + (c->relax_precond == TP_PRECOND_FLIP ? TP_LBFGS_FLIP : 0);
        r->H = tp_hess_create(r->mesh, pick_fixed_vertex(r->mesh), rank);
        if (!r->H) return tp_error_code() ? tp_error_code() : TP_ERR_INTERNAL;
    }
    tp_time_add("setup.model", tp_wtime() - t0);
    r->x = tp_malloc(sizeof(double) * 3 * r->mesh->nv);
    if (!r->x) return TP_ERR_NOMEM;
    memcpy(r->x, r->mesh->x0, sizeof(double) * 3 * r->mesh->nv);
    return TP_OK;
}

int tp_run_fixed_vertex(const tp_run *r)
{
    return r->H ? tp_hess_fixed_vertex(r->H) : pick_fixed_vertex(r->mesh);
}

int tp_run_solve(tp_run *r, tp_solve_stats *st)
{
    tp_solve_opts o = { .ftol = r->cs.ftol, .xtol = r->cs.xtol, .maxiter = r->cs.maxiter,
                        .indefinite = r->cs.indefinite, .shift0 = TP_SHIFT_FLOOR * r->u.ks, .quiet = 0 };
    if (r->cs.solver == TP_SOLVER_CG) {
        o.maxiter = r->cs.maxiter * 1000;
        return tp_nlcg(r->model, tp_run_fixed_vertex(r), r->x, &o, st);
    }
    return tp_newton(r->model, r->H, r->x, &o, st);
}

int tp_run_write_state(tp_run *r, const char *file, const double *x)
{
    char p[1200];
    int rc = tp_run_path(r, file, p, sizeof p);
    if (rc) return rc;
    const int nv = r->mesh->nv, n = 3 * nv;
    double *u = tp_malloc(sizeof(double) * (n + 4 * (size_t)nv));
    if (!u) return TP_ERR_NOMEM;
    for (int i = 0; i < n; i++) u[i] = x[i] - r->mesh->x0[i];
    /* The discrete curvatures (Meyer et al., surface.h) ride along, so that
     * ParaView and tubepath plot can colour the surface by them; a surface
     * too degenerate for them (a folded kink) is written without. */
    double *K = u + n, *Hm = K + nv, *k1 = Hm + nv, *kt = k1 + nv;
    tp_curvature_out co = { .H = Hm, .K = K, .k1 = k1, .kthth = kt };
    int nf = 5;
    if (tp_surface_curvature(r->mesh, x, NULL, NULL, &co) != TP_OK) {
        tp_run_warn(r, "%s: no curvature fields (%s)", file, tp_error_msg());
        tp_error_clear();
        nf = 1;
    }
    tp_vtu_field f[5] = { { "displacement", 3, u }, { "gaussian_curvature", 1, K }, { "mean_curvature", 1, Hm },
                          { "k1", 1, k1 }, { "kappa_thth", 1, kt } };
    double t0 = tp_wtime();
    rc = tp_vtu_write(p, r->mesh, x, f, nf);
    tp_time_add("output.vtu", tp_wtime() - t0);
    free(u);
    return rc;
}

void tp_run_free(tp_run *r)
{
    free(r->x);
    r->x = NULL;
    tp_hess_free(&r->H);
    tp_model_free(&r->model);
    tp_mesh_free(&r->mesh);
    if (r->summary) cJSON_Delete(r->summary);
    r->summary = NULL;
}

static void add_counters(cJSON *o)
{
    cJSON *cn = cJSON_AddObjectToObject(o, "counters"), *tm = cJSON_AddObjectToObject(o, "timers");
    for (int i = 0; i < tp_counters_n(); i++) {
        int is_timer;
        double v;
        const char *name = tp_counter_name(i, &is_timer, &v);
        cJSON_AddNumberToObject(is_timer ? tm : cn, name, v);
    }
}

/* "phases": per phase its entries, wall time and nonzero increments of
 * every counter and timer (core.h), in the order the phases began. */
static void add_phases(cJSON *o)
{
    cJSON *ph = cJSON_AddArrayToObject(o, "phases");
    for (int p = 0; p < tp_phases_n(); p++) {
        double w;
        int e;
        cJSON *j = cJSON_CreateObject();
        cJSON_AddStringToObject(j, "name", tp_phase_info(p, &w, &e));
        cJSON_AddNumberToObject(j, "entries", e);
        cJSON_AddNumberToObject(j, "wall_seconds", w);
        cJSON *cn = cJSON_AddObjectToObject(j, "counters"), *tm = cJSON_AddObjectToObject(j, "timers");
        for (int i = 0; i < tp_counters_n(); i++) {
            int is_timer;
            double v, d = tp_phase_value(p, i);
            const char *name = tp_counter_name(i, &is_timer, &v);
            if (d != 0) cJSON_AddNumberToObject(is_timer ? tm : cn, name, d);
        }
        cJSON_AddItemToArray(ph, j);
    }
}

/* The model's parameters at the end of the run, in internal units: with
 * reference.vtu and state_final.vtu they let anyone recompute the energy of
 * the final state (tools/energy_from_files.py). */
static void add_model_params(tp_run *r)
{
    if (!r->model) return;
    const tp_model_params *p = tp_model_params_of(r->model);
    cJSON *in = cJSON_AddObjectToObject(r->summary, "internal");
    cJSON_AddNumberToObject(in, "ks", p->ks);
    cJSON_AddNumberToObject(in, "kb", p->kb);
    cJSON_AddNumberToObject(in, "p", p->p);
    cJSON_AddNumberToObject(in, "ktau", p->ktau);
    cJSON_AddNumberToObject(in, "kcm", p->kcm);
    cJSON_AddNumberToObject(in, "theta", p->theta);
    cJSON_AddNumberToObject(in, "lid_factor", p->lid_factor);
    cJSON_AddNumberToObject(in, "rim_stiff", p->rim_stiff);
    cJSON *t = cJSON_AddArrayToObject(in, "terms");
    for (int k = 0; k < TP_NTERMS; k++)
        if (p->terms & TP_TERM_BIT(k)) cJSON_AddItemToArray(t, cJSON_CreateString(tp_term_names[k]));
}

/* The run itself, once its directory is ready (new, or resumed). */
static int run_body(tp_run *r_)
{
    tp_run r = *r_;
    const tp_case *c = &r.cs;
    int rc = TP_OK;
    tp_install_signal_handlers();
    tp_counters_reset(); /* the report is this run's: a library caller may run several */
    tp_phases_reset();
    r.summary = cJSON_CreateObject();
    cJSON_AddStringToObject(r.summary, "program", "tubepath");
    cJSON_AddStringToObject(r.summary, "case", c->name);
    cJSON_AddStringToObject(r.summary, "case_file", c->source);
    tp_case_to_json(c, cJSON_AddObjectToObject(r.summary, "keys"));
    r.warnings = cJSON_AddArrayToObject(r.summary, "warnings");
    cJSON_AddNumberToObject(r.summary, "threads", omp_get_max_threads());
    const char *wp = getenv("OMP_WAIT_POLICY");
    cJSON_AddStringToObject(r.summary, "omp_wait_policy", wp ? wp : "unset");
    cJSON_AddNumberToObject(r.summary, "blas_threads", tp_blas_threads());

    tp_phase_enter("setup");
    if (!r.resume) rc = tp_case_json_write(&r, &r.cs);
    if (!rc) rc = tp_run_setup(&r);
    if (!rc && !r.resume) {
        char p[1200];
        rc = tp_run_path(&r, "reference.vtu", p, sizeof p);
        if (!rc) rc = tp_vtu_write(p, r.mesh, r.mesh->x0, NULL, 0);
    }
    if (!rc && r.resume && c->scene != TP_SCENE_BEND) {
        tp_error_set(TP_ERR_INPUT, "--resume %s: only bending runs write checkpoints", r.dir);
        rc = TP_ERR_INPUT;
    }
    if (!rc) {
        switch (c->scene) {
        case TP_SCENE_PRESSURIZE: rc = tp_scene_pressurize(&r); break;
        case TP_SCENE_BEND: rc = tp_scene_bend(&r); break;
        default:
            tp_error_set(TP_ERR_INPUT, "protocol.scene: this build has no runner for scene %d", c->scene);
            rc = TP_ERR_INPUT;
        }
    }
    add_model_params(&r);
    tp_phase_enter(NULL);
    const double wall = tp_wtime() - r.t_start;
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    const double peak_mb = ru.ru_maxrss / 1024.0; /* Linux: kilobytes */
    cJSON_AddNumberToObject(r.summary, "wall_seconds", wall);
    cJSON_AddNumberToObject(r.summary, "peak_memory_MB", peak_mb);
    cJSON_AddStringToObject(r.summary, "status", rc ? "failed" : r.interrupted ? "interrupted" : "completed");
    if (r.resume) cJSON_AddBoolToObject(r.summary, "resumed", 1);
    if (rc) {
        cJSON_AddStringToObject(r.summary, "error", tp_error_msg());
        tp_log(0, "tubepath: run failed: %s\n", tp_error_msg());
    }
    add_counters(r.summary);
    add_phases(r.summary);
    tp_log(1, "\n");
    if (tp_log_level >= 1) {
        tp_counters_print(stderr);
        fputc('\n', stderr);
        tp_phases_print(stderr, r.flags.profile);
    }
    char p[1200];
    int wrc = TP_OK;
    char *js = cJSON_Print(r.summary);
    if (!js) { tp_error_set(TP_ERR_NOMEM, "summary.json: out of memory"); wrc = TP_ERR_NOMEM; }
    else if (!tp_run_path(&r, "summary.json", p, sizeof p)) wrc = tp_write_text_atomic(p, js);
    free(js);
    if (wrc) tp_log(0, "tubepath: error: %s\n", tp_error_msg());
    if (!tp_run_path(&r, "RUNNING", p, sizeof p)) unlink(p);
    tp_log(1, "tubepath: %s in %.1f s, peak memory %.0f MB; results in %s/\n",
           rc ? "failed" : r.interrupted ? "interrupted" : "done", wall, peak_mb, r.dir);
    const int sig = r.interrupted;
    tp_run_free(&r);
    if (rc == TP_ERR_INPUT) return 2;
    if (rc || wrc) return 1;
    return sig ? 128 + sig : 0;
}

int tp_run_case(const tp_case *c, const tp_run_flags *fl)
{
    tp_run r;
    memset(&r, 0, sizeof r);
    r.ckpt_slot = -1;
    r.cs = *c;
    r.flags = *fl;
    r.t_start = tp_wtime();
    if (c->threads > 0) omp_set_num_threads(c->threads);
    if (c->outdir[0]) snprintf(r.dir, sizeof r.dir, "%s", c->outdir);
    else snprintf(r.dir, sizeof r.dir, "runs/%s", c->name);
    int rc = make_rundir(&r);
    if (rc) {
        tp_log(0, "tubepath: error: %s\n", tp_error_msg());
        return rc == TP_ERR_INPUT ? 2 : 1;
    }
    return run_body(&r);
}

int tp_run_resume(const char *dir, const tp_run_flags *fl)
{
    tp_run r;
    memset(&r, 0, sizeof r);
    r.ckpt_slot = -1;
    r.flags = *fl;
    r.t_start = tp_wtime();
    r.resume = 1;
    snprintf(r.dir, sizeof r.dir, "%s", dir);
    int rc = tp_case_json_read(dir, &r.cs);
    r.resumed_from = r.cs;
    for (int i = 0; !rc && i < fl->nsets; i++) rc = tp_case_set_resumed(&r.cs, fl->sets[i]);
    if (!rc && fl->nsets) rc = tp_case_validate(&r.cs);
    char p[1200];
    struct stat sb;
    snprintf(p, sizeof p, "%s/checkpoint.json", dir);
    if (!rc && stat(p, &sb) != 0) {
        tp_error_set(TP_ERR_INPUT, "--resume %s: no checkpoint.json there (only bending runs write checkpoints)", dir);
        rc = TP_ERR_INPUT;
    }
    if (!rc && fl->previous) {
        snprintf(p, sizeof p, "%s/" TP_CKPT_PREV, dir);
        if (stat(p, &sb) != 0) {
            tp_error_set(TP_ERR_INPUT, "--resume %s --previous: no " TP_CKPT_PREV " there (the run has written "
                                       "one checkpoint only, or was written before tubepath kept the previous one)",
                         dir);
            rc = TP_ERR_INPUT;
        }
    }
    snprintf(p, sizeof p, "%s/RUNNING", dir);
    FILE *f = rc ? NULL : fopen(p, "w");
    if (!rc && !f) {
        tp_error_set(TP_ERR_IO, "--resume %s: the directory is not writable: %s", dir, strerror(errno));
        rc = TP_ERR_IO;
    }
    if (f) { fprintf(f, "tubepath run resumed (pid %ld)\n", (long)getpid()); fclose(f); }
    if (rc) {
        tp_log(0, "tubepath: error: %s\n", tp_error_msg());
        return rc == TP_ERR_INPUT ? 2 : 1;
    }
    snprintf(r.cs.outdir, sizeof r.cs.outdir, "%s", dir);
    if (r.cs.threads > 0) omp_set_num_threads(r.cs.threads);
    return run_body(&r);
}
