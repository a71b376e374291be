/* wrap.c - shortest paths over the wrap obstacles of the source models (seed 2.2.4): spheres, cylinders and
 * ellipsoids. Sphere and cylinder reduce to wrapping over a circle in a plane: for the sphere the plane of the two
 * end points and the centre (a great circle), for the cylinder the plane normal to its axis, with the height along
 * the axis growing linearly with the unrolled length (a helix). Over an ellipsoid the path is the shortest one: from
 * each end a line touching the ellipsoid, between the two touching points a geodesic, found by shooting from the
 * first end's silhouette until the geodesic leaves along the line to the other end (started from the shortest
 * path in a plane through both ends, which is what the source models' ellipsoid wrapping computes, and then from
 * the last call's, moved on as it moved in that call). Being the shortest path, its pull at each end is along its free segment, so the moment arms
 * r x u are exactly -dL/dtheta (a planar path's are not).
 * The collision test is the wrap condition itself: the path wraps exactly when the straight line would cut the
 * obstacle (or, for a cylinder with a prescribed side, would pass on the wrong side of it), so length and direction
 * are continuous at the onset. An attachment that the motion brings inside the obstacle is taken to lie on it: the
 * obstacle shrinks to just inside it, which keeps the path continuous (such a path is flagged 2: its obstacle then
 * changes with the posture; the source models drop the wrap there instead). */
#include "sm_internal.h"

#define INSIDE_MARGIN 1e-6 /* relative: how far below an end's distance the radius shrinks */

/* Circle of radius *r at the origin of the plane (e1, e2); end points at polar (da, 0) and (db, theta_b),
 * theta_b in [0, pi]. Writes the tangent angles and returns 1 when the straight line cuts the circle, 2 when
 * it does after the radius was reduced for an end inside it, 0 otherwise. */
static int circle_wrap(double da, double db, double theta_b, double* r, double* phi0, double* phi1) {
    const double nearest = (da < db ? da : db) * (1.0 - INSIDE_MARGIN);
    const int reduced = *r > nearest;
    if (reduced) *r = nearest;
    *phi0 = acos(*r / da);
    *phi1 = theta_b - acos(*r / db);
    return *phi1 > *phi0 ? 1 + reduced : 0;
}

/* Any unit vector normal to u (u unit). */
static void normal_to(double n[3], const double u[3]) {
    double t[3] = {1.0, 0.0, 0.0};
    if (fabs(u[0]) > 0.9) v3_set(t, 0.0, 1.0, 0.0);
    v3_cross(n, u, t);
    v3_normalize(n, n);
}

static void on_circle(double p[3], const double c[3], const double e1[3], const double e2[3], double r, double cs,
                      double sn, const double axis[3], double height) {
    v3_copy(p, c);
    v3_addscaled(p, e1, r * cs);
    v3_addscaled(p, e2, r * sn);
    if (axis) v3_addscaled(p, axis, height);
}

/* narc points evenly inside the arc phi0..phi1 (height rising linearly from h0 by dh in all), by rotating one
 * step at a time. */
static void arc_points(sm_wrap_path* w, const double c[3], const double e1[3], const double e2[3], double r,
                       double phi0, double phi1, const double axis[3], double h0, double dh, int narc) {
    w->narc = narc < SM_MAXPATH ? narc : SM_MAXPATH;
    if (w->narc == 0) return;
    const double step = (phi1 - phi0) / (w->narc + 1), cs_step = cos(step), sn_step = sin(step);
    double cs = cos(phi0), sn = sin(phi0);
    for (int k = 0; k < w->narc; k++) {
        const double t = cs * cs_step - sn * sn_step;
        sn = sn * cs_step + cs * sn_step;
        cs = t;
        on_circle(w->arc[k], c, e1, e2, r, cs, sn, axis, h0 + dh * (k + 1) / (w->narc + 1));
    }
}

