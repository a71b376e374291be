"""A sample of the seeded fuzzing of tools/fuzz_readers.py (its full run, 10,000 mutants of real files per
format, is in docs/adapters.md): every mutant read ends in a task or in a one-line InputError, none crashes a
process, none takes longer than 5 s."""

import importlib.util
import sys

import pytest
from support import REPO

spec = importlib.util.spec_from_file_location("fuzz_readers", REPO / "tools" / "fuzz_readers.py")
fuzz = sys.modules["fuzz_readers"] = importlib.util.module_from_spec(spec)  # forked workers find it by name
spec.loader.exec_module(fuzz)

#: mutants per format in the test suite (C3D reads run a child process each, ~0.6 s)
SAMPLE = {"c3d": 16}
FORMATS = [f for f, files in fuzz._seed_files().items() if files]


def test_every_format_has_seed_files():
    assert set(FORMATS) == set(fuzz._seed_files())


@pytest.mark.parametrize("fmt", FORMATS)
def test_mutants_of_real_files_end_in_a_task_or_an_input_error(fmt):
    counts = fuzz.run([fmt], SAMPLE.get(fmt, 40), seed=2026, jobs=1)[fmt]
    assert counts["other_exceptions"] == counts["hangs"] == counts["crashes"] == 0, counts["examples"]
    assert counts["tasks"] + counts["input_errors"] == counts["mutants"] == SAMPLE.get(fmt, 40)
    assert counts["slowest_s"] < fuzz.TIMEOUT_S


def test_the_mutants_are_the_same_for_the_same_seed():
    import numpy as np

    seeds = fuzz._seed_files()
    first = [fuzz._mutant("3dsspp-batch", i, 7, seeds) for i in range(5)]
    assert first == [fuzz._mutant("3dsspp-batch", i, 7, seeds) for i in range(5)]
    assert len({m for m, _ in first}) == 5
    rng = np.random.default_rng(1)
    assert all(fuzz.mutate(b"0123456789" * 10, rng) != b"0123456789" * 10 for _ in range(20))
