"""The benchmark suite (SPEC 8, issue 8): everything measured side by side in one run, medians and ratios against
the targets. The per-part scripts beside it do the measuring (geometry_stage.py: the native pipeline;
bench_solver.py: the solvers on the same problems; fmu_throughput.py: fmi2DoStep through fmpy and the C host,
natively and under Wine); this script calls them and adds the backends through the whole pipeline and batch
throughput.

    .venv/bin/python benchmarks/run.py [--quick] [--skip-fmu] [--skip-batch]

Sections:
  1. native per-frame pipeline (sm_run: kinematics, rhythm, geometry, external loads, assembly, solver) on one
     core, frames/s: random postures and a continuous reach, static and dynamic            target >= 5,000
  2. the OSQP and cvxpy backends through the same pipeline on the same frames, and the solvers alone on the same
     problems: time per frame and the ratio to native                                     target native >= 30x cvxpy
  3. the FMU: set inputs + fmi2DoStep + get outputs through the C host (tests/c/fmu_host.c) and through fmpy
  4. batch throughput: one job (tasks x subjects, results written) through the native core alone, in 1 local
     process, N local processes, on a Dask LocalCluster of N single-threaded workers (already running, as a cluster
     would be) and through the CLI (a new process, as a user runs it); the start-up of a pool and of the cluster
"""

from __future__ import annotations

import argparse
import datetime
import os
import pathlib
import platform
import statistics
import sys
import tempfile
import time

import numpy as np

from shoulder_fmu.analysis import core_inputs
from shoulder_fmu.model import Options, ShoulderModel
from shoulder_fmu.subject import Subject

# The per-part scripts (imported where used: worker processes of the batch section re-run this module's top level,
# which should stay as light as the CLI's)
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

PIPELINE_TARGET = 5000.0  # frames/s, one core (SPEC 8)
CVXPY_TARGET = 30.0  # native at least this many times faster than cvxpy/Clarabel (SPEC 8)


def load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"{one:.2f} {five:.2f} {fifteen:.2f}"


def pipeline(frames: int, repeats: int) -> dict[str, float]:
    """Frames/s of sm_run on one core (the median over interleaved repeats)."""
    import fmu_throughput
    import geometry_stage

    subject = Subject.percentile("50M")
    static, dynamic = ShoulderModel(subject, Options(dynamics=False)), ShoulderModel(subject, Options(dynamics=True))
    random = geometry_stage.postures(frames)
    reach_task = fmu_throughput.reach(frames)
    reach_static, reach_dynamic = core_inputs(reach_task, Options(dynamics=False)), core_inputs(reach_task, Options())
    runs = {
        "random postures, static": lambda: static.run(random),
        "random postures, dynamic": lambda: dynamic.run(random),
        "continuous reach, static": lambda: static.run(reach_static),
        "continuous reach, dynamic": lambda: dynamic.run(reach_dynamic),
    }
    return geometry_stage.median_rates(runs, frames, repeats)


def backends(frames: int, repeats: int) -> dict[str, float]:
    """Seconds per frame of the whole pipeline with each solver backend, on the same frames of the reach."""
    import fmu_throughput

    subject = Subject.percentile("50M")
    x = core_inputs(fmu_throughput.reach(200), Options(dynamics=False))
    x = x[np.linspace(0, len(x) - 1, frames).astype(int)]  # frames spread over the motion
    out = {}
    for solver, count in (("native", max(repeats * 20, 50)), ("osqp", repeats), ("cvxpy", repeats)):
        model = ShoulderModel(subject, Options(dynamics=False, solver=solver))
        times = []
        for _ in range(count):
            model.reset()
            start = time.perf_counter()
            model.run(x)
            times.append((time.perf_counter() - start) / len(x))
        out[solver] = statistics.median(times)
    return out


