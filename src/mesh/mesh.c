/* mesh.c - the capped tube generator (no external mesher).
 *
 * Angles are rationals of pi. A ring of n vertices with offset code c puts
 * vertex k at phi = pi (c + 4k) / (2n); positions are evaluated through the
 * angle from the +y axis, psi = phi - pi/2 reduced to (-pi, pi], as
 * x = -r sin psi, y = r cos psi. Every ring is symmetric under x -> -x
 * (phi -> pi - phi) and sin/cos are odd/even in IEEE arithmetic, so mirror
 * vertices are bitwise mirror images.
 *
 * Body, circumferential (TP_ALIGN_CIRCUMFERENTIAL): hoops r = 0..nring-1 of
 * nper (even) vertices, hoop r offset by half a step when r is odd (c = 2 (r
 * mod 2)). The hoop chord is c_h = 2 R0 sin(pi/nper) and the diagonals join
 * vertices pi/nper apart (chord 2 R0 sin(pi/(2 nper))) on hoops dz apart;
 * they equal c_h when dz^2 = c_h^2 - (2 R0 sin(pi/(2 nper)))^2 (dz ~ sqrt3/2
 * a, a = 2 pi R0/nper). dz is then stretched so that (nring-1) dz = L0, with
 * nring odd (both alignments): hoops r and nring-1-r then carry the same
 * angles, the tube is symmetric under z -> L0 - z and has a hoop at L0/2.
 * With a target nvert the stretch (up to 5%) also tunes the count: even
 * nper alone moves it in steps of ~4/nper.
 *
 * Body, longitudinal (TP_ALIGN_LONGITUDINAL): the lattice turned by 90 deg.
 * ncol (even) generator lines at phi_k = 2 pi k/ncol (turned by half a step
 * when ncol/2 is odd, see long_c) carry the edges along z,
 * of length a = 2 c_h/sqrt3 (c_h the chord between adjacent lines) so that
 * the diagonals, rising a/2, have length a as well. Rows (hoops) j sit at
 * z = j a/2; line k carries the rows j = k (mod 2), and both rims are full
 * rows (every line gets a vertex at z = 0 and z = L0). Next to each rim this
 * leaves edges of length a/2 along z, rim edges of c_h = sqrt3/2 a and
 * 30-60-90 triangles; that is the price of planar rims. There nper = ncol,
 * the rim-row count, interior rows hold ncol/2 vertices and hoop_dz = a/2.
 *
 * Lids: rings q = Q..1 of radius R0 q/Q, q = Q the rim (n vertices) and
 * Q = round(n/6), so that ring q < Q holds 6q ~ 2 pi r_q/a vertices: the
 * hexagonal disc wrapped onto circles, each ring with vertices on the +y and
 * -y axes; a centre vertex closes the innermost ring. Consecutive rings (and
 * hoops, and lines) are stitched by one zipper (zip below) that advances in
 * angle, closing each quad by its angularly shorter diagonal; this joins two
 * vertices exactly when their dual arcs overlap, which commutes with the
 * mirror, and mirror-paired ties are broken by the side of x they lie on.
 * (A tie on the mirror axis itself cannot be broken symmetrically; it would
 * need two edge midpoints at phi = +-pi/2, and the inner rings have vertices
 * there.) Worst lid triangles sit next to the six spokes of aligned vertices
 * (edge ratio ~1.45, smallest angle ~44 deg).
 *
 * Orientation (mesh.h): hoops/lines and rings run with increasing angle; a
 * strip triangle (A_i, A_i+1, B_j) between lower hoop A and upper hoop B, or
 * between an outer ring A and an inner ring B of the right lid, has an outward
 * normal; the left lid and the longitudinal strips (A = line k, B = line k+1,
 * parameter z) use the reversed order.
 *
 * A closed genus-0 surface has nt = 2 nv - 4 triangles: the arrays are sized
 * exactly and the count is checked (a mismatch is a bug, TP_ERR_INTERNAL).
 *
 * Failure modes: bad options (TP_ERR_INPUT: R0 <= 0, L0 < 2 R0, edge not in
 * (0, R0), nvert too small or too large, unknown align), allocation
 * (TP_ERR_NOMEM); topology errors are propagated from tp_mesh_build_topology.
 */
