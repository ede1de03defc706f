/* bend_switch.c - the branch switch from a located instability of the
 * bending scene (the physical loading path, NOTES.md section 6): the known
 * branch followed to the relaxation angle as the candidates' reference,
 * the two signs of the critical mode (one where they are mirror images),
 * tp_cont_switch's relaxation or follow, and what the switched state says
 * of the event (collapse, kink, wrinkling, multi-wavelength).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mesh/mesh.h"
#include "run/bend_internal.h"
#include "run/checkpoint.h" /* tp_stop_signal */

/* The switch relaxes one sign where the mode's parity is below -this and
 * the state's mirror defect below TP_MIRROR_DEFECT times the perturbation,
 * from the state's symmetric part and the mode's antisymmetric part; a
 * follow (which starts from the state itself) asks TP_MIRROR_DEFECT_FOLLOW. */
#define TP_MIRROR_PARITY 0.99
#define TP_MIRROR_DEFECT 0.2
#define TP_MIRROR_DEFECT_FOLLOW 0.02

/* The switch's reference follows the known branch in TP_REF_STEPS equal
 * steps of theta (h each) from the branch's last point; each step's Newton
 * starts from a prediction instead of the last state: step 1 along the
 * branch's tangent there (dx/dtheta = tx / tl, arclength.c), unless the
 * point is near a fold (|tl| < TP_NEAR_FOLD_TL, cont.h, where the tangent
 * comes from the bordered system and says little about x),
 * then the secant through the last two states (x_k = 2 x_{k-1} - x_{k-2}).
 * x holds x_{k-1} on entry and the prediction on return; prev keeps x_{k-1}
 * for the next step. The prediction's error is O(h^2), the plain restart's
 * O(h): on the quick start, eight plain steps took 21 factorizations, eight
 * predicted ones 16, four predicted ones 8, and 6 once tp_cont_newton
 * stopped at the round-off floor without refactoring; the reference the
 * same to 1e-10 (bench item 14). */
#define TP_REF_STEPS 4
/* Newton iterations per step. From an O(h^2) start Newton converges in two
 * or three where it converges at all (the quick start: 6 factorizations
 * for the four steps); where it does not, the known branch is nearly
 * singular past a many-fold onset and the residual creeps (bend_p026 at
 * 26k: 3.7e-8 against ftol 1e-9 after 30 iterations, at both bifurcations,
 * 23 and 30 factorizations, each an LDL^T on that unstable branch). Ten
 * iterations tell the two apart, and a creep whose damped step gains under
 * 1% stops at once (TP_NEWTON_STOP_STALLED, branch.c). */
#define TP_REF_MAXIT 10

static void reference_predict(const tp_cont *c, int n, int k, double h, double *x, double *prev)
{
    if (k == 1) {
        tp_cont_state s;
        tp_cont_snapshot(c, &s);
        memcpy(prev, x, sizeof(double) * n);
        if (s.tx && fabs(s.tl) >= TP_NEAR_FOLD_TL)
            for (int i = 0; i < n; i++) x[i] += h * s.tx[i] / s.tl;
        return;
    }
    for (int i = 0; i < n; i++) {
        const double xi = x[i];
        x[i] = 2 * xi - prev[i];
        prev[i] = xi;
    }
}

