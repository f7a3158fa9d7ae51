/* test_contours_core.c: surfaces, marching squares, min-segregation curve and design queries on
   analytic surfaces (synthetic coefficients chosen for the test, not published values). */
#include "contours_core.h"
#include "gp_test.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_roots.h>

/* Analytic surfaces with a reversal region; A = B = 0 at (1, 1). */
static double an_A(double Rd, double Rr)
{
    double a = log(Rd), b = log(Rr);
    return 0.3 * a - 0.05 * b + 0.04 * a * a - 0.02 * a * b;
}

static double an_B(double Rd, double Rr)
{
    double a = log(Rd), b = log(Rr);
    return -0.05 * a - 0.25 * b + 0.03 * b * b;
}

static double an_ceq(double Rd, double Rr)
{
    struct gp_fitflux_ceq q;
    gp_fitflux_ceq(an_A(Rd, Rr), an_B(Rd, Rr), NULL, &q);
    return q.c_eq;
}

/* 9 x 11 grid over [1, 3] x [1, 5] (includes (1, 1)), se 0.01 on every point */
static size_t make_points(struct gp_contours_point *p, double (*fa)(double, double),
                          double (*fb)(double, double))
{
    size_t n = 0;
    for (int i = 0; i < 9; i++)
        for (int j = 0; j < 11; j++) {
            double Rd = 1.0 + 2.0 * i / 8.0, Rr = 1.0 + 4.0 * j / 10.0;
            p[n] = (struct gp_contours_point){Rd, Rr, fa(Rd, Rr), fb(Rd, Rr), 0.01, 0.01, 0.0};
            n++;
        }
    return n;
}

static void check_interp(enum gp_contours_method meth, double tolAB, double tolc,
                         int *gp_test_failed_)
{
    struct gp_contours_point pts[99];
    size_t n = make_points(pts, an_A, an_B);
    int st;
    struct gp_contours_model *m = gp_contours_model_create(pts, n, meth, 0.0, &st);
    GP_ASSERT_MSG(m, "create: %s", gp_contours_strerror(st));
    double eA = 0, eB = 0, ec = 0;
    for (int i = 0; i < 40; i++)
        for (int j = 0; j < 40; j++) {
            double Rd = 1.0 + 2.0 * (i + 0.37) / 40.0, Rr = 1.0 + 4.0 * (j + 0.61) / 40.0;
            struct gp_contours_value v;
            GP_ASSERT_EQ_INT(gp_contours_eval(m, Rd, Rr, &v), 0);
            eA = fmax(eA, fabs(v.A - an_A(Rd, Rr)));
            eB = fmax(eB, fabs(v.B - an_B(Rd, Rr)));
            if (Rr > 1.5) ec = fmax(ec, fabs(v.ceq.c_eq - an_ceq(Rd, Rr)));
        }
    printf("  method %d: max |dA| %.2e |dB| %.2e |dc_eq| (Rrho > 1.5) %.2e\n", meth, eA, eB, ec);
    GP_ASSERT(eA < tolAB && eB < tolAB && ec < tolc);
    gp_contours_model_destroy(m);
}

GP_TEST(tps_interpolation_error)
{
    check_interp(GP_CONTOURS_TPS, 2e-3, 1e-2, gp_test_failed_);
}

GP_TEST(cubic_interpolation_error)
{
    check_interp(GP_CONTOURS_CUBIC, 1e-2, 6e-2, gp_test_failed_); /* ln is not a cubic */
}

static double poly_A(double Rd, double Rr)
{
    double x = Rd - 1, y = Rr - 1;
    return 0.2 * x - 0.05 * y + 0.01 * x * y - 0.02 * x * x * x + 0.003 * y * y * y;
}

static double poly_B(double Rd, double Rr)
{
    double x = Rd - 1, y = Rr - 1;
    return -0.1 * y - 0.02 * x * x + 0.004 * x * y * y;
}

