/* factor.c - the numeric factorization of H + shift I = A + U C U^T on the
 * free coordinates and its inertia: A's values gathered from the blocks,
 * CHOLMOD (analysed once per kind of factor, factorized many times), the
 * lifted LL^T, and the count of negative eigenvalues by Haynsworth's
 * additivity. The low-rank side of the count (the capacitance S and its
 * inertia) and the solves are smw.c's; the pattern is hess.c's.
 *
 * Values. fill_values gathers A = sparse part + shift I through src and
 * rejects non-finite entries (CHOLMOD would report them as a silent "not
 * positive definite" in LL^T mode); it also records ||A||_1, which scales
 * the lifts here and the deflation and refinement in smw.c.
 *
 * Factorization of A = sparse + shift I. TP_FACTOR_LLT_ONLY: one
 * supernodal LL^T of A plus the roll lift (below) with quick return; it
 * tells whether A + K > 0 (minor = failing column of the permuted matrix)
 * and, when it is, the exact inertia of H + shift I, as TP_FACTOR_LLT does
 * (no coordinate lift, no LDL^T). It depends on the state alone, not on the
 * lifts earlier factorizations left (the eigen-solver's values then do not
 * depend on the run's history). It fails on every bent state whose A (H
 * without its lid and gauge terms) has a negative rigid-rotation mode that
 * the lid terms make up for, so shifted Newton probes with
 * TP_FACTOR_LLT_TRY: the lifted LL^T of TP_FACTOR_LLT, remembered and new
 * lifts (TP_LIFT_TRIES attempts whatever the last fallback), but no LDL^T:
 * posdef = 0 and neg = -1 when the lifts do not make B definite. (Without
 * the roll lift TP_FACTOR_LLT_ONLY answered for A, whose roll mode has a
 * round-off sign, and its solves deflated that near-null direction and
 * refined: 2.5 steps per eigen-solver solve, bench item 5.)
 * TP_FACTOR_LDLT: MUMPS's multifrontal LDL^T with 1x1 and 2x2 pivots
 * (ldlt.c) of A plus the roll lift; by Sylvester's law its negative
 * pivots count neg(A + K) (1.5 LL^Ts at 2e4 vertices). TP_FACTOR_LLT:
 * LL^T of the lifted sparse part (below), which gives the exact inertia
 * and a usable factorization for any nonsingular H; the LDL^T where
 * TP_LIFT_TRIES LL^T attempts do not make it definite
 * ("hess.ldlt_fallback"), with the same answers. The supernodal LL^T is
 * analysed once (CHOLMOD's analysis, its fill-reducing order handed to the
 * LDL^T too); MUMPS analyses whenever it starts an instance (ldlt.c).
 * TP_FACTOR_LLT_KEPT: the lifted LL^T's first attempt alone (the roll lift
 * and the kept coordinate lifts, none added), no fallback: one LL^T that
 * answers for H wherever the kept lifts suffice.
 *
 * Low-rank terms. With W = A^-1 U and S = C^-1 + U^T W (smw.c),
 *   neg(A + U C U^T) = neg(A) + pos(S) - r                      (Haynsworth)
 * from the two Schur complements of [[A, U], [U^T, -C^-1]]; the full
 * matrix is singular exactly when S is (given A nonsingular).
 *
 * Lifting (TP_FACTOR_LLT). A's roll mode is near zero (the gauge term that
 * lifts it is low-rank, not in A) with a sign that changes from state to
 * state, and on an unstable branch A has H's negative modes too; the LL^T of
 * A then fails although H may be definite. A term K = sum_l k_l w_l w_l^T
 * (k_l > 0, w_l a unit vector on the three coordinates of one vertex: in
 * the diagonal block, so the pattern and its analysis stand) moves between
 * the parts without changing the matrix:
 *     H + shift I = B + V D V^T,  B = A + K,  V = [U W_K],  D = diag(C, -k).
 * The roll lift. With a gauge term u (the generator of the near-null roll
 * mode v), w = u_p / |u_p| at the vertex p of largest |u_p| and k = ||A||_1:
 * it pins the roll at p. If A > 0, so is B. If the roll's lambda_1 < 0 is
 * A's only negative eigenvalue, the formula above with r = 1 gives
 * neg(B) = pos(1/k + w^T A^-1 w), i.e. B > 0 iff w^T A^-1 w < -1/k, where
 * w^T A^-1 w ~ (v^T w)^2 / lambda_1 dominates: (v^T w)^2 ~ |u_p|^2 / |u|^2
 * >= 1/nv against |lambda_1| ~ 1e-10 ks. The mode rises to about
 * min(k (v^T w)^2, the pinned tube's lowest mode), every other eigenvalue
 * stays between its old value and the next (Cauchy interlacing), so on a
 * stable state B > 0 at the first attempt and B is as well conditioned as
 * H: no near-null direction is left for smw.c's deflation, and the solves
 * need no refinement.
 * Coordinate lifts. When the LL^T of B fails at column j of the permuted
 * matrix (a physical negative mode: an unstable branch), its leading block
 * of order j is positive definite and its pivot j is d_j <= 0. Lifting that
 * coordinate (w = e_j) leaves the leading block and changes d_j to d_j + k:
 * with k > -d_j the failure moves strictly later. The first k is ||A||_1
 * rounded up to a power of 4 (d_j is not returned by CHOLMOD); a second
 * failure at the same column multiplies it by 4^5. Each lift is one more
 * LL^T; a rank-one lift removes at most one negative eigenvalue (Cauchy
 * interlacing), so A with m negative modes needs at least m lifts, more
 * where a coordinate sees a mode weakly. They are kept for later
 * factorizations (at most TP_LIFT_MAX; the list is cleared when full),
 * since along a branch the failing coordinates stay the same.
 * Inertia, exactly. With B > 0 (its LL^T completed) and D nonsingular, let
 * S = D^-1 + V^T B^-1 V and M = [[B, V], [V^T, -D^-1]]. The Schur
 * complement of B in M is -S, that of -D^-1 is B + V D V^T = H + shift I,
 * so Haynsworth's additivity gives In(B) + In(-S) = In(M) =
 * In(-D^-1) + In(H + shift I). Counting negative eigenvalues, with
 * neg(B) = 0, neg(-S) = pos(S) and neg(-D^-1) = pos(D) = r (C > 0, -k < 0):
 *     neg(H + shift I) = pos(S) - r,   zero(H + shift I) = zero(S),
 * the formula above with neg(A) replaced by neg(B) = 0, whatever K (the
 * choice of K only decides whether the LL^T completes). S is
 * (r + m) x (r + m) for m lifts. The completed LL^T is backward stable (it
 * is exactly the factor of B + dB, |dB| ~ eps |B|), which LDL^T without
 * pivoting is not; the count of S is then as sharp as H's eigenvalues are
 * clear of its rounding, the limit of every inertia count next to a
 * singular H. SMW on (B, V, D) solves with the same matrix (smw.c), and
 * its residual check uses it too.
 *
 * Failure modes. Non-finite block or shift values: TP_ERR_NUMERIC; an
 * unknown mode: TP_ERR_INPUT. An indefinite matrix is not an error
 * (info->posdef = 0). A null pivot in the LDL^T (B singular, ldlt.c)
 * leaves the inertia unknown: neg = -1, no solve possible; with low-rank
 * terms the same holds even if they would make H regular (a zero pivot of
 * the LL^T, in TP_FACTOR_LLT, is lifted like a negative one). A singular
 * S: neg exact, posdef = 0, no solve. CHOLMOD's and MUMPS's own failures:
 * TP_ERR_NOMEM or TP_ERR_INTERNAL with their status; smw.c's errors pass
 * through. Any error leaves no usable factorization (neg = -1).
 *
 * Counters. "hess.factor" (calls), "hess.nnzL" (nonzeros of the first
 * factor analysed, once), "hess.lift" (coordinate lifts added or raised:
 * one more LL^T each), "hess.lifted" (factorizations completed with
 * coordinate lifts in place), "hess.ldlt_fallback" (TP_FACTOR_LLT ending in
 * the LDL^T); timer "linalg.factor".
 */
