/*
 * framelog.c: the frame log. Trajectory frames are appended to a plain binary file in the
 * task's scratch directory while the simulation runs (cheap, and truncatable to the last
 * checkpoint after a crash); h5md_write.c converts it to H5MD when the run ends. Rows are
 * particle IDs (the engine's insertion order), so a row is the same particle in every frame.
 * Periodic images are tracked per ID by dem_rows_gather from the wrapped coordinates. A heap
 * writes sparse frames: a row archived out of the engine is fixed, so it is logged once, and the
 * mobile rows are packed on the trajectory's quantum (dem_framelog_put_component).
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
    free(r->id);
    free(r->qk);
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
    uint32_t *id = realloc(r->id, cap * sizeof *id);
    if (id) r->id = id;
    int32_t *qk = realloc(r->qk, cap * sizeof *qk);
    if (qk) r->qk = qk;
    if (!p || !v || !im || !fz || !id || !qk) return -1;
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
    struct dem_frame_hdr h = {time, step, (uint32_t)r->n, DEM_FRAME_DENSE};
    size_t n = r->n;
    if (fwrite(&h, sizeof h, 1, f) != 1) return -1;
    if (n &&
        (fwrite(r->pos, sizeof(float), 3 * n, f) != 3 * n ||
         fwrite(r->vel, sizeof(float), 3 * n, f) != 3 * n ||
         fwrite(r->img, sizeof(int32_t), 3 * n, f) != 3 * n || fwrite(r->frozen, 1, n, f) != n))
        return -1;
    return 0;
}

static int fixed_grow(struct dem_fixed *fx, size_t n)
{
    if (n <= fx->cap) return 0;
    size_t cap = fx->cap ? fx->cap : 4096;
    while (cap < n) cap *= 2;
    uint8_t *p = realloc(fx->flag, cap);
    if (!p) return -1;
    memset(p + fx->cap, 0, cap - fx->cap);
    fx->flag = p;
    fx->cap = cap;
    return 0;
}

int dem_framelog_append_sparse(FILE *f, double time, int64_t step, size_t nrows,
                               const struct gp_dem *sim, const struct dem_archive *a,
                               struct dem_fixed *fx, struct dem_rows *r)
{
    size_t n = gp_dem_count(sim), nar = a ? a->n : 0;
    if (rows_reserve(r, n + nar + 1) || fixed_grow(fx, nrows + 1)) return -1;
    struct dem_frame_hdr h = {time, step, (uint32_t)nrows, DEM_FRAME_SPARSE_Q};
    const double *x = gp_dem_positions(sim), *v = gp_dem_velocities(sim);
    const uint32_t *ids = gp_dem_ids(sim);
    const uint8_t *kind = gp_dem_kinds(sim);
    size_t na = 0, nl = 0;
    /* fixed rows first (id, position), then the mobile rows from the end of the buffers */
    for (size_t q = 0; q < nar; q++) {
        uint32_t id = a->id[q];
        if (id >= nrows || fx->flag[id]) continue;
        fx->flag[id] = 1;
        r->id[na] = id;
        for (int c = 0; c < 3; c++) r->pos[3 * na + c] = (float)a->pos[3 * q + c];
        na++;
    }
    for (size_t i = 0; i < n; i++) {
        uint32_t id = ids[i];
        if (id >= nrows || kind[i] != GP_DEM_FROZEN || fx->flag[id]) continue;
        fx->flag[id] = 1;
        r->id[na] = id;
        for (int c = 0; c < 3; c++) r->pos[3 * na + c] = (float)x[3 * i + c];
        na++;
    }
    for (size_t i = 0; i < n; i++) {
        uint32_t id = ids[i];
        if (id >= nrows || kind[i] == GP_DEM_FROZEN) continue;
        fx->flag[id] = 0;
        size_t o = na + nl++;
        r->id[o] = id;
        for (int c = 0; c < 3; c++) {
            r->pos[3 * o + c] = (float)x[3 * i + c];
            r->vel[3 * o + c] = (float)v[3 * i + c];
        }
    }
    uint32_t cnt[2] = {(uint32_t)na, (uint32_t)nl};
    if (fwrite(&h, sizeof h, 1, f) != 1 || fwrite(cnt, sizeof cnt[0], 2, f) != 2 ||
        (na && (fwrite(r->id, sizeof(uint32_t), na, f) != na ||
                fwrite(r->pos, sizeof(float), 3 * na, f) != 3 * na)) ||
        (nl && fwrite(r->id + na, sizeof(uint32_t), nl, f) != nl))
        return -1;
    for (int c = 0; c < 6; c++) {
        const float *src = (c < 3 ? r->pos + c : r->vel + c - 3) + 3 * na;
        const int digits = c < 3 ? DEM_TRAJ_POS_DIGITS : DEM_TRAJ_VEL_DIGITS;
        if (dem_framelog_put_component(f, src, 3, nl, digits, r->qk)) return -1;
    }
    return 0;
}

/* Header of a packed component (dem_framelog_put_component). */
struct qcomp {
    int32_t base;
    uint32_t width; /* 2: uint16 k - base; 4: int32 k; 0: float32 values */
};

