/*
 * store_lookup.c: what the planner asks the store: one task's status and artifacts, an in-memory
 * snapshot of every reusable task for a whole plan (with each object's fingerprint), and the tasks
 * left running by a crash.
 */
#include "store_int.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char *const status_names[] = {
    "unknown", "planned", "running", "succeeded", "failed", "interrupted", "skipped",
};

const char *gp_store_task_status_name(enum gp_store_task_status st)
{
    if ((unsigned)st >= sizeof status_names / sizeof status_names[0]) return "unknown";
    return status_names[st];
}

static enum gp_store_task_status parse_status(const char *t)
{
    for (size_t i = 1; t && i < sizeof status_names / sizeof status_names[0]; i++)
        if (!strcmp(t, status_names[i])) return (enum gp_store_task_status)i;
    return GP_STORE_TASK_UNKNOWN;
}

static void copy(char *dst, size_t size, const unsigned char *src)
{
    snprintf(dst, size, "%s", src ? (const char *)src : "");
}

/* Columns (port, sha256, size, format, collected, then the fingerprint's size, mtime_ns, ctime_ns,
 * inode, NULL if none) at offset `col` into a. */
static void read_artifact(sqlite3_stmt *q, int col, struct gp_store_artifact *a)
{
    copy(a->port, sizeof a->port, sqlite3_column_text(q, col));
    copy(a->sha256, sizeof a->sha256, sqlite3_column_text(q, col + 1));
    a->size = (uint64_t)sqlite3_column_int64(q, col + 2);
    copy(a->format, sizeof a->format, sqlite3_column_text(q, col + 3));
    a->collected = sqlite3_column_int(q, col + 4);
    gp__store_fp_read(q, col + 5, &a->fp);
}

enum gp_status gp_store_label_known(struct gp_store *s, const char *key, const char *label,
                                    int *known, struct gp_store_err *err)
{
    sqlite3_stmt *q = gp__store_stmt(
        s, GP_ST_LOOKUP_LABEL, "SELECT 1 FROM p_labels WHERE label = ?1 AND task_key = ?2", err);
    if (!q) return GP_ESTORE;
    sqlite3_bind_text(q, 1, label, -1, SQLITE_STATIC);
    sqlite3_bind_text(q, 2, key, -1, SQLITE_STATIC);
    int rc = sqlite3_step(q);
    sqlite3_reset(q);
    if (rc != SQLITE_ROW && rc != SQLITE_DONE)
        return gp__store_dbfail(s, err, rc, "looking up a label");
    *known = rc == SQLITE_ROW;
    return GP_OK;
}

enum gp_status gp_store_task_lookup(struct gp_store *s, const char *key,
                                    struct gp_store_task_rec *rec, struct gp_store_err *err)
{
    memset(rec, 0, sizeof *rec);
    sqlite3_stmt *q = gp__store_stmt(
        s, GP_ST_LOOKUP_TASK,
        "SELECT status, attempts, coalesce(wall_s, 0) FROM p_tasks WHERE task_key = ?1", err);
    if (!q) return GP_ESTORE;
    sqlite3_bind_text(q, 1, key, -1, SQLITE_STATIC);
    int rc = sqlite3_step(q);
    if (rc == SQLITE_ROW) {
        rec->status = parse_status((const char *)sqlite3_column_text(q, 0));
        rec->attempts = sqlite3_column_int(q, 1);
        rec->wall_s = sqlite3_column_double(q, 2);
    }
    sqlite3_reset(q);
    if (rc == SQLITE_DONE) return GP_OK;
    if (rc != SQLITE_ROW) return gp__store_dbfail(s, err, rc, "looking up a task");

    q = gp__store_stmt(s, GP_ST_LOOKUP_ARTIFACTS,
                       "SELECT a.port, a.sha256, a.size, a.format, a.collected, f.size, "
                       "f.mtime_ns, f.ctime_ns, f.inode FROM p_artifacts a "
                       "LEFT JOIN object_fingerprints f ON f.sha256 = a.sha256 "
                       "WHERE a.task_key = ?1 ORDER BY a.port",
                       err);
    if (!q) return GP_ESTORE;
    sqlite3_bind_text(q, 1, key, -1, SQLITE_STATIC);
    size_t cap = 0;
    int any_collected = 0;
    while ((rc = sqlite3_step(q)) == SQLITE_ROW) {
        if (rec->n_artifacts == cap) {
            cap = cap ? 2 * cap : 4;
            struct gp_store_artifact *v = realloc(rec->artifacts, cap * sizeof *v);
            if (!v) {
                sqlite3_reset(q);
                gp_store_task_rec_free(rec);
                return gp__store_fail(err, GP_ENOMEM, "store: out of memory");
            }
            rec->artifacts = v;
        }
        struct gp_store_artifact *a = &rec->artifacts[rec->n_artifacts++];
        read_artifact(q, 0, a);
        any_collected |= a->collected;
    }
    sqlite3_reset(q);
    if (rc != SQLITE_DONE) {
        gp_store_task_rec_free(rec);
        return gp__store_dbfail(s, err, rc, "looking up artifacts");
    }
    rec->reusable = rec->status == GP_STORE_TASK_SUCCEEDED && !any_collected;
    return GP_OK;
}

