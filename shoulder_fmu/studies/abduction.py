"""Study 3 (the paper's §2.5.3, figure 7): unloaded abduction of a 1.78 m, 80 kg man from -90 deg to 60 deg
relative to the arm horizontal to the side (humerothoracic elevation 0-150 deg in the plane of elevation 0, the
frontal plane), 10 deg steps, static, elbow straight, no axial rotation.

The seed compared its predictions with Van der Helm's (1994) model; those curves are not published as numbers,
so we report our own predictions and test the seed's qualitative statements (§3.6)."""

from __future__ import annotations

import pathlib

import numpy as np
import pandas as pd

from shoulder_fmu.analysis import analyze
from shoulder_fmu.model import Options
from shoulder_fmu.studies.common import (
    ACTIVATION_COLUMNS,
    COLOURS,
    MUSCLES,
    Finding,
    active,
    figure,
    forces,
    label,
    names,
    posture_row,
    save,
    write_csv,
)
from shoulder_fmu.subject import Subject

NAME = "abduction"
TITLE = "Unloaded abduction, −90° to 60° from horizontal (the paper's §2.5.3, figure 7)"
SUBJECT = Subject(1.78, 80.0, "male", name="1.78 m, 80 kg male")
ELEVATIONS_DEG = tuple(range(0, 151, 10))
#: The seed's statements (§3.6) in our element names: the primary agonists and two muscles predicted inactive.
#: The seed's "upper trapezius" is the descending part, our trapezius I (to the clavicle) and II (to the acromion,
#: Seth et al.'s TrapeziusScapula_S).
AGONISTS = {"middle deltoid": ("middle_deltoid",), "upper trapezius": ("trapezius_1", "trapezius_2")}
INACTIVE = ("posterior_deltoid", "pectoralis_major_2")
#: An element is a "primary agonist" when it ranks among this many elements by its largest force over the sweep.
PRIMARY_RANK = 5


def run(subject: Subject = SUBJECT, elevations_deg=ELEVATIONS_DEG) -> dict[str, pd.DataFrame]:
    """Table ``abduction``: one row per posture: elevation, abduction from horizontal, then the result columns."""
    task = pd.DataFrame(
        [
            posture_row(k, shoulder_plane_of_elevation_deg=0.0, shoulder_elevation_deg=e)
            for k, e in enumerate(elevations_deg)
        ]
    )
    result = analyze(task, subject, Options(dynamics=False), source="abduction")
    head = pd.DataFrame(
        {
            "shoulder_elevation_deg": task["shoulder_elevation_deg"],
            "abduction_from_horizontal_deg": task["shoulder_elevation_deg"] - 90.0,
        }
    )
    return {"abduction": pd.concat([head, result.drop(columns="time_s")], axis=1)}


def write_tables(tables, out: pathlib.Path) -> list[pathlib.Path]:
    return [write_csv(tables["abduction"], out / "abduction.csv")]


def ranking(table: pd.DataFrame) -> pd.Series:
    """Elements by their largest force over the sweep, largest first (N)."""
    return forces(table).max().sort_values(ascending=False)


