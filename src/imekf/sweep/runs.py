"""One chunk of a study's runs: inputs in, table rows out (runs anywhere: thread,
process or Dask worker; pure, so the same inputs give the same rows bit for bit).

Each row holds the run's index, its Monte Carlo draw, every axis value, the
status (:data:`STATUSES`), a message, and the kept metrics (NaN when the run
did not get far enough to have them).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from imekf.errors import DivergenceError, ImekfError
from imekf.estimators.ekf import run_ekf
from imekf.metrics.drive import drive_metrics
from imekf.metrics.estimate import speed_error_summary
from imekf.precompiled import compile_seconds
from imekf.simulation.drive import simulate_drive
from imekf.sweep.study import LOG_SKIP_FRACTION, LogInput, Study, drive_run, log_run

STATUSES = ("ok", "failed", "diverged", "error")
"""``ok``; ``failed``: ran through but lost control (speed beyond the study's
tolerance); ``diverged``: the estimator or the plant blew up and the run
stopped; ``error``: the run's inputs were refused (the message says why)."""


@dataclass(frozen=True)
class ChunkTask:
    """What a worker needs for a chunk: the study's base and the runs' values.

    Everything is plain data (picklable), so the workers need imekf installed but
    none of the user's files.
    """

    scenario: object
    log: LogInput | None
    metrics: tuple[str, ...]
    failure_tolerance_rpm: float
    runs: tuple[dict, ...]


def chunk_task(study: Study, runs) -> ChunkTask:
    """The task of ``runs`` (dicts of :meth:`Study.runs`) of ``study``."""
    return ChunkTask(study.scenario, study.log, study.metrics, study.failure_tolerance_rpm,
                     tuple(runs))


def _drive_row(task: ChunkTask, values: dict) -> dict:
    row = dict(values)
    nan = {m: math.nan for m in task.metrics}
    try:
        spec = drive_run(task.scenario, values)
        initial = None
        if spec.plant_initial_speed_rpm:
            initial = np.zeros(5)
            initial[4] = spec.plant.electrical_from_rpm(spec.plant_initial_speed_rpm)
        result = simulate_drive(spec.plant, spec.drive, spec.speed_reference, spec.load_torque,
                                spec.duration, model_motor=spec.model,
                                plant_initial_state=initial, raise_on_divergence=False)
    except ImekfError as exc:
        row.update(status="error", message=str(exc), **nan)
        return row
    if result.diverged:
        row.update(status="diverged", message=result.divergence_message, **nan)
        return row
    metrics = drive_metrics(result, spec.steady_window)
    row.update({m: metrics[m] for m in task.metrics})
    tol = task.failure_tolerance_rpm
    tracking = metrics["speed_tracking_error_rpm"]
    estimate = metrics["speed_error_mean_rpm_steady"]
    if not (abs(tracking) <= tol and abs(estimate) <= tol):
        row.update(status="failed", message=(
            f"lost control: steady speed {metrics['steady_speed_rpm']:.1f} rpm against "
            f"{metrics['speed_reference_rpm']:.1f} rpm reference, estimate off by "
            f"{estimate:.1f} rpm (tolerance {tol:.1f} rpm)"))
    else:
        row.update(status="ok", message="")
    return row


def _log_row(task: ChunkTask, values: dict) -> dict:
    row = dict(values)
    nan = {m: math.nan for m in task.metrics}
    log = task.log
    try:
        motor, config = log_run(log, values)
        result = run_ekf(motor, log.voltage, log.current, config, time=log.time)
    except DivergenceError as exc:
        row.update(status="diverged", message=str(exc), **nan)
        return row
    except ImekfError as exc:
        row.update(status="error", message=str(exc), **nan)
        return row
    metrics = {"final_speed_rpm": float(result.speed_rpm[-1])}
    if log.measured_speed_rpm is not None:
        summary = speed_error_summary(result.time, result.speed_rpm, log.measured_speed_rpm,
                                      LOG_SKIP_FRACTION)
        metrics.update(speed_error_rms_rpm=summary.rms_rpm, speed_error_max_rpm=summary.max_rpm,
                       speed_error_mean_rpm=summary.mean_rpm)
    row.update({m: metrics.get(m, math.nan) for m in task.metrics})
    tol = task.failure_tolerance_rpm
    err = metrics.get("speed_error_mean_rpm", 0.0)
    if abs(err) > tol:
        row.update(status="failed",
                   message=f"speed estimate off by {err:.1f} rpm (tolerance {tol:.1f} rpm)")
    else:
        row.update(status="ok", message="")
    return row


def run_chunk(task: ChunkTask) -> tuple[list[dict], float]:
    """Run a chunk; returns its rows (in the order given) and its compute time, s (the
    time in Numba's compiler left out, :func:`imekf.precompiled.compile_seconds`)."""
    start, compiled = time.perf_counter(), compile_seconds()
    one = _log_row if task.log is not None else _drive_row
    rows = [one(task, values) for values in task.runs]
    return rows, time.perf_counter() - start - (compile_seconds() - compiled)