/* The known branch at the relaxation angle lam* + dl, into xref (which
 * holds the branch's last accepted point on entry), and its energy *Eref;
 * or no reference (*Eref = inf, xref = the event's state), with why in
 * events.json's "reference".
 *
 * It is followed from the branch's last accepted point (past the event,
 * where H is regular: from the event state itself, where H is singular
 * along the mode, Newton's step along the mode is round-off over round-off
 * and can land on the new stable branch, which then equals every candidate
 * and the switch rejects them all - seen at p_hat 0.026) in TP_REF_STEPS
 * equal steps of theta, each started from a prediction (reference_predict)
 * and corrected by plain Newton (which converges to the unstable
 * equilibrium as readily as to a stable one). It must come out unstable. If
 * it comes out stable, Newton left the known branch for another stable
 * state (the branch folds before the relaxation angle, as the sinusoidal
 * branch does at p_hat 0.026, or the step along the soft mode carried it
 * off): that is no reference, which is reported, and the switch then
 * treats the event like a fold. At a fold there is no known state past it:
 * any stable state counts, and the distance is measured from the event's
 * state. (Comparing with the stable state instead rejected both candidates
 * at p_hat 0.026, which relaxed to a state 3e-8 above it, and left the run
 * on the unstable branch.) The same holds, reported, when a step's Newton
 * does not converge (then xref is no equilibrium), and when the branch past
 * the event has more than switch_ref_max_neg negative eigenvalues: past a
 * few, every factorization of the known branch is the simplicial LDL^T (the
 * lifted LL^T keeps TP_LIFT_MAX = 8 lifts), 10-16 times an LL^T, and at
 * p_hat 0.013, where 16 modes cross in one step, the reference took over 30
 * minutes. Any stable state is off so unstable a branch; the reference
 * would only add the energy comparison. */
static int follow_reference(bend *b, tp_cont *c, const tp_event *ev, cJSON *e, int id, double dl, double *xref,
                            double *Eref)
{
    tp_run *r = b->r;
    const int n = 3 * r->mesh->nv;
    const char *noref = NULL; /* why there is no reference, or NULL */
    int rc = TP_OK;
    *Eref = INFINITY;
    if (ev->neg_after > r->cs.switch_ref_max_neg) {
        noref = "skipped";
        tp_run_warn(r, "event %d: the known branch has %d negative eigenvalues past the event, more than "
                       "analysis.switch_reference_max_neg = %d: the switch follows no reference and takes "
                       "any stable state, as at a fold",
                    id, ev->neg_after, r->cs.switch_ref_max_neg);
    } else {
        int it;
        double res = 0;
        const double l0 = tp_cont_lambda(c);
        const long f0 = tp_counter_get("hess.factor");
        double *xp = tp_malloc(sizeof(double) * n);
        if (!xp) rc = TP_ERR_NOMEM;
        for (int k = 1; k <= TP_REF_STEPS && !rc && !noref; k++) {
            const double lk = l0 + (ev->lam + dl - l0) * k / TP_REF_STEPS;
            if (tp_stop_signal) {
                tp_error_set(TP_ERR_INTERRUPTED, "following the known branch interrupted by signal %d at "
                             "theta %.6f deg", (int)tp_stop_signal, lk / DEG);
                rc = TP_ERR_INTERRUPTED;
                break;
            }
            reference_predict(c, n, k, (ev->lam + dl - l0) / TP_REF_STEPS, xref, xp);
            rc = tp_cont_newton(&b->ops, xref, lk, b->co.ftol, b->co.xtol, TP_REF_MAXIT,
                                TP_NEWTON_CHORD | TP_NEWTON_STOP_STALLED, &it, &res);
            if (!rc && !(res < b->co.ftol)) {
                noref = "unconverged";
                tp_run_warn(r, "event %d: following the known branch, Newton stalled at theta %.6f deg "
                               "(rms force %.3g, solver.ftol %.3g): the switch has no reference and takes "
                               "any stable state, as at a fold",
                            id, lk / DEG, res, b->co.ftol);
            }
        }
        free(xp);
        cJSON_AddNumberToObject(e, "reference_factorizations", (double)(tp_counter_get("hess.factor") - f0));
        int fneg = -1, fnev;
        double fev;
        if (!rc && !noref) rc = tp_cont_count_negative(&b->ops, xref, ev->lam + dl, 1, &fev, NULL, &fnev, &fneg);
        if (rc) return rc;
        if (!noref) {
            *Eref = b->ops.energy(b->ops.ctx, xref, ev->lam + dl);
            cJSON_AddNumberToObject(e, "reference_negative_eigenvalues", fneg);
            if (fneg == 0) {
                noref = "stable";
                tp_run_warn(r, "event %d: the known branch at theta %.6f deg came out stable (Newton left "
                               "it): the switch has no reference and takes any stable state, as at a fold",
                            id, (ev->lam + dl) / DEG);
                cJSON_AddNumberToObject(e, "reference_energy_discarded", *Eref);
                *Eref = INFINITY;
            }
        }
    }
    /* how the switch judged its candidates: against the known branch
     * ("followed"), or as at a fold (why there was none) */
    cJSON_AddStringToObject(e, "reference", noref ? noref : "followed");
    if (noref) memcpy(xref, ev->x, sizeof(double) * n);
    return TP_OK;
}

