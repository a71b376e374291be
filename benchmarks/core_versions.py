"""The native core of two versions side by side: the same frames (benchmarks/profile_frames.c: the shift of
long_recording.py, the reach, random postures) through each version's sm_run, built alike, run in alternation
so that the machine's load falls on both; CPU time of each run (getrusage of the child) and the median of the
pairs' ratios.

    .venv/bin/python benchmarks/core_versions.py a1dc51a HEAD [--pairs 9] [--motions shift reach random]

A version is any git revision of this repository (its shoulder_fmu/core, taken with git archive) or a folder
holding a core (include/ and src/). The frames come from this checkout's profile_frames.c, which needs only
the public API (shoulder.h), so older cores build with it too.
"""

from __future__ import annotations

import argparse
import pathlib
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile

import profile_core

ROOT = pathlib.Path(__file__).resolve().parents[1]
FRAMES = {"shift": 3000, "reach": 3000, "random": 1000}


def core_of(version: str, folder: pathlib.Path) -> pathlib.Path:
    """The core folder of a version: a folder as given, or a git revision's shoulder_fmu/core extracted."""
    given = pathlib.Path(version)
    if (given / "src").is_dir() and (given / "include").is_dir():
        return given
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", version, "shoulder_fmu/core"], capture_output=True, check=False
    )
    if archive.returncode != 0:
        sys.exit(f"core_versions: {version} is neither a core folder nor a git revision of {ROOT}")
    target = folder / version.replace("/", "_")
    target.mkdir()
    subprocess.run(["tar", "-x", "-C", str(target)], input=archive.stdout, check=True)
    return target / "shoulder_fmu" / "core"


def cpu_seconds(command: list[str]) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(command, stdout=subprocess.DEVNULL, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return after.ru_utime - before.ru_utime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("first", help="git revision or core folder (the reference)")
    parser.add_argument("second", help="git revision or core folder")
    parser.add_argument("--pairs", type=int, default=9, help="alternating runs of each (default 9)")
    parser.add_argument("--motions", nargs="+", choices=tuple(FRAMES), default=list(FRAMES))
    args = parser.parse_args()
    if shutil.which("cc") is None:
        sys.exit("core_versions: a C compiler (cc) is needed")
    with tempfile.TemporaryDirectory() as scratch:
        folder = pathlib.Path(scratch)
        exes = []
        for k, version in enumerate((args.first, args.second)):
            built = folder / f"build_{k}"
            built.mkdir()
            exes.append(profile_core.build(profile_core.PACKAGE_FLAGS, built, core_of(version, folder)))
        print(f"{args.first} against {args.second}, {args.pairs} alternating pairs, CPU seconds of each run")
        for motion in args.motions:
            times, ratios = ([], []), []
            for i in range(args.pairs):
                order = (0, 1) if i % 2 == 0 else (1, 0)  # who goes first alternates too
                pair = {}
                for k in order:
                    pair[k] = cpu_seconds([str(exes[k]), str(FRAMES[motion]), motion])
                    times[k].append(pair[k])
                ratios.append(pair[1] / pair[0])
            first, second = (statistics.median(t) for t in times)
            n = FRAMES[motion]
            print(
                f"  {motion:6s} {n:5d} frames: {n / first:8,.0f} and {n / second:8,.0f} frames/s, "
                f"second/first {statistics.median(ratios):.3f} (pairs {min(ratios):.2f}-{max(ratios):.2f})"
            )


if __name__ == "__main__":
    main()
