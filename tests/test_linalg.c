/* test_linalg.c - the Hessian module against dense LAPACK references.
 *
 * The mesh is a small triangulated strip (ROWS x COLS vertices) built here,
 * with edges and hinges found by brute force: only nv, ne, edge, nh, hinge
 * are filled, which is all the pattern reads. Block values are random
 * (tu_rand), made symmetric positive definite by diagonal dominance, and
 * shifted to get a prescribed number of negative eigenvalues. Every result
 * is compared with the dense matrix on the free coordinates: LAPACKE dsyev
 * for eigenvalues and inertia, an explicit product for residuals.
 */
#include "testutil.h"

#include <lapacke.h>
#include <omp.h>
#include <string.h>
#include <unistd.h>

#include "core/core.h"
#include "linalg/hess_impl.h"
#include "mesh/mesh.h"

#define ROWS 3
#define COLS 8
#define EPS 2.220446049250313e-16

typedef struct {
    tp_mesh m;
    int edge[2 * 512], hinge[4 * 512];
} strip;

static int vid(int x, int y) { return x * ROWS + y; }

/* Triangulated strip; edges and hinges by brute force over triangle pairs. */
static void strip_build(strip *s)
{
    memset(s, 0, sizeof *s);
    int tri[3 * 256], nt = 0;
    for (int x = 0; x + 1 < COLS; x++)
        for (int y = 0; y + 1 < ROWS; y++) {
            int a = vid(x, y), b = vid(x + 1, y), c = vid(x, y + 1), d = vid(x + 1, y + 1);
            int t1[3] = { a, b, d }, t2[3] = { a, d, c };
            memcpy(tri + 3 * nt++, t1, sizeof t1);
            memcpy(tri + 3 * nt++, t2, sizeof t2);
        }
    int ne = 0, nh = 0;
    for (int t = 0; t < nt; t++)
        for (int q = 0; q < 3; q++) {
            int i = tri[3 * t + q], j = tri[3 * t + (q + 1) % 3];
            int lo = i < j ? i : j, hi = i < j ? j : i, dup = 0;
            for (int e = 0; e < ne; e++)
                dup |= s->edge[2 * e] == lo && s->edge[2 * e + 1] == hi;
            if (!dup) { s->edge[2 * ne] = lo; s->edge[2 * ne + 1] = hi; ne++; }
            for (int u = t + 1; u < nt; u++)
                for (int r = 0; r < 3; r++) {
                    int i2 = tri[3 * u + r], j2 = tri[3 * u + (r + 1) % 3];
                    if (i2 == j && j2 == i) {
                        int *h = s->hinge + 4 * nh++;
                        h[0] = i; h[1] = j;
                        h[2] = tri[3 * t + (q + 2) % 3];
                        h[3] = tri[3 * u + (r + 2) % 3];
                    }
                }
        }
    s->m.nv = ROWS * COLS;
    s->m.ne = ne;
    s->m.nh = nh;
    s->m.edge = s->edge;
    s->m.hinge = s->hinge;
}

/* Dense 3nv x 3nv matrix of the blocks (no low-rank part). */
static double *dense_blocks(tp_hess *H, int nv)
{
    int N = 3 * nv;
    double *D = calloc((size_t)N * N, sizeof *D);
    const double *B = tp_hess_blocks(H);
    for (int i = 0; i < nv; i++)
        for (int j = i; j < nv; j++) {
            int b = tp_hess_block_index(H, i, j);
            if (b < 0) continue;
            for (int a = 0; a < 3; a++)
                for (int c = 0; c < 3; c++) {
                    double v = B[9 * b + 3 * a + c];
                    if (i == j && c < a) continue; /* the diagonal block's upper half rules */
                    D[(3 * i + a) * N + 3 * j + c] = v;
                    D[(3 * j + c) * N + 3 * i + a] = v;
                }
        }
    return D;
}

/* Random symmetric blocks, diagonally dominant by `margin` (SPD). */
static void fill_random(tp_hess *H, int nv, uint64_t seed, double margin)
{
    uint64_t s = seed;
    int nb = tp_hess_nblocks(H);
    double *B = tp_hess_blocks(H);
    tp_hess_zero(H);
    for (int i = 0; i < nv; i++)
        for (int j = i; j < nv; j++) {
            int b = tp_hess_block_index(H, i, j);
            if (b < 0) continue;
            for (int a = 0; a < 3; a++)
                for (int c = 0; c < 3; c++) B[9 * b + 3 * a + c] = tu_rand(&s);
            if (i == j)
                for (int a = 0; a < 3; a++)
                    for (int c = 0; c < a; c++) B[9 * b + 3 * a + c] = B[9 * b + 3 * c + a];
        }
    (void)nb;
    int N = 3 * nv;
    double *D = dense_blocks(H, nv);
    for (int i = 0; i < nv; i++) {
        int b = tp_hess_block_index(H, i, i);
        for (int a = 0; a < 3; a++) {
            double sum = 0;
            for (int q = 0; q < N; q++)
                if (q != 3 * i + a) sum += fabs(D[(3 * i + a) * N + q]);
            B[9 * b + 4 * a] = sum + margin + 0.5 * fabs(tu_rand(&s));
        }
    }
    free(D);
}

typedef struct { const double *u; double c; } lowrank;

/* Dense n x n matrix on the free coordinates: blocks + shift I + low rank. */
static double *dense_free(tp_hess *H, int nv, double shift, const lowrank *lr, int r)
{
    int N = 3 * nv, n = tp_hess_n(H), fv = tp_hess_fixed_vertex(H);
    double *D = dense_blocks(H, nv), *F = calloc((size_t)n * n, sizeof *F);
    int *map = malloc((size_t)n * sizeof *map);
    for (int v = 0, k = 0; v < nv; v++)
        if (v != fv)
            for (int a = 0; a < 3; a++) map[k++] = 3 * v + a;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double v = D[map[i] * N + map[j]] + (i == j ? shift : 0);
            for (int q = 0; q < r; q++) v += lr[q].c * lr[q].u[map[i]] * lr[q].u[map[j]];
            F[i * n + j] = v;
        }
    free(D);
    free(map);
    return F;
}

