/* bench.c - the tubepath benchmarks: where the time of a Newton solve goes,
 * and what Newton buys over the paper's nonlinear CG.
 *
 *   bench newton-vs-cg N [--ftol A,B] [--cg-maxiter M] [--theta-max D] [--dtheta D]
 *   bench iteration N    [--reps 5] [--theta D] [--state pressurized|reference] [--simplicial]
 *   bench eigs N         [--reps 3] [--theta D] [--sigma-ks S]  (sigma = S ks, default -1e-7)
 *   bench scaling        [--max N] [--sizes N1,N2,...] [--reps 3] [--state reference|pressurized]
 *   bench threads N      [--reps 5] [--theta D]
 *   bench relax N        [--theta D]
 *   common: [--p P] [--steps S] [--L0 L] [-v]
 * Each prints one JSON line of results on stdout and one human line on stderr.
 *
 * The scene. A capped tube of ~N vertices (tp_mesh_opts nvert = N, R0 = 1,
 * L0 = 12) with the paper's material in internal units (R0 = Y = 1):
 *   alpha = 0.00245,  kb = (2/sqrt 3) alpha^2,  ks = sqrt(3)/2,
 *   ktau = 14 ks l0^2 (l0 the mean rest edge),  kcm = 0.5 ks,
 * rim hinges free, the roll gauge term on, hands on at theta = 0 while the
 * pressure is ramped to p = p R0 / Y = 0.025 in `steps` Newton solves
 * (tight tolerance 1e-10). "Slightly bent" means the Newton equilibrium at
 * lid target angle theta (default 1 degree) from there.
 *
 * What is measured.
 *  - newton-vs-cg: for theta = dtheta, 2 dtheta, ..., theta-max, Newton
 *    from the previous Newton equilibrium, and CG from the same starting
 *    state, both stopped on the RMS force alone (solve.h's step criterion is
 *    switched off with xtol = 1e300 so that the two stop on the same test),
 *    once per force tolerance. CG's distance from Newton's equilibrium is
 *    reported as well: a CG state "converged" in force can still be far from
 *    the equilibrium along the soft modes (distance ~ force / lambda_min).
 *  - iteration: one Newton iteration = assembly (tp_model_hessian) + LL^T
 *    factorization (tp_hess_factor) + solve + one gradient (the accepted
 *    full step of the line search; the mean number of gradients per
 *    iteration of the bending solve is reported beside it), against the
 *    bare refactorization of the same Hessian. A mirror of the sparse part
 *    A of H on the free coordinates (the blocks, without the low-rank
 *    terms) is handed to CHOLMOD directly, to expose what tp_hess keeps
 *    private: the ordering selected, nnz(L), the flop count, whether
 *    CHOLMOD_AUTO would take the supernodal path (fl/lnz against
 *    Common->supernodal_switch), the fill of the other orderings, the raw
 *    supernodal LL^T time (of A + beta I with the smallest beta that makes
 *    it definite when A is not: tp_hess_factor then falls back to LDL^T),
 *    MUMPS's LDL^T of A as ldlt.c does it (the fallback) with the inertia
 *    of A, UMFPACK's LU of A (the solve-only fallback before it), and with --simplicial
 *    CHOLMOD's simplicial LDL^T (the fallback before ldlt.c). With --state
 *    reference the same at x0, p = 0 (no ramp: a cheap look at the
 *    factorizations of large meshes).
 *  - eigs: tp_eigs_smallest (k = 6, sigma = -1e-7 ks, cold and warm start)
 *    against one factorization of H - sigma I.
 *  - scaling: one child process per size (fork + exec of this program,
 *    `bench scaling-one N`), so that the peak resident set (wait4's
 *    ru_maxrss) is the peak of that size alone; the exponent a of
 *    t ~ N^a is the least-squares slope on log-log. State "reference"
 *    (default): x0 at p = 0, where H is positive definite and the gradient
 *    vanishes (a small fixed pseudo-random right-hand side stands in): the
 *    same pattern and cost per iteration without the pressure ramp, whose
 *    shifted iterations cost minutes at 10^5 vertices. "pressurized": after
 *    the ramp (tolerance 1e-8).
 *  - relax: a relaxation's descent (tube_ops.c) from the pressurized
 *    straight tube with the lids' target jumped to theta at once (a far
 *    descent through negative curvature, as a snap's, though not one):
 *    shifted Newton with step doublings alone, against L-BFGS on the
 *    factored Hessian (lbfgs.c) followed by Newton, both to rms force 1e-9
 *    and step 1e-10, from the same start; wall time, the factorizations'
 *    share, gradients, and where they end (energy and rms distance: the
 *    two may find different minima of a landscape this rough).
 *  - threads: the iteration under OpenMP x OpenBLAS thread counts (1,1),
 *    (2,1), (1,2), (2,2), repetitions interleaved across the settings so
 *    that a drifting background load affects all of them alike.
 *
 * Statistics. Every time is the median of its repetitions (robust to the
 * outliers of a shared machine); ratios are formed from medians measured in
 * the same process seconds apart, so a steady background load largely
 * cancels in them, a load that changes between the two does not.
 *
 * Failure modes. A library error (memory, bad input, numerics) ends the
 * subcommand with {"bench": ..., "error": message} and exit status 1; a
 * solver that stops without converging is a result (its reason is
 * reported), not an error. A non-finite number never reaches the output
 * silently: jnum() writes it as null and adds a warning to the line.
 */
#include <cholmod.h>
#include <cjson/cJSON.h>
#include <umfpack.h>
#include <dmumps_c.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/time.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "core/core.h"
#include "linalg/linalg.h"
#include "mesh/mesh.h"
#include "model/model.h"
#include "solve/solve.h"

/* OpenBLAS's own thread controls (not in any header the build includes). */
int openblas_get_num_threads(void);
void openblas_set_num_threads(int n);
int openblas_get_parallel(void);
char *openblas_get_config(void);

#define MAXREP 64
#define MAXLIST 32
static const double DEG = M_PI / 180.0;

/* ---- options -------------------------------------------------------------- */

typedef struct opts {
    long N;
    double L0, p;
    double sigma_ks;        /* eigs: the shift-invert sigma in units of ks (default -1e-7) */
    int k;                  /* eigs: eigenpairs wanted (default 6, a point's nev; 1 to 16) */
    int ncv;                /* eigs: ARPACK's Lanczos basis size (0: eigs.c's default) */
    double eig_tol;         /* eigs: ARPACK's relative tolerance (default 1e-10, analysis.eig_tol's) */
    int steps, reps;
    double theta_deg, dtheta_deg, theta_max_deg;
    double ftol[MAXLIST];
    int nftol;
    long cg_maxiter;
    long sizes[MAXLIST];
    int nsizes;
    long max_n;
    int simplicial;      /* iteration: time CHOLMOD's simplicial LDL^T too (minutes at 1e5) */
    int given_only;      /* bordered: the LL^T's order alone (its peak RSS is then its own) */
    int reference_state; /* time at x0, p = 0, instead of the pressurized equilibrium;
                            -1: the subcommand's default (scaling: yes, iteration: no) */
    int verbose;
} opts;

static int parse_list_d(const char *s, double *v, int max)
{
    int n = 0;
    char *end;
    while (*s && n < max) {
        v[n++] = strtod(s, &end);
        if (end == s) return -1;
        s = *end == ',' ? end + 1 : end;
    }
    return *s ? -1 : n;
}

static int parse_list_l(const char *s, long *v, int max)
{
    double d[MAXLIST];
    int n = parse_list_d(s, d, max < MAXLIST ? max : MAXLIST);
    for (int i = 0; i < n; i++) v[i] = (long)d[i];
    return n;
}

/* ---- JSON output ------------------------------------------------------------ */

static cJSON *g_warn; /* the warnings array of the line being built */

/* Adds a number; a non-finite one becomes null plus a warning naming it. */
static void jnum(cJSON *o, const char *name, double v)
{
    if (isfinite(v)) {
        cJSON_AddNumberToObject(o, name, v);
        return;
    }
    cJSON_AddNullToObject(o, name);
    if (g_warn) {
        char msg[160];
        snprintf(msg, sizeof msg, "%s is not finite (%g)", name, v);
        cJSON_AddItemToArray(g_warn, cJSON_CreateString(msg));
    }
}

/* The 1-minute load average: other processes share the machine, and the
 * line says how busy it was when the measurement started and ended. */
static double loadavg(void)
{
    double l = NAN;
    FILE *f = fopen("/proc/loadavg", "r");
    if (f) {
        if (fscanf(f, "%lf", &l) != 1) l = NAN;
        fclose(f);
    }
    return l;
}

static cJSON *line_new(const char *bench)
{
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "bench", bench);
    g_warn = cJSON_AddArrayToObject(o, "warnings");
    cJSON *e = cJSON_AddObjectToObject(o, "env");
    cJSON_AddNumberToObject(e, "omp_threads", omp_get_max_threads());
    cJSON_AddNumberToObject(e, "openblas_threads", openblas_get_num_threads());
    const char *wp = getenv("OMP_WAIT_POLICY");
    cJSON_AddStringToObject(e, "OMP_WAIT_POLICY", wp ? wp : "");
    jnum(e, "loadavg_start", loadavg());
    return o;
}

static void line_print(cJSON *o)
{
    cJSON *e = cJSON_GetObjectItem(o, "env");
    if (e) jnum(e, "loadavg_end", loadavg());
    char *s = cJSON_PrintUnformatted(o);
    if (s) {
        printf("%s\n", s);
        fflush(stdout);
    }
    free(s);
    cJSON_Delete(o);
    g_warn = NULL;
}

static int line_error(cJSON *o, int rc)
{
    cJSON_AddStringToObject(o, "error", tp_error_msg()[0] ? tp_error_msg() : "unknown error");
    cJSON_AddNumberToObject(o, "error_code", rc ? rc : TP_ERR_INTERNAL);
    fprintf(stderr, "bench: error: %s\n", tp_error_msg());
    line_print(o);
    return 1;
}

/* ---- statistics ----------------------------------------------------------- */

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(const double *v, int n)
{
    double w[MAXREP];
    if (n <= 0) return NAN;
    if (n > MAXREP) n = MAXREP;
    memcpy(w, v, sizeof(double) * n);
    qsort(w, n, sizeof(double), cmp_d);
    return n % 2 ? w[n / 2] : 0.5 * (w[n / 2 - 1] + w[n / 2]);
}

/* Least-squares slope of log y against log x. */
static double loglog_slope(const double *x, const double *y, int n)
{
    double mx = 0, my = 0, sxx = 0, sxy = 0;
    for (int i = 0; i < n; i++) { mx += log(x[i]); my += log(y[i]); }
    mx /= n;
    my /= n;
    for (int i = 0; i < n; i++) {
        double dx = log(x[i]) - mx;
        sxx += dx * dx;
        sxy += dx * (log(y[i]) - my);
    }
    return sxx > 0 ? sxy / sxx : NAN;
}

