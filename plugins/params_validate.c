/*
 * params_validate.c: validation of parameter values against a stage's table, presets and
 * defaults, path resolution, and the canonical params object (gp_plugins_params_resolve).
 */
#include "plugins_int.h"

#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

const struct gp_param_spec *gp__param_find(const struct gp_stage_desc *desc, const char *name)
{
    for (const struct gp_param_spec *p = desc->params; p && p->name; p++)
        if (!strcmp(p->name, name)) return p;
    return NULL;
}

/* Calls fn for each '|'-separated choice; stops when fn returns nonzero. */
static int each_choice(const char *choices, int (*fn)(const char *w, size_t n, void *ctx),
                       void *ctx)
{
    const char *s = choices ? choices : "";
    while (*s) {
        const char *e = strchr(s, '|');
        size_t n = e ? (size_t)(e - s) : strlen(s);
        if (fn(s, n, ctx)) return 1;
        if (!e) break;
        s = e + 1;
    }
    return 0;
}

static int eq_choice(const char *w, size_t n, void *ctx)
{
    const char *word = ctx;
    return strlen(word) == n && !strncmp(word, w, n);
}

int gp__choice_ok(const char *choices, const char *word)
{
    return each_choice(choices, eq_choice, (void *)word);
}

struct nearest_ctx {
    const char *word;
    char *out;
    size_t size;
};

static int nearest_choice(const char *w, size_t n, void *vctx)
{
    struct nearest_ctx *c = vctx;
    char tmp[128];
    if (n >= sizeof tmp) return 0;
    memcpy(tmp, w, n);
    tmp[n] = 0;
    const char *cand = tmp;
    if (!c->out[0] && gp_plugins_nearest(c->word, &cand, 1)) gp__fmt(c->out, c->size, "%s", tmp);
    return 0;
}

void gp__choice_nearest(const char *choices, const char *word, char *out, size_t size)
{
    if (!size) return;
    out[0] = 0;
    struct nearest_ctx c = {word, out, size};
    each_choice(choices, nearest_choice, &c);
}

static void choices_list(const char *choices, char *buf, size_t size)
{
    /* "a|b|c" -> "'a', 'b', 'c'" */
    size_t o = 0;
    buf[0] = 0;
    for (const char *s = choices ? choices : ""; *s && o + 8 < size;) {
        const char *e = strchr(s, '|');
        size_t n = e ? (size_t)(e - s) : strlen(s);
        int w = snprintf(buf + o, size - o, "%s'%.*s'", o ? ", " : "", (int)n, s);
        if (w < 0) break;
        o += (size_t)w;
        if (!e) break;
        s = e + 1;
    }
}

static void num_text(double x, char *buf, size_t size)
{
    json_t *r = json_real(x);
    if (r)
        gp__value_text(r, buf, size);
    else
        gp__fmt(buf, size, "%g", x);
    json_decref(r);
}

void gp__range_text(const struct gp_param_spec *spec, char *buf, size_t size)
{
    char lo[40], hi[40], unit[48] = "";
    num_text(spec->min, lo, sizeof lo);
    num_text(spec->max, hi, sizeof hi);
    if (spec->unit && *spec->unit)
        gp__fmt(unit, sizeof unit, " %s", strcmp(spec->unit, "1") ? spec->unit : "(dimensionless)");
    int has_lo = isfinite(spec->min), has_hi = isfinite(spec->max);
    int lx = (spec->flags & GP_PARAM_MIN_EXCL) != 0, hx = (spec->flags & GP_PARAM_MAX_EXCL) != 0;
    if (has_lo && has_hi)
        gp__fmt(buf, size, "%c%s, %s%c%s", lx ? '(' : '[', lo, hi, hx ? ')' : ']', unit);
    else if (has_lo)
        gp__fmt(buf, size, "%s %s%s", lx ? ">" : ">=", lo, unit);
    else if (has_hi)
        gp__fmt(buf, size, "%s %s%s", hx ? "<" : "<=", hi, unit);
    else
        gp__fmt(buf, size, "any value%s", unit);
}

