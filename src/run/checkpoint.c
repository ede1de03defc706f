/* checkpoint.c - checkpoints, the saved case, signals (checkpoint.h). */
#include "run/checkpoint.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>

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

/* FNV-1a over bytes: detects a .bin that does not belong to its .json. */
static unsigned long long fnv(const void *p, size_t n, unsigned long long h)
{
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++) { h ^= b[i]; h *= 1099511628211ull; }
    return h;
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

int tp_ckpt_write(tp_run *r, const tp_ckpt *ck, const double *x, const double *tx, const double *warm)
{
    const size_t n = 3 * (size_t)r->mesh->nv;
    char p[1200];
    double t0 = tp_wtime();
    bin_ctx b = { { x, tx, warm }, n };
    int rc = tp_run_path(r, "checkpoint.bin", p, sizeof p);
    if (!rc) rc = tp_write_atomic(p, fill_bin, &b);
    if (rc) return rc;
    unsigned long long h = 1469598103934665603ull;
    for (int k = 0; k < 3; k++) h = fnv(b.v[k], sizeof(double) * n, h);
    char hs[32];
    snprintf(hs, sizeof hs, "%016llx", h);
    cJSON *j = cJSON_CreateObject();
    cJSON_AddNumberToObject(j, "version", 1);
    cJSON_AddStringToObject(j, "bin_checksum", hs);
    cJSON_AddNumberToObject(j, "nv", r->mesh->nv);
    cJSON_AddNumberToObject(j, "step", ck->step);
    cJSON_AddNumberToObject(j, "branch", ck->branch);
    cJSON_AddNumberToObject(j, "nevent", ck->nevent);
    cJSON_AddNumberToObject(j, "nfirst", ck->nfirst);
    cJSON_AddNumberToObject(j, "nrows", (double)ck->nrows);
    cJSON_AddStringToObject(j, "label", ck->label);
    cJSON_AddNumberToObject(j, "lam", ck->lam);
    cJSON_AddNumberToObject(j, "tl", ck->tl);
    cJSON_AddNumberToObject(j, "w", ck->w);
    cJSON_AddNumberToObject(j, "ds", ck->ds);
    cJSON_AddNumberToObject(j, "last_lambda", ck->last_lambda);
    cJSON_AddNumberToObject(j, "R_p", ck->R_p);
    cJSON_AddNumberToObject(j, "L_p", ck->L_p);
    cJSON_AddNumberToObject(j, "p", ck->p);
    cJSON_AddNumberToObject(j, "terms", ck->terms);
    cJSON_AddItemToObject(j, "summary", cJSON_Duplicate(r->summary, 1));
    char *s = cJSON_Print(j);
    cJSON_Delete(j);
    if (!s) { tp_error_set(TP_ERR_NOMEM, "checkpoint.json: out of memory"); return TP_ERR_NOMEM; }
    rc = tp_run_path(r, "checkpoint.json", p, sizeof p);
    if (!rc) rc = tp_write_text_atomic(p, s);
    free(s);
    tp_count("checkpoint.writes", 1);
    tp_time_add("checkpoint", tp_wtime() - t0);
    return rc;
}

static char *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f) { tp_error_set(TP_ERR_INPUT, "%s: cannot open: %s", path, strerror(errno)); return NULL; }
    size_t cap = 1 << 16, n = 0;
    char *b = malloc(cap);
    for (size_t k; b && (k = fread(b + n, 1, cap - n - 1, f)) > 0;) {
        n += k;
        if (n + 1 == cap) { char *nb = realloc(b, cap *= 2); if (!nb) { free(b); b = NULL; } else b = nb; }
    }
    fclose(f);
    if (!b) { tp_error_set(TP_ERR_NOMEM, "%s: out of memory", path); return NULL; }
    b[n] = 0;
    *len = n;
    return b;
}

static int num(const cJSON *j, const char *key, const char *path, double *v)
{
    const cJSON *it = cJSON_GetObjectItem(j, key);
    if (!cJSON_IsNumber(it) || !isfinite(it->valuedouble)) {
        tp_error_set(TP_ERR_INPUT, "%s: key '%s' missing or not a finite number", path, key);
        return TP_ERR_INPUT;
    }
    *v = it->valuedouble;
    return TP_OK;
}

