"""Any registered estimator over a logged record: :func:`run_estimator`.

The paper's EKF runs through :func:`imekf.estimators.ekf.run_ekf` (its own compiled
record loop, with the innovation diagnostics); every other estimator of
:mod:`imekf.estimators.registry` that needs no true speed runs through the registry's
:func:`~imekf.estimators.registry.run_record`, one compiled call per chunk.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator

import numpy as np

from imekf.errors import ParameterError
from imekf.estimators import ekf_kernel as kernel
from imekf.estimators import status as status_codes
from imekf.estimators.ekf import (
    EkfConfig,
    EstimateResult,
    as_record,
    divergence_error,
    prepare_record,
    run_ekf,
    run_in_chunks,
)
from imekf.estimators.filter_model import filter_constants
from imekf.estimators.registry import (
    REGISTRY,
    EstimatorSettings,
    EstimatorSpec,
    estimator_names,
    estimator_spec,
    make_workspace,
    run_record,
)
from imekf.motor.parameters import MotorParameters
from imekf.precompiled import fast


def check_runs_on_a_log(estimator: str) -> EstimatorSpec:
    """The registry entry of ``estimator`` if it runs on voltages and currents alone.

    Raises
    ------
    ParameterError
        For an unknown name or one that needs the true speed, listing the choices.
    """
    choices = ", ".join(estimator_names(needs_true_speed=False))
    if estimator not in REGISTRY:
        raise ParameterError(f"estimator must be one of {choices}, got {estimator!r}")
    spec = estimator_spec(estimator)
    if spec.needs_true_speed:
        raise ParameterError(
            f"estimator {estimator!r} needs the true (encoder) speed, which a record of "
            f"voltages and currents does not give; use one of {choices}")
    return spec


def extra_states(spec: EstimatorSpec, states: np.ndarray) -> dict[str, np.ndarray]:
    """The columns of ``states`` (rows of the state layout) after the paper's five, by
    the key of the spec's extra states (copies)."""
    return {extra.key: states[:, 5 + k].copy() for k, extra in enumerate(spec.extras)}


def run_estimator(
    motor: MotorParameters,
    stator_voltage: np.ndarray,
    stator_current: np.ndarray,
    estimator: str = "ekf",
    config: EkfConfig | None = None,
    settings: EstimatorSettings | None = None,
    time: np.ndarray | None = None,
    progress: Callable[[float], None] | None = None,
) -> EstimateResult:
    """Estimate speed and rotor flux over a record with any estimator that needs no
    true speed.

    Parameters
    ----------
    motor : MotorParameters
        The estimator's model of the motor.
    stator_voltage : array_like, shape (N, 2)
        Alpha-beta voltage, V; row k is applied over [t_k, t_k+1).
    stator_current : array_like, shape (N, 2)
        Alpha-beta current sampled at t_k, A.
    estimator : str
        A name of :data:`~imekf.estimators.registry.REGISTRY` whose spec does not need
        the true speed (:func:`~imekf.estimators.registry.estimator_names` with
        ``needs_true_speed=False``).
    config : EkfConfig, optional
        Q, R, P0, initial state and sample period of the first five states.
    settings : EstimatorSettings, optional
        The other estimators' settings.
    time : array_like, shape (N,), optional
        Sample instants for the result and messages; k T by default.
    progress : callable, optional
        Called with the fraction done after each chunk of
        :data:`~imekf.estimators.ekf.CHUNK_ROWS` rows.

    Returns
    -------
    EstimateResult
        With ``estimator`` set; ``extra_states`` for the EKF variants.

    Raises
    ------
    ParameterError
        For an unknown estimator or one that needs the true speed.
    DivergenceError
        With the sample index and time where it failed.
    """
    spec = check_runs_on_a_log(estimator)
    if estimator == "ekf":
        return run_ekf(motor, stator_voltage, stator_current, config, time, progress)
    config = EkfConfig() if config is None else config
    settings = EstimatorSettings() if settings is None else settings
    voltage, current, T, t = prepare_record(stator_voltage, stator_current, config, time)
    n = len(t)
    params = motor.pack()
    ws = make_workspace(estimator, config, settings, motor, np.array(config.initial_state))
    states = np.empty((n, spec.record_columns))
    diag = np.empty((n, 5))
    innovations = np.empty((n, 2))
    constants = filter_constants(params, T)
    run_in_chunks(lambda start, stop: run_record(
        spec.code, ws, voltage, current, params, constants, T, config.discretization_code,
        start, stop, states, diag, innovations), t, estimator, progress)
    kalman = spec.covariance_size > 0
    if not kalman:
        diag[:] = np.nan
        innovations[:] = np.nan
    return EstimateResult.from_rows(t, states, diag, innovations, motor, config,
                               estimator=estimator, extra_states=extra_states(spec, states))


BATCH_ROWS = 1 << 18
"""Rows per batch of :func:`estimate_in_batches` (262,144: about 40 MB of buffers)."""


