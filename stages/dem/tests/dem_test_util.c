/*
 * dem_test_util.c: the helpers of dem_test_util.h (species table, HDF5 readers, file compare).
 */
#include "dem_test_util.h"

#include <hdf5.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void dem_test_species(const char *path, double d_l, double R_d, double R_rho, double c_l)
{
    FILE *f = fopen(path, "w");
    if (!f) return;
    double d_s = d_l / R_d, rho_s = 1000, rho_l = R_rho * rho_s;
    fprintf(f,
            "{\"schema\": \"granpipe.species/1\", \"c_l\": %.17g, \"R_d\": %.17g, \"R_rho\": "
            "%.17g, \"species\": [{\"name\": \"large\", \"diameter\": %.17g, \"density\": %.17g, "
            "\"volume_fraction\": %.17g, \"size_spread\": %.17g}, {\"name\": \"small\", "
            "\"diameter\": %.17g, \"density\": %.17g, \"volume_fraction\": %.17g, "
            "\"size_spread\": %.17g}]}\n",
            c_l, R_d, R_rho, d_l, rho_l, c_l, DEM_TEST_SPREAD, d_s, rho_s, 1 - c_l,
            DEM_TEST_SPREAD);
    fclose(f);
}

double *dem_test_read(const char *file, const char *dset, size_t *n, size_t dims[3])
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t f = H5Fopen(file, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) return NULL;
    hid_t d = H5Dopen2(f, dset, H5P_DEFAULT);
    double *v = NULL;
    if (d >= 0) {
        hid_t s = H5Dget_space(d);
        hsize_t hd[3] = {1, 1, 1};
        int r = H5Sget_simple_extent_ndims(s);
        H5Sget_simple_extent_dims(s, hd, NULL);
        size_t m = 1;
        for (int i = 0; i < r; i++) m *= hd[i];
        for (int i = 0; i < 3; i++) dims[i] = i < r ? hd[i] : 1;
        v = malloc((m + 1) * sizeof *v);
        if (v && H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v) < 0) {
            free(v);
            v = NULL;
        }
        *n = m;
        H5Sclose(s);
        H5Dclose(d);
    }
    H5Fclose(f);
    return v;
}

double *dem_test_frame(const char *file, const char *dset, size_t t, size_t *n_rows)
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t f = H5Fopen(file, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) return NULL;
    hid_t d = H5Dopen2(f, dset, H5P_DEFAULT);
    double *v = NULL;
    if (d >= 0) {
        hid_t s = H5Dget_space(d);
        hsize_t hd[3] = {1, 1, 1};
        int r = H5Sget_simple_extent_ndims(s);
        H5Sget_simple_extent_dims(s, hd, NULL);
        hsize_t start[3] = {t, 0, 0}, cnt[3] = {1, hd[1], r > 2 ? hd[2] : 1};
        H5Sselect_hyperslab(s, H5S_SELECT_SET, start, NULL, cnt, NULL);
        hsize_t m = cnt[1] * cnt[2];
        hid_t ms = H5Screate_simple(1, &m, NULL);
        v = malloc((m + 1) * sizeof *v);
        if (v && H5Dread(d, H5T_NATIVE_DOUBLE, ms, s, H5P_DEFAULT, v) < 0) {
            free(v);
            v = NULL;
        }
        *n_rows = hd[1];
        H5Sclose(ms);
        H5Sclose(s);
        H5Dclose(d);
    }
    H5Fclose(f);
    return v;
}

double dem_test_attr(const char *file, const char *obj, const char *name)
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    double v = NAN;
    hid_t f = H5Fopen(file, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) return v;
    hid_t a = H5Aopen_by_name(f, obj, name, H5P_DEFAULT, H5P_DEFAULT);
    if (a >= 0) {
        H5Aread(a, H5T_NATIVE_DOUBLE, &v);
        H5Aclose(a);
    }
    H5Fclose(f);
    return v;
}

int dem_test_same_file(const char *a, const char *b)
{
    FILE *fa = fopen(a, "rb"), *fb = fopen(b, "rb");
    int same = fa && fb;
    while (same) {
        int ca = fgetc(fa), cb = fgetc(fb);
        if (ca != cb) same = 0;
        if (ca == EOF || cb == EOF) break;
    }
    if (fa) fclose(fa);
    if (fb) fclose(fb);
    return same;
}
