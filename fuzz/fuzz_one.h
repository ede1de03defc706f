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
 * Crashes, memory errors, leaks and undefined behaviour are left to the
 * sanitizers; nothing here needs to look for them.
 *
 * The tp_case_set input is the same bytes cut at '\n': every line is one
 * --set argument, applied in order to one case, so that an INI seed is also
 * a list of "key = value" assignments.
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

#include "io/case.h"
#include "io/output.h"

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

#endif
