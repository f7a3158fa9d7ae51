/*
 * test_stage_contours.c: the `contours` stage on fits sampled from an analytic surface
 * (A = 0.3a - 0.05b + 0.04a^2 - 0.02ab, B = -0.05a - 0.25b + 0.03b^2, a = ln R_d, b = ln R_rho)
 * on a 6 x 6 grid: the table's TPS grid reproduces the analytic c_eq within 0.03 where the
 * analytic c_eq is interior and R_rho > 1.5, iso-lines exist for 0.3..0.7, the
 * minimum-segregation curve is present, and all three methods are tabulated, each iso-line
 * naming its method. Then the iso_cubic lines on surfaces whose iso-c_eq lines are known: cubics
 * through (1, 1) (recovered coefficients), and non-cubic lines (residuals that say so).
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
    GP_ASSERT_EQ_INT(json_array_size(ms), 3);
    const char *names[3] = {"tps", "cubic", "iso_cubic"};
    for (size_t q = 0; q < 3; q++) {
        json_t *mq = json_array_get(ms, q), *lev;
        GP_ASSERT_STREQ(json_string_value(json_object_get(mq, "method")), names[q]);
        GP_ASSERT(json_object_get(json_object_get(mq, "grid"), "c_eq"));
        size_t li, ki;
        json_t *line;
        json_array_foreach(json_object_get(mq, "isolines"), li, lev)
        {
            GP_ASSERT_STREQ(json_string_value(json_object_get(lev, "method")), names[q]);
            json_array_foreach(json_object_get(lev, "lines"), ki, line)
                GP_ASSERT_STREQ(json_string_value(json_object_get(line, "method")), names[q]);
        }
    }
    GP_ASSERT(isfinite(gp_mock_metric(m, "iso_cubic_max_rms")));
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

/* A surface whose c_eq iso-lines are cubics through (1, 1): with u = R_d - 1, v = R_rho - 1,
   A = v and B = -(p(u) + v) give c_eq = 1 + A/B = p/(p + v), whose level-c line is
   v = (1/c - 1) p(u). p = u - 0.3u^2 + 0.08u^3 (cubic) or u (1 + 0.4 sin 4u) (not a cubic). */
static double iso_p(int wavy, double u)
{
    return wavy ? u * (1 + 0.4 * sin(4 * u)) : u * (1 + u * (-0.3 + 0.08 * u));
}

static json_t *run_iso(int wavy, struct gp_mock **mp)
{
    struct gp_mock *m = gp_mock_new(wavy ? "contours_wavy" : "contours_iso");
    int k = 0;
    for (int i = 0; i < 9; i++)
        for (int j = 0; j < 9; j++) {
            double Rd = 1 + 0.25 * i, Rr = 1 + 0.5 * j, u = Rd - 1, v = Rr - 1;
            char name[32];
            snprintf(name, sizeof name, "fit%d.json", k++);
            const char *p = gp_mock_path(m, name, 0);
            FILE *f = fopen(p, "w");
            fprintf(f,
                    "{\"schema\":\"granpipe.fit/1\",\"R_d\":%.17g,\"R_rho\":%.17g,\"A\":%.17g,"
                    "\"B\":%.17g,\"se_A\":0.01,\"se_B\":0.01,\"cov_AB\":0,\"task_key\":\"k%d\"}",
                    Rd, Rr, v, -(iso_p(wavy, u) + v), k);
            fclose(f);
            gp_mock_input(m, "fit", p, NULL, 0);
        }
    const char *ov[] = {"method=iso_cubic", "levels=[0.3, 0.4, 0.5, 0.6, 0.7, 0.8]", NULL};
    int rc = gp_mock_run(m, "contours", ov);
    if (rc != GP_OK) printf("  contours: %s\n", gp_mock_error(m));
    json_error_t je;
    *mp = m;
    return rc == GP_OK ? json_load_file(gp_mock_output(m, "table"), 0, &je) : NULL;
}

