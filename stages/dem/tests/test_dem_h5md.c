/*
 * test_dem_h5md.c: the trajectory writer (h5md_write.c) on a frame log of known values: a heap-like
 * set of frames whose particle count grows, positions over 0.3 m and velocities over +-1.5 m/s
 * with random digits below the quantum, exact zeros, values at and near small multiples of the
 * quanta (-3 q .. 3 q), a frame whose components span 2^k - 1 quanta, periodic images and frozen
 * flags. Read back
 * with HDF5: position and velocity are still float32 datasets carrying their quantum, every value
 * is within quantum/2 (plus float32 rounding) of what was logged and on the grid of multiples of
 * the quantum (zero stays zero); image, id (-1 for rows not yet inserted) and frozen are exact;
 * the scale-offset and deflate filters are on and the positions take under 1/2 of their raw
 * bytes. A non-finite position is refused with an error. A sparse frame log (the heap's:
 * rows fixed once, frozen or archived, then the mobile rows) of an engine run with particles
 * freezing, one thawing and freezing again, and a growing archive, gives the same datasets bit
 * for bit as the dense log of the same states, at a fraction of its bytes; a resume's scan of
 * the log finds the same fixed rows.
 */
#include "dem_stage_int.h"
#include "gp_test.h"

#include <float.h>
#include <hdf5.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

enum { T = 6, N = 3000 };

static uint64_t rng_state = 0x9E3779B97F4A7C15u;
static double urand(void) /* splitmix64 -> [0, 1) */
{
    uint64_t z = (rng_state += 0x9E3779B97F4A7C15u);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9u;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBu;
    return (double)((z ^ (z >> 31)) >> 11) / 9007199254740992.0;
}

static size_t rows_at(size_t t)
{
    return t + 1 == T ? N : N / 2 + t * (N / 2) / T;
}

static struct dem_rows frames[T];

static int make_log(const char *path, int poison)
{
    int rc = 0;
    FILE *f = fopen(path, "wb");
    for (size_t t = 0; t < T; t++) {
        struct dem_rows *r = &frames[t];
        size_t n = rows_at(t);
        r->n = r->cap = n;
        r->pos = malloc(3 * n * sizeof(float));
        r->vel = malloc(3 * n * sizeof(float));
        r->img = malloc(3 * n * sizeof(int32_t));
        r->frozen = malloc(n);
        for (size_t k = 0; k < 3 * n; k++) {
            r->pos[k] = (float)(0.3 * urand() - 0.05);
            r->vel[k] = k % 7 == 0 ? 0.0f : (float)(3.0 * urand() - 1.5);
            r->img[k] = k % 3 == 1 ? (int32_t)(urand() * 7) - 3 : 0;
        }
        /* values at and around small multiples of the quanta, where HDF5's float scale-offset
         * filter confuses values with a defined fill value of 0 */
        for (size_t k = 0; k + 1 < 3 * n; k += 11) {
            double j = (double)((int)(k / 11 % 13) - 6) / 2 + (urand() - 0.5) * 0.02;
            r->pos[k] = (float)(j * 1e-5);
            r->vel[k + 1] = (float)(j * 1e-4);
        }
        /* frame 3: components whose range is 2^k - 1 quanta (velocity x -3 q .. 4 q, position y
         * 0 .. 15 q), so the top of the range packs to the all-ones code of the filter */
        for (size_t i = 0; t == 3 && i < n; i++) {
            r->vel[3 * i] = (float)(((double)(i % 8) - 3 + (urand() - 0.5) * 0.6) * 1e-4);
            r->pos[3 * i + 1] = (float)(((double)(i % 16) + (urand() - 0.5) * 0.6) * 1e-5);
        }
        for (size_t i = 0; i < n; i++) r->frozen[i] = i < n / 3;
        if (poison && t == 2) r->pos[5] = NAN;
        rc |= dem_framelog_append(f, 0.1 * (double)t, (int64_t)(100 * t), r);
    }
    return fclose(f) || rc ? -1 : 0;
}

