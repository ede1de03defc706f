/* solve.h - equilibria of the model at fixed load: Newton with CHOLMOD and
 * nonlinear conjugate gradients, stopped on the same criteria.
 *
 * Convergence (both solvers): the RMS force per vertex over the free
 * vertices
 *     f_rms = sqrt( (1/nv) sum_{v != fixed} |dE/dx_v|^2 )   (units Y R0 internally)
 * is below ftol AND the RMS step per vertex of the last iteration is below
 * xtol (units R0). The fixed vertex of the Hessian (linalg.h) is held in
 * place by both solvers, so they solve the same reduced problem, and its
 * force is the reaction of that pin (tp_solve_stats.ffix), as in the
 * continuation's corrector (cont.h). The energy is translation invariant,
 * so at a true equilibrium the reaction is zero; but the roll gauge
 * (model/gauge.c) stiffens the weakly broken roll symmetry in H, and on a
 * state that is not mirror-symmetric the pin then holds the roll's small
 * torque: at bend_p026's kink a relaxation reached free forces of 3e-10
 * with a reaction of 5.6e-6, and counting the reaction (|f_fix| / sqrt(nv)
 * = 3.5e-8 against ftol 1e-9) kept it iterating to its cap of 500, the
 * step and the force unchanged for the last 350.
 */
#ifndef TP_SOLVE_H
#define TP_SOLVE_H

#include "io/case.h"
#include "model/model.h"

typedef struct tp_solve_opts {
    double ftol, xtol;
    int maxiter;
    int indefinite;      /* TP_INDEF_SHIFT: shifted Newton; TP_INDEF_STOP: report and stop */
    double shift0;       /* floor shift of every factorization, H + shift0 I (run.h: TP_SHIFT_FLOOR) */
    int quiet;           /* no level-1 note when shifting starts (the per-iteration lines are level 2) */
    int expand;          /* steps that pass Armijo at a = 1 are tried at a = 2, 4, ..., 64 while
                            the energy keeps falling (newton.c; relaxations through a snap) */
    int flip;            /* L-BFGS: P flips H's negative curvatures where H + shift0 I is not
                            definite, instead of shifting every direction (lbfgs.c) */
    int unroll;          /* Newton, L-BFGS: the stopping test reads the force modulo the roll
                            (tp_stop_force below); the descent still moves along it */
    const volatile int *stop; /* non-NULL: stop with TP_INTERRUPTED before an iteration once *stop
                                 is nonzero (a signal's flag: relaxations run for up to an hour) */
    void (*progress)(void *ctx, int iter, double energy, double frms); /* non-NULL: called after
                                 every accepted iteration of Newton and L-BFGS (a terminal's
                                 progress line, tube_ops.c) */
    void *progress_ctx;
} tp_solve_opts;

typedef struct tp_solve_stats {
    tp_reason reason;
    int iter;            /* iterations done */
    double energy, frms, xrms;
    double ffix;         /* |force| on the fixed vertex: the pin's reaction (not in frms) */
    double fstop;        /* the force the last stopping test read: frms, or with opts.unroll
                            frms modulo the roll */
    int nfactor, nshift; /* factorizations; iterations that needed a shift */
    double shift_max;    /* largest shift used (0 if none) */
    int nls;             /* line-search backtracks */
    int nexpand;         /* step doublings accepted (opts.expand) */
    long ngrad;          /* gradient evaluations */
} tp_solve_stats;

/* RMS force per vertex of a gradient g (3 nv). */
double tp_rms_per_vertex(const double *g, int nv);
/* The same over the free vertices (all but fv, still divided by nv: the
 * convergence measure above); *ffix (may be NULL) gets |g_fv|. */
double tp_rms_free(const double *g, int nv, int fv, double *ffix);

/* The free RMS force the stopping test reads, in *f: that of g, or with
 * o->unroll that of g modulo the roll at x (tp_model_unroll, model/gauge.c;
 * buf: 3 nv doubles of scratch). On an asymmetric state the lattice leaves
 * a roll torque g.r that no descent balances: the step along the roll is
 * g.r / ks and leaves g.r as it was, so a test on the whole force holds a
 * minimiser at its cap, drifting (test_collapse's scene: 50 shifted-Newton
 * iterations at a free force of 3.217e-9 against ftol 1e-9, the energy
 * falling 9e-14 an iteration). The continuation seeks equilibria modulo
 * the roll; a relaxation that stops on the same force hands it a state its
 * polish accepts. Errors: those of tp_model_unroll. */
int tp_stop_force(tp_model *M, const tp_solve_opts *o, int fv, const double *x, const double *g, double *buf,
                  double *f);

/* Newton on the free coordinates: H dx = -g with a fresh factorization each
 * iteration, backtracking line search on the energy (Armijo), switching to
 * the gradient norm once energy differences drop to round-off. When H is not
 * positive definite, either shifts (H + mu I, mu grown until definite, which
 * makes the step a descent direction) or stops with TP_NOT_POSDEF. */
int tp_newton(tp_model *M, tp_hess *H, double *x, const tp_solve_opts *o, tp_solve_stats *st);

