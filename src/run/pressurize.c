/* pressurize.c - the pressure ramp scene.
 *
 * Ramps p from 0 to its target in `pressure.steps` equal steps and solves
 * each with the scene's solver (natural-parameter continuation in p: the
 * straight tube is stable all the way), starting from a predicted state:
 * the linear closed-end response for the first step, extrapolation from the
 * ramp's states after it (ramp_predict). The hands are on at theta = 0 during
 * the ramp when hands.protocol = during_ramp (this keeps the lids flat and
 * gives the same body state, NOTES.md section 6), off otherwise.
 *
 * tp_ramp_pressure is also the first phase of the bending scene. It writes
 * pressure.csv (one row per pressure, flushed per row) and, in summary.json, the final strains and the
 * effective lattice moduli E_eff, nu_eff from the ramp (NOTES.md; the
 * paper's eqs. E_eff, nu_eff): the strains are fitted by least squares with
 * a polynomial through the origin, eps(p) = sum_{k=1..d} c_k p^k,
 * d = min(5, steps), and the slopes d eps/dp taken at p -> 0 (the linear
 * lattice: Y_eff -> Y, nu_eff -> 1/3 as the mesh is refined) and at the
 * target pressure. The pressurize scene adds the final state,
 * state_final.vtu.
 */
#include <cjson/cJSON.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/geometry.h"
#include "analysis/theory.h"
#include "io/output.h"
#include "run/run.h"
#include "run/tube_ops.h"

/* Least-squares fit through the origin; returns the slope at p = 0 (c_1) and
 * at pe. Returns nonzero if LAPACK fails. */
static int poly_slopes(const double *p, const double *e, int n, int d, double pe, double *s0, double *se)
{
    double *A = calloc((size_t)n * d, sizeof(double)), *b = malloc(sizeof(double) * n);
    if (!A || !b) { free(A); free(b); return -1; }
    double ps = pe > 0 ? pe : 1; /* scale columns for conditioning */
    for (int i = 0; i < n; i++) {
        double t = p[i] / ps, tk = t;
        for (int k = 0; k < d; k++, tk *= t) A[i * d + k] = tk;
        b[i] = e[i];
    }
    int info = LAPACKE_dgels(LAPACK_ROW_MAJOR, 'N', n, d, 1, A, d, b, 1);
    if (info == 0) {
        *s0 = b[0] / ps;
        double s = 0;
        for (int k = 0; k < d; k++) s += (k + 1) * b[k] * pow(pe / ps, k);
        *se = s / ps;
    }
    free(A);
    free(b);
    return info;
}

typedef struct ramp_t {
    tp_run *r;
    tp_csv *csv;
    double *pp, *et, *ez; /* pressures and strains of the rows, for the moduli fit */
    int n;
    tp_geom_central_out *gc;
    double *xs; /* the natural ramp's last three states: step s in slot s % 3 (step 0: x0) */
} ramp_t;

/* The natural ramp's predictor for step s at pressure p (equal steps): the
 * state Newton starts from. Starting from the previous state, the tube is
 * under-stretched for the higher pressure: the pressure's negative stiffness
 * outweighs the membrane tension along the soft inextensional modes, H is
 * indefinite at the first iteration and shifted Newton took 6-7 iterations
 * per step (10 minutes of factorizations for the ramp at 113k vertices).
 *  - Step 1: the linear closed-end response, eps_thth = 5/6 p_hat and
 *    eps_zz = 1/6 p_hat (NOTES.md), as a scaling about the fixed vertex
 *    (radially about the axis, which is along z, and axially, plus a rigid
 *    translation: every energy term is translation-invariant, and the
 *    solvers keep the fixed vertex where the predictor puts it, so the
 *    equilibrium reached is the one the unpredicted ramp reaches).
 *  - Step 2: linear extrapolation through steps 0 and 1; from step 3 on,
 *    quadratic through the last three (the strains are smooth in p: the
 *    ramp's rows fit a polynomial, tp_ramp_pressure). */
static void ramp_predict(ramp_t *rp, int s, double p)
{
    tp_run *r = rp->r;
    const int n = 3 * r->mesh->nv;
    double *x = r->x;
    const double *a = rp->xs + (size_t)((s + 2) % 3) * n; /* step s - 1 */
    const double *b = rp->xs + (size_t)((s + 1) % 3) * n; /* step s - 2 */
    const double *c = rp->xs + (size_t)(s % 3) * n;       /* step s - 3 */
    if (s == 1) {
        const int f = tp_run_fixed_vertex(r);
        const double sc[3] = { 1 + 5.0 / 6 * p, 1 + 5.0 / 6 * p, 1 + p / 6 };
        double xf[3] = { a[3 * f], a[3 * f + 1], a[3 * f + 2] };
        for (int i = 0; i < n; i++) x[i] = xf[i % 3] + sc[i % 3] * (a[i] - xf[i % 3]);
    } else if (s == 2) {
        for (int i = 0; i < n; i++) x[i] = 2 * a[i] - b[i];
    } else {
        for (int i = 0; i < n; i++) x[i] = 3 * a[i] - 3 * b[i] + c[i];
    }
    tp_count("pressurize.predicted", 1);
}

