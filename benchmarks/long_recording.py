"""A whole shift through ``shoulder-fmu analyze`` and ``shoulder-fmu report`` (issue 18): wall time and peak memory
of each command as a user runs it, a CSV task of a synthetic 100 Hz recording in, Parquet results out, dynamics on,
then the PDF report of those results (``report RESULTS --task TASK``; ``--no-report`` leaves it out).

    .venv/bin/python benchmarks/long_recording.py --hours 1 8
    .venv/bin/python benchmarks/long_recording.py --hours 1 8 --cli streamed=.venv/bin/shoulder-fmu \
        --before whole=/path/to/an/older/checkout/.venv/bin/shoulder-fmu --before-hours 1

Each --cli is run on the same task files, one after the other per length; each --before only at the
--before-hours lengths (a version that holds the whole recording would need 11 GB for 8 h). Each of them then
writes the report of its own results. --whole PYTHON runs
the whole-recording path of that Python's shoulder_fmu (read the task whole, ``analyze``, ``to_parquet``: what
``analyze`` did before issue 18) at the --before-hours lengths: the same core as the streamed run, so that the
comparison is of the streaming alone when the core has changed since. The machine is
shared: the load average is printed before and after, and the CPU time beside the wall time. Peak memory is the command's maximum resident set size (wait4's rusage).
The recording never holds still (a held posture would flatter the solver's warm start): reaches every 4 s with
the plane, elevation, elbow, forearm, wrist and trunk moving at other periods, a hand load that changes every
minute, and 0.3 deg of measurement noise.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import tempfile
import time

import numpy as np
import pandas as pd

RATE_HZ = 100.0
WRITE_FRAMES = 360_000  # rows generated and appended at a time


def shift_motion(first: int, count: int, rate_hz: float = RATE_HZ, seed: int = 18) -> pd.DataFrame:
    """Frames ``first`` .. ``first + count`` of the synthetic shift (task table columns, degrees and N)."""
    t = (first + np.arange(count)) / rate_hz
    noise = np.random.default_rng([seed, first]).normal(0.0, 0.3, (count, 10))

    def wave(period_s: float, phase: float = 0.0) -> np.ndarray:
        return np.sin(2 * np.pi * t / period_s + phase)

    minute = np.floor(t / 60.0)
    load = 10.0 + 40.0 * (0.5 + 0.5 * np.sin(1.7 * minute))  # 10-50 N, a new one every minute
    return pd.DataFrame(
        {
            "time_s": t,
            "trunk_flexion_deg": 15 + 10 * wave(60) + noise[:, 0],
            "trunk_lateral_bend_deg": 5 * wave(45) + noise[:, 1],
            "trunk_axial_rotation_deg": 10 * wave(30) + noise[:, 2],
            "shoulder_plane_of_elevation_deg": 60 + 30 * wave(11) + noise[:, 3],
            "shoulder_elevation_deg": 55 + 35 * wave(4) + 8 * wave(37) + noise[:, 4],
            "shoulder_axial_rotation_deg": 20 * wave(7) + noise[:, 5],
            "elbow_flexion_deg": 65 + 40 * wave(4, 1.0) + noise[:, 6],
            "forearm_pronation_deg": 30 * wave(9) + noise[:, 7],
            "wrist_flexion_deg": 15 * wave(5) + noise[:, 8],
            "wrist_deviation_deg": 5 * wave(13) + noise[:, 9],
            "hand_force_z_N": -load,
        }
    )


def write_shift(path: pathlib.Path, frames: int) -> None:
    """The shift's first ``frames`` frames as a CSV task, written a part at a time."""
    tmp = path.with_suffix(".partial")
    for first in range(0, frames, WRITE_FRAMES):
        part = shift_motion(first, min(WRITE_FRAMES, frames - first))
        part.to_csv(tmp, mode="w" if first == 0 else "a", header=first == 0, index=False, float_format="%.4f")
    tmp.replace(path)


WHOLE = (
    "import sys; from shoulder_fmu.analysis import analyze; from shoulder_fmu.formats import read_task_any; "
    "from shoulder_fmu.subject import Subject; "
    "analyze(read_task_any(sys.argv[1]).task, Subject.percentile('50M')).to_parquet(sys.argv[3], index=False)"
)


