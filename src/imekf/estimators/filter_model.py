"""The EKF's discrete filter models and their Jacobians (the one place they live).

State x = [i_sa, i_sb, psi_ra, psi_rb, omega_r] (A, A, Wb, Wb, electrical
rad/s), input u = [u_sa, u_sb] (V) held over the period T, and, as in the
paper, d omega_r / dt = 0 over a period. Two discretizations of the same
continuous model (:mod:`imekf.motor.model`):

``euler`` (the paper's)
    x~ = x + T dx/dt, from :func:`imekf.motor.model.electrical_derivatives`
    itself. Its Jacobian is the matrix of ``shared/reference/equations.md``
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
    This removes the Euler model's speed bias (equations.md, "Numerical notes").

Both write the prediction and the Jacobian A = d x~ / d x into caller arrays.

Entry points: :func:`euler_predict`, :func:`zoh_predict` and :func:`predict`
take the packed parameters; the ``*_with`` variants and
:func:`euler_predict_from` take the per-record constants of
:func:`filter_constants` instead, so that a compiled loop computes those once
(the kernel's loops use :func:`euler_predict_from` and :func:`zoh_predict_with`,
which call no compiled function that could report an error: see
docs/performance.md for why that matters).
"""

from __future__ import annotations

import math

from numba import njit

from imekf.motor.model import electrical_derivatives, model_coefficients
from imekf.motor.parameters import LM

EULER = 0
ZOH = 1
DISCRETIZATIONS = {"euler": EULER, "zoh": ZOH}
"""Discretization names accepted by the configuration, and their kernel codes."""


@njit(cache=True)
def filter_constants(params, sample_period):
    """Per-record constants of both filter models, from :func:`model_coefficients`.

    The models divide by motor parameters and take exponentials of constant
    arguments; a record computes these once and passes them to
    :func:`euler_predict_with`, :func:`zoh_predict_with` or :func:`predict_with`.

    Parameters
    ----------
    params : ndarray
        Packed motor parameters (:meth:`MotorParameters.pack`).
    sample_period : float
        T, s.

    Returns
    -------
    tuple of 7 float
        (xi in 1/s, eta in 1/H, b in 1/H, 1/tau_r in 1/s, Lm in H,
        exp(sigma), expm1(sigma)) with sigma = -(xi + 1/tau_r) T / 2, the real part
        of s T in the ZOH model (dimensionless).
    """
    xi, eta, b, inv_tau_r = model_coefficients(params)
    sigma = 0.5 * (-xi - inv_tau_r) * sample_period
    return xi, eta, b, inv_tau_r, params[LM], math.exp(sigma), math.expm1(sigma)


