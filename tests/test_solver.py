"""The dense interior-point solver of the core (shoulder_fmu.solvers, SPEC 4.4 / 8) against independent
oracles: closed forms, cvxpy/Clarabel on the exact cubic, the OSQP sequential-QP backend, and scipy's
linprog as the judge of feasibility."""

import ctypes
import dataclasses
import pathlib
import shutil
import subprocess

import numpy as np
import pytest
from scipy.optimize import linprog

from shoulder_fmu import _native, solvers
from shoulder_fmu.errors import InputError

MUSCLES = slice(0, solvers.N_MUSCLES)


def shoulder_problems(seed, count, **kwargs):
    rng = np.random.default_rng(seed)
    return [solvers.random_shoulder_problem(rng, **kwargs) for _ in range(count)]


def feasible(problem):
    """scipy/HiGHS: is there an x within the bounds with A x = b?"""
    lp = linprog(
        np.zeros(problem.A.shape[1]),
        A_eq=problem.A,
        b_eq=problem.b,
        bounds=list(zip(problem.lo, problem.hi)),
        method="highs",
    )
    return lp.status == 0


def assert_solution(problem, solution):
    """Converged, within the bounds, equalities within SPEC 8 (1e-8 |b| or 1e-6), finite."""
    assert solution.status == "converged", solution.message
    assert np.all(np.isfinite(solution.x))
    assert np.all(solution.x >= problem.lo) and np.all(solution.x <= problem.hi)
    residual = np.linalg.norm(problem.A @ solution.x - problem.b)
    assert residual == pytest.approx(solution.residual, rel=1e-6, abs=1e-12 * (1 + np.linalg.norm(problem.b)))
    assert residual <= max(1e-8 * np.linalg.norm(problem.b), 1e-6)


def active_set_agrees(x, reference, band=10.0):
    """Muscles clearly active (> threshold * band) or clearly inactive (< threshold / band) in the reference
    must be the same in x; the threshold is 1e-3 of the largest muscle force."""
    threshold = 1e-3 * np.max(reference[MUSCLES])
    clear = (reference[MUSCLES] > threshold * band) | (reference[MUSCLES] < threshold / band)
    return np.array_equal((x[MUSCLES] > threshold)[clear], (reference[MUSCLES] > threshold)[clear])


# ---- closed forms ---------------------------------------------------------------------------------------
def test_load_sharing_closed_form():
    """min sum w_i f_i^3 s.t. sum r_i f_i = M: stationarity 3 w_i f_i^2 = lambda r_i gives f_i ~ sqrt(r_i / w_i).
    A free variable (a joint reaction balancing the force sum) and a fixed one exercise the elimination."""
    pcsa = np.array([2.0, 5.0, 11.0, 23.0])  # cm^2
    arms = np.array([0.01, 0.03, 0.02, 0.05])  # m
    moment = 40.0  # N m
    n = 6  # 4 muscles, a free reaction R with sum f_i + R = 0, a fixed ligament (1 N, arm 0.04 m)
    A = np.zeros((2, n))
    A[0, :4], A[0, 5] = arms, 0.04
    A[1, :4], A[1, 4] = 1.0, 1.0
    b = np.array([moment, 0.0])
    w = np.r_[pcsa**-3.0, 0.0, 0.0]
    lo = np.r_[np.zeros(4), -np.inf, 1.0]
    hi = np.r_[np.full(4, np.inf), np.inf, 1.0]
    solution = solvers.solve(solvers.Problem(A, b, w, lo, hi))
    shape = np.sqrt(arms / pcsa**-3.0)
    expected = shape * (moment - 0.04) / (arms @ shape)
    assert_solution(solvers.Problem(A, b, w, lo, hi), solution)
    np.testing.assert_allclose(solution.x[:4], expected, rtol=1e-7)
    assert solution.x[4] == pytest.approx(-expected.sum(), rel=1e-7)
    assert solution.x[5] == 1.0


def test_active_upper_bound_closed_form():
    """Two muscles on one moment, the small one capped: the cap is active and the other takes the rest."""
    A = np.array([[0.02, 0.02]])
    w = np.array([1.0, 1.0 / 8.0])  # PCSA 1 and 2 cm^2: unbounded, f2 = f1 * 2^1.5
    cap = 50.0
    problem = solvers.Problem(A, np.array([0.02 * 400.0]), w, np.zeros(2), np.array([cap, np.inf]))
    solution = solvers.solve(problem)
    assert_solution(problem, solution)
    np.testing.assert_allclose(solution.x, [cap, 400.0 - cap], rtol=1e-7)


