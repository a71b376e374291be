"""The FMI 2.0 Co-Simulation FMU (issues 5 and 16, docs/fmu.md): validity, each platform's binary (Linux glibc
baseline, Windows under Wine, the macOS universal binary), agreement with the Python API, instances, FMU state and
its validation, bad input, call sequences, logging, the rebuild from sources/, a C host under valgrind, ecospy."""

from __future__ import annotations

import ctypes
import dataclasses
import importlib.util
import os
import pathlib
import re
import shutil
import struct
import subprocess
import sys
import zipfile
import zlib

import numpy as np
import pandas as pd
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Discard,
    fmi2Error,
    fmi2LastSuccessfulTime,
    fmi2Terminated,
)
from scipy import signal

import shoulder_fmu as sf
from shoulder_fmu import _native as nat
from shoulder_fmu.analysis import INTEGER_COLUMNS, OUTPUT_COLUMNS, analyze
from shoulder_fmu.cli import main
from shoulder_fmu.fmu import INPUT_NAMES, OUTPUT_NAMES, fmi2_headers_dir, simulate_task, start_values
from shoulder_fmu.model import CORE_OPTIONS, OPTION_FIELDS, SUBJECT_OPTIONS, Options, ShoulderModel
from shoulder_fmu.posture import load_holding_task
from shoulder_fmu.task import posture_and_load, validate_task

HOST_SOURCE = pathlib.Path(__file__).parent / "c" / "fmu_host.c"

#: The FMI 2.0 standard's common and co-simulation functions (FMI 2.0.x, sections 2.1 and 4.2).
FMI2_CS_FUNCTIONS = {
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
}

# The muscle forces come from an iterative solver whose warm start differs between the FMU (it also solves the
# frame at initialisation) and the batch API: they agree to the solver's tolerance, not to rounding.
SOLVER_TOLERANCE = dict(rtol=1e-6, atol=1e-6)


# ---- fixtures ------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def fmu_path(tmp_path_factory) -> pathlib.Path:
    """Built through the CLI, as a user would."""
    path = tmp_path_factory.mktemp("fmu") / "ShoulderModel.fmu"
    assert main(["build-fmu", "-o", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def fmu_dir(fmu_path, tmp_path_factory) -> pathlib.Path:
    return pathlib.Path(extract(str(fmu_path), unzipdir=str(tmp_path_factory.mktemp("extracted"))))


@pytest.fixture(scope="module")
def description(fmu_dir):
    return read_model_description(str(fmu_dir))


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> pathlib.Path:
    exe = tmp_path_factory.mktemp("host") / "fmu_host"
    # without -lm: the host must not bring libm into the process for an FMU binary that lacks it
    subprocess.run(
        [
            "cc",
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-O2",
            f"-I{fmi2_headers_dir()}",
            str(HOST_SOURCE),
            "-o",
            str(exe),
            "-ldl",
        ],
        check=True,
    )
    return exe


class Instance:
    """One FMU instance driven call by call through fmpy, with its log lines collected."""

    def __init__(self, fmu_dir, description, name="instance", logging_on=False):
        self.log: list[tuple[int, str, str]] = []
        self.vr = {v.name: v.valueReference for v in description.modelVariables}
        self.types = {v.name: v.type for v in description.modelVariables}
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda env, inst, status, category, message: self.log.append((status, category.decode(), message.decode()))
        )
        self.fmu = FMU2Slave(
            guid=description.guid, unzipDirectory=str(fmu_dir), modelIdentifier="ShoulderModel", instanceName=name
        )
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)

    def set(self, **values):
        for name, value in values.items():
            kind = self.types[name]
            if kind == "Real":
                self.fmu.setReal([self.vr[name]], [value])
            elif kind == "Boolean":
                self.fmu.setBoolean([self.vr[name]], [bool(value)])
            else:
                self.fmu.setInteger([self.vr[name]], [int(value)])

    def initialize(self, start_time=0.0, **parameters):
        self.fmu.setupExperiment(startTime=start_time)
        self.set(**parameters)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def outputs(self) -> np.ndarray:
        real = [n for n in OUTPUT_NAMES if self.types[n] == "Real"]
        values = dict(zip(real, self.fmu.getReal([self.vr[n] for n in real])))
        for n in OUTPUT_NAMES:
            if self.types[n] == "Integer":
                values[n] = self.fmu.getInteger([self.vr[n]])[0]
            elif self.types[n] == "Boolean":
                values[n] = float(self.fmu.getBoolean([self.vr[n]])[0])
        return np.array([values[n] for n in OUTPUT_NAMES], dtype=float)

    def step_frames(self, inputs: np.ndarray, times: np.ndarray, first: int = 0) -> np.ndarray:
        """Sets frame k's inputs, steps from t_k to t_{k+1}, reads the outputs: row k is frame k."""
        dt = times[1] - times[0]
        rows = []
        for k in range(first, len(times)):
            self.fmu.setReal([self.vr[n] for n in INPUT_NAMES], list(inputs[k]))
            self.fmu.doStep(times[k], dt)
            rows.append(self.outputs())
        return np.array(rows)

    def messages(self, min_status=fmi2Error) -> str:
        return "\n".join(m for s, _, m in self.log if s >= min_status)

    def free(self):
        self.fmu.freeInstance()


def reach_task(n_frames: int = 150, rate_hz: float = 100.0, load_N: float = -20.0) -> pd.DataFrame:
    """A sagittal reach: minimum-jerk elevation 5 -> 90 deg and elbow 90 -> 10 deg over 1 s, then a hold."""
    t = np.arange(n_frames) / rate_hz
    s = np.clip(t / 1.0, 0, 1)
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5
    return validate_task(
        pd.DataFrame(
            {
                "time_s": t,
                "shoulder_plane_of_elevation_deg": 90.0,
                "shoulder_elevation_deg": 5 + 85 * blend,
                "shoulder_axial_rotation_deg": 10 * blend,
                "elbow_flexion_deg": 90 - 80 * blend,
                "hand_force_z_N": load_N,
            }
        )
    )


def causal_derivatives(time: np.ndarray, q: np.ndarray, cutoff_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Oracle of docs/fmu.md: the continuous 2nd-order Butterworth low-pass driven by the linearly interpolated
    samples (scipy lsim, first-order hold), starting at rest; derivatives are its y' and y''."""
    w = 2 * np.pi * cutoff_hz
    A = np.array([[0.0, 1.0], [-w * w, -np.sqrt(2) * w]])
    system = signal.StateSpace(A, np.array([[0.0], [w * w]]), np.eye(2), np.zeros((2, 1)))
    qd, qdd = np.zeros_like(q), np.zeros_like(q)
    for j in range(q.shape[1]):
        _, _, x = signal.lsim(system, q[:, j], time, X0=[q[0, j], 0.0], interp=True)
        qd[:, j] = x[:, 1]
        qdd[:, j] = w * w * (q[:, j] - x[:, 0]) - np.sqrt(2) * w * x[:, 1]
    return qd, qdd


def core_outputs(task: pd.DataFrame, subject, options: Options, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """The core run directly (through the Python API's model) with given posture derivatives, in SI."""
    inputs = posture_and_load(task)
    girdle = np.zeros((len(task), nat.NINPUT_DOUBLES - nat.GIRDLE_INPUT))  # the rhythm: no measured girdle
    out, status = ShoulderModel(subject, options).run(np.hstack([inputs, qd, qdd, girdle]))
    assert (status <= nat.WARNING).all()
    return out


def in_table_units(out: np.ndarray) -> pd.DataFrame:
    """Core outputs as the result table's columns (flags, counts and codes as integers, as analyze gives them)."""
    table = pd.DataFrame(out * np.array([r["factor"] for r in nat.OUTPUTS]), columns=OUTPUT_COLUMNS)
    return table.astype(dict.fromkeys(INTEGER_COLUMNS, np.int64))


# ---- the package -------------------------------------------------------------------------------------------


def test_fmpy_validation_reports_no_problems(fmu_path):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu_path)) == []


