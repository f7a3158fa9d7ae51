/*
 * store_gc.c: garbage collection of objects no kept task needs. Decides in SQL (temporary tables
 * gc_keep, gc_live, gc_files), commits one artifact_collected event per object, then unlinks.
 */
#include "store_int.h"

#include <dirent.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static enum gp_status step_all(struct gp_store *s, sqlite3_stmt *q, struct gp_store_err *err)
{
    int rc;
    while ((rc = sqlite3_step(q)) == SQLITE_ROW) {
    }
    sqlite3_reset(q);
    return rc == SQLITE_DONE ? GP_OK : gp__store_dbfail(s, err, rc, "gc");
}

static enum gp_status prep(struct gp_store *s, const char *sql, sqlite3_stmt **q,
                           struct gp_store_err *err)
{
    int rc = sqlite3_prepare_v2(s->db, sql, -1, q, NULL);
    return rc == SQLITE_OK ? GP_OK : gp__store_dbfail(s, err, rc, "gc");
}

/* The kept tasks into temp.gc_keep. */
static enum gp_status keep_set(struct gp_store *s, const struct gp_store_gc_opts *o,
                               struct gp_store_err *err)
{
    sqlite3_stmt *q = NULL;
    enum gp_status st = prep(s, "INSERT OR IGNORE INTO gc_keep VALUES(?1)", &q, err);
    for (size_t i = 0; st == GP_OK && i < o->n_keep_keys; i++) {
        sqlite3_bind_text(q, 1, o->keep_keys[i], -1, SQLITE_STATIC);
        st = step_all(s, q, err);
    }
    sqlite3_finalize(q);
    if (st != GP_OK) return st;
    if (o->keep_recent_runs > 0) {
        if ((st = prep(s,
                       "INSERT OR IGNORE INTO gc_keep SELECT key FROM run_tasks WHERE "
                       "run_id IN (SELECT run_id FROM p_runs ORDER BY first_seq DESC LIMIT ?1)",
                       &q, err)) != GP_OK)
            return st;
        sqlite3_bind_int(q, 1, o->keep_recent_runs);
        st = step_all(s, q, err);
        sqlite3_finalize(q);
        if (st != GP_OK) return st;
    }
    if (o->keep_newer_than > 0) {
        /* used since then: an event of the task, or a run that planned or reused it (a cache
         * hit changes nothing about the task, so its last_time can be older) */
        if ((st = prep(s,
                       "INSERT OR IGNORE INTO gc_keep SELECT task_key FROM p_tasks "
                       "WHERE last_time >= ?1 UNION SELECT key FROM run_tasks WHERE run_id IN "
                       "(SELECT run_id FROM p_runs WHERE started >= ?1)",
                       &q, err)) != GP_OK)
            return st;
        sqlite3_bind_double(q, 1, o->keep_newer_than);
        st = step_all(s, q, err);
        sqlite3_finalize(q);
        if (st != GP_OK) return st;
    }
    if (o->keep_succeeded)
        st = gp__store_exec(s,
                            "INSERT OR IGNORE INTO gc_keep SELECT task_key FROM p_tasks WHERE "
                            "status = 'succeeded'",
                            err);
    return st;
}