GP_TEST(cubic_exact_on_cubic_and_anchor)
{
    struct gp_contours_point pts[99];
    size_t n = make_points(pts, poly_A, poly_B);
    int st;
    struct gp_contours_model *m =
        gp_contours_model_create(pts + 1, n - 1, GP_CONTOURS_CUBIC, 0, &st);
    GP_ASSERT(m);
    struct gp_contours_value v;
    gp_contours_eval(m, 1.0, 1.0, &v);
    GP_ASSERT_ABS(v.A, 0.0, 0);
    GP_ASSERT_ABS(v.B, 0.0, 0);
    GP_ASSERT_EQ_INT(v.ceq.kind, GP_FITFLUX_CEQ_NONE);
    GP_ASSERT_EQ_INT(gp_contours_eval(m, 2.3, 3.7, &v), 0);
    GP_ASSERT_ABS(v.A, poly_A(2.3, 3.7), 1e-12);
    GP_ASSERT_ABS(v.B, poly_B(2.3, 3.7), 1e-12);
    double h = 1e-6;
    GP_ASSERT_ABS(v.dA_dRd, (poly_A(2.3 + h, 3.7) - poly_A(2.3 - h, 3.7)) / (2 * h), 1e-8);
    GP_ASSERT_ABS(v.dB_dRrho, (poly_B(2.3, 3.7 + h) - poly_B(2.3, 3.7 - h)) / (2 * h), 1e-8);
    gp_contours_model_destroy(m);
}

GP_TEST(tps_exact_at_nodes_and_error_propagation)
{
    struct gp_contours_point pts[99];
    size_t n = make_points(pts, an_A, an_B);
    pts[40].se_A = 0.03; /* one point with a larger error */
    struct gp_contours_model *m = gp_contours_model_create(pts, n, GP_CONTOURS_TPS, 0, NULL);
    GP_ASSERT(m);
    struct gp_contours_value v;
    GP_ASSERT_EQ_INT(gp_contours_eval(m, pts[40].Rd, pts[40].Rrho, &v), 0);
    GP_ASSERT_ABS(v.A, pts[40].A, 1e-10);
    GP_ASSERT_ABS(v.B, pts[40].B, 1e-10);
    GP_ASSERT_REL(sqrt(v.var_A), 0.03, 1e-6); /* interpolating weights are a unit vector */
    GP_ASSERT_REL(sqrt(v.var_B), 0.01, 1e-6);
    /* analytic gradient vs finite differences of the interpolant */
    struct gp_contours_value vp, vm;
    double h = 1e-6, Rd = 1.83, Rr = 2.71;
    gp_contours_eval(m, Rd, Rr, &v);
    gp_contours_eval(m, Rd + h, Rr, &vp);
    gp_contours_eval(m, Rd - h, Rr, &vm);
    GP_ASSERT_ABS(v.dA_dRd, (vp.A - vm.A) / (2 * h), 1e-7);
    GP_ASSERT_ABS(v.dphibar2_dRd, (vp.phibar2 - vm.phibar2) / (2 * h), 1e-8);
    gp_contours_eval(m, Rd, Rr + h, &vp);
    gp_contours_eval(m, Rd, Rr - h, &vm);
    GP_ASSERT_ABS(v.dB_dRrho, (vp.B - vm.B) / (2 * h), 1e-7);
    /* between nodes the propagated se is positive and below the node value */
    GP_ASSERT(v.ceq.se > 0 && sqrt(v.var_A) < 0.0101);
    gp_contours_model_destroy(m);
}

static double dist_sq(double x, double y)
{
    return x * x + y * y;
}

