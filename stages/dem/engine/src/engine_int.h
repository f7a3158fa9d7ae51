/*
 * engine_int.h: internal state of the DEM engine and the internal interfaces between its files
 * (sub-model vtables, rebuild, insertion, freezing). Not installed; gp_dem.h is the public API.
 *
 * Layout: structure of arrays. Per-particle vectors are flat double arrays with 3 entries per
 * particle (x, y, z side by side). Every configuration struct is plain old data (no pointers) so
 * the checkpoint can write it as bytes.
 */
#ifndef GP_DEM_ENGINE_INT_H
#define GP_DEM_ENGINE_INT_H

#include "gp_dem.h"

#include <omp.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#define GP__KIND_DEAD 255 /* marked for removal at the next rebuild */
#define GP__NOSHIFT   13  /* image code of "no periodic shift" (0,0,0) */

/* xoshiro256** state (rng.c). */
struct gp__rng {
    uint64_t s[4];
};
void gp__rng_seed(struct gp__rng *r, uint64_t seed);
uint64_t gp__rng_next(struct gp__rng *r);
double gp__rng_uniform(struct gp__rng *r); /* [0,1) with 53 random bits */

/* Contact coefficients per unit effective mass (contact.c). */
struct gp__law {
    double kn, gn;  /* k^_n [1/s^2], gamma^_n [1/s] (force = m_eff (kn d - 2 gn v_n)) */
    double kt, gt;  /* k^_t, gamma^_t (force = -m_eff (kt xi + gt v_t)), gt = 0: no dashpot */
    double mu;      /* particle-particle friction */
    double mu_roll; /* rolling friction */
    int clip;       /* clip attractive normal force */
};

enum gp__wall_type { GP__WALL_PLANE = 0, GP__WALL_CYLINDER = 1 };

struct gp__wall {
    int type;
    double mu;
    /* plane */
    double point[3], normal[3], velocity[3];
    /* cylinder */
    int axis;
    double center[3]; /* a point on the axis (axis component 0) */
    double radius, omega;
};

/* A prescribed rigid rotation about a coordinate axis (drives GP_DEM_DRIVEN particles). */
struct gp__motion {
    int axis;
    double center[3]; /* a point on the axis (axis component 0) */
    double omega;
};

struct gp__feed {
    int active;
    struct gp_dem_region region;
    struct gp_dem_mix mix;
    double volume_rate;
    int every;
    double v0[3];
    size_t max_count;
    size_t inserted;
    double budget;                  /* solid volume still to insert [m^3] */
    int pending;                    /* species drawn but not yet placed, -1 if none */
    double pending_d;               /* ... and its drawn diameter [m] */
    double fed[GP_DEM_MAX_SPECIES]; /* solid volume fed per mix entry [m^3] */
};

/* The cell grid (cells.c). Cells are ranked in lexicographic order (the outer axis chosen at
 * every rebuild, the inner two by cell count); particles are sorted by rank. */
/* Cells are at least 1 / GP__REACH of the largest cutoff (the largest diameter plus skin)
 * wide, so every particle that can touch or be listed with one lies within GP__REACH cells of
 * it along each axis. */
#define GP__REACH 2

struct gp__grid {
    int n[3];    /* cells per axis */
    int ax[3];   /* rank nesting: ax[0] the innermost (fastest varying) axis, ax[2] the outermost */
    double h[3]; /* cell size per axis */
    double inv_h[3];
    double len[3]; /* box length per axis */
    size_t ncells;
    uint32_t *rank;  /* [ncells] rank of the cell with linear index cx + n0 (cy + n1 cz) */
    uint32_t *start; /* [ncells + 1] first sorted particle of each ranked cell */
    /* particles per slab of each axis (n[0] + n[1] + n[2] counts) as each thread counted them at
     * the last rebuild, thread t's from slabs + t slab_stride (a multiple of a cache line) */
    uint32_t *slabs;
    size_t slab_stride, slabs_cap;
    int pinned; /* the outer axis is kept (gp__order_set) */
};

