/*
 * test_dem_heap.c: dem.heap on a small heap (W = 6 cm, W_f = 1 cm, T = 7.5 mm, q = 2.4 cm2/s so
 * v_r = q/W = 4 mm/s as in the paper, 3/1.5 mm particles, R_rho = 4, c_l = 0.5, 6 s). Checks:
 * the fitted surface rises at q/W within 10% over the second half, q being the bulk rate of the
 * fed solids at the measured solid fraction of the deposit (metric v_r_ratio_bulk; v_r_ratio,
 * against the nominal q with feed_phi = 0.6, is printed); the repose angle lies in
 * 20..35 deg; mass balance: every fed particle is in the deposit, inside the domain, and the
 * fed solid volume is feed_phi q T t within 3%; particles were frozen; the trajectory carries
 * the free-surface history and the deposit every particle; no particle moves inside the fixed
 * deposit (a mobile particle downstream of the feed zone deeper than the archive depth is frozen
 * with the deposit, so none lies 2 d_l deeper still in any frame), and none falls through the
 * deposit under the feed zone (none there that deep moves faster than 0.3 m/s).
 */
#include "dem_test_util.h"
#include "gp_mock_host.h"
#include "gp_test.h"

#include <math.h>
#include <stdlib.h>

/* Mobile particles at x0 <= x < x1 deeper than depth below their station's surface (stations
 * of equal width over [0, W]) and faster than vmin, summed over the frames of the second half;
 * the fastest is printed. */
static long deep_mobile(const char *tr, double W, double depth, double x0, double x1, double vmin)
{
    size_t nt, ns, nh, d[3], dh[3];
    double *ft = dem_test_read(tr, "/particles/all/position/time", &nt, d);
    double *st = dem_test_read(tr, "/observables/free_surface/time", &ns, d);
    double *ht = dem_test_read(tr, "/observables/free_surface/height", &nh, dh);
    if (!ft || !st || !ht || dh[0] != ns) return -1;
    const size_t k = dh[1];
    long bad = 0;
    double vmax = 0;
    for (size_t t = nt / 2; t < nt; t++) {
        size_t s = 0; /* the surface sample at the frame's time */
        while (s + 1 < ns && fabs(st[s + 1] - ft[t]) < fabs(st[s] - ft[t])) s++;
        size_t n, nv, nf;
        double *x = dem_test_frame(tr, "/particles/all/position/value", t, &n);
        double *v = dem_test_frame(tr, "/particles/all/velocity/value", t, &nv);
        double *fz = dem_test_frame(tr, "/particles/all/frozen/value", t, &nf);
        if (!x || !v || !fz || nv != n || nf != n) return -1;
        for (size_t i = 0; i < n; i++) {
            long col = (long)floor(x[3 * i] / (W / (double)k));
            if (fz[i] != 0 || x[3 * i] < x0 || x[3 * i] >= x1 || col < 0 || col >= (long)k)
                continue;
            const double top = ht[s * k + (size_t)col];
            if (!isfinite(top) || x[3 * i + 2] >= top - depth) continue;
            const double speed = sqrt(v[3 * i] * v[3 * i] + v[3 * i + 1] * v[3 * i + 1] +
                                      v[3 * i + 2] * v[3 * i + 2]);
            if (speed <= vmin) continue;
            bad++;
            vmax = fmax(vmax, speed);
        }
        free(x), free(v), free(fz);
    }
    printf("mobile particles faster than %g m/s deeper than %g m in %g <= x < %g: %ld (fastest "
           "%.3f m/s)\n",
           vmin, depth, x0, x1, bad, vmax);
    free(ft), free(st), free(ht);
    return bad;
}

GP_TEST(heap_rise_angle_mass)
{
    struct gp_mock *m = gp_mock_new("heap");
    const char *sp = gp_mock_path(m, "species.json", 0);
    dem_test_species(sp, 3e-3, 2, 4, 0.5);
    gp_mock_input(m, "species", sp, NULL, 0);
    const char *ov[] = {"W=0.06",     "W_f=0.01",           "T=0.0075", "q=2.4e-4",
                        "duration=6", "freeze_depth=0.012", NULL};
    int rc = gp_mock_run(m, "dem:dem.heap", ov);
    GP_ASSERT_MSG(rc == GP_OK, "run failed: %s", gp_mock_error(m));
    double ratio = gp_mock_metric(m, "v_r_ratio_bulk"),
           angle = gp_mock_metric(m, "repose_angle_deg");
    printf("phi_deposit %.3f, v_r/(q/W) nominal %.3f\n", gp_mock_metric(m, "phi_deposit"),
           gp_mock_metric(m, "v_r_ratio"));
    printf("particles %g fed %g frozen %g v_r/(q_bulk/W) %.3f angle %.2f deg delta %.4g m "
           "volume ratio %.4f wall %.1f s\n",
           gp_mock_metric(m, "particles"), gp_mock_metric(m, "fed"), gp_mock_metric(m, "frozen"),
           ratio, angle, gp_mock_metric(m, "delta"), gp_mock_metric(m, "feed_volume_ratio"),
           gp_mock_metric(m, "wall_s"));
    GP_ASSERT_MSG(fabs(ratio - 1) <= 0.10, "surface rises at %.3f q/W", ratio);
    GP_ASSERT_MSG(angle >= 20 && angle <= 35, "repose angle %.2f deg", angle);
    GP_ASSERT(gp_mock_metric(m, "fed") == gp_mock_metric(m, "particles"));
    GP_ASSERT(gp_mock_metric(m, "outside") == 0);
    GP_ASSERT_ABS(gp_mock_metric(m, "feed_volume_ratio"), 1.0, 0.03);
    GP_ASSERT(gp_mock_metric(m, "frozen") > 0);
    size_t n, d[3];
    double *ang =
        dem_test_read(gp_mock_output(m, "trajectory"), "/observables/free_surface/angle", &n, d);
    GP_ASSERT(ang && n > 50);
    free(ang);
    double *pos = dem_test_read(gp_mock_output(m, "deposit"), "/deposit/position", &n, d);
    GP_ASSERT(pos && d[0] == (size_t)gp_mock_metric(m, "particles") && d[1] == 3);
    free(pos);
    /* archive depth freeze_depth + 2 d_l, 2 d_l deeper; downstream of W_f + 2 d_l */
    const char *tr = gp_mock_output(m, "trajectory");
    GP_ASSERT(deep_mobile(tr, 0.06, 0.012 + 4 * 3e-3, 0.01 + 6e-3, 0.06, 0) == 0);
    /* under the feed zone nothing is archived: nothing falls through the deposit there (0.3 m/s
     * is a free fall of 4.6 mm; inside the static packing nothing moves that fast) */
    GP_ASSERT(deep_mobile(tr, 0.06, 0.012 + 4 * 3e-3, 0, 0.01 + 6e-3, 0.3) == 0);
    gp_mock_free(m);
}

GP_TEST_MAIN(heap_rise_angle_mass)
