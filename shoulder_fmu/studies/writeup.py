"""The Markdown write-up beside the figures: what the seed found, what we get, and whether they agree."""

from __future__ import annotations

import pathlib

import shoulder_fmu
from shoulder_fmu import _native as nat

VERDICT = {"agrees": "agrees", "partly": "partly", "differs": "**differs**"}


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def write_findings(done, path: pathlib.Path) -> pathlib.Path:
    from shoulder_fmu.studies import STUDIES

    lines = [
        "# The studies of the shoulder model paper, reproduced",
        "",
        "Dickerson, Chaffin & Hughes (2007), *A mathematical musculoskeletal shoulder model for proactive ergonomic "
        "analysis*, §2.5 and §3, rerun with this implementation by `shoulder-fmu reproduce` "
        f"(shoulder-fmu {shoulder_fmu.__version__}, native core {nat.sm_version().decode()}). Generated: do not edit; "
        "the definitions behind every number (postures, strength, timing, thresholds) and why the model differs "
        "where it does are in `docs/studies.md` of the repository.",
        "",
        "A muscle element is *active* at 1 % of its capacity or more. Moments are external (the load the muscles "
        "must balance) at the GH centre in global axes: +x right, +y forward, +z up.",
        "",
        "## Summary",
        "",
        "| study | the paper's finding | in the paper | verdict |",
        "|---|---|---|---|",
    ]
    for f in done.findings:
        lines.append(
            f"| {STUDIES[f.study].TITLE.split(' (')[0]} | {_cell(f.claim)} | {f.seed} | {VERDICT[f.verdict]} |"
        )
    for name, module in STUDIES.items():
        if name not in done.tables:
            continue
        lines += ["", f"## {module.TITLE}", "", module.__doc__.split("\n\n")[0].replace("\n", " "), ""]
        files = done.files.get(name, [])
        for f in files:
            if f.suffix == ".png":
                lines += [f"![{f.stem}]({f.name})", ""]
        tables = [f.name for f in files if f.suffix == ".csv"]
        lines += ["Tables: " + ", ".join(f"[{t}]({t})" for t in tables) + ".", ""]
        for f in (f for f in done.findings if f.study == name):
            lines.append(
                f"- **{f.claim}** ({f.seed}): {VERDICT[f.verdict]}. We get: {f.measured}."
                + (f" {f.why}" if f.why else "")
            )
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
