/* sm_math.h - small vector, matrix and time-jet helpers. Output argument first; 3x3 matrices row-major. */
#ifndef SM_MATH_H
#define SM_MATH_H

#include <math.h>
#include <string.h>

#define SM_PI 3.14159265358979323846

static inline void v3_set(double r[3], double x, double y, double z) {
    r[0] = x;
    r[1] = y;
    r[2] = z;
}
static inline void v3_copy(double r[3], const double a[3]) {
    r[0] = a[0];
    r[1] = a[1];
    r[2] = a[2];
}
static inline void v3_add(double r[3], const double a[3], const double b[3]) {
    r[0] = a[0] + b[0];
    r[1] = a[1] + b[1];
    r[2] = a[2] + b[2];
}
static inline void v3_sub(double r[3], const double a[3], const double b[3]) {
    r[0] = a[0] - b[0];
    r[1] = a[1] - b[1];
    r[2] = a[2] - b[2];
}
static inline void v3_scale(double r[3], const double a[3], double s) {
    r[0] = a[0] * s;
    r[1] = a[1] * s;
    r[2] = a[2] * s;
}
/* r += s * a */
static inline void v3_addscaled(double r[3], const double a[3], double s) {
    r[0] += s * a[0];
    r[1] += s * a[1];
    r[2] += s * a[2];
}
static inline double v3_dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static inline double v3_norm(const double a[3]) { return sqrt(v3_dot(a, a)); }
static inline void v3_cross(double r[3], const double a[3], const double b[3]) {
    double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2], z = a[0] * b[1] - a[1] * b[0];
    r[0] = x;
    r[1] = y;
    r[2] = z;
}
/* r = a / |a|; returns |a| (r = 0 when a = 0) */
static inline double v3_normalize(double r[3], const double a[3]) {
    double n = v3_norm(a);
    if (n > 0)
        v3_scale(r, a, 1.0 / n);
    else
        v3_set(r, 0, 0, 0);
    return n;
}

