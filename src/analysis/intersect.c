/* intersect.c - self-intersection search: spatial hash plus an
 * edge-through-triangle test.
 *
 * Maths. Two triangles in general position intersect iff an edge of one
 * meets the other: their intersection is a segment of the line where the
 * planes meet, and its end points lie on the boundary of one of them. An
 * edge pq meets triangle abc (unit normal n) when the signed distances
 * dp = n.(p - a), dq = n.(q - a) have opposite signs and the crossing
 * s = p + dp/(dp - dq) (q - p) has barycentrics
 * lambda_k = n.((v_{k+2} - v_{k+1}) x (s - v_{k+1})) / |N| >= 0
 * (N the unnormalised normal). Robustness: |dp|, |dq| must both exceed
 * tol = 1e-10 times the longest edge of the pair, so touching, grazing
 * and coplanar configurations (all distances within tol) are "no
 * intersection", and an edge that ends on a plane within round-off never
 * flips the answer; the barycentric test is inclusive (>= -1e-12) so that
 * an edge through the common edge of two neighbours is caught by at least
 * one of them. A triangle with |N| <= 1e-14 (max edge)^2 has no plane and
 * is never hit (its neighbours are). Round-off in dp is ~ eps |x|, far
 * below tol for any tube state that is not 1e5 edges from the origin.
 *
 * Search. Searched triangles' bounding boxes are inserted into every cell
 * of a uniform grid of size h they overlap, cells hashed into nb buckets
 * (nb the power of two >= 2 nactive) stored as CSR. h starts at the mean
 * edge of the current state (a box then spans <= 2 cells per axis) and is
 * doubled while the entries exceed 32 per triangle (a few long, stretched
 * triangles) or the grid would exceed 2^40 cells per axis (a vertex that
 * flew away), which bounds memory and keeps cell indices exact in int64.
 * Triangle t then visits the buckets of its own cells and tests each
 * u > t once (a stamp array deduplicates), after a box-overlap and a
 * shared-vertex filter. Processing t in increasing order and sorting each
 * t's few hits makes the stored pairs the lexicographically smallest ones.
 * Expected cost O(nactive) for a surface whose triangles have bounded
 * aspect; hash collisions only add candidates that the box filter drops.
 *
 * Failure modes: non-finite x (TP_ERR_NUMERIC, naming the vertex); all
 * searched triangles of zero size (TP_ERR_NUMERIC); TP_ERR_NOMEM when the
 * entry array must grow; bad arguments (TP_ERR_INPUT). */
#include "analysis/intersect.h"

#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define ISECT_TOL_REL 1e-10
#define ISECT_BARY_TOL 1e-12
#define ISECT_DEGEN_REL 1e-14
#define ISECT_ENTRIES_PER_TRI 32
#define ISECT_MAX_CELLS_AXIS 1099511627776.0 /* 2^40 */

struct tp_isect_ws {
    const tp_mesh *m;
    long kmax;
    int *act;          /* searched triangles, ascending */
    double *bb;        /* 6 nt: lo[3], hi[3] of each searched triangle */
    int *stamp;        /* nt: last t that tested u */
    size_t nb_cap;     /* buckets allocated (power of two >= 2 nt) */
    size_t *head;      /* nb_cap + 1 */
    size_t *cur;       /* nb_cap */
    int *ent;          /* triangle ids, bucket-ordered */
    size_t ent_cap;
};

/* ---- vector helpers -------------------------------------------------- */

static void sub3(const double *a, const double *b, double *c)
{
    c[0] = a[0] - b[0];
    c[1] = a[1] - b[1];
    c[2] = a[2] - b[2];
}
static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static void cross3(const double *a, const double *b, double *c)
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}
static double dist3(const double *a, const double *b)
{
    double d[3];
    sub3(a, b, d);
    return sqrt(dot3(d, d));
}

/* ---- the pair test ----------------------------------------------------- */