int sm_wrap_sphere(sm_wrap_path* w, const double a[3], const double b[3], const double c[3], double r, int narc) {
    double ra[3], rb[3], e1[3], e2[3], n[3];
    v3_sub(ra, a, c);
    v3_sub(rb, b, c);
    const double da = v3_normalize(e1, ra), db = v3_norm(rb);
    v3_cross(n, ra, rb);
    if (v3_normalize(n, n) < 1e-12 * da * db) normal_to(n, e1); /* ends on a line through the centre */
    v3_cross(e2, n, e1);
    const double theta_b = atan2(v3_dot(rb, e2), v3_dot(rb, e1));
    double phi0, phi1;
    const int hit = circle_wrap(da, db, theta_b, &r, &phi0, &phi1);
    if (!hit) return 0;
    on_circle(w->t0, c, e1, e2, r, cos(phi0), sin(phi0), NULL, 0.0);
    on_circle(w->t1, c, e1, e2, r, cos(phi1), sin(phi1), NULL, 0.0);
    w->arc_length = r * (phi1 - phi0);
    w->length = sqrt(da * da - r * r) + w->arc_length + sqrt(db * db - r * r);
    arc_points(w, c, e1, e2, r, phi0, phi1, NULL, 0.0, 0.0, narc);
    return hit;
}

int sm_wrap_cylinder(sm_wrap_path* w, const double a[3], const double b[3], const double c[3], const double axis[3],
                     double r, double half_length, const double* side, int narc) {
    double ra[3], rb[3], e1[3], e2[3];
    v3_sub(ra, a, c);
    v3_sub(rb, b, c);
    const double ha = v3_dot(ra, axis), hb = v3_dot(rb, axis);
    if (half_length > 0 && fabs(ha) > half_length && fabs(hb) > half_length) return 0; /* both ends past its ends */
    v3_addscaled(ra, axis, -ha); /* projections normal to the axis */
    v3_addscaled(rb, axis, -hb);
    const double da = v3_norm(ra), db = v3_norm(rb);
    if (da <= 0 || db <= 0) return 0; /* an end on the axis */
    v3_scale(e1, ra, 1.0 / da);
    v3_cross(e2, axis, e1);
    double theta_b = atan2(v3_dot(rb, e2), v3_dot(rb, e1));
    if (side) {
        /* turn from a towards b the way that does not pass behind the cylinder (opposite the side) */
        const double to_b = theta_b < 0 ? theta_b + 2 * SM_PI : theta_b;
        double to_back = atan2(-v3_dot(side, e2), -v3_dot(side, e1));
        if (to_back < 0) to_back += 2 * SM_PI;
        if (to_back < to_b) {
            v3_scale(e2, e2, -1.0);
            theta_b = 2 * SM_PI - to_b;
        } else {
            theta_b = to_b;
        }
    } else if (theta_b < 0) { /* go round the side the straight line passes */
        v3_scale(e2, e2, -1.0);
        theta_b = -theta_b;
    }
    double phi0, phi1;
    const int hit = circle_wrap(da, db, theta_b, &r, &phi0, &phi1);
    if (!hit) return 0;
    const double s0 = sqrt(da * da - r * r), arc = r * (phi1 - phi0), flat = s0 + arc + sqrt(db * db - r * r);
    w->arc_length = arc * sqrt(1.0 + ((hb - ha) / flat) * ((hb - ha) / flat));
    const double rise = (hb - ha) / flat; /* height per unrolled length */
    on_circle(w->t0, c, e1, e2, r, cos(phi0), sin(phi0), axis, ha + rise * s0);
    on_circle(w->t1, c, e1, e2, r, cos(phi1), sin(phi1), axis, ha + rise * (s0 + arc));
    w->length = sqrt(flat * flat + (hb - ha) * (hb - ha));
    arc_points(w, c, e1, e2, r, phi0, phi1, axis, ha + rise * s0, rise * arc, narc);
    return hit;
}

/* ---- ellipsoid ------------------------------------------------------------------------------------------ */

/* 5-point Gauss-Legendre nodes and weights on [-1, 1]. */
static const double GL_X[5] = {-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831, 0.9061798459386640};
static const double GL_W[5] = {0.2369268850561891, 0.4786286704993665, 0.5688888888888889, 0.4786286704993665,
                               0.2369268850561891};

/* The path from a (plane origin) to b = (chord, 0) around the left (+t) side of the section ellipse
 * z^T M z + 2 g.z + c0 = 0 of the plane: tangent points (plane coordinates), contact angles, total and arc length.
 * Returns 0 when the section is empty or an end is not outside it. */
typedef struct {
    double z0[2], k, Li[3], phi0, dphi, t0[2], t1[2], arc, length;
} section_path;

