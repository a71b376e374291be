"""The task table (SPEC 5.1): one row per frame, posture angles in degrees and the hand load in the global
frame, unit suffix in every column name. Reading, validation and conversion to the core's SI inputs."""

from __future__ import annotations

import csv
import difflib
import itertools
import pathlib
import re
import warnings
from collections.abc import Iterable, Iterator

import numpy as np
import pandas as pd

from shoulder_fmu import _native as nat
from shoulder_fmu.errors import InputError, InputWarning

#: The task's input columns in core order, e.g. 'shoulder_elevation_deg', 'hand_force_z_N'.
INPUT_COLUMNS = [row["column"] for row in nat.INPUTS]
REQUIRED_COLUMNS = ("shoulder_plane_of_elevation_deg", "shoulder_elevation_deg")
TIME_COLUMN = "time_s"
SIDE_COLUMN = "side"
#: Rows of a task table read at a time when it is read in parts (docs/streaming.md).
PART_ROWS = 16_384
#: Optional measured girdle angles, all five or none (SPEC 5.1): thorax-relative, ISB, the result table's names.
GIRDLE_COLUMNS = tuple(f"{name}_deg" for name in nat.GIRDLE_ANGLES)
#: Every column a task table may have, in the order a validated task has them.
TASK_COLUMNS = (TIME_COLUMN, *INPUT_COLUMNS, *GIRDLE_COLUMNS, SIDE_COLUMN)
IGNORE_EXTRA_HINT = "to leave other columns out on purpose: --ignore-extra-columns"
TRUNK_COLUMNS = ("trunk_flexion_deg", "trunk_lateral_bend_deg", "trunk_axial_rotation_deg")
#: The trunk postures, about the body's own axes, beyond which a warning says the model's validity is doubtful
#: (ESTIMATE, docs/conventions.md): flexion range and largest lateral bend, degrees.
TRUSTED_TRUNK_FLEXION_DEG, TRUSTED_TRUNK_BEND_DEG = (-30.0, 90.0), 45.0
#: Units a column name may end in: those of the core's tables, time's, and others people write instead.
_UNITS = {suffix.removeprefix("_") for suffix in nat.UNIT_SUFFIXES} | {
    "s",
    "rad",
    "lb",
    "lbf",
    "kgf",
    "in",
    "ft",
    "cm",
    "mm",
    "ms",
}
_UNIT_SUFFIX = re.compile(f"_({'|'.join(sorted(_UNITS))})$")


def _stem(column: str) -> str:
    return _UNIT_SUFFIX.sub("", column)


def nearest_column(name: str, columns=TASK_COLUMNS) -> str | None:
    """The valid column a misspelt ``name`` most likely means: the same name in other case, the same name with
    another unit suffix, else the closest spelling (difflib), else None."""
    lower = {c.lower(): c for c in columns}
    stems = {_stem(c).lower(): c for c in columns}
    if name.lower() in lower:
        return lower[name.lower()]
    if _stem(name).lower() in stems:
        return stems[_stem(name).lower()]
    close = difflib.get_close_matches(name.lower(), list(lower), n=1, cutoff=0.75)
    return lower[close[0]] if close else None


def unknown_column_message(name: str, columns=TASK_COLUMNS, expected: str | None = None) -> str:
    """'unknown column: did you mean ...?' for a column that is not one of ``columns``; without a close name,
    what is ``expected`` (default: the list of ``columns``)."""
    guess = nearest_column(name, columns)
    if guess is None:
        return f"unknown column: expected {expected or 'one of ' + ', '.join(columns)}"
    why = (
        " (names are case-sensitive)"
        if guess.lower() == name.lower()
        else " (units are part of the name and fixed: deg, N, N m, s)"
        if _stem(guess).lower() == _stem(name).lower()
        else ""
    )
    return f"unknown column: did you mean {guess!r}?{why}"


