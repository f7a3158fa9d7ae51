/*
 * spec.c: the pipeline spec from the YAML tree: top-level keys, node definitions (use, with,
 * needs, over, resources, preset) and the checks that need nothing but the text and the
 * registry. Errors point at the offending key or value.
 */
#include "pipeline_int.h"

#include <ctype.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static void vreport(struct gp__spec *s, int sev, int src, int line, int col, const char *hint,
                    const char *fmt, va_list ap)
{
    char msg[2048];
    vsnprintf(msg, sizeof msg, fmt, ap);
    const char *file = src >= 0 && (size_t)src < s->n_src ? s->srcname[src] : s->file;
    gp_diags_add(s->diags, sev, file, line, col, hint, "%s", msg);
}

void gp__err(struct gp__spec *s, int src, int line, int col, const char *hint, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vreport(s, GP_DIAG_ERROR, src, line, col, hint, fmt, ap);
    va_end(ap);
}

void gp__warn(struct gp__spec *s, int src, int line, int col, const char *hint, const char *fmt,
              ...)
{
    va_list ap;
    va_start(ap, fmt);
    vreport(s, GP_DIAG_WARNING, src, line, col, hint, fmt, ap);
    va_end(ap);
}

void gp__errn(struct gp__spec *s, const struct gp__ynode *at, const char *hint, const char *fmt,
              ...)
{
    va_list ap;
    va_start(ap, fmt);
    vreport(s, GP_DIAG_ERROR, at ? at->src : 0, at ? at->line : 0, at ? at->col : 0, hint, fmt, ap);
    va_end(ap);
}

void gp__warnn(struct gp__spec *s, const struct gp__ynode *at, const char *hint, const char *fmt,
               ...)
{
    va_list ap;
    va_start(ap, fmt);
    vreport(s, GP_DIAG_WARNING, at ? at->src : 0, at ? at->line : 0, at ? at->col : 0, hint, fmt,
            ap);
    va_end(ap);
}

size_t gp__var_index(const struct gp__spec *s, const char *name)
{
    for (size_t i = 0; i < s->n_vars; i++)
        if (!strcmp(s->vars[i].name, name)) return i;
    return (size_t)-1;
}

size_t gp__node_index(const struct gp__spec *s, const char *name)
{
    for (size_t i = 0; i < s->n_nodes; i++)
        if (!strcmp(s->nodes[i].name, name)) return i;
    return (size_t)-1;
}

static int is_name(const char *t)
{
    if (!t || !(isalpha((unsigned char)*t) || *t == '_')) return 0;
    for (; *t; t++)
        if (!(isalnum((unsigned char)*t) || *t == '_' || *t == '-')) return 0;
    return 1;
}

/* Report unknown keys of map against the allowed list. */
static void check_keys(struct gp__spec *s, const struct gp__ynode *map, const char *const *allowed,
                       size_t n_allowed, const char *where)
{
    for (size_t i = 0; i < map->n; i++) {
        const char *k = map->keys[i]->text;
        size_t j;
        for (j = 0; j < n_allowed; j++)
            if (!strcmp(k, allowed[j])) break;
        if (j < n_allowed) continue;
        const char *near = gp_plugins_nearest(k, allowed, n_allowed);
        for (j = 0; !near && strlen(k) >= 3 && j < n_allowed; j++)
            if (!strncmp(allowed[j], k, strlen(k))) near = allowed[j]; /* mem -> memory */
        char hint[256] = "";
        size_t o = 0;
        for (j = 0; j < n_allowed && o < sizeof hint; j++)
            o += (size_t)snprintf(hint + o, sizeof hint - o, "%s%s",
                                  j ? ", " : "allowed keys: ", allowed[j]);
        if (near)
            gp__errn(s, map->keys[i], hint, "unknown key '%s' %s; did you mean '%s'?", k, where,
                     near);
        else
            gp__errn(s, map->keys[i], hint, "unknown key '%s' %s", k, where);
    }
}

