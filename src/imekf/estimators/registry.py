"""The estimators a drive or a record can run: one registry, one workspace, one step.

Every estimator is an entry of :data:`REGISTRY` (name -> :class:`EstimatorSpec`: its
kernel code, state size, covariance size, whether it needs the true speed, what its
extra state is, how its workspace starts) and a branch of the compiled
:func:`estimator_step`, which dispatches on the code explicitly and returns
:data:`~imekf.estimators.status.UNKNOWN_ESTIMATOR` for any other code.

Every estimator works in the same :class:`Workspace`: a state vector whose first five
entries are ``[i_sa, i_sb, psi_ra, psi_rb, omega_r]`` (A, Wb, electrical rad/s), so the
controller reads the flux (entries 2, 3) and the speed (entry 4) of whichever runs; entry
5 holds the extra quantity of an EKF variant (load torque, N m; rotor or stator
resistance, ohm), entry 6 the second one of ``ekf-rs-rr`` (rotor resistance, ohm); the
flux models keep their memory in the entries after the paper's five.

=====================  ==========================================================
name                   what it is
=====================  ==========================================================
``ekf``                the paper's 5-state EKF (:mod:`.ekf_kernel`)
``ekf-load``           + load torque state and the equation of motion (:mod:`.variants`)
``ekf-rr``             + rotor resistance state, speed measured (:mod:`.variants`)
``ekf-rr-sensorless``  + rotor resistance state, currents only (shows unobservability)
``ekf-rs``             + stator resistance state, currents only (:mod:`.variants`)
``ekf-rs-rr``          + stator and rotor resistance states, currents only; R_r needs
                       the flux-reference injection of the drive to be observable
``current-model``      rotor current model with the true speed (sensored reference)
``mras``               Schauder's rotor-flux MRAS (:mod:`.flux_models`)
``ekf-sat``            the paper's EKF with the motor's saturation curve (:mod:`.saturation`)
=====================  ==========================================================

Adding an estimator (docs/architecture.md): write its compiled step in its own module
(it reads and writes the :class:`Workspace`), give it a new code there, and in this
module add its :class:`EstimatorSpec` to :data:`REGISTRY`, a branch to
:func:`estimator_step` and, if it has settings, their fields to
:class:`EstimatorSettings`. Nothing else: the drive loop, ``imekf simulate``,
``imekf compare`` and ``imekf estimate --estimator`` take it from the registry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from imekf.errors import ParameterError
from imekf.estimators.c_in_loop import CInLoop, c_in_loop_step
from imekf.estimators.ekf_kernel import ekf_step, kalman_work_size
from imekf.estimators.flux_models import CURRENT_MODEL, MRAS, N_FLUX_MODEL_STATE, flux_model_step
from imekf.estimators.saturation import EKF_SAT, saturation_step
from imekf.estimators.speed_noise import (
    N_SCHEDULE,
    S_BASE,
    S_ETA,
    S_FLUX_FLOOR,
    S_LAG,
    schedule_speed_noise,
)
from imekf.estimators.status import UNKNOWN_ESTIMATOR
from imekf.estimators.ukf import (
    UKF,
    UkfBuffers,
    UkfSettings,
    ukf_buffers_size,
    ukf_step,
    ukf_views,
)
from imekf.estimators.variants import (
    EKF_LM,
    EKF_LOAD,
    EKF_RR,
    EKF_RR_SENSORLESS,
    EKF_RS,
    EKF_RS_RR,
    EKF_SAT_RS_RR,
    EKF_SAT_RS_RR_LOAD,
    N_RS_RR_STATES,
    N_SAT_RS_RR_LOAD_STATES,
    N_VARIANT_STATES,
    variant_step,
)
from imekf.motor.model import model_coefficients
from imekf.precompiled import njit, on_numba
from imekf.validation import check_number

EKF = 0
"""Kernel code of the paper's filter."""
PAPER_STATES = 5
"""The entries every estimator's state begins with: [i_sa, i_sb, psi_ra, psi_rb, omega_r]
(A, A, Wb, Wb, electrical rad/s); the controller reads the flux and the speed there."""


