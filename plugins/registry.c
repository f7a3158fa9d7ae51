/*
 * registry.c: the registry of stages: walks the search path in order (refusing relative
 * GRANPIPE_STAGE_PATH entries and untrusted directories), lists the libraries, loads them (all at
 * once, or in lazy mode only as lookups need them), keeps the first stage of each name in search
 * order (later duplicates are warned about), remembers why a library or directory was refused,
 * answers lookups.
 */
#include "plugin_load.h"

#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#ifndef GP_STAGE_BUILD_DIR_STR
#define GP_STAGE_BUILD_DIR_STR ""
#endif
#ifndef GP_STAGE_INSTALL_DIR_STR
#define GP_STAGE_INSTALL_DIR_STR ""
#endif

struct gp__entry {
    const struct gp_stage_desc *desc;
    size_t lib;  /* index in libs */
    size_t rank; /* the library's position in the search order (its candidate index) */
    int pinned;  /* returned by a lookup: stays the answer (lazy mode loads more later) */
};

struct gp__candidate { /* a *.so found on the search path */
    char *path;
    const char *base; /* file name inside path */
    int loaded;
};

struct gp__refusal {  /* a library or directory of the search path that was not loaded */
    char *path;       /* as found on the search path */
    const char *base; /* its file name ("" for a directory) */
    char *why;        /* "/p/x.so is in a world-writable directory" */
    int trust;        /* refused by the trust rules (else it failed to load) */
};

struct gp_plugins {
    struct gp__refusal *refused;
    size_t n_refused;
    char **dirs;
    size_t n_dirs;
    struct gp__candidate *cands; /* search order */
    size_t n_cands;
    int all_loaded;
    pthread_mutex_t lock; /* lazy loading behind the const lookups */
    struct gp__library *libs;
    size_t n_libs;
    struct gp__entry *stages; /* sorted by name */
    size_t n_stages;
    char **warnings;
    size_t n_warnings;
};

static void warn(struct gp_plugins *r, const char *fmt, ...) GP_PRINTF(2, 3);
static void warn(struct gp_plugins *r, const char *fmt, ...)
{
    char buf[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    char **w = realloc(r->warnings, (r->n_warnings + 1) * sizeof *w);
    if (!w) return;
    r->warnings = w;
    if ((w[r->n_warnings] = strdup(buf))) r->n_warnings++;
}

static void refuse(struct gp_plugins *r, const char *path, int is_dir, const char *why, int trust)
{
    struct gp__refusal *f = realloc(r->refused, (r->n_refused + 1) * sizeof *f);
    if (!f) return;
    r->refused = f;
    char *p = strdup(path), *w = strdup(why);
    if (!p || !w) {
        free(p);
        free(w);
        return;
    }
    const char *slash = strrchr(p, '/');
    f[r->n_refused++] = (struct gp__refusal){p, is_dir ? "" : slash ? slash + 1 : p, w, trust};
}

static void add_dir(struct gp_plugins *r, const char *dir, int explicit_dir)
{
    if (!dir || !*dir) return; /* an empty entry never means '.' */
    char real[PATH_MAX];
    struct stat st;
    if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode)) {
        if (explicit_dir) warn(r, "stage directory '%s' does not exist", dir);
        return;
    }
    if (!realpath(dir, real)) return;
    for (size_t i = 0; i < r->n_dirs; i++)
        if (!strcmp(r->dirs[i], real)) return;
    char **d = realloc(r->dirs, (r->n_dirs + 1) * sizeof *d);
    if (!d) return;
    r->dirs = d;
    if ((d[r->n_dirs] = strdup(real))) r->n_dirs++;
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static int cmp_entry(const void *a, const void *b)
{
    return strcmp(((const struct gp__entry *)a)->desc->name,
                  ((const struct gp__entry *)b)->desc->name);
}

