/*
 * store_preimage.c: task pre-images for `granpipe show`: fetch one, find the closest reusable
 * task of the same stage, and list the leaf fields where two pre-images differ.
 */
#include "store_int.h"

#include <stdlib.h>
#include <string.h>

/* A JSON document flattened to sorted (path, compact value) leaves. */
struct leaf {
    char *path;
    char *value;
};
struct flat {
    struct leaf *v;
    size_t n, cap;
    int oom;
};

static void flat_free(struct flat *f)
{
    for (size_t i = 0; i < f->n; i++) {
        free(f->v[i].path);
        free(f->v[i].value);
    }
    free(f->v);
    memset(f, 0, sizeof *f);
}

static void flat_add(struct flat *f, const char *path, const json_t *v)
{
    if (f->oom) return;
    if (f->n == f->cap) {
        size_t cap = f->cap ? 2 * f->cap : 32;
        struct leaf *nv = realloc(f->v, cap * sizeof *nv);
        if (!nv) {
            f->oom = 1;
            return;
        }
        f->v = nv;
        f->cap = cap;
    }
    char *p = strdup(path);
    char *val = gp__store_json_text(v);
    if (!p || !val) {
        free(p);
        free(val);
        f->oom = 1;
        return;
    }
    f->v[f->n].path = p;
    f->v[f->n].value = val;
    f->n++;
}

static void flatten(struct flat *f, const char *prefix, const json_t *v)
{
    size_t plen = strlen(prefix);
    if (json_is_object(v) && json_object_size(v) > 0) {
        const char *k;
        json_t *x;
        json_object_foreach((json_t *)v, k, x)
        {
            size_t n = plen + strlen(k) + 2;
            char *p = malloc(n);
            if (!p) {
                f->oom = 1;
                return;
            }
            snprintf(p, n, "%s%s%s", prefix, plen ? "." : "", k);
            flatten(f, p, x);
            free(p);
        }
    } else if (json_is_array(v) && json_array_size(v) > 0) {
        size_t i;
        json_t *x;
        json_array_foreach(v, i, x)
        {
            size_t n = plen + 24;
            char *p = malloc(n);
            if (!p) {
                f->oom = 1;
                return;
            }
            snprintf(p, n, "%s[%zu]", prefix, i);
            flatten(f, p, x);
            free(p);
        }
    } else {
        flat_add(f, plen ? prefix : "(root)", v);
    }
}

static int cmp_leaf(const void *a, const void *b)
{
    return strcmp(((const struct leaf *)a)->path, ((const struct leaf *)b)->path);
}

static int flat_parse(struct flat *f, const char *text)
{
    memset(f, 0, sizeof *f);
    json_t *j = text ? json_loads(text, JSON_DECODE_ANY, NULL) : NULL;
    if (!j) return -1;
    flatten(f, "", j);
    json_decref(j);
    if (f->oom) {
        flat_free(f);
        return -1;
    }
    qsort(f->v, f->n, sizeof *f->v, cmp_leaf);
    return 0;
}

static long flat_diff(const struct flat *a, const struct flat *b, gp_store_diff_fn fn, void *ctx)
{
    size_t i = 0, j = 0;
    long n = 0;
    while (i < a->n || j < b->n) {
        int d = i >= a->n ? 1 : j >= b->n ? -1 : strcmp(a->v[i].path, b->v[j].path);
        if (d < 0) {
            if (fn) fn(ctx, a->v[i].path, a->v[i].value, NULL);
            i++, n++;
        } else if (d > 0) {
            if (fn) fn(ctx, b->v[j].path, NULL, b->v[j].value);
            j++, n++;
        } else {
            if (strcmp(a->v[i].value, b->v[j].value) != 0) {
                if (fn) fn(ctx, a->v[i].path, a->v[i].value, b->v[j].value);
                n++;
            }
            i++, j++;
        }
    }
    return n;
}

long gp_store_preimage_diff(const char *a_json, const char *b_json, gp_store_diff_fn fn, void *ctx)
{
    struct flat a, b;
    if (flat_parse(&a, a_json) != 0) return -1;
    if (flat_parse(&b, b_json) != 0) {
        flat_free(&a);
        return -1;
    }
    long n = flat_diff(&a, &b, fn, ctx);
    flat_free(&a);
    flat_free(&b);
    return n;
}

