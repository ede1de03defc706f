/* resume_read.c - the readers of `tubepath run --resume DIR` (checkpoint.h):
 * the checkpoint pair, the saved case, and the cut of branch.csv back to
 * the rows the checkpoint had seen. They depend on core and io only (no
 * solver), so that the fuzz target fuzz/fuzz_ckpt.c links them alone.
 *
 * Checkpoint format (written by tp_ckpt_write, checkpoint.c):
 *   checkpoint.N.bin = "TPCKPT1\0", u64 n = 3 nv (native byte order), then
 *                     x, tx, warm: n doubles each; N = 0 or 1, the slot
 *                     named by the .json's "bin" (checkpoint.bin when the
 *                     .json has no "bin": runs written before the slots);
 *   checkpoint.json = scalars, "label", "summary" (an object) and
 *                     "bin_checksum": FNV-1a 64 of the 3 n doubles as 16
 *                     lowercase hex digits, tying the .json to its .bin.
 * Every scalar is checked against what it means before anything is
 * returned: the counters are integers >= 0 (a cast of an out-of-range
 * double is undefined behaviour), R_p, L_p, w, ds are > 0, terms is a mask
 * of the model's terms, the label is a short name safe to write into a CSV
 * row, and all 9 nv doubles of the .bin are finite (a NaN state must not
 * reach the solver as if it were a checkpoint).
 *
 * Failure modes: a missing, unreadable or malformed file is TP_ERR_INPUT
 * (TP_ERR_IO for a read error), the message naming the file and the key or
 * array at fault. On any error the outputs are left untouched: *ck, x, tx,
 * warm and *summary for tp_ckpt_read, the case for tp_case_json_read, the
 * file for tp_csv_truncate (whose rewrite is atomic).
 */
#include "run/checkpoint.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* FNV-1a 64 over the three arrays in turn. Not cryptographic: it only has to
 * tell a .bin from the one its .json was written with. Shared with the
 * writer (checkpoint.c), so that the two cannot drift apart. */
unsigned long long tp_ckpt_hash(const void *const part[3], size_t nbytes)
{
    unsigned long long h = 1469598103934665603ull;
    for (int k = 0; k < 3; k++) {
        const unsigned char *b = part[k];
        for (size_t i = 0; i < nbytes; i++) { h ^= b[i]; h *= 1099511628211ull; }
    }
    return h;
}

char *tp_ckpt_slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f) { tp_error_set(TP_ERR_INPUT, "%s: cannot open: %s", path, strerror(errno)); return NULL; }
    size_t cap = 1 << 16, n = 0;
    char *b = tp_malloc(cap);
    for (size_t k; b && (k = fread(b + n, 1, cap - n - 1, f)) > 0;) {
        n += k;
        if (n + 1 < cap) continue;
        char *nb = cap <= SIZE_MAX / 2 ? realloc(b, cap * 2) : NULL;
        if (!nb) tp_error_set(TP_ERR_NOMEM, "%s: out of memory after %zu bytes", path, n);
        if (!nb) free(b);
        b = nb;
        cap *= 2;
    }
    /* A directory opens but does not read (EISDIR): without this check it
     * would look like an empty file. */
    if (b && ferror(f)) {
        tp_error_set(TP_ERR_IO, "%s: read failed: %s", path, strerror(errno));
        free(b);
        b = NULL;
    }
    fclose(f);
    if (!b) return NULL;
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

/* v must be an integer in [0, max]: checked before any cast. */
static int count(double v, double max, const char *key, const char *path)
{
    if (v >= 0 && v <= max && v == floor(v)) return TP_OK;
    tp_error_set(TP_ERR_INPUT, "%s: '%s' = %.17g is not an integer in [0, %.17g]", path, key, v, max);
    return TP_ERR_INPUT;
}

/* The labels the bending loop writes ("fundamental", "b1", ...) are
 * identifiers; anything else (a comma, a quote, a newline) would break the
 * CSV rows the resumed run writes with it. */
static int label_ok(const char *s)
{
    size_t n = strlen(s);
    if (n == 0 || n >= sizeof ((tp_ckpt *)0)->label) return 0;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-'
              || c == '.'))
            return 0;
    }
    return 1;
}

enum { K_NV, K_STEP, K_BRANCH, K_NEVENT, K_NFIRST, K_NROWS, K_LAM, K_TL, K_W, K_DS, K_LAST_LAMBDA, K_RP, K_LP,
       K_P, K_TERMS, K_VERSION, K_N };

