"""The command line on task files: results, and one clear error line with exit code 2 for bad input."""

import pathlib
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from support import make_task

# the console script pyproject.toml declares, as a user runs it
CLI = [str(pathlib.Path(sys.executable).with_name("shoulder-fmu"))]


def run(*args, cwd=None):
    return subprocess.run(CLI + [str(a) for a in args], capture_output=True, text=True, cwd=cwd)


def test_help_lists_the_commands():
    out = run("--help")
    assert out.returncode == 0 and "analyze" in out.stdout


def test_analyze_writes_one_result_row_per_frame(tmp_path):
    task = make_task(n=20, shoulder_elevation_deg=np.linspace(10, 60, 20), hand_force_z_N=-20)
    task.to_csv(tmp_path / "task.csv", index=False)
    out = run("analyze", tmp_path / "task.csv", "-o", tmp_path / "r.csv", "--subject", "5F", "--static")
    assert out.returncode == 0, out.stderr
    result = pd.read_csv(tmp_path / "r.csv")
    assert len(result) == 20
    for column in ("time_s", "shoulder_force_x_N", "shoulder_moment_y_Nm", "elbow_moment_x_Nm", "wrist_moment_z_Nm"):
        assert column in result.columns
    np.testing.assert_allclose(result.time_s, task.time_s)
    out = run("analyze", tmp_path / "task.csv", "-o", tmp_path / "r.parquet", "--stature-m", "1.8", "--mass-kg", "85")
    assert out.returncode == 0, out.stderr
    assert len(pd.read_parquet(tmp_path / "r.parquet")) == 20


def write(tmp_path, text, name="task.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


GOOD_HEADER = "time_s,shoulder_plane_of_elevation_deg,shoulder_elevation_deg,hand_force_z_N\n"


@pytest.mark.parametrize(
    "text, expected",
    [
        ("", "the file is empty"),
        (GOOD_HEADER, "no rows"),
        (GOOD_HEADER + "0,0,30,-10\n0.01,0,nan,-10\n", "line 3, field shoulder_elevation_deg: is empty"),
        (
            GOOD_HEADER + "0,0,30,-10\n0.01,0,abc,-10\n",
            "line 3, field shoulder_elevation_deg: 'abc' is not a finite number",
        ),
        ("time_s,shoulder_elevation_deg\n0,10\n", "missing column(s) shoulder_plane_of_elevation_deg"),
        (
            "time_s,shoulder_plane_of_elevation_deg,shoulder_elevation_rad\n0,0,1\n",
            "field shoulder_elevation_rad: unknown column: did you mean 'shoulder_elevation_deg'? (units are part",
        ),
        (
            "time_s,shoulder_plane_of_elevation_deg,shoulder_elevation_deg,hand_force_z_lbf\n0,0,1,2\n",
            "field hand_force_z_lbf: unknown column: did you mean 'hand_force_z_N'?",
        ),
        (
            GOOD_HEADER + "0,0,30,-10\n0.01,0,250,-10\n",
            "line 3, field shoulder_elevation_deg: 250 deg is outside the supported range [0, 180] deg",
        ),
        (GOOD_HEADER + "0,0,30,-10\n0,0,31,-10\n", "line 3, field time_s: time must increase"),
        ("time_s,shoulder_plane_of_elevation_deg,shoulder_elevation_deg,side\n0,0,10,both\n", "field side"),
    ],
)
def test_bad_task_files_give_one_clear_line_and_exit_code_2(tmp_path, text, expected):
    path = write(tmp_path, text)
    out = run("analyze", path, "-o", tmp_path / "r.csv")
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert expected in lines[0]
    assert str(path) in lines[0]
    assert not (tmp_path / "r.csv").exists()


def test_binary_garbage_and_missing_files(tmp_path):
    path = tmp_path / "task.csv"
    path.write_bytes(bytes(range(256)) * 4)
    out = run("analyze", path, "-o", tmp_path / "r.csv")
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
    out = run("analyze", tmp_path / "nope.csv", "-o", tmp_path / "r.csv")
    assert out.returncode == 2 and "file not found" in out.stderr


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--stature-m", "17", "--mass-kg", "80"], "stature = 17 m is outside"),
        (["--stature-m", "1.7"], "--stature-m and --mass-kg go together"),
        (["--subject", "42X"], "unknown percentile"),
    ],
)
def test_bad_subjects(tmp_path, args, expected):
    make_task(shoulder_elevation_deg=30).to_csv(tmp_path / "task.csv", index=False)
    out = run("analyze", tmp_path / "task.csv", "-o", tmp_path / "r.csv", *args)
    assert out.returncode == 2 and expected in out.stderr
