/*
 * step.c: the time-step loop: [rebuild if pending or displacement-triggered] -> integrator
 * pre-force pass (-> displacement-triggered rebuild; velocity Verlet) -> pair forces into
 * per-thread buffers -> barrier -> integrator post-force pass (buffers summed in fixed point,
 * exactly, so results are bitwise the same for any thread count) -> wall motion, feeds, freezing.
 * The steps of a gp_dem_run between two callbacks run on one team of threads.
 */
#include "engine_int.h"

#include <math.h>
#include <omp.h>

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

void gp__max_disp2(const struct gp_dem *sim, double d[2])
{
    d[0] = d[1] = 0;
    for (int t = 0; t < sim->nthreads; t++) {
        gp__keep_two_largest(sim->th[t].max_disp2, &d[0], &d[1]);
        gp__keep_two_largest(sim->th[t].max_disp2b, &d[0], &d[1]);
    }
}

/* How far two particles may have closed on each other: the sum of the two displacements. */
double gp__max_approach(const struct gp_dem *sim)
{
    double d[2];
    gp__max_disp2(sim, d);
    return sqrt(d[0]) + sqrt(d[1]);
}

/* Steps run on one team (gp__team_run): every thread goes through the same sequence of phases
 * and barriers; the serial parts (decisions, the rebuild's start and end, the end of a step) run
 * on the team's lead thread, and their outcome is read by all after the next barrier. */