static const char *scalar_text(struct gp__spec *s, const struct gp__ynode *v, const char *what)
{
    if (v->kind != GP__Y_SCALAR) {
        gp__errn(s, v, NULL, "%s must be a scalar, not %s", what, gp__ykind_name(v));
        return NULL;
    }
    return v->text;
}

static void parse_needs(struct gp__spec *s, struct gp__node *n, const struct gp__ynode *needs)
{
    if (needs->kind != GP__Y_MAP) {
        gp__errn(s, needs, "write `needs: { port: node.port }`",
                 "`needs` of node '%s' must be a mapping of input ports, not %s", n->name,
                 gp__ykind_name(needs));
        n->ok = 0;
        return;
    }
    size_t total = 0;
    for (size_t i = 0; i < needs->n; i++)
        total += needs->vals[i]->kind == GP__Y_SEQ ? needs->vals[i]->n : 1;
    n->edges = gp__alloc(s->arena, (total ? total : 1) * sizeof *n->edges);
    for (size_t i = 0; i < needs->n; i++) {
        const struct gp__ynode *k = needs->keys[i], *v = needs->vals[i];
        size_t m = v->kind == GP__Y_SEQ ? v->n : 1;
        if (v->kind == GP__Y_SEQ && m == 0) {
            gp__errn(s, v, NULL, "input port '%s' of node '%s' is given an empty list", k->text,
                     n->name);
            n->ok = 0;
        }
        for (size_t j = 0; j < m; j++) {
            const struct gp__ynode *e = v->kind == GP__Y_SEQ ? v->vals[j] : v;
            if (e->kind != GP__Y_SCALAR) {
                gp__errn(s, e, "write `node.port`",
                         "input '%s' of node '%s' must name an output "
                         "as 'node.port', not %s",
                         k->text, n->name, gp__ykind_name(e));
                n->ok = 0;
                continue;
            }
            struct gp__edge *ed = &n->edges[n->n_edges++];
            ed->port = k->text;
            ed->src = k->src, ed->line = k->line, ed->col = k->col;
            ed->fsrc = e->src, ed->fline = e->line, ed->fcol = e->col;
            ed->ok = 1;
            const char *dot = strchr(e->text, '.');
            if (dot) {
                ed->from_node = gp__strndup(s->arena, e->text, (size_t)(dot - e->text));
                ed->from_port = gp__strdup(s->arena, dot + 1);
            } else {
                ed->from_node = e->text; /* the node's only output port, resolved later */
                ed->from_port = NULL;
            }
        }
    }
}

static void parse_over(struct gp__spec *s, struct gp__node *n, const struct gp__ynode *over)
{
    size_t m = over->kind == GP__Y_SEQ ? over->n : 1;
    if (over->kind == GP__Y_MAP) {
        gp__errn(s, over, "write `over: [var, ...]`",
                 "`over` of node '%s' must be a list of "
                 "sweep variables, not a mapping",
                 n->name);
        n->ok = 0;
        return;
    }
    n->over = gp__alloc(s->arena, (m ? m : 1) * sizeof *n->over);
    n->over_src = gp__alloc(s->arena, (m ? m : 1) * sizeof(int));
    n->over_line = gp__alloc(s->arena, (m ? m : 1) * sizeof(int));
    n->over_col = gp__alloc(s->arena, (m ? m : 1) * sizeof(int));
    for (size_t j = 0; j < m; j++) {
        const struct gp__ynode *e = over->kind == GP__Y_SEQ ? over->vals[j] : over;
        const char *t = scalar_text(s, e, "an `over` axis");
        if (!t) {
            n->ok = 0;
            continue;
        }
        size_t k = n->n_over++;
        n->over[k] = t;
        n->over_src[k] = e->src, n->over_line[k] = e->line, n->over_col[k] = e->col;
    }
}

/* A Slurm memory size: digits and an optional K, M, G or T suffix (no suffix: MiB). Returns the
 * value as sbatch --mem takes it (suffix upper-cased), or NULL when malformed or zero. */
