/*
 * cells.c: the cell grid and the neighbour-list rebuild. Cells are ranked in lexicographic
 * order, the outer axis the one whose slabs hold the fewest particles (order_choose) and of the
 * other two the one with fewer cells inner (a periodic outer axis folded, see fold()), so that
 * the cells searched around any cell lie within GP__REACH slabs of it along the outer axis,
 * 2 GP__REACH in the order when folded (so a row's
 * partners are near it in memory, and a split between threads is a plane across that axis, not
 * a staircase as along a Morton curve); at every rebuild particles are wrapped
 * into the periodic box, sorted by cell rank (counting sort, stable) so that neighbours are close
 * in memory, and a half neighbour list (partners j > i within r_i + r_j + skin) is built from the
 * cells within GP__REACH along each axis that lie within the particle's reach, searched as runs of
 * consecutive particles (one run per column along the innermost axis, so that a row's candidates
 * stream and its partners come out ascending).
 * Tangential contact history survives the reordering: the old list is kept, and each new entry
 * finds its pair there through the sort's permutation. Also computes the per-thread work partition
 * used by the step.
 */
#include "engine_int.h"

#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

/* Rank of slab c of n along the outer axis: in order, or folded when the axis is periodic
 * (0, n-1, 1, n-2, ... at ranks 0, 1, 2, 3, ...), so that the slabs across the periodic boundary
 * are neighbours in memory as well and no row's partner lies at the far end of the list (every
 * partner within a bounded distance of its row: the pair pass finds it still in the cache). */
static inline size_t fold(size_t c, size_t n, int periodic)
{
    if (!periodic) return c;
    return c < (n + 1) / 2 ? 2 * c : 2 * (n - 1 - c) + 1;
}

/* The cell order with `outer` as the outer axis and the other two nested by cell count (fewer
 * cells inner, ties: the lower axis): g->ax and the rank of every cell. */
void gp__order_set(struct gp_dem *sim, int outer, int pin)
{
    struct gp__grid *g = &sim->grid;
    g->pinned = pin;
    int a = (outer + 1) % 3, b = (outer + 2) % 3;
    if (g->n[a] > g->n[b] || (g->n[a] == g->n[b] && a > b)) {
        const int t = a;
        a = b;
        b = t;
    }
    const int ax[3] = {a, b, outer};
    for (int q = 0; q < 3; q++) g->ax[q] = ax[q];
    for (int cz = 0; cz < g->n[2]; cz++)
        for (int cy = 0; cy < g->n[1]; cy++)
            for (int cx = 0; cx < g->n[0]; cx++) {
                const size_t c[3] = {(size_t)cx, (size_t)cy, (size_t)cz};
                const size_t lin = c[0] + (size_t)g->n[0] * (c[1] + (size_t)g->n[1] * c[2]);
                const size_t o = fold(c[ax[2]], g->n[ax[2]], sim->p.periodic[ax[2]]);
                g->rank[lin] = (uint32_t)(c[ax[0]] + (size_t)g->n[ax[0]] *
                                                         (c[ax[1]] + (size_t)g->n[ax[1]] * o));
            }
}

/* The outer axis of the cell order, chosen at every rebuild from how many particles each slab
 * (a layer of cells across an axis) holds, summed over the team's threads: the axis whose
 * fullest slab holds the fewest, a periodic one counted twice (folded, a slab's neighbours lie
 * twice as far away in the order, and a cut between threads is two planes). A row's partners
 * lie within GP__REACH slabs of it, so this keeps them close in memory, and a split between threads
 * is a plane across that axis, so it cuts the fewest particles' contacts: their forces and
 * positions cross between cores every step (in a drum whose two cross-section axes have equally
 * many cells, the cut then runs down through the bed, not across its widest chord). The current
 * axis stays unless another's count is a tenth lower (so equal ones do not alternate). The order
 * changes no result (forces are summed exactly and each pair's force is the same seen from either
 * particle; test_threads), so it is not state: a restarted run may start in another order. Lead
 * thread, serial. */
static void order_choose(struct gp_dem *sim)
{
    struct gp__grid *g = &sim->grid;
    if (g->pinned) return;
    const size_t S = g->slab_stride, T = (size_t)omp_get_num_threads(); /* the counting team */
    uint64_t score[3] = {0, 0, 0};
    for (int k = 0, off = 0; k < 3; off += g->n[k], k++) {
        for (int c = 0; c < g->n[k]; c++) {
            uint64_t m = 0;
            for (size_t t = 0; t < T; t++) m += g->slabs[t * S + (size_t)(off + c)];
            score[k] = m > score[k] ? m : score[k];
        }
        score[k] <<= sim->p.periodic[k] ? 1 : 0;
    }
    const int cur = g->ax[2];
    int best = cur;
    for (int k = 0; k < 3; k++)
        if (10 * score[k] < 9 * score[best]) best = k;
    if (best != cur) gp__order_set(sim, best, 0);
}

