/*
 * diag.c: the diagnostics collection: errors and warnings with file:line:col, the offending
 * source line and a caret, printed the way compilers do, with every byte that could drive a
 * terminal (control characters, invalid UTF-8, bidirectional overrides) written as an escape.
 * Identical diagnostics are kept once (found through a hash set).
 */
#include "pipeline_int.h"

#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

struct gp__source {
    char *file;
    char *text;
    size_t len;
};

struct gp_diags {
    size_t max_errors;
    struct gp_diag *items;
    size_t n, cap;
    size_t errors, warnings, dropped;
    struct gp__source *sources;
    size_t n_sources;
    struct gp__hset seen; /* indices of items, by file, line, col and message */
};

struct gp_diags *gp_diags_create(size_t max_errors)
{
    struct gp_diags *d = calloc(1, sizeof *d);
    if (d) d->max_errors = max_errors ? max_errors : 100;
    return d;
}

void gp_diags_destroy(struct gp_diags *d)
{
    if (!d) return;
    for (size_t i = 0; i < d->n; i++) {
        free((char *)d->items[i].file);
        free((char *)d->items[i].msg);
        free((char *)d->items[i].hint);
        free((char *)d->items[i].source);
    }
    for (size_t i = 0; i < d->n_sources; i++) {
        free(d->sources[i].file);
        free(d->sources[i].text);
    }
    free(d->sources);
    free(d->items);
    gp__hset_free(&d->seen);
    free(d);
}

void gp_diags_set_source(struct gp_diags *d, const char *file, const char *text, size_t len)
{
    if (!d || !file || !text) return;
    struct gp__source *s = realloc(d->sources, (d->n_sources + 1) * sizeof *s);
    if (!s) return;
    d->sources = s;
    char *copy = malloc(len + 1);
    char *name = strdup(file);
    if (!copy || !name) {
        free(copy);
        free(name);
        return;
    }
    memcpy(copy, text, len);
    copy[len] = 0;
    s[d->n_sources++] = (struct gp__source){name, copy, len};
}

static char *source_line(const struct gp_diags *d, const char *file, int line)
{
    if (line <= 0) return NULL;
    for (size_t i = d->n_sources; i-- > 0;) {
        if (strcmp(d->sources[i].file, file)) continue;
        const char *p = d->sources[i].text, *end = p + d->sources[i].len;
        for (int l = 1; l < line && p < end; l++) {
            const char *nl = memchr(p, '\n', (size_t)(end - p));
            if (!nl) return NULL;
            p = nl + 1;
        }
        const char *e = p;
        while (e < end && *e != '\n' && *e != '\r') e++;
        char *s = malloc((size_t)(e - p) + 1);
        if (!s) return NULL;
        memcpy(s, p, (size_t)(e - p));
        s[e - p] = 0;
        return s;
    }
    return NULL;
}

struct diag_probe {
    const struct gp_diags *d;
    const char *file;
    int line, col;
    const char *msg;
};

static int diag_eq(void *ctx, size_t idx)
{
    const struct diag_probe *p = ctx;
    const struct gp_diag *x = &p->d->items[idx];
    return x->line == p->line && x->col == p->col && !strcmp(x->msg, p->msg) &&
           !strcmp(x->file, p->file);
}

