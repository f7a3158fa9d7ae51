/*
 * store_project.c: the one function that applies an event to the projection tables (p_*). It is
 * used for live appends and by gp_store_rebuild(), so both give the same tables. Every rule is
 * idempotent where events may repeat (task_planned) and lenient about missing fields (NULL).
 * Unknown kinds are ignored. Only database failures are errors.
 */
#include "store_int.h"

#include <stdlib.h>
#include <string.h>

struct ev {
    struct gp_store *s;
    int64_t seq;
    double time;
    const char *run_id;
    const char *key;
    json_t *p;
    struct gp_store_err *err;
};

static const char *jstr(const json_t *o, const char *k)
{
    return json_string_value(json_object_get(o, k));
}

static void bind_text(sqlite3_stmt *st, int i, const char *v)
{
    if (v)
        sqlite3_bind_text(st, i, v, -1, SQLITE_TRANSIENT);
    else
        sqlite3_bind_null(st, i);
}

static void bind_field(sqlite3_stmt *st, int i, const json_t *o, const char *k)
{
    gp__store_bind_json(st, i, json_object_get(o, k));
}

static enum gp_status run(struct ev *e, sqlite3_stmt *st, const char *what)
{
    int rc = sqlite3_step(st);
    sqlite3_reset(st);
    if (rc != SQLITE_DONE && rc != SQLITE_ROW) return gp__store_dbfail(e->s, e->err, rc, what);
    return GP_OK;
}

#define STMT(e, id, sql)                                                                           \
    sqlite3_stmt *st = gp__store_stmt((e)->s, id, sql, (e)->err);                                  \
    if (!st) return GP_ESTORE

static enum gp_status del_for_task(struct ev *e, enum gp_stmt_id id, const char *sql)
{
    STMT(e, id, sql);
    bind_text(st, 1, e->key);
    return run(e, st, "updating projections");
}

static enum gp_status ensure_task(struct ev *e)
{
    STMT(e, GP_ST_TASK_ENSURE,
         "INSERT INTO p_tasks(task_key, status, attempts, run_id, first_seq, first_time, last_seq, "
         "last_time) VALUES(?1, 'planned', 0, ?2, ?3, ?4, ?3, ?4) ON CONFLICT(task_key) DO UPDATE "
         "SET last_seq = excluded.last_seq, last_time = excluded.last_time, "
         "run_id = coalesce(excluded.run_id, p_tasks.run_id)");
    bind_text(st, 1, e->key);
    bind_text(st, 2, e->run_id);
    sqlite3_bind_int64(st, 3, e->seq);
    sqlite3_bind_double(st, 4, e->time);
    return run(e, st, "updating p_tasks");
}

/* A cache hit changes nothing about the task itself: make sure its row exists (a log replayed
 * from another store may start with one) without rewriting it. A no-op resume appends one such
 * event per task, so this must stay an index probe. */
static enum gp_status ensure_task_exists(struct ev *e)
{
    STMT(
        e, GP_ST_TASK_EXISTS,
        "INSERT INTO p_tasks(task_key, status, attempts, run_id, first_seq, first_time, last_seq, "
        "last_time) VALUES(?1, 'planned', 0, ?2, ?3, ?4, ?3, ?4) ON CONFLICT(task_key) DO NOTHING");
    bind_text(st, 1, e->key);
    bind_text(st, 2, e->run_id);
    sqlite3_bind_int64(st, 3, e->seq);
    sqlite3_bind_double(st, 4, e->time);
    return run(e, st, "updating p_tasks");
}

static enum gp_status run_task(struct ev *e, const char *outcome)
{
    if (!e->run_id) return GP_OK;
    STMT(e, GP_ST_RUN_TASK,
         "INSERT INTO p_run_tasks(run_id, task_key, outcome, seq) VALUES(?1, ?2, ?3, ?4) "
         "ON CONFLICT(run_id, task_key) DO UPDATE SET outcome = excluded.outcome, "
         "seq = excluded.seq WHERE excluded.outcome <> 'planned'");
    bind_text(st, 1, e->run_id);
    bind_text(st, 2, e->key);
    bind_text(st, 3, outcome);
    sqlite3_bind_int64(st, 4, e->seq);
    return run(e, st, "updating p_run_tasks");
}

