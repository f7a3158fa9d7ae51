/*
 * cmd_design.c: `granpipe design`, the design queries over the latest contours table in the
 * store. It rebuilds the contours model (docs/numerics.md §2) from the table's fitted points
 * with the table's method and smoothing (iso_cubic: the tps surface its lines were fitted to),
 * then answers
 *   --R-rho Y --c C        the R_d with c_eq(R_d, Y) = C, with its standard error
 *   --R-d X --R-rho Y      c_eq at (X, Y), with its standard error and kind
 *   --min-seg --R-rho Y    the minimum-segregation R_d (dPhibar^2/dR_d = 0) on that row
 * and refuses queries outside the convex hull of the data with a clear message. Every answer says
 * which method produced it. With iso_cubic, --c C contours the tps c_eq grid of the table's size
 * at level C and reads R_d off the cubic through (1, 1) fitted to it, as the contours stage does
 * for its tabulated levels.
 */
#include "cli.h"
#include "contours_core.h"

#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* What to run when there is no contours table (docs/pipelines.md lists the pipelines). */
static const char design_no_table_hint[] =
    "run a pipeline with a contours stage first: granpipe run pipelines/phase-diagram-demo.yaml "
    "makes a demo map (quick presets, minutes on 2 cores; not converged); "
    "pipelines/phase-diagram.yaml is the study at paper scale";

struct design_pick {
    char path[1024];
    char key[80];
};

static int design_row(void *ctx, const struct gp_store_row *row)
{
    struct design_pick *p = ctx;
    if (row->n >= 2 && row->text[0] && row->text[1]) {
        snprintf(p->path, sizeof p->path, "%s", row->text[0]);
        snprintf(p->key, sizeof p->key, "%s", row->text[1]);
    }
    return 1; /* first row only */
}

static struct gp_contours_model *design_model(const char *file, char *method, size_t msz,
                                              size_t *nx, size_t *ny)
{
    json_error_t je;
    json_t *t = json_load_file(file, 0, &je);
    if (!t) {
        gp_cli_fail("design: cannot read the contours table '%s': %s", file, je.text);
        return NULL;
    }
    json_t *rows = json_object_get(t, "rows");
    size_t n = json_array_size(rows);
    struct gp_contours_point *pts = calloc(n + 1, sizeof *pts);
    for (size_t i = 0; pts && i < n; i++) {
        json_t *r = json_array_get(rows, i);
        double *v[7] = {&pts[i].Rd,   &pts[i].Rrho, &pts[i].A,     &pts[i].B,
                        &pts[i].se_A, &pts[i].se_B, &pts[i].cov_AB};
        for (int k = 0; k < 7; k++) *v[k] = json_number_value(json_array_get(r, (size_t)k));
    }
    const char *m = json_string_value(json_object_get(t, "method"));
    snprintf(method, msz, "%s", m ? m : "tps");
    json_t *g = json_object_get(json_array_get(json_object_get(t, "methods"), 0), "grid");
    *nx = (size_t)json_integer_value(json_object_get(g, "nx"));
    *ny = (size_t)json_integer_value(json_object_get(g, "ny"));
    if (*nx < 2 || *ny < 2) *nx = *ny = 81; /* the stage's default grid */
    double smoothing = json_number_value(json_object_get(t, "smoothing"));
    int st = 0;
    struct gp_contours_model *mod =
        pts ? gp_contours_model_create(
                  pts, n, strcmp(method, "cubic") ? GP_CONTOURS_TPS : GP_CONTOURS_CUBIC, smoothing,
                  &st)
            : NULL;
    if (!mod)
        gp_cli_fail("design: cannot rebuild the model from %zu points: %s", n,
                    gp_contours_strerror(st));
    free(pts);
    json_decref(t);
    return mod;
}

/* The iso_cubic answer to --R-rho Y --c C: the cubic through (1, 1) fitted to the level-C contour
   of the model's c_eq on an nx x ny grid over its bounds, crossed with the row Y. */