static long maxrss_kb(void)
{
    struct rusage ru;
    return getrusage(RUSAGE_SELF, &ru) == 0 ? ru.ru_maxrss : -1;
}

/* ---- the scene ------------------------------------------------------------ */

typedef struct scene {
    tp_mesh *m;
    tp_model *M;
    tp_hess *H;
    double *x;      /* current state, 3 nv */
    int fv;
    double ks;
    double t_mesh, t_model, t_hess;
    tp_solve_stats ramp; /* summed over the pressure steps */
    double t_ramp;
    long ramp_ldlt;      /* LL^T failures redone as LDL^T during the ramp */
    tp_solve_stats bend; /* the bending solve of scene_bent */
    double t_bend;
    long bend_ldlt;
} scene;

/* The same fixed vertex as the run module: the middle hoop's vertex nearest
 * the top line, away from the compressed side. */
static int fixed_vertex(const tp_mesh *m)
{
    int best = 0;
    double bd = INFINITY;
    for (int v = 0; v < m->nv; v++) {
        if (m->ring[v] != m->nring / 2) continue;
        double d = fabs(m->phi0[v] - M_PI / 2);
        if (d < bd) { bd = d; best = v; }
    }
    return best;
}

static int err_or(int fallback) { return tp_error_code() ? tp_error_code() : fallback; }

static void scene_free(scene *s)
{
    free(s->x);
    s->x = NULL;
    tp_hess_free(&s->H);
    tp_model_free(&s->M);
    tp_mesh_free(&s->m);
}

static int scene_create(scene *s, const opts *o)
{
    memset(s, 0, sizeof *s);
    tp_mesh_opts mo = { .R0 = 1.0, .L0 = o->L0, .edge = 0, .nvert = o->N, .align = TP_ALIGN_CIRCUMFERENTIAL };
    double t0 = tp_wtime();
    if (!(s->m = tp_mesh_create(&mo))) return err_or(TP_ERR_INTERNAL);
    s->t_mesh = tp_wtime() - t0;
    const double alpha = 0.00245;
    s->ks = sqrt(3.0) / 2.0;
    tp_model_params par = {
        .ks = s->ks, .kb = 2.0 / sqrt(3.0) * alpha * alpha, .p = 0,
        .ktau = 14.0 * s->ks * s->m->edge_mean * s->m->edge_mean, .kcm = 0.5 * s->ks, .theta = 0,
        .lid_factor = 1.0, .rim_stiff = 0, .gauge_rotation = 1,
        .terms = TP_TERM_BIT(TP_TERM_STRETCH) | TP_TERM_BIT(TP_TERM_BEND) | TP_TERM_BIT(TP_TERM_PRESSURE)
                 | TP_TERM_BIT(TP_TERM_HANDS) | TP_TERM_BIT(TP_TERM_CM),
    };
    t0 = tp_wtime();
    if (!(s->M = tp_model_create(s->m, &par))) return err_or(TP_ERR_INTERNAL);
    s->t_model = tp_wtime() - t0;
    s->fv = fixed_vertex(s->m);
    t0 = tp_wtime();
    if (!(s->H = tp_hess_create(s->m, s->fv, 4))) return err_or(TP_ERR_INTERNAL);
    s->t_hess = tp_wtime() - t0;
    if (!(s->x = tp_malloc(sizeof(double) * 3 * s->m->nv))) return TP_ERR_NOMEM;
    memcpy(s->x, s->m->x0, sizeof(double) * 3 * s->m->nv);
    return TP_OK;
}

static tp_solve_opts newton_opts(double ftol)
{
    tp_solve_opts so = { .ftol = ftol, .xtol = 1e300, .maxiter = 50, .indefinite = TP_INDEF_SHIFT, .quiet = 1 };
    return so;
}

/* Newton at the current load; not converging is an error here (these are
 * the set-up solves, not the measured ones). */
static int scene_newton(scene *s, double ftol, tp_solve_stats *st, const char *what)
{
    tp_solve_opts so = newton_opts(ftol);
    int rc = tp_newton(s->M, s->H, s->x, &so, st);
    if (rc) return rc;
    if (st->reason != TP_CONVERGED) {
        tp_error_set(TP_ERR_NUMERIC, "%s: Newton stopped (%s) after %d iterations at rms force %.3e", what,
                     tp_reason_name(st->reason), st->iter, st->frms);
        return TP_ERR_NUMERIC;
    }
    return TP_OK;
}

static int scene_pressurize(scene *s, const opts *o, double ftol)
{
    tp_model_params *par = tp_model_params_of(s->M);
    double t0 = tp_wtime();
    long l0 = tp_counter_get("hess.ldlt_fallback");
    memset(&s->ramp, 0, sizeof s->ramp);
    for (int k = 1; k <= o->steps; k++) {
        par->p = o->p * k / o->steps;
        tp_solve_stats st;
        int rc = scene_newton(s, ftol, &st, "pressure ramp");
        if (rc) return rc;
        s->ramp.iter += st.iter;
        s->ramp.nfactor += st.nfactor;
        s->ramp.ngrad += st.ngrad;
        s->ramp.nshift += st.nshift;
        s->ramp.frms = st.frms;
    }
    s->t_ramp = tp_wtime() - t0;
    s->ramp_ldlt = tp_counter_get("hess.ldlt_fallback") - l0;
    return TP_OK;
}

/* Pressurized, then bent to theta (degrees) by Newton. */
static int scene_bent(scene *s, const opts *o, double theta_deg)
{
    int rc = scene_pressurize(s, o, 1e-10);
    if (rc) return rc;
    tp_model_params_of(s->M)->theta = theta_deg * DEG;
    long l0 = tp_counter_get("hess.ldlt_fallback");
    double t0 = tp_wtime();
    rc = scene_newton(s, 1e-10, &s->bend, "bending");
    s->t_bend = tp_wtime() - t0;
    s->bend_ldlt = tp_counter_get("hess.ldlt_fallback") - l0;
    return rc;
}

static void mesh_json(cJSON *o, const scene *s)
{
    cJSON_AddNumberToObject(o, "nv", s->m->nv);
    cJSON_AddNumberToObject(o, "nt", s->m->nt);
    cJSON_AddNumberToObject(o, "n_free", tp_hess_n(s->H));
    jnum(o, "edge_mean", s->m->edge_mean);
}

/* The set-up solves, and the factorization counters of the whole process:
 * an LL^T that fails with low-rank terms present is redone as LDL^T
 * (hess.ldlt_fallback), which the shifted Newton of the ramp pays for. */
static void ramp_json(cJSON *o, const scene *s)
{
    cJSON *r = cJSON_AddObjectToObject(o, "ramp");
    jnum(r, "wall_s", s->t_ramp);
    cJSON_AddNumberToObject(r, "newton_iter", s->ramp.iter);
    cJSON_AddNumberToObject(r, "factorizations", s->ramp.nfactor);
    cJSON_AddNumberToObject(r, "shifted_iter", s->ramp.nshift);
    cJSON_AddNumberToObject(r, "gradients", (double)s->ramp.ngrad);
    cJSON_AddNumberToObject(r, "ldlt_fallbacks", (double)s->ramp_ldlt);
    if (s->bend.iter > 0) {
        cJSON *b = cJSON_AddObjectToObject(o, "bend");
        jnum(b, "wall_s", s->t_bend);
        cJSON_AddNumberToObject(b, "newton_iter", s->bend.iter);
        cJSON_AddNumberToObject(b, "factorizations", s->bend.nfactor);
        cJSON_AddNumberToObject(b, "shifted_iter", s->bend.nshift);
        cJSON_AddNumberToObject(b, "gradients", (double)s->bend.ngrad);
        jnum(b, "grads_per_iter", (double)(s->bend.ngrad - 1) / s->bend.iter);
        cJSON_AddNumberToObject(b, "ldlt_fallbacks", (double)s->bend_ldlt);
    }
    cJSON *c = cJSON_AddObjectToObject(o, "process_counters");
    static const char *names[] = { "hess.factor", "hess.ldlt_fallback", "hess.solve", "hess.smw_deflate",
                                   "hess.refine", "newton.iter", "newton.shifted" };
    for (size_t k = 0; k < sizeof names / sizeof names[0]; k++)
        cJSON_AddNumberToObject(c, names[k], (double)tp_counter_get(names[k]));
    static const char *timers[] = { "linalg.factor", "linalg.solve", "newton.assemble", "newton.solve",
                                    "newton.linesearch", "newton" };
    for (size_t k = 0; k < sizeof timers / sizeof timers[0]; k++) jnum(c, timers[k], tp_timer_get(timers[k]));
}

/* ---- one Newton iteration -------------------------------------------------- */

typedef struct iter_times {
    double assemble, factor, solve, grad, total; /* medians, seconds */
    int posdef;                                  /* every LL^T succeeded */
    long smw_deflate, refine, ldlt;              /* counter increments over the repetitions */
} iter_times;

/* One repetition of the iteration's parts at s->x; g is the gradient there
 * (in a real iteration it is the line search's of the iteration before). */
static int iteration_once(scene *s, const double *g, double *dx, double *xt, double *gt, double t[4], int *posdef)
{
    const int n = 3 * s->m->nv;
    double t0 = tp_wtime();
    int rc = tp_model_hessian(s->M, s->x, s->H);
    double t1 = tp_wtime();
    tp_factor_info fi;
    if (!rc) rc = tp_hess_factor(s->H, 0.0, TP_FACTOR_LLT, &fi);
    double t2 = tp_wtime();
    if (rc) return rc;
    *posdef = fi.posdef;
    if (!fi.posdef) return TP_OK; /* a shifted iteration: not what is timed */
    for (int i = 0; i < n; i++) dx[i] = -g[i];
    for (int c = 0; c < 3; c++) dx[3 * s->fv + c] = 0;
    if ((rc = tp_hess_solve(s->H, dx, dx)) != TP_OK) return rc;
    double t3 = tp_wtime();
    for (int i = 0; i < n; i++) xt[i] = s->x[i] + dx[i];
    double E = tp_model_gradient(s->M, xt, gt, NULL);
    double t4 = tp_wtime();
    if (!isfinite(E)) {
        tp_error_set(TP_ERR_NUMERIC, "bench: energy after the Newton step is %g", E);
        return TP_ERR_NUMERIC;
    }
    t[0] = t1 - t0;
    t[1] = t2 - t1;
    t[2] = t3 - t2;
    t[3] = t4 - t3;
    return TP_OK;
}

typedef struct work { double *g, *dx, *xt, *gt; } work;

static int work_alloc(work *w, int n)
{
    w->g = tp_malloc(sizeof(double) * n);
    w->dx = tp_malloc(sizeof(double) * n);
    w->xt = tp_malloc(sizeof(double) * n);
    w->gt = tp_malloc(sizeof(double) * n);
    return w->g && w->dx && w->xt && w->gt ? TP_OK : TP_ERR_NOMEM;
}

static void work_free(work *w)
{
    free(w->g); free(w->dx); free(w->xt); free(w->gt);
    memset(w, 0, sizeof *w);
}

