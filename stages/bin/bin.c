/*
 * bin.c: the `bin` stage: descriptor, parameters and the run loop. Reads a DEM trajectory
 * (docs/formats.md `trajectory`), transforms each frame into the flow frame (bin_traj.c),
 * accumulates the time-window average on an Eulerian grid (bin_grid.c), and writes the `fields`
 * artifact (bin_write.c): fields, flux samples for fitflux, the heap deposit profile with
 * sigma_hat (fitflux core) or the tumbler profile and core-concentration series.
 */
#include "bin_int.h"
#include "bin_write.h"
#include "fitflux_core.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct bin_state {
    const struct gp_host_api *api;
    struct gp_task *task;
    const struct bin_cfg *cfg;
};

#define OFF(f) offsetof(struct bin_cfg, f)
static const struct gp_param_spec bin_params[] = {
    {.name = "flow",
     .type = GP_PARAM_ENUM,
     .default_value = "auto",
     .unit = "",
     .choices = "auto|heap|tumbler",
     .offset = OFF(flow),
     .description = "flow geometry; auto reads the trajectory's flow attribute"},
    {.name = "dx",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "8",
     .max = 1e4,
     .unit = "1",
     .offset = OFF(dx),
     .description = "streamwise cell size in units of the small diameter d_s"},
    {.name = "dz",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "1",
     .max = 1e4,
     .unit = "1",
     .offset = OFF(dz),
     .description = "surface-normal cell size in units of d_s"},
    {.name = "depth",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "20",
     .max = 1e5,
     .unit = "1",
     .offset = OFF(depth),
     .description = "heap: grid depth below the free surface in units of d_s (tumbler: r0)"},
    {.name = "above",
     .type = GP_PARAM_DOUBLE,
     .default_value = "3",
     .max = 1e4,
     .unit = "1",
     .offset = OFF(above),
     .description = "grid height above the free surface in units of d_s"},
    {.name = "t_start",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0",
     .max = HUGE_VAL,
     .unit = "s",
     .offset = OFF(t_start),
     .description = "start of the averaging window"},
    {.name = "t_end",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0",
     .max = HUGE_VAL,
     .unit = "s",
     .offset = OFF(t_end),
     .description = "end of the averaging window; 0 means the last frame"},
    {.name = "stride",
     .type = GP_PARAM_INT,
     .default_value = "1",
     .min = 1,
     .max = 1e6,
     .unit = "1",
     .offset = OFF(stride),
     .description = "use every stride-th frame"},
    {.name = "volume",
     .type = GP_PARAM_ENUM,
     .default_value = "overlap",
     .unit = "",
     .choices = "centre|overlap",
     .offset = OFF(volume),
     .description =
         "estimator cells: particle volume goes to the cell of its centre, or is split by "
         "sphere-cell overlap"},
    {.name = "estimator",
     .type = GP_PARAM_ENUM,
     .default_value = "cells",
     .unit = "",
     .choices = "cells|lucy|gauss",
     .offset = OFF(estimator),
     .description =
         "cells (see volume), or coarse-graining with a Lucy or Gaussian kernel of width cg_width"},
    {.name = "cg_width",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.5",
     .max = 100,
     .unit = "1",
     .offset = OFF(cg_width),
     .description =
         "coarse-graining kernel standard deviation in units of d_s (estimator lucy|gauss)"},
    {.name = "blocks",
     .type = GP_PARAM_INT,
     .default_value = "20",
     .min = 1,
     .max = 1000,
     .unit = "1",
     .offset = OFF(blocks),
     .description =
         "time blocks of consecutive frames whose sums are written for fitflux's bootstrap"},
    {.name = "phi_min",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0.3",
     .max = 1,
     .unit = "1",
     .offset = OFF(phi_min),
     .description = "selection: minimum solid fraction of a cell"},
    {.name = "shear_min",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0.5",
     .max = HUGE_VAL,
     .unit = "s-1",
     .offset = OFF(shear_min),
     .description = "selection: minimum shear rate du/dz"},
    {.name = "layer_u_frac",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0.1",
     .max = 1,
     .unit = "1",
     .offset = OFF(layer_u_frac),
     .description = "flowing layer: |u| at least this fraction of the column's maximum"},
    {.name = "feed_margin",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0.02",
     .max = 10,
     .unit = "m",
     .offset = OFF(feed_margin),
     .description = "heap selection: exclude x' < feed_margin (downstream of the feed-zone edge)"},
    {.name = "end_margin",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0.03",
     .max = 10,
     .unit = "m",
     .offset = OFF(end_margin),
     .description = "selection: exclude cells within this distance of the endwall (tumbler: of the "
                    "drum wall)"},
    {.name = "min_count",
     .type = GP_PARAM_INT,
     .default_value = "20",
     .min = 1,
     .max = 1e12,
     .unit = "1",
     .offset = OFF(min_count),
     .description =
         "selection: minimum particle samples per cell (per species for its flux sample)"},
    {.name = "profile_halfwidth",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.05",
     .max = 1,
     .unit = "1",
     .offset = OFF(profile_halfwidth),
     .description = "tumbler: half-width of the profile strip around x = 0, over r0"},
    {.name = "core_z",
     .type = GP_PARAM_DOUBLE,
     .default_value = "-0.3",
     .min = -1,
     .unit = "1",
     .offset = OFF(core_z),
     .description = "tumbler: core point z/r0 on the normal through the surface midpoint"},
    {.name = "core_halfwidth",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.02",
     .max = 0.5,
     .unit = "1",
     .offset = OFF(core_halfwidth),
     .description = "tumbler: core sample |z/r0 - core_z| <= core_halfwidth"},
    {.name = "core_tail",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.25",
     .max = 1,
     .unit = "1",
     .offset = OFF(core_tail),
     .description = "tumbler: c_core is the mean over this final fraction of the series"},
    {.name = "deposit_depth",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0",
     .max = 10,
     .unit = "m",
     .offset = OFF(deposit_depth),
     .description =
         "heap: deposit is below this depth; 0 means the measured layer thickness delta"},
    {.name = "deposit_window",
     .type = GP_PARAM_BOOL,
     .default_value = "true",
     .max = 1,
     .unit = "",
     .offset = OFF(deposit_window),
     .description = "heap: count only the deposit laid down during the averaging window"},
    {.name = "R_rho",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0",
     .max = 1e3,
     .unit = "1",
     .offset = OFF(R_rho),
     .description =
         "density ratio recorded in the output; 0 takes the trajectory's R_rho (or rho_l/rho_s)"},
    {0},
};

