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
    {.name = "dt",                                                                                 \
     .type = GP_PARAM_DOUBLE,                                                                      \
     .flags = GP_PARAM_MIN_EXCL,                                                                   \
     .default_value = "2.5e-5",                                                                    \
     .max = 1e-3,                                                                                  \
     .unit = "s",                                                                                  \
     .offset = offsetof(struct CFG, num.dt),                                                       \
     .description = "time step (t_c/20 by default)"},                                              \
        {.name = "t_c",                                                                            \
         .type = GP_PARAM_DOUBLE,                                                                  \
         .flags = GP_PARAM_MIN_EXCL,                                                               \
         .default_value = "5e-4",                                                                  \
         .max = 0.1,                                                                               \
         .unit = "s",                                                                              \
         .offset = offsetof(struct CFG, num.t_c),                                                  \
         .description = "binary collision time of the contact law"},                               \
        {.name = "e",                                                                              \
         .type = GP_PARAM_DOUBLE,                                                                  \
         .flags = GP_PARAM_MIN_EXCL,                                                               \
         .default_value = "0.2",                                                                   \
         .max = 1,                                                                                 \
         .unit = "1",                                                                              \
         .offset = offsetof(struct CFG, num.e),                                                    \
         .description = "normal restitution coefficient"},                                         \
        {.name = "mu",                                                                             \
         .type = GP_PARAM_DOUBLE,                                                                  \
         .default_value = "0.4",                                                                   \
         .max = 10,                                                                                \
         .unit = "1",                                                                              \
         .offset = offsetof(struct CFG, num.mu),                                                   \
         .description = "particle-particle coulomb friction"},                                     \
        {.name = "mu_wall",                                                                        \
         .type = GP_PARAM_DOUBLE,                                                                  \
         .default_value = "0.4",                                                                   \
         .max = 10,                                                                                \
         .unit = "1",                                                                              \
         .offset = offsetof(struct CFG, num.mu_wall),                                              \
         .description = "particle-wall friction of the flat walls"},                               \
        {.name = "frame_dt",                                                                       \
         .type = GP_PARAM_DOUBLE,                                                                  \
         .flags = GP_PARAM_MIN_EXCL,                                                               \
         .default_value = FRAME_DT,                                                                \
         .max = 100,                                                                               \
         .unit = "s",                                                                              \
         .offset = offsetof(struct CFG, num.frame_dt),                                             \
         .description = "interval between trajectory frames"},                                     \
    {                                                                                              \
        .name = "checkpoint_min", .type = GP_PARAM_DOUBLE,                                         \
        .flags = GP_PARAM_RESOURCE | GP_PARAM_MIN_EXCL, .default_value = "3", .max = 1e4,          \
        .unit = "min", .offset = offsetof(struct CFG, num.checkpoint_min),                         \
        .description = "wall-clock minutes between checkpoints in the task's scratch directory"    \
    }

void dem_numerics_apply(const struct dem_numerics *n, struct gp_dem_params *p);
/* steps per `every` block: a divisor of the frame interval, about 2.5 ms of simulated time */
uint64_t dem_block_steps(double dt, uint64_t frame_every);
/* Resume from the scratch checkpoint if there is one: 1 resumed (L->sim, st, images set), 0 no
 * checkpoint, or a negative... GP status via api->error on failure (returned as -status). */
int dem_resume(struct dem_loop *L, struct dem_surface_hist *fs);

#endif /* GP_DEM_COMMON_H */
