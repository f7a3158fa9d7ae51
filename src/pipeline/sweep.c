/*
 * sweep.c: sweep variables (lists, {from, to, step} ranges, scalars), zip length checks, ${var}
 * references in `with` values and their substitution at a sweep point.
 */
#include "pipeline_int.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define GP__MAX_RANGE 1000000

const char *gp__value_label(struct gp__arena *a, const json_t *v)
{
    char buf[64];
    switch (json_typeof(v)) {
    case JSON_INTEGER:
        return gp__sprintf(a, "%" JSON_INTEGER_FORMAT, json_integer_value(v));
    case JSON_REAL: {
        double x = json_real_value(v);
        for (int p = 1; p <= 17; p++) {
            snprintf(buf, sizeof buf, "%.*g", p, x);
            if (strtod(buf, NULL) == x) break;
        }
        return gp__strdup(a, buf);
    }
    case JSON_STRING:
        return gp__strdup(a, json_string_value(v));
    case JSON_TRUE:
        return "true";
    case JSON_FALSE:
        return "false";
    default:
        return "null";
    }
}

static int add_value(struct gp__spec *s, struct gp__svar *v, json_t *j, const struct gp__ynode *at)
{
    if (!j) return 0;
    json_array_append_new(s->owned, j);
    struct gp__svalue *x = &v->values[v->n++];
    x->json = j;
    x->text = gp__value_label(s->arena, j);
    x->src = at->src, x->line = at->line, x->col = at->col;
    return 1;
}

static int parse_range(struct gp__spec *s, struct gp__svar *v, const struct gp__ynode *def)
{
    static const char *const keys[] = {"from", "to", "step"};
    const struct gp__ynode *k[3] = {NULL, NULL, NULL};
    json_t *j[3] = {NULL, NULL, NULL};
    int ok = 1;
    for (size_t i = 0; i < def->n; i++) {
        size_t w;
        for (w = 0; w < 3; w++)
            if (!strcmp(def->keys[i]->text, keys[w])) break;
        if (w == 3) {
            const char *near = gp_plugins_nearest(def->keys[i]->text, keys, 3);
            if (near)
                gp__errn(s, def->keys[i], "a range is {from: A, to: B, step: C}",
                         "unknown key '%s' in the range of sweep variable '%s'; did you mean "
                         "'%s'?",
                         def->keys[i]->text, v->name, near);
            else
                gp__errn(s, def->keys[i], "a range is {from: A, to: B, step: C}",
                         "unknown key '%s' in the range of sweep variable '%s'", def->keys[i]->text,
                         v->name);
            ok = 0;
            continue;
        }
        k[w] = def->vals[i];
        j[w] = k[w]->kind == GP__Y_SCALAR ? gp__yscalar_json(k[w]) : NULL;
        if (!json_is_number(j[w])) {
            gp__errn(s, k[w], NULL, "'%s' of the range of sweep variable '%s' must be a number",
                     keys[w], v->name);
            ok = 0;
        }
    }
    for (int w = 0; w < 3 && ok; w++)
        if (!k[w]) {
            gp__errn(s, def, "a range is {from: A, to: B, step: C}, the end included",
                     "the range of sweep variable '%s' has no '%s'", v->name, keys[w]);
            ok = 0;
        }
    size_t n = 0;
    double from = 0, to = 0, step = 0;
    if (ok) {
        from = json_number_value(j[0]), to = json_number_value(j[1]);
        step = json_number_value(j[2]);
        if (!(step > 0)) {
            gp__errn(s, k[2], "ranges count up from `from` to `to` in steps > 0",
                     "the step of the range of sweep variable '%s' must be positive, got %s",
                     v->name, k[2]->text);
            ok = 0;
        } else if (from > to) {
            gp__errn(s, k[1], "ranges count up: swap from and to",
                     "the range of sweep variable '%s' goes the wrong way: from %s is above to %s",
                     v->name, k[0]->text, k[1]->text);
            ok = 0;
        } else {
            double q = (to - from) / step;
            if (q > GP__MAX_RANGE) {
                gp__errn(s, def, NULL, "the range of sweep variable '%s' has more than %d values",
                         v->name, GP__MAX_RANGE);
                ok = 0;
            } else {
                n = (size_t)floor(q + 1e-9 * (q > 1 ? q : 1)) + 1;
            }
        }
    }
    int ints = ok && json_is_integer(j[0]) && json_is_integer(j[1]) && json_is_integer(j[2]);
    for (int w = 0; w < 3; w++) json_decref(j[w]);
    if (!ok) return 0;
    v->values = gp__alloc(s->arena, n * sizeof *v->values);
    for (size_t i = 0; i < n; i++) {
        json_t *x;
        if (ints) {
            x = json_integer((json_int_t)(from + (double)i * step));
        } else {
            /* from + i*step, rounded to 15 significant digits: 0.1, 0.3, 0.5, not
             * 0.30000000000000004 */
            char t[40];
            snprintf(t, sizeof t, "%.15g", from + (double)i * step);
            x = json_real(strtod(t, NULL));
        }
        add_value(s, v, x, k[0]);
    }
    return 1;
}

