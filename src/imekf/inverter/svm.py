"""Space-vector modulation (SVM) of a two-level three-phase voltage-source inverter.

Conventions
-----------
* Voltages are in V, currents in A, times in s; duty cycles are
  dimensionless in [0, 1].
* Alpha-beta quantities use the amplitude-invariant Clarke transform of
  :mod:`imekf.frames`.  The pole voltages (leg output to the
  negative DC rail) are ``d * u_dc`` on average; their common-mode part does
  not reach a star-connected machine with isolated neutral and drops out of
  the alpha-beta voltage.
* The linear modulation range is the circle inscribed in the voltage hexagon,
  of radius ``u_dc / sqrt(3)``.  References outside it are scaled down to
  that radius keeping their angle (no overmodulation).
* Duty cycles come from min-max zero-sequence injection, which gives the same
  leg duty cycles as symmetric SVM with the two zero vectors applied for equal
  times.
* The switched model (:func:`switched_segments`) uses a center-aligned
  (triangular) carrier over one sample period starting at the carrier valley,
  so each leg's high interval is centred at the middle of the period, and
  models the dead time and the switches' on-state drop with the phase current
  sampled at the period's start held over the period.
* The inverter's voltage error, per phase and averaged over a period, as a share
  of the DC link, is :func:`duty_error`: the one equation the averaged plant with errors, the
  switched plant's drops, the dead-time compensation and the voltage
  reconstruction use (the switched plant realises its dead-time part as edge
  delays, whose average is that equation's).

All functions are compiled with numba and take float scalars (the switched
model also takes preallocated float64 output arrays).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from imekf.errors import ParameterError
from imekf.frames import clarke, inverse_clarke, limit_vector
from imekf.precompiled import njit

MAX_SWITCHED_SEGMENTS = 7
"""Most segments :func:`switched_segments` can write in one period.

