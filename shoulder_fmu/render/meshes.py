"""Triangle meshes built per frame, as plain arrays: muscle tubes (all 38 in one mesh), arrows and the
glenohumeral stability cone. Each function returns (vertices (n, 3), normals (n, 3), triangles (m, 3))."""

from __future__ import annotations

import numpy as np

from shoulder_fmu import _native as nat

#: Directions in the glenoid plane of the eight stability-cone edges, deg (0 superior, 90 anterior), and the
#: dislocation force ratio (shear over compression) along each, Lippitt & Matsen 1993 as in SPEC 4.4, from the core
#: (the labels beyond 0/90/180/270 are our reading of the seed's figure 2).
CONE_DIRECTIONS_DEG = np.array([0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0])
CONE_RATIOS = np.array(nat.DISLOCATION_RATIOS)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (np.cross costs tens of microseconds per call on single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _perpendicular(t: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to the unit vector t."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(t[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    n = _cross(t, helper)
    return n / np.sqrt(n @ n)


def tubes(polylines, radius, sides: int = 8):
    """One mesh of tubes along polylines (each (k >= 2, 3)) of ``radius`` (one for all, or one per polyline);
    rings turn with the path (rotation-minimising frames), so bends stay closed. Returns the mesh and, per vertex,
    the index of its polyline (for colouring)."""
    radii = np.broadcast_to(np.asarray(radius, dtype=float), (len(polylines),))
    vertices, normals, triangles, owner = [], [], [], []
    angles = 2 * np.pi * np.arange(sides) / sides
    cos_a, sin_a = np.cos(angles), np.sin(angles)
    count = 0
    for index, points in enumerate(polylines):
        points = np.asarray(points, dtype=float)
        keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-9])
        points = points[keep]
        k = len(points)
        if k < 2:
            continue
        segments = np.diff(points, axis=0)
        segments /= np.linalg.norm(segments, axis=1, keepdims=True)
        tangents = np.vstack([segments[0], segments[:-1] + segments[1:], segments[-1]])
        tangents /= np.maximum(np.linalg.norm(tangents, axis=1, keepdims=True), 1e-12)
        n = _perpendicular(tangents[0])
        ring_normals = np.empty((k, sides, 3))
        for j in range(k):
            t = tangents[j]
            n = n - (n @ t) * t  # carry the previous normal along the path
            n /= np.sqrt(n @ n)
            ring_normals[j] = np.outer(cos_a, n) + np.outer(sin_a, _cross(t, n))
        vertices.append((points[:, None, :] + radii[index] * ring_normals).reshape(-1, 3))
        normals.append(ring_normals.reshape(-1, 3))
        ring = np.arange(sides)
        a = (np.arange(k - 1)[:, None] * sides + ring).ravel()
        b = (np.arange(k - 1)[:, None] * sides + (ring + 1) % sides).ravel()
        quads = np.column_stack([a, b, b + sides, a, b + sides, a + sides]).reshape(-1, 3)
        triangles.append(quads + count)
        owner.append(np.full(k * sides, index))
        count += k * sides
    if not vertices:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3), dtype=np.uint32), np.zeros(0, dtype=int)
    return (
        np.concatenate(vertices),
        np.concatenate(normals),
        np.concatenate(triangles).astype(np.uint32),
        np.concatenate(owner),
    )


def _cone_surface(apex, base_centre, radius, sides):
    """An open cone (apex -> circle), outward normals."""
    axis = base_centre - apex
    length = np.linalg.norm(axis)
    t = axis / length
    n = _perpendicular(t)
    b = np.cross(t, n)
    angles = 2 * np.pi * np.arange(sides) / sides
    radial = np.cos(angles)[:, None] * n + np.sin(angles)[:, None] * b
    rim = base_centre + radius * radial
    slope = np.hypot(length, radius)
    normal = (length * radial - radius * t) / slope
    vertices = np.vstack([np.repeat(apex[None], sides, axis=0), rim])
    normals = np.vstack([normal, normal])
    i = np.arange(sides)
    triangles = np.column_stack([i, sides + (i + 1) % sides, sides + i])
    return vertices, normals, triangles