@dataclass(frozen=True)
class EstimatorSettings:
    """Settings of the estimators beyond the paper's EKF (its own are :class:`EkfConfig`).

    The EKF variants take Q, R and P0 of the first five states from the
    drive's :class:`~imekf.estimators.ekf.EkfConfig` and add the following. Q entries
    are continuous-time spectral densities like :class:`EkfConfig`'s (the filter uses
    q_c T per step, T the config's sample period); the defaults are the per-step
    values tuned at 100 us divided by 100 us.

    Parameters
    ----------
    process_noise_load_torque_density : float
        q_c of T_L, (N m)^2/s. Default 4 (N m)^2/s, (0.02 N m)^2 per 100 us step: a
        random walk that follows a rated-load step (14.6 N m) in a few tens of
        milliseconds.
    initial_covariance_load_torque : float
        P0 of T_L, (N m)^2. Default (15 N m)^2, about rated torque.
    process_noise_speed_with_mechanics_density : float
        q_c of omega_r in ``ekf-load``, (rad/s)^2/s. Default 25 (rad/s)^2/s,
        (0.05 rad/s)^2 per 100 us step: the equation of motion now carries the speed,
        so it needs far less random walk than the paper's filter.
    process_noise_rotor_resistance_density : float
        q_c of R_r, ohm^2/s. Default 1e-4 ohm^2/s, (1e-4 ohm)^2 per 100 us step: a
        thermal drift.
    initial_covariance_rotor_resistance : float
        P0 of R_r, ohm^2. Default 1 ohm^2.
    process_noise_stator_resistance_density : float
        q_c of R_s in ``ekf-rs`` and ``ekf-rs-rr``, ohm^2/s. Default 1e-4 ohm^2/s,
        (1e-4 ohm)^2 per 100 us step, the thermal drift of R_r's default.
    initial_covariance_stator_resistance : float
        P0 of R_s, ohm^2. Default 1 ohm^2.
    process_noise_magnetizing_inductance_density : float
        q_c of L_M in ``ekf-lm``, H^2/s. Default 3e-5 H^2/s, (5.5e-5 H)^2 per 100 us
        step: of 1e-6, 1e-5, 3e-5, 5e-5 and 1e-4 H^2/s, the fastest that keeps the
        ``realism`` scenario (an uncompensated inverter, whose voltage error L_M would
        take up) from running away; on the peer case SAT (docs/compare.md) it follows
        the saturation of a rated-load step within the step's transient.
    initial_covariance_magnetizing_inductance : float
        P0 of L_M, H^2. Default (0.02 H)^2, about 10 % of the 2.2 kW motors' L_M.
    speed_measurement_noise : float
        R of the encoder speed in ``ekf-rr``, (electrical rad/s)^2 per sample. Default 1.
    mras_kp : float
        MRAS proportional gain, rad/s per unit of the normalised flux cross
        product. Default 150: with ``mras_ki`` a speed loop of about 15 Hz
        natural frequency and damping 0.8 (omega_n^2 = ki, 2 zeta omega_n = kp).
    mras_ki : float
        MRAS integral gain, rad/s^2. Default 9000.
    mras_cutoff : float
        Low-pass cutoff replacing the voltage model's integrator, rad/s.
        Default 5 rad/s (0.8 Hz).
    ukf_alpha, ukf_beta, ukf_kappa : float
        The UKF's sigma-point spread, prior and secondary scaling
        (:class:`~imekf.estimators.ukf.UkfSettings`, whose defaults they are: 1, 2, 0).
    """

    process_noise_load_torque_density: float = 0.02**2 / 100e-6
    initial_covariance_load_torque: float = 15.0**2
    process_noise_speed_with_mechanics_density: float = 0.05**2 / 100e-6
    process_noise_rotor_resistance_density: float = 1e-4**2 / 100e-6
    initial_covariance_rotor_resistance: float = 1.0
    process_noise_stator_resistance_density: float = 1e-4**2 / 100e-6
    initial_covariance_stator_resistance: float = 1.0
    process_noise_magnetizing_inductance_density: float = 3e-5
    initial_covariance_magnetizing_inductance: float = 0.02**2
    speed_measurement_noise: float = 1.0
    mras_kp: float = 150.0
    mras_ki: float = 9000.0
    mras_cutoff: float = 5.0
    ukf_alpha: float = UkfSettings.alpha
    ukf_beta: float = UkfSettings.beta
    ukf_kappa: float = UkfSettings.kappa

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not name.startswith("ukf_"):  # those: UkfSettings, where they are defined
                check_number("estimator", name, value)
        self.ukf  # noqa: B018 -- validated on creation

    @property
    def ukf(self) -> UkfSettings:
        """The UKF's settings (:class:`~imekf.estimators.ukf.UkfSettings`)."""
        return UkfSettings(self.ukf_alpha, self.ukf_beta, self.ukf_kappa)


class UnscentedWork(NamedTuple):
    """The UKF's part of a workspace: views of its ``work`` array (:func:`unscented_views`).

    Attributes
    ----------
    weights_mean, weights_covariance : ndarray, shape (2n + 1,)
        Wm and Wc of the sigma points (:meth:`~imekf.estimators.ukf.UkfSettings.weights`).
    spread : ndarray, shape (1,)
        n + lambda.
    buffers : UkfBuffers
        The step's work arrays (:func:`~imekf.estimators.ukf.ukf_views`).
    """

    weights_mean: np.ndarray
    weights_covariance: np.ndarray
    spread: np.ndarray
    buffers: UkfBuffers


