/*
 * contact.c: the contact law (docs/dem-engine.md, "Model"), as the const vtable gp__linear_model:
 * linear spring-dashpot normal force with per-unit-mass stiffness, Coulomb-capped tangential spring
 * with per-contact history, optional tangential dashpot and rolling friction. Owns the pair-force
 * hot loop over neighbour-list rows and the particle-wall force.
 *
 * Sign conventions: n is the unit vector from b to a (for walls: from the wall to the particle),
 * the overlap delta = r_a + r_b - |x_a - x_b| > 0, the tangential spring xi is the accumulated
 * slip of a's surface relative to b's, F is the force on a. Torques use the physical form
 * tau_a = r_a (F_t x n), tau_b = r_b (F_t x n) (contact point at -r_a n from a's centre; both
 * torques have the same sign, which the sliding-sphere test of test_rolling checks).
 */
#include "engine_int.h"

#include <math.h>
#include <string.h>

static void linear_setup(struct gp__law *law, const struct gp_dem_params *p)
{
    double lne = log(p->e);
    law->kn = (M_PI / p->t_c) * (M_PI / p->t_c) + (lne / p->t_c) * (lne / p->t_c);
    law->gn = -lne / p->t_c;
    law->kt = p->kt_ratio * law->kn;
    law->gt = p->gt_ratio * law->gn;
    law->mu = p->mu;
    law->mu_roll = p->mu_roll;
    law->clip = p->clip_normal;
}

void gp__fix_setup(struct gp_dem *sim)
{
    double mmax = 0, dmax = 0;
    for (int s = 0; s < sim->nspecies; s++) { /* the largest particle of each species */
        const double d = sim->sp_diam[s] * (1 + sim->sp_spread[s]);
        double m;
        gp_dem_sphere_mass(0.5 * d, sim->sp_rho[s], &m, NULL);
        if (m > mmax) mmax = m;
        if (d > dmax) dmax = d;
    }
    const double fref = mmax * sim->law.kn * dmax;
    int e;
    frexp(fref > 0 ? fref : 1.0, &e); /* fref = m 2^e, m in [0.5, 1): fref 2^(56-e) < 2^56 */
    sim->fix.f = ldexp(1.0, 56 - e);
    sim->fix.inv_f = ldexp(1.0, e - 56);
}

/* Tangential force: update the spring h (projected onto the tangent plane, advanced by vt dt),
 * return the capped force in ft. fn is the normal force magnitude, meff the effective mass and
 * inv_meff = 1/meff (= 1/m_a + 1/m_b, so no division is needed when sliding). */
static inline void tangential(const struct gp__law *L, double mu, double meff, double inv_meff,
                              double dt, const double n[3], const double vt[3], double fn,
                              double h[3], double ft[3])
{
    const double hn = h[0] * n[0] + h[1] * n[1] + h[2] * n[2];
    const double mk = -meff * L->kt, mg = -meff * L->gt;
    for (int k = 0; k < 3; k++) {
        h[k] += vt[k] * dt - hn * n[k];
        ft[k] = mk * h[k] + mg * vt[k];
    }
    const double ft2 = ft[0] * ft[0] + ft[1] * ft[1] + ft[2] * ft[2];
    const double cap = mu * fabs(fn);
    if (ft2 > cap * cap) {
        const double s = cap / sqrt(ft2);
        const double ik = L->kt > 0 ? -1.0 / L->kt : 0.0;
        for (int k = 0; k < 3; k++) {
            ft[k] *= s;
            /* rescale the stored spring so that it carries exactly the capped force */
            h[k] = (ft[k] * inv_meff + L->gt * vt[k]) * ik;
        }
    }
}

/* Rolling friction (constant directional torque): tr = -mu_r |F_n| r_eff w_rel/|w_rel|. */
static inline void rolling(const struct gp__law *L, double fn, double reff, const double wrel[3],
                           double tr[3])
{
    double m = sqrt(wrel[0] * wrel[0] + wrel[1] * wrel[1] + wrel[2] * wrel[2]);
    double s = m > 0 ? -L->mu_roll * fabs(fn) * reff / m : 0.0;
    for (int k = 0; k < 3; k++) tr[k] = s * wrel[k];
}