int gp__grid_setup(struct gp_dem *sim)
{
    struct gp__grid *g = &sim->grid;
    /* half the largest cutoff (the largest particle, size spread included, plus skin): a
     * partner lies within GP__REACH cells */
    double hmin = (gp__dmax(sim) + sim->p.skin) / GP__REACH;
    /* cap the grid at ~2M cells (a large, mostly empty box): grow the cells uniformly */
    for (;;) {
        double c = 1;
        for (int k = 0; k < 3; k++) {
            double nk = floor((sim->p.box_hi[k] - sim->p.box_lo[k]) / hmin);
            c *= nk < 1 ? 1 : nk;
        }
        if (c <= 2e6) break;
        hmin *= 1.1;
    }
    size_t nc = 1;
    for (int k = 0; k < 3; k++) {
        g->len[k] = sim->p.box_hi[k] - sim->p.box_lo[k];
        double nk = floor(g->len[k] / hmin);
        if (nk < 1) nk = 1;
        if (nk > 1 << 20) nk = 1 << 20;
        if (sim->p.periodic[k] && nk < 2 * GP__REACH + 1)
            return gp__error(sim, GP_DEM_EINVAL,
                             "periodic axis %d is shorter than %d cells of %g m", k,
                             2 * GP__REACH + 1, hmin);
        g->n[k] = (int)nk;
        g->h[k] = g->len[k] / nk;
        g->inv_h[k] = 1.0 / g->h[k];
        nc *= (size_t)nk;
    }
    if (nc > (size_t)1 << 28)
        return gp__error(sim, GP_DEM_EINVAL, "cell grid of %zu cells is too large", nc);
    uint32_t *rank = malloc(nc * sizeof *rank);
    uint32_t *start = malloc((nc + 2) * sizeof *start);
    if (!rank || !start) {
        free(rank);
        free(start);
        return gp__error(sim, GP_DEM_ENOMEM, "cannot allocate a grid of %zu cells", nc);
    }
    free(g->rank);
    free(g->start);
    g->rank = rank;
    g->start = start;
    g->ncells = nc;
    /* until the first rebuild counts the slabs: the axis with the most cells outermost (ties:
     * the higher axis) */
    int outer = 2;
    for (int k = 1; k >= 0; k--)
        if (g->n[k] > g->n[outer]) outer = k;
    gp__order_set(sim, outer, 0);
    g->slab_stride = ((size_t)g->n[0] + (size_t)g->n[1] + (size_t)g->n[2] + 15) & ~(size_t)15;
    memset(start, 0, (nc + 2) * sizeof *start);
    for (int c = 0; c < 27; c++) {
        int s[3] = {c % 3 - 1, (c / 3) % 3 - 1, c / 9 - 1};
        for (int k = 0; k < 3; k++) sim->shift[c][k] = sim->p.periodic[k] ? s[k] * g->len[k] : 0.0;
    }
    return GP_DEM_OK;
}

/* Linear cell index of position x (clamped into the grid); cell coordinates in c. */
size_t gp__cell_linear(const struct gp_dem *sim, const double x[3], int c[3])
{
    const struct gp__grid *g = &sim->grid;
    for (int k = 0; k < 3; k++) {
        double u = (x[k] - sim->p.box_lo[k]) * g->inv_h[k];
        int ck = u < 0 ? 0 : (u >= g->n[k] ? g->n[k] - 1 : (int)u);
        c[k] = ck;
    }
    return (size_t)c[0] + (size_t)g->n[0] * ((size_t)c[1] + (size_t)g->n[1] * (size_t)c[2]);
}

static int ensure(struct gp_dem *sim, void **p, size_t elem, size_t n)
{
    void *q = realloc(*p, elem * (n ? n : 1));
    if (!q) return gp__error(sim, GP_DEM_ENOMEM, "cannot grow a neighbour buffer to %zu", n);
    *p = q;
    return GP_DEM_OK;
}

/* Make the current list the old one (the rebuild reads the histories from it) and the other
 * buffer the one to fill. */
static void lists_swap(struct gp_dem *sim)
{
#define GP__SWAP(a, b)                                                                             \
    do {                                                                                           \
        __typeof__(a) t_ = (a);                                                                    \
        (a) = (b);                                                                                 \
        (b) = t_;                                                                                  \
    } while (0)
    GP__SWAP(sim->nb_cap, sim->ob_cap);
    GP__SWAP(sim->nb_start, sim->ob_start);
    GP__SWAP(sim->nb_j, sim->ob_j);
    GP__SWAP(sim->nb_img, sim->ob_img);
    GP__SWAP(sim->nb_hist, sim->ob_hist);
#undef GP__SWAP
}

/* Permute the first `live` elements of the arrays a[0..m) (each of elem[r] bytes per element;
 * together at most GP__PA_MAX_BYTES bytes) by perm, through the scratch buffer. Each thread of the
 * calling team gathers and copies back its own block of elements. */
