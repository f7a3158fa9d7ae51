/*
 * bin_write.c: writes the `fields` artifact of the `bin` stage (docs/formats.md) and records
 * its metrics.
 */
#include "bin_write.h"

#include <math.h>
#include <string.h>

static int put2(hid_t f, const char *p, hid_t t, size_t a, size_t b, const void *v,
                const char *unit)
{
    hsize_t d[2] = {a, b};
    return gp_h5_write(f, p, t, 2, d, v, unit);
}

static int put3(hid_t f, const char *p, hid_t t, size_t a, size_t b, size_t c, const void *v,
                const char *unit)
{
    hsize_t d[3] = {a, b, c};
    return gp_h5_write(f, p, t, 3, d, v, unit);
}

static void metric(const struct gp_host_api *api, struct gp_task *task, const char *name, double v,
                   const char *unit)
{
    if (isfinite(v)) api->metric(task, name, v, unit);
}

int bin_write(const struct gp_host_api *api, struct gp_task *task, struct bin_out *o)
{
    const struct bin_grid *g = o->g;
    const struct bin_traj *tr = o->tr;
    const struct bin_cfg *cfg = o->cfg;
    const struct gp_fields_derived *F = &o->f;
    const char *path = api->output_path(task, "fields");
    hid_t f = gp_h5_create(path);
    if (f < 0) return api->error(task, GP_EIO, "cannot create the fields file '%s'", path);
    size_t nx = g->nx, nz = g->nz, ns = F->n_samples;
    double xs[nx], zs[nz];
    for (size_t i = 0; i < nx; i++) xs[i] = g->x0 + (i + 0.5) * g->dx;
    for (size_t j = 0; j < nz; j++) zs[j] = g->z0 + (j + 0.5) * g->dz;
    int e = gp_h5_provenance(f, "bin", api->task_key(task), api->host_version(task),
                             "granpipe.fields/1");
    e |= gp_h5_write_1d(f, "/fields/x", nx, xs, "m");
    e |= gp_h5_write_1d(f, "/fields/z", nz, zs, "m");
    e |= put3(f, "/fields/count", H5T_NATIVE_INT64, 2, nz, nx, g->count, "1");
    e |= put3(f, "/fields/volume", H5T_NATIVE_DOUBLE, 2, nz, nx, F->volume, "1");
    e |= put2(f, "/fields/solid_fraction", H5T_NATIVE_DOUBLE, nz, nx, F->solid_fraction, "1");
    e |= put2(f, "/fields/c", H5T_NATIVE_DOUBLE, nz, nx, F->c, "1");
    e |= put2(f, "/fields/u", H5T_NATIVE_DOUBLE, nz, nx, F->u, "m s-1");
    e |= put3(f, "/fields/w_species", H5T_NATIVE_DOUBLE, 2, nz, nx, F->w_species, "m s-1");
    e |= put3(f, "/fields/w", H5T_NATIVE_DOUBLE, 2, nz, nx, F->w, "m s-1");
    e |= put3(f, "/fields/flux", H5T_NATIVE_DOUBLE, 2, nz, nx, F->flux, "m s-1");
    e |= put2(f, "/fields/shear", H5T_NATIVE_DOUBLE, nz, nx, F->shear, "s-1");
    e |= put2(f, "/fields/selected", H5T_NATIVE_UINT8, nz, nx, F->selected, "1");
    hsize_t dn = ns;
    e |= gp_h5_write_1d(f, "/samples/c", ns, F->s_c, "1");
    e |= gp_h5_write_1d(f, "/samples/phi_scaled", ns, F->s_phi, "1");
    e |= gp_h5_write(f, "/samples/species", H5T_NATIVE_INT32, 1, &dn, F->s_species, "1");
    e |= gp_h5_write_1d(f, "/samples/x", ns, F->s_x, "m");
    e |= gp_h5_write_1d(f, "/samples/z", ns, F->s_z, "m");
    e |= gp_h5_write_1d(f, "/samples/shear", ns, F->s_shear, "s-1");
    if (g->nblocks) {
        size_t nb = g->nblocks;
        hsize_t d4[4] = {nb, 2, nz, nx}, d1 = nb;
        e |= gp_h5_write(f, "/blocks/nframes", H5T_NATIVE_INT64, 1, &d1, g->b_nframes, "1");
        e |= gp_h5_write_1d(f, "/blocks/t0", nb, g->b_t0, "s");
        e |= gp_h5_write_1d(f, "/blocks/t1", nb, g->b_t1, "s");
        e |= gp_h5_write(f, "/blocks/count", H5T_NATIVE_INT64, 4, d4, g->b_count, "1");
        e |= gp_h5_write(f, "/blocks/volume_sum", H5T_NATIVE_DOUBLE, 4, d4, g->b_vol, "m3");
        e |= gp_h5_write(f, "/blocks/vx_sum", H5T_NATIVE_DOUBLE, 4, d4, g->b_vvx, "m4 s-1");
        e |= gp_h5_write(f, "/blocks/vz_sum", H5T_NATIVE_DOUBLE, 4, d4, g->b_vvz, "m4 s-1");
    }
    if (o->has_dep) {
        e |= gp_h5_write_1d(f, "/deposit/x_edges", GP_FITFLUX_SIGMA_NBINS + 1, o->dep_x, "m");
        e |= gp_h5_write_1d(f, "/deposit/c", GP_FITFLUX_SIGMA_NBINS, o->dep_c, "1");
    }
    if (tr->tumbler) {
        e |= gp_h5_write_1d(f, "/profile/z", o->n_prof, o->prof_z, "m");
        e |= gp_h5_write_1d(f, "/profile/c", o->n_prof, o->prof_c, "1");
        e |= gp_h5_write_1d(f, "/profile/core/time", o->n_core, o->core_t, "s");
        e |= gp_h5_write_1d(f, "/profile/core/c", o->n_core, o->core_c, "1");
        e |= gp_h5_write_1d(f, "/profile/core/rotations", o->n_core, o->core_rot, "1");
    }
    const char *a = "/fields";
    e |= gp_h5_set_attr_string(f, a, "frame", tr->tumbler ? "tumbler" : "heap");
    e |= gp_h5_set_attr_string(f, a, "source", "dem");
    e |= gp_h5_set_attr_string(f, a, "volume", cfg->volume);
    e |= gp_h5_set_attr_string(f, a, "estimator", cfg->estimator);
    struct {
        const char *name;
        double v;
    } at[] = {
        {"angle", o->angle},
        {"d_s", tr->d_s},
        {"d_l", tr->d_l},
        {"c_bar", tr->c_bar},
        {"R_d", tr->d_l / tr->d_s},
        {"R_rho", o->R_rho},
        {"window_t0", o->t0},
        {"window_t1", o->t1},
        {"nframes", (double)g->nframes},
        {"dx", g->dx},
        {"dz", g->dz},
        {"cell_volume", g->cell_volume},
        {"cg_width", strcmp(cfg->estimator, "cells") ? cfg->cg_width : NAN},
        {"nblocks", (double)g->nblocks},
        {"phi_min", cfg->phi_min},
        {"shear_min", cfg->shear_min},
        {"layer_u_frac", cfg->layer_u_frac},
        {"feed_margin", cfg->feed_margin},
        {"end_margin", cfg->end_margin},
        {"min_count", (double)cfg->min_count},
        {"L", tr->tumbler ? NAN : o->L},
        {"delta", F->delta},
        {"k", F->k},
        {"q0", tr->tumbler ? NAN : tr->q * (1 - tr->W_f / tr->W)},
        {"sigma_hat", o->has_dep ? o->sigma.sigma_hat : NAN},
        {"sigma_hat_sqrt", o->has_dep ? o->sigma.sigma_hat_sqrt : NAN},
        {"c_dep_mean", o->has_dep ? o->sigma.c_mean : NAN},
        {"r0", tr->tumbler ? tr->r0 : NAN},
        {"omega", tr->tumbler ? tr->omega : NAN},
        {"delta0", F->delta0},
        {"c_core", tr->tumbler ? o->c_core : NAN},
        {"c_core_se", tr->tumbler ? o->c_core_se : NAN},
        {"core_z", cfg->core_z},
        {"profile_halfwidth", cfg->profile_halfwidth},
    };
    for (size_t k = 0; k < sizeof at / sizeof at[0]; k++)
        if (isfinite(at[k].v)) e |= gp_h5_set_attr_double(f, a, at[k].name, at[k].v);
    if (H5Fclose(f) < 0 || e)
        return api->error(task, GP_EIO, "cannot write the fields file '%s'", path);
    size_t nsel = 0;
    for (size_t k = 0; k < nx * nz; k++) nsel += F->selected[k];
    metric(api, task, "n_samples", (double)ns, "1");
    metric(api, task, "n_selected", (double)nsel, "1");
    metric(api, task, "nframes", (double)g->nframes, "1");
    metric(api, task, "angle", o->angle, "rad");
    if (o->has_dep) {
        metric(api, task, "sigma_hat", o->sigma.sigma_hat, "1");
        metric(api, task, "sigma_hat_sqrt", o->sigma.sigma_hat_sqrt, "1");
        metric(api, task, "c_dep_mean", o->sigma.c_mean, "1");
    }
    metric(api, task, "delta", F->delta, "m");
    metric(api, task, "k", F->k, "1");
    if (tr->tumbler) {
        metric(api, task, "c_core", o->c_core, "1");
        if (isfinite(o->c_core_se)) metric(api, task, "c_core_se", o->c_core_se, "1");
        metric(api, task, "delta0", F->delta0, "m");
    }
    api->progress(task, 1.0, NULL);
    return GP_OK;
}
