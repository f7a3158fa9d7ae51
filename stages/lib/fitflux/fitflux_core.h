/*
 * fitflux_core.h: pure numerics of the fitflux stage (no granpipe headers).
 *
 * Owns: binning of pooled segregation-flux samples in c_l, the joint weighted linear least-squares
 * fit of Phi(c) = A c(1-c) + B c(1-c)^2, the equilibrium concentration c_eq = 1 + A/B with the
 * unidirectional labels, the concentration-averaged squared flux Phibar^2 (closed form and a
 * quadrature check) and the heap deposit statistic sigma_hat (docs/science.md §4).
 *
 * Conventions for every function below:
 *   - Errors: an int status, GP_FITFLUX_OK (0) on success or a negative enum gp_fitflux_status.
 *     Output structs are left unspecified on error. GSL errors never abort: the library calls GSL
 *     only through functions that return a status and switches the GSL handler off for the
 *     duration of each call that can raise one (see fitflux_fit.c).
 *   - Ownership: input arrays are borrowed for the duration of the call; output arrays are caller
 *     allocated. Nothing is retained after a call returns.
 *   - Thread-safety: every function is reentrant and may be called concurrently on distinct
 *     outputs, EXCEPT those marked "not thread-safe" (they touch GSL's process-wide error handler).
 */
#ifndef GP_FITFLUX_CORE_H
#define GP_FITFLUX_CORE_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

enum gp_fitflux_status {
    GP_FITFLUX_OK = 0,
    GP_FITFLUX_EINVAL = -1,    /* bad argument (NULL, n = 0, non-finite, out of range) */
    GP_FITFLUX_ENOMEM = -2,    /* allocation failed */
    GP_FITFLUX_ENODATA = -3,   /* too few usable points (fit needs >= 3 bins, sigma >= 1 bin) */
    GP_FITFLUX_ESINGULAR = -4, /* design matrix rank deficient (all data at one c, or c in {0,1}) */
    GP_FITFLUX_EGSL = -5       /* a GSL routine returned an error (e.g. quadrature tolerance) */
};

/* Returns a static lower-case description of a status code. Thread-safe. */
const char *gp_fitflux_strerror(int status);

/* Species tag of a flux sample. */
enum gp_fitflux_species { GP_FITFLUX_LARGE = 0, GP_FITFLUX_SMALL = 1 };

/* Default bin width in c_l (docs/science.md §4: "c_l bins 0.02 wide"). */
#define GP_FITFLUX_BIN_WIDTH 0.02

/* One c_l bin of pooled, sign-corrected scaled flux. Bins are [lo, hi), the last one [lo, 1]. */
struct gp_fitflux_bin {
    double c_lo, c_hi; /* bin edges in c_l */
    double c_mean;     /* mean c_l of the samples in the bin (the abscissa used by the fit) */
    double phi_mean;   /* mean of Phi (large samples as given, small samples sign-flipped) */
    double phi_sd;     /* sample standard deviation of Phi (n-1 denominator; 0 when n < 2) */
    size_t n;          /* samples in the bin (both species) */
    size_t n_large;    /* of which large-species samples */
};

/*
 * Number of bins of width `width` covering [0, 1]: ceil(1/width - 1e-9). Returns 0 when width is
 * not in (0, 1]. Thread-safe.
 */
size_t gp_fitflux_nbins(double width);

/*
 * Pools and bins flux samples in c_l.
 *   c_l[i]     local large-species volume concentration of sample i, in [0, 1]
 *   phi[i]     scaled flux of the sample's own species, phi_i / (gammadot d_s)
 *   species[i] GP_FITFLUX_LARGE or GP_FITFLUX_SMALL; a small sample contributes the point
 *              (c = c_l[i], -phi[i]) because phi_s = -phi_l (docs/science.md §3). May be NULL: all
 * large. width      bin width (GP_FITFLUX_BIN_WIDTH for the paper's 0.02) bins       caller array
 * of gp_fitflux_nbins(width) entries, filled (empty bins have n = 0 and NaN means) Non-finite
 * samples and c_l outside [0, 1] are skipped; *n_used (may be NULL) receives the count kept.
 * Errors: EINVAL. Ownership: caller keeps everything. Thread-safe.
 */
int gp_fitflux_bin_samples(const double *c_l, const double *phi, const int *species, size_t n,
                           double width, struct gp_fitflux_bin *bins, size_t *n_used);

