/* cli_common.c: shared helpers of the subcommands (messages, registry, plan, store, task ids). */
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

struct resolve_ctx {
    char key[65];
    int n;
};

static int resolve_row(void *ctx, const struct gp_store_row *row)
{
    struct resolve_ctx *r = ctx;
    if (row->n >= 1 && row->text[0]) {
        if (r->n == 0) snprintf(r->key, sizeof r->key, "%s", row->text[0]);
        r->n++;
    }
    return 0;
}

int gp_cli_resolve_task(struct gp_store *s, const char *arg, char out[65])
{
    size_t len = strlen(arg);
    int hex = len >= 4 && len <= 64;
    for (size_t i = 0; hex && i < len; i++) hex = isxdigit((unsigned char)arg[i]) != 0;
    char sql[512];
    struct resolve_ctx r = {{0}, 0};
    struct gp_store_err err = {{0}};
    int rc = GP_OK;
    if (hex) {
        snprintf(sql, sizeof sql, "SELECT key FROM tasks WHERE key LIKE '%s%%' LIMIT 2", arg);
        rc = gp_store_query_rows(s, sql, NULL, resolve_row, &r, &err);
    }
    if (rc == GP_OK && r.n == 0 && !strchr(arg, '\'')) {
        snprintf(sql, sizeof sql,
                 "SELECT key FROM tasks WHERE key IN (SELECT key FROM labels WHERE label = '%s') "
                 "ORDER BY status = 'succeeded' DESC, last_seq DESC LIMIT 2", /* its best try */
                 arg);
        rc = gp_store_query_rows(s, sql, NULL, resolve_row, &r, &err);
    }
    if (rc != GP_OK) return gp_cli_fail("%s", err.msg), -1;
    if (r.n == 0)
        return gp_cli_fail("no task '%s' in the store (give a key, a key prefix of at least 4 "
                           "hex digits, or a label like 'mix[R_rho=2]'; see 'granpipe query "
                           "\"SELECT key, label FROM tasks\"')",
                           arg),
               -1;
    if (r.n > 1 && hex)
        return gp_cli_fail("task prefix '%s' is ambiguous; give more digits", arg), -1;
    memcpy(out, r.key, 65);
    return 0;
}
