"""ShoulderModel.run through the core's two stages (sm_run_prepare, sm_run_solve) in two threads: the outputs and
statuses of sm_run on one instance, bit for bit, whatever the blocks, the side, the girdle or the frames' status;
and in one thread (threads=1, the batch's workers) likewise."""

from __future__ import annotations

import numpy as np
import pytest

import shoulder_fmu as sf
from shoulder_fmu import _native as nat
from shoulder_fmu import model as model_module
from shoulder_fmu.analysis import POSTURE_MAX, POSTURE_MIN
from shoulder_fmu.model import ShoulderModel

ELEVATION = nat.INPUTS.index(next(r for r in nat.INPUTS if r["name"] == "shoulder_elevation"))
GIRDLE_OUT = nat.OUTPUT_INDEX["clavicle_protraction"]


def sm_run(model: ShoulderModel, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, str]:
    """The frames through sm_run on a new instance of the model (one thread, one instance, frame after frame):
    outputs, statuses and the last frame's message."""
    data = nat.ctypes.c_void_p()
    assert nat.sm_data_create(model._model, nat.ctypes.byref(data)) == nat.OK
    out, status = np.zeros((len(x), nat.NOUT)), np.zeros(len(x), dtype=np.intc)
    try:
        nat.sm_run(model._model, data, len(x), nat.as_double_ptr(x), nat.as_double_ptr(out), nat.as_int_ptr(status))
        return out, status, nat.sm_data_message(data).decode()
    finally:
        nat.sm_data_free(data)


def motion(n: int, rng: np.random.Generator, jumps: bool) -> np.ndarray:
    """Native inputs: a reach with every joint moving and a changing hand load, with rates and accelerations;
    ``jumps``: every 7th frame a random posture far from the last (the warm starts start far away)."""
    t = np.arange(n) * 0.01
    x = np.zeros((n, nat.NINPUT_DOUBLES))
    middle, half = (POSTURE_MIN + POSTURE_MAX) / 2, np.minimum((POSTURE_MAX - POSTURE_MIN) / 2, np.pi / 2)
    for j in range(nat.NQ):
        x[:, j] = middle[j] + 0.6 * half[j] * np.sin(2 * np.pi * t / (1.1 + 0.37 * j) + j)
        x[:, nat.NIN + j] = 0.6 * half[j] * 2 * np.pi / (1.1 + 0.37 * j) * np.cos(2 * np.pi * t / (1.1 + 0.37 * j) + j)
        x[:, nat.NIN + nat.NQ + j] = -rng.uniform(1, 20)
    x[:, nat.NQ + 2] = -(20 + 60 * (0.5 + 0.5 * np.sin(t)))  # hand force z, N: 20-80 N, beyond capacity at times
    if jumps:
        x[::7, : nat.NQ] = rng.uniform(POSTURE_MIN, POSTURE_MAX, (len(x[::7]), nat.NQ))
    return x


@pytest.mark.parametrize(
    "side, dynamics, jumps, block, threads",
    [
        ("right", False, True, 256, 2),
        ("left", True, False, 64, 2),
        ("right", True, True, 37, 2),
        ("left", True, True, 40, 1),
    ],
)
def test_two_stages_give_sm_run_bit_for_bit(monkeypatch, side, dynamics, jumps, block, threads):
    monkeypatch.setattr(model_module, "STAGE_BLOCK", block)
    rng = np.random.default_rng(14)
    x = motion(3 * block + 17, rng, jumps)  # a partial last block
    x[block - 1, ELEVATION] = 7.0  # outside the supported range: discarded, at a block's end
    x[block + 3, 2] = np.nan  # an error
    x[-1, ELEVATION] = -7.0  # the last frame's message is the one kept
    model = ShoulderModel(sf.Subject.percentile("50M"), sf.Options(side=side, dynamics=dynamics), threads)
    out, status = model.run(x)
    expected_out, expected_status, expected_message = sm_run(model, x)
    assert {nat.OK, nat.DISCARD, nat.ERROR} <= set(status) and np.any(out[:, nat.OUTPUT_INDEX["capacity_exceeded"]])
    np.testing.assert_array_equal(status, expected_status)
    np.testing.assert_array_equal(out, expected_out)
    assert nat.sm_data_message(model._data).decode() == expected_message != ""


def test_consecutive_runs_and_a_measured_girdle_continue_as_one_sm_run(monkeypatch):
    """Three calls (one of them shorter than a block) carry both warm starts on; half the frames have a measured
    girdle (the rhythm's angles, moved by 2 deg), switched on and off mid-block."""
    monkeypatch.setattr(model_module, "STAGE_BLOCK", 50)
    model = ShoulderModel(sf.Subject.percentile("5F"), sf.Options(dynamics=False))
    x = motion(400, np.random.default_rng(3), jumps=False)
    girdle, _, _ = sm_run(model, x)
    measured = (np.arange(len(x)) // 30) % 2 == 1
    g = nat.GIRDLE_INPUT
    x[measured, g : g + nat.NGIRDLE] = girdle[measured, GIRDLE_OUT : GIRDLE_OUT + nat.NGIRDLE] + np.radians(2.0)
    x[measured, nat.GIRDLE_MEASURED] = 1.0
    parts = [model.run(x[a:b]) for a, b in [(0, 170), (170, 201), (201, 400)]]
    expected_out, expected_status, _ = sm_run(model, x)
    np.testing.assert_array_equal(np.concatenate([s for _, s in parts]), expected_status)
    np.testing.assert_array_equal(np.concatenate([o for o, _ in parts]), expected_out)
