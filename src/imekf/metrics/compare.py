"""A comparison cell's metrics: speed and flux errors, convergence time, extra states,
the verdict (``imekf compare``)."""

from __future__ import annotations

import math

import numpy as np

from imekf.estimators.c_in_loop import kernel_name
from imekf.estimators.registry import REGISTRY, estimator_spec
from imekf.metrics.drive import windows
from imekf.metrics.extra_states import extra_states
from imekf.scenarios.scenario import Scenario
from imekf.simulation.drive import DriveResult
from imekf.simulation.recommended import RECOMMENDED, RECOMMENDED_ESTIMATOR

CELL_NUMBERS = (
    "speed_error_rms_rpm", "speed_error_rms_percent", "speed_error_max_rpm",
    "speed_error_max_percent", "speed_error_rms_rpm_steady", "speed_error_mean_rpm_steady",
    "speed_tracking_error_rpm", "flux_angle_error_deg", "flux_magnitude_error_percent",
    "convergence_time_s",
)
"""The numbers of a cell (:func:`cell_metrics`), NaN for a run too short to measure."""
CONVERGENCE_BAND = 0.02
"""Convergence: the speed error stays within this share of rated speed from then on."""


ANGLE_BIASED = 5.0
"""Flux angle error RMS (degrees) above which a cell is at best 'biased'."""


ANGLE_FAILED = 30.0
"""Flux angle error RMS (degrees) above which a cell has 'failed'."""


def cell_metrics(scenario: Scenario, estimator: str, result: DriveResult) -> dict:
    """The numbers of one scenario x estimator run.

    Speed errors are estimated minus true speed from the end of magnetising to
    the end (``_rpm``, ``_percent`` of rated speed) and in the steady window;
    flux errors are RMS over the time after magnetising; ``extra_error`` is the
    final value and error of each extra state of the estimator against the truth in the
    steady window (load torque in % of rated torque, a resistance in % of the plant's
    value), as text, and ``extra_states`` the same as numbers (:func:`cell_extra_states`
    by key; only for an estimator with extra states and a run that did not stop);
    ``convergence_time_s`` is the time from which the speed error stays within
    :data:`CONVERGENCE_BAND` of rated speed (NaN: never); ``sensored``: the estimator
    reads the measured speed (:func:`sensored`), so its cell is no sensorless result.
    """
    motor = scenario.motor
    rated_rpm = motor.rated.speed
    row = {"scenario": scenario.name, "estimator": estimator, "sensored": sensored(estimator),
           "diverged": result.diverged,
           "divergence_message": result.divergence_message or result.fault or "",
           "tripped": result.tripped}
    nan = float("nan")
    if len(result.time) < 10:
        row.update({key: nan for key in CELL_NUMBERS})
        row["extra_error"] = "diverged"
        row["verdict"] = "diverged"
        return row
    startup, steady = windows(result, min(scenario.steady_window, 0.5 * result.time[-1]))
    active = slice(startup.start, None)
    error = result.speed_error_rpm
    e = error[active]
    # flux errors where there is a flux to speak of (half the reference or more)
    fluxed = np.zeros(len(result.time), dtype=bool)
    fluxed[active] = result.flux_magnitude[active] > 0.5 * result.config.controller.flux_reference
    if not fluxed.any():
        fluxed[active] = True
    angle = np.degrees(result.flux_angle_error[fluxed])
    true_mag = result.flux_magnitude[fluxed]
    est_mag = result.estimated_flux_magnitude[fluxed]
    row.update({
        "speed_error_rms_rpm": float(np.sqrt(np.mean(e**2))),
        "speed_error_max_rpm": float(np.max(np.abs(e))),
        "speed_error_rms_rpm_steady": float(np.sqrt(np.mean(error[steady] ** 2))),
        "speed_error_mean_rpm_steady": float(np.mean(error[steady])),
        "speed_tracking_error_rpm": float(np.mean(result.speed_rpm[steady]
                                                  - result.speed_reference_rpm[steady])),
        "speed_reference_rpm": float(np.mean(result.speed_reference_rpm[steady])),
        "flux_angle_error_deg": float(np.sqrt(np.mean(angle**2))),
        "flux_magnitude_error_percent": float(100 * np.sqrt(np.mean((est_mag - true_mag) ** 2))
                                              / np.mean(true_mag)),
    })
    row["speed_error_rms_percent"] = 100 * row["speed_error_rms_rpm"] / rated_rpm
    row["speed_error_max_percent"] = 100 * row["speed_error_max_rpm"] / rated_rpm
    row["convergence_time_s"] = (nan if result.diverged else convergence_time(
        result.time, error, CONVERGENCE_BAND * rated_rpm))
    row["extra_error"] = _extra_error(scenario, estimator, result, steady)
    if REGISTRY[registry_name(estimator)].extras and not result.diverged:
        row["extra_states"] = {e.pop("key"): e for e in cell_extra_states(scenario, result,
                                                                          steady)}
    row["verdict"] = verdict(row, rated_rpm)
    return row


