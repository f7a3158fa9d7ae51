/*
 * continuum_stage.c: the `continuum` stage. Drives the continuum core (docs/science.md §7) with the
 * fitted A, B of a `fit` artifact: heap steady solve (deposit in 50 bins, sigma_hat) or tumbler
 * run (core concentration series). With a `fields` input and from_fields = true, the heap's
 * delta, k, q0, L, d_s and c_bar (tumbler: r0, delta0, omega, d_s, c_bar) are taken from the
 * values the bin stage measured. Output: a `fields` artifact of source "continuum".
 */
#include <granpipe/stage.h>

#include "continuum_core.h"
#include "gp_stageio.h"

#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

struct continuum_cfg {
    const char *flow;
    double c_bar, L, delta, k, q0, d_s;
    double r0, delta0, omega, rotations;
    int64_t nx, nz, nsamples;
    const char *init;
    double D_coef;
    int from_fields;
};

struct continuum_state {
    const struct gp_host_api *api;
    struct gp_task *task;
    const struct continuum_cfg *cfg;
};

#define OFF(f) offsetof(struct continuum_cfg, f)
static const struct gp_param_spec continuum_params[] = {
    {.name = "flow",
     .type = GP_PARAM_ENUM,
     .default_value = "heap",
     .unit = "",
     .choices = "heap|tumbler",
     .offset = OFF(flow),
     .description = "geometry"},
    {.name = "c_bar",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0.2",
     .max = 1,
     .unit = "1",
     .offset = OFF(c_bar),
     .description = "feed (heap) or overall (tumbler) large-particle concentration"},
    {.name = "L",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.52",
     .max = 100,
     .unit = "m",
     .offset = OFF(L),
     .description = "heap: flowing-layer length"},
    {.name = "delta",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.015",
     .max = 10,
     .unit = "m",
     .offset = OFF(delta),
     .description = "heap: flowing-layer thickness"},
    {.name = "k",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "2.3",
     .max = 50,
     .unit = "1",
     .offset = OFF(k),
     .description = "heap: exponential decay constant of u(z)"},
    {.name = "q0",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.002",
     .max = 10,
     .unit = "m2 s-1",
     .offset = OFF(q0),
     .description = "heap: 2D flow rate entering the layer"},
    {.name = "d_s",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "1.5e-3",
     .max = 1,
     .unit = "m",
     .offset = OFF(d_s),
     .description = "small-particle diameter"},
    {.name = "r0",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.075",
     .max = 10,
     .unit = "m",
     .offset = OFF(r0),
     .description = "tumbler: drum radius"},
    {.name = "delta0",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.3",
     .max = 1,
     .unit = "1",
     .offset = OFF(delta0),
     .description = "tumbler: flowing-layer depth at the midpoint, over r0"},
    {.name = "omega",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "1.0471975511965976",
     .max = 1e3,
     .unit = "s-1",
     .offset = OFF(omega),
     .description = "tumbler: rotation rate (rad s-1)"},
    {.name = "rotations",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "20",
     .max = 1e4,
     .unit = "1",
     .offset = OFF(rotations),
     .description = "tumbler: revolutions to run"},
    {.name = "nx",
     .type = GP_PARAM_INT,
     .default_value = "200",
     .min = 8,
     .max = 1e5,
     .unit = "1",
     .offset = OFF(nx),
     .description = "cells along x"},
    {.name = "nz",
     .type = GP_PARAM_INT,
     .default_value = "50",
     .min = 4,
     .max = 1e5,
     .unit = "1",
     .offset = OFF(nz),
     .description = "cells along z"},
    {.name = "nsamples",
     .type = GP_PARAM_INT,
     .default_value = "200",
     .min = 1,
     .max = 1e6,
     .unit = "1",
     .offset = OFF(nsamples),
     .description = "tumbler: core samples over the run"},
    {.name = "init",
     .type = GP_PARAM_ENUM,
     .default_value = "mixed",
     .unit = "",
     .choices = "mixed|small_core|large_core",
     .offset = OFF(init),
     .description = "tumbler: initial state"},
    {.name = "D_coef",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.042",
     .max = 10,
     .unit = "1",
     .offset = OFF(D_coef),
     .description = "diffusion prefactor in D = D_coef gammadot dbar^2"},
    {.name = "from_fields",
     .type = GP_PARAM_BOOL,
     .default_value = "true",
     .max = 1,
     .unit = "",
     .offset = OFF(from_fields),
     .description = "take geometry and c_bar measured by bin from the fields input when connected"},
    {0},
};