/* A fixed pseudo-random vector, entries uniform in [-scale/2, scale/2). */
static void rand_vec(double *v, int n, double scale)
{
    uint64_t z = 0x9E3779B97F4A7C15ull;
    for (int i = 0; i < n; i++) {
        z ^= z << 13; z ^= z >> 7; z ^= z << 17;
        v[i] = scale * ((double)(z >> 11) * 0x1.0p-53 - 0.5);
    }
}

/* At an equilibrium the right-hand side is the gradient there; at the
 * unloaded reference state (gradient zero) a small pseudo-random one, so
 * that the solve does real work and the step stays tiny (the cost of a
 * gradient does not depend on the values). */
static void iteration_rhs(scene *s, double *g)
{
    const int n = 3 * s->m->nv;
    (void)tp_model_gradient(s->M, s->x, g, NULL);
    double gn = 0;
    for (int i = 0; i < n; i++) gn += g[i] * g[i];
    if (gn == 0) rand_vec(g, n, 1e-9);
}

static int time_iteration(scene *s, work *w, int reps, iter_times *it)
{
    double ta[MAXREP], tf[MAXREP], ts[MAXREP], tg[MAXREP], tt[MAXREP];
    iteration_rhs(s, w->g);
    long d0 = tp_counter_get("hess.smw_deflate"), r0 = tp_counter_get("hess.refine");
    long l0 = tp_counter_get("hess.ldlt_fallback");
    it->posdef = 1;
    for (int r = 0; r < reps; r++) {
        double t[4] = { 0 };
        int pd = 0;
        int rc = iteration_once(s, w->g, w->dx, w->xt, w->gt, t, &pd);
        if (rc) return rc;
        if (!pd) { it->posdef = 0; t[0] = t[1] = t[2] = t[3] = NAN; }
        ta[r] = t[0]; tf[r] = t[1]; ts[r] = t[2]; tg[r] = t[3];
        tt[r] = t[0] + t[1] + t[2] + t[3];
    }
    it->assemble = median(ta, reps);
    it->factor = median(tf, reps);
    it->solve = median(ts, reps);
    it->grad = median(tg, reps);
    it->total = median(tt, reps);
    it->smw_deflate = tp_counter_get("hess.smw_deflate") - d0;
    it->refine = tp_counter_get("hess.refine") - r0;
    it->ldlt = tp_counter_get("hess.ldlt_fallback") - l0;
    return TP_OK;
}

static void iter_json(cJSON *o, const iter_times *it)
{
    jnum(o, "assemble_s", it->assemble);
    jnum(o, "factor_s", it->factor);
    jnum(o, "solve_s", it->solve);
    jnum(o, "linesearch_grad_s", it->grad);
    jnum(o, "iteration_s", it->total);
    cJSON_AddBoolToObject(o, "posdef", it->posdef);
    cJSON_AddNumberToObject(o, "timed_smw_deflations", (double)it->smw_deflate);
    cJSON_AddNumberToObject(o, "timed_refinements", (double)it->refine);
    cJSON_AddNumberToObject(o, "timed_ldlt_fallbacks", (double)it->ldlt);
}

/* ---- newton-vs-cg --------------------------------------------------------- */

typedef struct sweep {
    double wall;
    long ngrad, nfactor, iter, ldlt;
    double frms_max, dist_max;
    int nconv, nmaxiter, nother;
} sweep;

static void sweep_add(sweep *w, const tp_solve_stats *st, double wall)
{
    w->wall += wall;
    w->ngrad += st->ngrad;
    w->nfactor += st->nfactor;
    w->iter += st->iter;
    w->frms_max = fmax(w->frms_max, st->frms);
    if (st->reason == TP_CONVERGED) w->nconv++;
    else if (st->reason == TP_MAXITER) w->nmaxiter++;
    else w->nother++;
}

static cJSON *sweep_json(const sweep *w, int npts)
{
    cJSON *o = cJSON_CreateObject();
    jnum(o, "wall_s", w->wall);
    cJSON_AddNumberToObject(o, "gradients", (double)w->ngrad);
    cJSON_AddNumberToObject(o, "factorizations", (double)w->nfactor);
    cJSON_AddNumberToObject(o, "iterations", (double)w->iter);
    cJSON_AddNumberToObject(o, "ldlt_fallbacks", (double)w->ldlt);
    jnum(o, "frms_max", w->frms_max);
    cJSON_AddNumberToObject(o, "converged", w->nconv);
    cJSON_AddNumberToObject(o, "maxiter", w->nmaxiter);
    cJSON_AddNumberToObject(o, "other", w->nother);
    cJSON_AddNumberToObject(o, "points", npts);
    return o;
}

static double rms_dist(const double *a, const double *b, int nv)
{
    double s = 0;
    for (int i = 0; i < 3 * nv; i++) s += (a[i] - b[i]) * (a[i] - b[i]);
    return sqrt(s / nv);
}

static int cmd_newton_vs_cg(const opts *o)
{
    cJSON *out = line_new("newton-vs-cg");
    scene s;
    int rc = scene_create(&s, o);
    if (!rc) rc = scene_pressurize(&s, o, 1e-10);
    if (rc) { scene_free(&s); return line_error(out, rc); }
    mesh_json(out, &s);
    ramp_json(out, &s);
    cJSON_AddNumberToObject(out, "cg_maxiter", (double)o->cg_maxiter);
    const int nv = s.m->nv, n = 3 * nv;
    double *x_start = tp_malloc(sizeof(double) * n), *x_cg = tp_malloc(sizeof(double) * n);
    double *x_p = tp_malloc(sizeof(double) * n);
    if (!x_start || !x_cg || !x_p) { free(x_start); free(x_cg); free(x_p); scene_free(&s); return line_error(out, TP_ERR_NOMEM); }
    memcpy(x_p, s.x, sizeof(double) * n);
    tp_model_params *par = tp_model_params_of(s.M);
    const int npts = (int)floor(o->theta_max_deg / o->dtheta_deg + 1e-9);
    cJSON *runs = cJSON_AddArrayToObject(out, "runs");
    char human[1024] = "";
    for (int f = 0; f < o->nftol && !rc; f++) {
        const double ftol = o->ftol[f];
        sweep wn = { 0 }, wc = { 0 };
        cJSON *run = cJSON_CreateObject(), *pts = cJSON_CreateArray();
        memcpy(s.x, x_p, sizeof(double) * n);
        for (int k = 1; k <= npts && !rc; k++) {
            par->theta = k * o->dtheta_deg * DEG;
            memcpy(x_start, s.x, sizeof(double) * n);
            tp_solve_opts so = newton_opts(ftol);
            tp_solve_stats sn, sc;
            long l0 = tp_counter_get("hess.ldlt_fallback");
            double t0 = tp_wtime();
            if ((rc = tp_newton(s.M, s.H, s.x, &so, &sn)) != TP_OK) break;
            double tn = tp_wtime() - t0;
            sweep_add(&wn, &sn, tn);
            wn.ldlt += tp_counter_get("hess.ldlt_fallback") - l0;
            memcpy(x_cg, x_start, sizeof(double) * n);
            tp_solve_opts sco = so;
            sco.maxiter = (int)o->cg_maxiter;
            t0 = tp_wtime();
            if ((rc = tp_nlcg(s.M, s.fv, x_cg, &sco, &sc)) != TP_OK) break;
            double tc = tp_wtime() - t0;
            sweep_add(&wc, &sc, tc);
            double dist = rms_dist(x_cg, s.x, nv), dist0 = rms_dist(x_start, s.x, nv);
            wc.dist_max = fmax(wc.dist_max, dist);
            cJSON *pt = cJSON_CreateObject();
            jnum(pt, "theta_deg", k * o->dtheta_deg);
            jnum(pt, "newton_s", tn);
            cJSON_AddNumberToObject(pt, "newton_iter", sn.iter);
            jnum(pt, "newton_frms", sn.frms);
            cJSON_AddStringToObject(pt, "newton_reason", tp_reason_name(sn.reason));
            jnum(pt, "cg_s", tc);
            cJSON_AddNumberToObject(pt, "cg_iter", sc.iter);
            cJSON_AddNumberToObject(pt, "cg_grad", (double)sc.ngrad);
            jnum(pt, "cg_frms", sc.frms);
            cJSON_AddStringToObject(pt, "cg_reason", tp_reason_name(sc.reason));
            jnum(pt, "start_dist_rms", dist0);
            jnum(pt, "cg_dist_rms", dist);
            jnum(pt, "energy_newton_minus_cg", sn.energy - sc.energy);
            cJSON_AddItemToArray(pts, pt);
            if (o->verbose)
                fprintf(stderr, "  ftol %.0e theta %.2f: newton %.3f s (%d it, %.2e)  cg %.3f s (%d it, %.2e, %s)  dist %.2e\n",
                        ftol, k * o->dtheta_deg, tn, sn.iter, sn.frms, tc, sc.iter, sc.frms,
                        tp_reason_name(sc.reason), dist);
        }
        if (rc) { cJSON_Delete(run); cJSON_Delete(pts); break; }
        jnum(run, "ftol", ftol);
        cJSON_AddItemToObject(run, "newton", sweep_json(&wn, npts));
        cJSON *cj = sweep_json(&wc, npts);
        jnum(cj, "dist_to_newton_rms_max", wc.dist_max);
        cJSON_AddItemToObject(run, "cg", cj);
        jnum(run, "wall_ratio_cg_over_newton", wc.wall / wn.wall);
        cJSON_AddBoolToObject(run, "cg_reached_ftol_everywhere", wc.nconv == npts);
        cJSON_AddItemToObject(run, "points", pts);
        cJSON_AddItemToArray(runs, run);
        size_t l = strlen(human);
        snprintf(human + l, sizeof human - l, "%sftol %.0e: Newton %.2f s (%d/%d conv), CG %.2f s (%d/%d conv, %d at cap), "
                 "CG/Newton %.1f", f ? "; " : "", ftol, wn.wall, wn.nconv, npts, wc.wall, wc.nconv, npts,
                 wc.nmaxiter, wc.wall / wn.wall);
    }
    free(x_start); free(x_cg); free(x_p);
    scene_free(&s);
    if (rc) return line_error(out, rc);
    fprintf(stderr, "newton-vs-cg N=%ld: %s\n", o->N, human);
    line_print(out);
    return 0;
}

/* ---- the CHOLMOD mirror ----------------------------------------------------- */

static int cmp_l(const void *a, const void *b)
{
    long x = *(const long *)a, y = *(const long *)b;
    return (x > y) - (x < y);
}

/* The sparse part A of H on the free coordinates as a CHOLMOD upper CSC,
 * rebuilt from the mesh pattern (diagonal, edges, hinge-opposite pairs) and
 * the block values; the same matrix tp_hess factors (shift 0). */
