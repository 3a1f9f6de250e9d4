"""The EKF's discrete filter models and their Jacobians (the one place they live).

Their specification, written independently in plain NumPy (``scipy.linalg.expm``
and a complex-step Jacobian), is :mod:`imekf.estimators.reference`; the tests
hold these models to it (``tests/estimators/test_filter_model.py``).

State x = [i_sa, i_sb, psi_ra, psi_rb, omega_r] (A, A, Wb, Wb, electrical
rad/s), input u = [u_sa, u_sb] (V) held over the period T, and, as in the
paper, d omega_r / dt = 0 over a period. Two discretizations of the same
continuous model (:mod:`imekf.motor.model`):

``euler`` (the paper's)
    x~ = x + T dx/dt, from :func:`imekf.motor.model.electrical_derivatives`
    itself. Its Jacobian is the matrix of docs/model.md, "The Jacobian"
    (the paper's printed one has four wrong entries, docs/corrections.md).

``zoh`` (exact zero-order hold with the speed frozen over the period)
    With the speed fixed the electrical part is linear. In complex notation
    i = i_sa + j i_sb, psi = psi_ra + j psi_rb, u = u_sa + j u_sb it is

        d/dt [i, psi] = M [i, psi] + [b u, 0],
        M = [[-xi, eta (1/tau_r - j omega_r)], [Lm/tau_r, -1/tau_r + j omega_r]],

    so x~ = Phi [i, psi] + Gamma u with Phi = exp(M T) in closed form for a
    2 x 2 matrix (Cayley-Hamilton: exp(M T) = e^{sT} (cosh(qT) I + sinh(qT)/q N),
    s = tr M / 2, N = M - s I, N^2 = q^2 I) and Gamma u = M^-1 (Phi - I) [b u, 0]
    (M is invertible: det M = (R_s / (sigma L_s)) (1/tau_r - j omega_r)). The
    Jacobian's speed column is the analytic derivative of that expression.
    This removes the Euler model's speed bias (docs/estimator.md, measured).

The models take the state as a tuple and return tuples, (prediction,
jacobian): the predicted state [i_sa, i_sb, psi_ra, psi_rb, omega_r] and rows
0-3 of F = d x~ / d x, row by row (20 floats; row 4 is always [0 0 0 0 1]).
They hold no array, so a compiled loop keeps them in registers with no
reference counting (docs/performance.md). :func:`euler_model` and
:func:`zoh_model` take the per-record constants of :func:`filter_constants`,
so that a loop computes those once; :func:`euler_predict`, :func:`zoh_predict`
and :func:`predict` take the packed parameters and write caller arrays.

The ZOH model needs e^{sT}, cosh(qT) and sinh(qT)/q. At the usual sample
rates |qT| and |omega_r T| are small (|qT|^2 is about 0.02 at 3000 rad/s and
100 us for the shipped motors, 1e-4 at their rated speed), and there they come
from power series in (qT)^2 and (omega_r T / 2)^2, truncated where the next term
is below 1e-17 of the sum: 4 terms up to 1e-3, 6 up to 1/16
(:data:`ZOH_SHORT_SERIES_BOUND`, :data:`ZOH_SERIES_BOUND`); no square root
(cosh(qT) and sinh(qT)/q are functions of q^2), no sin, cos or expm1. Beyond the
series' range the closed forms are used.
"""

from __future__ import annotations

import math

import numpy as np

from imekf.motor.model import electrical_derivatives_from, model_coefficients
from imekf.motor.parameters import LM, RS
from imekf.precompiled import njit

EULER = 0
ZOH = 1
DISCRETIZATIONS = {"euler": EULER, "zoh": ZOH}
"""Discretization names accepted by the configuration, and their kernel codes."""