static const struct gp_port_spec continuum_ports[] = {
    {"fit", GP_PORT_IN, 0, "fit", "json", "fitted A, B (and R_d, R_rho)"},
    {"fields", GP_PORT_IN, GP_PORT_OPTIONAL, "fields", "h5",
     "DEM fields whose measured delta, k, q0, L (or r0, delta0, omega) drive the model"},
    {"fields_out", GP_PORT_OUT, 0, "fields", "h5", "continuum fields, deposit or core series"},
    {0},
};

static int continuum_create(const struct gp_host_api *api, struct gp_task *task, const void *cfg,
                            void **state)
{
    struct continuum_state *s = api->calloc(task, 1, sizeof *s);
    if (!s) return api->error(task, GP_ENOMEM, "cannot allocate the continuum state");
    s->api = api, s->task = task, s->cfg = cfg;
    *state = s;
    return GP_OK;
}

static void continuum_destroy(void *state)
{
    struct continuum_state *s = state;
    s->api->free(s->task, s);
}

static void pick(double *dst, double v)
{
    if (isfinite(v) && v > 0) *dst = v;
}

static int write_common(hid_t f, const struct gp_host_api *api, struct gp_task *task,
                        const char *frame, double c_bar, double R_d, double R_rho, double d_s,
                        double A, double B)
{
    int e = gp_h5_provenance(f, "continuum", api->task_key(task), api->host_version(task),
                             "granpipe.fields/1");
    double z = 0;
    if (!gp_h5_exists(f, "/fields")) e |= gp_h5_write_1d(f, "/fields/_", 1, &z, NULL);
    e |= gp_h5_set_attr_string(f, "/fields", "frame", frame);
    e |= gp_h5_set_attr_string(f, "/fields", "source", "continuum");
    e |= gp_h5_set_attr_double(f, "/fields", "c_bar", c_bar);
    if (isfinite(R_d)) e |= gp_h5_set_attr_double(f, "/fields", "R_d", R_d);
    if (isfinite(R_rho)) e |= gp_h5_set_attr_double(f, "/fields", "R_rho", R_rho);
    e |= gp_h5_set_attr_double(f, "/fields", "d_s", d_s);
    e |= gp_h5_set_attr_double(f, "/fields", "A", A);
    e |= gp_h5_set_attr_double(f, "/fields", "B", B);
    return e;
}

static int run_heap(struct continuum_state *s, const struct gp_fields_file *ff, double A, double B,
                    double R_d, double R_rho)
{
    const struct gp_host_api *api = s->api;
    const struct continuum_cfg *cfg = s->cfg;
    struct gp_continuum_heap_params p;
    gp_continuum_heap_params_default(&p);
    p.L = cfg->L, p.delta = cfg->delta, p.k = cfg->k, p.q0 = cfg->q0, p.d_s = cfg->d_s;
    p.c_feed = cfg->c_bar;
    if (ff) {
        pick(&p.L, ff->L), pick(&p.delta, ff->delta), pick(&p.k, ff->k), pick(&p.q0, ff->q0);
        pick(&p.d_s, ff->d_s);
        if (isfinite(ff->c_bar)) p.c_feed = ff->c_bar;
    }
    p.R_d = isfinite(R_d) && R_d >= 1 ? R_d : 1, p.A = A, p.B = B, p.D_coef = cfg->D_coef;
    p.nx = (size_t)cfg->nx, p.nz = (size_t)cfg->nz;
    struct gp_continuum_heap_result r;
    int st = gp_continuum_heap_solve(&p, &r);
    if (st)
        return api->error(s->task, GP_ENUMERIC, "heap solve failed: %s", gp_continuum_strerror(st));
    const char *path = api->output_path(s->task, "fields_out");
    hid_t f = gp_h5_create(path);
    int e = f < 0;
    if (!e) {
        double *c = malloc(r.nx * r.nz * sizeof *c), xe[GP_FITFLUX_SIGMA_NBINS + 1];
        for (size_t i = 0; c && i < r.nx; i++)
            for (size_t j = 0; j < r.nz; j++) c[j * r.nx + i] = r.c[i * r.nz + j];
        hsize_t d[2] = {r.nz, r.nx};
        for (int k = 0; k <= GP_FITFLUX_SIGMA_NBINS; k++) xe[k] = p.L * k / GP_FITFLUX_SIGMA_NBINS;
        e |= !c;
        e |= gp_h5_write_1d(f, "/fields/x", r.nx, r.x, "m");
        e |= gp_h5_write_1d(f, "/fields/z", r.nz, r.z, "m");
        if (c) e |= gp_h5_write(f, "/fields/c", H5T_NATIVE_DOUBLE, 2, d, c, "1");
        e |= gp_h5_write_1d(f, "/deposit/c_dep", r.nx, r.c_dep, "1");
        e |= gp_h5_write_1d(f, "/deposit/x_edges", GP_FITFLUX_SIGMA_NBINS + 1, xe, "m");
        e |= gp_h5_write_1d(f, "/deposit/c", GP_FITFLUX_SIGMA_NBINS, r.c_bins, "1");
        e |= write_common(f, api, s->task, "heap", p.c_feed, R_d, R_rho, p.d_s, A, B);
        const char *g = "/fields";
        e |= gp_h5_set_attr_double(f, g, "L", p.L) | gp_h5_set_attr_double(f, g, "delta", p.delta);
        e |= gp_h5_set_attr_double(f, g, "k", p.k) | gp_h5_set_attr_double(f, g, "q0", p.q0);
        e |= gp_h5_set_attr_double(f, g, "sigma_hat", r.sigma.sigma_hat);
        e |= gp_h5_set_attr_double(f, g, "sigma_hat_sqrt", r.sigma.sigma_hat_sqrt);
        e |= gp_h5_set_attr_double(f, g, "mass_error", r.mass_error);
        free(c);
        e |= H5Fclose(f) < 0;
    }
    api->metric(s->task, "sigma_hat", r.sigma.sigma_hat, "1");
    api->metric(s->task, "sigma_hat_sqrt", r.sigma.sigma_hat_sqrt, "1");
    api->metric(s->task, "mass_error", r.mass_error, "1");
    api->metric(s->task, "residual", r.residual, "1");
    gp_continuum_heap_result_release(&r);
    if (e) return api->error(s->task, GP_EIO, "cannot write '%s'", path ? path : "?");
    return GP_OK;
}

