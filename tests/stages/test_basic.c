/*
 * test_basic.c: test-only stages for the front end and the executor tests.
 *   test.toy     every parameter type, presets, a check(), ports of each kind (optional input,
 *                MANY input, output, optional output); writes its params as JSON, records metrics.
 *   test.source  one number out (port `item`, type scalars).
 *   test.sink    fan-in: MANY input `items` (scalars), writes their count and sum (port summary).
 */
#include "test_stage_util.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------------- test.toy */
struct toy_cfg {
    double x;
    double ratio;
    int64_t n;
    int flag;
    const char *label;
    const char *mode;
    const char *file;
    struct gp_double_list values;
    int64_t threads;
};

static const struct gp_param_spec toy_params[] = {
    {.name = "x",
     .type = GP_PARAM_DOUBLE,
     .default_value = "1.0",
     .max = 10,
     .unit = "m",
     .offset = offsetof(struct toy_cfg, x),
     .description = "a length"},
    {.name = "ratio",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.5",
     .max = 1,
     .unit = "1",
     .offset = offsetof(struct toy_cfg, ratio),
     .description = "a fraction in (0, 1]"},
    {.name = "n",
     .type = GP_PARAM_INT,
     .default_value = "3",
     .min = 1,
     .max = 100,
     .unit = "",
     .offset = offsetof(struct toy_cfg, n),
     .description = "a count"},
    {.name = "flag",
     .type = GP_PARAM_BOOL,
     .default_value = "false",
     .unit = "",
     .offset = offsetof(struct toy_cfg, flag),
     .description = "a switch"},
    {.name = "label",
     .type = GP_PARAM_STRING,
     .default_value = "hello",
     .unit = "",
     .offset = offsetof(struct toy_cfg, label),
     .description = "free text"},
    {.name = "mode",
     .type = GP_PARAM_ENUM,
     .default_value = "fast",
     .unit = "",
     .choices = "fast|slow|exact",
     .offset = offsetof(struct toy_cfg, mode),
     .description = "how hard to try"},
    {.name = "file",
     .type = GP_PARAM_PATH,
     .default_value = ".",
     .unit = "",
     .offset = offsetof(struct toy_cfg, file),
     .description = "a path inside the workspace"},
    {.name = "values",
     .type = GP_PARAM_LIST,
     .default_value = "[1, 2]",
     .min = -1000,
     .max = 1000,
     .unit = "1",
     .offset = offsetof(struct toy_cfg, values),
     .description = "some numbers"},
    {.name = "threads",
     .type = GP_PARAM_INT,
     .flags = GP_PARAM_RESOURCE,
     .default_value = "1",
     .min = 1,
     .max = 64,
     .unit = "",
     .offset = offsetof(struct toy_cfg, threads),
     .description = "threads to use (not in the key)"},
    {0},
};

static const char *const toy_quick[] = {"n=1", "x=0.5", NULL};
static const char *const toy_precise[] = {"n=50", "mode=exact", NULL};
static const struct gp_preset toy_presets[] = {
    {"quick", "few iterations", toy_quick},
    {"precise", "many iterations, exact mode", toy_precise},
    {0},
};

static const struct gp_port_spec toy_ports[] = {
    {"table_in", GP_PORT_IN, GP_PORT_OPTIONAL, "table", "json", "an optional table"},
    {"many_in", GP_PORT_IN, GP_PORT_OPTIONAL | GP_PORT_MANY, "scalars", "json",
     "optional fan-in of scalars"},
    {"result", GP_PORT_OUT, 0, "table", "json", "the params as JSON"},
    {"aux", GP_PORT_OUT, GP_PORT_OPTIONAL, "fields", "h5", "never written"},
    {0},
};

static int toy_check(const void *vcfg, char *msg, size_t size)
{
    const struct toy_cfg *c = vcfg;
    if (!strcmp(c->mode, "exact") && c->n < 10) {
        snprintf(msg, size,
                 "parameter 'n' must be at least 10 when mode is 'exact' (got %lld); raise n or "
                 "use mode 'fast'",
                 (long long)c->n);
        return GP_EINVAL;
    }
    return GP_OK;
}

static int toy_run(void *state)
{
    struct ts_state *s = state;
    const struct toy_cfg *c = s->cfg;
    FILE *f = ts_open_out(s, "result");
    if (!f) return GP_EIO;
    double sum = 0;
    for (size_t i = 0; i < c->values.n; i++) sum += c->values.v[i];
    fprintf(f, "{\"x\": %.17g, \"ratio\": %.17g, \"n\": %lld, \"flag\": %s, \"label\": ", c->x,
            c->ratio, (long long)c->n, c->flag ? "true" : "false");
    ts_json_str(f, c->label);
    fputs(", \"mode\": ", f);
    ts_json_str(f, c->mode);
    fputs(", \"file\": ", f);
    ts_json_str(f, c->file);
    fputs(", \"values\": [", f);
    for (size_t i = 0; i < c->values.n; i++) fprintf(f, "%s%.17g", i ? ", " : "", c->values.v[i]);
    fprintf(f, "], \"inputs\": %zu}\n",
            s->api->input_count(s->task, "table_in") + s->api->input_count(s->task, "many_in"));
    if (fclose(f)) return s->api->error(s->task, GP_EIO, "cannot write the result");
    s->api->metric(s->task, "x", c->x, "m");
    s->api->metric(s->task, "n", (double)c->n, "1");
    s->api->metric(s->task, "sum", sum, "1");
    s->api->progress(s->task, 1.0, "done");
    return GP_OK;
}

