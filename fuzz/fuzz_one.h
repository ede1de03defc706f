/* fuzz_one.h - one input through tubepath's file readers, with the checks
 * that turn a silent misbehaviour into a failure. Shared by the libFuzzer
 * targets (fuzz_case.c, fuzz_vtu.c) and the cmocka replay of the kept inputs
 * (tests/test_fuzz_regress.c), so that both hold the readers to one contract.
 *
 * The contract (core.h, case.h, output.h):
 *  - every call returns TP_OK or a code in TP_ERR_NOMEM..TP_ERR_INTERNAL; on
 *    error tp_error_code() is that code and tp_error_msg() is not empty;
 *    TP_ERR_NOMEM on a small input means a size read from the file was
 *    trusted, and fails too;
 *  - tp_case_read and tp_case_set leave the case byte-for-byte unchanged on
 *    error; whatever they accept has finite doubles and terminated strings
 *    (a NaN must never reach the solver unreported);
 *  - tp_vtu_read_mesh sets *m = NULL on error; on success the mesh has
 *    indices in range (ring[v] in [-1, nring) too: per-hoop arrays are
 *    sized by nring), finite coordinates, metadata and rest lengths,
 *    ne = nh = 3 nt / 2, and a finite positive volume; tp_vtu_read_points on
 *    the same file with the mesh's point count succeeds and returns exactly
 *    the bits of x0 (both readers parse the one Points array).
 *  - the resume readers (checkpoint.h), on one run directory made from the
 *    input (below): tp_ckpt_read writes none of *ck, x, tx, warm, *summary
 *    on error; on success the three arrays are exactly the doubles of
 *    checkpoint.bin, all finite, the counters are >= 0, R_p, L_p, w, ds
 *    > 0, terms a mask of the model's terms, the label a terminated
 *    identifier, and *summary a JSON object. tp_case_json_read leaves the
 *    case byte-for-byte unchanged on error, and what it accepts passes
 *    fuzz_case_sane (then validate and to_json, as for the INI reader).
 *    tp_csv_truncate leaves branch.csv unchanged (or absent) on error; on
 *    success the file is exactly the original bytes up to and including
 *    the (nrows + 1)-th newline (header + nrows rows), and no temporary
 *    file is left beside it.
 * Crashes, memory errors, leaks and undefined behaviour are left to the
 * sanitizers; nothing here needs to look for them.
 *
 * The tp_case_set input is the same bytes cut at '\n': every line is one
 * --set argument, applied in order to one case, so that an INI seed is also
 * a list of "key = value" assignments.
 *
 * A run directory is the input cut at the line FUZZ_CKPT_SEP into
 * checkpoint.json, checkpoint.bin, case.json, branch.csv and events.json,
 * in that order
 * (a separator line so that every part stays a contiguous run of bytes for
 * libFuzzer to mutate, and removing one deletes a file or merges two). Parts
 * past the last separator are absent files. A JSON string "#fnv" in
 * checkpoint.json becomes the checksum of the .bin part, so that mutations
 * of the doubles get past the checksum to the checks behind it; the seeds
 * hold both forms. The directory is fresh under $TMPDIR (/tmp) for each
 * input and removed after it. tp_ckpt_read gets nv from the .json when it is
 * an integer in [1, FUZZ_CKPT_MAX_NV], else the count the .bin's length
 * implies, else 1 (buffers stay small either way); tp_csv_truncate gets the
 * checkpoint's nrows when it was accepted, else half the input's lines.
 *
 * FUZZ_FAIL(fmt, ...) reports a broken contract. By default it prints and
 * abort()s, which libFuzzer records as a crash with its input; the cmocka
 * replay defines it as fail_msg before including this file.
 */
#ifndef TP_FUZZ_ONE_H
#define TP_FUZZ_ONE_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include <dirent.h>
#include <unistd.h>

#include "io/case.h"
#include "io/output.h"
#include "run/checkpoint.h"

#ifndef FUZZ_FAIL
#define FUZZ_FAIL(...)                                     \
    do {                                                   \
        fprintf(stderr, "fuzz: reader contract broken: "); \
        fprintf(stderr, __VA_ARGS__);                      \
        fputc('\n', stderr);                               \
        abort();                                           \
    } while (0)
