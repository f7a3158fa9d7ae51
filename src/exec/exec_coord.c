/* exec_coord.c: the coordinator core and the helpers shared by the local and the Slurm
 * coordinators (see exec_coord.h). */
#include "exec_coord.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

double gp_coord_mono(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void gp_coord_run_id(char *buf, size_t size)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    struct tm tm;
    gmtime_r(&ts.tv_sec, &tm);
    char stamp[32];
    strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &tm);
    snprintf(buf, size, "%s-%05ld-%04lx", stamp, (long)getpid() % 100000,
             (long)(ts.tv_nsec >> 10) & 0xffff);
}

void gp_coord_host(char *buf, size_t size)
{
    if (gethostname(buf, size) != 0) snprintf(buf, size, "localhost");
    buf[size - 1] = '\0';
}

json_t *gp_coord_argv_json(int argc, char **argv)
{
    json_t *a = json_array();
    for (int i = 0; i < argc; i++) json_array_append_new(a, json_string(argv[i]));
    return a;
}

static json_t *sweep_json(const struct gp_plan_task *t)
{
    json_t *o = json_object();
    for (size_t i = 0; i < t->n_values; i++)
        json_object_set(o, t->values[i]->name, t->values[i]->json);
    return o;
}

json_t *gp_coord_planned_payload(const struct gp_plan *plan, const struct gp_plan_task *t)
{
    json_t *inputs = json_object();
    for (size_t i = 0; i < t->n_inputs; i++) {
        json_t *keys = json_array();
        for (size_t j = 0; j < t->inputs[i].n; j++)
            json_array_append_new(keys,
                                  json_string(gp_plan_task(plan, t->inputs[i].tasks[j])->key));
        json_object_set_new(inputs, t->inputs[i].port, keys);
    }
    json_t *labels = json_array();
    for (size_t i = 0; i < t->n_labels; i++)
        json_array_append_new(labels, json_string(t->labels[i]));
    char *pre = gp_plan_task_preimage(t), *params = gp_plan_task_params(t);
    json_t *o = json_pack("{s:s,s:s,s:s,s:s,s:o,s:o,s:o,s:o,s:o,s:s}", "stage", t->desc->name,
                          "stage_version", t->desc->version, "node", t->node, "label", t->label,
                          "labels", labels, "preimage", pre ? json_loads(pre, 0, NULL) : NULL,
                          "params", params ? json_loads(params, 0, NULL) : NULL, "sweep",
                          sweep_json(t), "inputs", inputs, "library", t->library ? t->library : "");
    free(pre);
    free(params);
    return o;
}

