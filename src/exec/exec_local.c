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

enum job_state { JOB_WAIT = 0, JOB_RUNNING, JOB_DONE, JOB_FAILED, JOB_SKIPPED };

struct job {
    const struct gp_plan_task *t;
    enum job_state state;
    int cached;
    struct gp_store_artifact *arts; /* after success or from the cache */
    size_t n_arts;
    size_t n_unmet;                 /* upstream tasks not done yet */
    size_t *down;                   /* downstream task indices */
    size_t n_down;
    pid_t pid;
    int fd; /* progress pipe, -1 when closed */
    double started, deadline, kill_at;
    int timed_out, term_sent;
    int attempt;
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
    const struct gp_plan *plan;
    struct gp_store *store;
    const struct gp_exec_options *opt;
    struct gp_progress *progress;
    struct gp_spawner *spawner;
    int spawner_gone;
    struct job *jobs;
    size_t n;
    struct slot *slots;
    size_t n_slots;
    int cores_busy;
    size_t n_running;
    int in_txn;
    double txn_started;
    int store_failed;
    int failure_seen;
    char run_id[64];
    char host[256];
    struct gp_exec_summary sum;
};

static volatile sig_atomic_t stop_signal;
static void on_stop_signal(int sig)
{
    stop_signal = sig; /* poll() returns EINTR: the loop sees it at once */
}

static double mono(void)
{
    return gp_coord_mono();
}

const char *gp_exec_version(void)
{
    return GP_VERSION;
}

/* --- events ------------------------------------------------------------------------------- */

/* Append an event, opening the loop's transaction lazily. Consumes payload. */
static void emit(struct coord *c, const char *kind, const char *key, json_t *payload)
{
    struct gp_store_err err = {{0}};
    if (!payload) payload = json_object();
    if (!c->in_txn && !c->store_failed) {
        if (gp_store_begin(c->store, &err) == GP_OK) {
            c->in_txn = 1;
            c->txn_started = mono();
        } else {
            gp_progress_note(c->progress, "granpipe: error: %s", err.msg);
            c->store_failed = 1;
        }
    }
    if (!c->store_failed &&
        gp_store_append_json(c->store, c->run_id, kind, key, payload, NULL, &err) != GP_OK) {
        gp_progress_note(c->progress, "granpipe: error: cannot record '%s': %s", kind, err.msg);
        c->store_failed = 1;
    }
    json_decref(payload);
}

/* Commit the open transaction if it is older than `max_age` seconds (0: now). Batching the
 * events and object flushes of many short tasks into one commit every 50 ms is what keeps the
 * per-task overhead far below the cost of two fsyncs. */
static void flush(struct coord *c, double max_age)
{
    if (!c->in_txn || mono() - c->txn_started < max_age) return;
    struct gp_store_err err = {{0}};
    c->in_txn = 0;
    if (gp_store_commit(c->store, &err) != GP_OK) {
        gp_progress_note(c->progress, "granpipe: error: cannot commit events: %s", err.msg);
        c->store_failed = 1;
    }
}

/* --- start of a run: reconcile, classify, cache ------------------------------------------- */

static int reconcile_unfinished(struct coord *c)
{
    struct gp_store_unfinished *u = NULL;
    size_t n = 0;
    struct gp_store_err err = {{0}};
    if (gp_store_unfinished(c->store, &u, &n, &err) != GP_OK) {
        gp_progress_note(c->progress, "granpipe: error: %s", err.msg);
        return -1;
    }
    for (size_t i = 0; i < n; i++) {
        char why[512];
        snprintf(why, sizeof why,
                 "the run %s that started it (pid %lld on %s) ended without an outcome",
                 u[i].run_id ? u[i].run_id : "?", (long long)u[i].pid, u[i].host ? u[i].host : "?");
        emit(c, "task_interrupted", u[i].key, json_pack("{s:s}", "reason", why));
        c->sum.interrupted++;
    }
    if (n)
        gp_progress_note(c->progress,
                         "granpipe: %zu task%s of an earlier run never finished; %s again", n,
                         n == 1 ? "" : "s", n == 1 ? "it runs" : "they run");
    gp_store_unfinished_free(u, n);
    return 0;
}

