"""Memory per frame of the readers a long recording goes through (issue 18, docs/streaming.md "Read whole"): TRC
and C3D marker files, a Process Simulate joint-angle table ("ps": the coordinates below in radians) and an OpenSim
.mot of joint coordinates through the shipped joint mapping, read whole (``read_task_any``) and, for the .mot, a
part at a time (``open_task``, every part validated).

    .venv/bin/python benchmarks/reader_memory.py --frames 20000 60000

Each read runs in a new process (and so does the writing of the files: a process starts with the peak resident
set size of the one it was forked from); its memory is the maximum resident set size after the read less before
it (the imports done), and the memory per frame the slope between the lengths. The C3D reader runs ezc3d in a child
process of its own: its peak is given too ("child MiB"). The marker files are the pyomeca box-handling trial (51
markers, data/motion/pyomeca_box_handling/markers.trc) tiled to the length; the .mot has the ten coordinates the
shipped mapping reads for the right arm, moving. (ezc3d writes at most 65,535 frames.)
"""

from __future__ import annotations

import argparse
import pathlib
import resource
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
TRIAL = REPO / "data" / "motion" / "pyomeca_box_handling" / "markers.trc"
READS = ("trc whole", "c3d whole", "ps whole", "mot whole", "mot in parts")


def write_files(folder: pathlib.Path, frames: int) -> None:
    import numpy as np
    import pandas as pd

    from shoulder_fmu.formats.c3d import write_c3d
    from shoulder_fmu.formats.mapping import DEFAULT_MAPPING, load_mapping
    from shoulder_fmu.formats.markers import Markers
    from shoulder_fmu.formats.trc import read_trc, write_trc
    from shoulder_fmu.writers import TableWriter

    trial = read_trc(TRIAL)
    positions = np.tile(trial.positions, (-(-frames // len(trial.time)), 1, 1))[:frames]
    markers = Markers(trial.names, np.arange(frames) / trial.rate, positions, trial.rate)
    write_trc(markers, folder / f"{frames}.trc")
    write_c3d(markers, folder / f"{frames}.c3d")
    t = np.arange(frames) / 100.0
    sources = sorted(load_mapping(DEFAULT_MAPPING).sources("right"))
    coordinates = pd.DataFrame({"time_s": t, **{s: 20 + 15 * np.sin(t / (k + 1)) for k, s in enumerate(sources)}})
    with TableWriter(folder / f"{frames}.mot") as out:
        for start in range(0, frames, 100_000):
            out.write(coordinates.iloc[start : start + 100_000])
    joint_angles = coordinates.rename(columns={s: f"{s}_rad" for s in sources})  # Process Simulate: radians
    joint_angles[[f"{s}_rad" for s in sources]] = np.radians(joint_angles[[f"{s}_rad" for s in sources]])
    joint_angles.to_csv(folder / f"{frames}.ps", index=False, float_format="%.9g")


def measure(folder: pathlib.Path, frames: int, read: str) -> None:
    """In this process: one read, printed as 'frames MiB child-MiB seconds'."""
    from shoulder_fmu.formats import open_task, read_task_any
    from shoulder_fmu.formats.mapping import DEFAULT_MAPPING
    from shoulder_fmu.task import validate_chunks

    kind, how = read.split(" ", 1)
    path = folder / f"{frames}.{kind}"
    mapping = DEFAULT_MAPPING if kind in ("mot", "ps") else None
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    start = time.perf_counter()
    if how == "whole":
        count = len(read_task_any(path, "process-simulate" if kind == "ps" else None, mapping=mapping).task)
    else:
        parts = open_task(path, mapping=mapping)
        count = sum(len(part) for part in validate_chunks(parts, str(path), parts.header_lines))
    seconds = time.perf_counter() - start
    mib = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
    print(count, mib, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024, seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, nargs="+", default=[20_000, 60_000])
    parser.add_argument("--measure", nargs=3, help=argparse.SUPPRESS)  # folder, frames, read: a child process
    parser.add_argument("--write", nargs=2, help=argparse.SUPPRESS)  # folder, frames: a child process
    args = parser.parse_args()
    if args.measure:
        measure(pathlib.Path(args.measure[0]), int(args.measure[1]), args.measure[2])
        return
    if args.write:
        write_files(pathlib.Path(args.write[0]), int(args.write[1]))
        return
    with tempfile.TemporaryDirectory() as tmp:
        folder = pathlib.Path(tmp)
        for frames in args.frames:
            subprocess.run([sys.executable, __file__, "--write", str(folder), str(frames)], check=True)
        print(f"{'read':14} {'frames':>9} {'file B/frame':>12} {'MiB':>8} {'child MiB':>9} {'s':>7} {'frames/s':>9}")
        for read in READS:
            points = []
            for frames in args.frames:
                child = [sys.executable, __file__, "--measure", str(folder), str(frames), read]
                done = subprocess.run(child, check=True, capture_output=True, text=True)
                count, mib, child_mib, seconds = map(float, done.stdout.split())
                size = (folder / f"{frames}.{read.split()[0]}").stat().st_size / frames
                print(
                    f"{read:14} {int(count):9,} {size:12,.0f} {mib:8.1f} {child_mib:9.1f} {seconds:7.2f} "
                    f"{count / seconds:9,.0f}"
                )
                points.append((frames, mib, child_mib))
            (n0, m0, c0), (n1, m1, c1) = points[0], points[-1]
            if n1 > n0:
                kib = 1024 / 1000 * 1024 / (n1 - n0)
                print(f"{read:14} per frame: {(m1 - m0) * kib:.2f} kB, child {(c1 - c0) * kib:.2f} kB")


if __name__ == "__main__":
    main()
