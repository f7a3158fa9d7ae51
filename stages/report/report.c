/*
 * report.c: the `report` stage. Collects any number of fields (DEM and continuum), fits,
 * contours tables and validation tables and writes one self-contained HTML page: a header
 * (title, time made, granpipe version, warnings: ill-determined fits, failed and skipped
 * checks), flux fits (bin means with standard errors, fitted curves of both species, c_eq
 * marked, A, B and Phibar^2 stated), heap deposits c_l(x/L) and sigma_hat against the feed
 * c_bar, tumbler core series, c_eq and Phibar^2 maps with iso-lines and the minimum-segregation
 * curve, validation rows and a provenance summary. Every figure is drawn by report_plot.c as SVG
 * and PNG into the task's scratch directory and embedded as data URIs, each carrying a
 * data-file="NAME.svg|png" attribute: `granpipe report -o` writes those files beside the page
 * and points the page at them. The comment <!--granpipe:run--> marks where the CLI adds the
 * pipeline's run details (docs/stages.md, report).
 */
#define _POSIX_C_SOURCE 200809L /* open_memstream */
#include <granpipe/stage.h>

#include "gp_html.h"
#include "gp_stageio.h"
#include "report_int.h"

#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

struct report_cfg {
    const char *title;
    double ceq_se_max;
};

struct report_state {
    const struct gp_host_api *api;
    struct gp_task *task;
    const struct report_cfg *cfg;
    char dir[512];
    int nfig;
    FILE *warn; /* <li> lines of the warnings list (a memory stream) */
    char *warn_buf;
    size_t warn_len, n_warn;
    json_t **fits; /* the fit inputs (NULL where unreadable) */
    size_t n_fits;
};

static const struct gp_param_spec report_params[] = {
    {.name = "title",
     .type = GP_PARAM_STRING,
     .default_value = "granpipe segregation study",
     .unit = "",
     .offset = offsetof(struct report_cfg, title),
     .description = "page title"},
    {.name = "ceq_se_max",
     .type = GP_PARAM_DOUBLE,
     .default_value = "0.1",
     .max = 1,
     .unit = "1",
     .offset = offsetof(struct report_cfg, ceq_se_max),
     .description =
         "a fit whose c_eq standard error exceeds this is flagged as ill-determined (used when the "
         "fit carries no c_eq_wide flag)"},
    {0},
};

static const struct gp_port_spec report_ports[] = {
    {"fields", GP_PORT_IN, GP_PORT_MANY | GP_PORT_OPTIONAL, "fields", "h5", "DEM fields"},
    {"continuum", GP_PORT_IN, GP_PORT_MANY | GP_PORT_OPTIONAL, "fields", "h5", "continuum fields"},
    {"fit", GP_PORT_IN, GP_PORT_MANY | GP_PORT_OPTIONAL, "fit", "json", "flux fits"},
    {"contours", GP_PORT_IN, GP_PORT_MANY | GP_PORT_OPTIONAL, "table", "json", "contours tables"},
    {"validation", GP_PORT_IN, GP_PORT_MANY | GP_PORT_OPTIONAL, "table", "json",
     "validation tables"},
    {"report", GP_PORT_OUT, 0, "report", "html",
     "self-contained HTML page (figures embedded as SVG and PNG data URIs)"},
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
    if (s->warn) fclose(s->warn);
    free(s->warn_buf);
    for (size_t i = 0; s->fits && i < s->n_fits; i++) json_decref(s->fits[i]);
    free(s->fits);
    s->api->free(s->task, s);
}

/* ---- helpers ------------------------------------------------------------------------------ */