/* The scalars, label, checksum and summary of checkpoint.json. */
static int read_json_scalars(const cJSON *j, const char *pj, int nv, double v[K_N])
{
    static const char *const keys[K_N] = { "nv", "step", "branch", "nevent", "nfirst", "nrows", "lam", "tl", "w",
                                          "ds", "last_lambda", "R_p", "L_p", "p", "terms", "version" };
    int rc = TP_OK;
    for (int k = 0; k < K_N && !rc; k++) rc = num(j, keys[k], pj, &v[k]);
    if (rc) return rc;
    if (v[K_VERSION] != 1) {
        tp_error_set(TP_ERR_INPUT, "%s: checkpoint version %.17g, this program reads version 1", pj, v[K_VERSION]);
        return TP_ERR_INPUT;
    }
    if (v[K_NV] != nv) {
        tp_error_set(TP_ERR_INPUT, "%s: checkpoint of %.17g vertices, this mesh has %d", pj, v[K_NV], nv);
        return TP_ERR_INPUT;
    }
    /* Counters: the int and long fields of tp_ckpt (nrows within doubles'
     * exact integers, which is what the .json can hold anyway). */
    for (int k = K_STEP; k <= K_NROWS && !rc; k++) rc = count(v[k], k == K_NROWS ? 0x1p53 : 2147483647.0, keys[k], pj);
    if (!rc) rc = count(v[K_TERMS], (double)((1u << TP_NTERMS) - 1), keys[K_TERMS], pj);
    if (rc) return rc;
    /* The pressurized sizes are lengths; w (the arclength weight) and ds (the
     * next step) must be positive or the continuation would silently rebuild
     * them and no longer repeat the uninterrupted run. */
    static const int positive[] = { K_W, K_DS, K_RP, K_LP };
    for (size_t i = 0; i < sizeof positive / sizeof *positive; i++)
        if (!(v[positive[i]] > 0)) {
            tp_error_set(TP_ERR_INPUT, "%s: '%s' = %.17g must be > 0", pj, keys[positive[i]], v[positive[i]]);
            return TP_ERR_INPUT;
        }
    const cJSON *lab = cJSON_GetObjectItem(j, "label"), *hs = cJSON_GetObjectItem(j, "bin_checksum");
    if (!cJSON_IsString(lab) || !cJSON_IsString(hs) || !cJSON_IsObject(cJSON_GetObjectItem(j, "summary"))) {
        tp_error_set(TP_ERR_INPUT, "%s: label, bin_checksum or summary missing", pj);
        return TP_ERR_INPUT;
    }
    if (!label_ok(lab->valuestring)) {
        tp_error_set(TP_ERR_INPUT, "%s: label \"%.40s\" is not 1 to 31 characters of [A-Za-z0-9_.-]", pj,
                     lab->valuestring);
        return TP_ERR_INPUT;
    }
    return TP_OK;
}

/* "ds_cap" (optional; absent in checkpoints older than the step control's
 * memory, arclength.c: 0, no cap): a finite number >= 0. */
static int read_ds_cap(const cJSON *j, const char *pj, double *ds_cap)
{
    *ds_cap = 0;
    if (!cJSON_GetObjectItem(j, "ds_cap")) return TP_OK;
    int rc = num(j, "ds_cap", pj, ds_cap);
    if (!rc && !(*ds_cap >= 0)) {
        tp_error_set(TP_ERR_INPUT, "%s: 'ds_cap' = %.17g must be >= 0", pj, *ds_cap);
        rc = TP_ERR_INPUT;
    }
    return rc;
}

/* "factor_memory" (optional): {"lifts": [[base, dir, k], ...], "fell_back":
 * 0|1}, integers where they must be; tp_hess_memory_set checks the values
 * against the Hessian (bend.c). The "lu_back" that checkpoints carried
 * while UMFPACK's LU was a fallback is ignored: the LU is gone. */
