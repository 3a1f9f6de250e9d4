"""The inverter's voltage-error curve from a DC test at several current levels.

Each leg of the inverter loses, over a period, the voltage

    e(i) = u_0 s(i) + r_on i,   u_0 = u_dc T_d / T + u_th,   s(i) = (2/pi) atan(i / i_c)

(:func:`imekf.inverter.svm.duty_error`: dead time T_d, device threshold u_th and
on-state resistance r_on; i_c = 0 is the hard sign). A DC test along a unit axis a
(alpha-beta) drives phase x with i_x = I p_x, p_x = a . (cos, sin)(2 pi x / 3), and the
steady voltage along the axis is

    U(I) = R I + (2/3) sum_x p_x u_0 s(I p_x),   R = R_s + r_on

(the Clarke transform of the three legs' errors, projected on the axis). The linear
part of the legs' error is r_on I along the axis, the same as a resistance: at DC no
terminal measurement tells r_on from R_s, so R includes it, and a drive that uses this
R_s needs no on-state compensation. The dead time and the threshold give the same u_0
at one DC link and sample period; u_0 is reported as a threshold voltage (in V, no
u_dc needed); the same error as a dead time is T_d = u_0 T / u_dc.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from imekf.identify.circuit import Z_95, Estimate
from imekf.inverter.svm import current_sign

MIN_CURVE_LEVELS = 3
"""Levels a DC test needs for the curve (three parameters: R, u_0, i_c)."""
PHASE_ANGLES = np.array([0.0, 2.0 * math.pi / 3.0, -2.0 * math.pi / 3.0])
"""rad: the directions of phases a, b, c in the alpha-beta plane."""


@dataclass(frozen=True)
class InverterCurve:
    """The inverter's voltage error identified from a DC staircase.

    Attributes
    ----------
    resistance : Estimate
        R = R_s + r_on, ohm (the on-state resistance is not separable at DC).
    voltage_error : Estimate
        u_0 of each leg, V (dead time and threshold combined, the value to give as
        ``compensation_threshold_voltage`` with ``compensation_dead_time = 0``).
    sign_current : Estimate
        i_c of the smooth sign (2/pi) atan(i / i_c), A (0: the hard sign).
    axis : tuple of 2 float
        The test axis, unit vector in alpha-beta.
    current : ndarray
        The current of each level along the axis, A.
    error : ndarray
        The measured voltage error along the axis at each level, U - R I, V.
    error_half_width : ndarray
        Its 95 % half-width from the level's scatter, V.
    sample_period : float or None
        T of the log, s (u_0 = u_dc T_d / T + u_th holds at it); None: not known.
    """

    resistance: Estimate
    voltage_error: Estimate
    sign_current: Estimate
    axis: tuple[float, float]
    current: np.ndarray
    error: np.ndarray
    error_half_width: np.ndarray
    sample_period: float | None = None

    def axis_error(self, current: np.ndarray | float) -> np.ndarray:
        """The fitted voltage error along the axis at a current along it, V (A in)."""
        return axis_error(np.asarray(current, dtype=float), self.axis,
                          self.voltage_error.value, self.sign_current.value)

    def vector_error(self, current: np.ndarray) -> np.ndarray:
        """The fitted voltage error at alpha-beta currents of any direction, V (A in).

        Parameters
        ----------
        current : ndarray, shape (N, 2)
            Alpha-beta currents, A.

        Returns
        -------
        ndarray, shape (N, 2)
            The three legs' error u_0 s(i_x), Clarke-transformed, V.
        """
        return vector_error(current, self.voltage_error.value, self.sign_current.value)


def soft_sign(current: np.ndarray, sign_current: float) -> np.ndarray:
    """s(i) of the inverter's model (:func:`imekf.inverter.svm.current_sign`) elementwise:
    (2/pi) atan(i / i_c), the hard sign for i_c = 0 (A in, dimensionless out)."""
    flat = [current_sign(float(i), float(sign_current)) for i in np.ravel(current)]
    return np.reshape(np.array(flat), np.shape(current))


def phase_shares(axis: tuple[float, float]) -> np.ndarray:
    """p_x: each phase's current per ampere along the axis (amplitude-invariant Clarke)."""
    return axis[0] * np.cos(PHASE_ANGLES) + axis[1] * np.sin(PHASE_ANGLES)


def axis_error(current: np.ndarray, axis: tuple[float, float], voltage_error: float,
               sign_current: float) -> np.ndarray:
    """The three legs' error u_0 s(i_x) projected on the axis, V, at currents along it (A).

    Parameters
    ----------
    current : ndarray
        Currents along the axis, A.
    axis : tuple of 2 float
        Unit vector in alpha-beta.
    voltage_error : float
        u_0, V.
    sign_current : float
        i_c, A.
    """
    p = phase_shares(axis)
    phase = np.multiply.outer(np.atleast_1d(current), p)
    return 2.0 / 3.0 * voltage_error * (soft_sign(phase, sign_current) @ p)


