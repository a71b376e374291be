/* ipm.c - dense primal-dual interior-point method (Mehrotra predictor-corrector) for
 *     minimise  sum_i cost_i x_i^3   subject to   A x = b,   lo <= x <= hi        (seed 2.4.4, SPEC 4.4)
 * One solve: check the input, reduce the problem to its bounded variables (fixed ones substituted, free ones
 * eliminated exactly, equalities orthonormalised), scale it, start (cold, or from the caller's guess when it
 * nearly satisfies the new equalities), iterate, map back. Derivation, criteria, warm start and what was
 * measured: docs/solver.md. */
#include <float.h>
#include <stdarg.h>
#include <stdio.h>

#include "ipm.h"
#include "sm_math.h"

#define RANK_TOL        1e-10 /* a column or row is dependent below this norm (row-equilibrated units) */
#define CONSISTENCY_TOL 1e-8  /* dependent equalities must agree to this fraction of |b| */
/* Starting points (tuned on random shoulder-shaped problems, docs/solver.md): the distance from the bounds in
 * units of the force scale, and the starting complementarity as a fraction of margin x the largest gradient. */
#define MARGIN_COLD        1.0
#define MU0_COLD           0.01
#define MARGIN_WARM        0.01 /* from the previous solution: close to it, yet interior */
#define MU0_WARM           0.3
#define WARM_RESIDUAL      0.3    /* a guess violating the reduced equalities by more (relative to |b|) is not used */
#define SHIFT_MU0          1.0    /* warm start with multipliers: mu0 = this x change x objective / bounds ... */
#define SHIFT_FLOOR        1e-12  /* ... the change (relative residuals of the guess) taken as at least this */
#define SHIFT_LOWER        0.1    /* ... and every lower slack at least this x change */
#define MU_COUPLING        0.3    /* centring target >= this x mu_start x (primal residual / its start value) */
#define STEP_FRACTION      0.99   /* fraction of the step to the boundary ... */
#define STEP_FRACTION_LATE 0.9999 /* ... once the equalities hold (no certificate possible) */
#define MIN_STEP           1e-10  /* a shorter step means the Newton directions are no longer useful */
#define OBJECTIVE_FLOOR    1e-6   /* scaled units (largest cost 1, force scale 1): floors of the relative tests */
#define INFEASIBLE_TOL     1e-9   /* Farkas certificate margin, scaled units */
#define REGULARIZATION     1e-8   /* proximal term on every variable: bounds diag^-1 for cost-free ones */
#define SIGN_TOL           1e-12  /* certificate: tolerated wrong sign against an absent bound */

void sm_ipm_default_settings(sm_ipm_settings* s) {
    s->max_iter = 100;
    s->tol_primal = 1e-9;
    s->tol_dual = 1e-9;
    s->tol_gap = 1e-9;
    s->warm_start = 0;
}

size_t sm_ipm_work_size(void) { return sizeof(sm_ipm_work); }

#define SM_IPM_STATUS_NAME_(id, name, desc) name,
static const char* const STATUS_NAMES[SM_IPM_NSTATUS] = {SM_IPM_STATUS_TABLE(SM_IPM_STATUS_NAME_)};
#undef SM_IPM_STATUS_NAME_
const char* sm_ipm_status_name(int status) {
    return status >= 0 && status < SM_IPM_NSTATUS ? STATUS_NAMES[status] : NULL;
}
int sm_ipm_max_unknowns(void) { return SM_IPM_MAXN; }
int sm_ipm_max_equations(void) { return SM_IPM_MAXM; }

