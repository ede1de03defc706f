/* escape.c - the step off an unstable equilibrium along its lowest mode.
 *
 * At x, with v a unit eigenvector of H and lambda < 0 its eigenvalue, the
 * energy along the mode is
 *     E(x + t v) - E(x) = g.v t + lambda t^2 / 2 + c t^3 + b t^4 + ...
 * Two regimes, told apart by the energies at t = +-a for a = amp, amp/2,
 * amp/4, ...:
 *  - descent: one side lies below E(x) (the quadratic, or the odd terms,
 *    rule at that scale). The step is a toward that side, doubled while the
 *    energy keeps falling (at most TP_ESCAPE_DOUBLINGS times);
 *  - quartic: both sides lie above E(x) and their even part e(a) = (E(x +
 *    a v) + E(x - a v)) / 2 - E(x) scales as a^4 (e(2a) / e(a) within 12 -
 *    20 of the pure quartic's 16). Then b = (e(a) - lambda a^2 / 2) / a^4,
 *    and the model's minimum lies at t* = sqrt(-lambda / (4 b)), a well of
 *    depth lambda^2 / (16 b), on the side the odd part lowers. At t* the
 *    curvature along v is lambda + 12 b t*^2 = -2 lambda > 0.
 * The quartic regime is a state at a symmetric pitchfork, its own
 * eigenvalue just below zero: bend_p026's second switch ended at a
 * mirror-symmetric state with lambda_1 = -9.4e-9 and b = 3.7e-2, a well
 * 2.5e-4 (unit-vector norm) wide and 1.5e-16 deep. The fixed step of
 * switch_amp (0.8 there) had raised the energy by 1.4e-2, and the descent
 * after it ended on the same kind of state again, four rounds in a row.
 * Neither regime within TP_ESCAPE_HALVINGS halvings: the step is amp toward
 * the lower side, as before this module.
 */
#include "solve/solve.h"

#include <math.h>

#define TP_ESCAPE_DOUBLINGS 6
#define TP_ESCAPE_HALVINGS 12

double tp_escape_step_1d(double (*energy)(void *ctx, double t), void *ctx, double lambda, double amp,
                         tp_escape *how)
{
    const double E0 = energy(ctx, 0);
    double a = amp, e_prev = NAN, t = amp;
    how->regime = TP_ESCAPE_FIXED;
    how->doublings = 0;
    how->drop = 0;
    for (int h = 0; h <= TP_ESCAPE_HALVINGS; h++, a *= 0.5) {
        const double Ep = energy(ctx, a), Em = energy(ctx, -a);
        const double sgn = Ep <= Em ? 1 : -1;
        double best = fmin(Ep, Em);
        if (h == 0) { t = sgn * a; how->drop = E0 - best; }
        if (best < E0) { /* descent */
            t = sgn * a;
            for (; how->doublings < TP_ESCAPE_DOUBLINGS; how->doublings++) {
                const double E = energy(ctx, 2 * t);
                if (!(E < best)) break;
                best = E;
                t *= 2;
            }
            how->regime = TP_ESCAPE_DESCENT;
            how->drop = E0 - best;
            return t;
        }
        const double e = 0.5 * (Ep + Em) - E0, r = e_prev / e;
        e_prev = e;
        if (h > 0 && r >= 12 && r <= 20 && lambda < 0) { /* quartic */
            const double b = (e - 0.5 * lambda * a * a) / (a * a * a * a);
            if (!(b > 0)) break;
            how->regime = TP_ESCAPE_QUARTIC;
            how->drop = lambda * lambda / (16 * b);
            return sgn * sqrt(-lambda / (4 * b));
        }
    }
    return t;
}

typedef struct {
    tp_model *M;
    const double *x, *v;
    double *xt;
    int n;
} along;

static double energy_along(void *ctx, double t)
{
    along *p = ctx;
    for (int i = 0; i < p->n; i++) p->xt[i] = p->x[i] + t * p->v[i];
    return tp_model_energy(p->M, p->xt, NULL);
}

double tp_escape_step(tp_model *M, const double *x, const double *v, double lambda, double amp, double *xt,
                      tp_escape *how)
{
    along p = { M, x, v, xt, 3 * tp_model_mesh(M)->nv };
    return tp_escape_step_1d(energy_along, &p, lambda, amp, how);
}