static const char *memory_text(struct gp__arena *a, const char *t)
{
    size_t nd = strspn(t, "0123456789");
    if (!nd || nd > 12 || strspn(t, "0") == nd) return NULL;
    const char *u = t + nd;
    if (*u && (!strchr("KMGTkmgt", *u) || u[1])) return NULL;
    char *r = gp__strdup(a, t);
    if (r && *u) r[nd] = (char)toupper((unsigned char)*u);
    return r;
}

/* One field of a walltime: 1..9 digits; its value, or -1. */
static long time_field(const char *t, size_t len)
{
    if (!len || len > 9 || strspn(t, "0123456789") < len) return -1;
    long v = 0;
    for (size_t i = 0; i < len; i++) v = v * 10 + (t[i] - '0');
    return v;
}

/* A Slurm walltime: "M", "M:S", "H:M:S", "D-H", "D-H:M", "D-H:M:S". Returns the seconds it
 * stands for, or -1 when malformed (minutes and seconds after the first field below 60, hours
 * after days below 24). */
static long walltime_seconds(const char *t)
{
    long days = 0, f[3];
    int has_days = 0, nf = 0;
    const char *dash = strchr(t, '-');
    if (dash) {
        if ((days = time_field(t, (size_t)(dash - t))) < 0) return -1;
        has_days = 1;
        t = dash + 1;
    }
    for (;;) {
        size_t len = strcspn(t, ":");
        if (nf == 3 || (f[nf] = time_field(t, len)) < 0) return -1;
        if (nf > 0 && f[nf] >= 60) return -1;
        nf++;
        if (!t[len]) break;
        t += len + 1;
    }
    long sec;
    if (has_days) {
        if (f[0] >= 24) return -1;
        sec = days * 86400 + f[0] * 3600 + (nf > 1 ? f[1] * 60 : 0) + (nf > 2 ? f[2] : 0);
    } else if (nf == 1) {
        sec = f[0] * 60;
    } else if (nf == 2) {
        sec = f[0] * 60 + f[1];
    } else {
        sec = f[0] * 3600 + f[1] * 60 + f[2];
    }
    return sec;
}

/* A Slurm name (partition, account): a non-empty scalar without blanks or commas. */
static const char *slurm_name(struct gp__spec *s, const struct gp__ynode *v, const char *what,
                              const char *node)
{
    if (v->kind != GP__Y_SCALAR || !v->len || v->len > 200 || v->text[strcspn(v->text, " \t,=")]) {
        gp__errn(s, v, NULL,
                 "%s%s%s must be a Slurm name (up to 200 characters, no blanks or commas), got "
                 "'%s'",
                 what, node ? " of node " : "", node ? node : "",
                 v->kind == GP__Y_SCALAR ? v->text : gp__ykind_name(v));
        return NULL;
    }
    return v->text;
}

