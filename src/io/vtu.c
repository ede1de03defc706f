/* vtu.c - states as VTK XML UnstructuredGrid files (ASCII), and the strict
 * reader for the files this writer produces.
 *
 * Exactness: Float64 values are printed with %.17g. Seventeen significant
 * digits identify an IEEE double uniquely and strtod rounds correctly, so
 * write -> read returns the identical bits. That is what lets a run, or any
 * energy, be recomputed from its files alone.
 *
 * Layout written (the reader relies on it and on nothing else):
 *   VTKFile > UnstructuredGrid > FieldData (R0, L0, edge_mean, hoop_dz,
 *   nring, nper, align) and Piece(NumberOfPoints, NumberOfCells) >
 *   PointData (lid, ring, [phi0], caller fields), CellData (lid),
 *   Points (Float64 x 3), Cells (connectivity, offsets, types = 5).
 *
 * Failure modes: a non-finite coordinate or field value is refused before the
 * file is opened (TP_ERR_NUMERIC, naming file, array and point), so a bad
 * state never replaces a good file; write errors surface as TP_ERR_IO from
 * tp_write_atomic. The reader names the file and the array for every
 * problem: missing section, wrong type or component count, too few or too
 * many numbers, a malformed or non-finite number (with its line), out-of-range
 * indices, a point count other than the one expected, inconsistent lid flags,
 * a ring index not below nring, point or cell counts larger than the file could hold (refused before any
 * allocation is sized by them).
 */
#include "io/output.h"

#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { VTK_TRIANGLE = 5 };

/* ---- writing ------------------------------------------------------------ */

static int name_ok(const char *s)
{
    if (!s || !*s) return 0;
    for (; *s; s++)
        if (!(isalnum((unsigned char)*s) || *s == '_' || *s == '-' || *s == '.' || *s == ' '))
            return 0;
    return 1;
}

static int check_finite(const char *path, const char *array, const double *v, long n, int ncomp)
{
    for (long i = 0; i < n; i++)
        if (!isfinite(v[i])) {
            tp_error_set(TP_ERR_NUMERIC, "%s: refusing to write non-finite value %g in array '%s' "
                         "(point %ld, component %ld)", path, v[i], array, i / ncomp, i % ncomp);
            return TP_ERR_NUMERIC;
        }
    return TP_OK;
}

/* Everything that could make the file wrong is checked here, before any
 * byte is written. */
static int validate(const char *path, const tp_mesh *m, const double *x,
                    const tp_vtu_field *fields, int nfields)
{
    if (!m || !x || !m->tri || !m->tri_lid || !m->vert_lid || !m->ring || m->nv <= 0 || m->nt <= 0
        || nfields < 0 || (nfields > 0 && !fields)) {
        tp_error_set(TP_ERR_INPUT, "%s: incomplete mesh or state (need x, tri, tri_lid, vert_lid, "
                     "ring)", path);
        return TP_ERR_INPUT;
    }
    int rc = check_finite(path, "Points", x, 3L * m->nv, 3);
    if (!rc && m->phi0) rc = check_finite(path, "phi0", m->phi0, m->nv, 1);
    if (rc) return rc;
    const double meta[4] = { m->R0, m->L0, m->edge_mean, m->hoop_dz };
    if (!isfinite(meta[0]) || !isfinite(meta[1]) || !isfinite(meta[2]) || !isfinite(meta[3])) {
        tp_error_set(TP_ERR_NUMERIC, "%s: refusing to write non-finite mesh metadata (R0, L0, "
                     "edge_mean, hoop_dz)", path);
        return TP_ERR_NUMERIC;
    }
    for (int k = 0; k < nfields; k++) {
        const tp_vtu_field *f = &fields[k];
        if (!name_ok(f->name) || !strcmp(f->name, "lid") || !strcmp(f->name, "ring")
            || !strcmp(f->name, "phi0")) {
            tp_error_set(TP_ERR_INPUT, "%s: field %d: bad or reserved name '%s'", path, k,
                         f->name ? f->name : "(null)");
            return TP_ERR_INPUT;
        }
        for (int j = 0; j < k; j++)
            if (!strcmp(fields[j].name, f->name)) {
                tp_error_set(TP_ERR_INPUT, "%s: field name '%s' used twice", path, f->name);
                return TP_ERR_INPUT;
            }
        if ((f->ncomp != 1 && f->ncomp != 3) || !f->values) {
            tp_error_set(TP_ERR_INPUT, "%s: field '%s': need 1 or 3 components and values", path,
                         f->name);
            return TP_ERR_INPUT;
        }
        if ((rc = check_finite(path, f->name, f->values, (long)f->ncomp * m->nv, f->ncomp))) return rc;
    }
    for (long i = 0; i < 3L * m->nt; i++)
        if (m->tri[i] < 0 || m->tri[i] >= m->nv) {
            tp_error_set(TP_ERR_INPUT, "%s: triangle %ld has vertex %d outside [0, %d)", path, i / 3,
                         m->tri[i], m->nv);
            return TP_ERR_INPUT;
        }
    return TP_OK;
}

