"""Validation against measured motion (docs/validation.md): the model run on the measured trials of one subject
and compared with a reference solver's muscle activations for the same trials and with in-vivo GH forces.

    shoulder-fmu validate            # rewrites docs/validation.md's tables and its figures from data/

Data: ``data/rmr_ik`` (inverse kinematics of one subject on the thoracoscapular model, Belli et al. 2023) and
``data/rmr_activations`` (the activations their rapid muscle redundancy solver estimated on the same trials).
Each trial becomes a task table: the subject model is posed with the trial's coordinates (the authoring's reader,
``authoring.osim``), and the ISB frames of its landmarks (``authoring.geometry.seth_frames``) give the trunk,
humerothoracic, elbow and forearm angles and the measured girdle angles. The model runs the task twice: with its
shoulder rhythm and with the measured girdle (the task's girdle columns). Nothing is fitted here; the rhythm was
fitted on repetitions 01 and 02 of these motions, so repetition 03 is reported apart.
"""

from __future__ import annotations

import dataclasses
import pathlib
import re

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from shoulder_fmu.analysis import analyze
from shoulder_fmu.authoring import geometry as authoring
from shoulder_fmu.authoring.osim import Model
from shoulder_fmu.errors import InputError
from shoulder_fmu.kinematics import THORAX_TO_GLOBAL, matrix_to_angles, trunk_angles_from_matrix
from shoulder_fmu.model import Options, ShoulderModel
from shoulder_fmu.subject import Subject
from shoulder_fmu.task import GIRDLE_COLUMNS

IK_FOLDER, REFERENCE_FOLDER = "rmr_ik", "rmr_activations"
SUBJECT_MODEL = authoring.SUBJECT
MOTIONS = {"ABD": "abduction", "FLX": "forward flexion", "SHRUG": "shrug"}
TRIALS = tuple(f"{m}{k:02d}" for m in MOTIONS for k in (1, 2, 3))
HELD_OUT = authoring.CHECK_TRIALS
GRAVITY = 9.81
#: Targets of the validation (issue 12): the elements whose activation must follow the reference's over time in
#: abduction and flexion (Pearson r), and the peak ratios.
CORRELATION_TARGET = 0.6
CORRELATION_ELEMENTS = (
    "anterior_deltoid",
    "middle_deltoid",
    "supraspinatus",
    "infraspinatus_1",
    "infraspinatus_2",
    "subscapularis_1",
    "subscapularis_2",
    "subscapularis_3",
    "trapezius_2",
    "trapezius_3",
    "trapezius_4",
    "middle_serratus_anterior",
    "lower_serratus_anterior",
)
PEAK_TARGETS = {"anterior_deltoid": (("FLX",), 2.0), "supraspinatus": (("ABD", "FLX"), 2.5)}
GH_AT_90_BW = (60.0, 100.0)  # %BW at 90 deg unloaded abduction
#: elevation window (deg) of "at 90 deg", and the bins (deg) in which the GH force must rise up to 90 deg
AT_90_WINDOW, RISE_BINS = (87.5, 92.5), np.arange(20.0, 91.0, 10.0)
#: variations of the model options run on the abduction and flexion trials besides the defaults (each a rerun of
#: the analysis): tighter glenoid stability cones, the ligaments free to carry load, the reference's 3 Hz low-pass
VARIANTS = {
    "θ = 0.7": Options(stability_multiplier=0.7),
    "θ = 0.4": Options(stability_multiplier=0.4),
    "ligaments": Options(ligaments=True),
    "3 Hz low-pass": Options(filter_cutoff_hz=3.0),
}
DEFAULT = "default"
#: the girdle runs: the shoulder rhythm, and the measured girdle given in the task's girdle columns
GIRDLES = ("rhythm", "measured")


# ---- the subject ---------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SubjectEstimate:
    subject: Subject
    arm_length_m: float  # GH -> wrist of the subject model (humerus + forearm)
    arm_mass_kg: float  # humerus, ulna, radius and hand of the subject model
    statures_m: dict  # the stature each segment gives alone with the model's proportions