/* Pair forces of rows [i0, i1), processed as one flat run over their neighbour-list entries
 * (nb_i gives each entry's row), in batches of touching pairs, so that no loop is as short as a
 * row (short loops end in mispredicted branches) and the contact law runs over contiguous arrays
 * the compiler vectorises at the widest width the CPU has:
 *   1. separation test of every entry, branch-free compaction of the touching ones into the batch
 *      (a pair that just separated has its history reset: rare, bit 7 of nb_img marks a stored
 *      non-zero history so that separated pairs are reset without reading it);
 *   2. gather of the pair's relative velocity, surface velocity, 1/m_eff and spring;
 *   3. the contact law over the batch (structure of arrays, no gathers, no branches);
 *   4. scatter of the spring, the force and F_t x n (a contact's torque over the particle's
 *      radius, the same for both particles), in fixed point (the law rounds them), into the
 *      thread's buffer (partners of a batch may repeat, so this is a plain scalar loop;
 *      integer sums are exact, so neither its order nor the thread split changes a bit).
 * No fused multiply-adds (-ffp-contract=off), so every vector width gives the same bits. */
#define GP__BATCH 64

struct pair_batch {        /* structure of arrays over the touching pairs of a batch */
    uint32_t k[GP__BATCH]; /* list entry */
    uint32_t i[GP__BATCH], j[GP__BATCH]; /* its row and partner */
    double d0[GP__BATCH], d1[GP__BATCH], d2[GP__BATCH], r2[GP__BATCH], rs[GP__BATCH];
    double im[GP__BATCH];                                  /* 1/m_i + 1/m_j */
    double vr0[GP__BATCH], vr1[GP__BATCH], vr2[GP__BATCH]; /* v_i - v_j */
    double c0[GP__BATCH], c1[GP__BATCH], c2[GP__BATCH];    /* r_i w_i + r_j w_j */
    double h0[GP__BATCH], h1[GP__BATCH], h2[GP__BATCH];    /* spring, in and out */
    double fn[GP__BATCH];                                  /* normal force magnitude */
    /* in fixed point (gp__fix): force on i (on j: its negative), F_t x n (torque / radius) */
    int64_t F0[GP__BATCH], F1[GP__BATCH], F2[GP__BATCH];
    int64_t Q0[GP__BATCH], Q1[GP__BATCH], Q2[GP__BATCH];
};

static void batch_gather(const struct gp_dem *sim, struct pair_batch *b, int m)
{
    const double *restrict v = sim->v, *restrict w = sim->w, *restrict rad = sim->rad,
                           *restrict invm = sim->invm, *restrict hist = sim->nb_hist;
    for (int q = 0; q < m; q++) {
        const size_t k = b->k[q], i = b->i[q], j = b->j[q];
        const double ri = rad[i], rj = rad[j];
        b->im[q] = invm[i] + invm[j];
        b->vr0[q] = v[3 * i] - v[3 * j];
        b->vr1[q] = v[3 * i + 1] - v[3 * j + 1];
        b->vr2[q] = v[3 * i + 2] - v[3 * j + 2];
        b->c0[q] = ri * w[3 * i] + rj * w[3 * j];
        b->c1[q] = ri * w[3 * i + 1] + rj * w[3 * j + 1];
        b->c2[q] = ri * w[3 * i + 2] + rj * w[3 * j + 2];
        b->h0[q] = hist[3 * k];
        b->h1[q] = hist[3 * k + 1];
        b->h2[q] = hist[3 * k + 2];
    }
}

/* The contact law over the batch; see tangential() for the same law, one pair at
 * a time. Compiled for several instruction sets; the loader picks the widest the CPU runs. */