static enum gp_status param(struct ev *e, const char *name, json_t *spec)
{
    STMT(e, GP_ST_INS_PARAM,
         "INSERT OR REPLACE INTO p_params(task_key, name, type, hashed, value_real, value_int, "
         "value_text) VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7)");
    json_t *v = json_is_object(spec) ? json_object_get(spec, "value") : spec;
    const char *type = json_is_object(spec) ? jstr(spec, "type") : NULL;
    json_t *hashed = json_is_object(spec) ? json_object_get(spec, "hashed") : NULL;
    bind_text(st, 1, e->key);
    bind_text(st, 2, name);
    bind_text(st, 3, type);
    if (json_is_boolean(hashed))
        sqlite3_bind_int(st, 4, json_is_true(hashed));
    else
        sqlite3_bind_null(st, 4);
    for (int i = 5; i <= 7; i++) sqlite3_bind_null(st, i);
    if (json_is_integer(v) && type && !strcmp(type, "double"))
        sqlite3_bind_double(st, 5, (double)json_integer_value(v));
    else if (json_is_integer(v))
        sqlite3_bind_int64(st, 6, (sqlite3_int64)json_integer_value(v));
    else if (json_is_real(v))
        sqlite3_bind_double(st, 5, json_real_value(v));
    else if (json_is_boolean(v))
        sqlite3_bind_int(st, 6, json_is_true(v));
    else if (v && !json_is_null(v))
        gp__store_bind_json(st, 7, v); /* strings as text, lists as JSON text */
    return run(e, st, "updating p_params");
}

/* One label that names the task (idempotent; NULL is ignored). */
static enum gp_status label(struct ev *e, const char *text)
{
    if (!text) return GP_OK;
    STMT(e, GP_ST_INS_LABEL, "INSERT OR IGNORE INTO p_labels(label, task_key) VALUES(?1, ?2)");
    bind_text(st, 1, text);
    bind_text(st, 2, e->key);
    return run(e, st, "updating p_labels");
}

static enum gp_status task_planned(struct ev *e)
{
    enum gp_status r;
    {
        STMT(e, GP_ST_TASK_PLANNED,
             "UPDATE p_tasks SET stage = coalesce(?2, stage), "
             "stage_version = coalesce(?3, stage_version), node = coalesce(?4, node), "
             "label = coalesce(?5, label), preimage = coalesce(?6, preimage) WHERE task_key = ?1");
        bind_text(st, 1, e->key);
        bind_text(st, 2, jstr(e->p, "stage"));
        bind_field(st, 3, e->p, "stage_version");
        bind_text(st, 4, jstr(e->p, "node"));
        bind_text(st, 5, jstr(e->p, "label"));
        json_t *pre = json_object_get(e->p, "preimage");
        if (pre) {
            char *text = gp__store_json_text(pre);
            if (!text) return gp__store_fail(e->err, GP_ENOMEM, "store: out of memory");
            sqlite3_bind_text(st, 6, text, -1, free);
        } else {
            sqlite3_bind_null(st, 6);
        }
        if ((r = run(e, st, "updating p_tasks")) != GP_OK) return r;
    }
    const char *name;
    json_t *v;
    json_t *params = json_object_get(e->p, "params");
    if (json_is_object(params)) {
        r = del_for_task(e, GP_ST_DEL_PARAMS, "DELETE FROM p_params WHERE task_key = ?1");
        if (r != GP_OK) return r;
        json_object_foreach(params, name, v)
        {
            if ((r = param(e, name, v)) != GP_OK) return r;
        }
    }
    json_t *sweep = json_object_get(e->p, "sweep");
    if (json_is_object(sweep)) {
        r = del_for_task(e, GP_ST_DEL_SWEEP, "DELETE FROM p_sweep WHERE task_key = ?1");
        if (r != GP_OK) return r;
        json_object_foreach(sweep, name, v)
        {
            STMT(e, GP_ST_INS_SWEEP,
                 "INSERT OR REPLACE INTO p_sweep(task_key, var, value) VALUES(?1, ?2, ?3)");
            bind_text(st, 1, e->key);
            bind_text(st, 2, name);
            gp__store_bind_json(st, 3, v);
            if ((r = run(e, st, "updating p_sweep")) != GP_OK) return r;
        }
    }
    if ((r = label(e, jstr(e->p, "label"))) != GP_OK) return r;
    size_t li;
    json_t *l;
    json_array_foreach(json_object_get(e->p, "labels"), li, l)
    {
        if ((r = label(e, json_string_value(l))) != GP_OK) return r;
    }
    json_t *inputs = json_object_get(e->p, "inputs");
    if (json_is_object(inputs)) {
        r = del_for_task(e, GP_ST_DEL_INPUTS, "DELETE FROM p_task_inputs WHERE task_key = ?1");
        if (r != GP_OK) return r;
        json_object_foreach(inputs, name, v)
        {
            size_t n = json_is_array(v) ? json_array_size(v) : 1;
            for (size_t i = 0; i < n; i++) {
                const char *up = json_string_value(json_is_array(v) ? json_array_get(v, i) : v);
                if (!up) continue;
                STMT(e, GP_ST_INS_INPUT,
                     "INSERT OR REPLACE INTO p_task_inputs(task_key, port, idx, input_key) "
                     "VALUES(?1, ?2, ?3, ?4)");
                bind_text(st, 1, e->key);
                bind_text(st, 2, name);
                sqlite3_bind_int64(st, 3, (sqlite3_int64)i);
                bind_text(st, 4, up);
                if ((r = run(e, st, "updating p_task_inputs")) != GP_OK) return r;
            }
        }
    }
    return GP_OK;
}

