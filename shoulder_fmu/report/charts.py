"""The report's charts (matplotlib, no display): each function takes a result table and the task's axis (what
varies over its frames: time, the hand load of a sweep, or the frame index) and returns PNG bytes, or None when
the table lacks the columns it needs. Styled for print: black text, line styles that survive greyscale."""

from __future__ import annotations

import io

import numpy as np
import pandas as pd

from shoulder_fmu.report.summary import ACTIVATION_COLUMNS, TaskAxis, display_name

DPI = 200
WIDTH_IN = 7.0
DYNAMIC = dict(color="#1f4e9c", linestyle="-", linewidth=1.6)
STATIC = dict(color="#d9822b", linestyle="--", linewidth=1.6)
AXES = "xyz"
AXIS_WORDS = {"x": "x (right)", "y": "y (forward)", "z": "z (up)"}


def _figure(rows: int, cols: int, height_in: float):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(WIDTH_IN, height_in), dpi=DPI, layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax in axes.flat:
        ax.grid(True, color="#dddddd", linewidth=0.6)
        ax.tick_params(labelsize=8)
    return fig, axes


def _png(fig) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI)
    return buffer.getvalue()


#: A chart is WIDTH_IN x DPI = 1,400 pixels wide: a series of more points is drawn as its lowest and highest value
#: in each of ENVELOPE_BINS consecutive runs of points, in their order, which is what the line through all of them
#: shows at that width (a whole shift has millions of frames; matplotlib would hold and draw every one).
ENVELOPE_BINS = 2 * int(WIDTH_IN * DPI)


