/*
 * test_packing.c: a random packing poured and settled under gravity (periodic x, y; frictional
 * floor; mu = 0.4, e = 0.2, t_c = 1 ms, 5% size spread) has solid fraction 0.55-0.64 in its
 * interior (slab from 4 d above the floor to 4 d below the surface; exact sphere-slab volumes).
 */
#include "gp_dem.h"
#include "gp_test.h"

/* Volume of the part of a sphere (centre z, radius r) between z = a and z = b. */
static double cap_volume(double z, double r, double a, double b)
{
    double lo = a - z, hi = b - z;
    if (lo < -r) lo = -r;
    if (hi > r) hi = r;
    if (hi <= lo) return 0;
    return M_PI * (r * r * (hi - lo) - (hi * hi * hi - lo * lo * lo) / 3.0);
}

GP_TEST(settled_packing_fraction)
{
    const double d = 0.002, Lx = 12 * d;
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.nthreads = 2;
    p.t_c = 1e-3; /* softer than the paper's 0.5 ms: half the steps */
    p.dt = 5e-5;
    p.box_lo[0] = p.box_lo[1] = 0, p.box_hi[0] = p.box_hi[1] = Lx;
    p.box_lo[2] = -0.01, p.box_hi[2] = 0.1;
    p.periodic[0] = p.periodic[1] = 1;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    int s[3] = {gp_dem_species_add(sim, 0.95 * d, 2500), gp_dem_species_add(sim, d, 2500),
                gp_dem_species_add(sim, 1.05 * d, 2500)};
    double pt[3] = {0, 0, 0}, nz[3] = {0, 0, 1};
    gp_dem_plane_add(sim, pt, nz, 0.4, NULL);
    struct gp_dem_region reg = {GP_DEM_REGION_BOX, {0, 0, 0}, {Lx, Lx, 0.09}, 0, {0, 0}, 0};
    struct gp_dem_mix mix = {3, {s[0], s[1], s[2]}, {1, 1, 1}, 1};
    GP_ASSERT_EQ_INT(gp_dem_fill(sim, &reg, &mix, 0, 0.25, NULL, NULL), GP_DEM_OK);
    gp_dem_run(sim, 12000, NULL, 0, NULL); /* 0.6 s */
    struct gp_dem_stats st;
    gp_dem_stats_get(sim, &st);
    size_t n = gp_dem_count(sim);
    const double *x = gp_dem_positions(sim), *r = gp_dem_radii(sim);
    double top = 0;
    for (size_t i = 0; i < n; i++)
        if (x[3 * i + 2] + r[i] > top) top = x[3 * i + 2] + r[i];
    double a = 4 * d, b = top - 4 * d, vs = 0;
    for (size_t i = 0; i < n; i++) vs += cap_volume(x[3 * i + 2], r[i], a, b);
    double phi = vs / (Lx * Lx * (b - a));
    printf("packing: N=%zu height %.4f m, phi = %.4f, KE = %.3g J, Z = %.2f\n", n, top, phi,
           st.kinetic, 2.0 * (double)st.pair_contacts / (double)n);
    GP_ASSERT(b - a > 5 * d);
    /* Settled: the bed still creeps (KE wanders between 1e-7 and 5e-7 J over 0.6-0.8 s, i.e. rms
     * speeds of a few mm/s, and its exact value there is chaotic), so the check is the rms speed
     * against sqrt(g d), the speed of a fall through one diameter: below 5 % of it. */
    const double vrms = sqrt(2.0 * st.kinetic / st.mass);
    printf("packing: v_rms = %.3g m/s = %.3f sqrt(g d)\n", vrms, vrms / sqrt(9.81 * d));
    GP_ASSERT(vrms < 0.05 * sqrt(9.81 * d));
    GP_ASSERT(phi >= 0.55 && phi <= 0.64);
    gp_dem_destroy(sim);
}

GP_TEST_MAIN(settled_packing_fraction)