def estimate_subject(model: Model) -> SubjectEstimate:
    """Stature and mass of the measured subject, neither of which the data state (ESTIMATES, docs/validation.md):
    the stature at which the core's upper arm and forearm (de Leva's length proportions) add up to the subject
    model's GH-to-wrist length, the body mass at which the core's arm (de Leva's mass fractions) weighs what the
    subject model's arm weighs; the core's own scaling gives the proportions."""
    poses = model.body_poses({"elbow_flexion": 0.0})
    frames = authoring.seth_frames(model, poses)
    reference = Subject(1.75, 80.0, "male")
    segments = ShoulderModel(reference).segments()
    length_ratio = segments["length_m"] / reference.stature_m
    mass_fraction = segments["mass_kg"] / reference.mass_kg
    humerus, forearm = frames.length["humerus"], frames.length["forearm"]
    arm_mass = sum(model.masses[b] for b in ("humerus", "ulna", "radius", "hand"))
    stature = (humerus + forearm) / (length_ratio["upper_arm"] + length_ratio["forearm"])
    mass = arm_mass / mass_fraction.sum()
    ij, px = frames.landmark["ij"][1], frames.landmark["px"][1]
    statures = {
        "upper arm": float(humerus / length_ratio["upper_arm"]),
        "forearm": float(forearm / length_ratio["forearm"]),
        "upper trunk (IJ-PX)": float(np.linalg.norm(ij - px)) / authoring.UPPER_TRUNK_STATURE_RATIO,
    }
    subject = Subject(round(float(stature), 3), round(float(mass), 1), "male", name="measured subject (estimate)")
    return SubjectEstimate(subject, humerus + forearm, arm_mass, statures)


# ---- trials -> task tables -------------------------------------------------------------------------------------


def _coordinates(names, row) -> dict[str, float]:
    return {n: (v if n.endswith(("_tx", "_ty", "_tz")) else np.radians(v)) for n, v in zip(names, row)}


def _joint_angle(model: Model, joint_name: str, coordinate: str, poses: dict, rest: dict) -> float:
    """The rotation (rad) of a joint's child body relative to its parent body from their rest poses ``rest``,
    about the axis of the joint's ``coordinate`` (signed as the coordinate)."""
    joint = model.joints[joint_name]
    axis = next(a.axis for a in joint.rotations if a.coordinate == coordinate)
    axis = joint.child_offset.R @ (axis / np.linalg.norm(axis))  # in the child body
    relative = lambda p: p[joint.parent_body].R.T @ p[joint.child_body].R  # noqa: E731
    return float(Rotation.from_matrix(relative(rest).T @ relative(poses)).as_rotvec() @ axis)


def trial_task(model: Model, mot: pathlib.Path) -> pd.DataFrame:
    """The task table of a measured trial (degrees): trunk angles of the ISB thorax frame in the task's global
    axes, humerothoracic ISB Y-X-Y angles, elbow flexion and forearm pronation from the subject model posed with
    the trial's coordinates, and the measured girdle (thorax-relative ISB, the rhythm's angles). Elbow flexion is
    the ulna's rotation about the elbow axis from the model's straight elbow; pronation the radius's about the
    radioulnar axis from the model's zero (the anatomical position, palm forward: ISB pronation 0), minus 90 deg
    (the task's 0 is mid-position)."""
    names, data = authoring.read_mot(mot)
    rest = model.body_poses({"elbow_flexion": 0.0, "pro_sup": 0.0})
    rows, plane = [], 0.0
    for row in data:
        poses = model.body_poses(_coordinates(names[1:], row[1:]))
        f = authoring.seth_frames(model, poses)
        T = f.R["thorax"]
        humerothoracic = matrix_to_angles("yxy", T.T @ f.R["humerus"], hint=plane)
        plane = humerothoracic[0]
        flexion = _joint_angle(model, "elbow", "elbow_flexion", poses, rest)
        pronation = _joint_angle(model, "radioulnar", "pro_sup", poses, rest) - np.pi / 2
        girdle = authoring.girdle_angles(T.T @ f.R["clavicle"], T.T @ f.R["scapula"])
        rows.append(
            [row[0], *trunk_angles_from_matrix(THORAX_TO_GLOBAL @ T), *humerothoracic, flexion, pronation, *girdle]
        )
    columns = [
        "time_s",
        "trunk_flexion_deg",
        "trunk_lateral_bend_deg",
        "trunk_axial_rotation_deg",
        "shoulder_plane_of_elevation_deg",
        "shoulder_elevation_deg",
        "shoulder_axial_rotation_deg",
        "elbow_flexion_deg",
        "forearm_pronation_deg",
        *GIRDLE_COLUMNS,
    ]
    table = pd.DataFrame(np.array(rows), columns=columns)
    table[columns[1:]] = np.degrees(table[columns[1:]])
    return table


