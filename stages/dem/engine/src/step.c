/*
 * step.c: the time-step loop. One step = [structural rebuild if pending] -> integrator pre-force
 * pass -> displacement-triggered rebuild -> pair forces into per-thread buffers -> barrier ->
 * integrator post-force pass (buffers summed in fixed thread order, so results are bitwise
 * reproducible for a given thread count) -> wall motion, feeds, freezing.
 */
#include "dem_int.h"

#include <math.h>
#include <omp.h>

/* Pair forces of th's rows into its buffer, which is zero here: the integration pass that read
 * the last step's forces cleared the entries it read (gp__forces_sum), every entry the map
 * (gp__buffers_map) lets the pair pass write. */
static void pair_pass(struct gp_dem *sim, struct gp__thread *th)
{
    gp__linear_model.pair_rows(sim, th, th->pair_lo, th->pair_hi);
}

int gp__rebuild_now(struct gp_dem *sim)
{
    double t0 = omp_get_wtime();
    int rc = gp__rebuild(sim);
    sim->wall_rebuild += omp_get_wtime() - t0;
    for (int t = 0; t < sim->nthreads; t++) sim->th[t].max_disp2 = sim->th[t].max_disp2b = 0;
    return rc;
}

/* Forces of the current state without moving anything (start of a velocity-Verlet run). */
static void forces_only_team(struct gp_dem *sim, struct gp__thread *th, void *arg)
{
    (void)arg;
    pair_pass(sim, th);
#pragma omp barrier
    /* contact forces only: wall forces are evaluated again in the next post pass (keep the wall
     * history as is) */
    for (size_t lo = th->part_lo; lo < th->part_hi; lo += GP__IBLOCK)
        gp__forces_sum(sim, lo, gp__iblock_end(lo, th->part_hi));
}

/* arg: the address of the integrator's vtable pointer */
static void pre_force_team(struct gp_dem *sim, struct gp__thread *th, void *arg)
{
    const struct gp__integrator *integ = *(const struct gp__integrator **)arg;
    const double t0 = omp_get_wtime();
    integ->pre_force(sim, th);
    th->time.integrate += omp_get_wtime() - t0;
}

/* Pair forces, then (once every thread's are in) the integrator's post-force pass. */
static void post_force_team(struct gp_dem *sim, struct gp__thread *th, void *arg)
{
    const struct gp__integrator *integ = *(const struct gp__integrator **)arg;
    const double t0 = omp_get_wtime();
    pair_pass(sim, th);
    const double t1 = omp_get_wtime();
#pragma omp barrier
    const double t2 = omp_get_wtime();
    integ->post_force(sim, th);
    th->time.pair += t1 - t0;
    th->time.wait += t2 - t1;
    th->time.integrate += omp_get_wtime() - t2;
}

static int step(struct gp_dem *sim);

double gp__max_approach(const struct gp_dem *sim)
{
    double a = 0, b = 0; /* two largest squared displacements over all threads */
    for (int t = 0; t < sim->nthreads; t++) {
        const double c[2] = {sim->th[t].max_disp2, sim->th[t].max_disp2b};
        for (int q = 0; q < 2; q++) {
            if (c[q] > a) {
                b = a;
                a = c[q];
            } else if (c[q] > b) {
                b = c[q];
            }
        }
    }
    return sqrt(a) + sqrt(b);
}

int gp_dem_step(struct gp_dem *sim)
{
    double t0 = omp_get_wtime();
    int rc = step(sim);
    sim->wall_step += omp_get_wtime() - t0;
    return rc;
}

static int step(struct gp_dem *sim)
{
    int rc;
    if (!sim->resolved && (rc = gp__resolve(sim))) return rc;
    if (sim->need_rebuild && (rc = gp__rebuild_now(sim))) return rc;
    if (!sim->primed) {
        if (sim->p.integrator == GP_DEM_VELOCITY_VERLET) gp__team_run(sim, forces_only_team, NULL);
        sim->primed = 1;
    }
    const struct gp__integrator *integ = gp__integrators[sim->p.integrator];
    if (integ->pre_force) gp__team_run(sim, pre_force_team, &integ);
    /* Rebuild when two particles may have closed the skin: the sum of the two largest
     * displacements since the last build exceeds it (exact, and less often than 2 max > skin). */
    if (gp__max_approach(sim) > sim->p.skin && (rc = gp__rebuild_now(sim))) return rc;
    gp__team_run(sim, post_force_team, &integ);

    for (int k = 0; k < sim->nwalls; k++)
        gp__wall_ops[sim->walls[k].type]->move(&sim->walls[k], sim->p.dt);
    sim->step++;
    sim->time = (double)sim->step * sim->p.dt;
    if (sim->nfeeds && (rc = gp__feeds_run(sim)) < 0) return rc;
    if (sim->freeze.enabled && sim->freeze.every > 0 &&
        sim->step % (uint64_t)sim->freeze.every == 0)
        if ((rc = gp__freeze_run(sim)) < 0) return rc;
    return GP_DEM_OK;
}

int gp_dem_run(struct gp_dem *sim, uint64_t nsteps, gp_dem_step_cb cb, uint64_t every, void *user)
{
    for (uint64_t s = 1; s <= nsteps; s++) {
        int rc = gp_dem_step(sim);
        if (rc) return rc;
        if (cb && every && s % every == 0) {
            rc = cb(sim, user);
            if (rc) return rc;
        }
    }
    return GP_DEM_OK;
}
