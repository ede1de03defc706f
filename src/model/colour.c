/* colour.c - greedy vertex-disjoint colouring of mesh elements.
 *
 * Elements (edges, triangles, hinges) are coloured so that no two elements of
 * one colour share a vertex: then the elements of a colour can add into the
 * gradient entries and Hessian blocks of their vertices in parallel without
 * races, and colours run in sequence. Greedy first fit in element order:
 * element e takes the smallest colour not used by an already coloured element
 * that shares a vertex with it. With a vertex-to-element adjacency list this
 * costs O(sum over elements of k * vertex degree); the colour count is at most
 * (number of elements sharing a vertex with e) + 1. Deterministic: the result
 * depends on the input order only.
 *
 * Failure modes: vertex ids outside [0, nv) or bad sizes (TP_ERR_INPUT), and
 * allocation failure (TP_ERR_NOMEM); both return -1.
 */
#include "model/terms.h"

#include <stdlib.h>

int tp_colouring(int nelem, int k, const int *elem, int stride, int nv, int **order, int **cptr)
{
    *order = NULL;
    *cptr = NULL;
    if (nelem < 0 || k < 1 || stride < k || nv < 0 || (nelem > 0 && !elem)) {
        tp_error_set(TP_ERR_INPUT, "tp_colouring: bad sizes (nelem %d, k %d, stride %d, nv %d)",
                     nelem, k, stride, nv);
        return -1;
    }
    for (long q = 0; q < (long)nelem * stride; q += stride)
        for (int a = 0; a < k; a++)
            if (elem[q + a] < 0 || elem[q + a] >= nv) {
                tp_error_set(TP_ERR_INPUT, "tp_colouring: element %ld has vertex %d outside [0, %d)",
                             q / stride, elem[q + a], nv);
                return -1;
            }

    int *vptr = tp_calloc((size_t)nv + 1, sizeof *vptr);
    int *vadj = tp_malloc(sizeof *vadj * ((size_t)nelem * k));
    int *col = tp_malloc(sizeof *col * (size_t)nelem);
    int *forbid = tp_malloc(sizeof *forbid * ((size_t)nelem + 1));
    int *ord = tp_malloc(sizeof *ord * (size_t)nelem);
    int *cp = NULL;
    int ncol = -1;
    if (!vptr || !vadj || !col || !forbid || !ord) goto done;

    /* vertex -> elements (CSR) */
    for (long q = 0; q < (long)nelem * stride; q += stride)
        for (int a = 0; a < k; a++) vptr[elem[q + a] + 1]++;
    for (int v = 0; v < nv; v++) vptr[v + 1] += vptr[v];
    {
        int *fill = tp_malloc(sizeof *fill * ((size_t)nv + 1));
        if (!fill) goto done;
        for (int v = 0; v <= nv; v++) fill[v] = vptr[v];
        for (int e = 0; e < nelem; e++)
            for (int a = 0; a < k; a++) vadj[fill[elem[(long)e * stride + a]]++] = e;
        free(fill);
    }

    ncol = 0;
    for (int e = 0; e <= nelem; e++) forbid[e] = -1;
    for (int e = 0; e < nelem; e++) col[e] = -1;
    for (int e = 0; e < nelem; e++) {
        for (int a = 0; a < k; a++) {
            int v = elem[(long)e * stride + a];
            for (int p = vptr[v]; p < vptr[v + 1]; p++)
                if (col[vadj[p]] >= 0) forbid[col[vadj[p]]] = e;
        }
        int c = 0;
        while (forbid[c] == e) c++;
        col[e] = c;
        if (c + 1 > ncol) ncol = c + 1;
    }

    /* group by colour, element order kept within a colour (counting sort) */
    cp = tp_calloc((size_t)ncol + 1, sizeof *cp);
    if (!cp) {
        ncol = -1;
        goto done;
    }
    for (int e = 0; e < nelem; e++) cp[col[e] + 1]++;
    for (int c = 0; c < ncol; c++) cp[c + 1] += cp[c];
    {
        int *cur = tp_malloc(sizeof *cur * ((size_t)ncol + 1));
        if (!cur) {
            ncol = -1;
            goto done;
        }
        for (int c = 0; c <= ncol; c++) cur[c] = cp[c];
        for (int e = 0; e < nelem; e++) ord[cur[col[e]]++] = e;
        free(cur);
    }
    *order = ord;
    *cptr = cp;
    ord = NULL;
    cp = NULL;

done:
    free(vptr);
    free(vadj);
    free(col);
    free(forbid);
    free(ord);
    free(cp);
    return ncol;
}
