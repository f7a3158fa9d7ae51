/*
 * fitflux_fit.c: the joint weighted linear least-squares fit of Phi(c) = A g1 + B g2 with
 * g1 = c(1-c), g2 = c(1-c)^2 (gsl_multifit_wlinear), c_eq with its labels and delta-method error,
 * and Phibar^2 in closed form and by quadrature (gsl_integration_qags).
 */
#include "fitflux_core.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>
#include <gsl/gsl_multifit.h>
#include <math.h>
#include <stdlib.h>

double gp_fitflux_phi(double A, double B, double c)
{
    double u = 1.0 - c;
    return c * u * (A + B * u);
}

int gp_fitflux_fit_points(const double *c, const double *Phi, const double *w, size_t n,
                          int weights_are_invvar, struct gp_fitflux_fit *out)
{
    if (!c || !Phi || !out) return GP_FITFLUX_EINVAL;
    size_t m = 0;
    for (size_t i = 0; i < n; i++) {
        double wi = w ? w[i] : 1.0;
        if (isfinite(c[i]) && isfinite(Phi[i]) && isfinite(wi) && wi > 0.0) m++;
    }
    if (m < 3) return GP_FITFLUX_ENODATA;

    int st = GP_FITFLUX_OK;
    gsl_matrix *X = gsl_matrix_alloc(m, 2), *cov = gsl_matrix_alloc(2, 2);
    gsl_vector *y = gsl_vector_alloc(m), *wv = gsl_vector_alloc(m), *coef = gsl_vector_alloc(2);
    gsl_multifit_linear_workspace *ws = gsl_multifit_linear_alloc(m, 2);
    if (!X || !cov || !y || !wv || !coef || !ws) {
        st = GP_FITFLUX_ENOMEM;
        goto done;
    }
    size_t r = 0;
    for (size_t i = 0; i < n; i++) {
        double wi = w ? w[i] : 1.0;
        if (!(isfinite(c[i]) && isfinite(Phi[i]) && isfinite(wi) && wi > 0.0)) continue;
        double g1 = c[i] * (1.0 - c[i]);
        gsl_matrix_set(X, r, 0, g1);
        gsl_matrix_set(X, r, 1, g1 * (1.0 - c[i]));
        gsl_vector_set(y, r, Phi[i]);
        gsl_vector_set(wv, r, wi);
        r++;
    }
    double chisq = 0.0;
    size_t rank = 0;
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    /* The tsvd variant reports the effective rank, so a degenerate design is detected. */
    int gst = gsl_multifit_wlinear_tsvd(X, wv, y, 1e-12, coef, cov, &chisq, &rank, ws);
    gsl_set_error_handler(old);
    if (gst) {
        st = GP_FITFLUX_EGSL;
        goto done;
    }
    if (rank < 2) {
        st = GP_FITFLUX_ESINGULAR;
        goto done;
    }
    double scale = weights_are_invvar ? 1.0 : chisq / (double)(m - 2);
    out->A = gsl_vector_get(coef, 0);
    out->B = gsl_vector_get(coef, 1);
    for (int a = 0; a < 2; a++)
        for (int b = 0; b < 2; b++) out->cov[a][b] = scale * gsl_matrix_get(cov, a, b);
    out->se_A = sqrt(out->cov[0][0]);
    out->se_B = sqrt(out->cov[1][1]);
    out->chisq = chisq;
    out->npoints = m;
    out->dof = m - 2;
done:
    gsl_multifit_linear_free(ws);
    gsl_vector_free(coef);
    gsl_vector_free(wv);
    gsl_vector_free(y);
    gsl_matrix_free(cov);
    gsl_matrix_free(X);
    return st;
}

