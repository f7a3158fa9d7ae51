/*
 * gp_dem.h: public interface of the granpipe DEM engine (libgp_dem).
 *
 * A soft-sphere discrete-element solver: spheres of several species, gravity, the linear
 * spring-dashpot contact with per-unit-mass stiffness (every pair has the same collision time t_c
 * and restitution e), a Coulomb-capped tangential spring with per-contact history, planes, an
 * analytic rotating cylinder, drums built of driven wall particles, frozen particles, periodic
 * axes, random fill and rate-based feed insertion, freezing rules, and bitwise checkpoints.
 *
 * This header is the specification. It needs no other granpipe header.
 *
 * Conventions (apply to every function unless its comment says otherwise):
 *  - SI units throughout (m, kg, s, rad).
 *  - Fallible functions return an int status: GP_DEM_OK (0) or a negative GP_DEM_E* code; the
 *    handle then also holds a one-line message (gp_dem_errmsg). Nothing aborts or exits.
 *  - Ownership: the handle owns every array it returns; returned pointers are BORROWED and stay
 *    valid until the next call that changes the particle set or order (gp_dem_step, gp_dem_run,
 *    any *_add, gp_dem_fill, gp_dem_destroy). Input arrays and structs are copied; the caller keeps
 *    them.
 *  - Particle order: particles are re-sorted by cell whenever the neighbour list is rebuilt, so
 *    an INDEX is only valid until the next step. A particle's ID (uint32, assigned in insertion
 *    order, never reused) is stable; gp_dem_index_of maps ID -> index.
 *  - Thread-safety: a handle is not thread-safe; call it from one thread at a time. Distinct
 *    handles are independent. The engine itself runs OpenMP threads inside gp_dem_step and
 *    gp_dem_run; called inside the caller's own parallel region, where OpenMP cannot nest
 *    another team (its default), they step on the calling thread alone (the same results).
 *  - Determinism: for a given parameter set and seed, results are bitwise identical run to run,
 *    across checkpoint/restart and for every thread count (1, 2, ... threads, changed mid-run or
 *    not): pair forces and torques are summed in fixed point (integers add exactly, in any order),
 *    with a resolution of 2^-56 of the force of the heaviest particle pressed a whole diameter
 *    into another (about 1e-16 N for a 3 mm glass bead; finer than 1e-10 of any particle's
 *    weight in the benchmarks). Every thread count steps one step at a time, the rebuild test
 *    before each, so the neighbour list and every value are the same (docs/dem-engine.md).
 *  - Memory: all buffers are sized outside the time-step loop. gp_dem_step allocates nothing in
 *    steady state; a buffer grows (doubling) only on the rare rebuild that outgrows it, e.g. after
 *    a large insertion. Call gp_dem_reserve to pre-size for a known final particle count.
 */
#ifndef GP_DEM_H
#define GP_DEM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------------------------------------
 * Status codes
 * ------------------------------------------------------------------------------------------- */
enum gp_dem_status {
    GP_DEM_OK = 0,
    GP_DEM_EINVAL = -1,  /* invalid argument or parameter */
    GP_DEM_ENOMEM = -2,  /* allocation failed (the handle stays usable, unchanged) */
    GP_DEM_EIO = -3,     /* file could not be opened, read or written */
    GP_DEM_EFORMAT = -4, /* checkpoint file corrupt, truncated or from another build */
    GP_DEM_EFULL = -5,   /* a fixed table (species, walls, feeds, motions) is full */
    GP_DEM_EPLACE = -6   /* insertion could not place the requested particles without overlap */
};

/* A static English name of a status ("invalid argument", ...). Never NULL. Thread-safe. */
const char *gp_dem_strerror(int status);

#define GP_DEM_MAX_SPECIES 16
#define GP_DEM_MAX_WALLS   16
#define GP_DEM_MAX_MOTIONS 4
#define GP_DEM_MAX_FEEDS   16

/* ---------------------------------------------------------------------------------------------
 * Parameters
 * ------------------------------------------------------------------------------------------- */
