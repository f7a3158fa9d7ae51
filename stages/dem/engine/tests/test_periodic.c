/*
 * test_periodic.c: a periodic wrap leaves contacts and forces unchanged. The same frictional
 * three-particle cluster is run once across the periodic x boundary (it drifts through it, so
 * positions are wrapped at rebuilds and the pairs change image) and once in the middle of the box.
 * Relative positions, velocities, spins and the contact count must agree. Tolerance: 1e-9
 * relative on velocities and spins, 1e-12 m on relative positions (round-off of the L shift).
 */
#include "gp_dem.h"
#include "gp_test.h"

static struct gp_dem *cluster(double x0, uint32_t id[3], int periodic)
{
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.gravity[2] = 0;
    p.nthreads = 1;
    p.dt = 1e-5;
    for (int k = 0; k < 3; k++) p.box_lo[k] = 0, p.box_hi[k] = 0.03;
    p.periodic[0] = periodic;
    p.periodic[1] = 1;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    int a = gp_dem_species_add(sim, 0.003, 2500);
    int b = gp_dem_species_add(sim, 0.002, 1000);
    double xa[3] = {x0, 0.015, 0.015}, xb[3] = {x0 + 0.0026, 0.0154, 0.0151},
           xc[3] = {x0 - 0.0004, 0.0165, 0.0169};
    double va[3] = {0.2, 0.01, 0}, vb[3] = {0.1, -0.01, 0.005}, vc[3] = {0.19, 0, -0.003};
    gp_dem_particle_add(sim, a, xa, va, &id[0]);
    gp_dem_particle_add(sim, b, xb, vb, &id[1]);
    gp_dem_particle_add(sim, b, xc, vc, &id[2]);
    return sim;
}

GP_TEST(periodic_wrap_invariance)
{
    uint32_t ia[3], ib[3];
    /* A starts just left of the x = 0.03 boundary (b overlaps through it); B in the middle */
    struct gp_dem *A = cluster(0.0295 - 0.0012, ia, 1);
    struct gp_dem *B = cluster(0.0145 - 0.0012, ib, 1);
    int checked = 0;
    for (int s = 0; s < 3000; s++) {
        gp_dem_step(A);
        gp_dem_step(B);
        if (s % 10 != 9) continue;
        struct gp_dem_stats sa, sb;
        gp_dem_stats_get(A, &sa);
        gp_dem_stats_get(B, &sb);
        GP_ASSERT_EQ_INT(sa.pair_contacts, sb.pair_contacts);
        const double *xa = gp_dem_positions(A), *xb = gp_dem_positions(B);
        const double *va = gp_dem_velocities(A), *vb = gp_dem_velocities(B);
        const double *wa = gp_dem_omegas(A), *wb = gp_dem_omegas(B);
        long a0 = gp_dem_index_of(A, ia[0]), b0 = gp_dem_index_of(B, ib[0]);
        for (int q = 1; q < 3; q++) {
            long aq = gp_dem_index_of(A, ia[q]), bq = gp_dem_index_of(B, ib[q]);
            for (int k = 0; k < 3; k++) {
                double da = xa[3 * aq + k] - xa[3 * a0 + k], db = xb[3 * bq + k] - xb[3 * b0 + k];
                if (k == 0) da -= 0.03 * floor(da / 0.03 + 0.5);
                GP_ASSERT_ABS(da, db, 1e-12);
            }
        }
        for (int q = 0; q < 3; q++) {
            long aq = gp_dem_index_of(A, ia[q]), bq = gp_dem_index_of(B, ib[q]);
            for (int k = 0; k < 3; k++) {
                GP_ASSERT_ABS(va[3 * aq + k], vb[3 * bq + k], 1e-9 * 0.3);
                GP_ASSERT_ABS(wa[3 * aq + k], wb[3 * bq + k], 1e-9 * 300);
            }
        }
        checked += sa.pair_contacts > 0;
    }
    GP_ASSERT(checked > 0); /* the cluster was in contact at some checks */
    gp_dem_destroy(A);
    gp_dem_destroy(B);
}

GP_TEST(periodic_force_across_boundary)
{
    /* one overlapping pair straddling x = 0 / x = L gives the same force as in the interior */
    uint32_t ia[2], ib[2];
    for (int pass = 0; pass < 2; pass++) {
        struct gp_dem_params p;
        gp_dem_params_default(&p);
        p.gravity[2] = 0;
        p.nthreads = 1;
        for (int k = 0; k < 3; k++) p.box_lo[k] = 0, p.box_hi[k] = 0.03, p.periodic[k] = 1;
        struct gp_dem *sim = gp_dem_create(&p, NULL);
        int s = gp_dem_species_add(sim, 0.002, 1000);
        double off = pass == 0 ? 0.0 : 0.015;
        double x1[3] = {0.0295 + off, 0.01, 0.01}, x2[3] = {0.0009 + off, 0.0101, 0.0102};
        if (x2[0] > 0.03) x2[0] -= 0.03;
        double v1[3] = {0.01, 0.02, 0}, v2[3] = {-0.01, 0, 0};
        gp_dem_particle_add(sim, s, x1, v1, pass ? &ib[0] : &ia[0]);
        gp_dem_particle_add(sim, s, x2, v2, pass ? &ib[1] : &ia[1]);
        gp_dem_step(sim);
        const double *f = gp_dem_forces(sim);
        static double f0[3];
        long i = gp_dem_index_of(sim, pass ? ib[0] : ia[0]);
        struct gp_dem_stats st;
        gp_dem_stats_get(sim, &st);
        GP_ASSERT_EQ_INT(st.pair_contacts, 1);
        if (pass == 0) {
            for (int k = 0; k < 3; k++) f0[k] = f[3 * i + k];
            GP_ASSERT(f0[0] < 0); /* particle 1 is pushed back from its image neighbour */
        } else {
            for (int k = 0; k < 3; k++) GP_ASSERT_ABS(f[3 * i + k], f0[k], 1e-9 * fabs(f0[0]));
        }
        gp_dem_destroy(sim);
    }
}

GP_TEST_MAIN(periodic_wrap_invariance, periodic_force_across_boundary)