int gp_fitflux_fit_bins(const struct gp_fitflux_bin *bins, size_t nbins,
                        enum gp_fitflux_weight weight, struct gp_fitflux_fit *out)
{
    if (!bins || !out || nbins == 0) return GP_FITFLUX_EINVAL;
    double *buf = malloc(3 * nbins * sizeof *buf);
    if (!buf) return GP_FITFLUX_ENOMEM;
    double *c = buf, *p = buf + nbins, *w = buf + 2 * nbins;
    for (size_t k = 0; k < nbins; k++) {
        const struct gp_fitflux_bin *b = &bins[k];
        c[k] = b->c_mean;
        p[k] = b->phi_mean;
        w[k] = 0.0;
        if (b->n == 0) continue;
        switch (weight) {
        case GP_FITFLUX_WEIGHT_COUNT:
            w[k] = (double)b->n;
            break;
        case GP_FITFLUX_WEIGHT_NONE:
            w[k] = 1.0;
            break;
        case GP_FITFLUX_WEIGHT_INVVAR:
            if (b->n >= 2 && b->phi_sd > 0.0) w[k] = (double)b->n / (b->phi_sd * b->phi_sd);
            break;
        default:
            free(buf);
            return GP_FITFLUX_EINVAL;
        }
    }
    int st = gp_fitflux_fit_points(c, p, w, nbins, weight == GP_FITFLUX_WEIGHT_INVVAR, out);
    free(buf);
    return st;
}

int gp_fitflux_ceq(double A, double B, const double cov[2][2], struct gp_fitflux_ceq *out)
{
    if (!out || !isfinite(A) || !isfinite(B)) return GP_FITFLUX_EINVAL;
    /* The bracket A + B(1-c) is linear in c: A at c = 1 and A + B at c = 0. */
    double f1 = A, f0 = A + B;
    out->se = 0.0;
    out->stable = 0;
    out->interior = 0;
    if (f0 * f1 < 0.0) {
        out->kind = GP_FITFLUX_CEQ_INTERIOR;
        out->interior = 1;
        out->stable = A > 0.0;
        out->c_eq = 1.0 + A / B;
        if (cov) {
            /* d c_eq/dA = 1/B, d c_eq/dB = -A/B^2 */
            double gA = 1.0 / B, gB = -A / (B * B);
            double v = gA * gA * cov[0][0] + 2.0 * gA * gB * cov[0][1] + gB * gB * cov[1][1];
            out->se = v > 0.0 ? sqrt(v) : 0.0;
        }
    } else if (f0 == 0.0 && f1 == 0.0) {
        out->kind = GP_FITFLUX_CEQ_NONE;
        out->c_eq = NAN;
    } else if (f0 >= 0.0 && f1 >= 0.0) {
        out->kind = GP_FITFLUX_CEQ_RISE;
        out->c_eq = 0.0;
    } else {
        out->kind = GP_FITFLUX_CEQ_SINK;
        out->c_eq = 1.0;
    }
    return GP_FITFLUX_OK;
}

double gp_fitflux_phibar2(double A, double B)
{
    return A * A / 30.0 + A * B / 30.0 + B * B / 105.0;
}

void gp_fitflux_phibar2_grad(double A, double B, double *dA, double *dB)
{
    if (dA) *dA = 2.0 * A / 30.0 + B / 30.0;
    if (dB) *dB = A / 30.0 + 2.0 * B / 105.0;
}

struct phi2_params {
    double A, B;
};

static double phi2_integrand(double c, void *p)
{
    const struct phi2_params *q = p;
    double v = gp_fitflux_phi(q->A, q->B, c);
    return v * v;
}

int gp_fitflux_phibar2_quad(double A, double B, double *value, double *abserr)
{
    if (!value || !isfinite(A) || !isfinite(B)) return GP_FITFLUX_EINVAL;
    gsl_integration_workspace *ws = gsl_integration_workspace_alloc(64);
    if (!ws) return GP_FITFLUX_ENOMEM;
    struct phi2_params p = {A, B};
    gsl_function F = {phi2_integrand, &p};
    double v = 0.0, err = 0.0;
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int gst = gsl_integration_qags(&F, 0.0, 1.0, 0.0, 1e-13, 64, ws, &v, &err);
    gsl_set_error_handler(old);
    gsl_integration_workspace_free(ws);
    /* A polynomial integrand can hit GSL_EROUND at this tolerance after converging; accept it. */
    if (gst && gst != GSL_EROUND) return GP_FITFLUX_EGSL;
    *value = v;
    if (abserr) *abserr = err;
    return GP_FITFLUX_OK;
}
