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
"""

from __future__ import annotations

import cmath
import math

from numba import njit

from imekf.motor.model import electrical_derivatives, model_coefficients
from imekf.motor.parameters import LM

EULER = 0
ZOH = 1
DISCRETIZATIONS = {"euler": EULER, "zoh": ZOH}
"""Discretization names accepted by the configuration, and their kernel codes."""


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
    T = sample_period
    i_sa, i_sb, psi_ra, psi_rb, w = x[0], x[1], x[2], x[3], x[4]
    d0, d1, d2, d3 = electrical_derivatives(i_sa, i_sb, psi_ra, psi_rb, w, u_sa, u_sb, params)
    x_pred[0] = i_sa + T * d0
    x_pred[1] = i_sb + T * d1
    x_pred[2] = psi_ra + T * d2
    x_pred[3] = psi_rb + T * d3
    x_pred[4] = w

    xi, eta, _, inv_tau_r = model_coefficients(params)
    lm = params[LM]
    A = jacobian
    A[0, 0] = 1.0 - xi * T
    A[0, 1] = 0.0
    A[0, 2] = eta * T * inv_tau_r
    A[0, 3] = eta * T * w
    A[0, 4] = eta * T * psi_rb
    A[1, 0] = 0.0
    A[1, 1] = 1.0 - xi * T
    A[1, 2] = -eta * T * w
    A[1, 3] = eta * T * inv_tau_r
    A[1, 4] = -eta * T * psi_ra
    A[2, 0] = lm * T * inv_tau_r
    A[2, 1] = 0.0
    A[2, 2] = 1.0 - T * inv_tau_r
    A[2, 3] = -T * w
    A[2, 4] = -T * psi_rb
    A[3, 0] = 0.0
    A[3, 1] = lm * T * inv_tau_r
    A[3, 2] = T * w
    A[3, 3] = 1.0 - T * inv_tau_r
    A[3, 4] = T * psi_ra
    A[4, 0] = 0.0
    A[4, 1] = 0.0
    A[4, 2] = 0.0
    A[4, 3] = 0.0
    A[4, 4] = 1.0


@njit(cache=True)
def _put_complex(A, row, col, c):
    """Write multiplication by the complex number c as a real 2 x 2 block."""
    A[row, col] = c.real
    A[row, col + 1] = -c.imag
    A[row + 1, col] = c.imag
    A[row + 1, col + 1] = c.real


@njit(cache=True)
def _complex_expm1(z):
    """exp(z) - 1 without cancellation for small |z|."""
    x = z.real
    y = z.imag
    half_sin = math.sin(0.5 * y)
    return complex(math.expm1(x) * math.cos(y) - 2.0 * half_sin * half_sin,
                   math.exp(x) * math.sin(y))


@njit(cache=True)
def zoh_predict(x, u_sa, u_sb, params, sample_period, x_pred, jacobian):
    """Exact zero-order-hold filter model (speed frozen over T) and its Jacobian.

    Same arguments as :func:`euler_predict`.
    """
    T = sample_period
    xi, eta, b, inv_tau_r = model_coefficients(params)
    lm = params[LM]
    w = x[4]
    i0 = complex(x[0], x[1])
    psi0 = complex(x[2], x[3])
    u = complex(u_sa, u_sb)

    # M = [[m11, m12], [m21, m22]] and its derivative d/d omega_r = [[0, dm12], [0, dm22]]
    m11 = complex(-xi, 0.0)
    m12 = complex(eta * inv_tau_r, -eta * w)
    m21 = complex(lm * inv_tau_r, 0.0)
    m22 = complex(-inv_tau_r, w)
    dm12 = complex(0.0, -eta)
    dm22 = complex(0.0, 1.0)

    s = 0.5 * (m11 + m22)
    h = 0.5 * (m11 - m22)  # N = M - sI = [[h, m12], [m21, -h]]
    q2 = h * h + m12 * m21
    q = cmath.sqrt(q2)
    ds = 0.5 * dm22
    dh = -0.5 * dm22
    dq2 = 2.0 * h * dh + dm12 * m21

    e = cmath.exp(s * T)
    qT = q * T
    if abs(qT) < 1e-4:  # series of cosh, sinh(qT)/q and its q-derivative / (2q)
        ch = 1.0 + 0.5 * qT * qT
        g = T * (1.0 + qT * qT / 6.0)
        dg_dq2 = T * T * T / 6.0
    else:
        ch = cmath.cosh(qT)
        sh = cmath.sinh(qT)
        g = sh / q
        dg_dq2 = (T * ch - g) / (2.0 * q2)
    dch_dq2 = 0.5 * T * g  # d cosh(qT) / d(q^2) = T sinh(qT) / (2q)

    # Phi = e (ch I + g N)
    p11 = e * (ch + g * h)
    p12 = e * g * m12
    p21 = e * g * m21
    p22 = e * (ch - g * h)

    # Gamma u = M^-1 (Phi - I) [b u, 0]; Phi_11 - 1 = (e ch - 1) + e g h with
    # e ch - 1 = (expm1((s + q) T) + expm1((s - q) T)) / 2, free of cancellation
    e_ch_minus_1 = 0.5 * (_complex_expm1((s + q) * T) + _complex_expm1((s - q) * T))
    det = m11 * m22 - m12 * m21
    w1 = (e_ch_minus_1 + e * g * h) * b * u
    w2 = p21 * b * u
    gu1 = (m22 * w1 - m12 * w2) / det
    gu2 = (-m21 * w1 + m11 * w2) / det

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
    dp11 = T * ds * p11 + e * (dch + dg * h + g * dh)
    dp12 = T * ds * p12 + e * (dg * m12 + g * dm12)
    dp21 = T * ds * p21 + e * (dg * m21)
    dp22 = T * ds * p22 + e * (dch - dg * h - g * dh)
    # d(Gamma u) / d omega = M^-1 (dPhi [b u, 0] - dM Gamma u)
    v1 = dp11 * b * u - dm12 * gu2
    v2 = dp21 * b * u - dm22 * gu2
    dgu1 = (m22 * v1 - m12 * v2) / det
    dgu2 = (-m21 * v1 + m11 * v2) / det
    di = dp11 * i0 + dp12 * psi0 + dgu1
    dpsi = dp21 * i0 + dp22 * psi0 + dgu2

    A = jacobian
    _put_complex(A, 0, 0, p11)
    _put_complex(A, 0, 2, p12)
    _put_complex(A, 2, 0, p21)
    _put_complex(A, 2, 2, p22)
    A[0, 4] = di.real
    A[1, 4] = di.imag
    A[2, 4] = dpsi.real
    A[3, 4] = dpsi.imag
    A[4, 0] = 0.0
    A[4, 1] = 0.0
    A[4, 2] = 0.0
    A[4, 3] = 0.0
    A[4, 4] = 1.0


@njit(cache=True)
def predict(discretization, x, u_sa, u_sb, params, sample_period, x_pred, jacobian):
    """Dispatch on the discretization code (:data:`EULER` or :data:`ZOH`)."""
    if discretization == ZOH:
        zoh_predict(x, u_sa, u_sb, params, sample_period, x_pred, jacobian)
    else:
        euler_predict(x, u_sa, u_sb, params, sample_period, x_pred, jacobian)
