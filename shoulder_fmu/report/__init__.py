"""Job reports (docs/report.md): a multi-page PDF for a task and the picture of its critical frame as PNG.

    >>> from shoulder_fmu import report
    >>> report.build_report(task, result, subject, options, "renders/job.pdf", report.ReportInfo(task_name="job"))

A long task and its result are read in parts (``report.task_table``, ``report.result``): the report holds a part
of each at a time and the few frames it names.

The PDF is written to a temporary file beside the target and moved into place only when complete: bad input or
a failed render leave no partial file.
"""

from __future__ import annotations

import dataclasses
import datetime
import pathlib

import numpy as np
import pandas as pd

from shoulder_fmu import _native as nat
from shoulder_fmu.errors import InputError
from shoulder_fmu.report import charts, summary
from shoulder_fmu.report.result import ResultParts, ResultStats, summarise
from shoulder_fmu.report.summary import HAND_FORCE_COLUMNS, TaskAxis, Thresholds
from shoulder_fmu.report.task_table import TaskFrames, TaskTable, pick
from shoulder_fmu.run_summary import MARGIN_TOLERANCE

__all__ = [
    "PICTURE_SIZE",
    "RESULT_COLUMNS",
    "ReportInfo",
    "ResultParts",
    "TaskTable",
    "Thresholds",
    "build_report",
    "pick_frames",
    "picture_caption",
    "render_frame",
]

DEFAULT_VIEWS = ("front", "side", "top")
#: Every result column a report reads (of a long result file, only these are read).
RESULT_COLUMNS = [
    "time_s",
    *summary.ACTIVATION_COLUMNS,
    *[
        f"{joint}_{kind}moment_{axis}_Nm"
        for joint in ("shoulder", "elbow")
        for kind in ("", "static_")
        for axis in "xyz"
    ],
    "gh_force_N",
    "gh_compression_N",
    "gh_stability_margin",
    "gh_force_x_N",
    "gh_force_y_N",
    "gh_force_z_N",
    "capacity_exceeded",
    *[f"{joint}_force_{axis}_N" for joint in ("sc", "ac") for axis in "xyz"],
    "scapulothoracic_superior_N",
    "scapulothoracic_inferior_N",
]
#: Pixels of the report's picture: sharp at the page width (about 170 mm) when printed at 200 dpi.
PICTURE_SIZE = (1400, 1050)


@dataclasses.dataclass(frozen=True)
class ReportInfo:
    """The header of the report (3DSSPP's "task", "analyst", "company", "comments"), and ``work_period_h``: how
    long the task is repeated without a break (None: its own duration), which decides its exposure rule."""

    task_name: str = "task"
    analyst: str = ""
    company: str = ""
    comments: str = ""
    date: str = dataclasses.field(default_factory=lambda: datetime.date.today().isoformat())
    work_period_h: float | None = None


def _subject_text(subject) -> str:
    return subject.label


def _frames_text(axis: TaskAxis) -> str:
    if axis.kind == "load":
        return f"{axis.frames} load cases, hand load {axis.low:.0f}–{axis.high:.0f} N"
    if axis.kind == "frame":
        return f"{axis.frames} separate posture{'s' * (axis.frames != 1)}"
    return f"{axis.frames} ({axis.first:.2f}–{axis.last:.2f} s)"


def _header(info: ReportInfo, subject, options, exposure: summary.Exposure):
    import shoulder_fmu

    rows = [
        ("Task", info.task_name),
        ("Analyst", info.analyst or "—"),
        ("Company", info.company or "—"),
        ("Date", info.date),
        ("Subject", _subject_text(subject)),
        ("Arm", options.side),
        ("Mode", "dynamic (inertia included)" if options.dynamics else "static"),
        ("Muscle stress", f"{options.specific_tension_N_per_cm2:g} N/cm² × strength {options.strength_scale:g}"),
        ("Stability ϑ", f"{options.stability_multiplier:g}"),
        ("Frames", _frames_text(exposure.axis)),
        ("Exposure", exposure.task_words()),
        ("Software", f"shoulder-fmu {shoulder_fmu.__version__} (native core {nat.sm_version().decode()})"),
    ]
    if info.comments:
        rows.append(("Comments", info.comments))
    return rows


