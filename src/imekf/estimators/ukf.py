"""Unscented Kalman Filter for rotor speed and rotor flux, on the paper's model.

The same state, input, measurement and discrete model as the paper's EKF
(:mod:`.ekf_kernel`): x = [i_sa, i_sb, psi_ra, psi_rb, omega_r] (A, A, Wb, Wb,
electrical rad/s), u = [u_sa, u_sb] (V) held over [t_k, t_k+1), z = the two
stator currents (A), f(x, u) the prediction of :func:`~.filter_model.zoh_model` or
:func:`~.filter_model.euler_model` (by the EKF's discretization code; the Jacobian
they return is not used) and h(x) = (x[0], x[1]). Process and measurement noise are
additive, Q per step and R per sample as in :class:`~.ekf.EkfConfig`.

The scaled unscented transform with Van der Merwe's sigma points
----------------------------------------------------------------------
References: E. A. Wan and R. van der Merwe, "The unscented Kalman filter for
nonlinear estimation", Proc. IEEE AS-SPCC Symposium, 2000, pp. 153-158; R. van der
Merwe, "Sigma-Point Kalman Filters for Probabilistic Inference in Dynamic
State-Space Models", PhD thesis, OGI School of Science & Engineering, Oregon Health
& Science University, 2004 (section 3.2.2, the scaled unscented transform; Algorithm
8, the UKF with additive noise).

For a mean x and covariance P of n states, with lambda = alpha^2 (n + kappa) - n,
the 2n + 1 sigma points are

    chi_0 = x,  chi_i = x + s_i,  chi_{n+i} = x - s_i   (i = 1 .. n),

s_i the i-th column of the lower Cholesky factor L of (n + lambda) P, L L^T =
(n + lambda) P (the rows of the upper factor U = L^T, U^T U = (n + lambda) P, which
filterpy's ``MerweScaledSigmaPoints`` takes from ``scipy.linalg.cholesky``, are the
same vectors), and the weights

    Wm_0 = lambda / (n + lambda),  Wc_0 = Wm_0 + 1 - alpha^2 + beta,
    Wm_i = Wc_i = 1 / (2 (n + lambda))   (i = 1 .. 2n).

A set of points Y_i = g(chi_i) has the unscented mean y = sum Wm_i Y_i and
covariance sum Wc_i (Y_i - y)(Y_i - y)^T; for g the identity they are x and P
exactly (in exact arithmetic; tested).

One step, from the posterior (x, P) at t_k to the posterior at t_k+1
----------------------------------------------------------------------
Prediction (:func:`ukf_predict`), with the voltage over [t_k, t_k+1):

    chi = sigma points of (x, P),  chi_f,i = f(chi_i, u_k),
    x~ = sum Wm_i chi_f,i,  P~ = sum Wc_i (chi_f,i - x~)(chi_f,i - x~)^T + Q.

Correction (:func:`ukf_update`), with the current z sampled at t_k+1: the sigma
points are drawn again from (x~, P~), so that they carry Q (Van der Merwe's
Algorithm 8 and filterpy 2.0's ``UnscentedKalmanFilter.predict``, which redraws them
after the transform; filterpy 1.4.5 passes the propagated points to h instead), then

    Z_i = h(chi_i),  z^ = sum Wm_i Z_i,
    S = sum Wc_i (Z_i - z^)(Z_i - z^)^T + R,
    Pxz = sum Wc_i (chi_i - x~)(Z_i - z^)^T,  K = Pxz S^-1,
    y = z - z^,  x = x~ + K y,  P = P~ - K S K^T,

with K S K^T computed as Pxz K^T (equal in exact arithmetic, K S = Pxz) and only its
lower triangle, mirrored: P is symmetric by construction. S^-1 is applied through
the Cholesky factor of S, whose failure (S not positive definite) is
:data:`~.status.INNOVATION_SINGULAR`.

How it is computed
------------------
Every function is compiled (:func:`imekf.precompiled.njit`) and runs as plain
Python under ``NUMBA_DISABLE_JIT=1``; none allocates: every work array is a field of
:class:`UkfBuffers` (sized by :func:`ukf_buffers` from the number of states, nothing
fixed at 5 but the motor model, :func:`propagate`), the weights are arrays the caller
makes once (:meth:`UkfSettings.weights`). A step returns a status code of
:mod:`.status` instead of raising: :data:`~.status.NOT_POSITIVE_DEFINITE` when a
covariance has no Cholesky factor, :data:`~.status.NOT_FINITE` when a value is not
finite. Each step factors three matrices of n x n: (n + lambda) P and
(n + lambda) P~ for the sigma points, and the posterior P for its health check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from imekf.errors import ParameterError
from imekf.estimators.ekf import EkfConfig, EstimateResult, prepare_record, run_in_chunks
from imekf.estimators.filter_model import filter_constants, model
from imekf.estimators.linalg import cholesky_lower
from imekf.estimators.status import INNOVATION_SINGULAR, NOT_FINITE, NOT_POSITIVE_DEFINITE, OK
from imekf.motor.parameters import MotorParameters
from imekf.precompiled import njit

UKF = 30
"""Kernel code of the UKF in the estimator registry."""
N_STATES = 5
"""States of the paper's model: [i_sa, i_sb, psi_ra, psi_rb, omega_r]."""
N_MEASUREMENTS = 2
"""Measured quantities: the stator currents i_sa, i_sb."""

