/* test_inertia.c - the lifted Cholesky factorization (TP_FACTOR_LLT,
 * factor.c) against dense eigenvalues (LAPACKE_dsyevd).
 *
 * The situation it exists for: H = A + U C U^T where the sparse part A has
 * a near-null "roll" direction of either sign, lifted in H by a gauge term
 * c v v^T, and where H may itself have negative eigenvalues (an unstable
 * branch). The matrices live on a small triangulated strip (28 vertices,
 * 81 free coordinates). A0 is stiffness-like (springs on the pattern's
 * pairs plus 2% random blocks: smooth, global soft modes, as the tube's) or
 * random (local modes); A = A0 + shift I with shift = -w_q + delta puts q
 * eigenvalues below the roll's delta, the roll being A0's eigenvector q
 * (or that vector tilted by 5% random parts, so that the gauge vector is
 * only close to A's near-null vector, as in the model); a weak ordinary
 * low-rank term (lid-alignment-like) sits beside the gauge term.
 *
 * Checked, stiffness-like, for delta = +-1e-9, 0 (round-off) and +-1e-5 of
 * the spectrum's scale and q = 0, 1, 2:
 *  - fi.neg equals the dense count of negative eigenvalues of H + shift I,
 *    asserted to be clear of 0 (|lambda| > 1e-6 scale) so that the count is
 *    sharp, and it is q; fi.posdef agrees; LDL^T gives the same count;
 *  - no LDL^T was used (hess.ldlt_fallback unchanged), and the
 *    factor solves H x = b to the residual the solve guarantees;
 *  - with H definite (q = 0) the roll lift alone does it: no coordinate
 *    lift, no deflation, no refinement;
 *  - the lifts are remembered: the same matrix factored again, or the roll's
 *    sign flipping back and forth, adds no lift;
 *  - the Cholesky-only mode still fails wherever A is indefinite (neg -1).
 * Random, with m = 0 ... 30 negative eigenvalues and no low-rank term (the
 * lifts are then the only SMW columns): exact counts and solves whether the
 * lifts suffice or LDL^T takes over, at most 3 lifts per factorization, and
 * LDL^T where no handful of lifts can do (m = 30).
 * The fallback (MUMPS's pivoted LDL^T): exact counts and solves where
 * the lifts cannot do, also on a matrix with a zero diagonal, which an
 * LDL^T without pivoting cannot factor at all.
 * tp_hess_definite_at: only a definite roll-lifted LL^T at that shift.
 * tp_hess_memory: a second H given the first's memory factors alike.
 * TP_FACTOR_LLT_KEPT: one LL^T with the kept lifts, the exact count.
 */
#include "testutil.h"

#include <lapacke.h>
#include <string.h>

#include "core/core.h"
#include "linalg/linalg.h"
#include "mesh/mesh.h"

#define ROWS 4
#define COLS 7
#define NV (ROWS * COLS)
#define N3 (3 * NV)
#define NF (N3 - 3)
#define FIXED 5

typedef struct {
    tp_mesh m;
    int edge[2 * 256], hinge[4 * 256];
} strip;

/* Triangulated strip; every interior edge's two opposite vertices form a
 * hinge pair (all the pattern reads). */
static void strip_build(strip *s)
{
    memset(s, 0, sizeof *s);
    int tri[3 * 128], nt = 0;
    for (int x = 0; x + 1 < COLS; x++)
        for (int y = 0; y + 1 < ROWS; y++) {
            int a = x * ROWS + y, b = a + ROWS, c = a + 1, d = b + 1;
            int t[6] = { a, b, d, a, d, c };
            memcpy(tri + 3 * nt, t, sizeof t);
            nt += 2;
        }
    int ne = 0, nh = 0;
    for (int t = 0; t < nt; t++)
        for (int q = 0; q < 3; q++) {
            int i = tri[3 * t + q], j = tri[3 * t + (q + 1) % 3];
            int lo = i < j ? i : j, hi = i < j ? j : i, dup = 0;
            for (int e = 0; e < ne; e++) dup |= s->edge[2 * e] == lo && s->edge[2 * e + 1] == hi;
            if (!dup) { s->edge[2 * ne] = lo; s->edge[2 * ne + 1] = hi; ne++; }
            for (int u = t + 1; u < nt; u++)
                for (int r = 0; r < 3; r++)
                    if (tri[3 * u + r] == j && tri[3 * u + (r + 1) % 3] == i) {
                        int *h = s->hinge + 4 * nh++;
                        h[0] = i; h[1] = j;
                        h[2] = tri[3 * t + (q + 2) % 3];
                        h[3] = tri[3 * u + (r + 2) % 3];
                    }
        }
    s->m.nv = NV;
    s->m.ne = ne;
    s->m.nh = nh;
    s->m.edge = s->edge;
    s->m.hinge = s->hinge;
}