@njit(cache=True)
def filter_constants(params, sample_period):
    """Per-record constants of both filter models, from :func:`model_coefficients`.

    The models divide by motor parameters and take exponentials of constant
    arguments; a record computes these once and passes them to
    :func:`euler_model`, :func:`zoh_model` or :func:`model`.

    Parameters
    ----------
    params : ndarray
        Packed motor parameters (:meth:`MotorParameters.pack`).
    sample_period : float
        T, s.

    Returns
    -------
    tuple of :data:`N_CONSTANTS` float
        (xi in 1/s, eta in 1/H, b in 1/H, 1/tau_r in 1/s, Lm in H, exp(sigma),
        expm1(sigma), sigma Ls / Rs in s) with sigma = -(xi + 1/tau_r) T / 2, the
        real part of s T in the ZOH model (dimensionless), and
        sigma Ls / Rs = 1 / (b Rs).
    """
    xi, eta, b, inv_tau_r = model_coefficients(params)
    sigma = 0.5 * (-xi - inv_tau_r) * sample_period
    return (xi, eta, b, inv_tau_r, params[LM], math.exp(sigma), math.expm1(sigma),
            1.0 / (b * params[RS]))


N_CONSTANTS = 8
"""Length of the tuple of :func:`filter_constants`."""


# The power series of the ZOH model, 6 terms each, lowest power first: at the bound
# the first omitted term is below 1e-17 of the sum.
ZOH_SERIES_BOUND = 1.0 / 16.0
"""|qT|^2 and (omega_r T / 2)^2 up to which the ZOH model uses its power series."""
ZOH_SHORT_SERIES_BOUND = 1.0e-3
"""|qT|^2 and (omega_r T / 2)^2 up to which the first 4 terms of each series are
enough: there too the first omitted term is below 1e-17 of the sum (at most 2.8e-18,
the sine's). At T = 100 us that is the speeds below about 600 electrical rad/s for
the shipped motors (twice their rated speed), where a drive spends most of its time;
the 2 terms fewer save about 4 ns of a ZOH step of about 100 (docs/performance.md)."""
SHORT_TERMS = 4
_COSH_M1 = tuple(1.0 / math.factorial(2 * n) for n in range(1, 7))  # (cosh(qT) - 1) / z
_SINH_M1 = tuple(1.0 / math.factorial(2 * n + 1) for n in range(1, 7))  # (sinh(qT)/(qT) - 1) / z
_COS_M1 = tuple((-1.0) ** n / math.factorial(2 * n) for n in range(1, 7))  # (cos t - 1) / t^2
_SIN = tuple((-1.0) ** n / math.factorial(2 * n + 1) for n in range(6))  # sin(t) / t


@njit(cache=True, inline="always")
def _scale(z, c):
    """z c for complex z and real c: two products (Numba multiplies a real by a
    complex as two complex numbers: four products and two sums, same result)."""
    return complex(z.real * c, z.imag * c)


@njit(cache=True, inline="always")
def _times_j(z, c):
    """z (j c) for complex z and real c, the product with an imaginary number."""
    return complex(-(z.imag * c), z.real * c)


@njit(cache=True, inline="always")
def _series(z, z2, z4, c):
    """sum_n c_n z^n for 6 real coefficients, lowest power first, given z^2 and
    z^4 (Estrin's scheme: two levels of products instead of five in a row)."""
    return ((c[0] + _scale(z, c[1])) + z2 * (c[2] + _scale(z, c[3]))
            + z4 * (c[4] + _scale(z, c[5])))


@njit(cache=True, inline="always")
def _series_real(t, t2, t4, c):
    """:func:`_series` for real t."""
    return (c[0] + c[1] * t) + t2 * (c[2] + c[3] * t) + t4 * (c[4] + c[5] * t)


@njit(cache=True, inline="always")
def _short_series(z, z2, c):
    """The first :data:`SHORT_TERMS` terms of :func:`_series`, given z^2."""
    return (c[0] + _scale(z, c[1])) + z2 * (c[2] + _scale(z, c[3]))


@njit(cache=True, inline="always")
def _short_series_real(t, t2, c):
    """:func:`_short_series` for real t."""
    return (c[0] + c[1] * t) + t2 * (c[2] + c[3] * t)