GP_TEST(marching_squares_circle_and_line)
{
    enum { NX = 101, NY = 81 };
    static double f[NX * NY], g[NX * NY];
    for (int j = 0; j < NY; j++)
        for (int i = 0; i < NX; i++) {
            double x = -1.0 + 2.0 * i / (NX - 1), y = -1.0 + 2.0 * j / (NY - 1);
            f[j * NX + i] = dist_sq(x - 0.1, y);
            g[j * NX + i] = x + 2 * y;
        }
    struct gp_contours_polylines pl;
    GP_ASSERT_EQ_INT(gp_contours_isolines(f, NX, NY, -1, 1, -1, 1, 0.25, &pl), 0);
    GP_ASSERT_EQ_INT(pl.n, 1);
    GP_ASSERT(pl.lines[0].closed);
    GP_ASSERT(pl.lines[0].n > 100);
    double emax = 0;
    for (size_t k = 0; k < pl.lines[0].n; k++)
        emax = fmax(emax, fabs(sqrt(dist_sq(pl.lines[0].x[k] - 0.1, pl.lines[0].y[k])) - 0.5));
    GP_ASSERT_MSG(emax < 1e-3, "circle error %g", emax); /* O(h^2) */
    gp_contours_polylines_release(&pl);
    GP_ASSERT_EQ_INT(gp_contours_isolines(g, NX, NY, -1, 1, -1, 1, 0.3, &pl), 0);
    GP_ASSERT_EQ_INT(pl.n, 1);
    GP_ASSERT(!pl.lines[0].closed);
    for (size_t k = 0; k < pl.lines[0].n; k++)
        GP_ASSERT_ABS(pl.lines[0].x[k] + 2 * pl.lines[0].y[k], 0.3, 1e-12);
    /* endpoints on the boundary */
    size_t last = pl.lines[0].n - 1;
    GP_ASSERT(fabs(fabs(pl.lines[0].x[0]) - 1) < 1e-12 || fabs(fabs(pl.lines[0].y[0]) - 1) < 1e-12);
    GP_ASSERT(fabs(fabs(pl.lines[0].x[last]) - 1) < 1e-12 ||
              fabs(fabs(pl.lines[0].y[last]) - 1) < 1e-12);
    gp_contours_polylines_release(&pl);
    /* two circles -> two closed lines; a NaN hole splits the line */
    for (int j = 0; j < NY; j++)
        for (int i = 0; i < NX; i++) {
            double x = -1.0 + 2.0 * i / (NX - 1), y = -1.0 + 2.0 * j / (NY - 1);
            f[j * NX + i] = fmin(dist_sq(x - 0.5, y), dist_sq(x + 0.5, y));
        }
    GP_ASSERT_EQ_INT(gp_contours_isolines(f, NX, NY, -1, 1, -1, 1, 0.04, &pl), 0);
    GP_ASSERT_EQ_INT(pl.n, 2);
    GP_ASSERT(pl.lines[0].closed && pl.lines[1].closed);
    gp_contours_polylines_release(&pl);
    g[40 * NX + 40] = NAN;
    GP_ASSERT_EQ_INT(gp_contours_isolines(g, NX, NY, -1, 1, -1, 1, g[40 * NX + 41] - 1e-9, &pl), 0);
    GP_ASSERT(pl.n >= 1);
    gp_contours_polylines_release(&pl);
    GP_ASSERT_EQ_INT(gp_contours_isolines(g, 1, NY, -1, 1, -1, 1, 0.3, &pl), GP_CONTOURS_EINVAL);
}

GP_TEST(ceq_isolines_on_grid)
{
    struct gp_contours_point pts[99];
    size_t n = make_points(pts, an_A, an_B);
    struct gp_contours_model *m = gp_contours_model_create(pts, n, GP_CONTOURS_TPS, 0, NULL);
    GP_ASSERT(m);
    struct gp_contours_grid g;
    GP_ASSERT_EQ_INT(gp_contours_grid_fill(m, 81, 101, 1, 3, 1, 5, 1, &g), 0);
    for (int l = 1; l <= 9; l++) {
        struct gp_contours_polylines pl;
        double level = 0.1 * l;
        GP_ASSERT_EQ_INT(gp_contours_isolines(g.ceq, g.nx, g.ny, 1, 3, 1, 5, level, &pl), 0);
        GP_ASSERT(pl.n >= 1);
        double emax = 0;
        for (size_t k = 0; k < pl.n; k++)
            for (size_t q = 0; q < pl.lines[k].n; q++)
                if (pl.lines[k].y[q] > 1.5)
                    emax = fmax(emax, fabs(an_ceq(pl.lines[k].x[q], pl.lines[k].y[q]) - level));
        GP_ASSERT_MSG(emax < 0.02, "level %g: analytic c_eq on the line off by %g", level, emax);
        gp_contours_polylines_release(&pl);
    }
    gp_contours_grid_release(&g);
    gp_contours_model_destroy(m);
}

