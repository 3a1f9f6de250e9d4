"""The batch EKF in lanes: groups of :data:`LANES` filters side by side, for SIMD.

:func:`imekf.estimators.batch.run_ekf_batch` runs its filters here in groups of
:data:`LANES` (the rest through the per-filter loop of
:func:`~imekf.estimators.ekf_kernel.run_rows`). A group keeps its filters'
states in lane-major arrays, shape (rows, LANES), and every step is one loop
over the lanes whose body is the whole step of one filter written in scalars:
the loop has no call that can fail and no branch that cannot become a select,
so LLVM vectorizes it, running 4 or 8 filters per instruction.

The arithmetic is that of the kernel, term for term and in the same order
(:func:`~imekf.estimators.filter_model.euler_predict_from` after
:func:`~imekf.motor.model.electrical_derivatives`,
:func:`~imekf.estimators.filter_model.zoh_predict_with`,
:func:`~imekf.estimators.ekf_kernel.predict_covariance`,
:func:`~imekf.estimators.ekf_kernel.measurement_update` in Joseph form and
the LDL^T health check), with these differences, none of which changes a
finite result beyond the sign of a zero:

- Q and R are diagonal (they are in the batch), so their zero off-diagonal
  entries are not added;
- the covariance is kept as its lower triangle (the kernel mirrors every
  update, so it is exactly symmetric);
- both sides of every branch are computed and one is selected (the ZOH
  model's small-|qT| series, the square root's sign cases, the zero gain of a
  singular innovation covariance, the pivots of the LDL^T test);
- complex numbers are pairs of floats, with Numba's formulas for their
  products (CPython's, without its recovery of infinities from NaN: either
  way the step fails the health check).

The ZOH model's elementary functions (sin, cos, expm1) are evaluated in a
separate loop over the lanes before the step: without SVML (Intel's short
vector math library; the pip llvmlite is built without it) LLVM cannot
vectorize a loop that calls them, and this keeps the rest of the step vector.

Everything here is compiled with ``error_model="numpy"``: a division by zero
gives an infinity or a NaN instead of raising ZeroDivisionError, whose check
would be a branch out of the loop that stops LLVM from vectorizing it (only a
failing lane divides by zero, and the health check reports it). The lanes of
a group share one array, shape (_ROWS, LANES), so that LLVM can see that its
loads and stores do not overlap.

A lane that fails stores its state, status and step, is marked dead, and is
restarted from its initial state so that it keeps computing finite numbers
(ignored) until the group ends; the other lanes do not see it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from imekf.estimators.ekf_kernel import (
    INNOVATION_SINGULAR,
    N_STATES,
    NOT_FINITE,
    NOT_POSITIVE_DEFINITE,
    OK,
)
from imekf.estimators.filter_model import ZOH, filter_constants

LANES = 8
"""Filters per group (8 doubles fill an AVX-512 register, two AVX2 registers)."""

# rows of a group's array, shape (_ROWS, LANES): x, the lower triangle of P row by
# row, the filter constants (filter_constants), the diagonals of Q and R, the
# voltage and current of the step, the ZOH model's elementary functions, the status
_X = 0
_P = 5
_CONST = 20
_Q = 27
_R = 32
_U = 34
_Y = 36
_TRIG = 38
_CODE = 43
_ROWS = 44

# index of P[i, j] (j <= i) in the lower triangle
_TRI = ((0, 1, 3, 6, 10), (1, 2, 4, 7, 11), (3, 4, 5, 8, 12), (6, 7, 8, 9, 13),
        (10, 11, 12, 13, 14))


# --- complex numbers as (real, imaginary) pairs ----------------------------------------

@njit(cache=True, inline="always", error_model="numpy")
def _mul(a, b):
    """Complex product, Numba's (CPython's) formula."""
    return (a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0])


@njit(cache=True, inline="always", error_model="numpy")
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1])


@njit(cache=True, inline="always", error_model="numpy")
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1])


@njit(cache=True, inline="always", error_model="numpy")
def _scale(a, c):
    """a c for real c (filter_model._scale)."""
    return (a[0] * c, a[1] * c)


@njit(cache=True, inline="always", error_model="numpy")
def _times_j(a, c):
    """a (j c) for real c (filter_model._times_j)."""
    return (-(a[1] * c), a[0] * c)


@njit(cache=True, inline="always", error_model="numpy")
def _plus_real(c, a):
    """c + a for real c (Numba adds c + 0j)."""
    return (c + a[0], 0.0 + a[1])


@njit(cache=True, inline="always", error_model="numpy")
def _pick(condition, a, b):
    return (a[0] if condition else b[0], a[1] if condition else b[1])


# --- the filter models -----------------------------------------------------------------

@njit(cache=True, inline="always", error_model="numpy")
def _euler(x, u_sa, u_sb, c, T):
    """x~ and rows 0-3 of A for the Euler model (electrical_derivatives, euler_predict_from)."""
    xi, eta, b, inv_tau_r, lm = c[0], c[1], c[2], c[3], c[4]
    i_sa, i_sb, psi_ra, psi_rb, w = x
    d0 = -xi * i_sa + eta * inv_tau_r * psi_ra + eta * w * psi_rb + b * u_sa
    d1 = -xi * i_sb - eta * w * psi_ra + eta * inv_tau_r * psi_rb + b * u_sb
    d2 = lm * inv_tau_r * i_sa - inv_tau_r * psi_ra - w * psi_rb
    d3 = lm * inv_tau_r * i_sb + w * psi_ra - inv_tau_r * psi_rb
    x_pred = (i_sa + T * d0, i_sb + T * d1, psi_ra + T * d2, psi_rb + T * d3, w)
    a0 = (1.0 - xi * T, 0.0, eta * T * inv_tau_r, eta * T * w, eta * T * psi_rb)
    a1 = (0.0, 1.0 - xi * T, -eta * T * w, eta * T * inv_tau_r, -eta * T * psi_ra)
    a2 = (lm * T * inv_tau_r, 0.0, 1.0 - T * inv_tau_r, -T * w, -T * psi_rb)
    a3 = (0.0, lm * T * inv_tau_r, T * w, 1.0 - T * inv_tau_r, T * psi_ra)
    return x_pred, (a0, a1, a2, a3)


@njit(cache=True, inline="always", error_model="numpy")
def _zoh_root(w, c):
    """h = N_11 and q = sqrt(q2), q2 = h^2 + m12 m21, of zoh_predict_with."""
    xi, eta, inv_tau_r, lm = c[0], c[1], c[3], c[4]
    m11 = -xi
    m12 = (eta * inv_tau_r, -eta * w)
    m21 = lm * inv_tau_r
    h = (0.5 * (m11 + inv_tau_r), -0.5 * w)
    q2 = _add(_mul(h, h), _scale(m12, m21))
    r = math.sqrt(q2[0] * q2[0] + q2[1] * q2[1])
    t = math.sqrt(0.5 * (r + abs(q2[0])))
    t2 = 2.0 * t if t > 0.0 else 1.0
    q = _pick(q2[0] >= 0.0, (t, q2[1] / t2), (abs(q2[1]) / t2, math.copysign(t, q2[1])))
    return h, q


@njit(cache=True, inline="always", error_model="numpy")
def _zoh_arguments(w, c, T):
    """The arguments of the elementary functions of zoh_predict_with at speed w:
    w T / 4 (for sin and cos), Re(qT) / 2 (expm1) and Im(qT) / 2 (sin and cos)."""
    _, q = _zoh_root(w, c)
    qT = _scale(q, T)
    return 0.25 * w * T, 0.5 * qT[0], 0.5 * qT[1]


@njit(cache=True, inline="always", error_model="numpy")
def _zoh(x, u_sa, u_sb, c, T, functions):
    """x~ and rows 0-3 of A for the ZOH model (zoh_predict_with, same expressions)."""
    xi, eta, b, inv_tau_r, lm, exp_sigma, expm1_sigma = c
    sin_quarter, cos_quarter, em, sin_im, cos_im = functions
    w = x[4]
    i0 = (x[0], x[1])
    psi0 = (x[2], x[3])
    bu = (b * u_sa, b * u_sb)
    m11 = -xi
    m12 = (eta * inv_tau_r, -eta * w)
    m21 = lm * inv_tau_r
    m22 = (-inv_tau_r, w)
    h, q = _zoh_root(w, c)
    dq2 = (h[1], -h[0] - eta * m21)

    cos_m1 = -2.0 * sin_quarter * sin_quarter
    sin_half = 2.0 * sin_quarter * cos_quarter
    e = (exp_sigma * (1.0 + cos_m1), exp_sigma * sin_half)
    e_minus_1 = (expm1_sigma * (1.0 + cos_m1) + cos_m1, exp_sigma * sin_half)

    qT = _scale(q, T)
    series = qT[0] * qT[0] + qT[1] * qT[1] < 1e-8
    # |qT| < 1e-4: series in qT (qT qT / 6 is Numba's complex division by 6 + 0j)
    qT2 = _mul(qT, qT)
    s_ch_minus_1 = _scale(qT2, 0.5)
    s_g = _scale(_plus_real(1.0, (qT2[0] / 6.0, qT2[1] / 6.0)), T)
    s_dg_dq2 = (T * T * T / 6.0, 0.0)
    # otherwise sinh and cosh of qT / 2 from the elementary functions
    inv_exp = 1.0 / (em + 1.0)
    sinh_re = 0.5 * em * (em + 2.0) * inv_exp
    cosh_re = sinh_re + inv_exp
    sinh_half = (sinh_re * cos_im, cosh_re * sin_im)
    cosh_half = (cosh_re * cos_im, sinh_re * sin_im)
    f_ch_minus_1 = _scale(_mul(sinh_half, sinh_half), 2.0)
    inv_q = _scale((q[0], -q[1]), 1.0 / (q[0] * q[0] + q[1] * q[1]))
    f_g = _mul(_scale(_mul(sinh_half, cosh_half), 2.0), inv_q)
    f_dg_dq2 = _mul(_sub(_scale(_plus_real(1.0, f_ch_minus_1), T), f_g),
                    _scale(_mul(inv_q, inv_q), 0.5))
    ch_minus_1 = _pick(series, s_ch_minus_1, f_ch_minus_1)
    g = _pick(series, s_g, f_g)
    dg_dq2 = _pick(series, s_dg_dq2, f_dg_dq2)
    ch = _plus_real(1.0, ch_minus_1)
    dch_dq2 = _scale(g, 0.5 * T)

    eg = _mul(e, g)
    gh = _mul(g, h)
    p11 = _mul(e, _add(ch, gh))
    p12 = _mul(eg, m12)
    p21 = _scale(eg, m21)
    p22 = _mul(e, _sub(ch, gh))

    det = _sub(_scale(m22, m11), _scale(m12, m21))
    inv_det = _scale((det[0], -det[1]), 1.0 / (det[0] * det[0] + det[1] * det[1]))
    w1 = _mul(_add(_add(e_minus_1, _mul(e, ch_minus_1)), _mul(eg, h)), bu)
    w2 = _mul(p21, bu)
    gu1 = _mul(_sub(_mul(m22, w1), _mul(m12, w2)), inv_det)
    gu2 = _mul(_add(_scale(w1, -m21), _scale(w2, m11)), inv_det)
    i1 = _add(_add(_mul(p11, i0), _mul(p12, psi0)), gu1)
    psi1 = _add(_add(_mul(p21, i0), _mul(p22, psi0)), gu2)

    dch = _mul(dch_dq2, dq2)
    dg = _mul(dg_dq2, dq2)
    half_T = T * 0.5
    g_dh = _times_j(g, -0.5)
    dgh = _mul(dg, h)
    dp11 = _add(_times_j(p11, half_T), _mul(e, _add(_add(dch, dgh), g_dh)))
    dp12 = _add(_times_j(p12, half_T), _mul(e, _add(_mul(dg, m12), _times_j(g, -eta))))
    dp21 = _add(_times_j(p21, half_T), _mul(e, _scale(dg, m21)))
    dp22 = _add(_times_j(p22, half_T), _mul(e, _sub(_sub(dch, dgh), g_dh)))
    v1 = _sub(_mul(dp11, bu), _times_j(gu2, -eta))
    v2 = _sub(_mul(dp21, bu), _times_j(gu2, 1.0))
    dgu1 = _mul(_sub(_mul(m22, v1), _mul(m12, v2)), inv_det)
    dgu2 = _mul(_add(_scale(v1, -m21), _scale(v2, m11)), inv_det)
    di = _add(_add(_mul(dp11, i0), _mul(dp12, psi0)), dgu1)
    dpsi = _add(_add(_mul(dp21, i0), _mul(dp22, psi0)), dgu2)

    x_pred = (i1[0], i1[1], psi1[0], psi1[1], w)
    a0 = (p11[0], -p11[1], p12[0], -p12[1], di[0])
    a1 = (p11[1], p11[0], p12[1], p12[0], di[1])
    a2 = (p21[0], -p21[1], p22[0], -p22[1], dpsi[0])
    a3 = (p21[1], p21[0], p22[1], p22[0], dpsi[1])
    return x_pred, (a0, a1, a2, a3)


# --- covariance prediction, measurement update, health check ---------------------------

@njit(cache=True, inline="always", error_model="numpy")
def _row(p, i):
    """Row i of the symmetric P given by its lower triangle p."""
    return (p[_TRI[i][0]], p[_TRI[i][1]], p[_TRI[i][2]], p[_TRI[i][3]], p[_TRI[i][4]])


@njit(cache=True, inline="always", error_model="numpy")
def _dot(a, b):
    """Sum of a_k b_k in the kernel's order."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4]


