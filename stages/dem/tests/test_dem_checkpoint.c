/*
 * test_dem_checkpoint.c: kill -9 and resume, and the thread count. A tiny tumbler (r0 = 2 cm,
 * 0.35 revolutions) runs once without interruption on 2 threads; a second copy, on 1 thread,
 * checkpoints every 1.2 s of wall time into its scratch directory, is killed with SIGKILL once a
 * checkpoint exists, and is run again on 2 threads: it must resume from the checkpoint (metric
 * resumed_step > 0) and write a trajectory identical byte for byte to the uninterrupted one (the
 * engine's results do not depend on the thread count, which is not in the key, so the stages
 * claim GP_STAGE_DETERMINISTIC). Then the same for a tiny heap (frozen particles, feeds,
 * free-surface history and the archive of the deep deposit in the checkpoint). Both species
 * have a size spread (DEM_TEST_SPREAD): the trajectory's diameter rows lie within it.
 */
#include "dem_test_util.h"
#include "gp_mock_host.h"
#include "gp_test.h"

#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static const char *const tumbler_ov[] = {
    "r0=0.02",       "L_y=0.012",           "rpm=19.4", "rotations=0.35", "settle=0.2",
    "frame_dt=0.05", "checkpoint_min=0.02", NULL};
static const char *const heap_ov[] = {"W=0.05",
                                      "W_f=0.01",
                                      "T=0.0075",
                                      "q=2e-4",
                                      "duration=3.2",
                                      "freeze_depth=0.006",
                                      "freeze_t=0.05",
                                      "archive_depth=0.009",
                                      "checkpoint_min=0.02",
                                      NULL};

static int killed_then_resumed(const char *stage, const char *const *ov, const char *ports[2],
                               double R_d)
{
    struct gp_mock *a = gp_mock_new("ckpt-a"), *b = gp_mock_new("ckpt-b");
    const char *spa = gp_mock_path(a, "species.json", 0), *spb = gp_mock_path(b, "species.json", 1);
    dem_test_species(spa, 3e-3, R_d, 4, 0.4);
    dem_test_species(spb, 3e-3, R_d, 4, 0.4);
    gp_mock_input(a, "species", spa, NULL, 0);
    gp_mock_input(b, "species", spb, NULL, 0);
    int ok = 1;
    setenv("GP_MOCK_THREADS", "2", 1); /* api->threads() of the mock host */
    if (gp_mock_run(a, stage, ov) != GP_OK) {
        printf("uninterrupted run failed: %s\n", gp_mock_error(a));
        return 0;
    }
    char state[800];
    snprintf(state, sizeof state, "%s/scratch/state", gp_mock_dir(b));
    fflush(stdout);
    setenv("GP_MOCK_THREADS", "1", 1); /* the run to kill: as slow as the kill's timing expects */
    pid_t pid = fork();
    if (pid == 0) {
        gp_mock_run(b, stage, ov);
        _exit(0);
    }
    struct stat stt;
    int waited = 0;
    while (stat(state, &stt) != 0 && waited < 600) usleep(100000), waited++;
    /* soon after the first checkpoint: the run must still be going (a faster engine once made
     * the heap finish within the 0.7 s waited here before) */
    usleep(200000);
    kill(pid, SIGKILL);
    int ws = 0;
    waitpid(pid, &ws, 0);
    ok &= WIFSIGNALED(ws);
    printf("%s: child %s after %.1f s\n", stage, WIFSIGNALED(ws) ? "killed" : "finished first",
           waited * 0.1 + 0.2);
    setenv("GP_MOCK_THREADS", "2", 1); /* resumed on another thread count */
    int rc = gp_mock_run(b, stage, ov);
    if (rc != GP_OK) printf("resumed run failed: %s\n", gp_mock_error(b));
    ok &= rc == GP_OK;
    double step = gp_mock_metric(b, "resumed_step");
    printf("%s: resumed from step %g (archived %g of %g particles)\n", stage, step,
           gp_mock_metric(b, "archived"), gp_mock_metric(b, "particles"));
    ok &= step > 0;
    /* each row's diameter is its particle's own, within d (1 +- f) of its species */
    size_t nd = 0, ns = 0, dd[3];
    double *dia =
        dem_test_read(gp_mock_output(a, "trajectory"), "/particles/all/diameter", &nd, dd);
    double *sp = dem_test_read(gp_mock_output(a, "trajectory"), "/particles/all/species", &ns, dd);
    double lo = 1e9, hi = 0;
    const double f = DEM_TEST_SPREAD, dn[2] = {3e-3, 3e-3 / R_d};
    for (size_t i = 0; dia && sp && i < nd && i < ns; i++) {
        const double d = dn[sp[i] != 0], r = dia[i] / d;
        ok &= r >= (1 - f) * (1 - 1e-6) && r <= (1 + f) * (1 + 1e-6);
        lo = r < lo ? r : lo, hi = r > hi ? r : hi;
    }
    printf("%s: %zu rows, diameter / nominal %.4f .. %.4f (f = %g)\n", stage, nd, lo, hi, f);
    ok &= dia && sp && nd == ns && nd > 100 && hi - lo > f;
    free(dia), free(sp);
    for (int p = 0; p < 2 && ports[p]; p++) {
        int same = dem_test_same_file(gp_mock_output(a, ports[p]), gp_mock_output(b, ports[p]));
        printf("%s: %s identical: %s\n", stage, ports[p], same ? "yes" : "NO");
        ok &= same;
    }
    gp_mock_free(a);
    gp_mock_free(b);
    return ok;
}

GP_TEST(tumbler_kill9_resume_bitwise)
{
    const char *ports[2] = {"trajectory", NULL};
    GP_ASSERT(killed_then_resumed("dem:dem.tumbler", tumbler_ov, ports, 1.5));
}

GP_TEST(heap_kill9_resume_bitwise)
{
    const char *ports[2] = {"trajectory", "deposit"};
    GP_ASSERT(killed_then_resumed("dem:dem.heap", heap_ov, ports, 2));
}

GP_TEST_MAIN(tumbler_kill9_resume_bitwise, heap_kill9_resume_bitwise)
