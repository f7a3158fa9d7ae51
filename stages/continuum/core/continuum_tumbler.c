/*
 * continuum_tumbler.c: time-dependent half-full tumbler (docs/science.md §7.2).
 *
 * Cartesian FV grid over [-r0, r0] x [-r0, 0]; a cell is active if any vertex is strictly inside
 * the drum. Face volume fluxes come from the stream function (so cells are exactly divergence
 * free and the wall and free surface carry no flux):
 *   bed (solid body, clockwise):  psi = omega (x^2 + z^2)/2
 *   layer -delta(x) < z < 0:      psi = gammadot (delta z + z^2/2) + omega r0^2/2
 *   outside the drum:             psi = omega r0^2/2
 * with delta(x) = delta0 sqrt(1 - x^2/r0^2). Continuity of psi at z = -delta(x) fixes the uniform
 * shear rate gammadot = omega (r0^2 - delta0^2)/delta0^2 exactly (the thin-layer estimate
 * omega r0^2/delta0^2 of docs/science.md §7.2 is its delta0 << r0 limit).
 * Advection: MUSCL-minmod upwind in x and z; segregation: Engquist-Osher flux of
 * d_s gammadot c(1-c)[A + B(1-c)] on z faces inside the layer; diffusion: central, z only, inside
 * the layer, D = D_coef gammadot dbar^2. Time stepping: SSP-RK2 (Heun) with
 * dt = cfl / max_cell(outflow/V + max|G'|/dz + 2 D_max/dz^2). Hand-written: GSL has no PDE
 * solvers.
 */
#include "continuum_core.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

void gp_continuum_tumbler_params_default(struct gp_continuum_tumbler_params *p)
{
    p->r0 = 7.5;
    p->delta0 = 0.3 * 7.5;
    p->omega = 10.0 * 2.0 * M_PI / 60.0;
    p->d_s = 0.2;
    p->R_d = 1.5;
    p->A = 0.0;
    p->B = 0.0;
    p->c_mean = 0.47;
    p->D_coef = GP_CONTINUUM_D_COEF;
    p->nx = 100;
    p->nz = 50;
    p->init = GP_CONTINUUM_INIT_MIXED;
    p->cfl = 0.45;
}

void gp_continuum_tumbler_destroy(struct gp_continuum_tumbler *s)
{
    if (!s) return;
    free(s->c);
    free(s->active);
    free(s->ux);
    free(s->uz);
    free(s->g_seg);
    free(s->work);
    free(s);
}

static double tumbler_psi(const struct gp_continuum_tumbler *s, double x, double z)
{
    const double r0 = s->p.r0, om = s->p.omega, r2 = x * x + z * z;
    if (r2 >= r0 * r0) return 0.5 * om * r0 * r0;
    double del = s->p.delta0 * sqrt(fmax(0.0, 1.0 - x * x / (r0 * r0)));
    if (z > -del) return s->gammadot * (del * z + 0.5 * z * z) + 0.5 * om * r0 * r0;
    return 0.5 * om * r2;
}

static inline double minmod(double a, double b)
{
    if (a * b <= 0.0) return 0.0;
    return fabs(a) < fabs(b) ? a : b;
}

/* max over c in [0, 1] of |d/dc [c (1-c)(A + B(1-c))]| = |(A+B) - 2(A+2B)c + 3B c^2| */
static double seg_speed(double A, double B)
{
    double a = A + B, b = -2.0 * (A + 2.0 * B), q = 3.0 * B, m = fmax(fabs(a), fabs(a + b + q));
    if (q != 0.0) {
        double cv = -b / (2.0 * q);
        if (cv > 0.0 && cv < 1.0) m = fmax(m, fabs(a + b * cv + q * cv * cv));
    }
    return m;
}

