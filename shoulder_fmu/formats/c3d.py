"""C3D marker files: the POINT group's labels, rate and units, and the point trajectories.

A C3D file declares its own sizes (points, frames, analog samples, parameter records and their dimensions), and a
damaged file declares wrong ones. Reading is therefore in two steps:

1. ``c3d_layout`` walks the header and the parameter section here, in Python, and checks every declared size
   against the file's size: the parameter section and each record inside it and inside the file, the record
   chain moving forward, dimensions of at most 7 bytes, the data section large enough for the frames, points
   and analog samples the header and the POINT/ANALOG parameters declare. A file that fails is an InputError
   naming the byte or record; so the library below is never asked to allocate more than the file can hold.
2. ezc3d (imported only in the child) reads the file in a child process (``c3d_child.py``) with an
   address-space limit (1 GiB + 48 x the file size, at most half the machine's memory) and a CPU-time limit
   (2 s + 2 s per MB; a normal read takes 0.2 s of it for 1 MB), so that whatever the library still does with a
   damaged file (a crash, a loop, a large allocation) ends the child, not the caller: it becomes an InputError too.
The C3D layout is that of the C3D file format user guide (c3d.org): 512-byte blocks, the header block's
16-bit words, the parameter section's group and parameter records.
"""

from __future__ import annotations

import dataclasses
import math
import os
import pathlib
import signal
import struct
import subprocess
import sys
import tempfile

import numpy as np

from shoulder_fmu.errors import InputError
from shoulder_fmu.formats.markers import Markers

UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
BLOCK = 512
KEY = 0x50
#: parameter-section processor byte -> byte order of its integers (DEC/VAX integers are little-endian)
PROCESSORS = {84: "<", 85: "<", 86: ">"}
#: parameter data type -> bytes per element (-1 character, 1 byte, 2 16-bit integer, 4 float)
TYPE_BYTES = {-1: 1, 1: 1, 2: 2, 4: 4}
CHILD = pathlib.Path(__file__).with_name("c3d_child.py")
#: the PROCESSING parameters in which Vicon Nexus keeps a subject's Plug-in Gait measurements (mm)
MEASUREMENT_PARAMETERS = {
    "MARKERDIAMETER": "marker_diameter_mm",
    "RELBOWWIDTH": "right_elbow_width_mm",
    "LELBOWWIDTH": "left_elbow_width_mm",
    "RSHOULDEROFFSET": "right_shoulder_offset_mm",
    "LSHOULDEROFFSET": "left_shoulder_offset_mm",
}


@dataclasses.dataclass
class C3DLayout:
    """What a C3D file declares, checked against its size."""

    points: int
    frames: int
    analog_per_frame: int
    float_data: bool
    data_start: int  # byte offset of the data section
    parameters: dict  # (GROUP, NAME) -> (type, dims, values)


def _int8(b: int) -> int:
    return b - 256 if b > 127 else b


def _float(raw: bytes, processor: int) -> float:
    """A 4-byte float in the file's format: IEEE (Intel little-, MIPS big-endian) or DEC/VAX F-floating."""
    if processor == 86:
        return struct.unpack(">f", raw)[0]
    if processor == 85:  # VAX F: 16-bit words swapped against IEEE little-endian, exponent bias 128 (= IEEE / 4)
        return struct.unpack("<f", raw[2:4] + raw[0:2])[0] / 4.0
    return struct.unpack("<f", raw)[0]


def _values(raw: bytes, kind: int, dims: tuple, order: str, processor: int):
    """A parameter's data: a list of strings for characters, else a flat array of numbers."""
    if kind == -1:
        width = dims[0] if dims else 1
        return [raw[i : i + width].decode("latin-1").strip() for i in range(0, len(raw), width)] if raw else []
    if kind == 1:
        return np.frombuffer(raw, dtype=np.int8).astype(float)
    if kind == 2:
        return np.frombuffer(raw, dtype=f"{order}i2").astype(float)
    return np.array([_float(raw[i : i + 4], processor) for i in range(0, len(raw), 4)])


