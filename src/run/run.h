/* run.h - one run of one scene: the run directory, the objects a scene
 * needs (mesh, model, Hessian), the scenes themselves, and the end-of-run
 * report (counters and timers, summary.json).
 *
 * A run directory is complete when it holds summary.json; while a run is in
 * progress it holds a file RUNNING, removed at the end. An existing
 * directory is never overwritten: it is an error, or with `force` it is
 * renamed to DIR.old.N first, so nothing already written is lost.
 */
#ifndef TP_RUN_H
#define TP_RUN_H

#include "io/case.h"
#include "linalg/linalg.h"
#include "mesh/mesh.h"
#include "model/model.h"
#include "run/units.h"
#include "solve/solve.h"

/* The floor shift of every Newton and corrector factorization, H + s I with
 * s = TP_SHIFT_FLOOR ks: far below the physical eigenvalues near an
 * instability's detection (1e-6 ks and more on the test meshes) and far
 * above the lattice's near-zero roll mode of the sparse part (~1e-10 ks),
 * whose random sign otherwise sends half the Cholesky factorizations to the
 * six-times slower LDL^T path. The solves are then those of H + s I: Newton
 * converges to the same equilibria (the residual is exact), and the inertia
 * counts the eigenvalues below -s. Event location uses the exact
 * eigenvalues (ARPACK), so the floor does not bias located events. (The
 * lifted LL^T of linalg, TP_FACTOR_LLT, now pins the roll itself, so the
 * floor no longer decides between Cholesky and LDL^T; it stays so that the
 * matrix factored, and every result, stays as it was.) */
#define TP_SHIFT_FLOOR 1e-8

typedef struct tp_run_flags {
    int force;    /* move an existing run directory aside */
    int profile;  /* print every counter and timer of each phase */
    int previous; /* tp_run_resume: from the checkpoint before the last (checkpoint.h) */
    const char *const *sets; /* tp_run_resume: "section.key=value" on top of case.json, */
    int nsets;               /* resumable keys only (tp_case_set_resumed) */
} tp_run_flags;

typedef struct tp_run {
    tp_case cs;
    tp_units u;
    tp_run_flags flags;
    char dir[1100];
    tp_mesh *mesh;
    tp_model *model;
    tp_hess *H;
    double *x;          /* current state, 3 nv */
    void *summary;      /* cJSON object written as summary.json at the end */
    void *warnings;     /* cJSON array inside summary */
    double t_start;
    double R_p, L_p;    /* pressurized radius and length (central region) after the ramp */
    int resume;         /* continuing from DIR's checkpoint (checkpoint.h) */
    tp_case resumed_from; /* resume: the case case.json held before the run's --set */
    int interrupted;    /* the signal that stopped the run, 0 if none */
    int ckpt_slot;      /* checkpoint .bin slot the last checkpoint.json names; -1 unknown */
} tp_run;

/* Entry point of `tubepath run`: validates, builds, runs the scene, writes
 * the report. Returns a process exit status: 0 done, 1 the run failed
 * (numerical or I/O; the reason is printed and stored), 2 bad input. */
int tp_run_case(const tp_case *c, const tp_run_flags *fl);
/* `tubepath run --resume DIR`: the case from DIR/case.json, the state from
 * its checkpoint; the same exit statuses. */
int tp_run_resume(const char *dir, const tp_run_flags *fl);

/* Shared steps, used by the scenes. */
int tp_run_setup(tp_run *r);             /* mesh, units, model, Hessian, x = x0 */
void tp_run_warn(tp_run *r, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
int tp_run_path(const tp_run *r, const char *file, char *out, size_t n);
int tp_run_solve(tp_run *r, tp_solve_stats *st); /* the scene's solver at the current load */
int tp_run_fixed_vertex(const tp_run *r); /* the vertex the solvers hold in place */
int tp_run_write_state(tp_run *r, const char *file, const double *x);
void tp_run_free(tp_run *r);

/* Scenes, and the pressure ramp they share (sets R_p, L_p). */
int tp_ramp_pressure(tp_run *r);
int tp_scene_pressurize(tp_run *r);
int tp_scene_bend(tp_run *r);

#endif