static cholmod_sparse *mirror_A(scene *s, cholmod_common *cc)
{
    const tp_mesh *m = s->m;
    const long nv = m->nv, np = nv + m->ne + m->nh;
    long *key = tp_malloc(sizeof(long) * np);
    if (!key) return NULL;
    long k = 0;
    for (long v = 0; v < nv; v++) key[k++] = v * nv + v;
    for (int e = 0; e < m->ne; e++) {
        long a = m->edge[2 * e], b = m->edge[2 * e + 1];
        key[k++] = a < b ? a * nv + b : b * nv + a;
    }
    for (int h = 0; h < m->nh; h++) {
        long a = m->hinge[4 * h + 2], b = m->hinge[4 * h + 3];
        key[k++] = a < b ? a * nv + b : b * nv + a;
    }
    qsort(key, np, sizeof(long), cmp_l);
    long nu = 0;
    for (long i = 0; i < np; i++)
        if (i == 0 || key[i] != key[i - 1]) key[nu++] = key[i];
    const int n = tp_hess_n(s->H), fv = s->fv;
    const double *blk = tp_hess_blocks(s->H);
    cholmod_triplet *T = cholmod_l_allocate_triplet(n, n, 9 * nu, 1, CHOLMOD_REAL, cc);
    if (!T) { free(key); tp_error_set(TP_ERR_NOMEM, "bench: cholmod triplet of %ld entries", 9 * nu); return NULL; }
    SuiteSparse_long *Ti = T->i, *Tj = T->j;
    double *Tx = T->x;
    long nz = 0;
    for (long q = 0; q < nu; q++) {
        int i = (int)(key[q] / nv), j = (int)(key[q] % nv);
        if (i == fv || j == fv) continue;
        int b = tp_hess_block_index(s->H, i, j);
        if (b < 0) {
            tp_error_set(TP_ERR_INTERNAL, "bench: block (%d, %d) missing from the Hessian pattern", i, j);
            cholmod_l_free_triplet(&T, cc);
            free(key);
            return NULL;
        }
        int ii = i - (i > fv), jj = j - (j > fv);
        for (int a = 0; a < 3; a++)
            for (int c = 0; c < 3; c++) {
                if (i == j && a > c) continue;
                Ti[nz] = 3 * ii + a;
                Tj[nz] = 3 * jj + c;
                Tx[nz] = blk[9 * b + 3 * a + c];
                nz++;
            }
    }
    T->nnz = nz;
    free(key);
    cholmod_sparse *A = cholmod_l_triplet_to_sparse(T, nz, cc);
    cholmod_l_free_triplet(&T, cc);
    if (!A) tp_error_set(TP_ERR_NOMEM, "bench: cholmod_triplet_to_sparse failed (status %d)", cc->status);
    return A;
}

static const char *ordering_name(int o)
{
    switch (o) {
    case CHOLMOD_NATURAL: return "natural";
    case CHOLMOD_GIVEN: return "given";
    case CHOLMOD_AMD: return "amd";
    case CHOLMOD_METIS: return "metis";
    case CHOLMOD_NESDIS: return "nesdis";
    case CHOLMOD_COLAMD: return "colamd";
    case CHOLMOD_POSTORDERED: return "postordered";
    default: return "?";
    }
}

/* UMFPACK's LU of the same A (both triangles), as the solve-only fallback
 * before ldlt.c factored it (bench item 13): the symmetric strategy,
 * CHOLMOD's fill-reducing permutation `perm` as the column order, no
 * iterative refinement. The comparison MUMPS's LDL^T replaced it on. */
static int umfpack_probe(const cholmod_sparse *A, SuiteSparse_long *perm, int reps, cJSON *o, cholmod_common *cc)
{
    cholmod_sparse *F = cholmod_l_copy((cholmod_sparse *)A, 0, 1, cc);
    if (!F) return err_or(TP_ERR_NOMEM);
    cholmod_l_sort(F, cc); /* UMFPACK wants sorted row indices */
    const SuiteSparse_long n = (SuiteSparse_long)F->nrow;
    double control[UMFPACK_CONTROL], info[UMFPACK_INFO];
    umfpack_dl_defaults(control);
    control[UMFPACK_STRATEGY] = UMFPACK_STRATEGY_SYMMETRIC;
    control[UMFPACK_IRSTEP] = 0;
    if (perm) control[UMFPACK_ORDERING] = UMFPACK_ORDERING_GIVEN;
    void *sym = NULL, *num = NULL;
    double t0 = tp_wtime();
    SuiteSparse_long st = umfpack_dl_qsymbolic(n, n, F->p, F->i, F->x, perm, &sym, control, info);
    const double t_sym = tp_wtime() - t0;
    double t[MAXREP];
    int nr = reps < 3 ? reps : 3;
    for (int r = 0; r < nr && st >= UMFPACK_OK; r++) {
        if (num) umfpack_dl_free_numeric(&num);
        t0 = tp_wtime();
        st = umfpack_dl_numeric(F->p, F->i, F->x, sym, &num, control, info);
        t[r] = tp_wtime() - t0;
    }
    int rc = TP_OK;
    if (st < UMFPACK_OK) {
        rc = TP_ERR_INTERNAL;
        tp_error_set(rc, "bench: umfpack failed (status %ld)", (long)st);
    } else {
        cJSON *lj = cJSON_AddObjectToObject(o, "umfpack_lu");
        cJSON_AddBoolToObject(lj, "ordering_given", perm != NULL);
        jnum(lj, "symbolic_s", t_sym);
        jnum(lj, "factorize_s", median(t, nr));
        jnum(lj, "nnz_LU", info[UMFPACK_LNZ] + info[UMFPACK_UNZ]);
        jnum(lj, "gflops", info[UMFPACK_FLOPS] / median(t, nr) * 1e-9);
        jnum(lj, "numeric_MB", info[UMFPACK_NUMERIC_SIZE] * info[UMFPACK_SIZE_OF_UNIT] / 1048576.0);
        jnum(lj, "peak_MB", info[UMFPACK_PEAK_MEMORY] * info[UMFPACK_SIZE_OF_UNIT] / 1048576.0);
        cJSON_AddBoolToObject(lj, "singular", st == UMFPACK_WARNING_singular_matrix);
    }
    if (num) umfpack_dl_free_numeric(&num);
    if (sym) umfpack_dl_free_symbolic(&sym);
    cholmod_l_free_sparse(&F, cc);
    return rc;
}

/* MUMPS's LDL^T of the same A (symmetric indefinite, SYM = 2), in the way
 * ldlt.c factors: CHOLMOD's fill-reducing permutation `perm` given as the
 * pivot order, null-pivot detection on; the inertia (negative pivots) and
 * the factor's size and flops as MUMPS reports them. */
static int mumps_probe(const cholmod_sparse *A, const SuiteSparse_long *perm, int reps, cJSON *o)
{
    const int n = (int)A->nrow;
    const SuiteSparse_long *Ap = A->p, *Ai = A->i;
    const long nnz = (long)Ap[n];
    int *irn = malloc(sizeof(int) * nnz), *jcn = malloc(sizeof(int) * nnz);
    int *pin = perm ? malloc(sizeof(int) * n) : NULL;
    if (!irn || !jcn || (perm && !pin)) {
        free(irn); free(jcn); free(pin);
        return err_or(TP_ERR_NOMEM);
    }
    for (int c = 0; c < n; c++)
        for (SuiteSparse_long p = Ap[c]; p < Ap[c + 1]; p++) { irn[p] = (int)Ai[p] + 1; jcn[p] = c + 1; }
    if (perm)
        for (int k = 0; k < n; k++) pin[perm[k]] = k + 1;
    DMUMPS_STRUC_C id;
    memset(&id, 0, sizeof id);
    id.par = 1;
    id.sym = 2;
    id.comm_fortran = -987654;
    id.job = -1;
    dmumps_c(&id);
    int rc = TP_OK;
    if (id.info[0] < 0) rc = TP_ERR_INTERNAL;
    id.icntl[0] = id.icntl[1] = id.icntl[2] = -1;
    id.icntl[3] = 0;
    if (pin) { id.icntl[6] = 1; id.perm_in = pin; }
    id.icntl[23] = 1;
    id.n = n;
    id.nnz = nnz;
    id.irn = irn;
    id.jcn = jcn;
    id.a = A->x;
    double t0 = tp_wtime(), t_an = 0, t[MAXREP];
    int nr = reps < 3 ? reps : 3;
    if (!rc) { id.job = 1; dmumps_c(&id); t_an = tp_wtime() - t0; }
    for (int r = 0; r < nr && !rc && id.info[0] >= 0; r++) {
        t0 = tp_wtime();
        id.job = 2;
        dmumps_c(&id);
        t[r] = tp_wtime() - t0;
    }
    if (!rc && id.info[0] < 0) rc = TP_ERR_INTERNAL;
    if (rc) {
        tp_error_set(rc, "bench: MUMPS failed (INFO(1) = %d, INFO(2) = %d)", id.info[0], id.info[1]);
    } else {
        cJSON *mj = cJSON_AddObjectToObject(o, "mumps_ldlt");
        cJSON_AddBoolToObject(mj, "ordering_given", perm != NULL);
        jnum(mj, "analysis_s", t_an);
        jnum(mj, "factorize_s", median(t, nr));
        const int ef = id.infog[28];
        jnum(mj, "nnz_factor", ef < 0 ? -1e6 * ef : (double)ef);
        jnum(mj, "gflops", id.rinfog[2] / median(t, nr) * 1e-9);
        jnum(mj, "peak_MB", (double)id.infog[21]);
        cJSON_AddNumberToObject(mj, "neg", (double)id.infog[11]);
        cJSON_AddNumberToObject(mj, "null_pivots", (double)id.infog[27]);
        cJSON_AddNumberToObject(mj, "delayed_pivots", (double)id.infog[13]); /* INFOG(14): extra pivots */
    }
    id.job = -2;
    dmumps_c(&id);
    free(irn); free(jcn); free(pin);
    return rc;
}

/* Analyses and factors the mirror of A with CHOLMOD directly; fills o with
 * what CHOLMOD decided and how long its numeric factorizations take. */
