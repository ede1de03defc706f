/* test_cont.c - the continuation code (src/cont) on small analytic systems
 * with known answers:
 *  - a fold with a closed-form limit point, passed in both directions, and
 *    a branch started exactly on it (H singular: the bordered system solved
 *    whole);
 *  - a supercritical pitchfork: a discrete elastica (clamped-free column of
 *    N links under an axial end load P), whose critical load has a closed
 *    form for every N and tends to pi^2 EI / (4 Lc^2) = pi^2 EI / L^2 for
 *    the pinned-pinned column of length L = 2 Lc it is half of;
 *  - chord Newton at fixed load reaches plain Newton's root with fewer
 *    factorizations;
 *  - a stop flag interrupts a step and a location without changing the
 *    accepted point;
 *  - a corrector failure caps the steps that follow (no grow-fail cycle);
 *  - a corrector failing after an iterate met ftol returns that iterate;
 *  - several crossings seen in the corrector's factorization cut the step
 *    before the point's eigen-solve, with the same points and event;
 *  - below ftol the corrector keeps its factorization;
 *  - with factorizations of H + s I, a crossing inside (-s, 0) is counted
 *    from the eigenvalues: found, located, and a switched state with an
 *    eigenvalue there rejected as unstable;
 *  - Newton whose damped step gains under 1% stops there when asked;
 *  - a factorization in place that cannot solve is redone at the iterate;
 *  - a descent stopped below ftol by its own limit is accepted.
 * The linear algebra is dense (an eigen-decomposition per factorization),
 * so the test checks the continuation logic, not CHOLMOD.
 */
#include <lapacke.h>
#include <string.h>

#include "testutil.h"
#include "cont/cont.h"

/* ---- a dense problem: energy, gradient, Hessian callbacks ------------- */
typedef struct dense {
    int n;
    double (*E)(const double *x, double l, void *p);
    void (*g)(const double *x, double l, double *g, void *p);
    void (*gl)(const double *x, double l, double *g, void *p);
    double (*El)(const double *x, double l, void *p);
    void (*H)(const double *x, double l, double *H, void *p);
    void *p;
    double Q[64 * 64], w[64];   /* eigen-decomposition of the last H */
    double sigma;               /* eigs leaves H - sigma I factored, as shift-invert does */
    double floor;               /* factorizations are of H + floor I, as the tube's (run.h) */
    double poison_lam;          /* nonzero: the gradient is NaN within 1e-6 relative of it */
    int nfactor;                /* factorizations so far */
    int neigs;                  /* eigen-solves so far */
    int no_solve_inertia;       /* factorizations not asked for the inertia report none */
    double solve_scale;         /* nonzero: solves return (1 + solve_scale)^-1 H^-1 b, a factor
                                   so inexact that every step contracts by solve_scale / (1 + ...) */
    double ftol_seen;           /* nonzero: count the corrector's factorizations below this force */
    int nfactor_below;
    int unusable;               /* solves fail until the next factorization (a failed LL^T left in place) */
    double descent_res;         /* nonzero: the force stopped_descent reports (else its true one) */
    double jump, jump_lam;      /* nonzero jump: eigs adds it to the lowest eigenvalue below jump_lam
                                   (another family of states on that side, whose soft mode is stiffer) */
} dense;

static double d_energy(void *ctx, const double *x, double l) { dense *d = ctx; return d->E(x, l, d->p); }
static int d_grad(void *ctx, const double *x, double l, double *g)
{
    dense *d = ctx;
    d->g(x, l, g, d->p);
    if (d->poison_lam != 0 && fabs(l - d->poison_lam) < 1e-6 * fabs(d->poison_lam))
        for (int i = 0; i < d->n; i++) g[i] = NAN;
    return 0;
}
static int d_gl(void *ctx, const double *x, double l, double *g) { dense *d = ctx; d->gl(x, l, g, d->p); return 0; }
static double d_El(void *ctx, const double *x, double l) { dense *d = ctx; return d->El(x, l, d->p); }
static int d_factor(void *ctx, const double *x, double l, int want, tp_factor_info *fi)
{
    dense *d = ctx;
    d->nfactor++;
    d->unusable = 0;
    if (d->ftol_seen > 0 && !want) {
        double g[64], ss = 0;
        d->g(x, l, g, d->p);
        for (int i = 0; i < d->n; i++) ss += g[i] * g[i];
        d->nfactor_below += sqrt(ss / d->n) < d->ftol_seen;
    }
    d->H(x, l, d->Q, d->p);
    int info = LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'V', 'U', d->n, d->Q, d->n, d->w);
    if (info) return TP_ERR_NUMERIC;
    for (int i = 0; i < d->n; i++) d->w[i] += d->floor;
    fi->neg = 0;
    for (int i = 0; i < d->n; i++) fi->neg += d->w[i] < 0;
    fi->posdef = fi->neg == 0;
    fi->minor = d->n;
    fi->nnzL = 0;
    if (d->no_solve_inertia && !want) fi->neg = -1;
    return 0;
}
static int d_solve(void *ctx, const double *b, double *y)
{
    dense *d = ctx;
    double t[64];
    const int n = d->n;
    if (d->unusable) return TP_ERR_NUMERIC;
    for (int j = 0; j < n; j++) {
        double s = 0;
        for (int i = 0; i < n; i++) s += d->Q[i * n + j] * b[i];
        t[j] = s / (d->w[j] * (1 + d->solve_scale));
    }
    for (int i = 0; i < n; i++) {
        double s = 0;
        for (int j = 0; j < n; j++) s += d->Q[i * n + j] * t[j];
        y[i] = s;
    }
    return 0;
}
static int d_eigs(void *ctx, const double *x, double l, int k, const double *warm, double *ev, double *vec)
{
    dense *d = ctx;
    tp_factor_info fi;
    d->neigs++;
    d_factor(ctx, x, l, 1, &fi);
    if (k > d->n) k = d->n;
    for (int j = 0; j < k; j++) {
        ev[j] = d->w[j] - d->floor + (j == 0 && d->jump != 0 && l < d->jump_lam ? d->jump : 0);
        if (vec) for (int i = 0; i < d->n; i++) vec[(size_t)j * d->n + i] = d->Q[i * d->n + j];
    }
    for (int j = 0; j < d->n; j++) d->w[j] -= d->sigma + d->floor;
    return k;
}
/* The bordered system solved whole, by dense LU with partial pivoting. */
static int d_bsolve(void *ctx, const double *x, double l, const double *col, const double *row, double dd,
                    const double *rhs, double rhs_l, double *y, double *yl)
{
    dense *d = ctx;
    const int n = d->n, m = n + 1;
    double Hm[64 * 64], B[65 * 65], r[65];
    lapack_int ipiv[65];
    d->H(x, l, Hm, d->p);
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) B[i * m + j] = Hm[i * n + j];
        B[i * m + n] = col[i];
        B[n * m + i] = row[i];
        r[i] = rhs[i];
    }
    B[n * m + n] = dd;
    r[n] = rhs_l;
    if (LAPACKE_dgesv(LAPACK_ROW_MAJOR, m, 1, B, m, ipiv, r, 1)) return TP_ERR_NUMERIC;
    memcpy(y, r, sizeof(double) * n);
    *yl = r[n];
    tp_count("test.bsolve", 1);
    return 0;
}
static tp_cont_ops dense_ops(dense *d)
{
    tp_cont_ops o = { .n = d->n, .nnode = d->n, .ctx = d, .energy = d_energy, .gradient = d_grad,
                      .dgrad_dlam = d_gl, .dE_dlam = d_El, .factor = d_factor, .solve = d_solve, .eigs = d_eigs,
                      .bsolve = d_bsolve };
    return o;
}
static tp_cont_opts base_opts(void)
{
    tp_cont_opts o = { .ds0 = 0.05, .ds_min = 1e-8, .ds_max = 0.2, .lam_min = -10, .lam_max = 10,
                       .corr_maxit = 10, .corr_target = 4, .ftol = 1e-12, .xtol = 1e-10, .max_angle = 0.5,
                       .event_tol = 1e-9, .nev = 2, .direction = 1 };
    return o;
}

/* ---- fold: E = u^3/3 - (l - 1) u + (v - 0.3 u)^2 / 2 -------------------
 * Equilibria v = 0.3 u, u^2 = l - 1: a fold at l = 1, u = 0, where
 * det H = 2u changes sign (H is indefinite for u < 0). */
static double f_E(const double *x, double l, void *p)
{
    double u = x[0], v = x[1];
    return u * u * u / 3 - (l - 1) * u + 0.5 * (v - 0.3 * u) * (v - 0.3 * u);
}
static void f_g(const double *x, double l, double *g, void *p)
{
    double u = x[0], v = x[1];
    g[0] = u * u - (l - 1) - 0.3 * (v - 0.3 * u);
    g[1] = v - 0.3 * u;
}
static void f_gl(const double *x, double l, double *g, void *p) { g[0] = -1; g[1] = 0; }
static double f_El(const double *x, double l, void *p) { return -x[0]; }
static void f_H(const double *x, double l, double *H, void *p)
{
    H[0] = 2 * x[0] + 0.09; H[1] = -0.3; H[2] = -0.3; H[3] = 1;
}

static void run_fold(double u0, int dir)
{
    dense d = { .n = 2, .E = f_E, .g = f_g, .gl = f_gl, .El = f_El, .H = f_H };
    tp_cont_ops ops = dense_ops(&d);
    tp_cont_opts o = base_opts();
    o.direction = dir;
    double x0[2] = { u0, 0.3 * u0 };
    tp_cont *c = tp_cont_create(&ops, &o, x0, 1 + u0 * u0);
    assert_non_null(c);
    int nfold = 0, ev;
    tp_reason why;
    tp_cont_point pt;
    for (int s = 0; s < 200; s++) {
        assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
        assert_int_equal(why == TP_STEP_TOO_SMALL, 0);
        /* Every accepted point is on the solution curve. */
        const double *x = tp_cont_x(c);
        assert_close(x[0] * x[0], tp_cont_lambda(c) - 1, 1e-9);
        assert_int_equal(pt.neg, x[0] < 0 ? 1 : 0);
        if (ev == TP_EVENT_FOLD) {
            tp_event e;
            assert_int_equal(tp_cont_locate(c, TP_EVENT_FOLD, &e), TP_OK);
            /* The limit point is l = 1 in closed form, bracketed to event_tol. */
            assert_true(e.located);
            assert_close(e.lam, 1.0, 1e-8);
            assert_close(e.x[0], 0.0, 1e-4); /* u ~ sqrt(l - 1): 1e-8 in l is 1e-4 in u */
            assert_non_null(e.mode);
            tp_event_clear(&e);
            nfold++;
        }
        if (fabs(tp_cont_x(c)[0]) > 1.5 && nfold) break;
    }
    assert_int_equal(nfold, 1);
    /* The branch came back up the other side. */
    assert_true(tp_cont_x(c)[0] * u0 < 0);
    tp_cont_free(&c);
}
/* The fold's branch from (u, v, l) = (1, 0.3, 2) on its stable side. */
static tp_cont *fold_upper_start(const tp_cont_ops *ops, const tp_cont_opts *o)
{
    double x0[2] = { 1.0, 0.3 };
    tp_cont *c = tp_cont_create(ops, o, x0, 2.0);
    assert_non_null(c);
    return c;
}

