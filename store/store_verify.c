/*
 * store_verify.c: `granpipe verify`: the database's integrity check, every object a reusable
 * task depends on re-hashed (or, QUICK, size-checked and re-hashed where its fingerprint does not
 * hold), keys that succeeded twice in one run; orphan objects are listed as harmless. With REPAIR
 * (`verify --repair`) damaged objects are removed and recorded as collected, so their tasks run
 * again.
 */
#include "store_int.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

struct verify {
    gp_store_problem_fn fn;
    void *ctx;
    size_t n;
};

static void report_repaired(struct verify *v, enum gp_store_problem_kind kind, const char *key,
                            const char *sha, const char *msg, int repaired)
{
    struct gp_store_problem p = {kind, key, sha, msg, repaired};
    if (v->fn) v->fn(v->ctx, &p);
    if (kind != GP_STORE_PROBLEM_ORPHAN) v->n++;
}

static void report(struct verify *v, enum gp_store_problem_kind kind, const char *key,
                   const char *sha, const char *msg)
{
    report_repaired(v, kind, key, sha, msg, 0);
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
    if (rc != SQLITE_DONE) return gp__store_dbfail(s, err, rc, "integrity_check");
    return GP_OK;
}

/* One object referred to by uncollected artifacts, as read before any is checked (a repair
 * writes fingerprints and events, which must not disturb the read). */
struct ref {
    char sha[65];
    uint64_t size;
    char *key; /* the first task that uses it */
    int live;  /* a succeeded task uses it: it counts as a result */
    long n_tasks;
    struct gp_store_fingerprint fp;
};

static enum gp_status read_refs(struct gp_store *s, struct ref **out, size_t *n,
                                struct gp_store_err *err)
{
    sqlite3_stmt *q = NULL;
    int rc =
        sqlite3_prepare_v2(s->db,
                           "SELECT a.sha256, a.size, min(a.task_key), max(t.status = 'succeeded'), "
                           "count(DISTINCT a.task_key), f.size, f.mtime_ns, f.ctime_ns, f.inode "
                           "FROM p_artifacts a JOIN p_tasks t ON t.task_key = a.task_key "
                           "LEFT JOIN object_fingerprints f ON f.sha256 = a.sha256 "
                           "WHERE a.collected = 0 GROUP BY a.sha256, a.size ORDER BY a.sha256",
                           -1, &q, NULL);
    size_t cap = 0;
    while (GP_ROWS(rc, q)) {
        const char *sha = (const char *)sqlite3_column_text(q, 0);
        const char *key = (const char *)sqlite3_column_text(q, 2);
        if (!sha) continue;
        if (*n == cap) {
            cap = cap ? 2 * cap : 64;
            struct ref *nv = realloc(*out, cap * sizeof *nv);
            if (!nv) {
                rc = SQLITE_NOMEM;
                break;
            }
            *out = nv;
        }
        struct ref *r = &(*out)[*n];
        snprintf(r->sha, sizeof r->sha, "%s", sha);
        r->size = (uint64_t)sqlite3_column_int64(q, 1);
        if (!(r->key = strdup(key ? key : "?"))) {
            rc = SQLITE_NOMEM;
            break;
        }
        r->live = sqlite3_column_int(q, 3);
        r->n_tasks = (long)sqlite3_column_int64(q, 4);
        gp__store_fp_read(q, 5, &r->fp);
        (*n)++;
    }
    sqlite3_finalize(q);
    if (rc == SQLITE_NOMEM) return gp__store_fail(err, GP_ENOMEM, "store: out of memory");
    if (rc != SQLITE_DONE) return gp__store_dbfail(s, err, rc, "reading artifacts");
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
                                "AND run_id IS NOT NULL GROUP BY task_key, run_id "
                                "HAVING count(*) > 1 ORDER BY task_key",
                                -1, &q, NULL);
    if (rc == SQLITE_OK)
        while ((rc = sqlite3_step(q)) == SQLITE_ROW) {
            char msg[512];
            snprintf(msg, sizeof msg,
                     "task %.64s succeeded %d times in run %.64s: its result was computed more "
                     "than once at a time; the recorded result is the last",
                     (const char *)sqlite3_column_text(q, 0), sqlite3_column_int(q, 2),
                     (const char *)sqlite3_column_text(q, 1));
            report(v, GP_STORE_PROBLEM_DUPLICATE, (const char *)sqlite3_column_text(q, 0), NULL,
                   msg);
        }
    sqlite3_finalize(q);
    if (rc != SQLITE_DONE) return gp__store_dbfail(s, err, rc, "checking for duplicated results");
    return GP_OK;
}

/* REPAIR: record the removal of r (artifact_collected, reason "damaged") in the open
 * transaction and forget its fingerprint; the file is unlinked after the commit. */
static enum gp_status mark_damaged(struct gp_store *s, const struct ref *r,
                                   struct gp_store_err *err)
{
    char payload[200];
    snprintf(payload, sizeof payload,
             "{\"sha256\": \"%s\", \"size\": %" PRIu64 ", \"reason\": \"damaged\"}", r->sha,
             r->size);
    enum gp_status st = gp_store_append(s, NULL, "artifact_collected", NULL, payload, NULL, err);
    return st == GP_OK ? gp__store_fp_drop(s, r->sha, err) : st;
}

