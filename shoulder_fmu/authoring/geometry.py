"""Authoring of the geometry module's parameters from the reference data (``data/``): one command,

    make geometry      # = python -m shoulder_fmu.authoring.geometry --repo . (the next import of the package
                       #   rebuilds the core with the new tables)

writes ``shoulder_fmu/core/src/geometry_tables.c`` (the constant tables the native core reads), the provenance
tables ``shoulder_fmu/data/geometry_muscles.csv``, ``geometry_parameters.csv`` and ``rhythm_fit.csv``, and
``docs/geometry_provenance.md`` with the figure ``docs/rhythm_fit.png``. How every number is obtained is described in ``docs/geometry.md``.

Every position is stored in an ISB segment frame (Wu et al. 2005) built from the source model's own landmarks,
as a fraction of that segment's reference length (the seed's convention, 2.2.3), so it scales with the subject.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import pathlib

import numpy as np

from shoulder_fmu import _native as nat
from shoulder_fmu.authoring.osim import Model, Transform
from shoulder_fmu.kinematics import axis_rotation

SETH = "seth2019/ThoracoscapularShoulderModel.osim"
SUBJECT = "rmr_ik/TSM_subject_noWeight.osim"
DAS = "dsem_das4/das4_v4.osim"
ARM26 = "arm26/arm26.osim"
SOURCE_CITATION = {
    SETH: "Seth, Dong, Matias & Delp 2019 (opensim-core ThoracoscapularShoulderModel.osim, Apache-2.0)",
    SUBJECT: "Belli et al. 2023 (rmr-solver TSM_subject_noWeight.osim, CC BY 4.0)",
    DAS: "Blana et al. 2008 / Klein Breteler et al. 1999 (arm-model das4_v4.osim, MIT)",
    ARM26: "Holzbaur, Murray & Delp 2005 (opensim-models arm26.osim, CC BY 3.0)",
}
BODIES = ("thorax", "clavicle", "scapula", "humerus", "forearm")  # the order of SM_BODY_* in sm_internal.h
#: de Leva (1996) upper trunk length (suprasternale = IJ to xiphoid = PX) over stature, males: 170.7 mm / 1741 mm
#: (data/segment_params/data/zats-tables/zats-mean-male-comgyr.csv row 3, column 1). It turns the source model's
#: IJ-PX distance into the stature its girdle is scaled from (ESTIMATE: one girdle proportion for both sexes;
#: de Leva's female ratio, 142.5/1735, reflects the sternum's length more than the girdle's breadth).
UPPER_TRUNK_STATURE_RATIO = 170.7 / 1741.0
#: The sources' maximum isometric forces are read as PCSA x 88 N/cm^2 (ESTIMATE: none of the model files states
#: its specific tension; with this value the capacity u_i at the default specific tension equals the source's
#: own maximum isometric force).
SOURCE_SPECIFIC_TENSION = 88e4  # N/m^2
#: The girdle angles of the rhythm (the order of SM_GIRDLE_*). The thoracoscapular model's clavicle has two
#: degrees of freedom: its ISB axial rotation is zero in all measured frames, and so in the rhythm.
RHYTHM_ANGLES = (
    "clavicle_protraction",
    "clavicle_elevation",
    "scapula_protraction",
    "scapula_lateral_rotation",
    "scapula_tilt",
)
RHYTHM_REGRESSORS = ("1", "e", "e*sin(p)", "e^2*sin(p)")
FIT_TRIALS = ("ABD01", "ABD02", "FLX01", "FLX02", "SHRUG01", "SHRUG02")
CHECK_TRIALS = ("ABD03", "FLX03", "SHRUG03")


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


# ---- ISB frames (Wu et al. 2005) from landmarks, columns x, y, z ------------------------------------------------


def thorax_frame(ij, c7, px, t8) -> np.ndarray:
    y = unit((ij + c7) / 2 - (px + t8) / 2)
    z = unit(np.cross(c7 - ij, (px + t8) / 2 - ij))  # normal of the plane IJ, C7, mid(PX, T8), to the right
    return np.column_stack([np.cross(y, z), y, z])


def clavicle_frame(sc, ac, thorax_y) -> np.ndarray:
    z = unit(ac - sc)
    x = unit(np.cross(thorax_y, z))
    return np.column_stack([x, np.cross(z, x), z])


def scapula_frame(aa, ts, ai) -> np.ndarray:
    z = unit(aa - ts)
    x = unit(np.cross(ts - ai, aa - ai))  # normal of the scapular plane, forward
    return np.column_stack([x, np.cross(z, x), z])


def humerus_frame(gh, elbow, el, em) -> np.ndarray:
    """ISB option 1, with the long axis through the elbow joint centre of the source model (not the epicondyles'
    midpoint), so that the elbow sits on the axis at one humerus length, as in the core's kinematics."""
    y = unit(gh - elbow)
    x = unit(np.cross(y, el - em))
    return np.column_stack([x, y, np.cross(x, y)])


def forearm_frame(H, elbow, wrist) -> np.ndarray:
    """The forearm frame of a source model with the elbow straight, as the core's at elbow flexion 0 and
    mid-pronation: the humerus frame turned 90 deg about its long axis, after a turn about the humerus's anterior
    axis that lays the source's wrist-to-elbow line in the flexion plane. The core has no carrying angle: this
    removes the sources' (10-15 deg; without it points near the wrist would land centimetres off the forearm) and
    keeps the source's elbow flexion angle, so that the core's straight elbow is the source's."""
    v = H.T @ (np.asarray(elbow, float) - np.asarray(wrist, float))
    return H @ axis_rotation(0, np.arctan2(v[2], v[1])) @ axis_rotation(1, np.pi / 2)


def yxz_angles(R) -> np.ndarray:
    """a, b, c of R = Ry(a) Rx(b) Rz(c) (the ISB sequence for clavicle and scapula relative to the thorax)."""
    b = np.arcsin(np.clip(-R[1, 2], -1.0, 1.0))
    return np.array([np.arctan2(R[0, 2], R[2, 2]), b, np.arctan2(R[1, 0], R[1, 1])])


def yxz_matrix(a, b, c) -> np.ndarray:
    return axis_rotation(1, a) @ axis_rotation(0, b) @ axis_rotation(2, c)


def girdle_angles(clavicle_rel, scapula_rel) -> np.ndarray:
    """The rhythm angles (rad) from thorax-relative clavicle and scapula frames: protraction = the first Y-X-Z
    angle (lateral end forward), elevation and lateral (upward) rotation = minus the second (lateral end up),
    scapula tilt = the third (posterior tilt positive)."""
    c, s = yxz_angles(clavicle_rel), yxz_angles(scapula_rel)
    if abs(c[2]) > 1e-9:
        raise ValueError(f"clavicle axial rotation {np.degrees(c[2]):.3g} deg: the rhythm assumes none")
    return np.array([c[0], -c[1], s[0], -s[1], s[2]])


def girdle_matrices(angles) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(angles, dtype=float)
    return yxz_matrix(a[0], -a[1], 0.0), yxz_matrix(a[2], -a[3], a[4])


