/*
 * dem_stage_int.h: private interface of the DEM stage library (dem.so: dem.tumbler and dem.heap).
 * The pieces: the species table reader (species_read.c), the frame log kept in the task's
 * scratch directory (framelog.c), the H5MD trajectory and deposit writers (h5md_write.c), the
 * heap free-surface tracker (surface.c), scratch checkpoints (checkpointing.c) and the shared
 * run loop with progress, stop requests and checkpoints (dem_loop.c).
 */
#ifndef GP_DEM_STAGE_INT_H
#define GP_DEM_STAGE_INT_H

#include <granpipe/stage.h>

#include "gp_dem.h"

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* ---- species table (docs/formats.md `species`) ---- */
struct dem_species {
    double c_l, R_d, R_rho;
    double d[2], rho[2]; /* 0 = large, 1 = small; d the mean (nominal) diameter */
    double spread[2];    /* size spread f: diameters uniform in d (1 +- f); 0 if not in the table */
};
/* Add the two species to sim (large first, then small) with their size spreads; returns the index
 * of the large one (the small one follows) or a negative engine status. */
int dem_species_add(struct gp_dem *sim, const struct dem_species *sp);
int dem_species_read(const char *path, struct dem_species *sp, char *err, size_t esz);

/* ---- frame log: binary frames appended in scratch, converted to H5MD at the end ---- */
struct dem_frame_hdr {
    double time;
    int64_t step;
    uint32_t n;    /* rows 0..n-1 exist (row = particle id) */
    uint32_t kind; /* DEM_FRAME_DENSE or DEM_FRAME_SPARSE */
};
/* A dense frame (dem_framelog_append) holds every row [0, n): pos, vel float32[n][3], image
 * int32[n][3], frozen uint8[n]. A sparse frame (dem_framelog_append_sparse, no periodic axes)
 * holds uint32 na, nl, then the na rows fixed since they were last logged (frozen in the engine
 * or archived out of it: id uint32[na], pos float32[na][3]; velocity 0, frozen 1 from then on),
 * then the nl mobile rows, which override a row's fixed state for this frame (frozen 0); every
 * other row of [0, n) is 0 and every image 0. A DEM_FRAME_SPARSE frame (written by earlier
 * versions, still read) holds the mobile rows as id uint32[nl], pos, vel float32[nl][3], frozen
 * uint8[nl]; a DEM_FRAME_SPARSE_Q frame as id uint32[nl] and then the six components pos x, y,
 * z, vel x, y, z, each packed on the trajectory's quantum (dem_framelog_put_component): the
 * H5MD writer rounds every value to that quantum anyway, so both decode to the same trajectory
 * for the same state (h5md_write.c), and a mobile row takes 16 bytes instead of 29. */
enum { DEM_FRAME_DENSE = 0, DEM_FRAME_SPARSE = 1, DEM_FRAME_SPARSE_Q = 2 };
struct dem_rows {
    size_t cap, n;
    float *pos, *vel;
    int32_t *img;
    uint8_t *frozen;
    uint32_t *id; /* sparse frames: the row of each entry */
    int32_t *qk;  /* sparse frames: one component's quantum indices (scratch) */
};
void dem_rows_free(struct dem_rows *r);
int dem_rows_gather(struct dem_rows *r, const struct gp_dem *sim, size_t nrows,
                    const double box_lo[3], const double box_len[3], const int periodic[3],
                    int32_t *images_state, double *last_wrapped);
int dem_framelog_append(FILE *f, double time, int64_t step, const struct dem_rows *r);
/* Which rows a sparse log holds as fixed (flag per row ID, grown as needed). */
struct dem_fixed {
    size_t cap;
    uint8_t *flag;
};
/* Append a sparse frame of nrows rows: frozen engine particles and archive entries (a may be
 * NULL) not yet fixed in *fx, then the mobile ones with ID < nrows; updates *fx. r is a scratch
 * buffer. 0 or -1 (write error, out of memory). */
struct dem_archive;
int dem_framelog_append_sparse(FILE *f, double time, int64_t step, size_t nrows,
                               const struct gp_dem *sim, const struct dem_archive *a,
                               struct dem_fixed *fx, struct dem_rows *r);
/* Rebuild *fx from the first nframes frames of a sparse log (a resume), leaving f at the end of
 * them. 0 or -1 (short or corrupt log, out of memory). */