#include "mesh/mesh.h"

#include <math.h>
#include <stdlib.h>

#define TP_MESH_MAXV 100000000L /* keeps 3 nt and 2 ne well inside int */

/* The body layout and the vertex count it implies. */
typedef struct {
    int align;
    int ncirc;    /* rim-ring vertices: nper or ncol */
    int nrow;     /* hoops (circumferential) or rows (longitudinal) */
    double rows_ideal; /* 1 + L0/(ideal hoop spacing): nrow for undistorted triangles */
    int Q;        /* lid rings, rim included */
    long nv;
} plan;

/* A ring of n consecutive vertices v0.. at angle pi (c + 4k)/(2n). */
typedef struct {
    int n, c, v0;
} ring_t;

typedef struct {
    tp_mesh *m;
    int nt;         /* triangles written so far */
    int nvused;     /* vertices placed so far */
    long long *kA, *kB; /* zipper keys */
    int *vA, *vB;   /* zipper vertex chains */
} builder;

/* Lid ring q < Q holds 6q vertices: the hexagonal disc wrapped onto circles. */
static int lid_ring_n(int q) { return 6 * q; }

static long lid_interior_count(const plan *p)
{
    return 1 + 3L * p->Q * (p->Q - 1); /* centre + sum_{q<Q} 6q */
}

/* The odd row count nearest x (at least 3): a hoop at z = L0/2, and the
 * offsets of hoops r and nring-1-r agree, so the tube is symmetric under
 * z -> L0 - z (up to rounding of z). */
static int odd_rows(double x)
{
    if (!(x < 2.0 * TP_MESH_MAXV)) return (int)TP_MESH_MAXV + 1;
    long r = 1 + 2 * lround((x - 1.0) / 2.0);
    return r < 3 ? 3 : (int)r;
}

/* Body vertices: n per hoop, or on the longitudinal lattice two full rim
 * rows and n/2 per interior row, i.e. (n/2) (nrow + 2). */
static long body_count(int align, int n, int nrow)
{
    return align == TP_ALIGN_CIRCUMFERENTIAL ? (long)n * nrow : (long)(n / 2) * (nrow + 2);
}

/* Layout for a given ring count n (nper or ncol); nrow = 0 chooses the
 * undistorted hoop count. */
static void plan_make(double R, double L, int align, int n, int nrow, plan *p)
{
    double ch = 2.0 * R * sin(M_PI / n);
    p->align = align;
    p->ncirc = n;
    if (align == TP_ALIGN_CIRCUMFERENTIAL) {
        double cd = 2.0 * R * sin(M_PI / (2.0 * n));
        double dz = sqrt(ch * ch - cd * cd);
        p->rows_ideal = 1.0 + L / dz;
    } else {
        double a = 2.0 * ch / sqrt(3.0);
        p->rows_ideal = 1.0 + 2.0 * L / a;
    }
    p->nrow = nrow > 0 ? nrow : odd_rows(p->rows_ideal);
    p->Q = (int)lround(n / 6.0); /* rings one tangential step apart: R0 / Q ~ 2 pi R0 / n */
    if (p->Q < 1) p->Q = 1;
    p->nv = body_count(align, n, p->nrow) + 2 * lid_interior_count(p);
}

/* nvert mode: over even ring counts n, the row count nearest the target.
 * Cost: the relative count error (floored at 0.1%: below it all counts are as
 * good) plus the stretch of the hoop spacing beyond 5%; ties go to the least
 * stretch. The stretch is what makes 0.5% reachable: consecutive even n
 * alone change the count by ~4/n. */