def arrow(tail, tip, radius: float, sides: int = 12):
    """A solid arrow from tail to tip: a shaft (cylinder) and a head (cone) of 2.5 radii width, 6 radii long."""
    tail, tip = np.asarray(tail, dtype=float), np.asarray(tip, dtype=float)
    length = np.linalg.norm(tip - tail)
    t = (tip - tail) / length
    head_length = min(6 * radius, 0.5 * length)
    neck = tip - head_length * t
    shaft_v, shaft_n, shaft_t, _ = tubes([np.vstack([tail, neck])], radius, sides)
    head_v, head_n, head_t = _cone_surface(tip, neck, 2.5 * radius, sides)
    # the head's base disc closes the arrow
    disc_v = np.vstack([neck, head_v[sides:]])
    disc_n = np.repeat(-t[None], sides + 1, axis=0)
    i = np.arange(sides)
    disc_t = np.column_stack([np.zeros(sides, dtype=int), 1 + i, 1 + (i + 1) % sides])
    vertices = np.vstack([shaft_v, head_v, disc_v])
    normals = np.vstack([shaft_n, head_n, disc_n])
    offset_head, offset_disc = len(shaft_v), len(shaft_v) + len(head_v)
    triangles = np.vstack([shaft_t, head_t + offset_head, disc_t + offset_disc]).astype(np.uint32)
    return vertices, normals, triangles


def cone_edges(glenoid_R: np.ndarray, multiplier: float = 1.0) -> np.ndarray:
    """The eight edges of the stability cone as unit vectors from the glenoid centre towards the humeral head,
    global: the reversed direction of the largest stable force of the humerus on the glenoid in each of the
    eight directions (compression along the normal plus ratio x compression of shear). A force of the humerus on
    the glenoid is stable when its reversal lies inside the cone they span. ``glenoid_R`` columns: normal
    (towards the head), superior, anterior (the core's glenoid_R)."""
    normal, superior, anterior = glenoid_R[:, 0], glenoid_R[:, 1], glenoid_R[:, 2]
    theta = np.radians(CONE_DIRECTIONS_DEG)
    shear = np.cos(theta)[:, None] * superior + np.sin(theta)[:, None] * anterior
    edges = normal - multiplier * CONE_RATIOS[:, None] * shear
    return edges / np.linalg.norm(edges, axis=1, keepdims=True)


def stability_cone(apex, edges: np.ndarray, height: float):
    """The polyhedral cone from ``apex`` along the (8, 3) edge directions, cut at ``height`` along their mean:
    a fill (triangle fan) for translucent drawing. Normals face away from the cone's axis."""
    axis = edges.mean(axis=0)
    axis /= np.linalg.norm(axis)
    rim = apex + edges * (height / (edges @ axis))[:, None]
    k = len(edges)
    vertices = np.vstack([np.repeat(np.asarray(apex, dtype=float)[None], k, axis=0), rim])
    outward = rim - apex - ((rim - apex) @ axis)[:, None] * axis
    outward /= np.linalg.norm(outward, axis=1, keepdims=True)
    normals = np.vstack([outward, outward])
    i = np.arange(k)
    triangles = np.column_stack([i, k + i, k + (i + 1) % k]).astype(np.uint32)
    return vertices, normals, triangles


def cone_rim(apex, edges: np.ndarray, height: float) -> np.ndarray:
    """The closed polyline of the cone's rim and its edges, for drawing its outline as thin tubes."""
    axis = edges.mean(axis=0)
    axis /= np.linalg.norm(axis)
    rim = apex + edges * (height / (edges @ axis))[:, None]
    return [np.vstack([rim, rim[:1]])] + [np.vstack([apex, r]) for r in rim]