static double section_speed(const double M[3], double det, double k, double phi) {
    const double s = sin(phi), c = cos(phi);
    return sqrt(k / det * (M[2] * s * s + 2.0 * M[1] * s * c + M[0] * c * c));
}

static int section_wrap(const double M[3], const double g[2], double c0, double chord, section_path* p) {
    /* M = [[M0, M1], [M1, M2]] = L L^T; the ellipse maps to the unit circle by q = L^T (z - z0) / sqrt(k) */
    const double det = M[0] * M[2] - M[1] * M[1];
    if (det <= 0) return 0;
    p->z0[0] = -(M[2] * g[0] - M[1] * g[1]) / det;
    p->z0[1] = -(M[0] * g[1] - M[1] * g[0]) / det;
    p->k = -(g[0] * p->z0[0] + g[1] * p->z0[1]) - c0;
    if (p->k <= 0) return 0;
    const double l11 = sqrt(M[0]), l21 = M[1] / l11, l22 = sqrt(M[2] - l21 * l21), sk = sqrt(p->k);
    /* L^-T = [[1/l11, -l21/(l11 l22)], [0, 1/l22]], scaled by sqrt(k) */
    p->Li[0] = sk / l11;
    p->Li[1] = -sk * l21 / (l11 * l22);
    p->Li[2] = sk / l22;
    double qa[2], qb[2];
    qa[0] = (l11 * -p->z0[0] + l21 * -p->z0[1]) / sk;
    qa[1] = (l22 * -p->z0[1]) / sk;
    qb[0] = (l11 * (chord - p->z0[0]) + l21 * -p->z0[1]) / sk;
    qb[1] = (l22 * -p->z0[1]) / sk;
    const double ra = hypot(qa[0], qa[1]), rb = hypot(qb[0], qb[1]);
    if (ra <= 1.0 || rb <= 1.0) return 0;
    /* left of the chord: leave a clockwise, reach b clockwise */
    const double phi0 = atan2(qa[1], qa[0]) - acos(1.0 / ra), phi1 = atan2(qb[1], qb[0]) + acos(1.0 / rb);
    double dphi = fmod(phi1 - phi0, 2.0 * SM_PI);
    if (dphi > 0) dphi -= 2.0 * SM_PI;
    p->phi0 = phi0;
    p->dphi = dphi;
    const double ends[2] = {phi0, phi0 + dphi};
    double* t[2] = {p->t0, p->t1};
    for (int e = 0; e < 2; e++) {
        const double cs = cos(ends[e]), sn = sin(ends[e]);
        t[e][0] = p->z0[0] + p->Li[0] * cs + p->Li[1] * sn;
        t[e][1] = p->z0[1] + p->Li[2] * sn;
    }
    const int pieces = 1 + (int)(fabs(dphi) / (0.25 * SM_PI));
    const double h = dphi / pieces;
    p->arc = 0.0;
    for (int j = 0; j < pieces; j++)
        for (int n = 0; n < 5; n++)
            p->arc += GL_W[n] * section_speed(M, det, p->k, phi0 + h * (j + 0.5 + 0.5 * GL_X[n]));
    p->arc *= 0.5 * fabs(h);
    p->length = hypot(p->t0[0], p->t0[1]) + p->arc + hypot(chord - p->t1[0], p->t1[1]);
    return 1;
}

/* The section path in the plane through a (local coordinates) spanned by the chord direction u and the bulge
 * direction d (unit, normal to u); D holds 1/radius^2. */
static int plane_path(const double a[3], const double u[3], const double d[3], const double D[3], double chord,
                      section_path* p) {
    double M[3] = {0, 0, 0}, g[2] = {0, 0}, c0 = -1.0;
    for (int k = 0; k < 3; k++) {
        M[0] += D[k] * u[k] * u[k];
        M[1] += D[k] * u[k] * d[k];
        M[2] += D[k] * d[k] * d[k];
        g[0] += D[k] * u[k] * a[k];
        g[1] += D[k] * d[k] * a[k];
        c0 += D[k] * a[k] * a[k];
    }
    return section_wrap(M, g, c0, chord, p);
}

static void turned(double d[3], const double e1[3], const double e2[3], double psi) {
    const double c = cos(psi), s = sin(psi);
    for (int k = 0; k < 3; k++) d[k] = c * e1[k] + s * e2[k];
}

