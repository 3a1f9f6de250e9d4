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

Unknown keys, axes and metrics are errors naming the file and the key; so is a value
of the wrong type (a boolean is never a number) and a grid value that is not a finite
number. A study larger than the caps of :mod:`imekf.sweep.size` is refused before any
of its runs is built, unless ``allow_large`` (``imekf sweep --allow-large``).
"""

from __future__ import annotations

import hashlib
import math
import re
from pathlib import Path

import numpy as np

from imekf.errors import ImekfError, InputDataError, ParameterError
from imekf.estimators.config_file import ekf_config_from_mapping
from imekf.estimators.ekf import EkfConfig
from imekf.io.toml_file import (
    NUMBER,
    STRING,
    check_keys,
    read_named_toml,
    shipped_names,
    shown,
    type_name,
    typed_value,
)
from imekf.motor.motor_file import load_motor
from imekf.scenarios.scenario_file import load_scenario, scenario_input_files
from imekf.sweep.size import MAX_STUDY_RUNS, check_size, estimate_size
from imekf.sweep.study import (
    DEFAULT_DRIVE_METRICS,
    DISTRIBUTIONS,
    LOG_METRICS,
    Distribution,
    LogInput,
    MonteCarlo,
    Study,
    axis_kind,
    check_axis_name,
    check_runs,
    study_hash,
)

PACKAGE = "imekf.sweep"
FOLDER = "studies"
_STUDY_KINDS = {"name": STRING, "description": STRING, "scenario": STRING, "log": STRING,
                "motor": STRING, "duration": NUMBER, "metrics": "strings",
                "main_axes": "strings", "failure_speed_error_rpm": NUMBER}
"""Keys of ``[study]`` and their kinds (``strings``: a list of strings)."""
MAX_GRID_POINTS = 1_000_000
"""Largest grid axis accepted from linspace/logspace (a guard against typos)."""
MAX_NAME_LENGTH = 100
"""Longest study name: it is part of the default output folder's name."""
_NAME = re.compile(r"^[^\x00-\x1f\x7f/\\]+$")


def study_names() -> list[str]:
    """Names of the shipped studies."""
    return [n for n in shipped_names(PACKAGE, FOLDER) if not n.endswith("-base")]


