/* cmd_theory.c - `tubepath theory`: the predictions of analysis/theory.h for
 * one (p_hat, alpha), at onset and along a list of medial curvatures K_hat,
 * as a table or as JSON.
 *
 * Options (either "--key value" or "--key=value"):
 *   --p_hat X            dimensionless pressure p R / (E t)    (default 0.026)
 *   --alpha A            dimensionless thickness               (default 0.00245)
 *   --K K                one medial curvature K R; repeatable
 *   --curve Kmin:Kmax:n  n evenly spaced values, Kmin and Kmax included
 *   --json               JSON on stdout instead of the table
 *   --help, -h           usage on stdout
 * Failure modes: a malformed or out-of-range argument prints one line on
 * stderr and returns 2 before any output; a failure of the theory itself
 * (e.g. Qiu's cubic without a root) returns 1, or 2 when it is due to an
 * input outside the models' domain.
 */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "analysis/theory.h"

#define CURVE_MAX 1000000L

static void usage(FILE *f)
{
    fputs("usage: tubepath theory [--p_hat X] [--alpha A] [--K K]... [--curve Kmin:Kmax:n]\n"
          "                       [--json] [--help]\n"
          "Closed-form predictions for a pressurized bent tube (dimensionless: p_hat = pR/(Et),\n"
          "K_hat = K R medial-axis curvature, kappa_hat innermost-line curvature,\n"
          "M_hat = M/(E t R^2), N_z in units of E t).\n"
          "  --p_hat X            pressure p_hat in [0, 2)            (default 0.026)\n"
          "  --alpha A            thickness alpha = (t/R)/sqrt(12(1-nu^2)) >= 0 (default 0.00245)\n"
          "  --K K                a medial curvature K_hat in [0, 1); repeatable\n"
          "  --curve Kmin:Kmax:n  n >= 1 evenly spaced K_hat from Kmin to Kmax\n"
          "  --json               JSON output\n"
          "Prints the onset (TFT, TFT with N_c, Qiu), N_c, the Seide-Weingarten wavelength,\n"
          "then per K_hat: TFT and Qiu torques, wrinkle extent theta_w, N_z, A^2/lambda^2.\n",
          f);
}

__attribute__((format(printf, 1, 2))) static int bad(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "tubepath theory: ");
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, " (see tubepath theory --help)\n");
    va_end(ap);
    return 2;
}

/* Whole-string finite double. */
static int parse_num(const char *s, double *v)
{
    char *end;
    errno = 0;
    double x = strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !isfinite(x)) return -1;
    *v = x;
    return 0;
}

/* "Kmin:Kmax:n" */
static int parse_curve(const char *s, double *k0, double *k1, long *n)
{
    char buf[256];
    if (strlen(s) >= sizeof buf) return -1;
    strcpy(buf, s);
    char *c1 = strchr(buf, ':');
    if (!c1) return -1;
    char *c2 = strchr(c1 + 1, ':');
    if (!c2 || strchr(c2 + 1, ':')) return -1;
    *c1 = *c2 = '\0';
    if (parse_num(buf, k0) || parse_num(c1 + 1, k1)) return -1;
    char *end;
    errno = 0;
    long m = strtol(c2 + 1, &end, 10);
    if (end == c2 + 1 || *end != '\0' || errno == ERANGE) return -1;
    *n = m;
    return 0;
}

/* ---- output ------------------------------------------------------------- */

static void print_table(const tp_theory_onset *on, const tp_theory_point *pt, long np)
{
    printf("tubepath theory: p_hat = %.6g, alpha = %.6g\n", on->p_hat, on->alpha);
    printf("onset\n");
    printf("  TFT (N_c = 0)      K_hat_w = %.6g  kappa_hat_w = %.6g  M_hat_w = %.6g\n",
           on->tft_K_w, on->tft_kappa_w, on->tft_M_w);
    printf("  TFT with N_c       K_hat_w = %.6g  M_hat_w = %.6g\n", on->tft_nc_K_w,
           on->tft_nc_M_w);
    printf("  Qiu                kappa_hat_w = %.6g  K_hat_w = %.6g  M_hat_w = %.6g",
           on->qiu_kappa_w, on->qiu_K_w, on->qiu_M_w);
    if (on->alpha > 0) printf("  kappa_bar_w = %.6g", on->qiu_kappa_w / on->alpha);
    printf("\n");
    printf("  Qiu section        a2 = %.6g  Rx/R = %.6g  Ry/R = %.6g  (first order %.6g, %.6g)\n",
           on->qiu_a2_w, on->qiu_Rx_w, on->qiu_Ry_w, on->qiu_Rx_lin_w, on->qiu_Ry_lin_w);
    printf("  TFT collapse       M_hat = pi p_hat = %.6g (K_hat -> infinity)\n", on->tft_M_collapse);
    printf("  N_c/(E t)          %.6g\n", on->N_c);
    printf("  lambda_SW/R        %.6g\n", on->lambda_sw);
    if (np == 0) return;
    printf("\n%12s %12s %12s %12s  %10s %12s %12s %12s\n", "K_hat", "kappa_hat", "M_hat_TFT",
           "M_hat_Qiu", "theta_w", "N_z_TFT", "N_z_linear", "A2/lambda2");
    for (long i = 0; i < np; i++) {
        const tp_theory_point *q = &pt[i];
        printf("%12.6g %12.6g %12.6g %12.6g%c %10.6g %12.6g %12.6g %12.6g\n", q->K_hat,
               q->kappa_hat, q->tft_M, q->qiu_M, q->qiu_past_onset ? '*' : ' ', q->tft_theta_w,
               q->tft_n_z, q->n_z_linear, q->amp_lambda_sq);
    }
    printf("(* past Qiu's onset: his torque is a pre-wrinkling formula there)\n");
}

