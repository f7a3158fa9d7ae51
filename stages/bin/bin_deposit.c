/*
 * bin_deposit.c: the `bin` stage's heap deposit statistic (c_l in 50 streamwise bins over
 * 0 <= x <= L and sigma_hat via the fitflux core) and the tumbler profile
 * along the normal through the surface midpoint with the core-concentration series.
 *
 * A deposited particle is binned by the lab column it was deposited in: its horizontal
 * position from the feed zone's edge W_f to the endwall W, mapped linearly onto 0 <= x <= L.
 * Deposit stays where it was laid down while the surface rises above it, so its column is its
 * place of deposition; its coordinate along the final surface is not (a particle H below that
 * surface lies ~H sin(alpha) downstream of where it was deposited). Deposit under the feed zone
 * (x < W_f) is left out.
 */
#include "bin_write.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void bin_out_release(struct bin_out *o)
{
    gp_fields_derived_release(&o->f);
    free(o->prof_z);
    free(o->prof_c);
    free(o->core_t);
    free(o->core_c);
    free(o->core_rot);
    o->prof_z = o->prof_c = o->core_t = o->core_c = o->core_rot = NULL;
}

static double interp1(const double *t, const double *v, size_t n, double x)
{
    if (n == 1) return v[0];
    size_t k = 0;
    while (k + 2 < n && t[k + 1] < x) k++;
    double s = (v[k + 1] - v[k]) / (t[k + 1] - t[k]);
    return v[k] + (isfinite(s) ? s * (x - t[k]) : 0);
}

int bin_heap_deposit(const struct gp_host_api *api, struct gp_task *task, struct bin_out *o,
                     double t0, double t1)
{
    const struct bin_traj *tr = o->tr;
    const struct bin_cfg *cfg = o->cfg;
    double *pos = NULL, *diam = NULL, *x = NULL, *vol = NULL;
    int *sp = NULL, *use_sp = NULL;
    size_t n = 0, nd = 0, ns = 0;
    double t_end = tr->fs_time[tr->ns - 1];
    hid_t f = H5I_INVALID_HID;
    int rc = GP_OK;
    if (api->input_count(task, "deposit") > 0) {
        const char *path = api->input_path(task, "deposit", 0);
        f = gp_h5_open(path);
        if (f < 0 || gp_h5_read_double(f, "/deposit/position", &pos, NULL, NULL, &n) ||
            gp_h5_read_int(f, "/deposit/species", &sp, NULL, NULL, &ns) ||
            gp_h5_read_double(f, "/deposit/diameter", &diam, NULL, NULL, &nd) || n != 3 * ns ||
            nd != ns) {
            rc = api->error(task, GP_EFORMAT, "cannot read the deposit '%s'", path);
            goto done;
        }
        n = ns;
        double te;
        if (gp_h5_get_attr_double(f, "/parameters/granpipe", "t_end", &te) == 0) t_end = te;
    } else {
        /* the last frame of the trajectory, as read last by the loop when t1 is the end */
        n = tr->n;
        pos = malloc(3 * n * sizeof(double));
        sp = malloc(n * sizeof(int));
        diam = malloc(n * sizeof(double));
        if (!pos || !sp || !diam) {
            rc = api->error(task, GP_ENOMEM, "out of memory for the deposit");
            goto done;
        }
        char err[256];
        if (bin_traj_read((struct bin_traj *)tr, tr->nt - 1, err, sizeof err)) {
            rc = api->error(task, GP_EFORMAT, "%s", err);
            goto done;
        }
        size_t m = 0;
        for (size_t i = 0; i < n; i++) {
            if (tr->id[i] < 0) continue;
            for (int c = 0; c < 3; c++) pos[3 * m + c] = tr->pos[3 * i + c];
            sp[m] = tr->species[i], diam[m] = tr->diameter[i], m++;
        }
        n = m;
        t_end = tr->time[tr->nt - 1];
    }
    double alpha = interp1(tr->fs_time, tr->fs_angle, tr->ns, t_end);
    double i_end = interp1(tr->fs_time, tr->fs_icpt, tr->ns, t_end);
    double i_0 = interp1(tr->fs_time, tr->fs_icpt, tr->ns, t0);
    double delta = cfg->deposit_depth > 0 ? cfg->deposit_depth : o->f.delta;
    if (!(delta > 0)) delta = 10 * tr->d_s;
    double zlo = cfg->deposit_window ? -(i_end - i_0) * cos(alpha) - delta : -HUGE_VAL;
    (void)t1;
    x = malloc((n + 1) * sizeof(double));
    vol = malloc((n + 1) * sizeof(double));
    use_sp = malloc((n + 1) * sizeof(int));
    if (!x || !vol || !use_sp) {
        rc = api->error(task, GP_ENOMEM, "out of memory for the deposit");
        goto done;
    }
    struct bin_frame fr = {tr->W_f, i_end, alpha, 0};
    for (int pass = 0; pass < 2; pass++) {
        size_t m = 0;
        for (size_t i = 0; i < n; i++) {
            float p[3] = {(float)pos[3 * i], (float)pos[3 * i + 1], (float)pos[3 * i + 2]};
            float v[3] = {0, 0, 0};
            double xx, zz, vx, vz;
            bin_frame_apply(&fr, p, v, &xx, &zz, &vx, &vz);
            if (zz >= -delta || zz < zlo) continue;
            double column = (pos[3 * i] - tr->W_f) / (tr->W - tr->W_f);
            if (!(column >= 0 && column <= 1)) continue; /* under the feed zone, or outside */
            x[m] = column * o->L, vol[m] = M_PI * diam[i] * diam[i] * diam[i] / 6,
            use_sp[m] = sp[i], m++;
        }
        int s = gp_fitflux_sigma_particles(x, vol, use_sp, m, o->L, o->dep_c, &o->sigma);
        if (s == GP_FITFLUX_OK) {
            o->has_dep = 1;
            o->n_dep_particles = m;
            break;
        }
        if (pass == 0 && cfg->deposit_window) {
            api->log(task, GP_LOG_WARN,
                     "no deposit laid down during the window; using the whole deposit");
            zlo = -HUGE_VAL;
            continue;
        }
        api->log(task, GP_LOG_WARN, "no deposited particles below %g m: no sigma_hat", delta);
        break;
    }
    for (int k = 0; k <= GP_FITFLUX_SIGMA_NBINS; k++)
        o->dep_x[k] = o->L * k / GP_FITFLUX_SIGMA_NBINS;
done:
    if (f >= 0) H5Fclose(f);
    free(pos);
    free(sp);
    free(diam);
    free(x);
    free(vol);
    free(use_sp);
    return rc;
}

