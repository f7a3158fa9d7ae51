/*
 * test_dem_segregation.c: segregation directions on small heaps (W = 6 cm, 5 s, c_l = 0.5).
 * A size-only mixture (R_d = 2, R_rho = 1) deposits its large particles downstream; a
 * density-only mixture (R_d = 1, R_rho = 4) deposits its large (= heavy) ones upstream. The
 * measure: large-particle volume concentration of the deposit in the downstream half of
 * W_f <= x <= W minus that in the upstream half (printed; sign checked, |difference| > 0.03).
 */
#include "dem_test_util.h"
#include "gp_mock_host.h"
#include "gp_test.h"

#include <math.h>
#include <stdlib.h>

static double downstream_excess(double R_d, double R_rho, const char *tag)
{
    struct gp_mock *m = gp_mock_new(tag);
    const char *sp = gp_mock_path(m, "species.json", 0);
    dem_test_species(sp, 3e-3, R_d, R_rho, 0.5);
    gp_mock_input(m, "species", sp, NULL, 0);
    const char *ov[] = {"W=0.06",     "W_f=0.01",           "T=0.0075", "q=2.4e-4",
                        "duration=5", "freeze_depth=0.012", NULL};
    int rc = gp_mock_run(m, "dem:dem.heap", ov);
    if (rc != GP_OK) {
        printf("run failed: %s\n", gp_mock_error(m));
        gp_mock_free(m);
        return NAN;
    }
    const char *dep = gp_mock_output(m, "deposit");
    size_t n, n2, n3, d[3];
    double *x = dem_test_read(dep, "/deposit/position", &n, d);
    double *s = dem_test_read(dep, "/deposit/species", &n2, d);
    double *dia = dem_test_read(dep, "/deposit/diameter", &n3, d);
    double v[2][2] = {{0, 0}, {0, 0}}, xm = 0.5 * (0.01 + 0.06);
    for (size_t i = 0; x && s && dia && i < n2; i++) {
        if (x[3 * i] < 0.01) continue;
        int half = x[3 * i] > xm, spc = s[i] != 0;
        v[half][spc] += dia[i] * dia[i] * dia[i];
    }
    double cu = v[0][0] / (v[0][0] + v[0][1]), cd = v[1][0] / (v[1][0] + v[1][1]);
    printf("R_d %g R_rho %g: c_l upstream %.3f downstream %.3f (wall %.1f s)\n", R_d, R_rho, cu, cd,
           gp_mock_metric(m, "wall_s"));
    free(x), free(s), free(dia);
    gp_mock_free(m);
    return cd - cu;
}

GP_TEST(size_only_large_downstream)
{
    double e = downstream_excess(2, 1, "seg-size");
    GP_ASSERT_MSG(e > 0.03, "downstream excess of large particles %.3f", e);
}

GP_TEST(density_only_heavy_upstream)
{
    double e = downstream_excess(1, 4, "seg-dens");
    GP_ASSERT_MSG(e < -0.03, "downstream excess of large (heavy) particles %.3f", e);
}

GP_TEST_MAIN(size_only_large_downstream, density_only_heavy_upstream)
