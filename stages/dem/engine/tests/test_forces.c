/*
 * test_forces.c: the engine's summed contact forces are the pair law's, and cancel exactly. A
 * cluster of 64 particles of two species (3 mm / 4000 kg m^-3 and 2 mm / 1000 kg m^-3, random
 * velocities and spins) on a lattice tighter than their diameters, so that most neighbours
 * overlap, takes one step (no gravity, no walls) with 1 and with 3 threads. Each particle's force
 * must equal the sum, in double precision, of gp_dem_contact_eval over its overlapping pairs (the
 * same law, one pair at a time): the engine sums in fixed point (engine_int.h, struct gp__fix),
 * whose unit is ~1e-16 N here. Tolerance: 1e-12 of the largest force (measured: 9e-16 N, 1.2e-14 of
 * it). The forces of all particles sum to exactly zero (each pair's two contributions are the
 * same integer with opposite signs; summed in floating point they would not), and the two thread
 * counts give the same bits. Torques: rolling friction between two pressed spheres spinning
 * opposite ways (no slip at the contact, so the rolling torque is the only one) must be
 * -mu_r |F_n| r_eff along the relative spin on one and its opposite on the other, read from the
 * spins' change over one step. Tolerance: 1e-9 relative (the read-back loses ~1e-14).
 */
#include "gp_dem.h"
#include "gp_test.h"

#include <math.h>
#include <string.h>

#define NP 64

struct state {
    double x[NP][3], v[NP][3], w[NP][3], r[NP], m[NP];
    uint32_t id[NP];
};

/* 4 x 4 x 4 lattice at 2.3 mm, jittered; species alternate. */
static struct gp_dem *cluster(int threads, struct state *s)
{
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.gravity[2] = 0;
    p.nthreads = threads;
    for (int k = 0; k < 3; k++) p.box_lo[k] = -0.05, p.box_hi[k] = 0.05;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    const int sp[2] = {gp_dem_species_add(sim, 0.003, 4000), gp_dem_species_add(sim, 0.002, 1000)};
    uint64_t seed = 12345;
    for (int q = 0; q < NP; q++) {
        double u[9];
        for (int k = 0; k < 9; k++) { /* a 64-bit LCG: the same numbers on every platform */
            seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
            u[k] = (double)(seed >> 11) * 0x1p-53 - 0.5;
        }
        const int c[3] = {q % 4, (q / 4) % 4, q / 16}, s1 = (c[0] + c[1] + c[2]) % 2;
        for (int k = 0; k < 3; k++) {
            s->x[q][k] = 0.0023 * c[k] + 2e-4 * u[k];
            s->v[q][k] = 0.2 * u[3 + k];
            s->w[q][k] = 100 * u[6 + k];
        }
        const double d = gp_dem_species_diameter(sim, sp[s1]);
        s->r[q] = 0.5 * d;
        s->m[q] = gp_dem_species_density(sim, sp[s1]) * M_PI / 6 * d * d * d;
        gp_dem_particle_add(sim, sp[s1], s->x[q], s->v[q], &s->id[q]);
    }
    for (int q = 0; q < NP; q++) gp_dem_particle_state_set(sim, s->id[q], NULL, NULL, s->w[q]);
    return sim;
}

