"""Extended EKF variants beside the paper's 5-state filter.

All share the state layout of the paper's filter in their first five entries,
``x = [i_sa, i_sb, psi_ra, psi_rb, omega_r, extra]``, so a controller reads the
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
``ekf-rs`` (:data:`EKF_RS`)
    the stator resistance R_s (ohm) as a random walk, currents only. Observable in
    steady state: the stator impedance at the stator frequency gives two real
    equations, and R_s and the rotor branch (R_r / slip) are its two unknowns. The
    resistance as an EKF state is the approach of the braided EKF of Barut, Bogosyan
    and Gokasan ("Experimental evaluation of braided EKF for sensorless control of
    induction motors", IEEE Trans. Ind. Electron. 55(2), 2008), which alternates two
    filters, one with R_s and one with R_r.
``ekf-rs-rr`` (:data:`EKF_RS_RR`)
    R_s (entry 5) and R_r (entry 6), currents only, in one 7-state filter. R_r is
    separable from the speed only when the flux changes (the rotor time constant then
    shows in the stator quantities): the drive's flux-reference injection
    (``DriveConfig.controller.flux_injection_amplitude``,
    :func:`imekf.control.foc.flux_injection`) supplies that excitation; without it R_r
    drifts along the unobservable line as in ``ekf-rr-sensorless`` (docs/compare.md,
    "The warm motor").
``ekf-sat-rs-rr`` (:data:`EKF_SAT_RS_RR`)
    the same two states on the saturation-aware model of ``ekf-sat``
    (:func:`saturated_resistance_predict`): the ZOH model at L_M(|psi^_r|) of the
    motor's curve; ``ekf-rs-rr`` on a motor without one.
``ekf-sat-rs-rr-load`` (:data:`EKF_SAT_RS_RR_LOAD`)
    and the load torque (entry 7) with the equation of motion of ``ekf-load``
    (:func:`equation_of_motion`): the estimator of the recommended configuration
    (:mod:`imekf.simulation.recommended`).
``ekf-lm`` (:data:`EKF_LM`)
    the magnetising inductance L_M (H, entry 5) as a random walk, currents only, with the
    leakage inductances kept (L_s and L_r move with L_M): for a motor that saturates
    while its model has a constant L_M and no curve. With L_M fixed at the wrong value,
    the stator equation (the back-EMF, from the measured voltage) and the rotor equation
    (the flux L_M i_s builds) cannot both hold at zero slip, and the filter reads the
    misfit as slip, a speed error that grows with the speed; with L_M a state both hold.
    The state is the model's L_M at the present flux, the curve's L_M(|psi_r|) of a
    saturating plant (:func:`magnetizing_predict`).

Electrical prediction: the exact zero-order hold of the motor model
(:func:`imekf.estimators.filter_model.zoh_model`), speed frozen over the
period; the mechanical step is forward Euler from
:func:`imekf.motor.model.speed_derivative` (the motor's own equation). The
Jacobian's R_r and R_s columns are central differences of the zero-order-hold model
(relative step 1e-6); every other entry is analytic. Tests hold the model and the
whole Jacobian to the independent scipy reference (:mod:`.reference`).

The recursion is the kernel's general form (:func:`~.ekf_kernel.covariance_predict`,
:func:`~.ekf_kernel.joseph_update`); this module holds only the models. Every
buffer is a slice of the estimator workspace (:class:`~.registry.Workspace`):
nothing is allocated per step.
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
from imekf.estimators.saturation import saturated_zoh_prediction
from imekf.estimators.status import OK
from imekf.motor.model import (
    electromagnetic_torque,
    magnetizing_inductance_slope,
    saturated_parameters,
    speed_derivative,
)
from imekf.motor.parameters import FRICTION, INERTIA, LM, LR, LS, N_PACKED, POLE_PAIRS, RR, RS
from imekf.precompiled import njit

EKF_LOAD = 1
EKF_RR = 2
EKF_RR_SENSORLESS = 3
EKF_RS = 10
EKF_RS_RR = 11
EKF_SAT_RS_RR = 12
EKF_SAT_RS_RR_LOAD = 13
N_SAT_RS_RR_LOAD_STATES = 8
"""States of ``ekf-sat-rs-rr-load``: the paper's five, R_s, R_r and the load torque."""
EKF_LM = 14
N_VARIANT_STATES = 6
N_RS_RR_STATES = 7
"""States of ``ekf-rs-rr``: the paper's five, R_s (entry 5) and R_r (entry 6)."""
RESISTANCE_FLOOR = 0.01
"""Fraction of the nominal value below which the models clamp an estimated resistance
(a model with R <= 0 has no meaning; the state itself is not clamped)."""
MAGNETIZING_BOUNDS = (0.5, 1.5)
"""Bounds of the ``ekf-lm`` state as fractions of the nominal L_M (its prediction holds
it within them). They span the working range of a saturating motor
(``motulator-2.2kw-saturated``'s curve is 1.44 of its rated-point L_M at no flux and 0.55
at 1.1 Wb, beyond any flux its drive sets); beyond them the state wanders only where L_M
is not observable (no stator frequency, or a voltage error the model lacks)."""
MEASURED = (0, 1, 4)
"""States the measurements observe: i_sa, i_sb (all variants) and omega_r (``ekf-rr``)."""


