/*
 * walls.c: wall geometry as const vtables (plane, analytic rotating cylinder), the per-particle
 * wall pass, rigid motions of driven particles, and the drum built of driven wall particles.
 */
#include "engine_int.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

_Static_assert(GP_DEM_MAX_WALLS <= 16, "a particle's near walls are a 16-bit mask");

static int plane_contact(const struct gp__wall *w, const double x[3], double r, double n[3],
                         double *delta, double vwall[3])
{
    double d = (x[0] - w->point[0]) * w->normal[0] + (x[1] - w->point[1]) * w->normal[1] +
               (x[2] - w->point[2]) * w->normal[2];
    if (d >= r) return 0;
    *delta = r - d;
    for (int k = 0; k < 3; k++) {
        n[k] = w->normal[k];
        vwall[k] = w->velocity[k];
    }
    return 1;
}

static void plane_move(struct gp__wall *w, double dt)
{
    for (int k = 0; k < 3; k++) w->point[k] += w->velocity[k] * dt;
}

/* Inside of a cylinder about coordinate axis a through centre c. */
static int cylinder_contact(const struct gp__wall *w, const double x[3], double r, double n[3],
                            double *delta, double vwall[3])
{
    const int a = w->axis, a1 = (a + 1) % 3, a2 = (a + 2) % 3;
    const double p1 = x[a1] - w->center[a1], p2 = x[a2] - w->center[a2];
    const double rho2 = p1 * p1 + p2 * p2, lim = w->radius - r;
    if (lim > 0 && rho2 <= lim * lim) return 0;
    const double rho = sqrt(rho2);
    if (rho == 0) return 0;
    *delta = rho + r - w->radius;
    if (*delta <= 0) return 0;
    n[a] = 0;
    n[a1] = -p1 / rho;
    n[a2] = -p2 / rho;
    /* wall velocity at the contact point R rho_hat: omega e_a x (R rho_hat) */
    const double s = w->omega * w->radius / rho;
    vwall[a] = 0;
    vwall[a1] = -s * p2;
    vwall[a2] = s * p1;
    return 1;
}

static void cylinder_move(struct gp__wall *w, double dt)
{
    (void)w;
    (void)dt; /* axisymmetric: rotation changes only the wall velocity */
}

static const struct gp__wall_type_ops plane_ops = {"plane", plane_contact, plane_move};
static const struct gp__wall_type_ops cylinder_ops = {"cylinder", cylinder_contact, cylinder_move};
const struct gp__wall_type_ops *const gp__wall_ops[2] = {&plane_ops, &cylinder_ops};

/* Add the forces of the walls mobile particle i is near (gp__walls_mark) on it to f, tq, in wall
 * order; clear the history of a contact that has ended. */
void gp__walls_apply(struct gp_dem *sim, size_t i, double f[3], double tq[3])
{
    const double *x = sim->x + 3 * i;
    const double r = sim->rad[i];
    for (unsigned m = sim->wnear[i]; m; m &= m - 1) {
        const int k = __builtin_ctz(m);
        if (k >= sim->nwalls) break;
        const struct gp__wall *w = &sim->walls[k];
        double n[3], delta, vw[3];
        if (gp__wall_ops[w->type]->contact(w, x, r, n, &delta, vw)) {
            gp__linear_model.wall(sim, i, k, n, delta, vw, w->mu, f, tq);
        } else {
            double *h = sim->whist[k] + 3 * i;
            if (h[0] != 0.0 || h[1] != 0.0 || h[2] != 0.0) h[0] = h[1] = h[2] = 0.0;
        }
    }
}

/* Mark, for each mobile particle, the walls it is within skin of (static geometry) and every
 * moving plane; clear its history with the others (it cannot touch them before the next
 * rebuild, because no particle moves more than skin between rebuilds). Called by every thread
 * of a team (gp__team_run; each marks its block). */
void gp__walls_mark(struct gp_dem *sim, const double *pos)
{
    const double skin = sim->p.skin;
    size_t lo, hi;
    gp__block(sim->n, &lo, &hi);
    for (size_t i = lo; i < hi; i++) {
        unsigned near = 0;
        for (int k = 0; k < sim->nwalls && sim->kind[i] == GP_DEM_MOBILE; k++) {
            const struct gp__wall *w = &sim->walls[k];
            double nn[3], d, vw[3];
            if ((w->type == GP__WALL_PLANE &&
                 (w->velocity[0] != 0 || w->velocity[1] != 0 || w->velocity[2] != 0)) ||
                gp__wall_ops[w->type]->contact(w, pos + 3 * i, sim->rad[i] + skin, nn, &d, vw))
                near |= 1u << k;
        }
        sim->wnear[i] = (uint16_t)near;
        for (int k = 0; k < sim->nwalls; k++)
            if (!(near >> k & 1)) memset(sim->whist[k] + 3 * i, 0, 3 * sizeof(double));
    }
}

/* Rotate a driven particle about the motion's axis by the angle whose cosine and sine are c and
 * s (omega dt, computed once per step; 1, 0 only sets the velocities) and set v = omega x r,
 * w = omega. */
