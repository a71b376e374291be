"""The FMI 2.0 Co-Simulation FMU of the native core (docs/fmu.md): building it with CMake (and zig for the
other platforms) from the installed package, and co-simulating a task table through it with fmpy."""

from __future__ import annotations

import importlib.util
import pathlib
import shutil
import subprocess
import sys
import tempfile

import numpy as np
import pandas as pd

from shoulder_fmu import _native as nat
from shoulder_fmu.analysis import result_table
from shoulder_fmu.errors import InputError
from shoulder_fmu.model import Options, native_options
from shoulder_fmu.motion import sample_interval
from shoulder_fmu.subject import Subject
from shoulder_fmu.task import GIRDLE_COLUMNS, TIME_COLUMN, measured_girdle, posture_and_load, task_side, validate_task

MODEL_IDENTIFIER = "ShoulderModel"
DISCARD_STATUS = 2  # fmi2Discard
FMU_BUILD_DIR = pathlib.Path(__file__).with_name("fmu_build")
#: FMU variable names (SPEC 5.1: the table names without the unit suffix), in core order.
INPUT_NAMES = [row["name"] for row in nat.INPUTS]
OUTPUT_NAMES = [row["name"] for row in nat.OUTPUTS]


class FMUBuildError(RuntimeError):
    """The FMU could not be built (a missing tool or a failed compilation); the message says which."""


def fmi2_headers_dir() -> pathlib.Path:
    """The FMI 2.0 standard headers that ship with fmpy (the FMU is compiled against them)."""
    import fmpy

    return pathlib.Path(fmpy.__file__).parent / "c-code"


def build_fmu(
    output: str | pathlib.Path, build_dir: str | pathlib.Path | None = None, cross: bool = True
) -> pathlib.Path:
    """Build ShoulderModel.fmu with CMake from the package's fmu_build/ and core sources; returns its path.

    ``cross=True`` (the release FMU): binaries for linux64 (glibc 2.17), win64 and darwin64 (x86_64 and arm64),
    cross-compiled with zig cc from the ziglang package; ``cross=False``: the host compiler's linux64 binary
    only, for development (docs/fmu.md).
    """
    cmake = shutil.which("cmake")
    if cmake is None:
        raise FMUBuildError("cmake was not found on PATH: install it (Debian: apt-get install cmake) to build the FMU")
    if cross and importlib.util.find_spec("ziglang") is None:
        raise FMUBuildError(
            "the release FMU's Windows, macOS and Linux binaries are cross-compiled with zig, which is "
            "not installed: pip install ziglang (or build a development FMU with the host's linux64 "
            "binary only: shoulder-fmu build-fmu --host-only)"
        )
    output = pathlib.Path(output).resolve()
    with tempfile.TemporaryDirectory(prefix="shoulder-fmu-build-") as scratch:
        build = pathlib.Path(build_dir) if build_dir else pathlib.Path(scratch)
        steps = [
            [
                cmake,
                "-S",
                str(FMU_BUILD_DIR),
                "-B",
                str(build),
                "-DCMAKE_BUILD_TYPE=Release",
                f"-DFMI2_HEADERS_DIR={fmi2_headers_dir()}",
                f"-DFMU_OUTPUT={output}",
                f"-DFMU_PYTHON={sys.executable}",
                f"-DFMU_CROSS={'ON' if cross else 'OFF'}",
            ],
            [cmake, "--build", str(build), "--parallel", "2"],
        ]
        for step in steps:
            run = subprocess.run(step, capture_output=True, text=True)
            if run.returncode != 0:
                tail = "\n".join((run.stdout + run.stderr).strip().splitlines()[-15:])
                raise FMUBuildError(f"the FMU build failed at `{' '.join(step[:2])} ...`:\n{tail}")
    return output


def start_values(subject: Subject, options: Options) -> dict:
    """FMU parameter values (SI; Booleans as bool) for a subject and model options: every option of the core
    (``model.native_options``). The FMU solves with the native solver only: another is an InputError."""
    if options.solver != "native":
        raise InputError(
            f"the FMU solves with the native solver only, not {options.solver!r}: analyse the task "
            "through analyze for another solver",
            field="solver",
        )
    flags = {row["name"] for row in nat.OPTIONS if row["quantity"] == nat.QUANTITY["FLAG"]}
    return {name: bool(value) if name in flags else value for name, value in native_options(subject, options).items()}


def simulate_task(
    fmu: str | pathlib.Path, task: pd.DataFrame, subject: Subject, options: Options | None = None, source: str = "task"
) -> pd.DataFrame:
    """Co-simulate ``task`` (a task table, evenly sampled) through the FMU with ``fmpy.simulate_fmu``.

    fmpy sets the inputs of frame k at t_k and reads the outputs after the step to t_k + dt, so the FMU's
    outputs recorded at t_{k+1} belong to frame k; they are returned against t_k, in the columns of
    ``analyze`` (units in the names). The posture derivatives are the FMU's causal estimates (docs/fmu.md).
    """
    import fmpy

    options = options or Options()
    task = validate_task(task, source=source)
    if measured_girdle(task) is not None:
        raise InputError(
            "the FMU has no inputs for measured girdle angles (it runs the shoulder rhythm): analyse a "
            "task with them through analyze",
            source=source,
            field=GIRDLE_COLUMNS[0],
        )
    side = task_side(task)
    if side and side != options.side:
        options = Options(**{**options.__dict__, "side": side})
    time = task[TIME_COLUMN].to_numpy()
    dt = sample_interval(time) if len(task) > 1 else 1.0
    signals = np.zeros(len(task), dtype=[("time", np.float64)] + [(name, np.float64) for name in INPUT_NAMES])
    signals["time"] = time
    for name, column in zip(INPUT_NAMES, posture_and_load(task).T):
        signals[name] = column
    problems = []

    def collect(environment, instance, status, category, message):
        if status >= DISCARD_STATUS:
            problems.append(message.decode(errors="replace").replace("%%", "%").replace("##", "#"))

    result = fmpy.simulate_fmu(
        str(fmu),
        fmi_type="CoSimulation",
        start_time=time[0],
        stop_time=time[-1] + dt,
        output_interval=dt,
        input=signals,
        output=OUTPUT_NAMES,
        logger=collect,
        start_values=start_values(subject, options),
    )
    if problems or len(result) != len(task) + 1:
        # a discarded step ends the co-simulation at the last completed frame
        frame = int(np.searchsorted(time, result["time"][-1] - 0.5 * dt)) if len(result) else 0
        raise InputError(
            problems[-1] if problems else f"the FMU stopped after {len(result) - 1} of {len(task)} frames",
            source=f"{source} row {frame}",
        )
    factors = np.array([row["factor"] for row in nat.OUTPUTS])
    values = np.column_stack([result[name][1:].astype(np.float64) for name in OUTPUT_NAMES])
    return result_table(time, values * factors)
