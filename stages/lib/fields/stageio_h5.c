/*
 * stageio_h5.c: the HDF5 helpers of gp_stageio.h (create/open, whole-dataset read/write,
 * scalar attributes, the provenance group).
 */
#include "gp_stageio.h"

#include <stdlib.h>
#include <string.h>

static void stageio_quiet(void)
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
}

hid_t gp_h5_create(const char *path)
{
    stageio_quiet();
    return path ? H5Fcreate(path, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT) : H5I_INVALID_HID;
}

hid_t gp_h5_open(const char *path)
{
    stageio_quiet();
    if (!path || H5Fis_hdf5(path) <= 0) return H5I_INVALID_HID;
    return H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
}

int gp_h5_exists(hid_t f, const char *path)
{
    /* H5Lexists needs every intermediate link to exist: walk the path. */
    char buf[256];
    size_t n = strlen(path);
    if (n >= sizeof buf) return 0;
    memcpy(buf, path, n + 1);
    for (size_t i = 1; i <= n; i++) {
        if (buf[i] == '/' || buf[i] == '\0') {
            char c = buf[i];
            buf[i] = '\0';
            if (H5Lexists(f, buf, H5P_DEFAULT) <= 0) return 0;
            buf[i] = c;
        }
    }
    return 1;
}