static int fail(sm_ipm_info* info, int status, const char* fmt, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static int fail(sm_ipm_info* info, int status, const char* fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(info->message, sizeof info->message, fmt, ap);
    va_end(ap);
    info->status = status;
    return status;
}

static int absent(double bound) { return fabs(bound) >= SM_IPM_INF; }
static double max2(double a, double b) { return a > b ? a : b; } /* (fmax is a library call without -ffast-math) */
static double min2(double a, double b) { return a < b ? a : b; }

/* Four partial sums: independent chains the processor overlaps (the compiler may not reorder a sum). */
static double dot(const double* a, const double* b, int n) {
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    int i = 0;
    for (; i + 4 <= n; i += 4) {
        s0 += a[i] * b[i];
        s1 += a[i + 1] * b[i + 1];
        s2 += a[i + 2] * b[i + 2];
        s3 += a[i + 3] * b[i + 3];
    }
    for (; i < n; i++) s0 += a[i] * b[i];
    return (s0 + s1) + (s2 + s3);
}
static void axpy(double* restrict y, double a, const double* restrict x, int n) {
    int i = 0;
    for (; i + 4 <= n; i += 4) {
        y[i] += a * x[i];
        y[i + 1] += a * x[i + 1];
        y[i + 2] += a * x[i + 2];
        y[i + 3] += a * x[i + 3];
    }
    for (; i < n; i++) y[i] += a * x[i];
}
/* out = Abar^T y (nb), four rows at a time: one pass over out per four rows (the loop vectorises). */
static void mul_transpose(const sm_ipm_work* w, const double* y, double* restrict out) {
    const int nb = w->nb;
    int i = 0;
    memset(out, 0, (size_t)nb * sizeof *out);
    for (; i + 4 <= w->r; i += 4) {
        const double *a0 = w->Abar[i], *a1 = w->Abar[i + 1], *a2 = w->Abar[i + 2], *a3 = w->Abar[i + 3];
        const double y0 = y[i], y1 = y[i + 1], y2 = y[i + 2], y3 = y[i + 3];
        for (int j = 0; j < nb; j++) out[j] += (y0 * a0[j] + y1 * a1[j]) + (y2 * a2[j] + y3 * a3[j]);
    }
    for (; i < w->r; i++) axpy(out, y[i], w->Abar[i], nb);
}
static double norm_inf(const double* a, int n) {
    double s = 0.0;
    for (int i = 0; i < n; i++) s = max2(s, fabs(a[i]));
    return s;
}

/* ---- input --------------------------------------------------------------------------------------------- */
static int check_input(const sm_ipm_settings* set, int n, int m, const double* A, const double* b, const double* cost,
                       const double* lo, const double* hi, const double* x, sm_ipm_info* info) {
    if (n < 1 || n > SM_IPM_MAXN)
        return fail(info, SM_IPM_BAD_INPUT, "n = %d variables: expected 1 to %d", n, SM_IPM_MAXN);
    if (m < 1 || m > SM_IPM_MAXM)
        return fail(info, SM_IPM_BAD_INPUT, "m = %d equalities: expected 1 to %d", m, SM_IPM_MAXM);
    if (!A || !b || !cost || !lo || !hi || !x) return fail(info, SM_IPM_BAD_INPUT, "an array argument is NULL");
    if (set->max_iter < 0 || !(set->tol_primal > 0) || !(set->tol_dual > 0) || !(set->tol_gap > 0))
        return fail(info, SM_IPM_BAD_INPUT, "settings: max_iter must be >= 0 and the tolerances > 0");
    for (int i = 0; i < m; i++) {
        const double* a_i = A + (size_t)i * n;
        double part[4] = {0.0, 0.0, 0.0, 0.0}; /* (independent chains: the order does not matter here) */
        for (int j = 0; j < n; j++) part[j & 3] += fabs(a_i[j]);
        const double row = (part[0] + part[1]) + (part[2] + part[3]);
        if (!isfinite(row)) /* (NaN and inf reach the sum: the entries are searched only then) */
            for (int j = 0; j < n; j++) {
                const double a = A[(size_t)i * n + j];
                if (!isfinite(a))
                    return fail(info, SM_IPM_BAD_INPUT, "A[%d][%d] = %g: expected a finite number", i, j, a);
            }
        if (row == 0.0) return fail(info, SM_IPM_BAD_INPUT, "row %d of A is zero: the equality constrains nothing", i);
        if (!isfinite(b[i])) return fail(info, SM_IPM_BAD_INPUT, "b[%d] = %g: expected a finite number", i, b[i]);
    }
    for (int j = 0; j < n; j++) {
        if (!isfinite(cost[j]) || cost[j] < 0)
            return fail(info, SM_IPM_BAD_INPUT, "cost[%d] = %g: expected a finite number >= 0", j, cost[j]);
        if (isnan(lo[j]) || isnan(hi[j]) || lo[j] > hi[j] || lo[j] >= SM_IPM_INF || hi[j] <= -SM_IPM_INF)
            return fail(info, SM_IPM_BAD_INPUT, "bounds of x[%d] = [%g, %g]: expected lo <= hi, lo < +inf, hi > -inf",
                        j, lo[j], hi[j]);
        if (cost[j] > 0 && !(lo[j] >= 0))
            return fail(info, SM_IPM_BAD_INPUT,
                        "x[%d] has cost %g but lower bound %g: a cost needs lo >= 0 (x^3 is convex only there)", j,
                        cost[j], lo[j]);
        if (set->warm_start && !isfinite(x[j]))
            return fail(info, SM_IPM_BAD_INPUT, "warm start x[%d] = %g: expected a finite number", j, x[j]);
    }
    return SM_IPM_CONVERGED;
}

/* ---- reduction ------------------------------------------------------------------------------------------
 * Rows are equilibrated (unit norm). Gaussian elimination of the free columns, pivoted for sparsity within a
 * threshold of each column's largest entry (Markowitz), leaves kf pivot rows (an upper-triangular system in the
 * free variables) and below them rows without free variables: the equalities on the bounded variables alone,
 * which row-pivoted Gram-Schmidt makes orthonormal (orthonormalise_rows). The free columns are sparse (a contact
 * force enters the force rows of its two bodies and a few moment rows): a column with one nonzero (an SC force
 * component, in its own force row) costs nothing, and a pivot row is subtracted only from the rows where its
 * column is nonzero. */
#define PIVOT_THRESHOLD 0.1 /* a pivot is at least this share of its column's largest entry (growth <= 11 a step) */

static void swap_rows(sm_ipm_work* w, int a, int b) {
    double t[SM_IPM_N];
    const size_t size = (size_t)w->nb * sizeof t[0];
    memcpy(t, w->Abar[a], size);
    memcpy(w->Abar[a], w->Abar[b], size);
    memcpy(w->Abar[b], t, size);
    const double s = w->bbar[a];
    w->bbar[a] = w->bbar[b];
    w->bbar[b] = s;
}

/* Step k's pivot among rows k..m-1 and free columns k..nf-1: an entry of at least PIVOT_THRESHOLD of its
 * column's largest, in a column whose largest is at least that share of the largest left (so that the rank is
 * decided on magnitudes), with the fewest other nonzeros in its row and column; 0 when every entry left is below
 * RANK_TOL x the largest of the free columns (the rank is k). */
static int choose_pivot(const sm_ipm_work* w, int k, double largest, int* row, int* col) {
    const int m = w->m, nf = w->nf;
    int in_row[SM_IPM_M], in_col[SM_IPM_N];
    double col_max[SM_IPM_N], big = 0.0;
    for (int i = k; i < m; i++) in_row[i] = 0;
    for (int c = k; c < nf; c++) {
        in_col[c] = 0;
        col_max[c] = 0.0;
    }
    for (int c = k; c < nf; c++)
        for (int i = k; i < m; i++) {
            const double a = fabs(w->Qf[c][i]);
            if (a == 0.0) continue;
            in_row[i]++;
            in_col[c]++;
            col_max[c] = max2(col_max[c], a);
        }
    for (int c = k; c < nf; c++) big = max2(big, col_max[c]);
    if (big <= RANK_TOL * largest) return 0;
    long best = -1;
    double best_a = 0.0;
    for (int c = k; c < nf; c++) {
        if (col_max[c] < PIVOT_THRESHOLD * big) continue;
        for (int i = k; i < m; i++) {
            const double a = fabs(w->Qf[c][i]);
            if (a < PIVOT_THRESHOLD * col_max[c]) continue;
            const long fill = (long)(in_row[i] - 1) * (in_col[c] - 1);
            if (best < 0 || fill < best || (fill == best && a > best_a)) {
                best = fill;
                best_a = a;
                *row = i;
                *col = c;
            }
        }
    }
    return 1;
}

/* The last elimination's pivot of step k when it still qualifies: problems of one model frame after frame
 * have the same nonzeros, so its choice is the Markowitz choice again; a pivot at least PIVOT_THRESHOLD of its
 * column's largest entry, in a column at least that share of the largest free entry (so above the rank's
 * tolerance), is one choose_pivot could take. Scans one column instead of all that are left. */
static int last_pivot(const sm_ipm_work* w, int k, double largest, int* row, int* col) {
    if (k >= w->npivot) return 0;
    const int i = w->pivot_row[k], c = w->pivot_col[k];
    if (i < k || i >= w->m || c < k || c >= w->nf) return 0;
    const double a = fabs(w->Qf[c][i]);
    double col_max = 0.0;
    for (int q = k; q < w->m; q++) col_max = max2(col_max, fabs(w->Qf[c][q]));
    if (!(a >= PIVOT_THRESHOLD * col_max && col_max >= PIVOT_THRESHOLD * largest)) return 0;
    *row = i;
    *col = c;
    return 1;
}

/* Gaussian elimination of the free columns (Qf[c], length m); returns their rank kf. Leaves the pivot rows'
 * free entries in Uf (upper triangular, kf x nf), step k's multipliers in Qf[k][k+1..m) and the row swapped into
 * place k in free_row[k]; the rows without free variables are moved to the top of Abar. */
static int eliminate_free_columns(sm_ipm_work* w) {
    const int m = w->m, nf = w->nf, nb = w->nb;
    double largest = 0.0;
    for (int c = 0; c < nf; c++) largest = max2(largest, norm_inf(w->Qf[c], m));
    int k = 0, row = 0, col = 0;
    for (; k < nf && k < m && (last_pivot(w, k, largest, &row, &col) || choose_pivot(w, k, largest, &row, &col)); k++) {
        w->pivot_row[k] = row;
        w->pivot_col[k] = col;
        if (col != k) {
            double t[SM_IPM_M];
            memcpy(t, w->Qf[k], sizeof t);
            memcpy(w->Qf[k], w->Qf[col], sizeof t);
            memcpy(w->Qf[col], t, sizeof t);
            const int v = w->free_var[k];
            w->free_var[k] = w->free_var[col];
            w->free_var[col] = v;
            for (int p = 0; p < k; p++) {
                const double u = w->Uf[p][k];
                w->Uf[p][k] = w->Uf[p][col];
                w->Uf[p][col] = u;
            }
        }
        w->free_row[k] = row;
        if (row != k) {
            swap_rows(w, k, row);
            for (int c = k; c < nf; c++) {
                const double t = w->Qf[c][k];
                w->Qf[c][k] = w->Qf[c][row];
                w->Qf[c][row] = t;
            }
        }
        for (int c = k; c < nf; c++) w->Uf[k][c] = w->Qf[c][k];
        const double pivot = w->Qf[k][k];
        for (int i = k + 1; i < m; i++) {
            if (w->Qf[k][i] == 0.0) continue;
            const double l = w->Qf[k][i] / pivot;
            w->Qf[k][i] = l; /* kept for map_back */
            for (int c = k + 1; c < nf; c++) w->Qf[c][i] -= l * w->Uf[k][c];
            axpy(w->Abar[i], -l, w->Abar[k], nb);
            w->bbar[i] -= l * w->bbar[k];
        }
    }
    w->npivot = k;
    /* the rows below the pivot rows are the equalities on the bounded variables: moved to the top */
    memmove(w->Abar[0], w->Abar[k], (size_t)(m - k) * sizeof w->Abar[0]);
    memmove(w->bbar, w->bbar + k, (size_t)(m - k) * sizeof w->bbar[0]);
    return k;
}

/* Orthonormalises the rows of Abar (row operations, applied to bbar as well); returns their rank. The
 * dependent rows are left below it with their right-hand-side residuals. Modified Gram-Schmidt with row
 * pivoting on norms downdated after each projection (recomputed once they lost 4 digits to cancellation); a
 * row gets the second pass only where its own norm fell below 1/sqrt(2) of where it started (Kahan's "twice
 * is enough": without such cancellation one pass leaves it orthogonal to working precision). */
static int orthonormalise_rows(sm_ipm_work* w, int m) {
    const int nb = w->nb;
    double start2[SM_IPM_M], norm2[SM_IPM_M]; /* squared row norms: before the projections, and now */
    for (int i = 0; i < m; i++) start2[i] = norm2[i] = dot(w->Abar[i], w->Abar[i], nb);
    int k = 0;
    for (; k < m; k++) {
        int p = k;
        for (int i = k + 1; i < m; i++)
            if (norm2[i] > norm2[p]) p = i;
        if (p != k) {
            swap_rows(w, k, p);
            double t = start2[k];
            start2[k] = start2[p];
            start2[p] = t;
            t = norm2[k];
            norm2[k] = norm2[p];
            norm2[p] = t;
        }
        double nrm2 = dot(w->Abar[k], w->Abar[k], nb);
        if (nrm2 < 0.5 * start2[k]) {
            for (int c = 0; c < k; c++) { /* second pass */
                const double d = dot(w->Abar[c], w->Abar[k], nb);
                axpy(w->Abar[k], -d, w->Abar[c], nb);
                w->bbar[k] -= d * w->bbar[c];
            }
            nrm2 = dot(w->Abar[k], w->Abar[k], nb);
        }
        const double nrm = sqrt(nrm2);
        if (nrm <= RANK_TOL) break;
        for (int j = 0; j < nb; j++) w->Abar[k][j] /= nrm;
        w->bbar[k] /= nrm;
        for (int i = k + 1; i < m; i++) {
            const double d = dot(w->Abar[k], w->Abar[i], nb);
            axpy(w->Abar[i], -d, w->Abar[k], nb);
            w->bbar[i] -= d * w->bbar[k];
            norm2[i] -= d * d;
            if (norm2[i] < 1e-4 * start2[i]) norm2[i] = dot(w->Abar[i], w->Abar[i], nb);
        }
    }
    return k;
}

static int reduce(sm_ipm_work* w, int n, int m, const double* A, const double* b, const double* lo, const double* hi,
                  sm_ipm_info* info) {
    int fixed[SM_IPM_N], nfixed = 0;
    w->n = n;
    w->m = m;
    w->nb = w->nf = 0;
    for (int j = 0; j < n; j++) {
        if (lo[j] == hi[j]) {
            w->kind[j] = SM_IPM_FIXED;
            fixed[nfixed++] = j;
        } else if (absent(lo[j]) && absent(hi[j])) {
            w->kind[j] = SM_IPM_FREE;
            w->free_var[w->nf++] = j;
        } else {
            w->kind[j] = SM_IPM_BOUNDED;
            w->bounded[w->nb++] = j;
        }
    }
    double scale = 0.0; /* of the row-equilibrated right-hand side, before the reduction */
    for (int i = 0; i < m; i++) {
        const double* a = A + (size_t)i * n;
        w->row_scale[i] = 1.0 / sqrt(dot(a, a, n));
        double r = b[i];
        for (int q = 0; q < nfixed; q++) r -= a[fixed[q]] * lo[fixed[q]];
        w->bbar[i] = r * w->row_scale[i];
        scale = max2(scale, fabs(w->bbar[i]));
        for (int c = 0; c < w->nf; c++) w->Qf[c][i] = a[w->free_var[c]] * w->row_scale[i];
        for (int c = 0; c < w->nb; c++) w->Abar[i][c] = a[w->bounded[c]] * w->row_scale[i];
    }
    w->kf = eliminate_free_columns(w);
    w->r = orthonormalise_rows(w, m - w->kf);
    for (int i = w->r; i < m - w->kf; i++)
        if (fabs(w->bbar[i]) > CONSISTENCY_TOL * scale)
            return fail(info, SM_IPM_INFEASIBLE,
                        "the equalities are inconsistent: a combination of rows of A is zero but the same "
                        "combination of b is not (rank %d of %d)",
                        w->kf + w->r, m);
    return SM_IPM_CONVERGED;
}

/* ---- scaling and start ------------------------------------------------------------------------------------
 * tau: the force scale, the largest entry of the least-norm solution of the reduced equalities (Abar has
 * orthonormal rows: it is Abar^T bbar); kappa makes the largest scaled cost 1. */
static void scale(sm_ipm_work* w, const double* cost, const double* lo, const double* hi) {
    const int nb = w->nb;
    double bound_scale = 0.0, largest_cost = 0.0;
    mul_transpose(w, w->bbar, w->tmp_n); /* the least-norm solution */
    for (int j = 0; j < nb; j++) {
        const int v = w->bounded[j];
        if (!absent(lo[v])) bound_scale = max2(bound_scale, fabs(lo[v]));
        if (!absent(hi[v])) bound_scale = max2(bound_scale, fabs(hi[v]));
    }
    double tau = max2(norm_inf(w->tmp_n, nb), 1e-3 * bound_scale); /* (b = 0: the bounds give the scale) */
    if (!(tau > 0)) tau = 1.0;
    w->tau = tau;
    w->nbounds = 0;
    for (int j = 0; j < nb; j++) {
        const int v = w->bounded[j];
        w->has_lo[j] = !absent(lo[v]);
        w->has_hi[j] = !absent(hi[v]);
        w->nbounds += w->has_lo[j] + w->has_hi[j];
        w->lo[j] = w->has_lo[j] ? lo[v] / tau : 0.0;
        w->hi[j] = w->has_hi[j] ? hi[v] / tau : 0.0;
        w->cost[j] = cost[v] * tau * tau * tau;
        largest_cost = max2(largest_cost, w->cost[j]);
    }
    w->kappa = largest_cost > 0 ? 1.0 / largest_cost : 1.0;
    for (int j = 0; j < nb; j++) w->cost[j] *= w->kappa;
    for (int i = 0; i < w->r; i++) w->bbar[i] /= tau;
    for (int j = 0; j < nb; j++) w->tmp_n[j] /= tau;
}

static void eval_gradient(sm_ipm_work* w) {
    for (int j = 0; j < w->nb; j++) {
        w->grad[j] = 3.0 * w->cost[j] * w->x[j] * w->x[j];
        w->hess[j] = 6.0 * w->cost[j] * w->x[j];
    }
}

/* y: the least-squares multipliers of tmp_n (Abar has orthonormal rows), with Abar^T y. */
static void fit_multipliers(sm_ipm_work* w) {
    for (int i = 0; i < w->r; i++) w->y[i] = dot(w->Abar[i], w->tmp_n, w->nb);
    mul_transpose(w, w->y, w->aty);
    memset(w->dy, 0, sizeof w->dy);
}

/* Starting point: x moved at least `margin` inside its bounds (a quarter of the box at most); y the
 * least-squares multipliers of the gradient; each bound multiplier the part of the remaining gradient
 * that pushes against its bound, plus mu0/slack so that every product slack * multiplier starts >= mu0. */
static void start(sm_ipm_work* w, double margin, double mu0_fraction) {
    const int nb = w->nb;
    for (int j = 0; j < nb; j++) {
        double mj = margin;
        if (w->has_lo[j] && w->has_hi[j]) mj = min2(mj, 0.25 * (w->hi[j] - w->lo[j]));
        if (w->has_lo[j]) w->x[j] = max2(w->x[j], w->lo[j] + mj);
        if (w->has_hi[j]) w->x[j] = min2(w->x[j], w->hi[j] - mj);
    }
    for (int j = 0; j < nb; j++) {
        w->sl[j] = w->has_lo[j] ? w->x[j] - w->lo[j] : 0.0;
        w->su[j] = w->has_hi[j] ? w->hi[j] - w->x[j] : 0.0;
    }
    eval_gradient(w);
    memcpy(w->tmp_n, w->grad, sizeof w->tmp_n);
    fit_multipliers(w);
    const double mu0 = mu0_fraction * margin * max2(norm_inf(w->grad, nb), OBJECTIVE_FLOOR);
    for (int j = 0; j < nb; j++) {
        const double t = w->grad[j] - w->aty[j];
        w->zl[j] = w->has_lo[j] ? max2(t, 0.0) + mu0 / w->sl[j] : 0.0;
        w->zu[j] = w->has_hi[j] ? max2(-t, 0.0) + mu0 / w->su[j] : 0.0;
    }
}

/* Warm start from the previous solution x and its bound multipliers (warm_start 2): each complementarity pair
 * (s, z) is moved to s z >= mu0 by shifting its small member (an active bound keeps z and gets s = mu0/z, an
 * inactive one keeps s and gets z = mu0/s, a degenerate one sqrt(mu0) each): centred, and as close to the
 * previous solution as that allows. mu0 follows how much the problem changed: `change`, the relative residual
 * of x in the new equalities, or that of the multipliers in the new dual equations if larger; a repeated
 * problem (a held posture) starts at its solution. A variable at its lower bound (an inactive muscle) may have
 * to leave it by about the change: its slack starts at least SHIFT_LOWER x change, so that a muscle switching
 * on converges as far as from a cold start. */
static void start_shifted(sm_ipm_work* w, double change) {
    const int nb = w->nb;
    const double to_scaled = w->kappa * w->tau;
    double objective = 0.0, dual_scale = OBJECTIVE_FLOOR, dual = 0.0;
    eval_gradient(w);
    for (int j = 0; j < nb; j++) {
        const int v = w->bounded[j];
        w->zl[j] = w->has_lo[j] ? w->prev_zl[v] * to_scaled : 0.0;
        w->zu[j] = w->has_hi[j] ? w->prev_zu[v] * to_scaled : 0.0;
        w->tmp_n[j] = w->grad[j] - w->zl[j] + w->zu[j];
        objective += w->cost[j] * w->x[j] * w->x[j] * w->x[j];
        dual_scale = max2(dual_scale, max2(fabs(w->grad[j]), max2(w->zl[j], w->zu[j])));
    }
    fit_multipliers(w);
    for (int j = 0; j < nb; j++) dual = max2(dual, fabs(w->tmp_n[j] - w->aty[j]));
    change = max2(max2(change, dual / dual_scale), SHIFT_FLOOR);
    const double mu0 = SHIFT_MU0 * change * max2(objective, OBJECTIVE_FLOOR) / (w->nbounds ? w->nbounds : 1);
    const double root = sqrt(mu0);
    for (int j = 0; j < nb; j++) { /* (a shifted slack is set itself: x = lo + s may round to lo) */
        const double quarter = w->has_lo[j] && w->has_hi[j] ? 0.25 * (w->hi[j] - w->lo[j]) : HUGE_VAL;
        const double shift_l = min2(quarter, max2(mu0 / max2(w->zl[j], root), SHIFT_LOWER * change));
        const double shift_u = min2(quarter, mu0 / max2(w->zu[j], root));
        w->sl[j] = w->has_lo[j] ? w->x[j] - w->lo[j] : 0.0;
        w->su[j] = w->has_hi[j] ? w->hi[j] - w->x[j] : 0.0;
        if (w->has_lo[j] && !(w->sl[j] >= shift_l)) {
            w->sl[j] = shift_l;
            w->x[j] = w->lo[j] + shift_l;
            if (w->has_hi[j]) w->su[j] = w->hi[j] - w->x[j];
        }
        if (w->has_hi[j] && !(w->su[j] >= shift_u)) {
            w->su[j] = shift_u;
            w->x[j] = w->hi[j] - shift_u;
            if (w->has_lo[j]) w->sl[j] = w->x[j] - w->lo[j];
        }
        if (w->has_lo[j]) w->zl[j] = max2(w->zl[j], mu0 / w->sl[j]);
        if (w->has_hi[j]) w->zu[j] = max2(w->zu[j], mu0 / w->su[j]);
    }
    eval_gradient(w);
    for (int j = 0; j < nb; j++) w->tmp_n[j] = w->grad[j] - w->zl[j] + w->zu[j];
    fit_multipliers(w);
}

/* The relative residual of the caller's guess in the reduced equalities, |Abar x - bbar| / |bbar|; leaves the
 * guess in x. A guess is worth starting from only when it is small: the previous frame of a motion (its residual
 * is the change of the problem, a few %), not an unrelated one (random postures), from which a warm start takes
 * more iterations than a cold one (docs/solver.md). */
static double guess_residual(sm_ipm_work* w, const double* x) {
    double r2 = 0.0;
    for (int j = 0; j < w->nb; j++) w->x[j] = x[w->bounded[j]] / w->tau;
    for (int i = 0; i < w->r; i++) {
        const double ri = dot(w->Abar[i], w->x, w->nb) - w->bbar[i];
        r2 += ri * ri;
    }
    const double b2 = dot(w->bbar, w->bbar, w->r);
    return r2 == 0.0 ? 0.0 : b2 > 0.0 ? sqrt(r2 / b2) : HUGE_VAL;
}

/* ---- iterations ------------------------------------------------------------------------------------------ */
typedef struct {
    double objective, complementarity, dual_scale;
} measures;

static measures residuals(sm_ipm_work* w) {
    const int nb = w->nb, r = w->r;
    measures q = {0.0, 0.0, OBJECTIVE_FLOOR};
    eval_gradient(w);
    for (int j = 0; j < nb; j++) {
        const double aty = w->aty[j];
        w->res_dual[j] = w->grad[j] - aty - w->zl[j] + w->zu[j];
        q.objective += w->cost[j] * w->x[j] * w->x[j] * w->x[j];
        q.complementarity += w->sl[j] * w->zl[j] + w->su[j] * w->zu[j]; /* (z = 0 without its bound) */
        q.dual_scale = max2(q.dual_scale, max2(max2(fabs(w->grad[j]), fabs(aty)), max2(w->zl[j], w->zu[j])));
    }
    for (int i = 0; i < r; i++) w->res_primal[i] = dot(w->Abar[i], w->x, nb) - w->bbar[i];
    return q;
}

/* Cholesky factor (lower) of normal = Abar diag^-1 Abar^T in place. A pivot lost to cancellation is raised
 * to a small positive one (a local dual regularisation): dy stays finite, and on an infeasible problem it
 * grows along the Farkas direction instead of being cut off. Returns 0 when the matrix is not finite. */
static int factor_normal(sm_ipm_work* w) {
    const int r = w->r, nb = w->nb;
    double largest = 0.0;
    for (int i = 0; i < r; i++) {
        double row[SM_IPM_N]; /* row i of Abar diag^-1 (restrict: the loop vectorises) */
        double* restrict scaled = row;
        const double* restrict a = w->Abar[i], * restrict d = w->inv_diag;
        for (int j = 0; j < nb; j++) scaled[j] = a[j] * d[j];
        for (int k = 0; k <= i; k++) w->normal[i][k] = dot(scaled, w->Abar[k], nb);
    }
    for (int i = 0; i < r; i++) largest = max2(largest, w->normal[i][i]);
    for (int k = 0; k < r; k++) {
        double d = w->normal[k][k];
        for (int c = 0; c < k; c++) d -= w->normal[k][c] * w->normal[k][c];
        if (!isfinite(d)) return 0;
        w->normal[k][k] = d > 1e-14 * largest ? sqrt(d) : sqrt(1e-14 * largest);
        for (int i = k + 1; i < r; i++) {
            double s = w->normal[i][k];
            for (int c = 0; c < k; c++) s -= w->normal[i][c] * w->normal[k][c];
            w->normal[i][k] = s / w->normal[k][k];
        }
    }
    return 1;
}

/* L L^T v = rhs in place; the backward substitution runs along the rows of L too (axpy form). */
static void solve_normal(const sm_ipm_work* w, double* restrict v) {
    const int r = w->r;
    for (int i = 0; i < r; i++) {
        const double* restrict row = w->normal[i];
        double s = v[i];
        for (int c = 0; c < i; c++) s -= row[c] * v[c];
        v[i] = s / row[i];
    }
    for (int i = r - 1; i >= 0; i--) {
        const double* restrict row = w->normal[i];
        const double vi = v[i] /= row[i];
        for (int c = 0; c < i; c++) v[c] -= row[c] * vi;
    }
}

/* Newton direction for the complementarity right-hand sides comp_l, comp_u (see docs/solver.md). The
 * reciprocals of the slacks are 0 for absent bounds, so those pairs drop out without a branch. */
static void direction(sm_ipm_work* w, const double* res_dual, double* dx, double* dy, double* dzl, double* dzu,
                      double* atdy) {
    const int nb = w->nb, r = w->r;
    double *rhat = w->tmp_n, scaled_rhat[SM_IPM_N];
    for (int j = 0; j < nb; j++) {
        rhat[j] = w->comp_l[j] * w->inv_sl[j] - w->comp_u[j] * w->inv_su[j] - res_dual[j];
        scaled_rhat[j] = rhat[j] * w->inv_diag[j];
    }
    for (int i = 0; i < r; i++) dy[i] = -w->res_primal[i] - dot(w->Abar[i], scaled_rhat, nb);
    solve_normal(w, dy);
    mul_transpose(w, dy, atdy);
    for (int j = 0; j < nb; j++) {
        dx[j] = (rhat[j] + atdy[j]) * w->inv_diag[j];
        dzl[j] = (w->comp_l[j] - w->zl[j] * dx[j]) * w->inv_sl[j];
        dzu[j] = (w->comp_u[j] + w->zu[j] * dx[j]) * w->inv_su[j];
    }
}

/* Largest step in (0, inf) that keeps every slack and bound multiplier nonnegative: 1 / the fastest relative
 * decrease (the reciprocals are 0 for absent bounds, and then so are the multipliers and their steps). */
static double step_to_boundary(const sm_ipm_work* w, const double* dx, const double* dzl, const double* dzu) {
    double rate = 0.0;
    for (int j = 0; j < w->nb; j++) {
        rate = max2(rate, max2(-dx[j] * w->inv_sl[j], dx[j] * w->inv_su[j]));
        rate = max2(rate, max2(-dzl[j] * w->inv_zl[j], -dzu[j] * w->inv_zu[j]));
    }
    return rate > 0 ? 1.0 / rate : DBL_MAX;
}

/* Farkas certificate from the direction of y (the multipliers, or their last step, which grows along the
 * certificate when the problem is infeasible): if b^T y exceeds the largest value of y^T A x over the box,
 * no x in the box satisfies A x = b. */
static int certifies_infeasible(const sm_ipm_work* w, const double* y) {
    const int nb = w->nb, r = w->r;
    const double ny = sqrt(dot(y, y, r));
    if (!(ny > 0)) return 0;
    double margin = dot(w->bbar, y, r) / ny, aty[SM_IPM_N];
    mul_transpose(w, y, aty);
    for (int j = 0; j < nb; j++) {
        const double t = aty[j] / ny;
        if (t > 0) {
            if (w->has_hi[j])
                margin -= t * w->hi[j];
            else if (t > SIGN_TOL)
                return 0;
        } else if (t < 0) {
            if (w->has_lo[j])
                margin -= t * w->lo[j];
            else if (-t > SIGN_TOL)
                return 0;
        }
    }
    return margin > INFEASIBLE_TOL;
}

/* The certificate's margin is at most |A x - b|_2 + SIGN_TOL |x|_1 for the iterate x, which lies in the box
 * (b^T y^ = y^T (b - A x) + (A^T y^)^T x): below INFEASIBLE_TOL no certificate can pass, so none is computed. */
static int could_certify(const sm_ipm_work* w) {
    double x1 = 0.0;
    for (int j = 0; j < w->nb; j++) x1 += fabs(w->x[j]);
    return sqrt(dot(w->res_primal, w->res_primal, w->r)) + SIGN_TOL * x1 > INFEASIBLE_TOL;
}

/* ---- back to the caller's variables -------------------------------------------------------------------- */
static void map_back(const sm_ipm_work* w, const double* A, const double* b, const double* lo, double* x) {
    const int n = w->n, m = w->m;
    double t[SM_IPM_M], c[SM_IPM_M];
    for (int j = 0; j < n; j++) x[j] = w->kind[j] == SM_IPM_FIXED ? lo[j] : 0.0;
    for (int j = 0; j < w->nb; j++) { /* the slacks are exact; x may be off its bound by a rounding error */
        double v = w->x[j];
        if (w->has_lo[j]) v = max2(v, w->lo[j]);
        if (w->has_hi[j]) v = min2(v, w->hi[j]);
        x[w->bounded[j]] = w->tau * v;
    }
    if (w->kf == 0) return;
    /* free variables: R x_free = (Q^T (b - A_fixed x_fixed - A_bounded x_bounded))[0..kf), row-equilibrated */
    for (int i = 0; i < m; i++) t[i] = (b[i] - dot(A + (size_t)i * n, x, n)) * w->row_scale[i]; /* (x free = 0 here) */
    for (int k = 0; k < w->kf; k++) { /* the reduction's row swaps and eliminations, in order */
        const int q = w->free_row[k];
        const double s = t[k];
        t[k] = t[q];
        t[q] = s;
        for (int i = k + 1; i < m; i++) t[i] -= w->Qf[k][i] * t[k];
    }
    for (int k = w->kf - 1; k >= 0; k--) {
        c[k] = t[k];
        for (int p = k + 1; p < w->kf; p++) c[k] -= w->Uf[k][p] * c[p];
        c[k] /= w->Uf[k][k];
    }
    for (int k = 0; k < w->kf; k++) x[w->free_var[k]] = c[k];
}

static void report(sm_ipm_info* info, int n, int m, const double* A, const double* b, const double* cost,
                   const double* x) {
    double r2 = 0.0, f = 0.0;
    for (int i = 0; i < m; i++) {
        const double ri = dot(A + (size_t)i * n, x, n) - b[i];
        r2 += ri * ri;
    }
    for (int j = 0; j < n; j++) f += cost[j] * x[j] * x[j] * x[j];
    info->residual = sqrt(r2);
    info->objective = f;
}

/* Always leaves a finite x: the caller's guess (or 0) clipped into the bounds where they make sense. */
static void finite_fallback(int n, const double* lo, const double* hi, double* x) {
    for (int j = 0; j < n; j++) {
        double v = isfinite(x[j]) ? x[j] : 0.0;
        if (isfinite(lo[j]) && v < lo[j]) v = lo[j];
        if (isfinite(hi[j]) && v > hi[j]) v = hi[j];
        x[j] = isfinite(v) ? v : 0.0;
    }
}

static int finite_direction(const sm_ipm_work* w) {
    double s = 0.0;
    for (int j = 0; j < w->nb; j++) s += w->dx[j] + w->dzl[j] + w->dzu[j];
    for (int i = 0; i < w->r; i++) s += w->dy[i];
    return isfinite(s);
}

int sm_ipm_solve(sm_ipm_work* w, const sm_ipm_settings* settings, int n, int m, const double* A, const double* b,
                 const double* cost, const double* lo, const double* hi, double* x, sm_ipm_info* info) {
    sm_ipm_settings defaults;
    if (!settings) {
        sm_ipm_default_settings(&defaults);
        settings = &defaults;
    }
    memset(info, 0, sizeof *info);
    if (!w) return fail(info, SM_IPM_BAD_INPUT, "the workspace is NULL");
    if (check_input(settings, n, m, A, b, cost, lo, hi, x, info) != SM_IPM_CONVERGED) {
        if (x && lo && hi && n > 0 && n <= SM_IPM_MAXN) finite_fallback(n, lo, hi, x);
        return info->status;
    }
    if (reduce(w, n, m, A, b, lo, hi, info) != SM_IPM_CONVERGED) {
        finite_fallback(n, lo, hi, x);
        report(info, n, m, A, b, cost, x);
        return info->status;
    }
    scale(w, cost, lo, hi);
    const int multipliers = settings->warm_start == 2 && w->has_duals == 1 && w->prev_n == n;
    w->has_duals = 0; /* until this solve converges */
    const double change = settings->warm_start ? guess_residual(w, x) : HUGE_VAL;
    if (change <= WARM_RESIDUAL && multipliers)
        start_shifted(w, change);
    else if (change <= WARM_RESIDUAL)
        start(w, MARGIN_WARM, MU0_WARM);
    else {
        memcpy(w->x, w->tmp_n, sizeof w->x); /* the least-norm solution left there by scale() */
        start(w, MARGIN_COLD, MU0_COLD);
    }

    const double b_norm = sqrt(dot(b, b, m));
    const int nb = w->nb;
    double mu_start = 0.0, primal_start = 0.0, primal_before = HUGE_VAL;
    for (int it = 0;; it++) {
        info->iterations = it;
        const measures q = residuals(w);
        const double primal = norm_inf(w->res_primal, w->r);
        info->dual_residual = norm_inf(w->res_dual, nb) / q.dual_scale;
        info->gap = q.complementarity / max2(q.objective, OBJECTIVE_FLOOR);
        if (info->dual_residual <= settings->tol_dual && info->gap <= settings->tol_gap) {
            map_back(w, A, b, lo, x); /* the primal test is on the caller's equalities */
            report(info, n, m, A, b, cost, x);
            if (info->residual <= settings->tol_primal * max2(b_norm, 1.0)) {
                info->status = SM_IPM_CONVERGED;
                const double to_caller = 1.0 / (w->kappa * w->tau); /* kept for a warm start of the next frame */
                for (int v = 0; v < n; v++) w->prev_zl[v] = w->prev_zu[v] = 0.0;
                for (int j = 0; j < nb; j++) {
                    w->prev_zl[w->bounded[j]] = w->zl[j] * to_caller;
                    w->prev_zu[w->bounded[j]] = w->zu[j] * to_caller;
                }
                w->has_duals = 1;
                w->prev_n = n;
                return info->status;
            }
        }
        /* a certificate is looked for only when the equalities stop improving (halving per iteration) and
         * only while one could exist (see could_certify); after that the iterations may go closer to the bounds
         * and correct for the curvature of the gradient (the iterates need no longer stay well inside for an
         * infeasible problem to show itself) */
        const int late = !could_certify(w);
        if (primal > 0.5 * primal_before && !late &&
            (certifies_infeasible(w, w->y) || certifies_infeasible(w, w->dy))) {
            fail(info, SM_IPM_INFEASIBLE,
                 "infeasible: no x within the bounds satisfies A x = b (Farkas certificate at iteration %d)", it);
            break;
        }
        primal_before = primal;
        if (it >= settings->max_iter) {
            map_back(w, A, b, lo, x);
            report(info, n, m, A, b, cost, x);
            fail(info, SM_IPM_MAX_ITER, "iteration limit %d reached (residual %.3g, dual %.3g, gap %.3g)",
                 settings->max_iter, info->residual, info->dual_residual, info->gap);
            break;
        }
        const double mu = w->nbounds ? q.complementarity / w->nbounds : 0.0;
        for (int j = 0; j < nb; j++) { /* the divisions of the iteration, once */
            w->inv_sl[j] = w->has_lo[j] ? 1.0 / w->sl[j] : 0.0;
            w->inv_su[j] = w->has_hi[j] ? 1.0 / w->su[j] : 0.0;
            w->inv_zl[j] = w->has_lo[j] ? 1.0 / w->zl[j] : 0.0;
            w->inv_zu[j] = w->has_hi[j] ? 1.0 / w->zu[j] : 0.0;
            w->inv_diag[j] = 1.0 / (w->hess[j] + REGULARIZATION + w->zl[j] * w->inv_sl[j] + w->zu[j] * w->inv_su[j]);
        }
        if (!factor_normal(w)) {
            fail(info, SM_IPM_NUMERICAL, "the normal equations broke down at iteration %d", it);
            break;
        }
        /* predictor: the affine-scaling direction */
        for (int j = 0; j < nb; j++) {
            w->comp_l[j] = -w->sl[j] * w->zl[j];
            w->comp_u[j] = -w->su[j] * w->zu[j];
        }
        direction(w, w->res_dual, w->ax, w->ay, w->azl, w->azu, w->tmp_n2);
        const double a_aff = min2(1.0, step_to_boundary(w, w->ax, w->azl, w->azu));
        double mu_aff = 0.0;
        for (int j = 0; j < nb; j++) /* (z and dz are 0 without the bound) */
            mu_aff += (w->sl[j] + a_aff * w->ax[j]) * (w->zl[j] + a_aff * w->azl[j]) +
                      (w->su[j] - a_aff * w->ax[j]) * (w->zu[j] + a_aff * w->azu[j]);
        mu_aff = w->nbounds ? mu_aff / w->nbounds : 0.0;
        const double ratio = mu > 0 ? min2(1.0, mu_aff / mu) : 0.0;
        /* ... but never below a share of the primal infeasibility that is left: an infeasible problem then
         * keeps the iterates interior while y grows along the Farkas direction */
        if (it == 0) {
            mu_start = mu;
            primal_start = primal;
        }
        const double floor_mu = primal_start > 0 ? MU_COUPLING * mu_start * primal / primal_start : 0.0;
        const double target = max2(ratio * ratio * ratio * mu, floor_mu);
        /* corrector: centring towards sigma mu plus Mehrotra's second-order term */
        for (int j = 0; j < nb; j++) { /* (used only times 1/s, which is 0 without the bound) */
            w->comp_l[j] = target - w->sl[j] * w->zl[j] - w->ax[j] * w->azl[j];
            w->comp_u[j] = target - w->su[j] * w->zu[j] + w->ax[j] * w->azu[j];
        }
        /* late, the gradient's own second-order term 3 w dx^2 (as Mehrotra's dx dz for the complementarity) */
        double res_dual[SM_IPM_N];
        for (int j = 0; j < nb; j++)
            res_dual[j] = w->res_dual[j] + (late ? 3.0 * w->cost[j] * w->ax[j] * w->ax[j] : 0.0);
        direction(w, res_dual, w->dx, w->dy, w->dzl, w->dzu, w->atdy);
        const double a =
            min2(1.0, (late ? STEP_FRACTION_LATE : STEP_FRACTION) * step_to_boundary(w, w->dx, w->dzl, w->dzu));
        if (!finite_direction(w)) {
            fail(info, SM_IPM_NUMERICAL, "the Newton direction is not finite at iteration %d", it);
            break;
        }
        if (!(a >= MIN_STEP) && !late && /* a last look for a certificate, the affine direction's too */
            (certifies_infeasible(w, w->y) || certifies_infeasible(w, w->dy) || certifies_infeasible(w, w->ay))) {
            fail(info, SM_IPM_INFEASIBLE,
                 "infeasible: no x within the bounds satisfies A x = b (Farkas certificate at iteration %d)", it);
            break;
        }
        if (!(a >= MIN_STEP)) {
            fail(info, SM_IPM_NUMERICAL, "step length %.3g at iteration %d: no progress", a, it);
            break;
        }
        for (int j = 0; j < nb; j++) {
            w->x[j] += a * w->dx[j];
            w->sl[j] += a * w->dx[j];
            w->su[j] -= a * w->dx[j];
            w->zl[j] += a * w->dzl[j];
            w->zu[j] += a * w->dzu[j];
            w->aty[j] += a * w->atdy[j]; /* A^T y follows y without another product */
        }
        for (int i = 0; i < w->r; i++) w->y[i] += a * w->dy[i];
    }
    if (info->status != SM_IPM_MAX_ITER) { /* the last iterate, finite: every step taken was */
        map_back(w, A, b, lo, x);
        report(info, n, m, A, b, cost, x);
    }
    return info->status;
}
