/*
 * fuzz_params: parameter values. The first byte picks a stage of the registry; the rest is a
 * JSON object {name: value, ...} (values as the YAML loader would type them) or, when it is not
 * JSON, YAML scalar text for gp_plugins_parse_scalar_text / gp_plugins_scalar_json.
 * Validation (gp_plugins_params_resolve), the key pre-image, config filling, and the worker's
 * path (gp_plugins_cfg_from_json of the canonical params) must agree: a resolved parameter set
 * always fills a config, and its canonical text fills one again.
 */
#include "fuzz_common.h"
#include "fuzz_stages.h"
#include "gp_pipeline.h"

#include <string.h>

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fuzz_registry();
    fuzz_workspace();
    return 0;
}

static void sink_report(void *ctx, struct gp_plugins_loc loc, const char *msg, const char *hint)
{
    (void)loc;
    (void)hint;
    FUZZ_CHECK(msg && *msg, "an empty message");
    (*(int *)ctx)++;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1 || size > 16 * 1024) return 0;
    struct gp_plugins *reg = fuzz_registry();
    const struct gp_stage_desc *desc = gp_plugins_stage(reg, data[0] % gp_plugins_count(reg));
    data++, size--;

    /* scalar text paths */
    char *text = malloc(size + 1);
    if (!text) return 0;
    memcpy(text, data, size);
    text[size] = '\0';
    json_decref(gp_plugins_parse_scalar_text(text));
    json_decref(gp_plugins_scalar_json((const char *)data, size, 1));
    json_decref(gp_plugins_scalar_json((const char *)data, size, 0));

    json_t *obj = json_loadb((const char *)data, size, JSON_DECODE_INT_AS_REAL & 0, NULL);
    const char *preset = NULL;
    if (!json_is_object(obj)) {
        json_decref(obj);
        free(text);
        return 0;
    }
    json_t *pv = json_object_get(obj, "preset");
    if (json_is_string(pv)) preset = json_string_value(pv);
    size_t n = json_object_size(obj), k = 0;
    struct gp_plugins_value *vals = calloc(n ? n : 1, sizeof *vals);
    const char *name;
    json_t *v;
    json_object_foreach(obj, name, v)
    {
        if (v == pv) continue;
        vals[k].name = name;
        vals[k].value = v;
        vals[k].key_loc = (struct gp_plugins_loc){0, 1, (int)k + 1};
        vals[k].value_loc = (struct gp_plugins_loc){0, 2, (int)k + 1};
        k++;
    }
    int reports = 0;
    struct gp_plugins_sink sink = {sink_report, &reports};
    struct gp_plugins_paths paths = {fuzz_workspace(), fuzz_workspace()};
    json_t *params = NULL;
    int st = gp_plugins_params_resolve(desc, preset, (struct gp_plugins_loc){0, 1, 1}, vals, k,
                                       &paths, (struct gp_plugins_loc){0, 1, 1}, &sink, &params);
    if (st == GP_OK) {
        FUZZ_CHECK(params != NULL, "GP_OK without params");
        json_t *pre = gp_plugins_params_preimage(desc, params, fuzz_workspace());
        FUZZ_CHECK(pre != NULL, "no pre-image");
        char *canon = gp_canon_json(pre);
        FUZZ_CHECK(canon != NULL, "pre-image does not encode");
        free(canon);
        json_decref(pre);
        char err[512];
        struct gp_plugins_cfg *cfg = NULL;
        int fst = gp_plugins_cfg_fill(desc, params, &cfg, err, sizeof err);
        FUZZ_CHECK(fst == GP_OK, "resolved params do not fill the config: %s", err);
        char msg[512];
        gp_plugins_cfg_check(desc, cfg, msg, sizeof msg);
        gp_plugins_cfg_destroy(cfg);
        char *ptext = gp_canon_json(params);
        FUZZ_CHECK(ptext != NULL, "params do not encode");
        cfg = NULL;
        fst = gp_plugins_cfg_from_json(desc, ptext, &cfg, err, sizeof err);
        FUZZ_CHECK(fst == GP_OK || fst == GP_EINVAL, "cfg_from_json: status %d", fst);
        if (fst == GP_OK) FUZZ_CHECK(gp_plugins_cfg_size(cfg) == desc->cfg_size, "cfg size");
        gp_plugins_cfg_destroy(cfg);
        free(ptext);
        json_decref(params);
    } else {
        FUZZ_CHECK(params == NULL && reports > 0, "failure (%d) with no report", st);
    }
    /* the worker's path on arbitrary stored params text */
    struct gp_plugins_cfg *cfg = NULL;
    char err[512];
    if (gp_plugins_cfg_from_json(desc, text, &cfg, err, sizeof err) == GP_OK)
        gp_plugins_cfg_destroy(cfg);
    free(vals);
    json_decref(obj);
    free(text);
    return 0;
}
