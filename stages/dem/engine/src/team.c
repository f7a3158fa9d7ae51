/*
 * team.c: how the engine's threads work together: running a function on a team of
 * sim->nthreads threads (gp__team_run) and the barrier between its phases (gp__team_barrier).
 *
 * The barrier is written here rather than taken from OpenMP because libgomp's makes a futex
 * system call at every barrier, even when no thread sleeps: 1.2-1.6 us per barrier on the
 * benchmark VM (a team of one included), against 0.25 us for this one, and a step of the
 * 3158-particle benchmark drum takes ~120 us at two threads. It is a centralised
 * generation-counting barrier on C11 atomics: waiters spin on the generation with a pause, and
 * yield the CPU after a while (at once if the team has more threads than the process has CPUs)
 * so that a team with more threads than free cores still advances.
 */
#include "dem_int.h"

#include <sched.h>

/* Pauses before a waiter starts yielding its CPU: ~20 us (a pause takes ~20 ns and a yield
 * 1.2 us on the benchmark VM; the threads' arrivals at a barrier differ by a few us). */
#define GP__SPINS 1024

void gp__team_run(struct gp_dem *sim, void (*fn)(struct gp_dem *, struct gp__thread *, void *),
                  void *arg)
{
    if (sim->nthreads == 1 && !omp_in_parallel()) {
        fn(sim, &sim->th[0], arg);
        return;
    }
    /* more threads than CPUs: a spinning waiter would hold the CPU the thread it waits for
     * needs, so waiters yield at once */
    sim->bar.spins = sim->nthreads > omp_get_num_procs() ? 0 : GP__SPINS;
#pragma omp parallel num_threads(sim->nthreads)
    fn(sim, &sim->th[omp_get_thread_num()], arg);
}

static inline void cpu_relax(void)
{
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#elif defined(__aarch64__)
    __asm__ volatile("yield");
#endif
}

void gp__team_barrier(struct gp_dem *sim)
{
    const unsigned T = (unsigned)omp_get_num_threads();
    if (T == 1) return;
    struct gp__barrier *b = &sim->bar;
    /* the generation this barrier completes: it cannot move before every thread, this one
     * included, has arrived */
    const unsigned g = atomic_load_explicit(&b->gen, memory_order_relaxed);
    if (atomic_fetch_add_explicit(&b->arrived, 1, memory_order_acq_rel) == T - 1) {
        /* the last to arrive: reset the count, then release the others (their writes before
         * arriving are visible to it through the count, its own and theirs to all through gen) */
        atomic_store_explicit(&b->arrived, 0, memory_order_relaxed);
        atomic_store_explicit(&b->gen, g + 1, memory_order_release);
        return;
    }
    for (int spins = 0; atomic_load_explicit(&b->gen, memory_order_acquire) == g; spins++) {
        if (spins < b->spins)
            cpu_relax();
        else
            sched_yield();
    }
}
