/*
 * sim.c: the simulation handle: parameters, creation and destruction, species, particle storage
 * (growth, insertion, kind changes), accessors and error reporting.
 */
#include "engine_int.h"

#include <math.h>
#include <omp.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *gp_dem_strerror(int status)
{
    switch (status) {
    case GP_DEM_OK:
        return "success";
    case GP_DEM_EINVAL:
        return "invalid argument";
    case GP_DEM_ENOMEM:
        return "out of memory";
    case GP_DEM_EIO:
        return "input/output error";
    case GP_DEM_EFORMAT:
        return "bad checkpoint format";
    case GP_DEM_EFULL:
        return "table full";
    case GP_DEM_EPLACE:
        return "could not place all particles";
    default:
        return "unknown status";
    }
}

int gp__error(struct gp_dem *sim, int status, const char *fmt, ...)
{
    if (sim) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(sim->errmsg, sizeof sim->errmsg, fmt, ap);
        va_end(ap);
    }
    return status;
}

const char *gp_dem_errmsg(const struct gp_dem *sim)
{
    return sim ? sim->errmsg : "";
}

void gp_dem_params_default(struct gp_dem_params *p)
{
    memset(p, 0, sizeof *p);
    p->dt = 2.5e-5;
    p->t_c = 5e-4;
    p->e = 0.2;
    p->mu = 0.4;
    p->kt_ratio = 2.0 / 7.0;
    p->gt_ratio = 0.0;
    p->mu_roll = 0.0;
    p->clip_normal = 0;
    p->integrator = GP_DEM_SYMPLECTIC_EULER;
    p->gravity[2] = -9.81;
    p->skin = 0.0;
    for (int k = 0; k < 3; k++) {
        p->box_lo[k] = 0.0;
        p->box_hi[k] = 1.0;
    }
    p->nthreads = 0;
    p->seed = 1;
}

static int check_params(struct gp_dem *sim, const struct gp_dem_params *p)
{
    if (!(p->dt > 0) || !(p->t_c > 0) || !(p->e > 0 && p->e <= 1) || !(p->mu >= 0) ||
        !(p->kt_ratio >= 0) || !(p->gt_ratio >= 0) || !(p->mu_roll >= 0) || !(p->skin >= 0))
        return gp__error(sim, GP_DEM_EINVAL, "invalid contact or time-step parameter");
    if (p->integrator != GP_DEM_SYMPLECTIC_EULER && p->integrator != GP_DEM_VELOCITY_VERLET)
        return gp__error(sim, GP_DEM_EINVAL, "unknown integrator %d", p->integrator);
    for (int k = 0; k < 3; k++)
        if (!(p->box_hi[k] > p->box_lo[k]))
            return gp__error(sim, GP_DEM_EINVAL, "empty box along axis %d", k);
    if (p->nthreads < 0 || p->nthreads > 64)
        return gp__error(sim, GP_DEM_EINVAL, "nthreads %d out of 0..64", p->nthreads);
    return GP_DEM_OK;
}

int gp__threads_of(int nthreads)
{
    int t = nthreads > 0 ? nthreads : omp_get_max_threads();
    if (t > 64) t = 64;
    if (t < 1) t = 1;
    return t;
}

struct gp_dem *gp_dem_create(const struct gp_dem_params *p, int *status)
{
    struct gp_dem *sim = calloc(1, sizeof *sim);
    int rc;
    if (!sim) {
        if (status) *status = GP_DEM_ENOMEM;
        return NULL;
    }
    if ((rc = check_params(sim, p)) != GP_DEM_OK) {
        free(sim);
        if (status) *status = rc;
        return NULL;
    }
    sim->p = *p;
    gp__rng_seed(&sim->rng, p->seed);
    sim->nthreads = gp__threads_of(p->nthreads);
    sim->need_rebuild = 1;
    if (status) *status = GP_DEM_OK;
    return sim;
}