/* Contact forces and torques are summed in fixed point: each pair's contribution is rounded to
 * an integer number of units (gp__fix), and integers add exactly, in any order. So a particle's
 * total does not depend on which thread computed which pair, or in what order: results are
 * bitwise the same for every thread count and split, and the split may follow metered speed.
 * A contact's torque on particle i is r_i (F_t x n), so a buffer sums F_t x n (a force) and the
 * integration multiplies by r_i: forces and torques share one unit, a power of two chosen from
 * the species and the law (gp__fix_setup): a contribution of F_ref = m_max k_n d_max (the
 * heaviest particle pressed a whole diameter into another, far beyond any physical overlap) is
 * 2^55 to 2^56 units, so the resolution is about F_ref 2^-56, far below any particle's weight
 * (docs/dem-engine.md, "Fixed-point force sums"); a contribution is clamped at 2^60 units (16-32
 * F_ref). The sums wrap modulo 2^64 (unsigned: no overflow), so only a particle's total must fit
 * in 63 bits: eight contributions at the clamp. */
struct gp__fix {
    double f, inv_f; /* units per newton (a power of two), and its inverse (exact) */
};
#define GP__FIX_MAX 1152921504606846976.0 /* 2^60: the largest contribution, in units */

/* A contribution y (already in units) as an integer: clamped to +-GP__FIX_MAX (a NaN to the
 * upper bound: min and max instructions), truncated toward zero (one conversion instruction),
 * so that gp__fix(-y) == -gp__fix(y) and a pair's two forces cancel exactly. Vectorises. */
static inline int64_t gp__fix(double y)
{
    y = y < GP__FIX_MAX ? y : GP__FIX_MAX;
    y = y > -GP__FIX_MAX ? y : -GP__FIX_MAX;
    return (int64_t)y;
}

/* How fast a thread works through its share of a pass (not state): the share's weight, the
 * thread's time in the pass when the share was set, and the metered speed (weight per second,
 * averaged over the partitions; 0 until the first partition has metered it). */
struct gp__meter {
    uint64_t w;
    double mark, speed;
};

/* Per-thread scratch: force/torque buffer (6 fixed-point sums per particle) and the touched
 * range. */
struct gp__thread {
    uint64_t *buf; /* [6 * cap] f(3), torque / radius (3) in units of gp__fix (mod 2^64) */
    size_t pair_lo, pair_hi; /* rows of the neighbour list this thread computes */
    size_t buf_lo, buf_hi;   /* its rows (= pair_lo, pair_hi; kept in checkpoints) */
    size_t part_lo, part_hi; /* particles it integrates */
    size_t lead;    /* farthest partner (j - i) of its rows without a periodic shift (not state) */
    size_t held_hi; /* its buffer holds particles below this (not state) */
    double max_disp2, max_disp2b;   /* largest and second-largest squared displacement */
    struct gp_dem_thread_time time; /* timers (not state) */
    /* metered speeds of its pair rows and of its particle range (not state) */
    struct gp__meter pair_m, integ_m;
    uint32_t *tmp_j; /* neighbour-build scratch: partners and image codes of this thread's rows */
    uint8_t *tmp_img;
    size_t tmp_cap, tmp_used;
    int tmp_err;
    double bar_wait; /* wall seconds it waited in team barriers (not state) */
};

/* The team's size against other load (step.c): the barrier waits of the current window, and
 * when the full team is tried again after a shrink (not state). */
struct gp__adapt {
    double wait, span; /* barrier waits summed over the team, and team size x wall time */
    double retry_at;   /* wall time to try the full team again (0: not shrunk) */
    double backoff;    /* how long the last shrink lasted (0: none since a good window) */
    uint64_t shrinks;  /* shrinks so far */
    uint64_t chunk;    /* steps a team of several threads runs before its size is decided again */
};

/* The team barrier's state (team.c), on cache lines no other data shares. */
struct gp__barrier {
    char before[64];
    _Atomic unsigned arrived, gen;
    _Atomic unsigned sleepers; /* waiters asleep on gen (futex), or about to be */
    int yield;                 /* waiters yield the CPU: more threads than CPUs (set per team) */
    char after[64];
};

struct gp_dem {
    struct gp_dem_params p;
    struct gp__law law;
    struct gp__fix fix; /* force units (derived from species and law: not in checkpoints) */
    char errmsg[256];

    /* species */
    int nspecies;
    double sp_diam[GP_DEM_MAX_SPECIES], sp_rho[GP_DEM_MAX_SPECIES];
    double sp_spread[GP_DEM_MAX_SPECIES]; /* size spread f: diameters d (1 +- f), uniform */

