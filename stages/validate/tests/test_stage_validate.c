/*
 * test_stage_validate.c: the `validate` stage on constructed inputs: a fit with c_eq = 0.5,
 * heap fields at c_bar = 0.2 (upstream-rich deposit, sigma_hat < 0: pass) and 0.8 with a
 * deliberately wrong-signed deposit (fail), a tumbler core at 0.52 (pass), a continuum deposit
 * equal to the DEM one (pass) and a reference CSV with one matching row within tolerance and
 * one outside (1 pass, 1 fail).
 */
#include "gp_mock_fields.h"
#include "gp_mock_host.h"
#include "gp_test.h"

#include <jansson.h>

GP_TEST(validate_constructed)
{
    struct gp_mock *m = gp_mock_new("validate");
    const char *fp = gp_mock_path(m, "fit.json", 0);
    FILE *f = fopen(fp, "w");
    fputs("{\"R_d\":2,\"R_rho\":3,\"A\":0.5,\"B\":-1,\"c_eq\":0.5,\"se_c_eq\":0.001,"
          "\"c_eq_kind_code\":0}",
          f);
    fclose(f);
    gp_mock_input(m, "fit", fp, NULL, 0);
    double up[50], down[50], core[40];
    for (int k = 0; k < 50; k++) up[k] = 0.3 - 0.2 * k / 49.0, down[k] = up[k] + 0.5;
    for (int k = 0; k < 40; k++) core[k] = 0.52;
    struct gp_mock_fields a = {
        .frame = "heap", .c_bar = 0.2, .R_d = 2, .R_rho = 3, .dep_c = up, .L = 0.5};
    struct gp_mock_fields b = a;
    b.c_bar = 0.8, b.dep_c = down; /* wrong: large-rich upstream although c_bar > c_eq */
    struct gp_mock_fields t = {
        .frame = "tumbler", .c_bar = 0.3, .R_d = 2, .R_rho = 3, .core_c = core, .n_core = 40};
    struct gp_mock_fields c = a;
    c.source = "continuum";
    const char *pa = gp_mock_path(m, "a.h5", 0), *pb = gp_mock_path(m, "b.h5", 1);
    GP_ASSERT(gp_mock_fields_write(pa, &a) == 0 && gp_mock_fields_write(pb, &b) == 0);
    gp_mock_input(m, "fields", pa, NULL, 0);
    gp_mock_input(m, "fields", pb, NULL, 0);
    const char *pt = gp_mock_path(m, "t.h5", 2), *pc = gp_mock_path(m, "c.h5", 3);
    GP_ASSERT(gp_mock_fields_write(pt, &t) == 0);
    gp_mock_input(m, "fields", pt, NULL, 0);
    GP_ASSERT(gp_mock_fields_write(pc, &c) == 0);
    gp_mock_input(m, "continuum", pc, NULL, 0);
    char ref[600], opt[700];
    snprintf(ref, sizeof ref, "%s/ref.csv", gp_mock_dir(m));
    f = fopen(ref, "w");
    fputs("R_d,R_rho,c_eq,source\n2,3,0.53,test\n2,3,0.7,wrong\n9,9,0.1,unmatched\n", f);
    fclose(f);
    snprintf(opt, sizeof opt, "reference=%s", ref);
    const char *ov[] = {opt, NULL};
    int rc = gp_mock_run(m, "validate", ov);
    GP_ASSERT_MSG(rc == GP_OK, "validate: %s", gp_mock_error(m));
    printf("  checks %g, passed %g\n", gp_mock_metric(m, "n_checks"),
           gp_mock_metric(m, "n_passed"));
    GP_ASSERT_EQ_INT(gp_mock_metric(m, "n_checks"), 6);
    GP_ASSERT_EQ_INT(gp_mock_metric(m, "n_passed"), 4);
    GP_ASSERT_EQ_INT(gp_mock_metric(m, "passed"), 0);
    GP_ASSERT_ABS(gp_mock_metric(m, "dev_tumbler_core"), 0.02, 1e-12);
    GP_ASSERT_ABS(gp_mock_metric(m, "dev_reference"), 0.2, 1e-12);
    GP_ASSERT_ABS(gp_mock_metric(m, "dev_continuum_dep"), 0, 1e-15);
    json_error_t je;
    json_t *j = json_load_file(gp_mock_output(m, "table"), 0, &je);
    GP_ASSERT(j);
    GP_ASSERT_EQ_INT(json_array_size(json_object_get(j, "rows")), 6);
    GP_ASSERT_EQ_INT(json_array_size(json_object_get(j, "skipped")), 0);
    GP_ASSERT_EQ_INT(gp_mock_metric(m, "n_skipped"), 0);
    json_decref(j);
    /* a band wider than both heaps' |c_bar - c_eq|: their sign checks are skipped and listed */
    const char *ov2[] = {opt, "sign_band=0.4", NULL};
    GP_ASSERT_EQ_INT(gp_mock_run(m, "validate", ov2), GP_OK);
    GP_ASSERT_EQ_INT(gp_mock_metric(m, "n_checks"), 4);
    GP_ASSERT_EQ_INT(gp_mock_metric(m, "n_skipped"), 2);
    j = json_load_file(gp_mock_output(m, "table"), 0, &je);
    GP_ASSERT(j);
    json_t *sk = json_array_get(json_object_get(j, "skipped"), 0);
    GP_ASSERT_STREQ(json_string_value(json_object_get(sk, "check")), "heap_sign");
    GP_ASSERT_STREQ(json_string_value(json_object_get(sk, "subject")), "R_d=2 R_rho=3 c_bar=0.2");
    GP_ASSERT_CONTAINS(json_string_value(json_object_get(sk, "reason")), "within sign_band = 0.4");
    json_decref(j);
    gp_mock_free(m);
}

GP_TEST(validate_bad_reference)
{
    struct gp_mock *m = gp_mock_new("validate0");
    char ref[600], opt[700];
    snprintf(ref, sizeof ref, "%s/ref.csv", gp_mock_dir(m));
    FILE *f = fopen(ref, "w");
    fputs("a,b\n1,2\n", f);
    fclose(f);
    snprintf(opt, sizeof opt, "reference=%s", ref);
    const char *ov[] = {opt, NULL};
    GP_ASSERT_EQ_INT(gp_mock_run(m, "validate", ov), GP_EFORMAT);
    GP_ASSERT_CONTAINS(gp_mock_error(m), "R_d, R_rho, c_eq");
    gp_mock_free(m);
}

GP_TEST_MAIN(validate_constructed, validate_bad_reference)
