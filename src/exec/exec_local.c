/*
 * exec_local.c: the local coordinator. Reconciles what an earlier run left unfinished, reuses
 * cached tasks, forks a child per task to run (at most `cores` cores busy), ingests outcomes and
 * artifacts, handles timeouts, failures (--keep-going) and Ctrl-C, and appends every event.
 *
 * Commit protocol per finished task: the child writes its outputs and its outcome file under
 * tmp/; the coordinator moves each output into objects/ (fsync, hash, rename, fsync dir), then
 * appends task_succeeded; events are group-committed once per loop iteration. A crash at any
 * point leaves either no success record (the task runs again; its objects are reused by hash)
 * or a complete one.
 */
#include "exec_coord.h"
#include "exec_progress.h"
#include "exec_spawner.h"
#include "exec_task.h"
#include "gp_exec.h"

#include <errno.h>
#include <fcntl.h>
#include <jansson.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

/* What the local executor keeps per task beyond its base job (c->base.jobs[i]): c->lj[i]. */
struct ljob {
    pid_t pid;
    int fd; /* progress pipe, -1 when closed */
    double started, deadline, kill_at;
    int timed_out, term_sent;
    size_t slot; /* while running: index into coord.slots */
};

/* What a running task needs beyond its job: kept per slot (a handful), not per task (10^4+). */
struct slot {
    int used;
    char buf[512]; /* partial progress line */
    size_t buf_len;
    char attempt_dir[4096];
};

struct coord {
    struct gp_coord base;
    struct ljob *lj;
    struct gp_spawner *spawner;
    int spawner_gone;
    struct slot *slots;
    size_t n_slots;
    int cores_busy;
    size_t n_running;
    char why[600]; /* the message of a launch that failed */
};

const char *gp_exec_version(void)
{
    return GP_VERSION;
}

static int threads_of(const struct gp_plan_task *t)
{
    return t->threads > 0 ? t->threads : 1;
}

/* Prior wall-time estimates from the store's history, for the first ETA, per pipeline node (a
 * node's tasks share a stage and its preset; a stage's tasks may not: the mean of quick heaps
 * says little of paper heaps, so the stage's own mean is only a fallback, behind what running
 * tasks of the node project): only for the nodes that have tasks to run (a no-op resume asks
 * nothing), from at most 200 succeeded tasks found through the (stage, status) index (never a
 * scan of every task), each counted by its wall time over all attempts where the stage reports
 * it (GP_SQL_TASK_WALL). */
static int estimate_row(void *ctx, const struct gp_store_row *row)
{
    double *mean = ctx;
    if (row->n == 1 && row->type[0] != GP_STORE_NULL) *mean = row->rval[0];
    return 0;
}

/* The mean wall time of stage's succeeded tasks of pipeline node `node` (NULL: of any node), -1
 * when there are none. */
static double history_mean(struct coord *c, const char *stage, const char *node)
{
    char sql[512];
    snprintf(sql, sizeof sql,
             "SELECT avg(w) FROM (SELECT " GP_SQL_TASK_WALL " AS w FROM tasks t WHERE "
             "stage = '%s'%s%s%s AND status = 'succeeded' AND wall_s > 0 LIMIT 200)",
             stage, node ? " AND node = '" : "", node ? node : "", node ? "'" : "");
    double mean = -1.0;
    if (gp_store_query_rows(c->base.store, sql, NULL, estimate_row, &mean, NULL) != GP_OK)
        return -1.0;
    return mean > 0 ? mean : -1.0;
}

static void load_estimates(struct coord *c)
{
    const char *asked[64];
    size_t n_asked = 0;
    for (size_t i = 0; i < c->base.n && n_asked < 64; i++) {
        const struct gp_coord_job *j = &c->base.jobs[i];
        const char *stage = j->t->desc->name, *node = j->t->node;
        int seen = j->state != GP_COORD_WAIT || strchr(stage, '\'') || strchr(node, '\'');
        for (size_t k = 0; k < n_asked && !seen; k++) seen = strcmp(asked[k], node) == 0;
        if (seen) continue;
        asked[n_asked++] = node;
        double mean = history_mean(c, stage, node);
        if (mean > 0)
            gp_progress_set_estimate(c->base.progress, node, mean);
        else if ((mean = history_mean(c, stage, NULL)) > 0)
            gp_progress_set_fallback(c->base.progress, node, mean);
    }
}

