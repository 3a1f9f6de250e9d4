"""Least squares on a running log with measured speed (state-variable filters).

The inverse-Gamma model in the stationary frame, complex vectors
(u = u_alpha + j u_beta, ...; omega = p omega_m the measured electrical speed):

    u = R_s i + L_sigma di/dt + d psi_R/dt,   d psi_R/dt = R_R i - (a - j omega) psi_R

with a = R_R / L_M = 1/tau_r. Eliminating the unmeasured flux (omega varying
slowly against the filter below) gives the regression form

    s^2 i - j omega s i = th1 (s u - j omega u) + th2 u - th3 s i - th4 i + th5 j omega i

with th1 = 1/L_sigma, th2 = a/L_sigma, th3 = (R_s + R_R)/L_sigma + a,
th4 = R_s a/L_sigma, th5 = R_s/L_sigma. Instead of raw derivatives every
signal goes through the state-variable filter F(s) = lambda^2/(s + lambda)^2
(:data:`SVF_BANDWIDTH`), whose outputs F x, s F x, s^2 F x are exact
derivatives of a filtered signal; the filter is discretised exactly, zero-order
hold for the voltage (held over each period) and first-order hold for the
sampled current. The five th are fitted as functions of the four parameters
(:func:`scipy.optimize.least_squares`), real and imaginary parts stacked.

The regression's terms are some 25 times larger than its left side and cancel,
so whatever the elimination leaves out is amplified. At constant speed its residual
with the true parameters is small (0.04 % of the left side at a 100 us sample
period, 0.002 % at 20 us, on a log discretised exactly); while the speed changes,
the term the elimination drops (j (d omega / dt) psi_R / L_sigma) dominates: on a
start-up log (:func:`imekf.identify.runs.running_log`) the residual with the true
parameters is 86 % of the left side, and the estimates are off by tens of percent.
They serve as start values of an
output-error refinement: the model's current for the logged voltage and speed
(each period advanced exactly, :func:`_simulate`) against the measured one,
with the initial rotor flux as two more unknowns. The intervals come from
that fit's residuals.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize, signal

from imekf.errors import InputDataError
from imekf.identify.checks import current_noise
from imekf.identify.circuit import Z_95, Estimate
from imekf.identify.designed import TestFit
from imekf.logs.reading import LoggedData
from imekf.precompiled import njit

SVF_BANDWIDTH = 2.0 * math.pi * 100.0
"""lambda, rad/s: corner of the state-variable filter (100 Hz: above the stator
frequencies of a running drive, below the 5 kHz Nyquist frequency of a 10 kHz
log, where PWM and sensor noise live)."""
MIN_SPEED_SPAN = 0.2
"""The measured speed must vary over at least this x its maximum (a start-up), or the
flux equation's terms are not told apart."""


def _filtered(x: np.ndarray, T: float, lam: float, hold: str) -> tuple[np.ndarray, ...]:
    """F x, s F x, s^2 F x of a sampled signal (exact discretisation, ``hold`` zoh or foh)."""
    A = np.array([[0.0, 1.0], [-lam * lam, -2.0 * lam]])
    B = np.array([[0.0], [lam * lam]])
    C = np.array([[1.0, 0.0], [0.0, 1.0], [-lam * lam, -2.0 * lam]])
    D = np.array([[0.0], [0.0], [lam * lam]])
    Ad, Bd, Cd, Dd, _ = signal.cont2discrete((A, B, C, D), T, method=hold)
    out = []
    for row in range(3):
        num, den = signal.ss2tf(Ad, Bd, Cd[row:row + 1], Dd[row:row + 1])
        out.append(signal.lfilter(num[0], den, x))
    # zoh: x_k holds u_0 .. u_k-1, the voltage applied up to t_k ("applied-from" log)
    return tuple(out)


def _theta(p: np.ndarray) -> np.ndarray:
    rs, rr, ls, lm = np.exp(p)
    a = rr / lm
    return np.array([1 / ls, a / ls, (rs + rr) / ls + a, rs * a / ls, rs / ls])


