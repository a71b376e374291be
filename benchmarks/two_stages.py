"""``ShoulderModel.run`` (the core's two stages in two threads) against ``sm_run`` (one thread) on the same frames,
side by side in alternation: wall and CPU time per frame, median of the pairs, and their ratio.

    .venv/bin/python benchmarks/two_stages.py [--frames 20000] [--pairs 7]

The frames are the long recording's (benchmarks/long_recording.py: a never-still shift, dynamics on), through
one model each run, its warm starts carried from frame to frame. Two threads gain only when the machine has a
core to spare: the load average is printed before and after.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

import numpy as np

import shoulder_fmu as sf
from shoulder_fmu import _native as nat
from shoulder_fmu.analysis import prepare_task
from shoulder_fmu.model import ShoulderModel

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from long_recording import shift_motion  # noqa: E402


def one_thread(model: ShoulderModel, x: np.ndarray) -> None:
    out, status = np.zeros((len(x), nat.NOUT)), np.zeros(len(x), dtype=np.intc)
    nat.sm_run(model._model, model._data, len(x), nat.as_double_ptr(x), nat.as_double_ptr(out), nat.as_int_ptr(status))


def two_stages(model: ShoulderModel, x: np.ndarray) -> None:
    model.run(x)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=20_000)
    parser.add_argument("--pairs", type=int, default=7)
    args = parser.parse_args()
    task, options, x = prepare_task(shift_motion(0, args.frames), sf.Options())
    subject = sf.Subject.percentile("50M")
    print(f"load average at the start: {' '.join(f'{v:.2f}' for v in os.getloadavg())}; {len(x):,} frames")
    times = {one_thread: [], two_stages: []}
    for _ in range(args.pairs):
        for run in times:
            model = ShoulderModel(subject, options)
            wall, cpu = time.perf_counter(), time.process_time()
            run(model, x)
            times[run].append((time.perf_counter() - wall, time.process_time() - cpu))
    ratios = [b[0] / a[0] for a, b in zip(times[one_thread], times[two_stages])]
    for run, measured in times.items():
        wall, cpu = np.median(measured, axis=0) / len(x) * 1e6
        print(f"{run.__name__:>10}: {wall:6.1f} us wall, {cpu:6.1f} us CPU per frame (median of {args.pairs})")
    print(f"two stages / one thread, wall: median {np.median(ratios):.2f} (pairs {min(ratios):.2f}-{max(ratios):.2f})")
    print(f"load average at the end: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