def _batch_job(n_tasks: int, frames: int):
    import pandas as pd

    from shoulder_fmu.batch import TaskSpec, parse_subjects
    from shoulder_fmu.task import INPUT_COLUMNS

    tasks = []
    s = np.linspace(0, 1, frames)
    for i in range(n_tasks):
        table = pd.DataFrame({"time_s": np.arange(frames) * 0.01, **{c: 0.0 for c in INPUT_COLUMNS}})
        table["shoulder_plane_of_elevation_deg"] = 30 + 10 * i
        table["shoulder_elevation_deg"] = 10 + 80 * s
        table["elbow_flexion_deg"] = 60.0
        table["hand_force_z_N"] = -5.0 * i
        tasks.append(TaskSpec(f"reach_{i}", table=table))
    return tasks, parse_subjects(["5F,50F,50M,95M"])


def _batch_cli(tasks, subjects, folder: pathlib.Path, workers: int) -> list[str]:
    """The benchmark job as task files for the CLI, and the command that runs it."""
    folder.mkdir(parents=True, exist_ok=True)
    for task in tasks:
        task.table.to_csv(folder / f"{task.id}.csv", index=False)
    cli = pathlib.Path(sys.executable).with_name("shoulder-fmu")
    return [
        str(cli),
        "batch",
        str(folder),
        "--subject",
        ",".join(s.id for s in subjects),
        "-j",
        str(workers),
        "--no-progress",
        "-o",
    ]


def batch_throughput(n_tasks: int, frames: int, repeats: int) -> tuple[dict[str, float], int, int, dict[str, float]]:
    """Median seconds of one batch job (results written to a fresh folder each time) per way of running it; the
    repeats interleaved, each starting with another way (the machine is shared: load comes in bursts). Also the
    start-up costs (seconds): a Dask LocalCluster, the first local pool of a process, a local pool from a running
    forkserver."""
    import subprocess

    import distributed
    import pandas as pd

    from shoulder_fmu.analysis import run_inputs
    from shoulder_fmu.batch import run_batch
    from shoulder_fmu.batch.prepare import prepare_tasks

    cores = os.cpu_count() or 1
    tasks, subjects = _batch_job(n_tasks, frames)
    prepared = [p for t in tasks for p in prepare_tasks(t, Options())]  # a task file may hold several tasks
    ways = {
        "native core alone, 1 process": None,  # what the batch computes, without it: run_inputs for every run
        "local, 1 process": {"workers": 1},
        f"local, {cores} processes": {"workers": cores},
        f"Dask LocalCluster, {cores} workers": "dask",
        f"shoulder-fmu batch -j {cores} (CLI)": "cli",
    }
    times: dict[str, list[float]] = {name: [] for name in ways}
    startup = {"first local pool of a process": _first_pool_seconds(cores)}
    with tempfile.TemporaryDirectory() as scratch:
        cli = _batch_cli(tasks, subjects, pathlib.Path(scratch) / "tasks", cores)
        start = time.perf_counter()
        with (
            distributed.LocalCluster(
                n_workers=cores,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=40,
            ) as cluster,
            distributed.Client(cluster) as client,
        ):
            run_batch(tasks[:cores], subjects[:1], client=client)  # the workers import the package
            startup["Dask LocalCluster"] = time.perf_counter() - start
            run_batch(tasks[:1], subjects[:1], workers=1)  # start the forkserver (once per process, as in the CLI)
            startup["local pool from the running forkserver"] = _warm_pool_seconds(cores)
            names = list(ways)
            for r in range(repeats):
                for i in [(r + k) % len(names) for k in range(len(names))]:  # each repeat starts with another way
                    name, way = names[i], ways[names[i]]
                    out = pathlib.Path(scratch) / f"{r}-{i}"
                    start = time.perf_counter()
                    if way is None:
                        for p in prepared:
                            for s in subjects:
                                run_inputs(p.x, s.subject, p.options, p.source)
                    elif way == "cli":
                        subprocess.run(cli + [str(out)], check=True, stdout=subprocess.DEVNULL)
                    else:
                        run_batch(tasks, subjects, output=out, **({"client": client} if way == "dask" else way))
                    times[name].append(time.perf_counter() - start)
                    if way is not None:  # a fresh folder: everything computed, nothing reused
                        index = pd.read_parquet(out / "index.parquet")
                        assert len(index) == len(tasks) * len(subjects) and (index.status == "ok").all()
                        assert not index.reused.any()
    return {name: statistics.median(t) for name, t in times.items()}, len(tasks) * len(subjects), frames, startup