    /* walls and motions */
    int nwalls;
    struct gp__wall walls[GP_DEM_MAX_WALLS];
    int nmotions;
    struct gp__motion motions[GP_DEM_MAX_MOTIONS];

    /* feeds and freezing */
    int nfeeds;
    struct gp__feed feeds[GP_DEM_MAX_FEEDS];
    struct gp_dem_freeze_rule freeze;

    /* counters */
    uint64_t step;
    double time;
    uint64_t rebuilds;
    uint64_t part_step;             /* step of the last partition (not state) */
    double wall_step, wall_rebuild; /* timers (not state) */
    int need_rebuild;
    int resolved; /* skin, grid, law are set */
    int primed;   /* initial forces computed (velocity Verlet) */
    struct gp__rng rng;

    /* particles: n in use, cap allocated (the arrays: GP__PARTICLE_ARRAYS below) */
    size_t n, cap;
    uint32_t next_id;
    double *x, *v, *w, *f, *t; /* position, velocity, angular velocity, force, torque [3 each] */
    double *x0;                /* position at last rebuild [3] */
    double *rad, *invm, *invI; /* radius, 1/mass, 1/moment of inertia (0 for frozen/driven) */
    double *slow;              /* time spent slow (freezing rule) */
    uint8_t *sp, *kind, *motion;
    uint16_t *wnear;   /* bit k: within skin of wall k at the last rebuild (not state) */
    uint64_t *bufmask; /* bit t: thread t's force buffer holds particle i (its rows and foreign
                          partners; not state: from the list and the partition) */
    uint32_t *id;
    double *whist[GP_DEM_MAX_WALLS]; /* wall tangential history, [3 cap] per wall */
    size_t id_cap;
    int32_t *index_of; /* [id_cap] id -> index, -1 if none */

    /* neighbour list (half list, CSR): row i holds partners j > i */
    size_t nb_cap;
    uint32_t *nb_start; /* [cap + 1] */
    uint32_t *nb_j;     /* [nb_cap] */
    uint8_t *nb_img;    /* [nb_cap] periodic image code (sx+1) + 3 (sy+1) + 9 (sz+1); bit 7:
                           the pair has a stored history */
    double *nb_hist;    /* [3 nb_cap] tangential spring of pair (i, j) as seen by i */
    uint32_t *nb_i;     /* [ni_cap] row of each entry (not state: from nb_start) */
    size_t ni_cap;
    double shift[27][3]; /* image code -> shift added to x_j */

    /* The list before the last rebuild, in the particle order before its sort (perm maps the new
     * order to it): the rebuild looks each new pair's history up there, and the next rebuild
     * swaps the two lists (not state). */
    size_t ob_cap;
    uint32_t *ob_start; /* [cap + 1] */
    uint32_t *ob_j;     /* [ob_cap] */
    uint8_t *ob_img;    /* [ob_cap] */
    double *ob_hist;    /* [3 ob_cap] */

    struct gp__grid grid;
    double *scratch;     /* [3 cap] permutation scratch (GP__PA_MAX_BYTES a particle) */
    uint32_t *perm;      /* [cap] new index -> index before the last rebuild's sort */
    uint32_t *key;       /* [cap] sort key of each particle */
    uint32_t *row_count; /* [cap + 1] per-row counts during the neighbour build */

    /* insertion binning (insert.c) and freezing columns (freeze.c): scratch, not state */
    int32_t *ins_head; /* [grid.ncells] */
    int32_t *ins_next; /* [ins_cap] */
    size_t ins_cap;
    double *col_h; /* [ncol] */
    size_t col_cap;

    int nthreads;
    struct gp__thread th[64];
    struct gp__barrier bar;
    struct gp__adapt adapt;
};

/* The per-particle arrays of struct gp_dem, in checkpoint order: X(member, entries per particle,
 * flags) for one array, W(...) for an array per wall (whist[k], k < nwalls). The storage
 * (gp__ensure_particles, gp_dem_destroy, gp__bytes), the rebuild's sort (cells.c), the
 * checkpoint, insertion (slot zeroed) and removal (compaction, insert.c) go through this list, so
 * a new array is one line here (docs/dem-engine.md, "A per-particle array"). Flags:
 * GP__PA_STATE: part of the state (checkpointed, moved by removal, zeroed for a new particle);
 * GP__PA_SORT: reordered by the rebuild's sort; GP__PA_SORT_VV: reordered only under velocity
 * Verlet (the stored forces it kicks with); GP__PA_ZERO: new slots zeroed when the storage grows;
 * GP__PA_ROW: one entry more than the capacity (row offsets). */