#include "linalg/hess_impl.h"

#include <math.h>
#include <string.h>

#define TP_LIFT_TRIES 4 /* LL^T attempts per factorization before LDL^T */
#define TP_LIFT_GROW 1024.0 /* k's factor (4^5) when the lifted column fails again */
#define TP_LIFT_KMAX 1e9 /* k / ||A||_1 beyond which the lift is given up */

/* A = sparse part + shift I. Rejects non-finite values: CHOLMOD would turn
 * them into a silent "not positive definite" in LL^T mode. */
static int fill_values(tp_hess *H, double shift)
{
    double *Ax = H->A->x;
    const SuiteSparse_long *Ap = H->A->p;
    const double *blk = H->blk;
    const int *src = H->src;
    long nnz = (long)Ap[H->n];
    int bad = 0;
#pragma omp parallel for schedule(static) reduction(| : bad)
    for (long p = 0; p < nnz; p++) {
        double v = blk[src[p]];
        Ax[p] = v;
        bad |= !isfinite(v);
    }
    if (bad) {
        for (long p = 0; p < nnz; p++)
            if (!isfinite(Ax[p])) {
                int e = src[p], b = e / 9;
                tp_error_set(TP_ERR_NUMERIC, "hess: block (%d, %d) entry (%d, %d) is %g",
                             H->brow[b], H->col[b], (e % 9) / 3, e % 3, Ax[p]);
                break;
            }
        return TP_ERR_NUMERIC;
    }
    for (int c = 0; c < H->n; c++) Ax[Ap[c + 1] - 1] += shift;

    /* ||A||_1 (both triangles), the scale of the deflation and refinement */
    const SuiteSparse_long *Ai = H->A->i;
    double *cs = H->tf, an = 0;
    memset(cs, 0, (size_t)H->n * sizeof *cs);
    for (int c = 0; c < H->n; c++)
        for (SuiteSparse_long p = Ap[c]; p < Ap[c + 1]; p++) {
            cs[c] += fabs(Ax[p]);
            if (Ai[p] != c) cs[Ai[p]] += fabs(Ax[p]);
        }
    for (int c = 0; c < H->n; c++) an = fmax(an, cs[c]);
    H->anorm0 = an;
    H->anorm1 = an;
    H->hnorm1 = an;
    H->nlift_act = H->roll_act = 0;
    size_t n3 = (size_t)3 * H->nv;
    for (int q = 0; q < H->rank; q++) {
        const double *u = H->u + n3 * q;
        double l1 = 0, li = 0; /* ||u u^T||_1 = |u|_1 |u|_inf */
        for (size_t k = 0; k < n3; k++) { l1 += fabs(u[k]); li = fmax(li, fabs(u[k])); }
        H->hnorm1 += H->c[q] * l1 * li;
    }
    return TP_OK;
}

