/*
 * test_gas.c: an elastic (e = 1), frictionless gas in a fully periodic box conserves energy
 * (relative drift of kinetic + spring energy < 1e-4 over 1e5 steps) and momentum to round-off
 * (|dP| < 1e-12 of sum m|v|).
 */
#include "gp_dem.h"
#include "gp_test.h"

static double energy(const struct gp_dem *sim)
{
    struct gp_dem_stats st;
    gp_dem_stats_get(sim, &st);
    return st.kinetic + st.rotational + st.elastic;
}

GP_TEST(gas_energy_momentum)
{
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.e = 1.0;
    p.mu = 0.0;
    p.gravity[2] = 0;
    p.dt = p.t_c / 100; /* 1e5 steps = 0.5 s, ~1.5 collisions per particle */
    p.nthreads = 2;
    for (int k = 0; k < 3; k++) {
        p.box_lo[k] = 0;
        p.box_hi[k] = 0.03;
        p.periodic[k] = 1;
    }
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    int a = gp_dem_species_add(sim, 0.002, 2500);
    int b = gp_dem_species_add(sim, 0.003, 1000);
    struct gp_dem_region reg = {GP_DEM_REGION_BOX, {0, 0, 0}, {0.03, 0.03, 0.03}, 0, {0, 0}, 0};
    struct gp_dem_mix mix = {2, {a, b}, {0.5, 0.5}, 0};
    size_t placed = 0;
    GP_ASSERT_EQ_INT(gp_dem_fill(sim, &reg, &mix, 0, 0.1, NULL, &placed), GP_DEM_OK);
    /* random velocities from a fixed LCG, then remove the mean */
    size_t n = gp_dem_count(sim);
    uint64_t s = 42;
    double mean[3] = {0, 0, 0}, mtot = 0;
    const uint32_t *ids = gp_dem_ids(sim);
    uint32_t *idc = malloc(n * sizeof *idc);
    memcpy(idc, ids, n * sizeof *idc);
    double *vel = malloc(3 * n * sizeof *vel);
    for (size_t i = 0; i < 3 * n; i++) {
        s = s * 6364136223846793005ULL + 1442695040888963407ULL;
        vel[i] = ((double)(s >> 11) * 0x1.0p-53 - 0.5) * 0.4;
    }
    const double *rad = gp_dem_radii(sim);
    for (size_t i = 0; i < n; i++) {
        double m = (rad[i] < 0.00125 ? 2500.0 : 1000.0) * rad[i] * rad[i] * rad[i];
        mtot += m;
        for (int k = 0; k < 3; k++) mean[k] += m * vel[3 * i + k];
    }
    for (size_t i = 0; i < n; i++) {
        for (int k = 0; k < 3; k++) vel[3 * i + k] -= mean[k] / mtot;
        gp_dem_particle_state_set(sim, idc[i], NULL, vel + 3 * i, NULL);
    }
    gp_dem_step(sim);
    double e0 = energy(sim);
    struct gp_dem_stats s0, s1;
    gp_dem_stats_get(sim, &s0);
    gp_dem_run(sim, 100000, NULL, 0, NULL);
    double e1 = energy(sim);
    gp_dem_stats_get(sim, &s1);
    printf("gas: N=%zu E0=%.9g E1=%.9g rel drift %.3g rebuilds %llu\n", n, e0, e1, (e1 - e0) / e0,
           (unsigned long long)s1.rebuilds);
    GP_ASSERT(placed > 200);
    GP_ASSERT_REL(e1, e0, 1e-4);
    double ptot = s0.mass * 0.2; /* scale of sum m|v| (|v| ~ 0.1-0.2 m/s) */
    for (int k = 0; k < 3; k++) GP_ASSERT_ABS(s1.momentum[k], s0.momentum[k], 1e-12 * ptot);
    free(idc);
    free(vel);
    gp_dem_destroy(sim);
}

GP_TEST_MAIN(gas_energy_momentum)
