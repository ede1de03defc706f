/* model.c - the energy model object: creation (mesh and parameter checks,
 * edge classes, lid triangle list, colourings), the deterministic sum, and
 * freeing and accessors (the gauge term is in gauge.c).
 *
 * E = E_s + E_b - p V + E_tau + E_cm (model.h); each active term (params.terms)
 * is evaluated by its own file (stretch.c, bend.c, pressure.c, hands.c, cm.c)
 * through the dispatch in eval.c, and counted ("<term>.energy|grad|hess").
 *
 * Failure modes: inconsistent meshes (edges not shared by exactly two
 * triangles, triangle or hinge vertices out of range or repeated) and
 * non-finite parameters or unknown term bits are rejected at creation (NULL,
 * TP_ERR_INPUT); allocation failure (NULL, TP_ERR_NOMEM).
 *
 * The model keeps a pointer to the mesh, which must outlive it.
 */
#include "model/terms.h"

#include <stdlib.h>
#include <string.h>

const char *const tp_term_names[TP_NTERMS] = {"stretch", "bend", "pressure", "hands", "cm"};
const char *const tp_model_cnt[3][TP_NTERMS] = {
    {"stretch.energy", "bend.energy", "pressure.energy", "hands.energy", "cm.energy"},
    {"stretch.grad", "bend.grad", "pressure.grad", "hands.grad", "cm.grad"},
    {"stretch.hess", "bend.hess", "pressure.hess", "hands.hess", "cm.hess"}};

enum { SUM_BLOCK = 512 };

double tp_model_sum(tp_model *M, const double *v, int n)
{
    const int nb = (n + SUM_BLOCK - 1) / SUM_BLOCK;
#pragma omp parallel for schedule(static) if (nb > 8)
    for (int b = 0; b < nb; b++) {
        const int e1 = (b + 1) * SUM_BLOCK < n ? (b + 1) * SUM_BLOCK : n;
        double s = 0;
        for (int e = b * SUM_BLOCK; e < e1; e++) s += v[e];
        M->part[b] = s;
    }
    double s = 0;
    for (int b = 0; b < nb; b++) s += M->part[b];
    return s;
}

int tp_model_bad(const char *term, const char *what, int bad)
{
    tp_error_set(TP_ERR_NUMERIC, "model: %s: degenerate or non-finite %s %d", term, what, bad);
    return TP_ERR_NUMERIC;
}

static int check_params(const tp_model_params *p)
{
    static const char *const name[7] = {"ks", "kb", "p", "ktau", "kcm", "theta", "lid_factor"};
    const double v[7] = {p->ks, p->kb, p->p, p->ktau, p->kcm, p->theta, p->lid_factor};
    for (int k = 0; k < 7; k++)
        if (!isfinite(v[k])) {
            tp_error_set(TP_ERR_INPUT, "model: parameter %s = %g is not finite", name[k], v[k]);
            return TP_ERR_INPUT;
        }
    if (p->terms & ~((1u << TP_NTERMS) - 1)) {
        tp_error_set(TP_ERR_INPUT, "model: unknown term bits 0x%x", p->terms);
        return TP_ERR_INPUT;
    }
    return TP_OK;
}

/* edge_lid[e] = 1 iff both triangles of e are lid triangles; also checks that
 * every triangle edge is a mesh edge and every edge has exactly two triangles. */
static int classify_edges(tp_model *M)
{
    const tp_mesh *m = M->m;
    int rc = TP_ERR_NOMEM;
    int *ptr = tp_calloc((size_t)m->nv + 1, sizeof *ptr);
    int *adj = tp_malloc(sizeof *adj * (size_t)m->ne);
    unsigned char *cnt = tp_calloc((size_t)m->ne, 1), *lid = tp_calloc((size_t)m->ne, 1);
    if (!ptr || !adj || !cnt || !lid) goto done;
    rc = TP_ERR_INPUT;
    for (int e = 0; e < m->ne; e++) {
        int i = m->edge[2 * e], j = m->edge[2 * e + 1];
        if (i < 0 || j >= m->nv || i >= j) {
            tp_error_set(TP_ERR_INPUT, "model: edge %d = (%d, %d) is not i < j in range", e, i, j);
            goto done;
        }
        ptr[i + 1]++;
    }
    for (int v = 0; v < m->nv; v++) ptr[v + 1] += ptr[v];
    {
        int *fill = tp_malloc(sizeof *fill * ((size_t)m->nv + 1));
        if (!fill) {
            rc = TP_ERR_NOMEM;
            goto done;
        }
        memcpy(fill, ptr, sizeof *fill * ((size_t)m->nv + 1));
        for (int e = 0; e < m->ne; e++) adj[fill[m->edge[2 * e]]++] = e;
        free(fill);
    }
    for (int t = 0; t < m->nt; t++) {
        const int *v = m->tri + 3 * t;
        for (int a = 0; a < 3; a++) {
            int i = v[a], j = v[(a + 1) % 3];
            if (i > j) {
                int s = i;
                i = j;
                j = s;
            }
            int e = -1;
            for (int q = ptr[i]; q < ptr[i + 1]; q++)
                if (m->edge[2 * adj[q] + 1] == j) e = adj[q];
            if (e < 0) {
                tp_error_set(TP_ERR_INPUT, "model: triangle %d side (%d, %d) is not a mesh edge", t,
                             i, j);
                goto done;
            }
            if (cnt[e] < 255) cnt[e]++;
            lid[e] += m->tri_lid[t] != 0;
        }
    }
    for (int e = 0; e < m->ne; e++) {
        if (cnt[e] != 2) {
            tp_error_set(TP_ERR_INPUT, "model: edge %d has %d triangles (closed surface expected)", e,
                         cnt[e]);
            goto done;
        }
        M->edge_lid[e] = lid[e] == 2;
    }
    rc = TP_OK;
done:
    free(ptr);
    free(adj);
    free(cnt);
    free(lid);
    return rc;
}

