/* test_store_objects.c: object put (hash, 0444, dedup, format checks), object checks, verify
 * finding damaged objects, and gc keeping what is asked and un-caching what it removes. */
#include "gp_test.h"
#include "store_test_util.h"

#include "gp_sha256.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

static struct gp_store *fresh(char **dir)
{
    *dir = st_tmpdir("objects");
    struct gp_store *s = NULL;
    struct gp_store_err err;
    if (gp_store_open(*dir, GP_STORE_WRITE, &s, &err) != GP_OK) exit(2);
    return s;
}

GP_TEST(put_hashes_dedups_and_checks)
{
    char *dir;
    struct gp_store *s = fresh(&dir);
    const char *text = "{\"phi\": [0.1, 0.2]}";
    char want[65];
    gp_sha256_hex(text, strlen(text), want);
    char hex[65], hex2[65], path[700], tmp[700];
    uint64_t size = 0;
    struct gp_store_err err;
    GP_ASSERT_EQ_INT(gp_store_tmp_path(s, "a.json", tmp, sizeof tmp), GP_OK);
    GP_ASSERT_EQ_INT(st_write(tmp, text, strlen(text)), 0);
    GP_ASSERT_EQ_INT(gp_store_object_put(s, tmp, "json", hex, &size, &err), GP_OK);
    GP_ASSERT_STREQ(hex, want);
    GP_ASSERT_EQ_INT(size, strlen(text));
    GP_ASSERT(access(tmp, F_OK) != 0);
    GP_ASSERT_EQ_INT(gp_store_object_path(s, hex, path, sizeof path), GP_OK);
    char sub[100];
    snprintf(sub, sizeof sub, "/objects/%.2s/%s", hex, hex);
    GP_ASSERT_CONTAINS(path, sub);
    struct stat sb;
    GP_ASSERT(stat(path, &sb) == 0);
    GP_ASSERT_EQ_INT(sb.st_mode & 0777, 0444);
    /* the same content again: the temporary file is dropped, the object kept */
    GP_ASSERT_EQ_INT(st_write(tmp, text, strlen(text)), 0);
    GP_ASSERT_EQ_INT(gp_store_object_put(s, tmp, "json", hex2, NULL, &err), GP_OK);
    GP_ASSERT_STREQ(hex2, hex);
    GP_ASSERT(access(tmp, F_OK) != 0);
    struct stat sb2;
    GP_ASSERT(stat(path, &sb2) == 0 && sb2.st_ino == sb.st_ino);
    /* checks */
    GP_ASSERT_EQ_INT(gp_store_object_check(s, hex, size, 1, &err), GP_OK);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, hex, size + 1, 0, &err), GP_EFORMAT);
    char other[65];
    gp_sha256_hex("x", 1, other);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, other, 1, 0, &err), GP_ENOTFOUND);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, "../../etc/passwd", 1, 0, &err), GP_EINVAL);
    /* format checks */
    GP_ASSERT_EQ_INT(st_write(tmp, "not json", 8), 0);
    GP_ASSERT_EQ_INT(gp_store_object_put(s, tmp, "json", hex2, NULL, &err), GP_EFORMAT);
    GP_ASSERT_EQ_INT(gp_store_object_put(s, tmp, "h5", hex2, NULL, &err), GP_EFORMAT);
    GP_ASSERT_CONTAINS(err.msg, "not an HDF5 file");
    GP_ASSERT(access(tmp, F_OK) == 0); /* left for the caller */
    GP_ASSERT_EQ_INT(st_write(tmp, "\x89HDF\r\n\x1a\n....", 12), 0);
    GP_ASSERT_EQ_INT(gp_store_object_put(s, tmp, "h5", hex2, NULL, &err), GP_OK);
    GP_ASSERT_EQ_INT(gp_store_object_put(s, "/nonexistent/x", "h5", hex2, NULL, &err), GP_EIO);
    gp_store_close(s);
    st_rmrf(dir);
    free(dir);
}

struct kinds {
    int n[8];
};

static void on_problem(void *ctx, const struct gp_store_problem *p)
{
    ((struct kinds *)ctx)->n[p->kind]++;
    printf("    verify: %s\n", p->message);
}

/* Make an object writable and rewrite it (the user or a disk did it). */
static void damage(struct gp_store *s, const char *hex, const char *text)
{
    char path[700];
    gp_store_object_path(s, hex, path, sizeof path);
    chmod(path, 0644);
    st_write(path, text, strlen(text));
}

