"""Reference lengths and moment arms of the source models' muscle paths, computed by OpenSim itself on the bone
poses of the native core (authoring; needs the optional ``opensim`` package and the built core):

    python -m shoulder_fmu.authoring.source_paths --repo .

writes ``tests/reference/source_paths.csv.gz`` (one row per source muscle and grid posture) and
``tests/reference/source_postures.csv`` (the grid, with the core's girdle posture of each). ``tests/test_paths.py``
compares the core's elements with it in the default suite, without OpenSim.

Each grid posture (humerothoracic plane of elevation, elevation and axial rotation, elbow flexion; static, upright
thorax) is run through the core at the source's own size: the stature the girdle tables are scaled from, so the
thorax, clavicle and scapula have the source's dimensions; the humerus and forearm, whose lengths come from the
subject, are scaled uniformly about their origins to the core's. Every source body is then placed where the core puts
the segment it belongs to (the ISB frame of ``authoring.geometry`` carried by the core's frame), on joints that free
it, so that the source's paths are evaluated on exactly the core's bones: the comparison isolates the paths from the
rhythm and the joint definitions. Moment arms are -dL/dtheta (central differences, ``STEP`` rad) for rotations of
everything distal to the joint about the humerothoracic rate axes (elevation: the axis about which a growing
elevation turns the humerus, plane: the thorax's vertical, axial: the humerus's long axis, internal positive),
about the core's elbow flexion axis, and about the thorax's ISB axes through SC (clavicle and all distal) and
through AC (scapula and all distal); ``smooth`` says whether differences over a four times wider step agree with
them (else the source's length jumps there); ``pull_arm_*`` are the moment arms of the pull of OpenSim's path (r x u
from its points, the definition of OpenSim's own moment arm solver and of the core), equal to the length-based ones
where OpenSim's path is consistent. ``chord_m`` is the length of the polyline through the points of OpenSim's path
(path points and wrap tangent points): a length below it is not a path's, a sign of OpenSim's wrapping failing
there (seen with two obstacles on one segment). The thoracoscapular model's latissimus moving path points follow its
glenohumeral elevation coordinate, set from the poses in every evaluation.
"""

from __future__ import annotations

import argparse
import gzip
import pathlib
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd

from shoulder_fmu.authoring import geometry as authoring
from shoulder_fmu.authoring.osim import Model

PLANES = (-60.0, -30.0, 0.0, 30.0, 60.0, 90.0, 120.0, 150.0)
ELEVATIONS = tuple(float(e) for e in range(0, 151, 15))
#: centred on the humerothoracic axial rotation of the measured abduction and flexion trials (about -25 deg)
AXIAL_ROTATIONS = (-60.0, -25.0, 10.0)
ELBOW_FLEXIONS = (0.0, 45.0, 90.0, 140.0)
STEP = 1e-4  # rad, central differences of the path length
#: a second step: where the two differences disagree by more than SMOOTH_TOLERANCE the source's length jumps within
#: the step (its wrapping switching), and its moment arm there is not defined
WIDE_STEP, SMOOTH_TOLERANCE = 4e-4, 5e-4
AXES = ("elevation", "plane", "axial", "elbow")
#: rotations of the clavicle and scapula (with everything distal) about SC and about AC, about the thorax axes
GIRDLE_AXES = ("sc_x", "sc_y", "sc_z", "ac_x", "ac_y", "ac_z")

#: source file -> (source body -> the core segment it moves with); muscles of the source whose moment arms are
#: taken: "gh" (GH three axes and the elbow) or "elbow" (the elbow only: the source's proximal bodies are not
#: placed on the core's girdle)
SOURCES = {
    authoring.SETH: (
        {
            "thorax": "thorax",
            "clavicle": "clavicle",
            "scapula": "scapula",
            "humerus": "humerus",
            "ulna": "forearm",
            "radius": "forearm",
        },
        "gh",
    ),
    authoring.ARM26: ({"base": "humerus", "r_humerus": "humerus", "r_ulna_radius_hand": "forearm"}, "elbow"),
    authoring.DAS: ({"humerus_r": "humerus", "ulna_r": "forearm", "radius_r": "forearm"}, "elbow"),
}
DAS_MUSCLES = ("brachiorad_1", "brachiorad_2", "brachiorad_3")
ELBOW_CROSSING_SETH = ("BIC_long", "BIC_brevis", "TRIlong")


