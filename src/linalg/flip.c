/* flip.c - a definite matrix near an indefinite H that keeps its soft
 * curvatures: the negative eigenvalues of K = H + shift I reflected,
 *     P = K + sum_i c_i v_i v_i^T,  c_i = |shift| - 2 mu_i,
 * over the eigenpairs (mu_i, v_i) of K with mu_i < 0 among its k smallest
 * (eigs.c, which lowers sigma below the spectrum, so the most negative come
 * first). On an exact eigenbasis P has the eigenvalue |mu_i| + |shift|
 * along v_i (the reflection, kept |shift| from zero: a mode just below zero
 * would otherwise be a near-null direction of P) and K's elsewhere. The
 * shift ladder (solve.h) instead adds mu > -mu_1 to every eigenvalue:
 * through a snap at 113k vertices that was 1e3 - 1e5 times the soft modes'
 * curvature, and a step along them that much too short (DECISIONS:
 * "L-BFGS's factor may flip the negative curvature instead of shifting
 * it").
 *
 * The terms are H's low-rank terms (SMW, linalg.h), not gauge-marked, so
 * the sparse part, its pattern and analysis stand; the factorization is
 * TP_FACTOR_LLT's (lifted LL^T, MUMPS where the lifts do not do), whose
 * exact inertia says whether P is definite. It is not where K has more than
 * k negative eigenvalues, or the vectors are too rough to outweigh mu_i;
 * then the terms stay and the caller shifts on top (the negative curvature
 * left is the shallower part). Counters "flip.calls", "flip.modes" (terms
 * added), "flip.short" (P not definite).
 */
#include "linalg/linalg.h"

#include <math.h>

int tp_hess_flip(tp_hess *H, double shift, int k, double tol, const double *warm, double *ev, double *V,
                 int *nflip, tp_factor_info *fi)
{
    const int n3 = tp_hess_n(H) + 3;
    *nflip = 0;
    fi->posdef = 0;
    fi->neg = -1;
    tp_eig_opts eo = { .k = k, .sigma = -shift, .tol = tol, .maxiter = 3000, .ncv = 0 };
    int got = tp_eigs_smallest(H, &eo, NULL, 0, warm, ev, V);
    if (got < 0) return got;
    tp_count("flip.calls", 1);
    for (int i = 0; i < got && ev[i] + shift < 0; i++) {
        int rc = tp_hess_add_lowrank(H, V + (size_t)n3 * i, fabs(shift) - 2 * (ev[i] + shift), 0);
        if (rc) return -rc;
        ++*nflip;
    }
    tp_count("flip.modes", *nflip);
    int rc = tp_hess_factor(H, shift, TP_FACTOR_LLT, fi);
    if (rc) return -rc;
    if (!fi->posdef) tp_count("flip.short", 1);
    return got;
}