static void load_lib(struct gp_plugins *r, const char *path, size_t rank)
{
    char err[2048];
    struct gp__library lib;
    if (gp__library_open(path, &lib, err, sizeof err) != GP_OK) {
        warn(r, "%s%s; skipped", lib.refused ? "refusing stage library: " : "", err);
        refuse(r, path, 0, err, lib.refused);
        return;
    }
    struct gp__library *libs = realloc(r->libs, (r->n_libs + 1) * sizeof *libs);
    if (!libs) {
        gp__library_close(&lib);
        return;
    }
    r->libs = libs;
    size_t li = r->n_libs++;
    libs[li] = lib;
    for (size_t k = 0; k < lib.n_descs; k++) {
        const struct gp_stage_desc *d = lib.descs[k];
        struct gp__entry *dup = NULL;
        for (size_t i = 0; i < r->n_stages; i++)
            if (!strcmp(r->stages[i].desc->name, d->name)) dup = &r->stages[i];
        if (dup && dup->pinned) { /* lazy mode found it in the library named after it */
            warn(r,
                 "stage '%s' in '%s' is also in '%s', the library named after it; using that one",
                 d->name, path, r->libs[dup->lib].path);
            continue;
        }
        if (dup) { /* the one earlier in the search order wins, whatever was loaded first */
            const char *later = dup->rank < rank ? path : r->libs[dup->lib].path;
            const char *first = dup->rank < rank ? r->libs[dup->lib].path : path;
            warn(r,
                 "stage '%s' in '%s' is also in '%s', which comes first in the search path; "
                 "using that one",
                 d->name, later, first);
            if (rank < dup->rank) *dup = (struct gp__entry){d, li, rank, 0};
            continue;
        }
        struct gp__entry *s = realloc(r->stages, (r->n_stages + 1) * sizeof *s);
        if (!s) break;
        r->stages = s;
        s[r->n_stages++] = (struct gp__entry){d, li, rank, 0};
    }
    qsort(r->stages, r->n_stages, sizeof *r->stages, cmp_entry);
}

static void load_candidate(struct gp_plugins *r, size_t i)
{
    if (r->cands[i].loaded) return;
    r->cands[i].loaded = 1;
    load_lib(r, r->cands[i].path, i);
}

static void load_all(struct gp_plugins *r)
{
    if (r->all_loaded) return;
    for (size_t i = 0; i < r->n_cands; i++) load_candidate(r, i);
    r->all_loaded = 1;
}

/* Every query but a lookup by name needs the whole registry: load what lazy mode left out. */
static const struct gp_plugins *complete(const struct gp_plugins *cr)
{
    struct gp_plugins *r = (struct gp_plugins *)cr; /* loading is invisible to callers */
    pthread_mutex_lock(&r->lock);
    load_all(r);
    pthread_mutex_unlock(&r->lock);
    return cr;
}

static void scan_dir(struct gp_plugins *r, const char *dir)
{
    DIR *dh = opendir(dir);
    if (!dh) {
        warn(r, "cannot read stage directory '%s': %s", dir, strerror(errno));
        return;
    }
    char **names = NULL;
    size_t n = 0;
    struct dirent *e;
    while ((e = readdir(dh))) {
        size_t len = strlen(e->d_name);
        if (len < 4 || strcmp(e->d_name + len - 3, ".so") || e->d_name[0] == '.') continue;
        char **nn = realloc(names, (n + 1) * sizeof *nn);
        if (!nn) break;
        names = nn;
        if ((names[n] = strdup(e->d_name))) n++;
    }
    closedir(dh);
    qsort(names, n, sizeof *names, cmp_str);
    struct gp__candidate *c = realloc(r->cands, (r->n_cands + n + 1) * sizeof *c);
    for (size_t i = 0; i < n; i++) {
        size_t len = strlen(dir) + strlen(names[i]) + 2;
        char *path = c ? malloc(len) : NULL;
        if (path) {
            snprintf(path, len, "%s/%s", dir, names[i]);
            c[r->n_cands++] = (struct gp__candidate){path, path + strlen(dir) + 1, 0};
        }
        free(names[i]);
    }
    if (c) r->cands = c;
    free(names);
}