static int copy_artifacts(struct job *j, const struct gp_store_artifact *a, size_t n)
{
    j->arts = calloc(n ? n : 1, sizeof *j->arts);
    if (!j->arts) return -1;
    memcpy(j->arts, a, n * sizeof *a);
    j->n_arts = n;
    return 0;
}

static int build_graph(struct coord *c)
{
    for (size_t i = 0; i < c->n; i++) {
        const struct gp_plan_task *t = gp_plan_task(c->plan, i);
        c->jobs[i].t = t;
        c->jobs[i].fd = -1;
        for (size_t p = 0; p < t->n_inputs; p++)
            for (size_t k = 0; k < t->inputs[p].n; k++) {
                struct job *up = &c->jobs[t->inputs[p].tasks[k]];
                size_t *d = realloc(up->down, (up->n_down + 1) * sizeof *d);
                if (!d) return -1;
                up->down = d;
                up->down[up->n_down++] = i;
                c->jobs[i].n_unmet++;
            }
    }
    return 0;
}

static void mark_done(struct coord *c, struct job *j)
{
    j->state = JOB_DONE;
    for (size_t k = 0; k < j->n_down; k++) c->jobs[j->down[k]].n_unmet--;
}

static int plan_cache(struct coord *c)
{
    enum gp_exec_reason *reasons = calloc(c->n ? c->n : 1, sizeof *reasons);
    struct gp_store_cache *cache = NULL;
    struct gp_store_err err = {{0}};
    if (!reasons || gp_store_cache_load(c->store, &cache, &err) != GP_OK) {
        gp_progress_note(c->progress, "granpipe: error: %s", err.msg[0] ? err.msg : "out of memory");
        free(reasons);
        return -1;
    }
    size_t n_cached = 0;
    for (size_t i = 0; i < c->n; i++) {
        struct job *j = &c->jobs[i];
        const struct gp_store_cache_entry *e = gp_store_cache_find(cache, j->t->key);
        int usable = e != NULL;
        for (size_t k = 0; usable && k < e->n_artifacts; k++)
            usable = gp_store_object_check(c->store, e->artifacts[k].sha256, e->artifacts[k].size,
                                           c->opt->deep_verify, NULL) == GP_OK;
        if (usable) {
            if (copy_artifacts(j, e->artifacts, e->n_artifacts) != 0) break;
            j->cached = 1;
            mark_done(c, j);
            emit(c, "task_cached", j->t->key, NULL);
            n_cached++;
            continue;
        }
        struct gp_store_task_rec rec = {0};
        if (gp_store_task_lookup(c->store, j->t->key, &rec, &err) != GP_OK) {
            gp_progress_note(c->progress, "granpipe: error: %s", err.msg);
            gp_store_task_rec_free(&rec);
            break;
        }
        j->attempt = rec.attempts;
        if (rec.status == GP_STORE_TASK_UNKNOWN) emit(c, "task_planned", j->t->key, gp_coord_planned_payload(c->plan, j->t));
        gp_store_task_rec_free(&rec);
        gp_progress_add_pending(c->progress, j->t->desc->name);
    }
    gp_store_cache_free(cache);
    free(reasons);
    c->sum.cached = n_cached;
    gp_progress_cached(c->progress, n_cached);
    return 0;
}

/* Prior wall-time estimates per stage from the store's history, for the first ETA. */
static int estimate_row(void *ctx, const struct gp_store_row *row)
{
    struct coord *c = ctx;
    if (row->n == 2 && row->text[0] && row->type[1] != GP_STORE_NULL)
        gp_progress_set_estimate(c->progress, row->text[0], row->rval[1]);
    return 0;
}

