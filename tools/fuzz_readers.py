"""Seeded fuzzing of every file reader on mutants of real files (docs/adapters.md, "Hostile files").

Each mutant is a seed file changed 1-4 times (bits flipped, bytes set to 0/0xff/extremes, 16- and 32-bit words
set to extreme counts, ranges deleted, duplicated or filled with random bytes, the file cut; in text, numbers
replaced by 1e308, -1, nan, ... and lines deleted, doubled or swapped; tokens of the formats inserted), then read
with the format's reader and with the dispatcher detecting the format (read_task_any; C3D only once, each read runs
a child process). A read must end, within TIMEOUT_S, in a task or in an InputError with a one-line message.
Everything else is counted: other exceptions (with their type and place), reads that take longer (hangs), worker
processes that die (crashes, memory exhaustion under the worker's 4 GiB address-space limit). Mutant i of a format is the same for the same --seed on any machine.

    .venv/bin/python tools/fuzz_readers.py --mutants 10000 --jobs 2          # all formats, figures for the docs
    .venv/bin/python tools/fuzz_readers.py --mutants 200 --formats c3d,bvh   # a quick look

Exit status 0 when every read ended in a task or an InputError, 1 otherwise. A smaller sample runs in the test
suite (tests/test_fuzz_files.py).
"""

from __future__ import annotations

import argparse
import collections
import concurrent.futures
import dataclasses
import pathlib
import re
import resource
import signal
import sys
import tempfile
import time
import traceback

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
DATA = REPO / "data"
FIXTURES = REPO / "tests" / "fixtures"
TIMEOUT_S = 5.0
WORKER_MEMORY = 4 * 2**30
CHUNK = 25


def _seed_files() -> dict[str, list[pathlib.Path]]:
    """Format -> the files its mutants are made from: real recordings where the format has them (C3D, TRC,
    OpenSim), else the fixtures written from the formats' documents (3DSSPP, Jack, BVH skeleton families)."""
    motion = DATA / "motion"
    return {
        "c3d": [motion / "kineticstoolkit_tennis_2players" / "kinematics_tennis_serve_2players.c3d"],
        "trc": [motion / "pyomeca_box_handling" / "markers.trc"],
        "opensim": [motion / "pyomeca_box_handling" / "inverse_kin.mot", DATA / "rmr_ik" / "ABD01.mot"],
        "3dsspp-batch": sorted((FIXTURES / "3dsspp").glob("*.txt")),
        "3dsspp-export": sorted((FIXTURES / "3dsspp").glob("*.exp")),
        "bvh": sorted((FIXTURES / "bvh").glob("*.bvh")),
        "process-simulate": sorted((FIXTURES / "jack").glob("*.csv")),
        "task": sorted((FIXTURES / "tasks").glob("*.csv")),
    }


#: reader options per format: the real C3D has two subjects, of which one is converted
OPTIONS = {"c3d": {"subject_prefix": "Viktor"}}
#: joint mappings of the OpenSim seed files' coordinates (without one a .mot of model coordinates is refused
#: before its numbers are read): the humerothoracic angles and the elbow, one to one
MOT_MAPPINGS = {
    name: "[angles.right]\n"
    + "".join(
        f"{model} = {{ sources = {{ {coordinate} = 1.0 }} }}\n"
        for model, coordinate in zip(
            (
                "shoulder_plane_of_elevation_deg",
                "shoulder_elevation_deg",
                "shoulder_axial_rotation_deg",
                "elbow_flexion_deg",
            ),
            coordinates,
        )
    )
    for name, coordinates in {
        "inverse_kin.mot": ("shoulder_plane", "shoulder_ele", "shoulder_rotation", "elbow_flexion"),
        "ABD01.mot": ("plane_elv", "shoulder_elv", "axial_rot", "elbow_flexion"),
    }.items()
}