# ---- against cvxpy / Clarabel -----------------------------------------------------------------------------
@pytest.mark.parametrize("activity,stability", [(0.05, 1.0), (0.3, 1.0), (0.3, 0.4), (0.9, 0.6)])
def test_native_matches_cvxpy_and_osqp(activity, stability):
    for problem in shoulder_problems(int(activity * 100 + stability * 10), 4, activity=activity, stability=stability):
        native, clarabel, sqp = (solvers.solve(problem, backend) for backend in ("native", "cvxpy", "osqp"))
        assert_solution(problem, native)
        assert clarabel.status in ("converged", "inaccurate"), clarabel.message
        assert_solution(problem, sqp)
        assert native.objective == pytest.approx(clarabel.objective, rel=1e-6)
        assert native.objective == pytest.approx(sqp.objective, rel=1e-6)
        assert active_set_agrees(native.x, clarabel.x) and active_set_agrees(sqp.x, clarabel.x)


def test_warm_start_from_a_nearby_frame_takes_fewer_iterations():
    """A nearby problem (lines of action and loads changed by 2 %) warm-started from the previous solution."""
    rng = np.random.default_rng(5)
    cold, warm = [], []
    for problem in shoulder_problems(6, 20):
        previous = solvers.solve(problem)
        A = problem.A * (1 + 0.02 * rng.normal(size=problem.A.shape))
        nearby = dataclasses.replace(problem, A=A, b=problem.b * (1 + 0.02 * rng.normal(size=problem.b.shape)))
        from_cold = solvers.solve(nearby)
        from_previous = solvers.solve(dataclasses.replace(nearby, x0=previous.x))
        assert_solution(nearby, from_previous)
        assert from_previous.objective == pytest.approx(from_cold.objective, rel=1e-7)
        cold.append(from_cold.iterations)
        warm.append(from_previous.iterations)
    assert np.mean(warm) < 0.85 * np.mean(cold), (warm, cold)
    assert np.median(warm) < np.median(cold)


