"""The magnetising curve from no-load runs at several flux levels.

At no load (slip zero, no rotor current) the inverse-Gamma circuit's magnetising
current is the stator current, so each run gives one point of the curve, from the
terminals alone: the secant inductance L_M = Im Z / omega - L_sigma (Z = U / I, the
fundamental phasors of :func:`imekf.identify.designed.no_load_phasors`, the inverter's
error removed with the DC test's curve) and the rotor flux

    |psi_R| = L_M |I|

it holds (the voltage's real part, which carries what is left of the inverter's error,
does not enter). The points are fitted with the
motor file's curve L_M(psi) = L_M0 / (1 + (beta psi)^S)
(:class:`imekf.motor.parameters.SaturationCurve`, ``[motor.saturation]``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize

from imekf.errors import InputDataError
from imekf.identify.circuit import Estimate
from imekf.identify.designed import fit_no_load, no_load_phasors
from imekf.identify.inverter_curve import InverterCurve
from imekf.logs.reading import LoggedData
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


def magnetising_point(log: LoggedData, leakage_inductance: Estimate,
                      inverter_curve: InverterCurve | None = None) -> MagnetisingPoint:
    """The rotor flux and L_M of a no-load run (slip taken as zero).

    Parameters
    ----------
    log : LoggedData
        A no-load run at constant speed.
    leakage_inductance : Estimate
        L_sigma, H (the single-axis test's).
    inverter_curve : InverterCurve, optional
        The DC test's voltage-error curve, removed from the run's voltage.
    """
    fit = fit_no_load(log, leakage_inductance, inverter_curve=inverter_curve)
    inductance = fit.parameters["magnetizing_inductance"]
    current = abs(no_load_phasors(log, inverter_curve).current_phasor)
    return MagnetisingPoint(flux=inductance.value * current, inductance=inductance,
                            current=current, source=log.source)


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
