"""What a log must hold before a fit: current excitation, three live phases, its kind.

The kind of a log (:data:`KINDS`) is found from its content
(:func:`detect_kind`) or given by the user (``imekf identify --test``).
"""

from __future__ import annotations

import math

import numpy as np

from imekf.errors import InputDataError
from imekf.frames import inverse_clarke
from imekf.logs.reading import LoggedData

KINDS = ("dc", "single-axis", "no-load", "running")
"""Log kinds: the designed tests (DC, single-axis standstill, no-load run) and a
running log with measured speed."""
MIN_EXCITATION = 10.0
"""Peak current must exceed this x the current noise of the log (A/A)."""
DEAD_PHASE = 0.02
"""A phase whose RMS current is below this x the largest phase's is dead."""
ROTATING_TURNS = 3.0
"""A log whose current vector turns this many times or more is a running log."""
STEADY_SPEED = 0.02
"""A measured speed whose spread (std / mean) over the last half is below this is
constant (a no-load run)."""
STEADY_CURRENT = 0.05
"""... and the current magnitude's spread over the last half below this."""
LEVEL_BLOCK = 0.01
"""s: block length for finding the held levels of a standstill test."""
LEVEL_CHANGE = 0.05
"""A block mean that moves by this x the peak current from the level's start
begins a new level."""
DC_MAX_LEVELS = 6
"""A standstill log with at most this many held levels, each at least
:data:`DC_MIN_HOLD` long, is a DC test; more or shorter: a single-axis test."""
DC_MIN_HOLD = 0.2
"""s: shortest level of a DC test."""
MIN_LOG_ROWS = 100
"""Fewest rows of a test log (10 ms at 10 kHz): fewer tell no kind and fit nothing."""
MIN_STANDSTILL_TIME = 5 * LEVEL_BLOCK
"""s: shortest standstill test (one held level of a DC test is four times longer)."""
STANDSTILL_KINDS = ("dc", "single-axis")
ROTATING_KINDS = ("no-load", "running")


def current_noise(current: np.ndarray) -> float:
    """Noise std of a current record (from second differences), A."""
    d2 = np.diff(current, n=2, axis=0)
    if d2.size == 0:
        return 0.0
    return float(np.median(np.abs(d2)) / 0.6745 / math.sqrt(6.0))


def check_length(log: LoggedData) -> None:
    """Require :data:`MIN_LOG_ROWS` rows (and :data:`MIN_STANDSTILL_TIME` of a standstill
    log, checked in :func:`check_kind`).

    Raises
    ------
    InputDataError
        Naming the log, its rows and its duration.
    """
    rows = log.time.size
    if rows < MIN_LOG_ROWS:
        raise InputDataError(
            f"{log.source}: {rows} rows ({rows * log.sample_period:.3g} s) are too short for "
            f"any identification test (at least {MIN_LOG_ROWS} rows; see docs/identify.md "
            "for how long each test runs)"
        )


def check_kind(log: LoggedData, kind: str) -> None:
    """Require a log given as ``kind`` (``--test``) to be of that family: standstill kinds
    for a current on one axis, rotating kinds for a turning current vector.

    Raises
    ------
    InputDataError
        The log is of the other family, or a standstill log shorter than
        :data:`MIN_STANDSTILL_TIME`.
    """
    n_turns = turns(log)
    if kind in STANDSTILL_KINDS and n_turns >= ROTATING_TURNS:
        raise InputDataError(
            f"{log.source}: given as a {kind} test, but its current vector turns "
            f"{n_turns:.3g} times: a rotating log (no-load or running), not a standstill test"
        )
    if kind in ROTATING_KINDS and n_turns < ROTATING_TURNS:
        raise InputDataError(
            f"{log.source}: given as a {kind} log, but its current vector turns "
            f"{n_turns:.2g} times (a {kind} log turns it at least {ROTATING_TURNS:g} times): "
            "a standstill test?"
        )
    duration = log.time.size * log.sample_period
    if kind in STANDSTILL_KINDS and duration < MIN_STANDSTILL_TIME:
        raise InputDataError(
            f"{log.source}: {duration:.3g} s is too short for a standstill test ({kind}; at "
            f"least {MIN_STANDSTILL_TIME:g} s, and a DC test holds each level {DC_MIN_HOLD:g} s "
            "or more)"
        )


def check_excitation(log: LoggedData) -> None:
    """Require current in the log and in each of its three phases.

    Raises
    ------
    InputDataError
        No current excitation (peak below :data:`MIN_EXCITATION` x noise, or
        zero, or the same current in every row), or a phase without current
        (:data:`DEAD_PHASE`).
    """
    i = log.stator_current
    peak = float(np.max(np.hypot(i[:, 0], i[:, 1])))
    noise = max(current_noise(i), 1e-12)
    if peak <= MIN_EXCITATION * noise or peak == 0.0:
        raise InputDataError(
            f"{log.source}: no excitation: the stator current peaks at {peak:.3g} A, "
            f"within {MIN_EXCITATION:g} x its noise ({noise:.3g} A); the log holds no test"
        )
    if float(np.max(np.ptp(i, axis=0))) <= 1e-6 * peak:
        raise InputDataError(
            f"{log.source}: no excitation: the stator current is the same in every row "
            f"({i[0, 0]:.4g}, {i[0, 1]:.4g} A in alpha, beta); a test steps or turns it"
        )
    a, b, c = inverse_clarke(i[:, 0], i[:, 1])
    rms = [float(np.sqrt(np.mean(np.square(p)))) for p in (a, b, c)]
    for name, value in zip("abc", rms, strict=True):
        if value < DEAD_PHASE * max(rms):
            raise InputDataError(
                f"{log.source}: no current in phase {name} (RMS {value:.3g} A against "
                f"{max(rms):.3g} A in the others): a phase is open or its sensor is dead "
                "(standstill tests run along phase a, which puts current in all three)"
            )
    if float(np.max(np.abs(log.stator_voltage))) == 0.0:
        raise InputDataError(f"{log.source}: no excitation: the stator voltage is zero "
                             "throughout")