static void plan_for_nvert(double R, double L, int align, long target, plan *best)
{
    double best_c = HUGE_VAL, best_d = HUGE_VAL;
    for (int n = 8; n < 200000; n += 2) {
        plan p;
        plan_make(R, L, align, n, 0, &p);
        if (p.nv > 2 * target + 100 && best_c < HUGE_VAL) break;
        double body = (double)(target - 2 * lid_interior_count(&p));
        int nrow = odd_rows(align == TP_ALIGN_CIRCUMFERENTIAL ? body / n : body / (n / 2) - 2.0);
        plan_make(R, L, align, n, nrow, &p);
        double d = fabs((p.nrow - 1) / (p.rows_ideal - 1.0) - 1.0);
        double e = fabs((double)(p.nv - target)) / (double)target;
        double c = fmax(e, 1e-3) + fmax(d - 0.05, 0.0);
        if (c < best_c || (c == best_c && d < best_d)) best_c = c, best_d = d, *best = p;
    }
}

static int options_check(const tp_mesh_opts *o)
{
    if (!o) { tp_error_set(TP_ERR_INPUT, "mesh: no options"); return TP_ERR_INPUT; }
    if (!(isfinite(o->R0) && o->R0 > 0)) {
        tp_error_set(TP_ERR_INPUT, "mesh: R0 = %g must be positive", o->R0);
        return TP_ERR_INPUT;
    }
    if (!(isfinite(o->L0) && o->L0 >= 2.0 * o->R0)) {
        tp_error_set(TP_ERR_INPUT, "mesh: L0 = %g must be at least 2 R0 = %g", o->L0, 2.0 * o->R0);
        return TP_ERR_INPUT;
    }
    if (o->align != TP_ALIGN_CIRCUMFERENTIAL && o->align != TP_ALIGN_LONGITUDINAL) {
        tp_error_set(TP_ERR_INPUT, "mesh: unknown alignment %d", o->align);
        return TP_ERR_INPUT;
    }
    if (o->nvert < 0 || o->nvert > TP_MESH_MAXV) {
        tp_error_set(TP_ERR_INPUT, "mesh: nvert = %ld outside [0, %ld]", o->nvert, TP_MESH_MAXV);
        return TP_ERR_INPUT;
    }
    if (o->nvert == 0 && !(isfinite(o->edge) && o->edge > 0 && o->edge < o->R0)) {
        tp_error_set(TP_ERR_INPUT, "mesh: edge = %g must lie in (0, R0 = %g)", o->edge, o->R0);
        return TP_ERR_INPUT;
    }
    return TP_OK;
}

static int plan_choose(const tp_mesh_opts *o, plan *p)
{
    double R = o->R0, L = o->L0;
    if (o->nvert > 0) {
        plan c;
        plan_make(R, L, o->align, 8, 0, &c);
        if (o->nvert < c.nv) {
            tp_error_set(TP_ERR_INPUT, "mesh: nvert = %ld too small (the coarsest tube, edge < R0, has %ld vertices)",
                         o->nvert, c.nv);
            return TP_ERR_INPUT;
        }
        plan_for_nvert(R, L, o->align, o->nvert, p);
    } else {
        /* the ring count whose lattice edge (hoop chord, or line edge) is the target */
        double s = o->align == TP_ALIGN_CIRCUMFERENTIAL ? o->edge / (2.0 * R) : sqrt(3.0) * o->edge / (4.0 * R);
        double n = M_PI / asin(s);
        if (n > 1e6) {
            tp_error_set(TP_ERR_INPUT, "mesh: edge = %g too small for R0 = %g", o->edge, R);
            return TP_ERR_INPUT;
        }
        int ne = 2 * (int)lround(n / 2.0);
        if (ne < 8) ne = 8; /* hoop chord < R0 */
        plan_make(R, L, o->align, ne, 0, p);
    }
    if (p->nv > TP_MESH_MAXV) {
        tp_error_set(TP_ERR_INPUT, "mesh: %ld vertices exceed the limit %ld", p->nv, TP_MESH_MAXV);
        return TP_ERR_INPUT;
    }
    return TP_OK;
}

