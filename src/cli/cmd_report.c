/*
 * cmd_report.c: `granpipe report PIPELINE [-o FILE [--single-file]] [--node NAME]`: the HTML page
 * of the pipeline's `report` stage. Plans the pipeline, finds its tasks whose stage is `report`,
 * looks up their `html` artifact in the store and prints its path, or writes it to FILE with -o:
 * the page gains a "Run" block (pipeline name and file, run times of its tasks, the sweep's values,
 * each task's stage, preset and status, a warning for quick presets) at the stage's
 * <!--granpipe:run--> marker, and every embedded figure (an attribute data-file="NAME" before a
 * data: URI in the same tag) is written to FILE's stem + "_files/NAME" and referenced from
 * there, unless --single-file keeps the figures embedded. Says how to add a report node when
 * the pipeline has none, and how to make it when it has not run yet.
 */
#include "cli.h"
#include "gp_html.h"

#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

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

static char *slurp(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    char *b = NULL;
    size_t cap = 0, len = 0, got;
    do {
        if (len + 65536 + 1 > cap) {
            char *nb = realloc(b, cap = 2 * cap + 65536 + 1);
            if (!nb) {
                free(b), fclose(f);
                return NULL;
            }
            b = nb;
        }
        got = fread(b + len, 1, 65536, f);
        len += got;
    } while (got > 0);
    int bad = ferror(f);
    fclose(f);
    if (bad) {
        free(b);
        return NULL;
    }
    b[len] = 0;
    *n = len;
    return b;
}

/* The stage preset that the task's parameters follow: the one with the most of its values
 * equal to the task's, at least two thirds of them (the pipeline may override a few, as the
 * quickstart's `rotations`); NULL if none. *over receives how many of its values differ. */
static const char *task_preset(const struct gp_plan_task *t, size_t *over)
{
    const struct gp_preset *pr = t->desc->presets;
    json_error_t je;
    char *ptext = pr ? gp_plan_task_params(t) : NULL;
    json_t *params = ptext ? json_loads(ptext, 0, &je) : NULL;
    free(ptext);
    const char *found = NULL;
    double best = 0;
    for (; params && pr && pr->name; pr++) {
        size_t n = 0, eq_n = 0;
        for (const char *const *v = pr->values; v && *v; v++, n++) {
            const char *eq = strchr(*v, '=');
            char name[128];
            if (!eq || (size_t)(eq - *v) >= sizeof name) continue;
            snprintf(name, sizeof name, "%.*s", (int)(eq - *v), *v);
            json_t *val = json_object_get(json_object_get(params, name), "value");
            char *end;
            double d = strtod(eq + 1, &end);
            if (json_is_number(val) && *end == 0 && end != eq + 1)
                eq_n += fabs(json_number_value(val) - d) <= 1e-12 * fmax(1, fabs(d));
            else if (json_is_string(val))
                eq_n += !strcmp(json_string_value(val), eq + 1);
            else if (json_is_boolean(val))
                eq_n += json_is_true(val) == (!strcmp(eq + 1, "true") || !strcmp(eq + 1, "1"));
        }
        double frac = n ? (double)eq_n / (double)n : 0;
        if (n && 3 * eq_n >= 2 * n && frac > best) best = frac, found = pr->name, *over = n - eq_n;
    }
    json_decref(params);
    return found;
}

struct task_row {
    char status[32], started[32], finished[32];
    double wall;
    int found;
};

static int task_row_cb(void *ctx, const struct gp_store_row *row)
{
    struct task_row *r = ctx;
    if (row->n < 4 || r->found) return 0;
    snprintf(r->status, sizeof r->status, "%s", row->text[0] ? row->text[0] : "");
    r->wall = row->text[1] ? row->rval[1] : NAN;
    snprintf(r->started, sizeof r->started, "%s", row->text[2] ? row->text[2] : "");
    snprintf(r->finished, sizeof r->finished, "%s", row->text[3] ? row->text[3] : "");
    r->found = 1;
    return 0;
}