/* Values are equal when json_equal says so or when both are numbers of the same value (1 and
 * 1.0); the hash agrees: numbers hash their double value, -0 as 0. */
struct value_probe {
    const struct gp__svar *v;
    const json_t *j;
};

static int value_eq(void *ctx, size_t idx)
{
    const struct value_probe *p = ctx;
    const json_t *a = p->v->values[idx].json;
    return json_equal(a, p->j) || (json_is_number(a) && json_is_number(p->j) &&
                                   json_number_value(a) == json_number_value(p->j));
}

static uint64_t value_hash(const json_t *j)
{
    if (json_is_number(j)) {
        double x = json_number_value(j);
        if (x == 0) x = 0; /* -0.0 */
        return gp__hash_bytes(0, &x, sizeof x);
    }
    if (json_is_string(j)) return gp__hash_bytes(0, json_string_value(j), json_string_length(j));
    int t = json_is_object(j) || json_is_array(j) ? JSON_OBJECT : (int)json_typeof(j);
    return gp__hash_bytes(0, &t, sizeof t);
}

int gp__sweep_var_parse(struct gp__spec *s, struct gp__svar *v, const struct gp__ynode *def)
{
    switch (def->kind) {
    case GP__Y_SCALAR:
        v->is_scalar = 1;
        v->values = gp__alloc(s->arena, sizeof *v->values);
        if (def->plain && !def->len) {
            gp__errn(s, def,
                     "give a list `[1, 2]`, a range `{from: 0, to: 1, step: 0.5}` or a "
                     "value",
                     "sweep variable '%s' has no value", v->name);
            return 0;
        }
        return add_value(s, v, gp__yscalar_json(def), def);
    case GP__Y_SEQ:
        if (!def->n) {
            gp__errn(s, def, "give at least one value, or remove the variable",
                     "sweep variable '%s' has an empty list of values", v->name);
            return 0;
        }
        v->values = gp__alloc(s->arena, def->n * sizeof *v->values);
        if (!v->values) {
            gp__errn(s, def, NULL, "out of memory");
            return 0;
        }
        struct gp__hset seen = {0}; /* indices of the values so far */
        for (size_t i = 0; i < def->n; i++) {
            const struct gp__ynode *e = def->vals[i];
            if (e->kind != GP__Y_SCALAR) {
                gp__errn(s, e, NULL, "values of sweep variable '%s' must be scalars, not %s",
                         v->name, gp__ykind_name(e));
                gp__hset_free(&seen);
                return 0;
            }
            json_t *j = gp__yscalar_json(e);
            struct value_probe probe = {v, j};
            uint64_t h = value_hash(j);
            if (j && gp__hset_find(&seen, h, value_eq, &probe) != (size_t)-1) {
                gp__errn(s, e, "each value of a sweep variable must be distinct",
                         "sweep variable '%s' has the value '%s' twice", v->name, e->text);
                json_decref(j);
                gp__hset_free(&seen);
                return 0;
            }
            if (!j || !gp__hset_put(&seen, h, v->n)) {
                json_decref(j);
                gp__hset_free(&seen);
                gp__errn(s, e, NULL, "out of memory");
                return 0;
            }
            add_value(s, v, j, e);
        }
        gp__hset_free(&seen);
        return 1;
    case GP__Y_MAP:
        return parse_range(s, v, def);
    }
    return 0;
}

size_t gp__sweep_zip_len(struct gp__spec *s)
{
    size_t len = 0, first = (size_t)-1;
    for (size_t i = 0; i < s->n_vars; i++) {
        struct gp__svar *v = &s->vars[i];
        if (v->is_scalar || v->bad) continue;
        if (first == (size_t)-1) {
            first = i;
            len = v->n;
        } else if (v->n != len) {
            gp__err(s, v->src, v->line, v->col,
                    "in zip mode the i-th values of all lists go together; give every list the "
                    "same length (a single value may be a plain scalar)",
                    "zip sweep: '%s' has %zu values but '%s' has %zu", v->name, v->n,
                    s->vars[first].name, len);
            return 0;
        }
    }
    return first == (size_t)-1 ? 1 : len;
}