def humerothoracic_plane_elevation(R, previous_plane: float) -> tuple[float, float]:
    """Plane of elevation and elevation (ISB Y-X-Y) of a thorax-relative humerus frame; at elevation 0 the plane
    is the previous one (docs/conventions.md)."""
    elevation = float(np.arccos(np.clip(R[1, 1], -1.0, 1.0)))
    sb = np.hypot(R[0, 1], R[2, 1])
    plane = float(np.arctan2(-R[0, 1], -R[2, 1])) if sb > 1e-9 else previous_plane
    return plane, elevation


def rhythm_regressors(plane, elevation) -> np.ndarray:
    """De Groot & Brand (2001): linear in elevation e, plane p and e*p. The plane enters through e*sin(p), the
    forward component of the humerus direction to first order: continuous at e = 0 where p is undefined and
    periodic across the +-180 deg wrap."""
    p, e = np.asarray(plane, dtype=float), np.asarray(elevation, dtype=float)
    return np.stack([np.ones_like(e), e, e * np.sin(p), e * e * np.sin(p)], axis=-1)


# ---- the landmark sets of each source model ----------------------------------------------------------------


@dataclasses.dataclass
class SourceFrames:
    """ISB frames (global pose of the source model) with their origins and reference lengths."""

    R: dict[str, np.ndarray]
    origin: dict[str, np.ndarray]
    length: dict[str, float]
    landmark: dict[str, tuple[str, np.ndarray]] = dataclasses.field(default_factory=dict)  # name -> body, global

    def local(self, body: str, point) -> np.ndarray:
        """A global point in ``body``'s ISB frame as a fraction of the body's reference length."""
        return self.R[body].T @ (np.asarray(point, dtype=float) - self.origin[body]) / self.length[body]


def seth_frames(model: Model, poses: dict[str, Transform]) -> SourceFrames:
    """ISB frames of the thoracoscapular model (and of the subject model the measured kinematics use).

    Landmarks: the model's markers ij, c7, px, t8 (thorax), sc (clavicle), aa, ts, ai (scapula), EpL, EpM
    (humerus); AC is the model's AC point constraint (clavicle side), GH the humerus origin (the glenohumeral
    joint centre), the elbow and wrist centres the elbow and radius-hand joint locations. Reference lengths:
    thorax mid(IJ, C7) to mid(PX, T8), clavicle SC-AC, scapula TS-AA, humerus GH-elbow, forearm elbow-wrist.
    The forearm frame is the core's at elbow flexion 0 and mid-pronation (forearm_frame)."""
    mk = lambda name: model.marker(poses, name)  # noqa: E731
    ij, c7, px, t8 = mk("ij"), mk("c7"), mk("px"), mk("t8")
    clav_body, ac_local, _, _ = model.constraints["AC"]
    ac = poses[clav_body].apply(ac_local)
    sc = mk("sc")
    aa, ts, ai = mk("aa"), mk("ts"), mk("ai")
    gh = poses["humerus"].p
    elbow = (poses["humerus"] @ model.joints["elbow"].parent_offset).p
    wrist = poses["hand"].p
    T = thorax_frame(ij, c7, px, t8)
    H = humerus_frame(gh, elbow, mk("EpL"), mk("EpM"))
    _, _, scap_body, ac_scapula_local = model.constraints["AC"]
    landmark = {
        "ij": ("thorax", ij),
        "px": ("thorax", px),
        "sc": ("thorax", sc),
        "ac_clavicle": ("clavicle", ac),
        "ac_scapula": ("scapula", poses[scap_body].apply(ac_scapula_local)),
        "aa": ("scapula", aa),
        "ts": ("scapula", ts),
        "ai": ("scapula", ai),
        "gh": ("scapula", gh),
        "elbow": ("humerus", elbow),
        "wrist": ("forearm", wrist),
    }
    if "Glenoid_Center" in model.markers:
        landmark["glenoid_centre"] = ("scapula", mk("Glenoid_Center"))
    return SourceFrames(
        R={
            "thorax": T,
            "clavicle": clavicle_frame(sc, ac, T[:, 1]),
            "scapula": scapula_frame(aa, ts, ai),
            "humerus": H,
            "forearm": forearm_frame(H, elbow, wrist),
        },
        origin={"thorax": ij, "clavicle": sc, "scapula": aa, "humerus": gh, "forearm": elbow},
        length={
            "thorax": float(np.linalg.norm((ij + c7) / 2 - (px + t8) / 2)),
            "clavicle": float(np.linalg.norm(ac - sc)),
            "scapula": float(np.linalg.norm(aa - ts)),
            "humerus": float(np.linalg.norm(gh - elbow)),
            "forearm": float(np.linalg.norm(wrist - elbow)),
        },
        landmark=landmark,
    )


def das_frames(model: Model, poses: dict[str, Transform]) -> SourceFrames:
    """Humerus and forearm frames of the DSEM model (markers GH, EL, EM; elbow = the hu joint location, wrist =
    the radiocarpal joint location), defined as for the thoracoscapular model."""
    mk = lambda name: model.marker(poses, name)  # noqa: E731
    gh = mk("GH")
    elbow = (poses["humerus_r"] @ model.joints["hu"].parent_offset).p
    wrist = (poses["radius_r"] @ model.joints["radiocarpal"].parent_offset).p
    H = humerus_frame(gh, elbow, mk("EL"), mk("EM"))
    return SourceFrames(
        R={"humerus": H, "forearm": forearm_frame(H, elbow, wrist)},
        origin={"humerus": gh, "forearm": elbow},
        length={"humerus": float(np.linalg.norm(gh - elbow)), "forearm": float(np.linalg.norm(wrist - elbow))},
    )


# ---- muscles -------------------------------------------------------------------------------------------------