/* --- launching ---------------------------------------------------------------------------- */

/* The request for job i: its attempt directory, scratch directory, log and the object paths of
 * its inputs (*paths and r->input_paths: the caller frees them). Returns NULL, or a message for
 * a task failure. */
static const char *launch_prepare(struct coord *c, size_t i, struct gp_spawn_request *r,
                                  char (**paths)[4096], char *scratch, char *log_path)
{
    struct gp_coord_job *j = &c->base.jobs[i];
    struct gp_store *store = c->base.store;
    const struct gp_plan_task *t = j->t;
    const char **ptrs = NULL;
    size_t n_art = 0;
    const char *problem = gp_coord_input_paths(&c->base, i, paths, &ptrs, &n_art);
    if (problem) return problem;
    r->input_paths = ptrs;
    j->attempt++;
    char name[128];
    snprintf(name, sizeof name, "%s-%d", t->key, j->attempt);
    struct slot *sl = &c->slots[c->lj[i].slot];
    /* the directories and the log a stage process gets are real ones inside the store */
    char rel[160];
    struct gp_store_err err = {{0}};
    snprintf(rel, sizeof rel, "tmp/%s", name);
    if (gp_store_mkdir(store, rel, sl->attempt_dir, sizeof sl->attempt_dir, &err) != GP_OK)
        return snprintf(c->why, sizeof c->why, "cannot create the task's temporary directory: %s",
                        err.msg),
               c->why;
    gp_coord_scratch_path(&c->base, t->key, scratch, 4096);
    if (gp_store_mkdir(store, scratch, NULL, 0, &err) != GP_OK)
        return snprintf(c->why, sizeof c->why, "cannot create the task's scratch directory: %s",
                        err.msg),
               c->why;
    if (gp_store_log_path(store, t->key, log_path, 4096) != GP_OK)
        return "cannot name the task's log file";
    int log_fd = gp_store_open_file(store, log_path, O_WRONLY | O_CREAT | O_APPEND, 0644, &err);
    if (log_fd < 0)
        return snprintf(c->why, sizeof c->why, "cannot open the task's log: %s", err.msg), c->why;
    close(log_fd);
    r->task = t->index;
    r->attempt = j->attempt;
    r->attempt_dir = sl->attempt_dir;
    r->scratch_dir = scratch;
    r->log_path = log_path;
    r->n_input_paths = n_art;
    return NULL;
}

static size_t take_slot(struct coord *c)
{
    for (size_t i = 0; i < c->n_slots; i++)
        if (!c->slots[i].used) {
            c->slots[i].used = 1;
            c->slots[i].buf_len = 0;
            return i;
        }
    return 0; /* not reached: n_slots exceeds the most tasks that can run at once */
}

static void launch(struct coord *c, size_t i)
{
    struct gp_coord_job *j = &c->base.jobs[i];
    struct ljob *l = &c->lj[i];
    struct gp_spawn_request r = {0};
    char(*paths)[4096] = NULL;
    char scratch[4096], log_path[4096];
    l->slot = take_slot(c);
    const char *problem = launch_prepare(c, i, &r, &paths, scratch, log_path);
    int pfd[2] = {-1, -1};
    if (!problem && pipe(pfd) != 0) problem = "cannot create a pipe";
    if (!problem) {
        fcntl(pfd[0], F_SETFD, FD_CLOEXEC);
        fcntl(pfd[0], F_SETFL, O_NONBLOCK);
        r.progress_fd = pfd[1];
        if (gp_spawner_request(c->spawner, &r) != 0) problem = "the task spawner is gone";
        close(pfd[1]);
    }
    free(paths);
    free((void *)r.input_paths);
    if (problem) {
        if (pfd[0] >= 0) close(pfd[0]);
        c->slots[l->slot].used = 0;
        gp_coord_fail_status(&c->base, i, l->slot, "EINTERNAL", problem, 0);
        return;
    }
    l->pid = 0; /* known when the spawner says STARTED */
    l->fd = pfd[0];
    j->state = GP_COORD_ACTIVE;
    l->started = gp_coord_mono();
    l->deadline = j->t->timeout > 0 ? l->started + j->t->timeout : 0;
    l->kill_at = 0;
    l->timed_out = l->term_sent = 0;
    c->cores_busy += threads_of(j->t);
    c->n_running++;
    gp_progress_started(c->base.progress, l->slot, j->t->node, j->t->label);
}

