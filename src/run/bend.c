/* bend.c - the bending scene: pressurize, then follow the equilibria in the
 * lid target angle theta by arclength continuation (cont.h), with stability
 * at every point, events located and classified, critical modes exported,
 * and branch switching onto the stable state nearby at each instability
 * (the physical loading path, NOTES.md section 6).
 *
 * Rows of branch.csv carry the branch label: "fundamental" for the branch
 * from the straight tube, then "b1", "b2", ... for each branch entered by
 * a switch. Stops: theta beyond protocol.theta_max_deg, K_hat (from the
 * lids) beyond protocol.kappa_max, protocol.max_steps points, a step below
 * ds_min, or a state whose innermost line folded (a kink beyond which the
 * model is not physical); each stop is stated in summary.json ("stop").
 *
 * The scene's modules (bend_internal.h): bend_observe.c (a state's
 * observables), bend_output.c (branch.csv, profiles/, events.json,
 * modes/), bend_event.c (an event located, described and classified),
 * bend_switch.c (its branch switch).
 *
 * Theory basis (analysis.p_hat_basis): with E_eff, every dimensionless group
 * of the theory that carries the modulus uses Y_eff = E_eff t, the tangent
 * modulus of this run's ramp at the target pressure (pressurize.c):
 * p_hat_eff = p R / Y_eff and alpha_eff^2 = B / (Y_eff R^2) = alpha^2 Y/Y_eff
 * (the hinges' B is not rescaled: the lattice's nonlinearity is in its
 * springs). Torques and resultants the theory returns in units of Y_eff are
 * multiplied by Y_eff/Y, so that every theory column stays in the units of
 * the measured ones (E t R^2, E t); curvatures and angles carry no modulus.
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "run/bend_internal.h"
#include "run/checkpoint.h"

/* A solver stopped by a signal (TP_ERR_INTERRUPTED, its message set): the
 * run stops there as interrupted, saying why and how to resume. */
static void stop_on_signal(tp_run *r, const char **why_stop, const char *why)
{
    tp_log(1, "tubepath: %s\n", tp_error_msg());
    tp_error_clear();
    *why_stop = why;
    r->interrupted = tp_stop_signal;
}

/* Progress: on a terminal one line rewritten in place (step, theta, K_hat,
 * M_hat, events so far, the time left to theta_max at the mean rate so
 * far); nothing when stderr is not a terminal; a full line per step with
 * --verbose. */
static void progress(bend *b, const char *label, const tp_cont_point *pt, const obs *o, double t0)
{
    const double th = pt->lam / DEG, tmax = b->r->cs.theta_max_deg, el = tp_wtime() - t0;
    if (tp_log_level >= 2) {
        tp_log(2, "  [%s] step %4d  theta %8.4f deg  K_hat %.5f  M_hat %.6f  neg %d  newton %d  ds %.3g deg\n", label,
               b->step, th, o->K_lids, o->M, pt->neg, pt->iters, pt->ds / (M_SQRT2 * DEG));
    } else if (tp_log_level == 1 && isatty(STDERR_FILENO)) {
        double left = th > 0 ? el * (tmax - th) / th : 0;
        fprintf(stderr, "\r  [%s] step %d  theta %.3f deg  K_hat %.5f  M_hat %.5f  events %d  ~%.0f s left   ",
                label, b->step, th, o->K_lids, o->M, b->nevent, left > 0 ? left : 0);
    }
}

/* On resume past the first instability: theta_w's reference again, from
 * the event's state as written (the points of modes/event_NN.vtu, exact to
 * the bit), and whether b1 is the sinusoidal branch. The file name is built
 * from the event id, not read from events.json. */