static int cholmod_probe(scene *s, int reps, int simplicial, cJSON *o, double *t_raw_llt)
{
    cholmod_common cc;
    cholmod_l_start(&cc);
    cc.print = 0;
    cc.error_handler = NULL;
    int rc = TP_OK;
    cholmod_sparse *A = mirror_A(s, &cc);
    if (!A) { cholmod_l_finish(&cc); return err_or(TP_ERR_NOMEM); }
    cJSON_AddNumberToObject(o, "nnz_A_upper", (double)cholmod_l_nnz(A, &cc));
    cJSON_AddStringToObject(o, "version", CHOLMOD_DATE);

    /* What CHOLMOD_AUTO would do with the default orderings. */
    cc.supernodal = CHOLMOD_AUTO;
    double t0 = tp_wtime();
    cholmod_factor *L = cholmod_l_analyze(A, &cc);
    double t_an = tp_wtime() - t0;
    if (!L) { rc = TP_ERR_NOMEM; tp_error_set(rc, "bench: cholmod_analyze failed (status %d)", cc.status); goto done; }
    cJSON_AddStringToObject(o, "ordering_selected", ordering_name(cc.method[cc.selected].ordering));
    cJSON *tried = cJSON_AddArrayToObject(o, "orderings_tried");
    for (int k = 0; k <= CHOLMOD_MAXMETHODS; k++) {
        if (cc.method[k].lnz <= 0 || !isfinite(cc.method[k].lnz)) continue;
        cJSON *mj = cJSON_CreateObject();
        cJSON_AddStringToObject(mj, "ordering", ordering_name(cc.method[k].ordering));
        jnum(mj, "lnz", cc.method[k].lnz);
        jnum(mj, "fl", cc.method[k].fl);
        cJSON_AddItemToArray(tried, mj);
    }
    jnum(o, "lnz", cc.lnz);
    jnum(o, "flops", cc.fl);
    jnum(o, "fl_over_lnz", cc.fl / cc.lnz);
    jnum(o, "supernodal_switch", cc.supernodal_switch);
    cJSON_AddBoolToObject(o, "auto_chooses_supernodal", L->is_super);
    jnum(o, "analyze_s", t_an);
    cholmod_l_free_factor(&L, &cc);
    const int selected = cc.method[cc.selected].ordering;

    /* Each fill-reducing ordering alone: the fill and flops it would give. */
    static const int ords[3] = { CHOLMOD_AMD, CHOLMOD_METIS, CHOLMOD_NESDIS };
    const struct cholmod_method_struct m0 = cc.method[0];
    int best = selected;
    double best_fl = cc.fl;
    cJSON *cmp = cJSON_AddArrayToObject(o, "orderings_compared");
    for (int q = 0; q < 3; q++) {
        cc.nmethods = 1;
        cc.method[0].ordering = ords[q];
        t0 = tp_wtime();
        L = cholmod_l_analyze(A, &cc);
        double ta = tp_wtime() - t0;
        if (!L) continue; /* an ordering CHOLMOD was built without */
        cJSON *mj = cJSON_CreateObject();
        cJSON_AddStringToObject(mj, "ordering", ordering_name(ords[q]));
        jnum(mj, "lnz", cc.lnz);
        jnum(mj, "fl", cc.fl);
        jnum(mj, "analyze_s", ta);
        cJSON_AddItemToArray(cmp, mj);
        if (cc.fl < best_fl) { best_fl = cc.fl; best = ords[q]; }
        cholmod_l_free_factor(&L, &cc);
    }
    cJSON_AddStringToObject(o, "ordering_fewest_flops", ordering_name(best));

    /* The path tp_hess takes for LL^T (default orderings, supernodal, quick
     * return), with --simplicial CHOLMOD's simplicial LDL^T (tp_hess's
     * fallback before ldlt.c: 149 s at 113k), and the supernodal LL^T with
     * the fewest-flops ordering when that is not the one CHOLMOD selects. */
    const char *pname[4] = { "supernodal_llt", "simplicial_ldlt", "supernodal_llt_fewest_flops",
                             "supernodal_llt_cholmod_nrelax" };
    const size_t nrelax_default[3] = { cc.nrelax[0], cc.nrelax[1], cc.nrelax[2] };
    for (int path = 0; path < 4 && !rc; path++) {
        if ((path == 1 && !simplicial) || (path == 2 && best == selected)) continue;
        cc.nmethods = path == 2 ? 1 : 0;
        cc.method[0] = m0;
        if (path == 2) cc.method[0].ordering = best;
        cc.supernodal = path == 1 ? CHOLMOD_SIMPLICIAL : CHOLMOD_SUPERNODAL;
        /* tp_hess's amalgamation (linalg.h), and on path 3 CHOLMOD's own for the comparison */
        const size_t nrelax_tp[3] = { TP_NRELAX_0, TP_NRELAX_1, TP_NRELAX_2 };
        for (int q = 0; q < 3; q++) cc.nrelax[q] = path == 3 ? nrelax_default[q] : nrelax_tp[q];
        cc.final_asis = 1;
        cc.final_ll = 0;
        cc.quick_return_if_not_posdef = 1;
        if (!(L = cholmod_l_analyze(A, &cc))) {
            rc = TP_ERR_NOMEM;
            tp_error_set(rc, "bench: cholmod_analyze failed (status %d)", cc.status);
            break;
        }
        cJSON *pj = cJSON_AddObjectToObject(o, pname[path]);
        cJSON_AddBoolToObject(pj, "is_super", L->is_super);
        jnum(pj, "lnz", cc.lnz);
        jnum(pj, "stored_entries", (double)L->xsize); /* lnz plus the zeros amalgamation adds */
        const double fl = cc.fl;
        /* A + beta I: beta = 0 first; for an LL^T of an indefinite A (the
         * time measured is then that of a factorization stopped at column
         * `minor`) also the smallest beta = 1e-10, 1e-8, ... that makes it
         * definite: the cost of a complete supernodal LL^T. */
        double beta[2] = { 0, 0 };
        for (int attempt = 0; attempt < 8 && !rc; attempt++) {
            double t[MAXREP];
            int nr = path == 0 ? reps : (reps < 3 ? reps : 3), ok = 1;
            for (int r = 0; r < nr; r++) {
                t0 = tp_wtime();
                cholmod_l_factorize_p(A, beta, NULL, 0, L, &cc);
                t[r] = tp_wtime() - t0;
                if (cc.status < CHOLMOD_OK) {
                    rc = TP_ERR_NUMERIC;
                    tp_error_set(rc, "bench: cholmod_factorize failed (status %d)", cc.status);
                    break;
                }
                ok = ok && cc.status == CHOLMOD_OK && L->minor == L->n;
            }
            if (rc) break;
            cJSON *aj = attempt == 0 ? pj : cJSON_AddObjectToObject(pj, "shifted");
            if (attempt > 0) jnum(aj, "beta", beta[0]);
            jnum(aj, "factorize_s", median(t, nr));
            jnum(aj, "gflops", fl / median(t, nr) * 1e-9);
            cJSON_AddBoolToObject(aj, path == 0 ? "posdef" : "factored", ok);
            if (!ok) cJSON_AddNumberToObject(aj, "minor", (double)L->minor);
            if (path == 1 && ok) { /* inertia of A: the signs of D */
                const SuiteSparse_long *Lp = L->p;
                const double *Lx = L->x;
                long neg = 0;
                for (size_t j = 0; j < L->n; j++) neg += Lx[Lp[j]] < 0;
                cJSON_AddNumberToObject(aj, "neg", (double)neg);
            }
            if (path == 0 && (ok || attempt == 0)) *t_raw_llt = median(t, nr);
            if (path != 0 || ok) break;
            beta[0] = beta[0] == 0 ? 1e-10 : 100 * beta[0];
        }
        if (path == 0 && !rc) { /* the LDL^T and the LU beside them, in tp_hess's permutation */
            SuiteSparse_long *perm = L->Perm ? malloc(sizeof *perm * L->n) : NULL;
            if (perm) memcpy(perm, L->Perm, sizeof *perm * L->n);
            rc = mumps_probe(A, perm, reps, o);
            if (!rc) rc = umfpack_probe(A, perm, reps, o, &cc);
            free(perm);
        }
        cholmod_l_free_factor(&L, &cc);
    }
done:
    cholmod_l_free_sparse(&A, &cc);
    cholmod_l_finish(&cc);
    return rc;
}

/* ---- iteration ----------------------------------------------------------- */

static int cmd_iteration(const opts *o)
{
    cJSON *out = line_new("iteration");
    scene s;
    work w = { 0 };
    int rc = scene_create(&s, o);
    if (!rc && !o->reference_state) rc = scene_bent(&s, o, o->theta_deg);
    if (!rc) rc = work_alloc(&w, 3 * s.m->nv);
    iter_times it = { 0 };
    double bare[MAXREP], t_raw = NAN;
    if (!rc) rc = time_iteration(&s, &w, o->reps, &it);
    /* The bare refactorization: the same assembled H, tp_hess_factor alone. */
    for (int r = 0; r < o->reps && !rc; r++) {
        tp_factor_info fi;
        double t0 = tp_wtime();
        rc = tp_hess_factor(s.H, 0.0, TP_FACTOR_LLT, &fi);
        bare[r] = tp_wtime() - t0;
    }
    cJSON *ch = cJSON_CreateObject();
    if (!rc) rc = cholmod_probe(&s, o->reps, o->simplicial, ch, &t_raw);
    if (rc) { cJSON_Delete(ch); work_free(&w); scene_free(&s); return line_error(out, rc); }
    double tb = median(bare, o->reps);
    mesh_json(out, &s);
    if (!o->reference_state) ramp_json(out, &s);
    cJSON_AddNumberToObject(out, "reps", o->reps);
    cJSON_AddStringToObject(out, "state", o->reference_state ? "reference" : "pressurized");
    jnum(out, "theta_deg", o->reference_state ? 0 : o->theta_deg);
    iter_json(out, &it);
    jnum(out, "bare_factor_s", tb);
    jnum(out, "ratio_iteration_over_bare_factor", it.total / tb);
    jnum(out, "raw_cholmod_llt_s", t_raw);
    jnum(out, "tp_factor_over_raw_llt", tb / t_raw);
    cJSON_AddNumberToObject(out, "nnzL_counter", (double)tp_counter_get("hess.nnzL"));
    cJSON_AddItemToObject(out, "cholmod", ch);
    cJSON_AddNumberToObject(out, "maxrss_kb", (double)maxrss_kb());
    fprintf(stderr, "iteration N=%d: assemble %.3f factor %.3f solve %.3f grad %.3f = %.3f s; bare factor %.3f s "
            "(raw CHOLMOD %.3f); iteration/factor %.2f; nnz(L) %ld\n", s.m->nv, it.assemble, it.factor, it.solve,
            it.grad, it.total, tb, t_raw, it.total / tb, tp_counter_get("hess.nnzL"));
    work_free(&w);
    scene_free(&s);
    line_print(out);
    return 0;
}

/* ---- the bordered system solved whole --------------------------------------- */

/* tp_hess_bordered_solve (UMFPACK LU of the extended matrix) at the
 * unloaded reference state: first on a fresh H, before any factorization,
 * where the LU takes UMFPACK's own order, then after the LL^T's analysis,
 * where it takes that order (bordered.c). Each timed against the bare
 * LL^T; the LU's nonzeros from the counter "bordered.lu_nnz", the peak RSS
 * after each (a peak is monotone: --given-only skips the first, so that the
 * second is the given order's own). */
static int bordered_once(scene *s, const double *col, const double *row, const double *rhs, double *y, double *t,
                         long *lu_nnz)
{
    const long c0 = tp_counter_get("bordered.lu_nnz");
    double yl, t0 = tp_wtime();
    int rc = tp_hess_bordered_solve(s->H, 0.0, col, row, 1.0, rhs, 0.5, y, &yl);
    *t = tp_wtime() - t0;
    *lu_nnz = tp_counter_get("bordered.lu_nnz") - c0;
    return rc;
}

