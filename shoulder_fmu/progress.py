"""A one-line progress display on stderr for long work (batch runs, the frames of a long recording)."""

from __future__ import annotations

import math
import sys
import time


class Progress:
    """A bar redrawn in place on a terminal, a line every few seconds otherwise (logs); ``enabled=False``
    prints nothing. Counts ``unit`` (runs, frames): done of ``total``, the rate and the time left."""

    def __init__(
        self,
        total: int,
        label: str = "batch",
        stream=None,
        enabled: bool = True,
        every_s: float = 5.0,
        unit: str = "runs",
    ):
        self.total, self.label, self.enabled, self.unit = total, label, enabled, unit
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.every_s = 0.1 if self.tty else every_s
        self.done = self.failed = self.skipped = 0
        self.start = self._last = time.monotonic()
        self._open_line = False  # a bar drawn on a terminal, its line not ended yet

    def skip(self, done: int, failed: int = 0) -> None:
        """Items that needed no work (reused results, unreadable tasks): counted, but not in the rate."""
        self.skipped += done
        self.update(done, failed)

    def update(self, done: int = 1, failed: int = 0) -> None:
        self.done += done
        self.failed += failed
        now = time.monotonic()
        if self.enabled and (now - self._last >= self.every_s or self.done >= self.total):
            self._last = now
            self._draw(now)

    def finish(self) -> None:
        """The work is done (``total`` was an estimate): the last line, at 100 %."""
        if self.done < self.total:
            self.total = self.done
            self.update(0)

    def stop(self) -> None:
        """The work stopped before its end (an error, Ctrl-C): end the bar's line, so that what follows is read."""
        if self._open_line:
            self.stream.write("\n")
            self.stream.flush()
            self._open_line = False

    def line(self, now: float | None = None) -> str:
        elapsed = (now or time.monotonic()) - self.start
        rate = (self.done - self.skipped) / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        share = min(1.0, self.done / self.total) if self.total else 1.0
        bar = "#" * int(24 * share)
        eta = f", {left:.0f} s left" if self.done < self.total and math.isfinite(left) else ""
        failed = f", {self.failed} failed" if self.failed else ""
        speed = f"{rate:,.0f}" if rate >= 100 else f"{rate:.1f}"
        return (
            f"{self.label} [{bar:24s}] {self.done:,}/{self.total:,} {self.unit} ({100 * share:.0f} %){failed}, "
            f"{speed} {self.unit}/s{eta}"
        )

    def _draw(self, now: float) -> None:
        if self.tty:
            self._open_line = self.done < self.total
            self.stream.write("\r" + self.line(now) + ("" if self._open_line else "\n"))
        else:
            self.stream.write(self.line(now) + "\n")
        self.stream.flush()