def grid() -> pd.DataFrame:
    rows = [
        dict(plane_deg=p, elevation_deg=e, axial_deg=a, elbow_deg=f)
        for f in ELBOW_FLEXIONS
        for p in PLANES
        for e in ELEVATIONS
        for a in AXIAL_ROTATIONS
    ]
    return pd.DataFrame(rows).rename_axis("posture").reset_index()


def core_geometry(postures: pd.DataFrame, stature: float):
    from shoulder_fmu import _native as nat
    from shoulder_fmu.model import Options, ShoulderModel
    from shoulder_fmu.subject import Subject

    model = ShoulderModel(Subject(stature, 80.0, "male"), Options(dynamics=False))
    x = np.zeros((len(postures), nat.NINPUT_DOUBLES))
    names = [r["name"] for r in nat.INPUTS]
    for column, name in (
        ("plane_deg", "shoulder_plane_of_elevation"),
        ("elevation_deg", "shoulder_elevation"),
        ("axial_deg", "shoulder_axial_rotation"),
        ("elbow_deg", "elbow_flexion"),
    ):
        x[:, names.index(name)] = np.radians(postures[column].to_numpy())
    _, status, g = model.run_geometry(x)
    if np.any(status >= nat.DISCARD):
        raise RuntimeError("the core discarded a grid posture")
    return g, model.segments()


def rate_axes(plane: float, elevation: float, T: np.ndarray, H: np.ndarray) -> dict[str, np.ndarray]:
    """Global unit axes of the humerothoracic Y-X-Y rates (R = Ry(plane) Rx(-elevation) Ry(axial), thorax frame)
    and of elbow flexion (humerus z)."""
    c, s = np.cos(plane), np.sin(plane)
    axes = {"elevation": T @ np.array([-c, 0.0, s]), "plane": T[:, 1], "axial": H[:, 1], "elbow": H[:, 2]}
    for joint in ("sc", "ac"):
        for k, name in enumerate("xyz"):
            axes[f"{joint}_{name}"] = T[:, k]
    return axes


def turning(axis: str, rec) -> tuple[np.ndarray, tuple[str, ...]]:
    """The centre of a rotation about ``axis`` and the core segments that turn."""
    if axis == "elbow":
        return rec["elbow"], ("forearm",)
    if axis.startswith("sc_"):
        return rec["sc"], ("clavicle", "scapula", "humerus", "forearm")
    if axis.startswith("ac_"):
        return rec["ac"], ("scapula", "humerus", "forearm")
    return rec["gh"], ("humerus", "forearm")


def pull_arm(points: np.ndarray, segments: list[str], distal: tuple[str, ...], centre, axis) -> float:
    """The moment arm of a path from its points (r x u of its pull on the distal segments, about the axis through
    centre): at each point on the distal side whose neighbour is not, the pull towards that neighbour."""
    moment = np.zeros(3)
    for k, seg in enumerate(segments):
        if seg not in distal:
            continue
        for nb in (k - 1, k + 1):
            if 0 <= nb < len(points) and segments[nb] not in distal:
                u = points[nb] - points[k]
                moment += np.cross(points[k] - centre, u / np.linalg.norm(u))
    return float(moment @ axis)


def _scaled_xml(path: pathlib.Path, scale: dict[str, float]) -> str:
    """The model file with the bodies in ``scale`` scaled uniformly about their origins (path points and wrap
    objects on them)."""
    tree = ET.parse(path)
    root = tree.getroot().find("Model")
    for pp in root.iter():
        if pp.tag.endswith("PathPoint") and pp.findtext("location") is not None:
            body = pp.findtext("socket_parent_frame").strip().split("/")[-1]
            if body in scale:
                loc = np.array(pp.findtext("location").split(), float) * scale[body]
                pp.find("location").text = " ".join(f"{v:.17g}" for v in loc)
    for body in root.find("BodySet/objects"):
        k = scale.get(body.get("name"))
        wraps = body.find("WrapObjectSet/objects")
        if k is None or wraps is None:
            continue
        for w in wraps:
            for tag in ("translation", "radius", "length", "dimensions", "inner_radius", "outer_radius"):
                e = w.find(tag)
                if e is not None:
                    e.text = " ".join(f"{float(v) * k:.17g}" for v in e.text.split())
    return ET.tostring(tree.getroot(), encoding="unicode")


