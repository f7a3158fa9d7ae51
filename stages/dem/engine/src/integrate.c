/*
 * integrate.c: the time integrators as const vtables (symplectic Euler, velocity Verlet). Each
 * pass works on one thread's particle range in blocks of GP__IBLOCK: it sums the per-thread
 * pair-force buffers (fixed point: exact in any order) and clears them, adds wall forces and
 * gravity, updates velocities and positions, moves driven particles along their prescribed motion,
 * and records the largest displacement since the last neighbour-list rebuild.
 */
#include "engine_int.h"

#include <math.h>
#include <string.h>

/* Contact force and torque of particles [lo, hi) into f, t (gravity and walls excluded): the
 * fixed-point sum of the thread buffers that hold each particle (bit t of bufmask; exact, so the
 * order is free), converted to newtons once (the torque: the sum of F_t x n times the radius).
 * Every particle is held by the buffer of the thread whose rows it is in; a block held by one
 * buffer alone (always with one thread) converts it directly; otherwise the holding buffers are
 * summed branch-free, and a buffer that holds none of the block's particles is not read at all (its
 * lines are another thread's). The entries of the caller's own buffer (thread `me`) are cleared,
 * so that it is zero when the next pair pass starts; another thread's are only read, and that
 * thread clears them itself once the pass is over (gp__buffers_release): a line cleared here
 * would cross between the cores twice a step instead of once. */
GP__CLONES static void forces_sum_block(struct gp_dem *sim, int me, size_t lo, size_t hi,
                                        double *restrict f, double *restrict tq)
{
    const uint64_t *restrict mask = sim->bufmask + lo;
    const double uf = sim->fix.inv_f, *restrict r = sim->rad + lo;
    const size_t m = hi - lo;
    uint64_t any = 0; /* the buffers that hold a particle of the block: only they are read */
    for (size_t q = 0; q < m; q++) any |= mask[q];
    if (!(any & (any - 1))) { /* one buffer holds the whole block */
        const int t = __builtin_ctzll(any);
        uint64_t *restrict b = sim->th[t].buf + 6 * lo;
        GP__SIMD
        for (size_t q = 0; q < m; q++)
            for (int k = 0; k < 3; k++) {
                f[3 * q + k] = (double)(int64_t)b[6 * q + k] * uf;
                tq[3 * q + k] = (double)(int64_t)b[6 * q + 3 + k] * uf * r[q];
            }
        if (t == me) memset(b, 0, 6 * m * sizeof *b);
        return;
    }
    uint64_t sf[3 * GP__IBLOCK], st[3 * GP__IBLOCK];
    for (size_t q = 0; q < 3 * m; q++) sf[q] = st[q] = 0;
    for (int t = 0; t < sim->nthreads; t++) {
        if (!(any >> t & 1)) continue;
        uint64_t *restrict b = sim->th[t].buf + 6 * lo;
        GP__SIMD
        for (size_t q = 0; q < m; q++) {
            const uint64_t held = 0 - (mask[q] >> t & 1); /* all ones if held */
            for (int k = 0; k < 3; k++) {
                sf[3 * q + k] += b[6 * q + k] & held;
                st[3 * q + k] += b[6 * q + 3 + k] & held;
            }
        }
        if (t == me) memset(b, 0, 6 * m * sizeof *b); /* entries it does not hold are zero */
    }
    GP__SIMD
    for (size_t q = 0; q < m; q++)
        for (int k = 0; k < 3; k++) {
            f[3 * q + k] = (double)(int64_t)sf[3 * q + k] * uf;
            tq[3 * q + k] = (double)(int64_t)st[3 * q + k] * uf * r[q];
        }
}

/* Not cloned itself: an ifunc of an extern function would be exported from the stage library. */
void gp__forces_sum(struct gp_dem *sim, struct gp__thread *th, size_t lo, size_t hi)
{
    forces_sum_block(sim, (int)(th - sim->th), lo, hi, sim->f + 3 * lo, sim->t + 3 * lo);
}

void gp__buffers_release(struct gp_dem *sim, struct gp__thread *th)
{
    /* it holds [pair_lo, held_hi) at most (its rows' partners lie beyond them) */
    const size_t a = th->pair_lo, z = th->held_hi;
    const size_t lo_end = th->part_lo < z ? th->part_lo : z;
    const size_t hi_start = th->part_hi > a ? th->part_hi : a;
    if (a < lo_end) memset(th->buf + 6 * a, 0, 6 * (lo_end - a) * sizeof *th->buf);
    if (hi_start < z) memset(th->buf + 6 * hi_start, 0, 6 * (z - hi_start) * sizeof *th->buf);
}

static inline double disp2(const struct gp_dem *sim, size_t i)
{
    const double *x = sim->x + 3 * i, *x0 = sim->x0 + 3 * i;
    const double a = x[0] - x0[0], b = x[1] - x0[1], c = x[2] - x0[2];
    return a * a + b * b + c * c;
}