GP_TEST(summed_forces_are_the_pair_law)
{
    double f1[NP][3];
    for (int pass = 0; pass < 2; pass++) {
        struct state s;
        struct gp_dem *sim = cluster(pass ? 3 : 1, &s);
        GP_ASSERT_EQ_INT(gp_dem_step(sim), GP_DEM_OK);
        double ref[NP][3] = {{0}};
        int pairs = 0;
        for (int a = 0; a < NP; a++)
            for (int b = a + 1; b < NP; b++) {
                double fa[3], ta[3], tb[3];
                gp_dem_contact_eval(sim, s.x[a], s.v[a], s.w[a], s.r[a], s.m[a], s.x[b], s.v[b],
                                    s.w[b], s.r[b], s.m[b], fa, ta, tb);
                pairs += fa[0] != 0 || fa[1] != 0 || fa[2] != 0;
                for (int k = 0; k < 3; k++) {
                    ref[a][k] += fa[k];
                    ref[b][k] -= fa[k];
                }
            }
        GP_ASSERT(pairs > 100); /* most lattice neighbours overlap */
        const double *f = gp_dem_forces(sim);
        double fmax = 0, err = 0, sum[3] = {0, 0, 0};
        for (int q = 0; q < NP; q++) {
            const long i = gp_dem_index_of(sim, s.id[q]);
            GP_ASSERT(i >= 0);
            for (int k = 0; k < 3; k++) {
                const double fq = f[3 * i + k];
                fmax = fmax > fabs(ref[q][k]) ? fmax : fabs(ref[q][k]);
                err = err > fabs(fq - ref[q][k]) ? err : fabs(fq - ref[q][k]);
                sum[k] += fq;
                if (pass == 0)
                    f1[q][k] = fq;
                else
                    GP_ASSERT(memcmp(&fq, &f1[q][k], sizeof fq) == 0);
            }
        }
        printf("%d thread(s): %d touching pairs, largest force %.3g N, largest difference to the "
               "pair law %.3g N, sum of forces %g %g %g N\n",
               pass ? 3 : 1, pairs, fmax, err, sum[0], sum[1], sum[2]);
        GP_ASSERT(fmax > 0);
        GP_ASSERT(err <= 1e-12 * fmax);
        for (int k = 0; k < 3; k++) GP_ASSERT(sum[k] == 0.0);
        gp_dem_destroy(sim);
    }
}

GP_TEST(rolling_friction_torque)
{
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.gravity[2] = 0;
    p.nthreads = 1;
    p.mu_roll = 0.1;
    for (int k = 0; k < 3; k++) p.box_lo[k] = -0.05, p.box_hi[k] = 0.05;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    const double d = 0.002, r = 0.5 * d, rho = 2500, delta = 1e-5, spin = 10;
    const int s = gp_dem_species_add(sim, d, rho);
    const double xa[3] = {0, 0, 0}, xb[3] = {d - delta, 0, 0};
    const double wa[3] = {0, 0, spin}, wb[3] = {0, 0, -spin};
    uint32_t ia, ib;
    gp_dem_particle_add(sim, s, xa, NULL, &ia);
    gp_dem_particle_add(sim, s, xb, NULL, &ib);
    gp_dem_particle_state_set(sim, ia, NULL, NULL, wa);
    gp_dem_particle_state_set(sim, ib, NULL, NULL, wb);
    GP_ASSERT_EQ_INT(gp_dem_step(sim), GP_DEM_OK);
    const double m = rho * M_PI / 6 * d * d * d, I = 0.4 * m * r * r, meff = 0.5 * m;
    const double lne = log(p.e),
                 kn = (M_PI / p.t_c) * (M_PI / p.t_c) + (lne / p.t_c) * (lne / p.t_c);
    const double tr = p.mu_roll * meff * kn * delta * 0.5 * r; /* |torque|, r_eff = r / 2 */
    const double *w = gp_dem_omegas(sim);
    const long a = gp_dem_index_of(sim, ia), b = gp_dem_index_of(sim, ib);
    const double ta = (w[3 * a + 2] - spin) * I / p.dt, tb = (w[3 * b + 2] + spin) * I / p.dt;
    printf("rolling torques %.6g and %.6g N m, expected -/+ %.6g\n", ta, tb, tr);
    GP_ASSERT_REL(ta, -tr, 1e-9);
    GP_ASSERT_REL(tb, tr, 1e-9);
    for (int k = 0; k < 2; k++) { /* no torque about the other axes */
        GP_ASSERT(fabs(w[3 * a + k]) * I / p.dt < 1e-12 * tr);
        GP_ASSERT(fabs(w[3 * b + k]) * I / p.dt < 1e-12 * tr);
    }
    gp_dem_destroy(sim);
}

GP_TEST_MAIN(summed_forces_are_the_pair_law, rolling_friction_torque)