def batch_stages(n_tasks: int, frames: int, repeats: int = 3) -> dict[str, float]:
    """Milliseconds of each stage of the batch job, run one after the other in this process (medians over
    ``repeats``): per task on the client (read, validate, filter, native inputs), per run on a worker (the core;
    the summary and the Parquet file's bytes), per result on the client (the atomic write with its two fsyncs)."""
    from shoulder_fmu import batch
    from shoulder_fmu.analysis import run_inputs
    from shoulder_fmu.batch.prepare import prepare_tasks
    from shoulder_fmu.batch.results import write_result

    tasks, subjects = _batch_job(n_tasks, frames)
    stages: dict[str, list[float]] = {
        "prepare, per task (client)": [],
        "core, per run (worker)": [],
        "summary + Parquet bytes, per run (worker)": [],
        "atomic write, per result (client)": [],
    }
    names = list(stages)
    with tempfile.TemporaryDirectory() as scratch:
        for r in range(repeats):
            start = time.perf_counter()
            prepared = [p for t in tasks for p in prepare_tasks(t, Options())]
            stages[names[0]].append((time.perf_counter() - start) / len(tasks))
            core = encode = write = 0.0
            for p in prepared:
                for s in subjects:
                    t0 = time.perf_counter()
                    out = run_inputs(p.x, s.subject, p.options, p.source)
                    t1 = time.perf_counter()
                    data = batch.result_bytes(p.time, out, {"key": "", "summary": batch.summarize(out, p.time)})
                    t2 = time.perf_counter()
                    write_result(pathlib.Path(scratch) / str(r), p.spec.id, s.id, data)
                    t3 = time.perf_counter()
                    core, encode, write = core + t1 - t0, encode + t2 - t1, write + t3 - t2
            runs = len(tasks) * len(subjects)
            for name, total in zip(names[1:], (core, encode, write)):
                stages[name].append(total / runs)
    return {name: 1e3 * statistics.median(t) for name, t in stages.items()}


def _first_pool_seconds(workers: int) -> float:
    """Seconds from nothing to ``workers`` local worker processes that have each answered, in a fresh process that
    has imported the package (the forkserver starts and imports it too): what one ``shoulder-fmu batch`` pays once."""
    import subprocess

    code = (
        "import time; from shoulder_fmu.batch.executors import LocalExecutor\n"
        "if __name__ == '__main__':\n"
        f"    s = time.perf_counter(); e = LocalExecutor({workers}); e.start()\n"
        f"    [f.result() for f in [e._pool.submit(eval, '0') for _ in range({workers})]]\n"
        "    print(time.perf_counter() - s); e.close()\n"
    )
    with tempfile.TemporaryDirectory() as folder:
        script = pathlib.Path(folder) / "first_pool.py"
        script.write_text(code)
        return float(
            subprocess.run([sys.executable, str(script)], capture_output=True, text=True, check=True).stdout.split()[-1]
        )


