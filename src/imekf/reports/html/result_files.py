"""The files of a sweep folder, a tune folder and an identification, checked for their pages.

Read with the readers of :mod:`imekf.reports.html.folder_files` (every file: missing, a
folder, not a regular file, empty, unreadable, not UTF-8, not JSON, not Parquet), then
checked here key by key and, for tables, column by column and row by row (rows counted
from 1 in the file's order): each refusal is one :class:`InputDataError` naming the
file as the folder was given, the key or the column and the row.

- a sweep folder (``imekf sweep``): ``study.json`` (:func:`check_study_record`),
  ``results.parquet`` (:func:`check_results`), ``summary.json``
  (:func:`check_sweep_summary`);
- a tune folder (``imekf tune``): ``summary.json`` (:func:`check_tune_summary`),
  ``history.csv`` (:func:`read_history`);
- an identification (``imekf identify``): ``MOTOR-fits.json``
  (:func:`check_fits_document`), ``MOTOR-fits.parquet`` (:func:`read_fit_traces`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from imekf.errors import InputDataError
from imekf.reports.html.folder_files import expect, numbers, read_parquet, what

__all__ = [
    "FIT_TRACE_COLUMNS",
    "HISTORY_COLUMNS",
    "IDENTIFY_KINDS",
    "STATUSES",
    "check_fits_document",
    "check_results",
    "check_study_record",
    "check_sweep_summary",
    "check_tune_summary",
    "read_fit_traces",
    "read_history",
]

STATUSES = ("ok", "failed", "diverged", "error")
"""The statuses of a study's runs (those of :data:`imekf.sweep.runs.STATUSES`, written out
so that reading a folder imports no simulation code; a test holds them equal)."""
HISTORY_COLUMNS = ("generation", "evaluations", "elapsed_s", "best", "median", "best_so_far",
                   "sigma")
"""The columns of a tune folder's ``history.csv`` (objective units; s; decades)."""
IDENTIFY_KINDS = ("dc", "single-axis", "no-load", "running")
"""The kinds of test log of ``imekf identify`` (:data:`imekf.identify.checks.KINDS`)."""
FIT_TRACE_COLUMNS = ("test", "t", "measured_a", "model_a")
"""The columns of ``MOTOR-fits.parquet``: the test's kind, time (s), measured and model
current (A), the rows of each test in time order."""

_NUMBER = (int, float)


def _object(document, label: str, what_it_is: str) -> dict:
    if not isinstance(document, dict):
        raise InputDataError(f"{label}: holds {what(document)}, expected an object ({what_it_is})")
    return document


def _shown(where: str, key: str) -> str:
    """How a message names a key: ``'monte_carlo.count'`` (``where`` a path of keys), or
    ``tests item 2: 'kind'`` (``where`` an item of a list and ": ", then a path)."""
    item, colon, path = where.rpartition(": ")
    return f"{item}{colon}'{path}{key}'"


def _key(document: Mapping, key: str, kinds: tuple, label: str, expected: str,
         where: str = "", optional: bool = False):
    """``document[key]`` of one of ``kinds``; a missing key is refused unless
    ``optional`` (then None)."""
    name = _shown(where, key)
    if key not in document:
        if optional:
            return None
        raise InputDataError(f"{label}: no {name}")
    value = document[key]
    expect(value, kinds, label, name, expected, optional=optional)
    return value


def _count(document: Mapping, key: str, label: str, where: str = "", least: int = 0,
           optional: bool = False) -> int | None:
    value = _key(document, key, (int,), label, "a whole number", where, optional)
    if value is not None and value < least:
        raise InputDataError(f"{label}: {_shown(where, key)} is {value}, expected at least "
                             f"{least}")
    return value


def _texts(value, label: str, key: str, where: str = "") -> list[str]:
    name = _shown(where, key)
    expect(value, (list,), label, name, "a list of text")
    for k, item in enumerate(value, start=1):
        expect(item, (str,), label, f"{name} item {k}", "text")
    return value


