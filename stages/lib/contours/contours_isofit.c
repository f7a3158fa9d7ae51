/*
 * contours_isofit.c: iso-cubics, the paper's way of drawing iso-c_eq lines: contour an
 * interpolated c_eq field at a level (marching squares, contours_iso.c), then fit the contour
 * points by least squares (gsl_multifit_linear) with a cubic through (1, 1), the point of no
 * segregation where every iso-line meets. The constraint is built into the basis (t, t^2, t^3:
 * no constant term). t is scaled to [0, 1] for the fit and the coefficients scaled back, so the
 * normal equations stay well conditioned whatever the grid's extent.
 */
#include "contours_core.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_multifit.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NSCAN 512

static double poly3(const double *a, double t)
{
    return t * (a[0] + t * (a[1] + t * a[2]));
}

void gp_contours_isofit_point(const struct gp_contours_isofit *fit, double t, double *Rd,
                              double *Rrho)
{
    double s = poly3(fit->a, t);
    double x = fit->axis == GP_CONTOURS_ISO_RD ? t : s, y = fit->axis == GP_CONTOURS_ISO_RD ? s : t;
    if (Rd) *Rd = 1.0 + x;
    if (Rrho) *Rrho = 1.0 + y;
}

/* Bilinear value of the vertex field at (x, y); NaN outside the grid or next to a NaN vertex. */
static double bilinear(const double *f, size_t nx, size_t ny, double x0, double x1, double y0,
                       double y1, double x, double y)
{
    double u = (x - x0) / (x1 - x0) * (double)(nx - 1), v = (y - y0) / (y1 - y0) * (double)(ny - 1);
    const double eps = 1e-9;
    if (!(u >= -eps && u <= (double)(nx - 1) + eps && v >= -eps && v <= (double)(ny - 1) + eps))
        return NAN;
    size_t i = u <= 0 ? 0 : (size_t)u, j = v <= 0 ? 0 : (size_t)v;
    if (i > nx - 2) i = nx - 2;
    if (j > ny - 2) j = ny - 2;
    double p = fmin(fmax(u - (double)i, 0.0), 1.0), q = fmin(fmax(v - (double)j, 0.0), 1.0);
    double f00 = f[j * nx + i], f10 = f[j * nx + i + 1], f01 = f[(j + 1) * nx + i],
           f11 = f[(j + 1) * nx + i + 1];
    return (1 - p) * (1 - q) * f00 + p * (1 - q) * f10 + (1 - p) * q * f01 + p * q * f11;
}

/* Least squares s = a1 t + a2 t^2 + a3 t^3 over n points; fills a, t range and residuals. */
static int fit_axis(const double *t, const double *s, size_t n, double extent,
                    struct gp_contours_isofit *fit)
{
    double tmin = INFINITY, tmax = -INFINITY;
    for (size_t k = 0; k < n; k++) tmin = fmin(tmin, t[k]), tmax = fmax(tmax, t[k]);
    if (!(tmax > 0.0) || !(tmax - tmin > 0.0)) return GP_CONTOURS_ESINGULAR;
    gsl_matrix *X = gsl_matrix_alloc(n, 3), *C = gsl_matrix_alloc(3, 3);
    gsl_vector *y = gsl_vector_alloc(n), *c = gsl_vector_alloc(3);
    gsl_multifit_linear_workspace *w = gsl_multifit_linear_alloc(n, 3);
    int st = GP_CONTOURS_OK;
    if (!X || !C || !y || !c || !w) {
        st = GP_CONTOURS_ENOMEM;
        goto out;
    }
    for (size_t k = 0; k < n; k++) {
        double z = t[k] / tmax;
        gsl_matrix_set(X, k, 0, z);
        gsl_matrix_set(X, k, 1, z * z);
        gsl_matrix_set(X, k, 2, z * z * z);
        gsl_vector_set(y, k, s[k]);
    }
    double chisq;
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int gst = gsl_multifit_linear(X, y, c, C, &chisq, w);
    gsl_set_error_handler(old);
    if (gst) {
        st = GP_CONTOURS_EGSL;
        goto out;
    }
    for (int k = 0; k < 3; k++) fit->a[k] = gsl_vector_get(c, (size_t)k) / pow(tmax, k + 1);
    double ss = 0.0, mx = 0.0;
    for (size_t k = 0; k < n; k++) {
        double r = s[k] - poly3(fit->a, t[k]);
        ss += r * r, mx = fmax(mx, fabs(r));
    }
    fit->t_min = tmin, fit->t_max = tmax, fit->n_points = n;
    fit->rms = sqrt(ss / (double)n), fit->max_abs = mx;
    fit->rms_rel = fit->rms / extent;
out:
    gsl_multifit_linear_free(w);
    gsl_vector_free(c);
    gsl_vector_free(y);
    gsl_matrix_free(C);
    gsl_matrix_free(X);
    return st;
}

