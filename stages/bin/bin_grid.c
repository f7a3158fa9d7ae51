/*
 * bin_grid.c: the Eulerian accumulator of the `bin` stage: species volume, volume-weighted
 * velocities and sample counts per cell and per time block, with the particle volume spread
 * centre-in-cell, by sphere-cell overlap, or by a Lucy or Gaussian coarse-graining kernel
 * (docs/numerics.md). The derived fields are gp_fields_derive (stages/lib/fields).
 */
#include "bin_int.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* most cells a kernel may cover along one axis (bin_run checks cg_width against it) */
#define BIN_CG_WMAX 512

int bin_grid_init(struct bin_grid *g, size_t nx, size_t nz, double x0, double z0, double dx,
                  double dz, double cell_volume, enum bin_spread spread, double cg_sigma,
                  size_t nblocks)
{
    memset(g, 0, sizeof *g);
    g->nx = nx, g->nz = nz, g->x0 = x0, g->z0 = z0, g->dx = dx, g->dz = dz;
    g->cell_volume = cell_volume;
    g->spread = spread, g->cg_sigma = cg_sigma;
    g->nblocks = nblocks ? nblocks : 1;
    size_t n = 2 * nx * nz, nb = g->nblocks * n;
    g->count = calloc(n, sizeof *g->count);
    g->vol = calloc(n, sizeof *g->vol);
    g->vvx = calloc(n, sizeof *g->vvx);
    g->vvz = calloc(n, sizeof *g->vvz);
    g->b_nframes = calloc(g->nblocks, sizeof *g->b_nframes);
    g->b_t0 = calloc(g->nblocks, sizeof *g->b_t0);
    g->b_t1 = calloc(g->nblocks, sizeof *g->b_t1);
    g->b_count = calloc(nb, sizeof *g->b_count);
    g->b_vol = calloc(nb, sizeof *g->b_vol);
    g->b_vvx = calloc(nb, sizeof *g->b_vvx);
    g->b_vvz = calloc(nb, sizeof *g->b_vvz);
    if (!g->count || !g->vol || !g->vvx || !g->vvz || !g->b_nframes || !g->b_t0 || !g->b_t1 ||
        !g->b_count || !g->b_vol || !g->b_vvx || !g->b_vvz) {
        bin_grid_release(g);
        return -1;
    }
    return 0;
}

void bin_grid_release(struct bin_grid *g)
{
    free(g->count);
    free(g->vol);
    free(g->vvx);
    free(g->vvz);
    free(g->b_nframes);
    free(g->b_t0);
    free(g->b_t1);
    free(g->b_count);
    free(g->b_vol);
    free(g->b_vvx);
    free(g->b_vvz);
    memset(g, 0, sizeof *g);
}

/* Fraction of a sphere of radius r (centre 0) with coordinate below t: cap volume / sphere. */
static double cap_below(double t, double r)
{
    if (t <= -r) return 0;
    if (t >= r) return 1;
    double h = r + t;
    return h * h * (3 * r - h) / (4 * r * r * r);
}