@njit(cache=True, inline="always")
def euler_model(x, u_sa, u_sb, constants, sample_period):
    """Forward-Euler filter model and its Jacobian (docs/model.md, "The filter's model").

    Parameters
    ----------
    x : tuple of 5 float
        Estimate [i_sa, i_sb, psi_ra, psi_rb, omega_r] at t_k (A, Wb, rad/s).
    u_sa, u_sb : float
        Stator voltage applied over [t_k, t_k+1), V.
    constants : tuple of float
        :func:`filter_constants` of the motor parameters and ``sample_period``.
    sample_period : float
        T, s.

    Returns
    -------
    prediction : tuple of 5 float
        x~ = x + T dx/dt at t_k+1 (the speed unchanged), dx/dt from the motor
        model itself (:func:`imekf.motor.model.electrical_derivatives_from`).
    jacobian : tuple of 20 float
        Rows 0-3 of F = d x~ / d x, row by row.
    """
    T = sample_period
    xi, eta, b, inv_tau_r, lm, _, _, _ = constants
    i_sa, i_sb, psi_ra, psi_rb, w = x
    d0, d1, d2, d3 = electrical_derivatives_from(i_sa, i_sb, psi_ra, psi_rb, w, u_sa, u_sb,
                                                 xi, eta, b, inv_tau_r, lm)
    prediction = (i_sa + T * d0, i_sb + T * d1, psi_ra + T * d2, psi_rb + T * d3, w)
    jacobian = (
        1.0 - xi * T, 0.0, eta * T * inv_tau_r, eta * T * w, eta * T * psi_rb,
        0.0, 1.0 - xi * T, -eta * T * w, eta * T * inv_tau_r, -eta * T * psi_ra,
        lm * T * inv_tau_r, 0.0, 1.0 - T * inv_tau_r, -T * w, -T * psi_rb,
        0.0, lm * T * inv_tau_r, T * w, 1.0 - T * inv_tau_r, T * psi_ra,
    )
    return prediction, jacobian


@njit(cache=True, inline="always")
def _q2(w, constants):
    """h = N_11 and q^2 = h^2 + m12 m21 at speed w (module docstring)."""
    xi, eta, _, inv_tau_r, lm, _, _, _ = constants
    h = complex(0.5 * (inv_tau_r - xi), -0.5 * w)
    return h, h * h + _scale(complex(eta * inv_tau_r, -eta * w), lm * inv_tau_r)


@njit(cache=True, inline="always")
def _in_series_range(q2, theta, sample_period):
    """|q2 T^2| and theta^2 within :data:`ZOH_SERIES_BOUND`?"""
    z = _scale(q2, sample_period * sample_period)
    return ((z.real * z.real + z.imag * z.imag <= ZOH_SERIES_BOUND * ZOH_SERIES_BOUND)
            & (theta * theta <= ZOH_SERIES_BOUND))


@njit(cache=True, inline="always")
def _in_short_series_range(q2, theta, sample_period):
    """|q2 T^2| and theta^2 within :data:`ZOH_SHORT_SERIES_BOUND`?"""
    z = _scale(q2, sample_period * sample_period)
    return ((z.real * z.real + z.imag * z.imag
             <= ZOH_SHORT_SERIES_BOUND * ZOH_SHORT_SERIES_BOUND)
            & (theta * theta <= ZOH_SHORT_SERIES_BOUND))


@njit(cache=True, inline="always")
def zoh_in_series_range(w, constants, sample_period):
    """Does :func:`zoh_model_series` hold at speed w (electrical rad/s)?"""
    _, q2 = _q2(w, constants)
    return _in_series_range(q2, 0.5 * w * sample_period, sample_period)


@njit(cache=True, inline="always")
def _series_functions(q2, theta, sample_period):
    """(cosh(qT) - 1, g = sinh(qT) / q, dg / d(q^2)) and (cos(theta) - 1, sin(theta))
    from the power series in z = q^2 T^2 and theta^2 (within the bound).

    With C1 = (cosh(qT) - 1) / z and S1 = (sinh(qT) / (qT) - 1) / z:
    sinh(qT) / (qT) = 1 + z S1, and its derivative in z is (C1 - S1) / 2.
    """
    T = sample_period
    z = _scale(q2, T * T)
    z2 = z * z
    z4 = z2 * z2
    c1 = _series(z, z2, z4, _COSH_M1)
    s1 = _series(z, z2, z4, _SINH_M1)
    t2 = theta * theta
    t4 = t2 * t2
    t8 = t4 * t4
    return ((z * c1, _scale(1.0 + z * s1, T), _scale(c1 - s1, 0.5 * T * T * T)),
            (t2 * _series_real(t2, t4, t8, _COS_M1), theta * _series_real(t2, t4, t8, _SIN)))


