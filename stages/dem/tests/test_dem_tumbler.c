/*
 * test_dem_tumbler.c: dem.tumbler on a small drum (r0 = 2.5 cm, L_y = 1.2 cm, 3/2 mm particles,
 * R_rho = 4, c_l = 0.3, Froude number of the paper, 1 revolution). Checks: no particle lost;
 * the free surface is flat (rms of the column tops about the fitted line < d_l) at a steady
 * angle (sd over the second half < 4 deg, mean in 15..45 deg); solid-body rotation in the bed
 * (particles with r < 0.85 r0 more than 0.55 r0 below the fitted surface line, last 5 frames:
 * their rotation rate sum(r x v)_y / sum(r^2) is Omega within 10%, and the mean |v - Omega x r|
 * is below 25% of the mean Omega r); the trajectory is H5MD with step/time, units and the
 * tumbler attributes; its positions and velocities lie on the grids of their stated quanta and
 * it takes under 12 bytes per particle-frame; the task logs the engine's speed; its progress
 * never goes back and ends with the trajectory write, reported frame by frame.
 */
#include "dem_test_util.h"
#include "gp_mock_host.h"
#include "gp_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define R0 0.025

GP_TEST(tumbler_small_drum)
{
    struct gp_mock *m = gp_mock_new("tumbler");
    const char *sp = gp_mock_path(m, "species.json", 0);
    dem_test_species(sp, 3e-3, 1.5, 4, 0.3);
    gp_mock_input(m, "species", sp, NULL, 0);
    const char *ov[] = {"r0=0.025",   "L_y=0.012",     "rpm=17.3", "rotations=1",
                        "settle=0.3", "frame_dt=0.05", NULL};
    int rc = gp_mock_run(m, "dem:dem.tumbler", ov);
    GP_ASSERT_MSG(rc == GP_OK, "run failed: %s", gp_mock_error(m));
    printf("particles %g wall %g lost %g angle %.2f deg (sd %.2f) rms %.3g m Fr %.4g wall %.1f s\n",
           gp_mock_metric(m, "particles"), gp_mock_metric(m, "wall_particles"),
           gp_mock_metric(m, "lost"), gp_mock_metric(m, "angle_deg"),
           gp_mock_metric(m, "angle_sd_deg"), gp_mock_metric(m, "surface_rms"),
           gp_mock_metric(m, "froude"), gp_mock_metric(m, "wall_s"));
    GP_ASSERT(strstr(gp_mock_log(m), "particle-steps/s over ") != NULL); /* the speed report */
    GP_ASSERT(gp_mock_metric(m, "lost") == 0);
    GP_ASSERT(gp_mock_metric(m, "particles") > 500);
    double a = gp_mock_metric(m, "angle_deg");
    GP_ASSERT_MSG(a > 15 && a < 45, "dynamic angle %.2f deg", a);
    GP_ASSERT(gp_mock_metric(m, "angle_sd_deg") < 4);
    GP_ASSERT(gp_mock_metric(m, "surface_rms") < 3e-3);
    const char *tr = gp_mock_output(m, "trajectory");
    GP_ASSERT(tr != NULL);
    size_t nt, dims[3];
    double *time = dem_test_read(tr, "/particles/all/position/time", &nt, dims);
    GP_ASSERT(time && nt > 10);
    /* progress: never backwards, the trajectory write last, frame by frame, ending at 1 */
    const struct gp_mock_progress *pr = gp_mock_progress(m);
    char want[128];
    snprintf(want, sizeof want, "writing the trajectory: frame %zu of %zu", nt, nt);
    printf("progress: %zu reports, write from %.3f ('%s') to '%s', last %.3f\n", pr->reports,
           pr->at_first_writing, pr->first_writing_note, pr->last_writing_note, pr->last);
    GP_ASSERT(pr->backwards == 0 && pr->out_of_range == 0);
    GP_ASSERT(pr->last == 1.0);
    GP_ASSERT(strncmp(pr->first_writing_note, "writing the trajectory: frame 1 of ", 35) == 0);
    GP_ASSERT_MSG(strcmp(pr->last_writing_note, want) == 0, "last write note '%s'",
                  pr->last_writing_note);
    GP_ASSERT(pr->at_first_writing > 0.9 && pr->at_first_writing < 1.0);
    double omega = dem_test_attr(tr, "/parameters/granpipe", "omega");
    GP_ASSERT_REL(omega, 17.3 * 2 * M_PI / 60, 1e-12);
    GP_ASSERT_REL(dem_test_attr(tr, "/parameters/granpipe", "r0"), R0, 1e-12);
    /* solid-body rotation in the bed, over the last 5 frames */
    double err = 0, ref = 0, ar = a * M_PI / 180, lz = 0, r2 = 0;
    size_t cnt = 0;
    for (size_t t = nt - 5; t < nt; t++) {
        size_t n, n2;
        double *x = dem_test_frame(tr, "/particles/all/position/value", t, &n);
        double *v = dem_test_frame(tr, "/particles/all/velocity/value", t, &n2);
        GP_ASSERT(x && v && n == n2);
        for (size_t i = 0; i < n; i++) {
            double px = x[3 * i], pz = x[3 * i + 2], r = hypot(px, pz);
            double depth = (-tan(ar) * px - pz) * cos(ar); /* below the surface line */
            if (r > 0.85 * R0 || depth < 0.55 * R0) continue;
            double ux = omega * pz, uz = -omega * px;
            err += hypot(v[3 * i] - ux, v[3 * i + 2] - uz), ref += omega * r, cnt++;
            lz += pz * v[3 * i] - px * v[3 * i + 2], r2 += r * r;
        }
        free(x), free(v);
    }
    double w_bed = lz / r2;
    printf("solid-body check: %zu samples, bed rotation rate %.4f of Omega, mean |v - Omega x r| "
           "/ (Omega r) = %.3f\n",
           cnt, w_bed / omega, err / ref);
    GP_ASSERT(cnt > 50);
    GP_ASSERT_MSG(fabs(w_bed / omega - 1) < 0.1, "bed rotates at %.4f Omega", w_bed / omega);
    GP_ASSERT_MSG(err / ref < 0.25, "bed deviates from solid-body rotation by %.3f", err / ref);
    /* the stored values are multiples of the stated quanta (to float32 rounding) */
    double q = dem_test_attr(tr, "/particles/all/position/value", "quantum");
    double qv = dem_test_attr(tr, "/particles/all/velocity/value", "quantum");
    GP_ASSERT(q > 0 && q <= 1e-5 && qv > 0 && qv <= 1e-4);
    size_t nl, nv;
    double *xl = dem_test_frame(tr, "/particles/all/position/value", nt - 1, &nl);
    double *vl = dem_test_frame(tr, "/particles/all/velocity/value", nt - 1, &nv);
    GP_ASSERT(xl && vl && nl == nv);
    double off = 0, offv = 0;
    for (size_t k = 0; k < 3 * nl; k++) {
        off = fmax(off, fabs(xl[k] - q * round(xl[k] / q)));
        offv = fmax(offv, fabs(vl[k] - qv * round(vl[k] / qv)));
    }
    printf("last frame: max distance to the grid %.3g m (quantum %g), %.3g m/s (quantum %g)\n", off,
           q, offv, qv);
    GP_ASSERT(off < 1e-8 && offv < 1e-7);
    free(xl), free(vl);
    FILE *fp = fopen(tr, "rb");
    GP_ASSERT(fp && fseek(fp, 0, SEEK_END) == 0);
    double bpf = (double)ftell(fp) / ((double)nt * (double)nl);
    fclose(fp);
    printf("trajectory: %.2f bytes per particle-frame (%zu frames, %zu particles)\n", bpf, nt, nl);
    GP_ASSERT_MSG(bpf < 12, "trajectory takes %.2f bytes per particle-frame", bpf);
    free(time);
    gp_mock_free(m);
}

GP_TEST_MAIN(tumbler_small_drum)
