"""The subjects of a batch: percentile codes, a subjects table (CSV) and explicit subjects, each a ``SubjectRun``
with an id that names its results."""

from __future__ import annotations

import dataclasses
import math
import pathlib
from collections.abc import Iterable, Sequence

import pandas as pd

from shoulder_fmu.batch.tasks import safe_id, unique_ids
from shoulder_fmu.errors import InputError
from shoulder_fmu.model import STRENGTH_SCALE_RANGE, Options
from shoulder_fmu.subject import SEXES, Subject


@dataclasses.dataclass(frozen=True)
class SubjectRun:
    """One worker of a batch: ``id`` names its results (unique in the batch); ``strength_scale`` None = the
    options' value."""

    id: str
    subject: Subject
    strength_scale: float | None = None

    def options(self, options: Options) -> Options:
        """The options this run is computed with: the task's, with the subject's own strength scale if it has one."""
        if self.strength_scale is None:
            return options
        return dataclasses.replace(options, strength_scale=self.strength_scale)


def subject_id(subject: Subject) -> str:
    """A subject's name if it has one (e.g. a percentile code), else e.g. 'M175.5cm80.0kg'."""
    if subject.name:
        return safe_id(subject.name)
    return f"{subject.sex[0].upper()}{subject.stature_m * 100:.1f}cm{subject.mass_kg:.1f}kg"


def read_subjects_csv(path: str | pathlib.Path) -> list[SubjectRun]:
    """Subjects from a CSV: a ``code`` column (percentile codes), or ``stature_m``, ``mass_kg`` and ``sex``; optional
    ``subject`` (the id), ``strength_scale``. Errors name the file, line and column."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise InputError("file not found", source=str(path))
    try:
        table = pd.read_csv(path, dtype=str, keep_default_na=False, skipinitialspace=True, comment="#")
    except (UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError, ValueError) as exc:
        raise InputError(
            f"cannot be read as a subjects table ({exc.__class__.__name__}: {str(exc).splitlines()[0]})",
            source=str(path),
        ) from None
    table.columns = [c.strip() for c in table.columns]
    explicit = {"stature_m", "mass_kg", "sex"}
    if "code" not in table.columns and not explicit <= set(table.columns):
        raise InputError(
            "expected a 'code' column (percentile codes) or the columns stature_m, mass_kg and sex "
            f"(found {', '.join(table.columns)})",
            source=str(path),
        )
    if len(table) == 0:
        raise InputError("no subjects: expected one row per subject", source=str(path))
    runs = []
    for row_number, row in enumerate(table.to_dict("records")):
        line = row_number + 2  # the header is line 1

        def number(column: str, row=row, line=line) -> float:
            text = str(row.get(column, "")).strip()
            try:
                value = float(text)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise InputError(f"{text!r} is not a finite number", source=str(path), line=line, field=column)
            return value

        coded = bool(str(row.get("code", "")).strip())
        try:
            if coded:
                subject = Subject.percentile(row["code"])
            else:
                sex = str(row["sex"]).strip().lower()
                if sex not in SEXES:
                    raise InputError(f"{row['sex']!r}: expected 'male' or 'female'", field="sex")
                subject = Subject(number("stature_m"), number("mass_kg"), sex)
        except InputError as exc:
            if exc.source == str(path):
                raise
            raise InputError(
                str(exc).split(": ", 1)[-1], source=str(path), line=line, field="code" if coded else exc.field
            ) from None
        name = str(row.get("subject", "")).strip()
        if name:
            subject = dataclasses.replace(subject, name=name)
        scale = number("strength_scale") if str(row.get("strength_scale", "")).strip() else None
        low, high = STRENGTH_SCALE_RANGE
        if scale is not None and not low <= scale <= high:
            raise InputError(
                f"{scale:g} is outside {low:g}-{high:g}", source=str(path), line=line, field="strength_scale"
            )
        runs.append(SubjectRun(subject_id(subject), subject, scale))
    return unique_runs(runs)


def unique_runs(runs: list[SubjectRun]) -> list[SubjectRun]:
    return [dataclasses.replace(r, id=i) for r, i in zip(runs, unique_ids([r.id for r in runs]))]


def parse_subjects(
    codes: Iterable[str] = (), csv: str | pathlib.Path | None = None, explicit: Sequence[Subject] = ()
) -> list[SubjectRun]:
    """Subjects from percentile codes (each may be a comma-separated list: '5F,50M'), a subjects CSV and explicit
    subjects, in that order; ids made unique."""
    runs = []
    for text in codes:
        for code in (c for c in str(text).split(",") if c.strip()):
            subject = Subject.percentile(code)
            runs.append(SubjectRun(subject.name, subject))
    if csv is not None:
        runs += read_subjects_csv(csv)
    runs += [SubjectRun(subject_id(s), s) for s in explicit]
    return unique_runs(runs)