static void permute_group(struct gp_dem *sim, void *const *a, const size_t *elem, int m,
                          size_t live)
{
    unsigned char *s = (unsigned char *)sim->scratch;
    const uint32_t *perm = sim->perm;
    size_t lo, hi;
    gp__block(live, &lo, &hi);
    size_t off = 0;
    for (int r = 0; r < m; r++) {
        unsigned char *dst = s + off;
        const unsigned char *src = a[r];
        const size_t e = elem[r];
        switch (e) { /* constant sizes: the copies inline */
        case 24:
            for (size_t q = lo; q < hi; q++) memcpy(dst + 24 * q, src + 24 * (size_t)perm[q], 24);
            break;
        case 8:
            for (size_t q = lo; q < hi; q++) memcpy(dst + 8 * q, src + 8 * (size_t)perm[q], 8);
            break;
        case 4:
            for (size_t q = lo; q < hi; q++) memcpy(dst + 4 * q, src + 4 * (size_t)perm[q], 4);
            break;
        case 1:
            for (size_t q = lo; q < hi; q++) dst[q] = src[perm[q]];
            break;
        default:
            for (size_t q = lo; q < hi; q++) memcpy(dst + e * q, src + e * (size_t)perm[q], e);
        }
        off += e * live;
    }
    gp__team_barrier(sim);
    off = 0;
    for (int r = 0; r < m; r++) {
        memcpy((unsigned char *)a[r] + elem[r] * lo, s + off + elem[r] * lo, elem[r] * (hi - lo));
        off += elem[r] * live;
    }
    gp__team_barrier(sim);
}

/* Every per-particle array the sort reorders (GP__PA_SORT; GP__PA_SORT_VV, the stored forces,
 * only for velocity Verlet, which kicks with them: symplectic Euler stores them on a run's last
 * step, after any rebuild of that step, for gp_dem_forces alone) into the sorted order, called by
 * all threads of the team. The arrays go through the scratch buffer in groups of at most
 * GP__PA_MAX_BYTES bytes per particle (first fit in the list's order: fewer barriers), the same
 * groups on every thread. */
static void permute_all(struct gp_dem *sim, size_t live)
{
    struct gp__parray a[GP__PARRAYS_MAX];
    const size_t na = gp__parrays(sim, sim->nwalls, a);
    const unsigned want =
        GP__PA_SORT | (sim->p.integrator == GP_DEM_VELOCITY_VERLET ? GP__PA_SORT_VV : 0);
    void *ga[GP__PARRAYS_MAX][GP__PA_MAX_BYTES];
    size_t ge[GP__PARRAYS_MAX][GP__PA_MAX_BYTES], gsize[GP__PARRAYS_MAX];
    int gm[GP__PARRAYS_MAX], ng = 0;
    for (size_t k = 0; k < na; k++) {
        if (!(a[k].flags & want)) continue;
        int g = 0;
        while (g < ng && gsize[g] + a[k].elem > GP__PA_MAX_BYTES) g++;
        if (g == ng) gsize[ng] = 0, gm[ng++] = 0;
        ga[g][gm[g]] = *a[k].p;
        ge[g][gm[g]++] = a[k].elem;
        gsize[g] += a[k].elem;
    }
    for (int g = 0; g < ng; g++) permute_group(sim, ga[g], ge[g], gm[g], live);
}

/* Cell index c along an axis of n cells: inside, wrapped across a periodic boundary (shift -1 or
 * +1 image), or outside a wall (returns 0). */
static inline int neighbour_cell(int c, int n, int periodic, int *out, int *shift)
{
    *shift = 0;
    if (c >= 0 && c < n) {
        *out = c;
        return 1;
    }
    if (!periodic) return 0;
    *shift = c < 0 ? -1 : 1;
    *out = c - *shift * n;
    return 1;
}

/* Grow thread th's row scratch to hold `more` further entries; nonzero (and tmp_err set) when
 * out of memory. */
static int grow_scratch(struct gp__thread *th, size_t more)
{
    size_t cap = th->tmp_cap ? th->tmp_cap : 4096;
    while (cap < th->tmp_used + more) cap *= 2;
    uint32_t *nj = realloc(th->tmp_j, cap * sizeof *nj);
    if (nj) th->tmp_j = nj;
    uint8_t *ni = realloc(th->tmp_img, cap);
    if (ni) th->tmp_img = ni;
    if (!nj || !ni) {
        th->tmp_err = 1;
        return 1;
    }
    th->tmp_cap = cap;
    return 0;
}

/* The particles to search for the row of particle i: the cells within two of its own along
 * each axis (cells are at least half the largest cutoff wide, gp__grid_setup), inside the box or
 * across a periodic boundary, trimmed to those whose box lies within i's reach (r_i + the largest
 * radius + skin: no partner of i lies beyond it), in rank order; cells whose particles follow each
 * other in memory with the same periodic image are merged into one run (without wrapping, a
 * column of cells along the innermost axis is one run, and a row's partners come out in
 * ascending order). Trimming only leaves out cells with no particle near i, so the row is the
 * same as from the full stencil; it is conservative by a relative 1e-9 against rounding. */
struct stencil {
    int n;
    uint32_t j0[64], j1[64]; /* run k: particles [j0, j1) */
    uint8_t code[64];        /* periodic image code of run k */
};

/* Distance in cells from u (in cell units, inside cell c) to the box of cell c + d. */
static inline double cell_gap(double u, int c, int d)
{
    return d > 0 ? c + d - u : d < 0 ? u - (c + d + 1) : 0.0;
}

/* Append run [j0, j1) with image code to the stencil, merged with the last one when it follows
 * it in memory with the same image. */
