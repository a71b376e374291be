"""The report's charts (matplotlib, no display): each function takes a result's numbers (``report.result.summarise``:
the envelopes of the SERIES it draws and its extremes) and the task's axis (what varies over its frames: time, the
hand load of a sweep, or the frame index) and returns PNG bytes, or None when the table lacks the columns it needs.
Styled for print: black text, line styles that survive greyscale."""

from __future__ import annotations

import io

import numpy as np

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
    fig.clear()  # its drawing's buffers (15 MB a chart) are otherwise kept until the garbage collector runs
    return buffer.getvalue()


#: A chart is WIDTH_IN x DPI = 1,400 pixels wide: a series of more points is drawn as its lowest and highest value
#: in each of ENVELOPE_BINS consecutive runs of points, in their order, which is what the line through all of them
#: shows at that width (a whole shift has millions of frames; matplotlib would hold and draw every one).
ENVELOPE_BINS = 2 * int(WIDTH_IN * DPI)


class Envelope:
    """``envelope`` of a series of ``count`` points that comes in consecutive parts (``add``, in order): the same
    points as of the whole series, holding at most a bin of it."""

    def __init__(self, count: int, bins: int = ENVELOPE_BINS):
        self.size = -(-count // bins) if count > 2 * bins else None  # points per bin; None: every point kept
        self.full = count // self.size * self.size if self.size else 0  # the points in whole bins, then the tail
        self.seen = 0
        self._open = (np.empty(0), np.empty(0))  # the points of a bin not yet complete
        self._kept: list[tuple[np.ndarray, np.ndarray]] = []

    def add(self, x, y) -> None:
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        if self.size is None:
            self._kept.append((x, y))
            return
        binned = max(0, min(len(x), self.full - self.seen))  # of these points, those in whole bins
        self.seen += len(x)
        bx, by = np.concatenate([self._open[0], x[:binned]]), np.concatenate([self._open[1], y[:binned]])
        done = len(bx) // self.size * self.size
        self._open = (bx[done:], by[done:])
        rows = by[:done].reshape(-1, self.size)
        missing = np.isnan(rows)
        low = np.where(missing, np.inf, rows).argmin(axis=1)
        high = np.where(missing, -np.inf, rows).argmax(axis=1)
        gap = np.where(missing.any(axis=1), missing.argmax(axis=1), high)
        start = np.arange(len(rows))[:, None] * self.size
        picked = (start + np.sort(np.stack([low, high, gap], axis=1), axis=1)).ravel()
        picked = picked[np.diff(picked, prepend=-1) > 0]  # a point picked twice (the maximum, no gap) once
        self._kept += [(bx[picked], by[picked]), (x[binned:].copy(), y[binned:].copy())]  # not views of the part

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """The points to draw, of the parts added so far."""
        return tuple(np.concatenate([p[k] for p in self._kept]) if self._kept else np.empty(0) for k in (0, 1))


def envelope(x, y, bins: int = ENVELOPE_BINS) -> tuple[np.ndarray, np.ndarray]:
    """The points of (x, y) that draw the same line at ``bins`` bins across: each bin's minimum and maximum and its
    first NaN (a gap: unsolved frames stay a break in the line), in their order, the last, shorter bin whole. A
    series of up to 2 x bins points is returned as it is."""
    whole = Envelope(len(x), bins)
    whole.add(x, y)
    return whole.points()


def _plot(ax, points, style, label=None):
    """A line through ``points`` (a series' envelope, ``lines``) with markers at every point of a short series, or
    at every twelfth of a long one when ``style`` names a marker (to tell lines apart in greyscale)."""
    x, y = points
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


#: Every series a chart draws, by the result columns it is made of: one column (an activation in % of capacity), or
#: the magnitude of several.
SERIES = [
    *[(c,) for c in ACTIVATION_COLUMNS],
    *[(f"shoulder_{kind}moment_{a}_Nm",) for kind in ("", "static_") for a in AXES],
    *[tuple(f"shoulder_{kind}moment_{a}_Nm" for a in AXES) for kind in ("", "static_")],
    ("gh_force_N",),
    ("gh_compression_N",),
    ("gh_stability_margin",),
    *[(f"{joint}_force_{a}_N",) for joint in ("sc", "ac") for a in AXES],
    *[tuple(f"{joint}_force_{a}_N" for a in AXES) for joint in ("sc", "ac")],
    ("scapulothoracic_superior_N",),
    ("scapulothoracic_inferior_N",),
]


def series(part: dict[str, np.ndarray], columns: tuple[str, ...]) -> np.ndarray:
    """The values of a series of SERIES in a part of the result table (its columns by name)."""
    if len(columns) > 1:
        return np.linalg.norm(np.column_stack([part[c] for c in columns]), axis=1)
    return 100.0 * part[columns[0]] if columns[0].startswith("activation_") else part[columns[0]]


def _has(stats, columns) -> bool:
    return set(columns) <= stats.columns


def moments(stats, axis: TaskAxis) -> bytes | None:
    """External moment at the shoulder, dynamic (with inertia) against static, per global axis and magnitude."""
    dynamic = tuple(f"shoulder_moment_{a}_Nm" for a in AXES)
    static = tuple(f"shoulder_static_moment_{a}_Nm" for a in AXES)
    if not _has(stats, dynamic + static):
        return None
    fig, axes = _figure(2, 2, 4.6)
    series = [(f"{AXIS_WORDS[a]}", (d,), (s,)) for a, d, s in zip(AXES, dynamic, static)]
    series.append(("magnitude", dynamic, static))
    for ax, (title, yd, ys) in zip(axes.flat, series):
        _plot(ax, stats.lines[yd], DYNAMIC, "dynamic")
        _plot(ax, stats.lines[ys], STATIC, "static")
        _min_span(ax, 1.0)
        ax.set_title(f"shoulder moment, {title}", fontsize=9)
        ax.set_ylabel("N·m", fontsize=8)
        _x_axis(ax, axis)
    axes[0, 0].legend(fontsize=8, frameon=False)
    return _png(fig)


def glenohumeral(stats, axis: TaskAxis) -> bytes | None:
    """GH contact force (magnitude and its compression into the glenoid) and the stability margin."""
    if not _has(stats, ["gh_force_N", "gh_stability_margin"]):
        return None
    fig, axes = _figure(1, 2, 2.6)
    ax = axes[0, 0]
    _plot(ax, stats.lines["gh_force_N",], dict(color="black", linestyle="-", linewidth=1.6), "magnitude")
    if _has(stats, ["gh_compression_N"]):
        _plot(ax, stats.lines["gh_compression_N",], dict(color="#777777", linestyle=":", linewidth=1.6), "compression")
    _min_span(ax, 10.0)
    ax.set_title("GH contact force (humerus on glenoid)", fontsize=9)
    ax.set_ylabel("N", fontsize=8)
    _x_axis(ax, axis)
    ax.legend(fontsize=8, frameon=False)
    ax = axes[0, 1]
    _plot(ax, stats.lines["gh_stability_margin",], dict(color="#1b7a3a", linestyle="-", linewidth=1.6))
    low = min(-0.1, stats.extremes["margin"].value - 0.05)
    ax.axhspan(low, 0.0, color="#f4c7c3", alpha=0.6, linewidth=0)
    ax.axhline(0.0, color="#b03a2e", linewidth=0.9)
    ax.text(0.02, 0.04, "outside the stability cone", transform=ax.transAxes, fontsize=7, color="#b03a2e")
    ax.set_ylim(low, max(1.05, stats.margin_high + 0.05))
    ax.set_title("GH stability margin", fontsize=9)
    _x_axis(ax, axis)
    return _png(fig)


def girdle_forces(stats, axis: TaskAxis) -> bytes | None:
    """SC and AC joint contact forces (magnitudes and components) and the scapulothoracic contact forces."""
    sc, ac = tuple(f"sc_force_{a}_N" for a in AXES), tuple(f"ac_force_{a}_N" for a in AXES)
    if not _has(stats, sc + ac):
        return None
    fig, axes = _figure(1, 3 if _has(stats, ["scapulothoracic_superior_N"]) else 2, 2.9)
    styles = [
        dict(color="#1f4e9c", linestyle="-", linewidth=1.2),
        dict(color="#d9822b", linestyle="--", linewidth=1.2),
        dict(color="#1b7a3a", linestyle="-.", linewidth=1.2),
    ]
    for ax, columns, title in (
        (axes[0, 0], sc, "SC force (clavicle on sternum)"),
        (axes[0, 1], ac, "AC force (scapula on clavicle)"),
    ):
        _plot(ax, stats.lines[columns], dict(color="black", linestyle="-", linewidth=1.8), "magnitude")
        for k, a in enumerate(AXES):
            _plot(ax, stats.lines[columns[k],], styles[k], a)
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
            if _has(stats, [column]):
                _plot(ax, stats.lines[column,], style, label)
        ax.set_title("scapulothoracic contact", fontsize=9)
        ax.set_ylabel("N", fontsize=8)
        _x_axis(ax, axis)
        ax.legend(fontsize=7, frameon=False, loc="best")
    return _png(fig)


def top_activations(stats, axis: TaskAxis, count: int = 6, thresholds=None) -> bytes | None:
    """%-of-capacity over the task of the ``count`` elements with the highest peaks, with the peak thresholds."""
    if not _has(stats, ACTIVATION_COLUMNS):
        return None
    x0 = axis.first
    order = np.argsort(-stats.peak_pct)[:count]
    fig, axes = _figure(1, 1, 2.8)
    ax = axes[0, 0]
    linestyles = ["-", "--", "-.", ":", "-", "--"]
    colours = ["#1f4e9c", "#d9822b", "#1b7a3a", "#7d3c98", "#b03a2e", "#555555"]
    markers = ["o", "s", "^", "D", "v", "x"]
    for k, i in enumerate(order):
        _plot(
            ax,
            stats.lines[ACTIVATION_COLUMNS[i],],
            dict(
                color=colours[k % 6], linestyle=linestyles[k % 6], linewidth=1.4, marker=markers[k % 6], markersize=3.5
            ),
            display_name(ACTIVATION_COLUMNS[i].removeprefix("activation_")),
        )
    if stats.peak_pct.max() > 100.0:
        ax.axhline(100.0, color="black", linewidth=0.9)
        ax.text(x0, 100.0, " capacity 100 %", fontsize=7, va="bottom")
    if thresholds is not None:
        for value, label in ((thresholds.peak_caution, "peak caution"), (thresholds.peak_high, "peak high")):
            ax.axhline(value, color="#b03a2e", linewidth=0.8, linestyle=(0, (4, 3)))
            ax.text(x0, value, f" {label} {value:g} %", fontsize=7, color="#b03a2e", va="bottom")
    ax.set_ylabel("% of capacity", fontsize=8)
    _x_axis(ax, axis)
    ax.set_title(f"the {len(order)} most loaded muscle elements", fontsize=9)
    ax.legend(fontsize=7, frameon=False, loc="center left", bbox_to_anchor=(1.0, 0.5))
    return _png(fig)
