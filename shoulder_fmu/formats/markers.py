"""Markers -> joint centres -> task angles, for a reduced upper-body marker set (seed 2.3.1) and for Vicon's
Plug-in Gait upper body (C7, T10, CLAV, STRN, RBAK, SHO, UPA, ELB, FRM, WRA, WRB, FIN).

Markers (aliases in MARKER_NAMES, more through a mapping's ``[markers]`` section; a side's markers may carry an
R/L prefix or suffix; labels prefixed by a subject, ``Derrick:RSHO``, are those of ``select_subject``): sternum
(IJ; Plug-in Gait CLAV), C7 (or T1), optionally xiphoid (PX; Plug-in Gait STRN) and T8 (or T10) for the full
ISB thorax; on the analysed side the acromion (Plug-in Gait SHO), the lateral epicondyle (ELB) and, if there is
one, the medial, the radial and ulnar styloids (WRA, WRB), optionally the 2nd and 5th metacarpal heads or the
Plug-in Gait FIN marker.

- Lab axes: "up" is the lab axis nearest the mean thorax long axis and "forward" the mean horizontal direction the
  thorax faces over the trial (the heading of the trunk about the vertical is then the trunk axial rotation: the
  model is the same for any heading, docs/conventions.md).
- Thorax (Wu et al. 2005): y from mid(PX, T8) to mid(IJ, C7) (without PX and T8: the lab's up), z perpendicular
  to IJ - C7 and y, to the right; x = y x z. With Plug-in Gait's markers T10 stands for T8 (two vertebrae lower:
  the thorax leans back by a few degrees against the ISB one, an approximation stated in the notes).
- GH centre: Reed, Manary & Schneider (1999, SAE 1999-01-0959), as reported for men: from the acromion marker,
  0.42 x the thorax depth |IJ - C7| at -67 deg from the C7 -> IJ direction in the plane of that direction and the
  thorax's long axis (below and slightly in front of the acromion). The seed used Nussbaum & Zhang (2000), whose
  coefficients are not public; Reed's men's values are used for women too (an estimate). Given a Plug-in Gait
  shoulder offset (the measured vertical distance from the SHO marker to the joint centre), the centre is that
  offset plus the marker radius below the marker along the thorax long axis, as Plug-in Gait places it.
- Elbow centre: mid(EL, EM). Without a medial marker (Plug-in Gait), the centre J lies medial of ELB by the
  elbow offset d = (elbow width + marker diameter) / 2 along the flexion axis a, which the model's elbow (a hinge
  without carrying angle) makes perpendicular to the upper arm and the forearm: a.(GH - ELB) = a.(W - ELB) = -d,
  |a| = 1, two planes and the unit sphere, solved in closed form, the lateral root taken (``chord_elbow``). The
  medial epicondyle is then ELB mirrored through J. Defaults: marker diameter 14 mm (Plug-in Gait's standard
  marker), elbow width 70 mm (ESTIMATE: an adult man's humeral epicondylar breadth; measure it).
- Wrist centre: mid(RS, US) = mid(WRA, WRB); humerus and forearm frames as Wu et al. (2005) (humerus from GH,
  EL, EM; forearm from US, RS and the elbow centre); hand frame from the wrist centre and the two metacarpal heads,
  or from FIN with the wrist bar (WRA - WRB) as its lateral direction. The forearm's long axis runs from the wrist
  centre (not the ulnar styloid, as in ISB) to the elbow centre, as the model's forearm does. Then the task angles
  follow from the relative frames (shoulder_fmu.kinematics). RBAK, UPA and FRM (Plug-in Gait's tracking and
  asymmetry markers) are not needed.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd

from shoulder_fmu.errors import InputError
from shoulder_fmu.formats.common import TaskFile, task_from_rows
from shoulder_fmu.kinematics import matrix_to_angles, pronation_from_frames, trunk_angles_from_matrix, wrist_from_frames

#: marker role -> accepted names (case-insensitive), the pyomeca box-handling and Plug-in Gait names included.
#: Plug-in Gait's CLAV is on the jugular notch (IJ) and its STRN on the xiphoid process (PX), not the reverse.
MARKER_NAMES = {
    "IJ": ("IJ", "STER", "CLAV", "SUP", "Sternum", "Suprasternale"),
    "C7": ("C7", "T1"),
    "PX": ("PX", "XIPH", "STRN", "Xiphoid"),
    "T8": ("T8", "T10"),
    "AC": ("AC", "ACRO_tip", "ACRO", "SHO", "Acromion"),
    "EL": ("EL", "EPICl", "ELB", "ELB_lat", "LateralHumeralEpicondyle", "LEPI", "ELBL"),
    "EM": ("EM", "EPICm", "ELB_med", "MedialHumeralEpicondyle", "MEPI", "ELBM"),
    "RS": ("RS", "STYLr", "WRA", "RadialStyloid", "RSTY"),
    "US": ("US", "STYLu", "WRB", "UlnarStyloid", "USTY"),
    "MCP2": ("MCP2", "MH2", "INDEX", "CarpalMetaHead2"),
    "MCP5": ("MCP5", "MH5", "LASTC", "CarpalMetaHead5"),
    "FIN": ("FIN",),
}
SIDED = ("AC", "EL", "EM", "RS", "US", "MCP2", "MCP5", "FIN")
REED_GH_ANGLE_DEG, REED_GH_RATIO = -67.0, 0.42
#: Plug-in Gait measurements (mm) and their defaults; the shoulder offset has none (Reed et al. is used instead).
MEASUREMENTS = {"marker_diameter_mm": 14.0, "elbow_width_mm": 70.0, "shoulder_offset_mm": None}


@dataclasses.dataclass
class Markers:
    """Marker trajectories: ``positions`` (frames, markers, 3) in metres in the lab frame, NaN for gaps;
    ``measurements``: subject measurements the file carries (mm, MEASUREMENTS keys, sided ones as
    ``right_elbow_width_mm``)."""

    names: list[str]
    time: np.ndarray
    positions: np.ndarray
    rate: float
    source: str = "markers"
    notes: list[str] = dataclasses.field(default_factory=list)
    measurements: dict = dataclasses.field(default_factory=dict)

    def find(self, role: str, side: str | None = None, extra: dict | None = None) -> np.ndarray | None:
        """(frames, 3) trajectory of the marker playing ``role`` (``find_name``), None if absent."""
        name = self.find_name(role, side, extra)
        return None if name is None else self.positions[:, self.names.index(name)]

    def find_name(self, role: str, side: str | None = None, extra: dict | None = None) -> str | None:
        """The label of the marker playing ``role``: the names ``extra[role]`` first, then MARKER_NAMES, each
        as given or with the side's R/L prefix or suffix. ``extra[role]``: names, or {"right": names, "left":
        names} written exactly as labelled."""
        lower = {n.lower(): n for n in self.names}
        given = (extra or {}).get(role, ())
        if isinstance(given, dict):  # names of this side exactly as written
            return next((lower[n.lower()] for n in given.get(side or "", ()) if n.lower() in lower), None)
        s = {"right": "r", "left": "l"}.get(side or "", "")
        for base in (*given, *MARKER_NAMES[role]):
            b = base.lower()
            candidates = [f"{s}{b}", f"{s}_{b}", f"{b}{s}", f"{b}_{s}"] if s else []
            # an unsided name serves the side asked for when the other side's name is absent
            other = {"r": "l", "l": "r"}.get(s)
            if not (other and any(c in lower for c in (f"{other}{b}", f"{other}_{b}", f"{b}{other}", f"{b}_{other}"))):
                candidates.append(b)
            hit = next((lower[c] for c in candidates if c in lower), None)
            if hit is not None:
                return hit
        return None


def subject_prefixes(names: list[str]) -> list[str]:
    """The subjects of prefixed labels ('Derrick:RSHO' -> 'Derrick'), in order of appearance."""
    return list(dict.fromkeys(n.split(":", 1)[0] for n in names if ":" in n))


def select_subject(markers: Markers, prefix: str | None = None) -> tuple[Markers, list[str]]:
    """The markers of one subject with the prefix taken off their labels (unprefixed labels kept), and a note.
    ``prefix`` None: the only subject when there is one; several are an error naming them."""
    prefixes = subject_prefixes(markers.names)
    if prefix is None:
        if len(prefixes) > 1:
            raise InputError(
                f"the labels name {len(prefixes)} subjects ({', '.join(prefixes)}): choose one with --subject-prefix",
                source=markers.source,
                field="subject prefix",
            )
        if not prefixes:
            return markers, []
        prefix = prefixes[0]
    chosen = next((p for p in prefixes if p.lower() == prefix.rstrip(":").lower()), None)
    if chosen is None:
        raise InputError(
            f"no marker labels start with {prefix!r}: the subjects are {', '.join(prefixes) or 'none'}",
            source=markers.source,
            field="subject prefix",
        )
    keep = [i for i, n in enumerate(markers.names) if n.split(":", 1)[0] == chosen or ":" not in n]
    names = [markers.names[i].split(":", 1)[1] if ":" in markers.names[i] else markers.names[i] for i in keep]
    chosen_markers = dataclasses.replace(markers, names=names, positions=markers.positions[:, keep])
    others = [p for p in prefixes if p != chosen]
    note = f"markers of subject {chosen!r}" + (f" (also in the file: {', '.join(others)})" if others else "")
    return chosen_markers, [note]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _frames(x_hint: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(n, 3, 3) frames with columns x, y, z: y given, z = x_hint x y, x = y x z."""
    y = _unit(y)
    z = _unit(np.cross(x_hint, y))
    return np.stack([np.cross(y, z), y, z], axis=-1)