/* ${name} occurrences in one scalar: calls fn for each. */
static void scan_refs(struct gp__spec *s, struct gp__node *n, const struct gp__ynode *v)
{
    if (v->kind != GP__Y_SCALAR) {
        for (size_t i = 0; i < v->n; i++) scan_refs(s, n, v->vals[i]);
        return;
    }
    const char *t = v->text, *p = t;
    while ((p = strstr(p, "${"))) {
        const char *e = strchr(p, '}');
        int col = v->col + (int)(p - t) + (v->plain ? 0 : 1);
        if (!e) {
            gp__err(s, v->src, v->line, col, "write ${name}", "unterminated '${' in '%s'", t);
            n->ok = 0;
            return;
        }
        char name[128];
        snprintf(name, sizeof name, "%.*s", (int)(e - p - 2), p + 2);
        size_t k = gp__var_index(s, name);
        if (k == (size_t)-1) {
            const char **cands = gp__alloc(s->arena, (s->n_vars + 1) * sizeof *cands);
            for (size_t i = 0; i < s->n_vars; i++) cands[i] = s->vars[i].name;
            const char *near = gp_plugins_nearest(name, cands, s->n_vars);
            if (near)
                gp__err(s, v->src, v->line, col, NULL,
                        "undefined variable '${%s}'; did you mean '${%s}'?", name, near);
            else
                gp__err(s, v->src, v->line, col,
                        s->n_vars ? "variables are defined under `sweep:`"
                                  : "define it under `sweep:` first",
                        "undefined variable '${%s}'", name);
            n->ok = 0;
        } else {
            n->refs[k] = 1;
        }
        p = e + 1;
    }
}

void gp__sweep_refs(struct gp__spec *s, struct gp__node *n)
{
    if (n->with) scan_refs(s, n, n->with);
}

void gp__sweep_unused(struct gp__spec *s)
{
    unsigned char *used = gp__alloc(s->arena, s->n_vars + 1);
    if (!used) return;
    for (size_t i = 0; i < s->n_nodes; i++) {
        const struct gp__node *n = &s->nodes[i];
        for (size_t k = 0; n->refs && k < s->n_vars; k++) used[k] |= n->refs[k];
        for (size_t k = 0; k < n->n_over; k++) {
            size_t x = gp__var_index(s, n->over[k]);
            if (x != (size_t)-1) used[x] = 1;
        }
    }
    for (size_t k = 0; k < s->n_vars; k++) {
        const struct gp__svar *v = &s->vars[k];
        if (!used[k] && !v->bad)
            gp__warn(s, v->src, v->line, v->col,
                     gp__sprintf(s->arena,
                                 "reference it as ${%s} in a node's `with:` values, or remove it",
                                 v->name),
                     "sweep variable '%s' is not used by any node", v->name);
    }
}

json_t *gp__subst(struct gp__spec *s, const struct gp__ynode *v, const long *idx, int *src,
                  int *line, int *col)
{
    if (v->kind == GP__Y_SEQ) {
        json_t *a = json_array();
        for (size_t i = 0; a && i < v->n; i++) {
            int s2, l2, c2;
            json_array_append_new(a, gp__subst(s, v->vals[i], idx, &s2, &l2, &c2));
        }
        return a;
    }
    if (v->kind == GP__Y_MAP) {
        json_t *o = json_object();
        for (size_t i = 0; o && i < v->n; i++) {
            int s2, l2, c2;
            json_object_set_new(o, v->keys[i]->text, gp__subst(s, v->vals[i], idx, &s2, &l2, &c2));
        }
        return o;
    }
    const char *t = v->text;
    if (!strstr(t, "${")) return gp__yscalar_json(v);
    size_t len = strlen(t);
    if (t[0] == '$' && t[1] == '{' && t[len - 1] == '}' && !strchr(t + 2, '$') &&
        strchr(t, '}') == t + len - 1) {
        char name[128];
        snprintf(name, sizeof name, "%.*s", (int)(len - 3), t + 2);
        size_t k = gp__var_index(s, name);
        if (k != (size_t)-1 && idx[k] >= 0) {
            const struct gp__svalue *sv = &s->vars[k].values[idx[k]];
            *src = sv->src, *line = sv->line, *col = sv->col;
            return json_deep_copy(sv->json);
        }
        return json_string("");
    }
    /* interpolate into a string */
    size_t cap = len + 64, o = 0;
    char *buf = malloc(cap);
    if (!buf) return NULL;
    const char *p = t;
    while (*p) {
        const char *e = p[0] == '$' && p[1] == '{' ? strchr(p, '}') : NULL;
        const char *piece = p;
        size_t plen = 1;
        if (e) {
            char name[128];
            snprintf(name, sizeof name, "%.*s", (int)(e - p - 2), p + 2);
            size_t k = gp__var_index(s, name);
            piece = k != (size_t)-1 && idx[k] >= 0 ? s->vars[k].values[idx[k]].text : "";
            plen = strlen(piece);
            p = e + 1;
        } else {
            p++;
        }
        if (o + plen + 1 > cap) {
            cap = 2 * (o + plen + 1);
            char *nb = realloc(buf, cap);
            if (!nb) {
                free(buf);
                return NULL;
            }
            buf = nb;
        }
        memcpy(buf + o, piece, plen);
        o += plen;
    }
    buf[o] = 0;
    json_t *r = json_string(buf);
    free(buf);
    return r;
}
