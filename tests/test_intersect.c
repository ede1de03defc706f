/* test_intersect.c - self-intersection search (analysis/intersect.h).
 *
 * The pair test is checked against a closed-form crossing and, on random
 * triangles, against the separating-axis theorem (two triangles are
 * disjoint iff their projections on one of n_a, n_b, e_a,i x e_b,j are
 * disjoint), an independent criterion. The hashed search is checked
 * against an O(nt^2) brute force over the same pair test: the counts and
 * the lexicographically first stored pairs must agree exactly (the search
 * promises exactly those pairs). Geometry: the generated tube (R0 = 1,
 * L0 = 3, edge 0.2) is clean; a bump map pushes the bottom through the top
 * where A b(z) >= 2 (derived at bump_state); two tubes far apart, crossing,
 * and mirrored with a gap of +-1e-3 edge. */
#include "testutil.h"

#include <limits.h>
#include <string.h>

#include "analysis/intersect.h"

/* ---- helpers ------------------------------------------------------------ */

static tp_mesh *tube(double edge, long nvert)
{
    tp_mesh_opts o = {.R0 = 1, .L0 = 3, .edge = edge, .nvert = nvert, .align = TP_ALIGN_CIRCUMFERENTIAL};
    tp_mesh *m = tp_mesh_create(&o);
    if (!m) fail_msg("tp_mesh_create: %s", tp_error_msg());
    return m;
}

static double max_edge(const tp_mesh *m)
{
    tp_mesh_quality q;
    tp_mesh_quality_get(m, &q);
    return q.edge_max;
}

static void tri_pts(const tp_mesh *m, const double *x, int t, const double *P[3])
{
    for (int i = 0; i < 3; i++) P[i] = x + 3 * (size_t)m->tri[3 * t + i];
}

/* Brute force: all pairs (t < u) of searched triangles sharing no vertex,
 * lexicographic order; the first TP_ISECT_NSTORE kept. */
typedef struct brute {
    long n;
    int pair[TP_ISECT_NSTORE][2];
} brute;

static void brute_force(const tp_mesh *m, const double *x, const unsigned char *mask, brute *B)
{
    B->n = 0;
    double *bb = malloc(6 * (size_t)m->nt * sizeof *bb);
    assert_non_null(bb);
    for (int t = 0; t < m->nt; t++)
        for (int c = 0; c < 3; c++) {
            double a = x[3 * m->tri[3 * t] + c], b = x[3 * m->tri[3 * t + 1] + c], d = x[3 * m->tri[3 * t + 2] + c];
            bb[6 * t + c] = fmin(a, fmin(b, d));
            bb[6 * t + 3 + c] = fmax(a, fmax(b, d));
        }
    for (int t = 0; t < m->nt; t++) {
        const int *tv = m->tri + 3 * t;
        if (mask && !mask[tv[0]] && !mask[tv[1]] && !mask[tv[2]]) continue;
        for (int u = t + 1; u < m->nt; u++) {
            const int *uv = m->tri + 3 * u;
            if (mask && !mask[uv[0]] && !mask[uv[1]] && !mask[uv[2]]) continue;
            int sep = 0, share = 0;
            for (int c = 0; c < 3; c++)
                if (bb[6 * t + c] > bb[6 * u + 3 + c] || bb[6 * u + c] > bb[6 * t + 3 + c]) sep = 1;
            for (int i = 0; i < 9; i++)
                if (tv[i / 3] == uv[i % 3]) share = 1;
            if (sep || share) continue;
            const double *P[3], *Q[3];
            tri_pts(m, x, t, P);
            tri_pts(m, x, u, Q);
            if (!tp_isect_tri_tri(P, Q, NULL)) continue;
            if (B->n < TP_ISECT_NSTORE) {
                B->pair[B->n][0] = t;
                B->pair[B->n][1] = u;
            }
            B->n++;
        }
    }
    free(bb);
}

