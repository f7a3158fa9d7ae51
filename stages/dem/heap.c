/*
 * heap.c: the `dem.heap` stage (docs/science.md §4). A quasi-2D bounded heap: width W, feed zone
 * 0 <= x <= W_f at the left, thickness T between frictional front and back walls (y = 0, T),
 * a bottom wall through (W, 0) inclined at beta rising towards the feed zone, a vertical
 * endwall at x = W (and one at x = 0). Particles are fed over the feed zone at the 2D bulk
 * rate q (solid volume rate feed_phi q T, species by volume at the table's c_l) from boxes
 * over columns of the feed zone that follow the surface below them (heap_feed_follow), so a
 * particle falls a few d_l and lands gently. Particles
 * deep below the free surface and at rest are frozen (engine freezing rule), so the cost per
 * simulated second follows the flowing layer. The free surface is sampled at every frame.
 * Outputs: `trajectory` (H5MD with /observables/free_surface), `deposit`, metrics.
 */
#include "dem_common.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <time.h>

#define MAX_FEED_COLS 16 /* GP_DEM_MAX_FEEDS */

struct heap_cfg {
    double W, W_f, T, beta_deg, q, feed_phi, duration;
    double feed_gap, feed_v;
    double freeze_depth, freeze_v, freeze_t, archive_depth;
    double station_dx;
    int64_t feed_every;
    struct dem_numerics num;
};

/* Arrival of fed particles on the surface (metrics impact_*, bounced): a particle is falling
 * from its insertion until its vertical velocity first gains more than half of what free fall
 * would give over a hook interval; its speed at the interval before is its impact speed. */
struct heap_impact {
    size_t cap, seen;  /* per-ID state for IDs < cap; IDs < seen have been seen */
    float *vz, *speed; /* at the last hook */
    float *z0;         /* centre height when first seen */
    float *t0;         /* time when first seen */
    uint8_t *state;    /* 0 falling, 1 landed, 2 landed and counted as bounced; bit 4: resumed */
    double n, sum_v, max_v, max_fall, sum_fall, bounced;
};

struct heap {
    const struct gp_host_api *api;
    struct gp_task *task;
    const struct heap_cfg *cfg;
    struct dem_species sp;
    struct dem_loop L;
    struct dem_surface_hist fs;
    struct dem_archive ar;
    double beta, z_top, feed_gap, feed_thick;
    int nfeed; /* feed columns of equal width over 0 <= x <= W_f; feed k is engine feed k */
    struct heap_impact imp;
    int resumed;         /* 1 until the first hook after a resume */
    int64_t deep_frozen; /* mobile particles frozen under the archive depth (heap_archive) */
    /* cost bookkeeping for the benchmark: wall/simulated time in two windows */
    double win_wall[2], win_cpu[2], win_n[2], win_mob[2];
    int64_t win_steps[2];
    double last_wall, last_cpu;
};

#define OFF(f) offsetof(struct heap_cfg, f)
static const struct gp_param_spec heap_params[] = {
    {.name = "W",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.5",
     .max = 10,
     .unit = "m",
     .offset = OFF(W),
     .description = "width of the heap: feed-zone wall (x = 0) to the endwall (x = W)"},
    {.name = "W_f",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.033",
     .max = 10,
     .unit = "m",
     .offset = OFF(W_f),
     .description = "width of the feed zone at the left"},
    {.name = "T",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.012",
     .max = 1,
     .unit = "m",
     .offset = OFF(T),
     .description = "thickness between the front and back walls (not given in the paper; the "
                    "paper preset's 2 cm gives its heap's surface angle, docs/dem-stages.md)"},
    {.name = "beta",
     .type = GP_PARAM_DOUBLE,
     .default_value = "28",
     .max = 60,
     .unit = "deg",
     .offset = OFF(beta_deg),
     .description = "inclination of the bottom wall"},
    {.name = "q",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "2e-3",
     .max = 1,
     .unit = "m2 s-1",
     .offset = OFF(q),
     .description = "2D bulk feed rate Q/T (the surface rises at q/W)"},
    {.name = "feed_phi",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.6",
     .max = 0.74,
     .unit = "1",
     .offset = OFF(feed_phi),
     .description = "solid fraction of the deposit: solid feed rate = feed_phi q T"},
    {.name = "duration",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "60",
     .max = 1e5,
     .unit = "s",
     .offset = OFF(duration),
     .description = "simulated feeding time"},
    {.name = "feed_gap",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0",
     .max = 1,
     .unit = "m",
     .offset = OFF(feed_gap),
     .description = "gap between the surface below a feed column and its insertion box (0: d_l)"},
    {.name = "feed_v",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.15",
     .max = 10,
     .unit = "m s-1",
     .offset = OFF(feed_v),
     .description = "downward speed of inserted particles"},
    {.name = "freeze_depth",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0.03",
     .max = 10,
     .unit = "m",
     .offset = OFF(freeze_depth),
     .description = "freeze particles deeper than this below the free surface (0: never freeze)"},
    {.name = "freeze_v",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.005",
     .max = 10,
     .unit = "m s-1",
     .offset = OFF(freeze_v),
     .description = "... whose speed stays below this ..."},
    {.name = "freeze_t",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0.1",
     .max = 100,
     .unit = "s",
     .offset = OFF(freeze_t),
     .description = "... for this long"},
    {.name = "archive_depth",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0",
     .max = 10,
     .unit = "m",
     .offset = OFF(archive_depth),
     .description = "frozen particles deeper than this leave the engine for a fixed archive (0: "
                    "freeze_depth + 2 d_l; none without freezing)"},
    {.name = "station_dx",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0",
     .max = 1,
     .unit = "m",
     .offset = OFF(station_dx),
     .description = "width of the free-surface stations (0: 2 d_l)"},
    {.name = "feed_every",
     .type = GP_PARAM_INT,
     .default_value = "400",
     .min = 1,
     .max = 1e6,
     .unit = "1",
     .offset = OFF(feed_every),
     .description = "steps between feed insertions and freezing checks (each forces a "
                    "neighbour-list rebuild)"},
    DEM_NUMERICS_PARAMS(heap_cfg, "0.05"),
    {0},
};

