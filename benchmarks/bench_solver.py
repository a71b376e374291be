"""Speed of the muscle force solvers on the same random shoulder-shaped problems (60 unknowns, 22 equalities),
measured side by side in one run: the native interior-point method (through the C entry point with prebuilt
arguments: cold, warm from the previous frame's x, and from its x and bound multipliers kept in the workspace
as sm_data does; and through shoulder_fmu.solvers.solve) and the OSQP and cvxpy/Clarabel reference backends.
Prints medians per solve, solves per second and the ratios.

    .venv/bin/python benchmarks/bench_solver.py [--problems 40] [--repeats 30]
"""

from __future__ import annotations

import argparse
import ctypes
import dataclasses
import statistics
import time

import numpy as np

from shoulder_fmu import _native, solvers


def c_solver(problem: solvers.Problem, warm_start: int, previous: solvers.Problem | None = None):
    """A callable that runs sm_ipm_solve once on prebuilt buffers (what the core does per frame) and returns
    the seconds the solve took. warm_start 1 starts from problem.x0; 2 also from the multipliers the
    workspace kept from solving `previous` (restored before every timed solve, outside the timing)."""
    settings = _native.IpmSettings()
    _native.sm_ipm_default_settings(ctypes.byref(settings))
    work = np.zeros(_native.sm_ipm_work_size() // 8 + 1)
    info = _native.IpmInfo()
    m, n = problem.A.shape
    x = np.zeros(n)
    p = _native.as_double_ptr
    solve = _native.sm_ipm_solve

    def call(q: solvers.Problem):
        return solve(
            work.ctypes.data_as(ctypes.c_void_p),
            ctypes.byref(settings),
            n,
            m,
            p(q.A),
            p(q.b),
            p(q.w),
            p(q.lo),
            p(q.hi),
            p(x),
            ctypes.byref(info),
        )

    if warm_start == 2:
        call(previous)
    snapshot, guess = work.copy(), (problem.x0 if warm_start else np.zeros(n))
    settings.warm_start = warm_start

    def run():
        work[:] = snapshot
        x[:] = guess
        start = time.perf_counter()
        call(problem)
        return time.perf_counter() - start, info.iterations

    return run


def median_time(call, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def median_c(run, repeats: int) -> tuple[float, int]:
    results = [run() for _ in range(repeats)]
    return statistics.median(t for t, _ in results), results[-1][1]


def measure(n_problems: int = 40, repeats: int = 30) -> dict[str, tuple[float, float]]:
    """Solver name -> (median seconds per solve, median iterations) on the same random problems."""
    rng = np.random.default_rng(2024)
    problems, nearby = [], []
    for _ in range(n_problems):
        problem = solvers.random_shoulder_problem(
            rng, activity=rng.uniform(0.05, 0.8), stability=rng.choice([0.4, 1.0])
        )
        previous = solvers.solve(problem).x
        # the next frame: lines of action and loads moved by 1 %, warm-started from this frame's solution
        A = problem.A * (1 + 0.01 * rng.normal(size=problem.A.shape))
        b = problem.b * (1 + 0.01 * rng.normal(size=problem.b.shape))
        problems.append(problem)
        nearby.append(dataclasses.replace(problem, A=A, b=b, x0=previous))

    rows = {}  # name -> (median seconds per solve, median iterations)
    for label, mode in (
        ("native C, cold", 0),
        ("native C, warm from previous x", 1),
        ("native C, warm from previous x, z", 2),
    ):
        results = [median_c(c_solver(q, mode, p), repeats) for p, q in zip(problems, nearby)]
        rows[label] = (statistics.median(t for t, _ in results), statistics.median(i for _, i in results))
    for backend, label, count in (
        ("native", "native via solvers.solve", repeats),
        ("osqp", "osqp (SQP)", 1),
        ("cvxpy", "cvxpy + Clarabel", 1),
    ):
        cold = [dataclasses.replace(p, x0=None) for p in nearby]
        times = [median_time(lambda p=p, backend=backend: solvers.solve(p, backend), count) for p in cold]
        rows[label] = (statistics.median(times), statistics.median(solvers.solve(p, backend).iterations for p in cold))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", type=int, default=40)
    parser.add_argument("--repeats", type=int, default=30, help="timed repeats of each native solve (median)")
    args = parser.parse_args()
    rows = measure(args.problems, args.repeats)
    native = rows["native C, cold"][0]
    print(f"{args.problems} random shoulder-shaped problems (n=60, m=22), medians per solve, one run")
    print(f"{'solver':34s} {'time/solve':>12s} {'solves/s':>10s} {'iterations':>10s} {'x native C cold':>16s}")
    for name, (seconds, iterations) in rows.items():
        print(f"{name:34s} {seconds * 1e6:10.1f} us {1 / seconds:10.0f} {iterations:10.1f} {seconds / native:15.1f}x")


if __name__ == "__main__":
    main()
