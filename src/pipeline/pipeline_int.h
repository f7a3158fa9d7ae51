/*
 * pipeline_int.h: internals shared by the files of the pipeline front end (gp__ names): the
 * YAML node tree with locations, the arena plans live in, the parsed spec, and the stages of
 * planning. Not installed.
 */
#ifndef GP_PIPELINE_INT_H
#define GP_PIPELINE_INT_H

#include "gp_pipeline.h"

#include <stdarg.h>
#include <stdint.h>

/* ------------------------------------------------------------------ arena */
struct gp__arena {
    void **blocks; /* chunks and large allocations, freed on release */
    size_t n, cap;
    char *cur;      /* the free rest of the current chunk */
    size_t left;    /* its size */
    size_t chunked; /* bytes of all chunks so far */
    void **maps;    /* huge-page chunks (munmap'ed on release) */
    size_t n_maps, cap_maps;
};
void *gp__alloc(struct gp__arena *a, size_t size); /* zeroed; NULL when out of memory */
char *gp__strdup(struct gp__arena *a, const char *s);
char *gp__strndup(struct gp__arena *a, const char *s, size_t n);
char *gp__sprintf(struct gp__arena *a, const char *fmt, ...) GP_PRINTF(2, 3);
void gp__arena_release(struct gp__arena *a);

/* ------------------------------------------------------------------ hash set (hset.c) */
/* A set of indices into a caller's array, found by hash; the caller compares the items, so the
 * set serves any key (strings, numbers, rows). Not thread-safe; a zeroed struct is empty. */
struct gp__hset_slot {
    uint64_t hash;
    size_t idx1; /* index + 1; 0: empty */
};
struct gp__hset {
    struct gp__hset_slot *slot;
    size_t cap, n;
};
/* FNV-1a of n bytes continuing h (0: start); never 0. */
uint64_t gp__hash_bytes(uint64_t h, const void *p, size_t n);
/* The index of an item with this hash for which eq(ctx, index) is nonzero, or (size_t)-1. */
size_t gp__hset_find(const struct gp__hset *h, uint64_t hash, int (*eq)(void *ctx, size_t idx),
                     void *ctx);
/* Add index idx under hash (no duplicate check). Returns 0 when out of memory. */
int gp__hset_put(struct gp__hset *h, uint64_t hash, size_t idx);
void gp__hset_free(struct gp__hset *h);

/* ------------------------------------------------------------------ YAML tree */
enum gp__ykind { GP__Y_SCALAR = 1, GP__Y_SEQ, GP__Y_MAP };

struct gp__ynode {
    int kind;
    int plain;        /* scalar: plain style (typed by the core schema) */
    const char *text; /* scalar text, NUL-terminated */
    size_t len;
    int src;                 /* 0: the pipeline file; k > 0: the k-th --set override */
    int line, col;           /* 1-based start of the node */
    size_t n;                /* SEQ: items; MAP: pairs */
    struct gp__ynode **keys; /* MAP only: scalar keys */
    struct gp__ynode **vals;
};

/* Parse one YAML document from text into a tree allocated in a (NULL when empty or on error;
 * nodes get src). Reported to d under file, at their line:col: syntax and reader errors,
 * duplicate keys, a second document, tags, nesting deeper than 64 levels, aliases that would copy
 * more than 100000 nodes in all, undefined or self-containing aliases, and out of memory. *ok is
 * 0 when there was an error. Not thread-safe for one arena or d. */
struct gp__ynode *gp__yaml_parse(struct gp__arena *a, const char *file, int src, const char *text,
                                 size_t len, struct gp_diags *d, int *ok);
/* MAP lookup by key (NULL when absent or not a map). */
struct gp__ynode *gp__ymap_get(const struct gp__ynode *map, const char *key);
/* A scalar's value typed like YAML core schema (new reference). */
json_t *gp__yscalar_json(const struct gp__ynode *n);
/* Describe a node kind for messages: "a mapping", "a list", "a scalar". */
const char *gp__ykind_name(const struct gp__ynode *n);

/* ------------------------------------------------------------------ spec */
struct gp__svalue {
    json_t *json;     /* integer, real, string, bool (owned by the spec's json list) */
    const char *text; /* label text */
    int src, line, col;
};

struct gp__svar {
    const char *name;
    int src, line, col;
    int is_scalar; /* a single value written as a scalar (broadcasts in zip mode) */
    int bad;       /* its definition had an error (reported); nodes using it are skipped */
    size_t n;
    struct gp__svalue *values;
    struct gp_sweep_value *table; /* per value: what points refer to (made at expansion) */
};

struct gp__edge {
    const char *port; /* input port of the node */
    int src, line, col;
    const char *from_node, *from_port;
    int fsrc, fline, fcol;
    size_t from; /* node index once resolved */
    int ok;
};

struct gp__node {
    const char *name;
    int src, line, col;
    const struct gp__ynode *def;
    const char *use;
    int use_line, use_col, use_src;
    const struct gp_stage_desc *desc;
    const char *library;
    const struct gp__ynode *with; /* MAP or NULL */
    const char *preset;
    int preset_src, preset_line, preset_col;
    struct gp__edge *edges;
    size_t n_edges;
    const char **over;
    int *over_src, *over_line, *over_col;
    size_t n_over;
    int threads; /* 0: not given */
    double timeout;
    const char *partition, *account, *memory, *time; /* NULL: not given */
    int cpus;                                        /* 0: not given */
    int ok;                                          /* node definition is usable */
    /* computed */
    unsigned char *refs;          /* per sweep var: referenced directly in with */
    unsigned char *vars;          /* per sweep var: varies over */
    size_t *tasks;                /* per point: the task it names */
    struct gp_plan_point *points; /* per point */
    const long **point_idx;       /* per point: value index per sweep variable, -1 unvaried */
    size_t n_tasks;               /* number of points */
    size_t topo;                  /* position in topological order */
};

