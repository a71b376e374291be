"""The numbers of a job report, from a result table and its task: what the task's frames are (a motion in time,
a load sweep or separate postures: the charts' x axis), the exposure rule its flags follow, per-muscle peaks and
levels with flags, the critical frame by a stated rule, and the task's peaks (docs/report.md)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np
import pandas as pd

from shoulder_fmu import _native as nat
from shoulder_fmu.errors import InputError
from shoulder_fmu.run_summary import display_name
from shoulder_fmu.task import TIME_COLUMN, task_side

ACTIVATION_COLUMNS = [f"activation_{m}" for m in nat.MUSCLES]
MOMENT_COLUMNS = ["shoulder_moment_x_Nm", "shoulder_moment_y_Nm", "shoulder_moment_z_Nm"]
HAND_FORCE_COLUMNS = ["hand_force_x_N", "hand_force_y_N", "hand_force_z_N"]
#: Jonsson (1982) set his limits for work sustained an hour or more.
SUSTAINED_H = 1.0
#: Frames at most this far apart (median step) are a motion sampled in time (a recording, or a simulation at 4 Hz
#: or more); farther apart they are separate postures (a 3DSSPP batch file's are 1 s apart). An ESTIMATE: no
#: recording of a task is sampled that slowly, and no list of postures that fast.
SAMPLED_STEP_S = 0.25
#: Jonsson's (1982) levels of the amplitude probability distribution: the median (50 % of the time below it) and
#: the peak level (90 % of the time below it).
MEDIAN_LEVEL, PEAK_LEVEL = 0.5, 0.9
#: The rules a critical frame is chosen by (--critical), and what they pick.
CRITICAL_RULES = {
    "gh": "the peak GH contact force",
    "moment": "the largest external shoulder moment",
    "activation": "the highest load of any muscle element",
    "margin": "the smallest GH stability margin",
}
_CRITICAL_COLUMNS = {
    "gh": ["gh_force_N"],
    "moment": MOMENT_COLUMNS,
    "activation": ACTIVATION_COLUMNS,
    "margin": ["gh_stability_margin"],
}


@dataclasses.dataclass(frozen=True)
class Thresholds:
    """Flag thresholds in % of capacity (force over maximum force, the model's stand-in for %MVC).

    Defaults: Jonsson (1982), limits for muscular work sustained an hour or more (amplitude probability
    distribution of the EMG, shoulder muscles in constrained work): the median load level should not exceed 10 %
    MVC and must not exceed 14 %; the peak load level should not exceed 50 % and must not exceed 70 %. "caution"
    flags a muscle past the first of a pair, "high" past the second. A short task is judged on the peak limits
    alone, applied to its highest value (``Exposure``)."""

    peak_caution: float = 50.0
    peak_high: float = 70.0
    median_caution: float = 10.0
    median_high: float = 14.0

    def __post_init__(self):
        for name, value in dataclasses.asdict(self).items():
            if not (np.isfinite(value) and 0.0 < value <= 1000.0):
                raise InputError(f"{value} %: expected a threshold in 0-1000 %", field=name)
        if self.peak_caution > self.peak_high or self.median_caution > self.median_high:
            raise InputError(
                "a caution threshold above its high threshold: expected caution <= high", field="thresholds"
            )


@dataclasses.dataclass(frozen=True)
class TaskAxis:
    """What varies over a task's frames, for the x axis of its charts and to say where a value occurs: ``kind``
    'time' (a motion or hold sampled in time: time_s), 'load' (one posture under a changing hand load: its
    magnitude, N) or 'frame' (separate postures: the frame index); ``frames`` how many; ``first``, ``last``,
    ``low`` and ``high`` its first, last, smallest and largest value; ``known`` its value at the frames the report
    names (``naming``: a long task's values are not held)."""

    kind: str
    frames: int
    first: float
    last: float
    low: float
    high: float
    known: Mapping[int, float] = dataclasses.field(default_factory=dict)

    @property
    def label(self) -> str:
        return {"time": "time (s)", "load": "hand load (N)", "frame": "frame"}[self.kind]

    @property
    def columns(self) -> list[str]:
        """The task columns its values come from (``of``; of a 'frame' axis, time_s: the frames' count)."""
        return HAND_FORCE_COLUMNS if self.kind == "load" else [TIME_COLUMN]

    def of(self, part: pd.DataFrame, first: int) -> np.ndarray:
        """Its values at the frames of ``part``, a part of the task (its ``columns``) from frame ``first`` on."""
        if self.kind == "time":
            return part[TIME_COLUMN].to_numpy(dtype=float)
        if self.kind == "load":
            return hand_load(part)
        return np.arange(first, first + len(part), dtype=float)

    def naming(self, rows: pd.DataFrame) -> TaskAxis:
        """The axis knowing its values at the frames of ``rows`` (rows of the task table, indexed by frame)."""
        if self.kind == "frame":
            return self
        return dataclasses.replace(self, known=dict(zip(rows.index.tolist(), self.of(rows, 0).tolist())))

    def value(self, frame: int) -> float:
        """Its value at a frame it knows (``naming``); any frame's index on a 'frame' axis."""
        return float(frame) if self.kind == "frame" else self.known[frame]

    def at(self, frame: int) -> str:
        """Where a frame is, in the axis' terms: 't = 1.40 s', 'hand load 80 N', 'frame 3'."""
        if self.kind == "time":
            return f"t = {self.value(frame):.2f} s"
        if self.kind == "load":
            return f"hand load {self.value(frame):.0f} N"
        return f"frame {frame}"

    def where(self, frame: int) -> str:
        """``at`` with the frame index: 't = 1.40 s (frame 70)', 'hand load 80 N (frame 4)', 'frame 3'."""
        return self.at(frame) + ("" if self.kind == "frame" else f" (frame {frame})")


def hand_load(task: pd.DataFrame) -> np.ndarray:
    """Each frame's hand load, N (the magnitude of the hand force), computed a part at a time: a whole shift's
    three columns copied at once would take 70 MB."""
    from shoulder_fmu.task import PART_ROWS

    parts = range(0, len(task), PART_ROWS)
    forces = (task[HAND_FORCE_COLUMNS].iloc[start : start + PART_ROWS].to_numpy(dtype=float) for start in parts)
    return np.concatenate([np.linalg.norm(force, axis=1) for force in forces]) if len(task) else np.empty(0)


class TaskSurvey:
    """What a report says of a whole task, found from its parts as they come (``add`` each validated part, in
    order), holding none of them: its axis (``axis``: a load sweep when the posture stays the same and the hand
    load rises, or falls, from frame to frame; a motion in time when the median interval between frames is at
    most SAMPLED_STEP_S; else separate postures), the range of its hand load and its side."""

    def __init__(self):
        self.frames = 0
        self.side: str | None = None
        self.load_low, self.load_high = np.inf, -np.inf
        self._time = self._load = (np.nan, np.nan)  # the first and the last frame's
        self._rising = self._falling = True  # the hand load from frame to frame
        self._posture: dict[str, tuple[float, float]] = {}  # each angle's smallest and largest value
        # the median interval is at most SAMPLED_STEP_S exactly when at least half the intervals are, or (an even
        # count) when half are and the middle two average to at most it: the count, the longest of those at most
        # it and the shortest of the others decide
        self._short_steps, self._longest_short, self._shortest_long = 0, -np.inf, np.inf

    def add(self, part: pd.DataFrame) -> None:
        time, load = part[TIME_COLUMN].to_numpy(dtype=float), hand_load(part)
        if self.frames == 0:
            self.side = task_side(part)
            self._time, self._load = (time[0], np.nan), (load[0], np.nan)
        steps = np.diff(time, prepend=self._time[1]) if self.frames else np.diff(time)
        load_steps = np.diff(load, prepend=self._load[1]) if self.frames else np.diff(load)
        self.frames += len(part)
        self._time, self._load = (self._time[0], time[-1]), (self._load[0], load[-1])
        self._rising = self._rising and bool(np.all(load_steps > 1e-9))
        self._falling = self._falling and bool(np.all(load_steps < -1e-9))
        self.load_low, self.load_high = min(self.load_low, load.min()), max(self.load_high, load.max())
        for c in part.columns:
            if c.endswith("_deg"):
                values = part[c].to_numpy(dtype=float)
                low, high = self._posture.get(c, (np.inf, -np.inf))
                self._posture[c] = (min(low, values.min()), max(high, values.max()))
        short = steps <= SAMPLED_STEP_S
        self._short_steps += int(short.sum())
        if short.any():
            self._longest_short = max(self._longest_short, float(steps[short].max()))
        if not short.all():
            self._shortest_long = min(self._shortest_long, float(steps[~short].min()))

    def _median_step_is_short(self) -> bool:
        """np.median(np.diff(time)) <= SAMPLED_STEP_S, of the whole task."""
        steps, short = self.frames - 1, self._short_steps
        if 2 * short != steps:
            return 2 * short > steps
        return (self._longest_short + self._shortest_long) / 2 <= SAMPLED_STEP_S

    def axis(self) -> TaskAxis:
        if self.frames > 1:
            posture_range = max(high - low for low, high in self._posture.values())
            if posture_range < 1e-6 and (self._rising or self._falling):
                first, last = self._load
                return TaskAxis("load", self.frames, first, last, self.load_low, self.load_high)
            if self._median_step_is_short():
                first, last = self._time
                return TaskAxis("time", self.frames, first, last, first, last)
        return TaskAxis("frame", self.frames, 0.0, self.frames - 1.0, 0.0, self.frames - 1.0)


def task_axis(task: pd.DataFrame) -> TaskAxis:
    """The axis of a validated task table (``TaskSurvey``)."""
    survey = TaskSurvey()
    survey.add(task)
    return survey.axis()


@dataclasses.dataclass(frozen=True)
class Exposure:
    """How the task's muscle loads are judged. ``sustained``: work of SUSTAINED_H or more (the task repeated for
    ``work_period_h``, or a recording that long): Jonsson's limits on the median and the 90 % level of the time
    distribution; otherwise (a short or intermittent task, a load sweep, separate postures) each muscle's peak
    against the peak limits."""

    axis: TaskAxis
    work_period_h: float | None = None

    @property
    def duration_s(self) -> float | None:
        """The task's duration when its frames are a motion in time, else None."""
        return self.axis.last - self.axis.first if self.axis.kind == "time" else None

    @property
    def sustained(self) -> bool:
        if self.duration_s is None:
            return False
        hours = self.work_period_h if self.work_period_h is not None else self.duration_s / 3600.0
        return hours >= SUSTAINED_H

    def task_words(self) -> str:
        """'a short task of 2.00 s', 'sustained work (a 2.00 s task repeated for 8 h)', 'a load sweep of 6 load
        cases', '4 separate postures'."""
        n = self.axis.frames
        if self.axis.kind == "load":
            return f"a load sweep of {n} load cases"
        if self.axis.kind == "frame":
            return f"{n} separate postures" if n > 1 else "one posture"
        if self.sustained:
            repeated = f" repeated for {self.work_period_h:g} h" if self.work_period_h is not None else ""
            return f"sustained work (a task of {self.duration_s:.2f} s{repeated})"
        return f"a short task of {self.duration_s:.2f} s"

    def rule_words(self, thresholds: Thresholds) -> str:
        """The rule the flags follow, with its thresholds and source."""
        t = thresholds
        if self.sustained:
            return (
                f"Jonsson's (1982) limits for work sustained an hour or more on the time distribution of each "
                f"muscle's load: caution when the median reaches {t.median_caution:g} % or the 90 % level (90 % of "
                f"the time below it, Jonsson's peak load level) {t.peak_caution:g} %, high at {t.median_high:g} % "
                f"or {t.peak_high:g} %"
            )
        why = (
            "the limits on the median load are for work sustained an hour or more (say how long the task is "
            "repeated with --work-period-h)"
            if self.axis.kind == "time"
            else "its frames are not a time series, so limits on how long a load lasts do not apply"
        )
        return (
            f"each muscle's peak: caution at {t.peak_caution:g} % of capacity or more, high at {t.peak_high:g} % "
            f"(the peak limits of Jonsson 1982, applied to the highest value); {why}"
        )


def exposure(axis: TaskAxis, work_period_h: float | None = None) -> Exposure:
    """The exposure of a task of the axis ``axis``; ``work_period_h``: how long the task is repeated without a
    break (default: its own duration)."""
    if work_period_h is not None and not (np.isfinite(work_period_h) and 0.0 < work_period_h <= 24.0):
        raise InputError(f"{work_period_h} h: expected a work period of 0-24 hours", field="work_period_h")
    return Exposure(axis, work_period_h)


def time_weights(time: np.ndarray, before: float | None = None, after: float | None = None) -> np.ndarray:
    """Each frame's share of the task's time, unnormalised: half the interval to each neighbour, ``before`` and
    ``after`` the times of the frames either side of these (None at the task's ends; a one-frame task weighs 1)."""
    if len(time) == 1 and before is None and after is None:
        return np.ones(1)
    extended = np.concatenate([[before] if before is not None else [], time, [after] if after is not None else []])
    step = np.diff(extended)
    weights = np.zeros(len(extended))
    weights[:-1] += step / 2
    weights[1:] += step / 2
    return weights[before is not None : len(weights) - (after is not None)]


def _order_keys(values: np.ndarray) -> np.ndarray:
    """Unsigned integers in the order of the float64 ``values`` (-0.0 taken as 0.0): their bit patterns, the sign
    bit set for the positive and every bit flipped for the negative."""
    bits = (np.asarray(values, dtype=np.float64) + 0.0).view(np.uint64)
    keys = bits >> np.uint64(63)
    np.negative(keys, out=keys)  # all ones for the negative, zero for the positive
    keys |= np.uint64(1 << 63)
    keys ^= bits
    return keys


class TimeLevels:
    """The ``levels`` of the time distribution of several series (the value below which each spends that share
    of the time, frames weighted by ``time_weights``) over a task that comes in consecutive parts, exactly: the
    smallest value v of a series whose frames at or below v weigh at least ``level - 1e-12`` of the time, as a sort
    of the whole series would find it, in bounded memory. Radix selection on the values' order keys
    (``_order_keys``), 16 bits a pass: each pass (``add`` every part, then ``next_pass``) sums the weights of the
    frames whose key has the bits found so far by their next 16 bits, and keeps the 16 bits where the level is
    reached; after PASSES passes every bit is known. The weights are summed in another order than the sort's
    cumulative sum, so a level that a frame reaches within rounding (1e-16 of the time) of the 1e-12 allowance
    could fall on its neighbour: the same allowance a sort has for its own rounding."""

    DIGIT_BITS = 16
    PASSES = 64 // DIGIT_BITS

    def __init__(self, series: int, levels: tuple[float, ...]):
        self.levels = np.asarray(levels, dtype=float)
        self.passes_done = 0
        self.total = 0.0  # the weight of every frame
        self._prefix = np.zeros((series, len(levels)), dtype=np.uint64)  # the key bits found so far
        self._below = np.zeros((series, len(levels)))  # the weight of the frames below them
        self._weights = np.zeros((series, 1, 1 << self.DIGIT_BITS))  # the first pass: one for all levels

    @property
    def done(self) -> bool:
        return self.passes_done == self.PASSES

    def add(self, values: np.ndarray, weights: np.ndarray) -> None:
        """A part's values (frames x series) and its frames' weights, in this pass."""
        keys = _order_keys(values)
        shift = np.uint64(64 - self.DIGIT_BITS * (self.passes_done + 1))
        digits = ((keys >> shift) & np.uint64((1 << self.DIGIT_BITS) - 1)).astype(np.intp)
        if self.passes_done == 0:  # every frame counts, alike for every level
            self.total += float(weights.sum())
            flat = digits + np.arange(digits.shape[1]) * self._weights.shape[-1]  # series by series
            np.add.at(self._weights.reshape(-1), flat.ravel(), np.repeat(weights, digits.shape[1]))
            return
        found = keys >> (shift + np.uint64(self.DIGIT_BITS))
        for series, level in np.ndindex(self._prefix.shape):
            inside = found[:, series] == self._prefix[series, level]
            np.add.at(self._weights[series, level], digits[inside, series], weights[inside])

    def next_pass(self) -> None:
        """Keep the next 16 bits of each level's key, found in the pass just done."""
        for series, level in np.ndindex(self._prefix.shape):
            weights = self._weights[series, min(level, self._weights.shape[1] - 1)]
            cumulative = self._below[series, level] + np.cumsum(weights)
            reached = int(np.searchsorted(cumulative, (self.levels[level] - 1e-12) * self.total))
            digit = min(reached, int(np.flatnonzero(weights)[-1]))  # rounding may leave the level just short
            if digit:
                self._below[series, level] = cumulative[digit - 1]
            self._prefix[series, level] = (self._prefix[series, level] << np.uint64(self.DIGIT_BITS)) | np.uint64(digit)
        self.passes_done += 1
        self._weights = np.zeros((*self._prefix.shape, 1 << self.DIGIT_BITS))

    def values(self) -> np.ndarray:
        """(series x levels) the levels' values, once ``done``."""
        keys = self._prefix
        bits = np.where(keys >> np.uint64(63), keys & ~np.uint64(1 << 63), ~keys)
        return bits.view(np.float64)


def muscle_table(stats, thresholds: Thresholds, exposure: Exposure) -> pd.DataFrame:
    """One row per element in the result table's order: element, peak_pct, peak_frame, median_pct and
    level90_pct (the time distribution's median and 90 % level; NaN unless the frames are a motion in time),
    flag ('', 'caution', 'high', 'over capacity') and why (the criterion it met, e.g. 'peak ≥ 50 %'); ``stats``:
    the result's numbers (``report.result.summarise``)."""
    peak, peak_frame = stats.peak_pct, stats.peak_frame
    median = level = np.full(len(peak), np.nan)
    if stats.time_levels is not None:
        median, level = stats.time_levels.T
    t = thresholds
    if exposure.sustained:
        tests = [
            ("high", level, t.peak_high, "90 % level"),
            ("high", median, t.median_high, "median"),
            ("caution", level, t.peak_caution, "90 % level"),
            ("caution", median, t.median_caution, "median"),
        ]
    else:
        tests = [("high", peak, t.peak_high, "peak"), ("caution", peak, t.peak_caution, "peak")]
    flags, why = np.full(len(peak), "", dtype=object), np.full(len(peak), "", dtype=object)
    for flag, value, limit, name in [("over capacity", peak, 100.0, "peak")] + tests:
        over = flag == "over capacity"
        hit = (flags == "") & ((value > limit) if over else (value >= limit))
        flags[hit] = flag
        why[hit] = f"{name} {'>' if over else '≥'} {limit:g} %"
    return pd.DataFrame(
        {
            "element": [display_name(m) for m in nat.MUSCLES],
            "peak_pct": peak,
            "peak_frame": peak_frame,
            "median_pct": median,
            "level90_pct": level,
            "flag": flags.astype(str),
            "why": why.astype(str),
        }
    )


#: The rules whose smallest value is critical (the others: the largest).
LOWEST_RULES = ("margin",)


def critical_frame(extremes: dict, rule: str = "gh") -> tuple[int, str]:
    """The frame to picture and the rule that chose it (a key of CRITICAL_RULES): ``rule``, or the largest
    shoulder moment when the result table lacks the rule's columns. ``extremes``: by rule, the extreme of its
    ``critical_series`` over the result and its frame (``report.result.summarise``)."""
    if rule not in CRITICAL_RULES:
        raise InputError(f"{rule!r}: expected one of {', '.join(CRITICAL_RULES)}", field="critical")
    if rule not in extremes:
        rule = "moment"
    return extremes[rule].frame, rule


def critical_series(part: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Of a part of a result table (its columns by name), the series each rule of CRITICAL_RULES whose columns it
    has picks its frame by: the GH force, the shoulder moment's magnitude, each frame's most loaded element, the
    stability margin."""
    series = {}
    for rule, columns in _CRITICAL_COLUMNS.items():
        if set(columns) <= part.keys():
            values = np.column_stack([part[c] for c in columns])
            series[rule] = np.linalg.norm(values, axis=1) if rule == "moment" else values.max(axis=1)
    return series


def check_frame(frame: int, count: int) -> int:
    """A frame index of a task of ``count`` frames (negative counts from the end); else InputError."""
    if not -count <= frame < count:
        raise InputError(f"frame {frame}: expected an index from 0 to {count - 1}", field="frame")
    return frame % count


def check_result_columns(columns, source: str) -> None:
    """The columns of a result table fit for a report: time_s and the shoulder moments."""
    missing = [c for c in ["time_s", *MOMENT_COLUMNS] if c not in columns]
    if missing:
        raise InputError(
            f"missing column(s) {', '.join(missing)}: expected a result table of shoulder-fmu analyze", source=source
        )


def check_result_part(part: pd.DataFrame, source: str, first_row: int = 0) -> dict[str, np.ndarray]:
    """The numeric columns of a part of a result table by name, once checked: finite numbers in every column
    (``first_row``: the part's first row in the whole table, which errors name), and no text but the side."""
    numeric = part.select_dtypes(include=[np.number])
    values = numeric.to_numpy(dtype=float)
    bad = np.argwhere(~np.isfinite(values))
    if len(bad):
        row, col = bad[0]
        raise InputError(
            "NaN or infinite value: expected a number",
            source=f"{source} row {first_row + row}",
            field=numeric.columns[col],
        )
    text = [c for c in part.columns if c not in numeric.columns and c != "side"]
    if text:
        raise InputError("non-numeric column: expected numbers", source=source, field=text[0])
    return dict(zip(numeric.columns, values.T))
