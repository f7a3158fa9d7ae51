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
#include <fcntl.h>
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

/* What the Slurm executor keeps per task beyond its base job (c->base.jobs[i]): c->sj[i]. */
struct sjob {
    int queued; /* counted in n_queued (base state ACTIVE) */
    int resubmits, adopted;
    char job_id[40];            /* "123_4" */
    char *dir;                  /* attempt directory while queued */
    enum gp_slurm_state seen;   /* last state from squeue/sacct */
    char exit_code[16];         /* sacct ExitCode "0:11" */
    double submitted, ended_at; /* ended_at: first seen ended/vanished without an exit file */
};

/* base first: the core's hooks get &c->base and cast back */
struct scoord {
    struct gp_coord base;
    struct gp_exec_slurm so;
    struct sjob *sj;
    size_t n_queued;
    int sacct_ok, squeue_failing;
    char user[64], exe[PATH_MAX];
    size_t n_arrays;
    char why[600];                 /* the message of a task whose preparation failed */
    struct gp_store_err mkdir_err; /* why slurm/ could not be made */
};

#define NO_SLOT ((size_t)-1) /* Slurm tasks have no progress slot */

/* Job i is handed to Slurm (or about to be failed at submission). */
static void enqueue(struct scoord *c, size_t i)
{
    c->base.jobs[i].state = GP_COORD_ACTIVE;
    c->sj[i].queued = 1;
    c->n_queued++;
}

/* The job left the queue for good: forget its attempt directory. */
static void unqueue(struct scoord *c, size_t i, int remove_dir)
{
    struct sjob *j = &c->sj[i];
    if (j->queued) c->n_queued--;
    j->queued = 0;
    if (remove_dir && j->dir) gp_coord_remove(&c->base, j->dir);
    free(j->dir);
    j->dir = NULL;
}

/* gp_coord_fail's hook: leave the queue, name the Slurm job. */
static void on_fail(struct gp_coord *base, size_t i, json_t *payload)
{
    struct scoord *c = (struct scoord *)base;
    unqueue(c, i, 1);
    if (c->sj[i].job_id[0]) json_object_set_new(payload, "slurm_job", json_string(c->sj[i].job_id));
}

static double json_num(const json_t *o, const char *k)
{
    const json_t *v = json_object_get(o, k);
    return json_is_number(v) ? json_number_value(v) : 0;
}

/* Slurm's stdout/stderr file of job j (--output=.../%A_%a.out). */
static void out_path(const struct scoord *c, const struct sjob *j, char *buf, size_t size)
{
    snprintf(buf, size, "%s/slurm/out/%s.out", gp_store_dir(c->base.store), j->job_id);
}

/* The task_failed payload and message of a job that ended without success (see ingest). */
static void fail_ended(struct scoord *c, size_t i, const json_t *outcome, const json_t *ex,
                       const char *log_path, double wall)
{
    const struct gp_coord_job *b = &c->base.jobs[i];
    struct sjob *j = &c->sj[i];
    const char *status = outcome ? json_string_value(json_object_get(outcome, "status")) : NULL;
    const json_t *code = ex ? json_object_get(ex, "exit_code") : NULL;
    json_t *p = json_object();
    char msg[1200];
    const char *err = outcome ? json_string_value(json_object_get(outcome, "error")) : NULL;
    if (!err && ex) err = json_string_value(json_object_get(ex, "error"));
    const char *sname = gp_slurm_state_name(j->seen);
    json_object_set_new(p, "slurm_state", json_string(sname));
    if (j->exit_code[0]) json_object_set_new(p, "slurm_exit_code", json_string(j->exit_code));
    int sig = ex ? (int)json_integer_value(json_object_get(ex, "signal")) : 0;
    if (!sig && !ex && j->exit_code[0])
        sig = (int)strtol(strchr(j->exit_code, ':') ? strchr(j->exit_code, ':') + 1 : "0", NULL,
                          10); /* sacct's "EXIT:SIGNAL"; a malformed field reads as 0 */
    if ((ex && json_is_true(json_object_get(ex, "timeout"))) || j->seen == GP_SLURM_TIMEOUT ||
        j->seen == GP_SLURM_DEADLINE) {
        if (j->seen == GP_SLURM_TIMEOUT)
            snprintf(msg, sizeof msg, "Slurm job %s exceeded its time limit (TIMEOUT)", j->job_id);
        else
            snprintf(msg, sizeof msg, "timed out after %.0f s (resources.timeout)", b->t->timeout);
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
        gp_coord_crash_payload(p, sig, err, msg, sizeof msg);
    } else if (!outcome && !ex) {
        snprintf(msg, sizeof msg, "Slurm job %s ended (%s%s%s) without an outcome file", j->job_id,
                 sname, j->exit_code[0] ? ", exit code " : "", j->exit_code);
        json_object_set_new(p, "status", json_string("EINTERNAL"));
    } else {
        snprintf(msg, sizeof msg, "%s", err ? err : "the task exited without an outcome");
        if (code) json_object_set_new(p, "exit_code", json_integer(json_integer_value(code)));
        json_object_set_new(p, "status", json_string(status ? status : "EINTERNAL"));
    }
    char out[4200];
    if (j->job_id[0]) out_path(c, j, out, sizeof out); /* Slurm's own output */
    gp_coord_fail_logged(&c->base, i, NO_SLOT, p, msg, log_path, j->job_id[0] ? out : NULL, wall);
}