enum gp_dem_integrator_kind {
    GP_DEM_SYMPLECTIC_EULER = 0, /* v += a dt; x += v dt (the paper's scheme, docs/science.md §6) */
    GP_DEM_VELOCITY_VERLET = 1   /* half kick, drift, force, half kick (LIGGGHTS nve/sphere) */
};

struct gp_dem_params {
    double dt;         /* time step [s]; default 2.5e-5 (t_c/20) */
    double t_c;        /* binary collision time [s]; default 5e-4 */
    double e;          /* normal restitution, 0 < e <= 1; default 0.2 */
    double mu;         /* particle-particle Coulomb friction; default 0.4 */
    double kt_ratio;   /* k^_t / k^_n; default 2/7 */
    double gt_ratio;   /* tangential dashpot gamma^_t / gamma^_n; default 0 (off) */
    double mu_roll;    /* rolling-friction coefficient (constant torque model); default 0 */
    int clip_normal;   /* 1: F_n = max(0, F_n) (no attraction near separation); default 0 */
    int integrator;    /* enum gp_dem_integrator_kind; default GP_DEM_SYMPLECTIC_EULER */
    double gravity[3]; /* [m/s^2]; default (0, 0, -9.81) */
    double skin;       /* Verlet skin [m]; default 0 = 0.25 * largest diameter */
    double box_lo[3];  /* simulation box [m]; periodic axes wrap at these bounds; */
    double box_hi[3];  /*   non-periodic axes only size the cell grid (no implicit walls) */
    int periodic[3];   /* 1 = periodic along that axis (needs >= 3 cells along it) */
    int nthreads;      /* OpenMP threads; 0 = omp_get_max_threads(); default 0 */
    uint64_t seed;     /* seed of the engine's RNG (insertion); default 1 */
};

/* Fill *p with the paper's values (see the field comments) and a unit box, no periodic axis.
 * Thread-safe. */
void gp_dem_params_default(struct gp_dem_params *p);

/* ---------------------------------------------------------------------------------------------
 * Lifecycle
 * ------------------------------------------------------------------------------------------- */
struct gp_dem; /* opaque handle */

/* Create an empty simulation. Returns NULL and sets *status (if status is non-NULL) on invalid
 * parameters or allocation failure. Ownership: the caller owns the handle and must call
 * gp_dem_destroy. The parameters are copied. */
struct gp_dem *gp_dem_create(const struct gp_dem_params *p, int *status);

/* Free the handle and everything it owns. NULL is a no-op. */
void gp_dem_destroy(struct gp_dem *sim);

/* The message of the last failed call on this handle ("" if none). Borrowed until the next call. */
const char *gp_dem_errmsg(const struct gp_dem *sim);

/* Pre-size particle storage for n particles in total (avoids growth during insertion). */
int gp_dem_reserve(struct gp_dem *sim, size_t n);

/* Change the thread count used by subsequent steps (0 = omp_get_max_threads()). Changes no
 * result (see Determinism). A team whose threads mostly wait for each other, because another
 * process takes their CPUs, steps on one thread for a while and then tries the full count again
 * (docs/dem-engine.md, "Threads and barriers"). Not thread-safe: call between steps. */
int gp_dem_threads_set(struct gp_dem *sim, int nthreads);

/* Change gravity for the following steps (e.g. tilt a chute after settling). */
int gp_dem_gravity_set(struct gp_dem *sim, const double g[3]);

/* The parameters in use (skin and nthreads resolved once particles exist). Borrowed. */
const struct gp_dem_params *gp_dem_params_get(const struct gp_dem *sim);

/* ---------------------------------------------------------------------------------------------
 * Species and particles
 * ------------------------------------------------------------------------------------------- */

/* Add a species of spheres (diameter [m], density [kg/m^3]); returns its index (>= 0) or a
 * negative status (GP_DEM_EFULL after GP_DEM_MAX_SPECIES). Add all species before particles. */
int gp_dem_species_add(struct gp_dem *sim, double diameter, double density);

