/*
 * continuum_flux.c: the Engquist-Osher flux of the cubic advective+segregation flux G(c) and the
 * status strings. Hand-written because GSL has no conservation-law fluxes; the roots of the
 * quadratic G'(c) come from gsl_poly_solve_quadratic.
 */
#include "continuum_core.h"

#include <gsl/gsl_poly.h>
#include <math.h>

const char *gp_continuum_strerror(int status)
{
    switch (status) {
    case GP_CONTINUUM_OK:
        return "success";
    case GP_CONTINUUM_EINVAL:
        return "invalid parameter";
    case GP_CONTINUUM_ENOMEM:
        return "out of memory";
    case GP_CONTINUUM_ENOCONV:
        return "newton iteration did not converge";
    case GP_CONTINUUM_EGSL:
        return "gsl routine failed";
    default:
        return "unknown status";
    }
}

static inline double cubic(double g1, double g2, double g3, double c)
{
    return c * (g1 + c * (g2 + c * g3));
}

static inline double dcubic(double g1, double g2, double g3, double c)
{
    return g1 + c * (2.0 * g2 + c * 3.0 * g3);
}

/* int_0^u max(G'(s), 0) ds, oriented (negative u integrates backwards). */
static double g_plus(double g1, double g2, double g3, double u)
{
    double r[2];
    int nr = 0;
    if (g3 != 0.0 || g2 != 0.0) nr = gsl_poly_solve_quadratic(3.0 * g3, 2.0 * g2, g1, &r[0], &r[1]);
    /* breakpoints strictly between 0 and u, ordered from 0 toward u */
    double lo = u < 0.0 ? u : 0.0, hi = u < 0.0 ? 0.0 : u;
    double bp[4];
    int nb = 0;
    bp[nb++] = 0.0;
    if (u >= 0.0) {
        for (int m = 0; m < nr; m++)
            if (r[m] > lo && r[m] < hi) bp[nb++] = r[m];
    } else {
        for (int m = nr - 1; m >= 0; m--)
            if (r[m] > lo && r[m] < hi) bp[nb++] = r[m];
    }
    bp[nb++] = u;
    double s = 0.0;
    for (int m = 0; m + 1 < nb; m++) {
        double a = bp[m], b = bp[m + 1];
        if (dcubic(g1, g2, g3, 0.5 * (a + b)) > 0.0)
            s += cubic(g1, g2, g3, b) - cubic(g1, g2, g3, a);
    }
    return s;
}

double gp_continuum_eo_flux(double g1, double g2, double g3, double u, double v, double *dFdu,
                            double *dFdv)
{
    double gpu = g_plus(g1, g2, g3, u);
    double gmv = cubic(g1, g2, g3, v) - g_plus(g1, g2, g3, v);
    if (dFdu) *dFdu = fmax(dcubic(g1, g2, g3, u), 0.0);
    if (dFdv) *dFdv = fmin(dcubic(g1, g2, g3, v), 0.0);
    return gpu + gmv;
}
