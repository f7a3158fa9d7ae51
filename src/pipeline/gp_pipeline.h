/*
 * gp_pipeline.h: the pipeline front end. A YAML file becomes a validated, keyed task plan:
 *   YAML (libyaml, line:col) -> spec -> --set overrides -> sweep expansion -> node DAG
 *   -> per-task parameter resolution (gp_plugins) -> canonical JSON pre-image -> SHA-256 key.
 * Also the diagnostics collection every error of that path goes into, and the canonical JSON
 * encoder the keys are made with.
 *
 * Thread-safety: a plan and a diagnostics collection are single-owner objects; a loaded plan is
 * immutable, so its read-only accessors may be used from several threads at once.
 */
#ifndef GP_PIPELINE_H
#define GP_PIPELINE_H

#include <stdio.h>

#include "gp_canon_json.h"
#include "gp_plugins.h"
#include <jansson.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------------------------------------
 * Diagnostics: collected problems with file:line:col, the source line and a caret.
 * ------------------------------------------------------------------------------------------- */
enum gp_diag_severity { GP_DIAG_ERROR = 0, GP_DIAG_WARNING = 1, GP_DIAG_NOTE = 2 };

struct gp_diag {
    int severity;       /* enum gp_diag_severity */
    const char *file;   /* as given to the loader ("pipelines/x.yaml", "--set") */
    int line, col;      /* 1-based; 0 when unknown */
    const char *msg;    /* "unknown parameter 'R_dd' of stage 'mixture'; did you mean 'R_d'?" */
    const char *hint;   /* NULL or a hint line */
    const char *source; /* NULL or the offending source line (no newline) */
};

struct gp_diags; /* opaque */

/* A collection that keeps at most max_errors errors (0: 100); further errors are counted but
 * dropped. Ownership: caller owns; gp_diags_destroy. NULL when out of memory. */
struct gp_diags *gp_diags_create(size_t max_errors);
void gp_diags_destroy(struct gp_diags *d); /* NULL is a no-op */

/* Register the text of a file so that diagnostics at file:line carry the source line.
 * Ownership: text is copied. */
void gp_diags_set_source(struct gp_diags *d, const char *file, const char *text, size_t len);

/* Add one diagnostic (msg formatted printf-style, hint may be NULL). */
void gp_diags_add(struct gp_diags *d, int severity, const char *file, int line, int col,
                  const char *hint, const char *fmt, ...) GP_PRINTF(7, 8);

/* Number of diagnostics kept, of errors (including dropped ones), of warnings. */
size_t gp_diags_count(const struct gp_diags *d);
size_t gp_diags_error_count(const struct gp_diags *d);
size_t gp_diags_warning_count(const struct gp_diags *d);
/* The i-th kept diagnostic, in the order added. Borrowed until destroy. */
const struct gp_diag *gp_diags_get(const struct gp_diags *d, size_t i);

/*
 * Print every kept diagnostic as
 *     FILE:LINE:COL: error: MESSAGE
 *         SOURCE LINE
 *         ^
 *         hint: HINT
 * then "N more errors not shown" when some were dropped. color: nonzero for ANSI colours.
 */
void gp_diags_print(const struct gp_diags *d, FILE *out, int color);

/* Canonical JSON (gp_canon_json, gp_canon_double): util/gp_canon_json.h. */

/* ---------------------------------------------------------------------------------------------
 * Plan
 * ------------------------------------------------------------------------------------------- */

/* The value of one sweep variable at one task. */
struct gp_sweep_value {
    const char *name; /* sweep variable */
    int is_number;    /* nonzero: number holds the value */
    double number;    /* the numeric value (integers too) */
    const char *text; /* the value as text: "2", "0.1", "mixed" (labels use it) */
    json_t *json;     /* the value itself (integer, real, string, bool); borrowed */
};

/* One point of a node's sweep: the task it names and the node's sweep values there. Two points
 * whose tasks would have the same key (two nodes with the same stage and parameters, a sweep
 * point equal to a fixed node, range values that round alike) name one task: it is planned, run
 * and recorded once, and every point that names it shares its outputs. */