static int can_launch(const struct coord *c, const struct gp_coord_job *j)
{
    return c->n_running == 0 || c->cores_busy + threads_of(j->t) <= c->base.opt->cores;
}

static void launch_ready(struct coord *c)
{
    if (gp_coord_stop || c->base.store_failed || (c->base.failure_seen && !c->base.opt->keep_going))
        return;
    for (size_t i = 0; i < c->base.n; i++) {
        struct gp_coord_job *j = &c->base.jobs[i];
        if (j->state != GP_COORD_WAIT || j->n_unmet) continue;
        if (!can_launch(c, j)) return; /* keep topological order: no overtaking by size */
        launch(c, i);
    }
}

/* --- finishing ---------------------------------------------------------------------------- */

/* A running job ends: give back its cores, its progress pipe and its slot. */
static void release_running(struct coord *c, size_t i)
{
    struct ljob *l = &c->lj[i];
    c->cores_busy -= threads_of(c->base.jobs[i].t);
    c->n_running--;
    if (l->fd >= 0) {
        close(l->fd);
        l->fd = -1;
    }
    c->slots[l->slot].used = 0;
}

/* The task_failed payload and message of a task that ended without an OK outcome. */
static void fail_ended(struct coord *c, size_t i, int wstatus, const json_t *outcome,
                       const char *status, const char *log_path, double wall)
{
    const struct gp_coord_job *j = &c->base.jobs[i];
    json_t *p = json_object();
    char msg[1024];
    const char *err = outcome ? json_string_value(json_object_get(outcome, "error")) : NULL;
    if (c->lj[i].timed_out) {
        snprintf(msg, sizeof msg, "timed out after %.0f s (resources.timeout)", j->t->timeout);
        json_object_set_new(p, "timeout", json_true());
        json_object_set_new(p, "status", json_string("ETIMEDOUT"));
    } else if (WIFSIGNALED(wstatus)) {
        gp_coord_crash_payload(p, WTERMSIG(wstatus), err, msg, sizeof msg);
    } else {
        snprintf(msg, sizeof msg, "%s", err ? err : "the task exited without an outcome");
        json_object_set_new(p, "exit_code", json_integer(WEXITSTATUS(wstatus)));
        json_object_set_new(p, "status", json_string(status ? status : "EINTERNAL"));
    }
    gp_coord_fail_logged(&c->base, i, c->lj[i].slot, p, msg, log_path, NULL, wall);
}

static void ingest(struct coord *c, size_t i, int wstatus)
{
    struct gp_coord_job *j = &c->base.jobs[i];
    struct ljob *l = &c->lj[i];
    double wall = gp_coord_mono() - l->started;
    char outcome_path[4200], log_path[4096];
    const char *attempt_dir = c->slots[l->slot].attempt_dir;
    snprintf(outcome_path, sizeof outcome_path, "%s/outcome.json", attempt_dir);
    gp_store_log_path(c->base.store, j->t->key, log_path, sizeof log_path);
    json_t *outcome = json_load_file(outcome_path, 0, NULL);
    const char *status = outcome ? json_string_value(json_object_get(outcome, "status")) : NULL;

    if (gp_coord_stop && !l->timed_out && !(status && strcmp(status, "OK") == 0)) {
        j->state = GP_COORD_WAIT; /* interrupted by Ctrl-C: recorded, runs again next time */
        gp_coord_emit(&c->base, "task_interrupted", j->t->key,
                      json_pack("{s:s}", "reason", "the run was stopped by a signal"));
        c->base.sum.interrupted++;
        gp_progress_finished(c->base.progress, l->slot, j->t->node, j->t->label,
                             GP_PROGRESS_SKIPPED, wall, "interrupted");
    } else if (WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0 && status &&
               strcmp(status, "OK") == 0) {
        gp_coord_succeed(&c->base, i, l->slot, attempt_dir, outcome, wall, NULL, NULL);
    } else {
        fail_ended(c, i, wstatus, outcome, status, log_path, wall);
    }
    json_decref(outcome);
    gp_coord_remove(&c->base, attempt_dir);
    release_running(c, i);
}

