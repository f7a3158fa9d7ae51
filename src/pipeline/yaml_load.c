/*
 * yaml_load.c: YAML text to a tree of nodes with 1-based line:col, built from libyaml's event
 * stream with the limits enforced as it is read (nesting depth, alias expansion, one document, no
 * tags), syntax errors from libyaml's problem mark (reader errors from their byte offset),
 * duplicate mapping keys (which libyaml accepts silently) and out-of-memory reported as such.
 * Also the arena every plan allocation comes from.
 */
#include "pipeline_int.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <yaml.h>

/* ------------------------------------------------------------------ arena */
/* Small allocations are carved from chunks (16-byte aligned, zeroed): a plan of a million points
 * makes several million of them, and one malloc each cost a header, a block pointer and the
 * allocator's time. The first chunks are 64 KiB from calloc; once an arena holds 8 MiB, chunks
 * are 2 MiB mappings aligned to 2 MiB and offered to the kernel as huge pages (a large plan then
 * takes one page fault per 2 MiB instead of 512). Larger allocations get a block of their own. */
#define GP__ARENA_CHUNK 65536
#define GP__ARENA_BIG   4096
#define GP__ARENA_HUGE  ((size_t)2 << 20)
#define GP__ARENA_SMALL ((size_t)8 << 20) /* bytes in 64 KiB chunks before huge ones */

static void *arena_block(struct gp__arena *a, size_t size)
{
    if (a->n == a->cap) {
        size_t cap = a->cap ? 2 * a->cap : 64;
        void **b = realloc(a->blocks, cap * sizeof *b);
        if (!b) return NULL;
        a->blocks = b;
        a->cap = cap;
    }
    void *p = calloc(1, size);
    if (p) a->blocks[a->n++] = p;
    return p;
}

/* A zeroed GP__ARENA_HUGE mapping aligned to its size, or NULL. */
static void *arena_map(struct gp__arena *a)
{
    if (a->n_maps == a->cap_maps) {
        size_t cap = a->cap_maps ? 2 * a->cap_maps : 64;
        void **m = realloc(a->maps, cap * sizeof *m);
        if (!m) return NULL;
        a->maps = m;
        a->cap_maps = cap;
    }
    size_t len = 2 * GP__ARENA_HUGE;
    char *raw = mmap(NULL, len, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw == MAP_FAILED) return NULL;
    uintptr_t at = ((uintptr_t)raw + GP__ARENA_HUGE - 1) & ~(uintptr_t)(GP__ARENA_HUGE - 1);
    char *p = (char *)at;
    if (p > raw) munmap(raw, (size_t)(p - raw));
    if (p + GP__ARENA_HUGE < raw + len)
        munmap(p + GP__ARENA_HUGE, (size_t)(raw + len - (p + GP__ARENA_HUGE)));
#ifdef MADV_HUGEPAGE
    madvise(p, GP__ARENA_HUGE, MADV_HUGEPAGE); /* a hint: ignored where huge pages are off */
#endif
    a->maps[a->n_maps++] = p;
    return p;
}

void *gp__alloc(struct gp__arena *a, size_t size)
{
    size_t r = ((size ? size : 1) + 15) & ~(size_t)15;
    if (r < size) return NULL; /* overflow */
    if (r > GP__ARENA_BIG) return arena_block(a, r);
    if (r > a->left) {
        int huge = a->chunked >= GP__ARENA_SMALL;
        size_t n = huge ? GP__ARENA_HUGE : GP__ARENA_CHUNK;
        char *c = huge ? arena_map(a) : NULL;
        if (!c) { /* small, or no mapping to be had */
            n = GP__ARENA_CHUNK;
            c = arena_block(a, n);
        }
        if (!c) return NULL;
        a->cur = c;
        a->left = n;
        a->chunked += n;
    }
    void *p = a->cur;
    a->cur += r;
    a->left -= r;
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
    for (size_t i = 0; i < a->n_maps; i++) munmap(a->maps[i], GP__ARENA_HUGE);
    free(a->maps);
    memset(a, 0, sizeof *a);
}

/* ------------------------------------------------------------------ tree */
static void unprotect_vars(char *t, size_t len);

/* The tree is built from libyaml's event stream (not its document API), so every limit holds
 * while the text is read: nesting deeper than GP__YAML_MAX_DEPTH stops at the node that is too
 * deep, and an alias copies its anchored node only while the copies made so far stay within
 * GP__YAML_MAX_ALIAS_NODES. A copy (not a shared subtree) because --set edits the tree. */