#endif

/* Lines of one input given to tp_case_set: enough to combine a few keys,
 * few enough that a many-line input stays fast. */
#define FUZZ_MAX_SET_LINES 64

/* Inputs below this size cannot need enough memory to exhaust it; a reader
 * saying TP_ERR_NOMEM for one has trusted a size written in the file. */
#define FUZZ_SMALL_INPUT (1u << 20)

static inline void fuzz_check_rc(const char *what, int rc, size_t size)
{
    if (rc < TP_OK || rc > TP_ERR_INTERNAL) FUZZ_FAIL("%s returned %d, not a tp_err code", what, rc);
    if (rc == TP_ERR_NOMEM && size < FUZZ_SMALL_INPUT)
        FUZZ_FAIL("%s ran out of memory on a %zu-byte input: %s", what, size, tp_error_msg());
    if (rc == TP_OK) return;
    if (tp_error_code() != rc)
        FUZZ_FAIL("%s returned %d but recorded code %d (\"%s\")", what, rc, tp_error_code(),
                  tp_error_msg());
    if (!tp_error_msg()[0]) FUZZ_FAIL("%s returned %d without a message", what, rc);
}

/* What a reader accepted must be usable: finite doubles, terminated text. */
static inline void fuzz_case_sane(const char *what, const tp_case *c)
{
    int n;
    const tp_option *t = tp_options(&n);
    for (int i = 0; i < n; i++) {
        const char *f = (const char *)c + t[i].offset;
        if (t[i].type == TP_OPT_DOUBLE && !isfinite(*(const double *)f))
            FUZZ_FAIL("%s accepted %s.%s = %g", what, t[i].section, t[i].name, *(const double *)f);
        if (t[i].type == TP_OPT_STRING && !memchr(f, 0, t[i].size))
            FUZZ_FAIL("%s left %s.%s unterminated", what, t[i].section, t[i].name);
    }
    if (!memchr(c->name, 0, sizeof c->name) || !memchr(c->source, 0, sizeof c->source))
        FUZZ_FAIL("%s left case name or source unterminated", what);
}

/* What the program does with a case next: validate it, record it as JSON. */
static inline void fuzz_case_use(const tp_case *c)
{
    tp_error_clear();
    fuzz_check_rc("tp_case_validate", tp_case_validate(c), 0); /* allocates nothing */
    cJSON *o = cJSON_CreateObject();
    if (!o) FUZZ_FAIL("cJSON_CreateObject failed");
    tp_case_to_json(c, o);
    cJSON_Delete(o);
}

/* The INI reader on the file at path (holding data), then every line of data
 * as a --set assignment. */
static inline void fuzz_case_one(const char *path, const uint8_t *data, size_t size)
{
    tp_case c, before;
    tp_case_defaults(&c);
    memcpy(&before, &c, sizeof c);
    tp_error_clear();
    int rc = tp_case_read(&c, path);
    fuzz_check_rc("tp_case_read", rc, size);
    if (rc && memcmp(&c, &before, sizeof c)) FUZZ_FAIL("tp_case_read failed (%d) but changed the case", rc);
    fuzz_case_sane("tp_case_read", &c);
    fuzz_case_use(&c);

    tp_case_defaults(&c);
    const uint8_t *p = data, *end = data + size;
    for (int k = 0; k < FUZZ_MAX_SET_LINES && p < end; k++) {
        const uint8_t *nl = memchr(p, '\n', (size_t)(end - p));
        size_t len = (size_t)((nl ? nl : end) - p);
        /* An exact-size copy, so that any over-read is ASan's to see. */
        char *line = malloc(len + 1);
        if (!line) FUZZ_FAIL("out of memory copying a line of %zu bytes", len);
        memcpy(line, p, len);
        line[len] = 0;
        memcpy(&before, &c, sizeof c);
        tp_error_clear();
        rc = tp_case_set(&c, line);
        fuzz_check_rc("tp_case_set", rc, len);
        if (rc && memcmp(&c, &before, sizeof c))
            FUZZ_FAIL("tp_case_set(\"%.200s\") failed (%d) but changed the case", line, rc);
        free(line);
        p += len + 1;
    }
    fuzz_case_sane("tp_case_set", &c);
    fuzz_case_use(&c);
}