Each of the three legs has at most one rising and one falling edge inside the
period, so the period is cut by at most 6 instants into at most 7 segments.
Output arrays of length 7 or more are sufficient (13, the bound of counting
each dead-time edge separately, is also safe)."""


@njit(cache=True)
def _check_dc_link(dc_link_voltage: float) -> None:
    """Raise ParameterError unless the DC-link voltage (V) is positive."""
    if not dc_link_voltage > 0.0:
        raise ParameterError("dc_link_voltage must be positive (V)")


@njit(cache=True)
def _clip_unit(value: float) -> float:
    """Clip a duty cycle to [0, 1]."""
    return min(max(value, 0.0), 1.0)


@njit(cache=True)
def limit_voltage(u_alpha: float, u_beta: float, dc_link_voltage: float) -> tuple[float, float]:
    """Limit a voltage reference to the linear range of SVM.

    Parameters
    ----------
    u_alpha, u_beta : float
        Stator-voltage reference in the stationary frame, in V.
    dc_link_voltage : float
        DC-link voltage ``u_dc``, in V; must be positive.

    Returns
    -------
    u_alpha, u_beta : float
        The reference unchanged if its magnitude is at most ``u_dc / sqrt(3)``
        (radius of the circle inscribed in the voltage hexagon), otherwise
        scaled down to that magnitude with the same angle, in V.

    Raises
    ------
    ParameterError
        If ``dc_link_voltage`` is not positive.
    """
    _check_dc_link(dc_link_voltage)
    return limit_vector(u_alpha, u_beta, dc_link_voltage / math.sqrt(3.0))


@njit(cache=True)
def hexagon_radius(angle: float, dc_link_voltage: float) -> float:
    """Largest voltage the DC link gives at an alpha-beta angle: the SVM hexagon, V.

    The hexagon's vertices are the active vectors, 2 u_dc / 3 at 0, 60, ... degrees;
    its edges touch the linear-range circle u_dc / sqrt(3) at 30, 90, ... degrees, so

        r(angle) = (u_dc / sqrt(3)) / cos(psi),  psi = (angle mod 60 deg) - 30 deg.
    """
    _check_dc_link(dc_link_voltage)
    sector = math.pi / 3.0
    psi = (angle % sector) - 0.5 * sector
    return dc_link_voltage / math.sqrt(3.0) / math.cos(psi)


@njit(cache=True)
def limit_voltage_hexagon(u_alpha: float, u_beta: float,
                          dc_link_voltage: float) -> tuple[float, float]:
    """Limit a voltage reference to the SVM hexagon keeping its angle (overmodulation:
    beyond the linear range, up to what the DC link allows in that direction), V."""
    radius = hexagon_radius(math.atan2(u_beta, u_alpha), dc_link_voltage)
    return limit_vector(u_alpha, u_beta, radius)


@njit(cache=True)
def duty_cycles(
    u_alpha: float, u_beta: float, dc_link_voltage: float, overmodulation: bool = False
) -> tuple[float, float, float]:
    """Phase duty cycles that realise an alpha-beta voltage reference on average.

    The reference is first limited with :func:`limit_voltage` (or, with
    ``overmodulation``, :func:`limit_voltage_hexagon`: on the hexagon one leg is
    on and one off for the whole period).  The phase
    references from the inverse Clarke transform are shifted by the min-max
    zero-sequence voltage ``-(max + min) / 2``, which centres them in the
    DC-link range exactly as symmetric SVM with equal zero-vector times does,
    and normalised: ``d_x = 1/2 + (u_x + u_0) / u_dc``.

    Parameters
    ----------
    u_alpha, u_beta : float
        Stator-voltage reference in the stationary frame, in V.
    dc_link_voltage : float
        DC-link voltage ``u_dc``, in V; must be positive.

    Returns
    -------
    d_a, d_b, d_c : float
        Fraction of the period during which each leg's upper switch is on,
        clipped to [0, 1] against rounding.

    Raises
    ------
    ParameterError
        If ``dc_link_voltage`` is not positive.
    """
    if overmodulation:
        u_alpha, u_beta = limit_voltage_hexagon(u_alpha, u_beta, dc_link_voltage)
    else:
        u_alpha, u_beta = limit_voltage(u_alpha, u_beta, dc_link_voltage)
    u_a, u_b, u_c = inverse_clarke(u_alpha, u_beta)
    u_zero = -0.5 * (max(u_a, u_b, u_c) + min(u_a, u_b, u_c))
    d_a = _clip_unit(0.5 + (u_a + u_zero) / dc_link_voltage)
    d_b = _clip_unit(0.5 + (u_b + u_zero) / dc_link_voltage)
    d_c = _clip_unit(0.5 + (u_c + u_zero) / dc_link_voltage)
    return d_a, d_b, d_c


@njit(cache=True)
def average_voltage(
    d_a: float, d_b: float, d_c: float, dc_link_voltage: float
) -> tuple[float, float]:
    """Alpha-beta voltage applied on average over a period by given duty cycles.

    Parameters
    ----------
    d_a, d_b, d_c : float
        Leg duty cycles in [0, 1].
    dc_link_voltage : float
        DC-link voltage ``u_dc``, in V.

    Returns
    -------
    u_alpha, u_beta : float
        Clarke transform of the average pole voltages ``d_x * u_dc``, in V
        (their common-mode part drops out).
    """
    return clarke(d_a * dc_link_voltage, d_b * dc_link_voltage, d_c * dc_link_voltage)


@njit(cache=True)
def _leg_high_interval(
    duty: float, dead_time: float, sign: float, period: float
) -> tuple[float, float]:
    """Interval ``[t_on, t_off)`` (s, from the period start) when a pole is at u_dc.

    Commanded high interval: centred at ``period / 2`` and ``duty * period``
    long.  With dead time the pole follows the diode after a commanded edge:
    for a current out of the leg (``sign`` s(i) > 0, :func:`current_sign`) the
    lower diode conducts, so the rising edge is delayed by ``s dead_time``; for
    a current into it (s < 0) the upper diode conducts, so the falling edge is
    delayed by ``|s| dead_time``; s = 0 gives ideal edges.  A smooth sign
    (|s| < 1 near zero current: the switches' output capacitance only partly
    swings the pole within the dead time) is a shorter delay of the same edge,
    which carries the same volt-seconds.  Times are clipped to the period.  A
    leg with duty 0 or 1 does not switch in the period and is not affected by
    dead time.
    """
    if duty <= 0.0:
        return 0.0, 0.0
    if duty >= 1.0:
        return 0.0, period
    t_on = 0.5 * (1.0 - duty) * period
    t_off = 0.5 * (1.0 + duty) * period
    if sign > 0.0:
        t_on = min(t_on + sign * dead_time, t_off)
    elif sign < 0.0:
        t_off = min(t_off - sign * dead_time, period)
    return t_on, t_off


@njit(cache=True)
def _sort_in_place(values: np.ndarray) -> None:
    """Sort a few floats in place, ascending (insertion sort: eight switching instants a
    period, no allocation, and a few lines to compile where ``np.sort`` brings Numba's
    quicksort)."""
    for i in range(1, values.shape[0]):
        value = values[i]
        j = i - 1
        while j >= 0 and values[j] > value:
            values[j + 1] = values[j]
            j -= 1
        values[j + 1] = value


@njit(cache=True)
def switched_segments(
    d_a: float,
    d_b: float,
    d_c: float,
    dc_link_voltage: float,
    dead_time: float,
    i_a: float,
    i_b: float,
    i_c: float,
    period: float,
    seg_duration: npt.NDArray[np.float64],
    seg_u_alpha: npt.NDArray[np.float64],
    seg_u_beta: npt.NDArray[np.float64],
    sign_current: float = 0.0,
    threshold_voltage: float = 0.0,
    on_resistance: float = 0.0,
) -> int:
    """Piecewise-constant inverter voltage over one sample period, with dead time
    and the switches' on-state drop.

    Carrier: center-aligned triangle over one sample period, starting at the
    valley (0 at ``t = 0``, 1 at ``t = period / 2``, 0 at ``t = period``).
    A leg's upper switch is commanded on while the carrier exceeds
    ``1 - d``, so its high interval is centred at the middle of the period
    and ``d * period`` long (equivalently, on while the carrier shifted by
    half a period is below ``d``).

    Dead time: after each commanded edge both switches of the leg stay off
    for ``dead_time`` and the pole voltage is set by the freewheeling diode,
    i.e. by the sign of the phase current: current > 0 (out of the leg) makes
    the lower diode conduct (pole at 0 V), current < 0 the upper diode (pole
    at ``u_dc``).  The net effect is that for ``i > 0`` the rising edge is
    delayed by ``s(i) dead_time`` and for ``i < 0`` the falling edge by
    ``|s(i)| dead_time`` (:func:`current_sign` with ``sign_current``: the hard
    sign for 0, a smooth one otherwise).  A zero current gives ideal edges.
    Edge times are clipped to the period.

    On-state drop: whichever switch or diode conducts, the pole voltage is
    lowered by ``threshold_voltage s(i) + on_resistance i``
    (u_dc times :func:`duty_error` with no dead time), in every segment.

    Approximation: the currents are those sampled at the start of the period
    and held over the whole period (zero crossings inside the period are
    ignored).  Over a period the segments average to the poles'
    u_dc (d - :func:`duty_error`) (:func:`pole_average`), except where a
    falling edge delayed past the period's end is cut there (a current into a
    leg with d > 1 - 2 dead_time / period).

    Parameters
    ----------
    d_a, d_b, d_c : float
        Commanded leg duty cycles in [0, 1] (values outside are treated as
        0 or 1: no switching in the period).
    dc_link_voltage : float
        DC-link voltage ``u_dc``, in V; must be positive.
    dead_time : float
        Interlock (blanking) time, in s; must be non-negative.
    i_a, i_b, i_c : float
        Phase currents at the start of the period, in A (positive out of the
        inverter into the machine).
    period : float
        Sample (switching) period, in s; must be positive.
    seg_duration : ndarray of float64
        Output: durations of the segments, in s.
    seg_u_alpha, seg_u_beta : ndarray of float64
        Output: alpha-beta voltage of each segment, in V; without on-state drop
        each is one of the 7 distinct inverter voltage vectors (magnitude 0 or
        ``2/3 u_dc``), with it that vector less the drops' Clarke transform.
    sign_current : float
        i_c of the smooth current sign of the dead time, A (0: the hard sign).
    threshold_voltage : float
        Threshold (knee) voltage of the conducting switch or diode, V.
    on_resistance : float
        Its on-state (slope) resistance, ohm.

    Returns
    -------
    int
        Number ``n`` of segments written to the first ``n`` entries of the
        output arrays, in time order.  Zero-length segments are skipped and
        adjacent segments are not merged.  ``n <= MAX_SWITCHED_SEGMENTS``
        (7), and the durations sum to ``period`` up to rounding.

    Raises
    ------
    ParameterError
        If ``dc_link_voltage`` or ``period`` is not positive, ``dead_time``
        is negative, or an output array is shorter than
        ``MAX_SWITCHED_SEGMENTS``.
    """
    _check_dc_link(dc_link_voltage)
    if not period > 0.0:
        raise ParameterError("switched_segments: period must be positive (s)")
    if not dead_time >= 0.0:
        raise ParameterError("switched_segments: dead_time must be non-negative (s)")
    if (
        seg_duration.shape[0] < MAX_SWITCHED_SEGMENTS
        or seg_u_alpha.shape[0] < MAX_SWITCHED_SEGMENTS
        or seg_u_beta.shape[0] < MAX_SWITCHED_SEGMENTS
    ):
        raise ParameterError("switched_segments: output arrays need at least 7 entries")

    on_a, off_a = _leg_high_interval(d_a, dead_time, current_sign(i_a, sign_current), period)
    on_b, off_b = _leg_high_interval(d_b, dead_time, current_sign(i_b, sign_current), period)
    on_c, off_c = _leg_high_interval(d_c, dead_time, current_sign(i_c, sign_current), period)
    drop_alpha, drop_beta = clarke(
        dc_link_voltage * duty_error(i_a, dc_link_voltage, 0.0, period, sign_current,
                                     threshold_voltage, on_resistance),
        dc_link_voltage * duty_error(i_b, dc_link_voltage, 0.0, period, sign_current,
                                     threshold_voltage, on_resistance),
        dc_link_voltage * duty_error(i_c, dc_link_voltage, 0.0, period, sign_current,
                                     threshold_voltage, on_resistance))

    # Instants where some pole may change, plus the period boundaries.
    instants = np.empty(8)
    instants[0] = 0.0
    instants[1] = period
    instants[2] = on_a
    instants[3] = off_a
    instants[4] = on_b
    instants[5] = off_b
    instants[6] = on_c
    instants[7] = off_c
    _sort_in_place(instants)

    count = 0
    for k in range(7):
        start = instants[k]
        end = instants[k + 1]
        duration = end - start
        if duration <= 0.0:
            continue
        # The pole states are constant between consecutive instants: sample
        # them at the middle of the segment.
        middle = 0.5 * (start + end)
        pole_a = dc_link_voltage if on_a <= middle < off_a else 0.0
        pole_b = dc_link_voltage if on_b <= middle < off_b else 0.0
        pole_c = dc_link_voltage if on_c <= middle < off_c else 0.0
        u_alpha, u_beta = clarke(pole_a, pole_b, pole_c)
        seg_duration[count] = duration
        seg_u_alpha[count] = u_alpha - drop_alpha
        seg_u_beta[count] = u_beta - drop_beta
        count += 1
    return count


@njit(cache=True)
def half_carrier_segments(
    d_a: float,
    d_b: float,
    d_c: float,
    dc_link_voltage: float,
    dead_time: float,
    i_a: float,
    i_b: float,
    i_c: float,
    half_period: float,
    falling: bool,
    seg_duration: npt.NDArray[np.float64],
    seg_u_alpha: npt.NDArray[np.float64],
    seg_u_beta: npt.NDArray[np.float64],
    sign_current: float = 0.0,
    threshold_voltage: float = 0.0,
    on_resistance: float = 0.0,
) -> int:
    """The segments of one half of the carrier, for double-update PWM.

    With double update the duty cycles are loaded at every carrier valley and peak, so
    one sample period is half a carrier period: the rising half (valley to peak,
    ``falling`` False: a leg is high over the last ``d`` of it) or the falling half (peak
    to valley: high over the first ``d``). These are the two halves of
    :func:`switched_segments` over a full carrier period ``2 half_period`` with the
    same duty cycles, cut at the peak; each half carries ``d half_period`` of volt-seconds
    per leg, so the average is that of the averaged inverter. Approximation: a dead-time
    delay that would carry an edge across the peak is cut there.

    Parameters
    ----------
    d_a, d_b, d_c, dc_link_voltage, dead_time, i_a, i_b, i_c
        As :func:`switched_segments`; also ``sign_current``, ``threshold_voltage`` and
        ``on_resistance``.
    half_period : float
        The sample period, half the carrier period, s.
    falling : bool
        False: the half from valley to peak; True: from peak to valley.
    seg_duration, seg_u_alpha, seg_u_beta : ndarray of float64
        Output (at least ``MAX_SWITCHED_SEGMENTS`` entries), as :func:`switched_segments`.

    Returns
    -------
    int
        Number of segments written, in time order; the durations sum to ``half_period``.
    """
    count = switched_segments(d_a, d_b, d_c, dc_link_voltage, dead_time, i_a, i_b, i_c,
                              2.0 * half_period, seg_duration, seg_u_alpha, seg_u_beta,
                              sign_current, threshold_voltage, on_resistance)
    lo = half_period if falling else 0.0
    hi = lo + half_period
    start = 0.0
    kept = 0
    for k in range(count):
        end = start + seg_duration[k]
        a = max(start, lo)
        b = min(end, hi)
        if b > a:
            seg_duration[kept] = b - a
            seg_u_alpha[kept] = seg_u_alpha[k]
            seg_u_beta[kept] = seg_u_beta[k]
            kept += 1
        start = end
    return kept


# --- The inverter's voltage error, its compensation and the voltage reconstruction ---
#
# With dead time T_d, a leg that switches in a period loses T_d of its high time when
# its current flows out of it (i > 0: the lower diode conducts while both switches are
# off after the rising edge) and gains T_d when it flows in (i < 0); near zero current
# the switches' output capacitance is swung only partly within T_d, so the loss follows
# a smooth sign of the current (2/pi) atan(i / i_c), as motulator models it. The
# conducting switch or diode drops u_th + r_on |i| against the current. So a pole's
# average over a period is u_dc d - e(i) (:func:`switched_segments` models the edges).
# Drives feed e forward from the measured current (Murai, Watanabe, Iwasaki, "Waveform
# distortion and correction circuit for PWM inverters with switching lag-times", IEEE
# Trans. Ind. Appl. 23(5), 1987; a soft sign near zero current avoids chattering on a
# noisy sign, as in Choi and Sul, IEEE Trans. Power Electron. 11(2), 1996) and compute
# the voltage really applied the same way for an observer, each from its own model of
# the inverter (the user's settings, not the plant's). A compensation may take a linear
# zone for the soft sign instead (Choi and Sul).


@njit(cache=True)
def current_sign(current: float, sign_current: float, linear: bool = False) -> float:
    """s(i), a sign of a current (A) that is soft near zero.

    ``sign_current`` i_c > 0 (A): the smooth sign (2/pi) atan(i / i_c), or with
    ``linear`` the linear zone i / i_c within |i| < i_c, +-1 beyond; i_c zero: the hard
    sign (0 at zero current).
    """
    if sign_current <= 0.0:
        return 1.0 if current > 0.0 else (-1.0 if current < 0.0 else 0.0)
    if linear:
        return min(1.0, max(-1.0, current / sign_current))
    return 2.0 / math.pi * math.atan(current / sign_current)


@njit(cache=True)
def duty_error(current: float, dc_link_voltage: float, dead_time: float, period: float,
               sign_current: float, threshold_voltage: float, on_resistance: float,
               linear_sign: bool = False) -> float:
    """The inverter's voltage error e(i) of a switching leg over a period, as a share of
    the DC link (the duty it loses; the error in V is u_dc times it):

        e(i) / u_dc = (T_d / T + u_th / u_dc) s(i) + r_on i / u_dc,

    s(i) = :func:`current_sign`. The pole's average is u_dc d - e(i).

    Parameters
    ----------
    current : float
        Phase current, A (positive out of the inverter).
    dc_link_voltage : float
        u_dc, V.
    dead_time, period : float
        T_d and the carrier (sample) period T, s.
    sign_current : float
        i_c of the sign, A (0: the hard sign).
    threshold_voltage : float
        u_th, the conducting device's threshold voltage, V.
    on_resistance : float
        r_on, its on-state resistance, ohm.
    linear_sign : bool
        The sign's linear zone instead of the smooth atan (a compensation's choice).
    """
    return ((dead_time / period + threshold_voltage / dc_link_voltage)
            * current_sign(current, sign_current, linear_sign)
            + on_resistance * current / dc_link_voltage)


@njit(cache=True)
def pole_average(duty: float, current: float, dc_link_voltage: float, dead_time: float,
                 period: float, sign_current: float, threshold_voltage: float,
                 on_resistance: float, linear_sign: bool = False) -> float:
    """Average pole voltage over a period, V: u_dc (d - :func:`duty_error`).

    A leg at duty 0 or 1 does not switch and has no dead time (its devices still drop
    their voltage), and the dead time cannot take the high time below zero or beyond
    the period: d less the dead time's part (the error less the drops) is kept in
    [0, 1]. Arguments as :func:`duty_error`, ``duty`` in [0, 1].
    """
    if duty <= 0.0 or duty >= 1.0:
        dead_time = 0.0
    drop = duty_error(current, dc_link_voltage, 0.0, period, sign_current,
                      threshold_voltage, on_resistance, linear_sign)
    error = duty_error(current, dc_link_voltage, dead_time, period, sign_current,
                       threshold_voltage, on_resistance, linear_sign)
    return dc_link_voltage * (_clip_unit(duty - (error - drop)) - drop)


@njit(cache=True)
def average_voltage_with_errors(d_a: float, d_b: float, d_c: float, i_a: float, i_b: float,
                                i_c: float, dc_link_voltage: float, dead_time: float,
                                period: float, sign_current: float, threshold_voltage: float,
                                on_resistance: float,
                                linear_sign: bool = False) -> tuple[float, float]:
    """The average alpha-beta voltage an inverter with dead time and device drops applies
    over a period, V: the Clarke transform of the poles' :func:`pole_average` (the zero
    sequence drops out).

    The averaged plant with errors computes it from the true currents and the
    inverter's truth; the voltage reconstruction for an estimator from the measured
    currents, the measured DC link and the drive's model of its inverter. Arguments as
    :func:`duty_error`; ``d_a, d_b, d_c`` the duty cycles loaded for the period,
    ``i_a, i_b, i_c`` the phase currents, A.
    """
    v_a = pole_average(d_a, i_a, dc_link_voltage, dead_time, period, sign_current,
                       threshold_voltage, on_resistance, linear_sign)
    v_b = pole_average(d_b, i_b, dc_link_voltage, dead_time, period, sign_current,
                       threshold_voltage, on_resistance, linear_sign)
    v_c = pole_average(d_c, i_c, dc_link_voltage, dead_time, period, sign_current,
                       threshold_voltage, on_resistance, linear_sign)
    return clarke(v_a, v_b, v_c)


@njit(cache=True)
def compensate_dead_time(d_a: float, d_b: float, d_c: float, i_a: float, i_b: float,
                         i_c: float, dc_link_voltage: float, dead_time: float, period: float,
                         sign_current: float, threshold_voltage: float, on_resistance: float,
                         linear_sign: bool = False) -> tuple[float, float, float]:
    """Duty cycles with the inverter's error fed forward, d + :func:`duty_error`, clipped
    to [0, 1].

    Parameters
    ----------
    d_a, d_b, d_c : float
        Duty cycles of :func:`duty_cycles`.
    i_a, i_b, i_c : float
        Phase currents the compensation reads (measured), A.
    dc_link_voltage, dead_time, period, sign_current, threshold_voltage, on_resistance, \
linear_sign
        The drive's model of its inverter, as :func:`duty_error`.
    """
    return (
        _clip_unit(d_a + duty_error(i_a, dc_link_voltage, dead_time, period, sign_current,
                                    threshold_voltage, on_resistance, linear_sign)),
        _clip_unit(d_b + duty_error(i_b, dc_link_voltage, dead_time, period, sign_current,
                                    threshold_voltage, on_resistance, linear_sign)),
        _clip_unit(d_c + duty_error(i_c, dc_link_voltage, dead_time, period, sign_current,
                                    threshold_voltage, on_resistance, linear_sign)))
