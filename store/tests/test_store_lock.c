/* test_store_lock.c: one writer per store (a second gets a clear message naming the holder, or
 * waits), readers alongside the writer, and crash safety: a writer killed with SIGKILL between
 * an object rename and the commit leaves a consistent store. */
#include "gp_test.h"
#include "store_test_util.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#define KA "aaaa000000000000000000000000000000000000000000000000000000000001"

GP_TEST(second_writer_gets_clear_message_or_waits)
{
    char *dir = st_tmpdir("lock");
    int ready[2], go[2];
    GP_ASSERT(pipe(ready) == 0 && pipe(go) == 0);
    pid_t pid = fork();
    if (pid == 0) {
        struct gp_store *s = NULL;
        struct gp_store_err err;
        if (gp_store_open(dir, GP_STORE_WRITE, &s, &err) != GP_OK) _exit(3);
        st_append(s, "r", "run_started", NULL, "{\"pipeline\": \"x\"}");
        char c = 'r';
        if (write(ready[1], &c, 1) != 1) _exit(4);
        if (read(go[0], &c, 1) != 1) _exit(5);
        usleep(300 * 1000);
        gp_store_close(s);
        _exit(0);
    }
    char c;
    GP_ASSERT(read(ready[0], &c, 1) == 1);
    struct gp_store *s = NULL;
    struct gp_store_err err = {{0}};
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_WRITE, &s, &err), GP_ESTORE);
    GP_ASSERT(s == NULL);
    char want[64];
    snprintf(want, sizeof want, "pid %ld on host ", (long)pid);
    GP_ASSERT_CONTAINS(err.msg, "is in use by another granpipe");
    GP_ASSERT_CONTAINS(err.msg, want);
    GP_ASSERT_CONTAINS(err.msg, "started 20");
    GP_ASSERT_CONTAINS(err.msg, "--wait");
    GP_ASSERT_CONTAINS(err.msg, "another --store");
    printf("    message: %s\n", err.msg);
    /* readers work while the writer holds the store */
    GP_ASSERT_EQ_INT(gp_store_open(dir, GP_STORE_READ_ONLY, &s, &err), GP_OK);
    struct gp_store_task_rec rec;
    GP_ASSERT_EQ_INT(gp_store_task_lookup(s, KA, &rec, &err), GP_OK);
    gp_store_close(s);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM runs"), 1);
    /* --wait: blocks until the holder is done */
    GP_ASSERT(write(go[1], "g", 1) == 1);
    double t0 = st_now();
    GP_ASSERT_MSG(gp_store_open(dir, GP_STORE_WRITE | GP_STORE_WAIT, &s, &err) == GP_OK, "%s",
                  err.msg);
    double waited = st_now() - t0;
    GP_ASSERT_MSG(waited > 0.1, "did not wait (%.3f s)", waited);
    int status = 0;
    waitpid(pid, &status, 0);
    GP_ASSERT(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    gp_store_close(s);
    st_rmrf(dir);
    free(dir);
}

/* Child: plan in one commit, then put an object and append its success in a transaction that
 * never commits: SIGKILL between the rename and the commit. */
static void crashing_writer(const char *dir)
{
    struct gp_store *s = NULL;
    struct gp_store_err err;
    if (gp_store_open(dir, GP_STORE_WRITE, &s, &err) != GP_OK) _exit(3);
    char *p = st_planned("mixture", "mix", 1.0, NULL);
    st_append(s, "r1", "run_started", NULL, "{\"pipeline\": \"x\"}");
    st_append(s, "r1", "task_planned", KA, p);
    if (gp_store_begin(s, &err) != GP_OK) _exit(4);
    st_append(s, "r1", "task_started", KA, "{\"attempt\": 1, \"pid\": 1, \"host\": \"h\"}");
    char hex[65];
    if (st_put_text(s, "out.json", "{\"result\": 42}", hex) != 0) _exit(5);
    char ok[512];
    snprintf(ok, sizeof ok,
             "{\"artifacts\": [{\"port\": \"out\", \"sha256\": \"%s\", \"size\": 14, "
             "\"format\": \"json\"}], \"metrics\": [], \"wall_s\": 0.1}",
             hex);
    st_append(s, "r1", "task_succeeded", KA, ok);
    /* a partial output of another task, left in tmp/ */
    char tmp[700];
    gp_store_tmp_path(s, "partial.h5", tmp, sizeof tmp);
    st_write(tmp, "\x89HDF", 4);
    raise(SIGKILL);
    _exit(6);
}

static void count_problem(void *ctx, const struct gp_store_problem *p)
{
    int *n = ctx;
    n[p->kind == GP_STORE_PROBLEM_ORPHAN ? 1 : 0]++;
    printf("    verify: %s\n", p->message);
}

GP_TEST(sigkill_between_rename_and_commit)
{
    char *dir = st_tmpdir("crash");
    pid_t pid = fork();
    if (pid == 0) crashing_writer(dir);
    int status = 0;
    waitpid(pid, &status, 0);
    GP_ASSERT(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);

    struct gp_store *s = NULL;
    struct gp_store_err err = {{0}};
    GP_ASSERT_MSG(gp_store_open(dir, GP_STORE_WRITE, &s, &err) == GP_OK, "%s", err.msg);
    /* the committed part is there, the uncommitted part is not: no half records */
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM events"), 2);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM tasks WHERE status='planned'"), 1);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM artifacts"), 0);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM p_run_tasks WHERE outcome='running'"),
                     0);
    GP_ASSERT_EQ_INT(st_sql_int(dir, "SELECT count(*) FROM pragma_integrity_check "
                                     "WHERE integrity_check <> 'ok'"),
                     0);
    char tmp[700];
    gp_store_tmp_path(s, "partial.h5", tmp, sizeof tmp);
    GP_ASSERT_MSG(access(tmp, F_OK) != 0, "tmp/ not cleaned after the crash");
    int n[2] = {0, 0};
    size_t problems = 99;
    GP_ASSERT_EQ_INT(gp_store_verify(s, 0, count_problem, n, &problems, &err), GP_OK);
    GP_ASSERT_EQ_INT(problems, 0);
    GP_ASSERT_EQ_INT(n[1], 1); /* the orphan object: harmless */
    /* the rerun puts the same object again (reused) and commits */
    char hex[65];
    GP_ASSERT_EQ_INT(st_put_text(s, "out.json", "{\"result\": 42}", hex), 0);
    /* gc of a store with no kept task removes the orphan */
    struct gp_store_gc_report rep;
    struct gp_store_gc_opts keep_none = {0};
    GP_ASSERT_EQ_INT(gp_store_gc(s, &keep_none, NULL, NULL, &rep, &err), GP_OK);
    GP_ASSERT_EQ_INT(rep.n_objects, 1);
    n[0] = n[1] = 0;
    GP_ASSERT_EQ_INT(gp_store_verify(s, 0, count_problem, n, &problems, &err), GP_OK);
    GP_ASSERT_EQ_INT(problems + (size_t)n[1], 0);
    gp_store_close(s);
    st_rmrf(dir);
    free(dir);
}

GP_TEST_MAIN(second_writer_gets_clear_message_or_waits, sigkill_between_rename_and_commit)