/* Give species s a size spread: each particle the engine inserts (gp_dem_fill, feeds) draws its
 * diameter uniformly from d (1 - f) .. d (1 + f), d the species diameter (the mean), from the
 * handle's RNG (deterministic for a seed, the same for every thread count; f = 0, the default,
 * draws nothing). 0 <= f < 0.5. Its mass and moment of inertia follow from its own diameter
 * (gp_dem_sphere_mass); the cell grid, skin default and force units use the largest diameter,
 * d (1 + f). Call it before the first step or insertion; on a running sim it fails
 * (GP_DEM_EINVAL) unless the largest diameter still fits the cell grid. */
int gp_dem_species_spread_set(struct gp_dem *sim, int s, double f);

/* Number of species; diameter (the mean, nominal one), density and size spread f of species s
 * (0 if out of range). */
int gp_dem_species_count(const struct gp_dem *sim);
double gp_dem_species_diameter(const struct gp_dem *sim, int s);
double gp_dem_species_density(const struct gp_dem *sim, int s);
double gp_dem_species_spread(const struct gp_dem *sim, int s);

/* Mass [kg] and moment of inertia about a diameter [kg m^2] of a solid sphere of the given
 * radius and density: m = 4/3 pi r^3 rho, I = 2/5 m r^2 (the engine's only formula for both).
 * Either output may be NULL. Thread-safe. */
void gp_dem_sphere_mass(double radius, double density, double *mass, double *inertia);

enum gp_dem_kind {
    GP_DEM_MOBILE = 0, /* integrated */
    GP_DEM_FROZEN = 1, /* fixed obstacle: zero velocity, infinite mass */
    GP_DEM_DRIVEN = 2  /* moved by a prescribed rigid motion (e.g. drum wall), infinite mass */
};

/* Add one mobile particle of species s at x with velocity v (v may be NULL = 0) and zero spin.
 * *id (if non-NULL) receives its ID. Overlaps are not checked. */
int gp_dem_particle_add(struct gp_dem *sim, int s, const double x[3], const double v[3],
                        uint32_t *id);

/* As gp_dem_particle_add, with the particle's own diameter, which must lie within the species'
 * range d (1 +- f) (GP_DEM_EINVAL otherwise; with f = 0 only d itself, up to 1e-12 relative). */
int gp_dem_particle_add_sized(struct gp_dem *sim, int s, double diameter, const double x[3],
                              const double v[3], uint32_t *id);

/* Set the kinematic kind of the particle with ID `id` (mobile <-> frozen). A particle made frozen
 * gets zero velocity and spin. Driven particles are made by gp_dem_drum_add only. */
int gp_dem_particle_kind_set(struct gp_dem *sim, uint32_t id, int kind);

/* Overwrite the state of the particle with ID `id`; any of x, v, omega may be NULL (unchanged). */
int gp_dem_particle_state_set(struct gp_dem *sim, uint32_t id, const double x[3], const double v[3],
                              const double omega[3]);

/* Number of particles (all kinds) and of mobile ones. */
size_t gp_dem_count(const struct gp_dem *sim);
size_t gp_dem_count_kind(const struct gp_dem *sim, int kind);

/* Current index of the particle with ID `id`, or -1 if there is none. */
long gp_dem_index_of(const struct gp_dem *sim, uint32_t id);

/* Per-particle arrays in current order (length 3*count for vectors, interleaved x,y,z; count
 * otherwise). Borrowed: see the conventions. Positions on periodic axes are wrapped into the box
 * at each neighbour-list rebuild and may lie up to one skin outside it in between. */
const double *gp_dem_positions(const struct gp_dem *sim);
const double *gp_dem_velocities(const struct gp_dem *sim);
const double *gp_dem_omegas(const struct gp_dem *sim);
/* Contact + wall force (no gravity) of the last step of the last gp_dem_step / gp_dem_run. */
const double *gp_dem_forces(const struct gp_dem *sim);
const double *gp_dem_radii(const struct gp_dem *sim);
const uint8_t *gp_dem_species_ids(const struct gp_dem *sim);
const uint8_t *gp_dem_kinds(const struct gp_dem *sim); /* enum gp_dem_kind */
const uint32_t *gp_dem_ids(const struct gp_dem *sim);