static double jnum(json_t *o, const char *k)
{
    json_t *v = json_object_get(o, k);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

/* %.4g, or an en dash for a missing value */
static const char *num(char *buf, size_t n, double v)
{
    if (isfinite(v))
        snprintf(buf, n, "%.4g", v);
    else
        snprintf(buf, n, "&ndash;");
    return buf;
}

static void warn(struct report_state *s, const char *fmt, ...) GP_PRINTF(2, 3);
static void warn(struct report_state *s, const char *fmt, ...)
{
    if (!s->warn) return;
    va_list ap;
    va_start(ap, fmt);
    fputs("<li>", s->warn);
    vfprintf(s->warn, fmt, ap);
    fputs("</li>\n", s->warn);
    va_end(ap);
    s->n_warn++;
}

/* A figure: the plot function has written <dir>/<name>.svg and .png; embed the SVG as the image
 * and the PNG as a download link, both marked with their file names. */
static void figure(struct report_state *s, FILE *out, const char *name, const char *alt,
                   const char *caption)
{
    char svg[700], png[700];
    snprintf(svg, sizeof svg, "%s/%s.svg", s->dir, name);
    snprintf(png, sizeof png, "%s/%s.png", s->dir, name);
    s->nfig++;
    fprintf(out, "<figure id=\"%s\">\n<img data-file=\"%s.svg\" src=\"data:image/svg+xml;base64,",
            name, name);
    int bad = report_base64_file(out, svg);
    fputs("\" alt=\"", out);
    gp_html_escape(out, alt);
    fprintf(out,
            "\">\n<figcaption><b>Figure %d.</b> %s <a data-file=\"%s.png\" download=\"%s.png\" "
            "href=\"data:image/png;base64,",
            s->nfig, caption, name, name);
    bad |= report_base64_file(out, png);
    fprintf(out, "\">PNG</a> (the image itself is %s.svg)</figcaption>\n</figure>\n", name);
    if (bad) s->api->log(s->task, GP_LOG_WARN, "figure %s: missing SVG or PNG file", name);
    remove(svg), remove(png);
}

static const char *fig_base(struct report_state *s, const char *name, char *buf, size_t n)
{
    snprintf(buf, n, "%s/%s", s->dir, name);
    return buf;
}

/* ---- fits --------------------------------------------------------------------------------- */

/* Standard error of each c bin's mean flux: sd / sqrt(n), n the bin's flux samples. */
static void bins_xy(json_t *bins, double *x, double *y, double *e, size_t *n)
{
    size_t m = 0, i;
    json_t *b;
    json_array_foreach(bins, i, b)
    {
        double sd = jnum(b, "sd"), cnt = jnum(b, "n");
        x[m] = jnum(b, "c"), y[m] = jnum(b, "phi");
        e[m] = cnt >= 1 && isfinite(sd) ? sd / sqrt(cnt) : NAN;
        m++;
    }
    *n = m;
}

/* The fit's c_eq interval: c_eq_lo..c_eq_hi when the fit has them, else c_eq +- 2 se. */
static void ceq_interval(json_t *j, double *lo, double *hi, double *se)
{
    double c = jnum(j, "c_eq");
    *se = isfinite(jnum(j, "c_eq_se")) ? jnum(j, "c_eq_se") : jnum(j, "se_c_eq");
    *lo = jnum(j, "c_eq_lo"), *hi = jnum(j, "c_eq_hi");
    if (!isfinite(*lo) || !isfinite(*hi)) *lo = c - 2 * *se, *hi = c + 2 * *se;
}

static int fit_wide(struct report_state *s, json_t *j)
{
    json_t *w = json_object_get(j, "c_eq_wide");
    if (json_is_boolean(w)) return json_is_true(w);
    if (json_is_number(w)) return json_number_value(w) != 0;
    double lo, hi, se;
    ceq_interval(j, &lo, &hi, &se);
    return isfinite(jnum(j, "c_eq")) && !(se <= s->cfg->ceq_se_max);
}

static void load_fits(struct report_state *s)
{
    size_t n = s->api->input_count(s->task, "fit");
    s->fits = calloc(n + 1, sizeof *s->fits);
    if (!s->fits) return;
    s->n_fits = n;
    for (size_t i = 0; i < n; i++) {
        json_error_t je;
        const char *p = s->api->input_path(s->task, "fit", i);
        s->fits[i] = json_load_file(p, 0, &je);
        if (!s->fits[i]) s->api->log(s->task, GP_LOG_WARN, "cannot read the fit '%s'", p);
    }
}

/* The fit of (R_d, R_rho), or NULL. */
static json_t *fit_for(struct report_state *s, double R_d, double R_rho)
{
    for (size_t i = 0; i < s->n_fits; i++) {
        json_t *j = s->fits[i];
        if (j && fabs(jnum(j, "R_d") - R_d) <= 1e-9 * fmax(1, fabs(R_d)) &&
            fabs(jnum(j, "R_rho") - R_rho) <= 1e-9 * fmax(1, fabs(R_rho)))
            return j;
    }
    return s->n_fits == 1 && s->fits[0] && jnum(s->fits[0], "R_d") < 0 ? s->fits[0] : NULL;
}

static void section_fits(struct report_state *s, FILE *out)
{
    if (!s->n_fits) return;
    fputs("<h2 id=\"fits\">Flux fits</h2>\n<p>Segregation flux &phi;<sub>l</sub> = d<sub>s</sub> "
          "&gamma;&#775; c<sub>l</sub> [A + B(1 &minus; c<sub>l</sub>)](1 &minus; c<sub>l</sub>)"
          " fitted to the binned DEM flux samples; c<sub>eq</sub> = 1 + A/B where it lies in "
          "(0, 1). Uncertainties are standard errors; the c<sub>eq</sub> interval is the fit's "
          "own where it reports one, else c<sub>eq</sub> &plusmn; 2 se.</p>\n"
          "<table><tr><th>R<sub>d</sub></th><th>R<sub>&rho;</sub></th><th>A</th><th>B</th>"
          "<th>c<sub>eq</sub></th><th>c<sub>eq</sub> interval</th><th>kind</th>"
          "<th>&Phi;&#772;&sup2;</th><th>samples</th><th>feeds c&#772;<sub>l</sub></th></tr>\n",
          out);
    char b[8][32];
    for (size_t i = 0; i < s->n_fits; i++) {
        json_t *j = s->fits[i];
        if (!j) continue;
        const char *kind = json_string_value(json_object_get(j, "c_eq_kind"));
        double lo, hi, se;
        ceq_interval(j, &lo, &hi, &se);
        int wide = fit_wide(s, j);
        fprintf(out,
                "<tr><td>%s</td><td>%s</td><td>%s &plusmn; %.2g</td><td>%s &plusmn; %.2g</td>"
                "<td%s>%s &plusmn; %.2g</td><td>",
                num(b[0], 32, jnum(j, "R_d")), num(b[1], 32, jnum(j, "R_rho")),
                num(b[2], 32, jnum(j, "A")), jnum(j, "se_A"), num(b[3], 32, jnum(j, "B")),
                jnum(j, "se_B"), wide ? " class=\"bad\"" : "", num(b[4], 32, jnum(j, "c_eq")), se);
        if (isfinite(jnum(j, "c_eq")))
            fprintf(out, "%s &ndash; %s", num(b[5], 32, lo), num(b[6], 32, hi));
        fprintf(out, "</td><td>%s</td><td>%s</td><td>%.0f</td><td>", kind ? kind : "?",
                num(b[7], 32, jnum(j, "Phibar2")), jnum(j, "n_samples"));
        size_t k;
        json_t *in;
        json_array_foreach(json_object_get(j, "inputs"), k, in)
            fprintf(out, "%s%g", k ? ", " : "", jnum(in, "c_bar"));
        fputs("</td></tr>\n", out);
        if (wide)
            warn(s,
                 "ill-determined fit at R<sub>d</sub> = %g, R<sub>&rho;</sub> = %g: c<sub>eq</sub>"
                 " = %.3g &plusmn; %.2g (interval %.3g &ndash; %.3g); more feeds, longer runs or "
                 "a larger sample window would narrow it",
                 jnum(j, "R_d"), jnum(j, "R_rho"), jnum(j, "c_eq"), se, lo, hi);
        if (kind && strcmp(kind, "interior"))
            warn(s,
                 "no interior c<sub>eq</sub> at R<sub>d</sub> = %g, R<sub>&rho;</sub> = %g "
                 "(kind %s): the large particles %s at every concentration",
                 jnum(j, "R_d"), jnum(j, "R_rho"), kind,
                 !strcmp(kind, "rise")   ? "rise"
                 : !strcmp(kind, "sink") ? "sink"
                                         : "do not segregate");
    }
    fputs("</table>\n", out);
    for (size_t i = 0; i < s->n_fits; i++) {
        json_t *j = s->fits[i];
        if (!j) continue;
        enum { NB = 512 };
        static double xl[NB], yl[NB], el[NB], xs[NB], ys[NB], es[NB], cx[201], cl[201], cs[201];
        size_t nl = 0, ns = 0;
        json_t *bl = json_object_get(j, "bins_large"), *bs = json_object_get(j, "bins_small");
        if (json_array_size(bl) > NB || json_array_size(bs) > NB) continue;
        bins_xy(bl, xl, yl, el, &nl);
        bins_xy(bs, xs, ys, es, &ns);
        double A = jnum(j, "A"), B = jnum(j, "B"), ce = jnum(j, "c_eq"), lo, hi, se;
        ceq_interval(j, &lo, &hi, &se);
        for (int k = 0; k <= 200; k++) {
            double c = k / 200.0;
            cx[k] = c, cl[k] = c * (1 - c) * (A + B * (1 - c)), cs[k] = -cl[k];
        }
        struct report_series ser[4] = {
            {xl, yl, el, nl, REPORT_POINTS, 1, "large, DEM bin mean \u00b1 se"},
            {xs, ys, es, ns, REPORT_POINTS, 9, "small, DEM bin mean \u00b1 se"},
            {cx, cl, NULL, 201, REPORT_LINE, 1, "large, fit"},
            {cx, cs, NULL, 201, REPORT_LINE, 9, "small, fit"}};
        char na[64], nb[64], np[64], ceqlab[96], title[128], base[700], name[32];
        snprintf(na, sizeof na, "A = %.3g \u00b1 %.2g", A, jnum(j, "se_A"));
        snprintf(nb, sizeof nb, "B = %.3g \u00b1 %.2g", B, jnum(j, "se_B"));
        snprintf(np, sizeof np, "mean #gF#u2#d = %.3g", jnum(j, "Phibar2"));
        snprintf(ceqlab, sizeof ceqlab, "c#deq#u = %.3g \u00b1 %.2g", ce, se);
        const char *notes[] = {na, nb, np, NULL};
        snprintf(title, sizeof title, "Segregation flux, R#dd#u = %g, R#d#gr#u = %g",
                 jnum(j, "R_d"), jnum(j, "R_rho"));
        struct report_axes ax = {title,
                                 "large-particle concentration c#dl#u (volume fraction)",
                                 "scaled flux #gf#di#u / (\u03b3\u0307 d#ds#u) (dimensionless)",
                                 0,
                                 1,
                                 NAN,
                                 NAN,
                                 isfinite(ce) ? ce : NAN,
                                 ceqlab,
                                 0,
                                 NULL,
                                 notes};
        snprintf(name, sizeof name, "flux-fit-%zu", i + 1);
        if (report_plot_xy(fig_base(s, name, base, sizeof base), &ax, ser, 4)) continue;
        char alt[160], cap[900];
        snprintf(alt, sizeof alt, "flux fit R_d %g R_rho %g: c_eq %.3g, A %.3g, B %.3g",
                 jnum(j, "R_d"), jnum(j, "R_rho"), ce, A, B);
        snprintf(cap, sizeof cap,
                 "Scaled segregation flux of both species against c<sub>l</sub> at R<sub>d</sub> "
                 "= %g, R<sub>&rho;</sub> = %g: symbols are the mean flux of each concentration "
                 "bin, error bars its standard error sd/&radic;n<sub>eff</sub> with "
                 "n<sub>eff</sub> the bin's flux samples (selected grid cells, each a time "
                 "average; neighbouring cells are correlated, so the bars are a lower bound); "
                 "lines the fitted flux. Dashed: c<sub>eq</sub> = %.3g &plusmn; %.2g. "
                 "A = %.3g &plusmn; %.2g, B = %.3g &plusmn; %.2g, &Phi;&#772;&sup2; = %.3g.",
                 jnum(j, "R_d"), jnum(j, "R_rho"), ce, se, A, jnum(j, "se_A"), B, jnum(j, "se_B"),
                 jnum(j, "Phibar2"));
        figure(s, out, name, alt, cap);
    }
}

/* ---- maps --------------------------------------------------------------------------------- */

static double *jarray(json_t *a, size_t *n)
{
    *n = json_array_size(a);
    double *v = malloc((*n + 1) * sizeof *v);
    for (size_t q = 0; v && q < *n; q++) {
        json_t *e = json_array_get(a, q);
        v[q] = json_is_number(e) ? json_number_value(e) : NAN;
    }
    return v;
}

/* One map (what = "c_eq" with its iso-lines, or "Phibar2" with the minimum-segregation curve)
 * of one method of a contours table. Iso-lines are read generically: every entry of
 * "isolines" with a level and lines of R_d/R_rho arrays; an entry or line whose own "method"
 * differs from the map's is drawn dashed. */
static void map_figure(struct report_state *s, FILE *out, json_t *t, json_t *m, const char *what,
                       size_t ti, size_t mi)
{
    json_t *g = json_object_get(m, "grid");
    size_t nx = (size_t)json_integer_value(json_object_get(g, "nx"));
    size_t ny = (size_t)json_integer_value(json_object_get(g, "ny"));
    json_t *fa = json_object_get(g, what);
    if (nx < 2 || ny < 2 || json_array_size(fa) != nx * ny) return;
    const char *method = json_string_value(json_object_get(m, "method"));
    size_t nf, cap = 512, nl = 0;
    double *f = jarray(fa, &nf);
    struct report_polyline *ln = calloc(cap, sizeof *ln);
    char(*labs)[24] = calloc(cap, sizeof *labs);
    json_t *rows = json_object_get(t, "rows");
    size_t np = json_array_size(rows);
    double *px = calloc(np + 1, sizeof *px), *py = calloc(np + 1, sizeof *py);
    int other = 0;
    if (!f || !ln || !labs || !px || !py) goto done;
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
            const char *lm = json_string_value(json_object_get(lev, "method"));
            json_array_foreach(json_object_get(lev, "lines"), ki, line)
            {
                const char *km = json_string_value(json_object_get(line, "method"));
                const char *mm = km ? km : lm;
                size_t n, n2;
                double *x = jarray(json_object_get(line, "R_d"), &n);
                double *y = jarray(json_object_get(line, "R_rho"), &n2);
                if (nl >= cap || !x || !y || n != n2 || n < 2) {
                    free(x), free(y);
                    continue;
                }
                int dashed = mm && method && strcmp(mm, method);
                other |= dashed;
                snprintf(labs[nl], sizeof labs[nl], "%.2g", jnum(lev, "level"));
                ln[nl] = (struct report_polyline){x, y, n, dashed ? REPORT_DASHED : REPORT_LINE,
                                                  labs[nl]};
                nl++;
            }
        }
    } else {
        json_t *ms = json_object_get(m, "minseg");
        size_t n, n2;
        double *x = jarray(json_object_get(ms, "R_d"), &n);
        double *y = jarray(json_object_get(ms, "R_rho"), &n2);
        if (x && y && n == n2 && n >= 2)
            ln[nl++] = (struct report_polyline){x, y, n, REPORT_DASHED, NULL};
        else
            free(x), free(y);
    }
    int ceq = !strcmp(what, "c_eq");
    char title[128], base[700], name[48], dname[64];
    snprintf(title, sizeof title, "%s over (R#dd#u, R#d#gr#u), %s interpolation",
             ceq ? "c#deq#u" : "mean #gF#u2#d", method ? method : "?");
    snprintf(name, sizeof name, "map-%s-%zu-%zu", ceq ? "ceq" : "phibar2", ti + 1, mi + 1);
    snprintf(dname, sizeof dname, "iso-lines of another method");
    if (report_plot_map(fig_base(s, name, base, sizeof base), title, ceq ? "c#deq#u" : "#gF#u2#d",
                        f, nx, ny, jnum(g, "R_d0"), jnum(g, "R_d1"), jnum(g, "R_rho0"),
                        jnum(g, "R_rho1"), ln, nl, ceq ? "c#deq#u iso-lines (level written)" : NULL,
                        ceq ? (other ? dname : NULL) : "minimum-segregation curve", px, py, np))
        goto done;
    char capt[600];
    snprintf(capt, sizeof capt,
             ceq ? "c<sub>eq</sub> interpolated (%s) over the size ratio R<sub>d</sub> and the "
                   "density ratio R<sub>&rho;</sub> from the fitted points (crosses), blank "
                   "outside their hull; solid lines are iso-lines of c<sub>eq</sub>, each labelled "
                   "with its level."
                 : "&Phi;&#772;&sup2; (mean squared scaled flux, how strongly the mixture "
                   "segregates) interpolated (%s) from the fitted points (crosses); dashed: the "
                   "minimum-segregation curve, the R<sub>d</sub> of least &Phi;&#772;&sup2; at "
                   "each R<sub>&rho;</sub>.",
             method ? method : "?");
    figure(s, out, name,
           ceq ? "map of c_eq with iso-lines"
               : "map of Phibar2 with the "
                 "minimum-segregation curve",
           capt);
