"""Long recordings a part at a time (docs/streaming.md): the filter, the derivatives and the analysis give the
numbers of the whole recording. The oracle is scipy's filtfilt on the whole signal."""

import os
import pathlib
import re
import sys

import numpy as np
import pandas as pd
import pytest
from scipy import signal
from support import TextStream, dask_cluster, make_task

import shoulder_fmu as sf
from shoulder_fmu import _native as nat
from shoulder_fmu.analysis import PERIODIC, InputStream, analyze_chunks
from shoulder_fmu.model import Options
from shoulder_fmu.motion import PostureStream, lookahead_frames, posture_derivatives

DT = 1 / 128  # s: a binary fraction, so every interval is exactly DT and the oracle designs the same filter


def wrap(angle):
    return np.pi - np.mod(np.pi - angle, 2 * np.pi)


def minimum_jerk(t, start, duration):
    s = np.clip((t - start) / duration, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def recording(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(times, angles in rad): a slow drift, noise, a fast 0.3 s reach (over 500 deg/s) centred on 23.4 s (frame 3000),
    and in column 1 a periodic angle that winds on across +-180 deg."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    q = np.column_stack(
        [
            0.6 * np.sin(2 * np.pi * t / 7.0) + 1.6 * minimum_jerk(t, 3000 * DT - 0.15, 0.3) + rng.normal(0, 0.005, n),
            wrap(0.9 * t + 0.3 * np.sin(2 * np.pi * t / 3.0) + rng.normal(0, 0.005, n)),
            np.cumsum(rng.normal(0, 0.01, n)) * 0.1,
        ]
    )
    return t, q


def filtfilt_whole(q, periodic, cutoff_hz=6.0):
    """The whole-recording filter, independently: np.unwrap, scipy's filtfilt, wrapped back."""
    unwrapped = q.copy()
    unwrapped[:, periodic] = np.unwrap(q[:, periodic], axis=0)
    b, a = signal.butter(2, cutoff_hz / (0.5 / DT))
    return signal.filtfilt(b, a, unwrapped, axis=0)


def in_parts(n: int, sizes) -> list[slice]:
    """Consecutive slices of 0..n with the given sizes, repeated."""
    cuts, k = [0], 0
    while cuts[-1] < n:
        cuts.append(min(n, cuts[-1] + sizes[k % len(sizes)]))
        k += 1
    return [slice(a, b) for a, b in zip(cuts[:-1], cuts[1:])]


def streamed(stream, t, q, parts):
    outs = [stream.push(t[p], q[p]) for p in parts] + [stream.finish()]
    return [np.concatenate([o[k] for o in outs]) for k in range(3)]


PERIODIC_COLUMNS = np.array([False, True, False])


def test_a_recording_in_one_part_is_filtfilt_exactly():
    t, q = recording(4000)
    qf, qd, _ = posture_derivatives(t, q, 6.0, PERIODIC_COLUMNS)
    reference = filtfilt_whole(q, PERIODIC_COLUMNS)
    assert np.array_equal(qf[:, ~PERIODIC_COLUMNS], reference[:, ~PERIODIC_COLUMNS])
    assert np.array_equal(qf[:, PERIODIC_COLUMNS], wrap(reference[:, PERIODIC_COLUMNS]))
    np.testing.assert_allclose(qd, np.gradient(reference, DT, axis=0, edge_order=2), rtol=1e-11, atol=1e-12)


@pytest.mark.parametrize("sizes", [[1], [7, 1, 300], [137], [2500], [999, 3001]])
def test_a_recording_in_parts_gives_the_whole_recordings_posture_and_derivatives(sizes):
    t, q = recording(8000)
    qf, qd, qdd = streamed(PostureStream(6.0, PERIODIC_COLUMNS), t, q, in_parts(len(t), sizes))
    reference = filtfilt_whole(q, PERIODIC_COLUMNS)
    assert len(qf) == len(t)
    # the issue asks 1e-9 rad; the padding rule puts the difference at rounding
    assert np.abs(wrap(qf - reference)).max() < 1e-12
    assert np.abs(qd - np.gradient(reference, DT, axis=0, edge_order=2)).max() < 1e-9
    inner = np.diff(reference, 2, axis=0) / DT**2
    assert np.abs(qdd[1:-1] - inner).max() < 1e-7  # rad/s^2: 1e-13 rad of rounding over dt^2


def closed_form_lookahead(b, a, tail):
    """The padding rule from the partial fractions of H(z): h[k] = sum_i r_i p_i^k (+ the direct terms at k=0)."""
    residues, poles, direct = signal.residuez(b, a)
    k = np.arange(20000)
    h = np.real(np.sum(residues[:, None] * poles[:, None] ** k, axis=0))
    h[: len(direct)] += direct
    tails = np.cumsum(np.abs(h)[::-1])[::-1]
    return int(np.argmax(tails <= tail))


@pytest.mark.parametrize("cutoff_hz, rate_hz", [(6.0, 100.0), (6.0, 1000.0), (2.0, 240.0), (12.0, 60.0)])
@pytest.mark.parametrize("tail", [1e-3, 1e-8, 2.0**-52])
def test_the_lookahead_is_where_the_impulse_responses_tail_falls_below_the_bound(cutoff_hz, rate_hz, tail):
    b, a = signal.butter(2, cutoff_hz / (rate_hz / 2))
    assert lookahead_frames(b, a, tail) == closed_form_lookahead(b, a, tail)


@pytest.mark.parametrize("tail", [1e-2, 1e-4, 1e-7])
def test_the_padding_rule_bounds_the_difference_from_the_whole_recording(tail):
    """Worst case for the rule: full-range steps every few frames. The backward pass of a part starts from an
    assumed steady state ``lookahead`` frames on; what the assumption gets wrong is at most the posture's excursion
    there, weighted by the impulse response's tail beyond the look-ahead. The forward output stays within
    3 A ||h||_1 (filtfilt's odd extension reaches 3 A), so the excursion is within 6 A ||h||_1."""
    amplitude = 2.0
    rng = np.random.default_rng(5)
    n = 6000
    t = np.arange(n) * DT
    q = np.repeat(rng.uniform(-amplitude, amplitude, n // 5), 5)[:, None]
    b, a = signal.butter(2, 6.0 / 50.0)
    impulse = signal.lfilter(b, a, np.eye(1, 2000)[0])
    bound = tail * 6 * amplitude * np.abs(impulse).sum()
    qf, _, _ = streamed(PostureStream(6.0, lookahead_tail=tail), t, q, in_parts(n, [400]))
    error = np.abs(qf - filtfilt_whole(q, [False])).max()
    assert error <= bound + 1e-13
    assert error > 1e-6 * bound  # the look-ahead is what keeps it small: a shorter one shows


def test_a_too_short_recording_is_differentiated_unfiltered():
    """filtfilt needs more frames than its padding (9): fewer are differentiated as they are (this crashed)."""
    t = np.arange(9) * DT
    q = np.sin(t)[:, None]
    qf, qd, _ = posture_derivatives(t, q)
    np.testing.assert_array_equal(qf, q)
    np.testing.assert_allclose(qd, np.gradient(q, DT, axis=0, edge_order=2), rtol=1e-12)
    result = sf.analyze(make_task(n=9, shoulder_elevation_deg=np.linspace(20, 40, 9)), sf.Subject.percentile("50M"))
    assert len(result) == 9 and (result.frame_status <= 1).all()


def fast_task(n: int) -> pd.DataFrame:
    """A dynamic task holding 30 N: a fast reach (80 deg of elevation in 0.3 s, 500 deg/s at its middle, frame
    3000), slower movement of the other joints and 0.3 deg of noise."""
    t = np.arange(n) * DT
    noise = np.random.default_rng(4).normal(0, 0.3, (n, 3))
    return make_task(
        n=n,
        dt=DT,
        shoulder_elevation_deg=30
        + 80 * minimum_jerk(t, 3000 * DT - 0.15, 0.3)
        + 10 * np.sin(2 * np.pi * t / 5)
        + noise[:, 0],
        shoulder_plane_of_elevation_deg=60 + 30 * np.sin(2 * np.pi * t / 9) + noise[:, 1],
        elbow_flexion_deg=60 + 20 * np.sin(t) + noise[:, 2],
        trunk_flexion_deg=10 * np.sin(t / 4),
        hand_force_z_N=-30.0,
    )


def test_a_task_analysed_in_parts_gives_the_whole_tasks_results():
    """Many parts (500 frames, a boundary at frame 3000 in the middle of a 500 deg/s reach), dynamics on: the
    native inputs agree with the whole recording's filter to 1e-9 rad and the results within the solver's
    tolerance, with the same columns and dtypes."""
    n = 6000
    task = fast_task(n)
    speed = np.abs(np.gradient(task.shoulder_elevation_deg.to_numpy(), DT))
    assert speed[2995:3005].min() > 300  # deg/s: the part boundary at 3000 is inside the fast movement
    parts = [task.iloc[p] for p in in_parts(n, [500])]
    subject, options = sf.Subject.percentile("50M"), Options()

    stream = InputStream(options)
    pieces = [stream.push(sf.task.validate_task(p)) for p in parts] + [stream.finish()]
    x = np.concatenate([piece[1] for piece in pieces])
    q = np.radians(task[sf.task.INPUT_COLUMNS[: nat.NQ]].to_numpy())
    reference = filtfilt_whole(q, PERIODIC)
    reference[:, PERIODIC] = wrap(reference[:, PERIODIC])
    reference = np.clip(reference, [r["min"] for r in nat.INPUTS[: nat.NQ]], [r["max"] for r in nat.INPUTS[: nat.NQ]])
    assert np.abs(wrap(x[:, : nat.NQ] - reference)).max() < 1e-9

    whole = sf.analyze(task, subject, options)
    chunked = list(analyze_chunks(parts, subject, options))
    assert len(chunked) >= len(parts) - 1
    result = pd.concat(chunked, ignore_index=True)
    assert list(result.columns) == list(whole.columns) and (result.dtypes == whole.dtypes).all()
    np.testing.assert_array_equal(result.time_s, whole.time_s)
    assert (result.solver_status == 0).all() and (whole.solver_status == 0).all()
    girdle = [c for c in whole.columns if c.startswith(("clavicle_", "scapula_")) and c.endswith("_deg")]
    assert np.abs(result[girdle] - whole[girdle]).to_numpy().max() < np.degrees(1e-9)
    forces = [c for c in whole.columns if c.endswith("_N")]
    # the interior-point method stops within about 1e-6 N of the optimum (docs/solver.md); forces reach 4 kN here
    assert np.abs(result[forces] - whole[forces]).to_numpy().max() < 1e-5
    moments = [c for c in whole.columns if c.endswith("_Nm")]
    assert np.abs(result[moments] - whole[moments]).to_numpy().max() < 1e-9 * whole[moments].abs().to_numpy().max()


def test_errors_in_a_later_part_name_the_row_of_the_whole_task():
    task = fast_task(1200)
    task.loc[1003, "elbow_flexion_deg"] = 400.0
    parts = [task.iloc[p] for p in in_parts(len(task), [500])]
    with pytest.raises(sf.InputError, match=r"row 1003.*elbow_flexion_deg.*outside the supported range"):
        list(analyze_chunks(parts, sf.Subject.percentile("50M")))
    task = fast_task(1200)
    task.loc[500, "time_s"] = task.time_s[499]
    with pytest.raises(sf.InputError, match="row 500.*time must increase"):
        list(analyze_chunks([task.iloc[p] for p in in_parts(len(task), [500])], sf.Subject.percentile("50M")))
    task = fast_task(1200)
    task.loc[700:, "time_s"] += 0.5
    with pytest.raises(sf.InputError, match="row 700 differs"):
        list(analyze_chunks([task.iloc[p] for p in in_parts(len(task), [500])], sf.Subject.percentile("50M")))


def test_the_part_in_the_core_when_a_later_part_cannot_be_read_is_given_before_the_error():
    """The core runs a part in its own thread while the next is read: when the fourth part's reading fails,
    the three before it are still given, with the numbers of a run of those frames alone."""
    task, options = fast_task(2000), sf.Options(dynamics=False)

    def parts():
        yield from (task.iloc[p] for p in in_parts(1500, [500]))
        raise sf.InputError("not a finite number", source="task.csv, line 1502")

    given = []
    with pytest.raises(sf.InputError, match="line 1502"):
        given.extend(analyze_chunks(parts(), sf.Subject.percentile("50M"), options))
    assert [len(part) for part in given] == [500, 500, 500]
    alone = sf.analyze(task.iloc[:1500], sf.Subject.percentile("50M"), options)
    pd.testing.assert_frame_equal(pd.concat(given, ignore_index=True), alone)


# --------------------------------------------------------------------------------------------------- files


def old_sto_text(table: pd.DataFrame, name: str) -> str:
    """An OpenSim storage file as the table writer of before wrote it, line by line (the oracle)."""
    numeric = table.select_dtypes(include=[np.number, bool]).astype(float)
    columns = ["time_s"] + [c for c in numeric.columns if c != "time_s"]
    lines = [
        name,
        "version=1",
        f"nRows={len(numeric)}",
        f"nColumns={len(columns)}",
        "inDegrees=yes",
        "endheader",
        "\t".join(["time"] + columns[1:]),
    ]
    lines += ["\t".join(f"{v:.9g}" for v in row) for row in numeric[columns].to_numpy()]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def result_table():
    return sf.analyze(fast_task(700), sf.Subject.percentile("50M")).assign(side="right")


@pytest.mark.parametrize("parts", [1, 7])
def test_a_table_written_in_parts_is_the_file_written_whole(tmp_path, result_table, parts):
    from shoulder_fmu.writers import TableWriter

    pieces = np.array_split(np.arange(len(result_table)), parts)
    for suffix in (".csv", ".parquet", ".sto"):
        with TableWriter(tmp_path / f"r{suffix}") as out:
            for rows in pieces:
                out.write(result_table.iloc[rows])
        assert out.rows == len(result_table) and not (tmp_path / f"r.partial{suffix}").exists()
    csv = (tmp_path / "r.csv").read_text()
    assert csv == result_table.to_csv(index=False, float_format="%.9g")
    parquet = pd.read_parquet(tmp_path / "r.parquet")
    pd.testing.assert_frame_equal(parquet, result_table, check_exact=True)
    import pyarrow.parquet as pq

    assert pq.ParquetFile(tmp_path / "r.parquet").num_row_groups == parts
    sto = (tmp_path / "r.sto").read_text()
    if parts == 1:
        assert sto == old_sto_text(result_table, "r")
    else:  # nRows written at the end in the space kept for it; the rest as before
        assert sto.splitlines()[2] == f"nRows={len(result_table)}".ljust(20)
        assert sto.splitlines()[3:] == old_sto_text(result_table, "r").splitlines()[3:]
        from shoulder_fmu.formats.opensim import read_storage

        table, header, notes = read_storage(tmp_path / "r.sto")
        assert header["nRows"] == str(len(result_table)) and notes == [] and len(table) == len(result_table)


def test_a_writer_stopped_by_an_error_keeps_the_rows_written_as_a_valid_partial_file(tmp_path, result_table):
    from shoulder_fmu.writers import TableWriter

    (tmp_path / "r.sto").write_text("the previous results\n")
    for suffix in (".parquet", ".sto"):
        out = TableWriter(tmp_path / f"r{suffix}")
        with pytest.raises(KeyboardInterrupt):
            with out:
                out.write(result_table.iloc[:300])
                out.write(result_table.iloc[300:500])
                raise KeyboardInterrupt
        assert out.kept == tmp_path / f"r.partial{suffix}" and out.rows == 500
    assert len(pd.read_parquet(tmp_path / "r.partial.parquet")) == 500
    from shoulder_fmu.formats.opensim import read_storage

    table, header, notes = read_storage(tmp_path / "r.partial.sto")
    assert len(table) == 500 and header["nRows"] == "500" and notes == []
    assert (tmp_path / "r.sto").read_text() == "the previous results\n"  # replaced only by a complete file
    assert not (tmp_path / "r.parquet").exists()


def write_task_csv(task: pd.DataFrame, path):
    task.to_csv(path, index=False, float_format="%.6f")
    return pd.read_csv(path)  # the task as the file has it (6 decimals)


def test_analyze_streams_a_long_task_file_through_the_core_and_into_the_result_file(tmp_path, monkeypatch):
    """The CLI with parts of 500 rows: the task read, analysed and written a part at a time gives the results of
    the whole task (the file in memory, analysed at once), for CSV and Parquet in, Parquet, CSV and .sto out."""
    from shoulder_fmu import cli
    from shoulder_fmu import task as task_module

    monkeypatch.setattr(task_module, "PART_ROWS", 500)
    task = write_task_csv(fast_task(3500), tmp_path / "task.csv")
    task.to_parquet(tmp_path / "task.parquet")
    whole = sf.analyze(task, sf.Subject.percentile("50M"))
    forces = [c for c in whole.columns if c.endswith("_N")]
    for source, suffix in (
        ("task.csv", ".parquet"),
        ("task.parquet", ".parquet"),
        ("task.csv", ".csv"),
        ("task.csv", ".sto"),
    ):
        output = tmp_path / f"result{suffix}"
        assert cli.main(["analyze", str(tmp_path / source), "-o", str(output)]) == 0
        if suffix == ".parquet":
            import pyarrow.parquet as pq

            result = pd.read_parquet(output)
            assert (result.dtypes == whole.dtypes).all()
            assert pq.ParquetFile(output).num_row_groups >= 7  # written as it was computed, a part at a time
        elif suffix == ".csv":
            result = pd.read_csv(output)
        else:
            from shoulder_fmu.formats.opensim import read_storage

            result = read_storage(output)[0]
        assert list(result.columns) == list(whole.columns) and len(result) == len(whole)
        text_precision = 1e-8 * whole[forces].abs().to_numpy().max() if suffix != ".parquet" else 0
        assert np.abs(result[forces] - whole[forces]).to_numpy().max() < 1e-5 + text_precision


def test_convert_streams_a_task_table(tmp_path, monkeypatch):
    from shoulder_fmu import cli
    from shoulder_fmu import task as task_module

    monkeypatch.setattr(task_module, "PART_ROWS", 300)
    task = write_task_csv(fast_task(1000), tmp_path / "task.csv")
    assert cli.main(["convert", str(tmp_path / "task.csv"), "-o", str(tmp_path / "task.parquet")]) == 0
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "task.parquet"), sf.task.validate_task(task))


def test_a_bad_line_late_in_a_long_file_is_named_and_the_frames_before_it_are_kept(tmp_path, monkeypatch, capsys):
    from shoulder_fmu import cli
    from shoulder_fmu import task as task_module

    monkeypatch.setattr(task_module, "PART_ROWS", 500)
    write_task_csv(fast_task(3000), tmp_path / "task.csv")
    lines = (tmp_path / "task.csv").read_text().splitlines()
    fields = lines[2601].split(",")
    fields[7] = "ninety"  # elbow_flexion_deg of the row on line 2602
    lines[2601] = ",".join(fields)
    (tmp_path / "task.csv").write_text("\n".join(lines) + "\n")
    assert cli.main(["analyze", str(tmp_path / "task.csv"), "-o", str(tmp_path / "r.parquet")]) == 2
    err = capsys.readouterr().err
    assert "task.csv, line 2602, field elbow_flexion_deg: 'ninety' is not a finite number" in err
    kept = pd.read_parquet(tmp_path / "r.partial.parquet")
    assert f"the {len(kept):,} frames done before it stopped are in {tmp_path / 'r.partial.parquet'}" in err
    assert 1500 <= len(kept) < 2600 and not (tmp_path / "r.parquet").exists()


def test_the_progress_bar_shows_on_a_terminal_only(tmp_path, monkeypatch, capsys):
    from shoulder_fmu import cli
    from shoulder_fmu import task as task_module

    monkeypatch.setattr(task_module, "PART_ROWS", 200)
    task = write_task_csv(fast_task(1000), tmp_path / "task.csv")
    assert cli.main(["analyze", str(tmp_path / "task.csv"), "-o", str(tmp_path / "r.csv")]) == 0
    assert capsys.readouterr().err == ""  # not a terminal: quiet

    terminal = TextStream(terminal=True)
    monkeypatch.setattr(sys, "stderr", terminal)
    assert cli.main(["analyze", str(tmp_path / "task.csv"), "-o", str(tmp_path / "r.csv")]) == 0
    lines = terminal.text.split("\r")
    assert len(lines) >= 2 and lines[-1].endswith("\n")
    assert f"{len(task):,}/{len(task):,} frames (100 %)" in lines[-1] and "frames/s" in lines[-1]
    assert re.search(r"\d+ s left", terminal.text)
    # stopped by a bad line: the bar's line is ended, the note and the error each on their own line
    text = (tmp_path / "task.csv").read_text().splitlines()
    text[900] = text[900].replace(",", ",x", 1)
    (tmp_path / "bad.csv").write_text("\n".join(text) + "\n")
    terminal.text = ""
    assert cli.main(["analyze", str(tmp_path / "bad.csv"), "-o", str(tmp_path / "r.csv")]) == 2
    bar, note, error = terminal.text.rsplit("\r", 1)[-1].splitlines()
    assert "frames" in bar and note.startswith("shoulder-fmu: note: the ") and "line 901" in error


def test_the_report_shows_each_pass_over_a_long_task_on_a_terminal_only(tmp_path, monkeypatch, capsys):
    """One bar at a time, each pass's bar ending at every frame: the task's reading, the result's passes (the
    task's columns read beside them show none) and the pass that picks the frames to draw."""
    from shoulder_fmu import cli
    from shoulder_fmu import task as task_module

    monkeypatch.setattr(task_module, "PART_ROWS", 200)
    write_task_csv(fast_task(1000), tmp_path / "task.csv")
    assert cli.main(["analyze", str(tmp_path / "task.csv"), "-o", str(tmp_path / "r.parquet")]) == 0
    report = [
        "report",
        str(tmp_path / "r.parquet"),
        "--task",
        str(tmp_path / "task.csv"),
        "-o",
        str(tmp_path / "r.pdf"),
    ]
    capsys.readouterr()
    assert cli.main(report) == 0
    assert capsys.readouterr().err == ""  # not a terminal: quiet

    class EveryUpdate(cli.Progress):  # every part drawn, not one a tenth of a second
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.every_s = 0.0

    terminal = TextStream(terminal=True)
    monkeypatch.setattr(cli, "Progress", EveryUpdate)
    monkeypatch.setattr(sys, "stderr", terminal)
    assert cli.main(report) == 0
    drawn = [line for line in re.split(r"[\r\n]", terminal.text) if line]
    labels = [line.split(" [")[0] for line in drawn]
    passes = [label for k, label in enumerate(labels) if k == 0 or label != labels[k - 1]]
    assert len(passes) == len(set(passes))  # one bar at a time: no pass drawn again after another
    assert passes[:2] == ["report: the task, pass 1", "report: the results, pass 1"] and len(passes) >= 4
    finals = [line for line in drawn if "1,000/1,000 frames (100 %)" in line]
    assert [line.split(" [")[0] for line in finals] == passes


def test_an_opensim_file_through_a_joint_mapping_is_read_a_part_at_a_time(tmp_path, monkeypatch, capsys):
    """A long .mot of joint coordinates (the shipped mapping's sources) read in parts and mapped a part at a time:
    the task of the whole-file reader bit for bit, the task's angles as written, the analysis of the task; an
    elevation out of range late in the file is named by its line."""
    from shoulder_fmu import cli
    from shoulder_fmu import task as task_module
    from shoulder_fmu.formats import open_task, read_task_any
    from shoulder_fmu.formats.mapping import DEFAULT_MAPPING
    from shoulder_fmu.task import validate_chunks
    from shoulder_fmu.writers import TableWriter

    monkeypatch.setattr(task_module, "PART_ROWS", 400)
    task = fast_task(2000)
    sources = {  # the shipped mapping, right arm: each of these inputs is its source with sign +1
        "spine_couple_rx": "trunk_flexion_deg",
        "right_shoulder_couple_rz": "shoulder_plane_of_elevation_deg",
        "right_shoulder_couple_rx": "shoulder_elevation_deg",
        "right_elbow_rx": "elbow_flexion_deg",
    }
    others = ["spine_couple_ry", "spine_couple_rz", "right_shoulder_couple_ry"] + [f"right_wrist_r{a}" for a in "xyz"]
    coordinates = pd.DataFrame({"time_s": task.time_s, **{s: task[c] for s, c in sources.items()}})
    coordinates[others] = 0.0
    path = tmp_path / "coordinates.mot"
    with TableWriter(path) as out:
        for start in range(0, len(task), 700):
            out.write(coordinates.iloc[start : start + 700])

    read = open_task(path, mapping=DEFAULT_MAPPING)
    parts = list(validate_chunks(read, str(path), read.header_lines))
    assert read.in_parts and len(parts) == 5 and read.notes == [f"joint angles mapped with {DEFAULT_MAPPING}"]
    whole = read_task_any(path, mapping=DEFAULT_MAPPING).task
    pd.testing.assert_frame_equal(pd.concat(parts, ignore_index=True), whole, check_exact=True)
    for column in sources.values():  # written with 9 significant digits
        np.testing.assert_allclose(whole[column], task[column], rtol=1e-8, atol=1e-12)

    output = tmp_path / "result.parquet"
    assert cli.main(["analyze", str(path), "--mapping", str(DEFAULT_MAPPING), "-o", str(output)]) == 0
    streamed, expected = pd.read_parquet(output), sf.analyze(whole, sf.Subject.percentile("50M"))
    forces = [c for c in expected.columns if c.endswith("_N")]
    assert list(streamed.columns) == list(expected.columns) and len(streamed) == len(expected)
    assert np.abs(streamed[forces] - expected[forces]).to_numpy().max() < 1e-5
    capsys.readouterr()

    lines = path.read_text().splitlines()
    names = lines[next(i for i, line in enumerate(lines) if line.startswith("time"))].split("\t")
    fields = lines[1700].split("\t")
    fields[names.index("right_shoulder_couple_rx")] = "400"
    lines[1700] = "\t".join(fields)
    (tmp_path / "bad.mot").write_text("\n".join(lines) + "\n")
    bad = ["analyze", str(tmp_path / "bad.mot"), "--mapping", str(DEFAULT_MAPPING), "-o", str(tmp_path / "b.parquet")]
    assert cli.main(bad) == 2
    assert "bad.mot, line 1701, field shoulder_elevation_deg: " in capsys.readouterr().err


# --------------------------------------------------------------------------------------------------- batch


@pytest.fixture(scope="module")
def long_task_file(tmp_path_factory):
    """A task file longer than a part (PART_ROWS: the workers, new processes, read it in parts of that size)."""
    path = tmp_path_factory.mktemp("long") / "shift.csv"
    n = sf.task.PART_ROWS + 1000
    t = np.arange(n) * DT
    task = fast_task(n).assign(shoulder_elevation_deg=lambda d: d.shoulder_elevation_deg + 20 * np.sin(t / 9) ** 2)
    return path, write_task_csv(task, path)


def test_the_batch_workers_stream_a_long_task_and_its_results_are_the_whole_tasks(long_task_file, tmp_path):
    """Each worker reads the long task file, runs the core and writes its result file a part at a time; the
    client only checks the task. The results agree with the whole task analysed at once; a rerun reuses them."""
    import pyarrow.parquet as pq

    from shoulder_fmu import batch

    path, task = long_task_file
    subjects = batch.parse_subjects(["5F", "95M"])
    result = batch.run_batch(batch.collect_tasks([path]), subjects, output=tmp_path / "out", workers=2)
    assert (result.index.status == "ok").all(), result.index.error.tolist()
    for run in subjects:
        file = tmp_path / "out" / result.index.set_index("subject").result[run.id]
        assert pq.ParquetFile(file).num_row_groups >= 2  # written a part at a time by the worker
        streamed, whole = pd.read_parquet(file), sf.analyze(task, run.subject)
        assert list(streamed.columns) == list(whole.columns) and (streamed.dtypes == whole.dtypes).all()
        forces = [c for c in whole.columns if c.endswith("_N")]
        assert np.abs(streamed[forces] - whole[forces]).to_numpy().max() < 1e-5
        row = result.index.set_index("subject").loc[run.id]
        assert row.frames == len(task) and row.peak_activation == pytest.approx(
            whole[[c for c in whole.columns if c.startswith("activation_")]].to_numpy().max(), abs=1e-9
        )
    again = batch.run_batch(batch.collect_tasks([path]), subjects, output=tmp_path / "out", workers=2)
    assert again.index.reused.all()


@pytest.fixture
def cluster():
    pytest.importorskip("distributed")
    with dask_cluster() as (c, client):
        yield c, client


def test_dask_workers_that_see_the_files_stream_a_long_task_as_the_local_workers_do(
    long_task_file, tmp_path, monkeypatch, cluster
):
    """A Dask cluster whose workers see the task file and the output folder (here: the same machine) runs a long
    task as the local workers do: each worker reads it and writes its result file a part at a time, the same
    numbers bit for bit. The paths are relative to the client's working directory, not the workers'."""
    import pyarrow.parquet as pq

    from shoulder_fmu import batch

    _, client = cluster
    path, task = long_task_file
    monkeypatch.chdir(path.parent)  # the workers started elsewhere
    tasks, subjects = batch.collect_tasks([path.name]), batch.parse_subjects(["5F", "95M"])
    local = batch.run_batch(tasks, subjects, output=tmp_path / "local", workers=2)
    dask = batch.run_batch(tasks, subjects, output="dask", client=client)
    assert dask.executor == "dask" and (dask.index.status == "ok").all(), dask.index.error.tolist()
    columns = ["task", "subject", "frames", *batch.SUMMARY_COLUMNS, "result"]
    pd.testing.assert_frame_equal(dask.index[columns], local.index[columns])
    worker_pids = set(client.run(os.getpid).values())
    for row in dask.index.itertuples():
        file = path.parent / "dask" / row.result
        assert pq.ParquetFile(file).num_row_groups >= 2  # written a part at a time, by the worker
        assert int(row.process.rsplit(":", 1)[1]) in worker_pids
        pd.testing.assert_frame_equal(pd.read_parquet(file), pd.read_parquet(tmp_path / "local" / row.result))
    assert not list((path.parent / "dask").glob(".*"))  # the client's marker for the workers is gone
    again = batch.run_batch(tasks, subjects, output="dask", client=client)
    assert again.index.reused.all()


def test_dask_workers_that_do_not_see_a_long_tasks_files_get_it_whole_or_it_fails(tmp_path, monkeypatch, cluster):
    """A path that only the client sees (/proc/self/fd/N: in each process its own open file N) for the task file,
    then for the output folder: the task goes to the workers whole, with a warning naming the worker and what it
    does not see, and gives the local run's numbers; a task longer than WHOLE_TASK_FRAMES fails instead, saying
    that its file must be on a filesystem every worker sees."""
    from shoulder_fmu import batch
    from shoulder_fmu import task as task_module
    from shoulder_fmu.batch import prepare
    from shoulder_fmu.errors import BatchError, BatchWarning

    _, client = cluster
    for module in (task_module, prepare):  # the client's part: a task of 1,200 frames is long
        monkeypatch.setattr(module, "PART_ROWS", 500)
    task = write_task_csv(fast_task(1200), tmp_path / "task.csv")
    subjects = batch.parse_subjects(["50M"])
    local = batch.run_batch(batch.collect_tasks([tmp_path / "task.csv"]), subjects, output=tmp_path / "local")
    expected = pd.read_parquet(tmp_path / "local" / local.index.result[0])
    pd.testing.assert_frame_equal(expected, sf.analyze(task, subjects[0].subject), check_exact=False, atol=1e-5)
    task_fd = os.open(tmp_path / "task.csv", os.O_RDONLY)
    (tmp_path / "out").mkdir()
    out_fd = os.open(tmp_path / "out", os.O_RDONLY | os.O_DIRECTORY)
    try:
        for spec, output, unseen in (
            (batch.TaskSpec("task", pathlib.Path(f"/proc/self/fd/{task_fd}")), tmp_path / "a", "the file /proc/"),
            (batch.TaskSpec("task", tmp_path / "task.csv"), f"/proc/self/fd/{out_fd}", "the client's output folder"),
        ):
            with pytest.warns(BatchWarning) as warned:
                result = batch.run_batch([spec], subjects, output=output, client=client)
            (message,) = [str(w.message) for w in warned]
            assert f"{spec.source}: the Dask worker tcp://127.0.0.1:" in message and unseen in message
            assert "its 1,200 frames go to the workers whole" in message, message
            assert (result.index.status == "ok").all(), result.index.error.tolist()
            whole = pd.read_parquet(pathlib.Path(output) / result.index.result[0])
            pd.testing.assert_frame_equal(whole, expected, check_exact=False, atol=1e-5)

        monkeypatch.setattr(prepare, "WHOLE_TASK_FRAMES", 1000)
        spec = batch.TaskSpec("task", pathlib.Path(f"/proc/self/fd/{task_fd}"))
        result = batch.run_batch([spec], subjects, output=tmp_path / "b", client=client)
        (error,) = result.index.error
        assert result.error_types == {("task", "50M"): BatchError}
        assert error.startswith(f"{spec.source}: 1,200 frames, more than the 1,000 a Dask worker is sent whole")
        assert "does not see the file /proc/self/fd/" in error or "sees another file at /proc/self/fd/" in error
        assert "put the task file and the output folder on a filesystem every worker sees at the same path" in error
    finally:
        os.close(task_fd)
        os.close(out_fd)


def test_a_worker_sees_the_clients_files_by_their_size_ends_and_a_marker(tmp_path):
    """``SharedFiles.missing``: '' for the files and the folder the client saw; the task file changed inside (found
    by the content's digest only), missing, unreadable, changed at its end or longer, the mapping file changed,
    and the output folder without the client's marker, each named. The fingerprint is the sha256 of the file (a
    short one) or of its first and last MiB."""
    import hashlib

    from shoulder_fmu.batch import TaskSpec, worker
    from shoulder_fmu.errors import BatchError

    short, long = tmp_path / "short.csv", tmp_path / "long.csv"
    short.write_bytes(b"time_s,shoulder_elevation_deg\n0,10\n")
    data = np.random.default_rng(1).bytes(3 << 20)
    long.write_bytes(data)
    assert worker.file_fingerprint(short) == (short.stat().st_size, hashlib.sha256(short.read_bytes()).hexdigest())
    assert worker.file_fingerprint(long) == (3 << 20, hashlib.sha256(data[: 1 << 20] + data[-(1 << 20) :]).hexdigest())

    (tmp_path / ".marker").write_text("token")
    assert worker.file_content_digest(long) == hashlib.sha256(data).hexdigest()
    files = tuple(  # a task file, a mapping file
        (str(f), *worker.file_fingerprint(f), worker.file_content_digest(f)) for f in (long, short)
    )
    seen = worker.SharedFiles(files, str(tmp_path), ".marker", "token")
    assert seen.missing() == "" and seen.missing(content=True) == ""
    inside = bytearray(data)
    inside[3 << 19] ^= 1  # a bit in the middle, 1.5 MiB from either end
    long.write_bytes(inside)
    assert seen.missing() == ""  # the size and the ends: the question to every worker, quick
    assert seen.missing(content=True) == (
        f"sees another file at {long} (the client's size and first and last MiB, other bytes between)"
    )
    long.write_bytes(data[:-1] + b"x" if data[-1:] != b"x" else data[:-1] + b"y")
    assert seen.missing() == f"sees another file at {long} (3,145,728 bytes; the client's: 3,145,728 bytes)"
    long.write_bytes(data + b"more")
    assert seen.missing() == f"sees another file at {long} (3,145,732 bytes; the client's: 3,145,728 bytes)"
    long.unlink()
    assert seen.missing() == f"does not see the file {long} (no file there)"
    long.write_bytes(data)
    long.chmod(0)
    if not os.access(long, os.R_OK):  # (root reads it anyway)
        assert seen.missing() == f"cannot read the file {long} (Permission denied)"
    long.chmod(0o644)
    short.write_text("time_s\n")
    assert seen.missing() == f"sees another file at {short} (7 bytes; the client's: 35 bytes)"
    short.write_bytes(b"time_s,shoulder_elevation_deg\n0,10\n")
    assert seen.missing() == ""
    (tmp_path / ".marker").write_text("another client's token")
    assert seen.missing() == f"does not see the client's output folder {tmp_path}"
    with pytest.raises(BatchError, match=r"the Dask worker \S+:\d+ does not see the client's output folder"):
        worker.run_streamed(TaskSpec("long", long), Options(), [], "parquet", [], tmp_path, seen)
    (tmp_path / ".marker").write_text("token")
    long.write_bytes(inside)
    with pytest.raises(BatchError, match="other bytes between"):  # before it reads, a worker compares all of it
        worker.run_streamed(TaskSpec("long", long), Options(), [], "parquet", [], tmp_path, seen)


def test_capable_on_a_long_task_gets_each_workers_summary_from_the_streamed_runs(long_task_file):
    from shoulder_fmu.population import capability
    from shoulder_fmu.run_summary import RunSummary

    path, task = long_task_file
    result = capability(path, 2, 50.0, seed=2, workers=2)
    workers = result.workers.set_index("worker")
    assert (workers.status == "ok").all() and (workers.frames == len(task)).all()
    for _, row in workers.iterrows():
        subject = sf.Subject(row.stature_m, row.mass_kg, row.sex)
        options = Options(strength_scale=row.strength_scale)
        whole = RunSummary.of_table(sf.analyze(task, subject, options))
        assert row.peak_activation == pytest.approx(whole.peak_activation, abs=1e-9)
        assert row.max_gh_force_N == pytest.approx(whole.max_gh_force_N, abs=1e-6)


# --------------------------------------------------------------------------------------------------- report


def test_the_report_of_a_long_streamed_result_reads_its_columns_and_one_frames_geometry(tmp_path, monkeypatch):
    """A result file written a part at a time, reported with its task: the report reads only the result columns
    it uses and computes the geometry of the frame it draws (and the first, to fit the bones), not of every frame
    (20 kB each); its PDF says what the report of the whole result table (every column, in memory) says."""
    import subprocess

    import pyarrow.parquet as pq

    from shoulder_fmu import cli, report
    from shoulder_fmu import task as task_module
    from shoulder_fmu.model import ShoulderModel
    from shoulder_fmu.report import summary

    monkeypatch.setattr(task_module, "PART_ROWS", 500)  # the result written and read in parts of 500 rows
    task = write_task_csv(fast_task(3000), tmp_path / "task.csv")
    assert cli.main(["analyze", str(tmp_path / "task.csv"), "-o", str(tmp_path / "result.parquet")]) == 0
    read_columns, geometry_frames = [], []
    iter_batches, run_geometry = pq.ParquetFile.iter_batches, ShoulderModel.run_geometry
    monkeypatch.setattr(
        pq.ParquetFile,
        "iter_batches",
        lambda self, columns=None, **kw: read_columns.append(columns) or iter_batches(self, columns=columns, **kw),
    )
    monkeypatch.setattr(
        ShoulderModel, "run_geometry", lambda self, x: geometry_frames.append(len(x)) or run_geometry(self, x)
    )
    assert (
        cli.main(
            [
                "report",
                str(tmp_path / "result.parquet"),
                "--task",
                str(tmp_path / "task.csv"),
                "-o",
                str(tmp_path / "streamed.pdf"),
                "--size",
                "420x300",
            ]
        )
        == 0
    )
    # a pass for the checks and extremes, one for the charts and the pictured row, two more of the activations for
    # the time levels: never a column it does not use
    assert [sorted(c) for c in read_columns[:2]] == [sorted(report.RESULT_COLUMNS)] * 2
    assert [sorted(c) for c in read_columns[2:]] == [sorted(["time_s", *summary.ACTIVATION_COLUMNS])] * 2
    assert geometry_frames == [2]
    whole = pd.read_parquet(tmp_path / "result.parquet")
    report.build_report(
        task,
        whole,
        sf.Subject.percentile("50M"),
        Options(),
        tmp_path / "whole.pdf",
        report.ReportInfo(task_name="result"),
        picture_size=(420, 300),
    )
    text = [
        subprocess.run(
            ["pdftotext", "-layout", str(tmp_path / name), "-"], check=True, capture_output=True, text=True
        ).stdout
        for name in ("streamed.pdf", "whole.pdf")
    ]
    assert "Critical frame" in text[0] and text[0] == text[1]


def test_an_opensim_task_file_is_read_a_part_at_a_time(tmp_path, monkeypatch, capsys):
    """A long .mot task (written in parts: its nRows filled in at the end) read in parts by pandas' parser: the
    numbers of the whole-file reader bit for bit, and the analysis of the same task as a CSV file. A bad field
    late in the file is named by its line; a wrong nRows is a warning."""
    from shoulder_fmu import cli
    from shoulder_fmu import task as task_module
    from shoulder_fmu.formats import open_task
    from shoulder_fmu.formats.opensim import read_storage
    from shoulder_fmu.writers import TableWriter

    monkeypatch.setattr(task_module, "PART_ROWS", 400)
    task = write_task_csv(fast_task(2000), tmp_path / "task.csv")
    with TableWriter(tmp_path / "task.mot") as out:
        for start in range(0, len(task), 700):
            out.write(task.iloc[start : start + 700])
    read = open_task(tmp_path / "task.mot")
    parts = list(read)
    assert read.in_parts and len(parts) == 5 and read.frames == len(task)
    whole = read_storage(tmp_path / "task.mot")[0]
    np.testing.assert_array_equal(pd.concat(parts)[whole.columns].to_numpy(), whole.to_numpy())

    for name in ("task.mot", "task.csv"):
        assert cli.main(["analyze", str(tmp_path / name), "-o", str(tmp_path / f"{name}.parquet")]) == 0
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "task.mot.parquet"), pd.read_parquet(tmp_path / "task.csv.parquet")
    )
    capsys.readouterr()

    lines = (tmp_path / "task.mot").read_text().splitlines()
    fields = lines[1700].split("\t")
    fields[5] = "abc"
    lines[1700] = "\t".join(fields)
    (tmp_path / "bad.mot").write_text("\n".join(lines) + "\n")
    assert cli.main(["analyze", str(tmp_path / "bad.mot"), "-o", str(tmp_path / "bad.parquet")]) == 2
    assert f"bad.mot, line 1701, field {task.columns[5]}: 'abc' is not a number" in capsys.readouterr().err

    lines = (tmp_path / "task.mot").read_text().splitlines()
    lines[2] = "nRows=1999"
    (tmp_path / "short.mot").write_text("\n".join(lines) + "\n")
    assert cli.main(["analyze", str(tmp_path / "short.mot"), "-o", str(tmp_path / "short.parquet")]) == 0
    assert "the header says nRows=1999 but the file has 2000 rows" in capsys.readouterr().err
