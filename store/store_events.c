/*
 * store_events.c: appending events (insert into the log + project, atomically) and the group
 * commit transactions the coordinator batches them in.
 */
#define _GNU_SOURCE /* syncfs() */
#include "store_int.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static enum gp_status need_writer(struct gp_store *s, const char *what, struct gp_store_err *err)
{
    if (!s->writable)
        return gp__store_fail(err, GP_EINVAL, "store: %s needs a store opened for writing", what);
    return GP_OK;
}

enum gp_status gp_store_begin(struct gp_store *s, struct gp_store_err *err)
{
    enum gp_status st = need_writer(s, "begin", err);
    if (st != GP_OK) return st;
    if (s->in_txn) return gp__store_fail(err, GP_EINVAL, "store: a transaction is already open");
    if ((st = gp__store_exec(s, "BEGIN IMMEDIATE", err)) != GP_OK) return st;
    s->in_txn = 1;
    s->txn_failed = 0;
    return GP_OK;
}

enum gp_status gp_store_commit(struct gp_store *s, struct gp_store_err *err)
{
    if (!s->in_txn) return gp__store_fail(err, GP_EINVAL, "store: commit without begin");
    s->in_txn = 0;
    s->commit_unsure = 0;
    if (s->txn_failed) {
        s->txn_failed = 0;
        return gp__store_fail(err, GP_ESTORE,
                              "store: the transaction was rolled back after an earlier error");
    }
    if (s->unsynced) {
        /* Objects first: one syncfs() makes every object put since the last commit durable
         * (data, rename and directory entries) before any event naming them commits. */
        if (syncfs(s->lock_fd) != 0) {
            int e = errno;
            sqlite3_exec(s->db, "ROLLBACK", NULL, NULL, NULL);
            return gp__store_fail(err, GP_EIO, "store: cannot flush the objects to disk: %s",
                                  strerror(e));
        }
        s->unsynced = 0;
    }
    enum gp_status st = gp__store_exec(s, "COMMIT", err);
    int code = st != GP_OK ? sqlite3_extended_errcode(s->db) : SQLITE_OK;
    s->commit_unsure = code == SQLITE_IOERR_FSYNC || code == SQLITE_IOERR_DIR_FSYNC;
    if (st != GP_OK && !sqlite3_get_autocommit(s->db))
        sqlite3_exec(s->db, "ROLLBACK", NULL, NULL, NULL);
    return st;
}

int gp_store_commit_unsure(const struct gp_store *s)
{
    return s->commit_unsure;
}

enum gp_status gp_store_rollback(struct gp_store *s, struct gp_store_err *err)
{
    if (!s->in_txn) return gp__store_fail(err, GP_EINVAL, "store: rollback without begin");
    s->in_txn = 0;
    s->txn_failed = 0;
    if (sqlite3_get_autocommit(s->db)) return GP_OK;
    return gp__store_exec(s, "ROLLBACK", err);
}

