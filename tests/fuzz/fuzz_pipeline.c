/*
 * fuzz_pipeline: pipeline YAML parsing, validation, sweep expansion, DAG building and keying
 * (gp_plan_load_text) against the test-only and built stages. An input is the pipeline text,
 * optionally followed by a line "#--set" and one --set override per line.
 * Checks beyond memory safety: a plan comes with no error diagnostic, a failure with at least one;
 * every task of a plan has a 64-hex-digit key that gp_plan_find_task finds again.
 */
#include "fuzz_common.h"
#include "fuzz_stages.h"
#include "gp_pipeline.h"

#include <string.h>

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fuzz_registry();
    fuzz_workspace();
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > 64 * 1024) return 0;
    struct gp_plugins *reg = fuzz_registry();
    char *text = malloc(size + 1);
    if (!text) return 0;
    memcpy(text, data, size);
    text[size] = '\0';
    size_t len = size;
    const char *sets[17] = {0};
    char *mark = strstr(text, "\n#--set\n");
    if (mark) {
        len = (size_t)(mark - text) + 1;
        size_t n = 0;
        char *p = mark + 8;
        while (*p && n < 16) {
            char *nl = strchr(p, '\n');
            if (nl) *nl = '\0';
            sets[n++] = p;
            if (!nl) break;
            p = nl + 1;
        }
        mark[1] = '\0';
    }
    char path[512];
    snprintf(path, sizeof path, "%s/fuzz.yaml", fuzz_workspace());
    struct gp_plan_options opt = {sets, 2000};
    struct gp_diags *d = gp_diags_create(0);
    struct gp_plan *p = gp_plan_load_text(path, text, len, reg, &opt, d);
    if (p) {
        FUZZ_CHECK(gp_diags_error_count(d) == 0, "a plan despite %zu errors",
                   gp_diags_error_count(d));
        size_t n = gp_plan_task_count(p);
        for (size_t i = 0; i < n; i++) {
            const struct gp_plan_task *t = gp_plan_task(p, i);
            FUZZ_CHECK(strlen(t->key) == 64, "task %zu has no key", i);
            FUZZ_CHECK(gp_plan_find_task(p, t->key) != NULL, "task %zu not found by key", i);
        }
        for (size_t i = 0; i < gp_plan_node_count(p); i++) (void)gp_plan_node(p, i)->name;
    } else {
        FUZZ_CHECK(gp_diags_error_count(d) > 0, "no plan and no error");
    }
    FILE *null = fopen("/dev/null", "w");
    if (null) {
        gp_diags_print(d, null, 0);
        fclose(null);
    }
    gp_plan_destroy(p);
    gp_diags_destroy(d);
    free(text);
    return 0;
}
