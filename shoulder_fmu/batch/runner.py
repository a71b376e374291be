"""The batch runner: every task for every subject. Each task is prepared on the client (``prepare``), its runs
planned (a finished result with the same key is reused), its subjects cut into chunks and submitted to the executor
(``executors``) as soon as it is prepared; each outcome is recorded as it arrives (the result file written, the
index row filled), and at the end the index of all runs is written (``results``)."""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import pathlib
import queue
import time
from collections.abc import Callable, Sequence

import pandas as pd

import shoulder_fmu
from shoulder_fmu.analysis import result_table
from shoulder_fmu.batch.executors import DaskExecutor, LocalExecutor
from shoulder_fmu.batch.prepare import PreparedTask, prepare_tasks
from shoulder_fmu.batch.results import read_finished, result_path, write_index, write_result
from shoulder_fmu.batch.subjects import SubjectRun, subject_id
from shoulder_fmu.batch.tasks import TaskSpec
from shoulder_fmu.batch.worker import SUMMARY_COLUMNS, run_chunk, run_streamed
from shoulder_fmu.errors import InputError, WorkerError
from shoulder_fmu.model import Options
from shoulder_fmu.progress import Progress
from shoulder_fmu.subject import Subject

#: Frames a chunk of work aims at (about 0.1-0.3 s of the core), so that short tasks are not dominated by overhead.
CHUNK_FRAMES = 600
INDEX_COLUMNS = (
    ["task", "subject", "status", "error", "task_path", "sex", "stature_m", "mass_kg", "strength_scale"]
    + SUMMARY_COLUMNS
    + ["seconds", "process", "reused", "result"]
)


@dataclasses.dataclass
class BatchResult:
    """``index``: one row per task x subject (INDEX_COLUMNS); ``tables``: (task, subject) -> result table when
    the batch kept tables in memory (no output folder); ``output``: the folder, if any."""

    index: pd.DataFrame
    tables: dict
    output: pathlib.Path | None
    seconds: float
    executor: str
    #: (task, subject) -> the type of the error of each failed run: InputError for bad input, WorkerError for a
    #: run lost with its worker, another type for an error in shoulder_fmu itself
    error_types: dict = dataclasses.field(default_factory=dict)

    @property
    def failed(self) -> pd.DataFrame:
        return self.index[self.index.status != "ok"]

    def counts(self) -> dict:
        ok = self.index.status == "ok"
        return {
            "runs": len(self.index),
            "ok": int(ok.sum()),
            "reused": int((ok & self.index.reused).sum()),
            "failed": int((~ok).sum()),
        }


def run_batch(
    tasks: Sequence[TaskSpec],
    subjects: Sequence[SubjectRun] | None,
    options: Options | None = None,
    output: str | pathlib.Path | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    client=None,
    keep_tables: bool = True,
    progress: bool | Progress = False,
    on_outcome: Callable[[dict], None] | None = None,
    max_pool_restarts: int = 3,
    connect_timeout_s: float = 30.0,
) -> BatchResult:
    """Run every task for every subject and return the index of all runs.

    ``subjects`` None or empty: each task's own subject (a 3DSSPP file's ANT record), else 50M. ``output``: a
    folder for the result files and the index (resumable: finished results are reused); None keeps the tables in
    memory (``keep_tables``) or only their summaries. ``scheduler`` (tcp://HOST:PORT) or ``client`` (a
    ``distributed.Client``) runs on a Dask cluster, else ``workers`` local processes (default: the machine's
    cores). ``on_outcome`` is called on the client with each finished run (its index row).
    """
    started = time.perf_counter()
    options = options or Options()
    output = pathlib.Path(output) if output is not None else None
    ids = [t.id for t in tasks]
    if len(set(ids)) != len(ids):
        raise InputError(f"task ids are not unique: {sorted({i for i in ids if ids.count(i) > 1})}", field="tasks")
    total = sum(len(subjects) if subjects else 1 for _ in tasks)
    bar = progress if isinstance(progress, Progress) else Progress(total, enabled=bool(progress))
    bar.total = total
    rows: dict[tuple[str, str], dict] = {}
    tables: dict[tuple[str, str], pd.DataFrame] = {}

    def work():  # (prepared task, [SubjectRun] still to run), one task after the other
        for spec in tasks:
            prepared = prepare_tasks(spec, options, lambda paths: executor.shared_files(paths, output))
            bar.total += (len(prepared) - 1) * (len(subjects) if subjects else 1)  # a file of several tasks
            for p in prepared:
                todo = _plan(p, list(subjects) if subjects else [_own_subject(p)], rows, output, bar)
                if todo:
                    yield p, todo

    executor = (
        DaskExecutor(scheduler, client, timeout_s=connect_timeout_s)
        if (scheduler or client is not None)
        else LocalExecutor(workers or os.cpu_count() or 1)
    )
    try:
        if tasks:
            executor.warm()
        mode = "parquet" if output is not None else "table" if keep_tables else "summary"
        ran = _execute(executor, work(), rows, tables, output, mode, bar, on_outcome, max_pool_restarts)
    finally:
        executor.close()
    name = executor.name if ran else "none"

    index = pd.DataFrame([{c: r.get(c) for c in INDEX_COLUMNS} for r in rows.values()], columns=INDEX_COLUMNS)
    index["reused"] = index["reused"].astype(bool)
    if output is not None:
        write_index(index, output)
    error_types = {key: row["_error_type"] for key, row in rows.items() if row["status"] != "ok"}
    return BatchResult(index, tables, output, time.perf_counter() - started, name, error_types)