typedef struct vtu_out {
    const char *path;
    const tp_mesh *m;
    const double *x;
    const tp_vtu_field *fields;
    int nfields;
} vtu_out;

static void put_doubles(FILE *f, const char *name, int ncomp, const double *v, int n)
{
    fprintf(f, "        <DataArray type=\"Float64\" Name=\"%s\" NumberOfComponents=\"%d\" "
            "format=\"ascii\">\n", name, ncomp);
    for (int i = 0; i < n; i++) {
        for (int c = 0; c < ncomp; c++) fprintf(f, c ? " %.17g" : "          %.17g", v[ncomp * i + c]);
        fputc('\n', f);
    }
    fputs("        </DataArray>\n", f);
}

/* Entry i of n integers, 20 to a line. */
static void put_int(FILE *f, int i, int n, int v)
{
    fprintf(f, "%s%d%c", i % 20 ? "" : "          ", v, (i % 20 == 19 || i == n - 1) ? '\n' : ' ');
}

static void put_lids(FILE *f, const char *name, int n, const unsigned char *v)
{
    fprintf(f, "        <DataArray type=\"Int32\" Name=\"%s\" format=\"ascii\">\n", name);
    for (int i = 0; i < n; i++) put_int(f, i, n, v[i]);
    fputs("        </DataArray>\n", f);
}

