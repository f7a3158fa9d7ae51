/*
 * gp_mock_fields.h: test-only writer of synthetic `fields` artifacts (docs/formats.md) for the
 * analysis-stage tests: flux samples from a known (A, B), an optional heap deposit profile and
 * an optional tumbler core series. Header-only.
 */
#ifndef GP_MOCK_FIELDS_H
#define GP_MOCK_FIELDS_H

#include "gp_stageio.h"

#include <math.h>
#include <stdlib.h>

struct gp_mock_fields {
    const char *frame;  /* "heap" | "tumbler" */
    const char *source; /* "dem" | "continuum" */
    double c_bar, R_d, R_rho, A, B, noise;
    size_t n_samples; /* spread over c in [c_lo, c_hi] */
    double c_lo, c_hi;
    const double *dep_c; /* 50 values or NULL */
    double L;
    const double *core_c; /* n_core values or NULL */
    size_t n_core;
    unsigned long long seed;
};

static double gp_mock_rnd_(unsigned long long *s)
{
    *s = *s * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(*s >> 11) / 9007199254740992.0;
}

static inline int gp_mock_fields_write(const char *path, const struct gp_mock_fields *m)
{
    hid_t f = gp_h5_create(path);
    if (f < 0) return -1;
    size_t n = m->n_samples;
    double *c = calloc(n + 1, sizeof *c), *p = calloc(n + 1, sizeof *p);
    int *sp = calloc(n + 1, sizeof *sp);
    unsigned long long s = m->seed ? m->seed : 7;
    for (size_t i = 0; i < n; i++) {
        double cc = m->c_lo + (m->c_hi - m->c_lo) * gp_mock_rnd_(&s);
        double a = gp_mock_rnd_(&s) + 1e-300, b = gp_mock_rnd_(&s);
        double g = sqrt(-2 * log(a)) * cos(2 * M_PI * b);
        double phi = cc * (1 - cc) * (m->A + m->B * (1 - cc)) + m->noise * g;
        sp[i] = (int)(i % 2);
        c[i] = cc, p[i] = sp[i] == 0 ? phi : -phi;
    }
    hsize_t dn = n;
    int e = gp_h5_provenance(f, "bin", "feedbeef", "test", "granpipe.fields/1");
    double z0 = 0;
    e |= gp_h5_write_1d(f, "/fields/x", 1, &z0, "m");
    e |= gp_h5_write_1d(f, "/samples/c", n, c, "1");
    e |= gp_h5_write_1d(f, "/samples/phi_scaled", n, p, "1");
    e |= gp_h5_write(f, "/samples/species", H5T_NATIVE_INT32, 1, &dn, sp, "1");
    e |= gp_h5_set_attr_string(f, "/fields", "frame", m->frame ? m->frame : "heap");
    e |= gp_h5_set_attr_string(f, "/fields", "source", m->source ? m->source : "dem");
    e |= gp_h5_set_attr_double(f, "/fields", "c_bar", m->c_bar);
    e |= gp_h5_set_attr_double(f, "/fields", "R_d", m->R_d);
    e |= gp_h5_set_attr_double(f, "/fields", "R_rho", m->R_rho);
    e |= gp_h5_set_attr_double(f, "/fields", "d_s", 1.5e-3);
    if (m->dep_c) {
        double x[51];
        for (int k = 0; k <= 50; k++) x[k] = m->L * k / 50.0;
        e |= gp_h5_write_1d(f, "/deposit/x_edges", 51, x, "m");
        e |= gp_h5_write_1d(f, "/deposit/c", 50, m->dep_c, "1");
        e |= gp_h5_set_attr_double(f, "/fields", "L", m->L);
    }
    if (m->core_c) {
        double *t = calloc(m->n_core, sizeof *t), *r = calloc(m->n_core, sizeof *r);
        for (size_t k = 0; k < m->n_core; k++) t[k] = 0.1 * (double)k, r[k] = t[k] / 6;
        e |= gp_h5_write_1d(f, "/profile/core/time", m->n_core, t, "s");
        e |= gp_h5_write_1d(f, "/profile/core/rotations", m->n_core, r, "1");
        e |= gp_h5_write_1d(f, "/profile/core/c", m->n_core, m->core_c, "1");
        double s2 = 0;
        size_t first = 3 * m->n_core / 4;
        for (size_t k = first; k < m->n_core; k++) s2 += m->core_c[k];
        e |= gp_h5_set_attr_double(f, "/fields", "c_core", s2 / (double)(m->n_core - first));
        free(t), free(r);
    }
    H5Fclose(f);
    free(c), free(p), free(sp);
    return e ? -1 : 0;
}

#endif /* GP_MOCK_FIELDS_H */
