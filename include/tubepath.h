/* tubepath.h - the public interface of libtubepath.
 *
 * tubepath traces the equilibria of a thin pressurized capped tube (a
 * triangulated spring-and-hinge shell) as its lids are turned, with Newton's
 * method on exact sparse Hessians (CHOLMOD). A program uses it through one
 * scene (tp_case, read from an INI case file) and one call, tp_run_case,
 * which writes a run directory; or through the objects below, one opaque
 * handle per concept, each with create/free (free sets the pointer to NULL).
 *
 * Internal units: R0 = 1, Y = E t = 1. Errors: functions return 0 (TP_OK) or
 * a TP_ERR_* code, with a message from tp_error_msg().
 */
#ifndef TUBEPATH_H
#define TUBEPATH_H

#define TP_VERSION "0.1.0"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct tp_case tp_case;       /* one scene: every key of the options table */
typedef struct tp_mesh tp_mesh;       /* the capped tube mesh and its topology */
typedef struct tp_model tp_model;     /* the energy terms a scene switches on */
typedef struct tp_hess tp_hess;       /* Hessian pattern, values and CHOLMOD factor */
typedef struct tp_run_flags tp_run_flags;

/* Errors. */
const char *tp_error_msg(void);
int tp_error_code(void);

/* Scenes: defaults from the options table, a case file on top, overrides
 * "section.key=value", cross-field validation. */
void tp_case_defaults(tp_case *c);
int tp_case_read(tp_case *c, const char *path);
int tp_case_set(tp_case *c, const char *assignment);
int tp_case_validate(const tp_case *c);

/* Runs a validated scene into its run directory. Returns a process exit
 * status: 0 done, 1 failed (reason in summary.json and on stderr), 2 bad
 * input. */
int tp_run_case(const tp_case *c, const tp_run_flags *flags);

#ifdef __cplusplus
}
#endif
#endif
