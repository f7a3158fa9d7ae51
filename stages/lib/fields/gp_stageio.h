/*
 * gp_stageio.h: small HDF5 helpers, the `fields` artifact reader, the derivation of fields from
 * accumulated window sums and the coarse-graining kernels, shared by the analysis stages (bin,
 * fitflux, validate, continuum, report). A static library (gp_stageio) linked into
 * each stage module; no host symbols, no granpipe headers beyond the types.
 *
 * Owns: creating/opening HDF5 files with the error stack silenced, writing whole datasets (with
 * intermediate groups and a `unit` attribute), reading whole datasets into malloc'ed buffers,
 * scalar attributes, the /parameters/granpipe provenance group (docs/formats.md), and
 * gp_fields_load(): the parts of a `fields` file (docs/formats.md) that downstream stages use;
 * gp_fields_load_blocks(): its per-time-block sums; gp_fields_derive(): fields, selection and
 * flux samples from window sums; gp_cg_*: the 1-D kernels of the coarse-graining estimators.
 * Errors: functions return 0 on success and -1 on failure (the caller reports with api->error).
 * Memory from the readers is plain malloc(); release with free() or gp_fields_release().
 * Thread-safety: the HDF5 functions are not (the library is built without its thread-safe
 * option); gp_fields_derive and gp_cg_* are reentrant.
 */
#ifndef GP_STAGEIO_H
#define GP_STAGEIO_H

#include <hdf5.h>
#include <stddef.h>
#include <stdint.h>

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

/* Per-time-block window sums of a `fields` file (/blocks, docs/formats.md): block b holds the
 * sums over its frames of the same quantities as bin's accumulator, each [NB][2][NZ][NX]
 * (index 0 = large). Absent in files written before blocks existed (nblocks = 0). */
struct gp_fields_blocks {
    size_t nblocks, nx, nz;
    double x0, z0, dx, dz, cell_volume;
    int tumbler;
    double L, r0, d_s;
    double phi_min, shear_min, layer_u_frac, feed_margin, end_margin;
    int64_t min_count;
    int64_t *nframes;        /* nblocks */
    double *t0, *t1;         /* nblocks: first and last frame time of the block (s) */
    int64_t *count;          /* nblocks * 2 * nz * nx */
    double *vol, *vvx, *vvz; /* nblocks * 2 * nz * nx */
};

/* Load /blocks with the grid and selection attributes; 0 with nblocks = 0 when the file has no
 * /blocks; -1 with a message in err on a malformed file. Release with gp_fields_blocks_release. */
int gp_fields_load_blocks(const char *path, struct gp_fields_blocks *b, char *err, size_t err_size);
void gp_fields_blocks_release(struct gp_fields_blocks *b);

/* Window sums on an NX x NZ grid (cell [j*nx + i], species s at offset s*nz*nx): sample counts
 * of particle centres, volume, volume x v_x, volume x v_z, over nframes frames. Borrowed. */
struct gp_fields_accum {
    size_t nx, nz;
    double x0, z0, dx, dz; /* lower-left grid corner, cell sizes (m) */
    double cell_volume;    /* dx dz times the depth (heap T, tumbler L_y), m^3 */
    double nframes;
    const int64_t *count;
    const double *vol, *vvx, *vvz;
};

/* The selection rules (docs/stages.md `bin`). */
struct gp_fields_select {
    double phi_min, shear_min, layer_u_frac, feed_margin, end_margin;
    int64_t min_count;
};

/* Derived fields (docs/formats.md `fields`), all nz*nx unless stated; malloc'ed. */
struct gp_fields_derived {
    double *volume;         /* 2*nz*nx species solid fraction */
    double *solid_fraction; /* nz*nx */
    double *c, *u, *shear;
    double *w_species, *w, *flux; /* 2*nz*nx */
    unsigned char *selected;
    size_t n_samples;
    double *s_c, *s_phi, *s_x, *s_z, *s_shear;
    int *s_species;
    double delta, k; /* heap: measured layer thickness and decay constant (NaN if unknown) */
    double delta0;   /* tumbler: depth of u_x = 0 at x = 0 */
};

/* Derive fields, the selection and the flux samples from window sums (heap: x in [0, L] from
 * the feed-zone edge; tumbler: x in [-r0, r0]). Returns 0, or -1 when out of memory (out then
 * holds no allocation). Reentrant. Release with gp_fields_derived_release. */
int gp_fields_derive(const struct gp_fields_accum *a, const struct gp_fields_select *sel,
                     int tumbler, double L, double r0, double d_s, struct gp_fields_derived *out);
void gp_fields_derived_release(struct gp_fields_derived *f);

/* Coarse-graining kernels (docs/numerics.md): 1-D kernels of standard deviation sigma, applied
 * as a product in x and z. GP_CG_LUCY: (5/4c)(1 + 3|s|/c)(1 - |s|/c)^3 on |s| < c with
 * c = sqrt(21/2) sigma; GP_CG_GAUSS: the normal density cut at 3 sigma and renormalised. */
enum gp_cg_kernel { GP_CG_LUCY = 1, GP_CG_GAUSS = 2 };

/* Half-width of the kernel's support (m). Reentrant. */
double gp_cg_support(enum gp_cg_kernel k, double sigma);
/* Integral of the kernel from -infinity to s (0 below the support, 1 above). Reentrant. */
double gp_cg_cdf(enum gp_cg_kernel k, double sigma, double s);
/* Weights of a particle at x over the cells [x0 + i dx, x0 + (i+1) dx), i = 0..n-1: the exact
 * integral of the kernel over each cell. Writes at most wmax weights, for cells *first ..
 * *first + return - 1 (cells outside the grid are skipped, so the weights sum to 1 when the
 * support lies inside the grid, less otherwise). Reentrant. */
size_t gp_cg_weights(enum gp_cg_kernel k, double sigma, double x, double x0, double dx, size_t n,
                     size_t *first, double *w, size_t wmax);

#endif /* GP_STAGEIO_H */
