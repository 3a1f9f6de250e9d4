"""Min/max envelope of a sampled trace: each bucket of consecutive samples as its two
extremes in the order in which they occur, so that a one-sample spike survives any
decimation (as a digital scope's peak-detect mode). Drawn by the interactive pages
(:mod:`imekf.reports.html.envelope`) and the figures (:mod:`imekf.reports.plotting`)."""

from __future__ import annotations

import math

import numpy as np


def buckets(values: np.ndarray, bucket: int) -> np.ndarray:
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
    rows = buckets(values, bucket)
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
    extremes' own times. ``values`` and ``bucket`` as in :func:`envelope`.

    Returns
    -------
    ndarray of int (2 * ceil(N / bucket),)
        Row indices into ``values``, increasing.
    """
    rows = buckets(values, bucket)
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
