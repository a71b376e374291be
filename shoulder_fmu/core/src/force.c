/* force.c - muscle force prediction (seed 2.4, SPEC 4.4): the load-sharing problem of one frame, its solution
 * by the interior-point method and the derived outputs.
 *
 * Unknowns x (SM_X_*): 38 muscle tensions, 3 ligament tensions, the SC, AC and GH contact forces (each the force
 * of the proximal body on the distal one: thorax on clavicle, clavicle on scapula, scapula on humerus), the two
 * scapulothoracic forces (thorax on scapula along the ribcage normal), the 8 glenoid stability coefficients and
 * the thorax's moment on the clavicle about the clavicle's long axis (free: the SC joint holds the clavicle's axial
 * rotation, which the thoracoscapular model's clavicle does not have; without it, every muscle on the clavicle
 * needs another to balance its moment about that axis, and the anterior deltoid could hardly work).
 * Rows (22): elbow flexion moment; the arm (humerus, forearm, hand) about GH, force and moment; the massless
 * scapula about AC; the massless clavicle about SC, which also takes the SC joint's moment about the clavicle's long
 * axis (its axial rotation is held); glenohumeral stability J_gh + sum c_i S_i = 0. Moment rows
 * are divided by the subject's upper arm length, so every row is in newtons (docs/force.md). */
#include "sm_internal.h"

/* Lippitt & Matsen (1993) dislocation force ratios, shear over compression, in 8 directions of the glenoid plane:
 * 0 superior, 45, 90 anterior, 135, 180 inferior, 225, 270 posterior, 315 (seed fig. 2; the labels of the oblique
 * directions are our reading of the figure, SPEC 4.4). */
static const double DISLOCATION_RATIO[SM_NSTABILITY] = {0.51, 0.33, 0.29, 0.40, 0.56, 0.43, 0.30, 0.35};

double sm_dislocation_ratio(int direction) {
    return direction >= 0 && direction < SM_NSTABILITY ? DISLOCATION_RATIO[direction] : 0.0;
}

#define SOLUTION_MOVED 1e-7 /* of the largest unknown: a solution that changed less did not move */

enum { ROW_ELBOW = 0, ROW_ARM = 1, ROW_SCAPULA = 7, ROW_CLAVICLE = 13, ROW_STABILITY = 19 };

static int on_arm(int body) { return body == SM_BODY_HUMERUS || body == SM_BODY_FOREARM || body == SM_BODY_HAND; }

/* Column col gets the wrench of a unit force u at p on the free body whose 6 rows start at row (moments about o). */
static void add_wrench(double* A, int row, int col, const double u[3], const double p[3], const double o[3],
                       double inv_len) {
    double r[3], t[3];
    v3_sub(r, p, o);
    v3_cross(t, r, u);
    for (int k = 0; k < 3; k++) {
        A[(row + k) * SM_NX + col] += u[k];
        A[(row + 3 + k) * SM_NX + col] += t[k] * inv_len;
    }
}

/* A muscle's wrenches on the free bodies (muscles.c: its path's pull on each, per unit tension). */
static void add_muscle(sm_data* d, int i, double inv_len) {
    static const int ROW[3] = {[SM_EQ_ARM] = ROW_ARM, [SM_EQ_SCAPULA] = ROW_SCAPULA, [SM_EQ_CLAVICLE] = ROW_CLAVICLE};
    const int col = SM_X_MUSCLE + i;
    for (int e = 0; e < 3; e++)
        for (int k = 0; k < 3; k++) {
            d->A[(ROW[e] + k) * SM_NX + col] += d->muscle_wrench[i][e][k];
            d->A[(ROW[e] + 3 + k) * SM_NX + col] += d->muscle_wrench[i][e][3 + k] * inv_len;
        }
    d->A[ROW_ELBOW * SM_NX + col] += v3_dot(d->muscle_wrench[i][SM_EQ_FOREARM] + 3, d->elbow_axis) * inv_len;
}

/* A ligament pulling on the bodies of its two ends; each free body counts the ends it holds when the other end
 * lies outside it. */
