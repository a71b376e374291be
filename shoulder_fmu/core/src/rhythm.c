/* rhythm.c - the shoulder rhythm and the ribcage constraint on the scapula (seed 2.2.2).
 *
 * Rhythm: each girdle angle is linear in the regressors 1, e, e sin p, e^2 sin p of the humerothoracic
 * elevation e and plane p (de Groot & Brand 2001's form with the plane entering through e sin p, so it is
 * continuous at e = 0 and across the plane's +-180 deg wrap; fit: docs/geometry.md). Carried as time jets.
 *
 * Ribcage: the superior and inferior angles of the scapula must stay within the range of ribcage levels they
 * had in the measured motion. Violations are removed by small steps (at most 1 deg) of the scapula's three
 * angles, each the least-norm Gauss-Newton step on the violated levels, until both are satisfied. */
#include "sm_internal.h"

#define RIBCAGE_MAX_STEPS  60
#define RIBCAGE_STEP_LIMIT (SM_PI / 180.0)
#define RIBCAGE_TOLERANCE  1e-9

void sm_rhythm(const sm_model* m, jet plane, jet elevation, jet girdle[SM_NGIRDLE]) {
    const jet es = jet_mul(elevation, jet_sin(plane));
    const jet regressor[4] = {jet_make(1.0, 0.0, 0.0), elevation, es, jet_mul(elevation, es)};
    for (int k = 0; k < SM_NGIRDLE; k++) {
        girdle[k] = jet_make(0.0, 0.0, 0.0);
        for (int j = 0; j < 4; j++) girdle[k] = jet_add(girdle[k], jet_scale(regressor[j], m->girdle.rhythm[k][j]));
    }
}

void sm_girdle_chain(const sm_model* m, const double a[SM_NGIRDLE], const double corr[3], double C[9], double S[9],
                     double ac[3], double aa[3]) {
    double A[9], t[3];
    const sm_girdle* g = &m->girdle;
    m3_axis_rotation(C, 1, a[SM_GIRDLE_CLAVICLE_PROTRACTION]);
    m3_axis_rotation(A, 0, -a[SM_GIRDLE_CLAVICLE_ELEVATION]);
    m3_mul(C, C, A);
    m3_axis_rotation(S, 1, a[SM_GIRDLE_SCAPULA_PROTRACTION] + corr[0]);
    m3_axis_rotation(A, 0, -(a[SM_GIRDLE_SCAPULA_LATERAL_ROTATION] + corr[1]));
    m3_mul(S, S, A);
    m3_axis_rotation(A, 2, a[SM_GIRDLE_SCAPULA_TILT] + corr[2]);
    m3_mul(S, S, A);
    m3_mulv(t, C, g->ac_clavicle);
    v3_add(ac, g->sc, t);
    m3_mulv(t, S, g->ac_scapula);
    v3_sub(aa, ac, t);
}

double sm_ribcage_level(const sm_model* m, const double x[3], double gradient[3]) {
    const sm_girdle* g = &m->girdle;
    double r[3], u[3];
    v3_sub(r, x, g->ribcage_centre);
    m3_mulv(u, g->ribcage_axes, r);
    for (int k = 0; k < 3; k++) u[k] /= g->ribcage_radii[k];
    const double level = v3_norm(u);
    if (gradient) {
        for (int k = 0; k < 3; k++) u[k] /= g->ribcage_radii[k] * (level > 0 ? level : 1.0);
        m3_tmulv(gradient, g->ribcage_axes, u);
    }
    return level;
}

/* Returns 0 when the rhythm satisfies the constraint, 1 when corrected, -1 when not met within the steps. */
int sm_ribcage_correction(const sm_model* m, const double girdle[SM_NGIRDLE], double corr[3]) {
    v3_set(corr, 0.0, 0.0, 0.0);
    for (int step = 0; step <= RIBCAGE_MAX_STEPS; step++) {
        double C[9], S[9], ac[3], aa[3], J[SM_NCONTACT][3], res[SM_NCONTACT];
        int n = 0;
        sm_girdle_chain(m, girdle, corr, C, S, ac, aa);
        for (int k = 0; k < SM_NCONTACT; k++) {
            double x[3], grad[3], arm[3], axis[3], R[9];
            m3_mulv(x, S, m->girdle.contact[k]);
            v3_add(x, aa, x);
            const double level = sm_ribcage_level(m, x, grad);
            const double* band = m->girdle.contact_level[k];
            const double target = level < band[0] ? band[0] : (level > band[1] ? band[1] : level);
            if (fabs(level - target) <= RIBCAGE_TOLERANCE) continue;
            /* d x / d(angle): rotations of the scapula about AC, about thorax y, the turned x, and scapula z */
            v3_sub(arm, x, ac);
            v3_set(axis, 0.0, 1.0, 0.0);
            v3_cross(J[n], axis, arm);
            m3_axis_rotation(R, 1, girdle[SM_GIRDLE_SCAPULA_PROTRACTION] + corr[0]);
            v3_set(axis, -R[0], -R[3], -R[6]);
            double dx1[3], dx2[3];
            v3_cross(dx1, axis, arm);
            v3_set(axis, S[2], S[5], S[8]);
            v3_cross(dx2, axis, arm);
            const double j0 = v3_dot(grad, J[n]), j1 = v3_dot(grad, dx1), j2 = v3_dot(grad, dx2);
            v3_set(J[n], j0, j1, j2);
            res[n++] = level - target;
        }
        if (n == 0) return step > 0;
        if (step == RIBCAGE_MAX_STEPS) break;
        /* least-norm step: delta = -J^T (J J^T)^-1 res */
        double lambda[SM_NCONTACT] = {0.0, 0.0}, delta[3];
        if (n == 1) {
            const double jj = v3_dot(J[0], J[0]);
            if (jj <= 0) break;
            lambda[0] = res[0] / jj;
        } else {
            const double a = v3_dot(J[0], J[0]), b = v3_dot(J[0], J[1]), c = v3_dot(J[1], J[1]);
            const double det = a * c - b * b;
            if (det <= 1e-12 * a * c) { /* parallel rows: satisfy the larger violation */
                if (a <= 0) break;
                lambda[0] = res[0] / a;
            } else {
                lambda[0] = (c * res[0] - b * res[1]) / det;
                lambda[1] = (a * res[1] - b * res[0]) / det;
            }
        }
        v3_set(delta, 0.0, 0.0, 0.0);
        for (int k = 0; k < n; k++) v3_addscaled(delta, J[k], -lambda[k]);
        const double size = v3_norm(delta);
        if (size > RIBCAGE_STEP_LIMIT) v3_scale(delta, delta, RIBCAGE_STEP_LIMIT / size);
        v3_add(corr, corr, delta);
    }
    return -1;
}