/* The step control's shrink after a hard step stops at ds_min: only
 * rejections end a branch there. corr_target 0 makes every step of more
 * than two corrector iterations "hard" (ds *= 0.7), and ds_min = 0.9 ds0
 * puts the first shrink below ds_min, where the branch used to stop at
 * once, its "last rejection" empty. */
static void test_shrink_stops_at_ds_min(void **s)
{
    dense d = { .n = 2, .E = f_E, .g = f_g, .gl = f_gl, .El = f_El, .H = f_H };
    tp_cont_ops ops = dense_ops(&d);
    tp_cont_opts o = base_opts();
    o.corr_target = 0;
    o.ds_min = 0.9 * o.ds0;
    o.direction = -1;
    tp_cont *c = fold_upper_start(&ops, &o);
    int ev, hard = 0;
    tp_reason why;
    tp_cont_point pt;
    for (int k = 0; k < 10; k++) {
        assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
        assert_int_equal(why == TP_STEP_TOO_SMALL, 0);
        assert_true(pt.ds >= o.ds_min);
        hard += pt.iters > 2;
        const double *x = tp_cont_x(c);
        assert_close(x[0] * x[0], tp_cont_lambda(c) - 1, 1e-9);
    }
    assert_true(hard >= 1); /* the shrink was asked for */
    tp_cont_free(&c);
}
static void test_fold_from_unstable(void **s) { run_fold(-1.0, -1); }
static void test_fold_from_stable(void **s) { run_fold(1.0, -1); }

/* The tangent at every accepted point is the curve's, (du, dv, dl) ~ (1,
 * 0.3, 2u), even when the eigen-solver leaves a factorization of H - sigma
 * I in place, as shift-invert does: with sigma = -0.05, of the size of
 * H's smallest eigenvalue near the fold (0.2 u + ...), a tangent solved on
 * that factorization is off by tens of degrees there. The tangent is
 * exact to round-off times cond(H) (H's smallest eigenvalue is above 1e-3
 * at the sampled points away from u = 0): cos > 1 - 1e-10. */
static void test_tangent_after_shifted_eigs(void **s)
{
    dense d = { .n = 2, .E = f_E, .g = f_g, .gl = f_gl, .El = f_El, .H = f_H, .sigma = -0.05 };
    tp_cont_ops ops = dense_ops(&d);
    tp_cont_opts o = base_opts();
    o.direction = -1;
    tp_cont *c = fold_upper_start(&ops, &o);
    int ev, checked = 0;
    tp_reason why;
    tp_cont_point pt;
    for (int st = 0; st < 60 && tp_cont_x(c)[0] > -1; st++) {
        assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
        assert_int_equal(why == TP_STEP_TOO_SMALL, 0);
        tp_cont_state cs;
        tp_cont_snapshot(c, &cs);
        const double u = tp_cont_x(c)[0];
        const double t[3] = { 1, 0.3, 2 * u };
        const double nt = sqrt(cs.w * (t[0] * t[0] + t[1] * t[1]) + t[2] * t[2]);
        const double cosang = (cs.w * (cs.tx[0] * t[0] + cs.tx[1] * t[1]) + cs.tl * t[2]) / nt;
        assert_true(fabs(cosang) > 1 - 1e-10);
        checked++;
    }
    assert_true(checked > 10);
    tp_cont_free(&c);
}

/* Starting exactly on the fold (u = 0, l = 1, det H = 0 exactly): bordering
 * on H fails (H^-1 g_l ~ 1e16), the tangent comes from the bordered system
 * solved whole: (1, 0.3, 0)/norm, pure u. Both orientations step off onto
 * the two halves of the branch, every point on u^2 = l - 1. */
static void test_start_on_the_fold(void **s)
{
    for (int dir = -1; dir <= 1; dir += 2) {
        dense d = { .n = 2, .E = f_E, .g = f_g, .gl = f_gl, .El = f_El, .H = f_H };
        tp_cont_ops ops = dense_ops(&d);
        tp_cont_opts o = base_opts();
        o.direction = dir;
        double x0[2] = { 0, 0 };
        tp_cont *c = tp_cont_create(&ops, &o, x0, 1.0);
        assert_non_null(c);
        long b0 = tp_counter_get("cont.bordered_tangent");
        tp_cont_point pt;
        assert_int_equal(tp_cont_describe(c, &pt), TP_OK);
        assert_true(tp_counter_get("cont.bordered_tangent") > b0);
        assert_true(fabs(pt.tl) < 1e-12); /* the fold's tangent has no lambda part */
        int ev;
        tp_reason why;
        double u_first = 0;
        for (int k = 0; k < 10; k++) {
            assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
            assert_int_equal(why == TP_STEP_TOO_SMALL, 0);
            const double *x = tp_cont_x(c);
            assert_true(isfinite(x[0]) && isfinite(x[1]) && isfinite(pt.lam));
            assert_close(x[0] * x[0], tp_cont_lambda(c) - 1, 1e-9);
            assert_close(x[1], 0.3 * x[0], 1e-9);
            if (k == 0) u_first = x[0];
        }
        assert_true(fabs(u_first) > 1e-3);
        assert_true(tp_cont_x(c)[0] * u_first > 0); /* kept going the way it set off */
        assert_true(tp_cont_lambda(c) > 1.1);
        tp_cont_free(&c);
    }
}

/* ---- discrete elastica -------------------------------------------------
 * Links i = 1..N of length h = Lc / N at angles phi_i, phi_0 = 0 (clamp):
 *   E = (EI / h) sum_i (phi_i - phi_{i-1})^2 / 2 - P h sum_i (1 - cos phi_i).
 * Linearised: (EI/h) A phi = P h phi with A the second difference with a
 * Dirichlet end and a free end, eigenvalues 4 sin^2((2k-1) pi / (2(2N+1))):
 *   P_cr = (4 EI / h^2) sin^2(pi / (4N + 2)). */
typedef struct { int N; double EI, h; } elastica;
static double e_E(const double *x, double P, void *p)
{
    elastica *e = p;
    double s = 0, prev = 0;
    for (int i = 0; i < e->N; i++) {
        s += 0.5 * e->EI / e->h * (x[i] - prev) * (x[i] - prev) - P * e->h * (1 - cos(x[i]));
        prev = x[i];
    }
    return s;
}
static void e_g(const double *x, double P, double *g, void *p)
{
    elastica *e = p;
    const int N = e->N;
    const double k = e->EI / e->h;
    for (int i = 0; i < N; i++) {
        double prev = i ? x[i - 1] : 0;
        g[i] = k * (x[i] - prev) - P * e->h * sin(x[i]);
        if (i + 1 < N) g[i] -= k * (x[i + 1] - x[i]);
    }
}
static void e_gl(const double *x, double P, double *g, void *p)
{
    elastica *e = p;
    for (int i = 0; i < e->N; i++) g[i] = -e->h * sin(x[i]);
}
static double e_El(const double *x, double P, void *p)
{
    elastica *e = p;
    double s = 0;
    for (int i = 0; i < e->N; i++) s -= e->h * (1 - cos(x[i]));
    return s;
}
static void e_H(const double *x, double P, double *H, void *p)
{
    elastica *e = p;
    const int N = e->N;
    const double k = e->EI / e->h;
    memset(H, 0, sizeof(double) * N * N);
    for (int i = 0; i < N; i++) {
        H[i * N + i] = (i + 1 < N ? 2 * k : k) - P * e->h * cos(x[i]);
        if (i + 1 < N) H[i * N + i + 1] = H[(i + 1) * N + i] = -k;
    }
}

/* The discrete problem's critical load, in closed form. */
static double e_Pcr(const elastica *el)
{
    return 4 * el->EI / (el->h * el->h) * pow(sin(M_PI / (4 * el->N + 2)), 2);
}

/* The N = 40 elastica (Lc = 1) as a dense problem, into the caller's el,
 * d (which ops points at) and ops, with the options of its location tests
 * (steps 0.3 - 0.5, lambda up to 5). */
static void elastica40(elastica *el, dense *d, tp_cont_ops *ops, tp_cont_opts *o)
{
    *el = (elastica){ .N = 40, .EI = 1.0, .h = 1.0 / 40 };
    *d = (dense){ .n = el->N, .E = e_E, .g = e_g, .gl = e_gl, .El = e_El, .H = e_H, .p = el };
    *ops = dense_ops(d);
    *o = base_opts();
    o->ds0 = 0.3;
    o->ds_max = 0.5;
    o->lam_max = 5;
}

/* Continues the elastica from P = 0.5 until a step crosses a bifurcation and
 * locates it into *e (found in *found). With poison, every gradient at that
 * step's lambda is NaN from then on (d->poison_lam). Returns the continuation,
 * for the caller to free. */
static tp_cont *locate_first_bifurcation(const tp_cont_ops *ops, const tp_cont_opts *o, dense *d, int poison,
                                         tp_event *e, int *found)
{
    double x0[64] = { 0 };
    tp_cont *c = tp_cont_create(ops, o, x0, 0.5);
    assert_non_null(c);
    tp_cont_point pt;
    tp_reason why;
    int ev = 0;
    *found = 0;
    memset(e, 0, sizeof *e);
    for (int k = 0; k < 100 && !*found; k++) {
        assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
        if (ev == TP_EVENT_BIFURCATION) {
            if (poison) d->poison_lam = tp_cont_lambda(c);
            assert_int_equal(tp_cont_locate(c, ev, e), TP_OK);
            *found = 1;
        }
    }
    return c;
}

/* ---- subcritical pitchfork: E = a(l) u^2/2 - u^4/4 + u^6/6 + (v - 0.2 u^2)^2/2
 * with a(l) = (1 - l^3)/3 (not linear in l, so that no secant of the
 * location lands on l = 1 exactly, where this perfect problem's bordered
 * matrix is singular: g_l = 0 on the trivial branch). The trivial branch
 * u = v = 0 loses stability at l = 1 (mode (1, 0)). Off it v = 0.2 u^2 and
 * u^4 - u^2 + a(l) = 0: u^2 = (1 -+ sqrt(1 - 4 a))/2, the - root unstable,
 * from the bifurcation back to a fold at a = 1/4 (l = 4^(-1/3) = 0.63,
 * u^2 = 1/2), the + root stable, forward from it. */
