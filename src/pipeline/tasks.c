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
    o = (size_t)snprintf(l, cap, "%s", n->name);
    int first = 1;
    for (size_t v = 0; v < s->n_vars; v++) {
        if (idx[v] < 0) continue;
        o += (size_t)snprintf(l + o, cap - o, "%c%s=%s", first ? '[' : ',', s->vars[v].name,
                              s->vars[v].values[idx[v]].text);
        first = 0;
    }
    if (!first) snprintf(l + o, cap - o, "]");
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

/* The resolved, checked parameters of node n at point idx (a new reference), or NULL when they
 * were refused (reported). */
static json_t *resolve_params(struct gp_plan *p, struct gp__node *n, const long *idx)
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
    struct gp_plugins_sink sink = {sink_report, &sc};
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
        gp__err(s, n->src, n->line, n->col, NULL, "node '%s': %s", n->name, err);
        json_decref(params);
        return NULL;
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

/* The sweep values of point idx, in declaration order (arena); *count gets their number. */
static struct gp_sweep_value *point_values(struct gp_plan *p, const long *idx, size_t *count)
{
    struct gp__spec *s = &p->spec;
    size_t nvals = 0;
    for (size_t v = 0; v < s->n_vars; v++) nvals += idx[v] >= 0;
    struct gp_sweep_value *sv = gp__alloc(&p->arena, (nvals + 1) * sizeof *sv);
    for (size_t v = 0, k = 0; sv && v < s->n_vars; v++) {
        if (idx[v] < 0) continue;
        const struct gp__svalue *x = &s->vars[v].values[idx[v]];
        sv[k].name = s->vars[v].name;
        sv[k].is_number = json_is_number(x->json);
        sv[k].number = json_is_number(x->json) ? json_number_value(x->json) : 0;
        sv[k].text = x->text;
        sv[k].json = x->json;
        k++;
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

/* The inputs of node n at point idx: one entry per connected input port, in the stage's port
 * order, holding every edge into that port in the order written. Fills *out and returns their
 * number; keys gets {port: [upstream keys]}, what the task key hashes. */
static size_t point_inputs(struct gp_plan *p, const struct gp__node *n, const long *idx,
                           struct gp_plan_input **out, json_t *keys)
{
    struct gp__spec *s = &p->spec;
    struct gp_plan_input *in = gp__alloc(&p->arena, (n->n_edges + 1) * sizeof *in);
    size_t nin = 0;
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
        json_t *list = json_array();
        if (!tasks || !ports || !from || !list) {
            json_decref(list);
            return 0;
        }
        for (size_t k = 0; k < n->n_edges; k++) {
            const struct gp__edge *e = &n->edges[k];
            if (!e->ok || strcmp(e->port, ps->name)) continue;
            const struct gp__node *u = &s->nodes[e->from];
            for (size_t j = 0; j < u->n_tasks; j++) {
                if (!points_agree(s, u->point_idx[j], idx)) continue;
                tasks[m] = u->tasks[j];
                ports[m] = e->from_port;
                from[m] = &u->points[j];
                json_array_append_new(list, json_string(p->tasks[u->tasks[j]].key));
                m++;
            }
        }
        in[nin] = (struct gp_plan_input){
            .port = ps->name, .n = m, .tasks = tasks, .from_ports = ports, .from = from};
        nin++;
        json_object_set_new(keys, ps->name, list);
    }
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

size_t *gp__plan_key_slot(const struct gp_plan *p, const char *key)
{
    size_t mask = p->key_cap - 1;
    for (size_t i = (size_t)key_hash(key) & mask;; i = (i + 1) & mask)
        if (!p->key_index[i] || !strcmp(p->tasks[p->key_index[i] - 1].key, key))
            return &p->key_index[i];
}

/* Room in the key index for one more key (kept at most half full). Returns 0 when out of
 * memory. */
static int key_index_reserve(struct gp_plan *p)
{
    if (2 * (p->n_tasks + 1) <= p->key_cap) return 1;
    size_t old_cap = p->key_cap, *old = p->key_index;
    p->key_cap = old_cap ? 2 * old_cap : 128;
    p->key_index = calloc(p->key_cap, sizeof *p->key_index);
    if (!p->key_index) {
        p->key_index = old;
        p->key_cap = old_cap;
        return 0;
    }
    for (size_t i = 0; i < old_cap; i++)
        if (old[i]) *gp__plan_key_slot(p, p->tasks[old[i] - 1].key) = old[i];
    free(old);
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
static int make_point(struct gp_plan *p, size_t oi, struct gp__node *n, const long *idx,
                      struct gp_plan_point *pt)
{
    const struct gp_stage_desc *d = n->desc;
    json_t *params = resolve_params(p, n, idx);
    if (!params) return 0;
    int threads = resource_threads(n, params);
    pt->node = n->name;
    pt->label = make_label(p, n, idx);
    pt->values = point_values(p, idx, &pt->n_values);
    struct gp_plan_input *in = NULL;
    json_t *keys = json_object();
    size_t nin = keys ? point_inputs(p, n, idx, &in, keys) : 0;
    json_t *pre = gp_plugins_params_preimage(d, params, p->workspace);
    json_t *image = json_pack("{s:i, s:s, s:i, s:o, s:o}", "schema", 1, "stage", d->name,
                              "cache_version", (json_int_t)d->cache_version, "params",
                              pre ? pre : json_object(), "inputs", keys ? keys : json_object());
    char key[65];
    char *text = image && in && pt->values ? gp__key(image, key) : NULL;
    json_decref(image);
    size_t *slot = text && key_index_reserve(p) ? gp__plan_key_slot(p, key) : NULL;
    if (slot && *slot) { /* an equal point made this task already: name it */
        free(text);
        json_decref(params);
        pt->task = *slot - 1;
        return add_shared_label(p, pt->task, pt->label);
    }
    struct gp_plan_task *t = slot ? new_task(p) : NULL;
    char *pj = t ? gp_canon_json(params) : NULL;
    json_decref(params);
    if (!pj) {
        free(text);
        return 0;
    }
    memcpy(t->key, key, sizeof key);
    t->preimage_json = gp__strdup(&p->arena, text);
    t->params_json = gp__strdup(&p->arena, pj);
    free(text);
    free(pj);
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
    pt->task = p->n_tasks++;
    *slot = pt->task + 1;
    return 1;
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
        for (size_t i = 0; i < count; i++) {
            const long *idx = &pts[i * s->n_vars];
            struct gp_plan_point *pt = &n->points[n->n_tasks];
            if (!make_point(p, oi, n, idx, pt)) {
                failed[ni] = 1;
                continue;
            }
            n->point_idx[n->n_tasks] = idx;
            n->tasks[n->n_tasks++] = pt->task;
        }
        pn->tasks = n->tasks;
        pn->points = n->points;
        pn->n_tasks = n->n_tasks;
    }
    gather_labels(p);
}
