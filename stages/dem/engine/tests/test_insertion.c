/*
 * test_insertion.c: insertion and freezing. A random fill of a cylinder region on a periodic
 * axis is overlap-free (periodic images included) with the requested count; a feed delivers the
 * requested solid-volume rate (within one particle volume) and species volume fraction (within
 * one large-particle volume); a feed moved with gp_dem_feed_region_set inserts only in its new
 * region, keeps its rate, rejects an invalid region unchanged and resumes from a checkpoint
 * bit for bit; the freezing rule freezes buried slow particles only and
 * the inverse rule unfreezes them once they are near the surface again; removal by region works;
 * removal by IDs (mobile and frozen particles, with one rebuild) refuses an unknown ID before
 * changing anything, counts a repeated ID once, and leaves the same state, step for step, as
 * removing the same particles by region.
 */
#include "gp_dem.h"
#include "gp_test.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static struct gp_dem *box_sim(int periodic_xy)
{
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.nthreads = 2;
    p.t_c = 1e-3; /* softer than the paper's 0.5 ms: half the steps */
    p.dt = 5e-5;
    p.box_lo[0] = p.box_lo[1] = 0, p.box_hi[0] = p.box_hi[1] = 0.03;
    p.box_lo[2] = -0.005, p.box_hi[2] = 0.08;
    p.periodic[0] = p.periodic[1] = periodic_xy;
    return gp_dem_create(&p, NULL);
}

GP_TEST(fill_overlap_free)
{
    struct gp_dem *sim = box_sim(1);
    int a = gp_dem_species_add(sim, 0.003, 2500), b = gp_dem_species_add(sim, 0.0015, 2500);
    /* cylinder about x (periodic) centred at y = 0.015, z = 0.02, radius 0.014: touches y walls */
    struct gp_dem_region reg = {GP_DEM_REGION_CYLINDER, {0, 0, 0}, {0.03, 0.03, 0.06}, 0,
                                {0.015, 0.02},          0.015};
    struct gp_dem_mix mix = {2, {a, b}, {0.5, 0.5}, 0};
    size_t placed = 0;
    GP_ASSERT_EQ_INT(gp_dem_fill(sim, &reg, &mix, 2000, 0, NULL, &placed), GP_DEM_OK);
    GP_ASSERT_EQ_INT(placed, 2000);
    size_t n = gp_dem_count(sim);
    const double *x = gp_dem_positions(sim), *r = gp_dem_radii(sim);
    double worst = 1;
    for (size_t i = 0; i < n; i++)
        for (size_t j = i + 1; j < n; j++) {
            double d2 = 0;
            for (int k = 0; k < 3; k++) {
                double d = x[3 * i + k] - x[3 * j + k];
                if (k < 2) d -= 0.03 * floor(d / 0.03 + 0.5);
                d2 += d * d;
            }
            double g = sqrt(d2) / (r[i] + r[j]);
            if (g < worst) worst = g;
        }
    GP_ASSERT(worst >= 1.0);
    gp_dem_destroy(sim);
}

GP_TEST(feed_rate_and_fraction)
{
    struct gp_dem *sim = box_sim(1);
    int a = gp_dem_species_add(sim, 0.003, 4000), b = gp_dem_species_add(sim, 0.0015, 1000);
    double pt[3] = {0, 0, 0}, nz[3] = {0, 0, 1};
    gp_dem_plane_add(sim, pt, nz, 0.4, NULL);
    struct gp_dem_region reg = {GP_DEM_REGION_BOX, {0, 0, 0.05}, {0.03, 0.03, 0.06}, 0, {0, 0}, 0};
    struct gp_dem_mix mix = {2, {a, b}, {0.3, 0.7}, 0};
    const double rate = 2e-6; /* m^3/s of solid */
    double v0[3] = {0, 0, -0.5};
    GP_ASSERT_EQ_INT(gp_dem_feed_add(sim, &reg, &mix, rate, 100, v0, 0), 0);
    gp_dem_run(sim, 6000, NULL, 0, NULL); /* 0.3 s */
    size_t n = gp_dem_count(sim);
    const uint8_t *sp = gp_dem_species_ids(sim);
    double vl = 0, vs = 0;
    for (size_t i = 0; i < n; i++) {
        double d = gp_dem_species_diameter(sim, sp[i]);
        *(sp[i] == a ? &vl : &vs) += M_PI / 6 * d * d * d;
    }
    double want = rate * 6000 * 5e-5, vmax = M_PI / 6 * 27e-9;
    printf("feed: %zu particles, volume %.4g of %.4g, large fraction %.4f\n", n, vl + vs, want,
           vl / (vl + vs));
    GP_ASSERT_EQ_INT(gp_dem_feed_inserted(sim, 0), (long)n);
    GP_ASSERT(vl + vs <= want + 1e-18 && vl + vs > want - vmax);
    GP_ASSERT_ABS(vl, 0.3 * (vl + vs), vmax);
    gp_dem_destroy(sim);
}