static double plane_length(const double a[3], const double u[3], const double e1[3], const double e2[3],
                           const double D[3], double chord, double psi) {
    double d[3];
    section_path p;
    turned(d, e1, e2, psi);
    return plane_path(a, u, d, D, chord, &p) ? p.length : HUGE_VAL;
}

/* The geodesic's cold start: the tangent point from a of the shortest path in a plane through a and b, the
 * plane's turn about the chord found by a coarse scan refined by a parabola (the source models' ellipsoid wrapping
 * computes this planar path; the geodesic lies close to it). */
static int best_plane_start(const double al[3], const double u[3], const double closest[3], const double r[3],
                            const double D[3], double chord, double start[3]) {
    double e1[3], e2[3];
    for (int k = 0; k < 3; k++) e1[k] = closest[k] * r[k]; /* away from the centre */
    v3_addscaled(e1, u, -v3_dot(e1, u));
    if (v3_normalize(e1, e1) < 1e-12) normal_to(e1, u);
    v3_cross(e2, u, e1);
    enum { SCAN = 7 };
    const double step = 0.3;
    double L[SCAN];
    int best = 0;
    for (int j = 0; j < SCAN; j++) {
        L[j] = plane_length(al, u, e1, e2, D, chord, step * (j - SCAN / 2));
        if (L[j] < L[best]) best = j;
    }
    double psi = step * (best - SCAN / 2);
    if (best > 0 && best < SCAN - 1 && isfinite(L[best - 1]) && isfinite(L[best + 1])) {
        const double curvature = L[best - 1] - 2 * L[best] + L[best + 1];
        if (curvature > 0) psi += 0.5 * step * (L[best - 1] - L[best + 1]) / curvature;
    }
    double d[3];
    section_path p;
    turned(d, e1, e2, psi);
    if (!plane_path(al, u, d, D, chord, &p)) return 0;
    for (int k = 0; k < 3; k++) start[k] = al[k] + p.t0[0] * u[k] + p.t0[1] * d[k];
    return 1;
}

int sm_ellipsoid_cut(const double a[3], const double b[3], const double c[3], const double axes[9],
                     const double radii[3]) {
    double al[3], bl[3], t[3], an[3], dn[3];
    v3_sub(t, a, c);
    m3_mulv(al, axes, t);
    v3_sub(t, b, c);
    m3_mulv(bl, axes, t);
    for (int k = 0; k < 3; k++) {
        an[k] = al[k] / radii[k];
        dn[k] = (bl[k] - al[k]) / radii[k];
    }
    const double dd = v3_dot(dn, dn);
    double s = dd > 0 ? -v3_dot(an, dn) / dd : 0.0;
    s = s < 0 ? 0 : (s > 1 ? 1 : s);
    for (int k = 0; k < 3; k++) t[k] = an[k] + s * dn[k];
    return v3_dot(t, t) < 1.0;
}

/* ---- geodesics over the ellipsoid (its frame; D = 1 / radius^2) ------------------------------------------
 * x'' = -(x'.D x' / |D x|^2) D x with |x'| = 1: RK4, each step turning the direction by about GEODESIC_STEP rad. */
#define GEODESIC_STEP       0.1
#define GEODESIC_MAXTURN    (1.25 * SM_PI) /* a shortest path turns less than half round the ellipsoid */
#define GEODESIC_MAXSTEP    64             /* > GEODESIC_MAXTURN / GEODESIC_STEP */
#define GEODESIC_MAX_SECANT 24
#define GEODESIC_TOLERANCE  1e-8 /* of the end mismatch (sine of an angle): moment arms to ~1e-9 m */
#define GEODESIC_CONVERGED  1e-6 /* a mismatch above this after the secant steps: no solution from that start */
#define WARM_DISTANCE       0.25 /* the ends may have moved this many smallest radii for a warm start */
#define ALONG_MAX           2.0  /* a warm start goes on at most twice the last move */

static void geodesic_rate(const double D[3], const double x[3], const double v[3], double dx[3], double dv[3]) {
    double g[3], Dv[3];
    for (int k = 0; k < 3; k++) {
        g[k] = D[k] * x[k];
        Dv[k] = D[k] * v[k];
    }
    const double kappa = v3_dot(v, Dv) / v3_dot(g, g);
    v3_copy(dx, v);
    v3_scale(dv, g, -kappa);
}