def test_binary_exports_exactly_the_34_fmi2_functions_and_needs_only_libc_and_libm(fmu_dir):
    so = fmu_dir / "binaries" / "linux64" / "ShoulderModel.so"
    symbols = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True).stdout
    exported = {line.split()[-1] for line in symbols.splitlines() if line.strip()}
    assert exported == FMI2_CS_FUNCTIONS
    dynamic = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True, check=True).stdout
    assert set(re.findall(r"NEEDED.*\[(.+)\]", dynamic)) == {"libc.so.6", "libm.so.6"}


def _dump(*command) -> str:
    return subprocess.run([str(c) for c in command], capture_output=True, text=True, check=True).stdout


def test_without_zig_build_fmu_names_the_package_and_the_host_only_build(tmp_path, monkeypatch, capsys):
    find_spec = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "ziglang" else find_spec(name, *a)
    )
    assert main(["build-fmu", "-o", str(tmp_path / "release.fmu")]) == 1
    error = capsys.readouterr().err
    assert "cross-compiled with zig, which is not installed: pip install ziglang" in error and "--host-only" in error
    development = tmp_path / "development.fmu"
    assert main(["build-fmu", "--host-only", "-o", str(development)]) == 0
    assert [
        n for n in zipfile.ZipFile(development).namelist() if n.startswith("binaries/") and not n.endswith("/")
    ] == ["binaries/linux64/ShoulderModel.so"]
    subject = sf.Subject.percentile("50M")
    task = load_holding_task(subject)
    pd.testing.assert_frame_equal(simulate_task(development, task, subject), analyze(task, subject), **SOLVER_TOLERANCE)


def test_linux_binary_needs_glibc_2_17_at_most(fmu_dir):
    """manylinux2014's baseline: the binary loads on enterprise Linux (RHEL/CentOS 7 and later)."""
    versions = re.findall(
        r"\bGLIBC_([0-9.]+)", _dump("objdump", "-T", fmu_dir / "binaries" / "linux64" / "ShoulderModel.so")
    )
    assert versions and max(tuple(map(int, v.split("."))) for v in versions) <= (2, 17)


@pytest.mark.skipif(shutil.which("llvm-objdump") is None, reason="llvm-objdump is not installed (Debian: llvm)")
def test_windows_binary_exports_the_fmi2_functions_and_imports_only_system_dlls(fmu_dir):
    dump = _dump("llvm-objdump", "-p", fmu_dir / "binaries" / "win64" / "ShoulderModel.dll")
    table = dump[dump.index("Export Table:") :]
    assert set(re.findall(r"^\s+\d+\s+0x[0-9a-f]+\s+(\w+)$", table, re.M)) == FMI2_CS_FUNCTIONS
    imports = set(re.findall(r"DLL Name: (\S+)", dump))
    # the Universal C Runtime (part of Windows since 10) and the kernel: no MinGW, GCC or pthread runtime
    assert "KERNEL32.dll" in imports and all(d == "KERNEL32.dll" or d.startswith("api-ms-win-crt-") for d in imports), (
        imports
    )


#: defined by zig's Mach-O linker in every dylib: both are the address of the image's own header
MACHO_HEADER_SYMBOLS = {"__mh_dylib_header", "___dso_handle"}


@pytest.mark.skipif(shutil.which("llvm-objdump") is None, reason="llvm-objdump is not installed (Debian: llvm)")
def test_macos_binary_is_universal_x86_64_and_arm64_each_exporting_the_fmi2_functions(fmu_dir):
    dylib = fmu_dir / "binaries" / "darwin64" / "ShoulderModel.dylib"
    assert re.findall(
        r"^architecture (\S+)$", _dump("llvm-objdump", "--macho", "--universal-headers", dylib), re.M
    ) == ["x86_64", "arm64"]
    for arch in ("x86_64", "arm64"):
        exported = set(
            re.findall(
                r"^0x[0-9A-F]+\s+(\S+)$",
                _dump("llvm-objdump", "--macho", "--exports-trie", f"--arch={arch}", dylib),
                re.M,
            )
        )
        assert {name.removeprefix("_") for name in exported - MACHO_HEADER_SYMBOLS} == FMI2_CS_FUNCTIONS, arch
        commands = _dump("llvm-objdump", "--macho", "--private-headers", f"--arch={arch}", dylib)
        assert re.findall(r"cmd LC_LOAD_DYLIB\n\s+cmdsize \d+\n\s+name (\S+)", commands) == [
            "/usr/lib/libSystem.B.dylib"
        ]
        assert re.search(r"cmd LC_ID_DYLIB\n\s+cmdsize \d+\n\s+name @rpath/ShoulderModel.dylib ", commands)
        assert re.search(r"platform macos\n\s+sdk [0-9.]+\n\s+minos 11.0\n", commands), arch


def test_variables_are_the_core_tables_with_si_units(description):
    by_causality = {
        c: [v for v in description.modelVariables if v.causality == c] for c in ("parameter", "input", "output")
    }
    assert [v.name for v in by_causality["input"]] == [r["name"] for r in nat.INPUTS]
    assert [v.name for v in by_causality["output"]] == [r["name"] for r in nat.OUTPUTS]
    assert [v.name for v in by_causality["parameter"]] == [r["name"] for r in nat.OPTIONS]
    assert {v.name for v in by_causality["parameter"]} >= {
        "stature",
        "mass",
        "sex",
        "side",
        "specific_tension",
        "stability_multiplier",
        "dynamics",
        "filter_cutoff",
    }
    units = {"_deg": ("rad", "deg"), "_N": ("N", None), "_Nm": ("N.m", None), "_m": ("m", None)}
    for v, row in zip(by_causality["input"] + by_causality["output"], nat.INPUTS + nat.OUTPUTS):
        suffix = row["column"][len(row["name"]) :]
        if suffix in units:
            unit, display = units[suffix]
            assert v.declaredType.unit == unit, v.name
            assert v.declaredType.displayUnit == display, v.name
    for v, row in zip(by_causality["input"], nat.INPUTS):
        assert (float(v.min), float(v.max), float(v.start)) == (row["min"], row["max"], 0.0)
    params = {v.name: v for v in by_causality["parameter"]}
    assert float(params["stature"].start) == 1.755 and params["stature"].declaredType.unit == "m"
    assert (
        float(params["specific_tension"].start) == 88e4
        and params["specific_tension"].declaredType.displayUnit == "N/cm2"
    )
    assert [item.name for item in params["sex"].declaredType.items] == ["male", "female"]


