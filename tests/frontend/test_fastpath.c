/*
 * test_fastpath.c: a sweep node resolved once (its template, the planner's fast path) plans
 * exactly what resolving every point on its own (the general path) plans: for every pipeline of
 * pipelines/ and tests/pipelines/good and for sweeps of every parameter type (numbers, integers,
 * bools, enums, strings with quotes and non-ASCII, a path whose file is hashed, a resource
 * parameter, presets, interpolated strings, lists, fan-in over an axis, zip, ranges), the same
 * tasks in the same order with the same keys, params and pre-image texts and labels; and for
 * sweeps whose values are refused (out of range, check() refusing a combination), the same
 * diagnostics.
 */
#include "gp_pipeline.h"
#include "gp_plugins.h"
#include "gp_sha256.h"
#include "gp_test.h"
#include "pipeline_int.h"

#include <dirent.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static struct gp_plugins *reg;

struct loaded {
    struct gp_plan *plan;
    struct gp_diags *diags;
};

static struct loaded load(const char *path, const char *text, int general_only)
{
    struct loaded l = {NULL, gp_diags_create(0)};
    gp__plan_general_only = general_only;
    l.plan = text ? gp_plan_load_text(path, text, strlen(text), reg, NULL, l.diags)
                  : gp_plan_load(path, reg, NULL, l.diags);
    gp__plan_general_only = 0;
    return l;
}

static void drop(struct loaded *l)
{
    gp_plan_destroy(l->plan);
    gp_diags_destroy(l->diags);
}

/* Both ways of planning path (or text) agree; *tasks gets the number of tasks (0: refused). */
static void same_plan(int *gp_test_failed_, const char *path, const char *text, size_t *tasks)
{
    *tasks = 0;
    struct loaded f = load(path, text, 0), g = load(path, text, 1);
    GP_ASSERT_MSG(!f.plan == !g.plan, "%s: fast %s, general %s", path, f.plan ? "ok" : "refused",
                  g.plan ? "ok" : "refused");
    GP_ASSERT_EQ_INT(gp_diags_count(f.diags), gp_diags_count(g.diags));
    for (size_t i = 0; i < gp_diags_count(f.diags) && i < gp_diags_count(g.diags); i++)
        GP_ASSERT_STREQ(gp_diags_get(f.diags, i)->msg, gp_diags_get(g.diags, i)->msg);
    size_t n = f.plan ? gp_plan_task_count(f.plan) : 0;
    if (f.plan && g.plan) {
        GP_ASSERT_EQ_INT(n, gp_plan_task_count(g.plan));
        for (size_t i = 0; i < n && i < gp_plan_task_count(g.plan); i++) {
            const struct gp_plan_task *a = gp_plan_task(f.plan, i), *b = gp_plan_task(g.plan, i);
            GP_ASSERT_STREQ(a->key, b->key);
            char *ap = gp_plan_task_params(a), *bp = gp_plan_task_params(b);
            char *ai = gp_plan_task_preimage(a), *bi = gp_plan_task_preimage(b);
            GP_ASSERT(ap && bp && ai && bi);
            GP_ASSERT_STREQ(ap, bp);
            GP_ASSERT_STREQ(ai, bi);
            /* the texts made again from the template are what was keyed */
            char hex[65];
            GP_ASSERT_EQ_INT(ai ? gp_sha256_hex(ai, strlen(ai), hex) : -1, 0);
            GP_ASSERT_STREQ(hex, a->key);
            free(ap);
            free(bp);
            free(ai);
            free(bi);
            GP_ASSERT_EQ_INT(a->n_labels, b->n_labels);
            for (size_t k = 0; k < a->n_labels && k < b->n_labels; k++)
                GP_ASSERT_STREQ(a->labels[k], b->labels[k]);
            GP_ASSERT_EQ_INT(a->threads, b->threads);
            GP_ASSERT_EQ_INT(a->n_inputs, b->n_inputs);
        }
    }
    drop(&f);
    drop(&g);
    *tasks = n;
}

static void same_dir(int *gp_test_failed_, const char *dir, size_t *files)
{
    *files = 0;
    DIR *d = opendir(dir);
    GP_ASSERT_MSG(d, "cannot open %s", dir);
    struct dirent *e;
    while (d && (e = readdir(d))) {
        size_t len = strlen(e->d_name);
        if (len < 6 || strcmp(e->d_name + len - 5, ".yaml")) continue;
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        size_t n = 0;
        same_plan(gp_test_failed_, path, NULL, &n);
        if (!n) closedir(d);
        GP_ASSERT_MSG(n > 0, "%s did not plan", path);
        ++*files;
    }
    closedir(d);
}

