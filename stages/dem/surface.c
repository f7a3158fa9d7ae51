/*
 * surface.c: the heap's free surface over time (docs/formats.md /observables/free_surface).
 * Stations are columns of width dx over 0 <= x <= W; a column's height is the 3rd-highest
 * particle centre in it (robust to a few bouncing particles). The repose angle and intercept
 * come from a least-squares line z = a + b x through the stations with W_f + margin <= x <=
 * W - margin: angle = atan(-b) (> 0: the surface falls towards +x), intercept = a + b W_f.
 */
#include "dem_stage_int.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define KTOP 3

int dem_surface_init(struct dem_surface_hist *h, double W, double dx)
{
    memset(h, 0, sizeof *h);
    size_t k = (size_t)ceil(W / dx);
    if (k < 4) k = 4;
    h->k = k;
    h->x = malloc(k * sizeof *h->x);
    if (!h->x) return -1;
    for (size_t i = 0; i < k; i++) h->x[i] = (i + 0.5) * W / (double)k;
    return 0;
}

void dem_surface_free(struct dem_surface_hist *h)
{
    free(h->x);
    free(h->time);
    free(h->height);
    free(h->angle);
    free(h->icpt);
    memset(h, 0, sizeof *h);
}

static int surface_grow(struct dem_surface_hist *h, size_t n)
{
    if (n <= h->cap) return 0;
    size_t cap = h->cap ? 2 * h->cap : 256;
    while (cap < n) cap *= 2;
    double *t = realloc(h->time, cap * sizeof *t);
    if (t) h->time = t;
    double *a = realloc(h->angle, cap * sizeof *a);
    if (a) h->angle = a;
    double *c = realloc(h->icpt, cap * sizeof *c);
    if (c) h->icpt = c;
    double *z = realloc(h->height, cap * h->k * sizeof *z);
    if (z) h->height = z;
    if (!t || !a || !c || !z) return -1;
    h->cap = cap;
    return 0;
}

int dem_surface_sample(struct dem_surface_hist *h, const struct gp_dem *sim, double time, double W,
                       double W_f, double margin)
{
    if (surface_grow(h, h->n + 1)) return -1;
    size_t k = h->k;
    double *top = malloc(k * KTOP * sizeof *top);
    if (!top) return -1;
    for (size_t i = 0; i < k * KTOP; i++) top[i] = -HUGE_VAL;
    const double *x = gp_dem_positions(sim);
    size_t n = gp_dem_count(sim);
    double dx = W / (double)k;
    for (size_t i = 0; i < n; i++) {
        long c = (long)floor(x[3 * i] / dx);
        if (c < 0 || c >= (long)k) continue;
        double z = x[3 * i + 2], *t = top + (size_t)c * KTOP;
        for (int j = 0; j < KTOP; j++)
            if (z > t[j]) {
                for (int m = KTOP - 1; m > j; m--) t[m] = t[m - 1];
                t[j] = z;
                break;
            }
    }
    double *row = h->height + h->n * k;
    double sx = 0, sz = 0, sxx = 0, sxz = 0;
    int m = 0;
    for (size_t c = 0; c < k; c++) {
        double z = top[c * KTOP + KTOP - 1];
        row[c] = isfinite(z) ? z : NAN;
        double xc = h->x[c];
        if (!isfinite(z) || xc < W_f + margin || xc > W - margin) continue;
        sx += xc, sz += z, sxx += xc * xc, sxz += xc * z, m++;
    }
    free(top);
    double angle = NAN, icpt = NAN;
    if (m >= 3) {
        double b = (m * sxz - sx * sz) / (m * sxx - sx * sx), a = (sz - b * sx) / m;
        angle = atan(-b);
        icpt = a + b * W_f;
    }
    h->time[h->n] = time;
    h->angle[h->n] = angle;
    h->icpt[h->n] = icpt;
    h->n++;
    return 0;
}

int dem_surface_save(const struct dem_surface_hist *h, FILE *f)
{
    uint64_t n = h->n, k = h->k;
    if (fwrite(&n, sizeof n, 1, f) != 1 || fwrite(&k, sizeof k, 1, f) != 1) return -1;
    if (n && (fwrite(h->time, sizeof(double), n, f) != n ||
              fwrite(h->angle, sizeof(double), n, f) != n ||
              fwrite(h->icpt, sizeof(double), n, f) != n ||
              fwrite(h->height, sizeof(double), n * k, f) != n * k))
        return -1;
    return 0;
}

int dem_surface_load(struct dem_surface_hist *h, FILE *f)
{
    uint64_t n, k;
    if (fread(&n, sizeof n, 1, f) != 1 || fread(&k, sizeof k, 1, f) != 1 || k != h->k) return -1;
    h->n = 0;
    if (surface_grow(h, n + 1)) return -1;
    if (n &&
        (fread(h->time, sizeof(double), n, f) != n || fread(h->angle, sizeof(double), n, f) != n ||
         fread(h->icpt, sizeof(double), n, f) != n ||
         fread(h->height, sizeof(double), n * k, f) != n * k))
        return -1;
    h->n = n;
    return 0;
}
