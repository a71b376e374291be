"""Batch analysis: many tasks x subjects, in parallel on this machine's cores or on a Dask cluster (docs/batch.md).

    >>> from shoulder_fmu.batch import collect_tasks, parse_subjects, run_batch
    >>> result = run_batch(collect_tasks(["jobs/"]), parse_subjects(["5F", "50M"]), output="out/")
    >>> result.index            # one row per task x subject: status, error, peak activation, ...

The client reads and validates every task once (errors name the file and line) and sends the native inputs to the
workers; a worker runs the core for a chunk of subjects of one task and returns the result tables (or only their
summaries); the client writes each result atomically to ``OUT/results/task=T/subject=S/result.parquet`` (a
hive-partitioned dataset) and the index of all runs to ``OUT/index.parquet`` and ``OUT/index.csv``. A result
whose file is complete and whose key (task content, subject, options, package version) matches is reused on a
rerun; a failed run is tried again. A run that fails is reported with its error; the others' results are kept.

The modules, in the order the data flows through them: ``tasks`` (task files found, ids), ``subjects`` (percentile
codes, a subjects table), ``job_file`` (a TOML job file naming both), ``prepare`` (each task read, validated and
turned into native inputs on the client), ``runner`` (``run_batch``: runs planned, chunks submitted, outcomes
recorded), ``executors`` (local processes or a Dask cluster), ``worker`` (the core for a chunk) and ``results``
(the output folder: result files, the index, reading them back).
"""

from shoulder_fmu.batch.job_file import JOB_OPTIONS, JobFile, read_job_file
from shoulder_fmu.batch.results import read_finished, read_results, result_bytes, result_path
from shoulder_fmu.batch.runner import INDEX_COLUMNS, BatchResult, run_batch
from shoulder_fmu.batch.subjects import SubjectRun, parse_subjects, read_subjects_csv, subject_id, unique_runs
from shoulder_fmu.batch.tasks import TASK_SUFFIXES, TaskSpec, collect_tasks, safe_id
from shoulder_fmu.batch.worker import SUMMARY_COLUMNS, run_chunk, run_streamed, summarize
from shoulder_fmu.errors import BatchError, WorkerError

__all__ = [
    "INDEX_COLUMNS",
    "JOB_OPTIONS",
    "SUMMARY_COLUMNS",
    "TASK_SUFFIXES",
    "BatchError",
    "BatchResult",
    "JobFile",
    "SubjectRun",
    "TaskSpec",
    "WorkerError",
    "collect_tasks",
    "parse_subjects",
    "read_finished",
    "read_job_file",
    "read_results",
    "read_subjects_csv",
    "result_bytes",
    "result_path",
    "run_batch",
    "run_chunk",
    "run_streamed",
    "safe_id",
    "subject_id",
    "summarize",
    "unique_runs",
]
