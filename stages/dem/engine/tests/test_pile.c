/*
 * test_pile.c: the angle of a poured pile rises with the friction coefficient. Spheres (d = 2 mm)
 * are poured from a narrow feed onto a rough floor of frozen particles in a slab periodic along y
 * (a 2D ridge); after settling, the pile angle is that of the triangle with the pile's height and
 * cross-section area, tan(a) = h^2 / A. Tolerance: the pile at mu = 0.5 is steeper than at
 * mu = 0.1 by at least 3 degrees (measured values are printed; about 10 and 15 degrees).
 */
#include "gp_dem.h"
#include "gp_test.h"

#define D 0.002

static int drop_fallen(struct gp_dem *sim, void *user)
{
    (void)user;
    struct gp_dem_region r = {GP_DEM_REGION_BOX, {-1, -1, -1}, {1, 1, -0.004}, 0, {0, 0}, 0};
    gp_dem_remove_in(sim, &r);
    return 0;
}

static double pile_angle(double mu, size_t *count)
{
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.mu = mu;
    p.nthreads = 1;
    p.box_lo[0] = -0.11, p.box_hi[0] = 0.11;
    p.box_lo[1] = 0, p.box_hi[1] = 6 * D, p.periodic[1] = 1;
    p.box_lo[2] = -0.01, p.box_hi[2] = 0.07;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    int s = gp_dem_species_add(sim, D, 2500);
    /* rough floor: a square lattice of frozen spheres, alternate rows shifted */
    for (int i = -50; i < 50; i++)
        for (int j = 0; j < 6; j++) {
            double x[3] = {(i + 0.5 * (j & 1)) * D, (j + 0.5) * D, 0};
            uint32_t id;
            gp_dem_particle_add(sim, s, x, NULL, &id);
            gp_dem_particle_kind_set(sim, id, GP_DEM_FROZEN);
        }
    struct gp_dem_region feed = {
        GP_DEM_REGION_BOX, {-2 * D, 0, 0.05}, {2 * D, 6 * D, 0.058}, 0, {0, 0}, 0};
    struct gp_dem_mix mix = {1, {s}, {1}, 0};
    double v0[3] = {0, 0, -0.5};
    gp_dem_feed_add(sim, &feed, &mix, 3.5e-6, 200, v0, 900);
    gp_dem_run(sim, 64000, drop_fallen, 2000, NULL); /* 1.1 s of feed + 0.5 s to settle */
    /* surface height per 2d-wide column, folded onto |x| */
    enum { NC = 50 };
    double h[NC];
    for (int c = 0; c < NC; c++) h[c] = 0;
    const double *x = gp_dem_positions(sim);
    const uint8_t *kd = gp_dem_kinds(sim);
    size_t n = gp_dem_count(sim);
    for (size_t i = 0; i < n; i++) {
        if (kd[i] != GP_DEM_MOBILE) continue;
        int c = (int)(fabs(x[3 * i]) / (2 * D));
        double top = x[3 * i + 2] + 0.5 * D;
        if (c < NC && top > h[c]) h[c] = top;
    }
    /* heights above the floor's top (z = D/2); equivalent-triangle angle tan(a) = h^2 / A with A
     * the cross-section area (both flanks), robust to the flat top / steep toe of low-mu piles */
    double hmax = 0, area = 0;
    for (int c = 0; c < NC; c++) {
        h[c] = h[c] > 0.5 * D ? h[c] - 0.5 * D : 0;
        if (h[c] > hmax) hmax = h[c];
        area += 2 * h[c] * 2 * D;
    }
    *count = gp_dem_count_kind(sim, GP_DEM_MOBILE);
    double ang = atan(hmax * hmax / area) * 180 / M_PI;
    printf("pile mu=%.2f: %zu particles, height %.4f m, area %.3g m^2, angle %.1f deg\n", mu,
           *count, hmax, area, ang);
    gp_dem_destroy(sim);
    return area > 0 ? ang : -1;
}

GP_TEST(pile_angle_rises_with_mu)
{
    size_t n1, n2;
    double a_lo = pile_angle(0.1, &n1);
    double a_hi = pile_angle(0.5, &n2);
    GP_ASSERT(n1 > 600 && n2 > 600);
    GP_ASSERT(a_lo > 0);
    GP_ASSERT_MSG(a_hi > a_lo + 3.0, "angle %.2f at mu=0.5 not above %.2f at mu=0.1", a_hi, a_lo);
}

GP_TEST_MAIN(pile_angle_rises_with_mu)
