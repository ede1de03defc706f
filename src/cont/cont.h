/* cont.h - pseudo-arclength continuation of equilibria g(x, lambda) = 0,
 * g = grad_x E, with stability monitoring, event location and branch
 * switching. The code sees the problem only through tp_cont_ops, so the same
 * code runs the tube (lambda = lid angle theta, or pressure p) and the small
 * analytic systems of the tests.
 *
 * Arclength: with the scaled norm ||(dx, dl)||^2 = w |dx|^2 + dl^2, the
 * predictor steps ds along the unit tangent t = (tx, tl) and the corrector
 * solves the bordered system
 *     [ H        g_l ] [dx]     [ g                                     ]
 *     [ w tx^T   tl  ] [dl] = - [ w tx.(x - x_p) + tl (l - l_p)          ]
 * by bordering on the problem's factorization of H (two solves per
 * iteration). Bordering is well conditioned away from singular H and
 * remains usable near a fold because the Schur complement tl - w tx.H^-1 g_l
 * stays away from zero where the bordered matrix is regular; the problem's
 * factorization must therefore handle indefinite H (LDL^T), see ops.factor.
 * w is fixed on the first step so that the first tangent has equal x and
 * lambda parts: ds is then about sqrt(2) times the change in lambda.
 *
 * Step control: the next ds grows by 1.5 after an easy step (at most
 * corr_target - 2 corrector iterations), shrinks by 0.7 after a hard one
 * (more than corr_target + 2), and is cut in half when the tangent turns by
 * more than max_angle, when several eigenvalues cross zero in one step (down
 * to ds0/4; where a fresh factorization of the corrector already shows
 * them, the corrector stops there and the step is cut without the point's
 * inertia or eigen-solve), or when the corrector fails (no convergence in
 * corr_maxit iterations, growing residual, non-finite values); it stays within
 * [ds_min, ds_max] (a hard step's successor shrinks to ds_min at the
 * least), and a rejection that halves the step below ds_min stops the
 * branch with TP_STEP_TOO_SMALL. A failed corrector leaves a memory: the
 * steps that follow are capped at 0.8 times the one that failed, the cap
 * rising by 1.1 per easy step taken at it (arclength.c grow_capped;
 * without it the growth by 1.5 retried the failed size two points later,
 * every time). The corrector is a chord method: it reuses the last
 * factorization while the residual falls fourfold per iteration, and
 * below ftol while its last step is within 100 xtol (a residual at its
 * round-off floor falls slowly with any factorization).
 *
 * Convergence: the RMS force below ftol and the last step below xtol, or a
 * force below ftol that no longer falls: the round-off floor, where the
 * step is noise of size cond(H) eps, or a soft mode with a strong cubic
 * term, along which Newton stalls (on the wrinkled branch, the phase of
 * the wrinkles: eigenvalue 1e-6 of the wrinkling modes', a stall at 1e-10
 * with the state still 7e-4 R0 RMS from its equilibrium, docs/DECISIONS.md).
 * Such a point meets the user's force tolerance and is accepted; counted
 * "cont.corrector_stalled". So is, where a step's corrector fails after
 * one of its iterates (not the predictor) met ftol, the lowest such iterate
 * (it was stepped from only because its step was above xtol; also counted
 * "cont.corrector_returned"; not in the event location).
 * Where the corrector fails from a stable point
 * (its full steps along such a mode raise the force) and the problem
 * offers ops.minimize, the step is retried at fixed lambda, the
 * predictor's, by that descent method (a natural-parameter step, counted
 * "cont.natural"; a descent that stopped unconverged by its own rule with
 * its force below ftol is accepted, counted "cont.natural_force_met"); the
 * angle and inertia checks apply to its point as to the corrector's.
 *
 * Events between two accepted points: a change in the number of negative
 * eigenvalues of H (tp_cont_count_negative: the inertia, or more where the
 * eigenvalues show more) with tl of one sign is a bifurcation; a sign
 * change of tl is a fold (limit point) in lambda, which also changes the
 * inertia by one. Both are located by the Illinois variant
 * of regula falsi on a test function along the arclength (for a
 * bifurcation the eigenvalue whose mode overlaps most the crossing mode at
 * the far end; tl for a fold), each evaluation being a corrector solve from
 * the earlier point, until lambda is known to event_tol relative.
 */
