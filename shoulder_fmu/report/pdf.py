"""The PDF layout of the job report (reportlab): A4 pages, a 3DSSPP-style header, the critical frame's picture,
the muscle table, the charts and the notes on assumptions."""

from __future__ import annotations

import io
import pathlib

import numpy as np
import pandas as pd
from reportlab.lib import colors
from reportlab.lib.enums import TA_LEFT
from reportlab.lib.pagesizes import A4
from reportlab.lib.styles import ParagraphStyle, getSampleStyleSheet
from reportlab.lib.units import mm
from reportlab.platypus import Image, KeepTogether, PageBreak, Paragraph, SimpleDocTemplate, Spacer, Table, TableStyle

FLAG_COLOURS = {
    "over capacity": colors.HexColor("#d9c6f0"),
    "high": colors.HexColor("#f4c7c3"),
    "caution": colors.HexColor("#fbe9b7"),
}
FRAME_WIDTH = A4[0] - 36 * mm
#: The report's typeface, embedded in the PDF: DejaVu Sans, shipped with matplotlib (the charts and pictures use
#: it too), so that every glyph used (≥, ϑ, ², —) is in the font and prints as seen.
FONT, BOLD, ITALIC, BOLD_ITALIC = "DejaVuSans", "DejaVuSans-Bold", "DejaVuSans-Oblique", "DejaVuSans-BoldOblique"


def register_fonts() -> None:
    """Register the DejaVu Sans family with reportlab (once)."""
    import matplotlib
    from reportlab.lib.fonts import addMapping
    from reportlab.pdfbase import pdfmetrics
    from reportlab.pdfbase.ttfonts import TTFont

    if FONT in pdfmetrics.getRegisteredFontNames():
        return
    folder = pathlib.Path(matplotlib.get_data_path()) / "fonts" / "ttf"
    for name in (FONT, BOLD, ITALIC, BOLD_ITALIC):
        pdfmetrics.registerFont(TTFont(name, str(folder / f"{name}.ttf")))
    for bold, italic, name in ((0, 0, FONT), (1, 0, BOLD), (0, 1, ITALIC), (1, 1, BOLD_ITALIC)):
        addMapping(FONT, bold, italic, name)


def _styles():
    register_fonts()
    base = getSampleStyleSheet()
    return {
        "title": ParagraphStyle(
            "title", parent=base["Title"], fontName=BOLD, fontSize=17, alignment=TA_LEFT, spaceAfter=4
        ),
        "h2": ParagraphStyle("h2", parent=base["Heading2"], fontName=BOLD, fontSize=12, spaceBefore=8, spaceAfter=4),
        "body": ParagraphStyle("body", parent=base["BodyText"], fontName=FONT, fontSize=9, leading=12),
        "small": ParagraphStyle(
            "small",
            parent=base["BodyText"],
            fontName=FONT,
            fontSize=7.5,
            leading=9.5,
            textColor=colors.HexColor("#333333"),
        ),
        "cell": ParagraphStyle("cell", parent=base["BodyText"], fontName=FONT, fontSize=8, leading=10),
    }


def _image(png: bytes, width: float = FRAME_WIDTH) -> Image:
    from PIL import Image as PILImage

    w, h = PILImage.open(io.BytesIO(png)).size
    return Image(io.BytesIO(png), width=width, height=width * h / w)


class _FittedImage(Image):
    """An image as wide as the frame, shrunk (aspect kept) to the height left on the page less ``reserve``, so
    the picture stays on the page of the findings it illustrates."""

    def __init__(self, png: bytes, reserve: float):
        from PIL import Image as PILImage

        w, h = PILImage.open(io.BytesIO(png)).size
        super().__init__(io.BytesIO(png), width=FRAME_WIDTH, height=FRAME_WIDTH * h / w)
        self._full = (self.drawWidth, self.drawHeight)
        self._reserve = reserve
        self.hAlign = "CENTER"

    def wrap(self, available_width, available_height):
        scale = min(1.0, available_width / self._full[0], max(0.4, (available_height - self._reserve) / self._full[1]))
        self.drawWidth, self.drawHeight = self._full[0] * scale, self._full[1] * scale
        return self.drawWidth, self.drawHeight