def unscented_size(n: int, m: int) -> int:
    """Floats of a UKF's ``work`` array (:func:`unscented_views`)."""
    return 2 * (2 * n + 1) + 1 + ukf_buffers_size(n, m)


@njit(cache=True)
def unscented_views(work, n, m):
    """The :class:`UnscentedWork` of ``n`` states and ``m`` measurements in ``work``."""
    points = 2 * n + 1
    return UnscentedWork(work[:points], work[points:2 * points],
                         work[2 * points:2 * points + 1],
                         ukf_views(work[2 * points + 1:], n, m))


class Workspace(NamedTuple):
    """The arrays of one running estimator, sized from its :class:`EstimatorSpec`
    (:func:`make_workspace`); the same types for every estimator, so that one compiled loop
    runs them all.

    Passed whole to the compiled steps (Numba takes a NamedTuple of arrays as one
    argument); every array is owned by the caller and updated in place, and the steps
    allocate nothing. n is :attr:`EstimatorSpec.covariance_states`, m
    :attr:`EstimatorSpec.measurements`.

    Attributes
    ----------
    state : ndarray, shape (EstimatorSpec.state_length,)
        ``[i_sa, i_sb, psi_ra, psi_rb, omega_r, ...]`` (A, Wb, electrical rad/s, then
        the estimator's extra states and its memory).
    covariance : ndarray, shape (n, n)
        P of a Kalman filter (units of the state's squares); for an estimator without one,
        the initial covariance of the paper's five states, unused.
    process_noise : ndarray, shape (n, n)
        Q per step, units of P.
    measurement_noise : ndarray, shape (m, m)
        R of the two currents (A^2) and of a measured speed ((electrical rad/s)^2).
    gains : ndarray, shape (3,)
        MRAS kp (rad/s), ki (rad/s^2), low-pass cutoff (rad/s).
    work : ndarray, shape (EstimatorSpec.work_size,)
        The step's named work arrays, as views of one array: the EKF recursion's
        :class:`~.ekf_kernel.KalmanWork` (:func:`~.ekf_kernel.kalman_views`), or the UKF's
        weights and buffers (:func:`unscented_views`). One array, so that the workspace a
        compiled loop hands to the step each period stays small.
    innovation : ndarray, shape (m,)
        Last measured minus predicted measurement (A; rad/s), written by the Kalman filters.
    schedule : ndarray, shape (N_SCHEDULE,)
        The speed process noise that follows the commanded acceleration
        (:mod:`.speed_noise`, slots ``S_*``): the caller writes the commanded
        acceleration; the lag budget is zero when the rule is off.
    """

    state: np.ndarray
    covariance: np.ndarray
    process_noise: np.ndarray
    measurement_noise: np.ndarray
    gains: np.ndarray
    work: np.ndarray
    innovation: np.ndarray
    schedule: np.ndarray


@dataclass(frozen=True)
class ExtraState:
    """A state an estimator keeps beside the paper's five, as its outputs name it and as
    a simulation checks it.

    Attributes
    ----------
    key : str
        Its name: the key of ``metrics.json``'s ``extra_states`` and of
        ``extra_states`` of the results; its columns are :attr:`column`.
    symbol, unit : str
        For tables and figures (``R_s``, ``ohm``).
    truth : str
        What a simulation compares it with: ``"load_torque"``, the run's load, or a
        field of the plant's motor parameters (``"stator_resistance"``).
    """

    key: str
    symbol: str
    unit: str
    truth: str

    @property
    def label(self) -> str:
        """``stator resistance (ohm)``."""
        return f"{self.key.replace('_', ' ')} ({self.unit})"

    @property
    def column(self) -> str:
        """Its name with its unit, as tables name it (``stator_resistance_ohm``,
        ``load_torque_nm``: the unit's letters, lower case): ``<column>_hat`` is the
        estimate in traces and estimate files, ``<column>`` the truth beside it in a
        simulation's traces."""
        return f"{self.key}_{''.join(c for c in self.unit.lower() if c.isalnum())}"


LOAD_TORQUE = ExtraState("load_torque", "T_L", "N m", "load_torque")
STATOR_RESISTANCE = ExtraState("stator_resistance", "R_s", "ohm", "stator_resistance")
ROTOR_RESISTANCE = ExtraState("rotor_resistance", "R_r", "ohm", "rotor_resistance")
MAGNETIZING_INDUCTANCE = ExtraState("magnetizing_inductance", "L_M", "H",
                                     "magnetizing_inductance")