@njit(cache=True, inline="always")
def _short_series_functions(q2, theta, sample_period):
    """:func:`_series_functions` from the first :data:`SHORT_TERMS` terms of each
    series (within :data:`ZOH_SHORT_SERIES_BOUND`)."""
    T = sample_period
    z = _scale(q2, T * T)
    z2 = z * z
    c1 = _short_series(z, z2, _COSH_M1)
    s1 = _short_series(z, z2, _SINH_M1)
    t2 = theta * theta
    t4 = t2 * t2
    return ((z * c1, _scale(1.0 + z * s1, T), _scale(c1 - s1, 0.5 * T * T * T)),
            (t2 * _short_series_real(t2, t4, _COS_M1),
             theta * _short_series_real(t2, t4, _SIN)))


@njit(cache=True)
def _closed_form_functions(q2, theta, sample_period):
    """:func:`_series_functions` from the closed forms, for any q2 and theta.

    q = sqrt(q2) (principal root); cosh(qT) - 1 = 2 sinh^2(qT/2) and
    sinh(qT) = 2 sinh(qT/2) cosh(qT/2) from expm1 of Re(qT)/2 and sin, cos of
    Im(qT)/2; cos(theta) - 1 = -2 sin^2(theta/2). Every term is free of
    cancellation, except dg / d(q^2) = (T cosh(qT) - g) / (2 q^2) for |qT| -> 0
    (not used there: the series cover |qT|^2 <= 1/16).
    """
    T = sample_period
    r = math.sqrt(q2.real * q2.real + q2.imag * q2.imag)
    t = math.sqrt(0.5 * (r + abs(q2.real)))
    t2 = 2.0 * t if t > 0.0 else 1.0  # q2 = 0 gives q = 0
    if q2.real >= 0.0:
        q = complex(t, q2.imag / t2)
    else:
        q = complex(abs(q2.imag) / t2, math.copysign(t, q2.imag))
    half_re = 0.5 * T * q.real
    half_im = 0.5 * T * q.imag
    em = math.expm1(half_re)  # sinh and cosh of half_re without cancellation
    inv_exp = 1.0 / (em + 1.0)
    sinh_re = 0.5 * em * (em + 2.0) * inv_exp
    cosh_re = sinh_re + inv_exp
    sin_im = math.sin(half_im)
    cos_im = math.cos(half_im)
    sinh_half = complex(sinh_re * cos_im, cosh_re * sin_im)  # sinh(qT/2)
    cosh_half = complex(cosh_re * cos_im, sinh_re * sin_im)  # cosh(qT/2)
    ch_minus_1 = _scale(sinh_half * sinh_half, 2.0)
    inv_q = _scale(q.conjugate(), 1.0 / (q.real * q.real + q.imag * q.imag))
    g = _scale(sinh_half * cosh_half, 2.0) * inv_q
    dg_dq2 = (_scale(1.0 + ch_minus_1, T) - g) * _scale(inv_q * inv_q, 0.5)
    sin_quarter = math.sin(0.5 * theta)
    return ((ch_minus_1, g, dg_dq2),
            (-2.0 * sin_quarter * sin_quarter, 2.0 * sin_quarter * math.cos(0.5 * theta)))


