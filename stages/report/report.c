/*
 * report.c: the `report` stage. Collects any number of fields (DEM and continuum), fits,
 * contours tables and validation tables and writes one self-contained HTML page: flux fits with
 * error bars and fitted curves (both species), c_eq and Phibar^2 maps with iso-lines and the
 * minimum-segregation curve, sigma_hat and core-concentration tables, heap deposit profiles and
 * tumbler core time series (a legend naming each DEM and continuum curve), validation rows and a
 * provenance summary. Figures are PNGs rendered by report_plot.c into the task's scratch
 * directory and embedded as base64 data URIs.
 */
#include <granpipe/stage.h>

#include "gp_stageio.h"
#include "report_int.h"

#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

struct report_cfg {
    const char *title;
};

struct report_state {
    const struct gp_host_api *api;
    struct gp_task *task;
    const struct report_cfg *cfg;
    char dir[512];
    int nfig;
};

static const struct gp_param_spec report_params[] = {
    {"title", GP_PARAM_STRING, 0, "granpipe segregation study", 0, 0, "", NULL,
     offsetof(struct report_cfg, title), "page title"},
    {0},
};

static const struct gp_port_spec report_ports[] = {
    {"fields", GP_PORT_IN, GP_PORT_MANY | GP_PORT_OPTIONAL, "fields", "h5", "DEM fields"},
    {"continuum", GP_PORT_IN, GP_PORT_MANY | GP_PORT_OPTIONAL, "fields", "h5", "continuum fields"},
    {"fit", GP_PORT_IN, GP_PORT_MANY | GP_PORT_OPTIONAL, "fit", "json", "flux fits"},
    {"contours", GP_PORT_IN, GP_PORT_MANY | GP_PORT_OPTIONAL, "table", "json", "contours tables"},
    {"validation", GP_PORT_IN, GP_PORT_MANY | GP_PORT_OPTIONAL, "table", "json",
     "validation tables"},
    {"report", GP_PORT_OUT, 0, "report", "html", "self-contained HTML page"},
    {0},
};

static int report_create(const struct gp_host_api *api, struct gp_task *task, const void *cfg,
                         void **state)
{
    struct report_state *s = api->calloc(task, 1, sizeof *s);
    if (!s) return api->error(task, GP_ENOMEM, "cannot allocate the report state");
    s->api = api, s->task = task, s->cfg = cfg;
    *state = s;
    return GP_OK;
}

static void report_destroy(void *state)
{
    struct report_state *s = state;
    s->api->free(s->task, s);
}

static const char *fig_path(struct report_state *s, char *buf, size_t n)
{
    snprintf(buf, n, "%s/fig%03d.png", s->dir, s->nfig++);
    return buf;
}

static void embed(struct report_state *s, FILE *out, const char *png, const char *alt)
{
    if (report_embed_png(out, png, alt)) s->api->log(s->task, GP_LOG_WARN, "no figure %s", png);
    remove(png);
}