static void free_frames(void)
{
    for (size_t t = 0; t < T; t++) dem_rows_free(&frames[t]);
}

static int write_traj(const char *log, const char *out, char *err, size_t esz)
{
    static int32_t sp[N];
    static float dia[N];
    for (size_t i = 0; i < N; i++) sp[i] = (int32_t)(i % 2), dia[i] = i % 2 ? 2e-3f : 3e-3f;
    struct dem_h5_meta m = {0};
    m.stage = "dem.heap", m.task_key = "", m.host_version = "test", m.heap = 1;
    m.boundary[0] = m.boundary[1] = m.boundary[2] = "none";
    m.n = N, m.species = sp, m.diameter = dia;
    return dem_h5md_write(out, log, T, &m, NULL, NULL, err, esz);
}

static float *read_all(hid_t f, const char *path, hid_t mtype, size_t elsz, size_t count)
{
    void *buf = malloc(count * elsz);
    hid_t d = H5Dopen2(f, path, H5P_DEFAULT);
    if (d < 0 || H5Dread(d, mtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) < 0) free(buf), buf = NULL;
    if (d >= 0) H5Dclose(d);
    return buf;
}

static int has_filter(hid_t d, H5Z_filter_t want)
{
    hid_t p = H5Dget_create_plist(d);
    int n = H5Pget_nfilters(p), found = 0;
    for (int i = 0; i < n; i++) {
        unsigned flags, cd[8];
        size_t ncd = 8;
        char name[64];
        if (H5Pget_filter2(p, (unsigned)i, &flags, &ncd, cd, sizeof name, name, NULL) == want)
            found = 1;
    }
    H5Pclose(p);
    return found;
}

/* max |stored - logged| over the rows that exist, in units of the quantum, after checking that
 * every stored value is within q/2 + float32 rounding and on the grid of multiples of q */
static void check_values(int *gp_test_failed_, hid_t f, const char *elem, int vel, double *worst_q)
{
    char path[96];
    snprintf(path, sizeof path, "/particles/all/%s/value", elem);
    hid_t d = H5Dopen2(f, path, H5P_DEFAULT);
    GP_ASSERT(d >= 0);
    hid_t ty = H5Dget_type(d);
    GP_ASSERT(H5Tequal(ty, H5T_IEEE_F32LE) > 0); /* still a float dataset */
    H5Tclose(ty);
    GP_ASSERT(has_filter(d, H5Z_FILTER_SCALEOFFSET) && has_filter(d, H5Z_FILTER_DEFLATE));
    double q = 0;
    hid_t a = H5Aopen(d, "quantum", H5P_DEFAULT);
    GP_ASSERT(a >= 0 && H5Aread(a, H5T_NATIVE_DOUBLE, &q) >= 0);
    H5Aclose(a);
    GP_ASSERT_REL(q, pow(10.0, -(vel ? DEM_TRAJ_VEL_DIGITS : DEM_TRAJ_POS_DIGITS)), 1e-12);
    H5Dclose(d);
    float *s = read_all(f, path, H5T_NATIVE_FLOAT, sizeof(float), (size_t)T * N * 3);
    GP_ASSERT(s != NULL);
    double worst = 0, span = vel ? 1.5 : 0.3; /* the largest magnitude logged */
    size_t zeros = 0;
    for (size_t t = 0; t < T; t++) {
        const float *in = vel ? frames[t].vel : frames[t].pos;
        for (size_t k = 0; k < 3 * rows_at(t); k++) {
            double x = in[k], y = s[(t * N) * 3 + k];
            double fl = 4 * FLT_EPSILON * span; /* float32 rounding of the chunk's values */
            GP_ASSERT_MSG(fabs(y - x) <= 0.5 * q + fl,
                          "%s frame %zu value %zu: %.9g stored as %.9g (q %g)", elem, t, k, x, y,
                          q);
            GP_ASSERT_MSG(fabs(y - q * round(y / q)) <= fl, "%s %.9g is off the grid of %g", elem,
                          y, q);
            if (x == 0) {
                GP_ASSERT(fabs(y) <= fl);
                zeros++;
            }
            if (fabs(y - x) / q > worst) worst = fabs(y - x) / q;
        }
    }
    GP_ASSERT(!vel || zeros > 1000);
    free(s);
    printf("%s: quantum %g, max |stored - logged| = %.4f quantum\n", elem, q, worst);
    *worst_q = worst;
}

