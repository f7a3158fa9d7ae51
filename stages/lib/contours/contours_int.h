/* contours_int.h: model internals shared by the contours core files (not installed). */
#ifndef GP_CONTOURS_INT_H
#define GP_CONTOURS_INT_H

#include "contours_core.h"

#include <gsl/gsl_matrix.h>
#include <gsl/gsl_permutation.h>

#define GP_CONTOURS_NCUBIC 9

struct gp_contours_model {
    enum gp_contours_method method;
    size_t n;                  /* data points used (TPS: including the anchor) */
    double *px, *py;           /* point coordinates: TPS (ln Rd, ln Rrho), CUBIC (Rd-1, Rrho-1) */
    double *varA, *varB, *cov; /* per-point variances used for propagation */
    /* TPS: LU of the (n+3) system and the coefficients for A and B */
    gsl_matrix *lu;
    gsl_permutation *perm;
    double *tA, *tB; /* n+3 each: kernel weights then (a0, a1, a2) */
    /* CUBIC: coefficients and hat matrices H (9 x n): coef = H data */
    double cA[GP_CONTOURS_NCUBIC], cB[GP_CONTOURS_NCUBIC];
    double *HA, *HB;
    /* convex hull of (Rd, Rrho), counter-clockwise */
    size_t nh;
    double *hx, *hy;
    double bb[4]; /* Rd_min, Rd_max, Rrho_min, Rrho_max */
};

/* [lo, hi] of R_d where the row R_rho crosses the hull; 0 on success, -1 if it misses. */
int gp__contours_row_range(const struct gp_contours_model *m, double Rrho, double *lo, double *hi);

#endif /* GP_CONTOURS_INT_H */