static void parse_resources(struct gp__spec *s, struct gp__node *n, const struct gp__ynode *r)
{
    static const char *const keys[] = {"threads", "timeout", "partition", "account",
                                       "memory",  "time",    "cpus"};
    if (r->kind != GP__Y_MAP) {
        gp__errn(s, r, "write `resources: { threads: 2, timeout: 600 }`",
                 "`resources` of node '%s' must be a mapping, not %s", n->name, gp__ykind_name(r));
        n->ok = 0;
        return;
    }
    check_keys(s, r, keys, sizeof keys / sizeof keys[0], "in resources");
    char qname[300];
    snprintf(qname, sizeof qname, "'%s'", n->name);
    for (size_t i = 0; i < r->n; i++) {
        const char *k = r->keys[i]->text;
        const struct gp__ynode *v = r->vals[i];
        const char *vt = v->kind == GP__Y_SCALAR ? v->text : gp__ykind_name(v);
        json_t *j = v->kind == GP__Y_SCALAR ? gp__yscalar_json(v) : NULL;
        if (!strcmp(k, "threads") || !strcmp(k, "cpus")) {
            if (!json_is_integer(j) || json_integer_value(j) < 1 || json_integer_value(j) > 4096) {
                gp__errn(s, v, NULL,
                         "resources.%s of node '%s' must be an integer from 1 "
                         "to 4096, got '%s'",
                         k, n->name, vt);
                n->ok = 0;
            } else if (k[0] == 't') {
                n->threads = (int)json_integer_value(j);
            } else {
                n->cpus = (int)json_integer_value(j);
            }
        } else if (!strcmp(k, "timeout")) {
            if (!json_is_number(j) || !(json_number_value(j) > 0) ||
                !isfinite(json_number_value(j))) {
                gp__errn(s, v, "the timeout is in seconds",
                         "resources.timeout of node '%s' must "
                         "be a positive number of seconds, got '%s'",
                         n->name, vt);
                n->ok = 0;
            } else {
                n->timeout = json_number_value(j);
            }
        } else if (!strcmp(k, "partition") || !strcmp(k, "account")) {
            char what[64];
            snprintf(what, sizeof what, "resources.%s", k);
            const char *name = slurm_name(s, v, what, qname);
            if (!name)
                n->ok = 0;
            else if (k[0] == 'p')
                n->partition = name;
            else
                n->account = name;
        } else if (!strcmp(k, "memory")) {
            const char *m = v->kind == GP__Y_SCALAR ? memory_text(s->arena, v->text) : NULL;
            if (!m) {
                gp__errn(s, v, "write e.g. 4G, 500M or 1024 (a number alone is MiB)",
                         "resources.memory of node '%s' must be a positive size with an "
                         "optional K, M, G or T suffix, got '%s'",
                         n->name, vt);
                n->ok = 0;
            } else {
                n->memory = m;
            }
        } else if (!strcmp(k, "time")) {
            if (v->kind != GP__Y_SCALAR || walltime_seconds(v->text) <= 0) {
                gp__errn(s, v,
                         "Slurm walltimes: MINUTES, MIN:SEC, H:MM:SS, D-H, D-H:MM or D-H:MM:SS "
                         "(\"90\", \"2:00:00\", \"1-12:00:00\")",
                         "resources.time of node '%s' must be a positive Slurm walltime, got '%s'",
                         n->name, vt);
                n->ok = 0;
            } else {
                n->time = v->text;
            }
        } else {
            n->ok = 0;
        }
        json_decref(j);
    }
}

/* The top-level `executor:`: `local`, `slurm` or `{ type, partition, account, throttle }`. */
static void parse_executor(struct gp__spec *s, const struct gp__ynode *e)
{
    static const char *const keys[] = {"type", "partition", "account", "throttle"};
    static const char *const hint = "allowed values: local, slurm";
    struct gp_plan_executor *x = &s->executor;
    const struct gp__ynode *type = e;
    if (e->kind == GP__Y_MAP) {
        check_keys(s, e, keys, sizeof keys / sizeof keys[0], "in executor");
        type = gp__ymap_get(e, "type");
        if (!type) {
            gp__errn(s, e, hint, "`executor` needs `type: local` or `type: slurm`");
            return;
        }
    } else if (e->kind != GP__Y_SCALAR) {
        gp__errn(s, e, hint, "`executor` must be 'local', 'slurm' or a mapping, not %s",
                 gp__ykind_name(e));
        return;
    }
    if (type->kind == GP__Y_SCALAR && !strcmp(type->text, "local"))
        x->type = GP_PLAN_EXECUTOR_LOCAL;
    else if (type->kind == GP__Y_SCALAR && !strcmp(type->text, "slurm"))
        x->type = GP_PLAN_EXECUTOR_SLURM;
    else {
        static const char *const allowed[] = {"local", "slurm"};
        const char *near =
            type->kind == GP__Y_SCALAR ? gp_plugins_nearest(type->text, allowed, 2) : NULL;
        gp__errn(s, type, hint, "unknown executor '%s'; it must be 'local' or 'slurm'%s%s%s",
                 type->kind == GP__Y_SCALAR ? type->text : gp__ykind_name(type),
                 near ? " (did you mean '" : "", near ? near : "", near ? "'?)" : "");
    }
    if (e->kind != GP__Y_MAP) return;
    const struct gp__ynode *v;
    if ((v = gp__ymap_get(e, "partition")))
        x->partition = slurm_name(s, v, "executor.partition", NULL);
    if ((v = gp__ymap_get(e, "account"))) x->account = slurm_name(s, v, "executor.account", NULL);
    if ((v = gp__ymap_get(e, "throttle"))) {
        json_t *j = v->kind == GP__Y_SCALAR ? gp__yscalar_json(v) : NULL;
        if (!json_is_integer(j) || json_integer_value(j) < 1 || json_integer_value(j) > 100000)
            gp__errn(s, v, "at most N elements of each job array run at once",
                     "executor.throttle must be an integer from 1 to 100000, got '%s'",
                     v->kind == GP__Y_SCALAR ? v->text : gp__ykind_name(v));
        else
            x->throttle = (int)json_integer_value(j);
        json_decref(j);
    }
}

