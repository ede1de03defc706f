/* case.c - scenes: case files (INI), --set overrides, validation, the key
 * reference and the JSON record of a case. Every key comes from the options
 * table (options.c); this file only interprets it.
 *
 * Values. double: strtod over the whole string, finite; long/int: strtol base
 * 10 over the whole string ("3.5", "1e3", "010x" are not integers); bool:
 * true/false, yes/no, on/off, 1/0 (any case); enum: the exact names; string:
 * the text, optionally inside one pair of double quotes. The range of a
 * numeric key is checked as soon as the value is read.
 *
 * Cross-field checks (tp_case_validate), after every override:
 *   p_hat = p R0 / (E t) = p_atm * 0.101325 [MPa/atm] * R0_um / (E_MPa * t_nm * 1e-3)
 *     must be <= 0.2: strains reach ~0.17 at p_hat = 0.164 and beyond that
 *     the spring lattice is far from linear elasticity;
 *   alpha = (t/R0) / sqrt(12 (1 - nu^2)), nu = 1/3, within 1e-5 .. 0.2;
 *   with mesh.nvert > 0 the implied edge must be shorter than R0. A closed
 *     genus-0 triangulation has F = 2V - 4 triangles (Euler), so V vertices
 *     of near-equilateral triangles cover A ~ 2 V (sqrt(3)/4) e^2, giving
 *     e ~ sqrt(2 A / (sqrt(3) V)) with A = 2 pi R0 L0 + 2 pi R0^2;
 *   ds_min <= ds0 <= ds_max;
 *   analysis.p_hat_basis = E_eff needs a pressure ramp to fit E_eff from
 *     (pressure.on with a nonzero target pressure).
 *
 * Line numbers. Debian's inih is built without INI_HANDLER_LINENO, so the
 * file is fed to ini_parse_stream through a reader that counts lines (one
 * fgets per call, exactly as inih counts them). The reader also strips
 * leading blanks: otherwise inih reads an indented "key = value" after
 * another key as a continuation of that key's value. It checks [section]
 * headers too, since inih reports no event for a section without keys.
 *
 * Failure modes: every input error is TP_ERR_INPUT with one message naming
 * the file and line (or "--set ..."), the key and what is allowed; the first
 * error in file order wins and parsing stops there. A file that cannot be
 * opened or read is TP_ERR_IO. On any error the case is left unchanged.
 */
#include "io/case.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include <cjson/cJSON.h>
#include <ini.h>

#define MSG_LEN 2048

/* ---- table look-ups ---------------------------------------------------- */

static const char *const sections[] = {"geometry", "mesh", "material", "pressure", "hands",
                                       "cm", "protocol", "solver", "analysis", "output"};
#define NSECTIONS ((int)(sizeof sections / sizeof sections[0]))

static int section_known(const char *s)
{
    for (int i = 0; i < NSECTIONS; i++)
        if (!strcmp(s, sections[i])) return 1;
    return 0;
}

static int opt_find(const char *section, const char *name)
{
    int n;
    const tp_option *t = tp_options(&n);
    for (int i = 0; i < n; i++)
        if (!strcmp(t[i].section, section) && !strcmp(t[i].name, name)) return i;
    return -1;
}

/* Copies s[0..len) without surrounding blanks into out (size n). */
static void trim_copy(char *out, size_t n, const char *s, size_t len)
{
    while (len && (*s == ' ' || *s == '\t')) s++, len--;
    while (len && strchr(" \t\r\n", s[len - 1])) len--;
    if (len >= n) len = n - 1;
    memcpy(out, s, len);
    out[len] = 0;
}

/* Appends to buf (size n) like snprintf, never overflowing. */
static void cat(char *buf, size_t n, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static void cat(char *buf, size_t n, const char *fmt, ...)
{
    size_t k = strlen(buf);
    if (k + 1 >= n) return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf + k, n - k, fmt, ap);
    va_end(ap);
}