@njit(cache=True, inline="always", error_model="numpy")
def _acc(q, a, b):
    """q + sum of a_k b_k in the kernel's order (a diagonal entry of Q first)."""
    return q + a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4]


@njit(cache=True, inline="always", error_model="numpy")
def _column(m, j):
    """Column j of the 5 x 5 matrix m given as rows."""
    return (m[0][j], m[1][j], m[2][j], m[3][j], m[4][j])


@njit(cache=True, inline="always", error_model="numpy")
def _predict_covariance(p, a, q):
    """Lower triangle of A P A^T + Q (predict_covariance: row 4 of A is [0 0 0 0 1])."""
    rows = (_row(p, 0), _row(p, 1), _row(p, 2), _row(p, 3), _row(p, 4))
    ap0 = (_dot(a[0], _column(rows, 0)), _dot(a[0], _column(rows, 1)),
           _dot(a[0], _column(rows, 2)), _dot(a[0], _column(rows, 3)),
           _dot(a[0], _column(rows, 4)))
    ap1 = (_dot(a[1], _column(rows, 0)), _dot(a[1], _column(rows, 1)),
           _dot(a[1], _column(rows, 2)), _dot(a[1], _column(rows, 3)),
           _dot(a[1], _column(rows, 4)))
    ap2 = (_dot(a[2], _column(rows, 0)), _dot(a[2], _column(rows, 1)),
           _dot(a[2], _column(rows, 2)), _dot(a[2], _column(rows, 3)),
           _dot(a[2], _column(rows, 4)))
    ap3 = (_dot(a[3], _column(rows, 0)), _dot(a[3], _column(rows, 1)),
           _dot(a[3], _column(rows, 2)), _dot(a[3], _column(rows, 3)),
           _dot(a[3], _column(rows, 4)))
    ap4 = rows[4]
    return (_acc(q[0], ap0, a[0]),
            _dot(ap1, a[0]), _acc(q[1], ap1, a[1]),
            _dot(ap2, a[0]), _dot(ap2, a[1]), _acc(q[2], ap2, a[2]),
            _dot(ap3, a[0]), _dot(ap3, a[1]), _dot(ap3, a[2]), _acc(q[3], ap3, a[3]),
            _dot(ap4, a[0]), _dot(ap4, a[1]), _dot(ap4, a[2]), _dot(ap4, a[3]),
            q[4] + ap4[4])


