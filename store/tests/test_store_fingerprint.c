/* test_store_fingerprint.c: object fingerprints (schema v4): a same-size damaged object is
 * re-hashed and refused however its file was made to look untouched (chmod, mtime restored, a
 * cp -p copy), a put replaces it, fingerprints are refreshed and survive a rebuild, bit rot that
 * keeps the fingerprint is found by a deep verify, and verify REPAIR un-caches every task that
 * shares a damaged object. */
#include "gp_test.h"
#include "store_test_util.h"

#include <fcntl.h>
#include <stdio.h>
#include <sys/stat.h>
#include <unistd.h>

static struct gp_store *fresh(char **dir)
{
    *dir = st_tmpdir("fingerprint");
    struct gp_store *s = NULL;
    struct gp_store_err err;
    if (gp_store_open(*dir, GP_STORE_WRITE, &s, &err) != GP_OK) exit(2);
    return s;
}

/* One run of task key (a run id of its own: a task succeeds once per run). */
static void succeed(struct gp_store *s, const char *key, const char *hex, size_t size)
{
    static int runs;
    char run[32];
    snprintf(run, sizeof run, "r%d", ++runs);
    st_succeed(s, run, key, hex, size);
}

/* Overwrite the object in place with same-size text (same inode), then chmod it back to 0444;
 * with keep_mtime, restore its mtime as touch -d does. Returns 0 on success. */
static int damage(struct gp_store *s, const char *hex, const char *text, int keep_mtime)
{
    char path[700];
    gp_store_object_path(s, hex, path, sizeof path);
    struct stat before;
    if (stat(path, &before) != 0 || chmod(path, 0644) != 0) return -1;
    int fd = open(path, O_WRONLY);
    if (fd < 0) return -1;
    ssize_t n = pwrite(fd, text, strlen(text), 0);
    close(fd);
    usleep(20000); /* a later chmod: past the file system's timestamp tick */
    if (n != (ssize_t)strlen(text) || chmod(path, 0444) != 0) return -1;
    if (!keep_mtime) return 0;
    struct timespec t[2] = {before.st_atim, before.st_mtim};
    return utimensat(AT_FDCWD, path, t, 0);
}

static int read_text(struct gp_store *s, const char *hex, char *buf, size_t size)
{
    char path[700];
    gp_store_object_path(s, hex, path, sizeof path);
    FILE *f = fopen(path, "rb");
    if (!f) return -1;
    size_t n = fread(buf, 1, size - 1, f);
    fclose(f);
    buf[n] = '\0';
    return 0;
}

