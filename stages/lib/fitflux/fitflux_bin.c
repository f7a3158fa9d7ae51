/*
 * fitflux_bin.c: pooling of flux samples into c_l bins (mean, standard deviation, count) and the
 * status strings. Plain loops: GSL has histograms but not per-bin running moments of a second
 * variable, and Welford's update below is a few lines.
 */
#include "fitflux_core.h"

#include <math.h>

const char *gp_fitflux_strerror(int status)
{
    switch (status) {
    case GP_FITFLUX_OK:
        return "success";
    case GP_FITFLUX_EINVAL:
        return "invalid argument";
    case GP_FITFLUX_ENOMEM:
        return "out of memory";
    case GP_FITFLUX_ENODATA:
        return "too few data points";
    case GP_FITFLUX_ESINGULAR:
        return "singular least-squares problem";
    case GP_FITFLUX_EGSL:
        return "gsl routine failed";
    default:
        return "unknown status";
    }
}

size_t gp_fitflux_nbins(double width)
{
    if (!(width > 0.0 && width <= 1.0)) return 0;
    return (size_t)ceil(1.0 / width - 1e-9);
}

int gp_fitflux_bin_samples(const double *c_l, const double *phi, const int *species, size_t n,
                           double width, struct gp_fitflux_bin *bins, size_t *n_used)
{
    size_t nb = gp_fitflux_nbins(width);
    if (!c_l || !phi || !bins || nb == 0) return GP_FITFLUX_EINVAL;
    /* Welford accumulators kept in the output: c_mean, phi_mean running; phi_sd holds M2. */
    for (size_t k = 0; k < nb; k++) {
        bins[k].c_lo = (double)k * width;
        bins[k].c_hi = k + 1 == nb ? 1.0 : (double)(k + 1) * width;
        bins[k].c_mean = 0.0;
        bins[k].phi_mean = 0.0;
        bins[k].phi_sd = 0.0;
        bins[k].n = 0;
        bins[k].n_large = 0;
    }
    size_t used = 0;
    for (size_t i = 0; i < n; i++) {
        double c = c_l[i], p = phi[i];
        if (!isfinite(c) || !isfinite(p) || c < 0.0 || c > 1.0) continue;
        int sp = species ? species[i] : GP_FITFLUX_LARGE;
        if (sp != GP_FITFLUX_LARGE && sp != GP_FITFLUX_SMALL) continue;
        if (sp == GP_FITFLUX_SMALL) p = -p; /* phi_s = -phi_l: express as large-species flux */
        size_t k = (size_t)floor(c / width);
        if (k >= nb) k = nb - 1;
        struct gp_fitflux_bin *b = &bins[k];
        b->n++;
        if (sp == GP_FITFLUX_LARGE) b->n_large++;
        double dn = (double)b->n;
        b->c_mean += (c - b->c_mean) / dn;
        double d = p - b->phi_mean;
        b->phi_mean += d / dn;
        b->phi_sd += d * (p - b->phi_mean);
        used++;
    }
    for (size_t k = 0; k < nb; k++) {
        struct gp_fitflux_bin *b = &bins[k];
        if (b->n == 0) {
            b->c_mean = b->phi_mean = NAN;
            b->phi_sd = NAN;
        } else {
            b->phi_sd = b->n > 1 ? sqrt(b->phi_sd / (double)(b->n - 1)) : 0.0;
        }
    }
    if (n_used) *n_used = used;
    return GP_FITFLUX_OK;
}
