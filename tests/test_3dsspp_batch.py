"""3DSSPP batch files (SPEC 6.1): hand-written fixtures in both unit systems, the postures they give checked by
the model's forward kinematics against the segment directions the file states, round trips through the writer,
and one clear InputError for every kind of malformed file."""

import pathlib

import numpy as np
import pandas as pd
import pytest
from support import REPO, make_task

import shoulder_fmu as sf
from shoulder_fmu.adapters.threedsspp import read_batch, write_batch
from shoulder_fmu.posture import joint_locations_from_task

FIXTURES = REPO / "tests" / "fixtures" / "3dsspp"
LBF = 4.4482216152605


def hv_vector(h, v, side):
    """SPEC 6.1: unit vector (cos V cos H, cos V sin H, sin V), x mirrored for the left side."""
    h, v = np.radians(h), np.radians(v)
    u = np.array([np.cos(v) * np.cos(h), np.cos(v) * np.sin(h), np.sin(v)])
    return u * ([-1, 1, 1] if side == "left" else 1)


def unit(v):
    return v / np.linalg.norm(v)


def assert_segments_point_as_stated(task, subject, side, stated):
    """The model posed by the task points upper arm, forearm and hand along the stated (H, V) of each frame."""
    joints = joint_locations_from_task(task, subject, side)
    for i, (upper, fore, hand) in enumerate(stated):
        got = [
            joints["elbow"][i] - joints["gh"][i],
            joints["wrist"][i] - joints["elbow"][i],
            joints["grip"][i] - joints["wrist"][i],
        ]
        for vector, hv in zip(got, (upper, fore, hand)):
            np.testing.assert_allclose(unit(vector), hv_vector(*hv, side), atol=1e-9)


def test_metric_fixture_gives_the_stated_postures_loads_and_subject():
    read = read_batch(FIXTURES / "reach_metric.txt")
    task = read.task
    assert (read.subject.sex, read.subject.stature_m, read.subject.mass_kg) == ("female", pytest.approx(1.65), 60)
    assert list(task.side) == ["right", "right"]
    # frame 1 in closed form: upper arm 60 deg below horizontal in the sagittal plane, forearm level forward
    first = task.iloc[0]
    assert first.shoulder_plane_of_elevation_deg == pytest.approx(90)
    assert first.shoulder_elevation_deg == pytest.approx(30)
    assert first.elbow_flexion_deg == pytest.approx(60)
    assert first.hand_force_z_N == pytest.approx(-49.05) and first.hand_force_y_N == pytest.approx(0, abs=1e-12)
    # frame 2: trunk from JOA 37-41 (flexion 90 - 80, rotation 10 + pelvis 0, bend 5)
    second = task.iloc[1]
    assert (second.trunk_flexion_deg, second.trunk_axial_rotation_deg, second.trunk_lateral_bend_deg) == (10, 10, 5)
    assert second.forearm_pronation_deg == 30
    np.testing.assert_allclose(second[[f"hand_force_{a}_N" for a in "xyz"]].to_numpy(float), [10, 20, -30])
    np.testing.assert_allclose(second[[f"hand_moment_{a}_Nm" for a in "xyz"]].to_numpy(float), [1, -2, 0.5])
    assert_segments_point_as_stated(
        task, read.subject, "right", [((90, -60), (90, 0), (90, 0)), ((20, -40), (45, -20), (45, 10))]
    )


def test_english_fixture_frames_auto_export_units_and_left_side():
    read = read_batch(FIXTURES / "lift_english.txt", side="left")
    task = read.task
    assert read.subject == sf.Subject.percentile("95M")
    # AUT 1: JOA and HAN export; then EXP of frame 3, FRM - 1 (frame 2), FIRST, LAST
    assert len(task) == 6
    np.testing.assert_allclose(task.time_s, np.arange(6))
    assert task.hand_force_z_N[0] == 0 and task.hand_force_z_N[1] == pytest.approx(-10 * LBF)
    # frame 2 is a copy of frame 1 made when FRM 3 created it; FIRST is frame 1
    for column in ("shoulder_elevation_deg", "hand_force_z_N"):
        assert task[column][3] == task[column][1] == task[column][4]
    assert task.hand_force_z_N[2] == pytest.approx(-20 * LBF)
    np.testing.assert_allclose(
        task.loc[5, ["hand_moment_x_Nm", "hand_moment_z_Nm"]].to_numpy(float), np.array([10, -5]) * LBF * 0.0254
    )
    # trunk with the pelvis: flexion 90 - 70, axial -15 + 5, bend -5 + 2
    assert tuple(task.loc[5, ["trunk_flexion_deg", "trunk_axial_rotation_deg", "trunk_lateral_bend_deg"]]) == (
        20,
        -10,
        -3,
    )
    assert_segments_point_as_stated(
        task.iloc[[0, 5]].reset_index(drop=True),
        read.subject,
        "left",
        [((60, -70), (100, -10), (120, -30)), ((110, -50), (135, 0), (140, -10))],
    )


