/*
 * insert.c: regions and particle insertion: overlap-free random fill (random sequential
 * addition), rate-based feeds with species drawn by solid-volume fraction, particle diameters
 * drawn from the species' size spread, and removal of the particles in a region. Overlap checks
 * use a linked-list binning of the current positions on the engine's cell grid (periodic images
 * included); the binning buffers are reused between calls.
 */
#include "engine_int.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static double sphere_volume(double d)
{
    return M_PI / 6.0 * d * d * d;
}

static int region_check(struct gp_dem *sim, const struct gp_dem_region *r)
{
    if (r->shape != GP_DEM_REGION_BOX && r->shape != GP_DEM_REGION_CYLINDER)
        return gp__error(sim, GP_DEM_EINVAL, "unknown region shape %d", r->shape);
    for (int k = 0; k < 3; k++)
        if (!(r->hi[k] > r->lo[k])) return gp__error(sim, GP_DEM_EINVAL, "empty region");
    if (r->shape == GP_DEM_REGION_CYLINDER && (r->axis < 0 || r->axis > 2 || !(r->radius > 0)))
        return gp__error(sim, GP_DEM_EINVAL, "cylinder region needs axis 0..2 and radius > 0");
    return GP_DEM_OK;
}

/* Axis position of a cylinder region in full coordinates (axis component unused). */
static void region_center(const struct gp_dem_region *r, double c[3])
{
    int j = 0;
    for (int k = 0; k < 3; k++) c[k] = k == r->axis ? 0.0 : r->center[j++];
}

/* Does the sphere (x, rad) lie wholly inside the region? */
static int region_holds(const struct gp_dem_region *r, const double x[3], double rad)
{
    for (int k = 0; k < 3; k++)
        if (x[k] - rad < r->lo[k] || x[k] + rad > r->hi[k]) return 0;
    if (r->shape == GP_DEM_REGION_CYLINDER) {
        double c[3], d2 = 0;
        region_center(r, c);
        for (int k = 0; k < 3; k++)
            if (k != r->axis) d2 += (x[k] - c[k]) * (x[k] - c[k]);
        if (r->radius - rad < 0 || d2 > (r->radius - rad) * (r->radius - rad)) return 0;
    }
    return 1;
}

/* Does the centre x lie inside the region? */
static int region_contains(const struct gp_dem_region *r, const double x[3])
{
    return region_holds(r, x, 0.0);
}

/* Bounding box of the region. */
static void region_bbox(const struct gp_dem_region *r, double lo[3], double hi[3])
{
    for (int k = 0; k < 3; k++) {
        lo[k] = r->lo[k];
        hi[k] = r->hi[k];
    }
    if (r->shape == GP_DEM_REGION_CYLINDER) {
        double c[3];
        region_center(r, c);
        for (int k = 0; k < 3; k++) {
            if (k == r->axis) continue;
            if (c[k] - r->radius > lo[k]) lo[k] = c[k] - r->radius;
            if (c[k] + r->radius < hi[k]) hi[k] = c[k] + r->radius;
        }
    }
}

double gp__region_volume(const struct gp_dem_region *r)
{
    double lo[3], hi[3], vb = 1;
    region_bbox(r, lo, hi);
    for (int k = 0; k < 3; k++) vb *= hi[k] > lo[k] ? hi[k] - lo[k] : 0;
    if (r->shape == GP_DEM_REGION_BOX) return vb;
    /* fixed-seed Monte Carlo (does not touch the engine's RNG) */
    struct gp__rng g;
    gp__rng_seed(&g, 12345);
    const int N = 200000;
    int in = 0;
    for (int s = 0; s < N; s++) {
        double x[3];
        for (int k = 0; k < 3; k++) x[k] = lo[k] + (hi[k] - lo[k]) * gp__rng_uniform(&g);
        in += region_contains(r, x);
    }
    return vb * in / N;
}

