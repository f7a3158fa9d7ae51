/*
 * report_plot.c: the report stage's figures, drawn with PLplot twice per figure, by the svg
 * device into BASE.svg and by the pngcairo device into BASE.png: line/point plots with error
 * bars, reference lines and a legend (series, reference lines, fitted values), and maps with
 * a colour bar and overlaid polylines and points; plus the base64 encoder that embeds the files
 * as data URIs.
 */
#include "report_int.h"

#include <math.h>
#include <plplot.h>
#include <stdlib.h>
#include <string.h>

#define POINT_CODE  17       /* plpoin code of the data symbols */
#define POINT_GLYPH "#(850)" /* the same glyph as a string, for pllegend */
#define LEGEND_MAX  24       /* legend entries in all */
#define SERIES_MAX  14       /* series entries; past that the last one says how many more */

static const char *const devices[2][2] = {{"svg", "svg"}, {"pngcairo", "png"}};

static void start(const char *base, int d)
{
    char path[1024];
    snprintf(path, sizeof path, "%s.%s", base, devices[d][1]);
    plsdev(devices[d][0]);
    plsfnam(path);
    plsetopt("geometry", "760x500");
    plscolbg(255, 255, 255);
    plinit();
    plscol0(15, 0, 0, 0); /* black on white */
    plcol0(15);
    pllsty(1);
}

static void range(const struct report_axes *ax, const struct report_series *s, size_t ns,
                  double *x0, double *x1, double *y0, double *y1)
{
    /* y covers the values and, unless that more than doubles the range, their error bars
     * (longer bars are clipped at the frame) */
    double e0 = HUGE_VAL, e1 = -HUGE_VAL;
    *x0 = *y0 = HUGE_VAL, *x1 = *y1 = -HUGE_VAL;
    for (size_t k = 0; k < ns; k++)
        for (size_t i = 0; i < s[k].n; i++) {
            double e = s[k].err && isfinite(s[k].err[i]) ? s[k].err[i] : 0;
            if (!isfinite(s[k].x[i]) || !isfinite(s[k].y[i])) continue;
            *x0 = fmin(*x0, s[k].x[i]), *x1 = fmax(*x1, s[k].x[i]);
            *y0 = fmin(*y0, s[k].y[i]), *y1 = fmax(*y1, s[k].y[i]);
            e0 = fmin(e0, s[k].y[i] - e), e1 = fmax(e1, s[k].y[i] + e);
        }
    if (e1 - e0 <= 2 * (*y1 - *y0))
        *y0 = e0, *y1 = e1;
    else {
        double m = 0.15 * (*y1 - *y0);
        *y0 -= m, *y1 += m;
    }
    if (isfinite(ax->vline)) *x0 = fmin(*x0, ax->vline), *x1 = fmax(*x1, ax->vline);
    if (isfinite(ax->hline)) *y0 = fmin(*y0, ax->hline), *y1 = fmax(*y1, ax->hline);
    if (!(*x1 > *x0)) *x0 -= 0.5, *x1 += 0.5;
    if (!(*y1 > *y0)) *y0 -= 0.5, *y1 += 0.5;
    double dy = 0.06 * (*y1 - *y0);
    *y0 -= dy, *y1 += dy;
    if (isfinite(ax->x0)) *x0 = ax->x0;
    if (isfinite(ax->x1)) *x1 = ax->x1;
    if (isfinite(ax->y0)) *y0 = ax->y0;
    if (isfinite(ax->y1)) *y1 = ax->y1;
}

struct legend_rows {
    PLINT opt[LEGEND_MAX], tcol[LEGEND_MAX], lcol[LEGEND_MAX], lsty[LEGEND_MAX];
    PLINT scol[LEGEND_MAX], snum[LEGEND_MAX];
    PLFLT lwid[LEGEND_MAX], sscl[LEGEND_MAX];
    const char *text[LEGEND_MAX], *sym[LEGEND_MAX];
    size_t n, maxlen;
    char more[48];
};

