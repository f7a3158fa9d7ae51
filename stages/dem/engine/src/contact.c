/*
 * contact.c: the contact law (SCIENCE.md §4), as the const vtable gp__linear_model: linear
 * spring-dashpot normal force with per-unit-mass stiffness, Coulomb-capped tangential spring with
 * per-contact history, optional tangential dashpot and rolling friction. Owns the pair-force hot
 * loop over neighbour-list rows and the particle-wall force.
 *
 * Sign conventions: n is the unit vector from b to a (for walls: from the wall to the particle),
 * the overlap delta = r_a + r_b - |x_a - x_b| > 0, the tangential spring xi is the accumulated
 * slip of a's surface relative to b's, F is the force on a. Torques use the physical form
 * tau_a = r_a (F_t x n), tau_b = r_b (F_t x n) (contact point at -r_a n from a's centre); see the
 * sign trap noted in SCIENCE.md §4.
 */
#include "dem_int.h"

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

/* Two-lane double vectors (GCC/Clang vector extensions: SSE2 on x86-64, NEON on arm64; no
 * -march flags needed). The contact law below evaluates two touching pairs of a row at once. */
typedef double v2d __attribute__((vector_size(16)));
typedef long long v2l __attribute__((vector_size(16)));

static inline v2d vsel(v2l m, v2d a, v2d b)
{
    return (v2d)(((v2l)a & m) | ((v2l)b & ~m));
}

static inline v2d vsqrt(v2d a)
{
    return (v2d){sqrt(a[0]), sqrt(a[1])};
}

static inline v2d vload(const double *p)
{
    v2d r;
    memcpy(&r, p, sizeof r);
    return r;
}

/* Pair forces of rows [i0, i1). Each row is processed in chunks: a branch-free first pass
 * computes the separations of all entries and compacts the touching ones (the touch/no-touch
 * branch is unpredictable, so it is kept out of the arithmetic); a second pass evaluates the
 * contact law for the touching ones only, two at a time (partners in a row are distinct, so the
 * two lanes never write the same particle). Bit 7 of nb_img marks a non-zero stored history, so
 * separated pairs are reset without reading their history. */
