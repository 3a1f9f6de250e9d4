"""An estimator over a logged drive record, file to file: what ``imekf estimate`` runs.

:func:`estimate_log` reads a log of stator voltages and currents (CSV or Parquet,
:mod:`imekf.logs.reading`), runs an estimator of the registry over it and writes the
estimates as a table (:mod:`imekf.io.tables`), in batches: neither the log nor the
estimates are held whole unless the caller keeps the whole record (``keep=True``, for a
figure or a page). It returns what ran and its summary (:class:`LogEstimate`); drawing
and printing are the caller's.

The sample period the estimator runs at is reconciled once, by
:meth:`imekf.estimators.ekf.EkfConfig.at_sample_period` (one tolerance, 1 ppm): an
``[ekf] sample_period`` of the configuration, a period given by the caller and the log's
own sampling must agree, and any that is missing is taken from the others.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from imekf.errors import DivergenceError, ParameterError
from imekf.estimators.ekf import EkfConfig, EstimateResult
from imekf.estimators.record import check_runs_on_a_log, estimate_stream, run_estimator
from imekf.estimators.registry import estimator_spec
from imekf.inverter.reconstruction import VoltageErrors, applied_voltages
from imekf.io.tables import write_table_batches
from imekf.logs.log_format import MAX_TIME_TOLERANCE, LogFormat
from imekf.logs.reading import (
    LoggedData,
    LogLengthChanged,
    check_sample_period_plausible,
    open_log,
    read_log,
)
from imekf.motor.parameters import MotorParameters
from imekf.reports.estimate_report import (
    EstimateSummary,
    estimate_batches,
    estimate_columns,
    summary_text,
)

__all__ = ["LogEstimate", "estimate_log", "expected_sample_period"]


@dataclass(frozen=True)
class LogEstimate:
    """What :func:`estimate_log` ran and found.

    Attributes
    ----------
    source : str
        The log, as its messages name it.
    config : EkfConfig
        The estimator's settings as run (the sample period the log's, s).
    summary : str
        A few lines for a terminal: the speed and flux estimates' statistics.
    notes : tuple of str
        ``note: ...`` and ``warning: ...`` lines about the log (its time unit, an
        implausible sample period), to be shown before the summary.
    result : EstimateResult or None
        The whole record's estimates when kept (``keep=True``).
    stator_current : ndarray or None
        The log's alpha-beta stator current, A, shape (N, 2), when kept.
    measured_speed_rpm : ndarray or None
        The log's measured speed, rpm, when kept and logged.
    """

    source: str
    config: EkfConfig
    summary: str
    notes: tuple[str, ...]
    result: EstimateResult | None = None
    stator_current: np.ndarray | None = None
    measured_speed_rpm: np.ndarray | None = None


def expected_sample_period(config: EkfConfig, given: float | None,
                           given_as: str = "the given sample_period") -> float | None:
    """The sample period a log must have, s: the configuration's and ``given`` (named
    ``given_as`` in a message) reconciled, or None when neither sets it.

    Raises
    ------
    ParameterError
        When the two differ by more than the 1 ppm of
        :meth:`~imekf.estimators.ekf.EkfConfig.check_sample_period`.
    """
    if given is None:
        return config.sample_period
    return config.at_sample_period(given, given_as).sample_period


def estimate_log(
    log_path: str | Path,
    out: Path,
    motor: MotorParameters,
    estimator: str = "ekf",
    config: EkfConfig | None = None,
    *,
    sample_period: float | None = None,
    voltage_timing: str = "held",
    time_unit: str | None = None,
    digits: int | None = None,
    keep: bool = False,
    progress=None,
    config_source: str | None = None,
    while_opening: Callable[[EkfConfig], Callable[[], object]] | None = None,
    log_format: LogFormat | None = None,
    voltage_errors: dict[str, float] | None = None,
    time_tolerance: float | None = None,
) -> LogEstimate:
    """Run ``estimator`` over the log ``log_path`` and write its estimates to ``out``.

    Parameters
    ----------
    log_path : str or Path
        A CSV or Parquet log (:func:`imekf.logs.reading.read_log`).
    out : Path
        The estimates' table, ``.csv`` or ``.parquet``, checked by the caller (an output
        that is none of the inputs); written whole or not at all.
    motor : MotorParameters
        The estimator's model of the motor.
    estimator : str
        A registry name of an estimator that runs on voltages and currents alone.
    config : EkfConfig, optional
        Q, R, P0 and the filter model; default :class:`EkfConfig`.
    sample_period : float, optional
        The log's sampling period, s, when known (else the configuration's, else the
        log's own time column).
    voltage_timing, time_unit : str
        As :func:`imekf.logs.reading.read_log`.
    digits : int, optional
        Significant digits of each estimated column of a CSV file (None: exact).
    keep : bool
        Read the whole log and keep the whole record's estimates in the result (for a
        figure); else log and estimates go batch by batch.
    progress : callable, optional
        ``progress(done, total)``, as :func:`imekf.estimators.record.estimate_stream`.
    config_source : str, optional
        Where ``config`` came from (its file), named in a message about its sample period.
    while_opening : callable, optional
        ``while_opening(config)`` is called before the log is opened, with the settings
        the estimator will run (the sample period as expected, or unset); what it
        returns is called once the log is open (e.g. a compile started meanwhile,
        then joined).
    log_format : LogFormat, optional
        The log's column map and scaling (:mod:`imekf.logs.log_format`); its
        ``time_unit`` and ``time_tolerance`` apply unless given here.
    voltage_errors : dict, optional
        Keys of :class:`~imekf.inverter.reconstruction.VoltageErrors` given by the caller
        (flags), over those of ``log_format``: what the voltage of a duty-cycle log is
        reconstructed with (:func:`~imekf.inverter.reconstruction.applied_voltages`);
        none given, the voltage is u_dc times the duty cycles. Refused for a log of
        voltages.
    time_tolerance : float, optional
        Relative jitter of the time steps accepted (:func:`imekf.logs.reading.read_log`);
        default ``log_format``'s, else 1e-3.

    Returns
    -------
    LogEstimate

    Raises
    ------
    ImekfError
        A bad log (naming its file, column and row), a sample period that contradicts
        another, an estimator that needs an encoder, a diverging filter (naming the log,
        the sample and its time).
    """
    check_runs_on_a_log(estimator)
    given = EkfConfig() if config is None else config
    try:
        expected = expected_sample_period(given, sample_period, "--sample-period")
    except ParameterError as exc:
        raise ParameterError(f"{config_source}: {exc}" if config_source else str(exc)) from None
    fmt = LogFormat() if log_format is None else log_format
    given_errors = {**fmt.voltage_errors, **(voltage_errors or {})}
    errors = _voltage_errors(given_errors, fmt.source)
    if time_tolerance is None:
        time_tolerance = 1e-3 if fmt.time_tolerance is None else fmt.time_tolerance
    elif time_tolerance > MAX_TIME_TOLERANCE:
        raise ParameterError(f"--time-tolerance {time_tolerance:g}: give 0 to "
                             f"{MAX_TIME_TOLERANCE:g} (a share of the median step)")
    if time_unit in (None, "auto") and fmt.time_unit is not None:
        time_unit = fmt.time_unit
    options = {"sample_period": expected, "voltage_timing": voltage_timing,
               "time_unit": time_unit or "auto", "time_tolerance": time_tolerance,
               "log_format": log_format}
    opened = None
    if while_opening is not None:
        expecting = given if expected is None else given.at_sample_period(expected, "the log")
        opened = while_opening(expecting)
    try:
        log = read_log(log_path, **options) if keep else open_log(log_path, **options)
    finally:
        if opened is not None:
            opened()
    source = log.source
    first = log if keep else log.first
    if first.duty_cycles is None and given_errors:
        raise ParameterError(
            f"{source}: {', '.join(given_errors)} given, but the log holds voltages "
            f"({first.layout}); the reconstruction applies to duty cycles with u_dc")
    reconstruct = None if first.duty_cycles is None else errors
    try:
        if keep:
            return _whole(log, out, motor, estimator, given, digits, progress, reconstruct)
        while True:
            try:
                return _in_batches(log, out, motor, estimator, given, digits, progress,
                                   reconstruct)
            except LogLengthChanged as changed:  # blank lines: counted again as read
                log = log.reopened(changed)
    except DivergenceError as exc:
        raise DivergenceError(f"{source}: {exc}", exc.sample_index, exc.time) from None


def _voltage_errors(given: dict[str, float], source: str) -> VoltageErrors:
    """The reconstruction's settings of the keys given, each named in a message."""
    try:
        return VoltageErrors(**given)
    except ParameterError as exc:
        raise ParameterError(f"{source}: {exc}" if source else str(exc)) from None


