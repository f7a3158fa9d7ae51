/*
 * test_stage_report.c: the `report` stage produces a self-contained HTML page whose figures are
 * embedded twice, as SVG (the image) and PNG (a download link), each marked with its data-file
 * name, from a fit (with per-species bins), two DEM heap fields files and a continuum one with
 * deposits (one figure, every curve named in its legend and alt text) and a tumbler fields file
 * with a core series; a fit with c_eq_wide and a validation table with skipped checks give
 * warnings in the header; no inputs still gives a valid page. GP_REPORT_KEEP=FILE keeps the
 * first page (test_report_render.sh renders it in Chromium).
 */
#include "gp_mock_fields.h"
#include "gp_mock_host.h"
#include "gp_test.h"

static char *slurp(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long sz = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *b = calloc((size_t)sz + 1, 1);
    *n = fread(b, 1, (size_t)sz, f);
    fclose(f);
    return b;
}

static size_t count(const char *h, const char *needle)
{
    size_t n = 0;
    for (const char *p = h; (p = strstr(p, needle)); p++) n++;
    return n;
}

GP_TEST(report_figures)
{
    struct gp_mock *m = gp_mock_new("report");
    const char *fp = gp_mock_path(m, "fit.json", 0);
    FILE *f = fopen(fp, "w");
    fputs("{\"R_d\":2,\"R_rho\":3,\"A\":0.5,\"B\":-1,\"se_A\":0.01,\"se_B\":0.02,\"c_eq\":0.5,"
          "\"se_c_eq\":0.01,\"c_eq_kind\":\"interior\",\"Phibar2\":0.0012,\"n_samples\":100,"
          "\"task_key\":\"abc\",\"bins_large\":[{\"c\":0.2,\"phi\":-0.05,\"sd\":0.01,\"n\":5},"
          "{\"c\":0.8,\"phi\":0.04,\"sd\":0.01,\"n\":5}],\"bins_small\":[{\"c\":0.2,\"phi\":0.05,"
          "\"sd\":0.01,\"n\":5}]}",
          f);
    fclose(f);
    gp_mock_input(m, "fit", fp, NULL, 0);
    double dep[50], dep2[50], depc[50], core[30];
    for (int k = 0; k < 50; k++)
        dep[k] = 0.3 - 0.2 * k / 49.0, dep2[k] = 0.5 - 0.2 * k / 49.0,
        depc[k] = 0.29 - 0.18 * k / 49.0;
    for (int k = 0; k < 30; k++) core[k] = 0.3 + 0.2 * (1 - exp(-k / 5.0));
    struct gp_mock_fields h = {
        .frame = "heap", .c_bar = 0.2, .R_d = 2, .R_rho = 3, .dep_c = dep, .L = 0.5};
    struct gp_mock_fields h2 = {
        .frame = "heap", .c_bar = 0.4, .R_d = 2, .R_rho = 3, .dep_c = dep2, .L = 0.5};
    struct gp_mock_fields hc = {.frame = "heap",
                                .source = "continuum",
                                .c_bar = 0.2,
                                .R_d = 2,
                                .R_rho = 3,
                                .dep_c = depc,
                                .L = 0.5};
    struct gp_mock_fields t = {
        .frame = "tumbler", .c_bar = 0.3, .R_d = 2, .R_rho = 3, .core_c = core, .n_core = 30};
    const char *ph = gp_mock_path(m, "h.h5", 1), *pt = gp_mock_path(m, "t.h5", 2);
    const char *ph2 = gp_mock_path(m, "h2.h5", 3), *phc = gp_mock_path(m, "hc.h5", 0);
    GP_ASSERT(gp_mock_fields_write(ph, &h) == 0 && gp_mock_fields_write(pt, &t) == 0);
    GP_ASSERT(gp_mock_fields_write(ph2, &h2) == 0 && gp_mock_fields_write(phc, &hc) == 0);
    gp_mock_input(m, "fields", ph, NULL, 0);
    gp_mock_input(m, "fields", ph2, NULL, 0);
    gp_mock_input(m, "fields", pt, NULL, 0);
    gp_mock_input(m, "continuum", phc, NULL, 0);
    /* a contours table: c_eq = 0.2 + 0.1 i over a 4x3 grid, one iso-line of the primary method
     * and one of another (dashed), a minimum-segregation curve */
    const char *cp = gp_mock_path(m, "contours.json", 2);
    f = fopen(cp, "w");
    fputs("{\"method\":\"tps\",\"rows\":[[1.5,2],[2.5,4]],\"methods\":[{\"method\":\"tps\","
          "\"grid\":{\"nx\":4,\"ny\":3,\"R_d0\":1,\"R_d1\":3,\"R_rho0\":1,\"R_rho1\":5,"
          "\"c_eq\":[0.2,0.3,0.4,0.5,0.2,0.3,0.4,0.5,0.2,0.3,0.4,null],"
          "\"Phibar2\":[1,2,3,4,1,2,3,4,1,2,3,4]},\"isolines\":[{\"level\":0.3,\"lines\":"
          "[{\"R_d\":[1.67,1.67],\"R_rho\":[1,5],\"closed\":false}]},{\"level\":0.4,"
          "\"method\":\"cubic\",\"lines\":[{\"R_d\":[2.3,2.4],\"R_rho\":[1,5]}]}],"
          "\"minseg\":{\"R_d\":[1.2,1.3,1.4],\"R_rho\":[1,3,5],\"Phibar2\":[1,1,1]}}]}",
          f);
    fclose(f);
    gp_mock_input(m, "contours", cp, NULL, 0);
    int rc = gp_mock_run(m, "report", NULL);
    GP_ASSERT_MSG(rc == GP_OK, "report: %s", gp_mock_error(m));
    size_t n = 0;
    char *html = slurp(gp_mock_output(m, "report"), &n);
    GP_ASSERT(html && n > 1000);
    size_t svgs = count(html, "src=\"data:image/svg+xml;base64,PD94bWwg");
    size_t pngs = count(html, "href=\"data:image/png;base64,iVBORw0KGgo");
    printf("  %zu bytes, %zu embedded SVGs, %zu PNGs\n", n, svgs, pngs);
    /* flux fit, deposits, tumbler core (no sigma_hat in the files), the c_eq and Phibar2 maps */
    GP_ASSERT_EQ_INT(svgs, 5);
    GP_ASSERT_EQ_INT(pngs, 5);
    GP_ASSERT_EQ_INT(count(html, "data-file=\""), 10);
    GP_ASSERT(strstr(html, "data-file=\"map-ceq-1-1.svg\"") && strstr(html, "map-phibar2-1-1"));
    GP_ASSERT_CONTAINS(html, "data-file=\"flux-fit-1.svg\"");
    GP_ASSERT_CONTAINS(html, "data-file=\"deposit.png\"");
    GP_ASSERT_CONTAINS(html, "<!--granpipe:run-->");
    GP_ASSERT_CONTAINS(html, "No warnings"); /* se_c_eq 0.01 is well determined */
    GP_ASSERT(strstr(html, "<th>c<sub>eq</sub> of the fit</th>"));
    /* one deposit figure naming its three curves, in input order (fields, then continuum) */
    GP_ASSERT_EQ_INT(count(html, "alt=\"deposit profiles:"), 1);
    GP_ASSERT_CONTAINS(html, "alt=\"deposit profiles: DEM c\u0304_l = 0.2; DEM c\u0304_l = 0.4; "
                             "continuum c\u0304_l = 0.2\"");
    GP_ASSERT_CONTAINS(html, "alt=\"core series: DEM c\u0304_l = 0.3\"");
    if (getenv("GP_REPORT_KEEP")) { /* GP_REPORT_KEEP=FILE: keep the page to look at */
        FILE *k = fopen(getenv("GP_REPORT_KEEP"), "wb");
        if (k) fwrite(html, 1, n, k), fclose(k);
    }
    GP_ASSERT_CONTAINS(html, "</html>");
    GP_ASSERT_CONTAINS(html, "Provenance");
    GP_ASSERT_CONTAINS(html, "feedbeef");
    free(html);
    gp_mock_free(m);
}

