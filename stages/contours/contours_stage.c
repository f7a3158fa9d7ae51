/*
 * contours_stage.c: the `contours` stage. Reads every connected `fit` (fan-in over R_d, R_rho),
 * builds the A, B surfaces with both methods of the contours core (thin-plate spline and the
 * constrained cubic, when there are >= 9 points), fills a fine grid of c_eq, se(c_eq) and
 * Phibar^2, draws iso-c_eq lines and the minimum-segregation curve, fits the paper's iso-cubics
 * (each level's contour points of the TPS c_eq grid fitted by a cubic through (1, 1)), and
 * writes the `table` artifact (docs/formats.md) that `granpipe design` rebuilds its model from.
 * Every iso-line in the table names the method that drew it.
 */
#include <granpipe/stage.h>

#include "contours_core.h"

#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

struct contours_cfg {
    const char *method;
    double smoothing;
    int64_t nx, ny, n_minseg;
    struct gp_double_list levels;
};

struct contours_state {
    const struct gp_host_api *api;
    struct gp_task *task;
    const struct contours_cfg *cfg;
};

/* vertices of a tabulated iso-cubic, from (1, 1) to its farthest contour point */
#define ISO_SAMPLES 41

#define OFF(f) offsetof(struct contours_cfg, f)
static const struct gp_param_spec contours_params[] = {
    {.name = "method",
     .type = GP_PARAM_ENUM,
     .default_value = "tps",
     .unit = "",
     .choices = "tps|cubic|iso_cubic",
     .offset = OFF(method),
     .description =
         "primary method (the design command uses it): thin-plate spline or cubic surface of A, B, "
         "or cubic iso-lines through (1, 1) fitted to the tps c_eq; all are tabulated"},
    {.name = "smoothing",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0",
     .max = 1e3,
     .unit = "1",
     .offset = OFF(smoothing),
     .description = "thin-plate-spline regularisation lambda (0 interpolates exactly)"},
    {.name = "nx",
     .type = GP_PARAM_INT,
     .default_value = "81",
     .min = 2,
     .max = 2001,
     .unit = "1",
     .offset = OFF(nx),
     .description = "grid vertices along R_d"},
    {.name = "ny",
     .type = GP_PARAM_INT,
     .default_value = "81",
     .min = 2,
     .max = 2001,
     .unit = "1",
     .offset = OFF(ny),
     .description = "grid vertices along R_rho"},
    {.name = "n_minseg",
     .type = GP_PARAM_INT,
     .default_value = "41",
     .min = 2,
     .max = 10001,
     .unit = "1",
     .offset = OFF(n_minseg),
     .description = "R_rho rows on which the minimum-segregation R_d is sought"},
    {.name = "levels",
     .type = GP_PARAM_LIST,
     .default_value = "[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]",
     .max = 1,
     .unit = "1",
     .offset = OFF(levels),
     .description = "c_eq values of the iso-lines"},
    {0},
};

static const struct gp_port_spec contours_ports[] = {
    {"fit", GP_PORT_IN, GP_PORT_MANY, "fit", "json", "flux fits, one per (R_d, R_rho)"},
    {"table", GP_PORT_OUT, 0, "table", "json",
     "points, c_eq and Phibar^2 grids, iso-lines and the minimum-segregation curve"},
    {0},
};

static int contours_create(const struct gp_host_api *api, struct gp_task *task, const void *cfg,
                           void **state)
{
    struct contours_state *s = api->calloc(task, 1, sizeof *s);
    if (!s) return api->error(task, GP_ENOMEM, "cannot allocate the contours state");
    s->api = api, s->task = task, s->cfg = cfg;
    *state = s;
    return GP_OK;
}

static void contours_destroy(void *state)
{
    struct contours_state *s = state;
    s->api->free(s->task, s);
}