def _lab_to_global(ij, c7, y_thorax) -> np.ndarray:
    """Rotation taking lab vectors to the model's global axes (x right, y forward, z up)."""
    mean_up = np.nanmean(y_thorax, axis=0)
    up = np.zeros(3)
    up[int(np.argmax(np.abs(mean_up)))] = np.sign(mean_up[int(np.argmax(np.abs(mean_up)))])
    forward = np.nanmean(ij - c7, axis=0)
    forward -= np.dot(forward, up) * up
    forward /= np.linalg.norm(forward)
    return np.vstack([np.cross(forward, up), forward, up])


def chord_elbow(gh: np.ndarray, lateral: np.ndarray, wrist: np.ndarray, offset_m: float) -> np.ndarray:
    """(n, 3) elbow centres of a right arm from the GH centre, the lateral-epicondyle marker and the wrist centre
    (n, 3 each): the point ``offset_m`` medial of the marker along the flexion axis a with a.(GH - ELB) =
    a.(W - ELB) = -offset, |a| = 1 (module docstring). a = alpha p + beta q + gamma p x q with p = GH - ELB,
    q = W - ELB: alpha and beta from the two planes, gamma from the unit length, its lateral (negative) root."""
    p, q = gh - lateral, wrist - lateral
    pp, qq, pq = (np.sum(u * v, axis=1, keepdims=True) for u, v in ((p, p), (q, q), (p, q)))
    det = pp * qq - pq**2  # |p x q|^2 > 0 unless the marker is on the line from the shoulder to the wrist
    in_plane = -offset_m * ((qq - pq) * p + (pp - pq) * q) / det
    normal = np.cross(p, q)
    left = np.clip(1.0 - np.sum(in_plane**2, axis=1, keepdims=True), 0.0, None)  # 0: markers too close for it
    axis = _unit(in_plane - np.sqrt(left) * normal / np.linalg.norm(normal, axis=1, keepdims=True))
    return lateral - offset_m * axis


