/* test_continuum_heap.c: EO flux properties and the steady heap solver. */
#include "continuum_core.h"
#include "gp_test.h"

GP_TEST(eo_flux_consistent_and_monotone)
{
    /* G(c) = w c + s c(1-c)(A + B(1-c)) with a reversal: non-convex */
    const double w = -0.1, s = 1.0, A = 0.5, B = -1.0;
    double g1 = w + s * (A + B), g2 = -s * (A + 2 * B), g3 = s * B;
    for (int m = 0; m <= 20; m++) {
        double c = m / 20.0;
        double G = w * c + s * c * (1 - c) * (A + B * (1 - c));
        GP_ASSERT_ABS(gp_continuum_eo_flux(g1, g2, g3, c, c, NULL, NULL), G, 1e-14);
    }
    for (int a = 0; a < 20; a++)
        for (int b = 0; b < 20; b++) {
            double u = a / 19.0, v = b / 19.0, du, dv, h = 1e-7;
            double F = gp_continuum_eo_flux(g1, g2, g3, u, v, &du, &dv);
            GP_ASSERT(du >= 0 && dv <= 0);
            double Fu = gp_continuum_eo_flux(g1, g2, g3, u + h, v, NULL, NULL);
            double Fv = gp_continuum_eo_flux(g1, g2, g3, u, v + h, NULL, NULL);
            GP_ASSERT_ABS((Fu - F) / h, du, 1e-5);
            GP_ASSERT_ABS((Fv - F) / h, dv, 1e-5);
        }
}

static struct gp_continuum_heap_params seg_params(double cfeed)
{
    struct gp_continuum_heap_params p;
    gp_continuum_heap_params_default(&p);
    p.A = 0.5; /* c_eq = 1 + A/B = 0.5 (synthetic values, not fitted ones) */
    p.B = -1.0;
    p.c_feed = cfeed;
    return p;
}

GP_TEST(heap_no_segregation_uniform)
{
    struct gp_continuum_heap_params p;
    gp_continuum_heap_params_default(&p);
    p.c_feed = 0.37;
    struct gp_continuum_heap_result r;
    GP_ASSERT_EQ_INT(gp_continuum_heap_solve(&p, &r), 0);
    double dev = 0;
    for (size_t i = 0; i < r.nx * r.nz; i++) dev = fmax(dev, fabs(r.c[i] - 0.37));
    GP_ASSERT_ABS(dev, 0.0, 1e-13);
    GP_ASSERT_ABS(r.sigma.sigma_hat, 0.0, 1e-10);
    gp_continuum_heap_result_release(&r);
}

GP_TEST(heap_mass_conservation)
{
    const double cf[3] = {0.2, 0.5, 0.8};
    for (int m = 0; m < 3; m++) {
        struct gp_continuum_heap_params p = seg_params(cf[m]);
        struct gp_continuum_heap_result r;
        GP_ASSERT_EQ_INT(gp_continuum_heap_solve(&p, &r), 0);
        GP_ASSERT_REL(r.flux_in, p.q0 * p.c_feed, 1e-13);
        GP_ASSERT_MSG(fabs(r.mass_error) < 1e-12, "mass error %g", r.mass_error);
        GP_ASSERT(r.residual < 1e-13);
        /* mean deposited concentration equals the feed (uniform deposition along x) */
        double s = 0;
        for (size_t i = 0; i < r.nx; i++) s += r.c_dep[i];
        GP_ASSERT_ABS(s / r.nx, p.c_feed, 1e-12);
        /* monotone scheme: stays in [0, 1] */
        for (size_t i = 0; i < r.nx * r.nz; i++) GP_ASSERT(r.c[i] >= -1e-12 && r.c[i] <= 1 + 1e-12);
        gp_continuum_heap_result_release(&r);
    }
}

