"""A scenario: one named drive experiment (motor, references, load, drive settings).

Scenarios are data (:class:`Scenario`); the shipped ones are TOML files in
``scenarios/library/`` that a user can copy and edit (format in
:mod:`imekf.scenarios.scenario_file`). :func:`run_scenario` runs one through the
closed-loop simulation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from imekf.errors import ParameterError
from imekf.motor.parameters import MotorParameters
from imekf.simulation.drive import DriveConfig, DriveResult, simulate_drive
from imekf.simulation.profiles import Profile
from imekf.simulation.recommended import RECOMMENDED, recommended_drive

MAX_RUN_SAMPLES = 10**8
"""Most sample periods one run may have: 10^4 s at 100 us. Every sample keeps about
40 float64 traces (about 320 bytes), so this is some 32 GB: a longer run is refused
before it starts instead of failing for memory after a long wait."""
MIN_RUN_SAMPLES = 10
"""Fewest sample periods a run must have (a shorter one has nothing to show)."""
MAX_SPEED_REFERENCE_RPM = 100e3
"""Largest |speed reference| accepted, rpm: above the fastest induction machines built
(high-speed spindles of 60,000 to 100,000 rpm). A larger value is a typo."""
MAX_LOAD_TORQUE_FACTOR = 10.0
"""Largest |load torque| accepted, as a multiple of the rated torque (a motor's
breakdown torque is 2 to 4 times rated, so such a load stalls any drive at once)."""
MAX_LOAD_TORQUE_NM = 1e6
"""Largest |load torque| accepted for a motor without a nameplate, N m (the rated
torque of the largest induction motors, tens of MW at a few hundred rpm)."""


@dataclass(frozen=True)
class MetricWindow:
    """A named time window of a run over which metrics are computed
    (:func:`imekf.metrics.drive.window_metrics`), e.g. one segment of a multi-part profile.

    Parameters
    ----------
    name : str
        Its name in the metrics file and the terminal.
    start, stop : float
        The window [start, stop), s from the run's start; 0 <= start < stop.
    """

    name: str
    start: float
    stop: float

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip() \
                or not self.name.isprintable():
            raise ParameterError(f"scenario.windows: name must be a printable, non-empty "
                                 f"string, got {self.name!r}")
        for key in ("start", "stop"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0:
                raise ParameterError(f"scenario.windows {self.name!r}: {key} must be a "
                                     f"time >= 0 s, got {value!r}")
        if not self.start < self.stop:
            raise ParameterError(f"scenario.windows {self.name!r}: start ({self.start!r} s) "
                                 f"must be before stop ({self.stop!r} s)")


@dataclass(frozen=True)
class Scenario:
    """A drive experiment.

    Parameters
    ----------
    name : str
        Short name (the file's stem for shipped scenarios).
    description : str
        One or two sentences for reports.
    motor : MotorParameters
        The motor (nominal values): the real one before ``plant_scaling``, and the
        controller's and the estimator's unless ``model_motor`` is given.
    duration : float
        Simulated time, s.
    speed_reference : Profile
        Speed reference, rpm.
    load_torque : Profile
        Load torque, N m.
    drive : DriveConfig
        Drive, controller, sensor and estimator settings.
    plant_scaling : dict of str to float
        Factors applied to the real (plant) motor's fields, e.g.
        ``{"rotor_resistance": 1.5}`` for a hot rotor; the controller and the
        estimator keep the nominal ``motor``.
    plant_initial_speed_rpm : float
        Speed of the real motor at t = 0, rpm (a flying start when non-zero;
        the estimator still starts from its own initial state).
    steady_window : float
        Length of the final window taken as steady state in metrics, s.
    model_motor : MotorParameters or None
        The motor as the controller and the estimator know it, when it is not ``motor``
        (a drive set up for another motor's data); None (default): ``motor``.
    windows : tuple of MetricWindow
        Further windows with their own metrics (one per segment of a multi-part
        profile, say), each within the run and at least one sample period long, names
        unique; empty (default): the start-up and steady windows only.
    estimator_given : bool
        True when the scenario names its estimator (``[drive] estimator`` in its file):
        ``imekf simulate`` then runs that one; False (default): ``imekf simulate`` runs
        the recommended configuration (:meth:`recommended`).
    """

    name: str
    description: str
    motor: MotorParameters
    duration: float
    speed_reference: Profile
    load_torque: Profile
    drive: DriveConfig = field(default_factory=DriveConfig)
    plant_scaling: dict[str, float] = field(default_factory=dict)
    plant_initial_speed_rpm: float = 0.0
    steady_window: float = 0.5
    model_motor: MotorParameters | None = None
    windows: tuple[MetricWindow, ...] = ()
    estimator_given: bool = False

    def __post_init__(self) -> None:
        name = self.name
        if not isinstance(name, str) or not name.strip() or name in (".", "..") \
                or any(c in name for c in "/\\\0") or not name.isprintable():
            raise ParameterError(f"scenario.name must be a plain name (it names the run's "
                                 f"folder and files: no '/', '\\', '..'), got {name!r}")
        if isinstance(self.duration, bool) or not (
                isinstance(self.duration, (int, float)) and math.isfinite(self.duration)
                and self.duration > 0):
            raise ParameterError(f"scenario.duration must be positive, got {self.duration!r}")
        samples = self.duration / self.drive.sample_period
        if samples < MIN_RUN_SAMPLES:
            raise ParameterError(
                f"scenario.duration {self.duration:g} s is shorter than {MIN_RUN_SAMPLES} "
                f"sample periods of {self.drive.sample_period:g} s (drive.sample_period)"
            )
        if samples > MAX_RUN_SAMPLES:
            raise ParameterError(
                f"scenario.duration {self.duration:g} s needs {samples:.3g} samples of "
                f"{self.drive.sample_period:g} s, more than the {MAX_RUN_SAMPLES:.0e} a run "
                "holds in memory (imekf.scenarios.scenario.MAX_RUN_SAMPLES)"
            )
        if not (0 < self.steady_window <= self.duration):
            raise ParameterError(
                f"scenario.steady_window must be in (0, duration], got {self.steady_window!r}"
            )
        self._check_windows()
        self._check_beyond_reason()
        if not math.isfinite(self.plant_initial_speed_rpm):
            raise ParameterError("scenario.plant_initial_speed_rpm must be finite")
        for key, factor in self.plant_scaling.items():
            if not (isinstance(factor, (int, float)) and math.isfinite(factor) and factor > 0):
                raise ParameterError(
                    f"scenario.plant_scaling.{key} must be a positive factor, got {factor!r}"
                )
        if self.model_motor is not None and not isinstance(self.model_motor, MotorParameters):
            raise ParameterError(f"scenario.model_motor must be a MotorParameters, got "
                                 f"{self.model_motor!r}")
        self.plant_motor  # noqa: B018 -- validates the scaled motor now
        self.drive.resolve(self.model)  # the settings that follow the motor, checked now

    def _check_windows(self) -> None:
        """Each window a MetricWindow within the run, a sample period or longer, its name
        its own."""
        names = set()
        for window in self.windows:
            if not isinstance(window, MetricWindow):
                raise ParameterError(f"scenario.windows must hold MetricWindow, got "
                                     f"{window!r}")
            if window.name in names:
                raise ParameterError(f"scenario.windows: the name {window.name!r} is given "
                                     "twice")
            names.add(window.name)
            if window.stop > self.duration:
                raise ParameterError(f"scenario.windows {window.name!r}: stop "
                                     f"({window.stop:g} s) is after the run's end "
                                     f"(duration {self.duration:g} s)")
            if window.stop - window.start < self.drive.sample_period:
                raise ParameterError(f"scenario.windows {window.name!r}: shorter than one "
                                     f"sample period ({self.drive.sample_period:g} s)")

    def _check_beyond_reason(self) -> None:
        """Refuse references no drive could mean (the limits above)."""
        if self.motor.has_nameplate:
            torque_limit = MAX_LOAD_TORQUE_FACTOR * self.motor.rated_torque
            why = f"MAX_LOAD_TORQUE_FACTOR {MAX_LOAD_TORQUE_FACTOR:g} x rated torque"
        else:
            torque_limit, why = MAX_LOAD_TORQUE_NM, "MAX_LOAD_TORQUE_NM, no nameplate"
        for key, profile, limit, unit, reason in (
                ("speed_reference", self.speed_reference, MAX_SPEED_REFERENCE_RPM, "rpm",
                 "MAX_SPEED_REFERENCE_RPM"),
                ("load_torque", self.load_torque, torque_limit, "N m", why)):
            peak = float(np.max(np.abs(profile.values_array)))
            if peak > limit:
                raise ParameterError(f"scenario.{key} reaches {peak:g} {unit}, beyond reason: "
                                     f"at most {limit:g} {unit} ({reason})")
        if abs(self.plant_initial_speed_rpm) > MAX_SPEED_REFERENCE_RPM:
            raise ParameterError(f"scenario.plant_initial_speed_rpm = "
                                 f"{self.plant_initial_speed_rpm!r} is beyond reason: at most "
                                 f"{MAX_SPEED_REFERENCE_RPM:g} rpm (MAX_SPEED_REFERENCE_RPM)")

    @property
    def plant_motor(self) -> MotorParameters:
        """The real motor: ``motor`` with :attr:`plant_scaling` applied."""
        if not self.plant_scaling:
            return self.motor
        changes = {}
        for key, factor in self.plant_scaling.items():
            value = getattr(self.motor, key, None)
            if not isinstance(value, float) or key == "pole_pairs":
                raise ParameterError(f"scenario.plant_scaling: '{key}' is not a scalable "
                                     "motor parameter")
            changes[key] = value * factor
        return self.motor.with_changes(**changes)

    @property
    def model(self) -> MotorParameters:
        """The motor as the controller and the estimator know it: ``model_motor``, or
        ``motor`` when none is given."""
        return self.motor if self.model_motor is None else self.model_motor

    def with_drive(self, **changes) -> Scenario:
        """A copy with some drive settings replaced
        (:meth:`~imekf.simulation.drive.DriveConfig.with_changes`: a sub-configuration's
        changes as a mapping, ``with_drive(sensing={"sensorless": False})``)."""
        return replace(self, drive=self.drive.with_changes(**changes))

    def with_estimator(self, name: str) -> Scenario:
        """A copy that runs the estimator ``name`` (a registry name), or the recommended
        configuration for ``"recommended"`` (:meth:`recommended`)."""
        if name == RECOMMENDED:
            return self.recommended()
        return self.with_drive(estimator={"name": name})

    def recommended(self) -> Scenario:
        """A copy in the recommended sensorless configuration
        (:func:`~imekf.simulation.recommended.recommended_drive`, on the drive's model of
        the motor)."""
        return replace(self, drive=recommended_drive(self.drive, self.model))

    def shortened(self, duration: float) -> Scenario:
        """A copy cut to ``duration`` seconds (for quick checks; the windows cut to it,
        those that begin after it dropped)."""
        cut = tuple(replace(w, stop=min(w.stop, duration)) for w in self.windows
                    if w.start + self.drive.sample_period <= duration)
        return replace(self, duration=duration, windows=cut,
                       steady_window=min(self.steady_window, 0.5 * duration))


def run_scenario(scenario: Scenario, progress: Callable[[float], None] | None = None,
                 raise_on_divergence: bool = True,
                 c_estimator: Callable | None = None) -> DriveResult:
    """Simulate a scenario in closed loop (``c_estimator``: the exported C as the
    estimator, :func:`~imekf.simulation.drive.simulate_drive`)."""
    plant = scenario.plant_motor
    initial = None
    if scenario.plant_initial_speed_rpm:
        initial = np.zeros(5)
        initial[4] = plant.electrical_from_rpm(scenario.plant_initial_speed_rpm)
    return simulate_drive(
        plant,
        scenario.drive,
        scenario.speed_reference,
        scenario.load_torque,
        scenario.duration,
        model_motor=scenario.model if plant is not scenario.model else None,
        plant_initial_state=initial,
        progress=progress,
        raise_on_divergence=raise_on_divergence,
        c_estimator=c_estimator,
    )
