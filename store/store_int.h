/*
 * store_int.h: the store handle, the prepared-statement cache and the error helpers shared
 * by the store_*.c files. Not installed; nothing outside store/ includes it.
 */
#ifndef GP_STORE_INT_H
#define GP_STORE_INT_H

#include "gp_store.h"

#include <jansson.h>
#include <sqlite3.h>

struct stat;

/* Prepared statements kept for the life of the handle (the hot paths: append, project, lookup). */
enum gp_stmt_id {
    GP_ST_INSERT_EVENT,
    GP_ST_TASK_ENSURE,
    GP_ST_TASK_EXISTS,
    GP_ST_RUN_TASK,
    GP_ST_TASK_PLANNED,
    GP_ST_DEL_PARAMS,
    GP_ST_INS_PARAM,
    GP_ST_DEL_SWEEP,
    GP_ST_INS_SWEEP,
    GP_ST_DEL_INPUTS,
    GP_ST_INS_INPUT,
    GP_ST_INS_LABEL,
    GP_ST_TASK_STARTED,
    GP_ST_TASK_SUCCEEDED,
    GP_ST_DEL_ARTIFACTS,
    GP_ST_INS_ARTIFACT,
    GP_ST_DEL_METRICS,
    GP_ST_INS_METRIC,
    GP_ST_TASK_FAILED,
    GP_ST_TASK_SKIPPED,
    GP_ST_TASK_INTERRUPTED,
    GP_ST_RUN_STARTED,
    GP_ST_RUN_FINISHED,
    GP_ST_COLLECTED,
    GP_ST_LOOKUP_TASK,
    GP_ST_LOOKUP_ARTIFACTS,
    GP_ST_LOOKUP_LABEL,
    GP_ST_FP_GET,
    GP_ST_FP_PUT,
    GP_ST_FP_DROP,
    GP_ST_COUNT
};

/* What the read-only authorizer refused ("INSERT", "ATTACH", "PRAGMA journal_mode=..."). */
struct gp_store_auth {
    char refused[128];
};

struct gp_store {
    char *dir;     /* absolute */
    char *db_path; /* dir/store.db */
    sqlite3 *db;
    int writable;
    int wal;
    int root_fd;       /* dir itself (O_DIRECTORY|O_NOFOLLOW): every path inside starts here */
    int lock_fd;       /* -1 if none */
    int objects_fd;    /* objects/, -1 if none: object lookups start from it */
    int in_txn;        /* inside gp_store_begin() */
    int txn_failed;    /* an append failed inside the transaction: it was rolled back */
    int commit_unsure; /* the last COMMIT failed in an fsync: it may count (gp_store_commit_unsure)
                        */
    int authorizer_on; /* the read-only authorizer is installed permanently (READ_ONLY) */
    int group_sync;    /* object_put defers its fsyncs to one syncfs() at the next commit */
    int unsynced;      /* objects were put since the last syncfs() */
    struct gp_store_auth auth;
    sqlite3_stmt *st[GP_ST_COUNT];
};

/* Loop condition stepping q after a prepare result rc: while (GP_ROWS(rc, q)) { ... }; rc is
 * SQLITE_DONE after the last row, or the error. */
#define GP_ROWS(rc, q)                                                                             \
    (((rc) == SQLITE_OK || (rc) == SQLITE_ROW) && ((rc) = sqlite3_step(q)) == SQLITE_ROW)

/* Write a formatted message to err (if not NULL) and return status. */
enum gp_status gp__store_fail(struct gp_store_err *err, enum gp_status status, const char *fmt, ...)
    GP_PRINTF(3, 4);

/* "store: <what>: <sqlite message>" with a status chosen from the SQLite result code. */
enum gp_status gp__store_dbfail(struct gp_store *s, struct gp_store_err *err, int rc,
                                const char *what);

/* The cached statement `id`, prepared from sql on first use. Callers bind every parameter and
 * sqlite3_reset() it after use. */
sqlite3_stmt *gp__store_stmt(struct gp_store *s, enum gp_stmt_id id, const char *sql,
                             struct gp_store_err *err);
void gp__store_stmts_finalize(struct gp_store *s);

/* Run SQL text without results. */
enum gp_status gp__store_exec(struct gp_store *s, const char *sql, struct gp_store_err *err);

