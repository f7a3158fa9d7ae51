/*
 * gp_mock_host.c: the mock host of gp_mock_host.h (stage tests without the plugin host), shared
 * by the tests of every stage.
 */
#include "gp_mock_host.h"

#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define MOCK_MAX 64

struct gp_mock {
    char dir[256];
    size_t n_in;
    char in_port[MOCK_MAX][64], in_path[MOCK_MAX][512], in_var[MOCK_MAX][64];
    double in_value[MOCK_MAX];
    size_t n_out;
    char out_port[MOCK_MAX][64], out_path[MOCK_MAX][600];
    size_t n_metric;
    char m_name[256][64];
    double m_value[256];
    char error[2048];
    struct gp_mock_progress progress;
    char log[16384]; /* every log line of the runs, as far as it fits */
    size_t log_len;
    char paths[4][700];
    char scratch[600];
    uint64_t rng;
};

struct gp_mock *gp_mock_new(const char *tag)
{
    struct gp_mock *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    snprintf(m->dir, sizeof m->dir, "/tmp/gpmock-%s-XXXXXX", tag);
    if (!mkdtemp(m->dir)) {
        free(m);
        return NULL;
    }
    m->rng = 0x9e3779b97f4a7c15ull;
    return m;
}

void gp_mock_free(struct gp_mock *m)
{
    free(m);
}

const char *gp_mock_dir(const struct gp_mock *m)
{
    return m->dir;
}

const char *gp_mock_path(const struct gp_mock *m, const char *name, int slot)
{
    struct gp_mock *w = (struct gp_mock *)m;
    char tmp[sizeof w->paths[0]];
    snprintf(tmp, sizeof tmp, "%s/%s", m->dir, name);
    memcpy(w->paths[slot & 3], tmp, sizeof tmp);
    return w->paths[slot & 3];
}

void gp_mock_input(struct gp_mock *m, const char *port, const char *path, const char *var,
                   double value)
{
    if (m->n_in >= MOCK_MAX) return;
    snprintf(m->in_port[m->n_in], 64, "%s", port);
    snprintf(m->in_path[m->n_in], 512, "%s", path);
    snprintf(m->in_var[m->n_in], 64, "%s", var ? var : "");
    m->in_value[m->n_in++] = value;
}

#define M(task) ((struct gp_mock *)(task))

