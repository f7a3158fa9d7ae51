/*
 * exec_slurm.c: the Slurm coordinator. Reconciles what an earlier run left unfinished (adopting
 * its Slurm jobs when they are still queued, running or have left an outcome), reuses cached
 * tasks, submits every ready task as one element of a job array per pipeline node, polls
 * squeue (and sacct where accounting exists) with backoff, ingests outcome files and outputs
 * exactly like the local coordinator, resubmits after infrastructure failures and appends every
 * event. It is the only writer of the store; jobs run `granpipe worker` (exec_worker.c).
 *
 * Ground truth, in order: the worker's exit file and outcome file, then squeue, then sacct. A
 * job that neither squeue nor sacct knows is "vanished": its files are waited for `grace_s`
 * before it is resubmitted (a controller crash can lose a job that still runs to completion).
 */
#include "exec_slurm.h"
#include "exec_coord.h"
#include "exec_progress.h"
#include "gp_exec.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <pwd.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define GP_SLURM_ARRAY_MAX 1000 /* MaxArraySize's default is 1001: indices 0-1000 */

enum sjob_state { SJ_WAIT = 0, SJ_QUEUED, SJ_DONE, SJ_FAILED, SJ_SKIPPED };

struct sjob {
    const struct gp_plan_task *t;
    enum sjob_state state;
    struct gp_store_artifact *arts;
    size_t n_arts;
    size_t n_unmet;
    size_t *down;
    size_t n_down;
    int attempt, resubmits, adopted;
    char job_id[40];            /* "123_4" */
    char *dir;                  /* attempt directory while queued */
    enum gp_slurm_state seen;   /* last state from squeue/sacct */
    char exit_code[16];         /* sacct ExitCode "0:11" */
    double submitted, ended_at; /* ended_at: first seen ended/vanished without an exit file */
};

struct scoord {
    const struct gp_plan *plan;
    struct gp_store *store;
    const struct gp_exec_options *opt;
    struct gp_exec_slurm so;
    struct gp_progress *progress;
    struct sjob *jobs;
    size_t n, n_queued;
    int in_txn, store_failed, failure_seen, sacct_ok, squeue_failing;
    double txn_started;
    char run_id[64], host[256], user[64], exe[PATH_MAX];
    size_t n_arrays;
    struct gp_exec_summary sum;
};

static volatile sig_atomic_t stop_signal;
static void on_stop_signal(int sig)
{
    stop_signal = sig;
}

/* --- events (as in exec_local.c) ----------------------------------------------------------- */

