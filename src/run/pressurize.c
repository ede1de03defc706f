/* pressurize.c - the pressure ramp scene.
 *
 * Ramps p from 0 to its target in `pressure.steps` equal steps and solves
 * each with the scene's solver, starting from the previous state (natural-
 * parameter continuation in p: the straight tube is stable all the way, so
 * the predictor is the previous state). The hands are on at theta = 0 during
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

int tp_ramp_pressure(tp_run *r)
{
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
    double *pp = malloc(sizeof(double) * (ns + 1)), *et = malloc(sizeof(double) * (ns + 1));
    double *ez = malloc(sizeof(double) * (ns + 1));
    if (!pp || !et || !ez) { free(pp); free(et); free(ez); tp_csv_close(&csv); return TP_ERR_NOMEM; }
    tp_geom_central_out gc = { 0 };
    for (int s = 1; s <= ns && !rc; s++) {
        par->p = c->pressure_on ? r->u.p_hat0 * s / ns : 0;
        tp_solve_stats st;
        rc = tp_run_solve(r, &st);
        if (rc) break;
        if (st.reason != TP_CONVERGED) {
            tp_error_set(TP_ERR_NUMERIC, "pressure step %d/%d (p_hat0 %.5g): %s solver stopped: %s after %d "
                         "iterations, rms force %.3e (ftol %.3e)", s, ns, par->p,
                         c->solver == TP_SOLVER_CG ? "cg" : "newton", tp_reason_name(st.reason), st.iter,
                         st.frms, c->ftol);
            rc = TP_ERR_NUMERIC;
            break;
        }
        double term[TP_NTERMS];
        double E = tp_model_energy(r->model, r->x, term);
        if ((rc = tp_geom_central(r->mesh, r->x, 0.5, &gc)) != TP_OK) break;
        pp[s - 1] = par->p;
        et[s - 1] = gc.eps_thth;
        ez[s - 1] = gc.eps_zz;
        double row[] = { s, par->p, par->p, par->p * gc.R, gc.R, gc.L, gc.eps_thth, gc.eps_zz,
                         term[TP_TERM_STRETCH], term[TP_TERM_BEND], term[TP_TERM_PRESSURE],
                         term[TP_TERM_HANDS], term[TP_TERM_CM], E, st.iter, st.frms,
                         st.frms * r->u.force_N, st.xrms, tp_wtime() - r->t_start };
        rc = tp_csv_row(csv, row);
        tp_log(1, "  p_hat %.5f  R %.6f  eps_thth %.6f  eps_zz %.6f  iterations %d  frms %.2e\n",
               par->p * gc.R, gc.R, gc.eps_thth, gc.eps_zz, st.iter, st.frms);
        tp_count("pressurize.steps", 1);
    }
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
        int d = ns < 5 ? ns : 5;
        double s0t, set, s0z, sez;
        if (c->pressure_on && ns >= 1 && !poly_slopes(pp, et, ns, d, par->p, &s0t, &set)
            && !poly_slopes(pp, ez, ns, d, par->p, &s0z, &sez)) {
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
