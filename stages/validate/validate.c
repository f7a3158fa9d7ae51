/*
 * validate.c: the `validate` stage. Checks a study against itself and against a user-supplied
 * reference table (CSV with columns R_d, R_rho, c_eq[, source]); no reference value is written
 * in code. Checks (docs/science.md §8), each with a stated tolerance parameter:
 *   heap_sign      sign(sigma_hat) of each heap fields = sign(c_bar - c_eq) of its fit, when
 *                  |c_bar - c_eq| > sign_band (inside the band the check is skipped);
 *   tumbler_core   |c_core - c_eq| <= core_tol for each tumbler fields with an interior c_eq;
 *   continuum_dep  rms(c_dep,continuum - c_dep,DEM) <= deposit_tol for matching heap cases;
 *   continuum_core |c_core,continuum - c_core,DEM| <= core_tol for matching tumbler cases;
 *   reference      |c_eq,fit - c_eq,ref| <= ref_tol (+ 2 se_c_eq) for fits matching a CSV row.
 * Output `table` (json) with one row per check, the checks that did not run with the reason
 * ("skipped": [{check, subject, reason}]), and metrics n_checks, n_passed, n_failed, n_skipped,
 * passed and the largest deviation per kind.
 */
#include <granpipe/stage.h>

#include "fitflux_core.h"
#include "gp_stageio.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

struct validate_cfg {
    const char *reference;
    double sign_band, core_tol, deposit_tol, ref_tol, match_tol;
};

struct vfit {
    double R_d, R_rho, c_eq, se;
    int kind;
};

struct validate_state {
    const struct gp_host_api *api;
    struct gp_task *task;
    const struct validate_cfg *cfg;
    json_t *rows;
    json_t *skipped; /* [{check, subject, reason}] of the checks that did not run */
    int n, passed;
    double dev_max[5];
};

#define OFF(f) offsetof(struct validate_cfg, f)
static const struct gp_param_spec validate_params[] = {
    {.name = "reference",
     .type = GP_PARAM_PATH,
     .flags = GP_PARAM_PATH_ESCAPE,
     .default_value = "",
     .unit = "",
     .offset = OFF(reference),
     .description = "reference CSV with columns R_d, R_rho, c_eq[, source]; empty for none"},
    {.name = "sign_band",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0.05",
     .max = 1,
     .unit = "1",
     .offset = OFF(sign_band),
     .description = "heap sign check skipped when |c_bar - c_eq| is within this band"},
    {.name = "core_tol",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0.05",
     .max = 1,
     .unit = "1",
     .offset = OFF(core_tol),
     .description = "tolerance on core concentrations (tumbler vs fit, continuum vs DEM)"},
    {.name = "deposit_tol",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0.05",
     .max = 1,
     .unit = "1",
     .offset = OFF(deposit_tol),
     .description = "tolerance on the rms difference of deposit profiles (continuum vs DEM)"},
    {.name = "ref_tol",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0.05",
     .max = 1,
     .unit = "1",
     .offset = OFF(ref_tol),
     .description = "tolerance on |c_eq - c_eq,ref| (two standard errors are added)"},
    {.name = "match_tol",
     .type = GP_PARAM_DOUBLE,
     .default_value = "1e-6",
     .max = 1,
     .unit = "1",
     .offset = OFF(match_tol),
     .description = "relative tolerance when matching R_d, R_rho, c_bar between inputs"},
    {0},
};

static const struct gp_port_spec validate_ports[] = {
    {"fields", GP_PORT_IN, GP_PORT_MANY | GP_PORT_OPTIONAL, "fields", "h5", "DEM fields (bin)"},
    {"fit", GP_PORT_IN, GP_PORT_MANY | GP_PORT_OPTIONAL, "fit", "json", "flux fits"},
    {"continuum", GP_PORT_IN, GP_PORT_MANY | GP_PORT_OPTIONAL, "fields", "h5",
     "continuum fields to compare with the DEM fields"},
    {"table", GP_PORT_OUT, 0, "table", "json", "one row per check with pass/fail"},
    {0},
};

enum { K_SIGN, K_CORE, K_CDEP, K_CCORE, K_REF };
static const char *const kind_names[] = {"heap_sign", "tumbler_core", "continuum_dep",
                                         "continuum_core", "reference"};

static int validate_create(const struct gp_host_api *api, struct gp_task *task, const void *cfg,
                           void **state)
{
    struct validate_state *s = api->calloc(task, 1, sizeof *s);
    if (!s) return api->error(task, GP_ENOMEM, "cannot allocate the validate state");
    s->api = api, s->task = task, s->cfg = cfg;
    *state = s;
    return GP_OK;
}

