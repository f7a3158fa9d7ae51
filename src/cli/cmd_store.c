/* cmd_store.c: `granpipe verify`, `granpipe gc`, `granpipe store rebuild` and `granpipe store
 * init`. */
#include "cli.h"

#include <getopt.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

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

/* What gc removes, as the dry run lists it and the confirmation counts it. */
struct gc_item {
    char sha[65];
    uint64_t size;
    char *label, *stage, *port;
    size_t n_tasks;
};

struct gc_list {
    struct gc_item *v;
    size_t n, cap;
    int oom;
};

static void collect_victim(void *ctx, const struct gp_store_gc_victim *gv)
{
    struct gc_list *l = ctx;
    if (l->n == l->cap) {
        size_t cap = l->cap ? 2 * l->cap : 64;
        struct gc_item *v = realloc(l->v, cap * sizeof *v);
        if (!v) {
            l->oom = 1;
            return;
        }
        l->v = v;
        l->cap = cap;
    }
    struct gc_item *x = &l->v[l->n++];
    memcpy(x->sha, gv->sha256, 65);
    x->size = gv->size;
    x->label = gv->label ? strdup(gv->label) : NULL;
    x->stage = gv->stage ? strdup(gv->stage) : NULL;
    x->port = gv->port ? strdup(gv->port) : NULL;
    x->n_tasks = gv->n_tasks;
}

static void gc_list_free(struct gc_list *l)
{
    for (size_t i = 0; i < l->n; i++) {
        free(l->v[i].label);
        free(l->v[i].stage);
        free(l->v[i].port);
    }
    free(l->v);
}

static void human_size(uint64_t b, char *buf, size_t size)
{
    if (b < 1024)
        snprintf(buf, size, "%llu B", (unsigned long long)b);
    else if (b < 1024 * 1024)
        snprintf(buf, size, "%.1f KiB", (double)b / 1024.0);
    else if (b < 1024ull * 1024 * 1024)
        snprintf(buf, size, "%.1f MiB", (double)b / (1024.0 * 1024.0));
    else
        snprintf(buf, size, "%.2f GiB", (double)b / (1024.0 * 1024.0 * 1024.0));
}

static void print_item(FILE *out, const char *verb, const struct gc_item *x)
{
    char sz[32];
    human_size(x->size, sz, sizeof sz);
    fprintf(out, "%s %10s  ", verb, sz);
    if (!x->label)
        fprintf(out, "(orphan: no task records it)");
    else {
        fprintf(out, "%s (%s, %s)", x->label, x->stage ? x->stage : "?", x->port ? x->port : "?");
        if (x->n_tasks > 1)
            fprintf(out, " and %zu other task%s", x->n_tasks - 1, x->n_tasks == 2 ? "" : "s");
    }
    fprintf(out, "  %.12s\n", x->sha);
}

/* Costly to recompute: a DEM trajectory (stage dem.*) or anything above the threshold. */
static int precious(const struct gc_item *x, uint64_t above)
{
    return (x->stage && !strncmp(x->stage, "dem.", 4)) || x->size > above;
}

/* "30d", "12h", "90m", "45s", "2w" or plain seconds into seconds; -1 if not a duration. */
static double parse_duration(const char *text)
{
    char *end;
    double v = strtod(text, &end);
    if (end == text || v < 0) return -1;
    double unit = !*end               ? 1
                  : !strcmp(end, "s") ? 1
                  : !strcmp(end, "m") ? 60
                  : !strcmp(end, "h") ? 3600
                  : !strcmp(end, "d") ? 86400
                  : !strcmp(end, "w") ? 7 * 86400
                                      : -1;
    return unit < 0 ? -1 : v * unit;
}

/* "10M", "500k", "2G" or plain bytes; (uint64_t)-1 if not a size. */
static uint64_t parse_size(const char *text)
{
    char *end;
    double v = strtod(text, &end);
    if (end == text || v < 0) return (uint64_t)-1;
    double unit = !*end                                    ? 1
                  : !strcmp(end, "k") || !strcmp(end, "K") ? 1024.0
                  : !strcmp(end, "M")                      ? 1024.0 * 1024
                  : !strcmp(end, "G")                      ? 1024.0 * 1024 * 1024
                                                           : -1;
    return unit < 0 ? (uint64_t)-1 : (uint64_t)(v * unit);
}