static int resume_reference(bend *b)
{
    tp_run *r = b->r;
    const cJSON *e = NULL, *it;
    cJSON_ArrayForEach(it, b->events) {
        if (cJSON_IsTrue(cJSON_GetObjectItem(it, "first_instability"))) { e = it; break; }
    }
    const cJSON *id = cJSON_GetObjectItem(e, "id");
    if (!e || !cJSON_IsNumber(id) || !(id->valuedouble >= 1 && id->valuedouble <= cJSON_GetArraySize(b->events))) {
        tp_error_set(TP_ERR_INPUT, "--resume %s: the checkpoint is past the first instability, but events.json "
                     "marks none (\"first_instability\"): theta_w's reference curvature (analysis.curvature) "
                     "cannot be recomputed; rerun from the start", r->dir);
        return TP_ERR_INPUT;
    }
    const cJSON *cls = cJSON_GetObjectItem(e, "classification");
    b->sinus = cJSON_IsString(cls) && !strcmp(cls->valuestring, "wrinkling");
    char f[64], p[1200];
    snprintf(f, sizeof f, "modes/event_%02d.vtu", (int)id->valuedouble);
    int rc = tp_run_path(r, f, p, sizeof p);
    if (rc) return rc;
    double *x = tp_malloc(sizeof(double) * 3 * r->mesh->nv);
    if (!x) return TP_ERR_NOMEM;
    if (access(p, F_OK) != 0) {
        tp_error_set(TP_ERR_INPUT, "--resume %s: %s is missing: it holds the first instability's state, from "
                     "which theta_w's reference curvature (analysis.curvature) is recomputed; without it the "
                     "resumed rows would differ: rerun from the start", r->dir, f);
        rc = TP_ERR_INPUT;
    } else if ((rc = tp_vtu_read_points(p, r->mesh->nv, x)) != TP_OK) {
        char why[600];
        snprintf(why, sizeof why, "%s", tp_error_msg());
        tp_error_set(rc, "--resume %s: the first instability's state: %s", r->dir, why);
    } else {
        rc = bend_set_reference(b, x);
    }
    free(x);
    return rc;
}

/* A resume: the checkpoint read (the last, or with --previous the one
 * before it, which then becomes the last), the factorizations' memory, the
 * model's parameters and what the interrupted run had reported. On failure
 * the caller frees tx, warm and *saved. */
static int restore(tp_run *r, tp_ckpt *ck, double *tx, double *warm, cJSON **saved)
{
    tp_model_params *par = tp_model_params_of(r->model);
    int rc;
    const char *json = r->flags.previous ? TP_CKPT_PREV : "checkpoint.json";
    if ((rc = tp_ckpt_read_from(r->dir, json, r->mesh->nv, ck, r->x, tx, warm, (void **)saved)) != TP_OK) return rc;
    /* --previous: the pair read is whole, and it becomes the last (one
     * rename; the later checkpoint is dropped, as asked, and its rows are
     * truncated as any resume truncates them, tp_scene_bend). The next
     * checkpoint then goes to the later one's slot (checkpoint.h). */
    if (r->flags.previous) {
        char pp[1200], pc[1200];
        rc = tp_run_path(r, TP_CKPT_PREV, pp, sizeof pp);
        if (!rc) rc = tp_run_path(r, "checkpoint.json", pc, sizeof pc);
        if (!rc && rename(pp, pc) != 0) {
            tp_error_set(TP_ERR_IO, "--resume --previous: cannot move %s to %s: %s", pp, pc, strerror(errno));
            rc = TP_ERR_IO;
        }
        if (rc) return rc;
        tp_log(1, "tubepath: resuming from the checkpoint before the last (step %d)\n", ck->step);
    }
    if (r->H && (rc = tp_hess_memory_set(r->H, &ck->hm)) != TP_OK) {
        char msg[512];
        snprintf(msg, sizeof msg, "%s", tp_error_msg());
        tp_error_set(rc, "%s/checkpoint.json: %s", r->dir, msg);
        return rc;
    }
    par->p = ck->p;
    par->terms = ck->terms;
    par->theta = ck->lam;
    r->R_p = ck->R_p;
    r->L_p = ck->L_p;
    /* What the interrupted run had reported: its ramp, results, warnings. */
    cJSON *it = cJSON_DetachItemFromObject(*saved, "pressure_ramp");
    if (it) cJSON_AddItemToObject(r->summary, "pressure_ramp", it);
    cJSON *w = cJSON_GetObjectItem(*saved, "warnings"), *wi;
    cJSON_ArrayForEach(wi, w) cJSON_AddItemToArray(r->warnings, cJSON_Duplicate(wi, 1));
    if ((rc = tp_case_json_resumed(r, ck->step, ck->lam / DEG, *saved)) != TP_OK) return rc;
    tp_log(1, "tubepath: resuming %s at step %d (theta %.6f deg, branch %s)\n", r->dir, ck->step, ck->lam / DEG, ck->label);
    return TP_OK;
}

