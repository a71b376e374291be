"""Where a frame's time goes: instruction counts of the native pipeline per function, with callgrind (valgrind),
reproducibly (instructions, not seconds: the machine's load does not change them).

    .venv/bin/python benchmarks/profile_core.py [--frames 400] [--motion random|reach|shift] [--flags "-O3 ..."]

Compiles the core's sources with benchmarks/profile_frames.c (N frames through sm_run, static, no Python:
random postures, each far from the last, or a reach, warm-started frame after frame) with the given
optimisation flags plus -g, runs it under callgrind collecting inside sm_run only, and prints the instructions
per frame of each function (inclusive: with what it calls) and their share.
"""

from __future__ import annotations

import argparse
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
CORE = ROOT / "shoulder_fmu" / "core"
PACKAGE_FLAGS = "-O3 -fno-semantic-interposition"  # the package's build (CMakeLists.txt)
MOTIONS = {
    "random": "random static postures",
    "reach": "frames of a static reach",
    "shift": "frames of the shift recording (static)",
}


def build(flags: str, folder: pathlib.Path, core: pathlib.Path = CORE) -> pathlib.Path:
    """profile_frames.c built against a core folder (include/, src/; default this checkout's) into folder."""
    exe = folder / "profile_frames"
    sources = sorted(str(p) for p in (core / "src").glob("*.c"))
    subprocess.run(
        [
            "cc",
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-g",
            *flags.split(),
            f"-I{core / 'include'}",
            f"-I{core / 'src'}",
            *sources,
            str(ROOT / "benchmarks" / "profile_frames.c"),
            "-o",
            str(exe),
            "-lm",
        ],
        check=True,
    )
    return exe


def profile(exe: pathlib.Path, frames: int, motion: str, folder: pathlib.Path) -> tuple[int, list[tuple[int, str]]]:
    """(instructions in sm_run, [(inclusive instructions, function)])."""
    out = folder / "callgrind.out"
    subprocess.run(
        [
            "valgrind",
            "--tool=callgrind",
            f"--callgrind-out-file={out}",
            "--toggle-collect=sm_run",
            str(exe),
            str(frames),
            motion,
        ],
        check=True,
        capture_output=True,
    )
    text = subprocess.run(
        ["callgrind_annotate", "--inclusive=yes", "--threshold=100", str(out)],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    total = int(re.search(r"([\d,]+) \(100\.0+%\)\s+PROGRAM TOTALS", text).group(1).replace(",", ""))
    rows = []
    for line in text.splitlines():
        m = re.match(r"\s*([\d,]+) \(\s*[\d.]+%\)\s+(\S+):(\S+)", line)
        if m and "/core/src/" in m.group(2):
            rows.append((int(m.group(1).replace(",", "")), f"{pathlib.Path(m.group(2)).name}:{m.group(3)}"))
    return total, rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=400)
    parser.add_argument(
        "--motion",
        choices=tuple(MOTIONS),
        default="random",
        help="random postures, the reach of fmu_throughput.py (100 frames moving, then held), or the never-still "
        "shift of long_recording.py",
    )
    parser.add_argument("--flags", default=PACKAGE_FLAGS, help="optimisation flags of the build")
    parser.add_argument("--top", type=int, default=16, help="functions to list")
    args = parser.parse_args()
    for tool in ("cc", "valgrind", "callgrind_annotate"):
        if shutil.which(tool) is None:
            sys.exit(f"profile_core: {tool} is not installed (Debian: apt-get install valgrind gcc)")
    with tempfile.TemporaryDirectory() as scratch:
        folder = pathlib.Path(scratch)
        total, rows = profile(build(args.flags, folder), args.frames, args.motion, folder)
    per_frame = total / args.frames
    what = MOTIONS[args.motion]
    print(f"{args.frames} {what} through sm_run, built with {args.flags}: {per_frame:,.0f} instructions per frame")
    print(f"{'instructions/frame':>18s} {'share':>6s}  function (inclusive)")
    seen = set()
    for count, name in sorted(rows, reverse=True):
        if name in seen or name.endswith(":sm_run"):
            continue
        seen.add(name)
        print(f"{count / args.frames:18,.0f} {100 * count / total:5.1f}%  {name}")
        if len(seen) >= args.top:
            break


if __name__ == "__main__":
    main()