static int mix_check(struct gp_dem *sim, const struct gp_dem_mix *m)
{
    double tot = 0;
    if (m->n < 1 || m->n > GP_DEM_MAX_SPECIES) return gp__error(sim, GP_DEM_EINVAL, "empty mix");
    for (int q = 0; q < m->n; q++) {
        if (m->species[q] < 0 || m->species[q] >= sim->nspecies)
            return gp__error(sim, GP_DEM_EINVAL, "mix names unknown species %d", m->species[q]);
        if (!(m->fraction[q] >= 0)) return gp__error(sim, GP_DEM_EINVAL, "negative fraction");
        tot += m->fraction[q];
    }
    if (!(tot > 0)) return gp__error(sim, GP_DEM_EINVAL, "mix fractions sum to zero");
    return GP_DEM_OK;
}

/* Mean particle volume of species s: pi/6 d^3 E[(1 + f u)^3] = pi/6 d^3 (1 + f^2), u uniform in
 * [-1, 1] (the size spread). */
static double species_mean_volume(const struct gp_dem *sim, int s)
{
    const double f = sim->sp_spread[s];
    return sphere_volume(sim->sp_diam[s]) * (1 + f * f);
}

/* The diameter of a new particle of species s: uniform in d (1 +- f); no draw when f = 0. */
static double draw_diameter(struct gp_dem *sim, int s)
{
    const double d = sim->sp_diam[s], f = sim->sp_spread[s];
    return f > 0 ? d * (1 + f * (2 * gp__rng_uniform(&sim->rng) - 1)) : d;
}

/* Number probability of mix entry q (volume fractions are turned into number fractions). */
static double mix_weight(const struct gp_dem *sim, const struct gp_dem_mix *m, int q)
{
    double c = m->fraction[q];
    return m->by_number ? c : c / species_mean_volume(sim, m->species[q]);
}

static int mix_draw(struct gp_dem *sim, const struct gp_dem_mix *m)
{
    double tot = 0;
    for (int q = 0; q < m->n; q++) tot += mix_weight(sim, m, q);
    double u = gp__rng_uniform(&sim->rng) * tot;
    for (int q = 0; q < m->n; q++) {
        u -= mix_weight(sim, m, q);
        if (u < 0) return m->species[q];
    }
    return m->species[m->n - 1];
}

/* Feed species choice: the mix entry with the largest solid-volume deficit (ties: first entry).
 * Keeps the fed volume fractions within one particle volume of the target at all times (a
 * random draw would carry Poisson noise of the large-particle count). Returns the entry. */
static int mix_pick_deficit(const struct gp_dem_mix *m, const double fed[])
{
    double tot = 0, ctot = 0;
    for (int q = 0; q < m->n; q++) tot += fed[q], ctot += m->fraction[q];
    int best = 0;
    double bd = -1e300;
    for (int q = 0; q < m->n; q++) {
        double d = m->fraction[q] / ctot * tot - fed[q] + 1e-30 * m->fraction[q];
        if (d > bd) bd = d, best = q;
    }
    return best;
}

static double mix_mean_volume(const struct gp_dem *sim, const struct gp_dem_mix *m)
{
    double tw = 0, tv = 0;
    for (int q = 0; q < m->n; q++) {
        double w = mix_weight(sim, m, q);
        tw += w;
        tv += w * species_mean_volume(sim, m->species[q]);
    }
    return tv / tw;
}

static void wrap_pos(const struct gp_dem *sim, const double x[3], double y[3])
{
    for (int k = 0; k < 3; k++) {
        y[k] = x[k];
        if (sim->p.periodic[k]) {
            double lo = sim->p.box_lo[k], len = sim->grid.len[k];
            y[k] -= len * floor((y[k] - lo) / len);
            if (y[k] >= sim->p.box_hi[k]) y[k] -= len;
        }
    }
}

static void bin_insert(struct gp_dem *sim, size_t i)
{
    double y[3];
    int c[3];
    wrap_pos(sim, sim->x + 3 * i, y);
    size_t lin = gp__cell_linear(sim, y, c);
    sim->ins_next[i] = sim->ins_head[lin];
    sim->ins_head[lin] = (int32_t)i;
}