static int run_tumbler(struct continuum_state *s, const struct gp_fields_file *ff, double A,
                       double B, double R_d, double R_rho)
{
    const struct gp_host_api *api = s->api;
    const struct continuum_cfg *cfg = s->cfg;
    struct gp_continuum_tumbler_params p;
    gp_continuum_tumbler_params_default(&p);
    p.r0 = cfg->r0, p.delta0 = cfg->delta0 * cfg->r0, p.omega = cfg->omega, p.d_s = cfg->d_s;
    p.c_mean = cfg->c_bar;
    if (ff) {
        pick(&p.r0, ff->r0), pick(&p.d_s, ff->d_s);
        if (isfinite(ff->delta0) && ff->delta0 > 0)
            p.delta0 = ff->delta0;
        else
            p.delta0 = cfg->delta0 * p.r0;
        if (isfinite(ff->omega) && ff->omega != 0) p.omega = fabs(ff->omega);
        if (isfinite(ff->c_bar)) p.c_mean = ff->c_bar;
    }
    p.R_d = isfinite(R_d) && R_d >= 1 ? R_d : 1, p.A = A, p.B = B, p.D_coef = cfg->D_coef;
    p.nx = (size_t)cfg->nx, p.nz = (size_t)cfg->nz;
    p.init = !strcmp(cfg->init, "small_core")   ? GP_CONTINUUM_INIT_SMALL_CORE
             : !strcmp(cfg->init, "large_core") ? GP_CONTINUUM_INIT_LARGE_CORE
                                                : GP_CONTINUUM_INIT_MIXED;
    size_t ns = (size_t)cfg->nsamples;
    double *tr = calloc(ns + 1, sizeof *tr), *cc = calloc(ns + 1, sizeof *cc);
    double *tt = calloc(ns + 1, sizeof *tt);
    struct gp_continuum_tumbler *fin = NULL;
    if (!tr || !cc || !tt) {
        free(tr), free(cc), free(tt);
        return api->error(s->task, GP_ENOMEM, "out of memory for the core series");
    }
    double m0 = NAN;
    {
        struct gp_continuum_tumbler *t0 = gp_continuum_tumbler_create(&p, NULL);
        if (t0) m0 = gp_continuum_tumbler_mass(t0);
        gp_continuum_tumbler_destroy(t0);
    }
    int st = gp_continuum_tumbler_run(&p, cfg->rotations, ns, tr, cc, &fin);
    if (st) {
        free(tr), free(cc), free(tt);
        return api->error(s->task, GP_ENUMERIC, "tumbler run failed: %s",
                          gp_continuum_strerror(st));
    }
    for (size_t k = 0; k <= ns; k++) tt[k] = tr[k] * 2 * M_PI / p.omega;
    size_t first = (size_t)floor(0.75 * (double)(ns + 1));
    double sum = 0;
    size_t n = 0;
    for (size_t k = first; k <= ns; k++)
        if (isfinite(cc[k])) sum += cc[k], n++;
    double c_core = n ? sum / (double)n : NAN, m1 = gp_continuum_tumbler_mass(fin);
    double mass_error = m0 > 0 ? (m1 - m0) / m0 : 0;
    /* profile along x = 0 */
    size_t np = fin->nz;
    double *pz = calloc(np, sizeof *pz), *pc = calloc(np, sizeof *pc);
    size_t m = 0;
    for (size_t j = 0; pz && pc && j < np; j++) {
        double z = -p.r0 + (j + 0.5) * fin->dz, c = gp_continuum_tumbler_sample(fin, 0, z);
        if (isfinite(c)) pz[m] = z, pc[m++] = c;
    }
    const char *path = api->output_path(s->task, "fields_out");
    hid_t f = gp_h5_create(path);
    int e = f < 0;
    if (!e) {
        hsize_t d[2] = {fin->nz, fin->nx};
        e |= gp_h5_write(f, "/fields/c", H5T_NATIVE_DOUBLE, 2, d, fin->c, "1");
        e |= gp_h5_write_1d(f, "/profile/z", m, pz, "m");
        e |= gp_h5_write_1d(f, "/profile/c", m, pc, "1");
        e |= gp_h5_write_1d(f, "/profile/core/time", ns + 1, tt, "s");
        e |= gp_h5_write_1d(f, "/profile/core/rotations", ns + 1, tr, "1");
        e |= gp_h5_write_1d(f, "/profile/core/c", ns + 1, cc, "1");
        e |= write_common(f, api, s->task, "tumbler", p.c_mean, R_d, R_rho, p.d_s, A, B);
        e |= gp_h5_set_attr_double(f, "/fields", "r0", p.r0);
        e |= gp_h5_set_attr_double(f, "/fields", "delta0", p.delta0);
        e |= gp_h5_set_attr_double(f, "/fields", "omega", p.omega);
        if (isfinite(c_core)) e |= gp_h5_set_attr_double(f, "/fields", "c_core", c_core);
        e |= gp_h5_set_attr_double(f, "/fields", "mass_error", mass_error);
        e |= H5Fclose(f) < 0;
    }
    if (isfinite(c_core)) api->metric(s->task, "c_core", c_core, "1");
    api->metric(s->task, "mass_error", mass_error, "1");
    api->metric(s->task, "steps", (double)fin->nsteps, "1");
    gp_continuum_tumbler_destroy(fin);
    free(tr), free(cc), free(tt), free(pz), free(pc);
    if (e) return api->error(s->task, GP_EIO, "cannot write '%s'", path ? path : "?");
    return GP_OK;
}

