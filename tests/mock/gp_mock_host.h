/*
 * gp_mock_host.h: a mock gp_host_api for stage tests (like collectd's plugin_mock.c). It loads a
 * stage module from GRANPIPE_STAGE_PATH with dlopen, fills its config struct from the declared
 * defaults plus "name=value" overrides (a small subset of the host's YAML value syntax), serves
 * inputs from arrays, hands out output paths in a temporary directory, and keeps metrics, logs
 * and the last error in memory. api->threads() is $GP_MOCK_THREADS (default 1). Test-only; not
 * thread-safe.
 */
#ifndef GP_MOCK_HOST_H
#define GP_MOCK_HOST_H

#include <granpipe/stage.h>

#include <stddef.h>

struct gp_mock;

/* A mock task with its own temporary directory (/tmp/gpmock-<tag>-XXXXXX). */
struct gp_mock *gp_mock_new(const char *tag);
void gp_mock_free(struct gp_mock *m);
const char *gp_mock_dir(const struct gp_mock *m);

/* Connect one more artifact to input `port` (call repeatedly for fan-in); the sweep value
 * `var` = value is reported by input_sweep_value (var may be NULL). */
void gp_mock_input(struct gp_mock *m, const char *port, const char *path, const char *var,
                   double value);

/* Load `<GRANPIPE_STAGE_PATH>/<lib>.so` (lib "dem:dem.heap" picks the stage dem.heap of dem.so;
 * "bin" the library's first stage), fill the config (defaults + overrides, NULL-terminated
 * "name=value" strings), run check/create/run/destroy. Returns the status of the first failing
 * step, or GP_OK; GP_EINTERNAL with a message for a load or config failure. */
int gp_mock_run(struct gp_mock *m, const char *lib, const char *const *overrides);

/* After a run: the output path of a port (NULL if never asked), a metric (NaN if absent), the
 * last error message ("" if none), the number of metrics. */
const char *gp_mock_output(const struct gp_mock *m, const char *port);
double gp_mock_metric(const struct gp_mock *m, const char *name);
const char *gp_mock_error(const struct gp_mock *m);
/* Every line the stage logged in this mock's runs, newline-separated (the first 16 kB). */
const char *gp_mock_log(const struct gp_mock *m);

/* What the last run reported through api->progress: reports, how many went backwards or left
 * [0, 1], the last fraction, and the first and last notes starting "writing" (with the fraction
 * of the first). Borrowed from m. */
struct gp_mock_progress {
    size_t reports, backwards, out_of_range;
    double last, at_first_writing;
    char first_writing_note[128], last_writing_note[128];
};
const struct gp_mock_progress *gp_mock_progress(const struct gp_mock *m);

/* A file path inside the mock's directory (static buffer per call slot 0..3). */
const char *gp_mock_path(const struct gp_mock *m, const char *name, int slot);

#endif /* GP_MOCK_HOST_H */