/* reference: root in Rd of an analytic function on a row */
struct an_row {
    double Rr, c;
    int mode;
};

static double an_row_f(double Rd, void *p)
{
    const struct an_row *r = p;
    if (r->mode == 1) return an_ceq(Rd, r->Rr) - r->c;
    double h = 1e-6;
    return (gp_fitflux_phibar2(an_A(Rd + h, r->Rr), an_B(Rd + h, r->Rr)) -
            gp_fitflux_phibar2(an_A(Rd - h, r->Rr), an_B(Rd - h, r->Rr))) /
           (2 * h);
}

static double an_root(struct an_row *r, double a, double b)
{
    gsl_function F = {an_row_f, r};
    gsl_root_fsolver *s = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
    gsl_root_fsolver_set(s, &F, a, b);
    for (int it = 0; it < 200; it++) {
        gsl_root_fsolver_iterate(s);
        if (gsl_root_test_interval(gsl_root_fsolver_x_lower(s), gsl_root_fsolver_x_upper(s), 1e-12,
                                   0) == GSL_SUCCESS)
            break;
    }
    double x = gsl_root_fsolver_root(s);
    gsl_root_fsolver_free(s);
    return x;
}

GP_TEST(design_round_trip_and_reference)
{
    struct gp_contours_point pts[99];
    size_t n = make_points(pts, an_A, an_B);
    for (int meth = 0; meth < 2; meth++) {
        struct gp_contours_model *m = gp_contours_model_create(pts, n, meth, 0, NULL);
        GP_ASSERT(m);
        const double Rrs[3] = {2.0, 3.0, 4.5}, cs[3] = {0.3, 0.5, 0.7};
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) {
                double Rd, se, c, sec;
                int nr;
                int st = gp_contours_design_Rd(m, Rrs[a], cs[b], &Rd, &se, &nr);
                struct an_row r = {Rrs[a], cs[b], 1};
                double ref = an_root(&r, 1.0001, 3.0);
                if (an_ceq(3.0, Rrs[a]) > cs[b]) { /* not reached inside the data */
                    GP_ASSERT_EQ_INT(st, GP_CONTOURS_EOUTSIDE);
                    continue;
                }
                GP_ASSERT_MSG(st == 0, "design Rrho %g c %g: %s", Rrs[a], cs[b],
                              gp_contours_strerror(st));
                GP_ASSERT_EQ_INT(nr, 1);
                GP_ASSERT_EQ_INT(gp_contours_design_c(m, Rd, Rrs[a], &c, &sec, NULL), 0);
                GP_ASSERT_ABS(c, cs[b], 1e-9); /* round trip on the interpolant */
                GP_ASSERT_MSG(fabs(Rd - ref) < 0.03, "method %d Rd %g vs analytic %g", meth, Rd,
                              ref);
                GP_ASSERT(se > 0 && se < 0.5 && sec > 0);
            }
        gp_contours_model_destroy(m);
    }
}

GP_TEST(minseg_curve)
{
    struct gp_contours_point pts[99];
    size_t n = make_points(pts, an_A, an_B);
    struct gp_contours_model *m = gp_contours_model_create(pts, n, GP_CONTOURS_TPS, 0, NULL);
    GP_ASSERT(m);
    const double Rrs[3] = {2.0, 3.0, 4.0};
    for (int a = 0; a < 3; a++) {
        double Rd, p2;
        int st = gp_contours_minseg_Rd(m, Rrs[a], &Rd, &p2);
        GP_ASSERT_MSG(st == 0, "minseg Rrho %g: %s", Rrs[a], gp_contours_strerror(st));
        struct an_row r = {Rrs[a], 0, 0};
        double ref = an_root(&r, 1.0001, 3.0);
        printf("  minseg Rrho %.1f: Rd %.4f (analytic %.4f), Phibar^2 %.3e\n", Rrs[a], Rd, ref, p2);
        GP_ASSERT_ABS(Rd, ref, 0.03);
    }
    gp_contours_model_destroy(m);
}

