/*
 * contours_model.c: the A/B surface models (thin-plate spline, constrained cubic), their
 * evaluation with exact linear propagation of the point uncertainties, the data convex hull and
 * grid filling. GSL does the linear algebra (LU for the TPS system, tsvd least squares for the
 * cubic); GSL has no scattered-data interpolation or convex hull, so the TPS kernel assembly and
 * Andrew's monotone-chain hull are written here.
 *
 * Why TPS in (ln R_d, ln R_rho): the known limits are logarithmic in the ratios (A = 0.26 ln R_d
 * for size only, ~C_D ln R_rho for density only), the TPS reproduces any function linear in its
 * coordinates exactly, it has no shape parameter to tune, and it minimises bending energy, so it
 * does not oscillate between sparse DEM points as high-order polynomials can. Natural-neighbour
 * interpolation would need a Delaunay triangulation (not in GSL) for little gain here.
 */
#include "contours_int.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_multifit.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

const char *gp_contours_strerror(int status)
{
    switch (status) {
    case GP_CONTOURS_OK:
        return "success";
    case GP_CONTOURS_EINVAL:
        return "invalid argument";
    case GP_CONTOURS_ENOMEM:
        return "out of memory";
    case GP_CONTOURS_ESINGULAR:
        return "singular interpolation or fit system";
    case GP_CONTOURS_EOUTSIDE:
        return "outside the range of the data";
    case GP_CONTOURS_ENOROOT:
        return "no minimum inside the data";
    case GP_CONTOURS_EGSL:
        return "gsl routine failed";
    default:
        return "unknown status";
    }
}

void gp_contours_model_destroy(struct gp_contours_model *m)
{
    if (!m) return;
    free(m->px);
    free(m->py);
    free(m->varA);
    free(m->varB);
    free(m->cov);
    gsl_matrix_free(m->lu);
    gsl_permutation_free(m->perm);
    free(m->tA);
    free(m->tB);
    free(m->HA);
    free(m->HB);
    free(m->hx);
    free(m->hy);
    free(m);
}

/* r^2 ln r, and (2 ln r + 1) for the gradient factor; both 0 at r = 0. */
static inline double tps_phi(double r2)
{
    return r2 > 0.0 ? 0.5 * r2 * log(r2) : 0.0;
}

static inline double tps_dfac(double r2)
{
    return r2 > 0.0 ? log(r2) + 1.0 : 0.0;
}

/* cubic basis in (x, y) without constant, and its x, y derivatives */
static void cubic_basis(double x, double y, double *b, double *bx, double *by)
{
    b[0] = x, b[1] = y, b[2] = x * x, b[3] = x * y, b[4] = y * y;
    b[5] = x * x * x, b[6] = x * x * y, b[7] = x * y * y, b[8] = y * y * y;
    if (bx) {
        bx[0] = 1, bx[1] = 0, bx[2] = 2 * x, bx[3] = y, bx[4] = 0;
        bx[5] = 3 * x * x, bx[6] = 2 * x * y, bx[7] = y * y, bx[8] = 0;
    }
    if (by) {
        by[0] = 0, by[1] = 1, by[2] = 0, by[3] = x, by[4] = 2 * y;
        by[5] = 0, by[6] = x * x, by[7] = 2 * x * y, by[8] = 3 * y * y;
    }
}

static double cross3(double ox, double oy, double ax, double ay, double bx, double by)
{
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox);
}

static int cmp_xy(const void *a, const void *b)
{
    const double *p = a, *q = b;
    if (p[0] != q[0]) return p[0] < q[0] ? -1 : 1;
    if (p[1] != q[1]) return p[1] < q[1] ? -1 : 1;
    return 0;
}

