"""shoulder-fmu batch: many tasks x subjects locally and on a Dask cluster on loopback; failures reported, the
others kept; reruns skip finished work; results written atomically (docs/batch.md)."""

import operator
import os
import pathlib
import pickle
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
from support import TextStream, dask_cluster, make_task

import shoulder_fmu as sf
from shoulder_fmu import batch
from shoulder_fmu.analysis import prepare_task
from shoulder_fmu.batch import (
    collect_tasks,
    parse_subjects,
    read_finished,
    read_results,
    read_subjects_csv,
    result_path,
    run_batch,
    runner,
    worker,
)
from shoulder_fmu.cli import main
from shoulder_fmu.errors import InputError, WorkerError
from shoulder_fmu.progress import Progress
from shoulder_fmu.writers import write_atomically, write_bytes_atomically

SUBJECTS = ["5F", "50M"]


def reach(n: int, load: float) -> pd.DataFrame:
    s = np.linspace(0, 1, n)
    return make_task(
        n,
        shoulder_plane_of_elevation_deg=60,
        shoulder_elevation_deg=10 + 80 * s,
        elbow_flexion_deg=45 + 30 * s,
        hand_force_z_N=-load,
    )


@pytest.fixture
def job(tmp_path) -> pathlib.Path:
    """A folder of three tasks: two reaches (CSV, Parquet in a subfolder) and one with a bad cell."""
    tasks = tmp_path / "tasks"
    (tasks / "line2").mkdir(parents=True)
    reach(40, 10).to_csv(tasks / "reach_10.csv", index=False)
    reach(30, 30).to_parquet(tasks / "line2" / "reach_30.parquet")
    (tasks / "bad.csv").write_text(
        "time_s,shoulder_plane_of_elevation_deg,shoulder_elevation_deg\n0,10,20\n0.01,10,abc\n"
    )
    (tasks / "README.txt").write_text("notes, not a task\n")
    return tasks


def assert_same_results(a: pd.DataFrame, b: pd.DataFrame):
    key = ["task", "subject", "time_s"]
    a, b = a.sort_values(key).reset_index(drop=True), b.sort_values(key).reset_index(drop=True)
    assert a.shape == b.shape and list(a.columns) == list(b.columns)
    pd.testing.assert_frame_equal(a, b, check_exact=False, rtol=1e-12, atol=1e-9)


def test_local_batch_writes_the_analyze_results_and_an_index(job, tmp_path):
    out = tmp_path / "out"
    tasks = collect_tasks([job])
    assert [t.id for t in tasks] == ["bad.csv", "line2__reach_30.parquet", "reach_10.csv"]  # README.txt is not a task
    result = run_batch(tasks, parse_subjects(SUBJECTS), sf.Options(dynamics=False), out, workers=2)
    index = pd.read_parquet(out / "index.parquet")
    assert len(index) == 6 and set(index.columns) == set(batch.INDEX_COLUMNS)
    assert pd.read_csv(out / "index.csv").shape == index.shape
    ok = index[index.status == "ok"]
    assert len(ok) == 4 and not ok.reused.any()
    for row in ok.itertuples():
        table = pd.read_parquet(out / row.result)
        task = (
            pd.read_csv(job / "reach_10.csv")
            if row.task == "reach_10.csv"
            else pd.read_parquet(job / "line2" / "reach_30.parquet")
        )
        expected = sf.analyze(task, sf.Subject.percentile(row.subject), sf.Options(dynamics=False))
        pd.testing.assert_frame_equal(table, expected)  # the same numbers as analyze, exactly
        assert row.frames == len(task)
        activations = expected[[c for c in expected.columns if c.startswith("activation_")]]
        assert row.peak_activation == activations.to_numpy().max()
        assert row.peak_muscle == activations.max().idxmax().removeprefix("activation_")
        assert row.min_stability_margin == expected.gh_stability_margin.min()
    dataset = read_results(out)  # the partitioned dataset: every table with its task and subject
    assert len(dataset) == 2 * (40 + 30) and set(dataset.subject) == set(SUBJECTS)
    assert result.counts() == {"runs": 6, "ok": 4, "reused": 0, "failed": 2}