/* Ingest job i that has ended: outcome (may be NULL), exit file (may be NULL) and the Slurm
 * state last seen. Succeeds only with an OK outcome and a zero exit. */
static void ingest(struct scoord *c, size_t i, json_t *outcome, json_t *ex)
{
    struct sjob *j = &c->sj[i];
    const char *status = outcome ? json_string_value(json_object_get(outcome, "status")) : NULL;
    const json_t *code = ex ? json_object_get(ex, "exit_code") : NULL;
    double wall = ex ? json_num(ex, "wall_s") : outcome ? json_num(outcome, "wall_s") : 0;
    const char *host = ex ? json_string_value(json_object_get(ex, "host")) : NULL;
    int ok = status && !strcmp(status, "OK") && (!ex || (code && json_integer_value(code) == 0));
    char log_path[4096];
    gp_store_log_path(c->base.store, c->base.jobs[i].t->key, log_path, sizeof log_path);
    if (!ok) {
        fail_ended(c, i, outcome, ex, log_path, wall);
        return;
    }
    if (gp_coord_succeed(&c->base, i, NO_SLOT, j->dir, outcome, wall, host,
                         json_pack("{s:s}", "slurm_job", j->job_id)) != 0)
        return; /* recorded as failed; on_fail unqueued it */
    out_path(c, j, log_path, sizeof log_path);
    gp_coord_remove(&c->base, log_path); /* Slurm's own output of a job that succeeded */
    unqueue(c, i, 1);
}

/* --- submission ---------------------------------------------------------------------------- */

