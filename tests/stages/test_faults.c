/*
 * test_faults.c: test-only stages that misbehave on purpose, for the executor's fault tests.
 *   test.create_fails  create() fails with an error message.
 *   test.segfault      run() dereferences NULL (SIGSEGV).
 *   test.endless       run() loops forever and never polls should_stop (for timeouts/kill).
 *   test.garbage       run() writes non-JSON text into its json output port.
 *   test.sleep         run() sleeps `seconds`, reporting progress, polling should_stop.
 *   test.resume        like test.sleep, but `seconds` in all over its attempts: a stopped task
 *                      resumes where it was (kept in its scratch directory, as the DEM's
 *                      checkpoints do) and reports metric wall_s, its time over all attempts.
 *   test.fail_nth      run() fails on the n-th call counted across processes in a counter
 *                      directory (param `dir`, else GRANPIPE_TEST_COUNTER_DIR).
 *   test.plant_link    run() plants symbolic links to `target` in its scratch directory (one at
 *                      the top, one in a subdirectory); with `link_output` its output `out` is
 *                      a link to `target` too (the store's refusal of links, tests/exec).
 * Each writes its output `out` (type table, json) when it succeeds.
 */
#include "test_stage_util.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* An INT parameter with no effect but to make tasks distinct (any value, default 0). */
#define DISTINCT_PARAM(pname, cfg, field)                                                          \
    {                                                                                              \
        .name = pname, .type = GP_PARAM_INT, .default_value = "0", .min = -HUGE_VAL,               \
        .max = HUGE_VAL, .unit = "", .offset = offsetof(struct cfg, field),                        \
        .description = "any number, to make distinct tasks"                                        \
    }

struct tag_cfg {
    int64_t tag;
};

static const struct gp_param_spec tag_params[] = {
    DISTINCT_PARAM("tag", tag_cfg, tag),
    {0},
};

static const struct gp_port_spec out_ports[] = {
    {"in", GP_PORT_IN, GP_PORT_OPTIONAL, "table", "json", "optional input"},
    {"out", GP_PORT_OUT, 0, "table", "json", "a small JSON object"},
    {0},
};

static int write_out(struct ts_state *s, const char *what)
{
    FILE *f = ts_open_out(s, "out");
    if (!f) return GP_EIO;
    fprintf(f, "{\"stage\": \"%s\"}\n", what);
    if (fclose(f)) return s->api->error(s->task, GP_EIO, "cannot write the output");
    return GP_OK;
}

#define FAULT_DESC(var, nm, sum, params_, cfgsz, create_, run_)                                    \
    static const struct gp_stage_desc var = {                                                      \
        GP_STAGE_DESC_HEADER,    .name = nm,        .version = "1.0.0", .cache_version = 1,        \
        .build_id = GP_BUILD_ID, .summary = sum,    .params = params_,  .cfg_size = cfgsz,         \
        .ports = out_ports,      .create = create_, .run = run_,        .destroy = ts_destroy,     \
    }

/* ---------------------------------------------------------------- test.create_fails */
static int cf_create(const struct gp_host_api *api, struct gp_task *task, const void *cfg,
                     void **state)
{
    *state = NULL;
    return api->error(task, GP_EINVAL, "test.create_fails: refusing to create on purpose");
}
static int cf_run(void *state)
{
    return GP_EINTERNAL; /* never called */
}
FAULT_DESC(create_fails, "test.create_fails", "test stage whose create() fails", tag_params,
           sizeof(struct tag_cfg), cf_create, cf_run);

/* ---------------------------------------------------------------- test.segfault */
static int segv_run(void *state)
{
    volatile int *volatile p = NULL;
    *p = 1;
    return GP_OK;
}
FAULT_DESC(segfault, "test.segfault", "test stage that crashes with SIGSEGV in run()", tag_params,
           sizeof(struct tag_cfg), ts_create, segv_run);

/* ---------------------------------------------------------------- test.endless */
static int endless_run(void *state)
{
    volatile unsigned long spin = 0;
    for (;;) spin++;
    return GP_OK;
}
FAULT_DESC(endless, "test.endless", "test stage that loops forever without polling", tag_params,
           sizeof(struct tag_cfg), ts_create, endless_run);

