"""Progress on stderr: a live percentage on a terminal, a line per 10 % otherwise."""

from __future__ import annotations

import sys
import time


class Progress:
    """Callable taking the fraction done (0 to 1).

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
        self.started = time.perf_counter()
        self._last_decile = -1

    def __call__(self, fraction: float) -> None:
        percent = 100.0 * min(max(fraction, 0.0), 1.0)
        elapsed = time.perf_counter() - self.started
        if self.live:
            end = "\n" if percent >= 100.0 else ""
            self.stream.write(f"\r{self.label}: {percent:5.1f} % ({elapsed:.1f} s){end}")
            self.stream.flush()
        else:
            decile = int(percent // 10)
            if decile > self._last_decile:
                self._last_decile = decile
                self.stream.write(f"{self.label}: {percent:.0f} % ({elapsed:.1f} s)\n")
                self.stream.flush()
