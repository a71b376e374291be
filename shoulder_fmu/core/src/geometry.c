/* geometry.c - the girdle, muscle and ligament geometry of the generated tables scaled to the subject.
 * Every length in the tables is a fraction of its segment's reference length (sm_geometry.h): girdle
 * segments scale with stature, humerus and forearm with the subject's upper arm and forearm lengths. */
#include <stdio.h>
#include <string.h>

#include "sm_geometry.h"

static void scale3(double r[3], const double fraction[3], double length) { v3_scale(r, fraction, length); }

sm_status sm_scale_geometry(sm_model* m, char* err, size_t errlen) {
#define SM_MUSCLE_NAME_(id, name) name,
    static const char* const MUSCLE_NAMES[SM_NMUSCLE] = {SM_MUSCLE_TABLE(SM_MUSCLE_NAME_)};
#undef SM_MUSCLE_NAME_
    const sm_geometry_table* t = sm_geometry_table_get();
    sm_girdle* g = &m->girdle;
    double* L = g->length;
    for (int k = 0; k < 3; k++) L[SM_BODY_THORAX + k] = t->girdle_length_over_stature[k] * m->opt.stature;
    L[SM_BODY_HUMERUS] = m->seg[SM_SEG_UPPER_ARM].length;
    L[SM_BODY_FOREARM] = m->seg[SM_SEG_FOREARM].length;
    L[SM_BODY_HAND] = m->seg[SM_SEG_HAND].length;

    scale3(g->sc, t->sc_in_thorax, L[SM_BODY_THORAX]);
    scale3(g->ac_clavicle, t->ac_in_clavicle, L[SM_BODY_CLAVICLE]);
    scale3(g->ac_scapula, t->ac_in_scapula, L[SM_BODY_SCAPULA]);
    scale3(g->gh_scapula, t->gh_in_scapula, L[SM_BODY_SCAPULA]);
    scale3(g->contact[SM_CONTACT_SUPERIOR], t->superior_angle, L[SM_BODY_SCAPULA]);
    scale3(g->contact[SM_CONTACT_INFERIOR], t->inferior_angle, L[SM_BODY_SCAPULA]);
    memcpy(g->contact_level, t->contact_level, sizeof g->contact_level);
    scale3(g->ribcage_centre, t->ribcage_centre, L[SM_BODY_THORAX]);
    memcpy(g->ribcage_axes, t->ribcage_axes, sizeof g->ribcage_axes);
    scale3(g->ribcage_radii, t->ribcage_radii, L[SM_BODY_THORAX]);
    scale3(g->glenoid_centre, t->glenoid_centre, L[SM_BODY_SCAPULA]);
    memcpy(g->glenoid_axes, t->glenoid_axes, sizeof g->glenoid_axes);
    memcpy(g->rhythm, t->rhythm, sizeof g->rhythm);

    for (int i = 0; i < SM_NMUSCLE; i++) {
        const sm_muscle_row* row = &t->muscle[i];
        if (strcmp(row->name, MUSCLE_NAMES[i]) != 0) {
            snprintf(err, errlen,
                     "geometry_tables.c lists muscle %d as %s, shoulder.h as %s: regenerate the tables "
                     "(python -m shoulder_fmu.authoring.geometry)",
                     i, row->name, MUSCLE_NAMES[i]);
            return SM_ERROR;
        }
        for (int e = 0; e < 2; e++) m->muscle_body[i][e] = row->body[e];
        m->muscle_pcsa[i] = row->pcsa;
    }
    m->nobstacle = t->nobstacle;
    for (int k = 0; k < t->nobstacle; k++) {
        const sm_obstacle_row* row = &t->obstacle[k];
        sm_obstacle* o = &m->obstacle[k];
        o->kind = row->kind;
        o->body = row->body;
        scale3(o->centre, row->centre, L[row->body]);
        memcpy(o->axes, row->axes, sizeof o->axes);
        scale3(o->size, row->size, L[row->body]);
    }
    m->nstrand = t->nstrand;
    for (int k = 0; k < t->nstrand; k++) {
        const sm_strand_row* row = &t->strand[k];
        sm_strand* s = &m->strand[k];
        s->muscle = row->muscle;
        s->weight = row->weight;
        s->npoint = row->npoint;
        for (int p = 0; p < row->npoint; p++) {
            s->body[p] = row->body[p];
            scale3(s->point[p], row->point[p], L[row->body[p]]);
            scale3(s->slope[p], row->slope[p], L[row->body[p]]);
        }
        s->nwrap = row->nwrap;
        memcpy(s->obstacle, row->obstacle, sizeof s->obstacle);
        memcpy(s->first, row->first, sizeof s->first);
        memcpy(s->last, row->last, sizeof s->last);
        memcpy(s->side, row->side, sizeof s->side);
    }
    v3_copy(m->moving.scapula_axis, t->moving_axes[0]);
    v3_copy(m->moving.humerus_axis, t->moving_axes[1]);
    m->moving.rho = t->moving_rho;
    m->moving.phi = t->moving_phi;
    for (int i = 0; i < SM_NLIGAMENT; i++)
        for (int e = 0; e < 2; e++) {
            m->ligament_body[i][e] = t->ligament[i].body[e];
            scale3(m->ligament_local[i][e], t->ligament[i].point[e], L[t->ligament[i].body[e]]);
        }
    return SM_OK;
}
