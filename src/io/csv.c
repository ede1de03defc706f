/* csv.c - append-only numeric tables (branch.csv, iteration logs).
 *
 * Format: a header line of column names, then one row per tp_csv_row call,
 * values printed with %.17g (round-trip exact), optionally preceded by one
 * string column. Nothing is ever quoted: names and labels that would need
 * quoting (comma, quote, CR, LF) are refused, so every reader splits on ','.
 *
 * Durability: each row is formatted completely in memory, written with one
 * fwrite and flushed, so a run killed between rows leaves only whole rows;
 * fsync happens at close (it protects against power loss, which rows are
 * not worth a disk sync each). A non-finite value refuses the whole row
 * (TP_ERR_NUMERIC naming the column, the row and the file) before anything
 * is written. A failed write leaves the handle unusable: appending after a
 * possibly partial row would corrupt the table.
 *
 * Append mode is for resuming: the file must exist, its first line must be
 * exactly the header this call would write, and it must end with a complete
 * row (a newline); otherwise TP_ERR_INPUT (TP_ERR_IO if it cannot be read).
 */
#include "io/output.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

struct tp_csv {
    FILE *f;
    char *path;
    int ncols, labelled, broken;
    char **names;   /* copies, for error messages */
    char *line;     /* row buffer */
    size_t cap, base; /* allocated; needed without a label */
    long nrows;
};

/* Longest %.17g of a double ("-1.2345678901234567e-308") is 24 chars. */
enum { NUM_MAX = 32 };

static int token_ok(const char *s, int allow_empty)
{
    if (!s || (!*s && !allow_empty)) return 0;
    return strpbrk(s, ",\"\r\n") == NULL;
}

static void csv_free(tp_csv *c)
{
    if (!c) return;
    if (c->f) fclose(c->f);
    if (c->names)
        for (int k = 0; k < c->ncols; k++) free(c->names[k]);
    free(c->names);
    free(c->path);
    free(c->line);
    free(c);
}

static char *str_dup(const char *s)
{
    char *d = tp_malloc(strlen(s) + 1);
    if (d) strcpy(d, s);
    return d;
}

/* The existing file must start with header and end with a newline. */
static int check_existing(const char *path, const char *header)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        tp_error_set(TP_ERR_IO, "%s: cannot open for appending: %s", path, strerror(errno));
        return TP_ERR_IO;
    }
    size_t n = strlen(header);
    char *buf = tp_malloc(n + 1);
    if (!buf) { fclose(f); return TP_ERR_NOMEM; }
    size_t got = fread(buf, 1, n, f);
    int rc = TP_OK;
    if (ferror(f)) {
        tp_error_set(TP_ERR_IO, "%s: read failed", path);
        rc = TP_ERR_IO;
    } else if (got != n || memcmp(buf, header, n) != 0) {
        size_t l = 0;
        while (l < got && buf[l] != '\n') l++;
        tp_error_set(TP_ERR_INPUT, "%s: cannot append: header '%.*s' differs from '%.*s'", path,
                     (int)l, buf, (int)(n - 1), header);
        rc = TP_ERR_INPUT;
    } else if (fseek(f, -1, SEEK_END) != 0 || fgetc(f) != '\n') {
        tp_error_set(TP_ERR_INPUT, "%s: cannot append: last row is incomplete (no final newline)",
                     path);
        rc = TP_ERR_INPUT;
    }
    free(buf);
    fclose(f);
    return rc;
}