GP_TEST(out_of_range_and_errors)
{
    struct gp_contours_point pts[99];
    size_t n = make_points(pts, an_A, an_B);
    struct gp_contours_model *m = gp_contours_model_create(pts, n, GP_CONTOURS_TPS, 0, NULL);
    GP_ASSERT(m);
    double Rd, se;
    struct gp_contours_value v;
    GP_ASSERT_EQ_INT(gp_contours_design_Rd(m, 6.0, 0.5, &Rd, &se, NULL), GP_CONTOURS_EOUTSIDE);
    GP_ASSERT_EQ_INT(gp_contours_design_Rd(m, 3.0, 1.5, &Rd, &se, NULL), GP_CONTOURS_EINVAL);
    GP_ASSERT_EQ_INT(gp_contours_minseg_Rd(m, 0.5, &Rd, NULL), GP_CONTOURS_EOUTSIDE);
    GP_ASSERT_EQ_INT(gp_contours_eval(m, 3.5, 2.0, &v), GP_CONTOURS_EOUTSIDE);
    GP_ASSERT(!v.inside && isfinite(v.A));
    GP_ASSERT(gp_contours_model_inside(m, 3.0, 5.0) && !gp_contours_model_inside(m, 3.0, 5.01));
    gp_contours_model_destroy(m);
    /* with the anchor (1, 1) the hull is the quadrilateral (1,1) (3,1) (3,5) (2,5) */
    struct gp_contours_point tri[3] = {
        {3, 1, 0.3, 0, 0, 0, 0}, {2, 5, -0.1, -0.4, 0, 0, 0}, {3, 5, 0.2, -0.5, 0, 0, 0}};
    m = gp_contours_model_create(tri, 3, GP_CONTOURS_TPS, 0, NULL);
    GP_ASSERT(m);
    GP_ASSERT(gp_contours_model_inside(m, 2.0, 3.0) && !gp_contours_model_inside(m, 1.2, 4.5));
    GP_ASSERT(gp_contours_model_inside(m, 1.9, 4.5));
    gp_contours_model_destroy(m);
    int st;
    GP_ASSERT(!gp_contours_model_create(tri, 3, GP_CONTOURS_CUBIC, 0, &st));
    GP_ASSERT_EQ_INT(st, GP_CONTOURS_ESINGULAR);
    tri[0].Rd = 0.5;
    GP_ASSERT(!gp_contours_model_create(tri, 3, GP_CONTOURS_TPS, 0, &st));
    GP_ASSERT_EQ_INT(st, GP_CONTOURS_EINVAL);
}

/* Fields whose iso-lines are known: c = p(t) / (p(t) + s) has the iso-line s = (1/c - 1) p(t) at
   level c, through (1, 1), with t, s the ratios minus 1 (t = R_d - 1 unless swapped). With p the
   cubic t - 0.3 t^2 + 0.08 t^3 (monotone on [0, 4]) the iso-lines are cubics through (1, 1) with
   coefficients (1/c - 1) (1, -0.3, 0.08); with p = t (1 + 0.4 sin 4t) they are not cubics. */
enum { IF_CUBIC, IF_SWAPPED, IF_WAVY };

static double if_p(int kind, double t)
{
    return kind == IF_WAVY ? t * (1 + 0.4 * sin(4 * t)) : t * (1 + t * (-0.3 + 0.08 * t));
}

