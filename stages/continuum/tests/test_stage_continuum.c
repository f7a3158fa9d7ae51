/*
 * test_stage_continuum.c: the `continuum` stage. Heap with A = 0.5, B = -1 (c_eq = 0.5):
 * c_bar = 0.2 gives sigma_hat < 0, c_bar = 0.8 gives sigma_hat > 0, mass error < 1e-10, the
 * output is a fields file with a 50-bin deposit. Tumbler (coarse, 3 rotations): a core series
 * and c_core in [0, 1], mass error < 1e-6.
 */
#include "gp_mock_host.h"
#include "gp_stageio.h"
#include "gp_test.h"

static const char *write_fit(struct gp_mock *m)
{
    const char *p = gp_mock_path(m, "fit.json", 0);
    FILE *f = fopen(p, "w");
    fputs("{\"schema\":\"granpipe.fit/1\",\"R_d\":2,\"R_rho\":3,\"A\":0.5,\"B\":-1}", f);
    fclose(f);
    return p;
}

GP_TEST(continuum_heap_sign)
{
    double sig[2];
    const char *cb[2] = {"c_bar=0.2", "c_bar=0.8"};
    for (int i = 0; i < 2; i++) {
        struct gp_mock *m = gp_mock_new("cont");
        gp_mock_input(m, "fit", write_fit(m), NULL, 0);
        const char *ov[] = {cb[i], "nx=100", "nz=30", NULL};
        int rc = gp_mock_run(m, "continuum", ov);
        GP_ASSERT_MSG(rc == GP_OK, "continuum: %s", gp_mock_error(m));
        sig[i] = gp_mock_metric(m, "sigma_hat");
        GP_ASSERT(fabs(gp_mock_metric(m, "mass_error")) < 1e-10);
        struct gp_fields_file ff;
        char err[256];
        GP_ASSERT_MSG(gp_fields_load(gp_mock_output(m, "fields_out"), &ff, err, sizeof err) == 0,
                      "%s", err);
        GP_ASSERT_EQ_INT(ff.n_dep, 50);
        GP_ASSERT_STREQ(ff.source, "continuum");
        GP_ASSERT_ABS(ff.sigma_hat, sig[i], 1e-15);
        gp_fields_release(&ff);
        gp_mock_free(m);
    }
    printf("  sigma_hat(0.2) = %.4f, sigma_hat(0.8) = %.4f\n", sig[0], sig[1]);
    GP_ASSERT(sig[0] < -0.05);
    GP_ASSERT(sig[1] > 0.05);
}

GP_TEST(continuum_tumbler_core)
{
    struct gp_mock *m = gp_mock_new("contt");
    gp_mock_input(m, "fit", write_fit(m), NULL, 0);
    const char *ov[] = {"flow=tumbler", "c_bar=0.3",   "nx=40",    "nz=20",
                        "rotations=3",  "nsamples=30", "d_s=2e-3", NULL};
    int rc = gp_mock_run(m, "continuum", ov);
    GP_ASSERT_MSG(rc == GP_OK, "continuum: %s", gp_mock_error(m));
    double cc = gp_mock_metric(m, "c_core");
    printf("  c_core = %.4f after 3 rotations, mass error %.2e\n", cc,
           gp_mock_metric(m, "mass_error"));
    GP_ASSERT(cc >= 0 && cc <= 1);
    GP_ASSERT(fabs(gp_mock_metric(m, "mass_error")) < 1e-6);
    struct gp_fields_file ff;
    char err[256];
    GP_ASSERT(gp_fields_load(gp_mock_output(m, "fields_out"), &ff, err, sizeof err) == 0);
    GP_ASSERT_EQ_INT(ff.n_core, 31);
    GP_ASSERT_STREQ(ff.frame, "tumbler");
    gp_fields_release(&ff);
    gp_mock_free(m);
}

GP_TEST_MAIN(continuum_heap_sign, continuum_tumbler_core)
