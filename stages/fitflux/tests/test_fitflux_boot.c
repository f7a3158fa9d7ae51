/*
 * test_fitflux_boot.c: the time-block bootstrap of the `fitflux` stage on synthetic `fields`
 * files with /blocks whose sampling distribution is known: a 10 x 12 grid of cells with fixed
 * c_l (0.04..0.96), u linear in z (shear G exact), species normal velocities giving the scaled
 * flux Phi = c(1-c)[A + B(1-c)] (A = 0.5, B = -1, c_eq = 0.5) plus independent Gaussian noise per
 * frame (so a block of n frames carries noise sd/sqrt(n)). Over independent trials the 68.27 %
 * percentile interval must cover the true c_eq in about that fraction, its width must halve when
 * the frames per block (the data) are quadrupled, and the standard error must match the spread
 * of the point estimates across trials. Also: determinism and old files without /blocks.
 */
#include "gp_mock_fields.h"
#include "gp_mock_host.h"
#include "gp_stageio.h"
#include "gp_test.h"

#include <math.h>
#include <stdlib.h>

#define NX    10
#define NZ    12
#define DS    1.0e-3
#define HH    0.012
#define U0    0.2
#define TA    0.5
#define TB    (-1.0)
#define PHI_F 0.55
#define SIG_W 1.7e-2 /* per-frame noise of each species' normal velocity (m/s) */

static double gauss(unsigned long long *s)
{
    double a = gp_mock_rnd_(s) + 1e-300, b = gp_mock_rnd_(s);
    return sqrt(-2 * log(a)) * cos(2 * M_PI * b);
}

