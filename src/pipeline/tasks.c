/*
 * tasks.c: sweep expansion of the node DAG into tasks: the points of each node's variables
 * (grid: their product, first variable slowest; zip: the distinct tuples), ${var} substitution,
 * parameter resolution and config filling through the plugin host, check(), inputs (upstream
 * points that agree on the shared variables, every entry of a `needs:` list in order; fan-in
 * gathers along `over` axes), labels, the pre-image and the key. Points whose pre-images are
 * equal name one task (content addressing: one key, one task).
 */
#include "pipeline_int.h"

#include <stdlib.h>
#include <string.h>

struct sink_ctx {
    struct gp__spec *s;
};

static void sink_report(void *vctx, struct gp_plugins_loc loc, const char *msg, const char *hint)
{
    struct sink_ctx *c = vctx;
    gp__err(c->s, loc.file, loc.line, loc.col, hint, "%s", msg);
}

static struct gp_plan_task *new_task(struct gp_plan *p)
{
    if (p->n_tasks == p->cap_tasks) {
        size_t cap = p->cap_tasks ? 2 * p->cap_tasks : 64;
        struct gp_plan_task *t = realloc(p->tasks, cap * sizeof *t);
        if (!t) return NULL;
        p->tasks = t;
        p->cap_tasks = cap;
    }
    struct gp_plan_task *t = &p->tasks[p->n_tasks];
    memset(t, 0, sizeof *t);
    t->index = p->n_tasks;
    return t;
}

struct row_probe {
    const long *pts;
    size_t nv;
    const long *row;
};

static int row_eq(void *ctx, size_t idx)
{
    const struct row_probe *p = ctx;
    return !memcmp(&p->pts[idx * p->nv], p->row, p->nv * sizeof *p->row);
}

/* The points of node n: an array of idx arrays (n_vars longs each). */
static long *node_points(struct gp_plan *p, const struct gp__node *n, size_t *count)
{
    struct gp__spec *s = &p->spec;
    size_t nv = s->n_vars, total = 1;
    *count = 0;
    for (size_t v = 0; v < nv; v++)
        if (n->vars[v] && (s->vars[v].bad || !s->vars[v].n)) return NULL; /* reported */
    if (!s->zip) {
        for (size_t v = 0; v < nv; v++)
            if (n->vars[v]) {
                total *= s->vars[v].n;
                if (total > p->max_tasks) {
                    gp__err(s, n->src, n->line, n->col, "narrow the sweep or raise the cap",
                            "node '%s' would have more than %zu tasks", n->name, p->max_tasks);
                    return NULL;
                }
            }
        long *pts = gp__alloc(&p->arena, (total * nv + 1) * sizeof *pts);
        if (!pts) return NULL;
        for (size_t i = 0; i < total; i++) {
            size_t rest = i;
            for (size_t v = nv; v-- > 0;) {
                if (!n->vars[v]) {
                    pts[i * nv + v] = -1;
                    continue;
                }
                pts[i * nv + v] = (long)(rest % s->vars[v].n);
                rest /= s->vars[v].n;
            }
        }
        *count = total;
        return pts;
    }
    size_t len = gp__sweep_zip_len(s);
    long *pts = gp__alloc(&p->arena, (len * nv + 1) * sizeof *pts);
    if (!pts) return NULL;
    size_t m = 0;
    struct gp__hset seen = {0}; /* the distinct rows so far */
    struct row_probe probe = {pts, nv, NULL};
    for (size_t i = 0; i < len; i++) {
        long *row = &pts[m * nv];
        for (size_t v = 0; v < nv; v++)
            row[v] = n->vars[v] ? (s->vars[v].is_scalar ? 0 : (long)i) : -1;
        uint64_t h = gp__hash_bytes(0, row, nv * sizeof *row);
        probe.row = row;
        if (gp__hset_find(&seen, h, row_eq, &probe) != (size_t)-1) continue;
        if (!gp__hset_put(&seen, h, m)) {
            gp__hset_free(&seen);
            gp__err(s, n->src, n->line, n->col, NULL, "out of memory");
            return NULL;
        }
        m++;
    }
    gp__hset_free(&seen);
    *count = m;
    return pts;
}

static const char *make_label(struct gp_plan *p, const struct gp__node *n, const long *idx)
{
    struct gp__spec *s = &p->spec;
    size_t cap = strlen(n->name) + 3, o;
    for (size_t v = 0; v < s->n_vars; v++)
        if (idx[v] >= 0)
            cap += strlen(s->vars[v].name) + strlen(s->vars[v].values[idx[v]].text) + 2;
    char *l = gp__alloc(&p->arena, cap);
    if (!l) return n->name;
    o = strlen(n->name);
    memcpy(l, n->name, o);
    int first = 1;
    for (size_t v = 0; v < s->n_vars; v++) {
        if (idx[v] < 0) continue;
        const char *name = s->vars[v].name, *text = s->vars[v].values[idx[v]].text;
        size_t nl = strlen(name), tl = strlen(text);
        l[o++] = first ? '[' : ',';
        memcpy(l + o, name, nl);
        o += nl;
        l[o++] = '=';
        memcpy(l + o, text, tl);
        o += tl;
        first = 0;
    }
    if (!first) l[o++] = ']';
    l[o] = 0;
    return l;
}