static void assert_matches_brute(const tp_isect_out *o, const brute *B)
{
    assert_int_equal(o->npairs, B->n);
    assert_int_equal(o->nstored, B->n < TP_ISECT_NSTORE ? B->n : TP_ISECT_NSTORE);
    for (int i = 0; i < o->nstored; i++) {
        assert_int_equal(o->pair[i][0], B->pair[i][0]);
        assert_int_equal(o->pair[i][1], B->pair[i][1]);
    }
}

/* p lies on triangle T: plane distance and barycentrics within round-off
 * (1e-12 of the unit-scale coordinates, far above the ~1e-16 error of the
 * interpolated crossing point). */
static void assert_on_tri(const double *p, const double *const T[3])
{
    double e1[3], e2[3], N[3], r[3];
    for (int c = 0; c < 3; c++) {
        e1[c] = T[1][c] - T[0][c];
        e2[c] = T[2][c] - T[0][c];
        r[c] = p[c] - T[0][c];
    }
    N[0] = e1[1] * e2[2] - e1[2] * e2[1];
    N[1] = e1[2] * e2[0] - e1[0] * e2[2];
    N[2] = e1[0] * e2[1] - e1[1] * e2[0];
    double nn = N[0] * N[0] + N[1] * N[1] + N[2] * N[2];
    assert_close((N[0] * r[0] + N[1] * r[1] + N[2] * r[2]) / sqrt(nn), 0, 1e-12);
    for (int k = 0; k < 3; k++) {
        const double *A = T[(k + 1) % 3], *C = T[(k + 2) % 3];
        double e[3] = {C[0] - A[0], C[1] - A[1], C[2] - A[2]}, s[3] = {p[0] - A[0], p[1] - A[1], p[2] - A[2]};
        double cr[3] = {e[1] * s[2] - e[2] * s[1], e[2] * s[0] - e[0] * s[2], e[0] * s[1] - e[1] * s[0]};
        assert_true((N[0] * cr[0] + N[1] * cr[1] + N[2] * cr[2]) / nn >= -1e-12);
    }
}

/* Bump state: vertices with y < 0 move by y -> y + A b(z) (y/R0)^2,
 * b(z) = cos^2(pi (z - zc)/(2 w)) on |z - zc| < w (C1 in z and, through
 * the y^2 factor, across y = 0). The bottom point at height y0 < 0 reaches
 * y0 + A b y0^2 while the top above it is at -y0; it has passed through
 * when A b |y0| >= 2, possible only where A b >= 2, i.e.
 * |z - zc| <= (2 w/pi) acos(sqrt(2/A)) =: zhalf. */
#define BUMP_A 3.0
#define BUMP_ZC 1.5
#define BUMP_W 0.6

static double bump_zhalf(void) { return 2 * BUMP_W / M_PI * acos(sqrt(2 / BUMP_A)); }

static double *bump_state(const tp_mesh *m)
{
    double *x = malloc(3 * (size_t)m->nv * sizeof *x);
    assert_non_null(x);
    memcpy(x, m->x0, 3 * (size_t)m->nv * sizeof *x);
    for (int v = 0; v < m->nv; v++) {
        double y = x[3 * v + 1], u = x[3 * v + 2] - BUMP_ZC;
        if (y >= 0 || fabs(u) >= BUMP_W) continue;
        double c = cos(M_PI * u / (2 * BUMP_W));
        x[3 * v + 1] = y + BUMP_A * c * c * y * y;
    }
    return x;
}

/* Two copies of a tube; the second is x -> (mirror ? 2 c - x : x + c),
 * with its triangles reversed when mirrored (orientation is not used by
 * the search, but the copy stays a consistently oriented surface). */
