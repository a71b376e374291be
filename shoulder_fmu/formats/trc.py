"""TRC marker files (the OpenSim/Motion Analysis text format), tab- or comma-separated.

Line 1 ``PathFileType 4 (X/Y/Z) name``; line 2 the names and line 3 the values of DataRate, CameraRate,
NumFrames, NumMarkers, Units, ...; line 4 ``Frame# Time`` and the marker names (each over three columns); line 5
the X1 Y1 Z1 ... labels; then one row per frame (an empty line may come first). Empty fields are gaps (NaN).
"""

from __future__ import annotations

import pathlib

import numpy as np

from shoulder_fmu.errors import InputError
from shoulder_fmu.formats.common import parse_number, read_text
from shoulder_fmu.formats.markers import Markers

UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}


def _split(line: str, comma: bool) -> list[str]:
    return [f.strip() for f in (line.split(",") if comma else line.split("\t"))]


def read_trc(path: str | pathlib.Path) -> Markers:
    """Marker trajectories in metres from a TRC file."""
    source = str(path)
    lines = read_text(path, "a TRC marker file").splitlines()
    if not lines[0].startswith("PathFileType"):
        raise InputError(f"the first line starts {lines[0][:20]!r}: expected 'PathFileType'", source=source, line=1)
    comma = "\t" not in lines[0]
    if len(lines) < 5:
        raise InputError(
            f"{len(lines)} lines: a TRC file has 5 header lines before its data (truncated?)", source=source
        )
    keys, values = _split(lines[1], comma), _split(lines[2], comma)
    header = dict(zip(keys, values))
    for key in ("DataRate", "NumMarkers", "Units"):
        if not header.get(key):
            raise InputError(f"no {key} in the header", source=source, line=3, field=key)
    units = header["Units"].lower()
    if units not in UNITS:
        raise InputError(f"units {header['Units']!r}: expected mm, cm or m", source=source, line=3, field="Units")
    rate = parse_number(header["DataRate"], source, 3, "DataRate")
    count = parse_number(header["NumMarkers"], source, 3, "NumMarkers")
    names = [n for n in _split(lines[3], comma)[2:] if n]
    if rate <= 0 or count != int(count) or count < 1:
        raise InputError(
            f"DataRate {rate:g} and NumMarkers {count:g}: expected positive numbers", source=source, line=3
        )
    if len(names) != int(count):
        raise InputError(
            f"{len(names)} marker names on line 4 but NumMarkers is {int(count)}",
            source=source,
            line=4,
            field="NumMarkers",
        )
    width = 2 + 3 * len(names)
    # each line split as it is parsed: the fields of every line at once took 10 times the file's size
    frames = sum(1 for line in lines[5:] if line.strip(" \t,"))
    if not frames:
        raise InputError("no frames after the header", source=source, line=5)
    time = np.empty(frames)
    xyz = np.empty((frames, len(names), 3))
    rows = ((n, _split(line, comma)) for n, line in enumerate(lines[5:], 6) if line.strip(" \t,"))
    for r, (n, fields) in enumerate(rows):
        fields = fields[:width] if all(f == "" for f in fields[width:]) else fields
        if len(fields) != width:
            raise InputError(
                f"{len(fields)} fields, expected {width} (frame, time and x, y, z of {len(names)} markers)",
                source=source,
                line=n,
            )
        time[r] = parse_number(fields[1], source, n, "Time")
        for k, f in enumerate(fields[2:]):
            xyz[r, k // 3, k % 3] = np.nan if f == "" else parse_number(f, source, n, f"{names[k // 3]} {'XYZ'[k % 3]}")
    notes = []
    stated = header.get("NumFrames", "")
    if stated.isdigit() and int(stated) != frames:
        notes.append(f"the header says NumFrames {stated} but the file has {frames} frames: all {frames} read")
    xyz *= UNITS[units]
    return Markers(names, time, xyz, rate, source, notes)


def write_trc(markers: Markers, path: str | pathlib.Path, units: str = "mm", comma: bool = False) -> None:
    """Write marker trajectories (gaps as empty fields) as a TRC file, tab-separated unless ``comma``."""
    path = pathlib.Path(path)
    sep = "," if comma else "\t"
    n, m = len(markers.time), len(markers.names)
    lines = [
        sep.join(["PathFileType", "4", "(X/Y/Z)", path.name]),
        sep.join(
            [
                "DataRate",
                "CameraRate",
                "NumFrames",
                "NumMarkers",
                "Units",
                "OrigDataRate",
                "OrigDataStartFrame",
                "OrigNumFrames",
            ]
        ),
        sep.join(f"{v}" for v in (f"{markers.rate:g}", f"{markers.rate:g}", n, m, units, f"{markers.rate:g}", 1, n)),
        sep.join(["Frame#", "Time"] + [f for name in markers.names for f in (name, "", "")]),
        sep.join(["", ""] + [f"{a}{k + 1}" for k in range(m) for a in "XYZ"]),
        "",
    ]
    scaled = markers.positions / UNITS[units]
    for i in range(n):
        values = ["" if np.isnan(v) else f"{v:.6f}" for v in scaled[i].ravel()]
        lines.append(sep.join([str(i + 1), f"{markers.time[i]:.6f}"] + values))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