static void parse_node(struct gp__spec *s, struct gp__node *n, const struct gp__ynode *key,
                       const struct gp__ynode *def, const struct gp_plugins *reg)
{
    static const char *const keys[] = {"use",       "with",   "needs",      "over",
                                       "resources", "preset", "description"};
    n->name = key->text;
    n->src = key->src, n->line = key->line, n->col = key->col;
    n->def = def;
    n->ok = 1;
    if (!is_name(key->text)) {
        gp__errn(s, key, "node names are letters, digits, '_' and '-', starting with a letter",
                 "bad node name '%s'", key->text);
        n->ok = 0;
    }
    if (def->kind != GP__Y_MAP) {
        gp__errn(s, def, "write `%s: { use: STAGE, with: {...} }`",
                 "node '%s' must be a mapping with `use:`, not %s", key->text, gp__ykind_name(def));
        n->ok = 0;
        return;
    }
    char where[256];
    snprintf(where, sizeof where, "in node '%s'", n->name);
    check_keys(s, def, keys, sizeof keys / sizeof keys[0], where);
    const struct gp__ynode *use = gp__ymap_get(def, "use");
    if (!use) {
        gp__errn(s, key, "add `use: STAGE` (`granpipe stages` lists them)",
                 "node '%s' has no `use:` (which stage it runs)", n->name);
        n->ok = 0;
    } else if ((n->use = scalar_text(s, use, "`use`"))) {
        n->use_src = use->src, n->use_line = use->line, n->use_col = use->col;
        n->desc = reg ? gp_plugins_find(reg, n->use) : NULL;
        if (!n->desc) {
            const char *near = reg ? gp_plugins_suggest(reg, n->use) : NULL;
            const char *why = reg ? gp_plugins_refusal(reg, n->use) : NULL;
            char refused[1400] = "";
            if (why) snprintf(refused, sizeof refused, " (refused: %.1380s)", why);
            if (near)
                gp__errn(s, use, NULL, "unknown stage '%s'%s; did you mean '%s'?", n->use, refused,
                         near);
            else
                gp__errn(s, use,
                         "`granpipe stages` lists the stages found on the search path "
                         "(GRANPIPE_STAGE_PATH)",
                         "unknown stage '%s'%s", n->use, refused);
            n->ok = 0;
        } else {
            n->library = gp_plugins_library(reg, n->desc);
        }
    } else {
        n->ok = 0;
    }
    const struct gp__ynode *with = gp__ymap_get(def, "with");
    if (with && with->kind == GP__Y_MAP)
        n->with = with;
    else if (with && !(with->kind == GP__Y_SCALAR && with->plain && !with->len)) {
        gp__errn(s, with, "write `with: { name: value, ... }`",
                 "`with` of node '%s' must be a mapping of parameters, not %s", n->name,
                 gp__ykind_name(with));
        n->ok = 0;
    }
    const struct gp__ynode *preset = gp__ymap_get(def, "preset");
    if (preset) {
        n->preset = scalar_text(s, preset, "`preset`");
        n->preset_src = preset->src, n->preset_line = preset->line, n->preset_col = preset->col;
        if (!n->preset) n->ok = 0;
    }
    const struct gp__ynode *needs = gp__ymap_get(def, "needs");
    if (needs) parse_needs(s, n, needs);
    const struct gp__ynode *over = gp__ymap_get(def, "over");
    if (over) parse_over(s, n, over);
    const struct gp__ynode *res = gp__ymap_get(def, "resources");
    if (res) parse_resources(s, n, res);
}