static void geodesic_step(const double D[3], double x[3], double v[3], double h) {
    double k1x[3], k1v[3], k2x[3], k2v[3], k3x[3], k3v[3], k4x[3], k4v[3], xt[3], vt[3];
    geodesic_rate(D, x, v, k1x, k1v);
    for (int k = 0; k < 3; k++) {
        xt[k] = x[k] + 0.5 * h * k1x[k];
        vt[k] = v[k] + 0.5 * h * k1v[k];
    }
    geodesic_rate(D, xt, vt, k2x, k2v);
    for (int k = 0; k < 3; k++) {
        xt[k] = x[k] + 0.5 * h * k2x[k];
        vt[k] = v[k] + 0.5 * h * k2v[k];
    }
    geodesic_rate(D, xt, vt, k3x, k3v);
    for (int k = 0; k < 3; k++) {
        xt[k] = x[k] + h * k3x[k];
        vt[k] = v[k] + h * k3v[k];
    }
    geodesic_rate(D, xt, vt, k4x, k4v);
    for (int k = 0; k < 3; k++) {
        x[k] += h / 6.0 * (k1x[k] + 2 * k2x[k] + 2 * k3x[k] + k4x[k]);
        v[k] += h / 6.0 * (k1v[k] + 2 * k2v[k] + 2 * k3v[k] + k4v[k]);
    }
}

/* The start's silhouette: the points of the ellipsoid where lines from a touch it, a circle on the unit sphere
 * of the scaled frame y = x / r (centre a_n / |a_n|^2, radius rho, in the plane normal to a_n = a / r). */
typedef struct {
    double centre[3], rho, e1[3], e2[3];
} silhouette;

static void silhouette_point(const silhouette* c, const double r[3], double alpha, double x[3]) {
    const double cs = cos(alpha), sn = sin(alpha);
    for (int k = 0; k < 3; k++) x[k] = r[k] * (c->centre[k] + c->rho * (cs * c->e1[k] + sn * c->e2[k]));
}

/* A geodesic launched from the silhouette point at alpha along the line from a, run until it reaches the
 * silhouette of b (b.D x = 1, where the line to b touches): its end, arc length, the sine of the angle between its
 * direction there and the line to b (0 on the shortest path), and (when pts) the points it passed. */
typedef struct {
    double t0[3], t1[3], arc, mismatch;
    int npts;
} geodesic;