void gp_diags_add(struct gp_diags *d, int severity, const char *file, int line, int col,
                  const char *hint, const char *fmt, ...)
{
    if (!d) return;
    char msg[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    file = file ? file : "";
    struct diag_probe probe = {d, file, line, col, msg};
    uint64_t h = gp__hash_bytes(gp__hash_bytes(0, file, strlen(file)), msg, strlen(msg));
    h = gp__hash_bytes(gp__hash_bytes(h, &line, sizeof line), &col, sizeof col);
    if (gp__hset_find(&d->seen, h, diag_eq, &probe) != (size_t)-1) return;
    if (severity == GP_DIAG_ERROR) {
        d->errors++;
        if (d->errors > d->max_errors) {
            d->dropped++;
            return;
        }
    } else if (severity == GP_DIAG_WARNING) {
        d->warnings++;
    }
    if (d->n == d->cap) {
        size_t cap = d->cap ? 2 * d->cap : 16;
        struct gp_diag *it = realloc(d->items, cap * sizeof *it);
        if (!it) return;
        d->items = it;
        d->cap = cap;
    }
    char *fcopy = strdup(file), *mcopy = strdup(msg);
    if (!fcopy || !mcopy || !gp__hset_put(&d->seen, h, d->n)) { /* counted, not kept */
        free(fcopy);
        free(mcopy);
        return;
    }
    struct gp_diag *x = &d->items[d->n++];
    x->severity = severity;
    x->file = fcopy;
    x->line = line;
    x->col = col;
    x->msg = mcopy;
    x->hint = hint ? strdup(hint) : NULL;
    x->source = source_line(d, file, line);
}

size_t gp_diags_count(const struct gp_diags *d)
{
    return d ? d->n : 0;
}

size_t gp_diags_error_count(const struct gp_diags *d)
{
    return d ? d->errors : 0;
}

size_t gp_diags_warning_count(const struct gp_diags *d)
{
    return d ? d->warnings : 0;
}

const struct gp_diag *gp_diags_get(const struct gp_diags *d, size_t i)
{
    return d && i < d->n ? &d->items[i] : NULL;
}

/* Length of the UTF-8 sequence at p (n bytes left) when it is a well-formed character that a
 * terminal shows as text, else 0: control characters (C0, DEL, C1), malformed sequences and the
 * bidirectional controls (U+200E, U+200F, U+202A..U+202E, U+2066..U+2069) are not. */
static size_t printable_len(const unsigned char *p, size_t n)
{
    if (p[0] < 0x80) return p[0] >= 0x20 && p[0] != 0x7f ? 1 : 0;
    size_t len = p[0] >= 0xf0 && p[0] <= 0xf4 ? 4 : p[0] >= 0xe0 ? 3 : p[0] >= 0xc2 ? 2 : 0;
    if (!len || len > n || p[0] > 0xf4) return 0;
    unsigned long c = p[0] & (0x7f >> len);
    for (size_t i = 1; i < len; i++) {
        if ((p[i] & 0xc0) != 0x80) return 0;
        c = c << 6 | (p[i] & 0x3f);
    }
    if ((len == 3 && c < 0x800) || (len == 4 && (c < 0x10000 || c > 0x10ffff))) return 0;
    if ((c >= 0xd800 && c <= 0xdfff) || c < 0xa0) return 0;
    if (c == 0x200e || c == 0x200f || (c >= 0x202a && c <= 0x202e) || (c >= 0x2066 && c <= 0x2069))
        return 0;
    return len;
}

/* Output through a local buffer: stderr is unbuffered, and a source line can be long. */
struct obuf {
    FILE *out;
    size_t n;
    char b[4096];
};

static void ob_put(struct obuf *o, const void *p, size_t n)
{
    if (o->n + n > sizeof o->b) {
        fwrite(o->b, 1, o->n, o->out);
        o->n = 0;
    }
    if (n > sizeof o->b) {
        fwrite(p, 1, n, o->out);
        return;
    }
    memcpy(o->b + o->n, p, n);
    o->n += n;
}

static void ob_flush(struct obuf *o)
{
    fwrite(o->b, 1, o->n, o->out);
    o->n = 0;
}

/* Write s with every byte of a non-printable character as \xNN (tabs kept when keep_tab). */
static void put_escaped(FILE *out, const char *s, int keep_tab)
{
    struct obuf o = {.out = out};
    const unsigned char *p = (const unsigned char *)s;
    size_t n = strlen(s);
    while (n) {
        size_t k = printable_len(p, n);
        if (k) {
            ob_put(&o, p, k);
        } else if (*p == '\t' && keep_tab) {
            ob_put(&o, "\t", 1);
            k = 1;
        } else {
            char e[8];
            snprintf(e, sizeof e, "\\x%02x", *p);
            ob_put(&o, e, 4);
            k = 1;
        }
        p += k;
        n -= k;
    }
    ob_flush(&o);
}

/* The blanks that put the caret under column col (in characters) of the escaped source line. */
static void put_caret_pad(FILE *out, const char *s, int col)
{
    struct obuf o = {.out = out};
    const unsigned char *p = (const unsigned char *)s;
    size_t n = strlen(s);
    for (int c = 1; c < col; c++) {
        size_t k = n ? printable_len(p, n) : 0;
        if (!n || k) {
            ob_put(&o, " ", 1);
        } else if (*p == '\t') {
            ob_put(&o, "\t", 1);
            k = 1;
        } else { /* one character, each of its bytes escaped */
            k = 1;
            while (*p >= 0xc0 && k < n && k < 4 && (p[k] & 0xc0) == 0x80) k++;
            for (size_t i = 0; i < k; i++) ob_put(&o, "    ", 4);
        }
        p += k;
        n -= k;
    }
    ob_flush(&o);
}

void gp_diags_print(const struct gp_diags *d, FILE *out, int color)
{
    if (!d) return;
    static const char *const names[] = {"error", "warning", "note"};
    static const char *const colors[] = {"\033[1;31m", "\033[1;35m", "\033[1;36m"};
    const char *bold = color ? "\033[1m" : "", *reset = color ? "\033[0m" : "";
    for (size_t i = 0; i < d->n; i++) {
        const struct gp_diag *x = &d->items[i];
        int sev = x->severity >= 0 && x->severity <= 2 ? x->severity : 0;
        fputs(bold, out);
        if (x->file[0]) put_escaped(out, x->file, 0);
        if (x->line > 0) fprintf(out, ":%d", x->line);
        if (x->line > 0 && x->col > 0) fprintf(out, ":%d", x->col);
        fprintf(out, "%s%s %s%s:%s %s", x->file[0] ? ":" : "", reset, color ? colors[sev] : "",
                names[sev], reset, bold);
        put_escaped(out, x->msg, 0);
        fprintf(out, "%s\n", reset);
        if (x->source) {
            fputs("    ", out);
            put_escaped(out, x->source, 1);
            fputs("\n    ", out);
            put_caret_pad(out, x->source, x->col);
            fprintf(out, "%s^%s\n", color ? "\033[1;32m" : "", reset);
        }
        if (x->hint) {
            fputs("    hint: ", out);
            put_escaped(out, x->hint, 0);
            fputc('\n', out);
        }
    }
    if (d->dropped)
        fprintf(out, "%zu more error%s not shown\n", d->dropped, d->dropped == 1 ? "" : "s");
}
