"""3DSSPP batch files (SPEC 6.1): reader and writer.

The file is ``3DSSPPBATCHFILE #`` followed by records ``CMD arg ... #``; tokens are separated by whitespace
(double-quoted strings are one token), a record may span lines and text after a command's arguments up to ``#``
is ignored. The reader replays the records as 3DSSPP would and returns one task row per exported frame (each
``EXP``, and each posture or load command while ``AUT 1``); a file that exports nothing gives one row per frame.
Rows are static postures: ``time_s`` is the export's number in seconds. Each row is analysed with the
anthropometry (ANT) in effect when it was exported: a file with several ANT records holds one task per ANT
(``TaskFile.tasks``), each with its subject.
"""

from __future__ import annotations

import dataclasses
import pathlib
import re

import numpy as np
import pandas as pd

from shoulder_fmu.errors import InputError
from shoulder_fmu.formats.common import (
    INCH_M,
    POUND_FORCE_N,
    POUND_KG,
    TaskFile,
    checked_subject,
    parse_number,
    read_text,
    task_from_rows,
)
from shoulder_fmu.posture import joint_locations_from_task
from shoulder_fmu.subject import Subject

from .segments import (
    JOA_NAMES,
    JOINT_LOCATION_NAMES,
    SIDE_SEGMENT_ANGLES,
    STATIC_NOTE,
    STRAIGHT_ELBOW_NOTE,
    TRUNK_ANGLE_NOTE,
    arm_vectors_from_joint_locations,
    posture_from_segment_angles,
    posture_from_vectors,
    segment_angles,
    trunk_from_3dsspp,
    trunk_from_joint_locations,
)

HEADER = "3DSSPPBATCHFILE"
ENGLISH, METRIC = 0, 1
#: ANT percentile codes (SPEC 6.1) -> percentile label; 3 = the height and weight given.
PERCENTILE_CODES = {0: "95", 1: "50", 2: "5"}
SEXES = {0: "male", 1: "female"}
#: Neutral standing (SPEC 6.1): arms hanging, forearms and hands pointing down, trunk upright.
NEUTRAL_SIDE = dict(zip(SIDE_SEGMENT_ANGLES, (90, -90, 0, 90, -90, 90, -90, 0, 0, 90, -90, 90, -90, 90, 0)))
NEUTRAL_JOA = np.array([NEUTRAL_SIDE[n] for n in SIDE_SEGMENT_ANGLES] * 2 + [0] * 7 + [90, 0, 0, 0, 0], dtype=float)
# (number of numeric arguments) per command; None: free text up to '#'
ARITY = {
    "COM": None,
    "DES": 1,
    "ANT": 4,
    "JOA": 42,
    "HAN": 6,
    "HCL": 6,
    "HCR": 6,
    "AUT": 1,
    "EXP": 0,
    "FRM": None,
    "LOC": 117,
    "PPR": 6,
    "SUP": None,
    "PAU": 1,
}
EXTERNAL = re.compile(r"EX[A-N]$")
ANALYSING = ("JOA", "LOC", "PPR", "HAN", "HCL", "HCR")
REJECTED = {"JOI": "an older joint-angle command", "JO6": "an older joint-angle command"}
_TOKEN = re.compile(r'"[^"\n]*"|#|"|[^\s#"]+')
#: The most frames a file may select with FRM (3DSSPP batch files list postures one by one; a bound keeps a
#: damaged frame number, e.g. 1e308, from making the reader run for ever).
MAX_FRAMES = 10_000


@dataclasses.dataclass
class _Token:
    text: str
    line: int
    quoted: bool = False