#define GP__YAML_MAX_DEPTH       64
#define GP__YAML_MAX_ALIAS_NODES 100000 /* a 101-node `with:` block aliased ~990 times, ~10 MB */

struct anchor {
    const char *name;
    struct gp__ynode *node;
    size_t size;  /* nodes of the anchored subtree, aliases expanded */
    int height;   /* levels below the node */
    int open;     /* the node is still being read (an alias to it would contain itself) */
    unsigned gen; /* bumped when the name is defined again */
};

struct frame {
    struct gp__ynode *node;
    struct gp__ynode **keys, **vals; /* growing; copied into the arena when the node ends */
    size_t n, cap;
    struct gp__ynode *key; /* MAP: the key waiting for its value */
    struct gp__hset seen;  /* MAP: indices of keys, by text */
    size_t made0;          /* nodes made before this one */
    int height;
    size_t anchor; /* anchor record + 1, or 0 */
    unsigned gen;
};

struct build {
    struct gp__arena *a;
    struct gp_diags *d;
    const char *file;
    const char *text; /* the original text, for reader-error positions */
    size_t len;
    int src;
    int ok, stop, oom;
    yaml_mark_t oom_mark;
    struct frame stack[GP__YAML_MAX_DEPTH + 1];
    size_t depth;
    struct gp__ynode *root;
    size_t made;        /* nodes made, copies included */
    size_t alias_nodes; /* nodes made by copying anchored nodes */
    struct anchor *anchors;
    size_t n_anchors, cap_anchors;
    struct gp__hset anchor_set;
};

static void error_at(struct build *b, yaml_mark_t m, const char *hint, const char *fmt, ...)
    GP_PRINTF(4, 5);
static void error_at(struct build *b, yaml_mark_t m, const char *hint, const char *fmt, ...)
{
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    gp_diags_add(b->d, GP_DIAG_ERROR, b->file, (int)m.line + 1, (int)m.column + 1, hint, "%s", msg);
    b->ok = 0;
}

/* Reported by gp__yaml_parse once the reader's buffers are released (the report needs memory). */
static void out_of_memory(struct build *b, yaml_mark_t m)
{
    if (!b->oom) b->oom_mark = m;
    b->oom = 1;
    b->ok = 0;
    b->stop = 1;
}

static uint64_t text_hash(const char *t)
{
    return gp__hash_bytes(0, t, strlen(t));
}

struct key_probe {
    struct frame *f;
    const char *text;
};

static int key_eq(void *ctx, size_t idx)
{
    const struct key_probe *p = ctx;
    return !strcmp(p->f->keys[idx]->text, p->text);
}

struct anchor_probe {
    const struct build *b;
    const char *name;
};

static int anchor_eq(void *ctx, size_t idx)
{
    const struct anchor_probe *p = ctx;
    return !strcmp(p->b->anchors[idx].name, p->name);
}

static struct anchor *anchor_find(struct build *b, const char *name)
{
    struct anchor_probe p = {b, name};
    size_t i = gp__hset_find(&b->anchor_set, text_hash(name), anchor_eq, &p);
    return i == (size_t)-1 ? NULL : &b->anchors[i];
}

/* Define anchor name for node (open while a collection is read). Returns record + 1, 0 on OOM. */
static size_t anchor_define(struct build *b, const char *name, struct gp__ynode *node, int open,
                            unsigned *gen)
{
    struct anchor *x = anchor_find(b, name);
    if (!x) {
        if (b->n_anchors == b->cap_anchors) {
            size_t cap = b->cap_anchors ? 2 * b->cap_anchors : 16;
            struct anchor *na = realloc(b->anchors, cap * sizeof *na);
            if (!na) return 0;
            b->anchors = na;
            b->cap_anchors = cap;
        }
        x = &b->anchors[b->n_anchors];
        memset(x, 0, sizeof *x);
        x->name = gp__strdup(b->a, name);
        if (!x->name || !gp__hset_put(&b->anchor_set, text_hash(name), b->n_anchors)) return 0;
        b->n_anchors++;
    }
    x->node = node;
    x->size = 1;
    x->height = 0;
    x->open = open;
    x->gen++;
    *gen = x->gen;
    return (size_t)(x - b->anchors) + 1;
}

