"""3DSSPP export records (SPEC 6.2): fixtures written by make_exports.py from the SPEC's rules, one metric file of
3DSSPP 7 with the shoulder sections and an unknown section, one older English file with 34 joint locations and no
shoulder sections; segment angles recomputed from the exported joint locations; malformed records."""

import numpy as np
import pytest
from support import REPO

import shoulder_fmu as sf
from shoulder_fmu.adapters.threedsspp import read_export, segment_angles
from shoulder_fmu.analysis import OUTPUT_COLUMNS
from shoulder_fmu.posture import joint_locations_from_task

FIXTURES = REPO / "tests" / "fixtures" / "3dsspp"
METRIC, ENGLISH = FIXTURES / "shelf_metric.exp", FIXTURES / "old_english.exp"


def seg_ang_of(line: str) -> list[float]:
    """The file's own seg ang values, split out by hand."""
    fields = line.strip().split(",")
    start = fields.index("seg ang") + 1
    end = fields.index("post ang")
    return [float(f) for f in fields[start:end]]


def test_metric_record_with_shoulder_sections():
    read = read_export(METRIC)
    assert (read.subject.sex, read.subject.stature_m, read.subject.mass_kg) == ("female", pytest.approx(1.65), 60)
    assert len(read.task) == 3 and list(read.task.side.unique()) == ["right"]
    assert any("'grip anls'" in n for n in read.notes)
    shoulder = read.tables["shoulder_analysis"]
    assert shoulder.shape == (3, 60)
    assert shoulder.columns[0] == "muscle_biceps_1_N" and shoulder.columns[15] == "muscle_middle_deltoid_N"
    assert list(shoulder.columns[38:41]) == ["ligament_coracohumeral_N", "ligament_conoid_N", "ligament_trapezoid_N"]
    assert list(shoulder.columns[47:50]) == ["gh_force_x_N", "gh_force_y_N", "gh_force_z_N"]
    assert list(shoulder.columns[52:]) == [f"stability_coefficient_{i}_N" for i in range(1, 9)]
    np.testing.assert_allclose(shoulder.iloc[0], np.linspace(0, 59, 60), atol=0.006)
    # hand forces: magnitude 20 N, V -60, H 90 -> (0, 10, -17.32) on the hand
    np.testing.assert_allclose(
        read.task.loc[1, ["hand_force_x_N", "hand_force_y_N", "hand_force_z_N"]].to_numpy(float),
        [0, 10, -20 * np.sin(np.radians(60))],
        atol=1e-9,
    )
    assert read.task.forearm_pronation_deg.tolist() == [30, -20, 45]


def test_older_english_record_without_shoulder_sections():
    read = read_export(ENGLISH)
    assert read.subject.stature_m == pytest.approx(70 * 0.0254)
    assert read.subject.mass_kg == pytest.approx(180 * 0.45359237)
    assert "shoulder_analysis" not in read.tables
    assert read.tables["joint_locations"].shape == (2, 96)  # the 32 named locations of 34
    assert read.task.hand_force_z_N[0] == pytest.approx(-11.03 * 4.4482216152605)
    # the same postures as the metric file: the record's units do not change the angles (but for the rounding of the
    # joint locations the thorax comes from: two decimals of an inch against two of a centimetre)
    metric = read_export(METRIC).task.iloc[:2]
    np.testing.assert_allclose(read.task.shoulder_elevation_deg, metric.shoulder_elevation_deg, atol=0.02)


@pytest.mark.parametrize("path", [METRIC, ENGLISH])
def test_segment_angles_recomputed_from_joint_locations_match_the_export(path):
    lines = path.read_text().splitlines()
    locations = read_export(path).tables["joint_locations"]
    for i, line in enumerate(lines):
        stated = seg_ang_of(line)
        p = {
            name: locations.loc[i, [f"{name}_{a}_m" for a in "xyz"]].to_numpy(float)
            for name in {c[:-4] for c in locations.columns}
        }
        for side, offset in (("right", 0), ("left", 15)):
            segments = {
                "hand": ("wrist", "hand", 0),
                "forearm": ("elbow", "wrist", 3),
                "upper arm": ("shoulder", "elbow", 5),
                "upper leg": ("hip", "knee", 9),
                "lower leg": ("knee", "ankle", 11),
            }
            for segment, (a, b, k) in segments.items():
                h, v = segment_angles(p[f"{side}_{b}"] - p[f"{side}_{a}"], side)
                assert v == pytest.approx(stated[offset + k], abs=1.0), (side, segment)
                if abs(v) < 89:  # H is undefined for a vertical segment
                    assert h == pytest.approx(stated[offset + k + 1], abs=1.0), (side, segment)


