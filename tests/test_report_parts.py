"""The report of a result read a part at a time (report.result): every number it prints is the number of the whole
table, computed here independently with numpy on the whole table (peaks, Jonsson's time levels with uneven frame
times, extremes, the frames beyond capacity), for parts of every size and across a Parquet file's row groups; the
charts' envelopes keep every bin's extremes across part boundaries."""

import dataclasses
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
from shoulder_fmu import analysis, render, report
from shoulder_fmu import task as task_module
from shoulder_fmu.cli import main
from shoulder_fmu.errors import InputError
from shoulder_fmu.formats import open_task
from shoulder_fmu.report import charts, summary
from shoulder_fmu.report.result import ResultParts, summarise
from shoulder_fmu.report.task_table import TaskTable, spool
from shoulder_fmu.task import checked_task, validate_chunks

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


def task_at(time: np.ndarray) -> TaskTable:
    """A task whose frames are at ``time``."""
    return TaskTable.of_table(make_task(len(time)).assign(time_s=time))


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
    task = task_at(time)
    stats = summarise(parts_of(result, sizes), task, task.survey.axis(), "margin")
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
    task = task_at(result["time_s"].to_numpy())
    axis = task.survey.axis()
    held = result.assign(time_s=0.0)  # no frame would weigh anything
    with pytest.raises(InputError, match="300 result rows for 300 task frames, or different times"):
        summarise(parts_of(held, [64]), task, axis)
    with pytest.raises(InputError, match="299 result rows for 300 task frames"):
        summarise(parts_of(result.iloc[:299], [64]), task, axis)
    bad = result.copy()
    bad.loc[130, "gh_force_N"] = np.inf
    with pytest.raises(InputError, match="parts row 130, field gh_force_N: NaN or infinite"):
        summarise(parts_of(bad, [64]), task, axis)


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


# ---- the report of a task read in parts --------------------------------------------------------------------------


def reaching_task(n: int, fast_at: int) -> pd.DataFrame:
    """A dynamic task at 100 Hz: a fast reach (80 deg of elevation in 0.3 s, 500 deg/s at its middle) centred on
    frame ``fast_at``, slower movement of the other joints, a hand load of 20, 30 or 40 N, changing every second."""
    t = np.arange(n) * 0.01
    s = np.clip((t - (fast_at * 0.01 - 0.15)) / 0.3, 0.0, 1.0)
    return make_task(
        n,
        shoulder_elevation_deg=30 + 80 * (10 * s**3 - 15 * s**4 + 6 * s**5) + 10 * np.sin(t),
        shoulder_plane_of_elevation_deg=60 + 30 * np.sin(t / 1.5),
        elbow_flexion_deg=60 + 20 * np.sin(2 * t),
        trunk_flexion_deg=10 * np.sin(t / 4),
        hand_force_z_N=-(20 + 10 * (np.floor(t) % 3)),
    )


def report_of(task: TaskTable, result: ResultParts, options, frame=None):
    """What the report takes from a task and its result: its numbers, its axis, the frames it names and the state
    of the frame it pictures (``report.render_frame``'s, drawn small)."""
    stats = summarise(result, task, task.survey.axis(), frame=frame)
    axis, frames = report.pick_frames(task, stats, options)
    drawn = []
    posed_states = render.posed_states
    render.posed_states = lambda *args: drawn.extend(posed_states(*args)) or drawn
    try:
        report.render_frame(frames, stats, sf.Subject.percentile("50M"), options, size=(160, 120))
    finally:
        render.posed_states = posed_states
    return stats, axis, frames, drawn[0]


