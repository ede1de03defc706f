/* test_case.c - case files, --set (and a resume's), validation, the key reference, JSON.
 *
 * Error messages are part of the interface (users act on them), so the bad
 * files in tests/cases_bad/ are checked for the exact file:line, key and
 * allowed-range text. The cross-field limits are checked on both sides of
 * thresholds derived here in closed form from the definitions (p_hat =
 * p R0/(E t), alpha = (t/R0)/sqrt(12(1-nu^2)), edge from Euler's F = 2V - 4).
 * Run from the repository root (the bad files are found relative to it).
 */
#include "testutil.h"

#include <dirent.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "io/case.h"
#include "mesh/mesh.h"

#define assert_has(msg, sub)                                                                 \
    do {                                                                                     \
        const char *m_ = (msg), *s_ = (sub);                                                 \
        if (!strstr(m_, s_)) fail_msg("message\n  \"%s\"\nlacks\n  \"%s\"", m_, s_);        \
    } while (0)

/* Reads (then validates) a bad file: it must fail with TP_ERR_INPUT, leave
 * the case untouched and name each of the given pieces (NULL ends them). */
static void expect_bad(const char *path, ...)
{
    tp_case c, before;
    tp_case_defaults(&c);
    memcpy(&before, &c, sizeof c);
    tp_error_clear();
    int rc = tp_case_read(&c, path);
    if (rc == TP_OK) rc = tp_case_validate(&c);
    else assert_memory_equal(&c, &before, sizeof c);
    if (rc != TP_ERR_INPUT) fail_msg("%s: rc %d (%s), expected TP_ERR_INPUT", path, rc, tp_error_msg());
    assert_int_equal(tp_error_code(), TP_ERR_INPUT);
    assert_has(tp_error_msg(), path);
    va_list ap;
    va_start(ap, path);
    for (const char *s; (s = va_arg(ap, const char *));) assert_has(tp_error_msg(), s);
    va_end(ap);
}

/* ---- the table and the defaults ---------------------------------------- */

static void test_table_covers_struct(void **state)
{
    int n;
    const tp_option *t = tp_options(&n);
    /* Every field of tp_case except name and source is one key: 51 of them. */
    assert_int_equal(n, 51);
    for (int i = 0; i < n; i++) {
        size_t want = t[i].type == TP_OPT_DOUBLE ? sizeof(double)
                    : t[i].type == TP_OPT_LONG   ? sizeof(long)
                    : t[i].type == TP_OPT_STRING ? t[i].size
                                                 : sizeof(int);
        if (t[i].size != want) fail_msg("%s.%s: field size %zu, type wants %zu", t[i].section, t[i].name, t[i].size, want);
        assert_true(t[i].offset >= offsetof(tp_case, source) + sizeof(((tp_case *)0)->source));
        assert_true(t[i].offset + t[i].size <= sizeof(tp_case));
        assert_true(t[i].type != TP_OPT_ENUM || t[i].choices);
        for (int j = 0; j < i; j++) {
            if (!strcmp(t[i].section, t[j].section) && !strcmp(t[i].name, t[j].name))
                fail_msg("key %s.%s listed twice", t[i].section, t[i].name);
            /* Fields must not overlap. */
            assert_true(t[i].offset >= t[j].offset + t[j].size || t[j].offset >= t[i].offset + t[i].size);
        }
    }
}