def _readers(fmt: str, seed_file: pathlib.Path, tmp: str) -> list:
    """The readers of a seed file's mutants, with the options it needs (a mapping file written into tmp): the
    format's, and the dispatcher detecting the format from the content, but for C3D (its detection reads one byte;
    each read runs a child process)."""
    from shoulder_fmu.formats import read_task_any

    options = dict(OPTIONS.get(fmt, {}))
    if seed_file.name in MOT_MAPPINGS:
        options["mapping"] = pathlib.Path(tmp) / f"{seed_file.stem}_mapping.toml"
        options["mapping"].write_text(MOT_MAPPINGS[seed_file.name])
    formats = [fmt] if fmt == "c3d" else [fmt, None]
    return [lambda path, f=f: read_task_any(path, format=f, **options) for f in formats]


NUMBERS = [
    b"1e308",
    b"-1e308",
    b"nan",
    b"inf",
    b"0",
    b"-0",
    b"999999999999",
    b"1e-308",
    b"-1",
    b"",
    b"65535",
    b"4294967296",
    b"0x10",
    b"1,5",
]
TOKENS = [
    b"#",
    b",",
    b"\t",
    b'"',
    b"{",
    b"}",
    b"\n",
    b"endheader",
    b"ROOT",
    b"JOINT",
    b"End Site",
    b"MOTION",
    b"Frames:",
    b"CHANNELS 6",
    b"OFFSET",
    b"seg ang",
    b"jnt loc",
    b"ANT 0 3 0 0 #",
    b"FRM 1e308 #",
    b"LOC #",
    b"\x00",
    b"\xff\xfe",
    b"PathFileType",
    b"mixamorig:",
    b"time_s",
    b"nRows=99999999",
]
EXTREME_WORDS = [0, 1, 0x7F, 0x80, 0xFF, 0x7FFF, 0x8000, 0xFFFF, 0x7FFFFFFF, 0x80000000, 0xFFFFFFFF]
_NUMBER = re.compile(rb"-?\d+(\.\d+)?([eE][-+]?\d+)?")


def mutate(seed: bytes, rng: np.random.Generator, hot: int = 0) -> bytes:
    """1-4 random changes of ``seed``. Positions fall in the first ``hot`` bytes (a binary file's header and
    parameters) seven times out of ten."""
    data = bytearray(seed)
    text = not any(b in seed[:4096] for b in (0, 1, 2, 3))

    def pos() -> int:
        if not data:
            return 0
        if hot and rng.random() < 0.7:
            return int(rng.integers(0, min(hot, len(data))))
        return int(rng.integers(0, len(data)))

    for _ in range(int(rng.integers(1, 5))):
        kind = int(rng.integers(0, 10 if text else 7))
        i = pos()
        if kind == 0 and data:  # flip a bit
            data[i] ^= 1 << int(rng.integers(0, 8))
        elif kind == 1 and data:  # a byte to an extreme or random value
            data[i] = int(rng.choice([0, 1, 0x7F, 0x80, 0xFF, int(rng.integers(0, 256))]))
        elif kind == 2:  # a 16- or 32-bit word to an extreme count
            width = int(rng.choice([2, 4]))
            word = int(rng.choice(EXTREME_WORDS)) & (2 ** (8 * width) - 1)
            data[i : i + width] = word.to_bytes(width, "little" if rng.random() < 0.5 else "big")
        elif kind == 3:  # delete a range
            del data[i : i + int(rng.integers(1, 65))]
        elif kind == 4:  # duplicate a range
            j = i + int(rng.integers(1, 257))
            data[i:i] = data[i:j]
        elif kind == 5:  # random bytes over a range
            n = int(rng.integers(1, 17))
            data[i : i + n] = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
        elif kind == 6:  # cut the file
            del data[i:]
        elif kind == 7:  # a number replaced
            numbers = list(_NUMBER.finditer(bytes(data)))
            if numbers:
                m = numbers[int(rng.integers(0, len(numbers)))]
                data[m.start() : m.end()] = NUMBERS[int(rng.integers(0, len(NUMBERS)))]
        elif kind == 8:  # a line deleted, doubled or swapped
            lines = bytes(data).split(b"\n")
            if len(lines) > 1:
                a, b = (int(v) for v in rng.integers(0, len(lines), 2))
                op = int(rng.integers(0, 3))
                if op == 0:
                    del lines[a]
                elif op == 1:
                    lines.insert(a, lines[a])
                else:
                    lines[a], lines[b] = lines[b], lines[a]
                data = bytearray(b"\n".join(lines))
        else:  # a format's token inserted
            data[i:i] = TOKENS[int(rng.integers(0, len(TOKENS)))]
    return bytes(data)


