"""Study 1 (the paper's §2.5.1, figure 4): four anthropometries hold 0-100 N with the hand at one point in space.

The hand (grip centre) is 23.5 cm forward, 110 cm up and 20 cm right of the point between the feet; each subject's
posture comes from the model's posture prediction (``shoulder_fmu.posture.reach_posture``), the analysis is static."""

from __future__ import annotations

import pathlib

import numpy as np
import pandas as pd

from shoulder_fmu.analysis import analyze
from shoulder_fmu.model import Options, ShoulderModel
from shoulder_fmu.posture import load_holding_task
from shoulder_fmu.studies.common import (
    COLOURS,
    LINESTYLES,
    MARKERS,
    Finding,
    figure,
    forces,
    label,
    moment_magnitude,
    save,
    write_csv,
)
from shoulder_fmu.subject import Subject

NAME = "load_holding"
TITLE = "Load holding, four anthropometries (the paper's §2.5.1, figure 4)"
SUBJECTS = ("5F", "50F", "50M", "95M")
LOADS_N = (0.0, 20.0, 40.0, 60.0, 80.0, 100.0)
GRIP_M = (0.20, 0.235, 1.10)  # x right, y forward, z up from the point between the feet (seed 2.5.1)
POSTURE_COLUMNS = [
    "shoulder_plane_of_elevation_deg",
    "shoulder_elevation_deg",
    "shoulder_axial_rotation_deg",
    "elbow_flexion_deg",
]
POINTS = ("sc", "ac", "gh", "elbow", "wrist", "grip")


def run(subjects=SUBJECTS, loads_N=LOADS_N) -> dict[str, pd.DataFrame]:
    """Tables: ``load_holding`` (one row per subject and load: subject, its anthropometry, hand_load_N, then the
    result columns of ``analyze``) and ``load_holding_postures`` (one row per subject: the predicted posture,
    the joint centres and the arm's weight)."""
    rows, postures = [], []
    for code in subjects:
        subject = Subject.percentile(code)
        task = load_holding_task(subject, loads_N=loads_N, grip_global_m=GRIP_M)
        result = analyze(task, subject, Options(dynamics=False), source=f"load holding {code}")
        head = pd.DataFrame(
            {
                "subject": code,
                "sex": subject.sex,
                "stature_m": subject.stature_m,
                "mass_kg": subject.mass_kg,
                "hand_load_N": -task["hand_force_z_N"].to_numpy(),
            }
        )
        rows.append(pd.concat([head, result.drop(columns="time_s")], axis=1))
        segments = ShoulderModel(subject).segments()
        posture = {
            "subject": code,
            **{c: task[c].iloc[0] for c in POSTURE_COLUMNS},
            "arm_mass_kg": float(segments["mass_kg"].sum()),
        }
        for p in POINTS:
            for a in "xyz":
                posture[f"{p}_{a}_m"] = result[f"{p}_position_{a}_m"].iloc[0]
        postures.append(posture)
    return {"load_holding": pd.concat(rows, ignore_index=True), "load_holding_postures": pd.DataFrame(postures)}


def write_tables(tables: dict[str, pd.DataFrame], out: pathlib.Path) -> list[pathlib.Path]:
    return [write_csv(tables[k], out / f"{k}.csv") for k in ("load_holding", "load_holding_postures")]


def _subject_styles(codes):
    return {
        c: dict(color=COLOURS[k], linestyle=LINESTYLES[k], marker=MARKERS[k], markersize=4, linewidth=1.5)
        for k, c in enumerate(codes)
    }


def main_muscles(table: pd.DataFrame, count: int = 8) -> list[str]:
    """The ``count`` elements with the largest summed force over all subjects and loads."""
    return list(forces(table).sum().sort_values(ascending=False).index[:count])