static int read_factor_memory(const cJSON *j, const char *pj, tp_hess_memory *hm)
{
    memset(hm, 0, sizeof *hm);
    const cJSON *fm = cJSON_GetObjectItem(j, "factor_memory");
    if (!fm) return TP_OK;
    const cJSON *ls = cJSON_GetObjectItem(fm, "lifts"), *fb = cJSON_GetObjectItem(fm, "fell_back");
    const int n = cJSON_IsArray(ls) ? cJSON_GetArraySize(ls) : -1;
    if (!cJSON_IsObject(fm) || n < 0 || n > TP_HESS_MEMORY_LIFTS || !cJSON_IsNumber(fb) ||
        (fb->valuedouble != 0 && fb->valuedouble != 1)) {
        tp_error_set(TP_ERR_INPUT, "%s: 'factor_memory' must hold 'lifts' (at most %d) and 'fell_back' (0 or 1)", pj,
                     TP_HESS_MEMORY_LIFTS);
        return TP_ERR_INPUT;
    }
    for (int l = 0; l < n; l++) {
        const cJSON *t = cJSON_GetArrayItem(ls, l);
        double v[3] = { -1, -1, -1 };
        for (int q = 0; q < 3 && cJSON_IsArray(t) && cJSON_GetArraySize(t) == 3; q++) {
            const cJSON *e = cJSON_GetArrayItem(t, q);
            if (cJSON_IsNumber(e)) v[q] = e->valuedouble;
        }
        if (!(v[0] >= 0 && v[0] < 2147483647.0 && v[0] == floor(v[0]) && (v[1] == 0 || v[1] == 1 || v[1] == 2) &&
              v[2] > 0 && isfinite(v[2]))) {
            tp_error_set(TP_ERR_INPUT, "%s: 'factor_memory' lift %d must be [base, dir, k] with an integer base >= 0, "
                         "dir 0, 1 or 2 and a finite k > 0", pj, l);
            return TP_ERR_INPUT;
        }
        hm->base[l] = (int)v[0];
        hm->dir[l] = (int)v[1];
        hm->k[l] = v[2];
    }
    hm->nlift = n;
    hm->fell_back = (int)fb->valuedouble;
    return TP_OK;
}

/* checkpoint.bin: size, magic, count, checksum, then every double finite.
 * Reads through memcpy: the payload is bytes, not an array of doubles. */
static int check_bin(const char *sb, size_t lb, size_t n, const char *pb, const char *pj, const char *checksum)
{
    static const char *const what[3] = { "x", "tangent", "warm start" };
    unsigned long long n_file = 0;
    if (lb != 16 + 3 * n * sizeof(double) || memcmp(sb, "TPCKPT1", 8) != 0) {
        tp_error_set(TP_ERR_INPUT, "%s: truncated or not a checkpoint (%zu bytes, expected %zu)", pb, lb,
                     16 + 3 * n * sizeof(double));
        return TP_ERR_INPUT;
    }
    memcpy(&n_file, sb + 8, sizeof n_file);
    if (n_file != n) {
        tp_error_set(TP_ERR_INPUT, "%s: header says %llu values per array, expected %zu", pb, n_file, n);
        return TP_ERR_INPUT;
    }
    const char *d = sb + 16;
    const void *const part[3] = { d, d + n * sizeof(double), d + 2 * n * sizeof(double) };
    char hx[32];
    snprintf(hx, sizeof hx, "%016llx", tp_ckpt_hash(part, n * sizeof(double)));
    if (strcmp(hx, checksum) != 0) {
        tp_error_set(TP_ERR_INPUT, "%s does not belong to %s (checksum %s, expected %.40s)", pb, pj, hx, checksum);
        return TP_ERR_INPUT;
    }
    for (size_t i = 0; i < 3 * n; i++) {
        double t;
        memcpy(&t, d + i * sizeof t, sizeof t);
        if (!isfinite(t)) {
            tp_error_set(TP_ERR_INPUT, "%s: %s[%zu] is %g", pb, what[i / n], i % n, t);
            return TP_ERR_INPUT;
        }
    }
    return TP_OK;
}

int tp_ckpt_read(const char *dir, int nv, tp_ckpt *ck, double *x, double *tx, double *warm, void **summary)
{
    return tp_ckpt_read_from(dir, "checkpoint.json", nv, ck, x, tx, warm, summary);
}