struct steps_ctx {
    uint64_t k; /* steps to run */
    int ends;   /* the last of them ends the caller's run (its forces are stored) */
    int rc;     /* the first error (set by the lead thread) */
    int rebuild;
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

/* The end of a step (lead thread): walls move, feeds insert, freezing rules apply. */
static int step_end(struct gp_dem *sim)
{
    int rc;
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

static void steps_team(struct gp_dem *sim, struct gp__thread *th, void *arg)
{
    struct steps_ctx *cx = arg;
    const struct gp__integrator *integ = gp__integrators[sim->p.integrator];
    const int lead = gp__team_lead();
    for (uint64_t s = 0; s < cx->k; s++) {
        /* Rebuild when insertion, freezing or removal changed the particles, or when two
         * particles may have closed the skin: the sum of the two largest displacements since the
         * last build exceeds it (exact, and less often than 2 max > skin); an integrator that
         * moves particles before the forces is checked after that pass instead. */
        if (lead)
            rebuild_decide(cx, sim->need_rebuild ||
                                   (!integ->pre_force && gp__max_approach(sim) > sim->p.skin));
        gp__team_barrier(sim);
        if (rebuild_team(sim, th, cx)) return;
        if (!sim->primed) { /* first step: velocity Verlet starts from the current forces */
            if (sim->p.integrator == GP_DEM_VELOCITY_VERLET) forces_only(sim, th);
            gp__team_barrier(sim);
            if (lead) sim->primed = 1;
            gp__team_barrier(sim);
        }
        if (integ->pre_force) {
            const double t0 = omp_get_wtime();
            integ->pre_force(sim, th);
            th->time.integrate += omp_get_wtime() - t0;
            gp__team_barrier(sim);
            if (lead) rebuild_decide(cx, gp__max_approach(sim) > sim->p.skin);
            gp__team_barrier(sim);
            if (rebuild_team(sim, th, cx)) return;
        }
        post_force(sim, th, integ, cx->ends && s + 1 == cx->k); /* gp_dem_forces: the last */
        gp__team_barrier(sim);
        gp__buffers_release(sim, th); /* before the next step's first barrier */
        /* the others go on to the next step's first barrier, after which they read rc */
        if (lead) cx->rc = step_end(sim);
    }
}

/* The team's size against other load. A team of T threads on T CPUs that another runnable
 * process shares advances only while all of its threads run at once: beside one busy process on
 * two CPUs a team of two keeps a small part of its rate, while one thread keeps nearly all of its
 * own. The barrier waits tell (a waiter spins while its partner is off its CPU): over windows of
 * GP__ADAPT_WINDOW seconds per thread, a team whose threads spent more than GP__ADAPT_WAIT of
 * their time waiting steps on one thread for a while (0.5 s, doubling up to 8 s while retries
 * wait as much), then tries the full team again. Alone on its CPUs, or
 * beside a nice-19 process, a team waits far less than that (load imbalance), beside a nice-0
 * one far more. Results do not depend on the thread count (Determinism in
 * docs/dem-engine.md), so the size may follow timing. */
#define GP__ADAPT_WINDOW 0.05
#define GP__ADAPT_WAIT   0.4

/* The team size for the next run of steps: the configured t, or 1 while a shrink lasts. */
static int adapt_size(struct gp_dem *sim, int t)
{
    struct gp__adapt *a = &sim->adapt;
    if (t == 1 || a->retry_at == 0) return t;
    if (omp_get_wtime() < a->retry_at) return 1;
    a->retry_at = 0;
    a->wait = a->span = 0;
    return t;
}

/* After a run of steps that took `wall` seconds on the team (barrier waits bar_wait - w0[t]). */
static void adapt_after(struct gp_dem *sim, double wall, const double *w0)
{
    struct gp__adapt *a = &sim->adapt;
    const int T = sim->nthreads;
    if (T == 1) return;
    for (int t = 0; t < T; t++) a->wait += sim->th[t].bar_wait - w0[t];
    a->span += T * wall;
    if (a->span < GP__ADAPT_WINDOW * T) return;
    const int waited = a->wait > GP__ADAPT_WAIT * a->span;
    a->wait = a->span = 0;
    if (!waited) {
        a->backoff = 0;
        return;
    }
    a->backoff = a->backoff == 0 ? 0.5 : (a->backoff < 8 ? 2 * a->backoff : 8);
    a->retry_at = omp_get_wtime() + a->backoff;
    a->shrinks++;
}

/* k steps on one team of t threads; the last ends the caller's run when `ends`. */
static int team_steps(struct gp_dem *sim, int t, uint64_t k, int ends)
{
    int rc;
    if (t != sim->nthreads && (rc = gp__threads_use(sim, t, 0))) return rc;
    struct steps_ctx cx = {.k = k, .ends = ends, .rc = GP_DEM_OK};
    double w0[64];
    for (int q = 0; q < sim->nthreads; q++) w0[q] = sim->th[q].bar_wait;
    const double t0 = omp_get_wtime();
    gp__team_run(sim, steps_team, &cx);
    const double wall = omp_get_wtime() - t0;
    sim->wall_step += wall;
    adapt_after(sim, wall, w0);
    /* the next team runs about a quarter of a window, so that the team's size follows the load
     * whatever the caller's blocks */
    const double per_step = wall / (double)k;
    sim->adapt.chunk = per_step > 0 ? (uint64_t)(0.25 * GP__ADAPT_WINDOW / per_step) + 1 : k;
    return cx.rc;
}

/* k steps, on teams of the configured size or of one thread (adapt_size). */
static int steps_run(struct gp_dem *sim, uint64_t k)
{
    int rc;
    if (!sim->resolved && (rc = gp__resolve(sim))) return rc;
    /* Inside a caller's parallel region that cannot nest another, OpenMP runs the team on the
     * calling thread alone: step on one thread then (the partition's shares of the others would
     * be left out), and on the configured count again once called outside (the same bits). */
    const int nested = omp_in_parallel() && omp_get_active_level() >= omp_get_max_active_levels();
    const int want = gp__threads_of(sim->p.nthreads);
    for (uint64_t s = 0; s < k;) {
        const int t = nested ? 1 : adapt_size(sim, want);
        uint64_t m = k - s;
        if (want > 1 && !nested && sim->adapt.chunk && m > sim->adapt.chunk) m = sim->adapt.chunk;
        if ((rc = team_steps(sim, t, m, s + m == k))) return rc;
        s += m;
    }
    return GP_DEM_OK;
}

int gp_dem_step(struct gp_dem *sim)
{
    return steps_run(sim, 1);
}

/* The steps between two callbacks run on teams of about a quarter of an adaptation window each
 * (steps_run; no team start per step). */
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