# ---- the reference: activations of the source elements -------------------------------------------------------


def element_sources() -> dict[str, list[str]]:
    """Element -> the thoracoscapular model's muscles it is made of (its strands' source elements); elements
    without one (arm26 or das4 elbow muscles, the four landmark muscles) are left out."""
    sources = {}
    for name, strands in authoring.ELEMENTS:
        muscles = [part[1] for strand in strands for part in strand if part[0] == authoring.SETH]
        if muscles:
            sources[name] = muscles
    return sources


def reference_activations(reference: pd.DataFrame, model: Model) -> pd.DataFrame:
    """Per mapped element the reference's activation: its source muscle's, or for a merged element the mean of
    its sources' weighted by their maximum isometric forces in the subject model."""
    columns = {}
    for element, muscles in element_sources().items():
        weights = np.array([model.muscles[m].max_isometric_force for m in muscles])
        columns[element] = reference[muscles].to_numpy() @ (weights / weights.sum())
    return pd.DataFrame(columns)


def read_reference(path: pathlib.Path, task: pd.DataFrame) -> pd.DataFrame:
    reference = pd.read_csv(path)
    if len(reference) != len(task) or not np.allclose(reference["time_s"], task["time_s"], atol=1e-6):
        raise InputError(
            f"its time_s does not match the trial's: {len(reference)} rows for {len(task)} frames",
            source=str(path),
            field="time_s",
        )
    return reference


# ---- comparison ----------------------------------------------------------------------------------------------


def pearson(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson's r; NaN when either series is constant (a silent element)."""
    if np.ptp(a) < 1e-9 or np.ptp(b) < 1e-9:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])


@dataclasses.dataclass
class Run:
    """One trial analysed with one girdle (and the default options or a VARIANTS entry), compared with the
    measurement and the reference."""

    trial: str
    girdle: str
    variant: str
    elevation_deg: np.ndarray
    gh_force_bw: np.ndarray  # %BW
    girdle_rms_deg: dict  # angle -> RMS of the model's girdle minus the measured
    muscles: pd.DataFrame  # element -> r, peak_model, peak_reference, ratio
    residual_N: float  # largest equilibrium residual
    capacity_exceeded: int  # frames
    time_s: np.ndarray
    activation: pd.DataFrame  # the model's, per mapped element
    reference: pd.DataFrame  # the reference's, per mapped element

    @property
    def motion(self) -> str:
        return re.sub(r"\d+$", "", self.trial)

    def gh_at_90(self) -> float:
        """Median GH force (%BW) over the frames within AT_90_WINDOW of elevation; NaN if none."""
        at = (self.elevation_deg >= AT_90_WINDOW[0]) & (self.elevation_deg <= AT_90_WINDOW[1])
        return float(np.median(self.gh_force_bw[at])) if at.any() else float("nan")

    def gh_by_elevation(self) -> np.ndarray:
        """Median GH force (%BW) in each RISE_BINS bin of elevation (NaN for an empty bin)."""
        k = np.digitize(self.elevation_deg, RISE_BINS)
        return np.array(
            [np.median(self.gh_force_bw[k == i]) if np.any(k == i) else np.nan for i in range(1, len(RISE_BINS))]
        )