/* A node of the tree (zeroed; positioned at m). */
static struct gp__ynode *new_node(struct build *b, int kind, yaml_mark_t m)
{
    struct gp__ynode *n = gp__alloc(b->a, sizeof *n);
    if (!n) return NULL;
    n->kind = kind;
    n->src = b->src;
    n->line = (int)m.line + 1;
    n->col = (int)m.column + 1;
    b->made++;
    return n;
}

/* Copy of an anchored subtree for an alias (the text is shared: nothing edits it). */
static struct gp__ynode *copy_tree(struct build *b, const struct gp__ynode *from)
{
    struct gp__ynode *n = gp__alloc(b->a, sizeof *n);
    if (!n) return NULL;
    *n = *from;
    b->made++;
    b->alias_nodes++;
    if (from->kind == GP__Y_SCALAR) return n;
    n->vals = gp__alloc(b->a, (from->n ? from->n : 1) * sizeof *n->vals);
    if (from->kind == GP__Y_MAP)
        n->keys = gp__alloc(b->a, (from->n ? from->n : 1) * sizeof *n->keys);
    if (!n->vals || (from->kind == GP__Y_MAP && !n->keys)) return NULL;
    for (size_t i = 0; i < from->n; i++) {
        if (from->kind == GP__Y_MAP && !(n->keys[i] = copy_tree(b, from->keys[i]))) return NULL;
        if (!(n->vals[i] = copy_tree(b, from->vals[i]))) return NULL;
    }
    return n;
}

/* Attach a finished node (height: levels below it) to the open collection, or make it the root. */
static void attach(struct build *b, struct gp__ynode *n, int height, yaml_mark_t m)
{
    if (!b->depth) {
        b->root = n;
        return;
    }
    struct frame *f = &b->stack[b->depth - 1];
    if (height + 1 > f->height) f->height = height + 1;
    if (f->node->kind == GP__Y_MAP && !f->key) {
        if (n->kind != GP__Y_SCALAR) /* kept as the key so that its value is dropped below */
            error_at(b, (yaml_mark_t){0, (size_t)n->line - 1, (size_t)n->col - 1}, NULL,
                     "mapping keys must be plain names, not %s", gp__ykind_name(n));
        f->key = n;
        return;
    }
    struct gp__ynode *key = f->key;
    f->key = NULL;
    if (f->node->kind == GP__Y_MAP) {
        if (key->kind != GP__Y_SCALAR) return;
        struct key_probe p = {f, key->text};
        uint64_t h = text_hash(key->text);
        size_t j = gp__hset_find(&f->seen, h, key_eq, &p);
        if (j != (size_t)-1) {
            gp_diags_add(b->d, GP_DIAG_ERROR, b->file, key->line, key->col,
                         "YAML keeps only one of them; rename or remove one",
                         "duplicate key '%s' (first defined at line %d)", key->text,
                         f->keys[j]->line);
            b->ok = 0;
            return;
        }
        if (!gp__hset_put(&f->seen, h, f->n)) {
            out_of_memory(b, m);
            return;
        }
    }
    if (f->n == f->cap) {
        size_t cap = f->cap ? 2 * f->cap : 8;
        struct gp__ynode **v = realloc(f->vals, cap * sizeof *v);
        if (v) f->vals = v;
        struct gp__ynode **k =
            v && f->node->kind == GP__Y_MAP ? realloc(f->keys, cap * sizeof *k) : f->keys;
        if (k) f->keys = k;
        if (!v || (f->node->kind == GP__Y_MAP && !k)) {
            out_of_memory(b, m);
            return;
        }
        f->cap = cap;
    }
    if (f->node->kind == GP__Y_MAP) f->keys[f->n] = key;
    f->vals[f->n++] = n;
}

/* The tag of a node event is refused: the core schema types every value, and a tag would be
 * silently dropped otherwise. */
static void refuse_tag(struct build *b, const yaml_char_t *tag, yaml_mark_t m)
{
    if (!tag) return;
    const char *t = (const char *)tag, *core = "tag:yaml.org,2002:";
    int is_core = !strncmp(t, core, strlen(core));
    error_at(b, m, "values are typed by how they are written: 1.5 is a number, \"1.5\" a string",
             "YAML tag '%s%s' is not supported", is_core ? "!!" : "",
             is_core ? t + strlen(core) : t);
}