/* dc/dt * V into r for field c */
static void tumbler_rhs(const struct gp_continuum_tumbler *s, const double *c, double *r)
{
    const size_t nx = s->nx, nz = s->nz;
    const double A = s->p.A, B = s->p.B, rd1 = s->p.R_d - 1.0, dz = s->dz;
    const unsigned char *act = s->active;
    memset(r, 0, nx * nz * sizeof *r);
    /* x faces: i = 1..nx-1 between cells i-1 and i */
    for (size_t j = 0; j < nz; j++)
        for (size_t i = 1; i < nx; i++) {
            double U = s->ux[j * (nx + 1) + i];
            if (U == 0.0) continue;
            size_t L = j * nx + i - 1, R = L + 1;
            double cf;
            if (U > 0.0) {
                double sl = (i >= 2 && act[L - 1]) ? minmod(c[L] - c[L - 1], c[R] - c[L]) : 0.0;
                cf = c[L] + 0.5 * sl;
            } else {
                double sl = (i + 1 < nx && act[R + 1]) ? minmod(c[R + 1] - c[R], c[R] - c[L]) : 0.0;
                cf = c[R] - 0.5 * sl;
            }
            double F = U * cf;
            r[L] -= F;
            r[R] += F;
        }
    /* z faces: j = 1..nz-1 between cells j-1 (below) and j (above) */
    for (size_t j = 1; j < nz; j++)
        for (size_t i = 0; i < nx; i++) {
            size_t Lo = (j - 1) * nx + i, Up = Lo + nx;
            if (!act[Lo] || !act[Up]) continue;
            double W = s->uz[j * nx + i], F = 0.0;
            if (W > 0.0) {
                double sl =
                    (j >= 2 && act[Lo - nx]) ? minmod(c[Lo] - c[Lo - nx], c[Up] - c[Lo]) : 0.0;
                F = W * (c[Lo] + 0.5 * sl);
            } else if (W < 0.0) {
                double sl =
                    (j + 1 < nz && act[Up + nx]) ? minmod(c[Up + nx] - c[Up], c[Up] - c[Lo]) : 0.0;
                F = W * (c[Up] - 0.5 * sl);
            }
            double sg = s->g_seg[j * nx + i]; /* dx d_s gammadot, 0 in the bed */
            if (sg > 0.0) {
                F += gp_continuum_eo_flux(sg * (A + B), -sg * (A + 2.0 * B), sg * B, c[Lo], c[Up],
                                          NULL, NULL);
                double h = 1.0 + rd1 * 0.5 * (c[Lo] + c[Up]);
                double Kd = s->p.D_coef * sg / s->p.d_s * s->p.d_s * s->p.d_s / dz; /* dx D / dz */
                F -= Kd * h * h * (c[Up] - c[Lo]);
            }
            r[Lo] -= F;
            r[Up] += F;
        }
}