@njit(cache=True, inline="always")
def _phi(w, constants, sample_period, h, functions):
    """Phi = e^{A_c T} of the ZOH model, its derivative in the speed and the terms of
    Gamma, from h and the elementary functions (:func:`_elementary_functions`); the one
    place of these expressions (:func:`_zoh_with`, :func:`zoh_coefficients`).

    - e^{sT} = e^sigma e^{j omega_r T/2} from the constants e^sigma and
      e^sigma - 1; Phi_11 - 1 = (e^{sT} - 1) + e^{sT} (cosh(qT) - 1) + e g h, every
      term free of cancellation;
    - M = [[m11, m12], [m21, m22]] (m11, m21 real); as m12 = -eta m22, det M = -rho m22
      with rho = R_s / (sigma L_s), and M^-1 = -(1/rho) [[1, eta], [-m21 / m22,
      m11 / m22]]: one division (by |m22|^2), none by det M;
    - d Phi / d omega = T ds Phi + e (dch I + dg N + g dN), ds = j/2,
      dN = [[dh, dm12], [0, -dh]]; dM/d omega_r = [[0, -j eta], [0, j]] is imaginary.

    Returns
    -------
    tuple of complex (and m21 real)
        (p11, p12, p21, p22, dp11, dp12, dp21, dp22, Phi_11 - 1, m21, 1 / m22).
    """
    T = sample_period
    _, eta, _, inv_tau_r, lm, exp_sigma, expm1_sigma, _ = constants
    (ch_minus_1, g, dg_dq2), (cos_m1, sin_half) = functions
    m12 = complex(eta * inv_tau_r, -eta * w)
    m21 = lm * inv_tau_r
    m22 = complex(-inv_tau_r, w)
    # dq2 = 2 h dh + dm12 m21 with dh = -j / 2
    dq2 = complex(h.imag, -h.real - eta * m21)
    e = complex(exp_sigma * (1.0 + cos_m1), exp_sigma * sin_half)  # e^{sT}
    e_minus_1 = complex(expm1_sigma * (1.0 + cos_m1) + cos_m1, exp_sigma * sin_half)
    ch = 1.0 + ch_minus_1  # cosh(qT)
    dch_dq2 = _scale(g, 0.5 * T)  # d cosh(qT) / d(q^2) = T sinh(qT) / (2q)
    # Phi = e (ch I + g N), N = [[h, m12], [m21, -h]]
    eg = e * g
    gh = g * h
    p11 = e * (ch + gh)
    p12 = eg * m12
    p21 = _scale(eg, m21)
    p22 = e * (ch - gh)
    inv_m22 = _scale(m22.conjugate(), 1.0 / (m22.real * m22.real + m22.imag * m22.imag))
    p11_minus_1 = e_minus_1 + e * ch_minus_1 + eg * h
    dch = dch_dq2 * dq2
    dg = dg_dq2 * dq2
    half_T = T * 0.5
    g_dh = _times_j(g, -0.5)
    dgh = dg * h
    dp11 = _times_j(p11, half_T) + e * (dch + dgh + g_dh)
    dp12 = _times_j(p12, half_T) + e * (dg * m12 + _times_j(g, -eta))
    dp21 = _times_j(p21, half_T) + e * _scale(dg, m21)
    dp22 = _times_j(p22, half_T) + e * (dch - dgh - g_dh)
    return p11, p12, p21, p22, dp11, dp12, dp21, dp22, p11_minus_1, m21, inv_m22


@njit(cache=True, inline="always")
def _elementary_functions(w, constants, sample_period):
    """h and the elementary functions of the ZOH model at speed w: the short series,
    the series or the closed form, by where (q T)^2 and (omega_r T / 2) are."""
    theta = 0.5 * w * sample_period
    h, q2 = _q2(w, constants)
    if _in_short_series_range(q2, theta, sample_period):
        return h, _short_series_functions(q2, theta, sample_period)
    if _in_series_range(q2, theta, sample_period):
        return h, _series_functions(q2, theta, sample_period)
    return h, _closed_form_functions(q2, theta, sample_period)


