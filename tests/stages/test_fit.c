/*
 * test_fit.c: test-only stage for the design/contours tests.
 *   test.fit     one `fit` artifact (docs/formats.md, the fields contours reads) at (R_d, R_rho)
 *                from the analytic surface of the contours tests, a = ln R_d, b = ln R_rho:
 *                A = 0.3a - 0.05b + 0.04a^2 - 0.02ab, B = -0.05a - 0.25b + 0.03b^2
 *                (synthetic coefficients with a reversal region, not published values), with
 *                se_A = se_B = `se`, cov_AB = 0. tests/exec/test_design.sh holds the same formula.
 */
#include "test_stage_util.h"

#include <math.h>

struct fit_cfg {
    double R_d, R_rho, se;
};

static const struct gp_param_spec fit_params[] = {
    {.name = "R_d",
     .type = GP_PARAM_DOUBLE,
     .default_value = "2",
     .min = 1,
     .max = 100,
     .unit = "1",
     .offset = offsetof(struct fit_cfg, R_d),
     .description = "size ratio"},
    {.name = "R_rho",
     .type = GP_PARAM_DOUBLE,
     .default_value = "2",
     .min = 1,
     .max = 100,
     .unit = "1",
     .offset = offsetof(struct fit_cfg, R_rho),
     .description = "density ratio"},
    {.name = "se",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0.01",
     .max = 1,
     .unit = "1",
     .offset = offsetof(struct fit_cfg, se),
     .description = "standard error written for A and B"},
    {0},
};

static const struct gp_port_spec fit_ports[] = {
    {"fit", GP_PORT_OUT, 0, "fit", "json", "A, B and their errors at (R_d, R_rho)"},
    {0},
};

static int fit_run(void *state)
{
    struct ts_state *s = state;
    const struct fit_cfg *c = s->cfg;
    double a = log(c->R_d), b = log(c->R_rho);
    double A = 0.3 * a - 0.05 * b + 0.04 * a * a - 0.02 * a * b;
    double B = -0.05 * a - 0.25 * b + 0.03 * b * b;
    int interior = A * (A + B) < 0;
    FILE *f = ts_open_out(s, "fit");
    if (!f) return GP_EIO;
    fputs("{\"schema\": \"granpipe.fit/1\", \"task_key\": ", f);
    ts_json_str(f, s->api->task_key(s->task));
    fprintf(f,
            ", \"R_d\": %.17g, \"R_rho\": %.17g, \"A\": %.17g, \"B\": %.17g, \"se_A\": %.17g, "
            "\"se_B\": %.17g, \"cov_AB\": 0, \"Phibar2\": %.17g, \"c_eq\": ",
            c->R_d, c->R_rho, A, B, c->se, c->se, A * A / 30 + A * B / 30 + B * B / 105);
    if (interior)
        fprintf(f, "%.17g}\n", 1 + A / B);
    else
        fputs("null}\n", f);
    if (fclose(f)) return s->api->error(s->task, GP_EIO, "cannot write the fit");
    s->api->metric(s->task, "A", A, "1");
    s->api->metric(s->task, "B", B, "1");
    if (interior) s->api->metric(s->task, "c_eq", 1 + A / B, "1");
    return GP_OK;
}

static const struct gp_stage_desc fit = {
    GP_STAGE_DESC_HEADER,
    .name = "test.fit",
    .version = "1.0.0",
    .cache_version = 1,
    .build_id = GP_BUILD_ID,
    .flags = GP_STAGE_DETERMINISTIC,
    .summary = "test stage that writes a flux fit sampled from an analytic A, B surface",
    .params = fit_params,
    .cfg_size = sizeof(struct fit_cfg),
    .ports = fit_ports,
    .create = ts_create,
    .run = fit_run,
    .destroy = ts_destroy,
};

GP_EXPORT const struct gp_stage_desc *gp_stage_descriptor(uint32_t index)
{
    return index == 0 ? &fit : NULL;
}
