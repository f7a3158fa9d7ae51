/* cmd_run.c: `granpipe run` (run or resume a pipeline) and `granpipe plan` (what would run). */
#include "cli.h"
#include "gp_exec.h"

#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

struct run_args {
    const char *file;
    const char *store;
    const char **sets;
    size_t n_sets;
    int cores;
    int keep_going, wait, deep;
    enum gp_exec_executor executor;
    int executor_given; /* 1: --executor, 2: $GRANPIPE_EXECUTOR; 0: the file's or local */
    struct gp_exec_slurm slurm;
};

static const char run_options[] =
    "options:\n"
    "  -j, --jobs N      use up to N cores (default: all); a task takes resources.threads\n"
    "  --set K=V         override a sweep variable (c_bar=[0.1,0.2]) or a parameter\n"
    "                    (mix.R_d=2); repeatable\n"
    "  -k, --keep-going  after a failure, go on with independent tasks\n"
    "  --wait            wait for another run on the same store instead of refusing\n"
    "  --verify-cache    re-hash cached artifacts before reusing them; first check the\n"
    "                    rest of the store as 'verify --quick --repair' does\n"
    "  --executor E      local or slurm: one Slurm job array per node (docs/slurm.md);\n"
    "                    default: $GRANPIPE_EXECUTOR, else the file's `executor:`, else\n"
    "                    local; with slurm:\n"
    "  --partition P, --account A, --time T, --mem M, --cpus-per-task N\n"
    "                    sbatch options for every job, over the nodes' resources (default\n"
    "                    --time: resources.time, else resources.timeout plus a minute;\n"
    "                    --cpus-per-task: resources.cpus, else resources.threads)\n"
    "  --throttle N      at most N elements of each array at once (%N)\n"
    "  --no-requeue      Slurm never requeues a job itself (the default; --requeue allows\n"
    "                    it); granpipe resubmits after NODE_FAIL, PREEMPTED or a vanished job\n"
    "  --resubmit N      at most N such resubmissions per task (default 2)\n";

static const char plan_options[] =
    "options:\n"
    "  --set K=V         as for 'granpipe run'\n"
    "  -v, --verbose     list every task, not only those that would run\n"
    "Ends with the tasks per stage (to run, cached) and an estimate of what the tasks that\n"
    "run will take: each from the stored wall time of the succeeded task of the same stage\n"
    "nearest in parameters (summed relative differences at most 1.5; over all its attempts\n"
    "where the stage reports it as metric wall_s; 'no estimate' without such a task); the time\n"
    "on N cores (all of this machine's) is task time x threads / N, at least the longest.\n";

/* Parse the options shared by run and plan; returns -1 after printing help (rc in *rc). */
static const struct option run_opts[] = {
    {"jobs", required_argument, NULL, 'j'},
    {"set", required_argument, NULL, 's'},
    {"keep-going", no_argument, NULL, 'k'},
    {"wait", no_argument, NULL, 'w'},
    {"verify-cache", no_argument, NULL, 'V'},
    {"store", required_argument, NULL, 'S'},
    {"verbose", no_argument, NULL, 'v'},
    {"help", no_argument, NULL, 'h'},
    {"executor", required_argument, NULL, 'E'},
    {"partition", required_argument, NULL, 'P'},
    {"account", required_argument, NULL, 'A'},
    {"time", required_argument, NULL, 'T'},
    {"mem", required_argument, NULL, 'M'},
    {"cpus-per-task", required_argument, NULL, 'C'},
    {"throttle", required_argument, NULL, 'R'},
    {"no-requeue", no_argument, NULL, 'n'},
    {"requeue", no_argument, NULL, 'q'},
    {"resubmit", required_argument, NULL, 'B'},
    {NULL, 0, NULL, 0},
};

/* parse's first step: the defaults (all cores, the executor of $GRANPIPE_EXECUTOR). */
static void run_args_init(struct run_args *a, int argc)
{
    a->sets = calloc((size_t)argc + 1, sizeof *a->sets);
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    a->cores = ncpu > 0 ? (int)ncpu : 1;
    a->slurm.max_resubmit = -1;
    const char *env_exec = getenv("GRANPIPE_EXECUTOR");
    if (env_exec && (!strcmp(env_exec, "slurm") || !strcmp(env_exec, "local"))) {
        a->executor = strcmp(env_exec, "slurm") ? GP_EXEC_LOCAL : GP_EXEC_SLURM;
        a->executor_given = 2;
    }
}

