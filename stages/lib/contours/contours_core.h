/*
 * contours_core.h: pure numerics of the contours stage (no granpipe headers).
 *
 * Owns: surfaces A(R_d, R_rho), B(R_d, R_rho) built from scattered fitted points, by
 *   (a) GP_CONTOURS_TPS: thin-plate-spline radial basis interpolation in (ln R_d, ln R_rho), with
 *       the no-segregation anchor A = B = 0 at (1, 1) added as a data point, or
 *   (b) GP_CONTOURS_CUBIC: weighted least-squares full cubic polynomials in (R_d - 1, R_rho - 1)
 *       without a constant term, i.e. forced through A = B = 0 at (1, 1) as the paper's fits were;
 * the derived c_eq (labelled 0/1 in unidirectional regions, via gp_fitflux_ceq) and Phibar^2;
 * fine regular grids; marching-squares iso-lines; the minimum-segregation curve
 * dPhibar^2/dR_d = 0 at fixed R_rho; and design queries (R_rho, c) -> R_d and (R_d, R_rho) -> c
 * with propagated uncertainty; and (c) iso-cubics: for one c_eq level, the contour points of an
 * interpolated c_eq grid fitted by least squares with a cubic through (R_d, R_rho) = (1, 1), the
 * point where every iso-line meets (the paper's "cubic fits ... forced to pass through (1,1)").
 * Both surfaces are linear in the data, A(p) = sum_i w_i(p) A_i, and
 * uncertainties are propagated exactly through the weights: var A(p) = sum_i w_i^2 se_A,i^2
 * (points independent), then the delta method for c_eq and R_d (docs/numerics.md).
 *
 * Errors: int status, GP_CONTOURS_OK (0) or a negative enum gp_contours_status.
 * Ownership: inputs are borrowed for the call (the model copies what it needs); objects and
 * arrays made here are freed by the matching _destroy/_release.
 * Thread-safety: a model is immutable after create; all query functions may run concurrently on
 * one model. Functions that call GSL solvers switch the GSL error handler off around the call and
 * are marked "not thread-safe" (the handler is process-wide).
 */
#ifndef GP_CONTOURS_CORE_H
#define GP_CONTOURS_CORE_H

#include "fitflux_core.h"

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

enum gp_contours_status {
    GP_CONTOURS_OK = 0,
    GP_CONTOURS_EINVAL = -1, /* bad argument */
    GP_CONTOURS_ENOMEM = -2, /* allocation failed */
    GP_CONTOURS_ESINGULAR =
        -3, /* interpolation/fit system singular (too few or degenerate points) */
    GP_CONTOURS_EOUTSIDE = -4, /* query outside the convex hull of the data (incl. the anchor),
                                  or the requested c is not reached inside it */
    GP_CONTOURS_ENOROOT = -5,  /* no minimum of Phibar^2 in R_d on the row inside the data */
    GP_CONTOURS_EGSL = -6      /* a GSL routine failed */
};

/* Static lower-case description of a status code. Thread-safe. */
const char *gp_contours_strerror(int status);

enum gp_contours_method { GP_CONTOURS_TPS = 0, GP_CONTOURS_CUBIC = 1 };

/* One fitted mixture: position, coefficients, standard errors (0 = unknown) and covariance. */
struct gp_contours_point {
    double Rd, Rrho;
    double A, B;
    double se_A, se_B, cov_AB;
};

struct gp_contours_model; /* opaque */

/*
 * Builds a surface model from n points (R_d, R_rho >= 1 and finite). smoothing >= 0 is the TPS
 * regularisation lambda added to the kernel diagonal (0 = exact interpolation; ignored by CUBIC).
 * TPS needs >= 3 non-collinear points (besides the anchor), CUBIC >= 9 points (the anchor is
 * implicit). CUBIC weights are 1/se^2 when every point has se_A, se_B > 0, else uniform with the
 * residual variance used as the per-point variance. Returns NULL with *status set on error
 * (EINVAL, ENOMEM, ESINGULAR). Ownership: transfer to caller (gp_contours_model_destroy).
 * Not thread-safe (GSL error handler).
 */
struct gp_contours_model *gp_contours_model_create(const struct gp_contours_point *pts, size_t n,
                                                   enum gp_contours_method method, double smoothing,
                                                   int *status);

/* Frees a model. NULL-safe. */
void gp_contours_model_destroy(struct gp_contours_model *m);

/* 1 if (Rd, Rrho) is inside or on the convex hull of the data (plus anchor), else 0. */
int gp_contours_model_inside(const struct gp_contours_model *m, double Rd, double Rrho);

/* Bounding box of the data (plus anchor); any pointer may be NULL. */
void gp_contours_model_bounds(const struct gp_contours_model *m, double *Rd_min, double *Rd_max,
                              double *Rrho_min, double *Rrho_max);

