"""The seed's four studies (Dickerson, Chaffin & Hughes 2007, §2.5; SPEC 7), regenerated as CSV tables, PNG
figures and a Markdown write-up of where the model agrees with the paper's findings (docs/studies.md).

    >>> from shoulder_fmu import studies
    >>> report = studies.reproduce("renders/reproduce")      # all four; report.findings, report.files
"""

from __future__ import annotations

import dataclasses
import pathlib
import time

from shoulder_fmu.studies import abduction, load_holding, reaches, stability
from shoulder_fmu.studies.common import Finding

#: name -> module, in the seed's order of SPEC 7.
STUDIES = {m.NAME: m for m in (load_holding, reaches, abduction, stability)}
DEFAULT_OUTPUT = pathlib.Path("renders/reproduce")
WRITEUP = "findings.md"


@dataclasses.dataclass
class Reproduction:
    output_dir: pathlib.Path
    tables: dict = dataclasses.field(default_factory=dict)
    findings: list[Finding] = dataclasses.field(default_factory=list)
    files: dict[str, list[pathlib.Path]] = dataclasses.field(default_factory=dict)  # per study, and "writeup"

    def all_files(self) -> list[pathlib.Path]:
        return [f for files in self.files.values() for f in files]


def reproduce(output_dir=DEFAULT_OUTPUT, names=None, figures: bool = True, log=None) -> Reproduction:
    """Run the studies ``names`` (default all, SPEC 7 order), write their tables (CSV) and figures (PNG) into
    ``output_dir`` and the write-up ``findings.md`` beside them. ``log(message)`` reports progress."""
    from shoulder_fmu.studies.writeup import write_findings

    out = pathlib.Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = list(STUDIES) if names is None else list(names)
    unknown = [n for n in names if n not in STUDIES]
    if unknown:
        from shoulder_fmu.errors import InputError

        raise InputError(f"unknown study {unknown[0]!r}: expected one of {', '.join(STUDIES)}", field="study")
    done = Reproduction(out)
    for k, name in enumerate(names):
        module = STUDIES[name]
        start = time.perf_counter()
        kwargs = {}
        if name == "stability" and "reaches" in done.tables:  # the same strength, computed once
            kwargs["strength_N"] = float(done.tables["reaches"]["reaches_strength"]["strength_N"].iloc[0])
        tables = module.run(**kwargs)
        files = module.write_tables(tables, out)
        if figures:
            files += module.figures(tables, out)
        found = module.findings(tables)
        done.tables[name], done.files[name] = tables, files
        done.findings += found
        if log:
            agree = sum(f.verdict == "agrees" for f in found)
            log(
                f"[{k + 1}/{len(names)}] {module.TITLE}: {len(files)} files, {agree} of {len(found)} findings agree "
                f"({time.perf_counter() - start:.1f} s)"
            )
    done.files["writeup"] = [write_findings(done, out / WRITEUP)]
    return done