static void row(struct legend_rows *L, int opt, int colour, int lsty, const char *text)
{
    if (L->n >= LEGEND_MAX) return;
    size_t m = L->n++;
    L->opt[m] = opt, L->tcol[m] = 15, L->lcol[m] = L->scol[m] = colour, L->lsty[m] = lsty;
    L->lwid[m] = 1.0, L->sscl[m] = 1.0, L->snum[m] = 3, L->sym[m] = POINT_GLYPH;
    L->text[m] = text;
    if (strlen(text) > L->maxlen) L->maxlen = strlen(text);
}

static void legend_rows(const struct report_axes *ax, const struct report_series *s, size_t ns,
                        struct legend_rows *L)
{
    memset(L, 0, sizeof *L);
    size_t total = 0, shown = 0;
    for (size_t k = 0; k < ns; k++) total += s[k].label && s[k].label[0];
    for (size_t k = 0; k < ns; k++) {
        if (!s[k].label || !s[k].label[0]) continue;
        if (shown == SERIES_MAX - 1 && total > SERIES_MAX) {
            snprintf(L->more, sizeof L->more, "and %zu more", total - shown);
            row(L, PL_LEGEND_NONE, 15, 1, L->more);
            break;
        }
        row(L, s[k].style == REPORT_POINTS ? PL_LEGEND_SYMBOL : PL_LEGEND_LINE, s[k].colour,
            s[k].style == REPORT_DASHED ? 2 : 1, s[k].label);
        shown++;
    }
    if (isfinite(ax->vline) && ax->vline_label) row(L, PL_LEGEND_LINE, 15, 2, ax->vline_label);
    if (isfinite(ax->hline) && ax->hline_label) row(L, PL_LEGEND_LINE, 15, 3, ax->hline_label);
    for (size_t k = 0; ax->notes && ax->notes[k]; k++) row(L, PL_LEGEND_NONE, 15, 1, ax->notes[k]);
}

static void legend(struct legend_rows *L)
{
    PLFLT w, h;
    plcol0(15);
    pllsty(1);
    pllegend(&w, &h, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX,
             PL_POSITION_OUTSIDE | PL_POSITION_RIGHT, 0.02, 0.0, 0.06, 0, 15, 1, 0, 0, (PLINT)L->n,
             L->opt, 0.8, 0.75, 2.0, 0.0, L->tcol, L->text, NULL, NULL, NULL, NULL, L->lcol,
             L->lsty, L->lwid, L->scol, L->sscl, L->snum, L->sym);
}

/* Draw the finite points of one series; a line breaks at missing points. */
static int draw_series(const struct report_series *s)
{
    PLFLT *x = malloc((s->n + 1) * sizeof *x), *y = malloc((s->n + 1) * sizeof *y);
    PLFLT *lo = malloc((s->n + 1) * sizeof *lo), *hi = malloc((s->n + 1) * sizeof *hi);
    if (!x || !y || !lo || !hi) {
        free(x), free(y), free(lo), free(hi);
        return -1;
    }
    plcol0(s->colour);
    pllsty(s->style == REPORT_DASHED ? 2 : 1);
    size_t m = 0;
    for (size_t i = 0; i <= s->n; i++) {
        int ok = i < s->n && isfinite(s->x[i]) && isfinite(s->y[i]);
        if (ok) {
            double e = s->err && isfinite(s->err[i]) ? s->err[i] : 0;
            x[m] = s->x[i], y[m] = s->y[i], lo[m] = y[m] - e, hi[m] = y[m] + e, m++;
            continue;
        }
        if (s->style != REPORT_POINTS && m > 1) plline((PLINT)m, x, y);
        if (s->style != REPORT_POINTS) m = 0;
    }
    if (s->style == REPORT_POINTS && m) {
        if (s->err) plerry((PLINT)m, x, lo, hi);
        plpoin((PLINT)m, x, y, POINT_CODE);
    }
    pllsty(1);
    free(x), free(y), free(lo), free(hi);
    return 0;
}

