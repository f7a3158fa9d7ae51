/* store_util.c: error messages, the prepared-statement cache and small helpers of the store. */
#include "store_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

enum gp_status gp_store_fail_(struct gp_store_err *err, enum gp_status status, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->msg, sizeof err->msg, fmt, ap);
        va_end(ap);
    }
    return status;
}

enum gp_status gp_store_dbfail_(struct gp_store *s, struct gp_store_err *err, int rc,
                                const char *what)
{
    enum gp_status st = GP_ESTORE;
    int prim = rc & 0xff;
    if (prim == SQLITE_NOMEM) st = GP_ENOMEM;
    if (prim == SQLITE_IOERR || prim == SQLITE_FULL || prim == SQLITE_CANTOPEN) st = GP_EIO;
    const char *msg = s && s->db ? sqlite3_errmsg(s->db) : sqlite3_errstr(rc);
    if (prim == SQLITE_BUSY || prim == SQLITE_LOCKED)
        return gp_store_fail_(err, st, "store: %s: the database is busy (%s)", what, msg);
    return gp_store_fail_(err, st, "store: %s: %s", what, msg);
}

sqlite3_stmt *gp_store_stmt_(struct gp_store *s, enum gp_stmt_id id, const char *sql,
                             struct gp_store_err *err)
{
    sqlite3_stmt *st = s->st[id];
    if (st) return st;
    int rc = sqlite3_prepare_v3(s->db, sql, -1, SQLITE_PREPARE_PERSISTENT, &s->st[id], NULL);
    if (rc != SQLITE_OK) {
        gp_store_dbfail_(s, err, rc, "prepare");
        s->st[id] = NULL;
        return NULL;
    }
    return s->st[id];
}

void gp_store_stmts_finalize_(struct gp_store *s)
{
    for (int i = 0; i < GP_ST_COUNT; i++) {
        sqlite3_finalize(s->st[i]);
        s->st[i] = NULL;
    }
}

enum gp_status gp_store_exec_(struct gp_store *s, const char *sql, struct gp_store_err *err)
{
    char *msg = NULL;
    int rc = sqlite3_exec(s->db, sql, NULL, NULL, &msg);
    if (rc != SQLITE_OK) {
        enum gp_status st = gp_store_dbfail_(s, err, rc, "sql");
        if (msg && err) snprintf(err->msg, sizeof err->msg, "store: %s", msg);
        sqlite3_free(msg);
        return st;
    }
    return GP_OK;
}

void gp_store_fmt_real_(double v, char *buf, size_t size)
{
    for (int prec = 15; prec <= 17; prec++) {
        snprintf(buf, size, "%.*g", prec, v);
        if (strtod(buf, NULL) == v) break;
    }
    /* keep a visible decimal point or exponent so the value reads back as a real */
    if (!strpbrk(buf, ".eEn") && strlen(buf) + 3 <= size) strcat(buf, ".0");
}

int gp_store_fsync_dir_(const char *path)
{
    int fd = open(path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) return -1;
    int rc = fsync(fd);
    int e = errno;
    close(fd);
    errno = e;
    return rc;
}

int gp_store_bind_json_(sqlite3_stmt *st, int i, const json_t *v)
{
    if (!v || json_is_null(v)) return sqlite3_bind_null(st, i);
    if (json_is_integer(v)) return sqlite3_bind_int64(st, i, (sqlite3_int64)json_integer_value(v));
    if (json_is_real(v)) return sqlite3_bind_double(st, i, json_real_value(v));
    if (json_is_true(v)) return sqlite3_bind_int(st, i, 1);
    if (json_is_false(v)) return sqlite3_bind_int(st, i, 0);
    if (json_is_string(v))
        return sqlite3_bind_text(st, i, json_string_value(v), (int)json_string_length(v),
                                 SQLITE_TRANSIENT);
    char *text = gp_store_json_text_(v);
    if (!text) return SQLITE_NOMEM;
    return sqlite3_bind_text(st, i, text, -1, free);
}

/* Growable string for gp_store_json_text_. */
struct sbuf {
    char *p;
    size_t n, cap;
    int oom;
};

static void sb_add(struct sbuf *b, const char *s, size_t k)
{
    if (b->oom) return;
    if (b->n + k + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 64;
        while (cap < b->n + k + 1) cap *= 2;
        char *np = realloc(b->p, cap);
        if (!np) {
            b->oom = 1;
            return;
        }
        b->p = np;
        b->cap = cap;
    }
    memcpy(b->p + b->n, s, k);
    b->n += k;
    b->p[b->n] = '\0';
}

static int cmp_key(const void *a, const void *b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

static void json_text(struct sbuf *b, const json_t *v)
{
    char num[48];
    if (json_is_object(v)) {
        size_t n = json_object_size(v), i = 0;
        const char **keys = malloc((n + 1) * sizeof *keys);
        if (!keys) {
            b->oom = 1;
            return;
        }
        const char *k;
        json_t *x;
        json_object_foreach((json_t *)v, k, x) keys[i++] = k;
        qsort(keys, n, sizeof *keys, cmp_key);
        sb_add(b, "{", 1);
        for (i = 0; i < n; i++) {
            if (i) sb_add(b, ",", 1);
            json_t *ks = json_string(keys[i]);
            json_text(b, ks);
            json_decref(ks);
            sb_add(b, ":", 1);
            json_text(b, json_object_get(v, keys[i]));
        }
        sb_add(b, "}", 1);
        free(keys);
    } else if (json_is_array(v)) {
        sb_add(b, "[", 1);
        for (size_t i = 0; i < json_array_size(v); i++) {
            if (i) sb_add(b, ",", 1);
            json_text(b, json_array_get(v, i));
        }
        sb_add(b, "]", 1);
    } else if (json_is_real(v)) {
        gp_store_fmt_real_(json_real_value(v), num, sizeof num);
        sb_add(b, num, strlen(num));
    } else {
        char *t = json_dumps(v, JSON_COMPACT | JSON_ENCODE_ANY);
        if (!t) {
            b->oom = 1;
            return;
        }
        sb_add(b, t, strlen(t));
        free(t);
    }
}

char *gp_store_json_text_(const json_t *v)
{
    struct sbuf b = {0};
    json_text(&b, v);
    if (b.oom) {
        free(b.p);
        return NULL;
    }
    return b.p;
}