/* Andrew's monotone chain on the points plus the anchor (1, 1). */
static int build_hull(struct gp_contours_model *m, const struct gp_contours_point *pts, size_t n)
{
    size_t np = n + 1;
    double *xy = malloc(2 * np * sizeof *xy), *h = malloc(4 * (np + 1) * sizeof *h);
    if (!xy || !h) {
        free(xy);
        free(h);
        return GP_CONTOURS_ENOMEM;
    }
    for (size_t i = 0; i < n; i++) xy[2 * i] = pts[i].Rd, xy[2 * i + 1] = pts[i].Rrho;
    xy[2 * n] = 1.0, xy[2 * n + 1] = 1.0;
    qsort(xy, np, 2 * sizeof *xy, cmp_xy);
    size_t k = 0;
    for (size_t i = 0; i < np; i++) { /* lower */
        while (k >= 2 && cross3(h[2 * (k - 2)], h[2 * (k - 2) + 1], h[2 * (k - 1)],
                                h[2 * (k - 1) + 1], xy[2 * i], xy[2 * i + 1]) <= 0)
            k--;
        h[2 * k] = xy[2 * i], h[2 * k + 1] = xy[2 * i + 1], k++;
    }
    for (size_t i = np - 1, t = k + 1; i-- > 0;) { /* upper */
        while (k >= t && cross3(h[2 * (k - 2)], h[2 * (k - 2) + 1], h[2 * (k - 1)],
                                h[2 * (k - 1) + 1], xy[2 * i], xy[2 * i + 1]) <= 0)
            k--;
        h[2 * k] = xy[2 * i], h[2 * k + 1] = xy[2 * i + 1], k++;
    }
    free(xy);
    size_t nh = k > 1 ? k - 1 : k;
    if (nh < 3) {
        free(h);
        return GP_CONTOURS_ESINGULAR;
    }
    m->hx = malloc(nh * sizeof *m->hx);
    m->hy = malloc(nh * sizeof *m->hy);
    if (!m->hx || !m->hy) {
        free(h);
        return GP_CONTOURS_ENOMEM;
    }
    m->bb[0] = m->bb[2] = INFINITY;
    m->bb[1] = m->bb[3] = -INFINITY;
    for (size_t i = 0; i < nh; i++) {
        m->hx[i] = h[2 * i], m->hy[i] = h[2 * i + 1];
        m->bb[0] = fmin(m->bb[0], m->hx[i]), m->bb[1] = fmax(m->bb[1], m->hx[i]);
        m->bb[2] = fmin(m->bb[2], m->hy[i]), m->bb[3] = fmax(m->bb[3], m->hy[i]);
    }
    m->nh = nh;
    free(h);
    return GP_CONTOURS_OK;
}

int gp_contours_model_inside(const struct gp_contours_model *m, double Rd, double Rrho)
{
    if (!m || !isfinite(Rd) || !isfinite(Rrho)) return 0;
    double scale = (m->bb[1] - m->bb[0]) + (m->bb[3] - m->bb[2]);
    for (size_t i = 0; i < m->nh; i++) {
        size_t j = (i + 1) % m->nh;
        double ex = m->hx[j] - m->hx[i], ey = m->hy[j] - m->hy[i];
        double len = hypot(ex, ey);
        if (cross3(m->hx[i], m->hy[i], m->hx[j], m->hy[j], Rd, Rrho) < -1e-10 * scale * len)
            return 0;
    }
    return 1;
}

void gp_contours_model_bounds(const struct gp_contours_model *m, double *Rd_min, double *Rd_max,
                              double *Rrho_min, double *Rrho_max)
{
    if (Rd_min) *Rd_min = m->bb[0];
    if (Rd_max) *Rd_max = m->bb[1];
    if (Rrho_min) *Rrho_min = m->bb[2];
    if (Rrho_max) *Rrho_max = m->bb[3];
}

int gp__contours_row_range(const struct gp_contours_model *m, double Rrho, double *lo, double *hi)
{
    double a = INFINITY, b = -INFINITY;
    double tol = 1e-12 * (m->bb[3] - m->bb[2]);
    for (size_t i = 0; i < m->nh; i++) {
        size_t j = (i + 1) % m->nh;
        double x1 = m->hx[i], y1 = m->hy[i], x2 = m->hx[j], y2 = m->hy[j];
        if (fabs(y1 - Rrho) <= tol) a = fmin(a, x1), b = fmax(b, x1);
        if ((y1 - Rrho) * (y2 - Rrho) < 0.0) {
            double x = x1 + (Rrho - y1) * (x2 - x1) / (y2 - y1);
            a = fmin(a, x), b = fmax(b, x);
        }
    }
    if (!(a <= b)) return -1;
    *lo = a;
    *hi = b;
    return 0;
}

