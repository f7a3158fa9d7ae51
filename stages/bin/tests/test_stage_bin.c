/*
 * test_stage_bin.c: the `bin` stage on a synthetic heap trajectory written as H5MD here: a
 * flowing layer -h < z' < 0 in the rotated, rising frame with u = U0 (1 + z'/h) (shear U0/h),
 * c_l = 0.2 + 0.6 (-z'/h), segregation velocities w_l = W0 (1 - c), w_s = -W0 c (mixture
 * w = 0), over a bed with c_l = 0.3 + 0.4 x'/L. Checks recovered c, shear, the flux samples (a
 * joint fit gives A = W0/(U0/h d_s), B = 0), the measured frame angle and the deposit sigma_hat;
 * and a layered deposit binned by the lab column it was laid down in. The coarse-graining
 * kernels: they integrate to 1 with the stated standard deviation, conserve each particle's
 * volume over the grid, and on the synthetic heap recover c, shear and the flux like the cells;
 * the time blocks sum to the window totals. The volume weights use each row's own diameter.
 */
#include "gp_mock_host.h"
#include "gp_stageio.h"
#include "gp_test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define D_S   1.0e-3
#define D_L   2.0e-3
#define H     0.01
#define U0    0.2
#define W0    0.002
#define ALPHA 0.3
#define W_    0.2
#define WF    0.02
#define TT    0.01
#define VR    0.004
#define NF    16

static double rnd(unsigned long long *s)
{
    *s = *s * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(*s >> 11) / 9007199254740992.0;
}

static double gauss(unsigned long long *s)
{
    double a = rnd(s) + 1e-300, b = rnd(s);
    return sqrt(-2 * log(a)) * cos(2 * M_PI * b);
}

