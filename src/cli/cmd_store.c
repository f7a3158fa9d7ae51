/* cmd_store.c: `granpipe verify`, `granpipe gc`, `granpipe store rebuild` and `granpipe store
 * init`. */
#include "cli.h"

#include <getopt.h>
#include <stdlib.h>
#include <string.h>

static void print_problem(void *ctx, const struct gp_store_problem *p)
{
    size_t *n_repaired = ctx;
    *n_repaired += p->repaired != 0;
    printf("%s %s\n",
           p->kind == GP_STORE_PROBLEM_ORPHAN ? "note:    "
           : p->repaired                      ? "repaired:"
                                              : "problem: ",
           p->message);
}

static const char verify_text[] =
    "Checks the database (PRAGMA integrity_check) and re-hashes every stored artifact.\n"
    "A run re-hashes only artifacts whose file changed (size, mtime, ctime or inode); damage\n"
    "that leaves those as they were (bit rot) is found here.\n\noptions:\n"
    "  --quick         check sizes; re-hash only artifacts whose file changed\n"
    "  --repair        remove each missing, truncated or corrupt artifact and record it as\n"
    "                  collected: the tasks that made it run again when a pipeline needs them\n"
    "                  (exit 0 if every problem was repaired)\n";

int cmd_verify(int argc, char **argv)
{
    static const struct option opts[] = {
        {"quick", no_argument, NULL, 'q'},
        {"repair", no_argument, NULL, 'r'},
        {"store", required_argument, NULL, 'S'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *dir = NULL;
    unsigned flags = 0;
    optind = 0;
    int c;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 'q')
            flags |= GP_STORE_VERIFY_QUICK;
        else if (c == 'r')
            flags |= GP_STORE_VERIFY_REPAIR;
        else if (c == 'S')
            dir = optarg;
        else if (c == 'h')
            return gp_cli_usage(stdout, "verify", verify_text), 0;
        else
            return gp_cli_usage(stderr, "verify", verify_text), 2;
    }
    if (optind != argc) return gp_cli_usage(stderr, "verify", verify_text), 2;
    struct gp_store *s =
        gp_cli_store(dir, flags & GP_STORE_VERIFY_REPAIR ? GP_STORE_WRITE : GP_STORE_READ_ONLY);
    if (!s) return 2;
    size_t n = 0, n_repaired = 0;
    struct gp_store_err err = {{0}};
    int rc = gp_store_verify(s, flags, print_problem, &n_repaired, &n, &err);
    gp_store_close(s);
    if (rc != GP_OK) return gp_cli_fail("%s", err.msg);
    if (flags & GP_STORE_VERIFY_REPAIR)
        printf("verify: %zu problem%s, %zu repaired\n", n, n == 1 ? "" : "s", n_repaired);
    else
        printf("verify: %zu problem%s\n", n, n == 1 ? "" : "s");
    return n > n_repaired ? 1 : 0;
}

static void print_collected(void *ctx, const char *sha, uint64_t size)
{
    const int *dry = ctx;
    printf("%s %s (%llu bytes)\n", *dry ? "would remove" : "removed", sha,
           (unsigned long long)size);
}

static const char gc_text[] =
    "Removes stored artifacts that no task of the listed pipelines (FILE...) and no task of\n"
    "the most recent runs uses. Each removal is recorded as an event; the tasks affected run\n"
    "again when a pipeline needs them.\n\noptions:\n"
    "  --keep-runs N   also keep every task of the N most recent runs (default 1)\n"
    "  --dry-run       only report what would be removed\n";