static tp_mesh pair_mesh(const tp_mesh *m, double c, int mirror)
{
    tp_mesh p;
    memset(&p, 0, sizeof p);
    p.nv = 2 * m->nv;
    p.nt = 2 * m->nt;
    p.x0 = malloc(3 * (size_t)p.nv * sizeof *p.x0);
    p.tri = malloc(3 * (size_t)p.nt * sizeof *p.tri);
    assert_non_null(p.x0);
    assert_non_null(p.tri);
    memcpy(p.x0, m->x0, 3 * (size_t)m->nv * sizeof *p.x0);
    memcpy(p.tri, m->tri, 3 * (size_t)m->nt * sizeof *p.tri);
    for (int v = 0; v < m->nv; v++) {
        double *q = p.x0 + 3 * (size_t)(m->nv + v);
        q[0] = mirror ? 2 * c - m->x0[3 * v] : m->x0[3 * v] + c;
        q[1] = m->x0[3 * v + 1];
        q[2] = m->x0[3 * v + 2];
    }
    for (int t = 0; t < m->nt; t++) {
        int *d = p.tri + 3 * (size_t)(m->nt + t);
        d[0] = m->tri[3 * t] + m->nv;
        d[1] = m->tri[3 * t + (mirror ? 2 : 1)] + m->nv;
        d[2] = m->tri[3 * t + (mirror ? 1 : 2)] + m->nv;
    }
    return p;
}

static void pair_free(tp_mesh *p)
{
    free(p->x0);
    free(p->tri);
}

static void find_ok(tp_isect_ws *w, const double *x, const unsigned char *mask, tp_isect_out *o)
{
    int rc = tp_isect_find(w, x, mask, o);
    if (rc != TP_OK) fail_msg("tp_isect_find: %d %s", rc, tp_error_msg());
}

/* ---- the pair test ---------------------------------------------------- */

static void test_tri_tri_closed_form(void **state)
{
    (void)state;
    double a0[3] = {0, 0, 0}, a1[3] = {1, 0, 0}, a2[3] = {0, 1, 0};
    const double *A[3] = {a0, a1, a2};
    /* B meets z = 0 in the segment from (1/4, 1/4) to (5, 5), which lies in
     * A for x = y in [1/4, 1/2]. */
    double b0[3] = {0.25, 0.25, -1}, b1[3] = {0.25, 0.25, 1}, b2[3] = {5, 5, 0};
    const double *B[3] = {b0, b1, b2};
    double p[3];
    assert_int_equal(tp_isect_tri_tri(A, B, p), 1);
    assert_close(p[2], 0, 1e-15);
    assert_close(p[0], p[1], 1e-15);
    assert_true(p[0] >= 0.25 - 1e-15 && p[0] <= 0.5 + 1e-15);
    assert_int_equal(tp_isect_tri_tri(B, A, p), 1);
    assert_true(p[0] >= 0.25 - 1e-15 && p[0] <= 0.5 + 1e-15);

    /* Parallel copy 1e-3 above, slightly tilted: no crossing. */
    double c0[3] = {0.1, 0.1, 1e-3}, c1[3] = {1.1, 0.1, 1.2e-3}, c2[3] = {0.1, 1.1, 0.8e-3};
    const double *C[3] = {c0, c1, c2};
    assert_int_equal(tp_isect_tri_tri(A, C, NULL), 0);
    /* The same tilted copy lowered to cross z = 0 inside A (heights
     * +-1e-4 at its corners): a shallow crossing is still found. */
    double d0[3] = {0.1, 0.1, 1e-4}, d1[3] = {0.6, 0.1, -1e-4}, d2[3] = {0.1, 0.6, 1e-4};
    const double *D[3] = {d0, d1, d2};
    assert_int_equal(tp_isect_tri_tri(A, D, p), 1);
    assert_on_tri(p, A);
    assert_on_tri(p, D);
    /* Exactly coplanar overlap is contact, not penetration (documented). */
    double e0[3] = {0.2, 0.2, 0}, e1[3] = {1.2, 0.2, 0}, e2[3] = {0.2, 1.2, 0};
    const double *E[3] = {e0, e1, e2};
    assert_int_equal(tp_isect_tri_tri(A, E, NULL), 0);
    /* Touching at a point (B's vertex on A's interior) is contact. */
    double f0[3] = {0.3, 0.3, 0}, f1[3] = {0.3, 0.3, 1}, f2[3] = {1, 1, 1};
    const double *F[3] = {f0, f1, f2};
    assert_int_equal(tp_isect_tri_tri(A, F, NULL), 0);
    /* Degenerate (collinear) triangle: never hit. */
    double g0[3] = {0.2, 0.2, -1}, g1[3] = {0.2, 0.2, 0}, g2[3] = {0.2, 0.2, 1};
    const double *G[3] = {g0, g1, g2};
    assert_int_equal(tp_isect_tri_tri(A, G, NULL), 0);
}

