/* shoulder.h - public API of the shoulder-fmu native core (C99, libc/libm only).
 *
 * The model of Dickerson, Chaffin & Hughes (2007): for one frame of posture and hand load it computes the
 * external joint loads, the shoulder geometry and the muscle, ligament and joint contact forces.
 *
 * Split as in MuJoCo: an immutable sm_model (subject-scaled parameters and options, made once) and a
 * per-instance sm_data (everything computed per frame plus the solver's warm start). Both are flat structs
 * of fixed size, so an instance is copied or serialised with memcpy. No globals, nothing allocated per
 * frame, no printing, no exit: every function returns a status (OK < WARNING < DISCARD < ERROR, the same
 * order as fmi2Status) and the last message is kept in the data.
 *
 * Conventions (docs/conventions.md): global frame +x right, +y forward, +z up; SI units; right arm, the left
 * arm by mirroring x -> -x; segment frames ISB (Wu et al. 2005).
 */
#ifndef SHOULDER_H
#define SHOULDER_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(SM_BUILDING_LIBRARY) && defined(__GNUC__)
#define SM_API __attribute__((visibility("default")))
#else
#define SM_API
#endif

#define SM_VERSION "0.1.0"

typedef enum { SM_OK = 0, SM_WARNING = 1, SM_DISCARD = 2, SM_ERROR = 3 } sm_status;

typedef enum { SM_MALE = 0, SM_FEMALE = 1 } sm_sex;
typedef enum { SM_RIGHT = 0, SM_LEFT = 1 } sm_side;

/* Physical quantities of the table entries: one row fixes a quantity's SI unit and the unit people read it in.
 * X(ID, SI unit, table unit, table suffix, factor, FMI type, kg, m, s, rad, integer): a value in SI times factor is
 * in the table unit, the unit of the task and result tables (their columns end in the suffix), of the Python API
 * and of error messages, and the FMU's display unit; FMI type: the declared type of a Real in modelDescription.xml
 * (NULL: no unit); kg, m, s, rad: the SI unit's base-unit exponents; integer: the values are integers. */
#define SM_PI_ 3.14159265358979323846
// clang-format off
#define SM_QUANTITY_TABLE(X)                                                                                \
    X(NONE, "1", "", "", 1.0, NULL, 0, 0, 0, 0, 0)                /* dimensionless ratio */                \
    X(ANGLE, "rad", "deg", "_deg", 180.0 / SM_PI_, "Angle", 0, 0, 0, 1, 0)                                 \
    X(FORCE, "N", "N", "_N", 1.0, "Force", 1, 1, -2, 0, 0)                                                 \
    X(MOMENT, "N.m", "N m", "_Nm", 1.0, "Moment", 1, 2, -2, 0, 0)                                          \
    X(LENGTH, "m", "m", "_m", 1.0, "Length", 0, 1, 0, 0, 0)                                                \
    X(MASS, "kg", "kg", "_kg", 1.0, "Mass", 1, 0, 0, 0, 0)                                                 \
    X(STRESS, "Pa", "N/cm2", "_N_per_cm2", 1e-4, "Stress", 1, -1, -2, 0, 0)                                \
    X(ACCEL, "m/s2", "m/s2", "_mps2", 1.0, "Acceleration", 0, 1, -2, 0, 0)                                 \
    X(FREQ, "Hz", "Hz", "_Hz", 1.0, "Frequency", 0, 0, -1, 0, 0)                                           \
    X(FLAG, "1", "", "", 1.0, NULL, 0, 0, 0, 0, 1)                /* 0 or 1 */                             \
    X(COUNT, "1", "", "", 1.0, NULL, 0, 0, 0, 0, 1)               /* integer-valued */                     \
    X(ENUM, "1", "", "", 1.0, NULL, 0, 0, 0, 0, 1)                /* integer code documented in the description */
// clang-format on
#define SM_ENUM_QTY_(id, unit, table_unit, suffix, factor, fmi_type, kg, m, s, rad, integer) SM_QTY_##id,
typedef enum { SM_QUANTITY_TABLE(SM_ENUM_QTY_) SM_NQUANTITY } sm_quantity;
#undef SM_ENUM_QTY_

/* ---- per-frame inputs ----------------------------------------------------------------------------------
 * X(ID, name, quantity, min, max, description). The first SM_NIN doubles of sm_input, in this order.
 * Ranges are the supported domain; a value outside gives SM_DISCARD naming the input. The trunk's cover every
 * orientation of the thorax: the model is the same for any heading (gravity is along -z) and for any flexion and
 * bend, which act only through the weights' direction in the thorax frame (docs/conventions.md). */