static int resource_threads(const struct gp__node *n, const json_t *params)
{
    if (n->threads) return n->threads;
    for (const struct gp_param_spec *ps = n->desc->params; ps && ps->name; ps++)
        if (!strcmp(ps->name, "threads") && ps->type == GP_PARAM_INT &&
            (ps->flags & GP_PARAM_RESOURCE)) {
            json_int_t t =
                json_integer_value(json_object_get(json_object_get(params, "threads"), "value"));
            return t >= 1 ? (int)t : 1;
        }
    return 1;
}

static void sink_quiet(void *vctx, struct gp_plugins_loc loc, const char *msg, const char *hint)
{
    (void)vctx, (void)loc, (void)msg, (void)hint;
}

/* The resolved parameters of node n at point idx (a new reference), or NULL when they were
 * refused. With cfg_out (a node template), nothing is reported, check() is not called and the
 * filled config is kept in *cfg_out; else every problem is reported and check() must accept. */
static json_t *resolve_params(struct gp_plan *p, struct gp__node *n, const long *idx,
                              struct gp_plugins_cfg **cfg_out)
{
    struct gp__spec *s = &p->spec;
    const struct gp_stage_desc *d = n->desc;
    size_t nw = n->with ? n->with->n : 0;
    struct gp_plugins_value *vals = calloc(nw + 1, sizeof *vals);
    if (!vals) return NULL;
    size_t nv = 0;
    const char *preset = n->preset;
    struct gp_plugins_loc preset_loc = {n->preset_src, n->preset_line, n->preset_col};
    for (size_t i = 0; i < nw; i++) {
        const struct gp__ynode *k = n->with->keys[i], *v = n->with->vals[i];
        int vs = v->src, vl = v->line, vc = v->col;
        json_t *j = gp__subst(s, v, idx, &vs, &vl, &vc);
        if (!strcmp(k->text, "preset") && json_is_string(j)) {
            int has_param = 0;
            for (const struct gp_param_spec *ps = d->params; ps && ps->name; ps++)
                if (!strcmp(ps->name, "preset")) has_param = 1;
            if (!has_param) {
                preset = gp__strdup(&p->arena, json_string_value(j));
                preset_loc = (struct gp_plugins_loc){v->src, v->line, v->col};
                json_decref(j);
                continue;
            }
        }
        vals[nv].name = k->text;
        vals[nv].value = j;
        vals[nv].key_loc = (struct gp_plugins_loc){k->src, k->line, k->col};
        vals[nv].value_loc = (struct gp_plugins_loc){vs, vl, vc};
        nv++;
    }
    struct sink_ctx sc = {s};
    struct gp_plugins_sink sink = {cfg_out ? sink_quiet : sink_report, &sc};
    struct gp_plugins_paths paths = {p->workspace, p->workspace};
    json_t *params = NULL;
    int st =
        gp_plugins_params_resolve(d, preset, preset_loc, vals, nv, &paths,
                                  (struct gp_plugins_loc){n->src, n->line, n->col}, &sink, &params);
    for (size_t i = 0; i < nv; i++) json_decref(vals[i].value);
    free(vals);
    if (st != GP_OK) return NULL;

    char err[1024];
    struct gp_plugins_cfg *cfg = NULL;
    st = gp_plugins_cfg_fill(d, params, &cfg, err, sizeof err);
    if (st != GP_OK) {
        if (!cfg_out) gp__err(s, n->src, n->line, n->col, NULL, "node '%s': %s", n->name, err);
        json_decref(params);
        return NULL;
    }
    if (cfg_out) {
        *cfg_out = cfg;
        return params;
    }
    /* filled and checked here, then dropped: the executors fill it again from params_json for
     * the tasks that run, so a large, mostly cached sweep keeps no config structs */
    st = gp_plugins_cfg_check(d, cfg, err, sizeof err);
    gp_plugins_cfg_destroy(cfg);
    if (st != GP_OK) {
        const char *label = make_label(p, n, idx);
        gp__err(s, n->src, n->line, n->col, NULL, "stage '%s' refused the parameters of %s: %s",
                d->name, label, err);
        json_decref(params);
        return NULL;
    }
    return params;
}

/* ------------------------------------------------------------------ canonical text */
/* A growing text buffer; oom is set (and the text dropped) when memory runs out. */
struct sbuf {
    char *p;
    size_t n, cap;
    int oom;
};

static void sb_put(struct sbuf *b, const char *t, size_t len)
{
    if (b->oom) return;
    if (b->n + len + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 256;
        while (cap < b->n + len + 1) cap *= 2;
        char *q = realloc(b->p, cap);
        if (!q) {
            b->oom = 1;
            return;
        }
        b->p = q;
        b->cap = cap;
    }
    memcpy(b->p + b->n, t, len);
    b->n += len;
    b->p[b->n] = 0;
}

static void sb_puts(struct sbuf *b, const char *t)
{
    sb_put(b, t, strlen(t));
}

/* gp_canon_json of a value (NULL when out of memory); takes the reference. */
static char *canon_new(json_t *v)
{
    char *t = v ? gp_canon_json(v) : NULL;
    json_decref(v);
    return t;
}

/* ------------------------------------------------------------------ node templates */
/* A swept parameter: a `with:` entry written as exactly ${var}. Its normalised value, the
 * canonical text of its params entry and of its pre-image value are made once per value of the
 * variable. */
struct swept {
    const struct gp_param_spec *ps;
    size_t var;           /* sweep variable index */
    size_t nvals;         /* its number of values */
    unsigned char *state; /* per value index: 0 not made yet, 1 made, 2 refused */
    json_t **value;       /* per value index: normalised */
    char **entry;         /* per value index: canonical {"hashed":..,"type":..,"value":V} */
    char **pre;           /* per value index: canonical V */
};