/* Largest separation of the projections over the 11 SAT axes. */
static double sat_separation(const double *const A[3], const double *const B[3])
{
    double ea[3][3], eb[3][3], ax[11][3];
    for (int i = 0; i < 3; i++)
        for (int c = 0; c < 3; c++) {
            ea[i][c] = A[(i + 1) % 3][c] - A[i][c];
            eb[i][c] = B[(i + 1) % 3][c] - B[i][c];
        }
#define CROSS(u, v, r)                          \
    do {                                        \
        (r)[0] = (u)[1] * (v)[2] - (u)[2] * (v)[1]; \
        (r)[1] = (u)[2] * (v)[0] - (u)[0] * (v)[2]; \
        (r)[2] = (u)[0] * (v)[1] - (u)[1] * (v)[0]; \
    } while (0)
    CROSS(ea[0], ea[1], ax[0]);
    CROSS(eb[0], eb[1], ax[1]);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) CROSS(ea[i], eb[j], ax[2 + 3 * i + j]);
#undef CROSS
    double best = -INFINITY;
    for (int k = 0; k < 11; k++) {
        double n = sqrt(ax[k][0] * ax[k][0] + ax[k][1] * ax[k][1] + ax[k][2] * ax[k][2]);
        if (n < 1e-9) continue; /* parallel edges: the axis says nothing */
        double amin = INFINITY, amax = -INFINITY, bmin = INFINITY, bmax = -INFINITY;
        for (int i = 0; i < 3; i++) {
            double pa = (A[i][0] * ax[k][0] + A[i][1] * ax[k][1] + A[i][2] * ax[k][2]) / n;
            double pb = (B[i][0] * ax[k][0] + B[i][1] * ax[k][1] + B[i][2] * ax[k][2]) / n;
            amin = fmin(amin, pa);
            amax = fmax(amax, pa);
            bmin = fmin(bmin, pb);
            bmax = fmax(bmax, pb);
        }
        best = fmax(best, fmax(bmin - amax, amin - bmax));
    }
    return best;
}

/* Random pairs in [-1, 1]^3: wherever the SAT answer is clear by 1e-6
 * (far above the 1e-10 tolerance of the test, and ambiguous cases are a
 * ~1e-5 fraction), the pair test must agree; a hit's point lies on both. */
static void test_tri_tri_random_vs_sat(void **state)
{
    (void)state;
    uint64_t s = 88172645463325252ull;
    int nyes = 0, nno = 0;
    for (int it = 0; it < 40000; it++) {
        double a[3][3], b[3][3];
        for (int i = 0; i < 3; i++)
            for (int c = 0; c < 3; c++) {
                a[i][c] = tu_rand(&s);
                b[i][c] = tu_rand(&s) * 0.8 + 0.3;
            }
        const double *A[3] = {a[0], a[1], a[2]}, *B[3] = {b[0], b[1], b[2]};
        double sep = sat_separation(A, B), p[3];
        if (fabs(sep) < 1e-6) continue;
        int hit = tp_isect_tri_tri(A, B, p);
        if (sep > 0) {
            assert_int_equal(hit, 0);
            nno++;
        } else {
            assert_int_equal(hit, 1);
            assert_on_tri(p, A);
            assert_on_tri(p, B);
            nyes++;
        }
    }
    print_message("  random pairs: %d intersecting, %d disjoint\n", nyes, nno);
    assert_true(nyes > 2000 && nno > 2000);
}

/* ---- the search --------------------------------------------------------- */