def _measurement(key: str, side: str, *sources: dict) -> float | None:
    """A subject measurement (mm): the side's own value, then the value for both sides, from the first source
    that has one, else the default."""
    for source in sources:
        for name in (f"{side}_{key}", key):
            if source.get(name) is not None:
                return float(source[name])
    return MEASUREMENTS[key]


def joint_centres(
    markers: Markers,
    side: str = "right",
    up_axis: str = "+Z",
    marker_names: dict | None = None,
    measurements: dict | None = None,
) -> dict:
    """Segment frames (n, 3, 3), the GH, elbow and wrist centres (n, 3) in the model's global axes and the
    conventions used (``"notes"``) (module docstring). A left arm comes mirrored (x -> -x), as the model analyses
    it: its frames are those of a right arm. ``up_axis`` is the lab's vertical, used only when the xiphoid and T8
    markers are absent; ``marker_names``: more names per role (a mapping's ``[markers]``); ``measurements``:
    Plug-in Gait measurements in mm (MEASUREMENTS keys, or side_key) that override the file's."""
    need = {role: markers.find(role, side if role in SIDED else None, marker_names) for role in MARKER_NAMES}
    without_hand = (marker_names or {}).get("hand") is False
    if without_hand:
        need.update(MCP2=None, MCP5=None, FIN=None)
    missing = [r for r in ("IJ", "C7", "AC", "EL", "RS", "US") if need[r] is None]
    if missing:
        names = "; ".join(f"{r} ({' or '.join(MARKER_NAMES[r][:3])})" for r in missing)
        raise InputError(
            f"missing marker(s) for the {side} arm: {names}; markers found: {', '.join(markers.names)} "
            "(other names: a [markers] section in the --mapping file)",
            source=markers.source,
        )
    labels = {r: markers.find_name(r, side if r in SIDED else None, marker_names) for r in need}
    need, filled = _filled(need, markers.time, labels, markers.source)
    given = [measurements or {}, markers.measurements]
    value = {key: _measurement(key, side, *given) for key in MEASUREMENTS}
    notes = filled
    ij, c7 = need["IJ"], need["C7"]
    if need["PX"] is not None and need["T8"] is not None:
        y_lab = (ij + c7) / 2 - (need["PX"] + need["T8"]) / 2
    else:
        if up_axis not in {f"{s}{a}" for s in "+-" for a in "XYZ"}:
            raise InputError(f"up axis {up_axis!r}: expected one of +X, -X, +Y, -Y, +Z, -Z", field="up_axis")
        y_lab = np.zeros_like(ij)
        y_lab[:, "XYZ".index(up_axis[1])] = 1.0 if up_axis[0] == "+" else -1.0
        notes.append(f"no xiphoid/T8 markers: the thorax is taken as upright along the lab's {up_axis} axis")
    if (markers.find_name("T8", None, marker_names) or "").lower() == "t10":
        notes.append(
            "T10 stands for T8 in the thorax (Plug-in Gait has no T8 marker): its long axis leans back a "
            "few degrees against the ISB one"
        )
    to_global = _lab_to_global(ij, c7, y_lab)
    if side == "left":
        to_global = np.diag([-1.0, 1.0, 1.0]) @ to_global
    g = {k: (None if v is None else v @ to_global.T) for k, v in need.items()}
    thorax = _frames(g["IJ"] - g["C7"], y_lab @ to_global.T)
    if value["shoulder_offset_mm"] is not None:  # Plug-in Gait: the offset plus the marker radius below SHO
        drop = (value["shoulder_offset_mm"] + value["marker_diameter_mm"] / 2) / 1000.0
        gh = g["AC"] - drop * thorax[:, :, 1]
        notes.append(
            f"GH centre {drop * 1000:.0f} mm below the shoulder marker along the thorax (the shoulder "
            "offset plus the marker radius, as Plug-in Gait)"
        )
    else:  # Reed et al. (1999): GH from the acromion in the plane of C7 -> IJ and the thorax long axis
        depth = float(np.nanmean(np.linalg.norm(g["IJ"] - g["C7"], axis=1)))
        forward = _unit(g["IJ"] - g["C7"])
        up = _unit(thorax[:, :, 1] - np.sum(thorax[:, :, 1] * forward, axis=1, keepdims=True) * forward)
        a = np.radians(REED_GH_ANGLE_DEG)
        gh = g["AC"] + REED_GH_RATIO * depth * (np.cos(a) * forward + np.sin(a) * up)
        notes.append("GH centre estimated from the acromion marker (Reed et al. 1999)")
    wrist = (g["RS"] + g["US"]) / 2
    if g["EM"] is None:  # Plug-in Gait: no medial epicondyle marker
        offset = (value["elbow_width_mm"] + value["marker_diameter_mm"]) / 2000.0
        elbow = chord_elbow(gh, g["EL"], wrist, offset)
        g["EM"] = 2 * elbow - g["EL"]
        notes.append(
            f"no medial epicondyle marker: elbow centre {offset * 1000:.0f} mm medial of the lateral one "
            f"(elbow width {value['elbow_width_mm']:g} mm and marker diameter {value['marker_diameter_mm']:g} "
            "mm, defaults 70 and 14 mm) on the axis perpendicular to upper arm and forearm"
        )
    else:
        elbow = (g["EL"] + g["EM"]) / 2
    out = {
        "thorax": thorax,
        "gh": gh,
        "elbow": elbow,
        "wrist": wrist,
        "notes": notes,
        "humerus": _frames(np.cross(gh - elbow, g["EL"] - g["EM"]), gh - elbow),
        "forearm": _frames(np.cross(elbow - wrist, g["RS"] - g["US"]), elbow - wrist),
    }
    if without_hand:
        notes.append(
            "the hand markers are left out (the mapping's [markers] hand = false): wrist flexion and deviation set to 0"
        )
    elif g["MCP2"] is not None and g["MCP5"] is not None:
        knuckles = (g["MCP2"] + g["MCP5"]) / 2
        out["hand"] = _frames(np.cross(wrist - knuckles, g["MCP2"] - g["MCP5"]), wrist - knuckles)
    elif g["FIN"] is not None:  # Plug-in Gait: one hand marker; the wrist bar gives the hand's lateral direction
        out["hand"] = _frames(np.cross(wrist - g["FIN"], g["RS"] - g["US"]), wrist - g["FIN"])
        notes.append("hand from the FIN marker with the wrist bar (WRA - WRB) as its lateral direction")
    else:
        notes.append("no hand markers (MCP2 and MCP5, or FIN): wrist flexion and deviation set to 0")
    return out


