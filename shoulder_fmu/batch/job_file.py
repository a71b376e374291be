"""A TOML job file (docs/batch.md): task paths, subjects, model options and input options in one file."""

from __future__ import annotations

import dataclasses
import pathlib
import tomllib

from shoulder_fmu.batch.subjects import SubjectRun, parse_subjects
from shoulder_fmu.errors import InputError
from shoulder_fmu.subject import Subject


@dataclasses.dataclass
class JobFile:
    """What a TOML job file says (docs/batch.md): task paths, subjects, model options, input options."""

    tasks: list[pathlib.Path]
    subjects: list[SubjectRun]
    options: dict
    format: str | None = None
    mapping: pathlib.Path | None = None


#: Option names of a job file's [options] table -> Options fields (the CLI's long option names, '-' as '_').
JOB_OPTIONS = {
    "side": "side",
    "static": "dynamics",
    "specific_tension": "specific_tension_N_per_cm2",
    "stability_multiplier": "stability_multiplier",
    "filter_cutoff": "filter_cutoff_hz",
    "solver": "solver",
    "strength_scale": "strength_scale",
}


def read_job_file(path: str | pathlib.Path) -> JobFile:
    """Read a TOML job file; relative paths in it are relative to the file. Errors name the file and key."""
    path = pathlib.Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("file not found", source=str(path)) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"not a TOML job file ({exc})", source=str(path)) from None
    known = {"tasks", "subjects", "subjects_csv", "subject", "options", "format", "mapping"}
    unknown = sorted(set(doc) - known)
    if unknown:
        raise InputError(f"unknown key(s) {', '.join(unknown)}: expected {', '.join(sorted(known))}", source=str(path))
    base = path.parent

    def strings(key: str) -> list[str]:
        value = doc.get(key, [])
        value = [value] if isinstance(value, str) else value
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise InputError("expected a string or a list of strings", source=str(path), field=key)
        return value

    tasks = [base / t for t in strings("tasks")]
    if not tasks:
        raise InputError('no tasks: expected tasks = ["FILE_OR_FOLDER", ...]', source=str(path), field="tasks")
    try:
        csv = doc.get("subjects_csv")
        explicit = []
        for entry in doc.get("subject", []):
            fields = {k: entry[k] for k in ("stature_m", "mass_kg", "sex", "name") if k in entry}
            explicit.append(Subject(**fields))
        subjects = parse_subjects(strings("subjects"), base / csv if csv else None, explicit)
    except (InputError, TypeError) as exc:
        raise InputError(str(exc), source=str(path), field="subjects") from None
    options = doc.get("options", {})
    bad = sorted(set(options) - set(JOB_OPTIONS))
    if bad:
        raise InputError(
            f"unknown option(s) {', '.join(bad)}: expected {', '.join(JOB_OPTIONS)}", source=str(path), field="options"
        )
    mapping = doc.get("mapping")
    return JobFile(tasks, subjects, options, doc.get("format"), base / mapping if mapping else None)
