/*
 * test_stage_util.h: helpers shared by the test-only stages (state with the host API table).
 */
#ifndef GP_TEST_STAGE_UTIL_H
#define GP_TEST_STAGE_UTIL_H

#include <granpipe/stage.h>

#include <stdio.h>

struct ts_state {
    const struct gp_host_api *api;
    struct gp_task *task;
    const void *cfg;
};

static inline int ts_create(const struct gp_host_api *api, struct gp_task *task, const void *cfg,
                            void **state)
{
    struct ts_state *s = api->calloc(task, 1, sizeof *s);
    if (!s) return GP_ENOMEM;
    s->api = api;
    s->task = task;
    s->cfg = cfg;
    *state = s;
    return GP_OK;
}

static inline void ts_destroy(void *state)
{
    struct ts_state *s = state;
    if (s) s->api->free(s->task, s);
}

/* Open output port `port` for writing, or record an error. */
static inline FILE *ts_open_out(struct ts_state *s, const char *port)
{
    const char *path = s->api->output_path(s->task, port);
    if (!path) {
        s->api->error(s->task, GP_EINTERNAL, "no output path for port '%s'", port);
        return NULL;
    }
    FILE *f = fopen(path, "w");
    if (!f) s->api->error(s->task, GP_EIO, "cannot write '%s'", path);
    return f;
}

/* Print a JSON string literal. */
static inline void ts_json_str(FILE *f, const char *s)
{
    fputc('"', f);
    for (; s && *s; s++) {
        if (*s == '"' || *s == '\\')
            fprintf(f, "\\%c", *s);
        else if ((unsigned char)*s < 0x20)
            fprintf(f, "\\u%04x", (unsigned)(unsigned char)*s);
        else
            fputc(*s, f);
    }
    fputc('"', f);
}

#endif