# The elements in SPEC 4.2 order. An element is one or more strands: a merge of several source elements keeps each
# source path as a strand, the element's tension shared in proportion to their maximum forces, so that its moment
# arms are the merge's. A strand is one source path (None: all its points), or a composite of two sources' parts,
# each given as the slice of its path points taken (reasons in COMPOSITES).
ELEMENTS = [
    ("biceps_1", [[(SETH, "BIC_long", slice(0, 2)), (ARM26, "BIClong", slice(3, None))]]),
    ("biceps_2", [[(SETH, "BIC_brevis", slice(0, 1)), (ARM26, "BICshort", slice(2, None))]]),
    ("brachialis", [[(ARM26, "BRA", None)]]),
    ("brachioradialis", [[(DAS, f"brachiorad_{k}", None)] for k in (1, 2, 3)]),
    ("triceps_1", [[(SETH, "TRIlong", slice(1, 2)), (ARM26, "TRIlong", slice(3, None), ("TRI",))]]),
    ("triceps_2", [[(ARM26, "TRIlat", None)]]),
    ("triceps_3", [[(ARM26, "TRImed", None)]]),
    *(
        (name, [[(SETH, source, None)] for source in sources])
        for name, sources in (
            ("teres_major", ["TeresMajor"]),
            ("subscapularis_1", ["Subscapularis_S"]),
            ("subscapularis_2", ["Subscapularis_M"]),
            ("subscapularis_3", ["Subscapularis_I"]),
            ("teres_minor", ["TeresMinor"]),
            ("infraspinatus_1", ["Infraspinatus_S"]),
            ("infraspinatus_2", ["Infraspinatus_I"]),
            ("supraspinatus", ["Supraspinatus_A", "Supraspinatus_P"]),
            ("middle_deltoid", ["DeltoideusScapula_M"]),
            ("anterior_deltoid", ["DeltoideusClavicle_A"]),
            ("posterior_deltoid", ["DeltoideusScapula_P"]),
            ("coracobrachialis", ["Coracobrachialis"]),
            ("upper_latissimus_dorsi", ["LatissimusDorsi_S"]),
            ("lower_latissimus_dorsi", ["LatissimusDorsi_M", "LatissimusDorsi_I"]),
            ("pectoralis_major_1", ["PectoralisMajorClavicle_S"]),
            ("pectoralis_major_2", ["PectoralisMajorThorax_M", "PectoralisMajorThorax_I"]),
            ("trapezius_1", ["TrapeziusClavicle_S"]),
            ("trapezius_2", ["TrapeziusScapula_S"]),
            ("trapezius_3", ["TrapeziusScapula_M"]),
            ("trapezius_4", ["TrapeziusScapula_I"]),
            ("pectoralis_minor", ["PectoralisMinor"]),
            ("levator_scapulae", ["LevatorScapulae"]),
            ("rhomboid_minor", ["Rhomboideus_S"]),
            ("rhomboid_major", ["Rhomboideus_I"]),
            ("upper_serratus_anterior", ["SerratusAnterior_S"]),
            ("middle_serratus_anterior", ["SerratusAnterior_M"]),
            ("lower_serratus_anterior", ["SerratusAnterior_I"]),
        )
    ),
]
#: Why a strand joins two sources. The thoracoscapular model holds the elbow straight (its elbow muscles run
#: straight to the forearm, its triceps long head to a point distal to the elbow axis); arm26 (Holzbaur et al.
#: 2005) routes them along the humerus and over the elbow, but its scapula is fixed in its base, not on a girdle.
#: So the proximal part (which gives the glenohumeral moment arms) is the thoracoscapular model's, the part along
#: the humerus and over the elbow (which gives the elbow moment arm) is arm26's; the maximum force is the first's.
COMPOSITES = {
    "biceps_1": "origin (supraglenoid tubercle) over the humeral head to the bicipital groove from the "
    "thoracoscapular model; down the humerus and to the radial tuberosity from arm26",
    "biceps_2": "origin (coracoid) from the thoracoscapular model; along the humerus and to the radial tuberosity "
    "from arm26 (the source's straight coracoid-to-radius line passes through the flexed arm)",
    "triceps_1": "origin (infraglenoid tubercle) from the thoracoscapular model, straight down the arm as there; from "
    "arm26's last point on the posterior humerus above the elbow over the elbow cylinder to the olecranon "
    "(without arm26's wraps over the humeral head and glenoid, which belong to its own proximal path)",
}
#: arm26's elbow cylinder TRI has no side (OpenSim's quadrant 'all'): the path takes the shorter way, which near
#: full extension puts the brachialis behind the elbow (an extensor). Anatomy fixes the side: the flexor passes in
#: front of the elbow axis, the triceps behind (humerus ISB x is anterior).
ELBOW_SIDE = {
    "brachialis": np.array([1.0, 0.0, 0.0]),
    "triceps_1": np.array([-1.0, 0.0, 0.0]),
    "triceps_2": np.array([-1.0, 0.0, 0.0]),
    "triceps_3": np.array([-1.0, 0.0, 0.0]),
}

# The four muscles no source has, placed from anatomical landmarks (ESTIMATES, reasoning in docs/geometry.md):
# name -> (origin body, description, insertion body, description, PCSA cm^2). The model has no head or neck
# segment: the hyoid bone and the mastoid process are taken as fixed to the thorax.
ESTIMATED_MUSCLES = {
    "sternohyoid": (
        "clavicle",
        "posterior surface of the medial end: 10 % along SC-AC, 1 cm behind its axis",
        "thorax",
        "hyoid body: 6 cm above, 2 cm in front of and 1 cm right of IJ",
        1.0,
    ),
    "omohyoid": (
        "scapula",
        "superior border at the suprascapular notch: midway between the coracoid (pectoralis "
        "minor insertion) and the superior angle",
        "thorax",
        "hyoid body, lateral to the sternohyoid: 6 cm above, 2 cm in front of and 1.5 cm right of IJ",
        0.6,
    ),
    "subclavius": (
        "thorax",
        "first costochondral junction: 2 cm below, 1 cm in front of and 3 cm right of IJ",
        "clavicle",
        "subclavian groove: 50 % along SC-AC, 1 cm below its axis",
        1.5,
    ),
    "sternocleidomastoid": (
        "clavicle",
        "clavicular head: 20 % along SC-AC, 0.5 cm above its axis",
        "thorax",
        "mastoid process: 15 cm above, 6 cm behind and 5 cm right of IJ",
        2.0,
    ),
}

SOURCE_BODY = {  # source body -> our segment (forearm points are taken at elbow flexion 0 and pronation 0)
    "thorax": "thorax",
    "clavicle": "clavicle",
    "scapula": "scapula",
    "humerus": "humerus",
    "ulna": "forearm",
    "radius": "forearm",
    "humerus_r": "humerus",
    "ulna_r": "forearm",
    "radius_r": "forearm",
}
ARM26_AS_SETH = {"r_humerus": "humerus", "r_ulna_radius_hand": "ulna"}  # the same Holzbaur (2005) body frames
OBSTACLE_KINDS = ("sphere", "cylinder", "ellipsoid")  # SM_OBSTACLE_* - 1
QUADRANT = {"+x": (0, 1.0), "-x": (0, -1.0), "+y": (1, 1.0), "-y": (1, -1.0), "+z": (2, 1.0), "-z": (2, -1.0)}
#: The source's coordinate the thoracoscapular model's moving path points follow (the latissimus's, over the
#: chest wall): its glenohumeral elevation.
MOVING_COORDINATE = ("GlenoHumeral", "shoulder_elv")


@dataclasses.dataclass
class Obstacle:
    name: str  # "source file:wrap object"
    kind: str
    body: str
    centre: np.ndarray  # fractions, ISB body frame
    axes: np.ndarray  # rows: the obstacle's axes in the ISB body frame
    size: np.ndarray  # fractions: sphere (r, 0, 0); cylinder (r, half length, 0); ellipsoid semi-axes
    quadrant: str


@dataclasses.dataclass
class Strand:
    weight: float
    max_force: float
    bodies: list[str]
    points: list[np.ndarray]  # fractions of the segment reference lengths, ISB segment frames
    slopes: list[np.ndarray]  # fractions per rad of the moving angle
    wraps: list[tuple[int, int, int, np.ndarray]]  # in path order: obstacle, first and last segment, side
    rest: list[np.ndarray]  # global points of the thoracoscapular model at rest (metres)
    description: str
    parts: list[tuple] = dataclasses.field(default_factory=list)  # the ELEMENTS parts it was built from


@dataclasses.dataclass
class Element:
    name: str
    source: str
    strands: list[Strand]
    body: tuple[str, str]
    max_force: float  # N, the sum over the strands
    note: str