static const char *const heap_paper[] = {"W=0.5",        "W_f=0.033",   "T=0.02",
                                         "q=2e-3",       "duration=60", "freeze_depth=0.03",
                                         "frame_dt=0.1", NULL};
static const char *const heap_quick[] = {"W=0.08",        "W_f=0.012",  "T=0.0075",
                                         "q=3.2e-4",      "duration=8", "freeze_depth=0.012",
                                         "frame_dt=0.05", NULL};
static const struct gp_preset heap_presets[] = {
    {"paper", "the paper's heap: W = 50 cm, W_f = 3.3 cm, q = 20 cm2/s, T = 2 cm, 60 s",
     heap_paper},
    {"quick", "W = 8 cm, W_f = 1.2 cm, T = 7.5 mm, q = 3.2 cm2/s (v_r as the paper), 8 s",
     heap_quick},
    {0},
};

static const struct gp_port_spec heap_ports[] = {
    {"species", GP_PORT_IN, 0, "species", "json", "species table (c_l = feed concentration)"},
    {"trajectory", GP_PORT_OUT, 0, "trajectory", "h5",
     "H5MD trajectory (frozen flag per row) and the free-surface history"},
    {"deposit", GP_PORT_OUT, 0, "deposit", "h5", "final positions and species of every particle"},
    {0},
};

static int heap_check(const void *cfgp, char *msg, size_t n)
{
    const struct heap_cfg *c = cfgp;
    if (c->W_f >= 0.5 * c->W) {
        snprintf(msg, n, "W_f (%g m) must be below W/2 (W = %g m)", c->W_f, c->W);
        return GP_EINVAL;
    }
    return GP_OK;
}

static int heap_create(const struct gp_host_api *api, struct gp_task *task, const void *cfg,
                       void **state)
{
    struct heap *h = api->calloc(task, 1, sizeof *h);
    if (!h) return api->error(task, GP_ENOMEM, "cannot allocate the heap state");
    h->api = api, h->task = task, h->cfg = cfg;
    char err[1200];
    if (dem_species_read(api->input_path(task, "species", 0), &h->sp, err, sizeof err)) {
        api->free(task, h);
        return api->error(task, GP_EFORMAT, "%s", err);
    }
    *state = h;
    return GP_OK;
}

static void impact_free(struct heap_impact *m)
{
    free(m->vz), free(m->speed), free(m->z0), free(m->t0), free(m->state);
}

static void heap_destroy(void *state)
{
    struct heap *h = state;
    dem_loop_release(&h->L);
    dem_surface_free(&h->fs);
    dem_archive_free(&h->ar);
    impact_free(&h->imp);
    h->api->free(h->task, h);
}

static double solid_rate(const struct heap_cfg *c)
{
    return c->feed_phi * c->q * c->T;
}

/* Geometry shared by a fresh start and a resume. */
static void heap_geometry(struct heap *h)
{
    const struct heap_cfg *c = h->cfg;
    h->beta = c->beta_deg * M_PI / 180;
    double z_b0 = c->W * tan(h->beta), rise = 1.5 * c->q / c->W * c->duration + 0.1 * z_b0;
    h->feed_gap = c->feed_gap > 0 ? c->feed_gap : h->sp.d[0];
    h->feed_thick = 2 * h->sp.d[0];
    /* feed columns about 2 d_l wide (at least 1.2 d_l, so a large particle fits with room) */
    int nc = (int)ceil(c->W_f / (2 * h->sp.d[0]) - 1e-9), nmax = (int)(c->W_f / (1.2 * h->sp.d[0]));
    nc = nc > nmax ? nmax : nc;
    h->nfeed = nc < 1 ? 1 : nc > MAX_FEED_COLS ? MAX_FEED_COLS : nc;
    h->z_top = z_b0 + c->feed_gap + rise + 4 * h->sp.d[0] + 0.02;
}

/* Move each feed column's box to feed_gap above the highest particle top (z + r) with its
 * centre over the column, or the bottom wall's highest point there. Particles falling from a
 * feed (moving down faster than feed_v / 2) are not the surface. */
