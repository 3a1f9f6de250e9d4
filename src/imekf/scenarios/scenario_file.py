"""Scenario files (TOML): a drive experiment a user can copy and edit.

Format (SI units; speeds in rpm)::

    [scenario]
    name = "load-step"
    description = "rated-load step at rated speed, then load removal"
    motor = "motulator-2.2kw"        # preset name, or a motor .toml path
                                     # (relative paths are from this file's folder;
                                     # a shipped scenario's: the library's)
    model_motor = "paper-2.2kw"      # optional: the motor the controller and the
                                     # estimator know (preset or path, as motor);
                                     # default: motor (the plant is motor, scaled)
    duration = 3.0                   # s
    steady_window = 0.5              # s, final window used for steady-state metrics
    plant_initial_speed_rpm = 0.0    # rpm, real motor's speed at t = 0 (flying start)

    [scenario.speed_reference]       # piecewise linear, rpm; held outside the corners
    times = [0.0, 0.5, 1.3]          # s, increasing; a time given twice is a step
    values = [0.0, 0.0, 1400.0]
    unit = "rpm"                     # the only unit (optional)

    [scenario.load_torque]           # piecewise linear, N m
    times = [0.0, 1.8, 1.8]          # a step at 1.8 s (a sample at 1.8 s sees 0)
    values = [0.0, 0.0, 1.0]
    unit = "rated"                   # "N m" (default) or "rated": fractions of rated torque

    [[scenario.windows]]             # optional, one table per window: metrics over
    name = "after-step"              # [start, stop), s, besides start-up and steady
    start = 1.8                      # (imekf.scenarios.scenario.MetricWindow)
    stop = 2.5

    [scenario.plant_scaling]         # optional: the real motor differs from the nominal
    rotor_resistance = 1.5           # factor on the field of the same name

    [drive]                          # optional: imekf.simulation.drive.DriveConfig
    sample_period = 1e-4             # s
    seed = 0                         # of the current-sensor noise
    estimator = "ekf"                # a name of imekf.estimators.registry, or
                                     # "recommended"; none given: imekf simulate runs
                                     # the recommended configuration
                                     # (imekf.simulation.recommended)

    [drive.inverter]                 # optional: imekf.inverter.config.InverterConfig
    model = "averaged"               # or "switched"
    dead_time = 2e-6                 # s

    [drive.sensing]                  # optional: imekf.simulation.drive_config.SensingConfig
    sensorless = true
    adc_bits = "none"                # no ADC quantisation (with current_noise = 0.0:
    current_noise = 0.0              # ideal sensors)

    [drive.controller]               # optional: imekf.control.config.ControllerConfig
    speed_bandwidth = 31.4           # rad/s

    [drive.limits]                   # optional: imekf.control.config.LimitsConfig
    torque_limit = 29.2              # N m

    [ekf]                            # optional: any field of imekf.estimators.ekf.EkfConfig
    discretization = "zoh"

    [estimator]                      # optional: imekf.estimators.registry.EstimatorSettings
    mras_kp = 150.0

The ``[drive]`` tables mirror the sub-configurations of
:class:`~imekf.simulation.drive.DriveConfig`; the estimator's settings are the ``[ekf]``
and ``[estimator]`` tables, the same ``[ekf]`` table as an EKF configuration file
(:mod:`imekf.estimators.config_file`), so that a tuned ``[ekf]`` table fits either.
Unknown keys are errors that name the key and the table; a sub-configuration's setting
in ``[drive]`` itself is refused with its table (``dead_time belongs in
[drive.inverter]``).
"""

from __future__ import annotations

import math
from dataclasses import fields, replace
from importlib import resources
from pathlib import Path

