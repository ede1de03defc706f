/* test_resume.c - nothing lost, and the same numbers whatever the threads:
 *  - a bending run killed with SIGKILL after a few rows and resumed with
 *    tp_run_resume gives the rows of an uninterrupted run, also when the
 *    checkpoint slot its .json does not name holds a half-written state;
 *  - SIGTERM stops a run cleanly, inside a continuation step or after a
 *    checkpoint (status "interrupted", exit status 128 + 15), and it
 *    resumes to the same rows;
 *  - the same run with 1 and 2 OpenMP threads gives the same rows;
 *  - a run killed past its first instability resumes to the same rows,
 *    theta_w included: its reference curvature (the instability's state)
 *    is recomputed from modes/event_01.vtu, and without that file the
 *    resume is refused (exit status 2) rather than writing other numbers;
 *  - SIGTERM during a branch switch, in the known branch's reference and in
 *    a relaxation, and during an event's location stops the run there (not
 *    after the event), and the resume repeats the event to the rows of an
 *    uninterrupted run;
 *  - the writer keeps the checkpoint before the last, and --resume
 *    --previous repeats the last step from it to the same rows;
 *  - --resume --set changes resumable keys only: a finished run extended
 *    by protocol.max_steps gives the rows of the longer uninterrupted run,
 *    a lowered ds_max holds the later steps, case.json and summary.json's
 *    "resumes" history record what changed; a key the state depends on is
 *    refused (exit status 2) with nothing written.
 * "The same": every column to 1e-10 relative, where energy columns are
 * relative to the total energy (a term that vanishes to round-off, such as
 * the aligned lids' E_cm ~ 1e-33, carries no digits of its own), except
 * the RMS residual and the wall time: the residual is round-off noise below
 * the force tolerance (a fresh process's BLAS may round differently at the
 * last bit), so both runs' residuals are only checked to lie below ftol. */
#include <signal.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "testrun.h"
#include "run/checkpoint.h"

static void the_case(tp_case *c, const char *dir, int threads)
{
    tp_case_defaults(c);
    c->scene = TP_SCENE_BEND;
    c->L_over_R0 = 4;
    c->edge = 0.2;
    c->alpha = 0.02;
    c->p_hat = 0.1;
    c->p_steps = 2;
    c->ds0 = 1;
    c->ds_max = 2;
    c->max_steps = 8;
    c->nev = 4;
    c->write_states = 0;
    c->threads = threads;
}

static int run_here(const char *dir, int threads)
{
    tp_case c;
    the_case(&c, dir, threads);
    return tu_run_case(&c, dir, "resume");
}

static long rows_of(const char *dir)
{
    char p[1200];
    snprintf(p, sizeof p, "%s/branch.csv", dir);
    FILE *f = fopen(p, "r");
    if (!f) return 0;
    long n = 0;
    for (int ch; (ch = fgetc(f)) != EOF;) n += ch == '\n';
    fclose(f);
    return n - 1;
}

static const char resume_ini[] =
    "[geometry]\nL_over_R0 = 4\n[mesh]\nedge = 0.2\n[material]\nalpha = 0.02\n[pressure]\np_hat = 0.1\n"
    "steps = 2\n[protocol]\nscene = bend\nds0 = 1\nds_max = 2\nmax_steps = 8\n[analysis]\nnev = 4\n";

/* The rows checkpoint.json has seen (-1: none yet). */
static long ckpt_rows(const char *dir)
{
    char p[1200];
    snprintf(p, sizeof p, "%s/checkpoint.json", dir);
    if (access(p, F_OK) != 0) return -1;
    const char *s = strstr(tu_read_file(p), "\"nrows\":");
    return s ? strtol(s + 8, NULL, 10) : -1;
}

/* Writes DIR.ini (body: every section but [output]) and starts the run in
 * a child: with log NULL quiet, otherwise with its stderr in log. The child
 * execs the program (TP_BIN) rather than calling the library after fork():
 * the OpenMP runtime of a forked process is not usable. */
static pid_t start_run(const char *dir, const char *body, const char *log)
{
    const char *bin = getenv("TP_BIN");
    if (!bin) skip();
    char cmd[1200], ini[1200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s' && mkdir -p build/test-runs", dir);
    assert_int_equal(system(cmd), 0);
    snprintf(ini, sizeof ini, "%s.ini", dir);
    FILE *f = fopen(ini, "w");
    assert_non_null(f);
    fprintf(f, "%s[output]\nstates = false\ndir = %s\n", body, dir);
    fclose(f);
    if (log) remove(log);
    fflush(NULL);
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        if (log && !freopen(log, "w", stderr)) _exit(126);
        if (log) execl(bin, bin, "run", ini, (char *)NULL);
        else execl(bin, bin, "run", ini, "--quiet", (char *)NULL);
        _exit(127);
    }
    return pid;
}