int cmd_gc(int argc, char **argv)
{
    static const struct option opts[] = {
        {"keep-runs", required_argument, NULL, 'r'},
        {"dry-run", no_argument, NULL, 'n'},
        {"store", required_argument, NULL, 'S'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *dir = NULL;
    struct gp_store_gc_opts g = {.keep_recent_runs = 1};
    optind = 0;
    int c;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 'r')
            g.keep_recent_runs = atoi(optarg);
        else if (c == 'n')
            g.dry_run = 1;
        else if (c == 'S')
            dir = optarg;
        else if (c == 'h')
            return gp_cli_usage(stdout, "gc", gc_text), 0;
        else
            return gp_cli_usage(stderr, "gc", gc_text), 2;
    }
    struct gp_plugins *reg = NULL;
    struct gp_plan **plans = calloc((size_t)argc + 1, sizeof *plans);
    const char **keys = NULL;
    size_t n_keys = 0, n_plans = 0;
    int rc = 2;
    if (!plans) return gp_cli_fail("out of memory");
    if (optind < argc && !(reg = gp_cli_registry())) goto out;
    for (int i = optind; i < argc; i++) {
        if (!(plans[n_plans] = gp_cli_plan(argv[i], reg, NULL))) goto out;
        n_keys += gp_plan_task_count(plans[n_plans++]);
    }
    keys = calloc(n_keys + 1, sizeof *keys);
    if (!keys) goto out;
    n_keys = 0;
    for (size_t p = 0; p < n_plans; p++)
        for (size_t t = 0; t < gp_plan_task_count(plans[p]); t++)
            keys[n_keys++] = gp_plan_task(plans[p], t)->key;
    g.keep_keys = keys;
    g.n_keep_keys = n_keys;
    struct gp_store *s = gp_cli_store(dir, GP_STORE_WRITE);
    if (!s) goto out;
    struct gp_store_gc_report rep = {0};
    struct gp_store_err err = {{0}};
    int grc = gp_store_gc(s, &g, print_collected, &g.dry_run, &rep, &err);
    gp_store_close(s);
    if (grc != GP_OK) {
        rc = gp_cli_fail("%s", err.msg);
        goto out;
    }
    printf("gc: %s %zu object%s (%.1f MiB); %zu task%s no longer cached\n",
           g.dry_run ? "would remove" : "removed", rep.n_objects, rep.n_objects == 1 ? "" : "s",
           (double)rep.bytes / (1024.0 * 1024.0), rep.n_tasks, rep.n_tasks == 1 ? "" : "s");
    rc = 0;
out:
    for (size_t p = 0; p < n_plans; p++) gp_plan_destroy(plans[p]);
    free(plans);
    free(keys);
    gp_plugins_close(reg);
    return rc;
}

static const char store_text[] =
    "rebuild: drop the projection tables and replay every event into them (they must come out\n"
    "identical; the digest before and after is printed).\n"
    "init: create the store if there is none (a run creates it too). An empty (0-byte) store.db\n"
    "is refused by every command, since its history is lost; `init --force` replaces it by a\n"
    "new empty store. A store that holds events is never replaced.\n\n"
    "options:\n"
    "  --force         with init: replace a 0-byte store.db\n";

static int store_rebuild(struct gp_store *s)
{
    char before[65], after[65];
    int64_t n = 0;
    struct gp_store_err err = {{0}};
    int rc = gp_store_projection_digest(s, before, &err);
    if (rc == GP_OK) rc = gp_store_rebuild(s, &n, &err);
    if (rc == GP_OK) rc = gp_store_projection_digest(s, after, &err);
    if (rc != GP_OK) return gp_cli_fail("%s", err.msg);
    printf("store rebuild: replayed %lld events\n  projections before %s\n  projections after  "
           "%s\n%s\n",
           (long long)n, before, after,
           strcmp(before, after) ? "the projections differed from a replay of the events: they "
                                   "are now rebuilt from the log"
                                 : "identical");
    return 0;
}

static int count_row(void *ctx, const struct gp_store_row *row)
{
    if (row->n == 1) *(long long *)ctx = (long long)row->ival[0];
    return 0;
}

static int store_init(struct gp_store *s)
{
    long long n = 0;
    struct gp_store_err err = {{0}};
    if (gp_store_query_rows(s, "SELECT count(*) FROM events", NULL, count_row, &n, &err) != GP_OK)
        return gp_cli_fail("%s", err.msg);
    printf("store init: %s (schema version %d, %lld event%s)\n", gp_store_dir(s),
           gp_store_schema_version(s), n, n == 1 ? "" : "s");
    return 0;
}

int cmd_store(int argc, char **argv)
{
    static const struct option opts[] = {
        {"force", no_argument, NULL, 'f'},
        {"store", required_argument, NULL, 'S'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *dir = NULL;
    int force = 0;
    optind = 0;
    int c;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 'S')
            dir = optarg;
        else if (c == 'f')
            force = 1;
        else if (c == 'h')
            return gp_cli_usage(stdout, "store", store_text), 0;
        else
            return gp_cli_usage(stderr, "store", store_text), 2;
    }
    if (optind != argc - 1) return gp_cli_usage(stderr, "store", store_text), 2;
    int init = !strcmp(argv[optind], "init");
    if ((!init && strcmp(argv[optind], "rebuild")) || (force && !init))
        return gp_cli_usage(stderr, "store", store_text), 2;
    struct gp_store *s = gp_cli_store(dir, GP_STORE_WRITE | (force ? GP_STORE_INIT_EMPTY : 0));
    if (!s) return 2;
    int rc = init ? store_init(s) : store_rebuild(s);
    gp_store_close(s);
    return rc;
}