def measure(command: list[str]) -> tuple[float, float, float]:
    """(wall seconds, CPU seconds, peak resident MiB) of ``command``. The CPU time is the steadier figure on a
    shared machine (the wall time includes waiting for the other engineers' work)."""
    start = time.perf_counter()
    environment = {**os.environ, "PYTHONSAFEPATH": "1"}  # python -c: the installed package, not a checkout here
    pid = os.posix_spawn(command[0], command, environment)
    _, status, usage = os.wait4(pid, 0)
    seconds = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(command)} failed (exit {os.waitstatus_to_exitcode(status)})")
    return seconds, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--hours", type=float, nargs="+", default=[1.0, 8.0], help="recording lengths (default 1 8)")
    parser.add_argument(
        "--cli",
        action="append",
        metavar="LABEL=PATH",
        help="a shoulder-fmu executable to measure (repeatable; default this checkout's .venv)",
    )
    parser.add_argument(
        "--before",
        action="append",
        default=[],
        metavar="LABEL=PATH",
        help="a shoulder-fmu executable measured only at the --before-hours lengths",
    )
    parser.add_argument(
        "--whole",
        action="append",
        default=[],
        metavar="LABEL=PYTHON",
        help="the whole-recording path of this Python's shoulder_fmu, at the --before-hours lengths",
    )
    parser.add_argument("--before-hours", type=float, nargs="+", default=[1.0], help="(default 1)")
    parser.add_argument(
        "--folder",
        type=pathlib.Path,
        help="where the tasks and results go (default: a temporary folder; tasks already there are reused)",
    )
    parser.add_argument("--output-suffix", default=".parquet", help="result format (default .parquet)")
    parser.add_argument("--no-report", action="store_true", help="measure analyze alone")
    args = parser.parse_args()
    here = pathlib.Path(__file__).resolve().parent.parent
    clis = (
        [c.split("=", 1) for c in args.cli] if args.cli else [["this checkout", str(here / ".venv/bin/shoulder-fmu")]]
    )
    befores = [c.split("=", 1) for c in args.before]
    reports = {label: [cli, "report"] for label, cli in clis + befores}  # each version reports its own results
    clis = [(label, [cli, "analyze"]) for label, cli in clis]
    folder = args.folder or pathlib.Path(tempfile.mkdtemp(prefix="long_recording_"))
    folder.mkdir(parents=True, exist_ok=True)
    print(f"load average at the start: {' '.join(f'{v:.2f}' for v in os.getloadavg())}; folder {folder}")
    rows = []
    for hours in args.hours:
        frames = int(round(hours * 3600 * RATE_HZ))
        task = folder / f"shift_{hours:g}h.csv"
        if not task.exists():
            write_shift(task, frames)
        before = []
        if hours in args.before_hours:
            before = [(label, [cli, "analyze"]) for label, cli in befores]
            before += [(label, [python, "-c", WHOLE]) for label, python in (c.split("=", 1) for c in args.whole)]
        for label, command in before + clis:
            name = f"{hours:g}h_{label.replace(' ', '_')}"
            result = folder / f"result_{name}{args.output_suffix}"
            runs = [("analyze", [*command, str(task), "-o", str(result)])]
            if label in reports and not args.no_report:
                runs.append(
                    ("report", [*reports[label], str(result), "--task", str(task), "-o", str(folder / f"{name}.pdf")])
                )
            for what, argv in runs:
                seconds, cpu, peak = measure(argv)
                rows.append((hours, label, what, frames, seconds, cpu, peak))
                print(
                    f"{hours:g} h ({frames:,} frames), {label}, {what}: {seconds:.1f} s ({cpu:.1f} s CPU), "
                    f"{seconds / hours:.1f} s per hour, {frames / seconds:,.0f} frames/s, peak memory {peak:,.0f} MiB",
                    flush=True,
                )
            result.unlink()
    print(f"load average at the end: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(
        "\n| recording | shoulder-fmu | command | wall time | CPU time | wall per hour of recording | frames/s | "
        "peak memory |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for hours, label, what, frames, seconds, cpu, peak in rows:
        print(
            f"| {hours:g} h, {frames:,} frames | {label} | {what} | {seconds:.1f} s | {cpu:.1f} s | "
            f"{seconds / hours:.1f} s | {frames / seconds:,.0f} | {peak:,.0f} MiB |"
        )


if __name__ == "__main__":
    sys.exit(main())