@njit(cache=True, inline="always", error_model="numpy")
def _update(x, p, y_a, y_b, r):
    """measurement_update with R = diag(r): (x, lower triangle of P, S positive definite?).

    With S not positive definite the gain is zero, which leaves x as it is and P
    as it is (P is exactly symmetric), as in the kernel.
    """
    s00 = p[0] + r[0]
    s01 = p[1]
    s10 = p[1]
    s11 = p[2] + r[1]
    det = s00 * s11 - s01 * s10
    ok = (det > 0.0) & (s00 > 0.0)
    inv00 = s11 / det if ok else 0.0
    inv01 = -s01 / det if ok else 0.0
    inv10 = -s10 / det if ok else 0.0
    inv11 = s00 / det if ok else 0.0
    # K (rows k_i = (K_i0, K_i1)) and the columns c_i = (c0_i, c1_i) of I - K C that differ from I
    p0 = _row(p, 0)
    p1 = _row(p, 1)
    k0 = (p0[0] * inv00 + p1[0] * inv10, p0[0] * inv01 + p1[0] * inv11)
    k1 = (p0[1] * inv00 + p1[1] * inv10, p0[1] * inv01 + p1[1] * inv11)
    k2 = (p0[2] * inv00 + p1[2] * inv10, p0[2] * inv01 + p1[2] * inv11)
    k3 = (p0[3] * inv00 + p1[3] * inv10, p0[3] * inv01 + p1[3] * inv11)
    k4 = (p0[4] * inv00 + p1[4] * inv10, p0[4] * inv01 + p1[4] * inv11)
    c0 = (1.0 - k0[0], 0.0 - k0[1])
    c1 = (0.0 - k1[0], 1.0 - k1[1])
    c2 = (0.0 - k2[0], 0.0 - k2[1])
    c3 = (0.0 - k3[0], 0.0 - k3[1])
    c4 = (0.0 - k4[0], 0.0 - k4[1])
    e_a = y_a - x[0]
    e_b = y_b - x[1]
    x_new = (x[0] + (k0[0] * e_a + k0[1] * e_b) if ok else x[0],
             x[1] + (k1[0] * e_a + k1[1] * e_b) if ok else x[1],
             x[2] + (k2[0] * e_a + k2[1] * e_b) if ok else x[2],
             x[3] + (k3[0] * e_a + k3[1] * e_b) if ok else x[3],
             x[4] + (k4[0] * e_a + k4[1] * e_b) if ok else x[4])
    # M = (I - K C) P: columns 0 and 1 of every row, and the entries j <= i
    m0 = (c0[0] * p0[0] + c0[1] * p1[0], c0[0] * p0[1] + c0[1] * p1[1])
    m1 = (c1[0] * p0[0] + c1[1] * p1[0], c1[0] * p0[1] + c1[1] * p1[1])
    m2 = (c2[0] * p0[0] + c2[1] * p1[0] + p[3], c2[0] * p0[1] + c2[1] * p1[1] + p[4],
          c2[0] * p0[2] + c2[1] * p1[2] + p[5])
    m3 = (c3[0] * p0[0] + c3[1] * p1[0] + p[6], c3[0] * p0[1] + c3[1] * p1[1] + p[7],
          c3[0] * p0[2] + c3[1] * p1[2] + p[8], c3[0] * p0[3] + c3[1] * p1[3] + p[9])
    m4 = (c4[0] * p0[0] + c4[1] * p1[0] + p[10], c4[0] * p0[1] + c4[1] * p1[1] + p[11],
          c4[0] * p0[2] + c4[1] * p1[2] + p[12], c4[0] * p0[3] + c4[1] * p1[3] + p[13],
          c4[0] * p0[4] + c4[1] * p1[4] + p[14])
    # P = M (I - K C)^T + K R K^T, lower triangle
    kr0 = (k0[0] * r[0], k0[1] * r[1])
    kr1 = (k1[0] * r[0], k1[1] * r[1])
    kr2 = (k2[0] * r[0], k2[1] * r[1])
    kr3 = (k3[0] * r[0], k3[1] * r[1])
    kr4 = (k4[0] * r[0], k4[1] * r[1])
    p_new = (
        _joseph(kr0, m0, k0, c0),
        _joseph(kr1, m1, k0, c0), _joseph(kr1, m1, k1, c1),
        _joseph(kr2, m2, k0, c0), _joseph(kr2, m2, k1, c1), _joseph(kr2, m2, k2, c2) + m2[2],
        _joseph(kr3, m3, k0, c0), _joseph(kr3, m3, k1, c1), _joseph(kr3, m3, k2, c2) + m3[2],
        _joseph(kr3, m3, k3, c3) + m3[3],
        _joseph(kr4, m4, k0, c0), _joseph(kr4, m4, k1, c1), _joseph(kr4, m4, k2, c2) + m4[2],
        _joseph(kr4, m4, k3, c3) + m4[3], _joseph(kr4, m4, k4, c4) + m4[4],
    )
    return x_new, p_new, ok