@njit(cache=True)
def _electrical_part(x, u_sa, u_sb, constants, T, x_pred, F):
    """The zero-order-hold prediction of the first five states into x_pred[:5] and
    F[:5, :5] (speed frozen: x_pred[4] = x[4], F[4] = [0 0 0 0 1]); the rest of F
    zeroed."""
    prediction, rows = zoh_prediction((x[0], x[1], x[2], x[3], x[4]), u_sa, u_sb, constants, T)
    for i in range(F.shape[0]):
        for j in range(F.shape[1]):
            F[i, j] = 0.0
    for i in range(5):
        x_pred[i] = prediction[i]
    for i in range(4):
        for j in range(5):
            F[i, j] = rows[5 * i + j]
    F[4, 4] = 1.0


@njit(cache=True)
def load_torque_predict(x, u_sa, u_sb, params, constants, T, x_pred, F):
    """6-state model with load torque and the equation of motion; Jacobian in F[:6, :6].

    ``constants`` are :func:`~.filter_model.filter_constants` of ``params`` and T.
    """
    _electrical_part(x, u_sa, u_sb, constants, T, x_pred, F)
    equation_of_motion(x, params, T, x_pred, F, 5)


@njit(cache=True)
def equation_of_motion(x, params, T, x_pred, F, load_index):
    """The speed's forward-Euler step through the equation of motion with the load
    torque state ``load_index`` (a random walk), and their rows of F."""
    torque = electromagnetic_torque(x[0], x[1], x[2], x[3], params)
    x_pred[4] = x[4] + T * speed_derivative(torque, x[load_index], x[4], params)
    x_pred[load_index] = x[load_index]
    p = params[POLE_PAIRS]
    J = params[INERTIA]
    k_t = 1.5 * p * params[LM] / params[LR]  # T_e = k_t (psi_ra i_sb - psi_rb i_sa)
    g = T * p / J  # d omega_r(k+1) / d T_e
    F[4, 0] = -g * k_t * x[3]
    F[4, 1] = g * k_t * x[2]
    F[4, 2] = g * k_t * x[1]
    F[4, 3] = -g * k_t * x[0]
    F[4, 4] = 1.0 - T * params[FRICTION] / J
    F[4, load_index] = -g
    F[load_index, load_index] = 1.0


@njit(cache=True)
def resistance_predict(x, u_sa, u_sb, params, T, x_pred, F, local, rs_index, rr_index):
    """The zero-order-hold model with R_s and/or R_r as random-walk states; Jacobian in
    F[:n, :n].

    R_s is state ``rs_index`` and R_r state ``rr_index`` (-1: that resistance is the
    nominal parameter, not a state); n = 5 + the number of resistance states. The
    model is :func:`~.filter_model.zoh_model` with the packed parameters' R_s and R_r
    replaced by the estimates (clamped at :data:`RESISTANCE_FLOOR` of nominal), so the
    state columns of the Jacobian are analytic; a resistance column is a central
    difference of the same model (relative step 1e-6).

    ``local`` is scratch for the packed parameters (>= N_PACKED).
    """
    for i in range(N_PACKED):
        local[i] = params[i]
    if rs_index >= 0:
        local[RS] = max(x[rs_index], RESISTANCE_FLOOR * params[RS])
    if rr_index >= 0:
        local[RR] = max(x[rr_index], RESISTANCE_FLOOR * params[RR])
    _electrical_part(x, u_sa, u_sb, filter_constants(local, T), T, x_pred, F)
    if rs_index >= 0:
        _resistance_column(x, u_sa, u_sb, T, x_pred, F, local, rs_index, RS)
    if rr_index >= 0:
        _resistance_column(x, u_sa, u_sb, T, x_pred, F, local, rr_index, RR)