def c3d_layout(data: bytes, source: str) -> C3DLayout:
    """The checked layout of a C3D file's bytes (module docstring, step 1); InputError for anything that does
    not fit in the file."""
    size = len(data)

    def fail(message: str, field: str | None = None):
        raise InputError(message, source=source, field=field)

    if size < 2 * BLOCK:
        fail(f"{size} bytes: a C3D file has a 512-byte header and at least one parameter block (truncated?)")
    if data[1] != KEY:
        fail(f"byte 2 is 0x{data[1]:02x}: a C3D header has 0x50 there (not a C3D file?)", "header")
    first_block = data[0]
    start = (first_block - 1) * BLOCK
    if first_block < 2 or start + BLOCK > size:
        fail(
            f"the header puts the parameters at block {first_block}: expected a block from 2 to {size // BLOCK}",
            "header word 1",
        )
    processor = data[start + 3]
    if processor not in PROCESSORS:
        fail(f"processor type {processor}: expected 84 (Intel), 85 (DEC) or 86 (MIPS)", "parameter section byte 4")
    order = PROCESSORS[processor]
    blocks = data[start + 2]
    end = start + blocks * BLOCK
    if blocks == 0 or end > size:
        fail(
            f"{blocks} parameter blocks from block {first_block}: the file has {size // BLOCK} blocks",
            "parameter section byte 3",
        )
    points, analog, first, last, _gap = struct.unpack_from(f"{order}HHHHH", data, 2)
    scale_negative = bool(data[{84: 15, 85: 13, 86: 12}[processor]] & 0x80)
    data_block = struct.unpack_from(f"{order}H", data, 16)[0]

    parameters, groups, pos, record = {}, {}, start + 4, 0
    while pos + 2 <= end:
        record += 1
        length, group = abs(_int8(data[pos])), _int8(data[pos + 1])
        if length == 0 or group == 0:
            break  # the end of the parameter records
        body = pos + 2 + length + 2
        if body > end:
            fail(f"record {record} at byte {pos + 1} runs past the parameter section (byte {end})", "parameters")
        name = data[pos + 2 : pos + 2 + length].decode("latin-1").strip().upper()
        offset = struct.unpack_from(f"{order}h", data, pos + 2 + length)[0]
        if group < 0:
            if body + 1 > end or body + 1 + data[body] > end:
                fail(f"group {name!r} (record {record}) runs past the parameter section", "parameters")
            groups[-group] = name
        else:
            if body + 2 > end:
                fail(f"parameter {name!r} (record {record}) runs past the parameter section", "parameters")
            kind, ndims = _int8(data[body]), data[body + 1]
            if kind not in TYPE_BYTES or ndims > 7:
                fail(
                    f"parameter {name!r} (record {record}): type {kind} with {ndims} dimensions, expected type -1, "
                    "1, 2 or 4 and at most 7 dimensions",
                    "parameters",
                )
            dims = tuple(data[body + 2 : body + 2 + ndims])
            nbytes = math.prod(dims) * TYPE_BYTES[kind]
            values_at = body + 2 + ndims
            described = values_at + nbytes  # the description's length byte, then the description
            if described + 1 > end or described + 1 + data[described] > end:
                fail(
                    f"parameter {name!r} (record {record}) declares {nbytes} bytes of values (dimensions "
                    f"{'x'.join(map(str, dims)) or 'scalar'}), past the parameter section",
                    "parameters",
                )
            parameters[(group, name)] = (kind, dims, data[values_at : values_at + nbytes])
        if offset == 0:
            break
        if offset < 0 or pos + 2 + length + offset <= pos or pos + 2 + length + offset > end:
            fail(
                f"record {record} ({name!r}) points to the next one {offset} bytes on, outside the parameter section",
                "parameters",
            )
        pos = pos + 2 + length + offset

    named = {
        (groups.get(g, ""), n): (kind, dims, _values(raw, kind, dims, order, processor))
        for (g, n), (kind, dims, raw) in parameters.items()
    }

    def count(group: str, name: str) -> float:
        """A count parameter's first value (16-bit integers read unsigned, as counts above 32767 are written)."""
        kind, _, values = named.get((group, name), (None, None, []))
        if isinstance(values, list) or not len(values) or not np.isfinite(values[0]):
            return 0.0
        return float(values[0]) % 65536 if kind == 2 else max(float(values[0]), 0.0)

    frames = last - first + 1 if last >= first else 0
    # ezc3d takes some counts from parameters when they are larger than the header's 16-bit words
    frames = max(frames, int(min(count("POINT", "FRAMES"), 2**31)))
    points = max(points, int(min(count("POINT", "USED"), 2**31)))
    rate, analog_rate = count("POINT", "RATE"), count("ANALOG", "RATE")
    analog_channels = int(min(count("ANALOG", "USED"), 2**31))
    ratio = analog_rate / rate if rate > 0 and analog_rate > 0 else 1.0
    if not ratio < 1e6:
        fail(
            f"ANALOG:RATE {analog_rate:g} over POINT:RATE {rate:g}: expected a ratio of analog to point samples",
            "ANALOG:RATE",
        )
    analog = max(analog, int(math.ceil(analog_channels * ratio)))
    data_start = (data_block - 1) * BLOCK
    if data_block < 2 or data_start < end:
        fail(
            f"the data section starts at block {data_block}, inside the header or parameters (which end at block "
            f"{end // BLOCK})",
            "header word 9",
        )
    word = 4 if scale_negative else 2
    needed = frames * (4 * points + analog) * word
    if data_start + needed > size:
        fail(
            f"{frames} frames of {points} points and {analog} analog samples need {needed} bytes of data from byte "
            f"{data_start}, but the file has {size} bytes (truncated, or a damaged count)",
            "header",
        )
    return C3DLayout(points, frames, analog, scale_negative, data_start, named)