int tp_ckpt_read(const char *dir, int nv, tp_ckpt *ck, double *x, double *tx, double *warm, void **summary)
{
    char pj[1200], pb[1200];
    snprintf(pj, sizeof pj, "%s/checkpoint.json", dir);
    snprintf(pb, sizeof pb, "%s/checkpoint.bin", dir);
    size_t lj, lb;
    char *sj = slurp(pj, &lj);
    if (!sj) return tp_error_code();
    cJSON *j = cJSON_Parse(sj);
    free(sj);
    if (!j) { tp_error_set(TP_ERR_INPUT, "%s: not valid JSON", pj); return TP_ERR_INPUT; }
    int rc = TP_OK;
    double v[17];
    static const char *const keys[] = { "nv", "step", "branch", "nevent", "nfirst", "nrows", "lam", "tl", "w",
                                        "ds", "last_lambda", "R_p", "L_p", "p", "terms", "version" };
    for (int k = 0; k < 16 && !rc; k++) rc = num(j, keys[k], pj, &v[k]);
    const cJSON *lab = cJSON_GetObjectItem(j, "label"), *hs = cJSON_GetObjectItem(j, "bin_checksum");
    cJSON *sum = cJSON_GetObjectItem(j, "summary");
    if (!rc && (!cJSON_IsString(lab) || !cJSON_IsString(hs) || !cJSON_IsObject(sum))) {
        tp_error_set(TP_ERR_INPUT, "%s: label, bin_checksum or summary missing", pj);
        rc = TP_ERR_INPUT;
    }
    if (!rc && ((int)v[0] != nv || v[15] != 1)) {
        tp_error_set(TP_ERR_INPUT, "%s: checkpoint of %d vertices (version %g), this mesh has %d", pj, (int)v[0],
                     v[15], nv);
        rc = TP_ERR_INPUT;
    }
    char *sb = rc ? NULL : slurp(pb, &lb);
    const size_t n = 3 * (size_t)nv;
    if (!rc && !sb) rc = tp_error_code();
    if (!rc && (lb != 16 + 3 * n * sizeof(double) || memcmp(sb, "TPCKPT1", 8) != 0)) {
        tp_error_set(TP_ERR_INPUT, "%s: truncated or not a checkpoint (%zu bytes)", pb, lb);
        rc = TP_ERR_INPUT;
    }
    if (!rc) {
        const double *d = (const double *)(sb + 16);
        unsigned long long h = fnv(d, 3 * n * sizeof(double), 1469598103934665603ull);
        char hx[32];
        snprintf(hx, sizeof hx, "%016llx", h);
        if (strcmp(hx, hs->valuestring) != 0) {
            tp_error_set(TP_ERR_INPUT, "%s does not belong to %s (checksum %s, expected %s)", pb, pj, hx, hs->valuestring);
            rc = TP_ERR_INPUT;
        } else {
            memcpy(x, d, sizeof(double) * n);
            memcpy(tx, d + n, sizeof(double) * n);
            memcpy(warm, d + 2 * n, sizeof(double) * n);
        }
    }
    free(sb);
    if (!rc) {
        ck->step = (int)v[1]; ck->branch = (int)v[2]; ck->nevent = (int)v[3]; ck->nfirst = (int)v[4];
        ck->nrows = (long)v[5]; ck->lam = v[6]; ck->tl = v[7]; ck->w = v[8]; ck->ds = v[9];
        ck->last_lambda = v[10]; ck->R_p = v[11]; ck->L_p = v[12]; ck->p = v[13]; ck->terms = (unsigned)v[14];
        snprintf(ck->label, sizeof ck->label, "%s", lab->valuestring);
        *summary = cJSON_DetachItemFromObject(j, "summary");
    }
    cJSON_Delete(j);
    return rc;
}

int tp_case_json_write(tp_run *r)
{
    cJSON *j = cJSON_CreateObject();
    cJSON_AddStringToObject(j, "name", r->cs.name);
    cJSON_AddStringToObject(j, "source", r->cs.source);
    tp_case_to_json(&r->cs, cJSON_AddObjectToObject(j, "keys"));
    char *s = cJSON_Print(j);
    cJSON_Delete(j);
    if (!s) { tp_error_set(TP_ERR_NOMEM, "case.json: out of memory"); return TP_ERR_NOMEM; }
    char p[1200];
    int rc = tp_run_path(r, "case.json", p, sizeof p);
    if (!rc) rc = tp_write_text_atomic(p, s);
    free(s);
    return rc;
}

int tp_case_json_read(const char *dir, tp_case *c)
{
    char p[1200];
    snprintf(p, sizeof p, "%s/case.json", dir);
    size_t n;
    char *s = slurp(p, &n);
    if (!s) return tp_error_code();
    cJSON *j = cJSON_Parse(s);
    free(s);
    const cJSON *keys = j ? cJSON_GetObjectItem(j, "keys") : NULL, *name = j ? cJSON_GetObjectItem(j, "name") : NULL;
    if (!cJSON_IsObject(keys) || !cJSON_IsString(name)) {
        cJSON_Delete(j);
        tp_error_set(TP_ERR_INPUT, "%s: not a tubepath case.json (no keys/name)", p);
        return TP_ERR_INPUT;
    }
    tp_case_defaults(c);
    int rc = TP_OK;
    const cJSON *it;
    cJSON_ArrayForEach(it, keys) {
        char a[1400];
        if (cJSON_IsBool(it)) snprintf(a, sizeof a, "%s=%s", it->string, cJSON_IsTrue(it) ? "true" : "false");
        else if (cJSON_IsNumber(it)) snprintf(a, sizeof a, "%s=%.17g", it->string, it->valuedouble);
        else if (cJSON_IsString(it)) snprintf(a, sizeof a, "%s=%s", it->string, it->valuestring);
        else { tp_error_set(TP_ERR_INPUT, "%s: key '%s' has no value", p, it->string); rc = TP_ERR_INPUT; break; }
        if ((rc = tp_case_set(c, a)) != TP_OK) break;
    }
    if (!rc) snprintf(c->name, sizeof c->name, "%s", name->valuestring);
    cJSON_Delete(j);
    return rc;
}

int tp_csv_truncate(const char *path, long nrows)
{
    size_t n;
    char *s = slurp(path, &n);
    if (!s) return tp_error_code();
    long lines = 0;
    size_t cut = 0;
    for (size_t i = 0; i < n && !cut; i++)
        if (s[i] == '\n' && ++lines == nrows + 1) cut = i + 1;
    if (!cut) { /* fewer rows than the checkpoint saw: the file was damaged */
        free(s);
        tp_error_set(TP_ERR_INPUT, "%s: holds %ld complete rows, the checkpoint saw %ld", path, lines - 1, nrows);
        return TP_ERR_INPUT;
    }
    s[cut - 1] = 0; /* tp_write_text_atomic ends the text with its newline */
    int rc = tp_write_text_atomic(path, s);
    free(s);
    return rc;
}
