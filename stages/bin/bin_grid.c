/*
 * bin_grid.c: the Eulerian accumulator of the `bin` stage (species volume, volume-weighted
 * velocities and sample counts per cell, centre-in-bin or volume overlap) and the derived fields:
 * concentration, solid fraction, velocities, shear rate, segregation velocity and flux, the
 * selection rules and the flux samples (SCIENCE.md §1, §2.3).
 */
#include "bin_int.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int bin_grid_init(struct bin_grid *g, size_t nx, size_t nz, double x0, double z0, double dx,
                  double dz, double cell_volume, int overlap)
{
    memset(g, 0, sizeof *g);
    g->nx = nx, g->nz = nz, g->x0 = x0, g->z0 = z0, g->dx = dx, g->dz = dz;
    g->cell_volume = cell_volume;
    g->overlap = overlap;
    size_t n = 2 * nx * nz;
    g->count = calloc(n, sizeof *g->count);
    g->vol = calloc(n, sizeof *g->vol);
    g->vvx = calloc(n, sizeof *g->vvx);
    g->vvz = calloc(n, sizeof *g->vvz);
    if (!g->count || !g->vol || !g->vvx || !g->vvz) {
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
    size_t off = (size_t)species * g->nx * g->nz;
    double V = M_PI * d * d * d / 6;
    if (ic >= 0 && jc >= 0 && ic < (long)g->nx && jc < (long)g->nz)
        g->count[off + (size_t)jc * g->nx + (size_t)ic]++;
    if (!g->overlap) {
        if (ic < 0 || jc < 0 || ic >= (long)g->nx || jc >= (long)g->nz) return;
        size_t k = off + (size_t)jc * g->nx + (size_t)ic;
        g->vol[k] += V, g->vvx[k] += V * vx, g->vvz[k] += V * vz;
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
            size_t k = off + (size_t)j * g->nx + (size_t)i;
            g->vol[k] += f * V, g->vvx[k] += f * V * vx, g->vvz[k] += f * V * vz;
        }
    }
}

void bin_fields_release(struct bin_fields *f)
{
    free(f->volume);
    free(f->solid_fraction);
    free(f->c);
    free(f->u);
    free(f->shear);
    free(f->w_species);
    free(f->w);
    free(f->flux);
    free(f->selected);
    free(f->s_c);
    free(f->s_phi);
    free(f->s_x);
    free(f->s_z);
    free(f->s_shear);
    free(f->s_species);
    memset(f, 0, sizeof *f);
}

/* Heap: per column, surface speed u_s = max u over dense cells; delta = depth below the top of
 * the flowing layer where u falls to frac u_s (linear interpolation); k from a least-squares fit
 * of ln u against z over the layer, k = slope * delta. Means over the columns in the kept x range.
 */
static void layer_measure(const struct bin_grid *g, const struct bin_cfg *cfg,
                          const struct bin_fields *f, double xlo, double xhi, double *delta,
                          double *kk)
{
    double sd = 0, sk = 0;
    int nd = 0, nk = 0;
    for (size_t i = 0; i < g->nx; i++) {
        double x = g->x0 + (i + 0.5) * g->dx;
        if (x < xlo || x > xhi) continue;
        long jm = -1;
        double us = 0;
        for (size_t j = 0; j < g->nz; j++) {
            size_t c = j * g->nx + i;
            if (f->solid_fraction[c] > cfg->phi_min && isfinite(f->u[c]) && f->u[c] > us)
                us = f->u[c], jm = (long)j;
        }
        if (jm < 0 || us <= 0) continue;
        double zt = g->z0 + (jm + 0.5) * g->dz, zb = NAN;
        double sx = 0, sy = 0, sxx = 0, sxy = 0;
        int m = 0;
        for (long j = jm; j >= 0; j--) {
            double u = f->u[(size_t)j * g->nx + i], z = g->z0 + (j + 0.5) * g->dz;
            if (!(u > cfg->layer_u_frac * us)) {
                double ua = f->u[(size_t)(j + 1) * g->nx + i];
                double t = isfinite(u) ? (ua - cfg->layer_u_frac * us) / (ua - u) : 0.5;
                zb = z + g->dz * (1 - t);
                break;
            }
            sx += z, sy += log(u), sxx += z * z, sxy += z * log(u), m++;
        }
        if (!isfinite(zb)) continue;
        /* the surface sits half a cell above the top cell centre */
        double d = zt + 0.5 * g->dz - zb;
        sd += d, nd++;
        if (m >= 3) {
            double s = (m * sxy - sx * sy) / (m * sxx - sx * sx);
            if (isfinite(s) && s > 0) sk += s * d, nk++;
        }
    }
    *delta = nd ? sd / nd : NAN;
    *kk = nk ? sk / nk : NAN;
}