/* Ascending eigenvalues (and row-major eigenvectors as rows if V). */
static void dense_eig(const double *F, int n, double *w, double *V)
{
    double *A = malloc((size_t)n * n * sizeof *A);
    memcpy(A, F, (size_t)n * n * sizeof *A);
    int info = LAPACKE_dsyev(LAPACK_COL_MAJOR, V ? 'V' : 'N', 'U', n, A, n, w);
    assert_int_equal(info, 0);
    if (V) /* column-major eigenvectors: column q is A[q n ..] */
        memcpy(V, A, (size_t)n * n * sizeof *A);
    free(A);
}

static int count_below(const double *w, int n, double t)
{
    int c = 0;
    for (int i = 0; i < n; i++) c += w[i] < t;
    return c;
}

/* Free-coordinate vector to full coordinates (fixed vertex set to `fill`). */
static void to_full(tp_hess *H, int nv, const double *f, double *full, double fill)
{
    int fv = tp_hess_fixed_vertex(H);
    for (int v = 0, k = 0; v < nv; v++)
        for (int a = 0; a < 3; a++) full[3 * v + a] = v == fv ? fill : f[k++];
}

/* ||F x_f - b_f|| / ||b_f|| on the free coordinates, x and b full. */
static double rel_residual(tp_hess *H, int nv, const double *F, const double *x, const double *b)
{
    int n = tp_hess_n(H), fv = tp_hess_fixed_vertex(H);
    double *xf = malloc((size_t)n * sizeof *xf), *bf = malloc((size_t)n * sizeof *bf);
    for (int v = 0, k = 0; v < nv; v++)
        if (v != fv)
            for (int a = 0; a < 3; a++, k++) { xf[k] = x[3 * v + a]; bf[k] = b[3 * v + a]; }
    double rr = 0, bb = 0;
    for (int i = 0; i < n; i++) {
        double s = -bf[i];
        for (int j = 0; j < n; j++) s += F[i * n + j] * xf[j];
        rr += s * s;
        bb += bf[i] * bf[i];
    }
    free(xf);
    free(bf);
    return sqrt(rr / bb);
}

static void random_vec(double *x, int n, uint64_t seed)
{
    uint64_t s = seed;
    for (int i = 0; i < n; i++) x[i] = tu_rand(&s);
}

/* ---------------------------------------------------------------------- */

static void test_pattern(void **state)
{
    (void)state;
    strip s;
    strip_build(&s);
    int nv = s.m.nv;
    tp_hess *H = tp_hess_create(&s.m, 4, 0);
    assert_non_null(H);
    assert_int_equal(tp_hess_n(H), 3 * nv - 3);
    assert_int_equal(tp_hess_fixed_vertex(H), 4);
    char want[ROWS * COLS][ROWS * COLS];
    memset(want, 0, sizeof want);
    for (int v = 0; v < nv; v++) want[v][v] = 1;
    for (int e = 0; e < s.m.ne; e++) want[s.edge[2 * e]][s.edge[2 * e + 1]] = 1;
    for (int h = 0; h < s.m.nh; h++) {
        int k = s.hinge[4 * h + 2], l = s.hinge[4 * h + 3];
        want[k < l ? k : l][k < l ? l : k] = 1;
    }
    int count = 0, seen[1024] = { 0 };
    for (int i = 0; i < nv; i++)
        for (int j = 0; j < nv; j++) {
            int b = tp_hess_block_index(H, i, j);
            if (j < i) { assert_int_equal(b, -1); continue; }
            assert_int_equal(b >= 0, want[i][j]);
            if (b >= 0) { count++; assert_int_equal(seen[b]++, 0); }
        }
    assert_int_equal(count, tp_hess_nblocks(H));
    /* block-row CSR: indices increase along a row and from row to row */
    int last = -1;
    for (int i = 0; i < nv; i++)
        for (int j = i; j < nv; j++) {
            int b = tp_hess_block_index(H, i, j);
            if (b >= 0) { assert_true(b > last); last = b; }
        }
    assert_int_equal(tp_hess_block_index(H, 0, nv), -1);
    tp_hess_free(&H);
    assert_null(H);
    assert_null(tp_hess_create(&s.m, nv, 0)); /* fixed vertex out of range */
}

static void test_matvec(void **state)
{
    (void)state;
    strip s;
    strip_build(&s);
    int nv = s.m.nv, N = 3 * nv;
    tp_hess *H = tp_hess_create(&s.m, 7, 2);
    fill_random(H, nv, 11, 1.0);
    double u0[3 * ROWS * COLS], u1[3 * ROWS * COLS], x[3 * ROWS * COLS], y[3 * ROWS * COLS];
    random_vec(u0, N, 3);
    random_vec(u1, N, 5);
    random_vec(x, N, 7);
    assert_int_equal(tp_hess_add_lowrank(H, u0, 0.7, 0), TP_OK);
    assert_int_equal(tp_hess_add_lowrank(H, u1, 2.5, 1), TP_OK);
    assert_int_equal(tp_hess_add_lowrank(H, u1, 1.0, 0), TP_ERR_INTERNAL); /* max_rank */
    assert_int_equal(tp_hess_rank(H), 2);
    tp_hess_matvec(H, x, y);
    double *D = dense_blocks(H, nv);
    for (int i = 0; i < N; i++) {
        double ref = 0, mag = 0;
        for (int j = 0; j < N; j++) {
            double t = (D[i * N + j] + 0.7 * u0[i] * u0[j] + 2.5 * u1[i] * u1[j]) * x[j];
            ref += t;
            mag += fabs(t);
        }
        /* both sides sum the same products in different orders: each is
         * within N eps sum|terms| of the exact value */
        assert_close(y[i], ref, 2 * N * EPS * mag);
    }
    free(D);
    tp_hess_free(&H);
}