/* The quantum index k = round(v 10^digits) as the H5MD writer computes it (h5md_write.c); 0
 * when v is not finite or |k| >= 2^22 (float32(k 10^-digits) then might not round back to k). */
static int quantum_index(float v, double s, int32_t *k)
{
    const double u = round((double)v * s);
    if (!(fabs(u) < 4194304.0)) return 0;
    *k = (int32_t)u;
    return 1;
}

int dem_framelog_put_component(FILE *f, const float *v, size_t stride, size_t n, int digits,
                               int32_t *scratch)
{
    const double s = pow(10.0, digits);
    struct qcomp h = {0, 4};
    int32_t lo = INT32_MAX, hi = INT32_MIN;
    for (size_t k = 0; k < n; k++) {
        if (!quantum_index(v[k * stride], s, &scratch[k])) {
            h.width = 0;
            break;
        }
        lo = scratch[k] < lo ? scratch[k] : lo;
        hi = scratch[k] > hi ? scratch[k] : hi;
    }
    if (h.width && n && (int64_t)hi - lo < 65536) h.width = 2, h.base = lo;
    if (fwrite(&h, sizeof h, 1, f) != 1) return -1;
    if (h.width == 4) return fwrite(scratch, sizeof *scratch, n, f) == n ? 0 : -1;
    /* width 2 and 0 pack in place, front to back: a packed value is no wider than the index it
     * replaces, so it never overwrites one not yet read (memcpy: the buffer changes type) */
    unsigned char *out = (unsigned char *)scratch;
    for (size_t k = 0; k < n; k++) {
        if (h.width == 2) {
            const uint16_t q = (uint16_t)(scratch[k] - lo);
            memcpy(out + 2 * k, &q, sizeof q);
        } else {
            memcpy(out + 4 * k, &v[k * stride], sizeof(float));
        }
    }
    const size_t bytes = n * (h.width ? 2 : 4);
    return fwrite(scratch, 1, bytes, f) == bytes ? 0 : -1;
}

/* Read a packed component's header; -1 if short or of an unknown width. */
static int qcomp_read(FILE *f, struct qcomp *h)
{
    if (fread(h, sizeof *h, 1, f) != 1) return -1;
    return h->width == 0 || h->width == 2 || h->width == 4 ? 0 : -1;
}

int dem_framelog_get_component(FILE *f, float *v, size_t stride, size_t n, int digits,
                               int32_t *scratch)
{
    struct qcomp h;
    if (qcomp_read(f, &h)) return -1;
    const size_t w = h.width ? h.width : 4;
    if (fread(scratch, w, n, f) != n) return -1;
    const double s = pow(10.0, digits);
    const unsigned char *in = (const unsigned char *)scratch;
    for (size_t k = 0; k < n; k++) {
        float *d = v + k * stride;
        if (h.width == 2) {
            uint16_t q;
            memcpy(&q, in + 2 * k, sizeof q);
            *d = (float)((double)((int64_t)h.base + q) / s);
        } else if (h.width == 4) {
            *d = (float)((double)scratch[k] / s);
        } else {
            memcpy(d, in + 4 * k, sizeof *d);
        }
    }
    return 0;
}

int dem_framelog_skip_component(FILE *f, size_t n)
{
    struct qcomp h;
    if (qcomp_read(f, &h)) return -1;
    const long bytes = (long)(n * (h.width ? h.width : 4));
    return bytes && fseek(f, bytes, SEEK_CUR) ? -1 : 0;
}

int dem_framelog_fixed_scan(FILE *f, size_t nframes, struct dem_fixed *fx)
{
    uint32_t *id = NULL;
    size_t cap = 0;
    int rc = 0;
    if (fseek(f, 0, SEEK_SET)) return -1;
    for (size_t t = 0; t < nframes && !rc; t++) {
        struct dem_frame_hdr h;
        uint32_t cnt[2];
        if (fread(&h, sizeof h, 1, f) != 1 ||
            (h.kind != DEM_FRAME_SPARSE && h.kind != DEM_FRAME_SPARSE_Q) ||
            fread(cnt, sizeof cnt[0], 2, f) != 2 || fixed_grow(fx, (size_t)h.n + 1)) {
            rc = -1;
            break;
        }
        for (int part = 0; part < 2 && !rc; part++) {
            size_t m = cnt[part];
            if (m > cap) {
                uint32_t *p = realloc(id, m * sizeof *id);
                if (!p) {
                    rc = -1;
                    break;
                }
                id = p, cap = m;
            }
            if (fread(id, sizeof *id, m, f) != m) {
                rc = -1;
                break;
            }
            for (size_t k = 0; k < m; k++) {
                if (id[k] >= h.n)
                    rc = -1;
                else
                    fx->flag[id[k]] = part == 0;
            }
            if (part == 1 && h.kind == DEM_FRAME_SPARSE_Q) {
                for (int c = 0; c < 6 && !rc; c++) rc = dem_framelog_skip_component(f, m);
                continue;
            }
            long skip = (long)(part == 0 ? 12 * m : 25 * m);
            if (!rc && skip && fseek(f, skip, SEEK_CUR)) rc = -1;
        }
    }
    free(id);
    return rc;
}
