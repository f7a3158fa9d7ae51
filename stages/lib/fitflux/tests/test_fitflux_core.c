/* test_fitflux_core.c: binning, joint A/B fit, c_eq labels, Phibar^2, sigma_hat, the
 * bootstrap interval summary and the batch-means standard error. */
#include "fitflux_core.h"
#include "gp_test.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

/* Synthetic pooled samples: both species, c_l uniform, Gaussian noise on the flux. */
static void recover(double A, double B, double noise, enum gp_fitflux_weight wt,
                    int *gp_test_failed_)
{
    enum { N = 20000 };
    static double c[N], phi[N];
    static int sp[N];
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, 12345);
    for (size_t i = 0; i < N; i++) {
        c[i] = gsl_rng_uniform(r);
        sp[i] = (i % 2) ? GP_FITFLUX_SMALL : GP_FITFLUX_LARGE;
        double p = gp_fitflux_phi(A, B, c[i]) + gsl_ran_gaussian(r, noise);
        phi[i] = sp[i] == GP_FITFLUX_SMALL ? -p : p; /* the small species carries -phi_l */
    }
    gsl_rng_free(r);
    size_t nb = gp_fitflux_nbins(GP_FITFLUX_BIN_WIDTH), used = 0;
    GP_ASSERT_EQ_INT(nb, 50);
    struct gp_fitflux_bin bins[50];
    GP_ASSERT_EQ_INT(gp_fitflux_bin_samples(c, phi, sp, N, GP_FITFLUX_BIN_WIDTH, bins, &used), 0);
    GP_ASSERT_EQ_INT(used, N);
    size_t tot = 0;
    for (size_t k = 0; k < nb; k++) {
        tot += bins[k].n;
        GP_ASSERT(bins[k].n > 0 && bins[k].c_mean >= bins[k].c_lo &&
                  bins[k].c_mean <= bins[k].c_hi);
        GP_ASSERT_REL(bins[k].phi_sd, noise, 0.35);
    }
    GP_ASSERT_EQ_INT(tot, N);
    struct gp_fitflux_fit f;
    GP_ASSERT_EQ_INT(gp_fitflux_fit_bins(bins, nb, wt, &f), 0);
    GP_ASSERT_EQ_INT(f.npoints, 50);
    GP_ASSERT(f.se_A > 0 && f.se_B > 0);
    GP_ASSERT_MSG(fabs(f.A - A) < 2 * f.se_A, "A = %g +- %g vs %g", f.A, f.se_A, A);
    GP_ASSERT_MSG(fabs(f.B - B) < 2 * f.se_B, "B = %g +- %g vs %g", f.B, f.se_B, B);
    /* the standard error should match the ideal sampling error within a factor of ~2 */
    GP_ASSERT(f.se_A < 0.05 && f.se_B < 0.1);
}

GP_TEST(fit_recovers_reversal_count_weights)
{
    recover(0.5, -1.0, 0.01, GP_FITFLUX_WEIGHT_COUNT, gp_test_failed_);
}

GP_TEST(fit_recovers_size_only_invvar_weights)
{
    recover(0.18, 0.0, 0.005, GP_FITFLUX_WEIGHT_INVVAR, gp_test_failed_);
}

GP_TEST(fit_recovers_unweighted)
{
    recover(-0.1, -0.3, 0.02, GP_FITFLUX_WEIGHT_NONE, gp_test_failed_);
}

GP_TEST(fit_exact_data_and_errors)
{
    double c[5] = {0.1, 0.3, 0.5, 0.7, 0.9}, p[5];
    for (int i = 0; i < 5; i++) p[i] = gp_fitflux_phi(0.3, -0.8, c[i]);
    struct gp_fitflux_fit f;
    GP_ASSERT_EQ_INT(gp_fitflux_fit_points(c, p, NULL, 5, 0, &f), 0);
    GP_ASSERT_ABS(f.A, 0.3, 1e-12);
    GP_ASSERT_ABS(f.B, -0.8, 1e-12);
    GP_ASSERT_EQ_INT(gp_fitflux_fit_points(c, p, NULL, 2, 0, &f), GP_FITFLUX_ENODATA);
    double c0[4] = {0.5, 0.5, 0.5, 0.5}, p0[4] = {1, 1, 1, 1};
    GP_ASSERT_EQ_INT(gp_fitflux_fit_points(c0, p0, NULL, 4, 0, &f), GP_FITFLUX_ESINGULAR);
    GP_ASSERT_EQ_INT(gp_fitflux_fit_points(NULL, p0, NULL, 4, 0, &f), GP_FITFLUX_EINVAL);
}

