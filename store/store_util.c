/* store_util.c: error messages, the prepared-statement cache and small helpers of the store. */
#include "gp_canon_json.h"
#include "store_int.h"

#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

enum gp_status gp__store_fail(struct gp_store_err *err, enum gp_status status, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->msg, sizeof err->msg, fmt, ap);
        va_end(ap);
    }
    return status;
}

enum gp_status gp__store_dbfail(struct gp_store *s, struct gp_store_err *err, int rc,
                                const char *what)
{
    enum gp_status st = GP_ESTORE;
    int prim = rc & 0xff;
    if (prim == SQLITE_NOMEM) st = GP_ENOMEM;
    if (prim == SQLITE_IOERR || prim == SQLITE_FULL || prim == SQLITE_CANTOPEN) st = GP_EIO;
    const char *msg = s && s->db ? sqlite3_errmsg(s->db) : sqlite3_errstr(rc);
    if (prim == SQLITE_BUSY || prim == SQLITE_LOCKED)
        return gp__store_fail(err, st, "store: %s: the database is busy (%s)", what, msg);
    return gp__store_fail(err, st, "store: %s: %s", what, msg);
}

sqlite3_stmt *gp__store_stmt(struct gp_store *s, enum gp_stmt_id id, const char *sql,
                             struct gp_store_err *err)
{
    sqlite3_stmt *st = s->st[id];
    if (st) return st;
    int rc = sqlite3_prepare_v3(s->db, sql, -1, SQLITE_PREPARE_PERSISTENT, &s->st[id], NULL);
    if (rc != SQLITE_OK) {
        gp__store_dbfail(s, err, rc, "prepare");
        s->st[id] = NULL;
        return NULL;
    }
    return s->st[id];
}

void gp__store_stmts_finalize(struct gp_store *s)
{
    for (int i = 0; i < GP_ST_COUNT; i++) {
        sqlite3_finalize(s->st[i]);
        s->st[i] = NULL;
    }
}

enum gp_status gp__store_exec(struct gp_store *s, const char *sql, struct gp_store_err *err)
{
    char *msg = NULL;
    int rc = sqlite3_exec(s->db, sql, NULL, NULL, &msg);
    if (rc != SQLITE_OK) {
        enum gp_status st = gp__store_dbfail(s, err, rc, "sql");
        if (msg && err) snprintf(err->msg, sizeof err->msg, "store: %s", msg);
        sqlite3_free(msg);
        return st;
    }
    return GP_OK;
}

void gp__store_fmt_real(double v, char *buf, size_t size)
{
    gp_canon_double(v, buf, size);
}

int gp__store_fsync_dir(const char *path)
{
    int fd = open(path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) return -1;
    int rc = fsync(fd);
    int e = errno;
    close(fd);
    errno = e;
    return rc;
}

int gp__store_bind_json(sqlite3_stmt *st, int i, const json_t *v)
{
    if (!v || json_is_null(v)) return sqlite3_bind_null(st, i);
    if (json_is_integer(v)) return sqlite3_bind_int64(st, i, (sqlite3_int64)json_integer_value(v));
    if (json_is_real(v)) return sqlite3_bind_double(st, i, json_real_value(v));
    if (json_is_true(v)) return sqlite3_bind_int(st, i, 1);
    if (json_is_false(v)) return sqlite3_bind_int(st, i, 0);
    if (json_is_string(v))
        return sqlite3_bind_text(st, i, json_string_value(v), (int)json_string_length(v),
                                 SQLITE_TRANSIENT);
    char *text = gp__store_json_text(v);
    if (!text) return SQLITE_NOMEM;
    return sqlite3_bind_text(st, i, text, -1, free);
}

char *gp__store_json_text(const json_t *v)
{
    return gp_canon_json(v);
}