done:
    for (size_t k = 0; ln && k < nl; k++) free((void *)ln[k].x), free((void *)ln[k].y);
    free(ln), free(labs), free(f), free(px), free(py);
}

static void section_contours(struct report_state *s, FILE *out)
{
    size_t n = s->api->input_count(s->task, "contours");
    for (size_t i = 0; i < n; i++) {
        json_error_t je;
        json_t *t = json_load_file(s->api->input_path(s->task, "contours", i), 0, &je);
        if (!t) continue;
        fprintf(out,
                "<h2 id=\"maps\">Maps over (R<sub>d</sub>, R<sub>&rho;</sub>)</h2>\n<p>%zu "
                "fitted points; primary method %s",
                json_array_size(json_object_get(t, "rows")),
                json_string_value(json_object_get(t, "method")));
        if (json_is_number(json_object_get(t, "method_max_dc_eq")))
            fprintf(out, "; largest c<sub>eq</sub> difference between the methods %.3g",
                    jnum(t, "method_max_dc_eq"));
        fputs(".</p>\n", out);
        size_t k;
        json_t *m;
        json_array_foreach(json_object_get(t, "methods"), k, m)
        {
            map_figure(s, out, t, m, "c_eq", i, k);
            map_figure(s, out, t, m, "Phibar2", i, k);
        }
        json_decref(t);
    }
}

