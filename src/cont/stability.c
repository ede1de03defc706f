/* stability.c - the number of negative eigenvalues of H at a state, counted
 * one way everywhere a stability decision is made (cont.h).
 *
 * The problem factors H + s I (a floor shift s, run.h), whose inertia counts
 * the eigenvalues below -s: it misses those in (-s, 0). On a wrinkled branch
 * the soft phase mode's eigenvalue is comparable with s (1e-9 - 8e-8 against
 * s = 8.7e-9 at p_hat 0.026) and crosses zero at the multi-wavelength onset,
 * so a crossing can sit in that band. There the inertia calls a state stable
 * and the shifted Newton diverges along the mode (it scales the mode's
 * component by s / (eig + s) > 1): 113k's crawl on its second branch met
 * three accepted points with eig1 -2.2e-9 .. -2.8e-10 counted stable
 * (docs/DECISIONS.md). Where the problem has eigenvalues, the count is the
 * larger of the inertia and the number of the k smallest eigenvalues below
 * zero. The points of a branch, the switch's acceptance of a candidate, the
 * relaxation's test for a saddle and the switch's reference all use it, so
 * that a state one of them calls stable none of them calls unstable.
 */
#include "cont/cont.h"

int tp_cont_count_negative(const tp_cont_ops *ops, const double *x, double lam, int k, double *evals,
                           double *evecs, int *nevals, int *neg)
{
    *nevals = 0;
    *neg = -1;
    if (k > 0 && ops->eigs) {
        int got = ops->eigs(ops->ctx, x, lam, k, NULL, evals, evecs);
        if (got < 0) return -got;
        *nevals = got;
        if (got < k) tp_count("cont.eigs_unconverged", 1);
    }
    /* The eigen-solver runs first: it factors H - sigma I (sigma below the
     * spectrum, lowered where needed), and its factorization must not be
     * the one left in place, because the tangent uses it: near a fold or a
     * soft mode, where the smallest eigenvalue is comparable to sigma,
     * (H - sigma I)^-1 g_l is a different vector from H^-1 g_l (at p_hat
     * 0.026 the tangent so computed turned 0.5 rad between points 1e-5
     * apart). The factorization made last, of H with the floor shift, gives
     * the inertia and serves the tangent and the next chord corrector.
     * Where the eigen-solve's own factorization is that one (ops.factored:
     * its shift is the floor, and it is definite), it stands for it, one
     * factorization saved. */
    tp_factor_info fi;
    if (!(*nevals > 0 && ops->factored && ops->factored(ops->ctx, &fi))) {
        int rc = ops->factor(ops->ctx, x, lam, 1, &fi);
        if (rc) return rc;
    }
    int ne = 0;
    while (ne < *nevals && evals[ne] < 0) ne++;
    *neg = fi.neg;
    if (fi.neg >= 0 && ne > fi.neg) {
        *neg = ne;
        tp_count("cont.neg_from_eigs", 1);
    }
    return TP_OK;
}
