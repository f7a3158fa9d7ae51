/*
 * test_threads.c: the thread split changes no bit. A settled bidisperse bed (periodic x, y, a
 * floor, a frozen particle among the mobile ones) is tilted by 20 degrees so that it creeps
 * (contacts open and close, the list is rebuilt) and run from one checkpoint with 1, 2, 3 and 4
 * threads, and with 2 threads switched to 3 halfway, with both integrators: the positions must
 * be bitwise those of one thread. Each thread sums its rows' pair forces into its own buffer in
 * fixed point, partners beyond its rows included, and the integration sums the buffers that hold
 * a particle (exact, in any order) and clears what it read (cells.c, gp__buffers_map;
 * integrate.c). The splits follow the threads' measured speed, so they differ from run to run;
 * only exact summation makes the bits independent of them. A partner left out of a buffer map, a
 * buffer entry not cleared or a particle integrated by two threads or none moves it by far more
 * (measured when broken on purpose, with the earlier floating-point buffers: foreign buffer
 * entries not zeroed between steps, 0.09 m (Verlet) to 2e4 m (Euler); the buffers of threads 1-3
 * not cleared by the integration, 100 m; every second foreign partner left out of the buffer
 * map, 3e-2 m), and summing in floating point differed by round-off (1e-14 m). Two one-thread runs
 * at once inside the caller's own parallel region must give the serial run's bits (handles are
 * independent; a one-thread run there must not take the caller's team for its own). The
 * per-thread timers are checked on a small bed. The cell order (which axis the particles are
 * sorted along first, chosen at every rebuild, cells.c) changes no bit either, on 1 and 2
 * threads: forces are summed exactly and a pair's force is the same computed from either of its
 * particles. The team barrier must hold when its waiters fall asleep, and then cost no CPU.
 */
#include "engine_int.h" /* gp__order_set, gp__team_run, gp__team_barrier */
#include "gp_test.h"
#include "tilted_bed.h"

#include <omp.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define D 0.002
#define L (16 * D)

/* Positions by particle ID after `steps` steps from checkpoint ck with `threads` threads (from
 * the middle on with `then` threads), the cell order's outer axis pinned to `outer` (-1: chosen
 * by the rebuilds) and reported in *outer_end at the end (NULL: not). */
static double *run_ordered(const char *ck, int threads, int then, int steps, size_t *n,
                           uint64_t *rebuilds, int outer, int *outer_end)
{
    struct gp_dem *sim = gp_dem_checkpoint_read(ck, threads, NULL);
    if (!sim) return NULL;
    if (outer >= 0) gp__order_set(sim, outer, 1);
    tilted_bed_tilt(sim);
    struct gp_dem_stats st;
    gp_dem_stats_get(sim, &st);
    const uint64_t rb0 = st.rebuilds;
    gp_dem_run(sim, (uint64_t)steps / 2, NULL, 0, NULL);
    gp_dem_threads_set(sim, then);
    gp_dem_run(sim, (uint64_t)(steps - steps / 2), NULL, 0, NULL);
    double *out = tilted_bed_positions(sim, n);
    gp_dem_stats_get(sim, &st);
    *rebuilds = st.rebuilds - rb0;
    if (outer_end) *outer_end = sim->grid.ax[2];
    gp_dem_destroy(sim);
    return out;
}

static double *run_from(const char *ck, int threads, int then, int steps, size_t *n,
                        uint64_t *rebuilds)
{
    return run_ordered(ck, threads, then, steps, n, rebuilds, -1, NULL);
}