def test_warm_start_with_the_previous_multipliers_along_a_motion():
    """Frames of a slow motion (1 % changes per frame) through one workspace, as in sm_data: reusing the bound
    multipliers the workspace kept (warm_start 2) takes fewer iterations than x alone (1), which takes fewer
    than cold starts (0); all reach the same objectives."""
    rng = np.random.default_rng(13)
    iterations = {0: [], 1: [], 2: []}
    for problem in shoulder_problems(14, 8):
        frames = [problem]
        for _ in range(4):
            p = frames[-1]
            frames.append(
                dataclasses.replace(
                    p, A=p.A * (1 + 0.01 * rng.normal(size=p.A.shape)), b=p.b * (1 + 0.01 * rng.normal(size=p.b.shape))
                )
            )
        objectives = {}
        for mode in iterations:
            work, x = np.zeros(_native.sm_ipm_work_size() // 8 + 1), np.zeros(60)
            for k, frame in enumerate(frames):
                status, message, x, info = raw_solve(frame, warm_start=mode if k else 0, work=work, x=x)
                assert status == 0, message
                objectives.setdefault(k, []).append(info.objective)
                if k:
                    iterations[mode].append(info.iterations)
        for values in objectives.values():
            assert max(values) == pytest.approx(min(values), rel=1e-7)
    mean = {mode: np.mean(v) for mode, v in iterations.items()}
    assert mean[2] < 0.85 * mean[1] and mean[1] < 0.85 * mean[0], mean


# ---- infeasible problems -----------------------------------------------------------------------------------
def test_infeasible_is_certified_and_the_unbounded_resolve_exceeds_capacity():
    """Loads that need more than the muscles' strength (linprog agrees there is no feasible x): reported
    infeasible with a finite x; without the upper bounds the problem solves, with forces above them."""
    unbounded = np.where(np.arange(60) < solvers.N_MUSCLES, np.inf, 0.0)
    for problem in shoulder_problems(7, 6, activity=3.0):
        assert not feasible(problem)
        solution = solvers.solve(problem)
        assert solution.status == "infeasible", solution.message
        assert np.all(np.isfinite(solution.x))
        assert solvers.solve(problem, "osqp").status == "infeasible"
        relaxed = dataclasses.replace(problem, hi=np.maximum(problem.hi, unbounded))
        again = solvers.solve(relaxed)
        assert_solution(relaxed, again)
        assert np.any(again.x[MUSCLES] > problem.hi[MUSCLES] * (1 + 1e-6))
        assert again.objective == pytest.approx(solvers.solve(relaxed, "cvxpy").objective, rel=1e-6)


def test_capacity_boundary():
    """Just inside the largest feasible load (found by bisection with linprog) the solver converges; just
    outside it reports infeasible - never an iteration limit or a numerical failure."""
    for problem in shoulder_problems(8, 3, activity=0.5):
        inside, outside = 1.0, 64.0
        for _ in range(40):
            middle = 0.5 * (inside + outside)
            if feasible(dataclasses.replace(problem, b=problem.b * middle)):
                inside = middle
            else:
                outside = middle
        assert solvers.solve(dataclasses.replace(problem, b=problem.b * inside * (1 - 1e-4))).status == "converged"
        assert solvers.solve(dataclasses.replace(problem, b=problem.b * outside * (1 + 1e-4))).status == "infeasible"


def test_inconsistent_equalities():
    problem = shoulder_problems(9, 1)[0]
    A = np.vstack([problem.A[:-1], problem.A[0]])  # the last row repeats the first ...
    consistent = dataclasses.replace(problem, A=A, b=np.r_[problem.b[:-1], problem.b[0]])
    assert_solution(consistent, solvers.solve(consistent))
    inconsistent = dataclasses.replace(consistent, b=np.r_[problem.b[:-1], problem.b[0] + 1.0])  # ... with another b
    solution = solvers.solve(inconsistent)
    assert solution.status == "infeasible" and "inconsistent" in solution.message
    assert np.all(np.isfinite(solution.x))


# ---- bad input ----------------------------------------------------------------------------------------------
def raw_solve(problem, max_iter=100, warm_start=0, work=None, x=None):
    """The C entry point itself: status, message, x and info (the Python wrapper turns bad input into
    InputError); `work` and `x` are kept by the caller when given."""
    settings = _native.IpmSettings()
    _native.sm_ipm_default_settings(ctypes.byref(settings))
    settings.max_iter, settings.warm_start = max_iter, warm_start
    work = np.zeros(_native.sm_ipm_work_size() // 8 + 1) if work is None else work
    info = _native.IpmInfo()
    x = np.full(problem.A.shape[1], np.nan) if x is None else x
    p = _native.as_double_ptr
    status = _native.sm_ipm_solve(
        work.ctypes.data_as(ctypes.c_void_p),
        ctypes.byref(settings),
        problem.A.shape[1],
        problem.A.shape[0],
        p(problem.A),
        p(problem.b),
        p(problem.w),
        p(problem.lo),
        p(problem.hi),
        p(x),
        ctypes.byref(info),
    )
    return status, info.message.decode(), x, info


def spoil(problem, **changes):
    return dataclasses.replace(problem, **{k: v(getattr(problem, k).copy()) for k, v in changes.items()})


def put(index, value):
    def change(a):
        a[index] = value
        return a

    return change


@pytest.mark.parametrize(
    "changes,words",
    [
        ({"A": put(3, 0.0)}, "row 3 of A is zero"),
        ({"b": put(2, np.nan)}, "b[2] = nan"),
        ({"A": put((1, 4), np.inf)}, "A[1][4] = inf"),
        ({"w": put(5, -1.0)}, "cost[5] = -1"),
        ({"lo": put(0, 10.0), "hi": put(0, 1.0)}, "bounds of x[0]"),
        ({"lo": put(2, -1.0)}, "a cost needs lo >= 0"),
    ],
)
def test_bad_input_gives_an_error_status_and_finite_x(changes, words):
    problem = spoil(shoulder_problems(10, 1)[0], **changes)
    status, message, x, _ = raw_solve(problem)
    assert _native.IPM_STATUS_NAMES[status] == "bad_input"
    assert words in message
    assert np.all(np.isfinite(x))
    with pytest.raises(InputError, match=words.replace("[", r"\[").replace("]", r"\]")):
        solvers.solve(problem)


def test_bad_shapes_are_input_errors():
    problem = shoulder_problems(11, 1)[0]
    with pytest.raises(InputError, match="field b"):
        solvers.Problem(problem.A, problem.b[:-1], problem.w, problem.lo, problem.hi)
    with pytest.raises(InputError, match="1 to 64 variables"):
        solvers.Problem(np.ones((2, 65)), np.ones(2), np.zeros(65), np.zeros(65), np.ones(65))
    with pytest.raises(InputError, match="unknown solver backend 'ipopt'"):
        solvers.solve(problem, "ipopt")


def test_iteration_limit_leaves_a_finite_iterate():
    status, message, x, _ = raw_solve(shoulder_problems(12, 1)[0], max_iter=2)
    assert _native.IPM_STATUS_NAMES[status] == "max_iter" and "iteration limit 2" in message
    assert np.all(np.isfinite(x))


# ---- the C test (workspace copies, NULL settings) under the sanitizers -------------------------------------
@pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")
def test_c_solver_under_sanitizers(tmp_path):
    root = pathlib.Path(__file__).resolve().parents[1]
    exe = tmp_path / "test_ipm"
    flags = [
        "-std=c99",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-pedantic",
        "-O1",
        "-g",
        "-fsanitize=address,undefined",
        "-fno-sanitize-recover=all",
    ]
    subprocess.run(
        [
            "cc",
            *flags,
            f"-I{root / 'shoulder_fmu/core/include'}",
            f"-I{root / 'shoulder_fmu/core/src'}",
            str(root / "tests/c/test_ipm.c"),
            str(root / "shoulder_fmu/core/src/ipm.c"),
            "-lm",
            "-o",
            str(exe),
        ],
        check=True,
        capture_output=True,
    )
    run = subprocess.run([str(exe)], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "ok" in run.stdout