/* SPD sparse part, with and without low-rank terms, both factor modes. */
static void test_solve(void **state)
{
    (void)state;
    strip s;
    strip_build(&s);
    int nv = s.m.nv, N = 3 * nv, n = N - 3;
    tp_hess *H = tp_hess_create(&s.m, 5, 2);
    fill_random(H, nv, 21, 1.0);
    double u0[3 * ROWS * COLS], u1[3 * ROWS * COLS], b[3 * ROWS * COLS], x[3 * ROWS * COLS],
        x2[3 * ROWS * COLS], w[3 * ROWS * COLS];
    random_vec(u0, N, 31);
    random_vec(u1, N, 37);
    random_vec(b, N, 41);
    double shift = 0.3;
    for (int r = 0; r <= 2; r++) {
        if (r == 1) tp_hess_add_lowrank(H, u0, 3.0, 0);
        if (r == 2) tp_hess_add_lowrank(H, u1, 0.05, 0);
        lowrank lr[2] = { { u0, 3.0 }, { u1, 0.05 } };
        double *F = dense_free(H, nv, shift, lr, r);
        dense_eig(F, n, w, NULL);
        double cond = w[n - 1] / w[0];
        /* diagonal dominance keeps cond small; a backward-stable solve
         * leaves ||r|| <~ c n eps ||H|| ||x|| <= c n eps cond ||b||, i.e.
         * about 1e-13 ||b|| here */
        assert_true(w[0] > 0 && cond < 200);
        for (int mode = 0; mode < 2; mode++) {
            tp_factor_info fi;
            assert_int_equal(tp_hess_factor(H, shift, mode, &fi), TP_OK);
            assert_int_equal(fi.posdef, 1);
            assert_int_equal(fi.neg, 0);
            assert_int_equal(fi.minor, n);
            assert_true(fi.nnzL > 0);
            assert_int_equal(tp_hess_solve(H, b, x), TP_OK);
            double rr = rel_residual(H, nv, F, x, b);
            assert_true(rr < 1e-12);
            for (int a = 0; a < 3; a++) assert_true(x[3 * 5 + a] == 0.0);
            /* the fixed vertex's entries of b are ignored; x may alias b */
            memcpy(x2, b, sizeof b);
            x2[15] = 1e30; x2[16] = -7; x2[17] = NAN;
            assert_int_equal(tp_hess_solve(H, x2, x2), TP_OK);
            assert_memory_equal(x, x2, sizeof x);
        }
        free(F);
    }
    assert_true(tp_counter_get("hess.nnzL") > 0);
    tp_hess_free(&H);
}

/* Sparse part with m negative eigenvalues: LDL^T and the lifted LL^T count
 * them, the Cholesky-only LL^T fails. */
static void test_inertia(void **state)
{
    (void)state;
    strip s;
    strip_build(&s);
    int nv = s.m.nv, N = 3 * nv, n = N - 3;
    tp_hess *H = tp_hess_create(&s.m, 0, 0);
    fill_random(H, nv, 51, 0.2);
    double *F = dense_free(H, nv, 0, NULL, 0), w[3 * ROWS * COLS];
    dense_eig(F, n, w, NULL);
    double b[3 * ROWS * COLS], x[3 * ROWS * COLS];
    random_vec(b, N, 53);
    int ms[] = { 0, 1, 3, 7, 20 };
    for (int t = 0; t < 5; t++) {
        int m = ms[t];
        double shift = m == 0 ? 0.5 * w[0] : -0.5 * (w[m - 1] + w[m]);
        tp_factor_info fi;
        assert_int_equal(tp_hess_factor(H, shift, TP_FACTOR_LDLT, &fi), TP_OK);
        assert_int_equal(fi.neg, m);
        assert_int_equal(fi.posdef, m == 0);
        /* an indefinite LDL^T still solves: the residual bound is the same
         * with cond = max|w + shift| / min|w + shift| (checked below) */
        double *Fs = dense_free(H, nv, shift, NULL, 0), ws[3 * ROWS * COLS];
        dense_eig(Fs, n, ws, NULL);
        double lo = INFINITY;
        for (int i = 0; i < n; i++) lo = fmin(lo, fabs(ws[i]));
        double cond = fmax(fabs(ws[0]), fabs(ws[n - 1])) / lo;
        assert_int_equal(tp_hess_solve(H, b, x), TP_OK);
        assert_true(rel_residual(H, nv, Fs, x, b) < 1e-14 * cond + 1e-13);
        /* the Cholesky-only test fails and says no more */
        assert_int_equal(tp_hess_factor(H, shift, TP_FACTOR_LLT_ONLY, &fi), TP_OK);
        assert_int_equal(fi.posdef, m == 0);
        assert_int_equal(fi.neg, m == 0 ? 0 : -1);
        if (m > 0) {
            assert_true(fi.minor >= 0 && fi.minor < n);
            assert_int_equal(tp_hess_solve(H, b, x), TP_ERR_NUMERIC);
        }
        /* the lifted LL^T (factor.c) counts exactly and solves, with LDL^T as
         * the last resort once m exceeds the lifts one factorization may
         * add; same residual bound as above */
        assert_int_equal(tp_hess_factor(H, shift, TP_FACTOR_LLT, &fi), TP_OK);
        assert_int_equal(fi.posdef, m == 0);
        assert_int_equal(fi.neg, m);
        assert_int_equal(tp_hess_solve(H, b, x), TP_OK);
        assert_true(rel_residual(H, nv, Fs, x, b) < 1e-14 * cond + 1e-13);
        free(Fs);
    }
    free(F);
    tp_hess_free(&H);
}

