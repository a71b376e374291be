"""Rotation conventions and posture conversions (docs/conventions.md), over the core's implementation.

Global frame: +x right, +y forward, +z up. Thorax frame (ISB): x forward, y up, z right. Angles in radians.
"""

from __future__ import annotations

import warnings

import numpy as np

from shoulder_fmu import _native as nat

SEQUENCES = {"yxy": nat.SEQ_YXY, "321": nat.SEQ_321, "231": nat.SEQ_231}
#: Columns of the upright thorax frame (ISB x forward, y up, z right) in global axes.
THORAX_TO_GLOBAL = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def angles_to_matrix(sequence: str, angles) -> np.ndarray:
    """Rotation matrix of a sequence: 'yxy' = ISB humerothoracic Ry(plane) Rx(-elevation) Ry(axial);
    '321' and '231' = the seed's eqs. 3 and 4 (global-to-local matrices). ``angles`` (..., 3) -> (..., 3, 3)."""
    a = np.asarray(angles, dtype=float)
    flat = np.ascontiguousarray(a.reshape(-1, 3))
    out = np.empty((len(flat), 9))
    for i in range(len(flat)):
        nat.sm_angles_to_matrix(SEQUENCES[sequence], nat.as_double_ptr(flat[i]), nat.as_double_ptr(out[i]))
    return out.reshape(a.shape[:-1] + (3, 3))


def matrix_to_angles(sequence: str, matrix, hint=None) -> np.ndarray:
    """Inverse of ``angles_to_matrix``. At the singularity (YXY elevation 0 or 180 deg; 321/231 middle angle
    +-90 deg) the first angle is ``hint`` (default 0) and the others carry the rotation, so angles stay finite.
    For a sequence of matrices (n, 3, 3) without a hint, each frame's hint is the previous frame's first angle,
    which keeps a recorded path continuous through the singularity."""
    m = np.asarray(matrix, dtype=float)
    flat = np.ascontiguousarray(m.reshape(-1, 9))
    out = np.empty((len(flat), 3))
    previous = 0.0 if hint is None else float(hint)
    for i in range(len(flat)):
        h = np.array([previous, 0.0, 0.0])
        nat.sm_matrix_to_angles(
            SEQUENCES[sequence], nat.as_double_ptr(flat[i]), nat.as_double_ptr(h), nat.as_double_ptr(out[i])
        )
        if hint is None:
            previous = out[i, 0]
    return out.reshape(m.shape[:-2] + (3,))


def axis_rotation(k: int, a: float) -> np.ndarray:
    """Rotation by angle a (rad) about coordinate axis k (0 x, 1 y, 2 z)."""
    c, s = np.cos(a), np.sin(a)
    i, j = (k + 1) % 3, (k + 2) % 3
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def thorax_matrix(flexion: float, lateral_bend: float, axial_rotation: float) -> np.ndarray:
    """Thorax frame in global axes for the trunk angles of the task table (rad), as the core builds it."""
    return (
        axis_rotation(0, -flexion)
        @ axis_rotation(1, lateral_bend)
        @ axis_rotation(2, axial_rotation)
        @ THORAX_TO_GLOBAL
    )


def humerothoracic_from_vectors(upper_arm, forearm, thorax=None, straight_elbow_axial=0.0):
    """Humerothoracic ISB angles (plane, elevation, axial rotation) and elbow flexion (rad) of a right arm from
    the segment vectors shoulder->elbow and elbow->wrist (global axes) and the thorax frame (default upright).

    The humeral axial rotation comes from the plane of upper arm and forearm; with the elbow straight (within
    1 deg) that plane is undefined and ``straight_elbow_axial`` is used (an assumption the caller states).
    """
    T = THORAX_TO_GLOBAL if thorax is None else np.asarray(thorax, dtype=float)
    a = T.T @ np.asarray(upper_arm, dtype=float)
    f = T.T @ np.asarray(forearm, dtype=float)
    y = -a / np.linalg.norm(a)  # humerus y: elbow -> shoulder
    f = f / np.linalg.norm(f)
    flexion = float(np.arccos(np.clip(np.dot(-y, f), -1.0, 1.0)))
    if flexion > np.radians(1.0):
        x = f + np.cos(flexion) * y  # forearm = sin(flex) x - cos(flex) y
        x /= np.linalg.norm(x)
        R = np.column_stack([x, y, np.cross(x, y)])
        plane, elevation, axial = matrix_to_angles("yxy", R)
        return float(plane), float(elevation), float(axial), flexion
    # straight elbow: the long axis (sin p sin e, -cos e, cos p sin e) gives plane p and elevation e
    elevation = float(np.arccos(np.clip(y[1], -1.0, 1.0)))
    plane = float(np.arctan2(-y[0], -y[2])) if elevation > 1e-9 else 0.0
    return plane, elevation, float(straight_elbow_axial), flexion


