/* units.h - from the scene's parameters to the model's internal units and
 * back (NOTES.md sections 1-2).
 *
 * Internal units: R0 = 1 (lengths), Y = E t = 1 (2D modulus), so energies
 * are in Y R0^2, forces in Y R0, pressures in Y / R0. The Seung-Nelson
 * mapping of the triangular lattice (nu = 1/3):
 *   ks = (sqrt(3)/2) Y,  B = E t^3 / (12 (1 - nu^2)),  kb = (2/sqrt(3)) B,
 * and with alpha = (t/R0) / sqrt(12 (1 - nu^2)), B = alpha^2 Y R0^2.
 *   ktau = K_tau ks l0^2 (l0 the mean rest edge), kcm = K_cm ks.
 *   p_hat0 = p R0 / (E t) is the target pressure in internal units; the
 *   paper's p_hat = p R / (E t) uses the pressurized radius R, reported by
 *   the run beside it.
 */
#ifndef TP_UNITS_H
#define TP_UNITS_H

#include "io/case.h"

typedef struct tp_units {
    double nu;                 /* lattice Poisson ratio, 1/3 */
    double alpha;              /* dimensionless thickness */
    double fvk;                /* Foppl-von Karman number Y R0^2 / B = 1/alpha^2 */
    double R0_m, t_m, E_Pa, Y_Npm, B_J;
    double p_hat0;             /* target p R0 / (E t) */
    double p_Pa, p_atm;        /* target pressure, physical */
    double ks, kb, ktau, kcm;  /* internal units */
    double edge;               /* mean rest edge / R0 */
    double lambda;             /* Seide-Weingarten wavelength 2 pi sqrt(alpha) / R0 */
    double edges_per_lambda;
    double force_N, energy_J;  /* internal force / energy units in SI */
} tp_units;

/* Fills u from the case and the mesh's mean edge. Never fails for a
 * validated case. */
void tp_units_from_case(const tp_case *c, double edge_mean, tp_units *u);
/* Adds "physical" and "internal" objects to a cJSON object. */
void tp_units_to_json(const tp_units *u, void *cjson_object);

#endif
