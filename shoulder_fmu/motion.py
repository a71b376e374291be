"""Whole-recording kinematics before the core is called (seed 2.3.2): a second-order Butterworth low-pass,
run forward and backward (zero lag), then the central differences of the seed's eqs. 1-2."""

from __future__ import annotations

import numpy as np

from shoulder_fmu.errors import InputError

#: scipy's filtfilt needs more samples than its default padding (3 x filter order for order 2).
MIN_FRAMES_TO_FILTER = 7


def sample_interval(time_s: np.ndarray) -> float:
    """The constant frame interval of a recording; raises if the sampling is not uniform (within 1 %)."""
    dt = np.diff(time_s)
    step = float(np.median(dt))
    if np.any(np.abs(dt - step) > 0.01 * step):
        row = int(np.flatnonzero(np.abs(dt - step) > 0.01 * step)[0]) + 1
        raise InputError(f"frames must be evenly spaced in time for filtering and differentiation (interval {step:g} s, "
                         f"but row {row} differs): resample the task or analyse it statically", field="time_s")
    return step


def lowpass(x: np.ndarray, dt: float, cutoff_hz: float = 6.0) -> np.ndarray:
    """Zero-lag second-order Butterworth low-pass along axis 0 (scipy filtfilt)."""
    from scipy import signal  # here, not at the top: importing scipy.signal is two thirds of importing the package

    nyquist = 0.5 / dt
    if not 0 < cutoff_hz < nyquist:
        raise InputError(f"filter cut-off {cutoff_hz} Hz must lie between 0 and the Nyquist frequency {nyquist:g} Hz",
                         field="filter_cutoff_hz")
    b, a = signal.butter(2, cutoff_hz / nyquist)
    return signal.filtfilt(b, a, x, axis=0)


def central_differences(x: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivatives along axis 0: the seed's eqs. 1-2 inside, second-order one-sided
    differences at the two ends, zeros for fewer than four frames."""
    x = np.asarray(x, dtype=float)
    xd = np.zeros_like(x)
    xdd = np.zeros_like(x)
    if len(x) < 4:
        return xd, xdd
    xd[1:-1] = (x[2:] - x[:-2]) / (2 * dt)                       # eq. 1
    xdd[1:-1] = (x[2:] - 2 * x[1:-1] + x[:-2]) / dt**2            # eq. 2
    xd[0] = (-3 * x[0] + 4 * x[1] - x[2]) / (2 * dt)
    xd[-1] = (3 * x[-1] - 4 * x[-2] + x[-3]) / (2 * dt)
    xdd[0] = (2 * x[0] - 5 * x[1] + 4 * x[2] - x[3]) / dt**2
    xdd[-1] = (2 * x[-1] - 5 * x[-2] + 4 * x[-3] - x[-4]) / dt**2
    return xd, xdd


def posture_derivatives(time_s: np.ndarray, q: np.ndarray, cutoff_hz: float | None = 6.0, periodic=None):
    """Filtered posture and its first and second derivatives for a recording (angles in rad).

    Columns flagged in ``periodic`` (angles defined on the whole circle) are unwrapped first and wrapped back into
    (-pi, pi] after. A single frame gives zero derivatives; recordings shorter than MIN_FRAMES_TO_FILTER are
    differentiated without filtering, and so is any recording with ``cutoff_hz=None`` (for simulated, already smooth
    motions).
    """
    q = np.array(q, dtype=float)
    periodic = np.zeros(q.shape[1], bool) if periodic is None else np.asarray(periodic, bool)
    q[:, periodic] = np.unwrap(q[:, periodic], axis=0)
    if len(q) < 2:
        return q, np.zeros_like(q), np.zeros_like(q)
    dt = sample_interval(np.asarray(time_s, dtype=float))
    if cutoff_hz is not None and len(q) >= MIN_FRAMES_TO_FILTER:
        q = lowpass(q, dt, cutoff_hz)
    qd, qdd = central_differences(q, dt)
    q[:, periodic] = _wrap(q[:, periodic])
    return q, qd, qdd


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles back into (-pi, pi] after unwrapping."""
    return np.pi - np.mod(np.pi - angle, 2 * np.pi)