GP_TEST(verify_finds_corrupt_truncated_and_missing)
{
    char *dir;
    struct gp_store *s = fresh(&dir);
    const char *texts[] = {"[1, 2, 3]", "[4, 5, 6]", "[7, 8, 9]", "[10, 11]"};
    const char *keys[] = {"k1", "k2", "k3", "k4"};
    char hex[4][65];
    for (int i = 0; i < 4; i++) {
        char name[16];
        snprintf(name, sizeof name, "%d.json", i);
        GP_ASSERT_EQ_INT(st_put_text(s, name, texts[i], hex[i]), 0);
        st_succeed(s, "r1", keys[i], hex[i], strlen(texts[i]));
    }
    struct kinds k = {{0}};
    size_t n = 99;
    struct gp_store_err err;
    GP_ASSERT_EQ_INT(gp_store_verify(s, 0, on_problem, &k, &n, &err), GP_OK);
    GP_ASSERT_EQ_INT(n, 0);
    damage(s, hex[0], "[1, 2, 4]"); /* same size, other content */
    damage(s, hex[1], "[4, 5");     /* truncated */
    char path[700];
    gp_store_object_path(s, hex[2], path, sizeof path);
    unlink(path);
    GP_ASSERT_EQ_INT(gp_store_verify(s, 0, on_problem, &k, &n, &err), GP_OK);
    GP_ASSERT_EQ_INT(n, 3);
    GP_ASSERT_EQ_INT(k.n[GP_STORE_PROBLEM_HASH], 1);
    GP_ASSERT_EQ_INT(k.n[GP_STORE_PROBLEM_SIZE], 1);
    GP_ASSERT_EQ_INT(k.n[GP_STORE_PROBLEM_MISSING], 1);
    /* quick mode re-hashes only objects modified after they were stored: the corrupted one was */
    memset(&k, 0, sizeof k);
    GP_ASSERT_EQ_INT(gp_store_verify(s, GP_STORE_VERIFY_QUICK, on_problem, &k, &n, &err), GP_OK);
    GP_ASSERT_EQ_INT(n, 3);
    GP_ASSERT_EQ_INT(k.n[GP_STORE_PROBLEM_HASH], 1);
    /* a damaged object is replaced by the next put of the right content */
    GP_ASSERT_EQ_INT(st_put_text(s, "again.json", texts[1], hex[1]), 0);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, hex[1], strlen(texts[1]), 1, &err), GP_OK);
    gp_store_close(s);
    st_rmrf(dir);
    free(dir);
}

GP_TEST(gc_keeps_what_is_asked)
{
    char *dir;
    struct gp_store *s = fresh(&dir);
    char h1[65], h2[65], h3[65];
    GP_ASSERT_EQ_INT(st_put_text(s, "1.json", "[1]", h1), 0);
    GP_ASSERT_EQ_INT(st_put_text(s, "2.json", "[22]", h2), 0);
    GP_ASSERT_EQ_INT(st_put_text(s, "3.json", "[333]", h3), 0);
    st_append(s, "old", "run_started", NULL, "{}");
    st_succeed(s, "old", "k1", h1, 3);
    st_succeed(s, "old", "k2", h2, 4);
    st_append(s, "new", "run_started", NULL, "{}");
    st_succeed(s, "new", "k3", h3, 5);
    struct gp_store_err err;
    struct gp_store_gc_report rep;
    const char *keep[] = {"k1"};
    struct gp_store_gc_opts o = {keep, 1, 1, 0, 1, 0}; /* keep k1 and the newest run; dry run */
    GP_ASSERT_EQ_INT(gp_store_gc(s, &o, NULL, NULL, &rep, &err), GP_OK);
    GP_ASSERT_EQ_INT(rep.n_objects, 1);
    GP_ASSERT_EQ_INT(rep.bytes, 4);
    GP_ASSERT_EQ_INT(rep.n_tasks, 1);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, h2, 4, 0, &err), GP_OK); /* dry: still there */
    o.dry_run = 0;
    GP_ASSERT_EQ_INT(gp_store_gc(s, &o, NULL, NULL, &rep, &err), GP_OK);
    GP_ASSERT_EQ_INT(rep.n_objects, 1);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, h2, 4, 0, &err), GP_ENOTFOUND);
    char fp_sql[160];
    snprintf(fp_sql, sizeof fp_sql, "SELECT count(*) FROM object_fingerprints WHERE sha256 = '%s'",
             h2);
    GP_ASSERT_EQ_INT(st_sql_int(dir, fp_sql), 0); /* gc drops the fingerprint with the file */
    GP_ASSERT_EQ_INT(gp_store_object_check(s, h1, 3, 0, &err), GP_OK);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, h3, 5, 0, &err), GP_OK);
    struct gp_store_task_rec rec;
    GP_ASSERT_EQ_INT(gp_store_task_lookup(s, "k2", &rec, &err), GP_OK);
    GP_ASSERT(!rec.reusable);
    GP_ASSERT_EQ_INT(rec.artifacts[0].collected, 1);
    gp_store_task_rec_free(&rec);
    struct gp_store_cache *c;
    GP_ASSERT_EQ_INT(gp_store_cache_load(s, &c, &err), GP_OK);
    GP_ASSERT_EQ_INT(gp_store_cache_size(c), 2);
    GP_ASSERT(gp_store_cache_find(c, "k2") == NULL);
    gp_store_cache_free(c);
    size_t n = 9;
    GP_ASSERT_EQ_INT(gp_store_verify(s, 0, NULL, NULL, &n, &err), GP_OK);
    GP_ASSERT_EQ_INT(n, 0);
    /* the task reruns: it is a cache hit again */
    GP_ASSERT_EQ_INT(st_put_text(s, "2.json", "[22]", h2), 0);
    st_succeed(s, "newer", "k2", h2, 4);
    GP_ASSERT_EQ_INT(gp_store_task_lookup(s, "k2", &rec, &err), GP_OK);
    GP_ASSERT(rec.reusable);
    gp_store_task_rec_free(&rec);
    gp_store_close(s);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM events WHERE kind='artifact_collected'"),
                     1);
    st_rmrf(dir);
    free(dir);
}

