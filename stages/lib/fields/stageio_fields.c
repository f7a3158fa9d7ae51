/*
 * stageio_fields.c: gp_fields_load(), the reader of `fields` artifacts (written by bin and
 * continuum, docs/formats.md) used by fitflux, validate and report.
 */
#include "gp_stageio.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void gp_fields_release(struct gp_fields_file *ff)
{
    if (!ff) return;
    free(ff->dep_c);
    free(ff->dep_x);
    free(ff->core_t);
    free(ff->core_c);
    free(ff->core_rot);
    free(ff->prof_z);
    free(ff->prof_c);
    free(ff->s_c);
    free(ff->s_phi);
    free(ff->s_species);
    memset(ff, 0, sizeof *ff);
}

static double fields_attr(hid_t f, const char *name)
{
    double v = NAN;
    if (gp_h5_get_attr_double(f, "/fields", name, &v) != 0) v = NAN;
    return v;
}

static size_t fields_vec(hid_t f, const char *path, double **out)
{
    size_t n = 0;
    if (gp_h5_read_double(f, path, out, NULL, NULL, &n) != 0) return 0;
    return n;
}

int gp_fields_load(const char *path, struct gp_fields_file *ff, char *err, size_t err_size)
{
    memset(ff, 0, sizeof *ff);
    hid_t f = gp_h5_open(path);
    if (f < 0) {
        snprintf(err, err_size, "cannot open the fields file '%s'", path ? path : "(null)");
        return -1;
    }
    if (!gp_h5_exists(f, "/fields")) {
        snprintf(err, err_size, "'%s' is not a fields file: no /fields group", path);
        H5Fclose(f);
        return -1;
    }
    if (gp_h5_get_attr_string(f, "/fields", "frame", ff->frame, sizeof ff->frame) != 0)
        strcpy(ff->frame, "heap");
    if (gp_h5_get_attr_string(f, "/fields", "source", ff->source, sizeof ff->source) != 0)
        strcpy(ff->source, "dem");
    gp_h5_get_attr_string(f, "/parameters/granpipe", "task_key", ff->task_key, sizeof ff->task_key);
    ff->c_bar = fields_attr(f, "c_bar");
    ff->R_d = fields_attr(f, "R_d");
    ff->R_rho = fields_attr(f, "R_rho");
    ff->d_s = fields_attr(f, "d_s");
    ff->d_l = fields_attr(f, "d_l");
    ff->sigma_hat = fields_attr(f, "sigma_hat");
    ff->sigma_hat_sqrt = fields_attr(f, "sigma_hat_sqrt");
    ff->c_core = fields_attr(f, "c_core");
    ff->L = fields_attr(f, "L");
    ff->delta = fields_attr(f, "delta");
    ff->k = fields_attr(f, "k");
    ff->q0 = fields_attr(f, "q0");
    ff->r0 = fields_attr(f, "r0");
    ff->delta0 = fields_attr(f, "delta0");
    ff->omega = fields_attr(f, "omega");
    ff->n_dep = fields_vec(f, "/deposit/c", &ff->dep_c);
    if (ff->n_dep && fields_vec(f, "/deposit/x_edges", &ff->dep_x) != ff->n_dep + 1) {
        free(ff->dep_x);
        ff->dep_x = NULL;
    }
    ff->n_core = fields_vec(f, "/profile/core/c", &ff->core_c);
    if (ff->n_core) {
        if (fields_vec(f, "/profile/core/time", &ff->core_t) != ff->n_core ||
            fields_vec(f, "/profile/core/rotations", &ff->core_rot) != ff->n_core) {
            snprintf(err, err_size, "'%s': /profile/core datasets differ in length", path);
            goto fail;
        }
    }
    ff->n_prof = fields_vec(f, "/profile/c", &ff->prof_c);
    if (ff->n_prof && fields_vec(f, "/profile/z", &ff->prof_z) != ff->n_prof) {
        snprintf(err, err_size, "'%s': /profile/z and /profile/c differ in length", path);
        goto fail;
    }
    ff->n_samples = fields_vec(f, "/samples/c", &ff->s_c);
    if (ff->n_samples) {
        size_t n2 = 0;
        if (fields_vec(f, "/samples/phi_scaled", &ff->s_phi) != ff->n_samples ||
            gp_h5_read_int(f, "/samples/species", &ff->s_species, NULL, NULL, &n2) != 0 ||
            n2 != ff->n_samples) {
            snprintf(err, err_size, "'%s': /samples datasets differ in length", path);
            goto fail;
        }
    }
    H5Fclose(f);
    return 0;
fail:
    H5Fclose(f);
    gp_fields_release(ff);
    return -1;
}

