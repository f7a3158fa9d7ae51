/*
 * contours_iso.c: marching squares with segment joining into polylines. Hand-written: GSL has no
 * contouring. Segments end on grid edges, so joining uses the edge index as the key: every edge
 * is shared by at most two cells and each cell puts at most one segment end on a given edge.
 */
#include "contours_core.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void gp_contours_polylines_release(struct gp_contours_polylines *pl)
{
    if (!pl) return;
    for (size_t k = 0; k < pl->n; k++) {
        free(pl->lines[k].x);
        free(pl->lines[k].y);
    }
    free(pl->lines);
    memset(pl, 0, sizeof *pl);
}

/* edges of a cell: 0 bottom, 1 right, 2 top, 3 left; pairs per case (-1 terminated) */
static const signed char ms_table[16][5] = {
    {-1, -1, -1, -1, -1}, {3, 0, -1, -1, -1}, {0, 1, -1, -1, -1}, {3, 1, -1, -1, -1},
    {1, 2, -1, -1, -1},   {3, 0, 1, 2, -1},   {0, 2, -1, -1, -1}, {3, 2, -1, -1, -1},
    {2, 3, -1, -1, -1},   {0, 2, -1, -1, -1}, {0, 1, 2, 3, -1},   {1, 2, -1, -1, -1},
    {1, 3, -1, -1, -1},   {0, 1, -1, -1, -1}, {3, 0, -1, -1, -1}, {-1, -1, -1, -1, -1}};