/* Fits the contour of f at f_level; level and the c_eq grid ceq (bilinear) give the dc_eq
   diagnostics. */
static int isofit(const double *f, double f_level, const double *ceq, size_t nx, size_t ny,
                  double x0, double x1, double y0, double y1, double level,
                  struct gp_contours_isofit *fit)
{
    if (!f || !ceq || !fit || nx < 2 || ny < 2 || !isfinite(level) || !isfinite(f_level) ||
        !(x1 > x0) || !(y1 > y0))
        return GP_CONTOURS_EINVAL;
    memset(fit, 0, sizeof *fit);
    struct gp_contours_polylines pl;
    int st = gp_contours_isolines(f, nx, ny, x0, x1, y0, y1, f_level, &pl);
    if (st) return st;
    size_t n = 0;
    for (size_t k = 0; k < pl.n; k++) n += pl.lines[k].n;
    if (n < 4) {
        gp_contours_polylines_release(&pl);
        return GP_CONTOURS_EOUTSIDE;
    }
    double *u = malloc(2 * n * sizeof *u);
    if (!u) {
        gp_contours_polylines_release(&pl);
        return GP_CONTOURS_ENOMEM;
    }
    double *v = u + n;
    size_t q = 0;
    for (size_t k = 0; k < pl.n; k++)
        for (size_t i = 0; i < pl.lines[k].n; i++, q++)
            u[q] = pl.lines[k].x[i] - 1.0, v[q] = pl.lines[k].y[i] - 1.0;
    gp_contours_polylines_release(&pl);
    struct gp_contours_isofit by_rd, by_rrho;
    memset(&by_rd, 0, sizeof by_rd);
    memset(&by_rrho, 0, sizeof by_rrho);
    int s1 = fit_axis(u, v, n, y1 - y0, &by_rd), s2 = fit_axis(v, u, n, x1 - x0, &by_rrho);
    if (s1 == GP_CONTOURS_ENOMEM || s2 == GP_CONTOURS_ENOMEM || (s1 && s2)) {
        free(u);
        return s1 == GP_CONTOURS_ENOMEM || s2 == GP_CONTOURS_ENOMEM ? GP_CONTOURS_ENOMEM
                                                                    : (s1 ? s1 : s2);
    }
    by_rd.axis = GP_CONTOURS_ISO_RD;
    by_rrho.axis = GP_CONTOURS_ISO_RRHO;
    *fit = s1 ? by_rrho : s2 ? by_rd : by_rrho.rms_rel < by_rd.rms_rel ? by_rrho : by_rd;
    fit->level = level;
    /* c_eq on the fitted line at the contour points' parameters, away from (1, 1) where every
       level meets and c_eq is not defined (the grid's values there say nothing about the fit) */
    double ss = 0.0, mx = 0.0;
    size_t m = 0;
    for (size_t k = 0; k < n; k++) {
        double Rd, Rr, t = fit->axis == GP_CONTOURS_ISO_RD ? u[k] : v[k];
        if (t < 0.1 * fit->t_max) continue;
        gp_contours_isofit_point(fit, t, &Rd, &Rr);
        double c = bilinear(ceq, nx, ny, x0, x1, y0, y1, Rd, Rr);
        if (!isfinite(c)) continue;
        ss += (c - level) * (c - level), m++;
        mx = fmax(mx, fabs(c - level));
    }
    fit->rms_dc_eq = m ? sqrt(ss / (double)m) : NAN;
    fit->max_dc_eq = m ? mx : NAN;
    free(u);
    return GP_CONTOURS_OK;
}

