"""Reading logged drive data (CSV or Parquet) for the speed and flux estimators.

:func:`read_log` reads and checks a whole log, :func:`open_log` the same batch by batch;
the columns, units, timing and checks are those of :func:`read_log`. Rows are counted
from 1 (the first row after the header), CSV rows with their line in the file.
"""

from __future__ import annotations

import csv
import dataclasses
import difflib
import math
import numbers
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
import pyarrow as pa
import pyarrow.compute as pc

from imekf.errors import InputDataError, ParameterError
from imekf.io import csv_reading
from imekf.logs.log_format import QUANTITIES, LogFormat, refuse

__all__ = [
    "BATCH_ROWS", "CURRENT_LAYOUTS", "MAX_ABS_CURRENT", "MAX_ABS_VOLTAGE", "PARQUET_SUFFIXES",
    "PLAUSIBLE_SAMPLE_PERIOD", "SPEED_COLUMN", "TIME_COLUMN", "TIME_UNITS", "VOLTAGE_LAYOUTS",
    "VOLTAGE_TIMINGS", "LogLengthChanged", "LogStream", "LoggedData",
    "check_sample_period_plausible", "open_log", "read_log",
]

TIME_COLUMN = "t"
"""Name of the time column (s)."""
SPEED_COLUMN = "speed_rpm"
"""Name of the optional measured-speed column (r/min)."""
VOLTAGE_TIMINGS = ("applied-from", "applied-until")
"""Accepted values of ``read_log(voltage_timing=...)``."""
PARQUET_SUFFIXES = (".parquet", ".pq")
"""File suffixes read as Parquet; any other file is read as CSV."""

TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
"""Units of the time column accepted by ``read_log(time_unit=...)`` (besides "auto")."""
# first time stamp from which "auto" takes UNIX epoch time in that unit (1e8 s is 1973)
_EPOCH_UNIT_THRESHOLDS = ((1e17, "ns"), (1e14, "us"), (1e11, "ms"), (1e8, "s"))
_EXACT_TIME_FROM = 1e6  # from this first stamp on, stamps are read as exact offsets
MAX_ABS_VOLTAGE = 1e5
"""Largest magnitude accepted in a voltage column, V: a larger one is a corrupt log."""
MAX_ABS_CURRENT = 1e5
"""Largest magnitude accepted in a current column, A."""
PLAUSIBLE_SAMPLE_PERIOD = (1e-6, 5e-3)
"""Sample periods, s, of a drive's current sampling; outside, ``imekf estimate`` warns."""

_CLOSE_MATCH = 0.6  # difflib ratio for "did you mean"
_SUGGEST_AMONG = 1000  # unused header names searched for near misses of a missing name
_TIME_ALIASES = ("time", "t_s", "ts", "t[s]", "t [s]", "t(s)", "t (s)", "timestamp")

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class LoggedData:
    """Logged stator quantities of a drive, ready for an estimator.

    Arrays are float64, C-contiguous, converted and shape-checked on construction
    (:class:`~imekf.errors.ParameterError`). Timing "applied-from": ``stator_current[k]``
    was sampled at ``time[k]``, ``stator_voltage[k]`` is applied from ``time[k]`` until
    ``time[k + 1]`` (the last until ``time[-1] + sample_period``).

    Attributes
    ----------
    time : ndarray, shape (N,)
        Sample times, s, strictly increasing, uniformly spaced.
    stator_voltage : ndarray, shape (N, 2), or None
        Stator voltage, V, amplitude-invariant alpha-beta; None for a duty-cycle log
        until :func:`imekf.replay.estimate_log` reconstructs it (:meth:`with_voltage`).
    stator_current : ndarray, shape (N, 2)
        Stator current, A, amplitude-invariant alpha-beta.
    measured_speed_rpm : ndarray, shape (N,), or None
        Measured mechanical speed, r/min (for comparison only), if logged.
    sample_period : float
        Sampling period, s.
    source : str
        Path of the file read (empty if built in memory).
    time_unit_note : str
        How the time column was read when not plain seconds, else empty.
    duty_cycles : ndarray, shape (N, 3), or None
        Of a duty-cycle log: d_a, d_b, d_c over [time[k], time[k + 1]), 0 to 1.
    dc_link_voltage : ndarray, shape (N,), or None
        Of a duty-cycle log: u_dc of each period, V.
    phase_current : ndarray, shape (N, 3), or None
        Of a duty-cycle log: i_a, i_b, i_c at ``time[k]``, A (i_c = -i_a - i_b when two
        phases are logged; by inverse Clarke from alpha-beta currents).
    layout : str
        The voltage and current columns in words, for a note.
    """

    time: FloatArray
    stator_voltage: FloatArray
    stator_current: FloatArray
    measured_speed_rpm: FloatArray | None
    sample_period: float
    source: str = ""
    time_unit_note: str = ""
    duty_cycles: FloatArray | None = None
    dc_link_voltage: FloatArray | None = None
    phase_current: FloatArray | None = None
    layout: str = ""

    def __post_init__(self) -> None:
        time = np.ascontiguousarray(self.time, dtype=np.float64)
        if time.ndim != 1:
            raise ParameterError(f"LoggedData.time: shape {time.shape}, expected (N,)")
        n = time.shape[0]
        object.__setattr__(self, "time", time)
        duty = self.duty_cycles is not None
        for name, shape in (("stator_voltage", (n, 2)), ("stator_current", (n, 2)),
                            ("measured_speed_rpm", (n,)), ("duty_cycles", (n, 3)),
                            ("dc_link_voltage", (n,)), ("phase_current", (n, 3))):
            value = getattr(self, name)
            optional = name not in ("stator_voltage", "stator_current") or (
                name == "stator_voltage" and duty)
            if value is None and optional:
                continue
            array = np.ascontiguousarray(value, dtype=np.float64)
            if array.shape != shape:
                raise ParameterError(f"LoggedData.{name}: shape {array.shape}, expected {shape}")
            object.__setattr__(self, name, array)
        period = float(self.sample_period)
        if not (math.isfinite(period) and period > 0.0):
            raise ParameterError(
                f"LoggedData.sample_period: {self.sample_period!r} s, expected a positive number"
            )
        object.__setattr__(self, "sample_period", period)
        object.__setattr__(self, "source", str(self.source))

        if duty and (self.dc_link_voltage is None or self.phase_current is None):
            raise ParameterError("LoggedData: duty_cycles need dc_link_voltage and "
                                 "phase_current")

    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return int(self.time.shape[0])

    def with_voltage(self, voltage: FloatArray) -> LoggedData:
        """The same record with ``stator_voltage`` (V, shape (N, 2)) given."""
        return dataclasses.replace(self, stator_voltage=voltage)