static void apply_H(void *ctx, const double *p, double *Hp) { tp_hess_matvec(ctx, p, Hp); }

/* A mirror-symmetric state and an antisymmetric mode: the two signs'
 * states are mirror images (mirror.c), of the same energy; one is relaxed.
 * The soft phase mode of a wrinkled branch leaves its states off symmetric
 * (4e-5 - 2.8e-3 edges measured), so the relaxations start from the
 * state's symmetric part and the mode's antisymmetric part, whose two
 * signs are exact images. That moves the start by half the defect, which
 * TP_MIRROR_DEFECT keeps within a tenth of the perturbation itself
 * (docs/DECISIONS.md). A follow starts on the branch from the state as
 * located, and keeps the tighter TP_MIRROR_DEFECT_FOLLOW (at 1.2e-3 edges,
 * 1.2% of the perturbation, 113k's two relaxations ended 1.5e-13 apart in
 * energy without the symmetrization).
 *
 * A bifurcation's mode of mixed parity at such a state (|parity| below
 * TP_MIRROR_PARITY: a symmetric and an antisymmetric eigenvector of nearly
 * equal eigenvalues, which ARPACK returns mixed by round-off; 113k's onset,
 * 0 -> 4, gave parity +0.9994 in one run and +0.553 in another) is
 * resolved first, at the symmetrized state, into its part of the lower
 * Rayleigh quotient (tp_mirror_resolve, H assembled there): the switch's
 * direction is then a definite eigenvector, not the round-off's choice
 * within the pair. */
static int mirror_signs(bend *b, int kind, tp_event *ev, cJSON *e)
{
    tp_run *r = b->r;
    const int fv = tp_run_fixed_vertex(r);
    if (!b->mirror || b->mirror[fv] != fv) return TP_OK;
    const double def = tp_mirror_defect(r->mesh, b->mirror, ev->x, fv);
    double par = tp_mirror_parity(r->mesh, b->mirror, ev->mode);
    cJSON_AddNumberToObject(e, "mirror_defect_edges", def);
    cJSON_AddNumberToObject(e, "mode_parity", par);
    const int follow = ev->follow_steps > 0;
    const double dmax = (follow ? TP_MIRROR_DEFECT_FOLLOW : TP_MIRROR_DEFECT) * r->cs.switch_amp;
    if (kind == TP_EVENT_BIFURCATION && !follow && fabs(par) < TP_MIRROR_PARITY && def < dmax) {
        tp_mirror_symmetrize(r->mesh, b->mirror, ev->x, fv);
        tp_model_params_of(r->model)->theta = ev->lam;
        double q[2];
        int keep;
        int rc = tp_model_hessian(r->model, ev->x, r->H);
        if (!rc) rc = tp_mirror_resolve(r->mesh, b->mirror, ev->mode, apply_H, r->H, q, &keep);
        if (rc) return rc;
        if (keep) {
            const double p0 = par;
            par = tp_mirror_parity(r->mesh, b->mirror, ev->mode);
            cJSON *mr = cJSON_AddObjectToObject(e, "mode_resolved");
            cJSON_AddNumberToObject(mr, "parity", par);
            cJSON_AddNumberToObject(mr, "rayleigh_symmetric", q[0]);
            cJSON_AddNumberToObject(mr, "rayleigh_antisymmetric", q[1]);
            tp_count("switch.mode_resolved", 1);
            tp_log(1, "  switch: mode parity %+.6f resolved to its %s part (Rayleigh quotients %.6e symmetric, "
                      "%.6e antisymmetric)\n", p0, keep < 0 ? "antisymmetric" : "symmetric", q[0], q[1]);
        }
    }
    ev->mirror_signs = par < -TP_MIRROR_PARITY && def < dmax;
    if (ev->mirror_signs && !follow) {
        tp_mirror_symmetrize(r->mesh, b->mirror, ev->x, fv);
        tp_mirror_antisymmetrize(r->mesh, b->mirror, ev->mode);
        tp_count("switch.mirror_symmetrized", 1);
    }
    tp_log(1, "  switch: state %.2e edges from mirror-symmetric, mode parity %+.6f%s\n", def, par,
           !ev->mirror_signs ? ""
           : follow          ? ": the signs are mirror images, one is followed"
                             : ": the signs are mirror images, one is relaxed from the symmetric parts");
    return TP_OK;
}