static void add_ligament(sm_data* d, int l, const int body[2], double inv_len) {
    const int col = SM_X_LIGAMENT + l;
    for (int e = 0; e < 2; e++) {
        const int b = body[e], other = body[1 - e];
        const double* u = d->ligament_dir[l][e];
        const double* p = d->ligament_point[l][e];
        if (on_arm(b) && !on_arm(other)) add_wrench(d->A, ROW_ARM, col, u, p, d->gh, inv_len);
        if (b == SM_BODY_SCAPULA && other != SM_BODY_SCAPULA) add_wrench(d->A, ROW_SCAPULA, col, u, p, d->ac, inv_len);
        if (b == SM_BODY_CLAVICLE && other != SM_BODY_CLAVICLE)
            add_wrench(d->A, ROW_CLAVICLE, col, u, p, d->sc, inv_len);
    }
}

/* Edge i of the stability cone, the direction of a humerus-on-glenoid force at the dislocation threshold:
 * into the glenoid (-normal) plus theta * ratio_i of shear toward direction i. */
static void stability_edge(const sm_model* m, const sm_data* d, int i, double S[3]) {
    const double* G = d->glenoid_R;
    const double a = i * (SM_PI / 4.0), ratio = m->opt.stability_multiplier * DISLOCATION_RATIO[i];
    for (int k = 0; k < 3; k++) S[k] = -G[3 * k] + ratio * (cos(a) * G[3 * k + 1] + sin(a) * G[3 * k + 2]);
}

void sm_assemble(const sm_model* m, sm_data* d) {
    const double inv_len = 1.0 / m->seg[SM_SEG_UPPER_ARM].length;
    memset(d->A, 0, sizeof d->A);
    memset(d->b, 0, sizeof d->b);
    for (int i = 0; i < SM_NMUSCLE; i++) add_muscle(d, i, inv_len);
    for (int l = 0; l < SM_NLIGAMENT; l++) add_ligament(d, l, m->ligament_body[l], inv_len);
    for (int k = 0; k < 3; k++) {
        double e[3] = {0, 0, 0}, minus_e[3] = {0, 0, 0};
        e[k] = 1.0;
        minus_e[k] = -1.0;
        add_wrench(d->A, ROW_CLAVICLE, SM_X_SC + k, e, d->sc, d->sc, inv_len);
        add_wrench(d->A, ROW_SCAPULA, SM_X_AC + k, e, d->ac, d->ac, inv_len);
        add_wrench(d->A, ROW_CLAVICLE, SM_X_AC + k, minus_e, d->ac, d->sc, inv_len);
        add_wrench(d->A, ROW_ARM, SM_X_GH + k, e, d->gh, d->gh, inv_len);
        add_wrench(d->A, ROW_SCAPULA, SM_X_GH + k, minus_e, d->gh, d->ac, inv_len);
        d->A[(ROW_STABILITY + k) * SM_NX + SM_X_GH + k] = 1.0;
    }
    for (int s = 0; s < SM_NCONTACT; s++)
        add_wrench(d->A, ROW_SCAPULA, SM_X_SCAPULOTHORACIC + s, d->st_normal[s], d->st_point[s], d->ac, inv_len);
    /* the thorax's moment on the clavicle about the clavicle's long axis (its z axis, SC to AC) */
    const double* C = d->body_R[SM_BODY_CLAVICLE];
    for (int k = 0; k < 3; k++) d->A[(ROW_CLAVICLE + 3 + k) * SM_NX + SM_X_SC_MOMENT] = C[3 * k + 2] * inv_len;
    for (int i = 0; i < SM_NSTABILITY; i++) {
        double S[3];
        stability_edge(m, d, i, S);
        for (int k = 0; k < 3; k++) d->A[(ROW_STABILITY + k) * SM_NX + SM_X_STABILITY + i] = S[k];
    }
    /* the external loads of the arm move to the right-hand side */
    const double* F = d->joint_force[SM_JOINT_SHOULDER];
    const double* M = d->joint_moment[SM_JOINT_SHOULDER];
    d->b[ROW_ELBOW] = -v3_dot(d->joint_moment[SM_JOINT_ELBOW], d->elbow_axis) * inv_len;
    for (int k = 0; k < 3; k++) {
        d->b[ROW_ARM + k] = -F[k];
        d->b[ROW_ARM + 3 + k] = -M[k] * inv_len;
    }
    /* bounds and cost: muscles 0..u (cost (f / PCSA[cm^2])^3), ligaments 0 unless enabled, contacts free,
     * scapulothoracic forces and stability coefficients >= 0 */
    for (int j = 0; j < SM_NX; j++) {
        d->lo[j] = -HUGE_VAL;
        d->hi[j] = HUGE_VAL;
        d->cost[j] = 0.0;
    }
    for (int i = 0; i < SM_NMUSCLE; i++) {
        const double pcsa_cm2 = m->muscle_pcsa[i] * 1e4;
        d->lo[SM_X_MUSCLE + i] = 0.0;
        d->hi[SM_X_MUSCLE + i] = m->muscle_max_force[i];
        d->cost[SM_X_MUSCLE + i] = 1.0 / (pcsa_cm2 * pcsa_cm2 * pcsa_cm2);
    }
    for (int l = 0; l < SM_NLIGAMENT; l++) {
        d->lo[SM_X_LIGAMENT + l] = 0.0;
        d->hi[SM_X_LIGAMENT + l] = m->opt.ligaments ? HUGE_VAL : 0.0;
    }
    for (int j = SM_X_SCAPULOTHORACIC; j < SM_X_SC_MOMENT; j++) d->lo[j] = 0.0;
}