static double sp_a(double l) { return (1 - l * l * l) / 3; }
static double sp_E(const double *x, double l, void *p)
{
    const double u = x[0], w = x[1] - 0.2 * x[0] * x[0];
    return sp_a(l) * u * u / 2 - u * u * u * u / 4 + u * u * u * u * u * u / 6 + w * w / 2;
}
static void sp_g(const double *x, double l, double *g, void *p)
{
    const double u = x[0], w = x[1] - 0.2 * x[0] * x[0];
    g[0] = sp_a(l) * u - u * u * u + u * u * u * u * u - 0.4 * u * w;
    g[1] = w;
}
static void sp_gl(const double *x, double l, double *g, void *p) { g[0] = -l * l * x[0]; g[1] = 0; }
static double sp_El(const double *x, double l, void *p) { return -l * l * x[0] * x[0] / 2; }
static void sp_H(const double *x, double l, double *H, void *p)
{
    const double u = x[0], v = x[1];
    H[0] = sp_a(l) - 3 * u * u + 5 * u * u * u * u - 0.4 * v + 0.24 * u * u;
    H[1] = H[2] = -0.4 * u;
    H[3] = 1;
}

/* The switch that follows the bifurcated branch (ev->follow_steps): at a
 * subcritical pitchfork, the perturbed state polished by Newton at l = 1.05
 * (no relaxation) falls back onto the unstable trivial branch, and the
 * switch finds nothing; followed, the branch runs back through its fold at
 * l = 0.63 and forward, stable, past 1.05, and the polished state is the +
 * root there to the corrector's tolerance. */
static void test_follow_subcritical(void **s)
{
    dense d = { .n = 2, .E = sp_E, .g = sp_g, .gl = sp_gl, .El = sp_El, .H = sp_H };
    tp_cont_ops ops = dense_ops(&d);
    tp_cont_opts o = base_opts();
    o.lam_min = 0;
    o.lam_max = 3;
    double x0[2] = { 0, 0 };
    tp_cont *c = tp_cont_create(&ops, &o, x0, 0.5);
    assert_non_null(c);
    tp_cont_point pt;
    tp_reason why;
    int ev = 0;
    tp_event e;
    memset(&e, 0, sizeof e);
    for (int k = 0; k < 100 && ev != TP_EVENT_BIFURCATION; k++)
        assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
    assert_int_equal(ev, TP_EVENT_BIFURCATION);
    if (tp_cont_locate(c, ev, &e) != TP_OK) fail_msg("locate: %s", tp_error_msg());
    assert_rel(e.lam, 1.0, 1e-8);
    assert_true(e.w > 0);
    const double dl = 0.05, l = e.lam + dl, u2 = (1 + sqrt(1 - 4 * sp_a(l))) / 2;
    double xref[2] = { 0, 0 }, xs[2], Es;
    const double Eref = sp_E(xref, l, NULL);
    int found = -1;
    assert_int_equal(tp_cont_switch(&ops, &o, &e, dl, 0.1, NULL, xref, Eref, 1e-3, xs, &found, &Es), TP_OK);
    assert_int_equal(found, TP_SWITCH_NONE);
    const long p0 = tp_counter_get("switch.follow_points"), r0 = tp_counter_get("switch.follow_reached");
    e.follow_steps = 200;
    e.mirror_signs = 1; /* u -> -u */
    assert_int_equal(tp_cont_switch(&ops, &o, &e, dl, 0.1, NULL, xref, Eref, 1e-3, xs, &found, &Es), TP_OK);
    assert_int_equal(found, TP_SWITCH_FOUND);
    assert_int_equal(tp_counter_get("switch.follow_reached") - r0, 1);
    /* back to 0.63 and forward past 1.05 at steps of at most ds_max = 0.2 */
    assert_true(tp_counter_get("switch.follow_points") - p0 >= 4);
    assert_close(xs[0] * xs[0], u2, 1e-9);
    assert_close(xs[1], 0.2 * u2, 1e-9);
    assert_close(Es, sp_E(xs, l, NULL), 1e-15);
    assert_true(Es < Eref);
    /* Too few points to come round the fold: it gives up and the switch
     * falls back on its relaxation (here none: nothing found, as above). */
    e.follow_steps = 2;
    const long f0 = tp_counter_get("switch.follow_failed");
    assert_int_equal(tp_cont_switch(&ops, &o, &e, dl, 0.1, NULL, xref, Eref, 1e-3, xs, &found, &Es), TP_OK);
    assert_int_equal(found, TP_SWITCH_NONE);
    assert_int_equal(tp_counter_get("switch.follow_failed") - f0, 1);
    tp_event_clear(&e);
    tp_cont_free(&c);
}

/* ---- a polish that reaches a saddle: E = k a^2/2 - eps b^2/2 + c a^2 b^2 + q b^4
 * The origin is a saddle (curvatures k and -eps); on its stable manifold
 * b = 0 the points with 2 c a^2 > eps are stable (definite H), and from any
 * of them Newton's first step, -k a / k, lands on the saddle exactly. A
 * relaxation that stopped at (a0, 0), within ftol, is the stable state a
 * switch wants; its polish ends on the saddle (tp_cont_switch's
 * keep_relaxed, the 113k onset's failure in miniature). */
static const double ps_k = 1e-3, ps_eps = 0.1, ps_c = 1, ps_q = 1, ps_a0 = 0.5;
static double ps_E(const double *x, double l, void *p)
{
    const double a = x[0], b = x[1];
    return ps_k * a * a / 2 - ps_eps * b * b / 2 + ps_c * a * a * b * b + ps_q * b * b * b * b;
}
static void ps_g(const double *x, double l, double *g, void *p)
{
    const double a = x[0], b = x[1];
    g[0] = ps_k * a + 2 * ps_c * a * b * b;
    g[1] = -ps_eps * b + 2 * ps_c * a * a * b + 4 * ps_q * b * b * b;
}
static void ps_gl(const double *x, double l, double *g, void *p) { g[0] = g[1] = 0; }
static double ps_El(const double *x, double l, void *p) { return 0; }
static void ps_H(const double *x, double l, double *H, void *p)
{
    const double a = x[0], b = x[1];
    H[0] = ps_k + 2 * ps_c * b * b;
    H[1] = H[2] = 4 * ps_c * a * b;
    H[3] = -ps_eps + 2 * ps_c * a * a + 12 * ps_q * b * b;
}
static int ps_relax(void *ctx, double *x, double lam)
{
    x[0] = ps_a0;
    x[1] = 0;
    return TP_OK;
}

static void test_switch_polish_undone(void **s)
{
    dense d = { .n = 2, .E = ps_E, .g = ps_g, .gl = ps_gl, .El = ps_El, .H = ps_H };
    tp_cont_ops ops = dense_ops(&d);
    tp_cont_opts o = base_opts();
    /* the relaxed state's RMS force k a0 / sqrt(2) = 3.5e-4 meets ftol 1e-3 */
    o.ftol = 1e-3;
    double xe[2] = { 1, 0 }, mode[2] = { 0, 1 }, xs[2] = { 0, 0 }, Es = 0;
    tp_event e;
    memset(&e, 0, sizeof e);
    e.kind = TP_EVENT_BIFURCATION;
    e.x = xe;
    e.mode = mode;
    e.mirror_signs = 1; /* b -> -b: one sign */
    const double Eref = ps_E(xe, 0, NULL);
    int found = -1;
    const long u0 = tp_counter_get("switch.polish_undone");
    assert_int_equal(tp_cont_switch(&ops, &o, &e, 0, 0.1, ps_relax, xe, Eref, 1e-3, xs, &found, &Es), TP_OK);
    assert_int_equal(found, TP_SWITCH_FOUND);
    assert_int_equal(tp_counter_get("switch.polish_undone") - u0, 1);
    assert_true(xs[0] == ps_a0 && xs[1] == 0);
    assert_close(Es, ps_k * ps_a0 * ps_a0 / 2, 1e-15);
    /* The relaxed state must itself meet ftol: with ftol below its force
     * the polish's saddle is not replaced, and nothing is found. */
    o.ftol = 1e-4;
    assert_int_equal(tp_cont_switch(&ops, &o, &e, 0, 0.1, ps_relax, xe, Eref, 1e-3, xs, &found, &Es), TP_OK);
    assert_true(found != TP_SWITCH_FOUND);
    assert_int_equal(tp_counter_get("switch.polish_undone") - u0, 1);
}

