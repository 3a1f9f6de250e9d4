"""A study: many runs described as axes over a base drive scenario (or a log).

A study is data (:class:`Study`); the shipped ones are TOML files in
``sweep/studies/`` (format in :mod:`imekf.sweep.study_file`). Its runs are the
Cartesian product of the grid axes (the last axis varies fastest) times
``count`` Monte Carlo draws; every grid point sees the same draws (common
random numbers, so that differences between grid points are not noise).

Axis names and units (what a value means):

``estimator.P`` with P one of Rs, Rr, Ls, Lr, Lm, J
    Error of the drive's value (controller and estimator) against the real
    motor's, percent: the drive believes P = plant P x (1 + value / 100).
``plant.P``
    Change of the real motor against the base scenario's, percent; the drive
    keeps the base scenario's motor (unless ``estimator.P`` is also an axis).
    For Lm the leakage inductances are kept (L_s and L_r move with L_m, as
    saturation moves them); Ls and Lr change the leakage alone.
``speed``
    rpm: the base speed reference scaled so that its largest magnitude is
    this value (the shape and sign of the base profile are kept).
``load``
    Fractions of rated torque: the base load profile scaled so that its largest
    magnitude is this many rated torques (the base must have a load).
``drive.G.F``
    Any setting F with a number, string or boolean value of the sub-configuration G
    (``inverter``, ``sensing``, ``controller``, ``limits``) of
    :class:`~imekf.simulation.drive.DriveConfig`, in its own unit: the key F of the
    scenario table ``[drive.G]`` (``drive.sensing.current_noise`` A,
    ``drive.inverter.dead_time`` s, ``drive.controller.speed_bandwidth`` rad/s, ...).
    A setting named without its table (``drive.dead_time``) is refused with the axis
    name to use.
``drive.sample_period``, ``drive.seed``, ``drive.estimator``
    The keys of ``[drive]`` itself: s, the noise seed, the estimator's name. The
    short names ``noise``, ``sample_period``, ``seed`` and ``estimator`` are
    the same axes (``noise``: ``drive.sensing.current_noise``).
``ekf.F``
    Filter-only studies (a log instead of a scenario): any number field F of
    :class:`~imekf.estimators.ekf.EkfConfig`.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass, field, fields

import numpy as np

from imekf.errors import ImekfError, ParameterError
from imekf.estimators.ekf import EkfConfig
from imekf.io.toml_file import kinds_of, shown
from imekf.motor.parameters import MotorParameters
from imekf.scenarios.scenario import MAX_RUN_SAMPLES, MIN_RUN_SAMPLES, Scenario
from imekf.scenarios.scenario_file import DRIVE_TABLES
from imekf.simulation.drive import DriveConfig, setting_group
from imekf.simulation.profiles import Profile

MOTOR_FIELDS = {
    "Rs": "stator_resistance",
    "Rr": "rotor_resistance",
    "Ls": "stator_inductance",
    "Lr": "rotor_inductance",
    "Lm": "magnetizing_inductance",
    "J": "inertia",
}
"""Short parameter names of the ``estimator.`` and ``plant.`` axes: MotorParameters fields."""

ALIASES = {
    "noise": "drive.sensing.current_noise",
    "sample_period": "drive.sample_period",
    "seed": "drive.seed",
    "estimator": "drive.estimator",
}
"""Short axis names and the axes they stand for."""

_DRIVE_KINDS = {"sample_period": "number", "seed": "integer", "estimator": "string",
                **{f"{group}.{name}": kind for group, cls in DRIVE_TABLES.items()
                   for name, kind in kinds_of(cls, skip=("adc_offset",)).items()}}
"""The settings a ``drive.`` axis may name (``sample_period``, ``inverter.dead_time``,
...) and what values they take."""

DRIVE_METRICS = (
    "speed_error_rms_rpm_steady",
    "speed_error_max_rpm_steady",
    "speed_error_mean_rpm_steady",
    "speed_error_rms_rpm_startup",
    "speed_error_max_rpm_startup",
    "speed_tracking_error_rpm",
    "steady_speed_rpm",
    "flux_estimation_error_percent",
    "flux_magnitude_error_percent",
    "flux_angle_error_deg",
    "flux_angle_error_max_deg",
    "flux_magnitude_ripple_percent",
    "steady_flux_wb",
    "electrical_frequency_hz",
)
"""Metrics a closed-loop study may keep (:func:`imekf.metrics.drive.drive_metrics`)."""

DEFAULT_DRIVE_METRICS = (
    "speed_error_rms_rpm_steady",
    "speed_error_mean_rpm_steady",
    "speed_tracking_error_rpm",
    "flux_estimation_error_percent",
    "flux_angle_error_deg",
)
"""Metrics kept when a closed-loop study names none."""

LOG_METRICS = ("speed_error_rms_rpm", "speed_error_max_rpm", "speed_error_mean_rpm",
               "final_speed_rpm")
"""Metrics of a filter-only study: estimated minus the log's measured speed after the
first :data:`LOG_SKIP_FRACTION` of the record (:func:`~imekf.reports.estimate_report.
speed_error_summary`), and the last speed estimate."""

LOG_SKIP_FRACTION = 0.1
"""Share of a log left out at its start in the speed-error metrics (the filter's
convergence), as ``imekf estimate`` does."""

FAILURE_SPEED_FRACTION = 0.05
"""A run whose steady-state speed (true against reference, or estimated against
true) is off by more than this share of the rated speed counts as failed (lost
control), besides runs that diverge. 5 % of 1438 rpm is 72 rpm: far beyond the
few rpm of a working sensorless drive, well inside a stall or a runaway. Set
``failure_speed_error_rpm`` in the study to change it."""

DISTRIBUTIONS = {
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "integers": ("low", "high"),
}
"""Monte Carlo distributions and their parameters (``integers``: low <= k < high)."""


@dataclass(frozen=True)
class Distribution:
    """A Monte Carlo axis: values drawn from a distribution.

    Parameters
    ----------
    kind : str
        One of :data:`DISTRIBUTIONS`.
    parameters : tuple of float
        The distribution's parameters in the order of :data:`DISTRIBUTIONS`.
    """

    kind: str
    parameters: tuple[float, ...]

    def __post_init__(self) -> None:
        if self.kind not in DISTRIBUTIONS:
            raise ParameterError(f"distribution must be one of {', '.join(DISTRIBUTIONS)}, "
                                 f"got {self.kind!r}")
        names = DISTRIBUTIONS[self.kind]
        if len(self.parameters) != len(names):
            raise ParameterError(f"{self.kind} takes {', '.join(names)}")
        for name, v in zip(names, self.parameters, strict=True):
            if not _finite_number(v):
                raise ParameterError(f"{self.kind}: {name} must be a finite number, got "
                                     f"{shown(v)}")
        a, b = (float(v) for v in self.parameters)
        if self.kind == "normal" and not b >= 0:
            raise ParameterError(f"normal: std must not be negative, got {b!r}")
        if self.kind == "normal" and not math.isfinite(abs(a) + 40.0 * b):
            raise ParameterError(f"normal: mean {a!r} and std {b!r} give draws beyond the "
                                 "range of a float")
        if self.kind in ("uniform", "integers") and not b > a:
            raise ParameterError(f"{self.kind}: high ({self.parameters[1]!r}) must be above "
                                 f"low ({self.parameters[0]!r})")
        if self.kind == "uniform" and not math.isfinite(b - a):
            raise ParameterError(f"uniform: high - low ({b!r} - {a!r}) is beyond the range "
                                 "of a float")
        if self.kind == "integers":
            if not (a.is_integer() and b.is_integer()):
                raise ParameterError("integers: low and high must be whole numbers")
            if not (-2**63 <= int(self.parameters[0]) and int(self.parameters[1]) <= 2**63):
                raise ParameterError("integers: low and high must be within -2**63 .. 2**63 "
                                     "(64-bit integers)")

    def draw(self, rng: np.random.Generator, count: int) -> list:
        """``count`` values (Python floats, or ints for ``integers``)."""
        kind = int if self.kind == "integers" else float
        return [kind(v) for v in self._sample(rng, count)]

    def skip(self, rng: np.random.Generator, count: int) -> None:
        """Draw ``count`` values and keep none (in blocks: no memory for a large count),
        leaving ``rng`` where :meth:`draw` of ``count`` values would."""
        while count > 0:
            block = min(count, _SKIP_BLOCK)
            self._sample(rng, block)
            count -= block

    def _sample(self, rng: np.random.Generator, count: int) -> np.ndarray:
        a, b = self.parameters
        if self.kind == "uniform":
            return rng.uniform(a, b, count)
        if self.kind == "normal":
            return rng.normal(a, b, count)
        return rng.integers(int(a), int(b), count)


_SKIP_BLOCK = 1 << 20
"""Values drawn at a time by :meth:`Distribution.skip` (8 MB of float64)."""


def _finite_number(value) -> bool:
    """A number (not a boolean) that is finite and within a float's range."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    if isinstance(value, int):
        return abs(value) <= 2**63
    return math.isfinite(value)


