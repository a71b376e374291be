"""Table files written a part at a time (docs/streaming.md): a result or task table as Parquet (a row group per
part), CSV (appended) or OpenSim .sto/.mot (tab-separated, its ``nRows`` rewritten at the end), so that a long
recording's results are never in memory whole; and the one atomic writer of every other file (``write_atomically``:
reports, pictures, a batch's results and index).

    >>> with TableWriter("results.parquet") as out:
    ...     for part in analyze_chunks(parts, subject):
    ...         out.write(part)

The file is written as ``NAME.partial.EXT`` and renamed to ``NAME.EXT`` when complete (a previous version stays
until then). When writing stops on an error the partial file is closed as a valid file of the rows written so far
and kept (``TableWriter.kept``): what was computed is not lost. A table written in one part gives the CSV and .sto
text of before and the same Parquet content (columns, dtypes, values).
"""

from __future__ import annotations

import os
import pathlib
import uuid
from collections.abc import Callable

import numpy as np
import pandas as pd

from shoulder_fmu.errors import InputError

SUFFIXES = (".csv", ".parquet", ".sto", ".mot")
#: Parquet without dictionary pages: float columns gain nothing from them, and writing them takes 3x the time.
PARQUET_OPTIONS = {"use_dictionary": False}
#: Significant digits of numbers in text files (float64 round-trips with 17; 9 keep 1e-9 relative).
TEXT_FORMAT = "%.9g"


def write_table(table: pd.DataFrame, path: str | pathlib.Path) -> None:
    """Write a result or task table; the format follows the extension (.csv, .parquet, OpenSim .sto/.mot)."""
    with TableWriter(path) as out:
        out.write(table)


class TableWriter:
    """A table file written a part at a time (the module's docstring). ``rows`` and ``columns`` count what was
    written; after an error ``kept`` is the partial file left behind (None when nothing was written).
    ``partial``: the name written under until complete (default NAME.partial.EXT); ``durable``: flushed to disk
    before it is renamed, and the rename too (a batch's results survive a crash)."""

    def __init__(self, path: str | pathlib.Path, partial: str | pathlib.Path | None = None, durable: bool = False):
        self.path = pathlib.Path(path)
        suffix = self.path.suffix.lower()
        if suffix not in SUFFIXES + ("",):
            raise InputError(
                f"unknown output format {suffix!r}: expected .csv, .parquet, .sto or .mot", source=str(self.path)
            )
        self.partial = (
            pathlib.Path(partial) if partial else self.path.with_name(f"{self.path.stem}.partial{self.path.suffix}")
        )
        self.durable = durable
        self.rows = self.columns = 0
        self.kept: pathlib.Path | None = None
        self._format = {".parquet": _Parquet, ".sto": _Storage, ".mot": _Storage}.get(suffix, _Csv)
        self._file = None

    def write(self, part: pd.DataFrame) -> None:
        if self._file is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = self._format(self.partial, part, self.path.stem)
            self.columns = self._file.columns
        self._file.write(part)
        self.rows += len(part)

    def close(self, metadata: dict[bytes, str] | None = None) -> None:
        """Finish the file and give it its name (no part written: no file); ``metadata``: key-value pairs for a
        Parquet file's footer."""
        if self._file is None:
            return
        self._file.close(metadata)
        move_into_place(self.partial, self.path, self.durable)

    def discard(self) -> None:
        """Stop, and leave nothing behind."""
        if self._file is not None:
            self._file.close()
            self.partial.unlink()

    def __enter__(self):
        return self

    def __exit__(self, kind, error, traceback):
        if error is None:
            self.close()
        elif self.rows:
            self._file.close()
            self.kept = self.partial
        else:
            self.discard()
        return False


def hidden_temporary(path: pathlib.Path) -> pathlib.Path:
    """A unique name beside ``path`` to write under until the file is complete: hidden (``.NAME.RANDOM.tmp``:
    dataset readers and globs skip names starting with '.')."""
    return path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")