DEFAULT_ALPHA = 1.0
"""Spread of the sigma points (see :class:`UkfSettings`)."""
DEFAULT_BETA = 2.0
"""Prior knowledge of the distribution: 2 is optimal for a Gaussian prior."""
DEFAULT_KAPPA = 0.0
"""Secondary scaling (see :class:`UkfSettings`)."""


@dataclass(frozen=True)
class UkfSettings:
    """Parameters of Van der Merwe's scaled sigma points (module docstring).

    Parameters
    ----------
    alpha : float
        Spread of the sigma points around the mean, 0 < alpha <= 1 (dimensionless):
        they lie at sqrt(n + lambda) = alpha sqrt(n + kappa) standard deviations.
        Default 1: the points at sqrt(5) = 2.24 standard deviations, all covariance
        weights positive (Wc_0 = 2, Wc_i = 0.1), so that P~ is a sum of positive
        semi-definite terms plus Q. The literature's usual 1e-3 (Wan and van der
        Merwe 2000) gives Wm_0 = -999 999 and Wc_0 = -999 996 against 2n weights
        of 100 000 for n = 5: the unscented means and covariances are then
        differences of terms a million times larger than the result, which costs six
        digits of each. Measured against filterpy on the test record (3000 samples
        of the 2.2 kW motor through a load step, tests/estimators/test_ukf.py): at
        alpha = 1e-3 the two differ by up to 9e-9 (ZOH) and 4e-8 (Euler) of a
        state's range, their rounding errors and not the filter; at alpha = 1 by
        3e-14 and 6e-13. The covariance stayed positive definite at both (its
        Cholesky factor exists at every row) and the speed estimates agree to
        1e-3 rpm, so the small alpha buys nothing here: the model is linear in the
        currents and fluxes for a frozen speed and bilinear in speed and flux, so a
        wide spread samples no nonlinearity that a small one would avoid.
    beta : float
        Weight of the centre point in the covariance, >= 0 (dimensionless). Default
        2, optimal for a Gaussian prior (Van der Merwe 2004, section 3.2.2: it
        matches the fourth-order term of the covariance's Taylor series).
    kappa : float
        Secondary scaling (dimensionless), n + kappa > 0 required. Default 0, Van
        der Merwe's choice for the scaled transform: with alpha = 1 it puts the centre
        point's mean weight at 0 and every mean weight at >= 0 (the mean a convex
        combination of the points). Julier's 3 - n (-2 here) matches the Gaussian's
        fourth moment along each axis at alpha = 1, but at the price of a negative
        centre weight (Wm_0 = -2/3); it is accepted.
    """

    alpha: float = DEFAULT_ALPHA
    beta: float = DEFAULT_BETA
    kappa: float = DEFAULT_KAPPA

    def __post_init__(self) -> None:
        for name in ("alpha", "beta", "kappa"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ParameterError(f"ukf.{name} must be a finite number, got {value!r}")
            object.__setattr__(self, name, float(value))
        if not 0.0 < self.alpha <= 1.0:
            raise ParameterError(f"ukf.alpha must be in (0, 1], got {self.alpha!r}")
        if self.beta < 0.0:
            raise ParameterError(f"ukf.beta must be >= 0, got {self.beta!r}")

    def weights(self, n_states: int = N_STATES) -> tuple[np.ndarray, np.ndarray, float]:
        """(Wm, Wc, n + lambda) for ``n_states`` states (:func:`merwe_weights`).

        Raises
        ------
        ParameterError
            If n + kappa <= 0 (no sigma points: n + lambda = alpha^2 (n + kappa)).
        """
        n = int(n_states)
        if n < 1 or n + self.kappa <= 0.0:
            raise ParameterError(f"ukf.kappa = {self.kappa!r} needs n + kappa > 0 "
                                 f"(n = {n} states)")
        Wm = np.empty(2 * n + 1)
        Wc = np.empty(2 * n + 1)
        spread = merwe_weights(n, self.alpha, self.beta, self.kappa, Wm, Wc)
        return Wm, Wc, spread


class UkfBuffers(NamedTuple):
    """The work arrays of a UKF step of n states and m measurements (:func:`ukf_buffers`).

    Attributes
    ----------
    sigmas : ndarray, shape (2n + 1, n)
        Sigma points chi drawn from a mean and covariance (the posterior in the
        prediction, the prior in the correction); units of the state.
    sigmas_f : ndarray, shape (2n + 1, n)
        The points propagated through the model, f(chi_i, u).
    sigmas_h : ndarray, shape (2n + 1, m)
        Predicted measurements h(chi_i), A.
    scaled_covariance : ndarray, shape (n, n)
        (n + lambda) P, the matrix factored for the sigma points (lower triangle).
    cholesky : ndarray, shape (n, n)
        Its lower Cholesky factor L; also the factor of the posterior P in the health
        check.
    z_pred : ndarray, shape (m,)
        Predicted measurement z^ = sum Wm_i h(chi_i), A.
    S : ndarray, shape (m, m)
        Innovation covariance, A^2.
    S_cholesky : ndarray, shape (m, m)
        Lower Cholesky factor of S, A.
    Pxz : ndarray, shape (n, m)
        Cross covariance of state and measurement.
    K : ndarray, shape (n, m)
        Kalman gain.
    y : ndarray, shape (m,)
        The residual z - z^ of the record loop's last correction, A
        (:func:`run_ukf_sequence`).
    """

    sigmas: np.ndarray
    sigmas_f: np.ndarray
    sigmas_h: np.ndarray
    scaled_covariance: np.ndarray
    cholesky: np.ndarray
    z_pred: np.ndarray
    S: np.ndarray
    S_cholesky: np.ndarray
    Pxz: np.ndarray
    K: np.ndarray
    y: np.ndarray


def ukf_buffers_size(n: int, m: int) -> int:
    """Floats of the one array that holds a :class:`UkfBuffers` (:func:`ukf_views`)."""
    points = 2 * n + 1
    return 2 * points * n + points * m + 2 * n * n + 2 * m + 2 * m * m + 2 * n * m


@njit(cache=True)
def ukf_views(arena, n, m):
    """The :class:`UkfBuffers` of ``n`` states and ``m`` measurements as views of one
    float array of :func:`ukf_buffers_size` entries."""
    points = 2 * n + 1
    a1 = points * n
    a2 = a1 + points * n
    a3 = a2 + points * m
    a4 = a3 + n * n
    a5 = a4 + n * n
    a6 = a5 + m
    a7 = a6 + m * m
    a8 = a7 + m * m
    a9 = a8 + n * m
    a10 = a9 + n * m
    a11 = a10 + m
    return UkfBuffers(arena[:a1].reshape((points, n)), arena[a1:a2].reshape((points, n)),
                      arena[a2:a3].reshape((points, m)), arena[a3:a4].reshape((n, n)),
                      arena[a4:a5].reshape((n, n)), arena[a5:a6], arena[a6:a7].reshape((m, m)),
                      arena[a7:a8].reshape((m, m)), arena[a8:a9].reshape((n, m)),
                      arena[a9:a10].reshape((n, m)), arena[a10:a11])


def ukf_buffers(n_states: int = N_STATES, n_measurements: int = N_MEASUREMENTS) -> UkfBuffers:
    """Zeroed :class:`UkfBuffers` for ``n_states`` states and ``n_measurements``
    measurements, in an array of their own."""
    n, m = int(n_states), int(n_measurements)
    return ukf_views(np.zeros(ukf_buffers_size(n, m)), n, m)


@njit(cache=True)
def merwe_weights(n, alpha, beta, kappa, Wm, Wc):
    """Van der Merwe's weights of the 2n + 1 scaled sigma points (module docstring).

    Parameters
    ----------
    n : int
        Number of states.
    alpha, beta, kappa : float
        :class:`UkfSettings` (dimensionless); n + kappa > 0.
    Wm, Wc : ndarray, shape (2n + 1,)
        Output: the weights of the mean and of the covariance.

    Returns
    -------
    float
        n + lambda = alpha^2 (n + kappa), the factor of P whose Cholesky factor's
        columns are the points' offsets.
    """
    lam = alpha * alpha * (n + kappa) - n
    spread = n + lam
    w = 0.5 / spread
    for i in range(2 * n + 1):
        Wm[i] = w
        Wc[i] = w
    Wm[0] = lam / spread
    Wc[0] = lam / spread + (1.0 - alpha * alpha + beta)
    return spread


@njit(cache=True)
def is_finite(x, P):
    """Are every entry of x (n,) and P (n, n) finite?"""
    total = 0.0
    n = x.shape[0]
    for i in range(n):
        total += x[i]
        for j in range(n):
            total += P[i, j]
    return math.isfinite(total * 0.0)


@njit(cache=True)
def failure_code(x, P):
    """The status of an (x, P) whose covariance has no Cholesky factor:
    :data:`NOT_FINITE` if an entry is not finite, else :data:`NOT_POSITIVE_DEFINITE`."""
    return NOT_POSITIVE_DEFINITE if is_finite(x, P) else NOT_FINITE


@njit(cache=True)
def sigma_points(x, P, spread, scaled_covariance, cholesky, sigmas):
    """Van der Merwe's 2n + 1 sigma points of (x, P).

    Parameters
    ----------
    x : ndarray, shape (n,)
        Mean (units of the state).
    P : ndarray, shape (n, n)
        Covariance, symmetric (its lower triangle is read).
    spread : float
        n + lambda (:func:`merwe_weights`).
    scaled_covariance, cholesky : ndarray, shape (n, n)
        Work: (n + lambda) P and its lower Cholesky factor L.
    sigmas : ndarray, shape (2n + 1, n)
        Output: x, then x + column i of L (i = 0 .. n-1), then x - column i of L.

    Returns
    -------
    bool
        False if (n + lambda) P is not positive definite (or not finite): then
        ``sigmas`` is not written.
    """
    n = x.shape[0]
    for i in range(n):
        for j in range(i + 1):
            scaled_covariance[i, j] = spread * P[i, j]
    if not cholesky_lower(scaled_covariance, n, cholesky):
        return False
    for j in range(n):
        sigmas[0, j] = x[j]
    for i in range(n):
        for j in range(n):
            offset = cholesky[j, i] if j >= i else 0.0  # column i of L
            sigmas[1 + i, j] = x[j] + offset
            sigmas[1 + n + i, j] = x[j] - offset
    return True


@njit(cache=True)
def unscented_mean(points, Wm, mean):
    """mean[j] = sum_i Wm[i] points[i, j].

    Parameters
    ----------
    points : ndarray, shape (2n + 1, d)
    Wm : ndarray, shape (2n + 1,)
    mean : ndarray, shape (d,)
        Output.
    """
    for j in range(points.shape[1]):
        acc = 0.0
        for i in range(points.shape[0]):
            acc += Wm[i] * points[i, j]
        mean[j] = acc


@njit(cache=True)
def unscented_covariance(points, mean, Wc, noise, covariance):
    """covariance = sum_i Wc[i] (points_i - mean)(points_i - mean)^T + noise, symmetric.

    Parameters
    ----------
    points : ndarray, shape (2n + 1, d)
    mean : ndarray, shape (d,)
    Wc : ndarray, shape (2n + 1,)
    noise : ndarray, shape (d, d)
        Additive noise covariance (Q or R; its lower triangle is read).
    covariance : ndarray, shape (d, d)
        Output: the lower triangle computed, the upper its mirror.
    """
    d = points.shape[1]
    for a in range(d):
        for b in range(a + 1):
            acc = 0.0
            for i in range(points.shape[0]):
                acc += Wc[i] * (points[i, a] - mean[a]) * (points[i, b] - mean[b])
            acc += noise[a, b]
            covariance[a, b] = acc
            covariance[b, a] = acc


@njit(cache=True)
def cross_covariance(points_x, mean_x, points_z, mean_z, Wc, Pxz):
    """Pxz = sum_i Wc[i] (points_x_i - mean_x)(points_z_i - mean_z)^T.

    Parameters
    ----------
    points_x : ndarray, shape (2n + 1, n)
    mean_x : ndarray, shape (n,)
    points_z : ndarray, shape (2n + 1, m)
    mean_z : ndarray, shape (m,)
    Wc : ndarray, shape (2n + 1,)
    Pxz : ndarray, shape (n, m)
        Output.
    """
    for a in range(points_x.shape[1]):
        for b in range(points_z.shape[1]):
            acc = 0.0
            for i in range(points_x.shape[0]):
                acc += Wc[i] * (points_x[i, a] - mean_x[a]) * (points_z[i, b] - mean_z[b])
            Pxz[a, b] = acc


@njit(cache=True)
def propagate(sigmas, u_sa, u_sb, constants, sample_period, discretization, sigmas_f):
    """sigmas_f[i] = f(sigmas[i], u): the paper's model over one period (5 states).

    Parameters
    ----------
    sigmas : ndarray, shape (11, 5)
        Points [i_sa, i_sb, psi_ra, psi_rb, omega_r] at t_k (A, Wb, electrical rad/s).
    u_sa, u_sb : float
        Stator voltage over [t_k, t_k+1), V.
    constants : tuple of float
        :func:`~.filter_model.filter_constants` of the motor parameters and T.
    sample_period : float
        T, s.
    discretization : int
        :data:`~.filter_model.ZOH` or :data:`~.filter_model.EULER`.
    sigmas_f : ndarray, shape (11, 5)
        Output: the points at t_k+1 (the prediction of :func:`~.filter_model.model`;
        its Jacobian is not used).
    """
    for i in range(sigmas.shape[0]):
        point = (sigmas[i, 0], sigmas[i, 1], sigmas[i, 2], sigmas[i, 3], sigmas[i, 4])
        prediction, _ = model(discretization, point, u_sa, u_sb, constants, sample_period)
        for j in range(N_STATES):
            sigmas_f[i, j] = prediction[j]


@njit(cache=True)
def measure(sigmas, sigmas_h):
    """sigmas_h[i] = h(sigmas[i]) = the stator currents (states 0 and 1), A."""
    for i in range(sigmas.shape[0]):
        sigmas_h[i, 0] = sigmas[i, 0]
        sigmas_h[i, 1] = sigmas[i, 1]


@njit(cache=True)
def ukf_predict(x, P, u_sa, u_sb, Q, constants, sample_period, discretization, Wm, Wc,
                spread, buffers):
    """The prediction from t_k to t_k+1 in place: (x, P) become (x~, P~).

    Parameters
    ----------
    x : ndarray, shape (5,)
        Posterior at t_k (A, Wb, electrical rad/s); becomes the prior at t_k+1.
    P : ndarray, shape (5, 5)
        Its covariance, symmetric; becomes the prior's (symmetric).
    u_sa, u_sb : float
        Voltage over [t_k, t_k+1), V.
    Q : ndarray, shape (5, 5)
        Process noise covariance per step (A^2, Wb^2, (rad/s)^2), symmetric.
    constants, sample_period, discretization
        As :func:`propagate`.
    Wm, Wc : ndarray, shape (11,)
        Weights (:func:`merwe_weights`).
    spread : float
        n + lambda.
    buffers : UkfBuffers
        Work arrays; ``sigmas`` and ``sigmas_f`` hold the points afterwards.

    Returns
    -------
    int
        :data:`OK`, or :func:`failure_code` of (x, P) when (n + lambda) P has no
        Cholesky factor: then x and P are left as they were.
    """
    if not sigma_points(x, P, spread, buffers.scaled_covariance, buffers.cholesky,
                        buffers.sigmas):
        return failure_code(x, P)
    propagate(buffers.sigmas, u_sa, u_sb, constants, sample_period, discretization,
              buffers.sigmas_f)
    unscented_mean(buffers.sigmas_f, Wm, x)
    unscented_covariance(buffers.sigmas_f, x, Wc, Q, P)
    return OK


@njit(cache=True)
def cholesky_solve_rows(L, m, B, X):
    """X = B A^-1 for A = L L^T (m x m, L lower), row by row (A symmetric: each row
    x of X solves A x^T = b^T), forward then back substitution.

    Parameters
    ----------
    L : ndarray, shape (m, m)
        Lower Cholesky factor of A.
    m : int
    B : ndarray, shape (n, m)
    X : ndarray, shape (n, m)
        Output (may not be B).
    """
    for r in range(B.shape[0]):
        for i in range(m):  # L w = b
            v = B[r, i]
            for k in range(i):
                v -= L[i, k] * X[r, k]
            X[r, i] = v / L[i, i]
        for i in range(m - 1, -1, -1):  # L^T x = w
            v = X[r, i]
            for k in range(i + 1, m):
                v -= L[k, i] * X[r, k]
            X[r, i] = v / L[i, i]


@njit(cache=True)
def ukf_update(x, P, z_sa, z_sb, R, Wm, Wc, spread, buffers, innovation):
    """The correction with the stator current at t_k+1, in place: (x~, P~) become (x, P).

    Parameters
    ----------
    x : ndarray, shape (n,)
        Prior state (A, Wb, electrical rad/s); becomes the posterior.
    P : ndarray, shape (n, n)
        Prior covariance, symmetric; becomes the posterior's, P~ - K S K^T
        (symmetric by construction).
    z_sa, z_sb : float
        Measured stator current alpha, beta, A.
    R : ndarray, shape (2, 2)
        Measurement noise covariance, A^2, symmetric.
    Wm, Wc : ndarray, shape (2n + 1,)
        Weights (:func:`merwe_weights`).
    spread : float
        n + lambda.
    buffers : UkfBuffers
        Work arrays.
    innovation : ndarray, shape (2,)
        Output: the residual y = z - z^, A.

    Returns
    -------
    int
        :data:`OK`; :func:`failure_code` of the prior if (n + lambda) P~ has no
        Cholesky factor; :data:`INNOVATION_SINGULAR` if S is not positive definite
        (in both cases x, P and ``innovation`` are left as they were); or
        :func:`failure_code` of the posterior if it is not finite or P is not
        positive definite (x and P hold it).
    """
    n = x.shape[0]
    m = N_MEASUREMENTS
    b = buffers
    if not sigma_points(x, P, spread, b.scaled_covariance, b.cholesky, b.sigmas):
        return failure_code(x, P)
    measure(b.sigmas, b.sigmas_h)
    unscented_mean(b.sigmas_h, Wm, b.z_pred)
    unscented_covariance(b.sigmas_h, b.z_pred, Wc, R, b.S)
    if not cholesky_lower(b.S, m, b.S_cholesky):
        return INNOVATION_SINGULAR
    cross_covariance(b.sigmas, x, b.sigmas_h, b.z_pred, Wc, b.Pxz)
    cholesky_solve_rows(b.S_cholesky, m, b.Pxz, b.K)  # K = Pxz S^-1
    z_sa = z_sa - b.z_pred[0]
    z_sb = z_sb - b.z_pred[1]
    innovation[0] = z_sa
    innovation[1] = z_sb
    for i in range(n):
        x[i] += b.K[i, 0] * z_sa + b.K[i, 1] * z_sb
    # P - K S K^T = P - Pxz K^T, lower triangle mirrored
    for i in range(n):
        for j in range(i + 1):
            acc = P[i, j]
            for a in range(m):
                acc -= b.Pxz[i, a] * b.K[j, a]
            P[i, j] = acc
            P[j, i] = acc
    if not cholesky_lower(P, n, b.cholesky):
        return failure_code(x, P)
    return OK if is_finite(x, P) else NOT_FINITE


@njit(cache=True)
def ukf_step(x, P, u_sa, u_sb, z_sa, z_sb, Q, R, constants, sample_period, discretization,
             Wm, Wc, spread, buffers, innovation):
    """One UKF step in place: predict over [t_k, t_k+1) with u_k, correct with z_k+1.

    Parameters
    ----------
    x : ndarray, shape (5,)
        Posterior at t_k [i_sa, i_sb, psi_ra, psi_rb, omega_r] (A, Wb, electrical
        rad/s); becomes the one at t_k+1.
    P : ndarray, shape (5, 5)
        Its covariance (symmetric); updated (symmetric).
    u_sa, u_sb : float
        Voltage applied over [t_k, t_k+1), V.
    z_sa, z_sb : float
        Stator current sampled at t_k+1, A.
    Q : ndarray, shape (5, 5)
        Process noise covariance per step (A^2, Wb^2, (rad/s)^2), symmetric.
    R : ndarray, shape (2, 2)
        Measurement noise covariance, A^2, symmetric.
    constants : tuple of float
        :func:`~.filter_model.filter_constants` of the packed motor parameters and
        ``sample_period``.
    sample_period : float
        T, s.
    discretization : int
        :data:`~.filter_model.EULER` or :data:`~.filter_model.ZOH`.
    Wm, Wc : ndarray, shape (11,)
        Weights (:meth:`UkfSettings.weights`).
    spread : float
        n + lambda (:meth:`UkfSettings.weights`).
    buffers : UkfBuffers
        Work arrays (:func:`ukf_buffers`).
    innovation : ndarray, shape (2,)
        Output: measured minus predicted current, A.

    Returns
    -------
    int
        :data:`OK` or the code of the failure found (:func:`ukf_predict`,
        :func:`ukf_update`). A failed prediction leaves x and P as they were, a
        singular S leaves the prediction.
    """
    status = ukf_predict(x, P, u_sa, u_sb, Q, constants, sample_period, discretization,
                         Wm, Wc, spread, buffers)
    if status != OK:
        return status
    return ukf_update(x, P, z_sa, z_sb, R, Wm, Wc, spread, buffers, innovation)


@njit(cache=True)
def run_ukf_sequence(x, P, stator_voltage, stator_current, Q, R, params, sample_period,
                     discretization, start, stop, Wm, Wc, spread, buffers, states,
                     covariance_diagonal, innovations):
    """Run the UKF over rows [start, stop) of a record, x and P updated in place.

    The rows are timed as in :func:`~.ekf_kernel.run_sequence`: row k of the record
    holds the current sampled at t_k and the voltage applied over [t_k, t_k+1);
    output row k is the posterior at t_k: for k > 0 predicted from row k-1 with
    voltage k-1 and corrected with current k (:func:`ukf_step`); for k = 0 (when
    ``start`` is 0) the given x, P corrected with current 0 (:func:`ukf_update`).
    Calls with consecutive ranges continue where the previous one stopped.

    Parameters
    ----------
    x, P : ndarray, shapes (5,) and (5, 5)
        Estimate and covariance before row ``start`` (A, Wb, electrical rad/s);
        updated in place (on a failure, as :func:`ukf_step` leaves them).
    stator_voltage, stator_current : ndarray, shape (N, 2)
        The record, V and A.
    Q, R : ndarray, shapes (5, 5) and (2, 2)
        Process noise per step and measurement noise covariances (symmetric).
    params : ndarray
        Packed motor parameters (:meth:`MotorParameters.pack`).
    sample_period : float
        T, s.
    discretization : int
        Filter model code.
    start, stop : int
        Rows to run.
    Wm, Wc : ndarray, shape (11,)
        Weights; ``spread`` n + lambda (:meth:`UkfSettings.weights`).
    buffers : UkfBuffers
        Work arrays (:func:`ukf_buffers`).
    states, covariance_diagonal : ndarray, shape (N, 5)
        Outputs per row: the posterior and the diagonal of its P.
    innovations : ndarray, shape (N, 2)
        Output per row: the residual, A.

    Returns
    -------
    (int, int)
        (status, row): :data:`OK` and -1 on success, else the failure code and the
        row where it happened (rows from it on are left unwritten).
    """
    constants = filter_constants(params, sample_period)
    innovation = buffers.y
    status = OK
    failed_at = -1
    for k in range(start, stop):
        if k > 0:
            status = ukf_step(x, P, stator_voltage[k - 1, 0], stator_voltage[k - 1, 1],
                              stator_current[k, 0], stator_current[k, 1], Q, R, constants,
                              sample_period, discretization, Wm, Wc, spread, buffers,
                              innovation)
        else:
            status = ukf_update(x, P, stator_current[0, 0], stator_current[0, 1], R, Wm, Wc,
                                spread, buffers, innovation)
        if status != OK:
            failed_at = k
            break
        for j in range(N_STATES):
            states[k, j] = x[j]
            covariance_diagonal[k, j] = P[j, j]
        innovations[k, 0] = innovation[0]
        innovations[k, 1] = innovation[1]
    return status, failed_at


def run_ukf(motor: MotorParameters, stator_voltage: np.ndarray, stator_current: np.ndarray,
            config: EkfConfig | None = None, settings: UkfSettings | None = None,
            time: np.ndarray | None = None) -> EstimateResult:
    """Estimate speed and rotor flux over a whole record with the UKF (compiled).

    Parameters
    ----------
    motor : MotorParameters
        The filter's model of the motor.
    stator_voltage : array_like, shape (N, 2)
        Alpha-beta voltage, V; row k is applied over [t_k, t_k+1).
    stator_current : array_like, shape (N, 2)
        Alpha-beta current sampled at t_k, A.
    config : EkfConfig, optional
        Q (:attr:`~.ekf.EkfConfig.process_noise`), R, x0, P0, T and the
        discretization, as for the EKF; its defaults if omitted. The ZOH reuse
        tolerance and the acceleration rule of the speed noise do not apply.
    settings : UkfSettings, optional
        The sigma points' alpha, beta, kappa; :class:`UkfSettings` defaults if omitted.
    time : array_like, shape (N,), optional
        Sample instants, s; k T by default.

    Returns
    -------
    EstimateResult
        Row 0 is the initial state corrected with the current at t_0;
        ``estimator`` is ``"ukf"``; no innovation diagnostics (``nis`` None).

    Raises
    ------
    DivergenceError
        With the row and time where the filter failed.
    """
    config = EkfConfig() if config is None else config
    settings = UkfSettings() if settings is None else settings
    voltage, current, T, t = prepare_record(stator_voltage, stator_current, config, time)
    n = len(t)
    states = np.empty((n, N_STATES))
    diag = np.empty((n, N_STATES))
    innovations = np.empty((n, N_MEASUREMENTS))
    x = np.array(config.initial_state, dtype=np.float64)
    P = np.ascontiguousarray(config.initial_covariance_matrix, dtype=np.float64)
    Q = np.ascontiguousarray(config.process_noise, dtype=np.float64)
    R = np.ascontiguousarray(config.measurement_covariance, dtype=np.float64)
    Wm, Wc, spread = settings.weights(N_STATES)
    buffers = ukf_buffers(N_STATES, N_MEASUREMENTS)
    params = motor.pack()
    run_in_chunks(lambda start, stop: run_ukf_sequence(
        x, P, voltage, current, Q, R, params, T, config.discretization_code, start, stop,
        Wm, Wc, spread, buffers, states, diag, innovations), t, "UKF", None)
    return EstimateResult.from_rows(t, states, diag, innovations, motor, config, estimator="ukf")