void sm_relax_capacity(sm_data* d) {
    for (int i = 0; i < SM_NMUSCLE; i++) d->hi[SM_X_MUSCLE + i] = HUGE_VAL;
}

/* Bounded problem first; when it has no solution the task exceeds the subject's capacity: solve again without the
 * muscles' upper bounds and report activations above 1. */
void sm_solve_forces(const sm_model* m, sm_data* d) {
    sm_ipm_settings settings;
    sm_ipm_default_settings(&settings);
    /* from the previous frame's solution and the bound multipliers kept in the workspace; when the frame before
     * converged too and the solution moved (beyond the solver's tolerance: a held posture's solves differ only in
     * their rounding, and from its own solution a repeated problem takes no iteration), the guess goes on from the
     * previous solution as it changed from the one before (forces change smoothly in a motion): 4.53 -> 4.17
     * iterations a frame on the long recording's moving arm (docs/solver.md) */
    settings.warm_start = d->have_solution ? 2 : 0;
    double x[SM_NX], moved = 0.0, size = 0.0;
    for (int j = 0; j < SM_NX; j++) {
        const double step = fabs(d->x[j] - d->x_before[j]), value = fabs(d->x[j]);
        if (step > moved) moved = step;
        if (value > size) size = value;
    }
    const int extrapolate = d->have_solution && d->had_solution && moved > SOLUTION_MOVED * size;
    for (int j = 0; j < SM_NX; j++) x[j] = extrapolate ? 2.0 * d->x[j] - d->x_before[j] : d->x[j];
    sm_assemble(m, d);
    int status = sm_ipm_solve(&d->ipm, &settings, SM_NX, SM_NEQ, d->A, d->b, d->cost, d->lo, d->hi, x, &d->ipm_info);
    int iterations = d->ipm_info.iterations;
    d->capacity_exceeded = 0;
    if (status == SM_IPM_INFEASIBLE || status == SM_IPM_MAX_ITER || status == SM_IPM_NUMERICAL) {
        memcpy(x, d->x, sizeof x);
        settings.warm_start = d->have_solution ? 1 : 0;
        sm_relax_capacity(d); /* A, b and the costs stay */
        status = sm_ipm_solve(&d->ipm, &settings, SM_NX, SM_NEQ, d->A, d->b, d->cost, d->lo, d->hi, x, &d->ipm_info);
        iterations += d->ipm_info.iterations;
        for (int i = 0; i < SM_NMUSCLE; i++)
            if (x[SM_X_MUSCLE + i] > m->muscle_max_force[i] * (1.0 + 1e-9)) d->capacity_exceeded = 1;
    }
    sm_accept_solution(m, d, x, status, iterations);
}