void gp_fields_blocks_release(struct gp_fields_blocks *b)
{
    if (!b) return;
    free(b->nframes);
    free(b->t0);
    free(b->t1);
    free(b->count);
    free(b->vol);
    free(b->vvx);
    free(b->vvz);
    memset(b, 0, sizeof *b);
}

/* int64 datasets read through double (exact below 2^53) */
static int64_t *blocks_int64(hid_t f, const char *path, size_t *n)
{
    double *v = NULL;
    *n = 0;
    if (gp_h5_read_double(f, path, &v, NULL, NULL, n) != 0) return NULL;
    int64_t *o = malloc((*n ? *n : 1) * sizeof *o);
    if (o)
        for (size_t i = 0; i < *n; i++) o[i] = (int64_t)v[i];
    free(v);
    return o;
}

int gp_fields_load_blocks(const char *path, struct gp_fields_blocks *b, char *err, size_t err_size)
{
    memset(b, 0, sizeof *b);
    hid_t f = gp_h5_open(path);
    if (f < 0) {
        snprintf(err, err_size, "cannot open the fields file '%s'", path ? path : "(null)");
        return -1;
    }
    if (!gp_h5_exists(f, "/blocks")) {
        H5Fclose(f);
        return 0;
    }
    char frame[16] = "heap";
    gp_h5_get_attr_string(f, "/fields", "frame", frame, sizeof frame);
    b->tumbler = !strcmp(frame, "tumbler");
    double *xs = NULL, *zs = NULL;
    size_t nx = 0, nz = 0, nb = 0, n2 = 0, n = 0;
    hsize_t dims[4];
    int rank = 0;
    nx = fields_vec(f, "/fields/x", &xs);
    nz = fields_vec(f, "/fields/z", &zs);
    if (!nx || !nz) goto bad;
    b->nx = nx, b->nz = nz;
    b->dx = fields_attr(f, "dx"), b->dz = fields_attr(f, "dz");
    b->cell_volume = fields_attr(f, "cell_volume");
    b->x0 = xs[0] - 0.5 * b->dx, b->z0 = zs[0] - 0.5 * b->dz;
    b->L = fields_attr(f, "L"), b->r0 = fields_attr(f, "r0"), b->d_s = fields_attr(f, "d_s");
    b->phi_min = fields_attr(f, "phi_min"), b->shear_min = fields_attr(f, "shear_min");
    b->layer_u_frac = fields_attr(f, "layer_u_frac");
    b->feed_margin = fields_attr(f, "feed_margin"), b->end_margin = fields_attr(f, "end_margin");
    double mc = fields_attr(f, "min_count");
    b->min_count = isfinite(mc) ? (int64_t)mc : 1;
    b->nframes = blocks_int64(f, "/blocks/nframes", &nb);
    if (!b->nframes || !nb || fields_vec(f, "/blocks/t0", &b->t0) != nb ||
        fields_vec(f, "/blocks/t1", &b->t1) != nb)
        goto bad;
    b->nblocks = nb;
    size_t want = nb * 2 * nz * nx;
    b->count = blocks_int64(f, "/blocks/count", &n2);
    if (!b->count || n2 != want) goto bad;
    if (gp_h5_read_double(f, "/blocks/volume_sum", &b->vol, dims, &rank, &n) != 0 || n != want ||
        rank != 4 || fields_vec(f, "/blocks/vx_sum", &b->vvx) != want ||
        fields_vec(f, "/blocks/vz_sum", &b->vvz) != want)
        goto bad;
    if (!(b->dx > 0) || !(b->dz > 0) || !(b->cell_volume > 0) || !isfinite(b->d_s) ||
        (b->tumbler ? !isfinite(b->r0) : !isfinite(b->L)))
        goto bad;
    free(xs), free(zs);
    H5Fclose(f);
    return 0;
bad:
    snprintf(err, err_size, "'%s': /blocks is incomplete or inconsistent with /fields", path);
    free(xs), free(zs);
    H5Fclose(f);
    gp_fields_blocks_release(b);
    return -1;
}