@njit(cache=True, inline="always")
def _zoh_with(x, u_sa, u_sb, constants, sample_period, h, functions):
    """The ZOH model and its Jacobian from h and the elementary functions
    (:func:`_elementary_functions`).

    The expressions of the module docstring, evaluated for speed: Phi, its speed
    derivative and M^-1 from :func:`_phi`; here Gamma u and its speed derivative.
    M_11 = -xi and M_21 = Lm / tau_r are real and dM/d omega_r is imaginary, so their
    products are :func:`_scale` and :func:`_times_j`, not complex products (the
    skipped terms are exact zeros).
    """
    T = sample_period
    xi, eta, b, _, _, _, _, inv_rho = constants
    i0 = complex(x[0], x[1])
    psi0 = complex(x[2], x[3])
    p11, p12, p21, p22, dp11, dp12, dp21, dp22, p11_minus_1, m21, inv_m22 = _phi(
        x[4], constants, T, h, functions)

    # Gamma u = M^-1 (Phi - I) [b u, 0] (M^-1: :func:`_phi`)
    bu = complex(b * u_sa, b * u_sb)
    w1 = p11_minus_1 * bu
    w2 = p21 * bu
    gu1 = _scale(w1 + _scale(w2, eta), -inv_rho)
    gu2 = (_scale(w1, m21 * inv_rho) + _scale(w2, xi * inv_rho)) * inv_m22
    i1 = p11 * i0 + p12 * psi0 + gu1
    psi1 = p21 * i0 + p22 * psi0 + gu2

    # d(Gamma u) / d omega = M^-1 (dPhi [b u, 0] - dM Gamma u), dM Gamma u = j gu2 [-eta, 1]
    # (whose part in the first row of M^-1 cancels exactly: dropped)
    v1 = dp11 * bu
    v2 = dp21 * bu
    dgu1 = _scale(v1 + _scale(v2, eta), -inv_rho)
    j_gu2 = _times_j(gu2, 1.0)
    dgu2 = (_scale(v1 + _scale(j_gu2, eta), m21 * inv_rho)
            + _scale(v2 - j_gu2, xi * inv_rho)) * inv_m22
    di = dp11 * i0 + dp12 * psi0 + dgu1
    dpsi = dp21 * i0 + dp22 * psi0 + dgu2

    # the 2 x 2 blocks of F are multiplications by p11, p12, p21, p22
    prediction = (i1.real, i1.imag, psi1.real, psi1.imag, x[4])
    jacobian = (
        p11.real, -p11.imag, p12.real, -p12.imag, di.real,
        p11.imag, p11.real, p12.imag, p12.real, di.imag,
        p21.real, -p21.imag, p22.real, -p22.imag, dpsi.real,
        p21.imag, p21.real, p22.imag, p22.real, dpsi.imag,
    )
    return prediction, jacobian


@njit(cache=True, inline="always")
def zoh_model(x, u_sa, u_sb, constants, sample_period):
    """Exact zero-order-hold filter model (speed frozen over T) and its Jacobian.

    Arguments and results as :func:`euler_model`: the prediction x~ at t_k+1
    (the speed unchanged) and rows 0-3 of F = d x~ / d x, as tuples.
    """
    h, functions = _elementary_functions(x[4], constants, sample_period)
    return _zoh_with(x, u_sa, u_sb, constants, sample_period, h, functions)


@njit(cache=True, inline="always")
def zoh_model_series(x, u_sa, u_sb, constants, sample_period):
    """:func:`zoh_model` where :func:`zoh_in_series_range` holds: no branch and no
    call, for loops that the compiler vectorizes (the batch's lanes)."""
    theta = 0.5 * x[4] * sample_period
    h, q2 = _q2(x[4], constants)
    return _zoh_with(x, u_sa, u_sb, constants, sample_period, h,
                     _series_functions(q2, theta, sample_period))


@njit(cache=True, inline="always")
def zoh_coefficients(w, constants, sample_period):
    """The ZOH model at speed w as 12 complex coefficients, and their speed derivatives.

    With the speed frozen the model is linear in i, psi and b u (complex notation of
    the module docstring): x~ = Phi [i, psi] + Gamma u with

        i~ = p11 i + p12 psi + G1 b u,   psi~ = p21 i + p22 psi + G2 b u,

    and its speed column is the same with the derivatives dp11 ... dG2. These are
    the quantities of :func:`_zoh_with` (G1 b u and G2 b u its Gamma u), gathered so
    that :func:`zoh_from_coefficients` can reuse them at a nearby speed
    (:func:`reused_zoh_model`).

    Parameters
    ----------
    w : float
        Electrical rotor speed, rad/s.
    constants : tuple of float
        :func:`filter_constants` of the motor parameters and ``sample_period``.
    sample_period : float
        T, s.

    Returns
    -------
    tuple of 12 complex
        (p11, p12, p21, p22, G1, G2, dp11, dp12, dp21, dp22, dG1, dG2); p and dp
        dimensionless and s (per rad/s), G and dG in s and s^2 (b u is in A/s).
    """
    xi, eta, _, _, _, _, _, inv_rho = constants
    h, functions = _elementary_functions(w, constants, sample_period)
    p11, p12, p21, p22, dp11, dp12, dp21, dp22, p11_minus_1, m21, inv_m22 = _phi(
        w, constants, sample_period, h, functions)
    g1 = _scale(p11_minus_1 + _scale(p21, eta), -inv_rho)
    g2 = (_scale(p11_minus_1, m21 * inv_rho) + _scale(p21, xi * inv_rho)) * inv_m22
    dg1 = _scale(dp11 + _scale(dp21, eta), -inv_rho)
    j_g2 = _times_j(g2, 1.0)
    dg2 = (_scale(dp11 + _scale(j_g2, eta), m21 * inv_rho)
           + _scale(dp21 - j_g2, xi * inv_rho)) * inv_m22
    return (p11, p12, p21, p22, g1, g2, dp11, dp12, dp21, dp22, dg1, dg2)