def compare(
    trial: str,
    girdle: str,
    variant: str,
    task: pd.DataFrame,
    result: pd.DataFrame,
    reference: pd.DataFrame,
    mass_kg: float,
) -> Run:
    rows = []
    for element in reference.columns:
        model_activation = result[f"activation_{element}"].to_numpy()
        ref = reference[element].to_numpy()
        peak_model, peak_ref = float(model_activation.max()), float(ref.max())
        rows.append(
            dict(
                element=element,
                r=pearson(model_activation, ref),
                peak_model=peak_model,
                peak_reference=peak_ref,
                ratio=peak_model / peak_ref if peak_ref > 1e-6 else float("nan"),
            )
        )
    rms = {c.removesuffix("_deg"): float(np.sqrt(np.mean((result[c] - task[c]) ** 2))) for c in GIRDLE_COLUMNS}
    return Run(
        trial,
        girdle,
        variant,
        task["shoulder_elevation_deg"].to_numpy(),
        result["gh_force_N"].to_numpy() / (mass_kg * GRAVITY) * 100.0,
        rms,
        pd.DataFrame(rows).set_index("element"),
        float(result["equilibrium_residual_N"].max()),
        int(result["capacity_exceeded"].sum()),
        task["time_s"].to_numpy(),
        pd.DataFrame({e: result[f"activation_{e}"] for e in reference.columns}),
        reference,
    )


@dataclasses.dataclass
class Trial:
    name: str
    task: pd.DataFrame  # with the measured girdle columns
    reference: pd.DataFrame  # per mapped element


def load_trial(data: pathlib.Path, name: str, model: Model) -> Trial:
    task = trial_task(model, data / IK_FOLDER / f"{name}.mot")
    reference = read_reference(data / REFERENCE_FOLDER / f"{name}_activations.csv", task)
    return Trial(name, task, reference_activations(reference, model))


def run_trial(trial: Trial, subject: Subject, girdle: str, variant: str = DEFAULT) -> Run:
    """Analyse a trial with the rhythm (its girdle columns left out) or the measured girdle, with the default
    options or a VARIANTS entry, and compare."""
    task = trial.task if girdle == "measured" else trial.task.drop(columns=list(GIRDLE_COLUMNS))
    result = analyze(task, subject, VARIANTS.get(variant, Options()), source=trial.name)
    return compare(trial.name, girdle, variant, trial.task, result, trial.reference, subject.mass_kg)


# ---- targets -------------------------------------------------------------------------------------------------


@dataclasses.dataclass
class Target:
    """One target of the validation checked on a set of runs: the per-trial values and whether each meets it."""

    name: str
    values: list[tuple[str, float, bool]]  # trial, value, met
    digits: int = 2

    @property
    def met(self) -> bool:
        return all(ok for _, _, ok in self.values)


def targets(runs: list[Run]) -> list[Target]:
    """The issue's targets on the abduction and flexion runs given (one girdle, one set of repetitions)."""
    out = []
    elevating = [r for r in runs if r.motion in ("ABD", "FLX")]
    for element in CORRELATION_ELEMENTS:
        values = [
            (r.trial, r.muscles.at[element, "r"], bool(r.muscles.at[element, "r"] >= CORRELATION_TARGET))
            for r in elevating
        ]
        out.append(Target(f"r ≥ {CORRELATION_TARGET:g}, {element}", values))
    for element, (motions, factor) in PEAK_TARGETS.items():
        ratios = [(r.trial, r.muscles.at[element, "ratio"]) for r in elevating if r.motion in motions]
        values = [(trial, ratio, bool(1 / factor <= ratio <= factor)) for trial, ratio in ratios]
        out.append(
            Target(
                f"peak within {factor:g}× of the reference, {element} ({', '.join(motions)}; value: the ratio)", values
            )
        )
    abduction = [r for r in runs if r.motion == "ABD"]
    lo, hi = GH_AT_90_BW
    out.append(
        Target(
            f"GH force at 90° abduction {lo:g}–{hi:g} %BW",
            [(r.trial, r.gh_at_90(), bool(lo <= r.gh_at_90() <= hi)) for r in abduction],
            1,
        )
    )
    out.append(
        Target(
            "GH force rising with elevation up to 90° (abduction, 10° bins from 20°; value: the smallest "
            "rise from a bin to the next, %BW)",
            [
                (
                    r.trial,
                    float(np.nanmin(np.diff(r.gh_by_elevation()))),
                    bool(np.all(np.diff(r.gh_by_elevation()) > 0)),
                )
                for r in abduction
            ],
            1,
        )
    )
    return out


