/* fuzz_stages.h: the stage registry the front-end fuzz targets plan against (the test-only
 * stages and the built stages; directories from GP_FUZZ_STAGE_DIR_1/2), opened once. */
#ifndef GP_FUZZ_STAGES_H
#define GP_FUZZ_STAGES_H

#include "gp_plugins.h"

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static struct gp_plugins *fuzz_registry(void)
{
    static struct gp_plugins *reg;
    if (!reg) {
        const char *env = getenv("GP_FUZZ_STAGE_DIRS"); /* override: "dir1:dir2" */
        static char buf[8192];
        static const char *dirs[8];
        size_t n = 0;
        if (env && *env) {
            snprintf(buf, sizeof buf, "%s", env);
            for (char *tok = strtok(buf, ":"); tok && n < 7; tok = strtok(NULL, ":"))
                dirs[n++] = tok;
        } else {
            dirs[n++] = GP_FUZZ_STAGE_DIR_1;
            dirs[n++] = GP_FUZZ_STAGE_DIR_2;
        }
        dirs[n] = NULL;
        struct gp_plugins_options opt = {.dirs = dirs, .no_default_dirs = 1};
        reg = gp_plugins_open(&opt);
        if (!reg || gp_plugins_count(reg) == 0) {
            fprintf(stderr, "fuzz: no stages found in %s:%s\n", dirs[0], n > 1 ? dirs[1] : "");
            abort();
        }
    }
    return reg;
}

/* A private workspace directory for path parameters (created once). */
static const char *fuzz_workspace(void)
{
    static char ws[256];
    if (!ws[0]) {
        const char *tmp = getenv("TMPDIR");
        snprintf(ws, sizeof ws, "%s/gp-fuzz-ws.XXXXXX", tmp && *tmp ? tmp : "/tmp");
        if (!mkdtemp(ws)) abort();
        char f[300];
        snprintf(f, sizeof f, "%s/input.txt", ws);
        FILE *fp = fopen(f, "w");
        if (fp) {
            fputs("some input\n", fp);
            fclose(fp);
        }
    }
    return ws;
}

#endif
