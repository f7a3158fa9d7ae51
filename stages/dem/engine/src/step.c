/*
 * step.c: the time-step loop, in waves of steps (see "Waves" below): [rebuild if pending or
 * displacement-triggered, and the wave's length] -> per step: integrator pre-force pass (->
 * displacement-triggered rebuild; velocity Verlet, waves of one step) -> pair forces into
 * per-thread buffers -> barrier -> integrator post-force pass (buffers summed in fixed point,
 * exactly, so results are bitwise the same for any thread count) -> wall motion, feeds, freezing.
 * On one thread the steps of a wave run as a wavefront. The steps of a gp_dem_run between two
 * callbacks run on one team of threads.
 */
#include "engine_int.h"

#include <math.h>
#include <omp.h>
#include <string.h>

/* Pair forces of th's rows into its buffer, which is zero here: the integration pass that read
 * the last step's forces cleared the entries of its own thread's buffer (gp__forces_sum), and
 * each thread the entries of its buffer that others read, after it (gp__buffers_release). */
static void pair_pass(struct gp_dem *sim, struct gp__thread *th)
{
    gp__linear_model.pair_rows(sim, th, th->pair_lo, th->pair_hi);
}

/* Forces of the current state without moving anything (start of a velocity-Verlet run). */
static void forces_only(struct gp_dem *sim, struct gp__thread *th)
{
    pair_pass(sim, th);
    gp__team_barrier(sim);
    /* contact forces only: wall forces are evaluated again in the next post pass (keep the wall
     * history as is) */
    for (size_t lo = th->part_lo; lo < th->part_hi; lo += GP__IBLOCK)
        gp__forces_sum(sim, th, lo, gp__iblock_end(lo, th->part_hi));
    gp__team_barrier(sim);
    gp__buffers_release(sim, th);
}

/* Pair forces, then (once every thread's are in) the integrator's post-force pass. */
static void post_force(struct gp_dem *sim, struct gp__thread *th,
                       const struct gp__integrator *integ, int store)
{
    const double t0 = omp_get_wtime();
    pair_pass(sim, th);
    const double t1 = omp_get_wtime();
    gp__team_barrier(sim);
    const double t2 = omp_get_wtime();
    integ->post_force(sim, th, store);
    th->time.pair += t1 - t0;
    th->time.wait += t2 - t1;
    th->time.integrate += omp_get_wtime() - t2;
}

/* The two largest squared displacements of one step, merged over blocks or threads. */
struct approach {
    double a, b;
};

static void approach_add(struct approach *ap, double d)
{
    gp__keep_two_largest(d, &ap->a, &ap->b);
}

/* How far two particles may have closed on each other: the sum of the two displacements. */
static double approach_of(const struct approach *ap)
{
    return sqrt(ap->a) + sqrt(ap->b);
}

double gp__max_approach(const struct gp_dem *sim)
{
    struct approach ap = {0, 0}; /* over all threads */
    for (int t = 0; t < sim->nthreads; t++) {
        approach_add(&ap, sim->th[t].max_disp2);
        approach_add(&ap, sim->th[t].max_disp2b);
    }
    return approach_of(&ap);
}

/* A step of a wave before its last one that closed the skin after all: counted, and the list
 * rebuilt after the wave. */
static void overrun_note(struct gp_dem *sim, double approach)
{
    if (approach > sim->p.skin) {
        sim->skin_overruns++;
        sim->need_rebuild = 1;
    }
}

/* Waves (one thread). The rebuild test (the two largest displacements since the last build
 * against the skin) runs once per wave of steps instead of before every step: a wave is as many
 * steps (at most GP__WAVE_MAX) as the two fastest particles need, at GP__WAVE_SAFETY times the
 * largest speed at its start, to close what is left of the skin, so the test still sees the
 * skin closed at the first step it is, and the rebuilds come at the same steps as with a test
 * before every step. Every step of a wave is checked when it is done: one at which the skin was
 * closed after all (a particle sped up more than the margin) is counted in sim->skin_overruns
 * and ends the list's life at the wave's end; from that step on the trajectory may differ from
 * the step-by-step one of a team (docs/dem-engine.md, "Determinism"). The steps of a wave run as a
 * wavefront over blocks of GP__WAVE_ROWS rows: step k computes the pair forces of a block and
 * integrates it, then step k + 1 does the same a lag behind (the farthest partner of a row,
 * th->reach, plus a block), while what it touches is still in the cache; the values computed are
 * the same as step by step (fixed-point force sums are exact in any order), only the order of the
 * work changes. Waves need the symplectic Euler scheme and no feeds or freezing rules (they act
 * between any two steps). Teams of several threads step one by one: there, waves without the
 * wavefront would save only the decision's barrier, and did not pay. */
#define GP__WAVE_MAX    8
#define GP__WAVE_ROWS   1024
#define GP__WAVE_SAFETY 2.0

/* Steps run on one team (gp__team_run): every thread goes through the same sequence of phases
 * and barriers; the serial parts (decisions, the rebuild's start and end, the end of a step) run
 * on the team's lead thread, and their outcome is read by all after the next barrier. */
