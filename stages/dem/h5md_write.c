/*
 * h5md_write.c: the H5MD 1.1 trajectory (docs/formats.md `trajectory`) made
 * from the frame log, and the heap's `deposit` artifact. Positions and velocities stay float32
 * datasets, rounded to a stated quantum (DEM_TRAJ_*_DIGITS) and packed by HDF5's scale-offset
 * filter (D-scale) plus deflate, one chunk per frame and component; image (integer scale-offset),
 * id and frozen (shuffle), which change rarely, deflated in chunks of several frames. step/time
 * shared by hard links; a fill value of -1 on id/value marks rows that do not exist yet. Object
 * time tracking is off so equal runs give byte-identical files.
 */
#include "dem_stage_int.h"

#include <hdf5.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static hid_t h5_group(hid_t parent, const char *name)
{
    hid_t gcpl = H5Pcreate(H5P_GROUP_CREATE);
    H5Pset_obj_track_times(gcpl, 0);
    hid_t g = H5Gcreate2(parent, name, H5P_DEFAULT, gcpl, H5P_DEFAULT);
    H5Pclose(gcpl);
    return g;
}

/* Strings are variable-length UTF-8, which h5py reads as str (fixed-length ones as bytes). */
static hid_t str_type(void)
{
    hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, H5T_VARIABLE);
    H5Tset_cset(t, H5T_CSET_UTF8);
    return t;
}

static int attr_str(hid_t obj, const char *name, const char *v)
{
    hid_t t = str_type();
    hid_t s = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate2(obj, name, t, s, H5P_DEFAULT, H5P_DEFAULT);
    int rc = a >= 0 && H5Awrite(a, t, &v) >= 0 ? 0 : -1;
    if (a >= 0) H5Aclose(a);
    H5Sclose(s);
    H5Tclose(t);
    return rc;
}

static int attr_strs(hid_t obj, const char *name, const char *const *v, size_t n)
{
    hid_t t = str_type();
    hsize_t d = n;
    hid_t s = H5Screate_simple(1, &d, NULL);
    hid_t a = H5Acreate2(obj, name, t, s, H5P_DEFAULT, H5P_DEFAULT);
    int rc = a >= 0 && H5Awrite(a, t, v) >= 0 ? 0 : -1;
    if (a >= 0) H5Aclose(a);
    H5Sclose(s);
    H5Tclose(t);
    return rc;
}

static int attr_num(hid_t obj, const char *name, hid_t type, size_t n, const void *v)
{
    hsize_t d = n;
    hid_t s = n == 1 ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &d, NULL);
    hid_t a = H5Acreate2(obj, name, type, s, H5P_DEFAULT, H5P_DEFAULT);
    int rc = a >= 0 && H5Awrite(a, type, v) >= 0 ? 0 : -1;
    if (a >= 0) H5Aclose(a);
    H5Sclose(s);
    return rc;
}

/* How a dataset is chunked and filtered: chunk dims (0 = contiguous), the decimal scale of the
 * float scale-offset filter (digits >= 0) or none (-1), the integer scale-offset filter,
 * shuffle, and the deflate level (0 = none). */
struct h5_layout {
    hsize_t chunk[3];
    int digits, so_int, shuffle, deflate;
};