#ifndef TP_CONT_H
#define TP_CONT_H

#include "linalg/linalg.h"

typedef struct tp_cont_ops {
    int n;                 /* length of x */
    double nnode;          /* RMS residual = sqrt(|g|^2 / nnode) (vertices for the tube) */
    void *ctx;
    double (*energy)(void *ctx, const double *x, double lam);
    /* Gradient at (x, lam) (constrained coordinates zero). Returns TP_OK. */
    int (*gradient)(void *ctx, const double *x, double lam, double *g);
    int (*dgrad_dlam)(void *ctx, const double *x, double lam, double *dg);
    double (*dE_dlam)(void *ctx, const double *x, double lam);
    /* Assembles H(x, lam) + shift I and factors it; fills fi (posdef, and the
     * exact inertia in fi->neg when want_inertia). Must succeed on
     * indefinite nonsingular H. */
    int (*factor)(void *ctx, const double *x, double lam, int want_inertia, tp_factor_info *fi);
    int (*solve)(void *ctx, const double *b, double *y); /* with the last factorization */
    /* The k smallest eigenpairs of H(x, lam), which it assembles (ascending;
     * evecs k x n, may be NULL); warm may be NULL. Returns the number
     * converged or a negative error. Optional (NULL: no eigenvalues). */
    int (*eigs)(void *ctx, const double *x, double lam, int k, const double *warm, double *evals,
                double *evecs);
    /* Right after eigs(x, lam): 1 (filling fi) if the factorization the
     * eigen-solve left is the one factor(x, lam, 1, fi) would make, up to
     * round-off, and definite, so that it can stand for it (solves, tangent,
     * the next chord corrector); else 0. Optional (NULL: never). */
    int (*factored)(void *ctx, tp_factor_info *fi);
    /* The bordered system [H(x, lam), col; row^T, d] [y; yl] = [rhs; rhs_l]
     * solved whole (H assembled at (x, lam), unshifted), valid where H is
     * singular. Optional (NULL: no fallback). The continuation uses it only
     * where bordering on H's factorization fails or is unreliable: a solve
     * that fails (zero pivot) or is non-finite, or a tangent whose lambda
     * part falls below TP_NEAR_FOLD_TL (near a fold, arclength.c); counted
     * "cont.bordered_tangent", "cont.bordered_corrector". */
    int (*bsolve)(void *ctx, const double *x, double lam, const double *col, const double *row, double d,
                  const double *rhs, double rhs_l, double *y, double *yl);
    /* Minimises E(., lam) from x in place by a descent method that stops
     * where H is not positive definite; *ok = 1 when it converged (RMS
     * force *res below ftol), *iters its iterations. Optional (NULL: no
     * natural-parameter fallback). */
    int (*minimize)(void *ctx, double *x, double lam, int *iters, double *res, int *ok);
} tp_cont_ops;

typedef struct tp_cont_opts {
    double ds0, ds_min, ds_max;
    double lam_min, lam_max;  /* the branch stops when lambda leaves this range */
    int corr_maxit, corr_target;
    double ftol, xtol;        /* corrector: RMS residual and RMS step */
    double max_angle;         /* radians between successive tangents */
    double event_tol;         /* relative tolerance on lambda at an event */
    int nev;                  /* eigenvalues per point (0: inertia only) */
    int direction;            /* +1: lambda increases at the start, -1 decreases */
    const volatile int *stop; /* non-NULL: a corrector iteration or a location's evaluation
                                 that finds *stop set returns TP_ERR_INTERRUPTED (the
                                 accepted point stays the last one) */
} tp_cont_opts;

enum { TP_EVENT_NONE = 0, TP_EVENT_BIFURCATION = 1, TP_EVENT_FOLD = 2 };