static const struct gp_port_spec bin_ports[] = {
    {"trajectory", GP_PORT_IN, 0, "trajectory", "h5", "DEM trajectory (H5MD)"},
    {"deposit", GP_PORT_IN, GP_PORT_OPTIONAL, "deposit", "h5",
     "heap: final particle positions (else the last trajectory frame)"},
    {"fields", GP_PORT_OUT, 0, "fields", "h5", "time-averaged fields and flux samples"},
    {0},
};

static int bin_check(const void *cfgp, char *msg, size_t n)
{
    const struct bin_cfg *cfg = cfgp;
    if (cfg->t_end > 0 && cfg->t_end <= cfg->t_start) {
        snprintf(msg, n, "t_end (%g s) must exceed t_start (%g s), or be 0 for the last frame",
                 cfg->t_end, cfg->t_start);
        return GP_EINVAL;
    }
    return GP_OK;
}

static int bin_create(const struct gp_host_api *api, struct gp_task *task, const void *cfg,
                      void **state)
{
    struct bin_state *b = api->calloc(task, 1, sizeof *b);
    if (!b) return api->error(task, GP_ENOMEM, "cannot allocate the bin state");
    b->api = api, b->task = task, b->cfg = cfg;
    *state = b;
    return GP_OK;
}

static void bin_destroy(void *state)
{
    struct bin_state *b = state;
    b->api->free(b->task, b);
}

/* Tumbler strip accumulators: profile over the z grid and the core sample per frame. */
struct bin_strip {
    double *vl, *vs; /* nz */
    double *core_t, *core_c;
    size_t ncore;
};

