/*
 * report_plot.c: the report stage's figures, drawn with PLplot's pngcairo driver into PNG files
 * in the task's scratch directory (line/point plots with a legend of the labelled series, maps),
 * and their base64 embedding as data URIs.
 */
#include "report_int.h"

#include <math.h>
#include <plplot.h>
#include <stdlib.h>
#include <string.h>

static void range(const struct report_series *s, size_t ns, double *x0, double *x1, double *y0,
                  double *y1)
{
    *x0 = *y0 = HUGE_VAL, *x1 = *y1 = -HUGE_VAL;
    for (size_t k = 0; k < ns; k++)
        for (size_t i = 0; i < s[k].n; i++) {
            double e = s[k].err && isfinite(s[k].err[i]) ? s[k].err[i] : 0;
            if (!isfinite(s[k].x[i]) || !isfinite(s[k].y[i])) continue;
            *x0 = fmin(*x0, s[k].x[i]), *x1 = fmax(*x1, s[k].x[i]);
            *y0 = fmin(*y0, s[k].y[i] - e), *y1 = fmax(*y1, s[k].y[i] + e);
        }
    if (!(*x1 > *x0)) *x0 -= 0.5, *x1 += 0.5;
    if (!(*y1 > *y0)) *y0 -= 0.5, *y1 += 0.5;
    double dy = 0.05 * (*y1 - *y0);
    *y0 -= dy, *y1 += dy;
}

static void start(const char *png)
{
    plsdev("pngcairo");
    plsfnam(png);
    plsetopt("geometry", "720x480");
    plscolbg(255, 255, 255);
    plinit();
    plcol0(15); /* black on white after the background swap below */
    plscol0(15, 0, 0, 0);
    plcol0(15);
}

#define POINT_CODE  17       /* plpoin code of the data symbols */
#define POINT_GLYPH "#(850)" /* the same glyph as a string, for pllegend */
#define LEGEND_MAX  14       /* legend entries; past that the last one says how many more */

static size_t labelled(const struct report_series *s, size_t ns, size_t *maxlen)
{
    size_t n = 0;
    *maxlen = 0;
    for (size_t k = 0; k < ns; k++)
        if (s[k].label && s[k].label[0]) {
            n++;
            if (strlen(s[k].label) > *maxlen) *maxlen = strlen(s[k].label);
        }
    return n;
}

/* The legend of the labelled series, outside the (narrowed) viewport on the right: a row of
 * symbols for point series, a line segment for line series, in the series' colours. */
static void legend(const struct report_series *s, size_t ns, size_t total)
{
    PLINT opt[LEGEND_MAX] = {0}, tcol[LEGEND_MAX] = {0}, lcol[LEGEND_MAX] = {0};
    PLINT lsty[LEGEND_MAX] = {0}, scol[LEGEND_MAX] = {0}, snum[LEGEND_MAX] = {0};
    PLFLT lwid[LEGEND_MAX] = {0}, sscl[LEGEND_MAX] = {0};
    const char *text[LEGEND_MAX] = {0}, *sym[LEGEND_MAX] = {0};
    char more[48];
    size_t m = 0;
    for (size_t k = 0; k < ns && m < LEGEND_MAX; k++) {
        if (!s[k].label || !s[k].label[0]) continue;
        tcol[m] = 15, lsty[m] = 1, lwid[m] = 1.0, sscl[m] = 1.0, snum[m] = 3, sym[m] = POINT_GLYPH;
        if (m == LEGEND_MAX - 1 && total > LEGEND_MAX) {
            snprintf(more, sizeof more, "and %zu more", total - m);
            opt[m] = PL_LEGEND_NONE, text[m] = more, lcol[m] = scol[m] = 15;
        } else {
            opt[m] = s[k].points ? PL_LEGEND_SYMBOL : PL_LEGEND_LINE;
            text[m] = s[k].label, lcol[m] = scol[m] = s[k].colour;
        }
        m++;
    }
    PLFLT w, h;
    plcol0(15);
    pllegend(&w, &h, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX,
             PL_POSITION_OUTSIDE | PL_POSITION_RIGHT, 0.02, 0.0, 0.06, 0, 15, 1, 0, 0, (PLINT)m,
             opt, 0.8, 0.8, 2.0, 0.0, tcol, text, NULL, NULL, NULL, NULL, lcol, lsty, lwid, scol,
             sscl, snum, sym);
}

