/* core.c - errors, allocation, clock, counters and timers, atomic files. */
#include "core/core.h"

#include <errno.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static char g_msg[2048];
static int g_code;
int tp_log_level = 1;

const char *tp_reason_name(tp_reason r)
{
    switch (r) {
    case TP_CONVERGED: return "converged";
    case TP_MAXITER: return "max-iterations";
    case TP_DIVERGED: return "diverged";
    case TP_NOT_POSDEF: return "not-positive-definite";
    case TP_LINESEARCH_FAILED: return "line-search-failed";
    case TP_STEP_TOO_SMALL: return "step-too-small";
    case TP_INTERRUPTED: return "interrupted";
    }
    return "unknown";
}

void tp_error_set(int code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(g_msg, sizeof g_msg, fmt, ap);
    va_end(ap);
    g_code = code;
}
const char *tp_error_msg(void) { return g_msg; }
int tp_error_code(void) { return g_code; }
void tp_error_clear(void) { g_msg[0] = 0; g_code = 0; }

void *tp_malloc(size_t n)
{
    void *p = malloc(n ? n : 1);
    if (!p) tp_error_set(TP_ERR_NOMEM, "out of memory allocating %zu bytes", n);
    return p;
}
void *tp_calloc(size_t count, size_t size)
{
    void *p = calloc(count ? count : 1, size ? size : 1);
    if (!p) tp_error_set(TP_ERR_NOMEM, "out of memory allocating %zu x %zu bytes", count, size);
    return p;
}

double tp_wtime(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

#define TP_MAXCNT 256
static struct { const char *name; int timer; long n; double t; } g_cnt[TP_MAXCNT];
static int g_ncnt;

static int cnt_find(const char *name, int timer)
{
    for (int i = 0; i < g_ncnt; i++)
        if (g_cnt[i].timer == timer && strcmp(g_cnt[i].name, name) == 0) return i;
    if (g_ncnt == TP_MAXCNT) return -1;
    g_cnt[g_ncnt].name = name;
    g_cnt[g_ncnt].timer = timer;
    g_cnt[g_ncnt].n = 0;
    g_cnt[g_ncnt].t = 0;
    return g_ncnt++;
}
void tp_count(const char *name, long n)
{
    int i = cnt_find(name, 0);
    if (i >= 0) g_cnt[i].n += n;
}
void tp_count_declare(const char *name) { (void)cnt_find(name, 0); }
void tp_time_add(const char *name, double s)
{
    int i = cnt_find(name, 1);
    if (i >= 0) { g_cnt[i].t += s; g_cnt[i].n++; }
}
long tp_counter_get(const char *name)
{
    for (int i = 0; i < g_ncnt; i++)
        if (!g_cnt[i].timer && strcmp(g_cnt[i].name, name) == 0) return g_cnt[i].n;
    return 0;
}
double tp_timer_get(const char *name)
{
    for (int i = 0; i < g_ncnt; i++)
        if (g_cnt[i].timer && strcmp(g_cnt[i].name, name) == 0) return g_cnt[i].t;
    return 0;
}
void tp_counters_reset(void) { g_ncnt = 0; }
int tp_counters_n(void) { return g_ncnt; }
const char *tp_counter_name(int i, int *is_timer, double *value)
{
    if (i < 0 || i >= g_ncnt) return NULL;
    *is_timer = g_cnt[i].timer;
    *value = g_cnt[i].timer ? g_cnt[i].t : (double)g_cnt[i].n;
    return g_cnt[i].name;
}
void tp_counters_print(FILE *f)
{
    fprintf(f, "%-28s %14s   %-28s %12s %8s\n", "counter", "count", "timer", "seconds", "calls");
    int ic = 0, it = 0;
    for (;;) {
        while (ic < g_ncnt && g_cnt[ic].timer) ic++;
        while (it < g_ncnt && !g_cnt[it].timer) it++;
        if (ic >= g_ncnt && it >= g_ncnt) break;
        if (ic < g_ncnt) fprintf(f, "%-28s %14ld   ", g_cnt[ic].name, g_cnt[ic].n);
        else fprintf(f, "%-28s %14s   ", "", "");
        if (it < g_ncnt) fprintf(f, "%-28s %12.4f %8ld", g_cnt[it].name, g_cnt[it].t, g_cnt[it].n);
        fputc('\n', f);
        ic++; it++;
    }
}

int tp_write_atomic(const char *path, int (*fill)(FILE *f, void *ctx), void *ctx)
{
    char tmp[4096];
    if (snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int)sizeof tmp) {
        tp_error_set(TP_ERR_IO, "%s: path too long", path);
        return TP_ERR_IO;
    }
    FILE *f = fopen(tmp, "w");
    if (!f) {
        tp_error_set(TP_ERR_IO, "%s: cannot open for writing: %s", tmp, strerror(errno));
        return TP_ERR_IO;
    }
    int rc = fill(f, ctx);
    if (fflush(f) != 0 || fsync(fileno(f)) != 0) {
        if (!rc) tp_error_set(TP_ERR_IO, "%s: write failed: %s", tmp, strerror(errno));
        rc = rc ? rc : TP_ERR_IO;
    }
    if (fclose(f) != 0 && !rc) {
        tp_error_set(TP_ERR_IO, "%s: close failed: %s", tmp, strerror(errno));
        rc = TP_ERR_IO;
    }
    if (rc) { unlink(tmp); return rc; }
    if (rename(tmp, path) != 0) {
        tp_error_set(TP_ERR_IO, "%s: rename failed: %s", path, strerror(errno));
        unlink(tmp);
        return TP_ERR_IO;
    }
    return TP_OK;
}

static int fill_text(FILE *f, void *ctx)
{
    if (fputs(ctx, f) < 0 || fputc('\n', f) == EOF) {
        tp_error_set(TP_ERR_IO, "write failed: %s", strerror(errno));
        return TP_ERR_IO;
    }
    return TP_OK;
}

int tp_write_text_atomic(const char *path, const char *text)
{
    return tp_write_atomic(path, fill_text, (void *)text);
}

void tp_log(int level, const char *fmt, ...)
{
    if (level > tp_log_level) return;
    va_list ap;
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
}