static void test_elastica_pitchfork(void **s)
{
    elastica el;
    dense d;
    tp_cont_ops ops;
    tp_cont_opts o;
    elastica40(&el, &d, &ops, &o);
    const double Pcr = e_Pcr(&el);
    const double Pcont = M_PI * M_PI * el.EI / 4; /* pi^2 EI / L^2 with L = 2 Lc = 2 */
    int found;
    tp_event e;
    tp_cont *c = locate_first_bifurcation(&ops, &o, &d, 0, &e, &found);
    assert_true(found);
    /* Location: the closed form of the discrete problem to the event tolerance
     * (1e-9 relative on lambda; allow 1e-8); the continuum value within the
     * discretisation error, which is (1 - (2N/(2N+1))^2) ~ 1/N relative. */
    assert_rel(e.lam, Pcr, 1e-8);
    assert_false(e.jump); /* a crossing: f at the ends within slope x width */
    assert_true(fabs(e.lam / Pcont - 1) < 1.2 / el.N);
    assert_int_equal(e.multiplicity, 1);
    assert_close(e.evals[0], 0.0, 1e-6 * el.EI / el.h);
    /* The critical mode is the first buckling mode: one sign, growing to
     * the free end. */
    for (int i = 1; i < el.N; i++) assert_true(e.mode[i] * e.mode[0] > 0 && fabs(e.mode[i]) > fabs(e.mode[i - 1]));

    /* Switch onto the buckled branch just past P_cr: a stable state with
     * lower energy than the straight one at the same load. */
    double xs[40], Es, xref[40] = { 0 };
    const double dP = 0.01 * Pcr;
    double Eref = e_E(xref, e.lam + dP, &el);
    assert_int_equal(tp_cont_switch(&ops, &o, &e, dP, 0.1, NULL, xref, Eref, 1e-3, xs, &found, &Es), TP_OK);
    assert_true(found);
    assert_true(Es < Eref);
    /* Koiter's expansion of the elastica: P / P_cr = 1 + a^2 / 8 + O(a^4) with a the
     * tip angle; at P = 1.01 P_cr, a ~ sqrt(0.08) = 0.28; the a^4 term
     * (11/512 a^4 ~ 1.3e-4) and the discretisation of the coefficient
     * (O(1/N)) bound the difference. */
    double a = fabs(xs[el.N - 1]);
    assert_true(fabs((e.lam + dP) / Pcr - (1 + a * a / 8)) < 5e-4);
    /* Without a reference energy (E_ref = inf, as at a fold, where no known
     * state lies past the event) any stable state away from x_ref counts:
     * the same buckled state, energy for energy. */
    double xs2[40], Es2;
    int found2 = 0;
    assert_int_equal(tp_cont_switch(&ops, &o, &e, dP, 0.1, NULL, xref, INFINITY, 1e-3, xs2, &found2, &Es2), TP_OK);
    assert_int_equal(found2, TP_SWITCH_FOUND);
    assert_close(Es2, Es, 1e-12 * fabs(Es));
    /* The pitchfork is symmetric (x -> -x; the mode is odd): the two signs'
     * states are mirror images, and with ev->mirror_signs the + sign alone
     * is relaxed, one try instead of two, for the same state up to the
     * mirror and the same energy. */
    double xs3[40], Es3;
    int found3 = 0;
    const long t0 = tp_counter_get("switch.tries");
    e.mirror_signs = 1;
    assert_int_equal(tp_cont_switch(&ops, &o, &e, dP, 0.1, NULL, xref, Eref, 1e-3, xs3, &found3, &Es3), TP_OK);
    e.mirror_signs = 0;
    assert_int_equal(found3, TP_SWITCH_FOUND);
    assert_int_equal(tp_counter_get("switch.tries") - t0, 1);
    assert_close(Es3, Es, 1e-12 * fabs(Es));
    for (int i = 0; i < el.N; i++) assert_close(fabs(xs3[i]), fabs(xs[i]), 1e-9);

    /* Continue on the buckled branch: it is stable and obeys the same law. */
    tp_cont *c2 = tp_cont_create(&ops, &o, xs, e.lam + dP);
    assert_non_null(c2);
    tp_cont_point pt;
    tp_reason why;
    int ev;
    for (int k = 0; k < 5; k++) {
        assert_int_equal(tp_cont_step(c2, &pt, &ev, &why), TP_OK);
        assert_int_equal(pt.neg, 0);
        double at = fabs(tp_cont_x(c2)[el.N - 1]);
        if (at < 0.35) assert_true(fabs(tp_cont_lambda(c2) / Pcr - (1 + at * at / 8)) < 5e-4);
    }
    tp_event_clear(&e);
    tp_cont_free(&c2);
    tp_cont_free(&c);
}

/* A bifurcation exactly on a step: on the straight column the tangent is
 * pure lambda, so with a fixed step (ds_max = ds0) the points fall at
 * lambda0 + k ds, and lambda0 = P_cr - 4 ds puts the fourth point on P_cr
 * (to rounding: H there has an eigenvalue of order 1e-16 EI / h, singular
 * in practice). The continuation must step on without a non-finite number,
 * detect the crossing on one side or the other, locate it at P_cr to the
 * event tolerance and switch as usual. */
static void test_bifurcation_on_a_step(void **s)
{
    elastica el = { .N = 40, .EI = 1.0, .h = 1.0 / 40 };
    dense d = { .n = el.N, .E = e_E, .g = e_g, .gl = e_gl, .El = e_El, .H = e_H, .p = &el };
    tp_cont_ops ops = dense_ops(&d);
    tp_cont_opts o = base_opts();
    const double Pcr = e_Pcr(&el);
    o.ds0 = o.ds_max = 0.2;
    double x0[40] = { 0 };
    /* Measure the lambda advance of one step first (the arc-length metric
     * is the implementation's): then place lambda0 so that step 4 lands on
     * P_cr. */
    tp_cont *c = tp_cont_create(&ops, &o, x0, 0.5);
    assert_non_null(c);
    tp_cont_point pt;
    tp_reason why;
    int ev;
    assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
    const double dl = tp_cont_lambda(c) - 0.5;
    tp_cont_free(&c);
    assert_true(dl > 0.1 && dl < 0.5);
    c = tp_cont_create(&ops, &o, x0, Pcr - 4 * dl);
    assert_non_null(c);
    int found = 0, landed = 0;
    tp_event e;
    memset(&e, 0, sizeof e);
    for (int k = 0; k < 20 && !found; k++) {
        assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
        assert_true(isfinite(pt.lam) && isfinite(pt.E) && isfinite(pt.res));
        for (int q = 0; q < pt.nevals; q++) assert_true(isfinite(pt.evals[q]));
        if (k == 3) {
            assert_true(fabs(pt.lam / Pcr - 1) < 1e-14);
            landed = 1;
        }
        if (ev == TP_EVENT_BIFURCATION) {
            assert_int_equal(tp_cont_locate(c, ev, &e), TP_OK);
            found = 1;
        }
    }
    assert_true(landed && found);
    assert_rel(e.lam, Pcr, 1e-8);
    assert_int_equal(e.multiplicity, 1);
    double xs[40], Es, xref[40] = { 0 };
    const double dP = 0.01 * Pcr;
    double Eref = e_E(xref, e.lam + dP, &el);
    assert_int_equal(tp_cont_switch(&ops, &o, &e, dP, 0.1, NULL, xref, Eref, 1e-3, xs, &found, &Es), TP_OK);
    assert_int_equal(found, TP_SWITCH_FOUND);
    assert_true(Es < Eref);
    tp_event_clear(&e);
    tp_cont_free(&c);
}

/* A test function that jumps across zero instead of passing it: the
 * elastica's lowest eigenvalue, raised by 0.5 (about 50 times its value at
 * the step's end) below lambda_j = 1.01 P_cr, as where the corrector lands
 * on one family of states on one side and another on the other (113k's
 * wrinkled branch, docs/DECISIONS.md). The crossing the location can find
 * is the jump: located to the event tolerance (1e-6, the scenes') there,
 * with bisections (cont.locate_bisect) once the secant creeps: 39
 * evaluations, 18 of them bisections (log2 of the step over the tolerance
 * is 17). Pure Illinois took 60, the cap, and stopped unlocated. */
static void test_locate_across_a_jump(void **s)
{
    elastica el;
    dense d;
    tp_cont_ops ops;
    tp_cont_opts o;
    elastica40(&el, &d, &ops, &o);
    o.event_tol = 1e-6; /* the scenes' analysis.event_tol */
    const double Pcr = e_Pcr(&el);
    d.jump = 0.5;
    d.jump_lam = 1.01 * Pcr;
    const long b0 = tp_counter_get("cont.locate_bisect");
    int found;
    tp_event e;
    tp_cont *c = locate_first_bifurcation(&ops, &o, &d, 0, &e, &found);
    assert_true(found);
    fprintf(stderr, "jump: step end %.9g, located %.12g (lambda_j %.12g) after %d evaluations, %ld bisections\n",
            tp_cont_lambda(c), e.lam, d.jump_lam, e.iterations, tp_counter_get("cont.locate_bisect") - b0);
    assert_true(tp_cont_lambda(c) > d.jump_lam);
    assert_true(e.located);
    assert_true(e.lam_bracket[0] < d.jump_lam && d.jump_lam <= e.lam_bracket[1]);
    assert_rel(e.lam, d.jump_lam, 1e-6);
    assert_true(e.iterations <= 45);
    assert_true(tp_counter_get("cont.locate_bisect") > b0);
    /* the jump is reported: f at the ends near 0.5 + eig and eig(lambda_j) */
    assert_true(e.jump);
    assert_true(e.f_bracket[0] > 0.4 && e.f_bracket[1] < 0);
    tp_event_clear(&e);
    tp_cont_free(&c);
}

/* ---- a location across a change of family -----------------------------
 * Two families of equilibria, y = 0 and u = l + F delta (delta = 0.01),
 * with E = (u - l - F delta)^2/2 + k(u - l) y^2/2: the curvature along y
 * is the state's, k = 0.5 (stable) on family 0 and -0.1 (unstable) on
 * family 1 (u - l above delta/2). Which family a corrector reaches is the
 * global F, a stand-in for the path of its Newton iterations. A point on
 * family 0, a step onto family 1 (its end has a negative eigenvalue: a
 * 0 -> 1 event), then the location with F = 0: as at 113k vertices (b4 at
 * 23.07 deg), where the step's chord corrector and the samples' fresh ones
 * reached different families, no sample crosses zero (f = 0.5 inside,
 * -0.1 at the far end), and the samples' lambda as s tends to the far end
 * is family 0's, delta / 2 off the end's - never within the tolerance.
 * The bracket in s must end it (to event_tol), located and marked a
 * jump, where the lambda test alone ran the 60 evaluations and stopped
 * unlocated. */
static int fam_F;
static double fam_k(const double *x, double l) { return x[0] - l > 0.005 ? -0.1 : 0.5; }
static double fam_E(const double *x, double l, void *p)
{
    const double e = x[0] - l - fam_F * 0.01;
    return 0.5 * e * e + 0.5 * fam_k(x, l) * x[1] * x[1];
}
static void fam_g(const double *x, double l, double *g, void *p)
{
    g[0] = x[0] - l - fam_F * 0.01;
    g[1] = fam_k(x, l) * x[1];
}
static void fam_gl(const double *x, double l, double *g, void *p) { g[0] = -1; g[1] = 0; }
static double fam_El(const double *x, double l, void *p) { return -(x[0] - l - fam_F * 0.01); }
static void fam_H(const double *x, double l, double *H, void *p)
{
    H[0] = 1;
    H[1] = H[2] = 0;
    H[3] = fam_k(x, l);
}
static void test_locate_across_families(void **s)
{
    dense d = { .n = 2, .E = fam_E, .g = fam_g, .gl = fam_gl, .El = fam_El, .H = fam_H };
    tp_cont_ops ops = dense_ops(&d);
    tp_cont_opts o = base_opts();
    o.event_tol = 1e-6;
    const double x0[2] = { 0, 0 };
    fam_F = 0;
    tp_cont *c = tp_cont_create(&ops, &o, x0, 0.0);
    assert_non_null(c);
    tp_cont_point pt;
    tp_reason why;
    int ev;
    assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
    assert_int_equal(ev, TP_EVENT_NONE);
    fam_F = 1;
    assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
    assert_int_equal(ev, TP_EVENT_BIFURCATION);
    fam_F = 0;
    tp_event e;
    assert_int_equal(tp_cont_locate(c, TP_EVENT_BIFURCATION, &e), TP_OK);
    fprintf(stderr, "families: located %d after %d evaluations at %.9g, bracket %.9g - %.9g (end %.9g), f %.3g %.3g, "
            "jump %d\n", e.located, e.iterations, e.lam, e.lam_bracket[0], e.lam_bracket[1], tp_cont_lambda(c),
            e.f_bracket[0], e.f_bracket[1], e.jump);
    assert_true(e.located);
    assert_true(e.jump);
    assert_true(e.iterations < 40); /* a bisection from ds ~ 0.07 to 1e-6 of lambda ~ 0.1: ~17 */
    /* the bracket's lambdas stay apart (the far end is family 1's point,
     * 0.005 below family 0's there): the lambda test could not end it */
    assert_true(fabs(e.lam_bracket[1] - e.lam_bracket[0]) > 1e-3);
    /* the located point: the last sample, next to the change */
    assert_true(e.lam == e.lam_bracket[0]);
    assert_true(e.f_bracket[0] > 0.4 && e.f_bracket[1] < 0);
    tp_event_clear(&e);
    tp_cont_free(&c);
}

