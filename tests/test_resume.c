/* test_resume.c - nothing lost, and the same numbers whatever the threads:
 *  - a bending run killed with SIGKILL after a few rows and resumed with
 *    tp_run_resume gives the rows of an uninterrupted run;
 *  - SIGTERM stops a run cleanly after a checkpoint (status "interrupted",
 *    exit status 128 + 15), and it resumes to the same rows;
 *  - the same run with 1 and 2 OpenMP threads gives the same rows.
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

/* Runs the case in a child process, sends sig once the run has written
 * `rows` rows and a checkpoint, returns the child's wait status. The child
 * execs the program (TP_BIN) rather than calling the library after fork():
 * the OpenMP runtime of a forked process is not usable. */
static int run_and_signal(const char *dir, int sig, long rows)
{
    const char *bin = getenv("TP_BIN");
    if (!bin) skip();
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s' && mkdir -p build/test-runs", dir);
    assert_int_equal(system(cmd), 0);
    char ini[1200];
    snprintf(ini, sizeof ini, "%s.ini", dir);
    FILE *f = fopen(ini, "w");
    assert_non_null(f);
    fprintf(f, "[geometry]\nL_over_R0 = 4\n[mesh]\nedge = 0.2\n[material]\nalpha = 0.02\n[pressure]\np_hat = 0.1\n"
               "steps = 2\n[protocol]\nscene = bend\nds0 = 1\nds_max = 2\nmax_steps = 8\n[analysis]\nnev = 4\n"
               "[output]\nstates = false\ndir = %s\n", dir);
    fclose(f);
    fflush(NULL);
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        execl(bin, bin, "run", ini, "--quiet", (char *)NULL);
        _exit(127);
    }
    char ck[1200];
    snprintf(ck, sizeof ck, "%s/checkpoint.json", dir);
    int st;
    while (rows_of(dir) < rows || access(ck, F_OK) != 0) {
        if (waitpid(pid, &st, WNOHANG) == pid) fail_msg("the run in %s ended before the signal (status %d)", dir, st);
        usleep(20000);
    }
    kill(pid, sig);
    assert_int_equal(waitpid(pid, &st, 0), pid);
    return st;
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
    tp_run_flags fl = { 0 };
    assert_int_equal(tp_run_resume("build/test-runs/resume-b", &fl), 0);
    same_rows("build/test-runs/resume-a", "build/test-runs/resume-b");
}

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

static void test_threads(void **s)
{
    assert_int_equal(run_here("build/test-runs/threads-1", 1), 0);
    assert_int_equal(run_here("build/test-runs/threads-2", 2), 0);
    same_rows("build/test-runs/threads-1", "build/test-runs/threads-2");
}

int main(void)
{
    const struct CMUnitTest t[] = {
        cmocka_unit_test(test_sigkill_resume),
        cmocka_unit_test(test_sigterm_clean),
        cmocka_unit_test(test_threads),
    };
    return cmocka_run_group_tests(t, NULL, NULL);
}