def test_loc_landmarks_and_ppr_hand_positions():
    subject = sf.Subject.percentile("50M")
    # a posture of our own, written as a LOC record of joint locations in cm (right side, export order)
    posture = make_task(
        shoulder_plane_of_elevation_deg=40,
        shoulder_elevation_deg=50,
        shoulder_axial_rotation_deg=20,
        elbow_flexion_deg=70,
        wrist_flexion_deg=10,
        trunk_flexion_deg=15,
    )
    j = joint_locations_from_task(posture, subject, "right")
    up = np.array([0.0, np.sin(np.radians(15)), np.cos(np.radians(15))])  # thorax long axis after 15 deg flexion
    points = np.zeros((39, 3))
    points[0:4] = [j["grip"][0], j["wrist"][0], j["elbow"][0], j["gh"][0]]
    points[14] = j["gh"][0] * [-1, 1, 1]  # left shoulder, mirrored
    points[25], points[27] = 1.4 * up, 1.0 * up  # C7/T1 and L5/S1 on the thorax axis
    loc = " ".join(f"{v:.6f}" for v in (points * 100).ravel())
    hand = j["grip"][0] * 100
    text = (
        f"3DSSPPBATCHFILE # DES 1 # ANT 0 1 0 0 # LOC {loc} # EXP #\n"
        f"PPR 0 0 0 {hand[0]:.6f} {hand[1]:.6f} {hand[2]:.6f} # EXP #\n"
    )
    path = FIXTURES.parent / "_generated_loc.txt"
    path.write_text(text)
    try:
        read = read_batch(path)
    finally:
        path.unlink()
    got = read.task
    for column in (
        "shoulder_plane_of_elevation_deg",
        "shoulder_elevation_deg",
        "shoulder_axial_rotation_deg",
        "elbow_flexion_deg",
        "wrist_flexion_deg",
        "trunk_flexion_deg",
        "trunk_lateral_bend_deg",
    ):
        assert got[column][0] == pytest.approx(posture[column][0], abs=1e-4), column
    assert any("LOC" in n for n in read.notes)
    # PPR: the predicted posture puts the grip at the stated point
    grip = joint_locations_from_task(got.iloc[[1]].reset_index(drop=True), subject, "right")["grip"][0]
    np.testing.assert_allclose(grip, hand / 100, atol=2e-4)


def round_trip_task(side):
    rng = np.random.default_rng(7)
    n = 5
    return make_task(
        n,
        dt=1.0,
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
        hand_force_x_N=rng.uniform(-50, 50, n),
        hand_force_z_N=rng.uniform(-100, 0, n),
        hand_moment_y_Nm=rng.uniform(-3, 3, n),
    ).assign(side=side)


@pytest.mark.parametrize(
    "side, units, subject",
    [("right", "metric", sf.Subject.percentile("5F")), ("left", "english", sf.Subject(1.82, 77.5, "male"))],
)
def test_task_to_batch_to_task_round_trip(tmp_path, side, units, subject):
    task = round_trip_task(side)
    write_batch(task, tmp_path / "job.txt", subject, units=units)
    read = read_batch(tmp_path / "job.txt", side=side)
    assert read.subject.sex == subject.sex
    assert read.subject.stature_m == pytest.approx(subject.stature_m, abs=1e-5)
    assert read.subject.mass_kg == pytest.approx(subject.mass_kg, abs=1e-4)
    pd.testing.assert_frame_equal(
        read.task.drop(columns="time_s"), task.drop(columns="time_s"), atol=0.02, check_exact=False
    )


