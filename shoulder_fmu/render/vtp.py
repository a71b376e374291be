"""Reader for ASCII VTK PolyData (.vtp) surfaces, the format of the bone meshes in ``data/bones``.

Only what those files use is supported: one ``Piece`` with ``Points`` and ``Polys`` (connectivity + offsets) as
ASCII ``DataArray``s. Polygons with more than three corners are split into triangle fans.
"""

from __future__ import annotations

import dataclasses
import pathlib
import xml.etree.ElementTree as ET

import numpy as np

from shoulder_fmu.errors import InputError


@dataclasses.dataclass(frozen=True)
class Surface:
    """A triangle mesh: ``vertices`` (n, 3) in the file's units and frame, ``triangles`` (m, 3) vertex indices."""

    vertices: np.ndarray
    triangles: np.ndarray


def _numbers(array: ET.Element, dtype, source: str, what: str) -> np.ndarray:
    fmt = array.get("format", "ascii")
    if fmt != "ascii":
        raise InputError(f'{what} is stored as {fmt!r}: expected format="ascii"', source=source, field=what)
    try:
        values = np.array((array.text or "").split(), dtype=float)
    except ValueError:
        raise InputError("non-numeric value: expected ASCII numbers", source=source, field=what) from None
    if not np.all(np.isfinite(values)):
        raise InputError("NaN or infinite value: expected finite numbers", source=source, field=what)
    if dtype is int:
        if np.any(values != np.round(values)):
            raise InputError("non-integer value: expected integer indices", source=source, field=what)
        return values.astype(np.int64)
    return values


def read_vtp(path: str | pathlib.Path) -> Surface:
    """Read a .vtp surface. Bad or unsupported content raises InputError naming the file and the element."""
    path = pathlib.Path(path)
    source = str(path)
    if not path.is_file():
        raise InputError("bone mesh file not found", source=source)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise InputError(
            f"not well-formed XML ({exc.msg}): expected a VTK PolyData file", source=source, line=exc.position[0]
        ) from None
    if root.tag != "VTKFile" or root.get("type") != "PolyData":
        raise InputError(
            f'root element <{root.tag} type={root.get("type")!r}>: expected <VTKFile type="PolyData">', source=source
        )
    pieces = root.findall("./PolyData/Piece")
    if len(pieces) != 1:
        raise InputError(f"{len(pieces)} Piece elements: expected exactly one", source=source, field="Piece")
    piece = pieces[0]
    points = piece.find("./Points/DataArray")
    connectivity = piece.find("./Polys/DataArray[@Name='connectivity']")
    offsets = piece.find("./Polys/DataArray[@Name='offsets']")
    for element, name in ((points, "Points"), (connectivity, "Polys connectivity"), (offsets, "Polys offsets")):
        if element is None:
            raise InputError(f"no {name} DataArray: expected points and polygons", source=source, field=name)

    n_points = int(piece.get("NumberOfPoints", -1))
    xyz = _numbers(points, float, source, "Points")
    if n_points < 3 or xyz.size != 3 * n_points:
        raise InputError(
            f"{xyz.size} coordinates for NumberOfPoints={n_points}: expected 3 per point", source=source, field="Points"
        )
    vertices = xyz.reshape(-1, 3)

    corners = _numbers(connectivity, int, source, "Polys connectivity")
    ends = _numbers(offsets, int, source, "Polys offsets")
    starts = np.concatenate([[0], ends[:-1]])
    if len(ends) == 0 or np.any(ends - starts < 3) or ends[-1] != len(corners):
        raise InputError(
            "offsets do not split the connectivity into polygons of 3 or more corners",
            source=source,
            field="Polys offsets",
        )
    if corners.min() < 0 or corners.max() >= n_points:
        raise InputError(f"vertex index out of range 0..{n_points - 1}", source=source, field="Polys connectivity")
    if np.all(ends - starts == 3):
        triangles = corners.reshape(-1, 3)
    else:
        triangles = np.concatenate(
            [
                np.column_stack([np.full(e - s - 2, corners[s]), corners[s + 1 : e - 1], corners[s + 2 : e]])
                for s, e in zip(starts, ends)
            ]
        )
    return Surface(vertices=vertices, triangles=triangles.astype(np.uint32))