/* Where a task's texts come from: its node's template and the point's value indices (fast), or
 * texts of its own (the general path). */
struct gp__task_src {
    const struct node_plan *tmpl; /* NULL: params and preimage below */
    const char *params, *preimage;
};

/* What every point of a node shares: the canonical pieces of its pre-image, its input port
 * names, and (fast: 1) its parameter template. A node is fast when each ${...} in its `with:`
 * is a whole entry ${var} of a DOUBLE, INT, BOOL, STRING or ENUM parameter (not `preset`, not
 * `threads`): it is resolved once, and each point normalises its swept values (once per
 * distinct value), patches them into the template's config for check() and assembles its texts
 * from canonical pieces, byte for byte what the general path makes. A point with a refused
 * value takes the general path, which reports it. */
struct node_plan {
    struct gp__task_src src; /* what the node's fast tasks point to */
    struct gp_plan *plan;
    char *image_head, *image_mid, *image_tail; /* the pre-image around inputs and params */
    int fast;
    size_t np;         /* the stage's parameters, sorted by name: */
    const char **pkey; /* canonical "name" */
    char **pfixed;     /* canonical params entry (NULL: swept) */
    char **prefixed;   /* canonical pre-image value (NULL: swept, or not in the pre-image) */
    long *psw;         /* swept index, or -1 */
    struct swept *sw;
    size_t nsw;
    json_t *params;             /* the template's resolved params */
    struct gp_plugins_cfg *cfg; /* its filled config, swept fields patched per point */
    int threads;
    struct sbuf ptext, pre, in, image; /* scratch */
    struct gp__hasher *hasher;
};

static int cmp_name(const void *a, const void *b)
{
    const struct gp_param_spec *x = *(const struct gp_param_spec *const *)a;
    const struct gp_param_spec *y = *(const struct gp_param_spec *const *)b;
    return strcmp(x->name, y->name);
}

/* Drop what only expansion needs (the template's config, scratch texts, the hasher, resolved
 * values), keeping the canonical pieces the tasks' texts are made from. */
static void node_plan_finish(struct node_plan *np)
{
    for (size_t i = 0; i < np->nsw; i++) {
        struct swept *w = &np->sw[i];
        for (size_t k = 0; w->value && k < w->nvals; k++) json_decref(w->value[k]);
        free(w->value);
        free(w->state);
        w->value = NULL;
        w->state = NULL;
    }
    json_decref(np->params);
    np->params = NULL;
    gp_plugins_cfg_destroy(np->cfg);
    np->cfg = NULL;
    free(np->ptext.p);
    free(np->pre.p);
    free(np->in.p);
    free(np->image.p);
    np->ptext = np->pre = np->in = np->image = (struct sbuf){0};
    gp__hasher_free(np->hasher);
    np->hasher = NULL;
}

static void node_plan_free(struct node_plan *np)
{
    node_plan_finish(np);
    for (size_t i = 0; i < np->np; i++) {
        free(np->pfixed ? np->pfixed[i] : NULL);
        free(np->prefixed ? np->prefixed[i] : NULL);
        free(np->pkey ? (char *)np->pkey[i] : NULL);
    }
    free(np->pkey);
    free(np->pfixed);
    free(np->prefixed);
    free(np->psw);
    for (size_t i = 0; i < np->nsw; i++) {
        struct swept *w = &np->sw[i];
        for (size_t k = 0; k < w->nvals; k++) {
            if (w->entry) free(w->entry[k]);
            if (w->pre) free(w->pre[k]);
        }
        free(w->entry);
        free(w->pre);
    }
    free(np->sw);
    free(np->image_head);
    free(np->image_mid);
    free(np->image_tail);
    memset(np, 0, sizeof *np);
}

void gp__plan_templates_free(struct gp_plan *p)
{
    for (size_t i = 0; i < p->n_tmpls; i++) {
        node_plan_free(p->tmpls[i]);
        free(p->tmpls[i]);
    }
    free(p->tmpls);
    p->tmpls = NULL;
    p->n_tmpls = 0;
}
/* The variable a whole-entry ${var} scalar names, or (size_t)-1 when v is not one. */
static size_t whole_var(const struct gp__spec *s, const struct gp__ynode *v)
{
    if (v->kind != GP__Y_SCALAR) return (size_t)-1;
    const char *t = v->text;
    size_t len = strlen(t);
    if (len < 4 || t[0] != '$' || t[1] != '{' || t[len - 1] != '}' || strchr(t + 2, '$') ||
        strchr(t, '}') != t + len - 1)
        return (size_t)-1;
    char name[128];
    snprintf(name, sizeof name, "%.*s", (int)(len - 3), t + 2);
    return gp__var_index(s, name);
}

/* Whether any scalar under v holds "${". */
static int has_ref(const struct gp__ynode *v)
{
    if (v->kind != GP__Y_SCALAR) {
        for (size_t i = 0; i < v->n; i++)
            if (has_ref(v->vals[i])) return 1;
        return 0;
    }
    return strstr(v->text, "${") != NULL;
}

/* The pieces of node n's pre-image around its inputs and params: the canonical text of
 * {cache_version, inputs: {}, params: {}, schema, stage} split at the two empty objects.
 * Returns 0 when out of memory. */
