/*
 * diag.c: the diagnostics collection: errors and warnings with file:line:col, the offending
 * source line and a caret, printed the way compilers do. Identical diagnostics are kept once.
 */
#include "gp_pipeline.h"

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
    for (size_t i = 0; i < d->n; i++) {
        const struct gp_diag *x = &d->items[i];
        if (x->line == line && x->col == col && !strcmp(x->msg, msg) && !strcmp(x->file, file))
            return;
    }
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
    struct gp_diag *x = &d->items[d->n++];
    x->severity = severity;
    x->file = strdup(file);
    x->line = line;
    x->col = col;
    x->msg = strdup(msg);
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
        if (x->file[0]) fputs(x->file, out);
        if (x->line > 0) fprintf(out, ":%d", x->line);
        if (x->line > 0 && x->col > 0) fprintf(out, ":%d", x->col);
        fprintf(out, "%s%s %s%s:%s %s%s%s\n", x->file[0] ? ":" : "", reset,
                color ? colors[sev] : "", names[sev], reset, bold, x->msg, reset);
        if (x->source) {
            fprintf(out, "    %s\n    ", x->source);
            size_t n = strlen(x->source);
            for (int c = 1; c < x->col; c++)
                fputc((size_t)(c - 1) < n && x->source[c - 1] == '\t' ? '\t' : ' ', out);
            fprintf(out, "%s^%s\n", color ? "\033[1;32m" : "", reset);
        }
        if (x->hint) fprintf(out, "    hint: %s\n", x->hint);
    }
    if (d->dropped)
        fprintf(out, "%zu more error%s not shown\n", d->dropped, d->dropped == 1 ? "" : "s");
}