@dataclass(frozen=True)
class EstimatorSpec:
    """One entry of the registry.

    Attributes
    ----------
    name : str
        What users type (``DriveConfig.estimator``, ``--estimator``, scenario files).
    code : int
        The branch of :func:`estimator_step`.
    description : str
        One line for listings.
    state_size : int
        Entries of the state that are estimates (5, or 6 and 7 with one and two extra
        states); the rest of the workspace state is the estimator's memory.
    covariance_size : int
        Size of the covariance block a Kalman filter keeps; 0 for an estimator
        without one.
    needs_true_speed : bool
        The step reads the encoder speed (``ekf-rr``, ``current-model``): not
        runnable on a log without a speed column, and not sensorless.
    extras : tuple of ExtraState
        What state entries 5 and on are, for the estimators that have them.
    configure : callable or None
        ``configure(workspace, ekf_config, settings, motor)`` sets the estimator's own
        entries of a workspace whose first five states are already set.
    speed_random_walk : bool
        Its speed model is a random walk observed through the currents (the paper's):
        :attr:`EkfConfig.speed_noise_follows_acceleration` applies to it
        (:mod:`.speed_noise`).
    measurements : int
        What its correction reads: the two currents, or 3 with the encoder's speed.
    memory : int
        State entries after its estimates that hold its own memory (the flux models').
    unscented : bool
        It is a sigma-point filter: its workspace holds the UKF's weights and buffers.
    """

    name: str
    code: int
    description: str
    state_size: int = 5
    covariance_size: int = 0
    needs_true_speed: bool = False
    extras: tuple[ExtraState, ...] = ()
    configure: Callable | None = None
    speed_random_walk: bool = False
    measurements: int = 2
    memory: int = 0
    unscented: bool = False

    @property
    def covariance_states(self) -> int:
        """n of the workspace's square matrices: the covariance block, at least the paper's
        five states (their P0 and Q are set for every estimator)."""
        return max(PAPER_STATES, self.covariance_size)

    @property
    def work_size(self) -> int:
        """Floats of the workspace's ``work`` array: the UKF's weights and buffers, or the
        EKF recursion's :class:`~.ekf_kernel.KalmanWork`, or none."""
        n, m = self.covariance_states, self.measurements
        if self.unscented:
            return unscented_size(n, m)
        return kalman_work_size(n, m, self.state_length) if self.covariance_size else 0

    @property
    def state_length(self) -> int:
        """Entries of the workspace's state: the estimates, then the memory."""
        return max(self.state_size + self.memory, self.covariance_states)

    @property
    def record_columns(self) -> int:
        """Columns of the states :func:`run_record` writes: the paper's five, then each
        extra state."""
        return PAPER_STATES + len(self.extras)


def _configure_load_torque(ws: Workspace, ekf_config, settings: EstimatorSettings,
                           motor) -> None:
    T = ekf_config.resolved_sample_period
    ws.process_noise[4, 4] = settings.process_noise_speed_with_mechanics_density * T
    ws.process_noise[5, 5] = settings.process_noise_load_torque_density * T
    ws.covariance[5, 5] = settings.initial_covariance_load_torque


def _parameter_state(ws: Workspace, index: int, value: float, density: float,
                     variance: float, ekf_config) -> None:
    """State ``index`` a random walk of a motor parameter: x0 its ``value``, Q its
    ``density`` (q_c) times the sample period, P0 its ``variance``."""
    ws.state[index] = value
    ws.process_noise[index, index] = density * ekf_config.resolved_sample_period
    ws.covariance[index, index] = variance


def _configure_rotor_resistance(ws: Workspace, ekf_config, settings: EstimatorSettings,
                                motor, index: int = 5) -> None:
    _parameter_state(ws, index, motor.rotor_resistance,
                     settings.process_noise_rotor_resistance_density,
                     settings.initial_covariance_rotor_resistance, ekf_config)


def _configure_stator_resistance(ws: Workspace, ekf_config, settings: EstimatorSettings,
                                 motor) -> None:
    _parameter_state(ws, 5, motor.stator_resistance,
                     settings.process_noise_stator_resistance_density,
                     settings.initial_covariance_stator_resistance, ekf_config)


def _configure_both_resistances(ws: Workspace, ekf_config, settings: EstimatorSettings,
                                motor) -> None:
    _configure_stator_resistance(ws, ekf_config, settings, motor)
    _configure_rotor_resistance(ws, ekf_config, settings, motor, index=6)


def _configure_magnetizing_inductance(ws: Workspace, ekf_config,
                                      settings: EstimatorSettings, motor) -> None:
    _parameter_state(ws, 5, motor.magnetizing_inductance,
                     settings.process_noise_magnetizing_inductance_density,
                     settings.initial_covariance_magnetizing_inductance, ekf_config)