def _finite_number(value, label: str, key: str, optional: bool = True,
                   nan: bool = False) -> float | None:
    """A number that is finite (JSON's null, when ``optional``, for none; with ``nan``, NaN
    too); ``key`` is how the message names it (``'wall_s'``, ``validation item 2:
    'mean_nis'``)."""
    expect(value, _NUMBER, label, key, "a number" + (" or null" if optional else ""),
           optional=optional)
    if value is not None and not math.isfinite(value) and not (nan and math.isnan(value)):
        raise InputDataError(f"{label}: {key} is {value}, expected a finite number")
    return value


# ------------------------------------------------------------------------ sweep folders

def check_study_record(document, label: str) -> dict:
    """Check a sweep folder's ``study.json``; return it.

    ``name`` and ``hash`` (text), ``runs`` (at least 1), ``grid`` (axis -> a non-empty
    list of numbers, text or true/false), ``monte_carlo`` (``count``, ``seed``,
    ``axes``: axis -> ``distribution`` and ``parameters``), ``metrics`` (a non-empty
    list of names, none twice), ``main_axes`` (axes of the study) are required;
    ``description``, ``imekf_version``, ``units`` (axis -> text) and
    ``failure_tolerance_rpm`` are checked when present. ``runs`` must be the grid's
    size times the Monte Carlo count.
    """
    study = _object(document, label, "a study record, as imekf sweep writes it")
    _key(study, "name", (str,), label, "the study's name")
    _key(study, "hash", (str,), label, "the study's hash (text)")
    _key(study, "description", (str,), label, "text", optional=True)
    _key(study, "imekf_version", (str,), label, "text", optional=True)
    runs = _count(study, "runs", label, least=1)
    grid = _key(study, "grid", (dict,), label, "an object of axes and their values")
    for axis, values in grid.items():
        expect(values, (list,), label, f"'grid.{axis}'", "a list of the axis's values")
        if not values:
            raise InputDataError(f"{label}: 'grid.{axis}' is an empty list (an axis has values)")
        for k, value in enumerate(values, start=1):
            expect(value, (int, float, str, bool), label, f"'grid.{axis}' item {k}",
                   "a number, text or true/false")
            if isinstance(value, float) and not math.isfinite(value):
                raise InputDataError(f"{label}: 'grid.{axis}' item {k} is {value}, expected "
                                     "a finite number")
    monte_carlo = _key(study, "monte_carlo", (dict,), label, "an object (count, seed, axes)")
    count = _count(monte_carlo, "count", label, "monte_carlo.", least=1)
    _key(monte_carlo, "seed", (int,), label, "a whole number or null", "monte_carlo.",
         optional=True)
    draws = _key(monte_carlo, "axes", (dict,), label, "an object of axes", "monte_carlo.")
    for axis, entry in draws.items():
        where = f"monte_carlo.axes.{axis}."
        expect(entry, (dict,), label, f"'monte_carlo.axes.{axis}'", "an object")
        _key(entry, "distribution", (str,), label, "the distribution's name", where)
        parameters = _key(entry, "parameters", (list,), label, "a list of numbers", where)
        for k, value in enumerate(parameters, start=1):
            _finite_number(value, label, f"'{where}parameters' item {k}", optional=False)
        if axis in grid:
            raise InputDataError(f"{label}: axis '{axis}' is both in 'grid' and in "
                                 "'monte_carlo.axes'")
    axes = [*grid, *draws]
    metrics = _texts(_key(study, "metrics", (list,), label, "a list of metric names"), label,
                     "metrics")
    if not metrics:
        raise InputDataError(f"{label}: 'metrics' is an empty list (a study keeps metrics)")
    for k, metric in enumerate(metrics, start=1):
        if metric in metrics[:k - 1]:
            raise InputDataError(f"{label}: 'metrics' item {k}: {metric!r} is named twice")
        if metric in axes or metric in ("run", "draw", "status", "message"):
            raise InputDataError(f"{label}: 'metrics' item {k}: {metric!r} is the name of "
                                 "another column of the results")
    main_axes = _texts(_key(study, "main_axes", (list,), label, "a list of axis names"),
                       label, "main_axes")
    for k, axis in enumerate(main_axes, start=1):
        if axis not in axes:
            raise InputDataError(f"{label}: 'main_axes' item {k}: {axis!r} is not an axis of "
                                 "the study (grid or monte_carlo.axes)")
        if axis in main_axes[:k - 1]:
            raise InputDataError(f"{label}: 'main_axes' item {k}: {axis!r} is named twice")
    units = _key(study, "units", (dict,), label, "an object of axis units", optional=True)
    for axis, unit in (units or {}).items():
        expect(unit, (str,), label, f"'units.{axis}'", "text")
    _finite_number(study.get("failure_tolerance_rpm"), label, "'failure_tolerance_rpm'")
    size = math.prod(len(v) for v in grid.values()) * count
    if size != runs:
        raise InputDataError(f"{label}: 'runs' is {runs}, but the grid's "
                             f"{' x '.join(str(len(v)) for v in grid.values()) or '1'} points "
                             f"times monte_carlo.count {count} make {size}")
    return study