static double if_field(int kind, double Rd, double Rr)
{
    double t = Rd - 1, s = Rr - 1;
    if (kind == IF_SWAPPED) t = Rr - 1, s = Rd - 1;
    double p = if_p(kind, t);
    return p + s > 0 ? p / (p + s) : NAN; /* undefined at (1, 1) */
}

static double *if_grid(int kind, size_t nx, size_t ny)
{
    double *f = malloc(nx * ny * sizeof *f);
    for (size_t j = 0; j < ny; j++)
        for (size_t i = 0; i < nx; i++)
            f[j * nx + i] = if_field(kind, 1 + 2.0 * i / (nx - 1), 1 + 4.0 * j / (ny - 1));
    return f;
}

/* Tolerances: marching squares places contour points with an O(h^2) error (h the grid step);
   largest in the cells next to (1, 1), where the field is singular. On the 201 x 201 grid over
   [1, 3] x [1, 5] the coefficient errors measure <= 1.0e-3, the rms residual <= 7.3e-4 and the rms
   |c_eq - level| along the line <= 4.2e-4; the tolerances are 3e-3, 1e-3 and 2e-3. */
GP_TEST(isocubic_recovers_cubic_isolines)
{
    const size_t nx = 201, ny = 201;
    for (int kind = IF_CUBIC; kind <= IF_SWAPPED; kind++) {
        double *f = if_grid(kind, nx, ny);
        for (int l = 2; l <= 8; l++) {
            double c = 0.1 * l, k = 1 / c - 1, ref[3] = {k, -0.3 * k, 0.08 * k};
            struct gp_contours_isofit fit;
            int st = gp_contours_isofit_grid(f, nx, ny, 1, 3, 1, 5, c, &fit);
            GP_ASSERT_MSG(st == 0, "kind %d level %g: %s", kind, c, gp_contours_strerror(st));
            double e = 0;
            for (int q = 0; q < 3; q++) e = fmax(e, fabs(fit.a[q] - ref[q]));
            printf("  kind %d level %.1f: axis %d, a %.5f %.5f %.5f (max err %.1e), %zu points, "
                   "rms %.1e, rms |dc_eq| %.1e\n",
                   kind, c, fit.axis, fit.a[0], fit.a[1], fit.a[2], e, fit.n_points, fit.rms,
                   fit.rms_dc_eq);
            /* R_rho(R_d) must be chosen for the cubic field's lines and R_d(R_rho) for the
               swapped field's steep ones (c >= 0.4); its shallow lines (c <= 0.3, R_rho < 1.7
               inside the grid) are fitted as well by either, and either may win on residuals */
            if (kind == IF_CUBIC || c > 0.35)
                GP_ASSERT_EQ_INT(fit.axis,
                                 (kind == IF_CUBIC ? GP_CONTOURS_ISO_RD : GP_CONTOURS_ISO_RRHO));
            if (fit.axis == (kind == IF_CUBIC ? GP_CONTOURS_ISO_RD : GP_CONTOURS_ISO_RRHO))
                GP_ASSERT(e < 3e-3);
            GP_ASSERT(fit.rms < 1e-3 && fit.n_points > 50);
            GP_ASSERT(fit.rms_dc_eq < 2e-3);
            GP_ASSERT(fit.t_max > 0.5 && fit.t_min < 0.05);
            /* the line's points are on the exact iso-line */
            double Rd, Rr;
            gp_contours_isofit_point(&fit, 0.5 * fit.t_max, &Rd, &Rr);
            GP_ASSERT_ABS(if_field(kind, Rd, Rr), c, 1e-3);
            gp_contours_isofit_point(&fit, 0.0, &Rd, &Rr);
            GP_ASSERT(Rd == 1.0 && Rr == 1.0);
        }
        free(f);
    }
}

/* Iso-lines that are not cubics: the fit must say so through its residuals (measured 0.028 to
   0.13 in R_rho, 60 to 300 times the cubic case; asserted > 0.01, ten times the cubic case's
   tolerance; and the rms |c_eq - level| along the line, measured 0.019 to 0.028, > 0.01, five
   times the cubic case's tolerance). */
