/* muscles.c - lines of action and moment arms of the 38 muscle elements and the ligaments, the
 * scapulothoracic contact sites and the glenoid frame (seed 2.2.3-2.2.5).
 *
 * Each strand of an element runs through its path points (origin, via points, insertion), each segment straight
 * or over its obstacles (wrap.c; with two, the shortest path over both). Its tension pulls on every body the path
 * touches: on a set of bodies, the path pulls at each node where it leaves the set, along the free segment there.
 * So an element's wrench on the arm (humerus, forearm, hand: one body for the arm's equilibrium), the scapula,
 * the clavicle and the forearm (elbow) is a sum over the strands, weighted by their share of the tension, and its
 * moment arm about an articulation is the moment of its pull on everything distal to it.
 * Sign: for a rotation of the distal side by a small angle about the unit axis a through the articulation's
 * centre, the path length changes by -(r x u) . a per radian. */
#include "sm_geometry.h"

/* Alternations of the two wraps of a two-obstacle segment at most (they settle to 1e-12 m in a few). */
#define TWO_OBSTACLE_ITERATIONS 30

/* The frame a body's attachments are fixed in (the forearm's: at mid-pronation). */
static const double* attachment_frame(const sm_data* d, int body) {
    return body == SM_BODY_FOREARM ? d->forearm_attach_R : d->body_R[body];
}

static void attachment(const sm_data* d, int body, const double local[3], double p[3]) {
    m3_mulv(p, attachment_frame(d, body), local);
    v3_add(p, p, d->body_p[body]);
}

static void pull(double dir[3], const double from[3], const double towards[3]) {
    double t[3];
    v3_sub(t, towards, from);
    v3_normalize(dir, t);
}

/* The angle the moving path points follow (sm_moving_angle), and its rate per unit rotation of the humerus
 * relative to the scapula: d(angle) = rate . (omega_humerus - omega_scapula) dt (zero where the angle has no
 * derivative, its axes aligned). */
static double moving_angle(const sm_model* m, const sm_data* d, double rate[3]) {
    double s[3], h[3];
    m3_mulv(s, d->body_R[SM_BODY_SCAPULA], m->moving.scapula_axis);
    m3_mulv(h, d->body_R[SM_BODY_HUMERUS], m->moving.humerus_axis);
    double c = v3_dot(s, h) / m->moving.rho;
    c = c > 1.0 ? 1.0 : (c < -1.0 ? -1.0 : c);
    const double sine = sqrt(1.0 - c * c);
    v3_cross(rate, s, h); /* d(s . h) = (omega x h) . s = omega . (h x s) */
    v3_scale(rate, rate, sine > 1e-9 ? 1.0 / (m->moving.rho * sine) : 0.0);
    return m->moving.phi + acos(c);
}

/* Every obstacle's centre and axes (rows), global, for the frame's paths. */
static void obstacle_poses(const sm_model* m, sm_data* d) {
    for (int k = 0; k < m->nobstacle; k++) {
        const sm_obstacle* o = &m->obstacle[k];
        attachment(d, o->body, o->centre, d->obstacle_centre[k]);
        m3_mul_bt(d->obstacle_axes[k], o->axes, attachment_frame(d, o->body));
    }
}

/* Whether a bounded cylinder (obstacle k) lets segment a-b wrap: not when both ends lie beyond its ends (judged
 * on the segment's own points, so that the obstacles of a two-obstacle segment settle). */
static int within_cylinder(const sm_model* m, const sm_data* d, int k, const double a[3], const double b[3]) {
    const sm_obstacle* o = &m->obstacle[k];
    const double *c = d->obstacle_centre[k], *axes = d->obstacle_axes[k];
    double ra[3], rb[3];
    if (o->kind != SM_OBSTACLE_CYLINDER || o->size[1] <= 0) return 1;
    v3_sub(ra, a, c);
    v3_sub(rb, b, c);
    return fabs(v3_dot(ra, &axes[6])) <= o->size[1] || fabs(v3_dot(rb, &axes[6])) <= o->size[1];
}