static inline void fuzz_mesh_sane(const tp_mesh *m)
{
    if (m->nv < 4 || m->nt < 4 || m->ne != 3 * m->nt / 2 || m->nh != m->ne)
        FUZZ_FAIL("mesh sizes nv %d nt %d ne %d nh %d", m->nv, m->nt, m->ne, m->nh);
    if (!m->x0 || !m->tri || !m->edge || !m->l0 || !m->hinge || !m->hinge_tri || !m->hinge_kind
        || !m->tri_lid || !m->vert_lid || !m->ring || !m->phi0)
        FUZZ_FAIL("mesh accepted with an array missing");
    for (long i = 0; i < 3L * m->nt; i++)
        if (m->tri[i] < 0 || m->tri[i] >= m->nv) FUZZ_FAIL("triangle vertex %d outside [0, %d)", m->tri[i], m->nv);
    for (long i = 0; i < 3L * m->nv; i++)
        if (!isfinite(m->x0[i])) FUZZ_FAIL("coordinate %ld is %g", i, m->x0[i]);
    for (int v = 0; v < m->nv; v++)
        if (!isfinite(m->phi0[v]) || m->vert_lid[v] > 2 || m->ring[v] < -1 || m->ring[v] >= m->nring)
            FUZZ_FAIL("point %d: phi0 %g, lid %d, ring %d of %d", v, m->phi0[v], m->vert_lid[v],
                      m->ring[v], m->nring);
    for (int e = 0; e < m->ne; e++)
        if (!(m->l0[e] > 0 && isfinite(m->l0[e])) || m->hinge_kind[e] > TP_HINGE_RIM)
            FUZZ_FAIL("edge %d: l0 %g, hinge kind %d", e, m->l0[e], m->hinge_kind[e]);
    if (!isfinite(m->R0) || !isfinite(m->L0) || !isfinite(m->edge_mean) || !isfinite(m->hoop_dz))
        FUZZ_FAIL("metadata R0 %g L0 %g edge_mean %g hoop_dz %g", m->R0, m->L0, m->edge_mean, m->hoop_dz);
    if (m->nlid_tri[0] + m->nlid_tri[1] > m->nt || m->nlid_vert[0] + m->nlid_vert[1] > m->nv)
        FUZZ_FAIL("lid sets larger than the mesh");
    double V = tp_mesh_volume(m, m->x0);
    if (!(V > 0 && isfinite(V))) FUZZ_FAIL("accepted mesh has volume %g", V);
}

/* NumberOfPoints="N" as written in data, or 0: the count a caller of
 * tp_vtu_read_points would expect for this file. */
static inline long fuzz_declared_points(const uint8_t *data, size_t size)
{
    static const char key[] = "NumberOfPoints=\"";
    size_t lk = sizeof key - 1;
    for (size_t i = 0; i + lk < size; i++) {
        if (memcmp(data + i, key, lk)) continue;
        long v = 0;
        for (size_t j = i + lk; j < size && j < i + lk + 9 && data[j] >= '0' && data[j] <= '9'; j++)
            v = 10 * v + (data[j] - '0');
        return v;
    }
    return 0;
}

static inline void fuzz_points(const char *path, size_t size, int nv, const tp_mesh *m)
{
    double *x = malloc(3 * (size_t)nv * sizeof *x);
    if (!x) FUZZ_FAIL("out of memory for %d points", nv);
    tp_error_clear();
    int rc = tp_vtu_read_points(path, nv, x);
    fuzz_check_rc("tp_vtu_read_points", rc, size);
    if (m && rc) FUZZ_FAIL("tp_vtu_read_mesh accepted the file, tp_vtu_read_points did not: %s", tp_error_msg());
    if (m && memcmp(x, m->x0, 3 * (size_t)nv * sizeof *x)) FUZZ_FAIL("the two readers disagree on Points");
    for (long i = 0; !rc && i < 3L * nv; i++)
        if (!isfinite(x[i])) FUZZ_FAIL("tp_vtu_read_points returned coordinate %ld = %g", i, x[i]);
    free(x);
}

