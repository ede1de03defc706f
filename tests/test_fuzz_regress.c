/* test_fuzz_regress.c - replays every input the fuzzers keep through the
 * readers they fuzz, with the same contract checks (fuzz/fuzz_one.h), so
 * that a fixed crash stays fixed without clang or libFuzzer.
 *
 * Inputs: fuzz/corpus_case (plus cases/ and tests/cases_bad/, the case
 * fuzzer's other seeds) through tp_case_read and tp_case_set; fuzz/corpus_vtu
 * through tp_vtu_read_mesh and tp_vtu_read_points; fuzz/corpus_ckpt (run
 * directories, fuzz_one.h) through tp_ckpt_read, tp_case_json_read,
 * tp_csv_truncate and tp_events_read; fuzz/crashes/<target>-* through the readers of that
 * target (any other name through all of them). Every
 * call must return TP_OK or an error code with a non-empty message, never
 * crash; the normal `make test` also runs this under ASan and UBSan.
 *
 * The VTU seeds are writer output (tp_vtu_write, `tubepath run`), so they
 * must also be accepted; for the two hand-made solids the volume is checked
 * against its closed form. The checkpoint seeds are real run directories
 * (one hand-made, of one vertex), accepted by all three resume readers; the
 * hand-made one is also read back value by value, and mutated into the
 * inputs that broke the readers before (a NaN state, out-of-range
 * counters, a case changed on error, a CSV with a NUL byte). Paths are relative to the repository root, where
 * `make unit-test` runs the tests.
 */
#include "testutil.h"

#include <dirent.h>
#include <unistd.h>

#define FUZZ_FAIL(...) fail_msg(__VA_ARGS__)
#include "../fuzz/fuzz_one.h"

enum { REPLAY_CASE = 1, REPLAY_VTU = 2, REPLAY_CKPT = 4, REPLAY_ALL = 7 };

