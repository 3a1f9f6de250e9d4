"""Scenario files (TOML): a drive experiment a user can copy and edit.

Format (SI units; speeds in rpm)::

    [scenario]
    name = "load-step"
    description = "rated-load step at rated speed, then load removal"
    motor = "motulator-2.2kw"        # preset name, or a motor .toml path
                                     # (relative paths are from this file's folder)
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

    [scenario.plant_scaling]         # optional: the real motor differs from the nominal
    rotor_resistance = 1.5           # factor on the field of the same name

    [drive]                          # optional: any field of imekf.simulation.drive.DriveConfig
    sensorless = true
    inverter = "averaged"
    adc_bits = "none"                # no ADC quantisation (with current_noise = 0.0:
                                     # ideal sensors)

    estimator = "ekf"                # or ekf-load, ekf-rr, ekf-rr-sensorless, mras,
                                     # current-model (imekf.estimators.registry)

    [ekf]                            # optional: any field of imekf.estimators.ekf.EkfConfig
    discretization = "zoh"

    [estimator]                      # optional: imekf.estimators.registry.EstimatorSettings
    mras_kp = 150.0

Unknown keys are errors that name the key and the table.
"""

from __future__ import annotations

from dataclasses import fields, replace
from importlib import resources
from pathlib import Path

from imekf.errors import InputDataError, ParameterError
from imekf.estimators.config_file import ekf_config_from_mapping
from imekf.estimators.registry import EstimatorSettings
from imekf.io.toml_file import check_keys, read_named_toml, shipped_names
from imekf.motor.motor_file import load_motor
from imekf.scenarios.scenario import Scenario
from imekf.simulation.drive import DriveConfig
from imekf.simulation.profiles import Profile

_SCENARIO_KEYS = ("name", "description", "motor", "duration", "steady_window",
                  "plant_initial_speed_rpm", "speed_reference", "load_torque", "plant_scaling")
_PROFILE_KEYS = ("times", "values", "unit")


def library_names() -> list[str]:
    """Names of the shipped scenarios."""
    return shipped_names("imekf.scenarios", "library")


def _profile(table, where: str, rated: float | None = None) -> Profile:
    if isinstance(table, (int, float)):
        table = {"times": [0.0], "values": [float(table)]}
    if not isinstance(table, dict):
        raise InputDataError(f"{where} must be a table with times and values, or a number")
    check_keys(table, _PROFILE_KEYS, where)
    for key in ("times", "values"):
        if key not in table:
            raise InputDataError(f"{where}: missing key '{key}'")
    allowed = ("N m", "rated") if rated is not None else ("rpm",)
    unit = table.get("unit", allowed[0])
    values = table["values"]
    if unit not in allowed:
        raise InputDataError(f"{where}: unit must be one of "
                             f"{', '.join(repr(a) for a in allowed)}, got {unit!r}")
    if unit == "rated":
        try:
            values = [v * rated for v in values]
        except TypeError:
            raise InputDataError(f"{where}: values must be numbers, got {values!r}") from None
    try:
        return Profile(tuple(table["times"]), tuple(values))
    except (ParameterError, TypeError) as exc:
        raise InputDataError(f"{where}: {exc}") from None


def drive_config_from_mapping(table: dict, where: str, base: DriveConfig) -> DriveConfig:
    """A DriveConfig from a ``[drive]`` table over ``base``."""
    names = [f.name for f in fields(DriveConfig) if f.name not in ("ekf", "estimator_settings")]
    check_keys(table, names, where)
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in table.items()}
    # TOML has no null: "none" stands for Python's None where a setting allows it
    if values.get("adc_bits") == "none":
        values["adc_bits"] = None
    elif isinstance(values.get("adc_bits"), str):
        raise ParameterError(f"{where}: drive.adc_bits must be an integer 2..32 or \"none\" "
                             f"(no quantisation), got {values['adc_bits']!r}")
    try:
        return base.with_changes(**values)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None


def scenario_from_mapping(data: dict, where: str, folder: Path | None = None) -> Scenario:
    """Build a Scenario from a parsed scenario document."""
    check_keys(data, ["scenario", "drive", "ekf", "estimator"], where)
    table = data.get("scenario")
    if not isinstance(table, dict):
        raise InputDataError(f"{where}: no [scenario] table")
    check_keys(table, _SCENARIO_KEYS, f"{where} [scenario]")
    for key in ("motor", "duration", "speed_reference"):
        if key not in table:
            raise InputDataError(f"{where} [scenario]: missing key '{key}'")
    motor_ref = str(table["motor"])
    if folder is not None and motor_ref.endswith(".toml") and not Path(motor_ref).is_absolute():
        motor_ref = str(folder / motor_ref)
    motor = load_motor(motor_ref)
    drive = DriveConfig()
    drive_table = data.get("drive", {})
    if isinstance(drive_table, dict) and "sample_period" in drive_table:
        # one sample period: the [ekf] table is read against the drive's
        try:
            drive = drive.with_changes(sample_period=drive_table["sample_period"])
        except ParameterError as exc:
            raise ParameterError(f"{where} [drive]: {exc}") from None
    if "ekf" in data:
        drive = replace(drive, ekf=ekf_config_from_mapping(data["ekf"], f"{where} [ekf]",
                                                           base=drive.ekf))
    if "estimator" in data:
        table_e = data["estimator"]
        check_keys(table_e, [f.name for f in fields(EstimatorSettings)], f"{where} [estimator]")
        try:
            drive = replace(drive, estimator_settings=EstimatorSettings(**table_e))
        except ParameterError as exc:
            raise ParameterError(f"{where} [estimator]: {exc}") from None
    if "drive" in data:
        drive = drive_config_from_mapping(data["drive"], f"{where} [drive]", drive)
    scaling = table.get("plant_scaling", {})
    if not isinstance(scaling, dict):
        raise InputDataError(f"{where} [scenario.plant_scaling] must be a table")
    check_keys(scaling, [f.name for f in fields(motor) if isinstance(getattr(motor, f.name),
                                                                      float)],
               f"{where} [scenario.plant_scaling]")
    try:
        return Scenario(
            name=str(table.get("name", Path(where).stem)),
            description=str(table.get("description", "")),
            motor=motor,
            duration=float(table["duration"]),
            speed_reference=_profile(table["speed_reference"],
                                     f"{where} [scenario.speed_reference]"),
            load_torque=_profile(table.get("load_torque", 0.0),
                                 f"{where} [scenario.load_torque]", motor.rated_torque),
            drive=drive,
            plant_scaling=dict(scaling),
            plant_initial_speed_rpm=float(table.get("plant_initial_speed_rpm", 0.0)),
            steady_window=float(table.get("steady_window", 0.5)),
        )
    except (ParameterError, TypeError, ValueError) as exc:
        if str(exc).startswith(where):  # already names the file (and the table)
            raise
        raise ParameterError(f"{where}: {exc}") from None


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A shipped scenario by name, or a scenario TOML file by path."""
    document, where, folder = read_named_toml(name_or_path, "imekf.scenarios", "library",
                                              "scenario")
    return scenario_from_mapping(document, where, folder)


def scenario_library_path(name: str) -> Path:
    """Path of a shipped scenario file (to copy and edit; ``imekf simulate --list``)."""
    return Path(str(resources.files("imekf.scenarios") / "library" / f"{name}.toml"))
