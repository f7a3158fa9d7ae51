/*
 * overrides.c: `--set VAR=VALUE` (a sweep variable) and `--set NODE.PARAM=VALUE` (a stage
 * parameter) applied to the YAML tree before the spec is built. VALUE is a YAML flow value
 * (2, [1, 2], {from: 0, to: 1, step: 0.5}, text). Diagnostics name the file "--set", line k
 * for the k-th override, columns within "NAME=VALUE".
 */
#include "pipeline_int.h"

#include <string.h>

static void shift(struct gp__ynode *n, int line, int dcol)
{
    n->src = 1;
    n->line = line;
    n->col += dcol;
    for (size_t i = 0; i < n->n; i++) {
        if (n->kind == GP__Y_MAP) shift(n->keys[i], line, dcol);
        shift(n->vals[i], line, dcol);
    }
}

static void map_put(struct gp__spec *s, struct gp__ynode *map, struct gp__ynode *key,
                    struct gp__ynode *val)
{
    for (size_t i = 0; i < map->n; i++)
        if (!strcmp(map->keys[i]->text, key->text)) {
            map->vals[i] = val;
            return;
        }
    struct gp__ynode **k = gp__alloc(s->arena, (map->n + 1) * sizeof *k);
    struct gp__ynode **v = gp__alloc(s->arena, (map->n + 1) * sizeof *v);
    if (!k || !v) return;
    if (map->n) {
        memcpy(k, map->keys, map->n * sizeof *k);
        memcpy(v, map->vals, map->n * sizeof *v);
    }
    k[map->n] = key;
    v[map->n] = val;
    map->keys = k;
    map->vals = v;
    map->n++;
}

static struct gp__ynode *new_scalar(struct gp__spec *s, const char *text, int line, int col)
{
    struct gp__ynode *n = gp__alloc(s->arena, sizeof *n);
    n->kind = GP__Y_SCALAR;
    n->plain = 1;
    n->text = gp__strdup(s->arena, text);
    n->len = strlen(text);
    n->src = 1, n->line = line, n->col = col;
    return n;
}

static const char *nearest_key(struct gp__spec *s, const struct gp__ynode *map, const char *word)
{
    if (!map || map->kind != GP__Y_MAP) return NULL;
    const char **c = gp__alloc(s->arena, (map->n + 1) * sizeof *c);
    for (size_t i = 0; i < map->n; i++) c[i] = map->keys[i]->text;
    return gp_plugins_nearest(word, c, map->n);
}

void gp__overrides_apply(struct gp__spec *s, struct gp__ynode *root, const char *const *sets)
{
    if (!sets || !root || root->kind != GP__Y_MAP) return;
    for (int k = 1; sets[k - 1]; k++) {
        const char *set = sets[k - 1];
        const char *eq = strchr(set, '=');
        if (!eq || eq == set) {
            gp__err(s, 1, k, 1, "write --set VAR=VALUE or --set NODE.PARAM=VALUE",
                    "--set expects NAME=VALUE, got '%s'", set);
            continue;
        }
        char lhs[256];
        snprintf(lhs, sizeof lhs, "%.*s", (int)(eq - set), set);
        int ok;
        struct gp__ynode *val =
            gp__yaml_parse(s->arena, "--set", 1, eq + 1, strlen(eq + 1), s->diags, &ok);
        if (!ok) continue;
        if (!val) val = new_scalar(s, "", k, (int)(eq - set) + 2);
        shift(val, k, (int)(eq - set) + 1);
        const char *dot = strchr(lhs, '.');
        if (dot) {
            char node[256];
            snprintf(node, sizeof node, "%.*s", (int)(dot - lhs), lhs);
            struct gp__ynode *stages = gp__ymap_get(root, "stages");
            struct gp__ynode *def = gp__ymap_get(stages, node);
            if (!def || def->kind != GP__Y_MAP) {
                const char *near = nearest_key(s, stages, node);
                if (near)
                    gp__err(s, 1, k, 1, NULL, "--set: unknown node '%s'; did you mean '%s'?", node,
                            near);
                else
                    gp__err(s, 1, k, 1, "NODE is a key under `stages:`", "--set: unknown node '%s'",
                            node);
                continue;
            }
            struct gp__ynode *with = gp__ymap_get(def, "with");
            if (!with || with->kind != GP__Y_MAP) {
                with = gp__alloc(s->arena, sizeof *with);
                with->kind = GP__Y_MAP;
                with->src = 1, with->line = k, with->col = 1;
                map_put(s, def, new_scalar(s, "with", k, 1), with);
            }
            map_put(s, with, new_scalar(s, dot + 1, k, (int)(dot - lhs) + 2), val);
        } else {
            struct gp__ynode *sweep = gp__ymap_get(root, "sweep");
            if (!gp__ymap_get(sweep, lhs)) {
                const char *near = nearest_key(s, sweep, lhs);
                if (near)
                    gp__err(s, 1, k, 1, NULL,
                            "--set: unknown sweep variable '%s'; did you mean '%s'?", lhs, near);
                else
                    gp__err(s, 1, k, 1,
                            "--set VAR=VALUE replaces a variable under `sweep:`; NODE.PARAM=VALUE "
                            "sets a parameter",
                            "--set: unknown sweep variable '%s'", lhs);
                continue;
            }
            map_put(s, sweep, new_scalar(s, lhs, k, 1), val);
        }
    }
}
