"""The voltage a logged drive applied, from its duty cycles: what ``imekf estimate``
reconstructs for a log of duty cycles and DC-link voltage, and the duty cycles a
simulated drive loaded (for the logs ``imekf simulate`` writes).

The physics is that of the closed loop, from :mod:`imekf.inverter.svm`: the duty cycles
of :func:`~imekf.inverter.svm.duty_cycles` with the inverter's error fed forward by
:func:`~imekf.inverter.svm.compensate_dead_time`, and the average voltage of a period
from :func:`~imekf.inverter.svm.average_voltage_with_errors` (the one equation of the
error, :func:`~imekf.inverter.svm.duty_error`: dead time, threshold voltage and on-state
resistance, the current's sign with a linear zone). They are zero unless given
(:class:`VoltageErrors`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from imekf.inverter.config import (
    DEFAULT_COMPENSATION_SIGN_CURRENT,
    MAX_DC_LINK_VOLTAGE,
    InverterConfig,
)
from imekf.inverter.svm import average_voltage_with_errors, compensate_dead_time, duty_cycles
from imekf.precompiled import njit
from imekf.validation import check_number

FloatArray = npt.NDArray[np.float64]

OWNER = "log"
"""How messages name these settings (the ``[log]`` table, the flags of the same names)."""
MAX_DEAD_TIME = 1e-3
"""Largest dead time accepted, s (1 ms: a thousand times an IGBT's; a larger value is a
unit error, e.g. microseconds given as seconds)."""
MAX_THRESHOLD_VOLTAGE = 100.0
"""Largest threshold voltage accepted, V (series-connected devices of a few V each)."""
MAX_ON_STATE_RESISTANCE = 100.0
"""Largest on-state resistance accepted, ohm."""


@dataclass(frozen=True)
class VoltageErrors:
    """The inverter's voltage errors a reconstruction takes out (SI units; validated).

    A log's duty cycles give the voltage commanded; these settings give the voltage
    applied. Each defaults to none: a log gets only what is given.

    Parameters
    ----------
    dead_time : float
        Interlock time T_d, s (0 to :data:`MAX_DEAD_TIME`); each switching leg's pole
        loses u_dc T_d / T s(i) on average (:func:`imekf.inverter.svm.duty_error`).
    current_sign_band : float
        Linear zone of the current sign, A (the closed loop's default,
        :data:`~imekf.inverter.config.DEFAULT_COMPENSATION_SIGN_CURRENT`); zero: the plain sign.
    threshold_voltage : float
        Device threshold voltage u_th, V: u_th sign~(i) per phase (default 0).
    on_state_resistance : float
        Device on-state resistance r_on, ohm: r_on i per phase (default 0).
    """

    dead_time: float = 0.0
    current_sign_band: float = DEFAULT_COMPENSATION_SIGN_CURRENT
    threshold_voltage: float = 0.0
    on_state_resistance: float = 0.0

    def __post_init__(self) -> None:
        check_number(OWNER, "dead_time", self.dead_time, allow_zero=True,
                     maximum=MAX_DEAD_TIME, why="MAX_DEAD_TIME")
        check_number(OWNER, "current_sign_band", self.current_sign_band, allow_zero=True)
        check_number(OWNER, "threshold_voltage", self.threshold_voltage, allow_zero=True,
                     maximum=MAX_THRESHOLD_VOLTAGE, why="MAX_THRESHOLD_VOLTAGE")
        check_number(OWNER, "on_state_resistance", self.on_state_resistance, allow_zero=True,
                     maximum=MAX_ON_STATE_RESISTANCE, why="MAX_ON_STATE_RESISTANCE")

    @property
    def none(self) -> bool:
        """Whether no error is taken out (the voltage is u_dc times the duty cycles)."""
        return (self.dead_time == 0.0 and self.threshold_voltage == 0.0
                and self.on_state_resistance == 0.0)

    def text(self) -> str:
        """The settings in a line, for the terminal."""
        if self.none:
            return "no dead time, threshold or on-state resistance (none given)"
        return (f"dead time {self.dead_time * 1e6:g} us, threshold {self.threshold_voltage:g} V, "
                f"on-state resistance {self.on_state_resistance:g} ohm (current-sign band "
                f"{self.current_sign_band:g} A)")


@njit(cache=True)
def _applied_voltages(duty, dc_link, current, period, dead_time, band, threshold,
                      resistance, out):
    for k in range(duty.shape[0]):
        out[k, 0], out[k, 1] = average_voltage_with_errors(
            duty[k, 0], duty[k, 1], duty[k, 2], current[k, 0], current[k, 1], current[k, 2],
            dc_link[k], dead_time, period, band, threshold, resistance, True)


def applied_voltages(duty: FloatArray, dc_link_voltage: FloatArray, phase_current: FloatArray,
                     period: float, errors: VoltageErrors) -> FloatArray:
    """The alpha-beta voltage applied over each period, from its duty cycles, V.

    Parameters
    ----------
    duty : ndarray, shape (N, 3)
        Duty cycles loaded for each period, d_a, d_b, d_c in [0, 1].
    dc_link_voltage : ndarray, shape (N,)
        u_dc of each period, V (positive, at most ``MAX_DC_LINK_VOLTAGE``).
    phase_current : ndarray, shape (N, 3)
        Phase currents sampled at each period's start, A (their signs).
    period : float
        The sample period T, s (the dead time's share is T_d / T).
    errors : VoltageErrors
        What to take out.

    Returns
    -------
    ndarray, shape (N, 2)
        u_alpha, u_beta, V (amplitude invariant).
    """
    duty = np.ascontiguousarray(duty, dtype=np.float64)
    dc_link = np.ascontiguousarray(dc_link_voltage, dtype=np.float64)
    current = np.ascontiguousarray(phase_current, dtype=np.float64)
    if not (np.all(dc_link > 0.0) and np.all(dc_link <= MAX_DC_LINK_VOLTAGE)):
        raise ValueError("applied_voltages: u_dc must be positive and at most "
                         "MAX_DC_LINK_VOLTAGE (checked by the log's reader)")
    out = np.empty((duty.shape[0], 2))
    _applied_voltages(duty, dc_link, current, float(period), float(errors.dead_time),
                      float(errors.current_sign_band), float(errors.threshold_voltage),
                      float(errors.on_state_resistance), out)
    return out


@njit(cache=True)
def _loaded_duty_cycles(voltage, dc_link, overmodulation, compensate, current, dead_time,
                        period, sign_current, threshold, resistance, linear_sign, out):
    for k in range(voltage.shape[0]):
        d_a, d_b, d_c = duty_cycles(voltage[k, 0], voltage[k, 1], dc_link, overmodulation)
        if compensate:
            d_a, d_b, d_c = compensate_dead_time(
                d_a, d_b, d_c, current[k, 0], current[k, 1], current[k, 2], dc_link,
                dead_time, period, sign_current, threshold, resistance, linear_sign)
        out[k, 0] = d_a
        out[k, 1] = d_b
        out[k, 2] = d_c


def loaded_duty_cycles(voltage: FloatArray, dc_link_voltage: float, overmodulation: bool,
                       compensation_current: FloatArray | None, period: float,
                       inverter: InverterConfig) -> FloatArray:
    """The duty cycles a drive loads for each period, as the closed loop computes them.

    Parameters
    ----------
    voltage : ndarray, shape (N, 2)
        The alpha-beta voltage command of each period, V.
    dc_link_voltage : float
        u_dc, V.
    overmodulation : bool
        Limit to the hexagon instead of the linear range (:func:`~imekf.inverter.svm.duty_cycles`).
    compensation_current : ndarray, shape (N, 3), or None
        Phase currents the dead-time compensation takes its signs from, A; None: no
        compensation (:func:`~imekf.inverter.svm.compensate_dead_time`).
    period : float
        T, s.
    inverter : InverterConfig
        The drive's inverter: its model of the inverter's error (the ``compensation_*``
        settings) is what the compensation feeds forward.

    Returns
    -------
    ndarray, shape (N, 3)
        d_a, d_b, d_c in [0, 1].
    """
    voltage = np.ascontiguousarray(voltage, dtype=np.float64)
    compensate = compensation_current is not None
    current = (np.zeros((voltage.shape[0], 3)) if compensation_current is None
               else np.ascontiguousarray(compensation_current, dtype=np.float64))
    out = np.empty((voltage.shape[0], 3))
    _loaded_duty_cycles(voltage, float(dc_link_voltage), bool(overmodulation), compensate,
                        current, float(inverter.compensation_dead_time), float(period),
                        float(inverter.compensation_sign_current),
                        float(inverter.compensation_threshold_voltage),
                        float(inverter.compensation_on_resistance),
                        inverter.compensation_sign == "linear", out)
    return out
