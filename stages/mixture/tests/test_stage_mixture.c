/*
 * test_stage_mixture.c: the `mixture` stage's species table and its size spread. Defaults: both
 * species carry the default size_spread; one value applies to both, two to large and small;
 * three values or f >= 0.5 are refused. The counts use the mean particle volume
 * pi/6 d^3 (1 + f^2) (relative 1e-12 up to the rounding of the count), the diameters stay the
 * nominal ones.
 */
#include "gp_mock_host.h"
#include "gp_test.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>

/* Run the stage; the status, and the table (NULL unless GP_OK; the caller decrefs) in *t. */
static int run_table(const char *tag, const char *const *ov, json_t **t)
{
    struct gp_mock *m = gp_mock_new(tag);
    *t = NULL;
    if (!m) return GP_EINTERNAL;
    int rc = gp_mock_run(m, "mixture", ov);
    if (rc != GP_OK) printf("  %s: %s\n", tag, gp_mock_error(m));
    if (rc == GP_OK) *t = json_load_file(gp_mock_output(m, "species"), 0, NULL);
    gp_mock_free(m);
    return rc;
}

static double field(const json_t *t, int s, const char *key)
{
    return json_number_value(
        json_object_get(json_array_get(json_object_get(t, "species"), s), key));
}

GP_TEST(mixture_size_spread)
{
    const char *ov0[] = {"R_d=1", "R_rho=4", "c_l=0.5", NULL};
    json_t *t;
    GP_ASSERT_EQ_INT(run_table("mix0", ov0, &t), GP_OK);
    GP_ASSERT(t);
    const double f0 = field(t, 0, "size_spread");
    GP_ASSERT(f0 > 0 && f0 < 0.5);
    GP_ASSERT(field(t, 1, "size_spread") == f0);
    GP_ASSERT(field(t, 0, "diameter") == 3e-3 && field(t, 1, "diameter") == 3e-3);
    const double vm = M_PI / 6 * 27e-9 * (1 + f0 * f0);
    GP_ASSERT_ABS(field(t, 0, "count"), 0.5 * 7.95e-5 / vm, 0.5);
    json_decref(t);

    const char *ov2[] = {"R_d=2", "R_rho=1", "c_l=0.3", "size_spread=[0.1, 0.02]", NULL};
    GP_ASSERT_EQ_INT(run_table("mix2", ov2, &t), GP_OK);
    GP_ASSERT(t);
    GP_ASSERT_REL(field(t, 0, "size_spread"), 0.1, 0);
    GP_ASSERT_REL(field(t, 1, "size_spread"), 0.02, 0);
    const double nl = 0.3 / (M_PI / 6 * 27e-9 * 1.01),
                 ns = 0.7 / (M_PI / 6 * pow(1.5e-3, 3) * 1.0004);
    GP_ASSERT_REL(field(t, 0, "number_fraction"), nl / (nl + ns), 1e-12);
    json_decref(t);

    const char *ov1[] = {"R_d=2", "R_rho=1", "c_l=0.3", "size_spread=0", NULL};
    GP_ASSERT_EQ_INT(run_table("mix1", ov1, &t), GP_OK);
    GP_ASSERT(t && field(t, 0, "size_spread") == 0 && field(t, 1, "size_spread") == 0);
    json_decref(t);

    const char *bad3[] = {"R_d=2", "R_rho=1", "c_l=0.3", "size_spread=[0.1, 0.1, 0.1]", NULL};
    GP_ASSERT_EQ_INT(run_table("mix3", bad3, &t), GP_EINVAL);
    const char *bad5[] = {"R_d=2", "R_rho=1", "c_l=0.3", "size_spread=0.5", NULL};
    GP_ASSERT(run_table("mix5", bad5, &t) != GP_OK);
}

GP_TEST_MAIN(mixture_size_spread)