struct gp_plugins *gp_plugins_open(const struct gp_plugins_options *opt)
{
    struct gp_plugins *r = calloc(1, sizeof *r);
    if (!r) return NULL;
    pthread_mutex_init(&r->lock, NULL);
    for (const char *const *d = opt ? opt->dirs : NULL; d && *d; d++) add_dir(r, *d, 1);
    if (!opt || !opt->no_default_dirs) {
        const char *env = getenv("GRANPIPE_STAGE_PATH");
        if (env) {
            char *copy = strdup(env), *save = NULL;
            for (char *tok = copy ? strtok_r(copy, ":", &save) : NULL; tok;
                 tok = strtok_r(NULL, ":", &save)) {
                if (tok[0] == '/') {
                    add_dir(r, tok, 1);
                    continue;
                }
                /* relative to whatever the current directory is: never trusted */
                char why[PATH_MAX + 96];
                gp__fmt(why, sizeof why,
                        "GRANPIPE_STAGE_PATH entry '%s' is relative (use an absolute path)", tok);
                warn(r, "%s; skipped", why);
                refuse(r, tok, 1, why, 1);
            }
            free(copy);
        }
        add_dir(r, GP_STAGE_BUILD_DIR_STR, 0);
        add_dir(r, GP_STAGE_INSTALL_DIR_STR, 0);
    }
    for (size_t i = 0; i < r->n_dirs; i++) {
        struct stat st;
        char err[1200];
        if (stat(r->dirs[i], &st) == 0) {
            /* the directory rule of gp__library_open_fd, once per search directory */
            uid_t me = geteuid();
            if ((st.st_uid != me && st.st_uid != 0) || (st.st_mode & (S_IWGRP | S_IWOTH))) {
                gp__fmt(err, sizeof err, "stage directory %s is %s", r->dirs[i],
                        st.st_mode & S_IWOTH   ? "world-writable"
                        : st.st_mode & S_IWGRP ? "group-writable"
                                               : "owned by another user");
                warn(r, "refusing %s (chmod go-w, or own it); skipped", err);
                refuse(r, r->dirs[i], 1, err, 1);
                continue;
            }
        }
        scan_dir(r, r->dirs[i]);
    }
    if (!opt || !opt->lazy) load_all(r);
    return r;
}

void gp_plugins_close(struct gp_plugins *r)
{
    if (!r) return;
    for (size_t i = 0; i < r->n_libs; i++) gp__library_close(&r->libs[i]);
    for (size_t i = 0; i < r->n_dirs; i++) free(r->dirs[i]);
    for (size_t i = 0; i < r->n_cands; i++) free(r->cands[i].path);
    for (size_t i = 0; i < r->n_warnings; i++) free(r->warnings[i]);
    for (size_t i = 0; i < r->n_refused; i++) free(r->refused[i].path), free(r->refused[i].why);
    free(r->refused);
    free(r->cands);
    pthread_mutex_destroy(&r->lock);
    free(r->libs);
    free(r->dirs);
    free(r->warnings);
    free(r->stages);
    free(r);
}

size_t gp_plugins_warning_count(const struct gp_plugins *r)
{
    return complete(r)->n_warnings;
}

const char *gp_plugins_warning(const struct gp_plugins *r, size_t i)
{
    return i < complete(r)->n_warnings ? r->warnings[i] : NULL;
}

void gp_plugins_print_warnings(const struct gp_plugins *r, FILE *out)
{
    for (size_t i = 0; i < complete(r)->n_warnings; i++)
        fprintf(out, "granpipe: warning: %s\n", r->warnings[i]);
}

size_t gp_plugins_dir_count(const struct gp_plugins *r)
{
    return r->n_dirs;
}

