"""The bone meshes of ``data/bones`` (Holzbaur, Murray & Delp 2005, via OpenSim arm26; CC BY 3.0, see
``LICENSE-NOTE.txt`` there) placed on the model's ISB segment frames (docs/report.md, "Bones").

The meshes are in the arm26 body frames (metres, x forward, y up, z right, as ISB): ribs, spine, clavicle and
scapula in the thorax body ``base`` (origin at the jugular notch, IJ), the humerus in ``r_humerus`` (origin at the
glenohumeral centre), ulna and radius in ``r_ulna_radius_hand`` (origin at the elbow centre). Each mesh gets one
similarity transform (rotation, uniform scale, translation) into the frame of the model's segment that carries it,
found from landmarks the mesh and the model share; posing a frame is then one matrix product per bone.
"""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np

from shoulder_fmu._native import BODIES, MUSCLES
from shoulder_fmu.render.vtp import Surface, read_vtp

#: Mesh file -> the model segment that carries it.
BONE_BODY = {
    "ground_ribs.vtp": "thorax",
    "ground_spine.vtp": "thorax",
    "ground_r_clavicle.vtp": "clavicle",
    "ground_r_scapula.vtp": "scapula",
    "arm_r_humerus.vtp": "humerus",
    "arm_r_ulna.vtp": "forearm",
    "arm_r_radius.vtp": "forearm",
}
#: arm26.osim (opensim-models @ 20a888b9, Models/Arm26): r_shoulder joint centre in ``base`` and r_elbow centre in
#: ``r_humerus`` (the location_in_parent of the two joints), m.
ARM26_GH_IN_BASE = np.array([-0.017545, -0.007, 0.17])
ARM26_ELBOW_IN_HUMERUS = np.array([0.0061, -0.2904, -0.0123])
#: Share of a bone's extent taken as its end when a joint centre is located on the mesh (an estimate: the
#: centroid of the last 5 % of the clavicle is the centre of its articular end).
_END_SHARE = 0.05


def default_bones_dir() -> pathlib.Path:
    """The meshes installed with the package (``shoulder_fmu/data/bones``)."""
    return pathlib.Path(__file__).resolve().parent.parent / "data" / "bones"


def load_bones(bones_dir: str | pathlib.Path | None = None) -> dict[str, Surface]:
    """Read the seven meshes; a missing or bad file raises InputError naming it."""
    folder = pathlib.Path(bones_dir) if bones_dir is not None else default_bones_dir()
    return {name: read_vtp(folder / name) for name in BONE_BODY}


def _end_centroid(v: np.ndarray, axis: int, upper: bool) -> np.ndarray:
    lo, hi = v[:, axis].min(), v[:, axis].max()
    cut = hi - _END_SHARE * (hi - lo) if upper else lo + _END_SHARE * (hi - lo)
    return v[v[:, axis] >= cut].mean(axis=0) if upper else v[v[:, axis] <= cut].mean(axis=0)


def mesh_landmarks(bones: dict[str, Surface]) -> dict[str, np.ndarray]:
    """Landmarks located on the meshes, each in the frame of its mesh (arm26 body frames), m:
    SC and AC the centroids of the medial and lateral 5 % of the clavicle; AI the lowest scapula vertex; the
    coracoid tip its most anterior vertex; GH and the elbow the arm26 joint centres; the wrist the midpoint of the
    distal tips of radius and ulna (the styloid processes)."""
    clavicle = bones["ground_r_clavicle.vtp"].vertices
    scapula = bones["ground_r_scapula.vtp"].vertices
    radius = bones["arm_r_radius.vtp"].vertices
    ulna = bones["arm_r_ulna.vtp"].vertices
    return {
        "sc": _end_centroid(clavicle, 2, upper=False),
        "ac": _end_centroid(clavicle, 2, upper=True),
        "gh": ARM26_GH_IN_BASE,
        "ai": scapula[np.argmin(scapula[:, 1])],
        "coracoid": scapula[np.argmax(scapula[:, 0])],
        "elbow": ARM26_ELBOW_IN_HUMERUS,
        "wrist": 0.5 * (radius[np.argmin(radius[:, 1])] + ulna[np.argmin(ulna[:, 1])]),
    }


def similarity(scale: float, rotation: np.ndarray, translation) -> np.ndarray:
    """4x4 matrix of x -> scale * rotation @ x + translation."""
    m = np.eye(4)
    m[:3, :3] = scale * np.asarray(rotation, dtype=float)
    m[:3, 3] = translation
    return m