/* B = A + K with K the lifts H->act[0 .. nact), on values just filled (a
 * refill before every attempt removes an old lift exactly, without the
 * rounding of (a + k) - k): k w w^T goes into the upper diagonal block,
 * whose entry (a, b), a <= b, is the (b - a)-th last of column base + b.
 * D's -k enters the bound on ||H||_1 as well. */
static void apply_lifts(tp_hess *H, int nact)
{
    double *Ax = H->A->x;
    const SuiteSparse_long *Ap = H->A->p;
    H->nlift_act = nact;
    for (int l = 0; l < nact; l++) {
        const tph_lift *L = &H->act[l];
        double l1 = 0, li = 0;
        for (int b = 0; b < 3; b++) {
            for (int a = 0; a <= b; a++) Ax[Ap[L->base + b + 1] - 1 - (b - a)] += L->k * L->w[a] * L->w[b];
            l1 += fabs(L->w[b]);
            li = fmax(li, fabs(L->w[b]));
        }
        H->anorm1 += L->k * l1 * li;
        H->hnorm1 += 2 * L->k * l1 * li;
    }
}

typedef struct { int ok, posdef, neg, minor; } fact_result; /* ok 0: no usable factor (LL^T failed, or a null pivot) */

/* CHOLMOD's supernodal analysis of the LL^T, once: its fill-reducing order
 * serves the LDL^T too. */