static int cmd_bordered(const opts *o)
{
    cJSON *out = line_new("bordered");
    scene s;
    int rc = scene_create(&s, o);
    const int n = rc ? 0 : 3 * s.m->nv;
    double *col = rc ? NULL : tp_malloc(sizeof(double) * (size_t)n), *row = rc ? NULL : tp_malloc(sizeof(double) * (size_t)n);
    double *rhs = rc ? NULL : tp_malloc(sizeof(double) * (size_t)n), *y = rc ? NULL : tp_malloc(sizeof(double) * (size_t)n);
    if (!rc && (!col || !row || !rhs || !y)) rc = TP_ERR_NOMEM;
    double t_own = NAN, t_given[MAXREP], t_llt[MAXREP];
    long nnz_own = 0, nnz_given = 0, rss_own = 0;
    if (!rc) {
        rand_vec(col, n, 1.0);
        for (int i = 0; i < n; i++) row[i] = col[(i + 7) % n];
        rand_vec(rhs, n, 1e-6);
        tp_model_params_of(s.M)->p = 0;
        rc = tp_model_hessian(s.M, s.x, s.H);
    }
    if (!rc && !o->given_only) rc = bordered_once(&s, col, row, rhs, y, &t_own, &nnz_own);
    rss_own = o->given_only ? 0 : maxrss_kb();
    tp_factor_info fi;
    if (!rc) rc = tp_hess_factor(s.H, 0.0, TP_FACTOR_LLT, &fi); /* the analysis */
    for (int r = 0; r < o->reps && !rc; r++) {
        double t0 = tp_wtime();
        rc = tp_hess_factor(s.H, 0.0, TP_FACTOR_LLT, &fi);
        t_llt[r] = tp_wtime() - t0;
        if (!rc) rc = bordered_once(&s, col, row, rhs, y, &t_given[r], &nnz_given);
    }
    free(col); free(row); free(rhs); free(y);
    if (rc) { scene_free(&s); return line_error(out, rc); }
    const double tl = median(t_llt, o->reps), tg = median(t_given, o->reps);
    mesh_json(out, &s);
    cJSON_AddNumberToObject(out, "reps", o->reps);
    jnum(out, "llt_s", tl);
    if (!o->given_only) jnum(out, "own_order_s", t_own);
    jnum(out, "given_order_s", tg);
    cJSON_AddNumberToObject(out, "nnzL", (double)tp_counter_get("hess.nnzL"));
    if (!o->given_only) cJSON_AddNumberToObject(out, "own_order_lu_nnz", (double)nnz_own);
    cJSON_AddNumberToObject(out, "given_order_lu_nnz", (double)nnz_given);
    if (!o->given_only) cJSON_AddNumberToObject(out, "maxrss_kb_after_own", (double)rss_own);
    cJSON_AddNumberToObject(out, "maxrss_kb_after_given", (double)maxrss_kb());
    fprintf(stderr, "bordered N=%d: LL^T %.3f s, nnz(L) %ld; LU with UMFPACK's order %.3f s (%.2f LL^T), nnz(L+U) %ld, "
            "peak %ld MB; with the LL^T's order %.3f s (%.2f LL^T), nnz(L+U) %ld, peak %ld MB\n", s.m->nv, tl,
            tp_counter_get("hess.nnzL"), t_own, t_own / tl, nnz_own, rss_own / 1024, tg, tg / tl, nnz_given,
            maxrss_kb() / 1024);
    scene_free(&s);
    line_print(out);
    return 0;
}

/* ---- eigs --------------------------------------------------------------------- */

static int cmd_eigs(const opts *o)
{
    cJSON *out = line_new("eigs");
    scene s;
    int rc = scene_create(&s, o);
    if (!rc) rc = scene_bent(&s, o, o->theta_deg);
    if (!rc) rc = tp_model_hessian(s.M, s.x, s.H);
    if (rc) { scene_free(&s); return line_error(out, rc); }
    const int k = o->k, n = 3 * s.m->nv;
    tp_eig_opts eo = { .k = k, .sigma = o->sigma_ks * s.ks, .tol = o->eig_tol, .maxiter = 3000, .ncv = o->ncv };
    double ev[16] = { 0 }, *vec = tp_malloc(sizeof(double) * k * n), *b = tp_malloc(sizeof(double) * n);
    if (!vec || !b) { free(vec); free(b); scene_free(&s); return line_error(out, TP_ERR_NOMEM); }
    double tcold[MAXREP], twarm[MAXREP], tf[MAXREP], tsol[MAXREP];
    long op0 = tp_counter_get("eigs.opx"), ref0 = tp_counter_get("hess.refine");
    /* Where the time of an eigen-solve goes, from the library's own timers
     * (linalg.eigs is the remainder: ARPACK, projections, vectors). */
    double tm0[3] = { tp_timer_get("linalg.factor"), tp_timer_get("linalg.solve"), tp_timer_get("linalg.eigs") };
    int nconv = 0;
    for (int r = 0; r < o->reps && !rc; r++) {
        double t0 = tp_wtime();
        nconv = tp_eigs_smallest(s.H, &eo, NULL, 0, NULL, ev, vec);
        tcold[r] = tp_wtime() - t0;
        if (nconv < 0) rc = -nconv;
    }
    long opcold = tp_counter_get("eigs.opx") - op0, refcold = tp_counter_get("hess.refine") - ref0;
    double inside[3] = { tp_timer_get("linalg.factor") - tm0[0], tp_timer_get("linalg.solve") - tm0[1],
                         tp_timer_get("linalg.eigs") - tm0[2] };
    int nwarm = 0;
    for (int r = 0; r < o->reps && !rc; r++) {
        double t0 = tp_wtime();
        nwarm = tp_eigs_smallest(s.H, &eo, NULL, 0, vec, ev, NULL); /* warm: the lowest mode just found */
        twarm[r] = tp_wtime() - t0;
        if (nwarm < 0) rc = -nwarm;
    }
    long opwarm = tp_counter_get("eigs.opx") - op0 - opcold;
    /* One factorization of H - sigma I, and one solve with a generic
     * (pseudo-random) right-hand side, like the Lanczos vectors. */
    long ref1 = tp_counter_get("hess.refine");
    for (int r = 0; r < o->reps && !rc; r++) {
        tp_factor_info fi;
        double t0 = tp_wtime();
        rc = tp_hess_factor(s.H, -eo.sigma, TP_FACTOR_LLT, &fi);
        tf[r] = tp_wtime() - t0;
        rand_vec(b, n, 1.0);
        t0 = tp_wtime();
        if (!rc) rc = tp_hess_solve(s.H, b, b);
        tsol[r] = tp_wtime() - t0;
    }
    long refsolve = tp_counter_get("hess.refine") - ref1;
    if (rc) { free(vec); free(b); scene_free(&s); return line_error(out, rc); }
    mesh_json(out, &s);
    ramp_json(out, &s);
    cJSON_AddNumberToObject(out, "reps", o->reps);
    jnum(out, "theta_deg", o->theta_deg);
    cJSON_AddNumberToObject(out, "k", k);
    jnum(out, "sigma", eo.sigma);
    cJSON_AddNumberToObject(out, "ncv", eo.ncv);
    jnum(out, "eig_tol", eo.tol);
    cJSON_AddNumberToObject(out, "converged", nconv);
    cJSON_AddNumberToObject(out, "converged_warm", nwarm);
    cJSON *e = cJSON_AddArrayToObject(out, "evals");
    for (int i = 0; i < nconv && i < k; i++) cJSON_AddItemToArray(e, cJSON_CreateNumber(isfinite(ev[i]) ? ev[i] : 0));
    double tc = median(tcold, o->reps), tw = median(twarm, o->reps), tfa = median(tf, o->reps);
    jnum(out, "eigs_cold_s", tc);
    jnum(out, "eigs_warm_s", tw);
    jnum(out, "op_applications_cold", (double)opcold / o->reps);
    jnum(out, "op_applications_warm", (double)opwarm / o->reps);
    cJSON *in = cJSON_AddObjectToObject(out, "cold_call_breakdown");
    jnum(in, "factor_s", inside[0] / o->reps);
    jnum(in, "solves_s", inside[1] / o->reps);
    jnum(in, "arpack_and_rest_s", inside[2] / o->reps);
    jnum(in, "refinements_per_solve", opcold > 0 ? (double)refcold / opcold : NAN);
    jnum(out, "factor_s", tfa);
    jnum(out, "solve_s", median(tsol, o->reps));
    jnum(out, "solve_refinements", (double)refsolve / o->reps);
    jnum(out, "ratio_eigs_over_factor", tc / tfa);
    jnum(out, "ratio_eigs_warm_over_factor", tw / tfa);
    fprintf(stderr, "eigs N=%d: cold %.3f s (%.0f solves), warm %.3f s (%.0f), one factorization %.3f s, solve %.4f s; "
            "eigs/factor %.1f (warm %.1f); lambda_min %.3e\n", s.m->nv, tc, (double)opcold / o->reps, tw,
            (double)opwarm / o->reps, tfa, median(tsol, o->reps), tc / tfa, tw / tfa, ev[0]);
    free(vec);
    free(b);
    scene_free(&s);
    line_print(out);
    return 0;
}

/* ---- scaling -------------------------------------------------------------- */

/* One size, in a process of its own (run by cmd_scaling). */
static int cmd_scaling_one(const opts *o)
{
    cJSON *out = line_new("scaling-one");
    scene s;
    work w = { 0 };
    double t0 = tp_wtime();
    int rc = scene_create(&s, o);
    double t_setup = tp_wtime() - t0, t_first = NAN;
    if (!rc) rc = work_alloc(&w, 3 * s.m->nv);
    if (!rc && o->reference_state) {
        /* x0 at p = 0 (gradient zero, H positive definite): the same
         * pattern, the same assembly and factorization cost, without the
         * ramp, whose shifted iterations fall back to LDL^T. */
        tp_model_params_of(s.M)->p = 0;
        tp_factor_info fi;
        t0 = tp_wtime();
        if (!(rc = tp_model_hessian(s.M, s.x, s.H))) rc = tp_hess_factor(s.H, 0.0, TP_FACTOR_LLT, &fi);
        t_first = tp_wtime() - t0;
    } else if (!rc) {
        rc = scene_pressurize(&s, o, 1e-8);
    }
    iter_times it = { 0 };
    if (!rc) rc = time_iteration(&s, &w, o->reps, &it);
    if (rc) { work_free(&w); scene_free(&s); return line_error(out, rc); }
    mesh_json(out, &s);
    if (!o->reference_state) ramp_json(out, &s);
    cJSON_AddStringToObject(out, "state", o->reference_state ? "reference" : "pressurized");
    jnum(out, "setup_s", t_setup);
    jnum(out, "hess_create_s", s.t_hess);
    if (o->reference_state) jnum(out, "first_factor_s", t_first);
    iter_json(out, &it);
    cJSON_AddNumberToObject(out, "nnzL", (double)tp_counter_get("hess.nnzL"));
    cJSON_AddNumberToObject(out, "maxrss_kb_self", (double)maxrss_kb());
    work_free(&w);
    scene_free(&s);
    line_print(out);
    return 0;
}