@njit(cache=True)
def zoh_coefficients_call(w, constants, sample_period):
    """:func:`zoh_coefficients` compiled as a function of its own, for a loop that
    computes them rarely: a call there instead of another inlined copy of the model
    (shorter compilation, smaller loop)."""
    return zoh_coefficients(w, constants, sample_period)


@njit(cache=True, inline="always")
def zoh_from_coefficients(x, u_sa, u_sb, b, coefficients, delta):
    """The ZOH model from :func:`zoh_coefficients` taken at the speed x[4] - delta.

    Phi and Gamma are moved to x[4] to first order (p + dp delta, G + dG delta: an
    error that grows as delta^2, 2.3e-7 in the largest entry of Phi, d i / d psi of
    size 1.4, at delta = 1 rad/s for the 2.2 kW motor at T = 100 us), the speed
    column is used as it is (an error of about T |delta| of its size). With
    delta = 0 this is the model itself (:func:`zoh_model`, to rounding; tested).

    Parameters
    ----------
    x : tuple of 5 float
        Estimate at t_k (A, Wb, electrical rad/s).
    u_sa, u_sb : float
        Stator voltage over [t_k, t_k+1), V.
    b : float
        1 / (sigma L_s), 1/H (``filter_constants(...)[2]``).
    coefficients : tuple of 12 complex
        :func:`zoh_coefficients` at speed x[4] - delta.
    delta : float
        Speed change since the coefficients were computed, electrical rad/s.

    Returns
    -------
    prediction, jacobian
        As :func:`zoh_model`.
    """
    p11, p12, p21, p22, g1, g2, dp11, dp12, dp21, dp22, dg1, dg2 = coefficients
    p11 = p11 + _scale(dp11, delta)
    p12 = p12 + _scale(dp12, delta)
    p21 = p21 + _scale(dp21, delta)
    p22 = p22 + _scale(dp22, delta)
    g1 = g1 + _scale(dg1, delta)
    g2 = g2 + _scale(dg2, delta)
    i0 = complex(x[0], x[1])
    psi0 = complex(x[2], x[3])
    bu = complex(b * u_sa, b * u_sb)
    i1 = p11 * i0 + p12 * psi0 + g1 * bu
    psi1 = p21 * i0 + p22 * psi0 + g2 * bu
    di = dp11 * i0 + dp12 * psi0 + dg1 * bu
    dpsi = dp21 * i0 + dp22 * psi0 + dg2 * bu
    prediction = (i1.real, i1.imag, psi1.real, psi1.imag, x[4])
    jacobian = (
        p11.real, -p11.imag, p12.real, -p12.imag, di.real,
        p11.imag, p11.real, p12.imag, p12.real, di.imag,
        p21.real, -p21.imag, p22.real, -p22.imag, dpsi.real,
        p21.imag, p21.real, p22.imag, p22.real, dpsi.imag,
    )
    return prediction, jacobian


DEFAULT_ZOH_REUSE_TOLERANCE = 0.0
"""Electrical rad/s: the default of ``EkfConfig.zoh_reuse_tolerance``, the exact ZOH
model at every step (no reuse)."""


@njit(cache=True, inline="always")
def zoh_reuse_anchor(w, tolerance):
    """The speed whose ZOH coefficients :func:`reused_zoh_model` takes at speed w: the
    multiple of 2 h (h = ``tolerance`` > 0) nearest w, electrical rad/s; within h of w."""
    spacing = 2.0 * tolerance
    return spacing * np.floor(w / spacing + 0.5)