/* Does an edge of E cross triangle T (normal N, |N| = nN)? */
static int edges_through(const double *const E[3], const double *const T[3], const double *N, double nN,
                         double tol, double *p)
{
    double d[3], w[3];
    for (int i = 0; i < 3; i++) {
        sub3(E[i], T[0], w);
        d[i] = dot3(N, w) / nN;
    }
    /* All of E on one side of T's plane: the common early-out. */
    if ((d[0] > tol && d[1] > tol && d[2] > tol) || (d[0] < -tol && d[1] < -tol && d[2] < -tol)) return 0;
    for (int i = 0; i < 3; i++) {
        int j = (i + 1) % 3;
        if (!((d[i] > tol && d[j] < -tol) || (d[i] < -tol && d[j] > tol))) continue;
        double f = d[i] / (d[i] - d[j]), s[3];
        for (int c = 0; c < 3; c++) s[c] = E[i][c] + f * (E[j][c] - E[i][c]);
        int inside = 1;
        for (int k = 0; k < 3 && inside; k++) {
            double e[3], r[3], c3[3];
            sub3(T[(k + 2) % 3], T[(k + 1) % 3], e);
            sub3(s, T[(k + 1) % 3], r);
            cross3(e, r, c3);
            if (dot3(N, c3) / (nN * nN) < -ISECT_BARY_TOL) inside = 0;
        }
        if (inside) {
            if (p) memcpy(p, s, sizeof s);
            return 1;
        }
    }
    return 0;
}

static double tri_normal(const double *const T[3], double *N)
{
    double e1[3], e2[3];
    sub3(T[1], T[0], e1);
    sub3(T[2], T[0], e2);
    cross3(e1, e2, N);
    return sqrt(dot3(N, N));
}

int tp_isect_tri_tri(const double *const a[3], const double *const b[3], double p[3])
{
    double lmax = 0;
    for (int i = 0; i < 3; i++) {
        double la = dist3(a[i], a[(i + 1) % 3]), lb = dist3(b[i], b[(i + 1) % 3]);
        lmax = fmax(lmax, fmax(la, lb));
    }
    if (!(lmax > 0)) return 0;
    double Na[3], Nb[3], na = tri_normal(a, Na), nb = tri_normal(b, Nb);
    double degen = ISECT_DEGEN_REL * lmax * lmax, tol = ISECT_TOL_REL * lmax;
    if (!(na > degen) || !(nb > degen)) return 0;
    if (edges_through(b, a, Na, na, tol, p)) return 1;
    return edges_through(a, b, Nb, nb, tol, p);
}

/* ---- workspace --------------------------------------------------------- */

tp_isect_ws *tp_isect_create(const tp_mesh *m)
{
    if (!m || m->nt <= 0 || m->nv <= 0 || !m->tri || !m->x0) {
        tp_error_set(TP_ERR_INPUT, "tp_isect_create: empty or NULL mesh");
        return NULL;
    }
    for (long i = 0; i < 3L * m->nt; i++)
        if (m->tri[i] < 0 || m->tri[i] >= m->nv) {
            tp_error_set(TP_ERR_INPUT, "tp_isect_create: triangle %ld has vertex %d outside [0, %d)", i / 3,
                         m->tri[i], m->nv);
            return NULL;
        }
    tp_isect_ws *w = tp_calloc(1, sizeof *w);
    if (!w) return NULL;
    w->m = m;
    w->kmax = TP_ISECT_KMAX_DEFAULT;
    size_t nt = (size_t)m->nt;
    w->nb_cap = 1;
    while (w->nb_cap < 2 * nt) w->nb_cap <<= 1;
    w->ent_cap = 8 * nt;
    w->act = tp_malloc(nt * sizeof *w->act);
    w->bb = tp_malloc(6 * nt * sizeof *w->bb);
    w->stamp = tp_malloc(nt * sizeof *w->stamp);
    w->head = tp_malloc((w->nb_cap + 1) * sizeof *w->head);
    w->cur = tp_malloc(w->nb_cap * sizeof *w->cur);
    w->ent = tp_malloc(w->ent_cap * sizeof *w->ent);
    if (!w->act || !w->bb || !w->stamp || !w->head || !w->cur || !w->ent) {
        tp_isect_free(&w);
        return NULL;
    }
    return w;
}