struct gp_continuum_tumbler *
gp_continuum_tumbler_create(const struct gp_continuum_tumbler_params *p, int *status)
{
    int st = GP_CONTINUUM_OK;
    struct gp_continuum_tumbler *s = NULL;
    if (!p ||
        !(p->r0 > 0 && p->delta0 > 0 && p->delta0 < p->r0 && p->omega > 0 && p->d_s > 0 &&
          p->R_d > 0 && p->D_coef >= 0 && p->cfl > 0 && p->cfl <= 1) ||
        !(p->c_mean >= 0 && p->c_mean <= 1) || !isfinite(p->A) || !isfinite(p->B) || p->nx < 8 ||
        p->nz < 4 || p->init > GP_CONTINUUM_INIT_LARGE_CORE) {
        st = GP_CONTINUUM_EINVAL;
        goto fail;
    }
    s = calloc(1, sizeof *s);
    if (!s) {
        st = GP_CONTINUUM_ENOMEM;
        goto fail;
    }
    s->p = *p;
    const size_t nx = p->nx, nz = p->nz;
    s->nx = nx, s->nz = nz;
    s->dx = 2.0 * p->r0 / (double)nx;
    s->dz = p->r0 / (double)nz;
    s->gammadot = p->omega * (p->r0 * p->r0 - p->delta0 * p->delta0) / (p->delta0 * p->delta0);
    s->c = malloc(nx * nz * sizeof(double));
    s->active = malloc(nx * nz);
    s->ux = malloc((nx + 1) * nz * sizeof(double));
    s->uz = malloc(nx * (nz + 1) * sizeof(double));
    s->g_seg = malloc(nx * (nz + 1) * sizeof(double));
    s->work = malloc(3 * nx * nz * sizeof(double));
    double *psi = malloc((nx + 1) * (nz + 1) * sizeof(double));
    if (!s->c || !s->active || !s->ux || !s->uz || !s->g_seg || !s->work || !psi) {
        free(psi);
        st = GP_CONTINUUM_ENOMEM;
        goto fail;
    }
    const double r0 = p->r0, dx = s->dx, dz = s->dz;
#define XV(i) (-r0 + r0 * 2.0 * (double)(i) / (double)nx)
#define ZV(j) (-r0 + r0 * (double)(j) / (double)nz)
    for (size_t j = 0; j <= nz; j++)
        for (size_t i = 0; i <= nx; i++) psi[j * (nx + 1) + i] = tumbler_psi(s, XV(i), ZV(j));
    for (size_t j = 0; j < nz; j++)
        for (size_t i = 0; i <= nx; i++)
            s->ux[j * (nx + 1) + i] = psi[(j + 1) * (nx + 1) + i] - psi[j * (nx + 1) + i];
    for (size_t j = 0; j <= nz; j++)
        for (size_t i = 0; i < nx; i++) {
            s->uz[j * nx + i] = -(psi[j * (nx + 1) + i + 1] - psi[j * (nx + 1) + i]);
            double xc = XV(i) + 0.5 * dx, zf = ZV(j);
            double del = p->delta0 * sqrt(fmax(0.0, 1.0 - xc * xc / (r0 * r0)));
            s->g_seg[j * nx + i] = (j > 0 && j < nz && zf > -del) ? dx * p->d_s * s->gammadot : 0.0;
        }
    free(psi);
    double rate_max = 0.0;
    const double sspeed = seg_speed(p->A, p->B) * p->d_s * s->gammadot;
    const double Dmax = p->D_coef * s->gammadot * p->d_s * p->d_s * fmax(1.0, p->R_d * p->R_d);
    for (size_t j = 0; j < nz; j++)
        for (size_t i = 0; i < nx; i++) {
            size_t q = j * nx + i;
            unsigned char a = 0;
            for (int di = 0; di < 2; di++)
                for (int dj = 0; dj < 2; dj++) {
                    double x = XV(i + di), z = ZV(j + dj);
                    if (x * x + z * z < r0 * r0) a = 1;
                }
            s->active[q] = a;
            double zc = ZV(j) + 0.5 * dz, xc = XV(i) + 0.5 * dx;
            double out = fmax(0.0, s->ux[j * (nx + 1) + i + 1]) +
                         fmax(0.0, -s->ux[j * (nx + 1) + i]) + fmax(0.0, s->uz[(j + 1) * nx + i]) +
                         fmax(0.0, -s->uz[j * nx + i]);
            double rate = out / (dx * dz);
            if (s->g_seg[j * nx + i] > 0.0 || s->g_seg[(j + 1) * nx + i] > 0.0)
                rate += sspeed / dz + 2.0 * Dmax / (dz * dz);
            if (a && rate > rate_max) rate_max = rate;
            double r2 = xc * xc + zc * zc, c0 = p->c_mean;
            if (p->init == GP_CONTINUUM_INIT_LARGE_CORE) c0 = r2 < p->c_mean * r0 * r0 ? 1.0 : 0.0;
            if (p->init == GP_CONTINUUM_INIT_SMALL_CORE)
                c0 = r2 < (1.0 - p->c_mean) * r0 * r0 ? 0.0 : 1.0;
            s->c[q] = a ? c0 : 0.0;
        }
#undef XV
#undef ZV
    s->dt = rate_max > 0.0 ? p->cfl / rate_max : 1.0 / p->omega;
    if (status) *status = GP_CONTINUUM_OK;
    return s;
fail:
    gp_continuum_tumbler_destroy(s);
    if (status) *status = st;
    return NULL;
}