GP_TEST(round_trip_within_quantum)
{
    char dir[] = "/tmp/gp_h5md_XXXXXX", log[256], out[256], err[512];
    GP_ASSERT(mkdtemp(dir) != NULL);
    snprintf(log, sizeof log, "%s/frames.log", dir);
    snprintf(out, sizeof out, "%s/traj.h5", dir);
    GP_ASSERT(make_log(log, 0) == 0);
    int rc = write_traj(log, out, err, sizeof err);
    GP_ASSERT_MSG(rc == 0, "write failed: %s", err);
    hid_t f = H5Fopen(out, H5F_ACC_RDONLY, H5P_DEFAULT);
    GP_ASSERT(f >= 0);
    /* the rounding is real (values land up to q/2 away) and bounded by q/2 */
    double wp = 0, wv = 0;
    check_values(gp_test_failed_, f, "position", 0, &wp);
    check_values(gp_test_failed_, f, "velocity", 1, &wv);
    GP_ASSERT(wp > 0.45 && wv > 0.45);
    int32_t *img = (int32_t *)read_all(f, "/particles/all/image/value", H5T_NATIVE_INT32, 4,
                                       (size_t)T * N * 3);
    int32_t *id =
        (int32_t *)read_all(f, "/particles/all/id/value", H5T_NATIVE_INT32, 4, (size_t)T * N);
    uint8_t *frz =
        (uint8_t *)read_all(f, "/particles/all/frozen/value", H5T_NATIVE_UINT8, 1, (size_t)T * N);
    GP_ASSERT(img && id && frz);
    for (size_t t = 0; t < T; t++) {
        size_t n = rows_at(t);
        for (size_t k = 0; k < 3 * n; k++) GP_ASSERT(img[t * N * 3 + k] == frames[t].img[k]);
        for (size_t i = 0; i < N; i++) {
            GP_ASSERT_EQ_INT(id[t * N + i], i < n ? (int)i : -1);
            if (i < n) GP_ASSERT_EQ_INT(frz[t * N + i], frames[t].frozen[i]);
        }
    }
    free(img), free(id), free(frz);
    hid_t d = H5Dopen2(f, "/particles/all/position/value", H5P_DEFAULT);
    double ratio = (double)H5Dget_storage_size(d) / ((double)T * N * 3 * sizeof(float));
    printf("position: %.3f of the raw float32 bytes\n", ratio);
    GP_ASSERT(ratio < 0.5);
    H5Dclose(d);
    H5Fclose(f);
    free_frames();
    unlink(out), unlink(log), rmdir(dir);
}

GP_TEST(non_finite_value_refused)
{
    char dir[] = "/tmp/gp_h5md_XXXXXX", log[256], out[256], err[512] = "";
    GP_ASSERT(mkdtemp(dir) != NULL);
    snprintf(log, sizeof log, "%s/frames.log", dir);
    snprintf(out, sizeof out, "%s/traj.h5", dir);
    GP_ASSERT(make_log(log, 1) == 0);
    GP_ASSERT(write_traj(log, out, err, sizeof err) != 0);
    GP_ASSERT_CONTAINS(err, "non-finite");
    free_frames();
    unlink(out), unlink(log), rmdir(dir);
}