def _configure_resistances_and_load(ws: Workspace, ekf_config, settings: EstimatorSettings,
                                    motor) -> None:
    _configure_both_resistances(ws, ekf_config, settings, motor)
    T = ekf_config.resolved_sample_period
    ws.process_noise[4, 4] = settings.process_noise_speed_with_mechanics_density * T
    ws.process_noise[7, 7] = settings.process_noise_load_torque_density * T
    ws.covariance[7, 7] = settings.initial_covariance_load_torque


REGISTRY: dict[str, EstimatorSpec] = {spec.name: spec for spec in (
    EstimatorSpec("ekf", EKF, "the paper's 5-state EKF (speed as a random walk)",
                  covariance_size=5, speed_random_walk=True),
    EstimatorSpec("ekf-load", EKF_LOAD, "EKF + load torque state and the equation of motion",
                  state_size=N_VARIANT_STATES, covariance_size=N_VARIANT_STATES,
                  extras=(LOAD_TORQUE,), configure=_configure_load_torque),
    EstimatorSpec("ekf-rr", EKF_RR, "EKF + rotor resistance state, speed measured",
                  state_size=N_VARIANT_STATES, covariance_size=N_VARIANT_STATES,
                  needs_true_speed=True, extras=(ROTOR_RESISTANCE,), measurements=3,
                  configure=_configure_rotor_resistance),
    EstimatorSpec("ekf-rr-sensorless", EKF_RR_SENSORLESS,
                  "EKF + rotor resistance state, currents only (shows unobservability)",
                  state_size=N_VARIANT_STATES, covariance_size=N_VARIANT_STATES,
                  extras=(ROTOR_RESISTANCE,), configure=_configure_rotor_resistance,
                  speed_random_walk=True),
    EstimatorSpec("ekf-rs", EKF_RS, "EKF + stator resistance state, currents only",
                  state_size=N_VARIANT_STATES, covariance_size=N_VARIANT_STATES,
                  extras=(STATOR_RESISTANCE,), configure=_configure_stator_resistance,
                  speed_random_walk=True),
    EstimatorSpec("ekf-rs-rr", EKF_RS_RR,
                  "EKF + stator and rotor resistance states, currents only (R_r needs "
                  "the drive's flux injection)",
                  state_size=N_RS_RR_STATES, covariance_size=N_RS_RR_STATES,
                  extras=(STATOR_RESISTANCE, ROTOR_RESISTANCE),
                  configure=_configure_both_resistances, speed_random_walk=True),
    EstimatorSpec("ekf-sat-rs-rr", EKF_SAT_RS_RR,
                  "ekf-rs-rr on the motor's saturation curve L_M(|psi_r|) (R_r needs the "
                  "drive's flux injection)",
                  state_size=N_RS_RR_STATES, covariance_size=N_RS_RR_STATES,
                  extras=(STATOR_RESISTANCE, ROTOR_RESISTANCE),
                  configure=_configure_both_resistances, speed_random_walk=True),
    EstimatorSpec("ekf-sat-rs-rr-load", EKF_SAT_RS_RR_LOAD,
                  "ekf-sat-rs-rr + load torque state and the equation of motion",
                  state_size=N_SAT_RS_RR_LOAD_STATES, covariance_size=N_SAT_RS_RR_LOAD_STATES,
                  extras=(STATOR_RESISTANCE, ROTOR_RESISTANCE, LOAD_TORQUE),
                  configure=_configure_resistances_and_load),
    EstimatorSpec("current-model", CURRENT_MODEL,
                  "rotor current model with the true speed (sensored reference)",
                  needs_true_speed=True, memory=N_FLUX_MODEL_STATE - PAPER_STATES),
    EstimatorSpec("mras", MRAS, "Schauder's rotor-flux MRAS",
                  memory=N_FLUX_MODEL_STATE - PAPER_STATES),
    EstimatorSpec("ekf-sat", EKF_SAT,
                  "the paper's EKF with the motor's saturation curve L_M(|psi_r|)",
                  covariance_size=5, speed_random_walk=True),
    EstimatorSpec("ekf-lm", EKF_LM,
                  "EKF + magnetising inductance state, currents only (a saturating motor "
                  "whose model has no curve)",
                  state_size=N_VARIANT_STATES, covariance_size=N_VARIANT_STATES,
                  extras=(MAGNETIZING_INDUCTANCE,),
                  configure=_configure_magnetizing_inductance, speed_random_walk=True),
    EstimatorSpec("ukf", UKF, "the paper's model in an unscented Kalman filter (Van der "
                  "Merwe's sigma points)", covariance_size=5, speed_random_walk=True,
                  unscented=True),
)}
"""Every estimator, by name."""

if len({spec.code for spec in REGISTRY.values()}) != len(REGISTRY):  # pragma: no cover
    raise RuntimeError("two estimators share a kernel code")