def check_sweep_summary(document, label: str, study: Mapping) -> dict:
    """Check a sweep folder's ``summary.json`` (of the study ``study``); return it.

    ``hash`` (the study's), ``runs_total`` (the study's runs), ``runs_finished``,
    ``status_counts`` (status -> runs), ``session`` (``runs``, ``wall_s``,
    ``compute_s``, ``workers``, ``where``, ``chunk_runs``, ``runs_per_s``,
    ``overhead_share``: numbers, NaN where a call ran nothing) and ``metrics``
    (metric -> ``runs`` and, with runs, ``median``, ``p05``, ``p95``).
    """
    summary = _object(document, label, "a study's summary, as imekf sweep writes it")
    digest = _key(summary, "hash", (str,), label, "the study's hash (text)")
    if digest != study["hash"]:
        raise InputDataError(f"{label}: 'hash' {digest!r} is not the study's ({study['hash']!r} "
                             "in study.json): the files are of two studies")
    total = _count(summary, "runs_total", label)
    if total != study["runs"]:
        raise InputDataError(f"{label}: 'runs_total' is {total}, study.json says "
                             f"{study['runs']} runs")
    _count(summary, "runs_finished", label)
    counts = _key(summary, "status_counts", (dict,), label, "an object of runs per status")
    for status in counts:
        _count(counts, status, label, "status_counts.")
        if status not in STATUSES:
            raise InputDataError(f"{label}: 'status_counts.{status}': not a status of a run "
                                 f"({', '.join(STATUSES)})")
    session = _key(summary, "session", (dict,), label, "an object (the call's timing)")
    for key in ("runs", "workers", "chunk_runs"):
        _count(session, key, label, "session.")
    _key(session, "where", (str,), label, "text", "session.")
    for key in ("wall_s", "compute_s", "runs_per_s", "overhead_share"):
        _finite_number(session.get(key), label, f"'session.{key}'", nan=True)
    metrics = _key(summary, "metrics", (dict,), label, "an object of metric summaries")
    for metric, entry in metrics.items():
        where = f"metrics.{metric}."
        expect(entry, (dict,), label, f"'metrics.{metric}'", "an object")
        runs = _count(entry, "runs", label, where)
        for key in ("median", "p05", "p95"):
            value = _finite_number(entry.get(key), label, f"'{where}{key}'")
            if runs and value is None:
                raise InputDataError(f"{label}: no '{where}{key}' (the metric has {runs} runs)")
    return summary


def _arrow_kind(field) -> str:
    """``int``, ``float``, ``text``, ``bool`` or another type's name of a column."""
    import pyarrow as pa

    kind = field.type
    if pa.types.is_integer(kind):
        return "int"
    if pa.types.is_floating(kind):
        return "float"
    if pa.types.is_string(kind) or pa.types.is_large_string(kind):
        return "text"
    if pa.types.is_boolean(kind):
        return "bool"
    if pa.types.is_null(kind):
        return "null"
    return str(kind)


