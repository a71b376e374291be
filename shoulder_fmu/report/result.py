"""A result table as the report reads it: in consecutive parts, as often as it needs (``ResultParts``: a Parquet or
CSV file a part at a time, or a table in memory as one part), and everything the report takes from it in a few
passes that hold a part at a time (``summarise``, docs/streaming.md): the checks, each muscle's peak and time levels,
the critical frames, the findings' extremes, the charts' envelopes and the drawn frame's row, with the task's
times and axis values read beside it (``task_table.TaskTable``).

    >>> task = TaskTable.of_table(task)
    >>> stats = summarise(ResultParts.of_table(result), task, task.survey.axis())
"""

from __future__ import annotations

import dataclasses
import pathlib
from collections.abc import Callable, Iterable, Iterator

import numpy as np
import pandas as pd

from shoulder_fmu import task
from shoulder_fmu.errors import InputError
from shoulder_fmu.render import GH_FORCE_COLUMNS
from shoulder_fmu.report import charts
from shoulder_fmu.report.summary import (
    ACTIVATION_COLUMNS,
    LOWEST_RULES,
    MEDIAN_LEVEL,
    PEAK_LEVEL,
    TaskAxis,
    TimeLevels,
    check_frame,
    check_result_columns,
    check_result_part,
    critical_frame,
    critical_series,
    time_weights,
)
from shoulder_fmu.report.task_table import TaskTable
from shoulder_fmu.task import TIME_COLUMN

#: What reading a table that is not one raises.
_UNREADABLE = (UnicodeDecodeError, pd.errors.ParserError, ValueError, OSError)


def _unreadable(exc: Exception, source: str) -> InputError:
    return InputError(
        f"cannot be read as a table ({exc.__class__.__name__}: {str(exc).splitlines()[0]})", source=source
    )


@dataclasses.dataclass(frozen=True)
class ResultParts:
    """A result table read in consecutive parts: ``read(columns)`` gives the parts (tables of those columns, in
    order) anew each time; ``columns`` those of the report's columns it has; ``source`` names it in errors."""

    columns: list[str]
    read: Callable[[list[str]], Iterable[pd.DataFrame]]
    source: str = "results"

    @classmethod
    def of_table(cls, table: pd.DataFrame, source: str = "results") -> ResultParts:
        """A result table in memory, as one part."""
        return cls(list(table.columns), lambda columns: [table[columns]], source)

    def parts(self, columns: list[str] | None = None) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
        """(first row, the part's columns by name) of the ``columns`` (default all), in order, each part checked
        (``summary.check_result_part``)."""
        first = 0
        try:
            for part in self.read(self.columns if columns is None else columns):
                yield first, check_result_part(part, self.source, first)
                first += len(part)
        except InputError:
            raise
        except _UNREADABLE as exc:
            raise _unreadable(exc, self.source) from None


def open_result(path: pathlib.Path, columns: list[str]) -> ResultParts | None:
    """The table in ``path`` read a part at a time (its ``columns`` it has) if it is a result table (CSV or
    Parquet with the shoulder moment columns), else None."""
    import pyarrow.parquet as pq

    suffix = path.suffix.lower()
    if suffix not in (".csv", ".parquet") or not path.is_file() or path.stat().st_size == 0:
        return None
    source = str(path)
    try:
        names = pq.read_schema(path).names if suffix == ".parquet" else list(pd.read_csv(path, nrows=0).columns)
    except _UNREADABLE as exc:
        raise _unreadable(exc, source) from None
    if "shoulder_moment_x_Nm" not in names:
        return None
    wanted = [c for c in names if c in set(columns)]

    def read(columns: list[str]) -> Iterator[pd.DataFrame]:
        if suffix == ".csv":
            with pd.read_csv(path, usecols=columns, chunksize=task.PART_ROWS) as parts:
                yield from parts
            return
        with pq.ParquetFile(path, pre_buffer=False) as file:  # pre-buffering held 2.4 times the memory
            for batch in file.iter_batches(batch_size=task.PART_ROWS, columns=columns, use_threads=False):
                yield batch.to_pandas()

    return ResultParts(wanted, read, source)