/* Weighting of bin means in the least-squares fit (docs/numerics.md explains the default). */
enum gp_fitflux_weight {
    GP_FITFLUX_WEIGHT_COUNT = 0,  /* w_k = n_k; covariance scaled by chi^2/dof (default) */
    GP_FITFLUX_WEIGHT_INVVAR = 1, /* w_k = n_k / sd_k^2 = 1/SEM_k^2; covariance unscaled;
                                     bins with n_k < 2 or sd_k = 0 are dropped */
    GP_FITFLUX_WEIGHT_NONE = 2    /* w_k = 1; covariance scaled by chi^2/dof */
};

/* Result of the joint fit Phi(c) = A c(1-c) + B c(1-c)^2. */
struct gp_fitflux_fit {
    double A, B;       /* fitted coefficients */
    double se_A, se_B; /* standard errors, sqrt of the covariance diagonal */
    double cov[2][2];  /* covariance of (A, B) */
    double chisq;      /* weighted residual sum of squares */
    size_t npoints;    /* points used */
    size_t dof;        /* npoints - 2 */
};

/*
 * Weighted fit on arbitrary points (c[i], Phi[i]) with weights w[i] >= 0 (w may be NULL: all 1).
 * If weights_are_invvar is nonzero the weights are 1/variance and the covariance is returned as
 * (X^T W X)^-1; otherwise they are relative and the covariance is scaled by chisq/dof.
 * Uses gsl_multifit_wlinear. Errors: EINVAL, ENODATA (< 3 points with w > 0), ESINGULAR, ENOMEM.
 * Not thread-safe (switches the GSL error handler off and restores it).
 */
int gp_fitflux_fit_points(const double *c, const double *Phi, const double *w, size_t n,
                          int weights_are_invvar, struct gp_fitflux_fit *out);

/*
 * Fits the bin means from gp_fitflux_bin_samples (abscissa c_mean) with the given weighting.
 * Errors as gp_fitflux_fit_points. Not thread-safe (GSL error handler).
 */
int gp_fitflux_fit_bins(const struct gp_fitflux_bin *bins, size_t nbins,
                        enum gp_fitflux_weight weight, struct gp_fitflux_fit *out);

/* Phi(c) = c(1-c)[A + B(1-c)]. Thread-safe. */
double gp_fitflux_phi(double A, double B, double c);

/* Kind of equilibrium found by gp_fitflux_ceq. */
enum gp_fitflux_ceq_kind {
    GP_FITFLUX_CEQ_INTERIOR = 0, /* A + B(1-c) changes sign at c_eq in (0, 1) */
    GP_FITFLUX_CEQ_RISE = 1,     /* large rise (Phi >= 0) at every c: c_eq labelled 0 */
    GP_FITFLUX_CEQ_SINK = 2,     /* large sink (Phi <= 0) at every c: c_eq labelled 1 */
    GP_FITFLUX_CEQ_NONE = 3      /* A = B = 0: no segregation, c_eq = NaN */
};

struct gp_fitflux_ceq {
    double c_eq;  /* 1 + A/B when interior, else the label 0 or 1 (NaN for NONE) */
    int interior; /* 1 when kind == GP_FITFLUX_CEQ_INTERIOR */
    int stable;   /* interior and A > 0 (large rise above c_eq, sink below: the reversal of
                     docs/science.md §3); 0 otherwise */
    enum gp_fitflux_ceq_kind kind;
    double se; /* delta-method standard error of an interior c_eq from cov (0 if no cov) */
};

/*
 * Classifies the bracket A + B(1-c) on [0, 1] and returns c_eq. cov may be NULL (se = 0).
 * Errors: EINVAL for non-finite A or B. Thread-safe.
 */
int gp_fitflux_ceq(double A, double B, const double cov[2][2], struct gp_fitflux_ceq *out);

/* Phibar^2 = int_0^1 Phi(c)^2 dc = A^2/30 + A B/30 + B^2/105 (docs/science.md §3). Thread-safe. */
double gp_fitflux_phibar2(double A, double B);

/* Partial derivatives of Phibar^2 with respect to A and B (either pointer may be NULL). */
void gp_fitflux_phibar2_grad(double A, double B, double *dA, double *dB);

/*
 * The same integral by adaptive quadrature (gsl_integration_qags, epsrel 1e-13), as a check of the
 * closed form. *abserr (may be NULL) receives GSL's error estimate. Errors: EINVAL, ENOMEM, EGSL.
 * Not thread-safe (GSL error handler).
 */
