"""The magnetising curve from no-load runs at several flux levels.

At no load (slip zero, no rotor current) the inverse-Gamma circuit's magnetising
current is the stator current, so each run gives one point of the curve, from the
terminals alone: the rotor flux

    psi_R = (U - R_s I) / (j omega) - L_sigma I

(the stator flux less the leakage flux; U the voltage phasor at the current's sampling
instant, as in :func:`imekf.identify.designed.fit_no_load`) and the secant inductance
L_M = Im Z / omega - L_sigma (Z = U / I) at that flux. The points are fitted with the
motor file's curve L_M(psi) = L_M0 / (1 + (beta psi)^S)
(:class:`imekf.motor.parameters.SaturationCurve`, ``[motor.saturation]``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from imekf.errors import InputDataError
from imekf.identify.circuit import Estimate
from imekf.identify.designed import NO_LOAD_WINDOW, fit_no_load, stator_frequency
from imekf.io.logs import LoggedData
from imekf.motor.parameters import MAX_SATURATION_EXPONENT, SaturationCurve

MIN_SATURATION_POINTS = 3
"""No-load runs the curve needs (three parameters: L_M0, beta, S)."""


@dataclass(frozen=True)
class MagnetisingPoint:
    """One no-load run's point of the magnetising curve.

    Attributes
    ----------
    flux : float
        |psi_R|, Wb (mean over the fitted window).
    inductance : Estimate
        L_M at that flux, H.
    current : float
        The magnetising (no-load stator) current amplitude, A.
    source : str
        The log.
    """

    flux: float
    inductance: Estimate
    current: float
    source: str


def magnetising_point(log: LoggedData, stator_resistance: float,
                      leakage_inductance: Estimate) -> MagnetisingPoint:
    """The rotor flux and L_M of a no-load run (slip taken as zero).

    Parameters
    ----------
    log : LoggedData
        A no-load run at constant speed.
    stator_resistance : float
        R_s, ohm (the DC test's).
    leakage_inductance : Estimate
        L_sigma, H (the single-axis test's).
    """
    fit = fit_no_load(log, leakage_inductance)
    T = log.sample_period
    a = int(log.time.size * (1.0 - NO_LOAD_WINDOW))
    i = log.stator_current[a:, 0] + 1j * log.stator_current[a:, 1]
    omega = stator_frequency(log.stator_voltage[a:], T)
    u = (log.stator_voltage[a:, 0] + 1j * log.stator_voltage[a:, 1]) * np.exp(-0.5j * omega * T)
    u = u * math.sin(0.5 * omega * T) / (0.5 * omega * T)  # fundamental of the staircase
    psi = (u - stator_resistance * i) / (1j * omega) - leakage_inductance.value * i
    return MagnetisingPoint(flux=float(np.mean(np.abs(psi))),
                            inductance=fit.parameters["magnetizing_inductance"],
                            current=float(np.mean(np.abs(i))), source=log.source)


def fit_saturation(points: list[MagnetisingPoint]) -> SaturationCurve:
    """L_M0, beta and S of the motor file's curve through the points (least squares on
    log L_M, :func:`scipy.optimize.least_squares`; 1 <= S <= the motor file's largest).

    Raises
    ------
    InputDataError
        Fewer than :data:`MIN_SATURATION_POINTS` points at distinct fluxes.
    """
    flux = np.array([p.flux for p in points])
    lm = np.array([p.inductance.value for p in points])
    if flux.size < MIN_SATURATION_POINTS or np.ptp(flux) < 0.1 * np.max(flux):
        names = ", ".join(p.source for p in points)
        raise InputDataError(f"{names}: the magnetising curve needs no-load runs at "
                             f"{MIN_SATURATION_POINTS} or more flux levels (10 % apart or "
                             f"more); found {flux.size} at {', '.join(f'{v:.3g}' for v in flux)}"
                             " Wb")

    def residual(theta):
        l0, beta, s = theta
        return np.log(l0) - np.log1p((beta * flux) ** s) - np.log(lm)

    start = np.array([1.2 * np.max(lm), 1.0 / np.max(flux), 6.0])
    fit = optimize.least_squares(residual, start, bounds=([1e-9, 1e-9, 1.0],
                                                          [np.inf, np.inf,
                                                           MAX_SATURATION_EXPONENT]))
    l0, beta, s = (float(v) for v in fit.x)
    return SaturationCurve(unsaturated_inductance=l0, flux_coefficient=beta, exponent=s)
