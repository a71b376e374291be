"""3DSSPP segment angles (SPEC 6.1) <-> the model's posture.

A segment's V is the elevation of its vector above the horizontal plane (-90 = pointing down); H is the azimuth
of the horizontal projection from the lateral direction (+x for the right side, -x for the left) toward forward.
Upper arm: shoulder -> elbow, forearm: elbow -> wrist, hand: wrist -> hand. From these vectors the humerothoracic
angles follow (shoulder_fmu.kinematics); the humeral axial rotation comes from the plane of upper arm and forearm,
which a straight elbow leaves undefined (then it is 0, a stated assumption).

Our reading of the trunk and hand angles (3DSSPP documents them only in its GUI): trunk flexion is the trunk's
elevation, 90 = upright, so the task's trunk_flexion_deg = 90 - it; trunk axial rotation and lateral bend are
relative to the pelvis, whose axial rotation and lateral tilt are added to them; their signs are taken as the
task's (axial rotation: chest turning left positive; lateral bend: toward the right positive); the hand rotation is
the forearm pronation (0 = mid-position, pronation positive).
"""

from __future__ import annotations

import numpy as np

from shoulder_fmu.errors import InputError
from shoulder_fmu.kinematics import humerothoracic_from_vectors, posture_frames, thorax_matrix, wrist_from_hand_vector

#: JOA argument names in file order (SPEC 6.1): 15 per side, left first, then neck, trunk, pelvis.
SIDE_SEGMENT_ANGLES = (
    "hand H",
    "hand V",
    "hand rotation",
    "forearm H",
    "forearm V",
    "upper arm H",
    "upper arm V",
    "clavicle H",
    "clavicle V",
    "upper leg H",
    "upper leg V",
    "lower leg H",
    "lower leg V",
    "foot H",
    "foot V",
)
JOA_NAMES = (
    tuple(f"left {n}" for n in SIDE_SEGMENT_ANGLES)
    + tuple(f"right {n}" for n in SIDE_SEGMENT_ANGLES)
    + (
        "head flexion",
        "upper neck flexion",
        "upper neck rotation",
        "upper neck lateral bend",
        "lower neck flexion",
        "lower neck rotation",
        "lower neck lateral bend",
        "trunk flexion",
        "trunk axial rotation",
        "trunk lateral bend",
        "pelvis axial rotation",
        "pelvis lateral tilt",
    )
)
STATIC_NOTE = "3DSSPP frames are static postures, 1 s apart in time_s: analyse them with --static"
#: How the thorax follows from a trunk angle alone (SPEC 6.2): 3DSSPP's own body-relative angles take the thorax
#: along the torso line L5/S1 -> C7/T1, which its pelvis and lumbar model place; the input trunk angle is the
#: hip centre -> C7/T1 line's, and in a real export the torso line was 6.1 deg more flexed (48.1 against 42.0 deg).
TRUNK_ANGLE_NOTE = (
    "the thorax is taken along the trunk angle (flexion = 90 - trunk): 3DSSPP's own shoulder angles "
    "use its torso line L5/S1 -> C7/T1, which its pelvis model places and which was 6.1 deg more "
    "flexed at a trunk angle of 48 in a real export; with joint locations (an export's jnt loc, a "
    "LOC record) the torso line is used"
)
STRAIGHT_ELBOW_NOTE = (
    "the elbow is straight in some frames, so the humeral axial rotation is not defined by the "
    "segment angles: it is set to 0 there"
)


def _mirror(side: str) -> np.ndarray:
    return np.array([-1.0, 1.0, 1.0]) if side == "left" else np.ones(3)


def segment_vector(h_deg: float, v_deg: float, side: str = "right") -> np.ndarray:
    """Unit vector (global axes) of a segment from its 3DSSPP H and V angles (degrees)."""
    h, v = np.radians(h_deg), np.radians(v_deg)
    return np.array([np.cos(v) * np.cos(h), np.cos(v) * np.sin(h), np.sin(v)]) * _mirror(side)


def segment_angles(vector, side: str = "right") -> tuple[float, float]:
    """3DSSPP (H, V) in degrees of a segment vector (global axes); a vertical segment gets H = 90."""
    u = np.asarray(vector, dtype=float) * _mirror(side)
    u = u / np.linalg.norm(u)
    v = np.degrees(np.arcsin(np.clip(u[2], -1.0, 1.0)))
    horizontal = np.hypot(u[0], u[1])
    h = np.degrees(np.arctan2(u[1], u[0])) if horizontal > 1e-9 else 90.0
    return float(h), float(v)


def trunk_from_3dsspp(flexion, axial_rotation, lateral_bend, pelvis_rotation=0.0, pelvis_tilt=0.0) -> dict:
    """Task trunk columns (degrees) from 3DSSPP's trunk and pelvis angles (module docstring)."""
    return {
        "trunk_flexion_deg": 90.0 - flexion,
        "trunk_axial_rotation_deg": axial_rotation + pelvis_rotation,
        "trunk_lateral_bend_deg": lateral_bend + pelvis_tilt,
    }


