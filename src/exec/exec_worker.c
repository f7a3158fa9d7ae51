/*
 * exec_worker.c: `granpipe worker`, the process a Slurm job runs for one task. It reads the task
 * spec written by the coordinator, rebuilds the stage config from the canonical params, runs the
 * task in a child process (crash isolation, the same set-up as a local task: exec_child.c),
 * enforces resources.timeout, and writes the exit file last. It never opens the store: the
 * coordinator ingests the outcome, exit file and outputs.
 *
 * Exit file (JSON, atomic and fsynced; its presence means the worker finished):
 *   {"exit_code": n | "signal": s, "signal_name": name, "timeout": bool, "wall_s": x,
 *    "host": h, "slurm_job": "123_4" | null}
 */
#include "exec_child.h"
#include "exec_coord.h"
#include "exec_task.h"
#include "gp_exec.h"

#include <errno.h>
#include <fcntl.h>
#include <jansson.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static volatile sig_atomic_t got_term;
static void on_term(int sig)
{
    (void)sig;
    got_term = 1;
}

/* The task spec with every array it points into; strings point into `root`. */
struct worker_task {
    json_t *root;
    struct gp_exec_task_spec spec;
    struct gp_exec_input *inputs;
    struct gp_exec_output *outputs;
    const char **paths;
    const struct gp_exec_sweepval **sweep;
    size_t *n_sweep;
    struct gp_exec_sweepval *values;
    struct gp_plugins_cfg *cfg;
};

static void task_free(struct worker_task *w)
{
    free(w->inputs);
    free(w->outputs);
    free(w->paths);
    free(w->sweep);
    free(w->n_sweep);
    free(w->values);
    gp_plugins_cfg_destroy(w->cfg);
    json_decref(w->root);
}

static const char *jstr(const json_t *o, const char *k)
{
    const char *s = json_string_value(json_object_get(o, k));
    return s ? s : "";
}

static int load_task(const char *path, const struct gp_plugins *reg, struct worker_task *w,
                     char *msg, size_t msg_size)
{
    json_error_t je;
    if (!(w->root = json_load_file(path, 0, &je))) {
        snprintf(msg, msg_size, "cannot read the task spec %s: %s", path, je.text);
        return -1;
    }
    const json_t *r = w->root;
    const char *stage = jstr(r, "stage");
    const struct gp_stage_desc *d = gp_plugins_find(reg, stage);
    if (!d) {
        snprintf(msg, msg_size,
                 "stage '%s' is not on this node's search path (GRANPIPE_STAGE_PATH)", stage);
        return -1;
    }
    const char *lib = gp_plugins_library(reg, d), *want = jstr(r, "library");
    if (strcmp(d->version, jstr(r, "stage_version")) || (want[0] && lib && strcmp(lib, want))) {
        snprintf(msg, msg_size,
                 "stage '%s' here is %s from %s, but the coordinator planned %s from %s: the "
                 "nodes must see the same stage libraries",
                 stage, d->version, lib ? lib : "?", jstr(r, "stage_version"), want);
        return -1;
    }
    char *params = json_dumps(json_object_get(r, "params"), JSON_COMPACT | JSON_REAL_PRECISION(17));
    char err[512] = "";
    int rc = params ? gp_plugins_cfg_from_json(d, params, &w->cfg, err, sizeof err) : GP_ENOMEM;
    free(params);
    if (rc != GP_OK) {
        snprintf(msg, msg_size, "the parameters do not fit stage '%s': %s", stage, err);
        return -1;
    }
    const json_t *ins = json_object_get(r, "inputs"), *outs = json_object_get(r, "outputs");
    size_t n_in = json_array_size(ins), n_out = json_array_size(outs), n_art = 0, n_val = 0;
    for (size_t i = 0; i < n_in; i++) {
        const json_t *sw = json_object_get(json_array_get(ins, i), "sweep");
        n_art += json_array_size(json_object_get(json_array_get(ins, i), "paths"));
        for (size_t k = 0; k < json_array_size(sw); k++)
            n_val += json_array_size(json_array_get(sw, k));
    }
    w->inputs = calloc(n_in + 1, sizeof *w->inputs);
    w->outputs = calloc(n_out + 1, sizeof *w->outputs);
    w->paths = calloc(n_art + 1, sizeof *w->paths);
    w->sweep = calloc(n_art + 1, sizeof *w->sweep);
    w->n_sweep = calloc(n_art + 1, sizeof *w->n_sweep);
    w->values = calloc(n_val + 1, sizeof *w->values);
    if (!w->inputs || !w->outputs || !w->paths || !w->sweep || !w->n_sweep || !w->values) {
        snprintf(msg, msg_size, "out of memory");
        return -1;
    }
    size_t a = 0, v = 0;
    for (size_t i = 0; i < n_in; i++) {
        const json_t *in = json_array_get(ins, i), *ps = json_object_get(in, "paths"),
                     *sw = json_object_get(in, "sweep");
        w->inputs[i].port = jstr(in, "port");
        w->inputs[i].n = json_array_size(ps);
        w->inputs[i].paths = &w->paths[a];
        w->inputs[i].sweep = &w->sweep[a];
        w->inputs[i].n_sweep = &w->n_sweep[a];
        for (size_t k = 0; k < json_array_size(ps); k++, a++) {
            const json_t *vals = json_array_get(sw, k);
            w->paths[a] = json_string_value(json_array_get(ps, k));
            w->sweep[a] = &w->values[v];
            w->n_sweep[a] = json_array_size(vals);
            for (size_t s = 0; s < json_array_size(vals); s++, v++) {
                const json_t *val = json_array_get(vals, s);
                w->values[v].name = jstr(val, "name");
                w->values[v].value = json_number_value(json_object_get(val, "value"));
                w->values[v].is_number = json_is_true(json_object_get(val, "is_number"));
            }
        }
    }
    for (size_t i = 0; i < n_out; i++) {
        w->outputs[i].port = jstr(json_array_get(outs, i), "port");
        w->outputs[i].path = jstr(json_array_get(outs, i), "path");
    }
    json_int_t threads = json_integer_value(json_object_get(r, "threads"));
    w->spec = (struct gp_exec_task_spec){
        .key = jstr(r, "key"),
        .label = jstr(r, "label"),
        .desc = d,
        .cfg = gp_plugins_cfg_data(w->cfg),
        .inputs = w->inputs,
        .n_inputs = n_in,
        .outputs = w->outputs,
        .n_outputs = n_out,
        .scratch_dir = jstr(r, "scratch_dir"),
        .outcome_path = jstr(r, "outcome"),
        .threads = threads > 0 ? (int)threads : 1,
        .progress_fd = -1,
        .durable_outcome = 1,
        .host_version = gp_exec_version(),
    };
    return 0;
}