static void load_estimates(struct coord *c)
{
    gp_store_query_rows(c->store,
                        "SELECT stage, avg(wall_s) FROM tasks WHERE status = 'succeeded' "
                        "AND wall_s > 0 GROUP BY stage",
                        NULL, estimate_row, c, NULL);
}

/* --- launching ---------------------------------------------------------------------------- */

static const struct gp_store_artifact *artifact_of(const struct job *j, const char *port)
{
    for (size_t i = 0; i < j->n_arts; i++)
        if (strcmp(j->arts[i].port, port) == 0) return &j->arts[i];
    return NULL;
}

static int mkdir_p1(const char *path)
{
    return mkdir(path, 0755) == 0 || errno == EEXIST ? 0 : -1;
}

/* The request for job j: its attempt directory, scratch directory, log and the object paths of
 * its inputs. Returns NULL, or a message for a task failure. */
static const char *launch_prepare(struct coord *c, struct job *j, struct gp_spawn_request *r,
                                  char (**paths)[4096], char *scratch, char *log_path)
{
    const struct gp_plan_task *t = j->t;
    size_t n_art = 0;
    for (size_t i = 0; i < t->n_inputs; i++) n_art += t->inputs[i].n;
    *paths = calloc(n_art + 1, sizeof **paths);
    const char **ptrs = calloc(n_art + 1, sizeof *ptrs);
    r->input_paths = ptrs;
    if (!*paths || !ptrs) return "out of memory";
    size_t a = 0;
    for (size_t i = 0; i < t->n_inputs; i++) {
        const struct gp_plan_input *in = &t->inputs[i];
        for (size_t k = 0; k < in->n; k++, a++) {
            const struct job *up = &c->jobs[in->tasks[k]];
            const struct gp_store_artifact *art = artifact_of(up, in->from_port);
            if (!art) {
                static char msg[256];
                snprintf(msg, sizeof msg, "input '%s': task %s produced no '%s' output", in->port,
                         up->t->label, in->from_port);
                return msg;
            }
            gp_store_object_path(c->store, art->sha256, (*paths)[a], sizeof(*paths)[a]);
            ptrs[a] = (*paths)[a];
        }
    }
    j->attempt++;
    char name[128];
    snprintf(name, sizeof name, "%s-%d", t->key, j->attempt);
    char *dir = c->slots[j->slot].attempt_dir;
    if (gp_store_tmp_path(c->store, name, dir, sizeof c->slots[j->slot].attempt_dir) != GP_OK ||
        mkdir_p1(dir) != 0)
        return "cannot create the task's temporary directory";
    snprintf(scratch, 4096, "%s/scratch/%s", gp_store_dir(c->store), t->key);
    if (mkdir_p1(scratch) != 0) return "cannot create the task's scratch directory";
    if (gp_store_log_path(c->store, t->key, log_path, 4096) != GP_OK)
        return "cannot name the task's log file";
    r->task = t->index;
    r->attempt = j->attempt;
    r->attempt_dir = dir;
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

static void fail_job(struct coord *c, struct job *j, json_t *payload, const char *message,
                     double wall);

static void launch(struct coord *c, struct job *j)
{
    struct gp_spawn_request r = {0};
    char(*paths)[4096] = NULL;
    char scratch[4096], log_path[4096];
    j->slot = take_slot(c);
    const char *problem = launch_prepare(c, j, &r, &paths, scratch, log_path);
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
        c->slots[j->slot].used = 0;
        fail_job(c, j, json_pack("{s:s,s:s}", "status", "EINTERNAL", "error", problem), problem, 0);
        return;
    }
    j->pid = 0; /* known when the spawner says STARTED */
    j->fd = pfd[0];
    j->state = JOB_RUNNING;
    j->started = mono();
    j->deadline = j->t->timeout > 0 ? j->started + j->t->timeout : 0;
    j->kill_at = 0;
    j->timed_out = j->term_sent = 0;
    c->cores_busy += j->t->threads > 0 ? j->t->threads : 1;
    c->n_running++;
    gp_progress_started(c->progress, j->slot, j->t->desc->name, j->t->label);
}

