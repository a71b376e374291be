/* euler.c - the rotation sequences of the model's inputs and of the seed's eqs. 3-4, both ways. */
#include "sm_internal.h"

/* Below this |sin| of the middle angle the first angle is taken from the hint. */
#define SINGULAR_SIN 1e-9

static void rot(double R[9], int k, double a) { m3_axis_rotation(R, k, a); }

void sm_angles_to_matrix(int sequence, const double angles[3], double R[9]) {
    double A[9], B[9], C[9];
    switch (sequence) {
    case SM_SEQ_YXY: /* ISB humerothoracic: elevation is a negative rotation about x */
        rot(A, 1, angles[0]);
        rot(B, 0, -angles[1]);
        rot(C, 1, angles[2]);
        break;
    case SM_SEQ_321: /* seed eq. 3 is the global-to-local matrix of Rz(psi) Ry(theta) Rx(phi) */
        rot(A, 2, angles[0]);
        rot(B, 1, angles[1]);
        rot(C, 0, angles[2]);
        break;
    default: /* SM_SEQ_231, seed eq. 4: global-to-local matrix of Ry(psi) Rz(theta) Rx(phi) */
        rot(A, 1, angles[0]);
        rot(B, 2, angles[1]);
        rot(C, 0, angles[2]);
        break;
    }
    m3_mul(R, A, B);
    m3_mul(R, R, C);
    if (sequence != SM_SEQ_YXY) m3_transpose(R, R);
}

void sm_matrix_to_angles(int sequence, const double R[9], const double* hint, double angles[3]) {
    double L[9], F[9], M[9];
    const double first_hint = hint ? hint[0] : 0.0;
    if (sequence == SM_SEQ_YXY) {
        m3_copy(L, R);
        /* R[4] = cos(elevation), R[1] = -sin a sin b, R[7] = -cos a sin b */
        const double sb = sqrt(L[1] * L[1] + L[7] * L[7]);
        angles[0] = sb > SINGULAR_SIN ? atan2(-L[1], -L[7]) : first_hint;
        rot(F, 1, angles[0]);
        m3_transpose(F, F);
        m3_mul(M, F, L); /* = Rx(-b) Ry(c) */
        angles[1] = atan2(-M[7], M[4]);
        angles[2] = atan2(M[2], M[0]);
        return;
    }
    m3_transpose(L, R); /* local-to-global */
    if (sequence == SM_SEQ_321) {
        /* L = Rz(psi) Ry(theta) Rx(phi): L[6] = -sin theta, L[0] = cos psi cos theta, L[3] = sin psi cos theta */
        const double ct = sqrt(L[0] * L[0] + L[3] * L[3]);
        angles[0] = ct > SINGULAR_SIN ? atan2(L[3], L[0]) : first_hint;
        rot(F, 2, angles[0]);
        m3_transpose(F, F);
        m3_mul(M, F, L); /* = Ry(theta) Rx(phi) */
        angles[1] = atan2(-M[6], M[0]);
        angles[2] = atan2(-M[5], M[4]);
    } else {
        /* L = Ry(psi) Rz(theta) Rx(phi): L[3] = sin theta, L[0] = cos psi cos theta, L[6] = -sin psi cos theta */
        const double ct = sqrt(L[0] * L[0] + L[6] * L[6]);
        angles[0] = ct > SINGULAR_SIN ? atan2(-L[6], L[0]) : first_hint;
        rot(F, 1, angles[0]);
        m3_transpose(F, F);
        m3_mul(M, F, L); /* = Rz(theta) Rx(phi) */
        angles[1] = atan2(M[3], M[0]);
        angles[2] = atan2(M[7], M[8]);
    }
}