/* ---------------------------------------------------------------------------------------------
 * Walls (the wall's index, >= 0, is returned; walls have infinite mass: m_eff = particle mass)
 * ------------------------------------------------------------------------------------------- */

/* Frictional plane through `point` with unit `normal` pointing into the particle side (it is
 * normalised here). `velocity` (NULL = at rest) translates the plane each step (moving wall).
 * mu: particle-wall friction. */
int gp_dem_plane_add(struct gp_dem *sim, const double point[3], const double normal[3], double mu,
                     const double velocity[3]);

/* Analytic cylinder wall (particles inside), axis parallel to coordinate axis `axis` (0,1,2)
 * through the point whose two other coordinates are `center` (in increasing axis order), radius
 * R, infinite length, rotating about its axis at `omega` [rad/s] (right-handed about +axis). The
 * wall velocity at the contact point is omega x r. Same geometry and kinematics as LIGGGHTS'
 * primitive zcylinder with `shear`. */
int gp_dem_cylinder_add(struct gp_dem *sim, int axis, const double center[2], double R, double mu,
                        double omega);

/* Wall of driven particles on a cylinder (the paper's tumbler wall): rings of species-`s` spheres
 * with centres at radius R + d_s/2 (so the wall's inner surface is at R), `spacing` apart along the
 * ring and along the axis, covering [lo, hi) along the axis (on a periodic axis give the full box
 * length so rings tile it). The particles rotate rigidly at `omega` [rad/s] about +axis; their
 * spin is omega. They have infinite mass and use the particle-particle mu. Returns the number of
 * particles made (> 0) or a negative status. Call after the other species are added. */
long gp_dem_drum_add(struct gp_dem *sim, int axis, const double center[2], double R, int s,
                     double spacing, double lo, double hi, double omega);

/* Change the rotation rate of every cylinder wall and drum (e.g. to start spin-up). */
int gp_dem_rotation_set(struct gp_dem *sim, double omega);

/* ---------------------------------------------------------------------------------------------
 * Insertion
 * ------------------------------------------------------------------------------------------- */
enum gp_dem_region_shape {
    GP_DEM_REGION_BOX = 0,     /* lo <= x <= hi */
    GP_DEM_REGION_CYLINDER = 1 /* distance from axis <= radius, and lo <= x <= hi on all axes */
};

struct gp_dem_region {
    int shape;    /* enum gp_dem_region_shape */
    double lo[3]; /* box bounds (a cylinder is intersected with them) */
    double hi[3];
    int axis;         /* cylinder axis (0,1,2) */
    double center[2]; /* cylinder axis position (the other two coordinates, in axis order) */
    double radius;    /* cylinder radius */
};

/* A species mixture: species index and fraction (by solid volume, or by number if by_number). */
struct gp_dem_mix {
    int n;
    int species[GP_DEM_MAX_SPECIES];
    double fraction[GP_DEM_MAX_SPECIES];
    int by_number;
};

/* Overlap-free random fill (random sequential addition) of `region`: whole spheres inside it, not
 * overlapping any existing particle (periodic images included). The count is `n`, or if n == 0,
 * the count that makes solid fraction `phi` of the region's volume (by the species' mean particle
 * volume, pi/6 d^3 (1 + f^2) with a size spread f; volume fractions of the mix likewise). Each
 * particle's diameter is drawn once, with its species (gp_dem_species_spread_set). v0 (NULL = 0)
 * is the initial velocity. Uses the handle's RNG (deterministic for a seed). GP_DEM_EPLACE if
 * not all could be
 * placed (those placed are kept; *placed tells how many, if non-NULL). */
int gp_dem_fill(struct gp_dem *sim, const struct gp_dem_region *region,
                const struct gp_dem_mix *mix, size_t n, double phi, const double v0[3],
                size_t *placed);