# ---- the document --------------------------------------------------------------------------------------------

BEGIN, END = "<!-- validation: begin -->", "<!-- validation: end -->"


def _number(v: float, digits: int = 2) -> str:
    return "–" if not np.isfinite(v) else f"{v:.{digits}f}"


def subject_rows(estimate: SubjectEstimate) -> list[str]:
    s = estimate.subject
    alone = ", ".join(f"{k} {v:.3f} m" for k, v in estimate.statures_m.items())
    return [
        "| quantity | value | how |",
        "|---|---|---|",
        f"| stature | {s.stature_m:.3f} m (ESTIMATE) | the subject model's GH-to-wrist length "
        f"{estimate.arm_length_m * 100:.1f} cm over de Leva's upper arm + forearm proportion of stature; each "
        f"segment alone: {alone} |",
        f"| body mass | {s.mass_kg:.1f} kg (ESTIMATE) | the subject model's arm (humerus, ulna, radius, hand) "
        f"{estimate.arm_mass_kg:.3f} kg over de Leva's arm mass fraction of body mass |",
        f"| sex | {s.sex} (ESTIMATE) | the proportions above are de Leva's male ones |",
    ]


def target_rows(by_set: dict[str, list[Target]]) -> list[str]:
    """The targets table: one row per target, a column per set of runs (repetitions x girdle)."""
    sets = list(by_set)
    lines = ["| target | " + " | ".join(sets) + " |", "|---|" + "---|" * len(sets)]
    for k, target in enumerate(next(iter(by_set.values()))):
        cells = []
        for name in sets:
            t = by_set[name][k]
            values = ", ".join(f"{trial} {_number(v, t.digits)}" + ("" if ok else " ✗") for trial, v, ok in t.values)
            cells.append(f"{'**met**' if t.met else 'missed'}: {values}")
        lines.append(f"| {target.name} | " + " | ".join(cells) + " |")
    return lines


def gh_rows(runs: list[Run]) -> list[str]:
    bins = [f"{a:g}–{b:g}°" for a, b in zip(RISE_BINS[:-1], RISE_BINS[1:])]
    lines = [
        "| trial | girdle | at 90° | " + " | ".join(bins) + " | peak (at elevation) |",
        "|---|---|---|" + "---|" * (len(bins) + 1),
    ]
    for r in runs:
        if r.motion == "SHRUG":
            continue
        k = int(np.argmax(r.gh_force_bw))
        lines.append(
            f"| {r.trial} | {r.girdle} | {_number(r.gh_at_90(), 1)} | "
            + " | ".join(_number(v, 1) for v in r.gh_by_elevation())
            + f" | {r.gh_force_bw[k]:.1f} ({r.elevation_deg[k]:.0f}°) |"
        )
    return lines


def rhythm_rows(runs: list[Run]) -> list[str]:
    angles = [c.removesuffix("_deg") for c in GIRDLE_COLUMNS]
    lines = [
        "| trial | rhythm fitted on it | " + " | ".join(a.replace("_", " ") for a in angles) + " |",
        "|---|---|" + "---|" * len(angles),
    ]
    for r in runs:
        lines.append(
            f"| {r.trial} | {'no (held out)' if r.trial in HELD_OUT else 'yes'} | "
            + " | ".join(f"{r.girdle_rms_deg[a]:.1f}" for a in angles)
            + " |"
        )
    return lines


