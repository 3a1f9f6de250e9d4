"""Compiled EKF recursion for rotor speed and rotor flux (the paper's filter).

One step, from the posterior at t_k to the posterior at t_k+1
(equations.md, "Recursion"):

    x~ = f(x^, u_k)                       (filter model, :mod:`.filter_model`)
    P~ = A P A^T + Q                      (A = df/dx at x^)
    S  = C P~ C^T + R,  K = P~ C^T S^-1   (C = [I2 0]: y = stator current)
    x^ = x~ + K (y_k+1 - C x~)
    P  = (I - K C) P~ (I - K C)^T + K R K^T   (Joseph form, then symmetrised)

The step returns a status code instead of raising, so it can sit inside a
compiled closed loop; :func:`status_message` turns a code into words.

How it is kept fast (docs/performance.md has the measurements and the why):

- the structure is used, not general products: row 4 of A is [0 0 0 0 1], so
  row 4 of A P is row 4 of P; C = [I2 0], so S and K read two columns of P~ and
  I - K C differs from I in two columns, and the Joseph products touch two
  columns instead of five; one triangle is computed and mirrored. The sums keep
  the order of the general products (the skipped terms are exact zeros and
  ones), so the Euler filter gives the same numbers bit for bit; the ZOH model
  (:mod:`.filter_model`) agrees with its first implementation to ~1e-14;
- the model's per-record constants (:func:`~.filter_model.filter_constants`)
  are computed once per call of :func:`run_rows`, not per step;
- the positive-definiteness check is an LDL^T factorisation in local
  variables (no allocation, no square root);
- the loop (:func:`run_rows`) creates no array or view per step and calls only
  "leaf" functions: no early return, no array access inside a branch, no call
  that can report an error. A compiled function that breaks one of these rules
  keeps an atomic reference-count update per array argument per call, and
  those were most of the time of a step before (about 24 pairs per step).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from imekf.estimators.filter_model import (
    ZOH,
    euler_predict_from,
    filter_constants,
    zoh_predict_with,
)
from imekf.estimators.linalg import cholesky_lower
from imekf.motor.model import electrical_derivatives
from imekf.motor.parameters import N_PACKED

N_STATES = 5
OK = 0
NOT_FINITE = 1
NOT_POSITIVE_DEFINITE = 2
INNOVATION_SINGULAR = 3

_MESSAGES = {
    NOT_FINITE: "the state estimate or covariance is not finite",
    NOT_POSITIVE_DEFINITE: "the covariance matrix is no longer positive definite",
    INNOVATION_SINGULAR: "the innovation covariance is singular",
}

# Planes of the (4, 5, 5) workspace
_JACOBIAN = 0  # A
_AP = 1  # A P during the prediction; K (columns 0-1) and I - K C (columns 2-3) in the update
_PREDICTION = 2  # row 0: x~
_M = 3  # (I - K C) P~


def status_message(status: int) -> str:
    """Words for a non-zero status returned by :func:`ekf_step`."""
    return _MESSAGES.get(status, f"unknown status {status}")


def make_workspace() -> np.ndarray:
    """Scratch memory for :func:`ekf_step`: shape (4, 5, 5) float64."""
    return np.zeros((4, N_STATES, N_STATES))


@njit(cache=True)
def _parameter_tuple(params):
    """The packed motor parameters as a tuple of :data:`~imekf.motor.parameters.N_PACKED` floats.

    :func:`~imekf.motor.model.electrical_derivatives` compiled for a tuple holds
    no array (so no reference counts in the loop) and its divisions by
    parameters become loop invariants.
    """
    return (params[0], params[1], params[2], params[3], params[4], params[5], params[6],
            params[7])


assert N_PACKED == 8, "update _parameter_tuple"


@njit(cache=True)
def _where(condition, if_true, if_false):
    """``if_true if condition else if_false`` (as a call: an inline conditional
    expression whose result is stored into an array makes Numba keep reference
    counts, see :func:`measurement_update`)."""
    return if_true if condition else if_false


@njit(cache=True)
def _lower_triangle(P):
    """The 15 entries of the lower triangle of a 5 x 5 matrix, row by row."""
    return (P[0, 0],
            P[1, 0], P[1, 1],
            P[2, 0], P[2, 1], P[2, 2],
            P[3, 0], P[3, 1], P[3, 2], P[3, 3],
            P[4, 0], P[4, 1], P[4, 2], P[4, 3], P[4, 4])


@njit(cache=True)
def _positive_pivots(lower):
    """LDL^T of a symmetric 5 x 5 matrix given by its lower triangle: all pivots > 0?

    Gaussian elimination without pivoting; a symmetric matrix is positive
    definite exactly when every pivot d_j is positive (d_j = L_jj^2 of its
    Cholesky factor). Four divisions, no square root, nothing stored. A pivot
    must also be finite: then every entry is finite, since a NaN or an infinity
    anywhere in the triangle makes some pivot NaN or infinite.
    """
    (a00,
     a10, a11,
     a20, a21, a22,
     a30, a31, a32, a33,
     a40, a41, a42, a43, a44) = lower
    if not 0.0 < a00 < math.inf:
        return False
    r = 1.0 / a00  # eliminate column 0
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
    if not 0.0 < a11 < math.inf:
        return False
    r = 1.0 / a11  # column 1
    l2 = a21 * r
    l3 = a31 * r
    l4 = a41 * r
    a22 -= l2 * a21
    a32 -= l3 * a21
    a42 -= l4 * a21
    a33 -= l3 * a31
    a43 -= l4 * a31
    a44 -= l4 * a41
    if not 0.0 < a22 < math.inf:
        return False
    r = 1.0 / a22  # column 2
    l3 = a32 * r
    l4 = a42 * r
    a33 -= l3 * a32
    a43 -= l4 * a32
    a44 -= l4 * a42
    if not 0.0 < a33 < math.inf:
        return False
    a44 -= a43 * (a43 / a33)  # column 3
    return 0.0 < a44 < math.inf


@njit(cache=True)
def _cholesky_positive(P):
    """Cholesky test of a symmetric n x n matrix, n <= 5 (the general path)."""
    L = np.empty((N_STATES, N_STATES))
    return cholesky_lower(P, P.shape[0], L)


@njit(cache=True)
def is_positive_definite(P):
    """Is the symmetric matrix P positive definite? (Reads its lower triangle.)

    Parameters
    ----------
    P : ndarray, shape (n, n), n <= 5
        Symmetric matrix. The filter's 5 x 5 covariance is tested by an LDL^T
        factorisation in local variables (no allocation); other sizes by a
        Cholesky factorisation.

    Returns
    -------
    bool
    """
    if P.shape[0] == N_STATES:
        return _positive_pivots(_lower_triangle(P))
    return _cholesky_positive(P)


@njit(cache=True)
def predict_covariance(P, jacobian, Q, work):
    """P <- A P A^T + Q in place, using that row 4 of A is [0 0 0 0 1].

    Parameters
    ----------
    P : ndarray, shape (5, 5)
        Posterior covariance at t_k, replaced by the prior at t_k+1
        (A^2, Wb^2, (rad/s)^2 and their products).
    jacobian : ndarray, shape (5, 5)
        A = d f / d x at the posterior (from :mod:`.filter_model`).
    Q : ndarray, shape (5, 5)
        Process noise covariance per step, units of P.
    work : ndarray, shape (4, 5, 5)
        Scratch space; ``work[1]`` receives A P.

    Notes
    -----
    The sums run in the order of the general products A P and (A P) A^T; only
    terms that are exact zeros are skipped, so the result is the same number.
    """
    n = N_STATES
    for i in range(n - 1):  # rows 0-3 of A P
        for j in range(n):
            acc = jacobian[i, 0] * P[0, j]
            for k in range(1, n):
                acc += jacobian[i, k] * P[k, j]
            work[_AP, i, j] = acc
    for j in range(n):  # row 4 of A P is row 4 of P
        work[_AP, n - 1, j] = P[n - 1, j]
    for i in range(n):  # lower triangle of (A P) A^T + Q, mirrored
        for j in range(n - 1):
            if j <= i:
                acc = Q[i, j]
                for k in range(n):
                    acc += work[_AP, i, k] * jacobian[j, k]
                P[i, j] = acc
                P[j, i] = acc
    P[n - 1, n - 1] = Q[n - 1, n - 1] + work[_AP, n - 1, n - 1]  # (A P A^T)[4, 4] = P[4, 4]


@njit(cache=True)
def measurement_update(x, P, y_a, y_b, R, work, innovation):
    """Correct (x, P) in place with a stator-current measurement.

    Parameters
    ----------
    x : ndarray, shape (5,)
        Prior state, replaced by the posterior.
    P : ndarray, shape (5, 5)
        Prior covariance, replaced by the posterior (Joseph form, symmetrised).
    y_a, y_b : float
        Measured stator current alpha, beta, A.
    R : ndarray, shape (2, 2)
        Measurement noise covariance, A^2.
    work : ndarray, shape (4, 5, 5)
        Scratch space.
    innovation : ndarray, shape (2,)
        Output: y - C x (before the update), A.

    Returns
    -------
    int
        :data:`OK`, or :data:`INNOVATION_SINGULAR` if S = C P C^T + R is not
        positive definite: then x and ``innovation`` are left as they were, and
        so is P if it is finite and symmetric (the update runs with K = 0, which
        reproduces such a P exactly).

    Notes
    -----
    With C = [I2 0], K = P C^T S^-1 reads the first two columns of P, and
    I - K C differs from the identity only in its first two columns, so both
    Joseph products need two columns instead of five; the sums keep the order
    of the general products (the skipped terms are exact zeros and ones).

    The singular case is a flag, not an early return: a compiled function that
    returns early, or touches an array inside a branch, makes Numba keep an
    atomic reference-count update per array argument per call
    (docs/performance.md).
    """
    n = N_STATES
    s00 = P[0, 0] + R[0, 0]
    s01 = P[0, 1] + R[0, 1]
    s10 = P[1, 0] + R[1, 0]
    s11 = P[1, 1] + R[1, 1]
    det = s00 * s11 - s01 * s10
    ok = det > 0.0 and s00 > 0.0
    # S^-1; a zero gain if S is not positive definite (leaves P exactly as it is)
    inv00 = s11 / det if ok else 0.0
    inv01 = -s01 / det if ok else 0.0
    inv10 = -s10 / det if ok else 0.0
    inv11 = s00 / det if ok else 0.0
    # K = P C^T S^-1 (P C^T is the first two columns of P) in work[1][:, 0:2], and
    # the two columns of I - K C that differ from I in work[1][:, 2:4]
    for i in range(n):
        k0 = P[i, 0] * inv00 + P[i, 1] * inv10
        k1 = P[i, 0] * inv01 + P[i, 1] * inv11
        work[_AP, i, 0] = k0
        work[_AP, i, 1] = k1
        work[_AP, i, 2] = (1.0 if i == 0 else 0.0) - k0
        work[_AP, i, 3] = (1.0 if i == 1 else 0.0) - k1
    e_a = y_a - x[0]
    e_b = y_b - x[1]
    old_a = innovation[0]
    old_b = innovation[1]
    innovation[0] = _where(ok, e_a, old_a)
    innovation[1] = _where(ok, e_b, old_b)
    for i in range(n):
        old = x[i]
        new = old + (work[_AP, i, 0] * e_a + work[_AP, i, 1] * e_b)
        x[i] = _where(ok, new, old)
    # Joseph form P = (I - K C) P (I - K C)^T + K R K^T. M = (I - K C) P adds
    # multiples of rows 0 and 1 of P; the second product reads columns 0 and 1
    # of M and its entries on the diagonal's side (j <= i).
    # (loops with constant bounds and conditions inside compile to straight code)
    for i in range(n):
        c0 = work[_AP, i, 2]
        c1 = work[_AP, i, 3]
        for j in range(n):
            if j <= i or j < 2:
                acc = c0 * P[0, j] + c1 * P[1, j]
                if i >= 2:
                    acc += P[i, j]
                work[_M, i, j] = acc
    for i in range(n):
        kr0 = work[_AP, i, 0] * R[0, 0] + work[_AP, i, 1] * R[1, 0]
        kr1 = work[_AP, i, 0] * R[0, 1] + work[_AP, i, 1] * R[1, 1]
        m0 = work[_M, i, 0]
        m1 = work[_M, i, 1]
        for j in range(n):
            if j <= i:
                acc = kr0 * work[_AP, j, 0] + kr1 * work[_AP, j, 1]
                acc += m0 * work[_AP, j, 2]
                acc += m1 * work[_AP, j, 3]
                if j >= 2:
                    acc += work[_M, i, j]
                P[i, j] = acc
                P[j, i] = acc
    return OK if ok else INNOVATION_SINGULAR


@njit(cache=True)
def check_health(x, P):
    """:data:`OK`, :data:`NOT_FINITE` or :data:`NOT_POSITIVE_DEFINITE`.

    Parameters
    ----------
    x : ndarray, shape (5,)
        State estimate (A, Wb, rad/s).
    P : ndarray, shape (5, 5)
        Its covariance; every entry is checked for finiteness, the lower
        triangle for positive definiteness (LDL^T, :func:`is_positive_definite`).

    Returns
    -------
    int
    """
    # 0 * v is 0 for every finite v and NaN for an infinity or a NaN, so the sum
    # is 0 exactly when all are finite (one test, no early return)
    zero = 0.0
    for i in range(N_STATES):
        zero += x[i] * 0.0
        for j in range(N_STATES):
            zero += P[i, j] * 0.0
    finite = zero == 0.0
    positive = _positive_pivots(_lower_triangle(P))
    if not finite:
        return NOT_FINITE
    if not positive:
        return NOT_POSITIVE_DEFINITE
    return OK


@njit(cache=True)
def _symmetric_health(x, P):
    """:data:`OK` if x is finite and the exactly symmetric P is finite and
    positive definite, else :data:`NOT_POSITIVE_DEFINITE` (to be classified by
    :func:`check_health`). Checks x and the pivots of P only: finite positive
    pivots imply a finite lower triangle, and P is mirrored by every update.
    """
    zero = x[0] * 0.0 + x[1] * 0.0 + x[2] * 0.0 + x[3] * 0.0 + x[4] * 0.0
    lower = _lower_triangle(P)  # every array read before the first branch
    if zero == 0.0 and _positive_pivots(lower):
        return OK
    return NOT_POSITIVE_DEFINITE


@njit(cache=True, inline="always")
def ekf_step_with(x, P, u_sa, u_sb, y_a, y_b, Q, R, params, constants, sample_period,
                  discretization, work, innovation):
    """:func:`ekf_step` with the per-record model constants given.

    Inlined (Numba IR) into its callers, so that :func:`ekf_step` is one
    compiled function: each level of call costs reference-count updates.

    Parameters
    ----------
    constants : tuple of float
        :func:`~.filter_model.filter_constants` of ``params`` and ``sample_period``.

    Other parameters and the return value are those of :func:`ekf_step`.
    """
    x_pred = work[_PREDICTION, 0]
    jacobian = work[_JACOBIAN]
    if discretization == ZOH:
        zoh_predict_with(x, u_sa, u_sb, constants, sample_period, x_pred, jacobian)
    else:
        derivatives = electrical_derivatives(x[0], x[1], x[2], x[3], x[4], u_sa, u_sb,
                                             _parameter_tuple(params))
        euler_predict_from(x, derivatives, constants, sample_period, x_pred, jacobian)
    for i in range(N_STATES):
        x[i] = x_pred[i]
    predict_covariance(P, jacobian, Q, work)
    status = measurement_update(x, P, y_a, y_b, R, work, innovation)
    if status == OK:
        status = _symmetric_health(x, P)
    if status == OK:
        return OK
    if status != INNOVATION_SINGULAR:
        status = check_health(x, P)
    return status


@njit(cache=True)
def ekf_step(x, P, u_sa, u_sb, y_a, y_b, Q, R, params, sample_period, discretization,
             work, innovation):
    """One EKF step in place: predict over [t_k, t_k+1) with u_k, correct with y_k+1.

    Parameters
    ----------
    x : ndarray, shape (5,)
        Posterior at t_k [i_sa, i_sb, psi_ra, psi_rb, omega_r]; becomes the one at t_k+1.
    P : ndarray, shape (5, 5)
        Its covariance; updated.
    u_sa, u_sb : float
        Voltage applied over [t_k, t_k+1), V.
    y_a, y_b : float
        Stator current sampled at t_k+1, A.
    Q : ndarray, shape (5, 5)
        Process noise covariance per step (A^2, Wb^2, (rad/s)^2).
    R : ndarray, shape (2, 2)
        Measurement noise covariance, A^2.
    params : ndarray
        Packed motor parameters (the filter's model of the motor).
    sample_period : float
        T, s.
    discretization : int
        Filter model code (:data:`~.filter_model.EULER` or :data:`~.filter_model.ZOH`).
    work : ndarray, shape (4, 5, 5)
        Scratch space (:func:`make_workspace`).
    innovation : ndarray, shape (2,)
        Output: measured minus predicted current, A.

    Returns
    -------
    int
        :data:`OK` or the code of the failure found.
    """
    return ekf_step_with(x, P, u_sa, u_sb, y_a, y_b, Q, R, params,
                         filter_constants(params, sample_period), sample_period,
                         discretization, work, innovation)


@njit(cache=True)
def run_rows(x, P, stator_voltage, stator_current, Q, R, params, constants, sample_period,
             discretization, start, stop, states, covariance_diagonal, innovations, speed):
    """The filter over rows [start, stop) of a record: the loop of every compiled runner.

    Parameters
    ----------
    x, P : ndarray, shapes (5,) and (5, 5)
        Estimate and covariance before row ``start``; updated in place.
    stator_voltage, stator_current : ndarray, shape (N, 2)
        The record (V, A), as in :func:`run_sequence`.
    Q, R : ndarray, shapes (5, 5) and (2, 2)
        Process and measurement noise covariances.
    params : ndarray
        Packed motor parameters.
    constants : tuple of float
        :func:`~.filter_model.filter_constants` of ``params`` and ``sample_period``.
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

    Returns
    -------
    (int, int)
        As :func:`run_sequence`.

    Notes
    -----
    The step is spelled out here rather than calling :func:`ekf_step_with`:
    each compiled call that can return an error and holds arrays costs an
    atomic reference-count update per array, while the functions called here
    are leaves that hold none (docs/performance.md).
    """
    work = np.zeros((4, N_STATES, N_STATES))
    x_pred = np.zeros(N_STATES)
    jacobian = np.zeros((N_STATES, N_STATES))
    innovation = np.zeros(2)
    write_states = states.shape[0] > 0
    write_innovations = innovations.shape[0] > 0
    write_speed = speed.shape[0] > 0
    motor = _parameter_tuple(params)
    for k in range(start, stop):
        if k > 0:
            u_sa = stator_voltage[k - 1, 0]
            u_sb = stator_voltage[k - 1, 1]
            if discretization == ZOH:
                zoh_predict_with(x, u_sa, u_sb, constants, sample_period, x_pred, jacobian)
            else:
                derivatives = electrical_derivatives(x[0], x[1], x[2], x[3], x[4], u_sa, u_sb,
                                                     motor)
                euler_predict_from(x, derivatives, constants, sample_period, x_pred, jacobian)
            for i in range(N_STATES):
                x[i] = x_pred[i]
            predict_covariance(P, jacobian, Q, work)
        # k = 0: the given x, P corrected with current 0
        status = measurement_update(x, P, stator_current[k, 0], stator_current[k, 1], R, work,
                                    innovation)
        if status == OK:
            status = _symmetric_health(x, P)
        if status != OK:
            if status != INNOVATION_SINGULAR:
                status = check_health(x, P)  # the exact code (a failure is rare)
            return status, k
        if write_states:
            for j in range(N_STATES):
                states[k, j] = x[j]
                covariance_diagonal[k, j] = P[j, j]
        if write_innovations:
            innovations[k, 0] = innovation[0]
            innovations[k, 1] = innovation[1]
        if write_speed:
            speed[k] = x[4]
    return OK, -1


@njit(cache=True)
def run_sequence(x, P, stator_voltage, stator_current, Q, R, params, sample_period,
                 discretization, start, stop, states, covariance_diagonal, innovations):
    """Run the filter over rows [start, stop) of a record, x and P updated in place.

    Row k of the record holds the current sampled at t_k and the voltage
    applied over [t_k, t_k+1). Output row k is the posterior at t_k: for k > 0,
    predicted from row k-1 with voltage k-1 and corrected with current k; for
    k = 0 (when ``start`` is 0) the given x, P corrected with current 0. Calls
    with consecutive ranges continue exactly where the previous one stopped.

    Returns
    -------
    (int, int)
        (status, index): :data:`OK` and -1 on success, else the failure code and
        the row where it happened (rows from it on are left unwritten).
    """
    return run_rows(x, P, stator_voltage, stator_current, Q, R, params,
                    filter_constants(params, sample_period), sample_period, discretization,
                    start, stop, states, covariance_diagonal, innovations, np.empty(0))
