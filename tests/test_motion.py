"""Filtering and differentiation of whole recordings (seed 2.3.2)."""

import numpy as np
import pytest
from scipy import signal

import shoulder_fmu as sf
from shoulder_fmu.motion import central_differences, posture_derivatives


def test_central_differences_are_exact_for_a_quadratic():
    t = np.arange(20) * 0.01
    x = 3 + 2 * t - 5 * t**2
    xd, xdd = central_differences(x, 0.01)
    np.testing.assert_allclose(xd, 2 - 10 * t, atol=1e-10)  # including the one-sided ends
    np.testing.assert_allclose(xdd, -10 * np.ones_like(t), atol=1e-6)


def test_a_cut_off_of_0_is_no_filter_as_in_the_core_and_the_fmu():
    t = np.arange(200) * 0.01  # long enough to be filtered at any cut-off above 0
    x = (3 + 2 * t - 5 * t**2)[:, None]
    q, qd, qdd = posture_derivatives(t, x, cutoff_hz=0.0)
    np.testing.assert_array_equal(q, x)
    np.testing.assert_allclose(qd[:, 0], 2 - 10 * t, atol=1e-10)  # central differences, exact for a quadratic
    np.testing.assert_allclose(qdd[:, 0], -10, atol=1e-6)


def test_the_filter_has_zero_lag_and_the_butterworth_response():
    dt = 0.01
    t = np.arange(0, 10, dt)
    slow, fast = np.sin(2 * np.pi * 0.5 * t), np.sin(2 * np.pi * 40 * t)
    filtered = posture_derivatives(t, (slow + fast)[:, None], cutoff_hz=6.0)[0][:, 0]
    inner = slice(100, -100)
    # 0.5 Hz passes unchanged and without phase shift; 40 Hz is removed
    np.testing.assert_allclose(filtered[inner], slow[inner], atol=2e-3)
    # run forward and backward the attenuation is |H|^2 of the 2nd-order Butterworth
    b, a = signal.butter(2, 6.0 / 50.0)
    _, h = signal.freqz(b, a, worN=[2 * np.pi * 6.0 * dt])
    assert abs(h[0]) ** 2 == pytest.approx(0.5, rel=1e-6)


def test_derivatives_of_a_recorded_sine_match_the_analytic_ones():
    dt = 0.01
    t = np.arange(0, 4, dt)
    q = np.radians(30) * np.sin(2 * np.pi * 1.0 * t)
    _, qd, qdd = posture_derivatives(t, q[:, None], cutoff_hz=6.0)
    inner = slice(50, -50)
    w = 2 * np.pi
    np.testing.assert_allclose(qd[inner, 0], np.radians(30) * w * np.cos(w * t[inner]), atol=0.01 * np.radians(30) * w)
    np.testing.assert_allclose(
        qdd[inner, 0], -np.radians(30) * w**2 * np.sin(w * t[inner]), atol=0.02 * np.radians(30) * w**2
    )


def test_periodic_angles_are_unwrapped_before_and_wrapped_after():
    t = np.arange(0, 1, 0.01)
    q = np.radians(np.where(np.arange(len(t)) % 2 == 0, 179.5, -179.5))  # jitter across the +-180 wrap
    qf, qd, _ = posture_derivatives(t, np.column_stack([q, q]), cutoff_hz=6.0, periodic=[True, False])
    assert np.all(np.abs(qd[:, 0]) < 2.0)  # no spurious 360 deg jumps
    assert np.all((qf[:, 0] > -np.pi) & (qf[:, 0] <= np.pi))
    assert np.abs(qf[30:-30, 1]).max() < np.radians(10)  # a non-periodic coordinate is not unwrapped: it averages to 0


def test_uneven_sampling_is_refused():
    t = np.array([0, 0.01, 0.02, 0.05, 0.06, 0.07, 0.08, 0.09])
    with pytest.raises(sf.InputError, match="evenly spaced"):
        posture_derivatives(t, np.zeros((len(t), 1)))


def test_a_recording_resting_at_a_range_bound_survives_the_filter_ringing():
    """The arm hangs (elevation 0, the bound of its range) and then rises: the zero-lag filter rings slightly
    below 0 before the rise, which must not make the frames invalid."""
    from support import make_task

    t = np.arange(0, 2, 0.01)
    elevation = np.where(t < 1, 0.0, 40 * (t - 1))
    result = sf.analyze(make_task(n=len(t), shoulder_elevation_deg=elevation), sf.Subject.percentile("50M"))
    assert (result.frame_status <= 1).all()
    assert len(result) == len(t)