def muscle_rows(runs: dict[str, Run]) -> list[str]:
    """One trial's comparison per mapped element, a column group per girdle in ``runs``."""
    girdles = list(runs)
    head = (
        "| element | reference muscles | "
        + " | ".join(f"r ({g})" for g in girdles)
        + " | peak, reference | "
        + " | ".join(f"peak ({g}), ratio" for g in girdles)
        + " |"
    )
    lines = [head, "|---|---|" + "---|" * (2 * len(girdles) + 1)]
    sources = element_sources()
    first = runs[girdles[0]].muscles
    for element in first.index:
        peaks = [
            f"{runs[g].muscles.at[element, 'peak_model']:.3f}, {_number(runs[g].muscles.at[element, 'ratio'])}"
            for g in girdles
        ]
        lines.append(
            f"| {element} | {' + '.join(sources[element])} | "
            + " | ".join(_number(runs[g].muscles.at[element, "r"]) for g in girdles)
            + f" | {first.at[element, 'peak_reference']:.3f} | "
            + " | ".join(peaks)
            + " |"
        )
    return lines


def check_rows(runs: list[Run]) -> list[str]:
    lines = ["| options | girdle | largest equilibrium residual (N) | frames beyond capacity |", "|---|---|---|---|"]
    for (variant, girdle), group in _groups(runs, lambda r: (r.variant, r.girdle)).items():
        lines.append(
            f"| {variant} | {girdle} | {max(r.residual_N for r in group):.1e} | "
            f"{sum(r.capacity_exceeded for r in group)} |"
        )
    return lines


def variant_rows(runs: list[Run]) -> list[str]:
    """The options' effect on the abduction and flexion trials: per variant and girdle, the GH force at 90 deg
    abduction, the correlation targets met and the peak ratios."""
    lines = [
        "| options | girdle | GH force at 90° abduction (%BW) | r targets met (trials × elements) | anterior deltoid "
        "peak ratio (FLX) | supraspinatus peak ratio (ABD, FLX) |",
        "|---|---|---|---|---|---|",
    ]
    elevating = [r for r in runs if r.motion in ("ABD", "FLX")]
    for (variant, girdle), group in _groups(elevating, lambda r: (r.variant, r.girdle)).items():
        t = targets(group)
        r_targets = [ok for target in t[: len(CORRELATION_ELEMENTS)] for _, _, ok in target.values]
        ratio = lambda name, motions, group=group: ", ".join(
            _number(r.muscles.at[name, "ratio"]) for r in group if r.motion in motions
        )
        at_90 = ", ".join(_number(r.gh_at_90(), 1) for r in group if r.motion == "ABD")
        lines.append(
            f"| {variant} | {girdle} | {at_90} | {sum(r_targets)} of {len(r_targets)} | {ratio('anterior_deltoid', ('FLX',))} | "
            f"{ratio('supraspinatus', ('ABD', 'FLX'))} |"
        )
    return lines


def _groups(runs, key) -> dict:
    out: dict = {}
    for r in runs:
        out.setdefault(key(r), []).append(r)
    return out


def trial_section(trial: str, runs: dict[str, Run]) -> list[str]:
    """What the document says about one trial (the test finds these lines in it)."""
    return [f"### {trial}" + (" (held out)" if trial in HELD_OUT else ""), "", *muscle_rows(runs), ""]


def target_sets(runs: list[Run]) -> dict[str, list[Target]]:
    """The targets per girdle on repetitions 01-02 and, apart, on 03 (default options)."""
    default = [r for r in runs if r.variant == DEFAULT]
    return {
        f"{label}, {girdle}": targets([r for r in default if r.girdle == girdle and (r.trial in HELD_OUT) == held])
        for girdle in GIRDLES
        if any(r.girdle == girdle for r in default)
        for label, held in (("01–02", False), ("03 (held out)", True))
    }


