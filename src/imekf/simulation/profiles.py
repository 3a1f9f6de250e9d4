"""Piecewise-linear time profiles: speed references (rpm) and load torques (N m).

A :class:`Profile` is a list of (time, value) corners joined by straight
lines and held constant before the first and after the last corner. The
compiled drive loop evaluates it with ``np.interp`` at each sample instant.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from imekf.errors import ParameterError
from imekf.precompiled import njit


@dataclass(frozen=True)
class Profile:
    """A piecewise-linear function of time.

    Parameters
    ----------
    times : tuple of float
        Corner instants, s; increasing, at least one. A time given twice is a step
        (the values before and after it); never three times.
    values : tuple of float
        Values at the corners (rpm for a speed reference, N m for a load
        torque).

    Notes
    -----
    A step at time t is the ramp from t to the next float after t
    (``math.nextafter(t, inf)``): written as the time given twice, it is stored so
    and :attr:`times_array` (what is evaluated) moves the second copy to the next
    float; a sample taken at or before t sees the old value.
    """

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        times = _floats("profile.times", self.times)
        values = _floats("profile.values", self.values)
        if len(times) == 0:
            raise ParameterError("profile.times must have at least one entry")
        if len(times) != len(values):
            raise ParameterError(
                f"profile.values has {len(values)} entries, profile.times {len(times)}"
            )
        for k in range(1, len(times)):
            if times[k] < times[k - 1]:
                raise ParameterError(
                    f"profile.times must be increasing: entry {k} ({times[k]!r} s) "
                    f"is before entry {k - 1} ({times[k - 1]!r} s)"
                )
            if k >= 2 and times[k] == times[k - 1] == times[k - 2]:
                raise ParameterError(
                    f"profile.times: {times[k]!r} s is given three times (entries "
                    f"{k - 2} to {k}); a step is one time given twice"
                )
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)

    @classmethod
    def constant(cls, value: float) -> Profile:
        """The same value at all times."""
        return cls((0.0,), (value,))

    @classmethod
    def ramp(cls, start_time: float, end_time: float, start_value: float,
             end_value: float) -> Profile:
        """``start_value`` until ``start_time``, a line to ``end_value`` at
        ``end_time`` (s), then held."""
        return cls((start_time, end_time), (start_value, end_value))

    @classmethod
    def steps(cls, initial: float, changes: Iterable[tuple[float, float]]) -> Profile:
        """Piecewise-constant: ``initial``, then ``value`` from each ``(time, value)``.

        Parameters
        ----------
        initial : float
            Value before the first change.
        changes : iterable of (float, float)
            (time in s, new value), times strictly increasing.
        """
        times: list[float] = []
        values: list[float] = []
        level = float(initial)
        for time, value in changes:
            time = float(time)
            times += [time, math.nextafter(time, math.inf)]
            values += [level, float(value)]
            level = float(value)
        if not times:
            return cls.constant(initial)
        return cls(tuple(times), tuple(values))

    def __call__(self, t):
        """Evaluate at time(s) ``t`` (s); works on arrays."""
        return np.interp(t, self.times_array, self.values_array)

    @property
    def times_array(self) -> np.ndarray:
        """Corner instants as a strictly increasing float64 array, s (the second of two
        equal times moved to the next float: a step)."""
        times = np.array(self.times, dtype=np.float64)
        for k in range(1, len(times)):
            if times[k] <= times[k - 1]:
                times[k] = math.nextafter(times[k - 1], math.inf)
        return times

    @property
    def values_array(self) -> np.ndarray:
        """Corner values as a float64 array."""
        return np.array(self.values, dtype=np.float64)


def _floats(name: str, values) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a sequence of numbers, got {values!r}") from None
    for k, v in enumerate(out):
        if not math.isfinite(v):
            raise ParameterError(f"{name}[{k}] must be finite, got {v!r}")
    return out


def as_profile(name: str, value: Profile | float) -> Profile:
    """A Profile from a Profile or a number (a constant)."""
    if isinstance(value, Profile):
        return value
    if isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool):
        if not math.isfinite(value):
            raise ParameterError(f"{name} must be finite, got {value!r}")
        return Profile.constant(float(value))
    raise ParameterError(f"{name} must be a Profile or a number, got {value!r}")


@njit(cache=True)
def evaluate(t, times, values, shortest_ramp):
    """Value and slope of a piecewise-linear profile at time t (compiled).

    Parameters
    ----------
    t : float
        Time, s.
    times, values : ndarray
        Corners (:attr:`Profile.times_array`, :attr:`Profile.values_array`).
    shortest_ramp : float
        Segments shorter than this (s) count as steps: their slope is
        reported as zero (the drive passes its sample period, so a step never
        gives an acceleration feed-forward, wherever the sample falls).

    Returns
    -------
    value : float
        Linear interpolation, held constant outside the corners.
    slope : float
        d value/dt on the segment containing t (zero outside and on steps),
        per s; at a corner, the slope of the segment that ends there.
    """
    n = times.shape[0]
    if n == 1 or t <= times[0]:
        return values[0], 0.0
    if t > times[n - 1]:
        return values[n - 1], 0.0
    k = np.searchsorted(times, t, side="left") - 1  # times[k] < t <= times[k + 1]
    width = times[k + 1] - times[k]
    slope = (values[k + 1] - values[k]) / width
    value = values[k] + slope * (t - times[k])
    if width < shortest_ramp:
        slope = 0.0
    return value, slope
