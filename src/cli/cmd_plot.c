/* cmd_plot.c - `tubepath plot RUN_DIR...`: the pictures of run directories,
 * drawn by tools/plot.py (matplotlib) under Debian's /usr/bin/python3.
 *
 * The program only finds and starts the script; all plotting, and all
 * checking of the run directories' files, is plot.py's. Where tools/ is:
 *   1. $TUBEPATH_TOOLS, if set and non-empty (then it must hold plot.py);
 *   2. <dir of the executable>/../tools              (the source tree: build/tubepath);
 *   3. <dir of the executable>/../share/tubepath/tools (make install: PREFIX/bin/tubepath).
 * The executable's own path comes from /proc/self/exe, not argv[0], so the
 * lookup works whatever the current directory or PATH.
 *
 * Failure modes: no run directory given (usage, exit 2); plot.py not found,
 * /usr/bin/python3 missing, a path too long, or fork failing (message on
 * stderr, exit 1); exec failing in the child (exit 127, as a shell does).
 * Otherwise the exit status is the script's (2 for a missing
 * or corrupt input file, which the script names), or 128 + n if it died of
 * signal n. Buffered output is flushed before the fork so that nothing is
 * printed twice.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "cli/cli.h"

#define PYTHON "/usr/bin/python3"
#define PATHLEN 4096

static void usage(FILE *f)
{
    fputs("usage: tubepath plot RUN_DIR [RUN_DIR...] [--out DIR] [--quiet]\n"
          "Writes torque.png, wrinkles.png, eigen.png, pressure.png, modes_NN.png (and nz.png\n"
          "when branch.csv has N_z) into each run directory, as far as its data allow; with\n"
          "several run directories also onset.png (K_w, M_w against p_hat) into --out, by\n"
          "default the first run directory's parent. Runs " PYTHON " tools/plot.py; tools/ is\n"
          "$TUBEPATH_TOOLS, or ../tools or ../share/tubepath/tools next to the executable.\n"
          "exit status: 0 done, 2 missing or corrupt input (the file is named), 1 other failure\n",
          f);
}

static int readable(const char *path) { return access(path, R_OK) == 0; }

/* Fills script with the path of plot.py; 0 on success, else prints why. */
static int find_script(char *script, size_t n)
{
    const char *env = getenv("TUBEPATH_TOOLS");
    if (env && *env) {
        if ((size_t)snprintf(script, n, "%s/plot.py", env) >= n) {
            fprintf(stderr, "tubepath plot: $TUBEPATH_TOOLS is too long\n");
            return -1;
        }
        if (readable(script)) return 0;
        fprintf(stderr, "tubepath plot: %s: %s (from $TUBEPATH_TOOLS)\n", script, strerror(errno));
        return -1;
    }
    char exe[PATHLEN];
    ssize_t len = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (len <= 0 || (size_t)len >= sizeof exe - 1) {
        fprintf(stderr, "tubepath plot: cannot resolve /proc/self/exe; set TUBEPATH_TOOLS to "
                        "the directory holding plot.py\n");
        return -1;
    }
    exe[len] = '\0';
    char *slash = strrchr(exe, '/');
    if (slash) *slash = '\0';
    static const char *const rel[] = { "../tools", "../share/tubepath/tools" };
    for (size_t i = 0; i < sizeof rel / sizeof rel[0]; i++) {
        if ((size_t)snprintf(script, n, "%s/%s/plot.py", exe, rel[i]) >= n) continue;
        if (readable(script)) return 0;
    }
    fprintf(stderr, "tubepath plot: plot.py not found in %s/../tools or "
                    "%s/../share/tubepath/tools; set TUBEPATH_TOOLS to the directory "
                    "holding it\n", exe, exe);
    return -1;
}

int tp_cmd_plot(int argc, char **argv)
{
    if (argc < 2) { usage(stderr); return 2; }
    for (int i = 1; i < argc; i++)
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) { usage(stdout); return 0; }
    char script[PATHLEN];
    if (find_script(script, sizeof script) != 0) return 1;
    if (access(PYTHON, X_OK) != 0) {
        fprintf(stderr, "tubepath plot: %s: %s (Debian's python3 with matplotlib is needed)\n",
                PYTHON, strerror(errno));
        return 1;
    }
    /* python3 plot.py argv[1..argc-1] NULL */
    char **args = calloc((size_t)argc + 2, sizeof *args);
    if (!args) { fprintf(stderr, "tubepath plot: out of memory\n"); return 1; }
    args[0] = (char *)PYTHON;
    args[1] = script;
    for (int i = 1; i < argc; i++) args[i + 1] = argv[i];
    fflush(stdout);
    fflush(stderr);
    pid_t pid = fork();
    if (pid < 0) {
        fprintf(stderr, "tubepath plot: fork: %s\n", strerror(errno));
        free(args);
        return 1;
    }
    if (pid == 0) {
        execv(PYTHON, args);
        fprintf(stderr, "tubepath plot: exec %s: %s\n", PYTHON, strerror(errno));
        _exit(127);
    }
    free(args);
    int st;
    while (waitpid(pid, &st, 0) < 0) {
        if (errno != EINTR) {
            fprintf(stderr, "tubepath plot: waitpid: %s\n", strerror(errno));
            return 1;
        }
    }
    if (WIFEXITED(st)) return WEXITSTATUS(st);
    if (WIFSIGNALED(st)) {
        fprintf(stderr, "tubepath plot: plot.py killed by signal %d\n", WTERMSIG(st));
        return 128 + WTERMSIG(st);
    }
    return 1;
}