/* The synthetic heap; the large rows' own diameter is d_l_row (the d_l attribute stays D_L). */
static void write_heap_sized(const char *path, size_t n, double d_l_row)
{
    double L = (W_ - WF) / cos(ALPHA);
    hid_t f = gp_h5_create(path);
    float *pos = malloc(NF * n * 3 * sizeof(float)), *vel = malloc(NF * n * 3 * sizeof(float));
    int *sp = malloc(n * sizeof(int));
    double *dia = malloc(n * sizeof(double)), time[NF];
    unsigned long long s = 42;
    double vl = M_PI * D_L * D_L * D_L / 6, vs = M_PI * D_S * D_S * D_S / 6;
    /* equal volume of both species overall (the mean of c over the domain is 1/2), so the
     * rows are 1/9 large, 8/9 small; each frame draws a row's position from the density of its
     * species, c(x) for large and 1 - c(x) for small (rejection sampling) */
    for (size_t i = 0; i < n; i++) sp[i] = i % 9 == 0 ? 0 : 1;
    (void)vl, (void)vs;
    for (int t = 0; t < NF; t++) {
        time[t] = 1.0 + 0.1 * t;
        double I = 0.1 + VR * time[t];
        for (size_t i = 0; i < n; i++) {
            int spec = sp[i];
            double xp, zp, c;
            for (;;) {
                xp = rnd(&s) * L, zp = -2 * H * rnd(&s);
                c = zp > -H ? 0.2 + 0.6 * (-zp / H) : 0.3 + 0.4 * xp / L;
                if (rnd(&s) < (spec == 0 ? c : 1 - c)) break;
            }
            double u = zp > -H ? U0 * (1 + zp / H) : 0, w = 0;
            if (zp > -H) w = spec == 0 ? W0 * (1 - c) : -W0 * c;
            u += 1e-4 * gauss(&s), w += 1e-4 * gauss(&s);
            double ca = cos(ALPHA), sa = sin(ALPHA);
            float *p = pos + ((size_t)t * n + i) * 3, *v = vel + ((size_t)t * n + i) * 3;
            p[0] = (float)(WF + xp * ca + zp * sa);
            p[1] = (float)(rnd(&s) * TT);
            p[2] = (float)(I - xp * sa + zp * ca);
            v[0] = (float)(u * ca + w * sa);
            v[1] = 0;
            v[2] = (float)(-u * sa + w * ca + VR);
        }
    }
    for (size_t i = 0; i < n; i++) dia[i] = sp[i] == 0 ? d_l_row : D_S;
    hsize_t d3[3] = {NF, n, 3}, d1 = n, dt = NF;
    gp_h5_write(f, "/particles/all/position/value", H5T_NATIVE_FLOAT, 3, d3, pos, "m");
    gp_h5_write(f, "/particles/all/position/time", H5T_NATIVE_DOUBLE, 1, &dt, time, "s");
    gp_h5_write(f, "/particles/all/velocity/value", H5T_NATIVE_FLOAT, 3, d3, vel, "m s-1");
    gp_h5_write(f, "/particles/all/species", H5T_NATIVE_INT32, 1, &d1, sp, NULL);
    gp_h5_write(f, "/particles/all/diameter", H5T_NATIVE_DOUBLE, 1, &d1, dia, "m");
    double fst[NF], fsa[NF], fsi[NF];
    for (int t = 0; t < NF; t++) fst[t] = time[t], fsa[t] = ALPHA, fsi[t] = 0.1 + VR * time[t];
    gp_h5_write_1d(f, "/observables/free_surface/time", NF, fst, "s");
    gp_h5_write_1d(f, "/observables/free_surface/angle", NF, fsa, "rad");
    gp_h5_write_1d(f, "/observables/free_surface/intercept", NF, fsi, "m");
    gp_h5_provenance(f, "dem.heap", "k", "v", "granpipe.trajectory/1");
    const char *g = "/parameters/granpipe";
    gp_h5_set_attr_string(f, g, "flow", "heap");
    gp_h5_set_attr_double(f, g, "W", W_);
    gp_h5_set_attr_double(f, g, "W_f", WF);
    gp_h5_set_attr_double(f, g, "T", TT);
    gp_h5_set_attr_double(f, g, "beta", 0.49);
    gp_h5_set_attr_double(f, g, "q", 0.002);
    gp_h5_set_attr_double(f, g, "feed_c_l", 0.5);
    gp_h5_set_attr_double(f, g, "d_s", D_S);
    gp_h5_set_attr_double(f, g, "d_l", D_L);
    gp_h5_set_attr_double(f, g, "R_rho", 2.0);
    H5Fclose(f);
    free(pos);
    free(vel);
    free(sp);
    free(dia);
}

static void write_heap(const char *path, size_t n)
{
    write_heap_sized(path, n, D_L);
}

static void check_fields(int *gp_test_failed_, const char *path, double tol_c)
{
    hid_t f = gp_h5_open(path);
    GP_ASSERT(f >= 0);
    double *c = NULL, *sh = NULL, *x = NULL, *z = NULL, *sf = NULL;
    int *sel = NULL;
    hsize_t dims[4];
    size_t nx, nz, n;
    GP_ASSERT(gp_h5_read_double(f, "/fields/c", &c, dims, NULL, &n) == 0);
    GP_ASSERT(gp_h5_read_double(f, "/fields/shear", &sh, NULL, NULL, NULL) == 0);
    GP_ASSERT(gp_h5_read_double(f, "/fields/solid_fraction", &sf, NULL, NULL, NULL) == 0);
    GP_ASSERT(gp_h5_read_double(f, "/fields/x", &x, NULL, NULL, &nx) == 0);
    GP_ASSERT(gp_h5_read_double(f, "/fields/z", &z, NULL, NULL, &nz) == 0);
    GP_ASSERT(gp_h5_read_int(f, "/fields/selected", &sel, NULL, NULL, NULL) == 0);
    GP_ASSERT_EQ_INT(n, nx * nz);
    size_t nsel = 0;
    double err_c = 0, err_g = 0;
    for (size_t j = 0; j < nz; j++)
        for (size_t i = 0; i < nx; i++) {
            size_t k = j * nx + i;
            if (!sel[k] || z[j] < -H + 2 * D_S || z[j] > -2 * D_S) continue;
            nsel++;
            double ce = 0.2 + 0.6 * (-z[j] / H);
            err_c = fmax(err_c, fabs(c[k] - ce));
            err_g = fmax(err_g, fabs(sh[k] - U0 / H) / (U0 / H));
        }
    printf("  selected interior cells %zu, max |dc| %.4f, max rel shear error %.4f\n", nsel, err_c,
           err_g);
    GP_ASSERT(nsel > 50);
    GP_ASSERT(err_c < tol_c);
    GP_ASSERT(err_g < 0.05);
    free(c);
    free(sh);
    free(x);
    free(z);
    free(sf);
    free(sel);
    H5Fclose(f);
}

