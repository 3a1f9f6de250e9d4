"""The paper's Extended Kalman Filter for rotor speed and rotor flux: Python API.

:class:`EkfConfig` holds every value the paper leaves out (sample period, Q,
R, P0, initial state, discretization), each a named default with its source.
:func:`run_ekf` runs a whole record in one compiled call;
:class:`ExtendedKalmanFilter` steps one sample at a time. The compiled
recursion is :mod:`imekf.estimators.ekf_kernel`, the filter models
:mod:`imekf.estimators.filter_model`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields

import numpy as np

from imekf.errors import DivergenceError, ParameterError
from imekf.estimators import ekf_kernel as kernel
from imekf.estimators import status as status_codes
from imekf.estimators.filter_model import (
    DEFAULT_ZOH_REUSE_TOLERANCE,
    DISCRETIZATIONS,
    filter_constants,
)
from imekf.frames import polar
from imekf.motor.model import model_coefficients
from imekf.motor.parameters import MotorParameters
from imekf.precompiled import fast
from imekf.validation import check_choice, check_flag, check_number, number_tuple

DEFAULT_SAMPLE_PERIOD = 100e-6
"""s. Not in the paper; 10 kHz is the usual PWM and control rate of a
TMS320LF2407A drive like the paper's."""


DEFAULT_SPEED_NOISE_FOLLOWS_ACCELERATION = True
"""Whether the speed process noise follows the commanded acceleration by default
(:attr:`EkfConfig.speed_noise_follows_acceleration`). On: measured (python
benchmarks/speed_noise_acceleration.py) it meets the magnetise-from-zero target (motulator's
2.80 / 6.78 rpm, docs/drive.md)
with the defaults and leaves every other `imekf compare` cell of the paper's EKF bit for
bit but the three of `real-world`, where that EKF loses the speed either way (within
0.03 %); a log has no reference, so nothing changes there."""
DEFAULT_RAMP_LAG_BUDGET_RPM = 3.0
"""rpm: the lag budget L of the acceleration rule. Not in the paper; the smallest of the
budgets measured (1, 2, 2.5, 3, 4 rpm) that leaves the scenarios with 12-bit, 20 mA
sensors untouched (smaller ones widen their filters during ramps and let in sensor
noise: at 2 rpm `field-weakening`'s maximum error grows from 7.3 to 8.0 rpm) while
`magnetise-from-zero` meets 2.80 / 6.78 rpm (2.21 / 5.05 rpm; docs/drive.md)."""
RAMP_LAG_BUDGET_RANGE_RPM = (0.01, 1000.0)
"""rpm: the accepted lag budgets (bounds included)."""
DEFAULT_RAMP_FLUX_FLOOR = 0.05
"""Wb: psi_floor of the acceleration rule: about 5 % of the shipped motors' rated flux
(0.8 - 1 Wb), where the speed is barely observable; below the 0.107 Wb at which
`magnetise-from-zero`'s ramp starts, so it does not bind there (0.1 Wb gives the same
result, measured)."""
RAMP_FLUX_FLOOR_RANGE = (1e-4, 10.0)
"""Wb: the accepted flux floors (bounds included)."""
MEASURED_ZOH_REUSE_TOLERANCE = 1.0
"""Electrical rad/s: the reuse tolerance measured in docs/performance.md ("The ZOH
coefficients reused"), for :attr:`EkfConfig.zoh_reuse_tolerance`: on the benchmark's loaded
2.2 kW record and a start-up ramp it meets 300x filterpy while the estimates' error against
the plant's true speed and flux stays the same to the digits stated there. Not the default
(:data:`~imekf.estimators.filter_model.DEFAULT_ZOH_REUSE_TOLERANCE`, 0: the exact step)."""


