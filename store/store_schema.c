/*
 * store_schema.c: the database schema (events, projections p_*, views) and its migrations.
 *
 * The schema version is PRAGMA user_version. migrations[i] takes the database from version i to
 * i + 1; a WRITE open applies every pending one in one transaction. A migration that changes how
 * events are projected sets `rebuild`, and the projections are then replayed from the events.
 * To add v5: append {5, "ALTER TABLE ...; DROP VIEW x; CREATE VIEW x ...", 1}, bump
 * GP_STORE_SCHEMA_VERSION in gp_store.h, and update docs/store.md.
 */
#include "store_int.h"

#include <string.h>

/* The append-only event log. */
#define GP_SCHEMA_EVENTS                                                                           \
    "CREATE TABLE events(\n"                                                                       \
    "  seq INTEGER PRIMARY KEY,\n"                                                                 \
    "  time REAL NOT NULL,\n"                                                                      \
    "  run_id TEXT,\n"                                                                             \
    "  kind TEXT NOT NULL,\n"                                                                      \
    "  task_key TEXT,\n"                                                                           \
    "  payload TEXT NOT NULL);\n"                                                                  \
    "CREATE INDEX events_task ON events(task_key);\n"                                              \
    "CREATE TRIGGER events_no_update BEFORE UPDATE ON events BEGIN\n"                              \
    "  SELECT RAISE(ABORT, 'events is append-only: UPDATE is not allowed');\n"                     \
    "END;\n"                                                                                       \
    "CREATE TRIGGER events_no_delete BEFORE DELETE ON events BEGIN\n"                              \
    "  SELECT RAISE(ABORT, 'events is append-only: DELETE is not allowed');\n"                     \
    "END;\n"

/* Projections: derived from events only (gp_store_rebuild() replays them). */
#define GP_SCHEMA_PROJECTIONS                                                                      \
    "CREATE TABLE p_runs(\n"                                                                       \
    "  run_id TEXT PRIMARY KEY, pipeline TEXT, file TEXT, argv TEXT, host TEXT, pid INTEGER,\n"    \
    "  granpipe TEXT, n_tasks INTEGER, status TEXT NOT NULL, started REAL, finished REAL,\n"       \
    "  wall_s REAL, ran INTEGER, cached INTEGER, failed INTEGER, skipped INTEGER,\n"               \
    "  first_seq INTEGER NOT NULL, last_seq INTEGER NOT NULL);\n"                                  \
    "CREATE TABLE p_tasks(\n"                                                                      \
    "  task_key TEXT PRIMARY KEY, stage TEXT, stage_version, node TEXT, label TEXT,\n"             \
    "  status TEXT NOT NULL, preimage TEXT, attempts INTEGER NOT NULL DEFAULT 0, wall_s REAL,\n"   \
    "  error_status TEXT, error TEXT, exit_code INTEGER, signal INTEGER, signal_name TEXT,\n"      \
    "  timeout INTEGER, log_tail TEXT, upstream TEXT, host TEXT, pid INTEGER,\n"                   \
    "  started_time REAL, finished_time REAL, run_id TEXT,\n"                                      \
    "  first_seq INTEGER NOT NULL, first_time REAL NOT NULL,\n"                                    \
    "  last_seq INTEGER NOT NULL, last_time REAL NOT NULL);\n"                                     \
    "CREATE INDEX p_tasks_stage ON p_tasks(stage, status);\n"                                      \
    "CREATE INDEX p_tasks_status ON p_tasks(status);\n"                                            \
    "CREATE TABLE p_task_inputs(\n"                                                                \
    "  task_key TEXT NOT NULL, port TEXT NOT NULL, idx INTEGER NOT NULL, input_key TEXT NOT "      \
    "NULL,\n"                                                                                      \
    "  PRIMARY KEY(task_key, port, idx)) WITHOUT ROWID;\n"                                         \
    "CREATE INDEX p_task_inputs_input ON p_task_inputs(input_key);\n"                              \
    "CREATE TABLE p_params(\n"                                                                     \
    "  task_key TEXT NOT NULL, name TEXT NOT NULL, type TEXT, hashed INTEGER,\n"                   \
    "  value_real REAL, value_int INTEGER, value_text TEXT,\n"                                     \
    "  PRIMARY KEY(task_key, name)) WITHOUT ROWID;\n"                                              \
    "CREATE INDEX p_params_name ON p_params(name);\n"                                              \
    "CREATE TABLE p_sweep(\n"                                                                      \
    "  task_key TEXT NOT NULL, var TEXT NOT NULL, value,\n"                                        \
    "  PRIMARY KEY(task_key, var)) WITHOUT ROWID;\n"                                               \
    "CREATE TABLE p_artifacts(\n"                                                                  \
    "  task_key TEXT NOT NULL, port TEXT NOT NULL, sha256 TEXT NOT NULL, size INTEGER NOT NULL,\n" \
    "  format TEXT, collected INTEGER NOT NULL DEFAULT 0,\n"                                       \
    "  PRIMARY KEY(task_key, port)) WITHOUT ROWID;\n"                                              \
    "CREATE INDEX p_artifacts_sha ON p_artifacts(sha256);\n"                                       \
    "CREATE TABLE p_metrics(\n"                                                                    \
    "  task_key TEXT NOT NULL, name TEXT NOT NULL, value REAL, unit TEXT,\n"                       \
    "  PRIMARY KEY(task_key, name)) WITHOUT ROWID;\n"                                              \
    "CREATE INDEX p_metrics_name ON p_metrics(name);\n"                                            \
    "CREATE TABLE p_run_tasks(\n"                                                                  \
    "  run_id TEXT NOT NULL, task_key TEXT NOT NULL, outcome TEXT NOT NULL, seq INTEGER NOT "      \
    "NULL,\n"                                                                                      \
    "  PRIMARY KEY(run_id, task_key)) WITHOUT ROWID;\n"                                            \
    "CREATE INDEX p_run_tasks_task ON p_run_tasks(task_key);\n"

