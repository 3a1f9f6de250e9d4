"""Fits of the designed identification tests (DC, single-axis standstill, no-load).

All work on the inverse-Gamma parameters (:mod:`imekf.identify.circuit`); the
equations are those of :mod:`imekf.motor.model` written in that form. Along one
axis at standstill (omega_r = 0) with psi_R = (L_m/L_r) psi_r:

    u = R_s i + L_sigma di/dt + d psi_R/dt,   d psi_R/dt = R_R i - (R_R / L_M) psi_R

so in DC steady state u = R_s i (plus the inverter's voltage error), and in
sinusoidal steady state at stator angular frequency omega and slip s the
impedance is Z = R_s + j omega L_sigma + (R_R/s) j omega L_M / (R_R/s + j omega L_M),
which at no load (s -> 0) is R_s + j omega L_s.

A motor with main-flux saturation has the secant L_M(|psi_R|) of its magnetising curve
in place of L_M (:class:`imekf.motor.parameters.SaturationCurve`): given the curve, the
single-axis fit uses the standstill model with it and the mechanical fit rebuilds the
flux with it (:func:`fit_single_axis`, :func:`fit_mechanics`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg, optimize, signal

from imekf.errors import InputDataError
from imekf.identify.checks import current_noise, held_levels, test_axis
from imekf.identify.circuit import Z_95, Estimate
from imekf.identify.inverter_curve import (
    MIN_CURVE_LEVELS,
    InverterCurve,
    axis_error,
    fit_inverter_curve,
)
from imekf.logs.reading import LoggedData
from imekf.motor.model import curve_inductance
from imekf.motor.parameters import SaturationCurve
from imekf.precompiled import njit

DC_SETTLED_FRACTION = 0.25
"""The DC fit uses the last quarter of each held level."""
DC_TAU_RANGE = (0.02, 30.0)
"""s: rotor time constants the DC fit looks for (20 ms to 30 s covers induction
motors from a few hundred watts to megawatts)."""
DC_MIN_TIME_CONSTANTS = 3.0
"""A DC level must last this many rotor time constants (the decay its voltage shows)."""
MIN_TIME_CONSTANTS = 3.0
"""The single-axis test must last this many fitted rotor time constants."""
SINGLE_AXIS_OFF_AXIS = 0.1
"""Off-axis current RMS above this x the on-axis RMS: not a single-axis test."""
NO_LOAD_WINDOW = 0.4
"""The no-load fit uses the last 40 % of the log (after start-up)."""
NO_LOAD_STEADY = 0.05
"""Spread (std / mean) of the current magnitude in the window above this: not steady."""
SATURATED_SUBSTEPS = 2
"""RK4 steps per sample of the saturated standstill model (its fastest time constant,
L_sigma / (R_s + R_R), is tens of samples on the motors of the library)."""


@dataclass(frozen=True)
class TestFit:
    """One log's fit.

    Attributes
    ----------
    kind : str
        The log kind (:data:`imekf.identify.checks.KINDS`).
    source : str
        The log file.
    parameters : dict of str to Estimate
        What the test gives (SI units; keys ``stator_resistance``,
        ``voltage_error``, ``leakage_inductance``, ``rotor_resistance``,
        ``magnetizing_inductance``, ``stator_inductance``, ``rotor_time_constant``).
    residual_rms : float
        RMS of measured minus model current over the fitted samples, A (the DC
        test: against the line's current at each level's mean voltage).
    time, measured, model : ndarray
        For the plot: time (s), measured and model current (A) along the
        test's axis (standstill) or the alpha axis (rotating).
    notes : tuple of str
        What the fit assumed.
    inverter_curve : InverterCurve or None
        The DC test at :data:`~imekf.identify.inverter_curve.MIN_CURVE_LEVELS` or more
        levels: the inverter's voltage-error curve (else None).
    """

    kind: str
    source: str
    parameters: dict[str, Estimate]
    residual_rms: float
    time: np.ndarray = field(repr=False)
    measured: np.ndarray = field(repr=False)
    model: np.ndarray = field(repr=False)
    notes: tuple[str, ...] = ()
    inverter_curve: InverterCurve | None = field(default=None, repr=False)


def fit_dc(log: LoggedData) -> TestFit:
    """R_s and the inverter voltage error from a DC test (two or more held levels).

    Along the test axis, the 10 ms block means of voltage and current of all
    levels are fitted (least squares) with u = R_s i + u_0 + c (i - i_lag):
    while the flux settles after a current step the voltage carries
    d psi_R/dt = R_R (i - psi_R / L_M), psi_R / L_M being the current through a
    first-order lag of the rotor time constant (c = R_R; tau on a grid, then
    refined). R_s is the slope, u_0 the inverter's voltage error (dead time
    and device drops, with the sign of the current). Without a significant
    decay the last term is dropped.

    Raises
    ------
    InputDataError
        Fewer than two distinct levels, or a level not held long enough for
        the rotor flux to settle.
    """
    T = log.sample_period
    axis = test_axis(log.stator_current)
    i = log.stator_current @ axis
    u = log.stator_voltage @ axis
    peak = float(np.max(np.abs(i)))
    block = max(2, int(round(0.01 / T)))
    ranges = [(start, stop) for start, stop in held_levels(i, T)
              if abs(np.mean(i[start:stop])) >= 0.05 * peak and stop - start >= 8 * block]
    windows = [(stop - int((stop - start) * DC_SETTLED_FRACTION), stop)
               for start, stop in ranges]
    I = np.array([np.mean(i[a:b]) for a, b in windows])
    distinct = I.size >= 2 and np.ptp(I) > 0.2 * np.max(np.abs(I))
    if not distinct:
        raise InputDataError(
            f"{log.source}: a DC test needs two or more current levels (at least 20 % "
            f"apart) held at standstill; found {I.size} level(s)"
        )
    # 10 ms block means of each level, from its third block
    rows = np.concatenate([start + np.arange(2 * block, (stop - start) // block * block)
                           for start, stop in ranges])
    n_rows = rows.size // block * block
    rows = rows[:n_rows]

    def blocks(x):
        return x[rows].reshape(-1, block).mean(axis=1)

    t_b, i_b, u_b = blocks(log.time), blocks(i), blocks(u)
    curve = None
    if I.size >= MIN_CURVE_LEVELS:  # the decay is fitted on the voltage less the curve
        curve = _dc_curve(i, u, windows, block, (float(axis[0]), float(axis[1])), T)
        u_b = u_b - curve.axis_error(i_b)

    def decay_column(tau):
        # d psi_R/dt / R_R = i - psi_R / L_M, the flux a first-order lag (tau) of the current
        a = math.exp(-T / tau)
        lag = signal.lfilter([0.0, 1.0 - a], [1.0, -a], i)
        return blocks(i - lag)

    base = np.column_stack((i_b, np.ones_like(i_b)))

    def with_decay(log_tau):
        X = np.column_stack((base, decay_column(math.exp(log_tau))))
        theta, *_ = np.linalg.lstsq(X, u_b, rcond=None)
        return float(np.sum((u_b - X @ theta) ** 2)), X, theta

    def cost(log_tau):
        ssr, _, theta = with_decay(log_tau)
        return ssr if theta[2] > 0 else math.inf  # R_R > 0: the voltage decays, never rises

    grid = np.log(np.geomspace(DC_TAU_RANGE[0], DC_TAU_RANGE[1], 80))
    k = int(np.argmin([cost(g) for g in grid]))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    log_tau = (optimize.minimize_scalar(cost, bounds=(lo, hi), method="bounded").x
               if hi > lo else grid[k])
    tau = math.exp(log_tau)
    ssr, X, theta = with_decay(log_tau)
    dof = max(u_b.size - 3, 1)
    cov = ssr / dof * np.linalg.inv(X.T @ X)
    decaying = theta[2] > 3.0 * math.sqrt(cov[2, 2])
    shortest = min(stop - start for start, stop in ranges) * T
    # a decay slower than the levels, significant or not (then it cannot be told from
    # the slope: the flux never settled), means the levels were too short
    if theta[2] > 0 and shortest < DC_MIN_TIME_CONSTANTS * tau:
        raise InputDataError(
            f"{log.source}: the DC levels are held {shortest:.3g} s, too short for the rotor "
            f"time constant their voltage decays with ({tau:.3g} s): hold each level for at "
            f"least {DC_MIN_TIME_CONSTANTS:g} tau_r (better 5)"
        )
    if not decaying:
        X = base
        theta, *_ = np.linalg.lstsq(X, u_b, rcond=None)
        ssr = float(np.sum((u_b - X @ theta) ** 2))
        cov = ssr / max(u_b.size - 2, 1) * np.linalg.inv(X.T @ X)
    rs, u0 = float(theta[0]), float(theta[1])
    rs_se, u0_se = math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1])
    settled_u = np.array([np.mean(u[a:b]) for a, b in windows])
    if curve is not None:
        rs, rs_se = curve.resistance.value, curve.resistance.half_width / Z_95
        top = float(I[np.argmax(np.abs(I))])
        u0 = float(curve.axis_error(top)[0])
        u0_se = abs(u0 / curve.voltage_error.value) * curve.voltage_error.half_width / Z_95 \
            if curve.voltage_error.value else math.inf
    if not rs > 0:
        raise InputDataError(f"{log.source}: the DC test gives a non-positive resistance "
                             f"({rs:.3g} ohm): voltage and current do not match")
    # per level: the measured current against the model's current at the level's mean
    # voltage (per-sample voltages carry the sensor noise times the loop gain kp)
    sel = np.concatenate([np.arange(a, b) for a, b in windows])
    excess = decay_column(tau) if decaying and curve is None else np.zeros_like(t_b)
    level_error = (curve.axis_error(I) if curve is not None else np.full(I.size, u0))
    model = np.concatenate([
        np.full(b - a, (settled_u[k] - level_error[k]
                        - (theta[2] * np.interp(log.time[a:b].mean(), t_b, excess)
                           if decaying and curve is None else 0.0)) / rs)
        for k, (a, b) in enumerate(windows)])
    parameters = {
        "stator_resistance": Estimate(rs, Z_95 * rs_se, "ohm"),
        "voltage_error": Estimate(u0, Z_95 * u0_se, "V"),
    }
    notes = [f"{I.size} levels, {', '.join(f'{v:.3g}' for v in I)} A; test axis "
             f"({axis[0]:+.3f}, {axis[1]:+.3f}) in alpha-beta",
             f"flux settling: decay {tau:.3g} s fitted out" if decaying
             else "flux settled (no decay seen)"]
    if curve is not None:
        parameters["inverter_voltage_error"] = curve.voltage_error
        parameters["inverter_sign_current"] = curve.sign_current
        notes.append("inverter curve from the settled levels: U = R_s I + error of the three "
                     "legs, each u_0 (2/pi) atan(i/i_c); R_s includes the devices' on-state "
                     "resistance (not separable at DC); voltage error at the top level")
    return TestFit(
        kind="dc", source=log.source, parameters=parameters,
        residual_rms=float(np.sqrt(np.mean((i[sel] - model) ** 2))),
        time=log.time[sel], measured=i[sel], model=model, notes=tuple(notes),
        inverter_curve=curve,
    )


def _dc_curve(i: np.ndarray, u: np.ndarray, windows: list[tuple[int, int]], block: int,
              axis: tuple[float, float], sample_period: float) -> InverterCurve:
    """The inverter curve from the settled window of each DC level: its mean current (A),
    mean voltage (V) and that mean's standard error from 10 ms block means (V)."""
    current, voltage, se = [], [], []
    for a, b in windows:
        n = (b - a) // block
        means = u[b - n * block:b].reshape(n, block).mean(axis=1)
        current.append(float(np.mean(i[a:b])))
        voltage.append(float(np.mean(u[a:b])))
        se.append(float(np.std(means, ddof=1) / math.sqrt(n)) if n > 1 else math.inf)
    return fit_inverter_curve(np.array(current), np.array(voltage), np.array(se), axis,
                              sample_period)


