/* test_store_events.c: appends and projections, append-only events, transactions, lookups,
 * the cache snapshot, unfinished tasks and pre-image comparison. */
#include "gp_test.h"
#include "store_test_util.h"

#include <sqlite3.h>
#include <unistd.h>

#define KA "aaaa000000000000000000000000000000000000000000000000000000000001"
#define KB "bbbb000000000000000000000000000000000000000000000000000000000002"
#define KC "cccc000000000000000000000000000000000000000000000000000000000003"

static struct gp_store *fresh(char **dir)
{
    *dir = st_tmpdir("events");
    struct gp_store *s = NULL;
    struct gp_store_err err;
    if (gp_store_open(*dir, GP_STORE_WRITE, &s, &err) != GP_OK) {
        fprintf(stderr, "%s\n", err.msg);
        exit(2);
    }
    return s;
}

GP_TEST(append_updates_projections)
{
    char *dir;
    struct gp_store *s = fresh(&dir);
    char hex[65];
    GP_ASSERT_EQ_INT(st_put_text(s, "a.json", "{\"x\": 1}", hex), 0);
    st_append(s, "r1", "run_started", NULL,
              "{\"pipeline\": \"quick\", \"file\": \"/p/q.yaml\", \"argv\": [\"granpipe\", "
              "\"run\"], \"host\": \"h\", \"pid\": 42, \"granpipe\": \"0.1.0\", \"n_tasks\": 2}");
    char *pa = st_planned("mixture", "mix[R_rho=2]", 2.0, NULL);
    char *pb = st_planned("dem.heap", "sim[R_rho=2]", 2.0, KA);
    st_append(s, "r1", "task_planned", KA, pa);
    st_append(s, "r1", "task_planned", KB, pb);
    st_append(s, "r1", "task_planned", KA, pa); /* replanned: harmless */
    st_append(s, "r1", "task_started", KA, "{\"attempt\": 1, \"pid\": 7, \"host\": \"h\"}");
    char ok[512];
    snprintf(ok, sizeof ok,
             "{\"artifacts\": [{\"port\": \"species\", \"sha256\": \"%s\", \"size\": 8, "
             "\"format\": \"json\"}], \"metrics\": [{\"name\": \"c_eq\", \"value\": 0.25, "
             "\"unit\": \"1\"}], \"wall_s\": 1.5}",
             hex);
    st_append(s, "r1", "task_succeeded", KA, ok);
    st_append(s, "r1", "task_started", KB, "{\"attempt\": 1, \"pid\": 8, \"host\": \"h\"}");
    st_append(s, "r1", "task_failed", KB,
              "{\"status\": \"ENUMERIC\", \"error\": \"diverged\", \"signal\": 11, "
              "\"signal_name\": \"SIGSEGV\", \"log_tail\": \"...\", \"wall_s\": 0.5, "
              "\"timeout\": false}");
    st_append(s, "r1", "some_future_kind", KB, "{\"x\": [1, 2]}"); /* stored, ignored */
    st_append(s, "r1", "run_finished", NULL,
              "{\"status\": \"failed\", \"counts\": {\"ran\": 1, \"cached\": 0, "
              "\"failed\": 1, \"skipped\": 0}, \"wall_s\": 2.0}");
    gp_store_close(s);

    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM events"), 10);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM tasks"), 2);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT attempts FROM tasks WHERE status='succeeded'"), 1);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT reusable FROM tasks WHERE label='mix[R_rho=2]'"), 1);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM tasks WHERE status='failed' AND "
                                     "signal='SIGSEGV' AND error='diverged' AND timeout=0"),
                     1);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM params"), 12);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT typeof(value)='real' AND value=2.0 FROM params "
                                     "WHERE name='R_rho' AND key='" KA "'"),
                     1);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT typeof(value)='integer' AND value=100 FROM params "
                                     "WHERE name='n' AND key='" KA "'"),
                     1);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT value='[0.1,0.2]' FROM params WHERE name='radii' "
                                     "AND key='" KA "'"),
                     1);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT hashed FROM params WHERE name='threads' LIMIT 1"), 0);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM sweep WHERE var='R_rho' AND value=2"),
                     2);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM lineage WHERE key='" KB
                                     "' AND input_key='" KA "' AND port='species' AND idx=0 "
                                     "AND input_label='mix[R_rho=2]'"),
                     1);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT value*100 FROM metrics WHERE name='c_eq'"), 25);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT size FROM artifacts WHERE port='species'"), 8);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM runs WHERE status='failed' AND ran=1 "
                                     "AND failed=1 AND n_tasks=2 AND pid=42 AND "
                                     "pipeline='quick' AND finished_at IS NOT NULL"),
                     1);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM run_tasks WHERE run_id='r1' AND "
                                     "((key='" KA "' AND outcome='ran') OR (key='" KB
                                     "' AND outcome='failed'))"),
                     2);
    free(pa);
    free(pb);
    st_rmrf(dir);
    free(dir);
}