def posture_from_vectors(
    upper_arm, forearm, hand, hand_rotation_deg: float, trunk: dict, side: str
) -> tuple[dict, bool]:
    """Task posture columns (degrees) from the global segment vectors of one arm, the 3DSSPP hand rotation and
    the task's trunk columns. Returns (columns, elbow_was_straight)."""
    flexion, bend, axial = (
        np.radians(trunk[k]) for k in ("trunk_flexion_deg", "trunk_lateral_bend_deg", "trunk_axial_rotation_deg")
    )
    # the model computes a left arm as the mirrored right arm, with mirrored trunk bend and rotation
    m = _mirror(side)
    if side == "left":
        bend, axial = -bend, -axial
    thorax = thorax_matrix(flexion, bend, axial)
    plane, elevation, rotation, elbow = humerothoracic_from_vectors(
        np.asarray(upper_arm) * m, np.asarray(forearm) * m, thorax
    )
    pronation = np.radians(hand_rotation_deg)
    frames = posture_frames((flexion, bend, axial), (plane, elevation, rotation), elbow, pronation)
    wrist_flexion, deviation = wrist_from_hand_vector(frames["forearm"], np.asarray(hand) * m)
    columns = dict(trunk)
    columns.update(
        shoulder_plane_of_elevation_deg=np.degrees(plane),
        shoulder_elevation_deg=np.degrees(elevation),
        shoulder_axial_rotation_deg=np.degrees(rotation),
        elbow_flexion_deg=np.degrees(elbow),
        forearm_pronation_deg=hand_rotation_deg,
        wrist_flexion_deg=np.degrees(wrist_flexion),
        wrist_deviation_deg=np.degrees(deviation),
    )
    return columns, bool(elbow <= np.radians(1.0))


def posture_from_segment_angles(angles: dict, trunk: dict, side: str) -> tuple[dict, bool]:
    """Task posture columns from one side's 3DSSPP segment angles, a dict with keys like 'upper arm H'."""
    vectors = [segment_vector(angles[f"{s} H"], angles[f"{s} V"], side) for s in ("upper arm", "forearm", "hand")]
    return posture_from_vectors(*vectors, angles["hand rotation"], trunk, side)


#: The joint locations of an export's `jnt loc` section, in order (SPEC 6.2); our batch reader takes a LOC
#: record's first 32 landmarks in the same order (the SPEC gives LOC's count, 39, not its order: an assumption).
SIDE_JOINTS = (
    "hand",
    "wrist",
    "elbow",
    "shoulder",
    "hip",
    "IT",
    "knee",
    "ankle",
    "heel",
    "foot centre",
    "ball of foot",
)
JOINT_LOCATION_NAMES = (
    tuple(f"right {j}" for j in SIDE_JOINTS)
    + tuple(f"left {j}" for j in SIDE_JOINTS)
    + (
        "tragion",
        "nasion",
        "C3/C4",
        "C7/T1",
        "SC joint",
        "L5/S1",
        "hip centre",
        "IT centre",
        "ankle centre",
        "ball-of-foot centre",
    )
)


def _direction(points: dict, start: str, end: str, across: tuple[np.ndarray, str] | None = None) -> np.ndarray:
    """Unit vector from landmark ``start`` to ``end``, made perpendicular to ``across`` = (unit vector, its name)
    if given; an InputError naming the landmarks when they coincide or lie along ``across``."""
    v = np.asarray(points[end], dtype=float) - np.asarray(points[start], dtype=float)
    if across is not None:
        v = v - np.dot(v, across[0]) * across[0]
    scale = max(np.linalg.norm(points[end]), np.linalg.norm(points[start]), 1.0)
    if not np.linalg.norm(v) > 1e-6 * scale:
        how = f"lie along the {across[1]}" if across is not None else "coincide"
        raise InputError(f"the joint locations {start} and {end} {how}: expected distinct landmarks of a body")
    return v / np.linalg.norm(v)


def trunk_from_joint_locations(points: dict) -> dict:
    """Task trunk columns (degrees) from joint locations: thorax y along the torso line L5/S1 -> C7/T1, z toward
    the right shoulder (orthogonalised), x = y x z (forward). InputError when landmarks coincide."""
    from shoulder_fmu.kinematics import trunk_angles_from_matrix

    y = _direction(points, "L5/S1", "C7/T1")
    z = _direction(points, "left shoulder", "right shoulder", across=(y, "torso line L5/S1 -> C7/T1"))
    flexion, bend, axial = trunk_angles_from_matrix(np.column_stack([np.cross(y, z), y, z]))
    return {
        "trunk_flexion_deg": np.degrees(flexion),
        "trunk_lateral_bend_deg": np.degrees(bend),
        "trunk_axial_rotation_deg": np.degrees(axial),
    }


def arm_vectors_from_joint_locations(points: dict, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Upper arm, forearm and hand directions (global) of one side from joint locations; InputError when two
    successive joints coincide."""
    chain = [f"{side} {j}" for j in ("shoulder", "elbow", "wrist", "hand")]
    return tuple(_direction(points, a, b) for a, b in zip(chain, chain[1:]))