static int create_tps(struct gp_contours_model *m, const struct gp_contours_point *pts, size_t n,
                      double lambda)
{
    /* data + anchor unless a point already sits at (1, 1) */
    int have_anchor = 0;
    for (size_t i = 0; i < n; i++)
        if (fabs(pts[i].Rd - 1.0) < 1e-12 && fabs(pts[i].Rrho - 1.0) < 1e-12) have_anchor = 1;
    size_t N = n + (have_anchor ? 0 : 1), S = N + 3;
    m->n = N;
    m->px = malloc(N * sizeof(double));
    m->py = malloc(N * sizeof(double));
    m->varA = malloc(N * sizeof(double));
    m->varB = malloc(N * sizeof(double));
    m->cov = malloc(N * sizeof(double));
    m->tA = malloc(S * sizeof(double));
    m->tB = malloc(S * sizeof(double));
    m->lu = gsl_matrix_calloc(S, S);
    m->perm = gsl_permutation_alloc(S);
    gsl_vector *rhs = gsl_vector_alloc(S), *sol = gsl_vector_alloc(S);
    double *fA = malloc(N * sizeof(double)), *fB = malloc(N * sizeof(double));
    int st = GP_CONTOURS_OK;
    if (!m->px || !m->py || !m->varA || !m->varB || !m->cov || !m->tA || !m->tB || !m->lu ||
        !m->perm || !rhs || !sol || !fA || !fB) {
        st = GP_CONTOURS_ENOMEM;
        goto out;
    }
    for (size_t i = 0; i < n; i++) {
        m->px[i] = log(pts[i].Rd), m->py[i] = log(pts[i].Rrho);
        fA[i] = pts[i].A, fB[i] = pts[i].B;
        m->varA[i] = pts[i].se_A * pts[i].se_A;
        m->varB[i] = pts[i].se_B * pts[i].se_B;
        m->cov[i] = pts[i].cov_AB;
    }
    if (!have_anchor) {
        m->px[n] = m->py[n] = 0.0;
        fA[n] = fB[n] = 0.0;
        m->varA[n] = m->varB[n] = m->cov[n] = 0.0;
    }
    gsl_matrix *M = m->lu;
    for (size_t i = 0; i < N; i++) {
        for (size_t j = 0; j < N; j++) {
            double dx = m->px[i] - m->px[j], dy = m->py[i] - m->py[j];
            gsl_matrix_set(M, i, j, tps_phi(dx * dx + dy * dy) + (i == j ? lambda : 0.0));
        }
        double P[3] = {1.0, m->px[i], m->py[i]};
        for (int k = 0; k < 3; k++) {
            gsl_matrix_set(M, i, N + k, P[k]);
            gsl_matrix_set(M, N + k, i, P[k]);
        }
    }
    double amax = 0.0;
    for (size_t i = 0; i < S; i++)
        for (size_t j = 0; j < S; j++) amax = fmax(amax, fabs(gsl_matrix_get(M, i, j)));
    int sgn;
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int gst = gsl_linalg_LU_decomp(M, m->perm, &sgn);
    double umin = INFINITY;
    for (size_t i = 0; i < S; i++) umin = fmin(umin, fabs(gsl_matrix_get(M, i, i)));
    if (!gst && umin > 1e-13 * amax) {
        for (int which = 0; which < 2 && !gst; which++) {
            const double *f = which ? fB : fA;
            for (size_t i = 0; i < S; i++) gsl_vector_set(rhs, i, i < N ? f[i] : 0.0);
            gst = gsl_linalg_LU_solve(M, m->perm, rhs, sol);
            double *t = which ? m->tB : m->tA;
            for (size_t i = 0; i < S; i++) t[i] = gsl_vector_get(sol, i);
        }
    } else {
        st = GP_CONTOURS_ESINGULAR;
    }
    gsl_set_error_handler(old);
    if (!st && gst) st = GP_CONTOURS_EGSL;
out:
    gsl_vector_free(rhs);
    gsl_vector_free(sol);
    free(fA);
    free(fB);
    return st;
}

