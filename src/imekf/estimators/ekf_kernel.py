"""Compiled EKF recursion for rotor speed and rotor flux (the paper's filter).

One step, from the posterior at t_k to the posterior at t_k+1
(docs/model.md, "The EKF recursion"):

    x~ = f(x^, u_k)                       (filter model, :mod:`.filter_model`)
    P~ = F P F^T + Q                      (F = df/dx at x^)
    S  = H P~ H^T + R,  K = P~ H^T S^-1   (H = [I2 0]: z = stator current)
    x^ = x~ + K (z_k+1 - H x~)
    P  = (I - K H) P~ (I - K H)^T + K R K^T   (Joseph form)

The specification is :mod:`imekf.estimators.reference`: the same filter in
plain NumPy with the literature's names (x, P, F, H, Q, R, K, S, y), its model
and Jacobian derived again from the continuous equations. This kernel is
tested against it (``tests/estimators/test_reference.py``: every output of
:func:`run_rows` over a record, both models, to 1e-12 of its range); read it
first, then this file for how the same numbers are computed fast.

The step returns a status code instead of raising, so it can sit inside a
compiled closed loop; the codes and :func:`~.status.status_message` are in
:mod:`imekf.estimators.status`.

How it is kept fast (docs/performance.md has the measurements and the why):

- the state is a tuple of 5 floats and the covariance the tuple of the 15
  entries of its lower triangle (row by row: P00, P10, P11, P20, ...); the
  filter models return tuples too. Inside a compiled loop these are values in
  registers, not arrays: no loads and stores between the pieces of a step, no
  aliasing for the compiler to fear and no reference counting;
- the structure is used, not general products: row 4 of F is [0 0 0 0 1], so
  row 4 of F P is row 4 of P; H = [I2 0], so S and K read two columns of P~ and
  I - K H differs from I in two columns, which the Joseph products use; P is
  symmetric by construction (one triangle is computed);
- with R diagonal (every configuration's R = r I) the two currents update the
  estimate one after the other, each a scalar Joseph-form update
  (:func:`sequential_correction`): no 2 x 2 inverse;
- the positive-definiteness check needs one division (a Schur complement and
  Sylvester's criterion, :func:`covariance_is_positive_definite`), the
  finiteness check one sum of the entries;
- the model's per-record constants (:func:`~.filter_model.filter_constants`)
  are computed once per call of :func:`run_rows`, not per step;
- no fastmath: products and sums are not fused, so that the record loop
  (:func:`run_rows`), the step (:func:`ekf_step`, the closed loop's and the filter
  object's), the plain-Python kernel and the exported C (:mod:`imekf.export`) give
  the same numbers bit for bit, whatever was compiled first (fusing would save about
  10 % of the record loop's time).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from imekf.estimators.filter_model import (
    ZOH,
    filter_constants,
    model,
    zoh_coefficients_call,
    zoh_from_coefficients,
    zoh_reuse_anchor,
)
from imekf.estimators.linalg import cholesky_lower
from imekf.estimators.status import (  # noqa: F401  (re-exported: the kernel's codes)
    INNOVATION_SINGULAR,
    NOT_FINITE,
    NOT_POSITIVE_DEFINITE,
    OK,
    status_message,
)
from imekf.motor.parameters import N_PACKED
from imekf.precompiled import njit

N_STATES = 5

_LOG_2PI = math.log(2.0 * math.pi)
"""log(2 pi): log det(2 pi S) = 2 log(2 pi) + log det S for the 2 x 2 S."""

@njit(cache=True)
def lower_triangle(P):
    """The 15 entries of the lower triangle of a 5 x 5 matrix, row by row."""
    return (P[0, 0],
            P[1, 0], P[1, 1],
            P[2, 0], P[2, 1], P[2, 2],
            P[3, 0], P[3, 1], P[3, 2], P[3, 3],
            P[4, 0], P[4, 1], P[4, 2], P[4, 3], P[4, 4])


@njit(cache=True)
def store_symmetric(p, P):
    """Write the symmetric matrix with lower triangle ``p`` (15-tuple) into P (5, 5)."""
    n = 0
    for i in range(N_STATES):
        for j in range(i + 1):
            P[i, j] = p[n]
            P[j, i] = p[n]
            n += 1


@njit(cache=True, inline="always")
def _rows(p):
    """The five rows of the symmetric matrix whose lower triangle is ``p``."""
    (p00,
     p10, p11,
     p20, p21, p22,
     p30, p31, p32, p33,
     p40, p41, p42, p43, p44) = p
    return ((p00, p10, p20, p30, p40), (p10, p11, p21, p31, p41), (p20, p21, p22, p32, p42),
            (p30, p31, p32, p33, p43), (p40, p41, p42, p43, p44))


@njit(cache=True, inline="always")
def _dot(a, b):
    """a . b for two 5-tuples, summed from the first term."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4]