def read_log(
    path: str | os.PathLike[str],
    *,
    sample_period: float | None = None,
    voltage_timing: str = "applied-from",
    time_tolerance: float = 1e-3,
    min_rows: int = 10,
    time_unit: str = "auto",
    log_format: LogFormat | None = None,
) -> LoggedData:
    """Read and validate a logged drive record (CSV or Parquet).

    Parameters
    ----------
    path : str or os.PathLike
        The log: ``.parquet`` / ``.pq`` as Parquet, any other file as CSV with a header
        row (comma separated, ``.`` decimal point, optionally compressed by suffix, e.g.
        ``.csv.gz``). Columns: ``t`` (s), a voltage ``u_alpha, u_beta`` or ``u_a, u_b,
        u_c`` (V, amplitude-invariant Clarke), a current ``i_alpha, i_beta`` or ``i_a,
        i_b, i_c`` (A), optional ``speed_rpm`` (r/min); the first complete layout wins.
        Names match after stripping whitespace; other columns are ignored.
    sample_period : float, optional
        Expected sampling period, s: the median time step of the first
        :data:`BATCH_ROWS` rows must agree within ``time_tolerance``. By default the
        mean step ``(t[-1] - t[0]) / (rows - 1)`` is returned.
    voltage_timing : {"applied-from", "applied-until"}, optional
        ``"applied-from"`` (default): row k holds the currents sampled at ``t_k`` and the
        voltage applied from ``t_k``. ``"applied-until"``: row k holds the voltage
        applied until ``t_k``; voltages are moved one row earlier, the first row's
        dropped and the last repeated (the estimator never uses the last one).
    time_tolerance : float, optional
        Relative tolerance of every time step against the median step. Default 1e-3.
    min_rows : int, optional
        Fewest samples accepted (at least 2). Default 10.
    time_unit : {"auto", "s", "ms", "us", "ns"}, optional
        Unit of the time column. "auto": seconds, unless the first stamp is as large as
        a UNIX epoch time in ns, us, ms or s (reported in
        :attr:`LoggedData.time_unit_note`). Large stamps are checked exactly (integer
        and fraction apart). The returned time is in seconds.
    log_format : LogFormat, optional
        Column map and scaling (:mod:`imekf.logs.log_format`); by default every quantity
        by its own name, in SI units. It also allows two phase currents ``i_a, i_b`` and
        duty cycles ``d_a, d_b, d_c`` (0 to 1) with ``u_dc`` (V) for the voltage
        (:attr:`LoggedData.duty_cycles`).

    Returns
    -------
    LoggedData
        Time (s), alpha-beta voltage (V) and current (A), speed (r/min), period (s).

    Raises
    ------
    InputDataError
        A missing, unreadable or empty file; a missing (with "did you mean") or
        repeated column; a value that is not a finite number or beyond any drive; time
        not strictly increasing or not uniform, or disagreeing with ``sample_period``;
        fewer than ``min_rows`` rows. Named by file, column and row. The file is
        checked batch by batch as :func:`open_log` reads it: the first bad batch is
        reported, within it bad values, then magnitudes, then time stamps.
    ParameterError
        An invalid argument.
    """
    reader = _LogReader(path, sample_period, voltage_timing, time_tolerance, min_rows,
                        time_unit, BATCH_ROWS, log_format)
    parts = list(reader.checked())
    whole = _Part(*(None if field[0] is None else _joined(field)
                    for field in zip(*parts, strict=True)))
    return reader.logged(whole, reader.period_from(whole.relative[0], whole.relative[-1],
                                                   len(whole.time)))


BATCH_ROWS = 1 << 18
"""Rows per batch of :func:`open_log` and :func:`read_log` (about 13 MB of float64); the
median time step is that of the first batch."""


