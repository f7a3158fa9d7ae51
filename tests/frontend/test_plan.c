/*
 * test_plan.c: sweep expansion (grid, zip, ranges with rounding, scalars), keys (stable under
 * sweep extension, type-normalised, resources excluded), the DAG (fan-in grouping, a node with
 * no variables runs once, topological order, cycles) and --set overrides.
 */
#include "gp_pipeline.h"
#include "gp_test.h"

#include <stdlib.h>

static struct gp_plugins *reg;

static struct gp_plan *load(const char *text, const char *const *sets, struct gp_diags **d)
{
    *d = gp_diags_create(0);
    struct gp_plan_options o = {sets, 0};
    return gp_plan_load_text("/tmp/gp-fe-plan/p.yaml", text, strlen(text), reg, &o, *d);
}

static const char *GRID = "name: g\n"
                          "sweep:\n"
                          "  R_rho: [1.5, 2, 3]\n"
                          "  c: { from: 0.1, to: 0.3, step: 0.2 }\n"
                          "stages:\n"
                          "  src: { use: test.source, with: { value: ${R_rho}, tag: c=${c} } }\n"
                          "  sink: { use: test.sink, needs: { items: src.item }, over: [c] }\n"
                          "  once: { use: test.toy }\n";

GP_TEST(open_registry)
{
    reg = gp_plugins_open(NULL);
    GP_ASSERT(gp_plugins_find(reg, "test.sink"));
}

GP_TEST(grid_and_fan_in)
{
    struct gp_diags *d;
    struct gp_plan *p = load(GRID, NULL, &d);
    if (!p) gp_diags_print(d, stderr, 0);
    GP_ASSERT(p);
    GP_ASSERT_STREQ(gp_plan_name(p), "g");
    GP_ASSERT_EQ_INT(gp_plan_sweep_count(p), 2);
    GP_ASSERT_EQ_INT(gp_plan_task_count(p), 6 + 3 + 1);
    const struct gp_plan_node *src = gp_plan_find_node(p, "src"),
                              *sink = gp_plan_find_node(p, "sink"),
                              *once = gp_plan_find_node(p, "once");
    GP_ASSERT_EQ_INT(src->n_tasks, 6);
    GP_ASSERT_EQ_INT(sink->n_tasks, 3);
    GP_ASSERT_EQ_INT(once->n_tasks, 1);
    GP_ASSERT_STREQ(gp_plan_task(p, once->tasks[0])->label, "once");
    GP_ASSERT_STREQ(gp_plan_task(p, src->tasks[0])->label, "src[R_rho=1.5,c=0.1]");
    GP_ASSERT_STREQ(gp_plan_task(p, src->tasks[5])->label, "src[R_rho=3,c=0.3]");
    const struct gp_plan_task *s1 = gp_plan_task(p, sink->tasks[1]);
    GP_ASSERT_STREQ(s1->label, "sink[R_rho=2]");
    GP_ASSERT_EQ_INT(s1->n_inputs, 1);
    GP_ASSERT_EQ_INT(s1->inputs[0].n, 2);
    GP_ASSERT_STREQ(gp_plan_task(p, s1->inputs[0].tasks[0])->label, "src[R_rho=2,c=0.1]");
    GP_ASSERT_STREQ(gp_plan_task(p, s1->inputs[0].tasks[1])->label, "src[R_rho=2,c=0.3]");
    GP_ASSERT_STREQ(s1->inputs[0].from_ports[0], "item");
    /* topological order */
    for (size_t i = 0; i < gp_plan_task_count(p); i++) {
        const struct gp_plan_task *t = gp_plan_task(p, i);
        for (size_t k = 0; k < t->n_inputs; k++)
            for (size_t j = 0; j < t->inputs[k].n; j++) GP_ASSERT(t->inputs[k].tasks[j] < i);
    }
    /* the sweep value keeps its type: 1.5 as a double, tag interpolated */
    const struct gp_plan_task *t0 = gp_plan_task(p, src->tasks[0]);
    char *t0_params = gp_plan_task_params(t0), *t0_pre = gp_plan_task_preimage(t0);
    char *s1_pre = gp_plan_task_preimage(s1);
    GP_ASSERT(t0_params && t0_pre && s1_pre);
    GP_ASSERT_CONTAINS(t0_params,
                       "\"tag\":{\"hashed\":true,\"type\":\"string\",\"value\":\"c=0.1\"}");
    GP_ASSERT_CONTAINS(t0_pre, "\"schema\":1");
    GP_ASSERT_CONTAINS(t0_pre, "\"params\":{\"tag\":\"c=0.1\",\"value\":1.5}");
    GP_ASSERT(gp_plan_task_value(t0, "c") && gp_plan_task_value(t0, "c")->number == 0.1);
    GP_ASSERT_CONTAINS(s1_pre, gp_plan_task(p, s1->inputs[0].tasks[0])->key);
    free(t0_params);
    free(t0_pre);
    free(s1_pre);
    GP_ASSERT(gp_plan_find_task(p, s1->key) == s1);
    gp_plan_destroy(p);
    gp_diags_destroy(d);
}

