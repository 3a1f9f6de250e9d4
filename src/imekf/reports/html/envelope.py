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


def _buckets(values: np.ndarray, bucket: int) -> np.ndarray:
    """The trace as rows of ``bucket`` samples (shape (ceil(N / bucket), bucket)), the short
    last row filled with its last sample, so that the filling is no extreme."""
    values = np.asarray(values, dtype=np.float64)
    n = len(values)
    if bucket < 1:
        raise ValueError(f"bucket must be >= 1, got {bucket}")
    count = math.ceil(n / bucket)
    rows = np.full(count * bucket, np.nan)
    rows[:n] = values
    rows = rows.reshape(count, bucket)
    if n % bucket:
        rows[-1, n % bucket:] = values[-1]
    return rows


def envelope(values: np.ndarray, bucket: int) -> np.ndarray:
    """Min/max envelope: two values per bucket of ``bucket`` samples.

    Parameters
    ----------
    values : ndarray (N,)
        The trace (any unit).
    bucket : int
        Samples per bucket, >= 1; the last bucket may be shorter.

    Returns
    -------
    ndarray (2 * ceil(N / bucket),)
        For each bucket its minimum and maximum, the earlier-occurring first. A
        bucket holding a NaN yields NaN for both (a gap, not a made-up value).
    """
    rows = _buckets(values, bucket)
    count = rows.shape[0]
    low = np.argmin(rows, axis=1)
    high = np.argmax(rows, axis=1)
    first = np.minimum(low, high)
    second = np.maximum(low, high)
    index = np.arange(count)
    out = np.empty(2 * count)
    out[0::2] = rows[index, first]
    out[1::2] = rows[index, second]
    bad = np.isnan(rows).any(axis=1)
    out[0::2][bad] = np.nan
    out[1::2][bad] = np.nan
    return out


def envelope_indices(values: np.ndarray, bucket: int) -> np.ndarray:
    """Where the min/max envelope's points are: for each bucket of ``bucket`` samples the
    rows of its minimum and maximum, the earlier first (NaN ignored; a bucket of NaN only
    gives its first row twice). For a record with uneven or interrupted time, drawn at the
    extremes' own times.

    Parameters
    ----------
    values : ndarray (N,)
        The trace (any unit).
    bucket : int
        Samples per bucket, >= 1; the last bucket may be shorter.

    Returns
    -------
    ndarray of int (2 * ceil(N / bucket),)
        Row indices into ``values``, increasing.
    """
    rows = _buckets(values, bucket)
    n, count = len(values), rows.shape[0]
    empty = np.isnan(rows).all(axis=1)
    safe = np.where(empty[:, None], 0.0, rows)
    low = np.nanargmin(np.where(np.isnan(safe), np.inf, safe), axis=1)
    high = np.nanargmax(np.where(np.isnan(safe), -np.inf, safe), axis=1)
    start = np.arange(count) * bucket
    out = np.empty(2 * count, dtype=np.int64)
    out[0::2] = start + np.minimum(low, high)
    out[1::2] = start + np.maximum(low, high)
    return np.minimum(out, n - 1)