GP_TEST(report_warnings)
{
    struct gp_mock *m = gp_mock_new("reportw");
    const char *fp = gp_mock_path(m, "fit.json", 0), *vp = gp_mock_path(m, "val.json", 1);
    FILE *f = fopen(fp, "w");
    /* se_c_eq alone is small: the fit's own c_eq_wide flag decides */
    fputs("{\"R_d\":1.5,\"R_rho\":4,\"A\":0.1,\"B\":-0.15,\"se_A\":0.09,\"se_B\":0.17,"
          "\"c_eq\":0.276,\"se_c_eq\":0.05,\"c_eq_lo\":0.01,\"c_eq_hi\":0.9,\"c_eq_wide\":true,"
          "\"c_eq_kind\":\"interior\",\"Phibar2\":6e-5,\"n_samples\":100}",
          f);
    fclose(f);
    f = fopen(vp, "w");
    fputs(
        "{\"columns\":[\"check\",\"subject\",\"passed\"],\"rows\":[[\"tumbler_core\",\"x\",true]],"
        "\"n_checks\":1,\"n_passed\":1,\"skipped\":[{\"check\":\"heap_sign\",\"subject\":"
        "\"c_bar=0.25\",\"reason\":\"|c_bar - c_eq| = 0.026 within sign_band 0.05\"}]}",
        f);
    fclose(f);
    gp_mock_input(m, "fit", fp, NULL, 0);
    gp_mock_input(m, "validation", vp, NULL, 0);
    GP_ASSERT_EQ_INT(gp_mock_run(m, "report", NULL), GP_OK);
    size_t n = 0;
    char *html = slurp(gp_mock_output(m, "report"), &n);
    GP_ASSERT(html);
    GP_ASSERT_CONTAINS(html, "ill-determined fit at R<sub>d</sub> = 1.5");
    GP_ASSERT_CONTAINS(html, "(interval 0.01 &ndash; 0.9)");
    GP_ASSERT_CONTAINS(html, "check skipped: <b>heap_sign</b> c_bar=0.25: |c_bar - c_eq| = 0.026");
    GP_ASSERT_CONTAINS(html, "1 of 1 checks passed, 1 skipped");
    GP_ASSERT(gp_mock_metric(m, "n_warnings") == 2);
    free(html);
    /* without c_eq_wide, se_c_eq above ceq_se_max flags the fit; below, it does not */
    const char *over[] = {"ceq_se_max=0.01", NULL};
    f = fopen(fp, "w");
    fputs("{\"R_d\":2,\"R_rho\":1,\"A\":0.1,\"B\":-0.2,\"c_eq\":0.5,\"se_c_eq\":0.05,"
          "\"c_eq_kind\":\"interior\"}",
          f);
    fclose(f);
    GP_ASSERT_EQ_INT(gp_mock_run(m, "report", over), GP_OK);
    GP_ASSERT(gp_mock_metric(m, "n_warnings") == 2); /* the fit and the skipped check */
    GP_ASSERT_EQ_INT(gp_mock_run(m, "report", NULL), GP_OK);
    GP_ASSERT(gp_mock_metric(m, "n_warnings") == 1); /* 0.05 <= 0.1: only the skipped check */
    gp_mock_free(m);
}

GP_TEST(report_empty)
{
    struct gp_mock *m = gp_mock_new("report0");
    GP_ASSERT_EQ_INT(gp_mock_run(m, "report", NULL), GP_OK);
    size_t n = 0;
    char *html = slurp(gp_mock_output(m, "report"), &n);
    GP_ASSERT(html && strstr(html, "</html>"));
    free(html);
    gp_mock_free(m);
}

GP_TEST_MAIN(report_figures, report_warnings, report_empty)
