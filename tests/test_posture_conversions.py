"""The posture conversions the adapters use (shoulder_fmu.kinematics): segment frames from task angles agree
with the native core's joint centres, and every inverse recovers the angles it inverts."""

import numpy as np
import pytest
from support import make_task

import shoulder_fmu as sf
from shoulder_fmu import kinematics as kin
from shoulder_fmu.posture import joint_locations_from_task

RNG = np.random.default_rng(3)
N = 20
ANGLES = dict(
    trunk_flexion_deg=RNG.uniform(-20, 60, N),
    trunk_lateral_bend_deg=RNG.uniform(-30, 30, N),
    trunk_axial_rotation_deg=RNG.uniform(-45, 45, N),
    shoulder_plane_of_elevation_deg=RNG.uniform(-90, 150, N),
    shoulder_elevation_deg=RNG.uniform(5, 150, N),
    shoulder_axial_rotation_deg=RNG.uniform(-80, 80, N),
    elbow_flexion_deg=RNG.uniform(5, 140, N),
    forearm_pronation_deg=RNG.uniform(-80, 80, N),
    wrist_flexion_deg=RNG.uniform(-60, 60, N),
    wrist_deviation_deg=RNG.uniform(-30, 30, N),
)


def frames_of(row):
    r = {k: np.radians(v) for k, v in row.items()}
    return kin.posture_frames(
        (r["trunk_flexion_deg"], r["trunk_lateral_bend_deg"], r["trunk_axial_rotation_deg"]),
        (r["shoulder_plane_of_elevation_deg"], r["shoulder_elevation_deg"], r["shoulder_axial_rotation_deg"]),
        r["elbow_flexion_deg"],
        r["forearm_pronation_deg"],
        (r["wrist_flexion_deg"], r["wrist_deviation_deg"]),
    )


def unit(v):
    return v / np.linalg.norm(v)


@pytest.mark.parametrize("side", ["right", "left"])
def test_segment_frames_point_along_the_cores_segments(side):
    task = make_task(N, **ANGLES)
    joints = joint_locations_from_task(task.assign(side=side), sf.Subject.percentile("50M"), side)
    mirror = np.array([-1.0, 1, 1]) if side == "left" else np.ones(3)
    for i in range(N):
        row = {k: v[i] for k, v in ANGLES.items()}
        if side == "left":  # the core poses the mirrored right arm with mirrored trunk bend and rotation
            row["trunk_lateral_bend_deg"] *= -1
            row["trunk_axial_rotation_deg"] *= -1
        f = frames_of(row)
        for segment, (a, b) in {
            "humerus": ("gh", "elbow"),
            "forearm": ("elbow", "wrist"),
            "hand": ("wrist", "grip"),
        }.items():
            np.testing.assert_allclose(-f[segment][:, 1], unit((joints[b][i] - joints[a][i]) * mirror), atol=1e-12)


def test_inverses_recover_the_angles():
    for i in range(N):
        row = {k: v[i] for k, v in ANGLES.items()}
        f = frames_of(row)
        trunk = np.degrees(kin.trunk_angles_from_matrix(f["thorax"]))
        np.testing.assert_allclose(
            trunk, [row["trunk_flexion_deg"], row["trunk_lateral_bend_deg"], row["trunk_axial_rotation_deg"]], atol=1e-9
        )
        elbow = np.radians(row["elbow_flexion_deg"])
        assert np.degrees(kin.pronation_from_frames(f["humerus"], elbow, f["forearm"])) == pytest.approx(
            row["forearm_pronation_deg"], abs=1e-9
        )
        expected_wrist = [row["wrist_flexion_deg"], row["wrist_deviation_deg"]]
        np.testing.assert_allclose(
            np.degrees(kin.wrist_from_frames(f["forearm"], f["hand"])), expected_wrist, atol=1e-9
        )
        np.testing.assert_allclose(
            np.degrees(kin.wrist_from_hand_vector(f["forearm"], -f["hand"][:, 1])), expected_wrist, atol=1e-9
        )
        plane, elevation, axial, flexion = kin.humerothoracic_from_vectors(
            -f["humerus"][:, 1], -f["forearm"][:, 1], f["thorax"]
        )
        np.testing.assert_allclose(
            np.degrees([plane, elevation, axial, flexion]),
            [
                row["shoulder_plane_of_elevation_deg"],
                row["shoulder_elevation_deg"],
                row["shoulder_axial_rotation_deg"],
                row["elbow_flexion_deg"],
            ],
            atol=1e-8,
        )
