"""`shoulder-fmu convert` and `analyze` over every input format (one dispatcher), OpenSim .sto output, and a
3DSSPP batch fixture analysed end to end."""

import types

import numpy as np
import pandas as pd
import pytest
from support import REPO, make_task

from shoulder_fmu.cli import main
from shoulder_fmu.formats import detect_format, read_task_any
from shoulder_fmu.formats.opensim import read_storage
from shoulder_fmu.writers import write_table

FIXTURES = REPO / "tests" / "fixtures"


@pytest.fixture
def run(capsys):
    """The command line in-process (test_cli.py runs the installed console script): returns code, stdout, stderr."""

    def call(*args):
        code = main([str(a) for a in args])
        out, err = capsys.readouterr()
        return types.SimpleNamespace(returncode=code, stdout=out, stderr=err)

    return call


@pytest.mark.parametrize(
    "name, expected",
    [
        ("3dsspp/reach_metric.txt", "3dsspp-batch"),
        ("3dsspp/shelf_metric.exp", "3dsspp-export"),
        ("3dsspp/old_english.exp", "3dsspp-export"),
    ],
)
def test_formats_are_detected_from_content(tmp_path, name, expected):
    renamed = tmp_path / "no_extension"
    renamed.write_bytes((FIXTURES / name).read_bytes())
    assert detect_format(renamed) == expected


def test_convert_a_batch_file_to_a_task_table_and_back(tmp_path, run):
    out = run("convert", FIXTURES / "3dsspp" / "reach_metric.txt", "-o", tmp_path / "task.csv")
    assert out.returncode == 0, out.stderr
    task = pd.read_csv(tmp_path / "task.csv")
    pd.testing.assert_frame_equal(task, read_task_any(FIXTURES / "3dsspp" / "reach_metric.txt").task, check_dtype=False)
    # and the task written back as a batch file reads as the same task
    out = run("convert", tmp_path / "task.csv", "-o", tmp_path / "job.txt", "--subject", "50F")
    assert out.returncode == 0, out.stderr
    again = read_task_any(tmp_path / "job.txt").task
    pd.testing.assert_frame_equal(again, task, atol=0.02, check_dtype=False)


def test_convert_prints_the_assumptions_as_notes(tmp_path, run):
    path = tmp_path / "straight.txt"
    neutral_side = "90 -90 0 90 -90 90 -90 0 0 90 -90 90 -90 90 0 "
    path.write_text("3DSSPPBATCHFILE # JOA " + neutral_side * 2 + "0 0 0 0 0 0 0 90 0 0 0 0 #\n")
    out = run("convert", path, "-o", tmp_path / "task.csv")
    assert out.returncode == 0, out.stderr
    assert "note: no DES record" in out.stderr and "note: the elbow is straight" in out.stderr


def test_a_3dsspp_batch_file_runs_end_to_end(tmp_path, run):
    results = tmp_path / "results.csv"
    out = run("analyze", FIXTURES / "3dsspp" / "reach_metric.txt", "-o", results, "--static")
    assert out.returncode == 0, out.stderr
    assert "female, 1.650 m, 60.0 kg" in out.stdout  # the subject of the file's ANT record
    loaded = pd.read_csv(results)
    unloaded_task = read_task_any(FIXTURES / "3dsspp" / "reach_metric.txt").task
    for c in (
        "hand_force_x_N",
        "hand_force_y_N",
        "hand_force_z_N",
        "hand_moment_x_Nm",
        "hand_moment_y_Nm",
        "hand_moment_z_Nm",
    ):
        unloaded_task[c] = 0.0
    unloaded_task.to_csv(tmp_path / "unloaded.csv", index=False)
    assert (
        run(
            "analyze",
            tmp_path / "unloaded.csv",
            "-o",
            tmp_path / "unloaded_results.csv",
            "--static",
            "--stature-m",
            "1.65",
            "--mass-kg",
            "60",
            "--sex",
            "female",
        ).returncode
        == 0
    )
    unloaded = pd.read_csv(tmp_path / "unloaded_results.csv")
    # the hand load adds (grip - GH) x F + M to the shoulder moment
    task = read_task_any(FIXTURES / "3dsspp" / "reach_metric.txt").task
    for i in range(len(task)):
        xyz = lambda t, stem, unit, i=i: t.loc[i, [f"{stem}_{a}_{unit}" for a in "xyz"]].to_numpy(float)
        arm = xyz(loaded, "grip_position", "m") - xyz(loaded, "gh_position", "m")
        expected = np.cross(arm, xyz(task, "hand_force", "N")) + xyz(task, "hand_moment", "Nm")
        np.testing.assert_allclose(
            xyz(loaded, "shoulder_moment", "Nm") - xyz(unloaded, "shoulder_moment", "Nm"), expected, atol=1e-9
        )


