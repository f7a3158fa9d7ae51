/*
 * tumbler.c: the `dem.tumbler` stage (docs/science.md §5). A half-filled drum of radius r0 about
 * the y axis, axial length L_y (periodic, or between flat frictional endwalls), with a wall of
 * fixed overlapping particles rotating at `rpm`. Filled from the species table (volume
 * concentration c_l), settled for `settle` s, then rotated for `rotations` revolutions; the
 * trajectory clock starts (t = 0) when rotation starts. Initial states: `mixed` (random) or
 * `segregated` (small particles below, large above a horizontal interface, then settled).
 * Outputs: `trajectory` (H5MD) and metrics. Direction `clockwise` makes the free surface fall
 * towards +x (docs/formats.md; engine omega > 0 about +y).
 */
#include "dem_common.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct tumbler_cfg {
    double r0, L_y;
    int endwalls;
    double mu_endwall;
    double wall_d, wall_overlap;
    double rpm;
    const char *direction;
    const char *init;
    double bed_phi, settle, rotations;
    struct dem_numerics num;
};

struct tumbler {
    const struct gp_host_api *api;
    struct gp_task *task;
    const struct tumbler_cfg *cfg;
    struct dem_species sp;
    struct dem_loop L;
    double omega; /* signed engine rate about +y */
    size_t n_mobile, n_wall;
};

#define OFF(f) offsetof(struct tumbler_cfg, f)
static const struct gp_param_spec tumbler_params[] = {
    {.name = "r0",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.075",
     .max = 10,
     .unit = "m",
     .offset = OFF(r0),
     .description = "drum radius (inner surface of the wall)"},
    {.name = "L_y",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.015",
     .max = 10,
     .unit = "m",
     .offset = OFF(L_y),
     .description = "axial length of the drum (periodic unless endwalls)"},
    {.name = "endwalls",
     .type = GP_PARAM_BOOL,
     .default_value = "false",
     .max = 1,
     .unit = "",
     .offset = OFF(endwalls),
     .description = "flat frictional endwalls at y = 0 and y = L_y instead of periodicity"},
    {.name = "mu_endwall",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0.5",
     .max = 10,
     .unit = "1",
     .offset = OFF(mu_endwall),
     .description = "friction of the endwalls"},
    {.name = "wall_d",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "3e-3",
     .max = 0.1,
     .unit = "m",
     .offset = OFF(wall_d),
     .description = "diameter of the fixed wall particles"},
    {.name = "wall_overlap",
     .type = GP_PARAM_DOUBLE,
     .default_value = "1.5e-3",
     .max = 0.1,
     .unit = "m",
     .offset = OFF(wall_overlap),
     .description =
         "overlap of neighbouring wall particles (centre spacing = wall_d - wall_overlap)"},
    {.name = "rpm",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "10",
     .max = 1000,
     .unit = "min-1",
     .offset = OFF(rpm),
     .description = "rotation rate in revolutions per minute"},
    {.name = "direction",
     .type = GP_PARAM_ENUM,
     .default_value = "clockwise",
     .unit = "",
     .choices = "clockwise|counterclockwise",
     .offset = OFF(direction),
     .description = "rotation sense; clockwise: the free surface falls towards +x"},
    {.name = "init",
     .type = GP_PARAM_ENUM,
     .default_value = "mixed",
     .unit = "",
     .choices = "mixed|segregated",
     .offset = OFF(init),
     .description =
         "initial state: random mixture, or small below and large above a horizontal interface"},
    {.name = "bed_phi",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "0.6",
     .max = 0.74,
     .unit = "1",
     .offset = OFF(bed_phi),
     .description = "solid fraction assumed for the settled bed when sizing a half fill"},
    {.name = "settle",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0.5",
     .max = 100,
     .unit = "s",
     .offset = OFF(settle),
     .description = "settling time before the drum starts to rotate"},
    {.name = "rotations",
     .type = GP_PARAM_DOUBLE,
     .flags = GP_PARAM_MIN_EXCL,
     .default_value = "8.6667",
     .max = 1e4,
     .unit = "1",
     .offset = OFF(rotations),
     .description = "duration of the rotation in revolutions (paper: 7 + 10 s at 10 rpm)"},
    DEM_NUMERICS_PARAMS(tumbler_cfg, "0.05"),
    {0},
};