/* bin on the synthetic heap with extra overrides; checks fields, flux fit, deposit and layer;
 * *total receives the total solid volume in the grid (m^3, mean per frame) */
static void heap_case(int *gp_test_failed_, const char *tag, const char *extra1, const char *extra2,
                      double *total_out)
{
    struct gp_mock *m = gp_mock_new(tag);
    GP_ASSERT(m);
    const char *traj = gp_mock_path(m, "traj.h5", 0);
    write_heap(traj, 60000);
    gp_mock_input(m, "trajectory", traj, NULL, 0);
    const char *ov[] = {"deposit_depth=0.012",
                        "min_count=20",
                        "feed_margin=0.01",
                        "end_margin=0.01",
                        extra1,
                        extra2,
                        NULL};
    int rc = gp_mock_run(m, "bin", ov);
    GP_ASSERT_MSG(rc == GP_OK, "bin failed: %d %s", rc, gp_mock_error(m));
    const char *out = gp_mock_output(m, "fields");
    check_fields(gp_test_failed_, out, 0.08);
    struct gp_fields_file ff;
    char err[256];
    GP_ASSERT_MSG(gp_fields_load(out, &ff, err, sizeof err) == 0, "%s", err);
    GP_ASSERT(ff.n_samples > 100);
    GP_ASSERT_STREQ(ff.frame, "heap");
    GP_ASSERT_ABS(ff.R_d, 2.0, 1e-12);
    GP_ASSERT_ABS(ff.R_rho, 2.0, 1e-12);
    GP_ASSERT_ABS(ff.c_bar, 0.5, 1e-12);
    /* joint fit of the scaled flux: Phi = A c(1-c) with A = W0 h/(U0 d_s) = 0.1, B = 0; a
     * kernel reaches past the free surface and the layer's base (the cell above the surface is
     * no longer empty, so the top cell's du/dz is a central difference against it), so for the
     * kernels the fit keeps the samples at least 2 d_s from both, as check_fields does */
    double s11 = 0, s12 = 0, s22 = 0, r1 = 0, r2 = 0, *sz = NULL;
    hid_t fz = gp_h5_open(out);
    GP_ASSERT(gp_h5_read_double(fz, "/samples/z", &sz, NULL, NULL, NULL) == 0);
    H5Fclose(fz);
    int kernel = extra2 && strstr(extra2, "estimator=") != NULL;
    for (size_t i = 0; i < ff.n_samples; i++) {
        if (kernel && (sz[i] > -2 * D_S || sz[i] < -H + 2 * D_S)) continue;
        double cc = ff.s_c[i], ph = ff.s_species[i] == 0 ? ff.s_phi[i] : -ff.s_phi[i];
        double g1 = cc * (1 - cc), g2 = g1 * (1 - cc);
        s11 += g1 * g1, s12 += g1 * g2, s22 += g2 * g2, r1 += g1 * ph, r2 += g2 * ph;
    }
    free(sz);
    double det = s11 * s22 - s12 * s12, A = (r1 * s22 - r2 * s12) / det,
           B = (s11 * r2 - s12 * r1) / det;
    printf("  flux fit A = %.4f (0.1), B = %.4f (0)\n", A, B);
    GP_ASSERT_ABS(A, 0.1, 0.02);
    GP_ASSERT_ABS(B, 0.0, 0.04);
    /* deposit: linear 0.3 -> 0.7 along x: rms 0.4/sqrt(12), sign +, <c> = 0.5 */
    GP_ASSERT(ff.n_dep == 50);
    printf("  sigma_hat %.4f (0.462), sigma_hat_sqrt %.4f (0.231)\n", ff.sigma_hat,
           ff.sigma_hat_sqrt);
    GP_ASSERT_ABS(ff.sigma_hat, 0.4 / sqrt(12.0) / 0.25, 0.06);
    GP_ASSERT_ABS(ff.sigma_hat_sqrt, 0.4 / sqrt(12.0) / 0.5, 0.03);
    GP_ASSERT_ABS(gp_mock_metric(m, "angle"), ALPHA, 1e-9);
    GP_ASSERT(isfinite(gp_mock_metric(m, "delta")));
    printf("  delta %.4f m (h %.3f), k %.3f\n", ff.delta, H, ff.k);
    GP_ASSERT_ABS(ff.delta, 0.9 * H, 0.2 * H);
    gp_fields_release(&ff);
    /* the blocks sum to the totals; the total volume in the grid */
    struct gp_fields_blocks fb;
    GP_ASSERT_MSG(gp_fields_load_blocks(out, &fb, err, sizeof err) == 0, "%s", err);
    GP_ASSERT_EQ_INT(fb.nblocks, 16); /* 16 frames, 20 blocks asked: one frame each */
    for (size_t b = 0; b < fb.nblocks; b++) GP_ASSERT_EQ_INT(fb.nframes[b], 1);
    hid_t f = gp_h5_open(out);
    double *vol = NULL, cv = NAN, nf = NAN;
    size_t n = 0;
    GP_ASSERT(gp_h5_read_double(f, "/fields/volume", &vol, NULL, NULL, &n) == 0);
    gp_h5_get_attr_double(f, "/fields", "cell_volume", &cv);
    gp_h5_get_attr_double(f, "/fields", "nframes", &nf);
    H5Fclose(f);
    double total = 0, worst = 0;
    for (size_t k = 0; k < n; k++) {
        double sb = 0;
        for (size_t b = 0; b < fb.nblocks; b++) sb += fb.vol[b * n + k];
        worst = fmax(worst, fabs(sb / (nf * cv) - vol[k]));
        total += vol[k] * cv;
    }
    GP_ASSERT(worst < 1e-12);
    GP_ASSERT_ABS(cv, 8 * D_S * D_S * TT, 1e-18);
    gp_fields_blocks_release(&fb);
    free(vol);
    gp_mock_free(m);
    *total_out = total;
}