/* ---- fields: heap deposits, sigma_hat, tumbler cores --------------------------------------- */

/* cmap0 colours of the per-case curves (red, blue, green, magenta, brown, ...; yellow last) */
static const int curve_palette[] = {1, 9, 3, 13, 8, 10, 11, 14, 7, 4, 12, 5, 6, 2};
#define NPAL (sizeof curve_palette / sizeof curve_palette[0])

static int is_con(const struct gp_fields_file *f)
{
    return !strcmp(f->source, "continuum");
}

/* Legend text of one file's curve: DEM or continuum and its feed concentration, with its
 * (R_d, R_rho) when those vary within the figure; plain = without PLplot escapes (alt text). */
static void curve_label(const struct gp_fields_file *f, int ratios, int plain, char *buf,
                        size_t size)
{
    const char *src = is_con(f) ? "continuum" : "DEM";
    int k =
        snprintf(buf, size, plain ? "%s c\u0304_l = %g" : "%s c\u0304#dl#u = %g", src, f->c_bar);
    if (ratios && k > 0 && (size_t)k < size)
        snprintf(buf + k, size - (size_t)k,
                 plain ? " (R_d %g, R_rho %g)" : " (R#dd#u %g, R#d#gr#u %g)", f->R_d, f->R_rho);
}