@dataclasses.dataclass
class _Frame:
    """The state of one 3DSSPP frame: the last posture command, the hand loads (SI, global) and the ANT record in
    effect when it last changed (0: none yet). Frames are shared (FRM's new frames, exports) and never changed in
    place: a command changes a copy (``_changed``)."""

    posture: tuple = ("JOA", NEUTRAL_JOA, None)  # (command, values, line)
    force: dict = dataclasses.field(default_factory=lambda: {"left": np.zeros(3), "right": np.zeros(3)})
    moment: dict = dataclasses.field(default_factory=lambda: {"left": np.zeros(3), "right": np.zeros(3)})
    ant: int = 0


def _changed(frames: list[_Frame], k: int, ant: int) -> _Frame:
    """frames[k] replaced by a copy of itself that the caller may change."""
    f = frames[k]
    frames[k] = dataclasses.replace(f, force=dict(f.force), moment=dict(f.moment), ant=ant)
    return frames[k]


def _tokens(text: str, source: str) -> list[_Token]:
    out = []
    for number, line in enumerate(text.splitlines(), 1):
        for m in _TOKEN.finditer(line):
            t = m.group()
            if t == '"':
                raise InputError("a quoted string is not closed on its line", source=source, line=number)
            quoted = t.startswith('"')
            out.append(_Token(t[1:-1] if quoted else t, number, quoted))
    return out


def _records(tokens: list[_Token], source: str) -> list[tuple[_Token, list[_Token]]]:
    if not tokens or tokens[0].text != HEADER or tokens[0].quoted:
        first = tokens[0] if tokens else _Token("", 1)
        raise InputError(
            f"expected the first token {HEADER}, found {first.text[:40]!r}: not a 3DSSPP batch file",
            source=source,
            line=first.line,
            field="header",
        )
    if len(tokens) < 2 or tokens[1].text != "#":
        raise InputError(f"expected '#' after {HEADER}", source=source, line=tokens[0].line, field="header")
    records, i = [], 2
    while i < len(tokens):
        command = tokens[i]
        end = next((j for j in range(i + 1, len(tokens)) if tokens[j].text == "#" and not tokens[j].quoted), None)
        if end is None:
            raise InputError(
                f"record {command.text[:20]!r} is not closed by '#' before the end of the file (truncated file?)",
                source=source,
                line=command.line,
                field=command.text[:20],
            )
        records.append((command, tokens[i + 1 : end]))
        i = end + 1
    return records


def _numbers(command: _Token, args: list[_Token], count: int, source: str, names=None) -> np.ndarray:
    if len(args) < count:
        where = args[-1].line if args else command.line
        raise InputError(
            f"{command.text} needs {count} numbers, found {len(args)}", source=source, line=where, field=command.text
        )
    return np.array(
        [
            parse_number(
                a.text, source, a.line, f"{command.text} argument {k + 1}" + (f" ({names[k]})" if names else "")
            )
            for k, a in enumerate(args[:count])
        ]
    )


def _choice(command: _Token, value: float, allowed: dict, what: str, source: str) -> int:
    if value not in allowed:
        choices = ", ".join(f"{k} ({v})" for k, v in allowed.items())
        raise InputError(f"{what} {value:g}: expected {choices}", source=source, line=command.line, field=command.text)
    return int(value)


def _select_frame(command: _Token, args: list[_Token], frames: list, current: int, source: str) -> int:
    words = [a.text for a in args]
    if words[:1] == ["FIRST"]:
        return 0
    if words[:1] == ["LAST"]:
        return len(frames) - 1
    relative = words[:1] in (["+"], ["-"])
    number_token = args[1] if relative and len(args) > 1 else (args[0] if args and not relative else None)
    if number_token is None:
        raise InputError(
            "FRM needs FIRST, LAST, a frame number n, '+ n' or '- n'", source=source, line=command.line, field="FRM"
        )
    n = parse_number(number_token.text, source, number_token.line, "FRM frame")
    if n != int(n):
        raise InputError(
            f"frame {number_token.text!r} is not a whole number",
            source=source,
            line=number_token.line,
            field="FRM frame",
        )
    target = current + n if words[0] == "+" else current - n if words[0] == "-" else n - 1
    if not 0 <= target < MAX_FRAMES:
        raise InputError(
            f"FRM selects frame {target + 1:.15g}: frames are numbered from 1 to at most {MAX_FRAMES}",
            source=source,
            line=command.line,
            field="FRM",
        )
    target = int(target)
    frames.extend([frames[-1]] * (target + 1 - len(frames)))  # a new frame starts as a copy of the last one
    return target


