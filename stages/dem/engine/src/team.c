/*
 * team.c: how the engine's threads work together: running a function on a team of
 * sim->nthreads threads (gp__team_run) and the barrier between its phases (gp__team_barrier).
 *
 * The barrier is the engine's own, not OpenMP's, because libgomp's makes a system call at every
 * barrier even when no thread sleeps, a sizeable part of a short step (docs/dem-engine.md,
 * "Threads and barriers"). It is a centralised generation-counting barrier on C11 atomics:
 * waiters spin on the generation with a pause (yield the CPU instead when the team has more
 * threads than the process has CPUs, so that such a team still advances) for up to
 * GP__SPIN_S, then sleep on the generation (a futex on Linux), woken by the last to arrive,
 * which makes the system call only when someone sleeps. A waiter never yields its CPU while the
 * team has a CPU per thread: a yield hands it to any other runnable process, even a nice-19
 * one, for a whole time slice. Each waiter's time in barriers is counted (th->bar_wait): the
 * steps shrink the team when the waits show that another process takes a partner's CPU
 * (step.c).
 */
#include "engine_int.h"

#include <sched.h>
#if defined(__linux__)
#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

/* Wall seconds a waiter spins before it sleeps: well beyond the spread of the threads' arrivals
 * at a barrier and a scheduler's time slice, so that a partner the scheduler took away is
 * waited for on the CPU; a longer wait is a partner whose CPU the host has stopped, and
 * spinning through it would keep the host's demand up. */
#define GP__SPIN_S 10e-3

void gp__team_run(struct gp_dem *sim, void (*fn)(struct gp_dem *, struct gp__thread *, void *),
                  void *arg)
{
    if (sim->nthreads == 1 && !omp_in_parallel()) {
        fn(sim, &sim->th[0], arg);
        return;
    }
    /* more threads than CPUs: a spinning waiter would hold the CPU the thread it waits for
     * needs, so waiters yield */
    sim->bar.yield = sim->nthreads > omp_get_num_procs();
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
    const double t0 = omp_get_wtime();
    unsigned k = 0;
    while (atomic_load_explicit(&b->gen, memory_order_acquire) == g) {
        if (b->yield)
            sched_yield();
        else
            cpu_relax();
        if ((++k & 63) == 0 && omp_get_wtime() - t0 > GP__SPIN_S) {
            atomic_fetch_add_explicit(&b->sleepers, 1, memory_order_seq_cst);
            futex_wait(&b->gen, g); /* returns at once if gen has moved on */
            atomic_fetch_sub_explicit(&b->sleepers, 1, memory_order_relaxed);
        }
    }
    sim->th[omp_get_thread_num()].bar_wait += omp_get_wtime() - t0;
}
