/* test_store_query.c: read-only queries: every kind of write is refused with a clear message,
 * SELECT over every view works, and the table / CSV / JSON output is right. */
#include "gp_test.h"
#include "store_test_util.h"

#include <jansson.h>
#include <sys/stat.h>

#define KA "aaaa000000000000000000000000000000000000000000000000000000000001"

static char *g_dir;

static void setup(void)
{
    if (g_dir) return;
    g_dir = st_tmpdir("query");
    struct gp_store *s = NULL;
    struct gp_store_err err;
    if (gp_store_open(g_dir, GP_STORE_WRITE, &s, &err) != GP_OK) exit(2);
    char hex[65];
    st_put_text(s, "a.json", "[1]", hex);
    st_append(s, "r1", "run_started", NULL, "{\"pipeline\": \"quick\", \"n_tasks\": 1}");
    char *p = st_planned("mixture", "mix[R_rho=2,c=0.1]", 2.0, NULL);
    st_append(s, "r1", "task_planned", KA, p);
    free(p);
    char ok[512];
    snprintf(ok, sizeof ok,
             "{\"artifacts\": [{\"port\": \"species\", \"sha256\": \"%s\", \"size\": 3, "
             "\"format\": \"json\"}], \"metrics\": [{\"name\": \"c_eq\", \"value\": 0.1, "
             "\"unit\": \"1\"}], \"wall_s\": 1.5}",
             hex);
    st_append(s, "r1", "task_started", KA, "{\"attempt\": 1}");
    st_append(s, "r1", "task_succeeded", KA, ok);
    gp_store_close(s);
}

static char *run_query(const char *sql, enum gp_store_format f, enum gp_status *st,
                       struct gp_store_err *err)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *out = open_memstream(&buf, &len);
    *st = gp_store_query(g_dir, sql, f, out, err);
    fclose(out);
    return buf;
}