@dataclasses.dataclass
class Outcome:
    fmt: str
    index: int
    kind: str  # "task", "input_error", "other_exception", "hang", "crash"
    seconds: float
    detail: str = ""


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang()


def _worker_start(formats: list[str]) -> None:
    """Limits, and every reader's imports done once before anything is timed (a seed file read per format)."""
    resource.setrlimit(resource.RLIMIT_AS, (WORKER_MEMORY, WORKER_MEMORY))
    signal.signal(signal.SIGALRM, _alarm)
    import warnings

    import shoulder_fmu as sf

    warnings.simplefilter("ignore")  # input warnings (a mutant may well look doubtful) and numpy's are not counted

    with tempfile.TemporaryDirectory(prefix="fuzz_") as tmp:
        for fmt in formats:
            seed_file = _seed_files()[fmt][0]
            try:
                _readers(fmt, seed_file, tmp)[0](seed_file)
            except sf.InputError:
                pass


def _mutant(fmt: str, index: int, seed: int, seeds: dict) -> tuple[bytes, pathlib.Path]:
    files = seeds[fmt]
    rng = np.random.default_rng([seed, sorted(seeds).index(fmt), index])
    source = files[int(rng.integers(0, len(files)))]
    raw = source.read_bytes()
    hot = 2048 if fmt == "c3d" else 0  # the real C3D's header and parameter blocks
    return mutate(raw, rng, hot), source


def check(fmt: str, indices: list[int], seed: int, timeout_s: float = TIMEOUT_S) -> list[Outcome]:
    """Read mutants ``indices`` of a format (in a worker process)."""
    import shoulder_fmu as sf

    seeds = _seed_files()
    out, readers = [], {}  # seed file -> its mutants' readers
    with tempfile.TemporaryDirectory(prefix="fuzz_") as tmp:
        for index in indices:
            data, source = _mutant(fmt, index, seed, seeds)
            if source not in readers:
                readers[source] = _readers(fmt, source, tmp)
            path = pathlib.Path(tmp) / f"mutant{source.suffix}"
            path.write_bytes(data)
            started = time.perf_counter()
            kind, detail = "task", ""
            signal.setitimer(signal.ITIMER_REAL, timeout_s)
            try:
                for reader in readers[source]:
                    try:
                        reader(path)
                    except sf.InputError as exc:
                        kind = "input_error"
                        if "\n" in str(exc) or not str(exc):
                            kind, detail = "other_exception", f"InputError not one line: {str(exc)[:200]!r}"
                            break
            except _Hang:
                kind = "hang"
            except Exception as exc:  # anything but InputError is what the fuzzing looks for
                place = traceback.extract_tb(exc.__traceback__)[-1]
                kind = "other_exception"
                detail = f"{type(exc).__name__} at {pathlib.Path(place.filename).name}:{place.lineno}: {str(exc)[:120]}"
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            out.append(Outcome(fmt, index, kind, time.perf_counter() - started, detail))
    return out