GP__CLONES static void batch_law(const struct gp__law *L, const struct gp__fix *fx, double dt,
                                 struct pair_batch *restrict b, int m)
{
    const double sf = fx->f;
    const double kn = L->kn, gn2 = 2.0 * L->gn, kt = L->kt, gt = L->gt, mu = L->mu;
    const double ik = kt > 0 ? -1.0 / kt : 0.0;
    const int clip = L->clip;
    GP__SIMD
    for (int q = 0; q < m; q++) {
        const double r = sqrt(b->r2[q]), inv_r = 1.0 / r;
        const double n0 = b->d0[q] * inv_r, n1 = b->d1[q] * inv_r, n2 = b->d2[q] * inv_r;
        const double delta = b->rs[q] - r;
        const double im = b->im[q], meff = 1.0 / im;
        const double vr0 = b->vr0[q], vr1 = b->vr1[q], vr2 = b->vr2[q];
        const double vn = vr0 * n0 + vr1 * n1 + vr2 * n2;
        double fn = meff * (kn * delta - gn2 * vn);
        if (clip) fn = fn < 0 ? 0 : fn;
        /* slip velocity vt = vr - vn n - c x n */
        const double c0 = b->c0[q], c1 = b->c1[q], c2 = b->c2[q];
        const double vt0 = vr0 - vn * n0 - (c1 * n2 - c2 * n1);
        const double vt1 = vr1 - vn * n1 - (c2 * n0 - c0 * n2);
        const double vt2 = vr2 - vn * n2 - (c0 * n1 - c1 * n0);
        /* spring: projected onto the tangent plane, advanced by vt dt */
        double h0 = b->h0[q], h1 = b->h1[q], h2 = b->h2[q];
        const double hn = h0 * n0 + h1 * n1 + h2 * n2;
        h0 += vt0 * dt - hn * n0;
        h1 += vt1 * dt - hn * n1;
        h2 += vt2 * dt - hn * n2;
        const double mk = -meff * kt, mg = -meff * gt;
        double ft0 = mk * h0 + mg * vt0, ft1 = mk * h1 + mg * vt1, ft2 = mk * h2 + mg * vt2;
        /* Coulomb cap; the stored spring is rescaled to carry exactly the capped force */
        const double fsq = ft0 * ft0 + ft1 * ft1 + ft2 * ft2;
        const double cap = mu * fabs(fn);
        const int slide = fsq > cap * cap;
        const double sc = slide ? cap / sqrt(fsq) : 1.0;
        ft0 *= sc;
        ft1 *= sc;
        ft2 *= sc;
        b->h0[q] = slide ? (ft0 * im + gt * vt0) * ik : h0;
        b->h1[q] = slide ? (ft1 * im + gt * vt1) * ik : h1;
        b->h2[q] = slide ? (ft2 * im + gt * vt2) * ik : h2;
        b->fn[q] = fn;
        b->F0[q] = gp__fix((fn * n0 + ft0) * sf);
        b->F1[q] = gp__fix((fn * n1 + ft1) * sf);
        b->F2[q] = gp__fix((fn * n2 + ft2) * sf);
        b->Q0[q] = gp__fix((ft1 * n2 - ft2 * n1) * sf);
        b->Q1[q] = gp__fix((ft2 * n0 - ft0 * n2) * sf);
        b->Q2[q] = gp__fix((ft0 * n1 - ft1 * n0) * sf);
    }
}

/* Sums wrap modulo 2^64 (unsigned), so only a particle's total must fit in 63 bits. */
static void batch_scatter(struct gp_dem *sim, const struct pair_batch *b, int m, uint64_t *buf,
                          int roll)
{
    const double *restrict w = sim->w, *restrict rad = sim->rad;
    double *restrict hist = sim->nb_hist;
    uint8_t *restrict img = sim->nb_img;
    for (int q = 0; q < m; q++) {
        const size_t k = b->k[q], i = b->i[q], j = b->j[q];
        hist[3 * k] = b->h0[q];
        hist[3 * k + 1] = b->h1[q];
        hist[3 * k + 2] = b->h2[q];
        img[k] |= 0x80;
        uint64_t *bi = buf + 6 * i, *bj = buf + 6 * j;
        bi[0] += (uint64_t)b->F0[q];
        bi[1] += (uint64_t)b->F1[q];
        bi[2] += (uint64_t)b->F2[q];
        bi[3] += (uint64_t)b->Q0[q];
        bi[4] += (uint64_t)b->Q1[q];
        bi[5] += (uint64_t)b->Q2[q];
        bj[0] -= (uint64_t)b->F0[q];
        bj[1] -= (uint64_t)b->F1[q];
        bj[2] -= (uint64_t)b->F2[q];
        bj[3] += (uint64_t)b->Q0[q];
        bj[4] += (uint64_t)b->Q1[q];
        bj[5] += (uint64_t)b->Q2[q];
        if (roll) { /* torque +tr on i, -tr on j, as torque over radius */
            const double ri = rad[i], rj = rad[j];
            const double wrel[3] = {w[3 * i] - w[3 * j], w[3 * i + 1] - w[3 * j + 1],
                                    w[3 * i + 2] - w[3 * j + 2]};
            double tr[3];
            rolling(&sim->law, b->fn[q], ri * rj / (ri + rj), wrel, tr);
            for (int c = 0; c < 3; c++) {
                bi[3 + c] += (uint64_t)gp__fix(tr[c] / ri * sim->fix.f);
                bj[3 + c] -= (uint64_t)gp__fix(tr[c] / rj * sim->fix.f);
            }
        }
    }
}