static void test_defaults(void **state)
{
    int n;
    const tp_option *t = tp_options(&n);
    tp_case c, d;
    tp_case_defaults(&c);
    assert_string_equal(c.name, "case");
    assert_string_equal(c.source, "");
    assert_int_equal(tp_case_validate(&c), TP_OK);
    /* Each default goes through the parser unchanged: it is inside its range. */
    for (int i = 0; i < n; i++) {
        char a[256];
        snprintf(a, sizeof a, "%s.%s=%s", t[i].section, t[i].name, t[i].def);
        memcpy(&d, &c, sizeof c);
        if (tp_case_set(&d, a) != TP_OK) fail_msg("default %s: %s", a, tp_error_msg());
        assert_memory_equal(&c, &d, sizeof c);
    }
    /* The values the brief fixes (exact: they are decimal literals parsed by strtod). */
    assert_true(c.R0_um == 0.25 && c.L_over_R0 == 24 && c.edge == 0.1 && c.nvert == 0);
    assert_int_equal(c.align, TP_ALIGN_CIRCUMFERENTIAL);
    assert_true(c.E_MPa == 50 && c.t_nm == 2 && c.alpha == 0 && c.lid_factor == 1);
    assert_int_equal(c.rim_stiff, 0);
    assert_true(c.pressure_on == 1 && c.p_atm == 0.1 && c.p_hat == 0 && c.p_steps == 10);
    assert_true(c.hands_on == 1 && c.K_tau == 14 && c.hands_protocol == TP_HANDS_DURING_RAMP);
    assert_true(c.cm_on == 1 && c.K_cm == 0.5);
    assert_true(c.scene == TP_SCENE_PRESSURIZE && c.theta_max_deg == 60 && c.max_steps == 400);
    assert_true(c.kappa_max == 0.5 && c.ds0 == 0.5 && c.ds_min == 1e-4 && c.ds_max == 2);
    assert_true(c.solver == TP_SOLVER_NEWTON && c.ftol == 1e-9 && c.xtol == 1e-10);
    assert_true(c.maxiter == 50 && c.indefinite == TP_INDEF_SHIFT);
    assert_true(c.eigen_on == 1 && c.nev == 6 && c.eig_tol == 1e-10 && c.event_tol == 1e-6);
    assert_true(c.outdir[0] == 0 && c.write_states == 1 && c.write_hessian == 0 && c.threads == 0);
}

/* ---- a good file ------------------------------------------------------- */

static const char good_text[] =
    "; a good case with every kind of value\n"
    "[geometry]\n"
    "  R0_um = 0.3        ; indented, with an inline comment\n"
    "  L_over_R0 = 12\n" /* indented after a key: inih alone would take it as a continuation */
    "\n"
    "[ mesh ]\n"
    "edge = 0.08\n"
    "align = longitudinal\n"
    "[material]\n"
    "rim_stiff = yes\n"
    "alpha = 0.01\n"
    "[pressure]\n"
    "p_hat = 0.05\n"
    "steps = 20\n"
    "[hands]\n"
    "protocol = after_ramp\n"
    "on = Off\n"
    "[protocol]\n"
    "scene = bend\n"
    "theta_max_deg = 90\n"
    "ds_min = 0.001\n"
    "[solver]\n"
    "method = cg\n"
    "ftol = 1e-8\n"
    "[output]\n"
    "dir = \"runs/custom dir\"\n"
    "hessian = ON\n"
    "threads = 4\n"
    "# a hash comment\n";

static void test_good_file(void **state)
{
    char dir[] = "/tmp/tp_test_case_XXXXXX", path[256];
    assert_non_null(mkdtemp(dir));
    snprintf(path, sizeof path, "%s/good_case.ini", dir);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(good_text, f);
    fclose(f);

    tp_case c, d;
    tp_case_defaults(&c);
    d = c;
    int rc = tp_case_read(&c, path);
    if (rc) fail_msg("%s", tp_error_msg());
    assert_string_equal(c.name, "good_case");
    assert_string_equal(c.source, path);
    assert_true(c.R0_um == 0.3 && c.L_over_R0 == 12 && c.edge == 0.08);
    assert_int_equal(c.align, TP_ALIGN_LONGITUDINAL);
    assert_true(c.rim_stiff == 1 && c.alpha == 0.01 && c.p_hat == 0.05 && c.p_steps == 20);
    assert_true(c.hands_protocol == TP_HANDS_AFTER_RAMP && c.hands_on == 0);
    assert_true(c.scene == TP_SCENE_BEND && c.theta_max_deg == 90 && c.ds_min == 0.001);
    assert_true(c.solver == TP_SOLVER_CG && c.ftol == 1e-8);
    assert_string_equal(c.outdir, "runs/custom dir");
    assert_true(c.write_hessian == 1 && c.threads == 4);
    /* Keys the file does not mention keep what c held. */
    assert_true(c.E_MPa == d.E_MPa && c.nev == d.nev && c.K_cm == d.K_cm && c.p_atm == d.p_atm);
    assert_int_equal(tp_case_validate(&c), TP_OK);

    /* Reading on top: a second file overrides, and duplicates are per file. */
    snprintf(path, sizeof path, "%s/more.ini", dir);
    f = fopen(path, "w");
    assert_non_null(f);
    fputs("[mesh]\nedge = 0.05\n", f);
    fclose(f);
    assert_int_equal(tp_case_read(&c, path), TP_OK);
    assert_true(c.edge == 0.05 && c.L_over_R0 == 12);
    assert_string_equal(c.name, "more");
    unlink(path);
    snprintf(path, sizeof path, "%s/good_case.ini", dir);
    unlink(path);
    rmdir(dir);

    tp_case_defaults(&c);
    assert_int_equal(tp_case_read(&c, "tests/cases_bad/no_such_file.ini"), TP_ERR_IO);
    assert_has(tp_error_msg(), "tests/cases_bad/no_such_file.ini: cannot open case file");
}

