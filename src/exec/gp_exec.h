/*
 * gp_exec.h: running a plan. The coordinator is the only process that writes the store: it
 * decides what is cached, forks one child per task to run (crash isolation), ingests each
 * child's outcome file and artifacts, and appends the events. Workers never open the database.
 *
 * Single-threaded; one run per process at a time (it installs SIGINT/SIGTERM/SIGHUP handlers for
 * the duration of gp_exec_run and restores them afterwards).
 */
#ifndef GP_EXEC_H
#define GP_EXEC_H

#include "gp_pipeline.h"
#include "gp_plugins.h"
#include "gp_store.h"

#include <stdio.h>

/* Why a task will run, or that it will not (gp_exec_classify). */
enum gp_exec_reason {
    GP_EXEC_CACHED = 0,     /* reusable result with its objects present */
    GP_EXEC_NEW,            /* key never seen: parameters, inputs or stage changed */
    GP_EXEC_FAILED_BEFORE,  /* last attempt failed */
    GP_EXEC_INTERRUPTED,    /* last attempt never finished (crash, kill, Ctrl-C) */
    GP_EXEC_PLANNED_BEFORE, /* planned or skipped before, never ran */
    GP_EXEC_OBJECT_MISSING, /* succeeded before, but an artifact is gone or damaged (or gc'd) */
};

const char *gp_exec_reason_text(enum gp_exec_reason r);

/*
 * For each task of plan, whether it is cached and otherwise why it must run; reasons[i] for
 * gp_plan_task(plan, i). deep: re-hash cached artifacts instead of checking their size only.
 * Uses one snapshot of the cache. Returns GP_OK or a store error (err).
 */
int gp_exec_classify(const struct gp_plan *plan, struct gp_store *store, int deep,
                     enum gp_exec_reason *reasons, struct gp_store_err *err);

/* Where tasks run. */
enum gp_exec_executor {
    GP_EXEC_LOCAL = 0, /* forked processes on this machine (exec_local.c) */
    GP_EXEC_SLURM = 1, /* one `granpipe worker` per task in Slurm job arrays (exec_slurm.c) */
};

/* Slurm submission and tracking (docs/slurm.md). Zero/NULL fields take the defaults noted. */
struct gp_exec_slurm {
    const char *partition; /* --partition (NULL: the cluster's default) */
    const char *account;   /* --account (NULL: none) */
    const char *mem;       /* --mem, e.g. "4G" (NULL: the partition's default) */
    const char *time;      /* --time for every job (NULL: resources.timeout + 1 min, else none) */
    int cpus_per_task;     /* --cpus-per-task (0: the task's resources.threads) */
    int throttle;          /* at most N elements of an array at once (`%N`; 0: no limit) */
    int requeue;           /* let Slurm requeue jobs itself (default 0: --no-requeue) */
    int max_resubmit;      /* resubmissions after NODE_FAIL/PREEMPTED/BOOT_FAIL/vanished (-1: 2) */
    double poll_min_s;     /* squeue polling backoff: first interval (0: 1 s) ... */
    double poll_max_s;     /* ... growing to this while nothing changes (0: 30 s) */
    double grace_s;        /* wait for an outcome file after a job ended or vanished (0: 60 s) */
    const char *worker;    /* the granpipe executable jobs run (NULL: this process's own) */
};

struct gp_exec_options {
    enum gp_exec_executor executor;
    const struct gp_exec_slurm *slurm; /* with GP_EXEC_SLURM; NULL: all defaults */
    int cores;           /* core budget (-j); a task takes resources.threads of it; >= 1 */
    int keep_going;      /* on failure, go on with independent tasks; dependents are skipped */
    int deep_verify;     /* re-hash cached artifacts before reusing them */
    int tty;             /* live progress display on `out` */
    FILE *out;           /* progress and messages (stderr) */
    double kill_grace_s; /* SIGTERM -> SIGKILL delay for timeouts and Ctrl-C (default 10) */
    int argc;            /* command line, recorded in run_started */
    char **argv;
};

struct gp_exec_summary {
    size_t ran, cached, failed, skipped, interrupted;
    int stopped; /* Ctrl-C or a termination signal stopped the run */
    char run_id[64];
};

/*
 * Run or resume `plan` against the WRITE handle `store`. Returns 0 when every task succeeded or
 * was cached, 1 when some failed or were skipped, 2 for a store or system error (message on
 * opt->out), 130 when stopped by a signal. Fills *sum if not NULL.
 */
int gp_exec_run(const struct gp_plan *plan, struct gp_store *store,
                const struct gp_exec_options *opt, struct gp_exec_summary *sum);

/*
 * The Slurm coordinator behind gp_exec_run(): the same contract and exit statuses, except that
 * a signal stops the coordinator only: queued and running jobs go on, and the next run adopts
 * them (130 is returned).
 */
int gp_exec_run_slurm(const struct gp_plan *plan, struct gp_store *store,
                      const struct gp_exec_options *opt, struct gp_exec_summary *sum);

/*
 * `granpipe worker`: run the task described by the spec file at spec_path (written by the Slurm
 * coordinator) in a child process, write its outcome file and, last, its exit file (both
 * atomically and fsynced), and return the process exit status (0 when the task succeeded).
 * Never opens the store. Messages go to err.
 */
int gp_exec_worker(const char *spec_path, const struct gp_plugins *reg, FILE *err);

/* The granpipe version string recorded in events and artifacts. */
const char *gp_exec_version(void);

#endif /* GP_EXEC_H */