def _first_null(column) -> int | None:
    """Row (from 1) of a column's first null, or None."""
    if column.null_count == 0:
        return None
    mask = column.is_null().to_numpy(zero_copy_only=False)
    return int(np.argmax(mask)) + 1


def check_results(table, label: str, study: Mapping):
    """Check a sweep folder's ``results.parquet`` against its ``study.json``; return the
    table sorted by run.

    Columns: ``run`` (whole numbers, each once, 0 to runs - 1), ``status`` (one of
    :data:`STATUSES`), ``message`` (text), one per axis of the study (numbers, text or
    true/false, no null) and one per metric (numbers: NaN or null for a run without a
    value, never infinite); ``draw`` (whole numbers) when present; at least one row; the
    study's hash in the table's metadata when it carries one.
    """
    import pyarrow as pa
    import pyarrow.compute as pc

    meta = table.schema.metadata or {}
    digest = meta.get(b"imekf.study_hash")
    if digest is not None and digest.decode(errors="replace") != study["hash"]:
        raise InputDataError(f"{label}: rows of the study of hash "
                             f"{digest.decode(errors='replace')!r}, study.json is of "
                             f"{study['hash']!r}: the files are of two studies")
    axes = [*study["grid"], *study["monte_carlo"]["axes"]]
    needed = ["run", "status", "message", *axes, *study["metrics"]]
    names = table.column_names
    for name in names:
        if names.count(name) > 1:
            raise InputDataError(f"{label}: column {name!r} appears twice")
    lacking = [n for n in needed if n not in names]
    if lacking:
        raise InputDataError(f"{label}: no column {', '.join(repr(n) for n in lacking)} (the "
                             "study's columns: run, status, message, its axes and metrics)")
    if table.num_rows == 0:
        raise InputDataError(f"{label}: no rows (no run of the study)")
    fields = {f.name: f for f in table.schema}

    def column_kind(name: str, allowed: tuple[str, ...], expected: str) -> str:
        kind = _arrow_kind(fields[name])
        if kind not in allowed:
            shown = {"int": "whole numbers", "float": "numbers", "text": "text",
                     "bool": "true/false values", "null": "only nulls"}.get(kind, kind)
            raise InputDataError(f"{label}: column {name!r} holds {shown}, expected {expected}")
        return kind

    for name, allowed, expected in (("run", ("int",), "whole numbers"),
                                    ("status", ("text",), "text"),
                                    ("message", ("text", "null"), "text"),
                                    ("draw", ("int",), "whole numbers")):
        if name in names:
            column_kind(name, allowed, expected)
    for name in ("run", "status", *axes, *(["draw"] if "draw" in names else [])):
        row = _first_null(table.column(name))
        if row is not None:
            raise InputDataError(f"{label}: column {name!r}, row {row}: null (no value)")
    for axis in axes:
        column_kind(axis, ("int", "float", "text", "bool"), "the axis's values")
        if _arrow_kind(fields[axis]) == "float":
            values = table.column(axis).to_numpy()
            bad = ~np.isfinite(values)
            if bad.any():
                row = int(np.argmax(bad)) + 1
                raise InputDataError(f"{label}: column {axis!r}, row {row}: value is "
                                     f"{values[row - 1]}, expected a finite number")
    for metric in study["metrics"]:
        if column_kind(metric, ("int", "float", "null"), "numbers (NaN for no value)") \
                == "float":
            values = table.column(metric).to_numpy(zero_copy_only=False)
            bad = np.isinf(np.asarray(values, dtype=np.float64))
            if bad.any():
                row = int(np.argmax(bad)) + 1
                raise InputDataError(f"{label}: column {metric!r}, row {row}: value is "
                                     f"{'+inf' if values[row - 1] > 0 else '-inf'} (a run's "
                                     "metric is a finite number, or NaN for no value)")
    statuses = table.column("status").to_pylist()
    for row, status in enumerate(statuses, start=1):
        if status not in STATUSES:
            shown = status if len(status) <= 40 else status[:40] + "..."
            raise InputDataError(f"{label}: column 'status', row {row}: {shown!r} is not a "
                                 f"status of a run ({', '.join(STATUSES)})")
    runs = table.column("run").to_numpy()
    outside = (runs < 0) | (runs >= study["runs"])
    if outside.any():
        row = int(np.argmax(outside)) + 1
        raise InputDataError(f"{label}: column 'run', row {row}: run {runs[row - 1]} is not a "
                             f"run of the study (0 to {study['runs'] - 1})")
    order = np.argsort(runs, kind="stable")
    repeated = np.nonzero(np.diff(runs[order]) == 0)[0]
    if repeated.size:
        first, second = sorted((int(order[repeated[0]]), int(order[repeated[0] + 1])))
        raise InputDataError(f"{label}: column 'run', row {second + 1}: run {runs[second]} "
                             f"again (row {first + 1})")
    if "message" in names and _arrow_kind(fields["message"]) == "null":
        table = table.set_column(names.index("message"), "message",
                                 pa.array([""] * table.num_rows))
    return table.take(pc.sort_indices(table, [("run", "ascending")]))