static void test_tube_clean(void **state)
{
    (void)state;
    tp_mesh *m = tube(0.2, 0);
    tp_isect_ws *w = tp_isect_create(m);
    assert_non_null(w);
    tp_isect_out o;
    find_ok(w, m->x0, NULL, &o);
    assert_int_equal(o.npairs, 0);
    assert_int_equal(o.complete, 1);
    assert_int_equal(o.tri_a, -1);
    assert_int_equal(o.nactive, m->nt);
    /* The hash did propose pairs: ~0.8 per triangle survive the box and
     * shared-vertex filters (next-nearest neighbours). */
    assert_true(o.ncand > m->nt / 4);
    /* Cell = mean edge of the state: within the generator's edge spread. */
    assert_true(o.cell > 0.5 * m->edge_mean && o.cell < 1.5 * m->edge_mean);
    tp_isect_free(&w);
    assert_null(w);
    tp_mesh_free(&m);
}

static void test_tube_bump(void **state)
{
    (void)state;
    tp_mesh *m = tube(0.2, 0);
    double *x = bump_state(m), emax = max_edge(m), zh = bump_zhalf();
    tp_isect_ws *w = tp_isect_create(m);
    assert_non_null(w);
    tp_isect_out o;
    find_ok(w, x, NULL, &o);
    assert_true(o.npairs >= TP_ISECT_KMAX_DEFAULT);
    assert_int_equal(o.nstored, TP_ISECT_NSTORE);
    /* Every intersecting pair meets a moved triangle where A b >= 2 up to
     * the discretisation: a triangle reaches one edge beyond its crossing
     * vertex, and its partner one edge beyond that (z is unchanged). */
    print_message("  bump: %ld pairs, z0 in [%.3f, %.3f], predicted |z - %.1f| <= %.3f\n", o.npairs, o.z0_min,
                  o.z0_max, BUMP_ZC, zh);
    assert_true(o.z0_min >= BUMP_ZC - zh - 2 * emax);
    assert_true(o.z0_max <= BUMP_ZC + zh + 2 * emax);
    assert_true(o.z0_min < o.z0_max);
    for (int i = 0; i < o.nstored; i++) {
        const double *P[3], *Q[3];
        tri_pts(m, x, o.pair[i][0], P);
        tri_pts(m, x, o.pair[i][1], Q);
        assert_on_tri(o.point[i], P);
        assert_on_tri(o.point[i], Q);
        assert_true(fabs(o.point[i][2] - BUMP_ZC) <= zh + emax);
        /* One triangle of the pair is on the unmoved top, one was moved. */
        int top = 0, moved = 0;
        for (int k = 0; k < 2; k++) {
            const int *tv = m->tri + 3 * o.pair[i][k];
            int nneg = 0;
            for (int j = 0; j < 3; j++) nneg += m->x0[3 * tv[j] + 1] < 0;
            top += nneg == 0;
            moved += nneg > 0;
        }
        assert_int_equal(top, 1);
        assert_int_equal(moved, 1);
    }
    assert_int_equal(o.tri_a, o.pair[0][0]);
    assert_int_equal(o.tri_b, o.pair[0][1]);

    /* Full count against the brute force. */
    brute B;
    brute_force(m, x, NULL, &B);
    assert_int_equal(tp_isect_set_kmax(w, LONG_MAX), TP_OK);
    find_ok(w, x, NULL, &o);
    assert_int_equal(o.complete, 1);
    assert_matches_brute(&o, &B);
    /* All pairs: the range straddles the (symmetric) bump centre. */
    print_message("  bump, all %ld pairs: z0 in [%.3f, %.3f]\n", o.npairs, o.z0_min, o.z0_max);
    assert_true(o.z0_min < BUMP_ZC && o.z0_max > BUMP_ZC);
    assert_true(o.z0_min >= BUMP_ZC - zh - 2 * emax);
    assert_true(o.z0_max <= BUMP_ZC + zh + 2 * emax);

    /* kmax = 1: an early stop with the same first pair. */
    assert_int_equal(tp_isect_set_kmax(w, 1), TP_OK);
    tp_isect_out o1;
    find_ok(w, x, NULL, &o1);
    assert_int_equal(o1.complete, 0);
    assert_true(o1.npairs >= 1 && o1.npairs < B.n);
    assert_int_equal(o1.tri_a, B.pair[0][0]);
    assert_int_equal(o1.tri_b, B.pair[0][1]);
    assert_true(o1.ncand < o.ncand);
    assert_int_equal(tp_isect_set_kmax(w, 0), TP_ERR_INPUT);

    /* Repeatable: a second call gives the same answer bit for bit. */
    tp_isect_out o2;
    find_ok(w, x, NULL, &o2);
    assert_memory_equal(&o1, &o2, sizeof o1);

    free(x);
    tp_isect_free(&w);
    tp_mesh_free(&m);
}