def duplicate_columns(names) -> tuple[str, int, int] | None:
    """(name, first position, second position), 1-based, of the first column name given twice, else None."""
    seen: dict[str, int] = {}
    for k, name in enumerate(names):
        if name in seen:
            return name, seen[name] + 1, k + 1
        seen[name] = k
    return None


def check_unique_columns(names, source: str, line: int | None = None) -> None:
    """InputError naming a column that a table gives twice (pandas would rename or silently keep one)."""
    twice = duplicate_columns(names)
    if twice:
        name, first, second = twice
        raise InputError(
            f"the column is given twice (columns {first} and {second}): expected each column once",
            source=source,
            line=line,
            field=name,
        )


def _csv_header(path: pathlib.Path) -> tuple[list[str], int]:
    """The column names of a CSV task and their line number: the first line that is not empty or a comment."""
    with path.open(encoding="utf-8-sig", errors="replace", newline="") as f:
        for number, line in enumerate(f, 1):
            text = line.split("#", 1)[0]
            if text.strip():
                return [n.strip() for n in next(csv.reader([text]))], number
    return [], 1


def read_task(path: str | pathlib.Path, ignore_extra_columns: bool = False) -> pd.DataFrame:
    """Read a task table from CSV or Parquet and validate it (other formats: ``shoulder_fmu.formats``).
    ``ignore_extra_columns``: leave columns that are not task columns out (with a warning) instead of refusing."""
    parts, _, header_lines = read_task_parts(path)
    validated = list(validate_chunks(parts, str(path), header_lines, ignore_extra_columns))
    return validated[0] if len(validated) == 1 else pd.concat(validated, ignore_index=True)


def read_task_parts(
    path: str | pathlib.Path, rows: int | None = None
) -> tuple[Iterator[pd.DataFrame], int, int | None]:
    """A CSV or Parquet task table ``rows`` (default PART_ROWS) rows at a time (docs/streaming.md): the parts (not
    validated yet: ``validate_chunks``), the number of rows (of a CSV file, the lines after the header) and the
    line number of the header (for error lines; None for Parquet)."""
    path, rows = pathlib.Path(path), rows or PART_ROWS
    if not path.exists():
        raise InputError("file not found", source=str(path))
    if path.stat().st_size == 0:
        raise InputError("the file is empty: expected a task table with a header row", source=str(path))
    if path.suffix.lower() == ".parquet":
        import pyarrow.parquet as pq

        try:
            table = pq.ParquetFile(path)
        except (ValueError, OSError) as exc:
            raise _unreadable(path, exc) from None
        check_unique_columns(table.schema_arrow.names, str(path))
        return _parquet_parts(path, table, rows), table.metadata.num_rows, None
    names, header_line = _csv_header(path)
    check_unique_columns(names, str(path), header_line)
    with path.open("rb") as f:
        lines = sum(block.count(b"\n") for block in iter(lambda: f.read(1 << 24), b""))
    return _csv_parts(path, rows), max(lines - header_line, 0), header_line


def _unreadable(path: pathlib.Path, exc: Exception) -> InputError:
    return InputError(
        f"cannot be read as a task table ({exc.__class__.__name__}: {str(exc).splitlines()[0]})", source=str(path)
    )


def _parquet_parts(path: pathlib.Path, table, rows: int) -> Iterator[pd.DataFrame]:
    import pyarrow as pa

    try:
        for batch in table.iter_batches(batch_size=rows):
            yield pa.Table.from_batches([batch], schema=table.schema_arrow).to_pandas()  # pandas metadata applied
    except (ValueError, OSError) as exc:
        raise _unreadable(path, exc) from None