static void list_sections(char *buf, size_t n)
{
    for (int i = 0; i < NSECTIONS; i++) cat(buf, n, "%s%s", i ? ", " : "", sections[i]);
}

static void list_keys_of(const char *section, char *buf, size_t n)
{
    int nt, first = 1;
    const tp_option *t = tp_options(&nt);
    for (int i = 0; i < nt; i++)
        if (!strcmp(t[i].section, section)) {
            cat(buf, n, "%s%s", first ? "" : ", ", t[i].name);
            first = 0;
        }
}

/* ---- allowed values, as text ------------------------------------------- */

/* %g without the padded exponent: 1e-05 -> 1e-5, 1e+06 -> 1e6. */
static void fmt_num(char *out, size_t n, double v)
{
    char tmp[64];
    snprintf(tmp, sizeof tmp, "%.10g", v);
    char *e = strchr(tmp, 'e');
    if (e) {
        char *d = e + 1, *s = e + 1;
        if (*s == '+') s++;
        else if (*s == '-') *d++ = *s++;
        while (*s == '0' && s[1]) s++;
        memmove(d, s, strlen(s) + 1);
    }
    snprintf(out, n, "%s", tmp);
}

static int unit_is_physical(const char *u)
{
    static const char *const phys[] = {"um", "nm", "MPa", "atm", "deg"};
    for (size_t i = 0; i < sizeof phys / sizeof phys[0]; i++)
        if (!strcmp(u, phys[i])) return 1;
    return 0;
}

/* "0 < edge < 1 (in units of R0)", "nvert = 0 or nvert >= 200", "one of a, b". */
static void allowed_text(const tp_option *o, int with_unit, char *buf, size_t n)
{
    char lo[64], hi[64];
    buf[0] = 0;
    switch (o->type) {
    case TP_OPT_BOOL: cat(buf, n, "true/false, yes/no, on/off, 1/0"); return;
    case TP_OPT_STRING: cat(buf, n, "text of at most %zu characters", o->size - 1); return;
    case TP_OPT_ENUM:
        cat(buf, n, "one of ");
        for (const tp_opt_choice *ch = o->choices; ch->name; ch++)
            cat(buf, n, "%s%s", ch == o->choices ? "" : ", ", ch->name);
        return;
    default: break;
    }
    fmt_num(lo, sizeof lo, o->min);
    fmt_num(hi, sizeof hi, o->max);
    const char *lop = o->min_kind == TP_BOUND_EXCL ? "<" : "<=";
    const char *hop = o->max_kind == TP_BOUND_EXCL ? "<" : "<=";
    if (o->zero_ok) cat(buf, n, "%s = 0 or ", o->name);
    if (o->min_kind && o->max_kind) cat(buf, n, "%s %s %s %s %s", lo, lop, o->name, hop, hi);
    else if (o->min_kind) cat(buf, n, "%s %s %s", o->name, o->min_kind == TP_BOUND_EXCL ? ">" : ">=", lo);
    else if (o->max_kind) cat(buf, n, "%s %s %s", o->name, hop, hi);
    else cat(buf, n, o->type == TP_OPT_DOUBLE ? "any finite number" : "any integer");
    if (with_unit && strcmp(o->unit, "1") && strcmp(o->unit, "-"))
        cat(buf, n, unit_is_physical(o->unit) ? " (in %s)" : " (in units of %s)", o->unit);
}

static int in_range(const tp_option *o, double v)
{
    if (o->zero_ok && v == 0) return 1;
    if (o->min_kind == TP_BOUND_INCL && !(v >= o->min)) return 0;
    if (o->min_kind == TP_BOUND_EXCL && !(v > o->min)) return 0;
    if (o->max_kind == TP_BOUND_INCL && !(v <= o->max)) return 0;
    if (o->max_kind == TP_BOUND_EXCL && !(v < o->max)) return 0;
    return 1;
}

/* ---- one value --------------------------------------------------------- */