# ------------------------------------------------------------------------- tune folders

VALIDATION_NUMBERS = ("from_s", "to_s", "objective", "speed_rms_rpm", "speed_max_rpm",
                      "speed_mean_rpm", "mean_nis", "nis_above_95_share",
                      "log_likelihood_per_sample", "flux_angle_rms_deg")
"""The numbers of a validation row (null: not measured, e.g. a log has no flux angle)."""


def check_tune_summary(document, label: str) -> dict:
    """Check a tune folder's ``summary.json``; return it.

    Required: ``objective`` (text), ``objective_default`` and ``objective_tuned``
    (numbers or null), ``population``, ``budget``, ``evaluations``, ``generations``,
    ``seed`` (whole numbers), ``stop_reason`` (text), ``stopped_early`` and
    ``improved`` (true/false), ``nis_scale`` and ``sample_period_s`` (numbers),
    ``tuned`` (coordinate -> ``value``, ``unit`` and, when recorded, ``base``), and
    ``validation`` (rows: ``setting``, ``part``, ``status`` text, ``scenario`` text
    when present, the numbers of :data:`VALIDATION_NUMBERS` or null); what was tuned on:
    ``log`` (with ``motor``, ``rows``, ``tune_fraction``) or ``scenarios`` (with
    ``held_out``).
    """
    summary = _object(document, label, "a tuning's summary, as imekf tune writes it")
    _key(summary, "objective", (str,), label, "the objective's name")
    weights = _key(summary, "objective_weights", (list,), label, "two numbers", optional=True)
    for k, value in enumerate(weights or [], start=1):
        _finite_number(value, label, f"'objective_weights' item {k}", optional=False)
    for key in ("objective_default", "objective_tuned", "time_limit_s", "search_wall_s"):
        _finite_number(summary.get(key), label, f"'{key}'")
    for key in ("population", "budget", "evaluations", "generations", "seed"):
        _count(summary, key, label)
    _key(summary, "stop_reason", (str,), label, "text")
    for key in ("stopped_early", "improved"):
        _key(summary, key, (bool,), label, "true/false")
    for key in ("nis_scale", "sample_period_s"):
        value = _finite_number(_key(summary, key, _NUMBER, label, "a number"), label,
                               f"'{key}'", optional=False)
        if value <= 0:
            raise InputDataError(f"{label}: '{key}' is {value}, expected a positive number")
    _key(summary, "optimizer", (str,), label, "text", optional=True)
    if "log" in summary:
        _key(summary, "log", (str,), label, "the log's name")
        _key(summary, "motor", (str,), label, "the motor's name")
        _count(summary, "rows", label, least=1, optional=True)
        _finite_number(summary.get("tune_fraction"), label, "'tune_fraction'")
    elif "scenarios" in summary:
        _texts(summary["scenarios"], label, "scenarios")
        _texts(summary.get("held_out", []), label, "held_out")
        _key(summary, "scheduler", (str,), label, "text or null", optional=True)
    else:
        raise InputDataError(f"{label}: neither 'log' nor 'scenarios' (what was tuned on)")
    tuned = _key(summary, "tuned", (dict,), label, "an object of the tuned settings")
    if not tuned:
        raise InputDataError(f"{label}: 'tuned' is empty (no tuned setting)")
    for name, entry in tuned.items():
        where = f"tuned.{name}."
        expect(entry, (dict,), label, f"'tuned.{name}'", "an object with 'value' and 'unit'")
        _finite_number(_key(entry, "value", _NUMBER, label, "a number", where), label,
                       f"'{where}value'", optional=False)
        _key(entry, "unit", (str,), label, "text", where)
        _finite_number(entry.get("base"), label, f"'{where}base'")
    decades = _key(summary, "box_decades", (dict,), label, "an object", optional=True)
    for key in ("noise", "p0"):
        _finite_number((decades or {}).get(key), label, f"'box_decades.{key}'")
    rows = _key(summary, "validation", (list,), label, "a list of validation rows")
    for number, row in enumerate(rows, start=1):
        where = f"validation item {number}"
        if not isinstance(row, dict):
            raise InputDataError(f"{label}: {where} is {what(row)}, expected an object")
        for key in ("setting", "part", "status"):
            if key not in row:
                raise InputDataError(f"{label}: {where} has no '{key}'")
            expect(row[key], (str,), label, f"{where}: '{key}'", "text")
        expect(row.get("scenario"), (str,), label, f"{where}: 'scenario'", "text",
               optional=True)
        for key in VALIDATION_NUMBERS:
            value = row.get(key)
            expect(value, _NUMBER, label, f"{where}: '{key}'", "a number or null",
                   optional=True)
            if value is not None and not math.isfinite(value):
                raise InputDataError(f"{label}: {where}: '{key}' is {value}, expected a "
                                     "finite number or null")
    return summary