/* The "Run" block: the pipeline, when its tasks ran, the sweep table and the presets. */
static void run_block(FILE *out, const struct gp_plan *plan, struct gp_store *s, const char *file)
{
    size_t nt = gp_plan_task_count(plan), nq = 0, n_ok = 0;
    char first[32] = "", last[32] = "";
    double wall = 0;
    struct task_row *rows = calloc(nt + 1, sizeof *rows);
    if (!rows) return;
    for (size_t i = 0; i < nt; i++) {
        char sql[256];
        snprintf(sql, sizeof sql,
                 "SELECT status, wall_s, started_at, finished_at FROM tasks WHERE key = '%s'",
                 gp_plan_task(plan, i)->key);
        struct gp_store_err err = {{0}};
        gp_store_query_rows(s, sql, NULL, task_row_cb, &rows[i], &err);
        if (!rows[i].found) continue;
        n_ok += !strcmp(rows[i].status, "succeeded");
        if (isfinite(rows[i].wall)) wall += rows[i].wall;
        if (rows[i].started[0] && (!first[0] || strcmp(rows[i].started, first) < 0))
            snprintf(first, sizeof first, "%s", rows[i].started);
        if (rows[i].finished[0] && strcmp(rows[i].finished, last) > 0)
            snprintf(last, sizeof last, "%s", rows[i].finished);
    }
    fputs("<div id=\"run\"><h2>Run</h2>\n<p>Pipeline <b>", out);
    gp_html_escape(out, gp_plan_name(plan));
    fputs("</b> from <code>", out);
    gp_html_escape(out, gp_plan_path(plan) ? gp_plan_path(plan) : file);
    fprintf(
        out,
        "</code>: %zu tasks, %zu succeeded in the store; tasks ran from %s to %s UTC, %.0f s of "
        "task wall time in all.</p>\n",
        nt, n_ok, first[0] ? first : "?", last[0] ? last : "?", wall);
    size_t nv = gp_plan_sweep_count(plan);
    if (nv) {
        fputs("<p>Sweep", out);
        if (gp_plan_sweep_is_zip(plan)) fputs(" (zipped)", out);
        fputs(":", out);
        for (size_t v = 0; v < nv; v++) {
            const char *name = gp_plan_sweep_name(plan, v);
            fprintf(out, "%s <code>", v ? ";" : "");
            gp_html_escape(out, name);
            fputs("</code> =", out);
            const char **seen = calloc(nt + 1, sizeof *seen);
            size_t ns = 0;
            for (size_t i = 0; seen && i < nt; i++) {
                const struct gp_sweep_value *sv = gp_plan_task_value(gp_plan_task(plan, i), name);
                if (!sv || !sv->text) continue;
                size_t k = 0;
                while (k < ns && strcmp(seen[k], sv->text)) k++;
                if (k < ns) continue;
                seen[ns++] = sv->text;
                fprintf(out, "%s ", ns > 1 ? "," : "");
                gp_html_escape(out, sv->text);
            }
            free(seen);
        }
        fputs(".</p>\n", out);
    }
    fputs("<table><tr><th>task</th><th>stage</th><th>preset</th><th>status</th><th>wall (s)"
          "</th></tr>\n",
          out);
    for (size_t i = 0; i < nt; i++) {
        const struct gp_plan_task *t = gp_plan_task(plan, i);
        size_t over = 0;
        const char *preset = task_preset(t, &over);
        nq += preset && !strcmp(preset, "quick");
        fputs("<tr><td>", out);
        gp_html_escape(out, t->label);
        fputs("</td><td>", out);
        gp_html_escape(out, t->desc->name);
        fputs("</td><td>", out);
        gp_html_escape(out, preset ? preset : "");
        if (preset && over) fprintf(out, " (%zu value%s changed)", over, over > 1 ? "s" : "");
        fprintf(out, "</td><td class=\"%s\">%s</td><td>",
                !strcmp(rows[i].status, "succeeded") ? "ok" : "bad",
                rows[i].found ? rows[i].status : "not run");
        if (rows[i].found && isfinite(rows[i].wall)) fprintf(out, "%.1f", rows[i].wall);
        fputs("</td></tr>\n", out);
    }
    fputs("</table>\n", out);
    if (nq)
        fprintf(out,
                "<div class=\"warnings\"><b>Warning:</b> %zu task(s) ran with a <code>quick</code>"
                " preset (a small domain and a short run, to see the pipeline work): their flows "
                "are not converged to steady state and their numbers are not the study's "
                "(run the default presets for those).</div>\n",
                nq);
    fputs("</div>\n", out);
    free(rows);
}