static void *field(tp_case *c, const tp_option *o) { return (char *)c + o->offset; }
static const void *cfield(const tp_case *c, const tp_option *o)
{
    return (const char *)c + o->offset;
}

static int parse_bool(const char *s, int *v)
{
    static const char *const yes[] = {"true", "yes", "on", "1"}, *const no[] = {"false", "no", "off", "0"};
    for (int i = 0; i < 4; i++) {
        if (!strcasecmp(s, yes[i])) return *v = 1, 1;
        if (!strcasecmp(s, no[i])) return *v = 0, 1;
    }
    return 0;
}

/* Converts text into the key's field. On failure writes why (e.g. "is not a
 * number: allowed ...") and leaves the field untouched. */
static int opt_parse(const tp_option *o, const char *text, tp_case *c, char *why, size_t n)
{
    char allowed[512];
    allowed_text(o, 1, allowed, sizeof allowed);
    char *end;
    switch (o->type) {
    case TP_OPT_DOUBLE: {
        errno = 0;
        double v = strtod(text, &end);
        if (end == text || *end || !isfinite(v) || (errno == ERANGE && fabs(v) > 1)) {
            snprintf(why, n, "is not a number: allowed %s", allowed);
            return TP_ERR_INPUT;
        }
        if (!in_range(o, v)) {
            snprintf(why, n, "is out of range: allowed %s", allowed);
            return TP_ERR_INPUT;
        }
        *(double *)field(c, o) = v;
        return TP_OK;
    }
    case TP_OPT_LONG:
    case TP_OPT_INT: {
        errno = 0;
        long v = strtol(text, &end, 10);
        if (end == text || *end) {
            snprintf(why, n, "is not an integer: allowed %s", allowed);
            return TP_ERR_INPUT;
        }
        if (errno == ERANGE || !in_range(o, (double)v)
            || (o->type == TP_OPT_INT && (v < INT_MIN || v > INT_MAX))) {
            snprintf(why, n, "is out of range: allowed %s", allowed);
            return TP_ERR_INPUT;
        }
        if (o->type == TP_OPT_INT) *(int *)field(c, o) = (int)v;
        else *(long *)field(c, o) = v;
        return TP_OK;
    }
    case TP_OPT_BOOL: {
        int v;
        if (!parse_bool(text, &v)) {
            snprintf(why, n, "is not a boolean: allowed %s", allowed);
            return TP_ERR_INPUT;
        }
        *(int *)field(c, o) = v;
        return TP_OK;
    }
    case TP_OPT_ENUM:
        for (const tp_opt_choice *ch = o->choices; ch->name; ch++)
            if (!strcmp(text, ch->name)) {
                *(int *)field(c, o) = ch->value;
                return TP_OK;
            }
        snprintf(why, n, "is not a valid choice: allowed %s", allowed);
        return TP_ERR_INPUT;
    case TP_OPT_STRING: {
        size_t len = strlen(text);
        if (len >= 2 && text[0] == '"' && text[len - 1] == '"') text++, len -= 2;
        if (len >= o->size) {
            snprintf(why, n, "is too long: allowed %s", allowed);
            return TP_ERR_INPUT;
        }
        memcpy(field(c, o), text, len);
        ((char *)field(c, o))[len] = 0;
        return TP_OK;
    }
    }
    snprintf(why, n, "has a type this build does not know");
    return TP_ERR_INTERNAL;
}

/* The key's current value as text (JSON and validation messages). */
static void value_text(const tp_option *o, const tp_case *c, char *buf, size_t n)
{
    switch (o->type) {
    case TP_OPT_DOUBLE: fmt_num(buf, n, *(const double *)cfield(c, o)); return;
    case TP_OPT_LONG: snprintf(buf, n, "%ld", *(const long *)cfield(c, o)); return;
    case TP_OPT_INT: snprintf(buf, n, "%d", *(const int *)cfield(c, o)); return;
    case TP_OPT_BOOL: snprintf(buf, n, "%s", *(const int *)cfield(c, o) ? "true" : "false"); return;
    case TP_OPT_STRING: snprintf(buf, n, "%s", (const char *)cfield(c, o)); return;
    case TP_OPT_ENUM: {
        int v = *(const int *)cfield(c, o);
        for (const tp_opt_choice *ch = o->choices; ch->name; ch++)
            if (ch->value == v) {
                snprintf(buf, n, "%s", ch->name);
                return;
            }
        snprintf(buf, n, "%d", v);
        return;
    }
    }
    buf[0] = 0;
}

