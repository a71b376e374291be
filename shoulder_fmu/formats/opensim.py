"""OpenSim storage files (``.mot``, ``.sto``): a header ending in ``endheader`` (with ``inDegrees``, ``nRows``,
``nColumns``), a row of column names starting with ``time``, then the rows. Tab-separated as OpenSim writes them;
comma- and space-separated files (as some tools write) are read too.

Tasks and result tables are written (``shoulder_fmu.writers``) with their own column names (units in the names)
and ``time`` for ``time_s``, so OpenSim's plotter shows e.g. ``muscle_middle_deltoid_N`` over time; reading gives
the table back.
"""

from __future__ import annotations

import itertools
import pathlib
import warnings
from collections.abc import Iterable, Iterator

import numpy as np
import pandas as pd

from shoulder_fmu.errors import InputError, InputWarning
from shoulder_fmu.formats.common import TaskFile, TaskParts, parse_number, read_text, task_columns, task_from_rows
from shoulder_fmu.task import INPUT_COLUMNS, REQUIRED_COLUMNS, TIME_COLUMN, check_unique_columns


def _split(line: str) -> list[str]:
    if "\t" in line:
        return [f.strip() for f in line.split("\t")]
    if "," in line:
        return [f.strip() for f in line.split(",")]
    return line.split()


def _head(lines: Iterable[str], source: str) -> tuple[dict, int, list[str]]:
    """The header's key=value pairs, the line number of the column names and the names, from the file's lines
    (read up to the names)."""
    header, end = {}, None
    for number, line in enumerate(lines, 1):
        if end is None:
            if _split(line)[:1] == ["endheader"]:
                end = number
                continue
            key, sep, value = _split(line)[0].partition("=") if _split(line) else ("", "", "")
            if sep:
                header[key.strip()] = value.strip()
        elif line.strip():
            names = _split(line)
            names = [n for n in names if n] if "," in line else names
            if not names or names[0].lower() != "time":
                raise InputError(
                    f"the first column is {names[0] if names else ''!r}: expected 'time'",
                    source=source,
                    line=number,
                    field="time",
                )
            check_unique_columns(names, source, number)
            if header.get("nColumns", "").isdigit() and int(header["nColumns"]) != len(names):
                raise InputError(
                    f"the header says nColumns={header['nColumns']} but line {number} names {len(names)} columns",
                    source=source,
                    line=number,
                    field="nColumns",
                )
            return header, number, names
    if end is None:
        raise InputError("no 'endheader' line: expected an OpenSim .mot/.sto header", source=source)
    raise InputError("no column names after 'endheader'", source=source, line=end)


def read_storage(path: str | pathlib.Path) -> tuple[pd.DataFrame, dict, list[str]]:
    """The table (``time`` renamed ``time_s``), the header's key=value pairs and notes (a row count that
    differs from the header's) of a .mot/.sto file."""
    source = str(path)
    lines = read_text(path, "an OpenSim .mot/.sto file").splitlines()
    header, names_line, names = _head(lines, source)
    rows = [(n, _split(line)) for n, line in enumerate(lines[names_line:], names_line + 1) if line.strip()]
    width = len(names)
    data = np.empty((len(rows), width))
    for r, (n, fields) in enumerate(rows):
        fields = fields[:width] if all(f == "" for f in fields[width:]) else fields
        if len(fields) != width:
            raise InputError(f"{len(fields)} values, expected {width} (one per column)", source=source, line=n)
        data[r] = [parse_number(f, source, n, names[k]) for k, f in enumerate(fields)]
    table = pd.DataFrame(data, columns=[TIME_COLUMN] + names[1:])
    return table, header, _rows_note(header, len(rows))


def _rows_note(header: dict, rows: int) -> list[str]:
    if header.get("nRows", "").isdigit() and int(header["nRows"]) != rows:
        return [f"the header says nRows={header['nRows']} but the file has {rows} rows: all {rows} read"]
    return []