GP_TEST(writes_are_refused)
{
    setup();
    static const struct {
        const char *sql, *word;
    } cases[] = {
        {"INSERT INTO events(time, kind, payload) VALUES(1, 'x', '{}')", "INSERT"},
        {"UPDATE p_tasks SET status='failed'", "UPDATE"},
        {"DELETE FROM p_tasks", "DELETE"},
        {"DROP TABLE p_tasks", "DROP TABLE"},
        {"CREATE TABLE t(x)", "CREATE TABLE"},
        {"CREATE TEMP TABLE t(x)", "CREATE TEMP"},
        {"ATTACH DATABASE 'x.db' AS x", "ATTACH"},
        {"PRAGMA writable_schema=ON", "PRAGMA writable_schema"},
        {"PRAGMA journal_mode=DELETE", "PRAGMA journal_mode"},
        {"SELECT load_extension('x')", "load_extension"},
        {"VACUUM", "VACUUM"},
        {"BEGIN", "BEGIN"},
        {"SELECT 1; DELETE FROM p_runs", "DELETE"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct gp_store_err err = {{0}};
        enum gp_status st;
        free(run_query(cases[i].sql, GP_STORE_FORMAT_TABLE, &st, &err));
        GP_ASSERT_MSG(st == GP_ESTORE, "%s: status %d", cases[i].sql, st);
        GP_ASSERT_CONTAINS(err.msg, "query: the store is read-only: ");
        GP_ASSERT_CONTAINS(err.msg, cases[i].word);
        GP_ASSERT_CONTAINS(err.msg, "use SELECT over the views tasks, params, metrics, lineage");
    }
    /* ATTACH created nothing, neither in the cwd nor in the store */
    struct stat sb;
    GP_ASSERT(stat("x.db", &sb) != 0);
    char p[600];
    snprintf(p, sizeof p, "%s/x.db", g_dir);
    GP_ASSERT(stat(p, &sb) != 0);
    GP_ASSERT_EQ_INT(st_sql_int(g_dir, "SELECT count(*) FROM p_tasks"), 1);
    GP_ASSERT_EQ_INT(st_sql_int(g_dir, "SELECT count(*) FROM events"), 4);
}

GP_TEST(reads_are_allowed)
{
    setup();
    const char *views[] = {"tasks",     "params", "metrics", "lineage",  "runs",
                           "artifacts", "events", "sweep",   "run_tasks"};
    for (size_t i = 0; i < sizeof views / sizeof views[0]; i++) {
        char sql[100];
        snprintf(sql, sizeof sql, "SELECT * FROM %s", views[i]);
        struct gp_store_err err = {{0}};
        enum gp_status st;
        free(run_query(sql, GP_STORE_FORMAT_TABLE, &st, &err));
        GP_ASSERT_MSG(st == GP_OK, "%s: %s", sql, err.msg);
    }
    struct gp_store_err err = {{0}};
    enum gp_status st;
    free(run_query("PRAGMA table_info(tasks); PRAGMA user_version; -- done", GP_STORE_FORMAT_CSV,
                   &st, &err));
    GP_ASSERT_MSG(st == GP_OK, "%s", err.msg);
    free(run_query("WITH RECURSIVE n(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM n WHERE i < 3) "
                   "SELECT datetime(time, 'unixepoch'), json_extract(payload, '$.pipeline') "
                   "FROM events, n",
                   GP_STORE_FORMAT_CSV, &st, &err));
    GP_ASSERT_MSG(st == GP_OK, "%s", err.msg);
    free(run_query("SELEC 1", GP_STORE_FORMAT_CSV, &st, &err));
    GP_ASSERT_EQ_INT(st, GP_ESTORE);
    GP_ASSERT_CONTAINS(err.msg, "query: ");
    GP_ASSERT_CONTAINS(err.msg, "syntax error");
}

GP_TEST(csv_output)
{
    setup();
    struct gp_store_err err = {{0}};
    enum gp_status st;
    char *out = run_query("SELECT label, name, value, 1 AS one, NULL AS nul, 'a\"b' AS q "
                          "FROM params WHERE name = 'R_rho'",
                          GP_STORE_FORMAT_CSV, &st, &err);
    GP_ASSERT_MSG(st == GP_OK, "%s", err.msg);
    GP_ASSERT_STREQ(out, "label,name,value,one,nul,q\n"
                         "\"mix[R_rho=2,c=0.1]\",R_rho,2.0,1,,\"a\"\"b\"\n");
    free(out);
}

GP_TEST(json_output)
{
    setup();
    struct gp_store_err err = {{0}};
    enum gp_status st;
    char *out = run_query("SELECT key, label, status, wall_s, attempts, error FROM tasks",
                          GP_STORE_FORMAT_JSON, &st, &err);
    GP_ASSERT_MSG(st == GP_OK, "%s", err.msg);
    json_error_t je;
    json_t *j = json_loads(out, 0, &je);
    GP_ASSERT_MSG(j != NULL, "not JSON: %s\n%s", je.text, out);
    GP_ASSERT(json_is_array(j) && json_array_size(j) == 1);
    json_t *row = json_array_get(j, 0);
    GP_ASSERT_STREQ(json_string_value(json_object_get(row, "key")), KA);
    GP_ASSERT_STREQ(json_string_value(json_object_get(row, "label")), "mix[R_rho=2,c=0.1]");
    GP_ASSERT_STREQ(json_string_value(json_object_get(row, "status")), "succeeded");
    GP_ASSERT(json_is_real(json_object_get(row, "wall_s")));
    GP_ASSERT_ABS(json_real_value(json_object_get(row, "wall_s")), 1.5, 0);
    GP_ASSERT(json_is_integer(json_object_get(row, "attempts")));
    GP_ASSERT(json_is_null(json_object_get(row, "error")));
    json_decref(j);
    free(out);
    out = run_query("SELECT * FROM tasks WHERE 0", GP_STORE_FORMAT_JSON, &st, &err);
    GP_ASSERT_STREQ(out, "[]\n");
    free(out);
}

GP_TEST(table_output)
{
    setup();
    struct gp_store_err err = {{0}};
    enum gp_status st;
    char *out =
        run_query("SELECT name, value, unit FROM metrics", GP_STORE_FORMAT_TABLE, &st, &err);
    GP_ASSERT_MSG(st == GP_OK, "%s", err.msg);
    GP_ASSERT_STREQ(out, "name  value  unit\n"
                         "----  -----  ----\n"
                         "c_eq    0.1  1\n"
                         "(1 row)\n");
    free(out);
}

static int count_row(void *ctx, const struct gp_store_row *row)
{
    (*(int *)ctx)++;
    return 0;
}

GP_TEST(row_api_and_missing_store)
{
    setup();
    struct gp_store *s = NULL;
    struct gp_store_err err = {{0}};
    GP_ASSERT_EQ_INT(gp_store_open(g_dir, GP_STORE_READ_ONLY, &s, &err), GP_OK);
    int n = 0;
    GP_ASSERT_EQ_INT(gp_store_query_rows(s, "SELECT * FROM params", NULL, count_row, &n, &err),
                     GP_OK);
    GP_ASSERT_EQ_INT(n, 6);
    gp_store_close(s);
    enum gp_status st;
    char *saved = g_dir;
    g_dir = "/nonexistent/granpipe-store";
    free(run_query("SELECT 1", GP_STORE_FORMAT_TABLE, &st, &err));
    g_dir = saved;
    GP_ASSERT_EQ_INT(st, GP_ENOTFOUND);
    GP_ASSERT_CONTAINS(err.msg, "query: no store at /nonexistent/granpipe-store");
    enum gp_store_format f;
    GP_ASSERT_EQ_INT(gp_store_format_parse("csv", &f), GP_OK);
    GP_ASSERT_EQ_INT(f, GP_STORE_FORMAT_CSV);
    GP_ASSERT_EQ_INT(gp_store_format_parse("xml", &f), GP_EINVAL);
    st_rmrf(g_dir);
}

GP_TEST_MAIN(writes_are_refused, reads_are_allowed, csv_output, json_output, table_output,
             row_api_and_missing_store)