/* Haynsworth: the sparse part indefinite, the full matrix definite or not. */
static void test_inertia_lowrank(void **state)
{
    (void)state;
    strip s;
    strip_build(&s);
    int nv = s.m.nv, N = 3 * nv, n = N - 3;
    tp_hess *H = tp_hess_create(&s.m, 9, 2);
    fill_random(H, nv, 61, 0.2);
    double *F0 = dense_free(H, nv, 0, NULL, 0), w0[3 * ROWS * COLS];
    double *V = malloc((size_t)n * n * sizeof *V);
    dense_eig(F0, n, w0, V);
    double b[3 * ROWS * COLS], x[3 * ROWS * COLS], u0[3 * ROWS * COLS], u1[3 * ROWS * COLS];
    random_vec(b, N, 63);

    /* (a) one negative eigenvalue lifted by c v v^T along its eigenvector */
    double shift = -0.5 * (w0[0] + w0[1]);
    to_full(H, nv, V, u0, 0.37); /* fixed-vertex entries must be ignored */
    double c0 = 2 * fabs(w0[0] + shift) + 1;
    assert_int_equal(tp_hess_add_lowrank(H, u0, c0, 0), TP_OK);
    long fb0 = tp_counter_get("hess.ldlt_fallback"), lf0 = tp_counter_get("hess.lift");
    tp_factor_info fi;
    assert_int_equal(tp_hess_factor(H, shift, TP_FACTOR_LLT, &fi), TP_OK);
    /* A's one negative eigenvalue is lifted, not handed to LDL^T */
    assert_int_equal(tp_counter_get("hess.ldlt_fallback"), fb0);
    assert_int_equal(tp_counter_get("hess.lift"), lf0 + 1);
    assert_int_equal(fi.posdef, 1);
    assert_int_equal(fi.neg, 0);
    lowrank lr[2] = { { u0, c0 }, { u1, 0 } };
    double *F = dense_free(H, nv, shift, lr, 1), w[3 * ROWS * COLS];
    dense_eig(F, n, w, NULL);
    assert_true(w[0] > 0);
    assert_int_equal(tp_hess_solve(H, b, x), TP_OK);
    assert_true(rel_residual(H, nv, F, x, b) < 1e-12);
    assert_int_equal(tp_hess_factor(H, shift, TP_FACTOR_LDLT, &fi), TP_OK);
    assert_int_equal(fi.posdef, 1);
    assert_int_equal(fi.neg, 0);
    free(F);

    /* (b) four negative eigenvalues, two rank-one terms leaning on the two
     * lowest eigenvectors with strengths c and c/20: as c grows the count
     * goes 4, 3, 2 (interlacing: a rank-2 term lifts at most two) */
    shift = -0.5 * (w0[3] + w0[4]);
    double rv[3 * ROWS * COLS];
    random_vec(rv, n, 65);
    for (int i = 0; i < n; i++) rv[i] = V[i] + 0.2 * rv[i];
    to_full(H, nv, rv, u0, 0.1);
    random_vec(rv, n, 67);
    for (int i = 0; i < n; i++) rv[i] = V[n + i] + 0.2 * rv[i];
    to_full(H, nv, rv, u1, -0.2);
    double cs[] = { 1e-4, 0.3, 3, 30, 300 };
    int seen[5] = { 0 };
    for (int t = 0; t < 5; t++) {
        tp_hess_zero(H);
        fill_random(H, nv, 61, 0.2);
        tp_hess_add_lowrank(H, u0, cs[t], 0);
        tp_hess_add_lowrank(H, u1, cs[t] / 20, 1);
        lowrank l2[2] = { { u0, cs[t] }, { u1, cs[t] / 20 } };
        F = dense_free(H, nv, shift, l2, 2);
        dense_eig(F, n, w, NULL);
        int ref = count_below(w, n, 0);
        /* the dense spectrum must stay clear of 0 for the count to be sharp */
        for (int i = 0; i < n; i++) assert_true(fabs(w[i]) > 1e-6);
        for (int mode = 0; mode < 2; mode++) {
            assert_int_equal(tp_hess_factor(H, shift, mode, &fi), TP_OK);
            assert_int_equal(fi.neg, ref);
            assert_int_equal(fi.posdef, ref == 0);
            assert_int_equal(tp_hess_solve(H, b, x), TP_OK);
            double lo = INFINITY;
            for (int i = 0; i < n; i++) lo = fmin(lo, fabs(w[i]));
            double cond = fmax(fabs(w[0]), fabs(w[n - 1])) / lo;
            assert_true(rel_residual(H, nv, F, x, b) < 1e-14 * cond + 1e-13);
        }
        if (ref >= 2 && ref <= 4) seen[ref] = 1;
        free(F);
    }
    assert_true(seen[2] && seen[3] && seen[4]);
    free(F0);
    free(V);
    tp_hess_free(&H);
}

static void check_pairs(tp_hess *H, int nv, const double *F, const double *ev, const double *V,
                        int nc, const double *ref, int k)
{
    int N = 3 * nv, n = N - 3, fv = tp_hess_fixed_vertex(H);
    assert_int_equal(nc, k);
    double hn = 0;
    for (int i = 0; i < n * n; i++) hn = fmax(hn, fabs(F[i]));
    for (int q = 0; q < k; q++) {
        /* ARPACK at tol = eps: eigenvalues to ~1e-14 relative; 1e-8 is the
         * accuracy the stability analysis needs */
        assert_rel(ev[q], ref[q], 1e-8);
        const double *v = V + (size_t)N * q;
        for (int a = 0; a < 3; a++) assert_true(v[3 * fv + a] == 0.0);
        double nn = 0, rr = 0;
        double vf[3 * ROWS * COLS];
        for (int u = 0, j = 0; u < nv; u++)
            if (u != fv)
                for (int a = 0; a < 3; a++) vf[j++] = v[3 * u + a];
        for (int i = 0; i < n; i++) {
            double t = -ev[q] * vf[i];
            for (int j = 0; j < n; j++) t += F[i * n + j] * vf[j];
            rr += t * t;
            nn += vf[i] * vf[i];
        }
        assert_close(nn, 1.0, 1e-12);
        assert_true(sqrt(rr) < 1e-8 * hn * n);
    }
}

/* A zero (or soft) mode of the sparse part lifted by a gauge term, next to
 * an ordinary low-rank term: plain SMW would cancel terms of size
 * 1/lambda_min(A); the roll lift (every mode, factor.c) must keep the
 * residual at round-off without deflation or refinement, the inertia exact,
 * and the eigen-solver must see the physical spectrum. */