static int check_depth(struct build *b, int height, yaml_mark_t m)
{
    if (b->depth + (size_t)height <= GP__YAML_MAX_DEPTH) return 1;
    error_at(b, m, NULL, "YAML nesting is deeper than %d levels", GP__YAML_MAX_DEPTH);
    b->stop = 1;
    return 0;
}

static void start_collection(struct build *b, const yaml_event_t *ev)
{
    int map = ev->type == YAML_MAPPING_START_EVENT;
    const yaml_char_t *tag = map ? ev->data.mapping_start.tag : ev->data.sequence_start.tag;
    const yaml_char_t *anchor =
        map ? ev->data.mapping_start.anchor : ev->data.sequence_start.anchor;
    refuse_tag(b, tag, ev->start_mark);
    if (!check_depth(b, 0, ev->start_mark)) return;
    struct gp__ynode *n = new_node(b, map ? GP__Y_MAP : GP__Y_SEQ, ev->start_mark);
    if (!n) {
        out_of_memory(b, ev->start_mark);
        return;
    }
    struct frame *f = &b->stack[b->depth++];
    memset(f, 0, sizeof *f);
    f->node = n;
    f->made0 = b->made - 1;
    if (anchor && !(f->anchor = anchor_define(b, (const char *)anchor, n, 1, &f->gen)))
        out_of_memory(b, ev->start_mark);
}

static void end_collection(struct build *b, const yaml_event_t *ev)
{
    struct frame *f = &b->stack[b->depth - 1];
    struct gp__ynode *n = f->node;
    size_t k = f->n ? f->n : 1;
    n->vals = gp__alloc(b->a, k * sizeof *n->vals);
    if (n->kind == GP__Y_MAP) n->keys = gp__alloc(b->a, k * sizeof *n->keys);
    if (!n->vals || (n->kind == GP__Y_MAP && !n->keys)) {
        out_of_memory(b, ev->start_mark);
        return;
    }
    n->n = f->n;
    if (f->n) memcpy(n->vals, f->vals, f->n * sizeof *n->vals);
    if (f->n && n->kind == GP__Y_MAP) memcpy(n->keys, f->keys, f->n * sizeof *n->keys);
    if (f->anchor) {
        struct anchor *x = &b->anchors[f->anchor - 1];
        if (x->gen == f->gen) {
            x->open = 0;
            x->size = b->made - f->made0;
            x->height = f->height;
        }
    }
    int height = f->height;
    free(f->keys);
    free(f->vals);
    gp__hset_free(&f->seen);
    b->depth--;
    attach(b, n, height, ev->start_mark);
}

static void on_scalar(struct build *b, const yaml_event_t *ev)
{
    refuse_tag(b, ev->data.scalar.tag, ev->start_mark);
    if (!check_depth(b, 0, ev->start_mark)) return;
    struct gp__ynode *n = new_node(b, GP__Y_SCALAR, ev->start_mark);
    if (!n) {
        out_of_memory(b, ev->start_mark);
        return;
    }
    n->plain = ev->data.scalar.style == YAML_PLAIN_SCALAR_STYLE;
    n->len = ev->data.scalar.length;
    n->text = gp__strndup(b->a, (const char *)ev->data.scalar.value, n->len);
    unsigned gen;
    if (!n->text || (ev->data.scalar.anchor &&
                     !anchor_define(b, (const char *)ev->data.scalar.anchor, n, 0, &gen))) {
        out_of_memory(b, ev->start_mark);
        return;
    }
    unprotect_vars((char *)n->text, n->len);
    attach(b, n, 0, ev->start_mark);
}

static void on_alias(struct build *b, const yaml_event_t *ev)
{
    const char *name = (const char *)ev->data.alias.anchor;
    const struct anchor *x = anchor_find(b, name);
    if (!x) {
        error_at(b, ev->start_mark, "define the anchor `&NAME` before its alias `*NAME`",
                 "undefined alias '*%s'", name);
        b->stop = 1;
        return;
    }
    if (x->open) {
        error_at(b, ev->start_mark, NULL, "alias '*%s' refers to a node that contains it", name);
        b->stop = 1;
        return;
    }
    if (!check_depth(b, x->height, ev->start_mark)) return;
    if (x->size > GP__YAML_MAX_ALIAS_NODES - b->alias_nodes) {
        error_at(b, ev->start_mark,
                 "each *alias copies its anchored node; these aliases copy too many nodes",
                 "alias expansion exceeds %d nodes", GP__YAML_MAX_ALIAS_NODES);
        b->stop = 1;
        return;
    }
    struct gp__ynode *n = copy_tree(b, x->node);
    if (!n) {
        out_of_memory(b, ev->start_mark);
        return;
    }
    attach(b, n, x->height, ev->start_mark);
}

