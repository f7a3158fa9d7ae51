/*
 * cmd_archive.c: `granpipe archive export FILE.tar [TASK|PIPELINE...]` and `granpipe archive
 * import FILE.tar`: results that travel between stores. An archive is a tar file (libarchive,
 * pax/ustar) holding, in this order:
 *
 *     granpipe-archive.json   manifest: format, version, tasks {key, label, stage}, objects
 *                             {sha256, size, included}
 *     events.jsonl            the tasks' events, one JSON object a line, in their store's order:
 *                             {seq, time, run_id, kind, task_key, payload (the stored text)}
 *     objects/<sha256>        the objects that are included
 *
 * Export takes the named tasks and everything upstream of them (their lineage closure), each with
 * its task_planned events and the task_started and task_succeeded of its current result, plus the
 * run_started/run_finished/run_interrupted events of those runs. Import treats the file as
 * untrusted: only regular entries with exactly these names, sizes checked against the manifest,
 * every object hashed before it is linked in (never replacing a file), every event validated
 * before any is appended. Events go through gp_store_append_at() (the normal append and
 * projection path) in one transaction; an event already in the log (same time, run, kind, task
 * and payload) is not appended again, so importing twice adds nothing.
 */
#include "cli.h"
#include "gp_exec.h"

#include <archive.h>
#include <archive_entry.h>
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <jansson.h>
#include <openssl/evp.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define ARCHIVE_FORMAT   "granpipe-archive"
#define ARCHIVE_VERSION  1
#define MANIFEST_NAME    "granpipe-archive.json"
#define EVENTS_NAME      "events.jsonl"
#define MANIFEST_MAX     (64ull << 20) /* bytes a manifest may have */
#define EVENTS_MAX       (1ull << 30)  /* bytes the event file may have */
#define DEFAULT_LARGE    (16ull << 20) /* --without-large without a size */
#define PAYLOAD_MAX_TEXT (64u << 20)

/* libarchive is opened when an archive command runs (dlopen), not linked: linked, it and the
 * dozen libraries it pulls in (ICU, libxml2, libstdc++, the compressors) would be loaded by
 * every granpipe process, and every fork of a task would copy their page tables (measured: ~4
 * ms per process start-up, ~0.1 ms per fork). The functions used, through pointers p_NAME: */
#define GP__ARCHIVE_FUNCS(X)                                                                       \
    X(archive_entry_filetype)                                                                      \
    X(archive_entry_free)                                                                          \
    X(archive_entry_hardlink)                                                                      \
    X(archive_entry_new)                                                                           \
    X(archive_entry_pathname)                                                                      \
    X(archive_entry_set_filetype)                                                                  \
    X(archive_entry_set_mtime)                                                                     \
    X(archive_entry_set_pathname)                                                                  \
    X(archive_entry_set_perm)                                                                      \
    X(archive_entry_set_size)                                                                      \
    X(archive_entry_size)                                                                          \
    X(archive_entry_size_is_set)                                                                   \
    X(archive_entry_symlink)                                                                       \
    X(archive_error_string)                                                                        \
    X(archive_read_data)                                                                           \
    X(archive_read_free)                                                                           \
    X(archive_read_new)                                                                            \
    X(archive_read_next_header)                                                                    \
    X(archive_read_open_filename)                                                                  \
    X(archive_read_support_filter_gzip)                                                            \
    X(archive_read_support_filter_xz)                                                              \
    X(archive_read_support_format_tar)                                                             \
    X(archive_write_close)                                                                         \
    X(archive_write_data)                                                                          \
    X(archive_write_fail)                                                                          \
    X(archive_write_free)                                                                          \
    X(archive_write_header)                                                                        \
    X(archive_write_new)                                                                           \
    X(archive_write_open_filename)                                                                 \
    X(archive_write_set_format_pax_restricted)
#define GP__AR_POINTER(f) static __typeof__(f) *p_##f;
GP__ARCHIVE_FUNCS(GP__AR_POINTER)

/* Open libarchive (3.x: soname libarchive.so.13) and look its functions up, once. Returns 0,
 * or -1 after saying why. */