def _is_number(value) -> bool:
    """A number (a boolean is not one) that is finite and within a float's range."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    return abs(value) <= 2**63 if isinstance(value, int) else math.isfinite(value)


def _number(value, where: str) -> float:
    if not _is_number(value):
        raise InputDataError(f"{where} must be a finite number, got {shown(value)} "
                             f"({type_name(value)})")
    return float(value)


def _whole(value, where: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        what = "a positive integer" if low == 1 else "a non-negative integer"
        raise InputDataError(f"{where} must be {what}, got {shown(value)} "
                             f"({type_name(value)})")
    return value


def _check_name(name: str, where: str) -> str:
    """A study name, which names the default output folder ``imekf-sweep-NAME``."""
    if not name.strip() or not _NAME.match(name) or name.startswith(".") \
            or len(name) > MAX_NAME_LENGTH:
        raise InputDataError(
            f"{where} [study] name {shown(name)}: must be 1 to {MAX_NAME_LENGTH} "
            "characters without '/', '\\' or control characters, not starting with '.' "
            "(it names the output folder imekf-sweep-NAME)")
    return name


def _strings(value, where: str, key: str) -> tuple[str, ...]:
    if not isinstance(value, list):
        raise InputDataError(f"{where}: key '{key}' must be a list of names, got "
                             f"{shown(value)} ({type_name(value)})")
    for i, item in enumerate(value):
        if not isinstance(item, str):
            raise InputDataError(f"{where}: key '{key}' must be a list of names; item "
                                 f"{i + 1} is {shown(item)} ({type_name(item)})")
    return tuple(value)


def _study_table(document: dict, where: str) -> dict:
    """The checked values of ``[study]`` (types only)."""
    check_keys(document, ["study", "axes", "monte_carlo", "ekf"], where)
    table = document.get("study")
    if not isinstance(table, dict):
        raise InputDataError(f"{where}: no [study] table")
    at = f"{where} [study]"
    check_keys(table, list(_STUDY_KINDS), at)
    values = {}
    for key, value in table.items():
        kind = _STUDY_KINDS[key]
        values[key] = (_strings(value, at, key) if kind == "strings"
                       else typed_value(value, kind, at, key))
    values["name"] = _check_name(values.get("name", Path(where).stem), where)
    return values


def _grid_length(value, where: str) -> int:
    """How many values a grid axis has, from its spec (nothing is built)."""
    if isinstance(value, list):
        if not value:
            raise InputDataError(f"{where}: empty grid")
        return len(value)
    if isinstance(value, dict):
        check_keys(value, ["linspace", "logspace"], where)
        if len(value) != 1:
            raise InputDataError(f"{where}: give linspace or logspace, not both")
        (kind, spec), = value.items()
        if not isinstance(spec, list) or len(spec) != 3:
            raise InputDataError(f"{where}.{kind} must be [start, stop, count], got "
                                 f"{shown(spec)}")
        _number(spec[0], f"{where}.{kind} start")
        _number(spec[1], f"{where}.{kind} stop")
        count = spec[2]
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise InputDataError(f"{where}.{kind}: count must be a positive integer, "
                                 f"got {shown(count)} ({type_name(count)})")
        if count > MAX_GRID_POINTS:
            raise InputDataError(f"{where}.{kind}: count {count} exceeds {MAX_GRID_POINTS} "
                                 "(imekf.sweep.study_file.MAX_GRID_POINTS)")
        return count
    raise InputDataError(f"{where} must be a list of values or a table with linspace or "
                         f"logspace, got {shown(value)} ({type_name(value)})")


_EXPECTED = {"number": "numbers", "integer": "integers", "boolean": "true or false",
             "string": "strings (in quotes)"}
"""What each kind of axis takes (:func:`imekf.sweep.study.axis_kind`), for messages."""


def _grid_value(value, kind: str, where: str, index: int):
    ok = {"number": _is_number(value),
          "integer": (isinstance(value, int) and not isinstance(value, bool)
                      and abs(value) <= 2**63)
          or (isinstance(value, float) and value.is_integer() and abs(value) <= 2**63),
          "boolean": isinstance(value, bool),
          "string": isinstance(value, str)}[kind]
    if not ok:
        raise InputDataError(f"{where}: values must all be {_EXPECTED[kind]}; item {index} is "
                             f"{shown(value)} ({type_name(value)})")
    return value


def _grid(value, where: str, kind: str) -> tuple:
    """The values of a grid axis whose spec :func:`_grid_length` accepted."""
    if isinstance(value, list):
        return tuple(_grid_value(v, kind, where, i + 1) for i, v in enumerate(value))
    (spaced, (start, stop, count)), = value.items()
    if kind not in ("number", "integer"):
        raise InputDataError(f"{where}.{spaced}: the axis takes {_EXPECTED[kind]}, "
                             "give them as a list")
    with np.errstate(all="ignore"):  # overflow is refused below, by name, without a warning
        values = (np.linspace(start, stop, count) if spaced == "linspace"
                  else np.logspace(start, stop, count))
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise InputDataError(f"{where}.{spaced} = [{start!r}, {stop!r}, {count!r}]: value "
                             f"{bad[0] + 1} is {float(values[bad[0]])!r}, beyond the range of a "
                             "float")
    return tuple(float(v) for v in values)


def _monte_carlo_count(table, where: str) -> tuple[dict, int]:
    if not isinstance(table, dict):
        raise InputDataError(f"{where} must be a table, got {shown(table)} "
                             f"({type_name(table)})")
    check_keys(table, ["count", "seed", "axes"], where)
    return table, _whole(table.get("count", 1), f"{where} count", 1)


def _monte_carlo(table: dict, count: int, where: str, log_study: bool) -> MonteCarlo:
    seed = _whole(table.get("seed", 0), f"{where} seed", 0)
    axes_table = table.get("axes", {})
    if not isinstance(axes_table, dict):
        raise InputDataError(f"{where}.axes must be a table, got {shown(axes_table)} "
                             f"({type_name(axes_table)})")
    axes = {}
    for name, spec in axes_table.items():
        at = f"{where}.axes.{name}"
        try:
            check_axis_name(name, log_study=log_study)
        except ParameterError as exc:
            raise InputDataError(f"{at}: {exc}") from None
        if not isinstance(spec, dict) or "distribution" not in spec:
            raise InputDataError(f"{at} must be a table with a distribution, got "
                                 f"{shown(spec)}")
        kind = spec["distribution"]
        if not isinstance(kind, str) or kind not in DISTRIBUTIONS:
            raise InputDataError(f"{at}: unknown distribution {shown(kind)} (known: "
                                 f"{', '.join(DISTRIBUTIONS)})")
        names = DISTRIBUTIONS[kind]
        check_keys(spec, ["distribution", *names], at)
        missing = [n for n in names if n not in spec]
        if missing:
            raise InputDataError(f"{at}: missing key '{missing[0]}'")
        for n in names:
            _number(spec[n], f"{at}.{n}")
        axis = axis_kind(name)
        if axis in ("string", "boolean") or (axis == "integer" and kind != "integers"):
            raise InputDataError(f"{at}: the axis takes {_EXPECTED[axis]}, a {kind} "
                                 "distribution does not give them"
                                 + (" (use integers)" if axis == "integer" else ""))
        try:
            axes[name] = Distribution(kind, tuple(spec[n] for n in names))
        except ParameterError as exc:
            raise InputDataError(f"{at}: {exc}") from None
    try:
        return MonteCarlo(count=count, seed=seed, axes=axes)
    except ParameterError as exc:
        raise InputDataError(f"{where}: {exc}") from None


def _resolve(ref: str, folder: Path | None) -> str:
    if folder is not None and ref.endswith(".toml") and not Path(ref).is_absolute():
        candidate = folder / ref
        return str(candidate)
    return ref


def _log_path(ref: str, folder: Path | None) -> Path:
    path = Path(ref)
    if folder is not None and not path.is_absolute():
        path = folder / path
    return path


def _log_input(table: dict, document: dict, where: str, folder: Path | None) -> LogInput:
    from imekf.logs.reading import read_log

    if "motor" not in table:
        raise InputDataError(f"{where} [study]: a log study needs 'motor'")
    path = _log_path(table["log"], folder)
    motor = load_motor(_resolve(table["motor"], folder))
    log = read_log(path)
    config = EkfConfig()
    if "ekf" in document:
        config = ekf_config_from_mapping(document["ekf"], f"{where} [ekf]", base=config)
    config = config.at_sample_period(log.sample_period, f"the log {path}")
    try:
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as exc:
        raise InputDataError(f"{path}: cannot read ({exc.strerror or exc})") from None
    return LogInput(log.stator_voltage, log.stator_current, log.measured_speed_rpm, log.time,
                    log.sample_period, motor, config, str(path), digest)


def study_from_mapping(document: dict, where: str, folder: Path | None = None, *,
                       allow_large: bool = False, limit: int | None = None) -> Study:
    """Build (and check the runs of) a Study from a parsed study document.

    Parameters
    ----------
    document : dict
        The parsed study file.
    where : str
        The file (or shipped name), for messages.
    folder : Path, optional
        Where relative paths in the file start from.
    allow_large : bool
        Accept a study above the caps of :mod:`imekf.sweep.size` (``--allow-large``).
    limit : int, optional
        Only the first ``limit`` runs will run (``--limit``): the caps count those. Of a
        study above :data:`~imekf.sweep.size.MAX_STUDY_RUNS`, only they are checked.

    Raises
    ------
    InputDataError, ParameterError
        Naming the file and the key (or the run).
    """
    table = _study_table(document, where)
    if ("scenario" in table) == ("log" in table):
        raise InputDataError(f"{where} [study]: give exactly one of 'scenario' and 'log'")
    if "ekf" in document and "log" not in table:
        raise InputDataError(f"{where}: [ekf] is for log studies (set the scenario's [ekf])")
    log_study = "log" in table
    if not log_study and "motor" in table:
        raise InputDataError(f"{where} [study]: 'motor' is for log studies (the scenario "
                             "names its motor)")
    # the study's size from the lengths its file gives, before any value or run is built
    axes_table = document.get("axes", {})
    if not isinstance(axes_table, dict):
        raise InputDataError(f"{where} [axes] must be a table, got {shown(axes_table)} "
                             f"({type_name(axes_table)})")
    lengths = {}
    for name, value in axes_table.items():
        at = f"{where} [axes] {name}"
        try:
            check_axis_name(name, log_study=log_study)
        except ParameterError as exc:
            raise InputDataError(f"{at}: {exc}") from None
        lengths[name] = _grid_length(value, at)
    mc_where = f"{where} [monte_carlo]"
    mc_table, count = _monte_carlo_count(document.get("monte_carlo", {}), mc_where)
    metrics = table.get("metrics", LOG_METRICS if log_study else DEFAULT_DRIVE_METRICS)
    main_axes = table.get("main_axes", ())
    if len(main_axes) > 2:
        raise InputDataError(f"{where} [study] main_axes must be a list of up to two axes")
    runs = math.prod(lengths.values()) * count
    if "duration" in table and not table["duration"] > 0:
        raise InputDataError(f"{where} [study]: key 'duration' must be positive, got "
                             f"{table['duration']!r}")
    log = None
    scenario = None
    if log_study:
        try:
            log = _log_input(table, document, where, folder)
        except ImekfError as exc:
            raise type(exc)(f"{where} [study] log: {exc}") from None
        base = f"log {log.digest} motor {log.motor!r} ekf {log.ekf!r}"
        steps = len(log.time)
    else:
        try:
            scenario = load_scenario(_resolve(table["scenario"], folder))
        except ImekfError as exc:
            raise type(exc)(f"{where} [study] scenario: {exc}") from None
        if "duration" in table:
            if table["duration"] > scenario.duration:
                raise InputDataError(f"{where} [study]: key 'duration' {table['duration']:g} s "
                                     f"is longer than the base scenario's "
                                     f"{scenario.duration:g} s (it can only be cut)")
            try:
                scenario = scenario.shortened(table["duration"])
            except ImekfError as exc:
                raise type(exc)(f"{where} [study] duration: {exc}") from None
        base = repr(scenario)
        steps = max(1, round(scenario.duration / scenario.drive.sample_period))
    counted = runs if limit is None else min(runs, limit)
    if not allow_large:
        from imekf.scenarios.batch import default_workers
        from imekf.sweep.execute import CHUNK_TARGET_STEPS

        factors = [(f"[axes] {name}", n) for name, n in lengths.items()]
        if count > 1 or not factors:
            factors.append(("[monte_carlo] count", count))
        drawn = mc_table.get("axes", {})
        columns = len(lengths) + (len(drawn) if isinstance(drawn, dict) else 0)
        size = estimate_size(counted, columns, len(metrics), steps, CHUNK_TARGET_STEPS,
                             default_workers())
        check_size(size, factors, where, limited=counted < runs)
    grid = {name: _grid(value, f"{where} [axes] {name}", axis_kind(name))
            for name, value in axes_table.items()}
    monte_carlo = _monte_carlo(mc_table, count, mc_where, log_study)
    try:
        study = Study(
            name=table["name"],
            description=table.get("description", ""),
            grid=grid,
            monte_carlo=monte_carlo,
            metrics=tuple(metrics),
            scenario=scenario,
            log=log,
            main_axes=tuple(main_axes),
            failure_speed_error_rpm=table.get("failure_speed_error_rpm"),
            source_hash=study_hash(document, base),
        )
        # every run's inputs are built once; of a study above the cap (run with --limit)
        # only the runs that will run
        check_runs(study, counted if runs > MAX_STUDY_RUNS else None)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None
    return study


def load_study(name_or_path: str | Path, *, allow_large: bool = False,
               limit: int | None = None) -> Study:
    """A shipped study by name, or a study TOML file by path.

    ``allow_large`` and ``limit``: as :func:`study_from_mapping`.
    """
    document, where, folder = read_named_toml(name_or_path, PACKAGE, FOLDER, "study")
    if folder is None:  # shipped: relative paths are from the shipped folder
        folder = _shipped_folder()
    return study_from_mapping(document, where, folder, allow_large=allow_large, limit=limit)


def _shipped_folder() -> Path:
    from importlib import resources

    return Path(str(resources.files(PACKAGE) / FOLDER))


def study_inputs(name_or_path: str | Path) -> tuple[list[Path], str]:
    """The user's files a study reads (the study file, its base scenario and motor, or
    its log and motor) and the study's name, for the output checks made before the
    study is loaded (read from the file alone: nothing is built).

    Shipped studies, scenarios and motors are not the user's files and are left out.
    A file that is missing or bad is left to :func:`load_study` to report.
    """
    document, where, folder = read_named_toml(name_or_path, PACKAGE, FOLDER, "study")
    table = document.get("study")
    table = table if isinstance(table, dict) else {}
    name = table.get("name", Path(where).stem)
    name = _check_name(name, where) if isinstance(name, str) else Path(where).stem
    files: list[Path] = [Path(name_or_path)] if folder is not None else []
    folder = _shipped_folder() if folder is None else folder
    scenario, log, motor = (table.get(k) for k in ("scenario", "log", "motor"))
    if isinstance(scenario, str):
        try:
            files += scenario_input_files(_resolve(scenario, folder))
        except (ImekfError, AttributeError):  # a bad scenario: load_study names it
            pass
    if isinstance(log, str):
        files.append(_log_path(log, folder))
    if isinstance(motor, str) and Path(_resolve(motor, folder)).is_file():
        files.append(Path(_resolve(motor, folder)))
    shipped = _shipped_folder().resolve()
    return [f for f in files if not f.resolve().is_relative_to(shipped)], name


def study_path(name: str) -> Path:
    """Path of a shipped study file (to copy and edit)."""
    from importlib import resources

    return Path(str(resources.files(PACKAGE) / FOLDER / f"{name}.toml"))
