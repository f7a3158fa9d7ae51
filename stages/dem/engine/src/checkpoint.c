/*
 * checkpoint.c: checkpoint write and read. The file holds everything the next step depends on
 * (configuration structs as bytes, counters, RNG, particle arrays in their current order, wall
 * and pair contact history, the neighbour list and the largest displacement since its build), so
 * a restarted run continues bitwise identically, with any thread count. The format is tied to
 * the build: a header records a magic, a version and the sizes of the configuration structs, and
 * a trailing checksum guards against truncation and corruption.
 */
#include "engine_int.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CK_MAGIC   "GPDEMCK1"
#define CK_VERSION 3u /* 2: 16 feeds; 3: species size spread, feed's drawn diameter */

struct ck {
    FILE *fp;
    uint64_t sum; /* FNV-1a over every byte */
    int err;
};

static void ck_put(struct ck *c, const void *p, size_t n)
{
    if (c->err || n == 0) return;
    const unsigned char *b = p;
    for (size_t k = 0; k < n; k++) c->sum = (c->sum ^ b[k]) * 0x100000001b3ULL;
    if (fwrite(p, 1, n, c->fp) != n) c->err = 1;
}

static void ck_get(struct ck *c, void *p, size_t n)
{
    if (c->err || n == 0) return;
    if (fread(p, 1, n, c->fp) != n) {
        c->err = 1;
        return;
    }
    const unsigned char *b = p;
    for (size_t k = 0; k < n; k++) c->sum = (c->sum ^ b[k]) * 0x100000001b3ULL;
}

struct ck_header {
    char magic[8];
    uint32_t version, s_params, s_wall, s_motion, s_feed, s_freeze, s_law, s_rng;
};

static void header_fill(struct ck_header *h)
{
    memset(h, 0, sizeof *h);
    memcpy(h->magic, CK_MAGIC, 8);
    h->version = CK_VERSION;
    h->s_params = sizeof(struct gp_dem_params);
    h->s_wall = sizeof(struct gp__wall);
    h->s_motion = sizeof(struct gp__motion);
    h->s_feed = sizeof(struct gp__feed);
    h->s_freeze = sizeof(struct gp_dem_freeze_rule);
    h->s_law = sizeof(struct gp__law);
    h->s_rng = sizeof(struct gp__rng);
}

/* Scalars and configuration, in one fixed order for write and read. */
#define CK_SCALARS(IO, c, s)                                                                       \
    do {                                                                                           \
        IO(c, &(s)->p, sizeof(s)->p);                                                              \
        IO(c, &(s)->law, sizeof(s)->law);                                                          \
        IO(c, &(s)->nspecies, sizeof(s)->nspecies);                                                \
        IO(c, (s)->sp_diam, sizeof(s)->sp_diam);                                                   \
        IO(c, (s)->sp_rho, sizeof(s)->sp_rho);                                                     \
        IO(c, (s)->sp_spread, sizeof(s)->sp_spread);                                               \
        IO(c, &(s)->nwalls, sizeof(s)->nwalls);                                                    \
        IO(c, (s)->walls, sizeof(s)->walls);                                                       \
        IO(c, &(s)->nmotions, sizeof(s)->nmotions);                                                \
        IO(c, (s)->motions, sizeof(s)->motions);                                                   \
        IO(c, &(s)->nfeeds, sizeof(s)->nfeeds);                                                    \
        IO(c, (s)->feeds, sizeof(s)->feeds);                                                       \
        IO(c, &(s)->freeze, sizeof(s)->freeze);                                                    \
        IO(c, &(s)->step, sizeof(s)->step);                                                        \
        IO(c, &(s)->time, sizeof(s)->time);                                                        \
        IO(c, &(s)->rebuilds, sizeof(s)->rebuilds);                                                \
        IO(c, &(s)->need_rebuild, sizeof(s)->need_rebuild);                                        \
        IO(c, &(s)->resolved, sizeof(s)->resolved);                                                \
        IO(c, &(s)->primed, sizeof(s)->primed);                                                    \
        IO(c, &(s)->rng, sizeof(s)->rng);                                                          \
        IO(c, &(s)->next_id, sizeof(s)->next_id);                                                  \
        IO(c, &(s)->nthreads, sizeof(s)->nthreads);                                                \
    } while (0)

