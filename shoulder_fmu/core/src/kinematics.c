/* kinematics.c - posture coordinates -> segment frames, joint centres and their time derivatives.
 * Every frame is a product of elementary rotations carried as time jets, so velocities and accelerations
 * are the exact derivatives of the chain for the given q, q', q'' (docs/conventions.md), the girdle's included:
 * thorax -> SC -> clavicle -> AC -> scapula -> GH -> humerus -> elbow -> forearm -> wrist -> hand. The girdle
 * angles come from the rhythm, or from the input when measured; the ribcage correction of the rhythm's scapula is
 * held constant within a frame (its time derivatives are taken as zero). */
#include "sm_internal.h"

/* Columns of the thorax frame (ISB x forward, y up, z right) in global axes (x right, y forward, z up). */
static const double THORAX_TO_GLOBAL[9] = {0, 0, 1, 1, 0, 0, 0, 1, 0};

/* r = a * (rotation about axis k by angle) */
static void chain(rotjet* r, const rotjet* a, int k, jet angle) {
    rotjet e;
    rotjet_axis(&e, k, angle);
    rotjet_mul(r, a, &e);
}

static void store_body(sm_data* d, int body, const rotjet* R, const vecjet* origin) {
    double alpha[3];
    m3_copy(d->body_R[body], R->R);
    v3_copy(d->body_p[body], origin->p);
    rotjet_omega(d->body_omega[body], alpha, R);
}

/* Centre of mass (on the segment's -y axis, com from the proximal joint) and the segment's rates. */
static void store_segment(const sm_model* m, sm_data* d, int seg, const rotjet* R, const vecjet* proximal) {
    const double r[3] = {0.0, -m->seg[seg].com, 0.0};
    vecjet c;
    vecjet_point(&c, proximal, R, r);
    v3_copy(d->seg_com[seg], c.p);
    v3_copy(d->seg_acc[seg], c.pdd);
    rotjet_omega(d->seg_omega[seg], d->seg_alpha[seg], R);
}