def trunk_angles_from_matrix(thorax):
    """Inverse of ``thorax_matrix``: (flexion, lateral bend, axial rotation) in rad of a thorax frame given in
    global axes (columns: ISB x forward, y up, z right); floats for one frame (3, 3), arrays for a stack
    (n, 3, 3). The frame is Rx(-flexion) Ry(bend) Rz(axial) R0."""
    from scipy.spatial.transform import Rotation

    m = np.asarray(thorax, dtype=float) @ THORAX_TO_GLOBAL.T
    minus_flexion, bend, axial = Rotation.from_matrix(m).as_euler("XYZ").T
    if m.ndim == 2:
        return float(-minus_flexion), float(bend), float(axial)
    return -minus_flexion, bend, axial


def trunk_body_angles(trunk) -> np.ndarray:
    """(..., 3) heading, flexion and lateral bend (rad) of the thorax about the body's own axes, from the task's
    trunk angles (..., 3: flexion, lateral bend, axial rotation, rad): the thorax frame as Rz(heading) Ry(bend)
    Rx(-flexion) R0, i.e. the body turned about the vertical, then bent sideways about its forward axis, then
    flexed about its (bent) lateral axis. Gravity does not see the heading; flexion and bend so measured are what
    a turned body does, whatever its heading (the task's own flexion is about the global x axis)."""
    from scipy.spatial.transform import Rotation

    a = np.asarray(trunk, dtype=float)
    flat = a.reshape(-1, 3)
    rotation = Rotation.from_euler("XYZ", np.column_stack([-flat[:, 0], flat[:, 1], flat[:, 2]]))
    with warnings.catch_warnings():  # lying on the side (bend +-90 deg): heading and flexion share an axis
        warnings.simplefilter("ignore", UserWarning)
        heading, bend, minus_flexion = rotation.as_euler("ZYX").T
    return np.column_stack([heading, -minus_flexion, bend]).reshape(a.shape)


def posture_frames(trunk, humerothoracic, elbow_flexion=0.0, forearm_pronation=0.0, wrist=(0.0, 0.0)) -> dict:
    """Segment frames in global axes (columns ISB x, y, z) of a right arm for the task's posture angles (rad):
    ``trunk`` (flexion, lateral bend, axial rotation), ``humerothoracic`` (plane, elevation, axial rotation),
    ``wrist`` (flexion, deviation). The chain of docs/conventions.md, as the core composes it."""
    thorax = thorax_matrix(*trunk)
    humerus = thorax @ angles_to_matrix("yxy", humerothoracic)
    forearm = humerus @ axis_rotation(2, elbow_flexion) @ axis_rotation(1, forearm_pronation + 0.5 * np.pi)
    hand = forearm @ axis_rotation(2, wrist[0]) @ axis_rotation(0, wrist[1])
    return {"thorax": thorax, "humerus": humerus, "forearm": forearm, "hand": hand}


def pronation_from_frames(humerus, elbow_flexion: float, forearm) -> float:
    """Forearm pronation (rad, 0 = mid-position) of a forearm frame relative to the humerus frame after the elbow
    flexion: the angle about the forearm's long axis, carrying angle ignored."""
    rel = (np.asarray(humerus) @ axis_rotation(2, elbow_flexion)).T @ np.asarray(forearm)  # ~ Ry(pronation + 90)
    return float(np.arctan2(rel[0, 2], rel[0, 0]) - 0.5 * np.pi)


def wrist_from_hand_vector(forearm, hand_vector) -> tuple[float, float]:
    """Wrist flexion and deviation (rad) that point the hand (wrist -> grip, global axes) along ``hand_vector``
    from the forearm frame: the hand's -y axis is Rz(flexion) Rx(deviation) (0, -1, 0) in forearm axes."""
    h = np.asarray(forearm, dtype=float).T @ np.asarray(hand_vector, dtype=float)
    h = h / np.linalg.norm(h)
    return float(np.arctan2(h[0], -h[1])), float(np.arcsin(np.clip(-h[2], -1.0, 1.0)))


def wrist_from_frames(forearm, hand) -> tuple[float, float]:
    """Wrist flexion and deviation (rad) of a hand frame relative to the forearm frame, R = Rz(flexion) Rx(deviation)."""
    rel = np.asarray(forearm, dtype=float).T @ np.asarray(hand, dtype=float)
    return float(np.arctan2(rel[1, 0], rel[0, 0])), float(np.arctan2(rel[2, 1], rel[2, 2]))