def _csv_parts(path: pathlib.Path, rows: int) -> Iterator[pd.DataFrame]:
    """Numbers parsed as float64 by pandas' C parser; from the first part with a field that is not a finite
    number on, the text of every field (as strings, for ``validate_task`` to name the field as it is written)."""
    text = dict(comment="#", skipinitialspace=True, keep_default_na=False)
    try:
        names = pd.read_csv(path, nrows=0, **text).columns
        numeric = {name: float for name in names if name.strip() in TASK_COLUMNS and name.strip() != SIDE_COLUMN}
        fast = pd.read_csv(path, dtype=numeric, chunksize=rows, **text)
        done = 0
        while True:
            try:
                part = next(fast)
            except StopIteration:
                return
            except ValueError:
                break
            if not np.isfinite(part[list(numeric)].to_numpy()).all():
                break
            done += 1
            yield part
        yield from itertools.islice(pd.read_csv(path, dtype=str, chunksize=rows, **text), done, None)
    except (UnicodeDecodeError, pd.errors.ParserError, ValueError, OSError) as exc:
        raise _unreadable(path, exc) from None


def validate_task(
    table: pd.DataFrame,
    source: str = "task",
    header_lines: int | None = None,
    first_row: int = 0,
    ignore_extra_columns: bool = False,
) -> pd.DataFrame:
    """Check a task table and return it with numeric columns, the optional ones filled with 0 (the girdle
    columns only when given, all five).

    Errors name the column and the row (the file line when ``header_lines``, the lines up to and including the
    header, is given) and say what was expected; ``first_row``: the table's first row in the whole task, when it
    is a part of one (``validate_chunks``). A column given twice or one that is not a task column (TASK_COLUMNS)
    is an error naming it and the column it probably means; with ``ignore_extra_columns`` unknown columns are
    left out with an InputWarning. Angles that look like radians give an InputWarning.
    """
    if len(table) == 0:
        raise InputError("the task has no rows: expected at least one frame", source=source)
    table = table.rename(columns=lambda c: str(c).strip())
    check_unique_columns(list(table.columns), source, header_lines)
    unknown = [c for c in table.columns if c not in TASK_COLUMNS]
    if unknown and not ignore_extra_columns:
        raise InputError(
            f"{unknown_column_message(unknown[0])} ({IGNORE_EXTRA_HINT})",
            source=source,
            line=header_lines,
            field=unknown[0],
        )
    if unknown:
        # stacklevel 1: where a warning is issued is its kind (validate_chunks keeps one of each kind)
        warnings.warn(
            f"{source}: column(s) {', '.join(unknown)} are not task columns: left out", InputWarning, stacklevel=1
        )
    missing = [c for c in REQUIRED_COLUMNS if c not in table.columns]
    if missing:
        raise InputError(
            f"missing column(s) {', '.join(missing)}: a task needs at least the humerothoracic plane of "
            f"elevation and elevation (columns: {', '.join(INPUT_COLUMNS)})",
            source=source,
        )
    girdle = [c for c in GIRDLE_COLUMNS if c in table.columns]
    if girdle and len(girdle) < len(GIRDLE_COLUMNS):
        absent = [c for c in GIRDLE_COLUMNS if c not in girdle]
        raise InputError(
            f"measured girdle angles are given all five or none: {', '.join(absent)} missing",
            source=source,
            field=girdle[0],
        )
    if TIME_COLUMN not in table.columns and len(table) > 1:
        raise InputError(f"a task with {len(table)} rows needs a {TIME_COLUMN} column", source=source)

    def where(row: int) -> dict:
        return _location(source, header_lines, first_row + row)

    columns = {}  # the table is built once at the end (column by column insertion is slow in pandas)
    for column in [TIME_COLUMN, *INPUT_COLUMNS, *girdle]:
        if column not in table.columns:
            columns[column] = np.zeros(len(table))
            continue
        raw = table[column].reset_index(drop=True)
        values = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=float, na_value=np.nan)
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            row = int(bad[0])
            text = str(raw.iloc[row]).strip()
            what = "is empty" if text in ("", "nan", "NaN", "None") else f"{text!r} is not a finite number"
            extra = f" ({len(bad)} bad rows in all)" if len(bad) > 1 else ""
            raise InputError(f"{what}{extra}", field=column, **where(row))
        columns[column] = values
    out = pd.DataFrame(columns)
    _check_ranges(out, where)
    _warn_if_radians(out, [c for c in table.columns if c.endswith("_deg")], source)
    _warn_if_trunk_doubtful(out, where)
    if len(out) > 1:
        dt = np.diff(out[TIME_COLUMN].to_numpy())
        if np.any(dt <= 0):
            row = int(np.flatnonzero(dt <= 0)[0]) + 1
            raise InputError("time must increase from row to row", field=TIME_COLUMN, **where(row))
    if SIDE_COLUMN in table.columns:
        sides = {str(s).strip().lower() for s in table[SIDE_COLUMN]}
        if not sides <= set(nat.SIDES):
            raise InputError(
                f"values {sorted(sides - set(nat.SIDES))}: expected {' or '.join(map(repr, nat.SIDES))}",
                source=source,
                field=SIDE_COLUMN,
            )
        if len(sides) > 1:
            raise InputError(
                "both sides in one task: analyse the right and the left arm as two tasks",
                source=source,
                field=SIDE_COLUMN,
            )
        out[SIDE_COLUMN] = sides.pop()
    return out