static int check_mesh(const tp_mesh *m)
{
    if (m->nv <= 0 || m->nt <= 0 || m->ne <= 0 || m->nh < 0 || !m->tri || !m->edge || !m->l0 ||
        (m->nh > 0 && (!m->hinge || !m->hinge_kind)) || !m->tri_lid) {
        tp_error_set(TP_ERR_INPUT, "model: incomplete mesh (nv %d, nt %d, ne %d, nh %d)", m->nv,
                     m->nt, m->ne, m->nh);
        return TP_ERR_INPUT;
    }
    for (int t = 0; t < m->nt; t++) {
        const int *v = m->tri + 3 * t;
        for (int a = 0; a < 3; a++)
            if (v[a] < 0 || v[a] >= m->nv || v[a] == v[(a + 1) % 3]) {
                tp_error_set(TP_ERR_INPUT, "model: triangle %d has bad vertices", t);
                return TP_ERR_INPUT;
            }
        if (m->tri_lid[t] > 2) {
            tp_error_set(TP_ERR_INPUT, "model: triangle %d has lid code %d", t, m->tri_lid[t]);
            return TP_ERR_INPUT;
        }
    }
    for (int h = 0; h < m->nh; h++) {
        const int *v = m->hinge + 4 * h;
        for (int a = 0; a < 4; a++) {
            int ok = v[a] >= 0 && v[a] < m->nv;
            for (int b = 0; b < a; b++) ok = ok && v[a] != v[b];
            if (!ok) {
                tp_error_set(TP_ERR_INPUT, "model: hinge %d has bad or repeated vertices", h);
                return TP_ERR_INPUT;
            }
        }
    }
    return TP_OK;
}

static int colour(tp_colour *C, int n, int k, const int *elem, int nv)
{
    C->ncolour = tp_colouring(n, k, elem, k, nv, &C->order, &C->cptr);
    return C->ncolour < 0 ? tp_error_code() : TP_OK;
}

tp_model *tp_model_create(const tp_mesh *m, const tp_model_params *par)
{
    if (!m || !par) {
        tp_error_set(TP_ERR_INPUT, "tp_model_create: NULL mesh or parameters");
        return NULL;
    }
    if (check_params(par) || check_mesh(m)) return NULL;
    if ((par->terms & TP_TERM_BIT(TP_TERM_CM)) && (m->nlid_vert[0] <= 0 || m->nlid_vert[1] <= 0 ||
                                                   !m->lid_vert[0] || !m->lid_vert[1])) {
        tp_error_set(TP_ERR_INPUT, "tp_model_create: the cm term needs both lid vertex sets");
        return NULL;
    }
    tp_model *M = tp_calloc(1, sizeof *M);
    if (!M) return NULL;
    M->m = m;
    M->par = *par;
    for (int t = 0; t < TP_NTERMS; t++) {
        for (int k = 0; k < 3; k++) tp_count_declare(tp_model_cnt[k][t]);
    }

    int nmax = m->ne > m->nt ? m->ne : m->nt;
    if (m->nh > nmax) nmax = m->nh;
    M->edge_lid = tp_calloc((size_t)m->ne, 1);
    M->ework = tp_malloc(sizeof *M->ework * (size_t)nmax);
    M->part = tp_malloc(sizeof *M->part * ((size_t)nmax / SUM_BLOCK + 1));
    M->vec = tp_malloc(sizeof *M->vec * 3 * (size_t)m->nv);
    M->lt = tp_malloc(sizeof *M->lt * (size_t)m->nt);
    M->lt_vert = tp_malloc(sizeof *M->lt_vert * 3 * (size_t)m->nt);
    if (!M->edge_lid || !M->ework || !M->part || !M->vec || !M->lt || !M->lt_vert) goto fail;
    if (classify_edges(M)) goto fail;

    /* lid triangles, left lid first, each in mesh order */
    for (int s = 1; s <= 2; s++)
        for (int t = 0; t < m->nt; t++)
            if (m->tri_lid[t] == s) {
                memcpy(M->lt_vert + 3 * M->nlt, m->tri + 3 * t, 3 * sizeof(int));
                M->lt[M->nlt++] = t;
            }

    if (colour(&M->ce, m->ne, 2, m->edge, m->nv) || colour(&M->ct, m->nt, 3, m->tri, m->nv) ||
        colour(&M->ch, m->nh, 4, m->hinge, m->nv) || colour(&M->clt, M->nlt, 3, M->lt_vert, m->nv))
        goto fail;
    return M;
fail:
    tp_model_free(&M);
    return NULL;
}

static void colour_free(tp_colour *C)
{
    TP_FREE(C->order);
    TP_FREE(C->cptr);
}

void tp_model_free(tp_model **Mp)
{
    if (!Mp || !*Mp) return;
    tp_model *M = *Mp;
    free(M->edge_lid);
    free(M->ework);
    free(M->part);
    free(M->vec);
    free(M->roll_nb);
    free(M->roll_dphi);
    free(M->lt);
    free(M->lt_vert);
    colour_free(&M->ce);
    colour_free(&M->ct);
    colour_free(&M->ch);
    colour_free(&M->clt);
    free(M->eblk);
    free(M->tblk);
    free(M->hblk);
    free(M);
    *Mp = NULL;
}

tp_model_params *tp_model_params_of(tp_model *M) { return &M->par; }
const tp_mesh *tp_model_mesh(const tp_model *M) { return M->m; }

