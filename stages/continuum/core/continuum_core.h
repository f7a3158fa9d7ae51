/*
 * continuum_core.h: pure numerics of the continuum stage (no granpipe headers).
 *
 * Owns: the advection-diffusion-segregation model of docs/science.md §7 on two geometries,
 *   - the bounded heap (§6.1): steady state in the rising, rotated frame, exponential velocity
 *     profile, solved exactly for the steady finite-volume equations by marching in x with a
 *     Newton solve per column (see docs/numerics.md);
 *   - the half-full rotating tumbler (§6.2): time-dependent, lens-shaped flowing layer over a
 *     solid-body bed, explicit SSP-RK2 with an automatic stable time step.
 * Both use finite volumes with velocities derived from a stream function (discretely divergence
 * free), the Engquist-Osher monotone flux for the non-convex advective+segregation flux
 *   G(c) = w c + d_s gammadot c (1-c) [A + B(1-c)],
 * and diffusion D = D_coef gammadot dbar^2, dbar = d_s (1 + (R_d - 1) c), D_coef = 0.042.
 * The heap deposit statistic sigma_hat is computed by gp_fitflux_sigma_profile (fitflux core) so
 * the bin stage and this stage compute it identically.
 *
 * Units: any consistent set (the defaults use cm, s). Concentration c = c_l (large species).
 * Errors: int status, GP_CONTINUUM_OK (0) or a negative enum gp_continuum_status.
 * Ownership: params are borrowed for the call; result arrays are allocated by the solver and
 * released by the matching _release/_destroy function.
 * Thread-safety: all functions are reentrant on distinct objects (no global state; GSL's
 * tridiagonal solver and polynomial root finder do not raise through the error handler here).
 */
#ifndef GP_CONTINUUM_CORE_H
#define GP_CONTINUUM_CORE_H

#include "fitflux_core.h"

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

enum gp_continuum_status {
    GP_CONTINUUM_OK = 0,
    GP_CONTINUUM_EINVAL = -1,  /* bad parameter (non-positive length, grid too small, ...) */
    GP_CONTINUUM_ENOMEM = -2,  /* allocation failed */
    GP_CONTINUUM_ENOCONV = -3, /* Newton iteration of a heap column did not converge */
    GP_CONTINUUM_EGSL = -4     /* a GSL routine returned an error */
};

/* Static lower-case description of a status code. Thread-safe. */
const char *gp_continuum_strerror(int status);

#define GP_CONTINUUM_D_COEF 0.042 /* D = 0.042 gammadot dbar^2 (docs/science.md §7) */

/*
 * Engquist-Osher numerical flux of the cubic G(c) = g1 c + g2 c^2 + g3 c^3 between the state
 * below/left (u) and above/right (v) of a face, positive toward v:
 *   F(u, v) = G+(u) + G-(v),  G+(u) = int_0^u max(G', 0),  G-(v) = int_0^v min(G', 0).
 * Monotone (non-decreasing in u, non-increasing in v) and consistent (F(c, c) = G(c)) for any
 * non-convex cubic. dFdu, dFdv (may be NULL) receive max(G'(u), 0) and min(G'(v), 0).
 * Thread-safe.
 */
double gp_continuum_eo_flux(double g1, double g2, double g3, double u, double v, double *dFdu,
                            double *dFdv);

/* ---- heap ---------------------------------------------------------------------------------- */

struct gp_continuum_heap_params {
    double L;      /* flowing-layer length (x in [0, L]) */
    double delta;  /* flowing-layer thickness (z in [-delta, 0]) */
    double k;      /* exponential decay constant of u(z) (docs/science.md §7.1, A9: 2.3) */
    double q0;     /* 2D flow rate entering the layer at x = 0 (area per time) */
    double d_s;    /* small-particle diameter */
    double R_d;    /* size ratio d_l/d_s (enters dbar only) */
    double A, B;   /* segregation coefficients of the large species */
    double c_feed; /* inflow concentration c_bar_l at x = 0, in [0, 1] */
    double D_coef; /* diffusion prefactor; GP_CONTINUUM_D_COEF */
    size_t nx, nz; /* cells in x and z (>= 2 each) */
};

/* Fig-1-like defaults (cm, s): L 52, delta 1.5, k 2.3, q0 20, d_s 0.15, R_d 2, A = B = 0,
   c_feed 0.2, D_coef 0.042, 200 x 50 cells. Thread-safe. */
void gp_continuum_heap_params_default(struct gp_continuum_heap_params *p);

struct gp_continuum_heap_result {
    size_t nx, nz;
    double *x;     /* nx cell-centre x */
    double *z;     /* nz cell-centre z (z[0] nearest -delta, z[nz-1] nearest 0) */
    double *c;     /* nx*nz field, c[i*nz + j] at (x[i], z[j]) */
    double *c_dep; /* nx deposited concentration: the bottom-face outflow value c[i*nz + 0] */
    double c_bins[GP_FITFLUX_SIGMA_NBINS]; /* c_dep averaged into 50 equal bins over [0, L] */
    struct gp_fitflux_sigma sigma;         /* from c_bins, via gp_fitflux_sigma_profile */
    double flux_in;                        /* q0 c_feed: large-species volume entering per time */
    double flux_out;   /* large-species volume deposited per time (sum over bottom faces) */
    double mass_error; /* (flux_out - flux_in) / flux_in (0 if flux_in = 0) */
    double residual;   /* max |residual| of the discrete steady equations, relative to q0 */
    int newton_iters;  /* largest Newton iteration count over the columns */
};