def estimator_names(needs_true_speed: bool | None = None) -> list[str]:
    """Names in the registry; with ``needs_true_speed`` False, only those that run on
    currents and voltages alone."""
    return [name for name, spec in REGISTRY.items()
            if needs_true_speed is None or spec.needs_true_speed == needs_true_speed]


def estimator_spec(name: str, what: str = "estimator") -> EstimatorSpec:
    """The registry entry of ``name`` (ParameterError naming ``what`` and the choices)."""
    if name not in REGISTRY:
        raise ParameterError(f"{what} must be one of {', '.join(REGISTRY)}, got {name!r}")
    return REGISTRY[name]


def make_workspace(name: str, ekf_config, settings: EstimatorSettings, motor,
                   initial_state) -> Workspace:
    """A fresh workspace for estimator ``name``.

    Parameters
    ----------
    name : str
        A registry name.
    ekf_config : EkfConfig
        Q, R and P0 of the first five states.
    settings : EstimatorSettings
        The settings of the other estimators.
    motor : MotorParameters
        The estimator's model of the motor (the initial R_r of the R_r variants).
    initial_state : array_like, shape (5,)
        Initial ``[i_sa, i_sb, psi_ra, psi_rb, omega_r]`` (A, Wb, electrical rad/s).
    """
    spec = estimator_spec(name)
    n, m = spec.covariance_states, spec.measurements
    ws = Workspace(
        state=np.zeros(spec.state_length),
        covariance=np.zeros((n, n)),
        process_noise=np.zeros((n, n)),
        measurement_noise=np.zeros((m, m)),
        gains=np.array([settings.mras_kp, settings.mras_ki, settings.mras_cutoff]),
        work=np.zeros(spec.work_size),
        innovation=np.zeros(m),
        schedule=np.zeros(N_SCHEDULE),
    )
    if spec.unscented:
        weights_mean, weights_covariance, spread = settings.ukf.weights(n)
        unscented = unscented_views(ws.work, n, m)
        unscented.weights_mean[:] = weights_mean
        unscented.weights_covariance[:] = weights_covariance
        unscented.spread[0] = spread
    ws.state[:5] = initial_state
    ws.covariance[:5, :5] = ekf_config.initial_covariance_matrix
    ws.process_noise[:5, :5] = ekf_config.process_noise
    ws.measurement_noise[:2, :2] = ekf_config.measurement_covariance
    if m > 2:
        ws.measurement_noise[2, 2] = settings.speed_measurement_noise
    if spec.configure is not None:
        spec.configure(ws, ekf_config, settings, motor)
    ws.schedule[S_BASE] = ws.process_noise[4, 4]
    if spec.speed_random_walk and ekf_config.speed_noise_follows_acceleration:
        ws.schedule[S_ETA] = model_coefficients(motor.pack())[1]
        ws.schedule[S_LAG] = motor.electrical_from_rpm(ekf_config.ramp_lag_budget_rpm)
        ws.schedule[S_FLUX_FLOOR] = ekf_config.ramp_flux_floor
    return ws


@njit(cache=True, inline="always")
def _paper_ekf_step(ws, u_sa, u_sb, z_sa, z_sb, constants, sample_period, discretization):
    """The paper's EKF's branch of :func:`estimator_step` (after the speed noise rule)."""
    return ekf_step(ws.state, ws.covariance, u_sa, u_sb, z_sa, z_sb, ws.process_noise,
                    ws.measurement_noise, constants, sample_period, discretization,
                    ws.innovation)


@njit(cache=True)
def _paper_ekf_family(code, ws, u_sa, u_sb, z_sa, z_sb, true_speed, params, constants,
                      sample_period, discretization):
    return _paper_ekf_step(ws, u_sa, u_sb, z_sa, z_sb, constants, sample_period,
                           discretization)


@njit(cache=True)
def _variant_family(code, ws, u_sa, u_sb, z_sa, z_sb, true_speed, params, constants,
                    sample_period, discretization):
    return variant_step(code, ws, u_sa, u_sb, z_sa, z_sb, true_speed, params, constants,
                        sample_period)


@njit(cache=True)
def _flux_model_family(code, ws, u_sa, u_sb, z_sa, z_sb, true_speed, params, constants,
                       sample_period, discretization):
    return flux_model_step(code, ws.state, u_sa, u_sb, z_sa, z_sb, true_speed, params,
                           sample_period, ws.gains)


@njit(cache=True)
def _saturation_family(code, ws, u_sa, u_sb, z_sa, z_sb, true_speed, params, constants,
                       sample_period, discretization):
    return saturation_step(ws, u_sa, u_sb, z_sa, z_sb, params, sample_period)


