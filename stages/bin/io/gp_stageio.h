/*
 * gp_stageio.h: small HDF5 helpers and the `fields` artifact reader shared by the analysis
 * stages (bin, fitflux, validate, continuum, report). A static library (gp_stageio) linked into
 * each stage module; no host symbols, no granpipe headers beyond the types.
 *
 * Owns: creating/opening HDF5 files with the error stack silenced, writing whole datasets (with
 * intermediate groups and a `unit` attribute), reading whole datasets into malloc'ed buffers,
 * scalar attributes, the /parameters/granpipe provenance group (docs/formats.md), and
 * gp_fields_load(): the parts of a `fields` file (docs/formats.md) that downstream stages use.
 * Errors: functions return 0 on success and -1 on failure (the caller reports with api->error).
 * Memory from the readers is plain malloc(); release with free() or gp_fields_release().
 */
#ifndef GP_STAGEIO_H
#define GP_STAGEIO_H

#include <hdf5.h>
#include <stddef.h>

/* Create (truncate) or open read-only; H5I_INVALID_HID on failure. Silences HDF5's error
 * printing for the process (stages report their own errors). */
hid_t gp_h5_create(const char *path);
hid_t gp_h5_open(const char *path);

/* 1 if the link `path` (e.g. "/fields/c") exists, else 0. */
int gp_h5_exists(hid_t f, const char *path);

/* Write a whole dataset of `type` (H5T_NATIVE_DOUBLE, _INT64, _INT32, _UINT8) with the given
 * rank/dims, creating intermediate groups; unit (may be NULL) becomes a string attribute. */
int gp_h5_write(hid_t f, const char *path, hid_t type, int rank, const hsize_t *dims,
                const void *data, const char *unit);
/* Shorthand for a 1-D float64 dataset. */
int gp_h5_write_1d(hid_t f, const char *path, size_t n, const double *v, const char *unit);

/* Read a whole dataset converted to double / int; *out is malloc'ed, dims (up to 4) and
 * *rank (may be NULL) receive the shape, *count the number of elements (may be NULL). */
int gp_h5_read_double(hid_t f, const char *path, double **out, hsize_t dims[4], int *rank,
                      size_t *count);
int gp_h5_read_int(hid_t f, const char *path, int **out, hsize_t dims[4], int *rank, size_t *count);

/* Scalar attributes on the object at obj ("/" or a group/dataset path). Creating an attribute
 * that exists replaces it. */
int gp_h5_set_attr_double(hid_t f, const char *obj, const char *name, double v);
int gp_h5_set_attr_string(hid_t f, const char *obj, const char *name, const char *v);
int gp_h5_get_attr_double(hid_t f, const char *obj, const char *name, double *v);
int gp_h5_get_attr_string(hid_t f, const char *obj, const char *name, char *buf, size_t size);

/* /parameters/granpipe with stage, task_key, granpipe (host version) and schema. */
int gp_h5_provenance(hid_t f, const char *stage, const char *task_key, const char *version,
                     const char *schema);

/* The parts of a `fields` artifact that downstream stages read. Missing parts are empty
 * (n = 0, NULL) and missing scalars NaN. */
struct gp_fields_file {
    char frame[16];    /* "heap" or "tumbler" */
    char source[16];   /* "dem" (bin) or "continuum" */
    char task_key[80]; /* of the task that wrote it ("" if absent) */
    double c_bar, R_d, R_rho, d_s, d_l;
    double sigma_hat, sigma_hat_sqrt, c_core, L, delta, k, q0, r0, delta0, omega;
    size_t n_dep;  /* 50 when a deposit profile is present */
    double *dep_c; /* n_dep */
    double *dep_x; /* n_dep + 1 edges */
    size_t n_core; /* core time series */
    double *core_t, *core_c, *core_rot;
    size_t n_prof; /* tumbler profile along the normal through the midpoint */
    double *prof_z, *prof_c;
    size_t n_samples; /* flux samples */
    double *s_c, *s_phi;
    int *s_species;
};

/* Load; returns 0, or -1 with a message in err. On failure ff holds no allocation. */
int gp_fields_load(const char *path, struct gp_fields_file *ff, char *err, size_t err_size);
void gp_fields_release(struct gp_fields_file *ff);

#endif /* GP_STAGEIO_H */