GP_TEST(bin_heap_centre)
{
    double v = 0;
    heap_case(gp_test_failed_, "bin", "volume=centre", NULL, &v);
    GP_ASSERT(v > 0);
}

/* Both kernels (cg_width 0.5 d_s, support ~1.6 d_s) against the cells: the same recovered fields,
 * and the same volume in the grid up to what the kernel tails put over the grid's edges
 * (particles within ~0.5 d_s of x = 0, x = L and of the grid bottom: < 1 %). A wider kernel
 * (cg_width 1) smooths over a third of this 10 d_s layer and biases the flux near its edges. */
GP_TEST(bin_heap_kernels)
{
    double vc = 0, vl = 0, vg = 0;
    heap_case(gp_test_failed_, "binc", "depth=25", "volume=centre", &vc);
    heap_case(gp_test_failed_, "binl", "depth=25", "estimator=lucy", &vl);
    heap_case(gp_test_failed_, "bing", "depth=25", "estimator=gauss", &vg);
    printf("  grid volume: cells %.6e, lucy %.6e, gauss %.6e m^3\n", vc, vl, vg);
    GP_ASSERT_REL(vl, vc, 0.01);
    GP_ASSERT_REL(vg, vc, 0.01);
}

static double kernel_density(enum gp_cg_kernel k, double sigma, double s)
{
    if (k == GP_CG_GAUSS)
        return fabs(s) >= 3 * sigma ? 0
                                    : exp(-0.5 * s * s / (sigma * sigma)) /
                                          (sigma * sqrt(2 * M_PI) * erf(3 / M_SQRT2));
    double c = sqrt(10.5) * sigma, u = fabs(s) / c;
    return u >= 1 ? 0 : 5 / (4 * c) * (1 + 3 * u) * pow(1 - u, 3);
}

