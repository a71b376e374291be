"""BVH (Biovision hierarchy) motion: reader and writer.

``HIERARCHY`` lists joints (``ROOT``/``JOINT`` name, ``OFFSET`` x y z, ``CHANNELS`` n ...; ``End Site``) and
``MOTION`` gives ``Frames:``, ``Frame Time:`` and one line of channel values per frame. Each joint has its own
channel order (ZXY, ZYX, YXZ all occur): its rotation is the product of the elementary rotations in the order
listed, in degrees. A joint's global rotation is its parent's times its own.

To a task (docs/adapters.md): the skeleton family is recognised from the joint names (``FAMILIES``; a prefix such
as ``mixamorig:`` is taken off), which names the joints that move the thorax, upper arm, forearm and hand; the
world axes and the rest pose (all channels 0) come from the skeleton's OFFSETs: up from the hips to the thorax
joint, right from the left to the right upper-arm joint, and the rest posture from the rest directions of upper
arm, forearm and hand (T-pose, A-pose or arms down alike), the thorax upright. Each segment's frame is then its
rotation since the rest pose applied to its rest frame, and the task angles follow from the relative frames
(shoulder_fmu.kinematics). A mapping file's ``[bvh]`` joints, axes or rest posture override what is read.
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
import re

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from shoulder_fmu.errors import InputError
from shoulder_fmu.formats.common import TaskFile, parse_number, read_text, task_from_rows
from shoulder_fmu.formats.mapping import AXES, POSTURE_COLUMNS, Mapping, load_mapping, world_axes
from shoulder_fmu.kinematics import (
    humerothoracic_from_vectors,
    matrix_to_angles,
    posture_frames,
    pronation_from_frames,
    trunk_angles_from_matrix,
    wrist_from_frames,
    wrist_from_hand_vector,
)

ROTATIONS = ("Xrotation", "Yrotation", "Zrotation")
POSITIONS = ("Xposition", "Yposition", "Zposition")
MIRROR = np.diag([-1.0, 1.0, 1.0])


@dataclasses.dataclass
class Joint:
    name: str
    parent: int  # index, -1 for the root
    offset: np.ndarray  # (3,) in the file's units
    channels: list[str]
    end_site: np.ndarray | None = None  # (3,) its End Site's offset, if it has one


@dataclasses.dataclass(frozen=True)
class Family:
    """A skeleton family: its name, the joints that identify it, the candidates for the thorax joint (the first
    present is used) and the upper arm, forearm and hand joints of one side ({S}: Right or Left, in the signature
    too)."""

    name: str
    signature: tuple
    thorax: tuple
    arm: tuple


SPINE = tuple(f"Spine{k}" for k in range(9, 0, -1)) + ("Spine",)  # the highest spine joint carries the thorax
#: The skeleton families, tried in order (joint names as their tools write them, a prefix taken off).
FAMILIES = (
    Family("Xsens MVN", ("T8", "{S}UpperArm"), ("T8",), ("{S}UpperArm", "{S}ForeArm", "{S}Hand")),
    Family("Rokoko", ("{S}Thigh", "{S}Shin"), SPINE, ("{S}Arm", "{S}ForeArm", "{S}Hand")),
    Family(
        "CMU / mocap bank (Chest, Collar, Shoulder, Elbow, Wrist)",
        ("{S}Elbow", "{S}Wrist"),
        ("Chest4", "Chest3", "Chest2", "Chest"),
        ("{S}Shoulder", "{S}Elbow", "{S}Wrist"),
    ),
    Family(
        "CMU (LowerBack, Spine, Spine1)",
        ("LowerBack", "{S}ForeArm"),
        ("Spine1", "Spine"),
        ("{S}Arm", "{S}ForeArm", "{S}Hand"),
    ),
    Family("HumanIK / MotionBuilder / Mixamo", ("Spine", "{S}ForeArm"), SPINE, ("{S}Arm", "{S}ForeArm", "{S}Hand")),
    Family("Biovision (UpArm, LowArm)", ("{S}UpArm", "{S}LowArm"), ("Chest",), ("{S}UpArm", "{S}LowArm", "{S}Hand")),
    Family(
        "shoulder-fmu (Chest, Arm, ForeArm)", ("Chest", "{S}ForeArm"), ("Chest",), ("{S}Arm", "{S}ForeArm", "{S}Hand")
    ),
)
ARM_SEGMENTS = ("upper_arm", "forearm", "hand")


@dataclasses.dataclass
class Motion:
    """A BVH skeleton and its motion: ``values`` (frames, channels) in file order."""

    joints: list[Joint]
    frame_time: float
    values: np.ndarray
    source: str = "bvh"

    def global_rotations(self) -> np.ndarray:
        """(frames, joints, 3, 3) rotation of every joint in the BVH world."""
        n = len(self.values)
        out = np.empty((n, len(self.joints), 3, 3))
        column = 0
        for k, joint in enumerate(self.joints):
            local = np.broadcast_to(np.eye(3), (n, 3, 3))
            order = "".join(c[0] for c in joint.channels if c in ROTATIONS)
            picks = [column + i for i, c in enumerate(joint.channels) if c in ROTATIONS]
            if order:
                local = Rotation.from_euler(order, self.values[:, picks], degrees=True).as_matrix()
            out[:, k] = local if joint.parent < 0 else out[:, joint.parent] @ local
            column += len(joint.channels)
        return out


_TOKEN = re.compile(r"\S+")


def read_bvh(path: str | pathlib.Path) -> Motion:
    """Parse a BVH file; errors name the line and what was expected."""
    source = str(path)
    text = read_text(path, "a BVH file")
    tokens = [(m.group(), n) for n, line in enumerate(text.splitlines(), 1) for m in _TOKEN.finditer(line)]
    pos = 0

    def take(expected: str | None = None) -> tuple[str, int]:
        nonlocal pos
        if pos >= len(tokens):
            raise InputError(
                f"the file ends where {expected or 'more'} was expected (truncated?)",
                source=source,
                line=tokens[-1][1] if tokens else 1,
            )
        tok, line = tokens[pos]
        pos += 1
        if expected is not None and tok != expected:
            raise InputError(f"{tok[:30]!r} where {expected!r} was expected", source=source, line=line, field=expected)
        return tok, line

    def number(field: str) -> float:
        tok, line = take()
        return parse_number(tok, source, line, field)

    first, line = take()
    if first != "HIERARCHY":
        raise InputError(
            f"the first word is {first[:30]!r}: expected HIERARCHY (not a BVH file)", source=source, line=line
        )
    joints: list[Joint] = []
    stack: list[int] = []
    tok, line = take()
    if tok != "ROOT":
        raise InputError(f"{tok[:30]!r} where ROOT was expected", source=source, line=line, field="ROOT")
    while True:
        if tok in ("ROOT", "JOINT"):
            name, line = take()
            take("{")
            take("OFFSET")
            offset = np.array([number(f"{name} OFFSET {a}") for a in "xyz"])
            take("CHANNELS")
            count = number(f"{name} CHANNELS")
            if count != int(count) or not 0 <= count <= 6:
                raise InputError(
                    f"{count:g} channels: expected 0 to 6", source=source, line=line, field=f"{name} CHANNELS"
                )
            channels = [take()[0] for _ in range(int(count))]
            bad = [c for c in channels if c not in ROTATIONS + POSITIONS]
            if bad:
                raise InputError(
                    f"unknown channel {bad[0][:20]!r}: expected X/Y/Z rotation or position",
                    source=source,
                    line=line,
                    field=f"{name} CHANNELS",
                )
            if len(set(channels)) != len(channels):
                raise InputError("a channel is listed twice", source=source, line=line, field=f"{name} CHANNELS")
            joints.append(Joint(name, stack[-1] if stack else -1, offset, channels))
            stack.append(len(joints) - 1)
        elif tok == "End":
            take("Site")
            take("{")
            take("OFFSET")
            end = np.array([number(f"End Site OFFSET {a}") for a in "xyz"])
            take("}")
            if stack:
                joints[stack[-1]].end_site = end
        elif tok == "}":
            if not stack:
                raise InputError("'}' without an open joint", source=source, line=line)
            stack.pop()
            if not stack:
                break
        else:
            raise InputError(f"{tok[:30]!r} where JOINT, End Site or '}}' was expected", source=source, line=line)
        tok, line = take()
    take("MOTION")
    take("Frames:")
    frames = number("Frames")
    take("Frame")
    take("Time:")
    frame_time = number("Frame Time")
    if frames != int(frames) or frames < 1 or frame_time <= 0:
        raise InputError(
            f"Frames {frames:g} and Frame Time {frame_time:g}: expected a positive count and interval",
            source=source,
            field="MOTION",
        )
    width = sum(len(j.channels) for j in joints)
    rest = tokens[pos:]
    if len(rest) != int(frames) * width:
        raise InputError(
            f"{len(rest)} motion values for {int(frames)} frames of {width} channels: expected "
            f"{int(frames) * width} (truncated or wrong counts?)",
            source=source,
            line=rest[-1][1] if rest else tokens[-1][1],
            field="MOTION",
        )
    values = np.array([parse_number(t, source, n, "MOTION value") for t, n in rest]).reshape(int(frames), width)
    return Motion(joints, frame_time, values, source)


def _rest_frames(rest: dict) -> dict:
    r = {k: np.radians(v) for k, v in rest.items()}
    return posture_frames(
        (r["trunk_flexion_deg"], r["trunk_lateral_bend_deg"], r["trunk_axial_rotation_deg"]),
        (r["shoulder_plane_of_elevation_deg"], r["shoulder_elevation_deg"], r["shoulder_axial_rotation_deg"]),
        r["elbow_flexion_deg"],
        r["forearm_pronation_deg"],
        (r["wrist_flexion_deg"], r["wrist_deviation_deg"]),
    )


def plain_names(names: list[str]) -> tuple[list[str], str]:
    """Joint names without a namespace ('mixamorig:RightArm' -> 'RightArm') or a prefix all joints share and
    that ends in '_' ('Character1_Hips' -> 'Hips'), and the prefix taken off."""
    bare = [n.rsplit(":", 1)[-1] for n in names]
    spaces = {n.rsplit(":", 1)[0] + ":" for n in names if ":" in n}
    common = os.path.commonprefix(bare) if len(bare) > 1 else ""
    cut = common[: common.rfind("_") + 1]
    return [n[len(cut) :] for n in bare], ", ".join(sorted(spaces)) + cut


def skeleton_family(names: list[str]) -> Family | None:
    """The first family whose signature joints the skeleton has, of one side at least (names without prefix, any
    case)."""
    have = {n.lower() for n in names}
    return next(
        (
            f
            for f in FAMILIES
            if any(all(n.format(S=S).lower() in have for n in f.signature) for S in ("Right", "Left"))
        ),
        None,
    )


def _segment_joints(motion: Motion, mapping: Mapping, side: str) -> tuple[dict[str, int], str]:
    """Joint index per segment (thorax, humerus, forearm, hand) from the mapping's names, else from the skeleton
    family; and a note saying which."""
    plain, prefix = plain_names([j.name for j in motion.joints])
    lower = {n.lower(): k for k, n in enumerate(plain)}
    exact = {j.name: k for k, j in enumerate(motion.joints)}
    family = skeleton_family(plain)
    S = side.capitalize()
    keys = {"thorax": "thorax", "humerus": f"{side}_upper_arm", "forearm": f"{side}_forearm", "hand": f"{side}_hand"}
    found = {}
    for segment, key in keys.items():
        given = mapping.bvh_joints.get(key) or []
        match = next((exact[n] for n in given if n in exact), None)
        if match is None:
            match = next((lower[n.lower()] for n in given if n.lower() in lower), None)
        if match is None and not given and family is not None:
            names = (
                family.thorax
                if segment == "thorax"
                else [family.arm[("humerus", "forearm", "hand").index(segment)].format(S=S)]
            )
            match = next((lower[n.lower()] for n in names if n.lower() in lower), None)
        if match is None:
            wanted = given or (list(family.thorax) if segment == "thorax" else []) if family else given
            who = f"the skeleton looks like {family.name}" if family else "no known skeleton family matches"
            raise InputError(
                f"no joint for the {key.replace('_', ' ')} ({who}; "
                f"{'looked for ' + ', '.join(wanted) + '; ' if wanted else ''}the file has "
                f"{', '.join(j.name for j in motion.joints)}): name it in the [bvh] section of a "
                "--mapping file",
                source=motion.source,
                field=f"bvh.{key}",
            )
        found[segment] = match
    how = (f"skeleton family {family.name}" if family else "the mapping's joints") + (
        f", prefix {prefix!r} taken off" if prefix else ""
    )
    note = f"BVH {how}: " + ", ".join(f"{seg} {motion.joints[k].name}" for seg, k in found.items())
    return found, note


def rest_positions(motion: Motion) -> np.ndarray:
    """(joints, 3) joint positions of the rest pose (every channel 0), in the file's world and units."""
    out = np.zeros((len(motion.joints), 3))
    for k, joint in enumerate(motion.joints):
        out[k] = joint.offset + (out[joint.parent] if joint.parent >= 0 else 0.0)
    return out