def test_capabilities_model_structure_and_log_categories(description):
    cs = description.coSimulation
    assert cs.modelIdentifier == "ShoulderModel"
    assert not cs.needsExecutionTool and cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and not cs.canBeInstantiatedOnlyOncePerProcess
    outputs = [v for v in description.modelVariables if v.causality == "output"]
    inputs = {v for v in description.modelVariables if v.causality == "input"}
    assert [u.variable for u in description.outputs] == outputs
    assert [u.variable for u in description.initialUnknowns] == outputs
    assert all(set(u.dependencies) == inputs for u in description.outputs)
    assert {c.name for c in description.logCategories} == {
        "logStatusError",
        "logStatusDiscard",
        "logStatusWarning",
        "logFmiCalls",
    }
    assert description.defaultExperiment.stepSize is not None


#: docs/fmu.md: the sources need libm, which fmpy's generic CMake project does not link (and fmpy 0.3.32 does
#: not pass --cmake-options on); LDFLAGS reaches CMake's first configure
FMPY_COMPILE_ENV = {"LDFLAGS": "-Wl,--no-as-needed -lm"}


def test_sources_alone_rebuild_with_fmpy_compile_into_a_binary_the_c_host_loads(fmu_path, host, tmp_path):
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(fmu_path) as source, zipfile.ZipFile(rebuilt, "w") as target:
        for item in source.infolist():
            if not item.filename.startswith("binaries/"):
                target.writestr(item, source.read(item))
    subprocess.run(
        [sys.executable, "-m", "fmpy.cli", "compile", "--all-warnings", "--warning-as-error", str(rebuilt)],
        check=True,
        capture_output=True,
        env={**os.environ, **FMPY_COMPILE_ENV, "CMAKE_BUILD_PARALLEL_LEVEL": "2"},
    )
    unpacked = tmp_path / "unpacked"
    zipfile.ZipFile(rebuilt).extractall(unpacked)
    assert [p.relative_to(unpacked).as_posix() for p in (unpacked / "binaries").rglob("*.*")] == [
        "binaries/linux64/ShoulderModel.so"
    ]
    dynamic = _dump("readelf", "-d", unpacked / "binaries" / "linux64" / "ShoulderModel.so")
    assert "libm.so.6" in re.findall(r"NEEDED.*\[(.+)\]", dynamic)
    # the C host links neither Python nor libm: an unresolved math symbol would fail its dlopen
    assert "libm.so" not in _dump("readelf", "-d", host)
    subject = sf.Subject.percentile("50F")
    task = load_holding_task(subject)
    out = tmp_path / "host.csv"
    settings = [
        a for name, value in start_values(subject, Options()).items() for a in ("--set", f"{name}={float(value)!r}")
    ]
    run = subprocess.run(
        [str(host), str(unpacked), str(_task_csv(tmp_path / "task.csv", task)), "-o", str(out), *settings],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    expected = analyze(task, subject).drop(columns="time_s")
    pd.testing.assert_frame_equal(
        in_table_units(pd.read_csv(out)[OUTPUT_NAMES].to_numpy(float)), expected, **SOLVER_TOLERANCE
    )


# ---- agreement with the Python API --------------------------------------------------------------------------


def test_load_holding_task_cosimulated_with_fmpy_equals_the_python_api(fmu_path):
    for code in ("5F", "95M"):
        subject = sf.Subject.percentile(code)
        task = load_holding_task(subject)
        # static frames: the posture does not move, so the causal and the zero-lag derivatives are both zero
        pd.testing.assert_frame_equal(
            simulate_task(fmu_path, task, subject), analyze(task, subject), **SOLVER_TOLERANCE
        )


def test_left_arm_and_static_mode_equal_the_python_api(fmu_path):
    subject = sf.Subject.percentile("50F")
    for task, options in ((load_holding_task(subject), Options(side="left")), (reach_task(), Options(dynamics=False))):
        pd.testing.assert_frame_equal(
            simulate_task(fmu_path, task, subject, options), analyze(task, subject, options), **SOLVER_TOLERANCE
        )


def quadratic_reach_task(n_frames: int = 30, rate_hz: float = 100.0) -> pd.DataFrame:
    """Elevation and elbow quadratic in time, with a hand load: the FMU's unfiltered derivatives (the parabola
    through the last three samples) and the analysis' central differences are both exact for it."""
    t = np.arange(n_frames) / rate_hz
    return validate_task(
        pd.DataFrame(
            {
                "time_s": t,
                "shoulder_plane_of_elevation_deg": 60.0,
                "shoulder_elevation_deg": 30 + 600 * t**2,
                "elbow_flexion_deg": 90 - 500 * t**2,
                "hand_force_y_N": 20.0,
                "hand_force_z_N": -60.0,
            }
        )
    )


#: One change per core option (SM_OPTION_TABLE): a subject (stature, mass, sex) or model options.
OPTION_CHANGES = {
    "stature": (sf.Subject(1.90, 80.0), {}),
    "mass": (sf.Subject(1.755, 100.0), {}),
    "sex": (sf.Subject(1.755, 80.0, "female"), {}),
    "side": (None, {"side": "left"}),
    "dynamics": (None, {"dynamics": False}),
    "specific_tension": (None, {"specific_tension_N_per_cm2": 60.0}),
    "strength_scale": (None, {"strength_scale": 0.5}),
    "stability_multiplier": (None, {"stability_multiplier": 0.5}),
    "ligaments": (None, {"ligaments": True}),
    "gravity": (None, {"gravity_mps2": 5.0}),
    "filter_cutoff": (None, {"filter_cutoff_hz": 6.0}),
}


def test_fmu_start_values_are_the_python_api_defaults_which_are_the_papers(description):
    # 88 N/cm^2 and the 6 Hz low-pass: Dickerson, Chaffin & Hughes (2007) 2.4.2 and 2.3.2
    assert Options() == Options(
        side="right",
        dynamics=True,
        specific_tension_N_per_cm2=88.0,
        strength_scale=1.0,
        stability_multiplier=1.0,
        ligaments=False,
        gravity_mps2=9.81,
        filter_cutoff_hz=6.0,
    )
    starts = {
        v.name: {"true": 1.0, "false": 0.0}.get(v.start, v.start)
        for v in description.modelVariables
        if v.causality == "parameter"
    }
    expected = start_values(sf.Subject.percentile("50M"), Options())
    assert {name: float(value) for name, value in starts.items()} == {name: float(v) for name, v in expected.items()}


def test_every_core_option_is_a_subject_field_or_an_option_and_has_a_change_below():
    assert set(SUBJECT_OPTIONS) | set(OPTION_FIELDS.values()) == set(CORE_OPTIONS) == set(OPTION_CHANGES)
    assert set(OPTION_FIELDS) | {"solver"} == {f.name for f in dataclasses.fields(Options)}


@pytest.mark.parametrize("option", OPTION_CHANGES)
def test_every_option_reaches_the_fmu_as_it_reaches_analyze(fmu_path, option):
    """Each option changed alone changes the FMU's result as it changes analyze's: with the filter off both
    differentiate the quadratic reach exactly, so the two agree to the solver's tolerance (the first two FMU frames
    have fewer samples, the analysis' last a one-sided difference; from those the solver starts warm from another
    point, so its iteration counts may differ). With the filter on, the two differentiate differently (zero-lag
    against causal, docs/fmu.md): both then move away from the unfiltered result."""
    task, base_subject, base = quadratic_reach_task(), sf.Subject(1.755, 80.0), Options(filter_cutoff_hz=None)
    subject, changes = OPTION_CHANGES[option]
    subject, options = subject or base_subject, dataclasses.replace(base, **changes)

    def compared(result):
        return result.iloc[2:-1].drop(columns="solver_iterations")

    unchanged = compared(analyze(task, base_subject, base))
    expected = compared(analyze(task, subject, options))
    actual = compared(simulate_task(fmu_path, task, subject, options))
    assert not np.allclose(expected.to_numpy(float), unchanged.to_numpy(float), **SOLVER_TOLERANCE)
    if option == "filter_cutoff":
        unfiltered = compared(simulate_task(fmu_path, task, base_subject, base))
        pd.testing.assert_frame_equal(unfiltered, unchanged, **SOLVER_TOLERANCE)
        assert not np.allclose(actual.to_numpy(float), unfiltered.to_numpy(float), **SOLVER_TOLERANCE)
    else:
        pd.testing.assert_frame_equal(actual, expected, **SOLVER_TOLERANCE)


def test_simulate_task_refuses_an_option_the_fmu_does_not_have(fmu_path):
    subject = sf.Subject.percentile("50M")
    with pytest.raises(sf.InputError, match=r"^field solver: the FMU solves with the native solver only, not 'osqp'"):
        simulate_task(fmu_path, quadratic_reach_task(), subject, Options(solver="osqp"))


@pytest.mark.parametrize("cutoff_hz", [6.0, 15.0])
def test_dynamic_reach_equals_the_core_with_the_same_causal_derivatives(fmu_path, cutoff_hz):
    subject = sf.Subject.percentile("50M")
    options = Options(filter_cutoff_hz=cutoff_hz)
    task = reach_task()
    q = posture_and_load(task)[:, : nat.NQ]
    qd, qdd = causal_derivatives(task.time_s.to_numpy(), q, cutoff_hz)
    expected = in_table_units(core_outputs(task, subject, options, qd, qdd))
    expected.insert(0, "time_s", task.time_s)
    actual = simulate_task(fmu_path, task, subject, options)
    pd.testing.assert_frame_equal(actual, expected, rtol=1e-7, atol=1e-7)
    inertial = actual.shoulder_moment_x_Nm - actual.shoulder_static_moment_x_Nm
    assert inertial.abs().max() > 0.1  # the dynamic terms are really exercised


def test_exact_posture_derivatives_from_the_master_replace_the_causal_estimate(fmu_dir, description):
    subject = sf.Subject.percentile("50M")
    task = reach_task(n_frames=130)
    t = task.time_s.to_numpy()
    s = np.clip(t, 0, 1)  # reach_task's minimum-jerk blend over 1 s and its exact derivatives
    rate = np.where(t < 1, 30 * s**2 - 60 * s**3 + 30 * s**4, 0.0)
    accel = np.where(t < 1, 60 * s - 180 * s**2 + 120 * s**3, 0.0)
    qd, qdd = np.zeros((len(t), nat.NQ)), np.zeros((len(t), nat.NQ))
    for name, amplitude_deg in (("shoulder_elevation", 85), ("shoulder_axial_rotation", 10), ("elbow_flexion", -80)):
        j = INPUT_NAMES.index(name)
        qd[:, j], qdd[:, j] = np.radians(amplitude_deg) * rate, np.radians(amplitude_deg) * accel
    expected = core_outputs(task, subject, Options(), qd, qdd)
    inst = Instance(fmu_dir, description)
    inst.initialize(**start_values(subject, Options()))
    posture = [inst.vr[n] for n in INPUT_NAMES[: nat.NQ]]
    inputs = posture_and_load(task)
    rows = []
    for k in range(len(t)):
        inst.fmu.setReal([inst.vr[n] for n in INPUT_NAMES], list(inputs[k]))
        inst.fmu.setRealInputDerivatives(posture * 2, [1] * nat.NQ + [2] * nat.NQ, list(qd[k]) + list(qdd[k]))
        inst.fmu.doStep(t[k], t[1] - t[0])
        rows.append(inst.outputs())
    np.testing.assert_allclose(np.array(rows), expected, rtol=1e-10, atol=1e-10)
    with pytest.raises(FMICallException):
        inst.fmu.setRealInputDerivatives([inst.vr["gh_position_x"]], [1], [0.0])
    assert "fmi2SetRealInputDerivatives: gh_position_x, order 1, value 0: expected an input" in inst.messages()
    inst.free()


def test_unfiltered_derivatives_are_those_of_the_parabola_through_the_last_three_samples(fmu_path):
    subject = sf.Subject.percentile("50M")
    task = reach_task(n_frames=60)
    t = task.time_s.to_numpy()
    q = posture_and_load(task)[:, : nat.NQ]
    qd, qdd = np.zeros_like(q), np.zeros_like(q)
    qd[1] = (q[1] - q[0]) / (t[1] - t[0])
    for k in range(2, len(t)):
        for j in range(nat.NQ):
            c = np.polyfit(t[k - 2 : k + 1] - t[k], q[k - 2 : k + 1, j], 2)
            qd[k, j], qdd[k, j] = c[1], 2 * c[0]
    options = Options(filter_cutoff_hz=None)
    expected = in_table_units(core_outputs(task, subject, options, qd, qdd))
    actual = simulate_task(fmu_path, task, subject, options).drop(columns="time_s")
    pd.testing.assert_frame_equal(actual, expected, rtol=1e-6, atol=1e-6)


def test_dynamic_reach_lags_the_zero_lag_analysis_by_the_filter_group_delay(fmu_path):
    """The causal filter's derivatives are the zero-lag ones delayed by its group delay sqrt(2)/w (37.5 ms at
    6 Hz) for motions well below the cut-off; the posture itself is used as given."""
    subject = sf.Subject.percentile("50M")
    task = reach_task(n_frames=200)
    fmu = simulate_task(fmu_path, task, subject)
    zero_lag = analyze(task, subject)
    t = task.time_s.to_numpy()
    delay = np.sqrt(2) / (2 * np.pi * 6.0)
    inner = (t > 0.2) & (t < 1.8)
    for axis in "xyz":
        static = f"shoulder_static_moment_{axis}_Nm"
        assert np.allclose(fmu[static], zero_lag[static], atol=0.005 * zero_lag[static].abs().max() + 1e-9)
    inertial_fmu = fmu.shoulder_moment_x_Nm - fmu.shoulder_static_moment_x_Nm
    inertial_zero_lag = zero_lag.shoulder_moment_x_Nm - zero_lag.shoulder_static_moment_x_Nm
    delayed = np.interp(t - delay, t, inertial_zero_lag)
    peak = inertial_zero_lag.abs().max()
    error_delayed = np.abs(inertial_fmu - delayed)[inner].max() / peak
    error_undelayed = np.abs(inertial_fmu - inertial_zero_lag)[inner].max() / peak
    assert error_delayed < 0.1 and error_delayed < 0.4 * error_undelayed


def test_outputs_follow_the_inputs_before_the_step(fmu_dir, description):
    """Direct feedthrough: outputs read after setting inputs are the frame for those inputs."""
    subject = sf.Subject.percentile("50M")
    task = load_holding_task(subject)
    inst = Instance(fmu_dir, description)
    inst.initialize(**start_values(subject, Options()))
    inputs = posture_and_load(task)
    for k in (0, 3):  # previews start from the same data (no step was committed): each is a first frame
        frame = task.iloc[[k]]
        expected = core_outputs(frame, subject, Options(), np.zeros((1, nat.NQ)), np.zeros((1, nat.NQ)))[0]
        inst.fmu.setReal([inst.vr[n] for n in INPUT_NAMES], list(inputs[k]))
        np.testing.assert_allclose(inst.outputs(), expected, rtol=1e-12, atol=1e-12)
    inst.free()


def test_two_instances_in_one_process_are_independent(fmu_dir, description):
    subjects = [sf.Subject.percentile("5F"), sf.Subject.percentile("95M")]
    tasks = [load_holding_task(s) for s in subjects]
    instances = [Instance(fmu_dir, description, name=f"worker{i}") for i in range(2)]
    for inst, subject in zip(instances, subjects):
        inst.initialize(**start_values(subject, Options()))
    rows = [[], []]
    for k in range(len(tasks[0])):  # interleaved steps
        for i, inst in enumerate(instances):
            inst.fmu.setReal([inst.vr[n] for n in INPUT_NAMES], list(posture_and_load(tasks[i])[k]))
            inst.fmu.doStep(float(k), 1.0)
            rows[i].append(inst.outputs())
    for i, subject in enumerate(subjects):
        expected = analyze(tasks[i], subject).drop(columns="time_s")
        pd.testing.assert_frame_equal(in_table_units(np.array(rows[i])), expected, **SOLVER_TOLERANCE)
        instances[i].free()
    assert not np.allclose(rows[0], rows[1])


# ---- FMU state, reset -------------------------------------------------------------------------------------


def _reach_inputs():
    task = reach_task(n_frames=80)
    return task.time_s.to_numpy(), posture_and_load(task)


def test_get_and_set_fmu_state_reproduce_the_continuation_exactly(fmu_dir, description):
    t, inputs = _reach_inputs()
    inst = Instance(fmu_dir, description)
    inst.initialize()
    inst.step_frames(inputs[:30], t[:30])
    state = inst.fmu.getFMUstate()
    first = inst.step_frames(inputs, t, first=30)
    inst.fmu.setFMUstate(state)
    again = inst.step_frames(inputs, t, first=30)
    assert np.array_equal(first, again)
    inst.fmu.freeFMUstate(state)
    inst.free()


def test_serialized_fmu_state_continues_exactly_in_a_new_instance(fmu_dir, description):
    t, inputs = _reach_inputs()
    inst = Instance(fmu_dir, description)
    inst.initialize(**start_values(sf.Subject.percentile("95F"), Options()))
    inst.step_frames(inputs[:25], t[:25])
    state = inst.fmu.getFMUstate()
    serialized = inst.fmu.serializeFMUstate(state)
    inst.fmu.freeFMUstate(state)
    first = inst.step_frames(inputs, t, first=25)
    inst.free()

    fresh = Instance(fmu_dir, description, name="restored")
    fresh.initialize()  # default subject: the state brings the 95F parameters back
    restored = fresh.fmu.deSerializeFMUstate(serialized)
    fresh.fmu.setFMUstate(restored)
    assert np.array_equal(fresh.step_frames(inputs, t, first=25), first)
    fresh.fmu.freeFMUstate(restored)
    with pytest.raises(FMICallException):
        fresh.fmu.deSerializeFMUstate(serialized[:-1])
    assert "the serialized state is rejected: its size does not match" in fresh.messages()
    fresh.free()


def _serialized(inst) -> bytes:
    state = inst.fmu.getFMUstate()
    blob = inst.fmu.serializeFMUstate(state)
    inst.fmu.freeFMUstate(state)
    return blob


def _with_checksum(body: bytes) -> bytes:
    """A serialized state's layout (docs/fmu.md): the content, then its CRC-32 (zlib's), little-endian."""
    return body + zlib.crc32(body).to_bytes(4, "little")


def test_a_serialized_state_carries_the_guid_and_a_crc32_of_its_whole_content(fmu_dir, description):
    t, inputs = _reach_inputs()
    inst = Instance(fmu_dir, description)
    inst.initialize()
    inst.step_frames(inputs[:10], t[:10])
    blob = _serialized(inst)
    assert _with_checksum(blob[:-4]) == blob
    assert blob[8 : 8 + len(description.guid)] == description.guid.encode()
    inst.free()


def test_a_corrupt_or_forged_state_is_rejected_and_leaves_the_instance_as_it_was(fmu_dir, description):
    """Every damaged state is either rejected with the target instance unchanged (its own state serializes to
    the same bytes, and it continues exactly as an untouched twin), or accepted and restores the original."""
    rng = np.random.default_rng(16)
    t, inputs = _reach_inputs()
    source = Instance(fmu_dir, description, name="source")
    source.initialize(**start_values(sf.Subject.percentile("95F"), Options()))
    source.step_frames(inputs[:25], t[:25])
    original = _serialized(source)
    stature = struct.pack("<d", sf.Subject.percentile("95F").stature_m)
    source.free()
    target, twin = (Instance(fmu_dir, description, name=name) for name in ("target", "twin"))
    for inst in (target, twin):
        inst.initialize(stature=1.6)
        inst.step_frames(inputs[:40], t[:40])
    before = _serialized(target)

    body = bytearray(original[:-4])
    at = body.index(stature, 64)  # the parameters come first after the 64-byte header
    body[at : at + 8] = struct.pack("<d", -1.6)
    negative_stature = _with_checksum(bytes(body))
    guid_flipped = bytearray(original)
    guid_flipped[8 + int(rng.integers(len(description.guid)))] ^= 0x01
    cases = {
        "random bytes": rng.bytes(len(original)),
        "one byte too many": original + b"\0",
        "truncated": original[:-1],
        "half": original[: len(original) // 2],
        "zero length": b"",
        "a flipped GUID byte": bytes(guid_flipped),
        "a flipped GUID byte, checksum recomputed": _with_checksum(bytes(guid_flipped[:-4])),
        "a valid header, a random body": original[:64] + rng.bytes(len(original) - 64),
        "a valid header, a random body, checksum recomputed": _with_checksum(
            original[:64] + rng.bytes(len(original) - 68)
        ),
        "a negative stature, checksum recomputed": negative_stature,
    }
    for bit in rng.choice(8 * (len(original) - 64), size=200, replace=False):
        flipped = bytearray(original)
        flipped[64 + bit // 8] ^= 1 << (bit % 8)
        cases[f"body bit {bit} flipped"] = bytes(flipped)
    for name, blob in cases.items():
        try:
            state = target.fmu.deSerializeFMUstate(blob)
        except FMICallException:
            assert _serialized(target) == before, name
            continue
        target.fmu.setFMUstate(state)
        target.fmu.freeFMUstate(state)
        assert _serialized(target) == original, f"{name}: accepted, but the restored state is not the original"
    messages = target.messages()
    for reason in (
        "its size does not match this FMU's state size",
        "its checksum does not match its content",
        "it was saved by an FMU with another GUID",
        "its parameters are invalid: stature = -1.6 m is outside the supported range",
    ):
        assert f"fmi2DeSerializeFMUstate: the serialized state is rejected: {reason}" in messages, reason

    # fmi2SetFMUstate checks the same on a state in memory: the forged body written into a saved state
    state = target.fmu.getFMUstate()
    ctypes.memmove(state, negative_stature, len(negative_stature) - 4)
    with pytest.raises(FMICallException):
        target.fmu.setFMUstate(state)
    assert (
        "fmi2SetFMUstate: the FMU state is rejected: its parameters are invalid: stature = -1.6 m" in target.messages()
    )
    target.fmu.freeFMUstate(state)
    assert _serialized(target) == before
    assert np.array_equal(target.step_frames(inputs, t, first=40), twin.step_frames(inputs, t, first=40))
    target.free()
    twin.free()


def test_reset_starts_over_as_a_new_instance(fmu_dir, description):
    t, inputs = _reach_inputs()
    inst = Instance(fmu_dir, description)
    inst.initialize(stature=1.6)
    first = inst.step_frames(inputs, t)
    inst.fmu.terminate()
    inst.fmu.reset()
    inst.initialize(stature=1.6)
    assert np.array_equal(inst.step_frames(inputs, t), first)
    inst.free()


# ---- bad input, call sequences, logging ------------------------------------------------------------------


def test_non_finite_input_is_an_error_naming_the_variable(fmu_dir, description):
    inst = Instance(fmu_dir, description)
    inst.initialize()
    for value in (np.nan, np.inf):
        with pytest.raises(FMICallException) as raised:
            inst.set(shoulder_elevation=value)
        assert raised.value.args and "status 3" in str(raised.value)
    assert "fmi2SetReal: shoulder_elevation = nan is not a finite number; the value is rejected" in inst.messages()
    assert "shoulder_elevation = inf" in inst.messages()
    inst.fmu.doStep(0.0, 0.01)  # the rejected values were not taken
    assert inst.outputs()[OUTPUT_NAMES.index("frame_status")] == 0
    inst.free()


def test_out_of_range_input_discards_the_step_and_a_saved_state_recovers(fmu_dir, description):
    inst = Instance(fmu_dir, description)
    inst.initialize()
    inst.set(shoulder_elevation=np.radians(30))
    inst.fmu.doStep(0.0, 0.01)
    state = inst.fmu.getFMUstate()
    inst.set(shoulder_elevation=np.radians(200))
    with pytest.raises(FMICallException) as raised:
        inst.fmu.doStep(0.01, 0.01)
    assert f"status {fmi2Discard}" in str(raised.value)
    assert "input shoulder_elevation = 200 deg is outside the supported range [0, 180] deg" in inst.messages(
        fmi2Discard
    )
    assert inst.fmu.getBooleanStatus(fmi2Terminated) == 1  # a shorter step would not help
    assert inst.fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(0.01)
    assert inst.outputs()[OUTPUT_NAMES.index("frame_status")] == nat.DISCARD
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.01, 0.01)  # after a discard only a restored state continues
    inst.fmu.setFMUstate(state)
    inst.set(shoulder_elevation=np.radians(35))
    inst.fmu.doStep(0.01, 0.01)
    inst.fmu.freeFMUstate(state)
    inst.free()


def test_simulate_task_reports_the_frame_the_fmu_discarded(fmu_path, monkeypatch):
    subject = sf.Subject.percentile("50M")
    task = reach_task(n_frames=20)
    task.loc[12, "elbow_flexion_deg"] = 170.0
    with pytest.raises(sf.InputError, match="task row 12, field elbow_flexion_deg: 170 deg is outside"):
        simulate_task(fmu_path, task, subject)  # the task check catches it first
    # whatever the FMU discards reaches the caller the same way, with the row and the FMU's message
    monkeypatch.setattr("shoulder_fmu.fmu.validate_task", lambda table, source: table)
    with pytest.raises(
        sf.InputError,
        match=r"^task row 12: fmi2DoStep at t = 0.12 s: input elbow_flexion = 170 deg is "
        r"outside the supported range \[-10, 160\] deg$",
    ):
        simulate_task(fmu_path, task, subject)


@pytest.mark.parametrize(
    "parameters, message",
    [
        (
            {"stature": 175.0},
            "fmi2ExitInitializationMode: invalid parameter: stature = 175 m is outside the supported range "
            "1-2.5 m (it looks like centimetres: give metres)",
        ),
        ({"mass": 5.0}, "invalid parameter: mass = 5 kg is outside the supported range"),
        ({"filter_cutoff": -1.0}, "invalid parameter: filter_cutoff = -1 Hz is outside the supported range 0-1000 Hz"),
        ({"gravity": 25.0}, "invalid parameter: gravity = 25 m/s2 is outside the supported range 0-20 m/s2"),
        ({"stability_multiplier": 0.0}, "invalid parameter: stability_multiplier = 0 is outside"),
    ],
)
def test_invalid_parameters_fail_initialization_with_the_parameter_named(fmu_dir, description, parameters, message):
    inst = Instance(fmu_dir, description)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.set(**parameters)
    inst.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        inst.fmu.exitInitializationMode()
    assert message in inst.messages()
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.0, 0.01)  # the instance is in the error state
    assert "fmi2DoStep: illegal call sequence (the instance is in the error state)" in inst.messages()
    inst.fmu.reset()  # and reset recovers it
    inst.initialize()
    inst.fmu.doStep(0.0, 0.01)
    inst.free()


def test_bad_arguments_are_errors_with_a_message(fmu_dir, description):
    inst = Instance(fmu_dir, description)
    inst.fmu.setupExperiment(startTime=0.0)
    with pytest.raises(FMICallException):
        inst.set(sex=2)
    assert "fmi2SetInteger: sex = 2: expected 0 to 1 (male female)" in inst.messages()
    inst.fmu.enterInitializationMode()
    inst.fmu.exitInitializationMode()
    cases = [
        (lambda: inst.fmu.setReal([12345], [0.0]), "fmi2SetReal: unknown value reference 12345"),
        (lambda: inst.fmu.setReal([inst.vr["gh_position_x"]], [0.0]), "gh_position_x is an output and cannot be set"),
        (lambda: inst.fmu.setReal([inst.vr["stature"]], [1.7]), "parameter stature is fixed: set it before"),
        (lambda: inst.fmu.getInteger([inst.vr["stature"]]), "stature (value reference 1) is of type Real"),
        (lambda: inst.fmu.doStep(0.5, 0.01), "currentCommunicationPoint = 0.5 s, but the FMU is at t = 0 s"),
        (lambda: inst.fmu.doStep(0.0, 0.0), "communicationStepSize = 0 s: expected a positive step"),
        (lambda: inst.fmu.setDebugLogging(True, ["logEverything"]), 'unknown log category "logEverything"'),
        (
            lambda: inst.fmu.getDirectionalDerivative(
                [inst.vr["gh_position_x"]], [inst.vr["shoulder_elevation"]], [1.0]
            ),
            "fmi2GetDirectionalDerivative: not provided",
        ),
    ]
    for call, message in cases:
        with pytest.raises(FMICallException):
            call()
        assert message in inst.messages(), message
    inst.fmu.doStep(0.0, 0.01)  # none of them changed the instance
    inst.free()


def test_illegal_call_sequences_are_errors(fmu_dir, description):
    inst = Instance(fmu_dir, description)
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.0, 0.01)
    with pytest.raises(FMICallException):
        inst.fmu.getReal([inst.vr["gh_position_x"]])
    with pytest.raises(FMICallException):
        inst.fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        inst.fmu.terminate()
    inst.initialize()
    with pytest.raises(FMICallException):
        inst.fmu.setupExperiment(startTime=0.0)
    with pytest.raises(FMICallException):
        inst.fmu.enterInitializationMode()
    inst.fmu.terminate()
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.0, 0.01)
    with pytest.raises(FMICallException):
        inst.set(shoulder_elevation=0.1)
    messages = inst.messages()
    for expected in (
        "fmi2DoStep: illegal call sequence (the instance is instantiated)",
        "fmi2GetReal: illegal call sequence (the instance is instantiated)",
        "fmi2ExitInitializationMode: illegal call sequence (the instance is instantiated)",
        "fmi2Terminate: illegal call sequence (the instance is instantiated)",
        "fmi2SetupExperiment: illegal call sequence (the instance is between steps)",
        "fmi2EnterInitializationMode: illegal call sequence (the instance is between steps)",
        "fmi2DoStep: illegal call sequence (the instance is terminated)",
        "fmi2SetReal: illegal call sequence (the instance is terminated)",
    ):
        assert expected in messages
    inst.free()


