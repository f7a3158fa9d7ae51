/*
 * plugin_load.c: opening one stage library: safety check, dlopen(RTLD_NOW | RTLD_LOCAL), the
 * descriptor symbol, and the check of every descriptor it returns before any of them is used.
 */
#include "plugin_load.h"

#include <dlfcn.h>
#include <stdlib.h>
#include <string.h>

#define GP__MAX_STAGES_PER_LIB 1024

int gp__library_open(const char *path, struct gp__library *lib, char *err, size_t n)
{
    memset(lib, 0, sizeof *lib);
    if (gp__check_file_safety(path, err, n)) return GP_EIO;
    dlerror();
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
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
        dlclose(h);
        return GP_ENOTFOUND;
    }
    memcpy(&fn, &sym, sizeof fn); /* POSIX: object pointer to function pointer */
    size_t count = 0;
    const struct gp_stage_desc **descs = NULL;
    for (uint32_t i = 0; i < GP__MAX_STAGES_PER_LIB; i++) {
        const struct gp_stage_desc *d = fn(i);
        if (!d) break;
        int st = gp_plugins_check_desc(d, path, err, n);
        if (st != GP_OK) {
            free(descs);
            dlclose(h);
            return st;
        }
        const struct gp_stage_desc **nd = realloc(descs, (count + 1) * sizeof *nd);
        if (!nd) {
            free(descs);
            dlclose(h);
            gp__fmt(err, n, "out of memory");
            return GP_ENOMEM;
        }
        descs = nd;
        descs[count++] = d;
    }
    if (!count) {
        gp__fmt(err, n, "stage library '%s' declares no stages (gp_stage_descriptor(0) is NULL)",
                path);
        dlclose(h);
        return GP_EINVAL;
    }
    lib->path = strdup(path);
    if (!lib->path) {
        free(descs);
        dlclose(h);
        return GP_ENOMEM;
    }
    lib->handle = h;
    lib->descs = descs;
    lib->n_descs = count;
    return GP_OK;
}

void gp__library_close(struct gp__library *lib)
{
    if (lib->handle) dlclose(lib->handle);
    free(lib->path);
    free(lib->descs);
    memset(lib, 0, sizeof *lib);
}

int gp_plugins_check_library(const char *path, char *err, size_t n)
{
    struct gp__library lib;
    int st = gp__library_open(path, &lib, err, n);
    if (st == GP_OK) gp__library_close(&lib);
    return st;
}