static void test_gauge_nearsingular(void **state)
{
    (void)state;
    strip s;
    strip_build(&s);
    int nv = s.m.nv, N = 3 * nv, n = N - 3, k = 4;
    tp_hess *H = tp_hess_create(&s.m, 2, 2);
    fill_random(H, nv, 71, 0.5);
    double *F0 = dense_free(H, nv, 0, NULL, 0), w0[3 * ROWS * COLS];
    double *V = malloc((size_t)n * n * sizeof *V);
    dense_eig(F0, n, w0, V);
    double u[3 * ROWS * COLS], u2[3 * ROWS * COLS], b[3 * ROWS * COLS], x[3 * ROWS * COLS],
        w[3 * ROWS * COLS], ev[4], vec[4 * 3 * ROWS * COLS];
    to_full(H, nv, V, u, 0);
    /* u2 orthogonal to the gauge vector on the free coordinates keeps the
     * gauge vector an exact eigenvector of the full matrix */
    random_vec(w, n, 75);
    double d = 0;
    for (int i = 0; i < n; i++) d += w[i] * V[i];
    for (int i = 0; i < n; i++) w[i] -= d * V[i];
    to_full(H, nv, w, u2, 0.5);
    random_vec(b, N, 73);
    double scale = w0[n - 1];
    /* lambda_min(A) = 0 up to round-off, 1e-9 and 1e-5 of the scale */
    double offs[] = { 0, 1e-9, -1e-9, 1e-5 };
    for (int t = 0; t < 4; t++) {
        double shift = -w0[0] + offs[t] * scale;
        tp_hess_zero(H);
        fill_random(H, nv, 71, 0.5);
        tp_hess_add_lowrank(H, u, 1.0, 1);
        tp_hess_add_lowrank(H, u2, 0.01, 0);
        lowrank lr[2] = { { u, 1.0 }, { u2, 0.01 } };
        double *F = dense_free(H, nv, shift, lr, 2);
        dense_eig(F, n, w, NULL);
        assert_true(w[0] > 0.1 && w[n - 1] / w[0] < 1e3);
        for (int mode = 0; mode < 3; mode++) {
            long d0 = tp_counter_get("hess.smw_deflate"), r0 = tp_counter_get("hess.refine");
            tp_factor_info fi;
            assert_int_equal(tp_hess_factor(H, shift, mode, &fi), TP_OK);
            /* A itself is indefinite for offs <= 0 (0: its sign is round-off);
             * the roll lift makes A + K > 0 in every mode */
            assert_int_equal(fi.posdef, 1);
            assert_int_equal(fi.neg, 0);
            /* every mode pins the roll (factor.c): nothing near-null is left
             * to deflate, and the solve needs no refinement */
            assert_int_equal(tp_counter_get("hess.smw_deflate"), d0);
            assert_int_equal(tp_hess_solve(H, b, x), TP_OK);
            /* the full matrix is well conditioned (cond < 1e3): a stable
             * solve leaves ~1e-14; plain SMW lost 1e-2 here */
            assert_true(rel_residual(H, nv, F, x, b) < 1e-12);
            assert_int_equal(tp_counter_get("hess.refine"), r0);
        }
        /* the gauge mode is deflated: the reference is the dense spectrum
         * with the gauge eigenvalue pushed out of the way (+1e3 v v^T) */
        double *G = dense_free(H, nv, shift, lr, 2), wg[3 * ROWS * COLS];
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) G[i * n + j] += 1e3 * V[i] * V[j];
        dense_eig(G, n, wg, NULL);
        double *Gs = dense_free(H, nv, shift, lr, 2);
        tp_eig_opts o = { k, 0.5 * wg[0], 0, 0, 0 };
        /* the eigen-solver factors H - sigma I itself; shift folds into sigma */
        o.sigma -= shift;
        int nc = tp_eigs_smallest(H, &o, NULL, 0, NULL, ev, vec);
        for (int q = 0; q < k; q++) ev[q] += shift;
        check_pairs(H, nv, Gs, ev, vec, nc, wg, k);
        free(G);
        free(Gs);
        free(F);
    }
    /* a second term that also leans on the zero mode */
    random_vec(u2, N, 77);
    tp_hess_zero(H);
    fill_random(H, nv, 71, 0.5);
    tp_hess_add_lowrank(H, u, 1.0, 1);
    tp_hess_add_lowrank(H, u2, 0.01, 0);
    lowrank lr2[2] = { { u, 1.0 }, { u2, 0.01 } };
    double *F = dense_free(H, nv, -w0[0], lr2, 2);
    dense_eig(F, n, w, NULL);
    assert_true(w[0] > 1e-3 && w[n - 1] / w[0] < 1e5);
    tp_factor_info fi;
    assert_int_equal(tp_hess_factor(H, -w0[0], TP_FACTOR_LDLT, &fi), TP_OK);
    assert_int_equal(fi.neg, 0);
    assert_int_equal(tp_hess_solve(H, b, x), TP_OK);
    assert_true(rel_residual(H, nv, F, x, b) < 1e-12);
    free(F);
    free(F0);
    free(V);
    tp_hess_free(&H);
}

static void test_failures(void **state)
{
    (void)state;
    strip s;
    strip_build(&s);
    int nv = s.m.nv, N = 3 * nv;
    tp_hess *H = tp_hess_create(&s.m, 0, 1);
    double b[3 * ROWS * COLS], x[3 * ROWS * COLS];
    random_vec(b, N, 81);
    /* a vertex with no coupling at all: an exact zero pivot */
    fill_random(H, nv, 83, 1.0);
    double *B = tp_hess_blocks(H);
    for (int j = 0; j < nv; j++) {
        int i = 6;
        int bij = tp_hess_block_index(H, i < j ? i : j, i < j ? j : i);
        if (bij >= 0) memset(B + 9 * bij, 0, 9 * sizeof *B);
    }
    tp_factor_info fi;
    assert_int_equal(tp_hess_factor(H, 0, TP_FACTOR_LDLT, &fi), TP_OK);
    assert_int_equal(fi.posdef, 0);
    assert_int_equal(fi.neg, -1);
    assert_int_equal(tp_hess_solve(H, b, x), TP_ERR_NUMERIC);
    assert_int_equal(tp_hess_factor(H, 0, TP_FACTOR_LLT, &fi), TP_OK);
    assert_int_equal(fi.posdef, 0);
    /* a NaN anywhere is an error, never a silent "indefinite" */
    fill_random(H, nv, 83, 1.0);
    B[9 * tp_hess_block_index(H, 3, 4) + 5] = NAN;
    tp_error_clear();
    for (int mode = 0; mode < 2; mode++) {
        assert_int_equal(tp_hess_factor(H, 0, mode, &fi), TP_ERR_NUMERIC);
        assert_int_equal(fi.posdef, 0);
        assert_true(strlen(tp_error_msg()) > 0);
        assert_int_equal(tp_hess_solve(H, b, x), TP_ERR_NUMERIC);
    }
    assert_int_equal(tp_hess_factor(H, 0, 7, &fi), TP_ERR_INPUT);
    assert_int_equal(tp_hess_add_lowrank(H, b, -1.0, 0), TP_ERR_INPUT);
    tp_hess_free(&H);
}

/* The bordered system solved whole (bordered.c) against a dense LU of the
 * same (n+1) x (n+1) matrix on the free coordinates, with a low-rank term:
 * once with H regular, once with H + shift I exactly singular (shift = minus
 * an eigenvalue: the case of a fold), where the bordered matrix is regular.
 * Both agree to the conditioning of the bordered matrix (cond < 1e4 here):
 * 1e-9 relative. Each twice: with UMFPACK's own order, then, once the LL^T
 * is analysed, with its order and the symmetric strategy; the last
 * factorization's values (an LL^T's, then an LDL^T's), released during the
 * LU, come back the same bit for bit; a failed LL^T's are released for
 * good. */