GP_TEST(heap_sign_follows_feed_minus_ceq)
{
    struct gp_continuum_heap_result r;
    struct gp_continuum_heap_params p = seg_params(0.2); /* below c_eq: large sink, upstream */
    GP_ASSERT_EQ_INT(gp_continuum_heap_solve(&p, &r), 0);
    GP_ASSERT_MSG(r.sigma.sigma_hat < -0.05, "sigma_hat %g", r.sigma.sigma_hat);
    GP_ASSERT(r.c_bins[0] > r.c_bins[49]);
    double below = r.sigma.sigma_hat;
    gp_continuum_heap_result_release(&r);
    p = seg_params(0.8); /* above c_eq: large rise, downstream */
    GP_ASSERT_EQ_INT(gp_continuum_heap_solve(&p, &r), 0);
    GP_ASSERT_MSG(r.sigma.sigma_hat > 0.05, "sigma_hat %g", r.sigma.sigma_hat);
    gp_continuum_heap_result_release(&r);
    p = seg_params(0.5); /* at c_eq: much smaller variation */
    GP_ASSERT_EQ_INT(gp_continuum_heap_solve(&p, &r), 0);
    GP_ASSERT_MSG(fabs(r.sigma.sigma_hat) < 0.25 * fabs(below), "sigma_hat %g", r.sigma.sigma_hat);
    gp_continuum_heap_result_release(&r);
    /* size-only segregation (c_eq labelled 0): any feed gives large downstream */
    p = seg_params(0.2);
    p.A = 0.18;
    p.B = 0.0;
    GP_ASSERT_EQ_INT(gp_continuum_heap_solve(&p, &r), 0);
    GP_ASSERT(r.sigma.sigma_hat > 0.05);
    gp_continuum_heap_result_release(&r);
}

/* Grid convergence on a smooth (diffusion-dominated) case: first order expected (upwind in x,
   EO in z), measured on the 50-bin deposit profile against successive refinements. */
GP_TEST(heap_grid_convergence_first_order)
{
    double prev[50], e[3];
    size_t nxs[4] = {50, 100, 200, 400}, nzs[4] = {8, 16, 32, 64};
    for (int g = 0; g < 4; g++) {
        struct gp_continuum_heap_params p = seg_params(0.3);
        p.A = 0.05;
        p.B = -0.1;
        p.D_coef = 0.2;
        p.nx = nxs[g];
        p.nz = nzs[g];
        struct gp_continuum_heap_result r;
        GP_ASSERT_EQ_INT(gp_continuum_heap_solve(&p, &r), 0);
        if (g > 0) {
            double s = 0;
            for (int k = 0; k < 50; k++) s += fabs(r.c_bins[k] - prev[k]) / 50.0;
            e[g - 1] = s;
        }
        for (int k = 0; k < 50; k++) prev[k] = r.c_bins[k];
        gp_continuum_heap_result_release(&r);
    }
    double p1 = log2(e[0] / e[1]), p2 = log2(e[1] / e[2]);
    printf("  heap grid convergence: differences %.3g %.3g %.3g, orders %.3f %.3f\n", e[0], e[1],
           e[2], p1, p2);
    GP_ASSERT_MSG(p2 > 0.8 && p2 < 1.3, "observed order %g", p2);
    GP_ASSERT(e[2] < e[1] && e[1] < e[0]);
}

GP_TEST(heap_invalid_params)
{
    struct gp_continuum_heap_params p;
    gp_continuum_heap_params_default(&p);
    struct gp_continuum_heap_result r;
    p.nz = 1;
    GP_ASSERT_EQ_INT(gp_continuum_heap_solve(&p, &r), GP_CONTINUUM_EINVAL);
    gp_continuum_heap_params_default(&p);
    p.c_feed = 1.5;
    GP_ASSERT_EQ_INT(gp_continuum_heap_solve(&p, &r), GP_CONTINUUM_EINVAL);
    GP_ASSERT(r.c == NULL);
}

GP_TEST_MAIN(eo_flux_consistent_and_monotone, heap_no_segregation_uniform, heap_mass_conservation,
             heap_sign_follows_feed_minus_ceq, heap_grid_convergence_first_order,
             heap_invalid_params)
