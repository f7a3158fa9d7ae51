/*
 * mixture.c: the `mixture` stage. From the large-particle diameter d_l, the size ratio
 * R_d = d_l/d_s, the density ratio R_rho = rho_l/rho_s, the small-particle density rho_s and the
 * volume concentration c_l of large particles among the solids, it derives the species table that
 * the DEM stages fill their domains from: diameters, densities, masses, volume and number
 * fractions, and the particle counts that make up a given solid volume (docs/science.md §2), and
 * each species' size spread f: the DEM stages draw each particle's diameter uniformly from
 * d (1 +- f), d the species (mean, nominal) diameter (docs/dem-stages.md, "Size spread").
 *
 * Output `species` (JSON): {"schema": "granpipe.species/1", "c_l": .., "R_d": .., "R_rho": ..,
 * "solid_volume": .., "mean_diameter": .., "species": [{"name": "large", "diameter": ..,
 * "density": .., "mass": .., "volume_fraction": .., "number_fraction": .., "count": ..,
 * "size_spread": ..}, {..}]}. Large is species 0, small species 1. SI units throughout. The mass
 * is that of a particle of the nominal diameter; the number fractions and counts use the mean
 * particle volume pi/6 d^3 (1 + f^2).
 */
#include <granpipe/stage.h>

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

/* The default size spread (docs/dem-stages.md, "Size spread": bench/size-spread measures it). */
#define MIXTURE_SPREAD_DEFAULT "0.05"

struct mixture_cfg {
    double d_l;
    double R_d;
    double R_rho;
    double rho_s;
    double c_l;
    double solid_volume;
    struct gp_double_list size_spread; /* one value (both species) or two (large, small) */
};

struct species {
    const char *name;
    double diameter, density, mass, volume_fraction, number_fraction, size_spread;
    long long count;
};

struct mixture {
    const struct gp_host_api *api;
    struct gp_task *task;
    const struct mixture_cfg *cfg;
};

static const struct gp_param_spec mixture_params[] = {
    {.name = "d_l",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "3.0e-3",
     .max = 1.0,
     .unit = "m",
     .offset = offsetof(struct mixture_cfg, d_l),
     .description = "diameter of the large particles"},
    {.name = "R_d",
     .type = GP_PARAM_DOUBLE,
     .min = 1.0,
     .max = 10.0,
     .unit = "1",
     .offset = offsetof(struct mixture_cfg, R_d),
     .description = "size ratio d_l/d_s"},
    {.name = "R_rho",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .max = 100.0,
     .unit = "1",
     .offset = offsetof(struct mixture_cfg, R_rho),
     .description = "density ratio rho_l/rho_s"},
    {.name = "rho_s",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "1000",
     .max = 1.0e5,
     .unit = "kg m-3",
     .offset = offsetof(struct mixture_cfg, rho_s),
     .description = "density of the small particles"},
    {.name = "c_l",
     .type = GP_PARAM_DOUBLE,
     .max = 1.0,
     .unit = "1",
     .offset = offsetof(struct mixture_cfg, c_l),
     .description = "volume concentration of large particles among the solids"},
    {.name = "solid_volume",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "7.95e-5",
     .max = 10.0,
     .unit = "m3",
     .offset = offsetof(struct mixture_cfg, solid_volume),
     .description =
         "solid volume the particle counts fill (default: the paper's half-full 7.5 cm drum)"},
    {.name = "size_spread",
     .type = GP_PARAM_LIST,
     .flags = GP_PARAM_MAX_EXCL,
     .default_value = MIXTURE_SPREAD_DEFAULT,
     .max = 0.5,
     .unit = "1",
     .offset = offsetof(struct mixture_cfg, size_spread),
     .description =
         "size spread f: each particle's diameter is uniform in d (1 +- f); one value for both "
         "species or [large, small] (default: the smallest spread that removes the ordering of a "
         "monodisperse heap against flat walls, docs/dem-stages.md)"},
    {0},
};

static int mixture_check(const void *cfgp, char *msg, size_t n)
{
    const struct mixture_cfg *c = cfgp;
    if (c->size_spread.n < 1 || c->size_spread.n > 2) {
        snprintf(msg, n,
                 "size_spread takes one value (both species) or two (large, small), got %zu",
                 c->size_spread.n);
        return GP_EINVAL;
    }
    for (size_t i = 0; i < c->size_spread.n; i++) /* the host checks the range too */
        if (!(c->size_spread.v[i] >= 0 && c->size_spread.v[i] < 0.5)) {
            snprintf(msg, n, "size_spread %g outside [0, 0.5)", c->size_spread.v[i]);
            return GP_EINVAL;
        }
    return GP_OK;
}

static const struct gp_port_spec mixture_ports[] = {
    {"species", GP_PORT_OUT, 0, "species", "json",
     "species table: diameters, densities, masses, fractions and counts"},
    {0},
};

static double sphere_volume(double d)
{
    return M_PI * d * d * d / 6.0;
}