/* Free coordinate k -> full coordinate. */
static int full_of(int k) { return k < 3 * FIXED ? k : k + 3; }

/* The blocks of a stiffness-like matrix: springs on every pair of the
 * pattern, sum w_ij (e_i - e_j)(e_i - e_j)^T (x) diag(1, 1.31, 1.73) (the
 * directions' weights split the triply degenerate spectrum), plus `noise`
 * times random symmetric blocks. With noise 0.02 its lowest modes are
 * smooth and global, soft against the scale (like the tube's: the fixed
 * vertex grounds the translations); with noise 1 and a diagonal made
 * dominant it is a random matrix whose modes are local. */
static void fill_blocks(tp_hess *H, uint64_t seed, double noise)
{
    uint64_t s = seed;
    const double dir[3] = { 1, 1.31, 1.73 };
    double *B = tp_hess_blocks(H), rowsum[N3] = { 0 };
    tp_hess_zero(H);
    for (int b = 0; b < tp_hess_nblocks(H); b++) {
        int i, j;
        tp_hess_block_ij(H, b, &i, &j);
        for (int a = 0; a < 3; a++)
            for (int c = 0; c < 3; c++) B[9 * b + 3 * a + c] = noise * tu_rand(&s);
        if (i == j)
            for (int a = 0; a < 3; a++)
                for (int c = 0; c < a; c++) B[9 * b + 3 * a + c] = B[9 * b + 3 * c + a];
        for (int a = 0; a < 3; a++)
            for (int c = 0; c < 3; c++) {
                if (i == j && a == c) continue;
                double v = fabs(B[9 * b + 3 * a + c]);
                if (i == j) { if (c > a) { rowsum[3 * i + a] += v; rowsum[3 * i + c] += v; } }
                else { rowsum[3 * i + a] += v; rowsum[3 * j + c] += v; }
            }
    }
    for (int b = 0; b < tp_hess_nblocks(H); b++) {
        int i, j;
        tp_hess_block_ij(H, b, &i, &j);
        if (i == j) continue;
        double w = 1 + 0.5 * tu_rand(&s);
        int bi = tp_hess_block_index(H, i, i), bj = tp_hess_block_index(H, j, j);
        for (int a = 0; a < 3; a++) {
            B[9 * b + 4 * a] -= w * dir[a];
            B[9 * bi + 4 * a] += w * dir[a];
            B[9 * bj + 4 * a] += w * dir[a];
        }
    }
    if (noise >= 1)
        for (int i = 0; i < NV; i++) {
            int b = tp_hess_block_index(H, i, i);
            for (int a = 0; a < 3; a++) B[9 * b + 4 * a] += rowsum[3 * i + a] + 0.3;
        }
}

/* Dense free-coordinate matrix (row-major = column-major: symmetric) of the
 * blocks + shift I + sum c_q u_q u_q^T. */