static enum gp_status task_started(struct ev *e)
{
    STMT(e, GP_ST_TASK_STARTED,
         "UPDATE p_tasks SET status = 'running', attempts = attempts + 1, host = ?2, pid = ?3, "
         "started_time = ?4, finished_time = NULL WHERE task_key = ?1");
    bind_text(st, 1, e->key);
    bind_text(st, 2, jstr(e->p, "host"));
    bind_field(st, 3, e->p, "pid");
    sqlite3_bind_double(st, 4, e->time);
    return run(e, st, "updating p_tasks");
}

static enum gp_status task_succeeded(struct ev *e)
{
    enum gp_status r;
    {
        STMT(e, GP_ST_TASK_SUCCEEDED,
             "UPDATE p_tasks SET status = 'succeeded', wall_s = ?2, finished_time = ?3, "
             "error_status = NULL, error = NULL, exit_code = NULL, signal = NULL, "
             "signal_name = NULL, timeout = NULL, log_tail = NULL, upstream = NULL "
             "WHERE task_key = ?1");
        bind_text(st, 1, e->key);
        bind_field(st, 2, e->p, "wall_s");
        sqlite3_bind_double(st, 3, e->time);
        if ((r = run(e, st, "updating p_tasks")) != GP_OK) return r;
    }
    r = del_for_task(e, GP_ST_DEL_ARTIFACTS, "DELETE FROM p_artifacts WHERE task_key = ?1");
    if (r != GP_OK) return r;
    size_t i;
    json_t *a;
    json_array_foreach(json_object_get(e->p, "artifacts"), i, a)
    {
        const char *port = jstr(a, "port"), *sha = jstr(a, "sha256");
        if (!port || !sha) continue;
        STMT(e, GP_ST_INS_ARTIFACT,
             "INSERT OR REPLACE INTO p_artifacts(task_key, port, sha256, size, format, collected) "
             "VALUES(?1, ?2, ?3, coalesce(?4, 0), ?5, 0)");
        bind_text(st, 1, e->key);
        bind_text(st, 2, port);
        bind_text(st, 3, sha);
        bind_field(st, 4, a, "size");
        bind_text(st, 5, jstr(a, "format"));
        if ((r = run(e, st, "updating p_artifacts")) != GP_OK) return r;
    }
    r = del_for_task(e, GP_ST_DEL_METRICS, "DELETE FROM p_metrics WHERE task_key = ?1");
    if (r != GP_OK) return r;
    json_array_foreach(json_object_get(e->p, "metrics"), i, a)
    {
        const char *name = jstr(a, "name");
        if (!name) continue;
        STMT(e, GP_ST_INS_METRIC,
             "INSERT OR REPLACE INTO p_metrics(task_key, name, value, unit) "
             "VALUES(?1, ?2, ?3, ?4)");
        bind_text(st, 1, e->key);
        bind_text(st, 2, name);
        json_t *v = json_object_get(a, "value");
        if (json_is_number(v))
            sqlite3_bind_double(st, 3, json_number_value(v));
        else
            sqlite3_bind_null(st, 3);
        bind_text(st, 4, jstr(a, "unit"));
        if ((r = run(e, st, "updating p_metrics")) != GP_OK) return r;
    }
    return GP_OK;
}

