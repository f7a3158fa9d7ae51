/*
 * continuum_heap.c: steady heap solver (docs/science.md §7.1).
 *
 * Discretisation: cell-centred finite volumes on nx x nz cells over [0, L] x [-delta, 0]. Face
 * volume fluxes come from the stream function
 *   psi(x, z) = q0 (1 - x/L) (e^{k z/delta} - 1) / (1 - e^{-k})
 * (u = dpsi/dz, w = -dpsi/dx), so every cell is exactly divergence free and the x = L face and
 * the free surface carry no flux. x-advection is first-order upwind (u > 0 for x < L) and there
 * is no streamwise diffusion, so the steady equations of column i involve only columns i-1 and i:
 *   U_{i-1/2,j} c_{i-1,j} - U_{i+1/2,j} c_{i,j} - (F_{j+1/2} - F_{j-1/2}) = 0,
 * with F the z-flux: Engquist-Osher for G(c) = W c + dx d_s gammadot c f(c) plus central
 * diffusion with D(c) = D_coef gammadot d_s^2 (1 + (R_d-1)c)^2 at the face. Top face: F = 0;
 * bottom face: advective outflow W c_{i,0} only (the BC of §6.1). Each column is solved with
 * Newton's method (analytic tridiagonal Jacobian, gsl_linalg_solve_tridiag). This gives the
 * exact steady state of the FV scheme without a pseudo-time march.
 */
#include "continuum_core.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void gp_continuum_heap_params_default(struct gp_continuum_heap_params *p)
{
    p->L = 52.0;
    p->delta = 1.5;
    p->k = 2.3;
    p->q0 = 20.0;
    p->d_s = 0.15;
    p->R_d = 2.0;
    p->A = 0.0;
    p->B = 0.0;
    p->c_feed = 0.2;
    p->D_coef = GP_CONTINUUM_D_COEF;
    p->nx = 200;
    p->nz = 50;
}

void gp_continuum_heap_result_release(struct gp_continuum_heap_result *r)
{
    if (!r) return;
    free(r->x);
    free(r->z);
    free(r->c);
    free(r->c_dep);
    memset(r, 0, sizeof *r);
}

struct heap_ctx {
    const struct gp_continuum_heap_params *p;
    double dx, dz, ek;
};

static double heap_psi(const struct heap_ctx *h, double xf, double z)
{
    const struct gp_continuum_heap_params *p = h->p;
    return p->q0 * (1.0 - xf) * (expm1(p->k * z / p->delta)) / h->ek;
}

static double heap_gammadot(const struct heap_ctx *h, double x, double z)
{
    const struct gp_continuum_heap_params *p = h->p;
    return p->k * p->k * p->q0 / (p->delta * p->delta * h->ek) * (1.0 - x / p->L) *
           exp(p->k * z / p->delta);
}

int gp_continuum_heap_solve(const struct gp_continuum_heap_params *p,
                            struct gp_continuum_heap_result *out)
{
    if (!p || !out) return GP_CONTINUUM_EINVAL;
    memset(out, 0, sizeof *out);
    if (!(p->L > 0 && p->delta > 0 && p->k > 0 && p->q0 > 0 && p->d_s > 0 && p->R_d > 0) ||
        !(p->c_feed >= 0 && p->c_feed <= 1) || !isfinite(p->A) || !isfinite(p->B) ||
        !(p->D_coef >= 0) || p->nx < 2 || p->nz < 2)
        return GP_CONTINUUM_EINVAL;
    const size_t nx = p->nx, nz = p->nz;
    struct heap_ctx h = {p, p->L / (double)nx, p->delta / (double)nz, -expm1(-p->k)};

