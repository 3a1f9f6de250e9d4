"""Study files (TOML): many runs of a scenario or of a log, as a user can copy and edit.

Format (axis names and units in :mod:`imekf.sweep.study`)::

    [study]
    name = "detuning-rr-lm"
    description = "Rr x Lm estimator errors of -30..+30 % at three speeds, rated load"
    scenario = "detuning-base.toml"  # base: shipped scenario name or .toml path
                                     # (relative paths are from this file's folder)
    # log = "run.csv"                # or a log (filter-only study) ...
    # motor = "motulator-2.2kw"      # ... with the motor the filter is set up for
    duration = 3.0                   # s, optional: cut the base scenario
    metrics = ["speed_error_rms_rpm_steady", "flux_estimation_error_percent"]
    main_axes = ["estimator.Rr", "estimator.Lm"]   # heat-map axes (default: first two)
    failure_speed_error_rpm = 72.0   # optional (default 5 % of rated speed)

    [axes]                           # grid axes: a list, or linspace / logspace
    "estimator.Rr" = { linspace = [-30.0, 30.0, 13] }   # start, stop, count
    "estimator.Lm" = [-30.0, -15.0, 0.0, 15.0, 30.0]
    speed = [300.0, 800.0, 1400.0]
    "drive.sample_period" = { logspace = [-4.3, -3.7, 4] }  # 10**start .. 10**stop

    [monte_carlo]                    # optional: draws per grid point
    count = 200
    seed = 1
    [monte_carlo.axes]
    seed = { distribution = "integers", low = 0, high = 2147483647 }
    "estimator.Rs" = { distribution = "normal", mean = 0.0, std = 5.0 }

    [ekf]                            # log studies only: EkfConfig fields

Unknown keys, axes and metrics are errors naming the file and the key.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np

from imekf.errors import ImekfError, InputDataError, ParameterError
from imekf.estimators.config_file import ekf_config_from_mapping
from imekf.estimators.ekf import EkfConfig
from imekf.io.toml_file import check_keys, read_named_toml, shipped_names
from imekf.motor.motor_file import load_motor
from imekf.scenarios.scenario_file import load_scenario
from imekf.sweep.study import (
    DEFAULT_DRIVE_METRICS,
    LOG_METRICS,
    Distribution,
    LogInput,
    MonteCarlo,
    Study,
    check_axis_name,
    check_runs,
    study_hash,
)

PACKAGE = "imekf.sweep"
FOLDER = "studies"
_STUDY_KEYS = ("name", "description", "scenario", "log", "motor", "duration", "metrics",
               "main_axes", "failure_speed_error_rpm")
MAX_GRID_POINTS = 1_000_000
"""Largest grid axis accepted from linspace/logspace (a guard against typos)."""


def study_names() -> list[str]:
    """Names of the shipped studies."""
    return [n for n in shipped_names(PACKAGE, FOLDER) if not n.endswith("-base")]


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputDataError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def _grid(value, where: str) -> tuple:
    if isinstance(value, list):
        if not value:
            raise InputDataError(f"{where}: empty grid")
        kinds = {type(v) for v in value}
        if kinds <= {int, float} or kinds <= {str} or kinds <= {bool}:
            return tuple(value)
        raise InputDataError(f"{where}: values must all be numbers, all strings or all "
                             f"booleans, got {value!r}")
    if isinstance(value, dict):
        check_keys(value, ["linspace", "logspace"], where)
        if len(value) != 1:
            raise InputDataError(f"{where}: give linspace or logspace, not both")
        (kind, spec), = value.items()
        if not isinstance(spec, list) or len(spec) != 3:
            raise InputDataError(f"{where}.{kind} must be [start, stop, count]")
        start = _number(spec[0], f"{where}.{kind} start")
        stop = _number(spec[1], f"{where}.{kind} stop")
        count = spec[2]
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise InputDataError(f"{where}.{kind}: count must be a positive integer, "
                                 f"got {count!r}")
        if count > MAX_GRID_POINTS:
            raise InputDataError(f"{where}.{kind}: count {count} exceeds {MAX_GRID_POINTS}")
        values = (np.linspace(start, stop, count) if kind == "linspace"
                  else np.logspace(start, stop, count))
        return tuple(float(v) for v in values)
    raise InputDataError(f"{where} must be a list of values or a table with linspace or "
                         f"logspace, got {value!r}")


def _monte_carlo(table, where: str) -> MonteCarlo:
    if not isinstance(table, dict):
        raise InputDataError(f"{where} must be a table")
    check_keys(table, ["count", "seed", "axes"], where)
    axes_table = table.get("axes", {})
    if not isinstance(axes_table, dict):
        raise InputDataError(f"{where}.axes must be a table")
    axes = {}
    for name, spec in axes_table.items():
        at = f"{where}.axes.{name}"
        if not isinstance(spec, dict) or "distribution" not in spec:
            raise InputDataError(f"{at} must be a table with a distribution")
        kind = spec["distribution"]
        from imekf.sweep.study import DISTRIBUTIONS

        if kind not in DISTRIBUTIONS:
            raise InputDataError(f"{at}: unknown distribution {kind!r} (known: "
                                 f"{', '.join(DISTRIBUTIONS)})")
        names = DISTRIBUTIONS[kind]
        check_keys(spec, ["distribution", *names], at)
        missing = [n for n in names if n not in spec]
        if missing:
            raise InputDataError(f"{at}: missing key '{missing[0]}'")
        try:
            check_axis_name(name)
            axes[name] = Distribution(kind, tuple(spec[n] for n in names))
        except ParameterError as exc:
            raise InputDataError(f"{at}: {exc}") from None
    try:
        return MonteCarlo(count=table.get("count", 1), seed=table.get("seed", 0), axes=axes)
    except ParameterError as exc:
        raise InputDataError(f"{where}: {exc}") from None


def _resolve(ref: str, folder: Path | None) -> str:
    if folder is not None and ref.endswith(".toml") and not Path(ref).is_absolute():
        candidate = folder / ref
        return str(candidate)
    return ref


def _log_input(table: dict, document: dict, where: str, folder: Path | None) -> LogInput:
    from imekf.io.logs import read_log

    if "motor" not in table:
        raise InputDataError(f"{where} [study]: a log study needs 'motor'")
    path = Path(str(table["log"]))
    if folder is not None and not path.is_absolute():
        path = folder / path
    motor = load_motor(_resolve(str(table["motor"]), folder))
    log = read_log(path)
    config = EkfConfig()
    if "ekf" in document:
        config = ekf_config_from_mapping(document["ekf"], f"{where} [ekf]", base=config)
    config = config.at_sample_period(log.sample_period, f"the log {path}")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    return LogInput(log.stator_voltage, log.stator_current, log.measured_speed_rpm, log.time,
                    log.sample_period, motor, config, str(path), digest)


def study_from_mapping(document: dict, where: str, folder: Path | None = None) -> Study:
    """Build (and check every run of) a Study from a parsed study document."""
    check_keys(document, ["study", "axes", "monte_carlo", "ekf"], where)
    table = document.get("study")
    if not isinstance(table, dict):
        raise InputDataError(f"{where}: no [study] table")
    check_keys(table, _STUDY_KEYS, f"{where} [study]")
    if ("scenario" in table) == ("log" in table):
        raise InputDataError(f"{where} [study]: give exactly one of 'scenario' and 'log'")
    if "ekf" in document and "log" not in table:
        raise InputDataError(f"{where}: [ekf] is for log studies (set the scenario's [ekf])")
    log = None
    scenario = None
    if "log" in table:
        try:
            log = _log_input(table, document, where, folder)
        except ImekfError as exc:
            raise type(exc)(f"{where} [study] log: {exc}") from None
        base = f"log {log.digest} motor {log.motor!r} ekf {log.ekf!r}"
    else:
        if "motor" in table:
            raise InputDataError(f"{where} [study]: 'motor' is for log studies (the scenario "
                                 "names its motor)")
        try:
            scenario = load_scenario(_resolve(str(table["scenario"]), folder))
        except ImekfError as exc:
            raise type(exc)(f"{where} [study] scenario: {exc}") from None
        if "duration" in table:
            duration = _number(table["duration"], f"{where} [study] duration")
            if not duration > 0:
                raise InputDataError(f"{where} [study] duration must be positive")
            scenario = scenario.shortened(duration)
        base = repr(scenario)
    axes_table = document.get("axes", {})
    if not isinstance(axes_table, dict):
        raise InputDataError(f"{where} [axes] must be a table")
    grid = {}
    for name, value in axes_table.items():
        at = f"{where} [axes] {name}"
        try:
            check_axis_name(name, log_study=log is not None)
        except ParameterError as exc:
            raise InputDataError(f"{at}: {exc}") from None
        grid[name] = _grid(value, at)
    monte_carlo = _monte_carlo(document.get("monte_carlo", {}), f"{where} [monte_carlo]")
    metrics = table.get("metrics", LOG_METRICS if log is not None else DEFAULT_DRIVE_METRICS)
    if not isinstance(metrics, list | tuple) or not all(isinstance(m, str) for m in metrics):
        raise InputDataError(f"{where} [study] metrics must be a list of names")
    main_axes = table.get("main_axes", [])
    if not isinstance(main_axes, list) or not all(isinstance(m, str) for m in main_axes) \
            or len(main_axes) > 2:
        raise InputDataError(f"{where} [study] main_axes must be a list of up to two axes")
    try:
        study = Study(
            name=str(table.get("name", Path(where).stem)),
            description=str(table.get("description", "")),
            grid=grid,
            monte_carlo=monte_carlo,
            metrics=tuple(metrics),
            scenario=scenario,
            log=log,
            main_axes=tuple(main_axes),
            failure_speed_error_rpm=table.get("failure_speed_error_rpm"),
            source_hash=study_hash(document, base),
        )
        check_runs(study)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None
    return study


def load_study(name_or_path: str | Path) -> Study:
    """A shipped study by name, or a study TOML file by path."""
    document, where, folder = read_named_toml(name_or_path, PACKAGE, FOLDER, "study")
    if folder is None:  # shipped: relative paths are from the shipped folder
        from importlib import resources

        folder = Path(str(resources.files(PACKAGE) / FOLDER))
    return study_from_mapping(document, where, folder)


def study_path(name: str) -> Path:
    """Path of a shipped study file (to copy and edit)."""
    from importlib import resources

    return Path(str(resources.files(PACKAGE) / FOLDER / f"{name}.toml"))
