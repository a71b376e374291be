"""A small reader of OpenSim 4 model files (.osim) and the forward kinematics of their joints, for authoring.

It reads what the geometry authoring needs from the reference models in ``data/`` (bodies, joints, coordinates,
markers, muscle path points, wrap objects, the point constraint of the AC joint) and computes body poses for
given coordinate values, so the authoring does not depend on OpenSim itself. Joint kinematics as OpenSim defines
them: a CustomJoint's spatial transform is three rotations about its (unit) axes, each axis expressed in the
frame left by the previous rotations, then translations along the axes of the joint's parent frame; the
ScapulothoracicJoint (Seth et al. 2015) is Simbody's ellipsoid mobilizer followed by a pin for winging.
``tests/test_geometry_opensim.py`` checks these kinematics against OpenSim where it is installed.
"""

from __future__ import annotations

import dataclasses
import pathlib
import xml.etree.ElementTree as ET

import numpy as np


def _floats(text: str | None) -> np.ndarray:
    return np.array([float(v) for v in (text or "").split()], dtype=float)


def axis_rotation(axis, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` about the unit vector ``axis`` (Rodrigues)."""
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def body_fixed_xyz(angles) -> np.ndarray:
    """OpenSim's orientation of an offset frame: body-fixed X-Y-Z rotations."""
    a = np.asarray(angles, dtype=float)
    return axis_rotation([1, 0, 0], a[0]) @ axis_rotation([0, 1, 0], a[1]) @ axis_rotation([0, 0, 1], a[2])


@dataclasses.dataclass
class Transform:
    R: np.ndarray
    p: np.ndarray

    @staticmethod
    def identity() -> Transform:
        return Transform(np.eye(3), np.zeros(3))

    def __matmul__(self, other: Transform) -> Transform:
        return Transform(self.R @ other.R, self.R @ other.p + self.p)

    def inverse(self) -> Transform:
        return Transform(self.R.T, -self.R.T @ self.p)

    def apply(self, point) -> np.ndarray:
        return self.R @ np.asarray(point, dtype=float) + self.p


@dataclasses.dataclass
class Function:
    """The functions OpenSim uses in these models: linear (a q + b; also a two-knot spline), constant, either
    times a scale."""

    kind: str
    coefficients: np.ndarray

    def __call__(self, q: float) -> float:
        if self.kind == "linear":
            return float(self.coefficients[0] * q + self.coefficients[1])
        return float(self.coefficients[0])


@dataclasses.dataclass
class TransformAxis:
    coordinate: str | None
    axis: np.ndarray
    function: Function


@dataclasses.dataclass
class Joint:
    name: str
    kind: str
    parent_body: str
    child_body: str
    parent_offset: Transform  # joint frame F in the parent body
    child_offset: Transform  # joint frame M in the child body
    coordinates: list[str]
    rotations: list[TransformAxis]
    translations: list[TransformAxis]
    ellipsoid_radii: np.ndarray | None = None
    winging_origin: np.ndarray | None = None
    winging_direction: float = 0.0


@dataclasses.dataclass
class WrapObject:
    name: str
    body: str
    kind: str  # sphere, cylinder, ellipsoid
    R: np.ndarray
    p: np.ndarray
    size: np.ndarray  # sphere: radius; cylinder: radius, length; ellipsoid: semi-axes
    quadrant: str = "all"  # the side the path keeps to: all, +x, -x, +y, -y, +z, -z (OpenSim's names)


@dataclasses.dataclass
class PathPoint:
    name: str
    body: str
    location: np.ndarray | None  # None for a MovingPathPoint (its location depends on coordinates)
    coordinate: str | None = None  # MovingPathPoint: the coordinate its x, y, z follow
    motion: tuple[Function, Function, Function] | None = None  # MovingPathPoint: x, y, z as functions of it
    # (None for a motion this reader does not support)

    def at(self, q: dict[str, float]) -> np.ndarray:
        """The location in its body for coordinate values q."""
        if self.location is not None:
            return self.location
        if self.motion is None:
            raise ValueError(f"moving path point {self.name}: its motion is not supported")
        return np.array([f(q[self.coordinate]) for f in self.motion])


@dataclasses.dataclass
class PathWrap:
    wrap: str
    range: tuple[int, int]  # first and last path point (1-based) of the segments it may wrap; -1: to the end


@dataclasses.dataclass
class Muscle:
    name: str
    max_isometric_force: float
    points: list[PathPoint]
    wraps: list[PathWrap]


def _function(element) -> Function:
    for child in element:
        tag = child.tag
        if tag == "LinearFunction":
            return Function("linear", _floats(child.findtext("coefficients")))
        if tag == "Constant":
            return Function("constant", _floats(child.findtext("value")))
        if tag == "MultiplierFunction":
            inner = _function(child.find("function"))
            return Function(inner.kind, inner.coefficients * float(child.findtext("scale")))
        if tag == "SimmSpline":
            x, y = _floats(child.findtext("x")), _floats(child.findtext("y"))
            if len(x) != 2:
                raise ValueError(f"splines with more than two knots are not supported ({element.get('name')})")
            slope = (y[1] - y[0]) / (x[1] - x[0])  # two knots: the spline is that straight line
            return Function("linear", np.array([slope, y[0] - slope * x[0]]))
    raise ValueError("transform axis without a function")


def _offset_frames(joint_el) -> dict[str, tuple[str, Transform]]:
    frames = {}
    for f in joint_el.find("frames"):
        parent = f.findtext("socket_parent").strip().split("/")[-1]
        frames[f.get("name")] = (
            parent,
            Transform(body_fixed_xyz(_floats(f.findtext("orientation"))), _floats(f.findtext("translation"))),
        )
    return frames


class Model:
    """Bodies, joints, coordinates, markers, muscles and wrap objects of one .osim file."""

    def __init__(self, path: str | pathlib.Path):
        self.path = pathlib.Path(path)
        root = ET.parse(self.path).getroot().find("Model")
        self.joints: dict[str, Joint] = {}
        self.default_coordinates: dict[str, float] = {}
        self.markers: dict[str, tuple[str, np.ndarray]] = {}
        self.muscles: dict[str, Muscle] = {}
        self.wraps: dict[str, WrapObject] = {}
        self.constraints: dict[str, tuple[str, np.ndarray, str, np.ndarray]] = {}
        self.masses: dict[str, float] = {}  # kg
        for body in root.find("BodySet/objects"):
            self.masses[body.get("name")] = float(body.findtext("mass"))
            for wrap_set in body.iter("WrapObjectSet"):
                for w in wrap_set.find("objects"):
                    kind = {"WrapSphere": "sphere", "WrapCylinder": "cylinder", "WrapEllipsoid": "ellipsoid"}.get(w.tag)
                    if kind is None:
                        continue
                    if kind == "cylinder":
                        size = np.r_[_floats(w.findtext("radius")), _floats(w.findtext("length"))]
                    else:
                        size = _floats(w.findtext("radius" if kind == "sphere" else "dimensions"))
                    self.wraps[w.get("name")] = WrapObject(
                        w.get("name"),
                        body.get("name"),
                        kind,
                        body_fixed_xyz(_floats(w.findtext("xyz_body_rotation"))),
                        _floats(w.findtext("translation")),
                        size,
                        (w.findtext("quadrant") or "all").strip(),
                    )
        for j in root.find("JointSet/objects"):
            frames = _offset_frames(j)
            parent_body, parent_offset = frames[j.findtext("socket_parent_frame").strip()]
            child_body, child_offset = frames[j.findtext("socket_child_frame").strip()]
            coords = []
            for c in j.find("coordinates") if j.find("coordinates") is not None else []:
                coords.append(c.get("name"))
                self.default_coordinates[c.get("name")] = float(c.findtext("default_value"))
            rotations, translations = [], []
            st = j.find("SpatialTransform")
            if st is not None:
                for ta in st:
                    axis = TransformAxis(
                        (ta.findtext("coordinates") or "").strip() or None, _floats(ta.findtext("axis")), _function(ta)
                    )
                    (rotations if ta.get("name").startswith("rotation") else translations).append(axis)
            joint = Joint(
                j.get("name"),
                j.tag,
                parent_body,
                child_body,
                parent_offset,
                child_offset,
                coords,
                rotations,
                translations,
            )
            if j.tag == "ScapulothoracicJoint":
                joint.ellipsoid_radii = _floats(j.findtext("thoracic_ellipsoid_radii_x_y_z"))
                joint.winging_origin = _floats(j.findtext("scapula_winging_axis_origin"))
                joint.winging_direction = float(j.findtext("scapula_winging_axis_direction"))
            elif j.tag not in ("CustomJoint", "WeldJoint"):
                raise ValueError(f"{self.path.name}: joint type {j.tag} is not supported")
            self.joints[joint.name] = joint
        markers = root.find("MarkerSet/objects")
        for mk in markers if markers is not None else []:
            self.markers[mk.get("name")] = (
                mk.findtext("socket_parent_frame").strip().split("/")[-1],
                _floats(mk.findtext("location")),
            )
        for force in root.find("ForceSet/objects"):
            path = force.find("GeometryPath")
            if path is None:
                continue
            points = []
            for pp in path.find("PathPointSet/objects"):
                body = pp.findtext("socket_parent_frame").strip().split("/")[-1]
                if pp.tag == "MovingPathPoint":
                    coordinates = {pp.findtext(f"socket_{a}_coordinate").strip().split("/")[-1] for a in "xyz"}
                    if len(coordinates) != 1:
                        raise ValueError(f"{force.get('name')}: a moving path point follows one coordinate here")
                    try:
                        motion = tuple(_function(pp.find(f"{a}_location")) for a in "xyz")
                    except ValueError:  # e.g. a many-knot spline: the point is read, its motion not
                        motion = None
                    points.append(PathPoint(pp.get("name"), body, None, coordinates.pop(), motion))
                else:
                    points.append(PathPoint(pp.get("name"), body, _floats(pp.findtext("location"))))
            wraps = [
                PathWrap(
                    w.findtext("wrap_object").strip(), tuple(int(v) for v in (w.findtext("range") or "-1 -1").split())
                )
                for w in path.iter("PathWrap")
            ]
            self.muscles[force.get("name")] = Muscle(
                force.get("name"), float(force.findtext("max_isometric_force")), points, wraps
            )
        cset = root.find("ConstraintSet/objects")
        for c in cset if cset is not None else []:
            if c.tag == "PointConstraint":
                self.constraints[c.get("name")] = (
                    c.findtext("socket_body_1").strip().split("/")[-1],
                    _floats(c.findtext("location_body_1")),
                    c.findtext("socket_body_2").strip().split("/")[-1],
                    _floats(c.findtext("location_body_2")),
                )

    def joint_transform(self, joint: Joint, q: dict[str, float]) -> Transform:
        """X_FM: the pose of the joint's child frame M in its parent frame F."""
        if joint.kind == "ScapulothoracicJoint":
            return self._scapulothoracic(joint, q)
        R = np.eye(3)
        for ax in joint.rotations:
            angle = ax.function(q[ax.coordinate] if ax.coordinate else 0.0)
            R = R @ axis_rotation(ax.axis, angle)
        p = np.zeros(3)
        for ax in joint.translations:
            p = p + ax.function(q[ax.coordinate] if ax.coordinate else 0.0) * ax.axis
        return Transform(R, p)

    @staticmethod
    def _scapulothoracic(joint: Joint, q: dict[str, float]) -> Transform:
        """Simbody's ellipsoid mobilizer (frame turned a quarter turn about z so that abduction and elevation are
        positive, radii swapped to match) then a pin about the winging axis; Seth et al. (2015)."""
        abduction, elevation, upward, winging = (q[c] for c in joint.coordinates)
        quarter = axis_rotation([0, 0, 1], np.pi / 2)
        radii = joint.ellipsoid_radii[[1, 0, 2]]
        R_m = body_fixed_xyz([abduction, elevation, upward])
        on_surface = Transform(R_m, radii * R_m[:, 2])
        # the intermediate body sits a quarter turn back from the mobilizer frame M
        intermediate = on_surface @ Transform(quarter.T, np.zeros(3))
        direction = np.array([-np.sin(joint.winging_direction), np.cos(joint.winging_direction), 0.0])
        origin = np.array([joint.winging_origin[0], joint.winging_origin[1], 0.0])
        pin = Transform(np.eye(3), origin)
        wing = Transform(axis_rotation(direction, winging), np.zeros(3))
        return Transform(quarter, np.zeros(3)) @ intermediate @ pin @ wing @ pin.inverse()

    def body_poses(self, q: dict[str, float] | None = None) -> dict[str, Transform]:
        """Pose of every body in ground for coordinate values ``q`` (radians; missing ones take their defaults)."""
        values = dict(self.default_coordinates)
        values.update(q or {})
        poses = {"ground": Transform.identity()}
        pending = list(self.joints.values())
        while pending:
            progressed = False
            for joint in list(pending):
                if joint.parent_body in poses:
                    X_GF = poses[joint.parent_body] @ joint.parent_offset
                    poses[joint.child_body] = X_GF @ self.joint_transform(joint, values) @ joint.child_offset.inverse()
                    pending.remove(joint)
                    progressed = True
            if not progressed:
                raise ValueError(f"{self.path.name}: joints {[j.name for j in pending]} do not connect to ground")
        return poses

    def marker(self, poses: dict[str, Transform], name: str) -> np.ndarray:
        body, location = self.markers[name]
        return poses[body].apply(location)