static int image_pieces(struct node_plan *np, const struct gp_stage_desc *d)
{
    char *c =
        canon_new(json_pack("{s:i, s:s, s:i, s:{}, s:{}}", "schema", 1, "stage", d->name,
                            "cache_version", (json_int_t)d->cache_version, "params", "inputs"));
    const char *a = c ? strstr(c, "\"inputs\":{}") : NULL;
    const char *b = a ? strstr(a, "\"params\":{}") : NULL;
    if (b) {
        a += strlen("\"inputs\":{");
        np->image_head = strndup(c, (size_t)(a - c));
        np->image_mid = strndup(a, (size_t)(b + strlen("\"params\":") - a));
        np->image_tail = strdup(b + strlen("\"params\":{}"));
    }
    free(c);
    return np->image_head && np->image_mid && np->image_tail;
}

/* Make node n's template from its first point idx0 (np->fast stays 0 when n does not qualify or
 * the template is refused: the general path then reports per point). */
int gp__plan_general_only;

static void node_template(struct gp_plan *p, struct gp__node *n, struct node_plan *np,
                          const long *idx0)
{
    if (gp__plan_general_only) return;
    struct gp__spec *s = &p->spec;
    const struct gp_stage_desc *d = n->desc;
    size_t nw = n->with ? n->with->n : 0, nsw = 0;
    for (size_t i = 0; i < nw; i++) {
        const struct gp__ynode *k = n->with->keys[i], *v = n->with->vals[i];
        if (!has_ref(v)) continue;
        size_t var = whole_var(s, v);
        const struct gp_param_spec *ps = NULL;
        for (const struct gp_param_spec *q = d->params; q && q->name; q++)
            if (!strcmp(q->name, k->text)) ps = q;
        if (var == (size_t)-1 || !ps || !strcmp(k->text, "preset") || !strcmp(k->text, "threads") ||
            idx0[var] < 0)
            return;
        if (ps->type != GP_PARAM_DOUBLE && ps->type != GP_PARAM_INT && ps->type != GP_PARAM_BOOL &&
            ps->type != GP_PARAM_STRING && ps->type != GP_PARAM_ENUM)
            return;
        nsw++;
    }
    size_t nparams = 0;
    for (const struct gp_param_spec *q = d->params; q && q->name; q++) nparams++;
    np->params = resolve_params(p, n, idx0, &np->cfg);
    if (!np->params) return;
    json_t *pre = gp_plugins_params_preimage(d, np->params, p->workspace);
    const struct gp_param_spec **sorted = calloc(nparams + 1, sizeof *sorted);
    np->pkey = calloc(nparams + 1, sizeof *np->pkey);
    np->pfixed = calloc(nparams + 1, sizeof *np->pfixed);
    np->prefixed = calloc(nparams + 1, sizeof *np->prefixed);
    np->psw = calloc(nparams + 1, sizeof *np->psw);
    np->sw = calloc(nsw + 1, sizeof *np->sw);
    int ok = pre && sorted && np->pkey && np->pfixed && np->prefixed && np->psw && np->sw;
    for (size_t i = 0; ok && i < nparams; i++) sorted[i] = &d->params[i];
    if (ok) qsort(sorted, nparams, sizeof *sorted, cmp_name);
    np->np = ok ? nparams : 0;
    for (size_t i = 0; ok && i < nparams; i++) {
        const struct gp_param_spec *ps = sorted[i];
        np->psw[i] = -1;
        np->pkey[i] = canon_new(json_string(ps->name));
        ok = np->pkey[i] != NULL;
        for (size_t w = 0; ok && w < nw; w++) {
            const struct gp__ynode *k = n->with->keys[w], *v = n->with->vals[w];
            if (strcmp(k->text, ps->name) || !has_ref(v)) continue;
            struct swept *x = &np->sw[np->nsw];
            x->ps = ps;
            x->var = whole_var(s, v);
            x->nvals = s->vars[x->var].n;
            x->state = calloc(x->nvals + 1, 1);
            x->value = calloc(x->nvals + 1, sizeof *x->value);
            x->entry = calloc(x->nvals + 1, sizeof *x->entry);
            x->pre = calloc(x->nvals + 1, sizeof *x->pre);
            if (!x->state || !x->value || !x->entry || !x->pre) x->nvals = 0, ok = 0;
            np->psw[i] = (long)np->nsw++;
        }
        if (!ok || np->psw[i] >= 0) continue;
        np->pfixed[i] = gp_canon_json(json_object_get(np->params, ps->name));
        json_t *pv = json_object_get(pre, ps->name);
        np->prefixed[i] = pv ? gp_canon_json(pv) : NULL;
        ok = np->pfixed[i] && (!pv || np->prefixed[i]);
    }
    json_decref(pre);
    free(sorted);
    np->threads = resource_threads(n, np->params);
    np->fast = ok && np->nsw == nsw;
}

/* Normalise swept value vi of x (once). Returns 0 when it is refused. */
static int swept_value(struct node_plan *np, const struct gp__spec *s, struct swept *x, long vi)
{
    if (vi < 0 || (size_t)vi >= x->nvals) return 0;
    if (x->state[vi]) return x->state[vi] == 1;
    x->state[vi] = 2;
    json_t *v = gp_plugins_param_normalise(x->ps, s->vars[x->var].values[vi].json);
    json_t *e = v ? json_deep_copy(json_object_get(np->params, x->ps->name)) : NULL;
    if (!e || json_object_set(e, "value", v)) {
        json_decref(v);
        json_decref(e);
        return 0;
    }
    x->entry[vi] = canon_new(e);
    x->pre[vi] = gp_canon_json(v);
    x->value[vi] = v;
    if (!x->entry[vi] || !x->pre[vi]) return 0;
    x->state[vi] = 1;
    return 1;
}