static int heap_feed_follow(struct heap *h, struct gp_dem *sim)
{
    const struct heap_cfg *c = h->cfg;
    int nc = h->nfeed;
    double w = c->W_f / nc, top[MAX_FEED_COLS], vcut = -0.5 * c->feed_v;
    for (int k = 0; k < nc; k++) top[k] = (c->W - k * w) * tan(h->beta);
    const double *x = gp_dem_positions(sim), *v = gp_dem_velocities(sim), *r = gp_dem_radii(sim);
    for (size_t i = 0, n = gp_dem_count(sim); i < n; i++) {
        double px = x[3 * i];
        if (px < 0 || px >= c->W_f || v[3 * i + 2] < vcut) continue;
        int k = (int)(px / w);
        k = k >= nc ? nc - 1 : k;
        if (x[3 * i + 2] + r[i] > top[k]) top[k] = x[3 * i + 2] + r[i];
    }
    for (int k = 0; k < nc; k++) {
        double hi = fmin(top[k] + h->feed_gap + h->feed_thick, h->z_top - 0.5 * h->sp.d[0]);
        struct gp_dem_region reg = {GP_DEM_REGION_BOX,
                                    {k * w, 0, hi - h->feed_thick},
                                    {(k + 1) * w, c->T, hi},
                                    0,
                                    {0, 0},
                                    0};
        if (gp_dem_feed_region_set(sim, k, &reg) < 0)
            return h->api->error(h->task, GP_EINTERNAL, "cannot move feed %d: %s", k,
                                 gp_dem_errmsg(sim));
    }
    return GP_OK;
}

static int impact_grow(struct heap_impact *m, size_t n)
{
    if (n <= m->cap) return 0;
    size_t cap = m->cap ? m->cap : 4096;
    while (cap < n) cap *= 2;
    float **f[4] = {&m->vz, &m->speed, &m->z0, &m->t0};
    for (int k = 0; k < 4; k++) {
        float *p = realloc(*f[k], cap * sizeof *p);
        if (!p) return -1;
        *f[k] = p;
    }
    uint8_t *s = realloc(m->state, cap);
    if (!s) return -1;
    m->state = s;
    m->cap = cap;
    return 0;
}

/* Per hook: follow each fed particle from when it is first seen until it lands (impact speed
 * and fall height), and count those found more than d_l above the surface downstream of
 * W_f + 3 d_l within 0.2 s of their insertion (bounced). After a resume the particles that
 * exist are not followed. The sums are kept in the checkpoint state (aux). */
static int heap_impact_track(struct heap *h, struct dem_loop *L, double t, int resumed)
{
    struct heap_impact *m = &h->imp;
    const struct heap_cfg *c = h->cfg;
    struct gp_dem *sim = L->sim;
    size_t nrows = gp_dem_count(sim) + h->ar.n;
    if (impact_grow(m, nrows + 1)) return -1;
    const double *x = gp_dem_positions(sim), *v = gp_dem_velocities(sim);
    const uint32_t *ids = gp_dem_ids(sim);
    double dth = (double)L->every * c->num.dt, g = 9.81, dl = h->sp.d[0];
    const double *row = h->fs.n ? h->fs.height + (h->fs.n - 1) * h->fs.k : NULL;
    double sdx = c->W / (double)h->fs.k;
    for (size_t i = 0, n = gp_dem_count(sim); i < n; i++) {
        uint32_t id = ids[i];
        const double *xi = x + 3 * i, *vi = v + 3 * i;
        float sp = (float)sqrt(vi[0] * vi[0] + vi[1] * vi[1] + vi[2] * vi[2]);
        if (id >= m->seen) {
            m->state[id] = resumed ? 16 : 0;
            m->vz[id] = (float)vi[2], m->speed[id] = sp, m->z0[id] = (float)xi[2];
            m->t0[id] = (float)t;
            continue;
        }
        uint8_t *st = &m->state[id];
        if (*st & 16) continue;
        if (*st == 0) {
            if (vi[2] - m->vz[id] > -0.5 * g * dth) {
                double fall = m->z0[id] - xi[2];
                m->n += 1, m->sum_v += m->speed[id], m->sum_fall += fall;
                m->max_v = fmax(m->max_v, m->speed[id]), m->max_fall = fmax(m->max_fall, fall);
                *st = 1;
            } else {
                m->vz[id] = (float)vi[2], m->speed[id] = sp;
            }
        }
        if (*st != 2 && row && t - m->t0[id] <= 0.2 && xi[0] > c->W_f + 3 * dl) {
            long col = (long)(xi[0] / sdx);
            if (col >= 0 && col < (long)h->fs.k && isfinite(row[col]) && xi[2] > row[col] + dl)
                *st = 2, m->bounced += 1;
        }
    }
    if (nrows > m->seen) m->seen = nrows;
    double acc[6] = {m->n, m->sum_v, m->max_v, m->max_fall, m->sum_fall, m->bounced};
    memcpy(L->st.aux, acc, sizeof acc);
    return 0;
}