def turns(log: LoggedData) -> float:
    """How many times the current vector turns over the log (absolute)."""
    i = log.stator_current
    big = np.hypot(i[:, 0], i[:, 1]) > 0.2 * np.max(np.hypot(i[:, 0], i[:, 1]))
    angle = np.unwrap(np.arctan2(i[big, 1], i[big, 0]))
    return float(abs(angle[-1] - angle[0]) / (2.0 * math.pi)) if angle.size > 1 else 0.0


def test_axis(current: np.ndarray) -> np.ndarray:
    """Unit vector of the axis a standstill test's current lies on (principal axis)."""
    _, _, vt = np.linalg.svd(current - 0.0, full_matrices=False)
    axis = vt[0]
    if np.dot(np.mean(current, axis=0), axis) < 0:
        axis = -axis
    return axis


def held_levels(current: np.ndarray, sample_period: float) -> list[tuple[int, int]]:
    """Row ranges [start, stop) of the levels a standstill current is held at.

    Blocks of :data:`LEVEL_BLOCK`; a level ends where a block mean differs
    from the level's first block by more than :data:`LEVEL_CHANGE` x peak.
    """
    block = max(1, int(round(LEVEL_BLOCK / sample_period)))
    n_blocks = current.shape[0] // block
    if n_blocks == 0:
        return []
    means = current[: n_blocks * block].reshape(n_blocks, block).mean(axis=1)
    tol = LEVEL_CHANGE * float(np.max(np.abs(current)))
    ranges = []
    start = 0
    for j in range(1, n_blocks + 1):
        if j == n_blocks or abs(means[j] - means[start]) > tol:
            ranges.append((start * block, j * block))
            start = j
    return ranges


def _standstill_levels(log: LoggedData) -> tuple[list, list, float, float]:
    """Held levels of a standstill log along its axis: (all held levels, those held
    :data:`DC_MIN_HOLD` or longer, the time in transitions (s), the duration (s))."""
    axis = test_axis(log.stator_current)
    along = log.stator_current @ axis
    T = log.sample_period
    peak = float(np.max(np.abs(along)))
    levels = [(a, b) for a, b in held_levels(along, T)
              if abs(np.mean(along[a:b])) > LEVEL_CHANGE * peak]
    # blocks caught in a transition form short "levels" of their own: not counted
    held = [r for r in levels if (r[1] - r[0]) * T >= 5 * LEVEL_BLOCK]
    short_time = sum(b - a for a, b in levels if (a, b) not in held) * T
    long_levels = [r for r in held if (r[1] - r[0]) * T >= DC_MIN_HOLD]
    return held, long_levels, short_time, along.size * T


def detect_kind(log: LoggedData) -> str:
    """The kind of a log (one of :data:`KINDS`) from its content.

    A turning current vector is a running log: ``no-load`` if it has no
    speed column, or if its measured speed is constant over the last half and
    its current magnitude over the last half, else ``running``. A current on
    one axis is a standstill test: ``dc`` if it is held at a few long levels,
    else ``single-axis``.
    """
    if turns(log) >= ROTATING_TURNS:
        speed = log.measured_speed_rpm
        if speed is None:
            return "no-load"
        tail = speed[speed.size // 2:]
        i = log.stator_current[log.time.size // 2:]
        magnitude = np.hypot(i[:, 0], i[:, 1])
        steady_current = np.std(magnitude) < STEADY_CURRENT * np.mean(magnitude)
        if (abs(np.mean(tail)) > 0 and np.std(tail) < STEADY_SPEED * abs(np.mean(tail))
                and steady_current):
            return "no-load"
        return "running"
    held, long_levels, short_time, duration = _standstill_levels(log)
    if (2 <= len(held) <= DC_MAX_LEVELS and len(long_levels) == len(held)
            and short_time < 0.05 * duration):
        return "dc"
    return "single-axis"


def failed_dc_test(log: LoggedData) -> str | None:
    """Why a standstill log found to be a single-axis test looks like a DC test that
    cannot be used (held at a few levels throughout, but at one level only or too
    briefly); None if it looks like a single-axis test (steps of many dwell times).
    """
    if turns(log) >= ROTATING_TURNS:
        return None
    held, long_levels, short_time, duration = _standstill_levels(log)
    if not held or len(held) > DC_MAX_LEVELS or short_time >= 0.05 * duration:
        return None
    axis = test_axis(log.stator_current)
    along = log.stator_current @ axis
    values = ", ".join(f"{float(np.mean(along[a:b])):.3g}" for a, b in held)
    T = log.sample_period
    if len(held) == 1:
        a, b = held[0]
        return (f"a DC test needs at least two current levels; this log holds one ({values} "
                f"A for {(b - a) * T:.3g} s of its {duration:.3g} s)")
    shortest = min(b - a for a, b in held) * T
    if len(long_levels) < len(held):
        return (f"a DC test holds each level at least {DC_MIN_HOLD:g} s (better 3 rotor time "
                f"constants); this log holds {len(held)} levels ({values} A), the shortest "
                f"for {shortest:.3g} s")
    return None