GP_TEST(binning_skips_bad_and_flips_small)
{
    double c[5] = {0.011, 0.019, -0.1, NAN, 1.0};
    double p[5] = {1.0, 2.0, 5.0, 1.0, 3.0};
    int sp[5] = {GP_FITFLUX_LARGE, GP_FITFLUX_SMALL, 0, 0, GP_FITFLUX_SMALL};
    struct gp_fitflux_bin b[50];
    size_t used;
    GP_ASSERT_EQ_INT(gp_fitflux_bin_samples(c, p, sp, 5, 0.02, b, &used), 0);
    GP_ASSERT_EQ_INT(used, 3);
    GP_ASSERT_EQ_INT(b[0].n, 2);
    GP_ASSERT_EQ_INT(b[0].n_large, 1);
    GP_ASSERT_ABS(b[0].phi_mean, -0.5, 1e-15);
    GP_ASSERT_ABS(b[0].phi_sd, sqrt(4.5), 1e-14);
    GP_ASSERT_EQ_INT(b[49].n, 1);
    GP_ASSERT_ABS(b[49].phi_mean, -3.0, 0);
    GP_ASSERT(isnan(b[10].phi_mean));
}

GP_TEST(ceq_labels)
{
    struct gp_fitflux_ceq q;
    double cov[2][2] = {{1e-4, 0}, {0, 4e-4}};
    GP_ASSERT_EQ_INT(gp_fitflux_ceq(0.5, -1.0, cov, &q), 0);
    GP_ASSERT_EQ_INT(q.kind, GP_FITFLUX_CEQ_INTERIOR);
    GP_ASSERT(q.interior && q.stable);
    GP_ASSERT_ABS(q.c_eq, 0.5, 1e-15);
    /* se^2 = cov_AA/B^2 + A^2 cov_BB / B^4 */
    GP_ASSERT_REL(q.se, sqrt(1e-4 + 0.25 * 4e-4), 1e-12);
    GP_ASSERT_EQ_INT(gp_fitflux_ceq(0.18, 0.0, NULL, &q), 0); /* size only: rise everywhere */
    GP_ASSERT_EQ_INT(q.kind, GP_FITFLUX_CEQ_RISE);
    GP_ASSERT_ABS(q.c_eq, 0.0, 0);
    GP_ASSERT(!q.interior);
    GP_ASSERT_EQ_INT(gp_fitflux_ceq(0.3, 0.2, NULL, &q), 0);
    GP_ASSERT_EQ_INT(q.kind, GP_FITFLUX_CEQ_RISE);
    GP_ASSERT_EQ_INT(gp_fitflux_ceq(-0.1, 0.0, NULL, &q), 0); /* density only: sink everywhere */
    GP_ASSERT_EQ_INT(q.kind, GP_FITFLUX_CEQ_SINK);
    GP_ASSERT_ABS(q.c_eq, 1.0, 0);
    GP_ASSERT_EQ_INT(gp_fitflux_ceq(0.0, -0.4, NULL, &q), 0); /* boundary: c_eq -> 1 */
    GP_ASSERT_EQ_INT(q.kind, GP_FITFLUX_CEQ_SINK);
    GP_ASSERT_EQ_INT(gp_fitflux_ceq(0.4, -0.4, NULL, &q), 0); /* boundary: c_eq -> 0 */
    GP_ASSERT_EQ_INT(q.kind, GP_FITFLUX_CEQ_RISE);
    GP_ASSERT_EQ_INT(gp_fitflux_ceq(0.0, 0.0, NULL, &q), 0);
    GP_ASSERT_EQ_INT(q.kind, GP_FITFLUX_CEQ_NONE);
    GP_ASSERT(isnan(q.c_eq));
    GP_ASSERT_EQ_INT(gp_fitflux_ceq(-0.2, 0.5, NULL, &q), 0); /* interior, unstable */
    GP_ASSERT(q.interior && !q.stable);
    GP_ASSERT_EQ_INT(gp_fitflux_ceq(NAN, 0.5, NULL, &q), GP_FITFLUX_EINVAL);
}