def test_a_failed_task_is_reported_with_its_error_and_the_others_are_kept(job, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["batch", str(job), "-o", str(out), "--subject", "50M", "--static", "-j", "2", "--no-progress"])
    assert code == 2  # some runs had bad input
    err = capsys.readouterr().err
    assert (
        f"failed: task bad.csv, subject 50M: {job / 'bad.csv'}, line 3, field shoulder_elevation_deg: 'abc' is not a finite number"
        in err
    )
    index = pd.read_csv(out / "index.csv", keep_default_na=False)
    failed = index[index.status == "failed"]
    assert list(failed.task) == ["bad.csv"] and "line 3" in failed.error.iloc[0]
    assert (index[index.task != "bad.csv"].status == "ok").all()
    assert result_path(out, "reach_10.csv", "50M").is_file()
    assert not result_path(out, "bad.csv", "50M").exists()


def test_a_subject_the_model_refuses_fails_alone(job, tmp_path):
    tasks = [t for t in collect_tasks([job]) if t.id == "reach_10.csv"]
    subjects = parse_subjects(["50M"], explicit=[sf.Subject(0.9, 15.0, "female")])  # a child: outside the range
    index = run_batch(tasks, subjects, sf.Options(dynamics=False), workers=1).index.set_index("subject")
    assert index.loc["50M", "status"] == "ok"
    assert index.loc["F90.0cm15.0kg", "status"] == "failed"
    error = index.loc["F90.0cm15.0kg", "error"]
    assert "field subject" in error and "stature = 0.9 m is outside the supported range 1-2.5 m" in error


def test_a_rerun_skips_finished_work_and_redoes_changed_or_damaged_results(job, tmp_path):
    out = tmp_path / "out"
    tasks, subjects = collect_tasks([job]), parse_subjects(SUBJECTS)
    run_batch(tasks, subjects, output=out, workers=2)
    stamps = {p: p.stat().st_mtime_ns for p in (out / "results").rglob("*.parquet")}
    again = run_batch(tasks, subjects, output=out, workers=2).index.set_index(["task", "subject"])
    ok = again[again.status == "ok"]
    assert ok.reused.all() and len(ok) == 4
    assert (again[again.status != "ok"].index.get_level_values(0) == "bad.csv").all()  # a failure is tried again
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps  # nothing rewritten

    # a changed task is recomputed (its key no longer matches), a damaged file too; the rest is reused
    reach(40, 20).to_csv(job / "reach_10.csv", index=False)
    damaged = result_path(out, "line2__reach_30.parquet", "5F")
    damaged.write_bytes(damaged.read_bytes()[:200])  # as if cut off mid-write by a writer that was not atomic
    assert read_finished(damaged) is None
    third = run_batch(tasks, subjects, output=out, workers=2).index.set_index(["task", "subject"])
    assert not third.loc[("reach_10.csv", "5F"), "reused"] and not third.loc[("reach_10.csv", "50M"), "reused"]
    assert not third.loc[("line2__reach_30.parquet", "5F"), "reused"]
    assert third.loc[("line2__reach_30.parquet", "50M"), "reused"]
    new = pd.read_parquet(result_path(out, "reach_10.csv", "50M"))
    pd.testing.assert_frame_equal(new, sf.analyze(reach(40, 20), sf.Subject.percentile("50M")))
    assert len(pd.read_parquet(damaged)) == 30

    # other options are another job: nothing of this folder is reused for them
    other = run_batch(tasks, subjects, sf.Options(stability_multiplier=0.6), output=out, workers=1).index
    assert not other.reused.any()