/* Runs the case in a child (start_run), sends sig once the run has written
 * `rows` rows and a checkpoint, returns the child's wait status. With
 * `settled`, only once checkpoint.json has seen every row written: the kill
 * then falls inside a continuation step, never between the writes of
 * checkpoint.bin and checkpoint.json (a pair the resume refuses; the writer
 * does not yet keep the previous pair for that). */
static int run_ini_and_signal(const char *dir, const char *body, int sig, long rows, int settled)
{
    const pid_t pid = start_run(dir, body, NULL);
    char ck[1200];
    snprintf(ck, sizeof ck, "%s/checkpoint.json", dir);
    int st;
    while (rows_of(dir) < rows || access(ck, F_OK) != 0 || (settled && ckpt_rows(dir) != rows_of(dir))) {
        if (waitpid(pid, &st, WNOHANG) == pid) fail_msg("the run in %s ended before the signal (status %d)", dir, st);
        usleep(20000);
    }
    kill(pid, sig);
    assert_int_equal(waitpid(pid, &st, 0), pid);
    return st;
}

/* Unsettled: the kill comes as soon as the row is in branch.csv, which is
 * just before that row's checkpoint is written - often between its .bin and
 * its .json. The writer's two slots keep the previous pair whole there. */
static int run_and_signal(const char *dir, int sig, long rows)
{
    return run_ini_and_signal(dir, resume_ini, sig, rows, 0);
}

typedef struct { int ncol, nrow; char names[64][32]; double v[64][64]; char label[64][32]; } tab;

static void read_tab(const char *dir, tab *t)
{
    char p[1200], line[1 << 14];
    snprintf(p, sizeof p, "%s/branch.csv", dir);
    FILE *f = fopen(p, "r");
    assert_non_null(f);
    memset(t, 0, sizeof *t);
    assert_non_null(fgets(line, sizeof line, f));
    for (char *s = strtok(line, ",\n"); s; s = strtok(NULL, ",\n")) snprintf(t->names[t->ncol++], 32, "%s", s);
    while (fgets(line, sizeof line, f) && t->nrow < 64) {
        char *s = strtok(line, ",\n");
        snprintf(t->label[t->nrow], 32, "%s", s);
        for (int j = 1; j < t->ncol; j++) t->v[t->nrow][j] = strtod(strtok(NULL, ",\n"), NULL);
        t->nrow++;
    }
    fclose(f);
}

static void same_rows(const char *da, const char *db)
{
    static tab a, b;
    read_tab(da, &a);
    read_tab(db, &b);
    assert_int_equal(a.ncol, b.ncol);
    assert_int_equal(a.nrow, b.nrow);
    assert_true(a.nrow >= 6);
    int jE = -1;
    for (int j = 1; j < a.ncol; j++) if (!strcmp(a.names[j], "E_total")) jE = j;
    assert_true(jE > 0);
    for (int i = 0; i < a.nrow; i++) {
        assert_string_equal(a.label[i], b.label[i]);
        for (int j = 1; j < a.ncol; j++) {
            const char *n = a.names[j];
            if (!strcmp(n, "wall_s")) continue;
            if (!strcmp(n, "residual")) {
                assert_true(a.v[i][j] < 1e-9 && b.v[i][j] < 1e-9);
                continue;
            }
            double scale = !strncmp(n, "E_", 2) ? fabs(a.v[i][jE]) : fmax(fabs(a.v[i][j]), fabs(b.v[i][j]));
            if (!(fabs(a.v[i][j] - b.v[i][j]) <= 1e-10 * scale))
                fail_msg("row %d column %s: %.17g against %.17g", i, n, a.v[i][j], b.v[i][j]);
        }
    }
}