/* Do two trajectories of 6 frames and n rows hold the same values, bit for bit? */
static int same_datasets(const char *a, const char *b, size_t n)
{
    static const char *const el[] = {"position", "velocity", "image", "id", "frozen"};
    static const size_t comp[] = {3, 3, 3, 1, 1}, sz[] = {4, 4, 4, 4, 1};
    hid_t fa = H5Fopen(a, H5F_ACC_RDONLY, H5P_DEFAULT),
          fb = H5Fopen(b, H5F_ACC_RDONLY, H5P_DEFAULT);
    int same = fa >= 0 && fb >= 0;
    for (int e = 0; e < 5 && same; e++) {
        char path[96];
        snprintf(path, sizeof path, "/particles/all/%s/value", el[e]);
        hid_t mt = e < 2 ? H5T_NATIVE_FLOAT : e < 4 ? H5T_NATIVE_INT32 : H5T_NATIVE_UINT8;
        size_t cnt = 6 * n * comp[e];
        float *x = read_all(fa, path, mt, sz[e], cnt), *y = read_all(fb, path, mt, sz[e], cnt);
        same = x && y && memcmp(x, y, cnt * sz[e]) == 0;
        if (!same) printf("%s differs\n", el[e]);
        free(x), free(y);
    }
    if (fa >= 0) H5Fclose(fa);
    if (fb >= 0) H5Fclose(fb);
    return same;
}

