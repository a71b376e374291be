"""What every reader shares: the result type, text decoding that refuses binary files, number parsing that
names the file, line and field, unit factors, and building a validated task from rows."""

from __future__ import annotations

import dataclasses
import math
import pathlib
import re
from collections.abc import Iterable

import numpy as np
import pandas as pd

from shoulder_fmu.errors import InputError
from shoulder_fmu.subject import Subject
from shoulder_fmu.task import INPUT_COLUMNS, SIDE_COLUMN, TIME_COLUMN, validate_task

#: Control characters no text format has inside a line (tab, vertical tab and form feed are whitespace; line
#: breaks, including the separators str.splitlines honours, end lines).
_CONTROL = re.compile("[\x00-\x08\x0e-\x1b\x1f\x7f]")
# Exact unit definitions (NIST SP 811): inch, pound (mass), pound-force.
INCH_M = 0.0254
POUND_KG = 0.45359237
POUND_FORCE_N = 4.4482216152605


@dataclasses.dataclass
class TaskFile:
    """What a reader found in a file: the task table (SPEC 5.1 columns), the subject when the file names one,
    the assumptions the conversion made (one sentence each), and any further tables the file carries (e.g. a
    3DSSPP export's shoulder analysis, a marker trial's joint centres).

    A file that holds several tasks, each with its own subject (a 3DSSPP batch with several ANT records), has
    them in ``tasks`` (each named by ``name``); ``task`` then holds all their rows and ``subject`` is None."""

    task: pd.DataFrame
    subject: Subject | None = None
    notes: list[str] = dataclasses.field(default_factory=list)
    tables: dict[str, pd.DataFrame] = dataclasses.field(default_factory=dict)
    tasks: list[TaskFile] = dataclasses.field(default_factory=list)
    name: str = ""


@dataclasses.dataclass
class TaskParts:
    """A task read a part at a time (``formats.open_task``, docs/streaming.md): iterate for the parts, task tables
    of consecutive frames to validate with ``task.validate_chunks``; ``frames`` counts the frames (of a CSV file,
    its lines); ``header_lines``: the lines before a text table's first row, for error lines; the subject, the
    notes and the several tasks of a file as in TaskFile; ``in_parts``: read from the file a part at a time (else
    read whole, then given in parts)."""

    parts: Iterable[pd.DataFrame]
    frames: int
    header_lines: int | None = None
    subject: Subject | None = None
    notes: list[str] = dataclasses.field(default_factory=list)
    in_parts: bool = True
    tasks: list[TaskFile] = dataclasses.field(default_factory=list)

    def __iter__(self):
        return iter(self.parts)

    @classmethod
    def of(cls, read: TaskFile) -> TaskParts:
        """The parts of a task read whole (PART_ROWS rows each)."""
        from shoulder_fmu.task import PART_ROWS

        task = read.task
        parts = (task.iloc[i : i + PART_ROWS] for i in range(0, len(task), PART_ROWS))
        return cls(parts, len(task), None, read.subject, read.notes, in_parts=False, tasks=read.tasks)


def read_text(path: str | pathlib.Path, what: str) -> str:
    """The file's text. Missing, empty and binary files (NUL or other control bytes) are InputErrors that say
    ``what`` was expected."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise InputError("file not found", source=str(path))
    raw = path.read_bytes()
    if not raw.strip():
        raise InputError(f"the file is empty: expected {what}", source=str(path))
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")  # Windows tools write 8-bit text; control bytes are caught below
    bad = _CONTROL.search(text)
    if bad is not None:
        raise InputError(
            f"byte 0x{ord(bad.group()):02x} found: this is not a text file, expected {what}",
            source=str(path),
            line=len(text[: bad.start() + 1].splitlines()),
        )
    return text


def parse_number(token: str, source: str, line: int | None, field: str) -> float:
    """A finite float from a token, or an InputError naming where and what."""
    try:
        value = float(token)
    except ValueError:
        raise InputError(f"{token!r} is not a number", source=source, line=line, field=field) from None
    if not math.isfinite(value):
        raise InputError(f"{token!r} is not a finite number", source=source, line=line, field=field)
    return value


def checked_subject(subject: Subject, source: str, line: int | None, field: str) -> Subject:
    """``subject`` once the native core accepts it (its range check), else an InputError pointing at the file."""
    from shoulder_fmu.model import check_options

    try:
        check_options(subject)
    except InputError as exc:
        raise InputError(str(exc).removeprefix("field subject: "), source=source, line=line, field=field) from None
    return subject


def task_from_rows(rows: list[dict], source: str, side: str | None = None) -> pd.DataFrame:
    """A validated task table from per-frame dicts of task columns (missing columns are 0; time_s defaults to
    the row number in seconds)."""
    if not rows:
        raise InputError("no frames found: expected at least one posture", source=source)
    return validate_task(task_columns(pd.DataFrame(rows), side), source=source)


def task_columns(table: pd.DataFrame, side: str | None = None) -> pd.DataFrame:
    """The task table (not validated) of a table of task columns: missing columns 0, time_s by default the row
    number in seconds, the ``side`` column when given."""
    table = table.copy()
    if TIME_COLUMN not in table:
        table[TIME_COLUMN] = np.arange(len(table), dtype=float)
    for column in INPUT_COLUMNS:
        if column not in table:
            table[column] = 0.0
    if side:
        table[SIDE_COLUMN] = side
    return table[[TIME_COLUMN] + INPUT_COLUMNS + ([SIDE_COLUMN] if side else [])]
