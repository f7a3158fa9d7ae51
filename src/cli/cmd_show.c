/* cmd_show.c: `granpipe show TASK` (one task and why it ran) and `granpipe lineage TASK`. */
#include "cli.h"

#include <getopt.h>
#include <stdlib.h>
#include <string.h>

/* Parse `CMD TASK [--dot] [--store DIR]`; returns -1 to go on, else an exit status. */
static int parse_task_args(int argc, char **argv, const char *text, const char **dir,
                           const char **task, int *dot)
{
    static const struct option opts[] = {
        {"dot", no_argument, NULL, 'd'},
        {"store", required_argument, NULL, 'S'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    optind = 0;
    int c;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 'd' && dot)
            *dot = 1;
        else if (c == 'S')
            *dir = optarg;
        else if (c == 'h')
            return gp_cli_usage(stdout, argv[0], text), 0;
        else
            return gp_cli_usage(stderr, argv[0], text), 2;
    }
    if (optind != argc - 1) return gp_cli_usage(stderr, argv[0], text), 2;
    *task = argv[optind];
    return -1;
}

static int section(struct gp_store *s, const char *title, const char *fmt, const char *key)
{
    char sql[1024];
    snprintf(sql, sizeof sql, fmt, key);
    printf("\n%s:\n", title);
    struct gp_store_err err = {{0}};
    if (gp_store_query_print(s, sql, GP_STORE_FORMAT_TABLE, stdout, &err) != GP_OK)
        return gp_cli_fail("%s", err.msg), -1;
    return 0;
}

static void print_diff(void *ctx, const char *path, const char *a, const char *b)
{
    (void)ctx;
    printf("  %-32s %s -> %s\n", path, a ? a : "(absent)", b ? b : "(absent)");
}

static const char show_text[] =
    "TASK is a key, a key prefix (at least 4 hex digits) or a label such as 'mix[R_rho=2]'.\n"
    "Prints the task's record, parameters, inputs, artifacts, metrics, its key pre-image, and\n"
    "which fields differ from the closest other result of the same stage.\n\n";

int cmd_show(int argc, char **argv)
{
    const char *dir = NULL, *arg = NULL;
    int rc = parse_task_args(argc, argv, show_text, &dir, &arg, NULL);
    if (rc >= 0) return rc;
    struct gp_store *s = gp_cli_store(dir, GP_STORE_READ_ONLY);
    if (!s) return 2;
    char key[65];
    rc = 2;
    if (gp_cli_resolve_task(s, arg, key) != 0) goto out;
    printf("task %s\n", key);
    if (section(s, "record",
                "SELECT label, stage, stage_version, status, attempts, round(wall_s, 3) AS wall_s, "
                "first_seen, finished_at, host, coalesce(error, '') AS error FROM tasks "
                "WHERE key = '%s'",
                key) ||
        section(s, "labels (every node point that names this task)",
                "SELECT label, node FROM labels WHERE key = '%s' ORDER BY label", key) ||
        section(s, "parameters",
                "SELECT name, type, value, CASE hashed WHEN 1 THEN 'key' ELSE 'resource' END AS "
                "role FROM params WHERE key = '%s' ORDER BY name",
                key) ||
        section(s, "inputs",
                "SELECT port, idx, input_label, substr(input_key, 1, 12) AS input FROM lineage "
                "WHERE key = '%s' ORDER BY port, idx",
                key) ||
        section(s, "artifacts",
                "SELECT port, format, size, path, CASE collected WHEN 1 THEN 'collected' ELSE '' "
                "END AS note FROM artifacts WHERE key = '%s' ORDER BY port",
                key) ||
        section(s, "metrics",
                "SELECT name, value, unit FROM metrics WHERE key = '%s' ORDER BY name", key))
        goto out;
    char *pre = NULL, *stage = NULL;
    if (gp_store_preimage(s, key, &pre, &stage, NULL) == GP_OK) {
        printf("\nkey pre-image (sha256 of this text is the key):\n  %s\n", pre);
        char *other = NULL, *other_pre = NULL;
        size_t n_diff = 0;
        if (stage &&
            gp_store_closest(s, stage, pre, key, &other, &other_pre, &n_diff, NULL) == GP_OK) {
            printf("\nclosest other result of stage '%s': %.12s (%zu field%s differ):\n", stage,
                   other, n_diff, n_diff == 1 ? "" : "s");
            gp_store_preimage_diff(other_pre, pre, print_diff, NULL);
        }
        free(other);
        free(other_pre);
    }
    free(pre);
    free(stage);
    char log[4096];
    if (gp_store_log_path(s, key, log, sizeof log) == GP_OK) printf("\nlog: %s\n", log);
    rc = 0;
out:
    gp_store_close(s);
    return rc;
}

/* Print the first column of each row as a raw line (the DOT text is built by the query). */
static int raw_line(void *ctx, const struct gp_store_row *row)
{
    (void)ctx;
    if (row->n >= 1 && row->text[0]) puts(row->text[0]);
    return 0;
}

static const char lineage_text[] =
    "Every task the given one was computed from, transitively, with the ports that connect\n"
    "them.\n\noptions:\n  --dot           print a Graphviz digraph (granpipe lineage T --dot | dot "
    "-Tpng > g.png)\n";

int cmd_lineage(int argc, char **argv)
{
    const char *dir = NULL, *arg = NULL;
    int dot = 0;
    int rc = parse_task_args(argc, argv, lineage_text, &dir, &arg, &dot);
    if (rc >= 0) return rc;
    struct gp_store *s = gp_cli_store(dir, GP_STORE_READ_ONLY);
    if (!s) return 2;
    char key[65];
    rc = 2;
    if (gp_cli_resolve_task(s, arg, key) != 0) goto out;
    char sql[2048];
    snprintf(sql, sizeof sql,
             "WITH RECURSIVE up(k) AS (SELECT '%s' UNION SELECT l.input_key FROM lineage l JOIN "
             "up ON l.key = up.k) ",
             key);
    size_t len = strlen(sql);
    struct gp_store_err err = {{0}};
    if (dot) {
        snprintf(sql + len, sizeof sql - len,
                 "SELECT 'digraph lineage {' UNION ALL SELECT '  rankdir=LR; node [shape=box, "
                 "fontname=\"Helvetica\"];' UNION ALL SELECT '  \"' || t.key || '\" [label=\"' || "
                 "replace(t.label, '\"', '') || '\\n' || t.stage || ' ' || t.status || '\"' || "
                 "CASE WHEN t.key = '%s' THEN ', style=bold' ELSE '' END || '];' FROM tasks t "
                 "JOIN up ON t.key = up.k UNION ALL SELECT '  \"' || l.input_key || '\" -> \"' || "
                 "l.key || '\" [label=\"' || l.port || '\"];' FROM lineage l JOIN up ON l.key = "
                 "up.k UNION ALL SELECT '}'",
                 key);
        rc = gp_store_query_rows(s, sql, NULL, raw_line, NULL, &err);
    } else {
        snprintf(sql + len, sizeof sql - len,
                 "SELECT l.label AS task, l.port, l.input_label AS from_task, substr(l.input_key, "
                 "1, 12) AS from_key, l.input_stage AS from_stage FROM lineage l JOIN up ON "
                 "l.key = up.k ORDER BY l.label, l.port, l.idx");
        rc = gp_store_query_print(s, sql, GP_STORE_FORMAT_TABLE, stdout, &err);
    }
    if (rc != GP_OK) rc = gp_cli_fail("%s", err.msg);
out:
    gp_store_close(s);
    return rc;
}
