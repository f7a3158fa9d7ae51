/*
 * order_bed.h: a small R_d = 1 heap between flat walls and the order measures of its deposit,
 * shared by test_spread (a small bed, asserting that ordering drops with the size spread) and the
 * gp_dem_order bench driver (bench/size-spread, the figures in docs/dem-stages.md).
 *
 * The bed: two species of one diameter d (3 mm) and densities 4000 and 1000 kg m^-3 (R_rho = 4),
 * fed at equal solid volume, each with size spread f (diameters uniform in d (1 +- f)), into a
 * bounded heap as the dem.heap stage builds it: a box of length Lx with flat frictional walls at
 * x = 0 and x = Lx (the feed wall and the endwall), at y = 0 and y = gap (the front and back
 * walls, 4 d apart in the paper's heap) and a flat floor at z = 0. The feed drops particles over
 * 0 <= x <= 4 d from above the final heap at a fixed solid-volume rate; they flow down the heap's
 * surface and deposit, as in the heap; then the heap settles.
 *
 * The measures, over the particles whose centres lie at least one d from the front and back walls
 * and the floor, 6 d from the feed wall, 2 d from the endwall and 1.5 d below the local free
 * surface (the highest particle top within 2 d along x): the "interior":
 *  - q6: the local bond-orientational order of Steinhardt, Nelson and Ronchetti (1983), per
 *    particle q6 = sqrt(4 pi / 13 sum_m |q6m|^2), q6m the mean of Y6m over the bonds to the
 *    neighbours within 1.2 (r_i + r_j), averaged over the interior (about 0.37 in a random close
 *    packing, 0.48 in hcp, 0.57 in fcc);
 *  - n12: the fraction of interior particles with 12 or more neighbours closer than 1.02 (r_i +
 *    r_j) (touching, to 2 % of a diameter: a close-packed crystal site);
 *  - phi: the solid fraction of the interior slab (exact sphere-slab volumes across the gap);
 *  - layering: the solid-fraction profile across the gap phi(y) (exact sphere slices, over the
 *    interior heights); its amplitude next to the front and back walls, (peak of phi within
 *    0.3..0.7 d of a wall - trough within 0.7..1.3 d) / mean phi over the gap, averaged over the
 *    two walls (a square- or triangle-packed wall layer gives a large peak at d/2).
 */
#ifndef GP_DEM_ORDER_BED_H
#define GP_DEM_ORDER_BED_H

#include "gp_dem.h"

#include <gsl/gsl_sf_legendre.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

struct order_bed_cfg {
    double d;         /* nominal diameter [m] */
    double f;         /* size spread of both species */
    double lx, gap;   /* box length along x (periodic) and wall gap along y, in units of d */
    double height;    /* bed height to deposit, in units of d (solid volume of a phi = 0.6 bed) */
    double t_settle;  /* settling time after the last particle is fed [s] */
    double fill_time; /* time over which the bed is fed [s] */
    uint64_t seed;
};

struct order_result {
    size_t n, n_interior;
    size_t n_wall;
    double q6, n12, phi, layering, q6_wall, mean_d, min_d, max_d, kinetic;
};