GP_TEST(sparse_log_same_trajectory)
{
    char dir[] = "/tmp/gp_h5md_XXXXXX", dl[256], sl[256], dh[256], sh[256], err[512] = "";
    GP_ASSERT(mkdtemp(dir) != NULL);
    snprintf(dl, sizeof dl, "%s/dense.log", dir), snprintf(sl, sizeof sl, "%s/sparse.log", dir);
    snprintf(dh, sizeof dh, "%s/dense.h5", dir), snprintf(sh, sizeof sh, "%s/sparse.h5", dir);
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    p.nthreads = 1;
    p.box_lo[0] = p.box_lo[1] = p.box_lo[2] = 0, p.box_hi[0] = p.box_hi[1] = p.box_hi[2] = 0.04;
    struct gp_dem *sim = gp_dem_create(&p, NULL);
    GP_ASSERT(sim != NULL);
    int sp0 = gp_dem_species_add(sim, 0.003, 2500);
    double pt[3] = {0, 0, 0}, nz[3] = {0, 0, 1};
    gp_dem_plane_add(sim, pt, nz, 0.4, NULL);
    struct gp_dem_region reg = {GP_DEM_REGION_BOX, {0, 0, 0}, {0.04, 0.04, 0.04}, 0, {0, 0}, 0};
    struct gp_dem_mix mix = {1, {sp0}, {1}, 0};
    GP_ASSERT_EQ_INT(gp_dem_fill(sim, &reg, &mix, 400, 0, NULL, NULL), GP_DEM_OK);
    /* the archive: rows that left the engine (IDs past the engine's), growing every frame */
    enum { NA = 6 * 50 };
    uint32_t aid[NA];
    double apos[3 * NA], arad[NA];
    uint8_t asp[NA];
    struct dem_archive ar = {0, NA, aid, apos, arad, asp};
    FILE *fd = fopen(dl, "wb"), *fs = fopen(sl, "wb");
    GP_ASSERT(fd && fs);
    struct dem_rows rd = {0}, rs = {0};
    struct dem_fixed fx = {0};
    size_t ne = gp_dem_count(sim);
    double zero[3] = {0, 0, 0};
    for (size_t t = 0; t < 6; t++) {
        gp_dem_run(sim, 200, NULL, 0, NULL);
        /* freeze 20 particles per frame; particle 0 thaws at frame 3 and freezes again at 5 */
        for (uint32_t id = (uint32_t)(20 * t); id < 20 * t + 20; id++)
            GP_ASSERT_EQ_INT(gp_dem_particle_kind_set(sim, id, GP_DEM_FROZEN), GP_DEM_OK);
        if (t == 3 || t == 5)
            gp_dem_particle_kind_set(sim, 0, t == 3 ? GP_DEM_MOBILE : GP_DEM_FROZEN);
        for (size_t k = 0; k < 50 * (t % 3 != 1); k++, ar.n++) {
            aid[ar.n] = (uint32_t)(ne + ar.n);
            for (int c = 0; c < 3; c++) apos[3 * ar.n + c] = 0.04 * urand();
            arad[ar.n] = 0.0015, asp[ar.n] = 0;
        }
        size_t nrows = ne + ar.n;
        /* dense: what dem_loop.c's gather writes */
        GP_ASSERT(dem_rows_gather(&rd, sim, nrows, zero, zero, (int[3]){0, 0, 0}, NULL, NULL) == 0);
        for (size_t k = 0; k < ar.n; k++) {
            for (int c = 0; c < 3; c++) rd.pos[3 * aid[k] + c] = (float)apos[3 * k + c];
            for (int c = 0; c < 3; c++) rd.vel[3 * aid[k] + c] = 0;
            rd.frozen[aid[k]] = 1;
        }
        GP_ASSERT(dem_framelog_append(fd, 0.01 * (double)t, (int64_t)(200 * t), &rd) == 0);
        GP_ASSERT(dem_framelog_append_sparse(fs, 0.01 * (double)t, (int64_t)(200 * t), nrows, sim,
                                             &ar, &fx, &rs) == 0);
    }
    long bd = ftell(fd), bs = ftell(fs);
    fclose(fd), fclose(fs);
    /* a resume rebuilds the fixed rows from the log */
    struct dem_fixed fy = {0};
    FILE *fr = fopen(sl, "rb");
    GP_ASSERT(fr && dem_framelog_fixed_scan(fr, 6, &fy) == 0 && ftell(fr) == bs);
    fclose(fr);
    size_t nfix = 0;
    for (size_t i = 0; i < ne + ar.n; i++) {
        GP_ASSERT_EQ_INT(fy.flag[i], fx.flag[i]);
        nfix += fx.flag[i];
    }
    GP_ASSERT_EQ_INT(nfix, 120 + ar.n);
    free(fx.flag), free(fy.flag);
    printf("sparse log %ld bytes, dense %ld (%.2f)\n", bs, bd, (double)bs / (double)bd);
    GP_ASSERT(bs < 0.8 * bd);
    size_t n = ne + ar.n;
    int32_t *spc = calloc(n, sizeof *spc);
    float *dia = calloc(n, sizeof *dia);
    struct dem_h5_meta m = {0};
    m.stage = "dem.heap", m.task_key = "", m.host_version = "test", m.heap = 1;
    m.edges[0] = m.edges[1] = m.edges[2] = 0.04;
    m.boundary[0] = m.boundary[1] = m.boundary[2] = "none";
    m.n = n, m.species = spc, m.diameter = dia;
    GP_ASSERT_MSG(dem_h5md_write(dh, dl, 6, &m, NULL, NULL, err, sizeof err) == 0, "%s", err);
    GP_ASSERT_MSG(dem_h5md_write(sh, sl, 6, &m, NULL, NULL, err, sizeof err) == 0, "%s", err);
    /* the same datasets bit for bit (the files' bytes may differ: HDF5's scale-offset header
     * carries unset padding bytes) */
    GP_ASSERT_EQ_INT(same_datasets(dh, sh, n), 1);
    /* a sparse log cut short is refused */
    GP_ASSERT(truncate(sl, bs - 7) == 0);
    GP_ASSERT(dem_h5md_write(sh, sl, 6, &m, NULL, NULL, err, sizeof err) != 0);
    GP_ASSERT_CONTAINS(err, "truncated");
    free(spc), free(dia);
    dem_rows_free(&rd), dem_rows_free(&rs);
    gp_dem_destroy(sim);
    unlink(dh), unlink(sh), unlink(dl), unlink(sl), rmdir(dir);
}

GP_TEST_MAIN(round_trip_within_quantum, non_finite_value_refused, sparse_log_same_trajectory)
