/* subject.c - body segment parameters and landmarks scaled to the subject (seed 2.3.1, SPEC 4.1).
 * Every constant is cited here and in docs/subject.md, which also states each table's reference ends. */
#include "sm_internal.h"

/* Proportional segment parameters (de Leva 1996, after Zatsiorsky, Seluyanov & Chugunova 1990): mass a fixed
 * fraction of body mass, principal moments of inertia mass x (radius of gyration ratio x segment length)^2. They
 * are positive for every subject, masses growing with body mass and inertias with body mass and stature, where
 * the seed's Zatsiorsky (2002) mass-and-stature regressions, fitted on 100 young men and 15 young women, turn
 * negative at the small end of a working population (docs/subject.md). */

/* Segment mass as a fraction of body mass: Zatsiorsky's mean relative masses, as de Leva (1996, table 4) takes them
 * over; data/segment_params/data/zats-tables/zats-mean-{male,female}-bsp.csv rows 6, 5, 4 (arm, forearm, hand),
 * column 3 (% of body mass). */
static const double MASS_FRACTION[2][SM_NSEG] = {{0.02707, 0.01625, 0.00614}, {0.0255, 0.0138, 0.0056}};

/* Radii of gyration about the centre of mass as fractions of the joint-centre segment length below: de Leva (1996,
 * table 4); zats-mean-{male,female}-comgyr.csv rows 6-8 (upper arm, forearm, hand), columns 3-5 (%): sagittal
 * (about the antero-posterior axis, ISB x), transverse (medio-lateral, ISB z), longitudinal (ISB y). Stored in
 * the order x, y, z. */
static const double GYRATION_RATIO[2][SM_NSEG][3] = {
    {{0.285, 0.158, 0.269}, {0.276, 0.121, 0.265}, {0.628, 0.401, 0.513}},
    {{0.278, 0.148, 0.260}, {0.261, 0.094, 0.257}, {0.531, 0.335, 0.454}}};

/* Segment lengths as fractions of stature: de Leva (1996) mean lengths between joint centres (upper arm
 * SJC-EJC, forearm EJC-WJC) and wrist to third metacarpale (WJC-MET3, our grip centre), over the sample's
 * mean stature (male 1741 mm, female 1735 mm); data/segment_params/data/zats-tables/zats-mean-*-comgyr.csv,
 * rows 6-8, column 1 (mm). */
static const double LENGTH_RATIO[2][SM_NSEG] = {{281.7 / 1741.0, 268.9 / 1741.0, 86.2 / 1741.0},
                                                {275.1 / 1735.0, 264.3 / 1735.0, 78.0 / 1735.0}};

/* Centre of mass from the proximal end as a fraction of segment length, Clauser, McConville & Young (1969)
 * as the seed uses (2.3.1); data/segment_params/data/scaled-mass/clauser1969.csv, column COM. Clauser's ends:
 * upper arm acromion-radiale, forearm radiale-stylion, hand stylion-dactylion III. We apply the ratios along
 * the joint-centre segments, as the seed does; for the hand along the wrist-to-fingertip length below. */
static const double CLAUSER_COM[SM_NSEG] = {0.513, 0.3896, 0.1802};

/* Hand length, wrist to tip of the middle finger, as a fraction of stature: Drillis & Contini (1966),
 * as reproduced in Winter (2009) fig. 4.1. */
static const double HAND_LENGTH_RATIO = 0.108;

/* Thorax landmarks as fractions of stature. ESTIMATES (docs/subject.md gives the reasoning): L5/S1 height
 * standing, IJ relative to L5/S1 and the T1-L5 distance behind the seed's torso length rule. The girdle from
 * IJ on is the geometry module's (geometry.c). */
static const double L5S1_HEIGHT_RATIO = 0.58;
static const double IJ_FROM_L5S1_RATIO[3] = {0.035, 0.23, 0.0}; /* thorax frame: forward, up, right */
static const double T1_L5_RATIO = 0.27;

void sm_scale_subject(sm_model* m) {
    const sm_options* o = &m->opt;
    const double H = o->stature;
    for (int s = 0; s < SM_NSEG; s++) {
        sm_segment* g = &m->seg[s];
        g->length = LENGTH_RATIO[o->sex][s] * H;
        g->mass = MASS_FRACTION[o->sex][s] * o->mass;
        g->com = CLAUSER_COM[s] * (s == SM_SEG_HAND ? HAND_LENGTH_RATIO * H : g->length);
        for (int k = 0; k < 3; k++) {
            const double radius = GYRATION_RATIO[o->sex][s][k] * g->length;
            g->inertia[k] = g->mass * radius * radius;
        }
    }
    m->grip_from_wrist = m->seg[SM_SEG_HAND].length;
    sm_thorax_geometry* t = &m->thorax;
    v3_set(t->l5s1_global, 0.0, 0.0, L5S1_HEIGHT_RATIO * H);
    v3_scale(t->ij_from_l5s1, IJ_FROM_L5S1_RATIO, H);
    t->torso_length = 0.7 * T1_L5_RATIO * H; /* seed 2.2.1 */
}