/* Positions of the particles with ID >= id0 all lie in the box [lo, hi] (centres). */
static int ids_inside(const struct gp_dem *sim, uint32_t id0, const double lo[3],
                      const double hi[3])
{
    const double *x = gp_dem_positions(sim);
    const uint32_t *id = gp_dem_ids(sim);
    int ok = 1;
    for (size_t i = 0; i < gp_dem_count(sim); i++)
        for (int k = 0; k < 3 && id[i] >= id0; k++)
            ok &= x[3 * i + k] >= lo[k] && x[3 * i + k] <= hi[k];
    return ok;
}

GP_TEST(feed_region_moves)
{
    struct gp_dem *sim = box_sim(1);
    int a = gp_dem_species_add(sim, 0.002, 2500);
    struct gp_dem_region r1 = {GP_DEM_REGION_BOX, {0, 0, 0.06}, {0.03, 0.03, 0.07}, 0, {0, 0}, 0};
    struct gp_dem_region r2 = {GP_DEM_REGION_BOX, {0, 0, 0.01}, {0.03, 0.03, 0.02}, 0, {0, 0}, 0};
    struct gp_dem_mix mix = {1, {a}, {1}, 0};
    const double rate = 1e-6;
    GP_ASSERT_EQ_INT(gp_dem_feed_add(sim, &r1, &mix, rate, 100, NULL, 0), 0);
    gp_dem_run(sim, 1000, NULL, 0, NULL); /* 10 insertions at z 6-7 cm, falling (no floor) */
    long n1 = gp_dem_feed_inserted(sim, 0);
    GP_ASSERT(n1 > 0);
    struct gp_dem_region bad = r2;
    bad.hi[2] = bad.lo[2];
    GP_ASSERT_EQ_INT(gp_dem_feed_region_set(sim, 0, &bad), GP_DEM_EINVAL);
    GP_ASSERT_EQ_INT(gp_dem_feed_region_set(sim, 3, &r2), GP_DEM_EINVAL);
    GP_ASSERT_EQ_INT(gp_dem_feed_region_set(sim, 0, &r2), GP_DEM_OK);
    /* one insertion step (step 1100): every new particle is in r2 */
    gp_dem_run(sim, 100, NULL, 0, NULL);
    long n2 = gp_dem_feed_inserted(sim, 0);
    GP_ASSERT(n2 > n1);
    double lo[3] = {0, 0, 0.01}, hi[3] = {0.03, 0.03, 0.02};
    GP_ASSERT(ids_inside(sim, (uint32_t)n1, lo, hi));
    /* the rate is kept: 11 insertions of rate*100*dt, within one particle volume */
    double vp = M_PI / 6 * 8e-9, want = rate * 1100 * 5e-5;
    GP_ASSERT_ABS((double)n2 * vp, want, vp);
    /* checkpoint, continue, and compare with a resumed copy */
    const char *ck = "test_insertion_feed.ckpt";
    GP_ASSERT_EQ_INT(gp_dem_checkpoint_write(sim, ck), GP_DEM_OK);
    struct gp_dem *b = gp_dem_checkpoint_read(ck, 1, NULL);
    GP_ASSERT(b != NULL);
    gp_dem_run(sim, 400, NULL, 0, NULL);
    gp_dem_run(b, 400, NULL, 0, NULL);
    GP_ASSERT_EQ_INT(gp_dem_feed_inserted(b, 0), gp_dem_feed_inserted(sim, 0));
    GP_ASSERT_EQ_INT(gp_dem_count(b), gp_dem_count(sim));
    GP_ASSERT(memcmp(gp_dem_positions(b), gp_dem_positions(sim),
                     3 * gp_dem_count(sim) * sizeof(double)) == 0);
    remove(ck);
    gp_dem_destroy(b);
    gp_dem_destroy(sim);
}

/* A bed of 2 mm particles settled for `steps` steps on a frictional floor (periodic in x, y). */
static struct gp_dem *settled_bed(uint64_t steps)
{
    struct gp_dem *sim = box_sim(1);
    int a = gp_dem_species_add(sim, 0.002, 2500);
    double pt[3] = {0, 0, 0}, nz[3] = {0, 0, 1};
    gp_dem_plane_add(sim, pt, nz, 0.4, NULL);
    struct gp_dem_region reg = {GP_DEM_REGION_BOX, {0, 0, 0}, {0.03, 0.03, 0.03}, 0, {0, 0}, 0};
    struct gp_dem_mix mix = {1, {a}, {1}, 0};
    gp_dem_fill(sim, &reg, &mix, 0, 0.3, NULL, NULL);
    gp_dem_run(sim, steps, NULL, 0, NULL);
    return sim;
}