def _warm_pool_seconds(workers: int, repeats: int = 5) -> float:
    """Median seconds to start ``workers`` worker processes from this process's running forkserver and get an answer
    from each, then shut them down: what every local run_batch call pays."""
    from shoulder_fmu.batch.executors import LocalExecutor

    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        executor = LocalExecutor(workers)
        executor.start()
        [f.result() for f in [executor._pool.submit(eval, "0") for _ in range(workers)]]
        executor.close()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer frames and repeats (a smoke run)")
    parser.add_argument("--skip-fmu", action="store_true", help="leave out the FMU section (it builds the FMU)")
    parser.add_argument("--skip-batch", action="store_true", help="leave out the batch section")
    parser.add_argument("--only", choices=("pipeline", "backends", "fmu", "batch"), help="run one section")
    args = parser.parse_args()
    sections = (
        {"pipeline", "backends"}
        | ({"fmu"} if not args.skip_fmu else set())
        | ({"batch"} if not args.skip_batch else set())
    )
    if args.only:
        sections = {args.only}
    q = args.quick
    print(
        f"shoulder-fmu benchmarks, {datetime.datetime.now().isoformat(timespec='minutes')}, {platform.node()}, "
        f"{os.cpu_count()} cores, {platform.processor() or platform.machine()}, Python {platform.python_version()}"
    )
    print(f"load average at start (1/5/15 min): {load()}")
    summary = []
    if "pipeline" in sections:
        pipeline_section(q, summary)
    if "backends" in sections:
        backends_section(q, summary)
    if "fmu" in sections:
        fmu_section(q, summary)
    if "batch" in sections:
        batch_section(q, summary)
    print(f"\nload average at end (1/5/15 min): {load()}")
    print("\nsummary (SPEC 8 targets)")
    for name, value, target, met in summary:
        print(f"   {name:50s} {value:>14s}  {target:>8s}  {met}")


def pipeline_section(q: bool, summary: list) -> None:
    frames, repeats = (1000, 3) if q else (5000, 7)
    print(f"\n1. native per-frame pipeline, one core (sm_run), {frames} frames, median of {repeats} interleaved runs")
    rates = pipeline(frames, repeats)
    for name, rate in rates.items():
        print(f"   {name:28s} {rate:9.0f} frames/s  {1e6 / rate:7.1f} us/frame  {rate / PIPELINE_TARGET:5.2f} x target")
    best = max(rates.values())
    summary.append(
        (
            "native pipeline, frames/s on one core",
            f"{min(rates.values()):.0f}-{best:.0f}",
            f">= {PIPELINE_TARGET:.0f}",
            "yes" if min(rates.values()) >= PIPELINE_TARGET else ("partly" if best >= PIPELINE_TARGET else "no"),
        )
    )


def backends_section(q: bool, summary: list) -> None:
    frames_b, repeats_b = (5, 1) if q else (20, 3)
    print(
        f"\n2. solver backends through the whole pipeline, the same {frames_b} static frames of a reach "
        f"(median of {repeats_b} runs; native {max(repeats_b * 20, 50)})"
    )
    per_frame = backends(frames_b, repeats_b)
    for name, seconds in per_frame.items():
        print(
            f"   {name:8s} {seconds * 1e6:10.1f} us/frame  {1 / seconds:9.1f} frames/s  "
            f"{seconds / per_frame['native']:8.1f} x native"
        )
    n_problems, repeats_s = (5, 5) if q else (20, 20)
    print(f"   the solvers alone on the same {n_problems} random shoulder-shaped problems (bench_solver.py):")
    import bench_solver

    rows = bench_solver.measure(n_problems, repeats_s)
    native_solve = rows["native C, cold"][0]
    for name, (seconds, iterations) in rows.items():
        print(
            f"   {name:34s} {seconds * 1e6:10.1f} us/solve  {iterations:5.1f} iterations  {seconds / native_solve:8.1f} x"
        )
    pipeline_ratio = per_frame["cvxpy"] / per_frame["native"]
    solver_ratio = rows["cvxpy + Clarabel"][0] / native_solve
    summary.append(
        (
            "cvxpy / native, whole pipeline per frame",
            f"{pipeline_ratio:.0f}x",
            f">= {CVXPY_TARGET:.0f}x",
            "yes" if pipeline_ratio >= CVXPY_TARGET else "no",
        )
    )
    summary.append(
        (
            "cvxpy / native, solver alone",
            f"{solver_ratio:.0f}x",
            f">= {CVXPY_TARGET:.0f}x",
            "yes" if solver_ratio >= CVXPY_TARGET else "no",
        )
    )
    summary.append(
        ("osqp / native, whole pipeline per frame", f"{per_frame['osqp'] / per_frame['native']:.0f}x", "", "")
    )