def document_block(estimate: SubjectEstimate, runs: list[Run]) -> str:
    """The generated part of docs/validation.md."""
    default = [r for r in runs if r.variant == DEFAULT]
    by_set = target_sets(runs)
    lines = [
        BEGIN,
        "",
        "### Subject",
        "",
        *subject_rows(estimate),
        "",
        "### Targets",
        "",
        "✗ marks a trial that misses; r is Pearson's correlation of the activation over the trial with the "
        "reference's; – an element silent throughout (r undefined).",
        "",
        *target_rows(by_set),
        "",
        "### GH force (%BW) against humerothoracic elevation",
        "",
        f"Medians over the frames in each elevation bin; at 90°: {AT_90_WINDOW[0]:g}–{AT_90_WINDOW[1]:g}°.",
        "",
        *gh_rows(default),
        "",
        "### Girdle: the model's minus the measured, RMS (deg)",
        "",
        *rhythm_rows([r for r in default if r.girdle == "rhythm"]),
        "",
    ]
    measured = [v for r in default if r.girdle == "measured" for v in r.girdle_rms_deg.values()]
    if measured:
        lines += [
            f"With the measured girdle the model's girdle is the measured one after the recording's low-pass: "
            f"{max(measured):.2f}° RMS at most.",
            "",
        ]
    if any(r.variant != DEFAULT for r in runs):
        lines += [
            "### Other options",
            "",
            "The abduction and flexion trials rerun with tighter stability cones "
            "(multiplier θ of the dislocation ratios), with the ligaments free to carry load, and with the "
            "recording low-passed at 3 Hz as the reference solver does (default 6 Hz).",
            "",
            *variant_rows(runs),
            "",
        ]
    lines += [
        "### Checks",
        "",
        *check_rows(runs),
        "",
        "### Per trial",
        "",
        "Activation: force over maximum force (the model), the solver's activation (the reference); a merged "
        "element against its sources' mean weighted by their maximum forces. Peaks: the model's, and its "
        "ratio to the reference's.",
        "",
    ]
    for trial, group in _groups(default, lambda r: r.trial).items():
        lines += trial_section(trial, {r.girdle: r for r in group})
    return "\n".join(lines + [END])


def write_document(path: pathlib.Path, block: str) -> None:
    """Put the generated block between the markers of ``path`` (a new file holds the block alone)."""
    if path.exists() and BEGIN in path.read_text():
        head, rest = path.read_text().split(BEGIN)
        path.write_text(head + block + rest.split(END)[1])
    else:
        path.write_text("# Validation against measured motion\n\n" + block + "\n")


# ---- figures -------------------------------------------------------------------------------------------------


def plot_gh_force(runs: list[Run], path: pathlib.Path) -> None:
    """GH force (%BW) against elevation in abduction and flexion, every repetition, both girdles, with the
    target at 90 deg abduction."""
    from matplotlib.patches import Rectangle

    from shoulder_fmu.studies.common import figure

    fig, axes = figure(11, 4.6, 1, 2)
    colours = {"01": "tab:blue", "02": "tab:green", "03": "tab:red"}
    for ax, motion in zip(axes[0], ("ABD", "FLX")):
        for r in runs:
            if r.motion == motion and r.variant == DEFAULT:
                ax.plot(
                    r.elevation_deg,
                    r.gh_force_bw,
                    "-" if r.girdle == "rhythm" else "--",
                    lw=0.9,
                    color=colours[r.trial[-2:]],
                    label=f"{r.trial}, {r.girdle} girdle",
                )
        if motion == "ABD":
            lo, hi = GH_AT_90_BW
            ax.add_patch(
                Rectangle(
                    (AT_90_WINDOW[0], lo),
                    AT_90_WINDOW[1] - AT_90_WINDOW[0],
                    hi - lo,
                    color="0.4",
                    alpha=0.35,
                    lw=0,
                    label=f"target at 90°: {lo:g}–{hi:g} %BW (in vivo about 80–100 %BW,\nBergmann et al. 2011)",
                )
            )
        ax.set_title(f"{MOTIONS[motion]}, unloaded", fontsize=10)
        ax.set_xlabel("humerothoracic elevation (deg)", fontsize=9)
        ax.set_ylabel("GH force (% body weight)", fontsize=9)
        ax.set_xlim(0, 160)
        ax.set_ylim(0, 130)
        ax.legend(fontsize=6.5, loc="upper left", ncol=2)
    fig.suptitle(
        "GH contact force of the model on the measured trials of one subject (data: Belli et al. 2023)", fontsize=10
    )
    fig.savefig(path, dpi=110)