/* The params text (into ptext unless NULL) and the pre-image params text (into pre unless NULL)
 * of point idx of a fast node whose swept values at idx were made: the canonical pieces of the
 * template put together. Reads np only. */
static void fast_texts(const struct node_plan *np, const long *idx, struct sbuf *ptext,
                       struct sbuf *pre)
{
    if (ptext) *ptext = (struct sbuf){.p = ptext->p, .cap = ptext->cap};
    if (pre) *pre = (struct sbuf){.p = pre->p, .cap = pre->cap};
    if (ptext) sb_put(ptext, "{", 1);
    if (pre) sb_put(pre, "{", 1);
    int first_pre = 1;
    for (size_t i = 0; i < np->np; i++) {
        const struct swept *x = np->psw[i] >= 0 ? &np->sw[np->psw[i]] : NULL;
        if (ptext) {
            if (i) sb_put(ptext, ",", 1);
            sb_puts(ptext, np->pkey[i]);
            sb_put(ptext, ":", 1);
            sb_puts(ptext, x ? x->entry[idx[x->var]] : np->pfixed[i]);
        }
        const char *v =
            x ? (x->ps->flags & GP_PARAM_RESOURCE ? NULL : x->pre[idx[x->var]]) : np->prefixed[i];
        if (!pre || !v) continue;
        if (!first_pre) sb_put(pre, ",", 1);
        first_pre = 0;
        sb_puts(pre, np->pkey[i]);
        sb_put(pre, ":", 1);
        sb_puts(pre, v);
    }
    if (ptext) sb_put(ptext, "}", 1);
    if (pre) sb_put(pre, "}", 1);
}

/* The pre-image params text (np->pre) of point idx of a fast
 * node, after check() accepted its swept values. Returns 0 when the point must take the general
 * path (a refused value, check() refused, out of memory). */
static int fast_params(struct gp_plan *p, struct gp__node *n, struct node_plan *np, const long *idx)
{
    const struct gp__spec *s = &p->spec;
    char err[512];
    for (size_t i = 0; i < np->nsw; i++) {
        struct swept *x = &np->sw[i];
        if (!swept_value(np, s, x, idx[x->var])) return 0;
        if (n->desc->check && gp_plugins_cfg_set(np->cfg, x->ps, x->value[idx[x->var]]) != GP_OK)
            return 0;
    }
    if (n->desc->check && gp_plugins_cfg_check(n->desc, np->cfg, err, sizeof err) != GP_OK)
        return 0;
    fast_texts(np, idx, NULL, &np->pre);
    return !np->pre.oom;
}

/* The table of sweep variable v's values that points refer to (made once). NULL when out of
 * memory. */
static const struct gp_sweep_value *value_table(struct gp_plan *p, size_t v)
{
    struct gp__svar *var = &p->spec.vars[v];
    if (var->table || !var->n) return var->table;
    struct gp_sweep_value *sv = gp__alloc(&p->arena, var->n * sizeof *sv);
    for (size_t i = 0; sv && i < var->n; i++) {
        const struct gp__svalue *x = &var->values[i];
        sv[i].name = var->name;
        sv[i].is_number = json_is_number(x->json);
        sv[i].number = json_is_number(x->json) ? json_number_value(x->json) : 0;
        sv[i].text = x->text;
        sv[i].json = x->json;
    }
    return var->table = sv;
}

/* The sweep values of point idx, in declaration order (arena); *count gets their number. */
static const struct gp_sweep_value *const *point_values(struct gp_plan *p, const long *idx,
                                                        size_t *count)
{
    struct gp__spec *s = &p->spec;
    size_t nvals = 0;
    for (size_t v = 0; v < s->n_vars; v++) nvals += idx[v] >= 0;
    const struct gp_sweep_value **sv = gp__alloc(&p->arena, (nvals ? nvals : 1) * sizeof *sv);
    for (size_t v = 0, k = 0; sv && v < s->n_vars; v++) {
        if (idx[v] < 0) continue;
        const struct gp_sweep_value *table = value_table(p, v);
        if (!table) return NULL;
        sv[k++] = &table[idx[v]];
    }
    *count = sv ? nvals : 0;
    return sv;
}

/* Whether upstream point uidx agrees with point idx on every variable both vary over. */
static int points_agree(const struct gp__spec *s, const long *uidx, const long *idx)
{
    for (size_t v = 0; v < s->n_vars; v++)
        if (uidx[v] >= 0 && idx[v] >= 0 && uidx[v] != idx[v]) return 0;
    return 1;
}

/* The canonical text of {port: [upstream keys]} of nin inputs into b (emptied first), what the
 * task key hashes (ports sorted bytewise). Returns 0 when out of memory. */
static int inputs_text(const struct gp_plan *p, const struct gp_plan_input *in, size_t nin,
                       struct sbuf *b)
{
    size_t order[64]; /* ports in bytewise order (a stage has few ports) */
    if (nin > sizeof order / sizeof *order) return 0;
    b->n = 0;
    b->oom = 0;
    sb_put(b, "{", 1);
    for (size_t i = 0; i < nin; i++) {
        size_t j = i;
        for (; j > 0 && strcmp(in[order[j - 1]].port, in[i].port) > 0; j--) order[j] = order[j - 1];
        order[j] = i;
    }
    for (size_t o = 0; o < nin; o++) {
        const struct gp_plan_input *x = &in[order[o]];
        char *port = canon_new(json_string(x->port));
        if (!port) return 0;
        if (o) sb_put(b, ",", 1);
        sb_puts(b, port);
        free(port);
        sb_put(b, ":[", 2);
        for (size_t e = 0; e < x->n; e++) {
            if (e) sb_put(b, ",", 1);
            sb_put(b, "\"", 1);
            sb_put(b, p->tasks[x->tasks[e]].key, 64);
            sb_put(b, "\"", 1);
        }
        sb_put(b, "]", 1);
    }
    sb_put(b, "}", 1);
    return !b->oom;
}