def open_log(
    path: str | os.PathLike[str],
    *,
    sample_period: float | None = None,
    voltage_timing: str = "applied-from",
    time_tolerance: float = 1e-3,
    min_rows: int = 10,
    time_unit: str = "auto",
    batch_rows: int | None = None,
    log_format: LogFormat | None = None,
) -> LogStream:
    """Open a log to read it batch by batch, in the memory of a batch whatever its length.

    Parameters
    ----------
    path, sample_period, voltage_timing, time_tolerance, min_rows, time_unit, log_format
        As :func:`read_log` (the same checks and messages, rows counted from the start).
    batch_rows : int, optional
        Rows per batch (by default :data:`BATCH_ROWS`); the last batch may be shorter.

    Returns
    -------
    LogStream
        The first batch read and checked, the row count and sample period known.

    Raises
    ------
    InputDataError, ParameterError
        As :func:`read_log`, for the header and the first batch; iterating the stream
        raises InputDataError for a later batch.
    """
    batch_rows = BATCH_ROWS if batch_rows is None else batch_rows
    if isinstance(batch_rows, bool) or not isinstance(batch_rows, int) or batch_rows < 2:
        raise ParameterError(f"open_log: batch_rows={batch_rows!r}, expected an integer >= 2")
    reader = _LogReader(path, sample_period, voltage_timing, time_tolerance, min_rows,
                        time_unit, batch_rows, log_format)
    return LogStream(reader)


class LogStream:
    """A log read batch by batch (:func:`open_log`): iterate it once for its batches.

    Attributes
    ----------
    source : str
        Path of the file.
    rows : int
        Samples of the whole log.
    sample_period : float
        Sampling period, s (as :attr:`LoggedData.sample_period` of :func:`read_log`).
    time_unit_note : str
        As :attr:`LoggedData.time_unit_note`.
    has_speed : bool
        Whether the batches carry ``measured_speed_rpm``.
    first : LoggedData
        The first batch (also the first one iterated).

    Notes
    -----
    A CSV's rows and last stamp are counted beforehand (in a thread, while the first
    batch is read). Should the rows read differ (blank lines, lone carriage returns),
    the last batch raises :class:`LogLengthChanged`, with which :meth:`reopened` starts
    again. The next batch is read in a thread while the caller works on one.
    """

    def __init__(self, reader: _LogReader, known: tuple[int, float] | None = None) -> None:
        self._reader = reader
        self._batches = reader.checked()
        parquet = reader.source.parquet  # a ParquetFile is not for two threads at once
        with ThreadPoolExecutor(1, "imekf-line-count") as pool:
            counting = None if known or parquet else pool.submit(reader.source.extent)
            first = next(self._batches)
        if len(first.time) < reader.batch_rows:  # the first batch is the whole log
            rows, last_relative = len(first.time), float(first.relative[-1])
        elif known is None:
            rows, last = counting.result() if counting else reader.source.extent()
            last_relative = reader.relative_of(last)
        else:
            rows, last_relative = known
        reader.check_rows(rows)
        self.source, self.time_unit_note = reader.label, reader.note
        self.has_speed = reader.has_speed
        self.rows, self._last_relative = rows, last_relative
        self.sample_period = reader.period_from(first.relative[0], last_relative, rows)
        self.first = reader.logged(first, self.sample_period)
        self._first_last = float(first.relative[-1])
        self._used = False

    def __iter__(self) -> Iterator[LoggedData]:
        if self._used:
            raise ParameterError(f"{self.source}: a LogStream is iterated once")
        self._used = True
        yield self.first
        rows, last = len(self.first.time), self._first_last
        with ThreadPoolExecutor(1, "imekf-log-reader") as pool:
            coming = pool.submit(next, self._batches, None)
            while (part := coming.result()) is not None:
                coming = pool.submit(next, self._batches, None)  # read while this is used
                rows, last = rows + len(part.time), float(part.relative[-1])
                yield self._reader.logged(part, self.sample_period)
        if rows != self.rows or last != self._last_relative:
            raise LogLengthChanged(self.source, rows, last)

    def reopened(self, changed: LogLengthChanged) -> LogStream:
        """The same log opened again with the rows and last time ``changed`` found."""
        return LogStream(self._reader.again(), (changed.rows, changed.last_relative))


class LogLengthChanged(InputDataError):
    """The rows read differ from the lines counted before (see :class:`LogStream`)."""

    def __init__(self, source: str, rows: int, last_relative: float) -> None:
        super().__init__(f"{source}: {rows} data rows were read, but the lines counted "
                         "before reading differ (blank lines, lone carriage returns, or "
                         "the file changed while it was read)")
        self.rows = rows
        self.last_relative = last_relative


def check_sample_period_plausible(period: float) -> str | None:
    """A warning (str) when ``period`` (s) is outside :data:`PLAUSIBLE_SAMPLE_PERIOD`."""
    low, high = PLAUSIBLE_SAMPLE_PERIOD
    if low <= period <= high:
        return None
    return (f"sample period {period:.6g} s is implausible for a drive's current sampling "
            f"(expected {low:g} to {high:g} s); check the time column and --time-unit")