def check_range(owner: str, name: str, value, bounds: tuple[float, float], unit: str) -> None:
    """A finite number within ``bounds`` (included), else a ParameterError naming the key,
    the value and the range."""
    check_number(owner, name, value, positive=False)
    low, high = bounds
    if not low <= value <= high:
        raise ParameterError(f"{owner}.{name} must be in {low:g} .. {high:g} {unit}, "
                             f"got {value!r}")


PER_STEP_KEYS = {
    "process_noise_current": ("process_noise_current_density", "A^2"),
    "process_noise_flux": ("process_noise_flux_density", "Wb^2"),
    "process_noise_speed": ("process_noise_speed_density", "(rad/s)^2"),
}
"""Per-step Q keys that imekf does not take, and the densities to give instead.
They are refused, never converted silently: a per-step value means a different filter
at each sample period."""


def per_step_message(key: str, value) -> str:
    """Why a per-step Q key is refused, and the density it would be at 100 us."""
    density, unit = PER_STEP_KEYS[key]
    try:
        at_100us = f" ({value!r} {unit} per step at 100 us is {float(value) / 1e-4:.6g})"
    except (TypeError, ValueError):
        at_100us = ""
    return (f"ekf.{key} (per step) is ambiguous: its meaning depends on the sample period; "
            f"give {density} = Q per step / T, in {unit}/s{at_100us}")


