"""The saturation-aware EKF (``ekf-sat``): the paper's 5-state filter whose model uses
the motor's saturation curve.

On a motor with a saturation curve (:class:`~imekf.motor.parameters.SaturationCurve`,
inverse-Gamma circuit) the continuous model is the linear one with
L_m = L_r = L_M(|psi_r|) and L_s = L_sigma + L_M(|psi_r|) (:mod:`imekf.motor.model`,
"Magnetic saturation"; exact in the states (i_s, psi_r)). The filter's discrete model
takes the magnetizing inductance from the posterior flux estimate of each step,
L = L_M(|psi^_r|), and holds it over the period, as the speed is held: the prediction
is the zero-order-hold model (:func:`imekf.estimators.filter_model.zoh_model`) of the
machine at that inductance,

    x~ = f_ZOH(x^, u; L_M(|psi^_r|)).

Its Jacobian is the ZOH model's plus the chain rule through the curve,

    F = df/dx |_L + (df/dL) (dL_M/dpsi) (psi_r^T / |psi_r|)   (columns of psi_ra, psi_rb),

with dL_M/dpsi analytic (:func:`imekf.motor.model.magnetizing_inductance_slope`) and
df/dL a central difference of the ZOH model (relative step 1e-6), as the rotor-
resistance column of :mod:`.variants`. On a motor without a curve L_M is the constant
L_m, the chain-rule term is zero and the filter is the paper's (through the general
recursion). The recursion is the kernel's general form
(:func:`~.ekf_kernel.covariance_predict`, :func:`~.ekf_kernel.joseph_update`); every
buffer is a slice of the :class:`~.registry.Workspace`.
"""

from __future__ import annotations

import math

from imekf.estimators.ekf_kernel import (
    covariance_predict,
    general_status,
    joseph_update,
    kalman_views,
)
from imekf.estimators.filter_model import filter_constants, zoh_prediction
from imekf.estimators.status import OK
from imekf.motor.model import magnetizing_inductance_slope, saturated_parameters
from imekf.motor.parameters import LM, LR, LS
from imekf.precompiled import njit

EKF_SAT = 20
"""Kernel code of the saturation-aware EKF."""
N_SAT_STATES = 5
MEASURED = (0, 1)
"""States the measurements observe: i_sa, i_sb."""
INDUCTANCE_STEP = 1e-6
"""Relative step of the central difference df/dL, dimensionless."""


@njit(cache=True)
def _with_inductance(local, l_sigma, inductance):
    local[LM] = inductance
    local[LR] = inductance
    local[LS] = l_sigma + inductance


@njit(cache=True)
def saturated_predict(x, u_sa, u_sb, params, T, x_pred, F, local):
    """The saturation-aware ZOH prediction of x[:5] into x_pred[:5], its Jacobian in F[:5, :5].

    Parameters
    ----------
    x : ndarray
        Posterior [i_sa, i_sb, psi_ra, psi_rb, omega_r] (A, Wb, electrical rad/s).
    u_sa, u_sb : float
        Voltage applied over the period, V.
    params : ndarray
        Packed motor parameters with the saturation curve.
    T : float
        Sample period, s.
    x_pred : ndarray
        Output, >= 5 entries.
    F : ndarray
        Output, >= 5 x 5.
    local : ndarray
        Scratch for the packed parameters at the saturated inductance (>= N_PACKED).
    """
    flux = math.hypot(x[2], x[3])
    saturated_parameters(flux, params, local)
    saturated_zoh_prediction(x, u_sa, u_sb, local, magnetizing_inductance_slope(flux, params),
                             T, x_pred, F)


@njit(cache=True)
def saturated_zoh_prediction(x, u_sa, u_sb, local, slope, T, x_pred, F):
    """:func:`saturated_predict` from the parameters at the flux of x: ``local`` (its
    :func:`~imekf.motor.model.saturated_parameters`, with any resistances replaced) and
    ``slope`` = dL_M/d|psi_r| there (H/Wb; 0 without a curve). F[:5, :5] is written
    (speed frozen: F[4] = [0 0 0 0 1]), the rest of F is left; ``local`` is used as scratch
    and restored."""
    flux = math.hypot(x[2], x[3])
    x5 = (x[0], x[1], x[2], x[3], x[4])
    prediction, rows = zoh_prediction(x5, u_sa, u_sb, filter_constants(local, T), T)
    for i in range(5):
        x_pred[i] = prediction[i]
        for j in range(5):
            F[i, j] = 0.0
    for i in range(4):
        for j in range(5):
            F[i, j] = rows[5 * i + j]
    F[4, 4] = 1.0
    if slope != 0.0 and flux > 0.0:
        inductance = local[LM]
        l_sigma = local[LS] - inductance
        h = INDUCTANCE_STEP * inductance
        _with_inductance(local, l_sigma, inductance + h)
        up, _ = zoh_prediction(x5, u_sa, u_sb, filter_constants(local, T), T)
        _with_inductance(local, l_sigma, inductance - h)
        down, _ = zoh_prediction(x5, u_sa, u_sb, filter_constants(local, T), T)
        _with_inductance(local, l_sigma, inductance)
        scale = slope / (2.0 * h * flux)
        for i in range(4):
            d = (up[i] - down[i]) * scale  # (df_i/dL) (dL/dpsi) / |psi|
            F[i, 2] += d * x[2]
            F[i, 3] += d * x[3]


@njit(cache=True)
def saturation_step(ws, u_sa, u_sb, z_sa, z_sb, params, T):
    """One step of ``ekf-sat``: predict over [t_k, t_k+1) with u, correct at t_k+1.

    Parameters
    ----------
    ws : Workspace
        The estimator's arrays (state and covariance in their 5 x 5 corner, updated;
        Q, R of the currents; the named work arrays; the innovation, output).
    u_sa, u_sb : float
        Voltage applied over the period, V.
    z_sa, z_sb : float
        Stator current at its end, A.
    params : ndarray
        Packed motor parameters (with the saturation curve, if any).
    T : float
        Sample period, s.

    Returns
    -------
    int
        A code of :mod:`imekf.estimators.status`.
    """
    n = N_SAT_STATES
    x = ws.state
    P = ws.covariance
    work = kalman_views(ws.work, P.shape[0], ws.measurement_noise.shape[0], x.shape[0])
    F = work.jacobian
    x_pred = work.predicted
    saturated_predict(x, u_sa, u_sb, params, T, x_pred, F, work.parameters)
    for i in range(n):
        x[i] = x_pred[i]
    covariance_predict(n, F, P, ws.process_noise, work)
    z = work.measurement
    z[0] = z_sa
    z[1] = z_sb
    status = joseph_update(n, x, P, z, MEASURED, 2, ws.measurement_noise, work,
                           ws.innovation)
    if status != OK:
        return status
    return general_status(n, x, P, work)
