/*
 * cmd_report.c: `granpipe report PIPELINE [-o FILE]`: the HTML page of the pipeline's `report`
 * stage. Plans the pipeline, finds its tasks whose stage is `report`, looks up their `html`
 * artifact in the store and prints its path, or copies it to FILE with -o. Says how to add a
 * report node when the pipeline has none, and how to make it when it has not run yet.
 */
#include "cli.h"

#include <getopt.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>

struct report_art {
    char path[PATH_MAX];
    int found;
};

static int report_row(void *ctx, const struct gp_store_row *row)
{
    struct report_art *a = ctx;
    if (row->n < 1 || !row->text[0] || a->found) return 0;
    snprintf(a->path, sizeof a->path, "%s", row->text[0]);
    a->found = 1;
    return 0;
}

static int copy_file(const char *from, const char *to)
{
    FILE *in = fopen(from, "rb"), *out = in ? fopen(to, "wb") : NULL;
    if (!in || !out) {
        if (in) fclose(in);
        return -1;
    }
    char buf[65536];
    size_t n;
    int bad = 0;
    while ((n = fread(buf, 1, sizeof buf, in)) > 0) bad |= fwrite(buf, 1, n, out) != n;
    bad |= ferror(in);
    fclose(in);
    bad |= fclose(out) != 0;
    return bad ? -1 : 0;
}

static const char report_text[] =
    "Prints the path of the HTML page made by the pipeline's `report` stage (one line per report\n"
    "task), or copies it to FILE with -o (with several report tasks, the first one).\n\n"
    "options:\n"
    "  -o FILE        copy the page to FILE\n"
    "  --set K=V      as for `granpipe run` (the same overrides select the same tasks)\n";

int cmd_report(int argc, char **argv)
{
    static const struct option opts[] = {
        {"output", required_argument, NULL, 'o'},
        {"set", required_argument, NULL, 's'},
        {"store", required_argument, NULL, 'S'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *dir = NULL, *out = NULL;
    const char *sets[65];
    size_t n_sets = 0;
    int c;
    optind = 0;
    while ((c = getopt_long(argc, argv, "ho:", opts, NULL)) != -1) {
        if (c == 'o')
            out = optarg;
        else if (c == 's' && n_sets < 64)
            sets[n_sets++] = optarg;
        else if (c == 'S')
            dir = optarg;
        else if (c == 'h')
            return gp_cli_usage(stdout, argv[0], report_text), 0;
        else
            return gp_cli_usage(stderr, argv[0], report_text), 2;
    }
    sets[n_sets] = NULL;
    if (optind != argc - 1) return gp_cli_usage(stderr, argv[0], report_text), 2;
    const char *file = argv[optind];
    struct gp_plugins *reg = gp_cli_registry();
    struct gp_plan *plan = reg ? gp_cli_plan(file, reg, sets) : NULL;
    if (!plan) return 2;
    size_t n_rep = 0, n_found = 0;
    int rc = 2;
    struct gp_store *s = NULL;
    for (size_t i = 0; i < gp_plan_task_count(plan); i++)
        n_rep += !strcmp(gp_plan_task(plan, i)->desc->name, "report");
    if (!n_rep) {
        fprintf(stderr,
                "granpipe: pipeline '%s' has no report stage; add a node such as\n"
                "  report:\n    use: report\n    needs: { fit: fit.fit, fields: [binned.fields] }\n"
                "    over: [c_bar]\n"
                "(see `granpipe describe report`), run the pipeline, then `granpipe report %s`\n",
                gp_plan_name(plan), file);
        rc = 1;
        goto done;
    }
    s = gp_cli_store(dir, GP_STORE_READ_ONLY);
    if (!s) goto done;
    for (size_t i = 0; i < gp_plan_task_count(plan); i++) {
        const struct gp_plan_task *t = gp_plan_task(plan, i);
        if (strcmp(t->desc->name, "report")) continue;
        char sql[256];
        snprintf(sql, sizeof sql,
                 "SELECT path FROM artifacts WHERE key = '%s' AND format = 'html' AND collected "
                 "= 0 ORDER BY port",
                 t->key);
        struct report_art a = {{0}, 0};
        struct gp_store_err err = {{0}};
        if (gp_store_query_rows(s, sql, NULL, report_row, &a, &err) != GP_OK) {
            gp_cli_fail("%s", err.msg);
            goto done;
        }
        if (!a.found) {
            fprintf(stderr, "granpipe: %s has not run yet: run `granpipe run %s` first\n", t->label,
                    file);
            continue;
        }
        char path[PATH_MAX + 512];
        snprintf(path, sizeof path, "%s/%s", gp_store_dir(s), a.path);
        if (out && n_found == 0) {
            if (copy_file(path, out)) {
                gp_cli_fail("cannot copy '%s' to '%s'", path, out);
                goto done;
            }
            printf("%s (from %s, %s)\n", out, t->label, path);
        } else if (!out) {
            printf("%s\t%s\n", path, t->label);
        }
        n_found++;
    }
    rc = n_found ? 0 : 1;
done:
    if (s) gp_store_close(s);
    gp_plan_destroy(plan);
    gp_plugins_close(reg);
    return rc;
}
