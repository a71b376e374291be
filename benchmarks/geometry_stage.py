"""Speed of the per-frame pipeline with the geometry module, measured side by side in one run (issue 3):

    .venv/bin/python benchmarks/geometry_stage.py [--frames 20000] [--repeats 9]

Random arm postures (plane -60..150 deg, elevation 0..160 deg, elbow 0..140 deg), one native batch call each:
static and dynamic frames through ``sm_run`` (kinematics, rhythm and ribcage, lines of action, external loads and
whatever later stages the core runs), and the same frames through ``sm_run_geometry`` (which also copies each
frame's geometry out, 20 kB). Prints the median frames per second over the repeats and the ratios.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from shoulder_fmu import _native as nat
from shoulder_fmu.model import Options, ShoulderModel
from shoulder_fmu.subject import Subject


def postures(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = np.zeros((n, nat.NINPUT_DOUBLES))
    q = {row["name"]: i for i, row in enumerate(nat.INPUTS[: nat.NQ])}
    x[:, q["shoulder_plane_of_elevation"]] = np.radians(rng.uniform(-60, 150, n))
    x[:, q["shoulder_elevation"]] = np.radians(rng.uniform(0, 160, n))
    x[:, q["elbow_flexion"]] = np.radians(rng.uniform(0, 140, n))
    x[:, nat.NIN : nat.NIN + nat.NQ] = rng.normal(0, 1, (n, nat.NQ)) * 0.5  # rates, used when dynamic
    return x


def median_rates(runs: dict, n: int, repeats: int) -> dict[str, float]:
    """Frames per second of each run, the repeats interleaved so that all see the same machine load."""
    times = {name: [] for name in runs}
    for _ in range(repeats):
        for name, run in runs.items():
            start = time.perf_counter()
            run()
            times[name].append(time.perf_counter() - start)
    return {name: n / statistics.median(t) for name, t in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=9)
    args = parser.parse_args()
    x = postures(args.frames)
    subject = Subject.percentile("50M")
    static, dynamic = ShoulderModel(subject, Options(dynamics=False)), ShoulderModel(subject, Options(dynamics=True))
    rates = median_rates(
        {
            "sm_run, static": lambda: static.run(x),
            "sm_run, dynamic": lambda: dynamic.run(x),
            "sm_run_geometry, dynamic": lambda: dynamic.run_geometry(x),
        },
        args.frames,
        args.repeats,
    )
    reference = rates["sm_run, dynamic"]
    print(f"{args.frames} random postures, median of {args.repeats} runs, one core")
    for name, rate in rates.items():
        print(
            f"  {name:26s} {rate:10.0f} frames/s   {1e6 / rate:6.1f} us/frame   x{rate / reference:.2f} of sm_run dynamic"
        )


if __name__ == "__main__":
    main()