static void test_bordered_solve(void **state)
{
    (void)state;
    strip s;
    strip_build(&s);
    int nv = s.m.nv, N = 3 * nv, n = N - 3;
    tp_hess *H = tp_hess_create(&s.m, 5, 2);
    fill_random(H, nv, 41, 0.3);
    double u0[3 * ROWS * COLS];
    random_vec(u0, N, 43);
    tp_hess_add_lowrank(H, u0, 0.7, 0);
    lowrank lr[1] = { { u0, 0.7 } };
    double *F0 = dense_free(H, nv, 0, lr, 1), w[3 * ROWS * COLS];
    dense_eig(F0, n, w, NULL);
    double col[3 * ROWS * COLS], row[3 * ROWS * COLS], rhs[3 * ROWS * COLS], x[3 * ROWS * COLS];
    random_vec(col, N, 45);
    random_vec(row, N, 47);
    random_vec(rhs, N, 49);
    const double shifts[2] = { 0.1, -w[2] };
    for (int t = 0; t < 8; t++) {
        if (t == 2 || t == 4) { /* the LL^T analysed: the LU takes its order (bordered.c); then MUMPS's LDL^T */
            tp_factor_info fi;
            assert_int_equal(tp_hess_factor(H, 0.1, t == 2 ? TP_FACTOR_LLT : TP_FACTOR_LDLT, &fi), TP_OK);
            assert_true(H->L && H->L->Perm && H->mode == (t == 2 ? TP_FACTOR_LLT : TP_FACTOR_LDLT));
        }
        if (t == 6) { /* a failed LL^T in place (negative definite): its values go, nothing comes back */
            tp_factor_info fi;
            assert_int_equal(tp_hess_factor(H, -w[n - 1] - 1.0, TP_FACTOR_LLT_ONLY, &fi), TP_OK);
            assert_false(fi.posdef);
        }
        const long rf0 = tp_counter_get("hess.released_failed");
        double *F = dense_free(H, nv, shifts[t % 2], lr, 1);
        int m = n + 1, fv = tp_hess_fixed_vertex(H), *map = malloc(sizeof(int) * n);
        for (int v = 0, k = 0; v < nv; v++)
            if (v != fv)
                for (int a = 0; a < 3; a++) map[k++] = 3 * v + a;
        double *B = calloc((size_t)m * m, sizeof *B), *r = calloc((size_t)m, sizeof *r);
        for (int i = 0; i < n; i++) {
            for (int j = 0; j < n; j++) B[i * m + j] = F[i * n + j];
            B[i * m + n] = col[map[i]];
            B[n * m + i] = row[map[i]];
            r[i] = rhs[map[i]];
        }
        B[n * m + n] = 0.3;
        r[n] = 0.7;
        lapack_int *ipiv = malloc(sizeof *ipiv * (size_t)m);
        assert_int_equal(LAPACKE_dgesv(LAPACK_ROW_MAJOR, m, 1, B, m, ipiv, r, 1), 0);
        double xl, y0[3 * ROWS * COLS], y1[3 * ROWS * COLS];
        const long s0 = tp_counter_get("hess.suspended");
        if (t >= 2 && t < 6) assert_int_equal(tp_hess_solve(H, rhs, y0), TP_OK);
        assert_int_equal(tp_hess_bordered_solve(H, shifts[t % 2], col, row, 0.3, rhs, 0.7, x, &xl), TP_OK);
        if (t >= 6) assert_int_equal(tp_counter_get("hess.released_failed"), rf0 + (t == 6));
        if (t >= 2 && t < 6) { /* the LL^T released during the LU and refactored: the same solves, bit for bit */
            assert_int_equal(tp_counter_get("hess.suspended"), s0 + 1);
            assert_int_equal(tp_hess_solve(H, rhs, y1), TP_OK);
            assert_memory_equal(y0, y1, sizeof(double) * N);
        }
        double scale = fabs(r[n]);
        for (int i = 0; i < n; i++) scale = fmax(scale, fabs(r[i]));
        for (int i = 0; i < n; i++) assert_close(x[map[i]], r[i], 1e-9 * scale);
        assert_close(xl, r[n], 1e-9 * scale);
        for (int a = 0; a < 3; a++) assert_true(x[3 * fv + a] == 0);
        free(F); free(map); free(B); free(r); free(ipiv);
    }
    free(F0);
    tp_hess_free(&H);
}