static int valid_kind(const char *kind)
{
    if (!kind || !*kind || strlen(kind) > 64) return 0;
    for (const char *p = kind; *p; p++)
        if (!((*p >= 'a' && *p <= 'z') || (*p >= '0' && *p <= '9') || *p == '_')) return 0;
    return 1;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static int bind_opt_text(sqlite3_stmt *st, int i, const char *v)
{
    return v ? sqlite3_bind_text(st, i, v, -1, SQLITE_STATIC) : sqlite3_bind_null(st, i);
}

/* Insert + project; the caller owns the transaction. */
static enum gp_status append_in_txn(struct gp_store *s, double at, const char *run_id,
                                    const char *kind, const char *task_key, const char *text,
                                    json_t *payload, int64_t *seq_out, struct gp_store_err *err)
{
    sqlite3_stmt *st = gp__store_stmt(s, GP_ST_INSERT_EVENT,
                                      "INSERT INTO events(time, run_id, kind, task_key, payload) "
                                      "VALUES(?1, ?2, ?3, ?4, ?5)",
                                      err);
    if (!st) return GP_ESTORE;
    double t = at >= 0 ? at : now_s();
    sqlite3_bind_double(st, 1, t);
    bind_opt_text(st, 2, run_id);
    sqlite3_bind_text(st, 3, kind, -1, SQLITE_STATIC);
    bind_opt_text(st, 4, task_key);
    sqlite3_bind_text(st, 5, text, -1, SQLITE_STATIC);
    int rc = sqlite3_step(st);
    sqlite3_reset(st);
    if (rc != SQLITE_DONE) return gp__store_dbfail(s, err, rc, "appending an event");
    int64_t seq = (int64_t)sqlite3_last_insert_rowid(s->db);
    enum gp_status pst = gp__store_project(s, seq, t, run_id, kind, task_key, payload, err);
    if (pst != GP_OK) return pst;
    if (seq_out) *seq_out = seq;
    return GP_OK;
}

static enum gp_status append(struct gp_store *s, double at, const char *run_id, const char *kind,
                             const char *task_key, const char *text, json_t *payload,
                             int64_t *seq_out, struct gp_store_err *err)
{
    enum gp_status st = need_writer(s, "append", err);
    if (st != GP_OK) return st;
    if (!valid_kind(kind))
        return gp__store_fail(err, GP_EINVAL, "store: bad event kind \"%s\" (want [a-z0-9_]+)",
                              kind ? kind : "(null)");
    if (s->in_txn) {
        if (s->txn_failed)
            return gp__store_fail(err, GP_ESTORE,
                                  "store: the transaction was rolled back after an earlier error");
        st = append_in_txn(s, at, run_id, kind, task_key, text, payload, seq_out, err);
        if (st != GP_OK) {
            /* a database failure part-way through: drop the whole batch, never half an event */
            if (!sqlite3_get_autocommit(s->db)) sqlite3_exec(s->db, "ROLLBACK", NULL, NULL, NULL);
            s->txn_failed = 1;
        }
        return st;
    }
    if ((st = gp__store_exec(s, "BEGIN IMMEDIATE", err)) != GP_OK) return st;
    st = append_in_txn(s, at, run_id, kind, task_key, text, payload, seq_out, err);
    if (st == GP_OK) st = gp__store_exec(s, "COMMIT", err);
    if (st != GP_OK && !sqlite3_get_autocommit(s->db))
        sqlite3_exec(s->db, "ROLLBACK", NULL, NULL, NULL);
    return st;
}

/* gp_store_append() at time `at` (unix seconds; < 0: now). */
static enum gp_status append_text(struct gp_store *s, double at, const char *run_id,
                                  const char *kind, const char *task_key, const char *payload_json,
                                  int64_t *seq_out, struct gp_store_err *err)
{
    if (!payload_json) return gp__store_fail(err, GP_EINVAL, "store: NULL event payload");
    json_error_t je;
    json_t *payload = json_loads(payload_json, 0, &je);
    if (!payload || !json_is_object(payload)) {
        json_decref(payload);
        return gp__store_fail(err, GP_EINVAL, "store: payload of %s event is not a JSON object%s%s",
                              kind ? kind : "(null)", payload ? "" : ": ", payload ? "" : je.text);
    }
    enum gp_status st = append(s, at, run_id, kind, task_key, payload_json, payload, seq_out, err);
    json_decref(payload);
    return st;
}

enum gp_status gp_store_append(struct gp_store *s, const char *run_id, const char *kind,
                               const char *task_key, const char *payload_json, int64_t *seq_out,
                               struct gp_store_err *err)
{
    return append_text(s, -1, run_id, kind, task_key, payload_json, seq_out, err);
}

enum gp_status gp_store_append_at(struct gp_store *s, double time, const char *run_id,
                                  const char *kind, const char *task_key, const char *payload_json,
                                  int64_t *seq_out, struct gp_store_err *err)
{
    if (!(time >= 0) || time > 1e12)
        return gp__store_fail(err, GP_EINVAL, "store: bad event time %g", time);
    return append_text(s, time, run_id, kind, task_key, payload_json, seq_out, err);
}

enum gp_status gp_store_append_json(struct gp_store *s, const char *run_id, const char *kind,
                                    const char *task_key, struct json_t *payload, int64_t *seq_out,
                                    struct gp_store_err *err)
{
    if (!payload || !json_is_object(payload))
        return gp__store_fail(err, GP_EINVAL, "store: payload of %s event is not a JSON object",
                              kind ? kind : "(null)");
    char *text = gp__store_json_text(payload);
    if (!text) return gp__store_fail(err, GP_ENOMEM, "store: cannot encode the payload");
    enum gp_status st = append(s, -1, run_id, kind, task_key, text, payload, seq_out, err);
    free(text);
    return st;
}

void gp_store_set_group_sync(struct gp_store *s, int on)
{
    s->group_sync = on != 0;
}
