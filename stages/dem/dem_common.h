/*
 * dem_common.h: parameters both DEM stages declare (contact law, time step, output cadence,
 * checkpoints) and the helpers that apply them to the engine and start or resume a task.
 */
#ifndef GP_DEM_COMMON_H
#define GP_DEM_COMMON_H

#include "dem_stage_int.h"

struct dem_numerics {
    double dt, t_c, e, mu, mu_wall;
    double frame_dt;       /* trajectory interval [s] */
    double checkpoint_min; /* checkpoint interval [wall minutes] (resource) */
};

/* The table rows, for a cfg struct with a `struct dem_numerics num` member. */
#define DEM_NUMERICS_PARAMS(CFG, FRAME_DT)                                                         \
    {"dt",                                                                                         \
     GP_PARAM_DOUBLE,                                                                              \
     GP_PARAM_MIN_EXCL,                                                                            \
     "2.5e-5",                                                                                     \
     0,                                                                                            \
     1e-3,                                                                                         \
     "s",                                                                                          \
     NULL,                                                                                         \
     offsetof(struct CFG, num.dt),                                                                 \
     "time step (t_c/20 by default)"},                                                             \
        {"t_c",                                                                                    \
         GP_PARAM_DOUBLE,                                                                          \
         GP_PARAM_MIN_EXCL,                                                                        \
         "5e-4",                                                                                   \
         0,                                                                                        \
         0.1,                                                                                      \
         "s",                                                                                      \
         NULL,                                                                                     \
         offsetof(struct CFG, num.t_c),                                                            \
         "binary collision time of the contact law"},                                              \
        {"e",                                                                                      \
         GP_PARAM_DOUBLE,                                                                          \
         GP_PARAM_MIN_EXCL,                                                                        \
         "0.2",                                                                                    \
         0,                                                                                        \
         1,                                                                                        \
         "1",                                                                                      \
         NULL,                                                                                     \
         offsetof(struct CFG, num.e),                                                              \
         "normal restitution coefficient"},                                                        \
        {"mu",                                                                                     \
         GP_PARAM_DOUBLE,                                                                          \
         0,                                                                                        \
         "0.4",                                                                                    \
         0,                                                                                        \
         10,                                                                                       \
         "1",                                                                                      \
         NULL,                                                                                     \
         offsetof(struct CFG, num.mu),                                                             \
         "particle-particle coulomb friction"},                                                    \
        {"mu_wall",                                                                                \
         GP_PARAM_DOUBLE,                                                                          \
         0,                                                                                        \
         "0.4",                                                                                    \
         0,                                                                                        \
         10,                                                                                       \
         "1",                                                                                      \
         NULL,                                                                                     \
         offsetof(struct CFG, num.mu_wall),                                                        \
         "particle-wall friction of the flat walls"},                                              \
        {"frame_dt",                                                                               \
         GP_PARAM_DOUBLE,                                                                          \
         GP_PARAM_MIN_EXCL,                                                                        \
         FRAME_DT,                                                                                 \
         0,                                                                                        \
         100,                                                                                      \
         "s",                                                                                      \
         NULL,                                                                                     \
         offsetof(struct CFG, num.frame_dt),                                                       \
         "interval between trajectory frames"},                                                    \
    {                                                                                              \
        "checkpoint_min", GP_PARAM_DOUBLE, GP_PARAM_RESOURCE | GP_PARAM_MIN_EXCL, "3", 0, 1e4,     \
            "min", NULL, offsetof(struct CFG, num.checkpoint_min),                                 \
            "wall-clock minutes between checkpoints in the task's scratch directory"               \
    }

void dem_numerics_apply(const struct dem_numerics *n, struct gp_dem_params *p);
/* steps per `every` block: a divisor of the frame interval, about 2.5 ms of simulated time */
uint64_t dem_block_steps(double dt, uint64_t frame_every);
/* Resume from the scratch checkpoint if there is one: 1 resumed (L->sim, st, images set), 0 no
 * checkpoint, or a negative... GP status via api->error on failure (returned as -status). */
int dem_resume(struct dem_loop *L, struct dem_surface_hist *fs);

#endif /* GP_DEM_COMMON_H */