/* The path a -> b over wrap j of a strand (a cylinder taken unbounded: within_cylinder decides); returns the wrap
 * flag (0 straight). */
static int wrap_over(const sm_model* m, sm_data* d, int strand, int j, const double a[3], const double b[3], int narc,
                     sm_wrap_path* w) {
    const sm_strand* s = &m->strand[strand];
    const sm_obstacle* o = &m->obstacle[s->obstacle[j]];
    const double *c = d->obstacle_centre[s->obstacle[j]], *axes = d->obstacle_axes[s->obstacle[j]];
    switch (o->kind) {
    case SM_OBSTACLE_SPHERE: return sm_wrap_sphere(w, a, b, c, o->size[0], narc);
    case SM_OBSTACLE_CYLINDER: {
        double side[3];
        m3_tmulv(side, axes, s->side[j]);
        return sm_wrap_cylinder(w, a, b, c, &axes[6], o->size[0], 0.0, v3_dot(side, side) > 0 ? side : NULL, narc);
    }
    default: return sm_wrap_ellipsoid(w, a, b, c, axes, o->size, d->strand_warm[strand][j], narc);
    }
}

/* Whether the straight line a -> b would meet wrap j's obstacle (the test of the source models' wrapping: the
 * wrap goes to the first segment of its range that it would change). */
static int wrap_engages(const sm_model* m, sm_data* d, int strand, int j, const double a[3], const double b[3]) {
    const int k = m->strand[strand].obstacle[j];
    const sm_obstacle* o = &m->obstacle[k];
    if (o->kind == SM_OBSTACLE_ELLIPSOID)
        return sm_ellipsoid_cut(a, b, d->obstacle_centre[k], d->obstacle_axes[k], o->size);
    sm_wrap_path w;
    return within_cylinder(m, d, k, a, b) && wrap_over(m, d, strand, j, a, b, 0, &w) != 0;
}

/* The nodes of a strand's path: its points and the tangent points of its wraps, each with its body; arc[k]: node
 * k to k + 1 runs on an obstacle; dir[k]: the unit direction from node k to k + 1 (the pull there). */
typedef struct {
    int n, wrapped;
    double p[SM_MAXNODE][3], dir[SM_MAXNODE][3];
    int body[SM_MAXNODE], arc[SM_MAXNODE];
    int point_node[SM_MAXPOINT]; /* the node of each path point */
    double length;
} path_nodes;

static void add_node(path_nodes* pn, const double p[3], int body, int arc) {
    v3_copy(pn->p[pn->n], p);
    pn->body[pn->n] = body;
    pn->arc[pn->n++] = arc;
}

/* One segment a -> b over its wraps (at most two; with two the shortest path over both): adds the tangent points
 * to the nodes and the drawn points (narc per wrap at most) to the polyline. */