static int create_cubic(struct gp_contours_model *m, const struct gp_contours_point *pts, size_t n)
{
    const size_t P = GP_CONTOURS_NCUBIC;
    if (n < P) return GP_CONTOURS_ESINGULAR;
    m->n = n;
    m->px = malloc(n * sizeof(double));
    m->py = malloc(n * sizeof(double));
    m->varA = malloc(n * sizeof(double));
    m->varB = malloc(n * sizeof(double));
    m->cov = malloc(n * sizeof(double));
    m->HA = malloc(P * n * sizeof(double));
    m->HB = malloc(P * n * sizeof(double));
    gsl_matrix *X = gsl_matrix_alloc(n, P), *C = gsl_matrix_alloc(P, P);
    gsl_vector *w = gsl_vector_alloc(n), *y = gsl_vector_alloc(n), *co = gsl_vector_alloc(P);
    gsl_multifit_linear_workspace *ws = gsl_multifit_linear_alloc(n, P);
    int st = GP_CONTOURS_OK;
    if (!m->px || !m->py || !m->varA || !m->varB || !m->cov || !m->HA || !m->HB || !X || !C || !w ||
        !y || !co || !ws) {
        st = GP_CONTOURS_ENOMEM;
        goto out;
    }
    int have_se = 1;
    for (size_t i = 0; i < n; i++)
        if (!(pts[i].se_A > 0.0 && pts[i].se_B > 0.0)) have_se = 0;
    for (size_t i = 0; i < n; i++) {
        m->px[i] = pts[i].Rd - 1.0, m->py[i] = pts[i].Rrho - 1.0;
        double b[GP_CONTOURS_NCUBIC];
        cubic_basis(m->px[i], m->py[i], b, NULL, NULL);
        for (size_t k = 0; k < P; k++) gsl_matrix_set(X, i, k, b[k]);
        m->cov[i] = have_se ? pts[i].cov_AB : 0.0;
    }
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    double chi[2] = {0, 0};
    for (int which = 0; which < 2 && !st; which++) {
        for (size_t i = 0; i < n; i++) {
            double se = which ? pts[i].se_B : pts[i].se_A;
            gsl_vector_set(w, i, have_se ? 1.0 / (se * se) : 1.0);
            gsl_vector_set(y, i, which ? pts[i].B : pts[i].A);
        }
        size_t rank = 0;
        if (gsl_multifit_wlinear_tsvd(X, w, y, 1e-12, co, C, &chi[which], &rank, ws)) {
            st = GP_CONTOURS_EGSL;
            break;
        }
        if (rank < P) {
            st = GP_CONTOURS_ESINGULAR;
            break;
        }
        double *c = which ? m->cB : m->cA, *H = which ? m->HB : m->HA;
        for (size_t k = 0; k < P; k++) c[k] = gsl_vector_get(co, k);
        /* H = (X^T W X)^-1 X^T W; with weights 1/var, C = (X^T W X)^-1 from GSL. With unit
           weights GSL's C is also (X^T X)^-1 (it does not scale by chi^2). */
        for (size_t k = 0; k < P; k++)
            for (size_t i = 0; i < n; i++) {
                double s = 0.0;
                for (size_t l = 0; l < P; l++)
                    s += gsl_matrix_get(C, k, l) * gsl_matrix_get(X, i, l);
                H[k * n + i] = s * gsl_vector_get(w, i);
            }
    }
    gsl_set_error_handler(old);
    if (st) goto out;
    double dof = (double)(n - P);
    double sA2 = dof > 0 ? chi[0] / dof : 0.0, sB2 = dof > 0 ? chi[1] / dof : 0.0;
    for (size_t i = 0; i < n; i++) {
        m->varA[i] = have_se ? pts[i].se_A * pts[i].se_A : sA2;
        m->varB[i] = have_se ? pts[i].se_B * pts[i].se_B : sB2;
    }
out:
    gsl_multifit_linear_free(ws);
    gsl_vector_free(co);
    gsl_vector_free(y);
    gsl_vector_free(w);
    gsl_matrix_free(C);
    gsl_matrix_free(X);
    return st;
}

