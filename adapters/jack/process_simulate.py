"""Process Simulate joint-angle tables (SPEC 6.3), a CSV layout defined here and written by the script in
docs/adapters.md:

    time_s,spine_couple_rx_rad,spine_couple_ry_rad,spine_couple_rz_rad,right_shoulder_couple_rx_rad,...

one row per sampled time, one column per joint and rotation (``TxHuman.GetJointAngles`` gives rx, ry, rz in
radians; translations, if written as ``<joint>_tx_mm``, are ignored), optionally the task's hand load columns
(``hand_force_x_N`` ...). Lines starting with ``#`` are comments. The joint mapping turns the angles into inputs.
A column given twice, or one that is none of these, is an error naming it (a misspelt load column must not be
dropped silently).
"""

from __future__ import annotations

import csv
import io
import pathlib
import re
import warnings

import numpy as np
import pandas as pd

from shoulder_fmu.errors import InputError, InputWarning
from shoulder_fmu.formats.common import TaskFile, parse_number, read_text
from shoulder_fmu.formats.mapping import Mapping, load_mapping
from shoulder_fmu.task import (
    IGNORE_EXTRA_HINT,
    INPUT_COLUMNS,
    TIME_COLUMN,
    check_unique_columns,
    unknown_column_message,
)

_ANGLE = re.compile(r".+_rad$")  # <joint>_<rx|ry|rz>_rad, or any source an edited mapping names
_TRANSLATION = re.compile(r".+_mm$")
MAX_ANGLE_RAD = 100.0  # 16 turns: beyond it a value is not a joint angle (and its degrees overflow)


def read_joint_angle_table(path: str | pathlib.Path, ignore_extra_columns: bool = False) -> pd.DataFrame:
    """The table in degrees, columns without the unit suffix (``right_elbow_rx``), ``time_s`` and load columns
    as they are; translations left out. Other columns are an error, or left out with ``ignore_extra_columns``."""
    source = str(path)
    lines = [
        (n, line)
        for n, line in enumerate(read_text(path, "a Process Simulate joint-angle table").splitlines(), 1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not lines:
        raise InputError("no header row: expected time_s and <joint>_<rx|ry|rz>_rad columns", source=source)
    (header_line, header), body = lines[0], lines[1:]
    names = [n.strip() for n in next(csv.reader(io.StringIO(header)))]
    check_unique_columns(names, source, header_line)
    if TIME_COLUMN not in names:
        raise InputError(f"no {TIME_COLUMN} column", source=source, line=header_line)
    extra = [
        n for n in names if not (n == TIME_COLUMN or n in INPUT_COLUMNS or _ANGLE.match(n) or _TRANSLATION.match(n))
    ]
    if extra and not ignore_extra_columns:
        expected = (
            "time_s, <joint>_<rx|ry|rz>_rad angles, <joint>_<tx|ty|tz>_mm translations or the task's load columns"
        )
        raise InputError(
            f"{unknown_column_message(extra[0], [TIME_COLUMN, *INPUT_COLUMNS], expected)} ({IGNORE_EXTRA_HINT})",
            source=source,
            line=header_line,
            field=extra[0],
        )
    if extra:
        warnings.warn(
            f"{source}: column(s) {', '.join(extra)} are not joint-angle or task columns: left out",
            InputWarning,
            stacklevel=1,
        )
    if not body:
        raise InputError("no rows after the header", source=source, line=header_line)
    data = np.empty((len(body), len(names)))
    for r, (n, line) in enumerate(body):
        fields = next(csv.reader(io.StringIO(line)))
        if len(fields) != len(names):
            raise InputError(f"{len(fields)} values, expected {len(names)} (one per column)", source=source, line=n)
        data[r] = [parse_number(f.strip(), source, n, names[k]) for k, f in enumerate(fields)]
    angles = [k for k, name in enumerate(names) if _ANGLE.match(name)]
    too_large = np.abs(data[:, angles]) > MAX_ANGLE_RAD
    if too_large.any():
        r, k = (int(v[0]) for v in np.nonzero(too_large))
        raise InputError(
            f"{data[r, angles[k]]:g} rad: expected a joint angle in radians (at most {MAX_ANGLE_RAD:g} in size)",
            source=source,
            line=body[r][0],
            field=names[angles[k]],
        )
    columns = {}
    for k, name in enumerate(names):
        if _ANGLE.match(name):
            columns[name[: -len("_rad")]] = np.degrees(data[:, k])
        elif name == TIME_COLUMN or name in INPUT_COLUMNS:
            columns[name] = data[:, k]
    return pd.DataFrame(columns)


def read_process_simulate(
    path: str | pathlib.Path, mapping: Mapping | None = None, side: str = "right", ignore_extra_columns: bool = False
) -> TaskFile:
    """Task of one arm from a Process Simulate joint-angle table through a joint mapping (default: the shipped one)."""
    mapping = mapping or load_mapping()
    return mapping.apply(read_joint_angle_table(path, ignore_extra_columns), source=str(path), side=side)
