/* external_loads.c - the external dynamic moment module (seed 2.3.4, eqs. 5-6): Newton-Euler from the hand
 * to the shoulder. The load at a joint is the resultant of the hand load, the weights and the inertial
 * (d'Alembert) forces and moments of every segment distal to it, reduced to the joint centre. */
#include "sm_internal.h"

/* Adds one segment's gravity and (when inertial) inertial loads to F and M, moments about point o. */
static void add_segment(const sm_model* m, const sm_data* d, int seg, const double o[3], int inertial, double F[3],
                        double M[3]) {
    const sm_segment* g = &m->seg[seg];
    static const int BODY_OF_SEGMENT[SM_NSEG] = {SM_BODY_HUMERUS, SM_BODY_FOREARM, SM_BODY_HAND};
    double f[3] = {0.0, 0.0, -g->mass * m->opt.gravity}, r[3], t[3];
    if (inertial) v3_addscaled(f, d->seg_acc[seg], -g->mass);
    v3_add(F, F, f);
    v3_sub(r, d->seg_com[seg], o);
    v3_cross(t, r, f);
    v3_add(M, M, t);
    if (inertial) {
        /* rate of change of angular momentum about the centre of mass: I alpha + omega x I omega, I global */
        const double* R = d->body_R[BODY_OF_SEGMENT[seg]];
        double wl[3], al[3], Iw[3], Ia[3], h[3];
        m3_tmulv(wl, R, d->seg_omega[seg]);
        m3_tmulv(al, R, d->seg_alpha[seg]);
        for (int k = 0; k < 3; k++) {
            Iw[k] = g->inertia[k] * wl[k];
            Ia[k] = g->inertia[k] * al[k];
        }
        m3_mulv(Iw, R, Iw);
        m3_mulv(Ia, R, Ia);
        v3_cross(h, d->seg_omega[seg], Iw);
        v3_add(h, h, Ia);
        v3_sub(M, M, h);
    }
}

/* Loads at wrist, elbow and shoulder, each from the previous joint's load plus one more segment. */
static void propagate(const sm_model* m, const sm_data* d, int inertial, double F[SM_NJOINT][3],
                      double M[SM_NJOINT][3]) {
    const double* centre[SM_NJOINT] = {d->wrist, d->elbow, d->gh};
    double r[3], t[3];
    v3_copy(F[SM_JOINT_WRIST], d->in.hand_force);
    v3_copy(M[SM_JOINT_WRIST], d->in.hand_moment);
    v3_sub(r, d->grip, d->wrist);
    v3_cross(t, r, d->in.hand_force);
    v3_add(M[SM_JOINT_WRIST], M[SM_JOINT_WRIST], t);
    add_segment(m, d, SM_SEG_HAND, d->wrist, inertial, F[SM_JOINT_WRIST], M[SM_JOINT_WRIST]);
    for (int j = SM_JOINT_ELBOW; j <= SM_JOINT_SHOULDER; j++) {
        v3_copy(F[j], F[j - 1]);
        v3_sub(r, centre[j - 1], centre[j]);
        v3_cross(t, r, F[j - 1]);
        v3_add(M[j], M[j - 1], t);
        add_segment(m, d, j == SM_JOINT_ELBOW ? SM_SEG_FOREARM : SM_SEG_UPPER_ARM, centre[j], inertial, F[j], M[j]);
    }
}

void sm_external_loads(const sm_model* m, sm_data* d) {
    propagate(m, d, 0, d->joint_static_force, d->joint_static_moment);
    if (m->opt.dynamics)
        propagate(m, d, 1, d->joint_force, d->joint_moment);
    else {
        memcpy(d->joint_force, d->joint_static_force, sizeof d->joint_force);
        memcpy(d->joint_moment, d->joint_static_moment, sizeof d->joint_moment);
    }
}