def _table_columns(path, required: Sequence[str]) -> dict[str, np.ndarray]:
    """The columns of a CSV or Parquet table, the ``required`` ones present."""
    from imekf.io.tables import read_table
    from imekf.reports.html.folder_files import _regular_file

    label = os.fspath(path)
    _regular_file(path, label)
    table = read_table(path)
    for name in required:
        if name not in table:
            raise InputDataError(f"{label}: no column {name!r}")
    return table


def read_history(path) -> dict[str, np.ndarray]:
    """A tune folder's ``history.csv``: every column of :data:`HISTORY_COLUMNS` as finite
    float64 numbers, ``generation`` counting up from 1 and ``evaluations`` increasing
    (no rows: a search stopped before its first generation).

    Raises
    ------
    InputDataError
        Naming the file, the column and the row.
    """
    label = os.fspath(path)
    table = _table_columns(path, HISTORY_COLUMNS)
    columns = {}
    for name in HISTORY_COLUMNS:
        values = numbers(table[name], name, label)
        bad = ~np.isfinite(values)
        if bad.any():
            row = int(np.argmax(bad)) + 1
            raise InputDataError(f"{label}: column {name!r}, row {row}: value is "
                                 f"{values[row - 1]}, expected a finite number")
        columns[name] = values
    expected = np.arange(1, len(columns["generation"]) + 1)
    off = columns["generation"] != expected
    if off.any():
        row = int(np.argmax(off)) + 1
        raise InputDataError(f"{label}: column 'generation', row {row}: "
                             f"{columns['generation'][row - 1]:g}, expected {row} (generations "
                             "count up from 1)")
    evaluations = columns["evaluations"]
    earlier = np.concatenate([[0.0], evaluations[:-1]])
    stuck = evaluations <= earlier
    if stuck.any():
        row = int(np.argmax(stuck)) + 1
        raise InputDataError(f"{label}: column 'evaluations', row {row}: "
                             f"{evaluations[row - 1]:g}, expected more than "
                             f"{earlier[row - 1]:g} (each generation scores candidates)")
    return columns