static int can_launch(const struct coord *c, const struct job *j)
{
    int need = j->t->threads > 0 ? j->t->threads : 1;
    return c->n_running == 0 || c->cores_busy + need <= c->opt->cores;
}

static void launch_ready(struct coord *c)
{
    if (stop_signal || c->store_failed || (c->failure_seen && !c->opt->keep_going)) return;
    for (size_t i = 0; i < c->n; i++) {
        struct job *j = &c->jobs[i];
        if (j->state != JOB_WAIT || j->n_unmet) continue;
        if (!can_launch(c, j)) return; /* keep topological order: no overtaking by size */
        launch(c, j);
    }
}

/* --- finishing ---------------------------------------------------------------------------- */

static void skip_downstream(struct coord *c, struct job *j)
{
    for (size_t k = 0; k < j->n_down; k++) {
        struct job *d = &c->jobs[j->down[k]];
        if (d->state != JOB_WAIT) continue;
        d->state = JOB_SKIPPED;
        char why[512];
        snprintf(why, sizeof why, "upstream task %s failed", j->t->label);
        emit(c, "task_skipped", d->t->key,
             json_pack("{s:s,s:s}", "reason", why, "upstream", j->t->key));
        gp_progress_finished(c->progress, (size_t)-1, d->t->desc->name, d->t->label,
                             GP_PROGRESS_SKIPPED, 0, why);
        c->sum.skipped++;
        skip_downstream(c, d);
    }
}

static void fail_job(struct coord *c, struct job *j, json_t *payload, const char *message,
                     double wall)
{
    j->state = JOB_FAILED;
    c->failure_seen = 1;
    c->sum.failed++;
    json_object_set_new(payload, "wall_s", json_real(wall));
    emit(c, "task_failed", j->t->key, payload);
    gp_progress_finished(c->progress, j->slot, j->t->desc->name, j->t->label, GP_PROGRESS_FAILED,
                         wall, message);
    if (c->opt->keep_going) skip_downstream(c, j);
}

static void succeed_job(struct coord *c, struct job *j, json_t *outcome, double wall)
{
    const struct gp_stage_desc *d = j->t->desc;
    json_t *arts = NULL;
    const char *status = NULL;
    char msg[700];
    if (gp_coord_collect_outputs(c->store, d, c->slots[j->slot].attempt_dir, &j->arts, &j->n_arts,
                                 &arts, &status, msg, sizeof msg) != 0) {
        fail_job(c, j, json_pack("{s:s,s:s}", "status", status, "error", msg), msg, wall);
        return;
    }
    json_t *metrics = json_object_get(outcome, "metrics");
    emit(c, "task_succeeded", j->t->key,
         json_pack("{s:o,s:O,s:f,s:s}", "artifacts", arts, "metrics",
                   metrics ? metrics : json_array(), "wall_s", wall, "host", c->host));
    c->sum.ran++;
    mark_done(c, j);
    gp_progress_finished(c->progress, j->slot, d->name, j->t->label, GP_PROGRESS_RAN, wall, NULL);
    char scratch[4096];
    snprintf(scratch, sizeof scratch, "%s/scratch/%s", gp_store_dir(c->store), j->t->key);
    gp_coord_rm_tree_shallow(scratch);
}

/* A running job ends: give back its cores, its progress pipe and its slot. */
static void release_running(struct coord *c, struct job *j)
{
    c->cores_busy -= j->t->threads > 0 ? j->t->threads : 1;
    c->n_running--;
    if (j->fd >= 0) {
        close(j->fd);
        j->fd = -1;
    }
    c->slots[j->slot].used = 0;
}