struct gp_plan_point {
    size_t task;       /* index into the plan's tasks */
    const char *node;  /* the node the point belongs to */
    const char *label; /* "mix[R_rho=2,c_bar=0.1]", or "mix" */
    size_t n_values;   /* the node's sweep values at this point, in sweep declaration order */
    const struct gp_sweep_value *const *values; /* (one table per variable, shared) */
};

/* One connected input port of a task: every artifact given to it, in order (the entries of a
 * `needs:` list in the order written, each in sweep order). */
struct gp_plan_input {
    const char *port;                        /* the task's input port name */
    size_t n;                                /* number of entries */
    const size_t *tasks;                     /* per entry: index into the plan's tasks */
    const char *const *from_ports;           /* per entry: the upstream output port */
    const struct gp_plan_point *const *from; /* per entry: the upstream point (its sweep values
                                                are the ones the stage reads) */
};

struct gp__task_src; /* internal */

struct gp_plan_task {
    char key[65];              /* SHA-256 hex of the pre-image (gp_plan_task_preimage) */
    int threads;               /* resources.threads, else a `threads` resource param, else 1 */
    int cpus;                  /* resources.cpus (--cpus-per-task), else threads */
    size_t index;              /* position in gp_plan_task(), topological order */
    const char *node;          /* node name ("mix") */
    size_t node_index;         /* index for gp_plan_node() */
    const char *label;         /* "mix[R_rho=2,c_bar=0.1]", or "mix" when no variables */
    size_t n_labels;           /* every point's label that names this task: labels[0] is */
    const char *const *labels; /* `label`, then the others in plan order */
    const struct gp_stage_desc *desc; /* borrowed from the registry */
    const char *library;              /* absolute path of the stage library */
    /* internal: what gp_plan_task_params and gp_plan_task_preimage make the texts from (a
     * task keeps no texts of its own: they are made again when asked for) */
    const struct gp__task_src *gp__src;
    const long *gp__idx;
    size_t n_values; /* sweep values of this task's first point, in sweep declaration order */
    const struct gp_sweep_value *const *values; /* (one table per variable, shared) */
    size_t n_inputs; /* connected input ports, in the stage's port order, one per port */
    const struct gp_plan_input *inputs;
    double timeout; /* resources.timeout in seconds; 0 = none */
    /* Slurm resources of the node (resources: partition, account, memory, time, cpus), the
     * same for every task of a node and never part of the key. NULL: not given. */
    const char *partition; /* resources.partition */
    const char *account;   /* resources.account */
    const char *memory;    /* resources.memory as sbatch --mem takes it: "4G", "500M", "1024"
                            * (a plain number is MiB); suffix upper-cased */
    const char *time;      /* resources.time, a validated Slurm walltime ("90", "2:00:00",
                            * "1-12:00:00"); NULL: timeout + 1 min when there is a timeout */
};

struct gp_plan_node {
    const char *name;
    const char *stage; /* `use:` */
    const struct gp_stage_desc *desc;
    const char *library;
    int line, col; /* where the node is declared */
    size_t n_vars; /* sweep variables the node varies over, declaration order */
    const char *const *vars;
    size_t n_over; /* `over:` axes */
    const char *const *over;
    size_t n_tasks;      /* its points: tasks[i] is points[i].task, an index into */
    const size_t *tasks; /* gp_plan_task(); a task shared with another point appears in */
    const struct gp_plan_point *points; /* each node that names it */
};

struct gp_plan; /* opaque */

/* The top-level `executor:` of the file: `executor: slurm`, or a mapping
 * `executor: { type: slurm, partition: P, account: A, throttle: N }` of pipeline-wide Slurm
 * defaults (below node resources and command-line options). */
enum gp_plan_executor_type {
    GP_PLAN_EXECUTOR_UNSET = 0, /* no `executor:` in the file */
    GP_PLAN_EXECUTOR_LOCAL = 1,
    GP_PLAN_EXECUTOR_SLURM = 2,
};