def _with_voltage(part: LoggedData, errors: VoltageErrors | None) -> LoggedData:
    """``part`` with the voltage of its duty cycles (none to reconstruct: as it is)."""
    if errors is None:
        return part
    return part.with_voltage(applied_voltages(part.duty_cycles, part.dc_link_voltage,
                                              part.phase_current, part.sample_period, errors))


def _notes(log, errors: VoltageErrors | None) -> tuple[str, ...]:
    notes = []
    if errors is not None:
        notes.append(f"note: {log.source}: {log.layout}; the voltage applied is "
                     f"reconstructed from them with {errors.text()}")
    elif not log.layout.startswith(("alpha-beta voltages u_alpha, u_beta; alpha-beta",
                                    "phase voltages u_a, u_b, u_c; phase")):
        notes.append(f"note: {log.source}: read {log.layout}")  # not a plain layout
    if log.time_unit_note:
        notes.append(f"note: {log.source}: {log.time_unit_note}")
    warning = check_sample_period_plausible(log.sample_period)
    if warning:
        notes.append(f"warning: {log.source}: {warning}")
    return tuple(notes)


def _whole(log, out, motor, estimator, given, digits, progress, errors) -> LogEstimate:
    config = given.at_sample_period(log.sample_period, f"the log {log.source}")
    log = _with_voltage(log, errors)
    result = run_estimator(motor, log.stator_voltage, log.stator_current, estimator, config,
                           time=log.time, progress=progress)
    write_table_batches(out, estimate_batches(result), digits=digits, exact=("t",))
    return LogEstimate(log.source, config, summary_text(result, log.measured_speed_rpm),
                       _notes(log, errors), result, log.stator_current,
                       log.measured_speed_rpm)


def _in_batches(log, out, motor, estimator, given, digits, progress, errors) -> LogEstimate:
    config = given.at_sample_period(log.sample_period, f"the log {log.source}")
    summary = EstimateSummary(log.rows, measured_in_batches=log.has_speed,
                              extras=estimator_spec(estimator).extras)
    speeds = []

    def inputs():
        for part in log:
            part = _with_voltage(part, errors)
            speeds.append(part.measured_speed_rpm)
            yield part.stator_voltage, part.stator_current, part.time

    def batches():
        for estimate in estimate_stream(motor, inputs(), estimator, config, rows=log.rows,
                                        progress=progress):
            columns = estimate_columns(estimate)
            summary.add(columns, speeds.pop())
            yield columns

    write_table_batches(out, batches(), digits=digits, exact=("t",))
    return LogEstimate(log.source, config, summary.text(config), _notes(log.first, errors))