def fit_running(log: LoggedData, pole_pairs: int,
                bandwidth: float = SVF_BANDWIDTH) -> TestFit:
    """All four inverse-Gamma parameters from a running log with ``speed_rpm``.

    Raises
    ------
    InputDataError
        No speed column, or a speed that does not vary (no start-up).
    """
    if log.measured_speed_rpm is None:
        raise InputDataError(f"{log.source}: a running log needs a {'speed_rpm'!r} column "
                             "(measured speed)")
    speed = log.measured_speed_rpm
    if np.ptp(speed) < MIN_SPEED_SPAN * max(np.max(np.abs(speed)), 1e-9):
        raise InputDataError(
            f"{log.source}: the measured speed varies by {np.ptp(speed):.3g} rpm only; the "
            "running-log fit needs a start-up or a large speed change"
        )
    T = log.sample_period
    lam = bandwidth
    omega = pole_pairs * speed * 2 * math.pi / 60
    u = log.stator_voltage[:, 0] + 1j * log.stator_voltage[:, 1]
    i = log.stator_current[:, 0] + 1j * log.stator_current[:, 1]

    def filt(x, hold):
        re = _filtered(x.real, T, lam, hold)
        im = _filtered(x.imag, T, lam, hold)
        return tuple(r + 1j * m for r, m in zip(re, im, strict=True))

    u0, u1, _ = filt(u, "zoh")
    wu0, _, _ = filt(omega * u, "zoh")
    i0, i1, i2 = filt(i, "foh")
    wi0, wi1, _ = filt(omega * i, "foh")
    start = int(10.0 / (lam * T))
    sl = slice(start, None)
    phi = np.column_stack((u1 - 1j * wu0, u0, -i1, -i0, 1j * wi0))[sl]
    y = (i2 - 1j * wi1)[sl]
    Phi = np.vstack((phi.real, phi.imag))
    Y = np.concatenate((y.real, y.imag))
    scale = 1.0 / np.maximum(np.sqrt(np.mean(Phi**2, axis=0)), 1e-30)
    th_lin = np.linalg.lstsq(Phi * scale, Y, rcond=None)[0] * scale
    ls0 = 1.0 / th_lin[0] if th_lin[0] > 0 else 0.01
    a0 = th_lin[1] / th_lin[0] if th_lin[1] * th_lin[0] > 0 else 10.0
    rs0 = th_lin[4] / th_lin[0] if th_lin[4] * th_lin[0] > 0 else 1.0
    rr0 = max((th_lin[2] - a0) * ls0 - rs0, 0.1 * rs0)
    p0 = np.log([rs0, rr0, ls0, rr0 / a0])

    def residual(p):
        return (Phi @ _theta(p) - Y) / np.sqrt(Y.size)

    svf = optimize.least_squares(residual, p0, method="lm")
    svf.x = np.clip(svf.x, np.log(1e-4), np.log(1e4))
    svf_values = np.exp(svf.x)

    # output-error refinement: the model's current for the logged voltage and speed
    i_meas = log.stator_current
    volt = np.ascontiguousarray(log.stator_voltage)
    sim = np.empty_like(i_meas)

    def current_error(q):
        rs, rr, ls, lm = np.exp(np.clip(q[:4], -20.0, 20.0))
        try:
            _simulate(volt, omega, i_meas[0], q[4], q[5], rs, rr, ls, lm, T, sim)
        except ZeroDivisionError:  # a double eigenvalue on the way: not the optimum
            return np.full(i_meas.size, 1e6)
        error = (sim - i_meas).ravel()
        return error if np.all(np.isfinite(error)) else np.full(i_meas.size, 1e6)

    noise = max(current_noise(i_meas), 1e-3)
    best = None
    for factor in (1.0, 0.5, 2.0):
        q0 = np.concatenate((svf.x + np.log([1.0, 1.0, factor, 1.0]), [0.0, 0.0]))
        try:
            fit = optimize.least_squares(current_error, q0, method="trf", x_scale="jac")
        except (ValueError, FloatingPointError):
            continue
        if np.isfinite(fit.cost) and (best is None or fit.cost < best.cost):
            best = fit
        # residual at the sensor-noise level: the optimum, no other start needed
        if best is not None and math.sqrt(2.0 * best.cost / best.fun.size) < 3.0 * noise:
            break
    if best is None:
        raise InputDataError(f"{log.source}: the running-log fit did not converge")
    n_res = best.fun.size
    s2 = 2.0 * best.cost / max(n_res - best.x.size, 1)
    try:
        cov = s2 * np.linalg.inv(best.jac.T @ best.jac)
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))[:4]
    except np.linalg.LinAlgError:
        sd = np.full(4, np.inf)
    rs, rr, ls, lm = np.exp(best.x[:4])
    names = ("stator_resistance", "rotor_resistance", "leakage_inductance",
             "magnetizing_inductance")
    units = ("ohm", "ohm", "H", "H")
    values = (rs, rr, ls, lm)
    params = {n: Estimate(float(v), Z_95 * float(v * s), unit)
              for n, v, s, unit in zip(names, values, sd, units, strict=True)}
    current_error(best.x)
    model = sim[:, 0] + 1j * sim[:, 1]
    i = i_meas[:, 0] + 1j * i_meas[:, 1]
    start_values = ", ".join(f"{k} {v:.4g}" for k, v in zip(
        ("R_s", "R_R", "L_sigma", "L_M"), svf_values, strict=True))
    return TestFit(kind="running", source=log.source, parameters=params,
                   residual_rms=float(np.sqrt(np.mean(np.abs(model - i) ** 2) / 2)),
                   time=log.time, measured=i.real, model=model.real,
                   notes=(f"state-variable filter {bandwidth / (2 * math.pi):.0f} Hz regression "
                          f"(start values {start_values}), refined by output error; "
                          f"{pole_pairs} pole pairs",))