/* Integration runs over blocks of GP__IBLOCK particles: the forces of the block are summed from
 * the buffers (gp__forces_sum) and its wall particles then test their walls; a branch-free pass
 * kicks and drifts the whole block (the compiler vectorises it across particles); then the rare
 * driven particles move along their motion and the block's displacements are ranked. */

/* Kick and drift of particles [lo, hi) by the block's forces fb, torques tb (3 per particle,
 * from lo): v += (F/m + g) kick, w += T/I kick, x += v dt for mobile ones (the others are
 * selected unchanged: the same bits as the scalar form); the squared displacement since the last
 * rebuild of each mobile one into d2 (0 for the others). */
GP__CLONES static void kick_block(struct gp_dem *sim, size_t lo, size_t hi, double kick,
                                  const double *restrict fb, const double *restrict tb,
                                  double *restrict d2)
{
    const double dt = sim->p.dt, g0 = sim->p.gravity[0], g1 = sim->p.gravity[1],
                 g2 = sim->p.gravity[2];
    const uint8_t *restrict kind = sim->kind;
    const double *restrict f = fb, *restrict tq = tb, *restrict x0 = sim->x0,
                           *restrict invm = sim->invm, *restrict invI = sim->invI;
    double *restrict v = sim->v, *restrict w = sim->w, *restrict x = sim->x;
    const size_t m = hi - lo;
    GP__SIMD
    for (size_t q = 0; q < m; q++) {
        const size_t i = lo + q;
        const int mob = kind[i] == GP_DEM_MOBILE;
        const double im = invm[i], iI = invI[i];
        const double v0 = v[3 * i] + (f[3 * q] * im + g0) * kick;
        const double v1 = v[3 * i + 1] + (f[3 * q + 1] * im + g1) * kick;
        const double v2 = v[3 * i + 2] + (f[3 * q + 2] * im + g2) * kick;
        const double w0 = w[3 * i] + tq[3 * q] * iI * kick;
        const double w1 = w[3 * i + 1] + tq[3 * q + 1] * iI * kick;
        const double w2 = w[3 * i + 2] + tq[3 * q + 2] * iI * kick;
        const double x0n = x[3 * i] + v0 * dt, x1n = x[3 * i + 1] + v1 * dt,
                     x2n = x[3 * i + 2] + v2 * dt;
        v[3 * i] = mob ? v0 : v[3 * i];
        v[3 * i + 1] = mob ? v1 : v[3 * i + 1];
        v[3 * i + 2] = mob ? v2 : v[3 * i + 2];
        w[3 * i] = mob ? w0 : w[3 * i];
        w[3 * i + 1] = mob ? w1 : w[3 * i + 1];
        w[3 * i + 2] = mob ? w2 : w[3 * i + 2];
        x[3 * i] = mob ? x0n : x[3 * i];
        x[3 * i + 1] = mob ? x1n : x[3 * i + 1];
        x[3 * i + 2] = mob ? x2n : x[3 * i + 2];
        const double a = x[3 * i] - x0[3 * i], b = x[3 * i + 1] - x0[3 * i + 1],
                     c = x[3 * i + 2] - x0[3 * i + 2];
        d2[q] = mob ? a * a + b * b + c * c : 0.0;
    }
}

/* Force and torque of the particles of [lo, hi) into fb, tb (3 per particle, from lo): contact,
 * and walls for the mobile ones near a wall (listed first: a per-particle test would be a
 * mispredicted branch), gravity excluded; th's own buffer entries are cleared. */
static void forces_block(struct gp_dem *sim, struct gp__thread *th, size_t lo, size_t hi,
                         double *fb, double *tb)
{
    int nw = 0;
    uint32_t near[GP__IBLOCK];
    for (size_t i = lo; i < hi; i++) {
        near[nw] = (uint32_t)i;
        nw += sim->wnear[i] != 0; /* only mobile particles are marked */
    }
    forces_sum_block(sim, (int)(th - sim->th), lo, hi, fb, tb);
    for (int q = 0; q < nw; q++) {
        const size_t o = 3 * (near[q] - lo);
        gp__walls_apply(sim, near[q], fb + o, tb + o);
    }
}

/* Prefetch for writing the lines of particles [lo, hi) of a 3-per-particle array (their owner
 * core takes them over before the stores come; the stores then do not stall on it). On x86-64
 * that is PREFETCHW, outside the baseline instruction set the rest is compiled for (CPUs
 * without it run it as a no-op). */
#if defined(__x86_64__) && defined(__GNUC__)
#define GP__PREFETCHW __attribute__((target("prfchw"), noinline))
#else
#define GP__PREFETCHW
#endif
GP__PREFETCHW static void prefetch_write(const double *a, size_t lo, size_t hi)
{
    const uintptr_t end = (uintptr_t)(a + 3 * hi);
    for (uintptr_t p = (uintptr_t)(a + 3 * lo) & ~(uintptr_t)63; p < end; p += 64)
        __builtin_prefetch((const void *)p, 1);
}