/* Both VTU readers on the file at path (holding data). */
static inline void fuzz_vtu_one(const char *path, const uint8_t *data, size_t size)
{
    static tp_mesh sentinel;
    tp_mesh *m = &sentinel;
    tp_error_clear();
    int rc = tp_vtu_read_mesh(path, &m);
    fuzz_check_rc("tp_vtu_read_mesh", rc, size);
    if (rc && m) FUZZ_FAIL("tp_vtu_read_mesh failed (%d) but returned a mesh", rc);
    if (!rc && !m) FUZZ_FAIL("tp_vtu_read_mesh succeeded without a mesh");
    if (m) {
        fuzz_mesh_sane(m);
        fuzz_points(path, size, m->nv, m);
        tp_mesh_free(&m);
        return;
    }
    /* The declared count, as a caller would pass it, unless the file could
     * not hold that many points (then any count exercises the refusal): the
     * harness allocates at most 24 bytes per input byte. */
    long nv = fuzz_declared_points(data, size);
    fuzz_points(path, size, nv >= 1 && (size_t)nv <= size ? (int)nv : 1, NULL);
}

/* ---- The resume readers, on a run directory ---------------------------- */

#define FUZZ_CKPT_SEP "\n--TPFUZZ--\n"
#define FUZZ_CKPT_HASH "\"#fnv\""
#define FUZZ_CKPT_MAX_NV 4096
enum { FUZZ_CKPT_NFILES = 5 };
static const char *const fuzz_ckpt_files[FUZZ_CKPT_NFILES] = { "checkpoint.json", "checkpoint.bin", "case.json",
                                                               "branch.csv", "events.json" };

/* Bits of fuzz_ckpt_one's result: which readers accepted the directory. */
enum { FUZZ_CKPT_OK = 1, FUZZ_CASE_OK = 2, FUZZ_CSV_OK = 4, FUZZ_EVENTS_OK = 8 };

/* One input cut into its files: part[k] of len[k] bytes, or NULL (absent). */
typedef struct fuzz_rundir {
    const uint8_t *part[FUZZ_CKPT_NFILES];
    size_t len[FUZZ_CKPT_NFILES];
} fuzz_rundir;

static inline const uint8_t *fuzz_find(const uint8_t *p, size_t n, const char *s)
{
    size_t ls = strlen(s);
    for (size_t i = 0; i + ls <= n; i++)
        if (p[i] == (uint8_t)s[0] && !memcmp(p + i, s, ls)) return p + i;
    return NULL;
}

static inline fuzz_rundir fuzz_ckpt_split(const uint8_t *data, size_t size)
{
    fuzz_rundir d;
    memset(&d, 0, sizeof d);
    const uint8_t *p = data, *end = data + size;
    const size_t ls = strlen(FUZZ_CKPT_SEP);
    for (int k = 0; k < FUZZ_CKPT_NFILES && p; k++) {
        const uint8_t *q = fuzz_find(p, (size_t)(end - p), FUZZ_CKPT_SEP);
        d.part[k] = p;
        d.len[k] = (size_t)((q ? q : end) - p);
        p = q ? q + ls : NULL;
    }
    return d;
}

/* The checkpoint's checksum, computed here independently of the reader:
 * FNV-1a 64 of the .bin after its 16-byte header, as 16 hex digits. */
static inline void fuzz_ckpt_hash(const uint8_t *bin, size_t n, char hex[17])
{
    unsigned long long h = 1469598103934665603ull;
    for (size_t i = 16; i < n; i++) { h ^= bin[i]; h *= 1099511628211ull; }
    snprintf(hex, 17, "%016llx", h);
}

static inline void fuzz_write(const char *path, const void *p, size_t n)
{
    FILE *f = fopen(path, "wb");
    if (!f || (n && fwrite(p, 1, n, f) != n) || fclose(f)) FUZZ_FAIL("environment: cannot write %s", path);
}