enum {
    GP__PA_STATE = 1,
    GP__PA_SORT = 2,
    GP__PA_SORT_VV = 4,
    GP__PA_ZERO = 8,
    GP__PA_ROW = 16,
};
#define GP__S  GP__PA_STATE
#define GP__SS (GP__PA_STATE | GP__PA_SORT)
#define GP__PARTICLE_ARRAYS(X, W)                                                                  \
    X(x, 3, GP__SS)                   /* position */                                               \
    X(v, 3, GP__SS)                   /* velocity */                                               \
    X(w, 3, GP__SS)                   /* angular velocity */                                       \
    X(f, 3, GP__S | GP__PA_SORT_VV)   /* force (stored: velocity Verlet, a run's last step) */     \
    X(t, 3, GP__S | GP__PA_SORT_VV)   /* torque (likewise) */                                      \
    X(x0, 3, GP__S)                   /* position at the last rebuild (set from x by it) */        \
    X(rad, 1, GP__SS)                 /* radius */                                                 \
    X(invm, 1, GP__SS)                /* 1/mass (0: frozen or driven) */                           \
    X(invI, 1, GP__SS)                /* 1/moment of inertia (likewise) */                         \
    X(slow, 1, GP__SS)                /* time spent slow (freezing rule) */                        \
    W(whist, 3, GP__SS | GP__PA_ZERO) /* tangential history of the contact with wall k */          \
    X(sp, 1, GP__SS)                  /* species */                                                \
    X(kind, 1, GP__SS)                /* GP_DEM_MOBILE, _FROZEN, _DRIVEN or GP__KIND_DEAD */       \
    X(motion, 1, GP__SS)              /* the motion of a driven particle */                        \
    X(id, 1, GP__SS)                  /* particle id */                                            \
    X(wnear, 1, 0)                    /* the walls it is near (set by the rebuild) */              \
    X(bufmask, 1, 0)                  /* force buffers holding it (set by the partition) */        \
    X(perm, 1, 0)                     /* the rebuild's sort permutation */                         \
    X(key, 1, GP__PA_ROW)             /* the rebuild's sort keys */                                \
    X(nb_start, 1, GP__PA_ROW)        /* neighbour-list row offsets (checkpointed with it) */      \
    X(ob_start, 1, GP__PA_ROW)        /* the previous list's row offsets */                        \
    X(row_count, 1, GP__PA_ROW)       /* row lengths during the neighbour build */                 \
    X(scratch, 3, 0)                  /* the sort's gather buffer */

/* The most bytes per particle an array of the list may have: the sort's scratch buffer holds
 * that much (checked at compile time, sim.c). */
#define GP__PA_MAX_BYTES 24

/* One array of the list: its member, bytes per particle, flags. */
struct gp__parray {
    void **p;
    size_t elem;
    unsigned flags;
};
#define GP__PARRAYS_MAX (32 + GP_DEM_MAX_WALLS)
/* The arrays of GP__PARTICLE_ARRAYS into a[GP__PARRAYS_MAX], in its order, with the wall
 * histories of walls 0..nwalls-1; returns their count. */
size_t gp__parrays(struct gp_dem *sim, int nwalls, struct gp__parray *a);

/* Loops written for vectorisation across particles or pairs. */
#if defined(__GNUC__) && !defined(__clang__)
#define GP__SIMD _Pragma("omp simd") /* GCC: vectorise the loop (clang decides on its own, and */
#else                                /* warns when instrumentation, e.g. ASan, prevents it) */
#define GP__SIMD
#endif
/* Kernels compiled for several instruction sets, the loader picking the widest the CPU runs
 * (GCC on x86-64; only for static functions: an extern one would be an exported ifunc). */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(GP_DEM_NO_CLONES)
#define GP__CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define GP__CLONES
#endif