int tp_ckpt_read_from(const char *dir, const char *json, int nv, tp_ckpt *ck, double *x, double *tx, double *warm,
                      void **summary)
{
    if (nv < 1) {
        tp_error_set(TP_ERR_INTERNAL, "tp_ckpt_read: mesh of %d vertices", nv);
        return TP_ERR_INTERNAL;
    }
    char pj[1200], pb[1200];
    snprintf(pj, sizeof pj, "%s/%s", dir, json);
    snprintf(pb, sizeof pb, "%s/checkpoint.bin", dir);
    size_t lj, lb = 0;
    char *sj = tp_ckpt_slurp(pj, &lj);
    if (!sj) return tp_error_code();
    cJSON *j = cJSON_ParseWithLength(sj, lj);
    free(sj);
    if (!j) { tp_error_set(TP_ERR_INPUT, "%s: not valid JSON", pj); return TP_ERR_INPUT; }
    double v[K_N], ds_cap = 0;
    tp_hess_memory hm;
    int rc = read_json_scalars(j, pj, nv, v);
    if (!rc) rc = read_ds_cap(j, pj, &ds_cap);
    if (!rc) rc = read_factor_memory(j, pj, &hm);
    /* The .bin the .json belongs to: "bin" names one of the two slots the
     * writer alternates between (absent: the single file of older runs). */
    const cJSON *bn = cJSON_GetObjectItem(j, "bin");
    if (!rc && bn) {
        if (!cJSON_IsString(bn) || (strcmp(bn->valuestring, "checkpoint.0.bin") && strcmp(bn->valuestring, "checkpoint.1.bin"))) {
            tp_error_set(TP_ERR_INPUT, "%s: key 'bin' must be \"checkpoint.0.bin\" or \"checkpoint.1.bin\"", pj);
            rc = TP_ERR_INPUT;
        } else {
            snprintf(pb, sizeof pb, "%s/%s", dir, bn->valuestring);
        }
    }
    const size_t n = 3 * (size_t)nv;
    char *sb = rc ? NULL : tp_ckpt_slurp(pb, &lb);
    if (!rc && !sb) rc = tp_error_code();
    if (!rc) rc = check_bin(sb, lb, n, pb, pj, cJSON_GetObjectItem(j, "bin_checksum")->valuestring);
    if (!rc) {
        const char *d = sb + 16;
        memcpy(x, d, sizeof(double) * n);
        memcpy(tx, d + sizeof(double) * n, sizeof(double) * n);
        memcpy(warm, d + 2 * sizeof(double) * n, sizeof(double) * n);
        ck->step = (int)v[K_STEP];
        ck->branch = (int)v[K_BRANCH];
        ck->nevent = (int)v[K_NEVENT];
        ck->nfirst = (int)v[K_NFIRST];
        ck->nrows = (long)v[K_NROWS];
        ck->lam = v[K_LAM];
        ck->tl = v[K_TL];
        ck->w = v[K_W];
        ck->ds = v[K_DS];
        ck->ds_cap = ds_cap;
        ck->last_lambda = v[K_LAST_LAMBDA];
        ck->R_p = v[K_RP];
        ck->L_p = v[K_LP];
        ck->p = v[K_P];
        ck->terms = (unsigned)v[K_TERMS];
        ck->hm = hm;
        snprintf(ck->label, sizeof ck->label, "%s", cJSON_GetObjectItem(j, "label")->valuestring);
        *summary = cJSON_DetachItemFromObject(j, "summary");
    }
    free(sb);
    cJSON_Delete(j);
    return rc;
}

/* One member of "keys" as the --set assignment it was written from. */
static int assignment(const cJSON *it, const char *path, char *a, size_t na)
{
    /* tp_case_set splits at the first '=': a key holding one would be read
     * as another key with a different value. */
    if (!it->string[0] || strchr(it->string, '=')) {
        tp_error_set(TP_ERR_INPUT, "%s: key '%.60s' is not a key name", path, it->string);
        return TP_ERR_INPUT;
    }
    int k;
    if (cJSON_IsBool(it)) k = snprintf(a, na, "%s=%s", it->string, cJSON_IsTrue(it) ? "true" : "false");
    else if (cJSON_IsNumber(it)) k = snprintf(a, na, "%s=%.17g", it->string, it->valuedouble);
    else if (cJSON_IsString(it)) k = snprintf(a, na, "%s=%s", it->string, it->valuestring);
    else {
        tp_error_set(TP_ERR_INPUT, "%s: key '%.60s' has no value", path, it->string);
        return TP_ERR_INPUT;
    }
    /* A cut value would be a different, possibly valid, value. */
    if (k < 0 || (size_t)k >= na) {
        tp_error_set(TP_ERR_INPUT, "%s: key '%.60s': value too long", path, it->string);
        return TP_ERR_INPUT;
    }
    return TP_OK;
}

int tp_case_json_read(const char *dir, tp_case *c)
{
    char p[1200];
    snprintf(p, sizeof p, "%s/case.json", dir);
    size_t n;
    char *s = tp_ckpt_slurp(p, &n);
    if (!s) return tp_error_code();
    cJSON *j = cJSON_ParseWithLength(s, n);
    free(s);
    const cJSON *keys = cJSON_GetObjectItem(j, "keys"), *name = cJSON_GetObjectItem(j, "name");
    if (!cJSON_IsObject(keys) || !cJSON_IsString(name)) {
        cJSON_Delete(j);
        tp_error_set(TP_ERR_INPUT, "%s: not a tubepath case.json (no keys/name)", p);
        return TP_ERR_INPUT;
    }
    /* Built in a copy, committed on success: the caller's case is whole or
     * untouched. */
    tp_case t;
    tp_case_defaults(&t);
    int rc = TP_OK;
    if (strlen(name->valuestring) >= sizeof t.name) {
        tp_error_set(TP_ERR_INPUT, "%s: name longer than %zu characters", p, sizeof t.name - 1);
        rc = TP_ERR_INPUT;
    }
    const cJSON *it;
    cJSON_ArrayForEach(it, keys) {
        char a[1400];
        if (rc || (rc = assignment(it, p, a, sizeof a)) != TP_OK) break;
        if ((rc = tp_case_set(&t, a)) != TP_OK) {
            char why[512];
            snprintf(why, sizeof why, "%s", tp_error_msg());
            tp_error_set(rc, "%s: %s", p, why);
            break;
        }
    }
    if (!rc) {
        snprintf(t.name, sizeof t.name, "%s", name->valuestring);
        memcpy(c, &t, sizeof t);
    }
    cJSON_Delete(j);
    return rc;
}