static int archive_lib_open(void)
{
    static void *lib;
    if (lib) return 0;
    const char *names[] = {"libarchive.so.13", "libarchive.so"};
    for (size_t i = 0; !lib && i < sizeof names / sizeof *names; i++)
        lib = dlopen(names[i], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        const char *why = dlerror();
        gp_cli_fail("archive: cannot open libarchive: %s", why ? why : "dlopen failed");
        return -1;
    }
#define GP__AR_LOOKUP(f)                                                                           \
    if (!(p_##f = (__typeof__(f) *)(uintptr_t)dlsym(lib, #f))) {                                   \
        gp_cli_fail("archive: libarchive has no %s", #f);                                          \
        dlclose(lib);                                                                              \
        lib = NULL;                                                                                \
        return -1;                                                                                 \
    }
    GP__ARCHIVE_FUNCS(GP__AR_LOOKUP)
    return 0;
}

static int is_hex64(const char *h)
{
    if (!h || strlen(h) != 64) return 0;
    for (const char *p = h; *p; p++)
        if (!((*p >= '0' && *p <= '9') || (*p >= 'a' && *p <= 'f'))) return 0;
    return 1;
}

/* ------------------------------------------------------------------------------------------
 * A set of 64-hex keys (open addressing): task keys, object names, run ids by index.
 * ---------------------------------------------------------------------------------------- */

struct keyset {
    char **keys; /* insertion order */
    size_t n, cap;
    size_t *slot; /* index + 1, 0 = empty */
    size_t nslot;
};

static uint64_t hash_str(const char *s)
{
    uint64_t h = 1469598103934665603ull;
    for (; *s; s++) h = (h ^ (unsigned char)*s) * 1099511628211ull;
    return h;
}

/* Index of k, or -1. */
static long keyset_find(const struct keyset *ks, const char *k)
{
    if (!ks->nslot) return -1;
    for (size_t i = hash_str(k) & (ks->nslot - 1);; i = (i + 1) & (ks->nslot - 1)) {
        if (!ks->slot[i]) return -1;
        if (!strcmp(ks->keys[ks->slot[i] - 1], k)) return (long)(ks->slot[i] - 1);
    }
}

/* Add k (copied) if absent; returns its index, or -1 when out of memory. */
static long keyset_add(struct keyset *ks, const char *k)
{
    long f = keyset_find(ks, k);
    if (f >= 0) return f;
    if (2 * (ks->n + 1) > ks->nslot) {
        size_t ns = ks->nslot ? 2 * ks->nslot : 64;
        size_t *sl = calloc(ns, sizeof *sl);
        if (!sl) return -1;
        for (size_t j = 0; j < ks->n; j++) {
            size_t i = hash_str(ks->keys[j]) & (ns - 1);
            while (sl[i]) i = (i + 1) & (ns - 1);
            sl[i] = j + 1;
        }
        free(ks->slot);
        ks->slot = sl;
        ks->nslot = ns;
    }
    if (ks->n == ks->cap) {
        size_t nc = ks->cap ? 2 * ks->cap : 64;
        char **nk = realloc(ks->keys, nc * sizeof *nk);
        if (!nk) return -1;
        ks->keys = nk;
        ks->cap = nc;
    }
    char *dup = strdup(k);
    if (!dup) return -1;
    ks->keys[ks->n] = dup;
    size_t i = hash_str(k) & (ks->nslot - 1);
    while (ks->slot[i]) i = (i + 1) & (ks->nslot - 1);
    ks->slot[i] = ++ks->n;
    return (long)(ks->n - 1);
}

static void keyset_free(struct keyset *ks)
{
    for (size_t i = 0; i < ks->n; i++) free(ks->keys[i]);
    free(ks->keys);
    free(ks->slot);
    memset(ks, 0, sizeof *ks);
}

/* "16M", "200k", "1G", "5000" (bytes; K, M, G are powers of 1024). -1 if malformed. */
static int parse_size(const char *s, uint64_t *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || !(v >= 0)) return -1;
    double mul = 1;
    if (*end == 'k' || *end == 'K')
        mul = 1024.0, end++;
    else if (*end == 'm' || *end == 'M')
        mul = 1048576.0, end++;
    else if (*end == 'g' || *end == 'G')
        mul = 1073741824.0, end++;
    if (*end == 'B' || *end == 'b') end++;
    if (*end || v * mul > 1.8e19) return -1;
    *out = (uint64_t)(v * mul);
    return 0;
}

static void human_size(uint64_t b, char *buf, size_t n)
{
    if (b >= (1ull << 30))
        snprintf(buf, n, "%.1f GiB", (double)b / (double)(1ull << 30));
    else if (b >= (1ull << 20))
        snprintf(buf, n, "%.1f MiB", (double)b / (double)(1ull << 20));
    else if (b >= 1024)
        snprintf(buf, n, "%.1f KiB", (double)b / 1024.0);
    else
        snprintf(buf, n, "%llu B", (unsigned long long)b);
}

/* ------------------------------------------------------------------------------------------
 * export
 * ---------------------------------------------------------------------------------------- */

struct ex_task {
    char key[65];
    char *label, *stage, *status;
};

struct ex_object {
    char sha256[65];
    uint64_t size;
    int included;
    const char *reason; /* why not included (static) */
};

struct exporter {
    struct ex_task *tasks;
    size_t n_tasks, cap_tasks;
    json_t *events;          /* array of event objects */
    struct keyset collected; /* objects some exported task's artifact row marks collected */
    int oom;
};

static char *dup_or_null(const char *s)
{
    return s ? strdup(s) : NULL;
}

static int task_row(void *ctx, const struct gp_store_row *r)
{
    struct exporter *x = ctx;
    if (x->n_tasks == x->cap_tasks) {
        size_t nc = x->cap_tasks ? 2 * x->cap_tasks : 64;
        struct ex_task *nt = realloc(x->tasks, nc * sizeof *nt);
        if (!nt) return x->oom = 1;
        x->tasks = nt;
        x->cap_tasks = nc;
    }
    struct ex_task *t = &x->tasks[x->n_tasks++];
    snprintf(t->key, sizeof t->key, "%s", r->text[0] ? r->text[0] : "");
    t->label = dup_or_null(r->text[1]);
    t->stage = dup_or_null(r->text[2]);
    t->status = dup_or_null(r->text[3]);
    return 0;
}

static int event_row(void *ctx, const struct gp_store_row *r)
{
    struct exporter *x = ctx;
    json_t *e = json_pack("{s:I, s:f, s:s?, s:s, s:s?, s:s}", "seq", (json_int_t)r->ival[0], "time",
                          r->rval[1], "run_id", r->text[2], "kind", r->text[3], "task_key",
                          r->text[4], "payload", r->text[5] ? r->text[5] : "{}");
    if (!e || json_array_append_new(x->events, e) != 0) return x->oom = 1;
    return 0;
}

static int collected_row(void *ctx, const struct gp_store_row *r)
{
    struct exporter *x = ctx;
    if (r->text[0] && keyset_add(&x->collected, r->text[0]) < 0) return x->oom = 1;
    return 0;
}

/* The closure CTE `c(k)` over the seed keys. Returns malloc'd SQL text (prefix only). */
static char *closure_cte(const struct keyset *seeds)
{
    size_t cap = 256 + seeds->n * 72;
    char *sql = malloc(cap);
    if (!sql) return NULL;
    size_t n = (size_t)snprintf(sql, cap, "WITH RECURSIVE c(k) AS (VALUES ");
    for (size_t i = 0; i < seeds->n; i++)
        n += (size_t)snprintf(sql + n, cap - n, "%s('%s')", i ? "," : "", seeds->keys[i]);
    snprintf(sql + n, cap - n,
             " UNION SELECT l.input_key FROM lineage l JOIN c ON l.key = c.k "
             "WHERE l.input_key IS NOT NULL) ");
    return sql;
}

static char *concat(const char *a, const char *b)
{
    size_t na = strlen(a), nb = strlen(b);
    char *r = malloc(na + nb + 1);
    if (!r) return NULL;
    memcpy(r, a, na);
    memcpy(r + na, b, nb + 1);
    return r;
}

/* Write one regular entry header. */
static int put_header(struct archive *a, const char *name, uint64_t size, time_t mtime)
{
    struct archive_entry *e = p_archive_entry_new();
    if (!e) return -1;
    p_archive_entry_set_pathname(e, name);
    p_archive_entry_set_filetype(e, AE_IFREG);
    p_archive_entry_set_perm(e, 0444);
    p_archive_entry_set_size(e, (la_int64_t)size);
    p_archive_entry_set_mtime(e, mtime, 0);
    int rc = p_archive_write_header(a, e);
    p_archive_entry_free(e);
    return rc == ARCHIVE_OK ? 0 : -1;
}

static int put_data(struct archive *a, const char *buf, size_t n)
{
    while (n) {
        la_ssize_t w = p_archive_write_data(a, buf, n);
        if (w <= 0) return -1;
        buf += w;
        n -= (size_t)w;
    }
    return 0;
}

/* Copy the object into the archive, hashing it on the way: a store object whose bytes do not hash
 * to its name is never exported. */
static int put_object(struct archive *a, struct gp_store *s, const struct ex_object *o,
                      time_t mtime)
{
    char rel[128], name[96];
    snprintf(rel, sizeof rel, "objects/%.2s/%s", o->sha256, o->sha256);
    snprintf(name, sizeof name, "objects/%s", o->sha256);
    struct gp_store_err err = {{0}};
    int fd = gp_store_open_file(s, rel, O_RDONLY, 0, &err);
    if (fd < 0) return gp_cli_fail("%s", err.msg), -1;
    struct stat sb;
    int rc = -1;
    EVP_MD_CTX *md = EVP_MD_CTX_new();
    if (fstat(fd, &sb) != 0 || (uint64_t)sb.st_size != o->size) {
        gp_cli_fail("object %.12s... has %lld bytes in the store, %llu were recorded (run "
                    "'granpipe verify')",
                    o->sha256, (long long)sb.st_size, (unsigned long long)o->size);
        goto out;
    }
    if (!md || EVP_DigestInit_ex(md, EVP_sha256(), NULL) != 1) goto out;
    if (put_header(a, name, o->size, mtime) != 0) {
        gp_cli_fail("cannot write the archive: %s", p_archive_error_string(a));
        goto out;
    }
    static char buf[1 << 16];
    uint64_t total = 0;
    for (;;) {
        ssize_t n = read(fd, buf, sizeof buf);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) {
            gp_cli_fail("cannot read %s/%s: %s", gp_store_dir(s), rel, strerror(errno));
            goto out;
        }
        if (n == 0) break;
        total += (uint64_t)n;
        if (total > o->size) break;
        EVP_DigestUpdate(md, buf, (size_t)n);
        if (put_data(a, buf, (size_t)n) != 0) {
            gp_cli_fail("cannot write the archive: %s", p_archive_error_string(a));
            goto out;
        }
    }
    unsigned char dg[32];
    unsigned int dl = 0;
    char hex[65];
    EVP_DigestFinal_ex(md, dg, &dl);
    for (unsigned i = 0; i < 32; i++) snprintf(hex + 2 * i, 3, "%02x", dg[i]);
    if (total != o->size || strcmp(hex, o->sha256)) {
        gp_cli_fail("object %.12s... in the store is damaged (its content hashes to %.12s...): "
                    "run 'granpipe verify --repair' and the pipeline again, then export",
                    o->sha256, hex);
        goto out;
    }
    rc = 0;
out:
    EVP_MD_CTX_free(md);
    close(fd);
    return rc;
}

