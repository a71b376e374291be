"""BVH skeletons of the common families, written by tests/fixtures/bvh/make_bvh.py from the families' joint names
and rest poses (T-pose, A-pose, arms 6.8 deg off vertical; Y up and Z up; with and without prefixes) and posed
from known task angles with scipy alone: read out of the box, both arms, they give those angles back."""

import numpy as np
import pandas as pd
import pytest
from support import REPO

import shoulder_fmu as sf
from shoulder_fmu.adapters.jack import load_mapping, read_bvh_task

FIXTURES = REPO / "tests" / "fixtures" / "bvh"
ANGLES = [
    "trunk_flexion_deg",
    "trunk_lateral_bend_deg",
    "trunk_axial_rotation_deg",
    "shoulder_plane_of_elevation_deg",
    "shoulder_elevation_deg",
    "shoulder_axial_rotation_deg",
    "elbow_flexion_deg",
    "forearm_pronation_deg",
    "wrist_flexion_deg",
    "wrist_deviation_deg",
]
FAMILY = {
    "xsens_mvn_tpose_zup": ("Xsens MVN", "T8", "+Z up, -X forward", 90.0),
    "rokoko_tpose_yup": ("Rokoko", "Spine4", "+Y up, +Z forward", 90.0),
    "mocap_bank_arms_down_yup": ("CMU / mocap bank", "Chest4", "+Y up, +Z forward", 6.8),
    "cmu_apose_yup": ("CMU (LowerBack", "Spine1", "+Y up, +Z forward", 45.0),
    "mixamo_prefixed_tpose_turning": (
        "HumanIK / MotionBuilder / Mixamo, prefix 'mixamorig:'",
        "mixamorig:Spine2",
        "+Y up, +Z forward",
        90.0,
    ),
    "humanik_character1_apose_zup": (
        "HumanIK / MotionBuilder / Mixamo, prefix 'Character1_'",
        "Character1_Spine2",
        "+Z up, +Y forward",
        40.0,
    ),
}


def angle_error(a, b) -> np.ndarray:
    """Largest difference per column, angles compared on the circle."""
    return np.abs((np.asarray(a) - np.asarray(b) + 180.0) % 360.0 - 180.0).max(axis=0)


def expected(name: str, side: str) -> pd.DataFrame:
    truth = pd.read_csv(FIXTURES / f"{name}.truth.csv")
    columns = [("left_" + c if side == "left" and c not in ANGLES[:3] else c) for c in ANGLES]
    return truth[columns].set_axis(ANGLES, axis=1)


@pytest.mark.parametrize("side", ["right", "left"])
@pytest.mark.parametrize("name", FAMILY)
def test_each_family_reads_out_of_the_box(name, side):
    read = read_bvh_task(FIXTURES / f"{name}.bvh", side=side)
    family, thorax, axes, rest_elevation = FAMILY[name]
    assert read.notes[0].startswith(f"BVH skeleton family {family}") and f"thorax {thorax}" in read.notes[0]
    assert read.notes[1] == f"world axes from the rest skeleton: {axes}"
    assert f"upper arm at {rest_elevation:.1f} deg elevation" in read.notes[2]
    assert (read.task.side == side).all()
    error = angle_error(read.task[ANGLES], expected(name, side))
    assert error.max() < 1e-4, dict(zip(ANGLES, error))


def test_the_rest_pose_comes_from_the_offsets():
    """Issue 13: the mapping assumed the rest upper arm hangs straight down; a skeleton whose rest arm is 6.8 deg off
    vertical then gave about 6 deg of elevation error. Told the old assumption, the same file shows that error."""
    name = "mocap_bank_arms_down_yup"
    good = read_bvh_task(FIXTURES / f"{name}.bvh")
    elevation = ["shoulder_elevation_deg"]
    assert angle_error(good.task[elevation], expected(name, "right")[elevation]) < 1e-4
    mapping = FIXTURES.parent / "_hanging_rest.toml"
    mapping.write_text("[bvh.rest_posture]\nshoulder_elevation_deg = 0.0\n")
    try:
        hanging = read_bvh_task(FIXTURES / f"{name}.bvh", load_mapping(mapping))
    finally:
        mapping.unlink()
    error = np.abs(hanging.task.shoulder_elevation_deg - expected(name, "right").shoulder_elevation_deg)
    assert 1.0 < error.max() < 6.9 and "rest posture from" in hanging.notes[2]


def test_a_turning_character_is_read_and_analysed():
    """Issue 13: the Mixamo take turned 182 deg and its trunk axial rotation (93.8 deg) was outside [-90, 90]."""
    read = read_bvh_task(FIXTURES / "mixamo_prefixed_tpose_turning.bvh")
    body = sf.kinematics.trunk_body_angles(np.radians(read.task[ANGLES[:3]].to_numpy()))
    heading = np.degrees(np.unwrap(body[:, 0]))
    assert 170 < heading[-1] - heading[0] < 195  # the take turns the body 182 deg (its thorax leans a little too)
    assert np.abs(read.task.trunk_axial_rotation_deg).max() > 150
    result = sf.analyze(
        read.task.assign(hand_force_z_N=-20.0), sf.Subject.percentile("50F"), sf.Options(dynamics=False)
    )
    assert (result.frame_status <= 1).all() and (result.equilibrium_residual_N < 1e-6).all()


def test_a_mapping_still_names_the_joints(tmp_path):
    mapping = tmp_path / "joints.toml"
    mapping.write_text('[bvh]\nthorax = ["mixamorig:Spine1"]\n')
    read = read_bvh_task(FIXTURES / "mixamo_prefixed_tpose_turning.bvh", load_mapping(mapping))
    assert "thorax mixamorig:Spine1" in read.notes[0]
    # Spine1 is not the thorax the fixture was posed with (Spine2 moves against it): the trunk differs
    assert angle_error(read.task[ANGLES[:3]], expected("mixamo_prefixed_tpose_turning", "right")[ANGLES[:3]]).max() > 1


def test_an_unknown_skeleton_names_what_it_has(tmp_path):
    text = (FIXTURES / "rokoko_tpose_yup.bvh").read_text()
    text = text.replace("RightArm", "RArmUpper").replace("LeftArm", "LArmUpper")
    (tmp_path / "odd.bvh").write_text(text)
    with pytest.raises(
        sf.InputError,
        match=r"field bvh.right_upper_arm: no joint for the right upper arm \(the "
        r"skeleton looks like Rokoko; the file has Hips, Spine1, .*RArmUpper.*\): "
        r"name it in the \[bvh\] section of a --mapping file",
    ):
        read_bvh_task(tmp_path / "odd.bvh")