typedef struct tp_cont_point {
    double lam, E, dEdl;
    double tl;                /* lambda part of the unit tangent */
    int neg;                  /* negative eigenvalues of H */
    int nevals;
    double evals[16];
    int iters;                /* corrector iterations */
    double ds;                /* the step that reached this point */
    double res;               /* RMS residual */
} tp_cont_point;

typedef struct tp_event {
    int kind;                 /* TP_EVENT_* */
    double lam, E, dEdl;
    int neg_before, neg_after;
    int multiplicity;         /* eigenvalues that crossed zero */
    double evals[16];
    int nevals;
    double *x;                /* located state (n), owned by the event */
    double *mode;             /* critical eigenvector (n), or NULL */
    int iterations;           /* test-function evaluations */
    double lam_bracket[2];
    int located;              /* the bracket narrowed to event_tol (else a corrector failure stopped it) */
    double f_bracket[2];      /* the test function at the bracket's ends (lam_bracket) */
    int jump;                 /* located, and f at both ends over 100 times what the first bracket's
                                 slope gives over the last one's width: f jumps across zero there
                                 (two families of states met by the corrector), no crossing */
    int mirror_signs;         /* set by the caller: x +- a mode are images of each other under a symmetry
                                 of the problem, so tp_cont_switch relaxes the + sign alone */
    double w;                 /* the located branch's arc-length weight on x (tp_cont_switch's follow) */
    int follow_steps;         /* set by the caller: tp_cont_switch first follows the bifurcated
                                 branch for up to this many points (0: relaxes at once) */
} tp_event;

typedef struct tp_cont tp_cont;

/* Near a fold: a unit tangent whose lambda part |tl| is below this comes
 * from the bordered system, and dx/dlambda = tx / tl says little there. */
#define TP_NEAR_FOLD_TL 0.3

/* Starts a branch at an equilibrium (x0, lam0) (copied). */
tp_cont *tp_cont_create(const tp_cont_ops *ops, const tp_cont_opts *o, const double *x0, double lam0);
void tp_cont_free(tp_cont **c);
/* Takes one accepted step. On return *pt describes the new point and
 * *event is TP_EVENT_* detected between the previous point and this one.
 * Returns TP_OK; reason is TP_CONVERGED for a step taken, TP_STEP_TOO_SMALL
 * when step control gave up (the branch ends there), TP_MAXITER when
 * lambda left its range (the point is the last one inside). */
int tp_cont_step(tp_cont *c, tp_cont_point *pt, int *event, tp_reason *reason);
/* Locates the event detected by the last step between the previous and the
 * current point (the current point is unchanged). ev->x and ev->mode are
 * allocated; free with tp_event_clear. */
int tp_cont_locate(tp_cont *c, int kind, tp_event *ev);
void tp_event_clear(tp_event *ev);
const double *tp_cont_x(const tp_cont *c);
double tp_cont_lambda(const tp_cont *c);
const tp_cont_point *tp_cont_current(const tp_cont *c);
/* Evaluates the current point's description (energy, inertia, eigenvalues);
 * used for the first point of a branch. */
int tp_cont_describe(tp_cont *c, tp_cont_point *pt);
/* A branch that leaves its first point along a given unit tangent (tx, tl)
 * in the arc-length norm of weight w (w |tx|^2 + tl^2 = 1): describes the
 * point without computing its own tangent, which at a bifurcation point is
 * not unique (the bordered system is singular there). The next tp_cont_step
 * predicts along (tx, tl). Used to leave a bifurcation along its critical
 * mode (tp_cont_switch's follow). */
int tp_cont_start_along(tp_cont *c, const double *tx, double tl, double w, tp_cont_point *pt);

/* Checkpoints: what the next step depends on beyond x and lambda (the unit
 * tangent, the norm's weight, the step and its cap, the eigen warm start). Restoring
 * them and describing the point again (which rebuilds the factorization in
 * place exactly, all of it being deterministic) continues the branch bit for
 * bit as if it had not stopped. */
typedef struct tp_cont_state {
    const double *tx, *warm; /* the unit tangent's x part; the eigen warm start */
    double tl, w;            /* the tangent's lambda part; the norm's weight */
    double ds, ds_cap;       /* the next step; the step control's memory (0: none) */
} tp_cont_state;
void tp_cont_snapshot(const tp_cont *c, tp_cont_state *s);
int tp_cont_resume(tp_cont *c, const tp_cont_state *s, tp_cont_point *pt);

