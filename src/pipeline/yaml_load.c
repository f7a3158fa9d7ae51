/*
 * yaml_load.c: YAML text to a tree of nodes with 1-based line:col (libyaml's document API),
 * syntax errors from libyaml's problem mark, and duplicate mapping keys (which libyaml accepts
 * silently). Also the arena every plan allocation comes from.
 */
#include "pipeline_int.h"

#include <stdlib.h>
#include <string.h>
#include <yaml.h>

/* ------------------------------------------------------------------ arena */
void *gp__alloc(struct gp__arena *a, size_t size)
{
    if (a->n == a->cap) {
        size_t cap = a->cap ? 2 * a->cap : 64;
        void **b = realloc(a->blocks, cap * sizeof *b);
        if (!b) return NULL;
        a->blocks = b;
        a->cap = cap;
    }
    void *p = calloc(1, size ? size : 1);
    if (p) a->blocks[a->n++] = p;
    return p;
}

char *gp__strndup(struct gp__arena *a, const char *s, size_t n)
{
    char *p = gp__alloc(a, n + 1);
    if (p && n) memcpy(p, s, n);
    return p;
}

char *gp__strdup(struct gp__arena *a, const char *s)
{
    return s ? gp__strndup(a, s, strlen(s)) : NULL;
}

char *gp__sprintf(struct gp__arena *a, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(NULL, 0, fmt, ap);
    va_end(ap);
    if (n < 0) return NULL;
    char *p = gp__alloc(a, (size_t)n + 1);
    if (!p) return NULL;
    va_start(ap, fmt);
    vsnprintf(p, (size_t)n + 1, fmt, ap);
    va_end(ap);
    return p;
}

void gp__arena_release(struct gp__arena *a)
{
    for (size_t i = 0; i < a->n; i++) free(a->blocks[i]);
    free(a->blocks);
    memset(a, 0, sizeof *a);
}

/* ------------------------------------------------------------------ tree */
static void unprotect_vars(char *t, size_t len);

struct conv {
    struct gp__arena *a;
    yaml_document_t *doc;
    struct gp_diags *d;
    const char *file;
    int src;
    int ok;
};

static struct gp__ynode *convert(struct conv *c, yaml_node_t *yn, int depth)
{
    if (!yn) return NULL;
    struct gp__ynode *n = gp__alloc(c->a, sizeof *n);
    if (!n) {
        c->ok = 0;
        return NULL;
    }
    n->src = c->src;
    n->line = (int)yn->start_mark.line + 1;
    n->col = (int)yn->start_mark.column + 1;
    if (depth > 64) {
        gp_diags_add(c->d, GP_DIAG_ERROR, c->file, n->line, n->col, NULL,
                     "YAML nesting is too deep (or an alias refers to itself)");
        c->ok = 0;
        return NULL;
    }
    switch (yn->type) {
    case YAML_SCALAR_NODE:
        n->kind = GP__Y_SCALAR;
        n->plain = yn->data.scalar.style == YAML_PLAIN_SCALAR_STYLE;
        n->len = yn->data.scalar.length;
        n->text = gp__strndup(c->a, (const char *)yn->data.scalar.value, n->len);
        if (n->text) unprotect_vars((char *)n->text, n->len);
        break;
    case YAML_SEQUENCE_NODE: {
        n->kind = GP__Y_SEQ;
        size_t k = (size_t)(yn->data.sequence.items.top - yn->data.sequence.items.start);
        n->vals = gp__alloc(c->a, (k ? k : 1) * sizeof *n->vals);
        for (size_t i = 0; n->vals && i < k; i++) {
            struct gp__ynode *x = convert(
                c, yaml_document_get_node(c->doc, yn->data.sequence.items.start[i]), depth + 1);
            if (x) n->vals[n->n++] = x;
        }
        break;
    }
    case YAML_MAPPING_NODE: {
        n->kind = GP__Y_MAP;
        size_t k = (size_t)(yn->data.mapping.pairs.top - yn->data.mapping.pairs.start);
        n->keys = gp__alloc(c->a, (k ? k : 1) * sizeof *n->keys);
        n->vals = gp__alloc(c->a, (k ? k : 1) * sizeof *n->vals);
        for (size_t i = 0; n->keys && n->vals && i < k; i++) {
            yaml_node_pair_t *p = &yn->data.mapping.pairs.start[i];
            struct gp__ynode *key = convert(c, yaml_document_get_node(c->doc, p->key), depth + 1);
            struct gp__ynode *val = convert(c, yaml_document_get_node(c->doc, p->value), depth + 1);
            if (!key || !val) continue;
            if (key->kind != GP__Y_SCALAR) {
                gp_diags_add(c->d, GP_DIAG_ERROR, c->file, key->line, key->col, NULL,
                             "mapping keys must be plain names, not %s", gp__ykind_name(key));
                c->ok = 0;
                continue;
            }
            int dup = 0;
            for (size_t j = 0; j < n->n; j++)
                if (!strcmp(n->keys[j]->text, key->text)) {
                    gp_diags_add(c->d, GP_DIAG_ERROR, c->file, key->line, key->col,
                                 "YAML keeps only one of them; rename or remove one",
                                 "duplicate key '%s' (first defined at line %d)", key->text,
                                 n->keys[j]->line);
                    c->ok = 0;
                    dup = 1;
                }
            if (dup) continue;
            n->keys[n->n] = key;
            n->vals[n->n] = val;
            n->n++;
        }
        break;
    }
    default:
        c->ok = 0;
        return NULL;
    }
    return n;
}

