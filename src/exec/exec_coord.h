/*
 * exec_coord.h: what every coordinator (local fork pool, Slurm) shares that does not depend on
 * how tasks are launched. Two parts:
 *
 *  - the coordinator core (struct gp_coord): the task graph with one base job per plan task,
 *    the lazily opened, group-committed transaction every event goes through, and the steps of
 *    a run that do not care where tasks run: reconcile the previous run, reuse cached tasks,
 *    record failures, skips and successes (outputs into the object store), start and finish
 *    the run, catch Ctrl-C. An executor keeps its own per-job data (pid, pipe, Slurm job id,
 *    ...) in parallel arrays indexed like c->jobs, and embeds struct gp_coord in its own state;
 *  - small helpers: run ids, the planned-event payload, log tails, file helpers.
 *
 * Everything here is called from the single coordinator thread. Functions are reentrant unless
 * they say otherwise; the core functions touch only the struct gp_coord they are given (and the
 * process-wide stop flag, see gp_coord_catch_signals).
 *
 * Errors: a store failure while recording (begin, append, commit) is reported once on the
 * progress display and sets c->store_failed; from then on no event is appended and the run ends
 * with exit status 2. Functions returning int return 0 on success, -1 on failure (message shown).
 */
#ifndef GP_EXEC_COORD_H
#define GP_EXEC_COORD_H

#include "exec_progress.h"
#include "gp_exec.h"
#include "gp_pipeline.h"
#include "gp_store.h"

#include <jansson.h>
#include <signal.h>
#include <stddef.h>

/* --- the coordinator core ------------------------------------------------------------------ */

enum gp_coord_state {
    GP_COORD_WAIT = 0, /* not started (upstream pending, or ready); also after an interruption */
    GP_COORD_ACTIVE,   /* handed to the executor: running locally, or queued/running in Slurm */
    GP_COORD_DONE,     /* succeeded in this run, or cached */
    GP_COORD_FAILED,
    GP_COORD_SKIPPED, /* an upstream task failed (--keep-going) */
};

/* What every executor knows of one plan task; c->jobs[i] is gp_plan_task(plan, i). */
struct gp_coord_job {
    const struct gp_plan_task *t;
    enum gp_coord_state state;
    int cached;                     /* reused from the store in this run */
    int attempt;                    /* attempts so far (over all runs); the next one is +1 */
    struct gp_store_artifact *arts; /* owned; after success or from the cache */
    size_t n_arts;
    size_t n_unmet; /* upstream tasks not done yet */
    size_t *down;   /* owned; indices of the downstream tasks */
    size_t n_down;
};

struct gp_coord;

/*
 * Executor hook, called by gp_coord_fail() before the task's state changes and before
 * task_failed is appended: release what the executor holds for job i and add its own fields to
 * the payload (not consumed). NULL: nothing to do.
 */
typedef void (*gp_coord_fail_fn)(struct gp_coord *c, size_t i, json_t *payload);

struct gp_coord {
    const struct gp_plan *plan;        /* borrowed */
    struct gp_store *store;            /* borrowed; a WRITE handle */
    const struct gp_exec_options *opt; /* borrowed */
    struct gp_progress *progress;      /* owned */
    struct gp_coord_job *jobs;         /* owned; n of them */
    size_t n;
    int in_txn;         /* a transaction is open ... */
    double txn_started; /* ... since then (gp_coord_mono) */
    int store_failed;   /* a store error happened: nothing more is recorded */
    int commit_unsure;  /* the commit that failed did so while syncing: it may count */
    int failure_seen;   /* some task failed (without --keep-going no new task starts) */
    double t0;          /* when gp_coord_init ran (gp_coord_mono) */
    char run_id[64];
    char host[256];
    struct gp_exec_summary sum;
    gp_coord_fail_fn on_fail;
};

/*
 * Set up c for a run of plan on store: a new run id, the host name, the progress display
 * (n_slots as gp_progress_create) and the task graph (gp_coord_build_graph). Returns 0, or -1
 * when out of memory; call gp_coord_destroy() in both cases.
 */
int gp_coord_init(struct gp_coord *c, const struct gp_plan *plan, struct gp_store *store,
                  const struct gp_exec_options *opt, size_t n_slots);
/* Free what c owns (jobs, their artifacts and downstream lists, the progress display). Copies
 * the run id into c->sum.run_id. Does not commit: call gp_coord_flush(c, 0) first. */
void gp_coord_destroy(struct gp_coord *c);

/* Fill c->jobs[i].t, .down and .n_unmet from the plan's inputs (c->jobs zeroed). Returns -1
 * when out of memory. Called by gp_coord_init. */
int gp_coord_build_graph(struct gp_coord *c);