static int heap_build(struct heap *h)
{
    const struct heap_cfg *c = h->cfg;
    const struct gp_host_api *api = h->api;
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    dem_numerics_apply(&c->num, &p);
    p.box_lo[0] = 0, p.box_hi[0] = c->W;
    p.box_lo[1] = 0, p.box_hi[1] = c->T;
    p.box_lo[2] = -0.01, p.box_hi[2] = h->z_top;
    p.nthreads = api->threads(h->task);
    p.seed = api->seed(h->task);
    int status = 0;
    struct gp_dem *sim = gp_dem_create(&p, &status);
    if (!sim)
        return api->error(h->task, GP_EINVAL, "cannot create the DEM simulation: %s",
                          gp_dem_strerror(status));
    h->L.sim = sim;
    int sl = dem_species_add(sim, &h->sp), ss = sl + 1; /* with their size spreads */
    if (sl < 0) return api->error(h->task, GP_EINVAL, "cannot add species: %s", gp_dem_errmsg(sim));
    double mw = c->num.mu_wall;
    double pb[3] = {c->W, 0, 0}, nb[3] = {sin(h->beta), 0, cos(h->beta)};
    double pe[3] = {c->W, 0, 0}, ne[3] = {-1, 0, 0}, p0[3] = {0, 0, 0}, n0[3] = {1, 0, 0};
    double pf[3] = {0, 0, 0}, nf[3] = {0, 1, 0}, pk[3] = {0, c->T, 0}, nk[3] = {0, -1, 0};
    if (gp_dem_plane_add(sim, pb, nb, mw, NULL) < 0 ||
        gp_dem_plane_add(sim, pe, ne, mw, NULL) < 0 ||
        gp_dem_plane_add(sim, p0, n0, mw, NULL) < 0 ||
        gp_dem_plane_add(sim, pf, nf, mw, NULL) < 0 || gp_dem_plane_add(sim, pk, nk, mw, NULL) < 0)
        return api->error(h->task, GP_EINVAL, "cannot add the walls: %s", gp_dem_errmsg(sim));
    double vp = M_PI / 6 * (h->sp.c_l * pow(h->sp.d[0], 3) + (1 - h->sp.c_l) * pow(h->sp.d[1], 3));
    double nexp = solid_rate(c) * c->duration / vp;
    gp_dem_reserve(sim, (size_t)(1.1 * nexp) + 1000);
    struct gp_dem_mix mix = {2, {sl, ss}, {h->sp.c_l, 1 - h->sp.c_l}, 0};
    double v0[3] = {0, 0, -c->feed_v};
    for (int k = 0; k < h->nfeed; k++) {
        /* placed by heap_feed_follow before the first insertion */
        struct gp_dem_region reg = {GP_DEM_REGION_BOX, {0, 0, 0}, {c->W_f, c->T, 1}, 0, {0, 0}, 0};
        int f =
            gp_dem_feed_add(sim, &reg, &mix, solid_rate(c) / h->nfeed, (int)c->feed_every, v0, 0);
        if (f != k)
            return api->error(h->task, GP_EINVAL, "cannot add feed %d: %s", k, gp_dem_errmsg(sim));
    }
    int rc = heap_feed_follow(h, sim);
    if (rc != GP_OK) return rc;
    if (c->freeze_depth > 0) {
        struct gp_dem_freeze_rule fr = {
            1, (int)c->feed_every, 2 * h->sp.d[0], c->freeze_depth, c->freeze_v, c->freeze_t, 0};
        if (gp_dem_freeze_set(sim, &fr) < 0)
            return api->error(h->task, GP_EINVAL, "cannot set the freezing rule: %s",
                              gp_dem_errmsg(sim));
    }
    return GP_OK;
}

/* Archive depth: the parameter, or freeze_depth + 2 d_l: frozen particles never move, so a
 * frozen layer two large diameters thick is a fixed floor for anything mobile above it. */
static double heap_archive_depth(const struct heap *h)
{
    const struct heap_cfg *c = h->cfg;
    return c->archive_depth > 0 ? c->archive_depth : c->freeze_depth + 2 * h->sp.d[0];
}

/* The station column of a particle at x deeper than depth below its station's surface, or -1. */
static long heap_archive_col(const double x[3], const double *row, size_t k, double dx,
                             double depth)
{
    long col = (long)floor(x[0] / dx);
    if (col < 0 || col >= (long)k || !isfinite(row[col]) || x[2] >= row[col] - depth) return -1;
    return col;
}

/* Move frozen particles deeper than archive_depth below their station's surface out of the
 * engine (they are fixed obstacles under a frozen layer no mobile particle reaches; keeping
 * them costs neighbour-list work every rebuild). The archive keeps their final state for frames
 * and the deposit. A mobile particle that deep downstream of the feed zone (its station's
 * surface is the deposit's, not that of particles falling from the feed) is inside the fixed
 * deposit: a rattler, or a small particle creeping along the bottom under the frozen packing.
 * It is frozen and archived with the deposit (counted in h->deep_frozen): left mobile, it would
 * keep its column in the engine while the columns beside it left, and then slide along the
 * bare bottom where the archived deposit no longer holds it, ever faster (a speed that also
 * forces a neighbour-list rebuild every few steps). In the feed zone such a column is left
 * alone, and nothing there is archived: the packing beside the endwall is loose enough for a
 * small particle to slip through the frozen layer, and an archived deposit beneath is a void
 * it falls through at metres per second, to slide down the bare bottom into the first deposit
 * bins. Frozen there, they stay obstacles. */
