/*
 * plugin_load.h: one loaded stage library (internal to the plugin host).
 */
#ifndef GP_PLUGIN_LOAD_H
#define GP_PLUGIN_LOAD_H

#include "plugins_int.h"

struct gp__library {
    char *path;
    void *handle;
    const struct gp_stage_desc **descs;
    size_t n_descs;
};

/* Open, check and list the stages of the library at path. GP_OK or a status with err. */
int gp__library_open(const char *path, struct gp__library *lib, char *err, size_t n);
void gp__library_close(struct gp__library *lib);

#endif