/* Everything known at one point of the surfaces. */
struct gp_contours_value {
    double A, B;
    double dA_dRd, dB_dRd, dA_dRrho, dB_dRrho;
    double var_A, var_B, cov_AB; /* propagated from the points' se/cov */
    struct gp_fitflux_ceq ceq;   /* c_eq (labels 0/1 outside the reversal region) and its se */
    double dceq_dRd;             /* d c_eq / d R_d (interior c_eq only, else 0) */
    double phibar2;              /* A^2/30 + AB/30 + B^2/105 */
    double dphibar2_dRd;         /* its R_d derivative at fixed R_rho */
    int inside;                  /* gp_contours_model_inside */
};

/*
 * Evaluates the surfaces at (Rd, Rrho). *v is filled even outside the hull (extrapolation), in
 * which case EOUTSIDE is returned. Errors: EINVAL, EOUTSIDE. Thread-safe (reads the model).
 */
int gp_contours_eval(const struct gp_contours_model *m, double Rd, double Rrho,
                     struct gp_contours_value *v);

/* A regular vertex grid of derived fields; index [j*nx + i], Rd_i = Rd0 + i (Rd1-Rd0)/(nx-1). */
struct gp_contours_grid {
    size_t nx, ny;
    double Rd0, Rd1, Rrho0, Rrho1;
    double *A, *B, *ceq, *se_ceq, *phibar2;
    unsigned char *inside;
};

/*
 * Fills a grid (nx, ny >= 2). With mask_outside nonzero, vertices outside the hull get NaN in
 * every field (marching squares then skips those cells). Ownership: g's arrays are allocated here;
 * free with gp_contours_grid_release. Errors: EINVAL, ENOMEM. Thread-safe.
 */
int gp_contours_grid_fill(const struct gp_contours_model *m, size_t nx, size_t ny, double Rd0,
                          double Rd1, double Rrho0, double Rrho1, int mask_outside,
                          struct gp_contours_grid *g);

/* Frees a grid's arrays and zeroes it. NULL-safe; idempotent. */
void gp_contours_grid_release(struct gp_contours_grid *g);

struct gp_contours_polyline {
    size_t n; /* vertices */
    double *x, *y;
    int closed; /* 1 if the last vertex joins the first */
};

struct gp_contours_polylines {
    size_t n;
    struct gp_contours_polyline *lines;
};

/*
 * Marching squares on a vertex field f[j*nx + i] over [x0, x1] x [y0, y1] at `level`; cells
 * with a non-finite corner are skipped; saddles are resolved by the cell-centre average; vertices
 * equal to the level count as above. Segments are joined into maximal polylines.
 * Ownership: out's arrays are allocated here (gp_contours_polylines_release).
 * Errors: EINVAL, ENOMEM. Thread-safe.
 */
int gp_contours_isolines(const double *f, size_t nx, size_t ny, double x0, double x1, double y0,
                         double y1, double level, struct gp_contours_polylines *out);

/* Frees polylines and zeroes the struct. NULL-safe; idempotent. */
void gp_contours_polylines_release(struct gp_contours_polylines *pl);

/*
 * Minimum-segregation R_d at fixed R_rho: the root of dPhibar^2/dR_d = 0 (sign change - to +)
 * inside the data hull on that row, found by a 64-interval scan and gsl_root_fsolver_brent on the
 * analytic derivative; if several minima, the one with the smallest Phibar^2. phibar2 may be
 * NULL. Errors: EINVAL, EOUTSIDE (row outside the data), ENOROOT, EGSL. Not thread-safe (GSL).
 */
int gp_contours_minseg_Rd(const struct gp_contours_model *m, double Rrho, double *Rd,
                          double *phibar2);

/*
 * Design query: R_d with c_eq(R_d, R_rho) = c for c in (0, 1), inside the data hull. If c_eq
 * crosses c several times on the row, the smallest such R_d is returned and *n_roots (may be NULL)
 * says how many crossings the scan saw. se_Rd (may be NULL) = se(c_eq)/|dc_eq/dR_d| at the root.
 * Errors: EINVAL, EOUTSIDE (row outside the data or c not reached inside it), EGSL.
 * Not thread-safe (GSL).
 */
int gp_contours_design_Rd(const struct gp_contours_model *m, double Rrho, double c, double *Rd,
                          double *se_Rd, int *n_roots);

/*
 * Inverse query: c_eq at (R_d, R_rho) with its standard error and kind (either pointer may be
 * NULL). Errors: EINVAL, EOUTSIDE (value still returned). Thread-safe.
 */
int gp_contours_design_c(const struct gp_contours_model *m, double Rd, double Rrho, double *c,
                         double *se_c, enum gp_fitflux_ceq_kind *kind);