@njit(cache=True)
def euler_predict_from(x, derivatives, constants, sample_period, x_pred, jacobian):
    """Forward-Euler prediction and Jacobian from given time derivatives.

    Parameters
    ----------
    x : ndarray, shape (5,)
        Estimate [i_sa, i_sb, psi_ra, psi_rb, omega_r] at t_k (A, Wb, rad/s).
    derivatives : tuple of 4 float
        :func:`imekf.motor.model.electrical_derivatives` at ``x`` and the
        voltage over [t_k, t_k+1) (A/s, A/s, Wb/s, Wb/s).
    constants : tuple of float
        :func:`filter_constants` of the motor parameters and ``sample_period``.
    sample_period : float
        T, s.
    x_pred : ndarray, shape (5,)
        Output: predicted state at t_k+1.
    jacobian : ndarray, shape (5, 5)
        Output: A = d x_pred / d x.

    Notes
    -----
    Calls nothing, so that Numba keeps no reference counts of its arrays: the
    compiled loops call :func:`~imekf.motor.model.electrical_derivatives`
    themselves and pass the result here.
    """
    T = sample_period
    xi, eta, _, inv_tau_r, lm, _, _ = constants
    d0, d1, d2, d3 = derivatives
    i_sa, i_sb, psi_ra, psi_rb, w = x[0], x[1], x[2], x[3], x[4]
    x_pred[0] = i_sa + T * d0
    x_pred[1] = i_sb + T * d1
    x_pred[2] = psi_ra + T * d2
    x_pred[3] = psi_rb + T * d3
    x_pred[4] = w

    jacobian[0, 0] = 1.0 - xi * T
    jacobian[0, 1] = 0.0
    jacobian[0, 2] = eta * T * inv_tau_r
    jacobian[0, 3] = eta * T * w
    jacobian[0, 4] = eta * T * psi_rb
    jacobian[1, 0] = 0.0
    jacobian[1, 1] = 1.0 - xi * T
    jacobian[1, 2] = -eta * T * w
    jacobian[1, 3] = eta * T * inv_tau_r
    jacobian[1, 4] = -eta * T * psi_ra
    jacobian[2, 0] = lm * T * inv_tau_r
    jacobian[2, 1] = 0.0
    jacobian[2, 2] = 1.0 - T * inv_tau_r
    jacobian[2, 3] = -T * w
    jacobian[2, 4] = -T * psi_rb
    jacobian[3, 0] = 0.0
    jacobian[3, 1] = lm * T * inv_tau_r
    jacobian[3, 2] = T * w
    jacobian[3, 3] = 1.0 - T * inv_tau_r
    jacobian[3, 4] = T * psi_ra
    jacobian[4, 0] = 0.0
    jacobian[4, 1] = 0.0
    jacobian[4, 2] = 0.0
    jacobian[4, 3] = 0.0
    jacobian[4, 4] = 1.0


@njit(cache=True)
def euler_predict_with(x, u_sa, u_sb, params, constants, sample_period, x_pred, jacobian):
    """:func:`euler_predict` with the per-record constants given (:func:`filter_constants`).

    The prediction is one step of :func:`imekf.motor.model.electrical_derivatives`
    itself (so it reads ``params``); the Jacobian uses ``constants``.
    """
    derivatives = electrical_derivatives(x[0], x[1], x[2], x[3], x[4], u_sa, u_sb, params)
    euler_predict_from(x, derivatives, constants, sample_period, x_pred, jacobian)


@njit(cache=True)
def euler_predict(x, u_sa, u_sb, params, sample_period, x_pred, jacobian):
    """Forward-Euler filter model and its Jacobian (equations.md, "Filter model").

    Parameters
    ----------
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
        Output: A = d x_pred / d x.
    """
    euler_predict_with(x, u_sa, u_sb, params, filter_constants(params, sample_period),
                       sample_period, x_pred, jacobian)


@njit(cache=True)
def _put_complex(jacobian, row, col, c):
    """Write multiplication by the complex number c as a real 2 x 2 block."""
    jacobian[row, col] = c.real
    jacobian[row, col + 1] = -c.imag
    jacobian[row + 1, col] = c.imag
    jacobian[row + 1, col + 1] = c.real


@njit(cache=True)
def _scale(z, c):
    """z c for complex z and real c: two products (Numba multiplies a real by a
    complex as two complex numbers: four products and two sums, same result)."""
    return complex(z.real * c, z.imag * c)


@njit(cache=True)
def _times_j(z, c):
    """z (j c) for complex z and real c, the product with an imaginary number."""
    return complex(-(z.imag * c), z.real * c)


