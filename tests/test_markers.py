"""Marker files and the marker pipeline: TRC (tab and comma) and C3D read back what was written; synthetic
markers placed on a known posture give that posture back (both arms, any lab orientation); the pyomeca
box-handling trial converts and runs through the model end to end."""

import numpy as np
import pandas as pd
import pytest
from support import DATA, posed_frames, thorax_landmarks

import shoulder_fmu as sf
from shoulder_fmu.formats import read_task_any
from shoulder_fmu.formats.c3d import read_c3d, write_c3d
from shoulder_fmu.formats.markers import REED_GH_ANGLE_DEG, REED_GH_RATIO, Markers, markers_to_task
from shoulder_fmu.formats.trc import read_trc, write_trc

TRIAL = DATA / "motion" / "pyomeca_box_handling" / "markers.trc"
# the pyomeca lab: the worker faces -x, +z is up (so +y is the worker's right)
LAB_FROM_GLOBAL = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def random_markers(n=4, m=3, seed=0):
    rng = np.random.default_rng(seed)
    xyz = rng.uniform(-2, 2, (n, m, 3))
    xyz[1, 2] = np.nan  # a gap
    return Markers([f"M{k}" for k in range(m)], np.arange(n) / 50.0, xyz, 50.0)


@pytest.mark.parametrize("comma, units", [(False, "mm"), (True, "m")])
def test_trc_reads_back_what_was_written(tmp_path, comma, units):
    markers = random_markers()
    write_trc(markers, tmp_path / "m.trc", units=units, comma=comma)
    back = read_trc(tmp_path / "m.trc")
    assert back.names == markers.names and back.rate == 50.0 and back.notes == []
    np.testing.assert_allclose(back.time, markers.time, atol=1e-6)
    np.testing.assert_allclose(back.positions, markers.positions, atol=1e-6)  # NaN where the gap was


def test_c3d_reads_back_what_was_written(tmp_path):
    markers = random_markers()
    markers.positions[1, 2] = 0.5  # the writer has no gaps
    write_c3d(markers, tmp_path / "m.c3d")
    back = read_c3d(tmp_path / "m.c3d")
    assert back.names == markers.names and back.rate == pytest.approx(50.0)
    np.testing.assert_allclose(back.positions, markers.positions, atol=1e-5)
    np.testing.assert_allclose(back.time, markers.time, atol=1e-9)


def posture_markers(rows, side):
    """Markers placed on a known posture with the segment frames of shoulder_fmu.kinematics (model global
    axes, mirrored for a left arm), then turned into the pyomeca lab."""
    mirror = np.array([-1.0, 1.0, 1.0]) if side == "left" else np.ones(3)
    names = ["STER", "T1", "XIPH", "T10", "ACRO_tip", "EPICl", "EPICm", "STYLr", "STYLu", "INDEX", "LASTC"]
    out = np.zeros((len(rows), len(names), 3))
    for i, r in enumerate(rows):
        f = posed_frames(r, side)
        T, H, F, Hd = (f[k] for k in ("thorax", "humerus", "forearm", "hand"))
        ij, c7, px, t8, gh = thorax_landmarks(T).values()
        forward = (ij - c7) / np.linalg.norm(ij - c7)
        up = T[:, 1] - np.dot(T[:, 1], forward) * forward
        up /= np.linalg.norm(up)
        a = np.radians(REED_GH_ANGLE_DEG)
        ac = gh - REED_GH_RATIO * np.linalg.norm(ij - c7) * (np.cos(a) * forward + np.sin(a) * up)
        elbow = gh - 0.30 * H[:, 1]
        wrist = elbow - 0.26 * F[:, 1]
        knuckles = wrist - 0.08 * Hd[:, 1]
        points = [
            ij,
            c7,
            px,
            t8,
            ac,
            elbow + 0.035 * H[:, 2],
            elbow - 0.035 * H[:, 2],
            wrist + 0.025 * F[:, 2],
            wrist - 0.025 * F[:, 2],
            knuckles + 0.03 * Hd[:, 2],
            knuckles - 0.03 * Hd[:, 2],
        ]
        out[i] = (np.array(points) * mirror) @ LAB_FROM_GLOBAL.T
    return Markers(names, np.arange(len(rows)) / 100.0, out, 100.0, "synthetic")