def _snap(vector: np.ndarray) -> np.ndarray:
    """The signed coordinate axis nearest a vector."""
    axis = int(np.argmax(np.abs(vector)))
    return np.sign(vector[axis]) * np.eye(3)[axis]


def _file_axes(motion: Motion, joints: dict, side: str) -> tuple[np.ndarray, str]:
    """World axes (rows: right, forward, up) from the rest skeleton: up from the root to the thorax joint, right
    from the other side's upper-arm joint to this side's (snapped to the nearest axes); a note."""
    plain, _ = plain_names([j.name for j in motion.joints])
    lower = {n.lower(): k for k, n in enumerate(plain)}
    rest = rest_positions(motion)
    up = rest[joints["thorax"]] - rest[0]
    this = rest[joints["humerus"]]
    other_name = plain[joints["humerus"]].lower().replace(side, {"right": "left", "left": "right"}[side], 1)
    other = lower.get(other_name)
    if other is None or np.linalg.norm(up) == 0:
        return world_axes(AXES["+Y"], AXES["+Z"]), "world axes +Y up, +Z forward (the skeleton does not tell)"
    lateral = (this - rest[other]) * (1 if side == "right" else -1)
    axes = world_axes(_snap(up), np.cross(_snap(up), _snap(lateral)))
    if axes is None or abs(np.dot(_snap(up), _snap(lateral))) > 0.5:
        return world_axes(AXES["+Y"], AXES["+Z"]), "world axes +Y up, +Z forward (the skeleton does not tell)"
    label = lambda v: f"{'+' if v.sum() > 0 else '-'}{'XYZ'[int(np.argmax(np.abs(v)))]}"
    return axes, f"world axes from the rest skeleton: {label(axes[2])} up, {label(axes[1])} forward"