static int bin_loop(struct bin_state *b, struct bin_traj *tr, struct bin_grid *g,
                    struct bin_strip *st, double *t0, double *t1, double *angle_mean)
{
    const struct bin_cfg *cfg = b->cfg;
    char err[256];
    double ta = cfg->t_start, tb = cfg->t_end > 0 ? cfg->t_end : HUGE_VAL;
    double hw = cfg->profile_halfwidth * tr->r0, sum_angle = 0;
    *t0 = HUGE_VAL, *t1 = -HUGE_VAL;
    /* the window's frames are cut into g->nblocks blocks of (nearly) equal frame counts */
    size_t nwin = 0, iwin = 0;
    for (size_t t = 0; t < tr->nt; t += (size_t)cfg->stride)
        nwin += tr->time[t] >= ta - 1e-12 && tr->time[t] <= tb + 1e-12;
    if (nwin && nwin < g->nblocks) g->nblocks = nwin; /* one frame a block at most */
    for (size_t t = 0; t < tr->nt; t += (size_t)cfg->stride) {
        double time = tr->time[t];
        int in_window = time >= ta - 1e-12 && time <= tb + 1e-12;
        if (!in_window && !tr->tumbler) continue;
        if (b->api->should_stop(b->task))
            return b->api->error(b->task, GP_ECANCELED, "bin stopped on request");
        if (in_window) g->block = iwin * g->nblocks / (nwin ? nwin : 1);
        if (bin_traj_read(tr, t, err, sizeof err))
            return b->api->error(b->task, GP_EFORMAT, "%s", err);
        struct bin_frame fr;
        if (bin_frame_at(tr, time, &fr))
            return b->api->error(b->task, GP_EFORMAT,
                                 "cannot determine the free surface at t = %g s", time);
        double vl = 0, vs = 0;
        for (size_t i = 0; i < tr->n; i++) {
            if (tr->id[i] < 0) continue;
            double x, z, vx, vz, d = tr->diameter[i];
            bin_frame_apply(&fr, tr->pos + 3 * i, tr->vel + 3 * i, &x, &z, &vx, &vz);
            if (in_window) bin_grid_add(g, tr->species[i], d, x, z, vx, vz);
            if (!tr->tumbler || fabs(x) > hw) continue;
            double V = M_PI * d * d * d / 6;
            if (fabs(z / tr->r0 - cfg->core_z) <= cfg->core_halfwidth) {
                if (tr->species[i] == 0)
                    vl += V;
                else
                    vs += V;
            }
            long j = (long)floor((z - g->z0) / g->dz);
            if (in_window && j >= 0 && j < (long)g->nz)
                (tr->species[i] == 0 ? st->vl : st->vs)[j] += V;
        }
        if (tr->tumbler) {
            st->core_t[st->ncore] = time;
            st->core_c[st->ncore++] = vl + vs > 0 ? vl / (vl + vs) : NAN;
        }
        if (in_window) {
            bin_grid_frame_done(g, time);
            iwin++;
            sum_angle += fr.angle;
            if (time < *t0) *t0 = time;
            if (time > *t1) *t1 = time;
        }
        b->api->progress(b->task, (double)(t + 1) / (double)tr->nt, NULL);
    }
    if (!g->nframes)
        return b->api->error(b->task, GP_EINVAL,
                             "no trajectory frame in the window [%g, %g] s (frames span "
                             "%g..%g s)",
                             ta, cfg->t_end, tr->time[0], tr->time[tr->nt - 1]);
    *angle_mean = sum_angle / (double)g->nframes;
    return GP_OK;
}

