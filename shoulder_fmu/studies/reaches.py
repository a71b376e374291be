"""Study 2 (the paper's §2.5.2, figure 3): forward reaches in the sagittal plane held 3 s, with hand loads of 0,
25 and 50 % of the subject's extended-arm shoulder flexion strength; dynamic against static shoulder moments.

The seed analysed recorded reaches; we simulate them. The arm is raised from hanging to horizontal in front
(plane of elevation 90°, humeral rotation neutral, elbow straight), held, and lowered along minimum-jerk
profiles (Flash & Hogan 1985). The simulated motion is smooth already, so it is differentiated without the
recordings' 6 Hz low-pass (``Options(filter_cutoff_hz=None)``; central differences, seed eqs. 1-2). The hand load is
the held weight, a constant downward force, as the seed's force input."""

from __future__ import annotations

import pathlib

import numpy as np
import pandas as pd

from shoulder_fmu.analysis import analyze
from shoulder_fmu.model import Options
from shoulder_fmu.motion import central_differences, sample_interval
from shoulder_fmu.studies.common import (
    COLOURS,
    MOMENT_COLUMNS,
    STATIC_MOMENT_COLUMNS,
    Finding,
    figure,
    moment_magnitude,
    names,
    posture_row,
    save,
    write_csv,
)
from shoulder_fmu.subject import Subject