def write_atomically(
    path: str | pathlib.Path, write: Callable[[pathlib.Path], object], durable: bool = False
) -> pathlib.Path:
    """Call ``write(temporary_path)`` (``hidden_temporary``), then rename the file over ``path``, so that ``path``
    is either absent (or its previous version) or complete, and a failure leaves no temporary file. ``durable``:
    the file flushed to disk before the rename and the rename after it (a crash of the machine cannot leave a
    truncated file either). Returns ``path``."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = hidden_temporary(path)
    try:
        write(tmp)
        move_into_place(tmp, path, durable)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def write_bytes_atomically(path: str | pathlib.Path, data: bytes, durable: bool = False) -> pathlib.Path:
    """``data`` as the file ``path``, atomically (``write_atomically``)."""
    return write_atomically(path, lambda tmp: tmp.write_bytes(data), durable)


def move_into_place(written: pathlib.Path, path: pathlib.Path, durable: bool = False) -> None:
    """Rename a complete file over ``path``; ``durable``: the file flushed to disk first, the rename after."""
    if durable:
        with written.open("rb") as f:
            os.fsync(f.fileno())
    written.replace(path)
    if durable:
        fsync_folder(path.parent)


def fsync_folder(folder: pathlib.Path) -> None:
    """Flush a folder's entries (a rename in it) to disk."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory descriptors
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class _Parquet:
    """A row group per part, the schema (and pandas metadata) of the first part."""

    def __init__(self, path: pathlib.Path, first: pd.DataFrame, name: str):
        import pyarrow as pa
        import pyarrow.parquet as pq

        self._arrow = pa
        self._schema = pa.Schema.from_pandas(first, preserve_index=False)
        self._writer = pq.ParquetWriter(path, self._schema, **PARQUET_OPTIONS)
        self.columns = len(self._schema)

    def write(self, part: pd.DataFrame) -> None:
        self._writer.write_table(self._arrow.Table.from_pandas(part, schema=self._schema, preserve_index=False))

    def close(self, metadata: dict[bytes, str] | None = None) -> None:
        if metadata:
            self._writer.add_key_value_metadata(metadata)
        self._writer.close()


class _Csv:
    """The header with the first part, the rows of every part appended."""

    def __init__(self, path: pathlib.Path, first: pd.DataFrame, name: str):
        self._file = path.open("w", newline="")
        self._header = True
        self.columns = first.shape[1]

    def write(self, part: pd.DataFrame) -> None:
        part.to_csv(self._file, index=False, header=self._header, float_format=TEXT_FORMAT)
        self._header = False

    def close(self, metadata=None) -> None:
        self._file.close()


class _Storage:
    """OpenSim storage: a header (name, version, nRows, nColumns, inDegrees, endheader), ``time`` and the numeric
    columns by their table names, tab-separated. Text columns (``side``) are left out: OpenSim reads numbers only.
    The header goes out with the second part (``nRows`` padded, and rewritten in place at the end; OpenSim and
    our reader skip the spaces) or at the end for a table in one part (exactly as written whole)."""

    ROWS_WIDTH = 20  # characters kept for 'nRows=...'

    def __init__(self, path: pathlib.Path, first: pd.DataFrame, name: str):
        from shoulder_fmu.task import TIME_COLUMN

        numeric = first.select_dtypes(include=[np.number, bool])
        if TIME_COLUMN not in numeric:
            raise InputError(f"the table has no {TIME_COLUMN} column to write as OpenSim's time", source=str(path))
        self._names = [TIME_COLUMN] + [c for c in numeric.columns if c != TIME_COLUMN]
        self._name, self.columns = name, len(self._names)
        self._path = path
        self._file = path.open("w", encoding="utf-8", newline="")
        self._held: pd.DataFrame | None = None
        self._rows = 0
        self._rows_at: int | None = None  # byte offset of the padded 'nRows=' field

    def _header(self, rows: str) -> str:
        in_degrees = "yes" if any(c.endswith("_deg") for c in self._names) else "no"
        return (
            "\n".join(
                [
                    self._name,
                    "version=1",
                    rows,
                    f"nColumns={len(self._names)}",
                    f"inDegrees={in_degrees}",
                    "endheader",
                    "\t".join(["time"] + self._names[1:]),
                ]
            )
            + "\n"
        )

    def write(self, part: pd.DataFrame) -> None:
        if self._rows_at is None and self._held is None:
            self._held = part
            return
        if self._rows_at is None:
            header = self._header("nRows=".ljust(self.ROWS_WIDTH))
            self._rows_at = len(header[: header.index("\nnRows=") + 1].encode())
            self._file.write(header)
            self._rows_table(self._held)
            self._held = None
        self._rows_table(part)

    def _rows_table(self, part: pd.DataFrame) -> None:
        self._rows += len(part)
        values = part[self._names].astype(float)
        values.to_csv(
            self._file, sep="\t", header=False, index=False, float_format=TEXT_FORMAT, na_rep="nan", lineterminator="\n"
        )

    def close(self, metadata=None) -> None:
        if self._rows_at is None:  # one part: the exact header
            part, self._held = self._held, None
            self._file.write(self._header(f"nRows={len(part)}"))
            self._rows_table(part)
            self._file.close()
            return
        self._file.close()
        with self._path.open("r+b") as f:
            f.seek(self._rows_at)
            f.write(f"nRows={self._rows}".ljust(self.ROWS_WIDTH).encode())
