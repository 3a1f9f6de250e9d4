"""Progress on stderr: a live percentage on a terminal, a line per 10 % otherwise (none
for work done within :data:`QUIET_SECONDS`). Time spent compiling
(:func:`imekf.precompiled.compile_seconds`) is left out of the elapsed time and the
pace."""

from __future__ import annotations

import sys
import time

from imekf.precompiled import compile_seconds

QUIET_SECONDS = 2.0
"""Off a terminal, no progress line is written before this much time has passed, s: a
run shorter than this writes none."""


def log_line_due(elapsed: float, decile: int, last_decile: int) -> bool:
    """Whether a log (not a terminal) gets a line for ``decile`` (0 to 10) now: a decile
    not written yet, once :data:`QUIET_SECONDS` of work have passed (``elapsed``, s)."""
    return decile > last_decile and elapsed >= QUIET_SECONDS


class WorkClock:
    """Seconds of work since it was made: the wall time less the time compiled meanwhile."""

    def __init__(self) -> None:
        self.started = time.perf_counter()
        self.compiled = compile_seconds()

    def elapsed(self) -> float:
        return time.perf_counter() - self.started - (compile_seconds() - self.compiled)


class Progress:
    """Callable taking the fraction done (0 to 1): elapsed and remaining time.

    The clock starts when the object is made and leaves out the time compiled since
    (so that the times are the run's). The time left is the elapsed time scaled by
    the share still to do (the pace so far). On a terminal the line is redrawn at
    every call; otherwise (a log) a line is written per 10 %, from
    :data:`QUIET_SECONDS` of work on.

    Parameters
    ----------
    label : str
        What is running, printed before the percentage.
    stream : file, optional
        Where to write (stderr by default).
    """

    def __init__(self, label: str, stream=None):
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.live = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.clock = WorkClock()
        self._last_decile = -1

    def line(self, fraction: float) -> str:
        """The text shown at ``fraction`` done (without line ends)."""
        fraction = min(max(fraction, 0.0), 1.0)
        elapsed = self.clock.elapsed()
        if fraction >= 1.0:
            left = "done"
        elif fraction > 0.0:
            left = f"~{_clock(elapsed * (1.0 - fraction) / fraction, 1)} left"
        else:
            left = "time left unknown"
        return f"{self.label}: {100.0 * fraction:5.1f} % ({_clock(elapsed, 1)}, {left})"

    def __call__(self, fraction: float) -> None:
        percent = 100.0 * min(max(fraction, 0.0), 1.0)
        if self.live:
            end = "\n" if percent >= 100.0 else ""
            self.stream.write(f"\r{self.line(fraction)}{end}")
            self.stream.flush()
        else:
            decile = int(percent // 10)
            if log_line_due(self.clock.elapsed(), decile, self._last_decile):
                self._last_decile = decile
                self.stream.write(self.line(fraction) + "\n")
                self.stream.flush()


class RunProgress:
    """Callable ``(done, total, failures)`` for many runs: a bar, the failures and the
    time left (estimated from the pace so far).

    On a terminal the bar is redrawn in place; otherwise a line is written per
    10 % of the runs, from :data:`QUIET_SECONDS` on.
    """

    WIDTH = 30

    def __init__(self, label: str, stream=None):
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.live = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.clock = WorkClock()
        self._first: int | None = None
        self._last_decile = -1

    def line(self, done: int, total: int, failures: int) -> str:
        """The text shown for these counts."""
        elapsed = self.clock.elapsed()
        if self._first is None:
            self._first = done
        fraction = done / total if total else 1.0
        filled = int(round(self.WIDTH * fraction))
        bar = "#" * filled + "." * (self.WIDTH - filled)
        ran = done - self._first
        if done >= total:
            left = "done"
        elif ran > 0:
            left = f"~{_clock(elapsed / ran * (total - done))} left"
        else:
            left = "time left unknown"
        return (f"{self.label}: [{bar}] {done}/{total} runs, {failures} failed, "
                f"{_clock(elapsed)}, {left}")

    def __call__(self, done: int, total: int, failures: int) -> None:
        text = self.line(done, total, failures)
        if self.live:
            end = "\n" if done >= total else ""
            self.stream.write(f"\r{text}{end}")
            self.stream.flush()
        else:
            decile = int(10 * done // total) if total else 10
            if log_line_due(self.clock.elapsed(), decile, self._last_decile):
                self._last_decile = decile
                self.stream.write(text + "\n")
                self.stream.flush()


def _clock(seconds: float, decimals: int = 0) -> str:
    seconds = max(0.0, seconds)
    if seconds < 60:
        return f"{seconds:.{decimals}f} s"
    minutes, secs = divmod(int(round(seconds)), 60)
    if minutes < 60:
        return f"{minutes} min {secs:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"