/* --cpus-per-task (C), --throttle (R), --resubmit (B): a count. 0, or -1 with *rc. */
static int parse_slurm_count(int c, const char *arg, struct gp_exec_slurm *sl, int *rc)
{
    char *end;
    long v = strtol(arg, &end, 10);
    if (*end || v < 0 || v > 100000 || (c == 'C' && v < 1)) {
        *rc = gp_cli_fail("--%s takes a number, not '%s'",
                          c == 'C'   ? "cpus-per-task"
                          : c == 'R' ? "throttle"
                                     : "resubmit",
                          arg);
        return -1;
    }
    if (c == 'C') sl->cpus_per_task = (int)v;
    if (c == 'R') sl->throttle = (int)v;
    if (c == 'B') sl->max_resubmit = (int)v;
    return 0;
}

/* The executor's options (--executor and the Slurm ones): 0 taken, -1 refused (*rc set), 1 not
 * one of them. */
static int parse_executor_option(int c, const char *arg, struct run_args *a, int *rc)
{
    switch (c) {
    case 'E':
        if (!strcmp(arg, "local") || !strcmp(arg, "slurm")) {
            a->executor = strcmp(arg, "slurm") ? GP_EXEC_LOCAL : GP_EXEC_SLURM;
            a->executor_given = 1;
            return 0;
        }
        *rc = gp_cli_fail("--executor is 'local' or 'slurm', not '%s'", arg);
        return -1;
    case 'P':
        a->slurm.partition = arg;
        return 0;
    case 'A':
        a->slurm.account = arg;
        return 0;
    case 'T':
        a->slurm.time = arg;
        return 0;
    case 'M':
        a->slurm.mem = arg;
        return 0;
    case 'n':
        a->slurm.requeue = 0;
        return 0;
    case 'q':
        a->slurm.requeue = 1;
        return 0;
    case 'C':
    case 'R':
    case 'B':
        return parse_slurm_count(c, arg, &a->slurm, rc);
    }
    return 1;
}

/* The options of the run itself: 0 taken, -1 refused (*rc set), 1 not one of them. */
static int parse_run_option(int c, const char *arg, struct run_args *a, int *verbose, int *rc)
{
    switch (c) {
    case 'j': {
        char *end;
        long v = strtol(arg, &end, 10);
        if (*end || v < 1 || v > 4096) {
            *rc = gp_cli_fail("-j takes a number of cores from 1 to 4096, not '%s'", arg);
            return -1;
        }
        a->cores = (int)v;
        return 0;
    }
    case 's':
        a->sets[a->n_sets++] = arg;
        return 0;
    case 'k':
        a->keep_going = 1;
        return 0;
    case 'w':
        a->wait = 1;
        return 0;
    case 'V':
        a->deep = 1;
        return 0;
    case 'S':
        a->store = arg;
        return 0;
    case 'v':
        *verbose = 1;
        return 0;
    }
    return 1;
}

static int parse(int argc, char **argv, struct run_args *a, int *verbose, int *rc)
{
    const int is_run = strcmp(argv[0], "run") == 0;
    const char *options = is_run ? run_options : plan_options;
    run_args_init(a, argc);
    optind = 0;
    int c;
    while ((c = getopt_long(argc, argv, is_run ? "j:kh" : "vh", run_opts, NULL)) != -1) {
        int st = parse_run_option(c, optarg, a, verbose, rc);
        if (st > 0) st = parse_executor_option(c, optarg, a, rc);
        if (st < 0) return -1;
        if (st == 0) continue;
        gp_cli_usage(c == 'h' ? stdout : stderr, argv[0], options);
        *rc = c == 'h' ? 0 : 2;
        return -1;
    }
    if (optind != argc - 1) {
        gp_cli_usage(stderr, argv[0], options);
        *rc = 2;
        return -1;
    }
    a->file = argv[optind];
    return 0;
}

/* A number of seconds >= 0 from environment variable name into *out; unset keeps *out, a value
 * that is not such a number keeps it too, with a warning. */