def _findings(
    task: TaskTable,
    frames: TaskFrames,
    stats: ResultStats,
    exposure: summary.Exposure,
    muscles: pd.DataFrame | None,
    thresholds: Thresholds,
) -> list[str]:
    axis = exposure.axis
    frame, rule = stats.critical
    posture = frames.rows.loc[frame]
    load_low, load_high = task.survey.load_low, task.survey.load_high
    others = ", ".join(f"--critical {r}" for r in summary.CRITICAL_RULES if r != rule)
    lines = [
        f"<b>Critical frame</b>, the frame of {summary.CRITICAL_RULES[rule]} ({others} choose another rule): "
        f"{axis.where(frame)}; posture: plane of elevation "
        f"{posture.shoulder_plane_of_elevation_deg:.0f}°, elevation {posture.shoulder_elevation_deg:.0f}°, elbow "
        f"flexion {posture.elbow_flexion_deg:.0f}°, hand load {summary.hand_load(frames.rows.loc[[frame]])[0]:.0f} N.",
        f"Hand load {load_low:.0f} N throughout the task."
        if round(load_low) == round(load_high)
        else f"Hand load {load_low:.0f}–{load_high:.0f} N over the task.",
    ]
    moment = stats.extremes["moment"]
    lines.append(f"Largest external shoulder moment: {moment.value:.1f} N·m at {axis.at(moment.frame)}.")
    if "gh" in stats.extremes:
        gh = stats.extremes["gh"]
        lines.append(f"Peak GH contact force: {gh.value:.0f} N at {axis.at(gh.frame)}.")
    if "margin" in stats.extremes:
        margin = stats.extremes["margin"]
        where = (
            "inside the stability cone"
            if margin.value >= -MARGIN_TOLERANCE
            else "OUTSIDE the stability cone (dislocation risk)"
        )
        lines.append(f"Smallest GH stability margin: {margin.value:.2f} at {axis.at(margin.frame)}, {where}.")
    if stats.beyond_capacity is not None:
        count, first = stats.beyond_capacity
        lines.append(
            f"Frames beyond the worker's capacity: {count} of {stats.rows}, the first at {axis.at(first)}."
            if count
            else "Every frame is within the worker's muscle capacity."
        )
    if muscles is None:
        lines.append("Muscle forces are not in the result table: no muscle table, lines of action drawn grey.")
        return lines
    top = muscles.iloc[int(np.argmax(muscles["peak_pct"]))]
    lines.append(
        f"Most loaded muscle element: {top.element}, {top.peak_pct:.1f} % of capacity at "
        f"{axis.at(int(top.peak_frame))}."
    )
    lines.append(f"<b>Exposure</b>: {exposure.task_words()}. Flags follow {exposure.rule_words(thresholds)}.")
    context = f"{exposure.task_words()}, {'sustained-work' if exposure.sustained else 'peak'} rule"
    for flag in ("over capacity", "high", "caution"):
        rows = muscles[muscles["flag"] == flag]
        if len(rows):
            reasons = " or ".join(dict.fromkeys(rows["why"]))
            lines.append(f"<b>Flagged {flag}</b> ({reasons}; {context}): {', '.join(rows['element'])}.")
    if not (muscles["flag"] != "").any():
        lines.append(f"No muscle element is flagged ({context}).")
    return lines


NOTES = [
    "Model: Dickerson, Chaffin &amp; Hughes (2007), as implemented in shoulder-fmu: shoulder rhythm fitted to measured "
    "kinematics (Belli et al. 2023), 38 muscle elements from Seth et al. (2019), the Delft model and arm26 "
    "(Holzbaur et al. 2005); sternohyoid, omohyoid, subclavius and sternocleidomastoid are placed from landmarks "
    "(estimates). Ligaments are inactive unless switched on.",
    "% of capacity is the predicted muscle force over its maximum, PCSA × specific tension × strength scale "
    "(88 N/cm² by default, as in the model's paper). It stands in for %MVC; the flag thresholds come from EMG studies.",
    "Flag thresholds (defaults, configurable): Jonsson (1982), Measurement and evaluation of local muscular strain "
    "in the shoulder during constrained work, J Human Ergol 11:73-88: for work of an hour or more, the median load "
    "level (50 % of the time below it) should stay below 10 % MVC (at most 14 %) and the peak load level (90 % of the "
    "time below it) below 50 % MVC (at most 70 %). Sustained work (a recording an hour long, or a task repeated that "
    "long: --work-period-h) is judged on both levels of each muscle's time distribution (frames weighted by their "
    "share of the time). A shorter or intermittent task, a load sweep or separate postures is judged on each "
    "muscle's highest value against the peak limits: the median limits presume an hour's exposure, which a short "
    "task does not have, and the frames of a sweep are not a time distribution.",
    "Dynamic moments include segment inertia from the posture low-passed at the filter cut-off (2nd-order "
    "Butterworth, zero lag, as in the model's paper); static leaves inertia out. Both come from the same frames.",
    "GH stability: the force of the humerus on the glenoid must lie inside the cone of the Lippitt &amp; Matsen "
    "(1993) dislocation ratios (51, 33, 29, 40, 56, 43, 30, 35 % from superior through anterior, inferior, posterior) "
    "times the stability multiplier ϑ; the 45° labels are our reading of figure 2 of the model's paper. Margin 1 is pure "
    "compression, 0 on the cone, below 0 outside.",
    "A frame beyond capacity (no solution within the muscles' maximum forces) is solved again without the upper "
    "bounds: its activations exceed 100 % and the frame is flagged.",
    "Picture: bone surfaces of Holzbaur, Murray &amp; Delp (2005) from OpenSim arm26 (CC BY 3.0), placed on the model's "
    "segment frames by landmarks and scaled to the subject; the hand is drawn as an ellipsoid and forearm rotation as "
    "a rigid turn of radius and ulna. The stability cone and the force arrows are drawn over the bones. Lines of "
    "action are the model's, so they may pass beside the drawn bone surfaces by a few millimetres.",
]


