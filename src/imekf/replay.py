"""An estimator over a logged drive record, file to file: what ``imekf estimate`` runs.

:func:`estimate_log` reads a log of stator voltages and currents (CSV or Parquet,
:mod:`imekf.io.logs`), runs an estimator of the registry over it and writes the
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
from imekf.io.logs import LogLengthChanged, check_sample_period_plausible, open_log, read_log
from imekf.io.tables import write_table_batches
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
) -> LogEstimate:
    """Run ``estimator`` over the log ``log_path`` and write its estimates to ``out``.

    Parameters
    ----------
    log_path : str or Path
        A CSV or Parquet log (:func:`imekf.io.logs.read_log`).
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
        As :func:`imekf.io.logs.read_log`.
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
    options = {"sample_period": expected, "voltage_timing": voltage_timing,
               "time_unit": time_unit}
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
    try:
        if keep:
            return _whole(log, out, motor, estimator, given, digits, progress)
        while True:
            try:
                return _in_batches(log, out, motor, estimator, given, digits, progress)
            except LogLengthChanged as changed:  # blank lines: counted again as read
                log = log.reopened(changed)
    except DivergenceError as exc:
        raise DivergenceError(f"{source}: {exc}", exc.sample_index, exc.time) from None


def _notes(log) -> tuple[str, ...]:
    notes = []
    if log.time_unit_note:
        notes.append(f"note: {log.source}: {log.time_unit_note}")
    warning = check_sample_period_plausible(log.sample_period)
    if warning:
        notes.append(f"warning: {log.source}: {warning}")
    return tuple(notes)


def _whole(log, out, motor, estimator, given, digits, progress) -> LogEstimate:
    config = given.at_sample_period(log.sample_period, f"the log {log.source}")
    result = run_estimator(motor, log.stator_voltage, log.stator_current, estimator, config,
                           time=log.time, progress=progress)
    write_table_batches(out, estimate_batches(result), digits=digits, exact=("t",))
    return LogEstimate(log.source, config, summary_text(result, log.measured_speed_rpm),
                       _notes(log), result, log.stator_current, log.measured_speed_rpm)


def _in_batches(log, out, motor, estimator, given, digits, progress) -> LogEstimate:
    config = given.at_sample_period(log.sample_period, f"the log {log.source}")
    summary = EstimateSummary(log.rows, measured_in_batches=log.has_speed,
                              extras=estimator_spec(estimator).extras)
    speeds = []

    def inputs():
        for part in log:
            speeds.append(part.measured_speed_rpm)
            yield part.stator_voltage, part.stator_current, part.time

    def batches():
        for estimate in estimate_stream(motor, inputs(), estimator, config, rows=log.rows,
                                        progress=progress):
            columns = estimate_columns(estimate)
            summary.add(columns, speeds.pop())
            yield columns

    write_table_batches(out, batches(), digits=digits, exact=("t",))
    return LogEstimate(log.source, config, summary.text(config), _notes(log))