static void env_seconds(const char *name, double *out)
{
    const char *v = getenv(name);
    if (!v) return;
    char *end;
    double x = strtod(v, &end);
    if (end == v || *end || !(x >= 0)) {
        fprintf(stderr, "granpipe: warning: %s='%s' is not a number of seconds; using %g\n", name,
                v, *out);
        return;
    }
    *out = x;
}

static void print_repaired(void *ctx, const struct gp_store_problem *p)
{
    size_t *n_left = ctx;
    if (p->kind == GP_STORE_PROBLEM_ORPHAN) return;
    *n_left += !p->repaired;
    fprintf(stderr, "granpipe: verify-cache: %s\n", p->message);
}

/* --verify-cache, before the run: the whole store as `verify --quick --repair` checks it, so a
 * damaged artifact of a task outside this pipeline is removed too (its task runs again when a
 * pipeline needs it) and `granpipe verify` finds the store clean afterwards; the run then
 * re-hashes the artifacts it reuses in full. Returns 0, or 2 after a message. */
static int verify_store(struct gp_store *s)
{
    size_t n = 0, n_left = 0;
    struct gp_store_err err = {{0}};
    if (gp_store_verify(s, GP_STORE_VERIFY_QUICK | GP_STORE_VERIFY_REPAIR, print_repaired, &n_left,
                        &n, &err) != GP_OK)
        return gp_cli_fail("verify-cache: %s", err.msg);
    if (n_left)
        return gp_cli_fail("verify-cache: %zu problem%s of the store could not be repaired; see "
                           "'granpipe verify'",
                           n_left, n_left == 1 ? "" : "s");
    return 0;
}

int cmd_run(int argc, char **argv)
{
    struct run_args a = {0};
    int verbose = 0, rc = 2;
    if (parse(argc, argv, &a, &verbose, &rc) != 0) {
        free(a.sets);
        return rc;
    }
    struct gp_plugins *reg = gp_cli_registry();
    struct gp_plan *plan = reg ? gp_cli_plan(a.file, reg, a.sets) : NULL;
    struct gp_store *store =
        plan ? gp_cli_store(a.store, GP_STORE_WRITE | (a.wait ? GP_STORE_WAIT : 0)) : NULL;
    if (store && a.deep && (rc = verify_store(store)) != 0) {
        gp_store_close(store);
        store = NULL;
    }
    if (store) {
        struct gp_exec_options opt = {
            .cores = a.cores,
            .keep_going = a.keep_going,
            .deep_verify = a.deep,
            .tty = gp_cli_tty(),
            .out = stderr,
            .kill_grace_s = 10.0,
            .argc = argc,
            .argv = argv,
        };
        env_seconds("GRANPIPE_KILL_GRACE", &opt.kill_grace_s);
        /* tuning for tests and slow file systems (docs/slurm.md) */
        const char *poll = getenv("GRANPIPE_SLURM_POLL");
        if (poll) sscanf(poll, "%lf,%lf", &a.slurm.poll_min_s, &a.slurm.poll_max_s);
        env_seconds("GRANPIPE_SLURM_GRACE", &a.slurm.grace_s);
        /* --executor > $GRANPIPE_EXECUTOR > the file's `executor:` > local */
        if (!a.executor_given)
            a.executor = gp_plan_executor(plan)->type == GP_PLAN_EXECUTOR_SLURM ? GP_EXEC_SLURM
                                                                                : GP_EXEC_LOCAL;
        opt.executor = a.executor;
        opt.slurm = &a.slurm;
        rc = gp_exec_run(plan, store, &opt, NULL);
    }
    gp_store_close(store);
    gp_plan_destroy(plan);
    gp_plugins_close(reg);
    free(a.sets);
    return rc;
}

struct diff_print {
    int shown;
};

static void print_diff(void *ctx, const char *path, const char *x, const char *y)
{
    struct diff_print *d = ctx;
    if (d->shown++ < 6)
        printf("      %s: %s (cached) -> %s\n", path, x ? x : "(absent)", y ? y : "(absent)");
}

/* For a task that must run because its key is new: which fields differ from the closest cached
 * task of the same stage. */