/* The location's bracket ends are the two accepted points. Correcting to the
 * far end again is not needed, and it can fail where the step's own
 * corrector succeeded (a fresh Newton corrector against the step's chord
 * one, on an indefinite Hessian): it did at p_hat 0.126, leaving the bracket
 * without an end and the event unlocated. Here any gradient evaluated at the
 * accepted point's lambda, after the step, is NaN: the location must not need
 * one, and must still narrow the bracket to the event tolerance. */
static void test_locate_bracket_end_is_the_step(void **s)
{
    elastica el;
    dense d;
    tp_cont_ops ops;
    tp_cont_opts o;
    elastica40(&el, &d, &ops, &o);
    const double Pcr = e_Pcr(&el);
    int found;
    tp_event e;
    tp_cont *c = locate_first_bifurcation(&ops, &o, &d, 1, &e, &found);
    assert_true(found);
    assert_true(fabs(d.poison_lam - Pcr) > 1e-3 * Pcr);   /* the step passed P_cr */
    assert_true(e.located);
    assert_rel(e.lam, Pcr, 1e-8);
    assert_true(e.lam_bracket[0] <= e.lam_bracket[1]);
    assert_true(fabs(e.lam_bracket[1] - e.lam_bracket[0]) <= 2e-9 * Pcr);
    tp_event_clear(&e);
    tp_cont_free(&c);
}

/* opts.stop (cont.h): a step that finds the flag set returns
 * TP_ERR_INTERRUPTED and leaves the accepted point as it was, and so does a
 * location; cleared, the same calls give what an uninterrupted
 * continuation gives, to the bit (in one process the arithmetic is the
 * same), and the location still finds the closed-form critical load. */
static void test_stop_flag(void **s)
{
    elastica el;
    dense d;
    tp_cont_ops ops;
    tp_cont_opts o;
    elastica40(&el, &d, &ops, &o);
    volatile int flag = 0;
    tp_cont_opts os = o;
    os.stop = &flag;
    double x0[40] = { 0 }, xa[40];
    tp_cont *c = tp_cont_create(&ops, &os, x0, 0.5), *u = tp_cont_create(&ops, &o, x0, 0.5);
    assert_non_null(c);
    assert_non_null(u);
    tp_cont_point pt, pu;
    tp_reason why;
    int ev = 0, evu = 0, found = 0;
    for (int k = 0; k < 100 && !found; k++) {
        const double lam0 = tp_cont_lambda(c);
        memcpy(xa, tp_cont_x(c), sizeof xa);
        flag = 15;
        assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_ERR_INTERRUPTED);
        tp_error_clear();
        assert_true(tp_cont_lambda(c) == lam0);
        assert_memory_equal(tp_cont_x(c), xa, sizeof xa);
        flag = 0;
        assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
        assert_int_equal(tp_cont_step(u, &pu, &evu, &why), TP_OK);
        assert_true(pt.lam == pu.lam);
        assert_int_equal(ev, evu);
        if (ev == TP_EVENT_BIFURCATION) {
            tp_event e;
            flag = 15;
            assert_int_equal(tp_cont_locate(c, ev, &e), TP_ERR_INTERRUPTED);
            tp_error_clear();
            flag = 0;
            assert_int_equal(tp_cont_locate(c, ev, &e), TP_OK);
            assert_true(e.located);
            assert_rel(e.lam, e_Pcr(&el), 1e-8);
            tp_event_clear(&e);
            found = 1;
        }
    }
    assert_true(found);
    tp_cont_free(&c);
    tp_cont_free(&u);
}

/* dE/dlambda at fixed x along a branch equals the total derivative of the
 * equilibrium energy E*(lambda) (envelope theorem): checked on the stable
 * side of the fold system, u = sqrt(l - 1), where dE* / dl = -u. */
static void test_envelope(void **s)
{
    dense d = { .n = 2, .E = f_E, .g = f_g, .gl = f_gl, .El = f_El, .H = f_H };
    tp_cont_ops ops = dense_ops(&d);
    tp_cont_opts o = base_opts();
    o.ds0 = o.ds_max = 0.01;
    double x0[2] = { 1, 0.3 };
    tp_cont *c = tp_cont_create(&ops, &o, x0, 2.0);
    tp_cont_point p0, p1, p2;
    int ev;
    tp_reason why;
    assert_int_equal(tp_cont_describe(c, &p0), TP_OK);
    assert_int_equal(tp_cont_step(c, &p1, &ev, &why), TP_OK);
    assert_int_equal(tp_cont_step(c, &p2, &ev, &why), TP_OK);
    /* Central difference of E* at p1, second order in the (uneven) steps. */
    double fd = (p2.E - p0.E) / (p2.lam - p0.lam);
    assert_close(p1.dEdl, fd, 1e-3 * fabs(fd));
    tp_cont_free(&c);
}

/* Chord Newton (tp_cont_newton with chord, the switch's reference): the
 * elastica's buckled branch at P = 1.3 P_cr followed in eight load steps of
 * 0.5%, as bend_switch.c follows the known branch. Each step from the last
 * solution, with and without chord: both must converge (RMS residual below
 * 1e-12) to the same state (their distance below 1e-9: both are within
 * about ftol / lambda_min of the root, and the buckled branch well past
 * P_cr is not soft), the chord version with chord steps taken and fewer
 * factorizations (8 against 32 when written); at the round-off floor it
 * stops without a confirming factorization. */
static void test_chord_newton(void **s)
{
    elastica el = { .N = 10, .EI = 1.0, .h = 0.1 };
    dense d = { .n = el.N, .E = e_E, .g = e_g, .gl = e_gl, .El = e_El, .H = e_H, .p = &el };
    tp_cont_ops ops = dense_ops(&d);
    const double P0 = 1.3 * e_Pcr(&el);
    double xa[10], xb[10];
    for (int i = 0; i < el.N; i++) xa[i] = 0.8 * sin(M_PI * (i + 1) / (2.0 * el.N));
    int it;
    double res;
    assert_int_equal(tp_cont_newton(&ops, xa, P0, 1e-12, 1e-12, 50, 0, &it, &res), TP_OK);
    assert_true(res < 1e-12 && fabs(xa[el.N - 1]) > 0.1); /* buckled, not the straight state */
    memcpy(xb, xa, sizeof xa);
    int fa = 0, fb = 0;
    const long c0 = tp_counter_get("cont.chord_steps");
    for (int k = 1; k <= 8; k++) {
        const double P = P0 * (1 + 0.005 * k);
        d.nfactor = 0;
        assert_int_equal(tp_cont_newton(&ops, xa, P, 1e-12, 1e-12, 30, 0, &it, &res), TP_OK);
        assert_true(res < 1e-12);
        fa += d.nfactor;
        d.nfactor = 0;
        assert_int_equal(tp_cont_newton(&ops, xb, P, 1e-12, 1e-12, 30, TP_NEWTON_CHORD, &it, &res), TP_OK);
        assert_true(res < 1e-12);
        fb += d.nfactor;
        double dist = 0;
        for (int i = 0; i < el.N; i++) dist = fmax(dist, fabs(xa[i] - xb[i]));
        assert_true(dist < 1e-9);
    }
    fprintf(stderr, "chord Newton: %d factorizations against %d, %ld chord steps\n", fb, fa,
            tp_counter_get("cont.chord_steps") - c0);
    assert_true(tp_counter_get("cont.chord_steps") > c0);
    assert_true(fb < fa);

    /* The round-off floor: from the root moved by 1e-9, one Newton step
     * leaves a residual at round-off (quadratic convergence: ~1e-18 against
     * a floor ~1e-16) after a step of ~1e-9 > xtol. The chord step that
     * follows can no longer halve the residual but is itself below xtol:
     * converged, with one factorization, not a second to confirm it. */
    double root[10];
    memcpy(root, xb, sizeof xb);
    for (int i = 0; i < el.N; i++) xb[i] += 1e-9;
    const long fl0 = tp_counter_get("cont.newton_floor");
    d.nfactor = 0;
    const double P = P0 * 1.04;
    assert_int_equal(tp_cont_newton(&ops, xb, P, 1e-10, 1e-12, 30, TP_NEWTON_CHORD, &it, &res), TP_OK);
    assert_true(res < 1e-10);
    assert_int_equal(d.nfactor, 1);
    assert_int_equal(tp_counter_get("cont.newton_floor"), fl0 + 1);
    for (int i = 0; i < el.N; i++) assert_true(fabs(xb[i] - root[i]) < 1e-12);
}

/* ---- the step control's memory of a failed corrector ------------------
 * E = (x - l^2)^2 / 2, the branch x = l^2, with an edge to the corrector's
 * basin: the gradient is NaN wherever |x - l^2| > EDGE_U, so a step fails
 * exactly where its predictor leaves the band, at ds ~ sqrt(2 EDGE_U / k)
 * for the branch's curvature k, and the corrector converges in two or
 * three iterations inside it (with corr_target 5 every accepted step is
 * easy: the step grows by 1.5). Without the memory a failure at D is
 * followed by D/2, 0.75 D and a failure at 1.125 D: one failure per two
 * accepted points (38 on 67 points measured). With it, D/2, 0.75 D, then
 * the cap 0.8 D raised by 1.1 per point: a failure per five points where D
 * were constant (13 on 61); D varies along the branch, so the test allows
 * one per four. */