static int in_range(const struct gp_param_spec *spec, double x)
{
    if (spec->flags & GP_PARAM_MIN_EXCL ? !(x > spec->min) : !(x >= spec->min)) return 0;
    if (spec->flags & GP_PARAM_MAX_EXCL ? !(x < spec->max) : !(x <= spec->max)) return 0;
    return 1;
}

static const char *kind_of(const json_t *v)
{
    switch (json_typeof(v)) {
    case JSON_INTEGER:
        return "an integer";
    case JSON_REAL:
        return "a number with a fraction";
    case JSON_STRING:
        return "a string";
    case JSON_TRUE:
    case JSON_FALSE:
        return "a boolean";
    case JSON_NULL:
        return "null";
    case JSON_ARRAY:
        return "a list";
    case JSON_OBJECT:
        return "a mapping";
    }
    return "?";
}

json_t *gp__param_normalise(const struct gp_param_spec *spec, const json_t *v, char *msg,
                            size_t msg_size, char *hint, size_t hint_size)
{
    char vt[160], rt[120]; /* vt: the value as text, formatted only for a message */
    if (hint_size) hint[0] = 0;
    switch (spec->type) {
    case GP_PARAM_DOUBLE:
    case GP_PARAM_INT: {
        double x;
        json_t *out;
        if (spec->type == GP_PARAM_INT) {
            if (!json_is_integer(v)) {
                gp__value_text(v, vt, sizeof vt);
                gp__fmt(msg, msg_size, "parameter '%s' must be an integer, got %s (%s)", spec->name,
                        vt, kind_of(v));
                return NULL;
            }
            x = (double)json_integer_value(v);
            out = json_integer(json_integer_value(v));
        } else {
            if (!json_is_number(v)) {
                gp__value_text(v, vt, sizeof vt);
                gp__fmt(msg, msg_size, "parameter '%s' must be a number, got %s (%s)", spec->name,
                        vt, kind_of(v));
                if (json_is_string(v)) gp__fmt(hint, hint_size, "write the number without quotes");
                return NULL;
            }
            x = json_number_value(v);
            out = json_real(x);
        }
        if (!in_range(spec, x)) {
            gp__value_text(v, vt, sizeof vt);
            gp__range_text(spec, rt, sizeof rt);
            gp__fmt(msg, msg_size, "parameter '%s' is %s, out of range: allowed %s", spec->name, vt,
                    rt);
            json_decref(out);
            return NULL;
        }
        return out;
    }
    case GP_PARAM_BOOL:
        if (!json_is_boolean(v)) {
            gp__value_text(v, vt, sizeof vt);
            gp__fmt(msg, msg_size, "parameter '%s' must be true or false, got %s", spec->name, vt);
            return NULL;
        }
        return json_boolean(json_is_true(v));
    case GP_PARAM_STRING:
    case GP_PARAM_PATH:
        if (json_is_string(v)) return json_string(json_string_value(v));
        if (spec->type == GP_PARAM_STRING && (json_is_integer(v) || json_is_real(v))) {
            gp__value_text(v, vt, sizeof vt);
            return json_string(vt);
        }
        gp__fmt(msg, msg_size, "parameter '%s' must be a %s, got %s", spec->name,
                spec->type == GP_PARAM_PATH ? "path (a string)" : "string", kind_of(v));
        return NULL;
    case GP_PARAM_ENUM: {
        char word[160];
        if (json_is_string(v))
            gp__fmt(word, sizeof word, "%s", json_string_value(v));
        else if (json_is_integer(v) || json_is_real(v) || json_is_boolean(v))
            gp__value_text(v, word, sizeof word);
        else {
            gp__fmt(msg, msg_size, "parameter '%s' must be one of its choices, got %s", spec->name,
                    kind_of(v));
            return NULL;
        }
        if (!gp__choice_ok(spec->choices, word)) {
            char list[256], near[128];
            choices_list(spec->choices, list, sizeof list);
            gp__choice_nearest(spec->choices, word, near, sizeof near);
            if (near[0])
                gp__fmt(msg, msg_size,
                        "bad value '%s' for parameter '%s'; did you mean '%s'? (choices: %s)", word,
                        spec->name, near, list);
            else
                gp__fmt(msg, msg_size, "bad value '%s' for parameter '%s' (choices: %s)", word,
                        spec->name, list);
            return NULL;
        }
        return json_string(word);
    }
    case GP_PARAM_LIST: {
        json_t *out = json_array();
        if (!out) return NULL;
        if (json_is_number(v)) {
            json_t *one = json_array();
            json_array_append(one, (json_t *)v);
            json_decref(out);
            out = gp__param_normalise(spec, one, msg, msg_size, hint, hint_size);
            json_decref(one);
            return out;
        }
        if (!json_is_array(v)) {
            gp__fmt(msg, msg_size, "parameter '%s' must be a list of numbers, got %s", spec->name,
                    kind_of(v));
            json_decref(out);
            return NULL;
        }
        for (size_t i = 0; i < json_array_size(v); i++) {
            json_t *e = json_array_get(v, i);
            if (!json_is_number(e)) {
                gp__value_text(e, vt, sizeof vt);
                gp__fmt(msg, msg_size,
                        "parameter '%s' must be a list of numbers; element %zu is %s (%s)",
                        spec->name, i + 1, vt, kind_of(e));
                json_decref(out);
                return NULL;
            }
            double x = json_number_value(e);
            if (!in_range(spec, x)) {
                gp__value_text(e, vt, sizeof vt);
                gp__range_text(spec, rt, sizeof rt);
                gp__fmt(msg, msg_size,
                        "element %zu of parameter '%s' is %s, out of range: allowed %s", i + 1,
                        spec->name, vt, rt);
                json_decref(out);
                return NULL;
            }
            json_array_append_new(out, json_real(x));
        }
        return out;
    }
    }
    gp__fmt(msg, msg_size, "parameter '%s' has an unknown type %u", spec->name, spec->type);
    return NULL;
}