/* The file's bytes (malloc'd, *n its size), or NULL when it does not exist. */
static inline uint8_t *fuzz_read(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    *n = 0;
    if (!f) return NULL;
    size_t cap = 4096;
    uint8_t *b = malloc(cap);
    for (size_t k; b && (k = fread(b + *n, 1, cap - *n, f)) > 0;)
        if ((*n += k) == cap) b = realloc(b, cap *= 2);
    if (!b || ferror(f)) FUZZ_FAIL("environment: cannot read %s", path);
    fclose(f);
    return b;
}

/* Writes the run directory of d into a fresh directory; dir receives its
 * path. The "#fnv" placeholder is replaced in checkpoint.json. */
static inline void fuzz_ckpt_dir_make(const fuzz_rundir *d, char dir[4096])
{
    const char *tmp = getenv("TMPDIR");
    snprintf(dir, 4096, "%s/tubepath-fuzz-ckpt-XXXXXX", tmp && *tmp ? tmp : "/tmp");
    if (!mkdtemp(dir)) FUZZ_FAIL("environment: cannot create %s", dir);
    char hex[17] = "0000000000000000";
    if (d->part[1]) fuzz_ckpt_hash(d->part[1], d->len[1], hex);
    for (int k = 0; k < FUZZ_CKPT_NFILES; k++) {
        if (!d->part[k]) continue;
        char path[4200];
        snprintf(path, sizeof path, "%s/%s", dir, fuzz_ckpt_files[k]);
        const uint8_t *p = d->part[k];
        size_t n = d->len[k];
        if (k != 0 || !fuzz_find(p, n, FUZZ_CKPT_HASH)) { fuzz_write(path, p, n); continue; }
        /* The placeholder (6 bytes) becomes "<16 hex digits>" (18). */
        uint8_t *s = malloc(3 * n + 1), *o = s;
        if (!s) FUZZ_FAIL("environment: out of memory");
        for (const uint8_t *q; (q = fuzz_find(p, n, FUZZ_CKPT_HASH));) {
            memcpy(o, p, (size_t)(q - p));
            o += q - p;
            o += sprintf((char *)o, "\"%s\"", hex);
            n -= (size_t)(q - p) + 6;
            p = q + 6;
        }
        memcpy(o, p, n);
        fuzz_write(path, s, (size_t)(o - s) + n);
        free(s);
    }
}

/* Removes the directory and whatever the readers left in it. */
static inline void fuzz_ckpt_dir_remove(const char *dir)
{
    DIR *dd = opendir(dir);
    if (!dd) FUZZ_FAIL("environment: cannot open %s", dir);
    for (struct dirent *e; (e = readdir(dd));) {
        if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
        char path[4400];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        if (unlink(path)) FUZZ_FAIL("environment: cannot remove %s", path);
    }
    closedir(dd);
    if (rmdir(dir)) FUZZ_FAIL("environment: cannot remove %s", dir);
}

/* The vertex count a caller would pass (see the top of this file). */
static inline int fuzz_ckpt_nv(const fuzz_rundir *d)
{
    cJSON *j = d->part[0] ? cJSON_ParseWithLength((const char *)d->part[0], d->len[0]) : NULL;
    const cJSON *it = cJSON_GetObjectItem(j, "nv");
    double v = cJSON_IsNumber(it) ? it->valuedouble : 0;
    cJSON_Delete(j);
    if (v >= 1 && v <= FUZZ_CKPT_MAX_NV && v == floor(v)) return (int)v;
    size_t n = d->part[1] ? d->len[1] : 0, per = 9 * sizeof(double);
    if (n > 16 && (n - 16) % per == 0 && (n - 16) / per <= FUZZ_CKPT_MAX_NV) return (int)((n - 16) / per);
    return 1;
}