static void dense(tp_hess *H, double shift, double *F)
{
    memset(F, 0, sizeof(double) * NF * NF);
    const double *B = tp_hess_blocks(H);
    for (int b = 0; b < tp_hess_nblocks(H); b++) {
        int i, j;
        tp_hess_block_ij(H, b, &i, &j);
        if (i == FIXED || j == FIXED) continue;
        int fi = 3 * (i - (i > FIXED)), fj = 3 * (j - (j > FIXED));
        for (int a = 0; a < 3; a++)
            for (int c = 0; c < 3; c++) {
                if (i == j && c < a) continue; /* the diagonal block's upper half */
                double v = B[9 * b + 3 * a + c];
                F[(fi + a) * NF + fj + c] = F[(fj + c) * NF + fi + a] = v;
            }
    }
    for (int k = 0; k < NF; k++) F[k * NF + k] += shift;
    for (int q = 0; q < tp_hess_rank(H); q++) {
        double c;
        const double *u = tp_hess_lowrank(H, q, &c, NULL);
        for (int i = 0; i < NF; i++)
            for (int j = 0; j < NF; j++) F[i * NF + j] += c * u[full_of(i)] * u[full_of(j)];
    }
}

static void eig(const double *F, double *w, double *V)
{
    double *A = malloc(sizeof(double) * NF * NF);
    memcpy(A, F, sizeof(double) * NF * NF);
    assert_int_equal(LAPACKE_dsyevd(LAPACK_COL_MAJOR, V ? 'V' : 'N', 'U', NF, A, NF, w), 0);
    if (V) memcpy(V, A, sizeof(double) * NF * NF); /* column q = eigenvector q */
    free(A);
}

typedef struct {
    tp_hess *H;
    double noise;
    double w0[NF], *V0; /* spectrum and eigenvectors of the unshifted blocks */
    double roll[N3], u2[N3], b[N3];
    uint64_t seed;
} scene;

/* The roll: A0's eigenvector q (full coordinates, zero at the fixed vertex),
 * perturbed by `tilt` random parts so that A's near-null vector is only
 * close to the gauge vector, as in the model; the second term leans on
 * everything. */
static void scene_init(scene *sc, strip *s, int q, double tilt, double noise)
{
    strip_build(s);
    sc->H = tp_hess_create(&s->m, FIXED, 3);
    assert_non_null(sc->H);
    sc->seed = 91;
    sc->noise = noise;
    fill_blocks(sc->H, sc->seed, noise);
    double *F = malloc(sizeof(double) * NF * NF);
    sc->V0 = malloc(sizeof(double) * NF * NF);
    dense(sc->H, 0, F);
    eig(F, sc->w0, sc->V0);
    free(F);
    uint64_t r = 97;
    memset(sc->roll, 0, sizeof sc->roll);
    for (int k = 0; k < NF; k++) sc->roll[full_of(k)] = sc->V0[q * NF + k] + tilt * tu_rand(&r) / sqrt(NF);
    double n2 = 0;
    for (int k = 0; k < N3; k++) { sc->u2[k] = tu_rand(&r); n2 += sc->u2[k] * sc->u2[k]; }
    for (int k = 0; k < N3; k++) sc->u2[k] /= sqrt(n2);
    for (int k = 0; k < N3; k++) sc->b[k] = tu_rand(&r);
}

static void scene_free(scene *sc)
{
    tp_hess_free(&sc->H);
    free(sc->V0);
}

/* Refills the blocks and the two low-rank terms: the gauge term with the
 * scale's c (it lifts the roll well clear of 0) and a unit vector with
 * c = 1e-4 of the scale, too weak to lift any of A's negative modes (their
 * gaps are larger, asserted through the count). */
static void scene_fill(scene *sc)
{
    double scale = sc->w0[NF - 1];
    fill_blocks(sc->H, sc->seed, sc->noise);
    assert_int_equal(tp_hess_add_lowrank(sc->H, sc->roll, scale, 1), TP_OK);
    assert_int_equal(tp_hess_add_lowrank(sc->H, sc->u2, 1e-4 * scale, 0), TP_OK);
}

/* Factors H + shift I in `mode` and checks the count against the dense
 * spectrum and the solve's residual; returns the dense count. */