SINGLE_AXIS_FIT = {"method": "lm", "jac": "3-point", "ftol": 1e-12, "xtol": 1e-12}
"""How the single-axis fits run :func:`scipy.optimize.least_squares`: Levenberg-Marquardt
on a central-difference Jacobian, to a cost and a step 1e-12 of their size. The response
is a stiff IIR filter of the whole log (its rotor pole within 1e-4 of 1), whose last bits
move with the BLAS kernel of the ``expm`` before it; forward differences and tolerances
of 1e-8 stop at points up to 164 times the minimum's cost, a different one for each
kernel. With these every start reaches the same minimum on OpenBLAS's Haswell and
SkylakeX kernels, in 11 to 17 evaluations, and the printed fit is the same
(docs/testing.md)."""


def _single_axis_response(theta: np.ndarray, rs: float, u: np.ndarray, T: float) -> np.ndarray:
    """Current along the axis from the voltage (ZOH exact), zero initial state.

    ``theta`` = log of (L_sigma, R_R, L_M), SI.
    """
    l_sigma, r_r, l_m = np.exp(theta)
    A = np.array([[-(rs + r_r) / l_sigma, r_r / (l_m * l_sigma)], [r_r, -r_r / l_m]])
    M = np.zeros((3, 3))
    M[:2, :2] = A * T
    M[0, 2] = T / l_sigma
    E = linalg.expm(M)
    Ad, Bd = E[:2, :2], E[:2, 2]
    num = [0.0, Bd[0], Ad[0, 1] * Bd[1] - Ad[1, 1] * Bd[0]]
    den = [1.0, -(Ad[0, 0] + Ad[1, 1]), Ad[0, 0] * Ad[1, 1] - Ad[0, 1] * Ad[1, 0]]
    return signal.lfilter(num, den, u)