static void explain_new(struct gp_store *s, const struct gp_plan_task *t)
{
    char *key = NULL, *pre = NULL, *mine = gp_plan_task_preimage(t);
    size_t n_diff = 0;
    if (!mine ||
        gp_store_closest(s, t->desc->name, mine, NULL, &key, &pre, &n_diff, NULL) != GP_OK) {
        printf("      no cached task of stage '%s' yet\n", t->desc->name);
        free(mine);
        return;
    }
    printf("      closest cached: %.12s (%zu field%s differ)\n", key, n_diff,
           n_diff == 1 ? "" : "s");
    struct diff_print d = {0};
    gp_store_preimage_diff(pre, mine, print_diff, &d);
    free(mine);
    free(key);
    free(pre);
}

/* The other points that name t (equal parameters: one task, run once), at most five. */
static void print_shared_labels(const struct gp_plan_task *t)
{
    if (t->n_labels < 2) return;
    printf("      also named");
    for (size_t k = 1; k < t->n_labels && k <= 5; k++)
        printf("%s %s", k > 1 ? "," : "", t->labels[k]);
    printf("%s (equal parameters: one task, run once)\n", t->n_labels > 6 ? ", ..." : "");
}

/* A stored succeeded task of a stage, with its wall time and parameters (the params view). */
struct est_cand {
    char key[65];
    double wall_s;
    json_t *params; /* {name: value} */
};

struct est_stage {
    const char *stage;
    size_t tasks, to_run, estimated, n_cands;
    double wall_s, core_s; /* estimated task wall time and core time of what runs */
    struct est_cand *cands;
    int loaded;
};

static int cand_row(void *ctx, const struct gp_store_row *row)
{
    struct est_stage *e = ctx;
    if (row->n < 4 || !row->text[0] || !row->text[2]) return 0;
    struct est_cand *c = e->n_cands ? &e->cands[e->n_cands - 1] : NULL;
    if (!c || strcmp(c->key, row->text[0])) {
        struct est_cand *v = realloc(e->cands, (e->n_cands + 1) * sizeof *v);
        if (!v) return 1;
        e->cands = v;
        c = &e->cands[e->n_cands++];
        snprintf(c->key, sizeof c->key, "%s", row->text[0]);
        c->wall_s = row->rval[1];
        c->params = json_object();
    }
    json_t *val = row->type[3] == GP_STORE_INT    ? json_integer(row->ival[3])
                  : row->type[3] == GP_STORE_REAL ? json_real(row->rval[3])
                  : row->text[3]                  ? json_string(row->text[3])
                                                  : json_null();
    json_object_set_new(c->params, row->text[2], val);
    return 0;
}

/* The most recent 200 succeeded tasks of e->stage that recorded a wall time: the task's own
 * `wall_s` metric where it reports one (a stage that resumes from its scratch directory counts
 * every attempt there; the store's wall_s is the last attempt's), else the store's. */
static int load_cands(struct gp_store *s, struct est_stage *e)
{
    e->loaded = 1;
    char *q = gp_cli_sql_quote(e->stage);
    if (!q) return -1;
    char sql[1024];
    snprintf(sql, sizeof sql,
             "WITH c AS (SELECT key, " GP_SQL_TASK_WALL " AS wall_s, last_seq FROM tasks t WHERE "
             "stage = %s AND status = 'succeeded' AND wall_s > 0 ORDER BY last_seq DESC LIMIT "
             "200) SELECT c.key, c.wall_s, p.name, p.value FROM c JOIN params p ON p.key = c.key "
             "ORDER BY c.last_seq DESC, c.key",
             q);
    free(q);
    struct gp_store_err err = {{0}};
    return gp_store_query_rows(s, sql, NULL, cand_row, e, &err) == GP_OK ? 0 : -1;
}

/* How far apart two parameter values are: relative difference of numbers (0..2), 0 or 1 for
 * anything else. */