GP_TEST(phibar2_closed_form_vs_quadrature)
{
    const double ab[][2] = {{0.5, -1.0}, {0.18, 0.0}, {-0.3, 0.1}, {1.2, -2.5}, {0.0, 0.7}};
    for (size_t i = 0; i < sizeof ab / sizeof ab[0]; i++) {
        double q, err;
        GP_ASSERT_EQ_INT(gp_fitflux_phibar2_quad(ab[i][0], ab[i][1], &q, &err), 0);
        GP_ASSERT_REL(gp_fitflux_phibar2(ab[i][0], ab[i][1]), q, 1e-10);
        /* gradient by central differences */
        double dA, dB, h = 1e-6;
        gp_fitflux_phibar2_grad(ab[i][0], ab[i][1], &dA, &dB);
        double nA = (gp_fitflux_phibar2(ab[i][0] + h, ab[i][1]) -
                     gp_fitflux_phibar2(ab[i][0] - h, ab[i][1])) /
                    (2 * h);
        double nB = (gp_fitflux_phibar2(ab[i][0], ab[i][1] + h) -
                     gp_fitflux_phibar2(ab[i][0], ab[i][1] - h)) /
                    (2 * h);
        GP_ASSERT_ABS(dA, nA, 1e-9);
        GP_ASSERT_ABS(dB, nB, 1e-9);
    }
    /* the documented check value: A = 0.5, B = -1 gives 0.0011905 */
    GP_ASSERT_ABS(gp_fitflux_phibar2(0.5, -1.0), 0.0011905, 1e-7);
}

GP_TEST(sigma_uniform_is_zero)
{
    double c[50];
    for (int k = 0; k < 50; k++) c[k] = 0.3;
    struct gp_fitflux_sigma s;
    GP_ASSERT_EQ_INT(gp_fitflux_sigma_profile(c, 50, &s), 0);
    GP_ASSERT_ABS(s.sigma_hat, 0.0, 1e-15);
    GP_ASSERT_ABS(s.sigma_hat_sqrt, 0.0, 1e-15);
    GP_ASSERT_EQ_INT(s.nbins_used, 50);
}

GP_TEST(sigma_segregated_extremes)
{
    /* large downstream: c = 0 for the first 30 bins, 1 for the last 20: <c> = 0.4 */
    double c[50];
    for (int k = 0; k < 50; k++) c[k] = k < 30 ? 0.0 : 1.0;
    struct gp_fitflux_sigma s;
    GP_ASSERT_EQ_INT(gp_fitflux_sigma_profile(c, 50, &s), 0);
    GP_ASSERT_ABS(s.c_mean, 0.4, 1e-15);
    GP_ASSERT_EQ_INT(s.sign, 1);
    GP_ASSERT_REL(s.sigma_hat, 1.0 / sqrt(0.4 * 0.6), 1e-13); /* printed normaliser: >= 2 */
    GP_ASSERT_REL(s.sigma_hat_sqrt, 1.0, 1e-13);
    for (int k = 0; k < 50; k++) c[k] = k < 20 ? 1.0 : 0.0; /* large upstream */
    GP_ASSERT_EQ_INT(gp_fitflux_sigma_profile(c, 50, &s), 0);
    GP_ASSERT_EQ_INT(s.sign, -1);
    GP_ASSERT_REL(s.sigma_hat, -1.0 / sqrt(0.4 * 0.6), 1e-13);
    GP_ASSERT_REL(s.sigma_hat_sqrt, -1.0, 1e-13);
    c[3] = 1.5;
    GP_ASSERT_EQ_INT(gp_fitflux_sigma_profile(c, 50, &s), GP_FITFLUX_EINVAL);
}

GP_TEST(sigma_from_particles)
{
    /* 1000 particles over L = 52: large (volume 8) downstream half, small (volume 1) upstream */
    enum { N = 1000 };
    double x[N], v[N];
    int sp[N];
    for (int i = 0; i < N; i++) {
        x[i] = (i + 0.5) * 52.0 / N;
        sp[i] = x[i] > 26.0 ? GP_FITFLUX_LARGE : GP_FITFLUX_SMALL;
        v[i] = sp[i] == GP_FITFLUX_LARGE ? 8.0 : 1.0;
    }
    double cb[50];
    struct gp_fitflux_sigma s;
    GP_ASSERT_EQ_INT(gp_fitflux_sigma_particles(x, v, sp, N, 52.0, cb, &s), 0);
    GP_ASSERT_ABS(cb[0], 0.0, 0);
    GP_ASSERT_ABS(cb[49], 1.0, 0);
    GP_ASSERT_EQ_INT(s.sign, 1);
    GP_ASSERT_REL(s.sigma_hat_sqrt, 1.0, 1e-12);
    /* uniform mixture in every bin -> 0 */
    for (int i = 0; i < N; i++) sp[i] = i % 2, v[i] = 1.0;
    GP_ASSERT_EQ_INT(gp_fitflux_sigma_particles(x, v, sp, N, 52.0, cb, &s), 0);
    GP_ASSERT_ABS(s.sigma_hat, 0.0, 1e-12);
    /* empty bins are skipped */
    double x2[2] = {0.1, 51.9}, v2[2] = {1, 1};
    int s2[2] = {GP_FITFLUX_SMALL, GP_FITFLUX_LARGE};
    GP_ASSERT_EQ_INT(gp_fitflux_sigma_particles(x2, v2, s2, 2, 52.0, cb, &s), 0);
    GP_ASSERT_EQ_INT(s.nbins_used, 2);
    GP_ASSERT(isnan(cb[10]));
}