static const char archive_text[] =
    "export: write the named tasks, and every task upstream of them, to FILE.tar: their events\n"
    "(parameters, lineage, labels, metrics, the runs that made them) and their artifacts.\n"
    "TASK is a key, a key prefix (>= 4 hex digits) or a label; PIPELINE a pipeline file (its\n"
    "tasks; --set applies as in `plan`). With no TASK or PIPELINE: every succeeded task.\n"
    "import: add an archive's tasks and artifacts to the store. Every artifact is hashed before\n"
    "it is added and an existing object is never overwritten; what the store has already is\n"
    "skipped, so importing again (or after an interrupted import) adds only what is new.\n"
    "Tasks whose artifacts an archive left out (--without-large) are recorded but not cache\n"
    "hits: a run recomputes them when a pipeline needs them, and importing an archive that has\n"
    "the artifacts fills them in; results downstream of them stay cached.\n\n"
    "options:\n"
    "  --without-large[=SIZE]  export: leave out artifacts larger than SIZE (bytes, or with\n"
    "                          K, M or G; default 16M), e.g. DEM trajectories\n"
    "  --set K=V               export of a PIPELINE: as in `granpipe plan`\n";

static void ex_free(struct exporter *x)
{
    for (size_t i = 0; i < x->n_tasks; i++) {
        free(x->tasks[i].label);
        free(x->tasks[i].stage);
        free(x->tasks[i].status);
    }
    free(x->tasks);
    json_decref(x->events);
    keyset_free(&x->collected);
}

/* Seeds from the arguments: pipeline files (their tasks), tasks, or every succeeded task. */
static int export_seeds(struct gp_store *s, char **args, int n_args, const char *const *sets,
                        struct keyset *seeds)
{
    for (int i = 0; i < n_args; i++) {
        const char *a = args[i];
        size_t n = strlen(a);
        int is_file =
            (n > 5 && !strcmp(a + n - 5, ".yaml")) || (n > 4 && !strcmp(a + n - 4, ".yml"));
        if (is_file) {
            struct gp_plugins *reg = gp_cli_registry();
            struct gp_plan *plan = reg ? gp_cli_plan(a, reg, sets) : NULL;
            if (!plan) {
                gp_plugins_close(reg);
                return -1;
            }
            for (size_t t = 0; t < gp_plan_task_count(plan); t++)
                if (keyset_add(seeds, gp_plan_task(plan, t)->key) < 0) return -1;
            gp_plan_destroy(plan);
            gp_plugins_close(reg);
            continue;
        }
        char key[65];
        if (gp_cli_resolve_task(s, a, key) != 0) return -1;
        if (keyset_add(seeds, key) < 0) return -1;
    }
    if (n_args == 0) {
        struct exporter tmp = {0};
        struct gp_store_err err = {{0}};
        if (gp_store_query_rows(s,
                                "SELECT key, label, stage, status FROM tasks WHERE status = "
                                "'succeeded' ORDER BY first_seq",
                                NULL, task_row, &tmp, &err) != GP_OK) {
            ex_free(&tmp);
            return gp_cli_fail("%s", err.msg), -1;
        }
        for (size_t i = 0; i < tmp.n_tasks; i++)
            if (keyset_add(seeds, tmp.tasks[i].key) < 0) return ex_free(&tmp), -1;
        ex_free(&tmp);
        if (seeds->n == 0) return gp_cli_fail("the store has no succeeded task to export"), -1;
    }
    return 0;
}

