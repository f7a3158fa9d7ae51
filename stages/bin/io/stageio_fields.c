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