#define EDGE_U 1e-3
static double q_E(const double *x, double l, void *p) { return 0.5 * (x[0] - l * l) * (x[0] - l * l); }
static void q_g(const double *x, double l, double *g, void *p) { g[0] = x[0] - l * l; }
static void q_gl(const double *x, double l, double *g, void *p) { g[0] = -2 * l; }
static double q_El(const double *x, double l, void *p) { return -2 * l * (x[0] - l * l); }
static void q_H(const double *x, double l, double *H, void *p) { H[0] = 1; }
static int edge_grad(void *ctx, const double *x, double l, double *g)
{
    d_grad(ctx, x, l, g);
    if (fabs(x[0] - l * l) > EDGE_U) g[0] = NAN;
    return 0;
}
static void test_failed_step_memory(void **s)
{
    dense d = { .n = 1, .E = q_E, .g = q_g, .gl = q_gl, .El = q_El, .H = q_H };
    tp_cont_ops ops = dense_ops(&d);
    ops.gradient = edge_grad;
    tp_cont_opts o = base_opts();
    o.ds_max = 10;
    o.lam_min = -1;
    o.corr_target = 5;
    double x0 = 0;
    tp_cont *c = tp_cont_create(&ops, &o, &x0, 0.0);
    assert_non_null(c);
    const long f0 = tp_counter_get("cont.rejected_corrector"), c0 = tp_counter_get("cont.step_capped");
    int ev, steps = 0;
    tp_reason why;
    tp_cont_point pt;
    while (tp_cont_lambda(c) < 1.5) {
        assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
        assert_int_equal(why == TP_STEP_TOO_SMALL, 0);
        assert_close(tp_cont_x(c)[0], tp_cont_lambda(c) * tp_cont_lambda(c), 1e-10);
        steps++;
    }
    const long failed = tp_counter_get("cont.rejected_corrector") - f0;
    fprintf(stderr, "failed step memory: %d points, %ld failed correctors\n", steps, failed);
    assert_true(failed >= 1); /* the edge was met */
    assert_true(tp_counter_get("cont.step_capped") > c0);
    assert_true(4 * failed <= steps);
    tp_cont_free(&c);
}

/* ---- a failing corrector keeps the iterate that met ftol --------------
 * E = e^2 / 2 + eta y + (delta + beta e^2) y^2 / 2 + y^4 / 4 with
 * e = x - l^2: the branch x = l^2 and a soft coordinate y, held near 0 where
 * its force is eta = 5e-9 (ftol 1e-8). While the corrector converges in x,
 * beta e^2 stiffens y and its steps are small; once x has converged H_yy ~
 * delta + beta e^2 is tiny, and the full Newton step along y (0.35 here)
 * lands where y^3 raises the force past the divergence test (the 113k
 * wrinkles' phase mode, docs/DECISIONS.md: 1.2e-10 -> 1.7e-6). The
 * corrector fails, and must return its iterate before that step, which met
 * ftol: corrected in x (not the predictor, whose e is ~1e-3), y where the
 * step found it. Elsewhere the stall rule ends the corrector at the force
 * floor eta, and y creeps towards its root, -1.7e-3, by small stiffened
 * steps. Before the rule a point was accepted across the step along y. */
#define SOFT_ETA 5e-9
#define SOFT_DELTA 1e-8
#define SOFT_BETA 1e6
static double s_E(const double *x, double l, void *p)
{
    const double e = x[0] - l * l, y = x[1];
    return 0.5 * e * e + SOFT_ETA * y + 0.5 * (SOFT_DELTA + SOFT_BETA * e * e) * y * y + 0.25 * y * y * y * y;
}
static void s_g(const double *x, double l, double *g, void *p)
{
    const double e = x[0] - l * l, y = x[1];
    g[0] = e * (1 + SOFT_BETA * y * y);
    g[1] = SOFT_ETA + (SOFT_DELTA + SOFT_BETA * e * e) * y + y * y * y;
}
static void s_gl(const double *x, double l, double *g, void *p)
{
    const double e = x[0] - l * l, y = x[1];
    g[0] = -2 * l * (1 + SOFT_BETA * y * y);
    g[1] = -4 * l * SOFT_BETA * e * y;
}
static double s_El(const double *x, double l, void *p)
{
    const double e = x[0] - l * l, y = x[1];
    return -2 * l * e * (1 + SOFT_BETA * y * y);
}
static void s_H(const double *x, double l, double *H, void *p)
{
    const double e = x[0] - l * l, y = x[1];
    H[0] = 1 + SOFT_BETA * y * y;
    H[1] = H[2] = 2 * SOFT_BETA * e * y;
    H[3] = SOFT_DELTA + SOFT_BETA * e * e + 3 * y * y;
}
static void test_soft_mode_converged_iterate(void **s)
{
    dense d = { .n = 2, .E = s_E, .g = s_g, .gl = s_gl, .El = s_El, .H = s_H };
    tp_cont_ops ops = dense_ops(&d);
    tp_cont_opts o = base_opts();
    o.ftol = 1e-8;
    const double x0[2] = { 0, 0 };
    tp_cont *c = tp_cont_create(&ops, &o, x0, 0.0);
    assert_non_null(c);
    const long r0 = tp_counter_get("cont.corrector_returned"), f0 = tp_counter_get("cont.rejected_corrector");
    int ev, steps = 0;
    tp_reason why;
    tp_cont_point pt;
    double y_prev = 0;
    /* to l = 0.45, while y is still below 1e-5: beyond, its creep towards
     * the root stiffens the mode (3 y^2 ~ delta) and the case is another */
    while (tp_cont_lambda(c) < 0.45) {
        const long k0 = tp_counter_get("cont.corrector_returned");
        assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
        assert_int_equal(why == TP_STEP_TOO_SMALL, 0);
        const double *x = tp_cont_x(c), l = tp_cont_lambda(c);
        assert_true(fabs(x[0] - l * l) < 1e-6); /* corrected: the predictor is off by ~1e-3 */
        assert_true(fabs(x[1]) < 1e-5);         /* never across the step along y (0.35) */
        /* where the iterate was kept: y where the step found it */
        if (tp_counter_get("cont.corrector_returned") > k0) assert_true(fabs(x[1] - y_prev) < 1e-6);
        assert_true(pt.res < o.ftol);
        y_prev = x[1];
        steps++;
    }
    const long kept = tp_counter_get("cont.corrector_returned") - r0;
    fprintf(stderr, "soft mode: %d points, %ld returned to the converged iterate\n", steps, kept);
    assert_true(steps >= 5);
    assert_true(kept >= 1);
    assert_int_equal(tp_counter_get("cont.rejected_corrector"), f0);
    tp_cont_free(&c);
}

/* ---- several crossings seen in the corrector's own factorization -----
 * E = exp(x) - l x + sum_i [(c_i - l) y_i^2 / 2 + y_i^4 / 4]: the branch
 * x = log l, y = 0, along which four eigenvalues c_i - l cross zero
 * within 0.06 in l. H_xx = exp(x) = l changes enough over a step that the
 * chord corrector refactors, and that factorization's inertia (exact, at
 * an iterate of nearly the point's l) already shows the crossings. The
 * same branch is traced twice: with that inertia a corrector that sees
 * several crossings stops there and the step is cut, without the point's
 * inertia or eigen-solve; without it (the corrector's factorizations
 * report none) the step is cut after the point's eigen-solve. The points,
 * the rejections and the event must be the same, with one eigen-solve
 * fewer per early rejection (arclength.c, TPC_STOP_ON_CROSSINGS). */
static const double X_C[4] = { 2.0, 2.02, 2.04, 2.06 };
static double x_E(const double *x, double l, void *p)
{
    double e = exp(x[0]) - l * x[0];
    for (int i = 0; i < 4; i++) e += (X_C[i] - l) * x[1 + i] * x[1 + i] / 2 + pow(x[1 + i], 4) / 4;
    return e;
}
static void x_g(const double *x, double l, double *g, void *p)
{
    g[0] = exp(x[0]) - l;
    for (int i = 0; i < 4; i++) g[1 + i] = (X_C[i] - l) * x[1 + i] + pow(x[1 + i], 3);
}
static void x_gl(const double *x, double l, double *g, void *p)
{
    g[0] = -1;
    for (int i = 0; i < 4; i++) g[1 + i] = -x[1 + i];
}
static double x_El(const double *x, double l, void *p)
{
    double e = -x[0];
    for (int i = 0; i < 4; i++) e -= x[1 + i] * x[1 + i] / 2;
    return e;
}
static void x_H(const double *x, double l, double *H, void *p)
{
    memset(H, 0, sizeof(double) * 25);
    H[0] = exp(x[0]);
    for (int i = 0; i < 4; i++) H[(1 + i) * 5 + 1 + i] = X_C[i] - l + 3 * x[1 + i] * x[1 + i];
}
typedef struct crossing_run {
    double lam[64];
    int npt, neigs, rejected, early, multiplicity;
    double event_lam;
} crossing_run;
static void trace_crossings(int no_solve_inertia, crossing_run *r)
{
    dense d = { .n = 5, .E = x_E, .g = x_g, .gl = x_gl, .El = x_El, .H = x_H,
                .no_solve_inertia = no_solve_inertia };
    tp_cont_ops ops = dense_ops(&d);
    tp_cont_opts o = base_opts();
    o.ds0 = 0.8;
    o.ds_max = 1.0;
    o.corr_target = 12;
    o.corr_maxit = 30;
    o.nev = 5;
    o.event_tol = 1e-6;
    o.ftol = 1e-11;
    const double x0[5] = { log(1.2), 0, 0, 0, 0 };
    tp_cont *c = tp_cont_create(&ops, &o, x0, 1.2);
    assert_non_null(c);
    const long rj0 = tp_counter_get("cont.rejected_crossings"), e0 = tp_counter_get("cont.rejected_in_corrector");
    memset(r, 0, sizeof *r);
    tp_cont_point pt;
    tp_reason why;
    int ev;
    while (tp_cont_lambda(c) < 2.5 && r->npt < 64) {
        assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
        assert_int_equal(why == TP_STEP_TOO_SMALL, 0);
        r->lam[r->npt++] = pt.lam;
        if (ev == TP_EVENT_BIFURCATION && r->multiplicity == 0) {
            tp_event e;
            memset(&e, 0, sizeof e);
            assert_int_equal(tp_cont_locate(c, ev, &e), TP_OK);
            r->multiplicity = e.multiplicity;
            r->event_lam = e.lam;
            tp_event_clear(&e);
        }
    }
    r->neigs = d.neigs;
    r->rejected = (int)(tp_counter_get("cont.rejected_crossings") - rj0);
    r->early = (int)(tp_counter_get("cont.rejected_in_corrector") - e0);
    tp_cont_free(&c);
}
static void test_crossings_seen_by_the_corrector(void **s)
{
    static crossing_run a, b;
    trace_crossings(0, &a);
    trace_crossings(1, &b);
    fprintf(stderr, "crossings: %d points, %d rejections (%d early), %d eigen-solves against %d\n", a.npt,
            a.rejected, a.early, a.neigs, b.neigs);
    assert_true(a.early >= 1);
    assert_int_equal(b.early, 0);
    assert_int_equal(a.rejected, b.rejected);
    assert_int_equal(a.npt, b.npt);
    for (int i = 0; i < a.npt; i++) assert_true(a.lam[i] == b.lam[i]);
    assert_int_equal(a.neigs, b.neigs - a.early);
    /* the event: the first crossing, at l = 2, or a multiple one bracketing it */
    assert_true(a.multiplicity >= 1 && a.event_lam == b.event_lam);
    assert_true(a.event_lam > 1.99 && a.event_lam < 2.07);
}