BAD = {
    "wrong first token": ("3DSSPP BATCH FILE #\n", "line 1, field header: expected the first token 3DSSPPBATCHFILE"),
    "no hash after header": ("3DSSPPBATCHFILE\nDES 1 #\n", "line 1, field header: expected '#'"),
    "truncated record": (
        "3DSSPPBATCHFILE #\nDES 1 #\nJOA 1 2 3\n4 5\n",
        "line 3, field JOA: record 'JOA' is not closed",
    ),
    "too few angles": (
        "3DSSPPBATCHFILE #\nJOA " + "0 " * 30 + "#\n",
        "line 2, field JOA: JOA needs 42 numbers, found 30",
    ),
    "non-number": (
        "3DSSPPBATCHFILE #\nJOA " + "0 " * 16 + "ten " + "0 " * 25 + "#\n",
        r"line 2, field JOA argument 17 \(right hand V\): 'ten' is not a number",
    ),
    "nan": (
        "3DSSPPBATCHFILE #\nHAN 0 0 0 nan 0 0 #\n",
        r"field HAN argument 4 \(right magnitude\): 'nan' is not a finite",
    ),
    "unknown command": ("3DSSPPBATCHFILE #\nDES 1 #\n\nXYZ 1 #\n", "line 4, field XYZ: unknown command 'XYZ'"),
    "lower-case command": ("3DSSPPBATCHFILE #\njoa 1 #\n", r"unknown command 'joa' \(commands are upper case: JOA\?\)"),
    "old JOI": ("3DSSPPBATCHFILE #\nJOI 1 2 3 #\n", "line 2, field JOI: JOI is an older joint-angle command"),
    "bad units": ("3DSSPPBATCHFILE #\nDES 2 #\n", "field DES: units 2: expected 0 .English., 1 .metric."),
    "bad sex": ("3DSSPPBATCHFILE #\nANT 3 1 0 0 #\n", "field ANT: sex 3: expected 0 .male., 1 .female."),
    "bad percentile": ("3DSSPPBATCHFILE #\nANT 0 4 0 0 #\n", "field ANT: percentile 4"),
    "impossible data entry": ("3DSSPPBATCHFILE #\nDES 1 #\nANT 0 3 17500 80 #\nEXP #\n", "stature"),
    "bad frame": ("3DSSPPBATCHFILE #\nFRM 0 #\n", "FRM selects frame 0"),
    "huge frame": (
        "3DSSPPBATCHFILE #\nFRM 1e308 #\n",
        "line 2, field FRM: FRM selects frame 1e.308: frames are numbered from 1 to at most 10000",
    ),  # it ran for ever (1e6 took 45 s and 1.9 GB)
    "frame past the bound": ("3DSSPPBATCHFILE #\nFRM 10000 # FRM + 1 #\n", "FRM selects frame 10001"),
    "LOC of zeros": (
        "3DSSPPBATCHFILE #\nDES 1 # ANT 0 1 0 0 #\nLOC " + "0 " * 117 + "# EXP #\n",
        "line 3, field LOC: the joint locations right shoulder and right elbow coincide",
    ),  # LinAlgError
    "LOC shoulders on the torso line": (
        "3DSSPPBATCHFILE #\nDES 1 #\nLOC "
        + " ".join(
            ["10 0 100", "10 0 110", "5 0 120", "0 0 130"]
            + ["0 0 0"] * 10
            + ["0 0 140"]
            + ["0 0 0"] * 10
            + ["0 0 150", "0 0 0", "0 0 100"]
            + ["0 0 0"] * 11
        )
        + " # EXP #\n",
        "line 3, field LOC: the joint locations left shoulder and right shoulder lie along the torso line",
    ),
    "empty FRM": ("3DSSPPBATCHFILE #\nFRM #\n", "FRM needs FIRST, LAST"),
    "fractional frame": ("3DSSPPBATCHFILE #\nFRM 1.5 #\n", "is not a whole number"),
    "unclosed quote": ('3DSSPPBATCHFILE #\nDES 1 "task #\n', "line 2: a quoted string is not closed"),
    "PPR without subject": (
        "3DSSPPBATCHFILE #\nPPR 0 0 0 20 30 110 # EXP #\n",
        "line 2, field PPR: PPR needs the subject",
    ),
    "PPR out of reach": (
        "3DSSPPBATCHFILE #\nDES 1 # ANT 0 1 0 0 #\nPPR 0 0 0 20 300 110 # EXP #\n",
        "line 3, field PPR: .*outside the arm's reach",
    ),
    "empty": ("  \n", "the file is empty: expected a 3DSSPP batch file"),
}


@pytest.mark.parametrize("name", BAD)
def test_malformed_batch_files_name_file_line_and_field(tmp_path, name):
    text, message = BAD[name]
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(sf.InputError, match=message) as err:
        read_batch(path)
    assert str(err.value).startswith(str(path))
    assert "\n" not in str(err.value)