static int b64val(int c)
{
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
}

/* Decode n base64 characters to path. Returns 0 or -1. */
static int write_b64(const char *path, const char *b, size_t n)
{
    FILE *f = fopen(path, "wb");
    if (!f) return -1;
    unsigned acc = 0;
    int bits = 0;
    for (size_t i = 0; i < n; i++) {
        int v = b64val((unsigned char)b[i]);
        if (v < 0) continue; /* '=' padding */
        acc = (acc << 6) | (unsigned)v, bits += 6;
        if (bits >= 8) bits -= 8, fputc((int)((acc >> bits) & 0xff), f);
    }
    int bad = ferror(f);
    return (fclose(f) != 0) | bad ? -1 : 0;
}

/* A figure file name: letters, digits, '-', '_', '.', not starting with '.'. */
static int safe_name(const char *p, size_t n)
{
    if (n == 0 || n > 128 || p[0] == '.') return 0;
    for (size_t i = 0; i < n; i++)
        if (!(p[i] == '-' || p[i] == '_' || p[i] == '.' || (p[i] >= '0' && p[i] <= '9') ||
              (p[i] >= 'a' && p[i] <= 'z') || (p[i] >= 'A' && p[i] <= 'Z')))
            return 0;
    return 1;
}

/* Write the stored page `from` to `to` with the run block at the marker; unless single, every
 * data-file="NAME" ... ="data:TYPE;base64,DATA" in a tag becomes a file <stem>_files/NAME and
 * the URI its relative path. files receives the directory's name, *nfiles the files written. */
static int export_page(const char *from, const char *to, int single, const struct gp_plan *plan,
                       struct gp_store *s, const char *file, char *files, size_t fsize,
                       size_t *nfiles)
{
    size_t n = 0;
    char *page = slurp(from, &n);
    if (!page) return gp_cli_fail("cannot read '%s'", from), -1;
    /* <stem>_files beside the page, and its name relative to the page */
    const char *slash = strrchr(to, '/'), *base = slash ? slash + 1 : to;
    const char *dot = strrchr(base, '.');
    size_t stem = dot && dot > base ? (size_t)(dot - base) : strlen(base);
    snprintf(files, fsize, "%.*s%.*s_files", (int)(base - to), to, (int)stem, base);
    char rel[PATH_MAX];
    snprintf(rel, sizeof rel, "%.*s_files", (int)stem, base);
    FILE *out = fopen(to, "wb");
    if (!out) {
        free(page);
        return gp_cli_fail("cannot create '%s': %s", to, strerror(errno)), -1;
    }
    static const char marker[] = "<!--granpipe:run-->", tag[] = "data-file=\"";
    const char *p = page, *end = page + n;
    int bad = 0, made_dir = 0;
    *nfiles = 0;
    while (p < end) {
        const char *m = strstr(p, marker), *d = single ? NULL : strstr(p, tag);
        const char *next = m && (!d || m < d) ? m : d;
        if (!next) {
            fwrite(p, 1, (size_t)(end - p), out);
            break;
        }
        fwrite(p, 1, (size_t)(next - p), out);
        if (next == m) {
            run_block(out, plan, s, file);
            p = m + sizeof marker - 1;
            continue;
        }
        /* data-file="NAME" then, within the same tag, ="data:...;base64,DATA" */
        const char *name = d + sizeof tag - 1, *q = strchr(name, '"');
        const char *gt = q ? strchr(q, '>') : NULL;
        const char *uri = q ? strstr(q, "=\"data:") : NULL;
        const char *b64 = uri ? strstr(uri, ";base64,") : NULL;
        const char *close = b64 ? strchr(b64 + 8, '"') : NULL;
        if (!q || !gt || !uri || uri > gt || !b64 || !close ||
            !safe_name(name, (size_t)(q - name))) {
            fwrite(d, 1, sizeof tag - 1, out);
            p = d + sizeof tag - 1;
            continue;
        }
        char path[PATH_MAX * 2];
        if (!made_dir) {
            if (mkdir(files, 0777) && errno != EEXIST) {
                bad = 1;
                gp_cli_fail("cannot create '%s': %s", files, strerror(errno));
                break;
            }
            made_dir = 1;
        }
        snprintf(path, sizeof path, "%s/%.*s", files, (int)(q - name), name);
        if (write_b64(path, b64 + 8, (size_t)(close - b64 - 8))) {
            bad = 1;
            gp_cli_fail("cannot write '%s'", path);
            break;
        }
        (*nfiles)++;
        /* the tag up to the URI, then the relative path */
        fwrite(d, 1, (size_t)(uri + 2 - d), out);
        fprintf(out, "%s/%.*s", rel, (int)(q - name), name);
        p = close;
    }
    free(page);
    bad |= ferror(out);
    bad |= fclose(out) != 0;
    if (bad) return gp_cli_fail("cannot write '%s'", to), -1;
    return 0;
}