def _run_key(task_digest: str, run: SubjectRun, options: Options) -> str:
    s, opts = run.subject, run.options(options)
    text = json.dumps(
        {
            "version": shoulder_fmu.__version__,
            "task": task_digest,
            "options": opts.__dict__,
            "subject": [s.stature_m, s.mass_kg, s.sex],
        },
        sort_keys=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _plan(
    p: PreparedTask, runs: list[SubjectRun], rows: dict, output: pathlib.Path | None, bar: Progress
) -> list[SubjectRun]:
    """The index rows of one prepared task's runs. Runs that need no work (the task could not be read, or a
    finished result with the same key is there) are complete and counted on the bar; returns the others."""
    todo, failed, reused = [], 0, 0
    for run in runs:
        row = _index_row(p, run)
        rows[(p.spec.id, run.id)] = row
        if p.error:
            row.update(status="failed", error=p.error, _error_type=p.error_type)
            failed += 1
            continue
        key = _run_key(p.digest, run, p.options)
        row["_key"] = key
        if output is not None:
            path = result_path(output, p.spec.id, run.id)
            meta = read_finished(path)
            if meta is not None and meta.get("key") == key:
                row.update(status="ok", reused=True, **meta["summary"])
                row["result"] = str(path.relative_to(output))
                reused += 1
                continue
        todo.append(run)
    if failed or reused:
        bar.skip(failed + reused, failed)
    return todo


def _own_subject(p: PreparedTask) -> SubjectRun:
    subject = p.subject or Subject.percentile("50M")
    return SubjectRun(subject_id(subject), subject)


def _index_row(p: PreparedTask, run: SubjectRun) -> dict:
    return {
        "task": p.spec.id,
        "subject": run.id,
        "status": None,
        "error": "",
        "task_path": str(p.spec.path) if p.spec.path is not None else "",
        "sex": run.subject.sex,
        "stature_m": run.subject.stature_m,
        "mass_kg": run.subject.mass_kg,
        "strength_scale": run.options(p.options).strength_scale,
        **dict.fromkeys(SUMMARY_COLUMNS),
        "seconds": 0.0,
        "process": "",
        "reused": False,
        "result": "",
    }


def _chunks(runs: list[SubjectRun], frames: int, workers: int) -> list[list[SubjectRun]]:
    """Subjects of one task grouped so that a chunk has about CHUNK_FRAMES frames, but no fewer chunks than the
    workers can share (four per worker) when there are enough subjects."""
    size = max(1, min(CHUNK_FRAMES // max(frames, 1), math.ceil(len(runs) / (4 * workers))))
    return [runs[i : i + size] for i in range(0, len(runs), size)]


def _execute(executor, work, rows, tables, output, mode, bar, on_outcome, max_pool_restarts) -> bool:
    """Submit each task's chunks as soon as the task is prepared (the workers start on the first task while the
    client reads the others) and record every outcome as it arrives, also between tasks; resubmit what a broken
    local pool lost. Returns whether there was any work (the executor was started)."""
    pending: dict[int, tuple] = {}  # chunk id -> (prepared task, runs), until its outcomes are recorded
    in_flight: dict = {}  # future -> chunk id
    finished = queue.SimpleQueue()  # futures as they finish (done callbacks run in the executor's threads)
    broken = False

    def submit(cid: int) -> None:
        nonlocal broken
        p, chunk = pending[cid]
        keys = [rows[(p.spec.id, r.id)]["_key"] for r in chunk]
        try:
            if p.streamed:
                future = executor.submit(run_streamed, p.spec, p.options, chunk, mode, keys, output, p.shared)
            else:
                future = executor.submit(run_chunk, p.source, p.time, p.x, p.options, chunk, mode, keys)
        except Exception as exc:
            if not executor.broken(exc):
                raise
            broken = True
            return
        in_flight[future] = cid
        future.add_done_callback(finished.put)

    def collect(block: bool) -> None:
        nonlocal broken
        while in_flight:
            try:
                future = finished.get(block=block)
            except queue.Empty:
                return
            cid = in_flight.pop(future)
            p, chunk = pending[cid]
            try:
                outcomes = future.result()
            except BaseException as exc:
                if executor.broken(exc):
                    broken = True
                    continue
                if isinstance(exc, KeyboardInterrupt):
                    raise
                error = f"{p.source}: the worker failed ({exc.__class__.__name__}: {exc})"
                outcomes = [
                    {
                        "subject": r.id,
                        "status": "failed",
                        "error": error,
                        "error_type": WorkerError,
                        "summary": None,
                        "seconds": 0.0,
                    }
                    for r in chunk
                ]
            del pending[cid]
            for outcome in outcomes:
                _record(p, outcome, rows, tables, output, bar, on_outcome)

    ids = itertools.count()
    started = False
    for p, runs in work:
        if not started:
            executor.start()
            started = True
        for chunk in _chunks(runs, p.frames, executor.workers):
            cid = next(ids)
            pending[cid] = (p, chunk)
            if not broken:
                submit(cid)
        collect(block=False)
    restarts = 0
    while True:
        collect(block=True)
        if not pending:  # everything recorded; else the rest was lost with a broken pool
            return started
        restarts += 1
        if restarts > max_pool_restarts:
            for p, chunk in pending.values():
                for r in chunk:
                    _record(
                        p,
                        {
                            "subject": r.id,
                            "status": "failed",
                            "summary": None,
                            "seconds": 0.0,
                            "error": f"{p.source}: a worker process died {restarts} times running this batch",
                            "error_type": WorkerError,
                        },
                        rows,
                        tables,
                        output,
                        bar,
                        on_outcome,
                    )
            return started
        executor.restart()
        broken = False
        for cid in list(pending):
            if not broken:
                submit(cid)


def _record(p: PreparedTask, outcome: dict, rows, tables, output, bar, on_outcome) -> None:
    key = (p.spec.id, outcome["subject"])
    row = rows[key]
    row.update(
        status=outcome["status"],
        error=outcome["error"],
        seconds=outcome["seconds"],
        process=outcome.get("process", ""),
        _error_type=outcome.get("error_type"),
    )
    if outcome["status"] == "ok":
        row.update(outcome["summary"])
        if "parquet" in outcome:
            path = write_result(output, *key, outcome["parquet"])
            row["result"] = str(path.relative_to(output))
        elif "written" in outcome:  # by the worker, a part at a time
            row["result"] = outcome["written"]
        elif "outputs" in outcome:
            tables[key] = result_table(p.time, outcome["outputs"])
        elif "table" in outcome:
            tables[key] = outcome["table"]
    bar.update(1, int(outcome["status"] != "ok"))
    if on_outcome is not None:
        on_outcome({c: row.get(c) for c in INDEX_COLUMNS})