/* The views users query (docs/store.md). Times are UTC "YYYY-MM-DD HH:MM:SS". */
#define GP_SCHEMA_VIEWS                                                                            \
    "CREATE VIEW tasks AS SELECT\n"                                                                \
    "  t.task_key AS key, t.stage, t.stage_version, t.node, t.label, t.status,\n"                  \
    "  (t.status = 'succeeded' AND NOT EXISTS (SELECT 1 FROM p_artifacts a\n"                      \
    "     WHERE a.task_key = t.task_key AND a.collected)) AS reusable,\n"                          \
    "  t.attempts, t.wall_s, t.error_status, t.error, t.exit_code, t.signal_name AS signal,\n"     \
    "  t.timeout, t.upstream, t.host, t.pid, t.run_id AS last_run,\n"                              \
    "  datetime(t.first_time, 'unixepoch') AS first_seen,\n"                                       \
    "  datetime(t.started_time, 'unixepoch') AS started_at,\n"                                     \
    "  datetime(t.finished_time, 'unixepoch') AS finished_at,\n"                                   \
    "  t.preimage, t.log_tail, t.first_seq, t.last_seq\n"                                          \
    "FROM p_tasks t;\n"                                                                            \
    "CREATE VIEW params AS SELECT\n"                                                               \
    "  p.task_key AS key, t.label, t.stage, p.name, p.type,\n"                                     \
    "  CASE p.type WHEN 'double' THEN p.value_real WHEN 'int' THEN p.value_int\n"                  \
    "    WHEN 'bool' THEN p.value_int ELSE coalesce(p.value_text, p.value_real, p.value_int)\n"    \
    "  END AS value, p.hashed\n"                                                                   \
    "FROM p_params p LEFT JOIN p_tasks t ON t.task_key = p.task_key;\n"                            \
    "CREATE VIEW metrics AS SELECT\n"                                                              \
    "  m.task_key AS key, t.label, t.stage, m.name, m.value, m.unit\n"                             \
    "FROM p_metrics m LEFT JOIN p_tasks t ON t.task_key = m.task_key;\n"                           \
    "CREATE VIEW lineage AS SELECT\n"                                                              \
    "  i.task_key AS key, t.label, t.stage, i.port, i.idx, i.input_key,\n"                         \
    "  u.label AS input_label, u.stage AS input_stage\n"                                           \
    "FROM p_task_inputs i LEFT JOIN p_tasks t ON t.task_key = i.task_key\n"                        \
    "  LEFT JOIN p_tasks u ON u.task_key = i.input_key;\n"                                         \
    "CREATE VIEW runs AS SELECT\n"                                                                 \
    "  r.run_id, r.pipeline, r.status, datetime(r.started, 'unixepoch') AS started_at,\n"          \
    "  datetime(r.finished, 'unixepoch') AS finished_at, r.wall_s, r.n_tasks, r.ran, r.cached,\n"  \
    "  r.failed, r.skipped, r.host, r.pid, r.granpipe, r.file, r.argv, r.first_seq, r.last_seq\n"  \
    "FROM p_runs r;\n"                                                                             \
    "CREATE VIEW artifacts AS SELECT\n"                                                            \
    "  a.task_key AS key, t.label, t.stage, a.port, a.sha256, a.size, a.format, a.collected,\n"    \
    "  'objects/' || substr(a.sha256, 1, 2) || '/' || a.sha256 AS path\n"                          \
    "FROM p_artifacts a LEFT JOIN p_tasks t ON t.task_key = a.task_key;\n"                         \
    "CREATE VIEW sweep AS SELECT\n"                                                                \
    "  w.task_key AS key, t.label, t.stage, w.var, w.value\n"                                      \
    "FROM p_sweep w LEFT JOIN p_tasks t ON t.task_key = w.task_key;\n"                             \
    "CREATE VIEW run_tasks AS SELECT\n"                                                            \
    "  r.run_id, r.task_key AS key, t.label, t.stage, r.outcome, r.seq\n"                          \
    "FROM p_run_tasks r LEFT JOIN p_tasks t ON t.task_key = r.task_key;\n"