static const char *const tumbler_paper[] = {"r0=0.075",         "L_y=0.015",     "rpm=10",
                                            "rotations=8.6667", "frame_dt=0.05", NULL};
static const char *const tumbler_quick[] = {
    "r0=0.03", "L_y=0.012", "rpm=15.8", "rotations=2", "settle=0.4", "frame_dt=0.05", NULL};
static const char *const tumbler_experiment[] = {
    "r0=0.075", "L_y=0.012", "endwalls=true", "mu_endwall=0.5", "rpm=4.08", "rotations=5", NULL};
static const struct gp_preset tumbler_presets[] = {
    {"paper", "the paper's drum: r0 = 7.5 cm (25 d_l), L_y = 1.5 cm periodic, 10 rpm, 7 rev + 10 s",
     tumbler_paper},
    {"quick", "r0 = 3 cm, L_y = 1.2 cm, Froude number of the paper (15.8 rpm), 2 rev: minutes",
     tumbler_quick},
    {"experiment", "15 cm drum, endwalls 1.2 cm apart (mu 0.5), 4.08 rpm (docs/science.md §5)",
     tumbler_experiment},
    {0},
};

static const struct gp_port_spec tumbler_ports[] = {
    {"species", GP_PORT_IN, 0, "species", "json", "species table of the mixture"},
    {"trajectory", GP_PORT_OUT, 0, "trajectory", "h5", "H5MD trajectory of the mobile particles"},
    {"final", GP_PORT_OUT, 0, "state", "h5",
     "final state: position, species, diameter of every mobile particle (deposit layout)"},
    {0},
};

static int tumbler_check(const void *cfgp, char *msg, size_t n)
{
    const struct tumbler_cfg *c = cfgp;
    if (c->wall_overlap >= c->wall_d) {
        snprintf(msg, n, "wall_overlap (%g m) must be below wall_d (%g m)", c->wall_overlap,
                 c->wall_d);
        return GP_EINVAL;
    }
    if (c->r0 < 5 * c->wall_d) {
        snprintf(msg, n, "r0 (%g m) must be at least 5 wall_d", c->r0);
        return GP_EINVAL;
    }
    return GP_OK;
}

static int tumbler_create(const struct gp_host_api *api, struct gp_task *task, const void *cfg,
                          void **state)
{
    struct tumbler *t = api->calloc(task, 1, sizeof *t);
    if (!t) return api->error(task, GP_ENOMEM, "cannot allocate the tumbler state");
    t->api = api, t->task = task, t->cfg = cfg;
    char err[1200];
    if (dem_species_read(api->input_path(task, "species", 0), &t->sp, err, sizeof err)) {
        api->free(task, t);
        return api->error(task, GP_EFORMAT, "%s", err);
    }
    *state = t;
    return GP_OK;
}

static void tumbler_destroy(void *state)
{
    struct tumbler *t = state;
    dem_loop_release(&t->L);
    t->api->free(t->task, t);
}

/* Area of the disc of radius R below height s. */
static double disc_below(double R, double s)
{
    if (s <= -R) return 0;
    if (s >= R) return M_PI * R * R;
    return R * R * acos(-s / R) + s * sqrt(R * R - s * s);
}

static double sphere_v(double d)
{
    return M_PI * d * d * d / 6;
}