struct seen {
    size_t n;
    char sha[4][65];
    char label[4][64];
    uint64_t size[4];
};

static void on_victim(void *ctx, const struct gp_store_gc_victim *v)
{
    struct seen *x = ctx;
    if (x->n >= 4) return;
    snprintf(x->sha[x->n], sizeof x->sha[0], "%s", v->sha256);
    snprintf(x->label[x->n], sizeof x->label[0], "%s", v->label ? v->label : "(orphan)");
    x->size[x->n++] = v->size;
}

/* keep_succeeded keeps every succeeded task whatever run made it: only an orphan goes, and the
 * callback names the task behind each victim (the label) with its size. */
GP_TEST(gc_keep_succeeded_removes_only_orphans)
{
    char *dir;
    struct gp_store *s = fresh(&dir);
    char h1[65], h2[65], h3[65];
    GP_ASSERT_EQ_INT(st_put_text(s, "1.json", "[1]", h1), 0);
    GP_ASSERT_EQ_INT(st_put_text(s, "2.json", "[22]", h2), 0);
    GP_ASSERT_EQ_INT(st_put_text(s, "3.json", "[333]", h3), 0); /* no task records it */
    st_append(s, "old", "run_started", NULL, "{}");
    st_succeed(s, "old", "k1", h1, 3);
    st_append(s, "new", "run_started", NULL, "{}");
    st_succeed(s, "new", "k2", h2, 4);
    struct gp_store_err err;
    struct gp_store_gc_report rep;
    struct seen seen = {0};
    struct gp_store_gc_opts o = {.keep_succeeded = 1, .dry_run = 1};
    GP_ASSERT_EQ_INT(gp_store_gc(s, &o, on_victim, &seen, &rep, &err), GP_OK);
    GP_ASSERT_EQ_INT(rep.n_objects, 1);
    GP_ASSERT_EQ_INT(seen.n, 1);
    GP_ASSERT_STREQ(seen.sha[0], h3);
    GP_ASSERT_STREQ(seen.label[0], "(orphan)");
    /* the newest run only (what gc kept by default before): k1's object is a victim, named */
    memset(&seen, 0, sizeof seen);
    struct gp_store_gc_opts recent = {.keep_recent_runs = 1, .dry_run = 1};
    GP_ASSERT_EQ_INT(gp_store_gc(s, &recent, on_victim, &seen, &rep, &err), GP_OK);
    GP_ASSERT_EQ_INT(rep.n_objects, 2);
    int found = 0;
    for (size_t i = 0; i < seen.n; i++)
        if (!strcmp(seen.sha[i], h1)) {
            found = 1;
            GP_ASSERT_STREQ(seen.label[i], "k1");
            GP_ASSERT_EQ_INT(seen.size[i], 3);
        }
    GP_ASSERT(found);
    o.dry_run = 0;
    GP_ASSERT_EQ_INT(gp_store_gc(s, &o, NULL, NULL, &rep, &err), GP_OK);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, h1, 3, 0, &err), GP_OK);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, h2, 4, 0, &err), GP_OK);
    gp_store_close(s);
    st_rmrf(dir);
    free(dir);
}

GP_TEST_MAIN(put_hashes_dedups_and_checks, verify_finds_corrupt_truncated_and_missing,
             gc_keeps_what_is_asked, gc_keep_succeeded_removes_only_orphans)