/* Every live object of a reusable task; fills the sorted list of referenced names. */
static enum gp_status objects(struct gp_store *s, unsigned flags, struct verify *v, char ***refs,
                              size_t *n_refs, struct gp_store_err *err)
{
    struct ref *r = NULL;
    size_t n = 0;
    int repair = (flags & GP_STORE_VERIFY_REPAIR) != 0;
    enum gp_status st = read_refs(s, &r, &n, err);
    char **msgs = st == GP_OK && n ? calloc(n, sizeof *msgs) : NULL;
    enum gp_store_problem_kind *kinds = msgs ? calloc(n, sizeof *kinds) : NULL;
    if (st == GP_OK && n && !kinds) st = gp__store_fail(err, GP_ENOMEM, "store: out of memory");
    if (st == GP_OK && n && !(*refs = calloc(n, sizeof **refs)))
        st = gp__store_fail(err, GP_ENOMEM, "store: out of memory");
    if (st == GP_OK && repair) st = gp_store_begin(s, err);
    int in_txn = st == GP_OK && repair;
    for (size_t i = 0; i < n && st == GP_OK; i++) {
        if (!((*refs)[i] = strdup(r[i].sha))) {
            st = gp__store_fail(err, GP_ENOMEM, "store: out of memory");
            break;
        }
        *n_refs = i + 1;
        if (!r[i].live) continue; /* only tasks that count as results */
        struct gp_store_artifact a = {.size = r[i].size, .fp = r[i].fp};
        memcpy(a.sha256, r[i].sha, sizeof a.sha256);
        struct gp_store_err e = {{0}};
        enum gp_status cst = gp_store_artifact_check(s, &a, !(flags & GP_STORE_VERIFY_QUICK), &e);
        if (cst == GP_OK) continue;
        if (cst == GP_ESTORE) {
            st = cst;
            *err = e;
            break;
        }
        kinds[i] = cst == GP_ENOTFOUND                 ? GP_STORE_PROBLEM_MISSING
                   : cst == GP_EIO || cst == GP_EINVAL ? GP_STORE_PROBLEM_UNREADABLE
                   : strstr(e.msg, "corrupt")          ? GP_STORE_PROBLEM_HASH
                                                       : GP_STORE_PROBLEM_SIZE;
        int fix = repair && kinds[i] != GP_STORE_PROBLEM_UNREADABLE;
        char fixed[80] = "";
        if (fix)
            snprintf(fixed, sizeof fixed, "; %s%ld task%s will run again",
                     kinds[i] == GP_STORE_PROBLEM_MISSING ? "" : "removed; ", r[i].n_tasks,
                     r[i].n_tasks == 1 ? "" : "s");
        char msg[900];
        snprintf(msg, sizeof msg, "task %s: %s%s", r[i].key, e.msg + 7, fixed); /* no "store: " */
        if (fix) {
            if ((st = mark_damaged(s, &r[i], err)) != GP_OK) break;
            if (!(msgs[i] = strdup(msg)))
                st = gp__store_fail(err, GP_ENOMEM, "store: out of memory");
        } else {
            report(v, kinds[i], r[i].key, r[i].sha, msg);
        }
    }
    if (in_txn) {
        if (st == GP_OK)
            st = gp_store_commit(s, err);
        else
            gp_store_rollback(s, NULL);
    }
    for (size_t i = 0; i < n && msgs; i++) {
        if (!msgs[i]) continue;
        if (st == GP_OK) { /* committed: the file goes (a crash first leaves an orphan) */
            char path[4200];
            if (gp_store_object_path(s, r[i].sha, path, sizeof path) == GP_OK)
                st = gp_store_remove(s, path, err); /* never through a link */
            report_repaired(v, kinds[i], r[i].key, r[i].sha, msgs[i], 1);
        }
        free(msgs[i]);
    }
    for (size_t i = 0; i < n; i++) free(r[i].key);
    free(r);
    free(msgs);
    free(kinds);
    if (st == GP_OK && *n_refs) qsort(*refs, *n_refs, sizeof **refs, cmp_str);
    return st;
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
        /* objects/xx is entered without following a link (open refuses one in objects/) */
        int sfd = openat(dirfd(d), e->d_name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
        DIR *d2 = sfd >= 0 ? fdopendir(sfd) : NULL;
        if (!d2) {
            if (sfd >= 0) close(sfd);
            continue;
        }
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
    if ((flags & GP_STORE_VERIFY_REPAIR) && !s->writable)
        return gp__store_fail(err, GP_EINVAL,
                              "store: verify --repair needs a store opened for "
                              "writing");
    char **refs = NULL;
    size_t n_refs = 0;
    if (n_problems) *n_problems = 0;
    enum gp_status st = integrity(s, &v, err);
    if (st == GP_OK) st = objects(s, flags, &v, &refs, &n_refs, err);
    if (st == GP_OK) st = duplicates(s, &v, err);
    if (st == GP_OK) orphans(s, &v, refs, n_refs);
    for (size_t i = 0; refs && i < n_refs; i++) free(refs[i]);
    free(refs);
    if (n_problems) *n_problems = v.n;
    return st;
}
