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

/* gp__param_normalise's steps, one per parameter type: each returns the normalised value (a new
 * reference) or NULL with msg (and maybe hint) set. vt: the value as text, only for a message. */
static json_t *normalise_number(const struct gp_param_spec *spec, const json_t *v, char *msg,
                                size_t msg_size, char *hint, size_t hint_size)
{
    char vt[160], rt[120];
    double x;
    json_t *out;
    if (spec->type == GP_PARAM_INT) {
        if (!json_is_integer(v)) {
            gp__value_text(v, vt, sizeof vt);
            gp__fmt(msg, msg_size, "parameter '%s' must be an integer, got %s (%s)", spec->name, vt,
                    kind_of(v));
            return NULL;
        }
        x = (double)json_integer_value(v);
        out = json_integer(json_integer_value(v));
    } else {
        if (!json_is_number(v)) {
            gp__value_text(v, vt, sizeof vt);
            gp__fmt(msg, msg_size, "parameter '%s' must be a number, got %s (%s)", spec->name, vt,
                    kind_of(v));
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

static json_t *normalise_bool(const struct gp_param_spec *spec, const json_t *v, char *msg,
                              size_t msg_size)
{
    if (!json_is_boolean(v)) {
        char vt[160];
        gp__value_text(v, vt, sizeof vt);
        gp__fmt(msg, msg_size, "parameter '%s' must be true or false, got %s", spec->name, vt);
        return NULL;
    }
    return json_boolean(json_is_true(v));
}

/* STRING and PATH: a string; a STRING also takes a number as its text. */
static json_t *normalise_text(const struct gp_param_spec *spec, const json_t *v, char *msg,
                              size_t msg_size)
{
    if (json_is_string(v)) return json_string(json_string_value(v));
    if (spec->type == GP_PARAM_STRING && (json_is_integer(v) || json_is_real(v))) {
        char vt[160];
        gp__value_text(v, vt, sizeof vt);
        return json_string(vt);
    }
    gp__fmt(msg, msg_size, "parameter '%s' must be a %s, got %s", spec->name,
            spec->type == GP_PARAM_PATH ? "path (a string)" : "string", kind_of(v));
    return NULL;
}

static json_t *normalise_enum(const struct gp_param_spec *spec, const json_t *v, char *msg,
                              size_t msg_size)
{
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

/* LIST: a sequence of numbers in range, or one number as a list of one. */
static json_t *normalise_list(const struct gp_param_spec *spec, const json_t *v, char *msg,
                              size_t msg_size, char *hint, size_t hint_size)
{
    char vt[160], rt[120];
    json_t *out = json_array();
    if (!out) return NULL;
    if (json_is_number(v)) {
        json_t *one = json_array();
        json_array_append(one, (json_t *)v);
        json_decref(out);
        out = normalise_list(spec, one, msg, msg_size, hint, hint_size);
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
                    "parameter '%s' must be a list of numbers; element %zu is %s (%s)", spec->name,
                    i + 1, vt, kind_of(e));
            json_decref(out);
            return NULL;
        }
        double x = json_number_value(e);
        if (!in_range(spec, x)) {
            gp__value_text(e, vt, sizeof vt);
            gp__range_text(spec, rt, sizeof rt);
            gp__fmt(msg, msg_size, "element %zu of parameter '%s' is %s, out of range: allowed %s",
                    i + 1, spec->name, vt, rt);
            json_decref(out);
            return NULL;
        }
        json_array_append_new(out, json_real(x));
    }
    return out;
}

json_t *gp__param_normalise(const struct gp_param_spec *spec, const json_t *v, char *msg,
                            size_t msg_size, char *hint, size_t hint_size)
{
    if (hint_size) hint[0] = 0;
    switch (spec->type) {
    case GP_PARAM_DOUBLE:
    case GP_PARAM_INT:
        return normalise_number(spec, v, msg, msg_size, hint, hint_size);
    case GP_PARAM_BOOL:
        return normalise_bool(spec, v, msg, msg_size);
    case GP_PARAM_STRING:
    case GP_PARAM_PATH:
        return normalise_text(spec, v, msg, msg_size);
    case GP_PARAM_ENUM:
        return normalise_enum(spec, v, msg, msg_size);
    case GP_PARAM_LIST:
        return normalise_list(spec, v, msg, msg_size, hint, hint_size);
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

/* State of one gp_plugins_params_resolve call, shared by its steps. vals: name -> normalised
 * value, filled by the defaults, then the preset, then the user's values; bad: a problem was
 * reported. msg/hint/full: message buffers. */
struct resolve {
    const struct gp_stage_desc *desc;
    const struct gp_plugins_paths *paths;
    const struct gp_plugins_sink *sink;
    json_t *vals;
    int bad;
    char msg[512], hint[256], full[640];
};

static void resolve_report(struct resolve *r, struct gp_plugins_loc loc, const char *msg,
                           const char *hint)
{
    report(r->sink, loc, msg, hint);
    r->bad = 1;
}

/* Step 1: every parameter's default. */
static void resolve_defaults(struct resolve *r, struct gp_plugins_loc stage_loc)
{
    for (const struct gp_param_spec *p = r->desc->params; p && p->name; p++) {
        if (!p->default_value) continue;
        json_t *d = gp__spec_text_json(p, p->default_value);
        json_t *v =
            d ? gp__param_normalise(p, d, r->msg, sizeof r->msg, r->hint, sizeof r->hint) : NULL;
        json_decref(d);
        if (!v) {
            gp__fmt(r->full, sizeof r->full, "stage '%s': bad default of parameter '%s'",
                    r->desc->name, p->name);
            resolve_report(r, stage_loc, r->full, NULL);
            continue;
        }
        json_object_set_new(r->vals, p->name, v);
    }
}

/* A preset the stage does not have: say so, with the nearest name or the list. */
static void report_unknown_preset(struct resolve *r, const char *preset,
                                  struct gp_plugins_loc preset_loc)
{
    const char *cands[64];
    size_t k = 0;
    char list[512] = "";
    size_t o = 0;
    for (const struct gp_preset *q = r->desc->presets; q && q->name && k < 64; q++) {
        cands[k++] = q->name;
        int w = snprintf(list + o, sizeof list - o, "%s'%s'", o ? ", " : "", q->name);
        if (w > 0 && (size_t)w < sizeof list - o) o += (size_t)w;
    }
    const char *near = gp_plugins_nearest(preset, cands, k);
    if (!k)
        gp__fmt(r->full, sizeof r->full, "stage '%s' has no presets, but preset '%s' is asked",
                r->desc->name, preset);
    else if (near)
        gp__fmt(r->full, sizeof r->full, "unknown preset '%s' of stage '%s'; did you mean '%s'?",
                preset, r->desc->name, near);
    else
        gp__fmt(r->full, sizeof r->full, "unknown preset '%s' of stage '%s' (presets: %s)", preset,
                r->desc->name, list);
    resolve_report(r, preset_loc, r->full, NULL);
}

/* Step 2: the preset's "name=value" entries over the defaults. */
static void resolve_preset(struct resolve *r, const char *preset, struct gp_plugins_loc preset_loc)
{
    const struct gp_preset *ps = NULL;
    for (const struct gp_preset *q = r->desc->presets; q && q->name; q++)
        if (!strcmp(q->name, preset)) ps = q;
    if (!ps) {
        report_unknown_preset(r, preset, preset_loc);
        return;
    }
    for (const char *const *kv = ps->values; kv && *kv; kv++) {
        const char *eq = strchr(*kv, '=');
        char name[128];
        if (!eq || (size_t)(eq - *kv) >= sizeof name) continue;
        memcpy(name, *kv, (size_t)(eq - *kv));
        name[eq - *kv] = 0;
        const struct gp_param_spec *p = gp__param_find(r->desc, name);
        json_t *d = p ? gp__spec_text_json(p, eq + 1) : NULL;
        json_t *v =
            d ? gp__param_normalise(p, d, r->msg, sizeof r->msg, r->hint, sizeof r->hint) : NULL;
        json_decref(d);
        if (!v) {
            gp__fmt(r->full, sizeof r->full, "stage '%s': preset '%s' has a bad value '%s'",
                    r->desc->name, preset, *kv);
            resolve_report(r, preset_loc, r->full, NULL);
            continue;
        }
        json_object_set_new(r->vals, name, v);
    }
}

/* A value whose name is no parameter: the nearest name, or that it is a port, or where to look. */
static void report_unknown_param(struct resolve *r, const struct gp_plugins_value *uv,
                                 const char *const *names, size_t n_names)
{
    const char *near = names ? gp_plugins_nearest(uv->name, names, n_names) : NULL;
    r->hint[0] = 0;
    for (const struct gp_port_spec *q = r->desc->ports; q && q->name; q++)
        if (!strcmp(q->name, uv->name))
            gp__fmt(r->hint, sizeof r->hint, "'%s' is %s port; connect it under needs:", q->name,
                    q->dir == GP_PORT_IN ? "an input" : "an output");
    if (near)
        gp__fmt(r->full, sizeof r->full, "unknown parameter '%s' of stage '%s'; did you mean '%s'?",
                uv->name, r->desc->name, near);
    else
        gp__fmt(r->full, sizeof r->full, "unknown parameter '%s' of stage '%s'", uv->name,
                r->desc->name);
    if (!r->hint[0] && !near)
        gp__fmt(r->hint, sizeof r->hint, "`granpipe describe %s` lists its parameters",
                r->desc->name);
    resolve_report(r, uv->key_loc, r->full, r->hint);
}

/* Step 3: the user's values over the preset, each normalised (PATH made absolute). */
static void resolve_values(struct resolve *r, const struct gp_plugins_value *values,
                           size_t n_values)
{
    size_t n_names = 0;
    const char *const *names = param_names(r->desc, &n_names);
    for (size_t i = 0; i < n_values; i++) {
        const struct gp_plugins_value *uv = &values[i];
        const struct gp_param_spec *p = gp__param_find(r->desc, uv->name);
        if (!p) {
            report_unknown_param(r, uv, names, n_names);
            continue;
        }
        json_t *v =
            gp__param_normalise(p, uv->value, r->msg, sizeof r->msg, r->hint, sizeof r->hint);
        if (!v) {
            gp__fmt(r->full, sizeof r->full, "%s (stage '%s')", r->msg, r->desc->name);
            resolve_report(r, uv->value_loc, r->full, r->hint);
            continue;
        }
        if (p->type == GP_PARAM_PATH && json_string_value(v)[0]) {
            char *abs = resolve_path(p, json_string_value(v), r->paths, r->msg, sizeof r->msg,
                                     r->hint, sizeof r->hint);
            json_decref(v);
            if (!abs) {
                resolve_report(r, uv->value_loc, r->msg, r->hint);
                continue;
            }
            v = json_string(abs);
            free(abs);
        }
        json_object_set_new(r->vals, p->name, v);
    }
    free((void *)names);
}

/* Step 4: the canonical params object, one {type, value, hashed} entry per parameter of the
 * table; a missing required one is reported, a relative default or preset path resolved. */
static json_t *resolve_canonical(struct resolve *r, struct gp_plugins_loc stage_loc)
{
    json_t *out = json_object();
    for (const struct gp_param_spec *p = r->desc->params; out && p && p->name; p++) {
        json_t *v = json_object_get(r->vals, p->name);
        if (!v) {
            gp__fmt(r->full, sizeof r->full, "missing required parameter '%s' of stage '%s'",
                    p->name, r->desc->name);
            gp__fmt(r->hint, sizeof r->hint, "add `%s: <%s>` under with: (%s)", p->name,
                    gp_plugins_type_name(p->type), p->description ? p->description : "");
            resolve_report(r, stage_loc, r->full, r->hint);
            continue;
        }
        if (p->type == GP_PARAM_PATH && json_string_value(v)[0] && json_string_value(v)[0] != '/') {
            /* a default or preset path: resolve it too */
            char *abs = resolve_path(p, json_string_value(v), r->paths, r->msg, sizeof r->msg,
                                     r->hint, sizeof r->hint);
            if (!abs) {
                resolve_report(r, stage_loc, r->msg, r->hint);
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
            r->bad = 1;
        }
    }
    return out;
}

enum gp_status gp_plugins_params_resolve(const struct gp_stage_desc *desc, const char *preset,
                                         struct gp_plugins_loc preset_loc,
                                         const struct gp_plugins_value *values, size_t n_values,
                                         const struct gp_plugins_paths *paths,
                                         struct gp_plugins_loc stage_loc,
                                         const struct gp_plugins_sink *sink, json_t **params_out)
{
    *params_out = NULL;
    struct resolve r = {.desc = desc, .paths = paths, .sink = sink, .vals = json_object()};
    if (!r.vals) return GP_ENOMEM;
    resolve_defaults(&r, stage_loc);
    if (preset) resolve_preset(&r, preset, preset_loc);
    resolve_values(&r, values, n_values);
    json_t *out = resolve_canonical(&r, stage_loc);
    json_decref(r.vals);
    if (r.bad || !out) {
        json_decref(out);
        return GP_EINVAL;
    }
    *params_out = out;
    return GP_OK;
}