struct steps_ctx {
    uint64_t k; /* steps to run */
    int rc;     /* the first error (set by the lead thread) */
    int rebuild;
    uint64_t wave; /* steps in the current wave (1 on several threads) */
    struct gp__rebuild_ctx rb;
};

/* On the lead thread: rebuild if `now` (and no error is pending). */
static void rebuild_decide(struct steps_ctx *cx, int now)
{
    cx->rebuild = !cx->rc && now;
}

/* After the barrier that follows rebuild_decide (every thread has released its buffers): the
 * rebuild it decided, by the whole team; returns the error to stop at (the same on every thread).
 * Its start reallocates arrays, so it waits for that barrier too. */
static int rebuild_team(struct gp_dem *sim, struct gp__thread *th, struct steps_ctx *cx)
{
    if (cx->rc || !cx->rebuild) return cx->rc;
    if (gp__team_lead()) cx->rc = gp__rebuild_begin(sim, &cx->rb);
    gp__team_barrier(sim);
    if (cx->rc) return cx->rc;
    gp__rebuild_team(sim, th, &cx->rb);
    gp__team_barrier(sim);
    if (gp__team_lead()) cx->rc = gp__rebuild_end(sim, &cx->rb);
    gp__team_barrier(sim);
    return cx->rc;
}

/* On the lead thread, after the rebuild decision: the steps of the next wave (1 to `left`);
 * `rebuilding`: the list is being rebuilt (the displacements start again from 0). */
static uint64_t wave_length(const struct gp_dem *sim, uint64_t left, int rebuilding)
{
    if (left < 2 || sim->nthreads > 1 || sim->p.integrator != GP_DEM_SYMPLECTIC_EULER ||
        sim->nfeeds || sim->freeze.enabled || sim->need_rebuild)
        return 1;
    double v2 = 0; /* the largest squared speed: one pass over v per wave */
    const double *v = sim->v;
    for (size_t i = 0; i < 3 * sim->n; i += 3) {
        const double s = v[i] * v[i] + v[i + 1] * v[i + 1] + v[i + 2] * v[i + 2];
        v2 = s > v2 ? s : v2;
    }
    const double room = sim->p.skin - (rebuilding ? 0.0 : gp__max_approach(sim));
    const double per_step = 2.0 * GP__WAVE_SAFETY * sqrt(v2) * sim->p.dt;
    uint64_t d = GP__WAVE_MAX;
    if (room < per_step * GP__WAVE_MAX) d = room > per_step ? (uint64_t)(room / per_step) : 1;
    return d < left ? d : left;
}

static void walls_move(struct gp__wall *w, int n, double dt)
{
    for (int k = 0; k < n; k++) gp__wall_ops[w[k].type]->move(&w[k], dt);
}

/* The end of a step (lead thread): walls move, feeds insert, freezing rules apply. */
static int step_end(struct gp_dem *sim)
{
    int rc;
    walls_move(sim->walls, sim->nwalls, sim->p.dt);
    sim->step++;
    sim->time = (double)sim->step * sim->p.dt;
    if (sim->nfeeds && (rc = gp__feeds_run(sim)) < 0) return rc;
    if (sim->freeze.enabled && sim->freeze.every > 0 &&
        sim->step % (uint64_t)sim->freeze.every == 0)
        if ((rc = gp__freeze_run(sim)) < 0) return rc;
    return GP_DEM_OK;
}

/* On one thread: the d steps of a wave as a wavefront over its rows (= its particles, [0, n))
 * (see "Waves"); the walls move once per step, so each step's integration sees its own copy of
 * them. */
static void wave_run(struct gp_dem *sim, struct gp__thread *th, uint64_t d, int store)
{
    const struct gp__integrator *integ = gp__integrators[GP_DEM_SYMPLECTIC_EULER];
    const size_t n = sim->n, B = GP__WAVE_ROWS;
    const size_t nw = (size_t)sim->nwalls;
    struct gp__wall walls[GP__WAVE_MAX + 1][GP_DEM_MAX_WALLS];
    struct approach ap[GP__WAVE_MAX] = {{0, 0}};
    memcpy(walls[0], sim->walls, nw * sizeof walls[0][0]);
    for (uint64_t k = 0; k < d; k++) {
        memcpy(walls[k + 1], walls[k], nw * sizeof walls[0][0]);
        walls_move(walls[k + 1], sim->nwalls, sim->p.dt);
    }
    /* done[k]: the rows step k has computed and integrated. Step k may take its next block once
     * step k - 1 has integrated every particle the block's rows reach (th->reach beyond it), so
     * each step trails the one before by about a block plus the reach. */
    size_t done[GP__WAVE_MAX] = {0};
    while (done[d - 1] < n)
        for (uint64_t k = 0; k < d; k++) {
            const size_t a = done[k], b = a + B < n ? a + B : n;
            if (a == n) continue;
            if (k && done[k - 1] < n && done[k - 1] < b + th->reach) break;
            const double t0 = omp_get_wtime();
            th->warm = k > 0;
            gp__linear_model.pair_rows(sim, th, a, b);
            const double t1 = omp_get_wtime();
            memcpy(sim->walls, walls[k], nw * sizeof walls[0][0]);
            th->part_lo = a;
            th->part_hi = b;
            integ->post_force(sim, th, store && k + 1 == d);
            th->time.pair += t1 - t0;
            th->time.integrate += omp_get_wtime() - t1;
            approach_add(&ap[k], th->max_disp2);
            approach_add(&ap[k], th->max_disp2b);
            done[k] = b;
        }
    th->part_lo = 0;
    th->part_hi = n;
    th->warm = 0;
    th->max_disp2 = ap[d - 1].a;
    th->max_disp2b = ap[d - 1].b;
    memcpy(sim->walls, walls[d], nw * sizeof walls[0][0]);
    sim->step += d;
    sim->time = (double)sim->step * sim->p.dt;
    for (uint64_t k = 0; k + 1 < d; k++) overrun_note(sim, approach_of(&ap[k]));
}

