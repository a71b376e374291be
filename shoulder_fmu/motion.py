"""Whole-recording kinematics before the core is called (seed 2.3.2): a second-order Butterworth low-pass,
run forward and backward (zero lag), then the central differences of the seed's eqs. 1-2.

A recording can arrive in consecutive chunks (``PostureStream``, docs/streaming.md): the numbers are those of the
whole recording at once (scipy's ``filtfilt``, its edge handling at the true start and end included) to within
rounding, whatever the chunks, and memory holds a chunk and the filter's look-ahead, not the recording.
"""

from __future__ import annotations

import numpy as np

from shoulder_fmu.errors import InputError

#: Butterworth order of the seed's low-pass.
FILTER_ORDER = 2
#: The padding of scipy's filtfilt at each end of a recording (its default: 3 x the filter's coefficient count).
FILTER_PAD = 3 * (FILTER_ORDER + 1)
#: Fewer frames than this are differentiated without filtering (filtfilt needs more frames than its padding).
MIN_FRAMES_TO_FILTER = FILTER_PAD + 1
#: Bound on the tail of one pass's impulse response beyond the look-ahead (the padding rule, docs/streaming.md):
#: a chunk's filtered posture then differs from the whole recording's by at most this times the posture's
#: excursion beyond the look-ahead, i.e. by rounding.
LOOKAHEAD_TAIL = 2.0**-52


def sample_interval(time_s: np.ndarray) -> float:
    """The constant frame interval of a recording; raises if the sampling is not uniform (within 1 %)."""
    step = float(np.median(np.diff(time_s)))
    check_interval(time_s, step)
    return step


def check_interval(time_s: np.ndarray, step: float, first_row: int = 0) -> None:
    """Raise unless every interval of ``time_s`` (rows from ``first_row`` of the recording) is ``step`` within 1 %."""
    dt = np.diff(time_s)
    bad = np.flatnonzero(np.abs(dt - step) > 0.01 * step)
    if len(bad):
        row = first_row + int(bad[0]) + 1
        raise InputError(
            f"frames must be evenly spaced in time for filtering and differentiation (interval {step:g} s, "
            f"but row {row} differs): resample the task or analyse it statically",
            field="time_s",
        )