static void tumbler_step(struct gp_continuum_tumbler *s, double dt)
{
    const size_t N = s->nx * s->nz;
    const double iv = dt / (s->dx * s->dz);
    double *r = s->work, *c1 = s->work + N;
    tumbler_rhs(s, s->c, r);
    for (size_t q = 0; q < N; q++) c1[q] = s->active[q] ? s->c[q] + iv * r[q] : 0.0;
    tumbler_rhs(s, c1, r);
    for (size_t q = 0; q < N; q++)
        if (s->active[q]) s->c[q] = 0.5 * s->c[q] + 0.5 * (c1[q] + iv * r[q]);
}

int gp_continuum_tumbler_advance(struct gp_continuum_tumbler *s, double t_end)
{
    if (!s || !(t_end >= s->t) || !isfinite(t_end)) return GP_CONTINUUM_EINVAL;
    while (s->t < t_end) {
        double dt = s->dt;
        if (s->t + dt >= t_end - 1e-12 * dt) dt = t_end - s->t;
        if (dt <= 0.0) break;
        tumbler_step(s, dt);
        s->t = (dt == s->dt) ? s->t + dt : t_end;
        s->nsteps++;
    }
    return GP_CONTINUUM_OK;
}

double gp_continuum_tumbler_sample(const struct gp_continuum_tumbler *s, double x, double z)
{
    if (!s) return NAN;
    double fi = (x + s->p.r0) / s->dx - 0.5, fj = (z + s->p.r0) / s->dz - 0.5;
    if (fi < 0) fi = 0;
    if (fj < 0) fj = 0;
    if (fi > (double)s->nx - 1) fi = (double)s->nx - 1;
    if (fj > (double)s->nz - 1) fj = (double)s->nz - 1;
    size_t i = (size_t)fi, j = (size_t)fj;
    if (i + 1 >= s->nx) i = s->nx - 2;
    if (j + 1 >= s->nz) j = s->nz - 2;
    double tx = fi - (double)i, tz = fj - (double)j;
    size_t q = j * s->nx + i;
    if (!s->active[q] || !s->active[q + 1] || !s->active[q + s->nx] || !s->active[q + s->nx + 1])
        return NAN;
    return (1 - tz) * ((1 - tx) * s->c[q] + tx * s->c[q + 1]) +
           tz * ((1 - tx) * s->c[q + s->nx] + tx * s->c[q + s->nx + 1]);
}

double gp_continuum_tumbler_core(const struct gp_continuum_tumbler *s, double z_over_r0)
{
    return s ? gp_continuum_tumbler_sample(s, 0.0, z_over_r0 * s->p.r0) : NAN;
}

double gp_continuum_tumbler_mass(const struct gp_continuum_tumbler *s)
{
    double m = 0.0;
    for (size_t q = 0; q < s->nx * s->nz; q++)
        if (s->active[q]) m += s->c[q];
    return m * s->dx * s->dz;
}

int gp_continuum_tumbler_run(const struct gp_continuum_tumbler_params *p, double rotations,
                             size_t nsamples, double *t_rot, double *c_core,
                             struct gp_continuum_tumbler **final)
{
    if (!p || !t_rot || !c_core || nsamples == 0 || !(rotations > 0)) return GP_CONTINUUM_EINVAL;
    int st;
    struct gp_continuum_tumbler *s = gp_continuum_tumbler_create(p, &st);
    if (!s) return st;
    const double period = 2.0 * M_PI / p->omega;
    for (size_t m = 0; m <= nsamples; m++) {
        double tr = rotations * (double)m / (double)nsamples;
        if ((st = gp_continuum_tumbler_advance(s, tr * period))) break;
        t_rot[m] = tr;
        c_core[m] = gp_continuum_tumbler_core(s, -0.3);
    }
    if (final && !st)
        *final = s;
    else
        gp_continuum_tumbler_destroy(s);
    return st;
}
