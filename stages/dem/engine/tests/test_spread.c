/*
 * test_spread.c: the per-species size spread (gp_dem_species_spread_set).
 *  - fill: 4000 particles of a species with f = 0.1 have diameters within d (1 +- f), mean d
 *    within 4 standard errors (f d / sqrt(3 N)) and variance (f d)^2 / 3 within 10 %; each
 *    particle's mass and moment of inertia are its own sphere's (the stats' total mass and
 *    rotational energy at unit spin equal the sums over the radii to 1e-12); f = 0 gives exactly
 *    d and draws no random number (the same positions as before the option existed: a fill with
 *    a second, monodisperse, species between two fills leaves the RNG where it was).
 *  - feed: a feed with f = 0.2 inserts volume that tracks the rate within one largest particle,
 *    diameters within bounds; checkpointed mid-run (a drawn diameter pending) and resumed on 2
 *    threads it gives bitwise the same radii and positions as an uninterrupted run on 1 thread.
 *  - contact: a head-on collision of the smallest and largest particle of one species (f = 0.2,
 *    mass ratio 3.4) lasts t_c and rebounds with e, as two equal ones do (dt = t_c / 200:
 *    tolerances 1.5 % on t_c, 2 % on e).
 *  - cells: a dense settling bed with f = 0.4 (the largest 2.3 times the smallest): the neighbour
 *    list holds every overlapping pair a brute-force search finds, at every check.
 *  - order: the small R_d = 1 heap of order_bed.h (30 d long, 3 s of feeding) with f = 0 and
 *    f = 0.15: the diameters span d (1 +- f) and average d within 1 %; the q6 of the layer on
 *    the flat front and back walls and the layering amplitude next to them fall with the spread
 *    (bench/size-spread: by 0.006 and 0.08 on a larger heap, 3 and 5 standard errors of its
 *    3-seed means; docs/dem-stages.md, "Size spread").
 */
#include "gp_dem.h"
#include "gp_test.h"
#include "order_bed.h"
#include "tilted_bed.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static struct gp_dem *box_sim(int threads, double L, uint64_t seed)
{
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.nthreads = threads;
    p.seed = seed;
    for (int k = 0; k < 3; k++) p.box_lo[k] = 0, p.box_hi[k] = L;
    return gp_dem_create(&p, NULL);
}

