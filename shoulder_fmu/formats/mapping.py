"""The user-editable joint mapping (TOML; the shipped default is ``default_mapping.toml`` beside this file):
joint-angle sources -> model inputs with sign and offset, the BVH skeleton's segment joints, world axes and
rest posture, and (``[markers]``) other names of the markers and the Plug-in Gait measurements of a marker trial."""

from __future__ import annotations

import dataclasses
import pathlib
import tomllib

import numpy as np
import pandas as pd

from shoulder_fmu.errors import InputError
from shoulder_fmu.formats.common import TaskFile, task_columns
from shoulder_fmu.formats.markers import MARKER_NAMES, MEASUREMENTS
from shoulder_fmu.task import INPUT_COLUMNS, TIME_COLUMN, validate_task

DEFAULT_MAPPING = pathlib.Path(__file__).with_name("default_mapping.toml")
POSTURE_COLUMNS = [c for c in INPUT_COLUMNS if c.endswith("_deg")]
BVH_SEGMENTS = ("thorax", "upper_arm", "forearm", "hand")
AXES = {f"{s}{a}": (1.0 if s == "+" else -1.0) * np.eye(3)["XYZ".index(a)] for s in "+-" for a in "XYZ"}


@dataclasses.dataclass(frozen=True)
class Term:
    source: str
    sign: float


@dataclasses.dataclass
class Mapping:
    """A parsed mapping file. ``angles[side][input] = (terms, offset_deg)``."""

    angles: dict
    bvh_axes: np.ndarray | None  # rows: the worker's right, forward, up in BVH world coordinates; None: the file's
    bvh_joints: dict  # "thorax", "right_upper_arm", ... -> joint names ([]: the skeleton family's)
    rest_posture: dict | None  # task column -> degrees; None: the rest pose the file's OFFSETs give
    source: str
    markers: dict = dataclasses.field(default_factory=dict)  # role -> names, or {"right": ..., "left": ...}
    measurements: dict = dataclasses.field(default_factory=dict)  # Plug-in Gait measurements, mm

    def sources(self, side: str) -> set[str]:
        return {t.source for terms, _ in self.angles[side].values() for t in terms}

    def apply(self, table: pd.DataFrame, source: str, side: str | None = None) -> TaskFile:
        """Task from a table of joint angles in degrees (columns named as the sources; ``time_s``; task load
        columns such as ``hand_force_z_N`` pass through)."""
        task = self.task_table(table, source, side)
        if task.empty:
            raise InputError("no frames found: expected at least one posture", source=source)
        return TaskFile(validate_task(task, source=source), notes=[self.note])

    def task_table(self, table: pd.DataFrame, source: str, side: str | None = None) -> pd.DataFrame:
        """``apply``'s task table, not validated yet (a part of a long table at a time: ``task.validate_chunks``)."""
        side = side or "right"
        missing = sorted(self.sources(side) - set(table.columns))
        if missing:
            raise InputError(
                f"the mapping {self.source} needs column(s) {', '.join(missing)} for the {side} arm; "
                f"the table has {', '.join(map(str, table.columns[:12]))}",
                source=source,
            )
        rows = pd.DataFrame({TIME_COLUMN: table[TIME_COLUMN]})
        for column, (terms, offset) in self.angles[side].items():
            rows[column] = offset + sum(t.sign * table[t.source] for t in terms)
        for column in INPUT_COLUMNS:
            if column not in rows and column in table:
                rows[column] = table[column]
        return task_columns(rows, side)

    @property
    def note(self) -> str:
        return f"joint angles mapped with {self.source}"


def world_axes(up: np.ndarray, forward: np.ndarray) -> np.ndarray | None:
    """Rows: the worker's right, forward and up in a BVH world (right = forward x up), or None when ``up`` and
    ``forward`` are not perpendicular axes."""
    if abs(np.dot(up, forward)) > 0.5:
        return None
    return np.vstack([np.cross(forward, up), forward, up])