int report_plot_xy(const char *png, const char *title, const char *xlabel, const char *ylabel,
                   const struct report_series *s, size_t ns)
{
    double x0, x1, y0, y1;
    size_t maxlen, nlab = labelled(s, ns, &maxlen);
    range(s, ns, &x0, &x1, &y0, &y1);
    start(png);
    if (nlab) { /* the standard viewport narrowed to leave the right part for the legend */
        PLFLT vx0, vx1, vy0, vy1;
        pladv(0);
        plvsta();
        plgvpd(&vx0, &vx1, &vy0, &vy1);
        plvpor(vx0, vx0 + (vx1 - vx0) * (maxlen > 26 ? 0.62 : 0.74), vy0, vy1);
        plwind(x0, x1, y0, y1);
        plbox("bcnst", 0.0, 0, "bcnstv", 0.0, 0);
    } else {
        plenv(x0, x1, y0, y1, 0, 0);
    }
    pllab(xlabel, ylabel, title);
    for (size_t k = 0; k < ns; k++) {
        PLFLT *x = malloc((s[k].n + 1) * sizeof *x), *y = malloc((s[k].n + 1) * sizeof *y);
        PLFLT *lo = malloc((s[k].n + 1) * sizeof *lo), *hi = malloc((s[k].n + 1) * sizeof *hi);
        if (!x || !y || !lo || !hi) {
            free(x), free(y), free(lo), free(hi);
            plend();
            return -1;
        }
        size_t m = 0;
        for (size_t i = 0; i < s[k].n; i++) {
            if (!isfinite(s[k].x[i]) || !isfinite(s[k].y[i])) continue;
            double e = s[k].err && isfinite(s[k].err[i]) ? s[k].err[i] : 0;
            x[m] = s[k].x[i], y[m] = s[k].y[i], lo[m] = y[m] - e, hi[m] = y[m] + e, m++;
        }
        plcol0(s[k].colour);
        if (s[k].points) {
            plpoin((PLINT)m, x, y, POINT_CODE);
            if (s[k].err) plerry((PLINT)m, x, lo, hi);
        } else {
            plline((PLINT)m, x, y);
        }
        free(x), free(y), free(lo), free(hi);
    }
    if (nlab) legend(s, ns, nlab);
    plcol0(15);
    plend();
    return 0;
}

int report_plot_map(const char *png, const char *title, const double *f, size_t nx, size_t ny,
                    double x0, double x1, double y0, double y1, const double *const *lx,
                    const double *const *ly, const size_t *ln, size_t nl, const double *px,
                    const double *py, size_t np)
{
    double fmn = HUGE_VAL, fmx = -HUGE_VAL;
    for (size_t k = 0; k < nx * ny; k++)
        if (isfinite(f[k])) fmn = fmin(fmn, f[k]), fmx = fmax(fmx, f[k]);
    if (!(fmx > fmn)) fmx = fmn + 1;
    start(png);
    plenv(x0, x1, y0, y1, 0, 0);
    pllab("R#dd#u", "R#d#gr#u", title);
    double hx = (x1 - x0) / (double)(nx - 1), hy = (y1 - y0) / (double)(ny - 1);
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
    for (size_t k = 0; k < nl; k++) {
        PLFLT *x = malloc((ln[k] + 1) * sizeof *x), *y = malloc((ln[k] + 1) * sizeof *y);
        if (x && y) {
            for (size_t i = 0; i < ln[k]; i++) x[i] = lx[k][i], y[i] = ly[k][i];
            plline((PLINT)ln[k], x, y);
        }
        free(x), free(y);
    }
    if (np) {
        PLFLT *x = malloc(np * sizeof *x), *y = malloc(np * sizeof *y);
        if (x && y) {
            for (size_t i = 0; i < np; i++) x[i] = px[i], y[i] = py[i];
            plcol0(1);
            plpoin((PLINT)np, x, y, 4);
        }
        free(x), free(y);
    }
    char note[96];
    snprintf(note, sizeof note, "colour: %.3g (blue) .. %.3g (red)", fmn, fmx);
    plcol0(15);
    plmtex("b", 5.0, 0.5, 0.5, note);
    plend();
    return 0;
}

int report_embed_png(FILE *out, const char *png, const char *alt)
{
    static const char b64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    FILE *f = fopen(png, "rb");
    if (!f) return -1;
    fprintf(out, "<img alt=\"%s\" src=\"data:image/png;base64,", alt);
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
    fclose(f);
    fputs("\">\n", out);
    return 0;
}