tp_csv *tp_csv_open_labelled(const char *path, const char *label_name, int ncols,
                             const char *const *names, int append)
{
    if (!path || ncols < 0 || (ncols > 0 && !names) || (ncols == 0 && !label_name)) {
        tp_error_set(TP_ERR_INPUT, "%s: csv: no columns", path ? path : "(null)");
        return NULL;
    }
    if (label_name && !token_ok(label_name, 0)) {
        tp_error_set(TP_ERR_INPUT, "%s: csv: bad label column name '%s'", path, label_name);
        return NULL;
    }
    size_t hlen = label_name ? strlen(label_name) + 2 : 2;
    for (int k = 0; k < ncols; k++) {
        if (!token_ok(names[k], 0)) {
            tp_error_set(TP_ERR_INPUT, "%s: csv: bad column name %d '%s' (empty, or has a comma, "
                         "quote or line break)", path, k, names[k] ? names[k] : "(null)");
            return NULL;
        }
        hlen += strlen(names[k]) + 1;
    }
    tp_csv *c = tp_calloc(1, sizeof *c);
    char *header = tp_malloc(hlen);
    if (!c || !header) { free(c); free(header); return NULL; }
    c->ncols = ncols;
    c->labelled = label_name != NULL;
    c->path = str_dup(path);
    c->names = tp_calloc((size_t)ncols, sizeof *c->names);
    c->cap = c->base = (size_t)ncols * NUM_MAX + 2;
    c->line = tp_malloc(c->cap);
    int ok = c->path && c->names && c->line;
    for (int k = 0; ok && k < ncols; k++) ok = (c->names[k] = str_dup(names[k])) != NULL;
    if (!ok) { free(header); csv_free(c); return NULL; }

    char *h = header;
    if (label_name) h += sprintf(h, "%s", label_name);
    for (int k = 0; k < ncols; k++) h += sprintf(h, (k || label_name) ? ",%s" : "%s", names[k]);
    strcpy(h, "\n");

    if (append && check_existing(path, header)) { free(header); csv_free(c); return NULL; }
    c->f = fopen(path, append ? "ab" : "wb");
    if (!c->f) {
        tp_error_set(TP_ERR_IO, "%s: cannot open for writing: %s", path, strerror(errno));
        free(header);
        csv_free(c);
        return NULL;
    }
    if (!append && (fputs(header, c->f) == EOF || fflush(c->f) != 0)) {
        tp_error_set(TP_ERR_IO, "%s: cannot write header: %s", path, strerror(errno));
        free(header);
        csv_free(c);
        return NULL;
    }
    free(header);
    return c;
}

tp_csv *tp_csv_open(const char *path, int ncols, const char *const *names, int append)
{
    return tp_csv_open_labelled(path, NULL, ncols, names, append);
}

int tp_csv_row_mixed(tp_csv *c, const char *label, const double *vals)
{
    if (!c || (c->ncols > 0 && !vals)) {
        tp_error_set(TP_ERR_INTERNAL, "csv: row without a table or values");
        return TP_ERR_INTERNAL;
    }
    if (c->broken) {
        tp_error_set(TP_ERR_IO, "%s: an earlier write failed; refusing to add rows", c->path);
        return TP_ERR_IO;
    }
    if ((label != NULL) != c->labelled) {
        tp_error_set(TP_ERR_INTERNAL, "%s: row %s a label but the table has %s label column",
                     c->path, label ? "has" : "lacks", c->labelled ? "a" : "no");
        return TP_ERR_INTERNAL;
    }
    if (label && !token_ok(label, 1)) {
        tp_error_set(TP_ERR_INPUT, "%s: label '%s' has a comma, quote or line break", c->path, label);
        return TP_ERR_INPUT;
    }
    for (int k = 0; k < c->ncols; k++)
        if (!isfinite(vals[k])) {
            tp_error_set(TP_ERR_NUMERIC, "%s: refusing to write non-finite value %g in column '%s' "
                         "(row %ld of this run)", c->path, vals[k], c->names[k], c->nrows + 1);
            return TP_ERR_NUMERIC;
        }
    size_t need = c->base + (label ? strlen(label) + 1 : 0);
    if (need > c->cap) {
        char *l = realloc(c->line, need);
        if (!l) {
            tp_error_set(TP_ERR_NOMEM, "out of memory allocating %zu bytes", need);
            return TP_ERR_NOMEM;
        }
        c->line = l;
        c->cap = need;
    }
    char *p = c->line;
    if (label) p += sprintf(p, "%s", label);
    for (int k = 0; k < c->ncols; k++) p += sprintf(p, (k || label) ? ",%.17g" : "%.17g", vals[k]);
    *p++ = '\n';
    size_t n = (size_t)(p - c->line);
    if (fwrite(c->line, 1, n, c->f) != n || fflush(c->f) != 0) {
        c->broken = 1;
        tp_error_set(TP_ERR_IO, "%s: write failed: %s", c->path, strerror(errno));
        return TP_ERR_IO;
    }
    c->nrows++;
    tp_count("csv.row", 1);
    return TP_OK;
}

int tp_csv_row(tp_csv *c, const double *vals) { return tp_csv_row_mixed(c, NULL, vals); }

long tp_csv_nrows(const tp_csv *c) { return c ? c->nrows : 0; }

int tp_csv_close(tp_csv **cp)
{
    if (!cp || !*cp) return TP_OK;
    tp_csv *c = *cp;
    int rc = TP_OK;
    if (fflush(c->f) != 0 || fsync(fileno(c->f)) != 0) rc = TP_ERR_IO;
    if (fclose(c->f) != 0) rc = TP_ERR_IO;
    c->f = NULL;
    if (rc) tp_error_set(TP_ERR_IO, "%s: close failed: %s", c->path, strerror(errno));
    csv_free(c);
    *cp = NULL;
    return rc;
}