char *gp_coord_log_tail(const char *path, size_t max_lines)
{
    int fd = open(path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    if (fd < 0) return strdup("");
    char buf[4096];
    off_t end = lseek(fd, 0, SEEK_END);
    off_t start = end > (off_t)sizeof buf - 1 ? end - (off_t)sizeof buf + 1 : 0;
    ssize_t got = pread(fd, buf, sizeof buf - 1, start);
    close(fd);
    if (got < 0) got = 0;
    buf[got] = '\0';
    size_t lines = 0;
    char *p = buf + got;
    while (p > buf) {
        p--;
        if (*p == '\n' && p != buf + got - 1 && ++lines == max_lines) {
            p++;
            break;
        }
    }
    return strdup(p);
}

void gp_coord_remove(struct gp_coord *c, const char *path)
{
    struct gp_store_err err = {{0}};
    if (gp_store_remove(c->store, path, &err) != GP_OK)
        gp_progress_note(c->progress, "granpipe: warning: %s", err.msg);
}

const char *gp_coord_signal_name(int sig)
{
    switch (sig) {
    case SIGSEGV:
        return "SIGSEGV";
    case SIGABRT:
        return "SIGABRT";
    case SIGBUS:
        return "SIGBUS";
    case SIGFPE:
        return "SIGFPE";
    case SIGILL:
        return "SIGILL";
    case SIGKILL:
        return "SIGKILL";
    case SIGTERM:
        return "SIGTERM";
    case SIGINT:
        return "SIGINT";
    }
    return "signal";
}

char *gp_coord_path_join(const char *dir, const char *name, const char *ext)
{
    size_t n = strlen(dir) + strlen(name) + strlen(ext) + 3;
    char *p = malloc(n);
    if (p) snprintf(p, n, "%s/%s.%s", dir, name, ext);
    return p;
}

int gp_coord_collect_outputs(struct gp_store *store, const struct gp_stage_desc *desc,
                             const char *attempt_dir, struct gp_store_artifact **arts_out,
                             size_t *n_arts, json_t **arts_json, const char **status, char *msg,
                             size_t msg_size)
{
    size_t n_out = 0;
    for (const struct gp_port_spec *p = desc->ports; p->name; p++) n_out += p->dir == GP_PORT_OUT;
    struct gp_store_artifact *arts = calloc(n_out ? n_out : 1, sizeof *arts);
    json_t *list = json_array();
    size_t n = 0;
    if (!arts || !list) {
        free(arts);
        json_decref(list);
        *status = "ENOMEM";
        snprintf(msg, msg_size, "out of memory");
        return -1;
    }
    for (const struct gp_port_spec *p = desc->ports; p->name; p++) {
        if (p->dir != GP_PORT_OUT) continue;
        char *path = gp_coord_path_join(attempt_dir, p->name, p->format);
        struct stat st;
        if (!path || lstat(path, &st) != 0) {
            free(path);
            if (p->flags & GP_PORT_OPTIONAL) continue;
            snprintf(msg, msg_size, "the stage did not write its output '%s'", p->name);
            *status = "EFORMAT";
            goto fail;
        }
        if (S_ISLNK(st.st_mode)) { /* storing it would follow it out of the store */
            snprintf(msg, msg_size,
                     "output '%s': %s is a symbolic link; a stage writes its outputs as files "
                     "(a store never follows links out of itself)",
                     p->name, path);
            free(path);
            *status = "EFORMAT";
            goto fail;
        }
        struct gp_store_artifact *a = &arts[n];
        struct gp_store_err err = {{0}};
        int rc = gp_store_object_put(store, path, p->format, a->sha256, &a->size, &err);
        free(path);
        if (rc != GP_OK) {
            snprintf(msg, msg_size, "output '%s': %s", p->name, err.msg);
            *status = rc == GP_EFORMAT ? "EFORMAT" : "EIO";
            goto fail;
        }
        snprintf(a->port, sizeof a->port, "%s", p->name);
        snprintf(a->format, sizeof a->format, "%s", p->format);
        n++;
        json_array_append_new(list,
                              json_pack("{s:s,s:s,s:I,s:s}", "port", a->port, "sha256", a->sha256,
                                        "size", (json_int_t)a->size, "format", a->format));
    }
    *arts_out = arts;
    *n_arts = n;
    *arts_json = list;
    return 0;
fail:
    free(arts);
    json_decref(list);
    return -1;
}

/* --- the coordinator core ------------------------------------------------------------------ */

volatile sig_atomic_t gp_coord_stop;

static void on_stop_signal(int sig)
{
    gp_coord_stop = sig; /* poll() and nanosleep() return EINTR: the loop sees it at once */
}

void gp_coord_catch_signals(struct gp_coord_signals *old)
{
    struct sigaction sa = {0};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    gp_coord_stop = 0;
    sigaction(SIGINT, &sa, &old->old_int);
    sigaction(SIGTERM, &sa, &old->old_term);
    sigaction(SIGHUP, &sa, &old->old_hup);
}

void gp_coord_restore_signals(const struct gp_coord_signals *old)
{
    sigaction(SIGINT, &old->old_int, NULL);
    sigaction(SIGTERM, &old->old_term, NULL);
    sigaction(SIGHUP, &old->old_hup, NULL);
}

int gp_coord_init(struct gp_coord *c, const struct gp_plan *plan, struct gp_store *store,
                  const struct gp_exec_options *opt, size_t n_slots)
{
    c->plan = plan;
    c->store = store;
    c->opt = opt;
    c->n = gp_plan_task_count(plan);
    c->jobs = calloc(c->n ? c->n : 1, sizeof *c->jobs);
    c->progress = gp_progress_create(opt->out, opt->tty, c->n, n_slots);
    gp_coord_host(c->host, sizeof c->host);
    gp_coord_run_id(c->run_id, sizeof c->run_id);
    c->t0 = gp_coord_mono();
    if (!c->jobs || !c->progress) return -1;
    return gp_coord_build_graph(c);
}

void gp_coord_destroy(struct gp_coord *c)
{
    snprintf(c->sum.run_id, sizeof c->sum.run_id, "%s", c->run_id);
    for (size_t i = 0; i < c->n && c->jobs; i++) {
        free(c->jobs[i].arts);
        free(c->jobs[i].down);
    }
    free(c->jobs);
    c->jobs = NULL;
    gp_progress_destroy(c->progress);
    c->progress = NULL;
}

int gp_coord_build_graph(struct gp_coord *c)
{
    for (size_t i = 0; i < c->n; i++) {
        const struct gp_plan_task *t = gp_plan_task(c->plan, i);
        c->jobs[i].t = t;
        for (size_t p = 0; p < t->n_inputs; p++)
            for (size_t k = 0; k < t->inputs[p].n; k++) {
                struct gp_coord_job *up = &c->jobs[t->inputs[p].tasks[k]];
                size_t *d = realloc(up->down, (up->n_down + 1) * sizeof *d);
                if (!d) return -1;
                up->down = d;
                up->down[up->n_down++] = i;
                c->jobs[i].n_unmet++;
            }
    }
    return 0;
}

/* Open the group transaction if none is open: events, and the fingerprints that object puts and
 * checks record, join it (one commit for many). */
static void coord_txn(struct gp_coord *c)
{
    struct gp_store_err err = {{0}};
    if (c->in_txn || c->store_failed) return;
    if (gp_store_begin(c->store, &err) == GP_OK) {
        c->in_txn = 1;
        c->txn_started = gp_coord_mono();
    } else {
        gp_progress_note(c->progress, "granpipe: error: %s", err.msg);
        c->store_failed = 1;
    }
}

/* gp_coord_emit() for the run run_id (the events about an earlier run name it). */
static void emit_as(struct gp_coord *c, const char *run_id, const char *kind, const char *key,
                    json_t *payload)
{
    struct gp_store_err err = {{0}};
    if (!payload) payload = json_object();
    coord_txn(c);
    if (!c->store_failed &&
        gp_store_append_json(c->store, run_id, kind, key, payload, NULL, &err) != GP_OK) {
        gp_progress_note(c->progress, "granpipe: error: cannot record '%s': %s", kind, err.msg);
        c->store_failed = 1;
    }
    json_decref(payload);
}

void gp_coord_emit(struct gp_coord *c, const char *kind, const char *key, json_t *payload)
{
    emit_as(c, c->run_id, kind, key, payload);
}

void gp_coord_flush(struct gp_coord *c, double max_age)
{
    if (!c->in_txn || gp_coord_mono() - c->txn_started < max_age) return;
    struct gp_store_err err = {{0}};
    c->in_txn = 0;
    if (gp_store_commit(c->store, &err) != GP_OK) {
        gp_progress_note(c->progress, "granpipe: error: cannot commit events: %s", err.msg);
        c->store_failed = 1;
        c->commit_unsure = gp_store_commit_unsure(c->store);
    }
}

void gp_coord_mark_done(struct gp_coord *c, size_t i)
{
    struct gp_coord_job *j = &c->jobs[i];
    j->state = GP_COORD_DONE;
    for (size_t k = 0; k < j->n_down; k++) c->jobs[j->down[k]].n_unmet--;
}

void gp_coord_skip_downstream(struct gp_coord *c, size_t i)
{
    const struct gp_coord_job *j = &c->jobs[i];
    for (size_t k = 0; k < j->n_down; k++) {
        struct gp_coord_job *d = &c->jobs[j->down[k]];
        if (d->state != GP_COORD_WAIT) continue;
        d->state = GP_COORD_SKIPPED;
        char why[512];
        snprintf(why, sizeof why, "upstream task %s failed", j->t->label);
        gp_coord_emit(c, "task_skipped", d->t->key,
                      json_pack("{s:s,s:s}", "reason", why, "upstream", j->t->key));
        gp_progress_finished(c->progress, (size_t)-1, d->t->node, d->t->label, GP_PROGRESS_SKIPPED,
                             0, why);
        c->sum.skipped++;
        gp_coord_skip_downstream(c, j->down[k]);
    }
}

void gp_coord_fail(struct gp_coord *c, size_t i, size_t slot, json_t *payload, const char *message,
                   double wall)
{
    struct gp_coord_job *j = &c->jobs[i];
    if (c->on_fail) c->on_fail(c, i, payload);
    j->state = GP_COORD_FAILED;
    c->failure_seen = 1;
    c->sum.failed++;
    json_object_set_new(payload, "wall_s", json_real(wall));
    gp_coord_emit(c, "task_failed", j->t->key, payload);
    gp_progress_finished(c->progress, slot, j->t->node, j->t->label, GP_PROGRESS_FAILED, wall,
                         message);
    if (c->opt->keep_going) gp_coord_skip_downstream(c, i);
}

void gp_coord_fail_status(struct gp_coord *c, size_t i, size_t slot, const char *status,
                          const char *message, double wall)
{
    gp_coord_fail(c, i, slot, json_pack("{s:s,s:s}", "status", status, "error", message), message,
                  wall);
}

void gp_coord_crash_payload(json_t *p, int sig, const char *err, char *msg, size_t size)
{
    snprintf(msg, size, "crashed with %s%s%s", gp_coord_signal_name(sig), err ? ": " : "",
             err ? err : "");
    json_object_set_new(p, "signal", json_integer(sig));
    json_object_set_new(p, "signal_name", json_string(gp_coord_signal_name(sig)));
    json_object_set_new(p, "status", json_string("EINTERNAL"));
}

void gp_coord_fail_logged(struct gp_coord *c, size_t i, size_t slot, json_t *p, const char *msg,
                          const char *log_path, const char *fallback_log, double wall)
{
    json_object_set_new(p, "error", json_string(msg));
    char *tail = gp_coord_log_tail(log_path, 20);
    if (tail && !tail[0] && fallback_log) { /* nothing in the task log */
        free(tail);
        tail = gp_coord_log_tail(fallback_log, 20);
    }
    json_object_set_new(p, "log_tail", json_string(tail ? tail : ""));
    free(tail);
    char shown[5400];
    snprintf(shown, sizeof shown, "%s (log: %s)", msg, log_path);
    gp_coord_fail(c, i, slot, p, shown, wall);
}

void gp_coord_scratch_path(const struct gp_coord *c, const char *key, char *buf, size_t size)
{
    snprintf(buf, size, "%s/scratch/%s", gp_store_dir(c->store), key);
}

int gp_coord_succeed(struct gp_coord *c, size_t i, size_t slot, const char *attempt_dir,
                     const json_t *outcome, double wall, const char *host, json_t *extra)
{
    struct gp_coord_job *j = &c->jobs[i];
    const struct gp_stage_desc *d = j->t->desc;
    json_t *arts = NULL;
    const char *status = NULL;
    char msg[700];
    coord_txn(c);
    if (gp_coord_collect_outputs(c->store, d, attempt_dir, &j->arts, &j->n_arts, &arts, &status,
                                 msg, sizeof msg) != 0) {
        json_decref(extra);
        gp_coord_fail_status(c, i, slot, status, msg, wall);
        return -1;
    }
    json_t *metrics = json_object_get(outcome, "metrics");
    json_t *payload = json_pack("{s:o,s:o,s:f,s:s}", "artifacts", arts, "metrics",
                                metrics ? json_incref(metrics) : json_array(), "wall_s", wall,
                                "host", host ? host : c->host);
    if (payload && extra) json_object_update(payload, extra);
    json_decref(extra);
    gp_coord_emit(c, "task_succeeded", j->t->key, payload);
    c->sum.ran++;
    gp_coord_mark_done(c, i);
    gp_progress_finished(c->progress, slot, j->t->node, j->t->label, GP_PROGRESS_RAN, wall, NULL);
    char scratch[4096];
    gp_coord_scratch_path(c, j->t->key, scratch, sizeof scratch);
    gp_coord_remove(c, scratch);
    return 0;
}

static int copy_artifacts(struct gp_coord_job *j, const struct gp_store_artifact *a, size_t n)
{
    j->arts = calloc(n ? n : 1, sizeof *j->arts);
    if (!j->arts) return -1;
    memcpy(j->arts, a, n * sizeof *a);
    j->n_arts = n;
    return 0;
}

/* Append the collected cache hits as one tasks_cached event; *keys is consumed (NULL after). */
static void emit_cached(struct gp_coord *c, json_t **keys)
{
    if (!*keys) return;
    if (json_array_size(*keys))
        gp_coord_emit(c, "tasks_cached", NULL, json_pack("{s:o}", "keys", *keys));
    else
        json_decref(*keys);
    *keys = NULL;
}

/* Whether every label of t (it has several when several points name it) is recorded; a label
 * added to a known task (a new node equal to one that ran) is recorded by planning it again,
 * which is idempotent. 1, 0, or -1 on a store error (reported). */
static int labels_recorded(struct gp_coord *c, const struct gp_plan_task *t)
{
    for (size_t i = 1; i < t->n_labels; i++) {
        struct gp_store_err err = {{0}};
        int known = 0;
        if (gp_store_label_known(c->store, t->key, t->labels[i], &known, &err) != GP_OK) {
            gp_progress_note(c->progress, "granpipe: error: %s", err.msg);
            return -1;
        }
        if (!known) return 0;
    }
    return 1;
}

int gp_coord_plan_cache(struct gp_coord *c)
{
    struct gp_store_cache *cache = NULL;
    struct gp_store_err err = {{0}};
    if (gp_store_cache_load(c->store, &cache, &err) != GP_OK) {
        gp_progress_note(c->progress, "granpipe: error: %s",
                         err.msg[0] ? err.msg : "out of memory");
        return -1;
    }
    size_t n_cached = 0;
    int rc = 0;
    json_t *keys = NULL; /* this chunk of cache hits */
    coord_txn(c);        /* refreshed fingerprints join the events' commit */
    for (size_t i = 0; i < c->n && rc == 0; i++) {
        struct gp_coord_job *j = &c->jobs[i];
        if (j->state != GP_COORD_WAIT) continue; /* adopted */
        int labelled = j->t->n_labels > 1 ? labels_recorded(c, j->t) : 1;
        if (labelled < 0) {
            rc = -1;
            break;
        }
        if (!labelled)
            gp_coord_emit(c, "task_planned", j->t->key, gp_coord_planned_payload(c->plan, j->t));
        const struct gp_store_cache_entry *e = gp_store_cache_find(cache, j->t->key);
        int usable = e != NULL;
        for (size_t k = 0; usable && k < e->n_artifacts; k++)
            usable = gp_store_cache_artifact_check(cache, c->store, &e->artifacts[k],
                                                   c->opt->deep_verify, NULL) == GP_OK;
        if (usable) {
            if (!keys && !(keys = json_array())) rc = -1;
            if (rc || copy_artifacts(j, e->artifacts, e->n_artifacts) != 0 ||
                json_array_append_new(keys, json_string(j->t->key)) != 0) {
                gp_progress_note(c->progress, "granpipe: error: out of memory");
                rc = -1;
                break;
            }
            j->cached = 1;
            gp_coord_mark_done(c, i);
            n_cached++;
            if (json_array_size(keys) == GP_COORD_CACHED_CHUNK) emit_cached(c, &keys);
            continue;
        }
        struct gp_store_task_rec rec = {0};
        if (gp_store_task_lookup(c->store, j->t->key, &rec, &err) != GP_OK) {
            gp_progress_note(c->progress, "granpipe: error: %s", err.msg);
            gp_store_task_rec_free(&rec);
            rc = -1;
            break;
        }
        j->attempt = rec.attempts;
        if (rec.status == GP_STORE_TASK_UNKNOWN && labelled)
            gp_coord_emit(c, "task_planned", j->t->key, gp_coord_planned_payload(c->plan, j->t));
        gp_store_task_rec_free(&rec);
        gp_progress_add_pending(c->progress, j->t->node);
    }
    emit_cached(c, &keys); /* the hits found before an error stay recorded */
    gp_store_cache_free(cache);
    c->sum.cached = n_cached;
    gp_progress_cached(c->progress, n_cached);
    return rc;
}

/* An unfinished task as read (gp_store_query_rows callbacks must not call the store). */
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

static void interrupted(struct gp_coord *c, const struct gp_coord_unfinished *u)
{
    char why[512];
    snprintf(why, sizeof why, "the run %s that started it (%s%s on %s) ended without an outcome",
             u->run_id ? u->run_id : "?", u->slurm_job ? "Slurm job " : "pid ",
             u->slurm_job ? u->slurm_job
             : u->pid     ? u->pid
                          : "?",
             u->host ? u->host : "?");
    gp_coord_emit(c, "task_interrupted", u->key, json_pack("{s:s}", "reason", why));
    c->sum.interrupted++;
}

/* A run recorded as running, as read: run_id, host, pid, ran, cached, failed, skipped. */
struct dead_run {
    char *run_id, *host, *pid;
    json_int_t counts[4];
};

struct dead_list {
    struct dead_run *r;
    size_t n, cap;
};

static int dead_row(void *ctx, const struct gp_store_row *row)
{
    struct dead_list *l = ctx;
    if (l->n == l->cap) {
        size_t cap = l->cap ? 2 * l->cap : 8;
        struct dead_run *r = realloc(l->r, cap * sizeof *r);
        if (!r) return 1;
        l->r = r, l->cap = cap;
    }
    struct dead_run *r = &l->r[l->n++];
    r->run_id = dup_or_null(row->text[0]);
    r->host = dup_or_null(row->text[1]);
    r->pid = dup_or_null(row->text[2]);
    for (int k = 0; k < 4; k++) r->counts[k] = (json_int_t)row->ival[3 + k];
    return 0;
}

/* Every other run still recorded as running is over: this coordinator holds the store's
 * exclusive lock (gp_store_open WRITE, a flock that NFS clients share across hosts), which its
 * coordinator held until it died. Each gets run_interrupted with what the store has of it. */
static int interrupt_dead_runs(struct gp_coord *c)
{
    struct dead_list l = {0};
    struct gp_store_err err = {{0}};
    char sql[1024];
    snprintf(sql, sizeof sql,
             "SELECT r.run_id, r.host, r.pid, coalesce(sum(t.outcome = 'ran'), 0), "
             "coalesce(sum(t.outcome = 'cached'), 0), coalesce(sum(t.outcome = 'failed'), 0), "
             "coalesce(sum(t.outcome = 'skipped'), 0) FROM runs r LEFT JOIN run_tasks t ON "
             "t.run_id = r.run_id WHERE r.status = 'running' AND r.run_id <> '%s' "
             "GROUP BY r.run_id ORDER BY r.first_seq",
             c->run_id); /* run ids are [0-9A-Za-z-] (gp_coord_run_id) */
    int rc = gp_store_query_rows(c->store, sql, NULL, dead_row, &l, &err);
    if (rc != GP_OK)
        gp_progress_note(c->progress, "granpipe: error: %s",
                         err.msg[0] ? err.msg : "out of memory");
    for (size_t i = 0; i < l.n; i++) {
        struct dead_run *r = &l.r[i];
        if (rc == GP_OK && r->run_id) {
            char why[512];
            snprintf(why, sizeof why,
                     "its coordinator (pid %s on %s) ended without recording run_finished; run "
                     "%s found it so, holding the store's lock",
                     r->pid ? r->pid : "?", r->host ? r->host : "?", c->run_id);
            emit_as(c, r->run_id, "run_interrupted", NULL,
                    json_pack("{s:s,s:s,s:{s:I,s:I,s:I,s:I}}", "reason", why, "by_run", c->run_id,
                              "counts", "ran", r->counts[0], "cached", r->counts[1], "failed",
                              r->counts[2], "skipped", r->counts[3]));
        }
        free(r->run_id), free(r->host), free(r->pid);
    }
    if (rc == GP_OK && l.n)
        gp_progress_note(c->progress,
                         "granpipe: %zu earlier run%s ended without finishing (killed?); "
                         "recorded as interrupted",
                         l.n, l.n == 1 ? "" : "s");
    free(l.r);
    return rc == GP_OK ? 0 : -1;
}

int gp_coord_reconcile(struct gp_coord *c, gp_coord_adopt_fn adopt)
{
    if (interrupt_dead_runs(c) != 0) return -1;
    struct unfinished_list l = {0};
    struct gp_store_err err = {{0}};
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
        struct unfinished *r = &l.u[i];
        struct gp_coord_unfinished u = {r->key, r->run_id, r->host,   r->pid,
                                        r->job, r->dir,    r->attempt};
        if (rc == GP_OK) {
            if (adopt && adopt(c, &u))
                adopted++;
            else
                interrupted(c, &u);
        }
        free(r->key), free(r->run_id), free(r->host), free(r->pid), free(r->job), free(r->dir);
    }
    free(l.u);
    if (rc != GP_OK) return -1;
    size_t n = c->sum.interrupted - before;
    if (adopted)
        gp_progress_note(c->progress,
                         "granpipe: adopted %zu Slurm job%s of an earlier run (not resubmitted)",
                         adopted, adopted == 1 ? "" : "s");
    if (n)
        gp_progress_note(c->progress,
                         "granpipe: %zu task%s of an earlier run never finished; %s again", n,
                         n == 1 ? "" : "s", n == 1 ? "it runs" : "they run");
    return 0;
}