GP_TEST(bad_payloads_are_refused)
{
    char *dir;
    struct gp_store *s = fresh(&dir);
    struct gp_store_err err;
    GP_ASSERT_EQ_INT(gp_store_append(s, "r", "task_cached", KA, "[1]", NULL, &err), GP_EINVAL);
    GP_ASSERT_CONTAINS(err.msg, "not a JSON object");
    GP_ASSERT_EQ_INT(gp_store_append(s, "r", "task_cached", KA, "{", NULL, &err), GP_EINVAL);
    GP_ASSERT_EQ_INT(gp_store_append(s, "r", "Bad Kind", KA, "{}", NULL, &err), GP_EINVAL);
    GP_ASSERT_CONTAINS(err.msg, "bad event kind");
    int64_t seq = 0;
    GP_ASSERT_EQ_INT(gp_store_append(s, "r", "task_cached", KA, "{}", &seq, &err), GP_OK);
    GP_ASSERT_EQ_INT(seq, 1);
    gp_store_close(s);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM events"), 1);
    st_rmrf(dir);
    free(dir);
}

GP_TEST(events_are_append_only)
{
    char *dir;
    struct gp_store *s = fresh(&dir);
    st_append(s, "r", "task_cached", KA, "{}");
    struct gp_store_err err;
    /* through the library (even on a WRITE handle, queries are read-only) */
    GP_ASSERT_EQ_INT(gp_store_query_rows(s, "DELETE FROM events", NULL, NULL, NULL, &err),
                     GP_ESTORE);
    GP_ASSERT_CONTAINS(err.msg, "DELETE is not allowed");
    GP_ASSERT_EQ_INT(gp_store_query_rows(s, "UPDATE events SET kind='x'", NULL, NULL, NULL, &err),
                     GP_ESTORE);
    GP_ASSERT_CONTAINS(err.msg, "UPDATE is not allowed");
    gp_store_close(s);
    /* through a plain connection: the triggers */
    char path[600];
    snprintf(path, sizeof path, "%s/store.db", dir);
    sqlite3 *db = NULL;
    GP_ASSERT_EQ_INT(sqlite3_open(path, &db), SQLITE_OK);
    char *msg = NULL;
    GP_ASSERT(sqlite3_exec(db, "DELETE FROM events", NULL, NULL, &msg) != SQLITE_OK);
    GP_ASSERT_CONTAINS(msg, "append-only");
    sqlite3_free(msg);
    msg = NULL;
    GP_ASSERT(sqlite3_exec(db, "UPDATE events SET payload='{}'", NULL, NULL, &msg) != SQLITE_OK);
    GP_ASSERT_CONTAINS(msg, "append-only");
    sqlite3_free(msg);
    sqlite3_close(db);
    /* and through the sqlite3 shell if there is one */
    if (access("/usr/bin/sqlite3", X_OK) == 0) {
        char cmd[800];
        snprintf(cmd, sizeof cmd, "/usr/bin/sqlite3 '%s' 'DELETE FROM events' 2>/dev/null", path);
        GP_ASSERT(system(cmd) != 0);
    }
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM events"), 1);
    st_rmrf(dir);
    free(dir);
}