int gp_fitflux_phibar2_quad(double A, double B, double *value, double *abserr);

/* Summary of a bootstrap distribution (docs/numerics.md). */
struct gp_fitflux_interval {
    double lo, hi; /* percentile interval: the (1-level)/2 and (1+level)/2 quantiles */
    double median;
    double se; /* standard deviation of the replicates (n-1 denominator) */
    size_t n;  /* finite replicates used */
};

/*
 * Percentile interval, median and standard error of the finite values among v[0..n-1] (sorted
 * in place: the caller's array is reordered; non-finite values are moved to the end and
 * ignored). level in (0, 1), e.g. 0.6827. Quantiles by linear interpolation between order
 * statistics (gsl_stats_quantile_from_sorted_data). Errors: EINVAL (NULL, bad level),
 * ENODATA (< 2 finite values). Thread-safe.
 */
int gp_fitflux_interval(double *v, size_t n, double level, struct gp_fitflux_interval *out);

/*
 * Standard error of the mean of a correlated series x[0..n-1] by batch means: consecutive blocks
 * of `block` values (the last partial block dropped; non-finite values skipped inside a block, a
 * block without finite values dropped), SE = sd(block means) / sqrt(blocks). The blocks must be
 * longer than the series' correlation time for the SE to hold. Errors: EINVAL (NULL, block 0),
 * ENODATA (fewer than 4 usable blocks). Thread-safe.
 */
int gp_fitflux_batch_se(const double *x, size_t n, size_t block, double *se);

/*
 * Convenience for bootstrap replicates: bins pooled samples (gp_fitflux_bin_samples with
 * `width`), fits the bins with `weight` and classifies c_eq. Errors as the functions it calls.
 * Not thread-safe (GSL error handler).
 */
int gp_fitflux_ceq_samples(const double *c_l, const double *phi, const int *species, size_t n,
                           double width, enum gp_fitflux_weight weight, struct gp_fitflux_fit *fit,
                           struct gp_fitflux_ceq *ceq);

/* Heap deposit statistic (docs/science.md §4). */
#define GP_FITFLUX_SIGMA_NBINS 50

struct gp_fitflux_sigma {
    size_t nbins_used;     /* bins with data (NaN bins are skipped) */
    double c_mean;         /* <c>: arithmetic mean over the used bins */
    double c_last;         /* c of the last used (most downstream) bin */
    double rms;            /* sqrt((1/N) sum (c_k - <c>)^2) */
    int sign;              /* sgn(c_last - <c>), 0 when equal */
    double sigma_hat;      /* sign * rms / (<c>(1-<c>)), as printed; 0 if <c> is 0 or 1 */
    double sigma_hat_sqrt; /* sign * rms / sqrt(<c>(1-<c>)); +-1 for complete segregation */
};

/*
 * sigma_hat from a given profile c_k (k = 0 upstream .. n-1 downstream). Non-finite entries are
 * skipped. Errors: EINVAL (NULL, entries outside [0, 1]), ENODATA (no finite entry). Thread-safe.
 */
int gp_fitflux_sigma_profile(const double *c, size_t n, struct gp_fitflux_sigma *out);

/*
 * Bins deposited particles into nbins equal bins over 0 <= x <= L (x outside is ignored):
 * c_bin[k] = V_l / (V_l + V_s) of the particles whose centres fall in bin k, NaN for empty bins.
 * vol may be NULL (unit volumes); species as in gp_fitflux_bin_samples (NULL: all large).
 * vol_bin (may be NULL) receives the total volume per bin. Errors: EINVAL, ENOMEM. Thread-safe.
 */
int gp_fitflux_deposit_bin(const double *x, const double *vol, const int *species, size_t n,
                           double L, size_t nbins, double *c_bin, double *vol_bin);

/*
 * Convenience: gp_fitflux_deposit_bin with GP_FITFLUX_SIGMA_NBINS bins, then
 * gp_fitflux_sigma_profile. c_bin (may be NULL) receives the 50 bin values. Thread-safe.
 */
int gp_fitflux_sigma_particles(const double *x, const double *vol, const int *species, size_t n,
                               double L, double *c_bin, struct gp_fitflux_sigma *out);

#ifdef __cplusplus
}
#endif

#endif /* GP_FITFLUX_CORE_H */
