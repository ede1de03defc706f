/* testrun.h - end-to-end test helpers: run a scene into a fresh directory,
 * read a file whole. */
#ifndef TP_TESTRUN_H
#define TP_TESTRUN_H

#include <string.h>

#include "testutil.h"
#include "io/case.h"
#include "run/run.h"

/* Clears dir, points the case at it (name `name`), validates it and runs it
 * quietly; returns the run's exit status. */
static inline int tu_run_case(tp_case *c, const char *dir, const char *name)
{
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s' && mkdir -p build/test-runs", dir);
    assert_int_equal(system(cmd), 0);
    snprintf(c->outdir, sizeof c->outdir, "%s", dir);
    snprintf(c->name, sizeof c->name, "%s", name);
    assert_int_equal(tp_case_validate(c), TP_OK);
    tp_run_flags fl = { 0 };
    tp_log_level = 0;
    return tp_run_case(c, &fl);
}

/* The whole file as a NUL-terminated string (static buffer of 4 MB). */
static inline const char *tu_read_file(const char *path)
{
    static char buf[1 << 22];
    FILE *f = fopen(path, "r");
    if (!f) fail_msg("cannot open %s", path);
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    buf[n] = 0;
    fclose(f);
    return buf;
}

#endif
