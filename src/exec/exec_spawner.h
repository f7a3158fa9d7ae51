/*
 * exec_spawner.h: the process that forks task processes for the local coordinator.
 *
 * Forking the coordinator itself for every task is slow once it holds a large plan and a warm
 * SQLite cache: after each fork, every page it writes costs a copy-on-write fault (with a TLB
 * shoot-down), which grows the per-task overhead with the size of the sweep. The spawner is
 * forked once, right after the plan is loaded, so it shares the plan (descriptors, filled
 * configs) read-only and stays small; it forks each task on request and reports its pid and
 * exit status. Requests and replies travel over a SOCK_SEQPACKET socket pair; the task's
 * progress pipe is passed along with SCM_RIGHTS. The spawner dies with the coordinator
 * (PR_SET_PDEATHSIG), and tasks die with the spawner.
 *
 * Not thread-safe; one spawner per run.
 */
#ifndef GP_EXEC_SPAWNER_H
#define GP_EXEC_SPAWNER_H

#include "gp_pipeline.h"

#include <stddef.h>
#include <sys/types.h>

enum gp_spawn_reply_kind { GP_SPAWN_STARTED = 1, GP_SPAWN_EXITED = 2, GP_SPAWN_FAILED = 3 };

struct gp_spawn_reply {
    uint32_t kind;  /* enum gp_spawn_reply_kind */
    uint32_t task;  /* plan task index */
    int32_t pid;    /* STARTED, EXITED */
    int32_t status; /* EXITED: the wait status; FAILED: an errno value */
};

struct gp_spawn_request {
    size_t task; /* plan task index */
    int attempt;
    const char *attempt_dir; /* exists; outputs and outcome.json go here */
    const char *scratch_dir; /* exists */
    const char *log_path;
    const char *const *input_paths; /* flattened over the task's inputs, in plan order */
    size_t n_input_paths;
    int progress_fd; /* write end of the task's progress pipe (sent, not closed) */
};

struct gp_spawner;

/* Fork the spawner for `plan` (which must stay loaded and unchanged). Returns NULL and sets
 * errno on failure. */
struct gp_spawner *gp_spawner_start(const struct gp_plan *plan);

/* The socket to poll for replies (POLLIN). */
int gp_spawner_fd(const struct gp_spawner *sp);

/* Ask for a task to be started; the reply (STARTED or FAILED) comes later. Returns 0, or -1
 * with errno (the spawner is gone, the request does not fit). */
int gp_spawner_request(struct gp_spawner *sp, const struct gp_spawn_request *req);

/* Read one reply if there is one: 1 and *out filled, 0 if none is ready, -1 if the spawner is
 * gone. */
int gp_spawner_read(struct gp_spawner *sp, struct gp_spawn_reply *out);

/* Close the socket (the spawner exits once its tasks are done) and reap it. */
void gp_spawner_stop(struct gp_spawner *sp);

#endif /* GP_EXEC_SPAWNER_H */