static double param_distance(const json_t *a, const json_t *b)
{
    if (!a || !b) return 1.0;
    if (json_is_number(a) && json_is_number(b)) {
        double x = json_number_value(a), y = json_number_value(b);
        double m = fabs(x) > fabs(y) ? fabs(x) : fabs(y);
        return m > 0 ? fabs(x - y) / m : 0.0;
    }
    if (json_is_boolean(a) && json_is_boolean(b)) return json_equal(a, b) ? 0.0 : 1.0;
    const char *sa = json_is_string(a) ? json_string_value(a) : NULL;
    char *da = sa ? NULL : json_dumps(a, JSON_COMPACT | JSON_ENCODE_ANY);
    const char *sb = json_is_string(b) ? json_string_value(b) : NULL;
    char *db = sb ? NULL : json_dumps(b, JSON_COMPACT | JSON_ENCODE_ANY);
    double d = strcmp(sa ? sa : da ? da : "", sb ? sb : db ? db : "") ? 1.0 : 0.0;
    free(da);
    free(db);
    return d;
}

/* How far (summed parameter distance) a stored task may be from the task it estimates: a
 * sweep's neighbours are well within it, another preset of the stage (a quick heap for a paper
 * heap: W, T, q, duration, ... all differ) far outside. */
#define GP_PLAN_SIMILAR 1.5

/* The wall time of the stored task of the same stage nearest in parameters (summed distance
 * over the task's parameters; ties: the most recent), or -1 when there is none within
 * GP_PLAN_SIMILAR. */
static double nearest_wall(const struct est_stage *e, const struct gp_plan_task *t)
{
    char *ptext = gp_plan_task_params(t);
    json_t *params = ptext ? json_loads(ptext, 0, NULL) : NULL;
    free(ptext);
    double best = -1, best_d = HUGE_VAL;
    for (size_t i = 0; params && i < e->n_cands; i++) {
        double d = 0;
        const char *name;
        json_t *spec;
        json_object_foreach(params, name, spec)
        {
            json_t *mine = json_object_get(spec, "value");
            const json_t *theirs = json_object_get(e->cands[i].params, name);
            /* the params view gives bools as integers */
            if (json_is_boolean(mine) && json_is_integer(theirs))
                d += (json_is_true(mine) ? 1 : 0) != json_integer_value(theirs);
            else
                d += param_distance(mine, theirs);
        }
        if (d < best_d) best_d = d, best = e->cands[i].wall_s;
    }
    json_decref(params);
    return best_d <= GP_PLAN_SIMILAR ? best : -1;
}

static void human_duration(double s, char *buf, size_t size)
{
    if (s < 60)
        snprintf(buf, size, "%.1f s", s);
    else if (s < 3600)
        snprintf(buf, size, "%.1f min", s / 60);
    else if (s < 86400 * 2)
        snprintf(buf, size, "%.1f h", s / 3600);
    else
        snprintf(buf, size, "%.1f d", s / 86400);
}

/* The end of `plan`: tasks per stage (to run, cached) and what the tasks that run will take,
 * from the stored wall time of the nearest task of the same stage. */