@njit(cache=True)
def saturated_resistance_predict(x, u_sa, u_sb, params, T, x_pred, F, local):
    """The saturation-aware model (:mod:`.saturation`) with R_s (entry 5) and R_r
    (entry 6) as random-walk states; Jacobian in F[:7, :7].

    The model is :func:`~.saturation.saturated_predict`'s, at L_M(|psi^_r|) of the
    posterior flux, with the packed parameters' R_s and R_r replaced by the estimates
    (clamped at :data:`RESISTANCE_FLOOR` of nominal); the resistance columns are central
    differences of the same model, as in :func:`resistance_predict`. On a motor without a
    saturation curve it is :func:`resistance_predict` with both resistances.

    ``local`` is scratch for the packed parameters (>= N_PACKED).
    """
    flux = math.hypot(x[2], x[3])
    saturated_parameters(flux, params, local)
    local[RS] = max(x[5], RESISTANCE_FLOOR * params[RS])
    local[RR] = max(x[6], RESISTANCE_FLOOR * params[RR])
    for i in range(F.shape[0]):
        for j in range(F.shape[1]):
            F[i, j] = 0.0
    saturated_zoh_prediction(x, u_sa, u_sb, local, magnetizing_inductance_slope(flux, params),
                             T, x_pred, F)
    _resistance_column(x, u_sa, u_sb, T, x_pred, F, local, 5, RS)
    _resistance_column(x, u_sa, u_sb, T, x_pred, F, local, 6, RR)


@njit(cache=True)
def _resistance_column(x, u_sa, u_sb, T, x_pred, F, local, index, slot):
    """Random walk of the resistance state ``index`` (parameter ``slot`` of ``local``)
    and its Jacobian column: the central difference of the ZOH model."""
    x_pred[index] = x[index]
    F[index, index] = 1.0
    value = local[slot]
    h = 1e-6 * max(abs(value), 1e-3)
    x5 = (x[0], x[1], x[2], x[3], x[4])
    local[slot] = value + h
    up, _ = zoh_prediction(x5, u_sa, u_sb, filter_constants(local, T), T)
    local[slot] = value - h
    down, _ = zoh_prediction(x5, u_sa, u_sb, filter_constants(local, T), T)
    local[slot] = value
    for i in range(4):
        F[i, index] = (up[i] - down[i]) / (2.0 * h)


@njit(cache=True)
def _set_magnetizing(local, params, value):
    """L_M of the packed parameters ``local`` made ``value`` (H), the leakages of ``params``
    kept: L_s = L_ls + L_M and L_r = L_lr + L_M."""
    local[LM] = value
    local[LS] = params[LS] - params[LM] + value
    local[LR] = params[LR] - params[LM] + value


@njit(cache=True)
def magnetizing_predict(x, u_sa, u_sb, params, T, x_pred, F, local):
    """6-state model with L_M (entry 5) as a random walk; Jacobian in F[:6, :6].

    The state is held to :data:`MAGNETIZING_BOUNDS` of the nominal L_M (its prediction
    is the clamped value); the model is :func:`~.filter_model.zoh_model` with the packed
    parameters' L_M (and L_s, L_r by the same amount) replaced by it; the L_M column is
    the central difference of the same model (relative step 1e-6), as the resistance
    columns of :func:`resistance_predict`.

    ``local`` is scratch for the packed parameters (>= N_PACKED).
    """
    for i in range(N_PACKED):
        local[i] = params[i]
    value = min(max(x[5], MAGNETIZING_BOUNDS[0] * params[LM]),
                MAGNETIZING_BOUNDS[1] * params[LM])
    _set_magnetizing(local, params, value)
    _electrical_part(x, u_sa, u_sb, filter_constants(local, T), T, x_pred, F)
    x_pred[5] = value
    F[5, 5] = 1.0
    h = 1e-6 * value
    x5 = (x[0], x[1], x[2], x[3], x[4])
    _set_magnetizing(local, params, value + h)
    up, _ = zoh_prediction(x5, u_sa, u_sb, filter_constants(local, T), T)
    _set_magnetizing(local, params, value - h)
    down, _ = zoh_prediction(x5, u_sa, u_sb, filter_constants(local, T), T)
    for i in range(4):
        F[i, 5] = (up[i] - down[i]) / (2.0 * h)