/*
 * Append an event of `kind` for task `key` (NULL: a run event), opening the transaction lazily.
 * Consumes payload (NULL: {}). After a store failure it only drops the payload.
 */
void gp_coord_emit(struct gp_coord *c, const char *kind, const char *key, json_t *payload);

/* Commit the open transaction if it is older than `max_age` seconds (0: now). Batching the
 * events and object flushes of many short tasks into one commit every 50 ms is what keeps the
 * per-task overhead far below the cost of two fsyncs. */
void gp_coord_flush(struct gp_coord *c, double max_age);

/* Job i is done (succeeded or cached): its downstream jobs have one unmet upstream fewer. */
void gp_coord_mark_done(struct gp_coord *c, size_t i);

/* Record every waiting job downstream of i, transitively, as task_skipped. */
void gp_coord_skip_downstream(struct gp_coord *c, size_t i);

/*
 * Job i failed: the executor's hook, state FAILED, payload["wall_s"] = wall, task_failed
 * (consumes payload), the progress line (slot as gp_progress_finished; message shown), and with
 * --keep-going the skips downstream.
 */
void gp_coord_fail(struct gp_coord *c, size_t i, size_t slot, json_t *payload, const char *message,
                   double wall);
/* gp_coord_fail with the payload {"status": status, "error": message}. */
void gp_coord_fail_status(struct gp_coord *c, size_t i, size_t slot, const char *status,
                          const char *message, double wall);

/* A task killed by signal sig: "signal", "signal_name" and status EINTERNAL into payload p, and
 * "crashed with SIGSEGV[: err]" into msg. */
void gp_coord_crash_payload(json_t *p, int sig, const char *err, char *msg, size_t size);

/*
 * gp_coord_fail for a task that ran: payload p (consumed) gets "error" = msg and "log_tail" =
 * the last 20 lines of log_path, or of fallback_log (may be NULL) when the task log is empty;
 * the message shown is "msg (log: log_path)".
 */
void gp_coord_fail_logged(struct gp_coord *c, size_t i, size_t slot, json_t *p, const char *msg,
                          const char *log_path, const char *fallback_log, double wall);

/*
 * Job i's attempt ended with an OK outcome: move its outputs from attempt_dir into the object
 * store (gp_coord_collect_outputs), append task_succeeded {artifacts, metrics (the outcome's, or
 * []), wall_s, host (NULL: c->host)} plus the fields of `extra` (consumed; may be NULL), mark it
 * done, show it and remove its scratch directory. When an output is missing or bad it records
 * the failure instead (gp_coord_fail) and returns -1; 0 when it succeeded. attempt_dir and the
 * outcome are left for the caller.
 */
int gp_coord_succeed(struct gp_coord *c, size_t i, size_t slot, const char *attempt_dir,
                     const json_t *outcome, double wall, const char *host, json_t *extra);

/*
 * For every job still waiting: reuse its cached result when the store has one whose objects
 * are present with the recorded size and fingerprint (re-hashed where the fingerprint does not
 * hold; --verify-cache: always), else note its attempts and append task_planned for a
 * new key and count it as pending. Cache hits are recorded as tasks_cached events of up to
 * GP_COORD_CACHED_CHUNK keys. Sets c->sum.cached. Returns -1 on a store error or out of memory.
 */
#define GP_COORD_CACHED_CHUNK 4096
int gp_coord_plan_cache(struct gp_coord *c);

/* An unfinished task of an earlier run: its last task_started. Strings may be NULL. */
struct gp_coord_unfinished {
    const char *key, *run_id, *host;
    const char *pid;       /* as text */
    const char *slurm_job; /* "123_4" for a Slurm task */
    const char *dir;       /* its attempt directory (Slurm) */
    int attempt;
};
/* Executor hook: take over the unfinished task u (e.g. track its Slurm job); return 1 if it
 * did (it appends its own event), 0 to have it recorded as task_interrupted. */
typedef int (*gp_coord_adopt_fn)(struct gp_coord *c, const struct gp_coord_unfinished *u);

/*
 * Settle what earlier coordinators left unfinished. Call it after gp_coord_run_started(), on the
 * WRITE handle (its lock proves no other coordinator is active on the store): every other run
 * still recorded as running gets run_interrupted (with its recorded counts); every task whose
 * last event is task_started is offered to `adopt` (may be NULL), else recorded as
 * task_interrupted. One note counts each kind. Returns -1 on a store error.
 */
int gp_coord_reconcile(struct gp_coord *c, gp_coord_adopt_fn adopt);

/* Append run_started (pipeline, file, argv, host, pid, granpipe, n_tasks, and "executor" unless
 * NULL) and turn on the store's group sync. */