static int bin_run(void *state)
{
    struct bin_state *b = state;
    const struct gp_host_api *api = b->api;
    const struct bin_cfg *cfg = b->cfg;
    char err[512];
    struct bin_traj tr;
    if (bin_traj_open(&tr, api->input_path(b->task, "trajectory", 0), cfg->flow, err, sizeof err))
        return api->error(b->task, GP_EFORMAT, "%s", err);
    struct bin_out out;
    memset(&out, 0, sizeof out);
    struct bin_grid g;
    struct bin_strip st;
    memset(&st, 0, sizeof st);
    memset(&g, 0, sizeof g);
    int rc = GP_OK;
    double d_s = tr.d_s, L = 0, dx = cfg->dx * d_s, dz = cfg->dz * d_s;
    size_t nx, nz;
    double x0, z0, cellv;
    if (tr.tumbler) {
        x0 = -tr.r0, z0 = -tr.r0;
        nx = (size_t)ceil(2 * tr.r0 / dx);
        nz = (size_t)ceil((tr.r0 + cfg->above * d_s) / dz);
        cellv = dx * dz * tr.L_y;
    } else {
        double alpha = tr.fs_angle[tr.ns - 1];
        L = (tr.W - tr.W_f) / cos(alpha);
        x0 = 0, z0 = -cfg->depth * d_s;
        nx = (size_t)ceil(L / dx);
        nz = (size_t)ceil((cfg->depth + cfg->above) * d_s / dz);
        cellv = dx * dz * tr.T;
    }
    if (nx < 1 || nz < 2 || nx * nz > (size_t)1 << 26) {
        rc = api->error(b->task, GP_EINVAL, "grid of %zu x %zu cells is unusable (dx, dz)", nx, nz);
        goto done;
    }
    enum bin_spread spread = !strcmp(cfg->estimator, "lucy")    ? BIN_LUCY
                             : !strcmp(cfg->estimator, "gauss") ? BIN_GAUSS
                             : !strcmp(cfg->volume, "overlap")  ? BIN_OVERLAP
                                                                : BIN_CENTRE;
    double sigma = cfg->cg_width * d_s;
    if ((spread == BIN_LUCY || spread == BIN_GAUSS) &&
        2 * gp_cg_support(GP_CG_LUCY, sigma) / fmin(dx, dz) + 2 > 512) {
        rc = api->error(b->task, GP_EINVAL, "cg_width %g d_s spans more than 512 cells of %g d_s",
                        cfg->cg_width, fmin(cfg->dx, cfg->dz));
        goto done;
    }
    if ((double)cfg->blocks * 2 * (double)(nx * nz) * 32 > 1e9) {
        rc = api->error(b->task, GP_EINVAL,
                        "%lld blocks of a %zu x %zu grid need over 1 GB; lower blocks",
                        (long long)cfg->blocks, nx, nz);
        goto done;
    }
    if (bin_grid_init(&g, nx, nz, x0, z0, dx, dz, cellv, spread, sigma, (size_t)cfg->blocks)) {
        rc = api->error(b->task, GP_ENOMEM, "cannot allocate the %zu x %zu grid", nx, nz);
        goto done;
    }
    st.vl = calloc(nz, sizeof(double));
    st.vs = calloc(nz, sizeof(double));
    st.core_t = calloc(tr.nt, sizeof(double));
    st.core_c = calloc(tr.nt, sizeof(double));
    if (!st.vl || !st.vs || !st.core_t || !st.core_c) {
        rc = api->error(b->task, GP_ENOMEM, "cannot allocate the profile buffers");
        goto done;
    }
    double t0 = 0, t1 = 0, angle = 0;
    rc = bin_loop(b, &tr, &g, &st, &t0, &t1, &angle);
    if (rc != GP_OK) goto done;
    bin_grid_finish(&g);
    struct gp_fields_accum acc = bin_grid_accum(&g);
    struct gp_fields_select sel = bin_cfg_select(cfg);
    if (gp_fields_derive(&acc, &sel, tr.tumbler, L, tr.r0, d_s, &out.f)) {
        rc = api->error(b->task, GP_ENOMEM, "cannot allocate the derived fields");
        goto done;
    }
    out.tr = &tr, out.g = &g, out.cfg = cfg, out.L = L, out.t0 = t0, out.t1 = t1;
    out.angle = angle;
    out.R_rho = cfg->R_rho > 0 ? cfg->R_rho : tr.R_rho;
    if (tr.tumbler) {
        rc = bin_tumbler_profile(b->api, b->task, &out, st.vl, st.vs, st.core_t, st.core_c,
                                 st.ncore);
    } else {
        rc = bin_heap_deposit(b->api, b->task, &out, t0, t1);
    }
    if (rc != GP_OK) goto done;
    rc = bin_write(b->api, b->task, &out);
done:
    bin_out_release(&out);
    free(st.vl);
    free(st.vs);
    free(st.core_t);
    free(st.core_c);
    bin_grid_release(&g);
    bin_traj_close(&tr);
    return rc;
}

static const struct gp_stage_desc bin_desc = {
    GP_STAGE_DESC_HEADER,
    .name = "bin",
    .version = "1.0.0",
    /* 2: the deposit is binned by lab column; 3: /blocks for the bootstrap, totals summed over
     * blocks (round-off), cell_volume and estimator attributes, volume defaults to overlap; 4: the
     * tumbler's c_core_se (metric and attribute) */
    .cache_version = 4,
    .build_id = GP_BUILD_ID,
    .flags = GP_STAGE_DETERMINISTIC,
    .summary = "Eulerian fields, flux samples and deposit/core statistics from a DEM trajectory",
    .params = bin_params,
    .cfg_size = sizeof(struct bin_cfg),
    .ports = bin_ports,
    .check = bin_check,
    .create = bin_create,
    .run = bin_run,
    .destroy = bin_destroy,
};

GP_EXPORT const struct gp_stage_desc *gp_stage_descriptor(uint32_t index)
{
    return index == 0 ? &bin_desc : NULL;
}