static void wrap_segment(const sm_model* m, sm_data* d, int strand, const int* wraps, int nw, const double a[3],
                         const double b[3], int narc, path_nodes* pn, double (*poly)[3], int* npoly) {
    sm_wrap_path w[SM_MAXSEGWRAP];
    int hit[SM_MAXSEGWRAP] = {0, 0};
    if (nw == 1) {
        hit[0] = wrap_over(m, d, strand, wraps[0], a, b, narc, &w[0]);
    } else if (nw == 2) {
        /* alternate the shortest path over each given the other's tangent point until it settles: the pass
         * whose second wrap started where its first wrap leaves. The first pass starts where the path left the
         * first obstacle last frame (the second's stored start, when it is an ellipsoid with one): from a, both
         * obstacles' ends would move far from their stored ones and start cold every frame. */
        double leave_first[3];
        const int second = m->strand[strand].obstacle[wraps[1]];
        const double* warm = d->strand_warm[strand][wraps[1]];
        if (m->obstacle[second].kind == SM_OBSTACLE_ELLIPSOID && v3_dot(warm, warm) > 0.5) {
            m3_tmulv(leave_first, d->obstacle_axes[second], warm + 3);
            v3_add(leave_first, leave_first, d->obstacle_centre[second]);
        } else {
            v3_copy(leave_first, a);
        }
        double before[3]; /* the move of the pass before, when both obstacles were wrapped in it */
        int plain = 0;    /* passes since the last extrapolation */
        for (int iter = 0; iter < TWO_OBSTACLE_ITERATIONS; iter++) {
            hit[1] = wrap_over(m, d, strand, wraps[1], leave_first, b, narc, &w[1]);
            hit[0] = wrap_over(m, d, strand, wraps[0], a, hit[1] ? w[1].t0 : b, narc, &w[0]);
            double moved[3];
            v3_sub(moved, hit[0] ? w[0].t1 : a, leave_first);
            v3_copy(leave_first, hit[0] ? w[0].t1 : a);
            if (v3_norm(moved) < 1e-12) break;
            plain = hit[0] && hit[1] ? plain + 1 : 0;
            /* the alternation converges linearly (each move about a tenth of the one before when both wrap):
             * after two plain passes, Aitken's extrapolation to the limit of the moves' geometric series */
            if (plain == 2) {
                const double ratio = v3_dot(moved, before) / v3_dot(before, before);
                if (ratio > 0.0 && ratio < 0.9) v3_addscaled(leave_first, moved, ratio / (1.0 - ratio));
                plain = 0;
            }
            v3_copy(before, moved);
        }
    }
    for (int k = 0; k < nw; k++) {
        if (!hit[k]) {
            memset(d->strand_warm[strand][wraps[k]], 0, sizeof d->strand_warm[strand][wraps[k]]); /* cold next */
            continue;
        }
        const int body = m->obstacle[m->strand[strand].obstacle[wraps[k]]].body;
        pn->wrapped = hit[k] > pn->wrapped ? hit[k] : pn->wrapped;
        pn->length += w[k].arc_length;
        add_node(pn, w[k].t0, body, 1);
        add_node(pn, w[k].t1, body, 0);
        v3_copy(poly[(*npoly)++], w[k].t0);
        for (int j = 0; j < w[k].narc; j++) v3_copy(poly[(*npoly)++], w[k].arc[j]);
        v3_copy(poly[(*npoly)++], w[k].t1);
    }
}

/* A strand's path nodes, and its polyline (with the points inside its contact arcs only when drawn). */
static void strand_path(const sm_model* m, sm_data* d, int strand, double angle, int drawn, path_nodes* pn,
                        double (*poly)[3], int* npoly) {
    const sm_strand* s = &m->strand[strand];
    double p[SM_MAXPOINT][3];
    for (int k = 0; k < s->npoint; k++) {
        double local[3];
        v3_copy(local, s->point[k]);
        v3_addscaled(local, s->slope[k], angle);
        attachment(d, s->body[k], local, p[k]);
    }
    /* each wrap on the first segment of its range it engages (the only one when the range is one segment) */
    int on[SM_MAXWRAP];
    for (int j = 0; j < s->nwrap; j++) {
        on[j] = -1;
        for (int k = s->first[j]; k <= s->last[j] && on[j] < 0; k++)
            if (k == s->last[j] || wrap_engages(m, d, strand, j, p[k], p[k + 1])) on[j] = k;
    }
    /* the drawn arcs share what the polyline has left after the points and the tangent points */
    const int narc = drawn && s->nwrap ? (SM_MAXPATH - s->npoint - 2 * s->nwrap) / s->nwrap : 0;
    pn->n = pn->wrapped = 0;
    pn->length = 0.0;
    *npoly = 0;
    for (int k = 0; k < s->npoint; k++) {
        pn->point_node[k] = pn->n;
        add_node(pn, p[k], s->body[k], 0);
        v3_copy(poly[(*npoly)++], p[k]);
        if (k + 1 == s->npoint) break;
        int wraps[SM_MAXSEGWRAP], nw = 0;
        for (int j = 0; j < s->nwrap; j++)
            if (on[j] == k && nw < SM_MAXSEGWRAP && within_cylinder(m, d, s->obstacle[j], p[k], p[k + 1]))
                wraps[nw++] = j;
        wrap_segment(m, d, strand, wraps, nw, p[k], p[k + 1], narc, pn, poly, npoly);
    }
    for (int k = 0; k + 1 < pn->n; k++) {
        double t[3];
        v3_sub(t, pn->p[k + 1], pn->p[k]);
        const double straight = v3_normalize(pn->dir[k], t);
        if (!pn->arc[k]) pn->length += straight;
    }
}