struct gp__spec {
    struct gp__arena *arena;
    struct gp_diags *diags;
    const char *file;     /* for diagnostics */
    const char **srcname; /* per src: file name for diagnostics */
    size_t n_src;
    const char *name;
    int zip;
    struct gp__svar *vars;
    size_t n_vars;
    struct gp__node *nodes;
    size_t n_nodes;
    size_t *order; /* topological order of node indices (n_order <= n_nodes) */
    size_t n_order;
    json_t *owned;                    /* array holding every json value the spec owns */
    struct gp_plan_executor executor; /* top-level `executor:` */
};

/* Report an error at a node. */
void gp__err(struct gp__spec *s, int src, int line, int col, const char *hint, const char *fmt, ...)
    GP_PRINTF(6, 7);
void gp__warn(struct gp__spec *s, int src, int line, int col, const char *hint, const char *fmt,
              ...) GP_PRINTF(6, 7);
void gp__errn(struct gp__spec *s, const struct gp__ynode *at, const char *hint, const char *fmt,
              ...) GP_PRINTF(4, 5);
void gp__warnn(struct gp__spec *s, const struct gp__ynode *at, const char *hint, const char *fmt,
               ...) GP_PRINTF(4, 5);

/* Apply the --set overrides to the tree (before the spec is built). */
void gp__overrides_apply(struct gp__spec *s, struct gp__ynode *root, const char *const *sets);
/* Build the spec from the tree: top level, sweep, stages (uses reg for `use:`). */
void gp__spec_build(struct gp__spec *s, const struct gp__ynode *root, const struct gp_plugins *reg);
/* Parse one sweep variable's definition. */
int gp__sweep_var_parse(struct gp__spec *s, struct gp__svar *v, const struct gp__ynode *def);
/* The label text of a value. */
const char *gp__value_label(struct gp__arena *a, const json_t *v);
/* Check zip lengths; returns the number of zip points (0 on error). */
size_t gp__sweep_zip_len(struct gp__spec *s);
/* Find ${var} references in a node's `with` and mark node->refs; reports undefined ones. */
void gp__sweep_refs(struct gp__spec *s, struct gp__node *n);
/* Warn at the declaration of each sweep variable that no node references (after gp__sweep_refs). */
void gp__sweep_unused(struct gp__spec *s);
/* Resolve edges, check ports, order topologically, detect cycles, compute variables. */
void gp__dag_build(struct gp__spec *s);
/* Index of sweep variable / node by name, or (size_t)-1. */
size_t gp__var_index(const struct gp__spec *s, const char *name);
size_t gp__node_index(const struct gp__spec *s, const char *name);

/* Substitute ${var} in a `with` value for the sweep point idx (per var value index, or -1).
 * Returns a new reference; *loc_line/col is moved to the sweep value's location when the whole
 * value is one variable. */
json_t *gp__subst(struct gp__spec *s, const struct gp__ynode *v, const long *idx, int *src,
                  int *line, int *col);

/* The task key: SHA-256 hex of the canonical pre-image text. A hasher is one reusable digest
 * context (single-owner; NULL from gp__hasher_new when out of memory, and gp__hasher_hex then
 * digests one-shot). gp__hasher_hex returns 0, or -1 with key "" when libcrypto failed. */
struct gp__hasher;
struct gp__hasher *gp__hasher_new(void);
void gp__hasher_free(struct gp__hasher *h); /* NULL is a no-op */
int gp__hasher_hex(struct gp__hasher *h, const char *text, size_t len, char key[65]);

#endif

/* ------------------------------------------------------------------ plan */
struct node_plan; /* tasks.c */
struct gp__shared_label {
    size_t task;
    const char *label;
};

struct gp_plan {
    struct gp__arena arena;
    struct gp__spec spec;
    const char *path, *workspace, *name;
    struct gp_plan_task *tasks;
    size_t n_tasks, cap_tasks;
    uint64_t *key_index; /* open addressing on the low 32 bits of the key's first 16 hex digits:
                            a slot holds them (high half) and task index + 1 (low half; 0:
                            empty), so a probe reads a task's key only when they agree */
    size_t key_cap;      /* a power of two, at least twice n_tasks */
    struct gp__shared_label *shared; /* points that name a task an earlier point made */
    size_t n_shared, cap_shared;
    struct gp_plan_node *nodes; /* topological order */
    size_t n_nodes;
    const char **sweep_names;
    size_t max_tasks;
    struct node_plan **tmpls; /* per expanded node: the template its fast tasks' texts come from */
    size_t n_tmpls;
};

/* Free the node templates (gp_plan_destroy). */
void gp__plan_templates_free(struct gp_plan *p);

/* The index of the task with `key` (64 lowercase hex digits), or (size_t)-1. */
size_t gp__plan_key_find(const struct gp_plan *p, const char *key);

/* Expand every node into tasks, resolve their parameters, key them. Errors go to diags. */
/* For tests: nonzero sends every point through the general path (no node templates), so the
 * two can be compared. Not thread-safe; 0 by default. */
extern int gp__plan_general_only;
void gp__plan_expand(struct gp_plan *p);