static hid_t h5_dataset(hid_t parent, const char *name, hid_t ftype, int rank, const hsize_t *dims,
                        const struct h5_layout *lay, const void *fill, const char *unit)
{
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_obj_track_times(dcpl, 0);
    int ok = lay && lay->chunk[0] > 0;
    for (int i = 0; i < rank; i++) ok &= dims[i] > 0;
    if (ok) {
        H5Pset_chunk(dcpl, rank, lay->chunk);
        if (lay->digits >= 0) H5Pset_scaleoffset(dcpl, H5Z_SO_FLOAT_DSCALE, lay->digits);
        if (lay->so_int) H5Pset_scaleoffset(dcpl, H5Z_SO_INT, H5Z_SO_INT_MINBITS_DEFAULT);
        if (lay->shuffle) H5Pset_shuffle(dcpl);
        if (lay->deflate) H5Pset_deflate(dcpl, (unsigned)lay->deflate);
    }
    /* With a defined fill value (the default 0 counts) HDF5's float scale-offset filter takes
     * values within 10^-digits of it for the fill value and decodes the all-ones code as the
     * fill value: the top of a chunk whose range is 2^k - 1 quanta came back as 0. So the fill
     * value of these datasets is undefined, and the writer writes every element. */
    if (lay && lay->digits >= 0 && ok) H5Pset_fill_value(dcpl, ftype, NULL);
    if (fill) H5Pset_fill_value(dcpl, ftype, fill);
    hid_t s = H5Screate_simple(rank, dims, NULL);
    /* a chunk cache that holds the chunks of several frames (image: 3 components) until their
     * last frame is written, so each is compressed and written once */
    hid_t dapl = H5Pcreate(H5P_DATASET_ACCESS);
    H5Pset_chunk_cache(dapl, 521, 4u << 20, 0.75);
    hid_t d = H5Dcreate2(parent, name, ftype, s, H5P_DEFAULT, dcpl, dapl);
    H5Pclose(dapl);
    H5Sclose(s);
    H5Pclose(dcpl);
    if (d >= 0 && unit) attr_str(d, "unit", unit);
    return d;
}

/* Round v[0..n) to the nearest multiple of 10^-digits (a grid anchored at 0, so that 0 stays 0
 * and the scale-offset filter, whose grid starts at each chunk's minimum, loses nothing more).
 * -1 if a value is not finite or too large for the filter's 32-bit integers. */
static int quantize(float *v, size_t n, int digits)
{
    double s = pow(10.0, digits), lim = 1e9 / s;
    for (size_t k = 0; k < n; k++) {
        if (!(fabs(v[k]) < lim)) return -1;
        v[k] = (float)(round((double)v[k] * s) / s);
    }
    return 0;
}

static int h5_write_all(hid_t parent, const char *name, hid_t ftype, hid_t mtype, int rank,
                        const hsize_t *dims, const void *data, const char *unit)
{
    hid_t d = h5_dataset(parent, name, ftype, rank, dims, NULL, NULL, unit);
    if (d < 0) return -1;
    size_t n = 1;
    for (int i = 0; i < rank; i++) n *= dims[i];
    int rc = n == 0 || H5Dwrite(d, mtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) >= 0 ? 0 : -1;
    H5Dclose(d);
    return rc;
}

static int write_rows(hid_t d, hid_t mtype, size_t t, size_t n, size_t ncomp, const void *buf)
{
    if (n == 0) return 0;
    hid_t s = H5Dget_space(d);
    hsize_t start[3] = {t, 0, 0}, cnt[3] = {1, n, ncomp};
    int rank = H5Sget_simple_extent_ndims(s);
    H5Sselect_hyperslab(s, H5S_SELECT_SET, start, NULL, cnt, NULL);
    hsize_t m = n * ncomp;
    hid_t ms = H5Screate_simple(1, &m, NULL);
    (void)rank;
    int rc = H5Dwrite(d, mtype, ms, s, H5P_DEFAULT, buf) >= 0 ? 0 : -1;
    H5Sclose(ms);
    H5Sclose(s);
    return rc;
}

void dem_meta_attr(struct dem_h5_meta *m, const char *name, double v)
{
    if (m->n_attr >= 24) return;
    m->attr_name[m->n_attr] = name;
    m->attr_value[m->n_attr++] = v;
}

static int write_header(hid_t f, const struct dem_h5_meta *m, const char *schema)
{
    hid_t h = h5_group(f, "h5md");
    int ver[2] = {1, 1}, uver[2] = {1, 0};
    attr_num(h, "version", H5T_NATIVE_INT, 2, ver);
    hid_t a = h5_group(h, "author");
    attr_str(a, "name", "granpipe");
    H5Gclose(a);
    hid_t c = h5_group(h, "creator");
    attr_str(c, "name", "granpipe");
    attr_str(c, "version", m->host_version ? m->host_version : "unknown");
    H5Gclose(c);
    hid_t mo = h5_group(h, "modules");
    hid_t u = h5_group(mo, "units");
    attr_num(u, "version", H5T_NATIVE_INT, 2, uver);
    attr_str(u, "system", "SI");
    H5Gclose(u);
    H5Gclose(mo);
    H5Gclose(h);
    hid_t p = h5_group(f, "parameters");
    hid_t g = h5_group(p, "granpipe");
    attr_str(g, "stage", m->stage);
    attr_str(g, "task_key", m->task_key ? m->task_key : "");
    attr_str(g, "granpipe", m->host_version ? m->host_version : "unknown");
    attr_str(g, "schema", schema);
    attr_str(g, "flow", m->heap ? "heap" : "tumbler");
    for (int i = 0; i < m->n_attr; i++)
        attr_num(g, m->attr_name[i], H5T_NATIVE_DOUBLE, 1, &m->attr_value[i]);
    H5Gclose(g);
    H5Gclose(p);
    return 0;
}