static int analyse(tp_hess *H)
{
    if (H->L) return TP_OK;
    cholmod_common *cc = &H->cc;
    cc->supernodal = CHOLMOD_SUPERNODAL;
    cc->nrelax[0] = TP_NRELAX_0;
    cc->nrelax[1] = TP_NRELAX_1;
    cc->nrelax[2] = TP_NRELAX_2;
    H->L = cholmod_l_analyze(H->A, cc);
    if (!H->L) {
        int code = cc->status == CHOLMOD_OUT_OF_MEMORY ? TP_ERR_NOMEM : TP_ERR_INTERNAL;
        tp_error_set(code, "hess: cholmod_analyze failed (status %d)", cc->status);
        return code;
    }
    H->lnz = cc->lnz;
    if (!H->lnz_reported) {
        tp_count("hess.nnzL", (long)cc->lnz);
        H->lnz_reported = 1;
    }
    return TP_OK;
}

/* The numeric LL^T of A as filled (quick return where it is not definite). */
static int llt_A(tp_hess *H, fact_result *res)
{
    cholmod_common *cc = &H->cc;
    res->ok = res->posdef = 0;
    res->neg = -1;
    res->minor = H->n;
    int rc = analyse(H);
    if (rc) return rc;
    cc->final_asis = 1;
    cc->final_ll = 0;
    cc->quick_return_if_not_posdef = 1;
    cholmod_l_factorize(H->A, H->L, cc);
    if (cc->status < CHOLMOD_OK) {
        int code = cc->status == CHOLMOD_OUT_OF_MEMORY ? TP_ERR_NOMEM : TP_ERR_INTERNAL;
        tp_error_set(code, "hess: cholmod_factorize failed (status %d)", cc->status);
        return code;
    }
    res->minor = (int)H->L->minor;
    int failed = cc->status == CHOLMOD_NOT_POSDEF || (int)H->L->minor < H->n;
    res->posdef = res->ok = !failed;
    if (!failed) res->neg = 0;
    return TP_OK;
}

/* The LDL^T (ldlt.c) of A as filled, in the LL^T's order: neg(A), or a
 * zero pivot (singular A: no count, no solve). */
static int ldlt_A(tp_hess *H, fact_result *res)
{
    res->ok = res->posdef = 0;
    res->neg = -1;
    res->minor = H->n;
    int rc = analyse(H);
    if (!rc) rc = tph_ldl_factor(H, H->L->Perm, &res->ok, &res->neg);
    if (rc) return rc;
    res->posdef = res->ok && res->neg == 0;
    return TP_OK;
}

/* The smallest power of 4 >= x > 0. A lift's k is one: sqrt(k) and 1/k are
 * then exact, so a coordinate that A does not couple at all (H singular by
 * structure) gives an exactly zero entry of S, reported as singular, not as
 * a sign drawn from rounding. */
static double pow4_above(double x)
{
    int e;
    double f = frexp(x, &e); /* x = f 2^e, f in [0.5, 1) */
    int l2 = f == 0.5 ? e - 1 : e; /* ceil(log2 x) */
    int m = l2 >= 0 ? (l2 + 1) / 2 : -((-l2) / 2);
    return ldexp(1.0, 2 * m);
}

/* After an LL^T of B = A + K that failed at permuted column `minor`: lifts
 * that coordinate (k = ||A||_1, rounded up), or raises its k if it is lifted
 * already (k was below -d_j). Returns 0 when no lift is left to try: the
 * list is full (it is then cleared, so that the next factorization starts
 * afresh), or k reached TP_LIFT_KMAX ||A||_1, where d_j < -k means a leading
 * block so nearly singular that the lifted factor would be useless anyway. */
static int add_lift(tp_hess *H, int minor)
{
    if (minor < 0 || minor >= H->n) return 0;
    const SuiteSparse_long *perm = H->L->Perm;
    int col = perm ? (int)perm[minor] : minor;
    double k0 = pow4_above(H->anorm0 > 0 ? H->anorm0 : 1);
    for (int l = 0; l < H->nlift; l++) {
        tph_lift *L = &H->lifts[l];
        if (L->base == col - col % 3 && L->w[col % 3] == 1) {
            if (!(L->k * TP_LIFT_GROW <= TP_LIFT_KMAX * k0)) return 0;
            L->k *= TP_LIFT_GROW;
            tp_count("hess.lift", 1);
            return 1;
        }
    }
    if (H->nlift == TP_LIFT_MAX) {
        H->nlift = 0;
        return 0;
    }
    tph_lift *L = &H->lifts[H->nlift++];
    L->base = col - col % 3;
    L->w[0] = L->w[1] = L->w[2] = 0;
    L->w[col % 3] = 1;
    L->k = k0;
    tp_count("hess.lift", 1);
    return 1;
}