def picture_caption(stats: ResultStats, axis: summary.TaskAxis, chosen: bool) -> str:
    """'Critical frame (the peak GH contact force): t = 1.40 s (frame 70), GH force 1186 N' of the frame pictured,
    or 'Frame 3: ...' for a frame ``chosen`` by index."""
    frame, rule = stats.shown, stats.critical[1]
    text = (
        f"Frame {frame}" + ("" if axis.kind == "frame" else f": {axis.at(frame)}")
        if chosen
        else f"Critical frame ({summary.CRITICAL_RULES[rule]}): {axis.where(frame)}"
    )
    if "gh_force_N" in stats.columns:
        text += f", GH force {stats.shown_row['gh_force_N']:.0f} N"
    return text


def _trimmed(picture: np.ndarray, margin: int = 8) -> np.ndarray:
    """The picture without the white rows under its legend (the page needs no empty space)."""
    drawn = np.flatnonzero(np.any(picture < 247, axis=(1, 2)))
    return picture[: min(len(picture), drawn[-1] + 1 + margin)] if len(drawn) else picture


def pick_frames(task: TaskTable, stats: ResultStats, options) -> tuple[TaskAxis, TaskFrames]:
    """The frames the report names (the first, the critical and the pictured one, the extremes', the first beyond
    capacity, each muscle's peak) picked from ``task`` in one pass (``task_table.pick``, with ``options``), and the
    task's axis knowing its values there."""
    named = [0, stats.critical[0], stats.shown, *(e.frame for e in stats.extremes.values())]
    if stats.beyond_capacity is not None and stats.beyond_capacity[1] is not None:
        named.append(stats.beyond_capacity[1])
    if stats.peak_frame is not None:
        named += stats.peak_frame.tolist()
    frames = pick(task, named, options)
    return task.survey.axis().naming(frames.rows), frames


def render_frame(
    frames: TaskFrames,
    stats: ResultStats,
    subject,
    options,
    views=DEFAULT_VIEWS,
    size=PICTURE_SIZE,
    bones_dir=None,
    caption: str | None = None,
) -> np.ndarray:
    """The picture of the frame ``stats.shown`` (views with legend, ``caption`` above) as an RGB array: its
    geometry from its native inputs (``frames``: picked with it and the first frame, on which the bones are
    fitted), its activations and GH force from its result row, the GH arrow at the task's scale."""
    from shoulder_fmu import geometry, render
    from shoulder_fmu.analysis import with_task_side
    from shoulder_fmu.model import Options, ShoulderModel
    from shoulder_fmu.render import GH_FORCE_COLUMNS
    from shoulder_fmu.render.scene import GH_ARROW_MAX_M, HAND_ARROW_MAX_M, arrow_scale, check_views
    from shoulder_fmu.task import TIME_COLUMN

    views = check_views(views)
    options = with_task_side(options or Options(), frames.rows)
    computed = np.unique([0, stats.shown])
    time = frames.rows.loc[computed, TIME_COLUMN].to_numpy()
    model = ShoulderModel(subject, options)
    g = geometry.of_inputs(model, frames.inputs_of(computed), time, computed, frames.source)
    row = stats.shown_row
    activation = gh_force = None
    if set(summary.ACTIVATION_COLUMNS) <= stats.columns:
        activation = row[summary.ACTIVATION_COLUMNS].to_numpy(dtype=float)[None]
    if set(GH_FORCE_COLUMNS) <= stats.columns:
        gh_force = row[GH_FORCE_COLUMNS].to_numpy(dtype=float)[None]
    arrows = (
        arrow_scale(stats.largest_gh_force_N, GH_ARROW_MAX_M),
        arrow_scale(frames.largest_hand_load_N, HAND_ARROW_MAX_M),
    )
    (state,) = render.posed_states(
        g.frames[computed == stats.shown],
        frames.rows.loc[[stats.shown], HAND_FORCE_COLUMNS].to_numpy(dtype=float),
        subject,
        options,
        options.side,
        arrows,
        activation,
        gh_force,
    )
    with render.Renderer(g.frames[0], bones_dir) as renderer:
        return renderer.figure(state, views, size, caption=caption).image


