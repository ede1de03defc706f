/* main.c - the tubepath program: subcommand dispatch and argument parsing.
 *
 *   tubepath run CASE.ini [--set section.key=value]... [--force] [--profile] [--quiet|--verbose]
 *   tubepath run --resume RUN_DIR [--previous] [--set section.key=value]...
 *                                    (continue a bending run from its checkpoint;
 *                                    --set changes resumable keys only)
 *   tubepath help keys [--markdown]
 *   tubepath theory [options]        (see tubepath theory --help)
 *   tubepath plot RUN_DIR...         (tools/plot.py through /usr/bin/python3)
 *   tubepath version
 *
 * Exit status: 0 success, 1 the run failed (numerical or I/O, reason
 * printed), 2 bad input (case file, option, output directory), before any
 * work starts.
 */
#include <errno.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "analysis/theory.h"
#include "cli/cli.h"
#include "core/core.h"
#include "io/case.h"
#include "run/run.h"
#include "tubepath.h"

static void usage(FILE *f)
{
    fprintf(f,
            "tubepath %s - path following for pressurized tubes under bending\n\n"
            "usage:\n"
            "  tubepath run CASE.ini [--set section.key=value]... [--force] [--profile] [--quiet|--verbose]\n"
            "  tubepath run --resume RUN_DIR [--previous] [--set section.key=value]...\n"
            "                                     continue an interrupted bending run from its checkpoint\n"
            "                                     (--previous: from the one before it; --set: the keys\n"
            "                                     `tubepath help keys` marks resumable, e.g. theta_max_deg)\n"
            "  tubepath help keys [--markdown]    every case-file key, its default, unit and range\n"
            "  tubepath theory [--help]           closed-form predictions (TFT, Qiu, Brazier)\n"
            "  tubepath plot RUN_DIR...           PNG pictures of runs, with the theory overlaid\n"
            "  tubepath version\n\n"
            "run options: --force moves an existing run directory aside; --profile adds every counter and\n"
            "timer of each phase (set-up, pressure ramp, each branch, event location, branch switching) to\n"
            "the end-of-run report (summary.json has them always); --quiet, --verbose.\n\n"
            "exit status: 0 done, 1 run failed (reason printed), 2 bad input\n",
            TP_VERSION);
}

static int cmd_run(int argc, char **argv)
{
    const char *file = NULL, *resume = NULL;
    tp_run_flags fl = { 0 };
    /* Overrides are applied after the file, in order, whatever their place
     * on the command line. */
    const char **sets = calloc((size_t)argc + 1, sizeof *sets);
    int nsets = 0;
    if (!sets) return 1;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--set")) {
            if (i + 1 >= argc) { fprintf(stderr, "tubepath: --set needs section.key=value\n"); free(sets); return 2; }
            sets[nsets++] = argv[++i];
        } else if (!strncmp(a, "--set=", 6)) sets[nsets++] = a + 6;
        else if (!strcmp(a, "--force")) fl.force = 1;
        else if (!strcmp(a, "--profile")) fl.profile = 1;
        else if (!strcmp(a, "--previous")) fl.previous = 1;
        else if (!strcmp(a, "--resume")) {
            if (i + 1 >= argc) { fprintf(stderr, "tubepath run: --resume needs a run directory\n"); free(sets); return 2; }
            resume = argv[++i];
        }
        else if (!strcmp(a, "--quiet")) tp_log_level = 0;
        else if (!strcmp(a, "--verbose")) tp_log_level = 2;
        else if (a[0] == '-') { fprintf(stderr, "tubepath run: unknown option '%s'\n", a); free(sets); return 2; }
        else if (!file) file = a;
        else { fprintf(stderr, "tubepath run: more than one case file ('%s', '%s')\n", file, a); free(sets); return 2; }
    }
    if (fl.previous && !resume) {
        fprintf(stderr, "tubepath run: --previous goes with --resume RUN_DIR\n");
        free(sets);
        return 2;
    }
    if (resume) {
        if (file) {
            fprintf(stderr, "tubepath run: --resume takes the case from the run directory (no case file; "
                            "--set changes its resumable keys)\n");
            free(sets);
            return 2;
        }
        fl.sets = sets;
        fl.nsets = nsets;
        int rrc = tp_run_resume(resume, &fl);
        free(sets);
        return rrc;
    }
    if (!file) { fprintf(stderr, "tubepath run: no case file given\n"); usage(stderr); free(sets); return 2; }
    tp_case c;
    tp_case_defaults(&c);
    int rc = tp_case_read(&c, file);
    for (int i = 0; !rc && i < nsets; i++) rc = tp_case_set(&c, sets[i]);
    if (!rc) rc = tp_case_validate(&c);
    free(sets);
    if (rc) {
        fprintf(stderr, "tubepath: error: %s\n", tp_error_msg());
        return rc == TP_ERR_INPUT ? 2 : 1;
    }
    return tp_run_case(&c, &fl);
}

/* Threads (README). OpenMP threads that spin at the barriers of the
 * assembly hold the cores the BLAS of the next factorization runs on: at
 * 10k vertices a Newton iteration with 2 OpenMP and 2 OpenBLAS threads took
 * 0.512 s spinning against 0.405 s waiting passively (bench item 14), and a
 * 26k run spent 19% of its time in the kernel. libgomp reads
 * OMP_WAIT_POLICY when it loads, before main, so where the variable is
 * unset the program sets it to passive and executes itself again (the same
 * process, arguments and otherwise the same environment); a value the user
 * set is kept. */
static void wait_passively(char **argv)
{
    if (getenv("OMP_WAIT_POLICY") || setenv("OMP_WAIT_POLICY", "passive", 1) != 0) return;
    execv("/proc/self/exe", argv);
    fprintf(stderr, "tubepath: warning: could not run again with OMP_WAIT_POLICY=passive (%s): idle OpenMP threads "
                    "spin, set the variable yourself\n", strerror(errno));
    unsetenv("OMP_WAIT_POLICY");
}

int main(int argc, char **argv)
{
    wait_passively(argv);
    if (argc < 2) { usage(stderr); return 2; }
    const char *cmd = argv[1];
    if (!strcmp(cmd, "run")) return cmd_run(argc - 2, argv + 2);
    if (!strcmp(cmd, "theory")) return tp_cmd_theory(argc - 1, argv + 1);
    if (!strcmp(cmd, "plot")) return tp_cmd_plot(argc - 1, argv + 1);
    if (!strcmp(cmd, "help")) {
        if (argc >= 3 && !strcmp(argv[2], "keys")) {
            tp_case_print_keys(stdout, argc >= 4 && !strcmp(argv[3], "--markdown"));
            return 0;
        }
        usage(stdout);
        return 0;
    }
    if (!strcmp(cmd, "--help") || !strcmp(cmd, "-h")) { usage(stdout); return 0; }
    if (!strcmp(cmd, "version") || !strcmp(cmd, "--version")) {
        const char *wp = getenv("OMP_WAIT_POLICY");
        printf("tubepath %s\nthreads: OpenMP %d (OMP_WAIT_POLICY %s), OpenBLAS %d\n", TP_VERSION, omp_get_max_threads(),
               wp ? wp : "unset", tp_blas_threads());
        return 0;
    }
    fprintf(stderr, "tubepath: unknown command '%s'\n", cmd);
    usage(stderr);
    return 2;
}