static void test_two_tubes(void **state)
{
    (void)state;
    tp_mesh *m = tube(0.2, 0);
    tp_isect_out o;
    brute B;
    /* Far apart: no pair; the cells are the tubes' own. */
    tp_mesh far = pair_mesh(m, 10.0, 0);
    tp_isect_ws *w = tp_isect_create(&far);
    assert_non_null(w);
    find_ok(w, far.x0, NULL, &o);
    assert_int_equal(o.npairs, 0);
    assert_int_equal(o.nactive, far.nt);
    tp_isect_free(&w);
    pair_free(&far);
    /* Axes one radius apart: the walls cross along two lines of length
     * L0; the count agrees with the brute force. */
    tp_mesh cross = pair_mesh(m, 1.0, 0);
    w = tp_isect_create(&cross);
    assert_non_null(w);
    tp_isect_set_kmax(w, LONG_MAX);
    find_ok(w, cross.x0, NULL, &o);
    brute_force(&cross, cross.x0, NULL, &B);
    assert_true(B.n > 0);
    assert_matches_brute(&o, &B);
    assert_true(o.pair[0][0] < m->nt && o.pair[0][1] >= m->nt);
    tp_isect_free(&w);
    pair_free(&cross);
    tp_mesh_free(&m);
}

/* Mirror image across x = c, c = max x + gap/2: the closest points of the
 * two surfaces are a vertex at max x and its image, gap apart. */
static void test_near_touch(void **state)
{
    (void)state;
    tp_mesh *m = tube(0.2, 0);
    double xmax = -INFINITY;
    for (int v = 0; v < m->nv; v++) xmax = fmax(xmax, m->x0[3 * v]);
    double gap = 1e-3 * m->edge_mean;
    tp_isect_out o;
    for (int sgn = 1; sgn >= -1; sgn -= 2) {
        tp_mesh p = pair_mesh(m, xmax + 0.5 * sgn * gap, 1);
        tp_isect_ws *w = tp_isect_create(&p);
        assert_non_null(w);
        find_ok(w, p.x0, NULL, &o);
        if (sgn > 0) {
            assert_int_equal(o.npairs, 0);
        } else {
            assert_true(o.npairs > 0); /* a penetration of 1e-3 edge is seen */
            assert_close(o.point[0][0], xmax - 0.5 * gap, 1e-12);
        }
        tp_isect_free(&w);
        pair_free(&p);
    }
    tp_mesh_free(&m);
}

static void test_mask(void **state)
{
    (void)state;
    tp_mesh *m = tube(0.2, 0);
    double *x = bump_state(m);
    unsigned char *mask = calloc((size_t)m->nv, 1);
    assert_non_null(mask);
    tp_isect_ws *w = tp_isect_create(m);
    assert_non_null(w);
    tp_isect_set_kmax(w, LONG_MAX);
    tp_isect_out o;
    brute B;
    /* Top only (reference y > 0.05): the crossing needs a moved bottom
     * triangle, which is not searched. */
    for (int v = 0; v < m->nv; v++) mask[v] = m->x0[3 * v + 1] > 0.05;
    find_ok(w, x, mask, &o);
    assert_int_equal(o.npairs, 0);
    assert_true(o.nactive > 0 && o.nactive < m->nt);
    /* Side x > 0: some pairs, exactly the brute-force ones under the mask,
     * each triangle with a flagged vertex. */
    for (int v = 0; v < m->nv; v++) mask[v] = m->x0[3 * v] > 0;
    find_ok(w, x, mask, &o);
    brute_force(m, x, mask, &B);
    assert_true(B.n > 0);
    assert_matches_brute(&o, &B);
    for (int i = 0; i < o.nstored; i++)
        for (int k = 0; k < 2; k++) {
            const int *tv = m->tri + 3 * o.pair[i][k];
            assert_true(mask[tv[0]] || mask[tv[1]] || mask[tv[2]]);
        }
    /* The unmasked search finds more (the x < 0 side as well). */
    find_ok(w, x, NULL, &o);
    assert_true(o.npairs > B.n);
    /* Empty mask: nothing searched, nothing found. */
    memset(mask, 0, (size_t)m->nv);
    find_ok(w, x, mask, &o);
    assert_int_equal(o.nactive, 0);
    assert_int_equal(o.npairs, 0);
    free(mask);
    free(x);
    tp_isect_free(&w);
    tp_mesh_free(&m);
}

