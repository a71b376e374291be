"""What a user is told after a run (``shoulder-fmu analyze``, ``batch``): the frames analysed, the frames beyond
the worker's capacity and where they are, the most loaded muscle, the peak GH force and the lowest stability
margin. From the outputs of the core or a result table, whole or in consecutive chunks combined with ``then`` (a
long recording analysed in parts).

    >>> s = RunSummary.of_table(result)
    >>> print("\\n".join(s.lines()))
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd

from shoulder_fmu import _native as nat
from shoulder_fmu.analysis import OUTPUT_COLUMNS

_COLUMN = {c: i for i, c in enumerate(OUTPUT_COLUMNS)}
_ACTIVATIONS = np.array([_COLUMN[f"activation_{m}"] for m in nat.MUSCLES])
#: A frame's GH force is inside the stability cone when its margin is at least -MARGIN_TOLERANCE: the cone is a
#: constraint of the optimisation, met to the solver's tolerance (docs/force.md), so -1e-12 is on the cone.
MARGIN_TOLERANCE = 1e-6
#: Ranges of frames beyond capacity named in the summary line; the rest are counted.
SHOWN_RANGES = 4


def display_name(element: str) -> str:
    """'middle_deltoid' -> 'middle deltoid', 'trapezius_1' -> 'trapezius I' (the paper's numbering)."""
    words = element.split("_")
    if words[-1].isdigit():
        words[-1] = ("I", "II", "III", "IV")[int(words[-1]) - 1]
    return " ".join(words)


@dataclasses.dataclass(frozen=True)
class RunSummary:
    """The summary of a run's frames. ``exceeded``: runs of consecutive frames beyond capacity as (first frame,
    last frame, first time s, last time s); ``unsolved``: frames whose solver did not converge (solver_status not
    0); peaks with the time they occur (activation 1 = 100 % of capacity)."""

    frames: int
    first_time_s: float
    last_time_s: float
    exceeded: tuple[tuple[int, int, float, float], ...]
    unsolved: int
    peak_activation: float
    peak_muscle: str
    peak_time_s: float
    max_gh_force_N: float
    max_gh_time_s: float
    min_stability_margin: float
    min_margin_time_s: float
    max_equilibrium_residual_N: float

    @classmethod
    def of_outputs(cls, outputs: np.ndarray, times: np.ndarray, first_frame: int = 0) -> RunSummary:
        """From (n >= 1, NOUT) outputs in table units (the columns of ``analysis.OUTPUT_COLUMNS``) at ``times``;
        ``first_frame``: the index of the first row in the whole run (for chunks)."""
        times = np.asarray(times, dtype=float)
        activations = outputs[:, _ACTIVATIONS]
        frame, muscle = np.unravel_index(int(np.argmax(activations)), activations.shape)
        gh, margin = outputs[:, _COLUMN["gh_force_N"]], outputs[:, _COLUMN["gh_stability_margin"]]
        g, m = int(np.argmax(gh)), int(np.argmin(margin))
        beyond = np.flatnonzero(outputs[:, _COLUMN["capacity_exceeded"]] > 0.5)
        starts = beyond[np.r_[True, np.diff(beyond) > 1]] if len(beyond) else beyond
        ends = beyond[np.r_[np.diff(beyond) > 1, True]] if len(beyond) else beyond
        return cls(
            frames=len(outputs),
            first_time_s=float(times[0]),
            last_time_s=float(times[-1]),
            exceeded=tuple(
                (int(a) + first_frame, int(b) + first_frame, float(times[a]), float(times[b]))
                for a, b in zip(starts, ends)
            ),
            unsolved=int(np.count_nonzero(outputs[:, _COLUMN["solver_status"]] != 0)),
            peak_activation=float(activations[frame, muscle]),
            peak_muscle=nat.MUSCLES[muscle],
            peak_time_s=float(times[frame]),
            max_gh_force_N=float(gh[g]),
            max_gh_time_s=float(times[g]),
            min_stability_margin=float(margin[m]),
            min_margin_time_s=float(times[m]),
            max_equilibrium_residual_N=float(outputs[:, _COLUMN["equilibrium_residual_N"]].max()),
        )

    @classmethod
    def of_table(cls, result: pd.DataFrame, first_frame: int = 0) -> RunSummary:
        """From a result table of ``analyze`` (time_s and the output columns)."""
        return cls.of_outputs(result[OUTPUT_COLUMNS].to_numpy(dtype=float), result["time_s"].to_numpy(), first_frame)

    @classmethod
    def adding(cls, summary: RunSummary | None, part: pd.DataFrame) -> RunSummary:
        """``summary`` (None before the first part) followed by the result table ``part``, the next chunk."""
        later = cls.of_table(part, summary.frames if summary else 0)
        return later if summary is None else summary.then(later)

    def then(self, later: RunSummary) -> RunSummary:
        """The summary of this run's frames followed by ``later``'s (the next chunk; ties keep the earlier)."""
        exceeded = list(self.exceeded)
        for run in later.exceeded:
            if exceeded and exceeded[-1][1] + 1 == run[0]:  # a range across the chunk boundary
                exceeded[-1] = (exceeded[-1][0], run[1], exceeded[-1][2], run[3])
            else:
                exceeded.append(run)
        peak = self if self.peak_activation >= later.peak_activation else later
        gh = self if self.max_gh_force_N >= later.max_gh_force_N else later
        margin = self if self.min_stability_margin <= later.min_stability_margin else later
        return RunSummary(
            frames=self.frames + later.frames,
            first_time_s=self.first_time_s,
            last_time_s=later.last_time_s,
            exceeded=tuple(exceeded),
            unsolved=self.unsolved + later.unsolved,
            peak_activation=peak.peak_activation,
            peak_muscle=peak.peak_muscle,
            peak_time_s=peak.peak_time_s,
            max_gh_force_N=gh.max_gh_force_N,
            max_gh_time_s=gh.max_gh_time_s,
            min_stability_margin=margin.min_stability_margin,
            min_margin_time_s=margin.min_margin_time_s,
            max_equilibrium_residual_N=max(self.max_equilibrium_residual_N, later.max_equilibrium_residual_N),
        )

    @property
    def exceeded_frames(self) -> int:
        return sum(last - first + 1 for first, last, _, _ in self.exceeded)

    def exceeded_where(self) -> str:
        """'t = 4.00-5.00 s (frames 4-5), t = 7.00 s (frame 7)' for the first SHOWN_RANGES ranges."""
        parts = [
            f"t = {a_t:.2f} s (frame {a})" if a == b else f"t = {a_t:.2f}–{b_t:.2f} s (frames {a}–{b})"
            for a, b, a_t, b_t in self.exceeded[:SHOWN_RANGES]
        ]
        more = len(self.exceeded) - SHOWN_RANGES
        return ", ".join(parts) + (f" and {more} more ranges" if more > 0 else "")

    def lines(self) -> list[str]:
        """The summary as lines for the terminal."""
        inside = self.min_stability_margin >= -MARGIN_TOLERANCE
        lines = [
            f"frames analysed: {self.frames} (t = {self.first_time_s:.2f}–{self.last_time_s:.2f} s)",
            f"beyond the worker's capacity: {self.exceeded_frames} of {self.frames} frames, {self.exceeded_where()}"
            if self.exceeded
            else "beyond the worker's capacity: no frame",
            f"most loaded muscle: {display_name(self.peak_muscle)}, {100 * self.peak_activation:.1f} % of "
            f"capacity at t = {self.peak_time_s:.2f} s",
            f"peak GH contact force: {self.max_gh_force_N:.0f} N at t = {self.max_gh_time_s:.2f} s",
            f"lowest GH stability margin: {self.min_stability_margin:.2f} at t = {self.min_margin_time_s:.2f} s "
            + ("(inside the stability cone)" if inside else "(OUTSIDE the stability cone: dislocation risk)"),
        ]
        if self.unsolved:
            lines.append(f"frames where the solver did not converge: {self.unsolved} (solver_status column)")
        return lines

    def warnings(self) -> list[str]:
        """What must not pass unnoticed: frames beyond capacity (their forces exceed the muscles' maxima)."""
        if not self.exceeded:
            return []
        return [
            f"{self.exceeded_frames} of {self.frames} frames beyond the worker's capacity, {self.exceeded_where()}:"
            " solved without the muscles' force limits, so activations there exceed 100 % (capacity_exceeded "
            "column)"
        ]


def batch_lines(index: pd.DataFrame) -> list[str]:
    """The summary of a batch over its index (one row per run with the per-run summary columns of the batch):
    the runs beyond capacity, and the run with the most loaded muscle, the peak GH force and the lowest margin."""
    ok = index[index.status == "ok"]
    if len(ok) == 0:
        return []

    def run(row) -> str:
        return f"task {row.task}, subject {row.subject}"

    beyond = ok[ok.capacity_exceeded_frames > 0]
    lines = [f"frames analysed: {int(ok.frames.sum())} in {len(ok)} runs"]
    if len(beyond):
        shown = ", ".join(
            f"{run(r)} ({r.capacity_exceeded_frames} of {r.frames} frames)"
            for r in beyond.head(SHOWN_RANGES).itertuples()
        )
        more = len(beyond) - SHOWN_RANGES
        lines.append(
            f"runs beyond the worker's capacity: {len(beyond)} of {len(ok)}: {shown}"
            + (f" and {more} more (index capacity_exceeded_frames)" if more > 0 else "")
        )
    else:
        lines.append("runs beyond the worker's capacity: none")
    peak = ok.loc[ok.peak_activation.idxmax()]
    gh = ok.loc[ok.max_gh_force_N.idxmax()]
    margin = ok.loc[ok.min_stability_margin.idxmin()]
    lines += [
        f"most loaded muscle: {display_name(peak.peak_muscle)}, {100 * peak.peak_activation:.1f} % of capacity "
        f"({run(peak)}, t = {peak.peak_time_s:.2f} s)",
        f"peak GH contact force: {gh.max_gh_force_N:.0f} N ({run(gh)})",
        f"lowest GH stability margin: {margin.min_stability_margin:.2f} ({run(margin)}"
        + (")" if margin.min_stability_margin >= -MARGIN_TOLERANCE else "; OUTSIDE the stability cone)"),
    ]
    return lines