@dataclasses.dataclass(frozen=True)
class Extreme:
    """A series' largest (or smallest) value and the first frame it occurs at."""

    value: float
    frame: int


@dataclasses.dataclass(frozen=True)
class ResultStats:
    """What a report takes from a result table (``summarise``).

    ``rows``; ``columns`` the report's columns it has; ``extremes`` by rule of ``summary.CRITICAL_RULES`` (those
    whose columns it has): the largest value of each rule's series (the margin's smallest) and where;
    ``critical`` (frame, rule) the critical frame; ``shown`` the frame pictured and ``shown_row`` its row;
    ``peak_pct``, ``peak_frame`` (38,) each element's highest % of capacity and its first frame; ``time_levels``
    (38, 2) the median and 90 % level of each element's time distribution, % (None unless the frames are a motion
    in time); ``beyond_capacity`` (frames, the first) beyond the worker's capacity (None without the column);
    ``largest_gh_force_N`` the largest GH force vector's magnitude (0 without it); ``margin_high`` the largest
    margin; ``lines`` each chart series' envelope (x, y) by its columns (``charts.SERIES``)."""

    rows: int
    columns: frozenset[str]
    extremes: dict[str, Extreme]
    critical: tuple[int, str]
    shown: int
    shown_row: pd.Series
    peak_pct: np.ndarray | None
    peak_frame: np.ndarray | None
    time_levels: np.ndarray | None
    beyond_capacity: tuple[int, int | None] | None
    largest_gh_force_N: float
    margin_high: float | None
    lines: dict[tuple[str, ...], tuple[np.ndarray, np.ndarray]]


def _weighted(parts: Iterator[tuple[int, dict[str, np.ndarray]]], weighted: bool):
    """(first row, part, each frame's time weight or None): a part is given on once the next one's first time is
    known (its last frame's weight depends on it)."""
    if not weighted:
        yield from ((first, part, None) for first, part in parts)
        return
    before = held = None
    for first, part in parts:
        if held is not None:
            time = held[1]["time_s"]
            yield *held, time_weights(time, before, float(part["time_s"][0]))
            before = float(time[-1])
        held = (first, part)
    if held is not None:
        yield *held, time_weights(held[1]["time_s"], before, None)


class _Rows:
    """Consecutive arrays (a task's column, a part at a time) taken a given number of values at a time: the task's
    values beside the rows of a result read in other parts."""

    def __init__(self, arrays: Iterator[np.ndarray]):
        self._arrays, self._held = arrays, np.empty(0)

    def take(self, count: int) -> np.ndarray:
        """The next ``count`` values (fewer where the arrays end)."""
        pieces = [self._held]
        while sum(map(len, pieces)) < count and (values := next(self._arrays, None)) is not None:
            pieces.append(values)
        joined = np.concatenate(pieces) if len(pieces) > 1 else pieces[0]
        self._held = joined[count:]
        return joined[:count]


def _pct(part: dict[str, np.ndarray]) -> np.ndarray:
    return 100.0 * np.column_stack([part[c] for c in ACTIVATION_COLUMNS])


