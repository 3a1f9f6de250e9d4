"""The paper's EKF written plainly: the specification the compiled kernel is tested against.

This module is the readable statement of the filter. It is slow (general 5 x 5
NumPy products, ``scipy.linalg.expm`` and a complex-step Jacobian at every
step) and is not used by any command; the compiled recursion
(:mod:`imekf.estimators.ekf_kernel`, with the models of
:mod:`imekf.estimators.filter_model`) must give its numbers
(``tests/estimators/test_reference.py``, and filterpy's
``ExtendedKalmanFilter`` driven with the model and Jacobian written here,
``tests/estimators/test_ekf.py``). The names are the literature's, as filterpy
writes them: state x, covariance P, state transition Jacobian F, measurement
matrix H, process and measurement noise Q and R, residual (innovation) y,
innovation covariance S, gain K, measurement z.

Nothing here is taken from :mod:`imekf.estimators.filter_model`: the
discrete model and its Jacobian are derived again from the continuous
equations (the docstring of :mod:`imekf.motor.model`), in another form. This
second writing is deliberate, a test oracle: the equations the drive and the
filter run stay in :mod:`imekf.motor.model` and :mod:`.filter_model`, and
:func:`continuous_matrices` is itself checked against
:func:`imekf.motor.model.electrical_derivatives` (``tests/estimators/test_reference.py``).

Continuous model (stationary frame, x_e = [i_sa, i_sb, psi_ra, psi_rb],
speed omega_r in electrical rad/s, held constant over a period as in the paper):

    d x_e / dt = A_c(omega_r) x_e + B_c u,

    A_c = [[-xi,       0,         eta/tau_r,  eta omega_r],
           [0,         -xi,       -eta omega_r, eta/tau_r],
           [Lm/tau_r,  0,         -1/tau_r,   -omega_r   ],
           [0,         Lm/tau_r,  omega_r,    -1/tau_r   ]],
    B_c = [[b, 0], [0, b], [0, 0], [0, 0]],

with sigma = 1 - Lm^2/(Ls Lr), tau_r = Lr/Rr, xi = Rs/(sigma Ls) + Lm^2/(sigma Ls
Lr tau_r), eta = Lm/(sigma Ls Lr), b = 1/(sigma Ls) (:func:`continuous_matrices`).

Discrete models f(x, u) over one period T (u held, omega_r unchanged):

``euler`` (the paper's)
    x_e' = x_e + T (A_c x_e + B_c u).
``zoh`` (exact for a held u and a frozen speed)
    With the augmented matrix G = [[A_c, B_c], [0, 0]] (6 x 6),
    exp(G T) = [[Phi, Gamma], [0, I]], and x_e' = Phi x_e + Gamma u
    (``scipy.linalg.expm``; Van Loan's construction).

Jacobian F = df/dx by the complex step (Squire and Trapp, SIAM Review 40,
1998): F[:, j] = Im f(x + i h e_j) / h. f is built from sums, products and
``expm`` (a rational Pade approximant after scaling and squaring, an analytic
function of the entries), so for a tiny h the imaginary part is the
derivative with no subtraction: it is exact to rounding, unlike a finite
difference. h = 1e-20 (max(1, |x_j|)) is far below any term of the Taylor
series that would matter (h^2 = 1e-40) and far above underflow.

Recursion (row k of a record: current z_k sampled at t_k, voltage u_k applied
over [t_k, t_k+1); row 0 is the initial x, P corrected with z_0):

    predict:  x = f(x, u_k-1),  P = F P F^T + Q      (F at the previous posterior)
    update:   y = z_k - H x,  S = H P H^T + R,  K = P H^T S^-1,
              x = x + K y,  P = (I - K H) P (I - K H)^T + K R K^T   (Joseph form)

with H = [I2 0] (the measurement is the stator current). Innovation
diagnostics, as filterpy defines them: the normalised innovation squared
NIS = y^T S^-1 y (chi-square with dim z = 2 degrees of freedom, mean 2, for a
consistent filter) and the log-likelihood log N(y; 0, S) =
-(NIS + log det(2 pi S)) / 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from imekf.motor.parameters import MotorParameters

H = np.hstack([np.eye(2), np.zeros((2, 3))])
"""Measurement matrix: the stator current, the first two states."""

COMPLEX_STEP = 1e-20
"""Relative step h of the complex-step Jacobian (module docstring)."""

DISCRETIZATIONS = ("euler", "zoh")


def continuous_matrices(motor: MotorParameters, omega_r) -> tuple[np.ndarray, np.ndarray]:
    """A_c(omega_r) and B_c of d x_e/dt = A_c x_e + B_c u (module docstring).

    Parameters
    ----------
    motor : MotorParameters
        Rs, Rr (ohm), Ls, Lr, Lm (H) are read.
    omega_r : float, complex or ndarray of shape (m,)
        Rotor speed, electrical rad/s (complex for the complex step; an array
        gives a stack of matrices).

    Returns
    -------
    A_c : ndarray, shape (4, 4) or (m, 4, 4)
        x_e = [i_sa, i_sb, psi_ra, psi_rb] (A, Wb); entries in 1/s, Wb/(A s)
        and A/(Wb s).
    B_c : ndarray, shape (4, 2)
        Voltage input matrix, 1/H.
    """
    Rs, Rr = motor.stator_resistance, motor.rotor_resistance
    Ls, Lr, Lm = motor.stator_inductance, motor.rotor_inductance, motor.magnetizing_inductance
    sigma = 1.0 - Lm**2 / (Ls * Lr)
    tau_r = Lr / Rr
    xi = Rs / (sigma * Ls) + Lm**2 / (sigma * Ls * Lr * tau_r)
    eta = Lm / (sigma * Ls * Lr)
    b = 1.0 / (sigma * Ls)
    w = np.asarray(omega_r)
    A_c = np.zeros(w.shape + (4, 4), dtype=np.result_type(w, float))
    A_c[..., 0, 0] = A_c[..., 1, 1] = -xi
    A_c[..., 0, 2] = A_c[..., 1, 3] = eta / tau_r
    A_c[..., 0, 3] = eta * w
    A_c[..., 1, 2] = -eta * w
    A_c[..., 2, 0] = A_c[..., 3, 1] = Lm / tau_r
    A_c[..., 2, 2] = A_c[..., 3, 3] = -1.0 / tau_r
    A_c[..., 2, 3] = -w
    A_c[..., 3, 2] = w
    B_c = np.array([[b, 0.0], [0.0, b], [0.0, 0.0], [0.0, 0.0]])
    return A_c, B_c


def f(x, u, motor: MotorParameters, T: float, discretization: str) -> np.ndarray:
    """The discrete model: the state at t_k+1 from x at t_k and u held over T.

    Parameters
    ----------
    x : array_like, shape (5,) or (m, 5), real or complex
        [i_sa, i_sb, psi_ra, psi_rb, omega_r] (A, Wb, electrical rad/s); m
        states at once (one ``expm`` call for the stack).
    u : array_like, shape (2,)
        Stator voltage alpha, beta, V.
    motor : MotorParameters
        The filter's model of the motor.
    T : float
        Sample period, s.
    discretization : str
        ``"euler"`` or ``"zoh"`` (module docstring).

    Returns
    -------
    ndarray, shape of x
        The predicted state(s); the speed is unchanged.
    """
    x = np.asarray(x)
    u = np.asarray(u, dtype=float)
    A_c, B_c = continuous_matrices(motor, x[..., 4])
    x_e = x[..., :4, None]  # column vectors
    if discretization == "euler":
        x_e_next = x_e + T * (A_c @ x_e + (B_c @ u)[:, None])
    elif discretization == "zoh":
        G = np.zeros(A_c.shape[:-2] + (6, 6), dtype=A_c.dtype)
        G[..., :4, :4] = A_c
        G[..., :4, 4:] = B_c
        E = expm(G * T)
        x_e_next = E[..., :4, :4] @ x_e + E[..., :4, 4:] @ u[:, None]
    else:
        raise ValueError(f"discretization must be one of {DISCRETIZATIONS}, "
                         f"got {discretization!r}")
    return np.concatenate([x_e_next[..., 0], x[..., 4:]], axis=-1)


def jacobian(x, u, motor: MotorParameters, T: float, discretization: str) -> np.ndarray:
    """F = d f / d x at x by the complex step (module docstring), shape (5, 5).

    The five probes x + i h_j e_j go through :func:`f` as one stack; column j
    of F is Im f(x + i h_j e_j) / h_j.
    """
    x = np.asarray(x, dtype=float)
    h = COMPLEX_STEP * np.maximum(1.0, np.abs(x))
    probes = x + 1j * np.diag(h)  # row j: x + i h_j e_j
    return (f(probes, u, motor, T, discretization).imag / h[:, None]).T


def predict(x, P, u, Q, motor: MotorParameters, T: float, discretization: str):
    """Prior at t_k+1: x = f(x, u), P = F P F^T + Q (F at the given x).

    Parameters
    ----------
    x, P : ndarray, shapes (5,) and (5, 5)
        Posterior at t_k (A, Wb, electrical rad/s) and its covariance.
    u : array_like, shape (2,)
        Voltage held over [t_k, t_k+1), V.
    Q : ndarray, shape (5, 5)
        Process noise covariance per step (A^2, Wb^2, (rad/s)^2).
    motor, T, discretization
        As :func:`f`.

    Returns
    -------
    x : ndarray, shape (5,)
    P : ndarray, shape (5, 5)
    F : ndarray, shape (5, 5)
    """
    F = jacobian(x, u, motor, T, discretization)
    return f(x, u, motor, T, discretization), F @ P @ F.T + Q, F


def update(x, P, z, R):
    """Correct the prior (x, P) with the measured current z (A), Joseph form.

    Parameters
    ----------
    x, P : ndarray, shapes (5,) and (5, 5)
        Prior state and covariance.
    z : array_like, shape (2,)
        Measured stator current alpha, beta, A.
    R : ndarray, shape (2, 2)
        Measurement noise covariance, A^2.

    Returns
    -------
    x : ndarray, shape (5,)
        Posterior state.
    P : ndarray, shape (5, 5)
        Posterior covariance.
    y : ndarray, shape (2,)
        Residual z - H x of the prior, A.
    S : ndarray, shape (2, 2)
        Innovation covariance H P H^T + R of the prior, A^2.
    K : ndarray, shape (5, 2)
        Kalman gain.
    """
    S = H @ P @ H.T + R
    K = P @ H.T @ np.linalg.inv(S)
    y = np.asarray(z, dtype=float) - H @ x
    I_KH = np.eye(5) - K @ H
    return x + K @ y, I_KH @ P @ I_KH.T + K @ R @ K.T, y, S, K


def normalised_innovation_squared(y, S) -> float:
    """NIS = y^T S^-1 y (dimensionless; chi-square with len(y) dof if consistent)."""
    return float(y @ np.linalg.solve(S, y))


def log_likelihood(y, S) -> float:
    """log N(y; 0, S) = -(y^T S^-1 y + log det(2 pi S)) / 2 (filterpy's ``log_likelihood``)."""
    sign, logdet = np.linalg.slogdet(2.0 * math.pi * np.asarray(S))
    if sign <= 0:
        raise ValueError("S is not positive definite")
    return -0.5 * (normalised_innovation_squared(y, S) + logdet)


@dataclass(frozen=True)
class ReferenceRun:
    """The reference filter over a record, one row per input row (SI units).

    Attributes
    ----------
    x : ndarray, shape (N, 5)
        Posterior states (A, Wb, electrical rad/s).
    P : ndarray, shape (N, 5, 5)
        Posterior covariances.
    y : ndarray, shape (N, 2)
        Residuals, A.
    S : ndarray, shape (N, 2, 2)
        Innovation covariances, A^2.
    nis : ndarray, shape (N,)
        Normalised innovation squared.
    log_likelihood : ndarray, shape (N,)
        log N(y; 0, S).
    """

    x: np.ndarray
    P: np.ndarray
    y: np.ndarray
    S: np.ndarray
    nis: np.ndarray
    log_likelihood: np.ndarray


def run(motor: MotorParameters, stator_voltage, stator_current, Q, R, x0, P0, T: float,
        discretization: str) -> ReferenceRun:
    """The filter over a record, with the timing of :func:`imekf.estimators.ekf.run_ekf`.

    Parameters
    ----------
    motor : MotorParameters
        The filter's model of the motor.
    stator_voltage, stator_current : array_like, shape (N, 2)
        Row k: the voltage applied over [t_k, t_k+1) (V), the current at t_k (A).
    Q : array_like, shape (5, 5)
        Process noise covariance per step (A^2, Wb^2, (rad/s)^2).
    R : array_like, shape (2, 2)
        Measurement noise covariance, A^2.
    x0, P0 : array_like, shapes (5,) and (5, 5)
        Initial state and covariance (before the correction with row 0).
    T : float
        Sample period, s.
    discretization : str
        ``"euler"`` or ``"zoh"``.
    """
    voltage = np.asarray(stator_voltage, dtype=float)
    current = np.asarray(stator_current, dtype=float)
    Q, R = np.asarray(Q, dtype=float), np.asarray(R, dtype=float)
    x, P = np.array(x0, dtype=float), np.array(P0, dtype=float)
    n = len(current)
    out = {"x": np.empty((n, 5)), "P": np.empty((n, 5, 5)), "y": np.empty((n, 2)),
           "S": np.empty((n, 2, 2)), "nis": np.empty(n), "log_likelihood": np.empty(n)}
    for k in range(n):
        if k > 0:
            x, P, _ = predict(x, P, voltage[k - 1], Q, motor, T, discretization)
        x, P, y, S, _ = update(x, P, current[k], R)
        out["x"][k], out["P"][k], out["y"][k], out["S"][k] = x, P, y, S
        out["nis"][k] = normalised_innovation_squared(y, S)
        out["log_likelihood"][k] = log_likelihood(y, S)
    return ReferenceRun(**out)
