/*
 * fitflux_stage.c: the `fitflux` stage. Pools the flux samples of every connected `fields`
 * artifact (fan-in over feed concentrations), bins them in c_l, fits
 * Phi(c) = A c(1-c) + B c(1-c)^2 jointly to both species with the fitflux core, and writes the
 * `fit` artifact (docs/formats.md) with A, B, their errors, c_eq (labelled), Phibar^2, the pooled
 * bins and the per-species bins for figures. Figures are drawn by the report stage.
 */
#include <granpipe/stage.h>

#include "fitflux_core.h"
#include "gp_stageio.h"

#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

struct fitflux_cfg {
    double bin_width;
    const char *weight;
    double R_d, R_rho;
};

struct fitflux_state {
    const struct gp_host_api *api;
    struct gp_task *task;
    const struct fitflux_cfg *cfg;
};

#define OFF(f) offsetof(struct fitflux_cfg, f)
static const struct gp_param_spec fitflux_params[] = {
    {"bin_width", GP_PARAM_DOUBLE, GP_PARAM_MIN_EXCL, "0.02", 0, 0.5, "1", NULL, OFF(bin_width),
     "width of the c_l bins the samples are averaged in"},
    {"weight", GP_PARAM_ENUM, 0, "count", 0, 0, "", "count|invvar|none", OFF(weight),
     "least-squares weights of the bin means (docs/numerics.md)"},
    {"R_d", GP_PARAM_DOUBLE, 0, "0", 0, 100, "1", NULL, OFF(R_d),
     "size ratio written to the fit; 0 takes it from the fields files"},
    {"R_rho", GP_PARAM_DOUBLE, 0, "0", 0, 1000, "1", NULL, OFF(R_rho),
     "density ratio written to the fit; 0 takes it from the fields files"},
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
    root = json_pack("{s:s, s:s, s:f, s:f, s:f, s:f, s:f, s:f, s:f, s:s, s:i, s:f, s:f, s:I, "
                     "s:f, s:s}",
                     "schema", "granpipe.fit/1", "task_key", api->task_key(task), "R_d",
                     Rd > 0 ? Rd : -1.0, "R_rho", Rr > 0 ? Rr : -1.0, "A", fit.A, "B", fit.B,
                     "se_A", fit.se_A, "se_B", fit.se_B, "cov_AB", fit.cov[0][1], "c_eq_kind",
                     kind_name(ceq.kind), "c_eq_kind_code", (int)ceq.kind, "se_c_eq", ceq.se,
                     "Phibar2", p2, "n_samples", (json_int_t)used, "bin_width", s->cfg->bin_width,
                     "weight", s->cfg->weight);
    json_object_set_new(root, "c_eq", isfinite(ceq.c_eq) ? json_real(ceq.c_eq) : json_null());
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
    .cache_version = 1,
    .build_id = GP_BUILD_ID,
    .flags = GP_STAGE_DETERMINISTIC,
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
