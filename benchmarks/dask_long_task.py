"""A long task through a Dask cluster (issue 18, docs/batch.md "Long tasks"): peak memory of the client and of
the worker, the task file read by the worker a part at a time (it sees the client's files) against the task sent
to it whole (a path it does not see: /proc/self/fd/N names each process's own open file N).

    .venv/bin/python benchmarks/dask_long_task.py --hours 0.5 1

Each run starts a new client process with its own LocalCluster of one single-threaded worker process; the
client's peak is its maximum resident set size (the scheduler runs in it), the worker's is asked of the worker
after the batch, both less their value before the batch. The task is benchmarks/long_recording.py's synthetic
100 Hz shift, one subject (50M), dynamics on, results written as Parquet.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import resource
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))


def peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def run(task: pathlib.Path, output: pathlib.Path, how: str) -> None:
    """In this process: one batch, printed as 'frames client-MiB worker-MiB seconds'."""
    import warnings

    import distributed

    from shoulder_fmu import batch

    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        path = task if how == "streamed" else pathlib.Path(f"/proc/self/fd/{os.open(task, os.O_RDONLY)}")
        (worker_before,) = client.run(peak_mib).values()
        client_before, start = peak_mib(), time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the whole task's warning that the worker does not see the file
            result = batch.run_batch(
                [batch.TaskSpec("shift", path)], batch.parse_subjects(["50M"]), None, output, client=client
            )
        seconds = time.perf_counter() - start
        (worker_after,) = client.run(peak_mib).values()
        (row,) = result.index.itertuples()
        assert row.status == "ok", row.error
        print(row.frames, peak_mib() - client_before, worker_after - worker_before, seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, nargs="+", default=[1.0])
    parser.add_argument("--run", nargs=3, help=argparse.SUPPRESS)  # task, output, how: a child process
    args = parser.parse_args()
    if args.run:
        run(pathlib.Path(args.run[0]), pathlib.Path(args.run[1]), args.run[2])
        return
    from long_recording import RATE_HZ, write_shift

    print(f"load average {os.getloadavg()[0]:.2f}")
    print(f"{'task':>10} {'how':>9} {'client MiB':>10} {'worker MiB':>10} {'s':>7}")
    with tempfile.TemporaryDirectory() as tmp:
        for hours in args.hours:
            task = pathlib.Path(tmp) / f"shift_{hours:g}h.csv"
            write_shift(task, round(hours * 3600 * RATE_HZ))
            for how in ("streamed", "whole"):
                child = [sys.executable, __file__, "--run", str(task), str(pathlib.Path(tmp) / how), how]
                done = subprocess.run(child, check=True, capture_output=True, text=True)
                frames, client, worker, seconds = map(float, done.stdout.split())
                print(f"{int(frames):10,} {how:>9} {client:10.0f} {worker:10.0f} {seconds:7.1f}")
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