def _check_arguments(sample_period: float | None, voltage_timing: str, time_tolerance: float,
                     min_rows: int, time_unit: str) -> float | None:
    """Validate the keyword arguments of :func:`read_log`; return the sample period."""
    if time_unit != "auto" and time_unit not in TIME_UNITS:
        raise ParameterError(f"time_unit={time_unit!r}: use auto, {', '.join(TIME_UNITS)}")
    if voltage_timing not in VOLTAGE_TIMINGS:
        accepted = ", ".join(repr(v) for v in VOLTAGE_TIMINGS)
        raise ParameterError(
            f"read_log: voltage_timing={voltage_timing!r} is not accepted; use one of {accepted}"
        )
    if not _is_real(time_tolerance) or not time_tolerance >= 0:
        raise ParameterError(
            f"read_log: time_tolerance={time_tolerance!r}, expected a non-negative number"
        )
    if isinstance(min_rows, bool) or not isinstance(min_rows, numbers.Integral) or min_rows < 2:
        raise ParameterError(f"read_log: min_rows={min_rows!r}, expected an integer >= 2")
    if sample_period is not None and (not _is_real(sample_period) or not sample_period > 0):
        raise ParameterError(
            f"read_log: sample_period={sample_period!r} s, expected a positive number"
        )
    return None if sample_period is None else float(sample_period)


def _is_real(value: object) -> bool:
    return (not isinstance(value, bool) and isinstance(value, numbers.Real)
            and math.isfinite(value))


def _check_finite(values: FloatArray, name: str, label: str, where: Callable[[int], str]) -> None:
    """Reject NaN and infinite values, naming the first one."""
    refuse(~np.isfinite(values), f"{label}: column {name!r}", where, lambda i: "value is "
           + ("NaN" if np.isnan(values[i]) else "+inf" if values[i] > 0 else "-inf"))


def _check_magnitude(values: FloatArray, name: str, label: str,
                     where: Callable[[int], str], voltage: bool) -> None:
    """Reject voltages (or currents) beyond any drive (a corrupt or mis-scaled log)."""
    limit, unit, constant = ((MAX_ABS_VOLTAGE, "V", "MAX_ABS_VOLTAGE") if voltage
                             else (MAX_ABS_CURRENT, "A", "MAX_ABS_CURRENT"))
    refuse(np.abs(values) > limit, f"{label}: column {name!r}", where, lambda i: f"value "
           f"{values[i]:.6g} {unit} is beyond any drive (limit {limit:g} {unit}, "
           f"imekf.logs.reading.{constant}); a corrupt or wrongly scaled log?")


def _check_time(
    time: FloatArray, tolerance: float, label: str, where: Callable[[int], str],
    relative_to_first: bool = False, previous: float | None = None,
    median: float | None = None,
) -> tuple[float, InputDataError | None]:
    """Require strictly increasing times (``previous``: of the row before); return the
    median step (s, unless ``median`` is given) and the error of the first uneven step."""
    series = time if previous is None else np.concatenate(([previous], time))
    shift = 0 if previous is None else -1  # steps[i] ends at row i + 1 + shift of the batch
    steps = np.diff(series)
    after = " after the first row" if relative_to_first else ""
    refuse(steps <= 0.0, f"{label}: column {TIME_COLUMN!r}", lambda i: where(i + 1 + shift),
           lambda i: f"time {series[i + 1]:.10g} s{after} is not after the previous row's "
           f"{series[i]:.10g} s (time must be strictly increasing)")
    if median is None:
        median = float(np.median(steps))
    uneven = np.flatnonzero(np.abs(steps - median) > tolerance * median)
    if not uneven.size:
        return median, None
    i = int(uneven[0])
    error = InputDataError(
        f"{label}: column {TIME_COLUMN!r}, {where(i + 1 + shift)}: time step "
        f"{steps[i]:.9g} s from the previous row, expected {median:.9g} s (the median "
        f"step) within a relative tolerance of {tolerance:g}; the log must be "
        "uniformly sampled"
    )
    error.last_step = i == len(steps) - 1  # type: ignore[attr-defined]
    return median, error


# the columns of a simulation's traces.csv (true, noise-free currents): refused as a log
_TRACES_SIGNATURE = ("speed_rpm_hat", "i_alpha_measured", "i_beta_measured")


VOLTAGE_LAYOUTS = {"alpha-beta": ("u_alpha", "u_beta"), "phases": ("u_a", "u_b", "u_c"),
                   "duty": ("d_a", "d_b", "d_c", "u_dc")}
"""Voltage columns a log may hold, preferred first: V, V, duty cycles (0 to 1) with V."""
CURRENT_LAYOUTS = {"alpha-beta": ("i_alpha", "i_beta"), "phases": ("i_a", "i_b", "i_c"),
                   "two phases": ("i_a", "i_b")}
"""Current columns a log may hold, preferred first, A (two phases: i_c = -i_a - i_b)."""
_LAYOUT_WORDS = {"alpha-beta": "alpha-beta", "phases": "phase", "duty": "duty cycles",
                 "two phases": "two phase"}


