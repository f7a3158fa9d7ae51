/*
 * test_allocs.c: the fault-injection test stage `test.allocs`. It makes `count` allocations
 * through the host API (alloc and calloc in turn), in create() and in run(), handles every NULL
 * the way stage.h requires (release what it made, report GP_ENOMEM through api->error), and
 * writes a JSON output. With GRANPIPE_FAIL_ALLOC_AT=N the N-th of them fails.
 */
#include <granpipe/stage.h>

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

struct allocs_cfg {
    int64_t count;
};

struct allocs_state {
    const struct gp_host_api *api;
    struct gp_task *task;
    int64_t count;
    void *early; /* made in create() */
};

static const struct gp_param_spec allocs_params[] = {
    {.name = "count",
     .type = GP_PARAM_INT,
     .default_value = "20",
     .min = 1,
     .max = 10000,
     .unit = "1",
     .offset = offsetof(struct allocs_cfg, count),
     .description = "allocations run() makes through the host api"},
    {0},
};

static const struct gp_port_spec allocs_ports[] = {
    {"out", GP_PORT_OUT, 0, "table", "json", "{\"count\": n, \"sum\": s}"},
    {0},
};

static int allocs_create(const struct gp_host_api *api, struct gp_task *task, const void *cfg,
                         void **state)
{
    struct allocs_state *s = api->calloc(task, 1, sizeof *s);
    if (!s) return api->error(task, GP_ENOMEM, "test.allocs: cannot allocate the state");
    s->api = api;
    s->task = task;
    s->count = ((const struct allocs_cfg *)cfg)->count;
    s->early = api->alloc(task, 64);
    if (!s->early) {
        api->free(task, s);
        return api->error(task, GP_ENOMEM, "test.allocs: cannot allocate in create()");
    }
    *state = s;
    return GP_OK;
}

static int allocs_run(void *state)
{
    struct allocs_state *s = state;
    void *bufs[10000];
    int64_t made = 0;
    long sum = 0;
    for (; made < s->count; made++) {
        size_t size = 16 + (size_t)made * 8;
        unsigned char *p =
            made % 2 ? s->api->calloc(s->task, size, 1) : s->api->alloc(s->task, size);
        if (!p) break;
        memset(p, (int)(made & 0x7f), size);
        sum += p[size - 1];
        bufs[made] = p;
    }
    int rc = GP_OK;
    if (made < s->count)
        rc = s->api->error(s->task, GP_ENOMEM, "test.allocs: allocation %lld of %lld failed",
                           (long long)made + 1, (long long)s->count);
    for (int64_t i = 0; i < made; i++) s->api->free(s->task, bufs[i]);
    if (rc != GP_OK) return rc;
    const char *path = s->api->output_path(s->task, "out");
    FILE *f = path ? fopen(path, "w") : NULL;
    if (!f) return s->api->error(s->task, GP_EIO, "test.allocs: cannot write the output");
    fprintf(f, "{\"count\": %lld, \"sum\": %ld}\n", (long long)s->count, sum);
    if (fclose(f) != 0)
        return s->api->error(s->task, GP_EIO, "test.allocs: cannot write the output");
    s->api->metric(s->task, "allocs", (double)s->count, "1");
    return GP_OK;
}

static void allocs_destroy(void *state)
{
    struct allocs_state *s = state;
    s->api->free(s->task, s->early);
    s->api->free(s->task, s);
}

static const struct gp_stage_desc allocs = {
    GP_STAGE_DESC_HEADER,
    .name = "test.allocs",
    .version = "1.0.0",
    .cache_version = 1,
    .build_id = GP_BUILD_ID,
    .flags = GP_STAGE_DETERMINISTIC,
    .summary = "test stage that allocates through the host api and handles every failure",
    .params = allocs_params,
    .cfg_size = sizeof(struct allocs_cfg),
    .ports = allocs_ports,
    .create = allocs_create,
    .run = allocs_run,
    .destroy = allocs_destroy,
};

GP_EXPORT const struct gp_stage_desc *gp_stage_descriptor(uint32_t index)
{
    return index == 0 ? &allocs : NULL;
}