int report_plot_xy(const char *base, const struct report_axes *ax, const struct report_series *s,
                   size_t ns)
{
    double x0, x1, y0, y1;
    struct legend_rows L;
    range(ax, s, ns, &x0, &x1, &y0, &y1);
    legend_rows(ax, s, ns, &L);
    for (int d = 0; d < 2; d++) {
        start(base, d);
        PLFLT vx0, vx1, vy0, vy1;
        pladv(0);
        plvsta();
        plgvpd(&vx0, &vx1, &vy0, &vy1);
        if (L.n) /* leave the right part for the legend */
            vx1 = vx0 + (vx1 - vx0) * (L.maxlen > 26 ? 0.56 : 0.66);
        plvpor(vx0, vx1, vy0, vy1);
        plwind(x0, x1, y0, y1);
        plbox("bcnst", 0.0, 0, "bcnstv", 0.0, 0);
        pllab(ax->xlabel, ax->ylabel, ax->title);
        int rc = 0;
        if (isfinite(ax->hline)) {
            PLFLT hx[2] = {x0, x1}, hy[2] = {ax->hline, ax->hline};
            plcol0(15), pllsty(3), plline(2, hx, hy), pllsty(1);
        }
        if (isfinite(ax->vline)) {
            PLFLT vx[2] = {ax->vline, ax->vline}, vy[2] = {y0, y1};
            plcol0(15), pllsty(2), plline(2, vx, vy), pllsty(1);
        }
        for (size_t k = 0; k < ns && !rc; k++) rc = draw_series(&s[k]);
        if (L.n && !rc) legend(&L);
        plcol0(15);
        plend();
        if (rc) return -1;
    }
    return 0;
}

static void colour_bar(double fmn, double fmx, const char *fname)
{
    PLFLT w, h, vals[2] = {fmn, fmx};
    const PLFLT *values[1] = {vals};
    PLINT n_values[1] = {2}, label_opts[1] = {PL_COLORBAR_LABEL_RIGHT}, sub_ticks[1] = {0};
    PLFLT ticks[1] = {0.0};
    const char *labels[1] = {fname}, *axis_opts[1] = {"bcvtm"};
    plcol0(15);
    plcolorbar(&w, &h, PL_COLORBAR_GRADIENT, PL_POSITION_RIGHT | PL_POSITION_OUTSIDE, 0.03, 0.22,
               0.03, 0.5, 0, 15, 1, 0.0, 0.0, 15, 1.0, 1, label_opts, labels, 1, axis_opts, ticks,
               sub_ticks, n_values, values);
}