def figures(tables: dict[str, pd.DataFrame], out: pathlib.Path) -> list[pathlib.Path]:
    table, postures = tables["load_holding"], tables["load_holding_postures"]
    codes = list(dict.fromkeys(table["subject"]))
    styles = _subject_styles(codes)
    paths = []

    # moments and GH force against the hand load (the seed's figure 4)
    fig, axes = figure(7.2, 5.0, 2, 3)
    panels = [
        ("shoulder_moment_x_Nm", "moment about x (lateral axis)", "N·m"),
        ("shoulder_moment_y_Nm", "moment about y (forward axis)", "N·m"),
        (None, "moment magnitude", "N·m"),
        ("gh_force_N", "GH contact force", "N"),
        ("gh_stability_margin", "GH stability margin", "1: pure compression, 0: on the cone"),
        ("max_activation", "most loaded muscle element", "% of capacity"),
    ]
    for ax, (column, title, unit) in zip(axes.flat, panels):
        for code in codes:
            rows = table[table["subject"] == code]
            if column is None:
                y = moment_magnitude(rows)
            elif column == "max_activation":
                y = 100 * rows[[c for c in rows.columns if c.startswith("activation_")]].max(axis=1)
            else:
                y = rows[column]
            ax.plot(rows["hand_load_N"], y, label=code, **styles[code])
        if column == "max_activation":
            ax.axhline(100, color="#b03a2e", linewidth=0.8)
            ax.text(0, 101, "capacity", fontsize=7, color="#b03a2e", va="bottom")
        ax.set_title(title, fontsize=9)
        ax.set_ylabel(unit, fontsize=8)
        ax.set_xlabel("hand load (N)", fontsize=8)
        ax.set_xticks(LOADS_N)
    axes[0, 0].legend(fontsize=7, frameon=False, title="subject", title_fontsize=7)
    fig.suptitle(
        "Load holding: external shoulder moment (at the GH centre, global axes; the vertical load has none "
        "about z)\nand the GH contact force",
        fontsize=9,
    )
    paths.append(save(fig, out / "load_holding_moments.png"))

    # muscle forces of the most loaded elements
    muscles = main_muscles(table)
    fig, axes = figure(7.2, 4.6, 2, 4, sharex=True)
    for ax, m in zip(axes.flat, muscles):
        for code in codes:
            rows = table[table["subject"] == code]
            ax.plot(rows["hand_load_N"], rows[f"muscle_{m}_N"], label=code, **styles[code])
        ax.set_title(label(m), fontsize=9)
        ax.set_xticks(LOADS_N[::2])
    for ax in axes[:, 0]:
        ax.set_ylabel("force (N)", fontsize=8)
    for ax in axes[-1, :]:
        ax.set_xlabel("hand load (N)", fontsize=8)
    axes[0, 0].legend(fontsize=7, frameon=False)
    fig.suptitle("Load holding: forces of the eight most loaded muscle elements", fontsize=10)
    paths.append(save(fig, out / "load_holding_muscles.png"))

    # the predicted postures, side and front views
    fig, axes = figure(7.2, 4.3, 1, 2)
    for ax, (h, view) in zip(
        axes.flat, (("y", "side view from the right (forward →)"), ("x", "front view, the right arm (right →)"))
    ):
        k = 0 if h == "x" else 1
        for code in codes:
            p = postures[postures["subject"] == code].iloc[0]
            chain = np.array([[p[f"{q}_{a}_m"] for a in "xyz"] for q in POINTS])
            style = styles[code]
            ax.plot(
                chain[:, k],
                chain[:, 2],
                color=style["color"],
                linestyle=style["linestyle"],
                linewidth=1.8,
                label=f"{code}: elevation {p['shoulder_elevation_deg']:.0f}°, elbow {p['elbow_flexion_deg']:.0f}°",
            )
            ax.plot(
                chain[2:4, k],
                chain[2:4, 2],
                linestyle="none",
                marker=style["marker"],
                color=style["color"],
                markersize=4,
            )
        target = GRIP_M[1] if h == "y" else GRIP_M[0]
        ax.plot(
            [target],
            [GRIP_M[2]],
            marker="x",
            color="#b03a2e",
            markersize=9,
            mew=2,
            linestyle="none",
            label="hand (grip centre)",
        )
        ax.axvline(0, color="#aaaaaa", linewidth=0.8, linestyle=":")
        ax.set_aspect("equal")
        ax.set_xlim(-0.3, 0.4)
        ax.set_ylim(0.85, 1.6)
        ax.set_xlabel(f"{h} (m), {'forward' if h == 'y' else 'right'} of the point between the feet", fontsize=8)
        ax.set_ylabel("z (m), up from the floor", fontsize=8)
        ax.set_title(view, fontsize=9)
    axes[0, 1].legend(fontsize=6.5, frameon=False, loc="lower left")
    fig.suptitle(
        "Load holding: predicted postures, SC–AC–GH–elbow–wrist–grip (markers: GH, elbow)\n"
        "trunk upright; dotted: the vertical through the point between the feet",
        fontsize=9,
    )
    paths.append(save(fig, out / "load_holding_postures.png"))
    return paths


def horizontal_lever_m(postures: pd.DataFrame) -> np.ndarray:
    """Horizontal distance from the GH centre to the grip centre per subject: the lever arm of a vertical load."""
    return np.hypot(postures["grip_x_m"] - postures["gh_x_m"], postures["grip_y_m"] - postures["gh_y_m"]).to_numpy()