static json_t *num(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

static json_t *arr(const double *v, size_t n)
{
    json_t *a = json_array();
    for (size_t i = 0; i < n; i++) json_array_append_new(a, num(v[i]));
    return a;
}

/* One surface method's entry of "methods". With keep non-NULL the filled grid is handed over
   to *keep (the iso-cubics are fitted to it) instead of released. */
static json_t *method_json(const struct contours_state *s, struct gp_contours_model *mod,
                           const char *name, double *Rd0, double *Rd1, double *Rr0, double *Rr1,
                           struct gp_contours_grid *keep)
{
    const struct contours_cfg *cfg = s->cfg;
    struct gp_contours_grid g;
    memset(&g, 0, sizeof g);
    size_t nx = (size_t)cfg->nx, ny = (size_t)cfg->ny;
    if (gp_contours_grid_fill(mod, nx, ny, *Rd0, *Rd1, *Rr0, *Rr1, 1, &g)) return NULL;
    json_t *o = json_object();
    json_object_set_new(o, "method", json_string(name));
    json_t *grid =
        json_pack("{s:I, s:I, s:f, s:f, s:f, s:f}", "nx", (json_int_t)nx, "ny", (json_int_t)ny,
                  "R_d0", *Rd0, "R_d1", *Rd1, "R_rho0", *Rr0, "R_rho1", *Rr1);
    json_object_set_new(grid, "A", arr(g.A, nx * ny));
    json_object_set_new(grid, "B", arr(g.B, nx * ny));
    json_object_set_new(grid, "c_eq", arr(g.ceq, nx * ny));
    json_object_set_new(grid, "se_c_eq", arr(g.se_ceq, nx * ny));
    json_object_set_new(grid, "Phibar2", arr(g.phibar2, nx * ny));
    json_object_set_new(o, "grid", grid);
    json_t *iso = json_array();
    for (size_t l = 0; l < cfg->levels.n; l++) {
        struct gp_contours_polylines pl;
        memset(&pl, 0, sizeof pl);
        if (gp_contours_grid_isolines(&g, cfg->levels.v[l], &pl)) continue;
        json_t *lines = json_array();
        for (size_t k = 0; k < pl.n; k++)
            json_array_append_new(lines, json_pack("{s:o, s:o, s:b, s:s}", "R_d",
                                                   arr(pl.lines[k].x, pl.lines[k].n), "R_rho",
                                                   arr(pl.lines[k].y, pl.lines[k].n), "closed",
                                                   pl.lines[k].closed, "method", name));
        json_array_append_new(iso, json_pack("{s:f, s:s, s:o}", "level", cfg->levels.v[l], "method",
                                             name, "lines", lines));
        gp_contours_polylines_release(&pl);
    }
    json_object_set_new(o, "isolines", iso);
    json_t *mr = json_array(), *md = json_array(), *mp = json_array();
    for (int64_t k = 0; k < cfg->n_minseg; k++) {
        double Rr = *Rr0 + (*Rr1 - *Rr0) * (double)k / (double)(cfg->n_minseg - 1), Rd, p2;
        if (gp_contours_minseg_Rd(mod, Rr, &Rd, &p2) != GP_CONTOURS_OK) continue;
        json_array_append_new(mr, json_real(Rr));
        json_array_append_new(md, json_real(Rd));
        json_array_append_new(mp, json_real(p2));
    }
    json_object_set_new(o, "minseg",
                        json_pack("{s:o, s:o, s:o}", "R_rho", mr, "R_d", md, "Phibar2", mp));
    if (keep)
        *keep = g;
    else
        gp_contours_grid_release(&g);
    return o;
}

/* The iso_cubic entry of "methods": per level, the cubic through (1, 1) fitted to the contour
   points of the tps grid g (the zero contour of A + B (1 - level), i.e. c_eq = level), tabulated as
   a line with its fit; the grid and the minimum-segregation curve are those of the tps surface
   (shared with its entry). *rms_max is the largest rms residual over the fitted levels. */
static json_t *iso_cubic_json(const struct contours_state *s, const struct gp_contours_grid *g,
                              json_t *tps, double *rms_max)
{
    const struct contours_cfg *cfg = s->cfg;
    json_t *o = json_pack("{s:s, s:s, s:O, s:O}", "method", "iso_cubic", "surface", "tps", "grid",
                          json_object_get(tps, "grid"), "minseg", json_object_get(tps, "minseg"));
    json_t *iso = json_array();
    *rms_max = 0.0;
    for (size_t l = 0; l < cfg->levels.n; l++) {
        double level = cfg->levels.v[l];
        struct gp_contours_isofit fit;
        json_t *lines = json_array(), *fj = json_null();
        if (gp_contours_isofit_surface(g, level, &fit) == GP_CONTOURS_OK) {
            double x[ISO_SAMPLES], y[ISO_SAMPLES];
            for (int k = 0; k < ISO_SAMPLES; k++)
                gp_contours_isofit_point(&fit, fit.t_max * k / (ISO_SAMPLES - 1), &x[k], &y[k]);
            json_array_append_new(
                lines, json_pack("{s:o, s:o, s:b, s:s}", "R_d", arr(x, ISO_SAMPLES), "R_rho",
                                 arr(y, ISO_SAMPLES), "closed", 0, "method", "iso_cubic"));
            json_decref(fj);
            fj = json_pack("{s:s, s:o, s:f, s:f, s:I, s:f, s:f, s:f, s:o, s:o}", "independent",
                           fit.axis == GP_CONTOURS_ISO_RD ? "R_d" : "R_rho", "coefficients",
                           arr(fit.a, 3), "t_min", fit.t_min, "t_max", fit.t_max, "n_points",
                           (json_int_t)fit.n_points, "rms", fit.rms, "max_abs", fit.max_abs,
                           "rms_rel", fit.rms_rel, "rms_dc_eq", num(fit.rms_dc_eq), "max_dc_eq",
                           num(fit.max_dc_eq));
            *rms_max = fmax(*rms_max, fit.rms);
        }
        json_array_append_new(iso, json_pack("{s:f, s:s, s:o, s:o}", "level", level, "method",
                                             "iso_cubic", "lines", lines, "fit", fj));
    }
    json_object_set_new(o, "isolines", iso);
    return o;
}

static int contours_run(void *state)
{
    struct contours_state *s = state;
    const struct gp_host_api *api = s->api;
    struct gp_task *task = s->task;
    size_t n = api->input_count(task, "fit");
    struct gp_contours_point *pts = calloc(n + 1, sizeof *pts);
    json_t *rows = json_array(), *root = NULL;
    struct gp_contours_model *tps = NULL, *cub = NULL;
    int rc = GP_OK, st = 0;
    if (!pts) return api->error(task, GP_ENOMEM, "out of memory");
    for (size_t i = 0; i < n; i++) {
        const char *path = api->input_path(task, "fit", i);
        json_error_t je;
        json_t *j = json_load_file(path, 0, &je);
        if (!j) {
            rc = api->error(task, GP_EFORMAT, "cannot read the fit '%s': %s", path, je.text);
            goto done;
        }
        struct gp_contours_point *p = &pts[i];
        p->Rd = json_number_value(json_object_get(j, "R_d"));
        p->Rrho = json_number_value(json_object_get(j, "R_rho"));
        p->A = json_number_value(json_object_get(j, "A"));
        p->B = json_number_value(json_object_get(j, "B"));
        p->se_A = json_number_value(json_object_get(j, "se_A"));
        p->se_B = json_number_value(json_object_get(j, "se_B"));
        p->cov_AB = json_number_value(json_object_get(j, "cov_AB"));
        const char *key = json_string_value(json_object_get(j, "task_key"));
        if (!(p->Rd >= 1) || !(p->Rrho >= 1)) {
            json_decref(j);
            rc = api->error(task, GP_EFORMAT,
                            "fit '%s' has no usable R_d, R_rho (>= 1): set them in fitflux", path);
            goto done;
        }
        struct gp_fitflux_ceq ceq;
        gp_fitflux_ceq(p->A, p->B, NULL, &ceq);
        json_array_append_new(rows, json_pack("[f, f, f, f, f, f, f, o, i, f, s]", p->Rd, p->Rrho,
                                              p->A, p->B, p->se_A, p->se_B, p->cov_AB,
                                              num(ceq.c_eq), (int)ceq.kind,
                                              gp_fitflux_phibar2(p->A, p->B), key ? key : ""));
        json_decref(j);
    }
    tps = gp_contours_model_create(pts, n, GP_CONTOURS_TPS, s->cfg->smoothing, &st);
    if (!tps) {
        rc = api->error(task, GP_ENUMERIC, "cannot build the surfaces from %zu fits: %s", n,
                        gp_contours_strerror(st));
        goto done;
    }
    if (n >= 9) cub = gp_contours_model_create(pts, n, GP_CONTOURS_CUBIC, 0, &st);
    if (!strcmp(s->cfg->method, "cubic") && !cub) {
        rc = api->error(task, GP_EINVAL, "method 'cubic' needs >= 9 non-degenerate fits, got %zu",
                        n);
        goto done;
    }
    double Rd0, Rd1, Rr0, Rr1;
    gp_contours_model_bounds(tps, &Rd0, &Rd1, &Rr0, &Rr1);
    root = json_pack("{s:s, s:s, s:[s,s,s,s,s,s,s,s,s,s,s], s:o, s:s, s:f, s:f, s:f, s:f, s:f}",
                     "schema", "granpipe.contours/1", "task_key", api->task_key(task), "columns",
                     "R_d", "R_rho", "A", "B", "se_A", "se_B", "cov_AB", "c_eq", "c_eq_kind",
                     "Phibar2", "fit_task_key", "rows", rows, "method", s->cfg->method, "smoothing",
                     s->cfg->smoothing, "R_d_min", Rd0, "R_d_max", Rd1, "R_rho_min", Rr0,
                     "R_rho_max", Rr1);
    rows = NULL;
    json_t *methods = json_array();
    struct gp_contours_grid g;
    memset(&g, 0, sizeof g);
    json_t *tj = method_json(s, tps, "tps", &Rd0, &Rd1, &Rr0, &Rr1, &g);
    if (!tj) {
        rc = api->error(task, GP_ENOMEM, "cannot fill the %lld x %lld grid", (long long)s->cfg->nx,
                        (long long)s->cfg->ny);
        json_decref(methods);
        goto done;
    }
    json_array_append_new(methods, tj);
    if (cub)
        json_array_append_new(methods, method_json(s, cub, "cubic", &Rd0, &Rd1, &Rr0, &Rr1, NULL));
    double iso_rms = 0.0;
    json_array_append_new(methods, iso_cubic_json(s, &g, tj, &iso_rms));
    gp_contours_grid_release(&g);
    json_object_set_new(root, "methods", methods);
    api->metric(task, "iso_cubic_max_rms", iso_rms, "1");
    /* disagreement of the two methods on the grid (interpolation-model uncertainty) */
    if (cub) {
        double dmax = 0;
        for (int64_t j = 0; j < s->cfg->ny; j++)
            for (int64_t i = 0; i < s->cfg->nx; i++) {
                double Rd = Rd0 + (Rd1 - Rd0) * (double)i / (double)(s->cfg->nx - 1);
                double Rr = Rr0 + (Rr1 - Rr0) * (double)j / (double)(s->cfg->ny - 1);
                struct gp_contours_value a, b;
                if (gp_contours_eval(tps, Rd, Rr, &a) || gp_contours_eval(cub, Rd, Rr, &b))
                    continue;
                if (a.ceq.interior && b.ceq.interior)
                    dmax = fmax(dmax, fabs(a.ceq.c_eq - b.ceq.c_eq));
            }
        json_object_set_new(root, "method_max_dc_eq", json_real(dmax));
        api->metric(task, "method_max_dc_eq", dmax, "1");
    }
    const char *out = api->output_path(task, "table");
    if (!out || json_dump_file(root, out, JSON_COMPACT | JSON_REAL_PRECISION(17))) {
        rc = api->error(task, GP_EIO, "cannot write the contours table '%s'", out ? out : "?");
        goto done;
    }
    api->metric(task, "n_points", (double)n, "1");
    api->progress(task, 1.0, NULL);
done:
    json_decref(rows);
    json_decref(root);
    gp_contours_model_destroy(tps);
    gp_contours_model_destroy(cub);
    free(pts);
    return rc;
}

static const struct gp_stage_desc contours_desc = {
    GP_STAGE_DESC_HEADER,
    .name = "contours",
    .version = "1.0.0",
    .cache_version = 2, /* 2: iso_cubic lines and a method field per iso-line in the table */
    .build_id = GP_BUILD_ID,
    .flags = GP_STAGE_DETERMINISTIC,
    .summary =
        "c_eq and Phibar^2 maps over (R_d, R_rho), iso-c_eq lines, minimum-segregation curve",
    .params = contours_params,
    .cfg_size = sizeof(struct contours_cfg),
    .ports = contours_ports,
    .create = contours_create,
    .run = contours_run,
    .destroy = contours_destroy,
};

GP_EXPORT const struct gp_stage_desc *gp_stage_descriptor(uint32_t index)
{
    return index == 0 ? &contours_desc : NULL;
}