static enum gp_status task_failed(struct ev *e)
{
    STMT(e, GP_ST_TASK_FAILED,
         "UPDATE p_tasks SET status = 'failed', error_status = ?2, error = ?3, exit_code = ?4, "
         "signal = ?5, signal_name = ?6, timeout = ?7, log_tail = ?8, wall_s = ?9, "
         "finished_time = ?10 WHERE task_key = ?1");
    bind_text(st, 1, e->key);
    bind_text(st, 2, jstr(e->p, "status"));
    bind_text(st, 3, jstr(e->p, "error"));
    bind_field(st, 4, e->p, "exit_code");
    bind_field(st, 5, e->p, "signal");
    bind_text(st, 6, jstr(e->p, "signal_name"));
    bind_field(st, 7, e->p, "timeout");
    bind_text(st, 8, jstr(e->p, "log_tail"));
    bind_field(st, 9, e->p, "wall_s");
    sqlite3_bind_double(st, 10, e->time);
    return run(e, st, "updating p_tasks");
}

static enum gp_status task_skipped(struct ev *e)
{
    STMT(e, GP_ST_TASK_SKIPPED,
         "UPDATE p_tasks SET status = 'skipped', error = ?2, upstream = ?3, finished_time = ?4 "
         "WHERE task_key = ?1 AND status <> 'succeeded'");
    bind_text(st, 1, e->key);
    bind_text(st, 2, jstr(e->p, "reason"));
    bind_text(st, 3, jstr(e->p, "upstream"));
    sqlite3_bind_double(st, 4, e->time);
    return run(e, st, "updating p_tasks");
}

static enum gp_status task_interrupted(struct ev *e)
{
    STMT(e, GP_ST_TASK_INTERRUPTED,
         "UPDATE p_tasks SET status = 'interrupted', error = ?2, finished_time = ?3 "
         "WHERE task_key = ?1 AND status NOT IN ('succeeded', 'failed', 'skipped')");
    bind_text(st, 1, e->key);
    bind_text(st, 2, jstr(e->p, "reason"));
    sqlite3_bind_double(st, 3, e->time);
    return run(e, st, "updating p_tasks");
}

static enum gp_status task_cached(struct ev *e)
{
    return GP_OK; /* ensure_task + run_task did everything */
}

/* tasks_cached {"keys": [...]}: the cache hits of a run in one event (a no-op resume of 10^4
 * tasks appends three, not 10^4). It changes no task and adds no p_run_tasks rows: the run_tasks
 * view reads the keys from the event itself (schema v2). */
static enum gp_status tasks_cached(struct ev *e)
{
    (void)e;
    return GP_OK;
}

static enum gp_status run_started(struct ev *e)
{
    if (!e->run_id) return GP_OK;
    STMT(e, GP_ST_RUN_STARTED,
         "INSERT INTO p_runs(run_id, pipeline, file, argv, host, pid, granpipe, n_tasks, status, "
         "started, first_seq, last_seq) VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, 'running', ?9, "
         "?10, ?10) ON CONFLICT(run_id) DO UPDATE SET pipeline = excluded.pipeline, "
         "file = excluded.file, argv = excluded.argv, host = excluded.host, pid = excluded.pid, "
         "granpipe = excluded.granpipe, n_tasks = excluded.n_tasks, started = excluded.started, "
         "last_seq = excluded.last_seq");
    bind_text(st, 1, e->run_id);
    bind_text(st, 2, jstr(e->p, "pipeline"));
    bind_text(st, 3, jstr(e->p, "file"));
    bind_field(st, 4, e->p, "argv");
    bind_text(st, 5, jstr(e->p, "host"));
    bind_field(st, 6, e->p, "pid");
    bind_field(st, 7, e->p, "granpipe");
    bind_field(st, 8, e->p, "n_tasks");
    sqlite3_bind_double(st, 9, e->time);
    sqlite3_bind_int64(st, 10, e->seq);
    return run(e, st, "updating p_runs");
}

static enum gp_status run_finished(struct ev *e)
{
    if (!e->run_id) return GP_OK;
    STMT(e, GP_ST_RUN_FINISHED,
         "INSERT INTO p_runs(run_id, status, finished, wall_s, ran, cached, failed, skipped, "
         "first_seq, last_seq) VALUES(?1, coalesce(?2, 'finished'), ?3, ?4, ?5, ?6, ?7, ?8, ?9, "
         "?9) ON CONFLICT(run_id) DO UPDATE SET status = excluded.status, "
         "finished = excluded.finished, wall_s = excluded.wall_s, ran = excluded.ran, "
         "cached = excluded.cached, failed = excluded.failed, skipped = excluded.skipped, "
         "last_seq = excluded.last_seq");
    json_t *c = json_object_get(e->p, "counts");
    bind_text(st, 1, e->run_id);
    bind_text(st, 2, jstr(e->p, "status"));
    sqlite3_bind_double(st, 3, e->time);
    bind_field(st, 4, e->p, "wall_s");
    bind_field(st, 5, c, "ran");
    bind_field(st, 6, c, "cached");
    bind_field(st, 7, c, "failed");
    bind_field(st, 8, c, "skipped");
    sqlite3_bind_int64(st, 9, e->seq);
    return run(e, st, "updating p_runs");
}