/* The theory of the onset in the run's basis (analysis.p_hat_basis), the
 * fold test's window from its wavelength, and summary.json's results: the
 * resumed run's (from saved) or new, with what this run recomputes set
 * afresh; *res_out the results object. */
static int theory(bend *b, cJSON *saved, cJSON **res_out)
{
    tp_run *r = b->r;
    const tp_case *cs = &r->cs;
    const double alpha_R = r->u.alpha / r->R_p; /* alpha ~ t / R with the pressurized radius */
    /* The ramp's tangent modulus at the target pressure (the paper's SI:
     * "the resulting d eps/dp for each pressure is inserted in eqs. E_eff,
     * nu_eff"): the stiffness of the lattice at the pressure the tube is
     * bent at. On resume it comes back with the saved pressure_ramp. */
    const cJSON *yv = cJSON_GetObjectItem(cJSON_GetObjectItem(cJSON_GetObjectItem(r->summary, "pressure_ramp"),
                                                              "effective_moduli"), "Y_eff_over_Y_at_target");
    const int have_ye = cJSON_IsNumber(yv) && isfinite(yv->valuedouble) && yv->valuedouble > 0;
    b->ye = 1;
    if (cs->p_hat_basis == TP_PBASIS_E_EFF) {
        if (!have_ye) {
            tp_error_set(TP_ERR_INPUT, "analysis.p_hat_basis = E_eff: the pressure ramp gave no effective modulus "
                         "E_eff (see the warnings); set analysis.p_hat_basis = E");
            return TP_ERR_INPUT;
        }
        b->ye = yv->valuedouble;
    }
    const double p_th = b->p_hat / b->ye, alpha_th = alpha_R / sqrt(b->ye);
    int rc = tp_theory_onset_compute(p_th, alpha_th, &b->on);
    if (rc) return rc;
    {
        /* The fold test averages the axis over one wrinkle wavelength (geometry.h):
         * lambda_SW (the theory's, above) in rings of the pressurized length. */
        const double spacing = r->L_p / (r->mesh->nring > 1 ? r->mesh->nring - 1 : 1);
        const double w = b->on.lambda_sw * r->R_p / spacing;
        b->fold_w = isfinite(w) && w < r->mesh->nring ? 2 * (int)ceil(0.5 * (w - 1)) + 1 : 0;
    }
    cJSON *res = saved ? cJSON_DetachItemFromObject(saved, "results") : NULL;
    if (res) cJSON_AddItemToObject(r->summary, "results", res);
    else res = cJSON_AddObjectToObject(r->summary, "results");
    static const char *const recomputed[] = { "theory", "p_hat", "p_hat_eff", "p_hat_basis", "R_pressurized",
                                              "L_pressurized" };
    for (size_t i = 0; i < sizeof recomputed / sizeof recomputed[0]; i++) /* below, identically */
        cJSON_DeleteItemFromObject(res, recomputed[i]);
    cJSON_AddNumberToObject(res, "p_hat", b->p_hat);
    if (have_ye) cJSON_AddNumberToObject(res, "p_hat_eff", b->p_hat / yv->valuedouble);
    cJSON_AddStringToObject(res, "p_hat_basis", cs->p_hat_basis == TP_PBASIS_E_EFF ? "E_eff" : "E");
    cJSON_AddNumberToObject(res, "R_pressurized", r->R_p);
    cJSON_AddNumberToObject(res, "L_pressurized", r->L_p);
    cJSON *tho = cJSON_AddObjectToObject(res, "theory");
    cJSON_AddNumberToObject(tho, "alpha", alpha_R);
    cJSON_AddStringToObject(tho, "basis", cs->p_hat_basis == TP_PBASIS_E_EFF ? "E_eff" : "E");
    cJSON_AddNumberToObject(tho, "Y_eff_over_Y", b->ye);
    cJSON_AddNumberToObject(tho, "p_hat_used", p_th);
    cJSON_AddNumberToObject(tho, "alpha_used", alpha_th);
    cJSON_AddNumberToObject(tho, "tft_K_hat_w", b->on.tft_K_w);
    cJSON_AddNumberToObject(tho, "tft_M_hat_w", b->ye * b->on.tft_M_w);
    cJSON_AddNumberToObject(tho, "qiu_kappa_hat_w", b->on.qiu_kappa_w);
    cJSON_AddNumberToObject(tho, "qiu_K_hat_w", b->on.qiu_K_w);
    cJSON_AddNumberToObject(tho, "qiu_M_hat_w", b->ye * b->on.qiu_M_w);
    cJSON_AddNumberToObject(tho, "lambda_sw", b->on.lambda_sw);
    *res_out = res;
    return TP_OK;
}

