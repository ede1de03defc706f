/* cli.h - subcommands of the tubepath program that live in src/cli/ and are
 * dispatched by main.c. Each takes its own argument vector (argv[0] is the
 * subcommand's name) and returns the process exit status: 0 success, 1 a
 * failure while working, 2 bad input.
 */
#ifndef TP_CLI_H
#define TP_CLI_H

/* `tubepath plot RUN_DIR... [--out DIR] [--quiet]` (cmd_plot.c): runs
 * /usr/bin/python3 tools/plot.py on the run directories and returns its exit
 * status (0 plots written, 2 a missing or corrupt input, 1 other failures,
 * 128 + n if it was killed by signal n). tools/ is $TUBEPATH_TOOLS if set,
 * else ../tools or ../share/tubepath/tools next to the executable. */
int tp_cmd_plot(int argc, char **argv);

#endif