GP_TEST(chmod_touch_and_cp_p_damage_is_rehashed)
{
    char *dir;
    struct gp_store *s = fresh(&dir);
    struct gp_store_err err;
    char hex[65];
    GP_ASSERT_EQ_INT(st_put_text(s, "a.json", "[1, 2, 3]", hex), 0);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, hex, 9, 0, &err), GP_OK);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM object_fingerprints"), 1);
    /* chmod after the write: ctime moves past mtime, as for an untouched object */
    GP_ASSERT_EQ_INT(damage(s, hex, "[1, 2, 4]", 0), 0);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, hex, 9, 0, &err), GP_EFORMAT);
    GP_ASSERT_CONTAINS(err.msg, "corrupt");
    /* a put of the right content re-hashes the same-name, same-size file and replaces it */
    char again[65], text[64];
    GP_ASSERT_EQ_INT(st_put_text(s, "b.json", "[1, 2, 3]", again), 0);
    GP_ASSERT_STREQ(again, hex);
    GP_ASSERT_EQ_INT(read_text(s, hex, text, sizeof text), 0);
    GP_ASSERT_STREQ(text, "[1, 2, 3]");
    GP_ASSERT_EQ_INT(gp_store_object_check(s, hex, 9, 0, &err), GP_OK);
    /* mtime restored (touch -d) */
    GP_ASSERT_EQ_INT(damage(s, hex, "[1, 2, 5]", 1), 0);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, hex, 9, 0, &err), GP_EFORMAT);
    GP_ASSERT_EQ_INT(st_put_text(s, "c.json", "[1, 2, 3]", again), 0);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, hex, 9, 0, &err), GP_OK);
    /* replaced by a cp -p copy of damaged bytes: new inode, the old mode and times */
    char path[700], copy[760];
    gp_store_object_path(s, hex, path, sizeof path);
    snprintf(copy, sizeof copy, "%s/copy", dir);
    struct stat sb;
    GP_ASSERT(stat(path, &sb) == 0);
    GP_ASSERT_EQ_INT(st_write(copy, "[1, 2, 6]", 9), 0);
    struct timespec t[2] = {sb.st_atim, sb.st_mtim};
    GP_ASSERT(chmod(copy, 0444) == 0 && utimensat(AT_FDCWD, copy, t, 0) == 0);
    GP_ASSERT(rename(copy, path) == 0);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, hex, 9, 0, &err), GP_EFORMAT);
    GP_ASSERT_EQ_INT(st_put_text(s, "d.json", "[1, 2, 3]", again), 0);
    GP_ASSERT_EQ_INT(read_text(s, hex, text, sizeof text), 0);
    GP_ASSERT_STREQ(text, "[1, 2, 3]");
    gp_store_close(s);
    st_rmrf(dir);
    free(dir);
}

GP_TEST(fingerprints_refresh_load_and_survive_rebuild)
{
    char *dir;
    struct gp_store *s = fresh(&dir);
    struct gp_store_err err;
    char hex[65], path[700];
    GP_ASSERT_EQ_INT(st_put_text(s, "a.json", "[7]", hex), 0);
    succeed(s, "k1", hex, 3);
    gp_store_object_path(s, hex, path, sizeof path);
    /* the snapshot carries the fingerprint of the file as stored */
    struct stat sb;
    GP_ASSERT(stat(path, &sb) == 0);
    struct gp_store_cache *c;
    GP_ASSERT_EQ_INT(gp_store_cache_load(s, &c, &err), GP_OK);
    const struct gp_store_cache_entry *e = gp_store_cache_find(c, "k1");
    GP_ASSERT(e && e->n_artifacts == 1 && e->artifacts[0].fp.known);
    GP_ASSERT_EQ_INT(e->artifacts[0].fp.inode, sb.st_ino);
    GP_ASSERT_EQ_INT(e->artifacts[0].fp.ctime_ns,
                     (int64_t)sb.st_ctim.tv_sec * 1000000000 + sb.st_ctim.tv_nsec);
    GP_ASSERT_EQ_INT(gp_store_artifact_check(s, &e->artifacts[0], 0, &err), GP_OK);
    /* a harmless chmod: the fingerprint differs, the re-hash matches, the row is refreshed */
    usleep(20000);
    GP_ASSERT(chmod(path, 0444) == 0);
    GP_ASSERT(stat(path, &sb) == 0);
    GP_ASSERT_EQ_INT(gp_store_artifact_check(s, &e->artifacts[0], 0, &err), GP_OK);
    char sql[200];
    snprintf(sql, sizeof sql, "SELECT ctime_ns = %lld FROM object_fingerprints",
             (long long)sb.st_ctim.tv_sec * 1000000000 + sb.st_ctim.tv_nsec);
    GP_ASSERT_EQ_INT(st_sql_int(dir, sql), 1);
    gp_store_cache_free(c);
    /* a rebuild replays projections only: the fingerprint stays, the digest is unchanged */
    char d1[65], d2[65];
    GP_ASSERT_EQ_INT(gp_store_projection_digest(s, d1, &err), GP_OK);
    GP_ASSERT_EQ_INT(gp_store_rebuild(s, NULL, &err), GP_OK);
    GP_ASSERT_EQ_INT(gp_store_projection_digest(s, d2, &err), GP_OK);
    GP_ASSERT_STREQ(d1, d2);
    GP_ASSERT_EQ_INT(st_sql_int(dir, sql), 1);
    /* a missing fingerprint (a store upgraded from v3) means "re-hash before trusting" */
    GP_ASSERT_EQ_INT(st_sql_exec(dir, "DELETE FROM object_fingerprints"), 0);
    GP_ASSERT_EQ_INT(damage(s, hex, "[8]", 1), 0);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, hex, 3, 0, &err), GP_EFORMAT);
    gp_store_close(s);
    /* the v4 and v5 migrations add the table to a v3 store */
    GP_ASSERT_EQ_INT(
        st_sql_exec(dir, "DROP TABLE object_fingerprints; DROP VIEW labels; DROP TABLE p_labels; "
                         "PRAGMA user_version = 3"),
        0);
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_WRITE, &s, &err), GP_OK);
    GP_ASSERT_EQ_INT(gp_store_schema_version(s), GP_STORE_SCHEMA_VERSION);
    gp_store_close(s);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM object_fingerprints"), 0);
    st_rmrf(dir);
    free(dir);
}