/* The roll lift (header): with a gauge term u, k w w^T with w = u_p / |u_p|
 * at the vertex p of largest |u_p| (the first, on ties) and k = ||A||_1.
 * Returns the number of lifts written to H->act (0 or 1). */
static int roll_lift(tp_hess *H)
{
    int g = -1;
    for (int q = 0; q < H->rank && g < 0; q++)
        if (H->gauge[q]) g = q;
    if (g < 0) return 0;
    const double *u = H->u + (size_t)3 * H->nv * g;
    int best = -1;
    double bn = 0;
    for (int v = 0; v < H->nv; v++) {
        if (v == H->fv) continue;
        double s = u[3 * v] * u[3 * v] + u[3 * v + 1] * u[3 * v + 1] + u[3 * v + 2] * u[3 * v + 2];
        if (s > bn) { bn = s; best = v; }
    }
    if (best < 0) return 0;
    tph_lift *L = &H->act[0];
    L->base = 3 * tph_free_index(H, best);
    for (int a = 0; a < 3; a++) L->w[a] = u[3 * best + a] / sqrt(bn);
    L->k = H->anorm0 > 0 ? H->anorm0 : 1;
    return 1;
}

/* A = sparse part + shift I plus the roll lift alone. */
static int fill_rolled(tp_hess *H, double shift)
{
    int rc = fill_values(H, shift);
    if (rc) return rc;
    int nroll = roll_lift(H);
    apply_lifts(H, nroll);
    H->roll_act = nroll;
    return TP_OK;
}

/* At most one factor holds values at a time: at 1e5 vertices the LL^T's
 * and the LDL^T's are about 1 GB each. A factorization starts by freeing
 * the one it does not use (the last factorization is void from then on),
 * and a fallback frees the failed LL^T's first. The CHOLMOD factor goes
 * back to its symbolic analysis (refactoring reallocates the values), the
 * MUMPS instance ends (ldlt.c). keep: TP_FACTOR_LLT or TP_FACTOR_LDLT, the
 * factor whose values stay, or -1. */
static void release_values(tp_hess *H, int keep)
{
    cholmod_factor *L = H->L;
    if (keep != TP_FACTOR_LLT && L && L->xtype != CHOLMOD_PATTERN)
        cholmod_l_change_factor(CHOLMOD_PATTERN, L->is_ll, L->is_super, 1, 1, L, &H->cc);
    if (keep != TP_FACTOR_LDLT) tph_ldl_release(H);
}

/* LL^T of B = A + K (the roll lift, then the remembered coordinate lifts).
 * TP_FACTOR_LLT: lifting the failing coordinate and refactoring (at most
 * TP_LIFT_TRIES attempts in all), then the LDL^T of A plus the roll lift
 * (fallback = 1). The coordinate lifts stay remembered after a fallback:
 * the next factorization starts with them and adds the rest (approaching
 * an instability, where A's soft modes dip below 0 one after the other, the
 * lifts of two or three factorizations add up to a set that works for the
 * rest). Right after a fallback on an indefinite H, though, the first
 * attempt is the only one: on an unstable stretch (its negative modes soft
 * and many-fold: a wrinkling band) coordinate lifts do not converge and
 * every attempt would be lost; that one failed LL^T is the probe that
 * notices the return to a stable branch (a fallback at a definite H lets
 * the lifts try again next time). */
