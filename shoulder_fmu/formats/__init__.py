"""Every input format a task can come in, behind one dispatcher (docs/adapters.md).

    >>> from shoulder_fmu.formats import read_task_any
    >>> read = read_task_any("job.txt")          # format detected from the content
    >>> read.task, read.subject, read.notes

``read_task_any`` reads the whole task; ``open_task`` gives it a part at a time (what ``shoulder-fmu analyze``
and ``convert`` use, docs/streaming.md).
"""

from __future__ import annotations

import pathlib

from shoulder_fmu.errors import InputError
from shoulder_fmu.formats.common import TaskFile, TaskParts
from shoulder_fmu.formats.mapping import load_mapping

#: format name -> what it is (the --format choices)
FORMATS = {
    "task": "task table, CSV or Parquet with the task columns (README)",
    "3dsspp-batch": "3DSSPP batch file (.txt, first token 3DSSPPBATCHFILE)",
    "3dsspp-export": "3DSSPP export records (.exp, comma-separated with section tags)",
    "opensim": "OpenSim .mot/.sto with task columns (or coordinates through --mapping)",
    "process-simulate": "Process Simulate joint-angle table (CSV with <joint>_<rx|ry|rz>_rad columns)",
    "bvh": "Biovision hierarchy motion (.bvh)",
    "trc": "TRC marker trajectories (tab- or comma-separated)",
    "c3d": "C3D marker trajectories",
}


_TASK_STEMS = ("trunk_", "shoulder_", "elbow_flexion", "forearm_", "wrist_flexion", "wrist_deviation")


def detect_format(path: str | pathlib.Path) -> str:
    """The format of a file from its content (extensions are not trusted: .txt and .csv mean many things)."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise InputError("file not found", source=str(path))
    with path.open("rb") as f:
        head = f.read(4096)
    if not head.strip():
        raise InputError(f"the file is empty: expected one of {', '.join(FORMATS)}", source=str(path))
    if head.startswith(b"PAR1"):
        return "task"
    if len(head) >= 2 and head[1] == 0x50 and path.suffix.lower() == ".c3d":
        return "c3d"  # C3D: the second byte of the header block is 0x50
    text = head.decode("latin-1")
    first = (text.lstrip("\ufeff\xef\xbb\xbf").split(None, 1) or [""])[0]
    lines = text.splitlines()
    if first == "3DSSPPBATCHFILE":
        return "3dsspp-batch"
    if first == "HIERARCHY":
        return "bvh"
    if first.startswith("PathFileType"):
        return "trc"
    if any(line.replace(",", " ").split()[:1] == ["endheader"] for line in lines):
        return "opensim"
    if any(",seg ang," in line or ",hand forces," in line for line in lines[:2]):
        return "3dsspp-export"
    header = next((line for line in lines if line.strip() and not line.startswith("#")), "")
    names = [name.strip() for name in header.split(",")]
    if any(n.endswith("_rad") for n in names) and not any(n.startswith(_TASK_STEMS) for n in names):
        return "process-simulate"  # joint-angle tables are in radians; a task column in radians is a task's error
    if "shoulder_elevation" in header or path.suffix.lower() in (".csv", ".parquet"):
        return "task"  # the task reader explains what a bad table lacks
    if len(head) >= 2 and head[1] == 0x50:
        return "c3d"
    raise InputError(
        f"cannot tell the format from the content: expected one of {', '.join(FORMATS)} (name it with --format)",
        source=str(path),
    )


def read_task_any(
    path: str | pathlib.Path,
    format: str | None = None,
    side: str | None = None,
    mapping: str | pathlib.Path | None = None,
    *,
    ignore_extra_columns: bool = False,
    subject_prefix: str | None = None,
) -> TaskFile:
    """Read a task from any supported file. ``format``: one of FORMATS (default: detected); ``side``: the arm
    to take from files that describe both (default right); ``mapping``: a joint-mapping file for joint-angle
    tables, BVH and OpenSim coordinates (default: the shipped one, shoulder_fmu/formats/default_mapping.toml);
    ``ignore_extra_columns``: leave out the columns of a table that are not task (or joint-angle) columns instead
    of refusing them; ``subject_prefix``: the subject of a marker file whose labels are prefixed ('Derrick' for
    'Derrick:RSHO'; default the only one)."""
    fmt = format or detect_format(path)
    if fmt not in FORMATS:
        raise InputError(f"unknown format {fmt!r}: expected one of {', '.join(FORMATS)}", field="format")
    arm = side or "right"
    if fmt == "task":
        from shoulder_fmu.task import read_task

        return TaskFile(read_task(path, ignore_extra_columns=ignore_extra_columns))
    if fmt == "3dsspp-batch":
        from shoulder_fmu.adapters.threedsspp import read_batch

        return read_batch(path, side=arm)
    if fmt == "3dsspp-export":
        from shoulder_fmu.adapters.threedsspp import read_export

        return read_export(path, side=arm)
    if fmt == "opensim":
        from shoulder_fmu.formats.opensim import read_mot_task

        return read_mot_task(path, side=side, mapping=load_mapping(mapping) if mapping else None)
    if fmt == "process-simulate":
        from shoulder_fmu.adapters.jack import read_process_simulate

        return read_process_simulate(path, load_mapping(mapping), side=arm, ignore_extra_columns=ignore_extra_columns)
    if fmt == "bvh":
        from shoulder_fmu.adapters.jack import read_bvh_task

        return read_bvh_task(path, load_mapping(mapping), side=arm)
    from shoulder_fmu.formats.markers import markers_to_task, select_subject

    if fmt == "trc":
        from shoulder_fmu.formats.trc import read_trc as read_markers
    else:
        from shoulder_fmu.formats.c3d import read_c3d as read_markers
    markers, notes = select_subject(read_markers(path), subject_prefix)
    names = load_mapping(mapping)
    read = markers_to_task(markers, side=side, marker_names=names.markers, measurements=names.measurements)
    read.notes[:0] = notes
    return read


def open_task(
    path: str | pathlib.Path,
    format: str | None = None,
    side: str | None = None,
    mapping: str | pathlib.Path | None = None,
    *,
    ignore_extra_columns: bool = False,
    subject_prefix: str | None = None,
) -> TaskParts:
    """``read_task_any`` a part at a time, so that a long recording is never in memory whole: task tables (CSV,
    Parquet) and OpenSim files are read in parts (validated as they are used, ``ignore_extra_columns`` there),
    the other formats whole and then given in parts."""
    fmt = format or detect_format(path)
    if fmt == "task":
        from shoulder_fmu.task import read_task_parts

        parts, frames, header_line = read_task_parts(path)
        return TaskParts(parts, frames, header_line)
    if fmt == "opensim":
        from shoulder_fmu.formats.opensim import open_mot_task

        return open_mot_task(path, side, load_mapping(mapping) if mapping else None)
    return TaskParts.of(
        read_task_any(
            path, fmt, side, mapping, ignore_extra_columns=ignore_extra_columns, subject_prefix=subject_prefix
        )
    )