from imekf.control.config import ControllerConfig, LimitsConfig
from imekf.errors import ImekfError, InputDataError, ParameterError
from imekf.estimators.config_file import ekf_config_from_mapping
from imekf.estimators.registry import EstimatorSettings
from imekf.inverter.config import InverterConfig
from imekf.io.toml_file import (
    INTEGER,
    NUMBER,
    STRING,
    TABLE,
    check_keys,
    kinds_of,
    numbers,
    read_named_toml,
    shipped_names,
    typed_values,
)
from imekf.motor.motor_file import load_motor
from imekf.motor.parameters import MotorParameters
from imekf.scenarios.scenario import MetricWindow, Scenario
from imekf.simulation.drive import DriveConfig, setting_group
from imekf.simulation.drive_config import SensingConfig
from imekf.simulation.profiles import Profile
from imekf.simulation.recommended import RECOMMENDED

_SCENARIO_KINDS = {
    "name": STRING, "description": STRING, "motor": STRING, "model_motor": STRING,
    "duration": NUMBER,
    "steady_window": NUMBER, "plant_initial_speed_rpm": NUMBER,
    "speed_reference": "profile", "load_torque": "profile", "plant_scaling": TABLE,
    "windows": "windows",
}
_WINDOW_KINDS = {"name": STRING, "start": NUMBER, "stop": NUMBER}
_PROFILE_KINDS = {"times": numbers(), "values": numbers(), "unit": STRING}
DRIVE_TABLES = {"inverter": InverterConfig, "sensing": SensingConfig,
                "controller": ControllerConfig, "limits": LimitsConfig}
"""The tables of ``[drive]`` (``[drive.inverter]``, ...) and the sub-configurations of
:class:`~imekf.simulation.drive.DriveConfig` they hold."""


def library_names() -> list[str]:
    """Names of the shipped scenarios."""
    return shipped_names("imekf.scenarios", "library")


def _profile(table, where: str, rated: float | None = None) -> Profile:
    """A piecewise-linear profile from a table (times, values, unit) or one number."""
    if isinstance(table, (int, float)) and not isinstance(table, bool):
        table = {"times": [0.0], "values": [float(table)]}
    if not isinstance(table, dict):
        raise InputDataError(f"{where} must be a table with times and values, or a number, "
                             f"got {table!r}")
    values = typed_values(table, _PROFILE_KINDS, where, required=("times", "values"))
    allowed = ("N m", "rated") if rated is not None else ("rpm",)
    unit = values.get("unit", allowed[0])
    points = values["values"]
    if unit not in allowed:
        raise InputDataError(f"{where}: unit must be one of "
                             f"{', '.join(repr(a) for a in allowed)}, got {unit!r}")
    if unit == "rated":
        if math.isnan(rated):
            raise InputDataError(f"{where}: unit 'rated' needs the motor's nameplate "
                                 "([motor.rated]); give the load in 'N m'")
        points = tuple(v * rated for v in points)
    try:
        return Profile(values["times"], points)
    except ParameterError as exc:
        raise InputDataError(f"{where}: {exc}") from None


_DRIVE_KINDS = {"sample_period": NUMBER, "seed": INTEGER, "estimator": STRING,
                **{group: TABLE for group in DRIVE_TABLES}}
"""The keys of ``[drive]``: the drive's own settings and its sub-configurations' tables."""


def _table_of_setting(key: str, value) -> str | None:
    """Where a setting given in ``[drive]`` itself belongs (None: not a setting of the
    drive's sub-configurations)."""
    if key == "inverter" and not isinstance(value, dict):
        return "inverter belongs in [drive.inverter] as model"
    if key == "ekf":
        return "ekf belongs in the [ekf] table"
    if key == "estimator_settings":
        return "estimator_settings belongs in the [estimator] table"
    group = setting_group(key)
    if group in DRIVE_TABLES:
        return f"{key} belongs in [drive.{group}]"
    return None