@njit(cache=True)
def _saturated_derivatives(i, psi, u, rs, l_sigma, r_r, l_m0, beta, exponent):
    """d i/dt (A/s) and d psi_R/dt (V) along the axis at standstill with L_M(|psi_R|)."""
    d_psi = r_r * (i - psi / curve_inductance(psi, l_m0, beta, exponent))
    return (u - rs * i - d_psi) / l_sigma, d_psi


@njit(cache=True)
def _saturated_single_axis_kernel(l_sigma, r_r, rs, l_m0, beta, exponent, u, T, substeps,
                                  out):
    """Current along the axis from the voltage (``out`` filled), zero initial state: RK4,
    ``substeps`` steps per sample, the voltage held over each sample."""
    i = 0.0
    psi = 0.0
    h = T / substeps
    out[0] = 0.0
    for k in range(u.size - 1):
        v = u[k]
        for _ in range(substeps):
            a1, b1 = _saturated_derivatives(i, psi, v, rs, l_sigma, r_r, l_m0, beta, exponent)
            a2, b2 = _saturated_derivatives(i + 0.5 * h * a1, psi + 0.5 * h * b1, v, rs,
                                            l_sigma, r_r, l_m0, beta, exponent)
            a3, b3 = _saturated_derivatives(i + 0.5 * h * a2, psi + 0.5 * h * b2, v, rs,
                                            l_sigma, r_r, l_m0, beta, exponent)
            a4, b4 = _saturated_derivatives(i + h * a3, psi + h * b3, v, rs, l_sigma, r_r,
                                            l_m0, beta, exponent)
            i += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            psi += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        out[k + 1] = i