const char *const gp__store_projection_tables[] = {
    "p_runs",      "p_tasks",   "p_task_inputs", "p_params", "p_sweep",
    "p_artifacts", "p_metrics", "p_run_tasks",   "p_labels", NULL,
};

/* v2: a run's cache hits (tasks_cached events, one per up to 4096 keys) are no longer copied
 * into p_run_tasks row by row: the run_tasks view reads them from the events, so a no-op resume
 * of 10^4 tasks writes three events instead of 10^4 index entries. Projections are replayed so
 * rows that v1 derived from tasks_cached disappear. */
#define GP_SCHEMA_V2                                                                               \
    "CREATE INDEX events_kind ON events(kind);\n"                                                  \
    "DROP VIEW run_tasks;\n"                                                                       \
    "CREATE VIEW run_tasks AS SELECT\n"                                                            \
    "  r.run_id, r.task_key AS key, t.label, t.stage, r.outcome, r.seq\n"                          \
    "FROM p_run_tasks r LEFT JOIN p_tasks t ON t.task_key = r.task_key\n"                          \
    "UNION ALL SELECT\n"                                                                           \
    "  e.run_id, j.value AS key, t.label, t.stage, 'cached' AS outcome, e.seq\n"                   \
    "FROM events e JOIN json_each(e.payload, '$.keys') j\n"                                        \
    "  LEFT JOIN p_tasks t ON t.task_key = j.value\n"                                              \
    "WHERE e.kind = 'tasks_cached';\n"

/* v3: the cache snapshot (gp_store_cache_load) reads succeeded task keys in key order from a
 * covering index instead of the wide p_tasks rows, and needs no sort. */
#define GP_SCHEMA_V3                                                                               \
    "DROP INDEX p_tasks_status;\n"                                                                 \
    "CREATE INDEX p_tasks_status ON p_tasks(status, task_key);\n"

/* v4: every label that names a task (p_labels, the `labels` view). Two points of a plan with
 * equal pre-images are one task; the node labels of both resolve to it. Projections are
 * replayed so the labels of tasks planned before are indexed. */
#define GP_SCHEMA_V4                                                                               \
    "CREATE TABLE p_labels(\n"                                                                     \
    "  label TEXT NOT NULL, task_key TEXT NOT NULL,\n"                                             \
    "  PRIMARY KEY(label, task_key)) WITHOUT ROWID;\n"                                             \
    "CREATE INDEX p_labels_task ON p_labels(task_key);\n"                                          \
    "CREATE VIEW labels AS SELECT\n"                                                               \
    "  l.label, l.task_key AS key, t.stage, t.node, t.status\n"                                    \
    "FROM p_labels l LEFT JOIN p_tasks t ON t.task_key = l.task_key;\n"

