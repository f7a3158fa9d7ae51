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
 * for bit as the dense log of the same states, at a fraction of its bytes, and so do an earlier
 * version's sparse log (float32 mobile rows) and a log that such a version started and this one
 * resumed; a resume's scan of the log finds the same fixed rows. A packed component (the sparse
 * log's mobile rows on the quantum) decodes to the writer's rounding of each value in its three
 * widths, and raw for a NaN or a value past 2^22 quanta; one cut short is refused.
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

/* A sparse frame as versions before DEM_FRAME_SPARSE_Q wrote it (float32 mobile rows and a
 * frozen byte), from the dense rows r of the same state: every frozen row is listed as fixed
 * (again, which the format allows), every other existing row as mobile. The writer must still
 * read the logs of heaps that such a version started. */
static int append_legacy_sparse(FILE *f, double time, int64_t step, const struct dem_rows *r,
                                size_t ne)
{
    struct dem_frame_hdr h = {time, step, (uint32_t)r->n, DEM_FRAME_SPARSE};
    uint32_t cnt[2] = {0, 0};
    for (size_t i = 0; i < r->n; i++) cnt[r->frozen[i] ? 0 : 1] += r->frozen[i] || i < ne;
    int bad = fwrite(&h, sizeof h, 1, f) != 1 || fwrite(cnt, sizeof cnt[0], 2, f) != 2;
    for (uint32_t i = 0; i < r->n; i++)
        if (r->frozen[i]) bad |= fwrite(&i, 4, 1, f) != 1;
    for (uint32_t i = 0; i < r->n; i++)
        if (r->frozen[i]) bad |= fwrite(r->pos + 3 * i, 4, 3, f) != 3;
    for (int q = 0; q < 4; q++) /* mobile: ids, positions, velocities, frozen bytes */
        for (uint32_t i = 0; i < ne; i++) {
            if (r->frozen[i]) continue;
            if (q == 0) bad |= fwrite(&i, 4, 1, f) != 1;
            if (q == 1 || q == 2) bad |= fwrite((q == 1 ? r->pos : r->vel) + 3 * i, 4, 3, f) != 3;
            if (q == 3) bad |= fputc(0, f) == EOF;
        }
    return bad ? -1 : 0;
}

/* The writer's rounding of v to the quantum 10^-digits (h5md_write.c quantize). */
static float on_quantum(float v, int digits)
{
    const double s = pow(10.0, digits);
    return (float)(round((double)v * s) / s);
}

GP_TEST(packed_component_round_trip)
{
    /* (a) heap positions over 0.5 m: width 2; (b) a range of over 65,535 quanta: width 4; (c) a
     * value at 2^22 quanta and (d) a NaN: the raw float32 values; (e) magnitudes up to just
     * under 2^22 quanta, where float32 is coarsest against the quantum */
    enum { M = 20000 };
    static float v[M], w[M];
    static int32_t scratch[M];
    const struct {
        double lo, span;
        int digits, width; /* the packing expected: 2, 4, or 0 (raw float32) */
    } c[] = {{0.0, 0.5, 5, 2},
             {-1.5, 3.0, 5, 4},
             {0.0, 0.5, 5, 0},
             {-1.0, 2.0, 4, 0},
             {-41.94, 83.88, 5, 4}};
    for (int k = 0; k < 5; k++) {
        for (size_t i = 0; i < M; i++) v[i] = (float)(c[k].lo + c[k].span * urand());
        if (k == 2) v[M / 2] = 41.94304f; /* 2^22 quanta of 1e-5 */
        if (k == 3) v[7] = NAN;
        const long bytes = 8 + (c[k].width ? c[k].width : 4) * M;
        FILE *f = tmpfile();
        GP_ASSERT(f != NULL);
        GP_ASSERT(dem_framelog_put_component(f, v, 1, M, c[k].digits, scratch) == 0);
        GP_ASSERT_EQ_INT(ftell(f), bytes);
        rewind(f);
        GP_ASSERT(dem_framelog_get_component(f, w, 1, M, c[k].digits, scratch) == 0);
        size_t bad = 0;
        for (size_t i = 0; i < M; i++) {
            const float want = c[k].width ? on_quantum(v[i], c[k].digits) : v[i];
            /* decoded as the writer would round it, and its rounding leaves it unchanged */
            if (isnan(v[i]))
                bad += !isnan(w[i]);
            else
                bad += memcmp(&w[i], &want, 4) != 0 ||
                       on_quantum(w[i], c[k].digits) != on_quantum(v[i], c[k].digits);
        }
        GP_ASSERT_MSG(bad == 0, "case %d: %zu values decode differently", k, bad);
        /* a component cut short is refused */
        rewind(f);
        GP_ASSERT(ftruncate(fileno(f), bytes - 1) == 0);
        GP_ASSERT(dem_framelog_get_component(f, w, 1, M, c[k].digits, scratch) != 0);
        fclose(f);
    }
}