static inline void stencil_push(struct stencil *st, uint32_t j0, uint32_t j1, uint8_t code)
{
    if (j0 == j1) return; /* empty cells */
    const int m = st->n;
    if (m && st->j1[m - 1] == j0 && st->code[m - 1] == code) {
        st->j1[m - 1] = j1;
    } else {
        st->j0[m] = j0;
        st->j1[m] = j1;
        st->code[m] = code;
        st->n = m + 1;
    }
}

static void stencil_of_particle(const struct gp_dem *sim, const double x[3], double reach,
                                struct stencil *st)
{
    const struct gp__grid *g = &sim->grid;
    const int *ax = g->ax;
    const int i0 = ax[0], i1 = ax[1], i2 = ax[2];
    int c[3];
    double u[3], R[3];
    int trim = 1;
    for (int k = 0; k < 3; k++) {
        u[k] = (x[k] - sim->p.box_lo[k]) * g->inv_h[k];
        c[k] = u[k] < 0 ? 0 : (u[k] >= g->n[k] ? g->n[k] - 1 : (int)u[k]);
        trim &= u[k] >= c[k] && u[k] <= c[k] + 1; /* outside the box: search it all */
        R[k] = reach * g->inv_h[k] * (1 + 1e-9);
    }
    int lo0 = -GP__REACH, hi0 = GP__REACH;
    if (trim) { /* the innermost axis: the cells [u - R, u + R] covers */
        const int a = (int)floor(u[i0] - R[i0]) - c[i0], b = (int)floor(u[i0] + R[i0]) - c[i0];
        lo0 = a > lo0 ? a : lo0;
        hi0 = b < hi0 ? b : hi0;
    }
    /* the innermost axis's cells c0 + [lo0, hi0]: one range of ranks unless it wraps */
    const int n0 = g->n[i0], p0 = sim->p.periodic[i0];
    int f0 = c[i0] + lo0, l0 = c[i0] + hi0, wraps = 0;
    if (!p0) {
        f0 = f0 < 0 ? 0 : f0;
        l0 = l0 >= n0 ? n0 - 1 : l0;
    } else {
        wraps = f0 < 0 || l0 >= n0;
    }
    st->n = 0;
    for (int d2 = -GP__REACH; d2 <= GP__REACH; d2++) {
        const double e2 = trim ? cell_gap(u[i2], c[i2], d2) / R[i2] : 0.0;
        int c2, s2;
        if (e2 >= 1 || !neighbour_cell(c[i2] + d2, g->n[i2], sim->p.periodic[i2], &c2, &s2))
            continue;
        for (int d1 = -GP__REACH; d1 <= GP__REACH; d1++) {
            const double e1 = trim ? cell_gap(u[i1], c[i1], d1) / R[i1] : 0.0;
            int c1, s1;
            if (e1 * e1 + e2 * e2 >= 1 || /* the column lies beyond i's reach */
                !neighbour_cell(c[i1] + d1, g->n[i1], sim->p.periodic[i1], &c1, &s1))
                continue;
            int cc[3], sh[3];
            cc[i1] = c1, sh[i1] = s1, cc[i2] = c2, sh[i2] = s2;
            for (int k0 = f0; k0 <= l0;) { /* one range, or one per image when it wraps */
                int e = l0, s0 = 0;
                if (wraps) {
                    neighbour_cell(k0, n0, 1, &cc[i0], &s0);
                    e = k0 < 0 ? (l0 < -1 ? l0 : -1) : k0 < n0 ? (l0 < n0 - 1 ? l0 : n0 - 1) : l0;
                } else {
                    cc[i0] = k0;
                }
                sh[i0] = s0;
                const size_t lin =
                    (size_t)cc[0] + (size_t)g->n[0] * ((size_t)cc[1] + (size_t)g->n[1] * cc[2]);
                const uint32_t r = g->rank[lin]; /* consecutive along the innermost axis */
                const uint8_t code = (uint8_t)((sh[0] + 1) + 3 * (sh[1] + 1) + 9 * (sh[2] + 1));
                stencil_push(st, g->start[r], g->start[r + (uint32_t)(e - k0) + 1], code);
                k0 = e + 1;
            }
        }
    }
}

/* Append the neighbour-list row of particle i (partners j > i within r_i + r_j + skin, not both
 * fixed) from the runs of its cell's stencil to the thread's scratch; returns the row length
 * (the scratch grows when full). */
static uint32_t build_row(struct gp_dem *sim, size_t i, const struct stencil *st,
                          struct gp__thread *th)
{
    const double *x = sim->x, *rad = sim->rad, *invm = sim->invm;
    const double skin = sim->p.skin;
    const double xi0 = x[3 * i], xi1 = x[3 * i + 1], xi2 = x[3 * i + 2], ri = rad[i];
    const int fixed_i = invm[i] == 0.0;
    uint32_t cnt = 0;
    for (int r = 0; r < st->n; r++) {
        const uint32_t j1 = st->j1[r];
        const uint32_t j0 = st->j0[r] > i ? st->j0[r] : (uint32_t)i + 1;
        if (j0 >= j1) continue;
        const uint8_t code = st->code[r];
        const double *s = sim->shift[code];
        if (th->tmp_used + (j1 - j0) > th->tmp_cap && grow_scratch(th, j1 - j0)) return cnt;
        /* branch-free append: every candidate is written, the next one overwrites it unless it
         * is near (the near test is unpredictable) */
        uint32_t *tj = th->tmp_j + th->tmp_used;
        uint8_t *tc = th->tmp_img + th->tmp_used;
        uint32_t m = 0;
        for (uint32_t j = j0; j < j1; j++) {
            const double d0 = xi0 - x[3 * j] - s[0], d1 = xi1 - x[3 * j + 1] - s[1],
                         d2 = xi2 - x[3 * j + 2] - s[2];
            const double rc = ri + rad[j] + skin;
            unsigned near = d0 * d0 + d1 * d1 + d2 * d2 < rc * rc;
            if (fixed_i) near &= invm[j] != 0.0; /* two fixed particles never interact */
            tj[m] = j;
            tc[m] = code;
            m += near;
        }
        th->tmp_used += m;
        cnt += m;
    }
    return cnt;
}