int report_plot_map(const char *base, const char *title, const char *fname, const double *f,
                    size_t nx, size_t ny, double x0, double x1, double y0, double y1,
                    const struct report_polyline *lines, size_t nl, const char *line_name,
                    const char *dashed_name, const double *px, const double *py, size_t np)
{
    double fmn = HUGE_VAL, fmx = -HUGE_VAL;
    for (size_t k = 0; k < nx * ny; k++)
        if (isfinite(f[k])) fmn = fmin(fmn, f[k]), fmx = fmax(fmx, f[k]);
    if (!(fmx > fmn)) fmx = fmn + 1;
    int has_line = 0, has_dash = 0;
    for (size_t k = 0; k < nl; k++) {
        if (lines[k].n < 2) continue;
        has_line |= lines[k].style == REPORT_LINE, has_dash |= lines[k].style == REPORT_DASHED;
    }
    struct legend_rows L;
    struct report_axes none = {.vline = NAN, .hline = NAN};
    legend_rows(&none, NULL, 0, &L);
    if (has_line && line_name) row(&L, PL_LEGEND_LINE, 15, 1, line_name);
    if (has_dash && dashed_name) row(&L, PL_LEGEND_LINE, 15, 2, dashed_name);
    if (np) row(&L, PL_LEGEND_SYMBOL, 15, 1, "fitted (R#dd#u, R#d#gr#u)");
    if (np) L.sym[L.n - 1] = "#(225)"; /* the cross of plpoin code 5 */
    double hx = (x1 - x0) / (double)(nx - 1), hy = (y1 - y0) / (double)(ny - 1);
    for (int d = 0; d < 2; d++) {
        start(base, d);
        PLFLT pos[3] = {0, 0.5, 1}, r[3] = {0.23, 1.0, 0.84}, g[3] = {0.45, 0.97, 0.19},
              b[3] = {0.80, 0.75, 0.15};
        plscmap1l(1, 3, pos, r, g, b, NULL); /* blue - pale yellow - red */
        PLFLT vx0, vx1, vy0, vy1;
        pladv(0);
        plvsta();
        plgvpd(&vx0, &vx1, &vy0, &vy1);
        plvpor(vx0, vx0 + (vx1 - vx0) * 0.62, vy0, vy1);
        plwind(x0 - hx / 2, x1 + hx / 2, y0 - hy / 2, y1 + hy / 2);
        for (size_t j = 0; j < ny; j++)
            for (size_t i = 0; i < nx; i++) {
                double v = f[j * nx + i];
                if (!isfinite(v)) continue;
                double cx = x0 + i * hx, cy = y0 + j * hy;
                PLFLT xs[4] = {cx - hx / 2, cx + hx / 2, cx + hx / 2, cx - hx / 2};
                PLFLT ys[4] = {cy - hy / 2, cy - hy / 2, cy + hy / 2, cy + hy / 2};
                plcol1((v - fmn) / (fmx - fmn));
                plfill(4, xs, ys);
            }
        plcol0(15);
        plbox("bcnst", 0.0, 0, "bcnstv", 0.0, 0);
        pllab("size ratio R#dd#u = d#dl#u/d#ds#u (dimensionless)",
              "density ratio R#d#gr#u = #gr#dl#u/#gr#ds#u (dimensionless)", title);
        for (size_t k = 0; k < nl; k++) {
            if (lines[k].n < 2) continue;
            PLFLT *x = malloc(lines[k].n * sizeof *x), *y = malloc(lines[k].n * sizeof *y);
            if (x && y) {
                for (size_t i = 0; i < lines[k].n; i++) x[i] = lines[k].x[i], y[i] = lines[k].y[i];
                pllsty(lines[k].style == REPORT_DASHED ? 2 : 1);
                plwidth(lines[k].style == REPORT_DASHED ? 2.0 : 1.0);
                plline((PLINT)lines[k].n, x, y);
                plwidth(1.0);
                pllsty(1);
                if (lines[k].label) {
                    size_t h = lines[k].n / 2;
                    plschr(0, 0.7);
                    plptex(x[h], y[h], 0, 0, 0.5, lines[k].label);
                    plschr(0, 1.0);
                }
            }
            free(x), free(y);
        }
        if (np) {
            PLFLT *x = malloc(np * sizeof *x), *y = malloc(np * sizeof *y);
            if (x && y) {
                for (size_t i = 0; i < np; i++) x[i] = px[i], y[i] = py[i];
                plpoin((PLINT)np, x, y, 5);
            }
            free(x), free(y);
        }
        colour_bar(fmn, fmx, fname);
        if (L.n) {
            PLFLT w, h;
            plcol0(15);
            pllegend(&w, &h, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX,
                     PL_POSITION_OUTSIDE | PL_POSITION_RIGHT, 0.02, -0.36, 0.06, 0, 15, 1, 0, 0,
                     (PLINT)L.n, L.opt, 0.8, 0.75, 2.0, 0.0, L.tcol, L.text, NULL, NULL, NULL, NULL,
                     L.lcol, L.lsty, L.lwid, L.scol, L.sscl, L.snum, L.sym);
        }
        plend();
    }
    return 0;
}

int report_base64_file(FILE *out, const char *path)
{
    static const char b64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    FILE *f = fopen(path, "rb");
    if (!f) return -1;
    unsigned char in[3];
    size_t n;
    while ((n = fread(in, 1, 3, f)) > 0) {
        unsigned v =
            (unsigned)in[0] << 16 | (n > 1 ? (unsigned)in[1] << 8 : 0) | (n > 2 ? in[2] : 0);
        fputc(b64[(v >> 18) & 63], out);
        fputc(b64[(v >> 12) & 63], out);
        fputc(n > 1 ? b64[(v >> 6) & 63] : '=', out);
        fputc(n > 2 ? b64[v & 63] : '=', out);
        if (n < 3) break;
    }
    int bad = ferror(f);
    fclose(f);
    return bad ? -1 : 0;
}
