/* checkpoint.c - the writers of checkpoint.h (the checkpoint pair, the
 * saved case) and the stop signals. The readers, and the format they check,
 * are in resume_read.c, apart from the solver so that they can be fuzzed
 * alone; the checksum is theirs and shared with the writer here.
 *
 * Failure modes: I/O errors are TP_ERR_IO naming the file (both files are
 * written atomically, so a failed write leaves the previous pair); out of
 * memory building the .json is TP_ERR_NOMEM.
 */
#include "run/checkpoint.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* resume_read.c: FNV-1a 64 over three arrays of nbytes each. */

volatile int tp_stop_signal = 0;

static void on_signal(int sig) { tp_stop_signal = sig; }

void tp_install_signal_handlers(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
}

typedef struct { const double *v[3]; size_t n; } bin_ctx;

static int fill_bin(FILE *f, void *ctx)
{
    bin_ctx *b = ctx;
    const char magic[8] = "TPCKPT1";
    unsigned long long n = b->n;
    if (fwrite(magic, 1, 8, f) != 8 || fwrite(&n, sizeof n, 1, f) != 1) goto fail;
    for (int k = 0; k < 3; k++)
        if (fwrite(b->v[k], sizeof(double), b->n, f) != b->n) goto fail;
    return TP_OK;
fail:
    tp_error_set(TP_ERR_IO, "checkpoint.bin: write failed: %s", strerror(errno));
    return TP_ERR_IO;
}

/* The slot the run directory's checkpoint.json names (0 when there is none,
 * or it names no slot: the next write then goes to slot 1). */
static int current_slot(tp_run *r)
{
    char p[1200];
    if (tp_run_path(r, "checkpoint.json", p, sizeof p)) { tp_error_clear(); return 0; }
    FILE *f = fopen(p, "r");
    if (!f) return 0;
    char buf[512];
    int slot = 0;
    size_t k = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[k] = 0;
    if (strstr(buf, "\"checkpoint.1.bin\"")) slot = 1;
    return slot;
}

/* A double as 17 significant digits, which strtod (cJSON's reader) reads
 * back as the same double. cJSON_AddNumberToObject does not promise that:
 * cJSON 1.7.15 prints 15 digits whenever they read back within DBL_EPSILON
 * relative, not necessarily to the same double. A checkpoint's lam of
 * 0.34957874181795096 came back as 0.349578741817951, 5e-17 away, and the
 * resumed run's next corrector, next to a singular H, took three
 * iterations more than the uninterrupted run's (test_resume). A value that
 * is not finite becomes null, which the reader refuses. */
static cJSON *exact_number(double v)
{
    if (!isfinite(v)) return cJSON_CreateNull();
    char b[32];
    snprintf(b, sizeof b, "%.17g", v);
    return cJSON_CreateRaw(b);
}
static void add_exact(cJSON *j, const char *key, double v) { cJSON_AddItemToObject(j, key, exact_number(v)); }

/* checkpoint.json (if any) copied to checkpoint.prev.json, atomically
 * (checkpoint.h). A copy rather than a link: any file system takes it, and
 * the .json is small beside the .bin. */
static int keep_previous(tp_run *r)
{
    char cur[1200], prev[1200];
    int rc = tp_run_path(r, "checkpoint.json", cur, sizeof cur);
    if (!rc) rc = tp_run_path(r, TP_CKPT_PREV, prev, sizeof prev);
    if (rc) return rc;
    if (access(cur, F_OK) != 0) return TP_OK; /* the run's first checkpoint */
    size_t n;
    char *b = tp_ckpt_slurp(cur, &n);
    if (!b) return tp_error_code();
    rc = tp_write_text_atomic(prev, b);
    free(b);
    return rc;
}