def markers_to_task(
    markers: Markers,
    side: str | None = None,
    up_axis: str = "+Z",
    marker_names: dict | None = None,
    measurements: dict | None = None,
) -> TaskFile:
    """Task table (posture only, hand load 0) of one arm from marker trajectories, with the joint centres as the
    table ``joint_centres`` (m, model global axes). Frames with a gap in a needed marker are an error.
    ``marker_names`` and ``measurements``: as ``joint_centres``."""
    side = side or "right"
    c = joint_centres(markers, side, up_axis, marker_names, measurements)
    frames = [c[k] for k in ("thorax", "humerus", "forearm", "hand") if k in c]
    degenerate = np.flatnonzero(~np.all([np.isfinite(f).all(axis=(1, 2)) for f in frames], axis=0))
    if len(degenerate):  # markers that coincide or lie on one line leave a segment without axes
        raise InputError(
            f"{len(degenerate)} frames (first at {markers.time[degenerate[0]]:g} s) where the markers "
            "of a segment coincide or lie on one line: its axes are not defined",
            source=markers.source,
        )
    rows, plane_hint = [], 0.0
    trunk = np.column_stack(trunk_angles_from_matrix(c["thorax"]))
    for i, t in enumerate(markers.time):
        T, H, F = c["thorax"][i], c["humerus"][i], c["forearm"][i]
        flexion, bend, axial = trunk[i]
        plane, elevation, rotation = matrix_to_angles("yxy", T.T @ H, hint=plane_hint)
        plane_hint = plane  # keeps the plane continuous through the hanging-arm singularity
        forearm_in_humerus = H.T @ (c["wrist"][i] - c["elbow"][i])
        elbow = np.arctan2(forearm_in_humerus[0], -forearm_in_humerus[1])
        row = {
            "trunk_flexion_deg": flexion,
            "trunk_lateral_bend_deg": bend,
            "trunk_axial_rotation_deg": axial,
            "shoulder_plane_of_elevation_deg": plane,
            "shoulder_elevation_deg": elevation,
            "shoulder_axial_rotation_deg": rotation,
            "elbow_flexion_deg": elbow,
            "forearm_pronation_deg": pronation_from_frames(H, elbow, F),
        }
        if "hand" in c:
            row["wrist_flexion_deg"], row["wrist_deviation_deg"] = wrist_from_frames(F, c["hand"][i])
        row = {k: np.degrees(v) for k, v in row.items()}
        if side == "left":  # the angles are those of the mirrored body; the task gives the trunk unmirrored
            row["trunk_lateral_bend_deg"] *= -1
            row["trunk_axial_rotation_deg"] *= -1
        rows.append({"time_s": t, **row})
    notes = list(markers.notes) + c["notes"] + ["hand load 0: add it to the task"]
    _check_wrist(rows, c, markers)
    mirror = np.array([-1.0, 1.0, 1.0]) if side == "left" else np.ones(3)
    centres = pd.DataFrame(
        {f"{j}_{a}_m": c[j][:, k] * mirror[k] for j in ("gh", "elbow", "wrist") for k, a in enumerate("xyz")}
    )
    centres.insert(0, "time_s", markers.time)
    return TaskFile(task_from_rows(rows, markers.source, side), None, notes, {"joint_centres": centres})