/*
 * Solves the heap steady state. On success out owns its arrays (free with
 * gp_continuum_heap_result_release); on error out holds no allocation.
 * Errors: EINVAL, ENOMEM, ENOCONV, EGSL. Thread-safe on distinct outputs.
 */
int gp_continuum_heap_solve(const struct gp_continuum_heap_params *p,
                            struct gp_continuum_heap_result *out);

/* Frees the arrays of a heap result and zeroes it. NULL-safe; idempotent. */
void gp_continuum_heap_result_release(struct gp_continuum_heap_result *r);

/* ---- tumbler ------------------------------------------------------------------------------- */

enum gp_continuum_init {
    GP_CONTINUUM_INIT_MIXED = 0,      /* c = c_mean everywhere */
    GP_CONTINUUM_INIT_SMALL_CORE = 1, /* c = 0 inside r < r_c, 1 outside; area fraction c_mean */
    GP_CONTINUUM_INIT_LARGE_CORE = 2  /* c = 1 inside r < r_c, 0 outside; area fraction c_mean */
};

struct gp_continuum_tumbler_params {
    double r0;     /* drum radius; free surface z = 0 through the axis, x in [-r0, r0] */
    double delta0; /* flowing-layer depth at x = 0; lens delta(x) = delta0 sqrt(1 - x^2/r0^2) */
    double omega;  /* rotation rate, rad per time (clockwise: bed moves uphill at the bottom) */
    double d_s, R_d, A, B; /* as for the heap */
    double c_mean;         /* overall concentration c_bar_l */
    double D_coef;         /* GP_CONTINUUM_D_COEF */
    size_t nx, nz;         /* cells over [-r0, r0] x [-r0, 0] (nx >= 8, nz >= 4) */
    enum gp_continuum_init init;
    double cfl; /* fraction of the stability limit used for dt, in (0, 1]; default 0.45 */
};

/* Paper-like defaults (cm, s): r0 7.5, delta0 0.3 r0, omega 10 rpm, d_s 0.2, R_d 1.5, A = B = 0,
   c_mean 0.47, mixed start, 100 x 50 cells, cfl 0.45. Thread-safe. */
void gp_continuum_tumbler_params_default(struct gp_continuum_tumbler_params *p);

/* Tumbler state. Fields are read-only for callers. */
struct gp_continuum_tumbler {
    struct gp_continuum_tumbler_params p;
    size_t nx, nz;
    double dx, dz;
    double gammadot;       /* uniform layer shear rate omega (r0^2 - delta0^2)/delta0^2 */
    double t;              /* current time */
    double dt;             /* time step in use (automatic, fixed per run) */
    unsigned long nsteps;  /* steps taken */
    double *c;             /* nx*nz, c[j*nx + i] at x = -r0 + (i+0.5)dx, z = -r0 + (j+0.5)dz */
    unsigned char *active; /* 1 where the cell carries material (any vertex inside the drum) */
    /* private below */
    double *ux, *uz; /* face volume fluxes per unit depth */
    double *g_seg;   /* d_s gammadot at z faces (0 in the bed) */
    double *work;    /* RK stage buffers */
};

/*
 * Creates a tumbler solver with the initial field and the automatic time step
 *   dt = cfl / max_cells( sum_out|U|/V + max|dG/dc|/dz + 2 D_max/dz^2 ).
 * Returns NULL on error with *status set (status may be NULL). Free with
 * gp_continuum_tumbler_destroy. Thread-safe.
 */
struct gp_continuum_tumbler *
gp_continuum_tumbler_create(const struct gp_continuum_tumbler_params *p, int *status);

/* Frees a tumbler solver. NULL-safe. */
void gp_continuum_tumbler_destroy(struct gp_continuum_tumbler *s);

/* Advances to time t_end (>= current t); the last step is shortened to land on t_end.
   Errors: EINVAL. Not thread-safe on the same object. */
int gp_continuum_tumbler_advance(struct gp_continuum_tumbler *s, double t_end);

/* Bilinear c at (x, z) over active cells (NaN outside the material). Thread-safe (reads only). */
double gp_continuum_tumbler_sample(const struct gp_continuum_tumbler *s, double x, double z);

/* c on x = 0 at z = z_over_r0 * r0 (the paper's core point is -0.3). */
double gp_continuum_tumbler_core(const struct gp_continuum_tumbler *s, double z_over_r0);

/* Total large-species volume per unit depth, sum over active cells of c dx dz. */
double gp_continuum_tumbler_mass(const struct gp_continuum_tumbler *s);

/*
 * Convenience: runs `rotations` revolutions from the initial state, sampling the core
 * concentration at z/r0 = -0.3 at nsamples + 1 equally spaced times t_rot[m] = m rotations/nsamples
 * (in revolutions, t omega / 2 pi). Arrays are caller-allocated with nsamples + 1 entries.
 * If final is not NULL it receives the solver (caller destroys); otherwise it is destroyed.
 * Errors: as create/advance.
 */
int gp_continuum_tumbler_run(const struct gp_continuum_tumbler_params *p, double rotations,
                             size_t nsamples, double *t_rot, double *c_core,
                             struct gp_continuum_tumbler **final);

#ifdef __cplusplus
}
#endif

#endif /* GP_CONTINUUM_CORE_H */