static void test_sigkill_resume(void **s)
{
    assert_int_equal(run_here("build/test-runs/resume-a", 0), 0);
    int st = run_and_signal("build/test-runs/resume-b", SIGKILL, 4);
    assert_true(WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL);
    /* The worst moment, made certain: a kill after the next state's .bin
     * was written into the free slot but before the .json named it. The
     * .json still names its own slot, and the resume must not care what
     * the other one holds. */
    const char *js = tu_read_file("build/test-runs/resume-b/checkpoint.json");
    const char *other = strstr(js, "\"checkpoint.1.bin\"") ? "build/test-runs/resume-b/checkpoint.0.bin"
                                                             : "build/test-runs/resume-b/checkpoint.1.bin";
    assert_non_null(strstr(js, "\"bin\":"));
    FILE *f = fopen(other, "w");
    assert_non_null(f);
    fputs("TPCKPT1 a half-written state", f);
    fclose(f);
    tp_run_flags fl = { 0 };
    assert_int_equal(tp_run_resume("build/test-runs/resume-b", &fl), 0);
    same_rows("build/test-runs/resume-a", "build/test-runs/resume-b");
}

/* SIGTERM as soon as the third row is in branch.csv: it lands in the
 * row's checkpoint writes or in the next step; the run stops after that
 * checkpoint or inside the step (at a corrector iteration, cont.h; the
 * step's describe is not polled, so then after the step's checkpoint), and
 * either way resumes to the same rows. test_cont's test_stop_flag checks
 * that an interrupted step leaves the accepted point as it was. */
static void test_sigterm_clean(void **s)
{
    int st = run_and_signal("build/test-runs/resume-c", SIGTERM, 3);
    assert_true(WIFEXITED(st));
    assert_int_equal(WEXITSTATUS(st), 128 + SIGTERM);
    const char *buf = tu_read_file("build/test-runs/resume-c/summary.json");
    assert_non_null(strstr(buf, "\"status\":\t\"interrupted\""));
    tp_run_flags fl = { 0 };
    assert_int_equal(tp_run_resume("build/test-runs/resume-c", &fl), 0);
    same_rows("build/test-runs/resume-a", "build/test-runs/resume-c");
}

/* Past the first instability. A thick pressurized tube (alpha 0.03,
 * p_hat 0.1, L 3 R0, edge 0.3 R0) loses stability at step 12 (theta 20.3
 * deg); without switching the run follows the now unstable branch, at a
 * steady step, to step 16. The kill comes once the second row after the
 * event's is written, so the last checkpoint is at least one step past the
 * event: the resumed run does not see the event again, and needs theta_w's
 * reference. Not earlier: resumed from the checkpoint written right after
 * the event, the next row agrees only to the corrector's tolerance (N_z and
 * eig1 to 2.6e-10 relative; the uninterrupted run's first step after a
 * location differs from the resumed one's at that level), a continuation
 * matter outside these columns. Nor a case whose branch folds soon after
 * the event (p_hat 0.02: steps halving), where the step accepted depends on
 * the state's last bits, which two processes round differently. */
static const char onset_ini[] =
    "[geometry]\nL_over_R0 = 3\n[mesh]\nedge = 0.3\n[material]\nalpha = 0.03\n[pressure]\np_hat = 0.1\n"
    "steps = 2\n[protocol]\nscene = bend\nds0 = 2\nds_max = 2\nmax_steps = 16\n[analysis]\nnev = 1\n"
    "event_tol = 1e-3\nswitch = false\n";

static void onset_case(tp_case *c)
{
    tp_case_defaults(c);
    c->scene = TP_SCENE_BEND;
    c->L_over_R0 = 3;
    c->edge = 0.3;
    c->alpha = 0.03;
    c->p_hat = 0.1;
    c->p_steps = 2;
    c->ds0 = c->ds_max = 2;
    c->max_steps = 16;
    c->nev = 1;
    c->event_tol = 1e-3;
    c->switch_on = 0;
    c->write_states = 0;
}

