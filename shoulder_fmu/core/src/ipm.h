/* ipm.h - workspace of the dense interior-point solver (ipm.c). Its API is the "dense solver" block of
 * shoulder.h; the layout is here so that sm_data can hold a workspace by value (copied with memcpy).
 *
 * The solver works on a reduced problem (docs/solver.md): fixed variables are substituted, the free
 * (unbounded, cost-free) ones are eliminated exactly by sparse Gaussian elimination of their columns, and the
 * remaining equalities are replaced by an equivalent set with orthonormal rows. Only the bounded variables
 * enter the interior-point iterations. */
#ifndef SM_IPM_H
#define SM_IPM_H

#include "shoulder.h"

#define SM_IPM_N SM_IPM_MAXN
#define SM_IPM_M SM_IPM_MAXM

struct sm_ipm_work {
    int n, m;                      /* sizes of the caller's problem */
    int nb;                        /* bounded variables: the unknowns of the interior-point iterations */
    int nf, kf;                    /* free variables, and how many of them are determined (rank of their columns) */
    int r;                         /* independent equalities left on the bounded variables */
    int nbounds;                   /* finite bounds of the bounded variables (complementarity pairs) */
    int kind[SM_IPM_N];            /* SM_IPM_FIXED / FREE / BOUNDED, per caller variable */
    int bounded[SM_IPM_N];         /* reduced index -> caller index */
    int free_var[SM_IPM_N];        /* free variables in pivot order -> caller index */
    double row_scale[SM_IPM_M];    /* 1 / |row i of A| */
    double Qf[SM_IPM_N][SM_IPM_M]; /* free columns, then step k's multipliers in Qf[k][k+1..m) (first kf) */
    double Uf[SM_IPM_M][SM_IPM_N]; /* the pivot rows' free entries, upper triangular, kf x nf */
    int free_row[SM_IPM_M];        /* step k swapped rows k and free_row[k] before its elimination */
    int pivot_row[SM_IPM_M], pivot_col[SM_IPM_M], npivot; /* the last elimination's pivots (positions at each step) */
    double Abar[SM_IPM_M][SM_IPM_N]; /* r x nb equalities on the bounded variables, orthonormal rows */
    double bbar[SM_IPM_M];
    /* the reduced problem in scaled units: x = x_caller / tau, objective = kappa * caller objective */
    double tau, kappa;
    double lo[SM_IPM_N], hi[SM_IPM_N], cost[SM_IPM_N];
    unsigned char has_lo[SM_IPM_N], has_hi[SM_IPM_N];
    /* iterate: primal x, equality multipliers y, bound multipliers zl (x >= lo) and zu (x <= hi) */
    double x[SM_IPM_N], y[SM_IPM_M], zl[SM_IPM_N], zu[SM_IPM_N];
    double sl[SM_IPM_N], su[SM_IPM_N];     /* slacks x - lo, hi - x, kept apart so that they stay exact near a bound */
    double grad[SM_IPM_N], hess[SM_IPM_N]; /* of the objective at x (the Hessian is diagonal) */
    double res_dual[SM_IPM_N], res_primal[SM_IPM_M];
    double inv_diag[SM_IPM_N]; /* 1 / (Hessian + zl/sl + zu/su + regularisation) */
    double inv_sl[SM_IPM_N], inv_su[SM_IPM_N], inv_zl[SM_IPM_N], inv_zu[SM_IPM_N]; /* 1/s, 1/z; 0 without the bound */
    double normal[SM_IPM_M][SM_IPM_M]; /* Abar diag^-1 Abar^T and then its Cholesky factor */
    double dx[SM_IPM_N], dy[SM_IPM_M], dzl[SM_IPM_N], dzu[SM_IPM_N]; /* combined direction */
    double ax[SM_IPM_N], ay[SM_IPM_M], azl[SM_IPM_N], azu[SM_IPM_N]; /* affine (predictor) direction */
    double comp_l[SM_IPM_N], comp_u[SM_IPM_N];                       /* right-hand sides of the complementarity rows */
    double aty[SM_IPM_N], atdy[SM_IPM_N]; /* Abar^T y, updated with the steps; Abar^T dy of the last step */
    double tmp_n[SM_IPM_N], tmp_n2[SM_IPM_N];
    /* after a converged solve: its bound multipliers in caller units, per caller variable (warm_start 2) */
    int has_duals, prev_n;
    double prev_zl[SM_IPM_N], prev_zu[SM_IPM_N];
};

enum { SM_IPM_FIXED = 0, SM_IPM_FREE = 1, SM_IPM_BOUNDED = 2 };

#endif /* SM_IPM_H */