static cJSON *onset_json(const tp_theory_onset *on)
{
    cJSON *o = cJSON_CreateObject();
    if (!o) return NULL;
    cJSON_AddNumberToObject(o, "tft_K_w", on->tft_K_w);
    cJSON_AddNumberToObject(o, "tft_kappa_w", on->tft_kappa_w);
    cJSON_AddNumberToObject(o, "tft_M_w", on->tft_M_w);
    cJSON_AddNumberToObject(o, "tft_nc_K_w", on->tft_nc_K_w);
    cJSON_AddNumberToObject(o, "tft_nc_M_w", on->tft_nc_M_w);
    cJSON_AddNumberToObject(o, "tft_M_collapse", on->tft_M_collapse);
    cJSON_AddNumberToObject(o, "qiu_kappa_w", on->qiu_kappa_w);
    cJSON_AddNumberToObject(o, "qiu_K_w", on->qiu_K_w);
    cJSON_AddNumberToObject(o, "qiu_M_w", on->qiu_M_w);
    cJSON_AddNumberToObject(o, "qiu_a2_w", on->qiu_a2_w);
    cJSON_AddNumberToObject(o, "qiu_Rx_w", on->qiu_Rx_w);
    cJSON_AddNumberToObject(o, "qiu_Ry_w", on->qiu_Ry_w);
    cJSON_AddNumberToObject(o, "qiu_Rx_lin_w", on->qiu_Rx_lin_w);
    cJSON_AddNumberToObject(o, "qiu_Ry_lin_w", on->qiu_Ry_lin_w);
    cJSON_AddNumberToObject(o, "lambda_sw", on->lambda_sw);
    cJSON_AddNumberToObject(o, "N_c", on->N_c);
    return o;
}

static cJSON *point_json(const tp_theory_point *q)
{
    cJSON *o = cJSON_CreateObject();
    if (!o) return NULL;
    cJSON_AddNumberToObject(o, "K_hat", q->K_hat);
    cJSON_AddNumberToObject(o, "kappa_hat", q->kappa_hat);
    cJSON_AddBoolToObject(o, "tft_wrinkled", q->tft_wrinkled);
    cJSON_AddNumberToObject(o, "tft_M", q->tft_M);
    cJSON_AddNumberToObject(o, "tft_theta0", q->tft_theta0);
    cJSON_AddNumberToObject(o, "tft_theta_w", q->tft_theta_w);
    cJSON_AddNumberToObject(o, "tft_n_z", q->tft_n_z);
    cJSON_AddNumberToObject(o, "n_z_linear", q->n_z_linear);
    cJSON_AddNumberToObject(o, "amp_lambda_sq", q->amp_lambda_sq);
    cJSON_AddBoolToObject(o, "qiu_past_onset", q->qiu_past_onset);
    cJSON_AddNumberToObject(o, "qiu_M", q->qiu_M);
    cJSON_AddNumberToObject(o, "qiu_a2", q->qiu_a2);
    if (q->qiu_section_ok) {
        cJSON_AddNumberToObject(o, "qiu_Rx", q->qiu_Rx);
        cJSON_AddNumberToObject(o, "qiu_Ry", q->qiu_Ry);
        cJSON_AddNumberToObject(o, "qiu_Rx_lin", q->qiu_Rx_lin);
        cJSON_AddNumberToObject(o, "qiu_Ry_lin", q->qiu_Ry_lin);
    }
    return o;
}

static int print_json(const tp_theory_onset *on, const tp_theory_point *pt, long np)
{
    cJSON *root = cJSON_CreateObject(), *arr = NULL, *o = NULL;
    if (!root) goto nomem;
    cJSON_AddNumberToObject(root, "p_hat", on->p_hat);
    cJSON_AddNumberToObject(root, "alpha", on->alpha);
    if (!(o = onset_json(on))) goto nomem;
    cJSON_AddItemToObject(root, "onset", o);
    if (!(arr = cJSON_AddArrayToObject(root, "points"))) goto nomem;
    for (long i = 0; i < np; i++) {
        if (!(o = point_json(&pt[i]))) goto nomem;
        cJSON_AddItemToArray(arr, o);
    }
    char *s = cJSON_Print(root);
    if (!s) goto nomem;
    puts(s);
    cJSON_free(s);
    cJSON_Delete(root);
    return 0;
nomem:
    cJSON_Delete(root);
    fprintf(stderr, "tubepath theory: out of memory building JSON\n");
    return 1;
}