/* The state's per-particle arrays (GP__PARTICLE_ARRAYS, in its order), then the id table and
 * the neighbour list. */
#define CK_ARRAYS(IO, c, s, n, nb)                                                                 \
    do {                                                                                           \
        struct gp__parray a_[GP__PARRAYS_MAX];                                                     \
        const size_t na_ = gp__parrays((s), (s)->nwalls, a_);                                      \
        for (size_t k_ = 0; k_ < na_; k_++)                                                        \
            if (a_[k_].flags & GP__PA_STATE) IO(c, *a_[k_].p, (n)*a_[k_].elem);                    \
        IO(c, (s)->index_of, (s)->next_id * sizeof(int32_t));                                      \
        IO(c, (s)->nb_start, ((n) + 1) * sizeof(uint32_t));                                        \
        IO(c, (s)->nb_j, (nb) * sizeof(uint32_t));                                                 \
        IO(c, (s)->nb_img, (nb));                                                                  \
        IO(c, (s)->nb_hist, 3 * (nb) * sizeof(double));                                            \
    } while (0)

int gp_dem_checkpoint_write(const struct gp_dem *sim, const char *path)
{
    struct gp_dem *s = (struct gp_dem *)sim; /* gp__error writes errmsg only */
    struct ck c = {fopen(path, "wb"), 0xcbf29ce484222325ULL, 0};
    if (!c.fp) return gp__error(s, GP_DEM_EIO, "cannot open '%s' for writing", path);
    struct ck_header h;
    header_fill(&h);
    ck_put(&c, &h, sizeof h);
    CK_SCALARS(ck_put, &c, sim);
    uint64_t n = sim->n, nb = sim->n ? sim->nb_start[sim->n] : 0;
    double dmax[2]; /* the two largest squared displacements since the last build */
    gp__max_disp2(sim, dmax);
    ck_put(&c, &n, sizeof n);
    ck_put(&c, &nb, sizeof nb);
    ck_put(&c, dmax, sizeof dmax);
    if (n) CK_ARRAYS(ck_put, &c, s, n, nb);
    /* the thread partition of the last rebuild (the first split of a restart with the same thread
     * count; no result depends on the split) */
    for (int t = 0; t < sim->nthreads; t++) {
        const struct gp__thread *th = &sim->th[t];
        uint64_t r[6] = {th->pair_lo, th->pair_hi, th->buf_lo,
                         th->buf_hi,  th->part_lo, th->part_hi};
        ck_put(&c, r, sizeof r);
    }
    uint64_t sum = c.sum;
    if (!c.err && fwrite(&sum, sizeof sum, 1, c.fp) != 1) c.err = 1;
    if (fclose(c.fp) != 0) c.err = 1;
    if (c.err) return gp__error(s, GP_DEM_EIO, "cannot write checkpoint '%s'", path);
    return GP_DEM_OK;
}

/* What a read handle derives instead of storing, on a team of its threads: the wall marks, then
 * the buffer map of the saved split or a new split for another thread count. */
enum derive { DERIVE_MARKS, DERIVE_MAP, DERIVE_SPLIT };

static void derive_team(struct gp_dem *sim, struct gp__thread *th, void *arg)
{
    const enum derive what = *(const enum derive *)arg;
    (void)th;
    gp__walls_mark(sim, sim->x0);
    gp__team_barrier(sim);
    if (what == DERIVE_MAP) gp__buffers_map(sim);
    if (what == DERIVE_SPLIT) gp__partition(sim);
}