/* ---- the corrector below ftol keeps its factorization -----------------
 * E = exp(x) - l x, the branch x = log l, H = l. The solves are off by a
 * factor 2.5 (solve_scale 1.5), so every corrector step contracts the
 * error by 0.3 - 0.45 whether its factorization is fresh or not: the
 * chord rule (refactor unless the residual fell fourfold) would refactor
 * at every iteration, also below ftol, where only a step below xtol is
 * missing. There the factorization in place must stay
 * ("cont.floor_chord"): no corrector factorization at a force below ftol,
 * and every point on the branch to xtol (after a last step s below xtol
 * at a contraction q <= 1/2 the error left is s q / (1 - q) <= s). */
static double c_E(const double *x, double l, void *p) { return exp(x[0]) - l * x[0]; }
static void c_g(const double *x, double l, double *g, void *p) { g[0] = exp(x[0]) - l; }
static void c_gl(const double *x, double l, double *g, void *p) { g[0] = -1; }
static double c_El(const double *x, double l, void *p) { return -x[0]; }
static void c_H(const double *x, double l, double *H, void *p) { H[0] = exp(x[0]); }
static void test_floor_keeps_the_factorization(void **s)
{
    dense d = { .n = 1, .E = c_E, .g = c_g, .gl = c_gl, .El = c_El, .H = c_H, .solve_scale = 1.5 };
    tp_cont_ops ops = dense_ops(&d);
    tp_cont_opts o = base_opts();
    o.ftol = 1e-6;
    o.xtol = 1e-7; /* every step below ftol is within TP_FLOOR_CHORD xtol */
    o.corr_maxit = 40;
    o.corr_target = 30;
    o.nev = 0;
    d.ftol_seen = o.ftol;
    const double x0[1] = { log(1.2) };
    tp_cont *c = tp_cont_create(&ops, &o, x0, 1.2);
    assert_non_null(c);
    const long f0 = tp_counter_get("cont.floor_chord");
    tp_cont_point pt;
    tp_reason why;
    int ev, npt = 0;
    while (tp_cont_lambda(c) < 2.5 && npt < 200) {
        assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
        assert_int_equal(why == TP_STEP_TOO_SMALL, 0);
        assert_true(pt.res < o.ftol);
        assert_true(fabs(tp_cont_x(c)[0] - log(pt.lam)) < o.xtol);
        npt++;
    }
    const long kept = tp_counter_get("cont.floor_chord") - f0;
    fprintf(stderr, "floor: %d points, %ld chord steps kept below ftol, %d corrector factorizations below it\n", npt,
            kept, d.nfactor_below);
    assert_true(npt > 3 && kept >= npt);
    assert_int_equal(d.nfactor_below, 0);
    tp_cont_free(&c);
}

/* ---- a crossing inside the floor shift's blind band -----------------
 * E = (x - l)^2/2 + (1 - x) y^2/2 + y^4/4 + (mu - y^2) z^2/2 + z^4/4, with
 * every factorization of H + 0.02 I (the tube's floor shift, run.h, made
 * large). On the branch x = l, y = z = 0 the eigenvalue 1 - l crosses zero
 * at l = 1, a supercritical pitchfork (eliminating x: (1 - l) y^2/2 + y^4/8,
 * so y^2 = 2 (l - 1)); the shifted inertia sees it only past l = 1.02. On
 * the bifurcated branch z's eigenvalue mu - y^2 = mu - 2 (l - 1) falls
 * below zero at l = 1 + mu/2 = 1.005 and below -0.02 only at 1.015. Counted
 * from the eigenvalues (stability.c), the event is found at the first point
 * past l = 1 and located there; the inertia alone finds it at the first
 * point past 1.02 and locates it at 1.02. The switch just past the event
 * accepts the bifurcated state where it is stable (dlam 0.004: mu - y^2 =
 * 0.002) and rejects it as unstable where z's eigenvalue lies in the band
 * (dlam 0.01: -0.01), though the inertia of H + 0.02 I calls it stable. */
#define BAND_MU 0.01
static double b_E(const double *x, double l, void *p)
{
    const double y = x[1], z = x[2];
    return 0.5 * (x[0] - l) * (x[0] - l) + 0.5 * (1 - x[0]) * y * y + 0.25 * y * y * y * y +
           0.5 * (BAND_MU - y * y) * z * z + 0.25 * z * z * z * z;
}
static void b_g(const double *x, double l, double *g, void *p)
{
    const double y = x[1], z = x[2];
    g[0] = x[0] - l - 0.5 * y * y;
    g[1] = (1 - x[0]) * y + y * y * y - y * z * z;
    g[2] = (BAND_MU - y * y) * z + z * z * z;
}
static void b_gl(const double *x, double l, double *g, void *p) { g[0] = -1; g[1] = g[2] = 0; }
static double b_El(const double *x, double l, void *p) { return -(x[0] - l); }
static void b_H(const double *x, double l, double *H, void *p)
{
    const double y = x[1], z = x[2];
    H[0] = 1;
    H[1] = H[3] = -y;
    H[2] = H[6] = 0;
    H[4] = 1 - x[0] + 3 * y * y - z * z;
    H[5] = H[7] = -2 * y * z;
    H[8] = BAND_MU - y * y + 3 * z * z;
}
/* Traces from l = 0.95 to the first event; returns the continuation there
 * and the last point before it (*l_before) and the event's point (*l_at). */
static tp_cont *band_first_event(tp_cont_ops *ops, double *l_before, double *l_at)
{
    tp_cont_opts o = base_opts();
    o.ds0 = 0.004;
    o.ds_max = 0.006;
    o.nev = 3;
    o.ftol = 1e-12;
    const double x0[3] = { 0.95, 0, 0 };
    tp_cont *c = tp_cont_create(ops, &o, x0, 0.95);
    assert_non_null(c);
    tp_cont_point pt;
    tp_reason why;
    int ev = TP_EVENT_NONE, steps = 0;
    *l_before = 0.95;
    while (ev == TP_EVENT_NONE && steps++ < 100) {
        *l_before = tp_cont_lambda(c);
        assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
        assert_int_equal(why, TP_CONVERGED);
    }
    assert_int_equal(ev, TP_EVENT_BIFURCATION);
    *l_at = pt.lam;
    return c;
}
static void test_crossing_inside_the_floor_band(void **s)
{
    dense d = { .n = 3, .E = b_E, .g = b_g, .gl = b_gl, .El = b_El, .H = b_H, .floor = 0.02 };
    tp_cont_ops ops = dense_ops(&d);
    tp_cont_opts o = base_opts();
    o.ftol = 1e-9; /* the switch's Newton polish solves with H + 0.02 I: it contracts by 0.7 - 0.5 a step */
    double lb, la;
    const long n0 = tp_counter_get("cont.neg_from_eigs");
    tp_cont *c = band_first_event(&ops, &lb, &la);
    assert_true(lb < 1 && la > 1 && la < 1.02);
    assert_true(tp_counter_get("cont.neg_from_eigs") > n0);
    tp_event e;
    assert_int_equal(tp_cont_locate(c, TP_EVENT_BIFURCATION, &e), TP_OK);
    fprintf(stderr, "band: event between %.6f and %.6f, located at %.12f\n", lb, la, e.lam);
    assert_true(e.located && fabs(e.lam - 1) < 1e-8);
    assert_non_null(e.mode);
    assert_true(fabs(e.mode[1]) > 0.999);
    /* the switch: the state where it is stable, and the rejection where
     * its eigenvalue lies in (-0.02, 0) */
    const double amp = 0.08; /* y ~ 0.14: the bifurcated state at dlam 0.01 */
    double xs[3], Es, xref[3];
    for (int k = 0; k < 2; k++) {
        const double dl = k == 0 ? 0.004 : 0.01, l = e.lam + dl;
        xref[0] = l;
        xref[1] = xref[2] = 0;
        const long u0 = tp_counter_get("switch.rejected_unstable");
        int found;
        assert_int_equal(tp_cont_switch(&ops, &o, &e, dl, amp, NULL, xref, b_E(xref, l, NULL), 1e-3, xs, &found, &Es),
                         TP_OK);
        const long unstable = tp_counter_get("switch.rejected_unstable") - u0;
        fprintf(stderr, "band: switch at dlam %.3f: found %d, y %.6f against %.6f, %ld rejected unstable\n", dl,
                found, xs[1], sqrt(2 * (l - 1)), unstable);
        if (k == 0) {
            assert_int_equal(found, TP_SWITCH_FOUND);
            assert_int_equal(unstable, 0);
            /* to the force over the smallest eigenvalue: 1e-9 sqrt(3) / 0.008 */
            assert_true(fabs(fabs(xs[1]) - sqrt(2 * (l - 1))) < 1e-6 && fabs(xs[2]) < 1e-6);
        } else {
            assert_int_equal(found, TP_SWITCH_RUNAWAY); /* lower and away, but a saddle */
            assert_int_equal(unstable, 2);
            assert_true(fabs(fabs(xs[1]) - sqrt(2 * (l - 1))) < 1e-6 && fabs(xs[2]) < 1e-6);
        }
    }
    tp_event_clear(&e);
    tp_cont_free(&c);
    /* the inertia alone (no eigenvalues): the crossing seen past 1.02 */
    ops.eigs = NULL;
    c = band_first_event(&ops, &lb, &la);
    assert_true(lb < 1.02 && la > 1.02);
    assert_int_equal(tp_cont_locate(c, TP_EVENT_BIFURCATION, &e), TP_OK);
    fprintf(stderr, "band, inertia alone: event between %.6f and %.6f, located at %.9f\n", lb, la, e.lam);
    assert_true(fabs(e.lam - 1.02) < 1e-6);
    tp_event_clear(&e);
    tp_cont_free(&c);
}