def _source_pose(models, poses, source: str, body: str) -> tuple[str, Transform, str]:
    """The pose at rest of a source body in the frames' model, its segment, and the frames' source."""
    if source == ARM26:
        seth_body = ARM26_AS_SETH[body]
        return SOURCE_BODY[seth_body], poses[SETH][seth_body], SETH
    return SOURCE_BODY[body], poses[source][body], source


def _obstacle(models, poses, frames, source: str, name: str) -> Obstacle:
    w = models[source].wraps[name]
    segment, pose, fsource = _source_pose(models, poses, source, w.body)
    fr = frames[fsource]
    W = pose @ Transform(w.R, w.p)
    L = fr.length[segment]
    if w.kind == "sphere":
        size = np.array([w.size[0], 0.0, 0.0])
    elif w.kind == "cylinder":
        size = np.array([w.size[0], 0.5 * w.size[1], 0.0])
    else:
        size = np.asarray(w.size, float)
    return Obstacle(
        f"{source.split('/')[0]}:{name}",
        w.kind,
        segment,
        fr.local(segment, W.p),
        (fr.R[segment].T @ W.R).T,
        size / L,
        w.quadrant,
    )


def _global(frames, segment: str, fraction) -> np.ndarray:
    """A point given as a fraction in a segment frame, in the thoracoscapular model at rest."""
    fr = frames[SETH]
    return fr.R[segment] @ (np.asarray(fraction) * fr.length[segment]) + fr.origin[segment]


def _closest_approach(a, b, o: Obstacle, frames) -> tuple[float, float]:
    """The smallest level (1 on the surface) of segment a-b in the obstacle's scaled frame, and where along the
    segment (0 at a, 1 at b) it is."""
    fr = frames[SETH]
    c = _global(frames, o.body, o.centre)
    A = o.axes @ fr.R[o.body].T
    scale = o.size * fr.length[o.body]
    scale = np.where(scale > 0, scale, 0.0)
    if o.kind == "sphere":
        scale = np.full(3, scale[0])
    elif o.kind == "cylinder":
        scale = np.array([scale[0], scale[0], np.inf])
    t = np.linspace(0.0, 1.0, 201)
    level = np.linalg.norm((a + t[:, None] * (b - a) - c) @ A.T / scale, axis=1)
    return float(level.min()), float(t[np.argmin(level)])


def _strand(models, poses, frames, parts, obstacles: list[Obstacle], element: str) -> Strand:
    bodies, points, slopes, rest, owner, desc = [], [], [], [], [], []
    for part, (source, muscle, taken, *_) in enumerate(parts):
        mu = models[source].muscles[muscle]
        indices = list(range(len(mu.points)))[taken or slice(None)]
        for j in indices:
            p = mu.points[j]
            segment, pose, fsource = _source_pose(models, poses, source, p.body)
            fr = frames[fsource]
            if p.location is not None:
                location, slope = p.location, np.zeros(3)
            elif p.motion is None:
                raise ValueError(f"{muscle}: moving point {p.name} has a motion this reader does not support")
            else:
                if p.coordinate != MOVING_COORDINATE[1]:
                    raise ValueError(f"{muscle}: moving point follows {p.coordinate}, expected {MOVING_COORDINATE[1]}")
                location = np.array([f.coefficients[1] if f.kind == "linear" else f.coefficients[0] for f in p.motion])
                slope = np.array([f.coefficients[0] if f.kind == "linear" else 0.0 for f in p.motion])
            bodies.append(segment)
            points.append(fr.local(segment, pose.apply(location)))
            slopes.append(fr.R[segment].T @ (pose.R @ slope) / fr.length[segment])
            rest.append(_global(frames, segment, points[-1]))
            owner.append((part, j))
        desc.append(f"{source.split('/')[0]} {muscle} points {indices[0] + 1}-{indices[-1] + 1} of {len(mu.points)}")
    wraps = []
    for part, (source, muscle, _taken, *kept) in enumerate(parts):
        for pw in models[source].muscles[muscle].wraps:
            if kept and pw.wrap not in kept[0]:
                continue
            name = f"{source.split('/')[0]}:{pw.wrap}"
            k = next((i for i, o in enumerate(obstacles) if o.name == name), len(obstacles))
            o = obstacles[k] if k < len(obstacles) else _obstacle(models, poses, frames, source, pw.wrap)
            first, last = (pw.range[0] - 1, pw.range[1] - 1) if pw.range[0] > 0 else (0, 10**6)
            # the segments of this part in the wrap's range (the core wraps the first that the line would cut)
            segments = [
                s
                for s in range(len(points) - 1)
                if owner[s][0] == part and owner[s + 1][0] == part and first <= owner[s][1] and owner[s + 1][1] <= last
            ]
            if not segments:
                continue
            if k == len(obstacles):
                obstacles.append(o)
            side = np.zeros(3)
            if o.kind == "cylinder" and o.quadrant in QUADRANT:
                axis, sign = QUADRANT[o.quadrant]
                side[axis] = sign
            elif o.kind == "cylinder" and element in ELBOW_SIDE:
                side = o.axes @ ELBOW_SIDE[element]  # humerus frame -> obstacle frame
                side[2] = 0.0
                side /= np.linalg.norm(side)
            elif o.quadrant != "all":
                raise ValueError(f"{muscle}: a side on {o.kind} {o.name} is not supported")
            wraps.append((k, segments[0], segments[-1], side))
    # path order: by segment, then where along it each obstacle comes closest at rest
    wraps.sort(key=lambda w: (w[1], _closest_approach(rest[w[1]], rest[w[1] + 1], obstacles[w[0]], frames)[1]))
    force = models[parts[0][0]].muscles[parts[0][1]].max_isometric_force
    return Strand(0.0, force, bodies, points, slopes, wraps, rest, "; ".join(desc), list(parts))


def moving_angle(models, poses, frames) -> dict:
    """sm_moving_angle from the thoracoscapular model's glenohumeral joint: the child's third rotation axis a3
    seen in the parent frame has y component a3_y cos(elv) + a3_z sin(elv)."""
    joint = models[SETH].joints[MOVING_COORDINATE[0]]
    a3 = unit(joint.rotations[2].axis)
    fr, p = frames[SETH], poses[SETH]
    scapula_axis = fr.R["scapula"].T @ (p[joint.parent_body].R @ joint.parent_offset.R @ np.array([0.0, 1.0, 0.0]))
    humerus_axis = fr.R["humerus"].T @ (p[joint.child_body].R @ joint.child_offset.R @ a3)
    return {
        "axes": np.array([scapula_axis, humerus_axis]),
        "rho": float(np.hypot(a3[1], a3[2])),
        "phi": float(np.arctan2(a3[2], a3[1])),
    }