@njit(cache=True, inline="always")
def reused_zoh_model(x, u_sa, u_sb, constants, sample_period, tolerance):
    """The ZOH model with its coefficients taken on a grid of speeds (an approximation).

    :func:`zoh_coefficients` at the grid point a nearest the speed
    (:func:`zoh_reuse_anchor`: a multiple of 2 h, |x[4] - a| <= h), moved to x[4] to
    first order (:func:`zoh_from_coefficients`). It depends on the state alone, not on
    where the speed was before, so a loop may keep the coefficients while the grid point
    stays (``ekf_kernel.run_rows``) and gives the same numbers as this function, in
    chunks too. Its error against :func:`zoh_model` grows as h^2 in Phi and Gamma and as
    h in the speed column (:func:`zoh_from_coefficients`; docs/performance.md measures
    what it costs the estimates).

    Parameters
    ----------
    x, u_sa, u_sb, constants, sample_period
        As :func:`zoh_model`.
    tolerance : float
        h > 0, electrical rad/s (``EkfConfig.zoh_reuse_tolerance``).

    Returns
    -------
    prediction, jacobian
        As :func:`zoh_model`.
    """
    anchor = zoh_reuse_anchor(x[4], tolerance)
    return zoh_from_coefficients(x, u_sa, u_sb, constants[2],
                                 zoh_coefficients(anchor, constants, sample_period),
                                 x[4] - anchor)


@njit(cache=True, inline="always")
def model(discretization, x, u_sa, u_sb, constants, sample_period):
    """:func:`zoh_model` or :func:`euler_model` by code (:data:`ZOH` or :data:`EULER`)."""
    if discretization == ZOH:
        return zoh_model(x, u_sa, u_sb, constants, sample_period)
    return euler_model(x, u_sa, u_sb, constants, sample_period)


@njit(cache=True)
def zoh_prediction(x, u_sa, u_sb, constants, sample_period):
    """:func:`zoh_model` compiled as a function of its own, called rather than inlined.

    For the models that evaluate the filter model several times a step (the finite
    differences of the R_s, R_r and saturation-aware EKFs): each inlined copy is
    compiled on its own, and three to five of them took most of the closed loop's
    compile (docs/performance.md, "Compile time"). Arguments and results as
    :func:`zoh_model`, bit for bit.
    """
    return zoh_model(x, u_sa, u_sb, constants, sample_period)


@njit(cache=True)
def _write(prediction, jacobian, x_pred, F):
    """Store a model's tuples into x_pred (5,) and F (5, 5)."""
    for i in range(5):
        x_pred[i] = prediction[i]
    for i in range(4):
        for j in range(5):
            F[i, j] = jacobian[5 * i + j]
    for j in range(4):
        F[4, j] = 0.0
    F[4, 4] = 1.0


@njit(cache=True)
def predict(discretization, x, u_sa, u_sb, params, sample_period, x_pred, jacobian):
    """:func:`model` on arrays.

    Parameters
    ----------
    discretization : int
        :data:`EULER` or :data:`ZOH`.
    x : ndarray, shape (5,)
        Estimate [i_sa, i_sb, psi_ra, psi_rb, omega_r] at t_k (A, Wb, rad/s).
    u_sa, u_sb : float
        Stator voltage applied over [t_k, t_k+1), V.
    params : ndarray
        Packed motor parameters.
    sample_period : float
        T, s.
    x_pred : ndarray, shape (5,)
        Output: predicted state at t_k+1.
    jacobian : ndarray, shape (5, 5)
        Output: F = d x_pred / d x.
    """
    prediction, rows = model(discretization, (x[0], x[1], x[2], x[3], x[4]), u_sa, u_sb,
                             filter_constants(params, sample_period), sample_period)
    _write(prediction, rows, x_pred, jacobian)


@njit(cache=True)
def euler_predict(x, u_sa, u_sb, params, sample_period, x_pred, jacobian):
    """:func:`euler_model` on arrays (the arguments of :func:`predict` after its first)."""
    predict(EULER, x, u_sa, u_sb, params, sample_period, x_pred, jacobian)


@njit(cache=True)
def zoh_predict(x, u_sa, u_sb, params, sample_period, x_pred, jacobian):
    """:func:`zoh_model` on arrays (the arguments of :func:`predict` after its first)."""
    predict(ZOH, x, u_sa, u_sb, params, sample_period, x_pred, jacobian)