/* Each kernel integrates to 1 (midpoint rule on 2e5 points), the CDF is its integral, the
 * Lucy variance is sigma^2 and the Gaussian's sigma^2 (1 - 6 phi(3)/erf(3/sqrt 2)) (cut at 3
 * sigma); the cell weights of a particle sum to 1 inside the grid (mass conservation to
 * round-off), for cells smaller and larger than the kernel. */
GP_TEST(bin_kernel_normalised_and_conservative)
{
    enum gp_cg_kernel ks[2] = {GP_CG_LUCY, GP_CG_GAUSS};
    double sigma = 1.3e-3;
    for (int q = 0; q < 2; q++) {
        double h = gp_cg_support(ks[q], sigma), m = 200000, ds = 2 * h / m, I = 0, I2 = 0;
        for (double i = 0.5; i < m; i++) {
            double x = -h + i * ds, w = kernel_density(ks[q], sigma, x) * ds;
            I += w, I2 += w * x * x;
        }
        double var = ks[q] == GP_CG_LUCY
                         ? sigma * sigma
                         : sigma * sigma * (1 - 6 * exp(-4.5) / sqrt(2 * M_PI) / erf(3 / M_SQRT2));
        printf("  kernel %d: integral %.10f, variance / expected %.8f\n", q, I, I2 / var);
        GP_ASSERT_ABS(I, 1, 1e-8);
        GP_ASSERT_REL(I2, var, 1e-6);
        GP_ASSERT_ABS(gp_cg_cdf(ks[q], sigma, -h), 0, 0);
        GP_ASSERT_ABS(gp_cg_cdf(ks[q], sigma, h), 1, 1e-15);
        double a = -0.37 * sigma, b = 1.21 * sigma, J = 0;
        for (double i = 0.5; i < 10000; i++)
            J += kernel_density(ks[q], sigma, a + i * (b - a) / 1e4) * (b - a) / 1e4;
        GP_ASSERT_ABS(gp_cg_cdf(ks[q], sigma, b) - gp_cg_cdf(ks[q], sigma, a), J, 1e-8);
        unsigned long long s = 99;
        double cells[3] = {0.25e-3, 1e-3, 8e-3}, worst = 0;
        for (int c = 0; c < 3; c++)
            for (int t = 0; t < 1000; t++) {
                double w[512], x = 0.05 + 0.1 * rnd(&s), z = 0.05 + 0.1 * rnd(&s);
                double wz[512];
                size_t i0, j0;
                size_t mx =
                    gp_cg_weights(ks[q], sigma, x, 0, cells[c], 200 * 8 / (c + 1), &i0, w, 512);
                size_t mz = gp_cg_weights(ks[q], sigma, z, 0, 1e-3, 200, &j0, wz, 512);
                double sum = 0;
                for (size_t jj = 0; jj < mz; jj++)
                    for (size_t ii = 0; ii < mx; ii++) sum += w[ii] * wz[jj];
                worst = fmax(worst, fabs(sum - 1));
                /* the centre of mass of the weights is the particle position */
                double cm = 0;
                for (size_t ii = 0; ii < mx; ii++) cm += w[ii] * ((i0 + ii + 0.5) * cells[c]);
                if (cells[c] < sigma) GP_ASSERT_ABS(cm, x, 0.05 * cells[c]);
            }
        GP_ASSERT(worst < 1e-12);
    }
}

GP_TEST(bin_heap_overlap)
{
    struct gp_mock *m = gp_mock_new("binov");
    const char *traj = gp_mock_path(m, "traj.h5", 0);
    write_heap(traj, 60000);
    gp_mock_input(m, "trajectory", traj, NULL, 0);
    const char *ov[] = {"volume=overlap", "deposit_depth=0.012", NULL};
    int rc = gp_mock_run(m, "bin", ov);
    GP_ASSERT_MSG(rc == GP_OK, "bin failed: %d %s", rc, gp_mock_error(m));
    check_fields(gp_test_failed_, gp_mock_output(m, "fields"), 0.08);
    gp_mock_free(m);
}