/* Every file objects/xx/<name> into temp.gc_files(sha256, size). */
static enum gp_status scan_files(struct gp_store *s, struct gp_store_err *err)
{
    sqlite3_stmt *q = NULL;
    enum gp_status st = prep(s, "INSERT OR IGNORE INTO gc_files VALUES(?1, ?2)", &q, err);
    if (st != GP_OK) return st;
    /* objects/ and objects/xx/ are entered without following links: gc never lists or removes
     * files outside the store (a link in place of xx/ is left alone; open refuses links) */
    int ofd = s->objects_fd >= 0 ? openat(s->objects_fd, ".", O_RDONLY | O_DIRECTORY | O_CLOEXEC)
                                 : -1; /* its own offset: readdir from the start */
    DIR *d = ofd >= 0 ? fdopendir(ofd) : NULL;
    if (!d && ofd >= 0) close(ofd);
    struct dirent *e;
    while (d && st == GP_OK && (e = readdir(d))) {
        if (strlen(e->d_name) != 2 || e->d_name[0] == '.') continue;
        int sfd = openat(s->objects_fd, e->d_name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
        DIR *d2 = sfd >= 0 ? fdopendir(sfd) : NULL;
        if (!d2 && sfd >= 0) close(sfd);
        struct dirent *f;
        while (d2 && st == GP_OK && (f = readdir(d2))) {
            if (strlen(f->d_name) != 64 || f->d_name[0] == '.') continue;
            struct stat sb;
            if (fstatat(dirfd(d2), f->d_name, &sb, AT_SYMLINK_NOFOLLOW) != 0 ||
                !S_ISREG(sb.st_mode))
                continue;
            sqlite3_bind_text(q, 1, f->d_name, -1, SQLITE_TRANSIENT);
            sqlite3_bind_int64(q, 2, (sqlite3_int64)sb.st_size);
            st = step_all(s, q, err);
        }
        if (d2) closedir(d2);
    }
    if (d) closedir(d);
    sqlite3_finalize(q);
    return st;
}

struct victim {
    char sha[65];
    uint64_t size;
    int on_disk;
    char *label, *stage, *port; /* of the newest task that records it; NULL for an orphan */
    size_t n_tasks;
};

static char *col_dup(sqlite3_stmt *q, int i)
{
    const char *t = (const char *)sqlite3_column_text(q, i);
    return t ? strdup(t) : NULL;
}

static void victims_free(struct victim *v, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        free(v[i].label);
        free(v[i].stage);
        free(v[i].port);
    }
    free(v);
}

enum gp_status gp_store_gc(struct gp_store *s, const struct gp_store_gc_opts *opts,
                           gp_store_gc_fn fn, void *ctx, struct gp_store_gc_report *report,
                           struct gp_store_err *err)
{
    static const struct gp_store_gc_opts none = {0};
    struct gp_store_gc_report rep = {0};
    if (!opts) opts = &none;
    if (report) *report = rep;
    if (!s->writable)
        return gp__store_fail(err, GP_EINVAL, "store: gc needs a store opened for writing");
    enum gp_status st = gp_store_begin(s, err);
    if (st != GP_OK) return st;
    st = gp__store_exec(s,
                        "CREATE TEMP TABLE IF NOT EXISTS gc_keep(task_key TEXT PRIMARY KEY);"
                        "CREATE TEMP TABLE IF NOT EXISTS gc_live(sha256 TEXT PRIMARY KEY);"
                        "CREATE TEMP TABLE IF NOT EXISTS gc_files(sha256 TEXT PRIMARY KEY, size);"
                        "DELETE FROM gc_keep; DELETE FROM gc_live; DELETE FROM gc_files;",
                        err);
    if (st == GP_OK) st = keep_set(s, opts, err);
    if (st == GP_OK)
        st = gp__store_exec(s,
                            "INSERT OR IGNORE INTO gc_live SELECT a.sha256 FROM p_artifacts a "
                            "JOIN gc_keep k ON k.task_key = a.task_key JOIN p_tasks t ON "
                            "t.task_key = a.task_key WHERE t.status = 'succeeded' "
                            "AND a.collected = 0",
                            err);
    if (st == GP_OK) st = scan_files(s, err);

