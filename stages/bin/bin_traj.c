/*
 * bin_traj.c: reading H5MD trajectories frame by frame for the `bin` stage, and the flow frames:
 * the heap's rotated frame rising with the tracked free surface (from /observables/free_surface)
 * and the tumbler's free-surface frame measured from the particles of each frame. The frame
 * datasets stay open between frames, so chunks that hold several frames are decoded once.
 */
#include "bin_int.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static double traj_attr(hid_t f, const char *name, double def)
{
    double v;
    return gp_h5_get_attr_double(f, "/parameters/granpipe", name, &v) == 0 ? v : def;
}

void bin_traj_close(struct bin_traj *tr)
{
    for (int k = 0; k < 4 && tr->ds_open; k++)
        if (tr->ds[k] >= 0) H5Dclose(tr->ds[k]);
    if (tr->f >= 0) H5Fclose(tr->f);
    free(tr->time);
    free(tr->species);
    free(tr->diameter);
    free(tr->fs_time);
    free(tr->fs_angle);
    free(tr->fs_icpt);
    free(tr->pos);
    free(tr->vel);
    free(tr->id);
    free(tr->frozen);
    memset(tr, 0, sizeof *tr);
    tr->f = H5I_INVALID_HID;
}

int bin_traj_open(struct bin_traj *tr, const char *path, const char *flow, char *err, size_t esz)
{
    memset(tr, 0, sizeof *tr);
    for (int k = 0; k < 4; k++) tr->ds[k] = H5I_INVALID_HID;
    tr->f = gp_h5_open(path);
    if (tr->f < 0) {
        snprintf(err, esz, "cannot open the trajectory '%s'", path ? path : "(null)");
        return -1;
    }
    char fl[32] = "";
    gp_h5_get_attr_string(tr->f, "/parameters/granpipe", "flow", fl, sizeof fl);
    if (flow && strcmp(flow, "auto")) snprintf(fl, sizeof fl, "%s", flow);
    if (strcmp(fl, "heap") && strcmp(fl, "tumbler")) {
        snprintf(err, esz, "trajectory '%s': unknown flow '%s' (set parameter flow)", path, fl);
        goto fail;
    }
    tr->tumbler = !strcmp(fl, "tumbler");
    size_t n = 0;
    if (gp_h5_read_double(tr->f, "/particles/all/position/time", &tr->time, NULL, NULL, &tr->nt) !=
            0 ||
        tr->nt == 0) {
        snprintf(err, esz, "trajectory '%s': no /particles/all/position/time", path);
        goto fail;
    }
    if (gp_h5_read_int(tr->f, "/particles/all/species", &tr->species, NULL, NULL, &tr->n) != 0 ||
        gp_h5_read_double(tr->f, "/particles/all/diameter", &tr->diameter, NULL, NULL, &n) != 0 ||
        n != tr->n || tr->n == 0) {
        snprintf(err, esz, "trajectory '%s': missing or inconsistent species/diameter", path);
        goto fail;
    }
    hid_t f = tr->f;
    tr->d_s = traj_attr(f, "d_s", NAN);
    tr->d_l = traj_attr(f, "d_l", NAN);
    tr->R_rho = traj_attr(f, "R_rho", NAN);
    if (!isfinite(tr->R_rho)) {
        double rl = traj_attr(f, "rho_l", NAN), rs = traj_attr(f, "rho_s", NAN);
        tr->R_rho = rl / rs;
    }
    if (!(tr->d_s > 0)) {
        double dmin = HUGE_VAL;
        for (size_t i = 0; i < tr->n; i++)
            if (tr->diameter[i] > 0 && tr->diameter[i] < dmin) dmin = tr->diameter[i];
        tr->d_s = dmin;
    }
    if (tr->tumbler) {
        tr->r0 = traj_attr(f, "r0", NAN);
        tr->L_y = traj_attr(f, "L_y", NAN);
        tr->omega = traj_attr(f, "omega", NAN);
        tr->c_bar = traj_attr(f, "c_l", NAN);
        if (!(tr->r0 > 0) || !(tr->L_y > 0)) {
            snprintf(err, esz, "trajectory '%s': tumbler needs attributes r0 and L_y > 0", path);
            goto fail;
        }
    } else {
        tr->W = traj_attr(f, "W", NAN);
        tr->W_f = traj_attr(f, "W_f", NAN);
        tr->T = traj_attr(f, "T", NAN);
        tr->beta = traj_attr(f, "beta", NAN);
        tr->q = traj_attr(f, "q", NAN);
        tr->c_bar = traj_attr(f, "feed_c_l", NAN);
        size_t a = 0, b = 0;
        if (!(tr->W > 0) || !(tr->T > 0) || !isfinite(tr->W_f) ||
            gp_h5_read_double(f, "/observables/free_surface/time", &tr->fs_time, NULL, NULL,
                              &tr->ns) != 0 ||
            gp_h5_read_double(f, "/observables/free_surface/angle", &tr->fs_angle, NULL, NULL,
                              &a) != 0 ||
            gp_h5_read_double(f, "/observables/free_surface/intercept", &tr->fs_icpt, NULL, NULL,
                              &b) != 0 ||
            a != tr->ns || b != tr->ns || tr->ns == 0) {
            snprintf(err, esz,
                     "trajectory '%s': heap needs attributes W, W_f, T and "
                     "/observables/free_surface time/angle/intercept",
                     path);
            goto fail;
        }
    }
    tr->pos = malloc(tr->n * 3 * sizeof(float));
    tr->vel = malloc(tr->n * 3 * sizeof(float));
    tr->id = malloc(tr->n * sizeof(int));
    tr->frozen = malloc(tr->n);
    if (!tr->pos || !tr->vel || !tr->id || !tr->frozen) {
        snprintf(err, esz, "out of memory for %zu particles", tr->n);
        goto fail;
    }
    return 0;
fail:
    bin_traj_close(tr);
    return -1;
}