@njit(cache=True, inline="always", error_model="numpy")
def _joseph(kr_i, m_i, k_j, c_j):
    """(K R K^T)_ij + M_i0 c0_j + M_i1 c1_j, the kernel's first four terms of P_ij."""
    return kr_i[0] * k_j[0] + kr_i[1] * k_j[1] + m_i[0] * c_j[0] + m_i[1] * c_j[1]


@njit(cache=True, inline="always", error_model="numpy")
def _pivots_positive(p):
    """ekf_kernel._positive_pivots without early returns: every pivot finite and > 0?"""
    (a00,
     a10, a11,
     a20, a21, a22,
     a30, a31, a32, a33,
     a40, a41, a42, a43, a44) = p
    ok = (a00 > 0.0) & (a00 < math.inf)
    r = 1.0 / a00 if ok else 0.0  # (no division by zero in plain Python)
    l1 = a10 * r
    l2 = a20 * r
    l3 = a30 * r
    l4 = a40 * r
    a11 -= l1 * a10
    a21 -= l2 * a10
    a31 -= l3 * a10
    a41 -= l4 * a10
    a22 -= l2 * a20
    a32 -= l3 * a20
    a42 -= l4 * a20
    a33 -= l3 * a30
    a43 -= l4 * a30
    a44 -= l4 * a40
    ok &= (a11 > 0.0) & (a11 < math.inf)
    r = 1.0 / a11 if ok else 0.0
    l2 = a21 * r
    l3 = a31 * r
    l4 = a41 * r
    a22 -= l2 * a21
    a32 -= l3 * a21
    a42 -= l4 * a21
    a33 -= l3 * a31
    a43 -= l4 * a31
    a44 -= l4 * a41
    ok &= (a22 > 0.0) & (a22 < math.inf)
    r = 1.0 / a22 if ok else 0.0
    l3 = a32 * r
    l4 = a42 * r
    a33 -= l3 * a32
    a43 -= l4 * a32
    a44 -= l4 * a42
    ok &= (a33 > 0.0) & (a33 < math.inf)
    a44 -= a43 * (a43 / (a33 if ok else 1.0))
    ok &= (a44 > 0.0) & (a44 < math.inf)
    return ok