def drive_config_from_mapping(table: dict, where: str, base: DriveConfig) -> DriveConfig:
    """A DriveConfig from a ``[drive]`` table over ``base``: its own keys
    (``sample_period``, ``seed``, ``estimator``) and the tables of its sub-configurations
    (``[drive.inverter]``, ``[drive.sensing]``, ``[drive.controller]``,
    ``[drive.limits]``), each key read with its type. A sub-configuration's setting in
    ``[drive]`` itself is refused, naming its table. TOML has no null, so
    ``adc_bits = "none"`` stands for None: no quantisation."""
    if isinstance(table, dict):
        for key, value in table.items():
            place = _table_of_setting(key, value)
            if place is not None:
                raise InputDataError(f"{where}: {place}")
    values = typed_values(table, _DRIVE_KINDS, where)
    changes: dict = {key: values[key] for key in ("sample_period", "seed") if key in values}
    if "estimator" in values:
        changes["estimator"] = {"name": values["estimator"]}
    for group, cls in DRIVE_TABLES.items():
        if group not in values:
            continue
        sub = dict(values[group])
        here = f"{where.removesuffix(' [drive]')} [drive.{group}]"
        no_adc = group == "sensing" and sub.get("adc_bits") == "none"
        if no_adc:
            del sub["adc_bits"]
        elif group == "sensing" and isinstance(sub.get("adc_bits"), str):
            raise ParameterError(f"{here}: adc_bits must be an integer 2..32 or \"none\" "
                                 f"(no quantisation), got {sub['adc_bits']!r}")
        group_values = typed_values(sub, kinds_of(cls), here)
        if no_adc:
            group_values["adc_bits"] = None
        try:
            changes[group] = replace(getattr(base, group), **group_values)
        except ParameterError as exc:
            raise ParameterError(f"{here}: {exc}") from None
    try:
        return base.with_changes(**changes)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None


def scenario_from_mapping(data: dict, where: str, folder: Path | None = None) -> Scenario:
    """Build a Scenario from a parsed scenario document."""
    check_keys(data, ["scenario", "drive", "ekf", "estimator"], where)
    if "scenario" not in data:
        raise InputDataError(f"{where}: no [scenario] table")
    raw = data["scenario"]
    if isinstance(raw, dict):  # a copy: the caller's document is left as it was
        raw = dict(raw)
    profiles = {k: raw.pop(k) for k in ("speed_reference", "load_torque")
                if isinstance(raw, dict) and k in raw}
    window_rows = raw.pop("windows", []) if isinstance(raw, dict) else []
    kinds = {k: v for k, v in _SCENARIO_KINDS.items() if v not in ("profile", "windows")}
    table = typed_values(raw, kinds, f"{where} [scenario]", required=("motor", "duration"))
    if "speed_reference" not in profiles:
        raise InputDataError(f"{where} [scenario]: missing key 'speed_reference'")
    motor = _scenario_motor(table, "motor", where, folder)
    model_motor = (_scenario_motor(table, "model_motor", where, folder)
                   if "model_motor" in table else None)
    drive = DriveConfig()
    drive_table = data.get("drive", {})
    if isinstance(drive_table, dict) and "sample_period" in drive_table:
        # one sample period: the [ekf] table is read against the drive's
        try:
            drive = drive.with_changes(sample_period=drive_table["sample_period"])
        except ParameterError as exc:
            raise ParameterError(f"{where} [drive]: {exc}") from None
    if "ekf" in data:
        ekf = ekf_config_from_mapping(data["ekf"], f"{where} [ekf]", base=drive.estimator.ekf)
        try:
            drive = drive.with_changes(estimator={"ekf": ekf})
        except ParameterError as exc:  # what the drive refuses of a valid EKF config
            raise ParameterError(f"{where} [ekf]: {exc}") from None
    if "estimator" in data:
        settings = typed_values(data["estimator"], kinds_of(EstimatorSettings),
                                f"{where} [estimator]")
        try:
            drive = drive.with_changes(estimator={"settings": EstimatorSettings(**settings)})
        except ParameterError as exc:
            raise ParameterError(f"{where} [estimator]: {exc}") from None
    estimator_given = isinstance(drive_table, dict) and "estimator" in drive_table
    if estimator_given and drive_table["estimator"] == RECOMMENDED:  # what simulate runs
        estimator_given = False
        drive_table = {k: v for k, v in drive_table.items() if k != "estimator"}
    if "drive" in data:
        drive = drive_config_from_mapping(drive_table, f"{where} [drive]", drive)
    scalable = {f.name: NUMBER for f in fields(motor) if isinstance(getattr(motor, f.name), float)}
    scaling = typed_values(table.get("plant_scaling", {}), scalable,
                           f"{where} [scenario.plant_scaling]")
    try:
        return Scenario(
            name=table.get("name", Path(where).stem),
            description=table.get("description", ""),
            motor=motor,
            duration=table["duration"],
            speed_reference=_profile(profiles["speed_reference"],
                                     f"{where} [scenario.speed_reference]"),
            load_torque=_profile(profiles.get("load_torque", 0.0),
                                 f"{where} [scenario.load_torque]",
                                 motor.rated_torque if motor.has_nameplate else math.nan),
            drive=drive,
            plant_scaling=scaling,
            plant_initial_speed_rpm=table.get("plant_initial_speed_rpm", 0.0),
            steady_window=table.get("steady_window", 0.5),
            model_motor=model_motor,
            windows=_windows(window_rows, where),
            estimator_given=estimator_given,
        )
    except ParameterError as exc:
        if str(exc).startswith(where):  # already names the file (and the table)
            raise
        raise ParameterError(f"{where}: {exc}") from None