static void ingest(struct coord *c, struct job *j, int wstatus)
{
    double wall = mono() - j->started;
    char outcome_path[4200], log_path[4096];
    const char *attempt_dir = c->slots[j->slot].attempt_dir;
    snprintf(outcome_path, sizeof outcome_path, "%s/outcome.json", attempt_dir);
    gp_store_log_path(c->store, j->t->key, log_path, sizeof log_path);
    json_t *outcome = json_load_file(outcome_path, 0, NULL);
    const char *status = outcome ? json_string_value(json_object_get(outcome, "status")) : NULL;

    if (stop_signal && !j->timed_out && !(status && strcmp(status, "OK") == 0)) {
        j->state = JOB_WAIT; /* interrupted by Ctrl-C: recorded, runs again next time */
        emit(c, "task_interrupted", j->t->key,
             json_pack("{s:s}", "reason", "the run was stopped by a signal"));
        c->sum.interrupted++;
        gp_progress_finished(c->progress, j->slot, j->t->desc->name, j->t->label,
                             GP_PROGRESS_SKIPPED, wall, "interrupted");
    } else if (WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0 && status &&
               strcmp(status, "OK") == 0) {
        succeed_job(c, j, outcome, wall);
    } else {
        json_t *p = json_object();
        char msg[1024];
        const char *err = outcome ? json_string_value(json_object_get(outcome, "error")) : NULL;
        if (j->timed_out) {
            snprintf(msg, sizeof msg, "timed out after %.0f s (resources.timeout)", j->t->timeout);
            json_object_set_new(p, "timeout", json_true());
            json_object_set_new(p, "status", json_string("ETIMEDOUT"));
        } else if (WIFSIGNALED(wstatus)) {
            int sig = WTERMSIG(wstatus);
            snprintf(msg, sizeof msg, "crashed with %s%s%s", gp_coord_signal_name(sig), err ? ": " : "",
                     err ? err : "");
            json_object_set_new(p, "signal", json_integer(sig));
            json_object_set_new(p, "signal_name", json_string(gp_coord_signal_name(sig)));
            json_object_set_new(p, "status", json_string("EINTERNAL"));
        } else {
            snprintf(msg, sizeof msg, "%s", err ? err : "the task exited without an outcome");
            json_object_set_new(p, "exit_code", json_integer(WEXITSTATUS(wstatus)));
            json_object_set_new(p, "status", json_string(status ? status : "EINTERNAL"));
        }
        json_object_set_new(p, "error", json_string(msg));
        char *tail = gp_coord_log_tail(log_path, 20);
        json_object_set_new(p, "log_tail", json_string(tail ? tail : ""));
        free(tail);
        char shown[5200];
        snprintf(shown, sizeof shown, "%s (log: %s)", msg, log_path);
        fail_job(c, j, p, shown, wall);
    }
    json_decref(outcome);
    gp_coord_rm_tree_shallow(attempt_dir);
    release_running(c, j);
}

/* --- the loop ----------------------------------------------------------------------------- */

