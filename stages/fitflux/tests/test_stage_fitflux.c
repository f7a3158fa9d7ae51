/*
 * test_stage_fitflux.c: the `fitflux` stage end to end on synthetic fields files (three feed
 * concentrations covering low, middle and high c_l; A = 0.5, B = -1; Gaussian noise 0.01): the
 * fitted A, B within 3 standard errors (and 0.02), c_eq = 0.5 interior, Phibar^2 closed form,
 * the fit JSON schema; no samples -> EINVAL.
 */
#include "gp_mock_fields.h"
#include "gp_mock_host.h"
#include "gp_test.h"

#include <jansson.h>

GP_TEST(fitflux_three_feeds)
{
    struct gp_mock *m = gp_mock_new("fitflux");
    double lo[3] = {0.02, 0.3, 0.6}, hi[3] = {0.4, 0.7, 0.98}, cb[3] = {0.2, 0.5, 0.8};
    for (int i = 0; i < 3; i++) {
        char name[32];
        snprintf(name, sizeof name, "f%d.h5", i);
        struct gp_mock_fields mf = {.c_bar = cb[i],
                                    .R_d = 2,
                                    .R_rho = 3,
                                    .A = 0.5,
                                    .B = -1,
                                    .noise = 0.01,
                                    .n_samples = 4000,
                                    .c_lo = lo[i],
                                    .c_hi = hi[i],
                                    .seed = 11 + (unsigned)i};
        const char *p = gp_mock_path(m, name, i);
        GP_ASSERT(gp_mock_fields_write(p, &mf) == 0);
        gp_mock_input(m, "fields", p, "c_bar", cb[i]);
    }
    int rc = gp_mock_run(m, "fitflux", NULL);
    GP_ASSERT_MSG(rc == GP_OK, "fitflux: %s", gp_mock_error(m));
    double A = gp_mock_metric(m, "A"), B = gp_mock_metric(m, "B");
    double seA = gp_mock_metric(m, "se_A"), seB = gp_mock_metric(m, "se_B");
    printf("  A = %.4f +- %.4f, B = %.4f +- %.4f, c_eq = %.4f\n", A, seA, B, seB,
           gp_mock_metric(m, "c_eq"));
    GP_ASSERT(fabs(A - 0.5) < fmax(3 * seA, 0.02));
    GP_ASSERT(fabs(B + 1) < fmax(3 * seB, 0.04));
    GP_ASSERT_ABS(gp_mock_metric(m, "c_eq"), 0.5, 0.02);
    GP_ASSERT_EQ_INT(gp_mock_metric(m, "c_eq_kind"), 0);
    GP_ASSERT_REL(gp_mock_metric(m, "Phibar2"), A * A / 30 + A * B / 30 + B * B / 105, 1e-12);
    json_error_t je;
    json_t *j = json_load_file(gp_mock_output(m, "fit"), 0, &je);
    GP_ASSERT(j);
    GP_ASSERT_STREQ(json_string_value(json_object_get(j, "schema")), "granpipe.fit/1");
    GP_ASSERT_STREQ(json_string_value(json_object_get(j, "c_eq_kind")), "interior");
    GP_ASSERT_ABS(json_number_value(json_object_get(j, "R_rho")), 3, 0);
    GP_ASSERT(json_array_size(json_object_get(j, "bins")) >= 45);
    GP_ASSERT(json_array_size(json_object_get(j, "bins_small")) >= 45);
    GP_ASSERT_EQ_INT(json_array_size(json_object_get(j, "inputs")), 3);
    json_decref(j);
    gp_mock_free(m);
}

GP_TEST(fitflux_no_samples)
{
    struct gp_mock *m = gp_mock_new("fitflux0");
    struct gp_mock_fields mf = {.c_bar = 0.2, .R_d = 2, .R_rho = 3, .n_samples = 0};
    const char *p = gp_mock_path(m, "e.h5", 0);
    GP_ASSERT(gp_mock_fields_write(p, &mf) == 0);
    gp_mock_input(m, "fields", p, NULL, 0);
    GP_ASSERT_EQ_INT(gp_mock_run(m, "fitflux", NULL), GP_EINVAL);
    GP_ASSERT_CONTAINS(gp_mock_error(m), "no flux samples");
    gp_mock_free(m);
}

GP_TEST_MAIN(fitflux_three_feeds, fitflux_no_samples)