int gp_h5_set_attr_string(hid_t f, const char *obj, const char *name, const char *v)
{
    hid_t t = H5Tcopy(H5T_C_S1), s = H5Screate(H5S_SCALAR), a;
    H5Tset_size(t, strlen(v) + 1);
    H5Tset_strpad(t, H5T_STR_NULLTERM);
    if (H5Aexists_by_name(f, obj, name, H5P_DEFAULT) > 0)
        H5Adelete_by_name(f, obj, name, H5P_DEFAULT);
    a = H5Acreate_by_name(f, obj, name, t, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    int rc = a >= 0 && H5Awrite(a, t, v) >= 0 ? 0 : -1;
    if (a >= 0) H5Aclose(a);
    H5Sclose(s);
    H5Tclose(t);
    return rc;
}

int gp_h5_set_attr_double(hid_t f, const char *obj, const char *name, double v)
{
    hid_t s = H5Screate(H5S_SCALAR), a;
    if (H5Aexists_by_name(f, obj, name, H5P_DEFAULT) > 0)
        H5Adelete_by_name(f, obj, name, H5P_DEFAULT);
    a = H5Acreate_by_name(f, obj, name, H5T_IEEE_F64LE, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    int rc = a >= 0 && H5Awrite(a, H5T_NATIVE_DOUBLE, &v) >= 0 ? 0 : -1;
    if (a >= 0) H5Aclose(a);
    H5Sclose(s);
    return rc;
}

int gp_h5_get_attr_double(hid_t f, const char *obj, const char *name, double *v)
{
    if (H5Aexists_by_name(f, obj, name, H5P_DEFAULT) <= 0) return -1;
    hid_t a = H5Aopen_by_name(f, obj, name, H5P_DEFAULT, H5P_DEFAULT);
    if (a < 0) return -1;
    hid_t s = H5Aget_space(a);
    int rc = -1;
    if (H5Sget_simple_extent_npoints(s) == 1) {
        hid_t t = H5Aget_type(a);
        if (H5Tget_class(t) == H5T_FLOAT || H5Tget_class(t) == H5T_INTEGER)
            rc = H5Aread(a, H5T_NATIVE_DOUBLE, v) >= 0 ? 0 : -1;
        H5Tclose(t);
    }
    H5Sclose(s);
    H5Aclose(a);
    return rc;
}

int gp_h5_get_attr_string(hid_t f, const char *obj, const char *name, char *buf, size_t size)
{
    if (!size || H5Aexists_by_name(f, obj, name, H5P_DEFAULT) <= 0) return -1;
    hid_t a = H5Aopen_by_name(f, obj, name, H5P_DEFAULT, H5P_DEFAULT);
    if (a < 0) return -1;
    hid_t t = H5Aget_type(a);
    int rc = -1;
    if (H5Tget_class(t) == H5T_STRING) {
        if (H5Tis_variable_str(t) > 0) {
            char *p = NULL;
            hid_t mt = H5Tcopy(H5T_C_S1);
            H5Tset_size(mt, H5T_VARIABLE);
            H5Tset_cset(mt, H5Tget_cset(t)); /* HDF5 converts no ASCII <-> UTF-8 */
            if (H5Aread(a, mt, &p) >= 0 && p) {
                strncpy(buf, p, size - 1);
                buf[size - 1] = '\0';
                H5free_memory(p);
                rc = 0;
            }
            H5Tclose(mt);
        } else {
            size_t n = H5Tget_size(t);
            char *tmp = calloc(n + 1, 1);
            hid_t mt = H5Tcopy(H5T_C_S1);
            H5Tset_size(mt, n + 1);
            H5Tset_strpad(mt, H5T_STR_NULLTERM);
            H5Tset_cset(mt, H5Tget_cset(t));
            if (tmp && H5Aread(a, mt, tmp) >= 0) {
                strncpy(buf, tmp, size - 1);
                buf[size - 1] = '\0';
                rc = 0;
            }
            H5Tclose(mt);
            free(tmp);
        }
    }
    H5Tclose(t);
    H5Aclose(a);
    return rc;
}

int gp_h5_write(hid_t f, const char *path, hid_t type, int rank, const hsize_t *dims,
                const void *data, const char *unit)
{
    hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(lcpl, 1);
    hid_t ftype = type;
    if (H5Tequal(type, H5T_NATIVE_DOUBLE) > 0)
        ftype = H5T_IEEE_F64LE;
    else if (H5Tequal(type, H5T_NATIVE_INT64) > 0)
        ftype = H5T_STD_I64LE;
    else if (H5Tequal(type, H5T_NATIVE_INT32) > 0)
        ftype = H5T_STD_I32LE;
    else if (H5Tequal(type, H5T_NATIVE_UINT8) > 0)
        ftype = H5T_STD_U8LE;
    hid_t s = H5Screate_simple(rank, dims, NULL);
    hid_t d = H5Dcreate2(f, path, ftype, s, lcpl, H5P_DEFAULT, H5P_DEFAULT);
    int rc = d >= 0 && H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) >= 0 ? 0 : -1;
    if (d >= 0) H5Dclose(d);
    H5Sclose(s);
    H5Pclose(lcpl);
    if (rc == 0 && unit) rc = gp_h5_set_attr_string(f, path, "unit", unit);
    return rc;
}

int gp_h5_write_1d(hid_t f, const char *path, size_t n, const double *v, const char *unit)
{
    hsize_t d = n;
    return gp_h5_write(f, path, H5T_NATIVE_DOUBLE, 1, &d, v, unit);
}

#define GP_H5_MAX_BYTES ((size_t)1 << 36) /* 64 GiB */

static int stageio_read(hid_t f, const char *path, hid_t mtype, size_t esize, void **out,
                        hsize_t dims[4], int *rank, size_t *count)
{
    *out = NULL;
    if (!gp_h5_exists(f, path)) return -1;
    hid_t d = H5Dopen2(f, path, H5P_DEFAULT);
    if (d < 0) return -1;
    hid_t s = H5Dget_space(d);
    hsize_t dd[4] = {0, 0, 0, 0};
    int r = H5Sget_simple_extent_ndims(s);
    int rc = -1;
    if (r >= 0 && r <= 4) {
        H5Sget_simple_extent_dims(s, dd, NULL);
        /* The dimensions come from the file: refuse element counts whose byte size would
         * overflow or exceed what any artifact of ours holds (a hostile or damaged file). */
        size_t n = 1;
        int ok = 1;
        for (int i = 0; i < r && ok; i++) {
            if (dd[i] && n > GP_H5_MAX_BYTES / esize / (size_t)dd[i]) ok = 0;
            n *= (size_t)dd[i];
        }
        void *buf = ok ? malloc(n ? n * esize : 1) : NULL;
        if (buf && H5Dread(d, mtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) >= 0) {
            *out = buf;
            if (dims) memcpy(dims, dd, sizeof dd);
            if (rank) *rank = r;
            if (count) *count = n;
            rc = 0;
        } else {
            free(buf);
        }
    }
    H5Sclose(s);
    H5Dclose(d);
    return rc;
}

int gp_h5_read_double(hid_t f, const char *path, double **out, hsize_t dims[4], int *rank,
                      size_t *count)
{
    return stageio_read(f, path, H5T_NATIVE_DOUBLE, sizeof(double), (void **)out, dims, rank,
                        count);
}

int gp_h5_read_int(hid_t f, const char *path, int **out, hsize_t dims[4], int *rank, size_t *count)
{
    return stageio_read(f, path, H5T_NATIVE_INT, sizeof(int), (void **)out, dims, rank, count);
}

int gp_h5_provenance(hid_t f, const char *stage, const char *task_key, const char *version,
                     const char *schema)
{
    hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(lcpl, 1);
    hid_t g = H5Gcreate2(f, "/parameters/granpipe", lcpl, H5P_DEFAULT, H5P_DEFAULT);
    H5Pclose(lcpl);
    if (g < 0) return -1;
    H5Gclose(g);
    const char *o = "/parameters/granpipe";
    int rc = gp_h5_set_attr_string(f, o, "stage", stage ? stage : "");
    rc |= gp_h5_set_attr_string(f, o, "task_key", task_key ? task_key : "");
    rc |= gp_h5_set_attr_string(f, o, "granpipe", version ? version : "");
    rc |= gp_h5_set_attr_string(f, o, "schema", schema ? schema : "");
    return rc ? -1 : 0;
}
