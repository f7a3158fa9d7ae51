/* exec_classify.c: which tasks of a plan are cache hits, and why the others must run. */
#include "gp_exec.h"

const char *gp_exec_reason_text(enum gp_exec_reason r)
{
    switch (r) {
    case GP_EXEC_CACHED:
        return "cached";
    case GP_EXEC_NEW:
        return "new: no stored task has this key";
    case GP_EXEC_FAILED_BEFORE:
        return "failed before: runs again";
    case GP_EXEC_INTERRUPTED:
        return "interrupted before: runs again";
    case GP_EXEC_PLANNED_BEFORE:
        return "planned before, never ran";
    case GP_EXEC_OBJECT_MISSING:
        return "an artifact is missing or damaged: runs again";
    }
    return "?";
}

static int artifacts_usable(struct gp_store_cache *cache, struct gp_store *store,
                            const struct gp_store_cache_entry *e, int deep)
{
    for (size_t i = 0; i < e->n_artifacts; i++)
        if (gp_store_cache_artifact_check(cache, store, &e->artifacts[i], deep, NULL) != GP_OK)
            return 0;
    return 1;
}

static enum gp_exec_reason reason_of_record(const struct gp_store_task_rec *rec)
{
    switch (rec->status) {
    case GP_STORE_TASK_UNKNOWN:
        return GP_EXEC_NEW;
    case GP_STORE_TASK_FAILED:
        return GP_EXEC_FAILED_BEFORE;
    case GP_STORE_TASK_RUNNING:
    case GP_STORE_TASK_INTERRUPTED:
        return GP_EXEC_INTERRUPTED;
    case GP_STORE_TASK_SUCCEEDED:
        return GP_EXEC_OBJECT_MISSING;
    case GP_STORE_TASK_PLANNED:
    case GP_STORE_TASK_SKIPPED:
        return GP_EXEC_PLANNED_BEFORE;
    }
    return GP_EXEC_NEW;
}

int gp_exec_classify(const struct gp_plan *plan, struct gp_store *store, int deep,
                     enum gp_exec_reason *reasons, struct gp_store_err *err)
{
    struct gp_store_cache *cache = NULL;
    int rc = gp_store_cache_load(store, &cache, err);
    if (rc != GP_OK) return rc;
    size_t n = gp_plan_task_count(plan);
    for (size_t i = 0; i < n && rc == GP_OK; i++) {
        const struct gp_plan_task *t = gp_plan_task(plan, i);
        const struct gp_store_cache_entry *e = gp_store_cache_find(cache, t->key);
        if (e && artifacts_usable(cache, store, e, deep)) {
            reasons[i] = GP_EXEC_CACHED;
            continue;
        }
        struct gp_store_task_rec rec = {0};
        rc = gp_store_task_lookup(store, t->key, &rec, err);
        reasons[i] = e ? GP_EXEC_OBJECT_MISSING : reason_of_record(&rec);
        gp_store_task_rec_free(&rec);
    }
    gp_store_cache_free(cache);
    return rc;
}