def plot_activations(runs: list[Run], trial: str, path: pathlib.Path) -> None:
    """The target elements' activation over one trial: the reference and the model with both girdles."""
    from shoulder_fmu.studies.common import figure

    chosen = {r.girdle: r for r in runs if r.trial == trial and r.variant == DEFAULT}
    fig, axes = figure(12, 8.5, 4, 4)
    first = next(iter(chosen.values()))
    for ax, element in zip(axes.flat, CORRELATION_ELEMENTS):
        ax.plot(first.time_s, first.reference[element], color="black", lw=1.2, label="reference (RMR solver)")
        for girdle, r in chosen.items():
            ax.plot(
                r.time_s,
                r.activation[element],
                "-" if girdle == "rhythm" else "--",
                lw=0.9,
                color="tab:blue" if girdle == "rhythm" else "tab:orange",
                label=f"model, {girdle} girdle",
            )
        rs = ", ".join(f"{_number(r.muscles.at[element, 'r'])}" for r in chosen.values())
        ax.set_title(f"{element.replace('_', ' ')} (r {rs})", fontsize=8)
        ax.set_ylim(bottom=0)
    for ax in axes.flat[len(CORRELATION_ELEMENTS) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)", fontsize=8)
    axes[0, 0].legend(fontsize=6.5)
    fig.suptitle(
        f"{trial}: activation over time (model: force over maximum force; reference: RMR solver); "
        f"r with the rhythm, the measured girdle",
        fontsize=10,
    )
    fig.savefig(path, dpi=100)


# ---- the command -----------------------------------------------------------------------------------------------

FIGURE_TRIALS = HELD_OUT[:2]  # abduction and flexion held out


@dataclasses.dataclass
class Validation:
    estimate: SubjectEstimate
    runs: list[Run]
    targets: dict[str, list[Target]]
    document: pathlib.Path
    figures: list[pathlib.Path]


def validate(repo: pathlib.Path, figures: bool = True, log=print) -> Validation:
    """Rerun the validation from ``repo``/data and rewrite ``repo``/docs/validation.md (its generated part) and
    its figures."""
    data = repo / "data"
    model = Model(data / SUBJECT_MODEL)
    estimate = estimate_subject(model)
    log(f"subject (estimate): {estimate.subject.label}")
    runs = []
    for k, name in enumerate(TRIALS, 1):
        trial = load_trial(data, name, model)
        variants = (DEFAULT, *VARIANTS) if name[:3] in ("ABD", "FLX") else (DEFAULT,)
        for variant in variants:
            runs += [run_trial(trial, estimate.subject, g, variant) for g in GIRDLES]
        log(f"trial {k} of {len(TRIALS)}: {name}, {len(trial.task)} frames")
    docs = repo / "docs"
    document = docs / "validation.md"
    write_document(document, document_block(estimate, runs))
    pictures = []
    if figures:
        pictures.append(docs / "validation_gh_force.png")
        plot_gh_force(runs, pictures[-1])
        for trial in FIGURE_TRIALS:
            pictures.append(docs / f"validation_{trial}.png")
            plot_activations(runs, trial, pictures[-1])
    return Validation(estimate, runs, target_sets(runs), document, pictures)