/* Batch-means standard error of the core series' tail, blocks of half a drum revolution (the
 * core concentration is correlated over a fraction of a revolution); NAN when that gives fewer
 * than four blocks or the rotation rate is unknown. */
static double core_batch_se(const double *c, const double *t, size_t n, double rev_per_s)
{
    if (n < 2 || !(rev_per_s > 0) || !(t[n - 1] > t[0])) return NAN;
    double frame = (t[n - 1] - t[0]) / (double)(n - 1), se = NAN;
    size_t block = (size_t)ceil(0.5 / rev_per_s / frame);
    return gp_fitflux_batch_se(c, n, block, &se) == GP_FITFLUX_OK ? se : NAN;
}

int bin_tumbler_profile(const struct gp_host_api *api, struct gp_task *task, struct bin_out *o,
                        const double *vl, const double *vs, const double *core_t,
                        const double *core_c, size_t ncore)
{
    const struct bin_grid *g = o->g;
    const struct bin_traj *tr = o->tr;
    const struct bin_cfg *cfg = o->cfg;
    o->prof_z = calloc(g->nz + 1, sizeof(double));
    o->prof_c = calloc(g->nz + 1, sizeof(double));
    o->core_t = calloc(ncore + 1, sizeof(double));
    o->core_c = calloc(ncore + 1, sizeof(double));
    o->core_rot = calloc(ncore + 1, sizeof(double));
    if (!o->prof_z || !o->prof_c || !o->core_t || !o->core_c || !o->core_rot)
        return api->error(task, GP_ENOMEM, "out of memory for the tumbler profile");
    double strip = 2 * cfg->profile_halfwidth * tr->r0 * g->dz * tr->L_y * (double)g->nframes;
    size_t m = 0;
    for (size_t j = 0; j < g->nz; j++) {
        double V = vl[j] + vs[j];
        if (!(V / strip >= cfg->phi_min)) continue;
        o->prof_z[m] = g->z0 + (j + 0.5) * g->dz;
        o->prof_c[m++] = vl[j] / V;
    }
    o->n_prof = m;
    double w = isfinite(tr->omega) ? fabs(tr->omega) / (2 * M_PI) : NAN;
    for (size_t k = 0; k < ncore; k++) {
        o->core_t[k] = core_t[k];
        o->core_c[k] = core_c[k];
        o->core_rot[k] = core_t[k] * w;
    }
    o->n_core = ncore;
    size_t first = (size_t)floor((1 - cfg->core_tail) * (double)ncore);
    double s = 0;
    size_t n = 0;
    for (size_t k = first; k < ncore; k++)
        if (isfinite(core_c[k])) s += core_c[k], n++;
    o->c_core = n ? s / (double)n : NAN;
    if (!n) api->log(task, GP_LOG_WARN, "no particle in the core sample: c_core unknown");
    o->c_core_se = core_batch_se(core_c + first, core_t + first, ncore - first, w);
    return GP_OK;
}
