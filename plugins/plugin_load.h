/*
 * plugin_load.h: one loaded stage library (internal to the plugin host).
 */
#ifndef GP_PLUGIN_LOAD_H
#define GP_PLUGIN_LOAD_H

#include "plugins_int.h"

struct gp__library {
    char *path;   /* the resolved path of the file loaded (links followed) */
    void *handle; /* dlopen("/proc/self/fd/<fd>"): the loader knows it by that name */
    int fd;       /* the checked file, open while loaded so no other library gets that name */
    const struct gp_stage_desc **descs;
    size_t n_descs;
    int refused; /* set on failure when the trust check refused the file (err says why) */
};

/* Open, check and list the stages of the library at path. GP_OK or a status with err; when the
 * trust check refused the file, lib->refused is set and err is the reason
 * ("/p/x.so is in a world-writable directory"). Not thread-safe (dlerror). */
enum gp_status gp__library_open(const char *path, struct gp__library *lib, char *err, size_t n);
void gp__library_close(struct gp__library *lib);

#endif