def fmu_section(q: bool, summary: list) -> None:
    frames_f, repeats_f = (100, 3) if q else (400, 9)
    print(
        f"\n3. FMU, set inputs + fmi2DoStep + get outputs, {frames_f}-frame reach, median of {repeats_f} runs "
        "(fmu_throughput.py; builds the FMU)"
    )
    import fmu_throughput

    fmu = fmu_throughput.measure(frames_f, repeats_f)
    for name, label in (
        ("host", "C host (dlopen, no Python)"),
        ("fmpy", "fmpy (ctypes)"),
        ("api", "Python API batch call (sm_run)"),
    ):
        print(f"   {label:32s} {fmu[name]:9.2f} us/frame  {1e6 / fmu[name]:9.0f} frames/s")
    if fmu["wine"] is None:
        print("   Windows C host under Wine: not measured (Wine is not installed)")
    else:
        print(
            f"   {'Windows C host, win64, Wine':32s} {fmu['wine']:9.2f} us/frame  {1e6 / fmu['wine']:9.0f} frames/s  "
            f"({fmu['wine'] / fmu['host']:.2f}x the linux64 binary)"
        )
    print(f"   fmpy / C host {fmu['fmpy'] / fmu['host']:.1f}x, C host / Python API {fmu['host'] / fmu['api']:.2f}x")
    summary.append(("FMU doStep, C host, frames/s", f"{1e6 / fmu['host']:.0f}", "", ""))
    summary.append(("FMU doStep, fmpy, frames/s", f"{1e6 / fmu['fmpy']:.0f}", "", ""))


def batch_section(q: bool, summary: list) -> None:
    n_tasks, frames_t, repeats_t = (4, 100, 1) if q else (12, 250, 6)
    cores = os.cpu_count() or 1
    print(
        f"\n4. batch throughput: {n_tasks} tasks x 4 subjects of {frames_t} frames, results written, "
        f"median of {repeats_t} interleaved runs. Each local run starts its {cores} worker processes (forked from "
        "the running forkserver); the Dask cluster runs before timing; the CLI is a new process each time "
        "(interpreter, imports, reading the task files, its first pool)"
    )
    seconds, runs, frames_per_run, startup = batch_throughput(n_tasks, frames_t, repeats_t)
    reference = seconds["local, 1 process"]
    for name, s in seconds.items():
        print(
            f"   {name:36s} {s:7.2f} s  {runs / s:7.1f} runs/s  {runs * frames_per_run / s:8.0f} frames/s  "
            f"{reference / s:5.2f} x 1 process"
        )
    print(
        f"   start-up, {cores} workers: "
        + ", ".join(f"{k} {v:.2f} s" for k, v in startup.items())
        + " (the first two not in the times above, the last in every local one)"
    )
    stages = batch_stages(n_tasks, frames_t)
    print(
        "   stages, one after the other in this process: "
        + ", ".join(f"{name} {ms:.1f} ms" for name, ms in stages.items())
    )
    local, dask = seconds[f"local, {cores} processes"], seconds[f"Dask LocalCluster, {cores} workers"]
    summary.append((f"batch, local {cores} processes, frames/s", f"{runs * frames_per_run / local:.0f}", "", ""))
    summary.append((f"batch, local {cores} processes / 1 process, speed", f"{reference / local:.2f}x", "", ""))
    summary.append((f"batch, Dask LocalCluster / local {cores} processes, time", f"{dask / local:.2f}x", "", ""))


if __name__ == "__main__":
    main()