void sm_accept_solution(const sm_model* m, sm_data* d, const double* x, int solver_status, int iterations) {
    (void)m;
    memcpy(d->x_before, d->x, sizeof d->x);
    d->had_solution = d->have_solution;
    memcpy(d->x, x, sizeof d->x);
    d->have_solution = solver_status == SM_IPM_CONVERGED;
    d->solver_status = solver_status;
    d->solver_iterations = iterations;
    double r[SM_NEQ], r2 = 0.0, objective = 0.0;
    for (int i = 0; i < SM_NEQ; i++) r[i] = -d->b[i];
    for (int j = 0; j < SM_NX; j++) /* column by column: the rows' sums are independent chains, each in j order */
        for (int i = 0; i < SM_NEQ; i++) r[i] += d->A[i * SM_NX + j] * x[j];
    for (int i = 0; i < SM_NEQ; i++) r2 += r[i] * r[i];
    for (int j = 0; j < SM_NX; j++) objective += d->cost[j] * x[j] * x[j] * x[j];
    d->residual = sqrt(r2);
    d->objective = objective;
    if (solver_status != SM_IPM_CONVERGED)
        sm_report(d, SM_WARNING, "muscle force solver: %s",
                  d->ipm_info.message[0] ? d->ipm_info.message : "not converged");
    else if (d->capacity_exceeded)
        sm_report(d, SM_WARNING, "the task exceeds the subject's muscle capacity: solved without the maximum forces");
}

/* The stability polygon in the glenoid plane (shear over compression; vertices theta * ratio_i at 45 deg steps,
 * superior then anterior): in direction phi, the radius of its boundary, the edge i -> i + 1 it crosses and the
 * weight of vertex i + 1 in that boundary point. */
static double polygon_boundary(const sm_model* m, double phi, int* edge, double* weight_next) {
    const double step = SM_PI / 4.0;
    double a = fmod(phi, 2.0 * SM_PI);
    if (a < 0) a += 2.0 * SM_PI;
    int i = (int)(a / step);
    if (i >= SM_NSTABILITY) i = SM_NSTABILITY - 1;
    const int j = (i + 1) % SM_NSTABILITY;
    const double t = m->opt.stability_multiplier;
    const double p[2] = {t * DISLOCATION_RATIO[i] * cos(i * step), t * DISLOCATION_RATIO[i] * sin(i * step)};
    const double q[2] = {t * DISLOCATION_RATIO[j] * cos(j * step), t * DISLOCATION_RATIO[j] * sin(j * step)};
    const double e[2] = {q[0] - p[0], q[1] - p[1]}, u[2] = {cos(a), sin(a)};
    /* the ray s u meets the edge p + w e: s = (p x e) / (u x e), w = (p x u) / (u x e) */
    const double ue = u[0] * e[1] - u[1] * e[0];
    *edge = i;
    *weight_next = (p[0] * u[1] - p[1] * u[0]) / ue;
    return (p[0] * e[1] - p[1] * e[0]) / ue;
}

/* The stability coefficients of a GH force with the given compression and shear. Any force inside the cone is a
 * combination of its edges in many ways (the optimum fixes the force, not its decomposition), so the reported one
 * is canonical: the shear ratio point P = t B, B on the polygon's boundary, gets t of the two vertices of B's edge
 * and 1 - t of the polygon's centre, written as a fixed combination of all 8 vertices (opposite vertices k and
 * k + 4 weighted r_{k+4} : r_k so their shears cancel). */
static void canonical_coefficients(const sm_model* m, double compression, double shear_sup, double shear_ant,
                                   double c[SM_NSTABILITY]) {
    memset(c, 0, SM_NSTABILITY * sizeof(double));
    if (compression <= 0.0) return;
    int edge;
    double w;
    const double radius = polygon_boundary(m, atan2(shear_ant, shear_sup), &edge, &w);
    const double t = hypot(shear_sup, shear_ant) / compression / radius;
    for (int k = 0; k < SM_NSTABILITY / 2; k++) {
        const double rk = DISLOCATION_RATIO[k], ro = DISLOCATION_RATIO[k + 4];
        c[k] = compression * (1.0 - t) * 0.25 * ro / (rk + ro);
        c[k + 4] = compression * (1.0 - t) * 0.25 * rk / (rk + ro);
    }
    c[edge] += compression * t * (1.0 - w);
    c[(edge + 1) % SM_NSTABILITY] += compression * t * w;
}

int sm_problem_unknown_output(int i) {
    static const struct {
        int unknown, output;
    } GROUPS[] = {{SM_X_MUSCLE, SM_OUT_MUSCLE_BICEPS_1},
                  {SM_X_LIGAMENT, SM_OUT_LIGAMENT_CORACOHUMERAL},
                  {SM_X_SC, SM_OUT_SC_FORCE_X},
                  {SM_X_AC, SM_OUT_AC_FORCE_X},
                  {SM_X_GH, SM_OUT_GH_FORCE_X},
                  {SM_X_SCAPULOTHORACIC, SM_OUT_SCAPULOTHORACIC_SUPERIOR},
                  {SM_X_STABILITY, SM_OUT_STABILITY_COEFFICIENT_1},
                  {SM_X_SC_MOMENT, SM_OUT_SC_AXIAL_MOMENT},
                  {SM_NX, -1}};
    if (i < 0 || i >= SM_NX) return -1;
    int g = 0;
    while (i >= GROUPS[g + 1].unknown) g++;
    return GROUPS[g].output + (i - GROUPS[g].unknown);
}

