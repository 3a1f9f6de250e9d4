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
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from imekf.estimators.filter_model import predict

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


def status_message(status: int) -> str:
    """Words for a non-zero status returned by :func:`ekf_step`."""
    return _MESSAGES.get(status, f"unknown status {status}")


def make_workspace() -> np.ndarray:
    """Scratch memory for :func:`ekf_step`: shape (4, 5, 5) float64."""
    return np.zeros((4, N_STATES, N_STATES))


@njit(cache=True)
def is_positive_definite(P):
    """Cholesky test of a symmetric 5 x 5 matrix (no allocation)."""
    n = P.shape[0]
    L = np.empty((N_STATES, N_STATES))
    for j in range(n):
        d = P[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return False
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, n):
            v = P[i, j]
            for k in range(j):
                v -= L[i, k] * L[j, k]
            L[i, j] = v / L[j, j]
    return True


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
        :data:`OK` or :data:`INNOVATION_SINGULAR`.
    """
    n = N_STATES
    K = work[1]  # columns 0, 1 used
    IKC = work[2]
    M = work[3]
    s00 = P[0, 0] + R[0, 0]
    s01 = P[0, 1] + R[0, 1]
    s10 = P[1, 0] + R[1, 0]
    s11 = P[1, 1] + R[1, 1]
    det = s00 * s11 - s01 * s10
    if not (det > 0.0 and s00 > 0.0):
        return INNOVATION_SINGULAR
    inv00 = s11 / det
    inv01 = -s01 / det
    inv10 = -s10 / det
    inv11 = s00 / det
    for i in range(n):  # K = P C^T S^-1, P C^T is the first two columns of P
        K[i, 0] = P[i, 0] * inv00 + P[i, 1] * inv10
        K[i, 1] = P[i, 0] * inv01 + P[i, 1] * inv11
    e_a = y_a - x[0]
    e_b = y_b - x[1]
    innovation[0] = e_a
    innovation[1] = e_b
    for i in range(n):
        x[i] += K[i, 0] * e_a + K[i, 1] * e_b
    # Joseph form: P = (I - K C) P (I - K C)^T + K R K^T
    for i in range(n):
        for j in range(n):
            IKC[i, j] = 1.0 if i == j else 0.0
        IKC[i, 0] -= K[i, 0]
        IKC[i, 1] -= K[i, 1]
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += IKC[i, k] * P[k, j]
            M[i, j] = acc
    for i in range(n):
        kr0 = K[i, 0] * R[0, 0] + K[i, 1] * R[1, 0]
        kr1 = K[i, 0] * R[0, 1] + K[i, 1] * R[1, 1]
        for j in range(i + 1):
            acc = kr0 * K[j, 0] + kr1 * K[j, 1]
            for k in range(n):
                acc += M[i, k] * IKC[j, k]
            P[i, j] = acc
            P[j, i] = acc
    return OK


@njit(cache=True)
def check_health(x, P):
    """:data:`OK`, :data:`NOT_FINITE` or :data:`NOT_POSITIVE_DEFINITE`."""
    for i in range(N_STATES):
        if not math.isfinite(x[i]):
            return NOT_FINITE
        for j in range(N_STATES):
            if not math.isfinite(P[i, j]):
                return NOT_FINITE
    if not is_positive_definite(P):
        return NOT_POSITIVE_DEFINITE
    return OK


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
    n = N_STATES
    A = work[0]
    AP = work[1]
    x_pred = work[2, 0]
    predict(discretization, x, u_sa, u_sb, params, sample_period, x_pred, A)
    for i in range(n):
        x[i] = x_pred[i]
    # P~ = A P A^T + Q (AP in work[1], result written into P)
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += A[i, k] * P[k, j]
            AP[i, j] = acc
    for i in range(n):
        for j in range(i + 1):
            acc = Q[i, j]
            for k in range(n):
                acc += AP[i, k] * A[j, k]
            P[i, j] = acc
            P[j, i] = acc
    status = measurement_update(x, P, y_a, y_b, R, work, innovation)
    if status != OK:
        return status
    return check_health(x, P)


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
    work = np.zeros((4, N_STATES, N_STATES))
    innovation = np.zeros(2)
    for k in range(start, stop):
        if k == 0:
            status = measurement_update(x, P, stator_current[0, 0], stator_current[0, 1], R,
                                        work, innovation)
            if status == OK:
                status = check_health(x, P)
        else:
            status = ekf_step(x, P, stator_voltage[k - 1, 0], stator_voltage[k - 1, 1],
                              stator_current[k, 0], stator_current[k, 1], Q, R, params,
                              sample_period, discretization, work, innovation)
        if status != OK:
            return status, k
        for j in range(N_STATES):
            states[k, j] = x[j]
            covariance_diagonal[k, j] = P[j, j]
        innovations[k, 0] = innovation[0]
        innovations[k, 1] = innovation[1]
    return OK, -1