static int factor_lifted(tp_hess *H, double shift, int fallback, int tries_max, fact_result *res, int *used)
{
    const int tries = fallback && H->fell_back ? 1 : tries_max;
    int rc = fill_values(H, shift); /* ||A||_1 first: it scales the lifts */
    int nroll = rc ? 0 : roll_lift(H);
    *used = TP_FACTOR_LLT;
    res->posdef = 0;
    res->minor = H->n;
    int fm = -1;
    for (int t = 0; !rc && t < tries; t++) {
        if (t > 0 && !add_lift(H, res->minor)) break;
        if (t > 0) rc = fill_values(H, shift);
        if (rc) break;
        memcpy(H->act + nroll, H->lifts, (size_t)H->nlift * sizeof *H->lifts);
        apply_lifts(H, nroll + H->nlift);
        H->roll_act = nroll;
        rc = llt_A(H, res);
        if (fm < 0) fm = res->minor;
        if (res->posdef) break;
    }
    if (!rc && !res->posdef && fallback) {
        release_values(H, -1);
        tp_count("hess.ldlt_fallback", 1);
        *used = TP_FACTOR_LDLT;
        rc = fill_rolled(H, shift);
        if (!rc) rc = ldlt_A(H, res);
    } else if (!rc && H->nlift > 0) {
        tp_count("hess.lifted", 1);
    }
    res->minor = fm < 0 ? H->n : fm; /* the first attempt's failing column */
    return rc;
}

int tp_hess_factor(tp_hess *H, double shift, int mode, tp_factor_info *info)
{
    double t0 = tp_wtime();
    tp_count("hess.factor", 1);
    tp_factor_info fi = { 0, -1, 0, H->n };
    H->usable = 0;
    H->mode = -1;
    H->posdef = 0;
    H->shift = shift;
    release_values(H, mode == TP_FACTOR_LDLT ? TP_FACTOR_LDLT : TP_FACTOR_LLT);
    int rc = TP_OK;
    if (mode != TP_FACTOR_LLT && mode != TP_FACTOR_LDLT && mode != TP_FACTOR_LLT_ONLY && mode != TP_FACTOR_LLT_TRY &&
        mode != TP_FACTOR_LLT_KEPT) {
        tp_error_set(TP_ERR_INPUT, "hess_factor: unknown mode %d", mode);
        rc = TP_ERR_INPUT;
    } else if (!isfinite(shift)) {
        tp_error_set(TP_ERR_NUMERIC, "hess_factor: shift %g is not finite", shift);
        rc = TP_ERR_NUMERIC;
    }

    fact_result res = { 0 };
    int used = mode == TP_FACTOR_LDLT ? TP_FACTOR_LDLT : TP_FACTOR_LLT;
    if (!rc && (mode == TP_FACTOR_LLT || mode == TP_FACTOR_LLT_TRY || mode == TP_FACTOR_LLT_KEPT)) {
        rc = factor_lifted(H, shift, mode == TP_FACTOR_LLT, mode == TP_FACTOR_LLT_KEPT ? 1 : TP_LIFT_TRIES, &res, &used);
    } else if (!rc) {
        rc = fill_rolled(H, shift); /* the roll lift alone (header) */
        if (!rc) rc = used == TP_FACTOR_LDLT ? ldlt_A(H, &res) : llt_A(H, &res);
    }
    if (!rc) {
        fi.nnzL = (long)(used == TP_FACTOR_LDLT ? H->ldl_nnz : H->lnz);
        fi.minor = res.minor;
        H->mode = used;
        if (!res.ok) {
            fi.posdef = 0;
            fi.neg = res.neg; /* -1: zero pivot or LL^T failure */
        } else if (H->rank + H->nlift_act == 0) {
            H->r = H->r0 = H->ns = 0;
            fi.posdef = res.posdef;
            fi.neg = res.neg;
            H->usable = 1;
        } else {
            int posS = 0, zeroS = 0;
            rc = tph_smw_setup(H, &posS, &zeroS);
            if (!rc) {
                /* Haynsworth: pos(D) = rank, the lifts' -k being negative */
                fi.neg = res.neg < 0 ? -1 : res.neg + posS - H->rank;
                fi.posdef = fi.neg == 0 && zeroS == 0;
                H->usable = zeroS == 0;
                if (fi.posdef) fi.minor = H->n;
            }
        }
    }
    if (rc) {
        H->usable = 0;
        H->mode = -1;
        fi.posdef = 0;
        fi.neg = -1;
    }
    H->posdef = !rc && fi.posdef && H->usable;
    if (mode == TP_FACTOR_LLT) H->fell_back = used == TP_FACTOR_LDLT && fi.neg != 0;
    if (info) *info = fi;
    tp_time_add("linalg.factor", tp_wtime() - t0);
    return rc;
}

