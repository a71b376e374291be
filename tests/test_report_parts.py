"""The report of a result read a part at a time (report.result): every number it prints is the number of the whole
table, computed here independently with numpy on the whole table (peaks, Jonsson's time levels with uneven frame
times, extremes, the frames beyond capacity), for parts of every size and across a Parquet file's row groups; the
charts' envelopes keep every bin's extremes across part boundaries."""

import shutil
import subprocess

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from support import make_task

import shoulder_fmu as sf
from shoulder_fmu import _native as nat
from shoulder_fmu import report
from shoulder_fmu import task as task_module
from shoulder_fmu.cli import main
from shoulder_fmu.errors import InputError
from shoulder_fmu.report import charts, summary
from shoulder_fmu.report.result import ResultParts, summarise

ACTIVATIONS = [f"activation_{m}" for m in nat.MUSCLES]


def time_levels(pct: np.ndarray, time: np.ndarray, level: float) -> np.ndarray:
    """Per column, the smallest value whose frames at or below it take at least ``level`` of the time, each frame
    weighing half the interval to each neighbour (Jonsson's amplitude probability distribution), by sorting."""
    step = np.diff(time)
    weights = np.r_[step / 2, 0.0] + np.r_[0.0, step / 2]
    weights /= weights.sum()
    out = []
    for column in pct.T:
        order = np.argsort(column, kind="stable")
        below = np.cumsum(weights[order])
        out.append(column[order][np.flatnonzero(below >= level - 1e-12)[0]])
    return np.array(out)


