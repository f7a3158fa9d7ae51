/*
 * test_limits_perf.c (label perf): the time bounds of the front end's limits. Each file is small
 * or plain, and each took from seconds to all of memory before: a 10-level alias bomb (10^10
 * nodes) under a 1 GB address-space limit, 100k levels of nesting, a 100k-value sweep list,
 * 100k parameters in one `with:`, a 50k-point zip sweep and a stage declaring 100k parameters
 * (the last four had quadratic duplicate checks). Bounds are generous (a few times the measured
 * time on a loaded machine).
 */
#include "gp_pipeline.h"
#include "gp_plugins.h"
#include "gp_test.h"

#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static struct gp_plugins *reg;

/* CPU seconds of this process: the bounds are about the work done, which other load on the
 * machine does not change. */
static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Plan text; returns the seconds it took, *errors and *plan_ok what came out. */
static double timed_load(const char *text, size_t *errors, int *plan_ok, const char *want)
{
    struct gp_diags *d = gp_diags_create(0);
    double t0 = now();
    struct gp_plan *p =
        gp_plan_load_text("/tmp/gp-fe-limits/p.yaml", text, strlen(text), reg, NULL, d);
    double dt = now() - t0;
    *errors = gp_diags_error_count(d);
    *plan_ok = p != NULL;
    int found = !want;
    for (size_t i = 0; want && i < gp_diags_count(d); i++)
        if (strstr(gp_diags_get(d, i)->msg, want)) found = 1;
    if (!found) {
        fprintf(stderr, "no diagnostic containing '%s':\n", want);
        gp_diags_print(d, stderr, 0);
        *errors = (size_t)-1;
    }
    fprintf(stderr, "  %.3f s\n", dt);
    gp_plan_destroy(p);
    gp_diags_destroy(d);
    return dt;
}

GP_TEST(open_registry)
{
    reg = gp_plugins_open(NULL);
    GP_ASSERT(gp_plugins_find(reg, "test.toy"));
}

/* The results-trust check's bomb: refused within 2 s in a child limited to 1 GB. */
GP_TEST(alias_bomb_fast)
{
    char text[4096];
    const size_t text_cap = sizeof text;
    size_t o = 0;
    gp_test_appendf(text, text_cap, &o, "name: bomb\nx0: &a0 [1,1,1,1,1,1,1,1,1,1]\n");
    for (int i = 1; i < 10; i++) {
        gp_test_appendf(text, text_cap, &o, "x%d: &a%d [", i, i);
        for (int k = 0; k < 10; k++)
            gp_test_appendf(text, text_cap, &o, "%s*a%d", k ? "," : "", i - 1);
        gp_test_appendf(text, text_cap, &o, "]\n");
    }
    gp_test_appendf(text, text_cap, &o, "stages: { m: { use: test.toy } }\n");
    fflush(stderr);
    pid_t pid = fork();
    GP_ASSERT(pid >= 0);
    if (pid == 0) {
        struct rlimit rl = {1L << 30, RLIM_INFINITY};
        setrlimit(RLIMIT_AS, &rl);
        alarm(20);
        size_t errors;
        int ok;
        double dt = timed_load(text, &errors, &ok, "alias expansion exceeds");
        _exit(!ok && errors == 1 && dt < 2.0 ? 0 : 1);
    }
    int st = 0;
    waitpid(pid, &st, 0);
    GP_ASSERT_MSG(WIFEXITED(st) && WEXITSTATUS(st) == 0, "child status %d", st);
}

GP_TEST(deep_nesting_fast)
{
    size_t n = 100000;
    size_t text_cap = 2 * n + 64;
    char *text = malloc(text_cap);
    size_t o = 0;
    gp_test_appendf(text, text_cap, &o, "name: d\nstages:\n  a: ");
    memset(text + o, '[', n);
    memset(text + o + n, ']', n);
    strcpy(text + o + 2 * n, "\n");
    size_t errors;
    int ok;
    double dt = timed_load(text, &errors, &ok, "YAML nesting is deeper than 64 levels");
    free(text);
    GP_ASSERT(!ok);
    GP_ASSERT_EQ_INT(errors, 1);
    GP_ASSERT_MSG(dt < 2.0, "100k levels took %.2f s", dt);
}