void tp_isect_free(tp_isect_ws **pw)
{
    if (!pw || !*pw) return;
    tp_isect_ws *w = *pw;
    free(w->act);
    free(w->bb);
    free(w->stamp);
    free(w->head);
    free(w->cur);
    free(w->ent);
    TP_FREE(*pw);
}

int tp_isect_set_kmax(tp_isect_ws *w, long kmax)
{
    if (!w || kmax < 1) {
        tp_error_set(TP_ERR_INPUT, "tp_isect_set_kmax: need a workspace and kmax >= 1 (got %ld)", kmax);
        return TP_ERR_INPUT;
    }
    w->kmax = kmax;
    return TP_OK;
}

/* ---- the grid ---------------------------------------------------------- */

typedef struct grid {
    double org[3], h;
    size_t mask; /* nb - 1 */
} grid;

static void cell_range(const grid *g, const double *bb, int64_t lo[3], int64_t hi[3])
{
    for (int c = 0; c < 3; c++) {
        lo[c] = (int64_t)floor((bb[c] - g->org[c]) / g->h);
        hi[c] = (int64_t)floor((bb[3 + c] - g->org[c]) / g->h);
    }
}

static size_t bucket(const grid *g, int64_t i, int64_t j, int64_t k)
{
    uint64_t h = (uint64_t)i * 0x9E3779B97F4A7C15ull ^ (uint64_t)j * 0xC2B2AE3D27D4EB4Full ^
                 (uint64_t)k * 0x165667B19E3779F9ull;
    h ^= h >> 29;
    return (size_t)h & g->mask;
}

/* Entries the boxes would take at cell size h (double: no overflow). */
static double entries_at(const tp_isect_ws *w, int nact, const grid *g)
{
    double tot = 0;
    for (int a = 0; a < nact; a++) {
        const double *bb = w->bb + 6 * (size_t)w->act[a];
        double n = 1;
        for (int c = 0; c < 3; c++)
            n *= floor((bb[3 + c] - g->org[c]) / g->h) - floor((bb[c] - g->org[c]) / g->h) + 1;
        tot += n;
    }
    return tot;
}

static int grid_build(tp_isect_ws *w, int nact, grid *g, double extent)
{
    double limit = (double)ISECT_ENTRIES_PER_TRI * nact + 64;
    double tot;
    while (extent / g->h > ISECT_MAX_CELLS_AXIS) g->h *= 2;
    while ((tot = entries_at(w, nact, g)) > limit) g->h *= 2;
    size_t need = (size_t)tot;
    if (need > w->ent_cap) {
        int *e = tp_malloc(need * sizeof *e);
        if (!e) return TP_ERR_NOMEM;
        free(w->ent);
        w->ent = e;
        w->ent_cap = need;
    }
    size_t nb = g->mask + 1;
    memset(w->head, 0, (nb + 1) * sizeof *w->head);
    int64_t lo[3], hi[3];
    for (int a = 0; a < nact; a++) {
        cell_range(g, w->bb + 6 * (size_t)w->act[a], lo, hi);
        for (int64_t i = lo[0]; i <= hi[0]; i++)
            for (int64_t j = lo[1]; j <= hi[1]; j++)
                for (int64_t k = lo[2]; k <= hi[2]; k++) w->head[bucket(g, i, j, k) + 1]++;
    }
    for (size_t b = 0; b < nb; b++) {
        w->head[b + 1] += w->head[b];
        w->cur[b] = w->head[b];
    }
    for (int a = 0; a < nact; a++) {
        int t = w->act[a];
        cell_range(g, w->bb + 6 * (size_t)t, lo, hi);
        for (int64_t i = lo[0]; i <= hi[0]; i++)
            for (int64_t j = lo[1]; j <= hi[1]; j++)
                for (int64_t k = lo[2]; k <= hi[2]; k++) w->ent[w->cur[bucket(g, i, j, k)]++] = t;
    }
    return TP_OK;
}