/* Schema: create or migrate (WRITE), or check the version (READ_ONLY). store_schema.c */
enum gp_status gp__store_schema_apply(struct gp_store *s, struct gp_store_err *err);
extern const char *const gp__store_projection_tables[]; /* NULL-terminated */

/* Apply one event to the projections (live append and rebuild). store_project.c */
enum gp_status gp__store_project(struct gp_store *s, int64_t seq, double time, const char *run_id,
                                 const char *kind, const char *task_key, json_t *payload,
                                 struct gp_store_err *err);

/* Object fingerprints (table object_fingerprints). store_fingerprint.c
 * of_stat: the fingerprint of a stat result. holds: 1 if fp is known and sb matches it in size,
 * mtime_ns, ctime_ns and inode. read: columns (size, mtime_ns, ctime_ns, inode) at `col`, all
 * NULL for none (a LEFT JOIN miss). get: the recorded one (known = 0 if none). put: record sb as
 * the fingerprint of hex, whose content was just hashed; drop: forget it (both no-ops on a
 * READ_ONLY handle; inside gp_store_begin() they join the transaction). */
void gp__store_fp_of_stat(const struct stat *sb, struct gp_store_fingerprint *fp);
int gp__store_fp_holds(const struct gp_store_fingerprint *fp, const struct stat *sb);
void gp__store_fp_read(sqlite3_stmt *q, int col, struct gp_store_fingerprint *fp);
enum gp_status gp__store_fp_get(struct gp_store *s, const char *hex,
                                struct gp_store_fingerprint *fp, struct gp_store_err *err);
enum gp_status gp__store_fp_put(struct gp_store *s, const char *hex, const struct stat *sb,
                                struct gp_store_err *err);
enum gp_status gp__store_fp_drop(struct gp_store *s, const char *hex, struct gp_store_err *err);
/* gp_store_artifact_check() of object hex whose objects/xx directory is open at dir_fd (-1: it
 * does not exist), for callers that check many objects and open each directory once. */
enum gp_status gp__store_object_check_in(struct gp_store *s, int dir_fd, const char *hex,
                                         uint64_t size, const struct gp_store_fingerprint *snap,
                                         int deep, struct gp_store_err *err);

/* Install (auth != NULL) or remove (NULL) the read-only authorizer on db. store_query.c */
void gp__store_authorizer_install(sqlite3 *db, struct gp_store_auth *auth);

/* Shortest "%.*g" that reads back as exactly v. */
void gp__store_fmt_real(double v, char *buf, size_t size);

/* fsync a directory by path. */
int gp__store_fsync_dir(const char *path);

/* Bind a JSON scalar to parameter i by its JSON type (NULL, int, real, text; others as JSON
 * text). */
int gp__store_bind_json(sqlite3_stmt *st, int i, const json_t *v);

/* Compact JSON text with sorted keys and reals in the shortest exact form (malloc'd; NULL if
 * out of memory). */
char *gp__store_json_text(const json_t *v);

/*
 * Paths without links (store_fs.c). Each sets err (naming `shown`, the path for messages) and
 * errno on failure. A symbolic link where a directory or file is expected is refused with
 * gp__store_link_refused()'s message: "store: PATH is a symbolic link; a store never follows
 * links out of itself (remove it)".
 */
enum gp_status gp__store_link_refused(struct gp_store_err *err, const char *path);
/* openat(dirfd, name, O_DIRECTORY|O_NOFOLLOW): a descriptor the caller closes, or -1. */
int gp__store_opendir_at(int dirfd, const char *name, const char *shown, struct gp_store_err *err);
/* openat(dirfd, name, flags|O_NOFOLLOW), refusing anything but a regular file: a descriptor the
 * caller closes, or -1. */
int gp__store_openfile_at(int dirfd, const char *name, int flags, unsigned mode, const char *shown,
                          struct gp_store_err *err);
/* Remove every entry of the directory open at fd (not fd itself), never following a link (a link
 * is removed, its target is not touched). depth: 0 at the top. Returns 0, or -1 if something
 * could not be removed. */
int gp__store_empty_fd(int fd, int depth);

#endif /* GP_STORE_INT_H */