int dem_framelog_fixed_scan(FILE *f, size_t nframes, struct dem_fixed *fx);
/* One component of n values (v[0], v[stride], ...) packed on the quantum 10^-digits: a header
 * {int32 base, uint32 width}, then the values as k = round(v 10^digits), k - base in uint16
 * (width 2, when the range allows), k in int32 (width 4), or the float32 values themselves
 * (width 0, when a value is not finite or |k| >= 2^22, beyond which float32(k 10^-digits) might
 * not round back to k). `get` decodes into float32(k 10^-digits) (the raw values for width 0),
 * which the writer's rounding leaves unchanged; scratch holds n int32. `skip` moves past a
 * component of n values. 0 or -1 (I/O error, short or corrupt input). Thread-safe on distinct
 * files. */
int dem_framelog_put_component(FILE *f, const float *v, size_t stride, size_t n, int digits,
                               int32_t *scratch);
int dem_framelog_get_component(FILE *f, float *v, size_t stride, size_t n, int digits,
                               int32_t *scratch);
int dem_framelog_skip_component(FILE *f, size_t n);

/* ---- H5MD writer ---- */
/* Stored precision of trajectory positions and velocities: values are rounded to the nearest
 * multiple of 10^-digits (1e-5 m, 1e-4 m s-1) and kept as float32 (docs/formats.md). */
#define DEM_TRAJ_POS_DIGITS 5
#define DEM_TRAJ_VEL_DIGITS 4
struct dem_archive;
struct dem_h5_meta {
    const char *stage, *task_key, *host_version;
    int heap;
    double edges[3];
    int periodic[3];
    const char *boundary[3];
    /* geometry attributes written to /parameters/granpipe (NULL-name terminated) */
    const char *attr_name[24];
    double attr_value[24];
    int n_attr;
    /* per-row time-independent data (final count) */
    size_t n;
    const int32_t *species;
    const float *diameter;
};
void dem_meta_attr(struct dem_h5_meta *m, const char *name, double v);
/* Convert the frame log at log_path (nframes frames) to an H5MD trajectory at out. If fs is
 * non-NULL the heap free-surface history is added under /observables/free_surface. With a loop
 * L (NULL: none) the write reports its progress per frame, the last DEM_WRITE_SHARE of L's. */
struct dem_surface_hist;
struct dem_loop;
int dem_h5md_write(const char *out, const char *log_path, size_t nframes,
                   const struct dem_h5_meta *m, const struct dem_surface_hist *fs,
                   const struct dem_loop *L, char *err, size_t esz);
/* The deposit artifact: every particle at the end (id order; rows = m->n, so a tumbler passes
 * its mobile count and the wall particles, whose IDs follow, are left out). */
int dem_deposit_write(const char *out, const struct dem_h5_meta *m, const struct gp_dem *sim,
                      const struct dem_archive *ar, double t_end, char *err, size_t esz);

/* ---- heap free surface ---- */
struct dem_surface_hist {
    size_t k;       /* stations */
    double *x;      /* k station centres */
    size_t n, cap;  /* samples */
    double *time;   /* n */
    double *height; /* n*k */
    double *angle;  /* n */
    double *icpt;   /* n */
};
int dem_surface_init(struct dem_surface_hist *h, double W, double dx);
void dem_surface_free(struct dem_surface_hist *h);
/* Measure the surface now and append a sample. Fit over W_f + margin .. W - margin. */
int dem_surface_sample(struct dem_surface_hist *h, const struct gp_dem *sim, double time, double W,
                       double W_f, double margin);
/* Save/restore to a file (checkpoints). */
int dem_surface_save(const struct dem_surface_hist *h, FILE *f);
int dem_surface_load(struct dem_surface_hist *h, FILE *f);

/* ---- heap: deep deposit moved out of the engine (frozen, far below the surface) ---- */
struct dem_archive {
    size_t n, cap;
    uint32_t *id;
    double *pos; /* 3 per entry */
    double *rad;
    uint8_t *species;
};
void dem_archive_free(struct dem_archive *a);
int dem_archive_push(struct dem_archive *a, uint32_t id, const double x[3], double r, int s);
int dem_archive_save(const struct dem_archive *a, FILE *f);
int dem_archive_load(struct dem_archive *a, FILE *f);