static int archive_export(struct gp_store *s, const char *file, char **args, int n_args,
                          const char *const *sets, uint64_t large)
{
    struct keyset seeds = {0}, objset = {0};
    struct exporter x = {0};
    struct ex_object *objs = NULL;
    char *cte = NULL, *sql = NULL, *part = NULL;
    struct archive *a = NULL;
    json_t *man = NULL;
    char *man_text = NULL, *ev_text = NULL;
    size_t ev_len = 0, ev_cap = 0;
    int rc = 2, wrote = 0;
    struct gp_store_err err = {{0}};
    x.events = json_array();
    if (!x.events || export_seeds(s, args, n_args, sets, &seeds) != 0) goto done;
    if (!(cte = closure_cte(&seeds))) goto oom;
    /* the tasks, upstream ones included */
    if (!(sql = concat(cte, "SELECT c.k, t.label, t.stage, t.status FROM c LEFT JOIN tasks t "
                            "ON t.key = c.k ORDER BY t.first_seq, c.k")))
        goto oom;
    if (gp_store_query_rows(s, sql, NULL, task_row, &x, &err) != GP_OK) goto dberr;
    if (x.oom) goto oom;
    size_t n_bad = 0;
    for (size_t i = 0; i < x.n_tasks; i++) {
        const struct ex_task *t = &x.tasks[i];
        if (t->status && !strcmp(t->status, "succeeded")) continue;
        if (n_bad++ < 5)
            fprintf(stderr, "granpipe: task %.12s (%s) is %s: it has no result to export\n", t->key,
                    t->label ? t->label : "?", t->status ? t->status : "not in this store");
    }
    if (n_bad) {
        gp_cli_fail("%zu of %zu tasks have no stored result; run their pipeline first, or name "
                    "only tasks that succeeded",
                    n_bad, x.n_tasks);
        goto done;
    }
    /* their events: every task_planned, the task_started and task_succeeded of the current
     * result, and the run events of the runs those belong to */
    free(sql);
    sql = concat(cte, ", s(k, seq) AS (SELECT c.k, (SELECT max(x.seq) FROM events x WHERE "
                      "x.task_key = c.k AND x.kind = 'task_succeeded') FROM c), "
                      "b(k, seq) AS (SELECT s.k, (SELECT max(x.seq) FROM events x WHERE "
                      "x.task_key = s.k AND x.kind = 'task_started' AND x.seq < s.seq) FROM s), "
                      "te AS (SELECT e.* FROM events e JOIN c ON e.task_key = c.k WHERE e.kind = "
                      "'task_planned' UNION SELECT e.* FROM events e JOIN s ON e.seq = s.seq "
                      "UNION SELECT e.* FROM events e JOIN b ON e.seq = b.seq) "
                      "SELECT seq, time, run_id, kind, task_key, payload FROM te UNION "
                      "SELECT seq, time, run_id, kind, task_key, payload FROM events WHERE "
                      "task_key IS NULL AND kind IN ('run_started', 'run_finished', "
                      "'run_interrupted') AND run_id IN (SELECT run_id FROM te) ORDER BY 1");
    if (!sql) goto oom;
    if (gp_store_query_rows(s, sql, NULL, event_row, &x, &err) != GP_OK) goto dberr;
    free(sql);
    sql = concat(cte, "SELECT DISTINCT a.sha256 FROM artifacts a JOIN c ON a.key = c.k WHERE "
                      "a.collected");
    if (!sql) goto oom;
    if (gp_store_query_rows(s, sql, NULL, collected_row, &x, &err) != GP_OK) goto dberr;
    if (x.oom) goto oom;
    /* the objects of the exported results */
    size_t n_objs = 0;
    size_t ie;
    json_t *ev;
    json_array_foreach(x.events, ie, ev)
    {
        if (strcmp(json_string_value(json_object_get(ev, "kind")), "task_succeeded")) continue;
        json_t *p = json_loads(json_string_value(json_object_get(ev, "payload")), 0, NULL);
        size_t ia;
        json_t *art;
        json_array_foreach(json_object_get(p, "artifacts"), ia, art)
        {
            const char *h = json_string_value(json_object_get(art, "sha256"));
            json_int_t sz = json_integer_value(json_object_get(art, "size"));
            if (!is_hex64(h) || sz < 0 || keyset_find(&objset, h) >= 0) continue;
            if (keyset_add(&objset, h) < 0) {
                json_decref(p);
                goto oom;
            }
            struct ex_object *no = realloc(objs, (n_objs + 1) * sizeof *objs);
            if (!no) {
                json_decref(p);
                goto oom;
            }
            objs = no;
            struct ex_object *o = &objs[n_objs++];
            snprintf(o->sha256, sizeof o->sha256, "%s", h);
            o->size = (uint64_t)sz;
            o->included = 1;
            o->reason = NULL;
            if (keyset_find(&x.collected, h) >= 0)
                o->included = 0, o->reason = "collected";
            else if (large && o->size > large)
                o->included = 0, o->reason = "large";
            else if (gp_store_object_check(s, h, o->size, 0, NULL) != GP_OK)
                o->included = 0, o->reason = "missing";
        }
        json_decref(p);
    }
    /* manifest */
    time_t now = time(NULL);
    man = json_pack("{s:s, s:i, s:s, s:I, s:[], s:[], s:I}", "format", ARCHIVE_FORMAT, "version",
                    ARCHIVE_VERSION, "granpipe", gp_exec_version(), "created", (json_int_t)now,
                    "tasks", "objects", "n_events", (json_int_t)json_array_size(x.events));
    if (!man) goto oom;
    json_t *mt = json_object_get(man, "tasks"), *mo = json_object_get(man, "objects");
    for (size_t i = 0; i < x.n_tasks; i++)
        if (json_array_append_new(mt, json_pack("{s:s, s:s?, s:s?}", "key", x.tasks[i].key, "label",
                                                x.tasks[i].label, "stage", x.tasks[i].stage)))
            goto oom;
    uint64_t bytes_in = 0, bytes_out = 0;
    size_t n_in = 0, n_large = 0, n_gone = 0;
    for (size_t i = 0; i < n_objs; i++) {
        json_t *o = json_pack("{s:s, s:I, s:b}", "sha256", objs[i].sha256, "size",
                              (json_int_t)objs[i].size, "included", objs[i].included);
        if (!o) goto oom;
        if (objs[i].reason) json_object_set_new(o, "left_out", json_string(objs[i].reason));
        if (json_array_append_new(mo, o)) goto oom;
        if (objs[i].included)
            n_in++, bytes_in += objs[i].size;
        else if (!strcmp(objs[i].reason, "large"))
            n_large++, bytes_out += objs[i].size;
        else
            n_gone++;
    }
    if (!(man_text = json_dumps(man, JSON_INDENT(1) | JSON_SORT_KEYS))) goto oom;
    json_array_foreach(x.events, ie, ev)
    {
        char *line = json_dumps(ev, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(17));
        if (!line) goto oom;
        size_t l = strlen(line);
        if (ev_len + l + 2 > ev_cap) {
            size_t nc = (ev_len + l + 2) * 2;
            char *nb = realloc(ev_text, nc);
            if (!nb) {
                free(line);
                goto oom;
            }
            ev_text = nb;
            ev_cap = nc;
        }
        memcpy(ev_text + ev_len, line, l);
        ev_len += l;
        ev_text[ev_len++] = '\n';
        free(line);
    }
    /* the tar, written beside FILE and renamed over it when complete */
    size_t part_size = strlen(file) + sizeof ".part";
    if (!(part = malloc(part_size))) goto oom;
    snprintf(part, part_size, "%s.part", file);
    if (!(a = p_archive_write_new()) ||
        p_archive_write_set_format_pax_restricted(a) != ARCHIVE_OK ||
        p_archive_write_open_filename(a, part) != ARCHIVE_OK) {
        gp_cli_fail("cannot create '%s': %s", part,
                    a ? p_archive_error_string(a) : "out of memory");
        goto done;
    }
    wrote = 1;
    if (put_header(a, MANIFEST_NAME, strlen(man_text), now) != 0 ||
        put_data(a, man_text, strlen(man_text)) != 0 ||
        put_header(a, EVENTS_NAME, ev_len, now) != 0 ||
        put_data(a, ev_text ? ev_text : "", ev_len)) {
        gp_cli_fail("cannot write '%s': %s", part, p_archive_error_string(a));
        goto done;
    }
    for (size_t i = 0; i < n_objs; i++)
        if (objs[i].included && put_object(a, s, &objs[i], now) != 0) goto done;
    if (p_archive_write_close(a) != ARCHIVE_OK) {
        gp_cli_fail("cannot write '%s': %s", part, p_archive_error_string(a));
        goto done;
    }
    if (rename(part, file) != 0) {
        gp_cli_fail("cannot rename '%s' to '%s': %s", part, file, strerror(errno));
        goto done;
    }
    wrote = 0;
    char hs[32];
    human_size(bytes_in, hs, sizeof hs);
    printf("%s: %zu tasks, %zu events, %zu artifacts (%s)\n", file, x.n_tasks,
           json_array_size(x.events), n_in, hs);
    if (n_large) {
        char hl[32], ht[32];
        human_size(bytes_out, hl, sizeof hl);
        human_size(large, ht, sizeof ht);
        printf("left out: %zu artifacts larger than %s (%s); their tasks are recorded and run "
               "again where a pipeline needs them\n",
               n_large, ht, hl);
    }
    if (n_gone)
        printf("left out: %zu artifacts this store no longer has (collected by gc, or missing); "
               "their tasks are recorded and run again where a pipeline needs them\n",
               n_gone);
    rc = 0;
    goto done;
oom:
    gp_cli_fail("out of memory");
    goto done;
dberr:
    gp_cli_fail("%s", err.msg);
done:
    if (a) {
        if (wrote) p_archive_write_fail(a);
        p_archive_write_free(a);
    }
    if (wrote && part) unlink(part);
    free(part);
    free(man_text);
    free(ev_text);
    json_decref(man);
    free(objs);
    free(cte);
    free(sql);
    ex_free(&x);
    keyset_free(&seeds);
    keyset_free(&objset);
    return rc;
}