    sqlite3_stmt *q = NULL;
    struct victim *v = NULL;
    size_t nv = 0, cap = 0;
    if (st == GP_OK)
        st = prep(s,
                  "WITH v(sha256, size, on_disk) AS (SELECT sha256, size, 1 FROM gc_files "
                  "WHERE sha256 NOT IN gc_live UNION ALL SELECT sha256, max(size), 0 FROM "
                  "p_artifacts WHERE collected = 0 AND sha256 NOT IN gc_live AND sha256 NOT IN "
                  "(SELECT sha256 FROM gc_files) GROUP BY sha256), "
                  "w AS (SELECT v.*, (SELECT a.task_key FROM p_artifacts a JOIN p_tasks t ON "
                  "t.task_key = a.task_key WHERE a.sha256 = v.sha256 ORDER BY t.last_seq DESC "
                  "LIMIT 1) AS tk FROM v) "
                  "SELECT w.sha256, w.size, w.on_disk, t.label, t.stage, (SELECT port FROM "
                  "p_artifacts WHERE task_key = w.tk AND sha256 = w.sha256 LIMIT 1), (SELECT "
                  "count(DISTINCT task_key) FROM p_artifacts WHERE sha256 = w.sha256) FROM w "
                  "LEFT JOIN p_tasks t ON t.task_key = w.tk ORDER BY 1",
                  &q, err);
    int rc = SQLITE_DONE;
    while (st == GP_OK && (rc = sqlite3_step(q)) == SQLITE_ROW) {
        const char *sha = (const char *)sqlite3_column_text(q, 0);
        if (!sha || strlen(sha) != 64) continue;
        if (nv == cap) {
            cap = cap ? 2 * cap : 64;
            struct victim *n2 = realloc(v, cap * sizeof *n2);
            if (!n2) {
                st = gp__store_fail(err, GP_ENOMEM, "store: out of memory");
                break;
            }
            v = n2;
        }
        memcpy(v[nv].sha, sha, 65);
        v[nv].size = (uint64_t)sqlite3_column_int64(q, 1);
        v[nv].on_disk = sqlite3_column_int(q, 2);
        v[nv].label = col_dup(q, 3);
        v[nv].stage = col_dup(q, 4);
        v[nv].port = col_dup(q, 5);
        v[nv].n_tasks = (size_t)sqlite3_column_int64(q, 6);
        nv++;
    }
    if (st == GP_OK && rc != SQLITE_DONE) st = gp__store_dbfail(s, err, rc, "gc");
    sqlite3_finalize(q);
    q = NULL;
    if (st == GP_OK)
        st = prep(s,
                  "SELECT count(DISTINCT a.task_key) FROM p_artifacts a JOIN p_tasks t ON "
                  "t.task_key = a.task_key WHERE a.collected = 0 AND t.status = 'succeeded' "
                  "AND a.sha256 NOT IN gc_live",
                  &q, err);
    if (st == GP_OK && sqlite3_step(q) == SQLITE_ROW)
        rep.n_tasks = (size_t)sqlite3_column_int64(q, 0);
    sqlite3_finalize(q);

    for (size_t i = 0; st == GP_OK && i < nv; i++) {
        if (v[i].on_disk) {
            rep.n_objects++;
            rep.bytes += v[i].size;
        }
        if (fn && v[i].on_disk) {
            struct gp_store_gc_victim gv = {v[i].sha,   v[i].size, v[i].label,
                                            v[i].stage, v[i].port, v[i].n_tasks};
            fn(ctx, &gv);
        }
        if (opts->dry_run) continue;
        char payload[160];
        snprintf(payload, sizeof payload, "{\"sha256\":\"%s\",\"size\":%llu}", v[i].sha,
                 (unsigned long long)v[i].size);
        st = gp_store_append(s, NULL, "artifact_collected", NULL, payload, NULL, err);
        if (st == GP_OK) st = gp__store_fp_drop(s, v[i].sha, err); /* its file goes */
    }
    if (st != GP_OK || opts->dry_run) {
        struct gp_store_err e2;
        gp_store_rollback(s, &e2);
        victims_free(v, nv);
        if (st == GP_OK && report) *report = rep;
        return st;
    }
    if ((st = gp_store_commit(s, err)) != GP_OK) {
        victims_free(v, nv);
        return st;
    }
    /* the events are durable: now the files may go (a crash here leaves orphans for next time) */
    for (size_t i = 0; i < nv; i++) {
        if (!v[i].on_disk) continue;
        char xx[3] = {v[i].sha[0], v[i].sha[1], '\0'};
        int sfd = openat(s->objects_fd, xx, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
        if (sfd < 0) continue; /* gone, or a link: nothing of ours to remove there */
        unlinkat(sfd, v[i].sha, 0);
        if (unlinkat(s->objects_fd, xx, AT_REMOVEDIR) != 0) fsync(sfd); /* keep non-empty xx/ */
        close(sfd);
    }
    victims_free(v, nv);
    gp__store_exec(s,
                   "DROP TABLE IF EXISTS temp.gc_keep; DROP TABLE IF EXISTS temp.gc_live; "
                   "DROP TABLE IF EXISTS temp.gc_files;",
                   NULL);
    if (report) *report = rep;
    return GP_OK;
}