/* ---- bad files --------------------------------------------------------- */

static void test_bad_syntax(void **state)
{
    /* Line 9 holds an unknown key too: the earlier syntax error must win. */
    expect_bad("tests/cases_bad/syntax_error.ini", "tests/cases_bad/syntax_error.ini:7: syntax error "
               "(expected 'key = value' or '[section]')", NULL);
    expect_bad("tests/cases_bad/long_line.ini", "long_line.ini:2: line longer than", NULL);
}

static void test_bad_names(void **state)
{
    expect_bad("tests/cases_bad/unknown_key.ini",
               "tests/cases_bad/unknown_key.ini:3: unknown key 'solver.tolerance' in section "
               "[solver]; keys of [solver]: method, ftol, xtol, maxiter, indefinite", NULL);
    expect_bad("tests/cases_bad/unknown_section.ini",
               "unknown_section.ini:4: unknown section [solvers]; sections: geometry, mesh, "
               "material, pressure, hands, cm, protocol, solver, analysis, output", NULL);
    expect_bad("tests/cases_bad/key_outside_section.ini",
               "key_outside_section.ini:2: key 'edge' outside any section; it belongs under [mesh]",
               NULL);
    expect_bad("tests/cases_bad/duplicate_key.ini",
               "duplicate_key.ini:7: key 'mesh.edge' given twice (lines 3 and 7)", NULL);
}

static void test_bad_types(void **state)
{
    expect_bad("tests/cases_bad/bad_double.ini", "bad_double.ini:2: key 'mesh.edge' = '0.1x' is "
               "not a number: allowed 0 < edge < 1 (in units of R0)", NULL);
    expect_bad("tests/cases_bad/inf_value.ini", "inf_value.ini:2: key 'solver.ftol' = 'inf' is not "
               "a number: allowed ftol > 0 (in units of Y*R0)", NULL);
    expect_bad("tests/cases_bad/bad_int.ini", "bad_int.ini:5: key 'pressure.steps' = '3.5' is not "
               "an integer: allowed 1 <= steps <= 10000", NULL);
    expect_bad("tests/cases_bad/bad_bool.ini", "bad_bool.ini:2: key 'hands.on' = 'maybe' is not a "
               "boolean: allowed true/false, yes/no, on/off, 1/0", NULL);
    expect_bad("tests/cases_bad/bad_enum.ini", "bad_enum.ini:3: key 'solver.method' = 'Newton' is "
               "not a valid choice: allowed one of newton, cg", NULL);
}

static void test_bad_ranges(void **state)
{
    expect_bad("tests/cases_bad/out_of_range.ini", "out_of_range.ini:3: key 'analysis.nev' = '100' "
               "is out of range: allowed 1 <= nev <= 64", NULL);
    expect_bad("tests/cases_bad/short_tube.ini", "short_tube.ini:3: key 'geometry.L_over_R0' = "
               "'1.5' is out of range: allowed L_over_R0 >= 2 (in units of R0)", NULL);
    expect_bad("tests/cases_bad/edge_too_long.ini", "tests/cases_bad/edge_too_long.ini:12: key "
               "'mesh.edge' = '1.5' is out of range: allowed 0 < edge < 1 (in units of R0)", NULL);
    assert_string_equal(tp_error_msg(), "tests/cases_bad/edge_too_long.ini:12: key 'mesh.edge' = "
                        "'1.5' is out of range: allowed 0 < edge < 1 (in units of R0)");
}