/* Runs `self scaling-one N ...` and returns its JSON line (parsed) with the
 * child's peak RSS from wait4 added, or NULL with a message. */
static cJSON *run_child(const char *self, const opts *o, long N)
{
    int fd[2];
    if (pipe(fd) != 0) { tp_error_set(TP_ERR_IO, "bench: pipe: %s", strerror(errno)); return NULL; }
    char sN[32], sreps[32], sp[64], ssteps[32], sL[64];
    snprintf(sN, sizeof sN, "%ld", N);
    snprintf(sreps, sizeof sreps, "%d", o->reps);
    snprintf(sp, sizeof sp, "%.17g", o->p);
    snprintf(ssteps, sizeof ssteps, "%d", o->steps);
    snprintf(sL, sizeof sL, "%.17g", o->L0);
    pid_t pid = fork();
    if (pid < 0) { tp_error_set(TP_ERR_IO, "bench: fork: %s", strerror(errno)); return NULL; }
    if (pid == 0) {
        dup2(fd[1], STDOUT_FILENO);
        close(fd[0]);
        close(fd[1]);
        char *argv[] = { (char *)self, "scaling-one", sN, "--reps", sreps, "--p", sp, "--steps", ssteps,
                         "--L0", sL, "--state", o->reference_state ? "reference" : "pressurized", NULL };
        execv(self, argv);
        _exit(127);
    }
    close(fd[1]);
    size_t cap = 1 << 16, len = 0;
    char *buf = malloc(cap);
    ssize_t r;
    while (buf && (r = read(fd[0], buf + len, cap - len - 1)) > 0) {
        len += (size_t)r;
        if (cap - len < 2) { char *nb = realloc(buf, cap *= 2); if (!nb) { free(buf); buf = NULL; } else buf = nb; }
    }
    close(fd[0]);
    int status = 0;
    struct rusage ru;
    memset(&ru, 0, sizeof ru);
    while (wait4(pid, &status, 0, &ru) < 0 && errno == EINTR) {}
    if (!buf) { tp_error_set(TP_ERR_NOMEM, "bench: reading the child's output"); return NULL; }
    buf[len] = 0;
    cJSON *j = cJSON_Parse(buf);
    free(buf);
    if (!j || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        cJSON *e = j ? cJSON_GetObjectItem(j, "error") : NULL;
        tp_error_set(TP_ERR_NUMERIC, "bench: scaling child N=%ld failed (status %d): %s", N, status,
                     cJSON_IsString(e) ? e->valuestring : "no result line");
        cJSON_Delete(j);
        return NULL;
    }
    cJSON_AddNumberToObject(j, "maxrss_kb", (double)ru.ru_maxrss);
    return j;
}