@njit(cache=True)
def rotor_resistance_predict(x, u_sa, u_sb, params, T, x_pred, F, local):
    """6-state model with R_r (entry 5) as a random walk; Jacobian in F[:6, :6].

    ``local`` is scratch for the packed parameters with R_r replaced (>= N_PACKED).
    """
    for i in range(N_PACKED):
        local[i] = params[i]
    local[RR] = x[5]
    _electrical_part(x, u_sa, u_sb, filter_constants(local, T), T, x_pred, F)
    x_pred[5] = x[5]
    F[5, 5] = 1.0
    h = 1e-6 * max(abs(x[5]), 1e-3)
    x5 = (x[0], x[1], x[2], x[3], x[4])
    local[RR] = x[5] + h
    up, _ = zoh_prediction(x5, u_sa, u_sb, filter_constants(local, T), T)
    local[RR] = x[5] - h
    down, _ = zoh_prediction(x5, u_sa, u_sb, filter_constants(local, T), T)
    for i in range(4):
        F[i, 5] = (up[i] - down[i]) / (2.0 * h)


@njit(cache=True)
def variant_step(kind, ws, u_sa, u_sb, z_sa, z_sb, measured_speed, params, constants, T):
    """One step of an EKF variant: predict over [t_k, t_k+1) with u, correct at t_k+1.

    Parameters
    ----------
    kind : int
        A variant's code of this module (:data:`EKF_LOAD` ... :data:`EKF_LM`).
    ws : Workspace
        The estimator's arrays (:class:`~.registry.Workspace`): state x (A, A, Wb, Wb,
        electrical rad/s, N m or ohm) and covariance in its 6 x 6 corner, both updated;
        Q in the 6 x 6 corner; R of the two currents (2 x 2 corner, A^2) and of the
        measured speed (entry 2, 2, (rad/s)^2); the named work arrays; the innovation (output).
    u_sa, u_sb : float
        Voltage applied over the period, V.
    z_sa, z_sb : float
        Stator current at its end, A.
    measured_speed : float
        Measured rotor speed, electrical rad/s (used by :data:`EKF_RR` only).
    params : ndarray
        Packed motor parameters (nominal).
    constants : tuple of float
        :func:`~.filter_model.filter_constants` of ``params`` and T.
    T : float
        Sample period, s.

    Returns
    -------
    int
        A code of :mod:`imekf.estimators.status`.
    """
    n = N_VARIANT_STATES
    x = ws.state
    P = ws.covariance
    work = kalman_views(ws.work, P.shape[0], ws.measurement_noise.shape[0], x.shape[0])
    F = work.jacobian
    x_pred = work.predicted
    if kind == EKF_LOAD:
        load_torque_predict(x, u_sa, u_sb, params, constants, T, x_pred, F)
    elif kind == EKF_RS:
        resistance_predict(x, u_sa, u_sb, params, T, x_pred, F, work.parameters, 5, -1)
    elif kind == EKF_RS_RR:
        n = N_RS_RR_STATES
        resistance_predict(x, u_sa, u_sb, params, T, x_pred, F, work.parameters, 5, 6)
    elif kind == EKF_SAT_RS_RR:
        n = N_RS_RR_STATES
        saturated_resistance_predict(x, u_sa, u_sb, params, T, x_pred, F, work.parameters)
    elif kind == EKF_SAT_RS_RR_LOAD:
        n = N_SAT_RS_RR_LOAD_STATES
        saturated_resistance_predict(x, u_sa, u_sb, params, T, x_pred, F, work.parameters)
        equation_of_motion(x, params, T, x_pred, F, 7)
    elif kind == EKF_LM:
        magnetizing_predict(x, u_sa, u_sb, params, T, x_pred, F, work.parameters)
    else:
        rotor_resistance_predict(x, u_sa, u_sb, params, T, x_pred, F, work.parameters)
    for i in range(n):
        x[i] = x_pred[i]
    covariance_predict(n, F, P, ws.process_noise, work)
    z = work.measurement
    z[0] = z_sa
    z[1] = z_sb
    m = 2
    if kind == EKF_RR:
        z[2] = measured_speed
        m = 3
    status = joseph_update(n, x, P, z, MEASURED, m, ws.measurement_noise, work,
                           ws.innovation)
    if status != OK:
        return status
    return general_status(n, x, P, work)