/* Bin all current particles; room for `extra` more. */
static int bin_all(struct gp_dem *sim, size_t extra)
{
    if (!sim->ins_head) {
        sim->ins_head = malloc(sim->grid.ncells * sizeof(int32_t));
        if (!sim->ins_head) return gp__error(sim, GP_DEM_ENOMEM, "cannot allocate insertion bins");
    }
    size_t need = sim->n + extra;
    if (need > sim->ins_cap) {
        int32_t *q = realloc(sim->ins_next, need * sizeof(int32_t));
        if (!q) return gp__error(sim, GP_DEM_ENOMEM, "cannot allocate insertion bins");
        sim->ins_next = q;
        sim->ins_cap = need;
    }
    for (size_t c = 0; c < sim->grid.ncells; c++) sim->ins_head[c] = -1;
    for (size_t i = 0; i < sim->n; i++)
        if (sim->kind[i] != GP__KIND_DEAD) bin_insert(sim, i);
    return GP_DEM_OK;
}

static int overlaps_any(const struct gp_dem *sim, const double x[3], double r)
{
    const struct gp__grid *g = &sim->grid;
    double y[3];
    int c[3];
    wrap_pos(sim, x, y);
    gp__cell_linear(sim, y, c);
    for (int dz = -GP__REACH; dz <= GP__REACH; dz++)
        for (int dy = -GP__REACH; dy <= GP__REACH; dy++)
            for (int dx = -GP__REACH; dx <= GP__REACH; dx++) {
                int cc[3] = {c[0] + dx, c[1] + dy, c[2] + dz}, s[3] = {0, 0, 0}, skip = 0;
                for (int k = 0; k < 3; k++) {
                    if (cc[k] >= 0 && cc[k] < g->n[k]) continue;
                    if (!sim->p.periodic[k]) {
                        skip = 1;
                        break;
                    }
                    s[k] = cc[k] < 0 ? -1 : 1;
                    cc[k] -= s[k] * g->n[k];
                }
                if (skip) continue;
                size_t lin =
                    (size_t)cc[0] + (size_t)g->n[0] * ((size_t)cc[1] + (size_t)g->n[1] * cc[2]);
                for (int32_t j = sim->ins_head[lin]; j >= 0; j = sim->ins_next[j]) {
                    double yj[3], d2 = 0;
                    wrap_pos(sim, sim->x + 3 * (size_t)j, yj);
                    for (int k = 0; k < 3; k++) {
                        double d = y[k] - yj[k] - s[k] * g->len[k];
                        d2 += d * d;
                    }
                    double rs = r + sim->rad[j];
                    if (d2 < rs * rs) return 1;
                }
            }
    return 0;
}

/* Try to place one particle of species s and diameter d in region; 1 on success. */
static int place_one(struct gp_dem *sim, const struct gp_dem_region *reg, int s, double d,
                     const double v0[3], int attempts, int *rc)
{
    double lo[3], hi[3], r = 0.5 * d;
    region_bbox(reg, lo, hi);
    for (int a = 0; a < attempts; a++) {
        double x[3];
        for (int k = 0; k < 3; k++) {
            double a0 = lo[k] + r, a1 = hi[k] - r;
            x[k] = a1 > a0 ? a0 + (a1 - a0) * gp__rng_uniform(&sim->rng) : 0.5 * (lo[k] + hi[k]);
        }
        if (!region_holds(reg, x, r) || overlaps_any(sim, x, r)) continue;
        if ((*rc = gp__add_raw(sim, s, d, x, v0, GP_DEM_MOBILE, 0, NULL))) return 0;
        bin_insert(sim, sim->n - 1);
        return 1;
    }
    return 0;
}

static int ready_for_insertion(struct gp_dem *sim)
{
    if (!sim->resolved) return gp__resolve(sim);
    return GP_DEM_OK;
}