    int st = GP_CONTINUUM_OK;
    out->nx = nx;
    out->nz = nz;
    out->x = malloc(nx * sizeof(double));
    out->z = malloc(nz * sizeof(double));
    out->c = malloc(nx * nz * sizeof(double));
    out->c_dep = malloc(nx * sizeof(double));
    /* per-column work: fluxes, coefficients and the tridiagonal system */
    double *wbuf = malloc((14 * nz + 2) * sizeof(double));
    gsl_vector *vd = gsl_vector_alloc(nz), *va = gsl_vector_alloc(nz - 1),
               *vb = gsl_vector_alloc(nz - 1), *vr = gsl_vector_alloc(nz),
               *vx = gsl_vector_alloc(nz);
    if (!out->x || !out->z || !out->c || !out->c_dep || !wbuf || !vd || !va || !vb || !vr || !vx) {
        st = GP_CONTINUUM_ENOMEM;
        goto done;
    }
    double *zf = wbuf;         /* nz+1 face z */
    double *Uin = zf + nz + 1; /* nz inflow face fluxes (face i-1/2) */
    double *Uout = Uin + nz;   /* nz outflow face fluxes (face i+1/2) */
    double *W = Uout + nz;     /* nz+1 vertical face volume fluxes (per column) */
    double *g1 = W + nz + 1, *g2 = g1 + nz, *g3 = g2 + nz; /* EO cubic per interior face */
    double *Kd = g3 + nz; /* dx D_coef gammadot d_s^2 / dz per interior face */
    double *cold = Kd + nz, *cc = cold + nz, *R = cc + nz;
    double *Jd = R + nz, *Ja = Jd + nz; /* diag, above; below stored in Jb */
    double *Jb = Ja + nz;

    for (size_t i = 0; i < nx; i++) out->x[i] = ((double)i + 0.5) * h.dx;
    for (size_t j = 0; j <= nz; j++) zf[j] = -p->delta + p->delta * (double)j / (double)nz;
    zf[nz] = 0.0;
    for (size_t j = 0; j < nz; j++) out->z[j] = 0.5 * (zf[j] + zf[j + 1]);
    for (size_t j = 0; j < nz; j++) cold[j] = p->c_feed;
    const double rd1 = p->R_d - 1.0, A = p->A, B = p->B;
    double resmax = 0.0;
    int itmax = 0;