def vector_error(current: np.ndarray, voltage_error: float, sign_current: float
                 ) -> np.ndarray:
    """The three legs' error u_0 s(i_x) in alpha-beta, V, at alpha-beta currents (A).

    Parameters
    ----------
    current : ndarray, shape (N, 2)
        Alpha-beta currents, A; phase x carries i_x = i_alpha cos(theta_x) + i_beta
        sin(theta_x) (amplitude-invariant Clarke, :data:`PHASE_ANGLES`).
    voltage_error : float
        u_0, V.
    sign_current : float
        i_c, A.

    Returns
    -------
    ndarray, shape (N, 2)
        (2/3) sum_x u_0 s(i_x) (cos(theta_x), sin(theta_x)), V.
    """
    directions = np.column_stack((np.cos(PHASE_ANGLES), np.sin(PHASE_ANGLES)))
    phase = np.asarray(current, dtype=float) @ directions.T
    if sign_current > 0.0:
        signs = 2.0 / math.pi * np.arctan(phase / sign_current)
    else:
        signs = np.sign(phase)
    return 2.0 / 3.0 * voltage_error * (signs @ directions)


def fit_inverter_curve(current: np.ndarray, voltage: np.ndarray, voltage_se: np.ndarray,
                       axis: tuple[float, float], sample_period: float | None = None
                       ) -> InverterCurve:
    """R, u_0 and i_c from the settled levels of a DC test (weighted least squares).

    Parameters
    ----------
    current : ndarray
        Mean current of each level along the axis, A (three or more levels).
    voltage : ndarray
        Mean commanded voltage of each level along the axis, V.
    voltage_se : ndarray
        Standard error of each mean, V (the weights).
    axis : tuple of 2 float
        The test axis, unit vector in alpha-beta.
    sample_period : float, optional
        T of the log, s (kept with the result).

    Notes
    -----
    :func:`scipy.optimize.least_squares` with i_c >= 0; the intervals are
    s^2 (J^T J)^-1 with s^2 the reduced chi-square, at least 1 (a misfit widens them).
    """
    current = np.asarray(current, dtype=float)
    voltage = np.asarray(voltage, dtype=float)
    se = np.maximum(np.asarray(voltage_se, dtype=float), 1e-6 * np.max(np.abs(voltage)))
    top = float(np.max(np.abs(current)))

    def residual(theta):
        r, u0, ic = theta
        return (r * current + axis_error(current, axis, u0, ic) - voltage) / se

    # a start from the line through the two highest levels (the sign saturated there)
    order = np.argsort(np.abs(current))[-2:]
    slope, intercept = np.polyfit(current[order], voltage[order], 1)
    shares = np.abs(phase_shares(axis))
    u_start = intercept / (2.0 / 3.0 * float(np.sum(shares))) if np.any(shares) else 0.0
    start = np.array([max(slope, 1e-9), u_start, 0.02 * top])
    fit = optimize.least_squares(residual, start, bounds=([0.0, -np.inf, 0.0],
                                                          [np.inf, np.inf, np.inf]),
                                 x_scale=[max(abs(slope), 1e-3), max(abs(u_start), 1e-3),
                                          0.02 * top])
    dof = current.size - 3
    chi2 = 2.0 * fit.cost / dof if dof > 0 else math.inf
    try:
        cov = max(chi2, 1.0) * np.linalg.inv(fit.jac.T @ fit.jac)
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        sd = np.full(3, math.inf)
    r, u0, ic = (float(v) for v in fit.x)
    return InverterCurve(
        resistance=Estimate(r, Z_95 * float(sd[0]), "ohm"),
        voltage_error=Estimate(u0, Z_95 * float(sd[1]), "V"),
        sign_current=Estimate(ic, Z_95 * float(sd[2]), "A"),
        axis=(float(axis[0]), float(axis[1])),
        current=current, error=voltage - r * current, error_half_width=Z_95 * se,
        sample_period=sample_period,
    )


def compensation_settings(curve: InverterCurve) -> dict[str, float | str]:
    """The ``[drive.inverter]`` compensation settings (s, V, A, ohm) that reproduce the
    identified error: u_0 as a threshold voltage, no dead time, the smooth sign's i_c,
    no on-state resistance (it is in R_s)."""
    return {"compensation_dead_time": 0.0,
            "compensation_threshold_voltage": curve.voltage_error.value,
            "compensation_sign": "smooth",
            "compensation_sign_current": curve.sign_current.value,
            "compensation_on_resistance": 0.0}