int tp_ckpt_write(tp_run *r, const tp_ckpt *ck, const double *x, const double *tx, const double *warm)
{
    const size_t n = 3 * (size_t)r->mesh->nv;
    char p[1200];
    double t0 = tp_wtime();
    bin_ctx b = { { x, tx, warm }, n };
    /* Two slots: the new state goes to the one the current checkpoint.json
     * does not name, and only then does the .json switch to it (one atomic
     * rename). A kill at any moment leaves the last complete pair intact. */
    if (r->ckpt_slot < 0) r->ckpt_slot = current_slot(r);
    const int slot = !r->ckpt_slot;
    const char *bin = slot ? "checkpoint.1.bin" : "checkpoint.0.bin";
    int rc = keep_previous(r);
    if (!rc) rc = tp_run_path(r, bin, p, sizeof p);
    if (!rc) rc = tp_write_atomic(p, fill_bin, &b);
    if (rc) return rc;
    const void *const part[3] = { x, tx, warm };
    unsigned long long h = tp_ckpt_hash(part, sizeof(double) * n);
    char hs[32];
    snprintf(hs, sizeof hs, "%016llx", h);
    cJSON *j = cJSON_CreateObject();
    cJSON_AddNumberToObject(j, "version", 1);
    cJSON_AddStringToObject(j, "bin_checksum", hs);
    cJSON_AddStringToObject(j, "bin", bin);
    cJSON_AddNumberToObject(j, "nv", r->mesh->nv);
    cJSON_AddNumberToObject(j, "step", ck->step);
    cJSON_AddNumberToObject(j, "branch", ck->branch);
    cJSON_AddNumberToObject(j, "nevent", ck->nevent);
    cJSON_AddNumberToObject(j, "nfirst", ck->nfirst);
    cJSON_AddNumberToObject(j, "nrows", (double)ck->nrows);
    cJSON_AddStringToObject(j, "label", ck->label);
    add_exact(j, "lam", ck->lam);
    add_exact(j, "tl", ck->tl);
    add_exact(j, "w", ck->w);
    add_exact(j, "ds", ck->ds);
    add_exact(j, "ds_cap", ck->ds_cap);
    add_exact(j, "last_lambda", ck->last_lambda);
    add_exact(j, "R_p", ck->R_p);
    add_exact(j, "L_p", ck->L_p);
    add_exact(j, "p", ck->p);
    cJSON_AddNumberToObject(j, "terms", ck->terms);
    if (r->H) { /* base and dir are integers, k a power of 2: all exact */
        tp_hess_memory hm;
        tp_hess_memory_get(r->H, &hm);
        cJSON *fm = cJSON_AddObjectToObject(j, "factor_memory");
        cJSON *ls = cJSON_AddArrayToObject(fm, "lifts");
        for (int l = 0; l < hm.nlift; l++) {
            cJSON *t = cJSON_CreateArray();
            cJSON_AddItemToArray(t, cJSON_CreateNumber(hm.base[l]));
            cJSON_AddItemToArray(t, cJSON_CreateNumber(hm.dir[l]));
            cJSON_AddItemToArray(t, exact_number(hm.k[l]));
            cJSON_AddItemToArray(ls, t);
        }
        cJSON_AddNumberToObject(fm, "fell_back", hm.fell_back);
    }
    cJSON_AddItemToObject(j, "summary", cJSON_Duplicate(r->summary, 1));
    char *s = cJSON_Print(j);
    cJSON_Delete(j);
    if (!s) { tp_error_set(TP_ERR_NOMEM, "checkpoint.json: out of memory"); return TP_ERR_NOMEM; }
    rc = tp_run_path(r, "checkpoint.json", p, sizeof p);
    if (!rc) rc = tp_write_text_atomic(p, s);
    if (!rc) r->ckpt_slot = slot;
    free(s);
    tp_count("checkpoint.writes", 1);
    tp_time_add("checkpoint", tp_wtime() - t0);
    return rc;
}

int tp_case_json_write(tp_run *r, const tp_case *c)
{
    cJSON *j = cJSON_CreateObject();
    cJSON_AddStringToObject(j, "name", c->name);
    cJSON_AddStringToObject(j, "source", c->source);
    tp_case_to_json(c, cJSON_AddObjectToObject(j, "keys"));
    char *s = cJSON_Print(j);
    cJSON_Delete(j);
    if (!s) { tp_error_set(TP_ERR_NOMEM, "case.json: out of memory"); return TP_ERR_NOMEM; }
    char p[1200];
    int rc = tp_run_path(r, "case.json", p, sizeof p);
    if (!rc) rc = tp_write_text_atomic(p, s);
    free(s);
    return rc;
}

int tp_case_json_resumed(tp_run *r, int step, double theta_deg, const void *saved_summary)
{
    cJSON *hist = cJSON_Duplicate(cJSON_GetObjectItem(saved_summary, "resumes"), 1);
    if (!cJSON_IsArray(hist)) { cJSON_Delete(hist); hist = cJSON_CreateArray(); }
    /* The case as case.json holds it: r->cs less the resume's own output.dir. */
    tp_case now = r->cs;
    memcpy(now.outdir, r->resumed_from.outdir, sizeof now.outdir);
    cJSON *was = cJSON_CreateObject(), *set = cJSON_CreateObject();
    cJSON *a = cJSON_CreateObject(), *b = cJSON_CreateObject(), *it;
    tp_case_to_json(&r->resumed_from, a);
    tp_case_to_json(&now, b);
    cJSON_ArrayForEach(it, b) {
        const cJSON *old = cJSON_GetObjectItem(a, it->string);
        if (old && cJSON_Compare(old, it, 1)) continue;
        cJSON_AddItemToObject(set, it->string, cJSON_Duplicate(it, 1));
        if (old) cJSON_AddItemToObject(was, it->string, cJSON_Duplicate(old, 1));
        char *o = old ? cJSON_PrintUnformatted(old) : NULL, *v = cJSON_PrintUnformatted(it);
        tp_log(1, "tubepath: resume: %s %s -> %s\n", it->string, o ? o : "?", v ? v : "?");
        free(o);
        free(v);
    }
    cJSON_Delete(a);
    cJSON_Delete(b);
    int rc = TP_OK;
    if (cJSON_GetArraySize(set) > 0) {
        cJSON *e = cJSON_CreateObject();
        cJSON_AddNumberToObject(e, "step", step);
        cJSON_AddNumberToObject(e, "theta_deg", theta_deg);
        cJSON_AddItemToObject(e, "set", set);
        cJSON_AddItemToObject(e, "was", was);
        cJSON_AddItemToArray(hist, e);
        set = was = NULL;
        rc = tp_case_json_write(r, &now);
    } else if (r->flags.nsets > 0) {
        tp_log(1, "tubepath: resume: --set changed no key (the values are those of case.json)\n");
    }
    cJSON_Delete(set);
    cJSON_Delete(was);
    if (cJSON_GetArraySize(hist) > 0) cJSON_AddItemToObject(r->summary, "resumes", hist);
    else cJSON_Delete(hist);
    return rc;
}