def test_random_call_sequences_never_crash_and_outputs_stay_finite(fmu_dir, description):
    """Seeded random FMI calls, legal or not, with random values (NaN, huge, negative steps): every call
    returns a status, and whatever the instance reports is finite."""
    rng = np.random.default_rng(7)
    inst = Instance(fmu_dir, description)
    vrs = list(inst.vr.values()) + [0, 999, 5000]
    reals = [np.nan, np.inf, -1e9, 0.0, 0.3, 1.7, 80.0, -25.0]
    states = []
    clock = [0.0]
    completed = {"step": 0, "get": 0}

    def call(kind):
        f = inst.fmu
        if kind == "set":
            f.setReal([int(rng.choice(vrs))], [float(rng.choice(reals))])
        elif kind == "step":
            h = float(rng.choice([0.01, 0.02, -0.01, 0.0]))
            t = clock[0] if rng.random() < 0.8 else clock[0] + 1.0
            f.doStep(t, h)
            clock[0] = t + h
            completed["step"] += 1
        elif kind == "get":
            assert np.all(np.isfinite(inst.outputs()))
            completed["get"] += 1
        elif kind == "save":
            states.append(f.getFMUstate())
        elif kind == "restore" and states:
            f.setFMUstate(states[int(rng.integers(len(states)))])
        elif kind == "reset":
            f.reset()
        elif kind == "init":
            f.setupExperiment(startTime=clock[0])
            f.enterInitializationMode()
            f.exitInitializationMode()
        elif kind == "terminate":
            f.terminate()

    kinds = ["set"] * 3 + ["step"] * 6 + ["get"] * 2 + ["save", "restore", "reset", "init", "init", "terminate"]
    for _ in range(1000):
        kind = str(rng.choice(kinds))
        try:
            call(kind)
            if kind in ("restore", "reset"):
                clock[0] = 0.0 if kind == "reset" else inst.fmu.getRealStatus(fmi2LastSuccessfulTime)
        except FMICallException:
            pass
    for state in states:
        inst.fmu.freeFMUstate(state)
    assert any(s >= fmi2Error for s, _, _ in inst.log)  # the sequence did exercise the error paths
    assert min(completed.values()) >= 30, completed  # and the working ones
    inst.free()


