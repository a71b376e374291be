"""C3D files: the real two-player Plug-in-Gait recording read as its bytes say (checked against the data section
unpacked here with struct), and damaged files -- wrong sizes, empty parameters, a library that crashes, loops or
runs out of memory -- giving one InputError each, never a crash or a hang."""

import pathlib
import struct

import numpy as np
import pytest
from support import DATA

import shoulder_fmu as sf
from shoulder_fmu.formats import c3d as c3d_module
from shoulder_fmu.formats.c3d import read_c3d

TENNIS = DATA / "motion" / "kineticstoolkit_tennis_2players" / "kinematics_tennis_serve_2players.c3d"


def test_the_real_recording_reads_as_its_data_section_says():
    data = TENNIS.read_bytes()
    # C3D user guide: header word 2 points, words 4-5 first/last frame, word 9 the data block; float data
    points, _, first, last = struct.unpack_from("<HHHH", data, 2)
    start = (struct.unpack_from("<H", data, 16)[0] - 1) * 512
    frames = last - first + 1
    raw = np.frombuffer(data, dtype="<f4", count=frames * points * 4, offset=start).reshape(frames, points, 4)
    markers = read_c3d(TENNIS)
    assert (len(markers.names), len(markers.time), markers.rate) == (78, 599, 50.0)
    assert markers.names[0] == "Derrick:C7" and markers.names[-1] == "Viktor:T10"
    expected = raw[:, :, :3].astype(float)  # POINT:UNITS is 'm'
    expected[raw[:, :, 3] < 0] = np.nan  # a negative residual marks a gap
    np.testing.assert_allclose(markers.positions, expected, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(markers.time, np.arange(599) / 50.0)


def damaged(tmp_path, changes: dict[int, bytes] | None = None, cut: int | None = None) -> pathlib.Path:
    data = bytearray(TENNIS.read_bytes())
    for at, new in (changes or {}).items():
        data[at : at + len(new)] = new
    path = tmp_path / "damaged.c3d"
    path.write_bytes(bytes(data[:cut]))
    return path


# byte offsets in the real file (parameter section from byte 512): POINT:USED's value at 536, POINT:UNITS's and
# POINT:RATE's number of dimensions at 1537 and 1550, the header's last frame at 8 and data block at 16
BAD = {
    "truncated data": (
        dict(cut=600_000),
        r"599 frames of 78 points .* need 747552 bytes of data from byte 2048, but "
        r"the file has 600000 bytes \(truncated",
    ),
    "truncated header": (dict(cut=700), "700 bytes: a C3D file has a 512-byte header and at least one parameter"),
    "not a c3d": (dict(changes={1: b"\x51"}), "byte 2 is 0x51: a C3D header has 0x50 there"),
    "parameters in the header": (
        dict(changes={0: b"\x01"}),
        "field header word 1: the header puts the parameters at block 1",
    ),
    "no parameter blocks": (dict(changes={514: b"\x00"}), "0 parameter blocks from block 2"),
    "parameters over the data": (dict(changes={514: b"\xff"}), "the data section starts at block 5, inside the header"),
    "unknown processor": (dict(changes={515: b"\x10"}), "processor type 16"),
    "more points declared": (dict(changes={536: b"\xff"}), "599 frames of 255 points"),
    "last frame 65535": (dict(changes={8: b"\xff\xff"}), "65484 frames of 78 points"),
    "data inside the parameters": (dict(changes={16: b"\x01\x00"}), "the data section starts at block 1"),
    "empty POINT:RATE": (dict(changes={1550: b"\x01"}), r"cannot be read as C3D \(OSError: The format is not standard"),
    # one byte (POINT:UNITS's number of dimensions 1 -> 0) that makes ezc3d 1.7 crash its process
    "a segmentation fault in ezc3d": (
        dict(changes={1537: b"\x00"}),
        r"the C3D library stopped on this file \(SIGSEGV\)",
    ),
    # one of the reported IndexErrors: the POINT group's name damaged ('PO\\0NT'), so ezc3d finds no POINT:LABELS
    "no POINT group": (dict(changes={518: b"\x00"}), r"field POINT:LABELS: no marker labels"),
    "record chain backwards": (dict(changes={533: b"\x80"}), "points to the next one"),
}


@pytest.mark.parametrize("name", BAD)
def test_damaged_files_give_one_input_error(tmp_path, name):
    kwargs, message = BAD[name]
    path = damaged(tmp_path, **kwargs)
    with pytest.raises(sf.InputError, match=message) as caught:
        read_c3d(path)
    assert str(caught.value).startswith(str(path)) and "\n" not in str(caught.value)


@pytest.mark.parametrize(
    "script, message",
    [
        (
            "import os, signal; os.kill(os.getpid(), signal.SIGSEGV)",
            r"the C3D library stopped on this file \(SIGSEGV\)",
        ),
        (
            "import sys, resource; limit = int(sys.argv[3]); resource.setrlimit(resource.RLIMIT_AS, (limit, limit)); "
            "x = bytearray(2**34)",
            "reading needs more than 1.0 GiB",
        ),
        ("raise RuntimeError('the library says no')", r"cannot be read as C3D \(RuntimeError: the library says no\)"),
    ],
)
def test_what_the_library_does_to_its_process_ends_in_an_input_error(tmp_path, monkeypatch, script, message):
    """The child process stands in for ezc3d meeting a damaged file: a segmentation fault (28 one-byte mutants
    did that), an allocation of 16 GiB (two did 12.7 and > 16.8 GB), an exception."""
    child = tmp_path / "child.py"
    child.write_text(
        "import sys\n"
        + ("def main():\n    " + script + "\n" if "raise" in script else script + "\n")
        + ("main()\n" if "raise" in script else "")
    )
    monkeypatch.setattr(c3d_module, "CHILD", child)
    with pytest.raises(sf.InputError, match=message):
        read_c3d(TENNIS)