@dataclass(frozen=True)
class EkfConfig:
    """Settings of the speed and flux EKF (SI units; Q as continuous-time spectral
    densities, per second; R per sample).

    Q_k = q_c T for each state (:attr:`process_noise`): for a random walk
    dx/dt = w(t) with white w of spectral density q_c, the variance gained over one
    period T is exactly q_c T, so the same densities describe the same motor at any
    sample period and changing T does not retune the filter. (For the currents and
    fluxes, whose Q stands for model error, q_c T is the first-order term of the
    integral of the transition over the period.) The defaults are the per-step values
    that were tuned at 100 us, divided by 100 us, so results at 100 us stand.

    Parameters
    ----------
    sample_period : float or None
        T, s. None (default): the period of what the filter runs on, the drive's
        (:attr:`DriveConfig.sample_period`) or the log's (``imekf estimate``), and
        :data:`DEFAULT_SAMPLE_PERIOD` (100 us) for :func:`run_ekf` on bare arrays. A
        value that contradicts the drive's or the log's is refused
        (:meth:`at_sample_period`).
    discretization : str
        Filter model: ``"zoh"`` (exact zero-order hold of the electrical model
        with the speed frozen over T; default, chosen by measurement, see
        docs/estimator.md) or ``"euler"`` (the paper's forward Euler step).
    process_noise_current_density : float
        q_c of i_sa, i_sb, A^2/s (continuous-time spectral density; the filter's
        per-sample Q entry is q_c T, see :attr:`process_noise`). Default 4 A^2/s:
        (0.02 A)^2 per 100 us step, the current a 1 % voltage error drives through
        sigma L_s in one period on the shipped motors; it mainly sets how much the
        currents are trusted over the model.
    process_noise_flux_density : float
        q_c of psi_ra, psi_rb, Wb^2/s. Default 1e-4 Wb^2/s: (1e-4 Wb)^2 per 100 us
        step (flux changes slowly: tau_r of 0.1 to 1.4 s).
    process_noise_speed_density : float
        q_c of omega_r, (electrical rad/s)^2/s: the intensity of the speed random
        walk. Default 2500 (rad/s)^2/s: (0.5 rad/s)^2 per 100 us step. With the default
        q_i it gives the speed estimate a bandwidth of about eta |psi_r| sqrt(q_w / q_i)
        (:func:`speed_bandwidth`): 81 rad/s on the paper's motor at its 0.82 Wb, a lag
        of 16 rpm behind a 1500 rpm/s ramp, five times that at a fifth of the flux and
        the same acceleration. A higher q_w (or lower q_i) shortens the lag and raises
        the steady noise of the estimate about as much as the bandwidth (docs/drive.md,
        "The speed process noise: lag against noise").
    measurement_noise : float
        R diagonal, A^2 per sample (the variance of one sampled current, which does
        not depend on the sample period). Default (0.05 A)^2, a little above the
        noise of a 12-bit current channel of a few amperes.
    initial_covariance : tuple of 5 float
        P0 diagonal (A^2, A^2, Wb^2, Wb^2, (rad/s)^2). Default: 1 A^2 on the
        currents, 0.1 Wb^2 on the fluxes (about a third of a rated flux of roughly
        1 Wb) and (200 rad/s)^2 on the speed (an estimate started at zero may be
        far from the truth). Measured on the shipped motors at rated and no
        load (benchmarks/accuracy_discretization.py data): 1 Wb^2 lets the first
        corrections throw the flux estimate to 20 Wb and the speed through
        -900 rpm before it converges in 0.2 to 0.25 s; 0.1 Wb^2 converges
        within 0.5 % of rated speed in 0.02 to 0.065 s with no overshoot.
    initial_state : tuple of 5 float
        x0 = [i_sa, i_sb, psi_ra, psi_rb, omega_r] (A, Wb, electrical rad/s);
        default all zero (standstill, de-energised).
    speed_noise_follows_acceleration : bool
        In a drive, raise the speed density while the speed reference ramps, so that
        the estimate's lag behind the commanded acceleration a* (electrical rad/s^2)
        stays within ``ramp_lag_budget_rpm``: q_w(k) = max(q_w,
        q_i (|a*| / (eta max(|psi_r_hat|, psi_floor) L))^2) (:mod:`.speed_noise`,
        docs/drive.md, "The speed process noise that follows the acceleration"). With
        a* = 0 (constant speed, load steps, speed steps; every log, which has no
        reference) the filter is the constant-Q one, bit for bit. Applies to the
        estimators whose speed is a random walk (``ekf``, ``ekf-rr-sensorless``).
        Default :data:`DEFAULT_SPEED_NOISE_FOLLOWS_ACCELERATION`.
    ramp_lag_budget_rpm : float
        L, the tolerated lag of the speed estimate behind a ramp, mechanical rpm (> 0;
        electrical rad/s inside). Default :data:`DEFAULT_RAMP_LAG_BUDGET_RPM`.
    ramp_flux_floor : float
        psi_floor, Wb (> 0): the flux estimate's magnitude used by the rule is at least
        this, which bounds q_w while the motor is de-energised. Default
        :data:`DEFAULT_RAMP_FLUX_FLOOR`.
    zoh_reuse_tolerance : float
        h, electrical rad/s (>= 0). 0 (default,
        :data:`~imekf.estimators.filter_model.DEFAULT_ZOH_REUSE_TOLERANCE`): the exact ZOH
        model at every step. h > 0: a faster approximation of it for records
        (:func:`run_ekf`, ``imekf estimate``): the model's 12 speed-dependent
        coefficients are computed at the multiple of 2 h nearest the speed estimate,
        kept while that grid point stays, and moved to the estimate to first order
        (:func:`~imekf.estimators.filter_model.reused_zoh_model`). The model's error
        grows as h^2 (Phi) and h (its speed column). Measured at
        :data:`MEASURED_ZOH_REUSE_TOLERANCE` = 1 rad/s (docs/performance.md, "The ZOH
        coefficients reused"): the step about a quarter faster, estimates moved by
        about 1e-2 rad/s, their error against the true speed unchanged to four digits.
        Ignored with ``discretization = "euler"``; the closed loop of a drive
        (``imekf simulate``, ``compare``, ``reproduce``), the EKF variants, the batch and
        ``imekf export-c`` run the exact step.
    """

    sample_period: float | None = None
    discretization: str = "zoh"
    process_noise_current_density: float = 0.02**2 / DEFAULT_SAMPLE_PERIOD
    process_noise_flux_density: float = 1e-4**2 / DEFAULT_SAMPLE_PERIOD
    process_noise_speed_density: float = 0.5**2 / DEFAULT_SAMPLE_PERIOD
    measurement_noise: float = 0.05**2
    initial_covariance: tuple[float, float, float, float, float] = (1.0, 1.0, 0.1, 0.1, 200.0**2)
    initial_state: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    speed_noise_follows_acceleration: bool = DEFAULT_SPEED_NOISE_FOLLOWS_ACCELERATION
    ramp_lag_budget_rpm: float = DEFAULT_RAMP_LAG_BUDGET_RPM
    ramp_flux_floor: float = DEFAULT_RAMP_FLUX_FLOOR
    zoh_reuse_tolerance: float = DEFAULT_ZOH_REUSE_TOLERANCE

    def __post_init__(self) -> None:
        check_number("ekf", "sample_period", self.sample_period, allow_none=True)
        check_choice("ekf", "discretization", self.discretization, list(DISCRETIZATIONS))
        for name in ("process_noise_current_density", "process_noise_flux_density",
                     "process_noise_speed_density", "measurement_noise"):
            check_number("ekf", name, getattr(self, name))
        object.__setattr__(self, "initial_covariance", number_tuple(
            "ekf", "initial_covariance", self.initial_covariance, 5, positive=True))
        object.__setattr__(self, "initial_state", number_tuple(
            "ekf", "initial_state", self.initial_state, 5))
        check_flag("ekf", "speed_noise_follows_acceleration",
                   self.speed_noise_follows_acceleration)
        check_range("ekf", "ramp_lag_budget_rpm", self.ramp_lag_budget_rpm,
                    RAMP_LAG_BUDGET_RANGE_RPM, "rpm")
        check_range("ekf", "ramp_flux_floor", self.ramp_flux_floor, RAMP_FLUX_FLOOR_RANGE,
                    "Wb")
        check_number("ekf", "zoh_reuse_tolerance", self.zoh_reuse_tolerance, allow_zero=True)
        object.__setattr__(self, "zoh_reuse_tolerance", float(self.zoh_reuse_tolerance))

    @property
    def resolved_sample_period(self) -> float:
        """T, s: :attr:`sample_period`, or :data:`DEFAULT_SAMPLE_PERIOD` when unset."""
        return DEFAULT_SAMPLE_PERIOD if self.sample_period is None else self.sample_period

    def at_sample_period(self, sample_period: float, source: str) -> EkfConfig:
        """This config running at ``sample_period`` (s), the period of ``source`` (the
        drive, a log): an unset :attr:`sample_period` takes it, an equal one (within
        1 ppm) stays, a different one is refused, never silently replaced.

        Raises
        ------
        ParameterError
            Naming both periods (:meth:`check_sample_period`).
        """
        self.check_sample_period(sample_period, source)
        return self.with_changes(sample_period=float(sample_period))

    def check_sample_period(self, sample_period: float, source: str) -> None:
        """Refuse a set :attr:`sample_period` that differs (by more than 1 ppm) from
        ``sample_period`` (s), the period of ``source``, naming both."""
        if self.sample_period is not None and not math.isclose(
                self.sample_period, sample_period, rel_tol=1e-6, abs_tol=0.0):
            raise ParameterError(
                f"ekf.sample_period = {self.sample_period!r} s contradicts the sample period "
                f"of {source} ({sample_period!r} s); leave it out to use {source}'s")

    @property
    def process_noise_per_step(self) -> tuple[float, float, float]:
        """(current A^2, flux Wb^2, speed (rad/s)^2): Q_k = q_c T at
        :attr:`resolved_sample_period`."""
        T = self.resolved_sample_period
        return (self.process_noise_current_density * T, self.process_noise_flux_density * T,
                self.process_noise_speed_density * T)

    @property
    def process_noise(self) -> np.ndarray:
        """Q of one sample period, shape (5, 5): diag(q_c) T (:attr:`process_noise_per_step`)."""
        q_i, q_psi, q_w = self.process_noise_per_step
        return np.diag([q_i, q_i, q_psi, q_psi, q_w])

    @property
    def measurement_covariance(self) -> np.ndarray:
        """R, shape (2, 2)."""
        return np.eye(2) * self.measurement_noise

    @property
    def initial_covariance_matrix(self) -> np.ndarray:
        """P0, shape (5, 5)."""
        return np.diag(self.initial_covariance)

    @property
    def discretization_code(self) -> int:
        return DISCRETIZATIONS[self.discretization]

    def with_changes(self, **changes) -> EkfConfig:
        """A copy with some fields replaced (validated again)."""
        names = {f.name for f in fields(self)}
        for key in changes:
            if key in PER_STEP_KEYS:
                raise ParameterError(per_step_message(key, changes[key]))
        unknown = set(changes) - names
        if unknown:
            raise ParameterError(f"unknown ekf setting(s): {', '.join(sorted(unknown))}")
        return EkfConfig(**{**{n: getattr(self, n) for n in names}, **changes})