def read_batch(path: str | pathlib.Path, side: str = "right") -> TaskFile:
    """Read a 3DSSPP batch file into a task for one arm (``side``) and the subject of its ANT record; with several
    ANT records, one task per ANT (``TaskFile.tasks``: the rows exported under it, with its subject)."""
    source = str(path)
    records = _records(_tokens(read_text(path, "a 3DSSPP batch file"), source), source)
    units, auto, subjects = None, False, [(None, None)]  # (subject, ANT line); index 0: before any ANT
    frames, current, exported, notes = [_Frame()], 0, [], []  # exported: (frame, ANT index at the export)
    length, force, moment = INCH_M, POUND_FORCE_N, POUND_FORCE_N * INCH_M

    for command, args in records:
        name = command.text
        if command.quoted or (name not in ARITY and not EXTERNAL.match(name)):
            if name in REJECTED:
                raise InputError(
                    f"{name} is {REJECTED[name]} that 3DSSPP 7 no longer reads: give the posture as a "
                    "JOA record of 42 segment angles",
                    source=source,
                    line=command.line,
                    field=name,
                )
            hint = f" (commands are upper case: {name.upper()}?)" if name.upper() in ARITY else ""
            raise InputError(
                f"unknown command {name[:20]!r}{hint}: expected one of {', '.join(ARITY)}, EXA-EXN",
                source=source,
                line=command.line,
                field=name[:20],
            )
        ant = len(subjects) - 1
        frame = _changed(frames, current, ant) if name in ANALYSING else frames[current]
        if name == "DES":
            units = _choice(
                command,
                _numbers(command, args, 1, source, ["units"])[0],
                {ENGLISH: "English", METRIC: "metric"},
                "units",
                source,
            )
            length, force = (INCH_M, POUND_FORCE_N) if units == ENGLISH else (0.01, 1.0)
            moment = POUND_FORCE_N * INCH_M if units == ENGLISH else 1.0
        elif name == "ANT":
            sex, pct, height, weight = _numbers(command, args, 4, source, ["sex", "percentile", "height", "weight"])
            sex = SEXES[_choice(command, sex, SEXES, "sex", source)]
            pct = _choice(
                command,
                pct,
                {**{k: f"{v}th" for k, v in PERCENTILE_CODES.items()}, 3: "data entry"},
                "percentile",
                source,
            )
            if pct == 3:
                subject = Subject(
                    float(height * length),
                    float(weight * (POUND_KG if units == ENGLISH or units is None else 1.0)),
                    sex,
                )
            else:
                subject = Subject.percentile(PERCENTILE_CODES[pct] + sex[0].upper())
            subjects.append((checked_subject(subject, source, command.line, "ANT"), command.line))
        elif name == "JOA":
            frame.posture = ("JOA", _numbers(command, args, 42, source, JOA_NAMES), command.line)
        elif name == "LOC":
            frame.posture = ("LOC", _numbers(command, args, 117, source).reshape(39, 3) * length, command.line)
        elif name == "PPR":
            frame.posture = ("PPR", _numbers(command, args, 6, source).reshape(2, 3) * length, command.line)
        elif name == "HAN":
            values = _numbers(
                command,
                args,
                6,
                source,
                ["left magnitude", "left V", "left H", "right magnitude", "right V", "right H"],
            )
            for k, s in enumerate(("left", "right")):
                magnitude, v, h = values[3 * k : 3 * k + 3]
                v, h = np.radians(v), np.radians(h)
                frame.force[s] = magnitude * force * np.array([np.cos(v) * np.cos(h), np.cos(v) * np.sin(h), np.sin(v)])
        elif name in ("HCL", "HCR"):
            s = "left" if name == "HCL" else "right"
            values = _numbers(command, args, 6, source, ["Fx", "Fy", "Fz", "Mx", "My", "Mz"])
            frame.force[s], frame.moment[s] = values[:3] * force, values[3:] * moment
        elif name == "AUT":
            auto = bool(_choice(command, _numbers(command, args, 1, source)[0], {0: "off", 1: "on"}, "AUT", source))
        elif name == "FRM":
            current = _select_frame(command, args, frames, current, source)
        elif name == "PAU":
            _numbers(command, args, 1, source, ["milliseconds"])
        elif EXTERNAL.match(name):
            values = _numbers(command, args, 6, source, ["Fx", "Fy", "Fz", "Mx", "My", "Mz"])
            if np.any(values):
                notes.append(
                    f"{name} (line {command.line}): the external load on a joint other than the hand is "
                    "not part of the shoulder model's input and is ignored"
                )
        elif name == "SUP":
            notes.append(f"SUP (line {command.line}): support and seating do not change the arm's loads; ignored")
        if name == "EXP" or (auto and name in ANALYSING):
            exported.append((frames[current], len(subjects) - 1))

    if units is None:
        notes.append("no DES record: English units (in, lb) assumed, as 3DSSPP does")
    if not exported:
        notes.append("the file exports no frame (no EXP, AUT 0): the task has one row per frame")
        exported = [(f, f.ant) for f in frames]
    rows, straight, postures = [], 0, {}  # postures: the posture of each distinct frame state, computed once
    for frame, ant in exported:
        kind, values, line = frame.posture
        key = (id(frame.posture), ant if kind == "PPR" else None)
        if key not in postures:
            try:
                postures[key] = _frame_posture(kind, values, side, subjects[ant][0])
            except InputError as exc:  # e.g. a PPR hand point out of reach: point at the record
                raise InputError(str(exc), source=source, line=line, field=kind) from None
        row, was_straight = postures[key]
        straight += was_straight
        row = {
            **row,
            **{f"hand_force_{a}_N": frame.force[side][k] for k, a in enumerate("xyz")},
            **{f"hand_moment_{a}_Nm": frame.moment[side][k] for k, a in enumerate("xyz")},
        }
        rows.append(row)
    if straight:
        notes.append(f"{STRAIGHT_ELBOW_NOTE} ({straight} of {len(rows)} frames)")
    if any(f.posture[0] == "LOC" for f, _ in exported):
        notes.append("LOC: landmarks read in the export's joint-location order; forearm pronation set to 0")
    if any(f.posture[0] == "JOA" and f.posture[1][37] != 90 for f, _ in exported):  # a trunk not upright
        notes.append(TRUNK_ANGLE_NOTE)
    notes.append(STATIC_NOTE)
    task = task_from_rows(rows, source, side)
    groups = sorted({ant for _, ant in exported})
    if len(groups) == 1:
        return TaskFile(task, subjects[groups[0]][0], notes)
    at = np.array([ant for _, ant in exported])
    tasks = []
    for ant in groups:
        subject, line = subjects[ant]
        rows_of = np.flatnonzero(at == ant)
        part = task.iloc[rows_of].reset_index(drop=True)
        part["time_s"] = np.arange(len(part), dtype=float)
        tasks.append(TaskFile(part, subject, notes, name=f"ANT line {line}" if line else "before the first ANT"))
    who = ", ".join(f"{t.name}: {len(t.task)} rows ({t.subject.label if t.subject else '50M'})" for t in tasks)
    notes = notes + [
        f"{len(tasks)} tasks, one per anthropometry ({who}): `shoulder-fmu batch` analyses each "
        "with the subject its rows were exported under; a task table written from the file has all rows"
    ]
    return TaskFile(task, None, notes, tasks=tasks)