struct gp_dem *gp_dem_checkpoint_read(const char *path, int nthreads, int *status)
{
    int rc = GP_DEM_OK;
    struct gp_dem *sim = NULL;
    struct ck c = {fopen(path, "rb"), 0xcbf29ce484222325ULL, 0};
    if (!c.fp) {
        if (status) *status = GP_DEM_EIO;
        return NULL;
    }
    struct ck_header h, want;
    header_fill(&want);
    ck_get(&c, &h, sizeof h);
    if (c.err || memcmp(&h, &want, sizeof h) != 0) {
        rc = GP_DEM_EFORMAT;
        goto fail;
    }
    sim = calloc(1, sizeof *sim);
    if (!sim) {
        rc = GP_DEM_ENOMEM;
        goto fail;
    }
    CK_SCALARS(ck_get, &c, sim);
    uint64_t n = 0, nb = 0;
    double dmax[2] = {0, 0};
    ck_get(&c, &n, sizeof n);
    ck_get(&c, &nb, sizeof nb);
    ck_get(&c, dmax, sizeof dmax);
    if (c.err || sim->nwalls < 0 || sim->nwalls > GP_DEM_MAX_WALLS || sim->nthreads < 1 ||
        sim->nthreads > 64 || n > (1ULL << 32) || nb > (1ULL << 32) || sim->nspecies < 0 ||
        sim->nspecies > GP_DEM_MAX_SPECIES) {
        rc = GP_DEM_EFORMAT;
        goto fail;
    }
    int saved_threads = sim->nthreads;
    if (nthreads >= 0) {
        sim->p.nthreads = nthreads;
        sim->nthreads = gp__threads_of(nthreads);
    }
    /* every per-particle array, the wall histories of walls 0..nwalls-1 included */
    if ((rc = gp__ensure_particles(sim, n ? n : 1)) || (rc = gp__ensure_ids(sim, sim->next_id + 1)))
        goto fail;
    sim->nb_cap = sim->ni_cap = nb + nb / 4 + 1024;
    sim->nb_i = malloc(sim->nb_cap * sizeof(uint32_t));
    sim->nb_j = malloc(sim->nb_cap * sizeof(uint32_t));
    sim->nb_img = malloc(sim->nb_cap);
    sim->nb_hist = malloc(sim->nb_cap * 3 * sizeof(double));
    if (!sim->nb_i || !sim->nb_j || !sim->nb_img || !sim->nb_hist) {
        rc = GP_DEM_ENOMEM;
        goto fail;
    }
    sim->n = n;
    sim->nb_start[0] = 0;
    if (n) CK_ARRAYS(ck_get, &c, sim, n, nb);
    uint64_t part[64][6];
    for (int t = 0; t < saved_threads; t++) ck_get(&c, part[t], sizeof part[t]);
    uint64_t sum_calc = c.sum, sum_file = 0;
    if (c.err || fread(&sum_file, sizeof sum_file, 1, c.fp) != 1 || sum_file != sum_calc) {
        rc = GP_DEM_EFORMAT;
        goto fail;
    }
    fclose(c.fp);
    c.fp = NULL;
    /* the rows must be in order and end at the list's end before the row of every entry is
     * derived from them (the file is checksummed; this guards the derivation itself) */
    for (uint64_t i = 0; i < n; i++)
        if (sim->nb_start[i] > sim->nb_start[i + 1]) {
            rc = GP_DEM_EFORMAT;
            goto fail;
        }
    if (n && sim->nb_start[n] != nb) {
        rc = GP_DEM_EFORMAT;
        goto fail;
    }
    gp__list_rows(sim);
    if (sim->resolved && (rc = gp__grid_setup(sim))) goto fail;
    if (sim->resolved) gp__fix_setup(sim);
    if (sim->nthreads == saved_threads)
        for (int t = 0; t < saved_threads; t++) {
            struct gp__thread *th = &sim->th[t];
            th->pair_lo = part[t][0], th->pair_hi = part[t][1], th->buf_lo = part[t][2];
            th->buf_hi = part[t][3], th->part_lo = part[t][4], th->part_hi = part[t][5];
        }
    if (n) {
        enum derive what = sim->nthreads == saved_threads ? DERIVE_MAP
                           : sim->resolved                ? DERIVE_SPLIT
                                                          : DERIVE_MARKS;
        gp__team_run(sim, derive_team, &what);
    }
    sim->th[0].max_disp2 = dmax[0];
    sim->th[0].max_disp2b = dmax[1];
    if (status) *status = GP_DEM_OK;
    return sim;
fail:
    if (c.fp) fclose(c.fp);
    gp_dem_destroy(sim);
    if (status) *status = rc;
    return NULL;
}