/* The unit pull at node k towards its neighbour k + 1 (next) or k - 1. */
static void pull_at(const path_nodes* pn, int k, int next, double u[3]) {
    if (next)
        v3_copy(u, pn->dir[k]);
    else
        v3_scale(u, pn->dir[k - 1], -1.0);
}

/* The wrench of a unit tension on a set of bodies (bit mask; moments about o): at every node in the set whose
 * neighbour is outside, the pull towards that neighbour. */
static void set_wrench(const path_nodes* pn, unsigned set, const double o[3], double weight, double wrench[6]) {
    for (int k = 0; k < pn->n; k++) {
        if (!(set >> pn->body[k] & 1u)) continue;
        for (int nb = k - 1; nb <= k + 1; nb += 2) {
            if (nb < 0 || nb >= pn->n || (set >> pn->body[nb] & 1u)) continue;
            double u[3], r[3], t[3];
            pull_at(pn, k, nb > k, u);
            v3_sub(r, pn->p[k], o);
            v3_cross(t, r, u);
            v3_addscaled(wrench, u, weight);
            v3_addscaled(wrench + 3, t, weight);
        }
    }
}

/* Where the path leaves the set of bodies of an end, walking from that end: the point and the pull there. */
static void end_pull(const path_nodes* pn, int from_last, unsigned set, double point[3], double dir[3]) {
    const int step = from_last ? -1 : 1, stop = from_last ? 0 : pn->n - 1;
    int k = from_last ? pn->n - 1 : 0;
    while (k + step != stop && (set >> pn->body[k + step] & 1u)) k += step;
    v3_copy(point, pn->p[k]);
    pull_at(pn, k, step > 0, dir);
}

/* The scapulothoracic contact sites with the outward ribcage normal there, and the glenoid frame. */
static void contact_geometry(const sm_model* m, sm_data* d) {
    const sm_girdle* g = &m->girdle;
    const double* S = d->body_R[SM_BODY_SCAPULA];
    const double* T = d->body_R[SM_BODY_THORAX];
    for (int k = 0; k < SM_NCONTACT; k++) {
        double x[3], grad[3];
        attachment(d, SM_BODY_SCAPULA, g->contact[k], d->st_point[k]);
        v3_sub(x, d->st_point[k], d->body_p[SM_BODY_THORAX]);
        m3_tmulv(x, T, x);
        sm_ribcage_level(m, x, grad);
        m3_mulv(grad, T, grad);
        v3_normalize(d->st_normal[k], grad);
    }
    attachment(d, SM_BODY_SCAPULA, g->glenoid_centre, d->glenoid_centre);
    for (int k = 0; k < 3; k++) {
        double a[3];
        m3_mulv(a, S, &g->glenoid_axes[3 * k]);
        for (int r = 0; r < 3; r++) d->glenoid_R[3 * r + k] = a[r];
    }
    const double* H = d->body_R[SM_BODY_HUMERUS];
    v3_set(d->elbow_axis, H[2], H[5], H[8]);
}

/* A strand's moving points change its length with the angle they follow: dL/d(angle) = sum over them of
 * (u_in - u_out) . dp/d(angle), which the source models' moment arms (-dL/dtheta) include. The tension then acts
 * as a couple between the humerus and the scapula: its moment on the arm per unit tension, -dL/d(angle) x rate. */
static void moving_couple(const sm_model* m, const sm_data* d, int strand, const path_nodes* pn, const double rate[3],
                          double couple[3]) {
    const sm_strand* s = &m->strand[strand];
    double dL = 0.0;
    for (int k = 0; k < s->npoint; k++) {
        if (v3_dot(s->slope[k], s->slope[k]) == 0.0) continue;
        const int j = pn->point_node[k];
        double dp[3], in[3];
        m3_mulv(dp, attachment_frame(d, s->body[k]), s->slope[k]);
        v3_sub(in, pn->dir[j - 1], pn->dir[j]);
        dL += v3_dot(in, dp);
    }
    v3_scale(couple, rate, -dL);
}