@njit(cache=True)
def _unscented_family(code, ws, u_sa, u_sb, z_sa, z_sb, true_speed, params, constants,
                      sample_period, discretization):
    u = unscented_views(ws.work, ws.covariance.shape[0], ws.measurement_noise.shape[0])
    return ukf_step(ws.state, ws.covariance, u_sa, u_sb, z_sa, z_sb, ws.process_noise,
                    ws.measurement_noise, constants, sample_period, discretization,
                    u.weights_mean, u.weights_covariance, u.spread[0], u.buffers,
                    ws.innovation)


@njit(cache=True)
def estimator_step(code, ws, u_sa, u_sb, z_sa, z_sb, true_speed, params, constants,
                   sample_period, discretization):
    """One period of the estimator ``code``: from t_k to t_k+1, the workspace in place.

    Parameters
    ----------
    code : int
        :attr:`EstimatorSpec.code`.
    ws : Workspace
        The estimator's arrays; updated.
    u_sa, u_sb : float
        Voltage applied over [t_k, t_k+1), V.
    z_sa, z_sb : float
        Stator current sampled at t_k+1, A.
    true_speed : float
        Encoder speed at t_k+1, electrical rad/s (read only by the estimators that
        need it).
    params : ndarray
        Packed motor parameters of the estimator's model of the motor.
    constants : tuple of float
        :func:`~.filter_model.filter_constants` of ``params`` and ``sample_period``.
    sample_period : float
        T, s.
    discretization : int
        Filter model code of the paper's EKF (:data:`~.filter_model.ZOH` or
        :data:`~.filter_model.EULER`).

    Returns
    -------
    int
        A code of :mod:`imekf.estimators.status`.
    """
    schedule_speed_noise(ws.schedule, ws.process_noise, ws.state)  # no-op unless on
    arguments = (code, ws, u_sa, u_sb, z_sa, z_sb, true_speed, params, constants,
                 sample_period, discretization)
    if code == EKF:
        return _paper_ekf_family(*arguments)
    if (code == EKF_LOAD or code == EKF_RR or code == EKF_RR_SENSORLESS or code == EKF_RS
            or code == EKF_RS_RR or code == EKF_SAT_RS_RR or code == EKF_SAT_RS_RR_LOAD
            or code == EKF_LM):
        return _variant_family(*arguments)
    if code == CURRENT_MODEL or code == MRAS:
        return _flux_model_family(*arguments)
    if code == EKF_SAT:
        return _saturation_family(*arguments)
    if code == UKF:
        return _unscented_family(*arguments)
    return UNKNOWN_ESTIMATOR


class PaperEkfInLoop(NamedTuple):
    """A compiled loop's estimator when it is the paper's EKF (:func:`loop_estimator`)."""

    code: int


class VariantEkfInLoop(NamedTuple):
    """... an EKF with extra states (load torque, R_s, R_r)."""

    code: int


class FluxModelInLoop(NamedTuple):
    """... the current model or the MRAS."""

    code: int


class SaturationEkfInLoop(NamedTuple):
    """... the saturation-aware EKF."""

    code: int


class UnscentedInLoop(NamedTuple):
    """... the UKF."""

    code: int


class AnyEstimatorInLoop(NamedTuple):
    """... an estimator of no family below: :func:`estimator_step`, every branch."""

    code: int


LOOP_FAMILIES = (
    (PaperEkfInLoop, (EKF,), _paper_ekf_family),
    (VariantEkfInLoop, (EKF_LOAD, EKF_RR, EKF_RR_SENSORLESS, EKF_RS, EKF_RS_RR,
                         EKF_SAT_RS_RR, EKF_SAT_RS_RR_LOAD, EKF_LM),
     _variant_family),
    (FluxModelInLoop, (CURRENT_MODEL, MRAS), _flux_model_family),
    (SaturationEkfInLoop, (EKF_SAT,), _saturation_family),
    (UnscentedInLoop, (UKF,), _unscented_family),
)
"""(argument type, estimator codes, step) of each family of estimators that a compiled
loop holds alone (:func:`loop_estimator`)."""


def loop_estimator(code: int):
    """The estimator ``code`` as a compiled loop takes it (:func:`loop_estimator_step`):
    a ``NamedTuple`` whose type names its family (:data:`LOOP_FAMILIES`).

    Numba compiles a loop once per argument type, so that each family's loop holds that
    family's estimators alone: a run compiles only the estimator it needs, the rest of
    the loop (plant, inverter, controller) being loaded from the cache once compiled for
    any of them (compile times in docs/performance.md, "Compile time"). A code of no
    family gets the loop of :func:`estimator_step`, which holds every estimator.
    """
    for kind, codes, _ in LOOP_FAMILIES:
        if code in codes:
            return kind(code)
    return AnyEstimatorInLoop(code)