def _swing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation of least angle taking direction ``a`` to ``b`` (about x when they are opposite)."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    axis = np.cross(a, b)
    if np.linalg.norm(axis) < 1e-12:
        return np.eye(3) if np.dot(a, b) > 0 else Rotation.from_rotvec(np.pi * np.array([1.0, 0.0, 0.0])).as_matrix()
    return Rotation.from_rotvec(axis / np.linalg.norm(axis) * np.arccos(np.clip(np.dot(a, b), -1, 1))).as_matrix()


def rest_frames_from_offsets(motion: Motion, joints: dict, axes: np.ndarray, side: str) -> tuple[dict, str]:
    """Segment frames (model global axes, a left arm mirrored) of the rest pose from the rest directions of upper
    arm (upper-arm joint -> elbow joint), forearm (elbow -> wrist joint) and hand (wrist -> its child joint or End
    Site), and a note. The thorax is upright. With the elbow bent at rest (over 5 deg) the plane of upper arm and
    forearm sets the humerus' twist; with it straight the humerus is the hanging arm's (flexion axis lateral,
    forearm in mid-position) swung without twist onto the rest direction: palms toward the body with the arms
    down, down in a T-pose or an A-pose."""
    rest = rest_positions(motion)
    mirror = MIRROR if side == "left" else np.eye(3)
    to_model = lambda v: mirror @ axes @ v
    upper = to_model(rest[joints["forearm"]] - rest[joints["humerus"]])
    fore = to_model(rest[joints["hand"]] - rest[joints["forearm"]])
    child = next((k for k, j in enumerate(motion.joints) if j.parent == joints["hand"]), None)
    hand = rest[child] - rest[joints["hand"]] if child is not None else motion.joints[joints["hand"]].end_site
    if not (np.linalg.norm(upper) > 0 and np.linalg.norm(fore) > 0):
        raise InputError(
            "the rest pose's upper arm or forearm has no length (joint OFFSETs of 0): the rest posture "
            "cannot be read; give it in [bvh.rest_posture] of a --mapping file",
            source=motion.source,
            field="OFFSET",
        )
    upright = _rest_frames(dict.fromkeys(POSTURE_COLUMNS, 0.0))  # the hanging arm's frames
    thorax = upright["thorax"]
    plane, elevation, axial, elbow = humerothoracic_from_vectors(upper, fore, thorax)
    if elbow <= np.radians(5.0):
        elbow = 0.0
        humerus = _swing(-thorax[:, 1], upper) @ upright["humerus"]
        plane, elevation, axial = matrix_to_angles("yxy", thorax.T @ humerus)
    posture = dict.fromkeys(POSTURE_COLUMNS, 0.0)
    posture.update(
        shoulder_plane_of_elevation_deg=np.degrees(plane),
        shoulder_elevation_deg=np.degrees(elevation),
        shoulder_axial_rotation_deg=np.degrees(axial),
        elbow_flexion_deg=np.degrees(elbow),
    )
    if hand is not None and np.linalg.norm(hand) > 0:
        flexion, deviation = wrist_from_hand_vector(_rest_frames(posture)["forearm"], to_model(hand))
        posture.update(wrist_flexion_deg=np.degrees(flexion), wrist_deviation_deg=np.degrees(deviation))
    note = (
        f"rest pose from the OFFSETs: upper arm at {posture['shoulder_elevation_deg']:.1f} deg elevation in the "
        f"plane {posture['shoulder_plane_of_elevation_deg']:.1f} deg, humeral axial rotation "
        f"{posture['shoulder_axial_rotation_deg']:.1f} deg, elbow {posture['elbow_flexion_deg']:.1f} deg, wrist "
        f"{posture['wrist_flexion_deg']:.1f} deg flexed; forearm pronation taken as 0"
    )
    return _rest_frames(posture), note


