/*
 * bin_int.h: private interface of the `bin` stage: configuration, the trajectory reader, the
 * flow-frame transforms and the Eulerian accumulator shared by bin.c, bin_traj.c, bin_grid.c
 * and bin_write.c.
 */
#ifndef GP_BIN_INT_H
#define GP_BIN_INT_H

#include <granpipe/stage.h>

#include "gp_stageio.h"

#include <stdint.h>

struct bin_cfg {
    const char *flow; /* auto|heap|tumbler */
    double dx, dz;    /* cell sizes in units of d_s */
    double depth, above;
    double t_start, t_end;
    int64_t stride;
    const char *volume; /* centre|overlap */
    double phi_min, shear_min, layer_u_frac, feed_margin, end_margin;
    int64_t min_count;
    double profile_halfwidth, core_z, core_halfwidth, core_tail;
    double deposit_depth;
    int deposit_window;
    double R_rho;
};

/* One open trajectory (docs/formats.md `trajectory`). */
struct bin_traj {
    hid_t f;
    int tumbler;
    size_t nt, n;     /* frames, particle rows */
    double *time;     /* nt */
    int *species;     /* n */
    double *diameter; /* n */
    double W, W_f, T, beta, q, c_bar, d_s, d_l, r0, L_y, omega, R_rho;
    /* heap free surface */
    size_t ns;
    double *fs_time, *fs_angle, *fs_icpt;
    /* per-frame buffers */
    float *pos, *vel;
    int *id;
    unsigned char *frozen;
};

/* The flow frame of one instant: x' = (p - o).ex, z' = (p - o).ez, with ex = (cos a, -sin a),
 * ez = (sin a, cos a) in the lab (x, z) plane; vz_frame is subtracted from lab v_z first. */
struct bin_frame {
    double ox, oz, angle, vz_frame;
};

int bin_traj_open(struct bin_traj *tr, const char *path, const char *flow, char *err, size_t esz);
void bin_traj_close(struct bin_traj *tr);
int bin_traj_read(struct bin_traj *tr, size_t t, char *err, size_t esz);
/* Heap: frame from the free-surface series at time t. Tumbler: measured from the current frame's
 * particles (fit of the top of the pile). Returns 0 or -1. */
int bin_frame_at(const struct bin_traj *tr, double t, struct bin_frame *fr);
void bin_frame_apply(const struct bin_frame *fr, const float p[3], const float v[3], double *x,
                     double *z, double *vx, double *vz);

/* The Eulerian accumulator over nx x nz cells: index [j*nx + i], species s at [s][...]. */
struct bin_grid {
    size_t nx, nz;
    double x0, z0, dx, dz, cell_volume;
    int overlap;
    size_t nframes;
    int64_t *count;          /* 2 * nz * nx */
    double *vol, *vvx, *vvz; /* 2 * nz * nx */
};

int bin_grid_init(struct bin_grid *g, size_t nx, size_t nz, double x0, double z0, double dx,
                  double dz, double cell_volume, int overlap);
void bin_grid_release(struct bin_grid *g);
void bin_grid_add(struct bin_grid *g, int species, double d, double x, double z, double vx,
                  double vz);

/* Derived fields (docs/formats.md `fields`), all nz*nx unless stated. */
struct bin_fields {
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

int bin_fields_derive(const struct bin_grid *g, const struct bin_cfg *cfg, int tumbler, double L,
                      double r0, double d_s, struct bin_fields *out);
void bin_fields_release(struct bin_fields *f);

#endif /* GP_BIN_INT_H */
