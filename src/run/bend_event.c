/* bend_event.c - an event of the bending scene: located (tp_cont_locate),
 * described in events.json with its critical mode exported, switched from
 * when it is an instability off a stable branch (bend_switch.c), and
 * classified.
 *
 * Classification of an instability (documented in README.md):
 *  - on the fundamental branch, the first one is the wrinkling bifurcation
 *    if the stable state reached past it keeps the torque (drop < 5%), and
 *    a direct collapse (kink) if the torque drops by more;
 *  - on a wrinkled branch, an instability after which the torque drops by
 *    more than 5% is the kink; one after which the dominant wavelength of the
 *    compressed line changes by more than 15%, or a second spectral peak
 *    appears, is the sinusoidal-to-multi-wavelength transition;
 *  - anything else is reported as a secondary bifurcation or a fold.
 * The first instability carries the theory beside the measurement.
 */
#include <math.h>
#include <stdio.h>
#include <unistd.h>

#include "analysis/modes.h"
#include "run/bend_internal.h"

/* The located event's entry: where, what the state measures, the spectrum,
 * and the critical mode (its character, and modes/event_NN.vtu). */
static int describe(bend *b, int kind, int branch, int id, const tp_event *ev, const obs *o, int had_ref, cJSON *e)
{
    tp_run *r = b->r;
    cJSON_AddNumberToObject(e, "id", id);
    cJSON_AddStringToObject(e, "kind", kind == TP_EVENT_FOLD ? "fold" : "bifurcation");
    cJSON_AddStringToObject(e, "branch", branch == 0 ? "fundamental" : "switched");
    cJSON_AddNumberToObject(e, "branch_index", branch);
    cJSON_AddNumberToObject(e, "theta_deg", ev->lam / DEG);
    cJSON_AddNumberToObject(e, "theta_bracket_deg_lo", ev->lam_bracket[0] / DEG);
    cJSON_AddNumberToObject(e, "theta_bracket_deg_hi", ev->lam_bracket[1] / DEG);
    cJSON_AddNumberToObject(e, "location_evaluations", ev->iterations);
    cJSON_AddBoolToObject(e, "located", ev->located);
    if (!ev->located)
        tp_run_warn(r, "event %d: located only to within %.3g deg (analysis.event_tol %.3g relative asks for %.3g deg): "
                       "the location stopped inside the bracket [%.6f, %.6f] deg",
                    id, fabs(ev->lam_bracket[1] - ev->lam_bracket[0]) / DEG, r->cs.event_tol,
                    r->cs.event_tol * fabs(ev->lam) / DEG, ev->lam_bracket[0] / DEG, ev->lam_bracket[1] / DEG);
    cJSON *fb = cJSON_AddArrayToObject(e, "test_function_bracket");
    for (int i = 0; i < 2; i++) cJSON_AddItemToArray(fb, cJSON_CreateNumber(ev->f_bracket[i]));
    if (ev->jump) {
        cJSON_AddBoolToObject(e, "test_function_jump", 1);
        tp_run_warn(r, "event %d: the test function jumps across zero at theta %.6f deg (%.3g and %.3g at the "
                       "bracket's ends, %.3g deg apart) instead of passing it: the corrector meets two families "
                       "of states there, and the event is where the branch changes family, not a crossing on "
                       "one (a soft mode below the floor shift, docs/DECISIONS.md)",
                    id, ev->lam / DEG, ev->f_bracket[0], ev->f_bracket[1],
                    fabs(ev->lam_bracket[1] - ev->lam_bracket[0]) / DEG);
    }
    cJSON_AddNumberToObject(e, "gamma_deg", o->gamma / DEG);
    cJSON_AddNumberToObject(e, "kappa_hat_lids", o->kappa_lids);
    cJSON_AddNumberToObject(e, "K_hat_lids", o->K_lids);
    cJSON_AddNumberToObject(e, "K_hat_medial", o->K_med);
    cJSON_AddNumberToObject(e, "kappa_hat_medial", o->kappa_med);
    cJSON_AddNumberToObject(e, "K_hat_medial_fit", o->K_fit);
    cJSON_AddNumberToObject(e, "M_hat", o->M);
    if (b->curv) {
        cJSON_AddNumberToObject(e, "kappa_thth_inner", o->kthth_inner);
        if (had_ref) cJSON_AddNumberToObject(e, "theta_w_deg", o->theta_w / DEG);
    }
    cJSON_AddNumberToObject(e, "neg_before", ev->neg_before);
    cJSON_AddNumberToObject(e, "neg_after", ev->neg_after);
    cJSON_AddNumberToObject(e, "multiplicity", ev->multiplicity);
    cJSON *ea = cJSON_AddArrayToObject(e, "eigenvalues");
    for (int i = 0; i < ev->nevals; i++) cJSON_AddItemToArray(ea, cJSON_CreateNumber(ev->evals[i]));
    if (!ev->mode) return TP_OK;
    tp_mode_char mc;
    if (tp_mode_character(r->mesh, ev->mode, &mc) == TP_OK) {
        cJSON *m = cJSON_AddObjectToObject(e, "mode");
        cJSON_AddNumberToObject(m, "z_center_over_L", mc.z_center);
        cJSON_AddNumberToObject(m, "z_width_over_L", mc.z_width);
        cJSON_AddNumberToObject(m, "phi_peak_deg", mc.phi_peak_deg);
        cJSON_AddNumberToObject(m, "angular_extent_deg", mc.extent_deg);
        cJSON_AddNumberToObject(m, "axial_wavelength", mc.lambda);
        cJSON_AddNumberToObject(m, "axial_wavenumber", mc.wavenumber);
        cJSON_AddBoolToObject(m, "multi_wavelength", mc.multi);
    } else tp_error_clear();
    int rc = bend_write_mode(b, id, ev->x, ev->mode);
    if (rc) return rc;
    char f[64];
    snprintf(f, sizeof f, "modes/event_%02d.vtu", id);
    cJSON_AddStringToObject(e, "file", f);
    return TP_OK;
}