def bvh_to_task(motion: Motion, mapping: Mapping | None = None, side: str = "right") -> TaskFile:
    """Task (posture only) of one arm from a BVH motion (module docstring)."""
    mapping = mapping or load_mapping()
    joints, joint_note = _segment_joints(motion, mapping, side)
    if mapping.bvh_axes is not None:
        A, axes_note = mapping.bvh_axes, f"world axes from {mapping.source}"
    else:
        A, axes_note = _file_axes(motion, joints, side)
    if mapping.rest_posture is not None:
        rest, rest_note = _rest_frames(mapping.rest_posture), f"rest posture from {mapping.source}"
    else:
        rest, rest_note = rest_frames_from_offsets(motion, joints, A, side)
    G = motion.global_rotations()
    rows, hint = [], 0.0
    for i in range(len(motion.values)):
        frames = {}
        for segment, k in joints.items():
            since_rest = A @ G[i, k] @ A.T
            if side == "left":  # the model analyses the mirrored left arm as a right arm
                since_rest = MIRROR @ since_rest @ MIRROR
            frames[segment] = since_rest @ rest[segment]
        T, H, F, Hd = (frames[s] for s in ("thorax", "humerus", "forearm", "hand"))
        flexion, bend, axial = trunk_angles_from_matrix(T)
        plane, elevation, rotation = matrix_to_angles("yxy", T.T @ H, hint=hint)
        hint = plane
        forearm_in_humerus = -(H.T @ F)[:, 1]
        elbow = np.arctan2(forearm_in_humerus[0], -forearm_in_humerus[1])
        wrist = wrist_from_frames(F, Hd)
        angles = [flexion, bend, axial, plane, elevation, rotation, elbow, pronation_from_frames(H, elbow, F), *wrist]
        row = dict(zip(POSTURE_COLUMNS, np.degrees(angles), strict=True))  # the model's angles, in input order
        if side == "left":
            row["trunk_lateral_bend_deg"] *= -1
            row["trunk_axial_rotation_deg"] *= -1
        rows.append({"time_s": i * motion.frame_time, **row})
    notes = [joint_note, axes_note, rest_note, "hand load 0: add it to the task"]
    return TaskFile(task_from_rows(rows, motion.source, side), None, notes)