def build_muscles(
    models: dict[str, Model], poses: dict[str, dict], frames: dict[str, SourceFrames], geometry: dict
) -> tuple[list[Element], list[Obstacle]]:
    elements, obstacles = [], []
    for name, strands in ELEMENTS:
        built = [_strand(models, poses, frames, parts, obstacles, name) for parts in strands]
        built.sort(key=lambda s: -s.max_force)  # the strongest first: it is the drawn line of action
        total = sum(s.max_force for s in built)
        for s in built:
            s.weight = s.max_force / total
        ends = {(s.bodies[0], s.bodies[-1]) for s in built}
        if len(ends) != 1:
            raise ValueError(f"{name}: strands attach to different segments {ends}")
        if name in COMPOSITES:
            note = "composite: " + COMPOSITES[name]
        elif len(built) > 1:
            note = "strands of the merged source elements, the tension shared by their maximum forces"
        else:
            note = "the source path as is"
        if name in ELBOW_SIDE:
            note += "; the elbow cylinder passed " + ("in front" if ELBOW_SIDE[name][0] > 0 else "behind")
        elements.append(Element(name, strands[0][0][0], built, ends.pop(), total, note))
    LT, LC = frames[SETH].length["thorax"], frames[SETH].length["clavicle"]
    thorax = lambda forward, up, right: np.array([forward, up, right]) / LT  # noqa: E731
    clavicle = lambda forward, up, along: np.array([forward / LC, up / LC, along])  # noqa: E731
    estimated = {
        "sternohyoid": (clavicle(-0.01, 0.0, 0.10), thorax(0.02, 0.06, 0.01)),
        "omohyoid": (0.5 * (geometry["superior_angle"] + geometry["coracoid"]), thorax(0.02, 0.06, 0.015)),
        "subclavius": (thorax(0.01, -0.02, 0.03), clavicle(0.0, -0.01, 0.50)),
        "sternocleidomastoid": (clavicle(0.0, 0.005, 0.20), thorax(-0.06, 0.15, 0.05)),
    }
    for name, (b0, what0, b1, what1, pcsa_cm2) in ESTIMATED_MUSCLES.items():
        force = pcsa_cm2 * 1e-4 * SOURCE_SPECIFIC_TENSION
        pts = list(estimated[name])
        strand = Strand(
            1.0,
            force,
            [b0, b1],
            pts,
            [np.zeros(3), np.zeros(3)],
            [],
            [_global(frames, b, p) for b, p in zip((b0, b1), pts)],
            "landmarks",
        )
        elements.append(
            Element(
                name,
                "estimate",
                [strand],
                (b0, b1),
                force,
                f"ESTIMATE from landmarks: origin {what0}; insertion {what1}; PCSA {pcsa_cm2} cm^2 "
                "(order of magnitude of a strap or neck muscle)",
            )
        )
    assert [e.name for e in elements] == list(nat.MUSCLES), "the element order must be the core's (SM_MUSCLE_TABLE)"
    return elements, obstacles


# ---- rhythm ------------------------------------------------------------------------------------------------------


def read_mot(path: pathlib.Path) -> tuple[list[str], np.ndarray]:
    lines = path.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip() == "endheader") + 1
    names = lines[start].split()
    return names, np.array([[float(v) for v in line.split()] for line in lines[start + 1 :] if line.strip()])


def trial_angles(model: Model, path: pathlib.Path, step: int = 5) -> np.ndarray:
    """Per frame (every ``step``-th): humerothoracic plane and elevation, then the five rhythm angles (rad), all
    thorax-relative from the ISB frames of the subject model posed by the trial's coordinates (degrees in the
    file; translations in m)."""
    names, data = read_mot(path)
    rows, plane = [], 0.0
    for row in data[::step]:
        q = {n: (v if n.endswith(("_tx", "_ty", "_tz")) else np.radians(v)) for n, v in zip(names[1:], row[1:])}
        f = seth_frames(model, model.body_poses(q))
        T = f.R["thorax"]
        plane, elevation = humerothoracic_plane_elevation(T.T @ f.R["humerus"], plane)
        rows.append([plane, elevation, *girdle_angles(T.T @ f.R["clavicle"], T.T @ f.R["scapula"])])
    return np.array(rows)


def fit_rhythm(trials: dict[str, np.ndarray]) -> tuple[np.ndarray, list[dict]]:
    """Least squares per angle on the fit trials; residuals (deg) for every trial."""
    X = np.concatenate([rhythm_regressors(trials[t][:, 0], trials[t][:, 1]) for t in FIT_TRIALS])
    Y = np.concatenate([trials[t][:, 2:] for t in FIT_TRIALS])
    coef = np.linalg.lstsq(X, Y, rcond=None)[0].T  # (angle, regressor)
    report = []
    for t, a in trials.items():
        r = np.degrees(a[:, 2:] - rhythm_regressors(a[:, 0], a[:, 1]) @ coef.T)
        for k, angle in enumerate(RHYTHM_ANGLES):
            report.append(
                {
                    "trial": t,
                    "role": "fit" if t in FIT_TRIALS else "held out",
                    "angle": angle,
                    "frames": len(a),
                    "rms_deg": float(np.sqrt(np.mean(r[:, k] ** 2))),
                    "max_abs_deg": float(np.max(np.abs(r[:, k]))),
                    "elevation_range_deg": f"{np.degrees(a[:, 1].min()):.0f}-{np.degrees(a[:, 1].max()):.0f}",
                }
            )
    return coef, report


# ---- the girdle chain as the core builds it (thorax -> SC -> clavicle -> AC -> scapula), unscaled -------------