static void test_resume_past_onset(void **s)
{
    tp_case c;
    onset_case(&c);
    assert_int_equal(tu_run_case(&c, "build/test-runs/resume-onset-a", "resume"), 0);
    /* the comparison must not be one of zeros: theta_w is 0 up to the
     * detecting row and positive after the located event */
    static tab a;
    read_tab("build/test-runs/resume-onset-a", &a);
    int jw = -1, jn = -1;
    for (int j = 1; j < a.ncol; j++) {
        if (!strcmp(a.names[j], "theta_w_deg")) jw = j;
        if (!strcmp(a.names[j], "neg")) jn = j;
    }
    assert_true(jw > 0 && jn > 0);
    int first = -1;
    for (int i = 0; i < a.nrow && first < 0; i++)
        if (a.v[i][jn] > 0) first = i;
    assert_true(first >= 3 && first + 3 < a.nrow);
    for (int i = 0; i <= first; i++) assert_true(a.v[i][jw] == 0);
    for (int i = first + 1; i < a.nrow; i++) assert_true(a.v[i][jw] > 0 && a.v[i][jw] <= 180);

    int st = run_ini_and_signal("build/test-runs/resume-onset-b", onset_ini, SIGKILL, first + 3, 1);
    assert_true(WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL);
    const char *ev = tu_read_file("build/test-runs/resume-onset-b/events.json");
    assert_non_null(strstr(ev, "\"first_instability\":\ttrue"));
    /* a copy without the instability's state: the resume is refused */
    assert_int_equal(system("rm -rf build/test-runs/resume-onset-c && cp -r build/test-runs/resume-onset-b "
                            "build/test-runs/resume-onset-c && rm build/test-runs/resume-onset-c/modes/event_01.vtu"),
                     0);
    tp_run_flags fl = { 0 };
    assert_int_equal(tp_run_resume("build/test-runs/resume-onset-c", &fl), 2);
    const char *sum = tu_read_file("build/test-runs/resume-onset-c/summary.json");
    assert_non_null(strstr(sum, "modes/event_01.vtu is missing"));
    assert_int_equal(tp_run_resume("build/test-runs/resume-onset-b", &fl), 0);
    same_rows("build/test-runs/resume-onset-a", "build/test-runs/resume-onset-b");
}

/* The onset case with switching: the switch (about 1.2 s on an idle
 * machine: 0.25 s the known branch's reference, then two relaxations of
 * about 0.5 s each) follows the event's log line. The child's log (stderr,
 * not --quiet) is polled every 2 ms for a trigger line: "event 1:" comes
 * just before the reference, the first "relax: 300 CG" inside the
 * relaxations. */
static const char switch_ini[] =
    "[geometry]\nL_over_R0 = 3\n[mesh]\nedge = 0.3\n[material]\nalpha = 0.03\n[pressure]\np_hat = 0.1\n"
    "steps = 2\n[protocol]\nscene = bend\nds0 = 2\nds_max = 2\nmax_steps = 14\n[analysis]\nnev = 1\n"
    "event_tol = 1e-3\n";

static int run_and_signal_at(const char *dir, const char *body, int sig, const char *trigger)
{
    char log[1200];
    snprintf(log, sizeof log, "%s.log", dir);
    const pid_t pid = start_run(dir, body, log);
    int st;
    for (;;) {
        FILE *g = fopen(log, "r");
        int seen = 0;
        if (g) {
            char line[4096];
            while (!seen && fgets(line, sizeof line, g)) seen = strstr(line, trigger) != NULL;
            fclose(g);
        }
        if (seen) break;
        if (waitpid(pid, &st, WNOHANG) == pid) fail_msg("the run in %s ended before '%s' (status %d)", dir, trigger, st);
        usleep(2000);
    }
    kill(pid, sig);
    assert_int_equal(waitpid(pid, &st, 0), pid);
    return st;
}

/* The resumed run repeats the event row's step from the checkpoint before
 * it. That step crosses the instability, where the factorizations need
 * coordinate lifts and fall back; the checkpoint carries what the
 * factorizations remember (linalg.h, tp_hess_memory), so the resumed run
 * takes the same paths and its rows are those of the uninterrupted run to
 * the comparison's 1e-10 (bitwise, as measured). Without that memory the
 * corrector's last iteration was decided at the round-off floor (a count
 * differing by one) and theta_w, the vertex of a parabola through a flat
 * profile peak, moved by 3e-9. */