int bin_fields_derive(const struct bin_grid *g, const struct bin_cfg *cfg, int tumbler, double L,
                      double r0, double d_s, struct bin_fields *f)
{
    memset(f, 0, sizeof *f);
    size_t nc = g->nx * g->nz, nx = g->nx;
    f->volume = calloc(2 * nc, sizeof(double));
    f->solid_fraction = calloc(nc, sizeof(double));
    f->c = calloc(nc, sizeof(double));
    f->u = calloc(nc, sizeof(double));
    f->shear = calloc(nc, sizeof(double));
    f->w_species = calloc(2 * nc, sizeof(double));
    f->w = calloc(2 * nc, sizeof(double));
    f->flux = calloc(2 * nc, sizeof(double));
    f->selected = calloc(nc, 1);
    f->s_c = calloc(2 * nc + 1, sizeof(double));
    f->s_phi = calloc(2 * nc + 1, sizeof(double));
    f->s_x = calloc(2 * nc + 1, sizeof(double));
    f->s_z = calloc(2 * nc + 1, sizeof(double));
    f->s_shear = calloc(2 * nc + 1, sizeof(double));
    f->s_species = calloc(2 * nc + 1, sizeof(int));
    if (!f->volume || !f->solid_fraction || !f->c || !f->u || !f->shear || !f->w_species || !f->w ||
        !f->flux || !f->selected || !f->s_c || !f->s_phi || !f->s_x || !f->s_z || !f->s_shear ||
        !f->s_species) {
        bin_fields_release(f);
        return -1;
    }
    double nf = g->nframes ? (double)g->nframes : 1.0;
    for (size_t k = 0; k < nc; k++) {
        double V0 = g->vol[k], V1 = g->vol[nc + k], V = V0 + V1;
        f->volume[k] = V0 / (nf * g->cell_volume);
        f->volume[nc + k] = V1 / (nf * g->cell_volume);
        f->solid_fraction[k] = V / (nf * g->cell_volume);
        if (V <= 0) {
            f->c[k] = f->u[k] = NAN;
            for (int s = 0; s < 2; s++)
                f->w_species[s * nc + k] = f->w[s * nc + k] = f->flux[s * nc + k] = NAN;
            continue;
        }
        double c = V0 / V;
        f->c[k] = c;
        f->u[k] = (g->vvx[k] + g->vvx[nc + k]) / V;
        double wl = V0 > 0 ? g->vvz[k] / V0 : NAN, ws = V1 > 0 ? g->vvz[nc + k] / V1 : NAN;
        double wmix = (g->vvz[k] + g->vvz[nc + k]) / V; /* = c w_l + (1 - c) w_s */
        f->w_species[k] = wl, f->w_species[nc + k] = ws;
        f->w[k] = wl - wmix, f->w[nc + k] = ws - wmix;
        f->flux[k] = (wl - wmix) * c, f->flux[nc + k] = (ws - wmix) * (1 - c);
    }
    /* shear rate du/dz: central differences, one-sided next to empty cells and the grid edge */
    for (size_t j = 0; j < g->nz; j++)
        for (size_t i = 0; i < nx; i++) {
            size_t k = j * nx + i;
            double up = j + 1 < g->nz ? f->u[k + nx] : NAN, dn = j > 0 ? f->u[k - nx] : NAN;
            if (isfinite(up) && isfinite(dn))
                f->shear[k] = (up - dn) / (2 * g->dz);
            else if (isfinite(up) && isfinite(f->u[k]))
                f->shear[k] = (up - f->u[k]) / g->dz;
            else if (isfinite(dn) && isfinite(f->u[k]))
                f->shear[k] = (f->u[k] - dn) / g->dz;
            else
                f->shear[k] = NAN;
        }
    double xlo = tumbler ? -r0 + cfg->end_margin : cfg->feed_margin;
    double xhi = tumbler ? r0 - cfg->end_margin : L - cfg->end_margin;
    f->delta = f->k = f->delta0 = NAN;
    if (!tumbler) layer_measure(g, cfg, f, xlo, xhi, &f->delta, &f->k);
    /* column maxima of |u| over dense cells (the flowing layer is where |u| >= frac max) */
    size_t ns = 0;
    for (size_t i = 0; i < nx; i++) {
        double x = g->x0 + (i + 0.5) * g->dx, umax = 0;
        if (x < xlo || x > xhi) continue;
        for (size_t j = 0; j < g->nz; j++) {
            size_t k = j * nx + i;
            if (f->solid_fraction[k] > cfg->phi_min && fabs(f->u[k]) > umax) umax = fabs(f->u[k]);
        }
        for (size_t j = 0; j < g->nz; j++) {
            size_t k = j * nx + i;
            double z = g->z0 + (j + 0.5) * g->dz;
            int64_t nl = g->count[k], nsm = g->count[nc + k];
            if (!(f->solid_fraction[k] > cfg->phi_min) || !(f->shear[k] > cfg->shear_min) ||
                !(fabs(f->u[k]) >= cfg->layer_u_frac * umax) || z > 0 || nl + nsm < cfg->min_count)
                continue;
            f->selected[k] = 1;
            for (int s = 0; s < 2; s++) {
                if ((s == 0 ? nl : nsm) < cfg->min_count || !isfinite(f->flux[s * nc + k]))
                    continue;
                f->s_c[ns] = f->c[k];
                f->s_phi[ns] = f->flux[s * nc + k] / (f->shear[k] * d_s);
                f->s_x[ns] = x, f->s_z[ns] = z, f->s_shear[ns] = f->shear[k];
                f->s_species[ns] = s;
                ns++;
            }
        }
    }
    f->n_samples = ns;
    if (tumbler) {
        /* depth where u_x changes sign going down the column through x = 0 */
        size_t i = (size_t)floor((0 - g->x0) / g->dx);
        if (i < nx) {
            for (size_t j = g->nz; j-- > 1;) {
                double a = f->u[j * nx + i], b = f->u[(j - 1) * nx + i];
                if (isfinite(a) && isfinite(b) && a > 0 && b <= 0) {
                    double za = g->z0 + (j + 0.5) * g->dz, t = a / (a - b);
                    f->delta0 = -(za - t * g->dz);
                    break;
                }
            }
        }
    }
    return 0;
}