@pytest.mark.parametrize("side", ["right", "left"])
def test_posture_from_segment_angles_points_the_model_along_the_exported_joints(side):
    read = read_export(METRIC, side=side)
    joints = joint_locations_from_task(read.task, read.subject, side)
    loc = read.tables["joint_locations"]
    for i in range(len(read.task)):
        p = {
            n: loc.loc[i, [f"{side}_{n}_{a}_m" for a in "xyz"]].to_numpy(float)
            for n in ("shoulder", "elbow", "wrist", "hand")
        }
        for (a, b), (ja, jb) in {
            ("shoulder", "elbow"): ("gh", "elbow"),
            ("elbow", "wrist"): ("elbow", "wrist"),
            ("wrist", "hand"): ("wrist", "grip"),
        }.items():
            u, w = p[b] - p[a], joints[jb][i] - joints[ja][i]
            angle = np.degrees(np.arccos(np.dot(u, w) / np.linalg.norm(u) / np.linalg.norm(w)))
            assert angle < 1.0, (i, a, b)


def test_shoulder_analysis_columns_are_result_columns_in_the_core_order():
    """3DSSPP's shoulder analysis compares column by column with a result table (docs/adapters.md)."""
    columns = list(read_export(METRIC).tables["shoulder_analysis"].columns)
    result = [c for c in OUTPUT_COLUMNS if c in columns]
    assert result == columns
    assert [c.removeprefix("muscle_").removesuffix("_N") for c in columns[:38]] == list(sf._native.MUSCLES)


def corrupt(field_index=None, value=None, cut=None, line=None):
    text = line or METRIC.read_text().splitlines()[0]
    fields = text.split(",")
    if field_index is not None:
        fields[field_index] = value
    text = ",".join(fields)
    return text[:cut] if cut else text


SEG = METRIC.read_text().splitlines()[0].split(",").index("seg ang")
BAD = {
    "units word": (
        corrupt(2, "Imperial"),
        "line 1, field field 3 .units.: units 'Imperial': expected 'English' or 'Metric'",
    ),
    "gender": (corrupt(4, "X"), "field field 5 .gender.: gender 'X'"),
    "height not a number": (corrupt(5, "tall"), "field field 6 .height.: 'tall' is not a number"),
    "seg ang not a number": (corrupt(SEG + 3, "1.2.3"), "field seg ang value 3 .field .*.: '1.2.3' is not a number"),
    "lower-case word in seg ang": (
        corrupt(SEG + 3, "abc"),
        "section 'seg ang' has 2 values, expected at least 35 "
        r"\(it ends at field .*, 'abc', read as the next section's tag\)",
    ),
    "truncated in seg ang": (
        corrupt(cut=METRIC.read_text().index("seg ang") + 60),
        "field seg ang: section 'seg ang' has .* values, expected at least 35 .it ends with the line",
    ),
    "no seg ang": (corrupt(SEG, "seg angle"), "no 'seg ang' section"),
    "text before tags": (
        "A,B,Metric,T,Female,165,60,oops!,summary,1,seg ang," + ",".join(["0"] * 40),
        "field field 8: 'oops!' before the first section tag",
    ),
    "too few header fields": ("A,seg ang,1", "3 fields: expected at least the 7 untagged fields"),
    "second line without tags": (METRIC.read_text().splitlines()[0] + "\n1,2,3\n", "line 2: no section tag"),
    "impossible subject": (corrupt(5, "16500"), "field field 6 .height.: stature"),
}


@pytest.mark.parametrize("name", BAD)
def test_malformed_export_records_name_file_line_and_field(tmp_path, name):
    text, message = BAD[name]
    path = tmp_path / "bad.exp"
    path.write_text(text)
    with pytest.raises(sf.InputError, match=message) as err:
        read_export(path)
    assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)


def test_a_header_row_is_skipped_with_a_note(tmp_path):
    path = tmp_path / "with_header.exp"
    path.write_text("analyst,company,units,task,gender,height,weight\n" + METRIC.read_text())
    read = read_export(path)
    assert len(read.task) == 3 and any("header row" in n for n in read.notes)