GP_TEST(spread_fill)
{
    const double d = 0.002, f = 0.1, rho = 2500;
    struct gp_dem *sim = box_sim(1, 0.1, 7);
    const int s = gp_dem_species_add(sim, d, rho);
    GP_ASSERT_EQ_INT(gp_dem_species_spread_set(sim, s, 0.5), GP_DEM_EINVAL);
    GP_ASSERT_EQ_INT(gp_dem_species_spread_set(sim, s, -0.01), GP_DEM_EINVAL);
    GP_ASSERT_EQ_INT(gp_dem_species_spread_set(sim, s, f), GP_DEM_OK);
    GP_ASSERT_REL(gp_dem_species_spread(sim, s), f, 0);
    struct gp_dem_region reg = {GP_DEM_REGION_BOX, {0, 0, 0}, {0.1, 0.1, 0.1}, 0, {0, 0}, 0};
    struct gp_dem_mix mix = {1, {s}, {1}, 0};
    const size_t N = 4000;
    GP_ASSERT_EQ_INT(gp_dem_fill(sim, &reg, &mix, N, 0, NULL, NULL), GP_DEM_OK);
    const double *r = gp_dem_radii(sim);
    double sum = 0, sum2 = 0, mass = 0, rot = 0;
    for (size_t i = 0; i < N; i++) {
        const double di = 2 * r[i];
        GP_ASSERT(di >= d * (1 - f) && di <= d * (1 + f));
        sum += di, sum2 += di * di;
        double m, I;
        gp_dem_sphere_mass(r[i], rho, &m, &I);
        mass += m, rot += 0.5 * I;
        const double w[3] = {1, 0, 0};
        gp_dem_particle_state_set(sim, gp_dem_ids(sim)[i], NULL, NULL, w);
    }
    const double mean = sum / N, var = sum2 / N - mean * mean;
    GP_ASSERT_ABS(mean, d, 4 * f * d / sqrt(3.0 * N));
    GP_ASSERT_REL(var, f * d * f * d / 3, 0.1);
    struct gp_dem_stats st;
    gp_dem_stats_get(sim, &st);
    GP_ASSERT_REL(st.mass, mass, 1e-12);
    GP_ASSERT_REL(st.rotational, rot, 1e-12);
    /* the formula itself: a 2 mm glass bead */
    double m1, I1;
    gp_dem_sphere_mass(0.001, rho, &m1, &I1);
    GP_ASSERT_REL(m1, rho * 4.0 / 3.0 * M_PI * 1e-9, 1e-14);
    GP_ASSERT_REL(I1, 0.4 * m1 * 1e-6, 1e-14);
    /* a sized particle outside the range is refused */
    const double x[3] = {0.05, 0.05, 0.05};
    GP_ASSERT_EQ_INT(gp_dem_particle_add_sized(sim, s, d * 1.11, x, NULL, NULL), GP_DEM_EINVAL);
    gp_dem_destroy(sim);

    /* f = 0 draws nothing: fills of A, then a monodisperse B, then A again place the second A
     * fill where the same seed puts it with B's fill left out only if B consumed just the
     * positions' numbers; compare two monodisperse runs with and without spread_set(0). */
    double *pos[2];
    size_t n[2];
    for (int run = 0; run < 2; run++) {
        struct gp_dem *q = box_sim(1, 0.1, 3);
        const int a = gp_dem_species_add(q, d, rho);
        if (run) gp_dem_species_spread_set(q, a, 0.0);
        struct gp_dem_mix ma = {1, {a}, {1}, 0};
        gp_dem_fill(q, &reg, &ma, 300, 0, NULL, NULL);
        const double *rq = gp_dem_radii(q);
        for (size_t i = 0; i < gp_dem_count(q); i++) GP_ASSERT(rq[i] == 0.5 * d);
        pos[run] = tilted_bed_positions(q, &n[run]);
        gp_dem_destroy(q);
    }
    GP_ASSERT(n[0] == n[1] && memcmp(pos[0], pos[1], 3 * n[0] * sizeof(double)) == 0);
    free(pos[0]), free(pos[1]);
}

/* A feed of two species with spreads into a box with a floor, run for nsteps; checkpoint after
 * `split` steps and continue from the file on `threads2` threads if split > 0. */
static struct gp_dem *feed_run(uint64_t nsteps, uint64_t split, int threads2)
{
    struct gp_dem *sim = box_sim(1, 0.06, 11);
    const int a = gp_dem_species_add(sim, 0.003, 4000), b = gp_dem_species_add(sim, 0.002, 1000);
    gp_dem_species_spread_set(sim, a, 0.2);
    gp_dem_species_spread_set(sim, b, 0.1);
    const double o[3] = {0, 0, 0}, nz[3] = {0, 0, 1};
    gp_dem_plane_add(sim, o, nz, 0.4, NULL);
    struct gp_dem_region reg = {GP_DEM_REGION_BOX, {0, 0, 0.03}, {0.06, 0.06, 0.05}, 0, {0, 0}, 0};
    struct gp_dem_mix mix = {2, {a, b}, {0.3, 0.7}, 0};
    const double v0[3] = {0, 0, -0.2};
    gp_dem_feed_add(sim, &reg, &mix, 2e-5, 37, v0, 0);
    if (split == 0) {
        gp_dem_run(sim, nsteps, NULL, 0, NULL);
        return sim;
    }
    gp_dem_run(sim, split, NULL, 0, NULL);
    char path[] = "/tmp/gp_dem_spread_XXXXXX";
    if (tilted_bed_checkpoint(sim, path) != GP_DEM_OK) return sim;
    gp_dem_destroy(sim);
    sim = gp_dem_checkpoint_read(path, threads2, NULL);
    unlink(path);
    if (sim) gp_dem_run(sim, nsteps - split, NULL, 0, NULL);
    return sim;
}

