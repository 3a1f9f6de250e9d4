"""The estimators a drive can run, one protocol, and their settings.

Every estimator keeps a state whose first five entries are
``[i_sa, i_sb, psi_ra, psi_rb, omega_r]`` (A, Wb, electrical rad/s); the
controller orients on entries 2, 3 and closes the speed loop on entry 4.
Entry 5 holds the extra quantity of a variant (load torque, N m; rotor
resistance, ohm).

=====================  ==========================================================
name                   what it is
=====================  ==========================================================
``ekf``                the paper's 5-state EKF (:mod:`.ekf_kernel`)
``ekf-load``           + load torque state and the equation of motion (:mod:`.variants`)
``ekf-rr``             + rotor resistance state, speed measured (:mod:`.variants`)
``ekf-rr-sensorless``  + rotor resistance state, currents only (shows unobservability)
``current-model``      rotor current model with the true speed (sensored reference)
``mras``               Schauder's rotor-flux MRAS (:mod:`.flux_models`)
=====================  ==========================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from imekf.errors import ParameterError
from imekf.estimators.flux_models import CURRENT_MODEL, MRAS, N_FLUX_MODEL_STATE
from imekf.estimators.variants import EKF_LOAD, EKF_RR, EKF_RR_SENSORLESS, MAX_STATES

EKF = 0
ESTIMATORS = {
    "ekf": EKF,
    "ekf-load": EKF_LOAD,
    "ekf-rr": EKF_RR,
    "ekf-rr-sensorless": EKF_RR_SENSORLESS,
    "current-model": CURRENT_MODEL,
    "mras": MRAS,
}
"""Estimator names and their kernel codes."""
EXTRA_QUANTITY = {"ekf-load": "load torque (N m)", "ekf-rr": "rotor resistance (ohm)",
                  "ekf-rr-sensorless": "rotor resistance (ohm)"}
"""What entry 5 of the state is, for the estimators that have one."""
STATE_SIZE = N_FLUX_MODEL_STATE
"""Length of the state array of the non-default estimators."""


@dataclass(frozen=True)
class EstimatorSettings:
    """Settings of the estimators beyond the paper's EKF (its own are :class:`EkfConfig`).

    The EKF variants take Q, R and P0 of the first five states from the
    drive's :class:`~imekf.estimators.ekf.EkfConfig` and add:

    Parameters
    ----------
    process_noise_load_torque : float
        Q of T_L, (N m)^2 per step. Default (0.02 N m)^2: a random walk that
        follows a rated-load step (14.6 N m) in a few tens of milliseconds.
    initial_covariance_load_torque : float
        P0 of T_L, (N m)^2. Default (15 N m)^2, about rated torque.
    process_noise_speed_with_mechanics : float
        Q of omega_r in ``ekf-load``, (rad/s)^2 per step. Default (0.05 rad/s)^2:
        the equation of motion now carries the speed, so it needs far less
        random walk than the paper's filter.
    process_noise_rotor_resistance : float
        Q of R_r, ohm^2 per step. Default (1e-4 ohm)^2: a thermal drift.
    initial_covariance_rotor_resistance : float
        P0 of R_r, ohm^2. Default 1 ohm^2.
    speed_measurement_noise : float
        R of the encoder speed in ``ekf-rr``, (electrical rad/s)^2. Default 1.
    mras_kp : float
        MRAS proportional gain, rad/s per unit of the normalised flux cross
        product. Default 150: with ``mras_ki`` a speed loop of about 15 Hz
        natural frequency and damping 0.8 (omega_n^2 = ki, 2 zeta omega_n = kp).
    mras_ki : float
        MRAS integral gain, rad/s^2. Default 9000.
    mras_cutoff : float
        Low-pass cutoff replacing the voltage model's integrator, rad/s.
        Default 5 rad/s (0.8 Hz).
    """

    process_noise_load_torque: float = 0.02**2
    initial_covariance_load_torque: float = 15.0**2
    process_noise_speed_with_mechanics: float = 0.05**2
    process_noise_rotor_resistance: float = 1e-4**2
    initial_covariance_rotor_resistance: float = 1.0
    speed_measurement_noise: float = 1.0
    mras_kp: float = 150.0
    mras_ki: float = 9000.0
    mras_cutoff: float = 5.0

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not (isinstance(value, (int, float)) and not isinstance(value, bool)
                    and math.isfinite(value) and value > 0):
                raise ParameterError(f"estimator.{name} must be a positive number, got {value!r}")


def check_estimator(name: str) -> int:
    """The kernel code of an estimator name (ParameterError listing the names)."""
    if name not in ESTIMATORS:
        raise ParameterError(
            f"drive.estimator must be one of {', '.join(ESTIMATORS)}, got {name!r}"
        )
    return ESTIMATORS[name]


def initial_arrays(name: str, ekf_config, settings: EstimatorSettings, motor,
                   initial_state: np.ndarray):
    """State, covariance, Q, R and gains of a non-default estimator.

    Returns
    -------
    z : ndarray (STATE_SIZE,)
    P, Q : ndarray (MAX_STATES, MAX_STATES)
    R : ndarray (3, 3)
    gains : ndarray (3,)
        MRAS kp, ki, cutoff.
    """
    z = np.zeros(STATE_SIZE)
    z[:5] = initial_state
    P = np.zeros((MAX_STATES, MAX_STATES))
    Q = np.zeros((MAX_STATES, MAX_STATES))
    P[:5, :5] = ekf_config.initial_covariance_matrix
    Q[:5, :5] = ekf_config.process_noise
    R = np.zeros((3, 3))
    R[:2, :2] = ekf_config.measurement_covariance
    R[2, 2] = settings.speed_measurement_noise
    if name == "ekf-load":
        Q[4, 4] = settings.process_noise_speed_with_mechanics
        Q[5, 5] = settings.process_noise_load_torque
        P[5, 5] = settings.initial_covariance_load_torque
    elif name in ("ekf-rr", "ekf-rr-sensorless"):
        z[5] = motor.rotor_resistance
        Q[5, 5] = settings.process_noise_rotor_resistance
        P[5, 5] = settings.initial_covariance_rotor_resistance
    for k in range(MAX_STATES):  # unused diagonal: keep P positive definite
        if P[k, k] == 0.0:
            P[k, k] = 1.0
    gains = np.array([settings.mras_kp, settings.mras_ki, settings.mras_cutoff])
    return z, P, Q, R, gains
