/* testrun.h - end-to-end test helpers: run a scene into a fresh directory,
 * read a file whole. */
#ifndef TP_TESTRUN_H
#define TP_TESTRUN_H

#include <string.h>

#include <cjson/cJSON.h>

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

/* A CSV written by tp_csv (a label column, then numbers), read whole;
 * a JSON file parsed (fails the test when it does not parse). */
typedef struct table { int ncol, nrow; char **names; char **label; double *v; } table;

static inline int col(const table *t, const char *name)
{
    for (int j = 0; j < t->ncol; j++) if (!strcmp(t->names[j], name)) return j;
    fail_msg("no column %s", name);
    return -1;
}
static inline double at(const table *t, int i, const char *name) { return t->v[(size_t)i * t->ncol + col(t, name)]; }

/* Reads a CSV written by tp_csv (a leading label column, then numbers). */
static inline table read_csv(const char *path)
{
    table t = { 0 };
    FILE *f = fopen(path, "r");
    if (!f) fail_msg("cannot open %s", path);
    char line[1 << 16];
    assert_non_null(fgets(line, sizeof line, f));
    line[strcspn(line, "\n")] = 0;
    t.names = calloc(256, sizeof(char *));
    for (char *s = strtok(line, ","); s; s = strtok(NULL, ",")) t.names[t.ncol++] = strdup(s);
    t.ncol--; /* the label column */
    free(t.names[0]);
    memmove(t.names, t.names + 1, sizeof(char *) * t.ncol);
    t.names[t.ncol] = NULL;
    t.v = malloc(sizeof(double) * t.ncol * 4096);
    t.label = calloc(4096, sizeof(char *));
    while (fgets(line, sizeof line, f) && t.nrow < 4096) {
        char *s = strtok(line, ",");
        t.label[t.nrow] = strdup(s);
        for (int j = 0; j < t.ncol; j++) t.v[(size_t)t.nrow * t.ncol + j] = strtod(strtok(NULL, ","), NULL);
        t.nrow++;
    }
    fclose(f);
    return t;
}

static inline void free_table(table *t)
{
    for (int j = 0; j < t->ncol; j++) free(t->names[j]);
    for (int i = 0; i < t->nrow; i++) free(t->label[i]);
    free(t->names);
    free(t->label);
    free(t->v);
}

static inline cJSON *read_json(const char *path)
{
    cJSON *j = cJSON_Parse(tu_read_file(path));
    assert_non_null(j);
    return j;
}

#endif