@njit(cache=True)
def zoh_predict_with(x, u_sa, u_sb, constants, sample_period, x_pred, jacobian):
    """:func:`zoh_predict` with the per-record constants given (:func:`filter_constants`).

    The expressions of the module docstring, evaluated for speed:

    - few elementary functions (each costs 5 to 30 ns): e^{sT} from the
      constant e^sigma and sin, cos of w T / 4; cosh(qT) - 1 = 2 sinh^2(qT/2)
      and sinh(qT) = 2 sinh(qT/2) cosh(qT/2) from expm1 of Re(qT)/2 and sin, cos
      of Im(qT)/2; e ch - 1 = (e^{sT} - 1) + e^{sT} (cosh(qT) - 1), every term
      free of cancellation;
    - divisions by det M and q as products with their reciprocals;
    - M_11 = -xi and M_21 = Lm / tau_r are real and dM/d omega_r is imaginary,
      so their products are :func:`_scale` and :func:`_times_j`, not complex
      products (the same numbers: the skipped terms are exact zeros);
    - no function that can fail is called (no ``cmath.sqrt``, no complex
      division), so that Numba keeps no reference counts of the arrays
      (docs/performance.md).

    Parameters
    ----------
    x : ndarray, shape (5,)
        Estimate [i_sa, i_sb, psi_ra, psi_rb, omega_r] at t_k (A, Wb, rad/s).
    u_sa, u_sb : float
        Stator voltage applied over [t_k, t_k+1), V.
    constants : tuple of float
        :func:`filter_constants` of the motor parameters and ``sample_period``.
    sample_period : float
        T, s.
    x_pred : ndarray, shape (5,)
        Output: predicted state at t_k+1.
    jacobian : ndarray, shape (5, 5)
        Output: A = d x_pred / d x.
    """
    T = sample_period
    xi, eta, b, inv_tau_r, lm, exp_sigma, expm1_sigma = constants
    w = x[4]
    i0 = complex(x[0], x[1])
    psi0 = complex(x[2], x[3])
    bu = complex(b * u_sa, b * u_sb)

    # M = [[m11, m12], [m21, m22]] (m11, m21 real) and its derivative
    # d/d omega_r = [[0, dm12], [0, dm22]] = [[0, -j eta], [0, j]]
    m11 = -xi
    m12 = complex(eta * inv_tau_r, -eta * w)
    m21 = lm * inv_tau_r
    m22 = complex(-inv_tau_r, w)

    # s = tr M / 2 (s T = sigma + j w T / 2), N = M - sI = [[h, m12], [m21, -h]], N^2 = q^2 I
    h = complex(0.5 * (m11 + inv_tau_r), -0.5 * w)
    q2 = h * h + _scale(m12, m21)
    # q = principal square root of q2 (|q2| is far from overflow for any motor)
    r = math.sqrt(q2.real * q2.real + q2.imag * q2.imag)
    t = math.sqrt(0.5 * (r + abs(q2.real)))
    t2 = 2.0 * t if t > 0.0 else 1.0  # q2 = 0 gives q = 0
    if q2.real >= 0.0:
        q = complex(t, q2.imag / t2)
    else:
        q = complex(abs(q2.imag) / t2, math.copysign(t, q2.imag))
    # ds = dm22 / 2 = j / 2, dh = -dm22 / 2 = -j / 2, dq2 = 2 h dh + dm12 m21
    dq2 = complex(h.imag, -h.real - eta * m21)

    # e = exp(sT) and e - 1, through the half angle w T / 4
    sin_quarter = math.sin(0.25 * w * T)
    cos_m1 = -2.0 * sin_quarter * sin_quarter  # cos(w T / 2) - 1
    sin_half = 2.0 * sin_quarter * math.cos(0.25 * w * T)  # sin(w T / 2)
    e = complex(exp_sigma * (1.0 + cos_m1), exp_sigma * sin_half)
    e_minus_1 = complex(expm1_sigma * (1.0 + cos_m1) + cos_m1, exp_sigma * sin_half)

    qT = _scale(q, T)
    if qT.real * qT.real + qT.imag * qT.imag < 1e-8:  # |qT| < 1e-4: series in qT
        ch_minus_1 = _scale(qT * qT, 0.5)
        g = _scale(1.0 + qT * qT / 6.0, T)  # sinh(qT) / q
        dg_dq2 = complex(T * T * T / 6.0, 0.0)
    else:
        half_re = 0.5 * qT.real
        half_im = 0.5 * qT.imag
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
    ch = 1.0 + ch_minus_1  # cosh(qT)
    dch_dq2 = _scale(g, 0.5 * T)  # d cosh(qT) / d(q^2) = T sinh(qT) / (2q)

    # Phi = e (ch I + g N)
    eg = e * g
    p11 = e * (ch + g * h)
    p12 = eg * m12
    p21 = _scale(eg, m21)
    p22 = e * (ch - g * h)

    # Gamma u = M^-1 (Phi - I) [b u, 0]; Phi_11 - 1 = (e ch - 1) + e g h with
    # e ch - 1 = (e - 1) + e (ch - 1), free of cancellation
    det = _scale(m22, m11) - _scale(m12, m21)  # (R_s / (sigma L_s)) (1/tau_r - j omega_r)
    inv_det = _scale(det.conjugate(), 1.0 / (det.real * det.real + det.imag * det.imag))
    w1 = (e_minus_1 + e * ch_minus_1 + eg * h) * bu
    w2 = p21 * bu
    gu1 = (m22 * w1 - m12 * w2) * inv_det
    gu2 = (_scale(w1, -m21) + _scale(w2, m11)) * inv_det

    i1 = p11 * i0 + p12 * psi0 + gu1
    psi1 = p21 * i0 + p22 * psi0 + gu2
    x_pred[0] = i1.real
    x_pred[1] = i1.imag
    x_pred[2] = psi1.real
    x_pred[3] = psi1.imag
    x_pred[4] = w

    # d Phi / d omega = T ds Phi + e (dch I + dg N + g dN), dN = [[dh, dm12], [0, -dh]]
    dch = dch_dq2 * dq2
    dg = dg_dq2 * dq2
    half_T = T * 0.5
    g_dh = _times_j(g, -0.5)
    dp11 = _times_j(p11, half_T) + e * (dch + dg * h + g_dh)
    dp12 = _times_j(p12, half_T) + e * (dg * m12 + _times_j(g, -eta))
    dp21 = _times_j(p21, half_T) + e * _scale(dg, m21)
    dp22 = _times_j(p22, half_T) + e * (dch - dg * h - g_dh)
    # d(Gamma u) / d omega = M^-1 (dPhi [b u, 0] - dM Gamma u)
    v1 = dp11 * bu - _times_j(gu2, -eta)
    v2 = dp21 * bu - _times_j(gu2, 1.0)
    dgu1 = (m22 * v1 - m12 * v2) * inv_det
    dgu2 = (_scale(v1, -m21) + _scale(v2, m11)) * inv_det
    di = dp11 * i0 + dp12 * psi0 + dgu1
    dpsi = dp21 * i0 + dp22 * psi0 + dgu2

    _put_complex(jacobian, 0, 0, p11)
    _put_complex(jacobian, 0, 2, p12)
    _put_complex(jacobian, 2, 0, p21)
    _put_complex(jacobian, 2, 2, p22)
    jacobian[0, 4] = di.real
    jacobian[1, 4] = di.imag
    jacobian[2, 4] = dpsi.real
    jacobian[3, 4] = dpsi.imag
    jacobian[4, 0] = 0.0
    jacobian[4, 1] = 0.0
    jacobian[4, 2] = 0.0
    jacobian[4, 3] = 0.0
    jacobian[4, 4] = 1.0


@njit(cache=True)
def zoh_predict(x, u_sa, u_sb, params, sample_period, x_pred, jacobian):
    """Exact zero-order-hold filter model (speed frozen over T) and its Jacobian.

    Same arguments as :func:`euler_predict`.
    """
    zoh_predict_with(x, u_sa, u_sb, filter_constants(params, sample_period), sample_period,
                     x_pred, jacobian)


@njit(cache=True)
def predict_with(discretization, x, u_sa, u_sb, params, constants, sample_period, x_pred,
                 jacobian):
    """:func:`predict` with the per-record constants given (:func:`filter_constants`)."""
    if discretization == ZOH:
        zoh_predict_with(x, u_sa, u_sb, constants, sample_period, x_pred, jacobian)
    else:
        euler_predict_with(x, u_sa, u_sb, params, constants, sample_period, x_pred, jacobian)


@njit(cache=True)
def predict(discretization, x, u_sa, u_sb, params, sample_period, x_pred, jacobian):
    """Dispatch on the discretization code (:data:`EULER` or :data:`ZOH`)."""
    predict_with(discretization, x, u_sa, u_sb, params, filter_constants(params, sample_period),
                 sample_period, x_pred, jacobian)
