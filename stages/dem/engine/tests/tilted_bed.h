/*
 * tilted_bed.h: the creeping bed that test_history and test_threads run twice and compare: its
 * parameters (periodic x and y of side L, a floor at z = 0), the 20-degree tilt that makes a
 * settled frictional bed creep, its checkpoint in a temporary file, positions by particle ID,
 * and the largest difference between two sets of them.
 */
#ifndef GP_DEM_TILTED_BED_H
#define GP_DEM_TILTED_BED_H

#include "gp_dem.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <unistd.h>

/* One thread, t_c = 1 ms, dt = 50 us, mu = 0.5, box [0, L]^2 x [-0.01, 0.1] m periodic in x, y. */
static inline void tilted_bed_params(struct gp_dem_params *p, double L)
{
    gp_dem_params_default(p);
    p->nthreads = 1;
    p->t_c = 1e-3;
    p->dt = 5e-5;
    p->mu = 0.5;
    p->box_lo[0] = p->box_lo[1] = 0, p->box_hi[0] = p->box_hi[1] = L;
    p->box_lo[2] = -0.01, p->box_hi[2] = 0.1;
    p->periodic[0] = p->periodic[1] = 1;
}

/* Gravity tilted by 20 degrees towards +x (above the bed's friction angle: it creeps). */
static inline void tilted_bed_tilt(struct gp_dem *sim)
{
    const double g = 9.81, th = 20.0 * M_PI / 180;
    const double tilt[3] = {g * sin(th), 0, -g * cos(th)};
    gp_dem_gravity_set(sim, tilt);
}

/* Positions indexed by particle ID (3 per ID; malloc'd, the caller frees; NULL if out of
 * memory); the particle count into *n. */
static inline double *tilted_bed_positions(const struct gp_dem *sim, size_t *n)
{
    *n = gp_dem_count(sim);
    const uint32_t *id = gp_dem_ids(sim);
    const double *x = gp_dem_positions(sim);
    double *out = calloc(3 * *n, sizeof *out);
    for (size_t i = 0; out && i < *n; i++)
        for (int k = 0; k < 3; k++) out[3 * (size_t)id[i] + k] = x[3 * i + k];
    return out;
}

/* Write sim's checkpoint to a new temporary file named from the mkstemp template `path` (its
 * last six characters are replaced); GP_DEM_OK, or GP_DEM_EIO if the file cannot be made. */
static inline int tilted_bed_checkpoint(const struct gp_dem *sim, char *path)
{
    const int fd = mkstemp(path);
    if (fd < 0) return GP_DEM_EIO;
    close(fd);
    return gp_dem_checkpoint_write(sim, path);
}

/* Largest coordinate difference of a and b (n particles by ID), x and y taken modulo L (the runs
 * may wrap a particle at different rebuilds); the particle with ID `skip` is left out (-1:
 * none). */
static inline double tilted_bed_diff(const double *a, const double *b, size_t n, double L,
                                     long skip)
{
    double dmax = 0;
    for (size_t q = 0; q < 3 * n; q++) {
        if ((long)(q / 3) == skip) continue;
        double d = a[q] - b[q];
        if (q % 3 < 2) d -= L * floor(d / L + 0.5);
        dmax = fmax(dmax, fabs(d));
    }
    return dmax;
}

#endif /* GP_DEM_TILTED_BED_H */
