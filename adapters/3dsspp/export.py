"""3DSSPP export records (``.exp``, SPEC 6.2): one comma-separated line per exported frame.

A record starts with 7 untagged fields (analyst, company, units word, task, gender, height, weight) and goes on
in sections, each introduced by a lower-case tag (``seg ang``, ``hand forces``, ``jnt loc``, ``shdr anls``, ...).
Field counts differ between 3DSSPP versions, so sections are found by their tags, never by offsets, and unknown
sections are skipped. The arm posture comes from ``seg ang`` (as a batch file's JOA), the thorax from the torso
line L5/S1 -> C7/T1 of ``jnt loc`` (as 3DSSPP's own body-relative angles take it; SPEC 6.2), or from the ``seg ang``
trunk angle when a record has no joint locations (an assumption, noted); the hand loads from ``hand forces``.
``jnt loc`` and, from 3DSSPP 7, ``shdr anls`` (its shoulder model's forces) are returned as tables.
"""

from __future__ import annotations

import csv
import pathlib
import re

import numpy as np
import pandas as pd

from shoulder_fmu import _native as nat
from shoulder_fmu.errors import InputError
from shoulder_fmu.formats.common import (
    INCH_M,
    POUND_FORCE_N,
    POUND_KG,
    TaskFile,
    checked_subject,
    parse_number,
    read_text,
    task_from_rows,
)
from shoulder_fmu.subject import Subject

from .segments import (
    JOINT_LOCATION_NAMES,
    SIDE_SEGMENT_ANGLES,
    STATIC_NOTE,
    STRAIGHT_ELBOW_NOTE,
    TRUNK_ANGLE_NOTE,
    posture_from_segment_angles,
    trunk_from_3dsspp,
    trunk_from_joint_locations,
)

KNOWN_SECTIONS = (
    "summary",
    "str cap",
    "low back",
    "fatigue",
    "balance",
    "hand forces",
    "seg ang",
    "post ang",
    "jnt loc",
    "jnt forces",
    "jnt mom",
    "shdr anls",
    "shdr gmty",
)
_TAG = re.compile(r"[a-z][a-z ]*[a-z]$")
HEADER_FIELDS = ("analyst", "company", "units", "task", "gender", "height", "weight")
UNITS = {"english": (INCH_M, POUND_FORCE_N, POUND_KG), "metric": (0.01, 1.0, 1.0)}
#: seg ang per side: V before H (SPEC 6.2)
EXPORT_SIDE_ANGLES = (
    "hand V",
    "hand H",
    "hand rotation",
    "forearm V",
    "forearm H",
    "upper arm V",
    "upper arm H",
    "clavicle V",
    "clavicle H",
    "upper leg V",
    "upper leg H",
    "lower leg V",
    "lower leg H",
    "foot V",
    "foot H",
)
assert set(EXPORT_SIDE_ANGLES) == set(SIDE_SEGMENT_ANGLES)
#: `shdr anls` in order: the unknowns of the load-sharing problem of Dickerson, Chaffin & Hughes (2007) (SPEC 4.4:
#: muscle and ligament forces, SC/AC/GH contact xyz, scapulothoracic, stability c1-c8), named by the core's result
#: columns that report them; the SC axial moment is an unknown of ours, not of the paper's.
SHOULDER_COLUMNS = tuple(c for c in nat.UNKNOWN_COLUMNS if c != "sc_axial_moment_Nm")
NEEDED = {"seg ang": 35, "hand forces": 6, "jnt loc": 3 * len(JOINT_LOCATION_NAMES), "shdr anls": len(SHOULDER_COLUMNS)}


def _sections(fields: list[str], source: str, line: int) -> dict[str, list[tuple[int, str]]]:
    """Tagged sections of one record: tag -> [(field number, text)], unknown tags kept (and ignored). A section's
    list ends with (field number, tag) of the tag that closed it, if any, to explain a short section."""
    sections, tag = {}, None
    for k, text in enumerate(fields[len(HEADER_FIELDS) :], len(HEADER_FIELDS) + 1):
        if _TAG.match(text):
            if tag is not None:
                sections[tag].append((k, text))
            tag = text
            if tag in sections and tag in NEEDED:
                raise InputError(
                    f"section {tag!r} appears twice in one record", source=source, line=line, field=f"field {k}"
                )
            sections[tag] = []
        elif tag is not None:
            sections[tag].append((k, text))
        elif text:
            raise InputError(
                f"{text[:30]!r} before the first section tag: expected a tag such as 'summary'",
                source=source,
                line=line,
                field=f"field {k}",
            )
    return sections


def _values(sections: dict, tag: str, source: str, line: int) -> np.ndarray | None:
    if tag not in sections:
        return None
    items = sections[tag]
    closer = items.pop() if items and _TAG.match(items[-1][1]) else None
    items = [(k, t) for k, t in items if t]
    if len(items) < NEEDED[tag]:
        ended = (
            f" (it ends at field {closer[0]}, {closer[1]!r}, read as the next section's tag)"
            if closer
            else " (it ends with the line: truncated record?)"
        )
        raise InputError(
            f"section {tag!r} has {len(items)} values, expected at least {NEEDED[tag]}{ended}",
            source=source,
            line=line,
            field=tag,
        )
    if tag == "jnt loc" and len(items) % 3:
        raise InputError(
            f"section 'jnt loc' has {len(items)} values: expected x, y, z triplets", source=source, line=line, field=tag
        )
    return np.array(
        [parse_number(t, source, line, f"{tag} value {i + 1} (field {k})") for i, (k, t) in enumerate(items)]
    )


