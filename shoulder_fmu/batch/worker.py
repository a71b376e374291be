"""The worker side of a batch: the core for a chunk of subjects of one task, from the task's native inputs
(``run_chunk``) or, for a long task file, reading it again a part at a time (``run_streamed``; on a Dask cluster
once the worker has checked that it sees the client's files, ``SharedFiles``). Each run gives an outcome: its
summary (the index columns SUMMARY_COLUMNS) and, by mode, its result table, its result file's bytes or nothing
more. One run's failure is its outcome's error; the other runs go on."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import pathlib
import socket
import time
from collections.abc import Sequence

import numpy as np
import pandas as pd

import shoulder_fmu
from shoulder_fmu.analysis import run_inputs
from shoulder_fmu.batch.results import METADATA_KEY, result_bytes, result_path
from shoulder_fmu.batch.subjects import SubjectRun
from shoulder_fmu.batch.tasks import TaskSpec
from shoulder_fmu.errors import BatchError, InputError
from shoulder_fmu.model import Options
from shoulder_fmu.run_summary import RunSummary
from shoulder_fmu.writers import TableWriter, hidden_temporary

#: Bytes at each end of a task file whose hash, with the file's size, tells a worker it sees the client's file.
FINGERPRINT_BYTES = 1 << 20
SUMMARY_COLUMNS = [
    "frames",
    "peak_activation",
    "peak_muscle",
    "peak_time_s",
    "min_stability_margin",
    "max_gh_force_N",
    "capacity_exceeded_frames",
    "unsolved_frames",
    "max_equilibrium_residual_N",
]


def file_fingerprint(path: str | pathlib.Path) -> tuple[int, str]:
    """A file's size and the sha256 of its first and last FINGERPRINT_BYTES (the whole file when shorter)."""
    with open(path, "rb") as file:
        size = os.fstat(file.fileno()).st_size
        digest = hashlib.sha256(file.read(FINGERPRINT_BYTES))
        if size > FINGERPRINT_BYTES:
            file.seek(max(FINGERPRINT_BYTES, size - FINGERPRINT_BYTES))
            digest.update(file.read())
    return size, digest.hexdigest()


def file_content_digest(path: str | pathlib.Path) -> str:
    """The sha256 of the whole file."""
    with open(path, "rb") as file:
        return hashlib.file_digest(file, "sha256").hexdigest()


@dataclasses.dataclass(frozen=True)
class SharedFiles:
    """What a Dask worker must see as the client does to read a long task file itself and write its results
    (docs/batch.md): the ``files`` it reads, (absolute path, size, digest of the ends, digest of the content) as the
    client saw them (``file_fingerprint``, ``file_content_digest``; the task file, then its joint mapping file if
    any) and, when results are written, the ``output`` folder (absolute), in which the client put a file named
    ``marker`` that holds ``token``."""

    files: tuple[tuple[str, int, str, str], ...]
    output: str = ""
    marker: str = ""
    token: str = ""

    def missing(self, content: bool = False) -> str:
        """Why this process does not see the client's files: '' when it does, else what it sees instead. The size
        and the ends of each file are compared (quick: what the client asks every worker); with ``content`` its
        whole content too (what a worker checks before it reads)."""
        for path, size, ends, whole in self.files:
            if not os.path.isfile(path):  # not opened: a pipe there would block
                return f"does not see the file {path} (no file there)"
            try:
                seen = file_fingerprint(path)
            except OSError as exc:
                return f"cannot read the file {path} ({exc.strerror or exc})"
            if seen != (size, ends):
                return f"sees another file at {path} ({seen[0]:,} bytes; the client's: {size:,} bytes)"
            if content and file_content_digest(path) != whole:
                return f"sees another file at {path} (the client's size and first and last MiB, other bytes between)"
        if self.output:
            try:
                token = (pathlib.Path(self.output) / self.marker).read_text()
            except OSError:
                token = None
            if token != self.token:
                return f"does not see the client's output folder {self.output}"
        return ""


def summarize(outputs: np.ndarray, times: np.ndarray) -> dict:
    """The per-run summary of ``run_inputs`` outputs (the index columns SUMMARY_COLUMNS)."""
    return summary_row(RunSummary.of_outputs(outputs, times))


def summary_row(s: RunSummary) -> dict:
    """A run's summary as the index columns SUMMARY_COLUMNS."""
    return {
        "frames": s.frames,
        "peak_activation": s.peak_activation,
        "peak_muscle": s.peak_muscle,
        "peak_time_s": s.peak_time_s,
        "min_stability_margin": s.min_stability_margin,
        "max_gh_force_N": s.max_gh_force_N,
        "capacity_exceeded_frames": s.exceeded_frames,
        "unsolved_frames": s.unsolved,
        "max_equilibrium_residual_N": s.max_equilibrium_residual_N,
    }