int gp_dem_fill(struct gp_dem *sim, const struct gp_dem_region *region,
                const struct gp_dem_mix *mix, size_t n, double phi, const double v0[3],
                size_t *placed)
{
    int rc;
    if (placed) *placed = 0;
    if ((rc = region_check(sim, region)) || (rc = mix_check(sim, mix))) return rc;
    if ((rc = ready_for_insertion(sim))) return rc;
    if (n == 0) {
        if (!(phi > 0 && phi < 1)) return gp__error(sim, GP_DEM_EINVAL, "fill needs n or phi");
        n = (size_t)floor(phi * gp__region_volume(region) / mix_mean_volume(sim, mix) + 0.5);
    }
    if ((rc = gp_dem_reserve(sim, sim->n + n)) || (rc = bin_all(sim, n))) return rc;
    size_t done = 0;
    int misses = 0;
    while (done < n && misses < 20) {
        int s = mix_draw(sim, mix);
        if (place_one(sim, region, s, draw_diameter(sim, s), v0, 5000, &rc)) {
            done++;
            misses = 0;
        } else {
            if (rc) return rc;
            misses++;
        }
    }
    if (placed) *placed = done;
    if (done < n)
        return gp__error(sim, GP_DEM_EPLACE, "placed %zu of %zu particles (region too full)", done,
                         n);
    return GP_DEM_OK;
}

int gp_dem_feed_add(struct gp_dem *sim, const struct gp_dem_region *region,
                    const struct gp_dem_mix *mix, double volume_rate, int every, const double v0[3],
                    size_t max_count)
{
    int rc;
    if ((rc = region_check(sim, region)) || (rc = mix_check(sim, mix))) return rc;
    if (!(volume_rate > 0) || every < 1)
        return gp__error(sim, GP_DEM_EINVAL, "feed needs volume_rate > 0 and every >= 1");
    if (sim->nfeeds >= GP_DEM_MAX_FEEDS)
        return gp__error(sim, GP_DEM_EFULL, "more than %d feeds", GP_DEM_MAX_FEEDS);
    struct gp__feed *f = &sim->feeds[sim->nfeeds];
    memset(f, 0, sizeof *f);
    f->active = 1;
    f->region = *region;
    f->mix = *mix;
    f->volume_rate = volume_rate;
    f->every = every;
    for (int k = 0; k < 3; k++) f->v0[k] = v0 ? v0[k] : 0.0;
    f->max_count = max_count;
    f->pending = -1;
    return sim->nfeeds++;
}

int gp_dem_feed_active_set(struct gp_dem *sim, int feed, int active)
{
    if (feed < 0 || feed >= sim->nfeeds) return gp__error(sim, GP_DEM_EINVAL, "no feed %d", feed);
    sim->feeds[feed].active = active != 0;
    return GP_DEM_OK;
}

int gp_dem_feed_region_set(struct gp_dem *sim, int feed, const struct gp_dem_region *region)
{
    if (feed < 0 || feed >= sim->nfeeds) return gp__error(sim, GP_DEM_EINVAL, "no feed %d", feed);
    int rc = region_check(sim, region);
    if (rc) return rc;
    sim->feeds[feed].region = *region;
    return GP_DEM_OK;
}

long gp_dem_feed_inserted(const struct gp_dem *sim, int feed)
{
    if (feed < 0 || feed >= sim->nfeeds) return -1;
    return (long)sim->feeds[feed].inserted;
}