static const unsigned ARM = 1u << SM_BODY_HUMERUS | 1u << SM_BODY_FOREARM | 1u << SM_BODY_HAND;
static unsigned group_of(int body) { return body >= SM_BODY_HUMERUS ? ARM : 1u << body; }

void sm_muscle_geometry(const sm_model* m, sm_data* d, int drawn) {
    double rate[3];
    const double angle = moving_angle(m, d, rate);
    const unsigned eq_set[SM_NEQBODY] = {ARM, 1u << SM_BODY_SCAPULA, 1u << SM_BODY_CLAVICLE,
                                         1u << SM_BODY_FOREARM | 1u << SM_BODY_HAND};
    const double* eq_centre[SM_NEQBODY] = {d->gh, d->ac, d->sc, d->elbow};
    const double* joint_centre[SM_NARTICULATION] = {d->sc, d->ac, d->gh, d->elbow};
    memset(d->muscle_length, 0, sizeof d->muscle_length);
    memset(d->muscle_wrapped, 0, sizeof d->muscle_wrapped);
    memset(d->moment_arm, 0, sizeof d->moment_arm);
    memset(d->muscle_wrench, 0, sizeof d->muscle_wrench);
    obstacle_poses(m, d);
    for (int k = 0; k < m->nstrand; k++) {
        const sm_strand* s = &m->strand[k];
        const int i = s->muscle, first = k == 0 || m->strand[k - 1].muscle != i;
        path_nodes pn; /* (strand_path sets every field it reads) */
        double scratch[SM_MAXPATH][3];
        int npoly;
        strand_path(m, d, k, angle, drawn, &pn, first ? d->muscle_path[i] : scratch,
                    first ? &d->muscle_npath[i] : &npoly);
        d->muscle_length[i] += s->weight * pn.length;
        if (pn.wrapped > d->muscle_wrapped[i]) d->muscle_wrapped[i] = pn.wrapped;
        for (int e = 0; e < SM_NEQBODY; e++)
            set_wrench(&pn, eq_set[e], eq_centre[e], s->weight, d->muscle_wrench[i][e]);
        for (int j = 0; j < SM_NARTICULATION; j++) {
            double w[6] = {0, 0, 0, 0, 0, 0};
            set_wrench(&pn, ~0u << (j + 1), joint_centre[j], s->weight, w);
            v3_add(d->moment_arm[i][j], d->moment_arm[i][j], w + 3);
        }
        double couple[3];
        moving_couple(m, d, k, &pn, rate, couple);
        v3_addscaled(d->moment_arm[i][SM_ARTICULATION_GH], couple, s->weight);
        v3_addscaled(d->muscle_wrench[i][SM_EQ_ARM] + 3, couple, s->weight);
        v3_addscaled(d->muscle_wrench[i][SM_EQ_SCAPULA] + 3, couple, -s->weight);
        if (first) /* each end: the pull on its equilibrium body (or its own body when both ends are on the arm) */
            for (int e = 0; e < 2; e++) {
                const int b = s->body[e ? s->npoint - 1 : 0], other = s->body[e ? 0 : s->npoint - 1];
                const unsigned set = group_of(b) == group_of(other) ? 1u << b : group_of(b);
                end_pull(&pn, e, set, d->muscle_point[i][e], d->muscle_dir[i][e]);
            }
    }
    for (int i = 0; i < SM_NLIGAMENT; i++) {
        double p[2][3], t[3];
        for (int e = 0; e < 2; e++) attachment(d, m->ligament_body[i][e], m->ligament_local[i][e], p[e]);
        v3_sub(t, p[1], p[0]);
        d->ligament_length[i] = v3_norm(t);
        for (int e = 0; e < 2; e++) {
            v3_copy(d->ligament_point[i][e], p[e]);
            pull(d->ligament_dir[i][e], p[e], p[1 - e]);
        }
    }
    contact_geometry(m, d);
}