/* --- the loop ----------------------------------------------------------------------------- */

static void read_progress(struct coord *c, size_t i)
{
    struct ljob *l = &c->lj[i];
    struct slot *sl = &c->slots[l->slot];
    for (;;) {
        ssize_t got = read(l->fd, sl->buf + sl->buf_len, sizeof sl->buf - 1 - sl->buf_len);
        if (got <= 0) {
            if (got == 0 || (errno != EAGAIN && errno != EINTR)) {
                close(l->fd);
                l->fd = -1;
            }
            return;
        }
        sl->buf_len += (size_t)got;
        sl->buf[sl->buf_len] = '\0';
        char *line = sl->buf, *nl;
        while ((nl = strchr(line, '\n'))) {
            *nl = '\0';
            double f;
            int used = 0;
            if (sscanf(line, "P %lf %n", &f, &used) >= 1)
                gp_progress_fraction(c->base.progress, l->slot, f, line + used);
            line = nl + 1;
        }
        sl->buf_len = strlen(line);
        memmove(sl->buf, line, sl->buf_len + 1);
        if (sl->buf_len == sizeof sl->buf - 1) sl->buf_len = 0; /* overlong line: drop */
    }
}

static void signal_job(const struct ljob *l, int sig)
{
    if (l->pid > 0) kill(-l->pid, sig); /* its process group */
}

static void check_deadlines(struct coord *c)
{
    double now = gp_coord_mono();
    for (size_t i = 0; i < c->base.n; i++) {
        struct ljob *l = &c->lj[i];
        if (c->base.jobs[i].state != GP_COORD_ACTIVE) continue;
        if (l->pid <= 0) continue; /* not started yet: handled once the spawner says STARTED */
        if (!l->term_sent && ((l->deadline && now >= l->deadline) || gp_coord_stop)) {
            l->timed_out = !gp_coord_stop;
            l->term_sent = 1;
            l->kill_at = now + c->base.opt->kill_grace_s;
            signal_job(l, SIGTERM);
        } else if (l->term_sent && now >= l->kill_at) {
            signal_job(l, SIGKILL);
        }
    }
}

/* Replies of the spawner: a task's pid once it runs, its exit status when it ends. */
static void read_spawner(struct coord *c)
{
    struct gp_spawn_reply r;
    int got;
    while ((got = gp_spawner_read(c->spawner, &r)) == 1) {
        if (r.task >= c->base.n) continue;
        struct gp_coord_job *j = &c->base.jobs[r.task];
        struct ljob *l = &c->lj[r.task];
        if (j->state != GP_COORD_ACTIVE) continue;
        if (r.kind == GP_SPAWN_STARTED) {
            l->pid = r.pid;
            gp_coord_emit(&c->base, "task_started", j->t->key,
                          json_pack("{s:i,s:I,s:s}", "attempt", j->attempt, "pid",
                                    (json_int_t)r.pid, "host", c->base.host));
        } else if (r.kind == GP_SPAWN_EXITED) {
            if (l->fd >= 0) read_progress(c, r.task);
            l->pid = 0;
            ingest(c, r.task, r.status);
        } else {
            char msg[256];
            snprintf(msg, sizeof msg, "cannot start the task: %s", strerror(r.status));
            l->pid = 0;
            release_running(c, r.task);
            gp_coord_fail_status(&c->base, r.task, l->slot, "EINTERNAL", msg, 0);
        }
    }
    if (got < 0 && !c->spawner_gone) {
        c->spawner_gone = 1;
        gp_progress_note(c->base.progress, "granpipe: error: the task spawner exited unexpectedly");
        for (size_t i = 0; i < c->base.n; i++)
            if (c->base.jobs[i].state == GP_COORD_ACTIVE) {
                release_running(c, i);
                gp_coord_fail(
                    &c->base, i, c->lj[i].slot,
                    json_pack("{s:s,s:s}", "status", "EINTERNAL", "error", "spawner died"),
                    "the task spawner died", gp_coord_mono() - c->lj[i].started);
            }
        c->base.store_failed = 1;
    }
}