static int check_factor(scene *sc, double shift, int mode)
{
    double *F = malloc(sizeof(double) * NF * NF), w[NF];
    dense(sc->H, shift, F);
    eig(F, w, NULL);
    double scale = fmax(fabs(w[0]), fabs(w[NF - 1])), lo = INFINITY;
    int ref = 0;
    for (int i = 0; i < NF; i++) {
        ref += w[i] < 0;
        lo = fmin(lo, fabs(w[i]));
    }
    assert_true(lo > 1e-6 * scale); /* the count is sharp */
    tp_factor_info fi;
    assert_int_equal(tp_hess_factor(sc->H, shift, mode, &fi), TP_OK);
    assert_int_equal(fi.neg, ref);
    assert_int_equal(fi.posdef, ref == 0);
    double x[N3];
    assert_int_equal(tp_hess_solve(sc->H, sc->b, x), TP_OK);
    /* ||F x - b|| / ||b|| against what the solve guarantees: a residual
     * check refines SMW down to 16 eps (h |x| + |b|), h the bound on
     * ||H||_1 (up to sqrt(n) = 9 times the 2-norm here, and the gauge
     * term's |u|_1 |u|_inf), so about 16 * 9 eps cond = 3.2e-14 cond (cond
     * <= 1e6 by the assertion above); 5e-14 cond + 1e-13 leaves a margin */
    double rr = 0, bb = 0;
    for (int i = 0; i < NF; i++) {
        double t = -sc->b[full_of(i)];
        for (int j = 0; j < NF; j++) t += F[i * NF + j] * x[full_of(j)];
        rr += t * t;
        bb += sc->b[full_of(i)] * sc->b[full_of(i)];
    }
    assert_true(sqrt(rr / bb) < 5e-14 * (scale / lo) + 1e-13);
    free(F);
    return ref;
}

/* The stiffness-like matrix: the roll near null with either sign (and
 * exactly at round-off), 0 to 2 physical negative modes below it. */
static void test_roll_both_signs(void **state)
{
    (void)state;
    const double deltas[] = { 1e-9, -1e-9, 0, 1e-5, -1e-5 };
    const double tilts[] = { 0, 0.05 };
    for (int q = 0; q <= 2; q++)
        for (int t = 0; t < 2; t++) {
            strip s;
            scene sc;
            scene_init(&sc, &s, q, tilts[t], 0.02);
            double scale = sc.w0[NF - 1];
            for (int d = 0; d < 5; d++) {
                /* A = A0 + shift I: q eigenvalues below the roll's delta */
                double shift = -sc.w0[q] + deltas[d] * scale;
                scene_fill(&sc);
                long fb = tp_counter_get("hess.ldlt_fallback"), l0 = tp_counter_get("hess.lift");
                long d0 = tp_counter_get("hess.smw_deflate"), r0 = tp_counter_get("hess.refine");
                int ref = check_factor(&sc, shift, TP_FACTOR_LLT);
                /* the gauge term lifts the roll: H's negatives are the q below it */
                assert_int_equal(ref, q);
                assert_int_equal(tp_counter_get("hess.ldlt_fallback"), fb);
                if (q == 0) {
                    assert_int_equal(tp_counter_get("hess.lift"), l0);
                    assert_int_equal(tp_counter_get("hess.smw_deflate"), d0);
                    assert_int_equal(tp_counter_get("hess.refine"), r0);
                }
                /* again: the remembered lifts make the first LL^T complete */
                long lf = tp_counter_get("hess.lift");
                check_factor(&sc, shift, TP_FACTOR_LLT);
                assert_int_equal(tp_counter_get("hess.lift"), lf);
                /* LDL^T agrees (its solves, unpivoted on a nearly singular A,
                 * are not what is tested here); Cholesky-only, with the roll
                 * lift alone, fails where H has physical negative modes and
                 * counts exactly where the roll is A's only one */
                tp_factor_info fi;
                assert_int_equal(tp_hess_factor(sc.H, shift, TP_FACTOR_LDLT, &fi), TP_OK);
                assert_int_equal(fi.neg, ref);
                assert_int_equal(tp_hess_factor(sc.H, shift, TP_FACTOR_LLT_ONLY, &fi), TP_OK);
                if (q > 0) {
                    assert_int_equal(fi.posdef, 0);
                    assert_int_equal(fi.neg, -1);
                } else {
                    assert_int_equal(fi.posdef, 1);
                    assert_int_equal(fi.neg, 0);
                }
            }
            /* the roll's sign flipping from state to state costs no new lift */
            long lf = tp_counter_get("hess.lift");
            for (int d = 0; d < 6; d++) {
                scene_fill(&sc);
                check_factor(&sc, -sc.w0[q] + (d % 2 ? -1e-9 : 1e-9) * scale, TP_FACTOR_LLT);
            }
            assert_int_equal(tp_counter_get("hess.lift"), lf);
            scene_free(&sc);
        }
}