/* The positions and velocities of the particles th integrates that another thread's pair pass
 * read (its rows and their partners): the lines are shared with that thread's core, and the
 * kick's stores would wait for each to be taken over, one after the other; prefetched for
 * writing at the start, they come together. */
static void prefetch_shared(const struct gp_dem *sim, const struct gp__thread *th)
{
    for (int t = 0; t < sim->nthreads; t++) {
        const struct gp__thread *o = &sim->th[t];
        const size_t a = o->pair_lo > th->part_lo ? o->pair_lo : th->part_lo;
        const size_t z = o->held_hi < th->part_hi ? o->held_hi : th->part_hi;
        if (o == th || a >= z) continue;
        prefetch_write(sim->x, a, z);
        prefetch_write(sim->v, a, z);
        prefetch_write(sim->w, a, z);
    }
}

/* Kick and drift over th's particle range (forces computed now when fresh, else the stored ones
 * of the last step), the prescribed motion for driven particles, then the two largest
 * displacements since the rebuild. Symplectic Euler: fresh forces, kick = dt, kept in f, t only
 * when `store` (the last step of a run: gp_dem_forces; the scheme itself never reads them back,
 * and in a large system storing 48 B a particle every step is memory traffic for nothing); velocity
 * Verlet's first half: stored, kick = dt/2. */
static inline void kick_drift(struct gp_dem *sim, struct gp__thread *th, double kick, int fresh,
                              int store)
{
    double dmax = 0, dmax2 = 0, d2[GP__IBLOCK], fs[3 * GP__IBLOCK], ts[3 * GP__IBLOCK];
    double mc[GP_DEM_MAX_MOTIONS], ms[GP_DEM_MAX_MOTIONS]; /* each motion's turn this step */
    for (int k = 0; k < sim->nmotions; k++) {
        const double a = sim->motions[k].omega * sim->p.dt;
        mc[k] = cos(a), ms[k] = sin(a);
    }
    if (sim->nthreads > 1) prefetch_shared(sim, th);
    for (size_t lo = th->part_lo; lo < th->part_hi; lo += GP__IBLOCK) {
        const size_t hi = gp__iblock_end(lo, th->part_hi);
        double *fb = sim->f + 3 * lo, *tb = sim->t + 3 * lo;
        if (fresh && !store) fb = fs, tb = ts;
        if (fresh) forces_block(sim, th, lo, hi, fb, tb);
        kick_block(sim, lo, hi, kick, fb, tb, d2);
        for (size_t i = lo; i < hi; i++) {
            if (sim->kind[i] == GP_DEM_DRIVEN) {
                const int k = sim->motion[i];
                gp__motion_turn(&sim->motions[k], mc[k], ms[k], sim->x + 3 * i, sim->v + 3 * i,
                                sim->w + 3 * i);
                d2[i - lo] = disp2(sim, i);
            }
            gp__keep_two_largest(d2[i - lo], &dmax, &dmax2);
        }
    }
    th->max_disp2 = dmax;
    th->max_disp2b = dmax2;
}

static void euler_post(struct gp_dem *sim, struct gp__thread *th, int store)
{
    kick_drift(sim, th, sim->p.dt, 1, store);
}

static void verlet_pre(struct gp_dem *sim, struct gp__thread *th)
{
    kick_drift(sim, th, 0.5 * sim->p.dt, 0, 1);
}

/* The forces are always stored: the next step's first half kicks with them. */
static void verlet_post(struct gp_dem *sim, struct gp__thread *th, int store)
{
    (void)store;
    const double hdt = 0.5 * sim->p.dt, *g = sim->p.gravity;
    for (size_t lo = th->part_lo; lo < th->part_hi; lo += GP__IBLOCK) {
        const size_t hi = gp__iblock_end(lo, th->part_hi);
        forces_block(sim, th, lo, hi, sim->f + 3 * lo, sim->t + 3 * lo);
        for (size_t i = lo; i < hi; i++) {
            if (sim->kind[i] != GP_DEM_MOBILE) continue;
            const double im = sim->invm[i], iI = sim->invI[i], *f = sim->f + 3 * i,
                         *tq = sim->t + 3 * i;
            double *v = sim->v + 3 * i, *w = sim->w + 3 * i;
            for (int k = 0; k < 3; k++) {
                v[k] += (f[k] * im + g[k]) * hdt;
                w[k] += tq[k] * iI * hdt;
            }
        }
    }
}

static const struct gp__integrator euler = {"symplectic-euler", NULL, euler_post};
static const struct gp__integrator verlet = {"velocity-verlet", verlet_pre, verlet_post};
const struct gp__integrator *const gp__integrators[2] = {&euler, &verlet};