/* A layered deposit with a known answer: every lab column X from the feed zone's edge WF to the
 * endwall W_ holds c_l = 0.3 + 0.4 (X - WF)/(W_ - WF) at every depth, and the deposit under the
 * feed zone (X < WF) is pure large. Binned by lab column, the 50 bins are the linear profile and
 * the feed-zone deposit is left out; binned along the final surface (a particle H below it
 * moves ~H sin(alpha) downstream), the feed-zone deposit leaks into the first bins. */
static void write_layered_deposit(const char *path, size_t n, double t_end)
{
    hid_t f = gp_h5_create(path);
    double *pos = malloc(3 * n * sizeof *pos), *dia = malloc(n * sizeof *dia);
    int *sp = malloc(n * sizeof *sp);
    unsigned long long s = 7;
    double I_end = 0.1 + VR * t_end;
    for (size_t i = 0; i < n; i++) {
        double X = rnd(&s) * W_, depth = 0.015 + 0.02 * rnd(&s); /* vertical, below the surface */
        double c = X < WF ? 1.0 : 0.3 + 0.4 * (X - WF) / (W_ - WF);
        pos[3 * i] = X;
        pos[3 * i + 1] = rnd(&s) * TT;
        pos[3 * i + 2] = I_end - (X - WF) * tan(ALPHA) - depth;
        sp[i] = rnd(&s) < c ? 0 : 1;
        dia[i] = D_S; /* one size: the volume fraction is the number fraction */
    }
    hsize_t d2[2] = {n, 3}, d1 = n;
    gp_h5_write(f, "/deposit/position", H5T_NATIVE_DOUBLE, 2, d2, pos, "m");
    gp_h5_write(f, "/deposit/species", H5T_NATIVE_INT32, 1, &d1, sp, NULL);
    gp_h5_write(f, "/deposit/diameter", H5T_NATIVE_DOUBLE, 1, &d1, dia, "m");
    gp_h5_set_attr_double(f, "/parameters/granpipe", "t_end", t_end);
    H5Fclose(f);
    free(pos);
    free(dia);
    free(sp);
}

GP_TEST(bin_heap_deposit_by_lab_column)
{
    struct gp_mock *m = gp_mock_new("bindep");
    const char *traj = gp_mock_path(m, "traj.h5", 0), *dep = gp_mock_path(m, "dep.h5", 1);
    write_heap(traj, 2000);
    write_layered_deposit(dep, 200000, 1.0 + 0.1 * (NF - 1));
    gp_mock_input(m, "trajectory", traj, NULL, 0);
    gp_mock_input(m, "deposit", dep, NULL, 0);
    const char *ov[] = {"deposit_depth=0.012", "deposit_window=false", "min_count=5", NULL};
    int rc = gp_mock_run(m, "bin", ov);
    GP_ASSERT_MSG(rc == GP_OK, "bin failed: %d %s", rc, gp_mock_error(m));
    struct gp_fields_file ff;
    char err[256];
    GP_ASSERT_MSG(gp_fields_load(gp_mock_output(m, "fields"), &ff, err, sizeof err) == 0, "%s",
                  err);
    GP_ASSERT(ff.n_dep == 50);
    double worst = 0;
    for (size_t k = 0; k < ff.n_dep; k++)
        worst = fmax(worst, fabs(ff.dep_c[k] - (0.3 + 0.4 * (k + 0.5) / 50)));
    /* ~3000 particles a bin: a binomial standard deviation of ~0.009 */
    printf("  first bin c_l %.4f (0.304), last %.4f (0.696), max |dc| %.4f; sigma_hat %.4f "
           "(0.462)\n",
           ff.dep_c[0], ff.dep_c[49], worst, ff.sigma_hat);
    GP_ASSERT(worst < 0.04);
    GP_ASSERT_ABS(ff.sigma_hat, 0.4 / sqrt(12.0) / 0.25, 0.02);
    gp_fields_release(&ff);
    gp_mock_free(m);
}