void sm_force_outputs(const sm_model* m, const sm_data* d, double* out) {
    const int left = m->opt.side == SM_LEFT;
    const double* x = d->x;
    for (int i = 0; i < SM_NMUSCLE; i++) {
        out[SM_OUT_MUSCLE_BICEPS_1 + i] = x[SM_X_MUSCLE + i];
        out[SM_OUT_ACTIVATION_BICEPS_1 + i] = x[SM_X_MUSCLE + i] / m->muscle_max_force[i];
    }
    for (int l = 0; l < SM_NLIGAMENT; l++) out[SM_OUT_LIGAMENT_CORACOHUMERAL + l] = x[SM_X_LIGAMENT + l];
    /* reported as the force of the distal body on the proximal one: minus the unknowns */
    const int unknown[3] = {SM_X_SC, SM_X_AC, SM_X_GH},
              at[3] = {SM_OUT_SC_FORCE_X, SM_OUT_AC_FORCE_X, SM_OUT_GH_FORCE_X};
    double gh[3];
    for (int j = 0; j < 3; j++)
        for (int k = 0; k < 3; k++) out[at[j] + k] = -x[unknown[j] + k] * (left && k == 0 ? -1.0 : 1.0);
    for (int k = 0; k < 3; k++) gh[k] = -x[SM_X_GH + k];
    out[SM_OUT_SC_AXIAL_MOMENT] = -x[SM_X_SC_MOMENT]; /* about the clavicle's own axis: the same on either side */
    const double* G = d->glenoid_R;
    const double n[3] = {G[0], G[3], G[6]}, sup[3] = {G[1], G[4], G[7]}, ant[3] = {G[2], G[5], G[8]};
    const double compression = -v3_dot(gh, n), shear_sup = v3_dot(gh, sup), shear_ant = v3_dot(gh, ant);
    const double shear = hypot(shear_sup, shear_ant), magnitude = v3_norm(gh);
    out[SM_OUT_GH_FORCE] = magnitude;
    out[SM_OUT_GH_COMPRESSION] = compression;
    out[SM_OUT_GH_SHEAR_SUPERIOR] = shear_sup;
    out[SM_OUT_GH_SHEAR_ANTERIOR] = shear_ant;
    double margin = 1.0, edge_weight;
    int edge;
    if (magnitude > 1e-9) {
        if (compression <= 0.0)
            margin = -1.0;
        else if (shear > 1e-12 * compression)
            margin =
                1.0 - (shear / compression) / polygon_boundary(m, atan2(shear_ant, shear_sup), &edge, &edge_weight);
    }
    out[SM_OUT_GH_STABILITY_MARGIN] = margin;
    out[SM_OUT_SCAPULOTHORACIC_SUPERIOR] = x[SM_X_SCAPULOTHORACIC + SM_CONTACT_SUPERIOR];
    out[SM_OUT_SCAPULOTHORACIC_INFERIOR] = x[SM_X_SCAPULOTHORACIC + SM_CONTACT_INFERIOR];
    canonical_coefficients(m, compression, shear_sup, shear_ant, out + SM_OUT_STABILITY_COEFFICIENT_1);
    out[SM_OUT_OBJECTIVE] = d->objective;
    out[SM_OUT_CAPACITY_EXCEEDED] = d->capacity_exceeded;
    out[SM_OUT_SOLVER_STATUS] = d->solver_status;
    out[SM_OUT_SOLVER_ITERATIONS] = d->solver_iterations;
    out[SM_OUT_EQUILIBRIUM_RESIDUAL] = d->residual;
}

void sm_scale_strength(sm_model* m) {
    for (int i = 0; i < SM_NMUSCLE; i++)
        m->muscle_max_force[i] = m->muscle_pcsa[i] * m->opt.specific_tension * m->opt.strength_scale;
}