int gp_contours_isofit_grid(const double *f, size_t nx, size_t ny, double x0, double x1, double y0,
                            double y1, double level, struct gp_contours_isofit *fit)
{
    return isofit(f, level, f, nx, ny, x0, x1, y0, y1, level, fit);
}

int gp_contours_flux_field(const struct gp_contours_grid *g, double level, double *h)
{
    if (!g || !h || !g->A || !g->B || !(level > 0.0 && level < 1.0)) return GP_CONTOURS_EINVAL;
    for (size_t k = 0; k < g->nx * g->ny; k++) h[k] = g->A[k] + g->B[k] * (1.0 - level);
    return GP_CONTOURS_OK;
}

int gp_contours_grid_isolines(const struct gp_contours_grid *g, double level,
                              struct gp_contours_polylines *out)
{
    if (!g || !out) return GP_CONTOURS_EINVAL;
    double *h = malloc(g->nx * g->ny * sizeof *h);
    if (!h) return GP_CONTOURS_ENOMEM;
    int st = gp_contours_flux_field(g, level, h);
    if (!st)
        st = gp_contours_isolines(h, g->nx, g->ny, g->Rd0, g->Rd1, g->Rrho0, g->Rrho1, 0.0, out);
    free(h);
    return st;
}

int gp_contours_isofit_surface(const struct gp_contours_grid *g, double level,
                               struct gp_contours_isofit *fit)
{
    if (!g || !fit || !g->ceq) return GP_CONTOURS_EINVAL;
    double *h = malloc(g->nx * g->ny * sizeof *h);
    if (!h) return GP_CONTOURS_ENOMEM;
    int st = gp_contours_flux_field(g, level, h);
    if (!st)
        st = isofit(h, 0.0, g->ceq, g->nx, g->ny, g->Rd0, g->Rd1, g->Rrho0, g->Rrho1, level, fit);
    free(h);
    return st;
}

int gp_contours_isofit_Rd(const struct gp_contours_isofit *fit, double Rrho, double *Rd,
                          int *n_roots)
{
    if (!fit || !Rd || !isfinite(Rrho) || !(fit->t_max > 0.0)) return GP_CONTOURS_EINVAL;
    double tol = 1e-9 * fit->t_max, s = Rrho - 1.0;
    if (fit->axis == GP_CONTOURS_ISO_RRHO) {
        if (!(s >= -tol && s <= fit->t_max + tol)) return GP_CONTOURS_EOUTSIDE;
        *Rd = 1.0 + poly3(fit->a, s);
        if (n_roots) *n_roots = 1;
        return GP_CONTOURS_OK;
    }
    /* R_rho(R_d): roots of poly3(t) - s on [0, t_max], by a scan and bisection */
    double tp = 0.0, gp = poly3(fit->a, 0.0) - s, first = NAN;
    int nr = 0;
    for (int k = 1; k <= NSCAN; k++) {
        double t = fit->t_max * k / NSCAN, g = poly3(fit->a, t) - s;
        if ((gp < 0.0) != (g < 0.0) || gp == 0.0) {
            if (nr++ == 0) {
                double a = tp, b = t, ga = gp;
                for (int it = 0; it < 200 && b - a > 1e-15 * fit->t_max && ga != 0.0; it++) {
                    double mid = 0.5 * (a + b), gm = poly3(fit->a, mid) - s;
                    if ((gm < 0.0) == (ga < 0.0))
                        a = mid, ga = gm;
                    else
                        b = mid;
                }
                first = ga == 0.0 ? a : 0.5 * (a + b);
            }
        }
        tp = t, gp = g;
    }
    if (n_roots) *n_roots = nr;
    if (!isfinite(first)) return GP_CONTOURS_EOUTSIDE;
    *Rd = 1.0 + first;
    return GP_CONTOURS_OK;
}