/* Prepare job i's attempt directory and spec file. Returns NULL, or a message for a failure. */
static const char *prepare(struct scoord *c, size_t i, char *spec_path, size_t size)
{
    struct gp_coord_job *b = &c->base.jobs[i];
    const struct gp_plan_task *t = b->t;
    char(*paths)[4096] = NULL;
    const char **ptrs = NULL;
    size_t n_art = 0;
    const char *problem = gp_coord_input_paths(&c->base, i, &paths, &ptrs, &n_art);
    if (problem) return problem;
    char dir[4096], scratch[4096], log_path[4096];
    b->attempt++;
    snprintf(dir, sizeof dir, "%s/slurm/%s-%d", gp_store_dir(c->base.store), t->key, b->attempt);
    gp_coord_scratch_path(&c->base, t->key, scratch, sizeof scratch);
    gp_coord_remove(&c->base, dir); /* a stale attempt of an older store */
    struct gp_store_err err = {{0}};
    if (gp_store_mkdir(c->base.store, dir, NULL, 0, &err) != GP_OK ||
        gp_store_mkdir(c->base.store, scratch, NULL, 0, &err) != GP_OK)
        problem =
            (snprintf(c->why, sizeof c->why, "cannot create the task's directories: %s", err.msg),
             c->why);
    else if (gp_store_log_path(c->base.store, t->key, log_path, sizeof log_path) != GP_OK)
        problem = "cannot name the task's log file";
    int log_fd = problem ? -1
                         : gp_store_open_file(c->base.store, log_path,
                                              O_WRONLY | O_CREAT | O_APPEND, 0644, &err);
    if (!problem && log_fd < 0)
        problem =
            (snprintf(c->why, sizeof c->why, "cannot open the task's log: %s", err.msg), c->why);
    if (log_fd >= 0) close(log_fd);
    if (!problem) {
        snprintf(spec_path, size, "%s/spec.json", dir);
        if (gp_slurm_spec_write(c->base.plan, t, spec_path, dir, scratch, log_path, ptrs,
                                b->attempt))
            problem = "cannot write the task spec file";
        else if (!(c->sj[i].dir = strdup(dir)))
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

/* fopen(path, "w") of a file inside the store, never through a link (gp_store_open_file). */
static FILE *store_fopen(struct scoord *c, const char *path)
{
    struct gp_store_err err = {{0}};
    int fd = gp_store_open_file(c->base.store, path, O_WRONLY | O_CREAT | O_TRUNC, 0644, &err);
    FILE *f = fd >= 0 ? fdopen(fd, "w") : NULL;
    if (fd < 0)
        gp_progress_note(c->base.progress, "granpipe: error: %s", err.msg);
    else if (!f)
        close(fd);
    return f;
}

/* Submit jobs idx[0..n) (all of one node, so of one resource set) as one array. */
static void submit_array(struct scoord *c, const size_t *idx, size_t n)
{
    const struct gp_plan_task *t0 = c->base.jobs[idx[0]].t;
    const char *sd = gp_store_dir(c->base.store);
    char base[4200], list[4300], script[4300];
    snprintf(base, sizeof base, "%s/slurm/arrays/%s-%zu", sd, c->base.run_id, ++c->n_arrays);
    snprintf(list, sizeof list, "%s.list", base);
    snprintf(script, sizeof script, "%s.sh", base);
    FILE *lf = store_fopen(c, list);
    size_t *ok = calloc(n, sizeof *ok), n_ok = 0;
    for (size_t i = 0; lf && ok && i < n; i++) {
        char spec[4300];
        const char *problem = prepare(c, idx[i], spec, sizeof spec);
        if (problem) {
            enqueue(c, idx[i]); /* on_fail unqueues */
            gp_coord_fail_status(&c->base, idx[i], NO_SLOT, "EINTERNAL", problem, 0);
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
    FILE *sf = bad ? NULL : store_fopen(c, script);
    if (sf) {
        fprintf(sf,
                "#!/bin/sh\n# granpipe job array: element i runs the task spec on line i+1 of\n"
                "# the list (granpipe run %s, node %s)\n"
                "spec=$(sed -n \"$((${SLURM_ARRAY_TASK_ID:-0} + 1))p\" %s)\n"
                "exec %s worker \"$spec\"\n",
                c->base.run_id, t0->node, qlist, qexe);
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
    /* precedence: command line > the node's resources > the file's `executor:` > defaults */
    const struct gp_plan_executor *pe = gp_plan_executor(c->base.plan);
    const char *part = c->so.partition ? c->so.partition
                       : t0->partition ? t0->partition
                                       : pe->partition;
    const char *acct = c->so.account ? c->so.account : t0->account ? t0->account : pe->account;
    const char *mem = c->so.mem ? c->so.mem : t0->memory;
    const char *walltime = c->so.time ? c->so.time : t0->time;
    int throttle = c->so.throttle > 0 ? c->so.throttle : pe->throttle;
    int cpus = c->so.cpus_per_task > 0 ? c->so.cpus_per_task
               : t0->cpus > 0          ? t0->cpus
               : t0->threads > 0       ? t0->threads
                                       : 1;
    if (throttle > 0)
        snprintf(a_array, sizeof a_array, "--array=0-%zu%%%d", n_ok - 1, throttle);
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
    if (walltime || t0->timeout > 0) {
        char tb[32];
        if (!walltime) fmt_time(t0->timeout + 60, tb, sizeof tb);
        snprintf(a_time, sizeof a_time, "--time=%s", walltime ? walltime : tb);
        argv[k++] = a_time;
    }
    if (part) {
        snprintf(a_part, sizeof a_part, "--partition=%s", part);
        argv[k++] = a_part;
    }
    if (acct) {
        snprintf(a_acct, sizeof a_acct, "--account=%s", acct);
        argv[k++] = a_acct;
    }
    if (mem) {
        snprintf(a_mem, sizeof a_mem, "--mem=%s", mem);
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
        struct gp_coord_job *b = &c->base.jobs[ok[i]];
        struct sjob *j = &c->sj[ok[i]];
        enqueue(c, ok[i]);
        if (!id[0]) {
            char msg[1200];
            snprintf(msg, sizeof msg, "sbatch failed%s%s", err && err[0] ? ": " : "",
                     err && err[0] ? strtok(err, "\n")
                     : rc < 0      ? strerror(errno)
                                   : "");
            gp_coord_fail_status(&c->base, ok[i], NO_SLOT, "EINTERNAL", msg, 0);
            continue;
        }
        snprintf(j->job_id, sizeof j->job_id, "%s_%zu", id, i);
        j->seen = GP_SLURM_PENDING;
        j->submitted = gp_coord_mono();
        j->ended_at = 0;
        j->exit_code[0] = '\0';
        gp_coord_emit(&c->base, "task_started", b->t->key,
                      json_pack("{s:i,s:s,s:s,s:s,s:s}", "attempt", b->attempt, "host",
                                c->base.host, "executor", "slurm", "slurm_job", j->job_id, "dir",
                                j->dir));
        gp_progress_started(c->base.progress, NO_SLOT, b->t->node, b->t->label);
    }
    if (id[0])
        gp_progress_note(c->base.progress, "granpipe: submitted %zu task%s of '%s' as Slurm job %s",
                         n_ok, n_ok == 1 ? "" : "s", t0->node, id);
    free(out);
    free(err);
    free(ok);
}

static void submit_ready(struct scoord *c)
{
    const struct gp_coord *b = &c->base;
    if (gp_coord_stop || b->store_failed || (b->failure_seen && !b->opt->keep_going)) return;
    size_t *idx = calloc(b->n ? b->n : 1, sizeof *idx);
    if (!idx) return;
    for (size_t node = 0; node < gp_plan_node_count(b->plan); node++) {
        size_t n = 0;
        for (size_t i = 0; i < b->n; i++) {
            const struct gp_coord_job *j = &b->jobs[i];
            if (j->state != GP_COORD_WAIT || j->n_unmet || j->t->node_index != node) continue;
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
    for (size_t i = 0; i < c->base.n; i++)
        if (c->sj[i].queued && !strcmp(c->sj[i].job_id, id)) return &c->sj[i];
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
            gp_progress_note(c->base.progress, "granpipe: warning: squeue failed (%s); retrying",
                             err && err[0] ? strtok(err, "\n")
                             : rc < 0      ? strerror(errno)
                                           : "?");
        c->squeue_failing = 1;
        free(out);
        free(err);
        return -1;
    }
    c->squeue_failing = 0;
    for (size_t i = 0; i < c->base.n; i++)
        if (c->sj[i].queued) c->sj[i].seen = GP_SLURM_VANISHED;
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
    for (size_t i = 0; i < c->base.n; i++)
        if (c->sj[i].queued && c->sj[i].seen == GP_SLURM_VANISHED)
            n++, len += strlen(c->sj[i].job_id) + 1;
    if (!n) return;
    char *ids = malloc(len + 1);
    if (!ids) return;
    size_t o = 0;
    for (size_t i = 0; i < c->base.n; i++)
        if (c->sj[i].queued && c->sj[i].seen == GP_SLURM_VANISHED)
            o += (size_t)snprintf(ids + o, len + 1 - o, "%s%s", o ? "," : "", c->sj[i].job_id);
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

/* Decide about queued job i after a poll; returns 1 if something changed. */
static int decide(struct scoord *c, size_t i)
{
    struct gp_coord_job *b = &c->base.jobs[i];
    struct sjob *j = &c->sj[i];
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
            ingest(c, i, outcome, ex);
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
        gp_progress_note(c->base.progress, "granpipe: %s: %s", b->t->label, why);
        gp_coord_emit(&c->base, "task_interrupted", b->t->key,
                      json_pack("{s:s,s:s,s:s}", "reason", why, "slurm_job", j->job_id,
                                "slurm_state", gp_slurm_state_name(j->seen)));
        j->resubmits++;
        unqueue(c, i, 1);
        b->state = GP_COORD_WAIT;
        j->job_id[0] = '\0';
    } else {
        ingest(c, i, NULL, NULL);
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
        gp_coord_flush(&c->base, 0.0);
        if (!c->n_queued || gp_coord_stop || c->base.store_failed) break;
        double now = gp_coord_mono();
        if (now < next_poll) {
            nap(fmin(next_poll - now, 0.5));
            /* between squeue polls: successes show up by their files alone */
            for (size_t i = 0; i < c->base.n && !gp_coord_stop; i++) {
                struct sjob *j = &c->sj[i];
                if (!j->queued || !j->dir || j->seen == GP_SLURM_PENDING) continue;
                char path[4300];
                snprintf(path, sizeof path, "%s/exit.json", j->dir);
                if (access(path, F_OK) == 0 && decide(c, i)) interval = c->so.poll_min_s;
            }
            gp_progress_tick(c->base.progress);
            continue;
        }
        int have = poll_squeue(c) == 0;
        if (have) poll_sacct(c);
        int changed = 0;
        for (size_t i = 0; i < c->base.n; i++)
            if (c->sj[i].queued) changed |= decide(c, i);
        interval = changed ? c->so.poll_min_s : fmin(interval * 1.5, c->so.poll_max_s);
        next_poll = gp_coord_mono() + interval;
        gp_progress_tick(c->base.progress);
    }
}

/* --- start of a run: adoption, defaults ---------------------------------------------------- */

/* gp_coord_reconcile's hook: track the Slurm job of an unfinished task of the plan again. */
static int adopt(struct gp_coord *base, const struct gp_coord_unfinished *u)
{
    struct scoord *c = (struct scoord *)base;
    const struct gp_plan_task *t = u->key ? gp_plan_find_task(base->plan, u->key) : NULL;
    if (!t || !u->slurm_job || !u->dir || base->jobs[t->index].state != GP_COORD_WAIT) return 0;
    struct gp_coord_job *b = &base->jobs[t->index];
    struct sjob *j = &c->sj[t->index];
    enqueue(c, t->index);
    j->adopted = 1;
    b->attempt = u->attempt;
    snprintf(j->job_id, sizeof j->job_id, "%s", u->slurm_job);
    j->dir = strdup(u->dir);
    j->seen = GP_SLURM_UNKNOWN;
    j->submitted = gp_coord_mono();
    gp_coord_emit(base, "task_adopted", u->key,
                  json_pack("{s:s,s:s,s:i}", "slurm_job", u->slurm_job, "from_run",
                            u->run_id ? u->run_id : "", "attempt", b->attempt));
    gp_progress_started(base->progress, NO_SLOT, t->node, t->label);
    return 1;
}

/* The adopted jobs' attempts: counted after the cache pass for tasks planned before. */
static void fix_adopted_attempts(struct scoord *c)
{
    for (size_t i = 0; i < c->base.n; i++)
        if (c->sj[i].adopted && c->base.jobs[i].attempt <= 0) c->base.jobs[i].attempt = 1;
}

static void defaults(struct scoord *c)
{
    if (c->base.opt->slurm)
        c->so = *c->base.opt->slurm;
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
    const char *subs[] = {"slurm", "slurm/arrays", "slurm/out"};
    for (size_t i = 0; i < 3; i++)
        if (gp_store_mkdir(c->base.store, subs[i], NULL, 0, &c->mkdir_err) != GP_OK) return -1;
    return 0;
}

int gp_exec_run_slurm(const struct gp_plan *plan, struct gp_store *store,
                      const struct gp_exec_options *opt, struct gp_exec_summary *sum)
{
    struct scoord c = {0};
    int ok = gp_coord_init(&c.base, plan, store, opt, 0) == 0;
    c.base.on_fail = on_fail;
    c.sj = calloc(c.base.n ? c.base.n : 1, sizeof *c.sj);
    defaults(&c);
    int rc = 2;
    if (!ok || !c.sj) goto out;
    if (make_dirs(&c) != 0) {
        fprintf(opt->out, "granpipe: error: %s\n", c.mkdir_err.msg);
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
    struct gp_coord_signals old;
    gp_coord_catch_signals(&old);
    gp_coord_run_started(&c.base, "slurm");
    if (gp_coord_reconcile(&c.base, adopt) == 0 && gp_coord_plan_cache(&c.base) == 0) {
        fix_adopted_attempts(&c);
        gp_coord_flush(&c.base, 0.0);
        loop(&c);
    }
    size_t left = c.n_queued;
    size_t not_run =
        gp_coord_run_finished(&c.base, json_pack("{s:I}", "slurm_left", (json_int_t)left));
    if (left)
        fprintf(opt->out,
                "granpipe: %zu Slurm job%s still queued or running; 'granpipe run' again adopts "
                "them ('granpipe status' lists their ids; scancel stops them)\n",
                left, left == 1 ? " is" : "s are");
    rc = gp_coord_exit_status(&c.base, not_run);
    gp_coord_restore_signals(&old);
out:
    gp_coord_destroy(&c.base);
    if (sum) *sum = c.base.sum;
    for (size_t i = 0; i < c.base.n && c.sj; i++) free(c.sj[i].dir);
    free(c.sj);
    return rc;
}