static void *mk_alloc(struct gp_task *t, size_t n)
{
    return malloc(n ? n : 1);
}
static void *mk_calloc(struct gp_task *t, size_t a, size_t b)
{
    return calloc(a ? a : 1, b ? b : 1);
}
static void mk_free(struct gp_task *t, void *p)
{
    free(p);
}
static void mk_log(struct gp_task *t, int level, const char *fmt, ...)
{
    struct gp_mock *m = M(t);
    char line[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    const int w = snprintf(m->log + m->log_len, sizeof m->log - m->log_len, "%s\n", line);
    if (w > 0 && (size_t)w < sizeof m->log - m->log_len) m->log_len += (size_t)w;
    if (!getenv("GP_MOCK_VERBOSE") && level > GP_LOG_WARN) return;
    fprintf(stderr, "[stage log %d] %s\n", level, line);
}
static int mk_error(struct gp_task *t, int status, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(M(t)->error, sizeof M(t)->error, fmt, ap);
    va_end(ap);
    return status;
}
static void mk_progress(struct gp_task *t, double f, const char *note)
{
    struct gp_mock_progress *p = &M(t)->progress;
    if (p->reports && f < p->last) p->backwards++;
    if (!(f >= 0 && f <= 1)) p->out_of_range++;
    p->last = f;
    p->reports++;
    if (note && strncmp(note, "writing", 7) == 0) {
        if (!p->first_writing_note[0]) {
            snprintf(p->first_writing_note, sizeof p->first_writing_note, "%s", note);
            p->at_first_writing = f;
        }
        snprintf(p->last_writing_note, sizeof p->last_writing_note, "%s", note);
    }
}

const struct gp_mock_progress *gp_mock_progress(const struct gp_mock *m)
{
    return &m->progress;
}
static int mk_metric(struct gp_task *t, const char *name, double v, const char *unit)
{
    struct gp_mock *m = M(t);
    if (!isfinite(v)) return GP_EINVAL;
    for (size_t i = 0; i < m->n_metric; i++)
        if (!strcmp(m->m_name[i], name)) {
            m->m_value[i] = v;
            return GP_OK;
        }
    if (m->n_metric >= 256) return GP_ENOMEM;
    snprintf(m->m_name[m->n_metric], 64, "%s", name);
    m->m_value[m->n_metric++] = v;
    return GP_OK;
}
static const char *mk_output_path(struct gp_task *t, const char *port)
{
    struct gp_mock *m = M(t);
    for (size_t i = 0; i < m->n_out; i++)
        if (!strcmp(m->out_port[i], port)) return m->out_path[i];
    if (m->n_out >= MOCK_MAX) return NULL;
    snprintf(m->out_port[m->n_out], 64, "%s", port);
    char tmp[600];
    snprintf(tmp, sizeof tmp, "%s/out-%s", m->dir, port);
    memcpy(m->out_path[m->n_out], tmp, sizeof tmp);
    return m->out_path[m->n_out++];
}
static size_t mk_input_count(struct gp_task *t, const char *port)
{
    size_t n = 0;
    for (size_t i = 0; i < M(t)->n_in; i++) n += !strcmp(M(t)->in_port[i], port);
    return n;
}
static long mk_find(struct gp_mock *m, const char *port, size_t index)
{
    for (size_t i = 0; i < m->n_in; i++)
        if (!strcmp(m->in_port[i], port) && index-- == 0) return (long)i;
    return -1;
}
static const char *mk_input_path(struct gp_task *t, const char *port, size_t index)
{
    long i = mk_find(M(t), port, index);
    return i < 0 ? NULL : M(t)->in_path[i];
}
static int mk_sweep(struct gp_task *t, const char *port, size_t index, const char *name, double *v)
{
    long i = mk_find(M(t), port, index);
    if (i < 0 || strcmp(M(t)->in_var[i], name)) return GP_ENOTFOUND;
    *v = M(t)->in_value[i];
    return GP_OK;
}
static const char *mk_scratch(struct gp_task *t)
{
    char tmp[600];
    snprintf(tmp, sizeof tmp, "%s/scratch", M(t)->dir);
    memcpy(M(t)->scratch, tmp, sizeof tmp);
    return M(t)->scratch;
}
static uint64_t mk_seed(struct gp_task *t)
{
    return 12345;
}
static double mk_uniform(struct gp_task *t)
{
    uint64_t *s = &M(t)->rng;
    *s ^= *s << 13, *s ^= *s >> 7, *s ^= *s << 17;
    return (double)(*s >> 11) / 9007199254740992.0;
}
static int mk_threads(struct gp_task *t)
{
    const char *e = getenv("GP_MOCK_THREADS");
    char *end;
    long n = e ? strtol(e, &end, 10) : 0;
    return e && end != e && n > 0 && n <= 1024 ? (int)n : 1;
}
static int mk_stop(struct gp_task *t)
{
    return 0;
}
static const char *mk_key(struct gp_task *t)
{
    return "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";
}
static const char *mk_version(struct gp_task *t)
{
    return "0.1.0-mock";
}

static const struct gp_host_api mock_api = {
    .struct_size = sizeof(struct gp_host_api),
    .abi_minor = GP_STAGE_ABI_MINOR,
    .alloc = mk_alloc,
    .calloc = mk_calloc,
    .free = mk_free,
    .log = mk_log,
    .error = mk_error,
    .progress = mk_progress,
    .metric = mk_metric,
    .output_path = mk_output_path,
    .input_count = mk_input_count,
    .input_path = mk_input_path,
    .input_sweep_value = mk_sweep,
    .scratch_dir = mk_scratch,
    .seed = mk_seed,
    .uniform = mk_uniform,
    .threads = mk_threads,
    .should_stop = mk_stop,
    .task_key = mk_key,
    .host_version = mk_version,
};

/* Config values live until the process ends (tests are short). */
static int mock_set(const struct gp_param_spec *p, char *cfg, const char *text)
{
    char *end = NULL;
    switch (p->type) {
    case GP_PARAM_DOUBLE: {
        double v = strtod(text, &end);
        memcpy(cfg + p->offset, &v, sizeof v);
        return end != text ? 0 : -1;
    }
    case GP_PARAM_INT: {
        int64_t v = (int64_t)strtod(text, &end);
        memcpy(cfg + p->offset, &v, sizeof v);
        return end != text ? 0 : -1;
    }
    case GP_PARAM_BOOL: {
        int v = !strcmp(text, "true") || !strcmp(text, "1");
        memcpy(cfg + p->offset, &v, sizeof v);
        return 0;
    }
    case GP_PARAM_LIST: {
        double *v = calloc(64, sizeof(double));
        size_t n = 0;
        const char *s = text;
        while (*s && n < 64) {
            while (*s == '[' || *s == ',' || *s == ' ') s++;
            if (!*s || *s == ']') break;
            v[n++] = strtod(s, &end);
            if (end == s) return -1;
            s = end;
        }
        struct gp_double_list l = {v, n};
        memcpy(cfg + p->offset, &l, sizeof l);
        return 0;
    }
    default: {
        const char *v = strdup(text);
        memcpy(cfg + p->offset, &v, sizeof v);
        return 0;
    }
    }
}

/* Free what mock_set allocated into cfg (strings and lists), then cfg itself. */
static void cfg_free(const struct gp_stage_desc *d, char *cfg)
{
    for (const struct gp_param_spec *p = d->params; cfg && p && p->name; p++) {
        if (p->type == GP_PARAM_LIST) {
            struct gp_double_list l;
            memcpy(&l, cfg + p->offset, sizeof l);
            free((void *)l.v);
        } else if (p->type == GP_PARAM_STRING || p->type == GP_PARAM_ENUM ||
                   p->type == GP_PARAM_PATH) {
            char *v;
            memcpy(&v, cfg + p->offset, sizeof v);
            free(v);
        }
    }
    free(cfg);
}

int gp_mock_run(struct gp_mock *m, const char *lib, const char *const *overrides)
{
    const char *dir = getenv("GRANPIPE_STAGE_PATH");
    char path[1024];
    char libname[256], want[256] = ""; /* "dem:dem.heap": library dem.so, stage dem.heap */
    memset(&m->progress, 0, sizeof m->progress); /* per run */
    snprintf(libname, sizeof libname, "%s", lib);
    char *colon = strchr(libname, ':');
    if (colon) *colon = 0, snprintf(want, sizeof want, "%s", colon + 1);
    snprintf(path, sizeof path, "%s/%s.so", dir ? dir : ".", libname);
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) return mk_error((struct gp_task *)m, GP_EINTERNAL, "dlopen: %s", dlerror());
    gp_stage_descriptor_fn fn;
    *(void **)&fn = dlsym(h, GP_STAGE_DESCRIPTOR_SYMBOL);
    const struct gp_stage_desc *d = fn ? fn(0) : NULL;
    for (uint32_t k = 1; d && want[0] && strcmp(d->name, want); k++) d = fn(k);
    if (!d) return mk_error((struct gp_task *)m, GP_EINTERNAL, "no descriptor in %s", path);
    char *cfg = calloc(1, d->cfg_size + 1);
    for (const struct gp_param_spec *p = d->params; p && p->name; p++) {
        const char *val = p->default_value;
        size_t n = strlen(p->name);
        for (const char *const *o = overrides; o && *o; o++)
            if (!strncmp(*o, p->name, n) && (*o)[n] == '=') val = *o + n + 1;
        if (!val || mock_set(p, cfg, val)) {
            cfg_free(d, cfg);
            return mk_error((struct gp_task *)m, GP_EINTERNAL, "%s '%s'",
                            val ? "bad value for" : "required", p->name);
        }
    }
    for (const char *const *o = overrides; o && *o; o++) {
        int known = 0;
        for (const struct gp_param_spec *p = d->params; p && p->name; p++) {
            size_t n = strlen(p->name);
            known |= !strncmp(*o, p->name, n) && (*o)[n] == '=';
        }
        if (!known) {
            cfg_free(d, cfg);
            return mk_error((struct gp_task *)m, GP_EINTERNAL, "unknown '%s'", *o);
        }
    }
    char msg[512] = "";
    if (d->check && d->check(cfg, msg, sizeof msg) != GP_OK) {
        cfg_free(d, cfg);
        return mk_error((struct gp_task *)m, GP_EINVAL, "check: %s", msg);
    }
    void *st = NULL;
    int rc = d->create(&mock_api, (struct gp_task *)m, cfg, &st);
    if (rc == GP_OK) {
        rc = d->run(st);
        d->destroy(st);
    }
    cfg_free(d, cfg);
    /* the module stays loaded: stages may have registered atexit-free globals (HDF5) */
    return rc;
}

const char *gp_mock_output(const struct gp_mock *m, const char *port)
{
    for (size_t i = 0; i < m->n_out; i++)
        if (!strcmp(m->out_port[i], port)) return m->out_path[i];
    return NULL;
}

double gp_mock_metric(const struct gp_mock *m, const char *name)
{
    for (size_t i = 0; i < m->n_metric; i++)
        if (!strcmp(m->m_name[i], name)) return m->m_value[i];
    return NAN;
}

const char *gp_mock_error(const struct gp_mock *m)
{
    return m->error;
}

const char *gp_mock_log(const struct gp_mock *m)
{
    return m->log;
}