static int write_exit(const char *path, json_t *o)
{
    char tmp[4300];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    int rc = json_dump_file(o, tmp, JSON_INDENT(1));
    int fd = rc == 0 ? open(tmp, O_RDONLY | O_CLOEXEC) : -1;
    if (fd >= 0) {
        rc = fsync(fd);
        close(fd);
    }
    return rc == 0 && rename(tmp, path) == 0 ? 0 : -1;
}

int gp_exec_worker(const char *spec_path, const struct gp_plugins *reg, FILE *errf)
{
    struct worker_task w = {0};
    char msg[1024];
    double t0 = gp_coord_mono();
    char host[256];
    gp_coord_host(host, sizeof host);
    const char *aj = getenv("SLURM_ARRAY_JOB_ID"), *ai = getenv("SLURM_ARRAY_TASK_ID");
    char job[64] = "";
    if (aj && ai) snprintf(job, sizeof job, "%s_%s", aj, ai);
    if (load_task(spec_path, reg, &w, msg, sizeof msg) != 0) {
        fprintf(errf, "granpipe worker: error: %s\n", msg);
        /* tell the coordinator why, if the spec at least named where to */
        const char *exitp = w.root ? json_string_value(json_object_get(w.root, "exit")) : NULL;
        if (exitp) {
            json_t *o = json_pack("{s:i,s:s,s:s,s:s}", "exit_code", 2, "error", msg, "host", host,
                                  "slurm_job", job);
            write_exit(exitp, o);
            json_decref(o);
        }
        task_free(&w);
        return 2;
    }
    setenv("HDF5_USE_FILE_LOCKING", "FALSE", 0); /* one writer per file (R3); NFS rejects locks */
    const char *log_path = jstr(w.root, "log"), *exitp = jstr(w.root, "exit");
    int attempt = (int)json_integer_value(json_object_get(w.root, "attempt"));
    double timeout = json_number_value(json_object_get(w.root, "timeout"));
    const char *g = getenv("GRANPIPE_KILL_GRACE");
    char *end = NULL;
    double grace = g ? strtod(g, &end) : 10.0;
    if (g && (end == g || !(grace >= 0))) grace = 10.0; /* unset or malformed: the default */

    struct sigaction sa = {0};
    sa.sa_handler = on_term;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    fflush(NULL);
    pid_t pid = fork();
    if (pid == 0) {
        signal(SIGTERM, SIG_DFL);
        signal(SIGINT, SIG_DFL);
        gp_exec_child_main(&w.spec, log_path, attempt); /* never returns */
    }
    if (pid < 0) {
        fprintf(errf, "granpipe worker: error: cannot fork: %s\n", strerror(errno));
        task_free(&w);
        return 2;
    }
    setpgid(pid, pid);
    int ws = 0, timed_out = 0, term_sent = 0;
    double kill_at = 0;
    for (;;) {
        pid_t got = waitpid(pid, &ws, WNOHANG);
        if (got == pid) break;
        if (got < 0 && errno != EINTR) break;
        double now = gp_coord_mono();
        if (!term_sent && (got_term || (timeout > 0 && now - t0 >= timeout))) {
            timed_out = !got_term;
            term_sent = 1;
            kill_at = now + grace;
            kill(-pid, SIGTERM);
        } else if (term_sent && now >= kill_at) {
            kill(-pid, SIGKILL);
        }
        struct timespec ts = {0, 50 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    json_t *o = json_pack("{s:b,s:f,s:s,s:s}", "timeout", timed_out, "wall_s", gp_coord_mono() - t0,
                          "host", host, "slurm_job", job);
    int rc;
    if (WIFSIGNALED(ws)) {
        json_object_set_new(o, "signal", json_integer(WTERMSIG(ws)));
        json_object_set_new(o, "signal_name", json_string(gp_coord_signal_name(WTERMSIG(ws))));
        rc = 128 + WTERMSIG(ws);
    } else {
        json_object_set_new(o, "exit_code", json_integer(WEXITSTATUS(ws)));
        rc = WEXITSTATUS(ws);
    }
    if (write_exit(exitp, o) != 0) {
        fprintf(errf, "granpipe worker: error: cannot write %s: %s\n", exitp, strerror(errno));
        rc = rc ? rc : 2;
    }
    json_decref(o);
    task_free(&w);
    return rc;
}