/* 100k distinct values, and the same list with its first value again at the end. */
GP_TEST(long_sweep_list_fast)
{
    size_t n = 100000;
    size_t text_cap = n * 8 + 256;
    char *text = malloc(text_cap);
    size_t o = 0;
    gp_test_appendf(text, text_cap, &o, "name: s\nsweep:\n  x: [");
    for (size_t i = 0; i < n; i++) gp_test_appendf(text, text_cap, &o, "%s%zu", i ? "," : "", i);
    size_t end = o;
    gp_test_appendf(text, text_cap, &o, "]\nstages:\n  a: { use: test.toy }\n");
    size_t errors;
    int ok;
    double dt = timed_load(text, &errors, &ok, "sweep variable 'x' is not used");
    GP_ASSERT(ok);
    GP_ASSERT_MSG(dt < 3.0, "a 100k-value list took %.2f s", dt);
    o = end;
    gp_test_appendf(text, text_cap, &o, ",0.0]\nstages:\n  a: { use: test.toy }\n");
    dt = timed_load(text, &errors, &ok, "sweep variable 'x' has the value '0.0' twice");
    free(text);
    GP_ASSERT(!ok);
    GP_ASSERT_MSG(dt < 3.0, "a 100k-value list took %.2f s", dt);
}

GP_TEST(many_parameters_fast)
{
    size_t n = 100000;
    size_t text_cap = n * 16 + 256;
    char *text = malloc(text_cap);
    size_t o = 0;
    gp_test_appendf(text, text_cap, &o, "name: p\nstages:\n  a: { use: test.toy, with: { n: 2");
    for (size_t i = 0; i < n; i++) gp_test_appendf(text, text_cap, &o, ", p%zu: 1", i);
    gp_test_appendf(text, text_cap, &o, ", n: 3 } }\n");
    size_t errors;
    int ok;
    double dt = timed_load(text, &errors, &ok, "duplicate key 'n' (first defined at line 3)");
    free(text);
    GP_ASSERT(!ok);
    GP_ASSERT_MSG(dt < 2.0, "100k parameters took %.2f s", dt);
}

GP_TEST(long_zip_fast)
{
    size_t n = 50000;
    size_t text_cap = n * 8 + 256;
    char *text = malloc(text_cap);
    size_t o = 0;
    gp_test_appendf(text, text_cap, &o, "name: z\nsweep:\n  mode: zip\n  k: 2\n  x: [");
    for (size_t i = 0; i < n; i++) gp_test_appendf(text, text_cap, &o, "%s%zu", i ? "," : "", i);
    gp_test_appendf(text, text_cap, &o,
                    "]\nstages:\n  a: { use: test.toy, with: { label: \"${x}-${k}\" } }\n");
    struct gp_diags *d = gp_diags_create(0);
    double t0 = now();
    struct gp_plan *p =
        gp_plan_load_text("/tmp/gp-fe-limits/z.yaml", text, strlen(text), reg, NULL, d);
    double dt = now() - t0;
    free(text);
    fprintf(stderr, "  %.3f s\n", dt);
    if (!p) gp_diags_print(d, stderr, 0);
    GP_ASSERT(p);
    GP_ASSERT_EQ_INT(gp_plan_task_count(p), n);
    gp_plan_destroy(p);
    gp_diags_destroy(d);
    GP_ASSERT_MSG(dt < 10.0, "a 50k-point zip took %.2f s", dt);
}

/* A stage declaring 100k parameters: the declared-twice check sorted, not pairwise. */
GP_TEST(many_declared_parameters_fast)
{
    size_t n = 100000;
    struct gp_stage_desc d = *gp_plugins_find(reg, "test.toy");
    struct gp_param_spec *ps = calloc(n + 2, sizeof *ps);
    char(*names)[16] = calloc(n + 1, sizeof *names);
    GP_ASSERT(ps && names);
    for (size_t i = 0; i < n; i++) {
        snprintf(names[i], sizeof names[i], "p%zu", i);
        ps[i] = (struct gp_param_spec){names[i], GP_PARAM_DOUBLE, 0, NULL, 0, 1, "", NULL, 0, ""};
    }
    d.params = ps;
    d.presets = NULL;
    char err[2048];
    double t0 = now();
    int st = gp_plugins_check_desc(&d, NULL, err, sizeof err);
    double dt = now() - t0;
    fprintf(stderr, "  %.3f s\n", dt);
    GP_ASSERT_MSG(st == GP_OK, "%s", err);
    GP_ASSERT_MSG(dt < 2.0, "checking 100k parameters took %.2f s", dt);
    ps[n] = ps[5]; /* p5 again, last */
    t0 = now();
    st = gp_plugins_check_desc(&d, NULL, err, sizeof err);
    dt = now() - t0;
    fprintf(stderr, "  %.3f s\n", dt);
    free(ps);
    free(names);
    GP_ASSERT(st != GP_OK);
    GP_ASSERT_CONTAINS(err, "parameter 'p5' is declared twice");
    GP_ASSERT_MSG(dt < 2.0, "checking 100k parameters took %.2f s", dt);
}

GP_TEST(close_registry)
{
    gp_plugins_close(reg);
}

GP_TEST_MAIN(open_registry, alias_bomb_fast, deep_nesting_fast, long_sweep_list_fast,
             many_parameters_fast, long_zip_fast, many_declared_parameters_fast, close_registry)