/* ---- Newton that stalls stops (TP_NEWTON_STOP_STALLED) -------------
 * E = u^2/2 + mu v^2/2, mu = -0.019, factorizations of H + 0.02 I: along v
 * the step is -19 times Newton's (H + s I has 0.001 there), as on the
 * switch's reference past a secondary event, where an eigenvalue of the
 * unstable branch sits just below -s. From (1, -0.2 / mu) the damping
 * finds a decrease only at a = 1/64 (u falls by a/1.02, the force along v
 * grows by 19 a), 0.15% of the residual; the next step raises it at every
 * length. The flag stops after the first: the same state and residual,
 * one factorization and its failed line search (30 gradients) fewer. */
#define STALL_MU (-0.019)
static double st_E(const double *x, double l, void *p) { return 0.5 * x[0] * x[0] + 0.5 * STALL_MU * x[1] * x[1]; }
static void st_g(const double *x, double l, double *g, void *p) { g[0] = x[0]; g[1] = STALL_MU * x[1]; }
static void st_gl(const double *x, double l, double *g, void *p) { g[0] = g[1] = 0; }
static double st_El(const double *x, double l, void *p) { return 0; }
static void st_H(const double *x, double l, double *H, void *p)
{
    H[0] = 1;
    H[1] = H[2] = 0;
    H[3] = STALL_MU;
}
static void test_newton_stops_stalled(void **s)
{
    double xs[2][2], res[2];
    int it[2], nf[2];
    long stalled[2];
    for (int k = 0; k < 2; k++) {
        dense d = { .n = 2, .E = st_E, .g = st_g, .gl = st_gl, .El = st_El, .H = st_H, .floor = 0.02 };
        tp_cont_ops ops = dense_ops(&d);
        xs[k][0] = 1;
        xs[k][1] = -0.2 / STALL_MU;
        const long s0 = tp_counter_get("cont.newton_stalled");
        assert_int_equal(tp_cont_newton(&ops, xs[k], 0.0, 1e-9, 1e-12, 10, k ? TP_NEWTON_STOP_STALLED : 0, &it[k],
                                        &res[k]),
                         TP_OK);
        stalled[k] = tp_counter_get("cont.newton_stalled") - s0;
        nf[k] = d.nfactor;
    }
    fprintf(stderr, "stalled Newton: %d factorizations, residual %.6e; stopped at the stall: %d, %.6e\n", nf[0],
            res[0], nf[1], res[1]);
    assert_int_equal(stalled[0], 0);
    assert_int_equal(stalled[1], 1);
    assert_int_equal(it[0], 1);
    assert_int_equal(it[1], 1);
    assert_int_equal(nf[1], 1);
    assert_int_equal(nf[0], 2);
    assert_true(res[0] == res[1] && xs[0][0] == xs[1][0] && xs[0][1] == xs[1][1]);
    assert_true(res[1] > 1e-9 && res[1] < sqrt(1.04 / 2));
}

/* ---- a factorization in place that cannot solve is redone ------------
 * E = F(e) + mu e^2 / 2, F' = atan, e = x - l^2, mu = 0.01: the branch x =
 * l^2, with H = 1 / (1 + e^2) + mu soft away from it. From (0, 0) (tangent
 * (0, 1)) the first trial, ds = sqrt(5), lands at e = -5, where the chord
 * step is slow; the fresh Newton step from e = -3.6 overshoots to 12.7,
 * and Newton ends in a cycle at |e| ~ 155 (force 3.1, below the divergence
 * test's 10 times the first: only corr_maxit stops it). The
 * natural-parameter fallback then fails and leaves its factorization
 * unusable, as the tube's descent leaves a failed LL^T where it meets an
 * indefinite H. The halved step's corrector starts from that
 * factorization: it must refactor at its iterate, not solve the bordered
 * system whole (a singular H is what that is for; at 113k vertices its LU
 * costs 4 - 5 factorizations). */
#define A_MU 0.01
static double a_E(const double *x, double l, void *p)
{
    const double e = x[0] - l * l;
    return e * atan(e) - 0.5 * log1p(e * e) + 0.5 * A_MU * e * e;
}
static void a_g(const double *x, double l, double *g, void *p)
{
    const double e = x[0] - l * l;
    g[0] = atan(e) + A_MU * e;
}
static void a_gl(const double *x, double l, double *g, void *p)
{
    const double e = x[0] - l * l;
    g[0] = -2 * l * (1 / (1 + e * e) + A_MU);
}
static double a_El(const double *x, double l, void *p)
{
    const double e = x[0] - l * l;
    return -2 * l * (atan(e) + A_MU * e);
}
static void a_H(const double *x, double l, double *H, void *p)
{
    const double e = x[0] - l * l;
    H[0] = 1 / (1 + e * e) + A_MU;
}
static int failing_descent(void *ctx, double *x, double l, int *iters, double *res, int *ok)
{
    dense *d = ctx;
    d->unusable = 1;
    *iters = 1;
    *res = 1;
    *ok = 0;
    return TP_OK;
}
/* The scene from (0, 0) with the natural-parameter fallback `descent`. */
static tp_cont *atan_scene(dense *d, int (*descent)(void *, double *, double, int *, double *, int *))
{
    *d = (dense){ .n = 1, .E = a_E, .g = a_g, .gl = a_gl, .El = a_El, .H = a_H, .descent_res = d->descent_res };
    tp_cont_ops ops = dense_ops(d);
    ops.minimize = descent;
    tp_cont_opts o = base_opts();
    o.ds0 = sqrt(5.0);
    o.ds_max = 3;
    o.max_angle = 1.5; /* the tangent turns atan(2 l) over the step */
    o.nev = 0;
    const double x0[1] = { 0 };
    tp_cont *c = tp_cont_create(&ops, &o, x0, 0.0);
    assert_non_null(c);
    return c;
}
static void test_unusable_factorization_redone(void **s)
{
    dense d = { 0 };
    tp_cont *c = atan_scene(&d, failing_descent);
    const long n0 = tp_counter_get("cont.natural"), u0 = tp_counter_get("cont.refactor_unusable"),
               b0 = tp_counter_get("test.bsolve");
    tp_cont_point pt;
    tp_reason why;
    int ev;
    assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
    assert_int_equal(why, TP_CONVERGED);
    const double l = tp_cont_lambda(c), x = tp_cont_x(c)[0];
    fprintf(stderr, "unusable factorization: l %.6g, x - l^2 = %.3e, %ld natural, %ld refactored, %ld bordered\n", l,
            x - l * l, tp_counter_get("cont.natural") - n0, tp_counter_get("cont.refactor_unusable") - u0,
            tp_counter_get("test.bsolve") - b0);
    assert_true(tp_counter_get("cont.natural") > n0);          /* the first trial failed */
    assert_true(tp_counter_get("cont.refactor_unusable") > u0); /* the next one refactored */
    assert_int_equal(tp_counter_get("test.bsolve"), b0);         /* and solved no bordered system */
    assert_true(fabs(x - l * l) < 1e-10);
    tp_cont_free(&c);
}

/* ---- a descent stopped below ftol by its own limit is accepted --------
 * The scene of the test above, whose first trial's corrector fails; the
 * descent reaches the branch (x = l^2, force 0 to round-off) but reports
 * itself unconverged, as Newton does at its iteration limit when the force
 * fell below ftol on a step above xtol. The continuation accepts that
 * point at the predictor's lambda ("cont.natural_force_met") instead of
 * halving the step; the same descent reporting a force above ftol is
 * rejected. */
static int stopped_descent(void *ctx, double *x, double l, int *iters, double *res, int *ok)
{
    dense *d = ctx;
    x[0] = l * l;
    double g[1];
    d->g(x, l, g, d->p);
    *iters = 50;
    *res = d->descent_res > 0 ? d->descent_res : fabs(g[0]);
    *ok = 0;
    return TP_OK;
}
static void test_descent_below_ftol_accepted(void **s)
{
    for (int above = 0; above < 2; above++) {
        dense d = { .descent_res = above ? 1e3 * base_opts().ftol : 0 };
        tp_cont *c = atan_scene(&d, stopped_descent);
        const long m0 = tp_counter_get("cont.natural_force_met"), r0 = tp_counter_get("cont.rejected");
        tp_cont_point pt;
        tp_reason why;
        int ev;
        assert_int_equal(tp_cont_step(c, &pt, &ev, &why), TP_OK);
        assert_int_equal(why, TP_CONVERGED);
        const double l = tp_cont_lambda(c), x = tp_cont_x(c)[0];
        const long met = tp_counter_get("cont.natural_force_met") - m0, rej = tp_counter_get("cont.rejected") - r0;
        fprintf(stderr, "descent %s ftol: l %.6g, %ld accepted below ftol, %ld rejections\n", above ? "above" : "below",
                l, met, rej);
        assert_true(fabs(x - l * l) < 1e-10);
        if (!above) {
            assert_int_equal(met, 1);
            assert_int_equal(rej, 0);
            assert_true(fabs(l - sqrt(5.0)) < 1e-12); /* the first trial's lambda: tangent (0, 1), ds sqrt(5) */
        } else {
            assert_int_equal(met, 0);
            assert_true(rej >= 1);
        }
        tp_cont_free(&c);
    }
}

int main(void)
{
    const struct CMUnitTest t[] = {
        cmocka_unit_test(test_fold_from_unstable),
        cmocka_unit_test(test_shrink_stops_at_ds_min),
        cmocka_unit_test(test_follow_subcritical),
        cmocka_unit_test(test_switch_polish_undone),
        cmocka_unit_test(test_fold_from_stable),
        cmocka_unit_test(test_tangent_after_shifted_eigs),
        cmocka_unit_test(test_start_on_the_fold),
        cmocka_unit_test(test_elastica_pitchfork),
        cmocka_unit_test(test_bifurcation_on_a_step),
        cmocka_unit_test(test_locate_bracket_end_is_the_step),
        cmocka_unit_test(test_locate_across_a_jump),
        cmocka_unit_test(test_locate_across_families),
        cmocka_unit_test(test_envelope),
        cmocka_unit_test(test_chord_newton),
        cmocka_unit_test(test_stop_flag),
        cmocka_unit_test(test_failed_step_memory),
        cmocka_unit_test(test_soft_mode_converged_iterate),
        cmocka_unit_test(test_crossings_seen_by_the_corrector),
        cmocka_unit_test(test_floor_keeps_the_factorization),
        cmocka_unit_test(test_crossing_inside_the_floor_band),
        cmocka_unit_test(test_newton_stops_stalled),
        cmocka_unit_test(test_unusable_factorization_redone),
        cmocka_unit_test(test_descent_below_ftol_accepted),
    };
    return cmocka_run_group_tests(t, NULL, NULL);
}