static int shoot(const double al[3], const double bl[3], const double r[3], const double D[3], const silhouette* sil,
                 double alpha, double (*pts)[3], geodesic* g) {
    double x[3], v[3], t[3];
    silhouette_point(sil, r, alpha, x);
    v3_copy(g->t0, x);
    v3_sub(t, x, al);
    v3_normalize(v, t);
    double bD[3];
    for (int k = 0; k < 3; k++) bD[k] = bl[k] * D[k];
    double level = v3_dot(bD, x) - 1.0, tau = 0.0, h = 0.0, arc = 0.0, turn = 0.0;
    double x0[3], v0[3];
    int n = 0;
    g->npts = 0;
    while (level < 0.0) {
        if (n == GEODESIC_MAXSTEP || turn > GEODESIC_MAXTURN) return 0;
        turn += GEODESIC_STEP;
        v3_copy(x0, x);
        v3_copy(v0, v);
        /* the step: a fixed turn of the path's direction, GEODESIC_STEP rad, at the surface's curvature along it */
        double Dx[3], Dv[3];
        for (int k = 0; k < 3; k++) {
            Dx[k] = D[k] * x[k];
            Dv[k] = D[k] * v[k];
        }
        h = GEODESIC_STEP * v3_norm(Dx) / v3_dot(v, Dv);
        arc += h;
        geodesic_step(D, x, v, h);
        const double next = v3_dot(bD, x) - 1.0;
        n++;
        if (next >= 0.0) {
            /* the crossing within the step: Newton on the level along the step's cubic Hermite (a scalar cubic) */
            const double c0 = level, c1 = h * (v3_dot(bD, v0)), c2 = next, c3 = h * v3_dot(bD, v);
            tau = level / (level - next);
            for (int it = 0; it < 4; it++) {
                const double t2 = tau * tau, t3 = t2 * tau;
                const double f =
                    (2 * t3 - 3 * t2 + 1) * c0 + (t3 - 2 * t2 + tau) * c1 + (-2 * t3 + 3 * t2) * c2 + (t3 - t2) * c3;
                const double df =
                    (6 * t2 - 6 * tau) * (c0 - c2) + (3 * t2 - 4 * tau + 1) * c1 + (3 * t2 - 2 * tau) * c3;
                if (df == 0.0) break;
                tau -= f / df;
                tau = tau < 0 ? 0 : (tau > 1 ? 1 : tau);
            }
            const double t2 = tau * tau, t3 = t2 * tau;
            const double a0 = 2 * t3 - 3 * t2 + 1, a1 = t3 - 2 * t2 + tau, a2 = -2 * t3 + 3 * t2, a3 = t3 - t2;
            const double d0 = 6 * t2 - 6 * tau, d1 = 3 * t2 - 4 * tau + 1, d2 = -d0, d3 = 3 * t2 - 2 * tau;
            for (int k = 0; k < 3; k++) {
                const double X = a0 * x0[k] + a1 * h * v0[k] + a2 * x[k] + a3 * h * v[k];
                const double dX = (d0 * x0[k] + d1 * h * v0[k] + d2 * x[k] + d3 * h * v[k]) / h;
                x[k] = X;
                v[k] = dX;
            }
            break;
        }
        level = next;
        if (pts && g->npts < GEODESIC_MAXSTEP) v3_copy(pts[g->npts++], x);
    }
    g->arc = n > 0 ? arc - (1.0 - tau) * h : 0.0;
    v3_copy(g->t1, x);
    double q[3], nrm[3], tv[3], cr[3];
    v3_sub(q, bl, x);
    v3_normalize(q, q);
    for (int k = 0; k < 3; k++) nrm[k] = D[k] * x[k];
    v3_normalize(nrm, nrm);
    v3_normalize(tv, v);
    v3_cross(cr, tv, q);
    g->mismatch = v3_dot(cr, nrm);
    return 1;
}

/* The mismatch's root by regula falsi (Illinois) in a bracket [a0, a1] where it changes sign. */
static int bracketed_root(const double al[3], const double bl[3], const double r[3], const double D[3],
                          const silhouette* sil, double a0, double m0, double a1, double m1, double (*pts)[3],
                          geodesic* g) {
    for (int iter = 0, side = 0; iter < GEODESIC_MAX_SECANT; iter++) {
        const double a = a1 - m1 * (a1 - a0) / (m1 - m0);
        if (!shoot(al, bl, r, D, sil, a, pts, g)) return 0;
        const double m = g->mismatch;
        if (fabs(m) <= GEODESIC_TOLERANCE || fabs(a1 - a0) < 1e-14) break;
        if ((m > 0) == (m1 > 0)) {
            a1 = a;
            m1 = m;
            if (side == 1) m0 *= 0.5;
            side = 1;
        } else {
            a0 = a;
            m0 = m;
            if (side == -1) m1 *= 0.5;
            side = -1;
        }
    }
    return fabs(g->mismatch) < GEODESIC_CONVERGED;
}

/* From the start's angle (0): secant steps, the first along *slope (the mismatch's rate kept from the last call;
 * 0: probed), until the mismatch changes sign, then the bracketed root. A shot that finds no path (it would turn
 * more than GEODESIC_MAXTURN) shortens the step. *slope keeps the last secant's rate, also when the sign changed
 * (before, only while it had not: a stale rate made a third shot of two in three calls on a moving arm). */
static int local_root(const double al[3], const double bl[3], const double r[3], const double D[3],
                      const silhouette* sil, double* slope, double (*pts)[3], geodesic* g) {
    if (!shoot(al, bl, r, D, sil, 0.0, pts, g)) return 0;
    double a0 = 0.0, m0 = g->mismatch;
    if (fabs(m0) <= GEODESIC_TOLERANCE) return 1;
    if (*slope == 0.0) {
        if (!shoot(al, bl, r, D, sil, 1e-3, pts, g) || g->mismatch == m0) return 0;
        *slope = (g->mismatch - m0) / 1e-3;
    }
    for (int iter = 0; iter < GEODESIC_MAX_SECANT; iter++) {
        double step = -m0 / *slope;
        if (fabs(step) > 0.3) step = step > 0 ? 0.3 : -0.3;
        int tries = 0;
        while (!shoot(al, bl, r, D, sil, a0 + step, pts, g)) {
            if (++tries == 6) return 0;
            step *= 0.5;
        }
        const double a1 = a0 + step, m1 = g->mismatch;
        if (m1 != m0) *slope = (m1 - m0) / (a1 - a0);
        if (fabs(m1) <= GEODESIC_TOLERANCE) return 1;
        if ((m1 > 0) != (m0 > 0)) return bracketed_root(al, bl, r, D, sil, a0, m0, a1, m1, pts, g);
        a0 = a1;
        m0 = m1;
    }
    return 0;
}