static inline void m3_identity(double R[9]) {
    memset(R, 0, 9 * sizeof(double));
    R[0] = R[4] = R[8] = 1.0;
}
static inline void m3_copy(double R[9], const double A[9]) { memcpy(R, A, 9 * sizeof(double)); }
static inline void m3_mul(double R[9], const double A[9], const double B[9]) {
    double T[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) T[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
    m3_copy(R, T);
}
/* R = A * B^T */
static inline void m3_mul_bt(double R[9], const double A[9], const double B[9]) {
    double T[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            T[3 * i + j] = A[3 * i] * B[3 * j] + A[3 * i + 1] * B[3 * j + 1] + A[3 * i + 2] * B[3 * j + 2];
    m3_copy(R, T);
}
static inline void m3_add(double R[9], const double A[9], const double B[9]) {
    for (int i = 0; i < 9; i++) R[i] = A[i] + B[i];
}
static inline void m3_scale(double R[9], const double A[9], double s) {
    for (int i = 0; i < 9; i++) R[i] = A[i] * s;
}
static inline void m3_transpose(double R[9], const double A[9]) {
    double T[9] = {A[0], A[3], A[6], A[1], A[4], A[7], A[2], A[5], A[8]};
    m3_copy(R, T);
}
static inline void m3_mulv(double r[3], const double A[9], const double v[3]) {
    double x = A[0] * v[0] + A[1] * v[1] + A[2] * v[2];
    double y = A[3] * v[0] + A[4] * v[1] + A[5] * v[2];
    double z = A[6] * v[0] + A[7] * v[1] + A[8] * v[2];
    r[0] = x;
    r[1] = y;
    r[2] = z;
}
/* r = A^T v */
static inline void m3_tmulv(double r[3], const double A[9], const double v[3]) {
    double x = A[0] * v[0] + A[3] * v[1] + A[6] * v[2];
    double y = A[1] * v[0] + A[4] * v[1] + A[7] * v[2];
    double z = A[2] * v[0] + A[5] * v[1] + A[8] * v[2];
    r[0] = x;
    r[1] = y;
    r[2] = z;
}
/* Rotation by angle a about coordinate axis k (0 x, 1 y, 2 z). */
static inline void m3_axis_rotation(double R[9], int k, double a) {
    double c = cos(a), s = sin(a);
    m3_identity(R);
    int i = (k + 1) % 3, j = (k + 2) % 3;
    R[3 * i + i] = c;
    R[3 * i + j] = -s;
    R[3 * j + i] = s;
    R[3 * j + j] = c;
}
/* Vector of the antisymmetric part of A: for A = [w]x returns w. */
static inline void m3_unskew(double w[3], const double A[9]) {
    w[0] = 0.5 * (A[7] - A[5]);
    w[1] = 0.5 * (A[2] - A[6]);
    w[2] = 0.5 * (A[3] - A[1]);
}

/* ---- time jets: a value with its first and second time derivatives ----------------------------------
 * Exact derivatives of the kinematic chain along the motion (no finite differences inside a frame). */
typedef struct {
    double v, d, dd;
} jet;
typedef struct {
    double R[9], Rd[9], Rdd[9];
} rotjet;
typedef struct {
    double p[3], pd[3], pdd[3];
} vecjet;

static inline jet jet_make(double v, double d, double dd) {
    jet r = {v, d, dd};
    return r;
}
static inline jet jet_scale(jet a, double s) { return jet_make(a.v * s, a.d * s, a.dd * s); }
static inline jet jet_add(jet a, jet b) { return jet_make(a.v + b.v, a.d + b.d, a.dd + b.dd); }
static inline jet jet_addc(jet a, double c) { return jet_make(a.v + c, a.d, a.dd); }
static inline jet jet_mul(jet a, jet b) {
    return jet_make(a.v * b.v, a.d * b.v + a.v * b.d, a.dd * b.v + 2 * a.d * b.d + a.v * b.dd);
}
static inline jet jet_sin(jet a) {
    const double s = sin(a.v), c = cos(a.v);
    return jet_make(s, c * a.d, c * a.dd - s * a.d * a.d);
}

static inline void rotjet_identity(rotjet* r) {
    m3_identity(r->R);
    memset(r->Rd, 0, sizeof r->Rd);
    memset(r->Rdd, 0, sizeof r->Rdd);
}
static inline void rotjet_const(rotjet* r, const double R[9]) {
    m3_copy(r->R, R);
    memset(r->Rd, 0, sizeof r->Rd);
    memset(r->Rdd, 0, sizeof r->Rdd);
}
/* Rotation about coordinate axis k by the angle a(t): R' = R K a', R'' = R (K^2 a'^2 + K a''). */
static inline void rotjet_axis(rotjet* r, int k, jet a) {
    double K[9] = {0}, K2[9], RK[9], RK2[9];
    int i = (k + 1) % 3, j = (k + 2) % 3;
    K[3 * j + i] = 1.0;
    K[3 * i + j] = -1.0;
    m3_axis_rotation(r->R, k, a.v);
    m3_mul(K2, K, K);
    m3_mul(RK, r->R, K);
    m3_mul(RK2, r->R, K2);
    for (int n = 0; n < 9; n++) {
        r->Rd[n] = RK[n] * a.d;
        r->Rdd[n] = RK2[n] * a.d * a.d + RK[n] * a.dd;
    }
}
/* r = a b (product rule); r may alias a or b. */
static inline void rotjet_mul(rotjet* r, const rotjet* a, const rotjet* b) {
    double R[9], Rd[9], Rdd[9], T[9];
    m3_mul(R, a->R, b->R);
    m3_mul(Rd, a->Rd, b->R);
    m3_mul(T, a->R, b->Rd);
    m3_add(Rd, Rd, T);
    m3_mul(Rdd, a->Rdd, b->R);
    m3_mul(T, a->Rd, b->Rd);
    m3_scale(T, T, 2.0);
    m3_add(Rdd, Rdd, T);
    m3_mul(T, a->R, b->Rdd);
    m3_add(Rdd, Rdd, T);
    m3_copy(r->R, R);
    m3_copy(r->Rd, Rd);
    m3_copy(r->Rdd, Rdd);
}
/* Angular velocity and acceleration (global frame) of a rotating frame: [w]x = R' R^T, [a]x = R'' R^T + R' R'^T. */
static inline void rotjet_omega(double w[3], double alpha[3], const rotjet* r) {
    double T[9], U[9];
    m3_mul_bt(T, r->Rd, r->R);
    m3_unskew(w, T);
    m3_mul_bt(T, r->Rdd, r->R);
    m3_mul_bt(U, r->Rd, r->Rd);
    m3_add(T, T, U);
    m3_unskew(alpha, T);
}
/* p(t) = o(t) + R(t) r for a point r fixed in the rotating frame. */
static inline void vecjet_point(vecjet* p, const vecjet* o, const rotjet* R, const double r[3]) {
    double t[3];
    m3_mulv(t, R->R, r);
    v3_add(p->p, o->p, t);
    m3_mulv(t, R->Rd, r);
    v3_add(p->pd, o->pd, t);
    m3_mulv(t, R->Rdd, r);
    v3_add(p->pdd, o->pdd, t);
}

#endif /* SM_MATH_H */