def figures(tables, out: pathlib.Path) -> list[pathlib.Path]:
    table = tables["abduction"]
    order = ranking(table)
    shown = list(order.index[:10])
    shown += [m for m in INACTIVE if m not in shown]
    x = table["abduction_from_horizontal_deg"]
    cols = 4
    rows = int(np.ceil(len(shown) / cols))
    fig, axes = figure(7.2, 1.75 * rows + 0.6, rows, cols, sharex=True)
    for ax, m in zip(axes.flat, shown):
        f = table[f"muscle_{m}_N"]
        colour = "#777777" if m in INACTIVE else COLOURS[0]
        ax.plot(x, f, color=colour, marker="o", markersize=2.5, linewidth=1.4)
        ax.set_title(label(m), fontsize=8)
        if m in INACTIVE:
            ax.text(0.5, 0.55, "the paper: inactive", transform=ax.transAxes, ha="center", fontsize=7, color="#555555")
        ax.set_xticks([-90, -45, 0, 45])
        ax.set_xlim(-95, 65)
        top = max(float(f.max()), 10.0)
        ax.set_ylim(-0.04 * top, 1.1 * top)
    for ax in axes.flat[len(shown) :]:
        ax.set_visible(False)
    for ax in axes[:, 0]:
        ax.set_ylabel("force (N)", fontsize=8)
    for ax in axes.flat[len(shown) - cols : len(shown)]:
        ax.xaxis.set_tick_params(labelbottom=True)
        ax.set_xlabel("abduction (°)", fontsize=8)
    fig.suptitle(
        f"Unloaded abduction in the frontal plane, {SUBJECT.name}: muscle forces of the ten most loaded "
        "elements\nand the two the paper predicts inactive; abduction from the arm horizontal (−90°: hanging)",
        fontsize=9,
    )
    paths = [save(fig, out / "abduction_muscles.png")]

    fig, axes = figure(7.2, 2.8, 1, 2)
    ax = axes[0, 0]
    ax.plot(x, table["gh_force_N"], color="black", marker="o", markersize=2.5, linewidth=1.4, label="magnitude")
    ax.plot(x, table["gh_compression_N"], color=COLOURS[1], linestyle="--", linewidth=1.4, label="compression")
    ax.set_title("GH contact force", fontsize=9)
    ax.set_ylabel("N", fontsize=8)
    ax.legend(fontsize=7, frameon=False)
    ax = axes[0, 1]
    pct = 100 * table[ACTIVATION_COLUMNS].to_numpy()
    for k, m in enumerate(order.index[:5]):
        ax.plot(
            x,
            pct[:, MUSCLES.index(m)],
            color=COLOURS[k],
            linestyle=("-", "--", "-.", ":", "-")[k],
            linewidth=1.4,
            label=label(m),
        )
    ax.set_title("% of capacity, five most loaded elements", fontsize=9)
    ax.set_ylabel("% of capacity", fontsize=8)
    ax.legend(fontsize=6.5, frameon=False)
    for ax in axes.flat:
        ax.set_xlabel("abduction from horizontal (°)", fontsize=8)
        ax.set_xticks([-90, -60, -30, 0, 30, 60])
    fig.suptitle(
        f"Unloaded abduction in the frontal plane, {SUBJECT.name}: GH contact force and the most loaded elements",
        fontsize=9,
    )
    paths.append(save(fig, out / "abduction_gh_force.png"))
    return paths


def findings(tables) -> list[Finding]:
    table = tables["abduction"]
    order = ranking(table)
    rank = {m: k + 1 for k, m in enumerate(order.index)}
    out = []
    for name, elements in AGONISTS.items():
        best = min(elements, key=rank.get)
        out.append(
            Finding(
                NAME,
                f"The {name} is a primary agonist",
                "§3.6",
                f"{label(best)} ranks {rank[best]} of {len(MUSCLES)} by its largest force ({order[best]:.0f} N at "
                f"{table.loc[table[f'muscle_{best}_N'].idxmax(), 'abduction_from_horizontal_deg']:.0f}° from horizontal)"
                + (
                    f"; {', '.join(f'{label(e)} ranks {rank[e]} ({order[e]:.0f} N)' for e in elements if e != best)}"
                    if len(elements) > 1
                    else ""
                ),
                "agrees" if rank[best] <= PRIMARY_RANK else "differs",
                ""
                if len(elements) == 1
                else "Most of the upper trapezius force goes through the acromial element "
                "(Seth et al. 2019's TrapeziusScapula_S), little through the clavicular one.",
            )
        )
    on = active(table)
    for m in INACTIVE:
        peak = 100 * table[f"activation_{m}"].max()
        out.append(
            Finding(
                NAME,
                f"The {label(m)} is predicted inactive",
                "§3.6",
                f"largest activation {peak:.2f} % of capacity ({table[f'muscle_{m}_N'].max():.1f} N) over the sweep",
                "agrees" if not on[m].any() else "differs",
            )
        )
    rotator = [
        "supraspinatus",
        "infraspinatus_1",
        "infraspinatus_2",
        "subscapularis_1",
        "subscapularis_2",
        "subscapularis_3",
        "teres_minor",
    ]
    busy = [m for m in order.index[:6] if m not in ("middle_deltoid", "trapezius_1", "trapezius_2")]
    out.append(
        Finding(
            NAME,
            "Other muscles differ from the comparison model (element definitions, specific tension)",
            "§3.6",
            f"besides the agonists the most loaded elements are {names(busy)}; the rotator cuff "
            f"({names([m for m in rotator if on[m].any()])}) is active through the sweep",
            "partly",
            "Our elements come from Seth et al. (2019), not from Dul (1988)/Hogfors as in the paper, and the stability "
            "cone makes the cuff carry compression at every angle; the paper attributes its own differences from Van der "
            "Helm's model to element definitions and specific tension (88 vs 37 N/cm²).",
        )
    )
    return out