void bin_grid_add(struct bin_grid *g, int species, double d, double x, double z, double vx,
                  double vz)
{
    if (species < 0 || species > 1) return;
    double fi = (x - g->x0) / g->dx, fj = (z - g->z0) / g->dz;
    long ic = (long)floor(fi), jc = (long)floor(fj);
    size_t nc = g->nx * g->nz, off = g->block * 2 * nc + (size_t)species * nc;
    int64_t *count = g->b_count + off;
    double *vol = g->b_vol + off, *vvx = g->b_vvx + off, *vvz = g->b_vvz + off;
    double V = M_PI * d * d * d / 6;
    if (ic >= 0 && jc >= 0 && ic < (long)g->nx && jc < (long)g->nz)
        count[(size_t)jc * g->nx + (size_t)ic]++;
    if (g->spread == BIN_CENTRE) {
        if (ic < 0 || jc < 0 || ic >= (long)g->nx || jc >= (long)g->nz) return;
        size_t k = (size_t)jc * g->nx + (size_t)ic;
        vol[k] += V, vvx[k] += V * vx, vvz[k] += V * vz;
        return;
    }
    if (g->spread == BIN_LUCY || g->spread == BIN_GAUSS) {
        /* product kernel: exact cell integrals along x and z, so the weights over the grid sum
         * to 1 for a particle whose support lies inside it */
        enum gp_cg_kernel kk = g->spread == BIN_LUCY ? GP_CG_LUCY : GP_CG_GAUSS;
        double wx[BIN_CG_WMAX], wz[BIN_CG_WMAX];
        size_t ix, jz;
        size_t mx = gp_cg_weights(kk, g->cg_sigma, x, g->x0, g->dx, g->nx, &ix, wx, BIN_CG_WMAX);
        size_t mz = gp_cg_weights(kk, g->cg_sigma, z, g->z0, g->dz, g->nz, &jz, wz, BIN_CG_WMAX);
        for (size_t b = 0; b < mz; b++) {
            if (wz[b] <= 0) continue;
            for (size_t a = 0; a < mx; a++) {
                double f = wz[b] * wx[a];
                if (f <= 0) continue;
                size_t k = (jz + b) * g->nx + ix + a;
                vol[k] += f * V, vvx[k] += f * V * vx, vvz[k] += f * V * vz;
            }
        }
        return;
    }
    /* Separable overlap: the sphere's volume fraction between the x planes times that between
     * the z planes (exact whenever the sphere lies within one cell in x or in z). */
    double r = d / 2;
    long i0 = (long)floor((x - r - g->x0) / g->dx), i1 = (long)floor((x + r - g->x0) / g->dx);
    long j0 = (long)floor((z - r - g->z0) / g->dz), j1 = (long)floor((z + r - g->z0) / g->dz);
    for (long j = j0 > 0 ? j0 : 0; j <= j1 && j < (long)g->nz; j++) {
        double zl = g->z0 + j * g->dz - z;
        double fz = cap_below(zl + g->dz, r) - cap_below(zl, r);
        for (long i = i0 > 0 ? i0 : 0; i <= i1 && i < (long)g->nx; i++) {
            double xl = g->x0 + i * g->dx - x;
            double f = fz * (cap_below(xl + g->dx, r) - cap_below(xl, r));
            if (f <= 0) continue;
            size_t k = (size_t)j * g->nx + (size_t)i;
            vol[k] += f * V, vvx[k] += f * V * vx, vvz[k] += f * V * vz;
        }
    }
}

void bin_grid_frame_done(struct bin_grid *g, double time)
{
    size_t b = g->block;
    if (!g->b_nframes[b]) g->b_t0[b] = time;
    g->b_t1[b] = time;
    g->b_nframes[b]++;
    g->nframes++;
}

void bin_grid_finish(struct bin_grid *g)
{
    size_t n = 2 * g->nx * g->nz, nb = 0;
    for (size_t b = 0; b < g->nblocks; b++)
        if (g->b_nframes[b]) nb = b + 1;
    g->nblocks = nb;
    for (size_t k = 0; k < n; k++) {
        int64_t c = 0;
        double v = 0, vx = 0, vz = 0;
        for (size_t b = 0; b < nb; b++) {
            c += g->b_count[b * n + k];
            v += g->b_vol[b * n + k], vx += g->b_vvx[b * n + k], vz += g->b_vvz[b * n + k];
        }
        g->count[k] = c, g->vol[k] = v, g->vvx[k] = vx, g->vvz[k] = vz;
    }
}

struct gp_fields_accum bin_grid_accum(const struct bin_grid *g)
{
    struct gp_fields_accum a = {g->nx,    g->nz,  g->x0,          g->z0,
                                g->dx,    g->dz,  g->cell_volume, (double)g->nframes,
                                g->count, g->vol, g->vvx,         g->vvz};
    return a;
}

struct gp_fields_select bin_cfg_select(const struct bin_cfg *cfg)
{
    struct gp_fields_select s = {cfg->phi_min,     cfg->shear_min,  cfg->layer_u_frac,
                                 cfg->feed_margin, cfg->end_margin, cfg->min_count};
    return s;
}