/* The number of negative eigenvalues of H(x, lam) (*neg; -1 if the
 * factorization gave no inertia): the factorization's inertia (of H + s I,
 * blind to eigenvalues in (-s, 0)) or, where ops->eigs is set and k > 0, the
 * number of the k smallest eigenvalues below zero where that is larger
 * (counted "cont.neg_from_eigs"). The eigenvalues go to evals (k, *nevals
 * converged; counted "cont.eigs_unconverged" when fewer than k), their
 * vectors to evecs (k x n, may be NULL). Leaves ops->factor's factorization
 * at (x, lam) in place. Every stability decision (a branch's points, the
 * switch's candidates and reference, the tube's relaxation) counts this
 * way (stability.c). */
int tp_cont_count_negative(const tp_cont_ops *ops, const double *x, double lam, int k, double *evals,
                           double *evecs, int *nevals, int *neg);

/* Branch switching at a located bifurcation: perturbs ev->x by +-amp along
 * ev->mode at lambda = ev->lam + dlam (just past the event), relaxes with
 * `relax` (NLCG for the tube; may be NULL) and polishes with Newton on g,
 * accepting a state that is stable (no negative eigenvalue), has lower
 * energy than the known branch there (E_ref), and lies at RMS distance
 * (sqrt(|dx|^2 / nnode)) > min_dist from it (x_ref). Of the two signs the
 * lower-energy acceptable state wins; with ev->mirror_signs the + sign
 * alone is tried (the other's states are its mirror images, of the same
 * energy; counted "switch.mirror_one_sign"). Returns TP_OK with *found =
 * TP_SWITCH_FOUND and x_out set. When neither sign gave such a state (the
 * reasons are logged) *found is TP_SWITCH_RUNAWAY if a candidate still ended
 * below E_ref and farther than min_dist, unconverged or unstable: x_out and
 * *E_out are then the lowest such candidate, the evidence of a snap (no
 * stable state near the branch; the relaxation ran off toward a distant one).
 * Otherwise TP_SWITCH_NONE. With ev->follow_steps > 0 each sign is first
 * followed along the bifurcated branch instead of relaxed (branch.c: a
 * first step on the mode's amplitude hyperplane, then the continuation,
 * through the branch's fold where the pitchfork is subcritical) to its
 * first stable point at lambda >= ev->lam + dlam, whose secant at that
 * lambda is polished and judged as a relaxed state is; a sign whose follow
 * gives up within follow_steps points is relaxed (counted
 * "switch.follow_points", "switch.follow_reached", "switch.follow_failed"). */
enum { TP_SWITCH_NONE = 0, TP_SWITCH_FOUND = 1, TP_SWITCH_RUNAWAY = 2 };
typedef int (*tp_relax_fn)(void *ctx, double *x, double lam);
int tp_cont_switch(const tp_cont_ops *ops, const tp_cont_opts *o, const tp_event *ev, double dlam,
                   double amp, tp_relax_fn relax, const double *x_ref, double E_ref, double min_dist,
                   double *x_out, int *found, double *E_out);

/* Newton on g(x, lam) = 0 at fixed lam (any equilibrium: the step is the
 * plain Newton step, damped by halving while the RMS residual grows).
 * Flags: TP_NEWTON_CHORD, an iteration first tries a step on the last
 * factorization and refactors only when that step does not halve the
 * residual, unless the residual is below ftol and that step below xtol:
 * converged at the round-off floor; TP_NEWTON_STOP_STALLED, it stops above
 * ftol after a full step that the damping cut to 1/64 or less for a gain
 * under 1% (counted "cont.newton_stalled"; branch.c). */
enum { TP_NEWTON_CHORD = 1, TP_NEWTON_STOP_STALLED = 2 };
int tp_cont_newton(const tp_cont_ops *ops, double *x, double lam, double ftol, double xtol, int maxit, int flags,
                   int *iters, double *res);

#endif