static inline int fuzz_ckpt_read_one(const char *dir, const fuzz_rundir *d, size_t size, long *nrows, int *nevent)
{
    const int nv = fuzz_ckpt_nv(d);
    const size_t n = 3 * (size_t)nv;
    /* Exact sizes, so that ASan sees an overrun; a byte pattern, so that a
     * write on error shows. */
    double *a[3];
    for (int k = 0; k < 3; k++) {
        if (!(a[k] = malloc(n * sizeof(double)))) FUZZ_FAIL("environment: out of memory");
        memset(a[k], 0x5a, n * sizeof(double));
    }
    tp_ckpt ck, ck0;
    memset(&ck, 0x5a, sizeof ck);
    memcpy(&ck0, &ck, sizeof ck);
    static int sentinel;
    void *sum = &sentinel;
    tp_error_clear();
    int rc = tp_ckpt_read(dir, nv, &ck, a[0], a[1], a[2], &sum);
    fuzz_check_rc("tp_ckpt_read", rc, size);
    if (rc) {
        if (memcmp(&ck, &ck0, sizeof ck) || sum != &sentinel)
            FUZZ_FAIL("tp_ckpt_read failed (%d) but wrote the checkpoint or summary", rc);
        for (int k = 0; k < 3; k++)
            for (size_t i = 0; i < n * sizeof(double); i++)
                if (((const uint8_t *)a[k])[i] != 0x5a) FUZZ_FAIL("tp_ckpt_read failed (%d) but wrote array %d", rc, k);
    } else {
        if (!d->part[1] || d->len[1] != 16 + 3 * n * sizeof(double))
            FUZZ_FAIL("tp_ckpt_read accepted a .bin of %zu bytes for %d vertices", d->len[1], nv);
        for (int k = 0; k < 3; k++) {
            if (memcmp(a[k], d->part[1] + 16 + k * n * sizeof(double), n * sizeof(double)))
                FUZZ_FAIL("tp_ckpt_read: array %d is not the file's", k);
            for (size_t i = 0; i < n; i++)
                if (!isfinite(a[k][i])) FUZZ_FAIL("tp_ckpt_read accepted array %d [%zu] = %g", k, i, a[k][i]);
        }
        if (ck.step < 0 || ck.branch < 0 || ck.nevent < 0 || ck.nfirst < 0 || ck.nrows < 0)
            FUZZ_FAIL("tp_ckpt_read accepted negative counters (step %d branch %d nevent %d nfirst %d nrows %ld)",
                      ck.step, ck.branch, ck.nevent, ck.nfirst, ck.nrows);
        const double pos[4] = { ck.R_p, ck.L_p, ck.w, ck.ds }, fin[4] = { ck.lam, ck.tl, ck.last_lambda, ck.p };
        for (int i = 0; i < 4; i++)
            if (!(pos[i] > 0 && isfinite(pos[i])) || !isfinite(fin[i]))
                FUZZ_FAIL("tp_ckpt_read accepted R_p %g L_p %g w %g ds %g lam %g tl %g last_lambda %g p %g", ck.R_p,
                          ck.L_p, ck.w, ck.ds, ck.lam, ck.tl, ck.last_lambda, ck.p);
        if (ck.terms >> TP_NTERMS) FUZZ_FAIL("tp_ckpt_read accepted terms %#x", ck.terms);
        if (!memchr(ck.label, 0, sizeof ck.label) || !ck.label[0] || strpbrk(ck.label, ",\"\n\r"))
            FUZZ_FAIL("tp_ckpt_read accepted a label unfit for a CSV row");
        if (sum == &sentinel || !cJSON_IsObject((cJSON *)sum))
            FUZZ_FAIL("tp_ckpt_read succeeded without a summary object");
        cJSON_Delete(sum);
        *nrows = ck.nrows;
        *nevent = ck.nevent > 64 ? 64 : ck.nevent;
    }
    for (int k = 0; k < 3; k++) free(a[k]);
    return rc;
}

static inline int fuzz_case_json_one(const char *dir, size_t size)
{
    tp_case c, before;
    tp_case_defaults(&c);
    /* Not the defaults, so that a reader resetting the case on error shows. */
    if (tp_case_set(&c, "geometry.L_over_R0=7.25")) FUZZ_FAIL("tp_case_set: %s", tp_error_msg());
    snprintf(c.name, sizeof c.name, "fuzz-sentinel");
    memcpy(&before, &c, sizeof c);
    tp_error_clear();
    int rc = tp_case_json_read(dir, &c);
    fuzz_check_rc("tp_case_json_read", rc, size);
    if (rc && memcmp(&c, &before, sizeof c)) FUZZ_FAIL("tp_case_json_read failed (%d) but changed the case", rc);
    if (!rc) {
        fuzz_case_sane("tp_case_json_read", &c);
        fuzz_case_use(&c);
    }
    return rc;
}