/* The rows of particles [a, b) (sorted by cell) into the thread's scratch, their lengths into
 * row_count. */
static void build_rows(struct gp_dem *sim, size_t a, size_t b, struct gp__thread *th)
{
    struct stencil st;
    const double rmax = 0.5 * gp__dmax(sim), skin = sim->p.skin;
    for (size_t i = a; i < b; i++) {
        stencil_of_particle(sim, sim->x + 3 * i, sim->rad[i] + rmax + skin, &st);
        sim->row_count[i] = build_row(sim, i, &st, th);
    }
}

/* Copy thread th's scratch rows [a, b) into the list and carry their tangential history over:
 * the pair (i, j) was, before the sort, the pair (perm[i], perm[j]), listed in the old list's row
 * of the lower of the two (rows are short, and in nearly the same order as the new ones). */
static void place_rows(struct gp_dem *sim, struct gp__thread *th, size_t a, size_t b)
{
    const uint32_t *restrict perm = sim->perm, *restrict os = sim->ob_start,
                             *restrict oj = sim->ob_j;
    const uint8_t *restrict oimg = sim->ob_img;
    const double *restrict ohist = sim->ob_hist;
    size_t q = 0;
    for (size_t i = a; i < b; i++) {
        const uint32_t io = perm[i];
        for (uint32_t k = sim->nb_start[i]; k < sim->nb_start[i + 1]; k++, q++) {
            const uint32_t j = th->tmp_j[q], jo = perm[j];
            const uint32_t lo = io < jo ? io : jo, hi = io < jo ? jo : io;
            uint8_t code = th->tmp_img[q];
            double *h = sim->nb_hist + 3 * (size_t)k;
            h[0] = h[1] = h[2] = 0.0;
            for (uint32_t e = os[lo]; e < os[lo + 1]; e++) {
                if (oj[e] != hi) continue;
                if (oimg[e] & 0x80) { /* a stored history, as seen by the old row's particle */
                    const double sg = io < jo ? 1.0 : -1.0, *o = ohist + 3 * (size_t)e;
                    for (int c = 0; c < 3; c++) h[c] = sg * o[c];
                    if (h[0] != 0.0 || h[1] != 0.0 || h[2] != 0.0) code |= 0x80;
                }
                break;
            }
            sim->nb_i[k] = (uint32_t)i;
            sim->nb_j[k] = j;
            sim->nb_img[k] = code;
        }
    }
}

/* Wrap particle i's periodic coordinates into [lo, hi). */
static inline void wrap(struct gp_dem *sim, size_t i)
{
    for (int k = 0; k < 3; k++) {
        if (!sim->p.periodic[k]) continue;
        const double lo = sim->p.box_lo[k], len = sim->grid.len[k], hi = sim->p.box_hi[k];
        double u = sim->x[3 * i + k];
        if (u < lo || u >= hi) {
            u -= len * floor((u - lo) / len);
            if (u >= hi) u -= len;
            if (u < lo) u = lo;
            sim->x[3 * i + k] = u;
        }
    }
}

/* Stable counting sort of the particles by key (the linear cell index, turned into the cell's
 * rank here; dead particles have key ncells and go last) into perm; grid.start gets each ranked
 * cell's first particle. Returns the live count. */
static size_t sort_by_key(struct gp_dem *sim)
{
    const size_t n = sim->n, nc = sim->grid.ncells;
    const uint32_t *rank = sim->grid.rank;
    uint32_t *start = sim->grid.start, *key = sim->key;
    memset(start, 0, (nc + 2) * sizeof *start);
    for (size_t i = 0; i < n; i++) {
        key[i] = key[i] == nc ? (uint32_t)nc : rank[key[i]];
        start[key[i] + 1]++;
    }
    for (size_t r = 0; r <= nc; r++) start[r + 1] += start[r];
    for (size_t i = 0; i < n; i++) sim->perm[start[key[i]]++] = (uint32_t)i;
    for (size_t r = nc + 1; r > 0; r--) start[r] = start[r - 1];
    start[0] = 0;
    for (size_t i = 0; i < n; i++)
        if (sim->kind[i] == GP__KIND_DEAD) sim->index_of[sim->id[i]] = -1;
    return start[nc];
}

/* Row offsets of the new list from the row counts, and room for it; nonzero when out of memory
 * or past 2^32 entries. */