def _saturated_single_axis_response(theta: np.ndarray, rs: float, u: np.ndarray, T: float,
                                    saturation: SaturationCurve) -> np.ndarray:
    """Current along the axis from the voltage with the magnetising curve, zero initial
    state (the voltage of row k held over [t_k, t_k+1), as the logs have it).

    ``theta`` = log of (L_sigma, R_R), SI; ``saturation`` gives L_M(|psi_R|).
    """
    l_sigma, r_r = np.exp(theta[:2])
    out = np.empty(u.size)
    _saturated_single_axis_kernel(float(l_sigma), float(r_r), float(rs),
                                  saturation.unsaturated_inductance,
                                  saturation.flux_coefficient, saturation.exponent,
                                  np.ascontiguousarray(u, dtype=np.float64), T,
                                  SATURATED_SUBSTEPS, out)
    return out


def fit_single_axis(log: LoggedData, stator_resistance: float | None = None,
                    voltage_error: float = 0.0,
                    inverter_curve: InverterCurve | None = None,
                    saturation: SaturationCurve | None = None) -> TestFit:
    """L_sigma, R_R and L_M (hence tau_r) from a single-axis standstill test.

    Output-error least squares (:func:`scipy.optimize.least_squares`): the
    current the standstill model gives for the logged voltage (corrected by
    ``voltage_error`` with the sign of the current) against the measured one.
    Intervals from the residuals (s^2 (J^T J)^-1). With ``saturation`` the model's
    magnetising inductance is that curve's L_M(|psi_R|) and the fit gives L_sigma and
    R_R (starting from the fit without it); tau_r is then L_M0 / R_R, the longest the
    test sees.

    Parameters
    ----------
    log : LoggedData
        The test (starting de-energised).
    stator_resistance : float, optional
        R_s from the DC test, ohm; if None it is fitted too.
    voltage_error : float
        The DC test's voltage error along the same axis, V.
    inverter_curve : InverterCurve, optional
        The DC test's voltage-error curve: used instead of ``voltage_error`` (each
        sample's error at its current, along this test's axis).
    saturation : SaturationCurve, optional
        The magnetising curve L_M(|psi_R|) (H of Wb; from no-load runs at several
        fluxes, :func:`imekf.identify.saturation.fit_saturation`); None: a constant L_M,
        fitted.

    Raises
    ------
    InputDataError
        Current off the axis, a start that is not de-energised, or a test
        shorter than :data:`MIN_TIME_CONSTANTS` fitted rotor time constants.
    """
    if saturation is not None:
        return _fit_saturated_single_axis(log, stator_resistance, voltage_error,
                                          inverter_curve, saturation)
    T = log.sample_period
    axis = test_axis(log.stator_current)
    i = log.stator_current @ axis
    off = log.stator_current @ np.array([-axis[1], axis[0]])
    rms_i = float(np.sqrt(np.mean(i**2)))
    noise = current_noise(log.stator_current)
    if np.sqrt(np.mean(off**2)) > max(SINGLE_AXIS_OFF_AXIS * rms_i, 3.0 * noise):
        raise InputDataError(
            f"{log.source}: not a single-axis test: {np.sqrt(np.mean(off**2)):.3g} A RMS of "
            f"the current is off its main axis (against {rms_i:.3g} A on it)"
        )
    peak = float(np.max(np.abs(i)))
    if abs(i[0]) > 0.05 * peak:
        raise InputDataError(
            f"{log.source}: the single-axis test must start de-energised; the current in the "
            f"first row is {i[0]:.3g} A (peak {peak:.3g} A)"
        )
    if inverter_curve is not None:
        curve = inverter_curve
        u = log.stator_voltage @ axis - axis_error(i, (float(axis[0]), float(axis[1])),
                                                   curve.voltage_error.value,
                                                   curve.sign_current.value)
    else:
        u = log.stator_voltage @ axis - voltage_error * np.sign(np.where(i == 0, 1.0, i))
    n_rows = i.size
    # a rough start: equation error on first differences (L di/dt + R i = u)
    di = np.diff(i) / T
    X = np.column_stack((di, i[:-1]))
    rough = np.linalg.lstsq(X, u[:-1], rcond=None)[0]
    l0 = abs(rough[0]) if rough[0] != 0 else 0.01
    rs_fixed = stator_resistance

    sign = np.sign(np.where(i == 0, 1.0, i))
    fit_u0 = rs_fixed is None  # no DC test: the voltage error is fitted here too

    def residual_free(theta):
        volts = u - theta[4] * sign if fit_u0 else u
        return _single_axis_response(theta[:3], math.exp(theta[3]), volts, T) - i

    def residual_fixed(theta):
        return _single_axis_response(theta, rs_fixed, u, T) - i

    # R_s free first (its extra freedom keeps the fit out of the local minima a fixed,
    # slightly wrong R_s leads to), from several rotor time constants
    best = None
    r0 = max(abs(rough[1]) * 0.5, 1e-3) if rs_fixed is None else max(rs_fixed, 1e-3)
    for tau in (0.05, 0.2, 1.0):
        start = [math.log(l0), math.log(r0), math.log(r0 * tau), math.log(r0)]
        try:
            with np.errstate(divide="raise", over="raise", invalid="raise"):
                fit = optimize.least_squares(residual_free, np.array(start + [0.0] * fit_u0),
                                             **SINGLE_AXIS_FIT)
        except (ArithmeticError, ValueError):  # this start ran off to infinity: the next
            continue
        if np.isfinite(fit.cost) and (best is None or fit.cost < best.cost):
            best = fit
    if best is None:
        raise InputDataError(
            f"{log.source}: the single-axis fit runs off to infinity from every start: the "
            f"log ({n_rows} rows, {n_rows * T:.3g} s) holds no usable single-axis test"
        )
    if rs_fixed is not None:  # then R_s from the DC test, from the free fit's values
        best = optimize.least_squares(residual_fixed, best.x[:3], **SINGLE_AXIS_FIT)
    theta = best.x
    n, p = i.size, theta.size
    s2 = 2.0 * best.cost / max(n - p, 1)
    try:
        cov = s2 * np.linalg.inv(best.jac.T @ best.jac)
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        cov = np.full((p, p), np.inf)
        sd = np.full(p, np.inf)
    values = np.exp(theta)
    l_sigma, r_r, l_m = values[:3]
    rs = rs_fixed if rs_fixed is not None else float(values[3])
    tau = l_m / r_r
    # tau = exp(theta2 - theta1): var of the log = var2 + var1 - 2 cov12
    var_log_tau = (cov[2, 2] + cov[1, 1] - 2 * cov[1, 2]) if np.all(np.isfinite(cov)) else np.inf
    duration = n * T
    if duration < MIN_TIME_CONSTANTS * tau:
        raise InputDataError(
            f"{log.source}: the single-axis test lasts {duration:.3g} s, too short for the "
            f"rotor time constant it shows ({tau:.3g} s): it needs at least "
            f"{MIN_TIME_CONSTANTS:g} tau_r ({MIN_TIME_CONSTANTS * tau:.3g} s)"
        )
    params = {
        "leakage_inductance": Estimate(float(l_sigma), Z_95 * float(l_sigma * sd[0]), "H"),
        "rotor_resistance": Estimate(float(r_r), Z_95 * float(r_r * sd[1]), "ohm"),
        "magnetizing_inductance": Estimate(float(l_m), Z_95 * float(l_m * sd[2]), "H"),
        "rotor_time_constant": Estimate(float(tau),
                                        Z_95 * float(tau * math.sqrt(max(var_log_tau, 0))),
                                        "s"),
    }
    notes = [f"voltage error {voltage_error:.3g} V (from the DC test) removed"
             if voltage_error else "no voltage-error correction from a DC test"]
    if inverter_curve is not None:
        notes[0] = "the DC test's inverter curve removed (each sample's error at its current)"
    _stator_resistance_entries(params, notes, rs, rs_fixed is None, theta, sd, 3)
    if fit_u0:
        u = u - theta[4] * sign
    model = _single_axis_response(theta[:3], rs, u, T)
    return TestFit(kind="single-axis", source=log.source, parameters=params,
                   residual_rms=float(np.sqrt(np.mean((model - i) ** 2))),
                   time=log.time, measured=i, model=model, notes=tuple(notes))