/* Ask on the terminal; 1 if the answer is "y" or "yes". */
static int confirm(size_t n, uint64_t bytes)
{
    char sz[32], line[64];
    human_size(bytes, sz, sizeof sz);
    fprintf(stderr, "remove %zu DEM or large artifact%s (%s)? they take long to recompute [y/N] ",
            n, n == 1 ? "" : "s", sz);
    fflush(stderr);
    if (!fgets(line, sizeof line, stdin)) return 0;
    line[strcspn(line, "\r\n")] = '\0';
    return !strcmp(line, "y") || !strcmp(line, "Y") || !strcmp(line, "yes");
}

static const char gc_text[] =
    "Removes stored artifacts that no kept task uses, and orphan files no task records. By\n"
    "default every task the store records as succeeded is kept (then only orphans go);\n"
    "narrow what is kept with the options below (together they keep the union). Each removal\n"
    "is recorded as an event; the tasks affected run again when a pipeline needs them.\n"
    "Removing a DEM artifact (stage dem.*) or one above --confirm-above asks on a terminal,\n"
    "and is refused elsewhere (stdin not a terminal) unless --yes is given.\n\noptions:\n"
    "  --keep FILE       keep only the tasks of this pipeline's plan (repeatable; a FILE\n"
    "                    argument without --keep is the same)\n"
    "  --older-than D    keep only the tasks used (run or reused) within D: 30d, 12h, 90m,\n"
    "                    45s, 2w, or seconds\n"
    "  --keep-runs N     keep only the tasks of the N most recent runs\n"
    "  --dry-run         list what would be removed (label, stage, port, size, hash)\n"
    "  -y, --yes         remove DEM and large artifacts without asking\n"
    "  --confirm-above SIZE\n"
    "                    what counts as large: 10M (default), 500k, 2G, or bytes\n";