/* The settled bed (one integrator) in checkpoint ck (a mkstemp template); 0 on success. */
static int bed_checkpoint(int integrator, char *ck)
{
    struct gp_dem_params p;
    tilted_bed_params(&p, L);
    p.integrator = integrator;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    int small = gp_dem_species_add(sim, D, 2500), large = gp_dem_species_add(sim, 1.5 * D, 2500);
    double pt[3] = {0, 0, 0}, nz[3] = {0, 0, 1};
    gp_dem_plane_add(sim, pt, nz, 0.5, NULL);
    const double xf[3] = {0.5 * L, 0.5 * L, 0.002};
    uint32_t frozen;
    struct gp_dem_region reg = {GP_DEM_REGION_BOX, {0, 0, 0.004}, {L, L, 0.04}, 0, {0, 0}, 0};
    struct gp_dem_mix mix = {2, {small, large}, {0.5, 0.5}, 1};
    int rc = gp_dem_particle_add(sim, large, xf, NULL, &frozen);
    if (!rc) rc = gp_dem_particle_kind_set(sim, frozen, GP_DEM_FROZEN);
    if (!rc) rc = gp_dem_fill(sim, &reg, &mix, 0, 0.3, NULL, NULL) < 0;
    if (!rc) rc = gp_dem_run(sim, 6000, NULL, 0, NULL); /* settle: 0.3 s */
    if (!rc) rc = tilted_bed_checkpoint(sim, ck);
    gp_dem_destroy(sim);
    return rc;
}

static void compare_threads(int *gp_test_failed_, int integrator)
{
    char ck[] = "/tmp/gp_dem_threads_XXXXXX";
    GP_ASSERT_EQ_INT(bed_checkpoint(integrator, ck), GP_DEM_OK);

    size_t n1 = 0;
    uint64_t rb1 = 0;
    double *x1 = run_from(ck, 1, 1, 1000, &n1, &rb1);
    GP_ASSERT(x1 != NULL);
    GP_ASSERT(n1 > 1000);
    GP_ASSERT(rb1 >= 2); /* the bed creeps: the list is rebuilt during the comparison */
    /* handles are independent: two runs at once, inside the caller's own parallel region (which
     * cannot nest another: a handle of two threads steps on one there), give the serial run's
     * bits */
    double *xp[2] = {NULL, NULL};
    size_t np[2] = {0, 0};
#pragma omp parallel num_threads(2)
    {
        const int me = omp_get_thread_num();
        uint64_t rb = 0;
        xp[me] = run_from(ck, 1 + me, 1 + me, 1000, &np[me], &rb);
    }
    for (int k = 0; k < 2; k++) {
        GP_ASSERT(xp[k] != NULL && np[k] == n1);
        GP_ASSERT(memcmp(xp[k], x1, 3 * n1 * sizeof(double)) == 0);
        free(xp[k]);
    }
    const int runs[4][2] = {{2, 2}, {3, 3}, {4, 4}, {2, 3}}; /* threads, then */
    for (int r = 0; r < 4; r++) {
        size_t n = 0;
        uint64_t rb = 0;
        double *x = run_from(ck, runs[r][0], runs[r][1], 1000, &n, &rb);
        GP_ASSERT(x != NULL);
        GP_ASSERT_EQ_INT((int)n, (int)n1);
        const double worst = tilted_bed_diff(x, x1, n, L, -1);
        printf("integrator %d, %d then %d threads: largest position difference to 1 thread "
               "%.3g m (%llu rebuilds)\n",
               integrator, runs[r][0], runs[r][1], worst, (unsigned long long)rb);
        GP_ASSERT(memcmp(x, x1, 3 * n * sizeof(double)) == 0);
        free(x);
    }
    /* the cell order neither: particles sorted along each of the three axes outermost (pinned:
     * the rebuilds would choose z) give the same bits */
    for (int outer = 0; outer < 3; outer++)
        for (int threads = 1; threads <= 2; threads++) {
            size_t n = 0;
            uint64_t rb = 0;
            int kept = -1;
            double *x = run_ordered(ck, threads, threads, 1000, &n, &rb, outer, &kept);
            GP_ASSERT(x != NULL && n == n1);
            printf("integrator %d, outer axis %d (%d at the end), %d threads: largest position "
                   "difference %.3g m\n",
                   integrator, outer, kept, threads, x ? tilted_bed_diff(x, x1, n, L, -1) : -1.0);
            GP_ASSERT_EQ_INT(kept, outer);
            GP_ASSERT(x && memcmp(x, x1, 3 * n * sizeof(double)) == 0);
            free(x);
        }
    free(x1);
    unlink(ck);
}

GP_TEST(threads_match_euler)
{
    compare_threads(gp_test_failed_, GP_DEM_SYMPLECTIC_EULER);
}