static void steps_team(struct gp_dem *sim, struct gp__thread *th, void *arg)
{
    struct steps_ctx *cx = arg;
    const struct gp__integrator *integ = gp__integrators[sim->p.integrator];
    const int lead = gp__team_lead();
    for (uint64_t s = 0; s < cx->k;) {
        /* Rebuild when insertion, freezing or removal changed the particles, or when two
         * particles may have closed the skin: the sum of the two largest displacements since the
         * last build exceeds it (exact, and less often than 2 max > skin); an integrator that
         * moves particles before the forces is checked after that pass instead. */
        if (lead) {
            rebuild_decide(cx, sim->need_rebuild ||
                                   (!integ->pre_force && gp__max_approach(sim) > sim->p.skin));
            cx->wave = wave_length(sim, cx->k - s, cx->rebuild);
        }
        gp__team_barrier(sim);
        const uint64_t d = cx->wave; /* the lead sets the next one after this wave's barriers */
        if (rebuild_team(sim, th, cx)) return;
        if (!sim->primed) { /* first step: velocity Verlet starts from the current forces */
            if (sim->p.integrator == GP_DEM_VELOCITY_VERLET) forces_only(sim, th);
            gp__team_barrier(sim);
            if (lead) sim->primed = 1;
            gp__team_barrier(sim);
        }
        if (d > 1) {
            wave_run(sim, th, d, s + d == cx->k); /* (one thread) */
        } else {
            if (integ->pre_force) {
                const double t0 = omp_get_wtime();
                integ->pre_force(sim, th);
                th->time.integrate += omp_get_wtime() - t0;
                gp__team_barrier(sim);
                if (lead) rebuild_decide(cx, gp__max_approach(sim) > sim->p.skin);
                gp__team_barrier(sim);
                if (rebuild_team(sim, th, cx)) return;
            }
            post_force(sim, th, integ, s + 1 == cx->k); /* gp_dem_forces: the run's last step */
            gp__team_barrier(sim);
            gp__buffers_release(sim, th); /* before the next step's first barrier */
            /* the others go on to the next step's first barrier, after which they read rc */
            if (lead) cx->rc = step_end(sim);
        }
        if (lead) sim->wave_steps += d > 1 ? d : 0;
        s += d;
    }
}

/* k steps on one team. */
static int steps_run(struct gp_dem *sim, uint64_t k)
{
    int rc;
    if (!sim->resolved && (rc = gp__resolve(sim))) return rc;
    /* Inside a caller's parallel region that cannot nest another, OpenMP runs the team on the
     * calling thread alone: step on one thread then (the partition's shares of the others would
     * be left out), and on the configured count again once called outside (the same bits). */
    const int t = omp_in_parallel() && omp_get_active_level() >= omp_get_max_active_levels()
                      ? 1
                      : gp__threads_of(sim->p.nthreads);
    if (t != sim->nthreads && (rc = gp__threads_use(sim, t))) return rc;
    struct steps_ctx cx = {.k = k, .rc = GP_DEM_OK, .wave = 1};
    const double t0 = omp_get_wtime();
    gp__team_run(sim, steps_team, &cx);
    sim->wall_step += omp_get_wtime() - t0;
    return cx.rc;
}

int gp_dem_step(struct gp_dem *sim)
{
    return steps_run(sim, 1);
}

/* The steps between two callbacks run on one team (no team start per step). */
int gp_dem_run(struct gp_dem *sim, uint64_t nsteps, gp_dem_step_cb cb, uint64_t every, void *user)
{
    const uint64_t chunk = cb && every ? every : nsteps;
    for (uint64_t s = 0; s < nsteps;) {
        const uint64_t k = nsteps - s < chunk ? nsteps - s : chunk;
        int rc = steps_run(sim, k);
        if (rc) return rc;
        s += k;
        if (cb && every && s % every == 0 && (rc = cb(sim, user))) return rc;
    }
    return GP_DEM_OK;
}