/* Theory beside the measurement, for the first instability; the onset's
 * values also go to summary.json's results. */
static void add_theory(bend *b, cJSON *e, const tp_event *ev, const obs *o)
{
    cJSON *th = cJSON_AddObjectToObject(e, "theory");
    const double Mt = b->ye * b->on.tft_M_w, Mq = b->ye * b->on.qiu_M_w; /* units of E t R^2 */
    cJSON_AddNumberToObject(th, "tft_K_hat_w", b->on.tft_K_w);
    cJSON_AddNumberToObject(th, "tft_M_hat_w", Mt);
    cJSON_AddNumberToObject(th, "tft_nc_K_hat_w", b->on.tft_nc_K_w);
    cJSON_AddNumberToObject(th, "qiu_kappa_hat_w", b->on.qiu_kappa_w);
    cJSON_AddNumberToObject(th, "qiu_K_hat_w", b->on.qiu_K_w);
    cJSON_AddNumberToObject(th, "qiu_M_hat_w", Mq);
    cJSON_AddNumberToObject(th, "rel_K_medial_vs_qiu", bend_rel(o->K_med, b->on.qiu_K_w));
    cJSON_AddNumberToObject(th, "rel_K_medial_vs_tft", bend_rel(o->K_med, b->on.tft_K_w));
    cJSON_AddNumberToObject(th, "rel_M_vs_tft", bend_rel(o->M, Mt));
    cJSON_AddNumberToObject(th, "rel_M_vs_qiu", bend_rel(o->M, Mq));
    cJSON *res = cJSON_GetObjectItem(b->r->summary, "results");
    cJSON_AddNumberToObject(res, "K_hat_w_medial", o->K_med);
    cJSON_AddNumberToObject(res, "K_hat_w_lids", o->K_lids);
    cJSON_AddNumberToObject(res, "M_hat_w", o->M);
    /* the lid target angle of the onset (not the SI's wrinkle extent
     * theta_w: that is theta_w_deg_at_K and the branch.csv column) */
    cJSON_AddNumberToObject(res, "theta_onset_deg", ev->lam / DEG);
}

