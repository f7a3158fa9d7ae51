/*
 * fitflux_stage.c: the `fitflux` stage. Pools the flux samples of every connected `fields`
 * artifact (fan-in over feed concentrations), bins them in c_l, fits
 * Phi(c) = A c(1-c) + B c(1-c)^2 jointly to both species with the fitflux core, and writes the
 * `fit` artifact (docs/formats.md) with A, B, their errors, c_eq (labelled), Phibar^2, the pooled
 * bins and the per-species bins for figures; and the bootstrap of c_eq over time blocks (the
 * per-block window sums bin writes, resampled with replacement within each input, the fields
 * and samples re-derived, pooled and refitted). Figures are drawn by the report stage.
 */
#include <granpipe/stage.h>

#include "fitflux_core.h"
#include "gp_stageio.h"

#include <gsl/gsl_rng.h>
#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

struct fitflux_cfg {
    double bin_width;
    const char *weight;
    double R_d, R_rho;
    int64_t boot;
    double boot_level, wide_width;
};

struct fitflux_state {
    const struct gp_host_api *api;
    struct gp_task *task;
    const struct fitflux_cfg *cfg;
};

#define OFF(f) offsetof(struct fitflux_cfg, f)
static const struct gp_param_spec fitflux_params[] = {
    {.name = "bin_width",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.02",
     .max = 0.5,
     .unit = "1",
     .offset = OFF(bin_width),
     .description = "width of the c_l bins the samples are averaged in"},
    {.name = "weight",
     .type = GP_PARAM_ENUM,
     .default_value = "count",
     .unit = "",
     .choices = "count|invvar|none",
     .offset = OFF(weight),
     .description = "least-squares weights of the bin means (docs/numerics.md)"},
    {.name = "R_d",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0",
     .max = 100,
     .unit = "1",
     .offset = OFF(R_d),
     .description = "size ratio written to the fit; 0 takes it from the fields files"},
    {.name = "R_rho",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0",
     .max = 1000,
     .unit = "1",
     .offset = OFF(R_rho),
     .description = "density ratio written to the fit; 0 takes it from the fields files"},
    {.name = "boot",
     .type = GP_PARAM_INT,
     .default_value = "1000",
     .max = 1e6,
     .unit = "1",
     .offset = OFF(boot),
     .description = "bootstrap replicates of c_eq over time blocks (0: no bootstrap)"},
    {.name = "boot_level",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL | GP_PARAM_MAX_EXCL,
     .default_value = "0.6827",
     .max = 1,
     .unit = "1",
     .offset = OFF(boot_level),
     .description = "coverage of the percentile interval c_eq_lo..c_eq_hi"},
    {.name = "wide_width",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.1",
     .max = 1,
     .unit = "1",
     .offset = OFF(wide_width),
     .description = "c_eq_wide = 1 (and a warning) when c_eq_hi - c_eq_lo exceeds this"},
    {0},
};

static const struct gp_port_spec fitflux_ports[] = {
    {"fields", GP_PORT_IN, GP_PORT_MANY, "fields", "h5",
     "fields with flux samples, one per feed concentration"},
    {"fit", GP_PORT_OUT, 0, "fit", "json", "A, B, c_eq, Phibar^2 and the binned flux"},
    {0},
};

static int fitflux_create(const struct gp_host_api *api, struct gp_task *task, const void *cfg,
                          void **state)
{
    struct fitflux_state *s = api->calloc(task, 1, sizeof *s);
    if (!s) return api->error(task, GP_ENOMEM, "cannot allocate the fitflux state");
    s->api = api, s->task = task, s->cfg = cfg;
    *state = s;
    return GP_OK;
}

static void fitflux_destroy(void *state)
{
    struct fitflux_state *s = state;
    s->api->free(s->task, s);
}

static json_t *bins_json(const struct gp_fitflux_bin *b, size_t nb, double sign)
{
    json_t *a = json_array();
    for (size_t k = 0; k < nb; k++) {
        if (!b[k].n) continue;
        json_array_append_new(a, json_pack("{s:f, s:f, s:f, s:I}", "c", b[k].c_mean, "phi",
                                           sign * b[k].phi_mean, "sd", b[k].phi_sd, "n",
                                           (json_int_t)b[k].n));
    }
    return a;
}