struct gp_plan_executor {
    int type;              /* enum gp_plan_executor_type */
    const char *partition; /* NULL: not given */
    const char *account;   /* NULL: not given */
    int throttle;          /* 0: not given */
};

struct gp_plan_options {
    /* --set overrides "VAR=VALUE" or "node.param=VALUE" (VALUE is a YAML flow value),
     * NULL-terminated, may be NULL. Ownership: caller keeps. */
    const char *const *sets;
    /* Cap on the number of tasks (0: 1000000); more is an error. */
    size_t max_tasks;
};

/*
 * Load, validate, expand and key the pipeline at `path` against the stages of `reg`.
 * Every problem found is added to diags (all of them, up to its cap, not just the first).
 * Returns the plan, or NULL when there was at least one error (see diags). Warnings alone do not
 * fail. Ownership: caller owns the plan (gp_plan_destroy); it borrows reg, which must outlive it.
 * opt may be NULL.
 */
struct gp_plan *gp_plan_load(const char *path, const struct gp_plugins *reg,
                             const struct gp_plan_options *opt, struct gp_diags *diags);
/* As gp_plan_load, from text in memory (`path` names it in diagnostics and gives the workspace
 * directory for relative paths). */
struct gp_plan *gp_plan_load_text(const char *path, const char *text, size_t len,
                                  const struct gp_plugins *reg, const struct gp_plan_options *opt,
                                  struct gp_diags *diags);
void gp_plan_destroy(struct gp_plan *plan); /* NULL is a no-op */

const char *gp_plan_name(const struct gp_plan *plan);      /* `name:` */
const char *gp_plan_path(const struct gp_plan *plan);      /* absolute path of the file */
const char *gp_plan_workspace(const struct gp_plan *plan); /* its directory, absolute */
/* The file's `executor:` (type GP_PLAN_EXECUTOR_UNSET when absent); borrowed until destroy. */
const struct gp_plan_executor *gp_plan_executor(const struct gp_plan *plan);

size_t gp_plan_sweep_count(const struct gp_plan *plan);               /* sweep variables */
const char *gp_plan_sweep_name(const struct gp_plan *plan, size_t i); /* declaration order */
int gp_plan_sweep_is_zip(const struct gp_plan *plan);

/* Tasks in topological order (every task after the tasks it needs); borrowed until destroy. */
size_t gp_plan_task_count(const struct gp_plan *plan);
const struct gp_plan_task *gp_plan_task(const struct gp_plan *plan, size_t i);
/* The task with this key (64 hex digits), or NULL. */
const struct gp_plan_task *gp_plan_find_task(const struct gp_plan *plan, const char *key);

/* Nodes in topological order (declaration order among independent nodes). */
size_t gp_plan_node_count(const struct gp_plan *plan);
const struct gp_plan_node *gp_plan_node(const struct gp_plan *plan, size_t i);
const struct gp_plan_node *gp_plan_find_node(const struct gp_plan *plan, const char *name);

/* The sweep value of variable `name` for task t, or NULL when t does not vary over it. */
const struct gp_sweep_value *gp_plan_task_value(const struct gp_plan_task *t, const char *name);
/* The canonical params of task t, {name: {type, value, hashed}}, from which the executors fill
 * the config struct (gp_plugins_cfg_from_json); and its canonical pre-image, the text its key is
 * the SHA-256 of. Made from the plan on each call, byte for byte what was keyed. Ownership: the
 * caller frees the text (free). Errors: NULL when out of memory. Thread-safe (reads the plan
 * only); t must belong to a plan that is not yet destroyed. */
char *gp_plan_task_params(const struct gp_plan_task *t);
char *gp_plan_task_preimage(const struct gp_plan_task *t);
/* The sweep value of variable `name` at point pt, or NULL when its node does not vary over it. */
const struct gp_sweep_value *gp_plan_point_value(const struct gp_plan_point *pt, const char *name);

#ifdef __cplusplus
}
#endif

#endif /* GP_PIPELINE_H */
