"""A batch's output folder: ``results/task=T/subject=S/result.parquet`` (a hive-partitioned dataset; each file's
footer holds its run's key and summary under METADATA_KEY) and the index of all runs, ``index.parquet`` and
``index.csv``. Every file is written atomically (``writers.write_atomically``)."""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pandas as pd

from shoulder_fmu.analysis import INTEGER_COLUMNS, OUTPUT_COLUMNS
from shoulder_fmu.errors import InputError
from shoulder_fmu.task import TIME_COLUMN
from shoulder_fmu.writers import write_bytes_atomically

RESULTS_DIR = "results"
RESULT_FILE = "result.parquet"
INDEX_NAME = "index"
METADATA_KEY = b"shoulder_fmu.batch"


def result_path(output: pathlib.Path, task: str, subject: str) -> pathlib.Path:
    return output / RESULTS_DIR / f"task={task}" / f"subject={subject}" / RESULT_FILE


def result_bytes(times: np.ndarray, outputs: np.ndarray, metadata: dict) -> bytes:
    """A result table (the columns of ``analyze``) as Parquet file bytes, ``metadata`` stored under METADATA_KEY.
    Built from the arrays directly (pandas -> Arrow conversion of 169 columns costs more than the core's run)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    n = len(times)
    flat = pa.array(np.concatenate([times, outputs.ravel(order="F")]))  # one column after the other, one copy
    arrays = [flat.slice(i * n, n) for i in range(1 + outputs.shape[1])]  # views: the same file, 0.8 ms less
    for column in INTEGER_COLUMNS:  # flags, counts and codes as integers, as in every result table
        k = 1 + OUTPUT_COLUMNS.index(column)
        arrays[k] = arrays[k].cast(pa.int64())
    table = pa.Table.from_arrays(arrays, names=[TIME_COLUMN] + OUTPUT_COLUMNS)
    table = table.replace_schema_metadata({METADATA_KEY: json.dumps(metadata)})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, use_dictionary=False, write_statistics=False)  # half the time of the defaults
    return sink.getvalue().to_pybytes()


def write_result(output: pathlib.Path, task: str, subject: str, data: bytes) -> pathlib.Path:
    """A run's result file bytes (``result_bytes``) into its place in the folder, durably; returns the path."""
    return write_bytes_atomically(result_path(output, task, subject), data, durable=True)


def write_index(index: pd.DataFrame, output: pathlib.Path) -> None:
    """The index of all runs as ``index.parquet`` and ``index.csv``, each written atomically and durably."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    sink = pa.BufferOutputStream()
    pq.write_table(pa.Table.from_pandas(index, preserve_index=False), sink)
    write_bytes_atomically(output / f"{INDEX_NAME}.parquet", sink.getvalue().to_pybytes(), durable=True)
    write_bytes_atomically(
        output / f"{INDEX_NAME}.csv", index.to_csv(index=False, float_format="%.9g").encode(), durable=True
    )


def read_finished(path: pathlib.Path) -> dict | None:
    """The metadata a finished result file carries, or None when the file is missing, incomplete or not ours."""
    import pyarrow.parquet as pq

    try:
        meta = pq.read_metadata(path).metadata or {}  # the footer's key-value pairs (streamed files have it there)
        return json.loads(meta[METADATA_KEY])
    except Exception:  # missing (OSError), truncated (pyarrow's ArrowInvalid), not ours (KeyError, ValueError)
        return None


def read_results(output: str | pathlib.Path) -> pd.DataFrame:
    """All result tables of a batch folder as one DataFrame, with ``task`` and ``subject`` columns first."""
    import pyarrow.dataset as ds

    folder = pathlib.Path(output) / RESULTS_DIR
    if not folder.is_dir():
        raise InputError("no results folder: not the output of shoulder-fmu batch", source=str(output))
    table = ds.dataset(folder, format="parquet", partitioning="hive").to_table().to_pandas()
    for column in ("task", "subject"):
        table[column] = table[column].astype(str)
    return table[["task", "subject"] + [c for c in table.columns if c not in ("task", "subject")]]