/* states/event_NN_<what>.vtu of xs, named in the switch's entry sw */
static int write_switch_state(bend *b, cJSON *sw, int id, const char *what, const double *xs)
{
    char f[64], p[1200];
    snprintf(f, sizeof f, "states/event_%02d_%s.vtu", id, what);
    if (!b->r->cs.write_states || tp_run_path(b->r, f, p, sizeof p)) return TP_OK;
    int rc = tp_run_write_state(b->r, f, xs);
    if (!rc) cJSON_AddStringToObject(sw, "file", f);
    return rc;
}

/* No stable state near the branch, but the relaxation ran downhill away
 * from it: a snap. Its torque (the hands' 1/2 dE/dtheta is defined off
 * equilibrium too) says how much load the tube lost on the way; the state
 * is kept for inspection, never continued from. */
static int runaway(bend *b, const tp_event *ev, const obs *o, cJSON *sw, int id, double lr, double dE,
                   bend_history *h, bend_switched *out, const char **cls)
{
    tp_run *r = b->r;
    tp_model_params_of(r->model)->theta = lr;
    obs os;
    int rc = bend_observe(b, out->xs, b->ops.dE_dlam(b->ops.ctx, out->xs, lr), &os);
    if (rc) return rc;
    tp_model_params_of(r->model)->theta = ev->lam;
    const double drop = (o->M - os.M) / fabs(o->M);
    cJSON_AddBoolToObject(sw, "runaway", 1);
    cJSON_AddNumberToObject(sw, "energy_below_known_branch", dE);
    cJSON_AddNumberToObject(sw, "M_hat", os.M);
    cJSON_AddNumberToObject(sw, "torque_drop", drop);
    if (drop > 0.05) {
        *cls = (h->nfirst == 0) ? "collapse" : "kink";
        out->why_stop = (h->nfirst == 0)
                            ? "the tube collapsed (no stable state near the branch; the branch beyond is unstable)"
                            : "the tube kinked (no stable state near the branch; the branch beyond is unstable)";
    } else if (h->nfirst == 0) *cls = "instability (no stable state found nearby)";
    if ((rc = write_switch_state(b, sw, id, "runaway", out->xs)) != TP_OK) return rc;
    tp_log(1, "tubepath: event %d: no stable state nearby; the relaxation ran away (torque drop %.0f%%)\n", id,
           100 * drop);
    return TP_OK;
}

/* A stable state found at lr: the new branch's start, and what it says of
 * the event. */
static int switched(bend *b, const obs *o, cJSON *sw, int id, double lr, double dE, bend_history *h,
                    bend_switched *out, const char **cls)
{
    tp_run *r = b->r;
    out->switched = 1;
    out->lam_s = lr;
    tp_model_params_of(r->model)->theta = lr;
    obs os;
    int rc = bend_observe(b, out->xs, b->ops.dE_dlam(b->ops.ctx, out->xs, lr), &os);
    if (rc) return rc;
    const double drop = (o->M - os.M) / fabs(o->M);
    cJSON_AddNumberToObject(sw, "energy_below_known_branch", dE);
    cJSON_AddNumberToObject(sw, "M_hat", os.M);
    cJSON_AddNumberToObject(sw, "torque_drop", drop);
    cJSON_AddNumberToObject(sw, "lambda", os.lambda);
    cJSON_AddNumberToObject(sw, "A", os.A);
    if (b->curv && b->have_ref) {
        cJSON_AddNumberToObject(sw, "kappa_thth_inner", os.kthth_inner);
        cJSON_AddNumberToObject(sw, "theta_w_deg", os.theta_w / DEG);
    }
    if (os.folded || drop > 0.05) *cls = (h->nfirst == 0) ? "collapse" : "kink";
    else if (h->nfirst == 0) *cls = "wrinkling", b->sinus = 1;
    else if ((h->last_lambda > 0 && os.lambda > 0 && fabs(os.lambda / h->last_lambda - 1) > 0.15) || os.multi)
        *cls = "multi-wavelength";
    if (os.lambda > 0) h->last_lambda = os.lambda;
    if ((rc = write_switch_state(b, sw, id, "switched", out->xs)) != TP_OK) return rc;
    if (os.folded) out->why_stop = "the state past the event has a folded innermost line (kink): the model is not physical beyond it";
    return TP_OK;
}