static const char *kind_name(enum gp_fitflux_ceq_kind k)
{
    return k == GP_FITFLUX_CEQ_INTERIOR ? "interior"
           : k == GP_FITFLUX_CEQ_RISE   ? "rise"
           : k == GP_FITFLUX_CEQ_SINK   ? "sink"
                                        : "none";
}

/* Pooled samples, grown as inputs are appended. */
struct pool {
    double *c, *phi;
    int *sp;
    size_t n, cap;
};

static int pool_add(struct pool *p, const double *c, const double *phi, const int *sp, size_t n)
{
    if (p->n + n > p->cap) {
        size_t cap = 2 * (p->n + n) + 16;
        double *c2 = realloc(p->c, cap * sizeof *c2);
        if (c2) p->c = c2;
        double *p2 = realloc(p->phi, cap * sizeof *p2);
        if (p2) p->phi = p2;
        int *s2 = realloc(p->sp, cap * sizeof *s2);
        if (s2) p->sp = s2;
        if (!c2 || !p2 || !s2) return -1;
        p->cap = cap;
    }
    if (n) {
        memcpy(p->c + p->n, c, n * sizeof *c);
        memcpy(p->phi + p->n, phi, n * sizeof *phi);
        memcpy(p->sp + p->n, sp, n * sizeof *sp);
        p->n += n;
    }
    return 0;
}

struct boot_result {
    int done;
    struct gp_fitflux_interval iv;
    size_t nrep, nfail, noninterior, nblocks_min;
};

/* The bootstrap: every replicate draws, for each input, its blocks with replacement (the
 * multiplicities of nb draws), sums them, re-derives fields, selection and samples
 * (gp_fields_derive, the rules bin applied), pools the inputs and refits. Replicates whose fit
 * fails or has no equilibrium (kind NONE) are dropped and counted. */
