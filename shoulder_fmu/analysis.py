"""The analysis API: subject + task table -> one result row per frame (SPEC 4.5, 5.1)."""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np
import pandas as pd

from shoulder_fmu import _native as nat
from shoulder_fmu.errors import InputError
from shoulder_fmu.model import Options, ShoulderModel
from shoulder_fmu.motion import PostureStream
from shoulder_fmu.subject import Subject
from shoulder_fmu.task import TIME_COLUMN, checked_task, measured_girdle, posture_and_load, task_side, validate_chunks

#: Result columns in core order, e.g. 'shoulder_moment_x_Nm'.
OUTPUT_COLUMNS = [row["column"] for row in nat.OUTPUTS]
#: The integer-valued result columns (flags, counts, status codes: capacity_exceeded, frame_status, solver_status,
#: solver_iterations), int64 in every result table and file.
INTEGER_COLUMNS = [row["column"] for row in nat.OUTPUTS if row["quantity"] in nat.INTEGER_QUANTITIES]
#: Posture coordinates defined on the whole circle (their supported range spans 360 deg).
PERIODIC = [row["max"] - row["min"] >= 2 * np.pi - 1e-12 for row in nat.INPUTS[: nat.NQ]]
POSTURE_MIN = np.array([row["min"] for row in nat.INPUTS[: nat.NQ]])
POSTURE_MAX = np.array([row["max"] for row in nat.INPUTS[: nat.NQ]])
_FACTORS = np.array([row["factor"] for row in nat.OUTPUTS])


def core_inputs(task: pd.DataFrame, options: Options) -> np.ndarray:
    """(n, NINPUT_DOUBLES) native inputs for a validated task: posture and load, then the posture's first and
    second derivatives (filtered and differentiated over the whole recording when dynamics is on), then the measured
    girdle angles with their derivatives (filtered alike) and the flag that they replace the rhythm, when the task
    has them."""
    stream = InputStream(options)
    _, first = stream.push(task)
    _, rest = stream.finish()
    return np.concatenate([first, rest]) if len(first) else rest