/* The energy line search of Newton and L-BFGS along d from x (energy E,
 * free RMS force frms, slope = g.d < 0; newton.c header): backtracking on
 * Armijo (c1 = 1e-4) from a = 1, a step whose decrease is below the
 * energy's round-off accepted when it lowers the force; then, where the
 * full step passed Armijo with a decrease above the round-off and expand
 * asks for it, doublings a = 2, 4, ... 64 while the energy keeps falling
 * and no vertex moves more than a quarter of the mean edge. The accepted
 * point and its gradient are left in *xt, *gt (the buffers are swapped with
 * *xe, *ge, which only expansion uses). Returns 1 when a step was
 * accepted (*a, *Et, *ft its factor, energy and free RMS force), else 0.
 * Counts gradients, halvings and doublings in st, doublings also under
 * expand_counter. */
typedef enum tp_expand {
    TP_EXPAND_NO,
    TP_EXPAND_YES,   /* whenever the full step passed (Newton's opts.expand) */
    TP_EXPAND_STEEP, /* only where g(x + d).d < 0.9 g.d, the curvature condition failing (L-BFGS) */
} tp_expand;
int tp_line_search(tp_model *M, int fv, const double *x, const double *d, double E, double frms, double slope,
                   tp_expand expand, const char *expand_counter, double **xt, double **gt, double **xe, double **ge,
                   double *a, double *Et, double *ft, tp_solve_stats *st);

/* The lift probe's back-off (newton.c header): H + shift0 I factored with a
 * lift probe (TP_FACTOR_LLT_TRY) when one is due, else with the kept lifts
 * (TP_FACTOR_LLT_KEPT); after a failed probe the next ones wait 1, 2, 4
 * ... 16 calls. fi->posdef answers for H. Start from { 0, 1 }. Counts the
 * factorization in st. */
typedef struct tp_lift_probe {
    int wait, gap;
} tp_lift_probe;
int tp_factor_probed(tp_hess *H, double shift0, tp_lift_probe *pb, tp_factor_info *fi, tp_solve_stats *st);

/* The shifted factorization of Newton's indefinite iterations, for any
 * solver that needs a definite matrix near H (assembled and just found not
 * definite at the shift floor): factors H + mu I (TP_FACTOR_LLT_KEPT) with
 * mu raised tenfold from max(mu_last / 10, 1e-8 x the mean diagonal,
 * 10 shift0) until it is definite, and returns that mu. Counts the
 * factorizations and the shift in st (nfactor, nshift, shift_max).
 * TP_ERR_NUMERIC when no shift up to 1e8 x the mean diagonal does. */
int tp_shift_until_definite(tp_hess *H, const tp_mesh *m, double shift0, double mu_last, double *mu,
                            tp_solve_stats *st);

/* L-BFGS with the factored Hessian as its initial inverse (lbfgs.c): the
 * long descents of a relaxation through a snap at one factorization per
 * TP_LBFGS_REFRESH iterations instead of one per step. Same options and
 * stopping criteria as tp_newton (indefinite and expand are ignored: P is
 * always made definite, and the line search expands where the curvature
 * condition fails); nshift counts the refactorizations that needed a shift.
 * A shift is kept for the next refreshes, one LL^T each while it suffices,
 * and asked down again after 1, 2, 4 ... TP_LBFGS_KEEP_MAX of them
 * (lbfgs.c, refactor): any definite P serves. No stability verdict: finish
 * with tp_newton where one is needed. With opts.flip, P flips H's negative
 * curvatures where H + shift0 I is not definite (tp_hess_flip, linalg.h):
 * H must have room for TP_LBFGS_FLIP more low-rank terms, and is left
 * holding them (reassemble before using it for H). */
#define TP_LBFGS_PAIRS 8
#define TP_LBFGS_REFRESH 20
#define TP_LBFGS_KEEP_MAX 8 /* refreshes a shift that could not fall is kept, at most */
#define TP_LBFGS_FLIP 6 /* eigenpairs an opts.flip refresh computes (H's low-rank terms it may add) */
int tp_lbfgs(tp_model *M, tp_hess *H, double *x, const tp_solve_opts *o, tp_solve_stats *st);

/* The step t off an unstable equilibrium x along a unit eigenvector v of
 * its Hessian, eigenvalue lambda < 0 (escape.c): toward lower energy from
 * amp, doubled while the energy falls; or, where the energy along v is
 * quartic at that scale (a state at a symmetric pitchfork), the minimum of
 * lambda t^2 / 2 + b t^4 with b measured; else amp toward the lower side.
 * xt (3 nv) is scratch. how gets the regime, the doublings and the energy
 * drop (measured for a descent, the model's for the quartic, E(x) minus the
 * lower side's for the fixed step). */
typedef enum { TP_ESCAPE_FIXED, TP_ESCAPE_DESCENT, TP_ESCAPE_QUARTIC } tp_escape_regime;
typedef struct tp_escape {
    tp_escape_regime regime;
    int doublings;
    double drop;
} tp_escape;
double tp_escape_step(tp_model *M, const double *x, const double *v, double lambda, double amp, double *xt,
                      tp_escape *how);
/* The same on any energy along the mode, energy(ctx, t) = E(x + t v). */
double tp_escape_step_1d(double (*energy)(void *ctx, double t), void *ctx, double lambda, double amp,
                         tp_escape *how);

/* Polak-Ribiere+ nonlinear CG (the paper's method) with restarts and a
 * secant line search on the directional derivative. maxiter counts CG
 * iterations. */
int tp_nlcg(tp_model *M, int fixed_vertex, double *x, const tp_solve_opts *o, tp_solve_stats *st);

#endif