static int fitflux_bootstrap(struct fitflux_state *s, enum gp_fitflux_weight w,
                             struct boot_result *br)
{
    const struct gp_host_api *api = s->api;
    struct gp_task *task = s->task;
    size_t nin = api->input_count(task, "fields"), R = (size_t)s->cfg->boot;
    memset(br, 0, sizeof *br);
    if (!R) return GP_OK;
    struct gp_fields_blocks *B = calloc(nin, sizeof *B);
    if (!B) return api->error(task, GP_ENOMEM, "out of memory for the bootstrap");
    int rc = GP_OK;
    size_t maxc = 0;
    br->nblocks_min = (size_t)-1;
    for (size_t i = 0; i < nin; i++) {
        char err[512];
        const char *path = api->input_path(task, "fields", i);
        if (gp_fields_load_blocks(path, &B[i], err, sizeof err)) {
            rc = api->error(task, GP_EFORMAT, "%s", err);
            goto done;
        }
        if (B[i].nblocks < br->nblocks_min) br->nblocks_min = B[i].nblocks;
        size_t nc = 2 * B[i].nx * B[i].nz;
        if (nc > maxc) maxc = nc;
    }
    if (br->nblocks_min < 2) {
        api->log(task, GP_LOG_WARN,
                 "bootstrap skipped: a fields input has %s (written by a bin without them, or "
                 "blocks = 1); c_eq has only the delta-method se_c_eq",
                 br->nblocks_min ? "a single time block" : "no time blocks");
        goto done;
    }
    int64_t *cnt = malloc(maxc * sizeof *cnt);
    double *vol = malloc(maxc * sizeof *vol), *vx = malloc(maxc * sizeof *vx),
           *vz = malloc(maxc * sizeof *vz), *rep = malloc(R * sizeof *rep);
    unsigned *mult = NULL;
    size_t maxb = 0;
    for (size_t i = 0; i < nin; i++)
        if (B[i].nblocks > maxb) maxb = B[i].nblocks;
    mult = malloc(maxb * sizeof *mult);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    struct pool p = {0};
    if (!cnt || !vol || !vx || !vz || !rep || !mult || !rng) {
        rc = api->error(task, GP_ENOMEM, "out of memory for the bootstrap");
        goto free_work;
    }
    gsl_rng_set(rng, (unsigned long)api->seed(task));
    for (size_t r = 0; r < R && rc == GP_OK; r++) {
        if (api->should_stop(task)) {
            rc = api->error(task, GP_ECANCELED, "fitflux stopped on request");
            break;
        }
        p.n = 0;
        for (size_t i = 0; i < nin && rc == GP_OK; i++) {
            const struct gp_fields_blocks *b = &B[i];
            size_t nb = b->nblocks, nc = 2 * b->nx * b->nz;
            memset(mult, 0, nb * sizeof *mult);
            for (size_t k = 0; k < nb; k++) mult[gsl_rng_uniform_int(rng, nb)]++;
            memset(cnt, 0, nc * sizeof *cnt);
            memset(vol, 0, nc * sizeof *vol);
            memset(vx, 0, nc * sizeof *vx);
            memset(vz, 0, nc * sizeof *vz);
            double nf = 0;
            for (size_t k = 0; k < nb; k++) {
                if (!mult[k]) continue;
                double m = mult[k];
                nf += m * (double)b->nframes[k];
                const int64_t *bc = b->count + k * nc;
                const double *bv = b->vol + k * nc, *bx = b->vvx + k * nc, *bz = b->vvz + k * nc;
                for (size_t q = 0; q < nc; q++) {
                    cnt[q] += (int64_t)mult[k] * bc[q];
                    vol[q] += m * bv[q], vx[q] += m * bx[q], vz[q] += m * bz[q];
                }
            }
            struct gp_fields_accum a = {b->nx,          b->nz, b->x0, b->z0, b->dx, b->dz,
                                        b->cell_volume, nf,    cnt,   vol,   vx,    vz};
            struct gp_fields_select sel = {b->phi_min,     b->shear_min,  b->layer_u_frac,
                                           b->feed_margin, b->end_margin, b->min_count};
            struct gp_fields_derived d;
            if (gp_fields_derive(&a, &sel, b->tumbler, b->L, b->r0, b->d_s, &d) ||
                pool_add(&p, d.s_c, d.s_phi, d.s_species, d.n_samples)) {
                gp_fields_derived_release(&d);
                rc = api->error(task, GP_ENOMEM, "out of memory in a bootstrap replicate");
                break;
            }
            gp_fields_derived_release(&d);
        }
        if (rc != GP_OK) break;
        struct gp_fitflux_fit fit;
        struct gp_fitflux_ceq ceq;
        rep[r] = NAN;
        if (gp_fitflux_ceq_samples(p.c, p.phi, p.sp, p.n, s->cfg->bin_width, w, &fit, &ceq) !=
                GP_FITFLUX_OK ||
            ceq.kind == GP_FITFLUX_CEQ_NONE) {
            br->nfail++;
            continue;
        }
        if (!ceq.interior) br->noninterior++;
        rep[r] = ceq.c_eq;
        api->progress(task, 0.1 + 0.85 * (double)(r + 1) / (double)R, NULL);
    }
    br->nrep = R;
    if (rc == GP_OK && gp_fitflux_interval(rep, R, s->cfg->boot_level, &br->iv) == GP_FITFLUX_OK)
        br->done = 1;
    else if (rc == GP_OK)
        api->log(task, GP_LOG_WARN, "bootstrap: fewer than 2 of %zu replicates gave a c_eq", R);
free_work:
    gsl_rng_free(rng);
    free(p.c), free(p.phi), free(p.sp);
    free(cnt), free(vol), free(vx), free(vz), free(rep), free(mult);
done:
    for (size_t i = 0; i < nin; i++) gp_fields_blocks_release(&B[i]);
    free(B);
    return rc;
}