def fit_similarity(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares similarity mapping the points ``source`` (k, 3) onto ``target`` (Umeyama 1991): returns the
    4x4 matrix and the residual distance of each point, m."""
    mu_s, mu_t = source.mean(axis=0), target.mean(axis=0)
    a, b = source - mu_s, target - mu_t
    u, sigma, vt = np.linalg.svd(b.T @ a)
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    rotation = u @ d @ vt
    scale = float(np.trace(np.diag(sigma) @ d) / np.sum(a * a))
    m = similarity(scale, rotation, mu_t - scale * rotation @ mu_s)
    residual = np.linalg.norm(source @ m[:3, :3].T + m[:3, 3] - target, axis=1)
    return m, residual


def align(u, v) -> np.ndarray:
    """The smallest rotation that turns the direction u into the direction v."""
    u = np.asarray(u, dtype=float) / np.linalg.norm(u)
    v = np.asarray(v, dtype=float) / np.linalg.norm(v)
    axis = np.cross(u, v)
    s, c = np.linalg.norm(axis), float(np.dot(u, v))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        raise ValueError("opposite directions: the rotation is not unique")
    k = axis / s
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * kx + (1 - c) * kx @ kx


def _clavicle_frame(sc, ac, thorax_up) -> np.ndarray:
    """ISB clavicle axes (columns): z from SC to AC, x perpendicular to z and the thorax's y, forward."""
    z = (ac - sc) / np.linalg.norm(ac - sc)
    x = np.cross(thorax_up, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


@dataclasses.dataclass(frozen=True)
class BoneFit:
    """Mesh -> segment frame similarity of every mesh (4x4), and the scapula fit's landmark residuals (m)."""

    placement: dict[str, np.ndarray]
    scapula_residual_m: dict[str, float]


def fit_bones(bones: dict[str, Surface], model_landmarks: dict[str, np.ndarray]) -> BoneFit:
    """The similarity of every mesh into its segment frame.

    ``model_landmarks`` are the model's points in its own segment frames (m): 'ac_clavicle' (the AC centre in the
    clavicle frame, whose origin is SC), 'ac', 'gh', 'ai', 'coracoid' (scapula frame), 'elbow' (humerus frame,
    origin GH) and 'wrist' (forearm frame, origin the elbow); see ``model_landmarks`` below.

    - clavicle: the mesh's ISB clavicle frame (from its SC and AC) onto the model's, scaled SC-AC to SC-AC;
    - thorax (ribs, spine): the arm26 ``base`` frame is the thorax frame (same axes, origin IJ), scaled like the
      clavicle (shoulder breadth);
    - scapula: least-squares similarity of AC, GH, AI and coracoid tip onto the model's;
    - humerus and forearm: origin on origin, the smallest rotation that lays the mesh's GH-elbow (elbow-wrist)
      line on the model's, scaled to the model's segment length.
    """
    mesh = mesh_landmarks(bones)
    ac_c = model_landmarks["ac_clavicle"]
    clavicle_scale = float(np.linalg.norm(ac_c) / np.linalg.norm(mesh["ac"] - mesh["sc"]))
    frame_mesh = _clavicle_frame(mesh["sc"], mesh["ac"], np.array([0.0, 1.0, 0.0]))
    # the model's clavicle frame is ISB, so its x is already perpendicular to the thorax y: in its own frame the
    # mesh frame must become the identity
    clavicle = similarity(clavicle_scale, frame_mesh.T, -clavicle_scale * frame_mesh.T @ mesh["sc"])
    thorax = similarity(clavicle_scale, np.eye(3), np.zeros(3))

    names = ("ac", "gh", "ai", "coracoid")
    scapula, residual = fit_similarity(
        np.array([mesh[n] for n in names]), np.array([model_landmarks[n] for n in names])
    )

    def long_bone(distal_mesh, distal_model):
        scale = float(np.linalg.norm(distal_model) / np.linalg.norm(distal_mesh))
        return similarity(scale, align(distal_mesh, distal_model), np.zeros(3))

    humerus = long_bone(mesh["elbow"], model_landmarks["elbow"])
    forearm = long_bone(mesh["wrist"], model_landmarks["wrist"])
    by_body = {"thorax": thorax, "clavicle": clavicle, "scapula": scapula, "humerus": humerus, "forearm": forearm}
    return BoneFit(
        placement={name: by_body[body] for name, body in BONE_BODY.items()},
        scapula_residual_m=dict(zip(names, map(float, residual))),
    )


def to_body(R: np.ndarray, p: np.ndarray, point: np.ndarray) -> np.ndarray:
    """A global point in a body frame with axes R (columns) and origin p. For a mirrored (left) frame R is
    left-handed and R.T is still its inverse."""
    return R.T @ (np.asarray(point) - p)


def model_landmarks(frame) -> dict[str, np.ndarray]:
    """The model's landmarks in its segment frames, from one geometry record (``shoulder_fmu.geometry``; the
    points are fixed in the frames, so any posture gives the same values). The coracoid is the pectoralis minor
    insertion, the inferior angle the inferior scapulothoracic contact site."""
    R, p = frame["body_R"], frame["body_p"]
    b = {name: (R[i], p[i]) for i, name in enumerate(BODIES)}
    coracoid = frame["muscle_point"][MUSCLES.index("pectoralis_minor"), 1]
    return {
        "ac_clavicle": to_body(*b["clavicle"], frame["ac"]),
        "ac": to_body(*b["scapula"], frame["ac"]),
        "gh": to_body(*b["scapula"], frame["gh"]),
        "ai": to_body(*b["scapula"], frame["st_point"][1]),
        "coracoid": to_body(*b["scapula"], coracoid),
        "elbow": to_body(*b["humerus"], frame["elbow"]),
        "wrist": to_body(*b["forearm"], frame["wrist"]),
    }