NAME = "reaches"
TITLE = "Dynamic sagittal reaches with a 3 s hold (the paper's §2.5.2, figure 3)"
SUBJECT = "50M"
LOAD_FRACTIONS = (0.0, 0.25, 0.5)
RATE_HZ = 100.0
#: (phase, duration s): rest, raise, hold (the seed's 3 s), lower, rest. The movement time is an ESTIMATE: about
#: 1 s for a comfortable unconstrained reach of the arm's length; inertial moments scale with 1/T^2.
PHASES = (("rest", 0.5), ("launch", 1.0), ("hold", 3.0), ("return", 1.0), ("rest", 0.5))
#: The reach: plane of elevation 90 deg (forward), axial rotation -90 deg (the neutral rotation of the hanging arm
#: carried into the forward plane: thumb up at the end), elbow straight; elevation 0 -> 90 deg.
PLANE_DEG, AXIAL_DEG, ELEVATION_DEG = 90.0, -90.0, 90.0


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """Flash & Hogan (1985): position fraction 10 s^3 - 15 s^4 + 6 s^5 of normalised time s in [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def reach_task(hand_load_N: float, rate_hz: float = RATE_HZ) -> pd.DataFrame:
    """The reach as a task table, with a ``phase`` column (rest, launch, hold, return)."""
    n = int(round(sum(d for _, d in PHASES) * rate_hz)) + 1
    t = np.arange(n) / rate_hz
    elevation = np.zeros(n)
    phase = np.empty(n, dtype=object)
    start = 0.0
    for name, duration in PHASES:
        inside = (t >= start - 1e-9) & (t < start + duration - 1e-9)
        phase[inside] = name
        s = (t - start) / duration
        if name == "launch":
            elevation[inside] = ELEVATION_DEG * minimum_jerk(s[inside])
        elif name == "hold":
            elevation[inside] = ELEVATION_DEG
        elif name == "return":
            elevation[inside] = ELEVATION_DEG * (1 - minimum_jerk(s[inside]))
        start += duration
    phase[t >= start - 1e-9] = PHASES[-1][0]
    rows = [
        posture_row(
            ti,
            shoulder_plane_of_elevation_deg=PLANE_DEG,
            shoulder_elevation_deg=e,
            shoulder_axial_rotation_deg=AXIAL_DEG,
            hand_force_z_N=-hand_load_N,
        )
        for ti, e in zip(t, elevation)
    ]
    task = pd.DataFrame(rows)
    task.insert(1, "phase", phase)
    return task


def held_posture_task(hand_load_N: float) -> pd.DataFrame:
    """The held posture (arm forward and horizontal) as one static frame."""
    return pd.DataFrame(
        [
            posture_row(
                shoulder_plane_of_elevation_deg=PLANE_DEG,
                shoulder_elevation_deg=ELEVATION_DEG,
                shoulder_axial_rotation_deg=AXIAL_DEG,
                hand_force_z_N=-hand_load_N,
            )
        ]
    )


def flexion_strength(
    subject: Subject, tolerance_N: float = 0.05, upper_N: float = 2000.0
) -> tuple[float, pd.DataFrame]:
    """Extended-arm shoulder flexion strength: the largest downward hand load the muscles hold at the held posture
    (arm forward, horizontal, elbow straight; static) without exceeding any element's capacity, by bisection
    (``capacity_exceeded`` is monotone in the load). Returns it and the result row at that load."""
    options = Options(dynamics=False)

    def exceeded(load):
        result = analyze(held_posture_task(load), subject, options, source="strength")
        return bool(result["capacity_exceeded"].iloc[0]), result

    low, high = 0.0, upper_N
    if exceeded(low)[0] or not exceeded(high)[0]:
        raise RuntimeError(f"the strength of {subject.label} is not within 0-{upper_N:g} N")
    while high - low > tolerance_N:
        mid = 0.5 * (low + high)
        low, high = (low, mid) if exceeded(mid)[0] else (mid, high)
    return low, exceeded(low)[1]


def run(subject_code: str = SUBJECT, fractions=LOAD_FRACTIONS, rate_hz: float = RATE_HZ) -> dict[str, pd.DataFrame]:
    """Tables: ``reaches_strength`` (the strength and what limits it), ``reaches`` (every frame of every reach:
    load, phase, posture, dynamic and static shoulder moments, GH force, and the dynamic moment with the held mass's
    inertia, ``shoulder_moment_load_inertia_*``) and ``reaches_phases`` (per load and phase:
    mean and peak dynamic-minus-static moment, mean static moment and the dynamic share)."""
    subject = Subject.percentile(subject_code)
    strength, at_strength = flexion_strength(subject)
    activation = at_strength[[c for c in at_strength.columns if c.startswith("activation_")]].iloc[0]
    limiting = [c.removeprefix("activation_") for c, v in activation.items() if v >= 0.999]
    strength_table = pd.DataFrame(
        [
            {
                "subject": subject_code,
                "strength_N": strength,
                "shoulder_moment_Nm": float(moment_magnitude(at_strength)[0]),
                "elbow_moment_Nm": float(
                    np.linalg.norm(at_strength[[f"elbow_moment_{a}_Nm" for a in "xyz"]].to_numpy())
                ),
                "limiting_elements": ";".join(limiting),
            }
        ]
    )
    frames = []
    for fraction in fractions:
        load = fraction * strength
        task = reach_task(load, rate_hz)
        options = Options(dynamics=True, filter_cutoff_hz=None)
        result = analyze(task.drop(columns="phase"), subject, options, source=f"reach {fraction:.0%}")
        # the anterior deltoid: the prime mover of flexion, which must work while the arm is held forward
        keep = [
            "time_s",
            *MOMENT_COLUMNS,
            *STATIC_MOMENT_COLUMNS,
            "gh_force_N",
            "capacity_exceeded",
            "activation_anterior_deltoid",
        ]
        frame = result[keep].copy()
        # sensitivity: the held mass's own inertia at the hand, -m a_grip (a_grip by the seed's eq. 2)
        with_inertia = analyze(
            with_load_inertia(task.drop(columns="phase"), result, load),
            subject,
            options,
            source=f"reach {fraction:.0%} with the load's inertia",
        )
        for a in "xyz":
            frame[f"shoulder_moment_load_inertia_{a}_Nm"] = with_inertia[f"shoulder_moment_{a}_Nm"]
        frame.insert(0, "load_fraction", fraction)
        frame.insert(1, "hand_load_N", load)
        frame.insert(3, "phase", task["phase"].to_numpy())
        frame.insert(4, "shoulder_elevation_deg", task["shoulder_elevation_deg"].to_numpy())
        frames.append(frame)
    reaches = pd.concat(frames, ignore_index=True)
    return {"reaches_strength": strength_table, "reaches": reaches, "reaches_phases": phase_summary(reaches)}


def with_load_inertia(task: pd.DataFrame, result: pd.DataFrame, load_N: float, gravity: float = 9.81) -> pd.DataFrame:
    """The task with the hand force of a held mass m = load / g that moves with the grip centre: m (-g z - a)."""
    grip = result[[f"grip_position_{a}_m" for a in "xyz"]].to_numpy()
    _, acceleration = central_differences(grip, sample_interval(result["time_s"].to_numpy()))
    task = task.copy()
    for k, a in enumerate("xyz"):
        task[f"hand_force_{a}_N"] = task[f"hand_force_{a}_N"] - load_N / gravity * acceleration[:, k]
    return task


def phase_summary(reaches: pd.DataFrame) -> pd.DataFrame:
    """Per load fraction and phase (launch, hold, return, and the whole reach): mean and peak |M_dyn - M_static|,
    mean |M_static|, the dynamic share (mean difference over mean static moment, %; also with the held mass's
    inertia, ``dynamic_share_load_inertia_pct``) and the time integrals of the
    dynamic and static moment about the lateral axis, M_x (the seed's figure 3: the integrated moment stays the
    same)."""
    rows = []
    for fraction, trial in reaches.groupby("load_fraction", sort=True):
        dt = float(np.median(np.diff(trial["time_s"])))
        diff = np.linalg.norm(trial[MOMENT_COLUMNS].to_numpy() - trial[STATIC_MOMENT_COLUMNS].to_numpy(), axis=1)
        inertia = [f"shoulder_moment_load_inertia_{a}_Nm" for a in "xyz"]
        diff_inertia = np.linalg.norm(trial[inertia].to_numpy() - trial[STATIC_MOMENT_COLUMNS].to_numpy(), axis=1)
        static = moment_magnitude(trial, static=True)
        mx, mx_static = trial["shoulder_moment_x_Nm"].to_numpy(), trial["shoulder_static_moment_x_Nm"].to_numpy()
        for phase in ("launch", "hold", "return", "all"):
            k = np.ones(len(trial), bool) if phase == "all" else (trial["phase"] == phase).to_numpy()
            rows.append(
                {
                    "load_fraction": fraction,
                    "hand_load_N": trial["hand_load_N"].iloc[0],
                    "phase": phase,
                    "duration_s": k.sum() * dt,
                    "mean_difference_Nm": diff[k].mean(),
                    "peak_difference_Nm": diff[k].max(),
                    "mean_static_Nm": static[k].mean(),
                    "dynamic_share_pct": 100 * diff[k].mean() / static[k].mean(),
                    "dynamic_share_load_inertia_pct": 100 * diff_inertia[k].mean() / static[k].mean(),
                    "integral_dynamic_x_Nms": mx[k].sum() * dt,
                    "integral_static_x_Nms": mx_static[k].sum() * dt,
                }
            )
    return pd.DataFrame(rows)


def write_tables(tables, out: pathlib.Path) -> list[pathlib.Path]:
    return [write_csv(tables[k], out / f"{k}.csv") for k in ("reaches_strength", "reaches", "reaches_phases")]


def _shade_phases(ax, trial: pd.DataFrame, labels: bool) -> None:
    for phase, colour in (("launch", "#fbe3c6"), ("return", "#fbe3c6"), ("hold", "#e2eef9")):
        t = trial.loc[trial["phase"] == phase, "time_s"]
        ax.axvspan(t.min(), t.max(), color=colour, linewidth=0, zorder=0)
        if labels:
            ax.text(
                0.5 * (t.min() + t.max()),
                1.02,
                phase,
                transform=ax.get_xaxis_transform(),
                ha="center",
                va="bottom",
                fontsize=7,
                color="#555555",
            )


def figures(tables, out: pathlib.Path) -> list[pathlib.Path]:
    reaches, phases = tables["reaches"], tables["reaches_phases"]
    strength = float(tables["reaches_strength"]["strength_N"].iloc[0])
    fractions = sorted(reaches["load_fraction"].unique())
    fig, axes = figure(
        7.2, 6.6, 1 + len(fractions), 1, sharex=True, gridspec_kw=dict(height_ratios=[0.55] + [1.0] * len(fractions))
    )
    first = reaches[reaches["load_fraction"] == fractions[0]]
    ax = axes[0, 0]
    _shade_phases(ax, first, labels=True)
    ax.plot(first["time_s"], first["shoulder_elevation_deg"], color="black", linewidth=1.4)
    ax.set_ylabel("elevation (°)", fontsize=8)
    ax.set_yticks([0, 45, 90])
    for k, fraction in enumerate(fractions):
        trial = reaches[reaches["load_fraction"] == fraction]
        ax = axes[k + 1, 0]
        _shade_phases(ax, trial, labels=False)
        # -M_x: the moment of weight and inertia that tends to lower the forward arm (flexors must resist it)
        ax.plot(trial["time_s"], -trial["shoulder_static_moment_x_Nm"], color="#D55E00", linewidth=1.6, label="static")
        ax.plot(
            trial["time_s"],
            -trial["shoulder_moment_x_Nm"],
            color="#0072B2",
            linewidth=1.6,
            linestyle=(0, (1.2, 1.2)),
            label="dynamic",
        )
        load = trial["hand_load_N"].iloc[0]
        ax.set_title(f"hand load {fraction:.0%} of flexion strength ({load:.1f} N)", fontsize=9, loc="left")
        ax.set_ylabel("−M_x (N·m)", fontsize=8)
    axes[1, 0].legend(fontsize=7, frameon=False, loc="upper right")
    axes[-1, 0].set_xlabel("time (s)", fontsize=8)
    fig.suptitle(
        f"Sagittal reaches, {SUBJECT}: external shoulder moment about the lateral axis, dynamic vs static\n"
        f"(−M_x > 0 tends to lower the arm; flexion strength {strength:.1f} N at the hand)",
        fontsize=9,
    )
    paths = [save(fig, out / "reaches_moments.png")]

    fig, axes = figure(7.2, 2.9, 1, 3)
    order = ("launch", "hold", "return")
    width = 0.8 / len(fractions)
    share_top = 1.1 * phases[["dynamic_share_pct", "dynamic_share_load_inertia_pct"]].to_numpy().max()
    for ax, column, title, unit in (
        (axes[0, 0], "mean_difference_Nm", "mean |dynamic − static|", "N·m"),
        (axes[0, 1], "dynamic_share_pct", "share of the static moment\n(load as a force)", "%"),
        (axes[0, 2], "dynamic_share_load_inertia_pct", "share of the static moment\nwith the held mass's inertia", "%"),
    ):
        for k, fraction in enumerate(fractions):
            rows = phases[phases["load_fraction"] == fraction].set_index("phase").loc[list(order)]
            x = np.arange(len(order)) + (k - (len(fractions) - 1) / 2) * width
            bars = ax.bar(
                x,
                rows[column],
                width=width * 0.95,
                color=COLOURS[k],
                label=f"{fraction:.0%}",
                hatch=("", "//", "..")[k % 3],
                edgecolor="white",
                linewidth=0.5,
            )
            ax.bar_label(bars, fmt="%.1f" if column == "mean_difference_Nm" else "%.0f", fontsize=6, padding=1)
        ax.set_xticks(np.arange(len(order)), order, fontsize=8)
        ax.set_title(title, fontsize=9)
        ax.set_ylabel(unit, fontsize=8)
        if unit == "%":
            ax.set_ylim(0, share_top)
    axes[0, 0].legend(fontsize=7, frameon=False, title="hand load", title_fontsize=7)
    fig.suptitle("Sagittal reaches: how much the inertial terms change the shoulder moment, by phase", fontsize=9)
    paths.append(save(fig, out / "reaches_dynamic_share.png"))
    return paths


def findings(tables) -> list[Finding]:
    phases = tables["reaches_phases"].set_index(["load_fraction", "phase"])
    strength = tables["reaches_strength"].iloc[0]
    fractions = sorted(tables["reaches"]["load_fraction"].unique())
    out = [
        Finding(
            NAME,
            "Extended-arm shoulder flexion strength (defines the 25 % and 50 % loads)",
            "§2.5.2",
            f"{strength['strength_N']:.1f} N at the hand of the {strength['subject']} ({strength['shoulder_moment_Nm']:.1f} N·m "
            f"at the shoulder, {strength['elbow_moment_Nm']:.1f} N·m at the elbow); the first elements at capacity: "
            + names(strength["limiting_elements"].split(";")),
            "partly",
            "The paper measured its subjects' strength; ours is the model's own (largest load without exceeding any "
            "element's capacity), so it is limited by whichever element saturates first.",
        )
    ]
    ratios = []
    for f in fractions:
        hold = phases.loc[(f, "hold"), "mean_difference_Nm"]
        ratios.append(
            min(phases.loc[(f, "launch"), "mean_difference_Nm"], phases.loc[(f, "return"), "mean_difference_Nm"])
            / max(hold, 1e-12)
        )
    moving = ", ".join(
        f"{f:.0%}: launch {phases.loc[(f, 'launch'), 'mean_difference_Nm']:.2f}, hold "
        f"{phases.loc[(f, 'hold'), 'mean_difference_Nm']:.3f}, return "
        f"{phases.loc[(f, 'return'), 'mean_difference_Nm']:.2f} N·m"
        for f in fractions
    )
    out.append(
        Finding(
            NAME,
            "Dynamics matter most in the launch and return phases and are minimal in the hold",
            "§3.1",
            f"mean |dynamic − static| shoulder moment, {moving}",
            "agrees" if min(ratios) > 10 else "differs",
        )
    )

    def lighter_loads(claim: str, column: str, why: str) -> Finding:
        """Does the dynamic share over the whole reach (the phases' ``column``) fall as the load grows?"""
        shares = [phases.loc[(f, "all"), column] for f in fractions]
        return Finding(
            NAME,
            claim,
            "§3.1",
            "dynamic share over the whole reach "
            + ", ".join(f"{f:.0%} load {s:.1f} %" for f, s in zip(fractions, shares)),
            "agrees" if all(np.diff(shares) < 0) else "differs",
            why,
        )

    out.append(
        lighter_loads(
            "The relative impact of dynamics is larger for lighter loads",
            "dynamic_share_pct",
            "The inertial moment comes from the arm's own segments and barely changes with the load, while the static "
            "moment grows with it. The load enters as a force (its weight), as in the paper; a held mass's own inertia "
            "would add to the dynamic part in proportion to the load.",
        )
    )
    out.append(
        lighter_loads(
            "(sensitivity) The lighter-load finding with the held mass's own inertia at the hand",
            "dynamic_share_load_inertia_pct",
            "The finding rests on the load entering as its weight only. A held mass accelerates with the hand, at the "
            "end of the arm's lever, where inertia weighs more against weight than it does for the arm's own segments "
            "(whose mass lies closer to the shoulder): counted, its inertia makes the dynamic share grow with the load.",
        )
    )
    integrals = [
        (-phases.loc[(f, "all"), "integral_dynamic_x_Nms"], -phases.loc[(f, "all"), "integral_static_x_Nms"])
        for f in fractions
    ]
    worst = max(abs(d - s) / s for d, s in integrals)
    out.append(
        Finding(
            NAME,
            "The integrated shoulder moment is the same with and without the dynamic terms",
            "figure 3 caption",
            "time integral of −M_x over the trial, dynamic vs static: "
            + ", ".join(f"{f:.0%} {d:.1f} vs {s:.1f} N·m·s" for f, (d, s) in zip(fractions, integrals))
            + f" (largest difference {100 * worst:.2f} %)",
            "agrees" if worst < 0.02 else "differs",
            "Between two states of rest the inertial moments integrate to the change of the arm's angular momentum, "
            "zero; what is left comes from the GH centre moving with the shoulder rhythm and the finite differences.",
        )
    )
    return out