def run_chunk(
    source: str,
    times: np.ndarray,
    x: np.ndarray,
    options: Options,
    runs: Sequence[SubjectRun],
    mode: str = "table",
    keys: Sequence[str] | None = None,
) -> list[dict]:
    """Worker side: the core for each subject of ``runs`` on one task's native inputs ``x``. Returns one outcome
    per run: ``subject``, ``status`` ('ok' or 'failed'), ``error`` (the InputError line) and ``error_type``,
    ``summary``, ``seconds``, ``process``, and by ``mode``: 'table' the outputs (n, NOUT) in table units,
    'parquet' the result file's bytes (its metadata: the run's key from ``keys`` and the summary), 'summary'
    nothing more. Never raises for one run's failure."""
    outcomes, process = [], f"{socket.gethostname()}:{os.getpid()}"
    for i, run in enumerate(runs):
        start = time.perf_counter()
        outcome = {"subject": run.id, "status": "ok", "error": "", "summary": None, "process": process}
        try:
            out = run_inputs(x, run.subject, run.options(options), source, threads=1)  # the workers fill the cores
            outcome["summary"] = summarize(out, times)
            if mode == "table":
                outcome["outputs"] = out
            elif mode == "parquet":
                outcome["parquet"] = result_bytes(times, out, {"key": keys[i], "summary": outcome["summary"]})
        except Exception as exc:  # bad input (InputError, its line), or a bug: reported, the other runs go on
            outcome.update(_failure(exc))
        outcome["seconds"] = time.perf_counter() - start
        outcomes.append(outcome)
    return outcomes


def run_streamed(
    spec: TaskSpec,
    options: Options,
    runs: Sequence[SubjectRun],
    mode: str = "table",
    keys: Sequence[str] | None = None,
    output: pathlib.Path | None = None,
    shared: SharedFiles | None = None,
) -> list[dict]:
    """Worker side for a long task file (docs/streaming.md): each run reads the task, runs the core and, in
    'parquet' mode, writes its result file a part at a time (``analyze_chunks``, ``writers.TableWriter``: under a
    hidden name in ``output``, renamed when complete), so that memory holds a part whatever the task's length.
    Outcomes as ``run_chunk``'s; 'parquet' gives ``written`` (the file, relative to ``output``) instead of bytes,
    'table' the table. ``shared`` (a Dask worker): the files as the client saw them, checked first (BatchError
    when this worker does not see them); the task (and its mapping) is read at their absolute paths, the results
    written in ``shared.output``."""
    from shoulder_fmu.analysis import analyze_chunks
    from shoulder_fmu.formats import open_task

    outcomes, process = [], f"{socket.gethostname()}:{os.getpid()}"
    task_file, mapping = spec.path, spec.mapping
    if shared is not None:
        unseen = shared.missing(content=True)
        if unseen:  # raised: Dask tries the chunk again, perhaps on another worker
            raise BatchError(
                f"the Dask worker {process} {unseen}: it reads a long task itself, from a filesystem every "
                "worker sees at the same path"
            )
        files = [pathlib.Path(file) for file, *_ in shared.files]  # the task's, then its mapping's
        task_file, mapping = files[0], files[1] if mapping else None
        output = pathlib.Path(shared.output) if shared.output else output
    for i, run in enumerate(runs):
        start = time.perf_counter()
        outcome = {"subject": run.id, "status": "ok", "error": "", "summary": None, "process": process}
        writer = summary = None
        try:
            read = open_task(
                task_file,
                spec.format,
                spec.side,
                mapping,
                ignore_extra_columns=spec.ignore_extra_columns,
                subject_prefix=spec.subject_prefix,
            )
            if mode == "parquet":
                path = result_path(output, spec.id, run.id)
                writer = TableWriter(path, hidden_temporary(path), durable=True)
            parts = []
            for part in analyze_chunks(
                read,
                run.subject,
                run.options(options),
                spec.source,
                read.header_lines,
                spec.ignore_extra_columns,
                threads=1,  # the workers fill the cores
            ):
                summary = RunSummary.adding(summary, part)
                if writer is not None:
                    writer.write(part)
                elif mode == "table":
                    parts.append(part)
            outcome["summary"] = summary_row(summary)
            if writer is not None:
                writer.close({METADATA_KEY: json.dumps({"key": keys[i], "summary": outcome["summary"]})})
                outcome["written"] = str(writer.path.relative_to(output))
            elif mode == "table":
                outcome["table"] = pd.concat(parts, ignore_index=True)
        except Exception as exc:  # bad input (InputError, its line), or a bug: reported, the other runs go on
            if writer is not None:
                writer.discard()
            outcome.update(_failure(exc))
        outcome["seconds"] = time.perf_counter() - start
        outcomes.append(outcome)
    return outcomes


def _failure(exc: Exception) -> dict:
    """A failed run's outcome: bad input by its message (file, line, field), anything else with its type too;
    ``error_type`` is what the exit code follows (docs/batch.md)."""
    text = str(exc) if isinstance(exc, InputError) else f"{exc.__class__.__name__}: {exc}"
    return {"status": "failed", "error": text, "error_type": type(exc)}


def worker_version() -> str:
    """The package version a worker runs (a Dask cluster's workers are asked before a batch)."""
    return shoulder_fmu.__version__