@njit(cache=True, inline="always", error_model="numpy")
def _status(x, p, innovation_ok):
    """The kernel's status after an update: INNOVATION_SINGULAR, NOT_FINITE (some entry of
    x or P), NOT_POSITIVE_DEFINITE or OK."""
    zero = x[0] * 0.0 + x[1] * 0.0 + x[2] * 0.0 + x[3] * 0.0 + x[4] * 0.0
    zero += p[0] * 0.0 + p[1] * 0.0 + p[2] * 0.0 + p[3] * 0.0 + p[4] * 0.0
    zero += p[5] * 0.0 + p[6] * 0.0 + p[7] * 0.0 + p[8] * 0.0 + p[9] * 0.0
    zero += p[10] * 0.0 + p[11] * 0.0 + p[12] * 0.0 + p[13] * 0.0 + p[14] * 0.0
    positive = _pivots_positive(p)
    code = OK if positive else NOT_POSITIVE_DEFINITE
    code = code if zero == 0.0 else NOT_FINITE
    return code if innovation_ok else INNOVATION_SINGULAR


# --- one group of lanes, all groups --------------------------------------------------

@njit(cache=True, inline="always", error_model="numpy")
def _load(state, l):
    """x and the lower triangle of P of lane l."""
    x = (state[0, l], state[1, l], state[2, l], state[3, l], state[4, l])
    p = (state[5, l], state[6, l], state[7, l], state[8, l], state[9, l], state[10, l],
         state[11, l], state[12, l], state[13, l], state[14, l], state[15, l], state[16, l],
         state[17, l], state[18, l], state[19, l])
    return x, p