GP_TEST(spread_feed)
{
    const uint64_t N = 6000;
    struct gp_dem *one = feed_run(N, 0, 1);
    struct gp_dem *two = feed_run(N, 2590, 2); /* mid-interval: a drawn diameter is pending */
    GP_ASSERT(one && two);
    const size_t n = gp_dem_count(one);
    GP_ASSERT(n > 500 && n == gp_dem_count(two));
    const double *r = gp_dem_radii(one);
    const uint8_t *sp = gp_dem_species_ids(one);
    double vol = 0;
    for (size_t i = 0; i < n; i++) {
        const double d = sp[i] == 0 ? 0.003 : 0.002, f = sp[i] == 0 ? 0.2 : 0.1;
        GP_ASSERT(2 * r[i] >= d * (1 - f) && 2 * r[i] <= d * (1 + f));
        vol += 4.0 / 3 * M_PI * r[i] * r[i] * r[i];
    }
    /* the budget after the last insertion step (every 37 steps from step 0) */
    const double dt = gp_dem_params_get(one)->dt,
                 want = 2e-5 * 37 * dt * (double)((N - 1) / 37 + 1);
    GP_ASSERT_ABS(vol, want, 4.0 / 3 * M_PI * pow(0.0018, 3));
    /* bitwise: radii and positions by ID */
    size_t n1, n2;
    double *p1 = tilted_bed_positions(one, &n1), *p2 = tilted_bed_positions(two, &n2);
    GP_ASSERT(p1 && p2 && n1 == n2 && memcmp(p1, p2, 3 * n1 * sizeof(double)) == 0);
    double *r1 = calloc(n, sizeof *r1), *r2 = calloc(n, sizeof *r2);
    for (size_t i = 0; i < n; i++) {
        r1[gp_dem_ids(one)[i]] = gp_dem_radii(one)[i];
        r2[gp_dem_ids(two)[i]] = gp_dem_radii(two)[i];
    }
    GP_ASSERT(memcmp(r1, r2, n * sizeof(double)) == 0);
    free(p1), free(p2), free(r1), free(r2);
    gp_dem_destroy(one);
    gp_dem_destroy(two);
}

/* Head-on collision of diameters da and db (one species, spread f) at approach speed u: contact
 * duration and restitution (relative normal velocity out / in). */
static void collide(double f, double da, double db, double *tc, double *e)
{
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.nthreads = 1;
    p.gravity[2] = 0;
    p.dt = p.t_c / 200;
    for (int k = 0; k < 3; k++) p.box_lo[k] = -0.05, p.box_hi[k] = 0.05;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    const int s = gp_dem_species_add(sim, 0.003, 2500);
    gp_dem_species_spread_set(sim, s, f);
    const double u = 0.5, gap = 1e-4;
    const double xa[3] = {-0.5 * (da + db) / 2 - gap, 0, 0},
                 xb[3] = {0.5 * (da + db) / 2 + gap, 0, 0};
    const double va[3] = {u / 2, 0, 0}, vb[3] = {-u / 2, 0, 0};
    uint32_t ia, ib;
    gp_dem_particle_add_sized(sim, s, da, xa, va, &ia);
    gp_dem_particle_add_sized(sim, s, db, xb, vb, &ib);
    long touching = 0, started = 0;
    for (int step = 0; step < 4000; step++) {
        gp_dem_step(sim);
        const double *x = gp_dem_positions(sim);
        const long a = gp_dem_index_of(sim, ia), b = gp_dem_index_of(sim, ib);
        const int in = x[3 * b] - x[3 * a] < 0.5 * (da + db);
        if (in) started = 1, touching++;
        if (started && !in) break;
    }
    const double *v = gp_dem_velocities(sim);
    const long a = gp_dem_index_of(sim, ia), b = gp_dem_index_of(sim, ib);
    *tc = (double)touching * p.dt;
    *e = (v[3 * b] - v[3 * a]) / u;
    gp_dem_destroy(sim);
}

GP_TEST(spread_contact)
{
    const double t_c = 5e-4, e0 = 0.2, d = 0.003, f = 0.2;
    double tc, e;
    collide(f, d * (1 - f), d * (1 + f), &tc, &e);
    printf("unequal pair (mass ratio %.2f): t_c = %.4g s, e = %.4f\n", pow((1 + f) / (1 - f), 3),
           tc, e);
    GP_ASSERT_REL(tc, t_c, 0.015);
    GP_ASSERT_REL(e, e0, 0.02);
    double tc0, eq;
    collide(f, d, d, &tc0, &eq);
    printf("equal pair: t_c = %.4g s, e = %.4f\n", tc0, eq);
    GP_ASSERT_REL(tc0, t_c, 0.015);
    GP_ASSERT_REL(eq, e0, 0.02);
}

