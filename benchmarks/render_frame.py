"""Time to picture one frame off-screen, measured side by side in one run (issue 7):

    .venv/bin/python benchmarks/render_frame.py [--frames 10] [--size 800x600]

For consecutive frames of a reach with a held load (after one warm-up frame: GL context, shaders, bone upload),
the median wall time of: the frame states (geometry of the whole task from the core, divided per frame), the
meshes built per frame (38 muscle tubes in one mesh, cone, arrows), one view, and the three-view picture with its
legend (front, side, top; what the report embeds). Also the one-time set-up (reading and fitting the bones) and
the ratios to the one-second budget of the issue. The OpenGL platform in use is printed (OSMesa or EGL).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time

import numpy as np
import pandas as pd

import shoulder_fmu as sf
from shoulder_fmu import render


def reach(frames: int) -> pd.DataFrame:
    t = np.arange(frames) / 20.0
    s = np.linspace(0.0, 1.0, frames)
    return pd.DataFrame(
        {
            "time_s": t,
            "shoulder_plane_of_elevation_deg": 70.0,
            "shoulder_elevation_deg": 10 + 80 * s,
            "elbow_flexion_deg": 90 - 70 * s,
            "hand_force_z_N": -40.0,
        }
    )


def median_ms(function, items) -> float:
    times = []
    for item in items:
        start = time.perf_counter()
        function(item)
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=10)
    parser.add_argument("--size", default="800x600")
    args = parser.parse_args()
    size = tuple(int(v) for v in args.size.split("x"))
    subject = sf.Subject.percentile("50M")
    task = reach(args.frames + 1)

    render.frame_states(task, subject)  # warm-up: the first call imports the geometry and solver modules
    start = time.perf_counter()
    states = render.frame_states(task, subject)
    states_ms = 1e3 * (time.perf_counter() - start) / len(task)
    rng = np.random.default_rng(0)
    states = [
        dataclasses.replace(s, activation=rng.uniform(0, 1, 38), gh_force=-400 * s.glenoid_R[:, 0]) for s in states
    ]

    start = time.perf_counter()
    renderer = render.Renderer(render.frame_states(task.iloc[:1], subject).fit_frame)
    setup_ms = 1e3 * (time.perf_counter() - start)
    renderer.figure(states[0], size=size)  # warm-up: contexts, shaders, bone meshes uploaded
    renderer.render(states[0], "front", size)
    frames = states[1:]

    mesh_ms = median_ms(renderer._content, frames)  # tubes, hand, cone, arrows and the points to frame
    view_ms = median_ms(lambda s: renderer.render(s, "front", size), frames)
    views_ms = median_ms(lambda s: renderer.figure(s, ("front", "side", "top"), size), frames)
    renderer.close()

    print(
        f"platform {os.environ.get('PYOPENGL_PLATFORM')}, {args.frames} frames, {size[0]}x{size[1]} pixels, "
        f"median per frame (ms):"
    )
    rows = [
        ("frame states (geometry, per frame)", states_ms),
        ("meshes built per frame", mesh_ms),
        ("one view", view_ms),
        ("three views + legend", views_ms),
    ]
    for name, ms in rows:
        print(f"  {name:38s} {ms:8.1f}   {ms / 1000:5.2f} of the 1 s budget")
    print(f"  {'one-time set-up (read and fit bones)':38s} {setup_ms:8.1f}")
    print(f"ratio three views / one view: {views_ms / view_ms:.2f}")


if __name__ == "__main__":
    main()