static void batch_flush(struct gp_dem *sim, struct pair_batch *b, int m, uint64_t *buf)
{
    batch_gather(sim, b, m);
    batch_law(&sim->law, &sim->fix, sim->p.dt, b, m);
    batch_scatter(sim, b, m, buf, sim->law.mu_roll > 0);
}

/* Prefetch the lines of particles [p, p + 8) of the arrays the pair pass reads and writes. */
static inline void prefetch_partners(const struct gp_dem *sim, const uint64_t *buf, size_t p)
{
    for (int o = 0; o < 192; o += 64) {
        __builtin_prefetch((const char *)(sim->x + 3 * p) + o);
        __builtin_prefetch((const char *)(sim->v + 3 * p) + o);
        __builtin_prefetch((const char *)(sim->w + 3 * p) + o);
    }
    for (int o = 0; o < 384; o += 64) __builtin_prefetch((const char *)(buf + 6 * p) + o, 1);
    __builtin_prefetch(sim->rad + p);
    __builtin_prefetch(sim->invm + p);
}

/* Systems of at least this many particles have the pair pass prefetch every entry's partner:
 * their state outgrows the cache before a partner's pairs come, while in smaller systems the
 * extra prefetches cost more than they save (docs/dem-engine.md, "Pair pass"). Results do not
 * depend on it. */
#define GP__PREFETCH_EACH_N 50000

static void linear_pair_rows(struct gp_dem *sim, struct gp__thread *th, size_t i0, size_t i1)
{
    const double *restrict x = sim->x, *restrict rad = sim->rad;
    const uint32_t *restrict ni = sim->nb_i, *restrict nj = sim->nb_j;
    uint8_t *restrict img = sim->nb_img;
    const double(*shift)[3] = (const double(*)[3])sim->shift;
    struct pair_batch b;
    int m = 0;
    /* Partners lie up to th->lead particles ahead of their row; their data is first touched there,
     * far ahead of what the hardware prefetches on the rows' own stream (in a large system it has
     * left the cache since the last step), so it is prefetched th->lead ahead, 8 particles at a
     * time: whole lines of the arrays the pair pass reads. In systems too large for the cache
     * (GP__PREFETCH_EACH_N) a partner's lines are gone again when its pair is computed: there the
     * lines of each entry's partner are also prefetched as the entry is tested, a batch before
     * the gather and the scatter use them. */
    const size_t lead = th->lead, n = sim->n;
    const int each = n >= GP__PREFETCH_EACH_N;
    size_t pf = i0 + lead;
    for (size_t k = sim->nb_start[i0], k1 = sim->nb_start[i1]; k < k1; k++) {
        const size_t i = ni[k], j = nj[k];
        if (i + lead >= pf && pf + 8 <= n) {
            prefetch_partners(sim, th->buf, pf);
            pf += 8;
        }
        const uint8_t code = img[k];
        const double *s = shift[code & 0x7f];
        const double d0 = x[3 * i] - x[3 * j] - s[0];
        const double d1 = x[3 * i + 1] - x[3 * j + 1] - s[1];
        const double d2 = x[3 * i + 2] - x[3 * j + 2] - s[2];
        const double rs = rad[i] + rad[j];
        const double r2 = d0 * d0 + d1 * d1 + d2 * d2;
        const unsigned touch = r2 < rs * rs;
        /* one rarely taken branch on both conditions (touch alone is unpredictable) */
        const unsigned separated = (unsigned)(code >> 7) & (touch ^ 1u);
        if (__builtin_expect(separated, 0)) { /* rare: the pair just separated */
            double *h = sim->nb_hist + 3 * k;
            h[0] = h[1] = h[2] = 0.0;
            img[k] = code & 0x7f;
        }
        __builtin_prefetch(sim->nb_hist + 3 * (k + 32)); /* read by the gather a batch later */
        if (each) { /* the partner's lines the gather reads and the scatter writes, a batch later */
            __builtin_prefetch(sim->v + 3 * j);
            __builtin_prefetch(sim->w + 3 * j);
            __builtin_prefetch(th->buf + 6 * j, 1);
            __builtin_prefetch(th->buf + 6 * j + 5, 1);
        }
        b.k[m] = (uint32_t)k;
        b.i[m] = (uint32_t)i;
        b.j[m] = (uint32_t)j;
        b.rs[m] = rs;
        b.d0[m] = d0;
        b.d1[m] = d1;
        b.d2[m] = d2;
        b.r2[m] = r2;
        m += (int)touch;
        if (m == GP__BATCH) {
            batch_flush(sim, &b, m, th->buf);
            m = 0;
        }
    }
    if (m) batch_flush(sim, &b, m, th->buf);
}