/* Run the feeds due at this step. Returns the number inserted or a negative status. */
int gp__feeds_run(struct gp_dem *sim)
{
    int total = 0, rc = GP_DEM_OK, binned = 0;
    for (int q = 0; q < sim->nfeeds; q++) {
        struct gp__feed *f = &sim->feeds[q];
        if (!f->active || sim->step % (uint64_t)f->every != 0) continue;
        if (f->max_count && f->inserted >= f->max_count) continue;
        f->budget += f->volume_rate * f->every * sim->p.dt;
        double vmin = 1e300;
        for (int e = 0; e < f->mix.n; e++) {
            const int s = f->mix.species[e];
            double v = sphere_volume(sim->sp_diam[s] * (1 - sim->sp_spread[s]));
            if (v < vmin) vmin = v;
        }
        size_t want = (size_t)(f->budget / vmin) + 2;
        if ((rc = gp__ensure_particles(sim, sim->n + want)) ||
            (rc = gp__ensure_ids(sim, sim->next_id + want)))
            return rc;
        if (!binned) {
            if ((rc = bin_all(sim, want))) return rc;
            binned = 1;
        } else if (sim->n + want > sim->ins_cap) {
            if ((rc = bin_all(sim, want))) return rc;
        }
        for (;;) {
            if (f->max_count && f->inserted >= f->max_count) break;
            if (f->pending < 0) {
                f->pending = mix_pick_deficit(&f->mix, f->fed);
                f->pending_d = draw_diameter(sim, f->mix.species[f->pending]);
            }
            const int sp = f->mix.species[f->pending];
            double vol = sphere_volume(f->pending_d);
            if (f->budget < vol) break;
            if (!place_one(sim, &f->region, sp, f->pending_d, f->v0, 200, &rc)) {
                if (rc) return rc;
                break; /* region crowded: carry the volume over */
            }
            f->budget -= vol;
            f->fed[f->pending] += vol;
            f->pending = -1;
            f->inserted++;
            total++;
        }
    }
    return total;
}

/* Drop the c particles marked GP__KIND_DEAD: one rebuild while running, else a direct
 * compaction of the state. */
static int remove_marked(struct gp_dem *sim, long c)
{
    if (!c) return GP_DEM_OK;
    if (sim->resolved) return gp__rebuild(sim);
    struct gp__parray a[GP__PARRAYS_MAX];
    const size_t na = gp__parrays(sim, sim->nwalls, a);
    size_t o = 0;
    for (size_t i = 0; i < sim->n; i++) {
        if (sim->kind[i] == GP__KIND_DEAD) {
            sim->index_of[sim->id[i]] = -1;
            continue;
        }
        if (o != i) {
            for (size_t k = 0; k < na; k++)
                if (a[k].flags & GP__PA_STATE) {
                    char *base = *a[k].p;
                    memcpy(base + a[k].elem * o, base + a[k].elem * i, a[k].elem);
                }
            sim->index_of[sim->id[o]] = (int32_t)o;
        }
        o++;
    }
    sim->n = o;
    for (size_t i = 0; i <= o; i++) sim->nb_start[i] = 0;
    return GP_DEM_OK;
}

long gp_dem_remove_in(struct gp_dem *sim, const struct gp_dem_region *region)
{
    int rc = region_check(sim, region);
    if (rc) return rc;
    long c = 0;
    for (size_t i = 0; i < sim->n; i++) {
        if (sim->kind[i] != GP_DEM_MOBILE || !region_contains(region, sim->x + 3 * i)) continue;
        sim->kind[i] = GP__KIND_DEAD;
        c++;
    }
    rc = remove_marked(sim, c);
    return rc ? rc : c;
}

long gp_dem_remove_ids(struct gp_dem *sim, const uint32_t *ids, size_t n)
{
    for (size_t q = 0; q < n; q++) { /* all checked before anything changes */
        long i = gp_dem_index_of(sim, ids[q]);
        if (i < 0) return gp__error(sim, GP_DEM_EINVAL, "no particle with id %u", ids[q]);
        if (sim->kind[i] == GP_DEM_DRIVEN)
            return gp__error(sim, GP_DEM_EINVAL, "particle %u is driven by a motion", ids[q]);
    }
    long c = 0;
    for (size_t q = 0; q < n; q++) {
        const long i = gp_dem_index_of(sim, ids[q]);
        c += sim->kind[i] != GP__KIND_DEAD; /* an ID listed twice counts once */
        sim->kind[i] = GP__KIND_DEAD;
    }
    int rc = remove_marked(sim, c);
    return rc ? rc : c;
}