def run(
    formats: list[str], mutants: int, seed: int, jobs: int = 1, timeout_s: float = TIMEOUT_S, progress=None
) -> dict[str, dict]:
    """Counts per format: mutants, tasks, input_errors, other_exceptions, hangs, crashes, slowest_s, examples."""
    results: dict[str, list[Outcome]] = {f: [] for f in formats}
    pending = [(f, list(range(k, min(k + CHUNK, mutants)))) for f in formats for k in range(0, mutants, CHUNK)]
    while pending:
        with concurrent.futures.ProcessPoolExecutor(jobs, initializer=_worker_start, initargs=(formats,)) as pool:
            futures = {pool.submit(check, f, idx, seed, timeout_s): (f, idx) for f, idx in pending}
            pending, broken = [], []
            for future in concurrent.futures.as_completed(futures):
                f, idx = futures[future]
                try:
                    results[f] += future.result()
                    if progress:
                        progress(f, len(results[f]))
                except concurrent.futures.process.BrokenProcessPool:
                    broken.append((f, idx))
        for f, idx in broken:  # a worker died: find the mutant that killed it, one at a time in a fresh process
            for index in idx:
                with concurrent.futures.ProcessPoolExecutor(1, initializer=_worker_start, initargs=([f],)) as single:
                    try:
                        results[f] += single.submit(check, f, [index], seed, timeout_s).result()
                    except concurrent.futures.process.BrokenProcessPool:
                        results[f].append(Outcome(f, index, "crash", 0.0, "the worker process died"))
    summary = {}
    for f, outcomes in results.items():
        counts = collections.Counter(o.kind for o in outcomes)
        bad = [o for o in outcomes if o.kind not in ("task", "input_error")]
        summary[f] = {
            "mutants": len(outcomes),
            "tasks": counts["task"],
            "input_errors": counts["input_error"],
            "other_exceptions": counts["other_exception"],
            "hangs": counts["hang"],
            "crashes": counts["crash"],
            "slowest_s": max((o.seconds for o in outcomes), default=0.0),
            "examples": [f"mutant {o.index}: {o.kind} {o.detail}" for o in sorted(bad, key=lambda o: o.index)[:5]],
        }
    return summary


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mutants", type=int, default=10_000, help="mutants per format (default 10000)")
    parser.add_argument("--seed", type=int, default=13, help="random seed (default 13)")
    parser.add_argument("--formats", default=",".join(_seed_files()), help="comma-separated formats (default all)")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    parser.add_argument(
        "--timeout", type=float, default=TIMEOUT_S, help=f"seconds a read may take (default {TIMEOUT_S})"
    )
    args = parser.parse_args(argv)
    formats = [f.strip() for f in args.formats.split(",") if f.strip()]
    seeds = _seed_files()
    unknown = [f for f in formats if f not in seeds or not seeds[f]]
    if unknown:
        parser.error(f"no seed files for {', '.join(unknown)} (formats: {', '.join(seeds)})")
    started = time.perf_counter()
    summary = run(
        formats,
        args.mutants,
        args.seed,
        args.jobs,
        args.timeout,
        progress=lambda f, n: print(f"  {f}: {n}", file=sys.stderr, flush=True) if n % 1000 == 0 else None,
    )
    print(
        f"seed {args.seed}, {args.mutants} mutants per format, read by the format's reader and by the detecting one; "
        f"a read may take {args.timeout:g} s; {time.perf_counter() - started:.0f} s in all"
    )
    print(
        f"{'format':16} {'mutants':>8} {'task':>6} {'InputError':>10} {'other exc.':>10} {'hangs':>6} {'crashes':>8} "
        f"{'slowest s':>9}  seed files"
    )
    for f in formats:
        s = summary[f]
        print(
            f"{f:16} {s['mutants']:8d} {s['tasks']:6d} {s['input_errors']:10d} {s['other_exceptions']:10d} "
            f"{s['hangs']:6d} {s['crashes']:8d} {s['slowest_s']:9.2f}  {', '.join(p.name for p in seeds[f])}"
        )
        for example in s["examples"]:
            print(f"    {example}")
    failed = any(s["other_exceptions"] or s["hangs"] or s["crashes"] for s in summary.values())
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
