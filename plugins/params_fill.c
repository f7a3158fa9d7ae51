/*
 * params_fill.c: fills a stage's config struct (cfg_size bytes, values at the declared offsets)
 * from canonical params, for the planner and for `granpipe worker` alike, so both see the same
 * bytes. Strings and lists point into memory owned by the struct gp_plugins_cfg.
 */
#include "plugins_int.h"

#include <stdlib.h>
#include <string.h>

struct gp_plugins_cfg {
    void *data;
    size_t size;
    void **blocks; /* owned strings and arrays */
    size_t n_blocks;
};

static void *own(struct gp_plugins_cfg *c, void *p)
{
    if (!p) return NULL;
    void **b = realloc(c->blocks, (c->n_blocks + 1) * sizeof *b);
    if (!b) {
        free(p);
        return NULL;
    }
    c->blocks = b;
    b[c->n_blocks++] = p;
    return p;
}

void gp_plugins_cfg_destroy(struct gp_plugins_cfg *cfg)
{
    if (!cfg) return;
    for (size_t i = 0; i < cfg->n_blocks; i++) free(cfg->blocks[i]);
    free(cfg->blocks);
    free(cfg->data);
    free(cfg);
}

const void *gp_plugins_cfg_data(const struct gp_plugins_cfg *cfg)
{
    return cfg->data;
}

size_t gp_plugins_cfg_size(const struct gp_plugins_cfg *cfg)
{
    return cfg->size;
}

enum gp_status gp_plugins_cfg_fill(const struct gp_stage_desc *desc, const json_t *params,
                                   struct gp_plugins_cfg **out, char *err, size_t err_size)
{
    *out = NULL;
    if (!json_is_object(params)) {
        gp__fmt(err, err_size, "params of stage '%s' are not a JSON object", desc->name);
        return GP_EINVAL;
    }
    struct gp_plugins_cfg *c = calloc(1, sizeof *c);
    if (!c) return GP_ENOMEM;
    c->size = desc->cfg_size;
    c->data = calloc(1, desc->cfg_size ? desc->cfg_size : 1);
    if (!c->data) {
        free(c);
        return GP_ENOMEM;
    }
    char *base = c->data;
    for (const struct gp_param_spec *p = desc->params; p && p->name; p++) {
        json_t *entry = json_object_get(params, p->name);
        json_t *v = json_is_object(entry) ? json_object_get(entry, "value") : NULL;
        if (!v) {
            gp__fmt(err, err_size, "params of stage '%s' have no value for '%s'", desc->name,
                    p->name);
            goto bad;
        }
        if (p->offset + gp__field_size(p->type) > desc->cfg_size) {
            gp__fmt(err, err_size, "parameter '%s' of stage '%s' lies outside cfg_size", p->name,
                    desc->name);
            goto bad;
        }
        char *at = base + p->offset;
        int ok = 1;
        switch (p->type) {
        case GP_PARAM_DOUBLE: {
            ok = json_is_number(v);
            double x = json_number_value(v);
            memcpy(at, &x, sizeof x);
            break;
        }
        case GP_PARAM_INT: {
            ok = json_is_integer(v);
            int64_t x = (int64_t)json_integer_value(v);
            memcpy(at, &x, sizeof x);
            break;
        }
        case GP_PARAM_BOOL: {
            ok = json_is_boolean(v);
            int x = json_is_true(v);
            memcpy(at, &x, sizeof x);
            break;
        }
        case GP_PARAM_STRING:
        case GP_PARAM_ENUM:
        case GP_PARAM_PATH: {
            ok = json_is_string(v);
            if (!ok) break;
            if (p->type == GP_PARAM_ENUM && !gp__choice_ok(p->choices, json_string_value(v))) {
                gp__fmt(err, err_size, "value '%s' of parameter '%s' of stage '%s' is not a choice",
                        json_string_value(v), p->name, desc->name);
                goto bad;
            }
            const char *s = own(c, strdup(json_string_value(v)));
            if (!s) goto nomem;
            memcpy(at, &s, sizeof s);
            break;
        }
        case GP_PARAM_LIST: {
            ok = json_is_array(v);
            if (!ok) break;
            size_t n = json_array_size(v);
            double *a = own(c, calloc(n ? n : 1, sizeof *a));
            if (!a) goto nomem;
            for (size_t i = 0; i < n; i++) {
                if (!json_is_number(json_array_get(v, i))) ok = 0;
                a[i] = json_number_value(json_array_get(v, i));
            }
            struct gp_double_list l = {a, n};
            memcpy(at, &l, sizeof l);
            break;
        }
        default:
            ok = 0;
        }
        if (!ok) {
            gp__fmt(err, err_size, "value of parameter '%s' of stage '%s' is not a %s", p->name,
                    desc->name, gp_plugins_type_name(p->type));
            goto bad;
        }
    }
    *out = c;
    return GP_OK;
nomem:
    gp_plugins_cfg_destroy(c);
    gp__fmt(err, err_size, "out of memory");
    return GP_ENOMEM;
bad:
    gp_plugins_cfg_destroy(c);
    return GP_EINVAL;
}