@dataclass(frozen=True)
class _Layout:
    """The quantities read, each one's column in the file, the voltage and current layouts."""

    quantities: list[str]
    columns: dict[str, str]
    voltage: str
    current: str

    @property
    def text(self) -> str:
        """The layout in words, for a note."""
        u = VOLTAGE_LAYOUTS[self.voltage]
        i = CURRENT_LAYOUTS[self.current]
        volts = (f"duty cycles {', '.join(u[:3])} with {u[3]}" if self.voltage == "duty"
                 else f"{_LAYOUT_WORDS[self.voltage]} voltages {', '.join(u)}")
        amps = f"{_LAYOUT_WORDS[self.current]} currents {', '.join(i)}"
        if self.current == "two phases":
            amps += " (i_c = -i_a - i_b)"
        return f"{volts}; {amps}"

    def assembled(self, columns: dict[str, FloatArray]
                  ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """(voltage, alpha-beta current, phase currents) of a batch's SI columns; for duty
        cycles the voltage is d_a, d_b, d_c, u_dc (N, 4), with the phase currents (N, 3)."""
        from imekf.frames import clarke, inverse_clarke  # numba import only when needed

        u = [columns[q] for q in VOLTAGE_LAYOUTS[self.voltage]]
        voltage = np.column_stack(clarke(*u) if self.voltage == "phases" else u)
        if self.current == "alpha-beta":
            current = np.column_stack((columns["i_alpha"], columns["i_beta"]))
            phases = (None if self.voltage != "duty"
                      else np.column_stack(inverse_clarke(current[:, 0], current[:, 1])))
        else:
            i_a, i_b = columns["i_a"], columns["i_b"]
            i_c = columns["i_c"] if self.current == "phases" else -i_a - i_b
            current = np.column_stack(clarke(i_a, i_b, i_c))
            phases = np.column_stack((i_a, i_b, i_c)) if self.voltage == "duty" else None
        return voltage, current, phases


def _select_columns(names: Sequence[str], label: str, hint: str,
                    fmt: LogFormat) -> _Layout:
    """The first complete voltage and current layouts (preferring mapped ones)."""
    present = set(names)
    if present.issuperset(_TRACES_SIGNATURE):
        folder = Path(label).parent
        raise InputDataError(
            f"{label}: a simulation's traces (true, noise-free currents), not a log of "
            f"what the drive's processor sees; estimate the run's log: "
            f"{folder / 'log.csv'} (the sampled currents, the voltage the estimator is "
            "given, the encoder's speed)")
    for quantity, channel in fmt.channels.items():
        if channel.column not in present:
            guess = _suggest([channel.column], [n for n in names if n])
            near = (f" (did you mean {guess[channel.column]!r}?)" if guess else "")
            raise InputDataError(
                f"{label}: column {channel.column!r}{near} of {quantity} in the log format "
                f"{fmt.source or ''} is not in the header; the header has {_shown(names)}".replace(
                    "format  is", "format is"))

    def complete(layouts: dict[str, tuple[str, ...]]) -> str | None:
        found = [name for name, quantities in layouts.items()
                 if all(fmt.column(q) in present for q in quantities)]
        mapped = [name for name in found if any(q in fmt.channels for q in layouts[name])]
        chosen = mapped or found
        return chosen[0] if chosen else None

    voltage, current = complete(VOLTAGE_LAYOUTS), complete(CURRENT_LAYOUTS)
    if fmt.column(TIME_COLUMN) not in present or voltage is None or current is None:
        raise InputDataError(_missing_message(names, label, hint, fmt))
    wanted = [TIME_COLUMN, *VOLTAGE_LAYOUTS[voltage], *CURRENT_LAYOUTS[current]]
    if fmt.column(SPEED_COLUMN) in present:
        wanted.append(SPEED_COLUMN)
    columns = {q: fmt.column(q) for q in wanted}
    repeated = csv_reading.duplicated(names, list(columns.values()))
    if repeated is not None:
        raise InputDataError(f"{label}: {repeated} in the header")
    return _Layout(wanted, columns, voltage, current)


def _missing_message(names: Sequence[str], label: str, hint: str, fmt: LogFormat) -> str:
    """The missing columns of the time and of the closest voltage and current layouts."""
    present = set(names)
    known = {fmt.column(q) for q in QUANTITIES}
    candidates = [n for n in names if n and n not in known]
    missing: list[str] = [] if fmt.column(TIME_COLUMN) in present else [TIME_COLUMN]
    for layouts in (VOLTAGE_LAYOUTS, CURRENT_LAYOUTS):
        options = []
        for quantities in layouts.values():
            lacking = [q for q in quantities if fmt.column(q) not in present]
            score = (len(quantities) - len(lacking)
                     + len(_suggest(lacking, candidates))) / len(quantities)
            options.append((score, lacking))
        lacking = max(options, key=lambda option: option[0])[1]
        missing += [q for q in lacking if q not in missing]
    suggestions = _suggest(missing, candidates)
    parts = []
    for name in missing:
        guess = suggestions.get(name)
        column = fmt.column(name)
        parts.append(f"{column!r}" + (f" (did you mean {guess!r}?)" if guess else ""))
    plural = "s" if len(missing) > 1 else ""
    volts = " or ".join(", ".join(map(repr, q)) for q in VOLTAGE_LAYOUTS.values())
    amps = " or ".join(", ".join(map(repr, q)) for q in CURRENT_LAYOUTS.values())
    return (
        f"{label}: missing column{plural} {', '.join(parts)}; a log needs "
        f"{TIME_COLUMN!r}, a voltage ({volts}) and a current ({amps}); the header has "
        f"{_shown(names) or 'no names'}{hint}"
    )


def _shown(names: Sequence[str]) -> str:
    return ", ".join(repr(n) for n in names[:20]) + (", ..." if len(names) > 20 else "")


def _suggest(missing: Sequence[str], candidates: Sequence[str]) -> dict[str, str]:
    """Pair missing names with near-miss header names (case-insensitive), each used once;
    none among more than :data:`_SUGGEST_AMONG` candidates (a header that wide is not a typo's)."""
    if len(candidates) > _SUGGEST_AMONG:
        return {}
    scored = []
    matcher = difflib.SequenceMatcher()
    for name in missing:
        matcher.set_seq2(name.lower())  # the matcher keeps what it learns of the name
        for candidate in candidates:
            lowered = candidate.lower()
            matcher.set_seq1(lowered)
            if name == TIME_COLUMN and (lowered.startswith("time") or lowered in _TIME_ALIASES):
                ratio = max(matcher.ratio(), 0.9)
            elif matcher.real_quick_ratio() < _CLOSE_MATCH or matcher.quick_ratio() < _CLOSE_MATCH:
                continue  # upper bounds of the ratio: below them, no near miss
            else:
                ratio = matcher.ratio()
            if ratio >= _CLOSE_MATCH:
                scored.append((ratio, name, candidate))
    scored.sort(key=lambda item: -item[0])  # stable: ties keep header order
    pairs: dict[str, str] = {}
    used: set[str] = set()
    for _, name, candidate in scored:
        if name not in pairs and candidate not in used:
            pairs[name] = candidate
            used.add(candidate)
    return pairs


class _Part(NamedTuple):
    """A checked batch, as :meth:`_Layout.assembled` gives it, with its times (s)."""

    time: FloatArray
    relative: FloatArray
    voltage: FloatArray
    current: FloatArray
    speed: FloatArray | None
    phase_current: FloatArray | None = None


class _Source:
    """A CSV or Parquet log: stripped column names, batches, rows for messages, extent."""

    def __init__(self, path: Path, label: str) -> None:
        self.path, self.label, self.hint = path, label, ""
        self.parquet = path.suffix.lower() in PARQUET_SUFFIXES
        if not self.parquet:
            self.names = csv_reading.read_header(path, label)
            self.hint = csv_reading.separator_hint(self.names)
            return
        try:
            import pyarrow.parquet as pq  # loaded for Parquet logs only

            self.file = pq.ParquetFile(path)
        except (OSError, pa.ArrowException) as exc:
            raise InputDataError(f"{label}: cannot read as Parquet: {exc}") from None
        self.raw = list(self.file.schema_arrow.names)
        self.names = [name.strip() for name in self.raw]

    def where(self, index: int) -> str:
        """Describe the 0-based row ``index`` for a message."""
        if self.parquet:
            return f"row {index + 1}"
        return csv_reading.where_data_row(self.path, index + 1)

    def batches(self, wanted: Sequence[str]) -> Iterator[pa.RecordBatch]:
        """The ``wanted`` columns block by block (a CSV's time as text, for exact stamps)."""
        if self.parquet:
            columns = [self.raw[self.names.index(name)] for name in wanted]
            try:
                for batch in self.file.iter_batches(batch_size=BATCH_ROWS, columns=columns,
                                                    use_threads=True):
                    yield batch.select(columns)
            except (OSError, pa.ArrowException) as exc:
                raise InputDataError(f"{self.label}: cannot read as Parquet: {exc}") from None
            return
        positions = [self.names.index(name) for name in wanted]
        types = {p: pa.string() if name == TIME_COLUMN else pa.float64()
                 for p, name in zip(positions, wanted, strict=True)}
        for batch in csv_reading.stream_csv(self.path, self.label, self.names, include=positions,
                                     types=types):
            yield batch.select([f"c{p}" for p in positions])

    def extent(self) -> tuple[int, pa.Array | None]:
        """(Data rows, the last row's time column as a one-row array) before reading."""
        if self.parquet:
            meta = self.file.metadata
            if meta.num_rows == 0 or meta.num_row_groups == 0:
                return meta.num_rows, None
            column = self.raw[self.names.index(TIME_COLUMN)]
            try:
                last = self.file.read_row_group(meta.num_row_groups - 1, columns=[column])
            except (OSError, pa.ArrowException):
                return meta.num_rows, None
            return meta.num_rows, last.column(0).combine_chunks()[-1:]
        rows, last = csv_reading.count_lines(self.path, self.label)
        try:
            fields = next(csv.reader([last.decode("utf-8")]))
            return rows, pa.array([fields[self.names.index(TIME_COLUMN)]], pa.string())
        except (UnicodeDecodeError, IndexError, StopIteration):
            return rows, None

    def floats(self, column: pa.Array, name: str, start: int) -> FloatArray:
        """A column as float64, its first null or non-number named by row (``start``: the
        row of its first value)."""
        prefix = f"{self.label}: column {name!r}"
        if column.null_count:
            index = pc.index(pc.is_null(column), True).as_py()
            raise InputDataError(f"{prefix}, {self.where(start + index)}: value is missing "
                                 "(null)")
        column = _decoded(column)
        kind = column.type
        if pa.types.is_string(kind) or pa.types.is_large_string(kind):
            try:
                column = pc.cast(pc.utf8_trim_whitespace(column), pa.float64())
            except pa.ArrowInvalid:
                index = csv_reading.first_unparsable(column)
                reason = csv_reading.describe_bad_value(column[index].as_py())
                raise InputDataError(f"{prefix}, {self.where(start + index)}: {reason}"
                                     ) from None
        elif not (pa.types.is_integer(kind) or pa.types.is_floating(kind)
                  or pa.types.is_decimal(kind)):
            raise InputDataError(f"{prefix}: has type {kind}, expected numbers")
        # unsafe: int64 nanosecond stamps beyond 2**53 are rounded (the offsets keep them)
        return np.asarray(pc.cast(column, pa.float64(), safe=False).to_numpy(), dtype=np.float64)


def _decoded(column: pa.Array) -> pa.Array:
    """A dictionary column as its values, a timestamp as the integers of its unit."""
    if pa.types.is_dictionary(column.type):
        column = column.cast(column.type.value_type)
    return column.cast(pa.int64()) if pa.types.is_timestamp(column.type) else column


class _LogReader:
    """The checks of :func:`read_log`, batch by batch (:meth:`checked`)."""

    def __init__(self, path, sample_period, voltage_timing, time_tolerance, min_rows,
                 time_unit, batch_rows, log_format=None) -> None:
        self.args = (path, sample_period, voltage_timing, time_tolerance, min_rows, time_unit,
                     batch_rows, log_format)
        self.format = LogFormat() if log_format is None else log_format
        self.period = _check_arguments(sample_period, voltage_timing, time_tolerance, min_rows,
                                       time_unit)
        self.voltage_timing, self.tolerance, self.min_rows = (voltage_timing, time_tolerance,
                                                              min_rows)
        self.time_unit, self.batch_rows = time_unit, batch_rows
        self.label = os.fspath(path)
        csv_reading.check_file(Path(path), self.label)
        self.source = _Source(Path(path), self.label)
        self.layout = _select_columns(self.source.names, self.label, self.source.hint,
                                      self.format)
        self.wanted = self.layout.quantities
        self.has_speed = SPEED_COLUMN in self.wanted
        self.note, self.scale, self.exact = "", 1.0, False
        self.first_value = self.median = math.nan
        self.origin: object = None  # the first row's stamp as integer or decimal parts

    def again(self) -> _LogReader:
        """A new reader of the same file with the same settings."""
        return _LogReader(*self.args)

    def check_rows(self, rows: int) -> None:
        """Require at least ``min_rows`` samples."""
        if rows == 0:
            raise InputDataError(f"{self.label}: no data rows (at least {self.min_rows} are "
                                 "required)")
        if rows < self.min_rows:
            raise InputDataError(f"{self.label}: only {rows} data rows, at least "
                                 f"{self.min_rows} are required (min_rows)")

    def logged(self, part: _Part, period: float) -> LoggedData:
        """A checked batch (or the joined batches) as :class:`LoggedData`."""
        duty = self.layout.voltage == "duty"
        return LoggedData(
            time=part.time, stator_voltage=None if duty else part.voltage,
            stator_current=part.current, measured_speed_rpm=part.speed,
            sample_period=period, source=self.label, time_unit_note=self.note,
            duty_cycles=part.voltage[:, :3] if duty else None,
            dc_link_voltage=part.voltage[:, 3] if duty else None,
            phase_current=part.phase_current, layout=self.layout.text)

    def period_from(self, first: float, last: float, rows: int) -> float:
        """The sample period given, else the mean step of ``rows`` rows, s."""
        if self.period is not None:
            return self.period
        return float(last - first) / (rows - 1)

    def relative_of(self, raw: pa.Array | None) -> float:
        """The relative time (s) of a one-row time column, NaN when not a number."""
        if raw is None:
            return math.nan
        try:
            values = self.source.floats(raw, TIME_COLUMN, 0)
        except InputDataError:
            return math.nan
        return float(self._relative(raw, values)[0])

    def _unit(self, first: float) -> None:
        """The time unit, its note and whether stamps are read exactly, from the first."""
        unit, note = self.time_unit, ""
        if self.time_unit == "auto":
            unit = "s"
            for threshold, name in _EPOCH_UNIT_THRESHOLDS:
                if abs(first) >= threshold:
                    unit = name
                    words = {"s": "seconds", "ms": "milliseconds", "us": "microseconds",
                             "ns": "nanoseconds"}[name]
                    note = (f"time column {TIME_COLUMN!r} read as UNIX epoch {words} (from "
                            f"the size of its first value, {first:.6g}; --time-unit "
                            "to choose)")
                    break
        elif self.time_unit != "s":
            note = f"time column {TIME_COLUMN!r} read in {self.time_unit} (time_unit)"
        self.scale, self.note = TIME_UNITS[unit], note
        self.first_value, self.exact = first, abs(first) >= _EXACT_TIME_FROM

    def _relative(self, raw: pa.Array, values: FloatArray) -> FloatArray:
        """The time (s) the checks use: large stamps as exact offsets from the first row."""
        if not self.exact:
            return values * self.scale if self.scale != 1.0 else values
        raw = _decoded(raw)
        offsets = None
        if pa.types.is_integer(raw.type):
            ints = np.asarray(raw.to_numpy(), dtype=np.int64)
            self.origin = int(ints[0]) if self.origin is None else self.origin
            offsets = (ints - self.origin).astype(np.float64)
        elif pa.types.is_string(raw.type) or pa.types.is_large_string(raw.type):
            parts = _decimal_parts(raw)
            if self.origin is None:  # decided by the first row: decimal parts, or none
                self.origin = False if parts is None else (int(parts[0][0]), float(parts[1][0]))
            if parts is not None and self.origin is not False:
                whole, fraction = parts
                offsets = (whole - self.origin[0]).astype(np.float64) + (
                    fraction - self.origin[1])
        if offsets is None:  # not plain decimals (or floats): offsets of the float64 stamps
            offsets = values - self.first_value
        return offsets * self.scale

    def _batches(self) -> Iterator[tuple[pa.Table, int]]:
        """Tables of ``batch_rows`` rows (the last shorter), each with its first row."""
        pending: list[pa.RecordBatch] = []
        held = start = 0
        for block in self.source.batches([self.layout.columns[q] for q in self.wanted]):
            pending.append(block)
            held += block.num_rows
            while held >= self.batch_rows:
                table = pa.Table.from_batches(pending)
                yield table.slice(0, self.batch_rows), start
                pending = table.slice(self.batch_rows).to_batches()
                held, start = held - self.batch_rows, start + self.batch_rows
        if held:
            yield pa.Table.from_batches(pending), start

    def checked(self) -> Iterator[_Part]:
        """The log's batches, each checked (in the order of :func:`read_log`'s checks)."""
        previous: float | None = None
        pending: InputDataError | None = None
        held: _Part | None = None
        rows = 0
        until = self.voltage_timing == "applied-until"
        for table, start in self._batches():
            if start == 0 and table.num_rows < self.batch_rows:  # the whole log
                self.check_rows(table.num_rows)
            raw = {name: table.column(i).combine_chunks() for i, name in enumerate(self.wanted)}
            named = self.layout.columns
            columns = {name: self.source.floats(column, named[name], start)
                       for name, column in raw.items()}

            def where(i: int, start: int = start) -> str:
                return self.source.where(start + i)

            def after_first(i: int) -> str:
                return where(i + 1)

            for name, values in columns.items():
                if until and start == 0 and name.startswith(("u_", "d_")):
                    # Row 1 holds the voltage applied before the first sample; discarded
                    # (row 2's stands in for it in the checks that follow).
                    _check_finite(values[1:], named[name], self.label, after_first)
                    columns[name] = np.concatenate((values[1:2], values[1:]))
                else:
                    _check_finite(values, named[name], self.label, where)
            for name in list(columns):
                if name != TIME_COLUMN:
                    columns[name] = self.format.physical(name, columns[name], named[name],
                                                         self.label, where)
                if name.startswith(("u_", "i_")):
                    _check_magnitude(columns[name], named[name], self.label, where,
                                     voltage=name.startswith("u_"))
            values = columns[TIME_COLUMN]
            if start == 0:
                self._unit(float(values[0]))
            time = values * self.scale if self.scale != 1.0 else values
            relative = self._relative(raw[TIME_COLUMN], values)
            median, uneven = _check_time(relative, self.tolerance, self.label, where,
                                         relative_to_first=self.exact, previous=previous,
                                         median=None if start == 0 else self.median)
            if pending is not None:  # this batch's times increase: the uneven step stands
                raise pending
            if uneven is not None and not uneven.last_step:  # type: ignore[attr-defined]
                raise uneven
            # an uneven step into the batch's last row: the next row may go back in time,
            # which is reported first (as when the whole column is checked at once)
            pending = uneven
            if start == 0:
                self.median = median
                if self.period is not None and (abs(self.period - median)
                                                > self.tolerance * median):
                    raise InputDataError(
                        f"{self.label}: sample_period={self.period:.9g} s was given, but the "
                        f"median time step in column {TIME_COLUMN!r} is {median:.9g} s "
                        f"(relative tolerance {self.tolerance:g})"
                    )
            previous = float(relative[-1])
            rows += table.num_rows
            voltage, current, phase_current = self.layout.assembled(columns)
            speed = columns.get(SPEED_COLUMN)
            part = _Part(_owned(time), relative, voltage, current,
                         None if speed is None else _owned(speed), phase_current)
            if until:  # the voltage of row k + 1 is the one applied from t_k
                if held is not None:
                    yield held._replace(voltage=np.vstack((held.voltage[1:], voltage[:1])))
                held = part
            else:
                yield part
        if pending is not None:
            raise pending
        self.check_rows(rows)
        if held is not None:
            yield held._replace(voltage=np.vstack((held.voltage[1:], held.voltage[-1:])))


def _joined(parts: Sequence[FloatArray]) -> FloatArray:
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


_DECIMAL = r"^\s*(?P<sign>[+-]?)(?P<whole>\d+)(?:\.(?P<fraction>\d*))?\s*$"


def _decimal_parts(column: pa.Array) -> tuple[npt.NDArray[np.int64], FloatArray] | None:
    """Signed whole and fractional parts of plain decimal strings (offsets exact beyond
    float64's rounding), or None when a value is not one or does not fit an int64."""
    parts = pc.extract_regex(column, _DECIMAL)
    if parts.null_count:
        return None
    whole_text = pc.struct_field(parts, "whole")
    sign = np.where(np.asarray(pc.equal(pc.struct_field(parts, "sign"), "-")), -1, 1)
    try:
        whole = np.asarray(pc.cast(whole_text, pa.int64()).to_numpy(), dtype=np.int64)
    except pa.ArrowInvalid:  # beyond int64 (19 digits)
        return None
    fraction_text = pc.struct_field(parts, "fraction")
    fraction_text = pc.if_else(pc.equal(fraction_text, ""), "0", fraction_text)
    fraction = np.asarray(
        pc.cast(pc.binary_join_element_wise("0", fraction_text, "."), pa.float64()).to_numpy(),
        dtype=np.float64,
    )
    return sign * whole, sign * fraction


def _owned(values: np.ndarray) -> FloatArray:
    """``values`` as a writable float64 array (pyarrow hands out read-only views)."""
    array = np.asarray(values, dtype=np.float64)
    return array if array.flags.writeable else array.copy()