/* ------------------------------------------------------------------------------------------
 * import
 * ---------------------------------------------------------------------------------------- */

struct im_event {
    double time;
    const char *run_id; /* borrowed from the parsed line (NULL: none) */
    const char *kind;
    const char *task_key;
    const char *payload;
    json_t *pl; /* parsed payload */
    long task;  /* index in tasks, -1 for run events */
    int want;
};

struct im_object {
    uint64_t size;
    int included, seen, added, present;
};

struct importer {
    struct keyset tasks, objects;
    struct im_object *objs;
    json_t *manifest;
    json_t *lines; /* array of parsed event lines (own the strings events borrow) */
    struct im_event *ev;
    size_t n_ev;
    long *last_success; /* per task: index of its last task_succeeded event */
};

static const char *const task_kinds[] = {"task_planned", "task_started", "task_succeeded", NULL};
static const char *const run_kinds[] = {"run_started", "run_finished", "run_interrupted", NULL};

static int in_list(const char *s, const char *const *l)
{
    for (; *l; l++)
        if (!strcmp(s, *l)) return 1;
    return 0;
}

static int valid_run_id(const char *r)
{
    size_t n = strlen(r);
    if (!n || n > 128) return 0;
    for (const char *p = r; *p; p++)
        if ((unsigned char)*p < 0x21 || (unsigned char)*p > 0x7e) return 0;
    return 1;
}

/* Read the whole current entry (declared size `size`, at most max) into a NUL-terminated
 * buffer. */
static char *read_entry(struct archive *a, struct archive_entry *e, uint64_t max, const char *name)
{
    if (!p_archive_entry_size_is_set(e) || p_archive_entry_size(e) < 0 ||
        (uint64_t)p_archive_entry_size(e) > max) {
        gp_cli_fail("archive: %s has no size or is larger than %llu bytes", name,
                    (unsigned long long)max);
        return NULL;
    }
    size_t size = (size_t)p_archive_entry_size(e), n = 0;
    char *buf = malloc(size + 1);
    if (!buf) return gp_cli_fail("out of memory"), NULL;
    while (n < size) {
        la_ssize_t r = p_archive_read_data(a, buf + n, size - n);
        if (r <= 0) {
            free(buf);
            gp_cli_fail("archive: %s is truncated (%s)", name,
                        r < 0 ? p_archive_error_string(a) : "ends early");
            return NULL;
        }
        n += (size_t)r;
    }
    buf[size] = '\0';
    if (strlen(buf) != size) {
        free(buf);
        gp_cli_fail("archive: %s contains a NUL byte", name);
        return NULL;
    }
    return buf;
}

static int bad(const char *what, size_t line)
{
    if (line)
        gp_cli_fail("archive: %s line %zu: %s; the archive is refused (nothing was imported)",
                    EVENTS_NAME, line, what);
    else
        gp_cli_fail("archive: %s: %s; the archive is refused (nothing was imported)", MANIFEST_NAME,
                    what);
    return -1;
}