typedef struct { const char *s; size_t n; } prefix;

static int fill_prefix(FILE *f, void *ctx)
{
    const prefix *q = ctx;
    if (fwrite(q->s, 1, q->n, f) != q->n) {
        tp_error_set(TP_ERR_IO, "write failed: %s", strerror(errno));
        return TP_ERR_IO;
    }
    return TP_OK;
}

int tp_csv_truncate(const char *path, long nrows)
{
    if (nrows < 0) {
        tp_error_set(TP_ERR_INTERNAL, "%s: cannot keep %ld rows", path, nrows);
        return TP_ERR_INTERNAL;
    }
    size_t n;
    char *s = tp_ckpt_slurp(path, &n);
    if (!s) return tp_error_code();
    long lines = 0;
    size_t cut = 0;
    for (size_t i = 0; i < n && !cut; i++)
        if (s[i] == '\n' && lines++ == nrows) cut = i + 1;
    if (!cut) { /* fewer rows than the checkpoint saw: the file was damaged */
        free(s);
        tp_error_set(TP_ERR_INPUT, "%s: holds %ld complete rows, the checkpoint saw %ld", path,
                     lines > 0 ? lines - 1 : 0, nrows);
        return TP_ERR_INPUT;
    }
    /* The bytes as they are (a text copy would stop at a NUL byte). */
    prefix q = { s, cut };
    int rc = tp_write_atomic(path, fill_prefix, &q);
    free(s);
    return rc;
}

int tp_events_read(const char *path, int nevent, void **events)
{
    if (nevent < 0) {
        tp_error_set(TP_ERR_INPUT, "%s: the checkpoint counts %d events", path, nevent);
        return TP_ERR_INPUT;
    }
    size_t n;
    char *sj = tp_ckpt_slurp(path, &n);
    if (!sj) return tp_error_code();
    cJSON *j = cJSON_ParseWithLength(sj, n);
    free(sj);
    int rc = TP_OK;
    if (!cJSON_IsArray(j)) {
        tp_error_set(TP_ERR_INPUT, "%s: not a JSON array of events", path);
        rc = TP_ERR_INPUT;
    } else if (cJSON_GetArraySize(j) < nevent) {
        tp_error_set(TP_ERR_INPUT, "%s: holds %d events, the checkpoint saw %d", path, cJSON_GetArraySize(j), nevent);
        rc = TP_ERR_INPUT;
    }
    for (int i = 0; !rc && i < nevent; i++) {
        const cJSON *e = cJSON_GetArrayItem(j, i), *id = cJSON_GetObjectItem(e, "id"), *kind = cJSON_GetObjectItem(e, "kind");
        if (!cJSON_IsObject(e) || !cJSON_IsNumber(id) || id->valuedouble != i + 1 || !cJSON_IsString(kind)) {
            tp_error_set(TP_ERR_INPUT, "%s: event %d is not an object with \"id\": %d and a \"kind\"", path, i + 1, i + 1);
            rc = TP_ERR_INPUT;
        }
    }
    cJSON *out = NULL;
    if (!rc && !(out = cJSON_CreateArray())) {
        tp_error_set(TP_ERR_NOMEM, "%s: out of memory", path);
        rc = TP_ERR_NOMEM;
    }
    for (int i = 0; !rc && i < nevent; i++) {
        cJSON *d = cJSON_Duplicate(cJSON_GetArrayItem(j, i), 1);
        if (!d || !cJSON_AddItemToArray(out, d)) {
            cJSON_Delete(d);
            tp_error_set(TP_ERR_NOMEM, "%s: out of memory", path);
            rc = TP_ERR_NOMEM;
        }
    }
    cJSON_Delete(j);
    if (rc) { cJSON_Delete(out); return rc; }
    *events = out;
    return TP_OK;
}