static int ident_char(char c, int first)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' ||
           (!first && c >= '0' && c <= '9');
}

/* ${name} is not a valid plain scalar inside a flow mapping ('{' and '}' are flow indicators),
 * yet `with: { x: ${x} }` is how pipelines are written. Before parsing, every ${name} becomes
 * $(name) (same length, so line:col stay exact); scalars turn $(name) back into ${name}. */
static char *protect_vars(const char *text, size_t len)
{
    char *t = malloc(len + 1);
    if (!t) return NULL;
    memcpy(t, text, len);
    t[len] = 0;
    for (size_t i = 0; i + 3 < len + 1 && i < len; i++) {
        if (t[i] != '$' || i + 1 >= len || t[i + 1] != '{') continue;
        size_t j = i + 2;
        if (j >= len || !ident_char(t[j], 1)) continue;
        while (j < len && ident_char(t[j], 0)) j++;
        if (j < len && t[j] == '}') {
            t[i + 1] = '(';
            t[j] = ')';
            i = j;
        }
    }
    return t;
}

static void unprotect_vars(char *t, size_t len)
{
    for (size_t i = 0; i + 1 < len; i++) {
        if (t[i] != '$' || t[i + 1] != '(') continue;
        size_t j = i + 2;
        if (j >= len || !ident_char(t[j], 1)) continue;
        while (j < len && ident_char(t[j], 0)) j++;
        if (j < len && t[j] == ')') {
            t[i + 1] = '{';
            t[j] = '}';
            i = j;
        }
    }
}

struct gp__ynode *gp__yaml_parse(struct gp__arena *a, const char *file, int src, const char *text,
                                 size_t len, struct gp_diags *d, int *ok)
{
    yaml_parser_t parser;
    yaml_document_t doc;
    *ok = 1;
    char *prot = protect_vars(text, len);
    if (!prot || !yaml_parser_initialize(&parser)) {
        free(prot);
        *ok = 0;
        return NULL;
    }
    yaml_parser_set_input_string(&parser, (const unsigned char *)prot, len);
    struct gp__ynode *root = NULL;
    if (!yaml_parser_load(&parser, &doc)) {
        yaml_mark_t m = parser.problem_mark;
        char msg[512];
        if (parser.context)
            snprintf(msg, sizeof msg, "YAML syntax error: %s %s (line %d)",
                     parser.problem ? parser.problem : "malformed input", parser.context,
                     (int)parser.context_mark.line + 1);
        else
            snprintf(msg, sizeof msg, "YAML syntax error: %s",
                     parser.problem ? parser.problem : "malformed input");
        int col = (int)m.column + 1;
        gp_diags_add(d, GP_DIAG_ERROR, file, (int)m.line + 1, col,
                     strstr(msg, "tab") ? "indent with spaces; YAML does not allow tabs" : NULL,
                     "%s", msg);
        *ok = 0;
    } else {
        struct conv c = {a, &doc, d, file, src, 1};
        root = convert(&c, yaml_document_get_root_node(&doc), 0);
        *ok = c.ok;
        yaml_document_delete(&doc);
    }
    yaml_parser_delete(&parser);
    free(prot);
    return root;
}

struct gp__ynode *gp__ymap_get(const struct gp__ynode *map, const char *key)
{
    if (!map || map->kind != GP__Y_MAP) return NULL;
    for (size_t i = 0; i < map->n; i++)
        if (!strcmp(map->keys[i]->text, key)) return map->vals[i];
    return NULL;
}

json_t *gp__yscalar_json(const struct gp__ynode *n)
{
    return gp_plugins_scalar_json(n->text, n->len, n->plain);
}

const char *gp__ykind_name(const struct gp__ynode *n)
{
    if (!n) return "nothing";
    switch (n->kind) {
    case GP__Y_MAP:
        return "a mapping";
    case GP__Y_SEQ:
        return "a list";
    default:
        return "a scalar";
    }
}