struct gp_contours_model *gp_contours_model_create(const struct gp_contours_point *pts, size_t n,
                                                   enum gp_contours_method method, double smoothing,
                                                   int *status)
{
    int st = GP_CONTOURS_OK;
    struct gp_contours_model *m = NULL;
    if (!pts || n == 0 || !(smoothing >= 0.0) ||
        (method != GP_CONTOURS_TPS && method != GP_CONTOURS_CUBIC)) {
        st = GP_CONTOURS_EINVAL;
        goto fail;
    }
    for (size_t i = 0; i < n; i++) {
        const struct gp_contours_point *q = &pts[i];
        if (!(q->Rd >= 1.0 && q->Rrho >= 1.0) || !isfinite(q->Rd) || !isfinite(q->Rrho) ||
            !isfinite(q->A) || !isfinite(q->B) || !(q->se_A >= 0.0) || !(q->se_B >= 0.0) ||
            !isfinite(q->cov_AB)) {
            st = GP_CONTOURS_EINVAL;
            goto fail;
        }
    }
    m = calloc(1, sizeof *m);
    if (!m) {
        st = GP_CONTOURS_ENOMEM;
        goto fail;
    }
    m->method = method;
    if ((st = build_hull(m, pts, n))) goto fail;
    st = method == GP_CONTOURS_TPS ? create_tps(m, pts, n, smoothing) : create_cubic(m, pts, n);
    if (st) goto fail;
    if (status) *status = GP_CONTOURS_OK;
    return m;
fail:
    gp_contours_model_destroy(m);
    if (status) *status = st;
    return NULL;
}

int gp_contours_eval(const struct gp_contours_model *m, double Rd, double Rrho,
                     struct gp_contours_value *v)
{
    if (!m || !v || !(Rd > 0.0) || !(Rrho > 0.0) || !isfinite(Rd) || !isfinite(Rrho))
        return GP_CONTOURS_EINVAL;
    const size_t n = m->n;
    double *wA = malloc(2 * n * sizeof *wA);
    if (!wA) return GP_CONTOURS_ENOMEM;
    double *wB = wA + n;
    if (m->method == GP_CONTOURS_TPS) {
        double u = log(Rd), s = log(Rrho), A = 0, B = 0, Au = 0, Bu = 0, As = 0, Bs = 0;
        gsl_vector *b = gsl_vector_alloc(n + 3), *x = gsl_vector_alloc(n + 3);
        if (!b || !x) {
            gsl_vector_free(b);
            gsl_vector_free(x);
            free(wA);
            return GP_CONTOURS_ENOMEM;
        }
        for (size_t i = 0; i < n; i++) {
            double dx = u - m->px[i], dy = s - m->py[i], r2 = dx * dx + dy * dy;
            double ph = tps_phi(r2), df = tps_dfac(r2);
            A += m->tA[i] * ph, B += m->tB[i] * ph;
            Au += m->tA[i] * df * dx, Bu += m->tB[i] * df * dx;
            As += m->tA[i] * df * dy, Bs += m->tB[i] * df * dy;
            gsl_vector_set(b, i, ph);
        }
        A += m->tA[n] + m->tA[n + 1] * u + m->tA[n + 2] * s;
        B += m->tB[n] + m->tB[n + 1] * u + m->tB[n + 2] * s;
        Au += m->tA[n + 1], Bu += m->tB[n + 1], As += m->tA[n + 2], Bs += m->tB[n + 2];
        gsl_vector_set(b, n, 1.0);
        gsl_vector_set(b, n + 1, u);
        gsl_vector_set(b, n + 2, s);
        /* weights: A(p) = b^T M^-1 [f; 0] = (M^-1 b)^T [f; 0] since M is symmetric */
        gsl_linalg_LU_solve(m->lu, m->perm, b, x);
        for (size_t i = 0; i < n; i++) wA[i] = wB[i] = gsl_vector_get(x, i);
        gsl_vector_free(b);
        gsl_vector_free(x);
        v->A = A, v->B = B;
        v->dA_dRd = Au / Rd, v->dB_dRd = Bu / Rd;
        v->dA_dRrho = As / Rrho, v->dB_dRrho = Bs / Rrho;
    } else {
        double b[GP_CONTOURS_NCUBIC], bx[GP_CONTOURS_NCUBIC], by[GP_CONTOURS_NCUBIC];
        cubic_basis(Rd - 1.0, Rrho - 1.0, b, bx, by);
        double A = 0, B = 0, Ax = 0, Bx = 0, Ay = 0, By = 0;
        for (size_t k = 0; k < GP_CONTOURS_NCUBIC; k++) {
            A += m->cA[k] * b[k], B += m->cB[k] * b[k];
            Ax += m->cA[k] * bx[k], Bx += m->cB[k] * bx[k];
            Ay += m->cA[k] * by[k], By += m->cB[k] * by[k];
        }
        for (size_t i = 0; i < n; i++) {
            double sa = 0, sb = 0;
            for (size_t k = 0; k < GP_CONTOURS_NCUBIC; k++)
                sa += b[k] * m->HA[k * n + i], sb += b[k] * m->HB[k * n + i];
            wA[i] = sa, wB[i] = sb;
        }
        v->A = A, v->B = B;
        v->dA_dRd = Ax, v->dB_dRd = Bx, v->dA_dRrho = Ay, v->dB_dRrho = By;
    }
    double vA = 0, vB = 0, cAB = 0;
    for (size_t i = 0; i < n; i++) {
        vA += wA[i] * wA[i] * m->varA[i];
        vB += wB[i] * wB[i] * m->varB[i];
        cAB += wA[i] * wB[i] * m->cov[i];
    }
    free(wA);
    v->var_A = vA, v->var_B = vB, v->cov_AB = cAB;
    double cov[2][2] = {{vA, cAB}, {cAB, vB}};
    gp_fitflux_ceq(v->A, v->B, (const double(*)[2])cov, &v->ceq);
    v->dceq_dRd = v->ceq.interior ? (v->dA_dRd * v->B - v->A * v->dB_dRd) / (v->B * v->B) : 0.0;
    double gA, gB;
    v->phibar2 = gp_fitflux_phibar2(v->A, v->B);
    gp_fitflux_phibar2_grad(v->A, v->B, &gA, &gB);
    v->dphibar2_dRd = gA * v->dA_dRd + gB * v->dB_dRd;
    v->inside = gp_contours_model_inside(m, Rd, Rrho);
    return v->inside ? GP_CONTOURS_OK : GP_CONTOURS_EOUTSIDE;
}