@njit(cache=True)
def _simulate(voltage, omega, i0, psi0_re, psi0_im, rs, rr, ls, lm, T, out):
    """Current of the inverse-Gamma model for the logged voltage and speed (A, in place).

    Each period is advanced exactly for its held voltage and speed: the 2x2
    complex system d[i, psi]/dt = M [i, psi] + [u/L_sigma, 0] with
    M = [[-(R_s + R_R)/L_sigma, (a - j omega)/L_sigma], [R_R, -(a - j omega)]],
    e^{M T} from its eigenvalues (Sylvester's formula).
    """
    a = rr / lm
    i = complex(i0[0], i0[1])
    psi = complex(psi0_re, psi0_im)
    for k in range(voltage.shape[0]):
        out[k, 0] = i.real
        out[k, 1] = i.imag
        c = a - 1j * omega[k]
        m11 = -(rs + rr) / ls
        m12 = c / ls
        m21 = rr + 0j
        m22 = -c
        half = 0.5 * (m11 + m22)
        d = np.sqrt(half * half - (m11 * m22 - m12 * m21))
        l1 = half + d
        l2 = half - d
        e1 = np.exp(l1 * T)
        e2 = np.exp(l2 * T)
        # f(M) = (f(l1)(M - l2) - f(l2)(M - l1)) / (l1 - l2), for f = exp and the input integral
        g1 = (e1 - 1.0) / l1
        g2 = (e2 - 1.0) / l2
        den = l1 - l2
        p11 = (e1 * (m11 - l2) - e2 * (m11 - l1)) / den
        p12 = (e1 - e2) * m12 / den
        p21 = (e1 - e2) * m21 / den
        p22 = (e1 * (m22 - l2) - e2 * (m22 - l1)) / den
        q11 = (g1 * (m11 - l2) - g2 * (m11 - l1)) / den
        q21 = (g1 - g2) * m21 / den
        b = complex(voltage[k, 0], voltage[k, 1]) / ls
        i_next = p11 * i + p12 * psi + q11 * b
        psi = p21 * i + p22 * psi + q21 * b
        i = i_next