/* v5: object fingerprints (store_fingerprint.c): the stat of each object file when its content
 * last hashed to its name. Physical cache state, not provenance: not a projection, not replayed
 * or cleared by gp_store_rebuild(); a missing row only means "re-hash before trusting". */
#define GP_SCHEMA_V5                                                                               \
    "CREATE TABLE object_fingerprints(\n"                                                          \
    "  sha256 TEXT PRIMARY KEY, size INTEGER NOT NULL, mtime_ns INTEGER NOT NULL,\n"               \
    "  ctime_ns INTEGER NOT NULL, inode INTEGER NOT NULL, hashed REAL NOT NULL) WITHOUT ROWID;\n"

struct gp_migration {
    int to_version;
    const char *sql;
    int rebuild; /* replay the projections after this migration */
};

static const struct gp_migration migrations[] = {
    {1, GP_SCHEMA_EVENTS GP_SCHEMA_PROJECTIONS GP_SCHEMA_VIEWS, 0},
    {2, GP_SCHEMA_V2, 1},
    {3, GP_SCHEMA_V3, 0},
    {4, GP_SCHEMA_V4, 1},
    {5, GP_SCHEMA_V5, 0},
};
#define GP_N_MIGRATIONS ((int)(sizeof migrations / sizeof migrations[0]))

_Static_assert(GP_N_MIGRATIONS == GP_STORE_SCHEMA_VERSION, "one migration per schema version");

static enum gp_status read_version(struct gp_store *s, int *v, struct gp_store_err *err)
{
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(s->db, "PRAGMA user_version", -1, &st, NULL);
    if (rc == SQLITE_OK) rc = sqlite3_step(st);
    if (rc != SQLITE_ROW) {
        sqlite3_finalize(st);
        return gp__store_dbfail(s, err, rc, "reading the schema version");
    }
    *v = sqlite3_column_int(st, 0);
    sqlite3_finalize(st);
    return GP_OK;
}

enum gp_status gp__store_schema_apply(struct gp_store *s, struct gp_store_err *err)
{
    int v = 0;
    enum gp_status st = read_version(s, &v, err);
    if (st != GP_OK) return st;
    if (v > GP_STORE_SCHEMA_VERSION)
        return gp__store_fail(err, GP_ESTORE,
                              "store: %s has schema version %d, newer than this granpipe's (%d): "
                              "use a newer granpipe",
                              s->db_path, v, GP_STORE_SCHEMA_VERSION);
    if (v == GP_STORE_SCHEMA_VERSION) return GP_OK;
    if (!s->writable && v == 0)
        return gp__store_fail(err, GP_ESTORE,
                              "store: %s was never initialized (an older granpipe was stopped "
                              "while creating it): run a pipeline (granpipe run) to create it",
                              s->db_path);
    if (!s->writable)
        return gp__store_fail(err, GP_ESTORE,
                              "store: %s has schema version %d, older than this granpipe's (%d): "
                              "open it once for writing (e.g. granpipe run) to upgrade it",
                              s->db_path, v, GP_STORE_SCHEMA_VERSION);

    if ((st = gp__store_exec(s, "BEGIN IMMEDIATE", err)) != GP_OK) return st;
    /* re-read under the write lock: another process may have migrated meanwhile */
    if ((st = read_version(s, &v, err)) != GP_OK) goto fail;
    int rebuild = 0;
    for (; v < GP_STORE_SCHEMA_VERSION; v++) {
        const struct gp_migration *m = &migrations[v];
        if ((st = gp__store_exec(s, m->sql, err)) != GP_OK) goto fail;
        char pragma[64];
        snprintf(pragma, sizeof pragma, "PRAGMA user_version = %d", m->to_version);
        if ((st = gp__store_exec(s, pragma, err)) != GP_OK) goto fail;
        rebuild |= m->rebuild && v > 0;
    }
    if ((st = gp__store_exec(s, "COMMIT", err)) != GP_OK) goto fail;
    if (rebuild) return gp_store_rebuild(s, NULL, err);
    return GP_OK;
fail:
    sqlite3_exec(s->db, "ROLLBACK", NULL, NULL, NULL);
    return st;
}