/* One row of pressure.csv for the current state r->x at the model's p. */
static int ramp_row(ramp_t *rp, int iters, double frms, double xrms)
{
    tp_run *r = rp->r;
    const double p = tp_model_params_of(r->model)->p;
    double term[TP_NTERMS];
    double E = tp_model_energy(r->model, r->x, term);
    int rc = tp_geom_central(r->mesh, r->x, 0.5, rp->gc);
    if (rc) return rc;
    const tp_geom_central_out *gc = rp->gc;
    rp->pp[rp->n] = p;
    rp->et[rp->n] = gc->eps_thth;
    rp->ez[rp->n] = gc->eps_zz;
    rp->n++;
    double row[] = { rp->n, p, p, p * gc->R, gc->R, gc->L, gc->eps_thth, gc->eps_zz,
                     term[TP_TERM_STRETCH], term[TP_TERM_BEND], term[TP_TERM_PRESSURE],
                     term[TP_TERM_HANDS], term[TP_TERM_CM], E, iters, frms,
                     frms * r->u.force_N, xrms, tp_wtime() - r->t_start };
    tp_log(1, "  p_hat %.5f  R %.6f  eps_thth %.6f  eps_zz %.6f  iterations %d  frms %.2e\n",
           p * gc->R, gc->R, gc->eps_thth, gc->eps_zz, iters, frms);
    tp_count("pressurize.steps", 1);
    return tp_csv_row(rp->csv, row);
}

/* The ramp by the continuation code in lambda = p (tube_ops.h), as the
 * bending scene follows theta: ds0 about p_target / steps, stopping at the
 * first point past the target, which is then corrected by Newton at
 * exactly p_target. */
static int ramp_arclength(ramp_t *rp)
{
    tp_run *r = rp->r;
    const tp_case *c = &r->cs;
    const double pt = r->u.p_hat0;
    tube_ctx tc = { r, TP_PARAM_P };
    tp_cont_ops ops = tp_tube_ops(&tc);
    ops.eigs = NULL; /* the straight tube's stability is not at stake here */
    const double ds = M_SQRT2 * pt / c->p_steps;
    tp_cont_opts o = { .ds0 = ds, .ds_min = 1e-6 * ds, .ds_max = 4 * ds, .lam_min = -pt, .lam_max = pt,
                       .corr_maxit = 15, .corr_target = 6, .ftol = c->ftol, .xtol = c->xtol, .max_angle = 0.3,
                       .event_tol = c->event_tol, .nev = 0, .direction = 1 };
    tp_model_params_of(r->model)->p = 0;
    tp_cont *cn = tp_cont_create(&ops, &o, r->x, 0.0);
    if (!cn) return TP_ERR_NOMEM;
    int rc = TP_OK;
    for (int k = 0; k < c->max_steps && !rc; k++) {
        tp_cont_point pt_;
        int ev;
        tp_reason why;
        if ((rc = tp_cont_step(cn, &pt_, &ev, &why)) != TP_OK) break;
        if (why == TP_STEP_TOO_SMALL) { rc = TP_ERR_NUMERIC; break; } /* message set by the step */
        if (why == TP_MAXITER) break; /* past the target: correct at it below */
        memcpy(r->x, tp_cont_x(cn), sizeof(double) * 3 * r->mesh->nv);
        tp_model_params_of(r->model)->p = pt_.lam;
        if ((rc = ramp_row(rp, pt_.iters, pt_.res, 0)) != TP_OK) break;
    }
    tp_cont_free(&cn);
    if (rc) return rc;
    tp_model_params_of(r->model)->p = pt;
    tp_solve_stats st;
    if ((rc = tp_run_solve(r, &st)) != TP_OK) return rc;
    if (st.reason != TP_CONVERGED) {
        tp_error_set(TP_ERR_NUMERIC, "pressure ramp (arclength): newton at the target p_hat0 %.5g stopped: %s", pt,
                     tp_reason_name(st.reason));
        return TP_ERR_NUMERIC;
    }
    return ramp_row(rp, st.iter, st.frms, st.xrms);
}