static void test_eigs(void **state)
{
    (void)state;
    strip s;
    strip_build(&s);
    int nv = s.m.nv, N = 3 * nv, n = N - 3, k = 4;
    tp_hess *H = tp_hess_create(&s.m, 3, 2);
    fill_random(H, nv, 91, 0.3);
    double u0[3 * ROWS * COLS];
    random_vec(u0, N, 93);
    tp_hess_add_lowrank(H, u0, 0.4, 0);
    lowrank lr[2] = { { u0, 0.4 }, { NULL, 0 } };
    double *F = dense_free(H, nv, 0, lr, 1), w[3 * ROWS * COLS];
    double *V = malloc((size_t)n * n * sizeof *V);
    dense_eig(F, n, w, V);
    double ev[8], *vec = malloc((size_t)N * 8 * sizeof *vec);
    long opx0 = tp_counter_get("eigs.opx");
    tp_eig_opts o = { k, w[0] - 0.5, 0, 0, 0 };
    int nc = tp_eigs_smallest(H, &o, NULL, 0, NULL, ev, vec);
    check_pairs(H, nv, F, ev, vec, nc, w, k);
    long opx_cold = tp_counter_get("eigs.opx") - opx0;
    assert_true(opx_cold > 0);

    /* deflating the lowest eigenvector removes exactly that eigenvalue */
    double defl[3 * ROWS * COLS];
    to_full(H, nv, V, defl, 0);
    for (int i = 0; i < N; i++) defl[i] *= 3.0; /* orthonormalised inside */
    nc = tp_eigs_smallest(H, &o, defl, 1, NULL, ev, vec);
    check_pairs(H, nv, F, ev, vec, nc, w + 1, k);
    for (int q = 0; q < k; q++) assert_true(fabs(ev[q] - w[0]) > 1e-3 * fabs(w[0]) + 1e-6);

    /* warm start from the previous lowest mode */
    to_full(H, nv, V, defl, 0);
    opx0 = tp_counter_get("eigs.opx");
    nc = tp_eigs_smallest(H, &o, NULL, 0, defl, ev, vec);
    check_pairs(H, nv, F, ev, vec, nc, w, k);
    assert_true(tp_counter_get("eigs.opx") > opx0);

    /* sigma inside the spectrum (an indefinite H - sigma I, as on an
     * unstable branch with sigma a tiny shift): ARPACK alone would return the
     * k eigenvalues nearest sigma, w[3..8], missing the lowest; sigma is
     * lowered below the spectrum first, so the k smallest come back. */
    tp_eig_opts o2 = { k, 0.5 * (w[5] + w[6]), 0, 0, 0 };
    long low0 = tp_counter_get("eigs.sigma_lowered");
    nc = tp_eigs_smallest(H, &o2, NULL, 0, NULL, ev, vec);
    check_pairs(H, nv, F, ev, vec, nc, w, k);
    assert_true(tp_counter_get("eigs.sigma_lowered") > low0);
    assert_int_equal(tp_counter_get("eigs.calls") >= 4, 1);

    /* one restart is not enough for all four: the count says so */
    tp_eig_opts o3 = { k, w[0] - 0.5, 0, 1, 9 };
    nc = tp_eigs_smallest(H, &o3, NULL, 0, NULL, ev, vec);
    assert_true(nc >= 0 && nc < k);
    tp_eig_opts o4 = { n, w[0] - 0.5, 0, 0, 0 };
    assert_int_equal(tp_eigs_smallest(H, &o4, NULL, 0, NULL, ev, vec), -TP_ERR_INPUT);
    free(F);
    free(V);
    free(vec);
    tp_hess_free(&H);
}

/* The flip (flip.c) against the dense spectrum. K = H + shift I with three
 * negative eigenvalues (shift from the dense ones, beside an ordinary
 * low-rank term): with k = 5 the three are flipped, P is definite by the
 * factorization's inertia, and P's whole spectrum (dense, from the terms H
 * now holds) is K's with mu_i -> |mu_i| + |shift| for the three, to the
 * eigenvectors' accuracy (ARPACK at tol = eps: 1e-10 relative). Its solve
 * is P's. With k = 2 one negative eigenvalue is left: P is not definite
 * and its inertia says exactly one. */
static void test_flip(void **state)
{
    (void)state;
    strip s;
    strip_build(&s);
    int nv = s.m.nv, N = 3 * nv, n = N - 3;
    for (int k = 5; k >= 2; k -= 3) {
        tp_hess *H = tp_hess_create(&s.m, 6, 1 + k);
        fill_random(H, nv, 111, 0.3);
        double u0[3 * ROWS * COLS];
        random_vec(u0, N, 113);
        assert_int_equal(tp_hess_add_lowrank(H, u0, 0.4, 0), TP_OK);
        lowrank lr[8] = { { u0, 0.4 } };
        double *F = dense_free(H, nv, 0, lr, 1), w[3 * ROWS * COLS], want[3 * ROWS * COLS];
        dense_eig(F, n, w, NULL);
        const double shift = -0.5 * (w[2] + w[3]);
        for (int i = 0; i < n; i++) {
            double mu = w[i] + shift;
            want[i] = mu < 0 ? -mu + fabs(shift) : mu;
        }
        double ev[5], *V = malloc(sizeof(double) * N * 5);
        int nflip;
        tp_factor_info fi;
        long short0 = tp_counter_get("flip.short");
        assert_int_equal(tp_hess_flip(H, shift, k, 0, NULL, ev, V, &nflip, &fi), k);
        for (int i = 0; i < k; i++) assert_rel(ev[i], w[i], 1e-10);
        assert_int_equal(tp_hess_rank(H), 1 + (k < 3 ? k : 3));
        assert_int_equal(nflip, k < 3 ? k : 3);
        for (int r = 1; r <= nflip; r++) lr[r].u = tp_hess_lowrank(H, r, &lr[r].c, NULL);
        double *P = dense_free(H, nv, shift, lr, 1 + nflip), wp[3 * ROWS * COLS];
        dense_eig(P, n, wp, NULL);
        if (k == 5) {
            assert_int_equal(fi.posdef, 1);
            assert_int_equal(tp_counter_get("flip.short"), short0);
            /* sort want ascending, then compare with P's spectrum */
            for (int a = 1; a < n; a++)
                for (int b = a; b > 0 && want[b] < want[b - 1]; b--) {
                    double t = want[b]; want[b] = want[b - 1]; want[b - 1] = t;
                }
            for (int i = 0; i < n; i++) assert_close(wp[i], want[i], 1e-10 * fabs(w[n - 1]));
            double b[3 * ROWS * COLS], x[3 * ROWS * COLS];
            random_vec(b, N, 115);
            assert_int_equal(tp_hess_solve(H, b, x), TP_OK);
            assert_true(rel_residual(H, nv, P, x, b) < 1e-12);
        } else {
            assert_int_equal(fi.posdef, 0);
            assert_int_equal(fi.neg, 1);
            assert_int_equal(count_below(wp, n, 0), 1);
            assert_int_equal(tp_counter_get("flip.short"), short0 + 1);
        }
        free(P);
        free(F);
        free(V);
        tp_hess_free(&H);
    }
}

/* A gauge term's mode is deflated; the same term unmarked is physics. */
static void test_eigs_gauge(void **state)
{
    (void)state;
    strip s;
    strip_build(&s);
    int nv = s.m.nv, N = 3 * nv, n = N - 3, k = 4;
    tp_hess *H = tp_hess_create(&s.m, 1, 1);
    fill_random(H, nv, 101, 0.3);
    double *F0 = dense_free(H, nv, 0, NULL, 0), w0[3 * ROWS * COLS];
    double *V = malloc((size_t)n * n * sizeof *V);
    dense_eig(F0, n, w0, V);
    double u[3 * ROWS * COLS], ev[4], vec[4 * 3 * ROWS * COLS];
    to_full(H, nv, V, u, 0);
    double c = 0.5 * (w0[1] + w0[2]) - w0[0]; /* lifts w0[0] between w0[1] and w0[2] */
    tp_eig_opts o = { k, w0[0] - 0.5, 0, 0, 0 };
    for (int gauge = 0; gauge < 2; gauge++) {
        fill_random(H, nv, 101, 0.3);
        tp_hess_add_lowrank(H, u, c, gauge);
        lowrank lr = { u, c };
        double *F = dense_free(H, nv, 0, &lr, 1);
        double ref[4] = { w0[1], w0[0] + c, w0[2], w0[3] };
        if (gauge) { ref[1] = w0[2]; ref[2] = w0[3]; ref[3] = w0[4]; }
        int nc = tp_eigs_smallest(H, &o, u, gauge, NULL, ev, vec); /* duplicate dropped */
        check_pairs(H, nv, F, ev, vec, nc, ref, k);
        free(F);
    }
    free(F0);
    free(V);
    tp_hess_free(&H);
}