static int tumbler_build(struct tumbler *t)
{
    const struct tumbler_cfg *c = t->cfg;
    const struct gp_host_api *api = t->api;
    struct gp_dem_params p;
    gp_dem_params_default(&p);
    dem_numerics_apply(&c->num, &p);
    double ext = c->r0 + c->wall_d + 0.002;
    p.box_lo[0] = -ext, p.box_hi[0] = ext;
    p.box_lo[1] = 0, p.box_hi[1] = c->L_y, p.periodic[1] = !c->endwalls;
    p.box_lo[2] = -ext, p.box_hi[2] = ext;
    p.nthreads = api->threads(t->task);
    p.seed = api->seed(t->task);
    int status = 0;
    struct gp_dem *sim = gp_dem_create(&p, &status);
    if (!sim)
        return api->error(t->task, GP_EINVAL, "cannot create the DEM simulation: %s",
                          gp_dem_strerror(status));
    t->L.sim = sim;
    int sl = dem_species_add(sim, &t->sp), ss = sl + 1; /* with their size spreads */
    int sw = sl < 0 ? sl : gp_dem_species_add(sim, c->wall_d, t->sp.rho[1]);
    if (sl < 0 || sw < 0)
        return api->error(t->task, GP_EINVAL, "cannot add species: %s", gp_dem_errmsg(sim));
    double V = c->bed_phi * 0.5 * M_PI * c->r0 * c->r0 * c->L_y;
    /* counts by the mean particle volume, pi/6 d^3 (1 + f^2) with size spread f */
    const double fl = t->sp.spread[0], fs = t->sp.spread[1];
    size_t n_l = (size_t)llround(t->sp.c_l * V / (sphere_v(t->sp.d[0]) * (1 + fl * fl)));
    size_t n_s = (size_t)llround((1 - t->sp.c_l) * V / (sphere_v(t->sp.d[1]) * (1 + fs * fs)));
    gp_dem_reserve(sim, n_l + n_s + 20000);
    struct gp_dem_region reg = {
        GP_DEM_REGION_CYLINDER, {-c->r0, 0, -c->r0}, {c->r0, c->L_y, c->r0}, 1, {0, 0}, c->r0};
    struct gp_dem_region lo = reg, hi = reg;
    if (!strcmp(c->init, "segregated")) {
        /* small volume in the lower part in proportion to its share of the loose fill */
        double want = (1 - t->sp.c_l) * M_PI * c->r0 * c->r0, a = -c->r0, b = c->r0;
        for (int it = 0; it < 60; it++) {
            double m = 0.5 * (a + b);
            if (disc_below(c->r0, m) < want)
                a = m;
            else
                b = m;
        }
        lo.hi[2] = hi.lo[2] = 0.5 * (a + b);
    }
    struct gp_dem_mix ml = {1, {sl}, {1}, 0}, ms = {1, {ss}, {1}, 0};
    size_t placed = 0;
    if (n_l && gp_dem_fill(sim, &hi, &ml, n_l, 0, NULL, &placed) != GP_DEM_OK)
        return api->error(t->task, GP_ENUMERIC, "cannot place %zu large particles (%zu placed)%s%s",
                          n_l, placed, *gp_dem_errmsg(sim) ? ": " : "", gp_dem_errmsg(sim));
    if (n_s && gp_dem_fill(sim, &lo, &ms, n_s, 0, NULL, &placed) != GP_DEM_OK)
        return api->error(t->task, GP_ENUMERIC, "cannot place %zu small particles (%zu placed)%s%s",
                          n_s, placed, *gp_dem_errmsg(sim) ? ": " : "", gp_dem_errmsg(sim));
    t->n_mobile = gp_dem_count(sim);
    double sign = !strcmp(c->direction, "clockwise") ? 1 : -1;
    t->omega = sign * c->rpm * 2 * M_PI / 60;
    double centre[2] = {0, 0};
    long nw =
        gp_dem_drum_add(sim, 1, centre, c->r0, sw, c->wall_d - c->wall_overlap, 0, c->L_y, 0.0);
    if (nw <= 0)
        return api->error(t->task, GP_EINVAL, "cannot build the drum wall: %s", gp_dem_errmsg(sim));
    t->n_wall = (size_t)nw;
    if (c->endwalls) {
        double p0[3] = {0, 0, 0}, n0[3] = {0, 1, 0}, p1[3] = {0, c->L_y, 0}, n1[3] = {0, -1, 0};
        if (gp_dem_plane_add(sim, p0, n0, c->mu_endwall, NULL) < 0 ||
            gp_dem_plane_add(sim, p1, n1, c->mu_endwall, NULL) < 0)
            return api->error(t->task, GP_EINVAL, "cannot add the endwalls: %s",
                              gp_dem_errmsg(sim));
    }
    return GP_OK;
}

