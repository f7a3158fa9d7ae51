/*
 * exec_task.h: what one task needs to run in a worker process, independent of how it was
 * planned (local fork pool today, `granpipe worker` under Slurm later), and the host API table
 * the stage sees while it runs.
 *
 * A struct gp_exec_task_spec is filled by the coordinator before fork() (or by the worker from
 * the store) and only read afterwards. gp_exec_task_run() runs the stage's lifecycle in the
 * calling process and writes the outcome file; it is meant to be called in a child process,
 * which then exits with its return value.
 */
#ifndef GP_EXEC_TASK_H
#define GP_EXEC_TASK_H

#include <granpipe/stage.h>

#include <stddef.h>

/* One sweep variable's value as seen by a fan-in consumer (api->input_sweep_value). */
struct gp_exec_sweepval {
    const char *name;
    double value;
    int is_number;
};

/* The artifacts feeding one input port. */
struct gp_exec_input {
    const char *port;
    size_t n;
    const char *const *paths;                    /* n read-only artifact paths */
    const struct gp_exec_sweepval *const *sweep; /* n arrays of n_sweep[i] values, or NULL */
    const size_t *n_sweep;
};

/* One output port and the temporary file the stage writes it to. */
struct gp_exec_output {
    const char *port;
    const char *path;
};

struct gp_exec_task_spec {
    const char *key;   /* 64 hex digits */
    const char *label; /* "sim[R_rho=2,c_bar=0.1]" */
    const struct gp_stage_desc *desc;
    const void *cfg; /* filled config, desc->cfg_size bytes */
    const struct gp_exec_input *inputs;
    size_t n_inputs;
    const struct gp_exec_output *outputs;
    size_t n_outputs;
    const char *scratch_dir;  /* exists; survives interrupted attempts */
    const char *outcome_path; /* where the outcome JSON is written (atomically) */
    int threads;              /* >= 1 */
    int progress_fd;          /* pipe to the coordinator, or -1 */
    int durable_outcome;      /* fsync the outcome file (a worker whose coordinator may be gone);
                                 the local coordinator reads it at once and needs no fsync */
    const char *host_version;
};

/* Outcome file (JSON, written to a temporary name, fsynced and renamed to outcome_path):
 *   {"status": "OK"|"EINVAL"|..., "error": "message"|null, "wall_s": x,
 *    "metrics": [{"name": n, "value": x, "unit": u}, ...],
 *    "outputs": [{"port": p, "path": file}, ...]}            (outputs that exist after run)
 * With durable_outcome the outputs and the outcome file are fsynced before the rename. */

/*
 * Run the stage lifecycle (create, run, destroy) for `spec` in this process, record metrics
 * and the error message through the host API, and write the outcome file. Installs a SIGTERM
 * handler that makes api->should_stop() return nonzero. Returns the stage's gp_status (GP_OK on
 * success), or GP_EIO if the outcome file could not be written. Not thread-safe; call once per
 * process.
 */
int gp_exec_task_run(const struct gp_exec_task_spec *spec);

/* Name of a status code ("OK", "EINVAL", ...) and its text; "UNKNOWN" for other values. */
const char *gp_exec_status_name(int status);
const char *gp_exec_status_text(int status);
/* Parse a status name back; returns GP_EINTERNAL for an unknown name. */
int gp_exec_status_parse(const char *name);

#endif /* GP_EXEC_TASK_H */