#define GP__CHUNK 64
static void linear_pair_rows(struct gp_dem *sim, struct gp__thread *th, size_t i0, size_t i1)
{
    const struct gp__law L = sim->law;
    const double dt = sim->p.dt;
    const double *restrict x = sim->x, *restrict v = sim->v, *restrict w = sim->w;
    const double *restrict rad = sim->rad, *restrict invm = sim->invm;
    const uint32_t *restrict start = sim->nb_start, *restrict nj = sim->nb_j;
    uint8_t *restrict img = sim->nb_img;
    double *restrict hist = sim->nb_hist;
    double *restrict buf = th->buf;
    const int roll = L.mu_roll > 0;
    const double ik = L.kt > 0 ? -1.0 / L.kt : 0.0;
    const double(*shift)[3] = (const double(*)[3])sim->shift;
    uint32_t tk[GP__CHUNK];
    double td0[GP__CHUNK], td1[GP__CHUNK], td2[GP__CHUNK], tr2[GP__CHUNK];

    for (size_t i = i0; i < i1; i++) {
        const uint32_t k0 = start[i], k1 = start[i + 1];
        if (k0 == k1) continue;
        const double xi0 = x[3 * i], xi1 = x[3 * i + 1], xi2 = x[3 * i + 2];
        const double ri = rad[i], mi = invm[i];
        const double vi0 = v[3 * i], vi1 = v[3 * i + 1], vi2 = v[3 * i + 2];
        const double wi0 = ri * w[3 * i], wi1 = ri * w[3 * i + 1], wi2 = ri * w[3 * i + 2];
        double fi0 = 0, fi1 = 0, fi2 = 0, ti0 = 0, ti1 = 0, ti2 = 0;
        v2d F0s = {0, 0}, F1s = {0, 0}, F2s = {0, 0}, Q0s = {0, 0}, Q1s = {0, 0}, Q2s = {0, 0};
        for (uint32_t c0 = k0; c0 < k1; c0 += GP__CHUNK) {
            const uint32_t c1 = c0 + GP__CHUNK < k1 ? c0 + GP__CHUNK : k1;
            int m = 0;
            for (uint32_t k = c0; k < c1; k++) {
                const uint32_t j = nj[k];
                const uint8_t code = img[k];
                const double *s = shift[code & 0x7f];
                const double d0 = xi0 - x[3 * j] - s[0];
                const double d1 = xi1 - x[3 * j + 1] - s[1];
                const double d2 = xi2 - x[3 * j + 2] - s[2];
                const double rs = ri + rad[j];
                const double r2 = d0 * d0 + d1 * d1 + d2 * d2;
                const int touch = r2 < rs * rs;
                if (!touch && (code & 0x80)) { /* rare: the pair just separated */
                    double *h = hist + 3 * (size_t)k;
                    h[0] = h[1] = h[2] = 0.0;
                    img[k] = code & 0x7f;
                }
                tk[m] = k;
                td0[m] = d0;
                td1[m] = d1;
                td2[m] = d2;
                tr2[m] = r2;
                m += touch;
            }
            int q = 0;
            if (!roll) {
                for (; q + 1 < m; q += 2) {
                    const uint32_t ka = tk[q], kb = tk[q + 1], ja = nj[ka], jb = nj[kb];
                    const v2d rj = {rad[ja], rad[jb]}, mj = {invm[ja], invm[jb]};
                    const v2d r = vsqrt(vload(tr2 + q)), inv_r = 1.0 / r;
                    const v2d n0 = vload(td0 + q) * inv_r, n1 = vload(td1 + q) * inv_r,
                              n2 = vload(td2 + q) * inv_r;
                    const v2d delta = ri + rj - r;
                    const v2d inv_meff = mi + mj, meff = 1.0 / inv_meff;
                    const v2d vr0 = vi0 - (v2d){v[3 * ja], v[3 * jb]};
                    const v2d vr1 = vi1 - (v2d){v[3 * ja + 1], v[3 * jb + 1]};
                    const v2d vr2 = vi2 - (v2d){v[3 * ja + 2], v[3 * jb + 2]};
                    const v2d vn = vr0 * n0 + vr1 * n1 + vr2 * n2;
                    v2d fn = meff * (L.kn * delta - 2.0 * L.gn * vn);
                    const v2d zero = {0, 0};
                    if (L.clip) fn = vsel(fn < zero, zero, fn);
                    const v2d cc0 = wi0 + rj * (v2d){w[3 * ja], w[3 * jb]};
                    const v2d cc1 = wi1 + rj * (v2d){w[3 * ja + 1], w[3 * jb + 1]};
                    const v2d cc2 = wi2 + rj * (v2d){w[3 * ja + 2], w[3 * jb + 2]};
                    const v2d vt0 = vr0 - vn * n0 - (cc1 * n2 - cc2 * n1);
                    const v2d vt1 = vr1 - vn * n1 - (cc2 * n0 - cc0 * n2);
                    const v2d vt2 = vr2 - vn * n2 - (cc0 * n1 - cc1 * n0);
                    double *ha = hist + 3 * (size_t)ka, *hb = hist + 3 * (size_t)kb;
                    v2d h0 = {ha[0], hb[0]}, h1 = {ha[1], hb[1]}, h2 = {ha[2], hb[2]};
                    const v2d hn = h0 * n0 + h1 * n1 + h2 * n2;
                    h0 += vt0 * dt - hn * n0;
                    h1 += vt1 * dt - hn * n1;
                    h2 += vt2 * dt - hn * n2;
                    const v2d mk = -meff * L.kt, mg = -meff * L.gt;
                    v2d ft0 = mk * h0 + mg * vt0, ft1 = mk * h1 + mg * vt1,
                        ft2 = mk * h2 + mg * vt2;
                    const v2d fsq = ft0 * ft0 + ft1 * ft1 + ft2 * ft2;
                    const v2d cap = L.mu * vsel(fn < zero, -fn, fn);
                    const v2l slide = fsq > cap * cap;
                    if (slide[0] | slide[1]) {
                        const v2d one = {1, 1};
                        const v2d sc = vsel(slide, cap / vsqrt(fsq), one);
                        ft0 *= sc;
                        ft1 *= sc;
                        ft2 *= sc;
                        h0 = vsel(slide, (ft0 * inv_meff + L.gt * vt0) * ik, h0);
                        h1 = vsel(slide, (ft1 * inv_meff + L.gt * vt1) * ik, h1);
                        h2 = vsel(slide, (ft2 * inv_meff + L.gt * vt2) * ik, h2);
                    }
                    ha[0] = h0[0], ha[1] = h1[0], ha[2] = h2[0];
                    hb[0] = h0[1], hb[1] = h1[1], hb[2] = h2[1];
                    img[ka] |= 0x80;
                    img[kb] |= 0x80;
                    const v2d F0 = fn * n0 + ft0, F1 = fn * n1 + ft1, F2 = fn * n2 + ft2;
                    const v2d q0 = ft1 * n2 - ft2 * n1, q1 = ft2 * n0 - ft0 * n2,
                              q2 = ft0 * n1 - ft1 * n0;
                    F0s += F0;
                    F1s += F1;
                    F2s += F2;
                    Q0s += q0;
                    Q1s += q1;
                    Q2s += q2;
                    const v2d t0 = rj * q0, t1 = rj * q1, t2 = rj * q2;
                    double *ba = buf + 6 * (size_t)ja, *bb = buf + 6 * (size_t)jb;
                    ba[0] -= F0[0], ba[1] -= F1[0], ba[2] -= F2[0];
                    ba[3] += t0[0], ba[4] += t1[0], ba[5] += t2[0];
                    bb[0] -= F0[1], bb[1] -= F1[1], bb[2] -= F2[1];
                    bb[3] += t0[1], bb[4] += t1[1], bb[5] += t2[1];
                }
            }
            for (; q < m; q++) {
                const uint32_t k = tk[q], j = nj[k];
                const double rj = rad[j], rs = ri + rj, mj = invm[j];
                const double r = sqrt(tr2[q]), inv_r = 1.0 / r;
                const double n0 = td0[q] * inv_r, n1 = td1[q] * inv_r, n2 = td2[q] * inv_r;
                const double delta = rs - r;
                const double inv_meff = mi + mj, meff = 1.0 / inv_meff;
                const double vr0 = vi0 - v[3 * j], vr1 = vi1 - v[3 * j + 1],
                             vr2 = vi2 - v[3 * j + 2];
                const double vn = vr0 * n0 + vr1 * n1 + vr2 * n2;
                double fn = meff * (L.kn * delta - 2.0 * L.gn * vn);
                if (L.clip && fn < 0) fn = 0;
                /* c = r_i w_i + r_j w_j; slip velocity vt = vr - vn n - c x n */
                const double c0_ = wi0 + rj * w[3 * j], c1_ = wi1 + rj * w[3 * j + 1],
                             c2_ = wi2 + rj * w[3 * j + 2];
                const double n[3] = {n0, n1, n2};
                const double vt[3] = {vr0 - vn * n0 - (c1_ * n2 - c2_ * n1),
                                      vr1 - vn * n1 - (c2_ * n0 - c0_ * n2),
                                      vr2 - vn * n2 - (c0_ * n1 - c1_ * n0)};
                double *h = hist + 3 * (size_t)k;
                double ft[3];
                tangential(&L, L.mu, meff, inv_meff, dt, n, vt, fn, h, ft);
                img[k] |= 0x80;
                const double F0 = fn * n0 + ft[0], F1 = fn * n1 + ft[1], F2 = fn * n2 + ft[2];
                /* ft x n */
                const double q0 = ft[1] * n2 - ft[2] * n1;
                const double q1 = ft[2] * n0 - ft[0] * n2;
                const double q2 = ft[0] * n1 - ft[1] * n0;
                fi0 += F0;
                fi1 += F1;
                fi2 += F2;
                ti0 += ri * q0;
                ti1 += ri * q1;
                ti2 += ri * q2;
                double *bj = buf + 6 * (size_t)j;
                bj[0] -= F0;
                bj[1] -= F1;
                bj[2] -= F2;
                bj[3] += rj * q0;
                bj[4] += rj * q1;
                bj[5] += rj * q2;
                if (roll) {
                    const double wrel[3] = {w[3 * i] - w[3 * j], w[3 * i + 1] - w[3 * j + 1],
                                            w[3 * i + 2] - w[3 * j + 2]};
                    double tr[3];
                    rolling(&L, fn, ri * rj / rs, wrel, tr);
                    ti0 += tr[0];
                    ti1 += tr[1];
                    ti2 += tr[2];
                    bj[3] -= tr[0];
                    bj[4] -= tr[1];
                    bj[5] -= tr[2];
                }
            }
        }
        double *bi = buf + 6 * i;
        bi[0] += fi0 + (F0s[0] + F0s[1]);
        bi[1] += fi1 + (F1s[0] + F1s[1]);
        bi[2] += fi2 + (F2s[0] + F2s[1]);
        bi[3] += ti0 + ri * (Q0s[0] + Q0s[1]);
        bi[4] += ti1 + ri * (Q1s[0] + Q1s[1]);
        bi[5] += ti2 + ri * (Q2s[0] + Q2s[1]);
    }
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