GP_TEST(transactions_commit_and_roll_back)
{
    char *dir;
    struct gp_store *s = fresh(&dir);
    struct gp_store_err err;
    GP_ASSERT_EQ_INT(gp_store_begin(s, &err), GP_OK);
    GP_ASSERT_EQ_INT(gp_store_begin(s, &err), GP_EINVAL);
    st_append(s, "r", "task_cached", KA, "{}");
    st_append(s, "r", "task_cached", KB, "{}");
    /* a bad payload inside the batch does not spoil it */
    GP_ASSERT_EQ_INT(gp_store_append(s, "r", "task_cached", KC, "nope", NULL, &err), GP_EINVAL);
    /* readers do not see an uncommitted batch */
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM events"), 0);
    GP_ASSERT_EQ_INT(gp_store_commit(s, &err), GP_OK);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM events"), 2);
    GP_ASSERT_EQ_INT(gp_store_begin(s, &err), GP_OK);
    st_append(s, "r", "task_cached", KC, "{}");
    GP_ASSERT_EQ_INT(gp_store_rollback(s, &err), GP_OK);
    GP_ASSERT_EQ_INT(gp_store_commit(s, &err), GP_EINVAL);
    gp_store_close(s);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM events"), 2);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM tasks"), 2);
    st_rmrf(dir);
    free(dir);
}

static void succeed(struct gp_store *s, const char *run, const char *key, const char *hex)
{
    char ok[512];
    snprintf(ok, sizeof ok,
             "{\"artifacts\": [{\"port\": \"out\", \"sha256\": \"%s\", \"size\": 5, "
             "\"format\": \"json\"}], \"metrics\": [], \"wall_s\": 0.1}",
             hex);
    st_append(s, run, "task_started", key, "{\"attempt\": 1, \"pid\": 1, \"host\": \"h\"}");
    st_append(s, run, "task_succeeded", key, ok);
}

GP_TEST(lookup_cache_and_unfinished)
{
    char *dir;
    struct gp_store *s = fresh(&dir);
    char hex[65];
    GP_ASSERT_EQ_INT(st_put_text(s, "x.json", "[1,2]", hex), 0);
    char *p1 = st_planned("dem.heap", "sim[R_rho=1]", 1.0, NULL);
    char *p2 = st_planned("dem.heap", "sim[R_rho=2]", 2.0, NULL);
    char *p3 = st_planned("dem.heap", "sim[R_rho=3]", 3.0, NULL);
    st_append(s, "r", "task_planned", KA, p1);
    st_append(s, "r", "task_planned", KB, p2);
    st_append(s, "r", "task_planned", KC, p3);
    succeed(s, "r", KA, hex);
    st_append(s, "r", "task_started", KB, "{\"attempt\": 1, \"pid\": 99, \"host\": \"hb\"}");

    struct gp_store_task_rec rec;
    struct gp_store_err err;
    GP_ASSERT_EQ_INT(gp_store_task_lookup(s, KA, &rec, &err), GP_OK);
    GP_ASSERT_EQ_INT(rec.status, GP_STORE_TASK_SUCCEEDED);
    GP_ASSERT(rec.reusable);
    GP_ASSERT_EQ_INT(rec.n_artifacts, 1);
    GP_ASSERT_STREQ(rec.artifacts[0].sha256, hex);
    GP_ASSERT_STREQ(rec.artifacts[0].port, "out");
    GP_ASSERT_STREQ(rec.artifacts[0].format, "json");
    GP_ASSERT_EQ_INT(rec.artifacts[0].size, 5);
    gp_store_task_rec_free(&rec);
    GP_ASSERT_EQ_INT(gp_store_task_lookup(s, KB, &rec, &err), GP_OK);
    GP_ASSERT_EQ_INT(rec.status, GP_STORE_TASK_RUNNING);
    GP_ASSERT(!rec.reusable);
    gp_store_task_rec_free(&rec);
    GP_ASSERT_EQ_INT(gp_store_task_lookup(s, "nope", &rec, &err), GP_OK);
    GP_ASSERT_EQ_INT(rec.status, GP_STORE_TASK_UNKNOWN);
    GP_ASSERT_STREQ(gp_store_task_status_name(GP_STORE_TASK_INTERRUPTED), "interrupted");

    struct gp_store_cache *c = NULL;
    GP_ASSERT_MSG(gp_store_cache_load(s, &c, &err) == GP_OK, "%s", err.msg);
    GP_ASSERT_EQ_INT(gp_store_cache_size(c), 1);
    const struct gp_store_cache_entry *e = gp_store_cache_find(c, KA);
    GP_ASSERT(e != NULL);
    GP_ASSERT_EQ_INT(e->n_artifacts, 1);
    GP_ASSERT_STREQ(e->artifacts[0].sha256, hex);
    GP_ASSERT(gp_store_cache_find(c, KB) == NULL);
    gp_store_cache_free(c);

    struct gp_store_unfinished *u = NULL;
    size_t n = 0;
    GP_ASSERT_EQ_INT(gp_store_unfinished(s, &u, &n, &err), GP_OK);
    GP_ASSERT_EQ_INT(n, 1);
    GP_ASSERT_STREQ(u[0].key, KB);
    GP_ASSERT_STREQ(u[0].host, "hb");
    GP_ASSERT_EQ_INT(u[0].pid, 99);
    gp_store_unfinished_free(u, n);
    st_append(s, "r2", "task_interrupted", KB, "{\"reason\": \"coordinator died\"}");
    GP_ASSERT_EQ_INT(gp_store_unfinished(s, &u, &n, &err), GP_OK);
    GP_ASSERT_EQ_INT(n, 0);
    gp_store_unfinished_free(u, n);
    GP_ASSERT_EQ_INT(gp_store_task_lookup(s, KB, &rec, &err), GP_OK);
    GP_ASSERT_EQ_INT(rec.status, GP_STORE_TASK_INTERRUPTED);
    gp_store_task_rec_free(&rec);

    /* pre-images: the closest reusable task of the stage, and what differs */
    char *pre = NULL, *stage = NULL;
    GP_ASSERT_EQ_INT(gp_store_preimage(s, KC, &pre, &stage, &err), GP_OK);
    GP_ASSERT_STREQ(stage, "dem.heap");
    GP_ASSERT_CONTAINS(pre, "\"R_rho\":3");
    char *ck = NULL, *cpre = NULL;
    size_t nd = 0;
    GP_ASSERT_EQ_INT(gp_store_closest(s, stage, pre, KC, &ck, &cpre, &nd, &err), GP_OK);
    GP_ASSERT_STREQ(ck, KA);
    GP_ASSERT_EQ_INT(nd, 1);
    GP_ASSERT_EQ_INT(gp_store_preimage_diff(pre, cpre, NULL, NULL), 1);
    GP_ASSERT_EQ_INT(gp_store_preimage_diff("{\"a\":{\"b\":[1,2]},\"c\":1}",
                                            "{\"a\":{\"b\":[1,3]},\"d\":1}", NULL, NULL),
                     3);
    free(ck);
    free(cpre);
    GP_ASSERT_EQ_INT(gp_store_closest(s, "nostage", pre, NULL, &ck, &cpre, &nd, &err),
                     GP_ENOTFOUND);
    free(pre);
    GP_ASSERT_EQ_INT(gp_store_preimage(s, "nokey", &pre, NULL, &err), GP_ENOTFOUND);
    free(pre);
    free(stage);
    free(ck);
    free(cpre);
    free(p1);
    free(p2);
    free(p3);
    gp_store_close(s);
    st_rmrf(dir);
    free(dir);
}