static int heap_archive(struct heap *h)
{
    const struct heap_cfg *c = h->cfg;
    double depth = heap_archive_depth(h);
    if (c->freeze_depth <= 0 || depth <= 0 || h->fs.n == 0) return GP_OK;
    struct gp_dem *sim = h->L.sim;
    size_t k = h->fs.k, n = gp_dem_count(sim), na0 = h->ar.n;
    const double *row = h->fs.height + (h->fs.n - 1) * k, dx = c->W / (double)k;
    unsigned char *blocked = calloc(k, 1);
    uint32_t *take = malloc((n + 1) * sizeof *take);
    if (!blocked || !take) {
        free(blocked), free(take);
        return h->api->error(h->task, GP_ENOMEM, "out of memory for the deposit archive");
    }
    const double *x = gp_dem_positions(sim), *r = gp_dem_radii(sim);
    const uint8_t *kind = gp_dem_kinds(sim), *sp = gp_dem_species_ids(sim);
    const uint32_t *ids = gp_dem_ids(sim);
    const double x_deposit = c->W_f + 2 * h->sp.d[0]; /* where surface.c's fit starts */
    size_t nd = 0; /* mobile particles to freeze with the deposit, their ids in take */
    for (size_t i = 0; i < n; i++) {
        long col = heap_archive_col(x + 3 * i, row, k, dx, depth);
        if (col < 0 || kind[i] == GP_DEM_FROZEN) continue;
        if (kind[i] == GP_DEM_MOBILE && x[3 * i] >= x_deposit)
            take[nd++] = ids[i];
        else
            blocked[col] = 1;
    }
    int rc = GP_OK;
    for (size_t q = 0; q < nd && rc == GP_OK; q++)
        if (gp_dem_particle_kind_set(sim, take[q], GP_DEM_FROZEN) < 0)
            rc = h->api->error(h->task, GP_EINTERNAL, "archive: %s", gp_dem_errmsg(sim));
    h->deep_frozen += (int64_t)nd;
    h->L.st.aux[6] = h->deep_frozen; /* in the checkpoint */
    for (size_t i = 0; i < n && rc == GP_OK; i++) {
        long col = heap_archive_col(x + 3 * i, row, k, dx, depth);
        if (col < 0 || kind[i] != GP_DEM_FROZEN || blocked[col] || x[3 * i] < x_deposit) continue;
        if (dem_archive_push(&h->ar, ids[i], x + 3 * i, r[i], sp[i]))
            rc = h->api->error(h->task, GP_ENOMEM, "out of memory for the archive");
    }
    /* one removal (one rebuild) for every archived particle */
    size_t nt = h->ar.n - na0;
    if (rc == GP_OK && nt) {
        long removed = gp_dem_remove_ids(sim, h->ar.id + na0, nt);
        if (removed < 0)
            rc = h->api->error(h->task, GP_EINTERNAL, "archive: %s", gp_dem_errmsg(sim));
        else if ((size_t)removed != nt)
            rc = h->api->error(h->task, GP_EINTERNAL, "archive: removed %ld of %zu particles",
                               removed, nt);
    }
    free(blocked), free(take);
    return rc;
}

/* Per block: move the feed columns to the surface below them and follow the fed particles; at
 * frame steps sample the surface and archive the deep deposit. */
static int heap_hook(struct dem_loop *L, void *user)
{
    struct heap *h = user;
    const struct heap_cfg *c = h->cfg;
    uint64_t step = gp_dem_step_count(L->sim);
    double dt = c->num.dt, t = (double)step * dt;
    /* benchmark windows: [0.1, 0.2] and [0.85, 0.95] of the run */
    double now = dem_wall_now(), cpu = dem_cpu_now(), f = t / c->duration;
    for (int w = 0; w < 2; w++) {
        double a = w ? 0.85 : 0.1, b = w ? 0.95 : 0.2;
        if (f > a && f <= b) {
            h->win_wall[w] += now - h->last_wall;
            h->win_cpu[w] += cpu - h->last_cpu;
            h->win_steps[w] += (int64_t)L->every;
            h->win_n[w] += (double)gp_dem_count(L->sim) * (double)L->every;
            h->win_mob[w] += (double)gp_dem_count_kind(L->sim, GP_DEM_MOBILE) * (double)L->every;
        }
    }
    h->last_wall = now;
    h->last_cpu = cpu;
    int rc = heap_feed_follow(h, L->sim);
    if (rc != GP_OK) return rc;
    if (heap_impact_track(h, L, t, h->resumed))
        return h->api->error(h->task, GP_ENOMEM, "out of memory for the impact statistics");
    h->resumed = 0;
    if (step % L->frame_every) return GP_OK;
    if (dem_surface_sample(&h->fs, L->sim, t, c->W, c->W_f, 2 * h->sp.d[0]))
        return h->api->error(h->task, GP_ENOMEM, "out of memory for the free surface");
    size_t s = h->fs.n - 1;
    if (!isfinite(h->fs.angle[s]) || !isfinite(h->fs.icpt[s])) {
        h->fs.angle[s] = s ? h->fs.angle[s - 1] : h->beta;
        h->fs.icpt[s] = s ? h->fs.icpt[s - 1] : (c->W - c->W_f) * tan(h->beta);
    }
    return heap_archive(h);
}