def test_log_categories_follow_set_debug_logging(fmu_dir, description):
    inst = Instance(fmu_dir, description, logging_on=False)
    inst.initialize()
    assert not [c for _, c, _ in inst.log if c == "logFmiCalls"]  # the call trace is off by default
    inst.fmu.setDebugLogging(True, ["logFmiCalls"])
    inst.fmu.doStep(0.0, 0.01)
    assert any(c == "logFmiCalls" and "fmi2DoStep" in m for _, c, m in inst.log)
    inst.fmu.setDebugLogging(False, ["logStatusError"])
    count = len(inst.log)
    with pytest.raises(FMICallException):
        inst.fmu.setReal([99999], [0.0])
    assert [c for _, c, _ in inst.log[count:]] == ["logFmiCalls"]  # the trace of the call, not its error
    count = len(inst.log)
    inst.fmu.setDebugLogging(False, [])  # every category off
    inst.fmu.doStep(0.01, 0.01)
    assert [m for _, _, m in inst.log[count:]] == ["fmi2SetDebugLogging()"]  # traced before it switched off
    inst.free()


def test_log_messages_are_escaped_for_the_printf_style_logger(fmu_dir, description):
    """FMI 2.0 passes the message as a format: a '%' in it must arrive as '%%'."""
    inst = Instance(fmu_dir, description, name="at 50% load", logging_on=True)
    assert any('fmi2Instantiate("at 50%% load"' in m for _, _, m in inst.log)
    inst.free()


