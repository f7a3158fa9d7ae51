/*
 * fitflux_boot.c: the numerics of the c_eq bootstrap: the percentile interval and standard error
 * of a set of replicates (gsl_sort, gsl_stats), the batch-means standard error of a correlated
 * series, and the bin-fit-classify chain each replicate runs. The resampling of time blocks is the
 * stage's (fitflux_stage.c), which owns the fields I/O.
 */
#include "fitflux_core.h"

#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>
#include <math.h>
#include <stdlib.h>

int gp_fitflux_interval(double *v, size_t n, double level, struct gp_fitflux_interval *out)
{
    if (!v || !out || !(level > 0.0 && level < 1.0)) return GP_FITFLUX_EINVAL;
    size_t m = 0;
    for (size_t i = 0; i < n; i++)
        if (isfinite(v[i])) {
            double t = v[m];
            v[m++] = v[i];
            v[i] = t;
        }
    if (m < 2) return GP_FITFLUX_ENODATA;
    gsl_sort(v, 1, m);
    out->lo = gsl_stats_quantile_from_sorted_data(v, 1, m, 0.5 * (1.0 - level));
    out->hi = gsl_stats_quantile_from_sorted_data(v, 1, m, 0.5 * (1.0 + level));
    out->median = gsl_stats_median_from_sorted_data(v, 1, m);
    out->se = gsl_stats_sd(v, 1, m);
    out->n = m;
    return GP_FITFLUX_OK;
}

int gp_fitflux_batch_se(const double *x, size_t n, size_t block, double *se)
{
    if (!x || !se || !block) return GP_FITFLUX_EINVAL;
    size_t nb = n / block, k = 0;
    if (nb < 4) return GP_FITFLUX_ENODATA;
    double *m = malloc(nb * sizeof *m);
    if (!m) return GP_FITFLUX_ENOMEM;
    for (size_t b = 0; b < nb; b++) {
        double s = 0;
        size_t cnt = 0;
        for (size_t j = b * block; j < (b + 1) * block; j++)
            if (isfinite(x[j])) s += x[j], cnt++;
        if (cnt) m[k++] = s / (double)cnt;
    }
    int rc = k >= 4 ? GP_FITFLUX_OK : GP_FITFLUX_ENODATA;
    if (rc == GP_FITFLUX_OK) *se = gsl_stats_sd(m, 1, k) / sqrt((double)k);
    free(m);
    return rc;
}

int gp_fitflux_ceq_samples(const double *c_l, const double *phi, const int *species, size_t n,
                           double width, enum gp_fitflux_weight weight, struct gp_fitflux_fit *fit,
                           struct gp_fitflux_ceq *ceq)
{
    size_t nb = gp_fitflux_nbins(width);
    if (!nb || !fit || !ceq) return GP_FITFLUX_EINVAL;
    struct gp_fitflux_bin *bins = malloc(nb * sizeof *bins);
    if (!bins) return GP_FITFLUX_ENOMEM;
    int st = gp_fitflux_bin_samples(c_l, phi, species, n, width, bins, NULL);
    if (st == GP_FITFLUX_OK) st = gp_fitflux_fit_bins(bins, nb, weight, fit);
    if (st == GP_FITFLUX_OK) st = gp_fitflux_ceq(fit->A, fit->B, (const double(*)[2])fit->cov, ceq);
    free(bins);
    return st;
}
