/*
 * test_stage_contours.c: the `contours` stage on fits sampled from an analytic surface
 * (A = 0.3a - 0.05b + 0.04a^2 - 0.02ab, B = -0.05a - 0.25b + 0.03b^2, a = ln R_d, b = ln R_rho)
 * on a 6 x 6 grid: the table's TPS grid reproduces the analytic c_eq within 0.03 where the
 * analytic c_eq is interior and R_rho > 1.5, iso-lines exist for 0.3..0.7, the
 * minimum-segregation curve is present, and both methods are tabulated.
 */
#include "gp_mock_host.h"
#include "gp_test.h"

#include <jansson.h>

static void ab(double Rd, double Rr, double *A, double *B)
{
    double a = log(Rd), b = log(Rr);
    *A = 0.3 * a - 0.05 * b + 0.04 * a * a - 0.02 * a * b;
    *B = -0.05 * a - 0.25 * b + 0.03 * b * b;
}

GP_TEST(contours_analytic)
{
    struct gp_mock *m = gp_mock_new("contours");
    int k = 0;
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++) {
            double Rd = 1 + 0.4 * i, Rr = 1 + 0.8 * j, A, B;
            ab(Rd, Rr, &A, &B);
            char name[32];
            snprintf(name, sizeof name, "fit%d.json", k++);
            const char *p = gp_mock_path(m, name, 0);
            FILE *f = fopen(p, "w");
            fprintf(f,
                    "{\"schema\":\"granpipe.fit/1\",\"R_d\":%.17g,\"R_rho\":%.17g,\"A\":%.17g,"
                    "\"B\":%.17g,\"se_A\":0.01,\"se_B\":0.01,\"cov_AB\":0,\"task_key\":\"k%d\"}",
                    Rd, Rr, A, B, k);
            fclose(f);
            gp_mock_input(m, "fit", p, NULL, 0);
        }
    int rc = gp_mock_run(m, "contours", NULL);
    GP_ASSERT_MSG(rc == GP_OK, "contours: %s", gp_mock_error(m));
    json_error_t je;
    json_t *t = json_load_file(gp_mock_output(m, "table"), 0, &je);
    GP_ASSERT(t);
    GP_ASSERT_STREQ(json_string_value(json_object_get(t, "schema")), "granpipe.contours/1");
    GP_ASSERT_EQ_INT(json_array_size(json_object_get(t, "rows")), 36);
    json_t *ms = json_object_get(t, "methods");
    GP_ASSERT_EQ_INT(json_array_size(ms), 2);
    json_t *tps = json_array_get(ms, 0), *g = json_object_get(tps, "grid");
    size_t nx = (size_t)json_integer_value(json_object_get(g, "nx"));
    size_t ny = (size_t)json_integer_value(json_object_get(g, "ny"));
    double Rd0 = json_number_value(json_object_get(g, "R_d0")),
           Rd1 = json_number_value(json_object_get(g, "R_d1")),
           Rr0 = json_number_value(json_object_get(g, "R_rho0")),
           Rr1 = json_number_value(json_object_get(g, "R_rho1"));
    json_t *ceq = json_object_get(g, "c_eq");
    double emax = 0;
    size_t nchk = 0;
    for (size_t j = 0; j < ny; j++)
        for (size_t i = 0; i < nx; i++) {
            double Rd = Rd0 + (Rd1 - Rd0) * i / (nx - 1), Rr = Rr0 + (Rr1 - Rr0) * j / (ny - 1);
            double A, B;
            ab(Rd, Rr, &A, &B);
            json_t *v = json_array_get(ceq, j * nx + i);
            if (Rr < 1.5 || !json_is_number(v) || !(A * (A + B) < 0)) continue;
            emax = fmax(emax, fabs(json_number_value(v) - (1 + A / B)));
            nchk++;
        }
    printf("  %zu interior grid vertices, max |c_eq - analytic| = %.4f\n", nchk, emax);
    GP_ASSERT(nchk > 100);
    GP_ASSERT(emax < 0.03);
    json_t *iso = json_object_get(tps, "isolines");
    GP_ASSERT_EQ_INT(json_array_size(iso), 9);
    size_t with_lines = 0;
    for (size_t l = 0; l < 9; l++)
        with_lines += json_array_size(json_object_get(json_array_get(iso, l), "lines")) > 0;
    GP_ASSERT(with_lines >= 5);
    GP_ASSERT(json_array_size(json_object_get(json_object_get(tps, "minseg"), "R_d")) >= 1);
    GP_ASSERT(isfinite(gp_mock_metric(m, "method_max_dc_eq")));
    json_decref(t);
    gp_mock_free(m);
}

GP_TEST(contours_bad_input)
{
    struct gp_mock *m = gp_mock_new("contours0");
    const char *p = gp_mock_path(m, "bad.json", 0);
    FILE *f = fopen(p, "w");
    fputs("{\"A\": 0.1, \"B\": -0.2}", f);
    fclose(f);
    gp_mock_input(m, "fit", p, NULL, 0);
    GP_ASSERT_EQ_INT(gp_mock_run(m, "contours", NULL), GP_EFORMAT);
    GP_ASSERT_CONTAINS(gp_mock_error(m), "R_d");
    gp_mock_free(m);
}

GP_TEST_MAIN(contours_analytic, contours_bad_input)