static double jget(const cJSON *o, const char *k)
{
    const cJSON *v = cJSON_GetObjectItem(o, k);
    return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

static int cmd_scaling(const opts *o, const char *self)
{
    cJSON *out = line_new("scaling");
    cJSON *rows = cJSON_AddArrayToObject(out, "sizes");
    double N[MAXLIST], ti[MAXLIST], tf[MAXLIST], ta[MAXLIST], lnz[MAXLIST], mem[MAXLIST];
    int m = 0;
    for (int i = 0; i < o->nsizes; i++) {
        if (o->max_n > 0 && o->sizes[i] > o->max_n) break;
        cJSON *j = run_child(self, o, o->sizes[i]);
        if (!j) {
            cJSON_AddItemToArray(g_warn, cJSON_CreateString(tp_error_msg()));
            fprintf(stderr, "bench: %s; larger sizes skipped\n", tp_error_msg());
            break;
        }
        N[m] = jget(j, "nv");
        ti[m] = jget(j, "iteration_s");
        tf[m] = jget(j, "factor_s");
        ta[m] = jget(j, "assemble_s");
        lnz[m] = jget(j, "nnzL");
        mem[m] = jget(j, "maxrss_kb");
        cJSON *pd = cJSON_GetObjectItem(j, "posdef");
        if (!cJSON_IsTrue(pd)) cJSON_AddItemToArray(g_warn, cJSON_CreateString("an iteration was not positive definite"));
        fprintf(stderr, "  scaling N=%.0f: iteration %.3f s (assemble %.3f, factor %.3f), nnz(L) %.3g, peak %.0f MB\n",
                N[m], ti[m], ta[m], tf[m], lnz[m], mem[m] / 1024);
        cJSON_DeleteItemFromObject(j, "bench");
        const cJSON *cw;
        cJSON_ArrayForEach(cw, cJSON_GetObjectItem(j, "warnings"))
            if (cJSON_IsString(cw)) {
                char msg[300];
                snprintf(msg, sizeof msg, "N=%ld: %s", o->sizes[i], cw->valuestring);
                cJSON_AddItemToArray(g_warn, cJSON_CreateString(msg));
            }
        cJSON_DeleteItemFromObject(j, "warnings");
        cJSON_AddItemToArray(rows, j);
        if (isfinite(ti[m]) && ti[m] > 0) m++;
    }
    cJSON *fit = cJSON_AddObjectToObject(out, "exponents");
    if (m >= 2) {
        jnum(fit, "iteration", loglog_slope(N, ti, m));
        jnum(fit, "factor", loglog_slope(N, tf, m));
        jnum(fit, "assemble", loglog_slope(N, ta, m));
        jnum(fit, "nnzL", loglog_slope(N, lnz, m));
        jnum(fit, "maxrss", loglog_slope(N, mem, m));
    }
    cJSON_AddNumberToObject(out, "points", m);
    if (m >= 2)
        fprintf(stderr, "scaling: %d sizes up to N=%.0f, iteration ~ N^%.2f (factor N^%.2f, assemble N^%.2f, nnz(L) N^%.2f)\n",
                m, N[m - 1], loglog_slope(N, ti, m), loglog_slope(N, tf, m), loglog_slope(N, ta, m),
                loglog_slope(N, lnz, m));
    else
        fprintf(stderr, "scaling: %d size(s): no exponent\n", m);
    line_print(out);
    return m >= 1 ? 0 : 1;
}

/* ---- threads -------------------------------------------------------------- */

static int cmd_threads(const opts *o)
{
    cJSON *out = line_new("threads");
    const char *env_omp = getenv("OMP_NUM_THREADS"), *env_blas = getenv("OPENBLAS_NUM_THREADS");
    int blas0 = openblas_get_num_threads(), omp0 = omp_get_max_threads();
    cJSON *env = cJSON_AddObjectToObject(out, "environment");
    cJSON_AddNumberToObject(env, "nproc", (double)sysconf(_SC_NPROCESSORS_ONLN));
    cJSON_AddStringToObject(env, "OMP_NUM_THREADS", env_omp ? env_omp : "");
    cJSON_AddStringToObject(env, "OPENBLAS_NUM_THREADS", env_blas ? env_blas : "");
    cJSON_AddNumberToObject(env, "omp_get_max_threads", omp0);
    cJSON_AddNumberToObject(env, "openblas_get_num_threads", blas0);
    int par = openblas_get_parallel();
    cJSON_AddStringToObject(env, "openblas_parallel", par == 0 ? "sequential" : par == 1 ? "pthreads" : "openmp");
    cJSON_AddStringToObject(env, "openblas_config", openblas_get_config());

    scene s;
    work w = { 0 };
    int rc = scene_create(&s, o);
    if (!rc) rc = scene_bent(&s, o, o->theta_deg);
    if (!rc) rc = work_alloc(&w, 3 * s.m->nv);
    enum { NC = 4 };
    static const int cfg[NC][2] = { { 1, 1 }, { 2, 1 }, { 1, 2 }, { 2, 2 } };
    double t[NC][5][MAXREP];
    for (int r = 0; r < o->reps && !rc; r++)
        for (int c = 0; c < NC && !rc; c++) {
            omp_set_num_threads(cfg[c][0]);
            openblas_set_num_threads(cfg[c][1]);
            iter_times it;
            rc = time_iteration(&s, &w, 1, &it);
            t[c][0][r] = it.assemble; t[c][1][r] = it.factor; t[c][2][r] = it.solve;
            t[c][3][r] = it.grad; t[c][4][r] = it.total;
        }
    omp_set_num_threads(omp0);
    openblas_set_num_threads(blas0);
    if (rc) { work_free(&w); scene_free(&s); return line_error(out, rc); }
    mesh_json(out, &s);
    ramp_json(out, &s);
    cJSON_AddNumberToObject(out, "reps", o->reps);
    cJSON *cj = cJSON_AddArrayToObject(out, "settings");
    double tot[NC];
    for (int c = 0; c < NC; c++) {
        cJSON *e = cJSON_CreateObject();
        cJSON_AddNumberToObject(e, "omp", cfg[c][0]);
        cJSON_AddNumberToObject(e, "openblas", cfg[c][1]);
        jnum(e, "assemble_s", median(t[c][0], o->reps));
        jnum(e, "factor_s", median(t[c][1], o->reps));
        jnum(e, "solve_s", median(t[c][2], o->reps));
        jnum(e, "linesearch_grad_s", median(t[c][3], o->reps));
        jnum(e, "iteration_s", tot[c] = median(t[c][4], o->reps));
        jnum(e, "speedup_over_serial", median(t[0][4], o->reps) / tot[c]);
        cJSON_AddItemToArray(cj, e);
    }
    /* No oversubscription: of the two settings using both cores once, the
     * faster; (2, 2) is measured to show what oversubscription costs. */
    int best = tot[1] <= tot[2] ? 1 : 2;
    char rec[160];
    snprintf(rec, sizeof rec, "OMP_NUM_THREADS=%d OPENBLAS_NUM_THREADS=%d", cfg[best][0], cfg[best][1]);
    cJSON_AddStringToObject(out, "recommended", rec);
    int fastest = 0;
    for (int c = 1; c < NC; c++)
        if (tot[c] < tot[fastest]) fastest = c;
    char fst[80];
    snprintf(fst, sizeof fst, "OMP_NUM_THREADS=%d OPENBLAS_NUM_THREADS=%d", cfg[fastest][0], cfg[fastest][1]);
    cJSON_AddStringToObject(out, "fastest_measured", fst);
    jnum(out, "oversubscribed_over_recommended", tot[3] / tot[best]);
    fprintf(stderr, "threads N=%d: iteration (omp,blas) (1,1) %.3f  (2,1) %.3f  (1,2) %.3f  (2,2) %.3f s; "
            "recommended %s; env OMP=%s OPENBLAS=%s (openblas_get_num_threads %d, %s)\n", s.m->nv, tot[0], tot[1],
            tot[2], tot[3], rec, env_omp ? env_omp : "unset", env_blas ? env_blas : "unset", blas0,
            par == 0 ? "sequential" : par == 1 ? "pthreads" : "openmp");
    work_free(&w);
    scene_free(&s);
    line_print(out);
    return 0;
}

/* ---- relax: a far descent, shifted Newton against L-BFGS ------------------- */

/* One descent of the relaxation (tube_ops.c's after CG) from x: shifted
 * Newton with step doublings alone (relax_descent = newton), or L-BFGS on
 * the factored Hessian and Newton's confirmation (lbfgs; the program skips
 * the confirmation where the L-BFGS end is already stable, here it always
 * runs, one iteration or two, so the two ends are compared at Newton's
 * tolerance). */
static int relax_once(scene *s, int lbfgs, double *x, tp_solve_stats *tot, int *lbfgs_iter, double *wall)
{
    tp_solve_opts so = { .ftol = 1e-9, .xtol = 1e-10, .maxiter = 500, .indefinite = TP_INDEF_SHIFT, .quiet = 1,
                         .expand = 1 };
    tp_solve_stats a = { 0 }, b;
    double t0 = tp_wtime();
    int rc = TP_OK;
    if (lbfgs) {
        tp_solve_opts sl = so;
        sl.maxiter = 2000;
        if ((rc = tp_lbfgs(s->M, s->H, x, &sl, &a)) != TP_OK) return rc;
    }
    if ((rc = tp_newton(s->M, s->H, x, &so, &b)) != TP_OK) return rc;
    *wall = tp_wtime() - t0;
    *tot = b;
    tot->nfactor += a.nfactor;
    tot->ngrad += a.ngrad;
    tot->nshift += a.nshift;
    tot->nexpand += a.nexpand;
    tot->iter += a.iter; /* Newton's and L-BFGS's together */
    *lbfgs_iter = a.iter;
    return TP_OK;
}

static int cmd_relax(const opts *o)
{
    cJSON *out = line_new("relax");
    scene s;
    int rc = scene_create(&s, o);
    if (!rc) rc = scene_pressurize(&s, o, 1e-10);
    if (rc) { scene_free(&s); return line_error(out, rc); }
    mesh_json(out, &s);
    jnum(out, "theta_deg", o->theta_deg);
    tp_model_params_of(s.M)->theta = o->theta_deg * DEG;
    const int nv = s.m->nv, n = 3 * nv;
    double *x0 = tp_malloc(sizeof(double) * n), *xl = tp_malloc(sizeof(double) * n);
    if (!x0 || !xl) { free(x0); free(xl); scene_free(&s); return line_error(out, TP_ERR_NOMEM); }
    memcpy(x0, s.x, sizeof(double) * n);
    memcpy(xl, s.x, sizeof(double) * n);
    tp_solve_stats sn, sl;
    double tn = 0, tl = 0;
    int it0 = 0, itl = 0;
    const double tf0 = tp_timer_get("linalg.factor");
    rc = relax_once(&s, 0, s.x, &sn, &it0, &tn);
    const double tfn = tp_timer_get("linalg.factor") - tf0;
    if (!rc) rc = relax_once(&s, 1, xl, &sl, &itl, &tl);
    const double tfl = tp_timer_get("linalg.factor") - tf0 - tfn;
    if (rc) { free(x0); free(xl); scene_free(&s); return line_error(out, rc); }
    const tp_solve_stats *st[2] = { &sn, &sl };
    const double wall[2] = { tn, tl }, tfac[2] = { tfn, tfl };
    const char *name[2] = { "newton", "lbfgs" };
    for (int k = 0; k < 2; k++) {
        cJSON *r = cJSON_AddObjectToObject(out, name[k]);
        jnum(r, "wall_s", wall[k]);
        jnum(r, "factor_s", tfac[k]);
        cJSON_AddNumberToObject(r, "iterations", st[k]->iter);
        if (k) cJSON_AddNumberToObject(r, "lbfgs_iterations", itl);
        cJSON_AddNumberToObject(r, "factorizations", st[k]->nfactor);
        cJSON_AddNumberToObject(r, "shifted", st[k]->nshift);
        cJSON_AddNumberToObject(r, "doublings", st[k]->nexpand);
        cJSON_AddNumberToObject(r, "gradients", (double)st[k]->ngrad);
        cJSON_AddStringToObject(r, "reason", tp_reason_name(st[k]->reason));
        jnum(r, "frms", st[k]->frms);
        jnum(r, "energy", st[k]->energy);
    }
    jnum(out, "start_dist_rms", rms_dist(x0, s.x, nv));
    jnum(out, "dist_rms", rms_dist(xl, s.x, nv));
    jnum(out, "energy_lbfgs_minus_newton", sl.energy - sn.energy);
    jnum(out, "wall_ratio_newton_over_lbfgs", tn / tl);
    jnum(out, "factor_ratio_newton_over_lbfgs", (double)sn.nfactor / sl.nfactor);
    fprintf(stderr, "relax N=%ld theta %.1f: newton %.2f s (%d it, %d factorizations, %s), lbfgs %.2f s (%d + %d it, "
                    "%d factorizations, %s), ratio %.2f, energy difference %.3g, distance %.3g\n",
            o->N, o->theta_deg, tn, sn.iter, sn.nfactor, tp_reason_name(sn.reason), tl, itl, sl.iter - itl,
            sl.nfactor, tp_reason_name(sl.reason), tn / tl, sl.energy - sn.energy, rms_dist(xl, s.x, nv));
    free(x0); free(xl);
    scene_free(&s);
    line_print(out);
    return 0;
}

/* ---- main ----------------------------------------------------------------- */

static void usage(void)
{
    fprintf(stderr,
            "usage: bench newton-vs-cg N [--ftol 1e-7,1e-10] [--cg-maxiter 20000] [--theta-max 3] [--dtheta 0.5]\n"
            "       bench iteration N [--reps 5] [--theta 1] [--state pressurized|reference] [--simplicial]\n"
            "       bench eigs N [--reps 3] [--theta 1] [--sigma-ks -1e-7] [--k 6] [--ncv 0] [--eig-tol 1e-10]\n"
            "       bench scaling [--max N] [--sizes 5000,10000,...] [--reps 3] [--state reference|pressurized]\n"
            "       bench threads N [--reps 5] [--theta 1]\n"
            "       bench relax N [--theta 1]\n"
            "       bench bordered N [--reps 3] [--given-only]\n"
            "       common: [--p 0.025] [--steps 2] [--L0 12] [-v]\n");
}

int main(int argc, char **argv)
{
    if (argc < 2) { usage(); return 2; }
    const char *cmd = argv[1];
    opts o = { .sigma_ks = -1e-7, .k = 6, .eig_tol = 1e-10, .N = 0, .L0 = 12, .p = 0.025, .steps = 2, .reps = 0, .theta_deg = 1, .dtheta_deg = 0.5,
               .theta_max_deg = 3, .ftol = { 1e-7, 1e-10 }, .nftol = 2, .cg_maxiter = 20000,
               .sizes = { 5000, 10000, 20000, 40000, 80000, 113117, 230534 }, .nsizes = 7, .reference_state = -1 };
    int a = 2;
    if (argc > 2 && argv[2][0] != '-') o.N = strtol(argv[a++], NULL, 10);
    for (; a < argc; a++) {
        const char *k = argv[a], *v = a + 1 < argc ? argv[a + 1] : NULL;
        int ok = 1;
        if (!strcmp(k, "-v")) { o.verbose = 1; continue; }
        if (!strcmp(k, "--simplicial")) { o.simplicial = 1; continue; }
        if (!strcmp(k, "--given-only")) { o.given_only = 1; continue; }
        if (!v) ok = 0;
        else if (!strcmp(k, "--reps")) o.reps = atoi(v);
        else if (!strcmp(k, "--theta")) o.theta_deg = atof(v);
        else if (!strcmp(k, "--dtheta")) o.dtheta_deg = atof(v);
        else if (!strcmp(k, "--theta-max")) o.theta_max_deg = atof(v);
        else if (!strcmp(k, "--ftol")) ok = (o.nftol = parse_list_d(v, o.ftol, MAXLIST)) > 0;
        else if (!strcmp(k, "--cg-maxiter")) o.cg_maxiter = strtol(v, NULL, 10);
        else if (!strcmp(k, "--sizes")) ok = (o.nsizes = parse_list_l(v, o.sizes, MAXLIST)) > 0;
        else if (!strcmp(k, "--max")) o.max_n = strtol(v, NULL, 10);
        else if (!strcmp(k, "--state")) { o.reference_state = !strcmp(v, "reference"); ok = o.reference_state || !strcmp(v, "pressurized"); }
        else if (!strcmp(k, "--p")) o.p = atof(v);
        else if (!strcmp(k, "--steps")) o.steps = atoi(v);
        else if (!strcmp(k, "--L0")) o.L0 = atof(v);
        else if (!strcmp(k, "--sigma-ks")) o.sigma_ks = atof(v);
        else if (!strcmp(k, "--k")) ok = (o.k = atoi(v)) >= 1 && o.k <= 16;
        else if (!strcmp(k, "--ncv")) ok = (o.ncv = atoi(v)) >= 0;
        else if (!strcmp(k, "--eig-tol")) ok = (o.eig_tol = atof(v)) >= 0;
        else ok = 0;
        if (!ok) { fprintf(stderr, "bench: bad option %s %s\n", k, v ? v : ""); usage(); return 2; }
        a++;
    }
    int needN = strcmp(cmd, "scaling") != 0;
    if (o.reps <= 0) o.reps = !strcmp(cmd, "eigs") || !strcmp(cmd, "scaling") || !strcmp(cmd, "scaling-one") ? 3 : 5;
    if (o.reps > MAXREP) o.reps = MAXREP;
    if ((needN && o.N < 200) || o.steps < 1 || !(o.dtheta_deg > 0) || o.cg_maxiter < 1 || !(o.L0 >= 2)) {
        fprintf(stderr, "bench: %s needs N >= 200 and sane options\n", cmd);
        usage();
        return 2;
    }
    if (o.reference_state < 0) o.reference_state = strcmp(cmd, "scaling") == 0 || strcmp(cmd, "scaling-one") == 0;
    tp_log_level = o.verbose ? 1 : 0;
    if (!strcmp(cmd, "newton-vs-cg")) return cmd_newton_vs_cg(&o);
    if (!strcmp(cmd, "iteration")) return cmd_iteration(&o);
    if (!strcmp(cmd, "eigs")) return cmd_eigs(&o);
    if (!strcmp(cmd, "threads")) return cmd_threads(&o);
    if (!strcmp(cmd, "relax")) return cmd_relax(&o);
    if (!strcmp(cmd, "bordered")) return cmd_bordered(&o);
    if (!strcmp(cmd, "scaling-one")) return cmd_scaling_one(&o);
    if (!strcmp(cmd, "scaling")) {
        char self[4096];
        ssize_t l = readlink("/proc/self/exe", self, sizeof self - 1);
        if (l <= 0) { fprintf(stderr, "bench: cannot find my own executable\n"); return 1; }
        self[l] = 0;
        return cmd_scaling(&o, self);
    }
    usage();
    return 2;
}