@pytest.mark.parametrize("side", ["right", "left"])
def test_markers_on_a_known_posture_give_it_back(side):
    rng = np.random.default_rng(11)
    half = []
    for _ in range(6):
        half.append(
            dict(
                trunk_flexion_deg=rng.uniform(-10, 40),
                trunk_lateral_bend_deg=rng.uniform(-15, 15),
                trunk_axial_rotation_deg=rng.uniform(-30, 30),
                shoulder_plane_of_elevation_deg=rng.uniform(-30, 120),
                shoulder_elevation_deg=rng.uniform(20, 120),
                shoulder_axial_rotation_deg=rng.uniform(-50, 50),
                elbow_flexion_deg=rng.uniform(10, 120),
                forearm_pronation_deg=rng.uniform(-60, 60),
                wrist_flexion_deg=rng.uniform(-40, 40),
                wrist_deviation_deg=rng.uniform(-20, 20),
            )
        )
    # mirror-symmetric trunk pairs: the worker's mean heading is straight ahead, as the pipeline assumes
    rows = half + [
        {
            **r,
            "trunk_lateral_bend_deg": -r["trunk_lateral_bend_deg"],
            "trunk_axial_rotation_deg": -r["trunk_axial_rotation_deg"],
        }
        for r in half
    ]
    read = markers_to_task(posture_markers(rows, side), side=side)
    expected = pd.DataFrame(rows)
    pd.testing.assert_frame_equal(read.task[expected.columns], expected, atol=1e-6, check_exact=False)
    assert list(read.task.side.unique()) == [side]


def test_missing_markers_gaps_and_marker_errors(tmp_path):
    rows = [
        dict.fromkeys(
            [
                "trunk_flexion_deg",
                "trunk_lateral_bend_deg",
                "trunk_axial_rotation_deg",
                "shoulder_plane_of_elevation_deg",
                "shoulder_axial_rotation_deg",
                "forearm_pronation_deg",
                "wrist_flexion_deg",
                "wrist_deviation_deg",
            ],
            0.0,
        )
        | {"shoulder_elevation_deg": 30.0 + k, "elbow_flexion_deg": 40.0 + 2 * k}
        for k in range(30)
    ]
    markers = posture_markers(rows, "right")
    without = Markers(
        [n for n in markers.names if n != "EPICl"],
        markers.time,
        np.delete(markers.positions, markers.names.index("EPICl"), axis=1),
        100.0,
        "trial.trc",
    )
    with pytest.raises(sf.InputError, match=r"trial.trc: missing marker\(s\) for the right arm: EL \(EL or EPICl"):
        markers_to_task(without)
    # one frame missing and one frame of a marker error (the radial styloid 10 cm off): filled, noted, recovered
    markers.positions[5, markers.names.index("EPICm")] = np.nan
    markers.positions[12, markers.names.index("STYLr")] += [0.1, 0.0, 0.0]
    read = markers_to_task(markers)
    assert any(n.startswith("marker EPICm: 1 frames") for n in read.notes)
    assert any(n.startswith("marker STYLr: 1 frames") for n in read.notes)
    np.testing.assert_allclose(read.task.elbow_flexion_deg, [r["elbow_flexion_deg"] for r in rows], atol=0.3)
    # a gap longer than 0.1 s is not filled
    markers.positions[3:20, markers.names.index("EPICm")] = np.nan
    with pytest.raises(sf.InputError, match=r"field EPICm: marker EPICm has a gap or marker error from 0.03 to 0.19 s"):
        markers_to_task(markers)


@pytest.fixture(scope="module")
def trial():
    return read_task_any(TRIAL)


def test_box_handling_trial_joint_centres_are_rigid_and_plausible(trial):
    c = trial.tables["joint_centres"]
    xyz = lambda j: c[[f"{j}_{a}_m" for a in "xyz"]].to_numpy()
    upper = np.linalg.norm(xyz("elbow") - xyz("gh"), axis=1)
    fore = np.linalg.norm(xyz("wrist") - xyz("elbow"), axis=1)
    assert 0.25 < upper.mean() < 0.35 and 0.20 < fore.mean() < 0.30
    assert upper.std() < 0.01 and fore.std() < 0.01  # skin markers on a rigid segment
    assert any("NumFrames 652" in n for n in trial.notes)  # the shipped copy of the trial is shortened


def test_box_handling_elbow_angle_agrees_with_the_raw_markers(trial):
    markers = read_trc(TRIAL)
    p = lambda n: markers.positions[:, markers.names.index(n)]
    elbow, wrist = (p("EPICl") + p("EPICm")) / 2, (p("STYLr") + p("STYLu")) / 2
    upper, fore = elbow - p("ACRO_tip"), wrist - elbow
    raw = np.degrees(
        np.arccos(np.sum(upper * fore, axis=1) / np.linalg.norm(upper, axis=1) / np.linalg.norm(fore, axis=1))
    )
    # the GH centre lies below the acromion marker, which tilts the upper arm by a few degrees only
    assert np.abs(trial.task.elbow_flexion_deg - raw).max() < 6.0