@dataclass(frozen=True)
class EstimateResult:
    """Estimates at each sample instant (one row per input row).

    Attributes
    ----------
    time : ndarray, shape (N,)
        s.
    stator_current : ndarray, shape (N, 2)
        Estimated stator current alpha, beta, A.
    rotor_flux : ndarray, shape (N, 2)
        Estimated rotor flux alpha, beta, Wb.
    electrical_speed : ndarray, shape (N,)
        Estimated rotor speed, electrical rad/s.
    covariance_diagonal : ndarray, shape (N, 5)
        Diagonal of P after each update (A^2, Wb^2, (rad/s)^2).
    innovation : ndarray, shape (N, 2)
        Measured minus predicted current, A.
    pole_pairs : int
        To convert the speed to rpm.
    config : EkfConfig
        The settings that made it.
    nis : ndarray, shape (N,)
        Normalised innovation squared y^T S^-1 y per sample (dimensionless),
        y the innovation (the residual z - H x~) and S = H P~ H^T + R its covariance
        at that step.
        If the filter's model and Q, R describe the data, it is chi-square
        distributed with 2 degrees of freedom (the two measured currents):
        mean 2, and 95 % of the samples below 5.99. A mean well above 2 says
        the filter trusts its prediction too much (Q or R too small, or the
        model is wrong), well below 2 that Q or R are too large. Rows where the
        filter is still converging from its initial state are not
        representative. None if the result was made without diagnostics.
    log_likelihood : ndarray, shape (N,)
        log N(e; 0, S) = -(NIS + log det(2 pi S)) / 2 per sample (S in A^2),
        filterpy's ``log_likelihood``; :attr:`total_log_likelihood` is the sum.
        Of two tunings on the same record, the one with the larger sum
        explains the measured currents better.
    estimator : str
        The registry name of the estimator that made it (:func:`run_estimator` runs any
        that needs no true speed; for estimators without a covariance,
        ``covariance_diagonal``, ``innovation`` and the diagnostics are NaN or None).
    extra_states : dict of str to ndarray, shape (N,)
        The estimator's states beyond the paper's five, by
        :attr:`~imekf.estimators.registry.ExtraState.key` (``"load_torque"`` N m,
        ``"stator_resistance"``, ``"rotor_resistance"`` ohm), in the order of its
        :attr:`~imekf.estimators.registry.EstimatorSpec.extras` (their descriptors:
        symbol, unit, the truth a simulation compares them with); empty for the others.
    """

    time: np.ndarray
    stator_current: np.ndarray
    rotor_flux: np.ndarray
    electrical_speed: np.ndarray
    covariance_diagonal: np.ndarray
    innovation: np.ndarray
    pole_pairs: int
    config: EkfConfig = field(repr=False)
    nis: np.ndarray | None = field(default=None, repr=False)
    log_likelihood: np.ndarray | None = field(default=None, repr=False)
    estimator: str = "ekf"
    extra_states: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    @classmethod
    def from_rows(cls, time, states, covariance_diagonal, innovation, motor: MotorParameters,
                  config: EkfConfig, **optional) -> EstimateResult:
        """A result from per-row arrays: ``states`` (N, >= 5) in the state layout, the
        covariance diagonal (N, 5), the innovations (N, 2); ``optional`` fields by name."""
        return cls(time=time, stator_current=states[:, 0:2], rotor_flux=states[:, 2:4],
                   electrical_speed=states[:, 4], covariance_diagonal=covariance_diagonal,
                   innovation=innovation, pole_pairs=motor.pole_pairs, config=config,
                   **optional)

    @property
    def total_log_likelihood(self) -> float:
        """Sum of :attr:`log_likelihood` over the record."""
        return float(np.sum(self.log_likelihood))

    @property
    def mean_nis(self) -> float:
        """Mean of :attr:`nis` over the record (about 2 for a consistent filter)."""
        return float(np.mean(self.nis))

    @property
    def flux_magnitude(self) -> np.ndarray:
        """|psi_r|, Wb."""
        return polar(self.rotor_flux)[0]

    @property
    def flux_angle(self) -> np.ndarray:
        """Rotor flux angle in the stationary frame, rad in (-pi, pi]."""
        return polar(self.rotor_flux)[1]

    @property
    def speed_rpm(self) -> np.ndarray:
        """Estimated mechanical speed, rpm."""
        return self.electrical_speed * 60.0 / (2.0 * math.pi * self.pole_pairs)