GP_TEST(skipped_and_cached_outcomes)
{
    char *dir;
    struct gp_store *s = fresh(&dir);
    char hex[65];
    GP_ASSERT_EQ_INT(st_put_text(s, "x.json", "[1,2]", hex), 0);
    char *p1 = st_planned("mixture", "mix", 1.0, NULL);
    st_append(s, "r1", "task_planned", KA, p1);
    succeed(s, "r1", KA, hex);
    st_append(s, "r2", "task_planned", KA, p1);
    st_append(s, "r2", "task_cached", KA, "{}");
    st_append(s, "r2", "task_skipped", KA, "{\"reason\": \"x\", \"upstream\": \"y\"}");
    st_append(s, "r2", "task_planned", KB, p1);
    st_append(s, "r2", "task_skipped", KB,
              "{\"reason\": \"upstream failed\", \"upstream\": \"" KC "\"}");
    gp_store_close(s);
    /* a skip never hides a success */
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT status='succeeded' FROM tasks WHERE key='" KA "'"), 1);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT status='skipped' AND upstream='" KC
                                     "' FROM tasks WHERE key='" KB "'"),
                     1);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM run_tasks WHERE run_id='r2'"), 2);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT outcome='ran' FROM run_tasks WHERE run_id='r1'"), 1);
    free(p1);
    st_rmrf(dir);
    free(dir);
}

GP_TEST_MAIN(append_updates_projections, bad_payloads_are_refused, events_are_append_only,
             transactions_commit_and_roll_back, lookup_cache_and_unfinished,
             skipped_and_cached_outcomes)
