"""A task as the report reads it: validated once, then read in consecutive parts as often as the report needs
(``TaskTable``: a task file's validated parts kept in a scratch file, ``spool``, or a table in memory as one part),
with what the report says of the whole task found as it is first read (``summary.TaskSurvey``) and the few frames
the report names picked in one more pass (``pick``): the report holds a part of the task, never all of it
(docs/streaming.md, "Report").

    >>> task = TaskTable.of_table(task)
    >>> stats = summarise(ResultParts.of_table(result), task, task.survey.axis())
    >>> frames = pick(task, [0, stats.shown], options)
"""

from __future__ import annotations

import dataclasses
import pathlib
from collections.abc import Callable, Iterable, Iterator

import numpy as np
import pandas as pd

from shoulder_fmu.report.summary import TaskSurvey
from shoulder_fmu.task import ValidatedTask, checked_task


@dataclasses.dataclass(frozen=True)
class TaskTable:
    """A validated task read in consecutive parts: ``read(columns)`` gives the parts (of those columns, default
    all: ValidatedTasks then) anew each time; ``survey`` what the report says of the whole task; ``source`` names
    it in errors."""

    read: Callable[[list[str] | None], Iterable[pd.DataFrame]]
    survey: TaskSurvey
    source: str = "task"

    @property
    def frames(self) -> int:
        return self.survey.frames

    @classmethod
    def of_table(cls, task: pd.DataFrame, source: str = "task") -> TaskTable:
        """A task table in memory (validated here unless it is a ValidatedTask: ``task.checked_task``), as one
        part."""
        task = checked_task(task, source)
        survey = TaskSurvey()
        survey.add(task)
        return cls(lambda columns: [task if columns is None else task[columns]], survey, source)

    def parts(self, columns: list[str] | None = None) -> Iterator[tuple[int, pd.DataFrame]]:
        """(first frame, the part), in order."""
        first = 0
        for part in self.read(columns):
            yield first, part
            first += len(part)


def spool(parts: Iterable[pd.DataFrame], path: pathlib.Path, source: str = "task") -> TaskTable:
    """The task of ``parts`` (validated as they come: ``task.validate_chunks``, whose errors name the task file's
    line) kept in the file ``path`` as they come and read back from it in the same parts as the report needs
    them: neither reading nor validating the task again, whatever its format. The file is Arrow's IPC format, a
    record batch a part, written and read back at the speed of copying (as Parquet, half the size on disk, the
    encoding and the decoding of each pass added 3 s to the 8 h report's 45)."""
    import pyarrow as pa

    survey, writer = TaskSurvey(), None
    try:
        for part in parts:
            survey.add(part)
            batch = pa.RecordBatch.from_pandas(part, preserve_index=False)
            writer = writer or pa.ipc.new_file(path, batch.schema)
            writer.write_batch(batch)
    finally:
        if writer is not None:
            writer.close()

    def read(columns: list[str] | None) -> Iterator[pd.DataFrame]:
        with pa.OSFile(str(path)) as file:  # not memory-mapped: the pages read would count as the report's memory
            batches = pa.ipc.open_file(file)
            for k in range(batches.num_record_batches):
                batch = batches.get_batch(k)
                yield batch.select(columns).to_pandas() if columns is not None else ValidatedTask(batch.to_pandas())

    return TaskTable(read, survey, source)


@dataclasses.dataclass(frozen=True)
class TaskFrames:
    """Frames of a task picked in one pass over it (``pick``): ``rows`` their rows of the task table, indexed by
    frame; ``inputs`` their native inputs (``geometry.frame_inputs``: the whole task's, filtered when dynamics is
    on), in the same order; ``largest_hand_load_N`` the task's (the picture's hand arrow scale); ``source`` names
    the task in errors."""

    rows: pd.DataFrame
    inputs: np.ndarray
    largest_hand_load_N: float
    source: str = "task"

    def inputs_of(self, frames) -> np.ndarray:
        """The native inputs of ``frames`` (indices, picked)."""
        return self.inputs[self.rows.index.get_indexer(list(frames))]


def pick(task: TaskTable, frames, options) -> TaskFrames:
    """The rows and native inputs of ``frames`` (indices below ``task.frames``) of ``task``, run with ``options``
    (``model.Options``; None: the defaults), in one pass over its parts."""
    from shoulder_fmu import geometry
    from shoulder_fmu.model import Options

    wanted = np.unique(np.asarray(list(frames), int))
    picked = []

    def parts() -> Iterator[pd.DataFrame]:  # the wanted frames' rows are kept as the parts go by
        for first, part in task.parts():
            inside = wanted[(wanted >= first) & (wanted < first + len(part))]
            picked.append(part.iloc[inside - first].set_axis(inside))
            yield part

    _, inputs = geometry.frame_inputs(parts(), options or Options(), wanted)
    return TaskFrames(pd.concat(picked), inputs, float(task.survey.load_high), task.source)