def read_bvh_task(path: str | pathlib.Path, mapping: Mapping | None = None, side: str = "right") -> TaskFile:
    return bvh_to_task(read_bvh(path), mapping, side)


WRITER_AXES = world_axes(AXES["+Y"], AXES["+Z"])  # Y up, Z forward, as most animation tools
#: the skeleton write_bvh_task writes: (name, parent, channel order); a different order per joint on purpose
SKELETON = (("Hips", -1, "ZXY"), ("Chest", 0, "ZXY"), ("Arm", 1, "ZYX"), ("ForeArm", 2, "YXZ"), ("Hand", 3, "ZXY"))


def write_bvh_task(task: pd.DataFrame, path: str | pathlib.Path, subject, mapping: Mapping | None = None) -> None:
    """Write a task as BVH: a hip root, the chest (thorax) and one arm, with segment lengths from the model
    scaled to ``subject`` (cm), in the mapping's world axes, rest pose = the mapping's rest posture."""
    from shoulder_fmu.posture import joint_locations_from_task
    from shoulder_fmu.task import task_side, validate_task

    mapping = mapping or load_mapping()
    task = validate_task(task)
    side = task_side(task) or "right"
    prefix = "Right" if side == "right" else "Left"
    posture = mapping.rest_posture or dict.fromkeys(POSTURE_COLUMNS, 0.0)  # default: arms hanging
    rest_task = pd.DataFrame([{**{c: 0.0 for c in task.columns if c != "side"}, **posture}])
    rest_task["side"] = side
    rest_joints = {k: v[0] * 100 for k, v in joint_locations_from_task(validate_task(rest_task), subject, side).items()}
    joints = joint_locations_from_task(task, subject, side)
    A = mapping.bvh_axes if mapping.bvh_axes is not None else WRITER_AXES
    to_bvh = lambda v: A.T @ v  # model global -> BVH world
    chest = np.array([0.0, 0.0, rest_joints["gh"][2] - 25.0])  # the chest joint 25 cm below the shoulders
    offsets = [
        np.zeros(3),
        np.zeros(3),
        rest_joints["gh"] - chest,
        rest_joints["elbow"] - rest_joints["gh"],
        rest_joints["wrist"] - rest_joints["elbow"],
    ]
    end_site = rest_joints["grip"] - rest_joints["wrist"]
    rest = _rest_frames(posture)
    lines = ["HIERARCHY"]
    depth = 0
    for k, (name, _parent, order) in enumerate(SKELETON):
        full = name if k < 2 else prefix + name
        pad = "  " * depth
        channels = ([f"{a}position" for a in "XYZ"] if k == 0 else []) + [f"{a}rotation" for a in order]
        lines += [
            f"{pad}{'ROOT' if k == 0 else 'JOINT'} {full}",
            f"{pad}{{",
            f"{pad}  OFFSET " + " ".join(f"{v:.6f}" for v in to_bvh(offsets[k])),
            f"{pad}  CHANNELS {len(channels)} " + " ".join(channels),
        ]
        depth += 1
    pad = "  " * depth
    lines += [
        f"{pad}End Site",
        f"{pad}{{",
        f"{pad}  OFFSET " + " ".join(f"{v:.6f}" for v in to_bvh(end_site)),
        f"{pad}}}",
    ]
    lines += ["  " * d + "}" for d in range(depth - 1, -1, -1)]
    dt = float(np.median(np.diff(task.time_s))) if len(task) > 1 else 1.0
    lines += ["MOTION", f"Frames: {len(task)}", f"Frame Time: {dt:.6f}"]
    for i in range(len(task)):
        r = {c: np.radians(task[c][i]) for c in task.columns if c.endswith("_deg")}
        bend, axial = r["trunk_lateral_bend_deg"], r["trunk_axial_rotation_deg"]
        if side == "left":
            bend, axial = -bend, -axial
        f = posture_frames(
            (r["trunk_flexion_deg"], bend, axial),
            (r["shoulder_plane_of_elevation_deg"], r["shoulder_elevation_deg"], r["shoulder_axial_rotation_deg"]),
            r["elbow_flexion_deg"],
            r["forearm_pronation_deg"],
            (r["wrist_flexion_deg"], r["wrist_deviation_deg"]),
        )
        globals_ = [np.eye(3)]
        for segment in ("thorax", "humerus", "forearm", "hand"):
            since_rest = f[segment] @ rest[segment].T
            if side == "left":
                since_rest = MIRROR @ since_rest @ MIRROR
            globals_.append(A.T @ since_rest @ A)
        root = to_bvh(joints["gh"][i] * 100) - globals_[1] @ to_bvh(offsets[2])  # the shoulder where the model has it
        values = list(root)
        for k, (_, parent, order) in enumerate(SKELETON):
            local = globals_[k] if parent < 0 else globals_[parent].T @ globals_[k]
            values += list(Rotation.from_matrix(local).as_euler(order, degrees=True))
        lines.append(" ".join(f"{v:.6f}" for v in values))
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