/* All round the silhouette (when the local search fails, e.g. for ends nearly opposite each other): the sign
 * changes between neighbouring shots that find a path, solved in the bracket of the shortest. */
static int scanned_root(const double al[3], const double bl[3], const double r[3], const double D[3],
                        const silhouette* sil, double (*pts)[3], geodesic* g) {
    enum { N = 36 };
    double m[N + 1], len[N + 1];
    int ok[N + 1], best = -1;
    for (int j = 0; j <= N; j++) {
        const double alpha = -SM_PI + 2.0 * SM_PI * j / N;
        ok[j] = shoot(al, bl, r, D, sil, alpha, NULL, g);
        if (!ok[j]) continue;
        double ta[3], tb[3];
        v3_sub(ta, g->t0, al);
        v3_sub(tb, bl, g->t1);
        m[j] = g->mismatch;
        len[j] = v3_norm(ta) + g->arc + v3_norm(tb);
        if (j > 0 && ok[j - 1] && (m[j] > 0) != (m[j - 1] > 0) && (best < 0 || len[j] < len[best])) best = j;
    }
    if (best < 0) return 0;
    const double a1 = -SM_PI + 2.0 * SM_PI * best / N;
    return bracketed_root(al, bl, r, D, sil, a1 - 2.0 * SM_PI / N, m[best - 1], a1, m[best], pts, g);
}

/* The shortest geodesic from a's silhouette near start (local frame): a root of the end mismatch over the angle
 * on the silhouette circle. Returns 0 unless found; pts receives the points of the last geodesic. */
static int geodesic_from(const double al[3], const double bl[3], const double r[3], const double D[3],
                         const double an[3], const double start[3], double* slope, double (*pts)[3], geodesic* g) {
    silhouette sil;
    const double na2 = v3_dot(an, an), na = sqrt(na2);
    double axis[3], y0[3];
    for (int k = 0; k < 3; k++) {
        sil.centre[k] = an[k] / na2;
        axis[k] = an[k] / na;
        y0[k] = start[k] / r[k] - sil.centre[k];
    }
    sil.rho = sqrt(1.0 - 1.0 / na2);
    v3_addscaled(y0, axis, -v3_dot(y0, axis));
    if (v3_normalize(sil.e1, y0) < 1e-12) normal_to(sil.e1, axis);
    v3_cross(sil.e2, axis, sil.e1);
    if (local_root(al, bl, r, D, &sil, slope, pts, g)) return 1;
    *slope = 0.0;
    return scanned_root(al, bl, r, D, &sil, pts, g);
}