def synthetic_result(n: int, seed: int = 18) -> pd.DataFrame:
    """A result table of n frames at uneven times, with ties (activations on a 1 % grid, a held 12 %, a muscle
    that never pulls, one that is at 10 % exactly half the time) and frames beyond capacity."""
    rng = np.random.default_rng(seed)
    table = pd.DataFrame({"time_s": np.cumsum(rng.uniform(0.004, 0.03, n))})
    activation = rng.gamma(1.5, 0.08, (n, len(ACTIVATIONS)))
    activation[:, 0] = np.round(activation[:, 0], 2)
    activation[:, 1] = 0.12
    activation[:, 2] = 0.0
    activation[:, 3] = np.where(np.arange(n) % 2 == 0, 0.10, rng.uniform(0.0, 0.3, n))
    activation[n // 3, 4] = 1.35  # beyond capacity
    for name, column in zip(ACTIVATIONS, activation.T):
        table[name] = column
    for kind in ("", "static_"):
        for axis in "xyz":
            table[f"shoulder_{kind}moment_{axis}_Nm"] = rng.normal(0.0, 5.0, n)
    table["gh_force_N"] = rng.uniform(100.0, 900.0, n)
    table["gh_compression_N"] = 0.9 * table["gh_force_N"]
    table["gh_stability_margin"] = rng.uniform(-0.3, 1.0, n)
    for axis in "xyz":
        table[f"gh_force_{axis}_N"] = rng.normal(0.0, 300.0, n)
    table["capacity_exceeded"] = (activation.max(axis=1) > 1.0).astype(float)
    return table


def parts_of(table: pd.DataFrame, sizes) -> ResultParts:
    """The table read in consecutive parts of ``sizes`` rows (repeated), each part read anew on every pass."""
    cuts = np.cumsum([0, *np.resize(sizes, len(table))])
    cuts = [*cuts[cuts < len(table)], len(table)]
    return ResultParts(
        list(table.columns), lambda columns: (table[columns].iloc[a:b] for a, b in zip(cuts, cuts[1:])), "parts"
    )


@pytest.mark.parametrize("n, sizes", [(300, [1]), (4000, [7, 1, 997]), (4000, [2048]), (4000, [10_000])])
def test_a_result_in_parts_gives_the_numbers_of_the_whole_table(n, sizes):
    result = synthetic_result(n)
    time = result["time_s"].to_numpy()
    stats = summarise(parts_of(result, sizes), time, summary.TaskAxis("time", time), "margin")
    pct = 100.0 * result[ACTIVATIONS].to_numpy()
    assert np.array_equal(stats.peak_pct, pct.max(axis=0)) and np.array_equal(stats.peak_frame, pct.argmax(axis=0))
    for k, level in enumerate((0.5, 0.9)):
        assert np.array_equal(stats.time_levels[:, k], time_levels(pct, time, level)), level
    assert stats.time_levels[1].tolist() == [12.0, 12.0] and stats.time_levels[2].tolist() == [0.0, 0.0]
    assert stats.time_levels[3, 0] == 10.0  # held at 10 % every other frame: the median is that 10 %, exactly
    moment = np.linalg.norm(result[summary.MOMENT_COLUMNS].to_numpy(), axis=1)
    margin = result["gh_stability_margin"].to_numpy()
    expected = {
        "moment": (moment.max(), moment.argmax()),
        "gh": (result["gh_force_N"].max(), result["gh_force_N"].argmax()),
        "activation": (result[ACTIVATIONS].to_numpy().max(), result[ACTIVATIONS].to_numpy().max(axis=1).argmax()),
        "margin": (margin.min(), margin.argmin()),
    }
    assert {rule: (e.value, e.frame) for rule, e in stats.extremes.items()} == expected
    assert stats.critical == (margin.argmin(), "margin") and stats.shown == margin.argmin()
    assert stats.shown_row.equals(result.iloc[margin.argmin()])
    beyond = np.flatnonzero(result["capacity_exceeded"].to_numpy() > 0.5)
    assert stats.beyond_capacity == (len(beyond), beyond[0]) and n // 3 in beyond
    gh = np.linalg.norm(result[["gh_force_x_N", "gh_force_y_N", "gh_force_z_N"]].to_numpy(), axis=1)
    assert stats.largest_gh_force_N == gh.max() and stats.margin_high == margin.max()
    assert stats.rows == n and np.array_equal(stats.lines[ACTIVATIONS[0],][1], pct[:, 0])  # short: every point


def test_a_result_at_other_times_is_refused_naming_the_rows():
    result = synthetic_result(300)
    time = result["time_s"].to_numpy()
    held = result.assign(time_s=0.0)  # no frame would weigh anything
    with pytest.raises(InputError, match="300 result rows for 300 task frames, or different times"):
        summarise(parts_of(held, [64]), time, summary.TaskAxis("time", time))
    with pytest.raises(InputError, match="299 result rows for 300 task frames"):
        summarise(parts_of(result.iloc[:299], [64]), time, summary.TaskAxis("time", time))
    bad = result.copy()
    bad.loc[130, "gh_force_N"] = np.inf
    with pytest.raises(InputError, match="parts row 130, field gh_force_N: NaN or infinite"):
        summarise(parts_of(bad, [64]), time, summary.TaskAxis("time", time))


def test_the_time_levels_weigh_each_frame_by_its_share_of_the_time():
    """Frames 0.1 s apart but for a 3 s gap: the frames either side of it hold 1.55 s each of the task's 5 s. In
    order of value: frames 0-9 (0-0.9, 0.95 s), frame 10 (1.0, up to 2.5 s: the median, on the level exactly),
    frames 12-21 (1.3-2.2, 0.1 s each: 60 % at 1.7), frame 11 (50, the 90 % level); in parts of 4-5 frames."""
    time = np.r_[np.arange(11) * 0.1, 4.0 + np.arange(11) * 0.1]
    values = np.where(np.arange(len(time)) == 11, 50.0, np.r_[np.arange(11), np.arange(11, 22) + 1] / 10.0)[:, None]
    levels = summary.TimeLevels(1, (0.5, 0.9, 0.6))
    while not levels.done:
        for part in np.array_split(np.arange(len(time)), 5):
            before = time[part[0] - 1] if part[0] else None
            after = time[part[-1] + 1] if part[-1] + 1 < len(time) else None
            levels.add(values[part], summary.time_weights(time[part], before, after))
        levels.next_pass()
    assert levels.values()[0].tolist() == [1.0, 50.0, 1.7]
    assert [time_levels(values, time, level)[0] for level in (0.5, 0.9, 0.6)] == [1.0, 50.0, 1.7]


def test_negative_values_and_zeros_keep_their_order():
    values = np.array([[-2.5], [-0.0], [0.0], [1e-300], [-1e-300], [3.0], [-7.0]])
    time = np.arange(7.0)
    for level in (0.05, 0.2, 0.35, 0.5, 0.65, 0.8, 0.95):
        levels = summary.TimeLevels(1, (level,))
        while not levels.done:
            levels.add(values, summary.time_weights(time))
            levels.next_pass()
        assert levels.values()[0, 0] == time_levels(values, time, level)[0], level


def test_an_envelope_in_parts_keeps_every_bins_extremes_and_gaps():
    rng = np.random.default_rng(3)
    x = np.arange(50_017) * 0.01
    y = np.cumsum(rng.normal(size=x.size))
    y[20_000:20_050] = np.nan
    line = charts.Envelope(len(x), bins=700)
    for part in np.array_split(np.arange(len(x)), 37):
        line.add(x[part], y[part])
    ex, ey = line.points()
    size = -(-len(x) // 700)
    assert np.all(np.diff(ex) > 0) and np.array_equal(ey, y[np.searchsorted(x, ex)], equal_nan=True)
    for start in range(0, len(x) // size * size, size):
        bin_ = y[start : start + size]
        if np.isfinite(bin_).any():
            assert np.nanmin(bin_) in ey and np.nanmax(bin_) in ey
    tail = np.arange(len(x) // size * size, len(x))
    assert np.array_equal(ex[-len(tail) :], x[tail]) and np.isnan(ey).any()
    assert len(ex) <= 3 * 700 + size


# ---- the PDF of a result file in many row groups -----------------------------------------------------------------


def table_rows(text: str) -> dict[str, list[str]]:
    """The muscle table of the PDF text: element -> [peak, time, median, 90 % level, flag words...]."""
    rows = {}
    for line in text.splitlines():
        words = line.split()
        if len(words) > 5 and words[0].isdigit() and int(words[0]) <= len(nat.MUSCLES):
            name = summary.display_name(nat.MUSCLES[int(words[0]) - 1])
            if " ".join(words[1:]).startswith(name):
                rows[name] = words[1 + len(name.split()) :]
    return rows


@pytest.mark.skipif(shutil.which("pdftotext") is None, reason="poppler-utils (pdftotext) not installed")
def test_the_report_of_a_result_file_in_many_row_groups_prints_the_whole_tables_numbers(tmp_path, monkeypatch):
    """A static 2,400-frame task at uneven times (4-30 ms apart), judged as sustained work: the report of its result
    file (row groups of 997 rows, read in parts of 640) prints each muscle's peak, its time, median and 90 % level
    and flag, and the findings' extremes, as numpy computes them on the whole table; so does the same result as a
    CSV file (read in parts of 640 lines)."""
    n = 2400
    rng = np.random.default_rng(5)
    time = np.cumsum(rng.uniform(0.004, 0.03, n))
    phase = np.cumsum(rng.uniform(0.0, 0.02, n))
    task = make_task(
        n,
        shoulder_elevation_deg=60 + 40 * np.sin(phase),
        shoulder_plane_of_elevation_deg=50 + 20 * np.cos(phase),
        elbow_flexion_deg=60 + 30 * np.sin(2 * phase),
        hand_force_z_N=-20 - 30 * (np.sin(phase / 3) > 0),
    )
    task["time_s"] = time
    task.to_csv(tmp_path / "task.csv", index=False)
    result = sf.analyze(task, sf.Subject.percentile("50M"), sf.Options(dynamics=False))
    result["activation_trapezius_2"] = np.where(np.arange(n) % 3 > 0, 0.10, rng.uniform(0.0, 0.09, n))  # at 10 % mostly
    pq.write_table(pa.Table.from_pandas(result, preserve_index=False), tmp_path / "result.parquet", row_group_size=997)
    assert pq.ParquetFile(tmp_path / "result.parquet").num_row_groups == 3
    monkeypatch.setattr(task_module, "PART_ROWS", 640)
    command = ["report", str(tmp_path / "result.parquet"), "--task", str(tmp_path / "task.csv"), "--static"]
    options = ["--work-period-h", "8", "--size", "420x300", "--subject", "50M"]
    assert main([*command, "-o", str(tmp_path / "parts.pdf"), *options]) == 0
    text = subprocess.run(
        ["pdftotext", "-layout", str(tmp_path / "parts.pdf"), "-"], check=True, capture_output=True, text=True
    ).stdout

    pct = 100.0 * result[ACTIVATIONS].to_numpy()
    median, level90 = time_levels(pct, time, 0.5), time_levels(pct, time, 0.9)
    rows = table_rows(text)
    assert len(rows) == len(nat.MUSCLES)
    for k, muscle in enumerate(nat.MUSCLES):
        peak = pct[:, k].max()
        at = f"{time[pct[:, k].argmax()]:.2f}" if peak >= 0.05 else "—"
        flag = (
            "over capacity"
            if peak > 100
            else "high"
            if level90[k] >= 70 or median[k] >= 14
            else "caution"
            if level90[k] >= 50 or median[k] >= 10
            else ""
        )
        words = rows[summary.display_name(muscle)]
        assert words[:4] == [f"{peak:.1f}", at, f"{median[k]:.1f}", f"{level90[k]:.1f}"], muscle
        assert " ".join(words[4:]).startswith(flag) and (flag or len(words) == 4), (muscle, words)
    assert rows["trapezius II"][2:6] == ["10.0", "10.0", "caution", "median"]  # the median on the limit, exactly

    words = " ".join(text.split())
    moment = np.linalg.norm(result[summary.MOMENT_COLUMNS].to_numpy(), axis=1)
    gh, margin = result["gh_force_N"].to_numpy(), result["gh_stability_margin"].to_numpy()
    for line in (
        f"Largest external shoulder moment: {moment.max():.1f} N·m at t = {time[moment.argmax()]:.2f} s.",
        f"Peak GH contact force: {gh.max():.0f} N at t = {time[gh.argmax()]:.2f} s.",
        f"Smallest GH stability margin: {margin.min():.2f} at t = {time[margin.argmin()]:.2f} s",
        f"Critical frame, the frame of the peak GH contact force (--critical moment, --critical activation, "
        f"--critical margin choose another rule): t = {time[gh.argmax()]:.2f} s (frame {gh.argmax()})",
        f"GH force {gh.max():.0f} N",
    ):
        assert line in words, line
    beyond = np.flatnonzero(result["capacity_exceeded"].to_numpy() > 0.5)
    assert (
        f"Frames beyond the worker's capacity: {len(beyond)} of {n}" in words
        if len(beyond)
        else "Every frame is within the worker's muscle capacity." in words
    )
    # the same result as CSV, read in parts by pandas, and the whole table in memory say the same
    result.to_csv(tmp_path / "result.csv", index=False)
    command[1] = str(tmp_path / "result.csv")
    assert main([*command, "-o", str(tmp_path / "csv.pdf"), *options]) == 0
    as_csv = subprocess.run(
        ["pdftotext", "-layout", str(tmp_path / "csv.pdf"), "-"], check=True, capture_output=True, text=True
    ).stdout
    assert as_csv == text
    report.build_report(
        task,
        result,
        sf.Subject.percentile("50M"),
        sf.Options(dynamics=False),
        tmp_path / "whole.pdf",
        report.ReportInfo(task_name="result", work_period_h=8.0),
        picture_size=(420, 300),
    )
    whole = subprocess.run(
        ["pdftotext", "-layout", str(tmp_path / "whole.pdf"), "-"], check=True, capture_output=True, text=True
    ).stdout
    assert whole == text
