/*
 * team.c: how the engine's threads work together: running a function on a team of
 * sim->nthreads threads (gp__team_run) and the barrier between its phases (gp__team_barrier).
 *
 * The barrier is the engine's own, not OpenMP's, because libgomp's makes a system call at every
 * barrier even when no thread sleeps, a sizeable part of a short step (docs/dem-engine.md,
 * "Threads and barriers"). It is a centralised generation-counting barrier on C11 atomics:
 * waiters spin on the generation with a pause, then yield the CPU (at once if the team has more
 * threads than the process has CPUs, so that such a team still advances). A waiter whose yields
 * have long run nothing else sleeps on the generation (a futex on Linux), woken by the last to
 * arrive, which makes the system call only when someone sleeps. A wait that long means the host
 * has stopped a partner's CPU; spinning through it would keep the host's demand up and bring
 * the next stop on sooner.
 */
#include "engine_int.h"

#include <sched.h>
#if defined(__linux__)
#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

/* Pauses before a waiter starts yielding its CPU: longer than the usual spread of the threads'
 * arrivals at a barrier, short against the cost of a yield. */
#define GP__SPINS 1024
/* Idle yields before a waiter goes to sleep: a yield is idle if it came back within
 * GP__IDLE_YIELD seconds, so no other thread ran on the CPU meanwhile. A waiter whose yields run
 * other threads (more threads than cores) keeps yielding instead: there the partner it waits for
 * is queued, not stopped, and a sleep would only add the wake-up. */
#define GP__YIELDS     800
#define GP__IDLE_YIELD 10e-6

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

/* Sleep while *w == v (or return at once); wake every sleeper on w. */
static void futex_wait(_Atomic unsigned *w, unsigned v)
{
#if defined(__linux__)
    syscall(SYS_futex, (unsigned *)w, FUTEX_WAIT_PRIVATE, v, NULL, NULL, 0);
#else
    (void)w, (void)v;
    sched_yield();
#endif
}

static void futex_wake_all(_Atomic unsigned *w)
{
#if defined(__linux__)
    syscall(SYS_futex, (unsigned *)w, FUTEX_WAKE_PRIVATE, 0x7fffffff, NULL, NULL, 0);
#else
    (void)w;
#endif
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
        atomic_store_explicit(&b->gen, g + 1, memory_order_seq_cst);
        if (atomic_load_explicit(&b->sleepers, memory_order_seq_cst)) futex_wake_all(&b->gen);
        return;
    }
    /* idle: yields that came straight back (no other thread wanted this CPU) */
    int spins = 0, idle = 0;
    while (atomic_load_explicit(&b->gen, memory_order_acquire) == g) {
        if (spins < b->spins) {
            cpu_relax();
            spins++;
        } else if (idle < GP__YIELDS) {
            const double t0 = omp_get_wtime();
            sched_yield();
            idle += omp_get_wtime() - t0 < GP__IDLE_YIELD;
        } else {
            atomic_fetch_add_explicit(&b->sleepers, 1, memory_order_seq_cst);
            futex_wait(&b->gen, g); /* returns at once if gen has moved on */
            atomic_fetch_sub_explicit(&b->sleepers, 1, memory_order_relaxed);
        }
    }
}