#define SM_DEG_(x) ((x) * SM_PI_ / 180.0)
// clang-format off
#define SM_INPUT_TABLE(X)                                                                                   \
    X(TRUNK_FLEXION, "trunk_flexion", SM_QTY_ANGLE, SM_DEG_(-180), SM_DEG_(180),                            \
      "thorax flexion relative to global, forward positive, 0 = upright")                                  \
    X(TRUNK_LATERAL_BEND, "trunk_lateral_bend", SM_QTY_ANGLE, SM_DEG_(-90), SM_DEG_(90),                     \
      "thorax lateral bend relative to global, toward the right positive")                          \
    X(TRUNK_AXIAL_ROTATION, "trunk_axial_rotation", SM_QTY_ANGLE, SM_DEG_(-180), SM_DEG_(180),               \
      "thorax axial rotation relative to global, chest turning left (counter-clockwise from above) positive")       \
    X(PLANE_OF_ELEVATION, "shoulder_plane_of_elevation", SM_QTY_ANGLE, SM_DEG_(-180), SM_DEG_(180),          \
      "humerothoracic ISB Y-X-Y plane of elevation, 0 = abduction, 90 = forward flexion")                  \
    X(ELEVATION, "shoulder_elevation", SM_QTY_ANGLE, SM_DEG_(0), SM_DEG_(180),                              \
      "humerothoracic ISB Y-X-Y elevation, 0 = arm hanging, 90 = horizontal")                              \
    X(AXIAL_ROTATION, "shoulder_axial_rotation", SM_QTY_ANGLE, SM_DEG_(-180), SM_DEG_(180),                  \
      "humerothoracic ISB Y-X-Y axial rotation, internal positive")                                        \
    X(ELBOW_FLEXION, "elbow_flexion", SM_QTY_ANGLE, SM_DEG_(-10), SM_DEG_(160),                              \
      "elbow flexion, 0 = straight")                                                                        \
    X(FOREARM_PRONATION, "forearm_pronation", SM_QTY_ANGLE, SM_DEG_(-110), SM_DEG_(110),                     \
      "forearm pronation, 0 = mid-position (thumb forward with the arm hanging), pronation positive")      \
    X(WRIST_FLEXION, "wrist_flexion", SM_QTY_ANGLE, SM_DEG_(-90), SM_DEG_(90),                               \
      "wrist flexion, palmar positive")                                                                     \
    X(WRIST_DEVIATION, "wrist_deviation", SM_QTY_ANGLE, SM_DEG_(-45), SM_DEG_(45),                           \
      "wrist deviation, ulnar positive")                                                                    \
    X(HAND_FORCE_X, "hand_force_x", SM_QTY_FORCE, -1e4, 1e4, "force of the environment on the hand, global x") \
    X(HAND_FORCE_Y, "hand_force_y", SM_QTY_FORCE, -1e4, 1e4, "force of the environment on the hand, global y") \
    X(HAND_FORCE_Z, "hand_force_z", SM_QTY_FORCE, -1e4, 1e4, "force of the environment on the hand, global z") \
    X(HAND_MOMENT_X, "hand_moment_x", SM_QTY_MOMENT, -1e3, 1e3, "moment of the environment on the hand, global x") \
    X(HAND_MOMENT_Y, "hand_moment_y", SM_QTY_MOMENT, -1e3, 1e3, "moment of the environment on the hand, global y") \
    X(HAND_MOMENT_Z, "hand_moment_z", SM_QTY_MOMENT, -1e3, 1e3, "moment of the environment on the hand, global z")
// clang-format on

#define SM_ENUM_IN_(id, name, qty, lo, hi, desc) SM_IN_##id,
enum { SM_INPUT_TABLE(SM_ENUM_IN_) SM_NIN };
#undef SM_ENUM_IN_

/* The 10 posture coordinates are the first inputs. */
enum { SM_NQ = SM_IN_HAND_FORCE_X };

/* The girdle angles (thorax-relative, ISB; docs/geometry.md), given by the shoulder rhythm or measured; their names
 * are the outputs' and the measured-girdle columns'. SM_GIRDLE_LIST(M, X) calls M(X, ID, name, description),
 * SM_GIRDLE_TABLE(X) calls X(ID, name, description). */
// clang-format off
#define SM_GIRDLE_LIST(M, X)                                                                                \
    M(X, CLAVICLE_PROTRACTION, "clavicle_protraction",                                                         \
      "clavicle relative to thorax, ISB Y-X-Z 1st angle: lateral end forward positive (rhythm)")           \
    M(X, CLAVICLE_ELEVATION, "clavicle_elevation",                                                             \
      "clavicle relative to thorax, ISB Y-X-Z 2nd angle negated: lateral end up positive (rhythm)")        \
    M(X, SCAPULA_PROTRACTION, "scapula_protraction",                                                           \
      "scapula relative to thorax, ISB Y-X-Z 1st angle: acromion forward positive (rhythm, ribcage)")      \
    M(X, SCAPULA_LATERAL_ROTATION, "scapula_lateral_rotation",                                                 \
      "scapula relative to thorax, ISB Y-X-Z 2nd angle negated: upward rotation positive (rhythm, ribcage)") \
    M(X, SCAPULA_TILT, "scapula_tilt",                                                                         \
      "scapula relative to thorax, ISB Y-X-Z 3rd angle: posterior tilt positive (rhythm, ribcage)")
// clang-format on
#define SM_CALL_X3_(X, id, name, desc)  X(id, name, desc)
#define SM_GIRDLE_TABLE(X)              SM_GIRDLE_LIST(SM_CALL_X3_, X)
#define SM_ENUM_GIRDLE_(id, name, desc) SM_GIRDLE_##id,
enum { SM_GIRDLE_TABLE(SM_ENUM_GIRDLE_) SM_NGIRDLE };
#undef SM_ENUM_GIRDLE_

/* One frame: posture q (rad) with its first and second time derivatives, and the hand load (global frame,
 * force and moment of the environment on the hand, N and N m). The derivatives are used only when the model's
 * dynamics option is on. With girdle_measured = 1 the girdle angles (rad, with their derivatives) replace the
 * shoulder rhythm and its ribcage correction for the frame (measured girdle kinematics); 0: the rhythm. A struct
 * of doubles only: an array of sm_input is an (n, SM_NINPUT_DOUBLES) array. */
typedef struct {
    double q[SM_NQ];
    double hand_force[3];
    double hand_moment[3];
    double qd[SM_NQ];
    double qdd[SM_NQ];
    double girdle[SM_NGIRDLE], girdle_d[SM_NGIRDLE], girdle_dd[SM_NGIRDLE];
    double girdle_measured;
} sm_input;
#define SM_NINPUT_DOUBLES (SM_NIN + 2 * SM_NQ + 3 * SM_NGIRDLE + 1)
SM_API int sm_input_doubles(void); /* SM_NINPUT_DOUBLES */

/* ---- muscle elements ----------------------------------------------------------------------------------
 * The 38 elements of 23 muscles in the order 3DSSPP exports them (SPEC 4.2). SM_MUSCLE_TABLE(X) calls
 * X(ID, name); SM_MUSCLE_LIST(M, X) calls M(X, ID, name), for tables that derive several rows per muscle. */
