/*
 * fuzz_outcome: outcome files, the JSON a task process leaves for the coordinator
 * (src/exec/exec_task.h), and the events the coordinator makes of them. An input is read the
 * way the coordinator's ingest() reads outcome.json (status, error, metrics), turned into the
 * task_succeeded or task_failed payload it would append, and appended to a real store after a
 * task_planned and a task_started, so the projections (store/store_project.c) see whatever a
 * worker may write. The raw input is also appended verbatim as the payload of every event kind
 * (gp_store_append must refuse what is not a JSON object, and project the rest). Each input runs
 * in a transaction that is rolled back, so the store stays small.
 */
#include "fuzz_common.h"
#include "gp_store.h"

#include <jansson.h>
#include <string.h>
#include <unistd.h>

static struct gp_store *store;
static const char *KEY = "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    static char dir[256];
    const char *tmp = getenv("TMPDIR");
    snprintf(dir, sizeof dir, "%s/gp-fuzz-store.XXXXXX", tmp && *tmp ? tmp : "/tmp");
    if (!mkdtemp(dir)) abort();
    struct gp_store_err err = {{0}};
    if (gp_store_open(dir, GP_STORE_WRITE, &store, &err) != GP_OK) {
        fprintf(stderr, "fuzz_outcome: cannot open a store in %s: %s\n", dir, err.msg);
        abort();
    }
    return 0;
}

static void append(const char *kind, json_t *payload)
{
    struct gp_store_err err = {{0}};
    gp_store_append_json(store, "fuzz-run", kind, KEY, payload, NULL, &err);
    json_decref(payload);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > 64 * 1024) return 0;
    struct gp_store_err err = {{0}};
    FUZZ_CHECK(gp_store_begin(store, &err) == GP_OK, "begin: %s", err.msg);
    append("task_planned",
           json_pack("{s:s,s:s,s:s,s:s,s:{},s:{},s:{},s:{}}", "stage", "test.toy", "stage_version",
                     "1.0.0", "node", "a", "label", "a", "preimage", "params", "sweep", "inputs"));
    append("task_started", json_pack("{s:i,s:i,s:s}", "attempt", 1, "pid", 1, "host", "fuzz"));

    /* as ingest() reads it */
    json_t *outcome = json_loadb((const char *)data, size, 0, NULL);
    const char *status = outcome ? json_string_value(json_object_get(outcome, "status")) : NULL;
    if (status && strcmp(status, "OK") == 0) {
        json_t *metrics = json_object_get(outcome, "metrics");
        json_t *m = metrics ? json_incref(metrics) : json_array();
        append("task_succeeded", json_pack("{s:[],s:o,s:f,s:s}", "artifacts", "metrics", m,
                                           "wall_s", 0.5, "host", "fuzz"));
    } else {
        const char *e = outcome ? json_string_value(json_object_get(outcome, "error")) : NULL;
        json_t *p = json_object();
        json_object_set_new(p, "error", json_string(e ? e : "the task exited without an outcome"));
        json_object_set_new(p, "status", json_string(status ? status : "EINTERNAL"));
        json_object_set_new(p, "exit_code", json_integer(1));
        append("task_failed", p);
    }
    /* the raw text as the payload of every kind */
    static const char *kinds[] = {"run_started",        "task_planned", "task_started",
                                  "task_succeeded",     "task_failed",  "task_skipped",
                                  "task_interrupted",   "task_cached",  "run_finished",
                                  "artifact_collected", "future_kind"};
    char *text = fuzz_strndup((const char *)data, size);
    for (size_t i = 0; text && i < sizeof kinds / sizeof *kinds; i++) {
        int rc = gp_store_append(store, "fuzz-run", kinds[i], KEY, text, NULL, &err);
        FUZZ_CHECK(rc == GP_OK || rc == GP_EINVAL || rc == GP_ESTORE, "append %s: status %d",
                   kinds[i], rc);
        if (rc == GP_ESTORE) break; /* the transaction is gone */
    }
    free(text);
    json_decref(outcome);
    gp_store_rollback(store, &err);
    return 0;
}
