/*
 * test_segregation.c: a small periodic chute (t_c = 1 ms, e = 0.2, mu = 0.4) (gravity tilted by 26
 * deg, rough base of frozen particles, bed ~ 10 large diameters deep) of an initially random
 * 50/50-by-volume mixture. Size-only (R_d = 2, R_rho = 1): large particles end up on top.
 * Density-only (R_d = 1, R_rho = 4): heavy particles end up at the bottom. Tolerance: the mean
 * heights of the two species (mobile particles only) differ in the expected direction by at least
 * 0.5 small-particle diameters after 1.25 s of flow, and have moved apart by that much since the
 * start (measured values are printed).
 */
#include "gp_dem.h"
#include "gp_test.h"

static double run_chute(double d_a, double rho_a, double d_b, double rho_b, double *dz)
{
    const double Lx = 0.03, Ly = 0.015, th = 24.0 * M_PI / 180;
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.nthreads = 1;
    p.t_c = 1e-3; /* softer than the paper's 0.5 ms: half the steps */
    p.dt = 5e-5;
    p.box_lo[0] = 0, p.box_hi[0] = Lx, p.periodic[0] = 1;
    p.box_lo[1] = 0, p.box_hi[1] = Ly, p.periodic[1] = 1;
    p.box_lo[2] = -0.005, p.box_hi[2] = 0.06;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    int a = gp_dem_species_add(sim, d_a, rho_a), b = gp_dem_species_add(sim, d_b, rho_b);
    double dmax = d_a > d_b ? d_a : d_b;
    double pt[3] = {0, 0, 0}, nz[3] = {0, 0, 1};
    gp_dem_plane_add(sim, pt, nz, p.mu, NULL); /* below the base: nothing falls through */
    /* rough base: a random layer of large particles, then frozen */
    struct gp_dem_region base = {GP_DEM_REGION_BOX, {0, 0, 0}, {Lx, Ly, 1.5 * dmax}, 0, {0, 0}, 0};
    struct gp_dem_mix mb = {1, {d_a >= d_b ? a : b}, {1}, 0};
    gp_dem_fill(sim, &base, &mb, 0, 0.3, NULL, NULL);
    size_t nb = gp_dem_count(sim);
    for (size_t i = 0; i < nb; i++) gp_dem_particle_kind_set(sim, (uint32_t)i, GP_DEM_FROZEN);
    struct gp_dem_region bed = {
        GP_DEM_REGION_BOX, {0, 0, 1.5 * dmax}, {Lx, Ly, 0.055}, 0, {0, 0}, 0};
    struct gp_dem_mix mix = {2, {a, b}, {0.5, 0.5}, 0};
    gp_dem_fill(sim, &bed, &mix, 0, 0.3, NULL, NULL);
    gp_dem_run(sim, 5000, NULL, 0, NULL); /* settle under vertical gravity */
    double g[3] = {9.81 * sin(th), 0, -9.81 * cos(th)};
    gp_dem_gravity_set(sim, g); /* tilt the chute */
    double z0[2] = {0, 0};
    for (int pass = 0; pass < 2; pass++) {
        if (pass == 1) gp_dem_run(sim, 25000, NULL, 0, NULL);
        const double *x = gp_dem_positions(sim);
        const uint8_t *sp = gp_dem_species_ids(sim), *kd = gp_dem_kinds(sim);
        double za = 0, zb = 0;
        long na = 0, nbb = 0;
        for (size_t i = 0; i < gp_dem_count(sim); i++) {
            if (kd[i] != GP_DEM_MOBILE) continue;
            if (sp[i] == a)
                za += x[3 * i + 2], na++;
            else
                zb += x[3 * i + 2], nbb++;
        }
        z0[pass] = za / na - zb / nbb;
        if (pass == 1) {
            struct gp_dem_stats st;
            gp_dem_stats_get(sim, &st);
            printf("chute d %.4g/%.4g rho %.0f/%.0f: N=%zu, mean z(a) - z(b): start %.3g, end %.3g "
                   "m; mean speed %.3f m/s\n",
                   d_a, d_b, rho_a, rho_b, gp_dem_count(sim), z0[0], z0[1],
                   sqrt(2 * st.kinetic / st.mass));
        }
    }
    *dz = z0[1];
    gp_dem_destroy(sim);
    return z0[0];
}

GP_TEST(size_segregation_large_on_top)
{
    double dz, dz0 = run_chute(0.003, 1000, 0.0015, 1000, &dz); /* a = large */
    GP_ASSERT_MSG(dz > 0.5 * 0.0015, "large - small mean height %.4g m", dz);
    GP_ASSERT(dz - dz0 > 0.5 * 0.0015);
}

GP_TEST(density_segregation_heavy_at_bottom)
{
    double dz, dz0 = run_chute(0.0025, 4000, 0.0025, 1000, &dz); /* a = heavy */
    GP_ASSERT_MSG(dz < -0.5 * 0.0025, "heavy - light mean height %.4g m", dz);
    GP_ASSERT(dz - dz0 < -0.5 * 0.0025);
}

GP_TEST_MAIN(size_segregation_large_on_top, density_segregation_heavy_at_bottom)