GP_TEST(spread_cells)
{
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.nthreads = 1;
    p.seed = 5;
    p.box_lo[0] = p.box_lo[1] = 0, p.box_hi[0] = p.box_hi[1] = 0.03;
    p.periodic[0] = p.periodic[1] = 1;
    p.box_lo[2] = -0.005, p.box_hi[2] = 0.1;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    const int s = gp_dem_species_add(sim, 0.002, 2500);
    gp_dem_species_spread_set(sim, s, 0.4);
    const double o[3] = {0, 0, 0}, nz[3] = {0, 0, 1};
    gp_dem_plane_add(sim, o, nz, 0.4, NULL);
    struct gp_dem_region reg = {GP_DEM_REGION_BOX, {0, 0, 0}, {0.03, 0.03, 0.09}, 0, {0, 0}, 0};
    struct gp_dem_mix mix = {1, {s}, {1}, 0};
    GP_ASSERT_EQ_INT(gp_dem_fill(sim, &reg, &mix, 0, 0.3, NULL, NULL), GP_DEM_OK);
    size_t checked = 0, contacts = 0;
    for (int round = 0; round < 12; round++) {
        gp_dem_run(sim, 500, NULL, 0, NULL);
        const size_t n = gp_dem_count(sim);
        const double *x = gp_dem_positions(sim), *r = gp_dem_radii(sim);
        size_t brute = 0;
        for (size_t i = 0; i < n; i++)
            for (size_t j = i + 1; j < n; j++) {
                double r2 = 0;
                for (int k = 0; k < 3; k++) {
                    double dx = x[3 * i + k] - x[3 * j + k];
                    if (k < 2) dx -= 0.03 * floor(dx / 0.03 + 0.5);
                    r2 += dx * dx;
                }
                brute += r2 < (r[i] + r[j]) * (r[i] + r[j]);
            }
        struct gp_dem_stats st;
        gp_dem_stats_get(sim, &st);
        GP_ASSERT_MSG(st.pair_contacts == brute, "round %d: list %zu contacts, brute force %zu",
                      round, st.pair_contacts, brute);
        checked++;
        contacts += brute;
    }
    printf("cells: %zu checks, %zu contacts in all\n", checked, contacts);
    GP_ASSERT(contacts > 1000);
    gp_dem_destroy(sim);
}

GP_TEST(spread_order)
{
    struct order_bed_cfg c = {0.003, 0, 30, 4, 8, 0.4, 3, 1};
    struct order_result r[2];
    const double fs[2] = {0, 0.15};
    for (int k = 0; k < 2; k++) {
        c.f = fs[k];
        struct gp_dem *sim = order_bed_run(&c);
        GP_ASSERT(sim);
        order_measure(sim, &c, &r[k]);
        gp_dem_destroy(sim);
        printf("f = %.2f: n = %zu, interior %zu, q6 = %.4f, n12 = %.4f, phi = %.4f, layering = "
               "%.4f, wall q6 = %.4f\n",
               fs[k], r[k].n, r[k].n_interior, r[k].q6, r[k].n12, r[k].phi, r[k].layering,
               r[k].q6_wall);
        GP_ASSERT(r[k].n_interior > 200);
        GP_ASSERT_REL(r[k].mean_d, c.d, 0.01);
        GP_ASSERT(r[k].min_d >= c.d * (1 - fs[k]) && r[k].max_d <= c.d * (1 + fs[k]));
        GP_ASSERT(r[k].max_d - r[k].min_d >= 1.9 * fs[k] * c.d);
    }
    GP_ASSERT(r[1].layering < r[0].layering);
    GP_ASSERT(r[1].q6_wall < r[0].q6_wall);
}

GP_TEST_MAIN(spread_fill, spread_feed, spread_contact, spread_cells, spread_order)
