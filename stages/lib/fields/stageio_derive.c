/*
 * stageio_derive.c: the Eulerian fields derived from accumulated window sums (gp_fields_derive:
 * concentration, solid fraction, velocities, shear rate, segregation velocity and flux, the
 * selection rules and the flux samples), shared by `bin` (the whole window) and `fitflux` (its
 * time-block bootstrap replicates); and the 1-D coarse-graining kernels (gp_cg_*).
 */
#include "gp_stageio.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void gp_fields_derived_release(struct gp_fields_derived *f)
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
static void layer_measure(const struct gp_fields_accum *g, const struct gp_fields_select *cfg,
                          const struct gp_fields_derived *f, double xlo, double xhi, double *delta,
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

int gp_fields_derive(const struct gp_fields_accum *g, const struct gp_fields_select *cfg,
                     int tumbler, double L, double r0, double d_s, struct gp_fields_derived *f)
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
        gp_fields_derived_release(f);
        return -1;
    }
    double nf = g->nframes > 0 ? g->nframes : 1.0;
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

double gp_cg_support(enum gp_cg_kernel k, double sigma)
{
    return k == GP_CG_LUCY ? sqrt(10.5) * sigma : 3 * sigma;
}

double gp_cg_cdf(enum gp_cg_kernel k, double sigma, double s)
{
    double h = gp_cg_support(k, sigma);
    if (s <= -h) return 0;
    if (s >= h) return 1;
    if (k == GP_CG_LUCY) {
        /* int_0^u (1 + 3v)(1 - v)^3 dv = u - 2u^3 + 2u^4 - 3u^5/5, which is 2/5 at u = 1 */
        double u = fabs(s) / h, F = u - 2 * u * u * u + 2 * u * u * u * u - 0.6 * u * u * u * u * u;
        return s < 0 ? 0.5 - 1.25 * F : 0.5 + 1.25 * F;
    }
    double e3 = erf(3 / M_SQRT2);
    return 0.5 + 0.5 * erf(s / (sigma * M_SQRT2)) / e3;
}

size_t gp_cg_weights(enum gp_cg_kernel k, double sigma, double x, double x0, double dx, size_t n,
                     size_t *first, double *w, size_t wmax)
{
    double h = gp_cg_support(k, sigma);
    long i0 = (long)floor((x - h - x0) / dx), i1 = (long)floor((x + h - x0) / dx);
    if (i0 < 0) i0 = 0;
    if (i1 >= (long)n) i1 = (long)n - 1;
    *first = (size_t)(i0 > 0 ? i0 : 0);
    size_t m = 0;
    double lo = gp_cg_cdf(k, sigma, x0 + (double)i0 * dx - x);
    for (long i = i0; i <= i1 && m < wmax; i++) {
        double hi = gp_cg_cdf(k, sigma, x0 + (double)(i + 1) * dx - x);
        w[m++] = hi - lo;
        lo = hi;
    }
    return m;
}
