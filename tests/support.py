"""Helpers shared by the tests: the reference data folder, a task builder, a Dask cluster on loopback and a text
stream that keeps what is written to it (stderr, or a terminal)."""

import contextlib
import pathlib

import numpy as np
import pandas as pd

from shoulder_fmu.task import INPUT_COLUMNS

REPO = pathlib.Path(__file__).resolve().parents[1]
DATA = REPO / "data"


class TextStream:
    """A stream that keeps what is written to it (``text``); ``terminal``: it says it is a terminal (isatty)."""

    def __init__(self, terminal: bool = False):
        self.text, self.terminal = "", terminal

    def write(self, s):
        self.text += s

    def flush(self):
        pass

    def isatty(self):
        return self.terminal


def make_task(n: int = 1, dt: float = 0.01, **columns) -> pd.DataFrame:
    """A task table of n frames; columns given as scalars or arrays (task units: deg, N, N m)."""
    table = pd.DataFrame({"time_s": np.arange(n) * dt})
    for c in INPUT_COLUMNS:
        table[c] = 0.0
    for name, value in columns.items():
        table[name] = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    return table


@contextlib.contextmanager
def dask_cluster(workers: int = 2):
    """A Dask LocalCluster of single-threaded worker processes on loopback, and a client connected to it."""
    import distributed

    with distributed.LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=40,
    ) as cluster:
        with distributed.Client(cluster) as client:
            yield cluster, client


def posed_frames(row: dict, side: str = "right") -> dict:
    """Segment frames (thorax, humerus, forearm, hand; model global axes, a left arm's as the mirrored right arm
    the model computes) for a row of task angles in degrees, by shoulder_fmu.kinematics.posture_frames."""
    from shoulder_fmu import kinematics as kin

    rad = {k: np.radians(v) for k, v in row.items() if k.endswith("_deg")}
    bend, axial = rad["trunk_lateral_bend_deg"], rad["trunk_axial_rotation_deg"]
    if side == "left":
        bend, axial = -bend, -axial
    return kin.posture_frames(
        (rad["trunk_flexion_deg"], bend, axial),
        (rad["shoulder_plane_of_elevation_deg"], rad["shoulder_elevation_deg"], rad["shoulder_axial_rotation_deg"]),
        rad["elbow_flexion_deg"],
        rad["forearm_pronation_deg"],
        (rad["wrist_flexion_deg"], rad["wrist_deviation_deg"]),
    )


def thorax_landmarks(thorax: np.ndarray) -> dict:
    """IJ, C7, PX, T8 and the GH centre (m, global) placed on a thorax frame, IJ at 1.4 m."""
    ij = np.array([0.0, 0.0, 1.4])
    c7 = ij - 0.15 * thorax[:, 0] + 0.02 * thorax[:, 1]
    return {
        "IJ": ij,
        "C7": c7,
        "PX": ij - 0.18 * thorax[:, 1],
        "T8": c7 - 0.18 * thorax[:, 1],
        "GH": ij + thorax @ [-0.03, -0.04, 0.17],
    }