/* ---- entry ---------------------------------------------------------------- */

typedef struct {
    double p_hat, alpha, k0, k1;
    long ncurve, nk; /* curve points (0: no curve), explicit --K values */
    int json;
    double *kv;      /* capacity argc: every --K takes at least one argv slot */
} opts;

/* 0: run; 1: --help printed; 2: bad arguments (message printed). */
static int parse_args(int argc, char **argv, opts *o)
{
    /* argv[0] is the subcommand name. */
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i], *val = NULL;
        char key[32];
        if (!strcmp(arg, "--help") || !strcmp(arg, "-h")) { usage(stdout); return 1; }
        if (!strcmp(arg, "--json")) { o->json = 1; continue; }
        if (strncmp(arg, "--", 2) != 0) return bad("unexpected argument '%s'", arg);
        const char *eq = strchr(arg, '=');
        size_t klen = eq ? (size_t)(eq - arg) : strlen(arg);
        if (klen >= sizeof key) return bad("unknown option '%s'", arg);
        memcpy(key, arg, klen);
        key[klen] = '\0';
        if (strcmp(key, "--p_hat") && strcmp(key, "--alpha") && strcmp(key, "--K")
            && strcmp(key, "--curve"))
            return bad("unknown option '%s'", key);
        if (eq) val = eq + 1;
        else if (i + 1 < argc) val = argv[++i];
        else return bad("option %s needs a value", key);

        double x;
        if (!strcmp(key, "--curve")) {
            if (parse_curve(val, &o->k0, &o->k1, &o->ncurve))
                return bad("--curve wants Kmin:Kmax:n, got '%s'", val);
            if (o->ncurve < 1 || o->ncurve > CURVE_MAX || !(o->k0 >= 0 && o->k1 >= o->k0 && o->k1 < 1)
                || (o->ncurve == 1 && o->k1 != o->k0))
                return bad("--curve %s: need 0 <= Kmin <= Kmax < 1 and 1 <= n <= %ld (n = 1 "
                           "only when Kmin = Kmax)", val, CURVE_MAX);
        } else if (parse_num(val, &x)) {
            return bad("%s wants a finite number, got '%s'", key, val);
        } else if (!strcmp(key, "--p_hat")) {
            if (!(x >= 0 && x < 2)) return bad("--p_hat = %g must lie in [0, 2)", x);
            o->p_hat = x;
        } else if (!strcmp(key, "--alpha")) {
            if (!(x >= 0)) return bad("--alpha = %g must be >= 0", x);
            o->alpha = x;
        } else {
            if (!(x >= 0 && x < 1)) return bad("--K = %g must lie in [0, 1)", x);
            o->kv[o->nk++] = x;
        }
    }
    if (o->alpha == 0 && o->p_hat == 0) return bad("--alpha must be > 0 when p_hat = 0");
    return 0;
}

static int run(const opts *o)
{
    tp_theory_onset on;
    int rc = tp_theory_onset_compute(o->p_hat, o->alpha, &on);
    if (rc) {
        fprintf(stderr, "tubepath theory: %s\n", tp_error_msg());
        return rc == TP_ERR_INPUT ? 2 : 1;
    }
    long np = o->nk + o->ncurve;
    tp_theory_point *pt = tp_malloc(sizeof *pt * (size_t)(np > 0 ? np : 1));
    if (!pt) { fprintf(stderr, "tubepath theory: %s\n", tp_error_msg()); return 1; }
    for (long i = 0; i < np && !rc; i++) {
        long j = i - o->nk;
        double K = i < o->nk ? o->kv[i]
                 : j == o->ncurve - 1 ? o->k1
                 : o->k0 + (o->k1 - o->k0) * (double)j / (double)(o->ncurve - 1);
        rc = tp_theory_point_compute(&on, K, &pt[i]);
    }
    int out;
    if (rc) {
        fprintf(stderr, "tubepath theory: %s\n", tp_error_msg());
        out = rc == TP_ERR_INPUT ? 2 : 1;
    } else if (o->json) {
        out = print_json(&on, pt, np);
    } else {
        print_table(&on, pt, np);
        out = 0;
    }
    free(pt);
    if (fflush(stdout) != 0) { fprintf(stderr, "tubepath theory: write error on stdout\n"); return 1; }
    return out;
}

int tp_cmd_theory(int argc, char **argv)
{
    opts o = { .p_hat = 0.026, .alpha = 0.00245 };
    o.kv = tp_malloc(sizeof(double) * (size_t)(argc > 0 ? argc : 1));
    if (!o.kv) { fprintf(stderr, "tubepath theory: %s\n", tp_error_msg()); return 1; }
    int rc = parse_args(argc, argv, &o);
    rc = rc == 1 ? 0 : rc == 2 ? 2 : run(&o);
    free(o.kv);
    return rc;
}