static char *dup_text(sqlite3_stmt *q, int i)
{
    const unsigned char *t = sqlite3_column_text(q, i);
    return t ? strdup((const char *)t) : NULL;
}

enum gp_status gp_store_preimage(struct gp_store *s, const char *key, char **preimage, char **stage,
                                 struct gp_store_err *err)
{
    *preimage = NULL;
    if (stage) *stage = NULL;
    sqlite3_stmt *q = NULL;
    int rc = sqlite3_prepare_v2(s->db, "SELECT preimage, stage FROM p_tasks WHERE task_key = ?1",
                                -1, &q, NULL);
    if (rc == SQLITE_OK) {
        sqlite3_bind_text(q, 1, key, -1, SQLITE_STATIC);
        rc = sqlite3_step(q);
    }
    enum gp_status st = GP_OK;
    if (rc == SQLITE_ROW && sqlite3_column_type(q, 0) != SQLITE_NULL) {
        *preimage = dup_text(q, 0);
        if (stage) *stage = dup_text(q, 1);
        if (!*preimage) st = gp__store_fail(err, GP_ENOMEM, "store: out of memory");
    } else if (rc == SQLITE_ROW || rc == SQLITE_DONE) {
        st = gp__store_fail(err, GP_ENOTFOUND, "store: task %s was never planned", key);
    } else {
        st = gp__store_dbfail(s, err, rc, "reading a pre-image");
    }
    sqlite3_finalize(q);
    return st;
}

enum gp_status gp_store_closest(struct gp_store *s, const char *stage, const char *preimage_json,
                                const char *exclude_key, char **key, char **closest_preimage,
                                size_t *n_diff, struct gp_store_err *err)
{
    *key = NULL;
    *closest_preimage = NULL;
    *n_diff = 0;
    struct flat target;
    if (flat_parse(&target, preimage_json) != 0)
        return gp__store_fail(err, GP_EINVAL, "store: the pre-image is not JSON");
    sqlite3_stmt *q = NULL;
    int rc = sqlite3_prepare_v2(
        s->db,
        "SELECT t.task_key, t.preimage FROM p_tasks t WHERE t.stage = ?1 "
        "AND t.status = 'succeeded' AND t.preimage IS NOT NULL AND t.task_key IS NOT ?2 "
        "AND NOT EXISTS (SELECT 1 FROM p_artifacts a WHERE a.task_key = t.task_key "
        "AND a.collected) ORDER BY t.last_seq DESC",
        -1, &q, NULL);
    if (rc == SQLITE_OK) {
        sqlite3_bind_text(q, 1, stage, -1, SQLITE_STATIC);
        if (exclude_key)
            sqlite3_bind_text(q, 2, exclude_key, -1, SQLITE_STATIC);
        else
            sqlite3_bind_null(q, 2);
    }
    long best = -1;
    enum gp_status st = GP_OK;
    while (GP_ROWS(rc, q)) {
        struct flat cand;
        if (flat_parse(&cand, (const char *)sqlite3_column_text(q, 1)) != 0) continue;
        long d = flat_diff(&target, &cand, NULL, NULL);
        flat_free(&cand);
        if (best >= 0 && d >= best) continue;
        free(*key);
        free(*closest_preimage);
        *key = dup_text(q, 0);
        *closest_preimage = dup_text(q, 1);
        best = d;
        if (d == 0) break;
    }
    if (rc != SQLITE_DONE && rc != SQLITE_ROW)
        st = gp__store_dbfail(s, err, rc, "searching pre-images");
    else if (best < 0)
        st = gp__store_fail(err, GP_ENOTFOUND, "store: no reusable task of stage %s", stage);
    else if (!*key || !*closest_preimage)
        st = gp__store_fail(err, GP_ENOMEM, "store: out of memory");
    sqlite3_finalize(q);
    flat_free(&target);
    if (st != GP_OK) {
        free(*key);
        free(*closest_preimage);
        *key = *closest_preimage = NULL;
        return st;
    }
    *n_diff = (size_t)best;
    return GP_OK;
}