def read_storage_parts(
    path: str | pathlib.Path, rows: int | None = None
) -> tuple[dict, int, Iterator[pd.DataFrame], int]:
    """``read_storage`` a part of ``rows`` (default task.PART_ROWS) rows at a time: the header's key=value pairs,
    the line number of the column names, the parts (``time_s`` and the file's columns) and the number of lines
    after the names. The rows are parsed by pandas' C parser; a file it cannot parse so (a field that is not a
    finite number, empty trailing fields, ...) is read whole by ``read_storage``, whose errors name the line and
    the field, and given on from where the parts stopped. A row count that differs from the header's is an
    InputWarning at the end."""
    from shoulder_fmu.task import PART_ROWS

    source, rows = str(path), rows or PART_ROWS
    try:
        with open(path, encoding="utf-8-sig", errors="replace") as f:
            header, names_line, names = _head(f, source)
    except (InputError, OSError):  # read whole, the error names the problem (not a text file, no header, ...)
        read_storage(path)
        raise
    with open(path, "rb") as f:
        lines = sum(block.count(b"\n") for block in iter(lambda: f.read(1 << 24), b""))
    return header, names_line, _storage_parts(path, header, names_line, names, rows), max(lines - names_line, 0)


def _storage_parts(path, header: dict, names_line: int, names: list[str], rows: int) -> Iterator[pd.DataFrame]:
    with open(path, encoding="utf-8-sig", errors="replace") as f:
        line = next(itertools.islice(f, names_line - 1, None))
    sep = "\t" if "\t" in line else "," if "," in line else r"\s+"
    columns, done = [TIME_COLUMN] + names[1:], 0
    try:
        for part in pd.read_csv(
            path,
            sep=sep,
            skiprows=names_line,
            header=None,
            names=columns,
            dtype=float,
            chunksize=rows,
            skipinitialspace=True,
            encoding="latin-1",
        ):
            if not np.isfinite(part.to_numpy()).all():
                break
            done += len(part)
            yield part
        else:
            notes = _rows_note(header, done)
            done = None
    except (ValueError, pd.errors.ParserError):
        pass
    if done is not None:  # what pandas could not parse: the whole read names the error, or reads it
        table, _, notes = read_storage(path)
        for start in range(done, len(table), rows):
            yield table.iloc[start : start + rows]
    for note in notes:
        warnings.warn(f"{path}: {note}", InputWarning, stacklevel=1)


def read_mot_task(path: str | pathlib.Path, side: str | None = None, mapping=None) -> TaskFile:
    """A task from a .mot/.sto file whose columns are task inputs (``shoulder_elevation_deg``, or the FMU name
    ``shoulder_elevation`` in degrees when ``inDegrees=yes``, radians otherwise), or any coordinates through a
    joint mapping (shoulder_fmu.formats.mapping)."""
    table, header, notes = read_storage(path)
    if mapping is not None:
        read = mapping.apply(table, source=str(path), side=side)
        read.notes[:0] = notes
        return read
    rows = _task_inputs(table, header, str(path)).to_dict("records")
    return TaskFile(task_from_rows(rows, str(path), side), notes=notes)


def open_mot_task(path: str | pathlib.Path, side: str | None = None, mapping=None) -> TaskParts:
    """``read_mot_task`` a part at a time (docs/streaming.md)."""
    header, names_line, parts, frames = read_storage_parts(path)
    if mapping is not None:
        tasks = (mapping.task_table(part, str(path), side) for part in parts)
        return TaskParts(tasks, frames, names_line, notes=[mapping.note])
    tasks = (task_columns(_task_inputs(part, header, str(path)), side) for part in parts)
    return TaskParts(tasks, frames, names_line)


def _task_inputs(table: pd.DataFrame, header: dict, source: str) -> pd.DataFrame:
    """The task input columns of a storage table: task names, or FMU names in degrees (radians when the header
    says ``inDegrees=no``)."""
    radians = header.get("inDegrees", "yes").lower() == "no"
    rows = {TIME_COLUMN: table[TIME_COLUMN]}
    for column in INPUT_COLUMNS:
        bare = column.rsplit("_", 1)[0]
        if column in table:
            rows[column] = table[column]
        elif bare in table:
            rows[column] = np.degrees(table[bare]) if radians and column.endswith("_deg") else table[bare]
    if not all(c in rows for c in REQUIRED_COLUMNS):
        raise InputError(
            "the columns are not task inputs (expected e.g. shoulder_plane_of_elevation_deg and "
            "shoulder_elevation_deg): map the file's coordinates with a joint mapping (--mapping)",
            source=source,
        )
    return pd.DataFrame(rows)