/* Build, feed and settle the bed on one thread. Returns the handle (caller destroys) or NULL. */
static inline struct gp_dem *order_bed_run(const struct order_bed_cfg *c)
{
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.nthreads = 1;
    p.seed = c->seed;
    const double d = c->d, Lx = c->lx * d, Ly = c->gap * d, H = c->height * d;
    p.box_lo[0] = 0, p.box_hi[0] = Lx;
    p.box_lo[1] = 0, p.box_hi[1] = Ly;
    p.box_lo[2] = -0.01, p.box_hi[2] = 2 * H + 12 * d;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    if (!sim) return NULL;
    const int a = gp_dem_species_add(sim, d, 4000), b = gp_dem_species_add(sim, d, 1000);
    if (a < 0 || b < 0 || gp_dem_species_spread_set(sim, a, c->f) ||
        gp_dem_species_spread_set(sim, b, c->f)) {
        gp_dem_destroy(sim);
        return NULL;
    }
    const double o[3] = {0, 0, 0}, nf[3] = {0, 0, 1}, nw[3] = {0, 1, 0}, nb[3] = {0, -1, 0};
    const double pb[3] = {0, Ly, 0}, ne[3] = {-1, 0, 0}, pe[3] = {Lx, 0, 0}, n0[3] = {1, 0, 0};
    gp_dem_plane_add(sim, o, nf, p.mu, NULL);
    gp_dem_plane_add(sim, o, nw, p.mu, NULL);
    gp_dem_plane_add(sim, pb, nb, p.mu, NULL);
    gp_dem_plane_add(sim, o, n0, p.mu, NULL);
    gp_dem_plane_add(sim, pe, ne, p.mu, NULL);
    const double vsolid = 0.6 * Lx * Ly * H;
    struct gp_dem_region reg = {
        GP_DEM_REGION_BOX, {0, 0, 2 * H + 4 * d}, {4 * d, Ly, 2 * H + 10 * d}, 0, {0, 0}, 0};
    struct gp_dem_mix mix = {2, {a, b}, {0.5, 0.5}, 0};
    const double v0[3] = {0, 0, 0};
    if (gp_dem_feed_add(sim, &reg, &mix, vsolid / c->fill_time, 40, v0, 0) < 0) {
        gp_dem_destroy(sim);
        return NULL;
    }
    const uint64_t nfill = (uint64_t)(c->fill_time / p.dt + 0.5);
    const uint64_t nset = (uint64_t)(c->t_settle / p.dt + 0.5);
    if (gp_dem_run(sim, nfill, NULL, 0, NULL) || gp_dem_feed_active_set(sim, 0, 0) ||
        gp_dem_run(sim, nset, NULL, 0, NULL)) {
        gp_dem_destroy(sim);
        return NULL;
    }
    return sim;
}

/* Exact volume of the part of a sphere (centre c, radius r) with lo <= coordinate <= hi. */
static inline double order_slab_volume(double c, double r, double lo, double hi)
{
    double a = lo - c, b = hi - c;
    a = a < -r ? -r : a > r ? r : a;
    b = b < -r ? -r : b > r ? r : b;
    if (b <= a) return 0;
    return M_PI * (r * r * (b - a) - (b * b * b - a * a * a) / 3.0);
}