#: pairs of marker roles a rigid segment keeps at a nearly constant distance; a frame where the distance differs
#: from its median over the trial by more than LENGTH_TOLERANCE is a marker error of the pair (skin motion at the
#: acromion moves the upper arm's by up to ~20 % in overhead motion)
RIGID_PAIRS = (
    ("IJ", "C7"),
    ("PX", "T8"),
    ("IJ", "PX"),
    ("AC", "EL"),
    ("EL", "EM"),
    ("EL", "RS"),
    ("EL", "US"),
    ("RS", "US"),
    ("RS", "FIN"),
    ("US", "FIN"),
    ("MCP2", "MCP5"),
    ("RS", "MCP2"),
    ("US", "MCP5"),
)
LENGTH_TOLERANCE = 0.25
#: the longest gap (missing samples, or samples of a marker error) filled by linear interpolation, s
MAX_FILL_S = 0.1


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of the runs of True in a 1-D mask."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def _filled(need: dict, time: np.ndarray, labels: dict, source: str) -> tuple[dict, list[str]]:
    """The needed trajectories with gaps (NaN) and marker errors (a rigid pair off its length) of at most MAX_FILL_S
    filled by linear interpolation in time, and a note per filled marker; a longer one is an InputError. A marker
    error can hide another (the wrist bar and the hand marker wrong in the same frames): the search is repeated on
    the filled trajectories, three times at most."""
    out = {role: v for role, v in need.items() if v is not None}
    bad = {role: ~np.isfinite(v).all(axis=1) for role, v in out.items()}
    for _ in range(3):
        found = False
        for a, b in RIGID_PAIRS:
            if a in out and b in out:
                apart = _interpolated(out[a], bad[a], time) - _interpolated(out[b], bad[b], time)
                length = np.linalg.norm(apart, axis=1)
                median = float(np.median(length))
                wrong = np.abs(length / median - 1) > LENGTH_TOLERANCE
                new = wrong & ~(bad[a] & bad[b])
                if new.any():
                    bad[a], bad[b], found = bad[a] | wrong, bad[b] | wrong, True
        if not found:
            break
    notes = []
    for role, mask in bad.items():
        if not mask.any():
            continue
        runs = _runs(mask)
        start, stop = max(runs, key=lambda r: time[r[1] - 1] - time[r[0]])
        if time[stop - 1] - time[start] > MAX_FILL_S or mask.all():
            raise InputError(
                f"marker {labels[role]} has a gap or marker error from {time[start]:g} to "
                f"{time[stop - 1]:g} s, longer than {MAX_FILL_S:g} s: fill it before converting",
                source=source,
                field=labels[role],
            )
        out[role] = _interpolated(out[role], mask, time)
        notes.append(
            f"marker {labels[role]}: {int(mask.sum())} frames (gaps or off its segment's length by more "
            f"than {LENGTH_TOLERANCE:.0%}, from {time[runs[0][0]]:g} s) filled by linear interpolation"
        )
    return {role: out.get(role) for role in need}, notes