GP_TEST(threads_match_verlet)
{
    compare_threads(gp_test_failed_, GP_DEM_VELOCITY_VERLET);
}

/* Per-thread timers: every thread of the team computes pairs and integrates, a thread's times
 * fit inside the time spent in steps, threads outside the team are refused, and a new thread
 * count starts the timers afresh. */
GP_TEST(thread_times)
{
    struct gp_dem_params p;
    tilted_bed_params(&p, L);
    p.nthreads = 3;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    int small = gp_dem_species_add(sim, D, 2500);
    double pt[3] = {0, 0, 0}, nz[3] = {0, 0, 1};
    gp_dem_plane_add(sim, pt, nz, 0.5, NULL);
    struct gp_dem_region reg = {GP_DEM_REGION_BOX, {0, 0, 0.004}, {L, L, 0.02}, 0, {0, 0}, 0};
    struct gp_dem_mix mix = {1, {small}, {1.0}, 1};
    GP_ASSERT_EQ_INT(gp_dem_fill(sim, &reg, &mix, 0, 0.3, NULL, NULL), GP_DEM_OK);
    GP_ASSERT_EQ_INT(gp_dem_run(sim, 300, NULL, 0, NULL), GP_DEM_OK);
    struct gp_dem_stats st;
    gp_dem_stats_get(sim, &st);
    struct gp_dem_thread_time tt;
    for (int t = 0; t < 3; t++) {
        GP_ASSERT_EQ_INT(gp_dem_thread_time_get(sim, t, &tt), GP_DEM_OK);
        GP_ASSERT(tt.pair > 0 && tt.integrate > 0 && tt.wait >= 0);
        GP_ASSERT(tt.pair + tt.wait + tt.integrate <= st.wall_step);
    }
    GP_ASSERT_EQ_INT(gp_dem_thread_time_get(sim, 3, &tt), GP_DEM_EINVAL);
    GP_ASSERT_EQ_INT(gp_dem_thread_time_get(sim, -1, &tt), GP_DEM_EINVAL);
    GP_ASSERT_EQ_INT(gp_dem_threads_set(sim, 1), GP_DEM_OK);
    GP_ASSERT_EQ_INT(gp_dem_thread_time_get(sim, 0, &tt), GP_DEM_OK);
    GP_ASSERT(tt.pair == 0 && tt.wait == 0 && tt.integrate == 0);
    GP_ASSERT_EQ_INT(gp_dem_thread_time_get(sim, 1, &tt), GP_DEM_EINVAL);
    GP_ASSERT_EQ_INT(gp_dem_run(sim, 10, NULL, 0, NULL), GP_DEM_OK); /* one thread: no team */
    GP_ASSERT_EQ_INT(gp_dem_thread_time_get(sim, 0, &tt), GP_DEM_OK);
    GP_ASSERT(tt.pair > 0 && tt.integrate > 0);
    gp_dem_destroy(sim);
}

/* The team barrier holds everyone until the last arrives, also when the waiters went to sleep
 * (after 10 ms, team.c), and sleeping waiters cost no CPU: each round one thread arrives 30 ms
 * late; spinning through that would cost the other ~600 ms of CPU time in all, spinning 10 ms
 * and then sleeping a third of it. The team's own threads' CPU time is counted (OpenMP's idle
 * workers of earlier, larger teams may still spin). */
#define LATE_ROUNDS 20
#define LATE_S      0.03
struct late {
    _Atomic int arrived[LATE_ROUNDS];
    _Atomic int wrong;
    double cpu[64]; /* CPU seconds of each team thread */
};

static double thread_cpu_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void late_fn(struct gp_dem *sim, struct gp__thread *th, void *arg)
{
    struct late *lt = arg;
    const int me = (int)(th - sim->th), T = omp_get_num_threads();
    const double c0 = thread_cpu_seconds();
    for (int r = 0; r < LATE_ROUNDS; r++) {
        if (r % T == me) usleep((useconds_t)(LATE_S * 1e6));
        atomic_fetch_add(&lt->arrived[r], 1);
        gp__team_barrier(sim);
        if (atomic_load(&lt->arrived[r]) != T) atomic_fetch_add(&lt->wrong, 1);
    }
    lt->cpu[me] = thread_cpu_seconds() - c0;
}