void gp_coord_run_started(struct gp_coord *c, const char *executor)
{
    const struct gp_exec_options *opt = c->opt;
    json_t *p = json_pack(
        "{s:s,s:s,s:o,s:s,s:I,s:s,s:I}", "pipeline", gp_plan_name(c->plan), "file",
        gp_plan_path(c->plan), "argv", gp_coord_argv_json(opt->argc, opt->argv), "host", c->host,
        "pid", (json_int_t)getpid(), "granpipe", gp_exec_version(), "n_tasks", (json_int_t)c->n);
    if (p && executor) json_object_set_new(p, "executor", json_string(executor));
    gp_coord_emit(c, "run_started", NULL, p);
    gp_store_set_group_sync(c->store, 1);
}

/* Columns: outcome, count. */
static int outcome_row(void *ctx, const struct gp_store_row *row)
{
    struct gp_exec_summary *n = ctx;
    const char *o = row->text[0] ? row->text[0] : "";
    size_t k = (size_t)row->ival[1];
    if (!strcmp(o, "ran")) n->ran = k;
    if (!strcmp(o, "cached")) n->cached = k;
    if (!strcmp(o, "failed")) n->failed = k;
    if (!strcmp(o, "skipped")) n->skipped = k;
    if (!strcmp(o, "interrupted")) n->interrupted = k;
    return 0;
}