static int list_offsets(struct gp_dem *sim, size_t live)
{
    int fail = 0;
    for (int u = 0; u < sim->nthreads; u++) fail |= sim->th[u].tmp_err;
    size_t total = 0;
    for (size_t i = 0; i < live; i++) {
        sim->nb_start[i] = (uint32_t)total;
        total += sim->row_count[i];
    }
    sim->nb_start[live] = (uint32_t)total;
    if (fail || total > UINT32_MAX) return 1;
    const size_t cap = total + total / 4 + 1024;
    if (total > sim->nb_cap) {
        if (ensure(sim, (void **)&sim->nb_j, sizeof(uint32_t), cap) ||
            ensure(sim, (void **)&sim->nb_img, 1, cap) ||
            ensure(sim, (void **)&sim->nb_hist, 3 * sizeof(double), cap))
            return 1;
        sim->nb_cap = cap;
    }
    if (total > sim->ni_cap) {
        if (ensure(sim, (void **)&sim->nb_i, sizeof(uint32_t), cap)) return 1;
        sim->ni_cap = cap;
    }
    return 0;
}

/* The rebuild: a serial start (room for the new list, the lists swapped), the team's part and a
 * serial end. In the team's part each thread wraps and keys, permutes, builds rows of, marks
 * walls of and partitions its own block of particles; the sort and the row offsets are serial
 * (the team's lead thread). Rows are independent of each other, so the list does not depend on
 * the thread count. */
int gp__rebuild_begin(struct gp_dem *sim, struct gp__rebuild_ctx *cx)
{
    cx->t0 = omp_get_wtime();
    cx->n = sim->n;
    cx->live = 0;
    cx->fail = 0;
    int rc = gp__ensure_ids(sim, (size_t)sim->next_id + 1);
    if (!rc) rc = gp__ensure_particles(sim, sim->n + 1);
    const size_t slabs = (size_t)sim->nthreads * sim->grid.slab_stride;
    if (!rc && slabs > sim->grid.slabs_cap) {
        rc = ensure(sim, (void **)&sim->grid.slabs, sizeof *sim->grid.slabs, slabs);
        if (!rc) sim->grid.slabs_cap = slabs;
    }
    if (rc) return rc;
    lists_swap(sim);
    return GP_DEM_OK;
}

/* The calling thread's share [lo, hi) of n items, in thread order, in proportion to the pair
 * speed each thread of the team showed (gp__partition; equal shares until every thread has
 * one): the neighbour search is the same kind of work, and a slower core gets less of it. */
static void speed_shares(const struct gp_dem *sim, int integ, double *share);

static void speed_block(const struct gp_dem *sim, size_t n, size_t *lo, size_t *hi)
{
    const int me = omp_get_thread_num(), T = omp_get_num_threads();
    if (T != sim->nthreads) {
        gp__block(n, lo, hi);
        return;
    }
    double share[64], before = 0; /* the same sums, in the same order, on every thread */
    speed_shares(sim, 0, share);
    for (int t = 0; t < me; t++) before += share[t];
    *lo = me == 0 ? 0 : (size_t)((double)n * before);
    *hi = me == T - 1 ? n : (size_t)((double)n * (before + share[me]));
}

void gp__rebuild_team(struct gp_dem *sim, struct gp__thread *th, struct gp__rebuild_ctx *cx)
{
    const struct gp__grid *g = &sim->grid;
    size_t a, b;
    gp__block(cx->n, &a, &b);
    /* keys (linear cell indices) and the thread's count of particles per slab of each axis */
    uint32_t *slabs = g->slabs + (size_t)omp_get_thread_num() * g->slab_stride;
    uint32_t *per_axis[3] = {slabs, slabs + g->n[0], slabs + g->n[0] + g->n[1]};
    memset(slabs, 0, g->slab_stride * sizeof *slabs);
    for (size_t i = a; i < b; i++) {
        int c[3];
        wrap(sim, i);
        const size_t lin = gp__cell_linear(sim, sim->x + 3 * i, c);
        const int live = sim->kind[i] != GP__KIND_DEAD;
        sim->key[i] = live ? (uint32_t)lin : (uint32_t)g->ncells;
        for (int k = 0; k < 3; k++) per_axis[k][c[k]] += (uint32_t)live;
    }
    gp__team_barrier(sim);
    if (gp__team_lead()) {
        order_choose(sim);
        cx->live = sort_by_key(sim);
    }
    gp__team_barrier(sim);
    const size_t live = cx->live;
    permute_all(sim, live);
    speed_block(sim, live, &a, &b);
    for (size_t i = a; i < b; i++) {
        sim->index_of[sim->id[i]] = (int32_t)i;
        memcpy(sim->x0 + 3 * i, sim->x + 3 * i, 3 * sizeof(double));
    }
    /* every thread builds the rows of its block into its scratch, then places them at their
     * offsets */
    th->tmp_used = 0;
    th->tmp_err = 0;
    build_rows(sim, a, b, th);
    gp__team_barrier(sim);
    if (gp__team_lead()) {
        sim->n = live;
        cx->fail = list_offsets(sim, live);
    }
    gp__team_barrier(sim);
    if (cx->fail) return;
    place_rows(sim, th, a, b);
    gp__walls_mark(sim, sim->x);
    gp__team_barrier(sim);
    gp__partition(sim);
}