void gp__spec_build(struct gp__spec *s, const struct gp__ynode *root, const struct gp_plugins *reg)
{
    static const char *const top[] = {"name", "description", "sweep", "stages", "executor"};
    if (!root || (root->kind == GP__Y_SCALAR && root->plain && !root->len)) {
        gp__err(s, 0, 1, 1, "a pipeline has `name:`, an optional `sweep:` and `stages:`",
                "the pipeline file is empty");
        return;
    }
    if (root->kind != GP__Y_MAP) {
        gp__errn(s, root, "a pipeline has `name:`, an optional `sweep:` and `stages:`",
                 "the pipeline must be a mapping, not %s", gp__ykind_name(root));
        return;
    }
    check_keys(s, root, top, sizeof top / sizeof top[0], "at the top level");
    const struct gp__ynode *name = gp__ymap_get(root, "name");
    if (name) s->name = scalar_text(s, name, "`name`");
    const struct gp__ynode *executor = gp__ymap_get(root, "executor");
    if (executor) parse_executor(s, executor);

    const struct gp__ynode *sweep = gp__ymap_get(root, "sweep");
    if (sweep && sweep->kind != GP__Y_MAP && !(sweep->kind == GP__Y_SCALAR && !sweep->len)) {
        gp__errn(s, sweep, "write `sweep: { var: [1, 2, 3] }`",
                 "`sweep` must be a mapping of variables, not %s", gp__ykind_name(sweep));
    } else if (sweep && sweep->kind == GP__Y_MAP) {
        s->vars = gp__alloc(s->arena, (sweep->n ? sweep->n : 1) * sizeof *s->vars);
        for (size_t i = 0; i < sweep->n; i++) {
            const struct gp__ynode *k = sweep->keys[i], *v = sweep->vals[i];
            if (!strcmp(k->text, "mode")) {
                if (v->kind == GP__Y_SCALAR && !strcmp(v->text, "zip"))
                    s->zip = 1;
                else if (!(v->kind == GP__Y_SCALAR && !strcmp(v->text, "grid")))
                    gp__errn(s, v, "grid: every combination; zip: the i-th values together",
                             "sweep mode must be 'grid' or 'zip', got '%s'",
                             v->kind == GP__Y_SCALAR ? v->text : gp__ykind_name(v));
                continue;
            }
            if (!is_name(k->text) || strchr(k->text, '-')) {
                gp__errn(s, k, "variable names are letters, digits and '_'",
                         "bad sweep variable name '%s'", k->text);
                continue;
            }
            struct gp__svar *sv = &s->vars[s->n_vars];
            sv->name = k->text;
            sv->src = k->src, sv->line = k->line, sv->col = k->col;
            if (!gp__sweep_var_parse(s, sv, v)) sv->bad = 1; /* kept: ${x} is still defined */
            s->n_vars++;
        }
    }

    const struct gp__ynode *stages = gp__ymap_get(root, "stages");
    if (!stages) {
        gp__err(s, 0, 1, 1, "add `stages:` with at least one node (`mix: { use: mixture }`)",
                "missing `stages:` (the pipeline's nodes)");
        return;
    }
    if (stages->kind != GP__Y_MAP || !stages->n) {
        gp__errn(s, stages, "write `stages: { mix: { use: mixture, with: {...} } }`",
                 "`stages` must be a non-empty mapping of nodes, not %s",
                 stages->kind == GP__Y_MAP ? "an empty one" : gp__ykind_name(stages));
        return;
    }
    s->nodes = gp__alloc(s->arena, stages->n * sizeof *s->nodes);
    for (size_t i = 0; i < stages->n; i++) {
        struct gp__node *n = &s->nodes[s->n_nodes++];
        parse_node(s, n, stages->keys[i], stages->vals[i], reg);
        n->refs = gp__alloc(s->arena, s->n_vars + 1);
        n->vars = gp__alloc(s->arena, s->n_vars + 1);
    }
}