def _stator_resistance_entries(params: dict, notes: list, rs: float, fitted: bool,
                               theta: np.ndarray, sd: np.ndarray, index: int) -> None:
    """R_s (ohm) and the voltage error (V) of a single-axis fit into ``params`` and
    ``notes``: fitted here (log R_s at ``theta[index]``, the voltage error after it, their
    standard errors in ``sd``) or, without ``fitted``, R_s from the DC test."""
    if fitted:
        params["stator_resistance"] = Estimate(rs, Z_95 * float(rs * sd[index]), "ohm")
        params["voltage_error"] = Estimate(float(theta[index + 1]),
                                           Z_95 * float(sd[index + 1]), "V")
        notes.append("R_s and the voltage error fitted here (no DC test)")
    else:
        notes.append(f"R_s = {rs:.4g} ohm from the DC test")


def _fit_saturated_single_axis(log: LoggedData, stator_resistance: float | None,
                               voltage_error: float, inverter_curve: InverterCurve | None,
                               saturation: SaturationCurve) -> TestFit:
    """:func:`fit_single_axis` with the magnetising curve (L_sigma, R_R; R_s and the
    voltage error too without a DC test), from the values of the fit without it."""
    linear = fit_single_axis(log, stator_resistance, voltage_error, inverter_curve)
    T = log.sample_period
    axis = test_axis(log.stator_current)
    i = log.stator_current @ axis
    sign = np.sign(np.where(i == 0, 1.0, i))
    if inverter_curve is not None:
        u = log.stator_voltage @ axis - axis_error(i, (float(axis[0]), float(axis[1])),
                                                   inverter_curve.voltage_error.value,
                                                   inverter_curve.sign_current.value)
    else:
        u = log.stator_voltage @ axis - voltage_error * sign
    fixed = stator_resistance
    p = linear.parameters
    start = [math.log(p["leakage_inductance"].value), math.log(p["rotor_resistance"].value)]
    if fixed is None:
        start += [math.log(p["stator_resistance"].value), p["voltage_error"].value]

    def volts(theta):
        return u if fixed is not None else u - theta[3] * sign

    def residual(theta):
        rs = fixed if fixed is not None else math.exp(theta[2])
        return _saturated_single_axis_response(theta, rs, volts(theta), T, saturation) - i

    best = optimize.least_squares(residual, np.array(start), **SINGLE_AXIS_FIT)
    theta = best.x
    n, n_par = i.size, theta.size
    s2 = 2.0 * best.cost / max(n - n_par, 1)
    try:
        sd = np.sqrt(np.maximum(np.diag(s2 * np.linalg.inv(best.jac.T @ best.jac)), 0.0))
    except np.linalg.LinAlgError:
        sd = np.full(n_par, np.inf)
    l_sigma, r_r = (float(v) for v in np.exp(theta[:2]))
    rs = fixed if fixed is not None else math.exp(theta[2])
    tau = saturation.unsaturated_inductance / r_r
    params = {
        "leakage_inductance": Estimate(l_sigma, Z_95 * float(l_sigma * sd[0]), "H"),
        "rotor_resistance": Estimate(r_r, Z_95 * float(r_r * sd[1]), "ohm"),
        "rotor_time_constant": Estimate(tau, Z_95 * float(tau * sd[1]), "s"),
    }
    notes = [linear.notes[0],
             f"magnetising curve L_M0 {saturation.unsaturated_inductance * 1e3:.4g} mH, beta "
             f"{saturation.flux_coefficient:.4g} 1/Wb, S {saturation.exponent:.4g} in the "
             "model (L_sigma and R_R fitted with it)"]
    _stator_resistance_entries(params, notes, rs, fixed is None, theta, sd, 2)
    model = _saturated_single_axis_response(theta, rs, volts(theta), T, saturation)
    return TestFit(kind="single-axis", source=log.source, parameters=params,
                   residual_rms=float(np.sqrt(np.mean((model - i) ** 2))),
                   time=log.time, measured=i, model=model, notes=tuple(notes))