/* One figure of per-file curves: the heap deposit profiles c_l(x/L) (core = 0) or the tumbler
 * core series (core = 1). DEM as symbols, continuum as lines, one colour per (c_bar, R_d, R_rho)
 * so a DEM curve and its continuum counterpart match, a legend naming every curve and the same
 * names in the image's alt text. Empty deposit bins (NaN) are left out. */
static void curves_figure(struct report_state *s, FILE *out, const struct gp_fields_file *ff,
                          size_t n, int core)
{
    struct report_series *ser = calloc(n + 1, sizeof *ser);
    double **xs = calloc(n + 1, sizeof *xs);
    size_t *idx = calloc(n + 1, sizeof *idx), m = 0, alen = 0, empty = 0;
    char(*lab)[96] = calloc(n + 1, sizeof *lab), *alt = NULL;
    int ratios = 0, any_con = 0;
    if (!ser || !xs || !idx || !lab) goto done;
    for (size_t i = 0; i < n; i++) {
        if (core ? !ff[i].n_core : (ff[i].n_dep == 0 || !ff[i].dep_x)) continue;
        if (!core) {
            if (!(xs[m] = malloc(ff[i].n_dep * sizeof(double)))) continue;
            double L = ff[i].dep_x[ff[i].n_dep];
            for (size_t k = 0; k < ff[i].n_dep; k++) {
                xs[m][k] = 0.5 * (ff[i].dep_x[k] + ff[i].dep_x[k + 1]) / L;
                empty += !is_con(&ff[i]) && !isfinite(ff[i].dep_c[k]);
            }
        }
        any_con |= is_con(&ff[i]);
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
        if (colour < 0) colour = curve_palette[ngroups++ % NPAL];
        curve_label(f, ratios, 0, lab[k], sizeof lab[k]);
        ser[k] = (struct report_series){core ? f->core_rot : xs[k],
                                        core ? f->core_c : f->dep_c,
                                        NULL,
                                        core ? f->n_core : f->n_dep,
                                        is_con(f) ? REPORT_LINE : REPORT_POINTS,
                                        colour,
                                        lab[k]};
        char plain[sizeof lab[0]];
        curve_label(f, ratios, 1, plain, sizeof plain);
        if (alen < asize)
            alen += (size_t)snprintf(alt + alen, asize - alen, "%s %s", k ? ";" : "", plain);
    }
    /* the tumbler's reference: c_eq of the fit at its ratios */
    json_t *fit = core ? fit_for(s, ff[idx[0]].R_d, ff[idx[0]].R_rho) : NULL;
    double ce = !ratios && fit ? jnum(fit, "c_eq") : NAN;
    char celab[64], base[700], cap[700];
    snprintf(celab, sizeof celab, "c#deq#u of the flux fit = %.3g", ce);
    const char *src = any_con ? " (symbols DEM, lines continuum)" : " (DEM)";
    char title[128];
    snprintf(title, sizeof title, "%s%s",
             core ? "Tumbler core c#dl#u at z/r#d0#u = -0.3" : "Deposited c#dl#u along the heap",
             src);
    struct report_axes ax = {title,
                             core ? "time t #gW/2#gp (drum rotations)"
                                  : "distance from the feed zone x / L (dimensionless)",
                             "c#dl#u (large-particle volume fraction)",
                             core ? NAN : 0,
                             core ? NAN : 1,
                             NAN,
                             NAN,
                             NAN,
                             NULL,
                             ce,
                             celab,
                             NULL};
    const char *name = core ? "tumbler-core" : "deposit";
    if (report_plot_xy(fig_base(s, name, base, sizeof base), &ax, ser, m)) goto done;
    if (core)
        snprintf(cap, sizeof cap,
                 "Large-particle concentration at the tumbler's core (depth 0.3 r<sub>0</sub> "
                 "below the free surface's midpoint) against the number of drum rotations%s%s.",
                 any_con ? "; DEM as symbols, continuum as lines" : "",
                 isfinite(ce) ? "; dotted: the fitted c<sub>eq</sub> it should approach" : "");
    else
        snprintf(
            cap, sizeof cap,
            "Large-particle concentration of the heap deposit in 50 bins along the "
            "streamwise distance x/L from the feed zone, one colour per feed c&#772;<sub>l</sub>"
            "%s. %zu empty DEM bins (no deposited particle) are left out.",
            any_con ? "; DEM as symbols, continuum as lines" : " (no continuum stage ran)", empty);
    figure(s, out, name, alt, cap);
done:
    for (size_t k = 0; xs && k < m; k++) free(xs[k]);
    free(xs), free(ser), free(idx), free(lab), free(alt);
}