/* ---- the search -------------------------------------------------------- */

static int boxes_overlap(const double *p, const double *q)
{
    for (int c = 0; c < 3; c++)
        if (p[c] > q[3 + c] || q[c] > p[3 + c]) return 0;
    return 1;
}

static int share_vertex(const int *a, const int *b)
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            if (a[i] == b[j]) return 1;
    return 0;
}

/* Hits of one t, the smallest `room` u kept sorted (insertion: few hits). */
typedef struct hitbuf {
    int n, room;
    int u[TP_ISECT_NSTORE];
    double p[TP_ISECT_NSTORE][3];
} hitbuf;

static void hit_add(hitbuf *hb, int u, const double *p)
{
    int pos = hb->n;
    while (pos > 0 && hb->u[pos - 1] > u) pos--;
    if (pos >= hb->room) return;
    int last = hb->n < hb->room ? hb->n : hb->room - 1;
    for (int i = last; i > pos; i--) {
        hb->u[i] = hb->u[i - 1];
        memcpy(hb->p[i], hb->p[i - 1], sizeof hb->p[i]);
    }
    hb->u[pos] = u;
    memcpy(hb->p[pos], p, sizeof hb->p[pos]);
    if (hb->n < hb->room) hb->n++;
}

static void z0_extend(const tp_mesh *m, const int *tv, double *zmin, double *zmax)
{
    for (int i = 0; i < 3; i++) {
        double z = m->x0[3 * (size_t)tv[i] + 2];
        if (z < *zmin) *zmin = z;
        if (z > *zmax) *zmax = z;
    }
}

/* Boxes, the searched list and the mean edge; the grid origin. */
static int prepare(tp_isect_ws *w, const double *x, const unsigned char *mask, int *nact_out, grid *g,
                   double *extent)
{
    const tp_mesh *m = w->m;
    for (long i = 0; i < 3L * m->nv; i++)
        if (!isfinite(x[i])) {
            tp_error_set(TP_ERR_NUMERIC, "tp_isect_find: non-finite coordinate %d of vertex %ld", (int)(i % 3),
                         i / 3);
            return TP_ERR_NUMERIC;
        }
    int nact = 0;
    double esum = 0, glo[3] = {INFINITY, INFINITY, INFINITY}, ghi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int t = 0; t < m->nt; t++) {
        const int *tv = m->tri + 3 * (size_t)t;
        if (mask && !mask[tv[0]] && !mask[tv[1]] && !mask[tv[2]]) continue;
        w->act[nact++] = t;
        double *bb = w->bb + 6 * (size_t)t;
        for (int c = 0; c < 3; c++) {
            double a = x[3 * (size_t)tv[0] + c], b = x[3 * (size_t)tv[1] + c], d = x[3 * (size_t)tv[2] + c];
            bb[c] = fmin(a, fmin(b, d));
            bb[3 + c] = fmax(a, fmax(b, d));
            glo[c] = fmin(glo[c], bb[c]);
            ghi[c] = fmax(ghi[c], bb[3 + c]);
        }
        for (int i = 0; i < 3; i++) esum += dist3(x + 3 * (size_t)tv[i], x + 3 * (size_t)tv[(i + 1) % 3]);
    }
    *nact_out = nact;
    if (nact == 0) return TP_OK;
    g->h = esum / (3.0 * nact);
    if (!(g->h > 0) || !isfinite(g->h)) {
        tp_error_set(TP_ERR_NUMERIC, "tp_isect_find: mean edge %g of the %d searched triangles", g->h, nact);
        return TP_ERR_NUMERIC;
    }
    *extent = 0;
    for (int c = 0; c < 3; c++) {
        g->org[c] = glo[c];
        *extent = fmax(*extent, ghi[c] - glo[c]);
    }
    size_t nb = 1;
    while (nb < 2 * (size_t)nact) nb <<= 1;
    g->mask = nb - 1;
    return TP_OK;
}

