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
  models the dead time with the phase-current sign held over the period.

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
    duty: float, dead_time: float, current: float, period: float
) -> tuple[float, float]:
    """Interval ``[t_on, t_off)`` (s, from the period start) when a pole is at u_dc.

    Commanded high interval: centred at ``period / 2`` and ``duty * period``
    long.  With dead time the pole follows the diode during ``dead_time``
    after each commanded edge: for ``current > 0`` (A) the lower diode
    conducts, so the rising edge is delayed; for ``current < 0`` the upper
    diode conducts, so the falling edge is delayed; for zero current the
    edges are ideal.  Times are clipped to the period.  A leg with duty 0
    or 1 does not switch in the period and is not affected by dead time.
    """
    if duty <= 0.0:
        return 0.0, 0.0
    if duty >= 1.0:
        return 0.0, period
    t_on = 0.5 * (1.0 - duty) * period
    t_off = 0.5 * (1.0 + duty) * period
    if current > 0.0:
        t_on = min(t_on + dead_time, t_off)
    elif current < 0.0:
        t_off = min(t_off + dead_time, period)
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
) -> int:
    """Piecewise-constant inverter voltage over one sample period, with dead time.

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
    delayed by ``dead_time`` and for ``i < 0`` the falling edge is.  A zero
    current gives ideal edges.  Edge times are clipped to the period.

    Approximation: the currents are those sampled at the start of the period
    and their signs are held over the whole period (zero crossings inside the
    period are ignored).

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
        Output: alpha-beta voltage of each segment, in V; each is one of the
        7 distinct inverter voltage vectors (magnitude 0 or ``2/3 u_dc``).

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

    on_a, off_a = _leg_high_interval(d_a, dead_time, i_a, period)
    on_b, off_b = _leg_high_interval(d_b, dead_time, i_b, period)
    on_c, off_c = _leg_high_interval(d_c, dead_time, i_c, period)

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
        seg_u_alpha[count] = u_alpha
        seg_u_beta[count] = u_beta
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
        As :func:`switched_segments`.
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
                              2.0 * half_period, seg_duration, seg_u_alpha, seg_u_beta)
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


# --- Dead-time compensation and voltage reconstruction (what a drive computes) ---
#
# With dead time T_d, a leg that switches in a period loses T_d of its high time when
# its current flows out of it (i > 0: the lower diode conducts while both switches are
# off after the rising edge) and gains T_d when it flows in (i < 0), so its average pole
# voltage is u_dc (d - sign(i) T_d / T) (:func:`switched_segments` models the edges).
# Drives feed this forward from the measured current's sign (Murai, Watanabe, Iwasaki,
# "Waveform distortion and correction circuit for PWM inverters with switching
# lag-times", IEEE Trans. Ind. Appl. 23(5), 1987; a linear zone around zero current
# avoids chattering on a noisy sign, as in Choi and Sul, IEEE Trans. Power Electron.
# 11(2), 1996) and compute the voltage really applied the same way for an observer.


@njit(cache=True)
def current_sign(current: float, band: float) -> float:
    """sign(i) with a linear zone: i / band within |i| < band (A), +-1 beyond.

    ``band`` zero gives the plain sign (0 at zero current).
    """
    if band <= 0.0:
        return 1.0 if current > 0.0 else (-1.0 if current < 0.0 else 0.0)
    return min(1.0, max(-1.0, current / band))


@njit(cache=True)
def compensate_dead_time(d_a: float, d_b: float, d_c: float, i_a: float, i_b: float,
                         i_c: float, dead_time: float, period: float,
                         band: float) -> tuple[float, float, float]:
    """Duty cycles with the dead time fed forward, d + sign~(i) T_d / T, clipped to [0, 1].

    Parameters
    ----------
    d_a, d_b, d_c : float
        Duty cycles of :func:`duty_cycles`.
    i_a, i_b, i_c : float
        Phase currents the compensation takes the signs from (measured), A.
    dead_time, period : float
        T_d and the carrier (sample) period, s.
    band : float
        Linear zone of :func:`current_sign`, A.
    """
    share = dead_time / period
    return (_clip_unit(d_a + share * current_sign(i_a, band)),
            _clip_unit(d_b + share * current_sign(i_b, band)),
            _clip_unit(d_c + share * current_sign(i_c, band)))


@njit(cache=True)
def _pole_average(duty: float, current: float, share: float, band: float) -> float:
    """Average pole voltage over a period as a share of u_dc, dead time included."""
    if duty <= 0.0 or duty >= 1.0:  # the leg does not switch: no dead time
        return duty
    return _clip_unit(duty - share * current_sign(current, band))


@njit(cache=True)
def reconstructed_voltage(d_a: float, d_b: float, d_c: float, i_a: float, i_b: float,
                          i_c: float, dc_link_voltage: float, dead_time: float, period: float,
                          band: float) -> tuple[float, float]:
    """The average alpha-beta voltage applied over a period, as a drive computes it, V.

    From the duty cycles loaded for the period, the measured DC link, the dead time and
    the signs of the measured phase currents (:func:`current_sign`): pole averages
    u_dc (d - sign~(i) T_d / T) (legs at 0 or 1 do not switch), then Clarke (the zero
    sequence drops out). Device drops are not modelled.
    """
    share = dead_time / period
    v_a = dc_link_voltage * _pole_average(d_a, i_a, share, band)
    v_b = dc_link_voltage * _pole_average(d_b, i_b, share, band)
    v_c = dc_link_voltage * _pole_average(d_c, i_c, share, band)
    return clarke(v_a, v_b, v_c)
