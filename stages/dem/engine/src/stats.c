/*
 * stats.c: diagnostics of the current state (energies, momentum, centre of mass, contact counts,
 * memory; O(N + neighbour pairs)) and the per-thread timers. Read-only.
 */
#include "engine_int.h"

#include <math.h>
#include <string.h>

void gp_dem_stats_get(const struct gp_dem *sim, struct gp_dem_stats *st)
{
    memset(st, 0, sizeof *st);
    const size_t n = sim->n;
    for (size_t i = 0; i < n; i++) {
        if (sim->kind[i] != GP_DEM_MOBILE) continue;
        const double m = 1.0 / sim->invm[i], I = 1.0 / sim->invI[i];
        const double *v = sim->v + 3 * i, *w = sim->w + 3 * i, *x = sim->x + 3 * i;
        st->kinetic += 0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        st->rotational += 0.5 * I * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
        st->mass += m;
        for (int k = 0; k < 3; k++) {
            st->momentum[k] += m * v[k];
            st->com[k] += m * x[k];
        }
    }
    if (st->mass > 0)
        for (int k = 0; k < 3; k++) st->com[k] /= st->mass;
    if (sim->resolved && !sim->need_rebuild) {
        st->neighbour_pairs = sim->nb_start[n];
        for (size_t i = 0; i < n; i++) {
            for (uint32_t k = sim->nb_start[i]; k < sim->nb_start[i + 1]; k++) {
                const uint32_t j = sim->nb_j[k];
                const double *s = sim->shift[sim->nb_img[k] & 0x7f];
                double r2 = 0;
                for (int c = 0; c < 3; c++) {
                    double d = sim->x[3 * i + c] - sim->x[3 * j + c] - s[c];
                    r2 += d * d;
                }
                const double rs = sim->rad[i] + sim->rad[j];
                if (r2 >= rs * rs) continue;
                st->pair_contacts++;
                const int mob = sim->invm[i] > 0 && sim->invm[j] > 0;
                st->mobile_pair_contacts += mob;
                const double meff = 1.0 / (sim->invm[i] + sim->invm[j]);
                const double d = rs - sqrt(r2), *h = sim->nb_hist + 3 * (size_t)k;
                st->elastic +=
                    0.5 * meff *
                    (sim->law.kn * d * d + sim->law.kt * (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]));
            }
        }
    }
    for (size_t i = 0; i < n; i++) {
        if (sim->kind[i] != GP_DEM_MOBILE) continue;
        for (int k = 0; k < sim->nwalls; k++) {
            double nn[3], d, vw[3];
            if (gp__wall_ops[sim->walls[k].type]->contact(&sim->walls[k], sim->x + 3 * i,
                                                          sim->rad[i], nn, &d, vw)) {
                st->wall_contacts++;
                const double m = 1.0 / sim->invm[i], *h = sim->whist[k] + 3 * i;
                st->elastic +=
                    0.5 * m *
                    (sim->law.kn * d * d + sim->law.kt * (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]));
            }
        }
    }
    st->rebuilds = sim->rebuilds;
    st->wall_step = sim->wall_step;
    st->wall_rebuild = sim->wall_rebuild;
    st->team_shrinks = sim->adapt.shrinks;
    st->bytes = gp__bytes(sim);
}

int gp_dem_thread_time_get(const struct gp_dem *sim, int t, struct gp_dem_thread_time *out)
{
    const int want = gp__threads_of(sim->p.nthreads); /* also while the team is shrunk */
    if (t < 0 || t >= (sim->nthreads > want ? sim->nthreads : want)) return GP_DEM_EINVAL;
    *out = sim->th[t].time;
    return GP_DEM_OK;
}