static int fitflux_run(void *state)
{
    struct fitflux_state *s = state;
    const struct gp_host_api *api = s->api;
    struct gp_task *task = s->task;
    size_t nin = api->input_count(task, "fields"), n = 0, cap = 0;
    double *c = NULL, *phi = NULL, Rd = s->cfg->R_d, Rr = s->cfg->R_rho;
    int *sp = NULL, rc = GP_OK;
    json_t *feeds = json_array(), *root = NULL;
    struct gp_fitflux_bin *bins = NULL, *bl = NULL, *bs = NULL;
    for (size_t i = 0; i < nin; i++) {
        const char *path = api->input_path(task, "fields", i);
        struct gp_fields_file ff;
        char err[512];
        if (gp_fields_load(path, &ff, err, sizeof err)) {
            rc = api->error(task, GP_EFORMAT, "%s", err);
            goto done;
        }
        if (!(Rd > 0) && isfinite(ff.R_d)) Rd = ff.R_d;
        if (!(Rr > 0) && isfinite(ff.R_rho)) Rr = ff.R_rho;
        if (n + ff.n_samples > cap) {
            cap = 2 * (n + ff.n_samples) + 16;
            double *c2 = realloc(c, cap * sizeof *c), *p2 = realloc(phi, cap * sizeof *phi);
            int *s2 = realloc(sp, cap * sizeof *sp);
            if (c2) c = c2;
            if (p2) phi = p2;
            if (s2) sp = s2;
            if (!c2 || !p2 || !s2) {
                gp_fields_release(&ff);
                rc = api->error(task, GP_ENOMEM, "out of memory pooling samples");
                goto done;
            }
        }
        if (ff.n_samples) { /* c is still NULL when no input has samples yet */
            memcpy(c + n, ff.s_c, ff.n_samples * sizeof *c);
            memcpy(phi + n, ff.s_phi, ff.n_samples * sizeof *phi);
            memcpy(sp + n, ff.s_species, ff.n_samples * sizeof *sp);
            n += ff.n_samples;
        }
        json_array_append_new(feeds, json_pack("{s:f, s:I, s:s}", "c_bar",
                                               isfinite(ff.c_bar) ? ff.c_bar : -1.0,
                                               (const char *)"n_samples", (json_int_t)ff.n_samples,
                                               "task_key", ff.task_key));
        gp_fields_release(&ff);
    }
    if (n == 0) {
        rc = api->error(task, GP_EINVAL, "no flux samples in the %zu fields input(s)", nin);
        goto done;
    }
    size_t nb = gp_fitflux_nbins(s->cfg->bin_width), used = 0;
    bins = calloc(nb, sizeof *bins);
    bl = calloc(nb, sizeof *bl);
    bs = calloc(nb, sizeof *bs);
    double *cl = malloc(n * sizeof *cl), *pl = malloc(n * sizeof *pl);
    int *spl = malloc(n * sizeof *spl);
    if (!bins || !bl || !bs || !cl || !pl || !spl) {
        free(cl), free(pl), free(spl);
        rc = api->error(task, GP_ENOMEM, "out of memory for the bins");
        goto done;
    }
    gp_fitflux_bin_samples(c, phi, sp, n, s->cfg->bin_width, bins, &used);
    for (int which = 0; which < 2; which++) {
        size_t m = 0;
        for (size_t i = 0; i < n; i++)
            if (sp[i] == which) cl[m] = c[i], pl[m] = phi[i], spl[m++] = which;
        gp_fitflux_bin_samples(cl, pl, spl, m, s->cfg->bin_width, which ? bs : bl, NULL);
    }
    free(cl), free(pl), free(spl);
    enum gp_fitflux_weight w = !strcmp(s->cfg->weight, "invvar") ? GP_FITFLUX_WEIGHT_INVVAR
                               : !strcmp(s->cfg->weight, "none") ? GP_FITFLUX_WEIGHT_NONE
                                                                 : GP_FITFLUX_WEIGHT_COUNT;
    struct gp_fitflux_fit fit;
    int st = gp_fitflux_fit_bins(bins, nb, w, &fit);
    if (st != GP_FITFLUX_OK) {
        rc = api->error(task, GP_ENUMERIC, "flux fit failed on %zu samples: %s", used,
                        gp_fitflux_strerror(st));
        goto done;
    }
    struct gp_fitflux_ceq ceq;
    gp_fitflux_ceq(fit.A, fit.B, (const double(*)[2])fit.cov, &ceq);
    double p2 = gp_fitflux_phibar2(fit.A, fit.B);
    struct boot_result br;
    rc = fitflux_bootstrap(s, w, &br);
    if (rc != GP_OK) goto done;
    int wide = br.done && br.iv.hi - br.iv.lo > s->cfg->wide_width;
    if (wide)
        api->log(task, GP_LOG_WARN,
                 "c_eq interval [%.4f, %.4f] (%g %%) is wider than %g: the fit does not fix c_eq; "
                 "longer averaging windows or more feeds narrow it",
                 br.iv.lo, br.iv.hi, 100 * s->cfg->boot_level, s->cfg->wide_width);
    root = json_pack("{s:s, s:s, s:f, s:f, s:f, s:f, s:f, s:f, s:f, s:s, s:i, s:f, s:f, s:I, "
                     "s:f, s:s}",
                     "schema", "granpipe.fit/1", "task_key", api->task_key(task), "R_d",
                     Rd > 0 ? Rd : -1.0, "R_rho", Rr > 0 ? Rr : -1.0, "A", fit.A, "B", fit.B,
                     "se_A", fit.se_A, "se_B", fit.se_B, "cov_AB", fit.cov[0][1], "c_eq_kind",
                     kind_name(ceq.kind), "c_eq_kind_code", (int)ceq.kind, "se_c_eq", ceq.se,
                     "Phibar2", p2, "n_samples", (json_int_t)used, "bin_width", s->cfg->bin_width,
                     "weight", s->cfg->weight);
    json_object_set_new(root, "c_eq", isfinite(ceq.c_eq) ? json_real(ceq.c_eq) : json_null());
    if (br.done) {
        json_object_set_new(root, "c_eq_lo", json_real(br.iv.lo));
        json_object_set_new(root, "c_eq_hi", json_real(br.iv.hi));
        json_object_set_new(root, "c_eq_se", json_real(br.iv.se));
        json_object_set_new(root, "c_eq_median", json_real(br.iv.median));
        json_object_set_new(root, "c_eq_wide", json_boolean(wide));
        json_object_set_new(root, "bootstrap",
                            json_pack("{s:I, s:I, s:I, s:I, s:f, s:s}", "replicates",
                                      (json_int_t)br.nrep, "failed", (json_int_t)br.nfail,
                                      "noninterior", (json_int_t)br.noninterior, "blocks_min",
                                      (json_int_t)br.nblocks_min, "level", s->cfg->boot_level,
                                      "resampled", "time blocks"));
    }
    json_object_set_new(root, "bins", bins_json(bins, nb, 1.0));
    json_object_set_new(root, "bins_large", bins_json(bl, nb, 1.0));
    json_object_set_new(root, "bins_small", bins_json(bs, nb, -1.0)); /* raw phi_s sign */
    json_object_set_new(root, "inputs", feeds);
    feeds = NULL;
    const char *out = api->output_path(task, "fit");
    if (!out || json_dump_file(root, out, JSON_INDENT(1) | JSON_REAL_PRECISION(17))) {
        rc = api->error(task, GP_EIO, "cannot write the fit '%s'", out ? out : "(null)");
        goto done;
    }
    api->metric(task, "A", fit.A, "1");
    api->metric(task, "B", fit.B, "1");
    api->metric(task, "se_A", fit.se_A, "1");
    api->metric(task, "se_B", fit.se_B, "1");
    if (isfinite(ceq.c_eq)) api->metric(task, "c_eq", ceq.c_eq, "1");
    if (ceq.interior) api->metric(task, "se_c_eq", ceq.se, "1");
    api->metric(task, "c_eq_kind", (double)ceq.kind, "1");
    if (br.done) {
        api->metric(task, "c_eq_lo", br.iv.lo, "1");
        api->metric(task, "c_eq_hi", br.iv.hi, "1");
        api->metric(task, "c_eq_se", br.iv.se, "1");
        api->metric(task, "c_eq_wide", wide, "1");
        api->metric(task, "c_eq_boot_failed", (double)br.nfail / (double)br.nrep, "1");
    }
    api->metric(task, "Phibar2", p2, "1");
    api->metric(task, "n_samples", (double)used, "1");
    api->progress(task, 1.0, NULL);
done:
    json_decref(root);
    json_decref(feeds);
    free(bins), free(bl), free(bs), free(c), free(phi), free(sp);
    return rc;
}

static const struct gp_stage_desc fitflux_desc = {
    GP_STAGE_DESC_HEADER,
    .name = "fitflux",
    .version = "1.0.0",
    .cache_version = 2, /* 2: the time-block bootstrap adds c_eq_lo/hi/se/wide */
    .build_id = GP_BUILD_ID,
    .flags = GP_STAGE_DETERMINISTIC | GP_STAGE_USES_RNG,
    .summary = "joint least-squares fit of the segregation flux model, c_eq and Phibar^2",
    .params = fitflux_params,
    .cfg_size = sizeof(struct fitflux_cfg),
    .ports = fitflux_ports,
    .create = fitflux_create,
    .run = fitflux_run,
    .destroy = fitflux_destroy,
};

GP_EXPORT const struct gp_stage_desc *gp_stage_descriptor(uint32_t index)
{
    return index == 0 ? &fitflux_desc : NULL;
}
