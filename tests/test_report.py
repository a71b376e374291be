"""The PDF job report: built headless, the expected pages, its text holds the analysis' names and numbers
(pdftotext), flags by the rule that fits the task (peak for short tasks, Jonsson's time levels for sustained work),
the critical frame by a stated rule, every font embedded, the user's words, and bad input leaves no file behind."""

import os
import shutil
import subprocess

import numpy as np
import pytest
from support import DATA, make_task

import shoulder_fmu as sf
from shoulder_fmu import _native as nat
from shoulder_fmu import report
from shoulder_fmu.cli import main
from shoulder_fmu.errors import InputError
from shoulder_fmu.render import bones
from shoulder_fmu.report import summary
from shoulder_fmu.report.result import summarise

SUBJECT = sf.Subject.percentile("50F")
OPTIONS = sf.Options()
SMALL = (420, 300)
pytestmark = pytest.mark.skipif(shutil.which("pdftotext") is None, reason="poppler-utils (pdftotext) not installed")


@pytest.fixture(scope="module")
def job():
    """A short reach with a held load (0.6 s), and its analysis."""
    task = make_task(
        4,
        dt=0.2,
        shoulder_elevation_deg=[20.0, 45.0, 70.0, 60.0],
        shoulder_plane_of_elevation_deg=60.0,
        elbow_flexion_deg=40.0,
        hand_force_z_N=-30.0,
    )
    return task, sf.analyze(task, SUBJECT, OPTIONS)


def with_activations(result, values: dict[str, list[float]]):
    """The result with activation columns set (the others 0.02): the report must show what it is given."""
    out = result.copy()
    for m in nat.MUSCLES:
        out[f"activation_{m}"] = values.get(m, [0.02] * len(out))
    return out


def stats_of(task, result, **kwargs):
    """The report's numbers of a result table in memory (one part)."""
    table = report.TaskTable.of_table(task)
    return summarise(report.ResultParts.of_table(result), table, table.survey.axis(), **kwargs)


def pdf_text(path) -> str:
    return subprocess.run(["pdftotext", "-layout", str(path), "-"], check=True, capture_output=True, text=True).stdout