void sm_kinematics(const sm_model* m, sm_data* d) {
    const sm_input* in = &d->in;
    const int dyn = m->opt.dynamics;
    jet q[SM_NQ];
    for (int i = 0; i < SM_NQ; i++) q[i] = jet_make(in->q[i], dyn ? in->qd[i] : 0.0, dyn ? in->qdd[i] : 0.0);

    /* Thorax: ISB Z-X-Y (flexion, lateral bend, axial rotation) about global x, y', z'', rotating about L5/S1. */
    rotjet thorax, base;
    rotjet_identity(&thorax);
    chain(&thorax, &thorax, 0, jet_scale(q[SM_IN_TRUNK_FLEXION], -1.0));
    chain(&thorax, &thorax, 1, q[SM_IN_TRUNK_LATERAL_BEND]);
    chain(&thorax, &thorax, 2, q[SM_IN_TRUNK_AXIAL_ROTATION]);
    rotjet_const(&base, THORAX_TO_GLOBAL);
    rotjet_mul(&thorax, &thorax, &base);
    vecjet l5s1 = {{0}, {0}, {0}}, ij, sc, ac, aa, gh;
    v3_copy(l5s1.p, m->thorax.l5s1_global);
    vecjet_point(&ij, &l5s1, &thorax, m->thorax.ij_from_l5s1);
    store_body(d, SM_BODY_THORAX, &thorax, &ij);

    /* Girdle: measured angles, or the rhythm (ISB Y-X-Z relative to the thorax) with the scapula's corrected for
     * the ribcage. */
    jet girdle[SM_NGIRDLE];
    double angles[SM_NGIRDLE];
    if (in->girdle_measured == 1.0) {
        for (int k = 0; k < SM_NGIRDLE; k++)
            girdle[k] = jet_make(in->girdle[k], dyn ? in->girdle_d[k] : 0.0, dyn ? in->girdle_dd[k] : 0.0);
        v3_set(d->ribcage_correction, 0.0, 0.0, 0.0);
    } else {
        sm_rhythm(m, q[SM_IN_PLANE_OF_ELEVATION], q[SM_IN_ELEVATION], girdle);
        for (int k = 0; k < SM_NGIRDLE; k++) angles[k] = girdle[k].v;
        if (sm_ribcage_correction(m, angles, d->ribcage_correction) < 0)
            sm_report(d, SM_WARNING, "the scapula could not be kept outside the ribcage (shoulder elevation %.1f deg)",
                      in->q[SM_IN_ELEVATION] * 180.0 / SM_PI);
    }
    for (int k = 0; k < 3; k++)
        girdle[SM_GIRDLE_SCAPULA_PROTRACTION + k] =
            jet_addc(girdle[SM_GIRDLE_SCAPULA_PROTRACTION + k], d->ribcage_correction[k]);
    for (int k = 0; k < SM_NGIRDLE; k++) d->girdle[k] = girdle[k].v;
    rotjet clavicle, scapula;
    chain(&clavicle, &thorax, 1, girdle[SM_GIRDLE_CLAVICLE_PROTRACTION]);
    chain(&clavicle, &clavicle, 0, jet_scale(girdle[SM_GIRDLE_CLAVICLE_ELEVATION], -1.0));
    chain(&scapula, &thorax, 1, girdle[SM_GIRDLE_SCAPULA_PROTRACTION]);
    chain(&scapula, &scapula, 0, jet_scale(girdle[SM_GIRDLE_SCAPULA_LATERAL_ROTATION], -1.0));
    chain(&scapula, &scapula, 2, girdle[SM_GIRDLE_SCAPULA_TILT]);
    double aa_from_ac[3];
    v3_scale(aa_from_ac, m->girdle.ac_scapula, -1.0);
    vecjet_point(&sc, &ij, &thorax, m->girdle.sc);
    vecjet_point(&ac, &sc, &clavicle, m->girdle.ac_clavicle);
    vecjet_point(&aa, &ac, &scapula, aa_from_ac);
    vecjet_point(&gh, &aa, &scapula, m->girdle.gh_scapula);
    store_body(d, SM_BODY_CLAVICLE, &clavicle, &sc);
    store_body(d, SM_BODY_SCAPULA, &scapula, &aa);
    v3_copy(d->sc, sc.p);
    v3_copy(d->ac, ac.p);

    /* Humerus: humerothoracic ISB Y-X-Y, R = Ry(plane) Rx(-elevation) Ry(axial). */
    rotjet humerus;
    chain(&humerus, &thorax, 1, q[SM_IN_PLANE_OF_ELEVATION]);
    chain(&humerus, &humerus, 0, jet_scale(q[SM_IN_ELEVATION], -1.0));
    chain(&humerus, &humerus, 1, q[SM_IN_AXIAL_ROTATION]);
    const double to_elbow[3] = {0.0, -m->seg[SM_SEG_UPPER_ARM].length, 0.0};
    vecjet elbow;
    vecjet_point(&elbow, &gh, &humerus, to_elbow);
    store_body(d, SM_BODY_HUMERUS, &humerus, &gh);
    store_segment(m, d, SM_SEG_UPPER_ARM, &humerus, &gh);

    /* Forearm: flexion about the humerus z axis, then pronation about the forearm's long axis; the ISB
     * forearm frame is defined supinated, our pronation 0 is mid-position, hence the quarter turn. */
    rotjet forearm;
    chain(&forearm, &humerus, 2, q[SM_IN_ELBOW_FLEXION]);
    chain(&forearm, &forearm, 1, jet_addc(q[SM_IN_FOREARM_PRONATION], 0.5 * SM_PI));
    const double to_wrist[3] = {0.0, -m->seg[SM_SEG_FOREARM].length, 0.0};
    vecjet wrist;
    vecjet_point(&wrist, &elbow, &forearm, to_wrist);
    store_body(d, SM_BODY_FOREARM, &forearm, &elbow);
    store_segment(m, d, SM_SEG_FOREARM, &forearm, &elbow);
    /* muscle attachments on the forearm: fixed in the forearm at mid-pronation (one radio-ulnar link, seed 2.2.1) */
    double mid_pronation[9];
    m3_axis_rotation(mid_pronation, 1, 0.5 * SM_PI);
    m3_axis_rotation(d->forearm_attach_R, 2, in->q[SM_IN_ELBOW_FLEXION]);
    m3_mul(d->forearm_attach_R, humerus.R, d->forearm_attach_R);
    m3_mul(d->forearm_attach_R, d->forearm_attach_R, mid_pronation);

    /* Hand: flexion about the forearm z axis, then deviation about the hand's x axis. */
    rotjet hand;
    chain(&hand, &forearm, 2, q[SM_IN_WRIST_FLEXION]);
    chain(&hand, &hand, 0, q[SM_IN_WRIST_DEVIATION]);
    const double to_grip[3] = {0.0, -m->grip_from_wrist, 0.0};
    vecjet grip;
    vecjet_point(&grip, &wrist, &hand, to_grip);
    store_body(d, SM_BODY_HAND, &hand, &wrist);
    store_segment(m, d, SM_SEG_HAND, &hand, &wrist);

    v3_copy(d->gh, gh.p);
    v3_copy(d->elbow, elbow.p);
    v3_copy(d->wrist, wrist.p);
    v3_copy(d->grip, grip.p);
}