def quiet_opensim():
    """The opensim module, writing no opensim.log (it would land in the working directory, often a data folder)
    and printing only errors."""
    import opensim

    opensim.Logger.removeFileSink()
    opensim.Logger.setLevelString("error")
    return opensim


class PosableModel:
    """A source model whose bodies hang on free joints from ground, placed per posture; its muscles unchanged."""

    def __init__(
        self,
        path: pathlib.Path,
        bodies: list[str],
        muscles: list[str],
        scale: dict[str, float],
        moving_coordinate: tuple[str, str] | None,
        tmp: pathlib.Path,
    ):
        osim = self.osim = quiet_opensim()
        scaled = tmp / f"scaled_{path.name}"
        scaled.write_text(_scaled_xml(path, scale))
        source = osim.Model(str(scaled))
        model = osim.Model()
        model.setName(f"posable_{path.stem}")
        self.joints = {}
        for name in bodies:
            body = source.getBodySet().get(name).clone()
            body.setMass(1.0)  # masses do not enter path lengths; a massless free body is not allowed
            body.setInertia(osim.Inertia(0.01))
            model.addBody(body)
            # coordinates: body-fixed X-Y-Z rotations, then the translation in the parent (ground-fixed) frame
            joint = osim.FreeJoint(
                f"free_{name}", model.getGround(), osim.Vec3(0), osim.Vec3(0), body, osim.Vec3(0), osim.Vec3(0)
            )
            model.addJoint(joint)
            self.joints[name] = joint
        if moving_coordinate:
            # the coordinate the source's moving path points follow, on a massless pin of its own
            joint_name, coordinate = moving_coordinate
            driver = osim.Body("moving_point_driver", 1e-6, osim.Vec3(0), osim.Inertia(1e-9))
            model.addBody(driver)
            pin = osim.PinJoint(
                joint_name, model.getGround(), osim.Vec3(0), osim.Vec3(0), driver, osim.Vec3(0), osim.Vec3(0)
            )
            pin.updCoordinate().setName(coordinate)
            model.addJoint(pin)
        for name in muscles:
            model.addForce(source.getForceSet().get(name).clone())
        model.finalizeConnections()
        self.model, self.muscles, self.moving = model, muscles, moving_coordinate

    def place(self, poses: dict[str, tuple[np.ndarray, np.ndarray]]):
        """Put each body at (R, p) (its frame's orientation and origin in ground) with all coordinates zero."""
        for name, (R, p) in poses.items():
            frame = self.joints[name].upd_frames(0)
            frame.set_translation(self.osim.Vec3(*p))
            frame.set_orientation(self.osim.Vec3(*_body_fixed_xyz(R)))
        self.state = self.model.initSystem()
        self.base = poses

    def current_paths(self, segment: dict[str, str]) -> list[tuple[np.ndarray, list[str]]]:
        """Per muscle, the points of its current path (path points and wrap tangent points, ground) and the core
        segment each is fixed to."""
        out = []
        for m in self.muscles:
            path = self.model.getMuscles().get(m).getGeometryPath().getCurrentPath(self.state)
            points = [path.get(j) for j in range(path.getSize())]
            out.append(
                (
                    np.array([[p.getLocationInGround(self.state).get(k) for k in range(3)] for p in points]),
                    [segment[p.getParentFrame().getName()] for p in points],
                )
            )
        return out

    def lengths(
        self, moved: dict[str, tuple[np.ndarray, np.ndarray]] | None = None, moving_value: float | None = None
    ) -> np.ndarray:
        """Path lengths with some bodies moved to new poses (R, p) from where ``place`` put them."""
        for name, joint in self.joints.items():
            R0, p0 = self.base[name]
            R, p = moved[name] if moved and name in moved else (R0, p0)
            for k, value in enumerate(np.r_[_body_fixed_xyz(R0.T @ R), R0.T @ (p - p0)]):
                joint.get_coordinates(k).setValue(self.state, float(value), False)
        if self.moving:
            self.model.getCoordinateSet().get(self.moving[1]).setValue(self.state, float(moving_value), False)
        self.model.realizePosition(self.state)
        forces = self.model.getMuscles()
        return np.array([forces.get(m).getLength(self.state) for m in self.muscles])


