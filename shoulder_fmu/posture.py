"""Posture prediction for a hand location (what 3DSSPP's posture prediction supplies in the seed's load-holding
study, 2.5.1): trunk upright, wrist straight, forearm mid-position, and the arm as a two-link chain from the GH
centre to the grip centre. Of the circle of possible elbow positions the rule takes the lowest one that is not
medial of the shoulder (the upper arm stays beside the trunk instead of passing into it): the elbow hangs as low
as the hand allows, the choice of a standing worker holding a load (an assumption; docs/studies.md).

Also the other way: the joint locations of a task's postures, which the adapters write (3DSSPP, BVH)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from shoulder_fmu import _native as nat
from shoulder_fmu.errors import InputError
from shoulder_fmu.kinematics import humerothoracic_from_vectors, thorax_matrix
from shoulder_fmu.model import Options, ShoulderModel
from shoulder_fmu.subject import Subject
from shoulder_fmu.task import INPUT_COLUMNS, posture_and_load

_GH = [i for i, r in enumerate(nat.OUTPUTS) if r["name"] == "gh_position_x"][0]
_GRIP = [i for i, r in enumerate(nat.OUTPUTS) if r["name"] == "grip_position_x"][0]


def _posture_row(plane, elevation, axial, elbow) -> dict:
    row = dict.fromkeys(INPUT_COLUMNS, 0.0)
    row.update(
        shoulder_plane_of_elevation_deg=np.degrees(plane),
        shoulder_elevation_deg=np.degrees(elevation),
        shoulder_axial_rotation_deg=np.degrees(axial),
        elbow_flexion_deg=np.degrees(elbow),
    )
    return row


def _forward(model: ShoulderModel, row: dict) -> tuple[np.ndarray, np.ndarray]:
    factors = np.array([r["factor"] for r in nat.INPUTS])
    x = np.zeros((1, nat.NINPUT_DOUBLES))
    x[0, : nat.NIN] = np.array([row[c] for c in INPUT_COLUMNS]) / factors
    out, status = model.run(x)
    if status[0] >= nat.DISCARD:
        raise InputError(model.frame_message(x[0]), field="posture")
    return out[0, _GH : _GH + 3], out[0, _GRIP : _GRIP + 3]


def _elbow_on_circle(gh: np.ndarray, u: np.ndarray, along: float, radius: float) -> np.ndarray:
    """The elbow of the rule: on the circle of centre ``gh + along * u`` and ``radius`` perpendicular to ``u``
    (right arm, upright trunk, global axes), the lowest point with x >= the GH centre's x (not medial of the
    shoulder); if every point is medial, the most lateral one."""
    centre = gh + along * u
    down = np.array([0.0, 0.0, -1.0]) + u * u[2]  # toward -z, perpendicular to u: the lowest point, phi = 0
    if np.linalg.norm(down) < 1e-9:  # u vertical: every point of the circle is equally low
        down = np.array([1.0, 0.0, 0.0]) - u * u[0]
    a = down / np.linalg.norm(down)
    b = np.cross(u, a)
    # height: centre_z + radius * a_z * cos(phi) (b_z = 0), lowest at phi = 0 and rising with |phi|; lateral
    # clearance: (centre_x - gh_x) + A cos(phi) + B sin(phi)
    A, B, C = radius * a[0], radius * b[0], gh[0] - centre[0]
    if A - C >= 0.0:
        phi = 0.0
    else:
        R, phase = float(np.hypot(A, B)), float(np.arctan2(B, A))
        if R < 1e-12 or C > R:
            phi = phase  # no point clears the shoulder: the most lateral one
        else:
            half = float(np.arccos(np.clip(C / R, -1.0, 1.0)))
            phi = min(
                ((phase + k * half + np.pi) % (2 * np.pi) - np.pi for k in (1, -1)), key=abs
            )  # nearest the lowest
    return centre + radius * (np.cos(phi) * a + np.sin(phi) * b)


def reach_posture(subject: Subject, grip_global_m, side: str = "right", tolerance_m: float = 1e-4) -> dict:
    """Task-table posture columns (degrees) that put the grip centre at ``grip_global_m`` (global, m).

    Raises InputError when the point is out of the arm's reach.
    """
    target = np.asarray(grip_global_m, dtype=float)
    model = ShoulderModel(subject, Options(side=side, dynamics=False))
    seg = model.segments()
    upper = float(seg.loc["upper_arm", "length_m"])
    lower = float(seg.loc["forearm", "length_m"] + seg.loc["hand", "length_m"])
    # the model computes a right arm; a left-side target is mirrored into it
    mirror = np.array([-1.0, 1.0, 1.0]) if side == "left" else np.ones(3)
    row = _posture_row(0.0, 0.0, 0.0, np.radians(90.0))
    for _ in range(50):
        gh, grip = (v * mirror for v in _forward(model, row))
        if np.linalg.norm(grip - target * mirror) < tolerance_m:
            return row
        to_target = target * mirror - gh
        d = float(np.linalg.norm(to_target))
        if not (abs(upper - lower) < d < upper + lower):
            raise InputError(
                f"the grip point {target.round(3).tolist()} m is {d:.3f} m from the shoulder, outside the "
                f"arm's reach {abs(upper - lower):.3f}-{upper + lower:.3f} m",
                field="hand position",
            )
        u = to_target / d
        cos_shoulder = (upper**2 + d**2 - lower**2) / (2 * upper * d)
        elbow_flexion = np.pi - np.arccos((upper**2 + lower**2 - d**2) / (2 * upper * lower))
        elbow = _elbow_on_circle(gh, u, upper * cos_shoulder, upper * np.sqrt(1 - cos_shoulder**2))
        plane, elevation, axial, _ = humerothoracic_from_vectors(
            elbow - gh, target * mirror - elbow, thorax_matrix(0, 0, 0)
        )
        row = _posture_row(plane, elevation, axial, elbow_flexion)
    raise InputError("posture prediction did not converge", field="hand position")


def load_holding_task(
    subject: Subject, loads_N=(0, 20, 40, 60, 80, 100), grip_global_m=(0.20, 0.235, 1.10)
) -> pd.DataFrame:
    """The seed's load-holding task (2.5.1, SPEC 7.1): the hand 23.5 cm forward, 110 cm up and 20 cm right of
    the point between the feet, holding a downward load of 0 to 100 N; one static frame per load."""
    posture = reach_posture(subject, grip_global_m)
    rows = [{"time_s": float(i), **posture, "hand_force_z_N": -float(load)} for i, load in enumerate(loads_N)]
    return pd.DataFrame(rows)


def joint_locations_from_task(task: pd.DataFrame, subject: Subject, side: str) -> dict[str, np.ndarray]:
    """Global (n, 3) positions in m of the shoulder (GH), elbow, wrist and grip centre for every frame of a
    validated task, from the native core's forward kinematics."""
    model = ShoulderModel(subject, Options(side=side, dynamics=False))
    inputs = np.zeros((len(task), nat.NINPUT_DOUBLES))
    inputs[:, : nat.NIN] = posture_and_load(task)
    out, _ = model.run(inputs)
    names = [r["name"] for r in nat.OUTPUTS]
    return {
        joint: out[:, names.index(f"{joint}_position_x") : names.index(f"{joint}_position_x") + 3]
        for joint in ("gh", "elbow", "wrist", "grip")
    }