/* 0, 1, ..., 100 shuffled with NaNs: quantiles by interpolation are exact, sd^2 = 101*102/12. */
GP_TEST(interval_of_known_values)
{
    double v[111];
    for (int i = 0; i < 101; i++) v[(i * 37) % 101] = i;
    for (int i = 101; i < 111; i++) v[i] = i % 2 ? NAN : INFINITY;
    struct gp_fitflux_interval iv;
    GP_ASSERT_EQ_INT(gp_fitflux_interval(v, 111, 0.5, &iv), GP_FITFLUX_OK);
    GP_ASSERT_EQ_INT(iv.n, 101);
    GP_ASSERT_ABS(iv.lo, 25, 1e-12);
    GP_ASSERT_ABS(iv.hi, 75, 1e-12);
    GP_ASSERT_ABS(iv.median, 50, 1e-12);
    GP_ASSERT_REL(iv.se, sqrt(101.0 * 102.0 / 12.0), 1e-12);
    GP_ASSERT_EQ_INT(gp_fitflux_interval(v, 111, 1.0, &iv), GP_FITFLUX_EINVAL);
    double one[2] = {1, NAN};
    GP_ASSERT_EQ_INT(gp_fitflux_interval(one, 2, 0.68, &iv), GP_FITFLUX_ENODATA);
}

/* Batch means against the analytic variance of the mean: white noise, SE = sigma/sqrt(n); an AR(1)
 * series x_k = phi x_{k-1} + e_k, SE -> sigma_x sqrt((1 + phi)/(1 - phi) / n) for blocks much
 * longer than 1/(1 - phi), where the naive sd/sqrt(n) is low by sqrt(19) at phi = 0.9. The SE of
 * an SE from b blocks is ~1/sqrt(2b): 40 blocks -> 11 %, checked at 25 %. */
GP_TEST(batch_se_of_white_and_ar1_noise)
{
    enum { N = 40000 };
    static double x[N];
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, 7);
    double se = 0;
    for (size_t i = 0; i < N; i++) x[i] = 2.0 + gsl_ran_gaussian(r, 0.5);
    GP_ASSERT_EQ_INT(gp_fitflux_batch_se(x, N, 1000, &se), GP_FITFLUX_OK);
    GP_ASSERT_REL(se, 0.5 / sqrt(N), 0.25);
    const double phi = 0.9, sx = 0.5 / sqrt(1 - phi * phi);
    x[0] = gsl_ran_gaussian(r, sx);
    for (size_t i = 1; i < N; i++) x[i] = phi * x[i - 1] + gsl_ran_gaussian(r, 0.5);
    GP_ASSERT_EQ_INT(gp_fitflux_batch_se(x, N, 1000, &se), GP_FITFLUX_OK);
    GP_ASSERT_REL(se, sx * sqrt((1 + phi) / (1 - phi) / N), 0.25);
    GP_ASSERT(se > 3 * sx / sqrt(N));
    x[5] = NAN; /* a missing value inside a block is skipped */
    GP_ASSERT_EQ_INT(gp_fitflux_batch_se(x, N, 1000, &se), GP_FITFLUX_OK);
    GP_ASSERT(isfinite(se));
    GP_ASSERT_EQ_INT(gp_fitflux_batch_se(x, 3999, 1000, &se), GP_FITFLUX_ENODATA);
    GP_ASSERT_EQ_INT(gp_fitflux_batch_se(x, N, 0, &se), GP_FITFLUX_EINVAL);
    gsl_rng_free(r);
}

GP_TEST_MAIN(interval_of_known_values, batch_se_of_white_and_ar1_noise,
             fit_recovers_reversal_count_weights, fit_recovers_size_only_invvar_weights,
             fit_recovers_unweighted, fit_exact_data_and_errors, binning_skips_bad_and_flips_small,
             ceq_labels, phibar2_closed_form_vs_quadrature, sigma_uniform_is_zero,
             sigma_segregated_extremes, sigma_from_particles)