enum gp_status gp_plugins_cfg_set(struct gp_plugins_cfg *cfg, const struct gp_param_spec *spec,
                                  const json_t *v)
{
    if (spec->offset + gp__field_size(spec->type) > cfg->size) return GP_EINVAL;
    char *at = (char *)cfg->data + spec->offset;
    switch (spec->type) {
    case GP_PARAM_DOUBLE: {
        if (!json_is_number(v)) return GP_EINVAL;
        double x = json_number_value(v);
        memcpy(at, &x, sizeof x);
        return GP_OK;
    }
    case GP_PARAM_INT: {
        if (!json_is_integer(v)) return GP_EINVAL;
        int64_t x = (int64_t)json_integer_value(v);
        memcpy(at, &x, sizeof x);
        return GP_OK;
    }
    case GP_PARAM_BOOL: {
        if (!json_is_boolean(v)) return GP_EINVAL;
        int x = json_is_true(v);
        memcpy(at, &x, sizeof x);
        return GP_OK;
    }
    case GP_PARAM_STRING:
    case GP_PARAM_ENUM: {
        if (!json_is_string(v)) return GP_EINVAL;
        if (spec->type == GP_PARAM_ENUM && !gp__choice_ok(spec->choices, json_string_value(v)))
            return GP_EINVAL;
        const char *s = json_string_value(v);
        memcpy(at, &s, sizeof s);
        return GP_OK;
    }
    default:
        return GP_EINVAL;
    }
}

enum gp_status gp_plugins_cfg_check(const struct gp_stage_desc *desc,
                                    const struct gp_plugins_cfg *cfg, char *msg, size_t msg_size)
{
    if (msg_size) msg[0] = 0;
    if (!desc->check) return GP_OK;
    char buf[512] = "";
    int st = desc->check(cfg->data, buf, sizeof buf);
    buf[sizeof buf - 1] = 0;
    if (st != GP_OK)
        gp__fmt(msg, msg_size, "%s", buf[0] ? buf : "the stage's check() refused its parameters");
    return (enum gp_status)st; /* check() returns a status of stage.h */
}

enum gp_status gp_plugins_cfg_from_json(const struct gp_stage_desc *desc, const char *params_json,
                                        struct gp_plugins_cfg **out, char *err, size_t err_size)
{
    *out = NULL;
    json_error_t je;
    json_t *params = json_loads(params_json, 0, &je);
    if (!params) {
        gp__fmt(err, err_size, "params of stage '%s' are not valid JSON: %s (at %d:%d)", desc->name,
                je.text, je.line, je.column);
        return GP_EINVAL;
    }
    enum gp_status st = gp_plugins_cfg_fill(desc, params, out, err, err_size);
    json_decref(params);
    if (st != GP_OK) return st;
    char msg[512];
    st = gp_plugins_cfg_check(desc, *out, msg, sizeof msg);
    if (st != GP_OK) {
        gp__fmt(err, err_size, "stage '%s': %s", desc->name, msg);
        gp_plugins_cfg_destroy(*out);
        *out = NULL;
        return GP_EINVAL;
    }
    return GP_OK;
}