static void test_sigterm_in_switch(void **s)
{
    tp_case c;
    onset_case(&c);
    c.switch_on = 1;
    c.max_steps = 14;
    assert_int_equal(tu_run_case(&c, "build/test-runs/resume-sw-a", "resume"), 0);
    assert_non_null(strstr(tu_read_file("build/test-runs/resume-sw-a/events.json"), "\"classification\":\t\"wrinkling\""));
    const char *dirs[] = { "build/test-runs/resume-sw-b", "build/test-runs/resume-sw-c" };
    const char *trigger[] = { "tubepath: event 1:", "  relax: 300 CG" };
    const char *where[] = { "tubepath: following the known branch interrupted by signal 15",
                            "tubepath: relaxation interrupted by signal 15" };
    for (int k = 0; k < 2; k++) {
        /* The reference lasts about 0.25 s: on a loaded machine the signal
         * meant for it may land in a relaxation, so up to three tries. */
        int st = 0, hit = 0;
        char p[1200];
        for (int t = 0; t < 3 && !hit; t++) {
            st = run_and_signal_at(dirs[k], switch_ini, SIGTERM, trigger[k]);
            snprintf(p, sizeof p, "%s.log", dirs[k]);
            hit = strstr(tu_read_file(p), where[k]) != NULL;
        }
        if (!hit) fail_msg("in three runs the signal never landed where '%s' says", where[k]);
        assert_true(WIFEXITED(st));
        assert_int_equal(WEXITSTATUS(st), 128 + SIGTERM);
        snprintf(p, sizeof p, "%s/summary.json", dirs[k]);
        const char *sum = tu_read_file(p);
        assert_non_null(strstr(sum, "\"status\":\t\"interrupted\""));
        assert_non_null(strstr(sum, "during an event's branch switching"));
        snprintf(p, sizeof p, "%s/events.json", dirs[k]);
        assert_non_null(strstr(tu_read_file(p), "\"interrupted\":\ttrue"));
        tp_run_flags fl = { 0 };
        assert_int_equal(tp_run_resume(dirs[k], &fl), 0);
        same_rows("build/test-runs/resume-sw-a", dirs[k]);
        const char *ev = tu_read_file(p);
        assert_null(strstr(ev, "\"interrupted\""));
        assert_non_null(strstr(ev, "\"classification\":\t\"wrinkling\""));
    }
}

/* A signal during the event's location (polled before each evaluation,
 * events.c): the run stops there, before the event is recorded, and the
 * resume locates it again from the checkpoint before the detecting step.
 * The trigger is the log line that opens the location; its evaluations
 * last about 0.1 s each here, so the signal lands in it, and the test
 * fails rather than pass unexercised if three runs all miss. The rows then
 * match the uninterrupted run's (the detecting step is repeated with the
 * checkpointed factor memory). */
static void test_sigterm_in_location(void **s)
{
    tp_case c;
    onset_case(&c);
    assert_int_equal(tu_run_case(&c, "build/test-runs/resume-loc-a", "resume"), 0);
    const char *dir = "build/test-runs/resume-loc-b";
    char p[1200];
    int st = 0, hit = 0;
    for (int t = 0; t < 3 && !hit; t++) {
        st = run_and_signal_at(dir, onset_ini, SIGTERM, "tubepath: locating the bifurcation");
        snprintf(p, sizeof p, "%s.log", dir);
        hit = strstr(tu_read_file(p), "tubepath: event location interrupted by signal 15") != NULL;
    }
    if (!hit) fail_msg("in three runs the signal never landed in the location");
    assert_true(WIFEXITED(st));
    assert_int_equal(WEXITSTATUS(st), 128 + SIGTERM);
    snprintf(p, sizeof p, "%s/summary.json", dir);
    assert_non_null(strstr(tu_read_file(p), "during an event's location"));
    snprintf(p, sizeof p, "%s/events.json", dir);
    const char *ev = tu_read_file(p);
    assert_null(strstr(ev, "\"interrupted\""));
    assert_null(strstr(ev, "\"first_instability\""));
    tp_run_flags fl = { 0 };
    assert_int_equal(tp_run_resume(dir, &fl), 0);
    same_rows("build/test-runs/resume-loc-a", dir);
    assert_non_null(strstr(tu_read_file(p), "\"first_instability\":\ttrue"));
}

static void test_threads(void **s)
{
    assert_int_equal(run_here("build/test-runs/threads-1", 1), 0);
    assert_int_equal(run_here("build/test-runs/threads-2", 2), 0);
    same_rows("build/test-runs/threads-1", "build/test-runs/threads-2");
}

/* The checkpoint's scalars come back as the same doubles. Each value
 * below needs 17 significant digits, and its 15-digit rounding reads back
 * within DBL_EPSILON relative, which cJSON's own printer takes for equal
 * (the lam is the one a resumed run came back with 5e-17 away, and whose
 * next corrector then took other iterations: test_sigterm_in_switch). */