def _body_fixed_xyz(R: np.ndarray) -> np.ndarray:
    """a, b, c of R = Rx(a) Ry(b) Rz(c); at b = +-90 deg (where only a +- c is defined) c = 0."""
    b = np.arcsin(np.clip(R[0, 2], -1.0, 1.0))
    if np.hypot(R[1, 2], R[2, 2]) < 1e-9:
        return np.array([np.arctan2(R[2, 1], R[1, 1]), b, 0.0])
    return np.array([np.arctan2(-R[1, 2], R[2, 2]), b, np.arctan2(-R[0, 1], R[0, 0])])


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    from shoulder_fmu.authoring.osim import axis_rotation

    return axis_rotation(axis, angle)


def glenohumeral_elevation(
    model: Model, scapula: tuple[np.ndarray, np.ndarray], humerus: tuple[np.ndarray, np.ndarray]
) -> float:
    """The thoracoscapular model's shoulder_elv for body orientations: R_FM = Ry(plane) R_-x(elv) R_a3(axial), so
    the child's third axis seen in the parent frame has y component a3_y cos(elv) + a3_z sin(elv); the branch with
    elv above the axis's own tilt (the arm raised from the scapula)."""
    joint = model.joints["GlenoHumeral"]
    a3 = joint.rotations[2].axis / np.linalg.norm(joint.rotations[2].axis)
    RF = scapula[0] @ joint.parent_offset.R
    RM = humerus[0] @ joint.child_offset.R
    c = float((RF.T @ RM @ a3)[1])
    rho, phi = np.hypot(a3[1], a3[2]), np.arctan2(a3[2], a3[1])
    return phi + float(np.arccos(np.clip(c / rho, -1.0, 1.0)))