static const struct gp_stage_desc toy = {
    GP_STAGE_DESC_HEADER,
    .name = "test.toy",
    .version = "1.0.0",
    .cache_version = 1,
    .build_id = GP_BUILD_ID,
    .flags = GP_STAGE_DETERMINISTIC,
    .summary = "test stage with every parameter type; writes its params as JSON",
    .params = toy_params,
    .cfg_size = sizeof(struct toy_cfg),
    .presets = toy_presets,
    .ports = toy_ports,
    .check = toy_check,
    .create = ts_create,
    .run = toy_run,
    .destroy = ts_destroy,
};

/* ---------------------------------------------------------------- test.source */
struct source_cfg {
    double value;
    const char *tag;
};

static const struct gp_param_spec source_params[] = {
    {.name = "value",
     .type = GP_PARAM_DOUBLE,
     .default_value = "1.0",
     .min = -HUGE_VAL,
     .max = HUGE_VAL,
     .unit = "1",
     .offset = offsetof(struct source_cfg, value),
     .description = "the number to emit"},
    {.name = "tag",
     .type = GP_PARAM_STRING,
     .default_value = "",
     .unit = "",
     .offset = offsetof(struct source_cfg, tag),
     .description = "a label copied to the output"},
    {0},
};

static const struct gp_port_spec source_ports[] = {
    {"item", GP_PORT_OUT, 0, "scalars", "json", "{\"value\": v, \"tag\": t}"},
    {0},
};

static int source_run(void *state)
{
    struct ts_state *s = state;
    const struct source_cfg *c = s->cfg;
    FILE *f = ts_open_out(s, "item");
    if (!f) return GP_EIO;
    fprintf(f, "{\"value\": %.17g, \"tag\": ", c->value);
    ts_json_str(f, c->tag);
    fputs("}\n", f);
    if (fclose(f)) return s->api->error(s->task, GP_EIO, "cannot write the item");
    s->api->metric(s->task, "value", c->value, "1");
    return GP_OK;
}

static const struct gp_stage_desc source = {
    GP_STAGE_DESC_HEADER,
    .name = "test.source",
    .version = "1.0.0",
    .cache_version = 1,
    .build_id = GP_BUILD_ID,
    .flags = GP_STAGE_DETERMINISTIC,
    .summary = "test stage that emits one number",
    .params = source_params,
    .cfg_size = sizeof(struct source_cfg),
    .ports = source_ports,
    .create = ts_create,
    .run = source_run,
    .destroy = ts_destroy,
};

/* ---------------------------------------------------------------- test.sink */
struct sink_cfg {
    double scale;
};

static const struct gp_param_spec sink_params[] = {
    {.name = "scale",
     .type = GP_PARAM_DOUBLE,
     .default_value = "1.0",
     .min = -HUGE_VAL,
     .max = HUGE_VAL,
     .unit = "1",
     .offset = offsetof(struct sink_cfg, scale),
     .description = "factor applied to the sum"},
    {0},
};

static const struct gp_port_spec sink_ports[] = {
    {"items", GP_PORT_IN, GP_PORT_MANY, "scalars", "json", "the numbers to gather"},
    {"extra", GP_PORT_IN, GP_PORT_OPTIONAL, "table", "json", "an optional table"},
    {"summary", GP_PORT_OUT, 0, "table", "json", "{\"count\": n, \"sum\": s}"},
    {0},
};

static int read_value(const char *path, double *v)
{
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    char buf[4096];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = 0;
    const char *p = strstr(buf, "\"value\":");
    if (!p) return -1;
    char *end;
    *v = strtod(p + 8, &end);
    return end == p + 8 ? -1 : 0;
}

static int sink_run(void *state)
{
    struct ts_state *s = state;
    const struct sink_cfg *c = s->cfg;
    size_t n = s->api->input_count(s->task, "items");
    double sum = 0;
    for (size_t i = 0; i < n; i++) {
        double v;
        const char *path = s->api->input_path(s->task, "items", i);
        if (!path || read_value(path, &v))
            return s->api->error(s->task, GP_EFORMAT, "cannot read a value from input '%s'",
                                 path ? path : "(null)");
        sum += v;
    }
    sum *= c->scale;
    /* the sweep variable `a` of the entries, where they have one: what the stage reads of each
     * input's point (a task shared by two points is read with the point's own values) */
    double a_sum = 0;
    size_t n_a = 0;
    for (size_t i = 0; i < n; i++) {
        double a;
        if (s->api->input_sweep_value(s->task, "items", i, "a", &a) == GP_OK) {
            a_sum += a;
            n_a++;
        }
    }
    if (n_a) s->api->metric(s->task, "a_sum", a_sum, "1");
    FILE *f = ts_open_out(s, "summary");
    if (!f) return GP_EIO;
    fprintf(f, "{\"count\": %zu, \"sum\": %.17g}\n", n, sum);
    if (fclose(f)) return s->api->error(s->task, GP_EIO, "cannot write the summary");
    s->api->metric(s->task, "count", (double)n, "1");
    s->api->metric(s->task, "sum", sum, "1");
    return GP_OK;
}

static const struct gp_stage_desc sink = {
    GP_STAGE_DESC_HEADER,
    .name = "test.sink",
    .version = "1.0.0",
    .cache_version = 1,
    .build_id = GP_BUILD_ID,
    .flags = GP_STAGE_DETERMINISTIC,
    .summary = "test stage that gathers numbers (fan-in) and writes their sum",
    .params = sink_params,
    .cfg_size = sizeof(struct sink_cfg),
    .ports = sink_ports,
    .create = ts_create,
    .run = sink_run,
    .destroy = ts_destroy,
};

GP_EXPORT const struct gp_stage_desc *gp_stage_descriptor(uint32_t index)
{
    static const struct gp_stage_desc *const all[] = {&toy, &source, &sink};
    return index < sizeof all / sizeof all[0] ? all[index] : NULL;
}
