"""A thin Python mirror of the native model/data pair: build a model for a subject, run frames in one call."""

from __future__ import annotations

import ctypes
import dataclasses
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pandas as pd

from shoulder_fmu import _native as nat
from shoulder_fmu.errors import InputError
from shoulder_fmu.solvers import BACKENDS
from shoulder_fmu.subject import Subject

SEGMENTS = ("upper_arm", "forearm", "hand")
#: Solvers of the load-sharing problem: the core's interior-point method, and two Python references that solve
#: the same assembled problem (shoulder_fmu.solvers).
SOLVERS = BACKENDS
#: Native solver status codes (sm_ipm_status) of the reference backends' status names; Clarabel's "almost
#: solved" (cvxpy's inaccurate) is, like the native max_iter, a last iterate short of the tolerance.
_STATUS_CODE = {**{name: code for code, name in nat.IPM_STATUS_NAMES.items()}, "inaccurate": 1}
_FLAG = nat.QUANTITY["FLAG"]

#: The core's options (SM_OPTION_TABLE) by name.
CORE_OPTIONS = {row["name"]: row for row in nat.OPTIONS}
#: The core options a Subject sets (stature_m, mass_kg, sex) and those Options fields set, by field.
SUBJECT_OPTIONS = ("stature", "mass", "sex")
OPTION_FIELDS = {
    "side": "side",
    "dynamics": "dynamics",
    "specific_tension_N_per_cm2": "specific_tension",
    "strength_scale": "strength_scale",
    "stability_multiplier": "stability_multiplier",
    "ligaments": "ligaments",
    "gravity_mps2": "gravity",
    "filter_cutoff_hz": "filter_cutoff",
}


def _api_value(name: str, si: float):
    """A core option's value as the Python API gives it: an item name, a bool, or a number in the table unit."""
    row = CORE_OPTIONS[name]
    if row["items"]:
        return row["items"][int(si)]
    if row["quantity"] == _FLAG:
        return bool(si)
    return si * nat.QUANTITIES[row["quantity"]]["factor"]


def _default(name: str):
    return _api_value(name, CORE_OPTIONS[name]["default"])


#: Frames per block of ``ShoulderModel.run``'s two stages: small enough that the two threads start together
#: (a block is about 15 ms of work) and its hand-over buffer stays small (2.3 MB).
STAGE_BLOCK = 256

#: the strength scales the core accepts; batch subject files and population sampling keep within them
STRENGTH_SCALE_RANGE = (CORE_OPTIONS["strength_scale"]["min"], CORE_OPTIONS["strength_scale"]["max"])


@dataclasses.dataclass(frozen=True)
class Options:
    """Model options, in table units (specific tension in N/cm^2, gravity in m/s^2, the cut-off in Hz; None or 0:
    no filter). The defaults and supported ranges are the core's (sm_options): 88 N/cm^2, 6 Hz, ...; ``solver`` picks
    the load-sharing solver (shoulder_fmu.solvers)."""

    side: str = _default("side")
    dynamics: bool = _default("dynamics")
    specific_tension_N_per_cm2: float = _default("specific_tension")
    strength_scale: float = _default("strength_scale")
    stability_multiplier: float = _default("stability_multiplier")
    ligaments: bool = _default("ligaments")
    gravity_mps2: float = _default("gravity")
    filter_cutoff_hz: float | None = _default("filter_cutoff")
    solver: str = "native"

    def __post_init__(self):
        if self.side not in nat.SIDES:
            raise InputError(f"side {self.side!r}: expected 'right' or 'left'", field="side")
        if self.solver not in SOLVERS:
            raise InputError(f"solver {self.solver!r}: expected one of {', '.join(SOLVERS)}", field="solver")


def native_options(subject: Subject, options: Options | None = None) -> dict[str, float]:
    """The core's options (sm_options) for a subject and model options, by their names in SI units, codes and flags
    as numbers: what ShoulderModel makes the model from, and the FMU's parameter values."""
    options = options or Options()
    given = {"stature": subject.stature_m, "mass": subject.mass_kg, "sex": subject.sex}
    given.update((name, getattr(options, field)) for field, name in OPTION_FIELDS.items())
    values = {}
    for name, value in given.items():
        row = CORE_OPTIONS[name]
        if row["items"]:
            values[name] = row["items"].index(value)
        elif row["quantity"] == _FLAG:
            values[name] = int(bool(value))
        else:  # a cut-off of None: no filter, 0 in the core
            values[name] = (value or 0.0) / nat.QUANTITIES[row["quantity"]]["factor"]
    return values


def _native_struct(subject: Subject, options: Options | None) -> nat.Options:
    return nat.Options(**native_options(subject, options))


def _option_error(message: str) -> InputError:
    """The core's one-line option error as an InputError naming the subject or the Options field."""
    name = message.split(" ", 1)[0]
    fields = {core: field for field, core in OPTION_FIELDS.items()}
    return InputError(message, field=fields.get(name, "subject"))  # stature, mass, sex or the subject's geometry