def compute(repo: pathlib.Path, tmp: pathlib.Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    data = repo / "data"
    params = {
        r["parameter"]: r["value"]
        for r in pd.read_csv(repo / "shoulder_fmu/data/geometry_parameters.csv").to_dict("records")
    }
    stature = float(params["source_stature"])
    postures = grid()
    g, segments = core_geometry(postures, stature)
    from shoulder_fmu import _native as nat

    body_index = {b: nat.BODIES.index(b) for b in ("thorax", "clavicle", "scapula", "humerus", "forearm")}
    models = {k: Model(data / k) for k in SOURCES}
    rest = {
        authoring.SETH: models[authoring.SETH].body_poses({"elbow_flexion": 0.0, "pro_sup": 0.0}),
        authoring.ARM26: models[authoring.ARM26].body_poses({"r_shoulder_elev": 0.0, "r_elbow_flex": 0.0}),
        authoring.DAS: models[authoring.DAS].body_poses({"EL_x": 0.0, "PS_y": 0.0}),
    }
    seth_isb = authoring.seth_frames(models[authoring.SETH], rest[authoring.SETH])
    isb = {
        authoring.SETH: seth_isb,
        authoring.ARM26: seth_isb,  # arm26's arm bodies are the Holzbaur frames
        authoring.DAS: authoring.das_frames(models[authoring.DAS], rest[authoring.DAS]),
    }
    # arm26's bodies as the thoracoscapular bodies of the same frames (base: rigid with the humerus at rest)
    arm26_rest = {"r_humerus": rest[authoring.SETH]["humerus"], "r_ulna_radius_hand": rest[authoring.SETH]["ulna"]}
    arm26_rest["base"] = (
        rest[authoring.SETH]["humerus"] @ rest[authoring.ARM26]["r_humerus"].inverse() @ rest[authoring.ARM26]["base"]
    )
    core_length = {
        "thorax": None,
        "clavicle": None,
        "scapula": None,
        "humerus": float(segments.loc["upper_arm", "length_m"]),
        "forearm": float(segments.loc["forearm", "length_m"]),
    }

    posable, scale = {}, {}
    for source, (bodies, _) in SOURCES.items():
        muscles = list(models[source].muscles) if source != authoring.DAS else list(DAS_MUSCLES)
        scale[source] = {
            b: (core_length[seg] / isb[source].length[seg] if core_length[seg] else 1.0) for b, seg in bodies.items()
        }
        moving = ("GlenoHumeral", "shoulder_elv") if source == authoring.SETH else None
        posable[source] = PosableModel(data / source, list(bodies), muscles, scale[source], moving, tmp)

    rows, extra = [], []
    for i, posture in postures.iterrows():
        rec = g[i]
        T = rec["body_R"][body_index["thorax"]]
        H = rec["body_R"][body_index["humerus"]]
        axes = rate_axes(np.radians(posture.plane_deg), np.radians(posture.elevation_deg), T, H)
        for source, (bodies, group) in SOURCES.items():
            rest_poses = arm26_rest if source == authoring.ARM26 else rest[source]
            poses = {}
            for b, seg in bodies.items():
                k = scale[source][b]
                R_core, p_core = rec["body_R"][body_index[seg]], rec["body_p"][body_index[seg]]
                fr = isb[source]
                Q = R_core @ fr.R[seg].T
                poses[b] = (Q @ rest_poses[b].R, k * Q @ (rest_poses[b].p - fr.origin[seg]) + p_core)
            pm = posable[source]
            pm.place(poses)
            seth = source == authoring.SETH
            moving = (
                (lambda P: glenohumeral_elevation(models[authoring.SETH], P["scapula"], P["humerus"]))
                if seth
                else (lambda P: None)
            )
            base_elv = moving(poses)
            L0 = pm.lengths(None, base_elv)
            current = pm.current_paths(bodies)
            arms, smooth = {}, np.ones(len(pm.muscles), dtype=bool)
            wanted = AXES if group == "gh" else ("elbow",)
            if group == "gh" and posture.elbow_deg == ELBOW_FLEXIONS[0]:
                wanted = AXES + GIRDLE_AXES
            for axis in wanted:
                centre, distal = turning(axis, rec)
                L = {}
                for step in (STEP, -STEP, WIDE_STEP, -WIDE_STEP):
                    D = _rotation(axes[axis], step)
                    moved = {
                        b: (D @ R, centre + D @ (p - centre)) for b, (R, p) in poses.items() if bodies[b] in distal
                    }
                    L[step] = pm.lengths(moved, moving({**poses, **moved}))
                arms[axis] = -(L[STEP] - L[-STEP]) / (2 * STEP)
                wide = -(L[WIDE_STEP] - L[-WIDE_STEP]) / (2 * WIDE_STEP)
                smooth = smooth & (np.abs(arms[axis] - wide) <= SMOOTH_TOLERANCE)
            for j, muscle in enumerate(pm.muscles):
                if seth and muscle not in ELBOW_CROSSING_SETH and posture.elbow_deg != ELBOW_FLEXIONS[0]:
                    continue
                points, segments = current[j]
                row = {
                    "posture": int(posture.posture),
                    "source": source.split("/")[0],
                    "muscle": muscle,
                    "length_m": L0[j],
                    "chord_m": float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1))),
                    "smooth": bool(smooth[j]),
                }
                for axis in AXES + GIRDLE_AXES:
                    row[f"moment_arm_{axis}_m"] = arms[axis][j] if axis in arms else np.nan
                for axis in AXES + GIRDLE_AXES:
                    centre, distal = turning(axis, rec)
                    row[f"pull_arm_{axis}_m"] = (
                        pull_arm(points, segments, distal, centre, axes[axis]) if axis in arms else np.nan
                    )
                rows.append(row)
            if seth:
                extra.append({"posture": int(posture.posture), "source_shoulder_elv_deg": np.degrees(base_elv)})
        if i % 100 == 0:
            print(f"posture {i} of {len(postures)}", flush=True)
    girdle = pd.DataFrame(np.degrees(g["girdle"]), columns=[f"{n}_deg" for n in nat.GIRDLE_ANGLES])
    postures = pd.concat([postures, girdle, pd.DataFrame(extra).drop(columns="posture")], axis=1)
    postures.insert(1, "stature_m", stature)
    return postures, pd.DataFrame(rows)