GP_TEST(sparse_log_same_trajectory)
{
    char dir[] = "/tmp/gp_h5md_XXXXXX", dl[256], sl[256], dh[256], sh[256], err[512] = "";
    char ll[256], lh[256], ml[256], mh[256];
    GP_ASSERT(mkdtemp(dir) != NULL);
    snprintf(dl, sizeof dl, "%s/dense.log", dir), snprintf(sl, sizeof sl, "%s/sparse.log", dir);
    snprintf(dh, sizeof dh, "%s/dense.h5", dir), snprintf(sh, sizeof sh, "%s/sparse.h5", dir);
    /* the same states as an earlier version's sparse log, and as a log that such a version
     * started (frames 0-2) and this one resumed (a scan for the fixed rows, frames 3-5) */
    snprintf(ll, sizeof ll, "%s/legacy.log", dir), snprintf(lh, sizeof lh, "%s/legacy.h5", dir);
    snprintf(ml, sizeof ml, "%s/mixed.log", dir), snprintf(mh, sizeof mh, "%s/mixed.h5", dir);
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
    FILE *fd = fopen(dl, "wb"), *fs = fopen(sl, "wb"), *fl = fopen(ll, "wb"),
         *fm = fopen(ml, "w+b");
    GP_ASSERT(fd && fs && fl && fm);
    struct dem_rows rd = {0}, rs = {0}, rm = {0};
    struct dem_fixed fx = {0}, fxm = {0};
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
        GP_ASSERT(append_legacy_sparse(fl, 0.01 * (double)t, (int64_t)(200 * t), &rd, ne) == 0);
        if (t == 3) GP_ASSERT(dem_framelog_fixed_scan(fm, 3, &fxm) == 0);
        GP_ASSERT((t < 3 ? append_legacy_sparse(fm, 0.01 * (double)t, (int64_t)(200 * t), &rd, ne)
                         : dem_framelog_append_sparse(fm, 0.01 * (double)t, (int64_t)(200 * t),
                                                      nrows, sim, &ar, &fxm, &rm)) == 0);
    }
    long bd = ftell(fd), bs = ftell(fs), bl = ftell(fl);
    fclose(fd), fclose(fs), fclose(fl), fclose(fm);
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
    printf("sparse log %ld bytes, dense %ld (%.2f), an earlier version's sparse log %ld\n", bs, bd,
           (double)bs / (double)bd, bl);
    GP_ASSERT(bs < 0.8 * bd);
    free(fxm.flag);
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
    GP_ASSERT_MSG(dem_h5md_write(lh, ll, 6, &m, NULL, NULL, err, sizeof err) == 0, "%s", err);
    GP_ASSERT_MSG(dem_h5md_write(mh, ml, 6, &m, NULL, NULL, err, sizeof err) == 0, "%s", err);
    GP_ASSERT_EQ_INT(same_datasets(dh, lh, n), 1);
    GP_ASSERT_EQ_INT(same_datasets(dh, mh, n), 1);
    /* a sparse log cut short is refused */
    GP_ASSERT(truncate(sl, bs - 7) == 0);
    GP_ASSERT(dem_h5md_write(sh, sl, 6, &m, NULL, NULL, err, sizeof err) != 0);
    GP_ASSERT_CONTAINS(err, "truncated");
    free(spc), free(dia);
    dem_rows_free(&rd), dem_rows_free(&rs), dem_rows_free(&rm);
    gp_dem_destroy(sim);
    unlink(dh), unlink(sh), unlink(dl), unlink(sl), unlink(lh), unlink(ll), unlink(mh), unlink(ml);
    rmdir(dir);
}

GP_TEST_MAIN(round_trip_within_quantum, non_finite_value_refused, packed_component_round_trip,
             sparse_log_same_trajectory)
