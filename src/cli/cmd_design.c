/*
 * cmd_design.c: `granpipe design`, the design queries over the latest contours table in the
 * store. It rebuilds the contours model (docs/numerics.md §2) from the table's fitted points
 * with the table's method and smoothing, then answers
 *   --R-rho Y --c C        the R_d with c_eq(R_d, Y) = C, with its standard error
 *   --R-d X --R-rho Y      c_eq at (X, Y), with its standard error and kind
 *   --min-seg --R-rho Y    the minimum-segregation R_d (dPhibar^2/dR_d = 0) on that row
 * and refuses queries outside the convex hull of the data with a clear message.
 */
#include "cli.h"
#include "contours_core.h"

#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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

static struct gp_contours_model *design_model(const char *file, char *method, size_t msz)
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
            Rr = atof(optarg);
        else if (o == 'd')
            Rd = atof(optarg);
        else if (o == 'c')
            c = atof(optarg);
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
    struct gp_store *s = gp_cli_store(dir, GP_STORE_READ_ONLY);
    if (!s) return 2;
    struct gp_store_err err = {{0}};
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
    gp_store_close(s);
    if (st != GP_OK && st != GP_ECANCELED) return gp_cli_fail("%s", err.msg);
    if (!pick.path[0])
        return from ? gp_cli_fail("design: pipeline '%s' has no contours result in the store "
                                  "yet; run it first (granpipe run %s)",
                                  from, from)
                    : gp_cli_fail("design: no contours table in the store; run a pipeline "
                                  "with a contours stage first");
    char method[16];
    struct gp_contours_model *m = design_model(file, method, sizeof method);
    if (!m) return 2;
    double a0, a1, b0, b1;
    gp_contours_model_bounds(m, &a0, &a1, &b0, &b1);
    printf("model: %s over R_d %.3g..%.3g, R_rho %.3g..%.3g (contours task %.12s)\n", method, a0,
           a1, b0, b1, pick.key);
    int rc = 0;
    if (isfinite(c)) {
        double R, se;
        int nroots = 0, e = gp_contours_design_Rd(m, Rr, c, &R, &se, &nroots);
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
        else
            printf("R_d = %.4f +- %.4f  for c_eq = %g at R_rho = %g%s\n", R, se, c, Rr,
                   nroots > 1 ? " (several crossings: smallest R_d shown)" : "");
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
        else
            printf("c_eq = %.4f +- %.4f at R_d = %g, R_rho = %g (%s)\n", ce, se, Rd, Rr,
                   design_kind(kind));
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
        else
            printf("minimum segregation at R_d = %.4f (Phibar^2 = %.4g) for R_rho = %g\n", R, p2,
                   Rr);
    }
    gp_contours_model_destroy(m);
    return rc;
}