static void test_bad_cross_field(void **state)
{
    /* p_hat = 1 atm * 0.101325 * 0.25 / (50 * 2e-3) = 0.2533. */
    expect_bad("tests/cases_bad/pressure_validity.ini", "pressure.p_atm = 1", "material.E_MPa = 50",
               "material.t_nm = 2", "geometry.R0_um = 0.25", "p_hat = p R0 / (E t) = 0.2533",
               "allowed p_hat <= 0.2", NULL);
    expect_bad("tests/cases_bad/ds_order.ini", "protocol.ds_min = 1, protocol.ds0 = 0.5, "
               "protocol.ds_max = 2: allowed protocol.ds_min <= protocol.ds0 <= protocol.ds_max", NULL);
    /* e = sqrt(2 * 2 pi (48 + 1) / (sqrt(3) 300)) = 1.0886; edge < 1 needs n >= 356. */
    expect_bad("tests/cases_bad/nvert_coarse.ini", "mesh.nvert = 300", "geometry.L_over_R0 = 48",
               "about 1.09 R0", "allowed edge < 1 R0, i.e. mesh.nvert >= 356", NULL);
    /* alpha = 0.8 / sqrt(32/3) = 0.2449. */
    expect_bad("tests/cases_bad/thick_wall.ini", "material.t_nm = 200", "geometry.R0_um = 0.25",
               "= 0.2449", "allowed 1e-5 <= alpha <= 0.2", NULL);
}

/* The limits sit where the formulas put them: a relative margin of 1e-9 is
 * far above the rounding of the formulas (~1e-15) and far below what a wrong
 * constant would move them (0.101325 vs 0.1 is 1.3%, nu = 0.3 vs 1/3 is 1%). */
static void test_thresholds(void **state)
{
    tp_case c;
    tp_case_defaults(&c);
    const double margin = 1e-9;
    /* p_hat = 0.2 <=> p_atm = 0.2 E t / (0.101325 R0), all in MPa, um. */
    double p_star = 0.2 * c.E_MPa * c.t_nm * 1e-3 / (0.101325 * c.R0_um);
    assert_rel(p_star, 0.78954, 1e-5);
    c.p_atm = p_star * (1 - margin);
    assert_int_equal(tp_case_validate(&c), TP_OK);
    c.p_atm = p_star * (1 + margin);
    assert_int_equal(tp_case_validate(&c), TP_ERR_INPUT);
    c.p_hat = 0.1; /* a given p_hat overrides p_atm */
    assert_int_equal(tp_case_validate(&c), TP_OK);
    c.p_hat = 0;
    c.pressure_on = 0; /* and so does switching pressure off */
    assert_int_equal(tp_case_validate(&c), TP_OK);

    /* alpha = (t/R0) / sqrt(12 (1 - 1/9)) reaches 0.2 and 1e-5 at these thicknesses. */
    tp_case_defaults(&c);
    c.pressure_on = 0;
    double k = sqrt(12.0 * 8.0 / 9.0) * c.R0_um * 1e3;
    double t_hi = 0.2 * k, t_lo = 1e-5 * k;
    assert_rel(t_hi, 163.299, 1e-5);
    c.t_nm = t_hi * (1 - margin);
    assert_int_equal(tp_case_validate(&c), TP_OK);
    c.t_nm = t_hi * (1 + margin);
    assert_int_equal(tp_case_validate(&c), TP_ERR_INPUT);
    c.t_nm = t_lo * (1 + margin);
    assert_int_equal(tp_case_validate(&c), TP_OK);
    c.t_nm = t_lo * (1 - margin);
    assert_int_equal(tp_case_validate(&c), TP_ERR_INPUT);
    c.alpha = 0.01; /* a given alpha is not derived */
    assert_int_equal(tp_case_validate(&c), TP_OK);

    /* Edge from nvert: V vertices -> 2V - 4 ~ 2V triangles of area (sqrt3/4) e^2. */
    tp_case_defaults(&c);
    c.L_over_R0 = 48;
    double area = 2 * M_PI * 48 + 2 * M_PI;
    long n_min = (long)ceil(2 * area / sqrt(3.0));
    assert_int_equal(n_min, 356);
    c.nvert = n_min;
    assert_int_equal(tp_case_validate(&c), TP_OK);
    c.nvert = n_min - 1;
    assert_int_equal(tp_case_validate(&c), TP_ERR_INPUT);

    /* ds order is inclusive at both ends. */
    tp_case_defaults(&c);
    c.ds_min = c.ds0 = c.ds_max = 1;
    assert_int_equal(tp_case_validate(&c), TP_OK);
    c.ds_max = 0.999;
    assert_int_equal(tp_case_validate(&c), TP_ERR_INPUT);

    /* Values set behind the parser's back are range-checked, NaN included. */
    tp_case_defaults(&c);
    c.edge = NAN;
    assert_int_equal(tp_case_validate(&c), TP_ERR_INPUT);
    assert_has(tp_error_msg(), "case 'case': key 'mesh.edge' = 'nan' is out of range: allowed 0 < edge < 1");
    tp_case_defaults(&c);
    c.nev = 65;
    assert_int_equal(tp_case_validate(&c), TP_ERR_INPUT);
    assert_has(tp_error_msg(), "1 <= nev <= 64");
    tp_case_defaults(&c);
    c.solver = 7;
    assert_int_equal(tp_case_validate(&c), TP_ERR_INPUT);
    assert_has(tp_error_msg(), "one of newton, cg");
}

