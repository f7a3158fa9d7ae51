/*
 * test_corpus.c: every tests/pipelines/bad/NNN-name.yaml must fail to plan with the diagnostic
 * its first line announces (`# expect: LINE:COL substring`), and every
 * tests/pipelines/good/NNN.yaml must plan.
 */
#include "gp_pipeline.h"
#include "gp_test.h"

#include <dirent.h>

#ifndef GP_CORPUS_DIR
#error GP_CORPUS_DIR must be defined
#endif

static struct gp_plugins *reg;

static int cmp(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static size_t list(const char *dir, char names[][256], size_t max)
{
    DIR *d = opendir(dir);
    size_t n = 0;
    struct dirent *e;
    while (d && (e = readdir(d)) && n < max)
        if (strstr(e->d_name, ".yaml")) snprintf(names[n++], 256, "%s", e->d_name);
    if (d) closedir(d);
    char *ptrs[256];
    for (size_t i = 0; i < n; i++) ptrs[i] = names[i];
    qsort(ptrs, n, sizeof *ptrs, cmp);
    static char sorted[256][256];
    for (size_t i = 0; i < n; i++) snprintf(sorted[i], 256, "%s", ptrs[i]);
    for (size_t i = 0; i < n; i++) memcpy(names[i], sorted[i], 256);
    return n;
}

GP_TEST(bad_corpus)
{
    static char names[256][256];
    size_t n = list(GP_CORPUS_DIR "/bad", names, 256);
    GP_ASSERT_MSG(n >= 30, "only %zu bad pipelines", n);
    int failures = 0;
    for (size_t i = 0; i < n; i++) {
        char path[1024];
        snprintf(path, sizeof path, "%s/bad/%.255s", GP_CORPUS_DIR, names[i]);
        FILE *f = fopen(path, "r");
        char first[512] = "";
        if (f) {
            if (!fgets(first, sizeof first, f)) first[0] = 0;
            fclose(f);
        }
        int line = 0, col = 0, off = 0;
        if (sscanf(first, "# expect: %d:%d %n", &line, &col, &off) < 2) {
            fprintf(stderr, "%s: no '# expect: LINE:COL text' first line\n", names[i]);
            failures++;
            continue;
        }
        char want[512];
        snprintf(want, sizeof want, "%s", first + off);
        want[strcspn(want, "\n")] = 0;
        struct gp_diags *d = gp_diags_create(0);
        struct gp_plan *p = gp_plan_load(path, reg, NULL, d);
        int found = 0;
        for (size_t k = 0; k < gp_diags_count(d); k++) {
            const struct gp_diag *x = gp_diags_get(d, k);
            if (x->severity == GP_DIAG_ERROR && x->line == line && x->col == col &&
                strstr(x->msg, want))
                found = 1;
        }
        if (p || !found) {
            fprintf(stderr, "%s: expected error at %d:%d containing '%s'%s; got:\n", names[i], line,
                    col, want, p ? " and no plan" : "");
            gp_diags_print(d, stderr, 0);
            failures++;
        }
        gp_plan_destroy(p);
        gp_diags_destroy(d);
    }
    GP_ASSERT_EQ_INT(failures, 0);
}

GP_TEST(good_corpus)
{
    static char names[256][256];
    size_t n = list(GP_CORPUS_DIR "/good", names, 256);
    GP_ASSERT(n >= 3);
    int failures = 0;
    for (size_t i = 0; i < n; i++) {
        char path[1024];
        snprintf(path, sizeof path, "%s/good/%.255s", GP_CORPUS_DIR, names[i]);
        struct gp_diags *d = gp_diags_create(0);
        struct gp_plan *p = gp_plan_load(path, reg, NULL, d);
        if (!p || gp_plan_task_count(p) == 0) {
            fprintf(stderr, "%s: did not plan:\n", names[i]);
            gp_diags_print(d, stderr, 0);
            failures++;
        }
        gp_plan_destroy(p);
        gp_diags_destroy(d);
    }
    GP_ASSERT_EQ_INT(failures, 0);
}

GP_TEST(open_registry)
{
    reg = gp_plugins_open(NULL);
    GP_ASSERT(reg);
    GP_ASSERT(gp_plugins_find(reg, "test.toy"));
}

GP_TEST(close_registry)
{
    gp_plugins_close(reg);
}

GP_TEST_MAIN(open_registry, bad_corpus, good_corpus, close_registry)
