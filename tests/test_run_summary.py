"""What `analyze` and `batch` tell the user after a run (frames, frames beyond capacity and where, the most loaded
muscle, peak GH force, lowest stability margin), and the integer columns being integers in every result file."""

import pathlib
import subprocess
import sys

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from support import make_task

from shoulder_fmu import _native as nat
from shoulder_fmu.analysis import INTEGER_COLUMNS, OUTPUT_COLUMNS
from shoulder_fmu.formats.opensim import read_storage
from shoulder_fmu.run_summary import RunSummary

CLI = [str(pathlib.Path(sys.executable).with_name("shoulder-fmu"))]
COLUMN = {c: i for i, c in enumerate(OUTPUT_COLUMNS)}


def run(*args):
    return subprocess.run(CLI + [str(a) for a in args], capture_output=True, text=True)


def outputs(n: int, seed: int = 0) -> np.ndarray:
    """Random outputs in table units with the summary's columns in their ranges."""
    rng = np.random.default_rng(seed)
    out = rng.uniform(0, 1, (n, len(OUTPUT_COLUMNS)))
    out[:, COLUMN["gh_force_N"]] = rng.uniform(100, 900, n)
    out[:, COLUMN["gh_stability_margin"]] = rng.uniform(-0.2, 1.0, n)
    out[:, COLUMN["capacity_exceeded"]] = 0
    out[:, COLUMN["solver_status"]] = 0
    return out


def test_frames_beyond_capacity_are_named_by_their_ranges():
    out = outputs(10)
    out[[2, 3, 7], COLUMN["capacity_exceeded"]] = 1
    out[:, COLUMN["activation_supraspinatus"]] = 0.2
    out[3, COLUMN["activation_supraspinatus"]] = 1.27  # the peak, at t = 0.3 s
    out[5, COLUMN["gh_force_N"]] = 2000.0
    out[:, COLUMN["gh_stability_margin"]] = 0.5
    out[8, COLUMN["gh_stability_margin"]] = -0.25
    out[4, COLUMN["solver_status"]] = 1
    s = RunSummary.of_outputs(out, 0.1 * np.arange(10))
    assert s.exceeded == ((2, 3, 0.2, 0.30000000000000004), (7, 7, 0.7000000000000001, 0.7000000000000001))
    assert s.exceeded_frames == 3 and s.unsolved == 1
    text = "\n".join(s.lines())
    assert "frames analysed: 10 (t = 0.00–0.90 s)" in text
    assert "beyond the worker's capacity: 3 of 10 frames, t = 0.20–0.30 s (frames 2–3), t = 0.70 s (frame 7)" in text
    assert "most loaded muscle: supraspinatus, 127.0 % of capacity at t = 0.30 s" in text
    assert "peak GH contact force: 2000 N at t = 0.50 s" in text
    assert "lowest GH stability margin: -0.25 at t = 0.80 s (OUTSIDE the stability cone" in text
    assert "did not converge: 1" in text
    assert "3 of 10 frames beyond the worker's capacity" in s.warnings()[0]
    out[:, COLUMN["capacity_exceeded"]] = 0
    assert RunSummary.of_outputs(out, 0.1 * np.arange(10)).warnings() == []


@pytest.mark.parametrize("cuts", [[5], [1, 2, 9], [3, 4, 5, 6]])
def test_chunks_combined_in_order_give_the_summary_of_the_whole(cuts):
    """A long recording analysed in parts: the summaries of the parts, combined, are the summary of the whole,
    including a range beyond capacity that crosses a cut."""
    out, t = outputs(12, seed=len(cuts)), 0.05 * np.arange(12)
    out[[3, 4, 5, 6, 10], COLUMN["capacity_exceeded"]] = 1
    whole = RunSummary.of_outputs(out, t)
    bounds = [0, *cuts, len(out)]
    parts = [RunSummary.of_outputs(out[a:b], t[a:b], first_frame=a) for a, b in zip(bounds, bounds[1:])]
    combined = parts[0]
    for part in parts[1:]:
        combined = combined.then(part)
    assert combined == whole
    assert [r[:2] for r in whole.exceeded] == [(3, 6), (10, 10)]