def _frame_posture(kind: str, values: np.ndarray, side: str, subject) -> tuple[dict, bool]:
    if kind == "JOA":
        offset = 0 if side == "left" else 15
        angles = dict(zip(SIDE_SEGMENT_ANGLES, values[offset : offset + 15]))
        return posture_from_segment_angles(angles, trunk_from_3dsspp(*values[37:42]), side)
    if kind == "LOC":
        points = dict(zip(JOINT_LOCATION_NAMES, values))
        return posture_from_vectors(
            *arm_vectors_from_joint_locations(points, side), 0.0, trunk_from_joint_locations(points), side
        )
    from shoulder_fmu.posture import reach_posture  # PPR: the model's own posture prediction for the hand point

    if subject is None:
        raise InputError("PPR needs the subject: put an ANT record before it")
    target = values[0 if side == "left" else 1]
    row = reach_posture(subject, target, side=side)
    return {k: v for k, v in row.items() if k.endswith("_deg")}, False


def write_batch(
    task: pd.DataFrame,
    path: str | pathlib.Path,
    subject: Subject,
    units: str = "metric",
    title: str = "shoulder-fmu task",
) -> None:
    """Write a task as a 3DSSPP batch file: DES, ANT, then per frame JOA (the analysed arm from the model's
    forward kinematics, the other arm hanging), the hand load as HCR/HCL, and EXP."""
    from shoulder_fmu.task import task_side, validate_task

    task = validate_task(task)
    side = task_side(task) or "right"
    if units not in ("metric", "english"):
        raise InputError(f"units {units!r}: expected 'metric' or 'english'", field="units")
    length, force = (0.01, 1.0) if units == "metric" else (INCH_M, POUND_FORCE_N)
    moment = 1.0 if units == "metric" else POUND_FORCE_N * INCH_M
    joints = joint_locations_from_task(task, subject, side)
    code = next((c for c, label in PERCENTILE_CODES.items() if subject.name == label + subject.sex[0].upper()), 3)
    mass = subject.mass_kg / (1.0 if units == "metric" else POUND_KG)
    lines = [
        f"{HEADER} #",
        f'DES {METRIC if units == "metric" else ENGLISH} "{title}" "shoulder-fmu" "" "" #',
        f"ANT {0 if subject.sex == 'male' else 1} {code} {subject.stature_m / length:.4f} {mass:.4f} #",
        "AUT 0 #",
    ]
    offset = 0 if side == "left" else 15
    for i in range(len(task)):
        joa = NEUTRAL_JOA.copy()
        vectors = (
            joints["elbow"][i] - joints["gh"][i],
            joints["wrist"][i] - joints["elbow"][i],
            joints["grip"][i] - joints["wrist"][i],
        )
        (joa[offset + 5], joa[offset + 6]), (joa[offset + 3], joa[offset + 4]), (joa[offset], joa[offset + 1]) = (
            segment_angles(v, side) for v in vectors
        )
        joa[offset + 2] = task.forearm_pronation_deg[i]
        joa[37:40] = 90.0 - task.trunk_flexion_deg[i], task.trunk_axial_rotation_deg[i], task.trunk_lateral_bend_deg[i]
        f = task.loc[i, [f"hand_force_{a}_N" for a in "xyz"]].to_numpy(float) / force
        m = task.loc[i, [f"hand_moment_{a}_Nm" for a in "xyz"]].to_numpy(float) / moment
        lines += [
            f"COM frame {i + 1}, time {task.time_s[i]:g} s #",
            "JOA " + " ".join(f"{a:.3f}" for a in joa[:15]),
            "    " + " ".join(f"{a:.3f}" for a in joa[15:30]),
            "    " + " ".join(f"{a:.3f}" for a in joa[30:]) + " #",
            f"{'HCL' if side == 'left' else 'HCR'} " + " ".join(f"{v:.4f}" for v in (*f, *m)) + " #",
            "EXP #",
        ]
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