@dataclass(frozen=True)
class MonteCarlo:
    """Monte Carlo draws of a study.

    Parameters
    ----------
    count : int
        Draws per grid point (at least 1).
    seed : int
        Seed of the draws (``numpy.random.default_rng``).
    axes : dict of str to Distribution
        The quantities drawn, in the order drawn.
    """

    count: int = 1
    seed: int = 0
    axes: dict[str, Distribution] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if isinstance(self.count, bool) or not isinstance(self.count, int) or self.count < 1:
            raise ParameterError(f"count must be a positive integer, got {self.count!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError(f"seed must be a non-negative integer, got {self.seed!r}")

    def draws(self, limit: int | None = None) -> dict[str, list]:
        """Every axis's ``count`` values, drawn in the order of ``axes``; with ``limit``,
        only the first ``limit`` of each are kept (the same values: NumPy's generators
        draw a block of values as they draw them one by one, and the rest are drawn and
        dropped so that the next axis starts where it would)."""
        rng = np.random.default_rng(self.seed)
        keep = self.count if limit is None else min(self.count, limit)
        out = {}
        for name, dist in self.axes.items():
            out[name] = dist.draw(rng, keep)
            if keep < self.count:
                dist.skip(rng, self.count - keep)
        return out


@dataclass(frozen=True)
class LogInput:
    """The record of a filter-only study.

    Parameters
    ----------
    voltage, current : ndarray (N, 2)
        Alpha-beta stator voltage (V, applied from t_k) and current (A, at t_k).
    measured_speed_rpm : ndarray (N,) or None
        The log's measured speed, rpm (needed for the speed-error metrics).
    time : ndarray (N,)
        s.
    sample_period : float
        s.
    motor : MotorParameters
        The motor the filter is set up for before detuning.
    ekf : EkfConfig
        Filter settings (its sample period is the record's).
    source : str
        The log's path, for messages.
    digest : str
        SHA-256 of the log file's bytes (part of the study hash).
    """

    voltage: np.ndarray
    current: np.ndarray
    measured_speed_rpm: np.ndarray | None
    time: np.ndarray
    sample_period: float
    motor: MotorParameters
    ekf: EkfConfig
    source: str
    digest: str


@dataclass(frozen=True)
class Study:
    """Many runs of one scenario (or one log) with some inputs varied.

    Parameters
    ----------
    name, description : str
        For ``imekf sweep --list`` and reports.
    grid : dict of str to tuple
        Grid axes, name -> values (see the module docstring for names and units).
    monte_carlo : MonteCarlo
        Draws per grid point.
    metrics : tuple of str
        Metrics kept per run (:data:`DRIVE_METRICS` or :data:`LOG_METRICS`).
    scenario : Scenario or None
        Base scenario of a closed-loop study.
    log : LogInput or None
        Record of a filter-only study (exactly one of ``scenario`` and ``log``).
    main_axes : tuple of str
        The (up to two) axes of the heat maps; by default the first two grid axes.
    failure_speed_error_rpm : float or None
        rpm; None: :data:`FAILURE_SPEED_FRACTION` x rated speed.
    source_hash : str
        Hash of the study's inputs (:func:`study_hash`); results of different
        hashes are never mixed.
    """

    name: str
    description: str
    grid: dict[str, tuple]
    monte_carlo: MonteCarlo
    metrics: tuple[str, ...]
    scenario: Scenario | None = None
    log: LogInput | None = None
    main_axes: tuple[str, ...] = ()
    failure_speed_error_rpm: float | None = None
    source_hash: str = ""

    def __post_init__(self) -> None:
        if (self.scenario is None) == (self.log is None):
            raise ParameterError("a study needs exactly one of a base scenario and a log")
        seen: dict[str, str] = {}
        for name in self.axis_names:
            axis = canonical_axis(name)
            if axis in seen:
                raise ParameterError(f"axis {name} is the axis {seen[axis]} again "
                                     f"(both stand for {axis})")
            seen[axis] = name
        for name, values in self.grid.items():
            check_axis_name(name, log_study=self.log is not None)
            if len(values) == 0:
                raise ParameterError(f"axis {name}: empty grid")
        for name in self.monte_carlo.axes:
            check_axis_name(name, log_study=self.log is not None)
            if name in self.grid:
                raise ParameterError(f"axis {name} is both a grid and a Monte Carlo axis")
        allowed = LOG_METRICS if self.log is not None else DRIVE_METRICS
        if not self.metrics:
            raise ParameterError("metrics: the list is empty")
        for metric in self.metrics:
            if metric not in allowed:
                raise ParameterError(f"unknown metric '{metric}' (known: {', '.join(allowed)})")
        for name in self.main_axes:
            if name not in self.axis_names:
                raise ParameterError(f"main_axes: '{name}' is not an axis of the study")
        if not self.main_axes:
            object.__setattr__(self, "main_axes", tuple(self.grid)[:2])
        if len(set(self.metrics)) != len(self.metrics):
            twice = next(m for m in self.metrics if self.metrics.count(m) > 1)
            raise ParameterError(f"metrics: '{twice}' is named twice")
        if len(set(self.main_axes)) != len(self.main_axes):
            raise ParameterError(f"main_axes: '{self.main_axes[0]}' is named twice")
        tol = self.failure_speed_error_rpm
        if tol is not None and not (_finite_number(tol) and tol > 0):
            raise ParameterError(f"failure_speed_error_rpm must be a positive number, got "
                                 f"{shown(tol)}")

    @property
    def axis_names(self) -> tuple[str, ...]:
        """Grid axes, then Monte Carlo axes."""
        return tuple(self.grid) + tuple(self.monte_carlo.axes)

    @property
    def size(self) -> int:
        """Number of runs."""
        return math.prod(len(v) for v in self.grid.values()) * self.monte_carlo.count

    @property
    def failure_tolerance_rpm(self) -> float:
        """The speed error beyond which a run counts as failed, rpm."""
        if self.failure_speed_error_rpm is not None:
            return float(self.failure_speed_error_rpm)
        motor = self.scenario.motor if self.scenario is not None else self.log.motor
        return FAILURE_SPEED_FRACTION * motor.rated.speed

    @property
    def steps_per_run(self) -> int:
        """Sample periods of one run at the base sample period (for chunk sizing)."""
        if self.log is not None:
            return int(len(self.log.time))
        return max(1, int(round(self.scenario.duration / self.scenario.drive.sample_period)))

    def runs(self, limit: int | None = None) -> list[dict]:
        """Every run's axis values (or the first ``limit`` runs'), in run order:
        ``{"run": k, "draw": d, axis: value}``."""
        return list(self.iter_runs(limit))

    def iter_runs(self, limit: int | None = None) -> Iterator[dict]:
        """The runs of :meth:`runs`, one at a time (none is kept)."""
        draws = self.monte_carlo.draws(limit)  # only the draws the runs use
        k = 0
        for point in itertools.product(*self.grid.values()):
            for d in range(self.monte_carlo.count):
                if limit is not None and k >= limit:
                    return
                row = {"run": k, "draw": d}
                row.update(zip(self.grid, point, strict=True))
                row.update({name: values[d] for name, values in draws.items()})
                yield row
                k += 1


def canonical_axis(name: str) -> str:
    """The axis a name stands for (aliases resolved)."""
    return ALIASES.get(name, name)


def check_axis_name(name: str, log_study: bool = False) -> None:
    """Raise ParameterError for a name that is not an axis."""
    name = canonical_axis(name)
    head, _, tail = name.partition(".")
    if head in ("estimator", "plant") and tail:
        if tail not in MOTOR_FIELDS:
            raise ParameterError(f"unknown axis '{name}': {head}. takes "
                                 f"{', '.join(MOTOR_FIELDS)}")
        if head == "plant" and log_study:
            raise ParameterError(f"axis '{name}': a log study has no plant to change")
        return
    if log_study:
        if head == "ekf" and tail in _ekf_number_fields():
            return
        raise ParameterError(f"unknown axis '{name}' for a log study (estimator.P with P in "
                             f"{', '.join(MOTOR_FIELDS)}, or ekf.F with F in "
                             f"{', '.join(_ekf_number_fields())})")
    if name in ("speed", "load"):
        return
    if head == "drive" and tail in _DRIVE_KINDS:
        return
    group = setting_group(tail) if head == "drive" else None
    if group in DRIVE_TABLES:
        raise ParameterError(f"axis '{name}': {tail} belongs in drive.{group}: name the axis "
                             f"drive.{group}.{tail}")
    raise ParameterError(
        f"unknown axis '{name}' (estimator.P, plant.P with P in {', '.join(MOTOR_FIELDS)}; "
        f"speed; load; drive.G.F with F a setting of [drive.G], G one of "
        f"{', '.join(DRIVE_TABLES)}; drive.sample_period, drive.seed, drive.estimator; "
        f"{', '.join(ALIASES)})"
    )


def axis_kind(name: str) -> str:
    """What values an axis takes: ``"number"``, ``"integer"``, ``"boolean"`` or
    ``"string"`` (the kinds of :mod:`imekf.io.toml_file`); for a checked name."""
    name = canonical_axis(name)
    head, _, tail = name.partition(".")
    if head == "drive" and tail:
        return _DRIVE_KINDS.get(tail, "number")
    return "number"  # estimator., plant., speed, load, ekf. (number fields only)


def _ekf_number_fields() -> tuple[str, ...]:
    config = EkfConfig()
    return tuple(f.name for f in fields(EkfConfig) if f.name != "sample_period"
                 and isinstance(getattr(config, f.name), (int, float))
                 and not isinstance(getattr(config, f.name), bool))


def _scaled_motor(motor: MotorParameters, changes: dict[str, float], label: str,
                  reference: MotorParameters | None = None) -> MotorParameters:
    """``motor`` with each short-named parameter set to reference value x (1 + pct/100)."""
    if not changes:
        return motor
    reference = motor if reference is None else reference
    values = {}
    leak_s = reference.stator_inductance - reference.magnetizing_inductance
    leak_r = reference.rotor_inductance - reference.magnetizing_inductance
    for short, percent in changes.items():
        if isinstance(percent, bool) or not isinstance(percent, (int, float)) \
                or not math.isfinite(percent):
            raise ParameterError(f"{label}.{short} must be a number (percent), got {percent!r}")
        name = MOTOR_FIELDS[short]
        value = getattr(reference, name) * (1.0 + percent / 100.0)
        values[name] = value
        if short == "Lm":
            values.setdefault("stator_inductance", leak_s + value)
            values.setdefault("rotor_inductance", leak_r + value)
    # explicit Ls / Lr changes win over the ones Lm implies
    for short in ("Ls", "Lr"):
        if short in changes:
            values[MOTOR_FIELDS[short]] = getattr(reference, MOTOR_FIELDS[short]) * (
                1.0 + changes[short] / 100.0)
    return motor.with_changes(**values)


def _scaled_profile(profile: Profile, peak: float, label: str) -> Profile:
    if isinstance(peak, bool) or not isinstance(peak, (int, float)) or not math.isfinite(peak):
        raise ParameterError(f"{label} must be a number, got {peak!r}")
    base = max(abs(v) for v in profile.values)
    if base == 0.0:
        if peak == 0.0:
            return profile
        raise ParameterError(f"{label}: the base scenario's profile is zero throughout, "
                             "so it cannot be scaled")
    return Profile(profile.times, tuple(v * (peak / base) for v in profile.values))


@dataclass(frozen=True)
class DriveRun:
    """The inputs of one closed-loop run, built from a study's base and a run's values."""

    plant: MotorParameters
    model: MotorParameters
    drive: DriveConfig
    speed_reference: Profile
    load_torque: Profile
    duration: float
    plant_initial_speed_rpm: float
    steady_window: float


def split_values(values: dict) -> dict[str, dict]:
    """Group a run's axis values: estimator, plant, drive, ekf, speed, load."""
    groups: dict[str, dict] = {"estimator": {}, "plant": {}, "drive": {}, "ekf": {}}
    for name, value in values.items():
        if name in ("run", "draw"):
            continue
        name = canonical_axis(name)
        head, _, tail = name.partition(".")
        if tail:
            groups[head][tail] = value
        else:
            groups[head] = value
    return groups


def drive_run(scenario: Scenario, values: dict) -> DriveRun:
    """The closed-loop inputs of one run (raises ParameterError naming the axis)."""
    groups = split_values(values)
    plant = _scaled_motor(scenario.plant_motor, groups["plant"], "plant")
    if groups["estimator"]:
        model = _scaled_motor(scenario.model, groups["estimator"], "estimator", reference=plant)
    else:
        model = scenario.model
    drive = scenario.drive
    if groups["drive"]:
        changes = {}
        for key, value in groups["drive"].items():
            if key == "seed" and isinstance(value, float) and value.is_integer():
                value = int(value)
            changes[key] = value
        drive = drive.with_settings(changes)
    if groups["ekf"]:  # EKF settings of the drive's filter (imekf tune's candidates)
        ekf = drive.estimator.ekf.with_changes(**groups["ekf"])
        drive = drive.with_changes(estimator={"ekf": ekf})
    speed = scenario.speed_reference
    if "speed" in groups:
        speed = _scaled_profile(speed, groups["speed"], "speed")
    load = scenario.load_torque
    if "load" in groups:
        load = _scaled_profile(load, groups["load"] * scenario.motor.rated_torque, "load")
    samples = scenario.duration / drive.sample_period
    if samples < MIN_RUN_SAMPLES:
        raise ParameterError(f"drive.sample_period {drive.sample_period!r} s is too long for "
                             f"{scenario.duration!r} s (fewer than {MIN_RUN_SAMPLES} samples)")
    if samples > MAX_RUN_SAMPLES:
        raise ParameterError(f"drive.sample_period {drive.sample_period!r} s gives {samples:.3g} "
                             f"samples in {scenario.duration!r} s, more than the "
                             f"{MAX_RUN_SAMPLES:.0e} a run holds in memory "
                             "(imekf.scenarios.scenario.MAX_RUN_SAMPLES)")
    drive = drive.resolve(model)  # raises for settings the motor cannot take
    return DriveRun(plant, model, drive, speed, load, scenario.duration,
                    scenario.plant_initial_speed_rpm, scenario.steady_window)


def log_run(log: LogInput, values: dict) -> tuple[MotorParameters, EkfConfig]:
    """The filter-only inputs of one run: the detuned motor and the EKF settings."""
    groups = split_values(values)
    motor = _scaled_motor(log.motor, groups["estimator"], "estimator")
    config = log.ekf
    if groups["ekf"]:
        config = config.with_changes(**groups["ekf"])
    return motor, config


def describe_run(values: dict) -> str:
    """``run 17 (estimator.Rr=-30, speed=300)`` for messages."""
    inner = ", ".join(f"{k}={v!r}" for k, v in values.items() if k not in ("run", "draw"))
    return f"run {values['run']} ({inner})"


def check_runs(study: Study, count: int | None = None) -> None:
    """Build every run's inputs once (or the first ``count`` runs'); raise ParameterError
    naming the first bad run."""
    for values in study.iter_runs(count):
        try:
            if study.log is not None:
                log_run(study.log, values)
            else:
                drive_run(study.scenario, values)
        except (ImekfError, TypeError, ValueError) as exc:
            raise ParameterError(f"{describe_run(values)}: {exc}") from None


def study_hash(document: dict, base: str) -> str:
    """SHA-256 (hex, 16 digits) of a parsed study document and its base's description.

    Formatting and comments of the file do not change it; any value does, and so
    does a change of the base scenario, its motor or the log's bytes.
    """
    text = json.dumps({"study": document, "base": base, "format": 1}, sort_keys=True,
                      default=repr)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