static double lsq_slope(const double *x, const double *y, size_t a, size_t b)
{
    double sx = 0, sy = 0, sxx = 0, sxy = 0, n = (double)(b - a);
    for (size_t i = a; i < b; i++) sx += x[i], sy += y[i], sxx += x[i] * x[i], sxy += x[i] * y[i];
    return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

/* Flowing-layer thickness: depth below the fitted surface where the mean speed (depth bins
 * of d_s, over the middle of the slope) falls below 10% of that of the top bin. */
static double heap_delta(struct heap *h)
{
    const struct heap_cfg *c = h->cfg;
    size_t s = h->fs.n - 1;
    double a = h->fs.angle[s], i0 = h->fs.icpt[s], ds = h->sp.d[1];
    enum { NB = 60 };
    double sum[NB] = {0}, cnt[NB] = {0};
    const double *x = gp_dem_positions(h->L.sim), *v = gp_dem_velocities(h->L.sim);
    double x0 = c->W_f + 0.2 * (c->W - c->W_f), x1 = c->W - 0.2 * (c->W - c->W_f);
    for (size_t i = 0; i < gp_dem_count(h->L.sim); i++) {
        double px = x[3 * i], pz = x[3 * i + 2];
        if (px < x0 || px > x1) continue;
        double zs = i0 - tan(a) * (px - c->W_f), depth = (zs - pz) * cos(a);
        long b = (long)floor(depth / ds + 1);
        if (b < 0 || b >= NB) continue;
        sum[b] += sqrt(v[3 * i] * v[3 * i] + v[3 * i + 2] * v[3 * i + 2]), cnt[b] += 1;
    }
    double top = 0;
    int btop = -1;
    for (int b = 0; b < 4; b++)
        if (cnt[b] > 0 && sum[b] / cnt[b] > top) top = sum[b] / cnt[b], btop = b;
    if (btop < 0 || top <= 0) return NAN;
    for (int b = btop; b < NB; b++)
        if (cnt[b] > 0 && sum[b] / cnt[b] < 0.1 * top) return (b - 1) * ds;
    return NAN;
}

/* Solid fraction of the deposit: particle volume with centres between 2 d_l above the bottom
 * and 2 d_l below the final surface line, over the middle 70 % of W_f..W, per region volume. */
static double heap_phi_deposit(struct heap *h)
{
    const struct heap_cfg *c = h->cfg;
    size_t s = h->fs.n - 1;
    double a = h->fs.angle[s], i0 = h->fs.icpt[s], m = 2 * h->sp.d[0];
    double x0 = c->W_f + 0.15 * (c->W - c->W_f), x1 = c->W - 0.15 * (c->W - c->W_f);
    double area = 0, dx = (x1 - x0) / 200, vol = 0;
    for (int k = 0; k < 200; k++) {
        double x = x0 + (k + 0.5) * dx;
        double top = i0 - tan(a) * (x - c->W_f) - m, bot = (c->W - x) * tan(h->beta) + m;
        if (top > bot) area += (top - bot) * dx;
    }
    const double *p = gp_dem_positions(h->L.sim), *r = gp_dem_radii(h->L.sim);
    for (size_t i = 0; i < gp_dem_count(h->L.sim); i++) {
        double x = p[3 * i], z = p[3 * i + 2];
        if (x < x0 || x > x1) continue;
        double top = i0 - tan(a) * (x - c->W_f) - m, bot = (c->W - x) * tan(h->beta) + m;
        if (z > bot && z < top) vol += 4.0 / 3 * M_PI * r[i] * r[i] * r[i];
    }
    for (size_t q = 0; q < h->ar.n; q++) {
        double x = h->ar.pos[3 * q], z = h->ar.pos[3 * q + 2], rr = h->ar.rad[q];
        if (x < x0 || x > x1) continue;
        double top = i0 - tan(a) * (x - c->W_f) - m, bot = (c->W - x) * tan(h->beta) + m;
        if (z > bot && z < top) vol += 4.0 / 3 * M_PI * rr * rr * rr;
    }
    return area > 0 ? vol / (area * c->T) : NAN;
}

static int heap_outputs(struct heap *h)
{
    const struct heap_cfg *c = h->cfg;
    const struct gp_host_api *api = h->api;
    struct dem_loop *L = &h->L;
    size_t ne = gp_dem_count(L->sim), n = ne + h->ar.n;
    int32_t *spc = malloc((n + 1) * sizeof *spc);
    float *dia = malloc((n + 1) * sizeof *dia);
    if (!spc || !dia) {
        free(spc), free(dia);
        return api->error(h->task, GP_ENOMEM, "out of memory");
    }
    const uint32_t *ids = gp_dem_ids(L->sim);
    const uint8_t *s = gp_dem_species_ids(L->sim), *kind = gp_dem_kinds(L->sim);
    const double *rad = gp_dem_radii(L->sim), *x = gp_dem_positions(L->sim);
    size_t outside = 0, frozen = 0;
    double vol[2] = {0, 0};
    for (size_t q = 0; q < h->ar.n; q++) {
        uint32_t id = h->ar.id[q];
        if (id < n) spc[id] = h->ar.species[q], dia[id] = (float)(2 * h->ar.rad[q]);
        frozen++;
        vol[h->ar.species[q] ? 1 : 0] += 4.0 / 3 * M_PI * pow(h->ar.rad[q], 3);
    }
    for (size_t i = 0; i < ne; i++) {
        if (ids[i] < n) spc[ids[i]] = s[i], dia[ids[i]] = (float)(2 * rad[i]);
        double tol = rad[i];
        if (x[3 * i] < -tol || x[3 * i] > c->W + tol || x[3 * i + 1] < -tol ||
            x[3 * i + 1] > c->T + tol || x[3 * i + 2] < -tol)
            outside++;
        frozen += kind[i] == GP_DEM_FROZEN;
        vol[s[i] ? 1 : 0] += 4.0 / 3 * M_PI * rad[i] * rad[i] * rad[i];
    }
    struct dem_h5_meta m = {0};
    m.stage = "dem.heap", m.task_key = api->task_key(h->task);
    m.host_version = api->host_version(h->task);
    m.heap = 1;
    m.edges[0] = c->W, m.edges[1] = c->T, m.edges[2] = h->z_top;
    m.boundary[0] = m.boundary[1] = m.boundary[2] = "none";
    dem_meta_attr(&m, "W", c->W);
    dem_meta_attr(&m, "W_f", c->W_f);
    dem_meta_attr(&m, "T", c->T);
    dem_meta_attr(&m, "beta", h->beta);
    dem_meta_attr(&m, "q", c->q);
    dem_meta_attr(&m, "feed_c_l", h->sp.c_l);
    dem_meta_attr(&m, "d_s", h->sp.d[1]);
    dem_meta_attr(&m, "d_l", h->sp.d[0]);
    dem_meta_attr(&m, "R_d", h->sp.R_d);
    dem_meta_attr(&m, "R_rho", h->sp.R_rho);
    dem_meta_attr(&m, "rho_l", h->sp.rho[0]);
    dem_meta_attr(&m, "rho_s", h->sp.rho[1]);
    dem_meta_attr(&m, "feed_phi", c->feed_phi);
    dem_meta_attr(&m, "dt", c->num.dt);
    m.n = n, m.species = spc, m.diameter = dia;
    char err[1400];
    double t_end = (double)gp_dem_step_count(L->sim) * c->num.dt;
    int w = dem_h5md_write(api->output_path(h->task, "trajectory"), L->log_path, L->st.nframes, &m,
                           &h->fs, L, err, sizeof err);
    if (!w)
        w = dem_deposit_write(api->output_path(h->task, "deposit"), &m, L->sim, &h->ar, t_end, err,
                              sizeof err);
    free(spc), free(dia);
    if (w) return api->error(h->task, GP_EIO, "%s", err);
    /* metrics over the second half of the surface history */
    size_t ns = h->fs.n, a = ns / 2;
    double am = 0;
    for (size_t k = a; k < ns; k++) am += h->fs.angle[k];
    am /= (double)(ns - a > 0 ? ns - a : 1);
    /* v_r: rise of the fitted line at the middle of W_f..W (robust to a drifting angle) */
    double *zm = malloc((ns + 1) * sizeof *zm), xm = 0.5 * (c->W - c->W_f);
    for (size_t k = 0; zm && k < ns; k++) zm[k] = h->fs.icpt[k] - tan(h->fs.angle[k]) * xm;
    double vr = zm && ns - a >= 3 ? lsq_slope(h->fs.time, zm, a, ns) : NAN;
    double vr_icpt = ns - a >= 3 ? lsq_slope(h->fs.time, h->fs.icpt, a, ns) : NAN;
    free(zm);
    if (isfinite(vr_icpt)) api->metric(h->task, "v_r_intercept", vr_icpt, "m s-1");
    long fed = 0;
    for (int k = 0; k < h->nfeed; k++) fed += gp_dem_feed_inserted(L->sim, k);
    double fed_expected = solid_rate(c) * t_end;
    api->metric(h->task, "particles", (double)n, "1");
    api->metric(h->task, "fed", (double)fed, "1");
    api->metric(h->task, "frozen", (double)frozen, "1");
    api->metric(h->task, "archived", (double)h->ar.n, "1");
    api->metric(h->task, "deep_frozen", (double)h->deep_frozen, "1");
    api->metric(h->task, "outside", (double)outside, "1");
    api->metric(h->task, "solid_volume", vol[0] + vol[1], "m3");
    api->metric(h->task, "feed_volume_ratio", (vol[0] + vol[1]) / fed_expected, "1");
    api->metric(h->task, "deposit_c_l", vol[0] / (vol[0] + vol[1]), "1");
    api->metric(h->task, "sim_time", t_end, "s");
    const struct heap_impact *im = &h->imp;
    if (im->n > 0) {
        api->metric(h->task, "impact_n", im->n, "1");
        api->metric(h->task, "impact_v_mean", im->sum_v / im->n, "m s-1");
        api->metric(h->task, "impact_v_max", im->max_v, "m s-1");
        api->metric(h->task, "fall_mean", im->sum_fall / im->n, "m");
        api->metric(h->task, "fall_max", im->max_fall, "m");
        api->metric(h->task, "bounced", im->bounced, "1");
        api->metric(h->task, "bounced_fraction", im->bounced / im->n, "1");
    }
    api->metric(h->task, "feed_columns", h->nfeed, "1");
    api->metric(h->task, "repose_angle_deg", am * 180 / M_PI, "deg");
    if (isfinite(vr)) {
        api->metric(h->task, "v_r", vr, "m s-1");
        api->metric(h->task, "v_r_ratio", vr / (c->q / c->W), "1");
    }
    double phi = heap_phi_deposit(h);
    if (isfinite(phi)) {
        api->metric(h->task, "phi_deposit", phi, "1");
        if (isfinite(vr))
            api->metric(h->task, "v_r_ratio_bulk", vr / (solid_rate(c) / (phi * c->T) / c->W), "1");
    }
    double delta = heap_delta(h);
    if (isfinite(delta)) api->metric(h->task, "delta", delta, "m");
    for (int k = 0; k < 2; k++) {
        if (h->win_steps[k] <= 0) continue;
        double simt = (double)h->win_steps[k] * c->num.dt;
        api->metric(h->task, k ? "wall_per_s_late" : "wall_per_s_early", h->win_wall[k] / simt,
                    "1");
        api->metric(h->task, k ? "cpu_per_s_late" : "cpu_per_s_early", h->win_cpu[k] / simt, "1");
        api->metric(h->task, k ? "n_late" : "n_early", h->win_n[k] / (double)h->win_steps[k], "1");
        api->metric(h->task, k ? "mobile_late" : "mobile_early",
                    h->win_mob[k] / (double)h->win_steps[k], "1");
    }
    if (h->win_steps[0] > 0 && h->win_steps[1] > 0 && h->win_cpu[0] > 0)
        api->metric(h->task, "cpu_ratio_late_early",
                    (h->win_cpu[1] / (double)h->win_steps[1]) /
                        (h->win_cpu[0] / (double)h->win_steps[0]),
                    "1");
    if (h->win_steps[0] > 0 && h->win_steps[1] > 0)
        api->metric(h->task, "cost_ratio_late_early",
                    (h->win_wall[1] / (double)h->win_steps[1]) /
                        (h->win_wall[0] / (double)h->win_steps[0]),
                    "1");
    api->metric(h->task, "steps", (double)gp_dem_step_count(L->sim), "1");
    api->metric(h->task, "frames", (double)L->st.nframes, "1");
    api->metric(h->task, "wall_s", L->st.wall_used, "s");
    api->metric(h->task, "cpu_s", dem_loop_cpu_used(L), "s");
    struct gp_dem_stats est;
    gp_dem_stats_get(L->sim, &est);
    api->metric(h->task, "rebuilds", (double)est.rebuilds, "1");
    if (est.wall_step > 0)
        api->metric(h->task, "rebuild_share", est.wall_rebuild / est.wall_step, "1");
    struct stat lst;
    if (stat(L->log_path, &lst) == 0)
        api->metric(h->task, "frame_log_bytes", (double)lst.st_size, "B");
    struct rusage ru;
    if (getrusage(RUSAGE_SELF, &ru) == 0)
        api->metric(h->task, "peak_rss_bytes", 1024.0 * (double)ru.ru_maxrss, "B");
    /* the engine's steady share of a long heap: surface to archive depth over the width */
    double adepth = heap_archive_depth(h);
    if (c->freeze_depth > 0 && isfinite(phi) && h->fs.n) {
        double vl = M_PI / 6 * pow(h->sp.d[0], 3), vs = M_PI / 6 * pow(h->sp.d[1], 3);
        double vm = 1 / (h->sp.c_l / vl + (1 - h->sp.c_l) / vs); /* mean particle volume */
        double nb = c->W / cos(am) * adepth * c->T * phi / vm;
        api->metric(h->task, "engine_band", nb, "1");
        api->metric(h->task, "mobile_band", nb * c->freeze_depth / adepth, "1");
    }
    return GP_OK;
}

static int heap_run(void *state)
{
    struct heap *h = state;
    const struct heap_cfg *c = h->cfg;
    const struct gp_host_api *api = h->api;
    struct dem_loop *L = &h->L;
    L->api = api, L->task = h->task, L->scratch = api->scratch_dir(h->task);
    double sdx = c->station_dx > 0 ? c->station_dx : 2 * h->sp.d[0];
    if (dem_surface_init(&h->fs, c->W, sdx))
        return api->error(h->task, GP_ENOMEM, "out of memory for the free surface");
    heap_geometry(h);
    L->archive = &h->ar;
    int rc = dem_resume(L, &h->fs);
    if (rc < 0) return -rc;
    if (rc == 1) {
        double acc[6];
        memcpy(acc, L->st.aux, sizeof acc);
        h->imp.n = acc[0], h->imp.sum_v = acc[1], h->imp.max_v = acc[2];
        h->imp.max_fall = acc[3], h->imp.sum_fall = acc[4], h->imp.bounced = acc[5];
        h->deep_frozen = L->st.aux[6];
        h->resumed = 1;
    }
    if (rc == 0) {
        dem_ckpt_clear(L->scratch);
        h->fs.n = 0;
        rc = heap_build(h);
        if (rc != GP_OK) return rc;
    }
    double dt = c->num.dt;
    L->frame_every = (uint64_t)fmax(1, llround(c->num.frame_dt / dt));
    L->every = dem_block_steps(dt, L->frame_every);
    uint64_t n = (uint64_t)llround(c->duration / dt);
    L->nsteps_total = (n + L->frame_every - 1) / L->frame_every * L->frame_every;
    L->step0 = 0;
    L->box_len[0] = c->W, L->box_len[1] = c->T, L->box_len[2] = h->z_top;
    L->nrows_fixed = 0;
    L->sparse = 1; /* archived rows are logged once */
    L->ckpt_wall = 60 * c->num.checkpoint_min;
    L->fs = &h->fs;
    L->hook = heap_hook, L->user = h;
    h->last_wall = dem_wall_now();
    h->last_cpu = dem_cpu_now();
    rc = dem_loop_run(L);
    if (rc != GP_OK) return rc;
    rc = heap_outputs(h);
    if (rc == GP_OK) api->progress(h->task, 1.0, NULL);
    return rc;
}

const struct gp_stage_desc dem_heap_desc = {
    GP_STAGE_DESC_HEADER,
    .name = "dem.heap",
    .version = "1.0.0",
    .cache_version = 7, /* 2: UTF-8 strings; 3: quantized; 4: gentle feed following the surface;
                           5: particle diameters drawn from the table's size_spread; 6: mobile
                           particles under the archive depth frozen with the deposit; 7: nothing
                           archived under the feed zone */
    .build_id = GP_BUILD_ID,
    .flags = GP_STAGE_DETERMINISTIC | GP_STAGE_USES_RNG, /* for any thread count */
    .summary = "DEM of a quasi-2D bounded heap (paper §2): trajectory, free surface, deposit",
    .params = heap_params,
    .cfg_size = sizeof(struct heap_cfg),
    .presets = heap_presets,
    .ports = heap_ports,
    .check = heap_check,
    .create = heap_create,
    .run = heap_run,
    .destroy = heap_destroy,
};