/* ---- --set ------------------------------------------------------------- */

static void test_set(void **state)
{
    tp_case c, before;
    tp_case_defaults(&c);
    assert_int_equal(tp_case_set(&c, "mesh.edge=0.2"), TP_OK);
    assert_true(c.edge == 0.2);
    assert_int_equal(tp_case_set(&c, "edge=0.3"), TP_OK); /* bare name, unique */
    assert_true(c.edge == 0.3);
    assert_int_equal(tp_case_set(&c, " solver.method = cg "), TP_OK);
    assert_int_equal(c.solver, TP_SOLVER_CG);
    assert_int_equal(tp_case_set(&c, "nvert=5000"), TP_OK);
    assert_int_equal(c.nvert, 5000);
    assert_int_equal(tp_case_set(&c, "output.dir=runs/x"), TP_OK);
    assert_string_equal(c.outdir, "runs/x");
    assert_int_equal(tp_case_set(&c, "output.dir="), TP_OK);
    assert_string_equal(c.outdir, "");
    assert_int_equal(tp_case_set(&c, "cm.on=no"), TP_OK);
    assert_int_equal(c.cm_on, 0);

    memcpy(&before, &c, sizeof c);
    assert_int_equal(tp_case_set(&c, "mesh.edge=abc"), TP_ERR_INPUT);
    assert_has(tp_error_msg(), "--set mesh.edge=abc: key 'mesh.edge' = 'abc' is not a number");
    assert_int_equal(tp_case_set(&c, "edge=nan"), TP_ERR_INPUT);
    assert_has(tp_error_msg(), "--set edge=nan: key 'mesh.edge' = 'nan' is not a number");
    assert_int_equal(tp_case_set(&c, "mesh.edge="), TP_ERR_INPUT);
    assert_has(tp_error_msg(), "is not a number");
    assert_int_equal(tp_case_set(&c, "mesh.nvert=100"), TP_ERR_INPUT);
    assert_has(tp_error_msg(), "is out of range: allowed nvert = 0 or nvert >= 200");
    assert_int_equal(tp_case_set(&c, "material.alpha=0.3"), TP_ERR_INPUT);
    assert_has(tp_error_msg(), "allowed alpha = 0 or 1e-5 <= alpha <= 0.2");
    assert_int_equal(tp_case_set(&c, "threads=99999999999999999999"), TP_ERR_INPUT);
    assert_has(tp_error_msg(), "is out of range: allowed 0 <= threads <= 256");
    assert_int_equal(tp_case_set(&c, "on=0"), TP_ERR_INPUT);
    assert_has(tp_error_msg(), "--set on=0: key 'on' is ambiguous; candidates: pressure.on, hands.on, cm.on");
    assert_int_equal(tp_case_set(&c, "tolerance=1"), TP_ERR_INPUT);
    assert_has(tp_error_msg(), "--set tolerance=1: unknown key 'tolerance'");
    assert_int_equal(tp_case_set(&c, "solver.tolerance=1"), TP_ERR_INPUT);
    assert_has(tp_error_msg(), "unknown key 'solver.tolerance'; keys of [solver]: method, ftol");
    assert_int_equal(tp_case_set(&c, "solvers.ftol=1"), TP_ERR_INPUT);
    assert_has(tp_error_msg(), "unknown section 'solvers'");
    assert_int_equal(tp_case_set(&c, "mesh.edge"), TP_ERR_INPUT);
    assert_has(tp_error_msg(), "--set mesh.edge: expected section.key=value");
    assert_memory_equal(&c, &before, sizeof c); /* failed --set changes nothing */
}

