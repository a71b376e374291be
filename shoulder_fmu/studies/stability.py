"""Study 4 (the paper's §2.5.4, figure 6): the stability multiplier theta = 0.4, 0.6, 0.8, 1.0 applied to the
glenoid dislocation ratios, for a forward reach (azimuth 0: the arm horizontal straight ahead) and a diagonal
reach (midway between the sagittal and frontal planes, forward), static, elbow straight.

The seed does not state its reaches' loads; ours hold 25 % of the subject's extended-arm shoulder flexion
strength (study 2's definition), so every theta stays within the muscles' capacity."""

from __future__ import annotations

import pathlib

import numpy as np
import pandas as pd

from shoulder_fmu.analysis import analyze
from shoulder_fmu.model import Options
from shoulder_fmu.studies import reaches
from shoulder_fmu.studies.common import (
    COLOURS,
    FORCE_COLUMNS,
    MUSCLES,
    Finding,
    active,
    forces,
    label,
    names,
    posture_row,
    save,
    write_csv,
)
from shoulder_fmu.subject import Subject

NAME = "stability"
TITLE = "Stability multiplier ϑ on a forward and a diagonal reach (the paper's §2.5.4, figure 6)"
SUBJECT = "50M"
THETAS = (0.4, 0.6, 0.8, 1.0)
LOAD_FRACTION = 0.25
#: reach -> (plane of elevation, axial rotation) in degrees, elevation 90 (horizontal); the axial rotation is the
#: hanging arm's neutral rotation carried into the plane (as in study 2).
REACHES = {"forward": (90.0, -90.0), "diagonal": (45.0, -45.0)}


def run(subject_code: str = SUBJECT, thetas=THETAS, strength_N: float | None = None) -> dict[str, pd.DataFrame]:
    """Table ``stability``: one row per reach and theta: reach, theta, hand_load_N, total muscle force, the
    objective (sum of muscle stress cubed) and the result columns of ``analyze``."""
    subject = Subject.percentile(subject_code)
    if strength_N is None:
        strength_N, _ = reaches.flexion_strength(subject)
    load = LOAD_FRACTION * strength_N
    rows = []
    for reach, (plane, axial) in REACHES.items():
        task = pd.DataFrame(
            [
                posture_row(
                    shoulder_plane_of_elevation_deg=plane,
                    shoulder_elevation_deg=90.0,
                    shoulder_axial_rotation_deg=axial,
                    hand_force_z_N=-load,
                )
            ]
        )
        for theta in thetas:
            result = analyze(
                task,
                subject,
                Options(dynamics=False, stability_multiplier=theta),
                source=f"{reach} reach, theta {theta}",
            )
            head = pd.DataFrame(
                {
                    "reach": [reach],
                    "stability_multiplier": [theta],
                    "hand_load_N": [load],
                    "total_muscle_force_N": [result[FORCE_COLUMNS].to_numpy().sum()],
                }
            )
            rows.append(pd.concat([head, result.drop(columns="time_s")], axis=1))
    return {"stability": pd.concat(rows, ignore_index=True)}


def write_tables(tables, out: pathlib.Path) -> list[pathlib.Path]:
    return [write_csv(tables["stability"], out / "stability.csv")]


def switching(table: pd.DataFrame) -> dict[str, list[str]]:
    """Per reach, the elements active (>= 1 % of capacity) at some theta and inactive at another."""
    out = {}
    for reach, rows in table.groupby("reach", sort=False):
        on = active(rows)
        out[reach] = [m for m in MUSCLES if on[m].any() and not on[m].all()]
    return out