/* The volume weights are each particle's own diameter, not its species' nominal one (the DEM
 * stages' size spread): the same trajectory with the large rows' diameters 10 % above the d_l
 * attribute (volume k = 1.331 times) must give, cell by cell with volume=centre, k times the
 * large species' volume fraction, the same small one, and the concentration k c / (k c + 1 - c)
 * of the nominal run's c. */
GP_TEST(bin_volume_own_diameter)
{
    const double k = 1.1 * 1.1 * 1.1;
    double *c[2] = {NULL, NULL}, *vol[2] = {NULL, NULL};
    size_t n[2] = {0, 0}, nv[2] = {0, 0};
    for (int run = 0; run < 2; run++) {
        struct gp_mock *m = gp_mock_new(run ? "binown1" : "binown0");
        const char *traj = gp_mock_path(m, "traj.h5", 0);
        write_heap_sized(traj, 20000, run ? 1.1 * D_L : D_L);
        gp_mock_input(m, "trajectory", traj, NULL, 0);
        const char *ov[] = {"volume=centre", "deposit_depth=0.012", "min_count=5", NULL};
        int rc = gp_mock_run(m, "bin", ov);
        GP_ASSERT_MSG(rc == GP_OK, "bin failed: %d %s", rc, gp_mock_error(m));
        hid_t f = gp_h5_open(gp_mock_output(m, "fields"));
        GP_ASSERT(f >= 0);
        GP_ASSERT(gp_h5_read_double(f, "/fields/c", &c[run], NULL, NULL, &n[run]) == 0);
        /* volume fraction per species: [2][nz][nx], large first */
        GP_ASSERT(gp_h5_read_double(f, "/fields/volume", &vol[run], NULL, NULL, &nv[run]) == 0);
        H5Fclose(f);
        gp_mock_free(m);
    }
    GP_ASSERT(n[0] == n[1] && nv[0] == 2 * n[0] && nv[1] == nv[0]);
    const size_t nc = n[0];
    size_t cells = 0;
    double worst_v = 0, worst_c = 0;
    for (size_t q = 0; q < nc; q++) {
        if (!(vol[0][q] > 0) || !isfinite(c[0][q])) continue;
        const double c0 = c[0][q], wc = k * c0 / (k * c0 + 1 - c0);
        worst_v = fmax(worst_v, fabs(vol[1][q] - k * vol[0][q]) / (k * vol[0][q]));
        worst_v = fmax(worst_v, fabs(vol[1][nc + q] - vol[0][nc + q]) / vol[0][nc + q]);
        worst_c = fmax(worst_c, fabs(c[1][q] - wc));
        cells++;
    }
    printf("  %zu cells: max rel. volume error %.2e, max |dc| %.2e\n", cells, worst_v, worst_c);
    GP_ASSERT(cells > 100);
    GP_ASSERT(worst_v < 1e-9);
    GP_ASSERT(worst_c < 1e-9);
    for (int run = 0; run < 2; run++) free(c[run]), free(vol[run]);
}

GP_TEST(bin_bad_window)
{
    struct gp_mock *m = gp_mock_new("binbad");
    const char *traj = gp_mock_path(m, "traj.h5", 0);
    write_heap(traj, 2000);
    gp_mock_input(m, "trajectory", traj, NULL, 0);
    const char *ov[] = {"t_start=50", "t_end=60", NULL};
    GP_ASSERT_EQ_INT(gp_mock_run(m, "bin", ov), GP_EINVAL);
    GP_ASSERT_CONTAINS(gp_mock_error(m), "no trajectory frame");
    gp_mock_free(m);
}

GP_TEST_MAIN(bin_heap_centre, bin_heap_kernels, bin_kernel_normalised_and_conservative,
             bin_heap_overlap, bin_heap_deposit_by_lab_column, bin_volume_own_diameter,
             bin_bad_window)
