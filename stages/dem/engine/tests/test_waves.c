/*
 * test_waves.c: waves of steps change no bit. On one thread the rebuild test runs once per wave
 * of steps, and a wave's steps run as a wavefront over the rows (step.c, "Waves"); that must give
 * the trajectory of a test before every step and of one step after the other. A drum (analytic
 * cylinder wall turning at 3 rad/s, a floor plane across its bottom rising at 2 mm/s, periodic
 * along its axis, the longest, so the cell order is folded, a bidisperse bed) is run for 1500
 * steps from one state four ways: one gp_dem_step() at a time (each call is a wave of one step:
 * the test before every step), gp_dem_run() on one thread (waves), and on 2 and 3 threads (step
 * by step). The positions must be bitwise equal, with the same rebuilds, no skin overrun, and
 * most one-thread steps run in waves (measured: a wavefront that let a step start a block before
 * the step ahead had integrated what its rows reach moved particles by 0.6 mm; every step of a
 * wave integrated against the walls of its first step failed too; speeds left unmeasured, so
 * every wave ran 8 steps: 44 overruns, 4e-15 m). The positions are compared as stored (z not
 * taken modulo the length: the runs wrap at the same rebuilds).
 */
#include "gp_dem.h"
#include "gp_test.h"
#include "tilted_bed.h"

#include <stdlib.h>
#include <string.h>

#define R   0.02
#define LEN 0.08
#define N   1500

/* The drum, filled and settled (one thread); NULL on failure. */
static struct gp_dem *drum(void)
{
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.nthreads = 1;
    p.t_c = 5e-4;
    p.dt = 2.5e-5;
    p.e = 0.2;
    p.mu = 0.4;
    p.gravity[0] = 0, p.gravity[1] = -9.81, p.gravity[2] = 0;
    for (int k = 0; k < 2; k++) p.box_lo[k] = -R, p.box_hi[k] = R;
    p.box_lo[2] = 0, p.box_hi[2] = LEN, p.periodic[2] = 1;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    if (!sim) return NULL;
    const int a = gp_dem_species_add(sim, 0.002, 1000), b = gp_dem_species_add(sim, 0.003, 4000);
    const double c[2] = {0, 0};
    gp_dem_cylinder_add(sim, 2, c, R, 0.4, 0.0);
    /* a floor across the drum's bottom, rising at 2 mm/s: each step of a wave needs its own */
    const double pt[3] = {0, 0.004 - R, 0}, up[3] = {0, 1, 0}, vel[3] = {0, 0.002, 0};
    gp_dem_plane_add(sim, pt, up, 0.4, vel);
    struct gp_dem_region reg = {
        GP_DEM_REGION_CYLINDER, {-R, 0.005 - R, 0}, {R, 0.005, LEN}, 2, {0, 0}, R - 0.0016};
    struct gp_dem_mix mix = {2, {a, b}, {0.5, 0.5}, 0};
    if (gp_dem_fill(sim, &reg, &mix, 0, 0.3, NULL, NULL) != GP_DEM_OK ||
        gp_dem_run(sim, 4000, NULL, 0, NULL) != GP_DEM_OK ||
        gp_dem_rotation_set(sim, 3.0) != GP_DEM_OK) {
        gp_dem_destroy(sim);
        return NULL;
    }
    return sim;
}

/* Positions by ID after N steps from checkpoint ck: one call per step (threads 0) or one run on
 * `threads`; its statistics into st. */
static double *run_from(const char *ck, int threads, struct gp_dem_stats *st, size_t *n)
{
    struct gp_dem *sim = gp_dem_checkpoint_read(ck, threads ? threads : 1, NULL);
    if (!sim) return NULL;
    struct gp_dem_stats s0;
    gp_dem_stats_get(sim, &s0);
    if (threads) {
        gp_dem_run(sim, N, NULL, 0, NULL);
    } else {
        for (int s = 0; s < N; s++) gp_dem_step(sim);
    }
    double *x = tilted_bed_positions(sim, n);
    gp_dem_stats_get(sim, st);
    st->rebuilds -= s0.rebuilds;
    gp_dem_destroy(sim);
    return x;
}

GP_TEST(waves_match_steps)
{
    struct gp_dem *sim = drum();
    GP_ASSERT(sim != NULL);
    if (!sim) return;
    char ck[] = "/tmp/gp_dem_waves_XXXXXX";
    GP_ASSERT_EQ_INT(tilted_bed_checkpoint(sim, ck), GP_DEM_OK);
    gp_dem_destroy(sim);
    size_t n = 0, m = 0;
    struct gp_dem_stats s1, st;
    double *x1 = run_from(ck, 0, &s1, &n);
    GP_ASSERT(x1 != NULL && n > 1000);
    GP_ASSERT(s1.rebuilds >= 5); /* the list is rebuilt: the schedule is tested */
    GP_ASSERT_EQ_INT((int)s1.wave_steps, 0);
    for (int threads = 1; threads <= 3 && x1; threads++) {
        double *x = run_from(ck, threads, &st, &m);
        GP_ASSERT(x != NULL && m == n);
        if (!x || m != n) break;
        const double dmax = tilted_bed_diff(x, x1, n, 1e9, -1);
        printf("%d threads: largest position difference to one step at a time %g m, rebuilds %llu "
               "(%llu), steps in waves %llu, overruns %llu\n",
               threads, dmax, (unsigned long long)st.rebuilds, (unsigned long long)s1.rebuilds,
               (unsigned long long)st.wave_steps, (unsigned long long)st.skin_overruns);
        GP_ASSERT(memcmp(x, x1, 3 * n * sizeof *x) == 0);
        GP_ASSERT_EQ_INT((int)st.rebuilds, (int)s1.rebuilds);
        GP_ASSERT_EQ_INT((int)st.skin_overruns, 0);
        if (threads == 1) {
            GP_ASSERT(st.wave_steps > N / 2);
        } else { /* teams step one by one */
            GP_ASSERT_EQ_INT((int)st.wave_steps, 0);
        }
        free(x);
    }
    free(x1);
    unlink(ck);
}

GP_TEST_MAIN(waves_match_steps)
