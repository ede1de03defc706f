/* soft.c - the continuation's solves with the floor shift undone along the
 * soft mode.
 *
 * The problem factors F = H + s I (ops.shift = s, the tube's floor shift,
 * run.h). Along an eigenvector phi of H with eigenvalue mu the shifted
 * Newton step is mu / (mu + s) of the exact one, so where mu is comparable
 * with s (the wrinkled branch's phase mode: mu ~ 1e-9 against s = 8.7e-9
 * at 113k vertices) the corrector contracts that component only by
 * s / (mu + s) ~ 0.9 an iteration, the force test (mu times the error) is
 * met with it unconverged, and the accepted states scatter along the mode
 * between nearby families (docs/DECISIONS.md, "What 113k's wrinkled
 * branch does below the floor shift"); the tangent's component along phi
 * is short by the same factor.
 *
 * The solves here are with M = F - s phi phi^T, the factorization with the
 * shift taken back along phi (unit, the lowest eigenvector of the last
 * point's eigen-solve), by Sherman-Morrison:
 *     M^-1 y = v + z s (phi.v) / (1 - s q),  v = F^-1 y, z = F^-1 phi,
 *     q = phi.z,
 * one extra solve per factorization (z). Where phi is H's eigenvector,
 * 1 - s q = q mu and M^-1 is H^-1 along phi; elsewhere M is still the
 * factored H with a shift off one direction, and the corrector, whose
 * residual is always the exact one, converges to the same point. The
 * curvature along phi is read from the factorization itself,
 * mu_F = 1 / q - s (the matrix factored, not the point's eigenvalue: at an
 * iterate a step away it can differ by its size).
 *
 * Used only where it matters and is safe:
 *  - the point's lowest eigenvalue within TP_SOFT_RANGE s of zero (above
 *    it the shift changes the step along phi by under 1/11);
 *  - mu_F at least TP_SOFT_FLOOR s in magnitude: the correction multiplies
 *    the step along phi by (mu_F + s) / mu_F, at most 1 + 1/TP_SOFT_FLOOR;
 *    nearer zero (a bifurcation's critical mode at its crossing) the
 *    shifted solve is left as it is;
 *  - q > 0 (F definite along phi).
 * Counted "cont.soft_factor" (factorizations whose solves were corrected)
 * and "cont.soft_solve" (solves corrected).
 */
#include "cont/cont_internal.h"

#include <math.h>
#include <string.h>

#define TP_SOFT_RANGE 10.0
#define TP_SOFT_FLOOR 1e-2

void tpc_soft_set(tp_cont *c, const double *phi, double mu)
{
    c->soft_ready = 0;
    c->soft_on = 0;
    const double s = c->ops.shift;
    if (!phi || !(s > 0) || !(fabs(mu) < TP_SOFT_RANGE * s)) return;
    const double nrm = sqrt(tpc_dot(phi, phi, c->n));
    if (!(nrm > 0) || !isfinite(nrm)) return;
    for (int i = 0; i < c->n; i++) c->soft[i] = phi[i] / nrm;
    c->soft_on = 1;
}

void tpc_soft_forget(tp_cont *c) { c->soft_ready = 0; }

/* z = F^-1 phi and the decision for the factorization in place. */
static int soft_prepare(tp_cont *c)
{
    c->soft_ready = 1;
    c->soft_use = 0;
    int rc = c->ops.solve(c->ops.ctx, c->soft, c->soft_z);
    if (rc) return rc;
    const double s = c->ops.shift, q = tpc_dot(c->soft, c->soft_z, c->n);
    if (!(q > 0) || !isfinite(q)) return TP_OK;
    const double mu = 1.0 / q - s;
    if (!(fabs(mu) >= TP_SOFT_FLOOR * s)) return TP_OK;
    c->soft_use = 1;
    c->soft_gain = s / (q * mu); /* s / (1 - s q) */
    tp_count("cont.soft_factor", 1);
    tp_log(2, "  soft mode: curvature %.3e along it in the factorization (shift %.3e)\n", mu, s);
    return TP_OK;
}

int tpc_solve(tp_cont *c, const double *y, double *v)
{
    int rc = c->ops.solve(c->ops.ctx, y, v);
    if (rc || !c->soft_on) return rc;
    if (!c->soft_ready && (rc = soft_prepare(c)) != TP_OK) return rc;
    if (!c->soft_use) return TP_OK;
    const double f = c->soft_gain * tpc_dot(c->soft, v, c->n);
    if (!isfinite(f)) {
        tp_error_set(TP_ERR_NUMERIC, "continuation: non-finite soft-mode correction (gain %.3g)", c->soft_gain);
        return TP_ERR_NUMERIC;
    }
    for (int i = 0; i < c->n; i++) v[i] += f * c->soft_z[i];
    tp_count("cont.soft_solve", 1);
    return TP_OK;
}