def test_the_thorax_follows_the_torso_line_as_3dsspp_does():
    """SPEC 6.2's real export, rebuilt from its figures: the seg ang trunk (48) is the hip centre -> C7/T1 line's
    elevation (42.0 deg from vertical) but the torso line L5/S1 -> C7/T1 is 48.1 deg from vertical, and 3DSSPP's
    own shoulder angles use the torso line. The segment-angle path took 42 deg and put the elevation 6 deg low."""
    path = FIXTURES / "torso_line_metric.exp"
    line = path.read_text().splitlines()[0]
    assert seg_ang_of(line)[-5] == 48.0
    read = read_export(path)
    loc = read.tables["joint_locations"].iloc[0]
    p = lambda name: loc[[f"{name}_{a}_m" for a in "xyz"]].to_numpy(float)
    torso, hips = p("C7_T1") - p("L5_S1"), p("C7_T1") - p("hip_centre")
    from_vertical = lambda v: np.degrees(np.arccos(v[2] / np.linalg.norm(v)))
    assert from_vertical(torso) == pytest.approx(48.1, abs=0.05)
    assert from_vertical(hips) == pytest.approx(42.0, abs=0.05)
    # written here: the ISB-like thorax of the torso line and the shoulders, the humerus from the joint locations
    y = torso / np.linalg.norm(torso)
    z = p("right_shoulder") - p("left_shoulder")
    z -= np.dot(z, y) * y
    z /= np.linalg.norm(z)
    x = np.cross(y, z)
    arm = p("right_elbow") - p("right_shoulder")
    arm /= np.linalg.norm(arm)
    elevation = np.degrees(np.arccos(-np.dot(arm, y)))
    plane = np.degrees(np.arctan2(np.dot(arm, x), np.dot(arm, z)))
    task = read.task.iloc[0]
    assert task.trunk_flexion_deg == pytest.approx(48.1, abs=0.05)
    assert task.shoulder_elevation_deg == pytest.approx(elevation, abs=0.05)
    assert elevation == pytest.approx(76.6, abs=0.1)
    assert task.shoulder_plane_of_elevation_deg == pytest.approx(plane, abs=0.1)
    assert not any("thorax is taken along the trunk angle" in n for n in read.notes)
    # the same joint locations as a batch file's LOC record give the same posture (the joint-location path)
    names = [
        "right_" + j
        for j in (
            "hand",
            "wrist",
            "elbow",
            "shoulder",
            "hip",
            "IT",
            "knee",
            "ankle",
            "heel",
            "foot_centre",
            "ball_of_foot",
        )
    ]
    names += [n.replace("right_", "left_") for n in names] + [
        "tragion",
        "nasion",
        "C3_C4",
        "C7_T1",
        "SC_joint",
        "L5_S1",
        "hip_centre",
        "IT_centre",
        "ankle_centre",
        "ball-of-foot_centre",
    ]
    points = np.vstack([p(n) for n in names] + [np.zeros(3)] * 7) * 100
    batch = path.with_name("_torso_line_loc.txt")
    batch.write_text(
        "3DSSPPBATCHFILE # DES 1 # ANT 0 1 0 0 # LOC " + " ".join(f"{v:.4f}" for v in points.ravel()) + " # EXP #\n"
    )
    try:
        from shoulder_fmu.adapters.threedsspp import read_batch

        loc_task = read_batch(batch).task.iloc[0]
    finally:
        batch.unlink()
    for column in (
        "trunk_flexion_deg",
        "shoulder_elevation_deg",
        "shoulder_plane_of_elevation_deg",
        "elbow_flexion_deg",
    ):
        assert loc_task[column] == pytest.approx(task[column], abs=0.1), column


def test_a_trunk_angle_alone_states_its_assumption(tmp_path):
    """An export without joint locations (and a batch file's JOA) takes the thorax along the trunk angle: noted."""
    line = (FIXTURES / "torso_line_metric.exp").read_text().splitlines()[0]
    fields = line.split(",")
    start, end = fields.index("jnt loc"), fields.index("jnt forces")
    (tmp_path / "no_loc.exp").write_text(",".join(fields[:start] + fields[end:]) + "\n")
    read = read_export(tmp_path / "no_loc.exp")
    assert read.task.trunk_flexion_deg[0] == pytest.approx(42.0)
    assert any("3DSSPP's own shoulder angles use its torso line" in n for n in read.notes)
