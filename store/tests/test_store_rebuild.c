/* test_store_rebuild.c: replaying the events gives identical projections after a mixed history
 * (succeeded, failed, cached, skipped, interrupted, gc, unknown kinds). */
#include "gp_test.h"
#include "store_test_util.h"

#include <sqlite3.h>

/* Full text dump of every p_ table, rows in primary-key order. */
static char *dump(const char *dir)
{
    char path[600];
    snprintf(path, sizeof path, "%s/store.db", dir);
    sqlite3 *db = NULL;
    sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL);
    size_t cap = 1 << 16, n = 0;
    char *out = calloc(cap, 1);
    sqlite3_stmt *t = NULL;
    sqlite3_prepare_v2(db,
                       "SELECT name FROM sqlite_master WHERE type='table' AND name LIKE 'p\\_%' "
                       "ESCAPE '\\' ORDER BY name",
                       -1, &t, NULL);
    while (sqlite3_step(t) == SQLITE_ROW) {
        char sql[200];
        snprintf(sql, sizeof sql, "SELECT * FROM %s ORDER BY 1, 2, 3", sqlite3_column_text(t, 0));
        sqlite3_stmt *q = NULL;
        sqlite3_prepare_v2(db, sql, -1, &q, NULL);
        while (sqlite3_step(q) == SQLITE_ROW) {
            for (int i = 0; i < sqlite3_column_count(q); i++) {
                const char *v = (const char *)sqlite3_column_text(q, i);
                char cell[4096];
                int k = snprintf(cell, sizeof cell, "%s%d:%s", i ? "|" : "\n",
                                 sqlite3_column_type(q, i), v ? v : "");
                if (n + (size_t)k + 1 >= cap) out = realloc(out, cap *= 2);
                memcpy(out + n, cell, (size_t)k + 1);
                n += (size_t)k;
            }
        }
        sqlite3_finalize(q);
    }
    sqlite3_finalize(t);
    sqlite3_close(db);
    return out;
}

#define K(c) c "000000000000000000000000000000000000000000000000000000000000000"

GP_TEST(rebuild_gives_identical_projections)
{
    char *dir = st_tmpdir("rebuild");
    struct gp_store *s = NULL;
    struct gp_store_err err;
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_WRITE, &s, &err), GP_OK);
    char h1[65], h2[65];
    GP_ASSERT_EQ_INT(st_put_text(s, "1.json", "{\"a\": 1}", h1), 0);
    GP_ASSERT_EQ_INT(st_put_text(s, "2.json", "{\"a\": 2}", h2), 0);
    const char *keys[] = {K("1"), K("2"), K("3"), K("4"), K("5")};
    st_append(s, "r1", "run_started", NULL, "{\"pipeline\": \"p\", \"n_tasks\": 5}");
    for (int i = 0; i < 5; i++) {
        char label[32];
        snprintf(label, sizeof label, "sim[R_rho=%d]", i);
        char *p = st_planned("dem.heap", label, i + 0.1, i ? keys[0] : NULL);
        st_append(s, "r1", "task_planned", keys[i], p);
        free(p);
    }
    char ok[512];
    for (int i = 0; i < 2; i++) {
        snprintf(ok, sizeof ok,
                 "{\"artifacts\": [{\"port\": \"out\", \"sha256\": \"%s\", \"size\": 8, "
                 "\"format\": \"json\"}], \"metrics\": [{\"name\": \"A\", \"value\": %d.5, "
                 "\"unit\": \"1\"}], \"wall_s\": 0.25}",
                 i ? h2 : h1, i);
        st_append(s, "r1", "task_started", keys[i],
                  "{\"attempt\": 1, \"pid\": 5, \"host\": \"h\"}");
        st_append(s, "r1", "task_succeeded", keys[i], ok);
    }
    st_append(s, "r1", "task_started", keys[2], "{\"attempt\": 1}");
    st_append(s, "r1", "task_failed", keys[2],
              "{\"status\": \"EINVAL\", \"error\": \"bad\", \"exit_code\": 3, \"wall_s\": 1}");
    st_append(s, "r1", "task_skipped", keys[3], "{\"reason\": \"upstream failed\"}");
    st_append(s, "r1", "task_started", keys[4], "{\"attempt\": 1}");
    /* the coordinator died here; the next run reconciles */
    st_append(s, "r2", "run_started", NULL, "{\"pipeline\": \"p\", \"n_tasks\": 5}");
    st_append(s, "r2", "task_interrupted", keys[4], "{\"reason\": \"no terminal event\"}");
    st_append(s, "r2", "task_cached", keys[0], "{}");
    st_append(s, "r2", "task_cached", keys[1], "{}");
    st_append(s, "r2", "mystery_kind", keys[1], "{\"future\": true}");
    st_append(s, "r2", "run_finished", NULL,
              "{\"status\": \"ok\", \"counts\": {\"ran\": 0, \"cached\": 2, \"failed\": 0, "
              "\"skipped\": 0}, \"wall_s\": 0.1}");
    struct gp_store_gc_opts gc = {0};
    const char *keep[] = {keys[0]};
    gc.keep_keys = keep;
    gc.n_keep_keys = 1;
    struct gp_store_gc_report rep;
    GP_ASSERT_EQ_INT(gp_store_gc(s, &gc, NULL, NULL, &rep, &err), GP_OK);
    GP_ASSERT_EQ_INT(rep.n_objects, 1);
    GP_ASSERT_EQ_INT(rep.n_tasks, 1);

    char d1[65], d2[65];
    GP_ASSERT_EQ_INT(gp_store_projection_digest(s, d1, &err), GP_OK);
    gp_store_close(s);
    char *before = dump(dir);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM artifacts WHERE collected=1"), 1);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM tasks WHERE reusable"), 1);

    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_WRITE, &s, &err), GP_OK);
    int64_t n = 0;
    GP_ASSERT_MSG(gp_store_rebuild(s, &n, &err) == GP_OK, "%s", err.msg);
    GP_ASSERT_EQ_INT(n, st_sql_int(dir, "SELECT count(*) FROM events"));
    GP_ASSERT_EQ_INT(gp_store_projection_digest(s, d2, &err), GP_OK);
    gp_store_close(s);
    char *after = dump(dir);
    GP_ASSERT(strlen(before) > 1000);
    GP_ASSERT_MSG(strcmp(before, after) == 0, "projections differ after rebuild:\n%s\n---\n%s",
                  before, after);
    GP_ASSERT_STREQ(d1, d2);
    /* statuses survived */
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(DISTINCT status) FROM tasks"), 4);
    free(before);
    free(after);
    st_rmrf(dir);
    free(dir);
}

GP_TEST_MAIN(rebuild_gives_identical_projections)