static void test_ckpt_exact(void **s)
{
    assert_int_equal(system("rm -rf build/test-runs/ckpt-exact && mkdir -p build/test-runs/ckpt-exact"), 0);
    tp_mesh m = { .nv = 1 };
    tp_run r = { .mesh = &m, .H = NULL, .summary = cJSON_CreateObject(), .ckpt_slot = -1 };
    snprintf(r.dir, sizeof r.dir, "build/test-runs/ckpt-exact");
    tp_ckpt ck = { .step = 11, .nrows = 12, .lam = 0.34957874181795096, .tl = 0.56607707475760038,
                   .w = 0.011979653575518293, .ds = 0.024189029329973327, .ds_cap = 0.019351223463978662,
                   .last_lambda = 0.30512345678901237,
                   .R_p = 1.0224021234567891, .L_p = 3.0123456789012349, .p = 0.10000000000000002, .terms = 0 };
    snprintf(ck.label, sizeof ck.label, "fundamental");
    const double *v[] = { &ck.lam, &ck.tl, &ck.w, &ck.ds, &ck.ds_cap, &ck.last_lambda, &ck.R_p, &ck.L_p, &ck.p };
    int inexact = 0; /* how many a 15-digit print would have changed */
    for (size_t k = 0; k < sizeof v / sizeof v[0]; k++) {
        char b[32];
        snprintf(b, sizeof b, "%.15g", *v[k]);
        inexact += strtod(b, NULL) != *v[k];
    }
    assert_true(inexact >= 6);
    double x[3] = { 0.1, 0.2, 0.3 }, tx[3] = { 1, 0, 0 }, warm[3] = { 0, 1, 0 };
    assert_int_equal(tp_ckpt_write(&r, &ck, x, tx, warm), TP_OK);
    tp_ckpt back;
    double xb[9];
    void *sum = NULL;
    assert_int_equal(tp_ckpt_read(r.dir, 1, &back, xb, xb + 3, xb + 6, &sum), TP_OK);
    const double *w[] = { &back.lam,         &back.tl,  &back.w,   &back.ds, &back.ds_cap,
                          &back.last_lambda, &back.R_p, &back.L_p, &back.p };
    for (size_t k = 0; k < sizeof v / sizeof v[0]; k++)
        if (memcmp(v[k], w[k], sizeof(double)))
            fail_msg("scalar %zu: wrote %.17g, read %.17g", k, *v[k], *w[k]);
    assert_int_equal(back.step, 11);
    cJSON_Delete(sum);
    cJSON_Delete(r.summary);
}

/* The writer keeps the checkpoint before the last as checkpoint.prev.json
 * (checkpoint.h): none after the first write; after the second it reads
 * back as the first, whole (its .bin is the slot the second did not
 * touch), and checkpoint.json as the second. */
static void test_ckpt_previous(void **s)
{
    assert_int_equal(system("rm -rf build/test-runs/ckpt-prev && mkdir -p build/test-runs/ckpt-prev"), 0);
    tp_mesh m = { .nv = 1 };
    tp_run r = { .mesh = &m, .H = NULL, .summary = cJSON_CreateObject(), .ckpt_slot = -1 };
    snprintf(r.dir, sizeof r.dir, "build/test-runs/ckpt-prev");
    tp_ckpt ck = { .step = 3, .nrows = 4, .lam = 0.1, .tl = 0.5, .w = 0.01, .ds = 0.02, .R_p = 1, .L_p = 3, .p = 0.1 };
    snprintf(ck.label, sizeof ck.label, "fundamental");
    double x[3] = { 0.1, 0.2, 0.3 }, tx[3] = { 1, 0, 0 }, warm[3] = { 0, 1, 0 };
    assert_int_equal(tp_ckpt_write(&r, &ck, x, tx, warm), TP_OK);
    assert_int_not_equal(access("build/test-runs/ckpt-prev/checkpoint.prev.json", F_OK), 0);
    ck.step = 4;
    ck.nrows = 5;
    ck.lam = 0.2;
    double x2[3] = { 0.4, 0.5, 0.6 };
    assert_int_equal(tp_ckpt_write(&r, &ck, x2, tx, warm), TP_OK);
    tp_ckpt back;
    double xb[9];
    void *sum = NULL;
    assert_int_equal(tp_ckpt_read_from(r.dir, "checkpoint.prev.json", 1, &back, xb, xb + 3, xb + 6, &sum), TP_OK);
    assert_int_equal(back.step, 3);
    assert_true(back.lam == 0.1 && xb[0] == 0.1 && xb[2] == 0.3);
    cJSON_Delete(sum);
    assert_int_equal(tp_ckpt_read(r.dir, 1, &back, xb, xb + 3, xb + 6, &sum), TP_OK);
    assert_int_equal(back.step, 4);
    assert_true(back.lam == 0.2 && xb[0] == 0.4 && xb[2] == 0.6);
    cJSON_Delete(sum);
    cJSON_Delete(r.summary);
}

