/* cli_common.c: shared helpers of the subcommands (messages, registry, plan, store, task ids). */
#define _GNU_SOURCE /* asprintf */
#include "cli.h"

#include <ctype.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

int gp_cli_fail(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "granpipe: error: ");
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    return 2;
}

void gp_cli_usage(FILE *out, const char *cmd, const char *options_text)
{
    for (const struct gp_cli_command *c = gp_cli_commands; c->name; c++)
        if (!strcmp(c->name, cmd)) {
            fprintf(out, "usage: granpipe %s %s\n\n%s.\n", c->name, c->usage, c->summary);
            break;
        }
    if (options_text && *options_text) fprintf(out, "\n%s", options_text);
    fprintf(out, "  --store DIR     the store (default $GRANPIPE_STORE or .granpipe)\n"
                 "  -h, --help      this help\n");
}

int gp_cli_tty(void)
{
    const char *no = getenv("GRANPIPE_NO_TTY");
    return isatty(STDERR_FILENO) && !(no && *no);
}

struct gp_plugins *gp_cli_registry(void)
{
    struct gp_plugins_options opt = {.lazy = 1}; /* load only the stages a command uses */
    struct gp_plugins *reg = gp_plugins_open(&opt);
    if (!reg) {
        gp_cli_fail("out of memory opening the stage registry");
        return NULL;
    }
    const char *verbose = getenv("GRANPIPE_VERBOSE");
    if (verbose && *verbose) gp_plugins_print_warnings(reg, stderr);
    return reg;
}

struct gp_plan *gp_cli_plan(const char *path, const struct gp_plugins *reg, const char *const *sets)
{
    struct gp_diags *d = gp_diags_create(0);
    if (!d) {
        gp_cli_fail("out of memory");
        return NULL;
    }
    struct gp_plan_options opt = {.sets = sets};
    struct gp_plan *plan = gp_plan_load(path, reg, &opt, d);
    if (gp_diags_count(d)) gp_diags_print(d, stderr, gp_cli_tty());
    if (!plan) {
        size_t n = gp_diags_error_count(d);
        fprintf(stderr, "granpipe: %s: %zu error%s; nothing was run\n", path, n, n == 1 ? "" : "s");
        if (gp_plugins_warning_count(reg) && !getenv("GRANPIPE_VERBOSE"))
            gp_plugins_print_warnings(reg, stderr);
    }
    gp_diags_destroy(d);
    return plan;
}

struct gp_store *gp_cli_store(const char *dir, unsigned mode)
{
    struct gp_store *s = NULL;
    struct gp_store_err err = {{0}};
    if (mode & GP_STORE_WAIT) {
        /* say whom we wait for, instead of blocking in silence behind an hours-long run */
        if (gp_store_open(dir, mode & ~GP_STORE_WAIT, &s, &err) == GP_OK) return s;
        if (!strstr(err.msg, GP_STORE_BUSY_TEXT))
            return fprintf(stderr, "granpipe: error: %s\n", err.msg), NULL;
        fprintf(stderr, "granpipe: %s\ngranpipe: waiting for it (Ctrl-C to stop) ...\n", err.msg);
        err = (struct gp_store_err){{0}};
    }
    if (gp_store_open(dir, mode, &s, &err) != GP_OK) {
        fprintf(stderr, "granpipe: error: %s\n", err.msg);
        return NULL;
    }
    return s;
}

int gp_cli_object_ok(struct gp_store *s, const char *rel)
{
    struct gp_store_err err = {{0}};
    int fd = gp_store_open_file(s, rel, O_RDONLY, 0, &err);
    if (fd < 0) return gp_cli_fail("%s", err.msg), -1;
    close(fd);
    return 0;
}

char *gp_cli_sql_quote(const char *text)
{
    size_t n = 3;
    for (const char *p = text; *p; p++) n += 1 + (*p == '\'');
    char *out = malloc(n), *q = out;
    if (!out) return NULL;
    *q++ = '\'';
    for (const char *p = text; *p; p++) {
        if (*p == '\'') *q++ = '\'';
        *q++ = *p;
    }
    *q++ = '\'';
    *q = '\0';
    return out;
}

/* The candidates of a task argument: key, label, stage, status, time of the last event. */
struct cand {
    char key[65];
    char *label, *stage, *status, *when;
};

struct cands {
    struct cand *v;
    size_t n, cap;
};

static char *dup_or(const char *x, const char *dflt)
{
    return strdup(x ? x : dflt);
}

static int cand_row(void *ctx, const struct gp_store_row *row)
{
    struct cands *c = ctx;
    if (row->n < 5 || !row->text[0]) return 0;
    if (c->n == c->cap) {
        size_t cap = c->cap ? 2 * c->cap : 8;
        struct cand *v = realloc(c->v, cap * sizeof *v);
        if (!v) return 1;
        c->v = v;
        c->cap = cap;
    }
    struct cand *x = &c->v[c->n++];
    snprintf(x->key, sizeof x->key, "%s", row->text[0]);
    x->label = dup_or(row->text[1], "");
    x->stage = dup_or(row->text[2], "");
    x->status = dup_or(row->text[3], "");
    x->when = dup_or(row->text[4], "");
    return 0;
}

static void cands_free(struct cands *c)
{
    for (size_t i = 0; i < c->n; i++) {
        free(c->v[i].label);
        free(c->v[i].stage);
        free(c->v[i].status);
        free(c->v[i].when);
    }
    free(c->v);
    *c = (struct cands){0};
}