int gp__rebuild_end(struct gp_dem *sim, struct gp__rebuild_ctx *cx)
{
    sim->wall_rebuild += omp_get_wtime() - cx->t0;
    if (cx->fail) { /* an empty list, so that the next rebuild's old list is valid */
        memset(sim->nb_start, 0, (cx->live + 1) * sizeof *sim->nb_start);
        sim->need_rebuild = 1;
        return gp__error(sim, GP_DEM_ENOMEM, "cannot grow the neighbour list");
    }
    sim->rebuilds++;
    sim->need_rebuild = 0;
    for (int t = 0; t < sim->nthreads; t++) sim->th[t].max_disp2 = sim->th[t].max_disp2b = 0;
    return GP_DEM_OK;
}

static void rebuild_team_fn(struct gp_dem *sim, struct gp__thread *th, void *arg)
{
    gp__rebuild_team(sim, th, arg);
}

int gp__rebuild(struct gp_dem *sim)
{
    struct gp__rebuild_ctx cx;
    int rc = gp__rebuild_begin(sim, &cx);
    if (rc) return rc;
    gp__team_run(sim, rebuild_team_fn, &cx);
    return gp__rebuild_end(sim, &cx);
}

void gp__list_rows(struct gp_dem *sim)
{
    for (size_t i = 0; i < sim->n; i++)
        for (uint32_t k = sim->nb_start[i]; k < sim->nb_start[i + 1]; k++)
            sim->nb_i[k] = (uint32_t)i;
}

/* First index q in [lo, n] with pre[q] >= target (pre is non-decreasing, pre[0] = 0). */
static size_t lower_bound(const uint32_t *pre, size_t lo, size_t n, double target)
{
    size_t a = lo, b = n;
    while (a < b) {
        size_t m = (a + b) / 2;
        if ((double)pre[m] < target)
            a = m + 1;
        else
            b = m;
    }
    return a;
}

/* Exclusive prefix sums of w[0..n) in place, the total in w[n]. */
static void prefix_sums(uint32_t *w, size_t n)
{
    uint32_t acc = 0;
    for (size_t i = 0; i < n; i++) {
        const uint32_t c = w[i];
        w[i] = acc;
        acc += c;
    }
    w[n] = acc;
}

/* Split the prefix-summed weights w[0..n] into T ranges, range t = [cut[t], cut[t + 1]) holding
 * the fraction share[t] of the total (the shares sum to 1). */
static void split(const uint32_t *w, size_t n, int T, const double *share, size_t *cut)
{
    double acc = 0;
    cut[0] = 0;
    for (int t = 1; t < T; t++) {
        acc += share[t - 1];
        cut[t] = lower_bound(w, cut[t - 1], n, w[n] * acc);
    }
    cut[T] = n;
}

/* The threads' shares of a pass (the pair pass or the integration) follow the speed each
 * showed on its share since the last partition (weight per second of time in the pass,
 * averaged with the earlier values): on a virtual machine two cores need not be equally fast,
 * and one may stay slower for minutes. Forces are summed exactly (fixed point), so which
 * thread computes a pair or integrates a particle changes no bit, and the split may follow
 * timing without results depending on it. */

/* The thread's meter of the pass. */
static struct gp__meter *meter(struct gp__thread *th, int integ)
{
    return integ ? &th->integ_m : &th->pair_m;
}

/* The thread's time in the pass so far. */
static double busy(const struct gp__thread *th, int integ)
{
    return integ ? th->time.integrate : th->time.pair;
}

/* Each thread's speed over the shares it had since the last partition, into its meter. */
static void meters_update(struct gp_dem *sim, int integ)
{
    const double steps = (double)(sim->step - sim->part_step);
    for (int t = 0; t < sim->nthreads; t++) {
        struct gp__meter *m = meter(&sim->th[t], integ);
        const double dt = busy(&sim->th[t], integ) - m->mark;
        if (dt > 0 && steps > 0 && m->w > 0) {
            const double v = (double)m->w * steps / dt;
            m->speed = m->speed > 0 ? 0.5 * (m->speed + v) : v;
        }
    }
}

/* The threads' shares of a pass from their metered speeds (equal until every thread has one). */
static void speed_shares(const struct gp_dem *sim, int integ, double *share)
{
    const int T = sim->nthreads;
    double sum = 0;
    int measured = 1;
    for (int t = 0; t < T; t++) {
        share[t] = integ ? sim->th[t].integ_m.speed : sim->th[t].pair_m.speed;
        sum += share[t];
        measured &= share[t] > 0;
    }
    for (int t = 0; t < T; t++) share[t] = measured ? share[t] / sum : 1.0 / T;
}

/* Split the prefix-summed weights w[0..n] of a pass by the threads' metered speeds, and start
 * their meters on the new shares. */
static void split_by_speed(struct gp_dem *sim, const uint32_t *w, size_t n, int integ, size_t *cut)
{
    double share[64];
    meters_update(sim, integ);
    speed_shares(sim, integ, share);
    split(w, n, sim->nthreads, share, cut);
    for (int t = 0; t < sim->nthreads; t++) {
        struct gp__meter *m = meter(&sim->th[t], integ);
        m->w = w[cut[t + 1]] - w[cut[t]];
        m->mark = busy(&sim->th[t], integ);
    }
}