# ------------------------------------------------------------------------ identification

def _estimate(entry, label: str, key: str, item: str = "") -> None:
    """An identified quantity: ``value`` (finite), ``half_width`` (at least 0, or null:
    not determined), ``unit`` (text), ``well_determined`` (true/false); ``item``: the list
    item it is in (``tests item 1: ``)."""
    expect(entry, (dict,), label, f"{item}'{key}'",
           "an object with 'value', 'half_width', 'unit'")
    _finite_number(_key(entry, "value", _NUMBER, label, "a number", f"{item}{key}."), label,
                   f"{item}'{key}.value'", optional=False)
    width = _finite_number(_key(entry, "half_width", _NUMBER, label, "a number or null",
                                f"{item}{key}.", optional=True), label,
                           f"{item}'{key}.half_width'")
    if width is not None and width < 0:
        raise InputDataError(f"{label}: {item}'{key}.half_width' is {width}, expected at "
                             "least 0")
    _key(entry, "unit", (str,), label, "text", f"{item}{key}.")
    _key(entry, "well_determined", (bool,), label, "true/false", f"{item}{key}.")


def check_fits_document(document, label: str) -> dict:
    """Check an identification's ``MOTOR-fits.json``; return it.

    ``motor_file``, ``name``, ``split`` (text), ``confidence`` (between 0 and 1),
    ``tests`` (a non-empty list, one per test log, no kind twice: ``kind`` of
    :data:`IDENTIFY_KINDS`, ``source``, ``residual_rms_a`` (a number at least 0),
    ``samples`` (whole), ``parameters`` (name -> identified quantity: ``value``,
    ``half_width`` or null, ``unit``, ``well_determined``), ``notes``), ``identified``
    (the same, each with ``origin``: the kind of a test), ``notes`` and
    ``poorly_determined`` (lists of text); ``split_description`` when present.
    """
    fits = _object(document, label, "an identification, as imekf identify writes it")
    for key in ("motor_file", "name", "split"):
        _key(fits, key, (str,), label, "text")
    _key(fits, "split_description", (str,), label, "text", optional=True)
    confidence = _finite_number(_key(fits, "confidence", _NUMBER, label, "a number"), label,
                                "'confidence'", optional=False)
    if not 0 < confidence < 1:
        raise InputDataError(f"{label}: 'confidence' is {confidence}, expected a level "
                             "between 0 and 1")
    tests = _key(fits, "tests", (list,), label, "a list of the tests")
    if not tests:
        raise InputDataError(f"{label}: 'tests' is an empty list (no test fitted)")
    kinds: list[str] = []
    for number, test in enumerate(tests, start=1):
        where = f"tests item {number}"
        if not isinstance(test, dict):
            raise InputDataError(f"{label}: {where} is {what(test)}, expected an object")
        kind = _key(test, "kind", (str,), label, "the kind of the test", f"{where}: ")
        if kind not in IDENTIFY_KINDS:
            raise InputDataError(f"{label}: {where}: 'kind' {kind!r} is not a kind of test "
                                 f"({', '.join(IDENTIFY_KINDS)})")
        if kind in kinds:
            raise InputDataError(f"{label}: {where}: a second {kind} test (item "
                                 f"{kinds.index(kind) + 1})")
        kinds.append(kind)
        _key(test, "source", (str,), label, "the log's name", f"{where}: ")
        rms = _finite_number(_key(test, "residual_rms_a", _NUMBER, label, "a number",
                                  f"{where}: "), label, f"{where}: 'residual_rms_a'",
                             optional=False)
        if rms < 0:
            raise InputDataError(f"{label}: {where}: 'residual_rms_a' is {rms}, expected at "
                                 "least 0")
        _count(test, "samples", label, f"{where}: ", optional=True)
        parameters = _key(test, "parameters", (dict,), label, "an object of quantities",
                          f"{where}: ")
        for key, entry in parameters.items():
            _estimate(entry, label, f"parameters.{key}", f"{where}: ")
        _texts(test.get("notes", []), label, "notes", f"{where}: ")
    identified = _key(fits, "identified", (dict,), label, "an object of quantities")
    if not identified:
        raise InputDataError(f"{label}: 'identified' is empty (no parameter identified)")
    for key, entry in identified.items():
        _estimate(entry, label, f"identified.{key}")
        origin = _key(entry, "origin", (str,), label, "the kind of a test", f"identified.{key}.")
        if origin not in kinds:
            raise InputDataError(f"{label}: 'identified.{key}.origin' {origin!r} is not one of "
                                 f"the tests ({', '.join(kinds)})")
    _texts(fits.get("notes", []), label, "notes")
    for k, name in enumerate(_texts(fits.get("poorly_determined", []), label,
                                    "poorly_determined"), start=1):
        if name not in identified:
            raise InputDataError(f"{label}: 'poorly_determined' item {k}: {name!r} is not an "
                                 "identified parameter")
    return fits