class ValidatedTask(pd.DataFrame):
    """A task table that ``validate_task`` returned, marked as such (``checked_task``): the functions that take a
    task table (``analyze``, ``geometry.compute``, ``render.frame_states``, the report) take it as it is, so that a
    task checked at the edge is not checked again on its way down. A table derived from it (a slice, a copy, a
    column added) is a plain DataFrame again, checked again where it goes; do not change one in place."""

    @property
    def _constructor(self):
        return pd.DataFrame


def checked_task(task: pd.DataFrame, source: str = "task") -> ValidatedTask:
    """``task`` validated (``validate_task``: errors name ``source``), or as it is when it is a ValidatedTask."""
    return task if isinstance(task, ValidatedTask) else ValidatedTask(validate_task(task, source=source))


def validate_chunks(
    chunks: Iterable[pd.DataFrame],
    source: str = "task",
    header_lines: int | None = None,
    ignore_extra_columns: bool = False,
) -> Iterator[pd.DataFrame]:
    """``validate_task`` for a task table that comes in consecutive parts (a long recording read a part at a
    time): each part validated as it comes, errors naming the row (or line) in the whole table, time increasing
    across parts too and one side throughout. Each kind of warning is given once, for the first part that has it.
    A ValidatedTask part is taken as it is (but for the checks across parts)."""
    first_row, last_time, side, warned = 0, None, None, set()
    for chunk in chunks:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            part = (
                chunk
                if isinstance(chunk, ValidatedTask)
                else validate_task(chunk, source, header_lines, first_row, ignore_extra_columns)
            )
        for w in caught:
            if (w.filename, w.lineno) not in warned:  # the call that warns: one kind of warning
                warned.add((w.filename, w.lineno))
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        row = _location(source, header_lines, first_row)
        if last_time is not None and part[TIME_COLUMN].iloc[0] <= last_time:
            raise InputError("time must increase from row to row", field=TIME_COLUMN, **row)
        if first_row and task_side(part) != side:
            raise InputError(
                "both sides in one task: analyse the right and the left arm as two tasks", field=SIDE_COLUMN, **row
            )
        first_row, last_time, side = first_row + len(part), part[TIME_COLUMN].iloc[-1], task_side(part)
        yield part
    if first_row == 0:
        raise InputError("the task has no rows: expected at least one frame", source=source)


def _location(source: str, header_lines: int | None, row: int) -> dict:
    """InputError location of a task row: the file line when known, else the row number."""
    if header_lines is None:
        return {"source": f"{source} row {row}"}
    return {"source": source, "line": row + header_lines + 1}