/* A random matrix (local modes) with m negative eigenvalues and no low-rank
 * term: the lifts are then the only SMW columns. Where they do not make the
 * sparse part definite within one factorization's attempts, LDL^T counts;
 * either way the count is exact and the matrix solves, and the attempts
 * are bounded (at most TP_LIFT_TRIES - 1 = 3 lifts per factorization). */
static void test_random_negative(void **state)
{
    (void)state;
    strip s;
    scene sc;
    scene_init(&sc, &s, 0, 0, 1.0);
    const int ms[] = { 0, 1, 2, 5, 12, 30 };
    for (int t = 0; t < 6; t++) {
        int m = ms[t];
        fill_blocks(sc.H, sc.seed, sc.noise);
        double shift = m == 0 ? -0.5 * sc.w0[0] : -0.5 * (sc.w0[m - 1] + sc.w0[m]);
        long lf = tp_counter_get("hess.lift");
        assert_int_equal(check_factor(&sc, shift, TP_FACTOR_LLT), m);
        assert_true(tp_counter_get("hess.lift") - lf <= 3);
    }
    /* the lifts can only fall short of the 30 negative modes: LDL^T */
    long fb = tp_counter_get("hess.ldlt_fallback");
    assert_int_equal(check_factor(&sc, -0.5 * (sc.w0[29] + sc.w0[30]), TP_FACTOR_LLT), 30);
    assert_int_equal(tp_counter_get("hess.ldlt_fallback"), fb + 1);
    scene_free(&sc);
}

/* The fallback (factor.c, ldlt.c): where the lifts cannot make the sparse
 * part definite, MUMPS's LDL^T, with the exact count and the solve to
 * check_factor's residual bound (threshold pivoting: backward stable like
 * the completed LL^T). Three scenes: the random matrix with 30 negative
 * modes and no low-rank term; the stiffness-like one with 20 of its smooth
 * global modes below zero (19 in H: the gauge term lifts the roll, mode 0)
 * beside the gauge and lid-like terms (the LDL^T then factors A plus the
 * roll lift, and SMW takes out both terms and the lift); and the random
 * matrix with every diagonal entry set to zero, whose first pivot is 0: an
 * LDL^T without pivoting (CHOLMOD's simplicial, the fallback before
 * ldlt.c) stops there, with no count and no factor. Where the lifts do
 * succeed (one negative mode) there is no fallback. After a fallback at an
 * indefinite H, TP_FACTOR_LLT makes a single LL^T attempt (factor.c). */