static double jnum(json_t *o, const char *k)
{
    json_t *v = json_object_get(o, k);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

static void bins_xy(json_t *bins, double *x, double *y, double *e, size_t *n)
{
    size_t m = 0, i;
    json_t *b;
    json_array_foreach(bins, i, b)
    {
        x[m] = jnum(b, "c"), y[m] = jnum(b, "phi"), e[m] = jnum(b, "sd"), m++;
    }
    *n = m;
}

static void section_fits(struct report_state *s, FILE *out)
{
    size_t n = s->api->input_count(s->task, "fit");
    if (!n) return;
    fputs("<h2>Flux fits</h2>\n<table><tr><th>R_d</th><th>R_rho</th><th>A</th><th>B</th>"
          "<th>c_eq</th><th>kind</th><th>&Phi;&#772;&sup2;</th><th>samples</th></tr>\n",
          out);
    json_t **fits = calloc(n, sizeof *fits);
    for (size_t i = 0; fits && i < n; i++) {
        json_error_t je;
        fits[i] = json_load_file(s->api->input_path(s->task, "fit", i), 0, &je);
        json_t *j = fits[i];
        if (!j) continue;
        const char *kind = json_string_value(json_object_get(j, "c_eq_kind"));
        fprintf(out,
                "<tr><td>%g</td><td>%g</td><td>%.4g &plusmn; %.2g</td><td>%.4g &plusmn; "
                "%.2g</td><td>%.4g &plusmn; %.2g</td><td>%s</td><td>%.4g</td><td>%g</td></tr>\n",
                jnum(j, "R_d"), jnum(j, "R_rho"), jnum(j, "A"), jnum(j, "se_A"), jnum(j, "B"),
                jnum(j, "se_B"), jnum(j, "c_eq"), jnum(j, "se_c_eq"), kind ? kind : "?",
                jnum(j, "Phibar2"), jnum(j, "n_samples"));
    }
    fputs("</table>\n", out);
    for (size_t i = 0; fits && i < n; i++) {
        json_t *j = fits[i];
        if (!j) continue;
        enum { NB = 512 };
        double xl[NB], yl[NB], el[NB], xs[NB], ys[NB], es[NB], cx[101], cl[101], cs[101];
        size_t nl = 0, ns = 0;
        json_t *bl = json_object_get(j, "bins_large"), *bs = json_object_get(j, "bins_small");
        if (json_array_size(bl) > NB || json_array_size(bs) > NB) continue;
        bins_xy(bl, xl, yl, el, &nl);
        bins_xy(bs, xs, ys, es, &ns);
        double A = jnum(j, "A"), B = jnum(j, "B");
        for (int k = 0; k <= 100; k++) {
            double c = k / 100.0;
            cx[k] = c, cl[k] = c * (1 - c) * (A + B * (1 - c)), cs[k] = -cl[k];
        }
        struct report_series ser[4] = {{xl, yl, el, nl, 1, 1, "large"},
                                       {xs, ys, es, ns, 1, 9, "small"},
                                       {cx, cl, NULL, 101, 0, 1, "fit large"},
                                       {cx, cs, NULL, 101, 0, 9, "fit small"}};
        char png[600], title[128];
        snprintf(title, sizeof title, "R#dd#u = %g, R#d#gr#u = %g", jnum(j, "R_d"),
                 jnum(j, "R_rho"));
        if (report_plot_xy(fig_path(s, png, sizeof png), title, "c#dl#u", "#gf#di#u / (#gg d#ds#u)",
                           ser, 4) == 0)
            embed(s, out, png, "flux fit");
    }
    for (size_t i = 0; fits && i < n; i++) json_decref(fits[i]);
    free(fits);
}

static void map_figure(struct report_state *s, FILE *out, json_t *t, json_t *m, const char *what)
{
    json_t *g = json_object_get(m, "grid");
    size_t nx = (size_t)json_integer_value(json_object_get(g, "nx"));
    size_t ny = (size_t)json_integer_value(json_object_get(g, "ny"));
    json_t *fa = json_object_get(g, what);
    if (nx < 2 || ny < 2 || json_array_size(fa) != nx * ny) return;
    double *f = malloc(nx * ny * sizeof *f);
    size_t nl = 0, cap = 256;
    const double **lx = calloc(cap, sizeof *lx), **ly = calloc(cap, sizeof *ly);
    size_t *ln = calloc(cap, sizeof *ln);
    json_t *rows = json_object_get(t, "rows");
    size_t np = json_array_size(rows);
    double *px = calloc(np + 1, sizeof *px), *py = calloc(np + 1, sizeof *py);
    if (!f || !lx || !ly || !ln || !px || !py) goto done;
    for (size_t k = 0; k < nx * ny; k++) {
        json_t *v = json_array_get(fa, k);
        f[k] = json_is_number(v) ? json_number_value(v) : NAN;
    }
    for (size_t k = 0; k < np; k++) {
        json_t *r = json_array_get(rows, k);
        px[k] = json_number_value(json_array_get(r, 0));
        py[k] = json_number_value(json_array_get(r, 1));
    }
    size_t li, ki;
    json_t *lev, *line;
    if (!strcmp(what, "c_eq")) {
        json_array_foreach(json_object_get(m, "isolines"), li, lev)
        {
            json_array_foreach(json_object_get(lev, "lines"), ki, line)
            {
                json_t *X = json_object_get(line, "R_d"), *Y = json_object_get(line, "R_rho");
                size_t n = json_array_size(X);
                if (nl >= cap || n != json_array_size(Y)) continue;
                double *x = malloc(n * sizeof *x), *y = malloc(n * sizeof *y);
                if (!x || !y) {
                    free(x), free(y);
                    continue;
                }
                for (size_t q = 0; q < n; q++)
                    x[q] = json_number_value(json_array_get(X, q)),
                    y[q] = json_number_value(json_array_get(Y, q));
                lx[nl] = x, ly[nl] = y, ln[nl++] = n;
            }
        }
    } else {
        json_t *ms = json_object_get(m, "minseg"), *X = json_object_get(ms, "R_d"),
               *Y = json_object_get(ms, "R_rho");
        size_t n = json_array_size(X);
        double *x = malloc((n + 1) * sizeof *x), *y = malloc((n + 1) * sizeof *y);
        for (size_t q = 0; x && y && q < n; q++)
            x[q] = json_number_value(json_array_get(X, q)),
            y[q] = json_number_value(json_array_get(Y, q));
        lx[0] = x, ly[0] = y, ln[0] = x && y ? n : 0, nl = 1;
    }
    char png[600], title[128];
    snprintf(title, sizeof title, "%s (%s)%s", !strcmp(what, "c_eq") ? "c#deq#u" : "#gF#u2#d",
             json_string_value(json_object_get(m, "method")),
             !strcmp(what, "c_eq") ? ", iso-lines 0.1..0.9" : ", minimum-segregation curve");
    if (report_plot_map(fig_path(s, png, sizeof png), title, f, nx, ny, jnum(g, "R_d0"),
                        jnum(g, "R_d1"), jnum(g, "R_rho0"), jnum(g, "R_rho1"), lx, ly, ln, nl, px,
                        py, np) == 0)
        embed(s, out, png, what);
done:
    for (size_t k = 0; lx && ly && k < nl; k++) free((void *)lx[k]), free((void *)ly[k]);
    free(lx), free(ly), free(ln), free(f), free(px), free(py);
}

static void section_contours(struct report_state *s, FILE *out)
{
    size_t n = s->api->input_count(s->task, "contours");
    for (size_t i = 0; i < n; i++) {
        json_error_t je;
        json_t *t = json_load_file(s->api->input_path(s->task, "contours", i), 0, &je);
        if (!t) continue;
        fprintf(out, "<h2>Maps over (R_d, R_rho)</h2>\n<p>%zu fitted points; primary method %s",
                json_array_size(json_object_get(t, "rows")),
                json_string_value(json_object_get(t, "method")));
        if (json_is_number(json_object_get(t, "method_max_dc_eq")))
            fprintf(out, "; largest c_eq difference between the methods %.3g",
                    jnum(t, "method_max_dc_eq"));
        fputs(".</p>\n", out);
        size_t k;
        json_t *m;
        json_array_foreach(json_object_get(t, "methods"), k, m)
        {
            map_figure(s, out, t, m, "c_eq");
            map_figure(s, out, t, m, "Phibar2");
        }
        json_decref(t);
    }
}

/* cmap0 colours of the per-file curves (red, blue, green, magenta, brown, ...; yellow last) */
static const int curve_palette[] = {1, 9, 3, 13, 8, 10, 11, 14, 7, 4, 12, 5, 6, 2};

/* Legend text of one file's curve: DEM or continuum and its feed concentration, with its
 * (R_d, R_rho) when those vary within the figure; plain = without PLplot escapes (alt text). */
static void curve_label(const struct gp_fields_file *f, int ratios, int plain, char *buf,
                        size_t size)
{
    const char *src = strcmp(f->source, "continuum") ? "DEM" : "continuum";
    int k =
        snprintf(buf, size, plain ? "%s c\u0304_l = %g" : "%s c\u0304#dl#u = %g", src, f->c_bar);
    if (ratios && k > 0 && (size_t)k < size)
        snprintf(buf + k, size - (size_t)k,
                 plain ? " (R_d %g, R_rho %g)" : " (R#dd#u %g, R#d#gr#u %g)", f->R_d, f->R_rho);
}

/* One figure of per-file curves: the heap deposit profiles c_l(x/L) (core = 0) or the tumbler
 * core series (core = 1). DEM as symbols, continuum as lines, one colour per (c_bar, R_d, R_rho)
 * so a DEM curve and its continuum counterpart match, a legend naming every curve and the same
 * names in the image's alt text. */
static void curves_figure(struct report_state *s, FILE *out, const struct gp_fields_file *ff,
                          size_t n, int core)
{
    struct report_series *ser = calloc(n + 1, sizeof *ser);
    double **xs = calloc(n + 1, sizeof *xs);
    size_t *idx = calloc(n + 1, sizeof *idx), m = 0, alen = 0;
    char(*lab)[96] = calloc(n + 1, sizeof *lab), *alt = NULL;
    int ratios = 0;
    if (!ser || !xs || !idx || !lab) goto done;
    for (size_t i = 0; i < n; i++) {
        if (core ? !ff[i].n_core : (ff[i].n_dep == 0 || !ff[i].dep_x)) continue;
        if (!core) {
            if (!(xs[m] = malloc(ff[i].n_dep * sizeof(double)))) continue;
            double L = ff[i].dep_x[ff[i].n_dep];
            for (size_t k = 0; k < ff[i].n_dep; k++)
                xs[m][k] = 0.5 * (ff[i].dep_x[k] + ff[i].dep_x[k + 1]) / L;
        }
        idx[m++] = i;
    }
    if (!m) goto done;
    for (size_t k = 1; k < m; k++)
        if (ff[idx[k]].R_d != ff[idx[0]].R_d || ff[idx[k]].R_rho != ff[idx[0]].R_rho) ratios = 1;
    const char *what = core ? "core series" : "deposit profiles";
    size_t asize = strlen(what) + 2 + m * (sizeof lab[0] + 2);
    if (!(alt = malloc(asize))) goto done;
    alen = (size_t)snprintf(alt, asize, "%s:", what);
    size_t ngroups = 0;
    for (size_t k = 0; k < m; k++) {
        const struct gp_fields_file *f = &ff[idx[k]];
        int colour = -1;
        for (size_t j = 0; j < k && colour < 0; j++)
            if (ff[idx[j]].c_bar == f->c_bar && ff[idx[j]].R_d == f->R_d &&
                ff[idx[j]].R_rho == f->R_rho)
                colour = ser[j].colour;
        if (colour < 0)
            colour = curve_palette[ngroups++ % (sizeof curve_palette / sizeof curve_palette[0])];
        int con = !strcmp(f->source, "continuum");
        curve_label(f, ratios, 0, lab[k], sizeof lab[k]);
        ser[k] = (struct report_series){core ? f->core_rot : xs[k],
                                        core ? f->core_c : f->dep_c,
                                        NULL,
                                        core ? f->n_core : f->n_dep,
                                        !con,
                                        colour,
                                        lab[k]};
        char plain[sizeof lab[0]];
        curve_label(f, ratios, 1, plain, sizeof plain);
        if (alen < asize)
            alen += (size_t)snprintf(alt + alen, asize - alen, "%s %s", k ? ";" : "", plain);
    }
    char png[600];
    int rc = core ? report_plot_xy(fig_path(s, png, sizeof png),
                                   "core c#dl#u at z/r#d0#u = -0.3 (symbols DEM, lines continuum)",
                                   "t#gW (rotations)", "c#dl#u", ser, m)
                  : report_plot_xy(fig_path(s, png, sizeof png),
                                   "deposited c#dl#u (symbols DEM, lines continuum)", "x / L",
                                   "c#dl#u", ser, m);
    if (rc == 0) embed(s, out, png, alt);
done:
    for (size_t k = 0; xs && k < m; k++) free(xs[k]);
    free(xs), free(ser), free(idx), free(lab), free(alt);
}

static void section_fields(struct report_state *s, FILE *out)
{
    const char *ports[2] = {"fields", "continuum"};
    size_t total = s->api->input_count(s->task, ports[0]) + s->api->input_count(s->task, ports[1]);
    if (!total) return;
    struct gp_fields_file *ff = calloc(total, sizeof *ff);
    size_t n = 0;
    for (int p = 0; ff && p < 2; p++)
        for (size_t i = 0; i < s->api->input_count(s->task, ports[p]); i++) {
            char err[512];
            if (gp_fields_load(s->api->input_path(s->task, ports[p], i), &ff[n], err, sizeof err) ==
                0)
                n++;
            else
                s->api->log(s->task, GP_LOG_WARN, "%s", err);
        }
    fputs("<h2>Heap deposits and tumbler cores</h2>\n<table><tr><th>source</th><th>frame</th>"
          "<th>R_d</th><th>R_rho</th><th>c&#772;</th><th>&sigma;&#770;</th>"
          "<th>&sigma;&#770; (sqrt)</th><th>c_core</th></tr>\n",
          out);
    for (size_t i = 0; i < n; i++)
        fprintf(out,
                "<tr><td>%s</td><td>%s</td><td>%g</td><td>%g</td><td>%g</td><td>%.4g</td>"
                "<td>%.4g</td><td>%.4g</td></tr>\n",
                ff[i].source, ff[i].frame, ff[i].R_d, ff[i].R_rho, ff[i].c_bar, ff[i].sigma_hat,
                ff[i].sigma_hat_sqrt, ff[i].c_core);
    fputs("</table>\n", out);
    curves_figure(s, out, ff, n, 0);
    curves_figure(s, out, ff, n, 1);
    for (size_t i = 0; i < n; i++) gp_fields_release(&ff[i]);
    free(ff);
}

static void section_validation(struct report_state *s, FILE *out)
{
    size_t n = s->api->input_count(s->task, "validation");
    for (size_t i = 0; i < n; i++) {
        json_error_t je;
        json_t *t = json_load_file(s->api->input_path(s->task, "validation", i), 0, &je);
        if (!t) continue;
        fprintf(out, "<h2>Validation: %lld of %lld checks passed</h2>\n<table><tr>",
                (long long)json_integer_value(json_object_get(t, "n_passed")),
                (long long)json_integer_value(json_object_get(t, "n_checks")));
        size_t k, q;
        json_t *c, *r, *v;
        json_array_foreach(json_object_get(t, "columns"), k, c)
            fprintf(out, "<th>%s</th>", json_string_value(c));
        fputs("</tr>\n", out);
        json_array_foreach(json_object_get(t, "rows"), k, r)
        {
            fputs("<tr>", out);
            json_array_foreach(r, q, v)
            {
                if (json_is_string(v))
                    fprintf(out, "<td>%s</td>", json_string_value(v));
                else if (json_is_boolean(v))
                    fprintf(out, "<td class=\"%s\">%s</td>", json_is_true(v) ? "ok" : "bad",
                            json_is_true(v) ? "pass" : "FAIL");
                else
                    fprintf(out, "<td>%.4g</td>", json_number_value(v));
            }
            fputs("</tr>\n", out);
        }
        fputs("</table>\n", out);
        json_decref(t);
    }
}

static void section_provenance(struct report_state *s, FILE *out)
{
    const char *ports[] = {"fields", "continuum", "fit", "contours", "validation"};
    fprintf(out,
            "<h2>Provenance</h2>\n<p>report task %s, granpipe %s</p>\n<table><tr><th>port"
            "</th><th>#</th><th>producer task key</th></tr>\n",
            s->api->task_key(s->task), s->api->host_version(s->task));
    for (size_t p = 0; p < sizeof ports / sizeof ports[0]; p++)
        for (size_t i = 0; i < s->api->input_count(s->task, ports[p]); i++) {
            const char *path = s->api->input_path(s->task, ports[p], i);
            char key[96] = "?";
            if (p < 2) {
                hid_t f = gp_h5_open(path);
                if (f >= 0) {
                    gp_h5_get_attr_string(f, "/parameters/granpipe", "task_key", key, sizeof key);
                    H5Fclose(f);
                }
            } else {
                json_error_t je;
                json_t *j = json_load_file(path, 0, &je);
                const char *k = j ? json_string_value(json_object_get(j, "task_key")) : NULL;
                if (k) snprintf(key, sizeof key, "%s", k);
                json_decref(j);
            }
            fprintf(out, "<tr><td>%s</td><td>%zu</td><td><code>%s</code></td></tr>\n", ports[p], i,
                    key);
        }
    fputs("</table>\n", out);
}

static int report_run(void *state)
{
    struct report_state *s = state;
    const struct gp_host_api *api = s->api;
    const char *sd = api->scratch_dir(s->task);
    snprintf(s->dir, sizeof s->dir, "%s", sd ? sd : "/tmp");
    if (mkdir(s->dir, 0700) && errno != EEXIST)
        return api->error(s->task, GP_EIO, "cannot create the scratch directory '%s'", s->dir);
    const char *path = api->output_path(s->task, "report");
    FILE *out = path ? fopen(path, "w") : NULL;
    if (!out) return api->error(s->task, GP_EIO, "cannot create the report '%s'", path);
    fprintf(out,
            "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>%s</title>\n<style>"
            "body{font-family:sans-serif;max-width:1000px;margin:auto}table{border-collapse:"
            "collapse}td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}"
            ".ok{color:green}.bad{color:red}img{max-width:100%%}</style></head><body>\n"
            "<h1>%s</h1>\n",
            s->cfg->title, s->cfg->title);
    section_fits(s, out);
    api->progress(s->task, 0.3, "fits");
    section_contours(s, out);
    api->progress(s->task, 0.6, "maps");
    section_fields(s, out);
    section_validation(s, out);
    section_provenance(s, out);
    fputs("</body></html>\n", out);
    if (ferror(out) | (fclose(out) != 0))
        return api->error(s->task, GP_EIO, "cannot write the report '%s'", path);
    api->metric(s->task, "n_figures", s->nfig, "1");
    api->progress(s->task, 1.0, NULL);
    return GP_OK;
}

static const struct gp_stage_desc report_desc = {
    GP_STAGE_DESC_HEADER,
    .name = "report",
    .version = "1.0.0",
    .cache_version = 1,
    .build_id = GP_BUILD_ID,
    .flags = 0, /* PNG bytes from cairo are not guaranteed bit-identical across library builds */
    .summary = "one self-contained HTML page with figures, tables and provenance of a study",
    .params = report_params,
    .cfg_size = sizeof(struct report_cfg),
    .ports = report_ports,
    .create = report_create,
    .run = report_run,
    .destroy = report_destroy,
};

GP_EXPORT const struct gp_stage_desc *gp_stage_descriptor(uint32_t index)
{
    return index == 0 ? &report_desc : NULL;
}