/* tubepath run --resume DIR --previous: a finished run resumed from the
 * checkpoint before its last repeats its last step, to the rows of the
 * uninterrupted run (resume-a, test_sigkill_resume's); without a previous
 * checkpoint the resume is refused (exit status 2) and checkpoint.json is
 * left as it was. */
static void test_resume_previous(void **s)
{
    const char *a = "build/test-runs/resume-a", *d = "build/test-runs/resume-prev";
    if (rows_of(a) < 6) assert_int_equal(run_here(a, 0), 0);
    assert_int_equal(run_here(d, 0), 0);
    const long n = ckpt_rows(d);
    assert_true(n >= 6);
    const char *pj = tu_read_file("build/test-runs/resume-prev/checkpoint.prev.json");
    const char *nr = strstr(pj, "\"nrows\":");
    assert_non_null(nr);
    assert_int_equal(strtol(nr + 8, NULL, 10), n - 1);
    tp_run_flags fl = { .previous = 1 };
    assert_int_equal(tp_run_resume(d, &fl), 0);
    same_rows(a, d);
    assert_int_equal(ckpt_rows(d), n);
    /* the resumed run kept its own previous again */
    assert_int_equal(access("build/test-runs/resume-prev/checkpoint.prev.json", F_OK), 0);
    assert_int_equal(remove("build/test-runs/resume-prev/checkpoint.prev.json"), 0);
    char *before = strdup(tu_read_file("build/test-runs/resume-prev/checkpoint.json"));
    assert_int_equal(tp_run_resume(d, &fl), 2);
    assert_string_equal(tu_read_file("build/test-runs/resume-prev/checkpoint.json"), before);
    free(before);
}

/* DIR/FILE (a static buffer: one use per expression). */
static const char *path_in(const char *dir, const char *file)
{
    static char p[1200];
    snprintf(p, sizeof p, "%s/%s", dir, file);
    return p;
}

/* Column NAME of branch.csv's rows (at most 64). */
static int column(const char *dir, const char *name, double v[64])
{
    table t = read_csv(path_in(dir, "branch.csv"));
    int n = t.nrow < 64 ? t.nrow : 64;
    for (int i = 0; i < n; i++) v[i] = at(&t, i, name);
    free_table(&t);
    return n;
}

/* The n-th entry of summary.json's "resumes": its PART.KEY, or its KEY
 * with PART NULL (a number). */
static double resumed_value(const char *dir, int n, const char *part, const char *key)
{
    cJSON *j = cJSON_Parse(tu_read_file(path_in(dir, "summary.json")));
    const cJSON *e = cJSON_GetArrayItem(cJSON_GetObjectItem(j, "resumes"), n);
    const cJSON *v = cJSON_GetObjectItem(part ? cJSON_GetObjectItem(e, part) : e, key);
    if (!cJSON_IsNumber(v)) fail_msg("%s/summary.json: no resumes[%d].%s%s%s", dir, n, part ? part : "", part ? "." : "", key);
    const double x = v->valuedouble;
    cJSON_Delete(j);
    return x;
}