def butterworth(dt: float, cutoff_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """(b, a) of the seed's low-pass at ``cutoff_hz`` for frames ``dt`` apart."""
    from scipy import signal  # here, not at the top: importing scipy.signal is two thirds of importing the package

    nyquist = 0.5 / dt
    if not 0 < cutoff_hz < nyquist:
        raise InputError(
            f"filter cut-off {cutoff_hz} Hz must lie between 0 and the Nyquist frequency {nyquist:g} Hz",
            field="filter_cutoff_hz",
        )
    return signal.butter(FILTER_ORDER, cutoff_hz / nyquist)


def lookahead_frames(b: np.ndarray, a: np.ndarray, tail: float = LOOKAHEAD_TAIL) -> int:
    """The padding rule: the fewest frames P with sum_{k >= P} |h[k]| <= ``tail``, h the impulse response of one
    pass of the filter (b, a). The response is computed until its envelope (the largest pole radius r, |h[k]| <
    C r^k) has decayed by 1e-30, so the neglected rest of the tail is far below ``tail``."""
    from scipy import signal

    radius = float(np.max(np.abs(np.roots(a))))
    length = int(np.ceil(np.log(1e-30) / np.log(radius))) + 10
    impulse = np.zeros(length)
    impulse[0] = 1.0
    h = np.abs(signal.lfilter(b, a, impulse))
    tails = np.cumsum(h[::-1])[::-1]  # tails[k] = sum_{j >= k} |h[j]|
    return int(np.argmax(tails <= tail))


def central_differences(x: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivatives along axis 0: the seed's eqs. 1-2 inside, second-order one-sided
    differences at the two ends, zeros for fewer than four frames."""
    x = np.asarray(x, dtype=float)
    xd = np.zeros_like(x)
    xdd = np.zeros_like(x)
    if len(x) < 4:
        return xd, xdd
    xd[1:-1] = (x[2:] - x[:-2]) / (2 * dt)  # eq. 1
    xdd[1:-1] = (x[2:] - 2 * x[1:-1] + x[:-2]) / dt**2  # eq. 2
    xd[0] = (-3 * x[0] + 4 * x[1] - x[2]) / (2 * dt)
    xd[-1] = (3 * x[-1] - 4 * x[-2] + x[-3]) / (2 * dt)
    xdd[0] = (2 * x[0] - 5 * x[1] + 4 * x[2] - x[3]) / dt**2
    xdd[-1] = (2 * x[-1] - 5 * x[-2] + 4 * x[-3] - x[-4]) / dt**2
    return xd, xdd


def posture_derivatives(time_s: np.ndarray, q: np.ndarray, cutoff_hz: float | None = 6.0, periodic=None):
    """Filtered posture and its first and second derivatives for a whole recording (angles in rad).

    Columns flagged in ``periodic`` (angles defined on the whole circle) are unwrapped first and wrapped back into
    (-pi, pi] after. A single frame gives zero derivatives; recordings shorter than MIN_FRAMES_TO_FILTER are
    differentiated without filtering, and so is any recording with ``cutoff_hz=None`` or 0 (the core's "no filter",
    sm_options.filter_cutoff; for simulated, already smooth motions).
    """
    stream = PostureStream(cutoff_hz, periodic)
    stream.push(time_s, q)
    return stream.finish()


class PostureStream:
    """``posture_derivatives`` for a recording that arrives in consecutive chunks (docs/streaming.md).

    ``push`` (times, angles) and get back the frames that are final so far (filtered posture, first and second
    derivative; possibly none), ``finish`` for the rest: in order, one row per frame pushed. A chunk is processed
    when the next one arrives, so a recording pushed as one chunk is filtered as a whole: exactly scipy's
    ``filtfilt`` and ``central_differences``. Otherwise the forward pass is exact (its state carried from chunk
    to chunk) and the backward pass of the frames returned starts ``lookahead`` frames beyond the last of them
    (from the steady state of the forward output there): the tail of the impulse response beyond the look-ahead
    (``lookahead_tail``) bounds the difference from the whole recording's filter. The frame interval is the
    median of the first chunk's; every later interval is checked against it.
    """

    def __init__(self, cutoff_hz: float | None = 6.0, periodic=None, lookahead_tail: float = LOOKAHEAD_TAIL):
        self.cutoff_hz, self.lookahead_tail = cutoff_hz or None, lookahead_tail  # 0: no filter, as in the core
        self.periodic = None if periodic is None else np.asarray(periodic, bool)
        self.dt: float | None = None
        self.lookahead = 0
        self._pending: list[tuple[np.ndarray, np.ndarray]] = []  # chunks pushed, not processed yet
        self._processed = 0  # frames processed (unwrapped and, when filtering, through the forward pass)
        self._last_time = None  # time of the last processed frame
        self._unwrap_last = self._unwrap_sum = None  # the last raw periodic angles and the unwrapping so far
        self._filter = None  # (b, a, steady state) once the first chunk is processed, None when not filtering
        self._forward_state = None  # the forward pass's state after the last processed frame
        self._forward = None  # forward output of the frames not filtered yet
        self._tail = None  # the last FILTER_PAD + 1 unwrapped frames (the odd extension at the end)
        self._window = None  # filtered frames from frame _window_start: the last 3 returned, then the others
        self._window_start = 0
        self._returned = 0  # frames returned

    def push(self, time_s: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = np.asarray(q, dtype=float)
        if self.periodic is None:
            self.periodic = np.zeros(q.shape[1], bool)
        if len(q):
            self._pending.append((np.asarray(time_s, dtype=float), q))
        if sum(len(c) for _, c in self._pending[:-1]) < MIN_FRAMES_TO_FILTER:
            return self._nothing()
        time_s, q = self._take(len(self._pending) - 1)
        return self._process(time_s, q, final=False)

    def finish(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The frames not returned yet; the recording ends here."""
        time_s, q = self._take(len(self._pending))
        if self._processed == 0 and len(q) < 2:  # a static posture (or nothing): no interval, no filter
            return q, np.zeros_like(q), np.zeros_like(q)
        return self._process(time_s, q, final=True)

    def _nothing(self):
        empty = np.zeros((0, len(self.periodic)))
        return empty, empty, empty

    def _take(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        chunks, self._pending = self._pending[:count], self._pending[count:]
        if not chunks:
            return np.zeros(0), np.zeros((0, len(self.periodic) if self.periodic is not None else 0))
        if len(chunks) == 1:
            return chunks[0]
        return np.concatenate([t for t, _ in chunks]), np.concatenate([q for _, q in chunks])

    def _process(self, time_s: np.ndarray, q: np.ndarray, final: bool):
        if self._processed == 0:
            self.dt = float(np.median(np.diff(time_s)))
            if self.cutoff_hz is not None and len(q) >= MIN_FRAMES_TO_FILTER:
                b, a = butterworth(self.dt, self.cutoff_hz)
                self._filter = (b, a, _steady_state(b, a))
                self.lookahead = lookahead_frames(b, a, self.lookahead_tail)
            check_interval(time_s, self.dt)
        else:
            check_interval(np.concatenate([[self._last_time], time_s]), self.dt, self._processed - 1)
        if len(time_s):
            self._last_time = time_s[-1]
        q = self._unwrap(q)
        self._processed += len(q)
        filtered = self._lowpass(q, final) if self._filter is not None else q
        return self._differentiate(filtered, final)

    def _unwrap(self, q: np.ndarray) -> np.ndarray:
        """np.unwrap of the periodic columns, continued across chunks: the same corrections, summed in the
        same order."""
        p = self.periodic
        if not p.any() or len(q) == 0:
            return q
        raw = q[:, p]
        first = self._unwrap_last is None
        steps = np.diff(np.concatenate([raw[:1] if first else self._unwrap_last, raw]), axis=0)
        wrapped = np.mod(steps + np.pi, 2 * np.pi) - np.pi
        np.copyto(wrapped, np.pi, where=(wrapped == -np.pi) & (steps > 0))
        correction = wrapped - steps
        np.copyto(correction, 0, where=np.abs(steps) < np.pi)
        if first:  # np.unwrap keeps the first frame and adds the running sum of the corrections to the others
            total = np.concatenate([np.zeros((1, raw.shape[1])), np.cumsum(correction[1:], axis=0)])
        else:
            total = np.cumsum(np.concatenate([self._unwrap_sum, correction]), axis=0)[1:]
        out = q.copy()
        out[:, p] = raw + total
        self._unwrap_last, self._unwrap_sum = raw[-1:], total[-1:]
        return out

    def _lowpass(self, x: np.ndarray, final: bool) -> np.ndarray:
        """The forward pass over the new frames; the backward pass over the frames that become final: all of
        them at the end of the recording, else all but the last ``lookahead``."""
        from scipy import signal

        b, a, zi = self._filter
        if self._forward_state is None:  # the true start: filtfilt's odd extension and initial condition
            start = 2 * x[:1] - x[FILTER_PAD:0:-1]
            _, self._forward_state = signal.lfilter(b, a, start, axis=0, zi=zi * start[:1])
            self._forward, self._tail = x[:0], x[:0]
        forward, self._forward_state = signal.lfilter(b, a, x, axis=0, zi=self._forward_state)
        self._forward = np.concatenate([self._forward, forward])
        self._tail = np.concatenate([self._tail, x])[-(FILTER_PAD + 1) :]
        if final:  # the true end: filtfilt's odd extension, and the backward pass from the extension's end
            end = 2 * self._tail[-1:] - self._tail[-2::-1]
            extension, _ = signal.lfilter(b, a, end, axis=0, zi=self._forward_state)
            backward, ready = np.concatenate([self._forward, extension]), len(self._forward)
        else:
            backward, ready = self._forward, max(0, len(self._forward) - self.lookahead)
        if ready == 0:
            return x[:0]
        y, _ = signal.lfilter(b, a, backward[::-1], axis=0, zi=zi * backward[-1:])
        self._forward = self._forward[ready:]
        return y[::-1][:ready]

    def _differentiate(self, filtered: np.ndarray, final: bool):
        """Central differences of the filtered frames: each frame once its neighbours are known (the last one,
        and the one-sided ends, when the recording ends)."""
        window = filtered if self._window is None else np.concatenate([self._window, filtered])
        start = self._returned - self._window_start  # the window's first row not returned yet
        stop = len(window) if final else len(window) - 1
        if stop <= start or (not final and len(window) < 4):
            self._window = window
            return self._nothing()
        qd, qdd = central_differences(window, self.dt)
        q = window[start:stop].copy()
        q[:, self.periodic] = _wrap(q[:, self.periodic])
        self._returned += stop - start
        keep = max(0, stop - 3)
        self._window, self._window_start = window[keep:], self._window_start + keep
        return q, qd[start:stop], qdd[start:stop]


def _steady_state(b: np.ndarray, a: np.ndarray) -> np.ndarray:
    """scipy's lfilter_zi as a column: times a frame (a row of values) it is every column's steady state."""
    from scipy import signal

    return signal.lfilter_zi(b, a)[:, None]


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles back into (-pi, pi] after unwrapping."""
    return np.pi - np.mod(np.pi - angle, 2 * np.pi)
