/* sm_internal.h - layout of the model and data structs and the stage functions of one frame. */
#ifndef SM_INTERNAL_H
#define SM_INTERNAL_H

#include "shoulder.h"
#include "ipm.h"
#include "sm_math.h"

/* Muscle paths (muscles.c): an element is one or more strands (the source elements it merges, sharing its
 * tension), each a path of up to SM_MAXPOINT points (origin, via points, insertion) and up to SM_MAXWRAP wraps
 * over the model's SM_MAXOBSTACLE obstacles, at most SM_MAXSEGWRAP of them on one segment. */
#define SM_MAXSTRAND   48
#define SM_MAXPOINT    10
#define SM_MAXWRAP     3
#define SM_MAXSEGWRAP  2
#define SM_MAXOBSTACLE 16
#define SM_WRAP_WARM   19 /* doubles of an ellipsoid wrap's warm start (sm_wrap_ellipsoid) */
#define SM_MAXNODE     (SM_MAXPOINT + 2 * SM_MAXWRAP) /* points and tangent points of a strand's path */
enum { SM_OBSTACLE_SPHERE = 1, SM_OBSTACLE_CYLINDER, SM_OBSTACLE_ELLIPSOID };
/* The bodies whose equilibrium a muscle's tension enters (force.c), each with its moment centre: the arm
 * (humerus, forearm, hand) about GH, the scapula about AC, the clavicle about SC, the forearm (with the hand)
 * about the elbow. */
enum { SM_EQ_ARM = 0, SM_EQ_SCAPULA, SM_EQ_CLAVICLE, SM_EQ_FOREARM, SM_NEQBODY };

/* Joints whose external loads are reported, distal first (Newton-Euler runs hand -> shoulder). */
enum { SM_JOINT_WRIST = 0, SM_JOINT_ELBOW, SM_JOINT_SHOULDER, SM_NJOINT };

/* Thorax and girdle landmarks, thorax frame (origin IJ, ISB axes: x forward, y up, z right), scaled to the
 * subject. Values and sources: subject.c. */
typedef struct {
    double l5s1_global[3];  /* L5/S1, global, m: the point the trunk angles rotate about */
    double ij_from_l5s1[3]; /* IJ relative to L5/S1, thorax frame, m */
    double torso_length;    /* m, 70 % of the T1-L5 distance (seed 2.2.1) */
} sm_thorax_geometry;

/* The shoulder girdle and its surfaces scaled to the subject (geometry.c; values and sources: the generated
 * geometry_tables.c and docs/geometry.md). Positions in metres in the ISB frame of the body named. */
typedef struct {
    double length[SM_NBODY];              /* segment reference lengths, m (hand: unused) */
    double sc[3];                         /* SC joint centre relative to IJ, thorax frame */
    double ac_clavicle[3];                /* AC joint centre, clavicle frame */
    double ac_scapula[3];                 /* AC joint centre relative to AA, scapula frame */
    double gh_scapula[3];                 /* GH joint centre, scapula frame */
    double contact[SM_NCONTACT][3];       /* superior and inferior angle, scapula frame */
    double contact_level[SM_NCONTACT][2]; /* allowed range of each angle's ribcage level (1 = on the ellipsoid) */
    double ribcage_centre[3];             /* thorax frame */
    double ribcage_axes[9];               /* rows: the ellipsoid's axes, thorax frame */
    double ribcage_radii[3];
    double glenoid_centre[3];     /* scapula frame */
    double glenoid_axes[9];       /* rows: glenoid normal, superior, anterior, scapula frame */
    double rhythm[SM_NGIRDLE][4]; /* rhythm coefficients, rad per regressor (rhythm.c) */
} sm_girdle;

/* A wrap obstacle fixed to a body (positions in metres in the body's ISB frame). */
typedef struct {
    int kind, body; /* SM_OBSTACLE_*, SM_BODY_* */
    double centre[3];
    double axes[9]; /* rows: the obstacle's x, y, z axes (a cylinder's axis is z) */
    double size[3]; /* sphere: radius; cylinder: radius, half length (<= 0: unbounded); ellipsoid: semi-axes */
} sm_obstacle;

/* One strand of a muscle element: its path points (a moving point: location + angle x slope, the angle of
 * sm_moving_angle) and its wraps in path order, each over an obstacle on the first segment of its range that the
 * straight line would cut (the source models' rule). */
typedef struct {
    int muscle;    /* the element it belongs to */
    double weight; /* its share of the element's tension */
    int npoint;
    int body[SM_MAXPOINT];
    double point[SM_MAXPOINT][3], slope[SM_MAXPOINT][3]; /* m, m/rad in the body frame */
    int nwrap;
    int obstacle[SM_MAXWRAP];
    int first[SM_MAXWRAP], last[SM_MAXWRAP]; /* the segments (point k -> k + 1) it may wrap */
    double side[SM_MAXWRAP][3];              /* cylinders: the side the path keeps to (obstacle frame), 0: either */
} sm_strand;