def figures(tables, out: pathlib.Path) -> list[pathlib.Path]:
    table = tables["stability"]
    thetas = sorted(table["stability_multiplier"].unique())
    reaches_ = list(dict.fromkeys(table["reach"]))
    on = active(table)
    shown = [m for m in MUSCLES if on[m].any()]
    load = table["hand_load_N"].iloc[0]
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.2, 7.4), dpi=200, layout="constrained")
    grid = fig.add_gridspec(3, 2, height_ratios=[1.0, 1.0, 0.8])
    width = 0.8 / len(thetas)
    x = np.arange(len(shown))
    top = float(forces(table)[shown].to_numpy().max()) * 1.08
    for k, reach in enumerate(reaches_):
        ax = fig.add_subplot(grid[k, :])
        rows = table[table["reach"] == reach].set_index("stability_multiplier")
        for j, theta in enumerate(thetas):
            ax.bar(
                x + (j - (len(thetas) - 1) / 2) * width,
                rows.loc[theta, [f"muscle_{m}_N" for m in shown]],
                width=width * 0.95,
                color=COLOURS[j],
                label=f"ϑ = {theta:.1f}",
                edgecolor="white",
                linewidth=0.3,
            )
        ax.set_xticks(x, [label(m) for m in shown], rotation=55, ha="right", fontsize=7)
        ax.set_xlim(-0.6, len(shown) - 0.4)
        ax.set_ylim(0, top)
        ax.set_ylabel("force (N)", fontsize=8)
        ax.set_title(f"({'AB'[k]}) {reach} reach", fontsize=9, loc="left")
        ax.grid(True, axis="y", color="#e3e3e3", linewidth=0.6)
        ax.set_axisbelow(True)
        ax.tick_params(axis="y", labelsize=8)
        for side in ("top", "right"):
            ax.spines[side].set_visible(False)
        if k == 0:
            ax.legend(fontsize=7, frameon=False, ncols=len(thetas), loc="upper right")
    for j, (column, title, unit) in enumerate(
        (("total_muscle_force_N", "total muscle force", "N"), ("objective", "objective Σ (f/PCSA)³", "(N/cm²)³"))
    ):
        ax = fig.add_subplot(grid[2, j])
        for k, reach in enumerate(reaches_):
            rows = table[table["reach"] == reach]
            ax.plot(
                rows["stability_multiplier"],
                rows[column],
                color=("black", "#777777")[k],
                linestyle=("-", "--")[k],
                marker=("o", "s")[k],
                markersize=4,
                linewidth=1.4,
                label=reach,
            )
        ax.set_xticks(thetas)
        ax.set_xlabel("stability multiplier ϑ", fontsize=8)
        ax.set_ylabel(unit, fontsize=8)
        ax.set_title(title, fontsize=9)
        if column == "objective":
            ax.set_yscale("log")
        ax.grid(True, color="#e3e3e3", linewidth=0.6)
        ax.tick_params(labelsize=8)
        for side in ("top", "right"):
            ax.spines[side].set_visible(False)
        ax.legend(fontsize=7, frameon=False)
    fig.suptitle(
        f"Stability multiplier, {SUBJECT}, arm horizontal, elbow straight, {load:.1f} N in the hand: "
        "muscle forces\n(elements at ≥ 1 % of capacity in some case)",
        fontsize=9,
    )
    return [save(fig, out / "stability_muscles.png")]


def findings(tables) -> list[Finding]:
    table = tables["stability"]
    out = []
    rises, growth = [], {}
    for reach, rows in table.groupby("reach", sort=False):
        rows = rows.sort_values("stability_multiplier")
        total = rows["total_muscle_force_N"].to_numpy()
        objective = rows["objective"].to_numpy()
        rises.append(bool(np.all(np.diff(total) < 0) and np.all(np.diff(objective) <= 1e-9 * objective[:-1])))
        growth[reach] = (total[0], total[-1], objective[0] / objective[-1])
    thetas = sorted(table["stability_multiplier"].unique())
    out.append(
        Finding(
            NAME,
            "A more restrictive stability requirement (lower ϑ) raises the muscle loads",
            "§3.4",
            f"total muscle force from ϑ = {thetas[-1]:.1f} to {thetas[0]:.1f}: "
            + ", ".join(f"{r} {b:.0f} → {a:.0f} N (objective ×{o:.1f})" for r, (a, b, o) in growth.items()),
            "agrees" if all(rises) else "differs",
            "The objective cannot fall as ϑ falls (a smaller cone only removes solutions); the total force is not bound "
            "to rise, but does here in both postures.",
        )
    )
    relative = {r: a / b for r, (a, b, _) in growth.items()}
    more = max(relative, key=relative.get)
    out.append(
        Finding(
            NAME,
            "The effect is more pronounced for the forward reach",
            "figure 6 caption",
            ", ".join(f"{r}: total force ×{v:.2f} from ϑ = 1.0 to 0.4" for r, v in relative.items()),
            "agrees" if more == "forward" else "differs",
        )
    )
    switched = switching(table)
    out.append(
        Finding(
            NAME,
            "Muscle switching occurs with the level of stability control and varies across postures",
            "§3.4",
            "; ".join(f"{r}: {names(m)} switch on or off" for r, m in switched.items()),
            "agrees" if all(switched.values()) and len({tuple(v) for v in switched.values()}) > 1 else "differs",
        )
    )
    return out