def findings(tables: dict[str, pd.DataFrame]) -> list[Finding]:
    table, postures = tables["load_holding"], tables["load_holding_postures"]
    codes = list(dict.fromkeys(table["subject"]))
    out = []
    zero = table[table["hand_load_N"] == 0].set_index("subject")
    m0 = moment_magnitude(zero)
    g = 9.81
    weight = postures.set_index("subject")["arm_mass_kg"] * g
    out.append(
        Finding(
            NAME,
            "Never a zero shoulder moment or GH contact force: the arm's weight is always there",
            "§3.2",
            "with no hand load the shoulder moment is "
            + ", ".join(f"{c} {v:.2f} N·m" for c, v in zip(zero.index, m0))
            + " and the GH force "
            + ", ".join(
                f"{c} {zero.loc[c, 'gh_force_N']:.0f} N ({zero.loc[c, 'gh_force_N'] / weight[c]:.1f}× the arm's weight)"
                for c in zero.index
            ),
            "agrees" if (m0 > 0).all() and (zero["gh_force_N"] > weight[zero.index]).all() else "differs",
            f"The moments without load are small because the predicted upper arm hangs nearly vertically "
            f"({postures['shoulder_elevation_deg'].min():.0f}–{postures['shoulder_elevation_deg'].max():.0f}° of "
            "elevation, behind the trunk), so the arm's weight has a short lever arm; the GH force is several times that "
            "weight because the muscles must also press the humeral head into the glenoid to keep the force inside the "
            "stability cone.",
        )
    )
    rising_m, rising_g = [], []
    for code in codes:
        rows = table[table["subject"] == code].sort_values("hand_load_N")
        rising_m.append(bool(np.all(np.diff(moment_magnitude(rows)) > 0)))
        rising_g.append(bool(np.all(np.diff(rows["gh_force_N"].to_numpy()) > 0)))
    top = table[table["hand_load_N"] == table["hand_load_N"].max()].set_index("subject")
    out.append(
        Finding(
            NAME,
            "Shoulder moments and GH force grow with the hand load for every anthropometry",
            "figure 4",
            f"moment magnitude rises with load for {sum(rising_m)} of {len(codes)} subjects, GH force for "
            f"{sum(rising_g)} of {len(codes)}; at {top['hand_load_N'].iloc[0]:.0f} N: "
            + ", ".join(
                f"{c} {v:.1f} N·m / {top.loc[c, 'gh_force_N']:.0f} N" for c, v in zip(top.index, moment_magnitude(top))
            ),
            "agrees" if all(rising_m) and all(rising_g) else "differs",
        )
    )
    spread = moment_magnitude(top)
    lever = horizontal_lever_m(postures)
    exceeded = table[table["capacity_exceeded"] > 0].groupby("subject")["hand_load_N"].min()
    exceeded = exceeded.reindex([c for c in codes if c in exceeded.index])
    never = [c for c in codes if c not in exceeded.index]
    out.append(
        Finding(
            NAME,
            "Anthropometry changes the moments and contact forces (range of values across subjects)",
            "§3.2, figure 4",
            f"at the largest load the moments span {spread.min():.1f}–{spread.max():.1f} N·m and the GH forces "
            f"{top['gh_force_N'].min():.0f}–{top['gh_force_N'].max():.0f} N; "
            + (
                (
                    "capacity is exceeded from "
                    + ", ".join(f"{c} {v:.0f} N" for c, v in exceeded.items())
                    + (f" ({', '.join(never)}: not up to {table['hand_load_N'].max():.0f} N)" if never else "")
                )
                if len(exceeded)
                else f"no element exceeds its capacity up to {table['hand_load_N'].max():.0f} N"
            ),
            "partly",
            "With the hand fixed in space the load's lever arm about the shoulder is the horizontal GH-to-grip distance, "
            f"{100 * lever.min():.1f}–{100 * lever.max():.1f} cm for the {len(codes)} subjects (a taller shoulder is "
            "higher, not further back), so the moments differ little. The differences are in the muscle and contact "
            "forces: the geometry, and so every moment arm, scales with stature while the muscles' cross-sections are "
            "the same for everyone (as in the paper), so a smaller worker needs more force, and a larger share of her "
            "capacity, for the same moment. The paper's postures came from 3DSSPP's posture "
            "prediction, which we do not have; its figure values are not given in the text, so only the direction of "
            "the effects can be compared.",
        )
    )
    return out