/* run_interrupted (run_id: the dead run) {"reason", "by_run", "counts"}: a later coordinator,
 * holding the store's lock, found the run still `running`. Only a running run changes; its end is
 * the time of its last recorded task or run event. Rare: the statement is not cached. */
static enum gp_status run_interrupted(struct ev *e)
{
    if (!e->run_id) return GP_OK;
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(
        e->s->db,
        "UPDATE p_runs SET status = 'interrupted', ran = ?2, cached = ?3, failed = ?4, "
        "skipped = ?5, last_seq = ?6, finished = (SELECT time FROM events WHERE seq = "
        "max(p_runs.last_seq, coalesce((SELECT max(seq) FROM p_run_tasks WHERE run_id = ?1), 0))), "
        "wall_s = (SELECT time FROM events WHERE seq = max(p_runs.last_seq, coalesce((SELECT "
        "max(seq) FROM p_run_tasks WHERE run_id = ?1), 0))) - started "
        "WHERE run_id = ?1 AND status = 'running'",
        -1, &st, NULL);
    if (rc != SQLITE_OK) return gp__store_dbfail(e->s, e->err, rc, "updating p_runs");
    json_t *c = json_object_get(e->p, "counts");
    bind_text(st, 1, e->run_id);
    bind_field(st, 2, c, "ran");
    bind_field(st, 3, c, "cached");
    bind_field(st, 4, c, "failed");
    bind_field(st, 5, c, "skipped");
    sqlite3_bind_int64(st, 6, e->seq);
    enum gp_status r = run(e, st, "updating p_runs");
    sqlite3_finalize(st);
    return r;
}

static enum gp_status artifact_collected(struct ev *e)
{
    const char *sha = jstr(e->p, "sha256");
    if (!sha) return GP_OK;
    STMT(e, GP_ST_COLLECTED,
         "UPDATE p_artifacts SET collected = 1 WHERE sha256 = ?1 AND collected = 0");
    bind_text(st, 1, sha);
    return run(e, st, "updating p_artifacts");
}

struct kind_rule {
    const char *kind;
    const char *outcome; /* p_run_tasks.outcome for task events, NULL for others */
    enum gp_status (*apply)(struct ev *e);
};

static const struct kind_rule rules[] = {
    {"task_cached", "cached", task_cached}, /* the most frequent kind first */
    {"tasks_cached", NULL, tasks_cached},
    {"task_planned", "planned", task_planned},
    {"task_started", "running", task_started},
    {"task_succeeded", "ran", task_succeeded},
    {"task_failed", "failed", task_failed},
    {"task_skipped", "skipped", task_skipped},
    {"task_interrupted", "interrupted", task_interrupted},
    {"run_started", NULL, run_started},
    {"run_finished", NULL, run_finished},
    {"run_interrupted", NULL, run_interrupted},
    {"artifact_collected", NULL, artifact_collected},
};

enum gp_status gp__store_project(struct gp_store *s, int64_t seq, double time, const char *run_id,
                                 const char *kind, const char *task_key, json_t *payload,
                                 struct gp_store_err *err)
{
    const struct kind_rule *rule = NULL;
    for (size_t i = 0; i < sizeof rules / sizeof rules[0]; i++)
        if (!strcmp(rules[i].kind, kind)) {
            rule = &rules[i];
            break;
        }
    if (!rule) return GP_OK; /* unknown kind: stored, not projected */
    struct ev e = {s, seq, time, run_id, task_key, payload, err};
    enum gp_status r;
    if (rule->outcome) {
        if (!task_key) return GP_OK; /* a task event without a task: nothing to project */
        r = rule->apply == task_cached ? ensure_task_exists(&e) : ensure_task(&e);
        if (r != GP_OK) return r;
        if ((r = run_task(&e, rule->outcome)) != GP_OK) return r;
    }
    return rule->apply(&e);
}