/* sigma_hat against the feed c_bar: one series per (source, R_d, R_rho), c_eq marked when the
 * heaps share one fit. */
static void sigma_figure(struct report_state *s, FILE *out, const struct gp_fields_file *ff,
                         size_t n)
{
    double *x = calloc(2 * n + 1, sizeof *x), *y = calloc(2 * n + 1, sizeof *y);
    struct report_series ser[2 * NPAL];
    char lab[2 * NPAL][96];
    size_t ns = 0, used = 0, nheap = 0, ngroups = 0;
    double gRd[NPAL], gRr[NPAL];
    if (!x || !y) goto done;
    for (int con = 0; con < 2; con++)
        for (size_t i = 0; i < n; i++) {
            const struct gp_fields_file *f = &ff[i];
            if (strcmp(f->frame, "heap") || is_con(f) != con || !isfinite(f->sigma_hat)) continue;
            size_t g = 0;
            while (g < ngroups && (gRd[g] != f->R_d || gRr[g] != f->R_rho)) g++;
            if (g == ngroups) {
                if (ngroups == NPAL) continue;
                gRd[ngroups] = f->R_d, gRr[ngroups] = f->R_rho, ngroups++;
            }
            size_t k = 0;
            while (k < ns && !(ser[k].colour == curve_palette[g] &&
                               ser[k].style == (con ? REPORT_LINE : REPORT_POINTS)))
                k++;
            if (k == ns) {
                if (ns == 2 * NPAL) continue;
                snprintf(lab[ns], sizeof lab[ns], "%s, R#dd#u %g, R#d#gr#u %g",
                         con ? "continuum" : "DEM", f->R_d, f->R_rho);
                ser[ns++] = (struct report_series){
                    x + used,         y + used, NULL, 0, con ? REPORT_LINE : REPORT_POINTS,
                    curve_palette[g], lab[k]};
                nheap++;
            } else if (ser[k].x + ser[k].n != x + used) {
                continue; /* series are filled in one pass per source: contiguous */
            }
            x[used] = f->c_bar, y[used] = f->sigma_hat, used++, ser[k].n++;
        }
    if (!nheap) goto done;
    json_t *fit = ngroups == 1 ? fit_for(s, gRd[0], gRr[0]) : NULL;
    double ce = fit ? jnum(fit, "c_eq") : NAN;
    char celab[64], base[700];
    snprintf(celab, sizeof celab, "c#deq#u of the flux fit = %.3g", ce);
    struct report_axes ax = {"Deposit segregation index against the feed",
                             "feed concentration c\u0304#dl#u (volume fraction)",
                             "\u03c3\u0302 (dimensionless; > 0: large particles downstream)",
                             0,
                             1,
                             NAN,
                             NAN,
                             ce,
                             celab,
                             0,
                             NULL,
                             NULL};
    if (report_plot_xy(fig_base(s, "sigma-hat", base, sizeof base), &ax, ser, ns)) goto done;
    figure(s, out, "sigma-hat", "sigma_hat against the feed concentration",
           "Segregation index &sigma;&#770; of each heap deposit (the signed rms deviation of the "
           "deposited c<sub>l</sub> from its mean, normalised) against the feed concentration "
           "c&#772;<sub>l</sub>; &sigma;&#770; changes sign where c&#772;<sub>l</sub> crosses "
           "c<sub>eq</sub> (dashed, when the heaps share one fit).");
done:
    free(x), free(y);
}