def loop_estimator_step(estimator, ws, u_sa, u_sb, z_sa, z_sb, true_speed, params, constants,
                        sample_period, discretization):
    """:func:`estimator_step` of ``estimator`` (a :func:`loop_estimator`, or a
    :class:`~.c_in_loop.CInLoop`: the exported C's step, :func:`~.c_in_loop.c_in_loop_step`),
    arguments and result as there. Plain Python: that call. Compiled: the step of the
    family its type names, chosen when the caller is compiled (:func:`_loop_estimator_step`)."""
    if isinstance(estimator, CInLoop):
        return c_in_loop_step(estimator, ws, u_sa, u_sb, z_sa, z_sb)
    return estimator_step(estimator.code, ws, u_sa, u_sb, z_sa, z_sb, true_speed, params,
                          constants, sample_period, discretization)


def _loop_estimator_step(estimator, ws, u_sa, u_sb, z_sa, z_sb, true_speed, params, constants,
                         sample_period, discretization):
    """The compiled :func:`loop_estimator_step`, chosen by the estimator's type."""
    kind = getattr(estimator, "instance_class", None)
    if kind is CInLoop:
        def exported_c(estimator, ws, u_sa, u_sb, z_sa, z_sb, true_speed, params, constants,
                       sample_period, discretization):
            return c_in_loop_step(estimator, ws, u_sa, u_sb, z_sa, z_sb)

        return exported_c
    step = next((step for family, _, step in LOOP_FAMILIES if family is kind), None)
    if step is None:
        def any_estimator(estimator, ws, u_sa, u_sb, z_sa, z_sb, true_speed, params,
                          constants, sample_period, discretization):
            return estimator_step(estimator.code, ws, u_sa, u_sb, z_sa, z_sb, true_speed,
                                  params, constants, sample_period, discretization)

        return any_estimator

    def family(estimator, ws, u_sa, u_sb, z_sa, z_sb, true_speed, params, constants,
               sample_period, discretization):
        schedule_speed_noise(ws.schedule, ws.process_noise, ws.state)  # as there
        return step(estimator.code, ws, u_sa, u_sb, z_sa, z_sb, true_speed, params,
                    constants, sample_period, discretization)

    return family


def _register_overload() -> None:
    from numba.extending import overload

    overload(loop_estimator_step, inline="always")(_loop_estimator_step)


on_numba(_register_overload)  # with Numba, before anything compiles


@njit(cache=True, nogil=True)
def run_record(code, ws, stator_voltage, stator_current, params, constants, sample_period,
               discretization, start, stop, states, covariance_diagonal, innovations):
    """Estimator ``code`` over rows [start, stop) of a record, the workspace in place.

    The timing of :func:`imekf.estimators.ekf_kernel.run_sequence`: row k holds the
    current sampled at t_k and the voltage applied over [t_k, t_k+1); output row k is the
    estimate at t_k (for k > 0, stepped from row k-1 with voltage k-1 and current k; row
    0 is the initial state). Consecutive ranges continue exactly.

    Parameters
    ----------
    code : int
        :attr:`EstimatorSpec.code` of an estimator that needs no true speed.
    ws : Workspace
        The estimator's arrays; updated.
    stator_voltage, stator_current : ndarray, shape (N, 2)
        V and A.
    params : ndarray
        Packed motor parameters.
    constants : tuple of float
        :func:`~.filter_model.filter_constants` of ``params`` and ``sample_period``.
    sample_period : float
        T, s.
    discretization : int
        Filter model code of the paper's EKF.
    start, stop : int
        Rows to run.
    states : ndarray, shape (N, 6) or (N, 7)
        Output: state entries 0-5 (or 0-6, for ``ekf-rs-rr``'s second extra state) per
        row.
    covariance_diagonal : ndarray, shape (N, 5)
        Output: the diagonal of P (first five entries) per row.
    innovations : ndarray, shape (N, 2)
        Output: the current innovation per row, A (zero for row 0).

    Returns
    -------
    (int, int)
        (status, row): (OK, -1), or the failure code and the row where it happened.
    """
    for k in range(start, stop):
        if k > 0:
            status = estimator_step(code, ws, stator_voltage[k - 1, 0], stator_voltage[k - 1, 1],
                                    stator_current[k, 0], stator_current[k, 1], 0.0, params,
                                    constants, sample_period, discretization)
            if status != 0:
                return status, k
        for m in range(states.shape[1]):
            states[k, m] = ws.state[m]
        for m in range(5):
            covariance_diagonal[k, m] = ws.covariance[m, m]
        innovations[k, 0] = ws.innovation[0] if k > 0 else 0.0
        innovations[k, 1] = ws.innovation[1] if k > 0 else 0.0
    return 0, -1