GP_TEST(barrier_waiters_sleep)
{
    struct gp_dem_params p;
    tilted_bed_params(&p, L);
    p.nthreads = 2;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    GP_ASSERT(sim != NULL);
    if (!sim) return;
    struct late lt = {{0}, 0, {0}};
    const double w0 = omp_get_wtime();
    gp__team_run(sim, late_fn, &lt);
    const double wall = omp_get_wtime() - w0, cpu = lt.cpu[0] + lt.cpu[1];
    const unsigned sleepers = atomic_load(&sim->bar.sleepers);
    gp_dem_destroy(sim);
    printf("barrier with a late thread: %.3f s wall, %.3f s CPU for %d waits of %g s\n", wall, cpu,
           LATE_ROUNDS, LATE_S);
    GP_ASSERT_EQ_INT(atomic_load(&lt.wrong), 0);
    GP_ASSERT_EQ_INT((int)sleepers, 0);
    GP_ASSERT(wall >= LATE_ROUNDS * LATE_S);
    if (omp_get_num_procs() >= 2) GP_ASSERT(cpu < 0.6 * LATE_ROUNDS * LATE_S);
}

/* Beside as many busy threads as the process has CPUs, less one, a team of two mostly waits for
 * a partner the scheduler took away: it shrinks to one thread (stats team_shrinks), tries two
 * again, and the positions are bitwise those of one thread. Steps run in blocks of 20 between
 * callbacks, as the DEM stages run them (the team's size is decided per block). */
struct busy {
    _Atomic int stop;
};

static void *busy_loop(void *arg)
{
    struct busy *b = arg;
    while (!atomic_load_explicit(&b->stop, memory_order_relaxed)) {
    }
    return NULL;
}

static int block_cb(struct gp_dem *sim, void *user)
{
    (void)sim, (void)user;
    return 0;
}

GP_TEST(team_shrinks_beside_load)
{
    char ck[] = "/tmp/gp_dem_shrink_XXXXXX";
    GP_ASSERT_EQ_INT(bed_checkpoint(GP_DEM_SYMPLECTIC_EULER, ck), GP_DEM_OK);
    size_t n1 = 0;
    uint64_t rb1 = 0;
    const int steps = 6000;
    double *x1 = run_from(ck, 1, 1, steps, &n1, &rb1);
    GP_ASSERT(x1 != NULL);
    struct busy b = {0};
    const int nb = omp_get_num_procs() - 1 > 0 ? omp_get_num_procs() - 1 : 1;
    pthread_t tid[64];
    for (int k = 0; k < nb && k < 64; k++)
        GP_ASSERT(pthread_create(&tid[k], NULL, busy_loop, &b) == 0);
    struct gp_dem *sim = gp_dem_checkpoint_read(ck, 2, NULL);
    GP_ASSERT(sim != NULL);
    tilted_bed_tilt(sim);
    GP_ASSERT_EQ_INT(gp_dem_run(sim, (uint64_t)steps, block_cb, 20, NULL), GP_DEM_OK);
    atomic_store(&b.stop, 1);
    for (int k = 0; k < nb && k < 64; k++) pthread_join(tid[k], NULL);
    struct gp_dem_stats st;
    gp_dem_stats_get(sim, &st);
    size_t n = 0;
    double *x = tilted_bed_positions(sim, &n);
    printf("two threads beside %d busy ones: %llu shrinks in %.2f s of steps\n", nb,
           (unsigned long long)st.team_shrinks, st.wall_step);
    GP_ASSERT(st.team_shrinks >= 1);
    GP_ASSERT(x && n == n1 && memcmp(x, x1, 3 * n * sizeof(double)) == 0);
    free(x);
    free(x1);
    gp_dem_destroy(sim);
    unlink(ck);
}

GP_TEST_MAIN(threads_match_euler, threads_match_verlet, thread_times, barrier_waiters_sleep,
             team_shrinks_beside_load)