/* The pre-image of a task into b (emptied first): the node's pieces around the inputs text
 * (with its braces) and the params text. */
static void image_text(const struct node_plan *np, const struct sbuf *in, const char *pre,
                       struct sbuf *b)
{
    b->n = 0;
    b->oom = 0;
    sb_puts(b, np->image_head);
    sb_put(b, in->p + 1, in->n - 2); /* without its braces */
    sb_puts(b, np->image_mid);
    sb_puts(b, pre);
    sb_puts(b, np->image_tail);
}

/* The inputs of node n at point idx: one entry per connected input port, in the stage's port
 * order, holding every edge into that port in the order written. Fills *out and returns their
 * number; np->in gets the canonical text of {port: [upstream keys]}, what the task key hashes
 * (ports sorted bytewise). */
static size_t point_inputs(struct gp_plan *p, const struct gp__node *n, const long *idx,
                           struct gp_plan_input **out, struct node_plan *np)
{
    struct gp__spec *s = &p->spec;
    static struct gp_plan_input none[1]; /* a node without edges: never written */
    struct gp_plan_input *in = n->n_edges ? gp__alloc(&p->arena, n->n_edges * sizeof *in) : none;
    size_t nin = 0;
    *out = NULL;
    for (const struct gp_port_spec *ps = n->desc->ports; in && ps && ps->name; ps++) {
        if (ps->dir != GP_PORT_IN) continue;
        size_t cap = 0;
        for (size_t k = 0; k < n->n_edges; k++)
            if (n->edges[k].ok && !strcmp(n->edges[k].port, ps->name))
                cap += s->nodes[n->edges[k].from].n_tasks;
        if (!cap) continue;
        size_t *tasks = gp__alloc(&p->arena, cap * sizeof *tasks), m = 0;
        const char **ports = gp__alloc(&p->arena, cap * sizeof *ports);
        const struct gp_plan_point **from = gp__alloc(&p->arena, cap * sizeof *from);
        if (!tasks || !ports || !from) return 0;
        for (size_t k = 0; k < n->n_edges; k++) {
            const struct gp__edge *e = &n->edges[k];
            if (!e->ok || strcmp(e->port, ps->name)) continue;
            const struct gp__node *u = &s->nodes[e->from];
            for (size_t j = 0; j < u->n_tasks; j++) {
                if (!points_agree(s, u->point_idx[j], idx)) continue;
                tasks[m] = u->tasks[j];
                ports[m] = e->from_port;
                from[m] = &u->points[j];
                m++;
            }
        }
        in[nin] = (struct gp_plan_input){
            .port = ps->name, .n = m, .tasks = tasks, .from_ports = ports, .from = from};
        nin++;
    }
    if (!inputs_text(p, in, nin, &np->in)) return 0;
    *out = in;
    return nin;
}

static uint64_t key_hash(const char *key)
{
    uint64_t h = 0;
    for (int i = 0; i < 16; i++) {
        char c = key[i];
        h = (h << 4) | (uint64_t)(c <= '9' ? c - '0' : c - 'a' + 10);
    }
    return h;
}

size_t gp__plan_key_find(const struct gp_plan *p, const char *key)
{
    if (!p->key_cap) return (size_t)-1;
    uint64_t tag = key_hash(key) & 0xffffffffu, mask = p->key_cap - 1;
    for (size_t i = (size_t)(tag & mask);; i = (i + 1) & mask) {
        uint64_t slot = p->key_index[i];
        if (!slot) return (size_t)-1;
        size_t ti = (size_t)(slot & 0xffffffffu) - 1;
        if (slot >> 32 == tag && !memcmp(p->tasks[ti].key, key, 64)) return ti;
    }
}

static void key_place(uint64_t *index, size_t cap, uint64_t tag, size_t ti)
{
    size_t i = (size_t)(tag & (cap - 1));
    while (index[i]) i = (i + 1) & (cap - 1);
    index[i] = tag << 32 | (uint64_t)(ti + 1);
}

/* Enter task ti (its key set) in the key index, growing it to stay at most half full. Returns 0
 * when out of memory or past 2^32 - 2 tasks. */
static int key_index_add(struct gp_plan *p, size_t ti)
{
    if (ti + 1 >= 0xffffffffu) return 0;
    if (2 * (p->n_tasks + 1) > p->key_cap) {
        size_t cap = p->key_cap ? 2 * p->key_cap : 128;
        uint64_t *x = calloc(cap, sizeof *x);
        if (!x) return 0;
        for (size_t i = 0; i < p->key_cap; i++) {
            uint64_t slot = p->key_index[i];
            if (!slot) continue;
            key_place(x, cap, slot >> 32, (size_t)(slot & 0xffffffffu) - 1);
        }
        free(p->key_index);
        p->key_index = x;
        p->key_cap = cap;
    }
    key_place(p->key_index, p->key_cap, key_hash(p->tasks[ti].key) & 0xffffffffu, ti);
    return 1;
}

