/* test_continuum_tumbler.c: the time-dependent tumbler solver. Coarse grids keep it fast. */
#include "continuum_core.h"
#include "gp_test.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static struct gp_continuum_tumbler_params coarse(void)
{
    struct gp_continuum_tumbler_params p;
    gp_continuum_tumbler_params_default(&p);
    p.nx = 60;
    p.nz = 30;
    return p;
}

GP_TEST(tumbler_no_segregation_uniform)
{
    struct gp_continuum_tumbler_params p = coarse();
    p.c_mean = 0.3;
    int st;
    struct gp_continuum_tumbler *s = gp_continuum_tumbler_create(&p, &st);
    GP_ASSERT(s);
    GP_ASSERT(s->dt > 0);
    GP_ASSERT_EQ_INT(gp_continuum_tumbler_advance(s, 2.0 * 2 * M_PI / p.omega), 0);
    double dev = 0;
    for (size_t q = 0; q < s->nx * s->nz; q++)
        if (s->active[q]) dev = fmax(dev, fabs(s->c[q] - 0.3));
    GP_ASSERT_ABS(dev, 0.0, 1e-12);
    gp_continuum_tumbler_destroy(s);
}

GP_TEST(tumbler_mass_conservation_and_bounds)
{
    struct gp_continuum_tumbler_params p = coarse();
    p.A = 0.5; /* synthetic reversal, c_eq = 0.5 */
    p.B = -1.0;
    p.init = GP_CONTINUUM_INIT_SMALL_CORE;
    struct gp_continuum_tumbler *s = gp_continuum_tumbler_create(&p, NULL);
    GP_ASSERT(s);
    double m0 = gp_continuum_tumbler_mass(s);
    GP_ASSERT(m0 > 0);
    GP_ASSERT_EQ_INT(gp_continuum_tumbler_advance(s, 1.5 * 2 * M_PI / p.omega), 0);
    GP_ASSERT_REL(gp_continuum_tumbler_mass(s), m0, 1e-12);
    double lo = 1, hi = 0;
    for (size_t q = 0; q < s->nx * s->nz; q++)
        if (s->active[q]) lo = fmin(lo, s->c[q]), hi = fmax(hi, s->c[q]);
    GP_ASSERT_MSG(lo >= -1e-12 && hi <= 1 + 1e-12, "c range [%g, %g]", lo, hi);
    GP_ASSERT(s->nsteps > 10);
    gp_continuum_tumbler_destroy(s);
}

GP_TEST(tumbler_core_moves_toward_ceq)
{
    /* mixed start below c_eq = 0.5: the core (z/r0 = -0.3) gains large particles */
    double t[7], c[7];
    struct gp_continuum_tumbler_params p = coarse();
    p.A = 0.5;
    p.B = -1.0;
    p.c_mean = 0.3;
    GP_ASSERT_EQ_INT(gp_continuum_tumbler_run(&p, 3.0, 6, t, c, NULL), 0);
    GP_ASSERT_ABS(c[0], 0.3, 1e-12);
    GP_ASSERT_ABS(t[6], 3.0, 0);
    printf("  core c_l vs rotations:");
    for (int m = 0; m <= 6; m++) printf(" %.2f:%.3f", t[m], c[m]);
    printf("\n");
    GP_ASSERT(fabs(c[6] - 0.5) < fabs(c[0] - 0.5));
    GP_ASSERT(isnan(gp_continuum_tumbler_sample(NULL, 0, 0)));
}

GP_TEST(tumbler_invalid)
{
    struct gp_continuum_tumbler_params p = coarse();
    int st = 0;
    p.delta0 = p.r0 * 1.2;
    GP_ASSERT(!gp_continuum_tumbler_create(&p, &st));
    GP_ASSERT_EQ_INT(st, GP_CONTINUUM_EINVAL);
}

GP_TEST_MAIN(tumbler_no_segregation_uniform, tumbler_mass_conservation_and_bounds,
             tumbler_core_moves_toward_ceq, tumbler_invalid)