/* ---------------------------------------------------------------- test.garbage */
static int garbage_run(void *state)
{
    struct ts_state *s = state;
    FILE *f = ts_open_out(s, "out");
    if (!f) return GP_EIO;
    fputs("this is not JSON {\n", f);
    if (fclose(f)) return s->api->error(s->task, GP_EIO, "cannot write the output");
    return GP_OK;
}
FAULT_DESC(garbage, "test.garbage", "test stage that writes non-JSON into a json port", tag_params,
           sizeof(struct tag_cfg), ts_create, garbage_run);

/* ---------------------------------------------------------------- test.sleep */
struct sleep_cfg {
    double seconds;
    int64_t tag;
};
static const struct gp_param_spec sleep_params[] = {
    {.name = "seconds",
     .type = GP_PARAM_DOUBLE,
     .default_value = "1.0",
     .max = 86400,
     .unit = "s",
     .offset = offsetof(struct sleep_cfg, seconds),
     .description = "how long to sleep"},
    DISTINCT_PARAM("tag", sleep_cfg, tag),
    {0},
};
static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}
static int sleep_run(void *state)
{
    struct ts_state *s = state;
    const struct sleep_cfg *c = s->cfg;
    double t0 = now_s();
    for (;;) {
        double t = now_s() - t0;
        if (t >= c->seconds) break;
        if (s->api->should_stop(s->task))
            return s->api->error(s->task, GP_ECANCELED, "test.sleep: stopped after %.2f s", t);
        char note[64];
        snprintf(note, sizeof note, "%.2f s of %.2f s", t, c->seconds);
        s->api->progress(s->task, c->seconds > 0 ? t / c->seconds : 1.0, note);
        struct timespec ts = {0, 10 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    s->api->progress(s->task, 1.0, NULL);
    s->api->metric(s->task, "slept", now_s() - t0, "s");
    return write_out(s, "test.sleep");
}
FAULT_DESC(sleeper, "test.sleep", "test stage that sleeps, reporting progress", sleep_params,
           sizeof(struct sleep_cfg), ts_create, sleep_run);

/* ---------------------------------------------------------------- test.resume */
static int resume_run(void *state)
{
    struct ts_state *s = state;
    const struct sleep_cfg *c = s->cfg;
    char path[4096];
    snprintf(path, sizeof path, "%s/slept", s->api->scratch_dir(s->task));
    double before = 0; /* slept by earlier attempts, as of their last save */
    FILE *f = fopen(path, "r");
    if (f) {
        if (fscanf(f, "%lf", &before) != 1) before = 0;
        fclose(f);
    }
    double t0 = now_s(), t = before;
    while (t < c->seconds) {
        if (s->api->should_stop(s->task))
            return s->api->error(s->task, GP_ECANCELED, "test.resume: stopped after %.2f s", t);
        s->api->progress(s->task, t / c->seconds, NULL);
        struct timespec ts = {0, 10 * 1000 * 1000};
        nanosleep(&ts, NULL);
        t = before + now_s() - t0;
        if ((f = fopen(path, "w"))) {
            fprintf(f, "%.17g\n", t);
            fclose(f);
        }
    }
    s->api->metric(s->task, "wall_s", t, "s");
    return write_out(s, "test.resume");
}
FAULT_DESC(resumer, "test.resume", "test stage that sleeps over attempts, resuming", sleep_params,
           sizeof(struct sleep_cfg), ts_create, resume_run);

/* ---------------------------------------------------------------- test.fail_nth */
struct nth_cfg {
    int64_t n;
    int64_t i;
    const char *dir;
};
static const struct gp_param_spec nth_params[] = {
    {.name = "n",
     .type = GP_PARAM_INT,
     .default_value = "1",
     .min = 1,
     .max = HUGE_VAL,
     .unit = "",
     .offset = offsetof(struct nth_cfg, n),
     .description = "the call (1-based, counted across processes) that fails"},
    DISTINCT_PARAM("i", nth_cfg, i),
    {.name = "dir",
     .type = GP_PARAM_PATH,
     .flags = GP_PARAM_RESOURCE | GP_PARAM_PATH_ESCAPE,
     .default_value = "",
     .unit = "",
     .offset = offsetof(struct nth_cfg, dir),
     .description = "counter directory (empty: $GRANPIPE_TEST_COUNTER_DIR); not in the key"},
    {0},
};
static int nth_run(void *state)
{
    struct ts_state *s = state;
    const struct nth_cfg *c = s->cfg;
    const char *dir = c->dir && c->dir[0] ? c->dir : getenv("GRANPIPE_TEST_COUNTER_DIR");
    if (!dir || !dir[0])
        return s->api->error(s->task, GP_EINVAL,
                             "test.fail_nth: no counter directory (set param 'dir' or "
                             "GRANPIPE_TEST_COUNTER_DIR)");
    /* count calls without locks: the k-th caller is the one that creates call.k */
    long k;
    for (k = 1; k < 1000000; k++) {
        char path[4096];
        snprintf(path, sizeof path, "%s/call.%ld", dir, k);
        int fd = open(path, O_WRONLY | O_CREAT | O_EXCL, 0644);
        if (fd >= 0) {
            close(fd);
            break;
        }
        if (errno != EEXIST)
            return s->api->error(s->task, GP_EIO, "test.fail_nth: cannot create '%s': %s", path,
                                 strerror(errno));
    }
    s->api->metric(s->task, "call", (double)k, "1");
    if (k == c->n)
        return s->api->error(s->task, GP_EIO, "test.fail_nth: failing on call %ld on purpose", k);
    return write_out(s, "test.fail_nth");
}
FAULT_DESC(fail_nth, "test.fail_nth", "test stage that fails on its n-th call", nth_params,
           sizeof(struct nth_cfg), ts_create, nth_run);

/* ---------------------------------------------------------------- test.plant_link */
struct plant_cfg {
    const char *target;
    int64_t link_output;
};
static const struct gp_param_spec plant_params[] = {
    {.name = "target",
     .type = GP_PARAM_PATH,
     .flags = GP_PARAM_RESOURCE | GP_PARAM_PATH_ESCAPE,
     .default_value = "",
     .unit = "",
     .offset = offsetof(struct plant_cfg, target),
     .description = "where the planted links point; not in the key"},
    {.name = "link_output",
     .type = GP_PARAM_INT,
     .default_value = "0",
     .max = 1,
     .unit = "",
     .offset = offsetof(struct plant_cfg, link_output),
     .description = "1: the output is a link to target instead of a file"},
    {0},
};
static int plant_run(void *state)
{
    struct ts_state *s = state;
    const struct plant_cfg *c = s->cfg;
    const char *scratch = s->api->scratch_dir(s->task);
    char path[4096];
    snprintf(path, sizeof path, "%s/outside", scratch);
    if (symlink(c->target, path) != 0)
        return s->api->error(s->task, GP_EIO, "test.plant_link: cannot link %s", path);
    snprintf(path, sizeof path, "%s/sub", scratch);
    mkdir(path, 0755);
    snprintf(path, sizeof path, "%s/sub/outside", scratch);
    if (symlink(c->target, path) != 0)
        return s->api->error(s->task, GP_EIO, "test.plant_link: cannot link %s", path);
    if (c->link_output) {
        const char *out = s->api->output_path(s->task, "out");
        if (!out || symlink(c->target, out) != 0)
            return s->api->error(s->task, GP_EIO, "test.plant_link: cannot link the output");
        return GP_OK;
    }
    return write_out(s, "test.plant_link");
}
FAULT_DESC(plant_link, "test.plant_link", "test stage that plants links to a target", plant_params,
           sizeof(struct plant_cfg), ts_create, plant_run);

GP_EXPORT const struct gp_stage_desc *gp_stage_descriptor(uint32_t index)
{
    static const struct gp_stage_desc *const all[] = {
        &create_fails, &segfault, &endless, &garbage, &sleeper, &resumer, &fail_nth, &plant_link};
    return index < sizeof all / sizeof all[0] ? all[index] : NULL;
}