static void test_errors(void **state)
{
    (void)state;
    tp_mesh *m = tube(0.3, 0);
    tp_isect_ws *w = tp_isect_create(m);
    assert_non_null(w);
    double *x = malloc(3 * (size_t)m->nv * sizeof *x);
    assert_non_null(x);
    memcpy(x, m->x0, 3 * (size_t)m->nv * sizeof *x);
    tp_isect_out o;
    x[3 * 7 + 1] = NAN;
    assert_int_equal(tp_isect_find(w, x, NULL, &o), TP_ERR_NUMERIC);
    x[3 * 7 + 1] = INFINITY;
    assert_int_equal(tp_isect_find(w, x, NULL, &o), TP_ERR_NUMERIC);
    /* All vertices at one point: no length scale. */
    for (int v = 0; v < m->nv; v++) x[3 * v] = x[3 * v + 1] = x[3 * v + 2] = 0.5;
    assert_int_equal(tp_isect_find(w, x, NULL, &o), TP_ERR_NUMERIC);
    assert_int_equal(tp_isect_find(w, NULL, NULL, &o), TP_ERR_INPUT);
    assert_null(tp_isect_create(NULL));
    /* One vertex flung far away: the grid coarsens instead of exploding,
     * and the answer stays correct (its long triangles cross nothing, so
     * the count matches the brute force). */
    memcpy(x, m->x0, 3 * (size_t)m->nv * sizeof *x);
    x[3 * 11 + 0] = 1e13;
    brute B;
    brute_force(m, x, NULL, &B);
    assert_int_equal(tp_isect_find(w, x, NULL, &o), TP_OK);
    assert_int_equal(o.npairs, B.n);
    free(x);
    tp_isect_free(&w);
    tp_mesh_free(&m);
}

/* Linear work: candidates per searched triangle are a property of the
 * local geometry, so they agree between 0.2-edge and ~113k-vertex tubes
 * within a factor 2 (edge aspect and lid fraction differ a little). */
static void test_large(void **state)
{
    (void)state;
    tp_mesh *ms = tube(0.2, 0), *m = tube(0, 113000);
    tp_isect_ws *ws = tp_isect_create(ms), *w = tp_isect_create(m);
    assert_non_null(ws);
    assert_non_null(w);
    tp_isect_out os, o;
    find_ok(ws, ms->x0, NULL, &os);
    double t0 = tp_wtime();
    find_ok(w, m->x0, NULL, &o);
    double dt = tp_wtime() - t0;
    print_message("  %d vertices, %d triangles: %.3f s, %ld candidates (%.2f per triangle; %.2f at nv = %d)\n",
                  m->nv, m->nt, dt, o.ncand, (double)o.ncand / o.nactive, (double)os.ncand / os.nactive, ms->nv);
    assert_int_equal(o.npairs, 0);
    double rs = (double)os.ncand / os.nactive, r = (double)o.ncand / o.nactive;
    assert_true(r < 2 * rs && r > 0.5 * rs);
    tp_isect_free(&ws);
    tp_isect_free(&w);
    tp_mesh_free(&ms);
    tp_mesh_free(&m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tri_tri_closed_form),
        cmocka_unit_test(test_tri_tri_random_vs_sat),
        cmocka_unit_test(test_tube_clean),
        cmocka_unit_test(test_tube_bump),
        cmocka_unit_test(test_two_tubes),
        cmocka_unit_test(test_near_touch),
        cmocka_unit_test(test_mask),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_large),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
