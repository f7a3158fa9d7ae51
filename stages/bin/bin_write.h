/*
 * bin_write.h: private: the results of one `bin` run and their output (heap deposit statistics,
 * tumbler profile and core series, the fields HDF5 file, the metrics).
 */
#ifndef GP_BIN_WRITE_H
#define GP_BIN_WRITE_H

#include "bin_int.h"
#include "fitflux_core.h"

struct bin_out {
    const struct bin_traj *tr;
    const struct bin_grid *g;
    const struct bin_cfg *cfg;
    struct gp_fields_derived f;
    double L, t0, t1, angle, R_rho;
    int has_dep;
    double dep_c[GP_FITFLUX_SIGMA_NBINS], dep_x[GP_FITFLUX_SIGMA_NBINS + 1];
    struct gp_fitflux_sigma sigma;
    size_t n_dep_particles;
    size_t n_prof, n_core;
    double *prof_z, *prof_c, *core_t, *core_c, *core_rot;
    double c_core, c_core_se; /* mean over the tail; batch-means standard error */
};

int bin_heap_deposit(const struct gp_host_api *api, struct gp_task *task, struct bin_out *o,
                     double t0, double t1);
int bin_tumbler_profile(const struct gp_host_api *api, struct gp_task *task, struct bin_out *o,
                        const double *vl, const double *vs, const double *core_t,
                        const double *core_c, size_t ncore);
int bin_write(const struct gp_host_api *api, struct gp_task *task, struct bin_out *o);
void bin_out_release(struct bin_out *o);

#endif /* GP_BIN_WRITE_H */