def speed_bandwidth(motor: MotorParameters, flux: float, config: EkfConfig) -> float:
    """Approximate bandwidth of the EKF's speed estimate, rad/s: eta |psi_r| sqrt(q_w / q_i).

    The speed enters the current equations as eta omega_r psi_r (eta = L_m / (sigma L_s
    L_r), :func:`imekf.motor.model.model_coefficients`), so with the currents measured
    well (R small against the current model noise) a current increment over T measures
    the speed with variance q_i T / (eta |psi_r| T)^2: a continuous measurement of
    omega_r with noise density q_i / (eta |psi_r|)^2. A random walk of density q_w
    observed so is estimated by a first-order Kalman-Bucy filter of bandwidth
    sqrt(q_w / r) = eta |psi_r| sqrt(q_w / q_i), which follows a speed ramp of slope a
    (electrical rad/s^2) with the lag a / bandwidth. It does not depend on the sample
    period (Q per step is q_c T for both). An approximation: it neglects R and the
    flux states; measured in the drive it is within 20 % of the ramp lag while the
    current noise dominates (docs/drive.md, "The speed process noise: lag against
    noise").

    Parameters
    ----------
    motor : MotorParameters
        The filter's motor.
    flux : float
        Rotor flux magnitude, Wb.
    config : EkfConfig
        Its q_i (``process_noise_current_density``, A^2/s) and q_w
        (``process_noise_speed_density``, (electrical rad/s)^2/s).

    Returns
    -------
    float
        Bandwidth, rad/s.
    """
    _, eta, _, _ = model_coefficients(motor.pack())
    return float(eta * abs(flux) * math.sqrt(config.process_noise_speed_density
                                             / config.process_noise_current_density))