void gp__motion_turn(const struct gp__motion *m, double c, double s, double x[3], double v[3],
                     double w[3])
{
    const int a = m->axis, a1 = (a + 1) % 3, a2 = (a + 2) % 3;
    const double p1 = x[a1] - m->center[a1], p2 = x[a2] - m->center[a2];
    const double q1 = c * p1 - s * p2, q2 = s * p1 + c * p2;
    x[a1] = m->center[a1] + q1;
    x[a2] = m->center[a2] + q2;
    v[a] = 0;
    v[a1] = -m->omega * q2;
    v[a2] = m->omega * q1;
    w[a] = m->omega;
    w[a1] = w[a2] = 0;
}

static int wall_push(struct gp_dem *sim, const struct gp__wall *w)
{
    if (sim->nwalls >= GP_DEM_MAX_WALLS)
        return gp__error(sim, GP_DEM_EFULL, "more than %d walls", GP_DEM_MAX_WALLS);
    int k = sim->nwalls;
    size_t cap = sim->cap ? sim->cap : 1;
    sim->whist[k] = calloc(3 * cap, sizeof(double));
    if (!sim->whist[k]) return gp__error(sim, GP_DEM_ENOMEM, "cannot allocate wall history");
    sim->walls[k] = *w;
    sim->nwalls++;
    return k;
}

int gp_dem_plane_add(struct gp_dem *sim, const double point[3], const double normal[3], double mu,
                     const double velocity[3])
{
    double nn = sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
    if (!(nn > 0) || !(mu >= 0))
        return gp__error(sim, GP_DEM_EINVAL, "plane needs a normal, mu>=0");
    struct gp__wall w;
    memset(&w, 0, sizeof w);
    w.type = GP__WALL_PLANE;
    w.mu = mu;
    for (int k = 0; k < 3; k++) {
        w.point[k] = point[k];
        w.normal[k] = normal[k] / nn;
        w.velocity[k] = velocity ? velocity[k] : 0.0;
    }
    return wall_push(sim, &w);
}

static void center3(int axis, const double center[2], double c[3])
{
    int j = 0;
    for (int k = 0; k < 3; k++) c[k] = k == axis ? 0.0 : center[j++];
}

int gp_dem_cylinder_add(struct gp_dem *sim, int axis, const double center[2], double R, double mu,
                        double omega)
{
    if (axis < 0 || axis > 2 || !(R > 0) || !(mu >= 0))
        return gp__error(sim, GP_DEM_EINVAL, "cylinder needs axis 0..2, R > 0, mu >= 0");
    struct gp__wall w;
    memset(&w, 0, sizeof w);
    w.type = GP__WALL_CYLINDER;
    w.mu = mu;
    w.axis = axis;
    center3(axis, center, w.center);
    w.radius = R;
    w.omega = omega;
    return wall_push(sim, &w);
}

long gp_dem_drum_add(struct gp_dem *sim, int axis, const double center[2], double R, int s,
                     double spacing, double lo, double hi, double omega)
{
    if (axis < 0 || axis > 2 || !(R > 0) || s < 0 || s >= sim->nspecies || !(spacing > 0) ||
        !(hi > lo))
        return gp__error(sim, GP_DEM_EINVAL, "invalid drum");
    if (sim->nmotions >= GP_DEM_MAX_MOTIONS)
        return gp__error(sim, GP_DEM_EFULL, "more than %d motions", GP_DEM_MAX_MOTIONS);
    struct gp__motion *m = &sim->motions[sim->nmotions];
    m->axis = axis;
    center3(axis, center, m->center);
    m->omega = omega;
    const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    const double rc = R + 0.5 * sim->sp_diam[s];
    const long nring = lround(2 * M_PI * rc / spacing);
    const long nax = lround((hi - lo) / spacing);
    if (nring < 3 || nax < 1) return gp__error(sim, GP_DEM_EINVAL, "drum too small for spacing");
    const double dz = (hi - lo) / (double)nax;
    long made = 0;
    for (long iz = 0; iz < nax; iz++) {
        /* stagger alternate rings by half a spacing to close the gaps */
        double off = (iz & 1) ? 0.5 : 0.0;
        for (long k = 0; k < nring; k++) {
            double th = 2 * M_PI * ((double)k + off) / (double)nring;
            double x[3];
            x[axis] = lo + ((double)iz + 0.5) * dz;
            x[a1] = m->center[a1] + rc * cos(th);
            x[a2] = m->center[a2] + rc * sin(th);
            double v[3] = {0, 0, 0};
            v[a1] = -omega * rc * sin(th);
            v[a2] = omega * rc * cos(th);
            int rc2 = gp__add_raw(sim, s, 0.0, x, v, GP_DEM_DRIVEN, sim->nmotions, NULL);
            if (rc2) return rc2;
            size_t i = sim->n - 1;
            sim->w[3 * i + axis] = omega;
            made++;
        }
    }
    sim->nmotions++;
    return made;
}

int gp_dem_rotation_set(struct gp_dem *sim, double omega)
{
    for (int k = 0; k < sim->nwalls; k++)
        if (sim->walls[k].type == GP__WALL_CYLINDER) sim->walls[k].omega = omega;
    for (int k = 0; k < sim->nmotions; k++) sim->motions[k].omega = omega;
    for (size_t i = 0; i < sim->n; i++) {
        if (sim->kind[i] != GP_DEM_DRIVEN) continue;
        /* refresh v and w for the new rate without moving */
        gp__motion_turn(&sim->motions[sim->motion[i]], 1.0, 0.0, sim->x + 3 * i, sim->v + 3 * i,
                        sim->w + 3 * i);
    }
    return GP_DEM_OK;
}
