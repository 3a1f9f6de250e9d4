"""The files of a command's folder, read for its page with every value checked.

``imekf report`` builds a page from files that may come from elsewhere, from an
older version, or be damaged. This module reads every kind of file (JSON, text,
traces tables, Parquet tables) and checks the documents of run and compare folders;
:mod:`imekf.reports.html.result_files` checks those of sweep and tune folders and of
an identification, with the same readers. Each reader here names the file (as the folder was
given, e.g. ``run/traces.csv``), the key or column and, for tables, the row
(counted from 1 after the header) of the first thing wrong: a file that is
missing, a folder, not a regular file, empty, unreadable, not UTF-8, not JSON or
not of the expected shape; a column missing or not numbers; a value that is NaN,
infinite or beyond what a page draws; a time column that does not increase
evenly; a table without rows.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from imekf.errors import InputDataError

__all__ = [
    "MAX_JSON_BYTES",
    "MAX_JSON_DEPTH",
    "MAX_TABLE_BYTES",
    "MAX_TEXT_BYTES",
    "MAX_TRACE_MAGNITUDE",
    "check_compare_rows",
    "check_compare_settings",
    "check_run_document",
    "check_same_time",
    "expect",
    "numbers",
    "read_json",
    "read_parquet",
    "read_text",
    "read_traces",
    "what",
]

MAX_JSON_BYTES = 256 * 2**20
"""Largest JSON file read (256 MiB; the comparison of every shipped scenario with every
estimator is some 100 kB)."""
MAX_JSON_DEPTH = 64
"""Deepest nesting of lists and objects in a JSON file (a run's settings nest 4 deep)."""
MAX_TRACE_MAGNITUDE = 1e38
"""Largest magnitude of a trace value: the page draws single-precision floats (up to
3.4e38), and a difference of two traces stays within that."""
MAX_TEXT_BYTES = 2**20
"""Largest text file shown on a page (1 MiB, as the TOML readers' cap: a study file, an
EKF or motor file is a few kB)."""
MAX_TABLE_BYTES = 2**30
"""Largest Parquet table a page is built from (1 GiB; a study of 100,000 runs keeps some
10 MB)."""
UNEVEN_STEP = 0.01
"""A time step further than this share from the mean step is uneven (the page draws
rows evenly spaced)."""

_NUMBER = re.compile(r"^\s*[+-]?((\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|nan|inf|infinity)\s*$",
                     re.IGNORECASE)


def _what(value) -> str:
    """How a JSON value is named in a message."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"true/false ({json.dumps(value)})"
    if isinstance(value, (int, float)):
        return f"a number ({value!r})"
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:40] + "..."
        return f"text ({shown!r})"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


def _regular_file(path: Path, label: str, size_limit: int | None = None) -> int:
    """Size of ``path``, which must be a readable regular file (links followed)."""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        if os.path.lexists(path):
            raise InputDataError(f"{label}: a link to a missing file "
                                 f"({os.readlink(path)})") from None
        raise InputDataError(f"{label}: file not found") from None
    except OSError as exc:
        raise InputDataError(f"{label}: cannot read: {exc.strerror or exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputDataError(f"{label}: is a folder, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise InputDataError(f"{label}: not a regular file (a device, pipe or socket)")
    if info.st_size == 0:
        raise InputDataError(f"{label}: file is empty")
    if size_limit is not None and info.st_size > size_limit:
        raise InputDataError(f"{label}: {info.st_size} bytes, more than the "
                             f"{size_limit // 2**20} MiB a page is built from")
    return info.st_size


def read_json(path: str | os.PathLike[str]):
    """The document of a JSON file (UTF-8, an optional byte-order mark).

    Raises
    ------
    InputDataError
        Missing, a folder or not a regular file, empty, larger than
        :data:`MAX_JSON_BYTES`, unreadable, not UTF-8 (the byte and line), not
        JSON (the line and column) or nested too deeply.
    """
    label = os.fspath(path)
    text = read_text(path, MAX_JSON_BYTES)
    try:
        document = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputDataError(f"{label}: not JSON: {exc.msg} (line {exc.lineno}, column "
                             f"{exc.colno})") from None
    except RecursionError:
        document = None
        depth = MAX_JSON_DEPTH + 1
    else:
        depth = _depth(document)
    if depth > MAX_JSON_DEPTH:
        raise InputDataError(f"{label}: not JSON a page can use: lists or objects nested more "
                             f"than {MAX_JSON_DEPTH} deep")
    return document


def read_text(path: str | os.PathLike[str], limit: int = MAX_TEXT_BYTES) -> str:
    """The text of a file shown on a page (UTF-8, an optional byte-order mark).

    Raises
    ------
    InputDataError
        Missing, a folder or not a regular file, empty, larger than ``limit`` bytes,
        unreadable, or not UTF-8 (the byte and line).
    """
    label = os.fspath(path)
    _regular_file(Path(path), label, limit)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise InputDataError(f"{label}: cannot read: {exc.strerror or exc}") from None
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise InputDataError(f"{label}: not UTF-8 text (byte 0x{data[exc.start]:02x} on line "
                             f"{line})") from None


def read_parquet(path: str | os.PathLike[str]):
    """A Parquet file as a ``pyarrow.Table`` (its columns are checked by the caller).

    Raises
    ------
    InputDataError
        Missing, a folder or not a regular file, empty, larger than
        :data:`MAX_TABLE_BYTES`, unreadable, or not a Parquet table (pyarrow's reason,
        its first sentence).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    label = os.fspath(path)
    _regular_file(Path(path), label, MAX_TABLE_BYTES)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise InputDataError(f"{label}: cannot read: {exc.strerror or exc}") from None
    try:
        return pq.read_table(pa.BufferReader(data))
    except (pa.ArrowException, OSError, ValueError) as exc:
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise InputDataError(f"{label}: not a Parquet table ({text.split('. ')[0][:160]})"
                             ) from None


def _depth(document) -> int:
    """How deep lists and objects nest in a JSON document (without recursion)."""
    deepest = 0
    todo = [(document, 1)]
    while todo:
        node, depth = todo.pop()
        if isinstance(node, (list, dict)):
            deepest = max(deepest, depth)
            if depth <= MAX_JSON_DEPTH:
                todo.extend((child, depth + 1) for child in
                            (node.values() if isinstance(node, dict) else node))
    return deepest


def _expect(value, kinds: tuple, label: str, key: str, expected: str,
            optional: bool = False) -> None:
    if optional and value is None:
        return
    if isinstance(value, bool) and bool not in kinds:
        ok = False
    else:
        ok = isinstance(value, kinds)
    if not ok:
        raise InputDataError(f"{label}: {key} is {_what(value)}, expected {expected}")


_NUMBER_TYPES = (int, float)


what = _what
"""How a JSON value is named in a message (``text ('x')``, ``a list``, ``null``)."""
expect = _expect
"""``expect(value, kinds, label, key, expected, optional=False)``: refuse a value of
another type, naming the file (``label``) and the key."""


def check_run_document(document, label: str) -> dict:
    """Check the keys of a run's ``metrics.json`` the page reads; return the document.

    ``metrics`` (an object of numbers or null) is required; ``limits``,
    ``assessment``, ``settings`` (with ``drive``), ``diverged``, ``failed_reference``,
    ``divergence_message``, ``fault``, ``failure_message``, ``estimator``,
    ``extra_states`` and ``assumptions`` are checked when present.
    """
    if not isinstance(document, dict):
        raise InputDataError(f"{label}: holds {_what(document)}, expected an object with "
                             "'metrics' (a run's metrics file)")
    if "metrics" not in document:
        raise InputDataError(f"{label}: no 'metrics' (not a run's metrics file)")
    metrics = document["metrics"]
    _expect(metrics, (dict,), label, "'metrics'", "an object of metric values")
    for key, value in metrics.items():
        _expect(value, _NUMBER_TYPES, label, f"metrics.{key}", "a number or null",
                optional=True)
    limits = document.get("limits")
    _expect(limits, (dict,), label, "'limits'", "an object of limits", optional=True)
    for key, limit in (limits or {}).items():
        if not limit:
            continue
        _expect(limit, (dict,), label, f"limits.{key}", "an object with 'text' and 'met'")
        for field, kinds, expected in (("text", (str,), "text"), ("met", (bool,), "true/false")):
            if field not in limit:
                raise InputDataError(f"{label}: limits.{key} has no '{field}'")
            _expect(limit[field], kinds, label, f"limits.{key}.{field}", expected)
    assessment = document.get("assessment")
    if assessment:
        _expect(assessment, (dict,), label, "'assessment'", "an object with 'verdict'")
        for field in ("verdict", "rule"):
            _expect(assessment.get(field, ""), (str,), label, f"assessment.{field}", "text")
    settings = document.get("settings", {})
    _expect(settings, (dict,), label, "'settings'", "an object of settings")
    _expect(settings.get("drive", {}), (dict,), label, "settings.drive",
            "an object of drive settings")
    _expect(settings.get("description"), (str,), label, "settings.description", "text",
            optional=True)
    for key in ("diverged", "failed_reference"):
        _expect(document.get(key, False), (bool,), label, f"'{key}'", "true/false")
    for key in ("divergence_message", "fault", "failure_message"):
        _expect(document.get(key), (str,), label, f"'{key}'", "text or null", optional=True)
    estimator = document.get("estimator")
    _expect(estimator, (dict,), label, "'estimator'", "an object", optional=True)
    for field in ("name", "description", "mode"):
        _expect((estimator or {}).get(field), (str,), label, f"estimator.{field}", "text",
                optional=True)
    _expect((estimator or {}).get("reads_measured_speed", False), (bool,), label,
            "estimator.reads_measured_speed", "true/false")
    extra_states = document.get("extra_states")
    _expect(extra_states, (dict,), label, "'extra_states'", "an object of extra states",
            optional=True)
    for key, entry in (extra_states or {}).items():
        where = f"extra_states.{key}"
        _expect(entry, (dict,), label, where, "an object")
        for field in ("symbol", "unit", "column", "error_unit"):
            _expect(entry.get(field), (str,), label, f"{where}.{field}", "text",
                    optional=True)
        for field in ("final", "truth", "error"):
            _expect(entry.get(field), _NUMBER_TYPES, label, f"{where}.{field}",
                    "a number or null", optional=True)
        window = entry.get("window_s")
        _expect(window, (list,), label, f"{where}.window_s", "a list of two times",
                optional=True)
        if window is not None and (len(window) != 2 or not all(
                isinstance(v, _NUMBER_TYPES) and not isinstance(v, bool) for v in window)):
            raise InputDataError(f"{label}: {where}.window_s is not two times in s")
    assumptions = document.get("assumptions")
    _expect(assumptions, (list,), label, "'assumptions'", "a list of text", optional=True)
    for k, item in enumerate(assumptions or [], start=1):
        _expect(item, (str,), label, f"assumptions item {k}", "text")
    return document


def _inside(name: str) -> bool:
    """Whether ``name`` makes a path inside a folder: not empty or blank, no control
    character, not absolute, no ``..`` (``traces/NAME/...``)."""
    parts = name.replace("\\", "/").split("/")
    return bool(name.strip()) and name.isprintable() and not name.startswith("/") \
        and ".." not in parts and all(parts)


def check_compare_rows(rows, label: str, columns: Sequence[tuple[str, str, str]]) -> list:
    """Check a compare folder's ``comparison.json``; return its rows.

    A non-empty list of objects, each with every key of ``columns`` (the table's):
    ``scenario`` and ``estimator`` plain names (they name the traces' files),
    ``verdict`` and ``extra_error`` text, the others numbers (NaN for n/a);
    ``diverged`` and ``sensored`` true/false when present; no scenario and estimator
    twice.
    """
    if not isinstance(rows, list):
        raise InputDataError(f"{label}: holds {_what(rows)}, expected a list of table rows "
                             "(a compare folder's comparison)")
    if not rows:
        raise InputDataError(f"{label}: an empty list, no table rows (a comparison of no "
                             "run)")
    needed = [k for k, _, _ in columns]
    seen: dict[tuple[str, str], int] = {}
    for number, row in enumerate(rows, start=1):
        where = f"row {number}"
        if not isinstance(row, dict):
            raise InputDataError(f"{label}: {where} is {_what(row)}, expected an object")
        lacking = [k for k in needed if k not in row]
        if lacking:
            raise InputDataError(f"{label}: {where} lacks {', '.join(lacking)}")
        for key in needed:
            value = row[key]
            if key in ("scenario", "estimator"):
                _expect(value, (str,), label, f"{where}: '{key}'", "a name")
                if not _inside(value):
                    raise InputDataError(f"{label}: {where}: '{key}' {value!r} is not a name "
                                         "(it names a traces file, which must lie inside the "
                                         "folder)")
            elif key in ("verdict", "extra_error"):
                _expect(value, (str,), label, f"{where}: '{key}'", "text")
            else:
                _expect(value, _NUMBER_TYPES, label, f"{where}: '{key}'",
                        "a number (NaN for n/a)")
        for key in ("diverged", "sensored"):
            _expect(row.get(key, False), (bool,), label, f"{where}: '{key}'", "true/false")
        cell = (row["scenario"], row["estimator"])
        if cell in seen:
            raise InputDataError(f"{label}: {where} repeats scenario {cell[0]!r} with "
                                 f"estimator {cell[1]!r} of row {seen[cell]}")
        seen[cell] = number
    return rows


def check_compare_settings(settings, label: str) -> dict:
    """Check a compare folder's ``settings.json``: an object whose ``scenarios`` (when
    present) is a list of objects, each with a ``scenario`` name."""
    if not isinstance(settings, dict):
        raise InputDataError(f"{label}: holds {_what(settings)}, expected an object of "
                             "settings (a compare folder's settings)")
    scenarios = settings.get("scenarios", [])
    _expect(scenarios, (list,), label, "'scenarios'", "a list of scenario settings")
    for number, item in enumerate(scenarios, start=1):
        where = f"scenarios item {number}"
        _expect(item, (dict,), label, where, "an object")
        if "scenario" not in item:
            raise InputDataError(f"{label}: {where} has no 'scenario'")
        _expect(item["scenario"], (str,), label, f"{where}: 'scenario'", "a name")
        _expect(item.get("description"), (str,), label, f"{where}: 'description'", "text",
                optional=True)
        _expect(item.get("duration_s"), _NUMBER_TYPES, label, f"{where}: 'duration_s'",
                "a number", optional=True)
    return settings


def _numbers(values: np.ndarray, name: str, label: str) -> np.ndarray:
    """A column as float64; text, true/false or other types named with the first row."""
    kind = values.dtype.kind
    if kind == "f":
        return np.asarray(values, dtype=np.float64)
    if kind in "iu":
        return values.astype(np.float64)
    if kind == "b":
        raise InputDataError(f"{label}: column {name!r} holds true/false values, not numbers")
    if kind in "OUS":
        for row, cell in enumerate(values, start=1):
            if isinstance(cell, bytes):
                try:
                    cell = cell.decode("utf-8")
                except UnicodeDecodeError:
                    raise InputDataError(f"{label}: column {name!r}, row {row}: not UTF-8 "
                                         f"text ({cell[:40]!r})") from None
            if not (isinstance(cell, str) and _NUMBER.match(cell)):
                shown = cell if not isinstance(cell, str) or len(cell) <= 40 \
                    else cell[:40] + "..."
                raise InputDataError(f"{label}: column {name!r}, row {row}: {shown!r} is not "
                                     "a number")
        raise InputDataError(f"{label}: column {name!r} holds numbers stored as text "
                             f"(row 1: {values[0]!r})")
    raise InputDataError(f"{label}: column {name!r} holds {values.dtype} values, not numbers")


numbers = _numbers
"""``numbers(values, name, label)``: a column as float64; text, true/false and other types
refused with the column and the first row."""


def _finite(values: np.ndarray, name: str, label: str) -> None:
    bad = ~np.isfinite(values) | (np.abs(np.nan_to_num(values)) > MAX_TRACE_MAGNITUDE)
    if not bad.any():
        return
    row = int(np.argmax(bad))
    value = values[row]
    if math.isnan(value):
        what = "NaN (an empty field?)"
    elif math.isinf(value):
        what = "+inf" if value > 0 else "-inf"
    else:
        what = f"{value:.6g}, beyond what a page draws (|x| <= {MAX_TRACE_MAGNITUDE:g})"
    raise InputDataError(f"{label}: column {name!r}, row {row + 1}: value is {what}")


def _check_time(t: np.ndarray, label: str) -> None:
    steps = np.diff(t)
    if not np.all(steps > 0):
        k = int(np.argmax(~(steps > 0)))
        raise InputDataError(f"{label}: column 't', row {k + 2}: {t[k + 1]:.9g} s does not "
                             f"follow {t[k]:.9g} s of row {k + 1} (time must increase)")
    mean = (t[-1] - t[0]) / (t.size - 1)
    uneven = np.abs(steps - mean) > UNEVEN_STEP * mean
    if uneven.any():
        k = int(np.argmax(uneven))
        raise InputDataError(f"{label}: column 't', row {k + 2}: a time step of "
                             f"{steps[k]:.6g} s where the rows are {mean:.6g} s apart on "
                             "average (the page draws evenly spaced rows)")


def read_traces(path: str | os.PathLike[str], required: Iterable[str] = ("t",),
                drawn: Iterable[str] | None = None) -> dict[str, np.ndarray]:
    """The columns of a traces table (CSV or Parquet), every one float64 and checked.

    Parameters
    ----------
    path : path
        The table.
    required : iterable of str
        Columns it must have (``t`` among them).
    drawn : iterable of str, optional
        Columns a page draws: at least one must be there.

    Raises
    ------
    InputDataError
        Naming the file, the column and the row.
    """
    from imekf.io.tables import read_table

    label = os.fspath(path)
    _regular_file(Path(path), label)
    table = read_table(path)
    for name in required:
        if name not in table:
            raise InputDataError(f"{label}: no column {name!r}")
    rows = len(table["t"])
    if rows == 0:
        raise InputDataError(f"{label}: no data rows (only a header)")
    if rows < 2:
        raise InputDataError(f"{label}: 1 data row, a page needs at least 2 (a time step)")
    columns = {name: _numbers(values, name, label) for name, values in table.items()}
    for name, values in columns.items():
        _finite(values, name, label)
    _check_time(columns["t"], label)
    if drawn is not None:
        drawn = list(drawn)
        if not any(name in columns for name in drawn):
            raise InputDataError(f"{label}: none of the columns a page draws (such as "
                                 f"{', '.join(drawn[:4])})")
    return columns


def check_same_time(traces: Mapping[str, Mapping[str, np.ndarray]],
                    labels: Mapping[str, str]) -> None:
    """The runs of one scenario must share the time axis (a shorter one its start)."""
    longest = max(traces, key=lambda e: len(traces[e]["t"]))
    t = traces[longest]["t"]
    step = (t[-1] - t[0]) / (t.size - 1)
    for name, columns in traces.items():
        mine = columns["t"]
        off = np.abs(mine - t[:mine.size]) > UNEVEN_STEP * step
        if off.any():
            row = int(np.argmax(off)) + 1
            raise InputDataError(f"{labels[name]}: column 't', row {row}: {mine[row - 1]:.9g} s "
                                 f"where {labels[longest]} has {t[row - 1]:.9g} s (the runs of "
                                 "a scenario share one time axis)")