static int vtu_fill(FILE *f, void *ctx)
{
    const vtu_out *o = ctx;
    const tp_mesh *m = o->m;
    fputs("<?xml version=\"1.0\"?>\n"
          "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
          "  <UnstructuredGrid>\n"
          "    <FieldData>\n", f);
    const char *mname[4] = { "R0", "L0", "edge_mean", "hoop_dz" };
    const double mval[4] = { m->R0, m->L0, m->edge_mean, m->hoop_dz };
    for (int k = 0; k < 4; k++)
        fprintf(f, "      <DataArray type=\"Float64\" Name=\"%s\" NumberOfTuples=\"1\" "
                "format=\"ascii\">%.17g</DataArray>\n", mname[k], mval[k]);
    const char *iname[3] = { "nring", "nper", "align" };
    const int ival[3] = { m->nring, m->nper, m->align };
    for (int k = 0; k < 3; k++)
        fprintf(f, "      <DataArray type=\"Int32\" Name=\"%s\" NumberOfTuples=\"1\" "
                "format=\"ascii\">%d</DataArray>\n", iname[k], ival[k]);
    fprintf(f, "    </FieldData>\n"
            "    <Piece NumberOfPoints=\"%d\" NumberOfCells=\"%d\">\n"
            "      <PointData>\n", m->nv, m->nt);
    put_lids(f, "lid", m->nv, m->vert_lid);
    fputs("        <DataArray type=\"Int32\" Name=\"ring\" format=\"ascii\">\n", f);
    for (int i = 0; i < m->nv; i++) put_int(f, i, m->nv, m->ring[i]);
    fputs("        </DataArray>\n", f);
    if (m->phi0) put_doubles(f, "phi0", 1, m->phi0, m->nv);
    for (int k = 0; k < o->nfields; k++)
        put_doubles(f, o->fields[k].name, o->fields[k].ncomp, o->fields[k].values, m->nv);
    fputs("      </PointData>\n      <CellData>\n", f);
    put_lids(f, "lid", m->nt, m->tri_lid);
    fputs("      </CellData>\n      <Points>\n", f);
    put_doubles(f, "Points", 3, o->x, m->nv);
    fputs("      </Points>\n      <Cells>\n"
          "        <DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\n", f);
    for (int t = 0; t < m->nt; t++)
        fprintf(f, "          %d %d %d\n", m->tri[3 * t], m->tri[3 * t + 1], m->tri[3 * t + 2]);
    fputs("        </DataArray>\n"
          "        <DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">\n", f);
    for (int t = 0; t < m->nt; t++) put_int(f, t, m->nt, 3 * (t + 1));
    fputs("        </DataArray>\n"
          "        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n", f);
    for (int t = 0; t < m->nt; t++) put_int(f, t, m->nt, VTK_TRIANGLE);
    fputs("        </DataArray>\n      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n", f);
    if (ferror(f)) {
        tp_error_set(TP_ERR_IO, "%s: write failed: %s", o->path, strerror(errno));
        return TP_ERR_IO;
    }
    return TP_OK;
}

int tp_vtu_write(const char *path, const tp_mesh *m, const double *x,
                 const tp_vtu_field *fields, int nfields)
{
    double t0 = tp_wtime();
    int rc = validate(path, m, x, fields, nfields);
    if (rc) return rc;
    vtu_out o = { path, m, x, fields, nfields };
    rc = tp_write_atomic(path, vtu_fill, &o);
    tp_count("vtu.write", 1);
    tp_time_add("output.vtu", tp_wtime() - t0);
    return rc;
}

/* ---- reading ------------------------------------------------------------ */

/* The whole file, NUL-terminated, so that searches can use strstr; [b, e)
 * ranges below always lie inside it. */
typedef struct vtu_in {
    const char *path;
    char *buf;
    size_t n;
} vtu_in;

static int slurp(vtu_in *F, const char *path)
{
    F->path = path;
    F->buf = NULL;
    FILE *f = fopen(path, "rb");
    if (!f) {
        tp_error_set(TP_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
        return TP_ERR_IO;
    }
    long len = -1;
    if (fseek(f, 0, SEEK_END) == 0) len = ftell(f);
    if (len < 0 || fseek(f, 0, SEEK_SET) != 0) {
        tp_error_set(TP_ERR_IO, "%s: cannot determine size: %s", path, strerror(errno));
        fclose(f);
        return TP_ERR_IO;
    }
    F->buf = tp_malloc((size_t)len + 1);
    if (!F->buf) { fclose(f); return TP_ERR_NOMEM; }
    F->n = fread(F->buf, 1, (size_t)len, f);
    int bad = ferror(f) || F->n != (size_t)len;
    fclose(f);
    if (bad) {
        tp_error_set(TP_ERR_IO, "%s: read failed", path);
        TP_FREE(F->buf);
        return TP_ERR_IO;
    }
    F->buf[F->n] = 0;
    if (memchr(F->buf, 0, F->n)) {
        tp_error_set(TP_ERR_INPUT, "%s: binary data (NUL byte): not an ASCII VTU file", path);
        TP_FREE(F->buf);
        return TP_ERR_INPUT;
    }
    return TP_OK;
}

static long line_of(const vtu_in *F, const char *p)
{
    long l = 1;
    for (const char *q = F->buf; q < p; q++) l += *q == '\n';
    return l;
}

/* First occurrence of needle in [b, e), or NULL. */
static const char *find_in(const char *b, const char *e, const char *needle)
{
    const char *p = strstr(b, needle);
    return (p && p + strlen(needle) <= e) ? p : NULL;
}

/* The element <tag ...> ... </tag> within [b, e): [tb, te) holds its start
 * tag's attributes, [cb, ce) its content. */
static int element(const vtu_in *F, const char *b, const char *e, const char *tag,
                   const char **tb, const char **te, const char **cb, const char **ce)
{
    char open[64], close[64];
    snprintf(open, sizeof open, "<%s", tag);
    snprintf(close, sizeof close, "</%s>", tag);
    const char *p = b;
    size_t lo = strlen(open);
    for (;;) {
        p = find_in(p, e, open);
        if (!p) {
            tp_error_set(TP_ERR_INPUT, "%s: no <%s> element where expected", F->path, tag);
            return TP_ERR_INPUT;
        }
        if (p[lo] == '>' || isspace((unsigned char)p[lo])) break;
        p += lo;
    }
    const char *gt = find_in(p, e, ">");
    const char *end = gt ? find_in(gt, e, close) : NULL;
    if (!end) {
        tp_error_set(TP_ERR_INPUT, "%s: <%s> at line %ld is not closed (truncated file?)", F->path,
                     tag, line_of(F, p));
        return TP_ERR_INPUT;
    }
    *tb = p + lo;
    *te = gt;
    *cb = gt + 1;
    *ce = end;
    return TP_OK;
}

/* Value of attribute key="..." in the start tag [tb, te), copied to out;
 * 0 if absent. */
static int attr(const char *tb, const char *te, const char *key, char *out, size_t cap)
{
    size_t lk = strlen(key);
    for (const char *p = tb; p + lk + 2 <= te; p++) {
        if (!isspace((unsigned char)p[-1]) || strncmp(p, key, lk) || p[lk] != '=' || p[lk + 1] != '"')
            continue;
        const char *v = p + lk + 2, *q = v;
        while (q < te && *q != '"') q++;
        if (q >= te || (size_t)(q - v) >= cap) return 0;
        memcpy(out, v, (size_t)(q - v));
        out[q - v] = 0;
        return 1;
    }
    return 0;
}

/* Content [*cb, *ce) of the DataArray named name (NULL: the first one) in
 * [b, e), after checking its type and component count. Returns TP_OK, or
 * TP_ERR_INPUT; if optional and the array is absent, returns TP_OK with
 * *cb = NULL. */
static int data_array(const vtu_in *F, const char *sect, const char *b, const char *e,
                      const char *name, const char *type, int ncomp, int optional,
                      const char **cb, const char **ce)
{
    const char *p = b, *tb, *te;
    char buf[128];
    for (;;) {
        if (!find_in(p, e, "<DataArray")) {
            if (optional) { *cb = NULL; return TP_OK; }
            tp_error_set(TP_ERR_INPUT, "%s: %s: no DataArray%s%s%s", F->path, sect,
                         name ? " named '" : "", name ? name : "", name ? "'" : "");
            return TP_ERR_INPUT;
        }
        int rc = element(F, p, e, "DataArray", &tb, &te, cb, ce);
        if (rc) return rc;
        if (!name || (attr(tb, te, "Name", buf, sizeof buf) && !strcmp(buf, name))) break;
        p = *ce;
    }
    const char *what = name ? name : sect;
    if (!attr(tb, te, "type", buf, sizeof buf) || strcmp(buf, type)) {
        tp_error_set(TP_ERR_INPUT, "%s: %s: array '%s' has type '%s', expected %s", F->path, sect,
                     what, attr(tb, te, "type", buf, sizeof buf) ? buf : "(none)", type);
        return TP_ERR_INPUT;
    }
    if (!attr(tb, te, "format", buf, sizeof buf) || strcmp(buf, "ascii")) {
        tp_error_set(TP_ERR_INPUT, "%s: %s: array '%s' is not format=\"ascii\"", F->path, sect, what);
        return TP_ERR_INPUT;
    }
    int nc = attr(tb, te, "NumberOfComponents", buf, sizeof buf) ? atoi(buf) : 1;
    if (nc != ncomp) {
        tp_error_set(TP_ERR_INPUT, "%s: %s: array '%s' has %d components, expected %d", F->path,
                     sect, what, nc, ncomp);
        return TP_ERR_INPUT;
    }
    return TP_OK;
}

/* Parses exactly n numbers from [b, e); anything else is an error naming
 * the array. Numbers must be separated by whitespace. */
static int parse_numbers(const vtu_in *F, const char *what, const char *b, const char *e, long n,
                         double *d, int *iv)
{
    const char *p = b;
    for (long i = 0; i < n; i++) {
        while (p < e && isspace((unsigned char)*p)) p++;
        if (p >= e) {
            tp_error_set(TP_ERR_INPUT, "%s: array '%s': expected %ld numbers, found %ld", F->path,
                         what, n, i);
            return TP_ERR_INPUT;
        }
        char *q;
        errno = 0;
        /* strtod's ERANGE also flags subnormal results, which are exact
         * here; overflow shows up as a non-finite value instead. */
        if (d) {
            d[i] = strtod(p, &q);
            if (q > p && q <= e && !isfinite(d[i])) {
                tp_error_set(TP_ERR_NUMERIC, "%s: array '%s': non-finite value at line %ld", F->path,
                             what, line_of(F, p));
                return TP_ERR_NUMERIC;
            }
        } else {
            long v = strtol(p, &q, 10);
            if (v < INT_MIN || v > INT_MAX) errno = ERANGE;
            iv[i] = (int)v;
        }
        if (d) errno = 0;
        if (q == p || q > e || errno == ERANGE || (q < e && !isspace((unsigned char)*q))) {
            tp_error_set(TP_ERR_INPUT, "%s: array '%s': bad number (entry %ld) at line %ld", F->path,
                         what, i, line_of(F, p));
            return TP_ERR_INPUT;
        }
        p = q;
    }
    while (p < e && isspace((unsigned char)*p)) p++;
    if (p != e) {
        tp_error_set(TP_ERR_INPUT, "%s: array '%s': more than the expected %ld numbers (line %ld)",
                     F->path, what, n, line_of(F, p));
        return TP_ERR_INPUT;
    }
    return TP_OK;
}

/* The Piece element and its declared sizes. */
static int piece(const vtu_in *F, const char **pb, const char **pe, int *nv, int *nt)
{
    const char *tb, *te, *b, *e;
    char buf[32];
    int rc = element(F, F->buf, F->buf + F->n, "UnstructuredGrid", &tb, &te, &b, &e);
    if (!rc) rc = element(F, b, e, "Piece", &tb, &te, pb, pe);
    if (rc) return rc;
    char *end;
    long a = -1, c = -1;
    if (attr(tb, te, "NumberOfPoints", buf, sizeof buf)) a = strtol(buf, &end, 10);
    if (attr(tb, te, "NumberOfCells", buf, sizeof buf)) c = strtol(buf, &end, 10);
    if (a <= 0 || c <= 0 || a > INT_MAX / 3 || c > INT_MAX / 3) {
        tp_error_set(TP_ERR_INPUT, "%s: Piece: missing or bad NumberOfPoints/NumberOfCells", F->path);
        return TP_ERR_INPUT;
    }
    /* A point is 3 numbers and a cell 3 indices, at least 5 bytes ("0 0 0")
     * each: a count the file cannot hold is refused before it sizes any
     * allocation (a corrupt header must not cost gigabytes). */
    if ((size_t)a > F->n / 5 || (size_t)c > F->n / 5) {
        tp_error_set(TP_ERR_INPUT, "%s: Piece: %ld points and %ld cells cannot fit in a file of %zu "
                     "bytes (truncated file?)", F->path, a, c, F->n);
        return TP_ERR_INPUT;
    }
    *nv = (int)a;
    *nt = (int)c;
    return TP_OK;
}

static int read_points_in(const vtu_in *F, const char *pb, const char *pe, int nv, double *x)
{
    const char *tb, *te, *b, *e, *cb, *ce;
    int rc = element(F, pb, pe, "Points", &tb, &te, &b, &e);
    if (!rc) rc = data_array(F, "Points", b, e, NULL, "Float64", 3, 0, &cb, &ce);
    if (!rc) rc = parse_numbers(F, "Points", cb, ce, 3L * nv, x, NULL);
    return rc;
}

int tp_vtu_read_points(const char *path, int nv_expected, double *x)
{
    double t0 = tp_wtime();
    vtu_in F;
    int rc = slurp(&F, path);
    if (rc) return rc;
    const char *pb, *pe;
    int nv, nt;
    rc = piece(&F, &pb, &pe, &nv, &nt);
    if (!rc && nv != nv_expected) {
        tp_error_set(TP_ERR_INPUT, "%s: has %d points, expected %d (another mesh?)", path, nv,
                     nv_expected);
        rc = TP_ERR_INPUT;
    }
    if (!rc) rc = read_points_in(&F, pb, pe, nv, x);
    free(F.buf);
    tp_count("vtu.read", 1);
    tp_time_add("input.vtu", tp_wtime() - t0);
    return rc;
}

/* Int32 array of n entries, each in [lo, hi]. */
static int read_ints(const vtu_in *F, const char *sect, const char *b, const char *e,
                     const char *name, long n, int lo, int hi, int *out)
{
    const char *cb, *ce;
    int rc = data_array(F, sect, b, e, name, "Int32", 1, 0, &cb, &ce);
    if (!rc) rc = parse_numbers(F, name, cb, ce, n, NULL, out);
    for (long i = 0; !rc && i < n; i++)
        if (out[i] < lo || out[i] > hi) {
            tp_error_set(TP_ERR_INPUT, "%s: %s array '%s': entry %ld = %d outside [%d, %d]", F->path,
                         sect, name, i, out[i], lo, hi);
            rc = TP_ERR_INPUT;
        }
    return rc;
}

static int read_field_data(const vtu_in *F, tp_mesh *m)
{
    const char *tb, *te, *b, *e, *ub, *ue, *cb, *ce;
    int rc = element(F, F->buf, F->buf + F->n, "UnstructuredGrid", &tb, &te, &ub, &ue);
    if (!rc) rc = element(F, ub, ue, "FieldData", &tb, &te, &b, &e);
    const char *dn[4] = { "R0", "L0", "edge_mean", "hoop_dz" };
    double *dv[4] = { &m->R0, &m->L0, &m->edge_mean, &m->hoop_dz };
    for (int k = 0; !rc && k < 4; k++) {
        rc = data_array(F, "FieldData", b, e, dn[k], "Float64", 1, 0, &cb, &ce);
        if (!rc) rc = parse_numbers(F, dn[k], cb, ce, 1, dv[k], NULL);
    }
    const char *in[3] = { "nring", "nper", "align" };
    int *iv[3] = { &m->nring, &m->nper, &m->align };
    for (int k = 0; !rc && k < 3; k++) rc = read_ints(F, "FieldData", b, e, in[k], 1, 0, INT_MAX, iv[k]);
    /* ring[] indexes the hoops: users size per-hoop arrays by nring. */
    for (int v = 0; !rc && v < m->nv; v++)
        if (m->ring[v] >= m->nring) {
            tp_error_set(TP_ERR_INPUT, "%s: point %d has ring %d but FieldData nring is %d", F->path,
                         v, m->ring[v], m->nring);
            rc = TP_ERR_INPUT;
        }
    return rc;
}

/* Cells: triangles only, offsets 3, 6, ..., indices inside the point range. */
static int read_cells(const vtu_in *F, const char *pb, const char *pe, tp_mesh *m)
{
    const char *tb, *te, *b, *e, *cb, *ce;
    int rc = element(F, pb, pe, "Cells", &tb, &te, &b, &e);
    if (!rc) rc = read_ints(F, "Cells", b, e, "connectivity", 3L * m->nt, 0, m->nv - 1, m->tri);
    int *tmp = rc ? NULL : tp_malloc((size_t)m->nt * sizeof *tmp);
    if (!rc && !tmp) rc = TP_ERR_NOMEM;
    if (!rc) rc = read_ints(F, "Cells", b, e, "offsets", m->nt, 3, 3 * m->nt, tmp);
    for (int t = 0; !rc && t < m->nt; t++)
        if (tmp[t] != 3 * (t + 1)) {
            tp_error_set(TP_ERR_INPUT, "%s: cell %d is not a triangle (offsets)", F->path, t);
            rc = TP_ERR_INPUT;
        }
    /* types are UInt8 in the file: parse them as integers all the same. */
    if (!rc) rc = data_array(F, "Cells", b, e, "types", "UInt8", 1, 0, &cb, &ce);
    if (!rc) rc = parse_numbers(F, "types", cb, ce, m->nt, NULL, tmp);
    for (int t = 0; !rc && t < m->nt; t++)
        if (tmp[t] != VTK_TRIANGLE) {
            tp_error_set(TP_ERR_INPUT, "%s: cell %d has VTK type %d, expected triangle (5)", F->path,
                         t, tmp[t]);
            rc = TP_ERR_INPUT;
        }
    free(tmp);
    return rc;
}

/* Point/cell lid flags, ring, phi0. vert_lid is a function of tri_lid (a
 * vertex belongs to the lid of any lid triangle it touches): a file where
 * they disagree is corrupt. */
static int read_flags(const vtu_in *F, const char *pb, const char *pe, tp_mesh *m)
{
    const char *tb, *te, *b, *e, *cb, *ce;
    int *iv = tp_malloc((size_t)(m->nv > m->nt ? m->nv : m->nt) * sizeof *iv);
    if (!iv) return TP_ERR_NOMEM;
    int rc = element(F, pb, pe, "CellData", &tb, &te, &b, &e);
    if (!rc) rc = read_ints(F, "CellData", b, e, "lid", m->nt, 0, 2, iv);
    for (int t = 0; !rc && t < m->nt; t++) m->tri_lid[t] = (unsigned char)iv[t];
    if (!rc) rc = element(F, pb, pe, "PointData", &tb, &te, &b, &e);
    if (!rc) rc = read_ints(F, "PointData", b, e, "lid", m->nv, 0, 2, iv);
    for (int v = 0; !rc && v < m->nv; v++) m->vert_lid[v] = (unsigned char)iv[v];
    if (!rc) rc = read_ints(F, "PointData", b, e, "ring", m->nv, -1, INT_MAX, m->ring);
    if (!rc) rc = data_array(F, "PointData", b, e, "phi0", "Float64", 1, 1, &cb, &ce);
    if (!rc && cb) rc = parse_numbers(F, "phi0", cb, ce, m->nv, m->phi0, NULL);
    else if (!rc) TP_FREE(m->phi0); /* tp_mesh_build_topology derives it */
    if (!rc) {
        memset(iv, 0, (size_t)m->nv * sizeof *iv);
        for (int t = 0; t < m->nt; t++)
            for (int a = 0; a < 3; a++)
                if (m->tri_lid[t]) iv[m->tri[3 * t + a]] = m->tri_lid[t];
        for (int v = 0; v < m->nv; v++)
            if (iv[v] != m->vert_lid[v]) {
                tp_error_set(TP_ERR_INPUT, "%s: point %d has lid %d but its triangles say %d",
                             F->path, v, m->vert_lid[v], iv[v]);
                rc = TP_ERR_INPUT;
                break;
            }
    }
    free(iv);
    return rc;
}

int tp_vtu_read_mesh(const char *path, tp_mesh **out)
{
    double t0 = tp_wtime();
    *out = NULL;
    vtu_in F;
    int rc = slurp(&F, path);
    if (rc) return rc;
    const char *pb, *pe;
    int nv, nt;
    tp_mesh *m = NULL;
    rc = piece(&F, &pb, &pe, &nv, &nt);
    if (!rc && !(m = tp_calloc(1, sizeof *m))) rc = TP_ERR_NOMEM;
    if (!rc) {
        m->nv = nv;
        m->nt = nt;
        m->x0 = tp_malloc(3 * (size_t)nv * sizeof *m->x0);
        m->tri = tp_malloc(3 * (size_t)nt * sizeof *m->tri);
        m->tri_lid = tp_malloc((size_t)nt);
        m->vert_lid = tp_malloc((size_t)nv);
        m->ring = tp_malloc((size_t)nv * sizeof *m->ring);
        m->phi0 = tp_malloc((size_t)nv * sizeof *m->phi0);
        if (!m->x0 || !m->tri || !m->tri_lid || !m->vert_lid || !m->ring || !m->phi0) rc = TP_ERR_NOMEM;
    }
    if (!rc) rc = read_points_in(&F, pb, pe, nv, m->x0);
    if (!rc) rc = read_cells(&F, pb, pe, m);
    if (!rc) rc = read_flags(&F, pb, pe, m);
    if (!rc) rc = read_field_data(&F, m);
    free(F.buf);
    if (!rc) {
        /* The stored metadata is what the writer's mesh had; topology may
         * derive its own, but the file is the authority. */
        double meta[4] = { m->R0, m->L0, m->edge_mean, m->hoop_dz };
        int imeta[3] = { m->nring, m->nper, m->align };
        rc = tp_mesh_build_topology(m);
        if (rc) {
            char msg[1024];
            snprintf(msg, sizeof msg, "%s", tp_error_msg());
            tp_error_set(rc, "%s: mesh topology: %s", path, msg);
        } else {
            m->R0 = meta[0]; m->L0 = meta[1]; m->edge_mean = meta[2]; m->hoop_dz = meta[3];
            m->nring = imeta[0]; m->nper = imeta[1]; m->align = imeta[2];
        }
    }
    if (rc) tp_mesh_free(&m);
    *out = m;
    tp_count("vtu.read", 1);
    tp_time_add("input.vtu", tp_wtime() - t0);
    return rc;
}