def stator_frequency(voltage: np.ndarray, T: float) -> float:
    """Angular frequency of a rotating voltage vector, rad/s (LS slope of its angle)."""
    angle = np.unwrap(np.arctan2(voltage[:, 1], voltage[:, 0]))
    t = np.arange(angle.size) * T
    return float(np.polyfit(t, angle, 1)[0])


def no_load_impedance(stator_resistance: float, rotor_resistance: float,
                      leakage_inductance: float, magnetizing_inductance: float,
                      omega: float, slip_frequency: float) -> complex:
    """Inverse-Gamma steady-state impedance, ohm, at stator frequency ``omega`` (rad/s)
    and slip angular frequency ``slip_frequency`` = omega - omega_r (rad/s)."""
    z = stator_resistance + 1j * omega * leakage_inductance
    jxm = 1j * omega * magnetizing_inductance
    if slip_frequency == 0.0:
        return z + jxm
    r = rotor_resistance * omega / slip_frequency
    return z + jxm * r / (jxm + r)


@dataclass(frozen=True)
class NoLoadPhasors:
    """The fundamental of a no-load run's settled window (:func:`no_load_phasors`).

    Attributes
    ----------
    omega : float
        Stator angular frequency, rad/s.
    start : int
        First row of the window.
    current, voltage : ndarray
        The window's complex current (A) and voltage (V, at the current's sampling
        instants, the inverter's error removed when its curve was given), whole
        electrical periods.
    current_phasor, voltage_phasor : complex
        Their fundamentals (complex amplitudes at exp(j omega t)), A and V.
    period : int
        Samples per electrical period (the blocks of the interval).
    """

    omega: float
    start: int
    current: np.ndarray = field(repr=False)
    voltage: np.ndarray = field(repr=False)
    current_phasor: complex
    voltage_phasor: complex
    period: int


def no_load_phasors(log: LoggedData, inverter_curve: InverterCurve | None = None
                    ) -> NoLoadPhasors:
    """The fundamental voltage and current of the last :data:`NO_LOAD_WINDOW` of a run.

    The voltage phasor is moved back half a sample to the current's sampling instant and
    divided by the zero-order hold's gain; with ``inverter_curve`` the inverter's error at
    each sampled current (:meth:`~imekf.identify.inverter_curve.InverterCurve.vector_error`)
    is removed from the commanded voltage first. Both are projected on exp(j omega t)
    over whole electrical periods, so the current's harmonics (the inverter's 5th and
    7th) do not enter the impedance.

    Raises
    ------
    InputDataError
        A current magnitude that is not steady over the window.
    """
    T = log.sample_period
    n = log.time.size
    a = int(n * (1.0 - NO_LOAD_WINDOW))
    i = log.stator_current[a:, 0] + 1j * log.stator_current[a:, 1]
    mag = np.abs(i)
    if np.std(mag) > NO_LOAD_STEADY * np.mean(mag):
        raise InputDataError(
            f"{log.source}: no steady no-load run: the current magnitude varies by "
            f"{100 * np.std(mag) / np.mean(mag):.0f} % over the last {100 * NO_LOAD_WINDOW:.0f} "
            "% of the log (run at constant speed without load)"
        )
    omega = stator_frequency(log.stator_voltage[a:], T)
    volts = log.stator_voltage[a:]
    if inverter_curve is not None:
        volts = volts - inverter_curve.vector_error(log.stator_current[a:])
    u = (volts[:, 0] + 1j * volts[:, 1]) * np.exp(-0.5j * omega * T)
    u = u * math.sin(0.5 * omega * T) / (0.5 * omega * T)  # fundamental of the staircase
    samples = 2 * math.pi / abs(omega) / T
    whole = int(round(int(u.size / samples) * samples)) if u.size >= samples else u.size
    i, u = i[:whole], u[:whole]
    turn = np.exp(-1j * omega * T * np.arange(whole))
    return NoLoadPhasors(omega=omega, start=a, current=i, voltage=u,
                         current_phasor=complex(np.mean(i * turn)),
                         voltage_phasor=complex(np.mean(u * turn)),
                         period=max(4, int(round(samples))))