int tp_ramp_pressure(tp_run *r)
{
    tp_phase_enter("pressure ramp");
    const tp_case *c = &r->cs;
    tp_model_params *par = tp_model_params_of(r->model);
    if (c->hands_on && c->hands_protocol == TP_HANDS_DURING_RAMP) par->terms |= TP_TERM_BIT(TP_TERM_HANDS);
    const int ns = c->p_steps;
    static const char *cols[] = {
        "step", "p", "p_hat0", "p_hat", "R", "L", "eps_thth", "eps_zz", "E_stretch", "E_bend", "E_pV",
        "E_hands", "E_cm", "E_total", "iterations", "frms", "frms_N", "step_rms", "wall_s" };
    const int ncol = (int)(sizeof cols / sizeof cols[0]);
    char path[1200];
    int rc = tp_run_path(r, "pressure.csv", path, sizeof path);
    if (rc) return rc;
    tp_csv *csv = tp_csv_open(path, ncol, cols, 0);
    if (!csv) return tp_error_code() ? tp_error_code() : TP_ERR_IO;
    const int cap = ns + c->max_steps + 2; /* rows of either ramp */
    double *pp = malloc(sizeof(double) * cap), *et = malloc(sizeof(double) * cap);
    double *ez = malloc(sizeof(double) * cap);
    if (!pp || !et || !ez) { free(pp); free(et); free(ez); tp_csv_close(&csv); return TP_ERR_NOMEM; }
    tp_geom_central_out gc = { 0 };
    ramp_t rp = { r, csv, pp, et, ez, 0, &gc, NULL };
    if (c->p_method == TP_PMETHOD_ARCLENGTH && c->pressure_on && c->solver == TP_SOLVER_NEWTON) {
        rc = ramp_arclength(&rp);
    } else {
        const size_t nx = (size_t)3 * r->mesh->nv;
        if (!(rp.xs = tp_malloc(sizeof(double) * 3 * nx))) rc = TP_ERR_NOMEM;
        else memcpy(rp.xs, r->x, sizeof(double) * nx);
        for (int s = 1; s <= ns && !rc; s++) {
            par->p = c->pressure_on ? r->u.p_hat0 * s / ns : 0;
            if (c->pressure_on) ramp_predict(&rp, s, par->p);
            tp_solve_stats st;
            rc = tp_run_solve(r, &st);
            if (!rc && st.reason != TP_CONVERGED) {
                tp_error_set(TP_ERR_NUMERIC, "pressure step %d/%d (p_hat0 %.5g): %s solver stopped: %s after %d "
                             "iterations, rms force %.3e (ftol %.3e)", s, ns, par->p,
                             c->solver == TP_SOLVER_CG ? "cg" : "newton", tp_reason_name(st.reason), st.iter,
                             st.frms, c->ftol);
                rc = TP_ERR_NUMERIC;
            }
            if (!rc) rc = ramp_row(&rp, st.iter, st.frms, st.xrms);
            if (!rc) memcpy(rp.xs + (size_t)(s % 3) * 3 * r->mesh->nv, r->x, sizeof(double) * 3 * r->mesh->nv);
        }
    }
    free(rp.xs);
    const int npts = rp.n;
    int crc = tp_csv_close(&csv);
    if (!rc) rc = crc;
    r->R_p = gc.R;
    r->L_p = gc.L;
    if (!rc) {
        cJSON *res = cJSON_AddObjectToObject(r->summary, "pressure_ramp");
        cJSON_AddNumberToObject(res, "p_hat0", par->p);
        cJSON_AddNumberToObject(res, "p_hat", par->p * gc.R);
        cJSON_AddNumberToObject(res, "R", gc.R);
        cJSON_AddNumberToObject(res, "L", gc.L);
        cJSON_AddNumberToObject(res, "eps_thth", gc.eps_thth);
        cJSON_AddNumberToObject(res, "eps_zz", gc.eps_zz);
        cJSON_AddNumberToObject(res, "eps_thth_linear_theory", par->p * gc.R * (1 - 1.0 / 6));
        cJSON_AddNumberToObject(res, "eps_zz_linear_theory", par->p * gc.R * (0.5 - 1.0 / 3));
        int d = npts < 5 ? npts : 5;
        double s0t, set, s0z, sez;
        if (c->pressure_on && npts >= 1 && !poly_slopes(pp, et, npts, d, par->p, &s0t, &set)
            && !poly_slopes(pp, ez, npts, d, par->p, &s0z, &sez)) {
            double Y0 = 0, nu0 = 0, Ye = 0, nue = 0;
            if (tp_theory_effective_moduli(s0t, s0z, &Y0, &nu0) || tp_theory_effective_moduli(set, sez, &Ye, &nue)) {
                tp_run_warn(r, "effective moduli: %s", tp_error_msg());
                tp_error_clear();
            } else {
            cJSON *ef = cJSON_AddObjectToObject(res, "effective_moduli");
            cJSON_AddNumberToObject(ef, "fit_degree", d);
            cJSON_AddNumberToObject(ef, "Y_eff_over_Y_at_p0", Y0);
            cJSON_AddNumberToObject(ef, "nu_eff_at_p0", nu0);
            cJSON_AddNumberToObject(ef, "Y_eff_over_Y_at_target", Ye);
            cJSON_AddNumberToObject(ef, "nu_eff_at_target", nue);
            cJSON_AddNumberToObject(ef, "E_eff_MPa_at_target", Ye * c->E_MPa);
            tp_log(1, "tubepath: effective lattice moduli from the ramp: Y_eff/Y %.4f nu_eff %.4f at p -> 0; "
                   "%.4f, %.4f at the target\n", Y0, nu0, Ye, nue);
            }
        }
    }
    free(pp); free(et); free(ez);
    return rc;
}

int tp_scene_pressurize(tp_run *r)
{
    int rc = tp_ramp_pressure(r);
    if (!rc && r->cs.write_states) rc = tp_run_write_state(r, "state_final.vtu", r->x);
    return rc;
}