static void section_fields(struct report_state *s, FILE *out)
{
    const char *ports[2] = {"fields", "continuum"};
    size_t total = s->api->input_count(s->task, ports[0]) + s->api->input_count(s->task, ports[1]);
    if (!total) return;
    struct gp_fields_file *ff = calloc(total, sizeof *ff);
    double(*win)[2] = calloc(total, sizeof *win);
    size_t n = 0, nh = 0, nt = 0;
    for (int p = 0; ff && win && p < 2; p++)
        for (size_t i = 0; i < s->api->input_count(s->task, ports[p]); i++) {
            char err[512];
            const char *path = s->api->input_path(s->task, ports[p], i);
            if (gp_fields_load(path, &ff[n], err, sizeof err)) {
                s->api->log(s->task, GP_LOG_WARN, "%s", err);
                continue;
            }
            win[n][0] = win[n][1] = NAN;
            hid_t h = gp_h5_open(path);
            if (h >= 0) {
                gp_h5_get_attr_double(h, "/fields", "window_t0", &win[n][0]);
                gp_h5_get_attr_double(h, "/fields", "window_t1", &win[n][1]);
                H5Fclose(h);
            }
            nh += !strcmp(ff[n].frame, "heap"), nt += !strcmp(ff[n].frame, "tumbler");
            n++;
        }
    char b[8][32];
    if (nh) {
        fputs("<h2 id=\"heaps\">Heaps</h2>\n<table><tr><th>source</th><th>c&#772;<sub>l</sub>"
              "</th><th>R<sub>d</sub></th><th>R<sub>&rho;</sub></th><th>d<sub>s</sub> (mm)</th>"
              "<th>window (s)</th><th>L (m)</th><th>&sigma;&#770;</th><th>&sigma;&#770; (sqrt "
              "norm.)</th><th>empty deposit bins</th></tr>\n",
              out);
        for (size_t i = 0; i < n; i++) {
            const struct gp_fields_file *f = &ff[i];
            if (strcmp(f->frame, "heap")) continue;
            size_t empty = 0;
            for (size_t k = 0; k < f->n_dep; k++) empty += !isfinite(f->dep_c[k]);
            fprintf(out,
                    "<tr><td>%s</td><td>%g</td><td>%g</td><td>%g</td><td>%s</td><td>%s&ndash;%s"
                    "</td><td>%s</td><td>%s</td><td>%s</td><td>%zu of %zu</td></tr>\n",
                    is_con(f) ? "continuum" : "DEM", f->c_bar, f->R_d, f->R_rho,
                    num(b[0], 32, f->d_s * 1e3), num(b[1], 32, win[i][0]), num(b[2], 32, win[i][1]),
                    num(b[3], 32, f->L), num(b[4], 32, f->sigma_hat),
                    num(b[5], 32, f->sigma_hat_sqrt), empty, f->n_dep);
        }
        fputs("</table>\n", out);
        curves_figure(s, out, ff, n, 0);
        sigma_figure(s, out, ff, n);
    }
    if (nt) {
        fputs("<h2 id=\"tumblers\">Tumblers</h2>\n<table><tr><th>source</th><th>c&#772;<sub>l"
              "</sub></th><th>R<sub>d</sub></th><th>R<sub>&rho;</sub></th><th>d<sub>s</sub> (mm)"
              "</th><th>window (s)</th><th>r<sub>0</sub> (m)</th><th>&omega; (rad/s)</th>"
              "<th>core c<sub>l</sub></th><th>c<sub>eq</sub> of the fit</th></tr>\n",
              out);
        for (size_t i = 0; i < n; i++) {
            const struct gp_fields_file *f = &ff[i];
            if (strcmp(f->frame, "tumbler")) continue;
            json_t *fit = fit_for(s, f->R_d, f->R_rho);
            fprintf(out,
                    "<tr><td>%s</td><td>%g</td><td>%g</td><td>%g</td><td>%s</td><td>%s&ndash;%s"
                    "</td><td>%s</td><td>%s</td><td>%s</td><td>%s</td></tr>\n",
                    is_con(f) ? "continuum" : "DEM", f->c_bar, f->R_d, f->R_rho,
                    num(b[0], 32, f->d_s * 1e3), num(b[1], 32, win[i][0]), num(b[2], 32, win[i][1]),
                    num(b[3], 32, f->r0), num(b[4], 32, f->omega), num(b[5], 32, f->c_core),
                    num(b[6], 32, fit ? jnum(fit, "c_eq") : NAN));
        }
        fputs("</table>\n", out);
        curves_figure(s, out, ff, n, 1);
    }
    for (size_t i = 0; i < n; i++) gp_fields_release(&ff[i]);
    free(ff), free(win);
}

/* ---- validation --------------------------------------------------------------------------- */

static void section_validation(struct report_state *s, FILE *out)
{
    size_t n = s->api->input_count(s->task, "validation");
    for (size_t i = 0; i < n; i++) {
        json_error_t je;
        json_t *t = json_load_file(s->api->input_path(s->task, "validation", i), 0, &je);
        if (!t) continue;
        long long nc = json_integer_value(json_object_get(t, "n_checks")),
                  npass = json_integer_value(json_object_get(t, "n_passed"));
        json_t *skipped = json_object_get(t, "skipped");
        fprintf(out, "<h2 id=\"validation\">Validation: %lld of %lld checks passed", npass, nc);
        if (json_array_size(skipped)) fprintf(out, ", %zu skipped", json_array_size(skipped));
        fputs("</h2>\n<table><tr>", out);
        size_t k, q;
        json_t *c, *r, *v;
        json_array_foreach(json_object_get(t, "columns"), k, c)
        {
            fputs("<th>", out);
            gp_html_escape(out, json_string_value(c));
            fputs("</th>", out);
        }
        fputs("</tr>\n", out);
        json_array_foreach(json_object_get(t, "rows"), k, r)
        {
            fputs("<tr>", out);
            json_array_foreach(r, q, v)
            {
                if (json_is_string(v)) {
                    fputs("<td>", out);
                    gp_html_escape(out, json_string_value(v));
                    fputs("</td>", out);
                } else if (json_is_boolean(v)) {
                    fprintf(out, "<td class=\"%s\">%s</td>", json_is_true(v) ? "ok" : "bad",
                            json_is_true(v) ? "pass" : "FAIL");
                } else {
                    fprintf(out, "<td>%.4g</td>", json_number_value(v));
                }
            }
            fputs("</tr>\n", out);
        }
        fputs("</table>\n", out);
        if (nc > npass)
            warn(s, "%lld of %lld validation checks failed (see Validation)", nc - npass, nc);
        if (nc == 0) warn(s, "the validation ran no check");
        if (json_array_size(skipped)) {
            fputs("<p>Checks skipped:</p>\n<ul>\n", out);
            json_array_foreach(skipped, k, v)
            {
                fputs("<li><b>", out);
                gp_html_escape(out, json_string_value(json_object_get(v, "check")));
                fputs("</b> ", out);
                gp_html_escape(out, json_string_value(json_object_get(v, "subject")));
                fputs(": ", out);
                gp_html_escape(out, json_string_value(json_object_get(v, "reason")));
                fputs("</li>\n", out);
                if (s->warn) {
                    fputs("<li>check skipped: <b>", s->warn);
                    gp_html_escape(s->warn, json_string_value(json_object_get(v, "check")));
                    fputs("</b> ", s->warn);
                    gp_html_escape(s->warn, json_string_value(json_object_get(v, "subject")));
                    fputs(": ", s->warn);
                    gp_html_escape(s->warn, json_string_value(json_object_get(v, "reason")));
                    fputs("</li>\n", s->warn);
                    s->n_warn++;
                }
            }
            fputs("</ul>\n", out);
        }
        json_decref(t);
    }
}