def _memory_limit(size: int) -> int:
    physical = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    return int(min(2**30 + 48 * size, physical // 2))


def _read_in_child(path: pathlib.Path, size: int) -> dict:
    cpu = math.ceil(2 + 2 * size / 1e6)
    with tempfile.TemporaryDirectory(prefix="shoulder_fmu_c3d_") as tmp:
        out = pathlib.Path(tmp) / "points.npz"
        environment = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
        try:
            done = subprocess.run(
                [sys.executable, "-I", str(CHILD), str(path), str(out), str(_memory_limit(size)), str(cpu)],
                capture_output=True,
                text=True,
                timeout=3 * cpu + 5,
                env=environment,
            )
        except subprocess.TimeoutExpired:
            raise InputError(
                f"reading took longer than {3 * cpu + 5} s and was stopped (a damaged file?)", source=str(path)
            ) from None
        if done.returncode == 0:
            with np.load(out) as stored:
                return {k: stored[k] for k in stored.files}
    message = (done.stderr.strip().splitlines() or [""])[-1]
    if done.returncode == -signal.SIGXCPU:
        raise InputError(
            f"reading took more than {cpu} s of processor time and was stopped (a damaged file?)", source=str(path)
        )
    if done.returncode < 0:
        try:
            name = signal.Signals(-done.returncode).name
        except ValueError:
            name = f"signal {-done.returncode}"
        raise InputError(f"the C3D library stopped on this file ({name}): it is damaged", source=str(path))
    if "MemoryError" in message or "bad_alloc" in message:
        raise InputError(
            f"reading needs more than {_memory_limit(size) / 2**30:.1f} GiB: a damaged count?", source=str(path)
        )
    raise InputError(f"cannot be read as C3D ({message or f'exit status {done.returncode}'})", source=str(path))


def read_c3d(path: str | pathlib.Path) -> Markers:
    """Marker trajectories in metres from a C3D file (residual < 0 marks a gap, as NaN); module docstring."""
    source, path = str(path), pathlib.Path(path)
    if not path.is_file():
        raise InputError("file not found", source=source)
    data = path.read_bytes()
    layout = c3d_layout(data, source)
    got = _read_in_child(path, len(data))
    names = [str(n).strip() for n in got["labels"]]
    rate = float(got["rate"][0]) if got["rate"].size else 0.0
    units = str(got["units"][0]).strip().lower() if got["units"].size else "mm"
    if units not in UNITS:
        raise InputError(f"POINT:UNITS {units!r}: expected mm, cm or m", source=source, field="POINT:UNITS")
    points = got["points"]  # (4, markers, frames)
    if not names:
        raise InputError(
            "no marker labels (POINT:LABELS): expected a marker trial", source=source, field="POINT:LABELS"
        )
    if points.ndim != 3 or points.shape[1] != len(names) or points.shape[2] == 0:
        raise InputError(
            f"{points.shape[1] if points.ndim == 3 else 0} point trajectories of "
            f"{points.shape[-1] if points.ndim == 3 else 0} frames for {len(names)} labels: expected a "
            f"trajectory per label ({layout.points} points, {layout.frames} frames declared)",
            source=source,
        )
    if not 0 < rate < 1e6:
        raise InputError(f"frame rate {rate:g} Hz: expected a positive POINT:RATE", source=source, field="POINT:RATE")
    xyz = np.transpose(points[:3], (2, 1, 0)) * UNITS[units]
    residual = got["residuals"]
    if residual.shape[1:] == points.shape[1:]:
        xyz[np.transpose(residual[0], (1, 0)) < 0] = np.nan
    time = (float(got["first_frame"]) + np.arange(xyz.shape[0])) / rate
    return Markers(names, time - time[0], xyz, rate, source, measurements=_measurements(layout))


def _measurements(layout: C3DLayout) -> dict:
    """The Plug-in Gait measurements (mm) of the file's PROCESSING group that are given (positive)."""
    out = {}
    for name, key in MEASUREMENT_PARAMETERS.items():
        kind, _, values = layout.parameters.get(("PROCESSING", name), (None, None, []))
        if kind in (1, 2, 4) and len(values) and 0 < values[0] < 500:
            out[key] = float(values[0])
    return out


def write_c3d(markers: Markers, path: str | pathlib.Path) -> None:
    """Write marker trajectories (mm) as a C3D file."""
    import ezc3d

    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [float(markers.rate)]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = list(markers.names)
    points = np.ones((4, len(markers.names), len(markers.time)))
    points[:3] = np.transpose(markers.positions * 1e3, (2, 1, 0))
    c3d["data"]["points"] = points
    c3d.add_parameter("POINT", "UNITS", ["mm"])
    c3d.write(str(path))