/* ---- defaults and --set ------------------------------------------------ */

void tp_case_defaults(tp_case *c)
{
    int n;
    const tp_option *t = tp_options(&n);
    char why[MSG_LEN];
    memset(c, 0, sizeof *c);
    snprintf(c->name, sizeof c->name, "case");
    /* Cannot fail for a correct table; test_case.c parses every default. */
    for (int i = 0; i < n; i++) (void)opt_parse(&t[i], t[i].def, c, why, sizeof why);
}

int tp_case_set(tp_case *c, const char *assignment)
{
    const char *eq = strchr(assignment, '=');
    char key[256], value[1100], why[MSG_LEN], list[MSG_LEN] = "";
    if (!eq) {
        tp_error_set(TP_ERR_INPUT, "--set %s: expected section.key=value", assignment);
        return TP_ERR_INPUT;
    }
    if ((size_t)(eq - assignment) >= sizeof key || strlen(eq + 1) >= sizeof value) {
        tp_error_set(TP_ERR_INPUT, "--set %.200s...: key or value too long", assignment);
        return TP_ERR_INPUT;
    }
    trim_copy(key, sizeof key, assignment, (size_t)(eq - assignment));
    trim_copy(value, sizeof value, eq + 1, strlen(eq + 1));
    int nt, idx = -1;
    const tp_option *t = tp_options(&nt);
    char *dot = strchr(key, '.');
    if (dot) {
        *dot = 0;
        idx = opt_find(key, dot + 1);
        if (idx < 0 && !section_known(key)) {
            list_sections(list, sizeof list);
            tp_error_set(TP_ERR_INPUT, "--set %s: unknown section '%s'; sections: %s", assignment,
                         key, list);
            return TP_ERR_INPUT;
        }
        if (idx < 0) {
            list_keys_of(key, list, sizeof list);
            tp_error_set(TP_ERR_INPUT, "--set %s: unknown key '%s.%s'; keys of [%s]: %s",
                         assignment, key, dot + 1, key, list);
            return TP_ERR_INPUT;
        }
    } else {
        int hits = 0;
        for (int i = 0; i < nt; i++)
            if (!strcmp(t[i].name, key)) {
                cat(list, sizeof list, "%s%s.%s", hits ? ", " : "", t[i].section, t[i].name);
                idx = i;
                hits++;
            }
        if (hits == 0) {
            tp_error_set(TP_ERR_INPUT,
                         "--set %s: unknown key '%s'; write section.key (tubepath help keys)",
                         assignment, key);
            return TP_ERR_INPUT;
        }
        if (hits > 1) {
            tp_error_set(TP_ERR_INPUT, "--set %s: key '%s' is ambiguous; candidates: %s",
                         assignment, key, list);
            return TP_ERR_INPUT;
        }
    }
    const tp_option *o = &t[idx];
    int rc = opt_parse(o, value, c, why, sizeof why);
    if (rc)
        tp_error_set(rc, "--set %s: key '%s.%s' = '%s' %s", assignment, o->section, o->name,
                     value, why);
    return rc;
}

static int field_differs(const tp_option *o, const tp_case *a, const tp_case *b)
{
    if (o->type == TP_OPT_STRING) return strcmp(cfield(a, o), cfield(b, o)) != 0;
    return memcmp(cfield(a, o), cfield(b, o), o->size) != 0;
}