@njit(cache=True, inline="always")
def covariance_prediction(p, jacobian, q):
    """Lower triangle of F P F^T + Q.

    Parameters
    ----------
    p : tuple of 15 float
        Lower triangle of the posterior covariance at t_k, row by row
        (A^2, Wb^2, (rad/s)^2 and their products).
    jacobian : tuple of 20 float
        Rows 0-3 of F = d f / d x at the posterior (:mod:`.filter_model`);
        row 4 is [0 0 0 0 1].
    q : tuple of 15 float
        Lower triangle of the process noise covariance per step, units of P.

    Returns
    -------
    tuple of 15 float
        Lower triangle of the prior covariance at t_k+1.
    """
    a0, a1, a2, a3 = jacobian[0:5], jacobian[5:10], jacobian[10:15], jacobian[15:20]
    r0, r1, r2, r3, r4 = _rows(p)
    # W = F P (row 4 of W is row 4 of P); column j of P is row j
    w0 = (_dot(a0, r0), _dot(a0, r1), _dot(a0, r2), _dot(a0, r3), _dot(a0, r4))
    w1 = (_dot(a1, r0), _dot(a1, r1), _dot(a1, r2), _dot(a1, r3), _dot(a1, r4))
    w2 = (_dot(a2, r0), _dot(a2, r1), _dot(a2, r2), _dot(a2, r3), _dot(a2, r4))
    w3 = (_dot(a3, r0), _dot(a3, r1), _dot(a3, r2), _dot(a3, r3), _dot(a3, r4))
    # W F^T + Q: entry (i, j) is row i of W . row j of F; (4, 4) is P44 + Q44
    return (q[0] + _dot(w0, a0),
            q[1] + _dot(w1, a0), q[2] + _dot(w1, a1),
            q[3] + _dot(w2, a0), q[4] + _dot(w2, a1), q[5] + _dot(w2, a2),
            q[6] + _dot(w3, a0), q[7] + _dot(w3, a1), q[8] + _dot(w3, a2), q[9] + _dot(w3, a3),
            q[10] + _dot(r4, a0), q[11] + _dot(r4, a1), q[12] + _dot(r4, a2),
            q[13] + _dot(r4, a3), q[14] + p[14])


@njit(cache=True, inline="always")
def _combination(c, r0, r1):
    """c[0] r0 + c[1] r1 for two 5-tuples r0, r1."""
    return (c[0] * r0[0] + c[1] * r1[0], c[0] * r0[1] + c[1] * r1[1],
            c[0] * r0[2] + c[1] * r1[2], c[0] * r0[3] + c[1] * r1[3],
            c[0] * r0[4] + c[1] * r1[4])