static int by_name(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static uint8_t *slurp(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    size_t cap = 4096, n = 0;
    uint8_t *buf = malloc(cap);
    assert_non_null(buf);
    for (size_t got; (got = fread(buf + n, 1, cap - n, f)) > 0;) {
        n += got;
        if (n == cap) buf = realloc(buf, cap *= 2);
        assert_non_null(buf);
    }
    assert_false(ferror(f));
    fclose(f);
    *size = n;
    return buf;
}

/* Which readers a kept crash input belongs to, from its name. */
static int crash_kind(const char *name)
{
    if (!strncmp(name, "fuzz_case-", 10)) return REPLAY_CASE;
    if (!strncmp(name, "fuzz_vtu-", 9)) return REPLAY_VTU;
    if (!strncmp(name, "fuzz_ckpt-", 10)) return REPLAY_CKPT;
    return REPLAY_ALL;
}

/* Replays the regular files of dir (sorted, dot-files and README* skipped)
 * through the readers of kind (0: by crash name); returns how many. With
 * accept, every run directory must be accepted by all three resume readers. */
static int replay_dir_ckpt(const char *dir, int kind, int accept)
{
    DIR *d = opendir(dir);
    if (!d) fail_msg("cannot open %s (run the tests from the repository root)", dir);
    char **names = NULL;
    int n = 0;
    for (struct dirent *e; (e = readdir(d));) {
        if (e->d_name[0] == '.' || !strncmp(e->d_name, "README", 6)) continue;
        names = realloc(names, (size_t)(n + 1) * sizeof *names);
        assert_non_null(names);
        names[n] = strdup(e->d_name);
        assert_non_null(names[n++]);
    }
    closedir(d);
    if (n > 1) qsort(names, (size_t)n, sizeof *names, by_name);
    for (int i = 0; i < n; i++) {
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        size_t size;
        uint8_t *data = slurp(path, &size);
        int k = kind ? kind : crash_kind(names[i]);
        if (k & REPLAY_CASE) fuzz_case_one(path, data, size);
        if (k & REPLAY_VTU) fuzz_vtu_one(path, data, size);
        if (k & REPLAY_CKPT) {
            int ok = fuzz_ckpt_one(data, size);
            if (accept && ok != (FUZZ_CKPT_OK | FUZZ_CASE_OK | FUZZ_CSV_OK | FUZZ_EVENTS_OK))
                fail_msg("%s: not accepted by every resume reader (bits %d of 15)", path, ok);
        }
        free(data);
        free(names[i]);
    }
    free(names);
    return n;
}

static int replay_dir(const char *dir, int kind) { return replay_dir_ckpt(dir, kind, 0); }

static void test_case_inputs(void **state)
{
    (void)state;
    assert_true(replay_dir("fuzz/corpus_case", REPLAY_CASE) >= 5);
    assert_true(replay_dir("cases", REPLAY_CASE) >= 1);
    assert_true(replay_dir("tests/cases_bad", REPLAY_CASE) >= 1);
}

/* A seed that must also be accepted, with its size and enclosed volume. */
static void expect_solid(const char *path, int nv, int nt, double volume)
{
    tp_mesh *m = NULL;
    int rc = tp_vtu_read_mesh(path, &m);
    if (rc) fail_msg("%s: %s", path, tp_error_msg());
    assert_int_equal(m->nv, nv);
    assert_int_equal(m->nt, nt);
    assert_int_equal(m->ne, 3 * nt / 2);
    /* Coordinates round-trip exactly (%.17g); the volume is a sum of nt
     * triple products of O(1) numbers, so a few ulps of relative error. */
    assert_rel(tp_mesh_volume(m, m->x0), volume, 1e-14);
    tp_mesh_free(&m);
}

static void test_vtu_inputs(void **state)
{
    (void)state;
    assert_true(replay_dir("fuzz/corpus_vtu", REPLAY_VTU) >= 4);
    /* Regular tetrahedron with base circumradius 1 (side sqrt 3) and height
     * 1: V = (3 sqrt(3) / 4) / 3. Square prism, base diagonal 2 (area 2),
     * height 1: V = 2. */
    expect_solid("fuzz/corpus_vtu/tetra.vtu", 4, 4, sqrt(3.0) / 4);
    expect_solid("fuzz/corpus_vtu/cube.vtu", 8, 12, 2.0);
    expect_solid("fuzz/corpus_vtu/cube_nophi0.vtu", 8, 12, 2.0);
}

/* Every other seed is a generated capped tube: accepted, and its points read
 * by the second reader exactly as by the first (checked in fuzz_vtu_one). */
static void test_vtu_tubes(void **state)
{
    (void)state;
    const char *tubes[] = {"fuzz/corpus_vtu/tube_edge06_reference.vtu",
                           "fuzz/corpus_vtu/tube_edge095_state.vtu"};
    for (int i = 0; i < 2; i++) {
        tp_mesh *m = NULL;
        int rc = tp_vtu_read_mesh(tubes[i], &m);
        if (rc) fail_msg("%s: %s", tubes[i], tp_error_msg());
        /* Both lids present, with the rim in each; the body (lid 0) is the rest. */
        assert_true(m->nlid_tri[0] > 0 && m->nlid_tri[1] > 0);
        assert_true(m->nlid_tri[0] + m->nlid_tri[1] < m->nt);
        tp_mesh_free(&m);
    }
}

/* The tetrahedron with its point count raised to 7e8 (the kept input
 * fuzz_vtu-357ee2f1...): the reader sized 17 GB of arrays from the header
 * before looking at the data. It must be refused as input, not as memory,
 * whatever the machine's overcommit policy would have allowed. */
static void test_vtu_oversized_header(void **state)
{
    (void)state;
    size_t size;
    char *text = (char *)slurp("fuzz/corpus_vtu/tetra.vtu", &size);
    text = realloc(text, size + 1);
    assert_non_null(text);
    text[size] = 0;
    char *np = strstr(text, "NumberOfPoints=\"4\"");
    assert_non_null(np);
    char path[] = "/tmp/tubepath-test-fuzz-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    FILE *f = fdopen(fd, "w");
    assert_non_null(f);
    fprintf(f, "%.*sNumberOfPoints=\"700000000\"%s", (int)(np - text), text,
            np + strlen("NumberOfPoints=\"4\""));
    assert_int_equal(fclose(f), 0);
    tp_mesh *m = NULL;
    assert_int_equal(tp_vtu_read_mesh(path, &m), TP_ERR_INPUT);
    assert_null(m);
    assert_non_null(strstr(tp_error_msg(), "700000000 points and 4 cells cannot fit"));
    unlink(path);
    free(text);
}

/* mesh.nvert > 0 with a huge body length (kept as fuzz_case-<sha1> too):
 * validation cast the vertex count it asks for, 4 pi (L/R0 + 1) / sqrt 3 =
 * 7.2552e300, to long, which is undefined (UBSan: float-cast-overflow, a
 * check gcc's -fsanitize=undefined leaves out; hence the message check). */
static void test_case_huge_length(void **state)
{
    (void)state;
    tp_case c;
    tp_case_defaults(&c);
    assert_int_equal(tp_case_set(&c, "geometry.L_over_R0=1e300"), TP_OK);
    assert_int_equal(tp_case_set(&c, "mesh.nvert=200"), TP_OK);
    assert_int_equal(tp_case_validate(&c), TP_ERR_INPUT);
    /* 4 pi / sqrt 3 = 7.2551974569368..., to the 12 digits %.15g keeps
     * beyond the rounding of the 1e300 product. */
    assert_non_null(strstr(tp_error_msg(), "i.e. mesh.nvert >= 7.25519745693"));
}

/* ---- The resume readers ------------------------------------------------ */

static void test_ckpt_inputs(void **state)
{
    (void)state;
    assert_true(replay_dir_ckpt("fuzz/corpus_ckpt", REPLAY_CKPT, 1) >= 4);
}

/* The parts of the hand-made seed, copied so that a test can change one:
 * checkpoint.json (its checksum the "#fnv" placeholder), checkpoint.bin
 * (nv = 1: x = (1, 0, 0.5), tx = (0, 0.25, -1), warm = (1e-3, 0, 2)),
 * case.json, branch.csv (header, two rows, a partial third). */
typedef struct { uint8_t *data; size_t size; fuzz_rundir d; char *part[4]; } tiny_dir;

static tiny_dir tiny_load(void)
{
    tiny_dir t;
    t.data = slurp("fuzz/corpus_ckpt/tiny_nv1_fnv", &t.size);
    t.d = fuzz_ckpt_split(t.data, t.size);
    for (int k = 0; k < 4; k++) {
        assert_non_null(t.d.part[k]);
        t.part[k] = calloc(1, t.d.len[k] + 1);
        assert_non_null(t.part[k]);
        memcpy(t.part[k], t.d.part[k], t.d.len[k]);
    }
    return t;
}

/* Replaces part k (text, or n bytes when n > 0). */
static void tiny_set(tiny_dir *t, int k, const void *p, size_t n)
{
    if (!n) n = strlen(p);
    free(t->part[k]);
    t->part[k] = calloc(1, n + 1);
    assert_non_null(t->part[k]);
    memcpy(t->part[k], p, n);
    t->d.part[k] = (const uint8_t *)t->part[k];
    t->d.len[k] = n;
}

/* checkpoint.json with one substring replaced (it must occur). */
static void tiny_json_sub(tiny_dir *t, const char *from, const char *to)
{
    const char *s = t->part[0], *at = strstr(s, from);
    if (!at) fail_msg("'%s' not in the seed's checkpoint.json", from);
    size_t n = strlen(s) - strlen(from) + strlen(to);
    char *o = malloc(n + 1);
    assert_non_null(o);
    snprintf(o, n + 1, "%.*s%s%s", (int)(at - s), s, to, at + strlen(from));
    tiny_set(t, 0, o, 0);
    free(o);
}

static void tiny_free(tiny_dir *t)
{
    for (int k = 0; k < 4; k++) free(t->part[k]);
    free(t->data);
}

/* tp_ckpt_read on t's directory with nv = 1; the message when it fails. */
static int tiny_read(tiny_dir *t, tp_ckpt *ck, double x[9], char *msg, size_t nmsg)
{
    char dir[4096];
    fuzz_ckpt_dir_make(&t->d, dir);
    void *sum = NULL;
    int rc = tp_ckpt_read(dir, 1, ck, x, x + 3, x + 6, &sum);
    snprintf(msg, nmsg, "%s", rc ? tp_error_msg() : "");
    cJSON_Delete(sum);
    fuzz_ckpt_dir_remove(dir);
    return rc;
}

static void test_ckpt_values(void **state)
{
    (void)state;
    tiny_dir t = tiny_load();
    tp_ckpt ck;
    double x[9];
    char msg[512];
    assert_int_equal(tiny_read(&t, &ck, x, msg, sizeof msg), TP_OK);
    /* The doubles were packed from these decimal literals, so they come
     * back bit for bit; the scalars are the .json's, parsed by strtod. */
    const double want[9] = { 1, 0, 0.5, 0, 0.25, -1, 1e-3, 0, 2 };
    for (int i = 0; i < 9; i++) assert_true(x[i] == want[i]);
    assert_int_equal(ck.step, 1);
    assert_int_equal(ck.nrows, 1);
    assert_int_equal(ck.terms, 31);
    assert_string_equal(ck.label, "fundamental");
    assert_true(ck.lam == 0.01 && ck.w == 0.02 && ck.ds == 0.05 && ck.R_p == 1.07 && ck.L_p == 2.54);
    assert_true(ck.ds_cap == 0); /* absent (an older checkpoint): no cap */
    tiny_free(&t);
}

/* A state with a NaN or an infinity is refused, naming file, array and
 * index, and the caller's arrays are left as they were. */
static void test_ckpt_nonfinite(void **state)
{
    (void)state;
    const double bad[3] = { NAN, INFINITY, -INFINITY };
    const char *const name[3] = { "x[0]", "tangent[1]", "warm start[2]" };
    for (int k = 0; k < 3; k++) {
        tiny_dir t = tiny_load();
        uint8_t bin[16 + 9 * sizeof(double)];
        assert_int_equal(t.d.len[1], sizeof bin);
        memcpy(bin, t.part[1], sizeof bin);
        memcpy(bin + 16 + (3 * k + k) * sizeof(double), &bad[k], sizeof(double));
        tiny_set(&t, 1, bin, sizeof bin);
        tp_ckpt ck;
        double x[9];
        for (int i = 0; i < 9; i++) x[i] = -7;
        char msg[512];
        assert_int_equal(tiny_read(&t, &ck, x, msg, sizeof msg), TP_ERR_INPUT);
        if (!strstr(msg, "checkpoint.bin: ") || !strstr(msg, name[k])) fail_msg("message: %s", msg);
        for (int i = 0; i < 9; i++) assert_true(x[i] == -7);
        tiny_free(&t);
    }
}

/* Scalars a cast would have turned into undefined behaviour or a resume
 * into a different run: each refused with its key named. */
static void test_ckpt_bad_scalars(void **state)
{
    (void)state;
    static const char *const sub[][3] = {
        { "\"nrows\":1", "\"nrows\":1e300", "'nrows'" },  { "\"step\":1", "\"step\":-1", "'step'" },
        { "\"step\":1", "\"step\":1.5", "'step'" },       { "\"step\":1", "\"step\":3e9", "'step'" },
        { "\"terms\":31", "\"terms\":32", "'terms'" },    { "\"w\":0.02", "\"w\":0", "'w'" },
        { "\"ds\":0.05", "\"ds\":-0.05", "'ds'" },        { "\"R_p\":1.07", "\"R_p\":null", "'R_p'" },
        { "\"ds\":0.05", "\"ds\":0.05,\"ds_cap\":-0.01", "'ds_cap'" },
        { "\"ds\":0.05", "\"ds\":0.05,\"ds_cap\":\"0.04\"", "'ds_cap'" },
        { "\"nv\":1", "\"nv\":1e10", "10000000000 vertices" }, { "\"version\":1", "\"version\":2", "version 2" },
        { "\"fundamental\"", "\"a,b\"", "label" },        { "\"fundamental\"", "\"\"", "label" },
        { "\"#fnv\"", "\"0123456789abcdef\"", "does not belong" },
    };
    for (size_t i = 0; i < sizeof sub / sizeof *sub; i++) {
        tiny_dir t = tiny_load();
        tiny_json_sub(&t, sub[i][0], sub[i][1]);
        tp_ckpt ck;
        double x[9];
        char msg[512];
        assert_int_equal(tiny_read(&t, &ck, x, msg, sizeof msg), TP_ERR_INPUT);
        if (!strstr(msg, sub[i][2])) fail_msg("%s: message '%s' does not name %s", sub[i][1], msg, sub[i][2]);
        tiny_free(&t);
    }
}

/* "factor_memory" (resume_read.c): absent (the seed, an older checkpoint)
 * means none; present, it comes back exactly; malformed, it is refused with
 * the key named. */
static void test_ckpt_factor_memory(void **state)
{
    (void)state;
    tiny_dir t = tiny_load();
    tp_ckpt ck;
    double x[9];
    char msg[512];
    memset(&ck.hm, 0x5a, sizeof ck.hm);
    assert_int_equal(tiny_read(&t, &ck, x, msg, sizeof msg), TP_OK);
    assert_int_equal(ck.hm.nlift, 0);
    assert_int_equal(ck.hm.fell_back, 0);
    /* "lu_back", written while UMFPACK's LU was a fallback, is ignored */
    tiny_json_sub(&t, "\"terms\":31", "\"terms\":31,\"factor_memory\":{\"lifts\":[[3,2,1048576],[0,0,16]],"
                                      "\"fell_back\":1,\"lu_back\":1}");
    assert_int_equal(tiny_read(&t, &ck, x, msg, sizeof msg), TP_OK);
    assert_int_equal(ck.hm.nlift, 2);
    assert_true(ck.hm.base[0] == 3 && ck.hm.dir[0] == 2 && ck.hm.k[0] == 1048576);
    assert_true(ck.hm.base[1] == 0 && ck.hm.dir[1] == 0 && ck.hm.k[1] == 16);
    assert_int_equal(ck.hm.fell_back, 1);
    tiny_free(&t);
    static const char *const bad[] = {
        "{\"lifts\":[[3,3,16]],\"fell_back\":0}",   /* dir */
        "{\"lifts\":[[1.5,0,16]],\"fell_back\":0}", /* base */
        "{\"lifts\":[[0,0,-1]],\"fell_back\":0}",   /* k */
        "{\"lifts\":[[0,0]],\"fell_back\":0}",      /* a pair */
        "{\"lifts\":[],\"fell_back\":2}",           /* a flag */
        "{\"lifts\":[[0,0,1],[0,0,1],[0,0,1],[0,0,1],[0,0,1],[0,0,1],[0,0,1],[0,0,1],[0,0,1]],"
        "\"fell_back\":0}",                           /* too many */
        "[1]",
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        tiny_dir u = tiny_load();
        char to[512];
        snprintf(to, sizeof to, "\"terms\":31,\"factor_memory\":%s", bad[i]);
        tiny_json_sub(&u, "\"terms\":31", to);
        assert_int_equal(tiny_read(&u, &ck, x, msg, sizeof msg), TP_ERR_INPUT);
        if (!strstr(msg, "checkpoint.json") || !strstr(msg, "'factor_memory'")) fail_msg("%s: message '%s'", bad[i], msg);
        tiny_free(&u);
    }
}

/* A case.json with a bad key after good ones: refused, naming the file,
 * and the caller's case untouched (it was reset to the defaults before). */
static void test_case_json_unchanged(void **state)
{
    (void)state;
    static const char *const bad[] = {
        "{\"name\":\"t\",\"keys\":{\"geometry.L_over_R0\":3,\"mesh.edge\":7}}",
        "{\"name\":\"t\",\"keys\":{\"geometry.L_over_R0=3\":\"x\"}}",
        "{\"name\":\"t\",\"keys\":{\"mesh.edge\":[0.3]}}",
        "{\"name\":\"t\",\"keys\":{\"mesh.edge\":0.3},\"x\":",
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        tiny_dir t = tiny_load();
        tiny_set(&t, 2, bad[i], 0);
        char dir[4096];
        fuzz_ckpt_dir_make(&t.d, dir);
        tp_case c, before;
        tp_case_defaults(&c);
        assert_int_equal(tp_case_set(&c, "geometry.L_over_R0=9"), TP_OK);
        memcpy(&before, &c, sizeof c);
        assert_int_equal(tp_case_json_read(dir, &c), TP_ERR_INPUT);
        assert_memory_equal(&c, &before, sizeof c);
        assert_non_null(strstr(tp_error_msg(), "case.json"));
        fuzz_ckpt_dir_remove(dir);
        tiny_free(&t);
    }
    /* The seed's own case.json: the defaults with its three keys. */
    tiny_dir t = tiny_load();
    char dir[4096];
    fuzz_ckpt_dir_make(&t.d, dir);
    tp_case c;
    tp_case_defaults(&c);
    assert_int_equal(tp_case_set(&c, "mesh.edge=0.5"), TP_OK);
    assert_int_equal(tp_case_json_read(dir, &c), TP_OK);
    assert_true(c.L_over_R0 == 3 && c.edge == 0.1 && !c.pressure_on);
    assert_string_equal(c.name, "tiny");
    fuzz_ckpt_dir_remove(dir);
    tiny_free(&t);
}

/* branch.csv cut to nrows keeps its bytes exactly, a NUL among them too
 * (the old text rewrite stopped there); too few rows leave it unchanged. */
static void test_csv_truncate_bytes(void **state)
{
    (void)state;
    static const char csv[] = "h,k\n1,\0x\n2,y\n3,";
    const size_t n = sizeof csv - 1;
    const struct { long nrows; int rc; size_t keep; } c[] = {
        { 0, TP_OK, 4 }, { 1, TP_OK, 9 }, { 2, TP_OK, 13 }, { 3, TP_ERR_INPUT, n }, { -1, TP_ERR_INTERNAL, n },
    };
    for (size_t i = 0; i < sizeof c / sizeof *c; i++) {
        tiny_dir t = tiny_load();
        tiny_set(&t, 3, csv, n);
        char dir[4096], path[4200];
        fuzz_ckpt_dir_make(&t.d, dir);
        snprintf(path, sizeof path, "%s/branch.csv", dir);
        assert_int_equal(tp_csv_truncate(path, c[i].nrows), c[i].rc);
        size_t got;
        uint8_t *now = fuzz_read(path, &got);
        assert_non_null(now);
        assert_int_equal(got, c[i].keep);
        assert_memory_equal(now, csv, got);
        free(now);
        fuzz_ckpt_dir_remove(dir);
        tiny_free(&t);
    }
}

static void test_crash_inputs(void **state)
{
    (void)state;
    /* May be empty: a crash input is kept only once something was found. */
    assert_true(replay_dir("fuzz/crashes", 0) >= 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_case_inputs),
        cmocka_unit_test(test_vtu_inputs),
        cmocka_unit_test(test_vtu_tubes),
        cmocka_unit_test(test_vtu_oversized_header),
        cmocka_unit_test(test_case_huge_length),
        cmocka_unit_test(test_ckpt_inputs),
        cmocka_unit_test(test_ckpt_values),
        cmocka_unit_test(test_ckpt_nonfinite),
        cmocka_unit_test(test_ckpt_bad_scalars),
        cmocka_unit_test(test_ckpt_factor_memory),
        cmocka_unit_test(test_case_json_unchanged),
        cmocka_unit_test(test_csv_truncate_bytes),
        cmocka_unit_test(test_crash_inputs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