def check_options(subject: Subject, options: Options | None = None) -> None:
    """InputError unless the core supports the subject and options (its range check; no model is made)."""
    err = ctypes.create_string_buffer(512)
    if nat.sm_check_options(ctypes.byref(_native_struct(subject, options)), err, len(err)) != nat.OK:
        raise _option_error(err.value.decode())


class ShoulderModel:
    """The native model scaled to ``subject`` with ``options``, and two data instances: ``run`` keeps the
    geometry's warm start in one and the solver's in the other (the core's two stages); the other methods use the
    solver's alone. ``threads``: 2 runs the stages in two threads, for a process with a core to spare; 1 runs them
    in the calling thread, for processes that fill the cores between them (a batch's workers), since two threads
    at once take 10-20 % more CPU time. The numbers are the same either way."""

    def __init__(self, subject: Subject, options: Options | None = None, threads: int = 2):
        if threads not in (1, 2):
            raise ValueError(f"threads must be 1 or 2, got {threads!r}")
        self.subject = subject
        self.options = options or Options()
        self.threads = threads
        err = ctypes.create_string_buffer(512)
        handle = ctypes.c_void_p()
        if (
            nat.sm_model_create(
                ctypes.byref(_native_struct(subject, self.options)), ctypes.byref(handle), err, len(err)
            )
            != nat.OK
        ):
            raise _option_error(err.value.decode())
        self._model = handle
        self._data, self._prepare_data = ctypes.c_void_p(), ctypes.c_void_p()
        for data in (self._data, self._prepare_data):
            if nat.sm_data_create(self._model, ctypes.byref(data)) != nat.OK:
                raise MemoryError("could not allocate the model data")  # __del__ frees what was made

    def __del__(self):
        for data in (getattr(self, "_data", None), getattr(self, "_prepare_data", None)):
            if data:
                nat.sm_data_free(data)
        if getattr(self, "_model", None):
            nat.sm_model_free(self._model)

    def segments(self) -> pd.DataFrame:
        """Body segment parameters after scaling: length_m, mass_kg, com_m (from the proximal joint) and the
        principal moments of inertia about the centre of mass, inertia_{x,y,z}_kgm2 (ISB axes, y long)."""
        rows = []
        for i, name in enumerate(SEGMENTS):
            s = nat.sm_model_segment(self._model, i).contents
            rows.append(
                dict(
                    segment=name,
                    length_m=s.length,
                    mass_kg=s.mass,
                    com_m=s.com,
                    inertia_x_kgm2=s.inertia[0],
                    inertia_y_kgm2=s.inertia[1],
                    inertia_z_kgm2=s.inertia[2],
                )
            )
        return pd.DataFrame(rows).set_index("segment")

    def reset(self) -> None:
        """Forget the warm start (the next frame is solved from scratch)."""
        nat.sm_data_reset(self._data)
        nat.sm_data_reset(self._prepare_data)

    def run(self, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Run frames through the core, warm-starting each from the one before (``sm_run``'s numbers).

        ``inputs`` is (n, NINPUT_DOUBLES) in SI units: the inputs of ``_native.INPUTS`` (q in rad, then hand force
        N and moment N m), then dq/dt (rad/s) and d2q/dt2 (rad/s^2). Returns (outputs (n, NOUT) in SI units in the
        order of ``_native.OUTPUTS``, status per frame).
        """
        x = np.ascontiguousarray(inputs, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != nat.NINPUT_DOUBLES:
            raise ValueError(f"inputs must be (n, {nat.NINPUT_DOUBLES}), got {x.shape}")
        out = np.zeros((len(x), nat.NOUT))
        status = np.zeros(len(x), dtype=np.intc)
        if self.options.solver == "native":
            self._run_in_stages(x, out, status)
        else:
            for i in range(len(x)):
                status[i] = self._step_with_reference_solver(x[i], out[i])
        return out, status

    def _run_in_stages(self, x: np.ndarray, out: np.ndarray, status: np.ndarray) -> None:
        """The core's two stages (sm_run_prepare, sm_run_solve: sm_run's numbers bit for bit) over blocks of
        STAGE_BLOCK frames, in two threads (``threads``) when there is more than one block: the next block is
        prepared while this one is solved (the native calls release the GIL). The geometry's warm start is kept in
        ``_prepare_data``, the solver's in ``_data``."""
        starts = range(0, len(x), STAGE_BLOCK)
        buffers = [np.empty(min(len(x), STAGE_BLOCK) * nat.PREPARED_SIZE, np.uint8) for _ in starts[:2]]

        def prepare(k: int) -> None:
            block = x[starts[k] : starts[k] + STAGE_BLOCK]
            buffer = buffers[k % 2].ctypes.data_as(ctypes.c_void_p)
            nat.sm_run_prepare(self._model, self._prepare_data, len(block), nat.as_double_ptr(block), buffer)

        def solve(k: int) -> None:
            first, n = starts[k], min(STAGE_BLOCK, len(x) - starts[k])
            buffer = buffers[k % 2].ctypes.data_as(ctypes.c_void_p)
            nat.sm_run_solve(
                self._model, self._data, n, buffer, nat.as_double_ptr(out[first:]), nat.as_int_ptr(status[first:])
            )

        if self.threads == 1 or len(starts) <= 1:
            for k in range(len(starts)):
                prepare(k)
                solve(k)
            return
        with ThreadPoolExecutor(max_workers=1, thread_name_prefix="shoulder-fmu-prepare") as ahead:
            prepared = ahead.submit(prepare, 0)
            for k in range(len(starts)):
                prepared.result()
                if k + 1 < len(starts):  # its buffer was solved in the last round
                    prepared = ahead.submit(prepare, k + 1)
                solve(k)

    def frame_problem(self, frame_inputs: np.ndarray, relax_capacity: bool = False):
        """The assembled load-sharing problem of one frame (shoulder_fmu.solvers.Problem, SM_X_* unknown order),
        or None when the frame's input is discarded. The core's state (warm start) is that of this frame after."""
        from shoulder_fmu.solvers import Problem

        x = np.ascontiguousarray(frame_inputs, dtype=np.float64).reshape(nat.NINPUT_DOUBLES)
        A, b = np.zeros((nat.NEQ, nat.NX)), np.zeros(nat.NEQ)
        w, lo, hi = np.zeros(nat.NX), np.zeros(nat.NX), np.zeros(nat.NX)
        s = nat.sm_frame_problem(
            self._model,
            self._data,
            nat.as_double_ptr(x),
            int(relax_capacity),
            nat.as_double_ptr(A),
            nat.as_double_ptr(b),
            nat.as_double_ptr(w),
            nat.as_double_ptr(lo),
            nat.as_double_ptr(hi),
        )
        return None if s >= nat.DISCARD else Problem(A, b, w, lo, hi)

    def _step_with_reference_solver(self, frame_inputs: np.ndarray, out: np.ndarray) -> int:
        """One frame with the load-sharing problem solved in Python: the bounded problem, else the relaxed one."""
        from shoulder_fmu.solvers import solve

        bounded = self.frame_problem(frame_inputs)
        if bounded is None:
            nat.sm_step(
                self._model, self._data, nat.as_double_ptr(np.ascontiguousarray(frame_inputs)), nat.as_double_ptr(out)
            )
            return int(out[nat.OUTPUT_INDEX["frame_status"]])
        solution = solve(bounded, self.options.solver)
        iterations, capacity_exceeded = solution.iterations, 0
        if solution.status != "converged":
            solution = solve(self.frame_problem(frame_inputs, relax_capacity=True), self.options.solver)
            iterations += solution.iterations
            muscles = slice(0, nat.NMUSCLE)
            capacity_exceeded = int(np.any(solution.x[muscles] > bounded.hi[muscles] * (1 + 1e-9)))
        x = np.ascontiguousarray(solution.x)
        return nat.sm_frame_solution(
            self._model,
            self._data,
            nat.as_double_ptr(x),
            _STATUS_CODE[solution.status],
            iterations,
            capacity_exceeded,
            nat.as_double_ptr(out),
        )

    def run_geometry(self, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Like ``run``, also returning each frame's geometry: a structured array of ``_native.GEOMETRY_DTYPE``
        (one record per frame, SI units, global frame; zeros for discarded frames)."""
        x = np.ascontiguousarray(inputs, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != nat.NINPUT_DOUBLES:
            raise ValueError(f"inputs must be (n, {nat.NINPUT_DOUBLES}), got {x.shape}")
        out = np.zeros((len(x), nat.NOUT))
        status = np.zeros(len(x), dtype=np.intc)
        geometry = np.zeros(len(x), dtype=nat.GEOMETRY_DTYPE)
        nat.sm_run_geometry(
            self._model,
            self._data,
            len(x),
            nat.as_double_ptr(x),
            nat.as_double_ptr(out),
            nat.as_int_ptr(status),
            geometry.ctypes.data_as(ctypes.c_void_p),
        )
        return out, status, geometry

    def muscles(self) -> pd.DataFrame:
        """The 38 muscle elements: the bodies of origin and insertion and the PCSA (cm^2)."""
        return pd.DataFrame(
            [
                dict(
                    muscle=name,
                    origin_body=nat.BODIES[nat.sm_muscle_body(self._model, i, 0)],
                    insertion_body=nat.BODIES[nat.sm_muscle_body(self._model, i, 1)],
                    pcsa_cm2=nat.sm_muscle_pcsa(self._model, i) * 1e4,
                )
                for i, name in enumerate(nat.MUSCLES)
            ]
        ).set_index("muscle")

    def frame_message(self, frame_inputs: np.ndarray) -> str:
        """The core's message for one frame (reruns it alone; the batch keeps only the last message)."""
        x = np.ascontiguousarray(frame_inputs, dtype=np.float64).reshape(nat.NINPUT_DOUBLES)
        out = np.zeros(nat.NOUT)
        nat.sm_step(self._model, self._data, nat.as_double_ptr(x), nat.as_double_ptr(out))
        return nat.sm_data_message(self._data).decode()
