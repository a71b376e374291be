"""The tasks of a batch: task files found in files and folders, or tables given in memory, each with an id that
names its results."""

from __future__ import annotations

import dataclasses
import pathlib
import re
from collections.abc import Iterable

import pandas as pd

from shoulder_fmu.errors import InputError

#: File suffixes a directory scan takes as tasks (a .txt only when it is a 3DSSPP batch file).
TASK_SUFFIXES = (".csv", ".parquet", ".txt", ".exp", ".mot", ".sto", ".bvh", ".trc", ".c3d")


@dataclasses.dataclass
class TaskSpec:
    """One task of a batch: a file (read by the client with ``read_task_any``) or an in-memory task table."""

    id: str
    path: pathlib.Path | None = None
    table: pd.DataFrame | None = None
    format: str | None = None
    side: str | None = None
    mapping: pathlib.Path | None = None
    ignore_extra_columns: bool = False
    subject_prefix: str | None = None

    @property
    def source(self) -> str:
        return str(self.path) if self.path is not None else self.id


def safe_id(text: str) -> str:
    """A name usable as a file name and hive partition value: letters, digits, '.', '_', '-' (others become '_')."""
    out = re.sub(r"[^A-Za-z0-9._-]+", "_", text.strip()).strip("_.")
    return out or "_"


def unique_ids(ids: list[str]) -> list[str]:
    """``ids`` with the second, third, ... occurrence of an id as ``id~2``, ``id~3``, ..."""
    seen: dict[str, int] = {}
    out = []
    for i in ids:
        n = seen.get(i, 0)
        seen[i] = n + 1
        out.append(i if n == 0 else f"{i}~{n + 1}")
    return out


def _is_task_file(path: pathlib.Path) -> bool:
    if path.name.startswith((".", "_")) or path.suffix.lower() not in TASK_SUFFIXES:
        return False
    if path.suffix.lower() == ".txt":  # notes and READMEs are .txt too
        with path.open("rb") as f:
            return f.read(64).lstrip(b"\xef\xbb\xbf \t\r\n").startswith(b"3DSSPPBATCHFILE")
    return True


def collect_tasks(
    inputs: Iterable[str | pathlib.Path],
    format: str | None = None,
    side: str | None = None,
    mapping: str | pathlib.Path | None = None,
    exclude: str | pathlib.Path | None = None,
    ignore_extra_columns: bool = False,
    subject_prefix: str | None = None,
) -> list[TaskSpec]:
    """Task files from files and directories (searched recursively for TASK_SUFFIXES, hidden names skipped,
    ``exclude``, e.g. the output folder, left out). Ids are the paths relative to the directory given (or the file
    name), with '/' as '__'. Raises InputError for a path that does not exist or a directory without tasks."""
    found: list[tuple[str, pathlib.Path]] = []
    skip = pathlib.Path(exclude).resolve() if exclude else None
    for item in inputs:
        path = pathlib.Path(item)
        if path.is_dir():
            files = sorted(
                p
                for p in path.rglob("*")
                if p.is_file()
                and _is_task_file(p)
                and not any(part.startswith(".") for part in p.relative_to(path).parts[:-1])
                and not (skip and (skip == p.resolve().parent or skip in p.resolve().parents))
            )
            if not files:
                raise InputError(
                    f"no task files in the folder (looked for {', '.join(TASK_SUFFIXES)})", source=str(path)
                )
            found += [("__".join(p.relative_to(path).parts), p) for p in files]
        elif path.is_file():
            found.append((path.name, path))
        else:
            raise InputError("file or folder not found", source=str(path))
    ids = unique_ids([safe_id(i) for i, _ in found])
    mapping = pathlib.Path(mapping) if mapping else None
    return [
        TaskSpec(
            i,
            p,
            format=format,
            side=side,
            mapping=mapping,
            ignore_extra_columns=ignore_extra_columns,
            subject_prefix=subject_prefix,
        )
        for i, (_, p) in zip(ids, found)
    ]