/* The measures of the bed in sim (built by order_bed_run with cfg c). */
static inline void order_measure(const struct gp_dem *sim, const struct order_bed_cfg *c,
                                 struct order_result *out)
{
    memset(out, 0, sizeof *out);
    const size_t n = gp_dem_count(sim);
    const double *x = gp_dem_positions(sim), *r = gp_dem_radii(sim);
    const double d = c->d, Lx = c->lx * d, Ly = c->gap * d;
    struct gp_dem_stats st;
    gp_dem_stats_get(sim, &st);
    out->kinetic = st.kinetic;
    out->n = n;
    double sd = 0;
    enum { NC = 512 };
    double col[NC]; /* free-surface height per column of d along x */
    const int nc = (int)ceil(c->lx) < NC ? (int)ceil(c->lx) : NC;
    for (int k = 0; k < NC; k++) col[k] = 0;
    out->min_d = HUGE_VAL;
    for (size_t i = 0; i < n; i++) {
        int k = (int)floor(x[3 * i] / d);
        k = k < 0 ? 0 : k >= nc ? nc - 1 : k;
        if (x[3 * i + 2] + r[i] > col[k]) col[k] = x[3 * i + 2] + r[i];
        sd += 2 * r[i];
        if (2 * r[i] < out->min_d) out->min_d = 2 * r[i];
        if (2 * r[i] > out->max_d) out->max_d = 2 * r[i];
    }
    out->mean_d = n ? sd / (double)n : 0;
    const double zlo = d, xlo = 6 * d, xhi = Lx - 2 * d;
    /* neighbours by brute force */
    double q6s = 0, q6w = 0;
    size_t n12 = 0, ni = 0;
    double volume = 0;
    enum { NY = 200 };
    double prof[NY];
    memset(prof, 0, sizeof prof);
    double slab = 0, surf[NC]; /* x-z area of the interior; local surface per column */
    for (int k = 0; k < nc; k++) {
        const double x0 = k * d > xlo ? k * d : xlo, x1 = (k + 1) * d < xhi ? (k + 1) * d : xhi;
        double top = col[k];
        for (int q = k - 2; q <= k + 2; q++)
            if (q >= 0 && q < nc && col[q] > top) top = col[q];
        surf[k] = top;
        if (x1 > x0 && top - 1.5 * d > zlo) slab += (x1 - x0) * (top - 1.5 * d - zlo);
    }
    for (size_t i = 0; i < n; i++) {
        const double *xi = x + 3 * i;
        int kc = (int)floor(xi[0] / d);
        kc = kc < 0 ? 0 : kc >= nc ? nc - 1 : kc;
        const double zhi = surf[kc] - 1.5 * d;
        if (xi[0] < xlo || xi[0] > xhi) continue;
        if (xi[2] >= zlo && xi[2] <= zhi) {
            volume += order_slab_volume(xi[1], r[i], d, Ly - d);
            for (int k = 0; k < NY; k++) {
                const double y0 = Ly * k / NY, y1 = Ly * (k + 1) / NY;
                prof[k] += order_slab_volume(xi[1], r[i], y0, y1);
            }
        }
        if (xi[2] < zlo || xi[2] > zhi) continue;
        const int at_wall = xi[1] < 0.5 * d + 0.1 * r[i] || xi[1] > Ly - 0.5 * d - 0.1 * r[i];
        if (!at_wall && (xi[1] < d || xi[1] > Ly - d)) continue;
        double re[7] = {0}, im[7] = {0};
        int nb = 0, touch = 0;
        for (size_t j = 0; j < n; j++) {
            if (j == i) continue;
            double dx[3];
            for (int k = 0; k < 3; k++) dx[k] = x[3 * j + k] - xi[k];
            const double rr = sqrt(dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]);
            const double rs = r[i] + r[j];
            if (rr < 1.02 * rs) touch++;
            if (!(rr < 1.2 * rs) || rr == 0) continue;
            nb++;
            const double ct = dx[2] / rr, ph = atan2(dx[1], dx[0]);
            for (int m = 0; m <= 6; m++) {
                const double plm = gsl_sf_legendre_sphPlm(6, m, ct);
                re[m] += plm * cos(m * ph);
                im[m] += plm * sin(m * ph);
            }
        }
        double s = 0;
        if (nb) {
            s = (re[0] * re[0] + im[0] * im[0]) / ((double)nb * nb);
            for (int m = 1; m <= 6; m++)
                s += 2 * (re[m] * re[m] + im[m] * im[m]) / ((double)nb * nb);
        }
        if (at_wall) {
            out->n_wall++;
            q6w += sqrt(4 * M_PI / 13 * s);
            continue;
        }
        ni++;
        n12 += touch >= 12;
        q6s += sqrt(4 * M_PI / 13 * s);
    }
    out->q6_wall = out->n_wall ? q6w / (double)out->n_wall : NAN;
    out->n_interior = ni;
    out->q6 = ni ? q6s / (double)ni : NAN;
    out->n12 = ni ? (double)n12 / (double)ni : NAN;
    out->phi = volume / (slab * (Ly - 2 * d));
    double mean = 0;
    for (int k = 0; k < NY; k++) {
        prof[k] /= slab * Ly / NY;
        mean += prof[k] / NY;
    }
    double amp = 0;
    for (int w = 0; w < 2; w++) { /* front wall (y = 0), back wall (y = Ly), mirrored */
        double pk = 0, tr = HUGE_VAL;
        for (int k = 0; k < NY; k++) {
            const double yc = Ly * (k + 0.5) / NY, s = w ? Ly - yc : yc;
            const double v = prof[k];
            if (s >= 0.3 * d && s <= 0.7 * d && v > pk) pk = v;
            if (s >= 0.7 * d && s <= 1.3 * d && v < tr) tr = v;
        }
        amp += 0.5 * (pk - tr) / mean;
    }
    out->layering = amp;
}

#endif /* GP_DEM_ORDER_BED_H */