def test_results_as_opensim_storage_read_back(tmp_path, run):
    task = make_task(3, dt=0.5, shoulder_elevation_deg=[10, 40, 80], elbow_flexion_deg=30, hand_force_z_N=-20)
    task.to_csv(tmp_path / "task.csv", index=False)
    assert run("analyze", tmp_path / "task.csv", "-o", tmp_path / "r.csv", "--static").returncode == 0
    out = run("analyze", tmp_path / "task.csv", "-o", tmp_path / "r.sto", "--static")
    assert out.returncode == 0, out.stderr
    text = (tmp_path / "r.sto").read_text()
    table, header, notes = read_storage(tmp_path / "r.sto")
    assert notes == []
    assert "endheader\ntime\t" in text
    assert header["inDegrees"] == ("yes" if any(c.endswith("_deg") for c in table.columns) else "no")
    assert header["nRows"] == "3"
    pd.testing.assert_frame_equal(table, pd.read_csv(tmp_path / "r.csv"), rtol=1e-8, check_dtype=False)


def test_a_task_as_mot_converts_back_to_the_same_task(tmp_path):
    task = make_task(
        4, dt=0.1, shoulder_plane_of_elevation_deg=[0, 30, 60, 90], shoulder_elevation_deg=45, hand_force_y_N=5.0
    )
    write_table(task, tmp_path / "task.mot")
    assert detect_format(tmp_path / "task.mot") == "opensim"
    pd.testing.assert_frame_equal(read_task_any(tmp_path / "task.mot").task, task, check_dtype=False)
    # FMU-style names without units, in radians when inDegrees=no
    bare = tmp_path / "bare.mot"
    bare.write_text(
        "bare\ninDegrees=no\nendheader\ntime\tshoulder_plane_of_elevation\tshoulder_elevation\n"
        f"0\t0\t{np.pi / 4}\n0.1\t{np.pi / 6}\t{np.pi / 2}\n"
    )
    got = read_task_any(bare).task
    np.testing.assert_allclose(got.shoulder_elevation_deg, [45, 90])
    np.testing.assert_allclose(got.shoulder_plane_of_elevation_deg, [0, 30])


@pytest.mark.parametrize(
    "text, expected",
    [
        ("x\nendheader\n", "no column names after 'endheader'"),
        ("x\nendheader\nframe\ta\n1\t2\n", "line 3, field time: the first column is 'frame': expected 'time'"),
        ("x\nendheader\ntime\ta\n0\t1\n0.1\n", "line 5: 1 values, expected 2"),
        ("x\nendheader\ntime\ta\n0\tone\n", "line 4, field a: 'one' is not a number"),
        ("x\nnColumns=3\nendheader\ntime\ta\n0\t1\n", "line 4, field nColumns: the header says nColumns=3 but line 4"),
        ("x\nendheader\ntime\tknee_angle\n0\t1\n", "the columns are not task inputs"),
    ],
)
def test_malformed_storage_files(tmp_path, text, expected, run):
    path = tmp_path / "bad.mot"
    path.write_text(text)
    out = run("convert", path, "-o", tmp_path / "task.csv")
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1 and expected in out.stderr and str(path) in out.stderr


def test_undetectable_and_unknown_outputs(tmp_path, run):
    path = tmp_path / "mystery.dat"
    path.write_text("hello world\n")
    out = run("convert", path, "-o", tmp_path / "task.csv")
    assert out.returncode == 2 and "cannot tell the format from the content" in out.stderr
    out = run("convert", FIXTURES / "3dsspp" / "reach_metric.txt", "-o", tmp_path / "task.xlsx")
    assert out.returncode == 2 and "unknown output format '.xlsx'" in out.stderr


def test_format_override_and_bvh_output(tmp_path, run):
    batch = FIXTURES / "3dsspp" / "reach_metric.txt"
    out = run("convert", batch, "-o", tmp_path / "task.csv", "--format", "trc")
    assert out.returncode == 2 and "expected 'PathFileType'" in out.stderr
    out = run("convert", batch, "-o", tmp_path / "task.bvh")
    assert out.returncode == 0, out.stderr
    pd.testing.assert_frame_equal(
        read_task_any(tmp_path / "task.bvh").task.drop(columns="time_s"),
        read_task_any(batch)
        .task.drop(columns=["time_s"])
        .assign(
            **{
                c: 0.0
                for c in (
                    "hand_force_x_N",
                    "hand_force_y_N",
                    "hand_force_z_N",
                    "hand_moment_x_Nm",
                    "hand_moment_y_Nm",
                    "hand_moment_z_Nm",
                )
            }
        ),
        atol=1e-4,
        check_exact=False,
    )