/* Position at angle pi num/den2 (den2 = 2n), radius r, height z. */
static void place(double *x, double r, long num, long den2, double z)
{
    long D = den2, P = (num - den2 / 2) % (2 * D);
    if (P <= -D) P += 2 * D;
    if (P > D) P -= 2 * D;
    if (P == D) {
        x[0] = 0.0, x[1] = -r;
    } else {
        double psi = M_PI * (double)P / (double)D;
        x[0] = -r * sin(psi), x[1] = r * cos(psi);
    }
    x[2] = z;
}

static void put_tri(builder *b, int i, int j, int k, int flip, int lid)
{
    int *t = b->m->tri + 3 * b->nt;
    t[0] = i, t[1] = flip ? k : j, t[2] = flip ? j : k;
    b->m->tri_lid[b->nt] = (unsigned char)lid;
    b->nt++;
}

/* Triangulates the strip between chains A[0..nA-1] and B[0..nB-1] with
 * increasing keys, from edge (A0, B0) to edge (A_last, B_last). Each step
 * closes the quad (A_i, A_i+1, B_j+1, B_j) by the diagonal shorter in key:
 * A advances when kA[i] + kA[i+1] < kB[j] + kB[j+1]. That is a merge of the
 * edge midpoints, so A_i and B_j are joined exactly when their dual cells
 * (midpoint of the edge before to midpoint of the edge after) overlap, a rule
 * that commutes with reversing the key axis. A tie (equal diagonals) is
 * mirror-paired on rings: with `period` > 0 the keys are angles (a full turn
 * adds `period` to a sum of two keys) and A advances on the x > 0 side, B on
 * the x < 0 side, which are each other's mirror images. Otherwise the chain
 * that lags advances. */
static void zip(builder *b, int nA, int nB, int flip, int lid, long long period)
{
    const long long *kA = b->kA, *kB = b->kB;
    const int *A = b->vA, *B = b->vB;
    int i = 0, j = 0;
    while (i < nA - 1 || j < nB - 1) {
        int adv_a;
        if (i == nA - 1) adv_a = 0;
        else if (j == nB - 1) adv_a = 1;
        else {
            long long ma = kA[i] + kA[i + 1], mb = kB[j] + kB[j + 1];
            if (ma != mb) adv_a = ma < mb;
            else if (period > 0) {
                long long r = ((ma % period) + period) % period;
                adv_a = 4 * r < period || 4 * r > 3 * period;
            } else adv_a = kA[i] <= kB[j];
        }
        if (adv_a) { put_tri(b, A[i], A[i + 1], B[j], flip, lid); i++; }
        else { put_tri(b, A[i], B[j + 1], B[j], flip, lid); j++; }
    }
}

static long long floor_div(long long a, long long d)
{
    long long q = a / d;
    return (a % d != 0 && (a < 0) != (d < 0)) ? q - 1 : q;
}
static long long mod_pos(long long a, long long d) { long long r = a % d; return r < 0 ? r + d : r; }

/* Stitches ring A to ring B (both closed), in keys with the common
 * denominator 2 nA nB (vertex k of A at key (cA + 4k) nB): A unrolled from
 * its vertex 0, B from the vertex whose dual cell holds A's vertex 0, so the
 * first edge is one the rule keeps. */
static void zip_rings(builder *b, ring_t A, ring_t B, int flip, int lid)
{
    long long nA = A.n, nB = B.n;
    long long j0 = floor_div((long long)A.c * nB - (long long)B.c * nA + 2 * nA, 4 * nA);
    for (long long i = 0; i <= nA; i++) {
        b->vA[i] = A.v0 + (int)(i % nA);
        b->kA[i] = (A.c + 4 * i) * nB;
    }
    for (long long t = 0; t <= nB; t++) {
        long long j = j0 + t;
        b->vB[t] = B.v0 + (int)mod_pos(j, nB);
        b->kB[t] = (B.c + 4 * j) * nA;
    }
    zip(b, A.n + 1, B.n + 1, flip, lid, 8 * nA * nB);
}