static void section_provenance(struct report_state *s, FILE *out)
{
    const char *ports[] = {"fields", "continuum", "fit", "contours", "validation"};
    fprintf(out,
            "<h2 id=\"provenance\">Provenance</h2>\n<p>report task <code>%s</code>, granpipe %s"
            "</p>\n<table><tr><th>port</th><th>#</th><th>producer task key</th></tr>\n",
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
            fprintf(out, "<tr><td>%s</td><td>%zu</td><td><code>", ports[p], i);
            gp_html_escape(out, key);
            fputs("</code></td></tr>\n", out);
        }
    fputs("</table>\n", out);
}

static const char page_css[] =
    "body{font-family:system-ui,sans-serif;max-width:1040px;margin:1em auto;padding:0 1em;"
    "color:#222;line-height:1.4}h1{margin-bottom:.2em}h2{border-bottom:1px solid #ccc;"
    "margin-top:1.6em}table{border-collapse:collapse;margin:.6em 0}td,th{border:1px solid #ccc;"
    "padding:2px 8px;text-align:right}th{background:#f2f2f2}td:first-child,th:first-child{"
    "text-align:left}.ok{color:#087a08}.bad{color:#b00;font-weight:bold}figure{margin:1em 0}"
    "figure img{width:100%;max-width:1013px;height:auto;border:1px solid #ddd}figcaption{"
    "font-size:.92em;color:#333}.meta{color:#555}.warnings{background:#fff4e5;border:1px solid"
    " #f0b357;padding:.4em 1em}.nowarn{background:#eef8ee;border:1px solid #9c9;padding:.4em 1em}"
    "code{font-size:.9em}";

static int report_run(void *state)
{
    struct report_state *s = state;
    const struct gp_host_api *api = s->api;
    const char *sd = api->scratch_dir(s->task);
    snprintf(s->dir, sizeof s->dir, "%s", sd ? sd : "/tmp");
    if (mkdir(s->dir, 0700) && errno != EEXIST)
        return api->error(s->task, GP_EIO, "cannot create the scratch directory '%s'", s->dir);
    char *body_buf = NULL;
    size_t body_len = 0;
    FILE *body = open_memstream(&body_buf, &body_len);
    s->warn = open_memstream(&s->warn_buf, &s->warn_len);
    if (!body || !s->warn) {
        if (body) fclose(body);
        free(body_buf);
        return api->error(s->task, GP_ENOMEM, "cannot allocate the report page");
    }
    load_fits(s);
    section_fits(s, body);
    api->progress(s->task, 0.3, "fits");
    section_fields(s, body);
    api->progress(s->task, 0.6, "fields");
    section_contours(s, body);
    section_validation(s, body);
    section_provenance(s, body);
    fclose(body);
    fclose(s->warn);
    s->warn = NULL;
    const char *path = api->output_path(s->task, "report");
    FILE *out = path ? fopen(path, "w") : NULL;
    if (!out) {
        free(body_buf);
        return api->error(s->task, GP_EIO, "cannot create the report '%s'", path);
    }
    char when[64];
    time_t now = time(NULL);
    struct tm tm;
    strftime(when, sizeof when, "%Y-%m-%d %H:%M:%S UTC", gmtime_r(&now, &tm));
    fputs("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<meta "
          "name=\"generator\" content=\"granpipe report\">\n<title>",
          out);
    gp_html_escape(out, s->cfg->title);
    fprintf(out, "</title>\n<style>%s</style></head><body>\n<h1>", page_css);
    gp_html_escape(out, s->cfg->title);
    fprintf(out,
            "</h1>\n<p class=\"meta\">Report made %s by granpipe %s (report task <code>%.12s"
            "</code>) from %zu fit(s), %zu DEM and %zu continuum fields file(s), %zu contours "
            "and %zu validation table(s).</p>\n<!--granpipe:run-->\n",
            when, api->host_version(s->task), api->task_key(s->task), s->n_fits,
            api->input_count(s->task, "fields"), api->input_count(s->task, "continuum"),
            api->input_count(s->task, "contours"), api->input_count(s->task, "validation"));
    if (s->n_warn)
        fprintf(out,
                "<div class=\"warnings\" id=\"warnings\"><b>Warnings</b>\n<ul>\n%s</ul>"
                "</div>\n",
                s->warn_buf);
    else
        fputs("<div class=\"nowarn\" id=\"warnings\">No warnings: every fit is well determined "
              "and every check ran and passed.</div>\n",
              out);
    fwrite(body_buf, 1, body_len, out);
    free(body_buf);
    fputs("</body></html>\n", out);
    if (ferror(out) | (fclose(out) != 0))
        return api->error(s->task, GP_EIO, "cannot write the report '%s'", path);
    api->metric(s->task, "n_figures", s->nfig, "1");
    api->metric(s->task, "n_warnings", (double)s->n_warn, "1");
    api->progress(s->task, 1.0, NULL);
    return GP_OK;
}

static const struct gp_stage_desc report_desc = {
    GP_STAGE_DESC_HEADER,
    .name = "report",
    .version = "2.0.0",
    /* 2: figures as SVG + PNG with data-file names, header with warnings, se error bars */
    .cache_version = 2,
    .build_id = GP_BUILD_ID,
    .flags = 0, /* PNG bytes from cairo are not guaranteed bit-identical across library builds */
    .summary = "one self-contained HTML page with figures (SVG and PNG), tables, warnings and "
               "provenance of a study",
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
