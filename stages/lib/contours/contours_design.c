/*
 * contours_design.c: the minimum-segregation curve and the design queries, by scanning a row of
 * the surface inside the data hull for sign changes and refining each with
 * gsl_root_fsolver_brent on the interpolant (analytic derivatives from gp_contours_eval).
 */
#include "contours_int.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_roots.h>
#include <math.h>

#define NSCAN 64

struct row_fn {
    const struct gp_contours_model *m;
    double Rrho, target;
    int mode; /* 0: dPhibar^2/dRd, 1: A + B (1 - target) */
};

static double row_eval(double Rd, void *p)
{
    const struct row_fn *r = p;
    struct gp_contours_value v;
    int st = gp_contours_eval(r->m, Rd, r->Rrho, &v);
    if (st && st != GP_CONTOURS_EOUTSIDE) return NAN;
    /* mode 1: the flux-sign field A + B (1 - c), zero exactly where c_eq = c (B != 0), and
       continuous where the labelled c_eq jumps (contours_core.h) */
    return r->mode == 0 ? v.dphibar2_dRd : v.A + v.B * (1.0 - r->target);
}

static int brent(struct row_fn *rf, double a, double b, double *root)
{
    gsl_function F = {row_eval, rf};
    gsl_root_fsolver *s = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
    if (!s) return GP_CONTOURS_ENOMEM;
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int st = gsl_root_fsolver_set(s, &F, a, b), it = 0;
    while (!st && it++ < 200) {
        st = gsl_root_fsolver_iterate(s);
        if (st) break;
        double lo = gsl_root_fsolver_x_lower(s), hi = gsl_root_fsolver_x_upper(s);
        if (gsl_root_test_interval(lo, hi, 1e-13, 1e-13) == GSL_SUCCESS) break;
    }
    *root = gsl_root_fsolver_root(s);
    gsl_set_error_handler(old);
    gsl_root_fsolver_free(s);
    return st ? GP_CONTOURS_EGSL : GP_CONTOURS_OK;
}

/* Endpoints of the row shrunk by a hair so every scan point is inside the hull. */
static int row(const struct gp_contours_model *m, double Rrho, double *a, double *b)
{
    if (!m || !isfinite(Rrho)) return GP_CONTOURS_EINVAL;
    if (gp__contours_row_range(m, Rrho, a, b)) return GP_CONTOURS_EOUTSIDE;
    double eps = 1e-12 * (m->bb[1] - m->bb[0]);
    *a += eps, *b -= eps;
    if (!(*b > *a)) return GP_CONTOURS_EOUTSIDE;
    return GP_CONTOURS_OK;
}

int gp_contours_minseg_Rd(const struct gp_contours_model *m, double Rrho, double *Rd,
                          double *phibar2)
{
    double a, b;
    if (!Rd) return GP_CONTOURS_EINVAL;
    int st = row(m, Rrho, &a, &b);
    if (st) return st;
    struct row_fn rf = {m, Rrho, 0.0, 0};
    double best = INFINITY, bestRd = NAN, xp = a, fp = row_eval(a, &rf);
    for (int k = 1; k <= NSCAN; k++) {
        double x = a + (b - a) * k / NSCAN, f = row_eval(x, &rf);
        if (fp < 0.0 && f >= 0.0) { /* minimum of Phibar^2 */
            double r = x;
            if (f > 0.0 && (st = brent(&rf, xp, x, &r))) return st;
            struct gp_contours_value v;
            gp_contours_eval(m, r, Rrho, &v);
            if (v.phibar2 < best) best = v.phibar2, bestRd = r;
        }
        xp = x, fp = f;
    }
    if (!isfinite(bestRd)) return GP_CONTOURS_ENOROOT;
    *Rd = bestRd;
    if (phibar2) *phibar2 = best;
    return GP_CONTOURS_OK;
}

int gp_contours_design_Rd(const struct gp_contours_model *m, double Rrho, double c, double *Rd,
                          double *se_Rd, int *n_roots)
{
    double a, b;
    if (!Rd || !(c > 0.0 && c < 1.0)) return GP_CONTOURS_EINVAL;
    int st = row(m, Rrho, &a, &b);
    if (st) return st;
    struct row_fn rf = {m, Rrho, c, 1};
    double xp = a, fp = row_eval(a, &rf), first = NAN;
    int nr = 0;
    for (int k = 1; k <= NSCAN; k++) {
        double x = a + (b - a) * k / NSCAN, f = row_eval(x, &rf);
        if (isfinite(fp) && isfinite(f) && ((fp < 0.0) != (f < 0.0) || fp == 0.0)) {
            if (nr++ == 0) {
                double r = fp == 0.0 ? xp : x;
                if (fp != 0.0 && f != 0.0 && (st = brent(&rf, xp, x, &r))) return st;
                first = r;
            }
        }
        xp = x, fp = f;
    }
    if (n_roots) *n_roots = nr;
    if (!isfinite(first)) return GP_CONTOURS_EOUTSIDE;
    *Rd = first;
    if (se_Rd) {
        struct gp_contours_value v;
        gp_contours_eval(m, first, Rrho, &v);
        *se_Rd = v.dceq_dRd != 0.0 ? v.ceq.se / fabs(v.dceq_dRd) : INFINITY;
    }
    return GP_CONTOURS_OK;
}

int gp_contours_design_c(const struct gp_contours_model *m, double Rd, double Rrho, double *c,
                         double *se_c, enum gp_fitflux_ceq_kind *kind)
{
    struct gp_contours_value v;
    int st = gp_contours_eval(m, Rd, Rrho, &v);
    if (st && st != GP_CONTOURS_EOUTSIDE) return st;
    if (c) *c = v.ceq.c_eq;
    if (se_c) *se_c = v.ceq.se;
    if (kind) *kind = v.ceq.kind;
    return st;
}
