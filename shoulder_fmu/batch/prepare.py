"""The client's reading of a batch's tasks: each task read and validated once (errors name the file and line), its
native inputs computed (they do not depend on the subject) and their digest for the runs' keys. A task that cannot be
read becomes an error line, not an exception: its runs fail, the other tasks go on."""

from __future__ import annotations

import dataclasses
import hashlib
import itertools

import numpy as np
import pandas as pd

from shoulder_fmu.analysis import InputStream, prepare_task, with_task_side
from shoulder_fmu.batch.tasks import TaskSpec, safe_id
from shoulder_fmu.errors import InputError
from shoulder_fmu.model import Options
from shoulder_fmu.subject import Subject
from shoulder_fmu.task import PART_ROWS, TIME_COLUMN, ValidatedTask, validate_chunks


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


def prepare_tasks(spec: TaskSpec, options: Options, streaming: bool = False) -> list[PreparedTask]:
    """Read and validate one task on the client; a bad task becomes an error line, not an exception. With
    ``streaming`` (workers that see the client's files) a task file read in parts that is longer than a part is
    only checked here, a part at a time: the workers read it again as they run it. A file of several tasks with
    their own subjects (3DSSPP ANT records) gives one prepared task each, ids ``<id>~<name>``."""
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
            if streaming and read.in_parts and read.frames > PART_ROWS:
                return [_check_streamed(prepared, parts)]
            table = ValidatedTask(pd.concat(list(parts), ignore_index=True))  # checked part by part: not again
        task, opts, x = prepare_task(table, options, source=spec.source)
    except Exception as exc:  # bad input, or a reader's bug: this task fails, the others go on
        prepared.error = str(exc) if isinstance(exc, InputError) else f"{spec.source}: {exc.__class__.__name__}: {exc}"
        prepared.error_type = type(exc)
        return [prepared]
    prepared.options, prepared.time, prepared.x, prepared.frames = opts, task[TIME_COLUMN].to_numpy(), x, len(x)
    prepared.digest = hashlib.sha256(np.ascontiguousarray(x).tobytes() + prepared.time.tobytes()).hexdigest()[:32]
    return [prepared]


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