static int design_iso_Rd(const struct gp_contours_model *m, size_t nx, size_t ny, double Rr,
                         double c, double *Rd, double *se, int *nroots,
                         struct gp_contours_isofit *fit)
{
    double a0, a1, b0, b1;
    gp_contours_model_bounds(m, &a0, &a1, &b0, &b1);
    if (!(Rr >= b0 && Rr <= b1)) return GP_CONTOURS_EOUTSIDE;
    struct gp_contours_grid g;
    int e = gp_contours_grid_fill(m, nx, ny, a0, a1, b0, b1, 1, &g);
    if (e) return e;
    e = gp_contours_isofit_surface(&g, c, fit);
    gp_contours_grid_release(&g);
    if (!e) e = gp_contours_isofit_Rd(fit, Rr, Rd, nroots);
    if (!e && !gp_contours_model_inside(m, *Rd, Rr)) e = GP_CONTOURS_EOUTSIDE;
    if (e) return e;
    struct gp_contours_value v;
    gp_contours_eval(m, *Rd, Rr, &v);
    *se = v.dceq_dRd != 0.0 ? v.ceq.se / fabs(v.dceq_dRd) : INFINITY;
    return GP_CONTOURS_OK;
}

/* optarg as a finite number, else NaN after a message (the mode check then prints the usage). */
static double design_num(const char *text, const char *opt)
{
    char *end;
    double v = strtod(text, &end);
    if (end == text || *end || !isfinite(v)) {
        fprintf(stderr, "granpipe: error: design: %s '%s' is not a number\n", opt, text);
        return NAN;
    }
    return v;
}

static const char *design_kind(enum gp_fitflux_ceq_kind k)
{
    return k == GP_FITFLUX_CEQ_INTERIOR ? "interior"
           : k == GP_FITFLUX_CEQ_RISE   ? "large rise at every c (labelled 0)"
           : k == GP_FITFLUX_CEQ_SINK   ? "large sink at every c (labelled 1)"
                                        : "no segregation";
}

/* The SQL condition restricting the pick to the contours tasks that pipeline `file` plans (the
 * keys of its tasks of stage "contours"). Returns 0, or -1 after a message. */
static int design_keys_of(const char *file, char *cond, size_t size)
{
    struct gp_plugins *reg = gp_cli_registry();
    struct gp_plan *plan = reg ? gp_cli_plan(file, reg, NULL) : NULL;
    int rc = -1;
    size_t len = 0, n = 0;
    if (plan) {
        len = (size_t)snprintf(cond, size, " AND a.key IN (");
        for (size_t i = 0; i < gp_plan_task_count(plan) && len + 70 < size; i++) {
            const struct gp_plan_task *t = gp_plan_task(plan, i);
            if (strcmp(t->desc->name, "contours")) continue;
            len += (size_t)snprintf(cond + len, size - len, "%s'%s'", n++ ? ", " : "", t->key);
        }
        snprintf(cond + len, size - len, ")");
        if (n)
            rc = 0;
        else
            gp_cli_fail("design: pipeline '%s' has no contours stage", file);
    }
    gp_plan_destroy(plan);
    gp_plugins_close(reg);
    return rc;
}