static void print_stage_counts(const struct gp_plan *plan, struct gp_store *store,
                               const enum gp_exec_reason *why, int cores)
{
    size_t n = gp_plan_task_count(plan), ns = 0;
    struct est_stage *st = calloc(n + 1, sizeof *st);
    if (!st) return;
    for (size_t i = 0; i < n; i++) {
        const struct gp_plan_task *t = gp_plan_task(plan, i);
        size_t k = 0;
        while (k < ns && strcmp(st[k].stage, t->desc->name)) k++;
        if (k == ns) st[ns++].stage = t->desc->name;
        struct est_stage *e = &st[k];
        e->tasks++;
        if (why[i] == GP_EXEC_CACHED) continue;
        e->to_run++;
        if (!store) continue;
        if (!e->loaded && load_cands(store, e) != 0) e->n_cands = 0;
        double w = nearest_wall(e, t);
        if (w < 0) continue;
        e->estimated++;
        e->wall_s += w;
        e->core_s += w * (t->threads > 0 ? t->threads : 1);
    }
    double total = 0, core = 0, longest = 0;
    size_t unknown = 0, to_run = 0;
    printf("\nper stage:  %-20s %6s %6s %6s  %s\n", "stage", "tasks", "run", "cached",
           "estimated task time of what runs");
    for (size_t k = 0; k < ns; k++) {
        const struct est_stage *e = &st[k];
        char d[32] = "";
        if (e->to_run == 0)
            snprintf(d, sizeof d, "-");
        else if (e->estimated == 0)
            snprintf(d, sizeof d, "no estimate");
        else
            human_duration(e->wall_s, d, sizeof d);
        printf("            %-20s %6zu %6zu %6zu  %s", e->stage, e->tasks, e->to_run,
               e->tasks - e->to_run, d);
        if (e->estimated && e->estimated < e->to_run)
            printf(" (%zu of %zu tasks; no similar stored task for the others)", e->estimated,
                   e->to_run);
        else if (e->estimated)
            printf(" (nearest stored task of the stage)");
        printf("\n");
        total += e->wall_s;
        core += e->core_s;
        unknown += e->to_run - e->estimated;
        to_run += e->to_run;
        if (e->estimated && e->wall_s / (double)e->estimated > longest)
            longest = e->wall_s / (double)e->estimated;
    }
    if (to_run == 0) {
        printf("estimated cost: nothing to run\n");
    } else if (to_run == unknown) {
        printf("estimated cost: no estimate (no similar task of %s stage%s has run in this "
               "store yet)\n",
               ns == 1 ? "this" : "these", ns == 1 ? "" : "s");
    } else {
        char a[32], b[32];
        human_duration(total, a, sizeof a);
        double span = core / (cores > 0 ? cores : 1);
        human_duration(span > longest ? span : longest, b, sizeof b);
        printf("estimated cost: %s of task time, about %s on %d core%s", a, b, cores,
               cores == 1 ? "" : "s");
        if (unknown) printf(", plus %zu task%s with no estimate", unknown, unknown == 1 ? "" : "s");
        printf("\n");
    }
    for (size_t k = 0; k < ns; k++) {
        for (size_t i = 0; i < st[k].n_cands; i++) json_decref(st[k].cands[i].params);
        free(st[k].cands);
    }
    free(st);
}

int cmd_plan(int argc, char **argv)
{
    struct run_args a = {0};
    int verbose = 0, rc = 2;
    if (parse(argc, argv, &a, &verbose, &rc) != 0) {
        free(a.sets);
        return rc;
    }
    struct gp_plugins *reg = gp_cli_registry();
    struct gp_plan *plan = reg ? gp_cli_plan(a.file, reg, a.sets) : NULL;
    if (!plan) goto out;
    size_t n = gp_plan_task_count(plan);
    printf("pipeline '%s' (%s): %zu task%s in %zu node%s\n", gp_plan_name(plan), gp_plan_path(plan),
           n, n == 1 ? "" : "s", gp_plan_node_count(plan),
           gp_plan_node_count(plan) == 1 ? "" : "s");
    struct gp_store *store = NULL;
    struct gp_store_err err = {{0}};
    int have_store = gp_store_open(a.store, GP_STORE_READ_ONLY, &store, &err) == GP_OK;
    enum gp_exec_reason *why = calloc(n ? n : 1, sizeof *why);
    if (!why) {
        rc = gp_cli_fail("out of memory");
        goto out_store;
    }
    if (have_store && gp_exec_classify(plan, store, 0, why, &err) != GP_OK) {
        rc = gp_cli_fail("%s", err.msg);
        goto out_store;
    }
    size_t n_cached = 0, explained = 0;
    for (size_t i = 0; i < n; i++) {
        const struct gp_plan_task *t = gp_plan_task(plan, i);
        if (!have_store) why[i] = GP_EXEC_NEW;
        if (why[i] == GP_EXEC_CACHED) {
            n_cached++;
            if (verbose) {
                printf("  cached  %-40s %.12s\n", t->label, t->key);
                print_shared_labels(t);
            }
            continue;
        }
        printf("  run     %-40s %.12s  %s\n", t->label, t->key, gp_exec_reason_text(why[i]));
        print_shared_labels(t);
        if (why[i] == GP_EXEC_NEW && have_store && explained++ < 20) explain_new(store, t);
    }
    printf("%zu to run, %zu cached%s\n", n - n_cached, n_cached,
           have_store ? "" : " (no store yet: everything runs)");
    print_stage_counts(plan, have_store ? store : NULL, why, a.cores);
    rc = 0;
out_store:
    free(why);
    gp_store_close(store);
out:
    gp_plan_destroy(plan);
    gp_plugins_close(reg);
    free(a.sets);
    return rc;
}