/* Does node n run the report stage? */
static int is_report_node(const struct gp_plan_node *n)
{
    return n && n->desc && !strcmp(n->desc->name, "report");
}

/* Is t a task of the report stage (of node `node`, when given)? */
static int is_report(const struct gp_plan_task *t, const char *node)
{
    return !strcmp(t->desc->name, "report") && (!node || !strcmp(t->node, node));
}

static const char report_text[] =
    "Prints the path of the HTML page made by the pipeline's `report` stage (one line per report\n"
    "task), or writes it to FILE with -o (with several report tasks, the first one that has\n"
    "run), adding the run's details (pipeline, run times, sweep values, presets) and writing\n"
    "every figure as SVG and PNG files into FILE's stem + _files/ (report.html:\n"
    "report_files/), which the page uses.\n\n"
    "options:\n"
    "  -o FILE        write the page to FILE and its figures beside it\n"
    "  --node NAME    only the tasks of the pipeline's report node NAME (a pipeline with\n"
    "                 several report nodes)\n"
    "  --single-file  with -o: keep the figures embedded in the one page (no _files directory)\n"
    "  --set K=V      as for `granpipe run` (the same overrides select the same tasks)\n";

int cmd_report(int argc, char **argv)
{
    static const struct option opts[] = {
        {"output", required_argument, NULL, 'o'},
        {"set", required_argument, NULL, 's'},
        {"store", required_argument, NULL, 'S'},
        {"single-file", no_argument, NULL, '1'},
        {"node", required_argument, NULL, 'n'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *dir = NULL, *out = NULL, *node = NULL;
    const char *sets[65];
    size_t n_sets = 0;
    int c, single = 0;
    optind = 0;
    while ((c = getopt_long(argc, argv, "ho:", opts, NULL)) != -1) {
        if (c == 'o')
            out = optarg;
        else if (c == 's' && n_sets < 64)
            sets[n_sets++] = optarg;
        else if (c == 'S')
            dir = optarg;
        else if (c == '1')
            single = 1;
        else if (c == 'n')
            node = optarg;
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
        n_rep += is_report(gp_plan_task(plan, i), NULL);
    if (node && !is_report_node(gp_plan_find_node(plan, node))) {
        fprintf(stderr, "granpipe: pipeline '%s' has no report node '%s'; its report nodes:",
                gp_plan_name(plan), node);
        for (size_t i = 0; i < gp_plan_node_count(plan); i++)
            if (is_report_node(gp_plan_node(plan, i)))
                fprintf(stderr, " %s", gp_plan_node(plan, i)->name);
        fprintf(stderr, "\n");
        rc = 1;
        goto done;
    }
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
        if (!is_report(t, node)) continue;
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
        if (gp_cli_object_ok(s, a.path) != 0) goto done;
        char path[PATH_MAX + 512];
        snprintf(path, sizeof path, "%s/%s", gp_store_dir(s), a.path);
        if (out && n_found == 0) {
            char files[PATH_MAX];
            size_t nfiles = 0;
            if (export_page(path, out, single, plan, s, file, files, sizeof files, &nfiles))
                goto done;
            if (nfiles)
                printf("%s and %zu figure files in %s/ (from %s, %s)\n", out, nfiles, files,
                       t->label, path);
            else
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