static void linear_wall(struct gp_dem *sim, size_t i, int wall, const double n[3], double delta,
                        const double vwall[3], double mu, double f[3], double tq[3])
{
    const struct gp__law *L = &sim->law;
    const double r = sim->rad[i], meff = 1.0 / sim->invm[i];
    const double *vi = sim->v + 3 * i, *wi = sim->w + 3 * i;
    const double vr[3] = {vi[0] - vwall[0], vi[1] - vwall[1], vi[2] - vwall[2]};
    const double vn = vr[0] * n[0] + vr[1] * n[1] + vr[2] * n[2];
    double fn = meff * (L->kn * delta - 2.0 * L->gn * vn);
    if (L->clip && fn < 0) fn = 0;
    const double c[3] = {r * wi[0], r * wi[1], r * wi[2]};
    const double vt[3] = {vr[0] - vn * n[0] - (c[1] * n[2] - c[2] * n[1]),
                          vr[1] - vn * n[1] - (c[2] * n[0] - c[0] * n[2]),
                          vr[2] - vn * n[2] - (c[0] * n[1] - c[1] * n[0])};
    double ft[3];
    tangential(L, mu, meff, sim->invm[i], sim->p.dt, n, vt, fn, sim->whist[wall] + 3 * i, ft);
    const double q[3] = {ft[1] * n[2] - ft[2] * n[1], ft[2] * n[0] - ft[0] * n[2],
                         ft[0] * n[1] - ft[1] * n[0]};
    for (int k = 0; k < 3; k++) {
        f[k] += fn * n[k] + ft[k];
        tq[k] += r * q[k];
    }
    if (L->mu_roll > 0) {
        double tr[3];
        rolling(L, fn, r, wi, tr);
        for (int k = 0; k < 3; k++) tq[k] += tr[k];
    }
}

const struct gp__contact_model gp__linear_model = {
    .name = "linear-spring-dashpot",
    .setup = linear_setup,
    .pair_rows = linear_pair_rows,
    .wall = linear_wall,
};

void gp_dem_contact_eval(const struct gp_dem *sim, const double xa[3], const double va[3],
                         const double wa[3], double ra, double ma, const double xb[3],
                         const double vb[3], const double wb[3], double rb, double mb,
                         double f_a[3], double t_a[3], double t_b[3])
{
    struct gp__law L;
    linear_setup(&L, &sim->p);
    double d[3], r2 = 0;
    for (int k = 0; k < 3; k++) {
        d[k] = xa[k] - xb[k];
        r2 += d[k] * d[k];
        f_a[k] = t_a[k] = t_b[k] = 0;
    }
    double r = sqrt(r2), rs = ra + rb;
    if (!(r < rs) || r == 0) return;
    double n[3] = {d[0] / r, d[1] / r, d[2] / r};
    double meff = 1.0 / ((ma > 0 ? 1.0 / ma : 0) + (mb > 0 ? 1.0 / mb : 0));
    double vr[3], c[3];
    for (int k = 0; k < 3; k++) {
        vr[k] = va[k] - vb[k];
        c[k] = ra * wa[k] + rb * wb[k];
    }
    double vn = vr[0] * n[0] + vr[1] * n[1] + vr[2] * n[2];
    double fn = meff * (L.kn * (rs - r) - 2.0 * L.gn * vn);
    if (L.clip && fn < 0) fn = 0;
    double vt[3] = {vr[0] - vn * n[0] - (c[1] * n[2] - c[2] * n[1]),
                    vr[1] - vn * n[1] - (c[2] * n[0] - c[0] * n[2]),
                    vr[2] - vn * n[2] - (c[0] * n[1] - c[1] * n[0])};
    double h[3] = {0, 0, 0}, ft[3];
    tangential(&L, L.mu, meff, 1.0 / meff, sim->p.dt, n, vt, fn, h, ft);
    double q[3] = {ft[1] * n[2] - ft[2] * n[1], ft[2] * n[0] - ft[0] * n[2],
                   ft[0] * n[1] - ft[1] * n[0]};
    for (int k = 0; k < 3; k++) {
        f_a[k] = fn * n[k] + ft[k];
        t_a[k] = ra * q[k];
        t_b[k] = rb * q[k];
    }
}