int tp_case_set_resumed(tp_case *c, const char *assignment)
{
    tp_case t = *c;
    int rc = tp_case_set(&t, assignment), n;
    if (rc) return rc;
    const tp_option *o = tp_options(&n);
    for (int i = 0; i < n; i++) {
        if (o[i].resumable || !field_differs(&o[i], &t, c)) continue;
        char list[MSG_LEN] = "";
        for (int j = 0, k = 0; j < n; j++)
            if (o[j].resumable)
                cat(list, sizeof list, "%s%s.%s", k++ ? ", " : "", o[j].section, o[j].name);
        tp_error_set(TP_ERR_INPUT,
                     "--set %s: a resume cannot change %s.%s (the saved state depends on it; "
                     "start a new run for that); a resume can change: %s",
                     assignment, o[i].section, o[i].name, list);
        return TP_ERR_INPUT;
    }
    *c = t;
    return 0;
}

/* ---- case files -------------------------------------------------------- */

typedef struct parse_ctx {
    tp_case c;         /* scratch copy, committed only when the whole file is good */
    const char *path;
    FILE *f;
    int line;          /* the line inih is processing (it reads one per call) */
    int err_line;      /* first error of ours (0: none); inih's own come back as rc */
    int err_code;
    int *set_line;     /* per option: line where this file set it, for duplicates */
    char err[MSG_LEN];
} parse_ctx;