def test_capacity_exceeded_is_a_boolean_output_set_for_an_impossible_load(fmu_path):
    subject = sf.Subject.percentile("5F")
    task = load_holding_task(subject, loads_N=(0, 2000))
    result = simulate_task(fmu_path, task, subject)
    assert result.capacity_exceeded.tolist() == [0, 1]


# ---- a second, independent host: ecospy ----------------------------------------------------------------------


def _ecospy():
    """ecospy (the Ecos co-simulation engine, C++), or None and the reason where it cannot load. Its library
    needs libtbb.so.12, which the tbb wheel installs in the environment's lib/, not on the library path: loaded
    first by its path, it resolves ecospy's dependency by name."""
    try:
        ctypes.CDLL(str(pathlib.Path(sys.prefix) / "lib" / "libtbb.so.12"), mode=ctypes.RTLD_GLOBAL)
        import ecospy
    except (OSError, ImportError) as exc:
        return None, str(exc)
    return ecospy, ""


def test_ecospy_cosimulates_the_example_task_as_the_python_api(fmu_path, description):
    ecospy, why = _ecospy()
    if ecospy is None:
        pytest.skip(f"ecospy cannot be loaded here ({why}): the FMU was not run in the second host")
    subject = sf.Subject.percentile("50M")  # the example's worker
    task = load_holding_task(subject)
    values = start_values(subject, Options())
    # Ecos sets no Enumerations (sex, side): this worker has the FMU's start values for them
    assert (values.pop("sex"), values.pop("side")) == (0, 0)
    kinds = {v.name: v.type for v in description.modelVariables}
    inputs = posture_and_load(task)
    rows = []
    ecospy.EcosLib.set_log_level("warn")
    with ecospy.EcosSimulationStructure() as structure:
        structure.add_model("shoulder", str(fmu_path))
        structure.add_parameter_set(
            "worker",
            {f"shoulder::{name}": value if isinstance(value, bool) else float(value) for name, value in values.items()},
        )
        with ecospy.EcosSimulation(structure=structure, step_size=float(task.time_s.diff().iloc[1])) as sim:
            assert sim.init(parameter_set="worker")
            assert sim.get_real("shoulder::stature") == subject.stature_m
            read = {"Real": sim.get_real, "Integer": sim.get_integer, "Boolean": sim.get_bool}
            for frame in inputs:
                for name, value in zip(INPUT_NAMES, frame):
                    sim.set_real(f"shoulder::{name}", float(value))
                sim.step()
                rows.append([float(read[kinds[name]](f"shoulder::{name}")) for name in OUTPUT_NAMES])
            sim.terminate()
    expected = analyze(task, subject).drop(columns="time_s")
    pd.testing.assert_frame_equal(in_table_units(np.array(rows)), expected, **SOLVER_TOLERANCE)