/* One synthetic fields file: nb blocks of nf frames each. */
static int write_blocks(const char *path, size_t nb, size_t nf, unsigned long long seed)
{
    size_t nc = NX * NZ, n4 = nb * 2 * nc;
    double dx = 0.01, dz = HH / NZ, x0 = 0, z0 = -HH, T = 0.01, cv = dx * dz * T;
    double G = U0 / HH;
    int64_t *cnt = calloc(n4, sizeof *cnt), *bnf = calloc(nb, sizeof *bnf);
    double *vol = calloc(n4, sizeof *vol), *vx = calloc(n4, sizeof *vx),
           *vz = calloc(n4, sizeof *vz), *t0 = calloc(nb, sizeof *t0), *t1 = calloc(nb, sizeof *t1);
    int64_t *tc = calloc(2 * nc, sizeof *tc);
    double *tv = calloc(2 * nc, sizeof *tv), *tx = calloc(2 * nc, sizeof *tx),
           *tz = calloc(2 * nc, sizeof *tz);
    unsigned long long s = seed;
    for (size_t b = 0; b < nb; b++) {
        bnf[b] = (int64_t)nf, t0[b] = (double)(b * nf) * 0.05, t1[b] = t0[b] + (nf - 1) * 0.05;
        for (size_t j = 0; j < NZ; j++)
            for (size_t i = 0; i < NX; i++) {
                size_t q = j * NX + i;
                /* c_l of the cell: a permutation of 0.04..0.96 over the grid */
                size_t r = (q * 37) % nc;
                double c = 0.04 + 0.92 * (double)r / (double)(nc - 1);
                double z = z0 + (j + 0.5) * dz, u = U0 * (1 + z / HH);
                double Phi = c * (1 - c) * (TA + TB * (1 - c));
                double wl = Phi * G * DS / c, ws = -Phi * G * DS / (1 - c);
                double sd = SIG_W / sqrt((double)nf);
                wl += sd * gauss(&s), ws += sd * gauss(&s);
                double V[2] = {nf * PHI_F * c * cv, nf * PHI_F * (1 - c) * cv}, w[2] = {wl, ws};
                for (int sp = 0; sp < 2; sp++) {
                    size_t k = b * 2 * nc + sp * nc + q;
                    cnt[k] = (int64_t)(30 * nf);
                    vol[k] = V[sp], vx[k] = V[sp] * u, vz[k] = V[sp] * w[sp];
                    tc[sp * nc + q] += cnt[k], tv[sp * nc + q] += vol[k];
                    tx[sp * nc + q] += vx[k], tz[sp * nc + q] += vz[k];
                }
            }
    }
    struct gp_fields_accum a = {NX, NZ, x0, z0, dx, dz, cv, (double)(nb * nf), tc, tv, tx, tz};
    struct gp_fields_select sel = {0.3, 0.5, 0.0, 0.0, 0.0, 1};
    struct gp_fields_derived d;
    int e = gp_fields_derive(&a, &sel, 0, NX * dx, NAN, DS, &d);
    hid_t f = gp_h5_create(path);
    double xs[NX], zs[NZ];
    for (size_t i = 0; i < NX; i++) xs[i] = x0 + (i + 0.5) * dx;
    for (size_t j = 0; j < NZ; j++) zs[j] = z0 + (j + 0.5) * dz;
    hsize_t d4[4] = {nb, 2, NZ, NX}, d1 = nb, dn = d.n_samples;
    e |= gp_h5_provenance(f, "bin", "synthetic", "test", "granpipe.fields/1");
    e |= gp_h5_write_1d(f, "/fields/x", NX, xs, "m");
    e |= gp_h5_write_1d(f, "/fields/z", NZ, zs, "m");
    e |= gp_h5_write_1d(f, "/samples/c", d.n_samples, d.s_c, "1");
    e |= gp_h5_write_1d(f, "/samples/phi_scaled", d.n_samples, d.s_phi, "1");
    e |= gp_h5_write(f, "/samples/species", H5T_NATIVE_INT32, 1, &dn, d.s_species, "1");
    e |= gp_h5_write(f, "/blocks/nframes", H5T_NATIVE_INT64, 1, &d1, bnf, "1");
    e |= gp_h5_write_1d(f, "/blocks/t0", nb, t0, "s");
    e |= gp_h5_write_1d(f, "/blocks/t1", nb, t1, "s");
    e |= gp_h5_write(f, "/blocks/count", H5T_NATIVE_INT64, 4, d4, cnt, "1");
    e |= gp_h5_write(f, "/blocks/volume_sum", H5T_NATIVE_DOUBLE, 4, d4, vol, "m3");
    e |= gp_h5_write(f, "/blocks/vx_sum", H5T_NATIVE_DOUBLE, 4, d4, vx, "m4 s-1");
    e |= gp_h5_write(f, "/blocks/vz_sum", H5T_NATIVE_DOUBLE, 4, d4, vz, "m4 s-1");
    const char *g = "/fields";
    e |= gp_h5_set_attr_string(f, g, "frame", "heap");
    struct {
        const char *n;
        double v;
    } at[] = {{"dx", dx},        {"dz", dz},         {"cell_volume", cv}, {"L", NX * dx},
              {"d_s", DS},       {"c_bar", 0.5},     {"R_d", 2},          {"R_rho", 1},
              {"phi_min", 0.3},  {"shear_min", 0.5}, {"layer_u_frac", 0}, {"feed_margin", 0},
              {"end_margin", 0}, {"min_count", 1}};
    for (size_t k = 0; k < sizeof at / sizeof at[0]; k++)
        e |= gp_h5_set_attr_double(f, g, at[k].n, at[k].v);
    H5Fclose(f);
    gp_fields_derived_release(&d);
    free(cnt), free(bnf), free(vol), free(vx), free(vz), free(t0), free(t1);
    free(tc), free(tv), free(tx), free(tz);
    return e ? -1 : 0;
}

struct trial {
    double c_eq, lo, hi, se;
};

static int run_trial(size_t nb, size_t nf, unsigned long long seed, const char *boot,
                     struct trial *t)
{
    struct gp_mock *m = gp_mock_new("fboot");
    const char *p = gp_mock_path(m, "f.h5", 0);
    if (write_blocks(p, nb, nf, seed)) return -1;
    gp_mock_input(m, "fields", p, "c_bar", 0.5);
    const char *ov[] = {boot, NULL};
    int rc = gp_mock_run(m, "fitflux", ov);
    t->c_eq = gp_mock_metric(m, "c_eq"), t->lo = gp_mock_metric(m, "c_eq_lo");
    t->hi = gp_mock_metric(m, "c_eq_hi"), t->se = gp_mock_metric(m, "c_eq_se");
    gp_mock_free(m);
    return rc;
}

