/*
 * test_stage_report.c: the `report` stage produces a non-empty self-contained HTML page with
 * embedded PNG figures from a fit (with per-species bins), two DEM heap fields files and a
 * continuum one with deposits (one figure, every curve named in its legend and alt text) and a
 * tumbler fields file with a core series; no inputs still gives a valid page.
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
    int rc = gp_mock_run(m, "report", NULL);
    GP_ASSERT_MSG(rc == GP_OK, "report: %s", gp_mock_error(m));
    size_t n = 0;
    char *html = slurp(gp_mock_output(m, "report"), &n);
    GP_ASSERT(html && n > 1000);
    size_t imgs = count(html, "src=\"data:image/png;base64,iVBORw0KGgo");
    printf("  %zu bytes, %zu embedded PNGs\n", n, imgs);
    GP_ASSERT_EQ_INT(imgs, 3);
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

GP_TEST_MAIN(report_figures, report_empty)