static int write_surface(hid_t f, const struct dem_surface_hist *fs)
{
    hid_t o = h5_group(f, "observables");
    hid_t g = h5_group(o, "free_surface");
    hsize_t s = fs->n, k = fs->k, sk[2] = {fs->n, fs->k};
    int rc = 0;
    rc |= h5_write_all(g, "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, &s, fs->time, "s");
    rc |= h5_write_all(g, "x", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, &k, fs->x, "m");
    rc |= h5_write_all(g, "height", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 2, sk, fs->height, "m");
    rc |= h5_write_all(g, "angle", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, &s, fs->angle, "rad");
    rc |= h5_write_all(g, "intercept", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, &s, fs->icpt, "m");
    H5Gclose(g);
    H5Gclose(o);
    return rc;
}

/* Decode a sparse frame of kind `kind` (dem_stage_int.h) of n rows into r: archived rows (those
 * of earlier frames in apos/aflag and this frame's) fixed with velocity 0 and frozen 1, the
 * engine rows from the frame, every other row and every image 0. -1 if the frame is short or
 * names a row >= n. */
static int read_sparse(FILE *lf, uint32_t kind, size_t n, size_t N, struct dem_rows *r, float *apos,
                       uint8_t *aflag, uint32_t *sid, float *spos, float *svel, uint8_t *sfz,
                       int32_t *sq)
{
    uint32_t cnt[2];
    if (fread(cnt, sizeof cnt[0], 2, lf) != 2 || cnt[0] > N || cnt[1] > n) return -1;
    size_t na = cnt[0], nl = cnt[1];
    if (fread(sid, sizeof *sid, na, lf) != na || fread(spos, sizeof *spos, 3 * na, lf) != 3 * na)
        return -1;
    for (size_t k = 0; k < na; k++) {
        if (sid[k] >= n) return -1;
        aflag[sid[k]] = 1;
        memcpy(apos + 3 * (size_t)sid[k], spos + 3 * k, 3 * sizeof *spos);
    }
    if (fread(sid, sizeof *sid, nl, lf) != nl) return -1;
    if (kind == DEM_FRAME_SPARSE_Q) {
        memset(sfz, 0, nl);
        for (int c = 0; c < 6; c++)
            if (dem_framelog_get_component(lf, c < 3 ? spos + c : svel + c - 3, 3, nl,
                                           c < 3 ? DEM_TRAJ_POS_DIGITS : DEM_TRAJ_VEL_DIGITS, sq))
                return -1;
    } else if (fread(spos, sizeof *spos, 3 * nl, lf) != 3 * nl ||
               fread(svel, sizeof *svel, 3 * nl, lf) != 3 * nl || fread(sfz, 1, nl, lf) != nl) {
        return -1;
    }
    memset(r->pos, 0, 3 * n * sizeof(float));
    memset(r->vel, 0, 3 * n * sizeof(float));
    memset(r->img, 0, 3 * n * sizeof(int32_t));
    memset(r->frozen, 0, n);
    for (size_t i = 0; i < n; i++)
        if (aflag[i]) memcpy(r->pos + 3 * i, apos + 3 * i, 3 * sizeof(float)), r->frozen[i] = 1;
    for (size_t k = 0; k < nl; k++) {
        size_t i = sid[k];
        if (i >= n) return -1;
        memcpy(r->pos + 3 * i, spos + 3 * k, 3 * sizeof(float));
        memcpy(r->vel + 3 * i, svel + 3 * k, 3 * sizeof(float));
        r->frozen[i] = sfz[k];
    }
    return 0;
}

/* `done` of `total` frames written: the last DEM_WRITE_SHARE of the task's progress */
static void write_progress(const struct dem_loop *L, size_t done, size_t total)
{
    char note[96];
    snprintf(note, sizeof note, "writing the trajectory: frame %zu of %zu", done, total);
    L->api->progress(L->task, 1.0 - DEM_WRITE_SHARE * (1.0 - (double)done / (double)total), note);
}

int dem_h5md_write(const char *out, const char *log_path, size_t nframes,
                   const struct dem_h5_meta *m, const struct dem_surface_hist *fs,
                   const struct dem_loop *L, char *err, size_t esz)
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    FILE *lf = fopen(log_path, "rb");
    if (!lf) return snprintf(err, esz, "cannot open the frame log '%s'", log_path), -1;
    hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    H5Pset_libver_bounds(fapl, H5F_LIBVER_EARLIEST, H5F_LIBVER_V18);
    hid_t f = H5Fcreate(out, H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
    H5Pclose(fapl);
    if (f < 0) {
        fclose(lf);
        return snprintf(err, esz, "cannot create the trajectory '%s'", out), -1;
    }
    int rc = -1;
    size_t N = m->n, T = nframes;
    int64_t *steps = calloc(T + 1, sizeof *steps);
    double *times = calloc(T + 1, sizeof *times);
    struct dem_rows r = {0};
    r.pos = malloc((N + 1) * 3 * sizeof(float));
    r.vel = malloc((N + 1) * 3 * sizeof(float));
    r.img = malloc((N + 1) * 3 * sizeof(int32_t));
    r.frozen = malloc(N + 1);
    int32_t *ids = malloc((N + 1) * sizeof *ids);
    /* sparse frames: the archived rows so far, and one frame's entries */
    float *apos = malloc((N + 1) * 3 * sizeof *apos), *spos = malloc((N + 1) * 3 * sizeof *spos);
    float *svel = malloc((N + 1) * 3 * sizeof *svel);
    uint8_t *aflag = calloc(N + 1, 1), *sfz = malloc(N + 1);
    uint32_t *sid = malloc((N + 1) * sizeof *sid);
    int32_t *sq = malloc((N + 1) * sizeof *sq);
    hid_t pos = -1, vel = -1, img = -1, idd = -1, frz = -1;
    hid_t ga = -1, gp = -1, gpos = -1, gvel = -1, gimg = -1, gid = -1, gfrz = -1, box = -1;
    if (!steps || !times || !r.pos || !r.vel || !r.img || !r.frozen || !ids || !apos || !spos ||
        !svel || !aflag || !sfz || !sid || !sq) {
        snprintf(err, esz, "out of memory for %zu particles", N);
        goto done;
    }
    write_header(f, m, "granpipe.trajectory/1");
    gp = h5_group(f, "particles");
    ga = h5_group(gp, "all");
    box = h5_group(ga, "box");
    int dim = 3;
    attr_num(box, "dimension", H5T_NATIVE_INT, 1, &dim);
    attr_strs(box, "boundary", m->boundary, 3);
    hsize_t three = 3;
    h5_write_all(box, "edges", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, &three, m->edges, "m");
    gpos = h5_group(ga, "position");
    gvel = h5_group(ga, "velocity");
    gimg = h5_group(ga, "image");
    gid = h5_group(ga, "id");
    if (m->heap) gfrz = h5_group(ga, "frozen");
    hsize_t d3[3] = {T, N, 3}, d2[2] = {T, N};
    int32_t fill_id = -1;
    /* image, id and frozen change rarely: chunks of tf frames (<= 256 KiB, so a reader's
     * default 1 MiB chunk cache keeps a chunk while it reads its frames one by one) */
    hsize_t tf = (hsize_t)(262144 / (4 * (N ? N : 1)));
    tf = tf < 1 ? 1 : tf > 64 ? 64 : tf;
    tf = tf > T ? T : tf;
    struct h5_layout lpos = {{1, N, 1}, DEM_TRAJ_POS_DIGITS, 0, 0, 1};
    struct h5_layout lvel = {{1, N, 1}, DEM_TRAJ_VEL_DIGITS, 0, 0, 1};
    struct h5_layout limg = {{tf, N, 1}, -1, 1, 0, 4};
    struct h5_layout lrow = {{tf, N, 0}, -1, 0, 1, 4};
    pos = h5_dataset(gpos, "value", H5T_IEEE_F32LE, 3, d3, &lpos, NULL, "m");
    vel = h5_dataset(gvel, "value", H5T_IEEE_F32LE, 3, d3, &lvel, NULL, "m s-1");
    img = h5_dataset(gimg, "value", H5T_STD_I32LE, 3, d3, &limg, NULL, NULL);
    idd = h5_dataset(gid, "value", H5T_STD_I32LE, 2, d2, &lrow, &fill_id, NULL);
    if (m->heap) frz = h5_dataset(gfrz, "value", H5T_STD_U8LE, 2, d2, &lrow, NULL, NULL);
    if (pos < 0 || vel < 0 || img < 0 || idd < 0 || (m->heap && frz < 0)) {
        snprintf(err, esz, "cannot create the trajectory datasets in '%s'", out);
        goto done;
    }
    double qpos = pow(10.0, -DEM_TRAJ_POS_DIGITS), qvel = pow(10.0, -DEM_TRAJ_VEL_DIGITS);
    attr_num(pos, "quantum", H5T_NATIVE_DOUBLE, 1, &qpos);
    attr_num(vel, "quantum", H5T_NATIVE_DOUBLE, 1, &qvel);
    for (size_t i = 0; i < N; i++) ids[i] = (int32_t)i;
    for (size_t t = 0; t < T; t++) {
        struct dem_frame_hdr h;
        if (fread(&h, sizeof h, 1, lf) != 1 || h.n > N) {
            snprintf(err, esz, "frame log '%s' is truncated at frame %zu", log_path, t);
            goto done;
        }
        size_t n = h.n;
        if (h.kind == DEM_FRAME_SPARSE || h.kind == DEM_FRAME_SPARSE_Q) {
            if (read_sparse(lf, h.kind, n, N, &r, apos, aflag, sid, spos, svel, sfz, sq)) {
                snprintf(err, esz, "frame log '%s' is truncated or corrupt at frame %zu", log_path,
                         t);
                goto done;
            }
        } else if (h.kind != DEM_FRAME_DENSE || fread(r.pos, sizeof(float), 3 * n, lf) != 3 * n ||
                   fread(r.vel, sizeof(float), 3 * n, lf) != 3 * n ||
                   fread(r.img, sizeof(int32_t), 3 * n, lf) != 3 * n ||
                   fread(r.frozen, 1, n, lf) != n) {
            snprintf(err, esz, "frame log '%s' is truncated at frame %zu", log_path, t);
            goto done;
        }
        steps[t] = h.step, times[t] = h.time;
        if (quantize(r.pos, 3 * n, DEM_TRAJ_POS_DIGITS) ||
            quantize(r.vel, 3 * n, DEM_TRAJ_VEL_DIGITS)) {
            snprintf(err, esz, "frame %zu of '%s' has a non-finite or huge position or velocity", t,
                     log_path);
            goto done;
        }
        /* every row, those not inserted yet at 0: the chunks never rely on a fill value */
        memset(r.pos + 3 * n, 0, 3 * (N - n) * sizeof(float));
        memset(r.vel + 3 * n, 0, 3 * (N - n) * sizeof(float));
        if (write_rows(pos, H5T_NATIVE_FLOAT, t, N, 3, r.pos) ||
            write_rows(vel, H5T_NATIVE_FLOAT, t, N, 3, r.vel) ||
            write_rows(img, H5T_NATIVE_INT32, t, n, 3, r.img) ||
            write_rows(idd, H5T_NATIVE_INT32, t, n, 1, ids) ||
            (m->heap && write_rows(frz, H5T_NATIVE_UINT8, t, n, 1, r.frozen))) {
            snprintf(err, esz, "cannot write frame %zu of '%s'", t, out);
            goto done;
        }
        if (L) write_progress(L, t + 1, T);
    }
    hsize_t dT = T, dN = N;
    if (h5_write_all(gpos, "step", H5T_STD_I64LE, H5T_NATIVE_INT64, 1, &dT, steps, NULL) ||
        h5_write_all(gpos, "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, &dT, times, "s")) {
        snprintf(err, esz, "cannot write step/time of '%s'", out);
        goto done;
    }
    const char *elems[] = {"velocity", "image", "id", "frozen"};
    for (int e = 0; e < (m->heap ? 4 : 3); e++) {
        char a[64], b[64];
        snprintf(a, sizeof a, "/particles/all/%s/step", elems[e]);
        snprintf(b, sizeof b, "/particles/all/%s/time", elems[e]);
        H5Lcreate_hard(f, "/particles/all/position/step", f, a, H5P_DEFAULT, H5P_DEFAULT);
        H5Lcreate_hard(f, "/particles/all/position/time", f, b, H5P_DEFAULT, H5P_DEFAULT);
    }
    if (h5_write_all(ga, "species", H5T_STD_I32LE, H5T_NATIVE_INT32, 1, &dN, m->species, NULL) ||
        h5_write_all(ga, "diameter", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, 1, &dN, m->diameter, "m")) {
        snprintf(err, esz, "cannot write species/diameter of '%s'", out);
        goto done;
    }
    if (fs && write_surface(f, fs)) {
        snprintf(err, esz, "cannot write the free-surface history of '%s'", out);
        goto done;
    }
    rc = 0;
done:;
    hid_t ds[] = {pos, vel, img, idd, frz};
    for (int i = 0; i < 5; i++)
        if (ds[i] >= 0) H5Dclose(ds[i]);
    hid_t gs[] = {gpos, gvel, gimg, gid, gfrz, box, ga, gp};
    for (int i = 0; i < 8; i++)
        if (gs[i] >= 0) H5Gclose(gs[i]);
    if (H5Fclose(f) < 0 && rc == 0) rc = -1, snprintf(err, esz, "cannot close '%s'", out);
    fclose(lf);
    free(steps);
    free(times);
    free(ids);
    free(apos), free(spos), free(svel), free(aflag), free(sfz), free(sid), free(sq);
    dem_rows_free(&r);
    return rc;
}

int dem_deposit_write(const char *out, const struct dem_h5_meta *m, const struct gp_dem *sim,
                      const struct dem_archive *ar, double t_end, char *err, size_t esz)
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    size_t n = m->n;
    double *pos = calloc(3 * n + 1, sizeof *pos), *dia = calloc(n + 1, sizeof *dia);
    int32_t *sp = calloc(n + 1, sizeof *sp);
    int rc = -1;
    hid_t f = H5I_INVALID_HID;
    if (!pos || !dia || !sp) {
        snprintf(err, esz, "out of memory for the deposit");
        goto done;
    }
    const double *x = gp_dem_positions(sim), *rad = gp_dem_radii(sim);
    const uint32_t *ids = gp_dem_ids(sim);
    const uint8_t *s = gp_dem_species_ids(sim);
    for (size_t i = 0; i < gp_dem_count(sim); i++) {
        uint32_t id = ids[i];
        if (id >= n) continue;
        for (int c = 0; c < 3; c++) pos[3 * id + c] = x[3 * i + c];
        dia[id] = 2 * rad[i];
        sp[id] = s[i];
    }
    for (size_t k = 0; ar && k < ar->n; k++) {
        uint32_t id = ar->id[k];
        if (id >= n) continue;
        for (int c = 0; c < 3; c++) pos[3 * id + c] = ar->pos[3 * k + c];
        dia[id] = 2 * ar->rad[k];
        sp[id] = ar->species[k];
    }
    f = H5Fcreate(out, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    if (f < 0) {
        snprintf(err, esz, "cannot create the deposit '%s'", out);
        goto done;
    }
    struct dem_h5_meta mm = *m;
    dem_meta_attr(&mm, "t_end", t_end);
    write_header(f, &mm, "granpipe.deposit/1");
    hid_t g = h5_group(f, "deposit");
    hsize_t d2[2] = {n, 3}, d1 = n;
    int w = h5_write_all(g, "position", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 2, d2, pos, "m") ||
            h5_write_all(g, "species", H5T_STD_I32LE, H5T_NATIVE_INT32, 1, &d1, sp, NULL) ||
            h5_write_all(g, "diameter", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, &d1, dia, "m");
    H5Gclose(g);
    if (w) {
        snprintf(err, esz, "cannot write the deposit '%s'", out);
        goto done;
    }
    rc = 0;
done:
    if (f >= 0 && H5Fclose(f) < 0 && rc == 0) rc = -1;
    free(pos);
    free(dia);
    free(sp);
    return rc;
}