# ---- the C host ------------------------------------------------------------------------------------------


def _task_csv(path: pathlib.Path, task: pd.DataFrame) -> pathlib.Path:
    task.drop(columns=[c for c in task.columns if c == "side"]).to_csv(path, index=False, float_format="%.17g")
    return path


def test_c_host_runs_the_example_through_dlopen(fmu_dir, host, tmp_path):
    subject = sf.Subject.percentile("50M")
    task = load_holding_task(subject)
    out = tmp_path / "host.csv"
    run = subprocess.run(
        [str(host), str(fmu_dir), str(_task_csv(tmp_path / "task.csv", task)), "-o", str(out)],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    table = pd.read_csv(out)
    assert list(table.columns) == ["time"] + OUTPUT_NAMES
    expected = analyze(task, subject).drop(columns="time_s")
    pd.testing.assert_frame_equal(in_table_units(table[OUTPUT_NAMES].to_numpy(float)), expected, **SOLVER_TOLERANCE)


def test_c_host_reports_a_bad_task_file(fmu_dir, host, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,shoulder_elevation_deg\n0,10\n1,abc\n")
    run = subprocess.run([str(host), str(fmu_dir), str(bad)], capture_output=True, text=True)
    assert run.returncode == 2
    assert "bad.csv: line 3, column 2: expected a finite number" in run.stderr


def _wine() -> str | None:
    return (
        shutil.which("wine64")
        or shutil.which("wine")
        or next((p for p in ("/usr/lib/wine/wine64",) if os.access(p, os.X_OK)), None)
    )


@pytest.mark.skipif(
    _wine() is None,
    reason="Wine is not installed (Debian: wine64, which make system-deps installs): the Windows binary was not run",
)
def test_windows_binary_under_wine_cosimulates_as_the_linux_binary(fmu_dir, host, tmp_path):
    """The C host cross-compiled for Windows the same way as the FMU, run under Wine on binaries/win64 (one
    Wine start): the dynamic reach with the state saved, serialized and restored halfway, against the Linux
    host on binaries/linux64. The math libraries differ (Windows' UCRT, here Wine's, and glibc) in the last
    bits, so the outputs agree to rounding carried through the solver, not bit for bit."""
    exe = tmp_path / "fmu_host.exe"
    # run outside the checkout: zig names its C library sources relative to the working directory when it can,
    # and worktrees with the same relative .venv path would then invalidate each other's cache entries
    subprocess.run(
        [
            sys.executable,
            "-m",
            "ziglang",
            "cc",
            "-target",
            "x86_64-windows-gnu",
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-O2",
            f"-I{fmi2_headers_dir()}",
            str(HOST_SOURCE),
            "-o",
            str(exe),
        ],
        check=True,
        cwd=tmp_path,
    )
    task = _task_csv(tmp_path / "task.csv", reach_task(load_N=-40.0))
    linux = subprocess.run(
        [str(host), str(fmu_dir), str(task), "-o", str(tmp_path / "linux.csv")], capture_output=True, text=True
    )
    assert linux.returncode == 0, linux.stderr
    env = {
        **os.environ,
        "WINEPREFIX": str(tmp_path / "wine"),
        "WINEDEBUG": "-all",
        "WINEDLLOVERRIDES": "mscoree,mshtml=",
    }  # no Mono or Gecko installer in the new prefix
    env.pop("DISPLAY", None)
    windows = subprocess.run(
        [_wine(), str(exe), str(fmu_dir), str(task), "-o", str(tmp_path / "windows.csv")],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert windows.returncode == 0, windows.stdout + windows.stderr
    expected, actual = pd.read_csv(tmp_path / "linux.csv"), pd.read_csv(tmp_path / "windows.csv")
    assert list(actual.columns) == list(expected.columns) and len(actual) == len(expected) == len(reach_task())
    kinds = {v.name: v.type for v in read_model_description(str(fmu_dir)).modelVariables}
    exact = ["time"] + [n for n in OUTPUT_NAMES if kinds[n] != "Real"]
    pd.testing.assert_frame_equal(actual[exact], expected[exact])
    # the residual of the equilibrium is rounding by definition: small on both, not equal
    assert (actual.equilibrium_residual < 1e-8).all() and (expected.equilibrium_residual < 1e-8).all()
    real = [n for n in OUTPUT_NAMES if kinds[n] == "Real" and n != "equilibrium_residual"]
    # relative to each output's range over the reach, or in SI units for outputs that stay below 1 (muscles at
    # rest carry the solver's 1e-10 N); the muscle forces are one vector of the solve, so relative to its largest
    # (rounding carried through the solver moves a 1 N muscle beside 1 kN ones by nanonewtons)
    scale = expected[real].abs().max().clip(lower=1.0)
    muscles = [n for n in real if n.startswith("muscle_")]
    scale[muscles] = scale[muscles].max()
    np.testing.assert_array_less((actual[real] - expected[real]).abs(), 1e-9 * scale + 1e-9 * expected[real].abs())


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed (make system-deps)")
def test_c_host_under_valgrind_has_no_leaks_or_invalid_accesses(fmu_dir, host, tmp_path):
    task = reach_task(n_frames=5)
    run = subprocess.run(
        [
            "valgrind",
            "--leak-check=full",
            "--show-leak-kinds=definite,indirect,possible",
            "--errors-for-leak-kinds=definite,indirect,possible",
            "--error-exitcode=99",
            str(host),
            str(fmu_dir),
            str(_task_csv(tmp_path / "task.csv", task)),
            "-o",
            str(tmp_path / "o.csv"),
            "--set",
            "stature=1.6",
            "--set",
            "sex=1",
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert "ERROR SUMMARY: 0 errors" in run.stderr
    assert "All heap blocks were freed" in run.stderr
