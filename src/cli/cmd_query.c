/* cmd_query.c: `granpipe query` (read-only SQL), `granpipe status` and `granpipe log [-f]`. */
#include "cli.h"

#include <getopt.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static const char query_options[] =
    "The views are tasks, params, metrics, lineage, runs, artifacts, sweep, run_tasks and the\n"
    "events table (docs/store.md lists their columns). Writes are refused.\n\n"
    "options:\n"
    "  --csv           CSV (RFC 4180 quoting, LF line ends) with a header line\n"
    "  --json          a JSON array of objects\n"
    "  --timeout SECONDS\n"
    "                  stop a query that runs longer (default 30; 0: no limit)\n"
    "  --temp-max MB   memory for temporary tables and sorts, which are never spilled to the\n"
    "                  temporary directory (default 256; 0: no limit)\n";

/* A non-negative number for option `name`, or -1 with a message. */
static double nonneg(const char *name, const char *text)
{
    char *end = NULL;
    double v = strtod(text, &end);
    if (end == text || *end || !(v >= 0) || v > 1e9) {
        gp_cli_fail("%s takes a number >= 0, not '%s'", name, text);
        return -1;
    }
    return v;
}

int cmd_query(int argc, char **argv)
{
    static const struct option opts[] = {
        {"csv", no_argument, NULL, 'c'},
        {"json", no_argument, NULL, 'J'},
        {"timeout", required_argument, NULL, 'T'},
        {"temp-max", required_argument, NULL, 'M'},
        {"store", required_argument, NULL, 'S'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    enum gp_store_format fmt = GP_STORE_FORMAT_TABLE;
    double timeout = 30, temp_mb = 256;
    const char *dir = NULL;
    optind = 0;
    int c;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 'c')
            fmt = GP_STORE_FORMAT_CSV;
        else if (c == 'J')
            fmt = GP_STORE_FORMAT_JSON;
        else if (c == 'T') {
            if ((timeout = nonneg("--timeout", optarg)) < 0) return 2;
        } else if (c == 'M') {
            if ((temp_mb = nonneg("--temp-max", optarg)) < 0) return 2;
        } else if (c == 'S')
            dir = optarg;
        else if (c == 'h')
            return gp_cli_usage(stdout, "query", query_options), 0;
        else
            return gp_cli_usage(stderr, "query", query_options), 2;
    }
    if (optind != argc - 1) return gp_cli_usage(stderr, "query", query_options), 2;
    struct gp_store_err err = {{0}};
    struct gp_store_query_limits lim = {timeout, (int64_t)(temp_mb * 1024 * 1024), 0};
    int rc = gp_store_query_limited(dir, argv[optind], fmt, stdout, &lim, &err);
    if (rc != GP_OK) {
        fprintf(stderr, "granpipe: error: %s%s\n", err.msg,
                lim.exceeded == GP_STORE_LIMIT_TIME   ? " (--timeout SECONDS to allow longer)"
                : lim.exceeded == GP_STORE_LIMIT_TEMP ? " (--temp-max MB to allow more)"
                                                      : "");
        return rc == GP_ENOTFOUND ? 2 : 1;
    }
    return 0;
}

static int run_simple(int argc, char **argv, const char *text, const char **dir)
{
    static const struct option opts[] = {
        {"store", required_argument, NULL, 'S'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    optind = 0;
    int c;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 'S')
            *dir = optarg;
        else if (c == 'h')
            return gp_cli_usage(stdout, argv[0], text), 0;
        else
            return gp_cli_usage(stderr, argv[0], text), 2;
    }
    if (optind != argc) return gp_cli_usage(stderr, argv[0], text), 2;
    return -1;
}

static int count_row(void *ctx, const struct gp_store_row *row)
{
    *(long *)ctx = row->n > 0 ? (long)row->ival[0] : 0;
    return 0;
}