static void body_circ(builder *b, const plan *p, double R, double L)
{
    tp_mesh *m = b->m;
    int n = p->ncirc;
    for (int r = 0; r < p->nrow; r++) {
        double z = r == p->nrow - 1 ? L : L * r / (p->nrow - 1);
        for (int k = 0; k < n; k++) {
            int v = r * n + k;
            place(m->x0 + 3 * v, R, 2 * (r % 2) + 4 * k, 2 * n, z);
            m->ring[v] = r;
        }
    }
    b->nvused = p->nrow * n;
    for (int r = 0; r + 1 < p->nrow; r++) {
        ring_t A = { n, 2 * (r % 2), r * n }, B = { n, 2 * ((r + 1) % 2), (r + 1) * n };
        zip_rings(b, A, B, 0, 0);
    }
}

/* Line k sits at phi = pi (c + 4k)/(2n). The mirror x -> -x maps line k to
 * line n/2 - k (c = 0) or n/2 - 1 - k (c = 2); lines keep their row parity,
 * and the lattice its mirror symmetry, when that shift is even. */
static int long_c(int n) { return (n / 2) % 2 ? 2 : 0; }

/* Vertex of line k on row j (which must carry it): full rim rows hold every
 * line, interior rows every other one. */
static int long_vertex(const int *row0, int nrow, int j, int k)
{
    return (j == 0 || j == nrow - 1) ? row0[j] + k : row0[j] + k / 2;
}

static int body_long(builder *b, const plan *p, double R, double L)
{
    tp_mesh *m = b->m;
    int n = p->ncirc, nrow = p->nrow;
    int *row0 = tp_malloc((size_t)nrow * sizeof *row0);
    if (!row0) return TP_ERR_NOMEM;
    int v = 0;
    for (int j = 0; j < nrow; j++) {
        int full = j == 0 || j == nrow - 1;
        double z = j == nrow - 1 ? L : L * j / (nrow - 1);
        row0[j] = v;
        for (int k = full ? 0 : j % 2; k < n; k += full ? 1 : 2, v++) {
            place(m->x0 + 3 * v, R, long_c(n) + 4 * k, 2 * n, z);
            m->ring[v] = j;
        }
    }
    b->nvused = v;
    for (int k = 0; k < n; k++) {
        int k2 = (k + 1) % n, nA = 0, nB = 0;
        for (int j = 0; j < nrow; j++) {
            int full = j == 0 || j == nrow - 1;
            if (full || j % 2 == k % 2) b->vA[nA] = long_vertex(row0, nrow, j, k), b->kA[nA++] = j;
            if (full || j % 2 == k2 % 2) b->vB[nB] = long_vertex(row0, nrow, j, k2), b->kB[nB++] = j;
        }
        zip(b, nA, nB, 1, 0, 0);
    }
    free(row0);
    return TP_OK;
}

/* One lid: side 0 at z = 0 (flip: normal -z), side 1 at z = L0. */
static void lid(builder *b, const plan *p, double R, double z, int side, ring_t rim)
{
    tp_mesh *m = b->m;
    int flip = side == 0, id = side + 1;
    ring_t outer = rim;
    for (int q = p->Q - 1; q >= 1; q--) {
        int nq = lid_ring_n(q);
        ring_t in = { nq, nq, b->nvused }; /* vertex 0 on the +y axis */
        for (int k = 0; k < nq; k++) {
            int v = in.v0 + k;
            place(m->x0 + 3 * v, R * q / p->Q, in.c + 4 * k, 2 * nq, z);
            m->ring[v] = -1;
        }
        b->nvused += nq;
        zip_rings(b, outer, in, flip, id);
        outer = in;
    }
    int c = b->nvused++;
    m->x0[3 * c] = 0.0, m->x0[3 * c + 1] = 0.0, m->x0[3 * c + 2] = z;
    m->ring[c] = -1;
    for (int k = 0; k < outer.n; k++)
        put_tri(b, outer.v0 + k, outer.v0 + (k + 1) % outer.n, c, flip, id);
}