def pdf_pages(path) -> list[str]:
    """The text of each page."""
    info = subprocess.run(["pdfinfo", str(path)], check=True, capture_output=True, text=True).stdout
    count = int(next(line.split()[1] for line in info.splitlines() if line.startswith("Pages:")))
    return [
        subprocess.run(
            ["pdftotext", "-layout", "-f", str(k), "-l", str(k), str(path), "-"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        for k in range(1, count + 1)
    ]


def assert_report_pages(path):
    """Header, findings and picture first; then the muscle table and the charts; the notes last."""
    pages = pdf_pages(path)
    assert 3 <= len(pages) <= 5
    assert "Shoulder job report" in pages[0] and "Findings" in pages[0] and "Critical frame" in pages[0]
    assert "Muscle loads, % of capacity" in pages[1] and "Shoulder moments, static against dynamic" in "".join(
        pages[1:-1]
    )
    assert "Notes on assumptions" in pages[-1]


def table_row(text: str, element: str) -> str:
    """The muscle table's row of an element: '<#>  <element>  <peak>  <time>  <mean>  <flag>'."""
    return next(
        line
        for line in text.splitlines()
        if line.split()[:1] and line.split()[0].isdigit() and f" {element} " in f"{line} "
    )


def build(tmp_path, task, result, **kwargs):
    return report.build_report(
        task,
        result,
        SUBJECT,
        OPTIONS,
        tmp_path / "job.pdf",
        report.ReportInfo(task_name="shelf reach", analyst="R. Tester", company="ACME"),
        picture_size=SMALL,
        **kwargs,
    )


def test_report_has_header_pages_and_the_analysis_numbers(tmp_path, job):
    task, result = job
    path = build(tmp_path, task, result)
    assert_report_pages(path)
    text = pdf_text(path)
    for expected in (
        "Shoulder job report",
        "shelf reach",
        "R. Tester",
        "ACME",
        SUBJECT.label,
        "shoulder-fmu 0.1.0",
        "Notes on assumptions",
        "Jonsson (1982)",
        "Holzbaur",
    ):
        assert expected in text, expected
    moment = np.linalg.norm(result[summary.MOMENT_COLUMNS].to_numpy(), axis=1)
    k = int(np.argmax(moment))
    assert f"{moment[k]:.1f} N·m at t = {task.time_s[k]:.2f} s" in text
    assert "Hand load 30 N throughout the task." in text
    # the critical frame: by default the frame of the peak GH force, named with its rule
    g = int(np.argmax(result.gh_force_N))
    words = " ".join(text.split())
    assert (
        f"Critical frame, the frame of the peak GH contact force (--critical moment, --critical activation, "
        f"--critical margin choose another rule): t = {task.time_s[g]:.2f} s (frame {g})"
    ) in words
    assert f"elevation {task.shoulder_elevation_deg[g]:.0f}°, elbow flexion 40°" in words
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask  # readable as any file written by the user


def test_muscle_table_shows_every_element_with_its_numbers_and_flags(tmp_path, job):
    """A short task (0.6 s): flags by each muscle's peak. The time levels are of the time distribution (frames
    0.2 s apart weigh 1/6, 1/3, 1/3, 1/6 of the task's time)."""
    task, result = job
    values = {
        "middle_deltoid": [0.10, 0.40, 0.83, 0.61],  # peak 83 % at t = 0.4 s: high; median 40, 90 % level 83
        "trapezius_2": [0.12, 0.12, 0.12, 0.12],  # 12 % throughout: no flag on a short task
        "supraspinatus": [0.2, 0.5, 1.2, 0.3],  # above capacity
        "infraspinatus_1": [0.3, 0.55, 0.2, 0.1],  # peak 55 %: caution
        "biceps_2": [0.0, 0.0, 0.0, 0.0],
    }
    path = build(tmp_path, task, with_activations(result, values))
    text = pdf_text(path)
    for m in nat.MUSCLES:
        assert summary.display_name(m) in text, m
    assert table_row(text, "middle deltoid").split()[-9:] == [
        "83.0",
        "0.40",
        "40.0",
        "83.0",
        "high",
        "peak",
        "≥",
        "70",
        "%",
    ]
    assert table_row(text, "trapezius II").split()[-4:] == ["12.0", "0.00", "12.0", "12.0"]  # unflagged
    assert table_row(text, "supraspinatus").split()[-10:] == [
        "120.0",
        "0.40",
        "50.0",
        "120.0",
        "over",
        "capacity",
        "peak",
        ">",
        "100",
        "%",
    ]
    assert table_row(text, "infraspinatus I").split()[-5:] == ["caution", "peak", "≥", "50", "%"]
    assert table_row(text, "biceps II").split()[-4:] == ["0.0", "—", "0.0", "0.0"]  # never pulls: no time of peak
    words = " ".join(text.split())
    assert "Most loaded muscle element: supraspinatus, 120.0 % of capacity at t = 0.40 s." in words
    assert "a short task of 0.60 s" in words
    assert "Flagged high (peak ≥ 70 %; a short task of 0.60 s, peak rule): middle deltoid." in words
    assert "Flagged caution (peak ≥ 50 %; a short task of 0.60 s, peak rule): infraspinatus I." in words


def test_sustained_work_is_judged_on_the_time_levels(tmp_path, job):
    """The same task repeated for 8 h: Jonsson's limits on the median and the 90 % level of the time."""
    task, result = job
    values = {
        "middle_deltoid": [0.10, 0.40, 0.83, 0.61],  # 90 % level 83 %: high
        "trapezius_2": [0.12, 0.12, 0.12, 0.12],  # median 12 %: caution (10 % <= median < 14 %)
        "infraspinatus_1": [0.3, 0.55, 0.2, 0.1],
    }  # median 30 % (>= 14 %): high
    path = report.build_report(
        task,
        with_activations(result, values),
        SUBJECT,
        OPTIONS,
        tmp_path / "job.pdf",
        report.ReportInfo(task_name="shelf reach", work_period_h=8.0),
        picture_size=SMALL,
    )
    text = pdf_text(path)
    assert table_row(text, "middle deltoid").split()[-7:] == ["high", "90", "%", "level", "≥", "70", "%"]
    assert table_row(text, "trapezius II").split()[-5:] == ["caution", "median", "≥", "10", "%"]
    assert table_row(text, "infraspinatus I").split()[-5:] == ["high", "median", "≥", "14", "%"]
    words = " ".join(text.split())
    assert "sustained work (a task of 0.60 s repeated for 8 h)" in words
    assert "Jonsson's (1982) limits for work sustained an hour or more" in words


def test_joint_forces_and_stability_are_reported(tmp_path, job):
    """GH, SC and AC columns (given here, as the solver's result would have them) reach the findings and charts."""
    task, result = job
    given = result.copy()
    given["gh_force_N"] = [310.0, 455.0, 612.0, 540.0]
    given["gh_compression_N"] = given["gh_force_N"] * 0.9
    given["gh_stability_margin"] = [0.6, 0.4, -0.15, 0.1]
    for joint, scale in (("sc", 100.0), ("ac", 150.0)):
        for k, axis in enumerate("xyz"):
            given[f"{joint}_force_{axis}_N"] = scale * (k + 1) * np.arange(1, 5)
    given["capacity_exceeded"] = [0, 0, 1, 0]
    path = build(tmp_path, task, given)
    assert_report_pages(path)
    text = pdf_text(path)
    assert "Peak GH contact force: 612 N at t = 0.40 s." in text
    assert "Smallest GH stability margin: -0.15 at t = 0.40 s, OUTSIDE the stability cone" in text
    assert "Frames beyond the worker's capacity: 1 of 4, the first at t = 0.40 s." in " ".join(text.split())
    for title in ("Glenohumeral contact force and stability", "Girdle joint forces"):
        assert title in text
    assert "No GH contact force" not in text and "No SC/AC forces" not in text
    from shoulder_fmu.report import charts

    axis, stats = summary.task_axis(task), stats_of(task, given)
    assert charts.glenohumeral(stats, axis)[:8] == b"\x89PNG\r\n\x1a\n"
    assert charts.girdle_forces(stats, axis)[:8] == b"\x89PNG\r\n\x1a\n"
    assert charts.glenohumeral(stats_of(task, given.drop(columns="gh_force_N")), axis) is None


def test_flags_move_with_the_thresholds(job):
    task, result = job
    activations = with_activations(result, {"middle_deltoid": [0.10, 0.40, 0.83, 0.60]})
    short = summary.exposure(summary.task_axis(task))
    default = summary.muscle_table(stats_of(task, activations), report.Thresholds(), short).set_index("element")
    assert default.loc["middle deltoid", "flag"] == "high"
    strict = summary.muscle_table(
        stats_of(task, activations),
        report.Thresholds(peak_caution=85, peak_high=90, median_caution=50, median_high=60),
        short,
    ).set_index("element")
    assert strict.loc["middle deltoid", "flag"] == ""


def test_time_levels_are_those_of_the_time_distribution():
    """A load held 9 s at 20 % then 1 s at 80 % (frames 1 s apart): half the time is at or below 20 %, and 90 %
    of the time too; a level below which 95 % of the time lies is 80 %."""
    values = np.array([[20.0]] * 10 + [[80.0]])
    levels = summary.TimeLevels(1, (0.5, 0.9, 0.96))
    while not levels.done:
        levels.add(values, summary.time_weights(np.arange(11.0)))
        levels.next_pass()
    assert levels.values().tolist() == [[20.0, 20.0, 80.0]]


def test_critical_frame_follows_the_stated_rule(job):
    task, result = job
    given = with_activations(result, {"middle_deltoid": [0.1, 0.2, 0.9, 0.3]})
    given["gh_force_N"] = [300.0, 700.0, 500.0, 400.0]
    given["gh_stability_margin"] = [0.5, 0.6, 0.7, 0.1]
    moment = np.linalg.norm(given[summary.MOMENT_COLUMNS].to_numpy(), axis=1)
    extremes = stats_of(task, given).extremes
    assert summary.critical_frame(extremes) == (1, "gh")
    assert summary.critical_frame(extremes, "activation") == (2, "activation")
    assert summary.critical_frame(extremes, "margin") == (3, "margin")
    assert summary.critical_frame(extremes, "moment") == (int(np.argmax(moment)), "moment")
    # without the rule's columns: the largest shoulder moment, and the report says so
    without_gh = stats_of(task, given.drop(columns="gh_force_N")).extremes
    assert summary.critical_frame(without_gh, "gh") == (int(np.argmax(moment)), "moment")
    with pytest.raises(InputError, match="expected one of gh, moment, activation, margin"):
        summary.critical_frame(extremes, "elbow")


def test_the_axis_is_what_varies_over_the_frames():
    from shoulder_fmu.posture import load_holding_task

    sweep = summary.task_axis(load_holding_task(SUBJECT))  # one posture, 0-100 N in 20 N steps
    assert sweep.kind == "load" and sweep.label == "hand load (N)"
    assert sweep.frames == 6
    np.testing.assert_allclose([sweep.first, sweep.last, sweep.low, sweep.high], [0, 100, 0, 100], atol=1e-9)
    motion = summary.task_axis(make_task(50, dt=0.02, shoulder_elevation_deg=np.linspace(10, 90, 50)))
    assert motion.kind == "time" and motion.label == "time (s)"
    hold = summary.task_axis(make_task(20, dt=0.1, shoulder_elevation_deg=40.0, hand_force_z_N=-20.0))
    assert hold.kind == "time"  # a static hold recorded in time
    postures = summary.task_axis(make_task(3, dt=1.0, shoulder_elevation_deg=[20.0, 80.0, 45.0]))  # 3DSSPP-like
    assert postures.kind == "frame" and postures.at(2) == "frame 2"
    assert summary.exposure(postures, 8.0).sustained is False


def test_every_font_of_the_report_is_embedded(tmp_path, job):
    task, result = job
    path = build(tmp_path, task, result)
    fonts = subprocess.run(["pdffonts", str(path)], check=True, capture_output=True, text=True).stdout.splitlines()[2:]
    assert fonts  # the report has text
    for line in fonts:
        # name type encoding emb sub uni object ID: "emb" is the fourth column from the end
        assert line.split()[-5] == "yes", line


def test_the_report_speaks_the_users_language(tmp_path, job):
    from test_user_text import INTERNAL

    task, result = job
    text = pdf_text(build(tmp_path, task, result))
    assert INTERNAL.search(text) is None, INTERNAL.search(text)
    assert "Dickerson, Chaffin & Hughes (2007)" in " ".join(text.split())


def test_real_muscle_forces_appear_in_the_report(tmp_path, job):
    task, result = job
    text = pdf_text(build(tmp_path, task, result))
    table = summary.muscle_table(stats_of(task, result), report.Thresholds(), summary.exposure(summary.task_axis(task)))
    top = table.iloc[int(np.argmax(table["peak_pct"]))]
    assert f"{top.element}, {top.peak_pct:.1f} % of capacity" in text
    assert f"{result['gh_force_N'].max():.0f} N" in text


@pytest.mark.parametrize(
    "thresholds", [dict(peak_caution=80, peak_high=70), dict(median_high=-1.0), dict(peak_high=float("nan"))]
)
def test_bad_thresholds_are_refused(thresholds):
    with pytest.raises(InputError):
        report.Thresholds(**thresholds)


# ---- bad input: a clear error and no file ------------------------------------------------------------------------


def test_empty_task_gives_an_error_and_no_file(tmp_path, job):
    task, result = job
    with pytest.raises(InputError, match="no rows"):
        build(tmp_path, task.iloc[:0], result.iloc[:0])
    assert list(tmp_path.iterdir()) == []


def test_nan_frame_gives_an_error_naming_row_and_column_and_no_file(tmp_path, job):
    task, result = job
    bad = result.copy()
    bad.loc[2, "shoulder_moment_y_Nm"] = np.nan
    with pytest.raises(InputError, match="row 2.*shoulder_moment_y_Nm"):
        build(tmp_path, task, bad)
    assert list(tmp_path.iterdir()) == []
    bad_task = task.copy()
    bad_task.loc[1, "shoulder_elevation_deg"] = np.nan
    with pytest.raises(InputError, match="shoulder_elevation_deg"):
        build(tmp_path, bad_task, result)
    assert list(tmp_path.iterdir()) == []


def test_missing_bone_file_gives_an_error_and_no_file(tmp_path, job):
    task, result = job
    meshes = tmp_path / "bones"
    meshes.mkdir()
    for name in bones.BONE_BODY:
        if name != "ground_r_scapula.vtp":
            shutil.copy(DATA / "bones" / name, meshes / name)
    out = tmp_path / "out"
    with pytest.raises(InputError, match="ground_r_scapula.vtp: bone mesh file not found"):
        report.build_report(task, result, SUBJECT, OPTIONS, out / "job.pdf", bones_dir=meshes, picture_size=SMALL)
    assert not out.exists() or list(out.iterdir()) == []


def test_result_of_another_task_is_refused(tmp_path, job):
    task, result = job
    with pytest.raises(InputError, match="expected the result of this task"):
        build(tmp_path, task.iloc[:3], result)


# ---- command line -------------------------------------------------------------------------------------------------


def test_cli_report_of_a_task_and_of_a_result_table(tmp_path, job, capsys):
    task, result = job
    task.to_csv(tmp_path / "reach.csv", index=False)
    result.to_csv(tmp_path / "reach_results.csv", index=False)
    assert (
        main(
            [
                "report",
                str(tmp_path / "reach.csv"),
                "-o",
                str(tmp_path / "reach.pdf"),
                "--subject",
                "50F",
                "--analyst",
                "CLI Tester",
                "--png",
                "--size",
                "420x300",
                "--frame",
                "1",
            ]
        )
        == 0
    )
    assert_report_pages(tmp_path / "reach.pdf")
    text = pdf_text(tmp_path / "reach.pdf")
    assert "CLI Tester" in text and "Frame 1: t = 0.20 s, GH force" in " ".join(text.split())
    from PIL import Image

    assert Image.open(tmp_path / "reach.png").size == (420, 300)
    # a result table needs its task for the posture
    assert main(["report", str(tmp_path / "reach_results.csv"), "-o", str(tmp_path / "r.pdf")]) == 2
    assert "give its task with --task" in capsys.readouterr().err
    assert (
        main(
            [
                "report",
                str(tmp_path / "reach_results.csv"),
                "--task",
                str(tmp_path / "reach.csv"),
                "-o",
                str(tmp_path / "r.png"),
                "--size",
                "320x240",
                "--subject",
                "50F",
            ]
        )
        == 0
    )
    assert Image.open(tmp_path / "r.png").size == (320, 240)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--size", "big"], "expected WIDTHxHEIGHT"),
        (["--views", "front,under"], "unknown view 'under'"),
        (["--peak-caution", "90"], "caution threshold above"),
        (["--frame", "9"], "frame 9: expected an index from 0 to 3"),
    ],
)
def test_cli_bad_options_give_one_line_and_no_file(tmp_path, job, capsys, extra, message):
    task, _ = job
    task.to_csv(tmp_path / "reach.csv", index=False)
    assert main(["report", str(tmp_path / "reach.csv"), "-o", str(tmp_path / "x.png"), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not (tmp_path / "x.png").exists()


def test_cli_critical_rule_is_named_on_page_one(tmp_path, job, capsys):
    task, result = job
    task.to_csv(tmp_path / "reach.csv", index=False)
    assert (
        main(
            [
                "report",
                str(tmp_path / "reach.csv"),
                "-o",
                str(tmp_path / "m.pdf"),
                "--subject",
                "50F",
                "--critical",
                "moment",
                "--size",
                "420x300",
            ]
        )
        == 0
    )
    first = " ".join(pdf_pages(tmp_path / "m.pdf")[0].split())
    k = int(np.argmax(np.linalg.norm(result[summary.MOMENT_COLUMNS].to_numpy(), axis=1)))
    assert "Critical frame, the frame of the largest external shoulder moment (--critical gh," in first
    assert f"t = {task.time_s[k]:.2f} s (frame {k})" in first
    with pytest.raises(SystemExit):  # a frame index and a rule exclude each other
        main(["report", str(tmp_path / "reach.csv"), "--critical", "margin", "--frame", "1"])
    assert "not allowed with argument" in capsys.readouterr().err


def test_a_long_series_is_charted_through_its_envelope():
    # a whole shift has millions of frames: a chart draws each bin's lowest and highest point, in order, which is
    # the line through all of them at the chart's width; a short series is drawn as it is
    from shoulder_fmu.report.charts import envelope

    rng = np.random.default_rng(7)
    x = np.arange(100_003) * 0.01
    y = np.cumsum(rng.normal(size=x.size))
    y[5000:5100] = np.nan  # a gap: unsolved frames
    ex, ey = envelope(x, y, bins=1000)
    size = -(-x.size // 1000)
    assert len(ex) <= 3 * 1000 + size and np.all(np.diff(ex) > 0)
    assert np.isin(ex, x).all() and np.array_equal(ey, y[np.searchsorted(x, ex)], equal_nan=True)
    for start in range(0, x.size // size * size, size):  # every bin's extremes are drawn
        part = y[start : start + size]
        if np.isfinite(part).any():
            assert np.nanmin(part) in ey and np.nanmax(part) in ey
    assert np.isnan(ey).any()  # the gap stays a gap
    short_x, short_y = envelope(x[:2000], y[:2000], bins=1000)
    assert np.array_equal(short_x, x[:2000]) and np.array_equal(short_y, y[:2000], equal_nan=True)