GP_TEST(extension_keeps_keys)
{
    struct gp_diags *d1, *d2;
    const char *small[] = {"R_rho=[1.5, 2]", NULL};
    struct gp_plan *a = load(GRID, small, &d1), *b = load(GRID, NULL, &d2);
    GP_ASSERT(a && b);
    GP_ASSERT_EQ_INT(gp_plan_task_count(a), 4 + 2 + 1);
    size_t same = 0;
    for (size_t i = 0; i < gp_plan_task_count(a); i++)
        if (gp_plan_find_task(b, gp_plan_task(a, i)->key)) same++;
    GP_ASSERT_EQ_INT(same, gp_plan_task_count(a));
    gp_plan_destroy(a);
    gp_plan_destroy(b);
    gp_diags_destroy(d1);
    gp_diags_destroy(d2);
}

GP_TEST(keys_normalised_and_resources_excluded)
{
    struct gp_diags *d;
    const char *t1 = "stages:\n  a: { use: test.toy, with: { x: 2, threads: 1 } }\n";
    const char *t2 = "stages:\n  a: { use: test.toy, with: { x: 2.0, threads: 8 }, resources: { "
                     "timeout: 9 } }\n";
    const char *t3 = "stages:\n  a: { use: test.toy, with: { x: 2.5 } }\n";
    struct gp_plan *p1 = load(t1, NULL, &d), *p2, *p3;
    gp_diags_destroy(d);
    p2 = load(t2, NULL, &d);
    gp_diags_destroy(d);
    p3 = load(t3, NULL, &d);
    GP_ASSERT(p1 && p2 && p3);
    GP_ASSERT_STREQ(gp_plan_task(p1, 0)->key, gp_plan_task(p2, 0)->key);
    GP_ASSERT(strcmp(gp_plan_task(p1, 0)->key, gp_plan_task(p3, 0)->key) != 0);
    GP_ASSERT_EQ_INT(gp_plan_task(p2, 0)->threads, 8);
    GP_ASSERT_ABS(gp_plan_task(p2, 0)->timeout, 9, 0);
    GP_ASSERT_STREQ(gp_plan_name(p1), "p");
    gp_plan_destroy(p1);
    gp_plan_destroy(p2);
    gp_plan_destroy(p3);
    gp_diags_destroy(d);
}

/* Slurm resources and `executor:` are carried on the plan but never enter the key. */
GP_TEST(slurm_resources_keep_key)
{
    struct gp_diags *d;
    const char *t1 = "stages:\n  a: { use: test.toy, with: { x: 2 }, resources: { threads: 3 } }\n";
    const char *t2 = "executor: slurm\n"
                     "stages:\n  a: { use: test.toy, with: { x: 2 }, resources: { threads: 3, "
                     "partition: short, account: proj, memory: 4g, time: \"1-12:00:00\" } }\n";
    const char *t3 = "executor: { type: slurm, partition: batch, account: acc, throttle: 5 }\n"
                     "stages:\n  a: { use: test.toy, with: { x: 2 }, resources: { threads: 3, "
                     "partition: long, memory: 1024, time: 90, cpus: 6 } }\n";
    struct gp_plan *p1 = load(t1, NULL, &d), *p2, *p3;
    if (!p1) gp_diags_print(d, stderr, 0);
    gp_diags_destroy(d);
    p2 = load(t2, NULL, &d);
    if (!p2) gp_diags_print(d, stderr, 0);
    gp_diags_destroy(d);
    p3 = load(t3, NULL, &d);
    if (!p3) gp_diags_print(d, stderr, 0);
    GP_ASSERT(p1 && p2 && p3);
    const struct gp_plan_task *a1 = gp_plan_task(p1, 0), *a2 = gp_plan_task(p2, 0),
                              *a3 = gp_plan_task(p3, 0);
    GP_ASSERT_STREQ(a1->key, a2->key);
    GP_ASSERT_STREQ(a1->key, a3->key);
    GP_ASSERT(!a1->partition && !a1->account && !a1->memory && !a1->time);
    GP_ASSERT_EQ_INT(a1->cpus, 3); /* cpus defaults to threads */
    GP_ASSERT_EQ_INT(gp_plan_executor(p1)->type, GP_PLAN_EXECUTOR_UNSET);
    GP_ASSERT_STREQ(a2->partition, "short");
    GP_ASSERT_STREQ(a2->account, "proj");
    GP_ASSERT_STREQ(a2->memory, "4G");
    GP_ASSERT_STREQ(a2->time, "1-12:00:00");
    GP_ASSERT_EQ_INT(gp_plan_executor(p2)->type, GP_PLAN_EXECUTOR_SLURM);
    GP_ASSERT(!gp_plan_executor(p2)->partition);
    GP_ASSERT_STREQ(a3->partition, "long");
    GP_ASSERT_STREQ(a3->memory, "1024");
    GP_ASSERT_STREQ(a3->time, "90");
    GP_ASSERT_EQ_INT(a3->cpus, 6);
    GP_ASSERT_EQ_INT(a3->threads, 3);
    const struct gp_plan_executor *x = gp_plan_executor(p3);
    GP_ASSERT_EQ_INT(x->type, GP_PLAN_EXECUTOR_SLURM);
    GP_ASSERT_STREQ(x->partition, "batch");
    GP_ASSERT_STREQ(x->account, "acc");
    GP_ASSERT_EQ_INT(x->throttle, 5);
    gp_plan_destroy(p1);
    gp_plan_destroy(p2);
    gp_plan_destroy(p3);
    gp_diags_destroy(d);
}

