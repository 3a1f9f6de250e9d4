"""Min/max envelope decimation of sampled traces for the interactive pages.

A trace of N samples is cut into buckets of ``bucket`` consecutive samples;
each bucket is drawn as its two extremes (minimum and maximum) in the order in
which they occur, so a one-sample spike survives any decimation, like a
digital scope's peak-detect mode. The two points of bucket ``b`` are placed at
``t0 + b * bucket * T`` and half a bucket later: the page's time axis is then
uniform (stored as a start and a step, no time array), and an extreme is shown
at most one bucket away from its true instant. With ``bucket == 1`` the trace
is drawn as sampled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from imekf.reports.min_max import envelope, envelope_indices

DEFAULT_MAX_POINTS = 20_000
"""Points per trace on a run page (10,000 min/max pairs): 35,000 samples of a
3.5 s run at 10 kHz become buckets of 4 samples (0.4 ms). Chosen so that the
page of a 3.5 s run stays well under 10 MB with plotly's JavaScript embedded
(about 4.8 MB); change it with ``imekf report RUN_DIR --max-points N``."""

COMPARE_MAX_POINTS = 3_000
"""Points per trace on a compare page (it holds every scenario x estimator run)."""


@dataclass(frozen=True)
class Decimation:
    """How a record of ``samples`` rows is drawn.

    Attributes
    ----------
    samples : int
        Rows of the record.
    bucket : int
        Samples per min/max bucket (1: no decimation).
    sample_period : float
        T of the record, s.
    start : float
        Time of the first row, s.
    """

    samples: int
    bucket: int
    sample_period: float
    start: float

    def __post_init__(self) -> None:
        if self.samples < 0 or self.bucket < 1:
            raise ValueError(f"need samples >= 0 and bucket >= 1, got {self.samples}, "
                             f"{self.bucket}")
        if not (self.sample_period > 0 and math.isfinite(self.sample_period)):
            raise ValueError(f"sample_period must be positive, got {self.sample_period}")

    @classmethod
    def for_record(cls, time: np.ndarray, max_points: int) -> Decimation:
        """The smallest bucket that draws ``time``'s record in at most ``max_points``
        points per trace (two per bucket when decimated)."""
        if max_points < 2:
            raise ValueError(f"max_points must be at least 2, got {max_points}")
        time = np.asarray(time, dtype=np.float64)
        n = len(time)
        if n >= 2:
            period = float((time[-1] - time[0]) / (n - 1))
        else:
            period = 1.0
        bucket = 1 if n <= max_points else math.ceil(n / (max_points // 2))
        return cls(samples=n, bucket=bucket, sample_period=period,
                   start=float(time[0]) if n else 0.0)

    @property
    def decimated(self) -> bool:
        """True when buckets hold more than one sample."""
        return self.bucket > 1

    @property
    def points(self) -> int:
        """Points per drawn trace."""
        if not self.decimated:
            return self.samples
        return 2 * math.ceil(self.samples / self.bucket)

    @property
    def step(self) -> float:
        """Time between drawn points, s."""
        return self.sample_period * (self.bucket / 2 if self.decimated else 1)

    def describe(self) -> str:
        """One sentence for the page."""
        if not self.decimated:
            return (f"all {self.samples:,} samples drawn (T = "
                    f"{self.sample_period * 1e6:.4g} us), no decimation.")
        width = self.bucket * self.sample_period
        return (f"{self.samples:,} samples per trace decimated to {self.points:,} points: "
                f"min/max envelope over buckets of {self.bucket} samples "
                f"({width * 1e3:.4g} ms), each bucket drawn as its minimum and maximum in "
                f"the order they occur, so spikes stay visible; an extreme is drawn at most "
                f"one bucket ({width * 1e3:.4g} ms) from its instant.")

    def apply(self, values: np.ndarray) -> np.ndarray:
        """The drawn points of one trace (float32, NaN kept as NaN)."""
        values = np.asarray(values, dtype=np.float64)
        if len(values) != self.samples:
            raise ValueError(f"trace has {len(values)} rows, the record {self.samples}")
        if not self.decimated:
            return values.astype(np.float32)
        return envelope(values, self.bucket).astype(np.float32)


__all__ = ["COMPARE_MAX_POINTS", "DEFAULT_MAX_POINTS", "Decimation", "envelope",
           "envelope_indices"]
