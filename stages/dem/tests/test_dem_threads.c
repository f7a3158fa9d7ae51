/*
 * test_dem_threads.c: the thread count changes no bit of a DEM stage's artifacts. The stages
 * leave the thread count out of the cache key and claim GP_STAGE_DETERMINISTIC, so a run on one
 * thread must write the files a run on two writes. Each stage runs twice from the same species
 * table, on 1 and on 2 threads (the mock host's api->threads(); the engine's log line names the
 * count it stepped with), and every output is compared byte for byte: a tiny tumbler (settling,
 * then rotation: no feeds, no freezing) and a tiny heap (feeds, freezing, and the archive that
 * removes deep frozen particles from the engine).
 */
#include "dem_test_util.h"
#include "gp_mock_host.h"
#include "gp_test.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const tumbler_ov[] = {
    "r0=0.02", "L_y=0.012", "rpm=19.4", "rotations=0.25", "settle=0.2", "frame_dt=0.05", NULL};
static const char *const heap_ov[] = {"W=0.05",
                                      "W_f=0.01",
                                      "T=0.0075",
                                      "q=2e-4",
                                      "duration=3.2",
                                      "freeze_depth=0.006",
                                      "freeze_t=0.05",
                                      "archive_depth=0.009",
                                      NULL};

/* Run `stage` on 1 and on 2 threads; 1 if both ran on the count asked for, did some work
 * (`work` metric above `least`) and wrote identical files on every port of `ports`. */
static int same_on_1_and_2(const char *stage, const char *const *ov, const char *const ports[2],
                           double R_d, const char *work, double least)
{
    struct gp_mock *m[2] = {gp_mock_new("thr-1"), gp_mock_new("thr-2")};
    int ok = 1;
    for (int k = 0; k < 2; k++) {
        const char *sp = gp_mock_path(m[k], "species.json", 0);
        dem_test_species(sp, 3e-3, R_d, 4, 0.4);
        gp_mock_input(m[k], "species", sp, NULL, 0);
        setenv("GP_MOCK_THREADS", k ? "2" : "1", 1);
        const int rc = gp_mock_run(m[k], stage, ov);
        if (rc != GP_OK)
            printf("%s on %d thread(s) failed: %s\n", stage, k + 1, gp_mock_error(m[k]));
        ok &= rc == GP_OK;
        const char *want = k ? " 2 threads" : " 1 thread\n";
        const int counted = strstr(gp_mock_log(m[k]), want) != NULL;
        printf("%s: %s %g, engine log names '%s': %s\n", stage, work, gp_mock_metric(m[k], work),
               k ? "2 threads" : "1 thread", counted ? "yes" : "NO");
        ok &= counted && gp_mock_metric(m[k], work) > least;
    }
    for (int p = 0; p < 2 && ports[p] && ok; p++) {
        const int same =
            dem_test_same_file(gp_mock_output(m[0], ports[p]), gp_mock_output(m[1], ports[p]));
        printf("%s: %s on 1 and 2 threads identical: %s\n", stage, ports[p], same ? "yes" : "NO");
        ok &= same;
    }
    gp_mock_free(m[0]);
    gp_mock_free(m[1]);
    return ok;
}

GP_TEST(tumbler_1_and_2_threads_bitwise)
{
    const char *const ports[2] = {"trajectory", "final"};
    GP_ASSERT(same_on_1_and_2("dem:dem.tumbler", tumbler_ov, ports, 1.5, "particles", 500));
}

GP_TEST(heap_1_and_2_threads_bitwise)
{
    const char *const ports[2] = {"trajectory", "deposit"};
    /* the archive must have removed particles from the engine, or removal went untested */
    GP_ASSERT(same_on_1_and_2("dem:dem.heap", heap_ov, ports, 2, "archived", 0));
}

GP_TEST_MAIN(tumbler_1_and_2_threads_bitwise, heap_1_and_2_threads_bitwise)
