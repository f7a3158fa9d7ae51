/* test_store_schema.c: store creation, reopening, schema version, views, read-only opens. */
#include "gp_test.h"
#include "store_test_util.h"

#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

GP_TEST(create_and_reopen)
{
    char *dir = st_tmpdir("schema");
    char path[600];
    snprintf(path, sizeof path, "%s/ws", dir);
    struct gp_store *s = NULL;
    struct gp_store_err err = {{0}};
    GP_ASSERT_EQ_INT(gp_store_open(path, GP_STORE_WRITE, &s, &err), GP_OK);
    GP_ASSERT_EQ_INT(gp_store_schema_version(s), GP_STORE_SCHEMA_VERSION);
    GP_ASSERT(gp_store_is_writable(s));
    GP_ASSERT(gp_store_is_wal(s));
    const char *subs[] = {"objects", "logs", "tmp", "scratch", "store.db", "lock"};
    for (size_t i = 0; i < 6; i++) {
        char p[700];
        struct stat sb;
        snprintf(p, sizeof p, "%s/%s", path, subs[i]);
        GP_ASSERT_MSG(stat(p, &sb) == 0, "missing %s", p);
    }
    /* a leftover in tmp/ is removed by the next WRITE open */
    char junk[700];
    GP_ASSERT_EQ_INT(gp_store_tmp_path(s, "partial.h5", junk, sizeof junk), GP_OK);
    GP_ASSERT_EQ_INT(st_write(junk, "x", 1), 0);
    st_append(s, "r1", "run_started", NULL, "{\"pipeline\": \"p\"}");
    gp_store_close(s);

    GP_ASSERT_EQ_INT(gp_store_open(path, GP_STORE_WRITE, &s, &err), GP_OK);
    struct stat sb;
    GP_ASSERT_MSG(stat(junk, &sb) != 0, "tmp/ was not cleaned");
    GP_ASSERT_EQ_INT(gp_store_schema_version(s), GP_STORE_SCHEMA_VERSION);
    gp_store_close(s);
    GP_ASSERT_EQ_INT(st_sql_int(path, "SELECT count(*) FROM events"), 1);
    GP_ASSERT_EQ_INT(st_sql_int(path, "PRAGMA user_version"), GP_STORE_SCHEMA_VERSION);
    const char *views[] = {"tasks", "params",    "metrics", "lineage",
                           "runs",  "artifacts", "sweep",   "run_tasks"};
    for (size_t i = 0; i < sizeof views / sizeof views[0]; i++) {
        char q[200];
        snprintf(q, sizeof q, "SELECT count(*) FROM sqlite_master WHERE type='view' AND name='%s'",
                 views[i]);
        GP_ASSERT_MSG(st_sql_int(path, q) == 1, "view %s missing", views[i]);
    }
    /* read-only open works and refuses appends */
    GP_ASSERT_EQ_INT(gp_store_open(path, GP_STORE_READ_ONLY, &s, &err), GP_OK);
    GP_ASSERT(!gp_store_is_writable(s));
    GP_ASSERT_EQ_INT(gp_store_append(s, "r", "task_cached", "k", "{}", NULL, &err), GP_EINVAL);
    GP_ASSERT_CONTAINS(err.msg, "opened for writing");
    gp_store_close(s);
    st_rmrf(dir);
    free(dir);
}

GP_TEST(read_only_without_store_fails_clearly)
{
    char *dir = st_tmpdir("nostore");
    struct gp_store *s = NULL;
    struct gp_store_err err = {{0}};
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_READ_ONLY, &s, &err), GP_ENOTFOUND);
    GP_ASSERT(s == NULL);
    GP_ASSERT_CONTAINS(err.msg, "no store at");
    GP_ASSERT_CONTAINS(err.msg, dir);
    /* and it did not create one */
    char p[700];
    struct stat sb;
    snprintf(p, sizeof p, "%s/store.db", dir);
    GP_ASSERT(stat(p, &sb) != 0);
    st_rmrf(dir);
    free(dir);
}

GP_TEST(interrupted_creation_is_recovered)
{
    char *dir = st_tmpdir("interrupted");
    char p[700];
    struct stat sb;
    struct gp_store *s = NULL;
    struct gp_store_err err = {{0}};
    /* a creation stopped before its rename leaves a half-written tmp/store-init.db and no
     * store.db: readers see no store, and the next writer starts the creation afresh */
    snprintf(p, sizeof p, "%s/tmp", dir);
    GP_ASSERT_EQ_INT(mkdir(p, 0755), 0);
    snprintf(p, sizeof p, "%s/tmp/store-init.db", dir);
    GP_ASSERT_EQ_INT(st_write(p, "half a page", 11), 0);
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_READ_ONLY, &s, &err), GP_ENOTFOUND);
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_WRITE, &s, &err), GP_OK);
    GP_ASSERT_EQ_INT(gp_store_schema_version(s), GP_STORE_SCHEMA_VERSION);
    gp_store_close(s);
    GP_ASSERT_MSG(stat(p, &sb) != 0, "tmp/store-init.db left behind");

    /* an empty store.db of version 0, as granpipe before the atomic creation could leave:
     * a reader says what to do, a writer creates the schema in it */
    snprintf(p, sizeof p, "%s/store.db", dir);
    GP_ASSERT_EQ_INT(unlink(p), 0);
    GP_ASSERT_EQ_INT(st_sql_exec(dir, "PRAGMA journal_mode=WAL"), SQLITE_OK);
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_READ_ONLY, &s, &err), GP_ESTORE);
    GP_ASSERT_CONTAINS(err.msg, "never initialized");
    GP_ASSERT_CONTAINS(err.msg, "granpipe run");
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_WRITE, &s, &err), GP_OK);
    gp_store_close(s);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "PRAGMA user_version"), GP_STORE_SCHEMA_VERSION);
    st_rmrf(dir);
    free(dir);
}

GP_TEST(newer_schema_is_refused)
{
    char *dir = st_tmpdir("newer");
    struct gp_store *s = NULL;
    struct gp_store_err err = {{0}};
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_WRITE, &s, &err), GP_OK);
    gp_store_close(s);
    GP_ASSERT_EQ_INT(st_sql_exec(dir, "PRAGMA user_version = 99"), SQLITE_OK);
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_WRITE, &s, &err), GP_ESTORE);
    GP_ASSERT_CONTAINS(err.msg, "newer");
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_READ_ONLY, &s, &err), GP_ESTORE);
    st_rmrf(dir);
    free(dir);
}

GP_TEST(default_dir_from_env)
{
    setenv("GRANPIPE_STORE", "/x/y", 1);
    GP_ASSERT_STREQ(gp_store_default_dir(), "/x/y");
    unsetenv("GRANPIPE_STORE");
    GP_ASSERT_STREQ(gp_store_default_dir(), ".granpipe");
}

GP_TEST_MAIN(create_and_reopen, read_only_without_store_fails_clearly,
             interrupted_creation_is_recovered, newer_schema_is_refused, default_dir_from_env)