static void loop(struct coord *c)
{
    struct pollfd *fds = calloc(c->n_slots + 2, sizeof *fds);
    size_t *who = calloc(c->n_slots + 2, sizeof *who);
    if (!fds || !who) {
        free(fds);
        free(who);
        c->base.store_failed = 1;
        return;
    }
    for (;;) {
        launch_ready(c);
        gp_coord_flush(&c->base, c->n_running ? 0.05 : 0.0);
        if (!c->n_running) break;
        size_t nf = 0;
        for (size_t i = 0; i < c->base.n && nf < c->n_slots; i++)
            if (c->base.jobs[i].state == GP_COORD_ACTIVE && c->lj[i].fd >= 0) {
                fds[nf].fd = c->lj[i].fd;
                fds[nf].events = POLLIN;
                fds[nf].revents = 0;
                who[nf++] = i;
            }
        fds[nf].fd = gp_spawner_fd(c->spawner);
        fds[nf].events = POLLIN;
        fds[nf].revents = 0;
        int rc = poll(fds, nf + 1, c->base.in_txn ? 50 : 100);
        for (size_t k = 0; rc > 0 && k < nf; k++)
            if (fds[k].revents) read_progress(c, who[k]);
        read_spawner(c);
        check_deadlines(c);
        gp_progress_tick(c->base.progress);
    }
    free(fds);
    free(who);
}

int gp_exec_run(const struct gp_plan *plan, struct gp_store *store,
                const struct gp_exec_options *opt, struct gp_exec_summary *sum)
{
    if (opt->executor == GP_EXEC_SLURM) return gp_exec_run_slurm(plan, store, opt, sum);
    struct coord c = {0};
    c.n_slots = (size_t)(opt->cores > 0 ? opt->cores : 1) + 1;
    int ok = gp_coord_init(&c.base, plan, store, opt, c.n_slots) == 0;
    c.lj = calloc(c.base.n ? c.base.n : 1, sizeof *c.lj);
    c.slots = calloc(c.n_slots, sizeof *c.slots);
    int rc = 2;
    if (!ok || !c.lj || !c.slots) goto out;
    for (size_t i = 0; i < c.base.n; i++) c.lj[i].fd = -1;

    if (!(c.spawner = gp_spawner_start(plan))) {
        fprintf(opt->out, "granpipe: error: cannot start the task spawner: %s\n", strerror(errno));
        goto out;
    }
    struct gp_coord_signals old;
    gp_coord_catch_signals(&old);
    gp_coord_run_started(&c.base, NULL);
    if (gp_coord_reconcile(&c.base, NULL) == 0 && gp_coord_plan_cache(&c.base) == 0) {
        load_estimates(&c);
        loop(&c);
    }
    /* a signal during the loop: children were sent SIGTERM; wait for all of them */
    while (c.n_running) {
        check_deadlines(&c);
        struct pollfd pf = {gp_spawner_fd(c.spawner), POLLIN, 0};
        poll(&pf, 1, 50);
        read_spawner(&c);
    }
    size_t not_run = gp_coord_run_finished(&c.base, NULL);
    rc = gp_coord_exit_status(&c.base, not_run);
    gp_coord_restore_signals(&old);
out:
    gp_spawner_stop(c.spawner);
    gp_coord_destroy(&c.base);
    if (sum) *sum = c.base.sum;
    free(c.lj);
    free(c.slots);
    return rc;
}
