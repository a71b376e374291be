"""Fuzzing every reader: valid files cut, spliced and sprinkled with random text, and plain random bytes, either
read or give an InputError with a one-line message; no other exception escapes."""

import pathlib
import tempfile
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support import DATA, REPO, make_task

import shoulder_fmu as sf
from shoulder_fmu.adapters.jack import load_mapping, read_bvh_task, read_process_simulate, write_bvh_task
from shoulder_fmu.adapters.threedsspp import read_batch, read_export
from shoulder_fmu.formats import read_task_any
from shoulder_fmu.formats.c3d import read_c3d
from shoulder_fmu.formats.markers import markers_to_task
from shoulder_fmu.formats.opensim import read_mot_task
from shoulder_fmu.formats.trc import read_trc
from shoulder_fmu.writers import write_table

FIXTURES = REPO / "tests" / "fixtures" / "3dsspp"


def _seeds() -> dict[str, bytes]:
    task = make_task(3, dt=0.1, shoulder_elevation_deg=[20, 40, 60], elbow_flexion_deg=30)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        write_table(task, tmp / "t.mot")
        write_bvh_task(task, tmp / "t.bvh", sf.Subject.percentile("50M"))
        seeds = {"mot": (tmp / "t.mot").read_bytes(), "bvh": (tmp / "t.bvh").read_bytes()}
    trial = (DATA / "motion" / "pyomeca_box_handling" / "markers.trc").read_text().splitlines()
    seeds["trc"] = "\n".join(trial[:12]).encode()
    seeds["batch"] = (FIXTURES / "lift_english.txt").read_bytes()
    seeds["export"] = (FIXTURES / "shelf_metric.exp").read_text().splitlines()[0].encode()
    columns = sorted(load_mapping().sources("right"))
    seeds["ps"] = (
        "time_s,"
        + ",".join(f"{c}_rad" for c in columns)
        + "\n"
        + "".join(f"{t}," + ",".join(["0.3"] * len(columns)) + "\n" for t in (0, 0.1))
    ).encode()
    seeds["mapping"] = (REPO / "shoulder_fmu" / "formats" / "default_mapping.toml").read_bytes()
    return seeds


SEEDS = _seeds()
READERS = {
    "batch": read_batch,
    "export": read_export,
    "mot": read_mot_task,
    "trc": lambda p: markers_to_task(read_trc(p)),
    "bvh": read_bvh_task,
    "ps": read_process_simulate,
    "mapping": load_mapping,
    "c3d": read_c3d,
}
SEED_OF = {"c3d": "trc"}


@st.composite
def mutated(draw, seed: bytes):
    data = bytearray(seed)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["cut", "delete", "insert", "replace", "duplicate"]))
        i = draw(st.integers(0, max(len(data) - 1, 0)))
        j = draw(st.integers(i, min(len(data), i + 40)))
        junk = draw(
            st.one_of(
                st.binary(max_size=12),
                st.sampled_from(
                    [
                        b"#",
                        b",",
                        b"\t",
                        b"\n",
                        b" ",
                        b"nan",
                        b"-",
                        b"1e999",
                        b"{",
                        b"}",
                        b'"',
                        b"=",
                        b"seg ang",
                        b"JOA",
                        b"0",
                        b"ROOT",
                        b"endheader",
                    ]
                ),
            )
        )
        if kind == "cut":
            del data[i:]
        elif kind == "delete":
            del data[i:j]
        elif kind == "insert":
            data[i:i] = junk
        elif kind == "replace":
            data[i:j] = junk
        else:
            data[i:i] = data[i:j]
    return bytes(data)


def check(reader, data: bytes):
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.errors.InputWarning)  # a mutant may well look doubtful
        path = pathlib.Path(tmp) / "fuzz.dat"
        path.write_bytes(data)
        for read in (reader, read_task_any):
            try:
                read(path)
            except sf.InputError as exc:
                assert "\n" not in str(exc) and str(exc)


SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None)


@pytest.mark.parametrize("name", READERS)
def test_mutated_files_give_input_errors_only(name):
    @SETTINGS
    @given(data=mutated(SEEDS[SEED_OF.get(name, name)]))
    def run(data):
        check(READERS[name], data)

    run()


@pytest.mark.parametrize("name", READERS)
def test_random_bytes_give_input_errors_only(name):
    @SETTINGS
    @given(data=st.binary(max_size=300))
    def run(data):
        check(READERS[name], data)

    run()


def test_the_seeds_themselves_read():
    for name, reader in READERS.items():
        if name != "c3d":
            with tempfile.TemporaryDirectory() as tmp:
                path = pathlib.Path(tmp) / f"seed.{name}"
                path.write_bytes(SEEDS[name])
                assert reader(path) is not None
