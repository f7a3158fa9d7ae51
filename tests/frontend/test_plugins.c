/*
 * test_plugins.c: the plugin host: registry open (bad libraries warn and are skipped), ABI and
 * symbol messages, unsafe permissions, duplicate names, describe, parameter validation and
 * config filling from canonical params (what the worker does).
 */
#include "gp_plugins.h"
#include "gp_test.h"

#include <sys/stat.h>
#include <unistd.h>

struct toy_cfg { /* mirrors tests/stages/test_basic.c */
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

static char msgs[16][512];
static int n_msgs;

static void collect(void *ctx, struct gp_plugins_loc loc, const char *msg, const char *hint)
{
    if (n_msgs < 16) snprintf(msgs[n_msgs++], 512, "%d:%d %s", loc.line, loc.col, msg);
}

GP_TEST(registry_warns_and_skips)
{
    struct gp_plugins *r = gp_plugins_open(NULL);
    GP_ASSERT(gp_plugins_find(r, "test.toy"));
    GP_ASSERT(gp_plugins_find(r, "test.fail_nth"));
    GP_ASSERT(!gp_plugins_find(r, "test.wrong_abi"));
    int abi = 0, nodesc = 0;
    for (size_t i = 0; i < gp_plugins_warning_count(r); i++) {
        if (strstr(gp_plugins_warning(r, i),
                   "was built for stage ABI 99.0; this granpipe provides 1.0"))
            abi = 1;
        if (strstr(gp_plugins_warning(r, i),
                   "is not a granpipe stage: no gp_stage_descriptor symbol"))
            nodesc = 1;
    }
    GP_ASSERT(abi && nodesc);
    GP_ASSERT_STREQ(gp_plugins_suggest(r, "test.toyy"), "test.toy");
    GP_ASSERT(strstr(gp_plugins_library(r, gp_plugins_find(r, "test.toy")), "test_basic.so"));
    gp_plugins_close(r);
}

GP_TEST(check_library_messages)
{
    char err[1024];
    GP_ASSERT_EQ_INT(
        gp_plugins_check_library(GP_TEST_STAGE_DIR "/test_wrong_abi.so", err, sizeof err), GP_EABI);
    GP_ASSERT_CONTAINS(err, "stage library '" GP_TEST_STAGE_DIR
                            "/test_wrong_abi.so' was built for stage ABI 99.0; this granpipe "
                            "provides 1.0 (rebuild the stage against include/granpipe/stage.h)");
    GP_ASSERT_EQ_INT(
        gp_plugins_check_library(GP_TEST_STAGE_DIR "/test_no_descriptor.so", err, sizeof err),
        GP_ENOTFOUND);
    GP_ASSERT_CONTAINS(
        err, "is not a granpipe stage: no gp_stage_descriptor symbol (define it with GP_EXPORT)");
    GP_ASSERT_EQ_INT(gp_plugins_check_library(GP_TEST_STAGE_DIR "/test_basic.so", err, sizeof err),
                     GP_OK);
}

static int copy_file(const char *from, const char *to)
{
    FILE *a = fopen(from, "rb"), *b = fopen(to, "wb");
    char buf[65536];
    size_t n;
    if (!a || !b) return -1;
    while ((n = fread(buf, 1, sizeof buf, a)) > 0) fwrite(buf, 1, n, b);
    fclose(a);
    return fclose(b);
}

GP_TEST(unsafe_and_duplicates)
{
    char dir[] = "/tmp/gp-fe-XXXXXX";
    GP_ASSERT(mkdtemp(dir));
    char so[256];
    snprintf(so, sizeof so, "%s/copy.so", dir);
    GP_ASSERT_EQ_INT(copy_file(GP_TEST_STAGE_DIR "/test_basic.so", so), 0);
    chmod(so, 0755);
    chmod(dir, 0700);
    /* the copy comes after the real one: first wins, warning names both */
    const char *dirs[] = {GP_TEST_STAGE_DIR, dir, NULL};
    struct gp_plugins_options o = {.dirs = dirs, .no_default_dirs = 1};
    struct gp_plugins *r = gp_plugins_open(&o);
    int dup = 0;
    for (size_t i = 0; i < gp_plugins_warning_count(r); i++)
        if (strstr(gp_plugins_warning(r, i), "stage 'test.toy' in '") &&
            strstr(gp_plugins_warning(r, i), "which comes first in the search path"))
            dup = 1;
    GP_ASSERT(dup);
    GP_ASSERT(strstr(gp_plugins_library(r, gp_plugins_find(r, "test.toy")), GP_TEST_STAGE_DIR));
    gp_plugins_close(r);
    char err[1024];
    chmod(so, 0777);
    GP_ASSERT(gp_plugins_check_library(so, err, sizeof err) != GP_OK);
    GP_ASSERT_CONTAINS(err, "world-writable");
    chmod(so, 0755);
    chmod(dir, 0777);
    GP_ASSERT(gp_plugins_check_library(so, err, sizeof err) != GP_OK);
    GP_ASSERT_CONTAINS(err, "is in a world-writable directory");
    chmod(dir, 0700);
    unlink(so);
    rmdir(dir);
}

GP_TEST(lazy_loading)
{
    char dir[] = "/tmp/gp-fe-XXXXXX";
    GP_ASSERT(mkdtemp(dir));
    char so[256];
    snprintf(so, sizeof so, "%s/test.so", dir); /* named after the test.* stages */
    GP_ASSERT_EQ_INT(copy_file(GP_TEST_STAGE_DIR "/test_basic.so", so), 0);
    chmod(so, 0755);
    chmod(dir, 0700);
    const char *dirs[] = {GP_TEST_STAGE_DIR, dir, NULL};
    struct gp_plugins_options o = {.dirs = dirs, .no_default_dirs = 1, .lazy = 1};
    struct gp_plugins *r = gp_plugins_open(&o);
    /* the library named after the stage is loaded, and only it */
    const struct gp_stage_desc *toy = gp_plugins_find(r, "test.toy");
    GP_ASSERT(toy);
    GP_ASSERT_STREQ(gp_plugins_library(r, toy), so);
    /* a stage in no library of its name: everything is loaded, in search order */
    GP_ASSERT(gp_plugins_find(r, "test.segfault"));
    GP_ASSERT(!gp_plugins_find(r, "no.such.stage"));
    GP_ASSERT(gp_plugins_count(r) > 3);
    /* the first answer stays (the real test_basic.so came later), and the warning says why */
    GP_ASSERT(gp_plugins_find(r, "test.toy") == toy);
    int named = 0;
    for (size_t i = 0; i < gp_plugins_warning_count(r); i++)
        named |= strstr(gp_plugins_warning(r, i), "the library named after it") != NULL;
    GP_ASSERT(named);
    gp_plugins_close(r);
    unlink(so);
    rmdir(dir);
}

GP_TEST(empty_path_entry_is_not_cwd)
{
    char old[4096];
    snprintf(old, sizeof old, "%s",
             getenv("GRANPIPE_STAGE_PATH") ? getenv("GRANPIPE_STAGE_PATH") : "");
    setenv("GRANPIPE_STAGE_PATH", ":", 1);
    const char *dirs[] = {NULL};
    struct gp_plugins_options o = {.dirs = dirs};
    struct gp_plugins *r = gp_plugins_open(&o);
    char cwd[4096];
    GP_ASSERT(getcwd(cwd, sizeof cwd));
    for (size_t i = 0; i < gp_plugins_dir_count(r); i++)
        GP_ASSERT(strcmp(gp_plugins_dir(r, i), cwd) != 0);
    gp_plugins_close(r);
    setenv("GRANPIPE_STAGE_PATH", old, 1);
}

GP_TEST(describe_yaml)
{
    struct gp_plugins *r = gp_plugins_open(NULL);
    const struct gp_stage_desc *d = gp_plugins_find(r, "test.toy");
    GP_ASSERT(d);
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    gp_plugins_describe(d, gp_plugins_library(r, d), f);
    fclose(f);
    GP_ASSERT_CONTAINS(buf, "name: test.toy\n");
    GP_ASSERT_CONTAINS(buf, "presets:\n  quick:\n");
    GP_ASSERT_CONTAINS(buf, "  ratio:\n    type: double\n    default: 0.5\n    min: 0\n    "
                            "min_exclusive: true\n    max: 1\n");
    GP_ASSERT_CONTAINS(buf, "choices: [\"fast\", \"slow\", \"exact\"]");
    GP_ASSERT_CONTAINS(
        buf,
        "  threads:\n    type: int\n    default: 1\n    min: 1\n    max: 64\n    hashed: false\n");
    GP_ASSERT_CONTAINS(buf, "  many_in:\n    dir: in\n    type: scalars\n    format: json\n    "
                            "flags: [optional, many]\n");
    free(buf);
    gp_plugins_close(r);
}

GP_TEST(validate_and_fill)
{
    struct gp_plugins *r = gp_plugins_open(NULL);
    const struct gp_stage_desc *d = gp_plugins_find(r, "test.toy");
    json_t *x = json_integer(2), *n = json_real(1.5), *bad = json_string("R"),
           *v = json_pack("[i,f]", 3, 0.25);
    struct gp_plugins_value vals[] = {
        {"x", x, {0, 1, 1}, {0, 1, 4}},
        {"values", v, {0, 2, 1}, {0, 2, 9}},
    };
    struct gp_plugins_sink sink = {collect, NULL};
    struct gp_plugins_paths paths = {"/tmp", "/tmp"};
    json_t *params = NULL;
    n_msgs = 0;
    GP_ASSERT_EQ_INT(gp_plugins_params_resolve(d, "quick", (struct gp_plugins_loc){0}, vals, 2,
                                               &paths, (struct gp_plugins_loc){0}, &sink, &params),
                     GP_OK);
    /* x written as 2 becomes a double; preset quick gave n=1 */
    GP_ASSERT(json_is_real(json_object_get(json_object_get(params, "x"), "value")));
    GP_ASSERT_EQ_INT(json_integer_value(json_object_get(json_object_get(params, "n"), "value")), 1);
    GP_ASSERT(json_is_false(json_object_get(json_object_get(params, "threads"), "hashed")));
    GP_ASSERT_STREQ(json_string_value(json_object_get(json_object_get(params, "file"), "value")),
                    "/tmp");
    char *text = json_dumps(params, JSON_COMPACT);
    struct gp_plugins_cfg *cfg = NULL;
    char err[512];
    GP_ASSERT_EQ_INT(gp_plugins_cfg_from_json(d, text, &cfg, err, sizeof err), GP_OK);
    const struct toy_cfg *c = gp_plugins_cfg_data(cfg);
    GP_ASSERT_ABS(c->x, 2.0, 0);
    GP_ASSERT_EQ_INT(c->n, 1);
    GP_ASSERT_STREQ(c->mode, "fast");
    GP_ASSERT_STREQ(c->label, "hello");
    GP_ASSERT_EQ_INT(c->values.n, 2);
    GP_ASSERT_ABS(c->values.v[1], 0.25, 0);
    gp_plugins_cfg_destroy(cfg);
    free(text);
    json_t *pre = gp_plugins_params_preimage(d, params, "/tmp");
    GP_ASSERT(!json_object_get(pre, "threads"));
    GP_ASSERT_STREQ(json_string_value(json_object_get(pre, "file")), ".");
    json_decref(pre);
    json_decref(params);

    /* errors: unknown key with suggestion, wrong type, bad enum */
    struct gp_plugins_value bads[] = {
        {"R", x, {0, 3, 5}, {0, 3, 8}},
        {"n", n, {0, 4, 5}, {0, 4, 8}},
        {"mode", bad, {0, 5, 5}, {0, 5, 11}},
        {"xx", x, {0, 6, 5}, {0, 6, 9}},
    };
    n_msgs = 0;
    GP_ASSERT_EQ_INT(gp_plugins_params_resolve(d, NULL, (struct gp_plugins_loc){0}, bads, 4, &paths,
                                               (struct gp_plugins_loc){0}, &sink, &params),
                     GP_EINVAL);
    GP_ASSERT_EQ_INT(n_msgs, 4);
    GP_ASSERT_CONTAINS(msgs[0], "3:5 unknown parameter 'R' of stage 'test.toy'");
    GP_ASSERT_CONTAINS(msgs[1], "4:8 parameter 'n' must be an integer, got 1.5");
    GP_ASSERT_CONTAINS(msgs[2], "5:11 bad value 'R' for parameter 'mode'");
    GP_ASSERT_CONTAINS(msgs[3],
                       "6:5 unknown parameter 'xx' of stage 'test.toy'; did you mean 'x'?");
    /* the worker path refuses broken params */
    GP_ASSERT_EQ_INT(gp_plugins_cfg_from_json(d, "{\"x\": 1}", &cfg, err, sizeof err), GP_EINVAL);
    GP_ASSERT_EQ_INT(gp_plugins_cfg_from_json(d, "{not json", &cfg, err, sizeof err), GP_EINVAL);
    json_decref(x);
    json_decref(n);
    json_decref(bad);
    json_decref(v);
    gp_plugins_close(r);
}

GP_TEST(nearest)
{
    const char *c[] = {"R_d", "R_rho", "d_l", "c_l"};
    GP_ASSERT_STREQ(gp_plugins_nearest("R_dd", c, 4), "R_d");
    GP_ASSERT_STREQ(gp_plugins_nearest("r_rho", c, 4), "R_rho");
    GP_ASSERT(gp_plugins_nearest("temperature", c, 4) == NULL);
    GP_ASSERT_EQ_INT(gp_plugins_edit_distance("kitten", "sitting"), 3);
}

GP_TEST_MAIN(registry_warns_and_skips, check_library_messages, unsafe_and_duplicates, lazy_loading,
             empty_path_entry_is_not_cwd, describe_yaml, validate_and_fill, nearest)