/* ------------------------------------------------------------------------------------------ */

json_t *gp_plugins_param_normalise(const struct gp_param_spec *spec, const json_t *value)
{
    char msg[512], hint[256];
    if (spec->type == GP_PARAM_PATH) return NULL;
    return gp__param_normalise(spec, value, msg, sizeof msg, hint, sizeof hint);
}

/* Lexically normalise an absolute path: collapse '//', '.', '..'. In place. */
static void normalise_path(char *p)
{
    char *out = p, *s = p;
    while (*s) {
        while (*s == '/') s++;
        if (!*s) break;
        char *e = strchr(s, '/');
        size_t n = e ? (size_t)(e - s) : strlen(s);
        if (n == 1 && s[0] == '.') {
        } else if (n == 2 && s[0] == '.' && s[1] == '.') {
            while (out > p && *--out != '/') {
            }
        } else {
            *out++ = '/';
            memmove(out, s, n);
            out += n;
        }
        s += n;
    }
    if (out == p) *out++ = '/';
    *out = 0;
}

static int path_inside(const char *path, const char *dir)
{
    size_t n = strlen(dir);
    while (n > 1 && dir[n - 1] == '/') n--;
    if (n == 1 && dir[0] == '/') return 1;
    return !strncmp(path, dir, n) && (path[n] == 0 || path[n] == '/');
}

/* Resolve a path value; returns a malloc'd absolute path or NULL with msg. */
static char *resolve_path(const struct gp_param_spec *spec, const char *value,
                          const struct gp_plugins_paths *paths, char *msg, size_t msg_size,
                          char *hint, size_t hint_size)
{
    const char *base = paths && paths->base_dir ? paths->base_dir : "/";
    size_t n = strlen(base) + strlen(value) + 2;
    char *abs = malloc(n);
    if (!abs) return NULL;
    if (value[0] == '/')
        snprintf(abs, n, "%s", value);
    else
        snprintf(abs, n, "%s/%s", base, value);
    normalise_path(abs);
    if (!(spec->flags & GP_PARAM_PATH_ESCAPE) && paths && paths->workspace) {
        char ws[PATH_MAX];
        snprintf(ws, sizeof ws, "%s", paths->workspace);
        normalise_path(ws);
        int ok = path_inside(abs, ws);
        char real[PATH_MAX], realws[PATH_MAX];
        if (ok && realpath(abs, real) && realpath(ws, realws)) ok = path_inside(real, realws);
        if (!ok) {
            gp__fmt(msg, msg_size, "path '%s' of parameter '%s' is outside the workspace '%s'",
                    value, spec->name, ws);
            gp__fmt(hint, hint_size,
                    "paths must stay inside the pipeline file's directory; copy or link the file "
                    "there");
            free(abs);
            return NULL;
        }
    }
    return abs;
}