/* Rate-based feed: every `every` steps, particles of total solid volume volume_rate*every*dt
 * [m^3/s] are placed at random overlap-free positions in `region` with velocity v0. The species of
 * the next particle is the mix entry furthest below its solid-volume fraction (mix.by_number is
 * ignored), so the fed volume fractions track the mix within one particle volume at all times;
 * its diameter is drawn with the species (size spread) and kept until it is placed, and its own
 * volume is what the budget pays. Volume that cannot be placed carries over. Stops after max_count
 * particles (0 = no limit). Returns the feed index. */
int gp_dem_feed_add(struct gp_dem *sim, const struct gp_dem_region *region,
                    const struct gp_dem_mix *mix, double volume_rate, int every, const double v0[3],
                    size_t max_count);

/* Stop (active = 0) or resume a feed. */
int gp_dem_feed_active_set(struct gp_dem *sim, int feed, int active);

/* Move a feed: its later insertions use `region` (copied; the rate, mix, velocity and the volume
 * still to place are kept), e.g. a box that follows a rising free surface. The region is part
 * of the feed's state, so a checkpoint keeps it. Call between steps (from a gp_dem_run callback
 * too), like every function of a handle. GP_DEM_EINVAL for an unknown feed or an invalid region
 * (unknown shape, empty box, bad cylinder); the feed is then unchanged. */
int gp_dem_feed_region_set(struct gp_dem *sim, int feed, const struct gp_dem_region *region);

/* Particles inserted so far by a feed (or -1 if there is no such feed). */
long gp_dem_feed_inserted(const struct gp_dem *sim, int feed);

/* Delete every mobile particle whose centre lies in region (e.g. an outlet). Returns the number
 * removed or a negative status. IDs are not reused. */
long gp_dem_remove_in(struct gp_dem *sim, const struct gp_dem_region *region);

/* Delete the mobile or frozen particles with the n given IDs (an ID listed twice counts once),
 * with one neighbour-list rebuild however many there are: removing many particles at once costs
 * what removing one does. Returns the number removed, or GP_DEM_EINVAL for an unknown or driven
 * particle, before anything changes. */
long gp_dem_remove_ids(struct gp_dem *sim, const uint32_t *ids, size_t n);

/* ---------------------------------------------------------------------------------------------
 * Freezing (heap deposit: particles buried deep under the free surface and slow become fixed)
 * ------------------------------------------------------------------------------------------- */
struct gp_dem_freeze_rule {
    int enabled;
    int every;             /* check interval in steps (e.g. 200) */
    double column;         /* lateral column size [m] for the free-surface height map */
    double depth;          /* freeze if depth below the local free surface > depth ... */
    double v_slow;         /* ... and |v| < v_slow ... */
    double t_slow;         /* ... continuously for t_slow seconds */
    double unfreeze_depth; /* inverse rule: unfreeze frozen particles shallower than this (0 off) */
};

/* Install (copy) a freezing rule; "up" is -gravity. Frozen particles keep their contacts. */
int gp_dem_freeze_set(struct gp_dem *sim, const struct gp_dem_freeze_rule *rule);

/* ---------------------------------------------------------------------------------------------
 * Running
 * ------------------------------------------------------------------------------------------- */

/* Advance one time step. */
int gp_dem_step(struct gp_dem *sim);

/* Called every `every` steps by gp_dem_run with the handle; return non-zero to stop the run. */
typedef int (*gp_dem_step_cb)(struct gp_dem *sim, void *user);

/* Advance nsteps steps, calling cb (may be NULL) after every `every`-th step. Returns GP_DEM_OK, a
 * negative status, or the callback's non-zero value (the run then stops). The steps between two
 * callbacks run on one team of threads (faster than gp_dem_step in a loop, same results); cb
 * runs on the calling thread, outside it. */
int gp_dem_run(struct gp_dem *sim, uint64_t nsteps, gp_dem_step_cb cb, uint64_t every, void *user);