def same(a, b) -> bool:
    """Equal, bit for bit, through dicts, tuples, Series and arrays."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, pd.Series):
        return a.equals(b)
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b)
    return a == b


@pytest.mark.parametrize("frame", [None, 1023, 1024, 1025])
def test_a_task_read_in_many_small_parts_gives_the_report_of_the_whole_table(tmp_path, monkeypatch, frame):
    """A dynamic task of 1,500 frames, its file read in parts of 64 frames (kept as read in a scratch file, read
    back in parts), beside its result in parts of 64: every number of the report, the axis' values and the rows of
    the frames it names are those of the whole table in memory, bit for bit; the picture's native inputs (the
    posture filtered over the whole recording: at a frame it depends on its neighbours) are the whole task's to
    within rounding (the posture's 1e-16 rad, its second differences over 0.01 s 1e-11), and so is what is drawn.
    Pictured: the critical frame, or a frame in the fast reach on either side of a part boundary (1024 = 16 x 64)."""
    n, options = 1500, sf.Options()
    reaching_task(n, fast_at=1024).to_csv(tmp_path / "task.csv", index=False)
    task = pd.read_csv(tmp_path / "task.csv")  # the numbers as the file has them
    result = sf.analyze(task, sf.Subject.percentile("50M"), options)
    whole_stats, whole_axis, whole_frames, whole_drawn = report_of(
        TaskTable.of_table(task), ResultParts.of_table(result), options, frame
    )

    monkeypatch.setattr(task_module, "PART_ROWS", 64)
    read = open_task(tmp_path / "task.csv")
    kept = spool(validate_chunks(read, "task.csv", read.header_lines), tmp_path / "kept.arrow", "task.csv")
    assert [len(part) for _, part in kept.parts(["time_s"])] == [64] * (n // 64) + [n % 64]
    stats, axis, frames, drawn = report_of(kept, parts_of(result, [64]), options, frame)

    assert stats.shown == (frame if frame is not None else stats.critical[0])
    for field in dataclasses.fields(stats):
        assert same(getattr(stats, field.name), getattr(whole_stats, field.name)), field.name
    assert axis == whole_axis and axis.kind == "time" and stats.shown in axis.known
    assert set(stats.peak_frame) | {stats.shown, stats.critical[0]} <= set(axis.known)
    pd.testing.assert_frame_equal(frames.rows, whole_frames.rows)
    assert frames.largest_hand_load_N == whole_frames.largest_hand_load_N == 40.0
    # the whole table's inputs are those of analyze (the whole recording filtered at once); in parts, within rounding
    whole_inputs = analysis.core_inputs(checked_task(task), options)[frames.rows.index]
    assert np.array_equal(whole_frames.inputs, whole_inputs)
    np.testing.assert_allclose(frames.inputs, whole_inputs, rtol=0, atol=1e-9)  # accelerations: 1e-11
    assert np.abs(whole_inputs[:, nat.NIN : nat.NIN + nat.NQ]).max() > 5.0  # rad/s: the reach is fast
    for field in dataclasses.fields(drawn):
        ours, theirs = getattr(drawn, field.name), getattr(whole_drawn, field.name)
        if field.name == "muscle_paths":
            assert all(np.allclose(p, q, rtol=0, atol=1e-12) for p, q in zip(ours, theirs, strict=True))
        elif isinstance(ours, np.ndarray):
            np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-12, err_msg=field.name)  # m, and rotations
        else:
            assert ours == theirs, field.name


@pytest.mark.skipif(shutil.which("pdftotext") is None, reason="poppler-utils (pdftotext) not installed")
def test_the_report_of_a_task_alone_in_parts_prints_what_the_whole_tables_report_prints(tmp_path, monkeypatch):
    """`report TASK` (analysed first, a part at a time, from the task kept as it was read) with parts of 64
    frames: the PDF's text of the task and its result reported whole, in memory."""
    options = ["--size", "160x120", "--frame", "1025"]
    reaching_task(1500, fast_at=1024).to_csv(tmp_path / "task.csv", index=False)
    task = pd.read_csv(tmp_path / "task.csv")
    subject = sf.Subject.percentile("50M")
    report.build_report(
        task,
        sf.analyze(task, subject),
        subject,
        sf.Options(),
        tmp_path / "whole.pdf",
        report.ReportInfo(task_name="task"),
        picture_size=(160, 120),
        frame=1025,
    )
    monkeypatch.setattr(task_module, "PART_ROWS", 64)
    assert main(["report", str(tmp_path / "task.csv"), "-o", str(tmp_path / "parts.pdf"), *options]) == 0
    text = [
        subprocess.run(["pdftotext", "-layout", str(tmp_path / f), "-"], check=True, capture_output=True).stdout
        for f in ("parts.pdf", "whole.pdf")
    ]
    assert b"Frame 1025: t = 10.25 s" in text[0] and text[0] == text[1]


def test_a_bad_field_late_in_a_task_read_in_parts_is_named_by_its_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(task_module, "PART_ROWS", 64)
    lines = reaching_task(500, fast_at=250).to_csv(index=False).splitlines()
    fields = lines[402].split(",")
    fields[7] = "ninety"  # elbow_flexion_deg of the row on line 403
    lines[402] = ",".join(fields)
    (tmp_path / "task.csv").write_text("\n".join(lines) + "\n")
    assert main(["report", str(tmp_path / "task.csv"), "-o", str(tmp_path / "job.pdf")]) != 0
    assert "task.csv, line 403, field elbow_flexion_deg: 'ninety' is not a finite number" in capsys.readouterr().err
    assert not (tmp_path / "job.pdf").exists()


def test_a_task_with_other_columns_is_reported_when_they_are_to_be_left_out(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(task_module, "PART_ROWS", 64)
    reaching_task(300, fast_at=150).assign(note_x=1.0).to_csv(tmp_path / "task.csv", index=False)
    command = ["report", str(tmp_path / "task.csv"), "-o", str(tmp_path / "job.pdf"), "--size", "160x120"]
    assert main(command) != 0 and "field note_x: unknown column" in capsys.readouterr().err
    assert main([*command, "--ignore-extra-columns"]) == 0 and (tmp_path / "job.pdf").stat().st_size > 10_000
    assert "column(s) note_x are not task columns: left out" in capsys.readouterr().err


@pytest.mark.parametrize("parts", [1, 3, 7])
def test_the_survey_of_a_task_in_parts_finds_the_axis_of_the_whole_table(parts):
    """The axis found a part at a time is the one of the whole table: a motion in time when the median interval
    is at most 0.25 s (an even number of intervals, half of them short: the middle two's mean decides, on the
    limit exactly too), a load sweep, separate postures."""
    short, long = [0.1] * 5, [0.5] * 5
    tasks = {
        "time": make_task(11).assign(time_s=np.cumsum([0.0, *short, *long])),  # middle two 0.1, 0.5: 0.3
        "frame": make_task(11).assign(time_s=np.cumsum([0.0, *[0.2] * 5, *[0.31] * 5])),  # (0.2 + 0.31) / 2
        "on the limit": make_task(11).assign(time_s=np.cumsum([0.0, *[0.125] * 5, *[0.375] * 5])),
        "load": make_task(11, dt=1.0, hand_force_z_N=-np.arange(11.0), shoulder_elevation_deg=30.0),
    }
    for name, task in tasks.items():
        steps = np.diff(task["time_s"].to_numpy())
        survey = summary.TaskSurvey()
        for part in np.array_split(np.arange(len(task)), parts):
            survey.add(task.iloc[part])
        expected = "load" if name == "load" else "time" if np.median(steps) <= summary.SAMPLED_STEP_S else "frame"
        assert survey.axis().kind == expected == summary.task_axis(task).kind, name
    assert [summary.task_axis(t).kind for t in tasks.values()] == ["frame", "frame", "time", "load"]