static void test_resume_set(void **s)
{
    const char *a = "build/test-runs/resume-a", *d = "build/test-runs/resume-set";
    if (rows_of(a) < 6) assert_int_equal(run_here(a, 0), 0);
    tp_case c;
    the_case(&c, d, 0);
    c.max_steps = 4; /* resume-a's first four steps, then a finished run */
    assert_int_equal(tu_run_case(&c, d, "resume"), 0);
    assert_int_equal(rows_of(d), 5);
    /* A key the saved state depends on: refused, nothing written. */
    char *ck0 = strdup(tu_read_file(path_in(d, "checkpoint.json")));
    char *cj0 = strdup(tu_read_file(path_in(d, "case.json")));
    const char *bad[] = { "mesh.edge=0.3", "solver.ftol=1e-8", "protocol.max_steps=8" };
    tp_run_flags fl = { .sets = bad, .nsets = 2 };
    assert_int_equal(tp_run_resume(d, &fl), 2);
    fl.sets = bad + 1; /* the second alone, after a resumable one */
    fl.nsets = 1;
    assert_int_equal(tp_run_resume(d, &fl), 2);
    const char *bad2[] = { "protocol.max_steps=8", "pressure.p_hat=0.05" };
    fl = (tp_run_flags){ .sets = bad2, .nsets = 2 };
    assert_int_equal(tp_run_resume(d, &fl), 2);
    assert_non_null(strstr(tp_error_msg(), "cannot change pressure.p_hat"));
    assert_string_equal(tu_read_file(path_in(d, "checkpoint.json")), ck0);
    assert_string_equal(tu_read_file(path_in(d, "case.json")), cj0);
    assert_int_not_equal(access(path_in(d, "RUNNING"), F_OK), 0);
    assert_int_equal(rows_of(d), 5);
    /* The same through the program: its message names the key. */
    const char *bin = getenv("TP_BIN");
    if (bin) {
        char cmd[1400];
        snprintf(cmd, sizeof cmd, "'%s' run --resume %s --set mesh.edge=0.3 2> %s/err.txt", bin, d, d);
        const int st = system(cmd);
        assert_true(WIFEXITED(st) && WEXITSTATUS(st) == 2);
        assert_non_null(strstr(tu_read_file(path_in(d, "err.txt")), "a resume cannot change mesh.edge"));
        assert_string_equal(tu_read_file(path_in(d, "case.json")), cj0);
    }
    free(ck0);
    free(cj0);
    /* Extended to resume-a's eight steps: resume-a's rows. */
    fl = (tp_run_flags){ .sets = bad + 2, .nsets = 1 };
    assert_int_equal(tp_run_resume(d, &fl), 0);
    same_rows(a, d);
    assert_non_null(strstr(tu_read_file(path_in(d, "case.json")), "\"protocol.max_steps\":\t8,"));
    assert_true(resumed_value(d, 0, "set", "protocol.max_steps") == 8);
    assert_true(resumed_value(d, 0, "was", "protocol.max_steps") == 4);
    assert_true(resumed_value(d, 0, NULL, "step") == 4);
    /* Two more steps at ds_max 0.5 (ds0 too: ds0 <= ds_max is checked,
     * though a resume starts from the saved step): both taken at 0.5, where
     * resume-a's last steps took 0.7, so the lowered cap is what holds them
     * (the saved step is clamped on resume, not only after the next step). */
    const char *more[] = { "protocol.max_steps=10", "ds_max=0.5", "ds0=0.5" };
    fl = (tp_run_flags){ .sets = more, .nsets = 3 };
    assert_int_equal(tp_run_resume(d, &fl), 0);
    double ds[64], dsa[64], th[64], tha[64];
    assert_int_equal(column(d, "ds_deg", ds), 11);
    assert_int_equal(column(a, "ds_deg", dsa), 9);
    assert_int_equal(column(d, "theta_deg", th), 11);
    assert_int_equal(column(a, "theta_deg", tha), 9);
    for (int i = 1; i < 9; i++) assert_true(th[i] == tha[i]);
    assert_true(dsa[8] > 0.6);
    for (int i = 9; i < 11; i++) {
        if (!(ds[i] > 0 && ds[i] <= 0.5 && th[i] > th[i - 1]))
            fail_msg("row %d: ds %.17g (theta %.17g after %.17g) with ds_max 0.5", i, ds[i], th[i], th[i - 1]);
    }
    /* The history holds both resumes, the first carried forward. */
    assert_true(resumed_value(d, 0, "set", "protocol.max_steps") == 8);
    assert_true(resumed_value(d, 1, "set", "protocol.ds_max") == 0.5);
    assert_true(resumed_value(d, 1, "was", "protocol.ds_max") == 2);
    assert_true(resumed_value(d, 1, "was", "protocol.max_steps") == 8);
}

int main(void)
{
    const struct CMUnitTest t[] = {
        cmocka_unit_test(test_sigkill_resume),
        cmocka_unit_test(test_sigterm_clean),
        cmocka_unit_test(test_threads),
        cmocka_unit_test(test_resume_past_onset),
        cmocka_unit_test(test_sigterm_in_switch),
        cmocka_unit_test(test_sigterm_in_location),
        cmocka_unit_test(test_ckpt_exact),
        cmocka_unit_test(test_ckpt_previous),
        cmocka_unit_test(test_resume_previous),
        cmocka_unit_test(test_resume_set),
    };
    return cmocka_run_group_tests(t, NULL, NULL);
}
