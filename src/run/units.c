/* units.c - the parameter mapping of units.h. */
#include "run/units.h"

#include <cjson/cJSON.h>
#include <math.h>

#define ATM_PA 101325.0

void tp_units_from_case(const tp_case *c, double edge_mean, tp_units *u)
{
    u->nu = 1.0 / 3.0;
    const double s = sqrt(12.0 * (1.0 - u->nu * u->nu));
    u->R0_m = c->R0_um * 1e-6;
    u->E_Pa = c->E_MPa * 1e6;
    if (c->alpha > 0) {
        u->alpha = c->alpha;
        u->t_m = c->alpha * s * u->R0_m; /* the thickness this alpha implies */
    } else {
        u->t_m = c->t_nm * 1e-9;
        u->alpha = (u->t_m / u->R0_m) / s;
    }
    u->Y_Npm = u->E_Pa * u->t_m;
    u->B_J = u->Y_Npm * u->R0_m * u->R0_m * u->alpha * u->alpha;
    u->fvk = 1.0 / (u->alpha * u->alpha);
    if (!c->pressure_on) u->p_hat0 = 0;
    else if (c->p_hat > 0) u->p_hat0 = c->p_hat;
    else u->p_hat0 = c->p_atm * ATM_PA * u->R0_m / u->Y_Npm;
    u->p_Pa = u->p_hat0 * u->Y_Npm / u->R0_m;
    u->p_atm = u->p_Pa / ATM_PA;
    u->ks = sqrt(3.0) / 2.0;
    u->kb = 2.0 / sqrt(3.0) * u->alpha * u->alpha;
    u->edge = edge_mean;
    u->ktau = c->K_tau * u->ks * edge_mean * edge_mean;
    u->kcm = c->K_cm * u->ks;
    u->lambda = 2.0 * M_PI * sqrt(u->alpha);
    u->edges_per_lambda = u->lambda / edge_mean;
    u->force_N = u->Y_Npm * u->R0_m;
    u->energy_J = u->Y_Npm * u->R0_m * u->R0_m;
}

void tp_units_to_json(const tp_units *u, void *obj)
{
    cJSON *o = obj, *ph = cJSON_AddObjectToObject(o, "physical"), *in = cJSON_AddObjectToObject(o, "internal");
    cJSON_AddNumberToObject(ph, "R0_m", u->R0_m);
    cJSON_AddNumberToObject(ph, "t_m", u->t_m);
    cJSON_AddNumberToObject(ph, "E_Pa", u->E_Pa);
    cJSON_AddNumberToObject(ph, "Y_N_per_m", u->Y_Npm);
    cJSON_AddNumberToObject(ph, "B_J", u->B_J);
    cJSON_AddNumberToObject(ph, "p_Pa", u->p_Pa);
    cJSON_AddNumberToObject(ph, "p_atm", u->p_atm);
    cJSON_AddNumberToObject(ph, "edge_m", u->edge * u->R0_m);
    cJSON_AddNumberToObject(ph, "lambda_m", u->lambda * u->R0_m);
    cJSON_AddNumberToObject(ph, "force_unit_N", u->force_N);
    cJSON_AddNumberToObject(ph, "energy_unit_J", u->energy_J);
    cJSON_AddNumberToObject(in, "R0", 1.0);
    cJSON_AddNumberToObject(in, "Y", 1.0);
    cJSON_AddNumberToObject(in, "nu", u->nu);
    cJSON_AddNumberToObject(in, "alpha", u->alpha);
    cJSON_AddNumberToObject(in, "foppl_von_karman", u->fvk);
    cJSON_AddNumberToObject(in, "p_hat0", u->p_hat0);
    cJSON_AddNumberToObject(in, "p", u->p_hat0);
    cJSON_AddNumberToObject(in, "ks", u->ks);
    cJSON_AddNumberToObject(in, "kb", u->kb);
    cJSON_AddNumberToObject(in, "B", u->alpha * u->alpha);
    cJSON_AddNumberToObject(in, "ktau", u->ktau);
    cJSON_AddNumberToObject(in, "kcm", u->kcm);
    cJSON_AddNumberToObject(in, "edge", u->edge);
    cJSON_AddNumberToObject(in, "lambda_SW", u->lambda);
    cJSON_AddNumberToObject(in, "edges_per_lambda", u->edges_per_lambda);
}
