"""The muscle force problem on its own (seed 2.4.4, SPEC 4.4) and three ways to solve it:

    minimise  sum_i w_i x_i^3   subject to   A x = b,   lo <= x <= hi

``w_i >= 0``, and ``w_i > 0`` only where ``lo_i >= 0`` (the muscles, ``w_i = 1/PCSA_i^3``); ``lo_i == hi_i``
fixes ``x_i``; infinite bounds are absent. ``backend="native"`` is the core's interior-point method, the one
the model runs every frame; ``"osqp"`` (sequential QP on the cubic) and ``"cvxpy"`` (the exact cubic with
power cones, solved by Clarabel) are independent references for tests and benchmarks. Method and
convergence criterion of each: docs/solver.md.

    >>> problem = random_shoulder_problem(np.random.default_rng(0))
    >>> solve(problem).status
    'converged'
"""

from __future__ import annotations

import ctypes
import warnings
from dataclasses import dataclass

import numpy as np

from shoulder_fmu import _native
from shoulder_fmu.errors import InputError

BACKENDS = ("native", "osqp", "cvxpy")
TOLERANCE = 1e-9  #: relative tolerance every backend is driven to (native defaults, sm_ipm_default_settings)
ADMM_TOLERANCE = 1e-6  #: OSQP's own tolerance before polishing (see _solve_osqp)
#: the OSQP backend's stationarity when the line search finds no descent (SPEC 8: objectives agree to 1e-6)
STALL_TOLERANCE = 1e-7
MIN_STEP = 1e-6  #: a step towards the QP solution shortened beyond this makes no progress


@dataclass
class Problem:
    """One instance: ``A`` (m, n), ``b`` (m), ``w`` (n) cost weights, bounds ``lo``/``hi`` (n, +-inf for none),
    optional starting guess ``x0`` (n), e.g. the previous frame's solution."""

    A: np.ndarray
    b: np.ndarray
    w: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    x0: np.ndarray | None = None

    def __post_init__(self):
        self.A = np.ascontiguousarray(self.A, dtype=np.float64)
        if self.A.ndim != 2:
            raise InputError(f"expected a 2-D matrix, got shape {self.A.shape}", field="A")
        m, n = self.A.shape
        for name, size in (("b", m), ("w", n), ("lo", n), ("hi", n), ("x0", n)):
            value = getattr(self, name)
            if value is None:
                continue
            value = np.ascontiguousarray(value, dtype=np.float64)
            if value.shape != (size,):
                raise InputError(f"expected shape ({size},) to match A {self.A.shape}, got {value.shape}", field=name)
            setattr(self, name, value)
        if not (1 <= n <= _native.IPM_MAXN and 1 <= m <= _native.IPM_MAXM):
            raise InputError(
                f"A is {m} x {n}: the solver takes 1 to {_native.IPM_MAXM} equalities and 1 to {_native.IPM_MAXN} variables",
                field="A",
            )

    @property
    def shape(self) -> tuple[int, int]:
        return self.A.shape


@dataclass
class Solution:
    x: np.ndarray
    objective: float  #: sum w x^3
    status: str  #: converged | max_iter | infeasible | numerical (cvxpy also: inaccurate, Clarabel's "almost")
    iterations: int  #: interior-point iterations (native), QP solves (osqp), Clarabel iterations (cvxpy)
    residual: float  #: |A x - b|_2, in the units of b
    message: str = ""