static void test_matrix_market(void **state)
{
    (void)state;
    strip s;
    strip_build(&s);
    int nv = s.m.nv, N = 3 * nv, n = N - 3;
    tp_hess *H = tp_hess_create(&s.m, 8, 2);
    fill_random(H, nv, 111, 1.0);
    double u0[3 * ROWS * COLS], u1[3 * ROWS * COLS];
    random_vec(u0, N, 113);
    random_vec(u1, N, 115);
    tp_hess_add_lowrank(H, u0, 2.0, 0);
    tp_hess_add_lowrank(H, u1, 0.3, 1);
    char path[256], lrpath[300];
    snprintf(path, sizeof path, "/tmp/test_linalg_%d.mtx", (int)getpid());
    snprintf(lrpath, sizeof lrpath, "%s.lowrank", path);
    assert_int_equal(tp_hess_write_mm(H, path), TP_OK);
    lowrank lr[2] = { { u0, 2.0 }, { u1, 0.3 } };
    double *F = dense_free(H, nv, 0, lr, 2);
    double *R = calloc((size_t)n * n, sizeof *R);

    FILE *f = fopen(path, "r");
    assert_non_null(f);
    char line[512];
    assert_non_null(fgets(line, sizeof line, f));
    assert_string_equal(line, "%%MatrixMarket matrix coordinate real symmetric\n");
    do assert_non_null(fgets(line, sizeof line, f)); while (line[0] == '%');
    int nr, ncl;
    long nnz;
    assert_int_equal(sscanf(line, "%d %d %ld", &nr, &ncl, &nnz), 3);
    assert_int_equal(nr, n);
    assert_int_equal(ncl, n);
    for (long e = 0; e < nnz; e++) {
        int i, j;
        double v;
        assert_int_equal(fscanf(f, "%d %d %lf", &i, &j, &v), 3);
        assert_true(i >= j && j >= 1 && i <= n); /* lower triangle, 1-based */
        R[(i - 1) * n + j - 1] = R[(j - 1) * n + i - 1] = v;
    }
    fclose(f);
    f = fopen(lrpath, "r");
    assert_non_null(f);
    assert_non_null(fgets(line, sizeof line, f));
    assert_string_equal(line, "%%MatrixMarket matrix array real general\n");
    do assert_non_null(fgets(line, sizeof line, f)); while (line[0] == '%');
    int rr;
    assert_int_equal(sscanf(line, "%d %d", &nr, &rr), 2);
    assert_int_equal(nr, n);
    assert_int_equal(rr, 2);
    double *Vc = malloc((size_t)n * 2 * sizeof *Vc);
    for (int e = 0; e < 2 * n; e++) assert_int_equal(fscanf(f, "%lf", &Vc[e]), 1);
    fclose(f);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double v = R[i * n + j] + Vc[i] * Vc[j] + Vc[n + i] * Vc[n + j];
            /* %.17g round-trips exactly; only sqrt(c)^2 != c rounds */
            assert_close(v, F[i * n + j], 8 * EPS * (fabs(F[i * n + j]) + 10));
        }
    /* rank 0: the stale companion file goes */
    tp_hess_zero(H);
    assert_int_equal(tp_hess_write_mm(H, path), TP_OK);
    assert_int_equal(access(lrpath, F_OK), -1);
    unlink(path);
    free(F);
    free(R);
    free(Vc);
    tp_hess_free(&H);
}

/* Bitwise identical results with 1 and 2 OpenMP threads. */
static void test_threads(void **state)
{
    (void)state;
    strip s;
    strip_build(&s);
    int nv = s.m.nv, N = 3 * nv;
    double out[2][3][3 * ROWS * COLS], ev[2][4];
    for (int t = 0; t < 2; t++) {
        omp_set_num_threads(t + 1);
        tp_hess *H = tp_hess_create(&s.m, 0, 1);
        fill_random(H, nv, 121, 0.3);
        double u[3 * ROWS * COLS], b[3 * ROWS * COLS];
        random_vec(u, N, 123);
        random_vec(b, N, 125);
        tp_hess_add_lowrank(H, u, 1.5, 0);
        tp_hess_matvec(H, b, out[t][0]);
        tp_factor_info fi;
        assert_int_equal(tp_hess_factor(H, 0.1, TP_FACTOR_LDLT, &fi), TP_OK);
        assert_int_equal(tp_hess_solve(H, b, out[t][1]), TP_OK);
        tp_eig_opts o = { 4, -1.0, 0, 0, 0 };
        double vec[4 * 3 * ROWS * COLS];
        assert_int_equal(tp_eigs_smallest(H, &o, NULL, 0, NULL, ev[t], vec), 4);
        memcpy(out[t][2], vec, sizeof out[t][2]);
        tp_hess_free(&H);
    }
    omp_set_num_threads(2);
    assert_memory_equal(out[0], out[1], sizeof out[0]);
    assert_memory_equal(ev[0], ev[1], sizeof ev[0]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pattern),
        cmocka_unit_test(test_matvec),
        cmocka_unit_test(test_solve),
        cmocka_unit_test(test_inertia),
        cmocka_unit_test(test_inertia_lowrank),
        cmocka_unit_test(test_gauge_nearsingular),
        cmocka_unit_test(test_failures),
        cmocka_unit_test(test_bordered_solve),
        cmocka_unit_test(test_eigs),
        cmocka_unit_test(test_eigs_gauge),
        cmocka_unit_test(test_flip),
        cmocka_unit_test(test_matrix_market),
        cmocka_unit_test(test_threads),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