int cmd_gc(int argc, char **argv)
{
    static const struct option opts[] = {
        {"keep", required_argument, NULL, 'K'},
        {"keep-runs", required_argument, NULL, 'r'},
        {"older-than", required_argument, NULL, 'o'},
        {"dry-run", no_argument, NULL, 'n'},
        {"yes", no_argument, NULL, 'y'},
        {"confirm-above", required_argument, NULL, 'c'},
        {"store", required_argument, NULL, 'S'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *dir = NULL;
    struct gp_store_gc_opts g = {0};
    const char **files = calloc((size_t)argc + 1, sizeof *files);
    size_t n_files = 0;
    int narrowed = 0, yes = 0;
    uint64_t above = 10u * 1024 * 1024;
    if (!files) return gp_cli_fail("out of memory");
    optind = 0;
    int c;
    while ((c = getopt_long(argc, argv, "hy", opts, NULL)) != -1) {
        char *end;
        double d;
        switch (c) {
        case 'K':
            files[n_files++] = optarg;
            break;
        case 'r':
            g.keep_recent_runs = (int)strtol(optarg, &end, 10);
            if (*end || g.keep_recent_runs < 1) {
                free(files);
                return gp_cli_fail("--keep-runs takes a number of runs (1 or more), not '%s'",
                                   optarg);
            }
            narrowed = 1;
            break;
        case 'o':
            if ((d = parse_duration(optarg)) < 0) {
                free(files);
                return gp_cli_fail("--older-than takes a duration such as 30d, 12h, 90m, 45s or "
                                   "2w, not '%s'",
                                   optarg);
            }
            g.keep_newer_than = (double)time(NULL) - d;
            if (g.keep_newer_than <= 0) g.keep_newer_than = 1e-9;
            narrowed = 1;
            break;
        case 'n':
            g.dry_run = 1;
            break;
        case 'y':
            yes = 1;
            break;
        case 'c':
            if ((above = parse_size(optarg)) == (uint64_t)-1) {
                free(files);
                return gp_cli_fail("--confirm-above takes a size such as 10M, 500k or 2G, not "
                                   "'%s'",
                                   optarg);
            }
            break;
        case 'S':
            dir = optarg;
            break;
        case 'h':
            free(files);
            return gp_cli_usage(stdout, "gc", gc_text), 0;
        default:
            free(files);
            return gp_cli_usage(stderr, "gc", gc_text), 2;
        }
    }
    for (int i = optind; i < argc; i++) files[n_files++] = argv[i];
    narrowed |= n_files > 0;
    g.keep_succeeded = !narrowed;
    struct gp_plugins *reg = NULL;
    struct gp_plan **plans = calloc(n_files + 1, sizeof *plans);
    const char **keys = NULL;
    size_t n_keys = 0, n_plans = 0;
    struct gc_list list = {0};
    struct gp_store *s = NULL;
    int rc = 2;
    if (!plans) goto out;
    if (n_files && !(reg = gp_cli_registry())) goto out;
    for (size_t i = 0; i < n_files; i++) {
        if (!(plans[n_plans] = gp_cli_plan(files[i], reg, NULL))) goto out;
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
    if (!(s = gp_cli_store(dir, GP_STORE_WRITE))) goto out;
    /* first what would go (the same options on this locked handle give the same victims) */
    struct gp_store_gc_report rep = {0};
    struct gp_store_err err = {{0}};
    struct gp_store_gc_opts dry = g;
    dry.dry_run = 1;
    if (gp_store_gc(s, &dry, collect_victim, &list, &rep, &err) != GP_OK) {
        rc = gp_cli_fail("%s", err.msg);
        goto out;
    }
    if (list.oom) {
        rc = gp_cli_fail("out of memory");
        goto out;
    }
    size_t n_precious = 0;
    uint64_t precious_bytes = 0;
    for (size_t i = 0; i < list.n; i++)
        if (precious(&list.v[i], above)) n_precious++, precious_bytes += list.v[i].size;
    char total[32];
    human_size(rep.bytes, total, sizeof total);
    if (g.dry_run) {
        for (size_t i = 0; i < list.n; i++) print_item(stdout, "would remove", &list.v[i]);
        printf("gc: would remove %zu object%s (%s); %zu task%s no longer cached%s\n", rep.n_objects,
               rep.n_objects == 1 ? "" : "s", total, rep.n_tasks, rep.n_tasks == 1 ? "" : "s",
               n_precious && !yes ? "; DEM or large ones need --yes (or an answer on a terminal)"
                                  : "");
        rc = 0;
        goto out;
    }
    if (n_precious && !yes) {
        for (size_t i = 0, k = 0; i < list.n && k < 10; i++)
            if (precious(&list.v[i], above)) print_item(stderr, "  ", &list.v[i]), k++;
        if (n_precious > 10) fprintf(stderr, "  ... and %zu more\n", n_precious - 10);
        if (!isatty(STDIN_FILENO)) {
            char sz[32];
            human_size(precious_bytes, sz, sizeof sz);
            rc = gp_cli_fail("gc would remove %zu DEM or large artifact%s (%s, listed above), "
                             "which take long to recompute; nothing was removed. Check with "
                             "'granpipe gc --dry-run' and pass --yes to remove them",
                             n_precious, n_precious == 1 ? "" : "s", sz);
            goto out;
        }
        if (!confirm(n_precious, precious_bytes)) {
            fprintf(stderr, "gc: nothing was removed\n");
            rc = 1;
            goto out;
        }
    }
    struct gc_list done = {0};
    if (gp_store_gc(s, &g, collect_victim, &done, &rep, &err) != GP_OK) {
        gc_list_free(&done);
        rc = gp_cli_fail("%s", err.msg);
        goto out;
    }
    for (size_t i = 0; i < done.n; i++) print_item(stdout, "removed", &done.v[i]);
    gc_list_free(&done);
    human_size(rep.bytes, total, sizeof total);
    printf("gc: removed %zu object%s (%s); %zu task%s no longer cached\n", rep.n_objects,
           rep.n_objects == 1 ? "" : "s", total, rep.n_tasks, rep.n_tasks == 1 ? "" : "s");
    rc = 0;
out:
    gp_store_close(s);
    gc_list_free(&list);
    for (size_t p = 0; p < n_plans; p++) gp_plan_destroy(plans[p]);
    free(plans);
    free(keys);
    free(files);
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
