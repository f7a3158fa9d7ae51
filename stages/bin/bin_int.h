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
    const char *volume;    /* centre|overlap (estimator cells) */
    const char *estimator; /* cells|lucy|gauss */
    double cg_width;       /* kernel standard deviation in units of d_s */
    int64_t blocks;        /* time blocks written for fitflux's bootstrap */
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
    /* position, velocity, id, frozen value datasets, opened by the first bin_traj_read and kept
     * open (with their chunk caches: id and frozen chunks hold several frames) until close */
    hid_t ds[4];
    int ds_open;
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

/* The Eulerian accumulator over nx x nz cells: index [j*nx + i], species s at [s][...]. Particles
 * are added to the current time block's slab; bin_grid_finish sums the blocks into the totals. */
enum bin_spread { BIN_CENTRE = 0, BIN_OVERLAP = 1, BIN_LUCY = 2, BIN_GAUSS = 3 };

struct bin_grid {
    size_t nx, nz;
    double x0, z0, dx, dz, cell_volume;
    enum bin_spread spread;
    double cg_sigma; /* kernel standard deviation (m) for BIN_LUCY, BIN_GAUSS */
    size_t nframes;
    int64_t *count;          /* 2 * nz * nx: totals after bin_grid_finish */
    double *vol, *vvx, *vvz; /* 2 * nz * nx */
    size_t nblocks, block;   /* time blocks, the one being filled */
    int64_t *b_nframes;      /* nblocks */
    double *b_t0, *b_t1;     /* nblocks: first and last frame time */
    int64_t *b_count;        /* nblocks * 2 * nz * nx */
    double *b_vol, *b_vvx, *b_vvz;
};

int bin_grid_init(struct bin_grid *g, size_t nx, size_t nz, double x0, double z0, double dx,
                  double dz, double cell_volume, enum bin_spread spread, double cg_sigma,
                  size_t nblocks);
void bin_grid_release(struct bin_grid *g);
void bin_grid_add(struct bin_grid *g, int species, double d, double x, double z, double vx,
                  double vz);
/* Close a frame of the current block at `time`. */
void bin_grid_frame_done(struct bin_grid *g, double time);
/* Sum the blocks into the totals; drops trailing empty blocks. */
void bin_grid_finish(struct bin_grid *g);
/* The totals as window sums for gp_fields_derive. */
struct gp_fields_accum bin_grid_accum(const struct bin_grid *g);
struct gp_fields_select bin_cfg_select(const struct bin_cfg *cfg);

#endif /* GP_BIN_INT_H */