struct seen {
    size_t n, repaired;
    char last[700];
};

static void on_problem(void *ctx, const struct gp_store_problem *p)
{
    struct seen *v = ctx;
    v->n++;
    v->repaired += p->repaired != 0;
    snprintf(v->last, sizeof v->last, "%s", p->message);
    printf("    verify: %s%s\n", p->message, p->repaired ? " [repaired]" : "");
}

GP_TEST(bit_rot_with_the_same_fingerprint_is_found_by_verify)
{
    char *dir;
    struct gp_store *s = fresh(&dir);
    struct gp_store_err err;
    char hex[65], path[700];
    GP_ASSERT_EQ_INT(st_put_text(s, "a.json", "[1, 2, 3]", hex), 0);
    succeed(s, "k1", hex, 9);
    GP_ASSERT_EQ_INT(damage(s, hex, "[1, 2, 9]", 1), 0);
    /* bit rot under the file system: the stat is as recorded (no user can fake ctime, so the
     * row is made to match the damaged file) */
    gp_store_object_path(s, hex, path, sizeof path);
    struct stat sb;
    GP_ASSERT(stat(path, &sb) == 0);
    char sql[300];
    snprintf(sql, sizeof sql,
             "UPDATE object_fingerprints SET mtime_ns = %lld, ctime_ns = %lld, inode = %lld",
             (long long)sb.st_mtim.tv_sec * 1000000000 + sb.st_mtim.tv_nsec,
             (long long)sb.st_ctim.tv_sec * 1000000000 + sb.st_ctim.tv_nsec, (long long)sb.st_ino);
    GP_ASSERT_EQ_INT(st_sql_exec(dir, sql), 0);
    /* a run's check (one stat) cannot see it, nor can a quick verify */
    GP_ASSERT_EQ_INT(gp_store_object_check(s, hex, 9, 0, &err), GP_OK);
    struct seen v = {0};
    size_t n = 9;
    GP_ASSERT_EQ_INT(gp_store_verify(s, GP_STORE_VERIFY_QUICK, on_problem, &v, &n, &err), GP_OK);
    GP_ASSERT_EQ_INT(n, 0);
    /* verify re-hashes: found, and the fingerprint is dropped so runs stop trusting it */
    GP_ASSERT_EQ_INT(gp_store_verify(s, 0, on_problem, &v, &n, &err), GP_OK);
    GP_ASSERT_EQ_INT(n, 1);
    GP_ASSERT_CONTAINS(v.last, "corrupt");
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM object_fingerprints"), 0);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, hex, 9, 0, &err), GP_EFORMAT);
    gp_store_close(s);
    st_rmrf(dir);
    free(dir);
}