double gp_dem_time(const struct gp_dem *sim);
uint64_t gp_dem_step_count(const struct gp_dem *sim);

/* ---------------------------------------------------------------------------------------------
 * Diagnostics
 * ------------------------------------------------------------------------------------------- */
struct gp_dem_stats {
    double kinetic;              /* translational KE of mobile particles [J] */
    double rotational;           /* rotational KE of mobile particles [J] */
    double elastic;              /* spring energy of the normal and tangential springs [J] */
    double momentum[3];          /* total momentum of mobile particles [kg m/s] */
    double mass;                 /* total mass of mobile particles [kg] */
    double com[3];               /* centre of mass of mobile particles [m] */
    size_t pair_contacts;        /* particle-particle pairs with overlap > 0 (any kinds) */
    size_t mobile_pair_contacts; /* ... of which both are mobile */
    size_t wall_contacts;        /* particle-wall contacts with overlap > 0 */
    size_t neighbour_pairs;      /* entries in the neighbour list */
    uint64_t rebuilds;           /* neighbour-list rebuilds so far */
    size_t bytes;                /* bytes allocated by the engine (all buffers) */
    double wall_step;            /* wall-clock seconds spent in gp_dem_step so far */
    double wall_rebuild;         /* ... of which in neighbour-list rebuilds */
    uint64_t team_shrinks; /* times the team stepped on one thread beside other load (timer) */
};

/* Compute the statistics of the current state (O(N + contacts); call it outside hot loops). */
void gp_dem_stats_get(const struct gp_dem *sim, struct gp_dem_stats *st);

/* Where one thread's time in the steps went, in wall-clock seconds since the handle was created,
 * read from a checkpoint or given a new thread count (timers, not state): computing pair forces,
 * waiting after them for the other threads, integrating (velocity Verlet: both half steps). The
 * work of both passes is split between threads by estimated cost, scaled at every rebuild by the
 * speed each thread measured (a slower core, e.g. a virtual CPU whose host core is busy, gets
 * less), so the pair times agree to a few per cent; the wait shows what is left (uneven steps,
 * speeds changing faster than the list is rebuilt). */
struct gp_dem_thread_time {
    double pair, wait, integrate;
};

/* Thread t's times, 0 <= t < the number of threads the steps use (t = 0, 1, ... until
 * GP_DEM_EINVAL lists them all; while the team steps on one thread beside other load, see
 * gp_dem_threads_set, thread 0 does the work of all and the others' times stand still). Returns
 * GP_DEM_EINVAL for t out of range (*out unchanged). */
int gp_dem_thread_time_get(const struct gp_dem *sim, int t, struct gp_dem_thread_time *out);

/* ---------------------------------------------------------------------------------------------
 * Checkpoint and restart
 * ------------------------------------------------------------------------------------------- */

/* Write the complete state (configuration, particles, contact history, RNG, counters) to `path`
 * (binary, same-build format). Continuing from it gives bitwise the same trajectory as not
 * stopping, with any thread count. */
int gp_dem_checkpoint_write(const struct gp_dem *sim, const char *path);

/* Create a handle from a checkpoint. nthreads < 0 keeps the checkpoint's thread count. Returns
 * NULL and sets *status (GP_DEM_EIO, GP_DEM_EFORMAT, GP_DEM_ENOMEM) on failure. */
struct gp_dem *gp_dem_checkpoint_read(const char *path, int nthreads, int *status);

/* ---------------------------------------------------------------------------------------------
 * Single-contact evaluation (for tests and tools): the force and torques the engine's contact law
 * gives for two spheres with no tangential history. f_a: force on a; t_a, t_b: torques.
 * ------------------------------------------------------------------------------------------- */
void gp_dem_contact_eval(const struct gp_dem *sim, const double xa[3], const double va[3],
                         const double wa[3], double ra, double ma, const double xb[3],
                         const double vb[3], const double wb[3], double rb, double mb,
                         double f_a[3], double t_a[3], double t_b[3]);

#ifdef __cplusplus
}
#endif
#endif /* GP_DEM_H */