int sm_wrap_ellipsoid(sm_wrap_path* w, const double a[3], const double b[3], const double c[3], const double axes[9],
                      const double radii[3], double warm[SM_WRAP_WARM], int narc) {
    double al[3], bl[3], t[3], D[3], r[3];
    v3_sub(t, a, c);
    m3_mulv(al, axes, t);
    v3_sub(t, b, c);
    m3_mulv(bl, axes, t);
    /* an end inside: the ellipsoid shrinks (about its centre) to just inside the nearer end */
    double level_a = 0, level_b = 0;
    for (int k = 0; k < 3; k++) {
        level_a += (al[k] / radii[k]) * (al[k] / radii[k]);
        level_b += (bl[k] / radii[k]) * (bl[k] / radii[k]);
    }
    level_a = sqrt(level_a);
    level_b = sqrt(level_b);
    const double nearest = (level_a < level_b ? level_a : level_b) * (1.0 - INSIDE_MARGIN);
    const int reduced = nearest < 1.0;
    for (int k = 0; k < 3; k++) {
        r[k] = reduced ? radii[k] * nearest : radii[k];
        D[k] = 1.0 / (r[k] * r[k]);
    }
    /* the straight line cuts the ellipsoid: its closest point to the centre in the sphere-scaled space */
    double u[3], an[3], dn[3];
    v3_sub(t, bl, al);
    const double chord = v3_normalize(u, t);
    if (chord <= 0) return 0;
    for (int k = 0; k < 3; k++) {
        an[k] = al[k] / r[k];
        dn[k] = t[k] / r[k];
    }
    const double dd = v3_dot(dn, dn);
    double s = dd > 0 ? -v3_dot(an, dn) / dd : 0.0;
    s = s < 0 ? 0 : (s > 1 ? 1 : s);
    double closest[3];
    for (int k = 0; k < 3; k++) closest[k] = (an[k] + s * dn[k]);
    if (v3_norm(closest) >= 1.0) return 0;
    /* the start of the wrap on a's silhouette: kept from the last call when the ends have moved little since (so
     * the path keeps to its side), else, or when that does not converge, the best planar path's */
    double moved_a[3], moved_b[3];
    v3_sub(moved_a, al, warm + 3);
    v3_sub(moved_b, bl, warm + 6);
    const double rmin = r[0] < r[1] ? (r[0] < r[2] ? r[0] : r[2]) : (r[1] < r[2] ? r[1] : r[2]);
    int use_warm =
        v3_dot(warm, warm) > 0.5 && v3_norm(moved_a) < WARM_DISTANCE * rmin && v3_norm(moved_b) < WARM_DISTANCE * rmin;
    /* a warm start goes on as the last one moved: by the share of the last call's move of the ends that this
     * call's repeats (1 frame after frame of a smooth motion; less in the passes of a two-obstacle segment, whose
     * moves shrink), the start moves by that share of the last call's move of it */
    double ends_move[6], along = 0.0, last_move2 = 0.0;
    v3_copy(ends_move, moved_a);
    v3_copy(ends_move + 3, moved_b);
    for (int k = 0; k < 6; k++) {
        along += ends_move[k] * warm[13 + k];
        last_move2 += warm[13 + k] * warm[13 + k];
    }
    along = last_move2 > 0.0 ? along / last_move2 : 0.0;
    along = along < 0.0 ? 0.0 : (along > ALONG_MAX ? ALONG_MAX : along);
    double start_before[3];
    v3_copy(start_before, warm);
    geodesic g1;
    double pts[GEODESIC_MAXSTEP][3];
    for (;; use_warm = 0) {
        double start[3];
        if (use_warm) {
            for (int k = 0; k < 3; k++) start[k] = (warm[k] + along * warm[10 + k]) * r[k];
        } else if (!best_plane_start(al, u, closest, r, D, chord, start)) {
            return 0;
        }
        if (!use_warm) warm[9] = 0.0;
        if (geodesic_from(al, bl, r, D, an, start, &warm[9], pts, &g1)) break;
        if (!use_warm) return 0;
    }
    for (int k = 0; k < 3; k++) warm[k] = g1.t0[k] / r[k];
    for (int k = 0; k < 3; k++) warm[10 + k] = use_warm ? warm[k] - start_before[k] : 0.0; /* the moves */
    for (int k = 0; k < 6; k++) warm[13 + k] = use_warm ? ends_move[k] : 0.0;
    v3_copy(warm + 3, al);
    v3_copy(warm + 6, bl);
    m3_tmulv(w->t0, axes, g1.t0);
    v3_add(w->t0, w->t0, c);
    m3_tmulv(w->t1, axes, g1.t1);
    v3_add(w->t1, w->t1, c);
    double ta[3], tb[3];
    v3_sub(ta, g1.t0, al);
    v3_sub(tb, bl, g1.t1);
    w->arc_length = g1.arc;
    w->length = v3_norm(ta) + g1.arc + v3_norm(tb);
    w->narc = narc < g1.npts ? narc : g1.npts;
    if (w->narc > SM_MAXPATH) w->narc = SM_MAXPATH;
    for (int n = 0; n < w->narc; n++) {
        m3_tmulv(w->arc[n], axes, pts[(long)(n + 1) * g1.npts / (w->narc + 1)]);
        v3_add(w->arc[n], w->arc[n], c);
    }
    return 1 + reduced;
}