/* Record that point `label` names the existing task ti (labels are gathered per task once the
 * plan is expanded). Returns 0 when out of memory. */
static int add_shared_label(struct gp_plan *p, size_t ti, const char *label)
{
    if (p->n_shared == p->cap_shared) {
        size_t cap = p->cap_shared ? 2 * p->cap_shared : 16;
        struct gp__shared_label *x = realloc(p->shared, cap * sizeof *x);
        if (!x) return 0;
        p->shared = x;
        p->cap_shared = cap;
    }
    p->shared[p->n_shared++] = (struct gp__shared_label){ti, label};
    return 1;
}

/* Point idx of node n (the node at position oi of the topological order): its parameters, inputs
 * and key, and the task it names, new or one an equal point made before. Fills *pt. Returns 0
 * when it failed (reported). */
static int make_point(struct gp_plan *p, size_t oi, struct gp__node *n, struct node_plan *np,
                      const long *idx, struct gp_plan_point *pt)
{
    const struct gp_stage_desc *d = n->desc;
    json_t *params = NULL;
    char *pre_text = NULL; /* the general path's pre-image params text */
    int threads;
    if (np->fast && fast_params(p, n, np, idx)) {
        threads = np->threads;
    } else {
        params = resolve_params(p, n, idx, NULL);
        if (!params) return 0;
        threads = resource_threads(n, params);
        json_t *pre = gp_plugins_params_preimage(d, params, p->workspace);
        pre_text = canon_new(pre ? pre : json_object());
        if (!pre_text) {
            json_decref(params);
            return 0;
        }
    }
    pt->node = n->name;
    pt->label = make_label(p, n, idx);
    pt->values = point_values(p, idx, &pt->n_values);
    struct gp_plan_input *in = NULL;
    size_t nin = point_inputs(p, n, idx, &in, np);
    if (in) image_text(np, &np->in, params ? pre_text : np->pre.p, &np->image);
    free(pre_text);
    char key[65];
    int keyed = in && !np->image.oom && pt->values &&
                gp__hasher_hex(np->hasher, np->image.p, np->image.n, key) == 0;
    size_t same = keyed ? gp__plan_key_find(p, key) : (size_t)-1;
    if (same != (size_t)-1) { /* an equal point made this task already: name it */
        json_decref(params);
        pt->task = same;
        return add_shared_label(p, pt->task, pt->label);
    }
    struct gp_plan_task *t = keyed ? new_task(p) : NULL;
    if (t && params) { /* the general path: the task keeps its texts */
        struct gp__task_src *src = gp__alloc(&p->arena, sizeof *src);
        char *pj = src ? gp_canon_json(params) : NULL;
        if (pj) {
            src->params = gp__strdup(&p->arena, pj);
            src->preimage = gp__strndup(&p->arena, np->image.p, np->image.n);
        }
        free(pj);
        t->gp__src = src && src->params && src->preimage ? src : NULL;
    } else if (t) { /* the fast path: made again from the template when asked for */
        t->gp__src = &np->src;
        t->gp__idx = idx;
    }
    json_decref(params);
    if (!t) return 0;
    memcpy(t->key, key, sizeof key);
    if (!t->gp__src) return 0;
    t->node = n->name;
    t->node_index = oi;
    t->label = pt->label;
    t->desc = d;
    t->library = n->library;
    t->threads = threads;
    t->timeout = n->timeout;
    t->partition = n->partition;
    t->account = n->account;
    t->memory = n->memory;
    t->time = n->time;
    t->cpus = n->cpus ? n->cpus : t->threads;
    t->values = pt->values;
    t->n_values = pt->n_values;
    t->inputs = in;
    t->n_inputs = nin;
    if (!key_index_add(p, p->n_tasks)) return 0;
    pt->task = p->n_tasks++;
    return 1;
}
/* Room for `more` tasks in the task array and the key index, made once per node rather than by
 * doubling (a doubling copies the array and, for a moment, holds it twice). Returns 0 when out
 * of memory. */
static int reserve_tasks(struct gp_plan *p, size_t more)
{
    size_t want = p->n_tasks + more;
    if (want > p->cap_tasks) {
        struct gp_plan_task *t = realloc(p->tasks, want * sizeof *t);
        if (!t) return 0;
        p->tasks = t;
        p->cap_tasks = want;
    }
    size_t cap = p->key_cap ? p->key_cap : 128;
    while (2 * (want + 1) > cap) cap *= 2;
    if (cap == p->key_cap) return 1;
    uint64_t *x = calloc(cap, sizeof *x);
    if (!x) return 0;
    for (size_t i = 0; i < p->key_cap; i++)
        if (p->key_index[i])
            key_place(x, cap, p->key_index[i] >> 32, (size_t)(p->key_index[i] & 0xffffffffu) - 1);
    free(p->key_index);
    p->key_index = x;
    p->key_cap = cap;
    return 1;
}

/* The texts of task t: params into ptext and the pre-image into image (either NULL: not made).
 * Returns 0 when out of memory. */