/* The independent ratio of an iso-cubic: t = R_d - 1 (the line is R_rho(R_d)) or t = R_rho - 1. */
enum gp_contours_iso_axis { GP_CONTOURS_ISO_RD = 0, GP_CONTOURS_ISO_RRHO = 1 };

/*
 * One iso-c_eq line fitted as a cubic through (1, 1): with t the independent ratio minus 1 and s
 * the other ratio minus 1, s = a[0] t + a[1] t^2 + a[2] t^3 (no constant term: s = 0 at t = 0).
 * The line is valid for 0 <= t <= t_max (from (1, 1) to the farthest contour point).
 */
struct gp_contours_isofit {
    double level;
    enum gp_contours_iso_axis axis;
    double a[3];
    double t_min, t_max; /* range of t over the fitted contour points */
    size_t n_points;     /* contour points fitted */
    double rms, max_abs; /* residuals s_point - s_fit, in the units of the dependent ratio */
    double rms_rel;      /* rms / (extent of the grid in the dependent ratio): picks the axis */
    double rms_dc_eq, max_dc_eq; /* |c_eq - level| on the fitted line at the points' t, c_eq
                                    bilinear in the grid, over the points with t >= t_max/10
                                    (c_eq is singular at (1, 1)) where the line stays on finite
                                    vertices (NaN if none) */
};

/*
 * Fits the iso-cubic of `level` to the marching-squares points (gp_contours_isolines) of the
 * vertex field f[j*nx + i] over [x0, x1] x [y0, y1] (x = R_d, y = R_rho; non-finite vertices are
 * skipped). Every contour point of the level, over all its polylines, enters one unweighted
 * least-squares fit (gsl_multifit_linear). Both parametrisations are fitted and the one with the
 * smaller rms_rel is kept: the iso-lines fan out of (1, 1) at every angle, and a line steeper
 * than the grid's diagonal is ill-posed as R_rho(R_d) (its R_d range shrinks as it turns
 * vertical) and well-posed as R_d(R_rho). Errors: EINVAL, ENOMEM, EOUTSIDE (fewer than 4 contour
 * points: the level is not reached in the grid), ESINGULAR, EGSL. Not thread-safe (GSL).
 */
int gp_contours_isofit_grid(const double *f, size_t nx, size_t ny, double x0, double x1, double y0,
                            double y1, double level, struct gp_contours_isofit *fit);

/*
 * The iso-c_eq line at level c in (0, 1) is the zero set of the flux-sign field
 * h_c = A + B (1 - c) (the flux at concentration c vanishes), wherever B != 0: there
 * A/B = c - 1, so c_eq = c and is interior. Unlike the labelled c_eq, h_c is as smooth as the A, B
 * surfaces: it has no jumps where c_eq switches between an interior value and a 0/1 label (at
 * A = 0 with B > 0, c_eq jumps from 1 to the label 0; at A = -B with B > 0, from 0 to 1), and
 * its zero set passes through (1, 1), where A = B = 0. Contouring h_c rather than c_eq keeps such
 * jumps from being drawn as iso-lines.
 *
 * gp_contours_flux_field writes h_c at every vertex of g (NaN where g is masked) into h
 * (nx*ny, caller-allocated). gp_contours_grid_isolines draws the level-c iso-lines of g as the
 * zero contour of h_c (marching squares). gp_contours_isofit_surface fits the level-c iso-cubic
 * (as gp_contours_isofit_grid) to that contour, with the dc_eq diagnostics from g->ceq.
 * Errors: EINVAL (c outside (0, 1)), ENOMEM; isofit_surface also as gp_contours_isofit_grid.
 * flux_field and grid_isolines are thread-safe; isofit_surface is not (GSL).
 */
int gp_contours_flux_field(const struct gp_contours_grid *g, double level, double *h);
int gp_contours_grid_isolines(const struct gp_contours_grid *g, double level,
                              struct gp_contours_polylines *out);
int gp_contours_isofit_surface(const struct gp_contours_grid *g, double level,
                               struct gp_contours_isofit *fit);

/* The point of the fitted line at parameter t (any t; valid for 0 <= t <= t_max). Thread-safe. */
void gp_contours_isofit_point(const struct gp_contours_isofit *fit, double t, double *Rd,
                              double *Rrho);

/*
 * R_d where the fitted line crosses the row R_rho, for 0 <= t <= t_max (a small tolerance
 * allowed); if it crosses several times, the smallest R_d, and *n_roots (may be NULL) says how
 * many. Errors: EINVAL, EOUTSIDE (the line does not reach R_rho). Thread-safe.
 */
int gp_contours_isofit_Rd(const struct gp_contours_isofit *fit, double Rrho, double *Rd,
                          int *n_roots);

#ifdef __cplusplus
}
#endif

#endif /* GP_CONTOURS_CORE_H */