int cmd_design(int argc, char **argv)
{
    static const char *text =
        "  --R-rho Y --c C        size ratio R_d giving c_eq = C at density ratio Y\n"
        "  --R-d X --R-rho Y      c_eq at (X, Y)\n"
        "  --min-seg --R-rho Y    minimum-segregation R_d at density ratio Y\n"
        "  --from PIPELINE        the contours table of that pipeline (default: the latest in\n"
        "                         the store)\n";
    static const struct option opts[] = {
        {"R-rho", required_argument, 0, 'r'}, {"R-d", required_argument, 0, 'd'},
        {"c", required_argument, 0, 'c'},     {"min-seg", no_argument, 0, 'm'},
        {"store", required_argument, 0, 'S'}, {"from", required_argument, 0, 'f'},
        {"help", no_argument, 0, 'h'},        {0, 0, 0, 0}};
    double Rr = NAN, Rd = NAN, c = NAN;
    int minseg = 0, o;
    const char *dir = NULL, *from = NULL;
    optind = 1;
    while ((o = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (o == 'r')
            Rr = design_num(optarg, "--R-rho");
        else if (o == 'd')
            Rd = design_num(optarg, "--R-d");
        else if (o == 'c')
            c = design_num(optarg, "--c");
        else if (o == 'm')
            minseg = 1;
        else if (o == 'S')
            dir = optarg;
        else if (o == 'f')
            from = optarg;
        else if (o == 'h')
            return gp_cli_usage(stdout, argv[0], text), 0;
        else
            return gp_cli_usage(stderr, argv[0], text), 2;
    }
    int modes = (isfinite(c) ? 1 : 0) + (isfinite(Rd) ? 1 : 0) + minseg;
    if (optind != argc || !isfinite(Rr) || modes != 1)
        return gp_cli_usage(stderr, argv[0], text), 2;
    if (isfinite(c) && !(c > 0 && c < 1)) return gp_cli_fail("design: --c must be in (0, 1)");
    struct gp_store *s = NULL;
    struct gp_store_err err = {{0}};
    enum gp_status ost = gp_store_open(dir, GP_STORE_READ_ONLY, &s, &err);
    if (ost == GP_ENOTFOUND && !from)
        return gp_cli_fail("design: no contours table: there is no store at %s; %s",
                           dir                        ? dir
                           : getenv("GRANPIPE_STORE") ? getenv("GRANPIPE_STORE")
                                                      : ".granpipe",
                           design_no_table_hint);
    if (ost != GP_OK) return gp_cli_fail("%s", err.msg);
    struct design_pick pick = {{0}, {0}};
    char only[1024] = ""; /* --from: " AND a.key IN ('k1', ...)", the pipeline's contours tasks */
    if (from && design_keys_of(from, only, sizeof only) != 0) {
        gp_store_close(s);
        return 2;
    }
    char sql[2048];
    snprintf(sql, sizeof sql,
             "SELECT a.path, a.key FROM artifacts a JOIN tasks t ON t.key = a.key WHERE a.stage = "
             "'contours' AND a.port = 'table' AND NOT a.collected%s ORDER BY t.finished_at DESC, "
             "t.last_seq DESC LIMIT 1",
             only);
    enum gp_status st = gp_store_query_rows(s, sql, NULL, design_row, &pick, &err);
    char file[2048];
    snprintf(file, sizeof file, "%s/%s", gp_store_dir(s), pick.path);
    int linked = pick.path[0] && gp_cli_object_ok(s, pick.path) != 0;
    gp_store_close(s);
    if (linked) return 2;
    if (st != GP_OK && st != GP_ECANCELED) return gp_cli_fail("%s", err.msg);
    if (!pick.path[0])
        return from ? gp_cli_fail("design: pipeline '%s' has no contours result in the store "
                                  "yet; run it first (granpipe run %s)",
                                  from, from)
                    : gp_cli_fail("design: no contours table in the store; %s",
                                  design_no_table_hint);
    char method[16];
    size_t gnx, gny;
    struct gp_contours_model *m = design_model(file, method, sizeof method, &gnx, &gny);
    if (!m) return 2;
    int iso = !strcmp(method, "iso_cubic");
    const char *surf = iso ? "tps" : method;
    double a0, a1, b0, b1;
    gp_contours_model_bounds(m, &a0, &a1, &b0, &b1);
    printf("model: %s over R_d %.3g..%.3g, R_rho %.3g..%.3g (contours task %.12s)\n", method, a0,
           a1, b0, b1, pick.key);
    int rc = 0;
    if (isfinite(c)) {
        double R, se;
        int nroots = 0;
        struct gp_contours_isofit fit;
        int e = iso ? design_iso_Rd(m, gnx, gny, Rr, c, &R, &se, &nroots, &fit)
                    : gp_contours_design_Rd(m, Rr, c, &R, &se, &nroots);
        if (e == GP_CONTOURS_EOUTSIDE && !(Rr >= b0 && Rr <= b1))
            rc = gp_cli_fail("design: R_rho = %g is outside the data (R_d %.3g..%.3g, R_rho "
                             "%.3g..%.3g)",
                             Rr, a0, a1, b0, b1);
        else if (e == GP_CONTOURS_EOUTSIDE)
            rc = gp_cli_fail("design: c_eq = %g is not reached at R_rho = %g inside the data "
                             "(R_d %.3g..%.3g, R_rho %.3g..%.3g)",
                             c, Rr, a0, a1, b0, b1);
        else if (e)
            rc = gp_cli_fail("design: %s", gp_contours_strerror(e));
        else {
            printf("R_d = %.4f +- %.4f  for c_eq = %g at R_rho = %g%s\n", R, se, c, Rr,
                   nroots > 1 ? " (several crossings: smallest R_d shown)" : "");
            if (iso)
                printf("method: iso_cubic (%s - 1 cubic in %s - 1 through (1, 1), fitted to %zu "
                       "contour points of the tps c_eq; rms residual %.2g, rms |c_eq - %g| on "
                       "the line %.2g)\n",
                       fit.axis == GP_CONTOURS_ISO_RD ? "R_rho" : "R_d",
                       fit.axis == GP_CONTOURS_ISO_RD ? "R_d" : "R_rho", fit.n_points, fit.rms, c,
                       fit.rms_dc_eq);
            else
                printf("method: %s (c_eq = 1 + A/B of the %s surfaces of A and B)\n", method,
                       method);
        }
    } else if (isfinite(Rd)) {
        double ce, se;
        enum gp_fitflux_ceq_kind kind;
        int e = gp_contours_design_c(m, Rd, Rr, &ce, &se, &kind);
        if (e == GP_CONTOURS_EOUTSIDE)
            rc = gp_cli_fail("design: (R_d, R_rho) = (%g, %g) is outside the data (R_d "
                             "%.3g..%.3g, R_rho %.3g..%.3g)",
                             Rd, Rr, a0, a1, b0, b1);
        else if (e)
            rc = gp_cli_fail("design: %s", gp_contours_strerror(e));
        else {
            printf("c_eq = %.4f +- %.4f at R_d = %g, R_rho = %g (%s)\n", ce, se, Rd, Rr,
                   design_kind(kind));
            printf("method: %s (c_eq = 1 + A/B of the %s surfaces of A and B%s)\n", surf, surf,
                   iso ? ", the surface the iso_cubic lines are fitted to" : "");
        }
    } else {
        double R, p2;
        int e = gp_contours_minseg_Rd(m, Rr, &R, &p2);
        if (e == GP_CONTOURS_EOUTSIDE)
            rc = gp_cli_fail("design: R_rho = %g is outside the data (%.3g..%.3g)", Rr, b0, b1);
        else if (e == GP_CONTOURS_ENOROOT)
            rc = gp_cli_fail("design: no minimum of Phibar^2 in R_d at R_rho = %g inside the "
                             "data",
                             Rr);
        else if (e)
            rc = gp_cli_fail("design: %s", gp_contours_strerror(e));
        else {
            printf("minimum segregation at R_d = %.4f (Phibar^2 = %.4g) for R_rho = %g\n", R, p2,
                   Rr);
            printf("method: %s (Phibar^2 of the %s surfaces of A and B%s)\n", surf, surf,
                   iso ? ", the surface the iso_cubic lines are fitted to" : "");
        }
    }
    gp_contours_model_destroy(m);
    return rc;
}