void gp_store_task_rec_free(struct gp_store_task_rec *rec)
{
    if (!rec) return;
    free(rec->artifacts);
    rec->artifacts = NULL;
    rec->n_artifacts = 0;
}

struct gp_store_cache {
    struct gp_store_cache_entry *e;
    size_t n, cap;
    struct gp_store_artifact *arts;
    size_t n_arts, cap_arts;
    char *keys; /* all keys, NUL-separated */
    size_t n_keys, cap_keys;
    size_t *key_off, *art_off; /* during load: offsets, turned into pointers at the end */
    int dir_fd[256];           /* objects/xx by xx: 0 not opened yet, else fd + 1 (-1: absent) */
};

static int grow(void **v, size_t *cap, size_t need, size_t elem)
{
    if (need <= *cap) return 0;
    size_t c = *cap ? *cap : 64;
    while (c < need) c *= 2;
    void *nv = realloc(*v, c * elem);
    if (!nv) return -1;
    *v = nv;
    *cap = c;
    return 0;
}

/* A new entry for key; -1 if out of memory. */
static int cache_add(struct gp_store_cache *c, const char *key, size_t klen)
{
    size_t cap = c->cap;
    if (grow((void **)&c->e, &cap, c->n + 1, sizeof *c->e) != 0) return -1;
    size_t cap2 = c->cap;
    if (grow((void **)&c->key_off, &cap2, c->n + 1, sizeof *c->key_off) != 0) return -1;
    size_t cap3 = c->cap;
    if (grow((void **)&c->art_off, &cap3, c->n + 1, sizeof *c->art_off) != 0) return -1;
    c->cap = cap;
    if (grow((void **)&c->keys, &c->cap_keys, c->n_keys + klen + 1, 1) != 0) return -1;
    memcpy(c->keys + c->n_keys, key, klen + 1);
    c->key_off[c->n] = c->n_keys;
    c->art_off[c->n] = c->n_arts;
    c->e[c->n].n_artifacts = 0;
    c->n_keys += klen + 1;
    c->n++;
    return 0;
}

enum gp_status gp_store_cache_load(struct gp_store *s, struct gp_store_cache **out,
                                   struct gp_store_err *err)
{
    *out = NULL;
    struct gp_store_cache *c = calloc(1, sizeof *c);
    if (!c) return gp__store_fail(err, GP_ENOMEM, "store: out of memory");
    /* one statement (one consistent snapshot) over succeeded tasks LEFT JOIN artifacts, in key
     * order, which is the binary search order (SQLite's BINARY collation = strcmp); a task's
     * artifacts in any order (they are found by port), which spares a sort of every row */
    sqlite3_stmt *q = NULL;
    int rc = sqlite3_prepare_v2(s->db,
                                "SELECT t.task_key, a.port, a.sha256, a.size, a.format, "
                                "a.collected, f.size, f.mtime_ns, f.ctime_ns, f.inode "
                                "FROM p_tasks t LEFT JOIN p_artifacts a "
                                "ON a.task_key = t.task_key LEFT JOIN object_fingerprints f "
                                "ON f.sha256 = a.sha256 WHERE t.status = 'succeeded' "
                                "ORDER BY t.task_key",
                                -1, &q, NULL);
    const char *last = NULL;
    int last_bad = 0;
    while (GP_ROWS(rc, q)) {
        const char *key = (const char *)sqlite3_column_text(q, 0);
        size_t klen = (size_t)sqlite3_column_bytes(q, 0);
        if (!key) continue;
        if (!last || strcmp(last, key) != 0) {
            if (last && last_bad) { /* a collected artifact: not a cache hit */
                c->n--;
                c->n_arts = c->art_off[c->n];
            }
            if (cache_add(c, key, klen) != 0) {
                rc = SQLITE_NOMEM;
                break;
            }
            last = c->keys + c->key_off[c->n - 1];
            last_bad = 0;
        }
        if (sqlite3_column_type(q, 2) == SQLITE_NULL) continue; /* a task without artifacts */
        if (grow((void **)&c->arts, &c->cap_arts, c->n_arts + 1, sizeof *c->arts) != 0) {
            rc = SQLITE_NOMEM;
            break;
        }
        read_artifact(q, 1, &c->arts[c->n_arts]);
        last_bad |= c->arts[c->n_arts].collected;
        c->n_arts++;
        c->e[c->n - 1].n_artifacts++;
    }
    if (last && last_bad) {
        c->n--;
        c->n_arts = c->art_off[c->n];
    }
    sqlite3_finalize(q);
    if (rc != SQLITE_DONE) {
        gp_store_cache_free(c);
        if (rc == SQLITE_NOMEM) return gp__store_fail(err, GP_ENOMEM, "store: out of memory");
        return gp__store_dbfail(s, err, rc, "loading the cache");
    }
    for (size_t i = 0; i < c->n; i++) {
        c->e[i].key = c->keys + c->key_off[i];
        c->e[i].artifacts = c->arts + c->art_off[i];
    }
    free(c->key_off);
    free(c->art_off);
    c->key_off = c->art_off = NULL;
    *out = c;
    return GP_OK;
}

