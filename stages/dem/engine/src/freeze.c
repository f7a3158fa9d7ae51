/*
 * freeze.c: freezing rules for deposits. Every `every` steps a free-surface height map is built on
 * lateral columns (perpendicular to "up" = -gravity); a mobile particle deeper than `depth` below
 * its column's surface that has stayed slower than v_slow for t_slow becomes GP_DEM_FROZEN (a
 * fixed obstacle that keeps its contacts); the inverse rule unfreezes frozen particles that come
 * within unfreeze_depth of the surface (e.g. when an avalanche erodes the deposit).
 */
#include "engine_int.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int gp_dem_freeze_set(struct gp_dem *sim, const struct gp_dem_freeze_rule *rule)
{
    if (rule->enabled &&
        (rule->every < 1 || !(rule->column > 0) || !(rule->depth >= 0) || !(rule->v_slow >= 0) ||
         !(rule->t_slow >= 0) || !(rule->unfreeze_depth >= 0)))
        return gp__error(sim, GP_DEM_EINVAL, "invalid freezing rule");
    double g = sqrt(sim->p.gravity[0] * sim->p.gravity[0] + sim->p.gravity[1] * sim->p.gravity[1] +
                    sim->p.gravity[2] * sim->p.gravity[2]);
    if (rule->enabled && !(g > 0)) return gp__error(sim, GP_DEM_EINVAL, "freezing needs gravity");
    sim->freeze = *rule;
    return GP_DEM_OK;
}

/* Orthonormal basis (e1, e2) of the plane perpendicular to unit vector u. */
static void basis(const double u[3], double e1[3], double e2[3])
{
    double a[3] = {1, 0, 0};
    if (fabs(u[0]) > 0.9) a[0] = 0, a[1] = 1;
    double d = a[0] * u[0] + a[1] * u[1] + a[2] * u[2], nn = 0;
    for (int k = 0; k < 3; k++) {
        e1[k] = a[k] - d * u[k];
        nn += e1[k] * e1[k];
    }
    nn = sqrt(nn);
    for (int k = 0; k < 3; k++) e1[k] /= nn;
    e2[0] = u[1] * e1[2] - u[2] * e1[1];
    e2[1] = u[2] * e1[0] - u[0] * e1[2];
    e2[2] = u[0] * e1[1] - u[1] * e1[0];
}

struct colmap {
    double e1[3], e2[3], lo1, lo2, w;
    size_t n1, n2;
};

static size_t col_of(const struct colmap *m, const double x[3])
{
    double a = x[0] * m->e1[0] + x[1] * m->e1[1] + x[2] * m->e1[2] - m->lo1;
    double b = x[0] * m->e2[0] + x[1] * m->e2[1] + x[2] * m->e2[2] - m->lo2;
    long i1 = (long)floor(a / m->w), i2 = (long)floor(b / m->w);
    i1 = i1 < 0 ? 0 : (i1 >= (long)m->n1 ? (long)m->n1 - 1 : i1);
    i2 = i2 < 0 ? 0 : (i2 >= (long)m->n2 ? (long)m->n2 - 1 : i2);
    return (size_t)i1 + m->n1 * (size_t)i2;
}

int gp__freeze_run(struct gp_dem *sim)
{
    const struct gp_dem_freeze_rule *fr = &sim->freeze;
    const double *g = sim->p.gravity;
    const double gn = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    const double up[3] = {-g[0] / gn, -g[1] / gn, -g[2] / gn};
    double e1[3], e2[3];
    basis(up, e1, e2);
    /* column grid over the projection of the box */
    double lo1 = 1e300, hi1 = -1e300, lo2 = 1e300, hi2 = -1e300;
    for (int c = 0; c < 8; c++) {
        double p[3];
        for (int k = 0; k < 3; k++) p[k] = (c >> k & 1) ? sim->p.box_hi[k] : sim->p.box_lo[k];
        double a = p[0] * e1[0] + p[1] * e1[1] + p[2] * e1[2];
        double b = p[0] * e2[0] + p[1] * e2[1] + p[2] * e2[2];
        lo1 = a < lo1 ? a : lo1;
        hi1 = a > hi1 ? a : hi1;
        lo2 = b < lo2 ? b : lo2;
        hi2 = b > hi2 ? b : hi2;
    }
    const size_t n1 = (size_t)ceil((hi1 - lo1) / fr->column) + 1;
    const size_t n2 = (size_t)ceil((hi2 - lo2) / fr->column) + 1;
    const size_t ncol = n1 * n2;
    if (ncol > sim->col_cap) {
        double *q = realloc(sim->col_h, ncol * sizeof *q);
        if (!q) return gp__error(sim, GP_DEM_ENOMEM, "cannot allocate %zu surface columns", ncol);
        sim->col_h = q;
        sim->col_cap = ncol;
    }
    for (size_t c = 0; c < ncol; c++) sim->col_h[c] = -1e300;
    const size_t n = sim->n;
    const struct colmap cm = {
        {e1[0], e1[1], e1[2]}, {e2[0], e2[1], e2[2]}, lo1, lo2, fr->column, n1, n2};
#define COL(x) col_of(&cm, x)
    for (size_t i = 0; i < n; i++) {
        if (sim->kind[i] == GP_DEM_DRIVEN) continue;
        const double *x = sim->x + 3 * i;
        double h = x[0] * up[0] + x[1] * up[1] + x[2] * up[2] + sim->rad[i];
        size_t c = COL(x);
        if (h > sim->col_h[c]) sim->col_h[c] = h;
    }
    const double dt_check = fr->every * sim->p.dt, vs2 = fr->v_slow * fr->v_slow;
    int changed = 0;
    for (size_t i = 0; i < n; i++) {
        const double *x = sim->x + 3 * i, *v = sim->v + 3 * i;
        if (sim->kind[i] == GP_DEM_DRIVEN) continue;
        double depth = sim->col_h[COL(x)] - (x[0] * up[0] + x[1] * up[1] + x[2] * up[2]);
        if (sim->kind[i] == GP_DEM_MOBILE) {
            double v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            if (depth > fr->depth && v2 < vs2)
                sim->slow[i] += dt_check;
            else
                sim->slow[i] = 0;
            if (sim->slow[i] >= fr->t_slow && depth > fr->depth) {
                sim->kind[i] = GP_DEM_FROZEN;
                for (int k = 0; k < 3; k++) sim->v[3 * i + k] = sim->w[3 * i + k] = 0.0;
                gp__set_inertia(sim, i);
                changed++;
            }
        } else if (sim->kind[i] == GP_DEM_FROZEN && fr->unfreeze_depth > 0 &&
                   depth < fr->unfreeze_depth) {
            sim->kind[i] = GP_DEM_MOBILE;
            sim->slow[i] = 0;
            for (int k = 0; k < 3; k++) sim->f[3 * i + k] = sim->t[3 * i + k] = 0.0;
            gp__set_inertia(sim, i);
            changed++;
        }
    }
#undef COL
    if (changed) sim->need_rebuild = 1;
    return changed;
}