static void test_fallback_ldlt(void **state)
{
    (void)state;
    for (int k = 0; k < 3; k++) {
        strip s;
        scene sc;
        scene_init(&sc, &s, 0, 0.05, k == 1 ? 0.02 : 1.0);
        const int m = k == 1 ? 20 : 30;
        if (k != 1) fill_blocks(sc.H, sc.seed, sc.noise);
        else scene_fill(&sc);
        double shift = -0.5 * (sc.w0[m - 1] + sc.w0[m]);
        if (k == 2) { /* zero diagonal: A's own spectrum decides, no shift */
            double *blk = tp_hess_blocks(sc.H);
            for (int v = 0; v < NV; v++) {
                int b = tp_hess_block_index(sc.H, v, v);
                for (int a = 0; a < 3; a++) blk[9 * b + 4 * a] = 0;
            }
            shift = 0;
        }
        long ld = tp_counter_get("hess.ldlt_fallback");
        if (k == 1) { /* two below zero (one in H): the lifts suffice */
            const double sh2 = -0.5 * (sc.w0[1] + sc.w0[2]);
            assert_true(check_factor(&sc, sh2, TP_FACTOR_LLT) >= 1);
            assert_int_equal(tp_counter_get("hess.ldlt_fallback"), ld);
        }
        const int ref = check_factor(&sc, shift, TP_FACTOR_LLT); /* the dense count, asserted */
        if (k == 1) assert_true(ref >= m - 1); /* the gauge term lifts at most one */
        if (k == 2) assert_true(ref > 0);
        assert_int_equal(tp_counter_get("hess.ldlt_fallback"), ld + 1);
        const long f0 = tp_counter_get("hess.factor"), l0 = tp_counter_get("hess.lift");
        assert_int_equal(check_factor(&sc, shift, TP_FACTOR_LDLT), ref); /* the LDL^T alone */
        assert_int_equal(check_factor(&sc, shift, TP_FACTOR_LLT), ref); /* one attempt, then the LDL^T */
        assert_int_equal(tp_counter_get("hess.ldlt_fallback"), ld + 2);
        assert_int_equal(tp_counter_get("hess.factor"), f0 + 2);
        assert_int_equal(tp_counter_get("hess.lift"), l0);
        scene_free(&sc);
    }
}

/* tp_hess_definite_at (linalg.h): true exactly for a definite factorization
 * at that shift with the roll lift alone, the one the continuation may use
 * in place of the point's (tube_ops.c, op_factored): not at another shift,
 * not for an indefinite H, an LDL^T, or a factorization that carries
 * coordinate lifts. */
static void test_definite_at(void **state)
{
    (void)state;
    strip s;
    scene sc;
    scene_init(&sc, &s, 0, 0.05, 0.02);
    scene_fill(&sc);
    const double scale = sc.w0[NF - 1], sh = 1e-8 * scale;
    tp_factor_info fi;
    assert_int_equal(tp_hess_factor(sc.H, sh, TP_FACTOR_LLT_ONLY, &fi), TP_OK);
    assert_true(fi.posdef);
    assert_true(tp_hess_definite_at(sc.H, sh));
    assert_false(tp_hess_definite_at(sc.H, 2 * sh));
    assert_int_equal(tp_hess_factor(sc.H, sh, TP_FACTOR_LDLT, &fi), TP_OK);
    assert_false(tp_hess_definite_at(sc.H, sh));
    /* two modes below zero: lifts or a fallback, never "definite" */
    const double neg = -0.5 * (sc.w0[1] + sc.w0[2]);
    const int modes[] = { TP_FACTOR_LLT, TP_FACTOR_LDLT, TP_FACTOR_LLT_ONLY, TP_FACTOR_LLT_TRY, TP_FACTOR_LLT_KEPT };
    for (int q = 0; q < 5; q++) {
        assert_int_equal(tp_hess_factor(sc.H, neg, modes[q], &fi), TP_OK);
        assert_false(tp_hess_definite_at(sc.H, neg));
    }
    /* definite again, but TP_FACTOR_LLT brings the lifts it remembered */
    assert_int_equal(tp_hess_factor(sc.H, sh, TP_FACTOR_LLT, &fi), TP_OK);
    assert_true(fi.posdef);
    assert_true(tp_counter_get("hess.lift") > 0);
    assert_false(tp_hess_definite_at(sc.H, sh));
    assert_int_equal(tp_hess_factor(sc.H, sh, TP_FACTOR_LLT_ONLY, &fi), TP_OK);
    assert_true(tp_hess_definite_at(sc.H, sh));
    scene_free(&sc);
}

/* TP_FACTOR_LLT_KEPT (factor.c): one attempt with the kept lifts, none
 * added. Where LL^T needs lifts (one negative mode of H past the roll's),
 * before any are kept it fails as TP_FACTOR_LLT_ONLY does (neg -1); once
 * TP_FACTOR_LLT has found them it completes at one LL^T, with the exact
 * count, adding no lift. */