def chain_points(geometry: dict, angles: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    """Scapula points (fractions, scapula frame) in the thorax frame (metres of the source) for girdle angles."""
    L = geometry["length"]
    C, S = girdle_matrices(angles)
    ac = geometry["sc"] * L["thorax"] + C @ geometry["ac_clavicle"] * L["clavicle"]
    origin = ac - S @ geometry["ac_scapula"] * L["scapula"]
    return np.array([origin + S @ geometry[n] * L["scapula"] for n in names])


def ellipsoid_level(points, centre, axes, radii) -> np.ndarray:
    """|D^-1 A^T (x - c)|: 1 on the ellipsoid, > 1 outside."""
    local = (np.asarray(points) - centre) @ axes
    return np.linalg.norm(local / radii, axis=-1)


# ---- everything ------------------------------------------------------------------------------------------------

LIGAMENTS = ("coracohumeral", "conoid", "trapezoid")
#: the table sizes of sm_internal.h
MAXSTRAND, MAXPOINT, MAXWRAP, MAXOBSTACLE = 48, 10, 3, 16


def author(data: pathlib.Path) -> dict:
    """All parameters (fractions of the source's segment lengths unless said), with provenance rows."""
    models = {k: Model(data / k) for k in (SETH, SUBJECT, DAS, ARM26)}
    poses = {
        SETH: models[SETH].body_poses({"elbow_flexion": 0.0, "pro_sup": 0.0}),
        SUBJECT: models[SUBJECT].body_poses({}),
        DAS: models[DAS].body_poses({"EL_x": 0.0, "PS_y": 0.0}),
    }
    frames = {
        SETH: seth_frames(models[SETH], poses[SETH]),
        SUBJECT: seth_frames(models[SUBJECT], poses[SUBJECT]),
        DAS: das_frames(models[DAS], poses[DAS]),
    }
    seth, subj = frames[SETH], frames[SUBJECT]
    params: list[dict] = []

    def record(name, value, unit, source, how):
        params.append(
            {
                "parameter": name,
                "value": " ".join(f"{v:.10g}" for v in np.ravel(value)),
                "unit": unit,
                "source": source,
                "how": how,
            }
        )
        return value

    g: dict = {"length": seth.length}
    lm = lambda f, name: f.local(*f.landmark[name])  # noqa: E731
    ij_px = float(np.linalg.norm(seth.landmark["ij"][1] - seth.landmark["px"][1]))
    stature = ij_px / UPPER_TRUNK_STATURE_RATIO
    g["stature_ratio"] = np.array([seth.length[b] / stature for b in ("thorax", "clavicle", "scapula")])
    record(
        "source_stature",
        stature,
        "m",
        SOURCE_CITATION[SETH],
        "ESTIMATE: the model's IJ-PX distance over de Leva's (1996) male upper trunk/stature ratio 170.7/1741",
    )
    for b, k in zip(("thorax", "clavicle", "scapula"), g["stature_ratio"]):
        record(
            f"{b}_length_over_stature",
            k,
            "1",
            SOURCE_CITATION[SETH],
            {
                "thorax": "mid(IJ,C7)-mid(PX,T8) (markers ij, c7, px, t8)",
                "clavicle": "SC-AC (marker sc, AC point constraint)",
                "scapula": "TS-AA (markers ts, aa)",
            }[b]
            + " over the source stature",
        )
    g["sc"] = record(
        "sc_in_thorax",
        lm(seth, "sc"),
        "thorax length",
        SOURCE_CITATION[SETH],
        "sternoclavicular joint location relative to IJ, ISB thorax frame",
    )
    g["ac_clavicle"] = record(
        "ac_in_clavicle",
        lm(seth, "ac_clavicle"),
        "clavicle length",
        SOURCE_CITATION[SETH],
        "AC point constraint, clavicle side (on the frame's z axis by construction)",
    )
    g["ac_scapula"] = record(
        "ac_in_scapula",
        lm(seth, "ac_scapula"),
        "scapula length",
        SOURCE_CITATION[SETH],
        "AC point constraint, scapula side, relative to AA",
    )
    g["gh_scapula"] = record(
        "gh_in_scapula",
        lm(seth, "gh"),
        "scapula length",
        SOURCE_CITATION[SETH],
        "glenohumeral joint location relative to AA",
    )
    g["ai"] = record("inferior_angle", lm(seth, "ai"), "scapula length", SOURCE_CITATION[SETH], "marker ai")
    ts = lm(seth, "ts")
    g["superior_angle"] = record(
        "superior_angle",
        ts + 0.45 * (ts - g["ai"]),
        "scapula length",
        "ESTIMATE",
        "on the medial border line AI->TS, 0.45 AI-TS above TS (TS lies about a third of "
        "the medial border below the superior angle); markers ai, ts",
    )
    pm = models[SETH].muscles["PectoralisMinor"].points[-1]
    g["coracoid"] = record(
        "coracoid",
        seth.local("scapula", poses[SETH][pm.body].apply(pm.location)),
        "scapula length",
        SOURCE_CITATION[SETH],
        "pectoralis minor insertion (coracoid process)",
    )
    # glenoid: the subject model has the glenoid centre marker; fractions carry over between the two models
    centre, head = lm(subj, "glenoid_centre"), lm(subj, "gh")
    normal = unit(head - centre)
    superior = unit(np.array([0.0, 1.0, 0.0]) - normal[1] * normal)
    anterior = unit(np.cross(normal, superior))
    anterior *= np.sign(anterior[0])
    g["glenoid_centre"] = record(
        "glenoid_centre",
        g["gh_scapula"] + centre - head,
        "scapula length",
        SOURCE_CITATION[SUBJECT],
        "marker Glenoid_Center of the subject model: its offset "
        "from that model's GH centre (ISB scapula frame) applied to this GH centre",
    )
    g["glenoid_axes"] = record(
        "glenoid_normal_superior_anterior",
        np.concatenate([normal, superior, anterior]),
        "1",
        SOURCE_CITATION[SUBJECT],
        "normal: glenoid centre -> GH joint centre; superior: "
        "scapula y made normal to it; anterior: normal x superior, forward",
    )

    # ribcage: the scapulothoracic ellipsoid of the model (centre, radii) in the ISB thorax frame
    j = models[SETH].joints["scapulothoracic"]
    T, ij, LT = seth.R["thorax"], seth.origin["thorax"], seth.length["thorax"]
    F = poses[SETH]["thorax"] @ j.parent_offset
    rib_centre, rib_axes, rib_radii = T.T @ (F.p - ij) / LT, T.T @ F.R, j.ellipsoid_radii / LT
    elements, obstacles = build_muscles(models, poses, frames, g)
    g["moving"] = moving_angle(models, poses, frames)
    record(
        "moving_point_angle",
        np.r_[g["moving"]["axes"].ravel(), g["moving"]["rho"], g["moving"]["phi"]],
        "1, rad",
        SOURCE_CITATION[SETH],
        "the glenohumeral elevation coordinate the latissimus's moving path points follow: "
        "phi + acos((S a_s . H a_h) / rho); a_s = the joint's parent-frame y (scapula frame), a_h = its third "
        "rotation axis (humerus frame); values a_s, a_h, rho, phi",
    )

    # measured girdle kinematics -> rhythm, and the contact bands of the ribcage constraint
    trials = {t: trial_angles(models[SUBJECT], data / "rmr_ik" / f"{t}.mot") for t in FIT_TRIALS + CHECK_TRIALS}
    coef, residuals = fit_rhythm(trials)
    measured = np.concatenate([trials[t][:, 2:] for t in FIT_TRIALS])
    levels = np.array(
        [
            ellipsoid_level(chain_points(g, a, ("superior_angle", "ai")) / LT, rib_centre, rib_axes, rib_radii)
            for a in measured
        ]
    )
    g["ribcage_centre"] = record(
        "ribcage_centre",
        rib_centre,
        "thorax length",
        SOURCE_CITATION[SETH],
        "centre of the scapulothoracic joint's ellipsoid, ISB thorax frame",
    )
    g["ribcage_axes"] = record(
        "ribcage_axes", rib_axes.T.ravel(), "1", SOURCE_CITATION[SETH], "its axes (rows), ISB thorax frame"
    )
    g["ribcage_radii"] = record("ribcage_radii", rib_radii, "thorax length", SOURCE_CITATION[SETH], "its radii")
    g["contact_level"] = record(
        "contact_level",
        np.column_stack([levels.min(axis=0), levels.max(axis=0)]),
        "1",
        SOURCE_CITATION[SETH] + "; " + SOURCE_CITATION[SUBJECT],
        "lowest and highest level (1 = on the ellipsoid) of the superior, inferior angle "
        "in the measured fit trials through the model's girdle chain: the ribcage surface "
        "of each angle is the ellipsoid scaled by its lowest level, and the constraint "
        "keeps each angle between the two",
    )
    g["rhythm"] = coef

    # ligaments (ESTIMATES from landmarks: the coracoid point above, the greater tubercle = supraspinatus insertion)
    supra = next(e for e in elements if e.name == "supraspinatus")
    greater_tubercle = sum(st.weight * st.points[-1] for st in supra.strands)
    LC = seth.length["clavicle"]
    g["ligaments"] = [
        (
            "coracohumeral",
            ("scapula", "humerus"),
            (g["coracoid"], greater_tubercle),
            "ESTIMATE: coracoid (pectoralis minor insertion) -> greater tubercle (supraspinatus insertion)",
        ),
        (
            "conoid",
            ("scapula", "clavicle"),
            (g["coracoid"], np.array([-0.01 / LC, -0.008 / LC, 0.77])),
            "ESTIMATE: coracoid -> conoid tubercle, 77 % along SC-AC, 1 cm behind and 0.8 cm below the clavicle axis",
        ),
        (
            "trapezoid",
            ("scapula", "clavicle"),
            (g["coracoid"], np.array([0.0, -0.008 / LC, 0.85])),
            "ESTIMATE: coracoid -> trapezoid line, 85 % along SC-AC, 0.8 cm below the clavicle axis",
        ),
    ]
    return {
        "g": g,
        "elements": elements,
        "obstacles": obstacles,
        "params": params,
        "residuals": residuals,
        "trials": trials,
    }


def _c_array(v, fmt="{:.10g}") -> str:
    v = np.asarray(v, dtype=float)
    if v.ndim == 0:
        return fmt.format(float(v) if abs(v) > 1e-12 else 0.0)  # round-off of exact zeros
    return "{" + ", ".join(_c_array(x, fmt) for x in v) + "}"


def emit_c(result: dict) -> str:
    g, elements, obstacles = result["g"], result["elements"], result["obstacles"]
    body = {b: f"SM_BODY_{b.upper()}" for b in BODIES}
    strands = [(i, st) for i, e in enumerate(elements) for st in e.strands]
    if (
        len(strands) > MAXSTRAND
        or len(obstacles) > MAXOBSTACLE
        or max(len(st.points) for _, st in strands) > MAXPOINT
        or max(len(st.wraps) for _, st in strands) > MAXWRAP
    ):
        raise ValueError("the geometry exceeds the table sizes of sm_internal.h")
    lines = [
        "/* geometry_tables.c - GENERATED by `python -m shoulder_fmu.authoring.geometry` from data/. Do not edit.",
        " * Sources and reasoning of every number: docs/geometry.md, shoulder_fmu/data/geometry_*.csv.",
        " * Lengths are fractions of the segment reference length named in sm_geometry.h. */",
        '#include "sm_geometry.h"',
        "",
        "static const sm_geometry_table TABLE = {",
    ]
    field = lambda name, v: lines.append(f"    .{name} = {_c_array(v)},")  # noqa: E731
    field("girdle_length_over_stature", g["stature_ratio"])
    for name in ("sc", "ac_clavicle", "ac_scapula", "gh_scapula", "superior_angle"):
        field(
            {
                "sc": "sc_in_thorax",
                "ac_clavicle": "ac_in_clavicle",
                "ac_scapula": "ac_in_scapula",
                "gh_scapula": "gh_in_scapula",
            }.get(name, name),
            g[name],
        )
    field("inferior_angle", g["ai"])
    field("glenoid_centre", g["glenoid_centre"])
    field("glenoid_axes", np.asarray(g["glenoid_axes"]).reshape(3, 3))
    field("ribcage_centre", g["ribcage_centre"])
    field("ribcage_axes", np.asarray(g["ribcage_axes"]).reshape(3, 3))
    field("ribcage_radii", g["ribcage_radii"])
    field("contact_level", g["contact_level"])
    field("rhythm", g["rhythm"])
    field("moving_axes", g["moving"]["axes"])
    field("moving_rho", g["moving"]["rho"])
    field("moving_phi", g["moving"]["phi"])
    lines.append("    .ligament = {")
    for name, bodies, points, _ in g["ligaments"]:
        lines.append(f'        {{"{name}", {{{body[bodies[0]]}, {body[bodies[1]]}}}, {_c_array(points)}}},')
    lines.append("    },")
    lines.append("    .muscle = {")
    for e in elements:
        lines.append(
            f'        {{"{e.name}", {{{body[e.body[0]]}, {body[e.body[1]]}}}, '
            f"{e.max_force / SOURCE_SPECIFIC_TENSION:.10g}}},"
        )
    lines.append("    },")
    lines.append(f"    .nobstacle = {len(obstacles)},")
    lines.append(f"    .nstrand = {len(strands)},")
    lines.append("    .obstacle = {")
    for o in obstacles:
        lines.append(
            f'        {{"{o.name}", SM_OBSTACLE_{o.kind.upper()}, {body[o.body]}, {_c_array(o.centre)}, '
            f"{_c_array(o.axes)}, {_c_array(o.size)}}},"
        )
    lines.append("    },")
    lines.append("    .strand = {")
    for i, st in strands:
        ints = lambda v: "{" + ", ".join(str(int(x)) for x in v) + "}"  # noqa: E731
        w = st.wraps
        lines.append(
            f"        {{{i}, {st.weight:.10g}, {len(st.points)}, {{{', '.join(body[b] for b in st.bodies)}}}, "
            f"{_c_array(st.points)}, {_c_array(st.slopes)}, {len(w)}, {ints([x[0] for x in w] or [0])}, "
            f"{ints([x[1] for x in w] or [0])}, {ints([x[2] for x in w] or [0])}, "
            f"{_c_array([x[3] for x in w] or [np.zeros(3)])}}},"
        )
    lines += ["    },", "};", "", "const sm_geometry_table* sm_geometry_table_get(void) { return &TABLE; }", ""]
    return "\n".join(lines)


def _write_csv(path: pathlib.Path, rows: list[dict]) -> None:
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)


