/*
 * exec_task_run.c: the host side of one running task. Implements the gp_host_api table the stage
 * calls (memory, log, error, progress, metrics, ports, scratch, seed, RNG, threads, stop flag),
 * drives the stage lifecycle, and writes the outcome file the coordinator ingests.
 *
 * Runs inside the task's own process: the only shared state is this process's.
 */
#include "exec_task.h"

#include <errno.h>
#include <fcntl.h>
#include <gsl/gsl_rng.h>
#include <jansson.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define GP_MAX_METRICS 256
#define GP_ERROR_MAX   2048

struct gp_metric {
    char name[64];
    char unit[32];
    double value;
};

struct gp_task {
    const struct gp_exec_task_spec *spec;
    char error[GP_ERROR_MAX];
    struct gp_metric metrics[GP_MAX_METRICS];
    size_t n_metrics;
    gsl_rng *rng;
    uint64_t seed;
    double last_progress_time;
    long alloc_calls;
    long fail_alloc_at; /* fault injection: the Nth allocation fails (GRANPIPE_FAIL_ALLOC_AT) */
};

static volatile sig_atomic_t stop_requested;

static void on_sigterm(int sig)
{
    (void)sig;
    stop_requested = 1;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* --- memory ------------------------------------------------------------------------------- */

static int alloc_should_fail(struct gp_task *t)
{
    return t->fail_alloc_at > 0 &&
           __atomic_add_fetch(&t->alloc_calls, 1, __ATOMIC_RELAXED) == t->fail_alloc_at;
}

static void *host_alloc(struct gp_task *t, size_t size)
{
    return alloc_should_fail(t) ? NULL : malloc(size ? size : 1);
}

static void *host_calloc(struct gp_task *t, size_t count, size_t size)
{
    return alloc_should_fail(t) ? NULL : calloc(count ? count : 1, size ? size : 1);
}

static void host_free(struct gp_task *t, void *p)
{
    (void)t;
    free(p);
}

/* --- log and errors ------------------------------------------------------------------------ */

static void host_log(struct gp_task *t, int level, const char *fmt, ...)
{
    static const char *names[] = {"error", "warning", "info", "debug"};
    char line[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    time_t now = time(NULL);
    struct tm tm;
    char stamp[32];
    localtime_r(&now, &tm);
    strftime(stamp, sizeof stamp, "%H:%M:%S", &tm);
    fprintf(stderr, "%s %s: %s: %s\n", stamp, t->spec->desc->name,
            names[level < 0   ? 0
                  : level > 3 ? 3
                              : level],
            line);
    fflush(stderr);
}

static int host_error(struct gp_task *t, int status, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(t->error, sizeof t->error, fmt, ap);
    va_end(ap);
    fprintf(stderr, "error: %s\n", t->error);
    fflush(stderr);
    return status;
}

/* --- progress and metrics ------------------------------------------------------------------ */

static void host_progress(struct gp_task *t, double fraction, const char *note)
{
    int fd = t->spec->progress_fd;
    if (fd < 0 || !(fraction >= 0.0)) return;
    if (fraction > 1.0) fraction = 1.0;
    double now = now_s();
    if (fraction < 1.0 && now - t->last_progress_time < 0.2) return;
    t->last_progress_time = now;
    char line[256];
    int n = snprintf(line, sizeof line, "P %.6f %s", fraction, note ? note : "");
    if (n < 0) return;
    if ((size_t)n >= sizeof line - 1) n = (int)sizeof line - 2;
    for (int i = 2; i < n; i++)
        if (line[i] == '\n') line[i] = ' ';
    line[n++] = '\n';
    ssize_t w = write(fd, line, (size_t)n); /* one write below PIPE_BUF: atomic */
    (void)w;
}

static int valid_name(const char *s, size_t max)
{
    size_t n = s ? strlen(s) : 0;
    if (n == 0 || n >= max) return 0;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (!(c == '_' || c == '.' || (c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') ||
              (c >= 'A' && c <= 'Z')))
            return 0;
    }
    return !(s[0] >= '0' && s[0] <= '9');
}

static int host_metric(struct gp_task *t, const char *name, double value, const char *unit)
{
    if (!valid_name(name, sizeof t->metrics[0].name) || !isfinite(value)) return GP_EINVAL;
    if (unit && strlen(unit) >= sizeof t->metrics[0].unit) return GP_EINVAL;
    struct gp_metric *m = NULL;
    for (size_t i = 0; i < t->n_metrics; i++)
        if (strcmp(t->metrics[i].name, name) == 0) m = &t->metrics[i];
    if (!m) {
        if (t->n_metrics == GP_MAX_METRICS) return GP_ENOMEM;
        m = &t->metrics[t->n_metrics++];
        snprintf(m->name, sizeof m->name, "%s", name);
    }
    snprintf(m->unit, sizeof m->unit, "%s", unit ? unit : "");
    m->value = value;
    return GP_OK;
}

/* --- ports --------------------------------------------------------------------------------- */

static const char *host_output_path(struct gp_task *t, const char *port)
{
    for (size_t i = 0; port && i < t->spec->n_outputs; i++)
        if (strcmp(t->spec->outputs[i].port, port) == 0) return t->spec->outputs[i].path;
    return NULL;
}

static const struct gp_exec_input *find_input(struct gp_task *t, const char *port)
{
    for (size_t i = 0; port && i < t->spec->n_inputs; i++)
        if (strcmp(t->spec->inputs[i].port, port) == 0) return &t->spec->inputs[i];
    return NULL;
}

static size_t host_input_count(struct gp_task *t, const char *port)
{
    const struct gp_exec_input *in = find_input(t, port);
    return in ? in->n : 0;
}

static const char *host_input_path(struct gp_task *t, const char *port, size_t index)
{
    const struct gp_exec_input *in = find_input(t, port);
    return in && index < in->n ? in->paths[index] : NULL;
}

static int host_input_sweep_value(struct gp_task *t, const char *port, size_t index,
                                  const char *name, double *value)
{
    const struct gp_exec_input *in = find_input(t, port);
    if (!in || index >= in->n || !in->sweep || !name) return GP_ENOTFOUND;
    for (size_t j = 0; j < in->n_sweep[index]; j++) {
        const struct gp_exec_sweepval *v = &in->sweep[index][j];
        if (strcmp(v->name, name) == 0 && v->is_number) {
            *value = v->value;
            return GP_OK;
        }
    }
    return GP_ENOTFOUND;
}

/* --- the rest ------------------------------------------------------------------------------ */

static const char *host_scratch_dir(struct gp_task *t)
{
    return t->spec->scratch_dir;
}

static uint64_t host_seed(struct gp_task *t)
{
    return t->seed;
}

static double host_uniform(struct gp_task *t)
{
    return gsl_rng_uniform(t->rng);
}

static int host_threads(struct gp_task *t)
{
    return t->spec->threads > 0 ? t->spec->threads : 1;
}

static int host_should_stop(struct gp_task *t)
{
    (void)t;
    return stop_requested != 0;
}

static const char *host_task_key(struct gp_task *t)
{
    return t->spec->key;
}

static const char *host_version(struct gp_task *t)
{
    return t->spec->host_version;
}

static const struct gp_host_api host_api = {
    .struct_size = sizeof(struct gp_host_api),
    .abi_minor = GP_STAGE_ABI_MINOR,
    .alloc = host_alloc,
    .calloc = host_calloc,
    .free = host_free,
    .log = host_log,
    .error = host_error,
    .progress = host_progress,
    .metric = host_metric,
    .output_path = host_output_path,
    .input_count = host_input_count,
    .input_path = host_input_path,
    .input_sweep_value = host_input_sweep_value,
    .scratch_dir = host_scratch_dir,
    .seed = host_seed,
    .uniform = host_uniform,
    .threads = host_threads,
    .should_stop = host_should_stop,
    .task_key = host_task_key,
    .host_version = host_version,
};

/* The seed is the first 64 bits of the task key: a SHA-256 of everything that determines it. */
static uint64_t seed_from_key(const char *key)
{
    uint64_t s = 0;
    for (int i = 0; i < 16 && key[i]; i++) {
        char c = key[i];
        s = (s << 4) | (uint64_t)(c <= '9' ? c - '0' : (c | 32) - 'a' + 10);
    }
    return s;
}

static int write_outcome(const struct gp_task *t, int status, double wall)
{
    const struct gp_exec_task_spec *spec = t->spec;
    json_t *root = json_object(), *metrics = json_array(), *outputs = json_array();
    json_object_set_new(root, "status", json_string(gp_exec_status_name(status)));
    json_object_set_new(root, "error",
                        status == GP_OK ? json_null()
                        : t->error[0]   ? json_string(t->error)
                                        : json_string(gp_exec_status_text(status)));
    json_object_set_new(root, "wall_s", json_real(wall));
    for (size_t i = 0; i < t->n_metrics; i++)
        json_array_append_new(metrics,
                              json_pack("{s:s,s:f,s:s}", "name", t->metrics[i].name, "value",
                                        t->metrics[i].value, "unit", t->metrics[i].unit));
    json_object_set_new(root, "metrics", metrics);
    for (size_t i = 0; i < spec->n_outputs; i++)
        if (access(spec->outputs[i].path, F_OK) == 0)
            json_array_append_new(outputs, json_pack("{s:s,s:s}", "port", spec->outputs[i].port,
                                                     "path", spec->outputs[i].path));
    json_object_set_new(root, "outputs", outputs);

    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s.tmp", spec->outcome_path);
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0644);
    int rc = -1;
    if (fd >= 0) {
        char *text = json_dumps(root, JSON_INDENT(1) | JSON_REAL_PRECISION(17));
        size_t len = text ? strlen(text) : 0;
        if (text && write(fd, text, len) == (ssize_t)len &&
            (!spec->durable_outcome || fsync(fd) == 0))
            rc = 0;
        free(text);
        if (close(fd) != 0) rc = -1;
        if (rc == 0 && rename(tmp, spec->outcome_path) != 0) rc = -1;
    }
    json_decref(root);
    return rc;
}

int gp_exec_task_run(const struct gp_exec_task_spec *spec)
{
    struct gp_task *t = calloc(1, sizeof *t);
    if (!t) return GP_ENOMEM;
    t->spec = spec;
    t->seed = seed_from_key(spec->key);
    t->rng = gsl_rng_alloc(gsl_rng_mt19937);
    if (!t->rng) {
        free(t);
        return GP_ENOMEM;
    }
    gsl_rng_set(t->rng, (unsigned long)t->seed);
    const char *fail_at = getenv("GRANPIPE_FAIL_ALLOC_AT");
    t->fail_alloc_at = fail_at ? strtol(fail_at, NULL, 10) : 0;

    struct sigaction sa = {0};
    sa.sa_handler = on_sigterm;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, NULL);

    double t0 = now_s();
    const struct gp_stage_desc *d = spec->desc;
    void *state = NULL;
    int status = d->create(&host_api, t, spec->cfg, &state);
    if (status == GP_OK) {
        status = d->run(state);
        if (d->destroy) d->destroy(state);
    }
    if (status == GP_OK && stop_requested) status = GP_ECANCELED;
    if (status == GP_OK) host_progress(t, 1.0, NULL);
    int wrc = write_outcome(t, status, now_s() - t0);
    gsl_rng_free(t->rng);
    free(t);
    return wrc == 0 ? status : GP_EIO;
}