@njit(cache=True, inline="always", error_model="numpy")
def _store(state, l, x, p):
    for i in range(N_STATES):
        state[_X + i, l] = x[i]
    for i in range(15):
        state[_P + i, l] = p[i]


@njit(cache=True, inline="always", error_model="numpy")
def _constants(lane, l):
    c = (lane[20, l], lane[21, l], lane[22, l], lane[23, l], lane[24, l], lane[25, l],
         lane[26, l])
    q = (lane[27, l], lane[28, l], lane[29, l], lane[30, l], lane[31, l])
    r = (lane[32, l], lane[33, l])
    return c, q, r


@njit(cache=True, error_model="numpy")
def _run_group(first, params, q_diag, r_diag, x0, p0_diag, voltage, current, sample_period,
               discretization, states, covariances, status, index, speed):
    """Filters first .. first + LANES - 1 over their records, lane by lane in each step."""
    T = sample_period
    n = current.shape[1]
    keep_speed = speed.shape[0] > 0
    zoh = discretization == ZOH
    lane = np.zeros((_ROWS, LANES))  # one array: LLVM sees that the rows do not overlap
    alive = np.ones(LANES, dtype=np.bool_)
    record = np.empty(LANES, dtype=np.int64)
    for l in range(LANES):
        f = first + l
        record[l] = f % current.shape[0]  # a single record is shared
        constants = filter_constants(params[f], T)
        for i in range(7):
            lane[_CONST + i, l] = constants[i]
        for i in range(N_STATES):
            lane[_Q + i, l] = q_diag[f, i]
        lane[_R, l] = r_diag[f, 0]
        lane[_R + 1, l] = r_diag[f, 1]
    _restart(lane, 0, LANES, first, x0, p0_diag)
    n_alive = LANES
    for k in range(n):
        for l in range(LANES):
            if k > 0:
                lane[_U, l] = voltage[record[l], k - 1, 0]
                lane[_U + 1, l] = voltage[record[l], k - 1, 1]
            lane[_Y, l] = current[record[l], k, 0]
            lane[_Y + 1, l] = current[record[l], k, 1]
        if k == 0:  # the given x, P corrected with current 0
            for l in range(LANES):
                x, p = _load(lane, l)
                c, q, r = _constants(lane, l)
                x, p, ok = _update(x, p, lane[_Y, l], lane[_Y + 1, l], r)
                lane[_CODE, l] = _status(x, p, ok)
                _store(lane, l, x, p)
        elif zoh:
            for l in range(LANES):  # vector: the arguments of the elementary functions
                c = (lane[20, l], lane[21, l], lane[22, l], lane[23, l], lane[24, l],
                     lane[25, l], lane[26, l])
                lane[38, l], lane[40, l], lane[41, l] = _zoh_arguments(lane[4, l], c, T)
            for l in range(LANES):  # scalar: sin, cos, expm1 (vector only with SVML)
                quarter = lane[38, l]
                half_im = lane[41, l]
                lane[38, l] = math.sin(quarter)
                lane[39, l] = math.cos(quarter)
                lane[40, l] = math.expm1(lane[40, l])
                lane[41, l] = math.sin(half_im)
                lane[42, l] = math.cos(half_im)
            for l in range(LANES):  # vector (the same as the Euler loop but for the model)
                x = (lane[0, l], lane[1, l], lane[2, l], lane[3, l], lane[4, l])
                p = (lane[5, l], lane[6, l], lane[7, l], lane[8, l], lane[9, l],
                     lane[10, l], lane[11, l], lane[12, l], lane[13, l], lane[14, l],
                     lane[15, l], lane[16, l], lane[17, l], lane[18, l], lane[19, l])
                c = (lane[20, l], lane[21, l], lane[22, l], lane[23, l], lane[24, l],
                     lane[25, l], lane[26, l])
                q = (lane[27, l], lane[28, l], lane[29, l], lane[30, l], lane[31, l])
                r = (lane[32, l], lane[33, l])
                functions = (lane[38, l], lane[39, l], lane[40, l], lane[41, l],
                             lane[42, l])
                x, a = _zoh(x, lane[34, l], lane[35, l], c, T, functions)
                p = _predict_covariance(p, a, q)
                x, p, ok = _update(x, p, lane[36, l], lane[37, l], r)
                lane[_CODE, l] = _status(x, p, ok)
                lane[0, l], lane[1, l], lane[2, l], lane[3, l], lane[4, l] = x
                (lane[5, l], lane[6, l], lane[7, l], lane[8, l], lane[9, l],
                 lane[10, l], lane[11, l], lane[12, l], lane[13, l], lane[14, l],
                 lane[15, l], lane[16, l], lane[17, l], lane[18, l], lane[19, l]) = p
        else:
            for l in range(LANES):  # vector
                x = (lane[0, l], lane[1, l], lane[2, l], lane[3, l], lane[4, l])
                p = (lane[5, l], lane[6, l], lane[7, l], lane[8, l], lane[9, l],
                     lane[10, l], lane[11, l], lane[12, l], lane[13, l], lane[14, l],
                     lane[15, l], lane[16, l], lane[17, l], lane[18, l], lane[19, l])
                c = (lane[20, l], lane[21, l], lane[22, l], lane[23, l], lane[24, l],
                     lane[25, l], lane[26, l])
                q = (lane[27, l], lane[28, l], lane[29, l], lane[30, l], lane[31, l])
                r = (lane[32, l], lane[33, l])
                x, a = _euler(x, lane[34, l], lane[35, l], c, T)
                p = _predict_covariance(p, a, q)
                x, p, ok = _update(x, p, lane[36, l], lane[37, l], r)
                lane[_CODE, l] = _status(x, p, ok)
                lane[0, l], lane[1, l], lane[2, l], lane[3, l], lane[4, l] = x
                (lane[5, l], lane[6, l], lane[7, l], lane[8, l], lane[9, l],
                 lane[10, l], lane[11, l], lane[12, l], lane[13, l], lane[14, l],
                 lane[15, l], lane[16, l], lane[17, l], lane[18, l], lane[19, l]) = p
        failed = 0
        for l in range(LANES):
            if alive[l] and lane[_CODE, l] != OK:
                failed += 1
        if failed > 0:
            for l in range(LANES):
                if alive[l] and lane[_CODE, l] != OK:
                    _finish(lane, l, first + l, int(lane[_CODE, l]), k, states, covariances, status,
                            index)
                    alive[l] = False
                    n_alive -= 1
                    _restart(lane, l, l + 1, first, x0, p0_diag)  # finite numbers, ignored
        if keep_speed:
            for l in range(LANES):
                speed[first + l, k] = lane[4, l] if alive[l] else np.nan
        if n_alive == 0:
            if keep_speed:
                for l in range(LANES):
                    for j in range(k + 1, n):
                        speed[first + l, j] = np.nan
            break
    for l in range(LANES):
        if alive[l]:
            _finish(lane, l, first + l, OK, -1, states, covariances, status, index)


