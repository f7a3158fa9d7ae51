/*
 * test_dem_heap_feed.c: dem.heap's gentle feed on a small heap (W = 6 cm, W_f = 1.2 cm,
 * T = 7.5 mm, q = 2.4 cm2/s, 3/1.5 mm particles, R_rho = 4, c_l = 0.5, 4 s). The feed boxes
 * (2 d_l tall) follow the surface a gap of d_l above it, so a fed particle falls at most
 * gap + box + the drop across its column + a hollow of the rough surface (d_l + 2 d_l +
 * w tan(beta) + d_l < 6 d_l; the table's 5 % size spread makes the largest particles 1.05 d_l):
 * fall_max must stay below 6 d_l and the impact speed below sqrt(feed_v^2 + 2 g 6 d_l)
 * (0.61 m/s; the former
 * stacked boxes let particles fall ~14 cm and hit at up to ~1.7 m/s). Mass balance: the fed
 * solid volume is feed_phi q T t within 3 % and every fed particle is in the domain; the surface
 * rises at q/W within 20 % over 2-4 s (the bulk rate at the measured deposit solid fraction; the
 * 6 s heap of test_stage_dem_heap holds it to 10 %); and fewer than 5 % of the fed particles are
 * found more than d_l above the surface downstream of W_f + 3 d_l within 0.2 s of their
 * insertion (bounced); the former stacked boxes fail the fall, impact and bounce bounds here.
 */
#include "dem_test_util.h"
#include "gp_mock_host.h"
#include "gp_test.h"

#include <math.h>
#include <stdlib.h>

GP_TEST(heap_feed_gentle)
{
    struct gp_mock *m = gp_mock_new("heap_feed");
    const char *sp = gp_mock_path(m, "species.json", 0);
    const double d_l = 3e-3, feed_v = 0.15;
    dem_test_species(sp, d_l, 2, 4, 0.5);
    gp_mock_input(m, "species", sp, NULL, 0);
    const char *ov[] = {"W=0.06",     "W_f=0.012",          "T=0.0075",    "q=2.4e-4",
                        "duration=4", "freeze_depth=0.012", "feed_v=0.15", NULL};
    int rc = gp_mock_run(m, "dem:dem.heap", ov);
    GP_ASSERT_MSG(rc == GP_OK, "run failed: %s", gp_mock_error(m));
    double fall = gp_mock_metric(m, "fall_max"), vmax = gp_mock_metric(m, "impact_v_max");
    double vbound = sqrt(feed_v * feed_v + 2 * 9.81 * 6 * d_l);
    printf("impacts %g: speed mean %.3f max %.3f m/s (bound %.3f), fall mean %.4f max %.4f m, "
           "bounced %g (%.4f)\n",
           gp_mock_metric(m, "impact_n"), gp_mock_metric(m, "impact_v_mean"), vmax, vbound,
           gp_mock_metric(m, "fall_mean"), fall, gp_mock_metric(m, "bounced"),
           gp_mock_metric(m, "bounced_fraction"));
    printf("fed %g, volume ratio %.4f, v_r/(q_bulk/W) %.3f, v_r/(q/W) %.3f, angle %.2f deg\n",
           gp_mock_metric(m, "fed"), gp_mock_metric(m, "feed_volume_ratio"),
           gp_mock_metric(m, "v_r_ratio_bulk"), gp_mock_metric(m, "v_r_ratio"),
           gp_mock_metric(m, "repose_angle_deg"));
    GP_ASSERT(gp_mock_metric(m, "impact_n") > 0.9 * gp_mock_metric(m, "fed"));
    GP_ASSERT_MSG(fall < 6 * d_l, "a particle fell %.4f m", fall);
    GP_ASSERT_MSG(vmax < vbound, "impact at %.3f m/s", vmax);
    GP_ASSERT(gp_mock_metric(m, "bounced_fraction") < 0.05);
    GP_ASSERT_ABS(gp_mock_metric(m, "feed_volume_ratio"), 1.0, 0.03);
    GP_ASSERT(gp_mock_metric(m, "outside") == 0);
    GP_ASSERT(gp_mock_metric(m, "fed") == gp_mock_metric(m, "particles"));
    GP_ASSERT_ABS(gp_mock_metric(m, "v_r_ratio_bulk"), 1.0, 0.2);
    gp_mock_free(m);
}

GP_TEST_MAIN(heap_feed_gentle)
