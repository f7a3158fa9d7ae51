/*
 * plugin_load.c: opening one stage library: the trust check of the opened file, dlopen(RTLD_NOW |
 * RTLD_LOCAL) of that same file (/proc/self/fd/N), the descriptor symbol, and the check of every
 * descriptor it returns before any of them is used.
 */
#define _GNU_SOURCE /* dlinfo() */
#include "plugin_load.h"

#include <dlfcn.h>
#include <errno.h>
#include <limits.h>
#include <link.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define GP__MAX_STAGES_PER_LIB 1024

/* Unload h, loaded as /proc/self/fd/<fd>, and close fd unless an object known by that name is
 * still mapped (a library the loader does not unload): the loader finds loaded objects by name
 * first, so that descriptor number must then never be reused for another library. */
static void unload(void *h, int fd)
{
    if (h) dlclose(h);
    if (fd < 0) return;
    char fd_path[64];
    snprintf(fd_path, sizeof fd_path, "/proc/self/fd/%d", fd);
    void *still = dlopen(fd_path, RTLD_LAZY | RTLD_NOLOAD);
    struct link_map *map = NULL;
    int named = still && dlinfo(still, RTLD_DI_LINKMAP, &map) == 0 && map && map->l_name &&
                !strcmp(map->l_name, fd_path);
    if (still) dlclose(still);
    if (!named) close(fd); /* else kept open on purpose */
}

enum gp_status gp__library_open(const char *path, struct gp__library *lib, char *err, size_t n)
{
    memset(lib, 0, sizeof *lib);
    lib->fd = -1;
    char real[PATH_MAX];
    int fd = gp__library_open_fd(path, real, sizeof real, err, n);
    if (fd < 0) {
        lib->refused = 1;
        return GP_EIO;
    }
    path = real; /* messages and provenance name the file loaded, not a link to it */
    char fd_path[64];
    snprintf(fd_path, sizeof fd_path, "/proc/self/fd/%d", fd);
    if (access(fd_path, F_OK) != 0) {
        int e = errno;
        close(fd);
        gp__fmt(err, n, "cannot load stage library '%s': %s: %s (is /proc mounted?)", path, fd_path,
                strerror(e));
        return GP_EIO;
    }
    dlerror();
    void *h = dlopen(fd_path, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        close(fd);
        const char *why = dlerror();
        gp__fmt(err, n, "cannot load stage library '%s': %s", path, why ? why : "dlopen failed");
        return GP_EIO;
    }
    gp_stage_descriptor_fn fn;
    void *sym = dlsym(h, GP_STAGE_DESCRIPTOR_SYMBOL);
    if (!sym) {
        gp__fmt(err, n,
                "'%s' is not a granpipe stage: no " GP_STAGE_DESCRIPTOR_SYMBOL
                " symbol (define it with GP_EXPORT)",
                path);
        unload(h, fd);
        return GP_ENOTFOUND;
    }
    memcpy(&fn, &sym, sizeof fn); /* POSIX: object pointer to function pointer */
    size_t count = 0;
    const struct gp_stage_desc **descs = NULL;
    for (uint32_t i = 0; i < GP__MAX_STAGES_PER_LIB; i++) {
        const struct gp_stage_desc *d = fn(i);
        if (!d) break;
        enum gp_status st = gp_plugins_check_desc(d, path, err, n);
        if (st != GP_OK) {
            free(descs);
            unload(h, fd);
            return st;
        }
        const struct gp_stage_desc **nd = realloc(descs, (count + 1) * sizeof *nd);
        if (!nd) {
            free(descs);
            unload(h, fd);
            gp__fmt(err, n, "out of memory");
            return GP_ENOMEM;
        }
        descs = nd;
        descs[count++] = d;
    }
    if (!count) {
        gp__fmt(err, n, "stage library '%s' declares no stages (gp_stage_descriptor(0) is NULL)",
                path);
        unload(h, fd);
        return GP_EINVAL;
    }
    lib->path = strdup(path);
    if (!lib->path) {
        free(descs);
        unload(h, fd);
        return GP_ENOMEM;
    }
    lib->handle = h;
    lib->fd = fd;
    lib->descs = descs;
    lib->n_descs = count;
    return GP_OK;
}

void gp__library_close(struct gp__library *lib)
{
    unload(lib->handle, lib->fd);
    free(lib->path);
    free(lib->descs);
    memset(lib, 0, sizeof *lib);
}

enum gp_status gp_plugins_check_library(const char *path, char *err, size_t n)
{
    struct gp__library lib;
    enum gp_status st = gp__library_open(path, &lib, err, n);
    if (st == GP_OK) gp__library_close(&lib);
    return st;
}
