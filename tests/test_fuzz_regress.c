/* test_fuzz_regress.c - replays every input the fuzzers keep through the
 * readers they fuzz, with the same contract checks (fuzz/fuzz_one.h), so
 * that a fixed crash stays fixed without clang or libFuzzer.
 *
 * Inputs: fuzz/corpus_case (plus cases/ and tests/cases_bad/, the case
 * fuzzer's other seeds) through tp_case_read and tp_case_set; fuzz/corpus_vtu
 * through tp_vtu_read_mesh and tp_vtu_read_points; fuzz/crashes/<target>-*
 * through the readers of that target (any other name through both). Every
 * call must return TP_OK or an error code with a non-empty message, never
 * crash; the normal `make test` also runs this under ASan and UBSan.
 *
 * The VTU seeds are writer output (tp_vtu_write, `tubepath run`), so they
 * must also be accepted; for the two hand-made solids the volume is checked
 * against its closed form. Paths are relative to the repository root, where
 * `make unit-test` runs the tests.
 */
#include "testutil.h"

#include <dirent.h>
#include <unistd.h>

#define FUZZ_FAIL(...) fail_msg(__VA_ARGS__)
#include "../fuzz/fuzz_one.h"

enum { REPLAY_CASE = 1, REPLAY_VTU = 2 };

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
    return REPLAY_CASE | REPLAY_VTU;
}

/* Replays the regular files of dir (sorted, dot-files and README* skipped)
 * through the readers of kind (0: by crash name); returns how many. */
static int replay_dir(const char *dir, int kind)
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
        free(data);
        free(names[i]);
    }
    free(names);
    return n;
}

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
        cmocka_unit_test(test_crash_inputs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
