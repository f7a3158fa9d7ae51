/*
 * report_int.h: private interface of the `report` stage: PLplot figure helpers (report_plot.c),
 * each figure drawn twice, as BASE.svg (svg device) and BASE.png (pngcairo device), and the
 * base64 embedding of those files into the HTML page (report.c).
 */
#ifndef GP_REPORT_INT_H
#define GP_REPORT_INT_H

#include <stddef.h>
#include <stdio.h>

enum report_style { REPORT_POINTS = 0, REPORT_LINE = 1, REPORT_DASHED = 2 };

struct report_series {
    const double *x, *y, *err; /* err may be NULL; non-finite points are left out, and a line
                                  breaks where a point is missing */
    size_t n;
    int style;         /* enum report_style; points carry their error bars */
    int colour;        /* PLplot cmap0 index */
    const char *label; /* legend text (PLplot escapes allowed); NULL or "" = not in the legend */
};

/* Axes and decorations of an x-y figure. Ranges: NaN = from the data (with error bars). */
struct report_axes {
    const char *title, *xlabel, *ylabel;
    double x0, x1, y0, y1;
    double vline;            /* NaN = none: a dashed vertical line across the plot at x = vline */
    const char *vline_label; /* its legend text */
    double hline;            /* NaN = none: a dotted horizontal line at y = hline */
    const char *hline_label;
    const char *const *notes; /* NULL-terminated text-only legend lines (fitted values), or NULL */
};

/* A line/point plot written to base.svg and base.png, with a legend of the labelled series,
 * the reference lines and the notes (at most 14 series entries, the last then saying how many
 * more) to the right of the plot. Returns 0 or -1. */
int report_plot_xy(const char *base, const struct report_axes *ax, const struct report_series *s,
                   size_t ns);

struct report_polyline {
    const double *x, *y;
    size_t n;
    int style;         /* REPORT_LINE or REPORT_DASHED */
    const char *label; /* written at the line's middle point (an iso-line level), or NULL */
};

/* A map of f[j*nx + i] over [x0,x1]x[y0,y1] (NaN cells left blank, a colour bar named
 * fname) with polylines overlaid and points (px, py, np) marked; the legend names the three
 * kinds of overlay (line_name for REPORT_LINE, dashed_name for REPORT_DASHED, "fitted points").
 * Written to base.svg and base.png. Returns 0 or -1. */
int report_plot_map(const char *base, const char *title, const char *fname, const double *f,
                    size_t nx, size_t ny, double x0, double x1, double y0, double y1,
                    const struct report_polyline *lines, size_t nl, const char *line_name,
                    const char *dashed_name, const double *px, const double *py, size_t np);

/* Write the file at path base64-encoded to out (no delimiters). Returns 0 or -1. */
int report_base64_file(FILE *out, const char *path);

#endif /* GP_REPORT_INT_H */
