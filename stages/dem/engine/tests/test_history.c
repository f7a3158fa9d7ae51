/*
 * test_history.c: tangential contact history survives neighbour-list rebuilds and the particle
 * reordering they do. A settled frictional bed (periodic x, y) is tilted by 20 degrees (above
 * nothing's friction angle: contacts carry tangential load and the bed creeps) and run twice from
 * the same checkpoint: once with the list's own rebuilds, once with a rebuild forced before every
 * step while a far frozen marker particle hops between two cells (which shifts the index of every
 * particle sorted between them; creeping particles that change cell also swap the order of
 * their pairs). The springs are carried over at each rebuild, so both runs give the same
 * positions. Measured when broken on purpose: springs dropped at rebuilds, 6e-4 m apart after
 * these 400 steps; not negated when a pair's order swaps, 1e-5 m. Tolerance: 1e-10 m per
 * particle (round-off: the runs sum some forces in different orders; measured 6e-17 m).
 */
#include "gp_dem.h"
#include "gp_test.h"
#include "tilted_bed.h"

#include <stdlib.h>
#include <unistd.h>

#define D 0.002
#define L (8 * D)

static const double marker_a[3] = {0.5 * D, 0.5 * D, 0.085},
                    marker_b[3] = {L - 0.5 * D, L - 0.5 * D, 0.085};

/* Positions by particle ID after `steps` steps from checkpoint ck (hop: force rebuilds). */
static double *run_from(const char *ck, int steps, int hop, uint32_t marker, size_t *n,
                        uint64_t *rebuilds)
{
    struct gp_dem *sim = gp_dem_checkpoint_read(ck, -1, NULL);
    if (!sim) return NULL;
    tilted_bed_tilt(sim);
    for (int s = 0; s < steps; s++) {
        if (hop) gp_dem_particle_state_set(sim, marker, s & 1 ? marker_b : marker_a, NULL, NULL);
        gp_dem_step(sim);
    }
    double *out = tilted_bed_positions(sim, n);
    struct gp_dem_stats st;
    gp_dem_stats_get(sim, &st);
    *rebuilds = st.rebuilds;
    gp_dem_destroy(sim);
    return out;
}

GP_TEST(history_survives_rebuilds)
{
    struct gp_dem_params p;
    tilted_bed_params(&p, L);
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    int s = gp_dem_species_add(sim, D, 2500);
    double pt[3] = {0, 0, 0}, nz[3] = {0, 0, 1};
    gp_dem_plane_add(sim, pt, nz, 0.5, NULL);
    uint32_t marker;
    GP_ASSERT_EQ_INT(gp_dem_particle_add(sim, s, marker_a, NULL, &marker), GP_DEM_OK);
    GP_ASSERT_EQ_INT(gp_dem_particle_kind_set(sim, marker, GP_DEM_FROZEN), GP_DEM_OK);
    struct gp_dem_region reg = {GP_DEM_REGION_BOX, {0, 0, 0}, {L, L, 0.03}, 0, {0, 0}, 0};
    struct gp_dem_mix mix = {1, {s}, {1}, 1};
    GP_ASSERT_EQ_INT(gp_dem_fill(sim, &reg, &mix, 0, 0.3, NULL, NULL), GP_DEM_OK);
    gp_dem_run(sim, 8000, NULL, 0, NULL); /* settle: 0.4 s */
    char ck[] = "/tmp/gp_dem_history_XXXXXX";
    GP_ASSERT_EQ_INT(tilted_bed_checkpoint(sim, ck), GP_DEM_OK);
    struct gp_dem_stats st0;
    gp_dem_stats_get(sim, &st0);
    gp_dem_destroy(sim);

    size_t na = 0, nb = 0;
    uint64_t ra = 0, rb = 0;
    const int steps = 400;
    double *xa = run_from(ck, steps, 0, marker, &na, &ra);
    double *xb = run_from(ck, steps, 1, marker, &nb, &rb);
    unlink(ck);
    GP_ASSERT(xa && xb);
    GP_ASSERT_EQ_INT(na, nb);
    const double dmax = tilted_bed_diff(xa, xb, na, L, (long)marker);
    printf("history: N=%zu, %zu contacts; rebuilds %llu (own) and %llu (forced) in %d steps; "
           "largest position difference %.3g m\n",
           na, st0.pair_contacts, (unsigned long long)(ra - st0.rebuilds),
           (unsigned long long)(rb - st0.rebuilds), steps, dmax);
    GP_ASSERT(rb - st0.rebuilds >= (uint64_t)steps);
    GP_ASSERT(ra - st0.rebuilds < (uint64_t)steps / 4);
    GP_ASSERT(dmax < 1e-10);
    free(xa);
    free(xb);
}

GP_TEST_MAIN(history_survives_rebuilds)