/* ---- sim.c ---- */
int gp__error(struct gp_dem *sim, int status, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
int gp__ensure_particles(struct gp_dem *sim, size_t n);
int gp__ensure_ids(struct gp_dem *sim, size_t n);
int gp__resolve(struct gp_dem *sim);
/* Append a particle of species s and diameter diam (<= 0: the species diameter). */
int gp__add_raw(struct gp_dem *sim, int s, double diam, const double x[3], const double v[3],
                int kind, int motion, uint32_t *id);
/* The largest diameter a particle of any species can have: max over s of d_s (1 + f_s). */
double gp__dmax(const struct gp_dem *sim);
size_t gp__bytes(const struct gp_dem *sim);
/* The thread count of a request (nthreads 0: OpenMP's default), 1..64. */
int gp__threads_of(int nthreads);
/* Step on t threads from now on: their force buffers (zeroed), timers and meters afresh when
 * `reset` (a new configured count; the steps' own changes of the team size keep them), and the
 * partition if the grid is set; GP_DEM_ENOMEM if the buffers cannot be allocated. Serial. */
int gp__threads_use(struct gp_dem *sim, int t, int reset);
/* Set 1/mass and 1/inertia of particle i from its own radius, species density and kind. */
void gp__set_inertia(struct gp_dem *sim, size_t i);

/* ---- contact.c: the contact law vtable ---- */
struct gp__contact_model {
    const char *name;
    void (*setup)(struct gp__law *law, const struct gp_dem_params *p);
    /* Pair forces of neighbour-list rows [i0, i1) into buffer buf (6 per particle). */
    void (*pair_rows)(struct gp_dem *sim, struct gp__thread *th, size_t i0, size_t i1);
    /* Force and torque of wall contact on particle i; adds to f, tq. */
    void (*wall)(struct gp_dem *sim, size_t i, int wall, const double n[3], double delta,
                 const double vwall[3], double mu, double f[3], double tq[3]);
};
extern const struct gp__contact_model gp__linear_model;
/* The fixed-point units of forces and torques from the species and the law (struct gp__fix). */
void gp__fix_setup(struct gp_dem *sim);

/* ---- walls.c: wall geometry vtable ---- */
struct gp__wall_type_ops {
    const char *name;
    /* Contact of sphere (x, r) with the wall: returns 1 and sets unit normal n (wall -> particle),
     * overlap delta > 0 and wall velocity at the contact point; 0 if not touching. */
    int (*contact)(const struct gp__wall *w, const double x[3], double r, double n[3],
                   double *delta, double vwall[3]);
    /* Advance the wall's motion by dt. */
    void (*move)(struct gp__wall *w, double dt);
};
extern const struct gp__wall_type_ops *const gp__wall_ops[2];
void gp__walls_apply(struct gp_dem *sim, size_t i, double f[3], double tq[3]);
void gp__walls_mark(struct gp_dem *sim, const double *pos);
void gp__motion_turn(const struct gp__motion *m, double c, double s, double x[3], double v[3],
                     double w[3]);

/* The calling thread's share [lo, hi) of n items, in thread order (all of them outside a
 * parallel region). Functions that use it are called by every thread of a team. */
static inline void gp__block(size_t n, size_t *lo, size_t *hi)
{
    const size_t t = (size_t)omp_get_thread_num(), T = (size_t)omp_get_num_threads();
    *lo = n * t / T;
    *hi = n * (t + 1) / T;
}

/* ---- team.c ---- */
/* Run fn(sim, th, arg) on every thread of a team of sim->nthreads, th its own gp__thread; with
 * one thread, called outside any parallel region, directly (a team of one would still pay a
 * region start and a system call per OpenMP barrier in libgomp).
 * Inside a caller's parallel region it opens a nested team (of one thread unless the caller
 * enabled nesting). The functions below written for a team run only this way. */
void gp__team_run(struct gp_dem *sim, void (*fn)(struct gp_dem *, struct gp__thread *, void *),
                  void *arg);
/* Wait until every thread of the calling team has arrived; memory written before it by any of
 * them is visible to all after it. Every thread of the team must make the same calls, in the same
 * order. A no-op outside a parallel region (or in a team of one), so a function written for a
 * team also runs as is on one thread. Not for nested teams. */
void gp__team_barrier(struct gp_dem *sim);
/* Nonzero on the thread that runs a team's serial sections (thread 0; the only one outside a
 * team). */
static inline int gp__team_lead(void)
{
    return omp_get_thread_num() == 0;
}

/* ---- cells.c ---- */
int gp__grid_setup(struct gp_dem *sim);
/* The neighbour-list rebuild (reordering, list, history transfer, partition): gp__rebuild on a
 * team of its own, or in three parts inside a running team: begin and end on its lead thread
 * (with barriers around them), gp__rebuild_team by every thread. begin fails (ENOMEM) before
 * changing anything; end reports a list that did not fit (ENOMEM, a rebuild stays pending). */
struct gp__rebuild_ctx {
    double t0;      /* start (the rebuild timer) */
    size_t n, live; /* particles before the rebuild, and those that stay */
    int fail;       /* out of memory for the list */
};
int gp__rebuild(struct gp_dem *sim);
int gp__rebuild_begin(struct gp_dem *sim, struct gp__rebuild_ctx *cx);
void gp__rebuild_team(struct gp_dem *sim, struct gp__thread *th, struct gp__rebuild_ctx *cx);
int gp__rebuild_end(struct gp_dem *sim, struct gp__rebuild_ctx *cx);
void gp__list_rows(struct gp_dem *sim);
/* The thread partition and the buffer map; called by every thread of a team (gp__team_run);
 * gp__partition_run runs the partition on a team of its own. */
void gp__partition(struct gp_dem *sim);
void gp__partition_run(struct gp_dem *sim);
void gp__buffers_map(struct gp_dem *sim);
size_t gp__cell_linear(const struct gp_dem *sim, const double x[3], int c[3]);
/* The cell order with `outer` as its outer axis, which the next rebuild sorts by; the rebuilds
 * keep it if `pin`, else keep it unless another axis is clearly better (cells.c). Serial. The
 * order changes no result (test_threads pins each). */
void gp__order_set(struct gp_dem *sim, int outer, int pin);

/* ---- integrate.c: integrator vtable ---- */
struct gp__integrator {
    const char *name;
    void (*pre_force)(struct gp_dem *sim, struct gp__thread *th); /* before forces */
    /* after forces; `store`: keep this step's forces in f, t (the last step of a run) */
    void (*post_force)(struct gp_dem *sim, struct gp__thread *th, int store);
};
extern const struct gp__integrator *const gp__integrators[2];
/* Keep in *a >= *b the two largest of the values offered (squared displacements since the last
 * rebuild: their sum against the skin triggers the next one). */
static inline void gp__keep_two_largest(double d, double *a, double *b)
{
    if (d <= *b) return;
    if (d > *a) {
        *b = *a;
        *a = d;
    } else {
        *b = d;
    }
}

/* Particles are integrated in blocks of GP__IBLOCK. gp__forces_sum: the contact force and torque
 * of particles [lo, hi) (hi - lo <= GP__IBLOCK) into f, t, summed in fixed point from the thread
 * buffers that hold them (exact: the same bits for any thread count), the calling thread th's
 * own buffer entries cleared. gp__buffers_release, by every thread of the team once the pass is
 * over (after a barrier): clears th's entries that other threads read. So the buffers are zero
 * whenever a pair pass starts, and it accumulates without zeroing first. */
#define GP__IBLOCK 128
void gp__forces_sum(struct gp_dem *sim, struct gp__thread *th, size_t lo, size_t hi);
void gp__buffers_release(struct gp_dem *sim, struct gp__thread *th);
/* The end of the block that starts at lo in a range ending at hi. */
static inline size_t gp__iblock_end(size_t lo, size_t hi)
{
    return hi - lo > GP__IBLOCK ? lo + GP__IBLOCK : hi;
}

/* ---- step.c ---- */
/* The two largest squared displacements since the last rebuild over the team's threads (each
 * keeps the two largest of its particles), largest first. */
void gp__max_disp2(const struct gp_dem *sim, double d[2]);
double gp__max_approach(const struct gp_dem *sim);

/* ---- insert.c ---- */
int gp__feeds_run(struct gp_dem *sim);
double gp__region_volume(const struct gp_dem_region *r);

/* ---- freeze.c ---- */
int gp__freeze_run(struct gp_dem *sim);

#endif /* GP_DEM_ENGINE_INT_H */
