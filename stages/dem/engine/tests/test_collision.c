/*
 * test_collision.c: head-on binary collisions (equal and unequal species) and a sphere against a
 * plane give the set restitution e and collision time t_c. Tolerance: 1% on both. No gravity, no
 * clipping (the linear spring-dashpot is then exact up to time discretisation), dt = t_c/2000: the
 * dashpot force jumps at first touch, so the entry phase within one step alone is worth up to
 * 2 gamma_n dt / e of e (1.6% at t_c/1000); t_c/2000 keeps the worst case below 1%.
 */
#include "gp_dem.h"
#include "gp_test.h"

static struct gp_dem *make(double dt_frac, int *sa, int *sb)
{
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.gravity[2] = 0;
    p.dt = p.t_c * dt_frac;
    p.nthreads = 1;
    for (int k = 0; k < 3; k++) p.box_lo[k] = -0.05, p.box_hi[k] = 0.05;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    *sa = gp_dem_species_add(sim, 0.003, 4000);
    *sb = gp_dem_species_add(sim, 0.002, 1000);
    return sim;
}

/* Collide a (moving +x) with b (moving -x) head-on; measure e and t_c. */
static void collide(int which_a, int which_b, double *e_out, double *tc_out)
{
    int s[2];
    struct gp_dem *sim = make(1.0 / 2000, &s[0], &s[1]);
    double ra = 0.5 * gp_dem_species_diameter(sim, s[which_a]);
    double rb = 0.5 * gp_dem_species_diameter(sim, s[which_b]);
    double xa[3] = {-ra - 1e-4, 0, 0}, xb[3] = {rb + 1e-4, 0, 0};
    double va[3] = {0.3, 0, 0}, vb[3] = {-0.2, 0, 0};
    uint32_t ia, ib;
    gp_dem_particle_add(sim, s[which_a], xa, va, &ia);
    gp_dem_particle_add(sim, s[which_b], xb, vb, &ib);
    const double dt = gp_dem_params_get(sim)->dt;
    double gap_prev = 1e-4 * 2, t_in = -1, t_out = -1, vrel0 = 0.5, vrel1 = 0;
    for (int n = 0; n < 200000 && t_out < 0; n++) {
        gp_dem_step(sim);
        const double *x = gp_dem_positions(sim), *v = gp_dem_velocities(sim);
        long a = gp_dem_index_of(sim, ia), b = gp_dem_index_of(sim, ib);
        double gap = x[3 * b] - x[3 * a] - ra - rb;
        double t = gp_dem_time(sim);
        if (t_in < 0 && gap < 0) t_in = t - dt * gap / (gap - gap_prev);
        if (t_in >= 0 && gap >= 0) {
            t_out = t - dt * gap / (gap - gap_prev);
            vrel1 = v[3 * b] - v[3 * a];
        }
        gap_prev = gap;
    }
    *e_out = vrel1 / vrel0;
    *tc_out = t_out - t_in;
    gp_dem_destroy(sim);
}

GP_TEST(collision_equal_large)
{
    double e, tc;
    collide(0, 0, &e, &tc);
    GP_ASSERT_REL(e, 0.2, 0.01);
    GP_ASSERT_REL(tc, 5e-4, 0.01);
}

GP_TEST(collision_equal_small)
{
    double e, tc;
    collide(1, 1, &e, &tc);
    GP_ASSERT_REL(e, 0.2, 0.01);
    GP_ASSERT_REL(tc, 5e-4, 0.01);
}

GP_TEST(collision_unequal)
{
    double e, tc;
    collide(0, 1, &e, &tc);
    GP_ASSERT_REL(e, 0.2, 0.01);
    GP_ASSERT_REL(tc, 5e-4, 0.01);
}

GP_TEST(collision_plane)
{
    int sa, sb;
    struct gp_dem *sim = make(1.0 / 2000, &sa, &sb);
    double r = 0.0015, pt[3] = {0, 0, 0}, nz[3] = {0, 0, 1};
    gp_dem_plane_add(sim, pt, nz, 0.4, NULL);
    double x[3] = {0, 0, r + 1e-4}, v[3] = {0, 0, -0.4};
    uint32_t id;
    gp_dem_particle_add(sim, sa, x, v, &id);
    const double dt = gp_dem_params_get(sim)->dt;
    double gap_prev = 1e-4, t_in = -1, t_out = -1, v1 = 0;
    for (int n = 0; n < 200000 && t_out < 0; n++) {
        gp_dem_step(sim);
        long i = gp_dem_index_of(sim, id);
        double gap = gp_dem_positions(sim)[3 * i + 2] - r, t = gp_dem_time(sim);
        if (t_in < 0 && gap < 0) t_in = t - dt * gap / (gap - gap_prev);
        if (t_in >= 0 && gap >= 0) {
            t_out = t - dt * gap / (gap - gap_prev);
            v1 = gp_dem_velocities(sim)[3 * i + 2];
        }
        gap_prev = gap;
    }
    GP_ASSERT_REL(v1 / 0.4, 0.2, 0.01);
    GP_ASSERT_REL(t_out - t_in, 5e-4, 0.01);
    gp_dem_destroy(sim);
}

GP_TEST(collision_unequal_momentum)
{
    /* momentum is conserved through the unequal collision to round-off */
    int s[2];
    struct gp_dem *sim = make(1.0 / 50, &s[0], &s[1]);
    double xa[3] = {-0.0016, 0, 0}, xb[3] = {0.0011, 0, 0}, va[3] = {0.3, 0.01, 0},
           vb[3] = {-0.2, 0, 0.02};
    gp_dem_particle_add(sim, s[0], xa, va, NULL);
    gp_dem_particle_add(sim, s[1], xb, vb, NULL);
    struct gp_dem_stats a, b;
    gp_dem_stats_get(sim, &a);
    gp_dem_run(sim, 400, NULL, 0, NULL);
    gp_dem_stats_get(sim, &b);
    for (int k = 0; k < 3; k++) GP_ASSERT_ABS(b.momentum[k], a.momentum[k], 1e-15);
    gp_dem_destroy(sim);
}

GP_TEST_MAIN(collision_equal_large, collision_equal_small, collision_unequal, collision_plane,
             collision_unequal_momentum)