int gp_contours_isolines(const double *f, size_t nx, size_t ny, double x0, double x1, double y0,
                         double y1, double level, struct gp_contours_polylines *out)
{
    if (!f || !out || nx < 2 || ny < 2 || !isfinite(level) || !(x1 > x0) || !(y1 > y0))
        return GP_CONTOURS_EINVAL;
    memset(out, 0, sizeof *out);
    const size_t NH = (nx - 1) * ny, NE = NH + nx * (ny - 1), NC = (nx - 1) * (ny - 1);
    const double hx = (x1 - x0) / (double)(nx - 1), hy = (y1 - y0) / (double)(ny - 1);
    size_t *seg = malloc(4 * NC * sizeof *seg); /* edge pairs, up to 2 per cell */
    size_t *adj = malloc(2 * NE * sizeof *adj); /* segment ids per edge */
    unsigned char *used = NULL;
    double *ex = malloc(2 * NE * sizeof *ex); /* crossing point per edge */
    int st = GP_CONTOURS_OK;
    if (!seg || !adj || !ex) {
        st = GP_CONTOURS_ENOMEM;
        goto done;
    }
    const size_t NONE = (size_t)-1;
    for (size_t e = 0; e < 2 * NE; e++) adj[e] = NONE;
    size_t ns = 0;
    for (size_t j = 0; j + 1 < ny; j++)
        for (size_t i = 0; i + 1 < nx; i++) {
            double v[4] = {f[j * nx + i], f[j * nx + i + 1], f[(j + 1) * nx + i + 1],
                           f[(j + 1) * nx + i]}; /* bl, br, tr, tl */
            if (!isfinite(v[0]) || !isfinite(v[1]) || !isfinite(v[2]) || !isfinite(v[3])) continue;
            int cs = (v[0] >= level) | (v[1] >= level) << 1 | (v[2] >= level) << 2 |
                     (v[3] >= level) << 3;
            const signed char *t = ms_table[cs];
            signed char sad[4];
            if (cs == 5 || cs == 10) {
                int centre = 0.25 * (v[0] + v[1] + v[2] + v[3]) >= level;
                /* case 5 (bl, tr above): centre above joins them, cutting off br and tl */
                int cut_br_tl = (cs == 5) == centre;
                if (cut_br_tl)
                    sad[0] = 0, sad[1] = 1, sad[2] = 2, sad[3] = 3;
                else
                    sad[0] = 3, sad[1] = 0, sad[2] = 1, sad[3] = 2;
                t = sad;
            }
            size_t eid[4] = {j * (nx - 1) + i, NH + j * nx + i + 1, (j + 1) * (nx - 1) + i,
                             NH + j * nx + i};
            /* endpoints of each edge as (vertex value a, value b, position a, direction) */
            for (int s = 0; s < 4 && (s < 2 || (cs == 5 || cs == 10)); s += 2) {
                if (t[s] < 0) break;
                for (int end = 0; end < 2; end++) {
                    int e = t[s + end];
                    size_t id = eid[e];
                    double fa, fb, xa, ya, dx, dy;
                    switch (e) {
                    case 0:
                        fa = v[0], fb = v[1], xa = i * hx, ya = j * hy, dx = hx, dy = 0;
                        break;
                    case 1:
                        fa = v[1], fb = v[2], xa = (i + 1) * hx, ya = j * hy, dx = 0, dy = hy;
                        break;
                    case 2:
                        fa = v[3], fb = v[2], xa = i * hx, ya = (j + 1) * hy, dx = hx, dy = 0;
                        break;
                    default:
                        fa = v[0], fb = v[3], xa = i * hx, ya = j * hy, dx = 0, dy = hy;
                        break;
                    }
                    double tt = fb != fa ? (level - fa) / (fb - fa) : 0.5;
                    ex[2 * id] = x0 + xa + tt * dx;
                    ex[2 * id + 1] = y0 + ya + tt * dy;
                    seg[2 * ns + end] = id;
                    if (adj[2 * id] == NONE)
                        adj[2 * id] = ns;
                    else
                        adj[2 * id + 1] = ns;
                }
                ns++;
            }
        }
    used = calloc(ns ? ns : 1, 1);
    size_t *chain = malloc((ns + 2) * sizeof *chain); /* edge ids along a polyline */
    if (!used || !chain) {
        free(chain);
        st = GP_CONTOURS_ENOMEM;
        goto done;
    }
    size_t cap = 0;
    for (size_t s0 = 0; s0 < ns; s0++) {
        if (used[s0]) continue;
        /* walk backwards from s0's first end to find the start (or detect a loop) */
        size_t s = s0, e = seg[2 * s0];
        for (;;) {
            size_t o = adj[2 * e] == s ? adj[2 * e + 1] : adj[2 * e];
            if (o == NONE || o == s0) break;
            e = seg[2 * o] == e ? seg[2 * o + 1] : seg[2 * o];
            s = o;
        }
        /* now walk forward from segment s starting at edge e */
        size_t len = 0, cur = s, ce = e;
        int closed = 0;
        chain[len++] = ce;
        while (cur != NONE && !used[cur]) {
            used[cur] = 1;
            ce = seg[2 * cur] == ce ? seg[2 * cur + 1] : seg[2 * cur];
            chain[len++] = ce;
            size_t o = adj[2 * ce] == cur ? adj[2 * ce + 1] : adj[2 * ce];
            if (o != NONE && used[o]) closed = 1;
            cur = o;
        }
        if (closed && len > 1 && chain[len - 1] == chain[0]) len--;
        if (out->n == cap) {
            cap = cap ? 2 * cap : 8;
            struct gp_contours_polyline *nl = realloc(out->lines, cap * sizeof *nl);
            if (!nl) {
                st = GP_CONTOURS_ENOMEM;
                break;
            }
            out->lines = nl;
        }
        struct gp_contours_polyline *pl = &out->lines[out->n];
        pl->n = len;
        pl->closed = closed;
        pl->x = malloc(len * sizeof(double));
        pl->y = malloc(len * sizeof(double));
        out->n++;
        if (!pl->x || !pl->y) {
            st = GP_CONTOURS_ENOMEM;
            break;
        }
        for (size_t k = 0; k < len; k++)
            pl->x[k] = ex[2 * chain[k]], pl->y[k] = ex[2 * chain[k] + 1];
    }
    free(chain);
done:
    free(used);
    free(ex);
    free(adj);
    free(seg);
    if (st) gp_contours_polylines_release(out);
    return st;
}