def estimate_in_batches(
    motor: MotorParameters,
    stator_voltage: np.ndarray,
    stator_current: np.ndarray,
    estimator: str = "ekf",
    config: EkfConfig | None = None,
    settings: EstimatorSettings | None = None,
    time: np.ndarray | None = None,
    rows: int = BATCH_ROWS,
    progress: Callable[[float], None] | None = None,
) -> Iterator[EstimateResult]:
    """:func:`run_estimator` batch by batch, in memory of one batch: the same estimates
    (the same compiled loop, continued across batches), ``rows`` rows at a time.

    Parameters
    ----------
    motor, stator_voltage, stator_current, estimator, config, settings, time
        As :func:`run_estimator`.
    rows : int, optional
        Rows per batch (:data:`BATCH_ROWS`).
    progress : callable, optional
        Called with the fraction done after each batch.

    Yields
    ------
    EstimateResult
        The estimate at the next ``rows`` sample instants (its ``time`` says which).
        Its arrays are views of buffers that the next batch overwrites: use (or
        copy) a batch before asking for the next.

    Raises
    ------
    ParameterError
        As :func:`run_estimator`.
    DivergenceError
        With the row (of the whole record) and time where it failed, after the
        batches before it were yielded.
    """
    check_runs_on_a_log(estimator)
    if not (isinstance(rows, int) and rows >= 1):
        raise ParameterError(f"rows must be a positive whole number, got {rows!r}")
    config = EkfConfig() if config is None else config
    voltage, current, _, t = prepare_record(stator_voltage, stator_current, config, time)
    n = len(t)
    parts = ((voltage[first:first + rows], current[first:first + rows], t[first:first + rows])
             for first in range(0, n, rows))
    yield from estimate_stream(motor, parts, estimator, config, settings, rows=n,
                               progress=progress)


class _TimeFrom:
    """``time[k]`` for rows ``k`` of a whole record, from the part starting at ``first``."""

    def __init__(self, time: np.ndarray, first: int) -> None:
        self.time, self.first = time, first

    def __getitem__(self, k: int) -> float:
        return self.time[k - self.first]


def estimate_stream(
    motor: MotorParameters,
    parts: Iterable[tuple[np.ndarray, np.ndarray, np.ndarray]],
    estimator: str = "ekf",
    config: EkfConfig | None = None,
    settings: EstimatorSettings | None = None,
    rows: int | None = None,
    progress: Callable[[float], None] | None = None,
) -> Iterator[EstimateResult]:
    """:func:`run_estimator` over a record given part by part (for instance read from a
    file batch by batch), in the memory of one part: the same estimates, bit for bit,
    as over the whole record (the same compiled loop, continued across parts).

    Parameters
    ----------
    motor, estimator, config, settings
        As :func:`run_estimator`.
    parts : iterable of (stator_voltage, stator_current, time)
        Consecutive rows of the record: alpha-beta voltage (m, 2), V, applied from
        each row's instant to the next; alpha-beta current (m, 2), A; sample instants
        (m,), s. Asked for one at a time, after the previous part's estimate is used.
    rows : int, optional
        Rows of the whole record, for ``progress``.
    progress : callable, optional
        Called with the fraction of ``rows`` done after each part.

    Yields
    ------
    EstimateResult
        The estimate at the part's instants. Its arrays are views of buffers that the
        next part overwrites: use (or copy) it before asking for the next.

    Raises
    ------
    ParameterError
        As :func:`run_estimator`; a part of bad shape; fewer than 2 rows in all.
    DivergenceError
        With the row (of the whole record, from 1) and the time where it failed, after
        the parts before it were yielded.
    """
    spec = check_runs_on_a_log(estimator)
    config = EkfConfig() if config is None else config
    settings = EstimatorSettings() if settings is None else settings
    T = config.resolved_sample_period
    ekf = estimator == "ekf"
    params = motor.pack()
    if ekf:
        x = np.array(config.initial_state)
        P = config.initial_covariance_matrix
    else:
        ws = make_workspace(estimator, config, settings, motor, np.array(config.initial_state))
        constants = filter_constants(params, T)
    kalman = spec.covariance_size > 0
    label = estimator if not ekf else "EKF"
    width = 0
    done = 0
    before: tuple[np.ndarray, np.ndarray] | None = None  # the last row of the part before
    for part_voltage, part_current, part_time in parts:
        current = as_record("stator_current", part_current)
        m = current.shape[0]
        voltage = as_record("stator_voltage", part_voltage, m)
        t = np.asarray(part_time, dtype=float)
        if t.shape != (m,):
            raise ParameterError(f"time has shape {t.shape}, expected ({m},)")
        if m == 0:
            continue
        if m + 1 > width:  # buffers of the largest part yet (a part after the first also
            width = m + 1  # holds the row before it)
            states = np.empty((width, 5 if ekf else spec.record_columns))
            diag = np.empty((width, 5))
            innovations = np.empty((width, 2))
            nis = np.empty(width) if ekf else None
            log_likelihood = np.empty(width) if ekf else None
        if before is None:
            start, v, i = 0, voltage, current
        else:  # row k is stepped from row k-1: it comes along
            start = 1
            v = np.concatenate((before[0], voltage))
            i = np.concatenate((before[1], current))
        stop = start + m
        if ekf:
            status, index = fast(kernel.run_sequence)(  # arrays C-contiguous float64
                x, P, v, i, config.process_noise, config.measurement_covariance, params, T,
                config.discretization_code, start, stop, states, diag, innovations,
                config.zoh_reuse_tolerance, nis, log_likelihood)
        else:
            status, index = run_record(spec.code, ws, v, i, params, constants, T,
                                       config.discretization_code, start, stop, states, diag,
                                       innovations)
        if status != status_codes.OK:
            raise divergence_error(label, status, done + index - start,
                                   _TimeFrom(t, done))  # type: ignore[arg-type]
        out = slice(start, stop)
        if not kalman:
            diag[out] = np.nan
            innovations[out] = np.nan
        optional = ({"nis": nis[out], "log_likelihood": log_likelihood[out]} if ekf else
                    {"estimator": estimator, "extra_states": extra_states(spec, states[out])})
        before = (voltage[-1:], current[-1:])
        done += m
        yield EstimateResult.from_rows(t, states[out], diag[out], innovations[out], motor, config,
                                  **optional)
        if progress is not None and rows:
            progress(min(done / rows, 1.0))
    if done < 2:
        raise ParameterError(f"an estimator needs at least 2 samples, got {done}")