def load_mapping(path: str | pathlib.Path | None = None) -> Mapping:
    """Read a mapping file (default: the shipped one); errors name the file and the entry."""
    path = pathlib.Path(path) if path else DEFAULT_MAPPING
    source = str(path)
    if not path.is_file():
        raise InputError("mapping file not found", source=source)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8", errors="strict"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"not a valid TOML mapping file ({exc})", source=source) from None
    angles = {}
    for side in ("right", "left"):
        entries = doc.get("angles", {}).get(side, {})
        if not isinstance(entries, dict):
            raise InputError("expected a table of inputs", source=source, field=f"angles.{side}")
        angles[side] = {}
        for column, entry in entries.items():
            where = f"angles.{side}.{column}"
            if column not in POSTURE_COLUMNS:
                raise InputError(
                    f"unknown model input: expected one of {', '.join(POSTURE_COLUMNS)}", source=source, field=where
                )
            if not isinstance(entry, dict) or not isinstance(entry.get("sources"), dict) or not entry["sources"]:
                raise InputError(
                    "expected { sources = { column = sign, ... }, offset_deg = number }", source=source, field=where
                )
            offset = entry.get("offset_deg", 0.0)
            signs = list(entry["sources"].values()) + [offset]
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in signs):
                raise InputError("signs and offset_deg must be numbers", source=source, field=where)
            angles[side][column] = ([Term(s, float(k)) for s, k in entry["sources"].items()], float(offset))
    bvh = doc.get("bvh", {})
    if not isinstance(bvh, dict):
        raise InputError("expected a table", source=source, field="bvh")
    axes = None
    if "up" in bvh or "forward" in bvh:
        up, forward = bvh.get("up", "+Y"), bvh.get("forward", "+Z")
        for key, value in (("up", up), ("forward", forward)):
            if value not in AXES:
                raise InputError(f"{value!r}: expected one of {', '.join(AXES)}", source=source, field=f"bvh.{key}")
        axes = world_axes(AXES[up], AXES[forward])
        if axes is None:
            raise InputError(f"up {up} and forward {forward} must be different axes", source=source, field="bvh")
    joints = {}
    for key in ("thorax",) + tuple(f"{s}_{g}" for s in ("right", "left") for g in BVH_SEGMENTS[1:]):
        names = bvh.get(key, [])
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise InputError("expected a list of joint names", source=source, field=f"bvh.{key}")
        joints[key] = names
    rest = {c: 0.0 for c in POSTURE_COLUMNS} if "rest_posture" in bvh else None
    for column, value in bvh.get("rest_posture", {}).items():
        if column not in POSTURE_COLUMNS or not isinstance(value, (int, float)) or isinstance(value, bool):
            raise InputError(
                f"expected a model input in degrees ({', '.join(POSTURE_COLUMNS)})",
                source=source,
                field=f"bvh.rest_posture.{column}",
            )
        rest[column] = float(value)
    markers, measurements = _markers_section(doc.get("markers", {}), source)
    return Mapping(angles, axes, joints, rest, source, markers, measurements)


def _markers_section(section, source: str) -> tuple[dict, dict]:
    """``[markers]``: role = name(s) (tried with the side's R/L prefix or suffix) or { right = ..., left = ... }
    (labels exactly as written); measurements (MEASUREMENTS keys, or right_/left_ ones) in mm; hand = false."""
    if not isinstance(section, dict):
        raise InputError("expected a table of marker roles and measurements", source=source, field="markers")
    names, measurements = {}, {}
    sided = {f"{side}_{key}" for side in ("right", "left") for key in MEASUREMENTS}

    def labels(value, where: str) -> tuple:
        value = [value] if isinstance(value, str) else value
        if not isinstance(value, list) or not value or not all(isinstance(v, str) and v.strip() for v in value):
            raise InputError("expected a marker name or a list of names", source=source, field=where)
        return tuple(v.strip() for v in value)

    for key, value in section.items():
        where = f"markers.{key}"
        if key == "hand":  # hand = false leaves the hand markers out (wrist angles 0)
            if value is not False:
                raise InputError("expected false (to leave the hand markers out)", source=source, field=where)
            names["hand"] = False
        elif key in MEASUREMENTS or key in sided:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < 500:
                raise InputError("expected a length in mm (0-500)", source=source, field=where)
            measurements[key] = float(value)
        elif key in MARKER_NAMES:
            if isinstance(value, dict):
                unknown = set(value) - {"right", "left"}
                if unknown:
                    raise InputError(f"{sorted(unknown)}: expected right and left", source=source, field=where)
                names[key] = {side: labels(v, f"{where}.{side}") for side, v in value.items()}
            else:
                names[key] = labels(value, where)
        else:
            expected = ", ".join([*MARKER_NAMES, *MEASUREMENTS])
            raise InputError(
                f"unknown marker role or measurement: expected one of {expected} (measurements also "
                "as right_... and left_...)",
                source=source,
                field=where,
            )
    return names, measurements