/* A resume's --set: resumable keys change, any other key is refused
 * (the case unchanged), unless the value is the one it already has. */
static void test_set_resumed(void **state)
{
    tp_case c, before;
    tp_case_defaults(&c);
    assert_int_equal(tp_case_set_resumed(&c, "protocol.theta_max_deg=30"), TP_OK);
    assert_true(c.theta_max_deg == 30);
    assert_int_equal(tp_case_set_resumed(&c, "ds_max=0.5"), TP_OK);
    assert_true(c.ds_max == 0.5);
    assert_int_equal(tp_case_set_resumed(&c, "analysis.relax_descent=newton"), TP_OK);
    assert_int_equal(tp_case_set_resumed(&c, "output.threads=2"), TP_OK);
    assert_int_equal(c.threads, 2);
    assert_int_equal(tp_case_set_resumed(&c, "solver.ftol=1e-9"), TP_OK); /* its value already */
    memcpy(&before, &c, sizeof c);
    assert_int_equal(tp_case_set_resumed(&c, "mesh.nvert=500"), TP_ERR_INPUT);
    assert_has(tp_error_msg(), "--set mesh.nvert=500: a resume cannot change mesh.nvert");
    assert_has(tp_error_msg(), "a resume can change: protocol.theta_max_deg, protocol.max_steps");
    assert_int_equal(tp_case_set_resumed(&c, "solver.ftol=1e-8"), TP_ERR_INPUT);
    assert_int_equal(tp_case_set_resumed(&c, "output.dir=elsewhere"), TP_ERR_INPUT);
    assert_has(tp_error_msg(), "cannot change output.dir");
    assert_int_equal(tp_case_set_resumed(&c, "pressure.p_hat=0.05"), TP_ERR_INPUT);
    assert_int_equal(tp_case_set_resumed(&c, "ds_max=abc"), TP_ERR_INPUT); /* tp_case_set's errors */
    assert_has(tp_error_msg(), "is not a number");
    assert_memory_equal(&c, &before, sizeof c);
    /* Every resumable key is a limit, a step, or an analysis or output
     * setting: none of geometry, mesh, material, pressure, hands, cm. */
    int n;
    const tp_option *t = tp_options(&n);
    int k = 0;
    for (int i = 0; i < n; i++) {
        if (!t[i].resumable) continue;
        k++;
        assert_true(!strcmp(t[i].section, "protocol") || !strcmp(t[i].section, "solver") ||
                    !strcmp(t[i].section, "analysis") || !strcmp(t[i].section, "output"));
    }
    assert_true(k >= 10);
}

/* ---- reference and JSON ------------------------------------------------ */