// clang-format off
#define SM_MUSCLE_LIST(M, X)                                                                                  \
    M(X, BICEPS_1, "biceps_1") M(X, BICEPS_2, "biceps_2") M(X, BRACHIALIS, "brachialis")                             \
    M(X, BRACHIORADIALIS, "brachioradialis") M(X, TRICEPS_1, "triceps_1") M(X, TRICEPS_2, "triceps_2")               \
    M(X, TRICEPS_3, "triceps_3") M(X, TERES_MAJOR, "teres_major") M(X, SUBSCAPULARIS_1, "subscapularis_1")           \
    M(X, SUBSCAPULARIS_2, "subscapularis_2") M(X, SUBSCAPULARIS_3, "subscapularis_3") M(X, TERES_MINOR, "teres_minor") \
    M(X, INFRASPINATUS_1, "infraspinatus_1") M(X, INFRASPINATUS_2, "infraspinatus_2")                             \
    M(X, SUPRASPINATUS, "supraspinatus") M(X, MIDDLE_DELTOID, "middle_deltoid")                                   \
    M(X, ANTERIOR_DELTOID, "anterior_deltoid") M(X, POSTERIOR_DELTOID, "posterior_deltoid")                       \
    M(X, CORACOBRACHIALIS, "coracobrachialis") M(X, UPPER_LATISSIMUS_DORSI, "upper_latissimus_dorsi")             \
    M(X, LOWER_LATISSIMUS_DORSI, "lower_latissimus_dorsi") M(X, PECTORALIS_MAJOR_1, "pectoralis_major_1")         \
    M(X, PECTORALIS_MAJOR_2, "pectoralis_major_2") M(X, TRAPEZIUS_1, "trapezius_1") M(X, TRAPEZIUS_2, "trapezius_2") \
    M(X, TRAPEZIUS_3, "trapezius_3") M(X, TRAPEZIUS_4, "trapezius_4") M(X, PECTORALIS_MINOR, "pectoralis_minor")     \
    M(X, LEVATOR_SCAPULAE, "levator_scapulae") M(X, RHOMBOID_MINOR, "rhomboid_minor")                             \
    M(X, RHOMBOID_MAJOR, "rhomboid_major") M(X, UPPER_SERRATUS_ANTERIOR, "upper_serratus_anterior")               \
    M(X, MIDDLE_SERRATUS_ANTERIOR, "middle_serratus_anterior") M(X, LOWER_SERRATUS_ANTERIOR, "lower_serratus_anterior") \
    M(X, STERNOHYOID, "sternohyoid") M(X, OMOHYOID, "omohyoid") M(X, SUBCLAVIUS, "subclavius")                       \
    M(X, STERNOCLEIDOMASTOID, "sternocleidomastoid")
// clang-format on
#define SM_CALL_X_(X, id, name)   X(id, name)
#define SM_MUSCLE_TABLE(X)        SM_MUSCLE_LIST(SM_CALL_X_, X)
#define SM_ENUM_MUSCLE_(id, name) SM_MUSCLE_##id,
enum { SM_MUSCLE_TABLE(SM_ENUM_MUSCLE_) SM_NMUSCLE };
#undef SM_ENUM_MUSCLE_

/* Ligaments (SPEC 4.2: placed, inactive unless the ligaments option is on); X(ID, name). */
#define SM_LIGAMENT_LIST(M, X) M(X, CORACOHUMERAL, "coracohumeral") M(X, CONOID, "conoid") M(X, TRAPEZOID, "trapezoid")
#define SM_LIGAMENT_TABLE(X)   SM_LIGAMENT_LIST(SM_CALL_X_, X)
#define SM_ENUM_LIGAMENT_(id, name) SM_LIGAMENT_##id,
enum { SM_LIGAMENT_TABLE(SM_ENUM_LIGAMENT_) SM_NLIGAMENT };
#undef SM_ENUM_LIGAMENT_

/* ---- per-frame outputs ---------------------------------------------------------------------------------
 * X(ID, name, quantity, description). Names are the FMU variable names; tables add the unit suffix.
 * External loads: the resultant of the hand load, the weights and (dynamic) the inertial forces of all
 * segments distal to the joint, reduced to the joint centre, global frame. The static part leaves out the
 * inertial terms. */
