/*
 * store_rebuild.c: replaying the event log into fresh projections (gp_store_rebuild) and the
 * canonical digest of the projections that shows a rebuild changed nothing.
 */
#include "store_int.h"

#include "gp_sha256.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum gp_status gp_store_rebuild(struct gp_store *s, int64_t *n_events, struct gp_store_err *err)
{
    if (!s->writable)
        return gp__store_fail(err, GP_EINVAL, "store: rebuild needs a store opened for writing");
    if (s->in_txn) return gp__store_fail(err, GP_EINVAL, "store: rebuild inside a transaction");
    enum gp_status st = gp__store_exec(s, "BEGIN IMMEDIATE", err);
    if (st != GP_OK) return st;
    for (const char *const *t = gp__store_projection_tables; *t && st == GP_OK; t++) {
        char sql[96];
        snprintf(sql, sizeof sql, "DELETE FROM %s", *t);
        st = gp__store_exec(s, sql, err);
    }
    sqlite3_stmt *q = NULL;
    int64_t n = 0;
    if (st == GP_OK) {
        int rc = sqlite3_prepare_v2(s->db,
                                    "SELECT seq, time, run_id, kind, task_key, payload FROM events "
                                    "ORDER BY seq",
                                    -1, &q, NULL);
        if (rc != SQLITE_OK) st = gp__store_dbfail(s, err, rc, "reading events");
    }
    while (st == GP_OK) {
        int rc = sqlite3_step(q);
        if (rc == SQLITE_DONE) break;
        if (rc != SQLITE_ROW) {
            st = gp__store_dbfail(s, err, rc, "reading events");
            break;
        }
        const char *payload = (const char *)sqlite3_column_text(q, 5);
        json_t *p = payload ? json_loads(payload, 0, NULL) : NULL;
        if (json_is_object(p)) /* the API never stores anything else; skip foreign rows */
            st = gp__store_project(s, sqlite3_column_int64(q, 0), sqlite3_column_double(q, 1),
                                   (const char *)sqlite3_column_text(q, 2),
                                   (const char *)sqlite3_column_text(q, 3),
                                   (const char *)sqlite3_column_text(q, 4), p, err);
        json_decref(p);
        n++;
    }
    sqlite3_finalize(q);
    if (st == GP_OK) st = gp__store_exec(s, "COMMIT", err);
    if (st != GP_OK) {
        sqlite3_exec(s->db, "ROLLBACK", NULL, NULL, NULL);
        return st;
    }
    if (n_events) *n_events = n;
    return GP_OK;
}

/* Growable text buffer of lines. */
struct lines {
    char **v;
    size_t n, cap;
};

static int lines_add(struct lines *l, char *line)
{
    if (!line) return -1;
    if (l->n == l->cap) {
        size_t cap = l->cap ? 2 * l->cap : 256;
        char **v = realloc(l->v, cap * sizeof *v);
        if (!v) {
            free(line);
            return -1;
        }
        l->v = v;
        l->cap = cap;
    }
    l->v[l->n++] = line;
    return 0;
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* One row as "table|T:value|..." with typed, exact values. */
static char *row_line(const char *table, sqlite3_stmt *q)
{
    size_t cap = 256, len = 0;
    char *buf = malloc(cap);
    if (!buf) return NULL;
    len = (size_t)snprintf(buf, cap, "%s", table);
    for (int i = 0; i < sqlite3_column_count(q); i++) {
        char num[40];
        const char *v = num;
        char t = 'N';
        switch (sqlite3_column_type(q, i)) {
        case SQLITE_INTEGER:
            t = 'I';
            snprintf(num, sizeof num, "%lld", (long long)sqlite3_column_int64(q, i));
            break;
        case SQLITE_FLOAT:
            t = 'R';
            snprintf(num, sizeof num, "%.17g", sqlite3_column_double(q, i));
            break;
        case SQLITE_NULL:
            num[0] = '\0';
            break;
        default:
            t = 'T';
            v = (const char *)sqlite3_column_text(q, i);
            if (!v) v = "";
        }
        size_t need = len + strlen(v) + 4;
        if (need > cap) {
            while (cap < need) cap *= 2;
            char *nb = realloc(buf, cap);
            if (!nb) {
                free(buf);
                return NULL;
            }
            buf = nb;
        }
        len += (size_t)snprintf(buf + len, cap - len, "\x1f%c%s", t, v);
    }
    return buf;
}

enum gp_status gp_store_projection_digest(struct gp_store *s, char hex[65],
                                          struct gp_store_err *err)
{
    struct lines l = {0};
    enum gp_status st = GP_OK;
    for (const char *const *t = gp__store_projection_tables; *t && st == GP_OK; t++) {
        char sql[96];
        snprintf(sql, sizeof sql, "SELECT * FROM %s", *t);
        sqlite3_stmt *q = NULL;
        int rc = sqlite3_prepare_v2(s->db, sql, -1, &q, NULL);
        while (GP_ROWS(rc, q))
            if (lines_add(&l, row_line(*t, q)) != 0) rc = SQLITE_NOMEM;
        if (rc != SQLITE_DONE) st = gp__store_dbfail(s, err, rc, "reading projections");
        sqlite3_finalize(q);
    }
    size_t total = 1;
    for (size_t i = 0; i < l.n; i++) total += strlen(l.v[i]) + 1;
    char *all = st == GP_OK ? malloc(total) : NULL;
    if (st == GP_OK && !all) st = gp__store_fail(err, GP_ENOMEM, "store: out of memory");
    if (st == GP_OK) {
        qsort(l.v, l.n, sizeof *l.v, cmp_str);
        size_t len = 0;
        for (size_t i = 0; i < l.n; i++) {
            size_t k = strlen(l.v[i]);
            memcpy(all + len, l.v[i], k);
            len += k;
            all[len++] = '\n';
        }
        if (gp_sha256_hex(all, len, hex) != 0)
            st = gp__store_fail(err, GP_EINTERNAL, "store: sha256 failed");
    }
    free(all);
    for (size_t i = 0; i < l.n; i++) free(l.v[i]);
    free(l.v);
    return st;
}