def summarise(
    result: ResultParts, task: TaskTable, axis: TaskAxis, critical: str = "gh", frame: int | None = None
) -> ResultStats:
    """The report's numbers of ``result``, the result table of ``task`` whose axis is ``axis``
    (``summary.TaskSurvey``), with the critical frame by the rule ``critical`` and the frame ``frame`` pictured
    (default the critical one). Two passes over the parts (checks and extremes, with the task's times;
    then the envelopes, with the task's axis values, and the pictured row), four when the time levels are needed
    (``summary.TimeLevels``)."""
    source, columns = result.source, set(result.columns)
    check_result_columns(columns, source)
    muscles = set(ACTIVATION_COLUMNS) <= columns
    levels = (
        TimeLevels(len(ACTIVATION_COLUMNS), (MEDIAN_LEVEL, PEAK_LEVEL)) if muscles and axis.kind == "time" else None
    )

    rows, same_times, best = 0, True, {}
    peak = peak_frame = None
    beyond, first_beyond = 0, None
    largest_gh, margin_high = 0.0, -np.inf
    task_time = _Rows(part[TIME_COLUMN].to_numpy(dtype=float) for _, part in task.parts([TIME_COLUMN]))
    for first, part, weights in _weighted(result.parts(), levels is not None):
        time = part["time_s"]
        rows = first + len(time)
        expected = task_time.take(len(time))
        same_times = same_times and len(expected) == len(time) and np.allclose(time, expected)
        for rule, values in critical_series(part).items():
            k = int(np.argmin(values) if rule in LOWEST_RULES else np.argmax(values))
            value, known = float(values[k]), best.get(rule)
            if known is None or (value < known.value if rule in LOWEST_RULES else value > known.value):
                best[rule] = Extreme(value, first + k)
        if muscles:
            pct = _pct(part)
            high, where = pct.max(axis=0), first + np.argmax(pct, axis=0)
            if peak is None:
                peak, peak_frame = high, where
            else:
                later = high > peak
                peak, peak_frame = np.where(later, high, peak), np.where(later, where, peak_frame)
            if levels is not None:
                levels.add(pct, weights)
        if "capacity_exceeded" in columns:
            over = np.flatnonzero(part["capacity_exceeded"] > 0.5)
            if first_beyond is None and len(over):
                first_beyond = first + int(over[0])
            beyond += len(over)
        if set(GH_FORCE_COLUMNS) <= columns:
            gh = np.linalg.norm(np.column_stack([part[c] for c in GH_FORCE_COLUMNS]), axis=1)
            largest_gh = max(largest_gh, float(gh.max()))
        if "gh_stability_margin" in columns:
            margin_high = max(margin_high, float(part["gh_stability_margin"].max()))
    if rows == 0:
        raise InputError("the result table has no rows: expected at least one frame", source=source)
    if rows != task.frames or not same_times:
        raise InputError(
            f"{rows} result rows for {task.frames} task frames, or different times: expected the result of this task",
            source=source,
        )
    if levels is not None:
        levels.next_pass()  # once the times are known to increase: every frame weighs something
    critical_at = critical_frame(best, critical)
    shown = critical_at[0] if frame is None else check_frame(frame, rows)

    lines = {key: charts.Envelope(rows) for key in charts.SERIES if set(key) <= columns}
    shown_row = None
    axis_values = _Rows(axis.of(part, first) for first, part in task.parts(axis.columns))
    for first, part, weights in _weighted(result.parts(), levels is not None):
        x = axis_values.take(len(part["time_s"]))
        for key, line in lines.items():
            line.add(x, charts.series(part, key))
        if first <= shown < first + len(x):
            shown_row = pd.Series({name: values[shown - first] for name, values in part.items()})
        if levels is not None:
            levels.add(_pct(part), weights)
    if levels is not None:
        levels.next_pass()
        while not levels.done:  # the time levels' further passes read only what they need
            for _, part, weights in _weighted(result.parts(["time_s", *ACTIVATION_COLUMNS]), True):
                levels.add(_pct(part), weights)
            levels.next_pass()
    import pyarrow

    pyarrow.default_memory_pool().release_unused()  # the pages the parts were read into (70 MB after 8 h)
    return ResultStats(
        rows=rows,
        columns=frozenset(columns),
        extremes=best,
        critical=critical_at,
        shown=shown,
        shown_row=shown_row,
        peak_pct=peak,
        peak_frame=peak_frame,
        time_levels=None if levels is None else levels.values(),
        beyond_capacity=(beyond, first_beyond) if "capacity_exceeded" in columns else None,
        largest_gh_force_N=largest_gh,
        margin_high=margin_high if "gh_stability_margin" in columns else None,
        lines={key: line.points() for key, line in lines.items()},
    )