@njit(cache=True, inline="always")
def _plus(a, b):
    """a + b for two 5-tuples."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4])


@njit(cache=True, inline="always")
def _joseph_entry(kr_i, m_i, k_j, l_j):
    """(K R K^T + M (I - K H)^T)[i, j] without the M[i, j] term of j >= 2."""
    return kr_i[0] * k_j[0] + kr_i[1] * k_j[1] + m_i[0] * l_j[0] + m_i[1] * l_j[1]


@njit(cache=True, inline="always")
def correction(x, p, z_sa, z_sb, r):
    """Correct (x, P) with a stator-current measurement.

    Parameters
    ----------
    x : tuple of 5 float
        Prior state (A, Wb, rad/s).
    p : tuple of 15 float
        Lower triangle of the prior covariance.
    z_sa, z_sb : float
        Measured stator current alpha, beta, A.
    r : tuple of 3 float
        Lower triangle of the measurement noise covariance (R00, R10, R11), A^2.

    Returns
    -------
    x : tuple of 5 float
        Posterior state.
    p : tuple of 15 float
        Lower triangle of the posterior covariance (Joseph form).
    innovation : tuple of 2 float
        the residual y = z - H x (before the update), A.
    ok : bool
        False if S = H P H^T + R is not positive definite: then the update ran
        with K = 0, which leaves a finite x and P exactly as they were.
    """
    rows = _rows(p)
    r0, r1, r2, r3, r4 = rows
    s00 = p[0] + r[0]
    s10 = p[1] + r[1]
    s11 = p[2] + r[2]
    det = s00 * s11 - s10 * s10
    ok = (det > 0.0) & (s00 > 0.0)
    inv_det = 1.0 / det if ok else 0.0  # zero gain if S is not positive definite
    i00 = s11 * inv_det
    i10 = -s10 * inv_det
    i11 = s00 * inv_det
    # K = P H^T S^-1: row i is (P_i0, P_i1) S^-1
    k0 = (r0[0] * i00 + r0[1] * i10, r0[0] * i10 + r0[1] * i11)
    k1 = (r1[0] * i00 + r1[1] * i10, r1[0] * i10 + r1[1] * i11)
    k2 = (r2[0] * i00 + r2[1] * i10, r2[0] * i10 + r2[1] * i11)
    k3 = (r3[0] * i00 + r3[1] * i10, r3[0] * i10 + r3[1] * i11)
    k4 = (r4[0] * i00 + r4[1] * i10, r4[0] * i10 + r4[1] * i11)
    e_a = z_sa - x[0]
    e_b = z_sb - x[1]
    x = (x[0] + (k0[0] * e_a + k0[1] * e_b), x[1] + (k1[0] * e_a + k1[1] * e_b),
         x[2] + (k2[0] * e_a + k2[1] * e_b), x[3] + (k3[0] * e_a + k3[1] * e_b),
         x[4] + (k4[0] * e_a + k4[1] * e_b))
    # I - K H differs from I in columns 0 and 1; row j of it, columns 0-1: l_j
    l0 = (1.0 - k0[0], -k0[1])
    l1 = (-k1[0], 1.0 - k1[1])
    l2 = (-k2[0], -k2[1])
    l3 = (-k3[0], -k3[1])
    l4 = (-k4[0], -k4[1])
    # M = (I - K H) P, row by row: row i of P (for i >= 2) plus l_i of rows 0 and 1
    m0 = _combination(l0, r0, r1)
    m1 = _combination(l1, r0, r1)
    m2 = _plus(_combination(l2, r0, r1), r2)
    m3 = _plus(_combination(l3, r0, r1), r3)
    m4 = _plus(_combination(l4, r0, r1), r4)
    # K R (R symmetric)
    kr0 = (k0[0] * r[0] + k0[1] * r[1], k0[0] * r[1] + k0[1] * r[2])
    kr1 = (k1[0] * r[0] + k1[1] * r[1], k1[0] * r[1] + k1[1] * r[2])
    kr2 = (k2[0] * r[0] + k2[1] * r[1], k2[0] * r[1] + k2[1] * r[2])
    kr3 = (k3[0] * r[0] + k3[1] * r[1], k3[0] * r[1] + k3[1] * r[2])
    kr4 = (k4[0] * r[0] + k4[1] * r[1], k4[0] * r[1] + k4[1] * r[2])
    # P = M (I - K H)^T + K R K^T, lower triangle; columns j >= 2 of (I - K H)^T
    # are the unit vectors, which add M[i, j]
    p = (_joseph_entry(kr0, m0, k0, l0),
         _joseph_entry(kr1, m1, k0, l0), _joseph_entry(kr1, m1, k1, l1),
         _joseph_entry(kr2, m2, k0, l0), _joseph_entry(kr2, m2, k1, l1),
         _joseph_entry(kr2, m2, k2, l2) + m2[2],
         _joseph_entry(kr3, m3, k0, l0), _joseph_entry(kr3, m3, k1, l1),
         _joseph_entry(kr3, m3, k2, l2) + m3[2], _joseph_entry(kr3, m3, k3, l3) + m3[3],
         _joseph_entry(kr4, m4, k0, l0), _joseph_entry(kr4, m4, k1, l1),
         _joseph_entry(kr4, m4, k2, l2) + m4[2], _joseph_entry(kr4, m4, k3, l3) + m4[3],
         _joseph_entry(kr4, m4, k4, l4) + m4[4])
    return x, p, (e_a, e_b), ok


@njit(cache=True, inline="always")
def _scalar_update(x, p, e, m, inv_s, r):
    """Joseph-form update with one scalar measurement of state m (0 or 1).

    With c = P e_m (column m of P), k = c / s and s = P_mm + r (``inv_s`` = 1/s,
    or 0 for no update): the lower triangle of
    (I - k e_m^T) P (I - k e_m^T)^T + r k k^T, formed as written (M = (I - k e_m^T) P,
    then M - (M e_m) k^T + r k k^T), not simplified to P - k c^T.
    """
    r0, r1, r2, r3, r4 = _rows(p)
    c = (r0[m], r1[m], r2[m], r3[m], r4[m])
    k = (c[0] * inv_s, c[1] * inv_s, c[2] * inv_s, c[3] * inv_s, c[4] * inv_s)
    x = (x[0] + k[0] * e, x[1] + k[1] * e, x[2] + k[2] * e, x[3] + k[3] * e,
         x[4] + k[4] * e)
    c_m = c[m]
    d = (c[0] - k[0] * c_m, c[1] - k[1] * c_m, c[2] - k[2] * c_m, c[3] - k[3] * c_m,
         c[4] - k[4] * c_m)  # M e_m
    rk = (r * k[0], r * k[1], r * k[2], r * k[3], r * k[4])
    p = ((r0[0] - k[0] * c[0]) - d[0] * k[0] + rk[0] * k[0],
         (r1[0] - k[1] * c[0]) - d[1] * k[0] + rk[1] * k[0],
         (r1[1] - k[1] * c[1]) - d[1] * k[1] + rk[1] * k[1],
         (r2[0] - k[2] * c[0]) - d[2] * k[0] + rk[2] * k[0],
         (r2[1] - k[2] * c[1]) - d[2] * k[1] + rk[2] * k[1],
         (r2[2] - k[2] * c[2]) - d[2] * k[2] + rk[2] * k[2],
         (r3[0] - k[3] * c[0]) - d[3] * k[0] + rk[3] * k[0],
         (r3[1] - k[3] * c[1]) - d[3] * k[1] + rk[3] * k[1],
         (r3[2] - k[3] * c[2]) - d[3] * k[2] + rk[3] * k[2],
         (r3[3] - k[3] * c[3]) - d[3] * k[3] + rk[3] * k[3],
         (r4[0] - k[4] * c[0]) - d[4] * k[0] + rk[4] * k[0],
         (r4[1] - k[4] * c[1]) - d[4] * k[1] + rk[4] * k[1],
         (r4[2] - k[4] * c[2]) - d[4] * k[2] + rk[4] * k[2],
         (r4[3] - k[4] * c[3]) - d[4] * k[3] + rk[4] * k[3],
         (r4[4] - k[4] * c[4]) - d[4] * k[4] + rk[4] * k[4])
    return x, p


@njit(cache=True, inline="always")
def sequential_correction(x, p, z_sa, z_sb, r):
    """:func:`correction` for a diagonal R (r[1] == 0): the two currents one after
    the other, each a scalar Joseph-form update (:func:`_scalar_update`).

    With R diagonal the two measurement noises are independent, and updating with
    i_sa and then with i_sb is the same filter as the update with both at once
    (the same x and P in exact arithmetic; here equal to rounding, about 1e-15 of
    their range, tested): 2 scalar divisions and about 140 operations instead of
    the 2 x 2 inverse and about 165. The second update's innovation variance is
    s11 - s10^2 / s00, the second pivot of S; ``ok`` is that of :func:`correction`
    (S positive definite), and without it neither update runs. Arguments and
    results as :func:`correction` (the innovation is the residual y = z - H x before both).
    """
    s00 = p[0] + r[0]
    s10 = p[1] + r[1]
    s11 = p[2] + r[2]
    det = s00 * s11 - s10 * s10
    ok = (det > 0.0) & (s00 > 0.0)
    inv_s0 = 1.0 / s00 if ok else 0.0  # zero gain if S is not positive definite
    inv_s1 = s00 / det if ok else 0.0  # 1 / (s11 - s10^2 / s00)
    e_a = z_sa - x[0]
    e_b = z_sb - x[1]
    x, p = _scalar_update(x, p, e_a, 0, inv_s0, r[0])
    x, p = _scalar_update(x, p, z_sb - x[1], 1, inv_s1, r[2])
    return x, p, (e_a, e_b), ok


@njit(cache=True, inline="always")
def update(x, p, z_sa, z_sb, r):
    """The measurement update of the record loop and the step: :func:`sequential_correction`
    if R is diagonal (every :class:`~imekf.estimators.ekf.EkfConfig`: R = r I), else
    :func:`correction`. Arguments and results as :func:`correction`."""
    if r[1] == 0.0:
        return sequential_correction(x, p, z_sa, z_sb, r)
    return correction(x, p, z_sa, z_sb, r)


@njit(cache=True, inline="always")
def _sum(values):
    """The sum of the entries of a tuple, first to last."""
    total = 0.0
    for v in values:
        total += v
    return total


@njit(cache=True, inline="always")
def _sum_is_finite(values, start=0.0):
    """Are all entries of a tuple (and ``start``) finite, from their sum? (A sum with
    an infinity or a NaN in it is not finite; finite entries give a finite sum unless
    it overflows, beyond 1.7e308: far beyond any state or covariance in SI units, and
    then reported as not finite.) n additions, one product, one comparison: about a
    third of the work of testing each entry (the sum of v * 0 over the entries)."""
    return (start + _sum(values)) * 0.0 == 0.0


@njit(cache=True, inline="always")
def _positive_definite_if_finite(p):
    """:func:`covariance_is_positive_definite` for a ``p`` known to be finite (an
    infinite entry may pass this test)."""
    (p00,
     p10, p11,
     p20, p21, p22,
     p30, p31, p32, p33,
     p40, p41, p42, p43, p44) = p
    det_a = p00 * p11 - p10 * p10
    inv_det_a = 1.0 / det_a if det_a > 0.0 else 0.0
    # rows of B adj(A), adj(A) = [[p11, -p10], [-p10, p00]]
    t2 = (p20 * p11 - p21 * p10, p21 * p00 - p20 * p10)
    t3 = (p30 * p11 - p31 * p10, p31 * p00 - p30 * p10)
    t4 = (p40 * p11 - p41 * p10, p41 * p00 - p40 * p10)
    s22 = p22 - (t2[0] * p20 + t2[1] * p21) * inv_det_a
    s32 = p32 - (t3[0] * p20 + t3[1] * p21) * inv_det_a
    s33 = p33 - (t3[0] * p30 + t3[1] * p31) * inv_det_a
    s42 = p42 - (t4[0] * p20 + t4[1] * p21) * inv_det_a
    s43 = p43 - (t4[0] * p30 + t4[1] * p31) * inv_det_a
    s44 = p44 - (t4[0] * p40 + t4[1] * p41) * inv_det_a
    minor2 = s22 * s33 - s32 * s32
    minor3 = (minor2 * s44 - s43 * (s22 * s43 - s32 * s42)
              + s42 * (s32 * s43 - s33 * s42))
    # & rather than and: no branch, so that loops over filters vectorize (batch_lanes)
    return ((p00 > 0.0) & (det_a > 0.0) & (s22 > 0.0) & (minor2 > 0.0) & (minor3 > 0.0))


@njit(cache=True, inline="always")
def covariance_is_positive_definite(p):
    """Is the symmetric 5 x 5 matrix with lower triangle ``p`` finite and positive definite?

    With P = [[A, B^T], [B, D]] (A the 2 x 2 current block), P > 0 exactly when
    A > 0 and its Schur complement D - B A^-1 B^T > 0 (3 x 3); A > 0 when
    A00 > 0 and det A > 0, and the complement by Sylvester's criterion: its
    leading minors of orders 1, 2 and 3 positive. One division, by det A;
    the minors scale as the third power of the entries, which stays far from
    overflow and underflow for any covariance in SI units.
    """
    return _sum_is_finite(p) & _positive_definite_if_finite(p)


@njit(cache=True, inline="always")
def step_status(x, p, ok):
    """Status of a corrected step, without a branch.

    Parameters
    ----------
    x : tuple of 5 float
        Posterior state.
    p : tuple of 15 float
        Lower triangle of the posterior covariance.
    ok : bool
        The ``ok`` of :func:`correction`.

    Returns
    -------
    int
        :data:`INNOVATION_SINGULAR` if not ``ok``, else :data:`NOT_FINITE` if an
        entry of x or P is not finite, else :data:`NOT_POSITIVE_DEFINITE` or
        :data:`OK`.
    """
    code = OK if _positive_definite_if_finite(p) else NOT_POSITIVE_DEFINITE
    code = code if _sum_is_finite(p, _sum(x)) else NOT_FINITE
    return code if ok else INNOVATION_SINGULAR


@njit(cache=True, error_model="numpy")
def is_positive_definite(P):
    """Is the symmetric matrix P positive definite? (Reads its lower triangle.)

    Parameters
    ----------
    P : ndarray, shape (n, n), n <= 5
        Symmetric matrix. The filter's 5 x 5 covariance is tested by
        :func:`covariance_is_positive_definite`, other sizes by a Cholesky
        factorisation.

    Returns
    -------
    bool
    """
    if P.shape[0] == N_STATES:
        return covariance_is_positive_definite(lower_triangle(P))
    return cholesky_lower(P, P.shape[0], P.copy())


@njit(cache=True)
def check_health(x, P):
    """:data:`OK`, :data:`NOT_FINITE` or :data:`NOT_POSITIVE_DEFINITE`.

    Parameters
    ----------
    x : ndarray, shape (5,)
        State estimate (A, Wb, rad/s).
    P : ndarray, shape (5, 5)
        Its covariance; every entry is checked for finiteness, the lower
        triangle for positive definiteness (:func:`is_positive_definite`).

    Returns
    -------
    int
    """
    finite = True
    for i in range(N_STATES):
        finite = finite and math.isfinite(x[i])
        for j in range(N_STATES):
            finite = finite and math.isfinite(P[i, j])
    if not finite:
        return NOT_FINITE
    if not is_positive_definite(P):
        return NOT_POSITIVE_DEFINITE
    return OK


@njit(cache=True, inline="always")
def _prediction(x, p, u_sa, u_sb, q, constants, sample_period, discretization):
    """Model step and covariance prediction: (x~, lower triangle of P~)."""
    x, jacobian = model(discretization, x, u_sa, u_sb, constants, sample_period)
    return x, covariance_prediction(p, jacobian, q)


@njit(cache=True, error_model="numpy")
def measurement_update(x, P, z_sa, z_sb, R, innovation):
    """Correct (x, P) in place with a stator-current measurement (:func:`update`).

    Parameters
    ----------
    x : ndarray, shape (5,)
        Prior state, replaced by the posterior.
    P : ndarray, shape (5, 5)
        Prior covariance (its lower triangle is read), replaced by the
        posterior (Joseph form, symmetric).
    z_sa, z_sb : float
        Measured stator current alpha, beta, A.
    R : ndarray, shape (2, 2)
        Measurement noise covariance, A^2 (its lower triangle is read).
    innovation : ndarray, shape (2,)
        Output: the residual y = z - H x (before the update), A.

    Returns
    -------
    int
        :data:`OK`, or :data:`INNOVATION_SINGULAR` if S = H P H^T + R is not
        positive definite: then x, P and ``innovation`` are left as they were.
    """
    state = (x[0], x[1], x[2], x[3], x[4])
    state, p, e, ok = update(state, lower_triangle(P), z_sa, z_sb, (R[0, 0], R[1, 0], R[1, 1]))
    if not ok:
        return INNOVATION_SINGULAR
    for i in range(N_STATES):
        x[i] = state[i]
    store_symmetric(p, P)
    innovation[0] = e[0]
    innovation[1] = e[1]
    return OK


@njit(cache=True, error_model="numpy")
def ekf_step(x, P, u_sa, u_sb, z_sa, z_sb, Q, R, constants, sample_period, discretization,
             innovation):
    """One EKF step in place: predict over [t_k, t_k+1) with u_k, correct with y_k+1.

    Parameters
    ----------
    x : ndarray, shape (5,)
        Posterior at t_k [i_sa, i_sb, psi_ra, psi_rb, omega_r]; becomes the one at t_k+1.
    P : ndarray, shape (5, 5)
        Its covariance (symmetric; the lower triangle is read); updated.
    u_sa, u_sb : float
        Voltage applied over [t_k, t_k+1), V.
    z_sa, z_sb : float
        Stator current sampled at t_k+1, A.
    Q : ndarray, shape (5, 5)
        Process noise covariance per step (A^2, Wb^2, (rad/s)^2), symmetric.
    R : ndarray, shape (2, 2)
        Measurement noise covariance, A^2, symmetric.
    constants : tuple of float
        :func:`~.filter_model.filter_constants` of the packed motor parameters
        (the filter's model of the motor) and ``sample_period``.
    sample_period : float
        T, s.
    discretization : int
        Filter model code (:data:`~.filter_model.EULER` or :data:`~.filter_model.ZOH`).
    innovation : ndarray, shape (2,)
        Output: measured minus predicted current, A.

    Returns
    -------
    int
        :data:`OK` or the code of the failure found. x and P hold the failing
        values (a singular innovation covariance leaves the prediction).
    """
    state, p = _prediction((x[0], x[1], x[2], x[3], x[4]), lower_triangle(P), u_sa, u_sb,
                           lower_triangle(Q), constants, sample_period,
                           discretization)
    state, p, e, ok = update(state, p, z_sa, z_sb, (R[0, 0], R[1, 0], R[1, 1]))
    for i in range(N_STATES):
        x[i] = state[i]
    store_symmetric(p, P)
    if ok:
        innovation[0] = e[0]
        innovation[1] = e[1]
    return step_status(state, p, ok)


@njit(cache=True, error_model="numpy")
def run_rows(x, P, stator_voltage, stator_current, Q, R, constants, sample_period,
             discretization, start, stop, states, covariance_diagonal, innovations, speed,
             nis=None, log_likelihood=None, zoh_reuse_tolerance=None):
    """The filter over rows [start, stop) of a record: the loop of every compiled runner.

    Parameters
    ----------
    x, P : ndarray, shapes (5,) and (5, 5)
        Estimate and covariance (symmetric) before row ``start``; updated in
        place (on a failure, to the failing values).
    stator_voltage, stator_current : ndarray, shape (N, 2)
        The record (V, A), as in :func:`run_sequence`.
    Q, R : ndarray, shapes (5, 5) and (2, 2)
        Process and measurement noise covariances (symmetric).
    constants : tuple of float
        :func:`~.filter_model.filter_constants` of the packed motor parameters
        and ``sample_period``.
    sample_period : float
        T, s.
    discretization : int
        Filter model code.
    start, stop : int
        Rows to run.
    states, covariance_diagonal : ndarray, shape (N, 5) or (0, 5)
        Outputs per row: posterior and diagonal of P; not written if they have no rows.
    innovations : ndarray, shape (N, 2) or (0, 2)
        Output per row, A; not written if it has no rows.
    speed : ndarray, shape (N,) or (0,)
        Output per row: the speed estimate, electrical rad/s; not written if empty.
    nis, log_likelihood : ndarray, shape (N,) or (0,), optional
        Innovation diagnostics per row, written only if ``nis`` has rows (then
        both must): the normalised innovation squared e^T S^-1 e and the
        log-likelihood log N(e; 0, S) = -(e^T S^-1 e + log det(2 pi S)) / 2,
        with e the innovation and S = H P~ H^T + R its covariance at that
        row (filterpy's ``mahalanobis**2`` and ``log_likelihood``;
        :mod:`imekf.estimators.reference` states them).
    zoh_reuse_tolerance : float or None, optional
        Electrical rad/s (``EkfConfig.zoh_reuse_tolerance``). A float h > 0 with the
        ZOH model: its coefficients reused across speeds
        (:func:`~.filter_model.reused_zoh_model`, an approximation). 0 or the Euler
        model: the filter model itself at every step (a branch at run time; the same
        numbers, bit for bit, as the call without the argument: tested). None
        (default, the batch's call): the exact step, the option's branches removed
        when Numba compiles the call.

    Returns
    -------
    (int, int)
        As :func:`run_sequence`.
    """
    nis = np.empty(0) if nis is None else nis
    log_likelihood = np.empty(0) if log_likelihood is None else log_likelihood
    write_states = states.shape[0] > 0
    write_innovations = innovations.shape[0] > 0
    write_speed = speed.shape[0] > 0
    write_nis = nis.shape[0] > 0
    q = lower_triangle(Q)
    r = (R[0, 0], R[1, 0], R[1, 1])
    state = (x[0], x[1], x[2], x[3], x[4])
    p = lower_triangle(P)
    status = OK
    failed_at = -1
    if zoh_reuse_tolerance is not None:  # (this branch and the next are compiled only for
        # a float tolerance: Numba prunes them when the argument is None)
        reuse = discretization == ZOH and zoh_reuse_tolerance > 0.0
        # the coefficients of the present grid point and of the one before, so that a
        # speed that hovers about the middle between two grid points finds both computed
        # (NaN: none yet; the first step computes them)
        anchor = math.nan
        other_anchor = math.nan
        zero = complex(0.0, 0.0)
        coefficients = (zero, zero, zero, zero, zero, zero, zero, zero, zero, zero, zero, zero)
        other = coefficients
    for k in range(start, stop):
        if k > 0:
            if zoh_reuse_tolerance is not None and reuse:
                # reused_zoh_model, its coefficients kept while the grid point stays
                now = zoh_reuse_anchor(state[4], zoh_reuse_tolerance)
                if now != anchor:  # (a NaN speed computes NaN coefficients: not finite)
                    if now == other_anchor:
                        anchor, other_anchor = other_anchor, anchor
                        coefficients, other = other, coefficients
                    else:
                        other_anchor = anchor
                        other = coefficients
                        anchor = now
                        coefficients = zoh_coefficients_call(anchor, constants, sample_period)
                state, jacobian = zoh_from_coefficients(
                    state, stator_voltage[k - 1, 0], stator_voltage[k - 1, 1], constants[2],
                    coefficients, state[4] - anchor)
                p = covariance_prediction(p, jacobian, q)
            else:
                state, p = _prediction(state, p, stator_voltage[k - 1, 0],
                                       stator_voltage[k - 1, 1], q, constants, sample_period,
                                       discretization)
        # k = 0: the given x, P corrected with current 0
        prior = p
        state, p, e, ok = update(state, p, stator_current[k, 0], stator_current[k, 1], r)
        status = step_status(state, p, ok)
        if status != OK:
            failed_at = k
            break
        if write_nis:
            # S = H P~ H^T + R of this row (positive definite: the step was OK)
            s00 = prior[0] + r[0]
            s10 = prior[1] + r[1]
            s11 = prior[2] + r[2]
            det = s00 * s11 - s10 * s10
            squared = (s11 * e[0] * e[0] - 2.0 * s10 * e[0] * e[1] + s00 * e[1] * e[1]) / det
            nis[k] = squared
            log_likelihood[k] = -0.5 * (squared + math.log(det)) - _LOG_2PI
        if write_states:
            states[k, 0] = state[0]
            states[k, 1] = state[1]
            states[k, 2] = state[2]
            states[k, 3] = state[3]
            states[k, 4] = state[4]
            covariance_diagonal[k, 0] = p[0]
            covariance_diagonal[k, 1] = p[2]
            covariance_diagonal[k, 2] = p[5]
            covariance_diagonal[k, 3] = p[9]
            covariance_diagonal[k, 4] = p[14]
        if write_innovations:
            innovations[k, 0] = e[0]
            innovations[k, 1] = e[1]
        if write_speed:
            speed[k] = state[4]
    for i in range(N_STATES):
        x[i] = state[i]
    store_symmetric(p, P)
    return status, failed_at


@njit(cache=True)
def run_sequence(x, P, stator_voltage, stator_current, Q, R, params, sample_period,
                 discretization, start, stop, states, covariance_diagonal, innovations,
                 zoh_reuse_tolerance, nis=None, log_likelihood=None):
    """Run the filter over rows [start, stop) of a record, x and P updated in place.

    Row k of the record holds the current sampled at t_k and the voltage
    applied over [t_k, t_k+1). Output row k is the posterior at t_k: for k > 0,
    predicted from row k-1 with voltage k-1 and corrected with current k; for
    k = 0 (when ``start`` is 0) the given x, P corrected with current 0. Calls
    with consecutive ranges continue exactly where the previous one stopped
    (with a reuse tolerance too: which coefficients a step uses depends on the
    speed alone, :func:`reused_zoh_model`).

    ``zoh_reuse_tolerance`` (float, electrical rad/s;
    ``EkfConfig.zoh_reuse_tolerance``): 0 runs the exact step (bit for bit the
    filter before the option), h > 0 with the ZOH model reuses its coefficients
    within h of the speed (:func:`run_rows`; one compiled loop for both).
    ``nis`` and ``log_likelihood`` (optional, shape (N,)) receive the
    innovation diagnostics of :func:`run_rows`.

    Returns
    -------
    (int, int)
        (status, index): :data:`OK` and -1 on success, else the failure code and
        the row where it happened (rows from it on are left unwritten).
    """
    return run_rows(x, P, stator_voltage, stator_current, Q, R,
                    filter_constants(params, sample_period), sample_period, discretization,
                    start, stop, states, covariance_diagonal, innovations, np.empty(0), nis,
                    log_likelihood, zoh_reuse_tolerance)


RUN_SEQUENCE_SIGNATURE = (
    "UniTuple(i8, 2)(f8[::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], "
    "f8[::1], f8, i8, i8, i8, f8[:, ::1], f8[:, ::1], f8[:, ::1], f8, f8[::1], f8[::1])")
"""The argument types of :func:`run_sequence` compiled ahead of time
(:mod:`imekf.precompiled`): every array float64 and C-contiguous, ``nis`` and
``log_likelihood`` given."""


# --- The same recursion for n states and m direct measurements (the EKF variants) ---
#
# The paper's filter above is written out for its structure (5 states, H = [I2 0]). The
# variants of :mod:`.variants` carry a sixth and seventh state and, for ``ekf-rr``, a
# third measurement; they run the general form below, which is the same prediction and
# the same Joseph-form update on arrays of any size, allocating nothing (every buffer is
# a named array of the caller's KalmanWork). The tests hold the two forms equal on the
# paper's filter (tests/estimators/test_registry.py:
# test_the_general_recursion_equals_the_paper_kernel).


class KalmanWork(NamedTuple):
    """The work arrays of the general recursion for n states, m measurements and a state
    vector of ``length`` entries (:func:`kalman_views` of one array, :func:`kalman_work`):
    each step writes them, none is read before it is written.

    Attributes
    ----------
    jacobian : ndarray, shape (n, n)
        F, the model's Jacobian at the posterior (written by the estimator's model).
    predicted : ndarray, shape (length,)
        The model's prediction of the state.
    parameters : ndarray, shape (N_PACKED,)
        The packed motor parameters with estimated ones put in (the variants' models).
    measurement : ndarray, shape (m,)
        z, the measurements of the step.
    product : ndarray, shape (n, n)
        F P in :func:`covariance_predict`.
    innovation_covariance : ndarray, shape (m, m)
        S = H P H^T + R.
    innovation_factor : ndarray, shape (m, m)
        Lower Cholesky factor of S.
    innovation_inverse : ndarray, shape (m, m)
        S^-1.
    solution : ndarray, shape (m,)
        A column of S^-1 being solved for.
    gain : ndarray, shape (n, m)
        K = P H^T S^-1.
    i_minus_kh : ndarray, shape (n, n)
        I - K H.
    i_minus_kh_p : ndarray, shape (n, n)
        (I - K H) P.
    covariance_factor : ndarray, shape (n, n)
        Lower Cholesky factor of the posterior P (its health check).
    """

    jacobian: np.ndarray
    predicted: np.ndarray
    parameters: np.ndarray
    measurement: np.ndarray
    product: np.ndarray
    innovation_covariance: np.ndarray
    innovation_factor: np.ndarray
    innovation_inverse: np.ndarray
    solution: np.ndarray
    gain: np.ndarray
    i_minus_kh: np.ndarray
    i_minus_kh_p: np.ndarray
    covariance_factor: np.ndarray


def kalman_work_size(n: int, m: int, length: int) -> int:
    """Floats of the one array that holds a :class:`KalmanWork` (:func:`kalman_views`)."""
    return 5 * n * n + length + N_PACKED + 2 * m + 3 * m * m + n * m


@njit(cache=True)
def kalman_views(arena, n, m, length):
    """The :class:`KalmanWork` of ``n`` states, ``m`` measurements and a state of
    ``length`` entries as views of one float array of :func:`kalman_work_size` entries
    (the arrays named, one array passed around: a workspace of few arrays is cheap to
    hand to a compiled step each period)."""
    nn, mm = n * n, m * m
    a1 = nn
    a2 = a1 + length
    a3 = a2 + N_PACKED
    a4 = a3 + m
    a5 = a4 + nn
    a6 = a5 + mm
    a7 = a6 + mm
    a8 = a7 + mm
    a9 = a8 + m
    a10 = a9 + n * m
    a11 = a10 + nn
    a12 = a11 + nn
    a13 = a12 + nn
    return KalmanWork(arena[:a1].reshape((n, n)), arena[a1:a2], arena[a2:a3], arena[a3:a4],
                      arena[a4:a5].reshape((n, n)), arena[a5:a6].reshape((m, m)),
                      arena[a6:a7].reshape((m, m)), arena[a7:a8].reshape((m, m)),
                      arena[a8:a9], arena[a9:a10].reshape((n, m)),
                      arena[a10:a11].reshape((n, n)), arena[a11:a12].reshape((n, n)),
                      arena[a12:a13].reshape((n, n)))


def kalman_work(n: int, m: int, length: int | None = None) -> KalmanWork:
    """Zeroed :class:`KalmanWork` for ``n`` states, ``m`` measurements and a state vector
    of ``length`` entries (default ``n``), in an array of its own."""
    length = n if length is None else length
    return kalman_views(np.zeros(kalman_work_size(n, m, length)), n, m, length)


@njit(cache=True)
def matrix_product(X, Y, n, out):
    """out[:n, :n] = X[:n, :n] @ Y[:n, :n] (no allocation)."""
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += X[i, k] * Y[k, j]
            out[i, j] = acc


@njit(cache=True)
def covariance_predict(n, F, P, Q, work):
    """P[:n, :n] = F P F^T + Q in place, symmetric by construction.

    Parameters
    ----------
    n : int
        Number of states.
    F : ndarray, shape (>= n, >= n)
        Jacobian of the model at the posterior.
    P : ndarray, shape (>= n, >= n)
        Posterior covariance, replaced by the prior.
    Q : ndarray, shape (>= n, >= n)
        Process noise covariance per step.
    work : KalmanWork
        Work arrays (``product`` holds F P).
    """
    FP = work.product
    matrix_product(F, P, n, FP)
    for i in range(n):
        for j in range(i + 1):
            acc = Q[i, j]
            for k in range(n):
                acc += FP[i, k] * F[j, k]
            P[i, j] = acc
            P[j, i] = acc


@njit(cache=True)
def joseph_update(n, x, P, z, measured, m, R, work, innovation):
    """Joseph-form update of (x, P[:n, :n]) with m direct measurements, in place.

    Measurement j observes state ``measured[j]`` (H is a selection matrix) with noise
    covariance R[:m, :m]:

        S = H P H^T + R,  K = P H^T S^-1,  y = z - H x,  x += K y,
        P = (I - K H) P (I - K H)^T + K R K^T.

    Parameters
    ----------
    n : int
        Number of states.
    x : ndarray, shape (>= n,)
        Prior state, replaced by the posterior.
    P : ndarray, shape (>= n, >= n)
        Prior covariance (symmetric), replaced by the posterior.
    z : ndarray, shape (>= m,)
        Measurements.
    measured : tuple of int
        The state each measurement observes.
    m : int
        Number of measurements (at most 3).
    R : ndarray, shape (>= m, >= m)
        Measurement noise covariance.
    work : KalmanWork
        Work arrays (S, its factor and inverse, K, I - K H, (I - K H) P).
    innovation : ndarray, shape (>= m,)
        Output: the residual y = z - H x before the update.

    Returns
    -------
    int
        :data:`OK`, or :data:`INNOVATION_SINGULAR` (then x and P are unchanged).
    """
    S = work.innovation_covariance
    K = work.gain
    IKC = work.i_minus_kh
    M = work.i_minus_kh_p
    L = work.innovation_factor
    inv = work.innovation_inverse
    v = work.solution
    for a in range(m):
        for b in range(m):
            S[a, b] = P[measured[a], measured[b]] + R[a, b]
    # invert S (m <= 3) through its Cholesky factor
    if not cholesky_lower(S, m, L):
        return INNOVATION_SINGULAR
    for col in range(m):  # solve L L^T v = e_col
        for r in range(m):
            acc = 1.0 if r == col else 0.0
            for k in range(r):
                acc -= L[r, k] * v[k]
            v[r] = acc / L[r, r]
        for r in range(m - 1, -1, -1):
            acc = v[r]
            for k in range(r + 1, m):
                acc -= L[k, r] * v[k]
            v[r] = acc / L[r, r]
        for r in range(m):
            inv[r, col] = v[r]
    for i in range(n):
        for b in range(m):
            acc = 0.0
            for a in range(m):
                acc += P[i, measured[a]] * inv[a, b]
            K[i, b] = acc
    for a in range(m):
        innovation[a] = z[a] - x[measured[a]]
    for i in range(n):
        for a in range(m):
            x[i] += K[i, a] * innovation[a]
    for i in range(n):
        for j in range(n):
            IKC[i, j] = 1.0 if i == j else 0.0
        for a in range(m):
            IKC[i, measured[a]] -= K[i, a]
    matrix_product(IKC, P, n, M)
    for i in range(n):
        for j in range(i + 1):
            acc = 0.0
            for k in range(n):
                acc += M[i, k] * IKC[j, k]
            for a in range(m):
                for b in range(m):
                    acc += K[i, a] * R[a, b] * K[j, b]
            P[i, j] = acc
            P[j, i] = acc
    return OK


@njit(cache=True)
def general_status(n, x, P, work):
    """:data:`OK`, :data:`NOT_FINITE` (state) or :data:`NOT_POSITIVE_DEFINITE` (P[:n, :n],
    its Cholesky factor into ``work.covariance_factor``) of a corrected n-state step."""
    for i in range(n):
        if not math.isfinite(x[i]):
            return NOT_FINITE
    if not cholesky_lower(P, n, work.covariance_factor):
        return NOT_POSITIVE_DEFINITE
    return OK
