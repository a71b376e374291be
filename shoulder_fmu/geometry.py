"""The shoulder geometry of a posture or a motion (docs/geometry.md): segment frames, joint centres, the girdle
posture the rhythm gives, muscle paths, lengths and moment arms, computed by the native core in one call.

    >>> g = shoulder_fmu.geometry.compute(task, Subject.percentile("50M"))
    >>> g.joint_centres()          # time_s, sc_x_m ... wrist_z_m
    >>> g.moment_arms("gh")        # per muscle, the r x u vector about the GH centre, m
    >>> g.paths(0)                 # {muscle: (k, 3) polyline} of frame 0, for drawing

Arrays are global (+x right, +y forward, +z up), SI units; for the left side the mirror image of the right.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Iterable, Sequence

import numpy as np
import pandas as pd

from shoulder_fmu import _native as nat
from shoulder_fmu.analysis import InputStream, prepare, raise_for_bad_frames, with_task_side
from shoulder_fmu.errors import InputError
from shoulder_fmu.model import Options, ShoulderModel
from shoulder_fmu.subject import Subject
from shoulder_fmu.task import TIME_COLUMN

JOINT_CENTRES = ("sc", "ac", "gh", "elbow", "wrist")


@dataclasses.dataclass(frozen=True)
class Geometry:
    """Per-frame geometry of a task: ``frames`` is a structured array (one record per frame) with the fields of
    ``_native.GEOMETRY_DTYPE`` (``body_R``, ``muscle_path``, ``moment_arm``, ...; see ``field_descriptions``)."""

    time_s: np.ndarray
    frames: np.ndarray

    def __getitem__(self, field: str) -> np.ndarray:
        """One field for all frames, shape (n, ...)."""
        return self.frames[field]

    @staticmethod
    def field_descriptions() -> dict[str, str]:
        return dict(nat.GEOMETRY_FIELDS)

    def joint_centres(self) -> pd.DataFrame:
        """SC, AC, GH, elbow and wrist centres, m."""
        columns = {TIME_COLUMN: self.time_s}
        for joint in JOINT_CENTRES:
            for k, axis in enumerate("xyz"):
                columns[f"{joint}_{axis}_m"] = self.frames[joint][:, k]
        return pd.DataFrame(columns)

    def girdle_angles(self) -> pd.DataFrame:
        """The girdle posture (after the ribcage correction), thorax-relative ISB angles in degrees."""
        columns = {TIME_COLUMN: self.time_s}
        for k, name in enumerate(nat.GIRDLE_ANGLES):
            columns[f"{name}_deg"] = np.degrees(self.frames["girdle"][:, k])
        return pd.DataFrame(columns)

    def muscle_lengths(self) -> pd.DataFrame:
        """Path length of every element, m."""
        lengths = pd.DataFrame(self.frames["muscle_length"], columns=[f"{m}_length_m" for m in nat.MUSCLES])
        lengths.insert(0, TIME_COLUMN, self.time_s)
        return lengths

    def moment_arms(self, articulation: str) -> pd.DataFrame:
        """Moment arm vectors r x u (m, global) of every element about ``articulation`` (sc, ac, gh or elbow),
        zero for elements that do not cross it. For a small rotation of the distal side by an angle about the unit
        axis a through the joint centre, the element's length changes by -(r x u) . a per radian."""
        if articulation not in nat.ARTICULATIONS:
            raise InputError(
                f"articulation {articulation!r}: expected one of {', '.join(nat.ARTICULATIONS)}", field="articulation"
            )
        arms = self.frames["moment_arm"][:, :, nat.ARTICULATIONS.index(articulation), :]
        columns = {TIME_COLUMN: self.time_s}
        for i, muscle in enumerate(nat.MUSCLES):
            for k, axis in enumerate("xyz"):
                columns[f"{muscle}_{axis}_m"] = arms[:, i, k]
        return pd.DataFrame(columns)

    def paths(self, frame: int) -> dict[str, np.ndarray]:
        """The line of action of every element in one frame, as a (k, 3) polyline from origin to insertion."""
        record = self.frames[frame]
        return {m: record["muscle_path"][i, : record["muscle_npath"][i]].copy() for i, m in enumerate(nat.MUSCLES)}


def compute(
    task: pd.DataFrame,
    subject: Subject,
    options: Options | None = None,
    source: str = "task",
    frames: Sequence[int] | None = None,
) -> Geometry:
    """The geometry of every frame of a task table (SPEC 5.1; a one-row table is a posture), or of the ``frames``
    given (indices, in order; a frame's record is 20 kB, so a long recording's geometry is computed where it is
    needed). With dynamics on (the default) a recording is filtered and differentiated as in ``analyze``, and
    ``body_omega`` holds the segments' angular velocities. Raises InputError naming the first frame the core
    cannot compute."""
    from shoulder_fmu.task import checked_task

    if frames is None:
        task, model, x = prepare(task, subject, options, source)
        return of_inputs(model, x, task[TIME_COLUMN].to_numpy(), np.arange(len(x)), source)
    task = checked_task(task, source)
    frames = np.unique(np.asarray(frames, int))
    if len(frames) and not 0 <= frames[0] <= frames[-1] < len(task):
        raise InputError(f"frames {frames[0]}-{frames[-1]}: expected indices below {len(task)}", field="frames")
    options = with_task_side(options or Options(), task)
    time, x = frame_inputs([task], options, frames)
    return of_inputs(ShoulderModel(subject, options), x, time, frames, source)


def frame_inputs(parts: Iterable[pd.DataFrame], options: Options, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(times, native inputs) of the ``frames`` (indices, increasing) of a task that comes in consecutive parts
    (validated task tables): those of the whole task (filtered when dynamics is on, ``analysis.InputStream``),
    computed at most PART_ROWS frames at a time: a task in memory gives the numbers of the same task read in parts
    of PART_ROWS, bit for bit."""
    from shoulder_fmu.task import PART_ROWS

    slices = (part.iloc[s : s + PART_ROWS] for part in parts for s in range(0, len(part), PART_ROWS))
    stream, kept, done = InputStream(options), [], 0
    for piece in itertools.chain(slices, [None]):
        time, x = stream.push(piece) if piece is not None else stream.finish()
        inside = frames[(frames >= done) & (frames < done + len(x))] - done
        kept.append((time[inside], x[inside]))
        done += len(x)
    return np.concatenate([t for t, _ in kept]), np.concatenate([x for _, x in kept])


def of_inputs(model: ShoulderModel, x: np.ndarray, time_s: np.ndarray, rows: np.ndarray, source: str) -> Geometry:
    """The geometry of the native inputs ``x`` (of the task's frames ``rows``, at ``time_s``) by ``model``;
    InputError naming the first frame the core cannot compute."""
    _, status, geometry = model.run_geometry(x)
    bad = np.flatnonzero(status >= nat.DISCARD)
    if len(bad):
        first = int(bad[0])
        raise_for_bad_frames(model, x[first:], status[first:], source, int(rows[first]))
    return Geometry(time_s, geometry)