/* The angle moving path points follow: phi + acos((S a_s . H a_h) / rho), a_s fixed in the scapula, a_h in the
 * humerus (the thoracoscapular model's glenohumeral elevation coordinate). */
typedef struct {
    double scapula_axis[3], humerus_axis[3], rho, phi;
} sm_moving_angle;

struct sm_model {
    sm_options opt;
    sm_segment seg[SM_NSEG];
    double grip_from_wrist; /* m, wrist joint centre to grip centre along the hand */
    sm_thorax_geometry thorax;
    sm_girdle girdle;
    int muscle_body[SM_NMUSCLE][2]; /* SM_BODY_* of the origin end and insertion end */
    double muscle_pcsa[SM_NMUSCLE]; /* m^2 */
    int nstrand, nobstacle;
    sm_strand strand[SM_MAXSTRAND]; /* by element; an element's first strand is its strongest */
    sm_obstacle obstacle[SM_MAXOBSTACLE];
    sm_moving_angle moving;
    int ligament_body[SM_NLIGAMENT][2];
    double ligament_local[SM_NLIGAMENT][2][3];
    double muscle_max_force[SM_NMUSCLE]; /* N: PCSA x specific tension x strength scale */
};

struct sm_data {
    sm_input in; /* the frame's input after mirroring to the right side */
    double body_R[SM_NBODY][9];
    double body_p[SM_NBODY][3];
    double body_omega[SM_NBODY][3]; /* angular velocity, global */
    double forearm_attach_R[9];     /* frame of the forearm attachments: forearm at mid-pronation */
    double sc[3], ac[3], gh[3], elbow[3], wrist[3], grip[3];
    double girdle[SM_NGIRDLE];    /* rhythm angles after the ribcage correction, rad */
    double ribcage_correction[3]; /* added to the scapula's protraction, lateral rotation and tilt, rad */
    /* lines of action (muscles.c): per end, where the pull acts and its unit direction on that end's body (the
     * free path segment leaving the body; an end on the humerus or forearm gives the pull on the whole arm);
     * moment arms r x u about each articulation crossed, using the pull on the distal side (elbow: forearm) */
    double muscle_length[SM_NMUSCLE];
    double muscle_point[SM_NMUSCLE][2][3];
    double muscle_dir[SM_NMUSCLE][2][3];
    double muscle_path[SM_NMUSCLE][SM_MAXPATH][3];
    int muscle_npath[SM_NMUSCLE];
    int muscle_wrapped[SM_NMUSCLE];
    double moment_arm[SM_NMUSCLE][SM_NARTICULATION][3];
    double muscle_wrench[SM_NMUSCLE][SM_NEQBODY][6]; /* force and moment (about its centre) of a unit tension */
    double strand_warm[SM_MAXSTRAND][SM_MAXWRAP][SM_WRAP_WARM];                  /* ellipsoid wraps: warm start */
    double obstacle_centre[SM_MAXOBSTACLE][3], obstacle_axes[SM_MAXOBSTACLE][9]; /* this frame's, global (rows) */
    double ligament_length[SM_NLIGAMENT];
    double ligament_point[SM_NLIGAMENT][2][3];
    double ligament_dir[SM_NLIGAMENT][2][3];
    double st_point[SM_NCONTACT][3];  /* superior, inferior angle of the scapula */
    double st_normal[SM_NCONTACT][3]; /* outward ribcage normal: a compressive contact pushes the scapula along it */
    double glenoid_R[9];              /* columns: normal (out of the glenoid towards the head), superior, anterior */
    double glenoid_centre[3];
    double elbow_axis[3];                                         /* unit flexion axis (humerus z), global */
    double seg_com[SM_NSEG][3];                                   /* centre of mass, global */
    double seg_acc[SM_NSEG][3];                                   /* its acceleration */
    double seg_omega[SM_NSEG][3];                                 /* angular velocity, global */
    double seg_alpha[SM_NSEG][3];                                 /* angular acceleration, global */
    double joint_force[SM_NJOINT][3], joint_moment[SM_NJOINT][3]; /* external loads */
    double joint_static_force[SM_NJOINT][3], joint_static_moment[SM_NJOINT][3]; /* without inertial terms */
    /* the load-sharing problem (force.c): A x = b (row-major SM_NEQ x SM_NX), bounds, cost; the solution x and
     * the frame before's (x_before) give the next frame's warm start */
    double A[SM_NEQ * SM_NX], b[SM_NEQ], lo[SM_NX], hi[SM_NX], cost[SM_NX];
    double x[SM_NX], x_before[SM_NX];
    int have_solution, had_solution; /* x, and x_before, converged */
    int capacity_exceeded, solver_status, solver_iterations;
    double residual, objective;
    sm_ipm_work ipm;
    sm_ipm_info ipm_info;
    int status;
    char message[256];
};