/* Walltimes and memory sizes: what is accepted and what is an error. */
GP_TEST(slurm_resource_syntax)
{
    static const char *const good_time[] = {"90",      "5:30",       "2:00:00", "1-12",
                                            "1-12:30", "1-12:00:00", "0:0:1"};
    static const char *const bad_time[] = {"",        "0",  "1:60", "2:00:60", "1-24", "a",
                                           "1:2:3:4", "-5", "1-",   "1.5",     "1::2"};
    static const char *const good_mem[] = {"1", "500M", "4G", "2t", "64k"};
    static const char *const bad_mem[] = {"0", "4GB", "G", "1.5G", "-1", "4 G", "000"};
    for (int pass = 0; pass < 4; pass++) {
        const char *const *v = pass == 0   ? good_time
                               : pass == 1 ? bad_time
                               : pass == 2 ? good_mem
                                           : bad_mem;
        size_t n = pass == 0   ? sizeof good_time / sizeof *good_time
                   : pass == 1 ? sizeof bad_time / sizeof *bad_time
                   : pass == 2 ? sizeof good_mem / sizeof *good_mem
                               : sizeof bad_mem / sizeof *bad_mem;
        for (size_t i = 0; i < n; i++) {
            char text[256];
            snprintf(text, sizeof text,
                     "stages:\n  a: { use: test.toy, resources: { %s: \"%s\" } }\n",
                     pass < 2 ? "time" : "memory", v[i]);
            struct gp_diags *d;
            struct gp_plan *p = load(text, NULL, &d);
            GP_ASSERT_MSG(!p == (pass == 1 || pass == 3), "%s '%s'", pass < 2 ? "time" : "memory",
                          v[i]);
            gp_plan_destroy(p);
            gp_diags_destroy(d);
        }
    }
}

GP_TEST(zip_and_ranges)
{
    struct gp_diags *d;
    const char *t =
        "sweep:\n  mode: zip\n  a: { from: 0.1, to: 0.5, step: 0.2 }\n  b: [1, 2, 3]\n  k: 4\n"
        "stages:\n  t: { use: test.toy, with: { x: ${a}, n: ${b}, values: [${k}] } }\n";
    struct gp_plan *p = load(t, NULL, &d);
    if (!p) gp_diags_print(d, stderr, 0);
    GP_ASSERT(p);
    GP_ASSERT_EQ_INT(gp_plan_task_count(p), 3);
    GP_ASSERT_STREQ(gp_plan_task(p, 0)->label, "t[a=0.1,b=1,k=4]");
    GP_ASSERT_STREQ(gp_plan_task(p, 1)->label, "t[a=0.3,b=2,k=4]");
    GP_ASSERT_STREQ(gp_plan_task(p, 2)->label, "t[a=0.5,b=3,k=4]");
    gp_plan_destroy(p);
    gp_diags_destroy(d);
    const char *g = "sweep:\n  a: { from: 1, to: 10, step: 3 }\nstages:\n  t: { use: test.toy, "
                    "with: { n: ${a} } }\n";
    p = load(g, NULL, &d);
    GP_ASSERT(p);
    GP_ASSERT_EQ_INT(gp_plan_task_count(p), 4); /* 1 4 7 10, integers */
    GP_ASSERT_STREQ(gp_plan_task(p, 3)->label, "t[a=10]");
    gp_plan_destroy(p);
    gp_diags_destroy(d);
}