static void read_progress(struct coord *c, struct job *j)
{
    struct slot *sl = &c->slots[j->slot];
    for (;;) {
        ssize_t got = read(j->fd, sl->buf + sl->buf_len, sizeof sl->buf - 1 - sl->buf_len);
        if (got <= 0) {
            if (got == 0 || (errno != EAGAIN && errno != EINTR)) {
                close(j->fd);
                j->fd = -1;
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
                gp_progress_fraction(c->progress, j->slot, f, line + used);
            line = nl + 1;
        }
        sl->buf_len = strlen(line);
        memmove(sl->buf, line, sl->buf_len + 1);
        if (sl->buf_len == sizeof sl->buf - 1) sl->buf_len = 0; /* overlong line: drop */
    }
}

static void signal_job(struct job *j, int sig)
{
    if (j->pid > 0) kill(-j->pid, sig); /* its process group */
}

static void check_deadlines(struct coord *c)
{
    double now = mono();
    for (size_t i = 0; i < c->n; i++) {
        struct job *j = &c->jobs[i];
        if (j->state != JOB_RUNNING) continue;
        if (j->pid <= 0) continue; /* not started yet: handled once the spawner says STARTED */
        if (!j->term_sent && ((j->deadline && now >= j->deadline) || stop_signal)) {
            j->timed_out = !stop_signal;
            j->term_sent = 1;
            j->kill_at = now + c->opt->kill_grace_s;
            signal_job(j, SIGTERM);
        } else if (j->term_sent && now >= j->kill_at) {
            signal_job(j, SIGKILL);
        }
    }
}

/* Replies of the spawner: a task's pid once it runs, its exit status when it ends. */
static void read_spawner(struct coord *c)
{
    struct gp_spawn_reply r;
    int got;
    while ((got = gp_spawner_read(c->spawner, &r)) == 1) {
        if (r.task >= c->n) continue;
        struct job *j = &c->jobs[r.task];
        if (j->state != JOB_RUNNING) continue;
        if (r.kind == GP_SPAWN_STARTED) {
            j->pid = r.pid;
            emit(c, "task_started", j->t->key,
                 json_pack("{s:i,s:I,s:s}", "attempt", j->attempt, "pid", (json_int_t)r.pid,
                           "host", c->host));
        } else if (r.kind == GP_SPAWN_EXITED) {
            if (j->fd >= 0) read_progress(c, j);
            j->pid = 0;
            ingest(c, j, r.status);
        } else {
            char msg[256];
            snprintf(msg, sizeof msg, "cannot start the task: %s", strerror(r.status));
            j->pid = 0;
            release_running(c, j);
            fail_job(c, j, json_pack("{s:s,s:s}", "status", "EINTERNAL", "error", msg), msg, 0);
        }
    }
    if (got < 0 && !c->spawner_gone) {
        c->spawner_gone = 1;
        gp_progress_note(c->progress, "granpipe: error: the task spawner exited unexpectedly");
        for (size_t i = 0; i < c->n; i++)
            if (c->jobs[i].state == JOB_RUNNING) {
                release_running(c, &c->jobs[i]);
                fail_job(c, &c->jobs[i],
                         json_pack("{s:s,s:s}", "status", "EINTERNAL", "error", "spawner died"),
                         "the task spawner died", mono() - c->jobs[i].started);
            }
        c->store_failed = 1;
    }
}

static void loop(struct coord *c)
{
    struct pollfd *fds = calloc(c->n_slots + 2, sizeof *fds);
    size_t *who = calloc(c->n_slots + 2, sizeof *who);
    if (!fds || !who) {
        free(fds);
        free(who);
        c->store_failed = 1;
        return;
    }
    for (;;) {
        launch_ready(c);
        flush(c, c->n_running ? 0.05 : 0.0);
        if (!c->n_running) break;
        size_t nf = 0;
        for (size_t i = 0; i < c->n && nf < c->n_slots; i++)
            if (c->jobs[i].state == JOB_RUNNING && c->jobs[i].fd >= 0) {
                fds[nf].fd = c->jobs[i].fd;
                fds[nf].events = POLLIN;
                fds[nf].revents = 0;
                who[nf++] = i;
            }
        fds[nf].fd = gp_spawner_fd(c->spawner);
        fds[nf].events = POLLIN;
        fds[nf].revents = 0;
        int rc = poll(fds, nf + 1, c->in_txn ? 50 : 100);
        for (size_t k = 0; rc > 0 && k < nf; k++)
            if (fds[k].revents) read_progress(c, &c->jobs[who[k]]);
        read_spawner(c);
        check_deadlines(c);
        gp_progress_tick(c->progress);
    }
    free(fds);
    free(who);
}

int gp_exec_run(const struct gp_plan *plan, struct gp_store *store,
                const struct gp_exec_options *opt, struct gp_exec_summary *sum)
{
    if (opt->executor == GP_EXEC_SLURM) return gp_exec_run_slurm(plan, store, opt, sum);
    struct coord c = {0};
    c.plan = plan;
    c.store = store;
    c.opt = opt;
    c.n = gp_plan_task_count(plan);
    c.n_slots = (size_t)(opt->cores > 0 ? opt->cores : 1) + 1;
    c.jobs = calloc(c.n ? c.n : 1, sizeof *c.jobs);
    c.slots = calloc(c.n_slots, sizeof *c.slots);
    c.progress = gp_progress_create(opt->out, opt->tty, c.n, c.n_slots);
    gp_coord_host(c.host, sizeof c.host);
    gp_coord_run_id(c.run_id, sizeof c.run_id);
    double t0 = mono();
    int rc = 2;
    if (!c.jobs || !c.slots || !c.progress || build_graph(&c) != 0) goto out;

    if (!(c.spawner = gp_spawner_start(plan))) {
        fprintf(opt->out, "granpipe: error: cannot start the task spawner: %s\n", strerror(errno));
        goto out;
    }
    struct sigaction sa = {0}, old_int, old_term, old_hup;
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    stop_signal = 0;
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
    sigaction(SIGHUP, &sa, &old_hup);

    emit(&c, "run_started", NULL,
         json_pack("{s:s,s:s,s:o,s:s,s:I,s:s,s:I}", "pipeline", gp_plan_name(plan), "file",
                   gp_plan_path(plan), "argv", gp_coord_argv_json(opt->argc, opt->argv), "host", c.host, "pid",
                   (json_int_t)getpid(), "granpipe", GP_VERSION, "n_tasks", (json_int_t)c.n));
    gp_store_set_group_sync(store, 1);
    if (reconcile_unfinished(&c) == 0 && plan_cache(&c) == 0) {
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
    const char *status = stop_signal ? "interrupted"
                         : (c.sum.failed || c.sum.skipped || c.store_failed) ? "failed"
                                                                             : "ok";
    size_t not_run = 0;
    for (size_t i = 0; i < c.n; i++) not_run += c.jobs[i].state == JOB_WAIT;
    emit(&c, "run_finished", NULL,
         json_pack("{s:s,s:{s:I,s:I,s:I,s:I,s:I},s:f}", "status", status, "counts", "ran",
                   (json_int_t)c.sum.ran, "cached", (json_int_t)c.sum.cached, "failed",
                   (json_int_t)c.sum.failed, "skipped", (json_int_t)c.sum.skipped, "not_run",
                   (json_int_t)not_run, "wall_s", mono() - t0));
    flush(&c, 0.0);
    gp_progress_finish(c.progress, mono() - t0);
    if (not_run && !stop_signal && c.failure_seen && !opt->keep_going)
        fprintf(opt->out, "granpipe: stopped after the first failure; %zu task%s did not run "
                          "(use --keep-going to run independent tasks anyway)\n",
                not_run, not_run == 1 ? "" : "s");
    c.sum.stopped = stop_signal != 0;
    rc = c.store_failed ? 2 : stop_signal ? 130 : (c.sum.failed || not_run) ? 1 : 0;

    sigaction(SIGINT, &old_int, NULL);
    sigaction(SIGTERM, &old_term, NULL);
    sigaction(SIGHUP, &old_hup, NULL);
out:
    gp_spawner_stop(c.spawner);
    snprintf(c.sum.run_id, sizeof c.sum.run_id, "%s", c.run_id);
    if (sum) *sum = c.sum;
    for (size_t i = 0; i < c.n; i++) {
        free(c.jobs[i].arts);
        free(c.jobs[i].down);
    }
    free(c.jobs);
    free(c.slots);
    gp_progress_destroy(c.progress);
    return rc;
}