def test_box_handling_angles_agree_with_an_independent_computation(trial):
    """Elevation and elbow flexion written here from the raw markers in the lab: ISB thorax (STER, XIPH, T1,
    T10), Reed et al.'s GH centre from ACRO_tip, the epicondyles' and styloids' midpoints."""
    markers = read_trc(TRIAL)
    p = lambda n: markers.positions[:, markers.names.index(n)]
    ij, c7 = p("STER"), p("T1")
    up = (ij + c7) / 2 - (p("XIPH") + p("T10")) / 2
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    forward = (ij - c7) / np.linalg.norm(ij - c7, axis=1, keepdims=True)
    tilt = up - np.sum(up * forward, axis=1, keepdims=True) * forward
    tilt /= np.linalg.norm(tilt, axis=1, keepdims=True)
    a = np.radians(-67.0)
    gh = p("ACRO_tip") + 0.42 * np.linalg.norm(ij - c7, axis=1).mean() * (np.cos(a) * forward + np.sin(a) * tilt)
    elbow, wrist = (p("EPICl") + p("EPICm")) / 2, (p("STYLr") + p("STYLu")) / 2
    humerus = (gh - elbow) / np.linalg.norm(gh - elbow, axis=1, keepdims=True)
    fore = (wrist - elbow) / np.linalg.norm(wrist - elbow, axis=1, keepdims=True)
    elevation = np.degrees(np.arccos(np.sum(humerus * up, axis=1)))
    # the model's elbow is a hinge about the epicondyle axis: its flexion is the forearm's angle in the plane
    # perpendicular to that axis (the carrying angle left out)
    axis = p("EPICl") - p("EPICm")
    axis -= np.sum(axis * humerus, axis=1, keepdims=True) * humerus
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    in_plane = fore - np.sum(fore * axis, axis=1, keepdims=True) * axis
    in_plane /= np.linalg.norm(in_plane, axis=1, keepdims=True)
    flexion = np.degrees(np.arccos(np.sum(-humerus * in_plane, axis=1)))
    np.testing.assert_allclose(trial.task.shoulder_elevation_deg, elevation, atol=1e-6)
    np.testing.assert_allclose(trial.task.elbow_flexion_deg, flexion, atol=1e-6)
    assert 15 < elevation.min() and elevation.max() < 22 and 28 < flexion.min() and flexion.max() < 35


def test_box_handling_trial_runs_through_the_model(trial):
    result = sf.analyze(trial.task, sf.Subject.percentile("50M"))
    assert len(result) == len(trial.task) and (result.frame_status <= 1).all()
    # the arm hangs near the body without load: the shoulder moment is the arm's weight times a short lever
    moment = np.linalg.norm(result[[f"shoulder_moment_{a}_Nm" for a in "xyz"]].to_numpy(), axis=1)
    assert (moment < 10).all() and (moment > 0.5).all()


GOOD_TRC = (
    "PathFileType\t4\t(X/Y/Z)\tm.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n100\t100\t2\t2\tmm\n"
    "Frame#\tTime\tA\t\t\tB\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n"
    "1\t0.00\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\n"
)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("Frame#\tTime\n", "line 1: the first line starts 'Frame#\\\\tTime': expected 'PathFileType'"),
        (
            GOOD_TRC.replace("\t2\tmm", "\t3\tmm"),
            "line 4, field NumMarkers: 2 marker names on line 4 but NumMarkers is 3",
        ),
        (GOOD_TRC.replace("\tmm\n", "\tinch\n"), "line 3, field Units: units 'inch': expected mm, cm or m"),
        (GOOD_TRC.replace("2\t0.01\t1\t2\t3\t4\t5\t6", "2\t0.01\t1\t2\t3\t4"), "line 8: 6 fields, expected 8"),
        (GOOD_TRC.replace("2\t0.01\t1\t2", "2\t0.01\tone\t2"), "line 8, field A X: 'one' is not a number"),
        (GOOD_TRC.replace("100\t100", "fast\t100"), "line 3, field DataRate: 'fast' is not a number"),
        ("\n".join(GOOD_TRC.splitlines()[:3]) + "\n", "3 lines: a TRC file has 5 header lines"),
        ("\n".join(GOOD_TRC.splitlines()[:6]) + "\n", "line 5: no frames after the header"),
    ],
)
def test_malformed_trc_files(tmp_path, text, expected):
    path = tmp_path / "bad.trc"
    path.write_text(text)
    with pytest.raises(sf.InputError, match=expected) as err:
        read_trc(path)
    assert str(err.value).startswith(str(path))


def test_garbage_c3d_and_binary_trc(tmp_path):
    path = tmp_path / "junk.c3d"
    path.write_bytes(b"\x02\x50" + bytes(range(256)) * 3)
    with pytest.raises(sf.InputError, match="junk.c3d: 770 bytes: a C3D file has a 512-byte header and at least one"):
        read_c3d(path)
    path = tmp_path / "junk.trc"
    path.write_bytes(b"PathFileType\x00\x01\x02")
    with pytest.raises(sf.InputError, match="line 1: byte 0x00 found: this is not a text file"):
        read_trc(path)