def fit_no_load(log: LoggedData, leakage_inductance: Estimate | None,
                rotor_resistance: float | None = None, stator_resistance: float | None = None,
                pole_pairs: int | None = None,
                leakage_source: str = "the standstill test",
                inverter_curve: InverterCurve | None = None) -> TestFit:
    """L_s (hence L_M = L_s - L_sigma) from a no-load run at constant speed.

    On the last :data:`NO_LOAD_WINDOW` of the log the impedance Z = U/I is the
    ratio of the fundamental phasors (:func:`no_load_phasors`: the voltage at the
    current's sampling instant, whole periods). Without a speed column the slip
    is taken as zero and L_s = Im Z / omega; with one (and the pole pairs) the
    rotor branch at the measured slip is included. The fundamental of the inverter's
    voltage error is in phase with a sinusoidal current and leaves Im Z alone; its
    harmonics distort the current, and ``inverter_curve`` (the DC test's) removes the
    error from the voltage. The interval comes from the spread of Z over blocks of one
    electrical period. ``leakage_source`` names the log ``leakage_inductance`` comes
    from, in messages.
    """
    T = log.sample_period
    phasors = no_load_phasors(log, inverter_curve)
    omega, a, i, u = phasors.omega, phasors.start, phasors.current, phasors.voltage
    period = phasors.period
    blocks = max(2, u.size // period)
    turn = np.exp(-1j * omega * T * np.arange(u.size))

    def block_impedance(k):
        part = slice(k * period, (k + 1) * period)
        return np.sum(u[part] * turn[part]) / np.sum(i[part] * turn[part])

    zs = np.array([block_impedance(k) for k in range(blocks)])
    z = phasors.voltage_phasor / phasors.current_phasor
    ls = float(z.imag / omega)
    ls_se = float(np.std(zs.imag / omega, ddof=1) / math.sqrt(blocks))
    params = {"stator_inductance": Estimate(ls, Z_95 * ls_se, "H")}
    notes = [f"stator frequency {omega / (2 * math.pi):.2f} Hz",
             "the DC test's inverter curve removed from the voltage"
             if inverter_curve is not None else "no inverter-error correction"]
    speed = log.measured_speed_rpm
    slip_frequency = 0.0
    if speed is not None and pole_pairs is not None:
        omega_r = pole_pairs * float(np.mean(speed[a:])) * 2 * math.pi / 60
        slip_frequency = omega - omega_r
        notes.append(f"measured slip {100 * slip_frequency / omega:.3f} %")
    else:
        notes.append("slip taken as zero (no speed column)")
    if leakage_inductance is not None:
        l_sigma = leakage_inductance.value
        l_m = ls - l_sigma
        if slip_frequency != 0.0 and rotor_resistance is not None and stator_resistance:
            def im_error(lm):
                return (no_load_impedance(stator_resistance, rotor_resistance, l_sigma, lm,
                                          omega, slip_frequency).imag - z.imag)
            lo, hi = 0.2 * l_m, 5.0 * l_m
            if im_error(lo) * im_error(hi) < 0:
                l_m = optimize.brentq(im_error, lo, hi, xtol=1e-12)
        half = math.hypot(Z_95 * ls_se, leakage_inductance.half_width)
        if not l_m > 0:
            raise InputDataError(f"{log.source}: the no-load inductance {ls:.4g} H is below "
                                 f"the leakage inductance {l_sigma:.4g} H of {leakage_source}: "
                                 "the logs do not belong to one motor")
        params["magnetizing_inductance"] = Estimate(float(l_m), half, "H")
    model = u / z
    full_t = log.time[a:a + u.size]
    return TestFit(kind="no-load", source=log.source, parameters=params,
                   residual_rms=float(np.sqrt(np.mean(np.abs(model - i) ** 2) / 2)),
                   time=full_t, measured=i.real, model=model.real, notes=tuple(notes))


def pole_pairs_from_speed(log: LoggedData) -> int | None:
    """Pole pairs from a rotating log with speed: stator frequency / mechanical speed."""
    speed = log.measured_speed_rpm
    if speed is None:
        return None
    a = int(log.time.size * (1.0 - NO_LOAD_WINDOW))
    omega_m = float(np.mean(speed[a:])) * 2 * math.pi / 60
    if abs(omega_m) < 1.0:
        return None
    omega = stator_frequency(log.stator_voltage[a:], log.sample_period)
    p = omega / omega_m
    return int(round(p)) if p > 0.5 else None


@njit(cache=True)
def _saturated_flux(drive, omega, T, r_r, l_m0, beta, exponent, psi):
    """The rotor flux (``psi`` filled, Wb) from the period-mean current ``drive`` (A) and
    the electrical speed ``omega`` (rad/s): each period advanced exactly with the
    secant L_M(|psi_R|) at its start, from zero flux."""
    value = 0.0j
    for k in range(drive.size):
        psi[k] = value
        a = r_r / curve_inductance(abs(value), l_m0, beta, exponent)
        c = a - 1j * omega[k]
        e = np.exp(-c * T)
        value = value * e + r_r * (1.0 - e) / c * drive[k]


MECHANICS_BANDWIDTH = 2.0 * math.pi * 5.0
"""rad/s: first-order state-variable filter of the mechanical fit (5 Hz: passes the
speed ramp of a start-up, removes the PWM-rate torque ripple)."""
MIN_ACCELERATION_SPAN = 0.2
"""The mechanical fit needs a speed change of this x the final speed (a start-up)."""


def fit_mechanics(log: LoggedData, circuit, pole_pairs: int,
                  saturation: SaturationCurve | None = None) -> dict[str, Estimate]:
    """Inertia and viscous friction from a log with speed that holds a speed change.

    The rotor flux is rebuilt from the measured current and speed with the
    identified circuit (d psi_R/dt = R_R i - (R_R/L_M - j omega) psi_R, each
    period advanced exactly; with ``saturation``, L_M = L_M(|psi_R|) of the curve at
    the flux at the period's start), the torque is T_e = (3/2) p Im(conj(psi_R) i),
    and T_e = J d omega_m/dt + B omega_m is fitted by least squares after a
    first-order state-variable filter (:data:`MECHANICS_BANDWIDTH`) on both
    sides. Valid for a log without load torque (the no-load run's start-up).

    Parameters
    ----------
    log : LoggedData
        With ``measured_speed_rpm``.
    circuit : InverseGamma
        The identified electrical parameters.
    pole_pairs : int
        p.
    saturation : SaturationCurve, optional
        The magnetising curve (H of Wb); None: the constant L_M of ``circuit``. A
        start-up from zero flux through the knee of the curve needs it: the constant
        L_M gives the flux's build-up, and so its angle, wrong.

    Returns
    -------
    dict
        ``inertia`` (kg m^2) and ``friction`` (N m s/rad) estimates.

    Raises
    ------
    InputDataError
        No speed column or no speed change.
    """
    speed = log.measured_speed_rpm
    if speed is None or np.ptp(speed) < MIN_ACCELERATION_SPAN * max(np.max(np.abs(speed)),
                                                                      1e-9):
        raise InputDataError(f"{log.source}: the inertia needs a logged speed change "
                             "(a start-up with speed_rpm)")
    T = log.sample_period
    omega_m = speed * 2 * math.pi / 60
    omega = pole_pairs * omega_m
    i = log.stator_current[:, 0] + 1j * log.stator_current[:, 1]
    drive = 0.5 * (i + np.concatenate((i[1:], i[-1:])))
    if saturation is None:
        a = circuit.rotor_resistance / circuit.magnetizing_inductance
        c = a - 1j * omega
        e = np.exp(-c * T)
        gain = circuit.rotor_resistance * (1 - e) / c
        psi = np.empty_like(i)
        value = 0.0j
        for k in range(i.size):  # first-order recursion with varying coefficients
            psi[k] = value
            value = value * e[k] + gain[k] * drive[k]
    else:
        psi = np.empty_like(i)
        _saturated_flux(drive, omega, T, circuit.rotor_resistance,
                        saturation.unsaturated_inductance, saturation.flux_coefficient,
                        saturation.exponent, psi)
    torque = 1.5 * pole_pairs * np.imag(np.conj(psi) * i)
    lam = MECHANICS_BANDWIDTH
    b = math.exp(-lam * T)
    torque_f = signal.lfilter([1 - b], [1, -b], torque)
    speed_f = signal.lfilter([1 - b], [1, -b], omega_m)
    accel_f = lam * (omega_m - speed_f)  # s F omega_m for F = lam / (s + lam)
    start = int(5.0 / (lam * T))
    X = np.column_stack((accel_f, speed_f))[start:]
    y = torque_f[start:]
    theta, *_ = np.linalg.lstsq(X, y, rcond=None)
    res = y - X @ theta
    # filtered residuals are correlated over about 1/lam: count independent samples
    n_eff = max(res.size * lam * T / 2.0, 3.0)
    cov = float(np.sum(res**2)) / res.size * np.linalg.inv(X.T @ X / res.size) / n_eff
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return {"inertia": Estimate(float(theta[0]), Z_95 * float(sd[0]), "kg m^2"),
            "friction": Estimate(float(theta[1]), Z_95 * float(sd[1]), "N m s/rad")}