// clang-format off
#define SM_XYZ_(X, ID, name, qty, desc)                                                                      \
    X(ID##_X, name "_x", qty, desc " (global x)")                                                           \
    X(ID##_Y, name "_y", qty, desc " (global y)")                                                           \
    X(ID##_Z, name "_z", qty, desc " (global z)")
#define SM_JOINT_LOADS_(X, ID, joint, where)                                                                 \
    SM_XYZ_(X, ID##_FORCE, joint "_force", SM_QTY_FORCE, "external force at the " where)                     \
    SM_XYZ_(X, ID##_MOMENT, joint "_moment", SM_QTY_MOMENT, "external moment at the " where)                 \
    SM_XYZ_(X, ID##_STATIC_FORCE, joint "_static_force", SM_QTY_FORCE, "static external force at the " where) \
    SM_XYZ_(X, ID##_STATIC_MOMENT, joint "_static_moment", SM_QTY_MOMENT, "static external moment at the " where)
#define SM_OUTPUT_TABLE(X)                                                                                  \
    X(FRAME_STATUS, "frame_status", SM_QTY_ENUM, "worst status of the frame: 0 ok, 1 warning, 2 discard, 3 error") \
    SM_XYZ_(X, GH_POSITION, "gh_position", SM_QTY_LENGTH, "glenohumeral joint centre")                      \
    SM_XYZ_(X, ELBOW_POSITION, "elbow_position", SM_QTY_LENGTH, "elbow joint centre")                       \
    SM_XYZ_(X, WRIST_POSITION, "wrist_position", SM_QTY_LENGTH, "wrist joint centre")                       \
    SM_XYZ_(X, GRIP_POSITION, "grip_position", SM_QTY_LENGTH, "grip centre, where the hand load acts")      \
    SM_XYZ_(X, SC_POSITION, "sc_position", SM_QTY_LENGTH, "sternoclavicular joint centre")                  \
    SM_XYZ_(X, AC_POSITION, "ac_position", SM_QTY_LENGTH, "acromioclavicular joint centre")                 \
    SM_GIRDLE_LIST(SM_GIRDLE_OUTPUT_ROW_, X)                                                                \
    SM_JOINT_LOADS_(X, SHOULDER, "shoulder", "glenohumeral joint centre")                                  \
    SM_JOINT_LOADS_(X, ELBOW, "elbow", "elbow joint centre")                                               \
    SM_JOINT_LOADS_(X, WRIST, "wrist", "wrist joint centre")                                               \
    SM_MUSCLE_LIST(SM_MUSCLE_FORCE_ROW_, X)                                                                 \
    SM_MUSCLE_LIST(SM_MUSCLE_ACTIVATION_ROW_, X)                                                            \
    SM_LIGAMENT_LIST(SM_LIGAMENT_FORCE_ROW_, X)                                                             \
    SM_XYZ_(X, SC_FORCE, "sc_force", SM_QTY_FORCE, "force of the clavicle on the sternum at the SC joint")   \
    X(SC_AXIAL_MOMENT, "sc_axial_moment", SM_QTY_MOMENT,                                                     \
      "moment of the clavicle on the sternum about the clavicle's long axis (the SC joint holds its axial rotation)") \
    SM_XYZ_(X, AC_FORCE, "ac_force", SM_QTY_FORCE, "force of the scapula on the clavicle at the AC joint")   \
    SM_XYZ_(X, GH_FORCE, "gh_force", SM_QTY_FORCE, "force of the humerus on the glenoid")                   \
    X(GH_FORCE, "gh_force", SM_QTY_FORCE, "magnitude of the glenohumeral contact force")                    \
    X(GH_COMPRESSION, "gh_compression", SM_QTY_FORCE, "glenohumeral contact force into the glenoid (along -normal)") \
    X(GH_SHEAR_SUPERIOR, "gh_shear_superior", SM_QTY_FORCE, "glenohumeral shear force toward glenoid superior") \
    X(GH_SHEAR_ANTERIOR, "gh_shear_anterior", SM_QTY_FORCE, "glenohumeral shear force toward glenoid anterior") \
    X(GH_STABILITY_MARGIN, "gh_stability_margin", SM_QTY_NONE,                                                \
      "1 - shear ratio / allowed ratio in its direction: 1 pure compression, 0 on the cone, < 0 outside")   \
    X(SCAPULOTHORACIC_SUPERIOR, "scapulothoracic_superior", SM_QTY_FORCE,                                    \
      "compressive force of the thorax on the scapula's superior angle")                                    \
    X(SCAPULOTHORACIC_INFERIOR, "scapulothoracic_inferior", SM_QTY_FORCE,                                    \
      "compressive force of the thorax on the scapula's inferior angle")                                    \
    SM_STABILITY_ROWS_(X)                                                                                   \
    X(OBJECTIVE, "objective", SM_QTY_NONE, "sum over muscles of (force / PCSA)^3, (N/cm^2)^3")              \
    X(CAPACITY_EXCEEDED, "capacity_exceeded", SM_QTY_FLAG,                                                   \
      "1: no solution within the muscles' maximum forces; solved without them, activations above 1")        \
    X(SOLVER_STATUS, "solver_status", SM_QTY_ENUM,                                                           \
      "0 converged, 1 iteration limit, 2 infeasible, 3 numerical trouble, 4 bad input")                     \
    X(SOLVER_ITERATIONS, "solver_iterations", SM_QTY_COUNT, "interior-point iterations of the frame")       \
    X(EQUILIBRIUM_RESIDUAL, "equilibrium_residual", SM_QTY_FORCE,                                            \
      "|A x - b| with moment rows divided by the upper arm length")
// clang-format on
#define SM_GIRDLE_OUTPUT_ROW_(X, id, name, desc) X(id, name, SM_QTY_ANGLE, desc)
#define SM_MUSCLE_FORCE_ROW_(X, id, name)                                                                              \
    X(MUSCLE_##id, "muscle_" name, SM_QTY_FORCE, "tension of the " name " element")
// clang-format off
#define SM_MUSCLE_ACTIVATION_ROW_(X, id, name)                                                               \
    X(ACTIVATION_##id, "activation_" name, SM_QTY_NONE, "tension of the " name " element over its maximum force")
// clang-format on
#define SM_LIGAMENT_FORCE_ROW_(X, id, name)                                                                            \
    X(LIGAMENT_##id, "ligament_" name, SM_QTY_FORCE, "tension of the " name " ligament")
// clang-format off
#define SM_STABILITY_ROWS_(X)                                                                                \
    X(STABILITY_COEFFICIENT_1, "stability_coefficient_1", SM_QTY_FORCE, "c_1 of J_gh = sum c_i S_i (superior)")       \
    X(STABILITY_COEFFICIENT_2, "stability_coefficient_2", SM_QTY_FORCE, "c_2 (antero-superior)")             \
    X(STABILITY_COEFFICIENT_3, "stability_coefficient_3", SM_QTY_FORCE, "c_3 (anterior)")                    \
    X(STABILITY_COEFFICIENT_4, "stability_coefficient_4", SM_QTY_FORCE, "c_4 (antero-inferior)")             \
    X(STABILITY_COEFFICIENT_5, "stability_coefficient_5", SM_QTY_FORCE, "c_5 (inferior)")                    \
    X(STABILITY_COEFFICIENT_6, "stability_coefficient_6", SM_QTY_FORCE, "c_6 (postero-inferior)")            \
    X(STABILITY_COEFFICIENT_7, "stability_coefficient_7", SM_QTY_FORCE, "c_7 (posterior)")                   \
    X(STABILITY_COEFFICIENT_8, "stability_coefficient_8", SM_QTY_FORCE, "c_8 (postero-superior)")
// clang-format on

#define SM_ENUM_OUT_(id, name, qty, desc) SM_OUT_##id,
enum { SM_OUTPUT_TABLE(SM_ENUM_OUT_) SM_NOUT };
#undef SM_ENUM_OUT_

/* ---- model ---------------------------------------------------------------------------------------------- */

/* ---- geometry (docs/geometry.md) ------------------------------------------------------------------------
 * Bodies with a frame, proximal to distal: origin and orientation (columns = ISB x, y, z axes in global
 * coordinates). Origins: thorax IJ, clavicle SC, scapula AA (acromial angle), humerus GH, forearm the elbow
 * centre, hand the wrist centre. */
enum {
    SM_BODY_THORAX = 0,
    SM_BODY_CLAVICLE,
    SM_BODY_SCAPULA,
    SM_BODY_HUMERUS,
    SM_BODY_FOREARM,
    SM_BODY_HAND,
    SM_NBODY
};
/* The articulations of the chain thorax - clavicle - scapula - humerus - forearm: articulation k joins body k
 * and body k + 1. Moment arms are given about each. */
#define SM_ARTICULATION_TABLE(X)        X(SC, "sc") X(AC, "ac") X(GH, "gh") X(ELBOW, "elbow")
#define SM_ENUM_ARTICULATION_(id, name) SM_ARTICULATION_##id,
enum { SM_ARTICULATION_TABLE(SM_ENUM_ARTICULATION_) SM_NARTICULATION };
#undef SM_ENUM_ARTICULATION_
/* Scapulothoracic contact sites and the most points of a drawn muscle path. */
enum { SM_CONTACT_SUPERIOR = 0, SM_CONTACT_INFERIOR, SM_NCONTACT };
#define SM_MAXPATH 32

/* The unknowns of the load-sharing problem (seed 2.4, SPEC 4.4), in this order: muscle tensions, ligament
 * tensions, SC, AC, GH contact forces (xyz; the force of the proximal body on the distal one), scapulothoracic
 * forces (superior, inferior angle), glenoid stability coefficients, and the moment of the thorax on the clavicle
 * about the clavicle's long axis (the SC joint does not let the clavicle turn about its axis, as in the
 * thoracoscapular model the girdle comes from: SPEC 4.4's 60 unknowns and one more); and its 22 equalities
 * (docs/force.md). */
enum {
    SM_X_MUSCLE = 0,
    SM_X_LIGAMENT = SM_X_MUSCLE + SM_NMUSCLE,
    SM_X_SC = SM_X_LIGAMENT + SM_NLIGAMENT,
    SM_X_AC = SM_X_SC + 3,
    SM_X_GH = SM_X_AC + 3,
    SM_X_SCAPULOTHORACIC = SM_X_GH + 3,
    SM_X_STABILITY = SM_X_SCAPULOTHORACIC + SM_NCONTACT,
    SM_NSTABILITY = 8,
    SM_X_SC_MOMENT = SM_X_STABILITY + SM_NSTABILITY,
    SM_NX = SM_X_SC_MOMENT + 1,
    SM_NEQ = 22
};

/* The geometry of one frame, X(type, name, d0, d1, d2, description): a field of shape (d0, d1, d2) (trailing
 * 1s dropped), stored flat. sm_data holds the same fields (with their natural C shapes); sm_run_geometry
 * copies them out, mirrored for the left side (points and directions: x negated; moment arms, angular velocities
 * and the elbow axis, axial vectors: y and z negated; frames: columns mirrored, so they are left-handed). */
// clang-format off
#define SM_GEOMETRY_TABLE(X)                                                                                \
    X(double, body_R, SM_NBODY, 3, 3, "body frames: row-major, columns = ISB x, y, z axes, global")         \
    X(double, body_p, SM_NBODY, 3, 1, "body frame origins, global, m")                                      \
    X(double, body_omega, SM_NBODY, 3, 1, "body angular velocities, global, rad/s (0 when static)")         \
    X(double, sc, 3, 1, 1, "sternoclavicular joint centre, m")                                              \
    X(double, ac, 3, 1, 1, "acromioclavicular joint centre, m")                                             \
    X(double, gh, 3, 1, 1, "glenohumeral joint centre, m")                                                  \
    X(double, elbow, 3, 1, 1, "elbow joint centre, m")                                                      \
    X(double, wrist, 3, 1, 1, "wrist joint centre, m")                                                      \
    X(double, girdle, SM_NGIRDLE, 1, 1, "rhythm angles after the ribcage correction (SM_GIRDLE_*), rad")     \
    X(double, ribcage_correction, 3, 1, 1, "ribcage correction added to the scapula's three angles, rad")   \
    X(double, muscle_length, SM_NMUSCLE, 1, 1, "muscle path length, m")                                     \
    X(double, muscle_point, SM_NMUSCLE, 2, 3, "per end (origin, insertion): where the pull acts, m (strongest strand)") \
    X(double, muscle_dir, SM_NMUSCLE, 2, 3, "per end: unit pull of the muscle on that end's body (strongest strand)") \
    X(double, muscle_path, SM_NMUSCLE, SM_MAXPATH, 3, "path polyline origin -> insertion, m (strongest strand)") \
    X(int, muscle_npath, SM_NMUSCLE, 1, 1, "points used in muscle_path")                                    \
    X(int, muscle_wrapped, SM_NMUSCLE, 1, 1, "1: wraps over an obstacle; 2: over an obstacle shrunk to an end inside it") \
    X(double, moment_arm, SM_NMUSCLE, SM_NARTICULATION, 3, "r x u about SC, AC, GH, elbow, m (0 if not crossed)") \
    X(double, muscle_wrench, SM_NMUSCLE, 4, 6, "force and moment of a unit tension on the arm (about GH), scapula (AC), clavicle (SC), forearm (elbow)") \
    X(double, ligament_length, SM_NLIGAMENT, 1, 1, "ligament length, m")                                    \
    X(double, ligament_point, SM_NLIGAMENT, 2, 3, "ligament ends, m")                                       \
    X(double, ligament_dir, SM_NLIGAMENT, 2, 3, "unit pull of the ligament on each end's body")             \
    X(double, st_point, SM_NCONTACT, 3, 1, "scapulothoracic contact sites (superior, inferior angle), m")   \
    X(double, st_normal, SM_NCONTACT, 3, 1, "outward ribcage normal there: the contact force on the scapula") \
    X(double, glenoid_R, 3, 3, 1, "row-major, columns: glenoid normal (towards the head), superior, anterior") \
    X(double, glenoid_centre, 3, 1, 1, "glenoid centre, m")                                                 \
    X(double, elbow_axis, 3, 1, 1, "unit elbow flexion axis (humerus z; left side: mirrored as an axial vector)")
// clang-format on

#define SM_GEOMETRY_MEMBER_(type, name, d0, d1, d2, desc) type name[(d0) * (d1) * (d2)];
typedef struct {
    SM_GEOMETRY_TABLE(SM_GEOMETRY_MEMBER_)
} sm_geometry;
#undef SM_GEOMETRY_MEMBER_

/* Segments with their own mass (the clavicle and scapula are massless, seed section 2.4.1). */
enum { SM_SEG_UPPER_ARM = 0, SM_SEG_FOREARM, SM_SEG_HAND, SM_NSEG };

/* ---- model options -------------------------------------------------------------------------------------
 * X(ID, member, type, quantity, default, min, max, items, description): the members of sm_options in this order
 * (SI units), their defaults (sm_default_options), supported ranges (sm_check_options) and, for an enumeration, its
 * item names in value order. Sources: specific tension seed 2.4.2, stability multiplier 2.5.4, filter 2.3.2. The
 * single source of the options of the Python API (shoulder_fmu.model.Options, in table units) and of the FMU's
 * parameters (the same names). filter_cutoff is for whoever differentiates the posture (the Python analysis with
 * zero lag, the FMU causally): a frame takes the derivatives as inputs. */
// clang-format off
#define SM_OPTION_TABLE(X)                                                                                  \
    X(STATURE, stature, double, SM_QTY_LENGTH, 1.755, 1.0, 2.5, NULL,                                       \
      "body height of the worker (default: the 50th-percentile man of 3DSSPP's NHANES population)")       \
    X(MASS, mass, double, SM_QTY_MASS, 80.0, 20.0, 300.0, NULL, "body mass of the worker")                 \
    X(SEX, sex, int, SM_QTY_ENUM, SM_MALE, SM_MALE, SM_FEMALE, "male female",                               \
      "sex, for the segment parameter regressions")                                                         \
    X(SIDE, side, int, SM_QTY_ENUM, SM_RIGHT, SM_RIGHT, SM_LEFT, "right left",                              \
      "arm analysed; the left arm is the mirror image (x -> -x) of the right")                             \
    X(SPECIFIC_TENSION, specific_tension, double, SM_QTY_STRESS, 88e4, 1e4, 1e7, NULL,                      \
      "muscle specific tension: maximum force per unit physiological cross-section (88 N/cm2 as in "       \
      "Dickerson, Chaffin & Hughes 2007, after Wood et al. 1989)")                                          \
    X(STRENGTH_SCALE, strength_scale, double, SM_QTY_NONE, 1.0, 1e-3, 10.0, NULL,                           \
      "multiplies every maximum muscle force")                                                              \
    X(STABILITY_MULTIPLIER, stability_multiplier, double, SM_QTY_NONE, 1.0, 1e-3, 5.0, NULL,                \
      "multiplier of the glenoid dislocation ratios of Lippitt & Matsen 1993")                              \
    X(DYNAMICS, dynamics, int, SM_QTY_FLAG, 1, 0, 1, NULL,                                                  \
      "include the inertial terms, from the posture's velocities and accelerations")                       \
    X(LIGAMENTS, ligaments, int, SM_QTY_FLAG, 0, 0, 1, NULL,                                                \
      "let the ligaments carry load (tension >= 0); off, their forces are fixed at 0 (as in Dickerson, "     \
      "Chaffin & Hughes 2007)")                                                                             \
    X(GRAVITY, gravity, double, SM_QTY_ACCEL, 9.81, 0.0, 20.0, NULL, "gravitational acceleration, along -z") \
    X(FILTER_CUTOFF, filter_cutoff, double, SM_QTY_FREQ, 6.0, 0.0, 1e3, NULL,                               \
      "cut-off of the 2nd-order Butterworth low-pass the posture is differentiated through (6 Hz as in "    \
      "Dickerson, Chaffin & Hughes 2007; zero-lag over a recording, causal in the FMU); 0: no filter")
// clang-format on
#define SM_OPTION_MEMBER_(id, member, type, qty, def, lo, hi, items, desc) type member;
typedef struct {
    SM_OPTION_TABLE(SM_OPTION_MEMBER_)
} sm_options;
#undef SM_OPTION_MEMBER_
#define SM_ENUM_OPTION_(id, member, type, qty, def, lo, hi, items, desc) SM_OPT_##id,
enum { SM_OPTION_TABLE(SM_ENUM_OPTION_) SM_NOPTION };
#undef SM_ENUM_OPTION_

/* Body segment parameters after scaling to the subject, segment frame ISB (y along the segment, proximal). */
typedef struct {
    double length;     /* m, proximal to distal joint centre (hand: wrist to grip centre) */
    double mass;       /* kg */
    double com;        /* m, centre of mass distance from the proximal joint centre along the segment */
    double inertia[3]; /* kg m^2, principal moments about the centre of mass: about x, y (long axis), z */
} sm_segment;

typedef struct sm_model sm_model;
typedef struct sm_data sm_data;

SM_API void sm_default_options(sm_options* opt);
/* The range check of sm_model_create, without making a model: SM_OK, or SM_ERROR with one line in err naming the
 * option, its value and its supported range in table units. */
SM_API sm_status sm_check_options(const sm_options* opt, char* err, size_t errlen);
/* The option table (for bindings and the FMU): per option its name (the sm_options member), type (0 double,
 * 1 int), quantity, default, supported range, enumeration items (space-separated, NULL if none) and description;
 * sm_option_get/set read and write an option by index (an int option takes the value truncated, a flag 1 for any
 * value but 0). */
SM_API int sm_option_count(void);
SM_API const char* sm_option_name(int i);
SM_API int sm_option_type(int i);
SM_API int sm_option_quantity(int i);
SM_API double sm_option_default(int i);
SM_API double sm_option_min(int i);
SM_API double sm_option_max(int i);
SM_API const char* sm_option_items(int i);
SM_API const char* sm_option_description(int i);
SM_API size_t sm_options_size(void);
SM_API double sm_option_get(const sm_options* opt, int i);
SM_API void sm_option_set(sm_options* opt, int i, double value);

/* Validates the options and scales the model to the subject. On error *out is NULL and err holds one line. */
SM_API sm_status sm_model_create(const sm_options* opt, sm_model** out, char* err, size_t errlen);
SM_API void sm_model_free(sm_model* m);
SM_API const sm_options* sm_model_options(const sm_model* m);
SM_API const sm_segment* sm_model_segment(const sm_model* m, int segment);

/* Per-instance data. Flat: sm_data_size() bytes, copied with memcpy (FMU state, serialisation). */
SM_API sm_status sm_data_create(const sm_model* m, sm_data** out);
SM_API void sm_data_free(sm_data* d);
SM_API size_t sm_data_size(void);
SM_API void sm_data_reset(sm_data* d); /* forget the warm start and the last message */
SM_API const char* sm_data_message(const sm_data* d);

/* One frame: out receives SM_NOUT values in the order of SM_OUTPUT_TABLE. A DISCARD or ERROR frame still
 * writes finite outputs (zeros where nothing could be computed), never NaN. */
SM_API sm_status sm_step(const sm_model* m, sm_data* d, const sm_input* in, double* out);

/* n frames in one call, warm-starting each from the previous one: out is n x SM_NOUT (row-major), status
 * receives each frame's status (may be NULL). Returns the worst status. */
SM_API sm_status sm_run(const sm_model* m, sm_data* d, int n, const sm_input* in, double* out, int* status);

/* sm_run in two stages, so that two threads can run them on consecutive blocks of frames: sm_run_prepare takes
 * each frame up to its load-sharing problem (input check, kinematics, muscle geometry, external loads; the
 * geometry's warm start kept in d) and writes sm_prepared_size() bytes per frame to prepared; sm_run_solve
 * solves those frames (the solver's warm start kept in its d) and writes out and status as sm_run. Every frame
 * prepared in order, and solved in the same order, gives sm_run's outputs bit for bit, with one instance for
 * each stage or the same one for both. */
SM_API size_t sm_prepared_size(void);
SM_API sm_status sm_run_prepare(const sm_model* m, sm_data* d, int n, const sm_input* in, void* prepared);
SM_API sm_status sm_run_solve(const sm_model* m, sm_data* d, int n, const void* prepared, double* out, int* status);

/* The same frame in two halves, for solving the load-sharing problem elsewhere (the Python reference backends):
 * sm_frame_problem runs every stage up to the assembly and copies out A (SM_NEQ x SM_NX, row-major), b, the cost
 * weights of sum cost_i x_i^3 and the bounds (relax_capacity = 1: without the muscles' upper bounds);
 * sm_frame_solution takes a solution x of that problem and writes the frame's outputs like sm_step.
 * capacity_exceeded: 1 when the bounded problem had no solution and x solves the relaxed one. */
SM_API int sm_problem_unknowns(void); /* SM_NX */
/* The output that reports unknown i (SM_OUT_*; -1 outside): the tensions as they are, the contact forces as the force
 * of the distal body on the proximal one (minus the unknowns), the stability coefficients split canonically. */
SM_API int sm_problem_unknown_output(int i);
/* Lippitt & Matsen (1993) dislocation ratio (shear / compression) of stability direction i (0 superior, 45 deg
 * steps toward anterior; docs/force.md), before the stability multiplier. */
SM_API double sm_dislocation_ratio(int direction);
SM_API int sm_problem_equations(void); /* SM_NEQ */
SM_API sm_status sm_frame_problem(const sm_model* m, sm_data* d, const sm_input* in, int relax_capacity, double* A,
                                  double* b, double* cost, double* lo, double* hi);
SM_API sm_status sm_frame_solution(const sm_model* m, sm_data* d, const double* x, int solver_status, int iterations,
                                   int capacity_exceeded, double* out);

/* n frames like sm_run, also copying each frame's geometry into geometry[i] (out and status may be NULL). */
SM_API sm_status sm_run_geometry(const sm_model* m, sm_data* d, int n, const sm_input* in, double* out, int* status,
                                 sm_geometry* geometry);

/* The layout of sm_geometry (for bindings): per field its name, byte offset, element type (0 double, 1 int),
 * shape (d0, d1, d2) and description. */
SM_API int sm_geometry_field_count(void);
SM_API const char* sm_geometry_field_name(int i);
SM_API size_t sm_geometry_field_offset(int i);
SM_API int sm_geometry_field_type(int i);
SM_API int sm_geometry_field_dim(int i, int axis);
SM_API const char* sm_geometry_field_description(int i);
SM_API size_t sm_geometry_size(void);

/* Model geometry per muscle element (i < SM_NMUSCLE) and ligament: the bodies of its two ends (SM_BODY_*) and
 * the muscle's physiological cross-section, m^2 (its capacity is pcsa x specific_tension x strength_scale). */
SM_API const char* sm_muscle_name(int i);
SM_API int sm_muscle_body(const sm_model* m, int i, int end);
SM_API double sm_muscle_pcsa(const sm_model* m, int i);
SM_API const char* sm_ligament_name(int i);
SM_API int sm_ligament_body(const sm_model* m, int i, int end);
SM_API const char* sm_body_name(int body);

/* ---- variable tables (the single source for Python column names and the FMU's variables) -------------- */
SM_API int sm_input_count(void);
SM_API const char* sm_input_name(int i);
SM_API int sm_input_quantity(int i);
SM_API double sm_input_min(int i);
SM_API double sm_input_max(int i);
SM_API const char* sm_input_description(int i);
SM_API int sm_output_count(void);
SM_API const char* sm_output_name(int i);
SM_API int sm_output_quantity(int i);
SM_API const char* sm_output_description(int i);
SM_API const char* sm_version(void);
/* The quantity table (SM_QUANTITY_TABLE; the name is the ID: "ANGLE" for SM_QTY_ANGLE; base: 0 kg, 1 m, 2 s, 3 rad)
 * and the names of the girdle angles (SM_GIRDLE_*) and articulations (SM_ARTICULATION_*). */
SM_API int sm_quantity_count(void);
SM_API const char* sm_quantity_name(int q);
SM_API const char* sm_quantity_unit(int q);
SM_API const char* sm_quantity_table_unit(int q);
SM_API const char* sm_quantity_suffix(int q);
SM_API double sm_quantity_factor(int q);
SM_API const char* sm_quantity_fmi_type(int q);
SM_API int sm_quantity_base_exponent(int q, int base);
SM_API int sm_quantity_integer(int q);
SM_API const char* sm_girdle_name(int i);
SM_API const char* sm_articulation_name(int i);

/* ---- rotation conventions (docs/conventions.md) --------------------------------------------------------
 * R is a row-major 3x3 matrix. */
typedef enum {
    SM_SEQ_YXY = 0, /* ISB humerothoracic: R = Ry(a) Rx(-b) Ry(c), a plane, b elevation, c axial (internal +) */
    SM_SEQ_321 = 1, /* seed eq. 3: global-to-local matrix of yaw psi (z), pitch theta (y), roll phi (x) */
    SM_SEQ_231 = 2  /* seed eq. 4: global-to-local matrix of psi (y), theta (z), phi (x) */
} sm_sequence;
SM_API void sm_angles_to_matrix(int sequence, const double angles[3], double R[9]);
/* Inverse of sm_angles_to_matrix. At the sequence's singularity (YXY: elevation 0 or 180 deg; 321/231: middle
 * angle +-90 deg) the first angle is taken from hint[0] (NULL: 0) and the others carry the rotation, so the
 * result stays finite and continuous along a path that passes through it. */
SM_API void sm_matrix_to_angles(int sequence, const double R[9], const double* hint, double angles[3]);

/* ---- dense solver --------------------------------------------------------------------------------------
 * The optimiser of the muscle force problem (seed 2.4.4), exposed on its own for tests and research:
 *     minimise  sum_i cost_i x_i^3   subject to   A x = b,   lo <= x <= hi
 * A is m x n, row-major, n <= SM_IPM_MAXN, 1 <= m <= SM_IPM_MAXM. cost_i >= 0, and cost_i > 0 only where
 * lo_i >= 0 (so the objective is convex: the muscles, cost 1/PCSA^3). A bound of magnitude >= SM_IPM_INF
 * (or +-HUGE_VAL) is absent; lo_i == hi_i fixes x_i. Variables without cost may make the solution
 * non-unique; the solver then returns a point in the interior of the optimal face.
 * Method, convergence criterion and warm start: docs/solver.md. No allocation, no globals, no printing. */
#define SM_IPM_MAXN 64
#define SM_IPM_MAXM 24
#define SM_IPM_INF  1e20

/* X(ID, name, description) */
// clang-format off
#define SM_IPM_STATUS_TABLE(X)                                                                              \
    X(CONVERGED, "converged", "the three tolerances are met")                                               \
    X(MAX_ITER, "max_iter", "iteration limit: x is the last iterate")                                       \
    X(INFEASIBLE, "infeasible", "certified: no x satisfies A x = b within the bounds (x: the last iterate)") \
    X(NUMERICAL, "numerical", "the Newton systems could not be solved accurately (x: the last good iterate)") \
    X(BAD_INPUT, "bad_input", "sizes, NaN/inf in A, b or cost, lo > hi, a negative cost, a zero row of A")
// clang-format on
#define SM_ENUM_IPM_STATUS_(id, name, desc) SM_IPM_##id,
typedef enum { SM_IPM_STATUS_TABLE(SM_ENUM_IPM_STATUS_) SM_IPM_NSTATUS } sm_ipm_status;
#undef SM_ENUM_IPM_STATUS_

typedef struct {
    int max_iter;      /* default 100 */
    double tol_primal; /* |A x - b|_2 <= tol_primal * max(|b|_2, 1); default 1e-9 */
    double tol_dual;   /* relative stationarity residual; default 1e-9 */
    double tol_gap;    /* complementarity relative to the objective; default 1e-9 */
    int warm_start;    /* 0 cold (default); 1: x holds a starting guess (e.g. the previous frame's solution);
                        * 2: as 1, and also reuse the bound multipliers this workspace kept from its last
                        * converged solve with the same n (as 1 when it has none) */
} sm_ipm_settings;

typedef struct {
    int status; /* sm_ipm_status */
    int iterations;
    double objective;     /* sum cost_i x_i^3 at the returned x */
    double residual;      /* |A x - b|_2 at the returned x, in the units of b */
    double dual_residual; /* relative, as compared with tol_dual */
    double gap;           /* relative, as compared with tol_gap */
    char message[160];    /* one line: what went wrong (empty when converged) */
} sm_ipm_info;

typedef struct sm_ipm_work sm_ipm_work; /* flat, sm_ipm_work_size() bytes, aligned for double, zeroed
                                          * before its first use (calloc or memset) */

SM_API void sm_ipm_default_settings(sm_ipm_settings* settings);
SM_API const char* sm_ipm_status_name(int status); /* SM_IPM_STATUS_TABLE's name; NULL outside */
SM_API int sm_ipm_max_unknowns(void);              /* SM_IPM_MAXN */
SM_API int sm_ipm_max_equations(void);             /* SM_IPM_MAXM */
SM_API size_t sm_ipm_work_size(void);
/* Solves the problem above. x (n) receives the solution, always finite; with settings->warm_start it holds
 * the starting guess on entry. settings may be NULL (defaults). Returns info->status. */
SM_API int sm_ipm_solve(sm_ipm_work* work, const sm_ipm_settings* settings, int n, int m, const double* A,
                        const double* b, const double* cost, const double* lo, const double* hi, double* x,
                        sm_ipm_info* info);

#ifdef __cplusplus
}
#endif
#endif /* SHOULDER_H */