def prepare_record(stator_voltage, stator_current, config: EkfConfig, time=None):
    """Checked arrays of a record: (voltage (N, 2), current (N, 2), T in s, time (N,) in s),
    the time k T unless given; ParameterError for shapes or fewer than 2 rows."""
    current = as_record("stator_current", stator_current)
    n = current.shape[0]
    voltage = as_record("stator_voltage", stator_voltage, n)
    if n < 2:
        raise ParameterError(f"an estimator needs at least 2 samples, got {n}")
    T = config.resolved_sample_period
    t = np.arange(n) * T if time is None else np.asarray(time, float)
    return voltage, current, T, t


def as_record(name: str, values, n: int | None = None) -> np.ndarray:
    """``values`` as a C-contiguous float64 array of shape (N, 2) (N = ``n`` if given);
    ParameterError naming ``name`` otherwise."""
    array = np.ascontiguousarray(values, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 2:
        raise ParameterError(f"{name} must have shape (N, 2), got {array.shape}")
    if n is not None and array.shape[0] != n:
        raise ParameterError(f"{name} has {array.shape[0]} rows, expected {n}")
    return array


CHUNK_ROWS = 250_000
"""Rows per compiled call when :func:`run_ekf` reports progress."""


def run_ekf(
    motor: MotorParameters,
    stator_voltage: np.ndarray,
    stator_current: np.ndarray,
    config: EkfConfig | None = None,
    time: np.ndarray | None = None,
    progress: Callable[[float], None] | None = None,
) -> EstimateResult:
    """Estimate speed and rotor flux over a whole record (compiled).

    Parameters
    ----------
    motor : MotorParameters
        The filter's model of the motor.
    stator_voltage : array_like, shape (N, 2)
        Alpha-beta voltage, V; row k is applied over [t_k, t_k+1).
    stator_current : array_like, shape (N, 2)
        Alpha-beta current sampled at t_k, A.
    config : EkfConfig, optional
        Settings; defaults of :class:`EkfConfig` if omitted.
    time : array_like, shape (N,), optional
        Sample instants for the result and error messages; k T by default.
    progress : callable, optional
        Called with the fraction done (0 to 1) after each chunk of
        :data:`CHUNK_ROWS` rows; without it the record runs in one call.

    Returns
    -------
    EstimateResult
        Row 0 is the initial state corrected with the current at t_0.

    Raises
    ------
    DivergenceError
        With the sample index and time where the filter failed.
    """
    config = EkfConfig() if config is None else config
    voltage, current, T, t = prepare_record(stator_voltage, stator_current, config, time)
    n = len(t)
    states = np.empty((n, 5))
    diag = np.empty((n, 5))
    innovations = np.empty((n, 2))
    nis = np.empty(n)
    log_likelihood = np.empty(n)
    x = np.array(config.initial_state)
    P = config.initial_covariance_matrix
    run_in_chunks(lambda start, stop: fast(kernel.run_sequence)(  # C-contiguous float64
        x, P, voltage, current, config.process_noise, config.measurement_covariance,
        motor.pack(), T, config.discretization_code, start, stop,
        states, diag, innovations, config.zoh_reuse_tolerance, nis, log_likelihood,
    ), t, "EKF", progress)
    return EstimateResult.from_rows(t, states, diag, innovations, motor, config, nis=nis,
                               log_likelihood=log_likelihood)


def run_in_chunks(run_chunk: Callable[[int, int], tuple[int, int]], time: np.ndarray,
                  label: str, progress: Callable[[float], None] | None) -> None:
    """Run a compiled record loop over all rows: in one call, or in chunks of
    :data:`CHUNK_ROWS` with ``progress(fraction)`` after each.

    Parameters
    ----------
    run_chunk : callable
        ``run_chunk(start, stop) -> (status, row)`` runs rows [start, stop).
    time : ndarray, shape (N,)
        Sample instants, s, for the message.
    label : str
        What diverged, for the message.
    progress : callable or None

    Raises
    ------
    DivergenceError
        With the row and time of the first failure.
    """
    n = len(time)
    chunk = n if progress is None else CHUNK_ROWS
    for start in range(0, n, chunk):
        stop = min(start + chunk, n)
        status, index = run_chunk(start, stop)
        if status != status_codes.OK:
            raise divergence_error(label, status, index, time)
        if progress is not None:
            progress(stop / n)


def divergence_error(label: str, status: int, index: int, time: np.ndarray) -> DivergenceError:
    """The error of an estimator ``label`` that failed with ``status`` at row ``index``
    (from 0) of a record sampled at ``time`` (s)."""
    return DivergenceError(
        f"{label} diverged at row {index + 1} (rows counted from 1; "
        f"t = {time[index]:.6g} s): {status_codes.status_message(status)}",
        sample_index=int(index),
        time=float(time[index]),
    )


class ExtendedKalmanFilter:
    """The speed and flux EKF, one sample at a time (for loops written in Python).

    Each :meth:`step` calls the compiled kernel once (about a microsecond of
    call overhead); for whole records use :func:`run_ekf`, and for the closed
    loop the compiled simulation calls the kernel directly.

    Parameters
    ----------
    motor : MotorParameters
        The filter's model of the motor.
    config : EkfConfig, optional
        Settings.
    """

    def __init__(self, motor: MotorParameters, config: EkfConfig | None = None):
        self.motor = motor
        self.config = EkfConfig() if config is None else config
        self._constants = filter_constants(motor.pack(), self.config.resolved_sample_period)
        self._Q = self.config.process_noise
        self._R = self.config.measurement_covariance
        self._innovation = np.zeros(2)
        self.step_count = 0
        self.reset()

    def reset(self, state=None, covariance=None) -> None:
        """Restart from ``state`` (5,) and ``covariance`` (5, 5), or the config's."""
        state = np.array(self.config.initial_state if state is None else state, float)
        if state.shape != (5,) or not np.isfinite(state).all():
            raise ParameterError(f"state must be 5 finite numbers, got {state!r}")
        if covariance is None:
            covariance = self.config.initial_covariance_matrix
        covariance = np.array(covariance, float)
        if (covariance.shape != (5, 5) or not np.isfinite(covariance).all()
                or not np.array_equal(covariance, covariance.T)
                or not kernel.is_positive_definite(covariance)):
            raise ParameterError("covariance must be a symmetric positive definite 5 x 5 "
                                 "matrix of finite numbers")
        self.state = state
        self.covariance = covariance
        self.step_count = 0

    def correct(self, measured_current) -> np.ndarray:
        """Measurement update only (e.g. with the first current, before any step).

        Parameters
        ----------
        measured_current : array_like, shape (2,)
            Alpha-beta current at the current instant, A.
        """
        status = kernel.measurement_update(
            self.state, self.covariance, float(measured_current[0]),
            float(measured_current[1]), self._R, self._innovation,
        )
        if status == status_codes.OK:
            status = kernel.check_health(self.state, self.covariance)
        self._raise_on(status)
        return self.state.copy()

    def _raise_on(self, status: int) -> None:
        if status != status_codes.OK:
            k = self.step_count
            raise DivergenceError(
                f"EKF diverged at step {k} (t = {k * self.config.resolved_sample_period:.6g} s): "
                f"{status_codes.status_message(status)}",
                sample_index=k,
                time=k * self.config.resolved_sample_period,
            )

    def step(self, applied_voltage, measured_current) -> np.ndarray:
        """Predict over one period with the voltage applied during it, then
        correct with the current sampled at its end.

        Parameters
        ----------
        applied_voltage : array_like, shape (2,)
            Alpha-beta voltage over [t_k, t_k+1), V.
        measured_current : array_like, shape (2,)
            Alpha-beta current at t_k+1, A.

        Returns
        -------
        ndarray, shape (5,)
            The new estimate (a copy).
        """
        status = kernel.ekf_step(
            self.state, self.covariance, float(applied_voltage[0]), float(applied_voltage[1]),
            float(measured_current[0]), float(measured_current[1]), self._Q, self._R,
            self._constants, self.config.resolved_sample_period, self.config.discretization_code,
            self._innovation,
        )
        self.step_count += 1
        self._raise_on(status)
        return self.state.copy()

    @property
    def innovation(self) -> np.ndarray:
        """Last measured minus predicted current, A."""
        return self._innovation.copy()
