/*
 * plan.c: gp_plan_load: reads the file, parses it, applies --set, builds the spec, checks the
 * sweep and the DAG, expands and keys the tasks; and the plan's read-only accessors.
 */
#include "pipeline_int.h"

#include <errno.h>
#include <libgen.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char *read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    size_t cap = 4096, n = 0;
    char *buf = malloc(cap);
    while (buf) {
        size_t r = fread(buf + n, 1, cap - n - 1, f);
        n += r;
        if (r == 0) break;
        if (n + 1 == cap) {
            char *nb = realloc(buf, cap * 2);
            if (!nb) {
                free(buf);
                buf = NULL;
                break;
            }
            buf = nb;
            cap *= 2;
        }
    }
    int err = ferror(f);
    fclose(f);
    if (!buf || err) {
        free(buf);
        return NULL;
    }
    buf[n] = 0;
    *len = n;
    return buf;
}

struct gp_plan *gp_plan_load(const char *path, const struct gp_plugins *reg,
                             const struct gp_plan_options *opt, struct gp_diags *diags)
{
    size_t len = 0;
    char *text = read_file(path, &len);
    if (!text) {
        gp_diags_add(diags, GP_DIAG_ERROR, path, 0, 0, NULL, "cannot read pipeline '%s': %s", path,
                     strerror(errno));
        return NULL;
    }
    struct gp_plan *p = gp_plan_load_text(path, text, len, reg, opt, diags);
    free(text);
    return p;
}

static const char *absolute(struct gp__arena *a, const char *path)
{
    char buf[PATH_MAX], cwd[PATH_MAX];
    if (realpath(path, buf)) return gp__strdup(a, buf);
    if (path[0] == '/' || !getcwd(cwd, sizeof cwd)) return gp__strdup(a, path);
    return gp__sprintf(a, "%s/%s", cwd, path);
}

struct gp_plan *gp_plan_load_text(const char *path, const char *text, size_t len,
                                  const struct gp_plugins *reg, const struct gp_plan_options *opt,
                                  struct gp_diags *diags)
{
    struct gp_plan *p = calloc(1, sizeof *p);
    if (!p) {
        gp_diags_add(diags, GP_DIAG_ERROR, path, 0, 0, NULL, "out of memory");
        return NULL;
    }
    size_t errors0 = gp_diags_error_count(diags);
    struct gp__spec *s = &p->spec;
    s->arena = &p->arena;
    s->diags = diags;
    s->file = path;
    s->owned = json_array();
    s->srcname = gp__alloc(&p->arena, 2 * sizeof *s->srcname);
    s->srcname[0] = path;
    s->srcname[1] = "--set";
    s->n_src = 2;
    p->max_tasks = opt && opt->max_tasks ? opt->max_tasks : 1000000;
    p->path = absolute(&p->arena, path);
    char dir[PATH_MAX];
    snprintf(dir, sizeof dir, "%s", p->path);
    p->workspace = gp__strdup(&p->arena, dirname(dir));

    gp_diags_set_source(diags, path, text, len);
    const char *const *sets = opt ? opt->sets : NULL;
    if (sets) {
        size_t total = 0;
        for (size_t i = 0; sets[i]; i++) total += strlen(sets[i]) + 1;
        char *joined = gp__alloc(&p->arena, total + 1);
        for (size_t i = 0, o = 0; joined && sets[i]; i++)
            o += (size_t)snprintf(joined + o, total + 1 - o, "%s\n", sets[i]);
        gp_diags_set_source(diags, "--set", joined, total);
    }

    int ok;
    struct gp__ynode *root = gp__yaml_parse(&p->arena, path, 0, text, len, diags, &ok);
    if (ok) {
        gp__overrides_apply(s, root, sets);
        gp__spec_build(s, root, reg);
        if (s->zip) gp__sweep_zip_len(s);
        for (size_t i = 0; i < s->n_nodes; i++) gp__sweep_refs(s, &s->nodes[i]);
        gp__sweep_unused(s);
        gp__dag_build(s);
        if (s->n_order == s->n_nodes) gp__plan_expand(p);
    }
    if (!s->name && ok) {
        char base[PATH_MAX];
        snprintf(base, sizeof base, "%s", p->path);
        char *b = basename(base), *dot = strrchr(b, '.');
        if (dot && dot != b) *dot = 0;
        s->name = gp__strdup(&p->arena, b);
    }
    p->name = s->name;
    p->sweep_names = gp__alloc(&p->arena, (s->n_vars + 1) * sizeof *p->sweep_names);
    for (size_t i = 0; i < s->n_vars; i++) p->sweep_names[i] = s->vars[i].name;
    if (gp_diags_error_count(diags) > errors0 || !ok) {
        gp_plan_destroy(p);
        return NULL;
    }
    return p;
}

void gp_plan_destroy(struct gp_plan *p)
{
    if (!p) return;
    json_decref(p->spec.owned);
    gp__plan_templates_free(p);
    free(p->tasks);
    free(p->key_index);
    free(p->shared);
    gp__arena_release(&p->arena);
    free(p);
}

const char *gp_plan_name(const struct gp_plan *p)
{
    return p->name;
}

const char *gp_plan_path(const struct gp_plan *p)
{
    return p->path;
}

const char *gp_plan_workspace(const struct gp_plan *p)
{
    return p->workspace;
}

const struct gp_plan_executor *gp_plan_executor(const struct gp_plan *p)
{
    return &p->spec.executor;
}

size_t gp_plan_sweep_count(const struct gp_plan *p)
{
    return p->spec.n_vars;
}

const char *gp_plan_sweep_name(const struct gp_plan *p, size_t i)
{
    return i < p->spec.n_vars ? p->sweep_names[i] : NULL;
}

int gp_plan_sweep_is_zip(const struct gp_plan *p)
{
    return p->spec.zip;
}

size_t gp_plan_task_count(const struct gp_plan *p)
{
    return p->n_tasks;
}

const struct gp_plan_task *gp_plan_task(const struct gp_plan *p, size_t i)
{
    return i < p->n_tasks ? &p->tasks[i] : NULL;
}

const struct gp_plan_task *gp_plan_find_task(const struct gp_plan *p, const char *key)
{
    size_t len = strspn(key, "0123456789abcdef");
    if (len != 64 || key[len]) return NULL;
    size_t i = gp__plan_key_find(p, key);
    return i != (size_t)-1 ? &p->tasks[i] : NULL;
}

size_t gp_plan_node_count(const struct gp_plan *p)
{
    return p->n_nodes;
}

const struct gp_plan_node *gp_plan_node(const struct gp_plan *p, size_t i)
{
    return i < p->n_nodes ? &p->nodes[i] : NULL;
}

const struct gp_plan_node *gp_plan_find_node(const struct gp_plan *p, const char *name)
{
    for (size_t i = 0; i < p->n_nodes; i++)
        if (!strcmp(p->nodes[i].name, name)) return &p->nodes[i];
    return NULL;
}

static const struct gp_sweep_value *value_named(const struct gp_sweep_value *const *v, size_t n,
                                                const char *name)
{
    for (size_t i = 0; i < n; i++)
        if (!strcmp(v[i]->name, name)) return v[i];
    return NULL;
}

const struct gp_sweep_value *gp_plan_task_value(const struct gp_plan_task *t, const char *name)
{
    return value_named(t->values, t->n_values, name);
}

const struct gp_sweep_value *gp_plan_point_value(const struct gp_plan_point *pt, const char *name)
{
    return value_named(pt->values, pt->n_values, name);
}