static inline int fuzz_csv_one(const char *dir, const fuzz_rundir *d, size_t size, long nrows)
{
    char path[4200], tmp[4300];
    snprintf(path, sizeof path, "%s/branch.csv", dir);
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    const uint8_t *orig = d->part[3];
    const size_t n0 = d->len[3];
    tp_error_clear();
    int rc = tp_csv_truncate(path, nrows);
    fuzz_check_rc("tp_csv_truncate", rc, size);
    if (!access(tmp, F_OK)) FUZZ_FAIL("tp_csv_truncate (%d) left %s", rc, tmp);
    size_t n;
    uint8_t *now = fuzz_read(path, &n);
    if (!orig != !now) FUZZ_FAIL("tp_csv_truncate (%d) %s the file", rc, now ? "created" : "removed");
    /* The expected file: all of it on error, else through newline nrows + 1. */
    size_t keep = n0;
    if (!rc) {
        long lines = 0;
        keep = 0;
        for (size_t i = 0; orig && i < n0 && !keep; i++)
            if (orig[i] == '\n' && lines++ == nrows) keep = i + 1;
        if (!keep) FUZZ_FAIL("tp_csv_truncate kept %ld rows of a file without them", nrows);
    }
    if (now && (n != keep || memcmp(now, orig, keep)))
        FUZZ_FAIL("tp_csv_truncate (%d, %ld rows) left %zu bytes, expected the first %zu of %zu", rc, nrows, n,
                  keep, n0);
    free(now);
    return rc;
}

/* tp_events_read: on error *events untouched; on success an array of
 * exactly nevent objects numbered 1..nevent, each with a string kind. */
static inline int fuzz_events_one(const char *dir, size_t size, int nevent)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/events.json", dir);
    static int sentinel;
    void *ev = &sentinel;
    tp_error_clear();
    int rc = tp_events_read(path, nevent, &ev);
    fuzz_check_rc("tp_events_read", rc, size);
    if (rc) {
        if (ev != &sentinel) FUZZ_FAIL("tp_events_read failed (%d) but set its output", rc);
        return rc;
    }
    cJSON *a = ev;
    if (!cJSON_IsArray(a) || cJSON_GetArraySize(a) != nevent)
        FUZZ_FAIL("tp_events_read returned %d events, asked for %d", cJSON_GetArraySize(a), nevent);
    for (int i = 0; i < nevent; i++) {
        const cJSON *e = cJSON_GetArrayItem(a, i), *id = cJSON_GetObjectItem(e, "id");
        if (!cJSON_IsNumber(id) || id->valuedouble != i + 1 || !cJSON_IsString(cJSON_GetObjectItem(e, "kind")))
            FUZZ_FAIL("tp_events_read accepted event %d without id %d and a kind", i + 1, i + 1);
    }
    cJSON_Delete(a);
    return TP_OK;
}

/* The four resume readers on the run directory the input encodes, in the
 * order `tubepath run --resume` calls them. Returns the FUZZ_*_OK bits of
 * the readers that accepted it. */
static inline int fuzz_ckpt_one(const uint8_t *data, size_t size)
{
    fuzz_rundir d = fuzz_ckpt_split(data, size);
    char dir[4096];
    fuzz_ckpt_dir_make(&d, dir);
    long nrows = -1;
    int ok = 0, nevent = 2;
    if (!fuzz_ckpt_read_one(dir, &d, size, &nrows, &nevent)) ok |= FUZZ_CKPT_OK;
    if (!fuzz_case_json_one(dir, size)) ok |= FUZZ_CASE_OK;
    if (nrows < 0) {
        nrows = 0;
        for (size_t i = 0; i < d.len[3]; i++) nrows += d.part[3][i] == '\n';
        nrows /= 2;
    }
    if (!fuzz_csv_one(dir, &d, size, nrows)) ok |= FUZZ_CSV_OK;
    if (!fuzz_events_one(dir, size, nevent)) ok |= FUZZ_EVENTS_OK;
    fuzz_ckpt_dir_remove(dir);
    return ok;
}

#endif
