"""Extended EKF variants beside the paper's 5-state filter.

All share the state layout of the paper's filter in their first five entries,
``z = [i_sa, i_sb, psi_ra, psi_rb, omega_r, extra]``, so a controller reads the
flux (entries 2, 3) and speed (entry 4) from any of them; ``extra`` is:

``ekf-load`` (:data:`EKF_LOAD`)
    the load torque T_L (N m), with the mechanical equation in the model:
    omega_r(k+1) = omega_r + T (p / J) (T_e - T_L - B omega_r / p), T_L(k+1) = T_L.
    This is the structure of the speed-sensorless EKFs of Barut, Bogosyan and
    Gokasan ("Speed-sensorless estimation for induction motors using extended
    Kalman filters", IEEE Trans. Ind. Electron. 54(1), 2007), which estimate the
    load torque as a state through the equation of motion (J and B known).
``ekf-rr`` (:data:`EKF_RR`)
    the rotor resistance R_r (ohm) as a random walk, with the measured rotor
    speed as a third measurement: rotor-resistance identification in a
    vector-controlled drive, as in the paper's reference [6].
``ekf-rr-sensorless`` (:data:`EKF_RR_SENSORLESS`)
    the same state, currents only. In steady state only the ratio of slip to
    R_r is observable from the stator quantities (the rotor equation gives
    R_r L_m i_q / L_r = (omega_s - omega_r) |psi_r| and nothing else about the
    pair), so this variant converges to a wrong (speed, R_r) pair: it is in
    the comparison to show that, not as a working estimator.

Electrical prediction: the exact zero-order hold of the motor model
(:func:`imekf.estimators.filter_model.zoh_predict`), speed frozen over the
period; the mechanical step is forward Euler from
:func:`imekf.motor.model.speed_derivative` (the motor's own equation). The
Jacobian's R_r column is a central difference of the zero-order-hold model
(relative step 1e-6); every other entry is analytic.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from imekf.estimators.filter_model import zoh_predict
from imekf.estimators.linalg import cholesky_lower
from imekf.motor.model import electromagnetic_torque, speed_derivative
from imekf.motor.parameters import FRICTION, INERTIA, LM, LR, POLE_PAIRS, RR

EKF_LOAD = 1
EKF_RR = 2
EKF_RR_SENSORLESS = 3
N_VARIANT_STATES = 6
MAX_STATES = 7
"""Size of the covariance array the variants work in (their n x n corner)."""

OK = 0
NOT_FINITE = 1
NOT_POSITIVE_DEFINITE = 2
INNOVATION_SINGULAR = 3


@njit(cache=True)
def _electrical_part(z, u_sa, u_sb, params, T, z_pred, A):
    """The zero-order-hold prediction of the first five states into z_pred[:5] and
    A[:5, :5] (speed frozen: z_pred[4] = z[4], A[4] = [0 0 0 0 1]); the rest of A zeroed."""
    x_pred = np.empty(5)
    A5 = np.empty((5, 5))
    zoh_predict(z[:5], u_sa, u_sb, params, T, x_pred, A5)
    for i in range(6):
        for j in range(6):
            A[i, j] = 0.0
    for i in range(5):
        z_pred[i] = x_pred[i]
        for j in range(5):
            A[i, j] = A5[i, j]


@njit(cache=True)
def load_torque_predict(z, u_sa, u_sb, params, T, z_pred, A):
    """6-state model with load torque and the equation of motion; Jacobian in A[:6, :6]."""
    _electrical_part(z, u_sa, u_sb, params, T, z_pred, A)
    torque = electromagnetic_torque(z[0], z[1], z[2], z[3], params)
    z_pred[4] = z[4] + T * speed_derivative(torque, z[5], z[4], params)
    z_pred[5] = z[5]
    p = params[POLE_PAIRS]
    J = params[INERTIA]
    k_t = 1.5 * p * params[LM] / params[LR]  # T_e = k_t (psi_ra i_sb - psi_rb i_sa)
    g = T * p / J  # d omega_r(k+1) / d T_e
    A[4, 0] = -g * k_t * z[3]
    A[4, 1] = g * k_t * z[2]
    A[4, 2] = g * k_t * z[1]
    A[4, 3] = -g * k_t * z[0]
    A[4, 4] = 1.0 - T * params[FRICTION] / J
    A[4, 5] = -g
    A[5, 5] = 1.0


@njit(cache=True)
def rotor_resistance_predict(z, u_sa, u_sb, params, T, z_pred, A):
    """6-state model with R_r as a random walk; Jacobian in A[:6, :6]."""
    local = params.copy()
    local[RR] = z[5]
    _electrical_part(z, u_sa, u_sb, local, T, z_pred, A)
    z_pred[5] = z[5]
    A[5, 5] = 1.0
    h = 1e-6 * max(abs(z[5]), 1e-3)
    up = np.empty(5)
    down = np.empty(5)
    A5 = np.empty((5, 5))  # scratch: the Jacobians of the shifted models are not needed
    local[RR] = z[5] + h
    zoh_predict(z[:5], u_sa, u_sb, local, T, up, A5)
    local[RR] = z[5] - h
    zoh_predict(z[:5], u_sa, u_sb, local, T, down, A5)
    for i in range(4):
        A[i, 5] = (up[i] - down[i]) / (2.0 * h)


@njit(cache=True)
def _product(X, Y, n, out):
    """out[:n, :n] = X[:n, :n] @ Y[:n, :n] (no allocation)."""
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += X[i, k] * Y[k, j]
            out[i, j] = acc


@njit(cache=True)
def ekf_update(n, z, P, y, measured, m, R, work, innovation):
    """Joseph-form update of (z, P[:n, :n]) with m direct measurements.

    Measurement j observes state ``measured[j]`` with noise covariance R[:m, :m].
    ``work`` is (4, MAX_STATES, MAX_STATES) scratch. Returns a status code.
    """
    S = work[0]
    K = work[1]
    IKC = work[2]
    M = work[3]
    for a in range(m):
        for b in range(m):
            S[a, b] = P[measured[a], measured[b]] + R[a, b]
    # invert S (m <= 3) through its Cholesky factor
    L = np.zeros((3, 3))
    if not cholesky_lower(S, m, L):
        return INNOVATION_SINGULAR
    inv = np.zeros((3, 3))
    for col in range(m):  # solve L L^T v = e_col
        v = np.zeros(3)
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
        innovation[a] = y[a] - z[measured[a]]
    for i in range(n):
        for a in range(m):
            z[i] += K[i, a] * innovation[a]
    for i in range(n):
        for j in range(n):
            IKC[i, j] = 1.0 if i == j else 0.0
        for a in range(m):
            IKC[i, measured[a]] -= K[i, a]
    _product(IKC, P, n, M)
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
def variant_step(kind, z, P, u_sa, u_sb, y_a, y_b, measured_speed, Q, R, params, T, work,
                 innovation):
    """One step of an EKF variant: predict over [t_k, t_k+1) with u, correct at t_k+1.

    Parameters
    ----------
    kind : int
        :data:`EKF_LOAD`, :data:`EKF_RR` or :data:`EKF_RR_SENSORLESS`.
    z : ndarray, shape (>= 6,)
        State (A, A, Wb, Wb, electrical rad/s, N m or ohm); updated.
    P : ndarray, shape (MAX_STATES, MAX_STATES)
        Covariance in its 6 x 6 corner; updated.
    u_sa, u_sb : float
        Voltage applied over the period, V.
    y_a, y_b : float
        Stator current at its end, A.
    measured_speed : float
        Measured rotor speed, electrical rad/s (used by :data:`EKF_RR` only).
    Q : ndarray, shape (MAX_STATES, MAX_STATES)
        Process noise in the 6 x 6 corner.
    R : ndarray, shape (3, 3)
        Noise of the current measurements (2 x 2 corner) and of the speed.
    params : ndarray
        Packed motor parameters (nominal).
    T : float
        Sample period, s.
    work : ndarray, shape (4, MAX_STATES, MAX_STATES)
        Scratch.
    innovation : ndarray, shape (3,)
        Output.
    """
    n = N_VARIANT_STATES
    z_pred = np.empty(n)
    A = np.zeros((n, n))
    if kind == EKF_LOAD:
        load_torque_predict(z, u_sa, u_sb, params, T, z_pred, A)
    else:
        rotor_resistance_predict(z, u_sa, u_sb, params, T, z_pred, A)
    for i in range(n):
        z[i] = z_pred[i]
    AP = work[0]
    _product(A, P, n, AP)
    for i in range(n):
        for j in range(i + 1):
            acc = Q[i, j]
            for k in range(n):
                acc += AP[i, k] * A[j, k]
            P[i, j] = acc
            P[j, i] = acc
    y = np.empty(3)
    y[0] = y_a
    y[1] = y_b
    y[2] = measured_speed
    measured = np.array([0, 1, 4])
    m = 3 if kind == EKF_RR else 2
    status = ekf_update(n, z, P, y, measured, m, R, work, innovation)
    if status != OK:
        return status
    for i in range(n):
        if not math.isfinite(z[i]):
            return NOT_FINITE
    L = np.zeros((MAX_STATES, MAX_STATES))
    if not cholesky_lower(P, n, L):
        return NOT_POSITIVE_DEFINITE
    return OK