def _warn_if_radians(task: pd.DataFrame, given: list[str], source: str) -> None:
    """InputWarning when every angle given lies within +-pi though some are well away from 0: radians, likely."""
    if not given:
        return
    largest = task[given].abs().max()
    if 0.2 <= largest.max() <= np.pi + 1e-9:
        warnings.warn(
            f"{source}: every angle is within +-3.15 (the largest {largest.max():.3g} in {largest.idxmax()}):"
            " these look like radians, but task angles are in degrees",
            InputWarning,
            stacklevel=1,
        )


def _warn_if_trunk_doubtful(task: pd.DataFrame, where) -> None:
    """InputWarning naming the first frame whose trunk, about the body's own axes (the heading removed), is
    flexed, extended or bent beyond the trusted range; every orientation is computed, this one is not trusted."""
    from shoulder_fmu.kinematics import trunk_body_angles

    _, flexion, bend = np.degrees(trunk_body_angles(np.radians(task[list(TRUNK_COLUMNS)].to_numpy()))).T
    lo, hi = TRUSTED_TRUNK_FLEXION_DEG
    doubtful = np.flatnonzero((flexion < lo) | (flexion > hi) | (np.abs(bend) > TRUSTED_TRUNK_BEND_DEG))
    if len(doubtful):
        r = int(doubtful[0])
        place = where(r)
        at = place["source"] + (f", line {place['line']}" if "line" in place else "")
        flexed, bent = (round(float(v), 1) + 0.0 for v in (flexion[r], bend[r]))  # + 0.0: no '-0.0'
        warnings.warn(
            f"{at}: trunk flexion {flexed:.1f} deg, lateral bend {bent:.1f} deg about the body's "
            f"own axes ({len(doubtful)} of {len(task)} frames beyond flexion {lo:g} to {hi:g} deg or bend "
            f"+-{TRUSTED_TRUNK_BEND_DEG:g} deg): computed, but the model's shoulder rhythm comes from "
            "standing trials, so its results there are doubtful",
            InputWarning,
            stacklevel=1,
        )


def _check_ranges(table: pd.DataFrame, where) -> None:
    """The core's supported range of every input (SM_INPUT_TABLE; measured girdle angles within +-180 deg),
    checked here to name the file line."""
    ranges = [
        (
            row["column"],
            row["min"] * row["factor"],
            row["max"] * row["factor"],
            nat.QUANTITIES[row["quantity"]]["table_unit"],
        )
        for row in nat.INPUTS
    ]
    ranges += [(c, -180.0, 180.0, "deg") for c in GIRDLE_COLUMNS if c in table.columns]
    for column, lo, hi, unit in ranges:
        values = table[column].to_numpy()
        bad = np.flatnonzero((values < lo - 1e-9) | (values > hi + 1e-9))
        if len(bad):
            r = int(bad[0])
            raise InputError(
                f"{values[r]:g} {unit} is outside the supported range [{lo:g}, {hi:g}] {unit}", field=column, **where(r)
            )


def task_side(task: pd.DataFrame) -> str | None:
    """The side named in the task's ``side`` column, if any."""
    return str(task[SIDE_COLUMN].iloc[0]) if SIDE_COLUMN in task.columns else None


def posture_and_load(task: pd.DataFrame) -> np.ndarray:
    """(n, NIN) core inputs in SI units (rad, N, N m) from a validated task table."""
    factors = np.array([row["factor"] for row in nat.INPUTS])
    return task[INPUT_COLUMNS].to_numpy(dtype=float) / factors


def measured_girdle(task: pd.DataFrame) -> np.ndarray | None:
    """(n, 5) measured girdle angles in rad (GIRDLE_COLUMNS' order), or None when the task has none."""
    if not set(GIRDLE_COLUMNS) <= set(task.columns):
        return None
    return np.radians(task[list(GIRDLE_COLUMNS)].to_numpy(dtype=float))