static void report(const struct gp_plugins_sink *sink, struct gp_plugins_loc loc, const char *msg,
                   const char *hint)
{
    if (sink && sink->report) sink->report(sink->ctx, loc, msg, hint && *hint ? hint : NULL);
}

static const char *const *param_names(const struct gp_stage_desc *desc, size_t *n)
{
    size_t k = 0;
    for (const struct gp_param_spec *p = desc->params; p && p->name; p++) k++;
    const char **names = calloc(k + 1, sizeof *names);
    if (!names) return NULL;
    for (size_t i = 0; i < k; i++) names[i] = desc->params[i].name;
    *n = k;
    return names;
}

int gp_plugins_params_resolve(const struct gp_stage_desc *desc, const char *preset,
                              struct gp_plugins_loc preset_loc,
                              const struct gp_plugins_value *values, size_t n_values,
                              const struct gp_plugins_paths *paths, struct gp_plugins_loc stage_loc,
                              const struct gp_plugins_sink *sink, json_t **params_out)
{
    char msg[512], hint[256], full[640];
    int bad = 0;
    *params_out = NULL;
    json_t *vals = json_object(); /* name -> normalised value */
    if (!vals) return GP_ENOMEM;

    for (const struct gp_param_spec *p = desc->params; p && p->name; p++) {
        if (!p->default_value) continue;
        json_t *d = gp__spec_text_json(p, p->default_value);
        json_t *v = d ? gp__param_normalise(p, d, msg, sizeof msg, hint, sizeof hint) : NULL;
        json_decref(d);
        if (!v) {
            gp__fmt(full, sizeof full, "stage '%s': bad default of parameter '%s'", desc->name,
                    p->name);
            report(sink, stage_loc, full, NULL);
            bad = 1;
            continue;
        }
        json_object_set_new(vals, p->name, v);
    }

    if (preset) {
        const struct gp_preset *ps = NULL;
        for (const struct gp_preset *q = desc->presets; q && q->name; q++)
            if (!strcmp(q->name, preset)) ps = q;
        if (!ps) {
            const char *cands[64];
            size_t k = 0;
            char list[512] = "";
            size_t o = 0;
            for (const struct gp_preset *q = desc->presets; q && q->name && k < 64; q++) {
                cands[k++] = q->name;
                int w = snprintf(list + o, sizeof list - o, "%s'%s'", o ? ", " : "", q->name);
                if (w > 0 && (size_t)w < sizeof list - o) o += (size_t)w;
            }
            const char *near = gp_plugins_nearest(preset, cands, k);
            if (!k)
                gp__fmt(full, sizeof full, "stage '%s' has no presets, but preset '%s' is asked",
                        desc->name, preset);
            else if (near)
                gp__fmt(full, sizeof full, "unknown preset '%s' of stage '%s'; did you mean '%s'?",
                        preset, desc->name, near);
            else
                gp__fmt(full, sizeof full, "unknown preset '%s' of stage '%s' (presets: %s)",
                        preset, desc->name, list);
            report(sink, preset_loc, full, NULL);
            bad = 1;
        } else {
            for (const char *const *kv = ps->values; kv && *kv; kv++) {
                const char *eq = strchr(*kv, '=');
                char name[128];
                if (!eq || (size_t)(eq - *kv) >= sizeof name) continue;
                memcpy(name, *kv, (size_t)(eq - *kv));
                name[eq - *kv] = 0;
                const struct gp_param_spec *p = gp__param_find(desc, name);
                json_t *d = p ? gp__spec_text_json(p, eq + 1) : NULL;
                json_t *v =
                    d ? gp__param_normalise(p, d, msg, sizeof msg, hint, sizeof hint) : NULL;
                json_decref(d);
                if (!v) {
                    gp__fmt(full, sizeof full, "stage '%s': preset '%s' has a bad value '%s'",
                            desc->name, preset, *kv);
                    report(sink, preset_loc, full, NULL);
                    bad = 1;
                    continue;
                }
                json_object_set_new(vals, name, v);
            }
        }
    }

    size_t n_names = 0;
    const char *const *names = param_names(desc, &n_names);
    for (size_t i = 0; i < n_values; i++) {
        const struct gp_plugins_value *uv = &values[i];
        const struct gp_param_spec *p = gp__param_find(desc, uv->name);
        if (!p) {
            const char *near = names ? gp_plugins_nearest(uv->name, names, n_names) : NULL;
            hint[0] = 0;
            for (const struct gp_port_spec *q = desc->ports; q && q->name; q++)
                if (!strcmp(q->name, uv->name))
                    gp__fmt(hint, sizeof hint, "'%s' is %s port; connect it under needs:", q->name,
                            q->dir == GP_PORT_IN ? "an input" : "an output");
            if (near)
                gp__fmt(full, sizeof full,
                        "unknown parameter '%s' of stage '%s'; did you mean '%s'?", uv->name,
                        desc->name, near);
            else
                gp__fmt(full, sizeof full, "unknown parameter '%s' of stage '%s'", uv->name,
                        desc->name);
            if (!hint[0] && !near)
                gp__fmt(hint, sizeof hint, "`granpipe describe %s` lists its parameters",
                        desc->name);
            report(sink, uv->key_loc, full, hint);
            bad = 1;
            continue;
        }
        json_t *v = gp__param_normalise(p, uv->value, msg, sizeof msg, hint, sizeof hint);
        if (!v) {
            gp__fmt(full, sizeof full, "%s (stage '%s')", msg, desc->name);
            report(sink, uv->value_loc, full, hint);
            bad = 1;
            continue;
        }
        if (p->type == GP_PARAM_PATH && json_string_value(v)[0]) {
            char *abs =
                resolve_path(p, json_string_value(v), paths, msg, sizeof msg, hint, sizeof hint);
            json_decref(v);
            if (!abs) {
                report(sink, uv->value_loc, msg, hint);
                bad = 1;
                continue;
            }
            v = json_string(abs);
            free(abs);
        }
        json_object_set_new(vals, p->name, v);
    }
    free((void *)names);

    json_t *out = json_object();
    for (const struct gp_param_spec *p = desc->params; out && p && p->name; p++) {
        json_t *v = json_object_get(vals, p->name);
        if (!v) {
            gp__fmt(full, sizeof full, "missing required parameter '%s' of stage '%s'", p->name,
                    desc->name);
            gp__fmt(hint, sizeof hint, "add `%s: <%s>` under with: (%s)", p->name,
                    gp_plugins_type_name(p->type), p->description ? p->description : "");
            report(sink, stage_loc, full, hint);
            bad = 1;
            continue;
        }
        if (p->type == GP_PARAM_PATH && json_string_value(v)[0] && json_string_value(v)[0] != '/') {
            /* a default or preset path: resolve it too */
            char *abs =
                resolve_path(p, json_string_value(v), paths, msg, sizeof msg, hint, sizeof hint);
            if (!abs) {
                report(sink, stage_loc, msg, hint);
                bad = 1;
                continue;
            }
            v = json_string(abs);
            free(abs);
        } else {
            json_incref(v);
        }
        /* {type, value, hashed}, built directly (json_pack parses its format on every call) */
        json_t *entry = json_object();
        int fail = json_object_set_new(entry, "value", v); /* steals v, also on failure */
        fail |= json_object_set_new(entry, "type", json_string(gp_plugins_type_name(p->type)));
        fail |= json_object_set_new(entry, "hashed", json_boolean(!(p->flags & GP_PARAM_RESOURCE)));
        if (fail || json_object_set_new(out, p->name, entry)) { /* the last steals entry */
            if (fail) json_decref(entry);
            bad = 1;
        }
    }
    json_decref(vals);
    if (bad || !out) {
        json_decref(out);
        return GP_EINVAL;
    }
    *params_out = out;
    return GP_OK;
}