/* Replace the counts of c->sum by the outcomes this run has in the store, once what it emitted
 * is committed: after a failed write (ENOSPC) the events of the failed batch and every later one
 * are not there, and the tasks they describe will run again. */
static void count_recorded(struct gp_coord *c)
{
    gp_coord_flush(c, 0.0);
    struct gp_exec_summary n = {0};
    struct gp_store_err err = {{0}};
    /* the run_tasks view's rows of this run, counted from its two sources: the view itself would
     * look every key up in p_tasks for its label and expand the tasks_cached events of every
     * run before selecting this one's (a cost that grew with the store's history) */
    char sql[512];
    snprintf(sql, sizeof sql,
             "SELECT outcome, sum(n) FROM (SELECT outcome, count(*) AS n FROM p_run_tasks "
             "WHERE run_id = '%s' GROUP BY outcome UNION ALL SELECT 'cached', "
             "json_array_length(payload, '$.keys') FROM events WHERE kind = 'tasks_cached' AND "
             "run_id = '%s') GROUP BY outcome",
             c->run_id, c->run_id); /* run ids are [0-9A-Za-z-] (gp_coord_run_id) */
    if (gp_store_query_rows(c->store, sql, NULL, outcome_row, &n, &err) != GP_OK) {
        gp_progress_note(c->progress,
                         "granpipe: warning: cannot read this run's outcomes back from the store "
                         "(%s); the counts below are those of the coordinator",
                         err.msg[0] ? err.msg : "out of memory");
        return;
    }
    size_t said = c->sum.ran + c->sum.cached + c->sum.failed + c->sum.skipped;
    size_t kept = n.ran + n.cached + n.failed + n.skipped;
    if (kept < said && c->commit_unsure)
        gp_progress_note(c->progress,
                         "granpipe: %zu task outcome%s could not be confirmed: the disk failed "
                         "while syncing them, so the store may hold some of them after all; the "
                         "counts below are the confirmed ones (the next run reuses what is "
                         "there and runs the rest)",
                         said - kept, said - kept == 1 ? "" : "s");
    else if (kept < said)
        gp_progress_note(c->progress,
                         "granpipe: %zu task outcome%s could not be recorded in the store; the "
                         "counts below are what it holds (those tasks run again next time)",
                         said - kept, said - kept == 1 ? "" : "s");
    c->sum.ran = n.ran, c->sum.cached = n.cached, c->sum.failed = n.failed;
    c->sum.skipped = n.skipped, c->sum.interrupted = n.interrupted;
    gp_progress_set_counts(c->progress, n.ran, n.cached, n.failed, n.skipped);
}