def muscle_rows(result: dict) -> list[dict]:
    rows = []
    obstacles = result["obstacles"]
    for i, e in enumerate(result["elements"]):
        for k, st in enumerate(e.strands):
            wraps = [
                f"{obstacles[o].name} (segment {a + 1}" + (f"-{b + 1})" if b > a else ")") for o, a, b, _ in st.wraps
            ]
            rows.append(
                {
                    "index": i,
                    "element": e.name,
                    "strand": k,
                    "weight": f"{st.weight:.4f}",
                    "origin_segment": e.body[0],
                    "insertion_segment": e.body[1],
                    "points": " | ".join(
                        f"{b} "
                        + " ".join(f"{v:.5f}" for v in p)
                        + (" + angle x " + " ".join(f"{v:.5f}" for v in sl) if np.any(sl) else "")
                        for b, p, sl in zip(st.bodies, st.points, st.slopes)
                    ),
                    "wraps": "; ".join(wraps) or "none",
                    "max_isometric_force_N": f"{st.max_force:.1f}",
                    "pcsa_cm2": f"{e.max_force / SOURCE_SPECIFIC_TENSION * 1e4:.3f}",
                    "source": SOURCE_CITATION.get(e.source, "ESTIMATE"),
                    "source_elements": st.description,
                    "how": e.note,
                }
            )
    return rows


def obstacle_rows(result: dict) -> list[dict]:
    return [
        {
            "index": k,
            "obstacle": o.name,
            "kind": o.kind,
            "segment": o.body,
            "centre": " ".join(f"{v:.5f}" for v in o.centre),
            "axes": " ".join(f"{v:.5f}" for v in o.axes.ravel()),
            "size": " ".join(f"{v:.5f}" for v in o.size),
            "quadrant": o.quadrant,
        }
        for k, o in enumerate(result["obstacles"])
    ]