static int tumbler_hook(struct dem_loop *L, void *user)
{
    struct tumbler *t = user;
    if (gp_dem_step_count(L->sim) == L->step0 && gp_dem_rotation_set(L->sim, t->omega) < 0)
        return t->api->error(t->task, GP_EINTERNAL, "cannot start the rotation: %s",
                             gp_dem_errmsg(L->sim));
    return GP_OK;
}

/* Fit of the free surface of one frame (bin's method): returns the angle (rad, > 0 when
 * falling towards +x) and the rms residual of the column tops. */
static int surface_fit(const float *pos, size_t n, double r0, double *angle, double *rms)
{
    enum { NC = 14, KT = 3 };
    double top[NC][KT];
    for (int c = 0; c < NC; c++)
        for (int k = 0; k < KT; k++) top[c][k] = -HUGE_VAL;
    double x0 = -0.7 * r0, w = 1.4 * r0 / NC;
    for (size_t i = 0; i < n; i++) {
        double x = pos[3 * i], z = pos[3 * i + 2];
        int c = (int)floor((x - x0) / w);
        if (c < 0 || c >= NC) continue;
        for (int k = 0; k < KT; k++)
            if (z > top[c][k]) {
                for (int m = KT - 1; m > k; m--) top[c][m] = top[c][m - 1];
                top[c][k] = z;
                break;
            }
    }
    double sx = 0, sz = 0, sxx = 0, sxz = 0, xs[NC], zs[NC];
    int m = 0;
    for (int c = 0; c < NC; c++) {
        if (!isfinite(top[c][KT - 1])) continue;
        xs[m] = x0 + (c + 0.5) * w, zs[m] = top[c][KT - 1];
        sx += xs[m], sz += zs[m], sxx += xs[m] * xs[m], sxz += xs[m] * zs[m], m++;
    }
    if (m < 3) return -1;
    double b = (m * sxz - sx * sz) / (m * sxx - sx * sx), a = (sz - b * sx) / m, r = 0;
    for (int k = 0; k < m; k++) r += (zs[k] - a - b * xs[k]) * (zs[k] - a - b * xs[k]);
    *angle = atan(-b);
    *rms = sqrt(r / m);
    return 0;
}

/* Angle statistics over the frames in the second half of the rotation, from the frame log. */
static void tumbler_angle_metrics(struct tumbler *t)
{
    FILE *f = fopen(t->L.log_path, "rb");
    if (!f) return;
    size_t nf = t->L.st.nframes, n = t->n_mobile, m = 0;
    float *pos = malloc((n * 3 + 1) * sizeof *pos);
    double s = 0, s2 = 0, srms = 0;
    for (size_t k = 0; pos && k < nf; k++) {
        struct dem_frame_hdr h;
        if (fread(&h, sizeof h, 1, f) != 1 || h.n != n) break;
        size_t rec = 3 * n * 4 * 3 + n;
        if (k < nf / 2) {
            fseek(f, (long)rec, SEEK_CUR);
            continue;
        }
        if (fread(pos, sizeof *pos, 3 * n, f) != 3 * n) break;
        fseek(f, (long)(rec - 3 * n * 4), SEEK_CUR);
        double a, r;
        if (surface_fit(pos, n, t->cfg->r0, &a, &r)) continue;
        s += a, s2 += a * a, srms += r, m++;
    }
    fclose(f);
    free(pos);
    if (!m) return;
    double mean = s / (double)m, var = s2 / (double)m - mean * mean;
    t->api->metric(t->task, "angle_deg", mean * 180 / M_PI, "deg");
    t->api->metric(t->task, "angle_sd_deg", sqrt(var > 0 ? var : 0) * 180 / M_PI, "deg");
    t->api->metric(t->task, "surface_rms", srms / (double)m, "m");
}