GP_TEST(isocubic_residuals_flag_non_cubic_isolines)
{
    const size_t nx = 201, ny = 201;
    double *f = if_grid(IF_WAVY, nx, ny);
    for (int l = 4; l <= 8; l += 2) {
        double c = 0.1 * l;
        struct gp_contours_isofit fit;
        GP_ASSERT_EQ_INT(gp_contours_isofit_grid(f, nx, ny, 1, 3, 1, 5, c, &fit), 0);
        printf("  wavy level %.1f: axis %d, rms %.3f, max %.3f, rms |dc_eq| %.3f, max %.3f\n", c,
               fit.axis, fit.rms, fit.max_abs, fit.rms_dc_eq, fit.max_dc_eq);
        GP_ASSERT(fit.rms > 0.01 && fit.max_abs > fit.rms);
        GP_ASSERT(fit.rms_dc_eq > 0.01 && fit.max_dc_eq > fit.rms_dc_eq);
    }
    free(f);
}

GP_TEST(isocubic_row_crossing_and_errors)
{
    const size_t nx = 201, ny = 201;
    double *f = if_grid(IF_CUBIC, nx, ny), *g = if_grid(IF_SWAPPED, nx, ny);
    struct gp_contours_isofit fit;
    GP_ASSERT_EQ_INT(gp_contours_isofit_grid(f, nx, ny, 1, 3, 1, 5, 0.5, &fit), 0);
    /* exact: t - 0.3 t^2 + 0.08 t^3 = 1.2 (R_rho = 2.2), by bisection */
    double a = 0, b = 2;
    for (int it = 0; it < 100; it++) {
        double m = 0.5 * (a + b);
        if (if_p(IF_CUBIC, m) < 1.2)
            a = m;
        else
            b = m;
    }
    double Rd;
    int nr;
    GP_ASSERT_EQ_INT(gp_contours_isofit_Rd(&fit, 2.2, &Rd, &nr), 0);
    GP_ASSERT_EQ_INT(nr, 1);
    GP_ASSERT_ABS(Rd, 1 + 0.5 * (a + b), 2e-3);
    double Rd_top, Rr_top;
    gp_contours_isofit_point(&fit, fit.t_max, &Rd_top, &Rr_top);
    GP_ASSERT_EQ_INT(gp_contours_isofit_Rd(&fit, Rr_top + 0.1, &Rd, NULL), GP_CONTOURS_EOUTSIDE);
    GP_ASSERT_EQ_INT(gp_contours_isofit_grid(g, nx, ny, 1, 3, 1, 5, 0.5, &fit), 0);
    GP_ASSERT_EQ_INT(gp_contours_isofit_Rd(&fit, 2.2, &Rd, &nr), 0); /* R_d = 1 + p(1.2) */
    GP_ASSERT_ABS(Rd, 1 + if_p(IF_CUBIC, 1.2), 2e-3);
    GP_ASSERT_EQ_INT(gp_contours_isofit_Rd(&fit, 0.5, &Rd, NULL), GP_CONTOURS_EOUTSIDE);
    /* a level the field does not reach, and bad arguments */
    GP_ASSERT_EQ_INT(gp_contours_isofit_grid(f, nx, ny, 1, 3, 1, 5, 1.5, &fit),
                     GP_CONTOURS_EOUTSIDE);
    GP_ASSERT_EQ_INT(gp_contours_isofit_grid(f, 1, ny, 1, 3, 1, 5, 0.5, &fit), GP_CONTOURS_EINVAL);
    free(f);
    free(g);
}

/* Where the labelled c_eq jumps (A = 0 with B > 0: from 1 to the label 0), contouring c_eq itself
   draws the jump as an iso-line; the iso-lines of the grid are the zero set of A + B (1 - c),
   which has no jump. Field: A = R_d - 1.5, B = 1, so c_eq = R_d - 0.5 for R_d < 1.5 and 0 above. */