/* The table's iso-cubics from fits on a 9 x 9 grid over [1, 3] x [1, 5]. The tps surface is not
   exact between the points (A, B are smooth but not linear in ln R), and its interpolation error
   moves the contour points: the fitted lines are measured within 0.025 in R_rho of the exact
   iso-lines (tolerance 0.05), rms residuals <= 0.0063 (tolerance 0.01). The three coefficients
   trade off against one another along such a line (measured errors up to 0.19 with the line
   within 0.025), so they are checked on exact fields in test_contours_core, not here. The
   non-cubic surface's rms residual at each level is measured 12 to 30 times the cubic one's and
   must be at least 4 times it. */
GP_TEST(contours_iso_cubic)
{
    struct gp_mock *m, *mw;
    json_t *t = run_iso(0, &m), *tw = run_iso(1, &mw);
    GP_ASSERT(t && tw);
    GP_ASSERT_STREQ(json_string_value(json_object_get(t, "method")), "iso_cubic");
    json_t *iso = json_object_get(json_array_get(json_object_get(t, "methods"), 2), "isolines");
    json_t *isow = json_object_get(json_array_get(json_object_get(tw, "methods"), 2), "isolines");
    GP_ASSERT_EQ_INT(json_array_size(iso), 6);
    double emax = 0, rmax = 0, rmin_w = INFINITY;
    for (size_t l = 0; l < 6; l++) {
        json_t *lev = json_array_get(iso, l), *fit = json_object_get(lev, "fit");
        double c = json_number_value(json_object_get(lev, "level")), kk = 1 / c - 1;
        double ref[3] = {kk, -0.3 * kk, 0.08 * kk}, e = 0;
        GP_ASSERT_MSG(json_is_object(fit), "level %g has no fit", c);
        GP_ASSERT_STREQ(json_string_value(json_object_get(fit, "independent")), "R_d");
        json_t *co = json_object_get(fit, "coefficients");
        for (size_t q = 0; q < 3; q++)
            e = fmax(e, fabs(json_number_value(json_array_get(co, q)) - ref[q]));
        double rms = json_number_value(json_object_get(fit, "rms")), a[3], dl = 0;
        for (size_t q = 0; q < 3; q++) a[q] = json_number_value(json_array_get(co, q));
        double tmax = json_number_value(json_object_get(fit, "t_max"));
        for (int q = 0; q <= 100; q++) { /* fitted line against the exact iso-line */
            double u = tmax * q / 100;
            dl = fmax(dl, fabs(u * (a[0] + u * (a[1] + u * a[2])) - kk * iso_p(0, u)));
        }
        json_t *fw = json_object_get(json_array_get(isow, l), "fit");
        double rms_w = json_number_value(json_object_get(fw, "rms"));
        printf("  level %.1f: a %.4f %.4f %.4f (max err %.4f), line off by <= %.4f in R_rho, rms "
               "%.4f; non-cubic rms %.4f\n",
               c, a[0], a[1], a[2], e, dl, rms, rms_w);
        emax = fmax(emax, dl), rmax = fmax(rmax, rms);
        GP_ASSERT_MSG(rms_w >= 4 * rms, "level %g: non-cubic rms %g vs cubic %g", c, rms_w, rms);
        rmin_w = fmin(rmin_w, rms_w);
        /* the tabulated line starts at (1, 1) and follows the fit */
        json_t *line = json_array_get(json_object_get(lev, "lines"), 0);
        GP_ASSERT_EQ_INT(json_array_size(json_object_get(line, "R_d")), 41);
        GP_ASSERT_ABS(json_number_value(json_array_get(json_object_get(line, "R_d"), 0)), 1, 0);
        GP_ASSERT_ABS(json_number_value(json_array_get(json_object_get(line, "R_rho"), 0)), 1, 0);
    }
    GP_ASSERT(emax < 0.05 && rmax < 0.01);
    GP_ASSERT(gp_mock_metric(mw, "iso_cubic_max_rms") >= rmin_w);
    GP_ASSERT_ABS(gp_mock_metric(m, "iso_cubic_max_rms"), rmax, 1e-12);
    json_decref(t);
    json_decref(tw);
    gp_mock_free(m);
    gp_mock_free(mw);
}

GP_TEST_MAIN(contours_analytic, contours_bad_input, contours_iso_cubic)