TABLE_BEGIN, TABLE_END = "<!-- source comparison: begin -->", "<!-- source comparison: end -->"


def comparison_markdown(table: pd.DataFrame) -> str:
    """The per-element figures of ``compare`` as a markdown table."""
    lines = [
        TABLE_BEGIN,
        "",
        "| element | axis | source | postures compared (left out) | RMS (mm) | largest (mm) | same sign (postures "
        "> 1 cm) | met |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in table.itertuples():
        lines.append(
            f"| {r.element} | {r.axis} | {r.source} | {r.postures} ({r.left_out}) | {r.rms_mm:.2f} | "
            f"{r.max_mm:.1f} | {100 * r.same_sign:.0f} % ({r.signed_postures}) | {'yes' if r.met else 'NO'} |"
        )
    return "\n".join(lines + ["", TABLE_END])


def write_comparison(repo: pathlib.Path) -> pd.DataFrame:
    """Compare the core with the reference and put the table into docs/geometry.md (between its markers)."""
    table = compare(repo / "tests/reference", authoring.author(repo / "data")["elements"])
    doc = repo / "docs/geometry.md"
    text = doc.read_text()
    head, rest = text.split(TABLE_BEGIN)
    doc.write_text(head + comparison_markdown(table) + rest.split(TABLE_END)[1])
    return table


def main(argv=None) -> None:
    import tempfile

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repo", type=pathlib.Path, default=pathlib.Path.cwd(), help="repository root (default: .)")
    parser.add_argument(
        "--compare",
        action="store_true",
        help="only compare the core with the written reference and update docs/geometry.md (no OpenSim needed)",
    )
    args = parser.parse_args(argv)
    repo = args.repo.resolve()
    if args.compare:
        table = write_comparison(repo)
        print(f"{int(table.met.sum())} of {len(table)} element axes meet the targets; docs/geometry.md updated")
        return
    out = repo / "tests/reference"
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        postures, paths = compute(repo, pathlib.Path(tmp))
    postures.to_csv(out / "source_postures.csv", index=False, float_format="%.10g")
    with gzip.open(out / "source_paths.csv.gz", "wt", newline="") as f:
        paths.to_csv(f, index=False, float_format="%.8g")
    print(f"wrote {len(postures)} postures and {len(paths)} source muscle rows to {out}")


# ---- the comparison (no OpenSim: the core against the written reference) -----------------------------------

#: A reference moment arm counts for the sign test where its magnitude exceeds this (m).
SIGN_THRESHOLD = 0.01
#: A reference length this far below the chord through OpenSim's own path points is not a path's (m).
CHORD_TOLERANCE = 1e-4
TARGET_RMS, TARGET_SIGN = 0.005, 0.95


def element_references(elements) -> dict[str, dict[str, list[tuple[str, str, float]]]]:
    """Per element, per group of axes ("gh" with SC and AC, "elbow"), the source muscles (source folder, muscle,
    weight) whose weighted moment arms are the element's reference: the joints a strand's first part crosses from
    the thoracoscapular model, the elbow from the part that reaches the forearm."""
    refs = {}
    for e in elements:
        if e.source == "estimate":
            continue
        groups: dict[str, list] = {}
        for st in e.strands:
            parts = st.parts
            first, last = parts[0], parts[-1]
            if first[0] == authoring.SETH and st.bodies[0] != "humerus":
                groups.setdefault("gh", []).append((first[0].split("/")[0], first[1], st.weight))
            if st.bodies[-1] == "forearm" and st.bodies[0] != "forearm":
                groups.setdefault("elbow", []).append((last[0].split("/")[0], last[1], st.weight))
        refs[e.name] = groups
    return refs


def compare(reference: pathlib.Path, elements) -> pd.DataFrame:
    """Per element and axis: the core's moment arms against the sources' on the reference grid (RMS and largest
    difference, the share of postures with the same sign where the source's exceeds SIGN_THRESHOLD, whether the
    targets are met), and how many postures were left out because OpenSim's path is not a path there: its length
    below the chord through its own points, jumping within the difference step, or its length derivative
    disagreeing with the pull of its own points by more than the target."""
    from shoulder_fmu import _native as nat

    postures = pd.read_csv(reference / "source_postures.csv")
    paths = pd.read_csv(reference / "source_paths.csv.gz")
    g, _ = core_geometry(postures, float(postures.stature_m.iloc[0]))
    girdle = np.degrees(g["girdle"])
    expected = postures[[f"{n}_deg" for n in nat.GIRDLE_ANGLES]].to_numpy()
    if np.abs(girdle - expected).max() > 1e-6:
        raise ValueError(
            "the core's girdle postures differ from the reference's: regenerate it "
            "(python -m shoulder_fmu.authoring.source_paths)"
        )
    side = {"sc": 1, "ac": 2, "gh": 3, "elbow": 4}  # the first body (SM_BODY_*) distal to each joint
    ends = {e.name: [nat.BODIES.index(b) for b in e.body] for e in elements}
    rows = []
    for name, groups in element_references(elements).items():
        i = nat.MUSCLES.index(name)
        for group, parts in groups.items():
            tables = [paths[(paths.source == s) & (paths.muscle == m)].set_index("posture") for s, m, _ in parts]
            index = tables[0].index.to_numpy()
            path_ok = np.all(
                [(t.length_m >= t.chord_m - CHORD_TOLERANCE).to_numpy() & t.smooth.to_numpy() for t in tables], axis=0
            )
            axes = ("elbow",) if group == "elbow" else ("elevation", "plane", "axial") + GIRDLE_AXES
            for axis in axes:
                ref = sum(w * t[f"moment_arm_{axis}_m"].to_numpy() for (_, _, w), t in zip(parts, tables))
                pulled = sum(w * t[f"pull_arm_{axis}_m"].to_numpy() for (_, _, w), t in zip(parts, tables))
                # where the source's two moment arms disagree, its path does not define one
                consistent = path_ok & (np.abs(ref - pulled) <= TARGET_RMS)
                keep = np.isfinite(ref) & consistent
                if not keep.any():
                    continue
                pi, r = index[keep], ref[keep]
                rec = g[pi]
                T, H = rec["body_R"][:, 0], rec["body_R"][:, 3]
                plane = np.radians(postures.plane_deg.to_numpy()[pi])
                direction = rate_axes_many(plane, T, H, axis)
                joint = "elbow" if axis == "elbow" else (axis[:2] if axis[:2] in ("sc", "ac") else "gh")
                if (min(ends[name]) >= side[joint]) or (max(ends[name]) < side[joint]):
                    continue  # both ends on one side: the element does not cross this joint
                core = np.einsum("ni,ni->n", rec["moment_arm"][:, i, nat.ARTICULATIONS.index(joint)], direction)
                d = core - r
                big = np.abs(r) > SIGN_THRESHOLD
                sign = float(np.mean(np.sign(core[big]) == np.sign(r[big]))) if big.any() else 1.0
                rms = float(np.sqrt(np.mean(d**2)))
                rows.append(
                    {
                        "element": name,
                        "axis": axis,
                        "postures": int(keep.sum()),
                        "left_out": int(np.sum(np.isfinite(ref) & ~consistent)),
                        "source": " + ".join(f"{s} {m}" for s, m, _ in parts),
                        "rms_mm": 1e3 * rms,
                        "max_mm": 1e3 * float(np.abs(d).max()),
                        "signed_postures": int(big.sum()),
                        "same_sign": sign,
                        "met": rms <= TARGET_RMS and sign >= TARGET_SIGN,
                    }
                )
    return pd.DataFrame(rows)


def rate_axes_many(plane: np.ndarray, T: np.ndarray, H: np.ndarray, axis: str) -> np.ndarray:
    """rate_axes for arrays of postures: (n, 3) global unit axes."""
    if axis == "elevation":
        local = np.stack([-np.cos(plane), np.zeros_like(plane), np.sin(plane)], axis=1)
        return np.einsum("nij,nj->ni", T, local)
    if axis == "plane":
        return T[:, :, 1]
    if axis == "axial":
        return H[:, :, 1]
    if axis == "elbow":
        return H[:, :, 2]
    return T[:, :, "xyz".index(axis[-1])]


if __name__ == "__main__":
    main()