static int generate(tp_mesh *m, const plan *p, double R, double L)
{
    builder b = { m, 0, 0, NULL, NULL, NULL, NULL };
    int len = (p->ncirc > p->nrow ? p->ncirc : p->nrow) + 2;
    b.kA = tp_malloc((size_t)len * sizeof *b.kA);
    b.kB = tp_malloc((size_t)len * sizeof *b.kB);
    b.vA = tp_malloc((size_t)len * sizeof *b.vA);
    b.vB = tp_malloc((size_t)len * sizeof *b.vB);
    int rc = (b.kA && b.kB && b.vA && b.vB) ? TP_OK : TP_ERR_NOMEM;
    if (rc == TP_OK) {
        if (p->align == TP_ALIGN_CIRCUMFERENTIAL) body_circ(&b, p, R, L);
        else rc = body_long(&b, p, R, L);
    }
    if (rc == TP_OK) {
        int n = p->ncirc, last = b.nvused - n;
        int c0 = p->align == TP_ALIGN_CIRCUMFERENTIAL ? 0 : long_c(n);
        int c1 = p->align == TP_ALIGN_CIRCUMFERENTIAL ? 2 * ((p->nrow - 1) % 2) : long_c(n);
        ring_t rim0 = { n, c0, 0 }, rim1 = { n, c1, last };
        lid(&b, p, R, 0.0, 0, rim0);
        lid(&b, p, R, L, 1, rim1);
        if (b.nvused != m->nv || b.nt != m->nt) {
            tp_error_set(TP_ERR_INTERNAL, "mesh: generated %d vertices / %d triangles, planned %d / %d",
                         b.nvused, b.nt, m->nv, m->nt);
            rc = TP_ERR_INTERNAL;
        }
    }
    free(b.kA), free(b.kB), free(b.vA), free(b.vB);
    return rc;
}

tp_mesh *tp_mesh_create(const tp_mesh_opts *o)
{
    double t0 = tp_wtime();
    plan p;
    if (options_check(o) != TP_OK || plan_choose(o, &p) != TP_OK) return NULL;
    tp_mesh *m = tp_calloc(1, sizeof *m);
    if (!m) return NULL;
    m->nv = (int)p.nv;
    m->nt = 2 * m->nv - 4;
    m->R0 = o->R0, m->L0 = o->L0, m->align = o->align;
    m->nper = p.ncirc, m->nring = p.nrow;
    m->hoop_dz = o->L0 / (p.nrow - 1);
    m->x0 = tp_malloc((size_t)m->nv * 3 * sizeof *m->x0);
    m->tri = tp_malloc((size_t)m->nt * 3 * sizeof *m->tri);
    m->tri_lid = tp_malloc((size_t)m->nt * sizeof *m->tri_lid);
    m->ring = tp_malloc((size_t)m->nv * sizeof *m->ring);
    m->phi0 = tp_malloc((size_t)m->nv * sizeof *m->phi0);
    int rc = (m->x0 && m->tri && m->tri_lid && m->ring && m->phi0) ? TP_OK : TP_ERR_NOMEM;
    if (rc == TP_OK) rc = generate(m, &p, o->R0, o->L0);
    if (rc == TP_OK) {
        for (int v = 0; v < m->nv; v++)
            m->phi0[v] = m->ring[v] >= 0 ? atan2(m->x0[3 * v + 1], m->x0[3 * v]) : 0.0;
        tp_time_add("mesh.generate", tp_wtime() - t0);
        rc = tp_mesh_build_topology(m);
    }
    if (rc != TP_OK) { tp_mesh_free(&m); return NULL; }
    tp_count("mesh.create", 1);
    tp_count("mesh.vertices", m->nv);
    return m;
}

void tp_mesh_free(tp_mesh **pm)
{
    if (!pm || !*pm) return;
    tp_mesh *m = *pm;
    free(m->x0), free(m->tri), free(m->edge), free(m->l0), free(m->hinge), free(m->hinge_tri);
    free(m->hinge_kind), free(m->tri_lid), free(m->vert_lid), free(m->ring), free(m->phi0);
    for (int s = 0; s < 2; s++) free(m->lid_tri[s]), free(m->lid_vert[s]);
    free(m);
    *pm = NULL;
}