static void test_print_keys(void **state)
{
    int n;
    const tp_option *t = tp_options(&n);
    for (int md = 0; md <= 1; md++) {
        char *buf = NULL, key[160];
        size_t len = 0;
        FILE *f = open_memstream(&buf, &len);
        assert_non_null(f);
        tp_case_print_keys(f, md);
        fclose(f);
        if (md) assert_has(buf, "| key | type | default | unit | allowed | resume | meaning |\n|---|");
        for (int i = 0; i < n; i++) {
            snprintf(key, sizeof key, md ? "| `%s.%s` |" : "%s.%s ", t[i].section, t[i].name);
            assert_has(buf, key);
        }
        if (!md) {
            assert_has(buf, "largest continuation step [--resume --set may change it]\n");
            assert_has(buf, "convergence: RMS force per vertex\n"); /* solver.ftol: not resumable */
        }
        if (md) {
            assert_has(buf, "| **[mesh]** |");
            assert_has(buf, "| `mesh.edge` | double | `0.1` | R0 | `0 < edge < 1` |  |");
            assert_has(buf, "| `protocol.theta_max_deg` | double | `60` | deg | `0 <= theta_max_deg <= 170` | yes |");
            /* Every row of the table has the 7 cells of the header. */
            for (char *line = strtok(buf, "\n"); line; line = strtok(NULL, "\n")) {
                int bars = 0;
                for (char *p = line; *p; p++) bars += *p == '|' && (p == line || p[-1] != '\\');
                if (bars != 8) fail_msg("row with %d cells: %s", bars - 1, line);
            }
        }
        free(buf);
    }
}

static void test_json(void **state)
{
    int n;
    tp_options(&n);
    tp_case c;
    tp_case_defaults(&c);
    c.edge = 0.07;
    c.write_hessian = 1;
    cJSON *o = cJSON_CreateObject();
    tp_case_to_json(&c, o);
    assert_int_equal(cJSON_GetArraySize(o), n);
    cJSON *it = cJSON_GetObjectItemCaseSensitive(o, "mesh.edge");
    assert_true(cJSON_IsNumber(it) && it->valuedouble == 0.07);
    assert_true(cJSON_IsString(cJSON_GetObjectItemCaseSensitive(o, "mesh.align")));
    assert_string_equal(cJSON_GetObjectItemCaseSensitive(o, "mesh.align")->valuestring, "circumferential");
    assert_true(cJSON_IsTrue(cJSON_GetObjectItemCaseSensitive(o, "output.hessian")));
    assert_true(cJSON_IsFalse(cJSON_GetObjectItemCaseSensitive(o, "material.rim_stiff")));
    assert_int_equal(cJSON_GetObjectItemCaseSensitive(o, "protocol.max_steps")->valueint, 400);
    assert_string_equal(cJSON_GetObjectItemCaseSensitive(o, "output.dir")->valuestring, "");
    cJSON_Delete(o);
}

/* The case library: every .ini file in cases/ reads and validates, opens with
 * a comment saying what it reproduces and what it costs on a 2-core machine
 * (the rule for cases/; "2-core" must appear in the header). */
static void test_case_library(void **state)
{
    (void)state;
    DIR *d = opendir("cases");
    assert_non_null(d);
    int n = 0;
    for (struct dirent *e; (e = readdir(d));) {
        size_t l = strlen(e->d_name);
        if (l < 5 || strcmp(e->d_name + l - 4, ".ini")) continue;
        char path[600], head[4096];
        snprintf(path, sizeof path, "cases/%s", e->d_name);
        tp_case c;
        tp_case_defaults(&c);
        if (tp_case_read(&c, path) != TP_OK || tp_case_validate(&c) != TP_OK)
            fail_msg("%s: %s", path, tp_error_msg());
        FILE *f = fopen(path, "r");
        assert_non_null(f);
        size_t k = fread(head, 1, sizeof head - 1, f);
        fclose(f);
        head[k] = 0;
        char *sect = strchr(head, '[');
        if (sect) *sect = 0; /* the comment block before the first section */
        if (head[0] != ';' || !strstr(head, "2-core")) fail_msg("%s: no header comment with its cost on a 2-core machine", path);
        n++;
    }
    closedir(d);
    assert_true(n >= 9);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_table_covers_struct),
        cmocka_unit_test(test_case_library),
        cmocka_unit_test(test_defaults),
        cmocka_unit_test(test_good_file),
        cmocka_unit_test(test_bad_syntax),
        cmocka_unit_test(test_bad_names),
        cmocka_unit_test(test_bad_types),
        cmocka_unit_test(test_bad_ranges),
        cmocka_unit_test(test_bad_cross_field),
        cmocka_unit_test(test_thresholds),
        cmocka_unit_test(test_set),
        cmocka_unit_test(test_set_resumed),
        cmocka_unit_test(test_print_keys),
        cmocka_unit_test(test_json),
    };
    return cmocka_run_group_tests_name("case", tests, NULL, NULL);
}