@njit(cache=True, error_model="numpy")
def _restart(state, start, stop, first, x0, p0_diag):
    """Lanes start .. stop - 1 from their filters' initial state and covariance."""
    for l in range(start, stop):
        for i in range(N_STATES):
            state[_X + i, l] = x0[first + l, i]
        for i in range(15):
            state[_P + i, l] = 0.0
        for i in range(N_STATES):
            state[_P + _TRI[i][i], l] = p0_diag[first + l, i]


@njit(cache=True, error_model="numpy")
def _finish(state, l, f, code, k, states, covariances, status, index):
    """Filter f's result from lane l."""
    status[f] = code
    index[f] = k
    for i in range(N_STATES):
        states[f, i] = state[_X + i, l]
        for j in range(N_STATES):
            covariances[f, i, j] = state[_P + _TRI[i][j], l]


@njit(parallel=True, cache=True, error_model="numpy")
def run_lanes(n_groups, params, q_diag, r_diag, x0, p0_diag, voltage, current, sample_period,
              discretization, states, covariances, status, index, speed):
    """Filters 0 .. n_groups * LANES - 1 of the batch, a group of LANES per task.

    Same arguments as ``batch._run_batch`` (the outputs are written for these
    filters only).
    """
    for g in prange(n_groups):
        _run_group(g * LANES, params, q_diag, r_diag, x0, p0_diag, voltage, current,
                   sample_period, discretization, states, covariances, status, index, speed)
