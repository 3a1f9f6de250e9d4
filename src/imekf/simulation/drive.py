"""The closed-loop drive: induction motor, inverter, current sensing, EKF and FOC.

:func:`simulate_drive` runs the compiled loop of :mod:`imekf.simulation.drive_loop`
(timing documented there) for a speed-reference and a load-torque
:class:`~imekf.simulation.profiles.Profile`, with the settings of a
:class:`DriveConfig`, and returns a :class:`DriveResult` of named arrays.

Every default of the sub-configurations of :class:`DriveConfig` is named, with its
reason, where the sub-configuration is defined (:mod:`imekf.inverter.config`,
:mod:`imekf.simulation.drive_config`, :mod:`imekf.control.config`). Those
left as ``None`` depend on the motor and are filled in by
:meth:`DriveConfig.resolve` from the nameplate and circuit of the motor the
drive is set up for (``model_motor``, by default the plant motor).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, replace

import numpy as np

from imekf.control.config import (
    CURRENT_LIMIT_FACTOR,
    DEFAULT_SPEED_BANDWIDTH,
    OVERCURRENT_TRIP_FACTOR,
    OVERSPEED_TRIP_FACTOR,
    TORQUE_LIMIT_FACTOR,
    ControllerConfig,
    LimitsConfig,
    default_field_weakening_gain,
)
from imekf.control.foc import controller_settings, make_controller_state
from imekf.errors import DivergenceError, ParameterError
from imekf.estimators.c_in_loop import CFilter
from imekf.estimators.ekf import DEFAULT_SAMPLE_PERIOD, EkfConfig
from imekf.estimators.registry import estimator_spec, loop_estimator, make_workspace
from imekf.estimators.status import OK, status_message
from imekf.frames import angle_difference, polar
from imekf.inverter.config import InverterConfig
from imekf.inverter.svm import limit_voltage
from imekf.motor.parameters import MotorParameters
from imekf.motor.plant import substeps_for
from imekf.motor.steady_state import operating_point
from imekf.simulation import drive_loop as loop
from imekf.simulation.drive_config import (
    ADC_FULL_SCALE_FACTOR,
    ESTIMATOR_VOLTAGES,
    EstimatorConfig,
    SensingConfig,
)
from imekf.simulation.profiles import Profile, as_profile
from imekf.validation import check_integer, check_number

CHUNK_TIME = 0.1
"""s of simulated time per compiled call; ``progress`` is called between calls."""

INVERTERS = {"averaged": loop.INVERTER_AVERAGED, "switched": loop.INVERTER_SWITCHED,
             "averaged-errors": loop.INVERTER_AVERAGED_ERRORS}
"""``InverterConfig.model`` names and their loop codes."""

SETTING_GROUPS = {"inverter": InverterConfig, "sensing": SensingConfig,
                  "controller": ControllerConfig, "limits": LimitsConfig,
                  "estimator": EstimatorConfig}
"""The sub-configurations of :class:`DriveConfig`: field name -> class."""

_NAMEPLATE_DEFAULTS = (("inverter", "dc_link_voltage"), ("sensing", "adc_full_scale"),
                       ("limits", "torque_limit"), ("limits", "current_limit"),
                       ("controller", "flux_reference"))
"""The settings (group, field) whose defaults (None) come from the nameplate."""


def setting_group(name: str) -> str | None:
    """The sub-configuration of :class:`DriveConfig` that holds a setting ``name`` (one
    of :data:`SETTING_GROUPS`), or None for a name none of them holds."""
    for group, cls in SETTING_GROUPS.items():
        if name in {f.name for f in fields(cls)}:
            return group
    return None


def default_dc_link_voltage(motor: MotorParameters) -> float:
    """sqrt(2) x rated line voltage, rounded to the volt: the DC link of a
    diode-bridge rectifier at light load (537 V for 380 V, 566 V for 400 V)."""
    return float(round(math.sqrt(2.0) * motor.nameplate("the default DC link").voltage))


def no_load_rotor_flux(motor: MotorParameters) -> float:
    """Rotor flux of the equivalent circuit at zero slip, rated voltage and
    frequency, Wb peak (= alpha-beta magnitude)."""
    return operating_point(motor, 0.0).rotor_flux_rms * math.sqrt(2.0)


@dataclass(frozen=True)
class DriveConfig:
    """Settings of the closed-loop drive (SI units; validated when built).

    The settings are grouped as a drive engineer sets a drive up, one sub-configuration
    per part of the drive, each validated where it is defined: the power stage and its
    modulator (:class:`~imekf.inverter.config.InverterConfig`), the sensors and what the
    estimator is fed (:class:`~imekf.simulation.drive_config.SensingConfig`), the
    control loops and the flux they hold
    (:class:`~imekf.control.config.ControllerConfig`), the torque and current limits and
    the protection trips (:class:`~imekf.control.config.LimitsConfig`), and the observer
    (:class:`~imekf.simulation.drive_config.EstimatorConfig`). The sample period and the
    seed belong to the whole drive. Checks that span groups or need the sample period
    are made here.

    Parameters
    ----------
    sample_period : float
        T, s: sampling, control, PWM and estimator period
        (:data:`~imekf.estimators.ekf.DEFAULT_SAMPLE_PERIOD`). ``estimator.ekf``'s
        sample period must be unset (it then takes this one) or equal to it; the
        inverter's dead time is shorter, its carrier frequency (when given) agrees with
        it, and the controller's flux injection is below half its rate.
    seed : int
        Seed of the current-sensor noise.
    inverter : InverterConfig
        DC link, inverter model, dead time, PWM update and carrier, overmodulation,
        dead-time compensation.
    sensing : SensingConfig
        Current-sensor noise, ADC, offsets and their calibration, the estimator's
        voltage, sensorless or sensored.
    controller : ControllerConfig
        Current and speed PIs, flux reference and build-up, field weakening, flux
        injection (its amplitude at most half the current limit).
    limits : LimitsConfig
        Torque, current and breakdown limits, overcurrent and overspeed trips.
    estimator : EstimatorConfig
        The estimator's name, the EKF's settings and the other estimators'.
    """

    sample_period: float = DEFAULT_SAMPLE_PERIOD
    seed: int = 0
    inverter: InverterConfig = field(default_factory=InverterConfig)
    sensing: SensingConfig = field(default_factory=SensingConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)

    def __post_init__(self) -> None:
        check_number("drive", "sample_period", self.sample_period)
        check_integer("drive", "seed", self.seed, minimum=0)
        for group, cls in SETTING_GROUPS.items():
            if not isinstance(getattr(self, group), cls):
                raise ParameterError(f"drive.{group} must be of type {cls.__name__}, got "
                                     f"{getattr(self, group)!r}")
        inverter, controller = self.inverter, self.controller
        if inverter.carrier_frequency is not None and not math.isclose(
                inverter.carrier_frequency, self.resolved_carrier_frequency, rel_tol=1e-6):
            per = inverter.samples_per_carrier
            raise ParameterError(
                f"drive.inverter.carrier_frequency = {inverter.carrier_frequency!r} Hz "
                f"contradicts sample_period = {self.sample_period!r} s with "
                f"{inverter.pwm_update} update ({per} sample(s) per carrier period: "
                f"{self.resolved_carrier_frequency:g} Hz); set sample_period = "
                f"{1.0 / (per * inverter.carrier_frequency):.6g} s")
        modelled = inverter.dead_time_compensation or \
            self.sensing.estimator_voltage == "reconstructed"  # the drive's model is used
        for name in ("dead_time", "compensation_dead_time")[:2 if modelled else 1]:
            if not getattr(inverter, name) < self.sample_period:
                raise ParameterError(
                    f"drive.inverter.{name} ({getattr(inverter, name)!r} s) must be shorter "
                    f"than sample_period ({self.sample_period!r} s)")
        if not controller.flux_injection_frequency < 0.5 / self.sample_period:
            raise ParameterError(
                f"drive.controller.flux_injection_frequency "
                f"({controller.flux_injection_frequency!r} Hz) must be below half the "
                f"sample rate ({0.5 / self.sample_period:g} Hz)")
        current_limit = self.limits.current_limit
        if current_limit is not None \
                and controller.flux_injection_amplitude > 0.5 * current_limit:
            raise ParameterError(
                f"drive.controller.flux_injection_amplitude "
                f"({controller.flux_injection_amplitude!r} A) must not exceed half the "
                f"current limit ({0.5 * current_limit:g} A, drive.limits.current_limit)")
        # one sample period: the EKF runs at the drive's; an [ekf] one must be unset (it
        # then follows the drive's, also when the drive's is changed) or equal
        self.estimator.ekf.check_sample_period(self.sample_period, "the drive")

    @property
    def resolved_carrier_frequency(self) -> float:
        """f_c = 1 / (n T), Hz, with n = 1 (single update) or 2 (double update)."""
        return 1.0 / (self.inverter.samples_per_carrier * self.sample_period)

    def with_changes(self, **changes) -> DriveConfig:
        """A copy with some settings replaced (validated again).

        Keys are the fields of :class:`DriveConfig`; a sub-configuration's value is a
        new sub-configuration or a mapping of changes to its fields, e.g.
        ``config.with_changes(sample_period=2e-4, inverter={"dead_time": 1e-6})``. A
        setting of a sub-configuration given alone (``dead_time=...``) is refused,
        naming the sub-configuration that holds it.
        """
        names = {f.name for f in fields(self)}
        for name in sorted(set(changes) - names):
            group = setting_group(name)
            if group is not None:
                raise ParameterError(f"drive setting {name} belongs in drive.{group}: "
                                     f"with_changes({group}={{{name!r}: ...}})")
            raise ParameterError(f"unknown drive setting {name}")
        for group in SETTING_GROUPS:
            value = changes.get(group)
            if isinstance(value, Mapping):
                unknown = set(value) - {f.name for f in fields(SETTING_GROUPS[group])}
                if unknown:
                    raise ParameterError(f"unknown drive.{group} setting(s): "
                                         f"{', '.join(sorted(unknown))}")
                changes[group] = replace(getattr(self, group), **value)
        estimator = changes.get("estimator", self.estimator)
        if "sample_period" in changes and estimator.ekf is self.estimator.ekf \
                and self.estimator.ekf.sample_period == self.sample_period:
            # the EKF's period is the drive's (a resolved config): it follows the new one
            changes["estimator"] = replace(
                estimator, ekf=self.estimator.ekf.with_changes(sample_period=None))
        return replace(self, **changes)

    def with_settings(self, settings: Mapping[str, object]) -> DriveConfig:
        """A copy with settings named by their place replaced: ``"sample_period"``,
        ``"seed"``, ``"estimator"`` (the estimator's name) or ``"group.field"`` with
        group one of :data:`SETTING_GROUPS` (``"inverter.dead_time"``); what a study's
        ``drive.`` axes and a scenario's tables name."""
        changes: dict[str, object] = {}
        for path, value in settings.items():
            group, _, name = path.partition(".")
            if path == "estimator":
                changes.setdefault("estimator", {})["name"] = value
            elif name and group in SETTING_GROUPS:
                changes.setdefault(group, {})[name] = value
            elif group in ("sample_period", "seed") and not name:
                changes[group] = value
            else:
                raise ParameterError(f"unknown drive setting {path}"
                                     + _place_hint(path))
        return self.with_changes(**changes)

    def resolve(self, motor: MotorParameters) -> DriveConfig:
        """This config with every motor-dependent default (None) filled in for ``motor``.

        Raises
        ------
        ParameterError
            If ``motor`` has no nameplate and a default that comes from it
            (DC link, ADC range, torque and current limits, flux reference) is
            not given; the message lists the settings to give.
        The EKF's sample period is filled in too (the drive's), so that the resolved
        config (:attr:`DriveResult.config`) states every value the run used.
        """
        if self._resolved(motor):
            return self  # what the replace below would build, field for field
        estimator = replace(self.estimator,
                            ekf=self.estimator.ekf.at_sample_period(self.sample_period,
                                                                    "the drive"))
        inverter, sensing, controller, limits = (self.inverter, self.sensing,
                                                 self.controller, self.limits)
        if not motor.has_nameplate:
            missing = [f"drive.{group}.{name}" for group, name in _NAMEPLATE_DEFAULTS
                       if getattr(getattr(self, group), name) is None]
            if controller.field_weakening and controller.field_weakening_gain is None:
                missing.append("drive.controller.field_weakening_gain (its default needs the "
                               "rated frequency; or field_weakening = false)")
            if missing:
                raise ParameterError(
                    f"motor {motor.name!r} has no nameplate ([motor.rated]), from which the "
                    f"drive's defaults come: give {', '.join(missing)} "
                    "(or add a [motor.rated] table to the motor file)"
                )
            return replace(self, estimator=estimator, limits=replace(limits, overcurrent_trip=(
                0.0 if limits.overcurrent_trip is None else limits.overcurrent_trip)),
                           controller=replace(controller,
                                              speed_bandwidth=_speed_bandwidth(controller)))
        peak_current = math.sqrt(2.0) * motor.rated.current
        return replace(
            self,
            estimator=estimator,
            inverter=replace(inverter, dc_link_voltage=(
                default_dc_link_voltage(motor) if inverter.dc_link_voltage is None
                else inverter.dc_link_voltage)),
            sensing=replace(sensing, adc_full_scale=(
                ADC_FULL_SCALE_FACTOR * peak_current if sensing.adc_full_scale is None
                else sensing.adc_full_scale)),
            limits=replace(
                limits,
                torque_limit=(TORQUE_LIMIT_FACTOR * motor.rated_torque
                              if limits.torque_limit is None else limits.torque_limit),
                current_limit=(CURRENT_LIMIT_FACTOR * peak_current
                               if limits.current_limit is None else limits.current_limit),
                overcurrent_trip=(OVERCURRENT_TRIP_FACTOR * peak_current
                                  if limits.overcurrent_trip is None
                                  else limits.overcurrent_trip)),
            controller=replace(
                controller,
                flux_reference=(controller.flux_margin * no_load_rotor_flux(motor)
                                if controller.flux_reference is None
                                else controller.flux_reference),
                field_weakening_gain=(default_field_weakening_gain(motor)
                                      if controller.field_weakening_gain is None
                                      else controller.field_weakening_gain),
                speed_bandwidth=_speed_bandwidth(controller)),
        )

    def _resolved(self, motor: MotorParameters) -> bool:
        """True when :meth:`resolve` has nothing to fill in for ``motor`` (a resolved
        config: the sweep resolves each run's settings once, when it checks them)."""
        return (self.estimator.ekf.sample_period == float(self.sample_period)
                and self.limits.overcurrent_trip is not None
                and all(getattr(getattr(self, group), name) is not None
                        for group, name in _NAMEPLATE_DEFAULTS)
                and (self.controller.field_weakening_gain is not None
                     or not (motor.has_nameplate or self.controller.field_weakening))
                and self.controller.speed_bandwidth == _speed_bandwidth(self.controller))

    @property
    def voltage_limit(self) -> float:
        """Radius of the SVM linear range (u_dc / sqrt 3), V (resolved configs only)."""
        if self.inverter.dc_link_voltage is None:
            raise ParameterError("drive.inverter.dc_link_voltage is not resolved; call "
                                 "resolve(motor)")
        u_dc = float(self.inverter.dc_link_voltage)
        return float(limit_voltage(2.0 * u_dc, 0.0, u_dc)[0])


def _speed_bandwidth(controller: ControllerConfig) -> float | None:
    """The speed loop's bandwidth a resolved config states, rad/s: the given one, else
    :data:`~imekf.control.config.DEFAULT_SPEED_BANDWIDTH`; None when the speed PI is
    set by its gains (``speed_kp``, ``speed_ki``)."""
    if controller.speed_bandwidth is not None or controller.speed_kp is not None:
        return controller.speed_bandwidth
    return DEFAULT_SPEED_BANDWIDTH


def _place_hint(path: str) -> str:
    """`` (it belongs in drive.GROUP)`` for a setting named without its group."""
    name = path.removeprefix("drive.")
    if name == "inverter":
        return " (the inverter's model is drive.inverter.model)"
    if name in ("ekf", "estimator_settings"):
        return " (the estimator's settings are drive.estimator.ekf and .settings)"
    group = setting_group(name)
    return f" (it belongs in drive.{group}: drive.{group}.{name})" if group else ""


RUNAWAY_SPEED_FACTOR = 1.5
"""A run whose true speed exceeds this factor times its largest speed reference
has failed it (:attr:`DriveResult.runaway`). The project's choice: a drive's
overspeed trip is typically set 10 to 50 % above the top speed; 1.5 is the
lenient end, so that only a true runaway (not a transient overshoot) is flagged."""
RUNAWAY_MIN_LIMIT_RPM = 300.0
"""Lowest runaway limit, rpm, for runs whose reference is zero or small."""
TRACKING_LIMIT_FRACTION = 0.5
"""A run whose true speed ends (mean over the last ``FINAL_WINDOW_FRACTION``) further
from its reference than this fraction of the largest reference (at least
``RUNAWAY_MIN_LIMIT_RPM / RUNAWAY_SPEED_FACTOR``) failed it."""
FINAL_WINDOW_FRACTION = 0.1
"""Final part of a run over which the speed error is judged (last 10 %)."""


@dataclass(frozen=True)
class DriveResult:
    """A closed-loop run: one row per sample instant t_k = k T (N rows).

    Attributes
    ----------
    time : ndarray (N,)
        t_k, s.
    stator_current, rotor_flux : ndarray (N, 2)
        True alpha-beta stator current (A) and rotor flux (Wb) at t_k.
    electrical_speed, speed_rpm : ndarray (N,)
        True rotor speed, electrical rad/s and mechanical rpm.
    torque : ndarray (N,)
        True electromagnetic torque, N m.
    estimated_current, estimated_flux : ndarray (N, 2)
        The estimator's current and rotor flux at t_k (a Kalman filter's posterior), A
        and Wb.
    estimated_electrical_speed, estimated_speed_rpm : ndarray (N,)
        The estimator's speed, electrical rad/s and rpm.
    covariance_diagonal : ndarray (N, 5)
        Diagonal of a Kalman filter's covariance of the paper's five states (A^2, Wb^2,
        (rad/s)^2); for an estimator without one, its unused initial covariance.
    speed_reference_rpm : ndarray (N,)
        Speed reference the controller used (zero while magnetising), rpm.
    flux_reference : ndarray (N,)
        psi*, Wb.
    torque_reference : ndarray (N,)
        T* of the speed PI, N m.
    current_reference_dq, current_dq : ndarray (N, 2)
        i_d*, i_q* and the measured current in the controller's frame, A.
    voltage_reference : ndarray (N, 2)
        Limited alpha-beta voltage reference computed at t_k (applied over
        [t_k+1, t_k+2)), V.
    applied_voltage : ndarray (N, 2)
        Average alpha-beta voltage the inverter applied over [t_k, t_k+1), V.
    load_torque : ndarray (N,)
        Load torque over [t_k, t_k+1), N m.
    sampled_current : ndarray (N, 2)
        ADC current at t_k (noise, offset, quantisation), alpha-beta, A.
    estimated_extras : ndarray (N, k)
        The extra states of an EKF variant, one column each in the order of
        :attr:`imekf.estimators.registry.EstimatorSpec.extras` (load torque, N m, or a
        resistance, ohm; k = 0 for the other estimators); read them by name from
        :attr:`extra_states`.
    config : DriveConfig
        The resolved settings.
    pole_pairs : int
        Of the plant motor.
    diverged_at : int or None
        The period where the run stopped (EKF or plant failure), else None;
        the arrays then hold the rows before it.
    divergence_message : str or None
        What failed, with the index and time.
    fault : str or None
        The protection trip that ended the run (overcurrent, overspeed), with the row
        and time; the arrays then hold the rows before it. None: no trip.
    estimator_voltage : ndarray (N, 2) or None
        The alpha-beta voltage the estimator is given for [t_k, t_k+1), V: the command,
        the true average or the reconstruction (``SensingConfig.estimator_voltage``),
        what a drive's processor holds (:func:`imekf.reports.drive_report.drive_log`).
    exported_c : str or None
        ``"float64"`` or ``"float32"`` when the estimator was the paper's EKF as its
        exported C (software in the loop, ``simulate_drive(..., c_estimator=...)``),
        else None.
    """

    time: np.ndarray
    stator_current: np.ndarray
    rotor_flux: np.ndarray
    electrical_speed: np.ndarray
    speed_rpm: np.ndarray
    torque: np.ndarray
    estimated_current: np.ndarray
    estimated_flux: np.ndarray
    estimated_electrical_speed: np.ndarray
    estimated_speed_rpm: np.ndarray
    covariance_diagonal: np.ndarray
    speed_reference_rpm: np.ndarray
    flux_reference: np.ndarray
    torque_reference: np.ndarray
    current_reference_dq: np.ndarray
    current_dq: np.ndarray
    voltage_reference: np.ndarray
    applied_voltage: np.ndarray
    load_torque: np.ndarray
    sampled_current: np.ndarray
    estimated_extras: np.ndarray
    config: DriveConfig = field(repr=False)
    pole_pairs: int = 2
    diverged_at: int | None = None
    divergence_message: str | None = None
    fault: str | None = None
    estimator_voltage: np.ndarray | None = None
    exported_c: str | None = None

    @property
    def estimator_name(self) -> str:
        """The estimator that ran: ``config.estimator.name``, or ``"ekf-c"`` /
        ``"ekf-c32"`` for the paper's EKF as its exported C (:attr:`exported_c`)."""
        if self.exported_c is None:
            return self.config.estimator.name
        return "ekf-c32" if self.exported_c == "float32" else "ekf-c"

    @property
    def extra_states(self) -> dict[str, np.ndarray]:
        """The estimator's states beyond the paper's five by
        :attr:`~imekf.estimators.registry.ExtraState.key`, in the order of its
        :attr:`~imekf.estimators.registry.EstimatorSpec.extras` (empty for the others)."""
        extras = estimator_spec(self.config.estimator.name).extras
        return {e.key: self.estimated_extras[:, k] for k, e in enumerate(extras)}

    @property
    def diverged(self) -> bool:
        """True when the run stopped early."""
        return self.diverged_at is not None

    @property
    def runaway_limit_rpm(self) -> float:
        """Speed beyond which the run counts as a runaway, rpm.

        ``RUNAWAY_SPEED_FACTOR`` (1.5) times the largest speed reference of
        the run, but at least ``RUNAWAY_MIN_LIMIT_RPM`` (300 rpm, so that a
        standstill or a slow reference does not flag a small overshoot).
        """
        reference = np.abs(self.speed_reference_rpm)
        largest = float(reference.max()) if reference.size else 0.0
        return max(RUNAWAY_SPEED_FACTOR * largest, RUNAWAY_MIN_LIMIT_RPM)

    @property
    def runaway(self) -> bool:
        """True when the true speed left the reference far behind (the run failed it).

        A drive whose estimator model is badly off (e.g. the model's stator
        resistance 5 times and rotor resistance 0.2 times the real motor's)
        can accelerate the motor to several times its reference while every
        estimate looks fine; a real drive would trip on overspeed. Flagged when
        ``max |speed_rpm| > runaway_limit_rpm``.
        """
        speed = np.abs(self.speed_rpm)
        return bool(speed.size) and bool(np.nanmax(speed) > self.runaway_limit_rpm)

    @property
    def final_speed_error_rpm(self) -> float:
        """Mean |true speed - reference| over the last ``FINAL_WINDOW_FRACTION`` of the run, rpm."""
        n = self.speed_rpm.shape[0]
        if n == 0:
            return 0.0
        start = int(n * (1.0 - FINAL_WINDOW_FRACTION))
        error = np.abs(self.speed_rpm[start:] - self.speed_reference_rpm[start:])
        return float(np.mean(error))

    @property
    def tripped(self) -> bool:
        """True when the drive's protection ended the run (:attr:`fault` says why)."""
        return self.fault is not None

    @property
    def failed_reference(self) -> bool:
        """True when the run ran away (:attr:`runaway`) or ended far from its reference.

        "Far": the mean |true speed - reference| over the last
        ``FINAL_WINDOW_FRACTION`` (10 %) of the run exceeds
        ``TRACKING_LIMIT_FRACTION`` (0.5) of the largest reference (at least
        200 rpm): a motor stalled or driven backwards by
        its load. The shipped scenarios end within 90 rpm of their reference.
        """
        return (self.tripped or self.runaway
                or self.final_speed_error_rpm > self.tracking_limit_rpm)

    @property
    def tracking_limit_rpm(self) -> float:
        """Mean distance from the reference at the end of the run beyond which it failed
        its reference (:attr:`failed_reference`), rpm: ``TRACKING_LIMIT_FRACTION`` of the
        largest reference, that taken as at least ``RUNAWAY_MIN_LIMIT_RPM /
        RUNAWAY_SPEED_FACTOR`` (200 rpm), so at least 100 rpm."""
        return TRACKING_LIMIT_FRACTION * self.runaway_limit_rpm / RUNAWAY_SPEED_FACTOR

    @property
    def verdict(self) -> str:
        """"ok", "diverged" (stopped early), "tripped", "runaway" or "failed-reference"."""
        if self.tripped:
            return "tripped"
        if self.runaway:
            return "runaway"
        if self.failed_reference:
            return "failed-reference"
        return "diverged" if self.diverged else "ok"

    @property
    def flux_magnitude(self) -> np.ndarray:
        """True |psi_r|, Wb."""
        return polar(self.rotor_flux)[0]

    @property
    def flux_angle(self) -> np.ndarray:
        """True rotor-flux angle, rad in (-pi, pi]."""
        return polar(self.rotor_flux)[1]

    @property
    def estimated_flux_magnitude(self) -> np.ndarray:
        """Estimated |psi_r|, Wb."""
        return polar(self.estimated_flux)[0]

    @property
    def estimated_flux_angle(self) -> np.ndarray:
        """Estimated rotor-flux angle, rad in (-pi, pi]."""
        return polar(self.estimated_flux)[1]

    @property
    def flux_angle_error(self) -> np.ndarray:
        """Estimated minus true flux angle, wrapped to (-pi, pi], rad."""
        return angle_difference(self.estimated_flux_angle, self.flux_angle)

    @property
    def speed_error_rpm(self) -> np.ndarray:
        """Estimated minus true speed, rpm."""
        return self.estimated_speed_rpm - self.speed_rpm


def _state(name: str, value) -> np.ndarray:
    x = np.array(value, dtype=np.float64).reshape(-1)
    if x.shape != (5,) or not np.all(np.isfinite(x)):
        raise ParameterError(
            f"{name} must be 5 finite numbers [i_sa, i_sb, psi_ra, psi_rb, omega_r] "
            f"(A, Wb, electrical rad/s), got {value!r}"
        )
    return x


def calibrated_offsets(config: DriveConfig) -> tuple[float, float]:
    """The current-sensor offsets a power-up calibration measures, A (phases a, b).

    ``config.sensing.offset_calibration_samples`` ADC readings per phase at zero current
    (the inverter off), sensor noise and quantisation included, averaged; (0, 0) without
    a calibration. The noise comes from its own stream of the seed, so the run's noise is
    the same with and without it.
    """
    sensing = config.sensing
    n = int(sensing.offset_calibration_samples)
    if n == 0:
        return 0.0, 0.0
    lsb, min_code, max_code = _adc_codes(sensing)
    noise = sensing.current_noise * np.random.default_rng([config.seed, 1]).standard_normal(
        (n, 2))
    return tuple(
        float(np.mean([loop.adc_sample(0.0, noise[k, phase], sensing.adc_offset[phase], lsb,
                                       min_code, max_code) for k in range(n)]))
        for phase in (0, 1))


def _adc_codes(sensing: SensingConfig) -> tuple[float, float, float]:
    """(A per code, most negative code, most positive code); zeros without quantisation."""
    if sensing.adc_bits is None:
        return 0.0, 0.0, 0.0
    codes = 2 ** int(sensing.adc_bits)
    return 2.0 * sensing.adc_full_scale / codes, float(-codes // 2), float(codes // 2 - 1)


def _logged_extras(spec) -> int:
    """How many extra states of ``spec`` the loop logs: all of them (an estimator with
    more than the log's :data:`~.drive_loop.N_LOGGED_EXTRAS` is refused)."""
    if len(spec.extras) > loop.N_LOGGED_EXTRAS:
        raise ParameterError(f"estimator {spec.name} has {len(spec.extras)} extra states; the "
                             f"drive's log holds {loop.N_LOGGED_EXTRAS} "
                             "(imekf.simulation.drive_loop.N_LOGGED_EXTRAS)")
    return len(spec.extras)


def drive_settings(config: DriveConfig, overspeed_trip: float = 0.0) -> loop.DriveSettings:
    """The loop's settings (:class:`~imekf.simulation.drive_loop.DriveSettings`) of a
    resolved config, each read from the sub-configuration that holds it;
    ``overspeed_trip`` in electrical rad/s (:func:`_overspeed_trip`)."""
    inverter, sensing, estimator = config.inverter, config.sensing, config.estimator
    spec = estimator_spec(estimator.name)
    lsb, min_code, max_code = _adc_codes(sensing)
    offsets = calibrated_offsets(config)
    return loop.DriveSettings(
        sample_period=float(config.sample_period),
        dc_link_voltage=float(inverter.dc_link_voltage),
        dead_time=float(inverter.dead_time),
        inverter=INVERTERS[inverter.model],
        estimator_voltage=ESTIMATOR_VOLTAGES[sensing.estimator_voltage],
        sensorless=bool(sensing.sensorless),
        discretization=estimator.ekf.discretization_code,
        substeps=substeps_for(config.sample_period),
        adc_lsb=float(lsb),
        adc_min_code=float(min_code),
        adc_max_code=float(max_code),
        offset_a=float(sensing.adc_offset[0]),
        offset_b=float(sensing.adc_offset[1]),
        estimator=spec.code,
        covariance_logged=min(5, spec.covariance_size),
        extras_logged=_logged_extras(spec),
        double_update=inverter.pwm_update == "double",
        overmodulation=bool(inverter.overmodulation),
        dead_time_compensation=bool(inverter.dead_time_compensation),
        sign_current=float(inverter.sign_current),
        threshold_voltage=float(inverter.threshold_voltage),
        on_resistance=float(inverter.on_resistance),
        compensation_dead_time=float(inverter.compensation_dead_time),
        compensation_linear_sign=inverter.compensation_sign == "linear",
        compensation_sign_current=float(inverter.compensation_sign_current),
        compensation_threshold_voltage=float(inverter.compensation_threshold_voltage),
        compensation_on_resistance=float(inverter.compensation_on_resistance),
        offset_correction_a=float(offsets[0]),
        offset_correction_b=float(offsets[1]),
        overcurrent_trip=float(config.limits.overcurrent_trip or 0.0),
        overspeed_trip=float(overspeed_trip),
    )


def simulate_drive(
    plant_motor: MotorParameters,
    config: DriveConfig | None,
    speed_reference: Profile | float,
    load_torque: Profile | float,
    duration: float,
    model_motor: MotorParameters | None = None,
    plant_initial_state=None,
    estimator_initial_state=None,
    progress: Callable[[float], None] | None = None,
    raise_on_divergence: bool = True,
    c_estimator: Callable[[MotorParameters, EkfConfig], CFilter] | None = None,
) -> DriveResult:
    """Simulate the speed-controlled drive in closed loop (compiled).

    Parameters
    ----------
    plant_motor : MotorParameters
        The true motor.
    config : DriveConfig or None
        Settings (defaults of :class:`DriveConfig` if None); motor-dependent
        defaults are resolved for ``model_motor``.
    speed_reference : Profile or float
        Mechanical speed reference, rpm, against time (s). It is overridden
        with zero before ``config.controller.magnetizing_time``.
    load_torque : Profile or float
        Load torque, N m (positive opposes positive rotation).
    duration : float
        Simulated time, s (rounded to whole sample periods).
    model_motor : MotorParameters, optional
        What the controller and the EKF believe the motor is (default: the
        plant motor); for parameter-mismatch studies.
    plant_initial_state : array_like (5,), optional
        True [i_sa, i_sb, psi_ra, psi_rb, omega_r] at t = 0 (A, Wb, electrical
        rad/s); default zero (standstill, de-energised). For a flying start.
    estimator_initial_state : array_like (5,), optional
        EKF initial estimate; default ``config.estimator.ekf.initial_state``.
    progress : callable, optional
        Called with the fraction done (0 to 1) after each :data:`CHUNK_TIME`
        of simulated time.
    raise_on_divergence : bool
        If true (default) a failure of the EKF or the plant raises
        :class:`~imekf.errors.DivergenceError` with the sample index and time;
        if false the result is returned truncated, with ``diverged_at`` and
        ``divergence_message`` set.
    c_estimator : callable, optional
        Software in the loop: the estimator is the paper's EKF as its exported C. Called
        with the run's model motor and (resolved) EKF configuration, it returns that C
        built and loaded (:func:`imekf.export.sil.c_builder`), which the loop calls
        each period (:mod:`imekf.estimators.c_in_loop`). ``config.estimator.name`` must
        be ``"ekf"``. None (default): the estimator's compiled kernel.

    Returns
    -------
    DriveResult
    """
    if not isinstance(plant_motor, MotorParameters):
        raise ParameterError("plant_motor must be a MotorParameters")
    model_motor = plant_motor if model_motor is None else model_motor
    if not isinstance(model_motor, MotorParameters):
        raise ParameterError("model_motor must be a MotorParameters")
    config = (DriveConfig() if config is None else config).resolve(model_motor)
    speed_profile = as_profile("speed_reference", speed_reference)
    load_profile = as_profile("load_torque", load_torque)
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ParameterError(f"duration must be a positive number of seconds, got {duration!r}")
    T = config.sample_period
    n = max(1, int(round(duration / T)))

    model_params = model_motor.pack()
    plant_params = plant_motor.pack()
    controller = controller_settings(model_params, T, config.inverter, config.controller,
                                     config.limits)
    drive = drive_settings(config, _overspeed_trip(config, model_motor, speed_profile))
    speed_times = speed_profile.times_array
    speed_values = model_motor.electrical_from_rpm(speed_profile.values_array)
    load_times = load_profile.times_array
    load_values = load_profile.values_array

    x = (np.zeros(5) if plant_initial_state is None
         else _state("plant_initial_state", plant_initial_state))
    x_hat = _state("estimator_initial_state",
                   config.estimator.ekf.initial_state if estimator_initial_state is None
                   else estimator_initial_state)
    workspace = make_workspace(config.estimator.name, config.estimator.ekf,
                               config.estimator.settings, model_motor, x_hat)
    references = loop.References(speed_times, speed_values, load_times, load_values)
    if c_estimator is None:
        estimator = loop_estimator(int(drive.estimator))  # the loop compiled for it
    elif config.estimator.name != "ekf":
        raise ParameterError(f"the exported C is the paper's EKF: a C run needs "
                             f"drive.estimator = \"ekf\", got {config.estimator.name!r}")
    else:  # the C of this run's model motor and EKF settings, its own C state
        c_filter = c_estimator(model_motor, config.estimator.ekf)
        estimator = c_filter.in_loop(int(drive.estimator), workspace)
    feedback_speed = x_hat[4] if config.sensing.sensorless else x[4]
    control_state = make_controller_state(controller, feedback_speed / model_motor.pole_pairs)
    memory = np.zeros(loop.N_MEMORY)
    block = np.zeros((min(n, loop.LOG_BLOCK_ROWS), loop.N_LOG))
    record = np.empty(n * loop.N_LOG)
    # without a progress callback the whole run is one compiled call with one draw of
    # the noise (the same stream as the chunks' draws, tests/simulation/test_drive.py)
    chunk = n if progress is None else max(1, int(round(CHUNK_TIME / T)))
    rng = None if chunk == n else np.random.default_rng(config.seed)
    status, index = OK, -1
    std = config.sensing.current_noise
    for start in range(0, n, chunk):
        stop = min(start + chunk, n)
        if std <= 0:
            noise = np.zeros((stop - start, 2))
        elif rng is None:
            noise = _sensor_noise(config.seed, n, std)
        else:
            noise = std * rng.standard_normal((stop - start, 2))
        status, index = loop.run_drive_logged(
            start, stop, plant_params, model_params, drive, controller, references, noise, x,
            workspace, control_state, memory, block, record, estimator,
        )
        if status != OK:
            break
        if progress is not None:
            progress(stop / n)

    diverged_at = None
    message = None
    rows = n
    fault = None
    if status in (loop.TRIP_OVERCURRENT, loop.TRIP_OVERSPEED):
        rows = int(index)
        what = (f"overcurrent: a measured phase current above "
                f"{config.limits.overcurrent_trip:.3g} A"
                if status == loop.TRIP_OVERCURRENT else
                f"overspeed: the output frequency above "
                f"{model_motor.rpm_from_electrical(drive.overspeed_trip):.0f} rpm")
        fault = (f"the drive tripped at row {index + 1} (rows counted from 1; "
                 f"t = {index * T:.6g} s) on {what}")
    elif status != OK:
        diverged_at = int(index)
        rows = diverged_at
        what = ("the plant state is not finite" if status == loop.PLANT_NOT_FINITE
                else f"{config.estimator.name}: {status_message(status)}")
        message = (f"drive diverged at row {index + 1} (rows counted from 1; "
                   f"t = {index * T:.6g} s): {what}")
        if raise_on_divergence:
            raise DivergenceError(message, sample_index=diverged_at, time=index * T)
    result = _result(record, rows, T, plant_motor, config, diverged_at, message, fault)
    if c_estimator is not None:
        result = replace(result, exported_c=c_filter.precision)
    return result


_LAST_NOISE = threading.local()
"""Per thread: the last whole-run sensor noise drawn, with its (seed, periods, std)."""
NOISE_KEPT_PERIODS = 1_000_000
"""Longest run whose noise :func:`_sensor_noise` keeps for the next run (16 MB, 100 s at
10 kHz): a longer run's is not held after it."""


def _sensor_noise(seed: int, periods: int, std: float) -> np.ndarray:
    """A whole run's current-sensor noise: ``std`` x the first ``periods`` x 2 standard
    normals of ``numpy.random.default_rng(seed)``, A (phases a, b per period; read only by
    the loop).

    The last one drawn (for runs up to :data:`NOISE_KEPT_PERIODS`) is kept per thread
    and handed out again for the same (seed, periods, std): the runs of a study that
    share a seed (common random numbers, e.g. every run of a detuning grid) then draw it
    once per thread instead of once per run.
    """
    key = (int(seed), int(periods), float(std))
    last = getattr(_LAST_NOISE, "value", None)
    if last is not None and last[0] == key:
        return last[1]
    noise = std * np.random.default_rng(seed).standard_normal((periods, 2))
    _LAST_NOISE.value = (key, noise) if periods <= NOISE_KEPT_PERIODS else None
    return noise


def _overspeed_trip(config: DriveConfig, motor: MotorParameters, speed: Profile) -> float:
    """The overspeed trip of a run, electrical rad/s (0: off)."""
    if config.limits.overspeed_trip is not None:
        return float(motor.electrical_from_rpm(config.limits.overspeed_trip))
    top = float(np.max(np.abs(speed.values_array))) if len(speed.values_array) else 0.0
    if motor.has_nameplate:
        top = max(top, motor.rated.speed)
    return float(motor.electrical_from_rpm(OVERSPEED_TRIP_FACTOR * top)) if top > 0 else 0.0


def _result(record: np.ndarray, rows: int, T: float, motor: MotorParameters,
            config: DriveConfig, diverged_at: int | None, message: str | None,
            fault: str | None = None) -> DriveResult:
    (current, flux, speed, torque, est_current, est_flux, est_speed, covariance, speed_ref,
     flux_ref, torque_ref, current_ref, current_dq, voltage_ref, applied, load, sampled,
     extras, estimator_voltage) = loop.record_quantities(record, rows)
    return DriveResult(
        time=np.arange(rows) * T,
        stator_current=current,
        rotor_flux=flux,
        electrical_speed=speed,
        speed_rpm=motor.rpm_from_electrical(speed),
        torque=torque,
        estimated_current=est_current,
        estimated_flux=est_flux,
        estimated_electrical_speed=est_speed,
        estimated_speed_rpm=motor.rpm_from_electrical(est_speed),
        covariance_diagonal=covariance,
        speed_reference_rpm=motor.rpm_from_electrical(speed_ref),
        flux_reference=flux_ref,
        torque_reference=torque_ref,
        current_reference_dq=current_ref,
        current_dq=current_dq,
        voltage_reference=voltage_ref,
        applied_voltage=applied,
        load_torque=load,
        sampled_current=sampled,
        estimated_extras=extras[:, :len(estimator_spec(config.estimator.name).extras)],
        estimator_voltage=estimator_voltage,
        config=config,
        pole_pairs=motor.pole_pairs,
        diverged_at=diverged_at,
        divergence_message=message,
        fault=fault,
    )