int tph_factor_suspend(tp_hess *H)
{
    const cholmod_factor *L = H->L;
    /* An LDL^T, usable or not (a null pivot leaves MUMPS's instance and its
     * factor in place: where bordering fails, bordered.c's usual case); a
     * completed LL^T, usable or not (a singular S leaves its values); a
     * failed LL^T (a probe's, or Newton's that stopped on an indefinite H,
     * left in place for a chord corrector), whose values serve nothing:
     * released with nothing to bring back. */
    int kind;
    if (H->mode == TP_FACTOR_LDLT) kind = 1;
    else if (H->mode == TP_FACTOR_LLT && L && L->xtype != CHOLMOD_PATTERN) kind = (long)L->minor < (long)L->n ? 2 : 1;
    else return 0;
    release_values(H, -1);
    tp_count(kind == 1 ? "hess.suspended" : "hess.released_failed", 1);
    return kind;
}

int tph_factor_resume(tp_hess *H)
{
    fact_result res;
    double t0 = tp_wtime();
    /* the same A (its values as the last factorization filled them) */
    int rc = H->mode == TP_FACTOR_LDLT ? ldlt_A(H, &res) : llt_A(H, &res);
    tp_time_add("linalg.factor", tp_wtime() - t0);
    if (!rc && !res.ok && (H->mode == TP_FACTOR_LLT || H->usable)) { /* an LDL^T's null pivot comes back as it was */
        tp_error_set(TP_ERR_INTERNAL, "hess: the factorization redone after a suspension failed (column %d)", res.minor);
        rc = TP_ERR_INTERNAL;
    }
    if (rc) {
        H->usable = 0;
        H->mode = -1;
    }
    return rc;
}

int tp_hess_definite_at(const tp_hess *H, double shift)
{
    return H->usable && H->posdef && H->mode == TP_FACTOR_LLT && H->shift == shift &&
           H->nlift_act == H->roll_act;
}

_Static_assert(TP_HESS_MEMORY_LIFTS == TP_LIFT_MAX, "tp_hess_memory holds every kept lift");

void tp_hess_memory_get(const tp_hess *H, tp_hess_memory *m)
{
    memset(m, 0, sizeof *m);
    m->nlift = H->nlift;
    m->fell_back = H->fell_back;
    for (int l = 0; l < H->nlift; l++) {
        const tph_lift *L = &H->lifts[l];
        m->base[l] = L->base;
        m->dir[l] = L->w[1] == 1 ? 1 : L->w[2] == 1 ? 2 : 0;
        m->k[l] = L->k;
    }
}

int tp_hess_memory_set(tp_hess *H, const tp_hess_memory *m)
{
    if (m->nlift < 0 || m->nlift > TP_LIFT_MAX) {
        tp_error_set(TP_ERR_INPUT, "factor memory: %d lifts, at most %d", m->nlift, TP_LIFT_MAX);
        return TP_ERR_INPUT;
    }
    if (m->fell_back != 0 && m->fell_back != 1) {
        tp_error_set(TP_ERR_INPUT, "factor memory: fell_back %d must be 0 or 1", m->fell_back);
        return TP_ERR_INPUT;
    }
    for (int l = 0; l < m->nlift; l++)
        if (m->base[l] < 0 || m->base[l] % 3 || m->base[l] + 2 >= H->n || m->dir[l] < 0 || m->dir[l] > 2 ||
            !(m->k[l] > 0) || !isfinite(m->k[l])) {
            tp_error_set(TP_ERR_INPUT, "factor memory: lift %d (base %d, dir %d, k %g) must have 0 <= base < %d, "
                         "a multiple of 3, dir 0, 1 or 2 and a finite k > 0", l, m->base[l], m->dir[l], m->k[l], H->n - 2);
            return TP_ERR_INPUT;
        }
    H->nlift = m->nlift;
    for (int l = 0; l < m->nlift; l++) {
        tph_lift *L = &H->lifts[l];
        L->base = m->base[l];
        L->w[0] = L->w[1] = L->w[2] = 0;
        L->w[m->dir[l]] = 1;
        L->k = m->k[l];
    }
    H->fell_back = m->fell_back;
    return TP_OK;
}
