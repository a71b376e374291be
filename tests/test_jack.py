"""Jack / Process Simulate: the joint-angle table through the (default and edited) joint mapping, BVH read back
from what was written, the written skeleton moving as the model does (forward kinematics against the core's
joint centres), per-joint channel orders, and malformed files and mappings."""

import numpy as np
import pandas as pd
import pytest
from support import make_task

import shoulder_fmu as sf
from shoulder_fmu.adapters.jack import (
    DEFAULT_MAPPING,
    load_mapping,
    read_bvh,
    read_bvh_task,
    read_process_simulate,
    write_bvh_task,
)
from shoulder_fmu.adapters.jack.bvh import WRITER_AXES
from shoulder_fmu.formats import detect_format, read_task_any
from shoulder_fmu.posture import joint_locations_from_task

SUBJECT = sf.Subject.percentile("50F")


def random_task(n=6, seed=5, side="right"):
    rng = np.random.default_rng(seed)
    return make_task(
        n,
        dt=0.04,
        trunk_flexion_deg=rng.uniform(-10, 40, n),
        trunk_lateral_bend_deg=rng.uniform(-15, 15, n),
        trunk_axial_rotation_deg=rng.uniform(-30, 30, n),
        shoulder_plane_of_elevation_deg=rng.uniform(-20, 120, n),
        shoulder_elevation_deg=rng.uniform(15, 120, n),
        shoulder_axial_rotation_deg=rng.uniform(-60, 60, n),
        elbow_flexion_deg=rng.uniform(20, 130, n),
        forearm_pronation_deg=rng.uniform(-60, 60, n),
        wrist_flexion_deg=rng.uniform(-40, 40, n),
        wrist_deviation_deg=rng.uniform(-20, 20, n),
    ).assign(side=side)


def process_simulate_csv(path, task, columns):
    """A joint-angle table as the Process Simulate script writes it: radians, <joint>_<dof>_rad."""
    table = pd.DataFrame({"time_s": task.time_s})
    for column, value in columns.items():
        table[f"{column}_rad"] = np.radians(value)
    path.write_text("# shoulder-fmu Process Simulate joint angles\n" + table.to_csv(index=False))


def test_process_simulate_table_through_the_default_mapping(tmp_path):
    task = random_task()
    # the default mapping (default_mapping.toml): trunk rx/rz/ry, shoulder couple rz/rx/ry, elbow rx, wrist ry/rx/rz
    columns = {
        "spine_couple_rx": task.trunk_flexion_deg,
        "spine_couple_rz": -task.trunk_lateral_bend_deg,
        "spine_couple_ry": task.trunk_axial_rotation_deg,
        "right_shoulder_couple_rz": task.shoulder_plane_of_elevation_deg,
        "right_shoulder_couple_rx": task.shoulder_elevation_deg,
        "right_shoulder_couple_ry": task.shoulder_axial_rotation_deg,
        "right_elbow_rx": task.elbow_flexion_deg,
        "right_wrist_ry": task.forearm_pronation_deg,
        "right_wrist_rx": task.wrist_flexion_deg,
        "right_wrist_rz": task.wrist_deviation_deg,
    }
    process_simulate_csv(tmp_path / "ps.csv", task, columns)
    assert detect_format(tmp_path / "ps.csv") == "process-simulate"
    read = read_task_any(tmp_path / "ps.csv")
    pd.testing.assert_frame_equal(read.task, task, atol=1e-9, check_exact=False)
    assert any(str(DEFAULT_MAPPING) in n for n in read.notes)


def test_an_edited_mapping_applies_signs_offsets_and_sums(tmp_path):
    mapping = tmp_path / "mine.toml"
    mapping.write_text("""
[angles.left]
shoulder_plane_of_elevation_deg = { sources = { l_sh_z = -1.0 }, offset_deg = 90.0 }
shoulder_elevation_deg = { sources = { l_sh_x = 1.0, l_clav_x = 0.5 } }
elbow_flexion_deg = { sources = { l_elb = -1.0 }, offset_deg = 180 }
""")
    table = tmp_path / "ps.csv"
    table.write_text(
        "time_s,l_sh_z_rad,l_sh_x_rad,l_clav_x_rad,l_elb_rad,hand_force_z_N\n"
        f"0,{np.radians(30)},{np.radians(40)},{np.radians(10)},{np.radians(100)},-20\n"
    )
    read = read_task_any(table, side="left", mapping=mapping)
    row = read.task.iloc[0]
    assert row.shoulder_plane_of_elevation_deg == pytest.approx(60)
    assert row.shoulder_elevation_deg == pytest.approx(45)
    assert row.elbow_flexion_deg == pytest.approx(80)
    assert row.hand_force_z_N == -20 and row.side == "left" and row.trunk_flexion_deg == 0


@pytest.mark.parametrize(
    "text, expected",
    [
        ("[angles.right]\nknee_deg = { sources = { a = 1 } }\n", "field angles.right.knee_deg: unknown model input"),
        ("[angles.right]\nelbow_flexion_deg = 3\n", "field angles.right.elbow_flexion_deg: expected { sources"),
        ("[angles.right]\nelbow_flexion_deg = { sources = { a = 'x' } }\n", "signs and offset_deg must be numbers"),
        ("[bvh]\nup = 'Q'\n", "field bvh.up: 'Q': expected one of"),
        ("[bvh]\nup = '+Y'\nforward = '-Y'\n", "must be different axes"),
        ("[bvh.rest_posture]\nshoulder_elevation_deg = 'high'\n", "field bvh.rest_posture.shoulder_elevation_deg"),
        ("this is = = not toml", "not a valid TOML mapping file"),
    ],
)
def test_malformed_mappings(tmp_path, text, expected):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(sf.InputError, match=expected) as err:
        load_mapping(path)
    assert str(err.value).startswith(str(path))