GP_TEST(fitflux_boot_coverage_and_width)
{
    const size_t NT = 200, NB = 20;
    size_t cover = 0;
    double wsum = 0, sesum = 0, s1 = 0, s2 = 0;
    for (size_t k = 0; k < NT; k++) {
        struct trial t;
        GP_ASSERT_EQ_INT(run_trial(NB, 5, 1000 + k, "boot=400", &t), GP_OK);
        GP_ASSERT(isfinite(t.lo) && isfinite(t.hi) && t.lo <= t.hi);
        cover += t.lo <= 0.5 && 0.5 <= t.hi;
        wsum += t.hi - t.lo, sesum += t.se;
        s1 += t.c_eq, s2 += t.c_eq * t.c_eq;
    }
    double frac = (double)cover / NT, w5 = wsum / NT, se_boot = sesum / NT;
    double sd_true = sqrt((s2 - s1 * s1 / NT) / (NT - 1));
    /* 4x the frames per block: 4x the data */
    double w20 = 0;
    const size_t NT2 = 60;
    for (size_t k = 0; k < NT2; k++) {
        struct trial t;
        GP_ASSERT_EQ_INT(run_trial(NB, 20, 5000 + k, "boot=400", &t), GP_OK);
        w20 += (t.hi - t.lo) / NT2;
    }
    printf("  coverage %.3f of %zu trials (nominal 0.683), mean width %.4f (5 frames/block), "
           "%.4f (20): ratio %.3f (0.5)\n  bootstrap se %.4f vs sd of c_eq over trials %.4f\n",
           frac, NT, w5, w20, w20 / w5, se_boot, sd_true);
    /* binomial sd of the coverage over 200 trials is 0.033; a 20-block percentile bootstrap
     * runs a little under nominal (its spread has the (n-1)/n factor) */
    GP_ASSERT(frac > 0.57 && frac < 0.79);
    GP_ASSERT(w20 / w5 > 0.42 && w20 / w5 < 0.58);
    GP_ASSERT_REL(se_boot, sd_true, 0.2);
}

GP_TEST(fitflux_boot_deterministic)
{
    struct trial a, b, c;
    GP_ASSERT_EQ_INT(run_trial(20, 5, 77, "boot=300", &a), GP_OK);
    GP_ASSERT_EQ_INT(run_trial(20, 5, 77, "boot=300", &b), GP_OK);
    GP_ASSERT_EQ_INT(run_trial(20, 5, 77, "boot=0", &c), GP_OK);
    GP_ASSERT(a.lo == b.lo && a.hi == b.hi && a.se == b.se);
    GP_ASSERT(a.c_eq == c.c_eq);
    GP_ASSERT(isnan(c.lo));
}

/* A wide interval (few frames, large noise per block) is flagged; an old file without /blocks
 * gets no interval and a warning. */
GP_TEST(fitflux_boot_wide_and_old_files)
{
    struct gp_mock *m = gp_mock_new("fbootw");
    const char *p = gp_mock_path(m, "f.h5", 0);
    GP_ASSERT(write_blocks(p, 4, 1, 3) == 0);
    gp_mock_input(m, "fields", p, NULL, 0);
    const char *ov[] = {"boot=300", NULL};
    GP_ASSERT_EQ_INT(gp_mock_run(m, "fitflux", ov), GP_OK);
    printf("  4 blocks of 1 frame: [%.4f, %.4f]\n", gp_mock_metric(m, "c_eq_lo"),
           gp_mock_metric(m, "c_eq_hi"));
    GP_ASSERT(gp_mock_metric(m, "c_eq_hi") - gp_mock_metric(m, "c_eq_lo") > 0.1);
    GP_ASSERT_ABS(gp_mock_metric(m, "c_eq_wide"), 1, 0);
    GP_ASSERT_CONTAINS(gp_mock_log(m), "wider than 0.1");
    gp_mock_free(m);

    m = gp_mock_new("fbooto");
    struct gp_mock_fields mf = {.c_bar = 0.5,
                                .R_d = 2,
                                .R_rho = 3,
                                .A = 0.5,
                                .B = -1,
                                .noise = 0.01,
                                .n_samples = 2000,
                                .c_lo = 0.05,
                                .c_hi = 0.95};
    p = gp_mock_path(m, "old.h5", 0);
    GP_ASSERT(gp_mock_fields_write(p, &mf) == 0);
    gp_mock_input(m, "fields", p, NULL, 0);
    GP_ASSERT_EQ_INT(gp_mock_run(m, "fitflux", NULL), GP_OK);
    GP_ASSERT(isfinite(gp_mock_metric(m, "c_eq")));
    GP_ASSERT(isnan(gp_mock_metric(m, "c_eq_lo")));
    GP_ASSERT_CONTAINS(gp_mock_log(m), "bootstrap skipped");
    gp_mock_free(m);
}

GP_TEST_MAIN(fitflux_boot_coverage_and_width, fitflux_boot_deterministic,
             fitflux_boot_wide_and_old_files)