static void validate_destroy(void *state)
{
    struct validate_state *s = state;
    s->api->free(s->task, s);
}

static int same(double a, double b, double tol)
{
    return fabs(a - b) <= tol * fmax(1.0, fmax(fabs(a), fabs(b)));
}

static void add(struct validate_state *s, int kind, const char *subject, double value,
                double expected, double dev, double tol, int ok)
{
    json_array_append_new(s->rows, json_pack("[s, s, f, f, f, f, b]", kind_names[kind], subject,
                                             isfinite(value) ? value : 0.0,
                                             isfinite(expected) ? expected : 0.0,
                                             isfinite(dev) ? dev : 0.0, tol, ok));
    s->n++;
    s->passed += ok;
    if (isfinite(dev) && dev > s->dev_max[kind]) s->dev_max[kind] = dev;
}

static void skip(struct validate_state *s, int kind, const char *subject, const char *fmt, ...)
    GP_PRINTF(4, 5);
static void skip(struct validate_state *s, int kind, const char *subject, const char *fmt, ...)
{
    char reason[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(reason, sizeof reason, fmt, ap);
    va_end(ap);
    if (s->skipped)
        json_array_append_new(s->skipped, json_pack("{s:s, s:s, s:s}", "check", kind_names[kind],
                                                    "subject", subject, "reason", reason));
}

static const struct vfit *find_fit(const struct vfit *f, size_t n, double Rd, double Rr, double tol)
{
    for (size_t i = 0; i < n; i++)
        if (same(f[i].R_d, Rd, tol) && same(f[i].R_rho, Rr, tol)) return &f[i];
    return NULL;
}

static int load_fits(struct validate_state *s, struct vfit **out, size_t *nout)
{
    size_t n = s->api->input_count(s->task, "fit");
    struct vfit *f = calloc(n + 1, sizeof *f);
    if (!f) return s->api->error(s->task, GP_ENOMEM, "out of memory");
    for (size_t i = 0; i < n; i++) {
        const char *p = s->api->input_path(s->task, "fit", i);
        json_error_t je;
        json_t *j = json_load_file(p, 0, &je);
        if (!j) {
            free(f);
            return s->api->error(s->task, GP_EFORMAT, "cannot read the fit '%s'", p);
        }
        json_t *ce = json_object_get(j, "c_eq");
        f[i].R_d = json_number_value(json_object_get(j, "R_d"));
        f[i].R_rho = json_number_value(json_object_get(j, "R_rho"));
        f[i].c_eq = json_is_number(ce) ? json_number_value(ce) : NAN;
        f[i].se = json_number_value(json_object_get(j, "se_c_eq"));
        json_t *k = json_object_get(j, "c_eq_kind_code");
        f[i].kind = json_is_integer(k) ? (int)json_integer_value(k) : 0;
        json_decref(j);
    }
    *out = f, *nout = n;
    return GP_OK;
}

static double rms_diff(const struct gp_fields_file *a, const struct gp_fields_file *b)
{
    double s = 0;
    size_t n = 0;
    for (size_t k = 0; k < a->n_dep && k < b->n_dep; k++)
        if (isfinite(a->dep_c[k]) && isfinite(b->dep_c[k]))
            s += (a->dep_c[k] - b->dep_c[k]) * (a->dep_c[k] - b->dep_c[k]), n++;
    return n ? sqrt(s / (double)n) : NAN;
}

static int check_reference(struct validate_state *s, const struct vfit *fits, size_t nf)
{
    const char *path = s->cfg->reference;
    struct stat sb;
    if (!path || !*path || (stat(path, &sb) == 0 && S_ISDIR(sb.st_mode))) return GP_OK;
    FILE *f = fopen(path, "r");
    if (!f) return s->api->error(s->task, GP_EIO, "cannot open the reference '%s'", path);
    char line[512];
    int col[3] = {-1, -1, -1}, lineno = 0;
    while (fgets(line, sizeof line, f)) {
        lineno++;
        if (line[0] == '#' || line[0] == '\n') continue;
        char *tok[16];
        int nt = 0;
        for (char *p = strtok(line, ",\r\n"); p && nt < 16; p = strtok(NULL, ",\r\n")) {
            while (*p == ' ') p++;
            tok[nt++] = p;
        }
        if (col[0] < 0) {
            for (int i = 0; i < nt; i++) {
                if (!strcmp(tok[i], "R_d")) col[0] = i;
                if (!strcmp(tok[i], "R_rho")) col[1] = i;
                if (!strcmp(tok[i], "c_eq")) col[2] = i;
            }
            if (col[0] < 0 || col[1] < 0 || col[2] < 0) {
                fclose(f);
                return s->api->error(s->task, GP_EFORMAT,
                                     "reference '%s': the header needs columns R_d, R_rho, c_eq",
                                     path);
            }
            continue;
        }
        if (nt <= col[0] || nt <= col[1] || nt <= col[2]) {
            fclose(f);
            return s->api->error(s->task, GP_EFORMAT, "reference '%s' line %d: too few columns",
                                 path, lineno);
        }
        char *e0, *e1, *e2;
        double Rd = strtod(tok[col[0]], &e0), Rr = strtod(tok[col[1]], &e1),
               ce = strtod(tok[col[2]], &e2);
        if (e0 == tok[col[0]] || e1 == tok[col[1]] || e2 == tok[col[2]]) {
            fclose(f);
            return s->api->error(s->task, GP_EFORMAT,
                                 "reference '%s' line %d: R_d, R_rho and c_eq must be numbers",
                                 path, lineno);
        }
        const struct vfit *fit = find_fit(fits, nf, Rd, Rr, s->cfg->match_tol);
        if (!fit || !isfinite(fit->c_eq)) continue;
        char subj[96];
        snprintf(subj, sizeof subj, "R_d=%g R_rho=%g", Rd, Rr);
        double dev = fabs(fit->c_eq - ce), tol = s->cfg->ref_tol + 2 * fit->se;
        add(s, K_REF, subj, fit->c_eq, ce, dev, tol, dev <= tol);
    }
    fclose(f);
    return GP_OK;
}

static int validate_run(void *state)
{
    struct validate_state *s = state;
    const struct gp_host_api *api = s->api;
    const struct validate_cfg *cfg = s->cfg;
    struct vfit *fits = NULL;
    size_t nf = 0, nd = api->input_count(s->task, "fields"),
           nc = api->input_count(s->task, "continuum");
    int rc = load_fits(s, &fits, &nf);
    if (rc != GP_OK) return rc;
    s->rows = json_array();
    s->skipped = json_array();
    struct gp_fields_file *dem = calloc(nd + 1, sizeof *dem), *con = calloc(nc + 1, sizeof *con);
    char err[512];
    size_t ld = 0, lc = 0;
    if (!dem || !con) {
        rc = api->error(s->task, GP_ENOMEM, "out of memory");
        goto done;
    }
    for (; ld < nd; ld++)
        if (gp_fields_load(api->input_path(s->task, "fields", ld), &dem[ld], err, sizeof err)) {
            rc = api->error(s->task, GP_EFORMAT, "%s", err);
            goto done;
        }
    for (; lc < nc; lc++)
        if (gp_fields_load(api->input_path(s->task, "continuum", lc), &con[lc], err, sizeof err)) {
            rc = api->error(s->task, GP_EFORMAT, "%s", err);
            goto done;
        }
    for (size_t i = 0; i < nd; i++) {
        struct gp_fields_file *d = &dem[i];
        struct gp_fitflux_sigma sg;
        if (!isfinite(d->sigma_hat) && d->n_dep &&
            gp_fitflux_sigma_profile(d->dep_c, d->n_dep, &sg) == GP_FITFLUX_OK)
            d->sigma_hat = sg.sigma_hat; /* recomputed exactly as bin does */
        const struct vfit *fit = find_fit(fits, nf, d->R_d, d->R_rho, cfg->match_tol);
        char subj[128];
        snprintf(subj, sizeof subj, "R_d=%g R_rho=%g c_bar=%g", d->R_d, d->R_rho, d->c_bar);
        int heap = !strcmp(d->frame, "heap"), tumbler = !strcmp(d->frame, "tumbler");
        int kind = heap ? K_SIGN : K_CORE;
        if (!fit && (heap || tumbler))
            skip(s, kind, subj, "no fit at R_d = %g, R_rho = %g among the inputs", d->R_d,
                 d->R_rho);
        else if (heap && !isfinite(fit->c_eq))
            skip(s, kind, subj, "the fit has no c_eq");
        else if (heap && !isfinite(d->sigma_hat))
            skip(s, kind, subj, "no deposit profile, so no sigma_hat");
        else if (heap && fabs(d->c_bar - fit->c_eq) <= cfg->sign_band)
            skip(s, kind, subj, "|c_bar - c_eq| = %.3g is within sign_band = %g",
                 fabs(d->c_bar - fit->c_eq), cfg->sign_band);
        else if (heap) {
            double gap = d->c_bar - fit->c_eq;
            int ok = (gap > 0) == (d->sigma_hat > 0) && d->sigma_hat != 0;
            add(s, K_SIGN, subj, d->sigma_hat, gap > 0 ? 1 : -1, ok ? 0 : 1, 0, ok);
        }
        if (fit && tumbler && fit->kind != 0)
            skip(s, kind, subj, "the fit has no interior c_eq to compare the core with");
        else if (fit && tumbler && !isfinite(d->c_core))
            skip(s, kind, subj, "no core concentration in the fields");
        else if (fit && tumbler) {
            double dev = fabs(d->c_core - fit->c_eq);
            add(s, K_CORE, subj, d->c_core, fit->c_eq, dev, cfg->core_tol, dev <= cfg->core_tol);
        }
        for (size_t j = 0; j < nc; j++) {
            const struct gp_fields_file *c = &con[j];
            if (strcmp(c->frame, d->frame) || !same(c->c_bar, d->c_bar, cfg->match_tol) ||
                (isfinite(c->R_d) && !same(c->R_d, d->R_d, cfg->match_tol)) ||
                (isfinite(c->R_rho) && !same(c->R_rho, d->R_rho, cfg->match_tol)))
                continue;
            if (!strcmp(d->frame, "heap") && d->n_dep && c->n_dep) {
                double dev = rms_diff(c, d);
                add(s, K_CDEP, subj, dev, 0, dev, cfg->deposit_tol, dev <= cfg->deposit_tol);
            } else if (isfinite(c->c_core) && isfinite(d->c_core)) {
                double dev = fabs(c->c_core - d->c_core);
                add(s, K_CCORE, subj, c->c_core, d->c_core, dev, cfg->core_tol,
                    dev <= cfg->core_tol);
            }
        }
    }
    rc = check_reference(s, fits, nf);
    if (rc != GP_OK) goto done;
    json_t *root = json_pack(
        "{s:s, s:s, s:[s,s,s,s,s,s,s], s:o, s:i, s:i, s:b, s:o}", "schema", "granpipe.validate/1",
        "task_key", api->task_key(s->task), "columns", "check", "subject", "value", "expected",
        "deviation", "tolerance", "passed", "rows", s->rows, "n_checks", s->n, "n_passed",
        s->passed, "passed", s->passed == s->n, "skipped", s->skipped ? s->skipped : json_array());
    size_t n_skipped = json_array_size(s->skipped);
    s->rows = NULL, s->skipped = NULL;
    const char *out = api->output_path(s->task, "table");
    int bad = !root || !out || json_dump_file(root, out, JSON_INDENT(1));
    json_decref(root);
    if (bad) {
        rc = api->error(s->task, GP_EIO, "cannot write the validation table");
        goto done;
    }
    api->metric(s->task, "n_checks", s->n, "1");
    api->metric(s->task, "n_passed", s->passed, "1");
    api->metric(s->task, "n_failed", s->n - s->passed, "1");
    api->metric(s->task, "passed", s->passed == s->n, "1");
    api->metric(s->task, "n_skipped", (double)n_skipped, "1");
    for (int k = 0; k < 5; k++) {
        char name[64];
        snprintf(name, sizeof name, "dev_%s", kind_names[k]);
        api->metric(s->task, name, s->dev_max[k], "1");
    }
    if (s->passed != s->n)
        api->log(s->task, GP_LOG_WARN, "validation: %d of %d checks failed", s->n - s->passed,
                 s->n);
done:
    for (size_t i = 0; i < ld; i++) gp_fields_release(&dem[i]);
    for (size_t i = 0; i < lc; i++) gp_fields_release(&con[i]);
    free(dem), free(con), free(fits);
    json_decref(s->rows);
    json_decref(s->skipped);
    s->rows = NULL;
    return rc;
}

static const struct gp_stage_desc validate_desc = {
    GP_STAGE_DESC_HEADER,
    .name = "validate",
    .version = "1.0.0",
    .cache_version = 2, /* 2: the table lists skipped checks and why ("skipped") */
    .build_id = GP_BUILD_ID,
    .flags = GP_STAGE_DETERMINISTIC,
    .summary = "self-consistency and reference checks of a segregation study",
    .params = validate_params,
    .cfg_size = sizeof(struct validate_cfg),
    .ports = validate_ports,
    .create = validate_create,
    .run = validate_run,
    .destroy = validate_destroy,
};

GP_EXPORT const struct gp_stage_desc *gp_stage_descriptor(uint32_t index)
{
    return index == 0 ? &validate_desc : NULL;
}