static int tumbler_run(void *state)
{
    struct tumbler *t = state;
    const struct tumbler_cfg *c = t->cfg;
    const struct gp_host_api *api = t->api;
    struct dem_loop *L = &t->L;
    double t0 = dem_wall_now();
    L->api = api, L->task = t->task, L->scratch = api->scratch_dir(t->task);
    int rc = dem_resume(L, NULL);
    if (rc < 0) return -rc;
    double sign = !strcmp(c->direction, "clockwise") ? 1 : -1;
    t->omega = sign * c->rpm * 2 * M_PI / 60;
    if (rc == 0) {
        dem_ckpt_clear(L->scratch);
        rc = tumbler_build(t);
        if (rc != GP_OK) return rc;
    } else {
        size_t nw = gp_dem_count_kind(L->sim, GP_DEM_DRIVEN);
        t->n_wall = nw;
        t->n_mobile = gp_dem_count(L->sim) - nw;
    }
    double dt = c->num.dt;
    L->frame_every = (uint64_t)fmax(1, llround(c->num.frame_dt / dt));
    L->every = dem_block_steps(dt, L->frame_every);
    uint64_t settle = (uint64_t)llround(c->settle / dt);
    L->step0 = (settle + L->every - 1) / L->every * L->every;
    double T = c->rotations * 2 * M_PI / fabs(t->omega);
    uint64_t nrot = (uint64_t)llround(T / dt);
    L->nsteps_total = L->step0 + (nrot + L->every - 1) / L->every * L->every;
    L->box_lo[0] = -(c->r0 + c->wall_d + 0.002), L->box_lo[1] = 0, L->box_lo[2] = L->box_lo[0];
    L->box_len[0] = -2 * L->box_lo[0], L->box_len[1] = c->L_y, L->box_len[2] = L->box_len[0];
    L->periodic[1] = !c->endwalls;
    L->nrows_fixed = t->n_mobile;
    L->ckpt_wall = 60 * c->num.checkpoint_min;
    L->hook = tumbler_hook, L->user = t;
    api->log(t->task, GP_LOG_INFO, "tumbler: %zu mobile + %zu wall particles, %llu steps",
             t->n_mobile, t->n_wall, (unsigned long long)L->nsteps_total);
    rc = dem_loop_run(L);
    if (rc != GP_OK) return rc;
    /* outputs */
    size_t n = t->n_mobile;
    int32_t *spc = malloc((n + 1) * sizeof *spc);
    float *dia = malloc((n + 1) * sizeof *dia);
    if (!spc || !dia) {
        free(spc), free(dia);
        return api->error(t->task, GP_ENOMEM, "out of memory");
    }
    const uint32_t *ids = gp_dem_ids(L->sim);
    const uint8_t *s = gp_dem_species_ids(L->sim);
    const double *rad = gp_dem_radii(L->sim), *x = gp_dem_positions(L->sim);
    size_t lost = 0, nm = 0;
    for (size_t i = 0; i < gp_dem_count(L->sim); i++) {
        if (ids[i] >= n) continue;
        spc[ids[i]] = s[i], dia[ids[i]] = (float)(2 * rad[i]), nm++;
        if (hypot(x[3 * i], x[3 * i + 2]) > c->r0 + 1e-9 || x[3 * i + 1] < -c->wall_d ||
            x[3 * i + 1] > c->L_y + c->wall_d)
            lost++;
    }
    lost += n - nm;
    struct dem_h5_meta m = {0};
    m.stage = "dem.tumbler", m.task_key = api->task_key(t->task);
    m.host_version = api->host_version(t->task);
    m.heap = 0;
    m.edges[0] = L->box_len[0], m.edges[1] = c->L_y, m.edges[2] = L->box_len[2];
    m.boundary[0] = "none", m.boundary[1] = c->endwalls ? "none" : "periodic";
    m.boundary[2] = "none";
    dem_meta_attr(&m, "r0", c->r0);
    dem_meta_attr(&m, "L_y", c->L_y);
    dem_meta_attr(&m, "omega", t->omega);
    dem_meta_attr(&m, "d_s", t->sp.d[1]);
    dem_meta_attr(&m, "d_l", t->sp.d[0]);
    dem_meta_attr(&m, "c_l", t->sp.c_l);
    dem_meta_attr(&m, "R_d", t->sp.R_d);
    dem_meta_attr(&m, "R_rho", t->sp.R_rho);
    dem_meta_attr(&m, "rho_l", t->sp.rho[0]);
    dem_meta_attr(&m, "rho_s", t->sp.rho[1]);
    dem_meta_attr(&m, "dt", dt);
    dem_meta_attr(&m, "endwalls", c->endwalls);
    m.n = n, m.species = spc, m.diameter = dia;
    char err[1400];
    int w = dem_h5md_write(api->output_path(t->task, "trajectory"), L->log_path, L->st.nframes, &m,
                           NULL, L, err, sizeof err);
    if (!w)
        w = dem_deposit_write(api->output_path(t->task, "final"), &m, L->sim, NULL,
                              (double)(L->nsteps_total - L->step0) * dt, err, sizeof err);
    free(spc), free(dia);
    if (w) return api->error(t->task, GP_EIO, "%s", err);
    tumbler_angle_metrics(t);
    double wall = L->st.wall_used;
    api->metric(t->task, "particles", (double)n, "1");
    api->metric(t->task, "wall_particles", (double)t->n_wall, "1");
    api->metric(t->task, "lost", (double)lost, "1");
    api->metric(t->task, "sim_time", (double)(L->nsteps_total - L->step0) * dt, "s");
    api->metric(t->task, "rotations_done",
                (double)(L->nsteps_total - L->step0) * dt * fabs(t->omega) / (2 * M_PI), "1");
    api->metric(t->task, "froude", t->omega * t->omega * c->r0 / 9.81, "1");
    api->metric(t->task, "steps", (double)L->nsteps_total, "1");
    api->metric(t->task, "frames", (double)L->st.nframes, "1");
    api->metric(t->task, "wall_s", wall, "s");
    api->metric(t->task, "wall_attempt_s", dem_wall_now() - t0, "s");
    api->metric(t->task, "cpu_s", dem_loop_cpu_used(L), "s");
    api->progress(t->task, 1.0, NULL);
    return GP_OK;
}

const struct gp_stage_desc dem_tumbler_desc = {
    GP_STAGE_DESC_HEADER,
    .name = "dem.tumbler",
    .version = "1.0.0",
    .cache_version = 4, /* 2: UTF-8 string attributes; 3: positions, velocities quantized;
                           4: particle diameters drawn from the table's size_spread */
    .build_id = GP_BUILD_ID,
    .flags = GP_STAGE_DETERMINISTIC | GP_STAGE_USES_RNG, /* for any thread count */
    .summary = "DEM of a half-filled rotating drum (paper §3): H5MD trajectory and metrics",
    .params = tumbler_params,
    .cfg_size = sizeof(struct tumbler_cfg),
    .presets = tumbler_presets,
    .ports = tumbler_ports,
    .check = tumbler_check,
    .create = tumbler_create,
    .run = tumbler_run,
    .destroy = tumbler_destroy,
};
