/*
 * fitflux_sigma.c: the heap deposit statistic sigma_hat (docs/science.md §4) from a binned profile
 * or from deposited particles. Shared with the continuum stage so both compute it identically.
 * Hand-written: a few sums, nothing GSL offers directly with NaN-skipping.
 */
#include "fitflux_core.h"

#include <math.h>
#include <stdlib.h>

int gp_fitflux_sigma_profile(const double *c, size_t n, struct gp_fitflux_sigma *out)
{
    if (!c || !out) return GP_FITFLUX_EINVAL;
    size_t m = 0;
    double sum = 0.0, last = NAN;
    for (size_t k = 0; k < n; k++) {
        if (!isfinite(c[k])) continue;
        if (c[k] < 0.0 || c[k] > 1.0) return GP_FITFLUX_EINVAL;
        sum += c[k];
        last = c[k];
        m++;
    }
    if (m == 0) return GP_FITFLUX_ENODATA;
    double mean = sum / (double)m, corr = 0.0, ss = 0.0;
    /* one refinement pass so that a constant profile gives its value exactly (sigma_hat = 0) */
    for (size_t k = 0; k < n; k++)
        if (isfinite(c[k])) corr += c[k] - mean;
    mean += corr / (double)m;
    for (size_t k = 0; k < n; k++)
        if (isfinite(c[k])) ss += (c[k] - mean) * (c[k] - mean);
    double rms = sqrt(ss / (double)m);
    int sign = last > mean ? 1 : (last < mean ? -1 : 0);
    double norm = mean * (1.0 - mean);
    out->nbins_used = m;
    out->c_mean = mean;
    out->c_last = last;
    out->rms = rms;
    out->sign = sign;
    out->sigma_hat = norm > 0.0 ? sign * rms / norm : 0.0;
    out->sigma_hat_sqrt = norm > 0.0 ? sign * rms / sqrt(norm) : 0.0;
    return GP_FITFLUX_OK;
}

int gp_fitflux_deposit_bin(const double *x, const double *vol, const int *species, size_t n,
                           double L, size_t nbins, double *c_bin, double *vol_bin)
{
    if (!x || !c_bin || nbins == 0 || !(L > 0.0) || !isfinite(L)) return GP_FITFLUX_EINVAL;
    for (size_t k = 0; k < nbins; k++) {
        c_bin[k] = 0.0; /* holds V_l while accumulating */
    }
    /* total volume per bin: in vol_bin if given, else in a temporary array */
    double *vt = vol_bin ? vol_bin : malloc(nbins * sizeof *vt);
    if (!vt) return GP_FITFLUX_ENOMEM;
    for (size_t k = 0; k < nbins; k++) vt[k] = 0.0;
    for (size_t i = 0; i < n; i++) {
        double xi = x[i], v = vol ? vol[i] : 1.0;
        if (!isfinite(xi) || xi < 0.0 || xi > L || !(v > 0.0)) continue;
        size_t k = (size_t)floor(xi / L * (double)nbins);
        if (k >= nbins) k = nbins - 1;
        int sp = species ? species[i] : GP_FITFLUX_LARGE;
        if (sp == GP_FITFLUX_LARGE)
            c_bin[k] += v;
        else if (sp != GP_FITFLUX_SMALL)
            continue;
        vt[k] += v;
    }
    for (size_t k = 0; k < nbins; k++) c_bin[k] = vt[k] > 0.0 ? c_bin[k] / vt[k] : NAN;
    if (!vol_bin) free(vt);
    return GP_FITFLUX_OK;
}

int gp_fitflux_sigma_particles(const double *x, const double *vol, const int *species, size_t n,
                               double L, double *c_bin, struct gp_fitflux_sigma *out)
{
    double local[GP_FITFLUX_SIGMA_NBINS];
    double *cb = c_bin ? c_bin : local;
    int st = gp_fitflux_deposit_bin(x, vol, species, n, L, GP_FITFLUX_SIGMA_NBINS, cb, NULL);
    if (st) return st;
    return gp_fitflux_sigma_profile(cb, GP_FITFLUX_SIGMA_NBINS, out);
}