def test_missing_columns_for_the_mapping(tmp_path):
    path = tmp_path / "ps.csv"
    path.write_text("time_s,right_elbow_rx_rad\n0,1\n")
    with pytest.raises(sf.InputError, match=r"needs column\(s\) right_shoulder_couple_rx, .* for the right arm"):
        read_process_simulate(path)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("time_s,right_elbow_rx_rad\n", "line 1: no rows after the header"),
        ("right_elbow_rx_rad\n1\n", "line 1: no time_s column"),
        ("time_s,right_elbow_rx_rad\n0,1\n0.1\n", "line 3: 1 values, expected 2"),
        ("time_s,right_elbow_rx_rad\n0,x\n", "line 2, field right_elbow_rx_rad: 'x' is not a number"),
    ],
)
def test_malformed_joint_angle_tables(tmp_path, text, expected):
    path = tmp_path / "ps.csv"
    path.write_text(text)
    with pytest.raises(sf.InputError, match=expected):
        read_process_simulate(path)


@pytest.mark.parametrize("side", ["right", "left"])
def test_bvh_reads_back_what_was_written(tmp_path, side):
    task = random_task(side=side)
    write_bvh_task(task, tmp_path / "m.bvh", SUBJECT)
    assert detect_format(tmp_path / "m.bvh") == "bvh"
    read = read_bvh_task(tmp_path / "m.bvh", side=side)
    pd.testing.assert_frame_equal(read.task, task, atol=1e-4, check_exact=False)


def rot(axis, degrees):
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    i, j = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}[axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def forward_kinematics(motion):
    """Joint positions by hand: each joint's rotation is the product of its channels in file order."""
    frames = []
    for values in motion.values:
        column, R, P = 0, [], []
        for joint in motion.joints:
            local, position = np.eye(3), np.zeros(3)
            for channel in joint.channels:
                if channel.endswith("rotation"):
                    local = local @ rot(channel[0], values[column])
                else:
                    position["XYZ".index(channel[0])] = values[column]
                column += 1
            if joint.parent < 0:
                P.append(position + joint.offset)
                R.append(local)
            else:
                P.append(P[joint.parent] + R[joint.parent] @ joint.offset)
                R.append(R[joint.parent] @ local)
        frames.append((P, R))
    return frames


@pytest.mark.parametrize("side", ["right", "left"])
def test_the_written_skeleton_moves_as_the_model(tmp_path, side):
    task = random_task(side=side)
    write_bvh_task(task, tmp_path / "m.bvh", SUBJECT)
    motion = read_bvh(tmp_path / "m.bvh")
    assert [j.channels[-3][0] + j.channels[-2][0] + j.channels[-1][0] for j in motion.joints] == [
        "ZXY",
        "ZXY",
        "ZYX",
        "YXZ",
        "ZXY",
    ]
    joints = joint_locations_from_task(task, SUBJECT, side)
    rest = task.iloc[[0]].assign(**{c: 0.0 for c in task.columns if c.endswith("_deg")}).reset_index(drop=True)
    rest_joints = joint_locations_from_task(rest, SUBJECT, side)
    axes = WRITER_AXES  # rows: right, forward, up in BVH coordinates (Y up, Z forward)
    for i, (P, R) in enumerate(forward_kinematics(motion)):
        for k, name in ((2, "gh"), (3, "elbow"), (4, "wrist")):
            np.testing.assert_allclose(axes @ P[k] / 100, joints[name][i], atol=1e-6)
        # the End Site hangs from the hand joint by the rest pose's wrist -> grip vector
        end_site = P[4] + R[4] @ (axes.T @ (rest_joints["grip"][0] - rest_joints["wrist"][0]) * 100)
        np.testing.assert_allclose(axes @ end_site / 100, joints["grip"][i], atol=1e-6)


BVH_HEAD = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"


@pytest.mark.parametrize(
    "text, expected",
    [
        ("MOTION\n", "line 1: the first word is 'MOTION': expected HIERARCHY"),
        (BVH_HEAD, "the file ends where more was expected"),
        (
            BVH_HEAD + "}\nMOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0\n0 0\n",
            "5 motion values for 2 frames of 3 channels",
        ),
        (
            BVH_HEAD + "}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 zero 0\n",
            "line 10, field MOTION value: 'zero' is not a number",
        ),
        (BVH_HEAD.replace("CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation"), "unknown channel 'Wrotation'"),
        (BVH_HEAD.replace("OFFSET 0 0 0", "OFFSET 0 0"), "field Hips OFFSET z: 'CHANNELS' is not a number"),
        (BVH_HEAD + "}\nMOTION\nFrames: 0\nFrame Time: 0.1\n", "expected a positive count"),
    ],
)
def test_malformed_bvh(tmp_path, text, expected):
    path = tmp_path / "bad.bvh"
    path.write_text(text)
    with pytest.raises(sf.InputError, match=expected) as err:
        read_bvh(path)
    assert str(err.value).startswith(str(path))


def test_bvh_without_the_mapped_joints(tmp_path):
    path = tmp_path / "hips.bvh"
    path.write_text(BVH_HEAD + "}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n")
    with pytest.raises(
        sf.InputError,
        match=r"field bvh.thorax: no joint for the thorax \(no known skeleton family "
        r"matches; the file has Hips\): name it in the \[bvh\] section",
    ):
        read_bvh_task(path)