/* Stages of one frame, in the order sm_step (model.c) calls them. Each takes (const model, data). */
sm_status sm_check_input(const sm_model* m, sm_data* d, const sm_input* in);
void sm_kinematics(const sm_model* m, sm_data* d);
/* drawn: the paths' polylines get the points inside their contact arcs too (muscle_path; else only the
 * attachments, via points and tangent points), for sm_run_geometry. The forces do not depend on it. */
void sm_muscle_geometry(const sm_model* m, sm_data* d, int drawn);
void sm_external_loads(const sm_model* m, sm_data* d);
void sm_solve_forces(const sm_model* m, sm_data* d);
void sm_write_outputs(const sm_model* m, const sm_data* d, double* out);

/* Force prediction pieces (force.c): the problem with or without the muscles' upper bounds, taking a solution
 * (from the native solver or a reference backend), the derived outputs, and u_i at model creation. */
void sm_assemble(const sm_model* m, sm_data* d);
void sm_relax_capacity(sm_data* d); /* drops the muscles' upper bounds of the assembled problem */
void sm_accept_solution(const sm_model* m, sm_data* d, const double* x, int solver_status, int iterations);
void sm_force_outputs(const sm_model* m, const sm_data* d, double* out);
void sm_scale_strength(sm_model* m);

/* Scales the segment parameters and landmarks to the subject (subject.c), then the girdle, muscle and ligament
 * geometry (geometry.c; err receives one line on failure). */
void sm_scale_subject(sm_model* m);
sm_status sm_scale_geometry(sm_model* m, char* err, size_t errlen);

/* Rhythm (rhythm.c): the girdle angles and their time derivatives from the humerothoracic plane and elevation;
 * the ribcage correction of the scapula angles (position level, thorax frame). */
void sm_rhythm(const sm_model* m, jet plane, jet elevation, jet girdle[SM_NGIRDLE]);
int sm_ribcage_correction(const sm_model* m, const double girdle[SM_NGIRDLE], double correction[3]);
/* The girdle chain in the thorax frame for given angles: clavicle and scapula rotations, AC and AA. */
void sm_girdle_chain(const sm_model* m, const double girdle[SM_NGIRDLE], const double correction[3], double C[9],
                     double S[9], double ac[3], double aa[3]);
/* Ribcage level of a thorax-frame point (1 on the ellipsoid, > 1 outside) and its gradient (may be NULL). */
double sm_ribcage_level(const sm_model* m, const double x[3], double gradient[3]);

/* Shortest paths over obstacles (wrap.c). A path from a to b over a sphere (centre c, radius r) or an infinite
 * cylinder (point c, unit axis, radius r): returns 1 and writes the tangent points t0 (leaving a) and t1
 * (reaching b), the length and narc points inside the contact arc when the straight line a-b passes through
 * the obstacle; 2 likewise when an end was inside it and the radius was reduced to just below that end's
 * distance; 0 (straight line) otherwise. */
typedef struct {
    double t0[3], t1[3], length, arc_length;
    int narc;
    double arc[SM_MAXPATH][3];
} sm_wrap_path;
int sm_wrap_sphere(sm_wrap_path* w, const double a[3], const double b[3], const double c[3], double r, int narc);
/* side: NULL to go round the side the straight line passes, else a direction normal to the axis: the path never
 * passes the opposite side (the long way round if need be). half_length > 0: no wrap when both ends lie beyond
 * the same or opposite ends of the cylinder (both heights above half_length), as the source models' cylinders. */
int sm_wrap_cylinder(sm_wrap_path* w, const double a[3], const double b[3], const double c[3], const double axis[3],
                     double r, double half_length, const double* side, int narc);
/* Over an ellipsoid (centre c, rows of axes = its axes, semi-axes radii): the shortest path (a geodesic between
 * the lines from the ends). warm, kept between calls (zeros: none): where the path left a's side (the ellipsoid
 * frame scaled to the unit sphere), the two ends then (ellipsoid frame), the rate of the solver's mismatch, and
 * the last call's moves of that start and of the ends (SM_WRAP_WARM doubles); returns as sm_wrap_sphere. */
int sm_wrap_ellipsoid(sm_wrap_path* w, const double a[3], const double b[3], const double c[3], const double axes[9],
                      const double radii[3], double warm[SM_WRAP_WARM], int narc);
/* 1 when the straight line a-b passes inside the ellipsoid, else 0. */
int sm_ellipsoid_cut(const double a[3], const double b[3], const double c[3], const double axes[9],
                     const double radii[3]);

/* Keeps the worst status and its message. */
void sm_report(sm_data* d, sm_status s, const char* fmt, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 3, 4)))
#endif
    ;

#endif /* SM_INTERNAL_H */