def _native_call(problem: Problem, max_iter: int | None = None) -> tuple[np.ndarray, _native.IpmInfo]:
    settings = _native.IpmSettings()
    _native.sm_ipm_default_settings(ctypes.byref(settings))
    if max_iter is not None:
        settings.max_iter = max_iter
    x = np.zeros(problem.A.shape[1]) if problem.x0 is None else problem.x0.copy()
    settings.warm_start = int(problem.x0 is not None)
    work = np.zeros(-(-_native.sm_ipm_work_size() // 8), dtype=np.float64)
    info = _native.IpmInfo()
    m, n = problem.A.shape
    ptr = _native.as_double_ptr
    _native.sm_ipm_solve(
        work.ctypes.data_as(ctypes.c_void_p),
        ctypes.byref(settings),
        n,
        m,
        ptr(problem.A),
        ptr(problem.b),
        ptr(problem.w),
        ptr(problem.lo),
        ptr(problem.hi),
        ptr(x),
        ctypes.byref(info),
    )
    if info.status == 4:
        raise InputError(info.message.decode(), source="solver problem")
    return x, info


def check(problem: Problem) -> None:
    """Raises InputError when the core would reject the problem (NaN, lo > hi, a zero row of A, ...)."""
    _native_call(problem, max_iter=0)


def solve(problem: Problem, backend: str = "native") -> Solution:
    """Solves ``problem`` with one of BACKENDS; bad input raises InputError naming the field."""
    if backend not in BACKENDS:
        raise InputError(f"unknown solver backend {backend!r}: expected one of {', '.join(BACKENDS)}", field="backend")
    if backend == "native":
        x, info = _native_call(problem)
        return Solution(
            x,
            info.objective,
            _native.IPM_STATUS_NAMES[info.status],
            info.iterations,
            info.residual,
            info.message.decode(),
        )
    check(problem)
    return _solve_osqp(problem) if backend == "osqp" else _solve_cvxpy(problem)


def _finish(problem: Problem, x: np.ndarray, status: str, iterations: int, message: str = "") -> Solution:
    x = np.where(np.isfinite(x), x, 0.0)
    return Solution(
        x, float(problem.w @ x**3), status, iterations, float(np.linalg.norm(problem.A @ x - problem.b)), message
    )


def _scales(problem: Problem) -> tuple[float, float]:
    """Force scale tau (largest entry of the least-norm solution of A x = b) and objective scale kappa
    (largest w tau^3 becomes 1), so that the reference solvers see numbers of order one."""
    tau = float(np.max(np.abs(np.linalg.lstsq(problem.A, problem.b, rcond=None)[0]), initial=0.0)) or 1.0
    largest = float(np.max(problem.w)) * tau**3
    return tau, (1.0 / largest if largest > 0 else 1.0)


def _solve_osqp(problem: Problem, max_qps: int = 60) -> Solution:
    """Sequential QP: around the iterate x_k the cubic is replaced by its second-order model
    (gradient 3 w x_k^2, curvature 6 w x_k, floored at 6 w 1e-3 so a muscle at zero keeps a cost), the QP
    (same constraints) is solved by OSQP warm-started from the previous QP with polishing (an exact
    active-set solution), and the step towards it is backtracked until the cubic decreases (Armijo). Stops
    when the objective's first-order change along the QP step, and its actual change, fall below TOLERANCE
    (relative): the first is the SQP's estimate of the gap to the optimum. (The step itself is no test: a
    muscle whose optimum is near zero, where the cubic has no curvature, approaches it only linearly.)"""
    import osqp
    import scipy.sparse as sp

    tau, kappa = _scales(problem)
    A, b, w, lo, hi = problem.A, problem.b / tau, problem.w * tau**3 * kappa, problem.lo / tau, problem.hi / tau
    m, n = A.shape
    constraints = sp.csc_matrix(np.vstack([A, np.eye(n)]))
    lower, upper = np.r_[b, lo], np.r_[b, hi]
    if problem.x0 is not None:
        x = np.clip(problem.x0 / tau, lo, hi)
    else:  # curvature from the least-norm solution, moved into the bounds
        x = np.clip(np.abs(np.linalg.lstsq(A, b, rcond=None)[0]), lo, hi)
    f = lambda v: float(w @ v**3)

    def model(x):
        diagonal = 6.0 * w * np.maximum(x, 1e-3)
        return sp.diags(diagonal, format="csc"), 3.0 * w * x**2 - diagonal * x

    qp = osqp.OSQP()
    P, q = model(x)
    # ADMM only has to find the active set; polishing then solves the QP's KKT system on it exactly. Driving
    # ADMM itself to 1e-10 takes it tens of thousands of iterations on the model's frames (their costs span
    # five orders of magnitude), so it runs to a loose tolerance, and to the tight one from the first QP whose
    # solution did not polish or gave no descent (an imprecise active set).
    qp.setup(
        sp.triu(P, format="csc"),
        q,
        constraints,
        lower,
        upper,
        verbose=False,
        eps_abs=ADMM_TOLERANCE,
        eps_rel=ADMM_TOLERANCE,
        polishing=True,
        warm_starting=True,
        max_iter=50000,
    )
    feasible_start, tight = False, False
    for k in range(1, max_qps + 1):
        result = qp.solve(raise_error=False)  # statuses are mapped below
        status = osqp.SolverStatus(result.info.status_val)
        if status in (osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE, osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE):
            return _finish(problem, x * tau, "infeasible", k, result.info.status)
        polished = result.info.status_polish == 1
        if not polished and not tight:  # the same QP again, precisely
            tight = True
            _tighten(qp, result)
            continue
        if not polished and status not in (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE):
            return _finish(problem, x * tau, "numerical", k, result.info.status)
        target = np.clip(result.x, lo, hi)
        if not feasible_start:  # the first QP only finds a feasible point to descend from
            x, feasible_start = target, True
        else:
            step = target - x
            gradient, alpha = 3.0 * w * x**2, 1.0
            while f(x + alpha * step) > f(x) + 1e-4 * alpha * (gradient @ step) and alpha > MIN_STEP:
                alpha *= 0.5
            if alpha <= MIN_STEP and not tight:  # no descent towards an imprecise QP solution: the QP again, precisely
                tight = True
                _tighten(qp, result)
                continue
            if alpha <= MIN_STEP:  # nor towards a precise one: x is optimal to the precision OSQP resolves
                converged = abs(gradient @ step) <= STALL_TOLERANCE * max(f(x), 1e-12)
                return _finish(problem, x * tau, "converged" if converged else "numerical", k, "no descent left")
            previous = f(x)
            x = x + alpha * step
            scale = TOLERANCE * max(f(x), 1e-12)
            if abs(gradient @ step) <= scale and abs(previous - f(x)) <= scale:
                return _finish(problem, x * tau, "converged", k)
        P, q = model(x)
        qp.update(Px=sp.triu(P, format="csc").data, q=q)
        qp.warm_start(x=result.x, y=result.y)
    return _finish(problem, x * tau, "max_iter", max_qps, "QP limit reached")


def _tighten(qp, result) -> None:
    """Switches OSQP to TOLERANCE, warm-started from ``result``."""
    qp.update_settings(eps_abs=TOLERANCE, eps_rel=TOLERANCE)
    qp.warm_start(x=result.x, y=result.y)


def _solve_cvxpy(problem: Problem) -> Solution:
    """The exact cubic: cp.power(x, 3) on x >= 0 is represented with power cones; Clarabel solves it."""
    import cvxpy as cp

    tau, kappa = _scales(problem)
    A, b, w, lo, hi = problem.A, problem.b / tau, problem.w * tau**3 * kappa, problem.lo / tau, problem.hi / tau
    x = cp.Variable(A.shape[1])
    costed = np.flatnonzero(w > 0)
    fixed = lo == hi
    constraints = [A @ x == b]
    for mask, side in ((np.isfinite(lo) & ~fixed, "lo"), (np.isfinite(hi) & ~fixed, "hi")):
        if mask.any():
            idx = np.flatnonzero(mask)
            constraints.append(x[idx] >= lo[idx] if side == "lo" else x[idx] <= hi[idx])
    if fixed.any():
        constraints.append(x[np.flatnonzero(fixed)] == lo[fixed])
    objective = cp.Minimize(w[costed] @ cp.power(x[costed], 3)) if costed.size else cp.Minimize(0)
    cvx = cp.Problem(objective, constraints)
    try:
        with warnings.catch_warnings():  # an inaccurate solve is reported in the status instead
            warnings.simplefilter("ignore", UserWarning)
            cvx.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-10, tol_feas=1e-10, max_iter=200)
    except cp.error.SolverError as error:
        return _finish(problem, np.zeros(A.shape[1]), "numerical", 0, str(error))
    status = {
        cp.OPTIMAL: "converged",
        cp.OPTIMAL_INACCURATE: "inaccurate",
        cp.INFEASIBLE: "infeasible",
        cp.INFEASIBLE_INACCURATE: "infeasible",
        cp.USER_LIMIT: "max_iter",
    }.get(cvx.status, "numerical")
    value = x.value if x.value is not None else np.zeros(A.shape[1])
    return _finish(problem, value * tau, status, cvx.solver_stats.num_iters or 0, cvx.status)


# ---- problems with the shoulder's structure ---------------------------------------------------------------
# Rows (22): elbow flexion moment; arm (humerus + forearm) force and moment about GH; scapula force and moment
# about AC; clavicle force and moment about SC; the glenohumeral stability cone (SPEC 4.4).
# Columns (60): 38 muscles, 3 ligaments, SC, AC, GH contact xyz, 2 scapulothoracic forces, 8 cone coefficients.
ROW_ELBOW, ROW_ARM, ROW_SCAPULA, ROW_CLAVICLE, ROW_STABILITY = 0, 1, 7, 13, 19
N_MUSCLES, N_LIGAMENTS = 38, 3
COL_LIGAMENT, COL_SC, COL_AC, COL_GH, COL_ST, COL_CONE = 38, 41, 44, 47, 50, 52
#: Lippitt & Matsen (1993) shear/compression dislocation thresholds at 0, 45, ..., 315 deg (SPEC 4.4).
CONE_RATIOS = np.array(_native.DISLOCATION_RATIOS)
# Which bodies each muscle joins, (from, to), in numbers per kind that add up to the 38 elements of SPEC 4.2:
# scapula->forearm (biceps I-II, triceps I), humerus->forearm (brachialis, brachioradialis, triceps II-III),
# scapula->humerus (13: rotator cuff, deltoids, teres, coracobrachialis), thorax->humerus (latissimus,
# pectoralis major II...), clavicle->humerus, thorax->scapula (trapezius II-IV, rhomboids, serratus...),
# thorax->clavicle (trapezius I, subclavius, sternocleidomastoid).
_MUSCLE_KINDS = (
    [("scapula", "forearm")] * 3
    + [("humerus", "forearm")] * 4
    + [("scapula", "humerus")] * 13
    + [("thorax", "humerus")] * 4
    + [("clavicle", "humerus")] * 2
    + [("thorax", "scapula")] * 9
    + [("thorax", "clavicle")] * 3
)
_BODY_ROWS = {"humerus": ROW_ARM, "forearm": ROW_ARM, "scapula": ROW_SCAPULA, "clavicle": ROW_CLAVICLE}


def _unit(rng, size=None):
    v = rng.normal(size=(3,) if size is None else (size, 3))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _lever(rng):
    """A lever arm from the joint to the attachment: 1 to 10 cm in a random direction (m)."""
    return _unit(rng) * rng.uniform(0.01, 0.1)


def _load(A, col, row, force, lever):
    """Puts a force acting at `lever` from the body's joint into the body's six equilibrium rows."""
    A[row : row + 3, col] += force
    A[row + 3 : row + 6, col] += np.cross(lever, force)


def random_shoulder_problem(rng: np.random.Generator, activity: float = 0.3, stability: float = 1.0) -> Problem:
    """A feasible problem shaped like the shoulder's (SPEC 4.4): random lines of action (unit vectors), lever
    arms of 1-10 cm, PCSA 1-30 cm^2 (w = 1/PCSA^3, u = 88 N/cm^2 x PCSA), a stability cone with the Lippitt
    & Matsen ratios x `stability` around a random glenoid normal. Feasible by construction: b = A x for a
    sampled x whose active muscles (60 %) work at up to `activity` of their strength (activity > 1 gives
    problems that need more than the bounds allow)."""
    m, n = 22, 60
    A = np.zeros((m, n))
    pcsa = rng.uniform(1.0, 30.0, N_MUSCLES)
    strength = 88.0 * pcsa
    for col, (origin, insertion) in enumerate(_MUSCLE_KINDS):
        direction = _unit(rng)  # the pull on the insertion, towards the origin
        if insertion == "forearm":  # crosses the elbow: flexors pull with +, extensors with - moment
            A[ROW_ELBOW, col] = rng.choice([-1.0, 1.0]) * rng.uniform(0.005, 0.05)
        if origin != "humerus":  # (humerus->forearm muscles are internal to the arm system)
            _load(A, col, _BODY_ROWS[insertion], direction, _lever(rng))
            if origin != "thorax":
                _load(A, col, _BODY_ROWS[origin], -direction, _lever(rng))
    for k, (origin, insertion) in enumerate([("scapula", "humerus"), ("scapula", "clavicle"), ("scapula", "clavicle")]):
        direction = _unit(rng)
        _load(A, COL_LIGAMENT + k, _BODY_ROWS[insertion], direction, _lever(rng))
        _load(A, COL_LIGAMENT + k, _BODY_ROWS[origin], -direction, _lever(rng))
    ac_on_clavicle, gh_on_scapula = _lever(rng) * 1.5, _lever(rng)
    for axis in range(3):
        e = np.eye(3)[axis]
        _load(A, COL_SC + axis, ROW_CLAVICLE, e, np.zeros(3))  # thorax on clavicle at SC
        _load(A, COL_AC + axis, ROW_SCAPULA, e, np.zeros(3))  # clavicle on scapula at AC ...
        _load(A, COL_AC + axis, ROW_CLAVICLE, -e, ac_on_clavicle)  # ... and the reaction
        _load(A, COL_GH + axis, ROW_ARM, e, np.zeros(3))  # scapula on humerus at GH ...
        _load(A, COL_GH + axis, ROW_SCAPULA, -e, gh_on_scapula)  # ... and the reaction
    normals = _unit(rng, 2)
    for k in range(2):  # thorax pushing on the scapula's superior and inferior angles
        _load(A, COL_ST + k, ROW_SCAPULA, normals[k], _lever(rng))
    # stability: the force of the humerus on the glenoid, -gh, is a nonnegative combination of the cone edges
    outward = _unit(rng)  # glenoid normal, pointing out of the glenoid towards the humerus
    superior = _unit(rng)
    superior -= superior @ outward * outward
    superior /= np.linalg.norm(superior)
    anterior = np.cross(outward, superior)
    angles = np.deg2rad(np.arange(0, 360, 45))
    edges = -outward + stability * CONE_RATIOS[:, None] * (
        np.cos(angles)[:, None] * superior + np.sin(angles)[:, None] * anterior
    )
    A[ROW_STABILITY : ROW_STABILITY + 3, COL_GH : COL_GH + 3] = -np.eye(3)
    A[ROW_STABILITY : ROW_STABILITY + 3, COL_CONE : COL_CONE + 8] = -edges.T

    lo = np.zeros(n)
    hi = np.full(n, np.inf)
    hi[:N_MUSCLES] = strength
    hi[COL_LIGAMENT : COL_LIGAMENT + N_LIGAMENTS] = 0.0  # ligaments inactive (SPEC 4.2)
    lo[COL_SC:COL_ST] = -np.inf  # joint contact components are free
    w = np.zeros(n)
    w[:N_MUSCLES] = pcsa**-3.0

    x = np.zeros(n)
    active = rng.random(N_MUSCLES) < 0.6
    x[:N_MUSCLES] = np.where(active, rng.uniform(0.0, activity, N_MUSCLES) * strength, 0.0)
    x[COL_SC:COL_GH] = rng.normal(0.0, 200.0, 6)
    x[COL_ST : COL_ST + 2] = rng.uniform(0.0, 100.0, 2)
    x[COL_CONE:] = rng.uniform(0.0, 100.0, 8)
    x[COL_GH : COL_GH + 3] = -(edges.T @ x[COL_CONE:])
    return Problem(A, A @ x, w, lo, hi)