def _header_table(rows: list[tuple[str, str]], styles) -> Table:
    """Key/value pairs in two columns of pairs, boxed like a 3DSSPP report header."""
    cells = [[Paragraph(f"<b>{k}</b>", styles["cell"]), Paragraph(v, styles["cell"])] for k, v in rows]
    half = -(-len(cells) // 2)
    left, right = cells[:half], cells[half:] + [["", ""]] * (2 * half - len(cells))
    table = Table(
        [a + b for a, b in zip(left, right)],
        colWidths=[28 * mm, FRAME_WIDTH / 2 - 28 * mm, 28 * mm, FRAME_WIDTH / 2 - 28 * mm],
    )
    table.setStyle(
        TableStyle(
            [
                ("FONT", (0, 0), (-1, -1), FONT, 8),  # the cells' own default is Helvetica, which is not embedded
                ("BOX", (0, 0), (-1, -1), 0.8, colors.black),
                ("INNERGRID", (0, 0), (-1, -1), 0.25, colors.HexColor("#999999")),
                ("BACKGROUND", (0, 0), (0, -1), colors.HexColor("#eeeeee")),
                ("BACKGROUND", (2, 0), (2, -1), colors.HexColor("#eeeeee")),
                ("VALIGN", (0, 0), (-1, -1), "MIDDLE"),
            ]
        )
    )
    return table


def _muscle_table(table: pd.DataFrame, axis) -> Table:
    """Every element: peak % of capacity and where it occurs (time, hand load or frame), for a motion in time the
    median and 90 % level of its time distribution, and the flag with the level that set it."""
    timed = axis.kind == "time"
    where = {"time": "at time\n(s)", "load": "at hand\nload (N)", "frame": "at frame"}[axis.kind]
    head = ["#", "muscle element", "peak\n%", where] + (["median\n%", "90 % level\n%"] if timed else [])
    head += ["flag", "rule"]

    def at(r) -> str:  # an element that never pulls (peak below 0.05 %) has no place of peak
        if r.peak_pct < 0.05:
            return "—"
        value = axis.value(int(r.peak_frame))
        return f"{value:.2f}" if timed else f"{value:.0f}"

    rows = [head]
    for i, r in enumerate(table.itertuples()):
        levels = [f"{r.median_pct:.1f}", f"{r.level90_pct:.1f}"] if timed else []
        rows.append([str(i + 1), r.element, f"{r.peak_pct:.1f}", at(r), *levels, r.flag, r.why])
    widths = [8, 42, 16, 18, 17, 19, 27, 27] if timed else [8, 52, 25, 22, 30, 37]
    t = Table(rows, colWidths=[w * mm for w in widths], repeatRows=1)
    last_number = len(head) - 3
    style = [
        ("FONT", (0, 0), (-1, -1), FONT, 8),
        ("FONT", (0, 0), (-1, 0), BOLD, 8),
        ("ALIGN", (2, 1), (last_number, -1), "RIGHT"),
        ("LINEBELOW", (0, 0), (-1, 0), 0.8, colors.black),
        ("LINEBELOW", (0, -1), (-1, -1), 0.8, colors.black),
        ("TOPPADDING", (0, 1), (-1, -1), 1.2),
        ("BOTTOMPADDING", (0, 1), (-1, -1), 1.2),
    ]
    for i, flag in enumerate(table["flag"], start=1):
        if flag:
            style += [("BACKGROUND", (0, i), (-1, i), FLAG_COLOURS[flag]), ("FONT", (-2, i), (-2, i), BOLD, 8)]
        elif i % 2 == 0:
            style.append(("BACKGROUND", (0, i), (-1, i), colors.HexColor("#f6f6f6")))
    t.setStyle(TableStyle(style))
    return t


def write_pdf(
    path,
    header: list[tuple[str, str]],
    findings: list[str],
    picture_png: bytes | None,
    picture_caption: str,
    muscle_rows: pd.DataFrame | None,
    axis,
    muscle_note: str,
    charts: list[tuple[str, bytes | None, str]],
    notes: list[str],
    footer: str,
) -> None:
    """Lay the report out into ``path``. ``axis``: the task's (summary.TaskAxis); ``charts``: (title, PNG or
    None, caption or the reason it is missing)."""
    styles = _styles()
    story = [
        Paragraph("Shoulder job report", styles["title"]),
        _header_table(header, styles),
        Spacer(1, 5 * mm),
        Paragraph("Findings", styles["h2"]),
    ]
    story += [Paragraph(f"• {line}", styles["body"]) for line in findings]
    if picture_png is not None:
        story += [
            Spacer(1, 3 * mm),
            _FittedImage(picture_png, reserve=16 * mm),
            Paragraph(picture_caption, styles["small"]),
        ]
    story.append(PageBreak())

    story.append(Paragraph("Muscle loads, % of capacity", styles["h2"]))
    if muscle_rows is not None:
        story += [Paragraph(muscle_note, styles["small"]), Spacer(1, 2 * mm), _muscle_table(muscle_rows, axis)]
    else:
        story.append(Paragraph(muscle_note, styles["small"]))
    for title, png, caption in charts:
        block = [Paragraph(title, styles["h2"])]
        block += (
            [_image(png), Paragraph(caption, styles["small"])]
            if png is not None
            else [Paragraph(caption, styles["body"])]
        )
        story.append(KeepTogether(block))

    story += [PageBreak(), Paragraph("Notes on assumptions", styles["h2"])]
    story += [Paragraph(f"• {line}", styles["body"]) for line in notes]

    def decorate(canvas, doc):
        canvas.saveState()
        canvas.setFont(FONT, 7.5)
        canvas.setFillColor(colors.HexColor("#555555"))
        canvas.drawString(18 * mm, 10 * mm, footer)
        canvas.drawRightString(A4[0] - 18 * mm, 10 * mm, f"page {doc.page}")
        canvas.restoreState()

    doc = SimpleDocTemplate(
        str(path),
        pagesize=A4,
        leftMargin=18 * mm,
        rightMargin=18 * mm,
        topMargin=16 * mm,
        bottomMargin=18 * mm,
        title="Shoulder job report",
        author="shoulder-fmu",
        initialFontName=FONT,
    )
    doc.build(story, onFirstPage=decorate, onLaterPages=decorate)


def png_bytes(image: np.ndarray) -> bytes:
    from PIL import Image as PILImage

    buffer = io.BytesIO()
    PILImage.fromarray(np.asarray(image, dtype=np.uint8)).save(buffer, format="PNG")
    return buffer.getvalue()