size_t gp_coord_run_finished(struct gp_coord *c, json_t *extra_counts)
{
    size_t not_run = 0;
    for (size_t i = 0; i < c->n; i++) not_run += c->jobs[i].state == GP_COORD_WAIT;
    count_recorded(c);
    const char *status = gp_coord_stop                                          ? "interrupted"
                         : (c->sum.failed || c->sum.skipped || c->store_failed) ? "failed"
                                                                                : "ok";
    double wall = gp_coord_mono() - c->t0;
    json_t *p = json_pack("{s:s,s:{s:I,s:I,s:I,s:I,s:I},s:f}", "status", status, "counts", "ran",
                          (json_int_t)c->sum.ran, "cached", (json_int_t)c->sum.cached, "failed",
                          (json_int_t)c->sum.failed, "skipped", (json_int_t)c->sum.skipped,
                          "not_run", (json_int_t)not_run, "wall_s", wall);
    if (p && extra_counts) json_object_update(json_object_get(p, "counts"), extra_counts);
    json_decref(extra_counts);
    gp_coord_emit(c, "run_finished", NULL, p);
    gp_coord_flush(c, 0.0);
    gp_progress_finish(c->progress, gp_coord_mono() - c->t0);
    return not_run;
}

/* After Ctrl-C: which tasks were left unrun (the first few in plan order, then a count), and
 * how to go on. */