static int continuum_run(void *state)
{
    struct continuum_state *s = state;
    const struct gp_host_api *api = s->api;
    const char *fp = api->input_path(s->task, "fit", 0);
    json_error_t je;
    json_t *j = json_load_file(fp, 0, &je);
    if (!j) return api->error(s->task, GP_EFORMAT, "cannot read the fit '%s': %s", fp, je.text);
    double A = json_number_value(json_object_get(j, "A"));
    double B = json_number_value(json_object_get(j, "B"));
    json_t *jr = json_object_get(j, "R_d"), *jq = json_object_get(j, "R_rho");
    double R_d = jr ? json_number_value(jr) : NAN, R_rho = jq ? json_number_value(jq) : NAN;
    int ok = json_is_number(json_object_get(j, "A")) && json_is_number(json_object_get(j, "B"));
    json_decref(j);
    if (!ok) return api->error(s->task, GP_EFORMAT, "fit '%s' has no numbers A and B", fp);
    struct gp_fields_file ff, *pff = NULL;
    if (s->cfg->from_fields && api->input_count(s->task, "fields") > 0) {
        char err[512];
        if (gp_fields_load(api->input_path(s->task, "fields", 0), &ff, err, sizeof err))
            return api->error(s->task, GP_EFORMAT, "%s", err);
        pff = &ff;
    }
    int rc = !strcmp(s->cfg->flow, "tumbler") ? run_tumbler(s, pff, A, B, R_d, R_rho)
                                              : run_heap(s, pff, A, B, R_d, R_rho);
    if (pff) gp_fields_release(pff);
    api->progress(s->task, 1.0, NULL);
    return rc;
}

static const struct gp_stage_desc continuum_desc = {
    GP_STAGE_DESC_HEADER,
    .name = "continuum",
    .version = "1.0.0",
    .cache_version = 1,
    .build_id = GP_BUILD_ID,
    .flags = GP_STAGE_DETERMINISTIC,
    .summary = "advection-diffusion-segregation model of the heap or tumbler driven by A, B",
    .params = continuum_params,
    .cfg_size = sizeof(struct continuum_cfg),
    .ports = continuum_ports,
    .create = continuum_create,
    .run = continuum_run,
    .destroy = continuum_destroy,
};

GP_EXPORT const struct gp_stage_desc *gp_stage_descriptor(uint32_t index)
{
    return index == 0 ? &continuum_desc : NULL;
}