static void test_llt_kept(void **state)
{
    (void)state;
    strip s;
    scene sc;
    scene_init(&sc, &s, 0, 0.05, 0.02);
    scene_fill(&sc);
    const double sh = -0.5 * (sc.w0[1] + sc.w0[2]);
    tp_factor_info fi;
    assert_int_equal(tp_hess_factor(sc.H, sh, TP_FACTOR_LLT_KEPT, &fi), TP_OK);
    assert_int_equal(fi.posdef, 0);
    assert_int_equal(fi.neg, -1);
    const int ref = check_factor(&sc, sh, TP_FACTOR_LLT); /* finds and keeps the lifts */
    assert_true(ref >= 1);
    long l0 = tp_counter_get("hess.lift");
    const long f0 = tp_counter_get("hess.factor");
    assert_int_equal(check_factor(&sc, sh, TP_FACTOR_LLT_KEPT), ref);
    assert_int_equal(tp_counter_get("hess.lift"), l0);
    assert_int_equal(tp_counter_get("hess.factor"), f0 + 1);
    scene_free(&sc);
}

/* tp_hess_memory (linalg.h): what get returns, set restores, and a second
 * Hessian given it factors with the same lifts and flags, hence the same
 * result to the bit (a resumed run's factorizations); values that do not
 * fit are refused and leave H as it was. */
static void test_memory_round_trip(void **state)
{
    (void)state;
    strip s, s2;
    scene a, b;
    scene_init(&a, &s, 0, 0.05, 0.02);
    scene_init(&b, &s2, 0, 0.05, 0.02);
    scene_fill(&a);
    scene_fill(&b);
    const double neg = -0.5 * (a.w0[1] + a.w0[2]);
    tp_factor_info fa, fb;
    assert_int_equal(tp_hess_factor(a.H, neg, TP_FACTOR_LLT, &fa), TP_OK); /* lifts kept */
    tp_hess_memory m, m2;
    tp_hess_memory_get(a.H, &m);
    assert_true(m.nlift > 0);
    assert_int_equal(tp_hess_memory_set(b.H, &m), TP_OK);
    tp_hess_memory_get(b.H, &m2);
    assert_memory_equal(&m, &m2, sizeof m);
    assert_int_equal(tp_hess_factor(a.H, neg, TP_FACTOR_LLT, &fa), TP_OK);
    assert_int_equal(tp_hess_factor(b.H, neg, TP_FACTOR_LLT, &fb), TP_OK);
    assert_int_equal(fa.neg, fb.neg);
    double xa[N3], xb[N3];
    assert_int_equal(tp_hess_solve(a.H, a.b, xa), TP_OK);
    assert_int_equal(tp_hess_solve(b.H, a.b, xb), TP_OK);
    assert_memory_equal(xa, xb, sizeof xa);
    tp_hess_memory bad = m;
    bad.base[0] = NF; /* past the last vertex */
    assert_int_equal(tp_hess_memory_set(b.H, &bad), TP_ERR_INPUT);
    bad = m;
    bad.base[0] = 1; /* not a vertex's first coordinate */
    assert_int_equal(tp_hess_memory_set(b.H, &bad), TP_ERR_INPUT);
    bad = m;
    bad.fell_back = 2;
    assert_int_equal(tp_hess_memory_set(b.H, &bad), TP_ERR_INPUT);
    tp_hess_memory_get(b.H, &m2);
    tp_hess_memory after;
    tp_hess_memory_get(a.H, &after);
    assert_memory_equal(&m2, &after, sizeof m2); /* b unchanged since it matched a */
    scene_free(&a);
    scene_free(&b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_roll_both_signs),
        cmocka_unit_test(test_random_negative),
        cmocka_unit_test(test_fallback_ldlt),
        cmocka_unit_test(test_definite_at),
        cmocka_unit_test(test_memory_round_trip),
        cmocka_unit_test(test_llt_kept),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