def _windows(rows, where: str) -> tuple[MetricWindow, ...]:
    """The ``[[scenario.windows]]`` rows (rows counted from 1), each a MetricWindow."""
    if not isinstance(rows, list) or not all(isinstance(row, dict) for row in rows):
        raise InputDataError(f"{where} [scenario]: windows must be an array of tables "
                             "([[scenario.windows]] with name, start, stop)")
    windows = []
    for number, row in enumerate(rows, start=1):
        here = f"{where} [[scenario.windows]] row {number}"
        values = typed_values(row, _WINDOW_KINDS, here, required=tuple(_WINDOW_KINDS))
        try:
            windows.append(MetricWindow(**values))
        except ParameterError as exc:
            raise ParameterError(f"{here}: {exc}") from None
    return tuple(windows)


def _scenario_motor(table: dict, key: str, where: str,
                    folder: Path | None) -> MotorParameters:
    """The motor a ``[scenario]`` key names (``motor``, ``model_motor``), loaded."""
    try:
        return load_motor(_motor_reference(table[key], folder))
    except ImekfError as exc:
        raise type(exc)(f"{where} [scenario] {key}: {exc}") from None


def _motor_reference(ref: str, folder: Path | None) -> str:
    """A scenario's motor: a preset name, or a .toml path relative to the scenario's folder."""
    if folder is not None and ref.endswith(".toml") and not Path(ref).is_absolute():
        return str(folder / ref)
    return ref


def scenario_input_files(name_or_path: str | Path) -> list[Path]:
    """The user's files a scenario reads (its own file and a motor file), for output checks.

    Shipped scenarios and preset motors are not files of the user's and are left out.
    Call after :func:`load_scenario` succeeded (the document is known to be valid).
    """
    document, _, folder = read_named_toml(name_or_path, "imekf.scenarios", "library", "scenario")
    if folder is None:
        return []
    files = [Path(name_or_path)]
    for key in ("motor", "model_motor"):
        ref = document.get("scenario", {}).get(key)
        if isinstance(ref, str):
            motor = Path(_motor_reference(ref, folder))
            if motor.is_file() and motor not in files:
                files.append(motor)
    return files


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A shipped scenario by name, or a scenario TOML file by path."""
    document, where, folder = read_named_toml(name_or_path, "imekf.scenarios", "library",
                                              "scenario")
    if folder is None:  # a shipped scenario: its motor files are shipped beside it
        folder = Path(str(resources.files("imekf.scenarios") / "library"))
    return scenario_from_mapping(document, where, folder)


def scenario_library_path(name: str) -> Path:
    """Path of a shipped scenario file (to copy and edit; ``imekf simulate --list``)."""
    return Path(str(resources.files("imekf.scenarios") / "library" / f"{name}.toml"))