void gp_coord_run_started(struct gp_coord *c, const char *executor);

/*
 * End of the run: commit what was emitted, take the counts of c->sum (ran, cached, failed,
 * skipped, interrupted) from the outcomes the store holds for this run (the run_tasks view: after
 * a failed write they are fewer than the coordinator saw, and a note says how many are missing),
 * append run_finished (status, those counts with `extra_counts` merged in (consumed; may be
 * NULL), wall_s), commit, and print the final line with the same counts. Returns the number of
 * tasks that did not run.
 */
size_t gp_coord_run_finished(struct gp_coord *c, json_t *extra_counts);

/* The note for tasks left after the first failure (without --keep-going), c->sum.stopped, and
 * gp_exec_run's exit status: 2 store error, 130 stopped, 1 failures or tasks not run, else 0. */
int gp_coord_exit_status(struct gp_coord *c, size_t not_run);

/* The artifact of job j on output port `port`, or NULL. */
const struct gp_store_artifact *gp_coord_artifact_of(const struct gp_coord_job *j,
                                                     const char *port);

/*
 * The object paths of job i's inputs, flattened in plan order (port by port, upstream by
 * upstream): *paths holds *n of them (malloc'd) and *ptrs points to each, NULL-terminated
 * (malloc'd); the caller frees both. Returns NULL, or a message for a task failure (a static
 * buffer, valid until the next call: not reentrant) with nothing allocated.
 */
const char *gp_coord_input_paths(const struct gp_coord *c, size_t i, char (**paths)[4096],
                                 const char ***ptrs, size_t *n);

/* "STORE/scratch/<key>", the scratch directory of task `key`, into buf. */
void gp_coord_scratch_path(const struct gp_coord *c, const char *key, char *buf, size_t size);

/* --- Ctrl-C ------------------------------------------------------------------------------ */

/* Nonzero (the signal number) once SIGINT, SIGTERM or SIGHUP arrived during a run. */
extern volatile sig_atomic_t gp_coord_stop;

struct gp_coord_signals {
    struct sigaction old_int, old_term, old_hup;
};
/* Clear gp_coord_stop and catch SIGINT/SIGTERM/SIGHUP into it (no SA_RESTART: a blocking
 * poll() or nanosleep() returns EINTR); the previous handlers go to *old. Process-wide: one
 * run at a time. */
void gp_coord_catch_signals(struct gp_coord_signals *old);
void gp_coord_restore_signals(const struct gp_coord_signals *old);

/* --- helpers ------------------------------------------------------------------------------- */

/* Monotonic clock in seconds. */
double gp_coord_mono(void);

/* A new run id "20250101T120000Z-12345-abcd" into buf (at least 64 bytes). */
void gp_coord_run_id(char *buf, size_t size);

/* This machine's host name (or "localhost"), NUL-terminated. */
void gp_coord_host(char *buf, size_t size);

/* The command line as a JSON array (new reference). */
json_t *gp_coord_argv_json(int argc, char **argv);

/* The task_planned payload of t (new reference). */
json_t *gp_coord_planned_payload(const struct gp_plan *plan, const struct gp_plan_task *t);

/* The last `max_lines` lines of the file at path (at most 4 KiB); "" when it cannot be read.
 * Caller frees; NULL only when out of memory. */
char *gp_coord_log_tail(const char *path, size_t max_lines);

/* Remove path (an attempt or scratch directory, a file) inside the store with gp_store_remove():
 * no link in it is followed, so a link a stage planted loses no file outside. A failure is a
 * warning on the progress display. */
void gp_coord_remove(struct gp_coord *c, const char *path);

/* "SIGSEGV", "SIGKILL", ... or "signal". Static string. */
const char *gp_coord_signal_name(int sig);

/* "dir/name.ext", malloc'd; NULL when out of memory. */
char *gp_coord_path_join(const char *dir, const char *name, const char *ext);

/*
 * Move every output of a finished attempt of a `desc` task from attempt_dir (files
 * "<port>.<format>") into the object store. On success returns 0, *arts is a malloc'd array of
 * *n_arts artifacts (caller frees) and *arts_json the task_succeeded "artifacts" array (new
 * reference). On failure returns -1 with a message in msg and the failure status name ("EFORMAT",
 * "EIO", "ENOMEM") in *status; nothing is allocated. Objects already put stay (dedup makes them
 * harmless).
 */
int gp_coord_collect_outputs(struct gp_store *store, const struct gp_stage_desc *desc,
                             const char *attempt_dir, struct gp_store_artifact **arts,
                             size_t *n_arts, json_t **arts_json, const char **status, char *msg,
                             size_t msg_size);

#endif /* GP_EXEC_COORD_H */