/* ---- checkpoints in scratch ---- */
struct dem_ckpt_state {
    uint64_t magic;
    uint64_t gen;
    uint64_t step;      /* engine step count at the checkpoint */
    uint64_t nframes;   /* frames in the log at the checkpoint */
    uint64_t log_bytes; /* its length */
    uint64_t nrows_img; /* entries of the image state */
    double wall_used;   /* wall seconds spent before this checkpoint (all attempts) */
    double next_frame;  /* simulated time of the next frame (stage clock) */
    int64_t aux[7];     /* stage-specific counters */
    double cpu_used;    /* process CPU seconds before this checkpoint, all attempts (0 from a
                           checkpoint that did not record it) */
};
#define DEM_CKPT_MAGIC 0x31504b434d454447ull /* "GDEMCKP1" */
/* Write engine checkpoint + state (+ images and surface history) atomically into dir. */
int dem_ckpt_save(const char *dir, struct dem_ckpt_state *st, const struct gp_dem *sim,
                  const int32_t *img, const double *last_wrapped, const struct dem_surface_hist *fs,
                  const struct dem_archive *ar, char *err, size_t esz);
/* Load the latest checkpoint from dir: returns 1 if found (sim, img, fs filled), 0 if none,
 * -1 on error. */
int dem_ckpt_load(const char *dir, int nthreads, struct dem_ckpt_state *st, struct gp_dem **sim,
                  int32_t **img, double **last_wrapped, size_t *nimg, struct dem_surface_hist *fs,
                  struct dem_archive *ar, char *err, size_t esz);
void dem_ckpt_clear(const char *dir);

/* ---- shared run loop ---- */
struct dem_loop;
typedef int (*dem_hook)(struct dem_loop *L, void *user); /* per callback; GP status */
struct dem_loop {
    const struct gp_host_api *api;
    struct gp_task *task;
    struct gp_dem *sim;
    const char *scratch;
    char log_path[1024];
    FILE *log;
    struct dem_ckpt_state st;
    /* frame geometry */
    double box_lo[3], box_len[3];
    int periodic[3];
    size_t nrows_fixed;   /* tumbler: rows 0..n-1 written; 0 = every particle (heap) */
    int32_t *img;         /* image per id */
    double *last_wrapped; /* last wrapped coordinate per id (3 per id) */
    size_t nimg;
    struct dem_rows rows;
    struct dem_surface_hist *fs;
    struct dem_archive *archive; /* heap: rows not in the engine any more (NULL: none) */
    int sparse;                  /* sparse frames (no periodic axes): fixed rows once */
    struct dem_fixed fixed;      /* sparse frames: rows logged as fixed */
    /* schedule */
    uint64_t step0;        /* engine step at which the stage clock starts (t = 0) */
    uint64_t nsteps_total; /* engine step count at the end */
    uint64_t every;        /* callback interval (steps) */
    uint64_t frame_every;  /* frame interval (steps), a multiple of every */
    double ckpt_wall;      /* checkpoint interval, wall seconds */
    double wall_start, wall_last_ckpt, cpu_start;
    dem_hook hook;
    void *user;
    int status;
};
/* Run from the engine's current step to nsteps_total, writing frames every frame_every steps
 * past step0 (frame at step0 included), progress, checkpoints and stop requests. */
int dem_loop_run(struct dem_loop *L);
/* The share of a DEM task's progress bar given to converting its frame log into the trajectory
 * at the end (after the last step): the simulation reports (1 - share) x step / steps, the write
 * the rest frame by frame. The write takes a few per cent of a paper run's time on one thread
 * (docs/dem-stages.md, Progress); a fixed share keeps the bar monotonic across attempts. */
#define DEM_WRITE_SHARE 0.05
int dem_loop_frame(struct dem_loop *L);
int dem_loop_images_grow(struct dem_loop *L, size_t n);
double dem_wall_now(void);
/* CPU seconds of this process (all its threads) since it started */
double dem_cpu_now(void);
/* CPU seconds of the run so far, every attempt recorded in its checkpoints included */
double dem_loop_cpu_used(const struct dem_loop *L);
void dem_loop_release(struct dem_loop *L);

/* the two descriptors */
extern const struct gp_stage_desc dem_tumbler_desc;
extern const struct gp_stage_desc dem_heap_desc;

#endif /* GP_DEM_STAGE_INT_H */