def test_analyze_says_when_the_load_is_beyond_capacity(tmp_path):
    """2000 N in the hand: the summary and a warning name the frame; the numbers are those of the file."""
    make_task(1, shoulder_elevation_deg=30.0, hand_force_z_N=-2000.0).to_csv(tmp_path / "heavy.csv", index=False)
    done = run("analyze", tmp_path / "heavy.csv", "-o", tmp_path / "heavy_results.csv")
    assert done.returncode == 0, done.stderr
    result = pd.read_csv(tmp_path / "heavy_results.csv")
    assert result.capacity_exceeded.iloc[0] == 1
    assert "beyond the worker's capacity: 1 of 1 frames, t = 0.00 s (frame 0)" in done.stdout
    assert "warning: 1 of 1 frames beyond the worker's capacity" in done.stderr
    activation = result[[f"activation_{m}" for m in nat.MUSCLES]].iloc[0]
    top = activation.idxmax().removeprefix("activation_").replace("_", " ")
    assert f"most loaded muscle: {top.split(' ')[0]}" in done.stdout
    assert f"{100 * activation.max():.1f} % of capacity" in done.stdout
    assert f"peak GH contact force: {result.gh_force_N.iloc[0]:.0f} N" in done.stdout


def test_analyze_of_a_raise_within_capacity(tmp_path):
    n = 41
    make_task(
        n,
        dt=0.05,
        shoulder_elevation_deg=np.linspace(10, 90, n),
        shoulder_plane_of_elevation_deg=45.0,
        hand_force_z_N=-20.0,
    ).to_csv(tmp_path / "raise.csv", index=False)
    done = run("analyze", tmp_path / "raise.csv", "-o", tmp_path / "r.parquet")
    assert done.returncode == 0, done.stderr
    result = pd.read_parquet(tmp_path / "r.parquet")
    assert "frames analysed: 41 (t = 0.00–2.00 s)" in done.stdout
    assert "beyond the worker's capacity: no frame" in done.stdout and "warning" not in done.stderr
    m = int(result.gh_stability_margin.idxmin())
    assert (
        f"lowest GH stability margin: {result.gh_stability_margin.iloc[m]:.2f} at t = {result.time_s.iloc[m]:.2f} s"
    ) in done.stdout


def test_integer_columns_are_integers_in_csv_parquet_and_sto(tmp_path):
    make_task(3, shoulder_elevation_deg=[20.0, 40.0, 60.0], hand_force_z_N=[-10.0, -30.0, -2000.0]).to_csv(
        tmp_path / "task.csv", index=False
    )
    for suffix in (".csv", ".parquet", ".sto"):
        assert run("analyze", tmp_path / "task.csv", "-o", tmp_path / f"r{suffix}").returncode == 0
    assert set(INTEGER_COLUMNS) == {"capacity_exceeded", "frame_status", "solver_status", "solver_iterations"}
    parquet = pq.read_schema(tmp_path / "r.parquet")
    csv = pd.read_csv(tmp_path / "r.csv")
    for column in INTEGER_COLUMNS:
        assert str(parquet.field(column).type) == "int64", column
        assert csv[column].dtype == np.int64, column
    assert list(csv.capacity_exceeded) == [0, 0, 1]
    # the OpenSim file has the same columns, the integer ones written as integers
    sto, _, _ = read_storage(tmp_path / "r.sto")
    lines = (tmp_path / "r.sto").read_text().splitlines()
    header = lines.index("endheader") + 1
    names = lines[header].split("\t")
    for row in lines[header + 1 :]:
        cells = dict(zip(names, row.split("\t")))
        for column in INTEGER_COLUMNS:
            assert cells[column].lstrip("-").isdigit(), (column, cells[column])
    np.testing.assert_array_equal(sto.capacity_exceeded, csv.capacity_exceeded)
    # (a float column that is all whole numbers, e.g. a force of 0 N throughout, reads back from CSV as int64)
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "r.parquet"), csv, check_exact=False, rtol=1e-8, check_dtype=False
    )


def test_batch_results_and_summary(tmp_path):
    tasks = tmp_path / "tasks"
    tasks.mkdir()
    make_task(2, shoulder_elevation_deg=30.0, hand_force_z_N=-20.0).to_csv(tasks / "light.csv", index=False)
    make_task(2, shoulder_elevation_deg=30.0, hand_force_z_N=[-20.0, -2000.0]).to_csv(tasks / "heavy.csv", index=False)
    done = run("batch", tasks, "-o", tmp_path / "out", "--subject", "50M", "-j", "1", "--no-progress")
    assert done.returncode == 0, done.stderr
    index = pd.read_csv(tmp_path / "out" / "index.csv")
    heavy = index.set_index("task").loc["heavy.csv"]
    assert heavy.capacity_exceeded_frames == 1
    assert "frames analysed: 4 in 2 runs" in done.stdout
    assert "runs beyond the worker's capacity: 1 of 2: task heavy.csv, subject 50M (1 of 2 frames)" in done.stdout
    assert f"peak GH contact force: {index.max_gh_force_N.max():.0f} N (task heavy.csv, subject 50M)" in done.stdout
    result = pq.read_schema(tmp_path / "out" / heavy.result)
    assert all(str(result.field(c).type) == "int64" for c in INTEGER_COLUMNS)