/* Split the work among threads by estimated cost (relative weights of the pair pass's and the
 * integration's parts, docs/dem-engine.md), scaled by each thread's metered speed (split_by_speed).
 * Pair rows: 2 per entry + 5 per entry with a stored history (a touching pair costs a few
 * separation tests; rows cost nothing of their own, the pair pass runs over the entries flat).
 * Particles (integration pass): 2 per mobile particle + 3 if it tests walls, 1 per driven one,
 * and GP__FOREIGN_COST more for each other thread's buffer that holds it (its buffer entries and
 * its position and velocities cross between cores every step, so it costs more to integrate).
 * The rows are split first, the particles once the buffer map is known. The cumulative weights
 * use the row_count and key scratch arrays (free after the rebuild). Called by every thread of a
 * team (the rebuild's, or gp__partition_run's). */
#define GP__FOREIGN_COST 32
void gp__partition(struct gp_dem *sim)
{
    const int T = sim->nthreads;
    const size_t n = sim->n;
    const uint32_t *st = sim->nb_start;
    uint32_t *pw = sim->row_count, *qw = sim->key;
    size_t a, b, cut[65];
    gp__block(n, &a, &b);
    for (size_t i = a; i < b; i++) {
        uint32_t h = 0;
        for (uint32_t k = st[i]; k < st[i + 1]; k++) h += sim->nb_img[k] >> 7;
        pw[i] = 2 * (st[i + 1] - st[i]) + 5 * h;
    }
    gp__team_barrier(sim);
    if (gp__team_lead()) {
        prefix_sums(pw, n);
        split_by_speed(sim, pw, n, 0, cut);
        for (int t = 0; t < T; t++) {
            sim->th[t].pair_lo = sim->th[t].buf_lo = cut[t];
            sim->th[t].pair_hi = sim->th[t].buf_hi = cut[t + 1];
        }
    }
    gp__team_barrier(sim);
    gp__buffers_map(sim);
    gp__team_barrier(sim);
    for (size_t i = a; i < b; i++) {
        const int held = __builtin_popcountll(sim->bufmask[i]);
        qw[i] = sim->kind[i] == GP_DEM_MOBILE
                    ? 2 + 3 * (sim->wnear[i] != 0) + GP__FOREIGN_COST * (uint32_t)(held - 1)
                    : sim->kind[i] == GP_DEM_DRIVEN;
    }
    gp__team_barrier(sim);
    if (gp__team_lead()) {
        prefix_sums(qw, n);
        split_by_speed(sim, qw, n, 1, cut);
        for (int t = 0; t < T; t++) {
            sim->th[t].part_lo = cut[t];
            sim->th[t].part_hi = cut[t + 1];
        }
        sim->part_step = sim->step;
    }
    gp__team_barrier(sim);
}

static void partition_fn(struct gp_dem *sim, struct gp__thread *th, void *arg)
{
    (void)th;
    (void)arg;
    gp__partition(sim);
}

void gp__partition_run(struct gp_dem *sim)
{
    gp__team_run(sim, partition_fn, NULL);
}

/* Mark thread t's buffer as holding the partners of its rows beyond them (bit t), and note how
 * far ahead of its row a partner without a periodic shift lies (th->lead, for the pair pass's
 * prefetch). */
static void map_foreign(struct gp_dem *sim, int t)
{
    struct gp__thread *th = &sim->th[t];
    const uint64_t bit = (uint64_t)1 << t;
    th->lead = 0;
    th->held_hi = th->pair_hi;
    for (uint32_t k = sim->nb_start[th->pair_lo]; k < sim->nb_start[th->pair_hi]; k++) {
        const uint32_t j = sim->nb_j[k];
        if (j >= th->held_hi) th->held_hi = (size_t)j + 1;
        if ((sim->nb_img[k] & 0x7f) == GP__NOSHIFT && j - sim->nb_i[k] > th->lead)
            th->lead = j - sim->nb_i[k];
        /* only thread t sets bit t: a relaxed load sees its own marks */
        if (!(__atomic_load_n(&sim->bufmask[j], __ATOMIC_RELAXED) & bit))
            __atomic_fetch_or(&sim->bufmask[j], bit, __ATOMIC_RELAXED);
    }
}

/* Which thread buffers hold which particles: a thread's buffer holds its rows and the partners
 * of its rows beyond them (foreign). The integration reads and clears only the buffers that hold
 * a particle (a dense range up to the farthest partner would make each thread read and clear
 * lines another thread never wrote). Called by every thread of a team (thread t maps buffers t,
 * t + team size, ...; the caller synchronises after it). */
void gp__buffers_map(struct gp_dem *sim)
{
    const int me = omp_get_thread_num(), nt = omp_get_num_threads();
    for (int t = me; t < sim->nthreads; t += nt) /* every particle is the row of one thread */
        for (size_t i = sim->th[t].pair_lo; i < sim->th[t].pair_hi; i++)
            sim->bufmask[i] = (uint64_t)1 << t;
    gp__team_barrier(sim);
    for (int t = me; t < sim->nthreads; t += nt) map_foreign(sim, t);
}