def convergence_time(time: np.ndarray, error: np.ndarray, band: float) -> float:
    """The first sample time from which ``|error|`` stays within ``band`` to the end.

    Parameters
    ----------
    time : ndarray (N,)
        Sample times, s.
    error : ndarray (N,)
        The error (any unit, ``band``'s).
    band : float
        Largest error counted as converged (inclusive).

    Returns
    -------
    float
        s: ``time[0]`` when the error never leaves the band, NaN when it is outside
        the band at the last sample.
    """
    outside = np.nonzero(np.abs(error) > band)[0]
    if len(outside) == 0:
        return float(time[0])
    if outside[-1] + 1 < len(error):
        return float(time[outside[-1] + 1])
    return float("nan")


def verdict(row: dict, rated_rpm: float) -> str:
    """``ok``, ``biased``, ``failed`` or ``diverged`` from a row of :func:`cell_metrics`.

    ok: in the steady window the speed estimate is within 1 % of rated speed
    (RMS; at low speed within 10 % of the reference, but never tighter than
    0.2 % of rated speed), the true speed within 1 % of the reference, and the flux angle error
    (RMS after magnetising) at most :data:`ANGLE_BIASED`; biased: within 5 % and
    :data:`ANGLE_FAILED`; failed: worse (the drive lost the speed, or the
    orientation is wrong, or a protection trip ended the run); diverged:
    a non-finite estimate or covariance stopped the run.
    """
    if row["diverged"]:
        return "diverged"
    if row.get("tripped"):  # the drive's protection ended the run
        return "failed"
    worst = max(row["speed_error_rms_rpm_steady"], abs(row["speed_tracking_error_rpm"]))
    angle = row["flux_angle_error_deg"]
    # at low speed an error is judged against the speed itself too: 10 % of the
    # reference, but no tighter than 0.2 % of rated speed
    low = max(0.1 * abs(row["speed_reference_rpm"]), 0.002 * rated_rpm)
    ok_limit = min(0.01 * rated_rpm, low)
    if not (math.isfinite(worst) and math.isfinite(angle)) or worst > 0.05 * rated_rpm \
            or angle > ANGLE_FAILED:
        return "failed"
    return "ok" if worst <= ok_limit and angle <= ANGLE_BIASED else "biased"


def cell_extra_states(scenario: Scenario, result: DriveResult, steady: slice) -> list[dict]:
    """The run's extra states over the steady window
    (:func:`imekf.metrics.extra_states.extra_states`, a load torque's error in % of rated
    torque when the motor has a nameplate)."""
    rated = scenario.motor.rated_torque if scenario.motor.has_nameplate else None
    return extra_states(result, scenario.plant_motor, steady, rated)


def _extra_error(scenario: Scenario, estimator: str, result: DriveResult, steady) -> str:
    if not REGISTRY[registry_name(estimator)].extras:
        return "-"
    if result.diverged:
        return "diverged"
    digits = {"N m": 2, "ohm": 3}

    def error(e: dict) -> str:
        return "" if e["error"] is None else f" ({e['error']:+.1f} {e['error_unit']})"

    return "; ".join(
        f"{e['symbol']} {e['final']:.{digits.get(e['unit'], 3)}f} {e['unit']}{error(e)}"
        for e in cell_extra_states(scenario, result, steady))


def registry_name(estimator: str) -> str:
    """The :data:`~imekf.estimators.registry.REGISTRY` name whose spec a run of
    ``estimator`` has: the estimator of the recommended configuration for
    ``"recommended"``, ``"ekf"`` for the exported C, else ``estimator``."""
    return RECOMMENDED_ESTIMATOR if estimator == RECOMMENDED else kernel_name(estimator)


def sensored(estimator: str) -> bool:
    """Whether an estimator reads the measured (encoder) speed: not comparable with the
    sensorless ones (:attr:`imekf.estimators.registry.EstimatorSpec.needs_true_speed`)."""
    return estimator_spec(registry_name(estimator)).needs_true_speed