def test_binary_garbage_is_not_a_batch_file(tmp_path):
    path = tmp_path / "garbage.txt"
    path.write_bytes(b"3DSSPPBATCHFILE #\n\x00\x01\xff\xfe" + bytes(range(256)))
    with pytest.raises(sf.InputError, match=r"line 2: byte 0x00 found: this is not a text file"):
        read_batch(path)


def test_ignored_commands_leave_notes(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("3DSSPPBATCHFILE # SUP 1 2 # EXC 10 0 0 0 0 0 # EXD 0 0 0 0 0 0 #\n")
    read = read_batch(path)
    assert len(read.task) == 1
    assert any(n.startswith("EXC (line 1)") for n in read.notes) and not any(n.startswith("EXD") for n in read.notes)
    assert any("SUP" in n for n in read.notes) and any("no DES record" in n for n in read.notes)
    assert any("exports no frame" in n for n in read.notes)


def test_the_largest_frame_number_reads_quickly(tmp_path):
    """10,000 frames, nothing exported: one row per frame, each a copy of the first, read in well under 5 s."""
    import time

    path = tmp_path / "frames.txt"
    path.write_text("3DSSPPBATCHFILE # DES 1 # HCR 0 0 -20 0 0 0 # FRM 10000 #\n")
    started = time.perf_counter()
    read = read_batch(path)
    assert time.perf_counter() - started < 5
    assert len(read.task) == 10_000 and (read.task.hand_force_z_N == -20).all()


SUBJECTS_TEXT = """3DSSPPBATCHFILE #
DES 1 "three workers" #
ANT 1 2 0 0 #
JOA 90 -90 0 90 -90 90 -90 0 0 90 -90 90 -90 90 0 90 0 0 90 0 90 -60 0 0 90 -90 90 -90 90 0 0 0 0 0 0 0 0 90 0 0 0 0 #
HCR 0 0 -40 0 0 0 # EXP #
FRM + 1 # HCR 0 0 -60 0 0 0 # EXP #
ANT 0 0 0 0 #
EXP #
ANT 0 3 180 85 #
FRM FIRST # EXP #
"""


def test_several_anthropometries_give_one_task_each_with_its_subject(tmp_path):
    """Issue 13: every row was analysed with the last ANT although rows were exported under earlier ones."""
    path = tmp_path / "workers.txt"
    path.write_text(SUBJECTS_TEXT)
    read = read_batch(path)
    assert read.subject is None and len(read.task) == 4
    assert [t.name for t in read.tasks] == ["ANT line 3", "ANT line 7", "ANT line 9"]
    assert [len(t.task) for t in read.tasks] == [2, 1, 1]
    assert [t.subject.name for t in read.tasks[:2]] == ["5F", "95M"]
    assert (read.tasks[2].subject.stature_m, read.tasks[2].subject.mass_kg) == (pytest.approx(1.80), 85)
    np.testing.assert_array_equal(read.tasks[0].task.hand_force_z_N, [-40, -60])
    assert read.tasks[1].task.hand_force_z_N[0] == -60  # exported from frame 2 under the second ANT
    assert read.tasks[2].task.hand_force_z_N[0] == -40  # frame 1 again, under the third
    assert any("3 tasks, one per anthropometry" in n for n in read.notes)


def test_batch_runs_each_anthropometry_with_its_subject_and_analyze_asks(tmp_path):
    import subprocess
    import sys

    cli = str(pathlib.Path(sys.executable).with_name("shoulder-fmu"))
    path = tmp_path / "workers.txt"
    path.write_text(SUBJECTS_TEXT)
    out = subprocess.run(
        [cli, "batch", str(path), "-o", str(tmp_path / "out"), "-j", "1", "--no-progress", "--static"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    index = pd.read_csv(tmp_path / "out" / "index.csv").sort_values("task")
    assert list(index.task) == ["workers.txt_ANT_line_3", "workers.txt_ANT_line_7", "workers.txt_ANT_line_9"]
    assert list(index.subject) == ["5F", "95M", "M180.0cm85.0kg"]
    assert (index.status == "ok").all()
    out = subprocess.run([cli, "analyze", str(path), "-o", str(tmp_path / "r.csv")], capture_output=True, text=True)
    assert out.returncode == 2 and "holds 3 tasks with their own subjects" in out.stderr
    assert f"shoulder-fmu batch {path} -o DIR" in out.stderr
    out = subprocess.run(
        [cli, "analyze", str(path), "-o", str(tmp_path / "r.csv"), "--subject", "50F", "--static"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    assert len(pd.read_csv(tmp_path / "r.csv")) == 4