def _interpolated(trajectory: np.ndarray, bad: np.ndarray, time: np.ndarray) -> np.ndarray:
    """The trajectory with its ``bad`` frames linearly interpolated from the others (held at the ends)."""
    if not bad.any() or bad.all():
        return trajectory
    good = ~bad
    return np.column_stack([np.interp(time, time[good], trajectory[good, k]) for k in range(3)])


def _check_wrist(rows: list[dict], c: dict, markers: Markers) -> None:
    """An InputError naming the frame where the hand markers put the wrist beyond the model's range (a marker
    error, as a rule), and how to leave the hand out, before the task's range check refuses it less helpfully."""
    from shoulder_fmu import _native as nat

    limits = {r["column"]: (np.degrees(r["min"]), np.degrees(r["max"])) for r in nat.INPUTS}
    for column in ("wrist_flexion_deg", "wrist_deviation_deg"):
        lo, hi = limits[column]
        values = np.array([row.get(column, 0.0) for row in rows])
        bad = np.flatnonzero((values < lo) | (values > hi))
        if len(bad):
            r = int(bad[0])
            raise InputError(
                f"the hand markers give a {column.removesuffix('_deg').replace('_', ' ')} of "
                f"{values[r]:.1f} deg at {markers.time[r]:g} s (frame {r}; {len(bad)} frames outside "
                f"[{lo:g}, {hi:g}] deg): a marker error? Fix those frames, or leave the hand out with "
                "hand = false in the [markers] section of a --mapping file",
                source=markers.source,
                field=column,
            )