def rhythm_rows(result: dict) -> list[dict]:
    coef = result["g"]["rhythm"]
    rows = [
        {
            "kind": "coefficient",
            "angle": a,
            "trial": "",
            "role": "",
            **{f"c_{r}": f"{coef[k, j]:.8f}" for j, r in enumerate(RHYTHM_REGRESSORS)},
            "rms_deg": "",
            "max_abs_deg": "",
            "frames": "",
            "elevation_range_deg": "",
        }
        for k, a in enumerate(RHYTHM_ANGLES)
    ]
    for r in result["residuals"]:
        rows.append(
            {
                "kind": "residual",
                "angle": r["angle"],
                "trial": r["trial"],
                "role": r["role"],
                **{f"c_{x}": "" for x in RHYTHM_REGRESSORS},
                "rms_deg": f"{r['rms_deg']:.2f}",
                "max_abs_deg": f"{r['max_abs_deg']:.2f}",
                "frames": r["frames"],
                "elevation_range_deg": r["elevation_range_deg"],
            }
        )
    return rows


def emit_markdown(result: dict) -> str:
    out = [
        "# Geometry provenance (generated)",
        "",
        "Generated by `python -m shoulder_fmu.authoring.geometry`; do not edit. The method is in "
        "[geometry.md](geometry.md). Positions: ISB segment frames, fractions of the segment's reference length.",
        "",
        "## Muscle elements",
        "",
        "One row per strand (a merged element has one per source element; its tension is shared by the weights).",
        "",
        "| # | element | strand (weight) | origin → insertion | path points | wraps (segment) | F_max (N) | "
        "PCSA (cm²) | source | source elements | how |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in muscle_rows(result):
        out.append(
            f"| {r['index']} | {r['element']} | {r['strand']} ({r['weight']}) | {r['origin_segment']} → "
            f"{r['insertion_segment']} | {r['points']} | {r['wraps']} | {r['max_isometric_force_N']} | "
            f"{r['pcsa_cm2']} | {r['source']} | {r['source_elements']} | {r['how']} |"
        )
    out += [
        "",
        "## Wrap obstacles",
        "",
        "Centre and size: fractions of the segment's reference length; axes: rows, "
        "ISB segment frame (a cylinder's axis is its z).",
        "",
        "| # | obstacle | kind | segment | centre | axes | size | side (source quadrant) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in obstacle_rows(result):
        out.append(
            f"| {r['index']} | {r['obstacle']} | {r['kind']} | {r['segment']} | {r['centre']} | {r['axes']} | "
            f"{r['size']} | {r['quadrant']} |"
        )
    out += ["", "## Other parameters", "", "| parameter | value | unit | source | how |", "|---|---|---|---|---|"]
    for p in result["params"]:
        out.append(f"| {p['parameter']} | {p['value']} | {p['unit']} | {p['source']} | {p['how']} |")
    for name, bodies, points, how in result["g"]["ligaments"]:
        out.append(
            f"| ligament {name} ({bodies[0]} → {bodies[1]}) | {' '.join(f'{v:.4f}' for v in np.ravel(points))} | "
            f"segment lengths | ESTIMATE | {how} |"
        )
    out += [
        "",
        "## Shoulder rhythm",
        "",
        "angle = Σ c_k · regressor_k, angles in rad, p = plane of elevation, "
        "e = elevation (rad). Fit on " + ", ".join(FIT_TRIALS) + "; held out: " + ", ".join(CHECK_TRIALS) + ".",
        "",
        "| angle | " + " | ".join(RHYTHM_REGRESSORS) + " |",
        "|---|" + "---|" * len(RHYTHM_REGRESSORS),
    ]
    coef = result["g"]["rhythm"]
    for k, a in enumerate(RHYTHM_ANGLES):
        out.append(f"| {a} | " + " | ".join(f"{c:.5f}" for c in coef[k]) + " |")
    out += [
        "",
        "Residuals (measured − rhythm), degrees, RMS / max |·|:",
        "",
        "| trial | role | elevation range (deg) | " + " | ".join(RHYTHM_ANGLES) + " |",
        "|---|---|---|" + "---|" * len(RHYTHM_ANGLES),
    ]
    by_trial: dict[str, list] = {}
    for r in result["residuals"]:
        by_trial.setdefault(r["trial"], []).append(r)
    for t, rs in by_trial.items():
        out.append(
            f"| {t} | {rs[0]['role']} | {rs[0]['elevation_range_deg']} | "
            + " | ".join(f"{r['rms_deg']:.1f} / {r['max_abs_deg']:.1f}" for r in rs)
            + " |"
        )
    return "\n".join(out) + "\n"


def plot_rhythm(result: dict, path: pathlib.Path) -> None:
    """Measured girdle angles of the held-out trials against elevation, with the rhythm's prediction."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    coef = result["g"]["rhythm"]
    fig, axes = plt.subplots(1, len(RHYTHM_ANGLES), figsize=(18, 3.8), constrained_layout=True)
    for trial, colour in zip(CHECK_TRIALS, ("tab:blue", "tab:orange", "tab:green")):
        a = result["trials"][trial]
        predicted = rhythm_regressors(a[:, 0], a[:, 1]) @ coef.T
        for k, ax in enumerate(axes):
            ax.plot(np.degrees(a[:, 1]), np.degrees(a[:, 2 + k]), ".", color=colour, ms=3, label=f"{trial} measured")
            ax.plot(np.degrees(a[:, 1]), np.degrees(predicted[:, k]), "-", color=colour, lw=1, label=f"{trial} rhythm")
    for k, ax in enumerate(axes):
        ax.set_title(RHYTHM_ANGLES[k].replace("_", " "))
        ax.set_xlabel("humerothoracic elevation (deg)")
        ax.set_ylabel("deg")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Shoulder rhythm on the held-out trials (rmr_ik, 0 kg): measured (dots) and predicted (lines)")
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repo", type=pathlib.Path, default=pathlib.Path.cwd(), help="repository root (default: .)")
    args = parser.parse_args(argv)
    repo = args.repo.resolve()
    result = author(repo / "data")
    (repo / "shoulder_fmu/core/src/geometry_tables.c").write_text(emit_c(result))
    out = repo / "shoulder_fmu/data"
    out.mkdir(exist_ok=True)
    _write_csv(out / "geometry_muscles.csv", muscle_rows(result))
    _write_csv(out / "geometry_obstacles.csv", obstacle_rows(result))
    _write_csv(out / "geometry_parameters.csv", result["params"])
    _write_csv(out / "rhythm_fit.csv", rhythm_rows(result))
    (repo / "docs/geometry_provenance.md").write_text(emit_markdown(result))
    plot_rhythm(result, repo / "docs/rhythm_fit.png")
    held = [r for r in result["residuals"] if r["role"] == "held out"]
    print(
        f"wrote geometry_tables.c and provenance tables; held-out rhythm RMS residual "
        f"{max(r['rms_deg'] for r in held):.1f} deg at most"
    )


if __name__ == "__main__":
    main()