def build_report(
    task: pd.DataFrame | TaskTable,
    result: pd.DataFrame | ResultParts,
    subject,
    options,
    path,
    info: ReportInfo = ReportInfo(),
    thresholds: Thresholds = Thresholds(),
    views=DEFAULT_VIEWS,
    png_path=None,
    bones_dir=None,
    picture_size=PICTURE_SIZE,
    frame: int | None = None,
    critical: str = "gh",
    source: str = "results",
) -> pathlib.Path:
    """Write the PDF report of ``result`` (a result table of ``task``, same frames; a long one as ResultParts,
    read a part at a time, and its task as a TaskTable) to ``path``; with ``png_path`` also the picture as PNG. The
    picture shows ``frame`` (index), by default the critical frame by the rule ``critical`` (a key of
    ``summary.CRITICAL_RULES``). Returns the PDF path."""
    from shoulder_fmu.render import write_png
    from shoulder_fmu.render.scene import check_views
    from shoulder_fmu.report.pdf import png_bytes, write_pdf
    from shoulder_fmu.writers import write_atomically

    path = pathlib.Path(path)
    if path.suffix.lower() != ".pdf":
        raise InputError(f"report file {path.name!r}: expected a .pdf name", source=str(path))
    check_views(views)
    if not isinstance(task, TaskTable):
        task = TaskTable.of_table(task)  # validated once: the picture's native inputs take it as it is
    if isinstance(result, pd.DataFrame):
        result = ResultParts.of_table(result, source)
    exposure = summary.exposure(task.survey.axis(), info.work_period_h)
    stats = summarise(result, task, exposure.axis, critical, frame)
    axis, frames = pick_frames(task, stats, options)
    exposure = dataclasses.replace(exposure, axis=axis)
    muscles = summary.muscle_table(stats, thresholds, exposure) if stats.peak_pct is not None else None
    caption = picture_caption(stats, axis, frame is not None)
    picture = render_frame(frames, stats, subject, options, views, picture_size, bones_dir, caption)

    if muscles is not None:
        muscle_note = (
            f"{exposure.task_words().capitalize()}: flags follow {exposure.rule_words(thresholds)}; over "
            "capacity above 100 %. The rule column names the level each flagged muscle reached."
            + (
                " Median and 90 % level: the loads each muscle stays below for 50 % and 90 % of the task's "
                "time (Jonsson's median and peak load levels)."
                if axis.kind == "time"
                else ""
            )
        )
    else:
        muscle_note = (
            "Muscle forces are not in this result table (no activation_&lt;name&gt; columns), so there is "
            "no muscle table."
        )
    over = {"time": "over time", "load": "against the hand load", "frame": "by frame"}[axis.kind]
    chart_list = [
        (
            f"Most loaded muscles {over}",
            charts.top_activations(stats, axis, thresholds=thresholds),
            "Peak thresholds as dashed lines." if muscles is not None else "No muscle forces in the result table.",
        ),
        (
            "Shoulder moments, static against dynamic",
            charts.moments(stats, axis),
            "External moment at the GH centre, global axes (+x right, +y forward, +z up), of the hand load, segment "
            "weights and (dynamic) inertia.",
        ),
        (
            "Glenohumeral contact force and stability",
            charts.glenohumeral(stats, axis),
            "Force of the humerus on the glenoid, and its margin to the stability cone: 1 pure compression, 0 on the "
            "cone, below 0 outside (shaded)."
            if "gh_force_N" in stats.columns
            else "No GH contact force in the result table.",
        ),
        (
            "Girdle joint forces",
            charts.girdle_forces(stats, axis),
            "SC and AC contact forces, global axes; scapulothoracic contact at the scapula's angles."
            if "sc_force_x_N" in stats.columns
            else "No SC/AC forces in the result table.",
        ),
    ]
    footer = f"shoulder-fmu job report — {info.task_name} — {_subject_text(subject)} — {info.date}"
    legend = (
        "Lines of action: colour and width by % of capacity, light and thin at rest. Black arrow: the force of "
        "the humerus on the glenoid, pointing into it, which must stay inside the green stability cone; grey "
        "arrow: the hand load; values in newtons."
    )
    write_atomically(
        path,
        lambda tmp: write_pdf(
            tmp,
            _header(info, subject, options, exposure),
            _findings(task, frames, stats, exposure, muscles, thresholds),
            png_bytes(_trimmed(picture)),
            f"{caption}. {legend}",
            muscles,
            axis,
            muscle_note,
            chart_list,
            NOTES,
            footer,
        ),
    )
    if png_path is not None:
        write_png(png_path, picture)
    return path