const struct gp_store_cache_entry *gp_store_cache_find(const struct gp_store_cache *c,
                                                       const char *key)
{
    size_t lo = 0, hi = c ? c->n : 0;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        int d = strcmp(key, c->e[mid].key);
        if (d == 0) return &c->e[mid];
        if (d < 0)
            hi = mid;
        else
            lo = mid + 1;
    }
    return NULL;
}

size_t gp_store_cache_size(const struct gp_store_cache *c)
{
    return c ? c->n : 0;
}

static int hex_digit(char c)
{
    return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
}

enum gp_status gp_store_cache_artifact_check(struct gp_store_cache *c, struct gp_store *s,
                                             const struct gp_store_artifact *a, int deep,
                                             struct gp_store_err *err)
{
    int hi = hex_digit(a->sha256[0]), lo = hi >= 0 ? hex_digit(a->sha256[1]) : -1;
    if (!c || lo < 0 || s->objects_fd < 0) return gp_store_artifact_check(s, a, deep, err);
    int *slot = &c->dir_fd[hi * 16 + lo];
    if (!*slot) {
        char xx[3] = {a->sha256[0], a->sha256[1], 0}, dir[4200];
        snprintf(dir, sizeof dir, "%s/objects/%s", s->dir, xx);
        struct gp_store_err e2;
        int fd = gp__store_opendir_at(s->objects_fd, xx, dir, &e2);
        if (fd < 0 && errno != ENOENT) {
            if (err) *err = e2;
            return GP_ESTORE;
        }
        *slot = fd < 0 ? -1 : fd + 1;
    }
    return gp__store_object_check_in(s, *slot > 0 ? *slot - 1 : -1, a->sha256, a->size, &a->fp,
                                     deep, err);
}

void gp_store_cache_free(struct gp_store_cache *c)
{
    if (!c) return;
    for (size_t i = 0; i < 256; i++)
        if (c->dir_fd[i] > 0) close(c->dir_fd[i] - 1);
    free(c->e);
    free(c->arts);
    free(c->keys);
    free(c->key_off);
    free(c->art_off);
    free(c);
}

static char *dup_col(sqlite3_stmt *q, int i)
{
    const unsigned char *t = sqlite3_column_text(q, i);
    return t ? strdup((const char *)t) : NULL;
}

enum gp_status gp_store_unfinished(struct gp_store *s, struct gp_store_unfinished **out, size_t *n,
                                   struct gp_store_err *err)
{
    *out = NULL;
    *n = 0;
    sqlite3_stmt *q = NULL;
    int rc = sqlite3_prepare_v2(s->db,
                                "SELECT task_key, run_id, host, coalesce(pid, 0), attempts "
                                "FROM p_tasks WHERE status = 'running' ORDER BY last_seq",
                                -1, &q, NULL);
    size_t cap = 0;
    struct gp_store_unfinished *v = NULL;
    while (GP_ROWS(rc, q)) {
        if (*n == cap) {
            cap = cap ? 2 * cap : 16;
            struct gp_store_unfinished *nv = realloc(v, cap * sizeof *nv);
            if (!nv) {
                rc = SQLITE_NOMEM;
                break;
            }
            v = nv;
        }
        struct gp_store_unfinished *u = &v[(*n)++];
        u->key = dup_col(q, 0);
        u->run_id = dup_col(q, 1);
        u->host = dup_col(q, 2);
        u->pid = sqlite3_column_int64(q, 3);
        u->attempts = sqlite3_column_int(q, 4);
    }
    sqlite3_finalize(q);
    if (rc != SQLITE_DONE) {
        gp_store_unfinished_free(v, *n);
        *n = 0;
        return gp__store_dbfail(s, err, rc, "listing unfinished tasks");
    }
    *out = v;
    return GP_OK;
}

void gp_store_unfinished_free(struct gp_store_unfinished *u, size_t n)
{
    for (size_t i = 0; u && i < n; i++) {
        free(u[i].key);
        free(u[i].run_id);
        free(u[i].host);
    }
    free(u);
}