GP_TEST(isolines_skip_label_jumps)
{
    enum { NX = 81, NY = 41 };
    static double A[NX * NY], B[NX * NY], C[NX * NY];
    for (int j = 0; j < NY; j++)
        for (int i = 0; i < NX; i++) {
            double x = 1 + 2.0 * i / (NX - 1);
            A[j * NX + i] = x - 1.5, B[j * NX + i] = 1;
            C[j * NX + i] = x < 1.5 ? x - 0.5 : 0.0;
        }
    struct gp_contours_grid g = {NX, NY, 1, 3, 1, 5, A, B, C, NULL, NULL, NULL};
    struct gp_contours_polylines pl;
    GP_ASSERT_EQ_INT(gp_contours_isolines(C, NX, NY, 1, 3, 1, 5, 0.7, &pl), 0);
    GP_ASSERT_EQ_INT(pl.n, 2); /* R_d = 1.2 and the jump at 1.5 */
    gp_contours_polylines_release(&pl);
    GP_ASSERT_EQ_INT(gp_contours_grid_isolines(&g, 0.7, &pl), 0);
    GP_ASSERT_EQ_INT(pl.n, 1);
    for (size_t q = 0; q < pl.lines[0].n; q++) GP_ASSERT_ABS(pl.lines[0].x[q], 1.2, 1e-12);
    gp_contours_polylines_release(&pl);
    GP_ASSERT_EQ_INT(gp_contours_grid_isolines(&g, 0.3, &pl), 0);
    GP_ASSERT_EQ_INT(pl.n, 0); /* c_eq = 0.3 is nowhere: only the jump crosses it */
    gp_contours_polylines_release(&pl);
    struct gp_contours_isofit fit;
    GP_ASSERT_EQ_INT(gp_contours_isofit_surface(&g, 0.3, &fit), GP_CONTOURS_EOUTSIDE);
    GP_ASSERT_EQ_INT(gp_contours_grid_isolines(&g, 1.0, &pl), GP_CONTOURS_EINVAL);
}

/* The design query on a row through both jumps of c_eq: A = ln R_d - 0.5 ln R_rho,
   B = 0.3 ln R_rho (linear, so the tps reproduces them exactly). On R_rho = 3, c_eq is the label
   1, jumps to 0 at R_d = 3^0.2, rises to 1 at 3^0.5 and jumps to the label 0: the only R_d with
   c_eq = 0.5 is 3^0.35. */
static double jump_A(double Rd, double Rr)
{
    return log(Rd) - 0.5 * log(Rr);
}

static double jump_B(double Rd, double Rr)
{
    (void)Rd;
    return 0.3 * log(Rr);
}

GP_TEST(design_ignores_label_jumps)
{
    struct gp_contours_point pts[99];
    size_t n = make_points(pts, jump_A, jump_B);
    struct gp_contours_model *m = gp_contours_model_create(pts, n, GP_CONTOURS_TPS, 0, NULL);
    GP_ASSERT(m);
    double Rd, se;
    int nr;
    GP_ASSERT_EQ_INT(gp_contours_design_Rd(m, 3.0, 0.5, &Rd, &se, &nr), 0);
    GP_ASSERT_EQ_INT(nr, 1);
    GP_ASSERT_ABS(Rd, pow(3.0, 0.35), 1e-9);
    double c;
    GP_ASSERT_EQ_INT(gp_contours_design_c(m, Rd, 3.0, &c, NULL, NULL), 0);
    GP_ASSERT_ABS(c, 0.5, 1e-9);
    gp_contours_model_destroy(m);
}

GP_TEST_MAIN(tps_interpolation_error, cubic_interpolation_error, cubic_exact_on_cubic_and_anchor,
             tps_exact_at_nodes_and_error_propagation, marching_squares_circle_and_line,
             ceq_isolines_on_grid, design_round_trip_and_reference, minseg_curve,
             out_of_range_and_errors, isocubic_recovers_cubic_isolines,
             isocubic_residuals_flag_non_cubic_isolines, isocubic_row_crossing_and_errors,
             isolines_skip_label_jumps, design_ignores_label_jumps)
