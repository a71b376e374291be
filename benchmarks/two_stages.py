"""``ShoulderModel.run`` (the core's two stages, in two threads and in one) against ``sm_run`` on the same frames,
side by side in alternation: wall and CPU time per frame, medians, and the ratios to ``sm_run``.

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


def sm_run(model: ShoulderModel, x: np.ndarray) -> None:
    out, status = np.zeros((len(x), nat.NOUT)), np.zeros(len(x), dtype=np.intc)
    nat.sm_run(model._model, model._data, len(x), nat.as_double_ptr(x), nat.as_double_ptr(out), nat.as_int_ptr(status))


def stages_in_one_thread(model: ShoulderModel, x: np.ndarray) -> None:
    model.threads = 1
    model.run(x)


def stages_in_two_threads(model: ShoulderModel, x: np.ndarray) -> None:
    model.run(x)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=20_000)
    parser.add_argument("--pairs", type=int, default=7, help="rounds of the three, in alternation")
    args = parser.parse_args()
    task, options, x = prepare_task(shift_motion(0, args.frames), sf.Options())
    subject = sf.Subject.percentile("50M")
    print(f"load average at the start: {' '.join(f'{v:.2f}' for v in os.getloadavg())}; {len(x):,} frames")
    times = {sm_run: [], stages_in_one_thread: [], stages_in_two_threads: []}
    for _ in range(args.pairs):
        for run in times:
            model = ShoulderModel(subject, options)
            wall, cpu = time.perf_counter(), time.process_time()
            run(model, x)
            times[run].append((time.perf_counter() - wall, time.process_time() - cpu))
    for run, measured in times.items():
        wall, cpu = np.median(measured, axis=0) / len(x) * 1e6
        ratios = [b[0] / a[0] for a, b in zip(times[sm_run], measured)]
        print(
            f"{run.__name__:>22}: {wall:6.1f} us wall, {cpu:6.1f} us CPU per frame (median of {args.pairs}); "
            f"wall / sm_run's: median {np.median(ratios):.2f} (runs {min(ratios):.2f}-{max(ratios):.2f})"
        )
    print(f"load average at the end: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
