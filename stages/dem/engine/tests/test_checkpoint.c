/*
 * test_checkpoint.c: continuing from a checkpoint gives bitwise the same state as an
 * uninterrupted run (tolerance: exact, memcmp of positions, velocities, spins, ids, kinds), for a
 * system with a drum of driven wall particles, a plane, a feed (RNG state), freezing, periodic z,
 * both integrators and 1 and 2 threads. Also: a corrupt checkpoint is refused.
 */
#include "gp_dem.h"
#include "gp_test.h"

#include <unistd.h>

static struct gp_dem *build(int integrator, int threads)
{
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.gravity[0] = 0, p.gravity[1] = -9.81, p.gravity[2] = 0;
    p.integrator = integrator;
    p.nthreads = threads;
    p.seed = 7;
    const double R = 0.02;
    for (int k = 0; k < 2; k++) p.box_lo[k] = -(R + 0.005), p.box_hi[k] = R + 0.005;
    p.box_lo[2] = 0, p.box_hi[2] = 0.012, p.periodic[2] = 1;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    int l = gp_dem_species_add(sim, 0.003, 4000);
    int s = gp_dem_species_add(sim, 0.002, 1000);
    double c[2] = {0, 0};
    gp_dem_drum_add(sim, 2, c, R, s, 0.0015, 0, 0.012, 1.0);
    double pt[3] = {0, -0.012, 0}, nrm[3] = {0.1, 1, 0};
    gp_dem_plane_add(sim, pt, nrm, 0.4, NULL);
    struct gp_dem_region reg = {
        GP_DEM_REGION_BOX, {-0.012, 0.0, 0.0}, {0.012, 0.012, 0.012}, 0, {0, 0}, 0};
    struct gp_dem_mix mix = {2, {l, s}, {0.4, 0.6}, 0};
    gp_dem_fill(sim, &reg, &mix, 150, 0, NULL, NULL);
    double v0[3] = {0, -0.2, 0};
    gp_dem_feed_add(sim, &reg, &mix, 2e-6, 100, v0, 0);
    struct gp_dem_freeze_rule fr = {1, 50, 0.004, 0.006, 0.02, 0.005, 0.002};
    gp_dem_freeze_set(sim, &fr);
    return sim;
}

static int same(const struct gp_dem *a, const struct gp_dem *b)
{
    size_t n = gp_dem_count(a);
    if (n != gp_dem_count(b)) return 0;
    return !memcmp(gp_dem_positions(a), gp_dem_positions(b), 3 * n * sizeof(double)) &&
           !memcmp(gp_dem_velocities(a), gp_dem_velocities(b), 3 * n * sizeof(double)) &&
           !memcmp(gp_dem_omegas(a), gp_dem_omegas(b), 3 * n * sizeof(double)) &&
           !memcmp(gp_dem_ids(a), gp_dem_ids(b), n * sizeof(uint32_t)) &&
           !memcmp(gp_dem_kinds(a), gp_dem_kinds(b), n);
}

static void roundtrip(int *gp_test_failed_, int integrator, int threads)
{
    char path[] = "/tmp/gp_dem_ck_XXXXXX";
    int fd = mkstemp(path);
    GP_ASSERT(fd >= 0);
    close(fd);
    struct gp_dem *A = build(integrator, threads), *B = build(integrator, threads);
    GP_ASSERT_EQ_INT(gp_dem_run(A, 1600, NULL, 0, NULL), 0);
    GP_ASSERT_EQ_INT(gp_dem_run(B, 800, NULL, 0, NULL), 0);
    GP_ASSERT_EQ_INT(gp_dem_checkpoint_write(B, path), 0);
    gp_dem_destroy(B);
    int rc;
    struct gp_dem *C = gp_dem_checkpoint_read(path, -1, &rc);
    GP_ASSERT_MSG(C != NULL, "checkpoint read failed: %s", gp_dem_strerror(rc));
    GP_ASSERT_EQ_INT(gp_dem_run(C, 800, NULL, 0, NULL), 0);
    GP_ASSERT(gp_dem_count(A) > 860); /* 704 drum + 150 filled + fed particles */
    GP_ASSERT(gp_dem_feed_inserted(A, 0) > 0);
    GP_ASSERT(same(A, C));
    GP_ASSERT_EQ_INT(gp_dem_step_count(C), 1600);
    /* a truncated file is refused */
    FILE *fp = fopen(path, "r+b");
    GP_ASSERT(fp != NULL);
    fseek(fp, 0, SEEK_END);
    long len = ftell(fp);
    fclose(fp);
    GP_ASSERT_EQ_INT(truncate(path, len / 2), 0);
    GP_ASSERT(gp_dem_checkpoint_read(path, -1, &rc) == NULL);
    GP_ASSERT_EQ_INT(rc, GP_DEM_EFORMAT);
    unlink(path);
    gp_dem_destroy(A);
    gp_dem_destroy(C);
}

GP_TEST(checkpoint_euler_1thread)
{
    roundtrip(gp_test_failed_, GP_DEM_SYMPLECTIC_EULER, 1);
}

GP_TEST(checkpoint_verlet_2threads)
{
    roundtrip(gp_test_failed_, GP_DEM_VELOCITY_VERLET, 2);
}

GP_TEST(rerun_identical_2threads)
{
    /* two identical runs with 2 threads are bitwise equal */
    struct gp_dem *A = build(GP_DEM_SYMPLECTIC_EULER, 2), *B = build(GP_DEM_SYMPLECTIC_EULER, 2);
    gp_dem_run(A, 1000, NULL, 0, NULL);
    gp_dem_run(B, 1000, NULL, 0, NULL);
    GP_ASSERT(same(A, B));
    gp_dem_destroy(A);
    gp_dem_destroy(B);
}

GP_TEST_MAIN(checkpoint_euler_1thread, checkpoint_verlet_2threads, rerun_identical_2threads)
