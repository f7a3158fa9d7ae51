/*
 * exec_slurm.h: the pieces of the Slurm executor: job states, running the Slurm commands
 * (sbatch, squeue, sacct) and the task spec files that tell `granpipe worker` what to run.
 *
 * Layout under the store directory (a shared file system; not tmp/, which a WRITE open empties
 * while jobs may still run):
 *     slurm/<key>-<attempt>/spec.json      the task spec (coordinator)
 *     slurm/<key>-<attempt>/<port>.<fmt>   outputs, outcome.json, exit.json (worker)
 *     slurm/arrays/<run>-<n>.sh, .list     one batch script and spec list per job array
 *     slurm/out/<array>_<index>.out        Slurm's stdout/stderr of the job (before the worker
 *                                          redirects to logs/<key>.log)
 *
 * Single-threaded; reentrant.
 */
#ifndef GP_EXEC_SLURM_H
#define GP_EXEC_SLURM_H

#include "gp_pipeline.h"
#include "gp_store.h"

#include <jansson.h>
#include <stddef.h>

enum gp_slurm_state {
    GP_SLURM_UNKNOWN = 0, /* a state we do not know: treated as still active */
    GP_SLURM_PENDING,     /* also CONFIGURING, REQUEUED, REQUEUE_HOLD, SUSPENDED, RESIZING */
    GP_SLURM_RUNNING,     /* also COMPLETING, SIGNALING, STAGE_OUT */
    GP_SLURM_COMPLETED,
    GP_SLURM_FAILED,
    GP_SLURM_TIMEOUT,
    GP_SLURM_OUT_OF_MEMORY,
    GP_SLURM_NODE_FAIL,
    GP_SLURM_CANCELLED,
    GP_SLURM_PREEMPTED,
    GP_SLURM_BOOT_FAIL,
    GP_SLURM_DEADLINE,
    GP_SLURM_VANISHED, /* neither squeue nor sacct knows the job */
};

/* Parse a state as squeue %T or sacct State print it ("CANCELLED by 0" is CANCELLED). */
enum gp_slurm_state gp_slurm_state_parse(const char *text);
const char *gp_slurm_state_name(enum gp_slurm_state st);
/* 1 for states after which the job no longer runs. */
int gp_slurm_state_terminal(enum gp_slurm_state st);

/*
 * Run argv (argv[0] looked up on PATH) with stdin from /dev/null, and capture its stdout and
 * stderr (each up to 4 MiB; malloc'd, NUL-terminated; *err may be NULL to discard). Kills it
 * after timeout_s. Returns the exit status (0-255), 128+signal, or -1 if it could not run
 * (errno set; ENOENT: not on PATH).
 */
int gp_slurm_command(char *const *argv, double timeout_s, char **out, char **err);

/*
 * Write the spec file of plan task t to `path` (atomically): key, label, stage, stage_version,
 * library, params (the canonical params JSON), inputs (per port: artifact paths and the upstream
 * sweep values), outputs (attempt_dir/<port>.<format>), scratch_dir, outcome, exit and log
 * paths, threads, timeout and attempt. input_paths: the flattened object paths of t's inputs in
 * plan order. Returns 0 or -1 (errno).
 */
int gp_slurm_spec_write(const struct gp_plan *plan, const struct gp_plan_task *t, const char *path,
                        const char *attempt_dir, const char *scratch_dir, const char *log_path,
                        const char *const *input_paths, int attempt);

/* Single-quote s for /bin/sh into buf; -1 if it does not fit. */
int gp_slurm_shell_quote(const char *s, char *buf, size_t size);

#endif /* GP_EXEC_SLURM_H */