GP_TEST(freeze_and_unfreeze)
{
    struct gp_dem *sim = settled_bed(6000); /* bed ~ 15 mm deep */
    struct gp_dem_freeze_rule fr = {1, 50, 0.004, 0.006, 0.01, 0.02, 0.003};
    GP_ASSERT_EQ_INT(gp_dem_freeze_set(sim, &fr), 0);
    gp_dem_run(sim, 1000, NULL, 0, NULL);
    size_t n = gp_dem_count(sim), nf = gp_dem_count_kind(sim, GP_DEM_FROZEN);
    const double *x = gp_dem_positions(sim);
    const uint8_t *kd = gp_dem_kinds(sim);
    double top = 0, zf_max = 0;
    for (size_t i = 0; i < n; i++) {
        if (x[3 * i + 2] > top) top = x[3 * i + 2];
        if (kd[i] == GP_DEM_FROZEN && x[3 * i + 2] > zf_max) zf_max = x[3 * i + 2];
    }
    printf("freeze: %zu of %zu frozen, top %.4f, highest frozen %.4f\n", nf, n, top, zf_max);
    GP_ASSERT(nf > n / 4);
    GP_ASSERT(zf_max < top - 0.004);
    /* remove the upper part: formerly deep frozen particles are now shallow and unfreeze */
    struct gp_dem_region cut = {GP_DEM_REGION_BOX, {0, 0, 0.007}, {0.03, 0.03, 0.08}, 0, {0, 0}, 0};
    long removed = gp_dem_remove_in(sim, &cut);
    GP_ASSERT(removed > 0);
    size_t nf_cut = gp_dem_count_kind(sim, GP_DEM_FROZEN);
    gp_dem_run(sim, 100, NULL, 0, NULL);
    size_t nf2 = gp_dem_count_kind(sim, GP_DEM_FROZEN);
    printf("after cut: removed %ld, frozen %zu -> %zu\n", removed, nf_cut, nf2);
    GP_ASSERT(nf2 < nf_cut);
    gp_dem_destroy(sim);
}

GP_TEST(remove_by_ids)
{
    struct gp_dem *a = settled_bed(3000), *b = settled_bed(3000); /* remove z > 8 mm */
    struct gp_dem_region cut = {GP_DEM_REGION_BOX, {0, 0, 0.008}, {0.03, 0.03, 0.08}, 0, {0, 0}, 0};
    size_t n = gp_dem_count(b), m = 0;
    uint32_t *ids = malloc((n + 2) * sizeof *ids);
    GP_ASSERT(ids != NULL);
    const double *x = gp_dem_positions(b);
    for (size_t i = 0; i < n; i++)
        if (x[3 * i + 2] >= 0.008) ids[m++] = gp_dem_ids(b)[i];
    GP_ASSERT(m > 10 && m < n);
    /* one of them frozen: removal by IDs takes frozen particles too (by region only mobile) */
    GP_ASSERT_EQ_INT(gp_dem_particle_kind_set(b, ids[0], GP_DEM_FROZEN), 0);
    GP_ASSERT_EQ_INT(gp_dem_particle_kind_set(a, ids[0], GP_DEM_FROZEN), 0);
    GP_ASSERT_EQ_INT(gp_dem_particle_kind_set(a, ids[0], GP_DEM_MOBILE), 0);
    ids[m] = 4000000000u; /* unknown: refused, nothing removed */
    GP_ASSERT_EQ_INT((int)gp_dem_remove_ids(b, ids, m + 1), GP_DEM_EINVAL);
    GP_ASSERT_EQ_INT((int)gp_dem_count(b), (int)n);
    printf("remove_ids: unknown id refused: %s\n", gp_dem_errmsg(b));
    ids[m] = ids[1]; /* repeated: counted once */
    GP_ASSERT_EQ_INT((int)gp_dem_remove_ids(b, ids, m + 1), (int)m);
    GP_ASSERT_EQ_INT((int)gp_dem_remove_in(a, &cut), (int)m);
    GP_ASSERT_EQ_INT((int)gp_dem_count(b), (int)(n - m));
    GP_ASSERT(gp_dem_index_of(b, ids[0]) < 0 && gp_dem_index_of(b, ids[1]) < 0);
    gp_dem_run(a, 200, NULL, 0, NULL);
    gp_dem_run(b, 200, NULL, 0, NULL);
    GP_ASSERT_EQ_INT((int)gp_dem_count(a), (int)gp_dem_count(b));
    GP_ASSERT(memcmp(gp_dem_positions(a), gp_dem_positions(b),
                     3 * gp_dem_count(a) * sizeof(double)) == 0);
    GP_ASSERT(memcmp(gp_dem_velocities(a), gp_dem_velocities(b),
                     3 * gp_dem_count(a) * sizeof(double)) == 0);
    printf("remove_ids: %zu of %zu removed; 200 steps later the same state as removal by region\n",
           m, n);
    free(ids);
    gp_dem_destroy(a);
    gp_dem_destroy(b);
}

GP_TEST_MAIN(fill_overlap_free, feed_rate_and_fraction, feed_region_moves, freeze_and_unfreeze,
             remove_by_ids)