static int task_texts(const struct gp_plan_task *t, struct sbuf *ptext, struct sbuf *image)
{
    const struct gp__task_src *src = t->gp__src;
    if (!src->tmpl) {
        if (ptext) sb_puts(ptext, src->params);
        if (image) sb_puts(image, src->preimage);
        return (!ptext || !ptext->oom) && (!image || !image->oom);
    }
    const struct node_plan *np = src->tmpl;
    struct sbuf pre = {0}, in = {0};
    fast_texts(np, t->gp__idx, ptext, image ? &pre : NULL);
    int ok = !ptext || !ptext->oom;
    if (image && ok && inputs_text(np->plan, t->inputs, t->n_inputs, &in) && !pre.oom) {
        image_text(np, &in, pre.p, image);
        ok = !image->oom;
    } else if (image) {
        ok = 0;
    }
    free(pre.p);
    free(in.p);
    return ok;
}

char *gp_plan_task_params(const struct gp_plan_task *t)
{
    struct sbuf b = {0};
    if (task_texts(t, &b, NULL)) return b.p;
    free(b.p);
    return NULL;
}

char *gp_plan_task_preimage(const struct gp_plan_task *t)
{
    struct sbuf b = {0};
    if (task_texts(t, NULL, &b)) return b.p;
    free(b.p);
    return NULL;
}

/* Every task's labels: its own, then those of the other points that name it, in plan order. */
static void gather_labels(struct gp_plan *p)
{
    size_t *count = calloc(p->n_tasks + 1, sizeof *count);
    for (size_t i = 0; count && i < p->n_shared; i++) count[p->shared[i].task]++;
    for (size_t ti = 0; ti < p->n_tasks; ti++) {
        struct gp_plan_task *t = &p->tasks[ti];
        const char **labels =
            count && count[ti] ? gp__alloc(&p->arena, (count[ti] + 1) * sizeof *labels) : NULL;
        t->n_labels = 1;
        if (!labels) { /* no other point names it (or out of memory: its own label only) */
            t->labels = &t->label;
            continue;
        }
        labels[0] = t->label;
        t->labels = labels;
    }
    for (size_t i = 0; count && i < p->n_shared; i++) {
        struct gp_plan_task *t = &p->tasks[p->shared[i].task];
        if (t->labels != &t->label) ((const char **)t->labels)[t->n_labels++] = p->shared[i].label;
    }
    free(count);
}

void gp__plan_expand(struct gp_plan *p)
{
    struct gp__spec *s = &p->spec;
    p->nodes = gp__alloc(&p->arena, (s->n_order + 1) * sizeof *p->nodes);
    unsigned char *failed = gp__alloc(&p->arena, s->n_nodes + 1);
    for (size_t oi = 0; oi < s->n_order; oi++) {
        size_t ni = s->order[oi];
        struct gp__node *n = &s->nodes[ni];
        int bad = !n->ok || !n->desc;
        for (size_t k = 0; k < n->n_edges; k++)
            if (!n->edges[k].ok || failed[n->edges[k].from]) bad = 1;
        struct gp_plan_node *pn = &p->nodes[p->n_nodes++];
        pn->name = n->name;
        pn->stage = n->use;
        pn->desc = n->desc;
        pn->library = n->library;
        pn->line = n->line;
        pn->col = n->col;
        const char **vars = gp__alloc(&p->arena, (s->n_vars + 1) * sizeof *vars);
        for (size_t v = 0; v < s->n_vars; v++)
            if (n->vars[v]) vars[pn->n_vars++] = s->vars[v].name;
        pn->vars = vars;
        pn->over = n->over;
        pn->n_over = n->n_over;
        if (bad) {
            failed[ni] = 1;
            continue;
        }
        size_t count;
        long *pts = node_points(p, n, &count);
        if (!pts) {
            failed[ni] = 1;
            continue;
        }
        if (p->n_tasks + count > p->max_tasks) {
            gp__err(s, n->src, n->line, n->col, "narrow the sweep or raise the cap",
                    "the pipeline would have more than %zu tasks", p->max_tasks);
            failed[ni] = 1;
            continue;
        }
        n->tasks = gp__alloc(&p->arena, (count + 1) * sizeof *n->tasks);
        n->points = gp__alloc(&p->arena, (count + 1) * sizeof *n->points);
        n->point_idx = gp__alloc(&p->arena, (count + 1) * sizeof *n->point_idx);
        if (!n->tasks || !n->points || !n->point_idx) {
            gp__err(s, n->src, n->line, n->col, NULL, "out of memory expanding node '%s'", n->name);
            failed[ni] = 1;
            continue;
        }
        struct node_plan *np = calloc(1, sizeof *np);
        struct node_plan **tl = np ? realloc(p->tmpls, (p->n_tmpls + 1) * sizeof *tl) : NULL;
        if (tl) {
            p->tmpls = tl;
            p->tmpls[p->n_tmpls++] = np;
        }
        if (!tl || !image_pieces(np, n->desc) || !reserve_tasks(p, count)) {
            if (!tl) free(np);
            gp__err(s, n->src, n->line, n->col, NULL, "out of memory expanding node '%s'", n->name);
            failed[ni] = 1;
            continue;
        }
        np->src.tmpl = np;
        np->plan = p;
        np->hasher = gp__hasher_new();
        if (count) node_template(p, n, np, pts);
        for (size_t i = 0; i < count; i++) {
            const long *idx = &pts[i * s->n_vars];
            struct gp_plan_point *pt = &n->points[n->n_tasks];
            if (!make_point(p, oi, n, np, idx, pt)) {
                failed[ni] = 1;
                continue;
            }
            n->point_idx[n->n_tasks] = idx;
            n->tasks[n->n_tasks++] = pt->task;
        }
        node_plan_finish(np);
        pn->tasks = n->tasks;
        pn->points = n->points;
        pn->n_tasks = n->n_tasks;
    }
    gather_labels(p);
}