/* The checkpoint of c's current point, the last row of branch `branch`
 * (label), rows0 rows having been in branch.csv before this process. */
static int checkpoint(bend *b, tp_cont *c, int branch, const char *label, const bend_history *h, long rows0)
{
    tp_run *r = b->r;
    const tp_model_params *par = tp_model_params_of(r->model);
    tp_ckpt k = { .step = b->step, .branch = branch, .nevent = b->nevent, .nfirst = h->nfirst,
                  .nrows = rows0 + tp_csv_nrows(b->csv), .last_lambda = h->last_lambda, .R_p = r->R_p,
                  .L_p = r->L_p, .p = par->p, .terms = par->terms, .lam = tp_cont_lambda(c) };
    snprintf(k.label, sizeof k.label, "%s", label);
    tp_cont_state s;
    tp_cont_snapshot(c, &s);
    k.tl = s.tl;
    k.w = s.w;
    k.ds = s.ds;
    k.ds_cap = s.ds_cap;
    return tp_ckpt_write(r, &k, tp_cont_x(c), s.tx, s.warm);
}

int tp_scene_bend(tp_run *r)
{
    const tp_case *cs = &r->cs;
    if (!r->H) {
        tp_error_set(TP_ERR_INPUT, "protocol.scene = bend needs the Hessian: solver.method = newton or analysis.eigen = true");
        return TP_ERR_INPUT;
    }
    const int n3 = 3 * r->mesh->nv;
    tp_ckpt ck = { 0 };
    double *ck_tx = NULL, *ck_warm = NULL;
    cJSON *saved = NULL;
    int rc = TP_OK;
    tp_model_params *par = tp_model_params_of(r->model);
    if (r->resume) {
        ck_tx = tp_malloc(sizeof(double) * n3);
        ck_warm = tp_malloc(sizeof(double) * n3);
        if (!ck_tx || !ck_warm) rc = TP_ERR_NOMEM;
        else rc = restore(r, &ck, ck_tx, ck_warm, &saved);
        if (rc) {
            free(ck_tx); free(ck_warm);
            cJSON_Delete(saved);
            return rc;
        }
    } else {
        if ((rc = tp_ramp_pressure(r)) != TP_OK) return rc;
        par->terms |= TP_TERM_BIT(TP_TERM_HANDS);
    }
    if (!r->resume && cs->hands_protocol == TP_HANDS_AFTER_RAMP) {
        /* The reference protocol turns the hands on now, at theta = 0: a
         * large non-convex step (the domed lids are pulled flat), solved by
         * shifted Newton whatever the scene's choice. */
        tp_solve_opts o = { .ftol = cs->ftol, .xtol = cs->xtol, .maxiter = 10 * cs->maxiter,
                            .indefinite = TP_INDEF_SHIFT, .shift0 = TP_SHIFT_FLOOR * r->u.ks };
        tp_solve_stats st;
        par->theta = 0;
        if ((rc = tp_newton(r->model, r->H, r->x, &o, &st)) != TP_OK) return rc;
        if (st.reason != TP_CONVERGED) {
            tp_error_set(TP_ERR_NUMERIC, "switching the hands on after the ramp: newton stopped: %s (rms force %.3e)",
                         tp_reason_name(st.reason), st.frms);
            return TP_ERR_NUMERIC;
        }
    }
    bend b;
    memset(&b, 0, sizeof b);
    b.r = r;
    b.tc.r = r;
    b.ops = tp_tube_ops(&b.tc);
    b.nev = cs->eigen_on ? (cs->nev > MAXEV ? MAXEV : cs->nev) : 0;
    b.p_hat = par->p * r->R_p;
    b.curv = cs->curvature_on;
    b.profiles = cs->profiles_on;
    b.rows0 = r->resume ? ck.nrows : 0;
    cJSON *res = NULL;
    if ((rc = theory(&b, saved, &res)) != TP_OK) goto out;
    b.co = (tp_cont_opts){ .ds0 = cs->ds0 * DEG * M_SQRT2, .ds_min = cs->ds_min * DEG * M_SQRT2,
                           .ds_max = cs->ds_max * DEG * M_SQRT2, .lam_min = -10 * DEG,
                           .lam_max = cs->theta_max_deg * DEG, .corr_maxit = 15, .corr_target = 6,
                           .ftol = cs->ftol, .xtol = cs->xtol, .max_angle = 0.3, .event_tol = cs->event_tol,
                           .nev = b.nev, .direction = 1, .stop = &tp_stop_signal };
    b.events = cJSON_CreateArray();
    if (r->resume) {
        /* The events the checkpoint had seen; a later one is located again. */
        char p[1200];
        if (!(rc = tp_run_path(r, "events.json", p, sizeof p))) {
            cJSON_Delete(b.events);
            b.events = NULL;
            rc = tp_events_read(p, ck.nevent, (void **)&b.events);
        }
        if (!rc && !(rc = tp_run_path(r, "branch.csv", p, sizeof p))) rc = tp_csv_truncate(p, ck.nrows);
        b.nevent = ck.nevent;
        b.step = ck.step;
        if (rc) goto out;
    }
    if (!(b.mirror = tp_mesh_mirror_map(r->mesh))) {
        if (tp_error_code() == TP_ERR_NOMEM) { rc = TP_ERR_NOMEM; goto out; }
        tp_log(1, "tubepath: %s: every switch relaxes both signs\n", tp_error_msg());
        tp_error_clear();
    }
    b.prof = tp_geom_profile_create(r->mesh->nring);
    b.ws = tp_wrinkle_ws_create();
    b.isect = tp_isect_create(r->mesh);
    b.Nzz = tp_malloc(sizeof(double) * r->mesh->nv);
    if (b.curv) {
        b.kth = tp_malloc(sizeof(double) * r->mesh->nv);
        b.kref = tp_malloc(sizeof(double) * r->mesh->nv);
        b.axt = tp_malloc(sizeof(double) * 3 * r->mesh->nring);
        if (!b.kth || !b.kref || !b.axt) { rc = TP_ERR_NOMEM; goto out; }
    }
    if (b.curv && r->resume && ck.nfirst > 0 && b.prof && (rc = resume_reference(&b)) != TP_OK) goto out;
    char dirs[1200];
    tp_run_path(r, "modes", dirs, sizeof dirs);
    mkdir(dirs, 0777);
    tp_run_path(r, "states", dirs, sizeof dirs);
    mkdir(dirs, 0777);
    if (b.profiles) {
        tp_run_path(r, "profiles", dirs, sizeof dirs);
        mkdir(dirs, 0777);
    }
    if (!b.events || !b.prof || !b.ws || !b.isect || !b.Nzz || (rc = bend_open_csv(&b, r->resume)) != TP_OK) {
        rc = rc ? rc : TP_ERR_NOMEM;
        goto out;
    }
    rc = bend_write_events(&b);
    double *xs = tp_malloc(sizeof(double) * 3 * r->mesh->nv);
    if (!xs) { rc = TP_ERR_NOMEM; goto out; }
    const char *why_stop = NULL;
    const double t_bend = tp_wtime();
    int branch = r->resume ? ck.branch : 0, resuming = r->resume;
    double lam0 = r->resume ? ck.lam : 0;
    bend_history h = { .nfirst = r->resume ? ck.nfirst : 0, .last_lambda = r->resume ? ck.last_lambda : 0 };
    const double *x_start = r->x;
    const long rows0 = r->resume ? ck.nrows : 0; /* rows already in branch.csv */
    char label[32] = "fundamental";
    if (r->resume) snprintf(label, sizeof label, "%s", ck.label);
    while (!rc && !why_stop) {
        char phase[48];
        snprintf(phase, sizeof phase, "branch %s", label);
        tp_phase_enter(phase);
        tp_cont *c = tp_cont_create(&b.ops, &b.co, x_start, lam0);
        if (!c) { rc = TP_ERR_NOMEM; break; }
        tp_cont_point pt;
        obs o;
        if (resuming) {
            resuming = 0;
            const tp_cont_state s = { .tx = ck_tx, .warm = ck_warm, .tl = ck.tl, .w = ck.w, .ds = ck.ds,
                                      .ds_cap = ck.ds_cap };
            if ((rc = tp_cont_resume(c, &s, &pt)) != TP_OK) { tp_cont_free(&c); break; }
            par->theta = pt.lam;
        } else {
            if ((rc = tp_cont_describe(c, &pt)) != TP_OK) { tp_cont_free(&c); break; }
            par->theta = pt.lam;
            if ((rc = bend_observe(&b, tp_cont_x(c), pt.dEdl, &o)) != TP_OK || (rc = bend_write_row(&b, label, tp_cont_x(c), &pt, &o))) {
                tp_cont_free(&c);
                break;
            }
        }
        int switched = 0;
        while (!rc && !why_stop && !switched) {
            if (b.step >= cs->max_steps) { why_stop = "protocol.max_steps reached"; break; }
            int ev;
            tp_reason why;
            double t0 = tp_wtime();
            rc = tp_cont_step(c, &pt, &ev, &why);
            tp_time_add("cont.step", tp_wtime() - t0);
            if (rc == TP_ERR_INTERRUPTED) {
                /* A signal inside a step (a step costs a minute at 1e5
                 * vertices): stop there. The last checkpoint is the last
                 * accepted row's, from which a resume repeats the step. */
                rc = TP_OK;
                stop_on_signal(r, &why_stop, "interrupted by a signal during a continuation step: tubepath run "
                                             "--resume DIR repeats that step from the last checkpoint");
                break;
            }
            if (rc) break;
            if (why == TP_STEP_TOO_SMALL) {
                tp_run_warn(r, "%s", tp_error_msg());
                tp_error_clear();
                why_stop = "the continuation step fell below protocol.ds_min (see warnings)";
                break;
            }
            b.step++;
            par->theta = pt.lam;
            if ((rc = bend_observe(&b, tp_cont_x(c), pt.dEdl, &o)) != TP_OK) break;
            if ((rc = bend_write_row(&b, label, tp_cont_x(c), &pt, &o)) != TP_OK) break;
            progress(&b, label, &pt, &o, t_bend);
            if (ev != TP_EVENT_NONE) {
                const int nev0 = cJSON_GetArraySize(b.events);
                bend_switched sw = { .xs = xs };
                rc = bend_handle_event(&b, c, ev, branch, &h, &sw);
                switched = sw.switched;
                if (sw.why_stop) why_stop = sw.why_stop;
                if (rc == TP_ERR_INTERRUPTED) {
                    /* A signal during the event's location or its switch
                     * (relaxations, the known branch's reference): stop now
                     * rather than after it. The last checkpoint is the row
                     * before the event's, so a resume repeats the event in
                     * full; the rows and events written since are dropped by
                     * it (checkpoint.h). Past the location the event being
                     * handled is the last entry. */
                    const int located = cJSON_GetArraySize(b.events) > nev0;
                    if (located) {
                        cJSON *last = cJSON_GetArrayItem(b.events, cJSON_GetArraySize(b.events) - 1);
                        cJSON_AddBoolToObject(last, "interrupted", 1);
                    }
                    rc = TP_OK;
                    stop_on_signal(r, &why_stop,
                                   located ? "interrupted by a signal during an event's branch switching: tubepath "
                                             "run --resume DIR repeats that event from the checkpoint before it"
                                           : "interrupted by a signal during an event's location: tubepath run "
                                             "--resume DIR repeats that event from the checkpoint before it");
                    break;
                }
                if (rc) break;
                if (switched) {
                    branch++;
                    snprintf(label, sizeof label, "b%d", branch);
                    lam0 = sw.lam_s;
                    x_start = xs;
                }
            }
            if (o.isect) {
                cJSON *e = cJSON_CreateObject();
                cJSON_AddNumberToObject(e, "id", ++b.nevent);
                cJSON_AddStringToObject(e, "kind", "self-intersection");
                cJSON_AddStringToObject(e, "classification", "self-intersection");
                cJSON_AddNumberToObject(e, "theta_deg", pt.lam / DEG);
                cJSON_AddNumberToObject(e, "K_hat_lids", o.K_lids);
                cJSON_AddNumberToObject(e, "pairs", (double)o.isect);
                cJSON_AddNumberToObject(e, "z_over_L", o.isect_z0);
                cJSON_AddItemToArray(b.events, e);
                if ((rc = bend_write_events(&b)) != TP_OK) break;
                why_stop = "the surface intersects itself: the model is not physical beyond it";
            } else if (o.folded) why_stop = "the innermost line folded (kink): the model is not physical beyond it";
            else if (why == TP_MAXITER) why_stop = "theta reached protocol.theta_max_deg";
            else if (o.K_lids > cs->kappa_max) why_stop = "K_hat reached protocol.kappa_max";
            if (!switched && !why_stop) {
                /* A checkpoint after every row (a switch checkpoints from the
                 * new branch's first step on). */
                if ((rc = checkpoint(&b, c, branch, label, &h, rows0)) != TP_OK) break;
                if (tp_stop_signal) {
                    why_stop = "interrupted by a signal after a checkpoint: continue with tubepath run --resume DIR";
                    r->interrupted = tp_stop_signal;
                }
            }
        }
        if (!switched) memcpy(r->x, tp_cont_x(c), sizeof(double) * 3 * r->mesh->nv);
        tp_cont_free(&c);
    }
    if (!rc && !why_stop) why_stop = "unknown";
    if (tp_log_level == 1 && isatty(STDERR_FILENO)) fputc('\n', stderr);
    if (why_stop) {
        cJSON_AddStringToObject(r->summary, "stop", why_stop);
        tp_log(1, "tubepath: branch stopped: %s\n", why_stop);
    }
    cJSON_AddNumberToObject(res, "events", b.nevent);
    cJSON_AddNumberToObject(res, "steps", b.step);
    if (!rc && cs->write_states) rc = tp_run_write_state(r, "state_final.vtu", r->x);
    if (!rc && cs->write_hessian) {
        char p[1200];
        if (!(rc = tp_run_path(r, "hessian_final.mtx", p, sizeof p))) {
            tp_factor_info fi;
            rc = b.ops.factor(b.ops.ctx, r->x, par->theta, 0, &fi);
            if (!rc) rc = tp_hess_write_mm(r->H, p);
        }
    }
    free(xs);
out:
    free(ck_tx);
    free(ck_warm);
    cJSON_Delete(saved);
    if (b.csv) { int crc = tp_csv_close(&b.csv); if (!rc) rc = crc; }
    if (b.events) { if (!rc) rc = bend_write_events(&b); cJSON_Delete(b.events); }
    tp_geom_profile_free(&b.prof);
    tp_wrinkle_ws_free(&b.ws);
    tp_isect_free(&b.isect);
    free(b.Nzz);
    free(b.kth);
    free(b.kref);
    free(b.axt);
    free(b.mirror);
    return rc;
}