def envelope(x, y, bins: int = ENVELOPE_BINS) -> tuple[np.ndarray, np.ndarray]:
    """The points of (x, y) that draw the same line at ``bins`` bins across: each bin's minimum and maximum and its
    first NaN (a gap: unsolved frames stay a break in the line), in their order, the last, shorter bin whole. A
    series of up to 2 x bins points is returned as it is."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    size = -(-len(x) // bins)  # points per bin
    if len(x) <= 2 * bins:
        return x, y
    full = len(x) // size * size
    rows = y[:full].reshape(-1, size)
    missing = np.isnan(rows)
    low = np.where(missing, np.inf, rows).argmin(axis=1)
    high = np.where(missing, -np.inf, rows).argmax(axis=1)
    gap = np.where(missing.any(axis=1), missing.argmax(axis=1), high)
    start = np.arange(len(rows))[:, None] * size
    picked = (start + np.sort(np.stack([low, high, gap], axis=1), axis=1)).ravel()
    picked = picked[np.r_[True, np.diff(picked) > 0]]  # a point picked twice (the maximum, no gap) once
    keep = np.concatenate([picked, np.arange(full, len(x))])
    return x[keep], y[keep]


def _plot(ax, x, y, style, label=None):
    """A line with markers at every point of a short series, or at every twelfth of a long one when ``style``
    names a marker (to tell lines apart in greyscale); a long series is drawn through its envelope."""
    x, y = envelope(x, y)
    style = {"marker": "o" if len(x) <= 30 else None, "markersize": 3, **style}
    if style["marker"] and len(x) > 30:
        style["markevery"] = max(1, len(x) // 12)
    ax.plot(x, y, label=label, **style)


def _x_axis(ax, axis: TaskAxis) -> None:
    ax.set_xlabel(axis.label, fontsize=8)
    if axis.kind == "frame":
        from matplotlib.ticker import MaxNLocator

        ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def _min_span(ax, span: float) -> None:
    """Show at least ``span`` on the y axis, so round-off around a constant reads as a flat line."""
    low, high = ax.get_ylim()
    if high - low < span:
        middle = 0.5 * (low + high)
        ax.set_ylim(middle - span / 2, middle + span / 2)


def _has(result: pd.DataFrame, columns) -> bool:
    return set(columns) <= set(result.columns)


def moments(result: pd.DataFrame, axis: TaskAxis, joint: str = "shoulder") -> bytes | None:
    """External moment at the joint, dynamic (with inertia) against static, per global axis and magnitude."""
    dynamic = [f"{joint}_moment_{a}_Nm" for a in AXES]
    static = [f"{joint}_static_moment_{a}_Nm" for a in AXES]
    if not _has(result, dynamic + static):
        return None
    x = axis.values
    fig, axes = _figure(2, 2, 4.6)
    d, s = result[dynamic].to_numpy(), result[static].to_numpy()
    series = [(f"{AXIS_WORDS[a]}", d[:, k], s[:, k]) for k, a in enumerate(AXES)]
    series.append(("magnitude", np.linalg.norm(d, axis=1), np.linalg.norm(s, axis=1)))
    for ax, (title, yd, ys) in zip(axes.flat, series):
        _plot(ax, x, yd, DYNAMIC, "dynamic")
        _plot(ax, x, ys, STATIC, "static")
        _min_span(ax, 1.0)
        ax.set_title(f"{joint} moment, {title}", fontsize=9)
        ax.set_ylabel("N·m", fontsize=8)
        _x_axis(ax, axis)
    axes[0, 0].legend(fontsize=8, frameon=False)
    return _png(fig)


def glenohumeral(result: pd.DataFrame, axis: TaskAxis) -> bytes | None:
    """GH contact force (magnitude and its compression into the glenoid) and the stability margin."""
    if not _has(result, ["gh_force_N", "gh_stability_margin"]):
        return None
    x = axis.values
    fig, axes = _figure(1, 2, 2.6)
    ax = axes[0, 0]
    _plot(ax, x, result["gh_force_N"], dict(color="black", linestyle="-", linewidth=1.6), "magnitude")
    if "gh_compression_N" in result.columns:
        _plot(ax, x, result["gh_compression_N"], dict(color="#777777", linestyle=":", linewidth=1.6), "compression")
    _min_span(ax, 10.0)
    ax.set_title("GH contact force (humerus on glenoid)", fontsize=9)
    ax.set_ylabel("N", fontsize=8)
    _x_axis(ax, axis)
    ax.legend(fontsize=8, frameon=False)
    ax = axes[0, 1]
    margin = result["gh_stability_margin"].to_numpy()
    _plot(ax, x, margin, dict(color="#1b7a3a", linestyle="-", linewidth=1.6))
    low = min(-0.1, float(margin.min()) - 0.05)
    ax.axhspan(low, 0.0, color="#f4c7c3", alpha=0.6, linewidth=0)
    ax.axhline(0.0, color="#b03a2e", linewidth=0.9)
    ax.text(0.02, 0.04, "outside the stability cone", transform=ax.transAxes, fontsize=7, color="#b03a2e")
    ax.set_ylim(low, max(1.05, float(margin.max()) + 0.05))
    ax.set_title("GH stability margin", fontsize=9)
    _x_axis(ax, axis)
    return _png(fig)


def girdle_forces(result: pd.DataFrame, axis: TaskAxis) -> bytes | None:
    """SC and AC joint contact forces (magnitudes and components) and the scapulothoracic contact forces."""
    sc, ac = [f"sc_force_{a}_N" for a in AXES], [f"ac_force_{a}_N" for a in AXES]
    if not _has(result, sc + ac):
        return None
    x = axis.values
    fig, axes = _figure(1, 3 if _has(result, ["scapulothoracic_superior_N"]) else 2, 2.9)
    styles = [
        dict(color="#1f4e9c", linestyle="-", linewidth=1.2),
        dict(color="#d9822b", linestyle="--", linewidth=1.2),
        dict(color="#1b7a3a", linestyle="-.", linewidth=1.2),
    ]
    for ax, columns, title in (
        (axes[0, 0], sc, "SC force (clavicle on sternum)"),
        (axes[0, 1], ac, "AC force (scapula on clavicle)"),
    ):
        values = result[columns].to_numpy()
        _plot(ax, x, np.linalg.norm(values, axis=1), dict(color="black", linestyle="-", linewidth=1.8), "magnitude")
        for k, a in enumerate(AXES):
            _plot(ax, x, values[:, k], styles[k], a)
        _min_span(ax, 10.0)
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("N", fontsize=8)
        _x_axis(ax, axis)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=7, frameon=False)
    if axes.shape[1] == 3:
        ax = axes[0, 2]
        for column, style, label in (
            ("scapulothoracic_superior_N", styles[0], "superior angle"),
            ("scapulothoracic_inferior_N", styles[1], "inferior angle"),
        ):
            if column in result.columns:
                _plot(ax, x, result[column], style, label)
        ax.set_title("scapulothoracic contact", fontsize=9)
        ax.set_ylabel("N", fontsize=8)
        _x_axis(ax, axis)
        ax.legend(fontsize=7, frameon=False, loc="best")
    return _png(fig)


def top_activations(result: pd.DataFrame, axis: TaskAxis, count: int = 6, thresholds=None) -> bytes | None:
    """%-of-capacity over the task of the ``count`` elements with the highest peaks, with the peak thresholds."""
    if not _has(result, ACTIVATION_COLUMNS):
        return None
    x = axis.values
    pct = 100.0 * result[ACTIVATION_COLUMNS].to_numpy(dtype=float)
    order = np.argsort(-pct.max(axis=0))[:count]
    fig, axes = _figure(1, 1, 2.8)
    ax = axes[0, 0]
    linestyles = ["-", "--", "-.", ":", "-", "--"]
    colours = ["#1f4e9c", "#d9822b", "#1b7a3a", "#7d3c98", "#b03a2e", "#555555"]
    markers = ["o", "s", "^", "D", "v", "x"]
    for k, i in enumerate(order):
        _plot(
            ax,
            x,
            pct[:, i],
            dict(
                color=colours[k % 6], linestyle=linestyles[k % 6], linewidth=1.4, marker=markers[k % 6], markersize=3.5
            ),
            display_name(ACTIVATION_COLUMNS[i].removeprefix("activation_")),
        )
    if pct.max() > 100.0:
        ax.axhline(100.0, color="black", linewidth=0.9)
        ax.text(x[0], 100.0, " capacity 100 %", fontsize=7, va="bottom")
    if thresholds is not None:
        for value, label in ((thresholds.peak_caution, "peak caution"), (thresholds.peak_high, "peak high")):
            ax.axhline(value, color="#b03a2e", linewidth=0.8, linestyle=(0, (4, 3)))
            ax.text(x[0], value, f" {label} {value:g} %", fontsize=7, color="#b03a2e", va="bottom")
    ax.set_ylabel("% of capacity", fontsize=8)
    _x_axis(ax, axis)
    ax.set_title(f"the {len(order)} most loaded muscle elements", fontsize=9)
    ax.legend(fontsize=7, frameon=False, loc="center left", bbox_to_anchor=(1.0, 0.5))
    return _png(fig)
