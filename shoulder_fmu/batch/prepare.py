"""The client's reading of a batch's tasks: each task read and validated once (errors name the file and line), its
native inputs computed (they do not depend on the subject) and their digest for the runs' keys. A task that cannot be
read becomes an error line, not an exception: its runs fail, the other tasks go on."""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import pathlib
import warnings
from collections.abc import Callable

import numpy as np
import pandas as pd

from shoulder_fmu.analysis import InputStream, prepare_task, with_task_side
from shoulder_fmu.batch.tasks import TaskSpec, safe_id
from shoulder_fmu.batch.worker import SharedFiles
from shoulder_fmu.errors import BatchError, BatchWarning, InputError
from shoulder_fmu.model import Options
from shoulder_fmu.subject import Subject
from shoulder_fmu.task import PART_ROWS, TIME_COLUMN, ValidatedTask, validate_chunks

#: The longest task a Dask cluster's workers get whole, when they do not see its file (docs/batch.md). ESTIMATE:
#: 1 h at 100 Hz, which takes 1.2 GB on the client and 2.2 GB on a worker sent whole (benchmarks/dask_long_task.py).
WHOLE_TASK_FRAMES = 360_000


@dataclasses.dataclass
class PreparedTask:
    """A task ready for the workers: its native inputs ``x`` at ``time`` (None when ``streamed``), the options
    with its side, the digest of its inputs, or the ``error`` (and ``error_type``) that fails its runs."""

    spec: TaskSpec
    source: str
    options: Options
    time: np.ndarray | None = None
    x: np.ndarray | None = None
    digest: str = ""
    error: str = ""
    error_type: type | None = None
    subject: Subject | None = None  # the subject the task file names, if any
    frames: int = 0
    streamed: bool = False  # the workers read the task file a part at a time (run_streamed); time and x stay None
    shared: SharedFiles | None = None  # when streamed on a Dask cluster: the files as the client saw them


def prepare_tasks(
    spec: TaskSpec,
    options: Options,
    shared_files: Callable[[list[pathlib.Path]], tuple[SharedFiles | None, str]] | None = None,
) -> list[PreparedTask]:
    """Read and validate one task on the client; a bad task becomes an error line, not an exception. A task file
    read in parts that is longer than a part is, when ``shared_files`` (the executor's) says the workers see it,
    only checked here, a part at a time: the workers read it again as they run it. When they do not (a Dask
    cluster without a shared filesystem), a task of up to WHOLE_TASK_FRAMES frames goes to them whole, with a
    BatchWarning, and a longer one fails (BatchError). A file of several tasks with their own subjects (3DSSPP
    ANT records) gives one prepared task each, ids ``<id>~<name>``."""
    from shoulder_fmu.formats import open_task

    prepared = PreparedTask(spec, spec.source, options)
    try:
        if spec.table is not None:
            table = spec.table
        else:
            read = open_task(
                spec.path,
                spec.format,
                spec.side,
                spec.mapping,
                ignore_extra_columns=spec.ignore_extra_columns,
                subject_prefix=spec.subject_prefix,
            )
            if read.tasks:  # several tasks, each with its own subject
                found = []
                for t in read.tasks:
                    one = dataclasses.replace(spec, id=safe_id(f"{spec.id}~{t.name}"), table=t.task)
                    found.append(dataclasses.replace(prepare_tasks(one, options)[0], subject=t.subject))
                return found
            prepared.subject = read.subject
            parts = validate_chunks(read, spec.source, read.header_lines, spec.ignore_extra_columns)
            if shared_files is not None and read.in_parts and read.frames > PART_ROWS:
                prepared.shared, unseen = shared_files([spec.path] + ([spec.mapping] if spec.mapping else []))
                if not unseen:
                    return [_check_streamed(prepared, parts)]
                prepared.error = _whole_or_why_not(spec, read.frames, unseen)
                if prepared.error:
                    prepared.error_type = BatchError
                    return [prepared]
            table = ValidatedTask(pd.concat(list(parts), ignore_index=True))  # checked part by part: not again
        task, opts, x = prepare_task(table, options, source=spec.source)
    except BatchError:  # the cluster could not be reached (asked about the task's file): the batch stops
        raise
    except Exception as exc:  # bad input, or a reader's bug: this task fails, the others go on
        prepared.error = str(exc) if isinstance(exc, InputError) else f"{spec.source}: {exc.__class__.__name__}: {exc}"
        prepared.error_type = type(exc)
        return [prepared]
    prepared.options, prepared.time, prepared.x, prepared.frames = opts, task[TIME_COLUMN].to_numpy(), x, len(x)
    prepared.digest = hashlib.sha256(np.ascontiguousarray(x).tobytes() + prepared.time.tobytes()).hexdigest()[:32]
    return [prepared]


def _whole_or_why_not(spec: TaskSpec, frames: int, unseen: str) -> str:
    """A long task whose file the workers do not see (``unseen`` says which and why): sent to them whole, with a
    warning, up to WHOLE_TASK_FRAMES frames (returns ''); beyond, the error that fails its runs."""
    shared = "a filesystem every worker sees at the same path"
    if frames > WHOLE_TASK_FRAMES:
        return (
            f"{spec.source}: {frames:,} frames, more than the {WHOLE_TASK_FRAMES:,} a Dask worker is sent whole, and "
            f"{unseen}: put the task file and the output folder on {shared}, and the workers read it and write its "
            "results a part at a time"
        )
    warnings.warn(
        f"{spec.source}: {unseen}: its {frames:,} frames go to the workers whole and their results come back whole "
        f"(memory grows with the task); with the task file and the output folder on {shared}, the workers read and "
        "write it a part at a time",
        BatchWarning,
        stacklevel=3,
    )
    return ""


def _check_streamed(prepared: PreparedTask, parts) -> PreparedTask:
    """A long task's validation, its native inputs' digest (over the parts) and frame count, part by part."""
    digest, stream = hashlib.sha256(), None
    for part in itertools.chain(parts, [None]):
        if stream is None:
            prepared.options = with_task_side(prepared.options, part)
            stream = InputStream(prepared.options)
        times, x = stream.push(part) if part is not None else stream.finish()
        digest.update(np.ascontiguousarray(x).tobytes() + times.tobytes())
        prepared.frames += len(x)
    prepared.digest, prepared.streamed = digest.hexdigest()[:32], True
    return prepared