def read_fit_traces(path, kinds: Iterable[str]) -> dict[str, dict[str, np.ndarray]]:
    """An identification's ``MOTOR-fits.parquet``: per test kind, its ``t``,
    ``measured_a`` and ``model_a`` (float64).

    Every column of :data:`FIT_TRACE_COLUMNS`; ``test`` one of ``kinds`` (the tests of
    the fits' document); the numbers finite (no null); the rows of a test one block with
    its time increasing.

    Raises
    ------
    InputDataError
        Naming the file, the column and the row.
    """
    label = os.fspath(path)
    kinds = list(kinds)
    table = read_parquet(path)
    for name in FIT_TRACE_COLUMNS:
        if name not in table.column_names:
            raise InputDataError(f"{label}: no column {name!r}")
    if table.num_rows == 0:
        raise InputDataError(f"{label}: no rows")
    for name in FIT_TRACE_COLUMNS:
        row = _first_null(table.column(name))
        if row is not None:
            raise InputDataError(f"{label}: column {name!r}, row {row}: null (no value)")
    if _arrow_kind(table.schema.field("test")) != "text":
        raise InputDataError(f"{label}: column 'test' holds {table.schema.field('test').type}, "
                             "expected the kind of each row's test (text)")
    tests = table.column("test").to_pylist()
    columns = {}
    for name in FIT_TRACE_COLUMNS[1:]:
        values = table.column(name).to_numpy(zero_copy_only=False)
        values = numbers(values, name, label)
        bad = ~np.isfinite(values)
        if bad.any():
            row = int(np.argmax(bad)) + 1
            raise InputDataError(f"{label}: column {name!r}, row {row}: value is "
                                 f"{values[row - 1]}, expected a finite number")
        columns[name] = values
    out: dict[str, dict[str, np.ndarray]] = {}
    start = 0
    for row in range(1, len(tests) + 1):
        if row < len(tests) and tests[row] == tests[start]:
            continue
        kind = tests[start]
        if kind not in kinds:
            raise InputDataError(f"{label}: column 'test', row {start + 1}: {kind!r} is not one "
                                 f"of the tests of the fits ({', '.join(kinds)})")
        if kind in out:
            raise InputDataError(f"{label}: column 'test', row {start + 1}: rows of the {kind} "
                                 "test again after another test's (each test's rows are one "
                                 "block)")
        t = columns["t"][start:row]
        back = np.nonzero(np.diff(t) <= 0)[0]
        if back.size:
            k = start + int(back[0]) + 1
            raise InputDataError(f"{label}: column 't', row {k + 1}: {columns['t'][k]:.9g} s does "
                                 f"not follow {columns['t'][k - 1]:.9g} s of row {k} (the time "
                                 "of a test increases)")
        out[kind] = {name: columns[name][start:row] for name in FIT_TRACE_COLUMNS[1:]}
        start = row
    return out