static int parse_manifest(struct importer *im, const char *text)
{
    json_error_t je;
    im->manifest = json_loads(text, JSON_REJECT_DUPLICATES, &je);
    json_t *m = im->manifest;
    if (!json_is_object(m)) return bad("not a JSON object", 0);
    if (!json_is_string(json_object_get(m, "format")) ||
        strcmp(json_string_value(json_object_get(m, "format")), ARCHIVE_FORMAT))
        return bad("not a granpipe archive", 0);
    json_int_t v = json_integer_value(json_object_get(m, "version"));
    if (v != ARCHIVE_VERSION) {
        gp_cli_fail("archive: version %lld; this granpipe reads version %d (upgrade granpipe)",
                    (long long)v, ARCHIVE_VERSION);
        return -1;
    }
    json_t *tasks = json_object_get(m, "tasks"), *objs = json_object_get(m, "objects"), *t;
    if (!json_is_array(tasks) || !json_is_array(objs)) return bad("no tasks or objects list", 0);
    size_t i;
    json_array_foreach(tasks, i, t)
    {
        const char *k = json_string_value(json_object_get(t, "key"));
        if (!is_hex64(k)) return bad("a task key is not 64 hex digits", 0);
        if (keyset_find(&im->tasks, k) >= 0) return bad("a task is listed twice", 0);
        if (keyset_add(&im->tasks, k) < 0) return gp_cli_fail("out of memory"), -1;
    }
    im->objs = calloc(json_array_size(objs) + 1, sizeof *im->objs);
    im->last_success = malloc((im->tasks.n + 1) * sizeof *im->last_success);
    if (!im->objs || !im->last_success) return gp_cli_fail("out of memory"), -1;
    for (size_t k = 0; k < im->tasks.n; k++) im->last_success[k] = -1;
    json_array_foreach(objs, i, t)
    {
        const char *h = json_string_value(json_object_get(t, "sha256"));
        json_t *sz = json_object_get(t, "size"), *inc = json_object_get(t, "included");
        if (!is_hex64(h)) return bad("an object name is not 64 hex digits", 0);
        if (!json_is_integer(sz) || json_integer_value(sz) < 0 || !json_is_boolean(inc))
            return bad("an object has no size or no included flag", 0);
        if (keyset_find(&im->objects, h) >= 0) return bad("an object is listed twice", 0);
        long idx = keyset_add(&im->objects, h);
        if (idx < 0) return gp_cli_fail("out of memory"), -1;
        im->objs[idx].size = (uint64_t)json_integer_value(sz);
        im->objs[idx].included = json_is_true(inc);
    }
    return 0;
}

static int parse_events(struct importer *im, char *text)
{
    if (!(im->lines = json_array())) return gp_cli_fail("out of memory"), -1;
    size_t n_lines = 0;
    for (char *p = text; *p; p++) n_lines += *p == '\n';
    im->ev = calloc(n_lines + 1, sizeof *im->ev);
    if (!im->ev) return gp_cli_fail("out of memory"), -1;
    json_int_t last_seq = -1;
    size_t line = 0;
    for (char *p = text; *p;) {
        char *nl = strchr(p, '\n');
        if (!nl) return bad("the last line has no newline (truncated?)", line + 1);
        *nl = '\0';
        line++;
        json_error_t je;
        json_t *o = json_loads(p, JSON_REJECT_DUPLICATES, &je);
        p = nl + 1;
        if (!json_is_object(o)) return json_decref(o), bad("not a JSON object", line);
        json_array_append_new(im->lines, o);
        json_t *seq = json_object_get(o, "seq"), *tm = json_object_get(o, "time");
        json_t *run = json_object_get(o, "run_id"), *key = json_object_get(o, "task_key");
        const char *kind = json_string_value(json_object_get(o, "kind"));
        const char *payload = json_string_value(json_object_get(o, "payload"));
        if (!json_is_integer(seq) || json_integer_value(seq) <= last_seq)
            return bad("seq is missing or not increasing", line);
        last_seq = json_integer_value(seq);
        if (!json_is_number(tm) || !(json_number_value(tm) >= 0) || json_number_value(tm) > 1e12)
            return bad("no valid time", line);
        if (!kind) return bad("no kind", line);
        int is_task = in_list(kind, task_kinds);
        if (!is_task && !in_list(kind, run_kinds))
            return bad("an event kind an archive may not carry", line);
        if (!(json_is_null(run) || (json_is_string(run) && valid_run_id(json_string_value(run)))))
            return bad("a bad run_id", line);
        if (!payload || strlen(payload) > PAYLOAD_MAX_TEXT) return bad("no payload text", line);
        json_t *pl = json_loads(payload, 0, &je);
        if (!json_is_object(pl))
            return json_decref(pl), bad("the payload is not a JSON object", line);
        json_object_set_new(o, "_parsed", pl); /* owned by the line */
        struct im_event *e = &im->ev[im->n_ev++];
        e->time = json_number_value(tm);
        e->run_id = json_string_value(run);
        e->kind = kind;
        e->payload = payload;
        e->pl = pl;
        e->task = -1;
        if (is_task) {
            const char *k = json_string_value(key);
            if (!is_hex64(k)) return bad("a task event without a 64-hex task_key", line);
            if ((e->task = keyset_find(&im->tasks, k)) < 0)
                return bad("an event of a task the manifest does not list", line);
            e->task_key = im->tasks.keys[e->task];
        } else if (!json_is_null(key) || !e->run_id) {
            return bad("a run event with a task_key or without a run_id", line);
        }
        if (!strcmp(kind, "task_succeeded")) {
            json_t *arts = json_object_get(pl, "artifacts"), *art;
            if (!json_is_array(arts)) return bad("task_succeeded without artifacts", line);
            size_t ia;
            json_array_foreach(arts, ia, art)
            {
                const char *h = json_string_value(json_object_get(art, "sha256"));
                json_t *sz = json_object_get(art, "size");
                long oi = is_hex64(h) ? keyset_find(&im->objects, h) : -1;
                if (oi < 0) return bad("an artifact the manifest does not list", line);
                if (!json_is_integer(sz) || (uint64_t)json_integer_value(sz) != im->objs[oi].size)
                    return bad("an artifact whose size differs from the manifest's", line);
            }
            im->last_success[e->task] = (long)(im->n_ev - 1);
        }
    }
    for (size_t t = 0; t < im->tasks.n; t++)
        if (im->last_success[t] < 0) {
            char msg[160];
            snprintf(msg, sizeof msg, "task %.12s has no task_succeeded event", im->tasks.keys[t]);
            return bad(msg, 0);
        }
    return 0;
}

static long read_cb(void *ctx, void *buf, size_t cap)
{
    la_ssize_t n = p_archive_read_data(ctx, buf, cap);
    return n < 0 ? -1 : (long)n;
}