static void parse_fail(parse_ctx *p, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void parse_fail(parse_ctx *p, int code, const char *fmt, ...)
{
    va_list ap;
    snprintf(p->err, sizeof p->err, "%s:%d: ", p->path, p->line);
    size_t k = strlen(p->err);
    va_start(ap, fmt);
    vsnprintf(p->err + k, sizeof p->err - k, fmt, ap);
    va_end(ap);
    p->err_line = p->line;
    p->err_code = code;
}

static void check_section_header(parse_ctx *p, const char *s)
{
    const char *end = strchr(s, ']');
    char name[128], list[MSG_LEN] = "";
    if (!end || memchr(s, ';', (size_t)(end - s))) return; /* inih's syntax error */
    trim_copy(name, sizeof name, s + 1, (size_t)(end - s - 1));
    if (section_known(name)) return;
    list_sections(list, sizeof list);
    parse_fail(p, TP_ERR_INPUT, "unknown section [%s]; sections: %s", name, list);
}

static char *read_line(char *str, int num, void *stream)
{
    parse_ctx *p = stream;
    if (p->err_line || !fgets(str, num, p->f)) return NULL; /* first error stops parsing */
    p->line++;
    size_t len = strlen(str);
    if (len + 1 == (size_t)num && str[len - 1] != '\n') {
        int ch = getc(p->f);
        if (ch != EOF) {
            parse_fail(p, TP_ERR_INPUT, "line longer than %d characters", num - 2);
            return NULL;
        }
    }
    size_t k = strspn(str, " \t");
    memmove(str, str + k, len - k + 1);
    if (str[0] == '[') check_section_header(p, str);
    return p->err_line ? NULL : str;
}

static int on_key(void *user, const char *section, const char *name, const char *value)
{
    parse_ctx *p = user;
    char sec[128], list[MSG_LEN] = "", why[MSG_LEN];
    if (p->err_line) return 1;
    trim_copy(sec, sizeof sec, section, strlen(section));
    if (!sec[0]) {
        int nt;
        const tp_option *t = tp_options(&nt);
        for (int i = 0; i < nt; i++)
            if (!strcmp(t[i].name, name)) cat(list, sizeof list, " [%s]", t[i].section);
        parse_fail(p, TP_ERR_INPUT, "key '%s' outside any section; it belongs under%s",
                   name, list[0] ? list : " a [section] (none has this key)");
        return 1;
    }
    if (!section_known(sec)) { /* unreachable through read_line; kept for safety */
        list_sections(list, sizeof list);
        parse_fail(p, TP_ERR_INPUT, "unknown section [%s]; sections: %s", sec, list);
        return 1;
    }
    int i = opt_find(sec, name);
    if (i < 0) {
        list_keys_of(sec, list, sizeof list);
        parse_fail(p, TP_ERR_INPUT, "unknown key '%s.%s' in section [%s]; keys of [%s]: %s",
                   sec, name, sec, sec, list);
        return 1;
    }
    if (p->set_line[i]) {
        parse_fail(p, TP_ERR_INPUT, "key '%s.%s' given twice (lines %d and %d)", sec, name,
                   p->set_line[i], p->line);
        return 1;
    }
    p->set_line[i] = p->line;
    const tp_option *o = &tp_options(NULL)[i];
    int rc = opt_parse(o, value, &p->c, why, sizeof why);
    if (rc) parse_fail(p, rc, "key '%s.%s' = '%s' %s", sec, name, value, why);
    return 1;
}

int tp_case_read(tp_case *c, const char *path)
{
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    size_t stem = strlen(base);
    if (stem > 4 && !strcmp(base + stem - 4, ".ini")) stem -= 4;
    if (strlen(path) >= sizeof c->source || stem >= sizeof c->name) {
        tp_error_set(TP_ERR_INPUT, "%s: case file path too long (at most %zu characters, "
                     "file name %zu)", path, sizeof c->source - 1, sizeof c->name - 1);
        return TP_ERR_INPUT;
    }
    int nt;
    tp_options(&nt);
    parse_ctx *p = tp_calloc(1, sizeof *p);
    int *set_line = tp_calloc((size_t)nt, sizeof *set_line);
    if (!p || !set_line) {
        free(p);
        free(set_line);
        return TP_ERR_NOMEM;
    }
    int rc = TP_OK;
    p->c = *c;
    p->path = path;
    p->set_line = set_line;
    p->f = fopen(path, "r");
    if (!p->f) {
        tp_error_set(TP_ERR_IO, "%s: cannot open case file: %s", path, strerror(errno));
        rc = TP_ERR_IO;
        goto done;
    }
    int bad = ini_parse_stream(read_line, p, on_key, p);
    if (ferror(p->f)) {
        tp_error_set(TP_ERR_IO, "%s:%d: read error", path, p->line + 1);
        rc = TP_ERR_IO;
    } else if (bad > 0 && (!p->err_line || bad < p->err_line)) {
        tp_error_set(TP_ERR_INPUT, "%s:%d: syntax error (expected 'key = value' or '[section]')",
                     path, bad);
        rc = TP_ERR_INPUT;
    } else if (p->err_line) {
        tp_error_set(p->err_code, "%s", p->err);
        rc = p->err_code;
    } else if (bad < 0) {
        tp_error_set(TP_ERR_NOMEM, "%s: the INI parser ran out of memory", path);
        rc = TP_ERR_NOMEM;
    } else {
        *c = p->c;
        memcpy(c->name, base, stem);
        c->name[stem] = 0;
        snprintf(c->source, sizeof c->source, "%s", path);
    }
    fclose(p->f);
done:
    free(set_line);
    free(p);
    return rc;
}

/* ---- cross-field checks ------------------------------------------------ */

int tp_case_validate(const tp_case *c)
{
    char where[1200], val[1100], allowed[512];
    if (c->source[0]) snprintf(where, sizeof where, "%s", c->source);
    else snprintf(where, sizeof where, "case '%s'", c->name);

    /* Each key on its own, for values that did not come through the parser. */
    int nt;
    const tp_option *t = tp_options(&nt);
    for (int i = 0; i < nt; i++) {
        const tp_option *o = &t[i];
        int ok = 1;
        switch (o->type) {
        case TP_OPT_DOUBLE: {
            double v = *(const double *)cfield(c, o);
            ok = isfinite(v) && in_range(o, v);
            break;
        }
        case TP_OPT_LONG: ok = in_range(o, (double)*(const long *)cfield(c, o)); break;
        case TP_OPT_INT: ok = in_range(o, *(const int *)cfield(c, o)); break;
        case TP_OPT_BOOL: ok = *(const int *)cfield(c, o) == 0 || *(const int *)cfield(c, o) == 1; break;
        case TP_OPT_STRING: ok = memchr(cfield(c, o), 0, o->size) != NULL; break;
        case TP_OPT_ENUM: {
            ok = 0;
            for (const tp_opt_choice *ch = o->choices; ch->name; ch++)
                ok |= ch->value == *(const int *)cfield(c, o);
            break;
        }
        }
        if (!ok) {
            if (o->type == TP_OPT_STRING) snprintf(val, sizeof val, "(unterminated)");
            else value_text(o, c, val, sizeof val);
            allowed_text(o, 1, allowed, sizeof allowed);
            tp_error_set(TP_ERR_INPUT, "%s: key '%s.%s' = '%s' is out of range: allowed %s",
                         where, o->section, o->name, val, allowed);
            return TP_ERR_INPUT;
        }
    }

    if (c->nvert > 0) {
        const double pi = 3.14159265358979323846, s3 = sqrt(3.0);
        double area = 2 * pi * c->L_over_R0 + 2 * pi;
        double e = sqrt(2 * area / (s3 * (double)c->nvert));
        if (!(e < 1)) {
            /* The bound printed with %.15g, not cast to long: L_over_R0 has no
             * upper limit, and converting a double beyond LONG_MAX is undefined. */
            tp_error_set(TP_ERR_INPUT, "%s: mesh.nvert = %ld with geometry.L_over_R0 = %g implies "
                         "an edge of about %.3g R0: allowed edge < 1 R0, i.e. mesh.nvert >= %.15g",
                         where, c->nvert, c->L_over_R0, e, floor(2 * area / s3) + 1);
            return TP_ERR_INPUT;
        }
    }
    if (!(c->ds_min <= c->ds0 && c->ds0 <= c->ds_max)) {
        tp_error_set(TP_ERR_INPUT, "%s: protocol.ds_min = %g, protocol.ds0 = %g, protocol.ds_max "
                     "= %g: allowed protocol.ds_min <= protocol.ds0 <= protocol.ds_max",
                     where, c->ds_min, c->ds0, c->ds_max);
        return TP_ERR_INPUT;
    }
    if (c->alpha == 0) {
        double alpha = c->t_nm * 1e-3 / c->R0_um / sqrt(12 * (1 - 1.0 / 9));
        if (!(alpha >= 1e-5 && alpha <= 0.2)) {
            tp_error_set(TP_ERR_INPUT, "%s: material.t_nm = %g and geometry.R0_um = %g give "
                         "alpha = (t/R0)/sqrt(12 (1 - nu^2)) = %.4g: allowed 1e-5 <= alpha <= 0.2 "
                         "(a thin shell); change material.t_nm or geometry.R0_um, or set "
                         "material.alpha", where, c->t_nm, c->R0_um, alpha);
            return TP_ERR_INPUT;
        }
    }
    if (c->pressure_on && c->p_hat == 0) {
        double p_hat = c->p_atm * 0.101325 * c->R0_um / (c->E_MPa * c->t_nm * 1e-3);
        if (!(p_hat <= 0.2)) {
            tp_error_set(TP_ERR_INPUT, "%s: pressure.p_atm = %g with material.E_MPa = %g, "
                         "material.t_nm = %g and geometry.R0_um = %g gives p_hat = p R0 / (E t) = "
                         "%.4g, beyond the spring lattice's validity: allowed p_hat <= 0.2 "
                         "(strains reach about 0.17 at p_hat = 0.164); lower pressure.p_atm or "
                         "set pressure.p_hat", where, c->p_atm, c->E_MPa, c->t_nm, c->R0_um, p_hat);
            return TP_ERR_INPUT;
        }
    }
    /* E_eff comes from the run's own pressure ramp: without a pressure
     * there is no ramp to fit, and no silent fallback to E. */
    if (c->p_hat_basis == TP_PBASIS_E_EFF && (!c->pressure_on || (c->p_hat == 0 && c->p_atm == 0))) {
        tp_error_set(TP_ERR_INPUT, "%s: analysis.p_hat_basis = E_eff needs E_eff from this run's pressure "
                     "ramp, but %s: set pressure.on = true with a pressure (pressure.p_hat or "
                     "pressure.p_atm > 0), or analysis.p_hat_basis = E", where,
                     c->pressure_on ? "the target pressure is 0" : "pressure.on = false");
        return TP_ERR_INPUT;
    }
    return TP_OK;
}

/* ---- the key reference and JSON ---------------------------------------- */

static const char *type_name(tp_opt_type t)
{
    static const char *const names[] = {"double", "long", "int", "bool", "enum", "string"};
    return (unsigned)t < sizeof names / sizeof names[0] ? names[t] : "?";
}

/* Markdown table cell: '|' would end the cell, '<' could open an HTML tag. */
static void md_cell(FILE *f, const char *s, int code)
{
    fputs(code ? " `" : " ", f);
    for (; *s; s++) {
        if (*s == '|') fputs("\\|", f);
        else if (*s == '<' && !code) fputs("&lt;", f);
        else fputc(*s, f);
    }
    fputs(code ? "` |" : " |", f);
}

void tp_case_print_keys(FILE *f, int markdown)
{
    int n;
    const tp_option *t = tp_options(&n);
    char allowed[512], key[128];
    if (markdown) fputs("| key | type | default | unit | allowed | resume | meaning |\n"
                        "|---|---|---|---|---|---|---|\n", f);
    else fprintf(f, "%-24s %-7s %-16s %-8s %s\n", "key", "type", "default", "unit", "allowed");
    for (int i = 0; i < n; i++) {
        const tp_option *o = &t[i];
        snprintf(key, sizeof key, "%s.%s", o->section, o->name);
        allowed_text(o, 0, allowed, sizeof allowed);
        if (markdown) {
            if (i == 0 || strcmp(o->section, t[i - 1].section))
                fprintf(f, "| **[%s]** | | | | | | |\n", o->section);
            fputc('|', f);
            md_cell(f, key, 1);
            md_cell(f, type_name(o->type), 0);
            md_cell(f, o->def[0] ? o->def : "\"\"", 1);
            md_cell(f, o->unit, 0);
            md_cell(f, allowed, 1);
            md_cell(f, o->resumable ? "yes" : "", 0);
            md_cell(f, o->help, 0);
            fputc('\n', f);
        } else {
            if (i == 0 || strcmp(o->section, t[i - 1].section)) fprintf(f, "\n[%s]\n", o->section);
            fprintf(f, "%-24s %-7s %-16s %-8s %s\n    %s%s\n", key, type_name(o->type),
                    o->def[0] ? o->def : "\"\"", o->unit, allowed, o->help,
                    o->resumable ? " [--resume --set may change it]" : "");
        }
    }
}

void tp_case_to_json(const tp_case *c, void *cjson_object)
{
    cJSON *obj = cjson_object;
    int n;
    const tp_option *t = tp_options(&n);
    char key[128], text[1100];
    if (!obj) return;
    for (int i = 0; i < n; i++) {
        const tp_option *o = &t[i];
        snprintf(key, sizeof key, "%s.%s", o->section, o->name);
        switch (o->type) {
        case TP_OPT_DOUBLE: cJSON_AddNumberToObject(obj, key, *(const double *)cfield(c, o)); break;
        case TP_OPT_LONG: cJSON_AddNumberToObject(obj, key, (double)*(const long *)cfield(c, o)); break;
        case TP_OPT_INT: cJSON_AddNumberToObject(obj, key, *(const int *)cfield(c, o)); break;
        case TP_OPT_BOOL: cJSON_AddBoolToObject(obj, key, *(const int *)cfield(c, o)); break;
        case TP_OPT_ENUM:
        case TP_OPT_STRING:
            value_text(o, c, text, sizeof text);
            cJSON_AddStringToObject(obj, key, text);
            break;
        }
    }
}
