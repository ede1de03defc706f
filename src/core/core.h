/* core.h - what every module of tubepath shares: error reporting, the
 * counters-and-timers registry, allocation helpers.
 *
 * Two channels for failure (DESIGN.md):
 *  - tp_err (int, 0 = ok): bugs, memory, I/O, bad input. The function that
 *    detects it records a message with tp_error_set(), naming the file/line/
 *    key where it applies; callers propagate the code unchanged.
 *  - tp_reason (enum): algorithmic outcomes (converged, diverged, not
 *    positive definite...), which the caller answers (cut the step, shift). */
#ifndef TP_CORE_H
#define TP_CORE_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

enum { TP_OK = 0, TP_ERR_NOMEM = 1, TP_ERR_INPUT = 2, TP_ERR_IO = 3,
       TP_ERR_NUMERIC = 4, TP_ERR_INTERNAL = 5,
       TP_ERR_INTERRUPTED = 6 }; /* a stop signal ended a long computation (solve.h's opts.stop) */

typedef enum {
    TP_CONVERGED = 0,      /* force and step criteria met */
    TP_MAXITER,            /* iteration cap reached */
    TP_DIVERGED,           /* residual grew / NaN met */
    TP_NOT_POSDEF,         /* Hessian indefinite and the caller asked to stop */
    TP_LINESEARCH_FAILED,  /* no acceptable step along the direction */
    TP_STEP_TOO_SMALL,     /* continuation step fell below its minimum */
    TP_INTERRUPTED         /* the caller's stop flag was set (a signal) */
} tp_reason;
const char *tp_reason_name(tp_reason r);

/* Last error message (thread-local is not needed: errors are raised from the
 * serial parts of the code). */
void tp_error_set(int code, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
const char *tp_error_msg(void);
int tp_error_code(void);
void tp_error_clear(void);

/* Allocation that records TP_ERR_NOMEM with the request size on failure. */
void *tp_malloc(size_t n);
void *tp_calloc(size_t count, size_t size);
#define TP_FREE(p) do { free(p); (p) = NULL; } while (0)

/* Wall clock in seconds (monotonic). */
double tp_wtime(void);

/* Counters and timers: one process-wide registry of named counters (calls,
 * iterations) and timers (seconds). Names are static strings such as
 * "stretch.hess" or "newton.iter"; the report lists them in first-use order.
 * tp_count/tp_time_add are cheap and may be called from serial code only. */
void tp_count(const char *name, long n);
void tp_time_add(const char *name, double seconds);
long tp_counter_get(const char *name);
double tp_timer_get(const char *name);
void tp_counters_reset(void);
/* Declares a counter with value 0 so that the report shows "0 calls" for an
 * effect the scene switched off. */
void tp_count_declare(const char *name);
void tp_counters_print(FILE *f);
/* Iteration over the registry, for summary.json. */
int tp_counters_n(void);
const char *tp_counter_name(int i, int *is_timer, double *value);

/* Phases (phase.c): tp_phase_enter(name) closes the current phase and
 * opens `name` (NULL: none), returning the previous phase's name (or NULL)
 * so that a caller can return to it; the counters' and timers' increments
 * and the wall time between boundaries accumulate per name. tp_phase_info
 * and tp_phase_value (registry index i as in tp_counter_name) read them,
 * the open phase up to now; tp_phases_print writes one line per phase
 * (wall, share, factorizations, Newton and corrector iterations,
 * eigen-solves, CG iterations) and, with detail, every nonzero counter and
 * timer of each. Serial code only, like the counters. */
const char *tp_phase_enter(const char *name);
void tp_phases_reset(void);
int tp_phases_n(void);
const char *tp_phase_info(int p, double *wall, int *entries);
double tp_phase_value(int p, int i);
void tp_phases_print(FILE *f, int detail);

/* Writes text produced by `fill` to path atomically: path.tmp, fsync, rename.
 * Readers never see a half file. */
int tp_write_atomic(const char *path, int (*fill)(FILE *f, void *ctx), void *ctx);
/* The same for a string (written followed by a newline). */
int tp_write_text_atomic(const char *path, const char *text);

/* Logging to stderr, silenced by tp_log_quiet. */
extern int tp_log_level; /* 0 quiet, 1 normal, 2 verbose */
void tp_log(int level, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

#endif