/* Are all artifacts of the task_succeeded payload present and good in the store? */
static int all_present(struct gp_store *s, json_t *pl)
{
    size_t i;
    json_t *art;
    json_array_foreach(json_object_get(pl, "artifacts"), i, art)
    {
        if (gp_store_object_check(s, json_string_value(json_object_get(art, "sha256")),
                                  (uint64_t)json_integer_value(json_object_get(art, "size")), 0,
                                  NULL) != GP_OK)
            return 0;
    }
    return 1;
}

static void im_free(struct importer *im)
{
    keyset_free(&im->tasks);
    keyset_free(&im->objects);
    free(im->objs);
    free(im->ev);
    free(im->last_success);
    json_decref(im->manifest);
    json_decref(im->lines);
}

static int archive_import(struct gp_store *s, const char *file)
{
    struct importer im = {0};
    struct archive *a = p_archive_read_new();
    struct archive_entry *e;
    char *man_text = NULL, *ev_text = NULL;
    int rc = 2, in_txn = 0;
    char *skip = NULL;
    struct keyset runs = {0};
    struct gp_store_err err = {{0}};
    if (!a) return gp_cli_fail("out of memory");
    p_archive_read_support_format_tar(a);
    p_archive_read_support_filter_gzip(a);
    p_archive_read_support_filter_xz(a);
    if (p_archive_read_open_filename(a, file, 1 << 16) != ARCHIVE_OK) {
        gp_cli_fail("cannot open '%s': %s", file, p_archive_error_string(a));
        goto done;
    }
    size_t n_obj_added = 0, n_obj_had = 0, idx = 0;
    for (;; idx++) {
        int r = p_archive_read_next_header(a, &e);
        if (r == ARCHIVE_EOF) break;
        if (r != ARCHIVE_OK && r != ARCHIVE_WARN) {
            gp_cli_fail("archive '%s': %s", file, p_archive_error_string(a));
            goto done;
        }
        const char *name = p_archive_entry_pathname(e);
        if (!name) name = "";
        if (p_archive_entry_filetype(e) != AE_IFREG || p_archive_entry_hardlink(e) ||
            p_archive_entry_symlink(e)) {
            gp_cli_fail("archive: entry '%s' is not a regular file (links and directories are "
                        "refused); nothing more is imported",
                        name);
            goto done;
        }
        if (idx == 0) {
            if (strcmp(name, MANIFEST_NAME)) {
                gp_cli_fail("'%s' is not a granpipe archive (its first entry is '%s', not %s)",
                            file, name, MANIFEST_NAME);
                goto done;
            }
            if (!(man_text = read_entry(a, e, MANIFEST_MAX, name)) ||
                parse_manifest(&im, man_text) != 0)
                goto done;
            continue;
        }
        if (idx == 1) {
            if (strcmp(name, EVENTS_NAME)) {
                gp_cli_fail("archive: second entry is '%s', not %s", name, EVENTS_NAME);
                goto done;
            }
            if (!(ev_text = read_entry(a, e, EVENTS_MAX, name)) || parse_events(&im, ev_text) != 0)
                goto done;
            continue;
        }
        const char *h = strncmp(name, "objects/", 8) ? NULL : name + 8;
        long oi = h && is_hex64(h) ? keyset_find(&im.objects, h) : -1;
        if (oi < 0 || !im.objs[oi].included || im.objs[oi].seen) {
            gp_cli_fail("archive: unexpected entry '%s' (only objects/<sha256> the manifest lists, "
                        "once each); nothing more is imported",
                        name);
            goto done;
        }
        struct im_object *o = &im.objs[oi];
        o->seen = 1;
        if (!p_archive_entry_size_is_set(e) || (uint64_t)p_archive_entry_size(e) != o->size) {
            gp_cli_fail("archive: %s has %lld bytes, the manifest says %llu; nothing more is "
                        "imported",
                        name, (long long)p_archive_entry_size(e), (unsigned long long)o->size);
            goto done;
        }
        if (gp_store_object_check(s, h, o->size, 0, NULL) == GP_OK) {
            o->present = 1;
            n_obj_had++;
            continue; /* already stored: its bytes are skipped */
        }
        int added = 0;
        if (gp_store_object_import(s, h, o->size, read_cb, a, &added, &err) != GP_OK) {
            gp_cli_fail("%s; nothing more is imported", err.msg);
            goto done;
        }
        o->present = 1;
        o->added = added;
        n_obj_added += added;
        n_obj_had += !added;
    }
    if (idx < 2) {
        gp_cli_fail("'%s' is not a complete granpipe archive (%s missing)", file,
                    idx == 0 ? MANIFEST_NAME : EVENTS_NAME);
        goto done;
    }
    size_t n_missing = 0, n_left_out = 0;
    for (size_t i = 0; i < im.objects.n; i++) {
        n_missing += im.objs[i].included && !im.objs[i].seen;
        n_left_out += !im.objs[i].included;
    }
    if (n_missing) {
        gp_cli_fail("archive '%s' ends early: %zu of its artifacts are missing (the %zu added so "
                    "far are kept; import the complete file to finish)",
                    file, n_missing, n_obj_added);
        goto done;
    }
    /* which tasks the store has already (a result with every object present) */
    if (!(skip = calloc(im.tasks.n + 1, 1))) goto oom;
    for (size_t t = 0; t < im.tasks.n; t++) {
        struct gp_store_task_rec rec = {0};
        if (gp_store_task_lookup(s, im.tasks.keys[t], &rec, &err) != GP_OK) goto dberr;
        int have = rec.reusable;
        for (size_t k = 0; k < rec.n_artifacts && have; k++)
            have = gp_store_artifact_check(s, &rec.artifacts[k], 0, NULL) == GP_OK;
        gp_store_task_rec_free(&rec);
        skip[t] = (char)have; /* 1: the store has it; 2 (below): this import added to it */
    }
    /* the events to append: a task's (only its task_planned if the store has the task) and the
     * run events of the runs some appended task event belongs to; never one already in the log */
    for (size_t i = 0; i < im.n_ev; i++) {
        struct im_event *ev = &im.ev[i];
        if (ev->task < 0) continue;
        /* a task the store has keeps its result; its plannings still add their labels (as a
         * run of the archive's pipeline here would) */
        if (skip[ev->task] && strcmp(ev->kind, "task_planned")) continue;
        int exists = 0;
        if (gp_store_event_exists(s, ev->time, ev->run_id, ev->kind, ev->task_key, ev->payload,
                                  &exists, &err) != GP_OK)
            goto dberr;
        ev->want = !exists;
        if (ev->want && ev->run_id && keyset_add(&runs, ev->run_id) < 0) goto oom;
    }
    for (size_t i = 0; i < im.n_ev; i++) {
        struct im_event *ev = &im.ev[i];
        if (ev->task >= 0 || keyset_find(&runs, ev->run_id) < 0) continue;
        int exists = 0;
        if (gp_store_event_exists(s, ev->time, ev->run_id, ev->kind, NULL, ev->payload, &exists,
                                  &err) != GP_OK)
            goto dberr;
        ev->want = !exists;
    }
    if (gp_store_begin(s, &err) != GP_OK) goto dberr;
    in_txn = 1;
    size_t n_appended = 0, n_refilled = 0, n_marked = 0;
    for (size_t i = 0; i < im.n_ev; i++) {
        struct im_event *ev = &im.ev[i];
        if (!ev->want) continue;
        if (gp_store_append_at(s, ev->time, ev->run_id, ev->kind, ev->task_key, ev->payload, NULL,
                               &err) != GP_OK)
            goto dberr;
        n_appended++;
        if (ev->task >= 0 && strcmp(ev->kind, "task_planned")) skip[ev->task] = 2; /* added */
    }
    for (size_t t = 0; t < im.tasks.n; t++) {
        if (skip[t] == 1) continue;
        const char *key = im.tasks.keys[t];
        const struct im_event *succ = &im.ev[im.last_success[t]];
        struct gp_store_task_rec rec = {0};
        if (gp_store_task_lookup(s, key, &rec, &err) != GP_OK) goto dberr;
        int any_collected = 0;
        for (size_t k = 0; k < rec.n_artifacts; k++) any_collected |= rec.artifacts[k].collected;
        if (rec.status == GP_STORE_TASK_SUCCEEDED && any_collected && all_present(s, succ->pl)) {
            /* an earlier import left its artifacts out, this one brought them: the task is a
             * cache hit again (as after a run that recomputed it) */
            gp_store_task_rec_free(&rec);
            if (gp_store_append(s, NULL, "task_succeeded", key, succ->payload, NULL, &err) != GP_OK)
                goto dberr;
            n_refilled++;
            skip[t] = 2;
            continue;
        }
        /* an artifact neither the archive nor the store has: recorded as collected, so the task
         * is not a cache hit (it runs again when a pipeline needs it) and verify stays clean */
        for (size_t k = 0; k < rec.n_artifacts; k++) {
            const struct gp_store_artifact *ar = &rec.artifacts[k];
            if (ar->collected) continue;
            if (gp_store_object_check(s, ar->sha256, ar->size, 0, NULL) != GP_ENOTFOUND) continue;
            char pl[256];
            snprintf(pl, sizeof pl,
                     "{\"reason\":\"not in the archive\",\"sha256\":\"%s\",\"size\":%llu}",
                     ar->sha256, (unsigned long long)ar->size);
            if (gp_store_append(s, NULL, "artifact_collected", NULL, pl, NULL, &err) != GP_OK) {
                gp_store_task_rec_free(&rec);
                goto dberr;
            }
            n_marked++;
        }
        gp_store_task_rec_free(&rec);
    }
    in_txn = 0;
    if (gp_store_commit(s, &err) != GP_OK) goto dberr;
    size_t n_added = 0;
    for (size_t t = 0; t < im.tasks.n; t++) n_added += skip[t] == 2;
    printf("%s: %zu tasks (%zu added, %zu already in the store), %zu events appended\n", file,
           im.tasks.n, n_added, im.tasks.n - n_added, n_appended + n_refilled + n_marked);
    printf("artifacts: %zu added, %zu already in the store, %zu not in the archive\n", n_obj_added,
           n_obj_had, n_left_out);
    if (n_refilled)
        printf("%zu tasks whose artifacts an earlier import left out are complete again\n",
               n_refilled);
    if (n_marked)
        printf("%zu artifacts the archive left out are recorded as absent: their tasks run again "
               "when a pipeline needs them (results downstream of them stay cached)\n",
               n_marked);
    rc = 0;
    goto done;
oom:
    gp_cli_fail("out of memory");
    goto done;
dberr:
    gp_cli_fail("%s", err.msg);
done:
    if (in_txn) gp_store_rollback(s, NULL);
    p_archive_read_free(a);
    free(man_text);
    free(ev_text);
    free(skip);
    keyset_free(&runs);
    im_free(&im);
    return rc;
}