def read_export(path: str | pathlib.Path, side: str = "right") -> TaskFile:
    """Read a 3DSSPP export file into a task for one arm, the subject of its first record, and the tables
    ``joint_locations`` (m, global, one row per record) and ``shoulder_analysis`` (N) when the file has them."""
    source = str(path)
    lines = [
        (n, line) for n, line in enumerate(read_text(path, "a 3DSSPP export file").splitlines(), 1) if line.strip()
    ]
    rows, locations, shoulder, notes, subject, straight = [], [], [], [], None, 0
    for number, line in lines:
        fields = [f.strip() for f in next(csv.reader([line]))]
        if not any(f in KNOWN_SECTIONS for f in fields):
            if number == lines[0][0]:
                notes.append(f"line {number} has no section tag: read as a header row and skipped")
                continue
            raise InputError(
                "no section tag such as 'seg ang' found: expected a 3DSSPP export record", source=source, line=number
            )
        if len(fields) < len(HEADER_FIELDS):
            raise InputError(
                f"{len(fields)} fields: expected at least the 7 untagged fields ({', '.join(HEADER_FIELDS)})",
                source=source,
                line=number,
            )
        units = fields[2].lower()
        if units not in UNITS:
            raise InputError(
                f"units {fields[2]!r}: expected 'English' or 'Metric'",
                source=source,
                line=number,
                field="field 3 (units)",
            )
        length, force, mass = UNITS[units]
        if subject is None:
            gender = fields[4].lower()
            if gender not in ("male", "female"):
                raise InputError(
                    f"gender {fields[4]!r}: expected 'Male' or 'Female'",
                    source=source,
                    line=number,
                    field="field 5 (gender)",
                )
            height = parse_number(fields[5], source, number, "field 6 (height)")
            weight = parse_number(fields[6], source, number, "field 7 (weight)")
            subject = checked_subject(
                Subject(height * length, weight * mass, gender), source, number, "field 6 (height)"
            )
        sections = _sections(fields, source, number)
        unknown = sorted(set(sections) - set(KNOWN_SECTIONS))
        if unknown and not any("unknown section" in n for n in notes):
            notes.append(f"unknown section(s) {', '.join(map(repr, unknown))} skipped (line {number})")
        angles = _values(sections, "seg ang", source, number)
        if angles is None:
            raise InputError("no 'seg ang' section: the posture is needed", source=source, line=number, field="seg ang")
        per_side = dict(zip(EXPORT_SIDE_ANGLES, angles[0:15] if side == "right" else angles[15:30]))
        points = _values(sections, "jnt loc", source, number)
        if points is not None:  # the thorax along the torso line, as 3DSSPP's own posture angles
            try:
                trunk = trunk_from_joint_locations(dict(zip(JOINT_LOCATION_NAMES, points.reshape(-1, 3) * length)))
            except InputError as exc:
                raise InputError(str(exc), source=source, line=number, field="jnt loc") from None
        else:  # neck angles differ in number between versions: trunk and pelvis are the last five values
            trunk = trunk_from_3dsspp(*angles[-5:])
            if not any(n == TRUNK_ANGLE_NOTE for n in notes):
                notes.append(TRUNK_ANGLE_NOTE)
        row, was_straight = posture_from_segment_angles(per_side, trunk, side)
        straight += was_straight
        loads = _values(sections, "hand forces", source, number)
        if loads is None:
            loads = np.zeros(6)
            if not any("hand forces" in n for n in notes):
                notes.append("no 'hand forces' section: hand loads set to 0")
        magnitude, v, h = loads[0:3] if side == "right" else loads[3:6]
        v, h = np.radians(v), np.radians(h)
        row.update(
            zip(
                (f"hand_force_{a}_N" for a in "xyz"),
                magnitude * force * np.array([np.cos(v) * np.cos(h), np.cos(v) * np.sin(h), np.sin(v)]),
            )
        )
        rows.append(row)
        if points is not None:
            names = [f"{n.replace(' ', '_').replace('/', '_')}_{a}_m" for n in JOINT_LOCATION_NAMES for a in "xyz"]
            locations.append(dict(zip(names, points * length)))
        forces = _values(sections, "shdr anls", source, number)
        if forces is not None:
            shoulder.append(dict(zip(SHOULDER_COLUMNS, forces * force)))
    if straight:
        notes.append(f"{STRAIGHT_ELBOW_NOTE} ({straight} of {len(rows)} frames)")
    notes.append(STATIC_NOTE)
    tables = {}
    if locations:
        tables["joint_locations"] = pd.DataFrame(locations)
    if shoulder:
        tables["shoulder_analysis"] = pd.DataFrame(shoulder)
    return TaskFile(task_from_rows(rows, source, side), subject, notes, tables)
