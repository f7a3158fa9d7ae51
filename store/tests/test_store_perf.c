/* test_store_perf.c: append and lookup speed. Prints the times; asserts only generous bounds so
 * this is not a timed benchmark (target: 10,000 task_cached appends in one transaction < 0.2 s). */
#include "gp_test.h"
#include "store_test_util.h"

#define N 10000

static void key_of(int i, char key[65])
{
    snprintf(key, 65, "%064x", i * 2654435761u);
}

GP_TEST(ten_thousand_cached_tasks)
{
    char *dir = st_tmpdir("perf");
    struct gp_store *s = NULL;
    struct gp_store_err err;
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_WRITE, &s, &err), GP_OK);
    char hex[65];
    GP_ASSERT_EQ_INT(st_put_text(s, "o.json", "[1]", hex), 0);
    char ok[300];
    snprintf(ok, sizeof ok,
             "{\"artifacts\": [{\"port\": \"out\", \"sha256\": \"%s\", \"size\": 3, "
             "\"format\": \"json\"}], \"metrics\": [{\"name\": \"A\", \"value\": 1.5, "
             "\"unit\": \"1\"}], \"wall_s\": 0.1}",
             hex);
    char *planned = st_planned("bin", "bin[x]", 1.0, NULL);
    /* the first run: plan, start, succeed, grouped in commits of 500 tasks */
    double t0 = st_now();
    char key[65];
    for (int i = 0; i < N; i++) {
        if (i % 500 == 0) GP_ASSERT_EQ_INT(gp_store_begin(s, &err), GP_OK);
        key_of(i, key);
        st_append(s, "r1", "task_planned", key, planned);
        st_append(s, "r1", "task_started", key, "{\"attempt\": 1, \"pid\": 1, \"host\": \"h\"}");
        st_append(s, "r1", "task_succeeded", key, ok);
        if (i % 500 == 499) GP_ASSERT_EQ_INT(gp_store_commit(s, &err), GP_OK);
    }
    double t_run = st_now() - t0;

    /* the no-op resume: lookups, then 10,000 task_cached in one transaction */
    t0 = st_now();
    struct gp_store_cache *c = NULL;
    GP_ASSERT_EQ_INT(gp_store_cache_load(s, &c, &err), GP_OK);
    double t_load = st_now() - t0;
    GP_ASSERT_EQ_INT(gp_store_cache_size(c), N);
    t0 = st_now();
    int hits = 0;
    for (int i = 0; i < N; i++) {
        key_of(i, key);
        const struct gp_store_cache_entry *e = gp_store_cache_find(c, key);
        hits += e && e->n_artifacts == 1;
    }
    double t_find = st_now() - t0;
    GP_ASSERT_EQ_INT(hits, N);
    gp_store_cache_free(c);

    t0 = st_now();
    for (int i = 0; i < N; i++) {
        struct gp_store_task_rec rec;
        key_of(i, key);
        GP_ASSERT_EQ_INT(gp_store_task_lookup(s, key, &rec, &err), GP_OK);
        GP_ASSERT(rec.reusable);
        gp_store_task_rec_free(&rec);
    }
    double t_lookup = st_now() - t0;

    t0 = st_now();
    GP_ASSERT_EQ_INT(gp_store_begin(s, &err), GP_OK);
    for (int i = 0; i < N; i++) {
        key_of(i, key);
        st_append(s, "r2", "task_cached", key, "{}");
    }
    GP_ASSERT_EQ_INT(gp_store_commit(s, &err), GP_OK);
    double t_cached = st_now() - t0;

    printf("    first run, %d tasks x 3 events, commits of 500: %.3f s (%.1f us/task)\n", N, t_run,
           1e6 * t_run / N);
    printf("    cache_load of %d tasks: %.4f s; %d cache_find: %.4f s\n", N, t_load, N, t_find);
    printf("    %d gp_store_task_lookup: %.3f s (%.1f us each)\n", N, t_lookup, 1e6 * t_lookup / N);
    printf("    %d task_cached appends in one transaction: %.3f s (%.1f us each; target < 0.2 s)\n",
           N, t_cached, 1e6 * t_cached / N);
    GP_ASSERT_MSG(t_cached < 2.0, "task_cached appends took %.3f s", t_cached);
    GP_ASSERT_MSG(t_load + t_find < 2.0, "cache lookups took %.3f s", t_load + t_find);
    gp_store_close(s);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM run_tasks WHERE run_id='r2' AND "
                                     "outcome='cached'"),
                     N);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM tasks"), N);
    free(planned);
    st_rmrf(dir);
    free(dir);
}

GP_TEST_MAIN(ten_thousand_cached_tasks)
