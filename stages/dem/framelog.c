/*
 * framelog.c: the frame log. Trajectory frames are appended to a plain binary file in the
 * task's scratch directory while the simulation runs (cheap, and truncatable to the last
 * checkpoint after a crash); h5md_write.c converts it to H5MD when the run ends. Rows are
 * particle IDs (the engine's insertion order), so a row is the same particle in every frame.
 * Periodic images are tracked per ID by dem_rows_gather from the wrapped coordinates.
 */
#include "dem_stage_int.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void dem_rows_free(struct dem_rows *r)
{
    free(r->pos);
    free(r->vel);
    free(r->img);
    free(r->frozen);
    memset(r, 0, sizeof *r);
}

static int rows_reserve(struct dem_rows *r, size_t n)
{
    if (n <= r->cap) return 0;
    size_t cap = r->cap ? r->cap : 1024;
    while (cap < n) cap *= 2;
    float *p = realloc(r->pos, cap * 3 * sizeof *p);
    if (p) r->pos = p;
    float *v = realloc(r->vel, cap * 3 * sizeof *v);
    if (v) r->vel = v;
    int32_t *im = realloc(r->img, cap * 3 * sizeof *im);
    if (im) r->img = im;
    uint8_t *fz = realloc(r->frozen, cap);
    if (fz) r->frozen = fz;
    if (!p || !v || !im || !fz) return -1;
    r->cap = cap;
    return 0;
}

int dem_rows_gather(struct dem_rows *r, const struct gp_dem *sim, size_t nrows,
                    const double box_lo[3], const double box_len[3], const int periodic[3],
                    int32_t *images_state, double *last_wrapped)
{
    if (rows_reserve(r, nrows ? nrows : 1)) return -1;
    r->n = nrows;
    memset(r->pos, 0, nrows * 3 * sizeof(float));
    memset(r->vel, 0, nrows * 3 * sizeof(float));
    memset(r->frozen, 0, nrows);
    const double *x = gp_dem_positions(sim), *v = gp_dem_velocities(sim);
    const uint32_t *ids = gp_dem_ids(sim);
    const uint8_t *kind = gp_dem_kinds(sim);
    size_t n = gp_dem_count(sim);
    for (size_t i = 0; i < n; i++) {
        uint32_t id = ids[i];
        if (id >= nrows) continue;
        for (int c = 0; c < 3; c++) {
            double w = x[3 * i + c];
            if (periodic[c] && images_state) {
                double *lw = &last_wrapped[3 * (size_t)id + c];
                if (isfinite(*lw)) {
                    double d = w - *lw;
                    if (d > 0.5 * box_len[c]) images_state[3 * (size_t)id + c]--;
                    if (d < -0.5 * box_len[c]) images_state[3 * (size_t)id + c]++;
                }
                *lw = w;
            }
            r->pos[3 * (size_t)id + c] = (float)w;
            r->vel[3 * (size_t)id + c] = (float)v[3 * i + c];
        }
        r->frozen[id] = kind[i] == GP_DEM_FROZEN;
    }
    (void)box_lo;
    for (size_t k = 0; k < 3 * nrows; k++) r->img[k] = images_state ? images_state[k] : 0;
    return 0;
}

int dem_framelog_append(FILE *f, double time, int64_t step, const struct dem_rows *r)
{
    struct dem_frame_hdr h = {time, step, (uint32_t)r->n, 0};
    size_t n = r->n;
    if (fwrite(&h, sizeof h, 1, f) != 1) return -1;
    if (n &&
        (fwrite(r->pos, sizeof(float), 3 * n, f) != 3 * n ||
         fwrite(r->vel, sizeof(float), 3 * n, f) != 3 * n ||
         fwrite(r->img, sizeof(int32_t), 3 * n, f) != 3 * n || fwrite(r->frozen, 1, n, f) != n))
        return -1;
    return 0;
}