/* libyaml reports reader errors (bad UTF-8, control characters) by byte offset only; turn it into
 * line:col (col in characters, as libyaml's marks count them). */
static yaml_mark_t offset_mark(const char *text, size_t len, size_t off)
{
    yaml_mark_t m = {0, 0, 0};
    if (off > len) off = len;
    m.index = off;
    for (size_t i = 0; i < off; i++) {
        if (text[i] == '\n') {
            m.line++;
            m.column = 0;
        } else if (((unsigned char)text[i] & 0xC0) != 0x80) {
            m.column++;
        }
    }
    return m;
}

static void parser_error(struct build *b, const yaml_parser_t *parser)
{
    if (parser->error == YAML_MEMORY_ERROR) {
        out_of_memory(b, parser->mark);
        return;
    }
    if (parser->error == YAML_READER_ERROR) {
        error_at(b, offset_mark(b->text, b->len, parser->problem_offset), NULL,
                 "invalid text: %s (0x%02X)", parser->problem ? parser->problem : "unreadable",
                 (unsigned)parser->problem_value);
        return;
    }
    char msg[512];
    if (parser->context)
        snprintf(msg, sizeof msg, "YAML syntax error: %s %s (line %d)",
                 parser->problem ? parser->problem : "malformed input", parser->context,
                 (int)parser->context_mark.line + 1);
    else
        snprintf(msg, sizeof msg, "YAML syntax error: %s",
                 parser->problem ? parser->problem : "malformed input");
    error_at(b, parser->problem_mark,
             strstr(msg, "tab") ? "indent with spaces; YAML does not allow tabs" : NULL, "%s", msg);
}

static void build_events(struct build *b, yaml_parser_t *parser)
{
    int docs = 0;
    while (!b->stop) {
        yaml_event_t ev;
        if (!yaml_parser_parse(parser, &ev)) {
            parser_error(b, parser);
            return;
        }
        switch (ev.type) {
        case YAML_DOCUMENT_START_EVENT:
            if (docs++) {
                error_at(b, ev.start_mark,
                         "a pipeline is one YAML document; remove the second '---' or what "
                         "follows '...'",
                         "a second YAML document in the pipeline file");
                b->stop = 1;
            }
            break;
        case YAML_SCALAR_EVENT:
            on_scalar(b, &ev);
            break;
        case YAML_SEQUENCE_START_EVENT:
        case YAML_MAPPING_START_EVENT:
            start_collection(b, &ev);
            break;
        case YAML_SEQUENCE_END_EVENT:
        case YAML_MAPPING_END_EVENT:
            end_collection(b, &ev);
            break;
        case YAML_ALIAS_EVENT:
            on_alias(b, &ev);
            break;
        case YAML_STREAM_END_EVENT:
            b->stop = 1;
            break;
        default:
            break;
        }
        yaml_event_delete(&ev);
    }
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
    struct build b = {.a = a, .d = d, .file = file, .text = text, .len = len, .src = src, .ok = 1};
    yaml_parser_t parser;
    char *prot = protect_vars(text, len);
    if (!prot || !yaml_parser_initialize(&parser)) {
        free(prot);
        gp_diags_add(d, GP_DIAG_ERROR, file, 0, 0, NULL, "out of memory while reading the YAML");
        *ok = 0;
        return NULL;
    }
    yaml_parser_set_input_string(&parser, (const unsigned char *)prot, len);
    build_events(&b, &parser);
    while (b.depth) {
        struct frame *f = &b.stack[--b.depth];
        free(f->keys);
        free(f->vals);
        gp__hset_free(&f->seen);
    }
    free(b.anchors);
    gp__hset_free(&b.anchor_set);
    yaml_parser_delete(&parser);
    free(prot);
    if (b.oom)
        error_at(&b, b.oom_mark,
                 "the file, what its aliases expand to or the memory limit is too large",
                 "out of memory while reading the YAML");
    *ok = b.ok;
    return b.ok ? b.root : NULL;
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