GP_TEST(cycle_and_collect_all)
{
    struct gp_diags *d;
    const char *t = "stages:\n  a: { use: test.toy, needs: { table_in: c.result } }\n"
                    "  b: { use: test.toy, needs: { table_in: a.result } }\n"
                    "  c: { use: test.toy, needs: { table_in: b.result } }\n";
    struct gp_plan *p = load(t, NULL, &d);
    GP_ASSERT(!p);
    GP_ASSERT_CONTAINS(gp_diags_get(d, 0)->msg,
                       "cycle in the pipeline: 'a' needs 'c' needs 'b' needs 'a'");
    gp_diags_destroy(d);
    const char *many = "stages:\n  a: { use: test.toy, with: { x: 99, n: 0, mode: nope } }\n  b: { "
                       "use: nothing }\n";
    p = load(many, NULL, &d);
    GP_ASSERT(!p);
    GP_ASSERT_EQ_INT(gp_diags_error_count(d), 4);
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    gp_diags_print(d, f, 0);
    fclose(f);
    char want[512];
    snprintf(
        want, sizeof want, "%s\n    %s\n%*s^\n",
        "/tmp/gp-fe-plan/p.yaml:2:34: error: parameter 'x' is 99, out of range: allowed [0, 10] m "
        "(stage 'test.toy')",
        "  a: { use: test.toy, with: { x: 99, n: 0, mode: nope } }", 4 + 33, "");
    GP_ASSERT_CONTAINS(buf, want);
    free(buf);
    gp_diags_destroy(d);
}

GP_TEST(set_overrides)
{
    struct gp_diags *d;
    const char *sets[] = {"sink.scale=2", "c=0.5", NULL};
    struct gp_plan *p = load(GRID, sets, &d);
    GP_ASSERT(p);
    GP_ASSERT_EQ_INT(gp_plan_task_count(p), 3 + 3 + 1);
    char *sink_params =
        gp_plan_task_params(gp_plan_task(p, gp_plan_find_node(p, "sink")->tasks[0]));
    GP_ASSERT(sink_params);
    GP_ASSERT_CONTAINS(sink_params,
                       "\"scale\":{\"hashed\":true,\"type\":\"double\",\"value\":2.0}");
    free(sink_params);
    gp_plan_destroy(p);
    gp_diags_destroy(d);
    const char *bad[] = {"R_rh=2", "snk.scale=1", "sink.scal=3", NULL};
    p = load(GRID, bad, &d);
    GP_ASSERT(!p);
    GP_ASSERT_EQ_INT(gp_diags_error_count(d), 3);
    GP_ASSERT_STREQ(gp_diags_get(d, 0)->file, "--set");
    GP_ASSERT_CONTAINS(gp_diags_get(d, 0)->msg,
                       "unknown sweep variable 'R_rh'; did you mean 'R_rho'?");
    GP_ASSERT_CONTAINS(gp_diags_get(d, 1)->msg, "unknown node 'snk'; did you mean 'sink'?");
    GP_ASSERT_CONTAINS(gp_diags_get(d, 2)->msg,
                       "unknown parameter 'scal' of stage 'test.sink'; did you mean 'scale'?");
    GP_ASSERT_EQ_INT(gp_diags_get(d, 2)->line, 3);
    GP_ASSERT_EQ_INT(gp_diags_get(d, 2)->col, 6);
    gp_plan_destroy(p);
    gp_diags_destroy(d);
}

GP_TEST(worker_rebuilds_cfg)
{
    struct gp_diags *d;
    struct gp_plan *p = load(GRID, NULL, &d);
    GP_ASSERT(p);
    for (size_t i = 0; i < gp_plan_task_count(p); i++) {
        const struct gp_plan_task *t = gp_plan_task(p, i);
        struct gp_plugins_cfg *cfg;
        char err[256];
        char *params = gp_plan_task_params(t);
        GP_ASSERT(params);
        GP_ASSERT_EQ_INT(gp_plugins_cfg_from_json(t->desc, params, &cfg, err, sizeof err), GP_OK);
        free(params);
        GP_ASSERT_EQ_INT(gp_plugins_cfg_size(cfg), t->desc->cfg_size);
        gp_plugins_cfg_destroy(cfg);
    }
    gp_plan_destroy(p);
    gp_diags_destroy(d);
}

GP_TEST(close_registry)
{
    gp_plugins_close(reg);
}

GP_TEST_MAIN(open_registry, grid_and_fan_in, extension_keeps_keys,
             keys_normalised_and_resources_excluded, slurm_resources_keep_key,
             slurm_resource_syntax, zip_and_ranges, cycle_and_collect_all, set_overrides,
             worker_rebuilds_cfg, close_registry)
