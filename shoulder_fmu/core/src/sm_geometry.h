/* sm_geometry.h - layout of the geometry tables that shoulder_fmu/authoring/geometry.py generates from data/
 * into geometry_tables.c (sources and reasoning: docs/geometry.md, shoulder_fmu/data/geometry_*.csv).
 *
 * Positions are in ISB segment frames (Wu et al. 2005; origins: thorax IJ, clavicle SC, scapula AA, humerus GH,
 * forearm the elbow centre; the forearm frame at mid-pronation) as fractions of the segment's reference length:
 * thorax mid(IJ,C7)-mid(PX,T8), clavicle SC-AC, scapula TS-AA (each a fraction of stature), humerus GH-elbow and
 * forearm elbow-wrist (the subject's upper arm and forearm lengths). Directions are unit vectors. */
#ifndef SM_GEOMETRY_H
#define SM_GEOMETRY_H

#include "sm_internal.h"

/* A wrap obstacle of a source model (sphere, cylinder along its z axis, ellipsoid) fixed to a segment. */
typedef struct {
    const char* name;  /* the source's wrap object */
    int kind, body;    /* SM_OBSTACLE_*, SM_BODY_* */
    double centre[3];  /* fractions of the body's reference length */
    double axes[3][3]; /* rows: the obstacle's x, y, z axes in the body frame */
    double size[3];    /* fractions: sphere radius; cylinder radius, half length; ellipsoid semi-axes */
} sm_obstacle_row;

/* A strand: the path points of one source element (or of a composite of two sources' parts) and its wraps in
 * path order (sm_strand). A moving point's location is point + slope x the sm_moving_angle (rad). */
typedef struct {
    int muscle;
    double weight; /* share of the element's tension */
    int npoint;
    int body[SM_MAXPOINT];        /* SM_BODY_* */
    double point[SM_MAXPOINT][3]; /* fractions of the body's reference length */
    double slope[SM_MAXPOINT][3]; /* fractions per rad */
    int nwrap;
    int obstacle[SM_MAXWRAP];                /* sm_obstacle_row index */
    int first[SM_MAXWRAP], last[SM_MAXWRAP]; /* segments it may wrap (k: point k -> k + 1) */
    double side[SM_MAXWRAP][3];              /* cylinders: the side kept (obstacle frame), 0: either */
} sm_strand_row;

typedef struct {
    const char* name;
    int body[2]; /* SM_BODY_* of the origin and insertion */
    double pcsa; /* m^2 */
} sm_muscle_row;

typedef struct {
    const char* name;
    int body[2];
    double point[2][3];
} sm_ligament_row;

typedef struct {
    double girdle_length_over_stature[3]; /* thorax, clavicle, scapula */
    double sc_in_thorax[3], ac_in_clavicle[3], ac_in_scapula[3], gh_in_scapula[3];
    double superior_angle[3], inferior_angle[3];
    double glenoid_centre[3];
    double glenoid_axes[3][3]; /* rows: normal, superior, anterior (scapula frame) */
    double ribcage_centre[3];
    double ribcage_axes[3][3]; /* rows: the ellipsoid's axes (thorax frame) */
    double ribcage_radii[3];
    double contact_level[2][2]; /* superior, inferior angle: lowest and highest ribcage level */
    double rhythm[SM_NGIRDLE][4];
    double moving_axes[2][3]; /* sm_moving_angle: the scapula's and the humerus's axis (their frames) */
    double moving_rho, moving_phi;
    sm_ligament_row ligament[SM_NLIGAMENT];
    sm_muscle_row muscle[SM_NMUSCLE];
    int nobstacle, nstrand;
    sm_obstacle_row obstacle[SM_MAXOBSTACLE];
    sm_strand_row strand[SM_MAXSTRAND];
} sm_geometry_table;

const sm_geometry_table* sm_geometry_table_get(void);

#endif /* SM_GEOMETRY_H */