void gp_contours_grid_release(struct gp_contours_grid *g)
{
    if (!g) return;
    free(g->A);
    free(g->B);
    free(g->ceq);
    free(g->se_ceq);
    free(g->phibar2);
    free(g->inside);
    memset(g, 0, sizeof *g);
}

int gp_contours_grid_fill(const struct gp_contours_model *m, size_t nx, size_t ny, double Rd0,
                          double Rd1, double Rrho0, double Rrho1, int mask_outside,
                          struct gp_contours_grid *g)
{
    if (!m || !g || nx < 2 || ny < 2 || !(Rd0 > 0 && Rd1 > Rd0 && Rrho0 > 0 && Rrho1 > Rrho0))
        return GP_CONTOURS_EINVAL;
    memset(g, 0, sizeof *g);
    size_t N = nx * ny;
    g->nx = nx, g->ny = ny, g->Rd0 = Rd0, g->Rd1 = Rd1, g->Rrho0 = Rrho0, g->Rrho1 = Rrho1;
    g->A = malloc(N * sizeof(double));
    g->B = malloc(N * sizeof(double));
    g->ceq = malloc(N * sizeof(double));
    g->se_ceq = malloc(N * sizeof(double));
    g->phibar2 = malloc(N * sizeof(double));
    g->inside = malloc(N);
    if (!g->A || !g->B || !g->ceq || !g->se_ceq || !g->phibar2 || !g->inside) {
        gp_contours_grid_release(g);
        return GP_CONTOURS_ENOMEM;
    }
    for (size_t j = 0; j < ny; j++)
        for (size_t i = 0; i < nx; i++) {
            double Rd = Rd0 + (Rd1 - Rd0) * (double)i / (double)(nx - 1);
            double Rr = Rrho0 + (Rrho1 - Rrho0) * (double)j / (double)(ny - 1);
            struct gp_contours_value v;
            int st = gp_contours_eval(m, Rd, Rr, &v);
            if (st && st != GP_CONTOURS_EOUTSIDE) {
                gp_contours_grid_release(g);
                return st;
            }
            size_t q = j * nx + i;
            g->inside[q] = (unsigned char)v.inside;
            if (mask_outside && !v.inside) {
                g->A[q] = g->B[q] = g->ceq[q] = g->se_ceq[q] = g->phibar2[q] = NAN;
                continue;
            }
            g->A[q] = v.A, g->B[q] = v.B, g->ceq[q] = v.ceq.c_eq, g->se_ceq[q] = v.ceq.se;
            g->phibar2[q] = v.phibar2;
        }
    return GP_CONTOURS_OK;
}