static void emit(struct scoord *c, const char *kind, const char *key, json_t *payload)
{
    struct gp_store_err err = {{0}};
    if (!payload) payload = json_object();
    if (!c->in_txn && !c->store_failed) {
        if (gp_store_begin(c->store, &err) == GP_OK) {
            c->in_txn = 1;
            c->txn_started = gp_coord_mono();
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

static void flush(struct scoord *c)
{
    if (!c->in_txn) return;
    struct gp_store_err err = {{0}};
    c->in_txn = 0;
    if (gp_store_commit(c->store, &err) != GP_OK) {
        gp_progress_note(c->progress, "granpipe: error: cannot commit events: %s", err.msg);
        c->store_failed = 1;
    }
}

/* --- graph, finishing ---------------------------------------------------------------------- */

static int build_graph(struct scoord *c)
{
    for (size_t i = 0; i < c->n; i++) {
        const struct gp_plan_task *t = gp_plan_task(c->plan, i);
        c->jobs[i].t = t;
        for (size_t p = 0; p < t->n_inputs; p++)
            for (size_t k = 0; k < t->inputs[p].n; k++) {
                struct sjob *up = &c->jobs[t->inputs[p].tasks[k]];
                size_t *d = realloc(up->down, (up->n_down + 1) * sizeof *d);
                if (!d) return -1;
                up->down = d;
                up->down[up->n_down++] = i;
                c->jobs[i].n_unmet++;
            }
    }
    return 0;
}

static void mark_done(struct scoord *c, struct sjob *j)
{
    j->state = SJ_DONE;
    for (size_t k = 0; k < j->n_down; k++) c->jobs[j->down[k]].n_unmet--;
}

static void skip_downstream(struct scoord *c, struct sjob *j)
{
    for (size_t k = 0; k < j->n_down; k++) {
        struct sjob *d = &c->jobs[j->down[k]];
        if (d->state != SJ_WAIT) continue;
        d->state = SJ_SKIPPED;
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

/* The job left the queue for good: forget its attempt directory. */
static void unqueue(struct scoord *c, struct sjob *j, int remove_dir)
{
    if (j->state == SJ_QUEUED) c->n_queued--;
    if (remove_dir && j->dir) gp_coord_rm_tree_shallow(j->dir);
    free(j->dir);
    j->dir = NULL;
}

static void fail_job(struct scoord *c, struct sjob *j, json_t *p, const char *message, double wall)
{
    unqueue(c, j, 1);
    j->state = SJ_FAILED;
    c->failure_seen = 1;
    c->sum.failed++;
    json_object_set_new(p, "wall_s", json_real(wall));
    if (j->job_id[0]) json_object_set_new(p, "slurm_job", json_string(j->job_id));
    emit(c, "task_failed", j->t->key, p);
    gp_progress_finished(c->progress, (size_t)-1, j->t->desc->name, j->t->label, GP_PROGRESS_FAILED,
                         wall, message);
    if (c->opt->keep_going) skip_downstream(c, j);
}

static double json_num(const json_t *o, const char *k)
{
    const json_t *v = json_object_get(o, k);
    return json_is_number(v) ? json_number_value(v) : 0;
}

/* Slurm's stdout/stderr file of job j (--output=.../%A_%a.out). */
static void out_path(const struct scoord *c, const struct sjob *j, char *buf, size_t size)
{
    snprintf(buf, size, "%s/slurm/out/%s.out", gp_store_dir(c->store), j->job_id);
}

/* Ingest a job that has ended: outcome (may be NULL), exit file (may be NULL) and the Slurm
 * state last seen. Succeeds only with an OK outcome and a zero exit. */
static void ingest(struct scoord *c, struct sjob *j, json_t *outcome, json_t *ex)
{
    const char *status = outcome ? json_string_value(json_object_get(outcome, "status")) : NULL;
    const json_t *code = ex ? json_object_get(ex, "exit_code") : NULL;
    double wall = ex ? json_num(ex, "wall_s") : outcome ? json_num(outcome, "wall_s") : 0;
    const char *host = ex ? json_string_value(json_object_get(ex, "host")) : NULL;
    int ok = status && !strcmp(status, "OK") && (!ex || (code && json_integer_value(code) == 0));
    char log_path[4096];
    gp_store_log_path(c->store, j->t->key, log_path, sizeof log_path);
    if (ok) {
        json_t *arts = NULL;
        const char *st = NULL;
        char msg[700];
        if (gp_coord_collect_outputs(c->store, j->t->desc, j->dir, &j->arts, &j->n_arts, &arts, &st,
                                     msg, sizeof msg) != 0) {
            fail_job(c, j, json_pack("{s:s,s:s}", "status", st, "error", msg), msg, wall);
            return;
        }
        json_t *metrics = json_object_get(outcome, "metrics");
        emit(c, "task_succeeded", j->t->key,
             json_pack("{s:o,s:O,s:f,s:s,s:s}", "artifacts", arts, "metrics",
                       metrics ? metrics : json_array(), "wall_s", wall, "host",
                       host ? host : c->host, "slurm_job", j->job_id));
        c->sum.ran++;
        out_path(c, j, log_path, sizeof log_path);
        unlink(log_path); /* Slurm's own output of a job that succeeded */
        unqueue(c, j, 1);
        mark_done(c, j);
        gp_progress_finished(c->progress, (size_t)-1, j->t->desc->name, j->t->label,
                             GP_PROGRESS_RAN, wall, NULL);
        char scratch[4096];
        snprintf(scratch, sizeof scratch, "%s/scratch/%s", gp_store_dir(c->store), j->t->key);
        gp_coord_rm_tree_shallow(scratch);
        return;
    }
    json_t *p = json_object();
    char msg[1200];
    const char *err = outcome ? json_string_value(json_object_get(outcome, "error")) : NULL;
    if (!err && ex) err = json_string_value(json_object_get(ex, "error"));
    const char *sname = gp_slurm_state_name(j->seen);
    json_object_set_new(p, "slurm_state", json_string(sname));
    if (j->exit_code[0]) json_object_set_new(p, "slurm_exit_code", json_string(j->exit_code));
    int sig = ex ? (int)json_integer_value(json_object_get(ex, "signal")) : 0;
    if (!sig && !ex && j->exit_code[0])
        sig = atoi(strchr(j->exit_code, ':') ? strchr(j->exit_code, ':') + 1 : "0");
    if ((ex && json_is_true(json_object_get(ex, "timeout"))) || j->seen == GP_SLURM_TIMEOUT ||
        j->seen == GP_SLURM_DEADLINE) {
        if (j->seen == GP_SLURM_TIMEOUT)
            snprintf(msg, sizeof msg, "Slurm job %s exceeded its time limit (TIMEOUT)", j->job_id);
        else
            snprintf(msg, sizeof msg, "timed out after %.0f s (resources.timeout)", j->t->timeout);
        json_object_set_new(p, "timeout", json_true());
        json_object_set_new(p, "status", json_string("ETIMEDOUT"));
    } else if (j->seen == GP_SLURM_OUT_OF_MEMORY) {
        snprintf(msg, sizeof msg, "Slurm job %s ran out of memory (OUT_OF_MEMORY; raise --mem)",
                 j->job_id);
        json_object_set_new(p, "status", json_string("ENOMEM"));
    } else if (j->seen == GP_SLURM_CANCELLED && !(status && !strcmp(status, "OK"))) {
        snprintf(msg, sizeof msg, "Slurm job %s was cancelled (scancel or an administrator)",
                 j->job_id);
        json_object_set_new(p, "status", json_string("ECANCELED"));
    } else if (sig) {
        snprintf(msg, sizeof msg, "crashed with %s%s%s", gp_coord_signal_name(sig), err ? ": " : "",
                 err ? err : "");
        json_object_set_new(p, "signal", json_integer(sig));
        json_object_set_new(p, "signal_name", json_string(gp_coord_signal_name(sig)));
        json_object_set_new(p, "status", json_string("EINTERNAL"));
    } else if (!outcome && !ex) {
        snprintf(msg, sizeof msg, "Slurm job %s ended (%s%s%s) without an outcome file", j->job_id,
                 sname, j->exit_code[0] ? ", exit code " : "", j->exit_code);
        json_object_set_new(p, "status", json_string("EINTERNAL"));
    } else {
        snprintf(msg, sizeof msg, "%s", err ? err : "the task exited without an outcome");
        if (code) json_object_set_new(p, "exit_code", json_integer(json_integer_value(code)));
        json_object_set_new(p, "status", json_string(status ? status : "EINTERNAL"));
    }
    json_object_set_new(p, "error", json_string(msg));
    char *tail = gp_coord_log_tail(log_path, 20);
    if (tail && !tail[0] && j->job_id[0]) { /* nothing in the task log: Slurm's own output */
        char out[4200];
        out_path(c, j, out, sizeof out);
        free(tail);
        tail = gp_coord_log_tail(out, 20);
    }
    json_object_set_new(p, "log_tail", json_string(tail ? tail : ""));
    free(tail);
    char shown[5400];
    snprintf(shown, sizeof shown, "%s (log: %s)", msg, log_path);
    fail_job(c, j, p, shown, wall);
}

/* --- submission ---------------------------------------------------------------------------- */

static const struct gp_store_artifact *artifact_of(const struct sjob *j, const char *port)
{
    for (size_t i = 0; i < j->n_arts; i++)
        if (strcmp(j->arts[i].port, port) == 0) return &j->arts[i];
    return NULL;
}

static int mkdir_p1(const char *path)
{
    return mkdir(path, 0755) == 0 || errno == EEXIST ? 0 : -1;
}

/* Prepare job j's attempt directory and spec file. Returns NULL, or a message for a failure. */
static const char *prepare(struct scoord *c, struct sjob *j, char *spec_path, size_t size)
{
    const struct gp_plan_task *t = j->t;
    size_t n_art = 0;
    for (size_t i = 0; i < t->n_inputs; i++) n_art += t->inputs[i].n;
    char(*paths)[4096] = calloc(n_art + 1, sizeof *paths);
    const char **ptrs = calloc(n_art + 1, sizeof *ptrs);
    static char msg[512];
    const char *problem = NULL;
    if (!paths || !ptrs) problem = "out of memory";
    size_t a = 0;
    for (size_t i = 0; !problem && i < t->n_inputs; i++) {
        const struct gp_plan_input *in = &t->inputs[i];
        for (size_t k = 0; !problem && k < in->n; k++, a++) {
            const struct sjob *up = &c->jobs[in->tasks[k]];
            const struct gp_store_artifact *art = artifact_of(up, in->from_port);
            if (!art) {
                snprintf(msg, sizeof msg, "input '%s': task %s produced no '%s' output", in->port,
                         up->t->label, in->from_port);
                problem = msg;
                break;
            }
            gp_store_object_path(c->store, art->sha256, paths[a], sizeof paths[a]);
            ptrs[a] = paths[a];
        }
    }
    char dir[4096], scratch[4096], log_path[4096];
    const char *sd = gp_store_dir(c->store);
    if (!problem) {
        j->attempt++;
        snprintf(dir, sizeof dir, "%s/slurm/%s-%d", sd, t->key, j->attempt);
        snprintf(scratch, sizeof scratch, "%s/scratch/%s", sd, t->key);
        gp_coord_rm_tree_shallow(dir); /* a stale attempt of an older store */
        if (mkdir_p1(dir) != 0 || mkdir_p1(scratch) != 0)
            problem = "cannot create the task's directories";
        else if (gp_store_log_path(c->store, t->key, log_path, sizeof log_path) != GP_OK)
            problem = "cannot name the task's log file";
    }
    if (!problem) {
        snprintf(spec_path, size, "%s/spec.json", dir);
        if (gp_slurm_spec_write(c->plan, t, spec_path, dir, scratch, log_path, ptrs, j->attempt))
            problem = "cannot write the task spec file";
        else if (!(j->dir = strdup(dir)))
            problem = "out of memory";
    }
    free(paths);
    free(ptrs);
    return problem;
}

static void fmt_time(double seconds, char *buf, size_t size)
{
    long s = (long)ceil(seconds);
    snprintf(buf, size, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
}

/* Submit jobs idx[0..n) (all of one node) as one array. */
static void submit_array(struct scoord *c, const size_t *idx, size_t n)
{
    const struct gp_plan_task *t0 = c->jobs[idx[0]].t;
    const char *sd = gp_store_dir(c->store);
    char base[4200], list[4300], script[4300];
    snprintf(base, sizeof base, "%s/slurm/arrays/%s-%zu", sd, c->run_id, ++c->n_arrays);
    snprintf(list, sizeof list, "%s.list", base);
    snprintf(script, sizeof script, "%s.sh", base);
    FILE *lf = fopen(list, "w");
    size_t *ok = calloc(n, sizeof *ok), n_ok = 0;
    for (size_t i = 0; lf && ok && i < n; i++) {
        struct sjob *j = &c->jobs[idx[i]];
        char spec[4300];
        const char *problem = prepare(c, j, spec, sizeof spec);
        if (problem) {
            j->state = SJ_QUEUED; /* fail_job unqueues */
            c->n_queued++;
            fail_job(c, j, json_pack("{s:s,s:s}", "status", "EINTERNAL", "error", problem), problem,
                     0);
            continue;
        }
        fprintf(lf, "%s\n", spec);
        ok[n_ok++] = idx[i];
    }
    char qlist[8800], qexe[8800];
    int bad = !lf || !ok || fclose(lf) != 0;
    lf = NULL;
    if (!bad && (gp_slurm_shell_quote(list, qlist, sizeof qlist) ||
                 gp_slurm_shell_quote(c->exe, qexe, sizeof qexe)))
        bad = 1;
    FILE *sf = bad ? NULL : fopen(script, "w");
    if (sf) {
        fprintf(sf,
                "#!/bin/sh\n# granpipe job array: element i runs the task spec on line i+1 of\n"
                "# the list (granpipe run %s, node %s)\n"
                "spec=$(sed -n \"$((${SLURM_ARRAY_TASK_ID:-0} + 1))p\" %s)\n"
                "exec %s worker \"$spec\"\n",
                c->run_id, t0->node, qlist, qexe);
        bad = fclose(sf) != 0 || chmod(script, 0755) != 0;
    } else {
        bad = 1;
    }
    if (n_ok == 0) {
        free(ok);
        return;
    }
    /* the command line */
    char a_array[64], a_name[200], a_out[4300], a_cpus[64], a_time[64], a_part[300], a_acct[300],
        a_mem[100];
    int cpus = c->so.cpus_per_task > 0 ? c->so.cpus_per_task : (t0->threads > 0 ? t0->threads : 1);
    if (c->so.throttle > 0)
        snprintf(a_array, sizeof a_array, "--array=0-%zu%%%d", n_ok - 1, c->so.throttle);
    else
        snprintf(a_array, sizeof a_array, "--array=0-%zu", n_ok - 1);
    snprintf(a_name, sizeof a_name, "--job-name=gp-%s", t0->node);
    snprintf(a_out, sizeof a_out, "--output=%s/slurm/out/%%A_%%a.out", sd);
    snprintf(a_cpus, sizeof a_cpus, "--cpus-per-task=%d", cpus);
    char *argv[20];
    int k = 0;
    argv[k++] = "sbatch";
    argv[k++] = "--parsable";
    argv[k++] = a_array;
    argv[k++] = a_name;
    argv[k++] = a_out;
    argv[k++] = a_cpus;
    argv[k++] = c->so.requeue ? "--requeue" : "--no-requeue";
    if (c->so.time || t0->timeout > 0) {
        char tb[32];
        if (!c->so.time) fmt_time(t0->timeout + 60, tb, sizeof tb);
        snprintf(a_time, sizeof a_time, "--time=%s", c->so.time ? c->so.time : tb);
        argv[k++] = a_time;
    }
    if (c->so.partition) {
        snprintf(a_part, sizeof a_part, "--partition=%s", c->so.partition);
        argv[k++] = a_part;
    }
    if (c->so.account) {
        snprintf(a_acct, sizeof a_acct, "--account=%s", c->so.account);
        argv[k++] = a_acct;
    }
    if (c->so.mem) {
        snprintf(a_mem, sizeof a_mem, "--mem=%s", c->so.mem);
        argv[k++] = a_mem;
    }
    argv[k++] = script;
    argv[k] = NULL;
    char *out = NULL, *err = NULL;
    int rc = bad ? -1 : gp_slurm_command(argv, 120, &out, &err);
    char id[40] = "";
    if (rc == 0 && out) {
        size_t l = strspn(out, "0123456789");
        if (l > 0 && l < 32) memcpy(id, out, l), id[l] = '\0';
    }
    for (size_t i = 0; i < n_ok; i++) {
        struct sjob *j = &c->jobs[ok[i]];
        j->state = SJ_QUEUED;
        c->n_queued++;
        if (!id[0]) {
            char msg[1200];
            snprintf(msg, sizeof msg, "sbatch failed%s%s", err && err[0] ? ": " : "",
                     err && err[0] ? strtok(err, "\n")
                     : rc < 0      ? strerror(errno)
                                   : "");
            fail_job(c, j, json_pack("{s:s,s:s}", "status", "EINTERNAL", "error", msg), msg, 0);
            continue;
        }
        snprintf(j->job_id, sizeof j->job_id, "%s_%zu", id, i);
        j->seen = GP_SLURM_PENDING;
        j->submitted = gp_coord_mono();
        j->ended_at = 0;
        j->exit_code[0] = '\0';
        emit(c, "task_started", j->t->key,
             json_pack("{s:i,s:s,s:s,s:s,s:s}", "attempt", j->attempt, "host", c->host, "executor",
                       "slurm", "slurm_job", j->job_id, "dir", j->dir));
        gp_progress_started(c->progress, (size_t)-1, j->t->desc->name, j->t->label);
    }
    if (id[0])
        gp_progress_note(c->progress, "granpipe: submitted %zu task%s of '%s' as Slurm job %s",
                         n_ok, n_ok == 1 ? "" : "s", t0->node, id);
    free(out);
    free(err);
    free(ok);
}

static void submit_ready(struct scoord *c)
{
    if (stop_signal || c->store_failed || (c->failure_seen && !c->opt->keep_going)) return;
    size_t *idx = calloc(c->n ? c->n : 1, sizeof *idx);
    if (!idx) return;
    for (size_t node = 0; node < gp_plan_node_count(c->plan); node++) {
        size_t n = 0;
        for (size_t i = 0; i < c->n; i++) {
            struct sjob *j = &c->jobs[i];
            if (j->state != SJ_WAIT || j->n_unmet || j->t->node_index != node) continue;
            idx[n++] = i;
            if (n == GP_SLURM_ARRAY_MAX) {
                submit_array(c, idx, n);
                n = 0;
            }
        }
        if (n) submit_array(c, idx, n);
    }
    free(idx);
}

/* --- tracking ------------------------------------------------------------------------------ */

static struct sjob *find_job(struct scoord *c, const char *id)
{
    for (size_t i = 0; i < c->n; i++)
        if (c->jobs[i].state == SJ_QUEUED && !strcmp(c->jobs[i].job_id, id)) return &c->jobs[i];
    return NULL;
}

/* squeue for every job of this user: fills j->seen, VANISHED for the ones not listed.
 * Returns 0, or -1 when squeue failed (states untouched). */
static int poll_squeue(struct scoord *c)
{
    char user[80];
    snprintf(user, sizeof user, "--user=%s", c->user);
    char *argv[] = {"squeue",         "--noheader", "--array", "--states=all",
                    "--format=%i|%T", user,         NULL};
    char *out = NULL, *err = NULL;
    int rc = gp_slurm_command(argv, 60, &out, &err);
    if (rc != 0) {
        if (!c->squeue_failing)
            gp_progress_note(c->progress, "granpipe: warning: squeue failed (%s); retrying",
                             err && err[0] ? strtok(err, "\n")
                             : rc < 0      ? strerror(errno)
                                           : "?");
        c->squeue_failing = 1;
        free(out);
        free(err);
        return -1;
    }
    c->squeue_failing = 0;
    for (size_t i = 0; i < c->n; i++)
        if (c->jobs[i].state == SJ_QUEUED) c->jobs[i].seen = GP_SLURM_VANISHED;
    char *save = NULL;
    for (char *line = strtok_r(out, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
        while (*line == ' ') line++;
        char *bar = strchr(line, '|');
        if (!bar) continue;
        *bar = '\0';
        struct sjob *j = find_job(c, line);
        if (j) j->seen = gp_slurm_state_parse(bar + 1);
    }
    free(out);
    free(err);
    return 0;
}

/* sacct for the vanished jobs, while accounting answers. */
static void poll_sacct(struct scoord *c)
{
    if (!c->sacct_ok) return;
    size_t n = 0, len = 0;
    for (size_t i = 0; i < c->n; i++)
        if (c->jobs[i].state == SJ_QUEUED && c->jobs[i].seen == GP_SLURM_VANISHED)
            n++, len += strlen(c->jobs[i].job_id) + 1;
    if (!n) return;
    char *ids = malloc(len + 1), *p = ids;
    if (!ids) return;
    for (size_t i = 0; i < c->n; i++)
        if (c->jobs[i].state == SJ_QUEUED && c->jobs[i].seen == GP_SLURM_VANISHED)
            p += sprintf(p, "%s%s", p == ids ? "" : ",", c->jobs[i].job_id);
    char *argv[] = {"sacct", "-X", "--parsable2", "--noheader", "--format=JobID,State,ExitCode",
                    "-j",    ids,  NULL};
    char *out = NULL, *err = NULL;
    int rc = gp_slurm_command(argv, 60, &out, &err);
    if (rc != 0 || (err && strstr(err, "disabled")) || (out && strstr(out, "disabled"))) {
        c->sacct_ok = 0; /* no accounting (no slurmdbd): squeue and the outcome files only */
    } else {
        char *save = NULL;
        for (char *line = strtok_r(out, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
            char *f1 = strchr(line, '|');
            if (!f1) continue;
            *f1++ = '\0';
            char *f2 = strchr(f1, '|');
            if (f2) *f2++ = '\0';
            struct sjob *j = find_job(c, line);
            if (!j) continue;
            enum gp_slurm_state st = gp_slurm_state_parse(f1);
            /* sacct can keep a lost job PENDING forever: only its terminal states count */
            if (gp_slurm_state_terminal(st)) {
                j->seen = st;
                if (f2) snprintf(j->exit_code, sizeof j->exit_code, "%s", f2);
            }
        }
    }
    free(ids);
    free(out);
    free(err);
}

static int resubmit_policy(enum gp_slurm_state st)
{
    return st == GP_SLURM_NODE_FAIL || st == GP_SLURM_PREEMPTED || st == GP_SLURM_BOOT_FAIL ||
           st == GP_SLURM_VANISHED;
}

/* Decide about one queued job after a poll; returns 1 if something changed. */
static int decide(struct scoord *c, struct sjob *j)
{
    char path[4300];
    double now = gp_coord_mono();
    snprintf(path, sizeof path, "%s/exit.json", j->dir ? j->dir : "");
    json_t *ex = j->dir ? json_load_file(path, 0, NULL) : NULL;
    snprintf(path, sizeof path, "%s/outcome.json", j->dir ? j->dir : "");
    json_t *outcome = j->dir ? json_load_file(path, 0, NULL) : NULL;
    const char *status = outcome ? json_string_value(json_object_get(outcome, "status")) : NULL;
    int active = !gp_slurm_state_terminal(j->seen); /* PENDING, RUNNING, UNKNOWN */
    int changed = 1;
    if (ex || outcome) {
        /* the files win; a failure waits briefly for Slurm's verdict (TIMEOUT, CANCELLED) */
        int ok = ex && status && !strcmp(status, "OK");
        if (!j->ended_at) j->ended_at = now;
        if (ok || !active || now - j->ended_at >= c->so.grace_s)
            ingest(c, j, outcome, ex);
        else
            changed = 0;
    } else if (active) {
        j->ended_at = 0;
        changed = 0;
    } else if (!j->ended_at) {
        j->ended_at = now; /* ended or vanished without files: wait for them (shared FS lag) */
        changed = 0;
    } else if (now - j->ended_at < c->so.grace_s) {
        changed = 0;
    } else if (resubmit_policy(j->seen) && j->resubmits < c->so.max_resubmit) {
        char why[300];
        snprintf(why, sizeof why, "Slurm job %s %s without an outcome: resubmitted", j->job_id,
                 j->seen == GP_SLURM_VANISHED ? "vanished" : gp_slurm_state_name(j->seen));
        gp_progress_note(c->progress, "granpipe: %s: %s", j->t->label, why);
        emit(c, "task_interrupted", j->t->key,
             json_pack("{s:s,s:s,s:s}", "reason", why, "slurm_job", j->job_id, "slurm_state",
                       gp_slurm_state_name(j->seen)));
        j->resubmits++;
        unqueue(c, j, 1);
        j->state = SJ_WAIT;
        j->job_id[0] = '\0';
    } else {
        ingest(c, j, NULL, NULL);
    }
    json_decref(ex);
    json_decref(outcome);
    return changed;
}

/* Sleep up to `seconds`, waking at once on a signal. */
static void nap(double seconds)
{
    struct timespec ts = {(time_t)seconds, (long)((seconds - floor(seconds)) * 1e9)};
    nanosleep(&ts, NULL);
}

static void loop(struct scoord *c)
{
    double interval = c->so.poll_min_s, next_poll = 0;
    for (;;) {
        submit_ready(c);
        flush(c);
        if (!c->n_queued || stop_signal || c->store_failed) break;
        double now = gp_coord_mono();
        if (now < next_poll) {
            nap(fmin(next_poll - now, 0.5));
            /* between squeue polls: successes show up by their files alone */
            for (size_t i = 0; i < c->n && !stop_signal; i++) {
                struct sjob *j = &c->jobs[i];
                if (j->state != SJ_QUEUED || !j->dir || j->seen == GP_SLURM_PENDING) continue;
                char path[4300];
                snprintf(path, sizeof path, "%s/exit.json", j->dir);
                if (access(path, F_OK) == 0 && decide(c, j)) interval = c->so.poll_min_s;
            }
            gp_progress_tick(c->progress);
            continue;
        }
        int have = poll_squeue(c) == 0;
        if (have) poll_sacct(c);
        int changed = 0;
        for (size_t i = 0; i < c->n; i++)
            if (c->jobs[i].state == SJ_QUEUED) changed |= decide(c, &c->jobs[i]);
        interval = changed ? c->so.poll_min_s : fmin(interval * 1.5, c->so.poll_max_s);
        next_poll = gp_coord_mono() + interval;
        gp_progress_tick(c->progress);
    }
}

/* --- start of a run: reconcile and adopt, cache -------------------------------------------- */

/* An unfinished task with its last task_started payload. */
struct unfinished {
    char *key, *run_id, *host, *pid, *job, *dir;
    int attempt;
};

struct unfinished_list {
    struct unfinished *u;
    size_t n, cap;
};

static char *dup_or_null(const char *s)
{
    return s ? strdup(s) : NULL;
}

/* Columns: key, run_id, host, pid, slurm_job, dir, attempt. */
static int unfinished_row(void *ctx, const struct gp_store_row *row)
{
    struct unfinished_list *l = ctx;
    if (l->n == l->cap) {
        size_t cap = l->cap ? 2 * l->cap : 64;
        struct unfinished *u = realloc(l->u, cap * sizeof *u);
        if (!u) return 1;
        l->u = u, l->cap = cap;
    }
    struct unfinished *u = &l->u[l->n++];
    u->key = dup_or_null(row->text[0]);
    u->run_id = dup_or_null(row->text[1]);
    u->host = dup_or_null(row->text[2]);
    u->pid = dup_or_null(row->text[3]);
    u->job = dup_or_null(row->text[4]);
    u->dir = dup_or_null(row->text[5]);
    u->attempt = (int)row->ival[6];
    return 0;
}

/* Adopt an unfinished task's Slurm job, or record that it was interrupted. */
static void reconcile_one(struct scoord *c, const struct unfinished *u, size_t *adopted)
{
    const struct gp_plan_task *t = u->key ? gp_plan_find_task(c->plan, u->key) : NULL;
    if (t && u->job && u->dir && c->jobs[t->index].state == SJ_WAIT) {
        struct sjob *j = &c->jobs[t->index];
        j->state = SJ_QUEUED;
        j->adopted = 1;
        j->attempt = u->attempt;
        snprintf(j->job_id, sizeof j->job_id, "%s", u->job);
        j->dir = strdup(u->dir);
        j->seen = GP_SLURM_UNKNOWN;
        j->submitted = gp_coord_mono();
        c->n_queued++;
        emit(c, "task_adopted", u->key,
             json_pack("{s:s,s:s,s:i}", "slurm_job", u->job, "from_run", u->run_id ? u->run_id : "",
                       "attempt", j->attempt));
        gp_progress_started(c->progress, (size_t)-1, t->desc->name, t->label);
        (*adopted)++;
        return;
    }
    char why[512];
    snprintf(why, sizeof why, "the run %s that started it (%s%s on %s) ended without an outcome",
             u->run_id ? u->run_id : "?", u->job ? "Slurm job " : "pid ",
             u->job   ? u->job
             : u->pid ? u->pid
                      : "?",
             u->host ? u->host : "?");
    emit(c, "task_interrupted", u->key, json_pack("{s:s}", "reason", why));
    c->sum.interrupted++;
}

static int reconcile(struct scoord *c)
{
    struct unfinished_list l = {0};
    struct gp_store_err err = {{0}};
    /* the last task_started of every task whose status is running */
    int rc = gp_store_query_rows(
        c->store,
        "SELECT e.task_key, e.run_id, json_extract(e.payload, '$.host'), "
        "json_extract(e.payload, '$.pid'), json_extract(e.payload, '$.slurm_job'), "
        "json_extract(e.payload, '$.dir'), coalesce(json_extract(e.payload, '$.attempt'), 0) "
        "FROM tasks t JOIN events e ON e.seq = (SELECT max(seq) FROM events WHERE task_key = "
        "t.key AND kind = 'task_started') WHERE t.status = 'running' ORDER BY e.seq",
        NULL, unfinished_row, &l, &err);
    if (rc != GP_OK)
        gp_progress_note(c->progress, "granpipe: error: %s",
                         err.msg[0] ? err.msg : "out of memory");
    size_t adopted = 0, before = c->sum.interrupted;
    for (size_t i = 0; i < l.n; i++) {
        if (rc == GP_OK) reconcile_one(c, &l.u[i], &adopted);
        free(l.u[i].key), free(l.u[i].run_id), free(l.u[i].host), free(l.u[i].pid);
        free(l.u[i].job), free(l.u[i].dir);
    }
    free(l.u);
    if (rc != GP_OK) return -1;
    size_t interrupted = c->sum.interrupted - before;
    if (adopted)
        gp_progress_note(c->progress,
                         "granpipe: adopted %zu Slurm job%s of an earlier run (not resubmitted)",
                         adopted, adopted == 1 ? "" : "s");
    if (interrupted)
        gp_progress_note(
            c->progress, "granpipe: %zu task%s of an earlier run never finished; %s again",
            interrupted, interrupted == 1 ? "" : "s", interrupted == 1 ? "it runs" : "they run");
    return 0;
}

static int plan_cache(struct scoord *c)
{
    struct gp_store_cache *cache = NULL;
    struct gp_store_err err = {{0}};
    if (gp_store_cache_load(c->store, &cache, &err) != GP_OK) {
        gp_progress_note(c->progress, "granpipe: error: %s", err.msg);
        return -1;
    }
    size_t n_cached = 0;
    int rc = 0;
    for (size_t i = 0; i < c->n && rc == 0; i++) {
        struct sjob *j = &c->jobs[i];
        if (j->state != SJ_WAIT) continue; /* adopted */
        const struct gp_store_cache_entry *e = gp_store_cache_find(cache, j->t->key);
        int usable = e != NULL;
        for (size_t k = 0; usable && k < e->n_artifacts; k++)
            usable = gp_store_object_check(c->store, e->artifacts[k].sha256, e->artifacts[k].size,
                                           c->opt->deep_verify, NULL) == GP_OK;
        if (usable) {
            j->arts = calloc(e->n_artifacts ? e->n_artifacts : 1, sizeof *j->arts);
            if (!j->arts) {
                rc = -1;
                break;
            }
            memcpy(j->arts, e->artifacts, e->n_artifacts * sizeof *j->arts);
            j->n_arts = e->n_artifacts;
            mark_done(c, j);
            emit(c, "task_cached", j->t->key, NULL);
            n_cached++;
            continue;
        }
        struct gp_store_task_rec rec = {0};
        if (gp_store_task_lookup(c->store, j->t->key, &rec, &err) != GP_OK) {
            gp_progress_note(c->progress, "granpipe: error: %s", err.msg);
            rc = -1;
        }
        j->attempt = rec.attempts;
        if (rc == 0 && rec.status == GP_STORE_TASK_UNKNOWN)
            emit(c, "task_planned", j->t->key, gp_coord_planned_payload(c->plan, j->t));
        gp_store_task_rec_free(&rec);
        gp_progress_add_pending(c->progress, j->t->desc->name);
    }
    gp_store_cache_free(cache);
    c->sum.cached = n_cached;
    gp_progress_cached(c->progress, n_cached);
    return rc;
}

/* The adopted jobs' attempts: counted after the cache pass for tasks planned before. */
static void fix_adopted_attempts(struct scoord *c)
{
    for (size_t i = 0; i < c->n; i++)
        if (c->jobs[i].adopted && c->jobs[i].attempt <= 0) c->jobs[i].attempt = 1;
}

static void defaults(struct scoord *c)
{
    if (c->opt->slurm)
        c->so = *c->opt->slurm;
    else
        c->so.max_resubmit = -1;
    if (c->so.max_resubmit < 0) c->so.max_resubmit = 2;
    if (!(c->so.poll_min_s > 0)) c->so.poll_min_s = 1.0;
    if (!(c->so.poll_max_s > 0)) c->so.poll_max_s = 30.0;
    if (c->so.poll_max_s < c->so.poll_min_s) c->so.poll_max_s = c->so.poll_min_s;
    if (!(c->so.grace_s > 0)) c->so.grace_s = 60.0;
    if (c->so.worker) {
        snprintf(c->exe, sizeof c->exe, "%s", c->so.worker);
    } else {
        ssize_t l = readlink("/proc/self/exe", c->exe, sizeof c->exe - 1);
        c->exe[l > 0 ? l : 0] = '\0';
        if (l <= 0) snprintf(c->exe, sizeof c->exe, "granpipe");
    }
    struct passwd *pw = getpwuid(getuid());
    snprintf(c->user, sizeof c->user, "%s", pw ? pw->pw_name : "root");
    c->sacct_ok = 1;
}

static int make_dirs(struct scoord *c)
{
    char p[4200];
    const char *sd = gp_store_dir(c->store);
    const char *subs[] = {"slurm", "slurm/arrays", "slurm/out"};
    for (size_t i = 0; i < 3; i++) {
        snprintf(p, sizeof p, "%s/%s", sd, subs[i]);
        if (mkdir_p1(p) != 0) return -1;
    }
    return 0;
}

int gp_exec_run_slurm(const struct gp_plan *plan, struct gp_store *store,
                      const struct gp_exec_options *opt, struct gp_exec_summary *sum)
{
    struct scoord c = {0};
    c.plan = plan;
    c.store = store;
    c.opt = opt;
    c.n = gp_plan_task_count(plan);
    c.jobs = calloc(c.n ? c.n : 1, sizeof *c.jobs);
    c.progress = gp_progress_create(opt->out, opt->tty, c.n, 0);
    gp_coord_host(c.host, sizeof c.host);
    gp_coord_run_id(c.run_id, sizeof c.run_id);
    defaults(&c);
    double t0 = gp_coord_mono();
    int rc = 2;
    if (!c.jobs || !c.progress || build_graph(&c) != 0) goto out;
    if (make_dirs(&c) != 0) {
        fprintf(opt->out, "granpipe: error: cannot create %s/slurm: %s\n", gp_store_dir(store),
                strerror(errno));
        goto out;
    }
    char *probe[] = {"sbatch", "--version", NULL};
    if (gp_slurm_command(probe, 30, NULL, NULL) != 0) {
        fprintf(opt->out, "granpipe: error: cannot run sbatch (is Slurm installed and on PATH?)\n");
        goto out;
    }
    if (!gp_store_is_wal(store))
        fprintf(opt->out, "granpipe: note: the store is on a network file system; its journal is "
                          "DELETE, not WAL (slower commits, but safe there)\n");
    struct sigaction sa = {0}, old_int, old_term, old_hup;
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    stop_signal = 0;
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
    sigaction(SIGHUP, &sa, &old_hup);

    emit(&c, "run_started", NULL,
         json_pack("{s:s,s:s,s:o,s:s,s:I,s:s,s:I,s:s}", "pipeline", gp_plan_name(plan), "file",
                   gp_plan_path(plan), "argv", gp_coord_argv_json(opt->argc, opt->argv), "host",
                   c.host, "pid", (json_int_t)getpid(), "granpipe", GP_VERSION, "n_tasks",
                   (json_int_t)c.n, "executor", "slurm"));
    gp_store_set_group_sync(store, 1);
    if (reconcile(&c) == 0 && plan_cache(&c) == 0) {
        fix_adopted_attempts(&c);
        flush(&c);
        loop(&c);
    }
    size_t not_run = 0, left = c.n_queued;
    for (size_t i = 0; i < c.n; i++) not_run += c.jobs[i].state == SJ_WAIT;
    const char *status = stop_signal                                         ? "interrupted"
                         : (c.sum.failed || c.sum.skipped || c.store_failed) ? "failed"
                                                                             : "ok";
    emit(&c, "run_finished", NULL,
         json_pack("{s:s,s:{s:I,s:I,s:I,s:I,s:I,s:I},s:f}", "status", status, "counts", "ran",
                   (json_int_t)c.sum.ran, "cached", (json_int_t)c.sum.cached, "failed",
                   (json_int_t)c.sum.failed, "skipped", (json_int_t)c.sum.skipped, "not_run",
                   (json_int_t)not_run, "slurm_left", (json_int_t)left, "wall_s",
                   gp_coord_mono() - t0));
    flush(&c);
    gp_progress_finish(c.progress, gp_coord_mono() - t0);
    if (left)
        fprintf(opt->out,
                "granpipe: %zu Slurm job%s still queued or running; 'granpipe run' again adopts "
                "them ('granpipe status' lists their ids; scancel stops them)\n",
                left, left == 1 ? " is" : "s are");
    if (not_run && !stop_signal && c.failure_seen && !opt->keep_going)
        fprintf(opt->out,
                "granpipe: stopped after the first failure; %zu task%s did not run "
                "(use --keep-going to run independent tasks anyway)\n",
                not_run, not_run == 1 ? "" : "s");
    c.sum.stopped = stop_signal != 0;
    rc = c.store_failed ? 2 : stop_signal ? 130 : (c.sum.failed || not_run) ? 1 : 0;
    sigaction(SIGINT, &old_int, NULL);
    sigaction(SIGTERM, &old_term, NULL);
    sigaction(SIGHUP, &old_hup, NULL);
out:
    snprintf(c.sum.run_id, sizeof c.sum.run_id, "%s", c.run_id);
    if (sum) *sum = c.sum;
    for (size_t i = 0; i < c.n && c.jobs; i++) {
        free(c.jobs[i].arts);
        free(c.jobs[i].down);
        free(c.jobs[i].dir);
    }
    free(c.jobs);
    gp_progress_destroy(c.progress);
    return rc;
}
