"""Throughput of the FMU's fmi2DoStep, measured side by side in one run (issue 5):

    .venv/bin/python benchmarks/fmu_throughput.py [--frames 200] [--repeats 15]

One frame = set the 16 inputs, fmi2DoStep, read every output. Through fmpy (Python ctypes calls) and through
the C host tests/c/fmu_host.c (dlopen, no Python) on the release FMU's linux64 binary; the same C host
cross-compiled for Windows (zig cc) on the win64 binary under Wine, when Wine is installed; the Python API's
batch call (one native call for the whole task) is the reference. Prints the median over the repeats and the
ratios.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import pandas as pd
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

import shoulder_fmu as sf
from shoulder_fmu.analysis import core_inputs
from shoulder_fmu.fmu import INPUT_NAMES, OUTPUT_NAMES, build_fmu, fmi2_headers_dir
from shoulder_fmu.model import Options, ShoulderModel
from shoulder_fmu.task import posture_and_load, validate_task

ROOT = pathlib.Path(__file__).resolve().parents[1]


def reach(frames: int) -> pd.DataFrame:
    """Continuous forward reaching at 100 frames/s, never still: out in 1 s and back in 1 s, over and over
    (minimum-jerk; elevation 5-90 deg, elbow 90-10 deg), holding 20 N. A held posture would flatter the solver:
    its frames repeat the previous problem and need no iterations."""
    t = np.arange(frames) / 100.0
    s = 1.0 - np.abs(t % 2.0 - 1.0)  # 0 -> 1 -> 0 every 2 s
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5
    return validate_task(
        pd.DataFrame(
            {
                "time_s": t,
                "shoulder_plane_of_elevation_deg": 90.0,
                "shoulder_elevation_deg": 5 + 85 * blend,
                "elbow_flexion_deg": 90 - 80 * blend,
                "hand_force_z_N": -20.0,
            }
        )
    )


def fmpy_seconds_per_frame(fmu_dir: pathlib.Path, task: pd.DataFrame) -> float:
    md = read_model_description(str(fmu_dir))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    kinds = {v.name: v.type for v in md.modelVariables}
    inputs = [vr[n] for n in INPUT_NAMES]
    real = [vr[n] for n in OUTPUT_NAMES if kinds[n] == "Real"]
    integer = [vr[n] for n in OUTPUT_NAMES if kinds[n] == "Integer"]
    boolean = [vr[n] for n in OUTPUT_NAMES if kinds[n] == "Boolean"]
    values = posture_and_load(task).tolist()
    times = task.time_s.to_numpy()
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(fmu_dir), modelIdentifier="ShoulderModel", instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    start = time.perf_counter()
    for k, row in enumerate(values):
        fmu.setReal(inputs, row)
        fmu.doStep(times[k], 0.01)
        fmu.getReal(real)
        if integer:
            fmu.getInteger(integer)
        if boolean:
            fmu.getBoolean(boolean)
    elapsed = time.perf_counter() - start
    fmu.terminate()
    fmu.freeInstance()
    return elapsed / len(values)


def python_api_seconds_per_frame(task: pd.DataFrame) -> float:
    subject = sf.Subject.percentile("50M")
    model = ShoulderModel(subject, Options())
    x = core_inputs(task, Options())
    start = time.perf_counter()
    model.run(x)
    return (time.perf_counter() - start) / len(task)


def wine_host_us(fmu_dir: pathlib.Path, task_csv: pathlib.Path, repeats: int, scratch: pathlib.Path) -> float | None:
    """The C host built for Windows, on binaries/win64 under Wine: median microseconds per frame, or None
    without Wine."""
    wine = shutil.which("wine64") or shutil.which("wine")
    if wine is None:
        return None
    exe = scratch / "fmu_host.exe"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "ziglang",
            "cc",
            "-target",
            "x86_64-windows-gnu",
            "-std=c99",
            "-O2",
            f"-I{fmi2_headers_dir()}",
            str(ROOT / "tests" / "c" / "fmu_host.c"),
            "-o",
            str(exe),
        ],
        check=True,
        cwd=scratch,
    )  # outside the checkout, as in tests/test_fmu.py (zig's cache keys)
    env = {
        **os.environ,
        "WINEPREFIX": str(scratch / "wine"),
        "WINEDEBUG": "-all",
        "WINEDLLOVERRIDES": "mscoree,mshtml=",
    }
    env.pop("DISPLAY", None)
    run = subprocess.run(
        [wine, str(exe), str(fmu_dir), str(task_csv), "--repeat", str(repeats)],
        capture_output=True,
        text=True,
        check=True,
        env=env,
    ).stdout
    return float(re.search(r"median ([0-9.]+) us", run).group(1))


def measure(frames: int = 200, repeats: int = 15) -> dict[str, float | None]:
    """Median microseconds per frame: 'host' (the C host on linux64), 'wine' (the Windows C host on win64 under
    Wine; None without Wine), 'fmpy', 'api' (the Python API's batch call)."""
    task = reach(frames)
    with tempfile.TemporaryDirectory() as scratch:
        scratch = pathlib.Path(scratch)
        fmu_dir = pathlib.Path(extract(str(build_fmu(scratch / "ShoulderModel.fmu")), unzipdir=str(scratch / "fmu")))
        host = scratch / "fmu_host"
        subprocess.run(
            [
                "cc",
                "-std=c99",
                "-O2",
                f"-I{fmi2_headers_dir()}",
                str(ROOT / "tests" / "c" / "fmu_host.c"),
                "-o",
                str(host),
                "-ldl",
                "-lm",
            ],
            check=True,
        )
        task.to_csv(scratch / "task.csv", index=False, float_format="%.17g")
        host_run = subprocess.run(
            [str(host), str(fmu_dir), str(scratch / "task.csv"), "--repeat", str(repeats)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        host_us = float(re.search(r"median ([0-9.]+) us", host_run).group(1))
        wine_us = wine_host_us(fmu_dir, scratch / "task.csv", repeats, scratch)
        fmpy_us = 1e6 * statistics.median(fmpy_seconds_per_frame(fmu_dir, task) for _ in range(repeats))
        api_us = 1e6 * statistics.median(python_api_seconds_per_frame(task) for _ in range(repeats))
    return {"host": host_us, "wine": wine_us, "fmpy": fmpy_us, "api": api_us}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    m = measure(args.frames, args.repeats)
    host_us, fmpy_us, api_us = m["host"], m["fmpy"], m["api"]
    print(f"{args.frames}-frame reach, {len(OUTPUT_NAMES)} outputs, median of {args.repeats} runs, per frame:")
    print(
        f"  C host (dlopen, set inputs + fmi2DoStep + get outputs): {host_us:9.2f} us  ({1e6 / host_us:9.0f} frames/s)"
    )
    if m["wine"] is None:
        print("  Windows C host on the win64 binary: not measured (Wine is not installed; Debian: wine64)")
    else:
        print(
            f"  Windows C host on the win64 binary, under Wine:         {m['wine']:9.2f} us  "
            f"({1e6 / m['wine']:9.0f} frames/s)  = {m['wine'] / host_us:.2f} x the linux64 binary"
        )
    print(
        f"  fmpy (ctypes, the same calls):                           {fmpy_us:9.2f} us  ({1e6 / fmpy_us:9.0f} frames/s)"
    )
    print(
        f"  Python API batch (sm_run, one call for the task):        {api_us:9.2f} us  ({1e6 / api_us:9.0f} frames/s)"
    )
    print(f"  ratios: fmpy / C host = {fmpy_us / host_us:.1f}, C host / Python API batch = {host_us / api_us:.2f}")


if __name__ == "__main__":
    main()