static int event_body(bend *b, tp_cont *c, int kind, int branch, bend_history *h, bend_switched *out)
{
    tp_run *r = b->r;
    out->switched = 0;
    tp_event ev;
    if (tp_log_level == 1 && isatty(STDERR_FILENO)) fputc('\n', stderr); /* end the progress line */
    tp_log(1, "tubepath: locating the %s detected at theta %.6f deg\n",
           kind == TP_EVENT_FOLD ? "fold" : "bifurcation", tp_cont_lambda(c) / DEG);
    const double t0 = tp_wtime();
    int rc = tp_cont_locate(c, kind, &ev);
    tp_time_add("events.locate", tp_wtime() - t0);
    if (rc) return rc;
    const int id = ++b->nevent;
    tp_model_params_of(r->model)->theta = ev.lam;
    obs o;
    const int had_ref = b->have_ref;
    if ((rc = bend_observe(b, ev.x, ev.dEdl, &o)) != TP_OK) { tp_event_clear(&ev); return rc; }
    cJSON *e = cJSON_CreateObject();
    cJSON_AddItemToArray(b->events, e);
    if ((rc = describe(b, kind, branch, id, &ev, &o, had_ref, e)) != TP_OK) { tp_event_clear(&ev); return rc; }
    /* Both medial curvatures: on a wrinkled branch the paper's (a mean of
     * the local curvature's norm) rectifies the wrinkles' ripple, and only
     * the turning-rate fit follows the bend (docs/DECISIONS.md). */
    tp_log(1, "tubepath: event %d: %s at theta %.6f deg, K_hat %.5f (medial %.5f, fit %.5f), M_hat %.5f, "
           "%d -> %d negative eigenvalues\n", id, kind == TP_EVENT_FOLD ? "fold" : "bifurcation", ev.lam / DEG,
           o.K_lids, o.K_med, o.K_fit, o.M, ev.neg_before, ev.neg_after);
    const int instability = ev.neg_after > ev.neg_before || kind == TP_EVENT_FOLD;
    /* The first instability's located state is theta_w's reference (kappa_w);
     * the mark lets a resume find it again (modes/event_NN.vtu). */
    if (instability && h->nfirst == 0) {
        cJSON_AddBoolToObject(e, "first_instability", 1);
        if (b->curv && (rc = bend_set_reference(b, ev.x)) != TP_OK) { tp_event_clear(&ev); return rc; }
    }
    const char *cls = kind == TP_EVENT_FOLD ? "fold" : (instability ? "secondary bifurcation" : "restabilisation");
    /* Switch only off a stable branch: past an event on an already unstable
     * one the other negative directions remain, and no stable state is near. */
    if (instability && ev.neg_before > 0) cls = kind == TP_EVENT_FOLD ? "fold (unstable branch)" : "bifurcation (unstable branch)";
    if (instability && ev.neg_before == 0 && r->cs.switch_on && ev.mode &&
        (rc = bend_switch(b, c, kind, &ev, &o, e, id, h, out, &cls)) != TP_OK) {
        tp_event_clear(&ev);
        return rc;
    }
    if (instability) h->nfirst++;
    cJSON_AddStringToObject(e, "classification", cls);
    if (instability && h->nfirst == 1) add_theory(b, e, &ev, &o);
    tp_log(1, "tubepath: event %d classified: %s\n", id, cls);
    tp_event_clear(&ev);
    return bend_write_events(b);
}

int bend_handle_event(bend *b, tp_cont *c, int kind, int branch, bend_history *h, bend_switched *out)
{
    const char *prev = tp_phase_enter("event location");
    int rc = event_body(b, c, kind, branch, h, out);
    tp_phase_enter(prev);
    return rc;
}