GP_TEST(repair_uncaches_every_task_sharing_a_damaged_object)
{
    char *dir;
    struct gp_store *s = fresh(&dir);
    struct gp_store_err err;
    char shared[65], other[65], path[700];
    GP_ASSERT_EQ_INT(st_put_text(s, "a.json", "[1, 2, 3]", shared), 0);
    GP_ASSERT_EQ_INT(st_put_text(s, "b.json", "[4, 5, 6]", other), 0);
    succeed(s, "k1", shared, 9);
    succeed(s, "k2", shared, 9); /* deduped: the same object */
    succeed(s, "k3", other, 9);
    GP_ASSERT_EQ_INT(damage(s, shared, "[1, 2, 4]", 1), 0);
    gp_store_object_path(s, shared, path, sizeof path);
    /* READ_ONLY handles cannot repair */
    struct gp_store *ro = NULL;
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_READ_ONLY, &ro, &err), GP_OK);
    size_t n = 0;
    GP_ASSERT_EQ_INT(gp_store_verify(ro, GP_STORE_VERIFY_REPAIR, NULL, NULL, &n, &err), GP_EINVAL);
    gp_store_close(ro);
    struct seen v = {0};
    GP_ASSERT_EQ_INT(gp_store_verify(s, GP_STORE_VERIFY_REPAIR, on_problem, &v, &n, &err), GP_OK);
    GP_ASSERT_EQ_INT(n, 1);
    GP_ASSERT_EQ_INT(v.repaired, 1);
    GP_ASSERT_CONTAINS(v.last, "removed; 2 tasks will run again");
    GP_ASSERT(access(path, F_OK) != 0);
    struct gp_store_task_rec rec;
    for (int i = 0; i < 2; i++) {
        GP_ASSERT_EQ_INT(gp_store_task_lookup(s, i ? "k2" : "k1", &rec, &err), GP_OK);
        GP_ASSERT(!rec.reusable);
        gp_store_task_rec_free(&rec);
    }
    GP_ASSERT_EQ_INT(gp_store_task_lookup(s, "k3", &rec, &err), GP_OK);
    GP_ASSERT(rec.reusable);
    gp_store_task_rec_free(&rec);
    GP_ASSERT_EQ_INT(st_sql_int(dir,
                                "SELECT count(*) FROM events WHERE kind = 'artifact_collected' AND "
                                "json_extract(payload, '$.reason') = 'damaged'"),
                     1);
    /* clean now, and still after a rebuild (the event is replayed) */
    GP_ASSERT_EQ_INT(gp_store_verify(s, 0, NULL, NULL, &n, &err), GP_OK);
    GP_ASSERT_EQ_INT(n, 0);
    GP_ASSERT_EQ_INT(gp_store_rebuild(s, NULL, &err), GP_OK);
    GP_ASSERT_EQ_INT(gp_store_task_lookup(s, "k1", &rec, &err), GP_OK);
    GP_ASSERT(!rec.reusable);
    gp_store_task_rec_free(&rec);
    /* the task runs again: a cache hit with good bytes */
    GP_ASSERT_EQ_INT(st_put_text(s, "c.json", "[1, 2, 3]", shared), 0);
    succeed(s, "k1", shared, 9);
    GP_ASSERT_EQ_INT(gp_store_verify(s, 0, NULL, NULL, &n, &err), GP_OK);
    GP_ASSERT_EQ_INT(n, 0);
    GP_ASSERT_EQ_INT(gp_store_object_check(s, shared, 9, 0, &err), GP_OK);
    gp_store_close(s);
    st_rmrf(dir);
    free(dir);
}

GP_TEST_MAIN(chmod_touch_and_cp_p_damage_is_rehashed, fingerprints_refresh_load_and_survive_rebuild,
             bit_rot_with_the_same_fingerprint_is_found_by_verify,
             repair_uncaches_every_task_sharing_a_damaged_object)