    for (size_t i = 0; i < nx; i++) {
        double xl = (double)i / (double)nx, xr = (double)(i + 1) / (double)nx; /* x/L of faces */
        double xc = out->x[i];
        for (size_t j = 0; j < nz; j++) {
            Uin[j] = heap_psi(&h, xl, zf[j + 1]) - heap_psi(&h, xl, zf[j]);
            Uout[j] = heap_psi(&h, xr, zf[j + 1]) - heap_psi(&h, xr, zf[j]);
        }
        for (size_t j = 0; j <= nz; j++)
            W[j] = -(heap_psi(&h, xr, zf[j]) - heap_psi(&h, xl, zf[j]));
        for (size_t j = 0; j + 1 < nz; j++) { /* interior face j+1/2 at zf[j+1] */
            double s = h.dx * p->d_s * heap_gammadot(&h, xc, zf[j + 1]);
            g1[j] = W[j + 1] + s * (A + B);
            g2[j] = -s * (A + 2.0 * B);
            g3[j] = s * B;
            Kd[j] = h.dx * p->D_coef * heap_gammadot(&h, xc, zf[j + 1]) * p->d_s * p->d_s / h.dz;
        }
        memcpy(cc, cold, nz * sizeof *cc);
        int it, conv = 0;
        for (it = 1; it <= 60; it++) {
            /* residual R_j and Jacobian; R_j = in - out - F_{j+1/2} + F_{j-1/2} */
            for (size_t j = 0; j < nz; j++) {
                R[j] = Uin[j] * cold[j] - Uout[j] * cc[j];
                Jd[j] = -Uout[j];
                Ja[j] = Jb[j] = 0.0;
            }
            R[0] += W[0] * cc[0]; /* bottom outflow, W[0] < 0 */
            Jd[0] += W[0];
            for (size_t j = 0; j + 1 < nz; j++) {
                double cl = cc[j], cu = cc[j + 1], dl, du;
                double F = gp_continuum_eo_flux(g1[j], g2[j], g3[j], cl, cu, &dl, &du);
                double cm = 0.5 * (cl + cu), hh = 1.0 + rd1 * cm;
                double Dk = Kd[j] * hh * hh,
                       dDk = Kd[j] * 2.0 * hh * rd1 * 0.5; /* d/dc_l = d/dc_u */
                F -= Dk * (cu - cl);
                dl += Dk - dDk * (cu - cl);
                du += -Dk - dDk * (cu - cl);
                R[j] -= F;
                R[j + 1] += F;
                Jd[j] -= dl;
                Ja[j] -= du; /* dR_j/dc_{j+1} */
                Jb[j] += dl; /* dR_{j+1}/dc_j */
                Jd[j + 1] += du;
            }
            double rn = 0.0;
            for (size_t j = 0; j < nz; j++) rn = fmax(rn, fabs(R[j]));
            for (size_t j = 0; j < nz; j++) {
                gsl_vector_set(vd, j, Jd[j]);
                gsl_vector_set(vr, j, -R[j]);
                if (j + 1 < nz) {
                    gsl_vector_set(va, j, Ja[j]);
                    gsl_vector_set(vb, j, Jb[j]);
                }
            }
            gsl_error_handler_t *old = gsl_set_error_handler_off();
            int gst = gsl_linalg_solve_tridiag(vd, va, vb, vr, vx);
            gsl_set_error_handler(old);
            if (gst) {
                st = GP_CONTINUUM_EGSL;
                goto done;
            }
            double dmax = 0.0;
            for (size_t j = 0; j < nz; j++) {
                double d = gsl_vector_get(vx, j);
                cc[j] += d;
                dmax = fmax(dmax, fabs(d));
            }
            if (dmax < 1e-14 || rn < 1e-16 * p->q0) {
                conv = 1;
                break;
            }
        }
        if (!conv) {
            st = GP_CONTINUUM_ENOCONV;
            goto done;
        }
        if (it > itmax) itmax = it;
        /* final residual (for the report) */
        for (size_t j = 0; j < nz; j++) R[j] = Uin[j] * cold[j] - Uout[j] * cc[j];
        R[0] += W[0] * cc[0];
        for (size_t j = 0; j + 1 < nz; j++) {
            double cl = cc[j], cu = cc[j + 1], hh = 1.0 + rd1 * 0.5 * (cl + cu);
            double F = gp_continuum_eo_flux(g1[j], g2[j], g3[j], cl, cu, NULL, NULL) -
                       Kd[j] * hh * hh * (cu - cl);
            R[j] -= F;
            R[j + 1] += F;
        }
        for (size_t j = 0; j < nz; j++) resmax = fmax(resmax, fabs(R[j]) / p->q0);
        memcpy(out->c + i * nz, cc, nz * sizeof *cc);
        out->c_dep[i] = cc[0];
        out->flux_out += -W[0] * cc[0];
        memcpy(cold, cc, nz * sizeof *cc);
    }
    out->flux_in = 0.0;
    for (size_t j = 0; j < nz; j++)
        out->flux_in += (heap_psi(&h, 0.0, zf[j + 1]) - heap_psi(&h, 0.0, zf[j])) * p->c_feed;
    out->mass_error = out->flux_in > 0 ? (out->flux_out - out->flux_in) / out->flux_in : 0.0;
    out->residual = resmax;
    out->newton_iters = itmax;

    /* 50 equal bins over [0, L]: overlap-weighted mean of c_dep (deposition is uniform in x) */
    const size_t nb = GP_FITFLUX_SIGMA_NBINS;
    for (size_t k = 0; k < nb; k++) {
        double b0 = (double)k / (double)nb, b1 = (double)(k + 1) / (double)nb, s = 0.0, w = 0.0;
        size_t i0 = (size_t)floor(b0 * (double)nx);
        for (size_t i = i0; i < nx; i++) {
            double a0 = (double)i / (double)nx, a1 = (double)(i + 1) / (double)nx;
            if (a0 >= b1) break;
            double ov = fmin(a1, b1) - fmax(a0, b0);
            if (ov <= 0) continue;
            s += ov * out->c_dep[i];
            w += ov;
        }
        double v = s / w;
        out->c_bins[k] = v < 0.0 ? 0.0 : (v > 1.0 ? 1.0 : v); /* guard round-off only */
    }
    st = gp_fitflux_sigma_profile(out->c_bins, nb, &out->sigma) ? GP_CONTINUUM_EINVAL
                                                                : GP_CONTINUUM_OK;
done:
    gsl_vector_free(vx);
    gsl_vector_free(vr);
    gsl_vector_free(vb);
    gsl_vector_free(va);
    gsl_vector_free(vd);
    free(wbuf);
    if (st) gp_continuum_heap_result_release(out);
    return st;
}