/* Every array of the list fits the sort's scratch, which is one of them. */
#define GP__FITS(m, k, fl)                                                                         \
    _Static_assert((k) * sizeof((struct gp_dem *)0)->m[0] <= GP__PA_MAX_BYTES, #m " too wide");
#define GP__FITS_W(m, k, fl)                                                                       \
    _Static_assert((k) * sizeof((struct gp_dem *)0)->m[0][0] <= GP__PA_MAX_BYTES, #m " too wide");
GP__PARTICLE_ARRAYS(GP__FITS, GP__FITS_W)
_Static_assert(3 * sizeof(double) == GP__PA_MAX_BYTES, "the scratch holds the widest array");
#define GP__COUNT(m, k, fl)   +1
#define GP__COUNT_W(m, k, fl) +GP_DEM_MAX_WALLS
_Static_assert(0 GP__PARTICLE_ARRAYS(GP__COUNT, GP__COUNT_W) <= GP__PARRAYS_MAX,
               "GP__PARRAYS_MAX holds the list");

size_t gp__parrays(struct gp_dem *sim, int nwalls, struct gp__parray *a)
{
    size_t n = 0;
#define GP__ONE(m, k, fl) a[n++] = (struct gp__parray){(void **)&sim->m, (k) * sizeof *sim->m, fl};
#define GP__PER_WALL(m, k, fl)                                                                     \
    for (int w_ = 0; w_ < nwalls; w_++)                                                            \
        a[n++] = (struct gp__parray){(void **)&sim->m[w_], (k) * sizeof *sim->m[w_], fl};
    GP__PARTICLE_ARRAYS(GP__ONE, GP__PER_WALL)
#undef GP__ONE
#undef GP__PER_WALL
    return n;
}

void gp_dem_destroy(struct gp_dem *sim)
{
    if (!sim) return;
    struct gp__parray a[GP__PARRAYS_MAX];
    const size_t na = gp__parrays(sim, GP_DEM_MAX_WALLS, a); /* every wall's, allocated or not */
    for (size_t k = 0; k < na; k++) free(*a[k].p);
    for (int k = 0; k < 64; k++) {
        free(sim->th[k].buf);
        free(sim->th[k].tmp_j);
        free(sim->th[k].tmp_img);
    }
    free(sim->index_of);
    free(sim->nb_i);
    free(sim->nb_j);
    free(sim->nb_img);
    free(sim->nb_hist);
    free(sim->ob_j);
    free(sim->ob_img);
    free(sim->ob_hist);
    free(sim->grid.rank);
    free(sim->grid.slabs);
    free(sim->grid.start);
    free(sim->ins_head);
    free(sim->ins_next);
    free(sim->col_h);
    free(sim);
}

static int grow(void **ptr, size_t elem, size_t n)
{
    void *q = realloc(*ptr, elem * (n ? n : 1));
    if (!q) return GP_DEM_ENOMEM;
    *ptr = q;
    return GP_DEM_OK;
}

/* Grow every per-particle array (GP__PARTICLE_ARRAYS, with the wall histories of walls
 * 0..nwalls-1) and the thread buffers to hold at least n particles (capacity doubles). */
int gp__ensure_particles(struct gp_dem *sim, size_t n)
{
    if (n <= sim->cap) return GP_DEM_OK;
    size_t cap = sim->cap ? sim->cap : 256;
    while (cap < n) cap *= 2;
    struct gp__parray a[GP__PARRAYS_MAX];
    const size_t na = gp__parrays(sim, sim->nwalls, a);
    int rc = GP_DEM_OK;
    for (size_t k = 0; k < na && !rc; k++)
        rc = grow(a[k].p, a[k].elem, cap + (a[k].flags & GP__PA_ROW ? 1 : 0));
    for (int k = 0; k < sim->nthreads && !rc; k++)
        rc = grow((void **)&sim->th[k].buf, 6 * sizeof *sim->th[k].buf, cap);
    if (rc) return gp__error(sim, rc, "cannot grow particle storage to %zu", cap);
    if (sim->cap == 0) sim->nb_start[0] = 0;
    /* zero the new slots of the arrays that want it and of the force buffers (zero outside the
     * pair pass) */
    for (size_t k = 0; k < na; k++)
        if (a[k].flags & GP__PA_ZERO)
            memset((char *)*a[k].p + a[k].elem * sim->cap, 0, a[k].elem * (cap - sim->cap));
    for (int k = 0; k < sim->nthreads; k++)
        memset(sim->th[k].buf + 6 * sim->cap, 0, 6 * sizeof *sim->th[k].buf * (cap - sim->cap));
    sim->cap = cap;
    return GP_DEM_OK;
}

int gp__ensure_ids(struct gp_dem *sim, size_t n)
{
    if (n <= sim->id_cap) return GP_DEM_OK;
    size_t cap = sim->id_cap ? sim->id_cap : 256;
    while (cap < n) cap *= 2;
    if (grow((void **)&sim->index_of, sizeof(int32_t), cap))
        return gp__error(sim, GP_DEM_ENOMEM, "cannot grow the id table to %zu", cap);
    for (size_t k = sim->id_cap; k < cap; k++) sim->index_of[k] = -1;
    sim->id_cap = cap;
    return GP_DEM_OK;
}

int gp_dem_reserve(struct gp_dem *sim, size_t n)
{
    int rc = gp__ensure_particles(sim, n);
    if (!rc) rc = gp__ensure_ids(sim, sim->next_id + (n > sim->n ? n - sim->n : 0));
    return rc;
}

int gp_dem_threads_set(struct gp_dem *sim, int nthreads)
{
    if (nthreads < 0 || nthreads > 64)
        return gp__error(sim, GP_DEM_EINVAL, "nthreads %d out of 0..64", nthreads);
    sim->p.nthreads = nthreads;
    return gp__threads_use(sim, gp__threads_of(nthreads), 1);
}

int gp__threads_use(struct gp_dem *sim, int t, int reset)
{
    const size_t cap = sim->cap ? sim->cap : 1;
    for (int k = 0; k < t; k++) /* first all buffers, so that a failure changes nothing */
        if (grow((void **)&sim->th[k].buf, 6 * sizeof *sim->th[k].buf, cap))
            return gp__error(sim, GP_DEM_ENOMEM, "cannot allocate thread buffers");
    /* the two largest displacements since the rebuild, which the next step's rebuild test
     * reads from the threads of the team, into thread 0 (a new team must see the same) */
    double d[2];
    gp__max_disp2(sim, d);
    for (int k = 0; k < 64; k++) sim->th[k].max_disp2 = sim->th[k].max_disp2b = 0;
    sim->th[0].max_disp2 = d[0];
    sim->th[0].max_disp2b = d[1];
    sim->nthreads = t;
    for (int k = 0; k < t; k++) {
        if (reset) {
            sim->th[k].time = (struct gp_dem_thread_time){0, 0, 0};
            sim->th[k].pair_m = sim->th[k].integ_m = (struct gp__meter){0, 0, 0};
        }
        memset(sim->th[k].buf, 0, 6 * sizeof *sim->th[k].buf * cap);
    }
    if (sim->resolved) gp__partition_run(sim);
    return GP_DEM_OK;
}

int gp_dem_gravity_set(struct gp_dem *sim, const double g[3])
{
    for (int k = 0; k < 3; k++)
        if (!isfinite(g[k])) return gp__error(sim, GP_DEM_EINVAL, "gravity is not finite");
    for (int k = 0; k < 3; k++) sim->p.gravity[k] = g[k];
    return GP_DEM_OK;
}

const struct gp_dem_params *gp_dem_params_get(const struct gp_dem *sim)
{
    return &sim->p;
}

int gp_dem_species_add(struct gp_dem *sim, double diameter, double density)
{
    if (sim->nspecies >= GP_DEM_MAX_SPECIES)
        return gp__error(sim, GP_DEM_EFULL, "more than %d species", GP_DEM_MAX_SPECIES);
    if (!(diameter > 0) || !(density > 0))
        return gp__error(sim, GP_DEM_EINVAL, "species needs diameter > 0 and density > 0");
    if (sim->resolved) {
        double hmin = sim->grid.h[0];
        for (int k = 1; k < 3; k++)
            if (sim->grid.h[k] < hmin) hmin = sim->grid.h[k];
        if (diameter + sim->p.skin > GP__REACH * hmin)
            return gp__error(sim, GP_DEM_EINVAL,
                             "species larger than the cell grid of a running sim");
    }
    sim->sp_diam[sim->nspecies] = diameter;
    sim->sp_rho[sim->nspecies] = density;
    sim->nspecies++;
    if (sim->resolved) gp__fix_setup(sim); /* between steps: the buffers are zero */
    return sim->nspecies - 1;
}

int gp_dem_species_count(const struct gp_dem *sim)
{
    return sim->nspecies;
}

double gp_dem_species_diameter(const struct gp_dem *sim, int s)
{
    return s >= 0 && s < sim->nspecies ? sim->sp_diam[s] : 0.0;
}

double gp_dem_species_density(const struct gp_dem *sim, int s)
{
    return s >= 0 && s < sim->nspecies ? sim->sp_rho[s] : 0.0;
}

double gp_dem_species_spread(const struct gp_dem *sim, int s)
{
    return s >= 0 && s < sim->nspecies ? sim->sp_spread[s] : 0.0;
}

int gp_dem_species_spread_set(struct gp_dem *sim, int s, double f)
{
    if (s < 0 || s >= sim->nspecies)
        return gp__error(sim, GP_DEM_EINVAL, "species %d does not exist", s);
    if (!(f >= 0 && f < 0.5))
        return gp__error(sim, GP_DEM_EINVAL, "size spread %g outside [0, 0.5)", f);
    if (sim->resolved) {
        double hmin = sim->grid.h[0];
        for (int k = 1; k < 3; k++)
            if (sim->grid.h[k] < hmin) hmin = sim->grid.h[k];
        if (sim->sp_diam[s] * (1 + f) + sim->p.skin > GP__REACH * hmin)
            return gp__error(sim, GP_DEM_EINVAL,
                             "size spread makes species %d larger than the cell grid", s);
    }
    sim->sp_spread[s] = f;
    if (sim->resolved) gp__fix_setup(sim); /* between steps: the buffers are zero */
    return GP_DEM_OK;
}

double gp__dmax(const struct gp_dem *sim)
{
    double dmax = 0;
    for (int s = 0; s < sim->nspecies; s++) {
        const double d = sim->sp_diam[s] * (1 + sim->sp_spread[s]);
        if (d > dmax) dmax = d;
    }
    return dmax;
}

void gp_dem_sphere_mass(double radius, double density, double *mass, double *inertia)
{
    const double d = 2.0 * radius, m = density * M_PI / 6.0 * d * d * d;
    if (mass) *mass = m;
    if (inertia) *inertia = 0.4 * m * radius * radius; /* solid sphere I = 2/5 m r^2 */
}

void gp__set_inertia(struct gp_dem *sim, size_t i)
{
    if (sim->kind[i] == GP_DEM_MOBILE) {
        double m, I;
        gp_dem_sphere_mass(sim->rad[i], sim->sp_rho[sim->sp[i]], &m, &I);
        sim->invm[i] = 1.0 / m;
        sim->invI[i] = 1.0 / I;
    } else {
        sim->invm[i] = 0.0;
        sim->invI[i] = 0.0;
    }
}

int gp__add_raw(struct gp_dem *sim, int s, double diam, const double x[3], const double v[3],
                int kind, int motion, uint32_t *id)
{
    if (s < 0 || s >= sim->nspecies)
        return gp__error(sim, GP_DEM_EINVAL, "species %d does not exist", s);
    if (!isfinite(x[0]) || !isfinite(x[1]) || !isfinite(x[2]))
        return gp__error(sim, GP_DEM_EINVAL, "particle position is not finite");
    if (sim->next_id == UINT32_MAX) return gp__error(sim, GP_DEM_EFULL, "particle ids exhausted");
    int rc = gp__ensure_particles(sim, sim->n + 1);
    if (!rc) rc = gp__ensure_ids(sim, (size_t)sim->next_id + 1);
    if (rc) return rc;
    size_t i = sim->n++;
    struct gp__parray a[GP__PARRAYS_MAX];
    const size_t na = gp__parrays(sim, sim->nwalls, a);
    for (size_t k = 0; k < na; k++) /* all state zero, then what is not */
        if (a[k].flags & GP__PA_STATE) memset((char *)*a[k].p + a[k].elem * i, 0, a[k].elem);
    for (int k = 0; k < 3; k++) {
        sim->x[3 * i + k] = x[k];
        sim->x0[3 * i + k] = x[k];
        sim->v[3 * i + k] = v ? v[k] : 0.0;
    }
    sim->sp[i] = (uint8_t)s;
    sim->kind[i] = (uint8_t)kind;
    sim->motion[i] = (uint8_t)motion;
    sim->wnear[i] = UINT16_MAX; /* every wall until the next rebuild */
    sim->id[i] = sim->next_id;
    sim->index_of[sim->next_id] = (int32_t)i;
    sim->rad[i] = 0.5 * (diam > 0 ? diam : sim->sp_diam[s]);
    gp__set_inertia(sim, i);
    sim->nb_start[sim->n] = sim->nb_start[sim->n - 1]; /* empty row until the next rebuild */
    if (id) *id = sim->next_id;
    sim->next_id++;
    sim->need_rebuild = 1;
    return GP_DEM_OK;
}

int gp_dem_particle_add(struct gp_dem *sim, int s, const double x[3], const double v[3],
                        uint32_t *id)
{
    return gp__add_raw(sim, s, 0.0, x, v, GP_DEM_MOBILE, 0, id);
}

int gp_dem_particle_add_sized(struct gp_dem *sim, int s, double diameter, const double x[3],
                              const double v[3], uint32_t *id)
{
    if (s < 0 || s >= sim->nspecies)
        return gp__error(sim, GP_DEM_EINVAL, "species %d does not exist", s);
    const double d = sim->sp_diam[s], f = sim->sp_spread[s], tol = 1e-12 * d;
    if (!(diameter >= d * (1 - f) - tol && diameter <= d * (1 + f) + tol))
        return gp__error(sim, GP_DEM_EINVAL, "diameter %g outside species %d's range %g..%g",
                         diameter, s, d * (1 - f), d * (1 + f));
    return gp__add_raw(sim, s, diameter, x, v, GP_DEM_MOBILE, 0, id);
}

int gp_dem_particle_kind_set(struct gp_dem *sim, uint32_t id, int kind)
{
    long i = gp_dem_index_of(sim, id);
    if (i < 0) return gp__error(sim, GP_DEM_EINVAL, "no particle with id %u", id);
    if (kind != GP_DEM_MOBILE && kind != GP_DEM_FROZEN)
        return gp__error(sim, GP_DEM_EINVAL, "kind must be mobile or frozen");
    if (sim->kind[i] == GP_DEM_DRIVEN)
        return gp__error(sim, GP_DEM_EINVAL, "particle %u is driven by a motion", id);
    if (sim->kind[i] == kind) return GP_DEM_OK;
    sim->kind[i] = (uint8_t)kind;
    if (kind == GP_DEM_FROZEN)
        for (int k = 0; k < 3; k++) sim->v[3 * i + k] = sim->w[3 * i + k] = 0.0;
    sim->slow[i] = 0.0;
    gp__set_inertia(sim, (size_t)i);
    sim->need_rebuild = 1; /* fixed-fixed pairs are left out of the list */
    return GP_DEM_OK;
}

int gp_dem_particle_state_set(struct gp_dem *sim, uint32_t id, const double x[3], const double v[3],
                              const double omega[3])
{
    long i = gp_dem_index_of(sim, id);
    if (i < 0) return gp__error(sim, GP_DEM_EINVAL, "no particle with id %u", id);
    for (int k = 0; k < 3; k++) {
        if (x) sim->x[3 * i + k] = x[k];
        if (v) sim->v[3 * i + k] = v[k];
        if (omega) sim->w[3 * i + k] = omega[k];
    }
    if (x) sim->need_rebuild = 1;
    return GP_DEM_OK;
}

size_t gp_dem_count(const struct gp_dem *sim)
{
    return sim->n;
}

size_t gp_dem_count_kind(const struct gp_dem *sim, int kind)
{
    size_t c = 0;
    for (size_t i = 0; i < sim->n; i++) c += sim->kind[i] == kind;
    return c;
}

long gp_dem_index_of(const struct gp_dem *sim, uint32_t id)
{
    if (id >= sim->id_cap) return -1;
    return sim->index_of[id];
}

const double *gp_dem_positions(const struct gp_dem *sim)
{
    return sim->x;
}
const double *gp_dem_velocities(const struct gp_dem *sim)
{
    return sim->v;
}
const double *gp_dem_omegas(const struct gp_dem *sim)
{
    return sim->w;
}
const double *gp_dem_forces(const struct gp_dem *sim)
{
    return sim->f;
}
const double *gp_dem_radii(const struct gp_dem *sim)
{
    return sim->rad;
}
const uint8_t *gp_dem_species_ids(const struct gp_dem *sim)
{
    return sim->sp;
}
const uint8_t *gp_dem_kinds(const struct gp_dem *sim)
{
    return sim->kind;
}
const uint32_t *gp_dem_ids(const struct gp_dem *sim)
{
    return sim->id;
}

double gp_dem_time(const struct gp_dem *sim)
{
    return sim->time;
}

uint64_t gp_dem_step_count(const struct gp_dem *sim)
{
    return sim->step;
}

/* Resolve derived settings before the first step: skin, contact law, cell grid, first build. */
int gp__resolve(struct gp_dem *sim)
{
    if (sim->nspecies == 0) return gp__error(sim, GP_DEM_EINVAL, "no species defined");
    const double dmax = gp__dmax(sim);
    if (sim->p.skin <= 0) sim->p.skin = 0.25 * dmax;
    gp__linear_model.setup(&sim->law, &sim->p);
    gp__fix_setup(sim);
    int rc = gp__grid_setup(sim);
    if (rc) return rc;
    sim->resolved = 1;
    sim->need_rebuild = 1;
    return GP_DEM_OK;
}

size_t gp__bytes(const struct gp_dem *sim)
{
    const size_t c = sim->cap;
    struct gp__parray a[GP__PARRAYS_MAX];
    const size_t na = gp__parrays((struct gp_dem *)sim, sim->nwalls, a); /* reads the table only */
    size_t b = sizeof *sim;
    for (size_t k = 0; k < na; k++) b += a[k].elem * (c + (a[k].flags & GP__PA_ROW ? 1 : 0));
    b += (size_t)sim->nthreads * c * 48 + sim->id_cap * 4 +
         (sim->nb_cap + sim->ob_cap) * (4 + 1 + 24) + sim->ni_cap * 4 + sim->grid.ncells * 8;
    return b;
}