int cmd_status(int argc, char **argv)
{
    const char *dir = NULL;
    int rc = run_simple(argc, argv, "", &dir);
    if (rc >= 0) return rc;
    struct gp_store *s = gp_cli_store(dir, GP_STORE_READ_ONLY);
    if (!s) return 2;
    struct gp_store_err err = {{0}};
    printf("store: %s\n\nrecent runs:\n", gp_store_dir(s));
    rc = gp_store_query_print(s,
                              "SELECT run_id, pipeline, status, started_at, round(wall_s, 1) AS "
                              "wall_s, n_tasks, ran, cached, failed, skipped FROM runs "
                              "ORDER BY first_seq DESC LIMIT 5",
                              GP_STORE_FORMAT_TABLE, stdout, &err);
    if (rc == GP_OK) {
        printf("\ntasks by stage and status:\n");
        rc = gp_store_query_print(s,
                                  "SELECT stage, status, count(*) AS tasks, round(sum(wall_s), 1) "
                                  "AS wall_s FROM tasks GROUP BY stage, status ORDER BY stage, "
                                  "status",
                                  GP_STORE_FORMAT_TABLE, stdout, &err);
    }
    if (rc == GP_OK) {
        printf("\nrunning, failed or interrupted (latest 20):\n");
        rc = gp_store_query_print(
            s,
            "SELECT substr(key, 1, 12) AS key, label, status, attempts, host, pid, "
            "coalesce(error, '') AS error FROM tasks WHERE status IN ('running', 'failed', "
            "'interrupted') ORDER BY last_seq DESC LIMIT 20",
            GP_STORE_FORMAT_TABLE, stdout, &err);
    }
    long n_slurm = 0;
    if (rc == GP_OK &&
        gp_store_query_rows(s,
                            "SELECT count(*) FROM tasks t JOIN events e ON e.seq = (SELECT "
                            "max(seq) FROM events WHERE task_key = t.key AND kind = "
                            "'task_started') WHERE t.status IN ('running', 'failed', "
                            "'interrupted') AND json_extract(e.payload, '$.slurm_job') IS NOT NULL",
                            NULL, count_row, &n_slurm, NULL) == GP_OK &&
        n_slurm > 0) {
        printf("\nSlurm jobs of those tasks (latest 20):\n");
        rc = gp_store_query_print(
            s,
            "SELECT substr(t.key, 1, 12) AS key, t.label, t.status, json_extract(e.payload, "
            "'$.slurm_job') AS slurm_job, coalesce((SELECT json_extract(payload, "
            "'$.slurm_state') FROM events WHERE task_key = t.key AND kind = 'task_failed' AND "
            "seq > e.seq), '') AS slurm_state FROM tasks t JOIN events e ON e.seq = (SELECT "
            "max(seq) FROM events WHERE task_key = t.key AND kind = 'task_started') WHERE "
            "t.status IN ('running', 'failed', 'interrupted') AND json_extract(e.payload, "
            "'$.slurm_job') IS NOT NULL ORDER BY t.last_seq DESC LIMIT 20",
            GP_STORE_FORMAT_TABLE, stdout, &err);
    }
    gp_store_close(s);
    if (rc != GP_OK) return gp_cli_fail("%s", err.msg);
    return 0;
}

struct log_ctx {
    long long last_seq;
};

static int log_row(void *ctx, const struct gp_store_row *row)
{
    struct log_ctx *l = ctx;
    /* seq, time, kind, label, key, payload */
    l->last_seq = row->ival[0];
    time_t t = (time_t)row->rval[1];
    struct tm tm;
    char stamp[32];
    localtime_r(&t, &tm);
    strftime(stamp, sizeof stamp, "%Y-%m-%d %H:%M:%S", &tm);
    const char *label = row->text[3] ? row->text[3] : row->text[4] ? row->text[4] : "";
    const char *payload = row->text[5] ? row->text[5] : "";
    printf("%6s %s %-17s %-36s %.160s\n", row->text[0], stamp, row->text[2], label,
           strcmp(payload, "{}") ? payload : "");
    return 0;
}

static const char log_options[] = "options:\n"
                                  "  -f, --follow    keep printing new events as they arrive\n"
                                  "  -n N            the last N events (default 50; 0: all)\n"
                                  "  --kind KIND     only events of this kind\n";

int cmd_log(int argc, char **argv)
{
    static const struct option opts[] = {
        {"follow", no_argument, NULL, 'f'},
        {"kind", required_argument, NULL, 'K'},
        {"store", required_argument, NULL, 'S'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *dir = NULL, *kind = NULL;
    long n = 50;
    int follow = 0;
    optind = 0;
    int c;
    while ((c = getopt_long(argc, argv, "fn:h", opts, NULL)) != -1) {
        if (c == 'f')
            follow = 1;
        else if (c == 'n')
            n = strtol(optarg, NULL, 10);
        else if (c == 'K')
            kind = optarg;
        else if (c == 'S')
            dir = optarg;
        else if (c == 'h')
            return gp_cli_usage(stdout, "log", log_options), 0;
        else
            return gp_cli_usage(stderr, "log", log_options), 2;
    }
    if (optind != argc) return gp_cli_usage(stderr, "log", log_options), 2;
    if (kind)
        for (const char *p = kind; *p; p++)
            if (!((*p >= 'a' && *p <= 'z') || *p == '_'))
                return gp_cli_fail("--kind takes an event kind like task_failed, not '%s'", kind);
    struct gp_store *s = gp_cli_store(dir, GP_STORE_READ_ONLY);
    if (!s) return 2;
    struct log_ctx l = {0};
    struct gp_store_err err = {{0}};
    char where[128] = "";
    if (kind) snprintf(where, sizeof where, "AND e.kind = '%s'", kind);
    char limit[32] = "";
    if (n > 0) snprintf(limit, sizeof limit, "LIMIT %ld", n);
    char sql[1024];
    snprintf(sql, sizeof sql,
             "SELECT * FROM (SELECT e.seq, e.time, e.kind, t.label, substr(e.task_key, 1, 12), "
             "e.payload FROM events e LEFT JOIN tasks t ON t.key = e.task_key WHERE 1 %s "
             "ORDER BY e.seq DESC %s) ORDER BY seq",
             where, limit);
    int rc = gp_store_query_rows(s, sql, NULL, log_row, &l, &err);
    while (rc == GP_OK && follow) {
        fflush(stdout);
        usleep(500 * 1000);
        snprintf(sql, sizeof sql,
                 "SELECT e.seq, e.time, e.kind, t.label, substr(e.task_key, 1, 12), e.payload "
                 "FROM events e LEFT JOIN tasks t ON t.key = e.task_key WHERE e.seq > %lld %s "
                 "ORDER BY e.seq",
                 l.last_seq, where);
        rc = gp_store_query_rows(s, sql, NULL, log_row, &l, &err);
    }
    gp_store_close(s);
    if (rc != GP_OK) return gp_cli_fail("%s", err.msg);
    return 0;
}