int bend_switch(bend *b, tp_cont *c, int kind, tp_event *ev, const obs *o, cJSON *e, int id,
                bend_history *h, bend_switched *out, const char **cls)
{
    tp_run *r = b->r;
    const int n = 3 * r->mesh->nv;
    const double dl = r->cs.switch_dtheta_deg * DEG;
    double *xref = tp_malloc(sizeof(double) * n);
    if (!xref) return TP_ERR_NOMEM;
    /* The reference is the switch's cost, not the location's: its phase
     * and its own timer (at p_hat 0.164 it took 29 of the 31 minutes the
     * report had put under "event location"). */
    tp_phase_enter("branch switching");
    double t0 = tp_wtime();
    memcpy(xref, kind == TP_EVENT_FOLD ? ev->x : tp_cont_x(c), sizeof(double) * n);
    double Eref = INFINITY;
    int rc = kind != TP_EVENT_FOLD ? follow_reference(b, c, ev, e, id, dl, xref, &Eref) : TP_OK;
    tp_time_add("events.switch_reference", tp_wtime() - t0);
    if (rc) { free(xref); return rc; }
    /* at a bifurcation only: at a fold the mode is the known branch's own
     * direction, and there is no other branch to follow */
    ev->follow_steps = kind == TP_EVENT_BIFURCATION ? r->cs.switch_follow : 0;
    if ((rc = mirror_signs(b, kind, ev, e)) != TP_OK) { free(xref); return rc; }
    int found = 0;
    double Es = 0;
    t0 = tp_wtime();
    const long fp0 = tp_counter_get("switch.follow_points"), fr0 = tp_counter_get("switch.follow_reached");
    rc = tp_cont_switch(&b->ops, &b->co, ev, dl, r->cs.switch_amp * r->mesh->edge_mean, tp_tube_relax, xref,
                        Eref, 0.01 * r->cs.switch_amp * r->mesh->edge_mean, out->xs, &found, &Es);
    tp_time_add("events.switch", tp_wtime() - t0);
    free(xref);
    if (rc) return rc;
    cJSON *sw = cJSON_AddObjectToObject(e, "switch");
    cJSON_AddBoolToObject(sw, "found", found == TP_SWITCH_FOUND);
    /* the signs tried, less those that reached a stable state along the
     * bifurcated branch (switch_follow), which were not relaxed */
    const long followed = tp_counter_get("switch.follow_reached") - fr0;
    cJSON_AddNumberToObject(sw, "signs_relaxed", (ev->mirror_signs ? 1 : 2) - (double)followed);
    if (ev->follow_steps > 0) {
        cJSON_AddNumberToObject(sw, "signs_followed", (double)followed);
        cJSON_AddNumberToObject(sw, "follow_points", (double)(tp_counter_get("switch.follow_points") - fp0));
    }
    cJSON_AddNumberToObject(sw, "theta_deg", (ev->lam + dl) / DEG);
    const double dE = isfinite(Eref) ? Eref - Es : 0;
    if (found == TP_SWITCH_RUNAWAY) return runaway(b, ev, o, sw, id, ev->lam + dl, dE, h, out, cls);
    if (found) return switched(b, o, sw, id, ev->lam + dl, dE, h, out, cls);
    if (h->nfirst == 0) *cls = "instability (no stable state found nearby)";
    return TP_OK;
}
