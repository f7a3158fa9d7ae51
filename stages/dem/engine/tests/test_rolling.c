/*
 * test_rolling.c: a sphere sliding on a frictional plane under gravity reaches rolling at 5/7 of
 * its initial speed, spinning the right way (omega_y = +v_x/r for motion along +x on a floor with
 * normal +z). Tolerance: 1% on the final speed and on the rolling condition omega r = v.
 * Also checks the sign of the torque from the contact law directly.
 */
#include "gp_dem.h"
#include "gp_test.h"

static void run_slide(int integrator, double mu, double *vx, double *wy, double *r_out)
{
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.nthreads = 1;
    p.integrator = integrator;
    p.mu = mu;
    for (int k = 0; k < 3; k++) p.box_lo[k] = -0.5, p.box_hi[k] = 0.5;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    int s = gp_dem_species_add(sim, 0.003, 4000);
    double pt[3] = {0, 0, 0}, nz[3] = {0, 0, 1};
    gp_dem_plane_add(sim, pt, nz, mu, NULL);
    double r = 0.0015, kn = 4.984e7; /* k^_n of docs/science.md §6: equilibrium overlap g/k^_n */
    double x[3] = {0, 0, r - 9.81 / kn}, v[3] = {1.0, 0, 0};
    uint32_t id;
    gp_dem_particle_add(sim, s, x, v, &id);
    gp_dem_run(sim, 20000, NULL, 0, NULL); /* 0.5 s; sliding ends after 2 v0/(7 mu g) = 0.073 s */
    long i = gp_dem_index_of(sim, id);
    *vx = gp_dem_velocities(sim)[3 * i];
    *wy = gp_dem_omegas(sim)[3 * i + 1];
    *r_out = r;
    gp_dem_destroy(sim);
}

GP_TEST(rolling_five_sevenths_euler)
{
    double vx, wy, r;
    run_slide(GP_DEM_SYMPLECTIC_EULER, 0.4, &vx, &wy, &r);
    GP_ASSERT_REL(vx, 5.0 / 7.0, 0.01);
    GP_ASSERT(wy > 0);
    GP_ASSERT_REL(wy * r, vx, 0.01);
}

GP_TEST(rolling_five_sevenths_verlet)
{
    double vx, wy, r;
    run_slide(GP_DEM_VELOCITY_VERLET, 0.2, &vx, &wy, &r);
    GP_ASSERT_REL(vx, 5.0 / 7.0, 0.01);
    GP_ASSERT(wy > 0);
    GP_ASSERT_REL(wy * r, vx, 0.01);
}

GP_TEST(torque_sign_pair)
{
    /* a moves +x over b below it (n = +z): friction on a points -x; the torque on a must turn
     * a's bottom surface toward -x... i.e. tau_a along +y, and b (slipping -x relative to a at its
     * top) gets tau_b along +y as well. */
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    double xa[3] = {0, 0, 0.0019}, xb[3] = {0, 0, -0.0019}, va[3] = {0.5, 0, 0}, z[3] = {0, 0, 0};
    double f[3], ta[3], tb[3];
    gp_dem_contact_eval(sim, xa, va, z, 0.002, 1e-4, xb, z, z, 0.002, 1e-4, f, ta, tb);
    GP_ASSERT(f[2] > 0);
    GP_ASSERT(f[0] < 0);
    GP_ASSERT(ta[1] > 0);
    GP_ASSERT(tb[1] > 0);
    gp_dem_destroy(sim);
}

GP_TEST_MAIN(rolling_five_sevenths_euler, rolling_five_sevenths_verlet, torque_sign_pair)