static void print_unrun(const struct gp_coord *c, size_t not_run)
{
    enum { SHOWN = 5 };
    fprintf(c->opt->out, "granpipe: interrupted; %zu task%s left unrun:", not_run,
            not_run == 1 ? "" : "s");
    size_t k = 0;
    for (size_t i = 0; i < c->n && k < SHOWN; i++)
        if (c->jobs[i].state == GP_COORD_WAIT)
            fprintf(c->opt->out, "%s %s", k++ ? "," : "", c->jobs[i].t->label);
    if (not_run > k) fprintf(c->opt->out, " and %zu more", not_run - k);
    fprintf(c->opt->out, "\nrun the same command again to resume (what finished is cached and "
                         "is not run again)\n");
}

int gp_coord_exit_status(struct gp_coord *c, size_t not_run)
{
    if (not_run && gp_coord_stop) print_unrun(c, not_run);
    if (not_run && !gp_coord_stop && c->failure_seen && !c->opt->keep_going)
        fprintf(c->opt->out,
                "granpipe: stopped after the first failure; %zu task%s did not run "
                "(use --keep-going to run independent tasks anyway)\n",
                not_run, not_run == 1 ? "" : "s");
    c->sum.stopped = gp_coord_stop != 0;
    return c->store_failed ? 2 : gp_coord_stop ? 130 : (c->sum.failed || not_run) ? 1 : 0;
}

