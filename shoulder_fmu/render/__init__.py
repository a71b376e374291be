"""Off-screen pictures of the shoulder model (docs/report.md): bones posed on the model's segment frames, the
38 lines of action coloured by activation, the GH contact force in its stability cone.

    >>> from shoulder_fmu import render
    >>> states = render.frame_states(task, subject, options, result)   # one FrameState per task frame
    >>> with render.Renderer(states.fit_frame) as r:
    ...     image = r.figure(states[0], ("front", "side", "top"), size=(800, 600)).image
    >>> render.write_png("renders/frame0.png", image)
"""

from __future__ import annotations

import pathlib
from collections.abc import Sequence

import numpy as np
import pandas as pd

from shoulder_fmu import _native as nat
from shoulder_fmu.errors import InputError
from shoulder_fmu.render.offscreen import OffscreenUnavailable
from shoulder_fmu.render.scene import (
    GH_ARROW_MAX_M,
    HAND_ARROW_MAX_M,
    VIEWS,
    Figure,
    FrameState,
    Renderer,
    arrow_scale,
    colormap_rgb,
)

__all__ = [
    "Figure",
    "FrameState",
    "FrameStates",
    "OffscreenUnavailable",
    "Renderer",
    "VIEWS",
    "colormap_rgb",
    "frame_states",
    "posed_states",
    "write_png",
]

ACTIVATION_COLUMNS = [f"activation_{m}" for m in nat.MUSCLES]
GH_FORCE_COLUMNS = ["gh_force_x_N", "gh_force_y_N", "gh_force_z_N"]
HAND_FORCE_COLUMNS = ["hand_force_x_N", "hand_force_y_N", "hand_force_z_N"]


class FrameStates(list):
    """The FrameStates of a task, with ``fit_frame`` (a geometry record to fit the bones on) and ``time_s``."""

    def __init__(self, states, fit_frame, time_s):
        super().__init__(states)
        self.fit_frame = fit_frame
        self.time_s = np.asarray(time_s)


def _finite_columns(table: pd.DataFrame, columns: list[str], source: str) -> np.ndarray:
    values = table[columns].to_numpy(dtype=float)
    bad = np.argwhere(~np.isfinite(values))
    if len(bad):
        row, col = bad[0]
        raise InputError("NaN or infinite value: expected a number", source=f"{source} row {row}", field=columns[col])
    return values


def frame_states(
    task: pd.DataFrame,
    subject,
    options=None,
    result: pd.DataFrame | None = None,
    source: str = "task",
    frames: Sequence[int] | None = None,
) -> FrameStates:
    """What to draw for every frame of ``task`` (a task table, validated here unless it is a ValidatedTask:
    ``task.checked_task``, which it passes to ``geometry.compute``), or for the ``frames`` given (indices: a
    long recording's geometry is computed only where it is drawn): the geometry from the core for
    ``subject`` and ``options``, the activations and GH force from ``result`` when it has them (a result table
    of the same frames; None: bones and lines of action only). The bones are fitted on the task's first frame."""
    from shoulder_fmu import geometry
    from shoulder_fmu.model import Options
    from shoulder_fmu.task import checked_task, task_side

    options = options or Options()
    task = checked_task(task, source)
    if frames is None:
        g = geometry.compute(task, subject, options, source=source)
        drawn, records, time_s = np.arange(len(task)), g.frames, g.time_s
    else:
        drawn = np.asarray(frames, int)
        computed = np.unique([0, *drawn])  # frame 0 for the fit
        g = geometry.compute(task, subject, options, source=source, frames=computed)
        which = np.searchsorted(computed, drawn)
        records, time_s = g.frames[which], g.time_s[which]
    hand_force = task[HAND_FORCE_COLUMNS].to_numpy(dtype=float)
    activation = gh_force = None
    if result is not None:
        if len(result) != len(task):
            raise InputError(
                f"{len(result)} result rows for {len(task)} task frames: expected one row per frame", source=source
            )
        if set(ACTIVATION_COLUMNS) <= set(result.columns):
            activation = _finite_columns(result, ACTIVATION_COLUMNS, "results")[drawn]
        if set(GH_FORCE_COLUMNS) <= set(result.columns):
            gh_force = _finite_columns(result, GH_FORCE_COLUMNS, "results")
    # one arrow scale for the task: its largest GH force and hand load are drawn at their full length
    arrows = (
        arrow_scale(0.0 if gh_force is None else np.linalg.norm(gh_force, axis=1).max(), GH_ARROW_MAX_M),
        arrow_scale(np.linalg.norm(hand_force, axis=1).max(), HAND_ARROW_MAX_M),
    )
    side = task_side(task) or options.side
    gh_force = None if gh_force is None else gh_force[drawn]
    states = posed_states(records, hand_force[drawn], subject, options, side, arrows, activation, gh_force)
    return FrameStates(states, g.frames[0], time_s)


def posed_states(
    records: np.ndarray,
    hand_force: np.ndarray,
    subject,
    options,
    side: str,
    arrows: tuple[float, float],
    activation: np.ndarray | None = None,
    gh_force: np.ndarray | None = None,
) -> list[FrameState]:
    """A FrameState of each geometry record (``geometry.Geometry.frames``) with its frame's hand force (n, 3) and,
    when given, its activations (n, 38) and GH force (n, 3), drawn on ``side``; ``arrows``: the GH and the hand
    arrows' scales, m per N (``scene.arrow_scale``: one for the task)."""
    from shoulder_fmu.model import ShoulderModel

    hand_length = float(ShoulderModel(subject, options).segments().loc["hand", "length_m"])
    hand = nat.BODIES.index("hand")
    states = []
    for k, f in enumerate(records):
        paths = tuple(f["muscle_path"][m, : f["muscle_npath"][m]] for m in range(len(nat.MUSCLES)))
        grip = f["body_p"][hand] - hand_length * f["body_R"][hand][:, 1]  # the core's grip centre (kinematics.c)
        states.append(
            FrameState(
                body_R=f["body_R"],
                body_p=f["body_p"],
                muscle_paths=paths,
                glenoid_R=f["glenoid_R"],
                glenoid_centre=f["glenoid_centre"],
                grip=grip,
                hand_force=hand_force[k],
                activation=None if activation is None else activation[k],
                gh_force=None if gh_force is None else gh_force[k],
                stability_multiplier=options.stability_multiplier,
                side=side,
                gh_arrow_m_per_N=arrows[0],
                hand_arrow_m_per_N=arrows[1],
            )
        )
    return states


def write_png(path: str | pathlib.Path, image: np.ndarray) -> pathlib.Path:
    """Write an RGB image as PNG, atomically (``writers.write_atomically``)."""
    from PIL import Image

    from shoulder_fmu.writers import write_atomically

    return write_atomically(
        path, lambda tmp: Image.fromarray(np.asarray(image, dtype=np.uint8)).save(tmp, format="PNG")
    )
