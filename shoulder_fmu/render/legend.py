"""Composing rendered views into one picture (PIL): the layout of views at one scale, view titles, the arrows'
values placed where nothing is drawn, the activation colour bar and the symbol key."""

from __future__ import annotations

import dataclasses
import itertools
import pathlib

import numpy as np
from PIL import Image, ImageDraw, ImageFont
from scipy.ndimage import binary_dilation

from shoulder_fmu.errors import InputError

TEXT_RGB = (30, 30, 30)
LEADER_RGB = (90, 90, 90)
BORDER_RGB = (200, 200, 200)
#: The margin around the drawing in each view, as a share of the picture's smaller side.
MARGIN_SHARE = 0.035
#: A pixel is drawn when a channel differs from the white background by more than this.
FOREGROUND_LEVEL = 8


def font(size: int) -> ImageFont.FreeTypeFont:
    """DejaVu Sans (shipped with matplotlib, so the pictures and the report's charts share one typeface)."""
    import matplotlib

    path = pathlib.Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"
    return ImageFont.truetype(str(path), size)


def foreground(pixels: np.ndarray) -> np.ndarray:
    """Mask of the pixels of an RGB image that are not the white background."""
    return np.any(np.asarray(pixels, dtype=int) < 255 - FOREGROUND_LEVEL, axis=2)


@dataclasses.dataclass(frozen=True)
class Sizes:
    """Pixel sizes of a picture's parts: the caption band above the views (0: none), the legend strip under them,
    the title band above each view, the margin around each view's drawing, and the fonts."""

    caption: int
    legend: int
    title: int
    margin: int
    font: int
    label_font: int

    @classmethod
    def of(cls, width: int, height: int, caption: bool) -> Sizes:
        unit = min(width, height)
        size = max(10, int(0.028 * unit))
        return cls(
            caption=size + 10 if caption else 0,
            legend=max(40, int(0.09 * height)),
            title=size + 8,
            margin=max(4, int(MARGIN_SHARE * unit)),
            font=size,
            label_font=max(9, int(0.8 * size)),
        )


def _groups(n: int):
    """Every split of n views, in order, into consecutive groups (rows or columns)."""
    for cuts in itertools.product((False, True), repeat=n - 1):
        groups, current = [], [0]
        for k, cut in enumerate(cuts, start=1):
            if cut:
                groups.append(current)
                current = []
            current.append(k)
        yield groups + [current]


def fit_layout(extents: list[tuple[float, float]], width: int, height: int, sizes: Sizes):
    """Cells for views of drawing ``extents`` (width, height in metres) at one scale, as large as the picture
    allows: the views in rows or in columns, each cell as wide and tall as its drawing plus the margin (a view
    shorter than its row, or narrower than its column, is centred in the cell), titled above, centred across
    and from the top down. Returns the cells (x, y, width, height of the drawing area, in the picture) and the
    scale in metres per pixel."""
    top, area_h = sizes.caption, height - sizes.caption - sizes.legend
    pad, band = 2 * sizes.margin, sizes.title
    ext = [(max(w, 1e-3), max(h, 1e-3)) for w, h in extents]
    best = None
    for arrangement in ("rows", "columns"):
        for groups in _groups(len(ext)):
            if arrangement == "rows":
                across = min((width - pad * len(g)) / sum(ext[i][0] for i in g) for g in groups)
                down = (area_h - (pad + band) * len(groups)) / sum(max(ext[i][1] for i in g) for g in groups)
            else:
                across = (width - pad * len(groups)) / sum(max(ext[i][0] for i in g) for g in groups)
                down = min((area_h - (pad + band) * len(g)) / sum(ext[i][1] for i in g) for g in groups)
            scale = min(across, down)
            if best is None or scale > best[0] * (1 + 1e-9):
                best = (scale, arrangement, groups)
    pixels_per_metre, arrangement, groups = best
    if pixels_per_metre * min(min(e) for e in ext) < 1:
        raise InputError(
            f"image size {width}x{height}: no room for {len(ext)} view(s) with their titles and the "
            "legend: expected a larger picture",
            field="size",
        )
    w = [int(pixels_per_metre * e[0]) + pad for e in ext]
    h = [int(pixels_per_metre * e[1]) + pad for e in ext]
    cells = [None] * len(ext)
    if arrangement == "rows":
        row_h = [max(h[i] for i in g) for g in groups]
        y = top
        for g, rh in zip(groups, row_h):
            x = (width - sum(w[i] for i in g)) // 2
            for i in g:
                cells[i] = (x, y + band, w[i], rh)
                x += w[i]
            y += rh + band
    else:
        col_w = [max(w[i] for i in g) for g in groups]
        x = (width - sum(col_w)) // 2
        for g, cw in zip(groups, col_w):
            y = top
            for i in g:
                cells[i] = (x, y + band, cw, h[i])
                y += h[i] + band
            x += cw
    return cells, 1.0 / pixels_per_metre