def test_a_crash_mid_write_leaves_no_result_that_would_be_skipped(tmp_path):
    path = tmp_path / "results" / "task=a" / "subject=b" / "result.parquet"
    task = prepare_task(reach(5, 0), None)
    (outcome,) = batch.run_chunk(
        "a", task[0].time_s.to_numpy(), task[2], task[1], parse_subjects(["50M"]), "parquet", ["k"]
    )
    data = outcome["parquet"]

    def dies_halfway(data):
        def write(tmp):
            tmp.write_bytes(data[: len(data) // 2])  # half of the file, then the process "dies"
            raise KeyboardInterrupt

        return write

    with pytest.raises(KeyboardInterrupt):
        write_atomically(path, dies_halfway(data), durable=True)
    assert not path.exists() and list(path.parent.iterdir()) == []  # neither the result nor a temporary file
    write_bytes_atomically(path, data, durable=True)
    assert read_finished(path)["key"] == "k"
    pd.testing.assert_frame_equal(pd.read_parquet(path), sf.analyze(reach(5, 0), sf.Subject.percentile("50M")))
    # a second write that dies leaves the first, complete file
    with pytest.raises(KeyboardInterrupt):
        write_atomically(path, dies_halfway(b"PAR1 something else"), durable=True)
    assert read_finished(path)["key"] == "k" and len(list(path.parent.iterdir())) == 1


def test_a_dead_local_worker_process_loses_nothing(job, tmp_path):
    tasks = [t for t in collect_tasks([job]) if t.id != "bad.csv"]
    subjects = parse_subjects(["5F,50F,50M,95M"])
    killed = []

    def kill_once(row):
        if not killed:  # kill the process that ran the first run: the pool breaks, the runner starts a new one
            pid = int(row["process"].rsplit(":", 1)[1])
            killed.append(pid)
            os.kill(pid, signal.SIGKILL)

    result = run_batch(tasks, subjects, output=tmp_path / "out", workers=2, on_outcome=kill_once)
    assert killed and (result.index.status == "ok").all() and len(result.index) == 8
    reference = run_batch(tasks, subjects, output=tmp_path / "reference", workers=1)
    assert (reference.index.status == "ok").all()
    assert_same_results(read_results(tmp_path / "out"), read_results(tmp_path / "reference"))


CLI = str(pathlib.Path(sys.executable).with_name("shoulder-fmu"))


def test_ctrl_c_keeps_the_finished_results_and_a_rerun_reuses_them(tmp_path):
    tasks, out = tmp_path / "tasks", tmp_path / "out"
    tasks.mkdir()
    for i in range(8):
        reach(400, 5.0 * i).to_csv(tasks / f"reach_{i}.csv", index=False)
    # Ctrl-C in a terminal: SIGINT to the foreground process group, the client and its worker processes. The
    # command starts with SIGINT's default action, as from a terminal: a suite run in the background of a shell
    # (`make test &`) ignores SIGINT, and an ignored signal stays ignored in every process started from it
    proc = subprocess.Popen(
        [CLI, "batch", str(tasks), "-o", str(out), "--subject", "5F,50F,50M,95M", "-j", "2", "--no-progress"],
        start_new_session=True,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 120
    while not list(out.glob("results/*/*/result.parquet")) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "shoulder-fmu: interrupted" in err, err
    finished = list(out.glob("results/*/*/result.parquet"))
    assert 1 <= len(finished) < 32 and all(read_finished(f) is not None for f in finished)  # complete files only
    assert not list(out.rglob("*.tmp"))
    result = run_batch(collect_tasks([tasks]), parse_subjects(["5F,50F,50M,95M"]), output=out, workers=2)
    assert (result.index.status == "ok").all() and len(result.index) == 32
    assert len(finished) <= result.index.reused.sum() < 32  # what was written before Ctrl-C is not computed again


def test_local_workers_hand_results_over_in_files_and_only_their_names_cross_the_pipe():
    # a worker killed while writing a large result to the pool's pipe left half a message, which CPython's pool
    # waits for forever: results go through files, and what crosses the pipe fits in one atomic write
    import select
    from concurrent.futures.process import _ResultItem

    from shoulder_fmu.batch.executors import LocalExecutor, handed_over_in_a_file

    executor = LocalExecutor(1)
    executor.start()
    folder = pathlib.Path(executor._folder)
    try:
        big = executor.submit(np.arange, 1_000_000)  # 8 MB
        bad = executor.submit(operator.truediv, 1, 0)
        np.testing.assert_array_equal(big.result(timeout=120), np.arange(1_000_000))
        with pytest.raises(ZeroDivisionError):  # a worker's exception is the future's, as before
            bad.result(timeout=120)
        assert not list(folder.iterdir())  # each file removed once read
        name = handed_over_in_a_file(str(folder), np.arange, 1_000_000)
        assert len(pickle.dumps(_ResultItem(2**31, result=name))) < select.PIPE_BUF
        os.unlink(name)
    finally:
        executor.close()
    assert not folder.exists()


def test_workers_start_with_the_package_imported_even_from_a_source_checkout(tmp_path):
    # the forkserver is a `python -c` whose sys.path starts with the working directory: from a source checkout
    # (an unbuilt shoulder_fmu/ there) its preload failed silently and every worker imported the package again
    checkout = tmp_path / "checkout"
    (checkout / "shoulder_fmu").mkdir(parents=True)
    (checkout / "shoulder_fmu" / "__init__.py").write_text("raise ImportError('the unbuilt sources')\n")
    script = tmp_path / "probe.py"
    script.write_text(
        "if __name__ == '__main__':\n"
        "    from shoulder_fmu.batch.executors import LocalExecutor\n"
        "    pool = LocalExecutor(1)\n"
        "    pool.start()\n"  # the probe is a builtin: unpickling it imports nothing
        "    print(pool._pool.submit(eval, \"sorted(m for m in ('shoulder_fmu.batch', 'pyarrow.parquet', "
        "'scipy.signal') if m in __import__('sys').modules)\").result())\n"
        "    pool.close()\n"
    )
    run = subprocess.run([sys.executable, str(script)], cwd=checkout, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split("\n")[0] == "['pyarrow.parquet', 'shoulder_fmu.batch']"  # and scipy.signal is not needed


def test_the_cli_parser_and_the_workers_import_no_scipy_stats_or_signal():
    # start-up of every `shoulder-fmu` command and of every worker process: scipy.signal (filtering, on the client
    # only) and scipy.stats (population sampling) are imported where used, they were 2 of its 2.7 s
    code = (
        "import sys; from shoulder_fmu import batch, cli; cli.build_parser(); "
        "print(sorted(m for m in ('scipy.signal', 'scipy.stats') if m in sys.modules))"
    )
    run = subprocess.run(
        [sys.executable, "-c", code],
        cwd=pathlib.Path(sys.executable).parent,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]"


@pytest.fixture
def cluster():
    pytest.importorskip("distributed")
    with dask_cluster() as (c, client):
        yield c, client


def test_a_dask_cluster_returns_the_same_numbers_as_the_local_run(job, tmp_path, cluster, capsys):
    c, _ = cluster
    local = run_batch(collect_tasks([job]), parse_subjects(SUBJECTS), output=tmp_path / "local", workers=2)
    code = main(
        [
            "batch",
            str(job),
            "-o",
            str(tmp_path / "dask"),
            "--subject",
            ",".join(SUBJECTS),
            "--scheduler",
            c.scheduler_address,
            "--no-progress",
        ]
    )
    assert code == 2 and f"on Dask {c.scheduler_address}" in capsys.readouterr().out
    dask_index = pd.read_parquet(tmp_path / "dask" / "index.parquet")
    columns = ["task", "subject", "status", "error"] + batch.SUMMARY_COLUMNS
    pd.testing.assert_frame_equal(dask_index[columns], local.index[columns])
    assert_same_results(read_results(tmp_path / "dask"), read_results(tmp_path / "local"))


def test_killing_a_dask_worker_mid_run_still_completes_the_batch(tmp_path, cluster):
    c, client = cluster
    tasks = [batch.TaskSpec(f"reach_{load}", table=reach(150, load)) for load in (0, 10, 20, 30, 40, 50)]
    subjects = parse_subjects(["5F,50F,50M,95M"])  # 24 runs of 150 frames, one per chunk
    killed = {}

    def kill_a_busy_worker(row):
        if killed:
            return
        busy = [w for w, keys in client.processing().items() if keys]
        pids = client.run(os.getpid, workers=busy[:1])
        ((address, pid),) = pids.items()
        killed.update(address=address, running=len(client.processing()[address]))
        os.kill(pid, signal.SIGKILL)

    result = run_batch(tasks, subjects, client=client, on_outcome=kill_a_busy_worker)
    assert killed["running"] >= 1  # it was working on a chunk when it died
    assert (
        killed["address"] not in client.scheduler_info()["workers"]
    )  # that worker is gone (the nanny started another)
    assert (result.index.status == "ok").all() and len(result.index) == 24 and len(result.tables) == 24
    local = run_batch(tasks, subjects, workers=2)
    for key, table in local.tables.items():
        pd.testing.assert_frame_equal(result.tables[key], table)


def test_subjects_from_codes_csv_and_explicit_values(tmp_path):
    csv = tmp_path / "workers.csv"
    csv.write_text("subject,stature_m,mass_kg,sex,strength_scale\nanna,1.62,60,female,0.7\nben,1.80,85,male,\n")
    runs = parse_subjects(["5F,50M", "50M"], csv, [sf.Subject(1.7, 70, "male")])
    assert [r.id for r in runs] == ["5F", "50M", "50M~2", "anna", "ben", "M170.0cm70.0kg"]
    assert runs[3].strength_scale == 0.7 and runs[4].strength_scale is None and runs[3].subject.sex == "female"
    csv.write_text("stature_m,mass_kg,sex\n1.7,70,male\n1.8,eighty,male\n")
    with pytest.raises(InputError, match=r"workers.csv, line 3, field mass_kg: 'eighty' is not a finite number"):
        read_subjects_csv(csv)
    csv.write_text("stature_m,mass_kg,sex\n1.7,70,robot\n")
    with pytest.raises(InputError, match=r"workers.csv, line 2, field sex: 'robot': expected 'male' or 'female'"):
        read_subjects_csv(csv)
    csv.write_text("code\n50M\n51M\n")
    with pytest.raises(InputError, match=r"workers.csv, line 3, field code: unknown percentile '51M'"):
        read_subjects_csv(csv)
    csv.write_text("height,weight\n1.7,70\n")
    with pytest.raises(InputError, match=r"workers.csv: expected a 'code' column"):
        read_subjects_csv(csv)


def test_a_job_file_names_tasks_subjects_and_options(job, tmp_path, capsys):
    (tmp_path / "workers.csv").write_text("code\n95M\n")
    job_file = tmp_path / "study.toml"
    job_file.write_text(
        'tasks = ["tasks/reach_10.csv", "tasks/line2"]\nsubjects = ["5F"]\nsubjects_csv = "workers.csv"\n'
        '[[subject]]\nname = "tall"\nstature_m = 1.95\nmass_kg = 95\nsex = "male"\n'
        "[options]\nstatic = true\nstability_multiplier = 0.8\n"
    )
    assert main(["batch", str(job_file), "-o", str(tmp_path / "out"), "-j", "1", "--no-progress"]) == 0
    index = pd.read_parquet(tmp_path / "out" / "index.parquet")
    assert sorted(index.subject.unique()) == ["5F", "95M", "tall"] and len(index) == 6
    table = pd.read_parquet(
        tmp_path / "out" / index[(index.subject == "tall") & (index.task == "reach_10.csv")].result.iloc[0]
    )
    expected = sf.analyze(
        pd.read_csv(job / "reach_10.csv"),
        sf.Subject(1.95, 95, "male", name="tall"),
        sf.Options(dynamics=False, stability_multiplier=0.8),
    )
    pd.testing.assert_frame_equal(table, expected)
    job_file.write_text('tasks = ["tasks/reach_10.csv"]\n[options]\nstability = 0.8\n')
    assert main(["batch", str(job_file), "-o", str(tmp_path / "out2")]) == 2
    assert "study.toml, field options: unknown option(s) stability" in capsys.readouterr().err


def test_bad_batch_arguments_are_one_line_errors(tmp_path, capsys):
    assert main(["batch", str(tmp_path / "missing"), "-o", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.strip().endswith("missing: file or folder not found")
    (tmp_path / "empty").mkdir()
    assert main(["batch", str(tmp_path / "empty"), "-o", str(tmp_path / "out")]) == 2
    assert "no task files in the folder" in capsys.readouterr().err
    reach(3, 0).to_csv(tmp_path / "t.csv", index=False)
    assert main(["batch", str(tmp_path / "t.csv"), "-o", str(tmp_path / "out"), "--subject", "50X"]) == 2
    assert "unknown percentile '50X'" in capsys.readouterr().err
    assert main(["batch", str(tmp_path / "t.csv"), "-o", str(tmp_path / "out"), "-j", "0"]) == 2
    assert "field --workers: 0: expected at least 1 worker process" in capsys.readouterr().err


def test_no_scheduler_at_the_address_is_a_clear_error(tmp_path, capsys):
    import socket

    with socket.socket() as s:  # a loopback port with nobody listening
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    reach(3, 0).to_csv(tmp_path / "t.csv", index=False)
    code = main(
        [
            "batch",
            str(tmp_path / "t.csv"),
            "-o",
            str(tmp_path / "out"),
            "--scheduler",
            f"tcp://127.0.0.1:{port}",
            "--connect-timeout",
            "2",
            "--no-progress",
        ]
    )
    assert code == 1
    assert f"cannot connect to the Dask scheduler tcp://127.0.0.1:{port}" in capsys.readouterr().err


def test_exit_codes_follow_the_error_type_not_its_text(tmp_path, capsys, monkeypatch):
    # bad input whose error line reads like a crash (the folder's name) is still bad input: 2
    folder = tmp_path / "the worker failed" / "worker process died"
    folder.mkdir(parents=True)
    (folder / "bad.csv").write_text(
        "time_s,shoulder_plane_of_elevation_deg,shoulder_elevation_deg\n0,10,20\n0.01,10,abc\n"
    )
    code = main(["batch", str(folder / "bad.csv"), "-o", str(tmp_path / "out"), "--no-progress", "-j", "1"])
    assert code == 2
    assert (
        f"shoulder-fmu: failed: task bad.csv, subject 50M: {folder / 'bad.csv'}, line 3, field "
        "shoulder_elevation_deg: 'abc' is not a finite number"
    ) in capsys.readouterr().err
    # a job file that cannot be read: 2, one line naming the file and the key
    job_file = tmp_path / "study.toml"
    job_file.write_text('taks = ["tasks/"]\n')
    assert main(["batch", str(job_file), "-o", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err == (
        f"shoulder-fmu: error: {job_file}: unknown key(s) taks: expected format, "
        "mapping, options, subject, subjects, subjects_csv, tasks\n"
    )
    # a call the worker cannot run (here: another function, given the chunk's arguments) loses its runs with the
    # worker: 1, and the API names the type
    monkeypatch.setattr(runner, "run_chunk", worker.worker_version)
    reach(3, 0).to_csv(tmp_path / "t.csv", index=False)
    assert main(["batch", str(tmp_path / "t.csv"), "-o", str(tmp_path / "out2"), "-j", "1", "--no-progress"]) == 1
    assert (
        f"shoulder-fmu: failed: task t.csv, subject 50M: {tmp_path / 't.csv'}: the worker failed (TypeError: "
        "worker_version() takes 0 positional arguments but 7 were given)"
    ) in capsys.readouterr().err
    result = run_batch(collect_tasks([tmp_path / "t.csv"]), parse_subjects(["50M", "5F"]), workers=1)
    assert result.error_types == {("t.csv", "50M"): WorkerError, ("t.csv", "5F"): WorkerError}


def test_progress_line_counts_runs_and_failures():
    stream = TextStream()
    bar = Progress(4, stream=stream, every_s=0)
    bar.skip(1)
    bar.update(1, 1)
    bar.update(2)
    lines = stream.text.splitlines()
    assert lines[0].startswith("batch [######") and "1/4 runs (25 %)" in lines[0]
    assert "2/4 runs (50 %), 1 failed" in lines[1] and "left" in lines[1]
    assert "4/4 runs (100 %), 1 failed" in lines[-1] and "left" not in lines[-1]