const char *gp_plugins_dir(const struct gp_plugins *r, size_t i)
{
    return i < r->n_dirs ? r->dirs[i] : NULL;
}

size_t gp_plugins_count(const struct gp_plugins *r)
{
    return complete(r)->n_stages;
}

const struct gp_stage_desc *gp_plugins_stage(const struct gp_plugins *r, size_t i)
{
    return i < complete(r)->n_stages ? r->stages[i].desc : NULL;
}

static const struct gp_stage_desc *find_loaded(struct gp_plugins *r, const char *name)
{
    size_t lo = 0, hi = r->n_stages;
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        int c = strcmp(r->stages[mid].desc->name, name);
        if (!c) {
            r->stages[mid].pinned = 1;
            return r->stages[mid].desc;
        }
        if (c < 0)
            lo = mid + 1;
        else
            hi = mid;
    }
    return NULL;
}

const struct gp_stage_desc *gp_plugins_find(const struct gp_plugins *cr, const char *name)
{
    struct gp_plugins *r = (struct gp_plugins *)cr; /* loading is invisible to callers */
    pthread_mutex_lock(&r->lock);
    const struct gp_stage_desc *d = find_loaded(r, name);
    if (!d && !r->all_loaded) { /* lazy: first the libraries named after the stage */
        size_t n = strcspn(name, ".");
        for (size_t i = 0; i < r->n_cands && !d; i++) {
            const char *b = r->cands[i].base;
            if (!strncmp(b, name, n) && !strcmp(b + n, ".so")) {
                load_candidate(r, i);
                d = find_loaded(r, name);
            }
        }
        if (!d) {
            load_all(r);
            d = find_loaded(r, name);
        }
    }
    pthread_mutex_unlock(&r->lock);
    return d;
}

const char *gp_plugins_refusal(const struct gp_plugins *r, const char *name)
{
    complete(r);
    size_t n = strcspn(name, ".");
    for (size_t i = 0; i < r->n_refused; i++) { /* first the library named after the stage */
        const char *b = r->refused[i].base;
        if (!strncmp(b, name, n) && !strcmp(b + n, ".so")) return r->refused[i].why;
    }
    for (size_t i = 0; i < r->n_refused; i++) /* then any refused as untrusted */
        if (r->refused[i].trust) return r->refused[i].why;
    return NULL;
}

const char *gp_plugins_suggest(const struct gp_plugins *r, const char *name)
{
    complete(r);
    const char **names = calloc(r->n_stages + 1, sizeof *names);
    if (!names) return NULL;
    for (size_t i = 0; i < r->n_stages; i++) names[i] = r->stages[i].desc->name;
    const char *near = gp_plugins_nearest(name, names, r->n_stages);
    free(names);
    return near;
}

const char *gp_plugins_library(const struct gp_plugins *cr, const struct gp_stage_desc *desc)
{
    struct gp_plugins *r = (struct gp_plugins *)cr; /* a lazy lookup may be growing stages */
    const char *path = NULL;
    pthread_mutex_lock(&r->lock);
    for (size_t i = 0; i < r->n_stages && !path; i++)
        if (r->stages[i].desc == desc) path = r->libs[r->stages[i].lib].path;
    pthread_mutex_unlock(&r->lock);
    return path;
}

void gp_plugins_list(const struct gp_plugins *r, FILE *out)
{
    complete(r);
    size_t w = 4;
    for (size_t i = 0; i < r->n_stages; i++)
        if (strlen(r->stages[i].desc->name) > w) w = strlen(r->stages[i].desc->name);
    for (size_t i = 0; i < r->n_stages; i++) {
        const struct gp_stage_desc *d = r->stages[i].desc;
        fprintf(out, "%-*s  %-8s  %s  (%s)\n", (int)w, d->name, d->version,
                d->summary ? d->summary : "", r->libs[r->stages[i].lib].path);
    }
}