def _place(free: np.ndarray, anchor, text_w: int, text_h: int, taken: list, inset: int):
    """A box (x0, y0, x1, y1) for a label of text_w x text_h near ``anchor`` in a drawing whose ``free`` mask
    says where nothing is drawn: the nearest position, on rings of growing radius, whose box is free, inside the
    drawing by ``inset`` and clear of the ``taken`` boxes; None when there is none."""
    height, width = free.shape
    blocked = np.pad(np.cumsum(np.cumsum(~free, axis=0), axis=1), ((1, 0), (1, 0)))
    ax, ay = anchor
    reach = int(0.5 * np.hypot(width, height))
    for radius in range(max(text_h, 8), reach, max(4, text_h // 2)):
        for angle in np.linspace(0, 2 * np.pi, 24, endpoint=False):
            x0 = int(ax + radius * np.cos(angle) - text_w / 2)
            y0 = int(ay - radius * np.sin(angle) - text_h / 2)
            x1, y1 = x0 + text_w, y0 + text_h
            if x0 < inset or y0 < inset or x1 > width - inset or y1 > height - inset:
                continue
            if blocked[y1, x1] - blocked[y0, x1] - blocked[y1, x0] + blocked[y0, x0]:
                continue
            if any(x0 < b[2] and b[0] < x1 and y0 < b[3] and b[1] < y1 for b in taken):
                continue
            return x0, y0, x1, y1
    return None


def legend_strip(
    width: int, height: int, over_rgb, gradient_rgb: np.ndarray, symbols: list[tuple[str, tuple]], title: str
) -> Image.Image:
    """The key under the views: colour bar 0-100 % (``gradient_rgb`` (k, 3) in [0, 1]), the over-capacity swatch,
    then each symbol (label, RGB in [0, 1]) as a short bar."""
    strip = Image.new("RGB", (width, height), (255, 255, 255))
    draw = ImageDraw.Draw(strip)
    size = max(9, int(height * 0.22))
    text_font = font(size)
    margin = int(0.02 * width) + 4
    bar_w, bar_h = int(0.28 * width), max(6, int(height * 0.22))
    bar_y = int(height * 0.30)
    draw.text((margin, bar_y - size - 4), title, fill=TEXT_RGB, font=text_font)
    columns = (gradient_rgb[np.linspace(0, len(gradient_rgb) - 1, bar_w).astype(int)] * 255).astype(np.uint8)
    strip.paste(Image.fromarray(np.repeat(columns[None], bar_h, axis=0)), (margin, bar_y))
    draw.rectangle([margin, bar_y, margin + bar_w - 1, bar_y + bar_h - 1], outline=TEXT_RGB)
    for value in (0, 25, 50, 75, 100):
        x = margin + int(value / 100 * (bar_w - 1))
        draw.line([(x, bar_y + bar_h), (x, bar_y + bar_h + 3)], fill=TEXT_RGB)
        label = f"{value}"
        draw.text(
            (x - draw.textlength(label, font=text_font) / 2, bar_y + bar_h + 4), label, fill=TEXT_RGB, font=text_font
        )
    x = margin + bar_w + size
    over = tuple(int(255 * c) for c in over_rgb)
    draw.rectangle([x, bar_y, x + bar_h * 2, bar_y + bar_h], fill=over)
    draw.text((x + bar_h * 2 + 4, bar_y - 2), "> 100 %", fill=TEXT_RGB, font=text_font)
    x += bar_h * 2 + 8 + int(draw.textlength("> 100 %", font=text_font)) + 2 * size
    # the symbols in as many columns as the height allows, the font shrunk until they fit the width left
    for symbol_size in range(size, 6, -1):
        symbol_font = font(symbol_size)
        line_h = symbol_size + 4
        per_column = max(1, (height - 4) // line_h)
        column_w = 3 * symbol_size + max(int(draw.textlength(label, font=symbol_font)) for label, _ in symbols)
        columns = -(-len(symbols) // per_column)
        if x + columns * column_w <= width - margin:
            break
    y = (height - min(per_column, len(symbols)) * line_h) // 2
    for k, (label, rgb) in enumerate(symbols):
        cx = x + (k // per_column) * column_w
        cy = y + (k % per_column) * line_h
        colour = tuple(int(255 * c) for c in rgb)
        draw.rectangle([cx, cy + symbol_size // 2 - 2, cx + 2 * symbol_size, cy + symbol_size // 2 + 2], fill=colour)
        draw.text((cx + 2 * symbol_size + 6, cy), label, fill=TEXT_RGB, font=symbol_font)
    return strip


def compose(drawings: list, width: int, height: int, sizes: Sizes, legend: Image.Image, caption: str | None = None):
    """The picture of ``drawings`` (title, cell (x, y, w, h), RGB pixels of the cell, labels as (text, anchor
    (x, y) in the cell's pixels)) above ``legend``, with ``caption`` above them. Each view gets a title band and a thin
    grey border; each label goes where nothing is drawn near its anchor, with a leader line to it (into the title
    band when its view has no room). Returns the image and, per drawing, (cell, mask of drawn geometry, labels
    placed as (text, box in the picture))."""
    canvas = Image.new("RGB", (width, height), (255, 255, 255))
    draw = ImageDraw.Draw(canvas)
    title_font, label_font = font(sizes.font), font(sizes.label_font)
    if caption:
        draw.text((sizes.margin, (sizes.caption - sizes.font) // 2), caption, fill=TEXT_RGB, font=title_font)
    placed = []
    for title, (x, y, w, h), pixels, anchors in drawings:
        canvas.paste(Image.fromarray(pixels), (x, y))
        draw.rectangle([x, y - sizes.title, x + w - 1, y + h - 1], outline=BORDER_RGB)
        draw.text((x + 6, y - sizes.title + 4), title, fill=TEXT_RGB, font=title_font)
        drawn = foreground(pixels)
        free = ~binary_dilation(drawn, iterations=3)  # labels keep 3 pixels clear of the drawing
        labels, taken = [], []
        title_end = x + 12 + int(draw.textlength(title, font=title_font))
        for text, (ax, ay) in anchors:
            text_w = int(draw.textlength(text, font=label_font)) + 6
            text_h = sizes.label_font + 6
            box = _place(free, (ax, ay), text_w, text_h, taken, inset=4)
            if box is None:  # no room in the drawing: in the title band, after the title
                box = (title_end - x, -sizes.title + 2, title_end - x + text_w, -sizes.title + 2 + text_h)
                title_end += text_w + 8
            taken.append(box)
            x0, y0, x1, y1 = box
            near = (min(max(ax, x0), x1), min(max(ay, y0), y1))
            draw.line([(x + ax, y + ay), (x + near[0], y + near[1])], fill=LEADER_RGB, width=1)
            draw.ellipse([x + ax - 2, y + ay - 2, x + ax + 2, y + ay + 2], fill=LEADER_RGB)
            draw.text((x + x0 + 3, y + y0 + 2), text, fill=TEXT_RGB, font=label_font)
            labels.append((text, (x + x0, y + y0, x + x1, y + y1)))
        placed.append(((x, y, w, h), drawn, labels))
    canvas.paste(legend, (0, max(y + h for _, (x, y, w, h), _, _ in drawings)))  # the key right under the views
    return np.asarray(canvas), placed
