/*
 * integrate.c: the time integrators as const vtables (symplectic Euler, velocity Verlet). Each
 * pass works on one thread's particle range: it sums the per-thread pair-force buffers in fixed
 * thread order, adds wall forces and gravity, updates velocities and positions, moves driven
 * particles along their prescribed motion, and records the largest displacement since the last
 * neighbour-list rebuild.
 */
#include "dem_int.h"

/* Contact + wall force and torque on mobile particle i (gravity excluded); stored in f, t. */
static inline void total_force(struct gp_dem *sim, size_t i, double f[3], double tq[3])
{
    gp__reduce_forces(sim, i, f, tq);
    if (sim->wnear[i]) gp__walls_apply(sim, i, f, tq);
    for (int k = 0; k < 3; k++) {
        sim->f[3 * i + k] = f[k];
        sim->t[3 * i + k] = tq[k];
    }
}

static inline double disp2(const struct gp_dem *sim, size_t i)
{
    const double *x = sim->x + 3 * i, *x0 = sim->x0 + 3 * i;
    const double a = x[0] - x0[0], b = x[1] - x0[1], c = x[2] - x0[2];
    return a * a + b * b + c * c;
}

/* The two largest squared displacements since the last rebuild (their sum against the skin
 * triggers the next one). */
static inline void keep_two_largest(double d, double *dmax, double *dmax2)
{
    if (d <= *dmax2) return;
    if (d > *dmax) {
        *dmax2 = *dmax;
        *dmax = d;
    } else {
        *dmax2 = d;
    }
}

/* Kick and drift over th's particle range: v += (F/m + g) kick, w += T/I kick, x += v dt for
 * mobile particles (F, T computed now when fresh, else the stored ones of the last step), the
 * prescribed motion for driven ones; then the two largest displacements since the rebuild.
 * Symplectic Euler: fresh forces, kick = dt; velocity Verlet's first half: stored, kick = dt/2. */
static inline void kick_drift(struct gp_dem *sim, struct gp__thread *th, double kick, int fresh)
{
    const double dt = sim->p.dt, *g = sim->p.gravity;
    double dmax = 0, dmax2 = 0;
    for (size_t i = th->part_lo; i < th->part_hi; i++) {
        const uint8_t kind = sim->kind[i];
        if (kind == GP_DEM_MOBILE) {
            double fn[3], tn[3];
            if (fresh) total_force(sim, i, fn, tn);
            const double *f = fresh ? fn : sim->f + 3 * i, *tq = fresh ? tn : sim->t + 3 * i;
            const double im = sim->invm[i], iI = sim->invI[i];
            double *v = sim->v + 3 * i, *w = sim->w + 3 * i, *x = sim->x + 3 * i;
            for (int k = 0; k < 3; k++) {
                v[k] += (f[k] * im + g[k]) * kick;
                w[k] += tq[k] * iI * kick;
                x[k] += v[k] * dt;
            }
        } else if (kind == GP_DEM_DRIVEN) {
            gp__motion_move(&sim->motions[sim->motion[i]], dt, sim->x + 3 * i, sim->v + 3 * i,
                            sim->w + 3 * i);
        } else {
            continue;
        }
        keep_two_largest(disp2(sim, i), &dmax, &dmax2);
    }
    th->max_disp2 = dmax;
    th->max_disp2b = dmax2;
}

static void euler_post(struct gp_dem *sim, struct gp__thread *th)
{
    kick_drift(sim, th, sim->p.dt, 1);
}

static void verlet_pre(struct gp_dem *sim, struct gp__thread *th)
{
    kick_drift(sim, th, 0.5 * sim->p.dt, 0);
}

static void verlet_post(struct gp_dem *sim, struct gp__thread *th)
{
    const double hdt = 0.5 * sim->p.dt, *g = sim->p.gravity;
    for (size_t i = th->part_lo; i < th->part_hi; i++) {
        if (sim->kind[i] != GP_DEM_MOBILE) continue;
        double f[3], tq[3];
        total_force(sim, i, f, tq);
        const double im = sim->invm[i], iI = sim->invI[i];
        double *v = sim->v + 3 * i, *w = sim->w + 3 * i;
        for (int k = 0; k < 3; k++) {
            v[k] += (f[k] * im + g[k]) * hdt;
            w[k] += tq[k] * iI * hdt;
        }
    }
}

static const struct gp__integrator euler = {"symplectic-euler", NULL, euler_post};
static const struct gp__integrator verlet = {"velocity-verlet", verlet_pre, verlet_post};
const struct gp__integrator *const gp__integrators[2] = {&euler, &verlet};