/* Run a query whose rows are CAND_COLUMNS into c. */
static int find_cands(struct gp_store *s, const char *select, struct cands *c)
{
    struct gp_store_err err = {{0}};
    if (gp_store_query_rows(s, select, NULL, cand_row, c, &err) != GP_OK)
        return gp_cli_fail("%s", err.msg[0] ? err.msg : "out of memory"), -1;
    return 0;
}

#define CAND_COLUMNS                                                                               \
    "t.key, t.label, t.stage, t.status, coalesce(t.finished_at, t.started_at, t.first_seen)"

/* The list of candidates, newest first, at most `max` of them. */
static void print_cands(const struct cands *c, size_t max, int with_label)
{
    for (size_t i = 0; i < c->n && i < max; i++)
        fprintf(stderr, "  %.12s  %-10s %-19s  %s%s%s\n", c->v[i].key, c->v[i].status, c->v[i].when,
                c->v[i].stage, with_label ? "  " : "", with_label ? c->v[i].label : "");
    if (c->n > max) fprintf(stderr, "  ... and %zu more\n", c->n - max);
}

int gp_cli_resolve_task(struct gp_store *s, const char *arg, char out[65])
{
    size_t len = strlen(arg);
    int hex = len >= 4 && len <= 64;
    for (size_t i = 0; hex && i < len; i++) hex = isxdigit((unsigned char)arg[i]) != 0;
    char *quoted = gp_cli_sql_quote(arg);
    if (!quoted) return gp_cli_fail("out of memory"), -1;
    struct cands c = {0};
    char *sql = NULL;
    int rc = -1;
    /* 1. a key or key prefix (keys are lower-case hex) */
    if (hex) {
        char low[65];
        for (size_t i = 0; i <= len; i++) low[i] = (char)tolower((unsigned char)arg[i]);
        char *ql = gp_cli_sql_quote(low);
        if (!ql || asprintf(&sql,
                            "SELECT " CAND_COLUMNS " FROM tasks t WHERE substr(t.key, 1, %zu) = %s "
                            "ORDER BY t.last_seq DESC LIMIT 11",
                            len, ql) < 0) {
            free(ql);
            sql = NULL;
            gp_cli_fail("out of memory");
            goto out;
        }
        free(ql);
        if (find_cands(s, sql, &c) != 0) goto out;
        free(sql);
        sql = NULL;
        if (c.n > 1) {
            gp_cli_fail("key prefix '%s' is ambiguous: it starts %s%zu task keys; give more "
                        "digits:",
                        arg, c.n > 10 ? "more than " : "", c.n > 10 ? (size_t)10 : c.n);
            print_cands(&c, 10, 1);
            goto out;
        }
    }
    /* 2. a label: every label that names a task (other nodes' labels of a shared task too) */
    if (c.n == 0) {
        if (asprintf(&sql,
                     "SELECT " CAND_COLUMNS " FROM tasks t WHERE t.key IN (SELECT key FROM labels "
                     "WHERE label = %s) ORDER BY t.last_seq DESC LIMIT 21",
                     quoted) < 0) {
            sql = NULL;
            gp_cli_fail("out of memory");
            goto out;
        }
        if (find_cands(s, sql, &c) != 0) goto out;
        free(sql);
        sql = NULL;
        if (c.n > 1) {
            gp_cli_fail("label '%s' is ambiguous: %s%zu tasks have it (made with different "
                        "parameters, e.g. by runs with other --set values); give a key prefix "
                        "of one of them:",
                        arg, c.n > 20 ? "more than " : "", c.n > 20 ? (size_t)20 : c.n);
            print_cands(&c, 20, 0);
            fprintf(stderr, "  (e.g. 'granpipe show %.8s'; the newest is listed first)\n",
                    c.v[0].key);
            goto out;
        }
    }
    if (c.n == 1) {
        memcpy(out, c.v[0].key, 65);
        rc = 0;
        goto out;
    }
    /* 3. nothing by that name: the labels of a node of that name, or that start with it */
    if (asprintf(&sql,
                 "SELECT " CAND_COLUMNS " FROM tasks t JOIN (SELECT DISTINCT key, label AS "
                 "l_label FROM labels WHERE node = %s OR substr(label, 1, %zu) = %s) l ON "
                 "l.key = t.key ORDER BY l.l_label, t.last_seq DESC LIMIT 21",
                 quoted, len, quoted) < 0) {
        sql = NULL;
        gp_cli_fail("out of memory");
        goto out;
    }
    if (find_cands(s, sql, &c) != 0) goto out;
    if (c.n > 0) {
        gp_cli_fail("no task is labelled '%s'; %s%zu label%s match%s (quote it in the shell):", arg,
                    c.n > 20 ? "more than " : "", c.n > 20 ? (size_t)20 : c.n, c.n == 1 ? "" : "s",
                    c.n == 1 ? "es" : "");
        for (size_t i = 0; i < c.n && i < 20; i++)
            fprintf(stderr, "  '%s'  %.12s  %s\n", c.v[i].label, c.v[i].key, c.v[i].status);
        if (c.n > 20) fprintf(stderr, "  ...\n");
        goto out;
    }
    gp_cli_fail("no task '%s' in the store (give a key, a key prefix of at least 4 hex digits, "
                "or a label like 'mix[R_rho=2]'; see 'granpipe query \"SELECT key, label FROM "
                "labels\"')",
                arg);
out:
    cands_free(&c);
    free(sql);
    free(quoted);
    return rc;
}