const struct gp_store_artifact *gp_coord_artifact_of(const struct gp_coord_job *j, const char *port)
{
    for (size_t i = 0; i < j->n_arts; i++)
        if (strcmp(j->arts[i].port, port) == 0) return &j->arts[i];
    return NULL;
}

const char *gp_coord_input_paths(const struct gp_coord *c, size_t i, char (**paths_out)[4096],
                                 const char ***ptrs_out, size_t *n_out)
{
    const struct gp_plan_task *t = c->jobs[i].t;
    size_t n = 0;
    for (size_t p = 0; p < t->n_inputs; p++) n += t->inputs[p].n;
    char(*paths)[4096] = calloc(n + 1, sizeof *paths);
    const char **ptrs = calloc(n + 1, sizeof *ptrs);
    static char msg[512];
    const char *problem = NULL;
    if (!paths || !ptrs) problem = "out of memory";
    size_t a = 0;
    for (size_t p = 0; !problem && p < t->n_inputs; p++) {
        const struct gp_plan_input *in = &t->inputs[p];
        for (size_t k = 0; !problem && k < in->n; k++, a++) {
            const struct gp_coord_job *up = &c->jobs[in->tasks[k]];
            const struct gp_store_artifact *art = gp_coord_artifact_of(up, in->from_ports[k]);
            if (!art) {
                snprintf(msg, sizeof msg, "input '%s': task %s produced no '%s' output", in->port,
                         up->t->label, in->from_ports[k]);
                problem = msg;
                break;
            }
            gp_store_object_path(c->store, art->sha256, paths[a], sizeof paths[a]);
            ptrs[a] = paths[a];
        }
    }
    if (problem) {
        free(paths);
        free(ptrs);
        return problem;
    }
    *paths_out = paths;
    *ptrs_out = ptrs;
    *n_out = n;
    return NULL;
}