int cmd_archive(int argc, char **argv)
{
    static const struct option opts[] = {
        {"without-large", optional_argument, NULL, 'L'},
        {"set", required_argument, NULL, 's'},
        {"store", required_argument, NULL, 'S'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0},
    };
    const char *dir = NULL;
    const char *sets[65];
    size_t n_sets = 0;
    uint64_t large = 0;
    int c;
    optind = 0;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 'L') {
            large = DEFAULT_LARGE;
            if (optarg && (parse_size(optarg, &large) != 0 || large == 0))
                return gp_cli_fail("--without-large=%s: want a size such as 16M, 200K or 1G",
                                   optarg);
        } else if (c == 's' && n_sets < 64) {
            sets[n_sets++] = optarg;
        } else if (c == 'S') {
            dir = optarg;
        } else if (c == 'h') {
            return gp_cli_usage(stdout, argv[0], archive_text), 0;
        } else {
            return gp_cli_usage(stderr, argv[0], archive_text), 2;
        }
    }
    sets[n_sets] = NULL;
    if (argc - optind < 2) return gp_cli_usage(stderr, argv[0], archive_text), 2;
    const char *sub = argv[optind], *file = argv[optind + 1];
    if (archive_lib_open() != 0) return 2;
    int rc;
    if (!strcmp(sub, "export")) {
        struct gp_store *s = gp_cli_store(dir, GP_STORE_READ_ONLY);
        if (!s) return 2;
        rc = archive_export(s, file, argv + optind + 2, argc - optind - 2, sets, large);
        gp_store_close(s);
    } else if (!strcmp(sub, "import")) {
        if (argc - optind != 2) return gp_cli_usage(stderr, argv[0], archive_text), 2;
        if (large || n_sets)
            return gp_cli_fail("--without-large and --set belong to 'archive export'");
        struct gp_store *s = gp_cli_store(dir, GP_STORE_WRITE | GP_STORE_WAIT);
        if (!s) return 2;
        rc = archive_import(s, file);
        gp_store_close(s);
    } else {
        return gp_cli_fail("archive: '%s' is not export or import", sub);
    }
    return rc;
}