class InputStream:
    """``core_inputs`` of a task that arrives in consecutive parts (validated task tables): ``push`` a part and
    get the (times, native inputs) of the frames that are final so far, ``finish`` for the rest. The posture (and
    a measured girdle) goes through ``motion.PostureStream``: the numbers of the whole task (docs/streaming.md)."""

    def __init__(self, options: Options):
        self.options = options
        self.frames = 0
        self._posture = None  # made on the first part: its columns depend on whether the girdle is measured
        self._girdle = False
        self._held = (np.zeros(0), np.zeros((0, nat.NIN)))  # times and inputs of frames the posture holds back

    def push(self, task: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
        time, inputs = task[TIME_COLUMN].to_numpy(), posture_and_load(task)
        girdle = measured_girdle(task)
        if self.frames == 0:
            self._girdle = girdle is not None
            if self.options.dynamics:
                periodic = PERIODIC + [False] * (nat.NGIRDLE if self._girdle else 0)
                self._posture = PostureStream(self.options.filter_cutoff_hz, periodic)
        self.frames += len(task)
        angles = inputs[:, : nat.NQ] if girdle is None else np.hstack([inputs[:, : nat.NQ], girdle])
        if self._posture is None:
            return time, self._assemble(inputs, angles, np.zeros_like(angles), np.zeros_like(angles))
        self._held = (np.concatenate([self._held[0], time]), np.concatenate([self._held[1], inputs]))
        return self._ready(*self._posture.push(time, angles))

    def finish(self) -> tuple[np.ndarray, np.ndarray]:
        if self._posture is None:
            return np.zeros(0), np.zeros((0, nat.NINPUT_DOUBLES))
        return self._ready(*self._posture.finish())

    def _ready(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(q)
        held_time, held_inputs = self._held
        time, inputs, self._held = held_time[:n], held_inputs[:n], (held_time[n:], held_inputs[n:])
        if self.frames > 1:
            # the task was checked against the supported ranges: what the low-pass's ringing pushes past a bound
            # (an arm resting at 0 deg elevation) is put back on it
            q = q.copy()
            q[:, : nat.NQ] = np.clip(q[:, : nat.NQ], POSTURE_MIN, POSTURE_MAX)
        return time, self._assemble(inputs, q, qd, qdd)

    def _assemble(self, inputs, angles, rates, accelerations) -> np.ndarray:
        """The native input rows: posture (angles' first NQ columns) and load, their rates, then the girdle."""
        n, q = len(inputs), nat.NQ
        x = np.zeros((n, nat.NINPUT_DOUBLES))
        x[:, : nat.NIN] = inputs
        x[:, :q] = angles[:, :q]
        x[:, nat.NIN : nat.NIN + q] = rates[:, :q]
        x[:, nat.NIN + q : nat.NIN + 2 * q] = accelerations[:, :q]
        if self._girdle:
            g, k = nat.GIRDLE_INPUT, nat.NGIRDLE
            x[:, g : g + k], x[:, g + k : g + 2 * k], x[:, g + 2 * k : g + 3 * k] = (
                angles[:, q:],
                rates[:, q:],
                accelerations[:, q:],
            )
            x[:, nat.GIRDLE_MEASURED] = 1.0
        return x


def prepare_task(
    task: pd.DataFrame, options: Options | None, source: str = "task"
) -> tuple[pd.DataFrame, Options, np.ndarray]:
    """The subject-independent part of a run: the validated task (``task.checked_task``: a ValidatedTask is taken
    as it is), the options with the task's ``side`` applied (from its ``side`` column, when it has one) and the
    native inputs. A batch does this once per task."""
    task = checked_task(task, source)
    options = with_task_side(options or Options(), task)
    return task, options, core_inputs(task, options)


def with_task_side(options: Options, task: pd.DataFrame) -> Options:
    """``options`` with the side named in the task's ``side`` column, when it has one."""
    side = task_side(task)
    return dataclasses.replace(options, side=side) if side and side != options.side else options


def prepare(task: pd.DataFrame, subject: Subject, options: Options | None, source: str):
    """A validated task, the model for it (side from the task's ``side`` column when it has one) and its native
    inputs: what every whole-task run starts from."""
    task, options, x = prepare_task(task, options, source)
    return task, ShoulderModel(subject, options), x


def raise_for_bad_frames(
    model: ShoulderModel, x: np.ndarray, status: np.ndarray, source: str, first_row: int = 0
) -> None:
    """InputError naming the first frame the core discarded, with the core's message (``first_row``: the row of
    x[0] in the task)."""
    bad = np.flatnonzero(status >= nat.DISCARD)
    if len(bad):
        frame = int(bad[0])
        more = f" ({len(bad)} bad frames in all)" if len(bad) > 1 else ""
        raise InputError(model.frame_message(x[frame]) + more, source=f"{source} row {first_row + frame}")


def run_inputs(x: np.ndarray, subject: Subject, options: Options, source: str = "task", threads: int = 2) -> np.ndarray:
    """(n, NOUT) outputs in the result table's units (the columns of OUTPUT_COLUMNS) for the native inputs of
    ``prepare_task`` (``threads``: ShoulderModel's). Raises InputError naming the first discarded frame."""
    model = ShoulderModel(subject, options, threads)
    out, status = model.run(x)
    raise_for_bad_frames(model, x, status, source)
    return out * _FACTORS


def result_table(time: np.ndarray, outputs: np.ndarray) -> pd.DataFrame:
    """The result table of ``run_inputs`` outputs: ``time_s``, then OUTPUT_COLUMNS."""
    result = pd.DataFrame(outputs, columns=OUTPUT_COLUMNS)
    result[INTEGER_COLUMNS] = result[INTEGER_COLUMNS].astype(np.int64)
    result.insert(0, TIME_COLUMN, time)
    return result


def analyze(task: pd.DataFrame, subject: Subject, options: Options | None = None, source: str = "task") -> pd.DataFrame:
    """Run the model on every frame of ``task``.

    ``task``: a task table (SPEC 5.1; angles in degrees, loads in N and N m, global frame). ``options.side``
    is taken from the task's ``side`` column when it has one. Returns a DataFrame with ``time_s`` and every output
    of the core (units in the column names: _deg, _N, _Nm, _m). Raises InputError naming the first bad frame.
    """
    parts = list(analyze_chunks([task], subject, options, source))
    return parts[0] if len(parts) == 1 else pd.concat(parts, ignore_index=True)


def analyze_chunks(
    chunks: Iterable[pd.DataFrame],
    subject: Subject,
    options: Options | None = None,
    source: str = "task",
    header_lines: int | None = None,
    ignore_extra_columns: bool = False,
    threads: int = 2,
) -> Iterator[pd.DataFrame]:
    """``analyze`` for a task that arrives in consecutive parts (task tables, e.g. a long recording read a part
    at a time): the result table a part at a time, in order, one row per frame, with the numbers of the whole
    task (docs/streaming.md); memory holds a part, not the task. One model runs every part, so the solver's warm
    start carries over. Errors name the row in the whole task (the file line with ``header_lines``, as
    ``validate_task``, which ``ignore_extra_columns`` goes to); ``threads``: ShoulderModel's.

    The core runs a part in a thread of its own while the next part is read and checked and the last one's
    results are used (the native call releases the GIL): on two cores a long recording takes the core's time
    alone. When a later part cannot be read, the part in the core is still given before the error."""
    stream = model = None
    done = 0
    core = ThreadPoolExecutor(max_workers=1, thread_name_prefix="shoulder-fmu-core")
    running = None  # the part in the core
    try:
        for part in itertools.chain(validate_chunks(chunks, source, header_lines, ignore_extra_columns), [None]):
            if stream is None:  # the first part: the task's side, the model
                options = with_task_side(options or Options(), part)
                stream, model = InputStream(options), ShoulderModel(subject, options, threads)
            time, x = stream.push(part) if part is not None else stream.finish()
            if len(x):
                previous, running = running, None
                outputs = previous.outputs() if previous is not None else None  # raises for a discarded frame
                running = _CorePart(core.submit(model.run, x), model, time, x, done, source)
                done += len(x)
                if previous is not None:
                    yield result_table(previous.time, outputs)
        if running is not None:
            last, running = running, None
            yield result_table(last.time, last.outputs())
    except (Exception, KeyboardInterrupt):
        # an error reading a later part (or Ctrl-C): the frames the core has are given first, so that the caller
        # keeps every frame before the error, as when the parts ran one after the other
        if running is not None:
            last, running = running, None
            yield result_table(last.time, last.outputs())
        raise
    finally:
        core.shutdown(cancel_futures=True)


@dataclasses.dataclass
class _CorePart:
    """A part in the core: the future of ``model.run`` and what its results are checked and labelled with."""

    future: Future
    model: ShoulderModel
    time: np.ndarray
    x: np.ndarray
    first_row: int
    source: str

    def outputs(self) -> np.ndarray:
        """The part's outputs in the result table's units, once the core is done; InputError naming the first
        discarded frame."""
        out, status = self.future.result()
        raise_for_bad_frames(self.model, self.x, status, self.source, self.first_row)
        return out * _FACTORS