GP_TEST(open_registry)
{
    reg = gp_plugins_open(NULL);
    GP_ASSERT(gp_plugins_find(reg, "test.toy"));
}

GP_TEST(corpus_and_shipped_pipelines)
{
    size_t files = 0;
    same_dir(gp_test_failed_, GP_CORPUS_DIR "/good", &files);
    GP_ASSERT(files >= 5);
    same_dir(gp_test_failed_, GP_CORPUS_DIR "/../../pipelines", &files);
    GP_ASSERT(files >= 5);
}

static const char *const every_type =
    "name: types\n"
    "sweep:\n"
    "  x: [0.5, 1, 2.5, 9]\n"
    "  n: [10, 20, 70]\n"
    "  flag: [true, false]\n"
    "  md: [fast, slow, exact]\n"
    "  lab: [\"a\", \"b c\", \"\xc3\xbc\\\"q\"]\n"
    "stages:\n"
    "  t:\n"
    "    use: test.toy\n"
    "    with: { x: ${x}, n: ${n}, flag: ${flag}, mode: ${md}, label: ${lab}, file: data.txt,\n"
    "            threads: 2 }\n"
    "  u:\n"
    "    use: test.toy\n"
    "    preset: quick\n"
    "    with: { label: \"x=${x}\", ratio: 0.25 }\n"
    "  src:\n"
    "    use: test.source\n"
    "    with: { value: ${x}, tag: \"${md}\" }\n"
    "  v:\n"
    "    use: test.toy\n"
    "    preset: precise\n"
    "    with: { x: ${x} }\n"
    "    needs: { many_in: src.item, table_in: u.result }\n"
    "    over: [md]\n"
    "  w:\n"
    "    use: test.toy\n"
    "    with: { values: [1, \"${x}\"], x: ${x} }\n"
    "    needs: { table_in: u.result }\n";

GP_TEST(sweeps_of_every_type)
{
    char dir[] = "/tmp/gp-fe-fast-XXXXXX", path[4200], data[4200];
    GP_ASSERT(mkdtemp(dir));
    snprintf(data, sizeof data, "%s/data.txt", dir);
    FILE *f = fopen(data, "w");
    GP_ASSERT(f);
    fputs("some content\n", f);
    fclose(f);
    snprintf(path, sizeof path, "%s/p.yaml", dir);
    /* t: 4 x 3 x 2 x 3 x 3; u, v, w: one per x; src: x by md */
    size_t n = 0;
    same_plan(gp_test_failed_, path, every_type, &n);
    GP_ASSERT_EQ_INT(n, 216 + 4 + 12 + 4 + 4);
    same_plan(gp_test_failed_, path,
              "name: r\nsweep:\n  x: { from: 0, to: 5, step: 0.5 }\n  n: 3\n"
              "stages:\n  t: { use: test.toy, with: { x: ${x}, n: ${n} } }\n"
              "  t2: { use: test.toy, with: { x: 1.0, n: 3 } }\n",
              &n);
    GP_ASSERT_EQ_INT(n, 11);
    same_plan(gp_test_failed_, path,
              "name: z\nsweep:\n  mode: zip\n  x: [1, 2, 3]\n  n: [4, 5, 6]\n"
              "stages:\n  t: { use: test.toy, with: { x: ${x}, n: ${n} } }\n",
              &n);
    GP_ASSERT_EQ_INT(n, 3);
    /* refused values: one out of range, and check() refusing exact with n < 10 */
    same_plan(gp_test_failed_, path,
              "name: bad\nsweep:\n  x: [0.5, 11, 2.5]\n"
              "stages:\n  t: { use: test.toy, with: { x: ${x} } }\n",
              &n);
    GP_ASSERT_EQ_INT(n, 0);
    same_plan(gp_test_failed_, path,
              "name: bad2\nsweep:\n  n: [1, 20]\n  md: [fast, exact]\n"
              "stages:\n  t: { use: test.toy, with: { n: ${n}, mode: ${md} } }\n",
              &n);
    GP_ASSERT_EQ_INT(n, 0);
    unlink(data);
    rmdir(dir);
}

GP_TEST(close_registry)
{
    gp_plugins_close(reg);
}

GP_TEST_MAIN(open_registry, corpus_and_shipped_pipelines, sweeps_of_every_type, close_registry)
