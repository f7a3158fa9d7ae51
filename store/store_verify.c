/*
 * store_verify.c: `granpipe verify`: the database's integrity check, every object a reusable
 * task depends on re-hashed (or size-checked), keys that succeeded twice in one run; orphan
 * objects are listed as harmless.
 */
#include "store_internal.h"

#include <dirent.h>
#include <stdlib.h>
#include <string.h>

struct verify {
    gp_store_problem_fn fn;
    void *ctx;
    size_t n;
};

static void report(struct verify *v, enum gp_store_problem_kind kind, const char *key,
                   const char *sha, const char *msg)
{
    struct gp_store_problem p = {kind, key, sha, msg};
    if (v->fn) v->fn(v->ctx, &p);
    if (kind != GP_STORE_PROBLEM_ORPHAN) v->n++;
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static enum gp_status integrity(struct gp_store *s, struct verify *v, struct gp_store_err *err)
{
    sqlite3_stmt *q = NULL;
    int rc = sqlite3_prepare_v2(s->db, "PRAGMA integrity_check", -1, &q, NULL);
    while (GP_ROWS(rc, q)) {
        const char *t = (const char *)sqlite3_column_text(q, 0);
        if (t && strcmp(t, "ok") != 0) {
            char msg[512];
            snprintf(msg, sizeof msg, "store.db: %s", t);
            report(v, GP_STORE_PROBLEM_INTEGRITY, NULL, NULL, msg);
        }
    }
    sqlite3_finalize(q);
    if (rc != SQLITE_DONE) return gp_store_dbfail_(s, err, rc, "integrity_check");
    return GP_OK;
}

/* Every live object of a reusable task; fills the sorted list of referenced names. */
static enum gp_status objects(struct gp_store *s, unsigned flags, struct verify *v, char ***refs,
                              size_t *n_refs, struct gp_store_err *err)
{
    sqlite3_stmt *q = NULL;
    int rc =
        sqlite3_prepare_v2(s->db,
                           "SELECT a.sha256, a.size, min(a.task_key), max(t.status = 'succeeded') "
                           "FROM p_artifacts a JOIN p_tasks t ON t.task_key = a.task_key "
                           "WHERE a.collected = 0 GROUP BY a.sha256, a.size ORDER BY a.sha256",
                           -1, &q, NULL);
    size_t cap = 0;
    while (GP_ROWS(rc, q)) {
        const char *sha = (const char *)sqlite3_column_text(q, 0);
        const char *key = (const char *)sqlite3_column_text(q, 2);
        if (!sha) continue;
        if (*n_refs == cap) {
            cap = cap ? 2 * cap : 64;
            char **nv = realloc(*refs, cap * sizeof *nv);
            if (!nv) {
                rc = SQLITE_NOMEM;
                break;
            }
            *refs = nv;
        }
        if (!((*refs)[*n_refs] = strdup(sha))) {
            rc = SQLITE_NOMEM;
            break;
        }
        (*n_refs)++;
        if (!sqlite3_column_int(q, 3)) continue; /* only tasks that count as results */
        struct gp_store_err e;
        enum gp_status st = gp_store_object_check(s, sha, (uint64_t)sqlite3_column_int64(q, 1),
                                                  !(flags & GP_STORE_VERIFY_QUICK), &e);
        enum gp_store_problem_kind kind = st == GP_ENOTFOUND ? GP_STORE_PROBLEM_MISSING
                                          : st == GP_EIO || st == GP_EINVAL
                                              ? GP_STORE_PROBLEM_UNREADABLE
                                          : strstr(e.msg, "corrupt") ? GP_STORE_PROBLEM_HASH
                                                                     : GP_STORE_PROBLEM_SIZE;
        if (st != GP_OK) {
            char msg[700];
            snprintf(msg, sizeof msg, "task %s: %s", key ? key : "?", e.msg + 7); /* no "store: " */
            report(v, kind, key, sha, msg);
        }
    }
    sqlite3_finalize(q);
    if (rc == SQLITE_NOMEM) return gp_store_fail_(err, GP_ENOMEM, "store: out of memory");
    if (rc != SQLITE_DONE) return gp_store_dbfail_(s, err, rc, "reading artifacts");
    if (*n_refs) qsort(*refs, *n_refs, sizeof **refs, cmp_str); /* qsort(NULL, 0): UB */
    return GP_OK;
}

/* A key with two task_succeeded events in one run was computed twice at once (a second success
 * in a later run is a recomputation, --verify-cache or a repair, and is fine). */
static enum gp_status duplicates(struct gp_store *s, struct verify *v, struct gp_store_err *err)
{
    sqlite3_stmt *q = NULL;
    int rc = sqlite3_prepare_v2(s->db,
                                "SELECT task_key, run_id, count(*) FROM events "
                                "WHERE kind = 'task_succeeded' AND task_key IS NOT NULL "
                                "GROUP BY task_key, run_id HAVING count(*) > 1 ORDER BY task_key",
                                -1, &q, NULL);
    while (rc == SQLITE_OK && (rc = sqlite3_step(q)) == SQLITE_ROW) {
        const char *key = (const char *)sqlite3_column_text(q, 0);
        const char *run = (const char *)sqlite3_column_text(q, 1);
        char msg[512];
        snprintf(msg, sizeof msg,
                 "task %.64s succeeded %d times in run %.64s: its result was computed more than "
                 "once at a time; the recorded result is the last",
                 key, sqlite3_column_int(q, 2), run ? run : "(none)");
        report(v, GP_STORE_PROBLEM_DUPLICATE, key, NULL, msg);
    }
    sqlite3_finalize(q);
    if (rc != SQLITE_DONE) return gp_store_dbfail_(s, err, rc, "checking for duplicated results");
    return GP_OK;
}

static void orphans(struct gp_store *s, struct verify *v, char **refs, size_t n_refs)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/objects", s->dir);
    DIR *d = opendir(path);
    if (!d) return;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (strlen(e->d_name) != 2 || e->d_name[0] == '.') continue;
        char sub[4300];
        snprintf(sub, sizeof sub, "%s/%s", path, e->d_name);
        DIR *d2 = opendir(sub);
        if (!d2) continue;
        struct dirent *f;
        while ((f = readdir(d2))) {
            if (strlen(f->d_name) != 64 || f->d_name[0] == '.') continue;
            const char *name = f->d_name;
            if (n_refs && bsearch(&name, refs, n_refs, sizeof *refs, cmp_str)) continue;
            char msg[512];
            snprintf(msg, sizeof msg, "objects/%s/%.80s is not used by any task (gc removes it)",
                     e->d_name, name);
            report(v, GP_STORE_PROBLEM_ORPHAN, NULL, name, msg);
        }
        closedir(d2);
    }
    closedir(d);
}

enum gp_status gp_store_verify(struct gp_store *s, unsigned flags, gp_store_problem_fn fn,
                               void *ctx, size_t *n_problems, struct gp_store_err *err)
{
    struct verify v = {fn, ctx, 0};
    char **refs = NULL;
    size_t n_refs = 0;
    if (n_problems) *n_problems = 0;
    enum gp_status st = integrity(s, &v, err);
    if (st == GP_OK) st = objects(s, flags, &v, &refs, &n_refs, err);
    if (st == GP_OK) st = duplicates(s, &v, err);
    if (st == GP_OK) orphans(s, &v, refs, n_refs);
    for (size_t i = 0; i < n_refs; i++) free(refs[i]);
    free(refs);
    if (n_problems) *n_problems = v.n;
    return st;
}
