/*
 * report_int.h: private interface of the `report` stage: PLplot figure helpers (report_plot.c)
 * and the base64 embedding of PNG files into the HTML page (report.c).
 */
#ifndef GP_REPORT_INT_H
#define GP_REPORT_INT_H

#include <stddef.h>
#include <stdio.h>

struct report_series {
    const double *x, *y, *err; /* err may be NULL */
    size_t n;
    int points;        /* 1: symbols (with error bars), 0: line */
    int colour;        /* PLplot cmap0 index */
    const char *label; /* legend text (PLplot escapes allowed); NULL or "" = not in the legend */
};

/* A line/point plot to a PNG file with pngcairo; when any series has a label, a legend of the
 * labelled series (at most 14 entries, the last then saying how many more) to the right of the
 * plot. Returns 0 or -1. */
int report_plot_xy(const char *png, const char *title, const char *xlabel, const char *ylabel,
                   const struct report_series *s, size_t ns);

/* A map of f[j*nx + i] over [x0,x1]x[y0,y1] (NaN cells left blank) with polylines overlaid
 * (xs/ys arrays of lengths ln[k]) and points (px, py, np). Returns 0 or -1. */
int report_plot_map(const char *png, const char *title, const double *f, size_t nx, size_t ny,
                    double x0, double x1, double y0, double y1, const double *const *lx,
                    const double *const *ly, const size_t *ln, size_t nl, const double *px,
                    const double *py, size_t np);

/* Write the file at png as <img src="data:image/png;base64,..."> to out. Returns 0 or -1. */
int report_embed_png(FILE *out, const char *png, const char *alt);

#endif /* GP_REPORT_INT_H */