/* Frame t of the open dataset d (H5I_INVALID_HID: absent, returns 1) into buf. */
static int traj_slab(hid_t d, size_t t, size_t n, size_t ncomp, hid_t mtype, void *buf)
{
    if (d == H5I_INVALID_HID) return 1;
    hid_t s = H5Dget_space(d);
    int rank = H5Sget_simple_extent_ndims(s);
    hsize_t dims[3] = {0, 0, 0};
    H5Sget_simple_extent_dims(s, dims, NULL);
    int rc = -1;
    if (((rank == 3 && ncomp == dims[2]) || (rank == 2 && ncomp == 1)) && dims[0] > t &&
        dims[1] == n) {
        /* one component at a time into a contiguous buffer, then interleaved here: the
         * trajectory keeps one chunk per component, and a strided memory selection across
         * chunks costs HDF5 several times the decoding */
        size_t es = H5Tget_size(mtype);
        char *tmp = ncomp > 1 ? malloc(n * es + 1) : buf;
        hsize_t md = n;
        hid_t ms = H5Screate_simple(1, &md, NULL);
        rc = tmp ? 0 : -1;
        for (size_t c = 0; rc == 0 && c < ncomp; c++) {
            hsize_t start[3] = {t, 0, c}, cnt[3] = {1, n, 1};
            H5Sselect_hyperslab(s, H5S_SELECT_SET, start, NULL, cnt, NULL);
            rc = H5Dread(d, mtype, ms, s, H5P_DEFAULT, tmp) >= 0 ? 0 : -1;
            for (size_t i = 0; rc == 0 && ncomp > 1 && i < n; i++)
                memcpy((char *)buf + (i * ncomp + c) * es, tmp + i * es, es);
        }
        H5Sclose(ms);
        if (ncomp > 1) free(tmp);
    }
    H5Sclose(s);
    return rc;
}

static const char *const traj_ds[4] = {"/particles/all/position/value",
                                       "/particles/all/velocity/value", "/particles/all/id/value",
                                       "/particles/all/frozen/value"};

