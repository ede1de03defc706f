/* modes.c - character of a displacement field on the tube (modes.h). */
#include "analysis/modes.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/geometry.h"

int tp_mode_character(const tp_mesh *m, const double *u, tp_mode_char *out)
{
    memset(out, 0, sizeof *out);
    if (m->nring < 2 || m->nper < 4) {
        tp_error_set(TP_ERR_INPUT, "mode character: the mesh has no body rings");
        return TP_ERR_INPUT;
    }
    const int np = m->nper, nr = m->nring;
    double *col = tp_calloc((size_t)np, sizeof(double)), *ringw = tp_calloc((size_t)nr, sizeof(double));
    double *s = tp_malloc(sizeof(double) * nr), *y = tp_malloc(sizeof(double) * nr);
    double *best = tp_malloc(sizeof(double) * nr);
    int *ncol = tp_calloc((size_t)np, sizeof(int));
    int rc = TP_OK;
    if (!col || !ringw || !s || !y || !best || !ncol) { rc = TP_ERR_NOMEM; goto out; }
    double tot = 0, zc = 0;
    for (int v = 0; v < m->nv; v++) {
        if (m->ring[v] < 0) continue;
        const double ph = m->phi0[v];
        double ur = u[3 * v] * cos(ph) + u[3 * v + 1] * sin(ph);
        double w = ur * ur;
        if (!isfinite(w)) { tp_error_set(TP_ERR_NUMERIC, "mode character: non-finite field"); rc = TP_ERR_NUMERIC; goto out; }
        int k = (int)floor((ph + M_PI) / (2 * M_PI) * np) % np;
        if (k < 0) k += np;
        col[k] += w;
        ncol[k]++;
        ringw[m->ring[v]] += w;
        tot += w;
        zc += w * m->x0[3 * v + 2];
    }
    if (!(tot > 0)) { tp_error_set(TP_ERR_NUMERIC, "mode character: the field has no radial part on the body"); rc = TP_ERR_NUMERIC; goto out; }
    zc /= tot;
    double zw = 0;
    for (int v = 0; v < m->nv; v++) {
        if (m->ring[v] < 0) continue;
        const double ph = m->phi0[v];
        double ur = u[3 * v] * cos(ph) + u[3 * v + 1] * sin(ph), dz = m->x0[3 * v + 2] - zc;
        zw += ur * ur * dz * dz;
    }
    out->z_center = zc / m->L0;
    out->z_width = sqrt(zw / tot) / m->L0;
    int kmax = 0;
    for (int k = 0; k < np; k++) {
        col[k] = ncol[k] ? sqrt(col[k] / ncol[k]) : 0;
        if (col[k] > col[kmax]) kmax = k;
    }
    const double phk = -M_PI + (kmax + 0.5) * 2 * M_PI / np;
    out->phi_peak_deg = phk * 180 / M_PI;
    int half = 0;
    while (half < np / 2 && col[(kmax + half + 1) % np] >= 0.5 * col[kmax]
           && col[(kmax - half - 1 + np) % np] >= 0.5 * col[kmax])
        half++;
    out->extent_deg = (half + 0.5) * 360.0 / np;
    if (out->extent_deg > 180) out->extent_deg = 180;
    /* The generator line through the peak: per ring the vertex nearest phk. */
    for (int i = 0; i < nr; i++) best[i] = INFINITY;
    for (int v = 0; v < m->nv; v++) {
        int i = m->ring[v];
        if (i < 0) continue;
        double d = fabs(remainder(m->phi0[v] - phk, 2 * M_PI));
        if (d < best[i]) {
            best[i] = d;
            y[i] = u[3 * v] * cos(m->phi0[v]) + u[3 * v + 1] * sin(m->phi0[v]);
            s[i] = m->x0[3 * v + 2];
        }
    }
    int i0 = (int)ceil(0.05 * (nr - 1)), i1 = (int)floor(0.95 * (nr - 1));
    if (i1 - i0 + 1 >= 8) {
        tp_wrinkle_ws *ws = tp_wrinkle_ws_create();
        if (!ws) { rc = TP_ERR_NOMEM; goto out; }
        tp_wrinkle_opts wo;
        tp_wrinkle_opts_default(&wo);
        tp_wrinkle_out wr;
        int wrc = tp_wrinkle_analyze(ws, i1 - i0 + 1, s + i0, y + i0, &wo, &wr, NULL);
        tp_wrinkle_ws_free(&ws);
        if (wrc == TP_OK && wr.found) {
            out->lambda = wr.lambda;
            out->wavenumber = 2 * M_PI / wr.lambda;
            out->multi = wr.multi;
        } else if (wrc != TP_OK) {
            tp_error_clear(); /* no spectrum: lambda = 0 says "none found" */
        }
    }
out:
    free(col); free(ringw); free(s); free(y); free(best); free(ncol);
    return rc;
}