int tp_isect_find(tp_isect_ws *w, const double *x, const unsigned char *mask, tp_isect_out *out)
{
    if (!w || !x || !out) {
        tp_error_set(TP_ERR_INPUT, "tp_isect_find: NULL argument");
        return TP_ERR_INPUT;
    }
    double t0 = tp_wtime();
    const tp_mesh *m = w->m;
    memset(out, 0, sizeof *out);
    out->tri_a = out->tri_b = -1;
    out->complete = 1;
    int nact = 0, rc;
    grid g;
    double extent = 0;
    if ((rc = prepare(w, x, mask, &nact, &g, &extent)) != TP_OK) return rc;
    out->nactive = nact;
    tp_count("isect.find", 1);
    if (nact == 0) return TP_OK;
    if ((rc = grid_build(w, nact, &g, extent)) != TP_OK) return rc;
    out->cell = g.h;

    for (int t = 0; t < m->nt; t++) w->stamp[t] = -1;
    double zmin = INFINITY, zmax = -INFINITY;
    const double *P[3], *Q[3];
    for (int a = 0; a < nact; a++) {
        int t = w->act[a];
        const int *tv = m->tri + 3 * (size_t)t;
        const double *bt = w->bb + 6 * (size_t)t;
        for (int i = 0; i < 3; i++) P[i] = x + 3 * (size_t)tv[i];
        hitbuf hb = {.n = 0, .room = TP_ISECT_NSTORE - out->nstored};
        long nhit = 0;
        int64_t lo[3], hi[3];
        cell_range(&g, bt, lo, hi);
        for (int64_t i = lo[0]; i <= hi[0]; i++)
            for (int64_t j = lo[1]; j <= hi[1]; j++)
                for (int64_t k = lo[2]; k <= hi[2]; k++) {
                    size_t b = bucket(&g, i, j, k);
                    for (size_t e = w->head[b]; e < w->head[b + 1]; e++) {
                        int u = w->ent[e];
                        if (u <= t || w->stamp[u] == t) continue;
                        w->stamp[u] = t;
                        const int *uv = m->tri + 3 * (size_t)u;
                        if (!boxes_overlap(bt, w->bb + 6 * (size_t)u) || share_vertex(tv, uv)) continue;
                        out->ncand++;
                        for (int q = 0; q < 3; q++) Q[q] = x + 3 * (size_t)uv[q];
                        double p[3];
                        if (!tp_isect_tri_tri(P, Q, p)) continue;
                        nhit++;
                        z0_extend(m, tv, &zmin, &zmax);
                        z0_extend(m, uv, &zmin, &zmax);
                        if (hb.room > 0) hit_add(&hb, u, p);
                    }
                }
        for (int h = 0; h < hb.n; h++) {
            out->pair[out->nstored][0] = t;
            out->pair[out->nstored][1] = hb.u[h];
            memcpy(out->point[out->nstored], hb.p[h], sizeof hb.p[h]);
            out->nstored++;
        }
        out->npairs += nhit;
        if (out->npairs >= w->kmax && a + 1 < nact) {
            out->complete = 0;
            break;
        }
    }
    if (out->npairs > 0) {
        out->tri_a = out->pair[0][0];
        out->tri_b = out->pair[0][1];
        out->z0_min = zmin;
        out->z0_max = zmax;
    }
    tp_count("isect.cand", out->ncand);
    tp_count("isect.pairs", out->npairs);
    tp_time_add("isect.find", tp_wtime() - t0);
    return TP_OK;
}