int bin_traj_read(struct bin_traj *tr, size_t t, char *err, size_t esz)
{
    int k = 0, rc = 0;
    if (!tr->ds_open) {
        tr->ds_open = 1;
        for (; k < 4; k++) {
            tr->ds[k] = H5I_INVALID_HID;
            if (gp_h5_exists(tr->f, traj_ds[k]) &&
                (tr->ds[k] = H5Dopen2(tr->f, traj_ds[k], H5P_DEFAULT)) < 0) {
                tr->ds[k] = H5I_INVALID_HID;
                goto bad;
            }
        }
    }
    for (k = 0; k < 2; k++)
        if (traj_slab(tr->ds[k], t, tr->n, 3, H5T_NATIVE_FLOAT, k ? tr->vel : tr->pos) != 0)
            goto bad;
    rc = traj_slab(tr->ds[k], t, tr->n, 1, H5T_NATIVE_INT, tr->id);
    if (rc < 0) goto bad;
    if (rc == 1)
        for (size_t i = 0; i < tr->n; i++) tr->id[i] = (int)i;
    k = 3;
    rc = traj_slab(tr->ds[k], t, tr->n, 1, H5T_NATIVE_UCHAR, tr->frozen);
    if (rc < 0) goto bad;
    if (rc == 1) memset(tr->frozen, 0, tr->n);
    return 0;
bad:
    snprintf(err, esz, "cannot read frame %zu of the trajectory (%s)", t, traj_ds[k]);
    return -1;
}

static double interp(const double *t, const double *v, size_t n, double x, double *slope)
{
    if (n == 1) {
        if (slope) *slope = 0;
        return v[0];
    }
    size_t k = 0;
    while (k + 2 < n && t[k + 1] < x) k++;
    double s = (v[k + 1] - v[k]) / (t[k + 1] - t[k]);
    if (slope) *slope = isfinite(s) ? s : 0;
    return v[k] + (isfinite(s) ? s * (x - t[k]) : 0);
}

/* Tumbler: least-squares line through the top of the pile in 14 columns over |x| < 0.7 r0; the
 * top of a column is the 3rd-highest particle centre (robust to a few saltating particles). */
static int frame_tumbler(const struct bin_traj *tr, struct bin_frame *fr)
{
    enum { NC = 14, KTOP = 3 };
    double top[NC][KTOP];
    for (int c = 0; c < NC; c++)
        for (int k = 0; k < KTOP; k++) top[c][k] = -HUGE_VAL;
    double x0 = -0.7 * tr->r0, w = 1.4 * tr->r0 / NC;
    for (size_t i = 0; i < tr->n; i++) {
        if (tr->id[i] < 0) continue;
        double x = tr->pos[3 * i], z = tr->pos[3 * i + 2];
        int c = (int)floor((x - x0) / w);
        if (c < 0 || c >= NC) continue;
        for (int k = 0; k < KTOP; k++)
            if (z > top[c][k]) {
                for (int m = KTOP - 1; m > k; m--) top[c][m] = top[c][m - 1];
                top[c][k] = z;
                break;
            }
    }
    double sx = 0, sz = 0, sxx = 0, sxz = 0;
    int m = 0;
    for (int c = 0; c < NC; c++) {
        if (!isfinite(top[c][KTOP - 1])) continue;
        double x = x0 + (c + 0.5) * w, z = top[c][KTOP - 1];
        sx += x, sz += z, sxx += x * x, sxz += x * z, m++;
    }
    if (m < 3) return -1;
    double b = (m * sxz - sx * sz) / (m * sxx - sx * sx), a = (sz - b * sx) / m;
    /* z = a + b x; the midpoint is the foot of the perpendicular from the axis. */
    fr->angle = atan(-b);
    fr->ox = -a * b / (1 + b * b);
    fr->oz = a / (1 + b * b);
    fr->vz_frame = 0;
    return 0;
}

int bin_frame_at(const struct bin_traj *tr, double t, struct bin_frame *fr)
{
    if (tr->tumbler) return frame_tumbler(tr, fr);
    double rate = 0;
    fr->angle = interp(tr->fs_time, tr->fs_angle, tr->ns, t, NULL);
    fr->oz = interp(tr->fs_time, tr->fs_icpt, tr->ns, t, &rate);
    fr->ox = tr->W_f;
    fr->vz_frame = rate;
    return isfinite(fr->angle) && isfinite(fr->oz) ? 0 : -1;
}

void bin_frame_apply(const struct bin_frame *fr, const float p[3], const float v[3], double *x,
                     double *z, double *vx, double *vz)
{
    double ca = cos(fr->angle), sa = sin(fr->angle);
    double px = p[0] - fr->ox, pz = p[2] - fr->oz, wx = v[0], wz = v[2] - fr->vz_frame;
    *x = px * ca - pz * sa;
    *z = px * sa + pz * ca;
    *vx = wx * ca - wz * sa;
    *vz = wx * sa + wz * ca;
}