static void mixture_species(const struct mixture_cfg *cfg, struct species sp[2])
{
    double d_s = cfg->d_l / cfg->R_d, rho_l = cfg->R_rho * cfg->rho_s;
    double c[2] = {cfg->c_l, 1.0 - cfg->c_l};
    double d[2] = {cfg->d_l, d_s}, rho[2] = {rho_l, cfg->rho_s};
    double number[2], total = 0.0;
    for (int i = 0; i < 2; i++) {
        const double f = cfg->size_spread.v[cfg->size_spread.n > 1 ? i : 0];
        const double vmean = sphere_volume(d[i]) * (1 + f * f); /* E[d^3] of d uniform in d(1+-f) */
        sp[i].name = i == 0 ? "large" : "small";
        sp[i].diameter = d[i];
        sp[i].density = rho[i];
        sp[i].mass = rho[i] * sphere_volume(d[i]);
        sp[i].volume_fraction = c[i];
        sp[i].size_spread = f;
        number[i] = c[i] / vmean; /* particles per unit solid volume */
        total += number[i];
        sp[i].count = llround(c[i] * cfg->solid_volume / vmean);
    }
    for (int i = 0; i < 2; i++) sp[i].number_fraction = number[i] / total;
}

static int mixture_write(struct mixture *m, const struct species sp[2], double dbar)
{
    const struct gp_host_api *api = m->api;
    const char *path = api->output_path(m->task, "species");
    FILE *f = path ? fopen(path, "w") : NULL;
    if (!f) return api->error(m->task, GP_EIO, "cannot create the species table '%s'", path);
    fprintf(f,
            "{\"schema\": \"granpipe.species/1\", \"c_l\": %.17g, \"R_d\": %.17g, "
            "\"R_rho\": %.17g, \"solid_volume\": %.17g, \"mean_diameter\": %.17g,\n"
            " \"species\": [\n",
            m->cfg->c_l, m->cfg->R_d, m->cfg->R_rho, m->cfg->solid_volume, dbar);
    for (int i = 0; i < 2; i++)
        fprintf(f,
                "  {\"name\": \"%s\", \"diameter\": %.17g, \"density\": %.17g, \"mass\": %.17g, "
                "\"volume_fraction\": %.17g, \"number_fraction\": %.17g, \"count\": %lld, "
                "\"size_spread\": %.17g}%s\n",
                sp[i].name, sp[i].diameter, sp[i].density, sp[i].mass, sp[i].volume_fraction,
                sp[i].number_fraction, sp[i].count, sp[i].size_spread, i == 0 ? "," : "");
    fprintf(f, " ]}\n");
    if (ferror(f) | (fclose(f) != 0))
        return api->error(m->task, GP_EIO, "cannot write the species table '%s'", path);
    return GP_OK;
}

static int mixture_create(const struct gp_host_api *api, struct gp_task *task, const void *cfg,
                          void **state)
{
    struct mixture *m = api->calloc(task, 1, sizeof *m);
    if (!m) return api->error(task, GP_ENOMEM, "cannot allocate the mixture state");
    m->api = api;
    m->task = task;
    m->cfg = cfg;
    *state = m;
    return GP_OK;
}

static int mixture_run(void *state)
{
    struct mixture *m = state;
    const struct gp_host_api *api = m->api;
    struct species sp[2];
    mixture_species(m->cfg, sp);
    double dbar = sp[0].volume_fraction * sp[0].diameter + sp[1].volume_fraction * sp[1].diameter;
    int rc = mixture_write(m, sp, dbar);
    if (rc != GP_OK) return rc;
    api->metric(m->task, "d_s", sp[1].diameter, "m");
    api->metric(m->task, "rho_l", sp[0].density, "kg m-3");
    api->metric(m->task, "mean_diameter", dbar, "m");
    api->metric(m->task, "n_large", (double)sp[0].count, "1");
    api->metric(m->task, "n_small", (double)sp[1].count, "1");
    api->metric(m->task, "number_fraction_large", sp[0].number_fraction, "1");
    api->progress(m->task, 1.0, NULL);
    return GP_OK;
}

static void mixture_destroy(void *state)
{
    struct mixture *m = state;
    m->api->free(m->task, m);
}

static const struct gp_stage_desc mixture_desc = {
    GP_STAGE_DESC_HEADER,
    .name = "mixture",
    .version = "1.0.0",
    .cache_version =
        2, /* 2: species table gains size_spread (default > 0); counts by mean volume */
    .build_id = GP_BUILD_ID,
    .flags = GP_STAGE_DETERMINISTIC,
    .summary = "species table of a size+density bidisperse mixture and its particle counts",
    .params = mixture_params,
    .cfg_size = sizeof(struct mixture_cfg),
    .ports = mixture_ports,
    .check = mixture_check,
    .create = mixture_create,
    .run = mixture_run,
    .destroy = mixture_destroy,
};

GP_EXPORT const struct gp_stage_desc *gp_stage_descriptor(uint32_t index);
GP_EXPORT const struct gp_stage_desc *gp_stage_descriptor(uint32_t index)
{
    return index == 0 ? &mixture_desc : NULL;
}
