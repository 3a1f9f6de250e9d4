"""Why a closed-loop run failed its reference: what was observed, then the likely causes.

A run fails its reference when the drive's protection trips, the motor runs away
(:attr:`~imekf.simulation.drive.DriveResult.runaway`) or it ends far from the reference
(:attr:`~imekf.simulation.drive.DriveResult.failed_reference`). :func:`failure_message`
says which, where and when (the true speed against the reference, the estimate against
the true speed), then :func:`likely_causes`: the causes this run's settings make
possible, most likely first, each with the setting that removes it.
"""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np

from imekf.estimators.registry import estimator_spec
from imekf.motor.parameters import MotorParameters
from imekf.simulation.drive import FINAL_WINDOW_FRACTION, RUNAWAY_SPEED_FACTOR, DriveResult

DEPARTURE_FRACTION = 0.1
"""The speed estimate has left the true speed when they differ by more than this share
of the run's largest speed reference (at least :data:`DEPARTURE_MIN_RPM`)."""
DEPARTURE_MIN_RPM = 30.0
"""Smallest departure of the estimate from the true speed that counts, rpm."""
LOW_SPEED_FRACTION = 0.05
"""A failure at a reference below this share of rated speed happened near zero stator
frequency, where a sensorless estimator hardly observes the speed."""

MODEL_SYMBOLS = {
    "stator_resistance": "R_s", "rotor_resistance": "R_r", "stator_inductance": "L_s",
    "rotor_inductance": "L_r", "magnetizing_inductance": "L_m", "pole_pairs": "p",
    "inertia": "J", "friction": "B",
}
"""The motor parameters a model is compared on (:func:`model_differences`), and their
symbols."""


def departure_band_rpm(result: DriveResult) -> float:
    """How far the speed estimate may be from the true speed before it has left it, rpm
    (:data:`DEPARTURE_FRACTION` of the largest reference, at least
    :data:`DEPARTURE_MIN_RPM`)."""
    reference = np.abs(result.speed_reference_rpm)
    largest = float(np.nanmax(reference)) if reference.size else 0.0
    return max(DEPARTURE_FRACTION * largest, DEPARTURE_MIN_RPM)


def departure(result: DriveResult) -> int | None:
    """The first row, from the first non-zero speed reference on (before it the drive
    magnetises the motor and uses no speed), where the speed estimate is further than
    :func:`departure_band_rpm` from the true speed; None when it never is."""
    moving = np.nonzero(result.speed_reference_rpm)[0]
    start = int(moving[0]) if len(moving) else 0
    gap = np.abs(result.estimated_speed_rpm[start:] - result.speed_rpm[start:])
    away = np.nan_to_num(gap, nan=0.0) > departure_band_rpm(result)
    return start + int(np.argmax(away)) if away.any() else None


def observed_row(result: DriveResult) -> int | None:
    """The row where the failure was observed: where the true speed passed the runaway
    limit, else the last row (a trip, or a run that ended far from its reference); None
    for a run without rows."""
    if not len(result.time):
        return None
    if result.runaway and not result.tripped:
        return int(np.argmax(np.abs(result.speed_rpm) > result.runaway_limit_rpm))
    return len(result.time) - 1


def model_differences(plant: MotorParameters, model: MotorParameters) -> list[str]:
    """The parameters where the model of the motor (the controller's and the estimator's)
    differs from the motor: ``"R_r x 5 (model 2.1 ohm, motor 10.5)"``, and the
    saturation curve when one has it and the other not."""
    differences = []
    names = {f.name for f in fields(MotorParameters)}
    for name, symbol in MODEL_SYMBOLS.items():
        if name not in names:
            continue
        real, known = float(getattr(plant, name)), float(getattr(model, name))
        if math.isclose(real, known, rel_tol=1e-9, abs_tol=0.0):
            continue
        ratio = f"x {real / known:.3g}" if known else "nonzero"
        differences.append(f"{symbol} of the motor {ratio} the model's ({real:.4g} against "
                           f"{known:.4g})")
    if (plant.saturation is None) != (model.saturation is None):
        differences.append("the motor saturates, the model not" if model.saturation is None
                           else "the model saturates, the motor not")
    return differences


def _rpm(value: float) -> str:
    return f"{value:+.0f} rpm"


def observed(result: DriveResult) -> str | None:
    """What failed the reference, where and when (rows counted from 1): the true speed
    against the reference, and the speed estimate against the true speed; None when the
    run did not fail it."""
    if not result.failed_reference:
        return None
    t, speed = result.time, result.speed_rpm
    reference, estimate = result.speed_reference_rpm, result.estimated_speed_rpm

    def at(row: int) -> str:
        return (f"the reference was {_rpm(reference[row])}, the true speed "
                f"{_rpm(speed[row])} and the estimate {_rpm(estimate[row])}")

    if result.tripped:
        if not len(t):
            return str(result.fault)
        text = f"{result.fault}; in the last row {at(len(t) - 1)}"
    elif result.runaway:
        limit = result.runaway_limit_rpm
        row = observed_row(result)
        peak = int(np.nanargmax(np.abs(speed)))
        text = (f"the motor ran away: the true speed passed {math.copysign(limit, speed[row]):+.0f}"
                f" rpm ({RUNAWAY_SPEED_FACTOR:g} x the largest reference) at t = {t[row]:.4g} s "
                f"(row {row + 1}, rows counted from 1), where {at(row)}; it peaked at "
                f"{_rpm(speed[peak])} at t = {t[peak]:.4g} s")
    else:
        start = int(len(t) * (1.0 - FINAL_WINDOW_FRACTION))
        window = slice(start, None)
        text = (f"the true speed ended {result.final_speed_error_rpm:.0f} rpm from its "
                f"reference (mean distance over the last {FINAL_WINDOW_FRACTION:.0%} of the "
                f"run, t = {t[start]:.4g} - {t[-1]:.4g} s), more than "
                f"{result.tracking_limit_rpm:.0f} rpm: a stall, or the load drove it; means "
                f"there: reference {_rpm(np.mean(reference[window]))}, true speed "
                f"{_rpm(np.mean(speed[window]))}, estimate {_rpm(np.mean(estimate[window]))}")
    row = departure(result)
    band = departure_band_rpm(result)
    if row is None:
        text += (f"; the speed estimate stayed within {band:.0f} rpm of the true speed "
                 "throughout (the estimator followed the motor)")
    else:
        text += (f"; the speed estimate first left the true speed by more than {band:.0f} rpm "
                 f"at t = {t[row]:.4g} s (row {row + 1}: estimate {_rpm(estimate[row])}, true "
                 f"{_rpm(speed[row])})")
    return text


def likely_causes(result: DriveResult, plant_motor: MotorParameters,
                  model_motor: MotorParameters | None = None,
                  plant_initial_speed_rpm: float = 0.0) -> list[str]:
    """What in this run's settings and traces can make the drive lose its reference, most
    likely first.

    In this order, each when the run has it: the inverter's dead time uncompensated; the
    current sensors' offsets uncalibrated; a model of the motor that differs from the
    motor (:func:`model_differences`); a motor already turning when the estimator starts
    at standstill; a load above the torque limit; a failure near zero stator frequency
    (below :data:`LOW_SPEED_FRACTION` of rated speed); then, always last for an estimator
    that closes the loop, its tuning.

    Parameters
    ----------
    result : DriveResult
        The run.
    plant_motor : MotorParameters
        The motor that ran.
    model_motor : MotorParameters, optional
        The motor the controller and the estimator were set up for (default: the plant).
    plant_initial_speed_rpm : float
        The motor's speed at t = 0, rpm (a flying start).

    Returns
    -------
    list of str
        The causes, each naming the setting that removes it.
    """
    config = result.config
    inverter, sensing, limits = config.inverter, config.sensing, config.limits
    model_motor = plant_motor if model_motor is None else model_motor
    name = config.estimator.name
    spec = estimator_spec(name)
    closes_loop = sensing.sensorless
    causes = []
    if inverter.model != "averaged" and inverter.dead_time > 0 \
            and not inverter.dead_time_compensation:
        fed = (f"the estimator ({name}) is given the {sensing.estimator_voltage} voltage, "
               "which the motor does not get (drive.inverter.dead_time_compensation = true"
               + (", drive.sensing.estimator_voltage = \"reconstructed\")"
                  if sensing.estimator_voltage == "commanded" else ")"))
        causes.append(f"the inverter's dead time of {inverter.dead_time * 1e6:.3g} us, not "
                      f"compensated: {fed}")
    if any(sensing.adc_offset) and sensing.offset_calibration_samples == 0:
        causes.append(f"the current sensors' offsets {sensing.adc_offset} A, not "
                      "calibrated (drive.sensing.offset_calibration_samples)")
    differences = model_differences(plant_motor, model_motor)
    if differences:
        who = f"the controller's and the estimator's ({name})" if closes_loop \
            else "the controller's"
        causes.append(f"{who} model of the motor differs from the motor: "
                      + "; ".join(differences)
                      + " (detuned, or a warm motor: imekf identify gives a motor file)")
    if plant_initial_speed_rpm and closes_loop:
        causes.append(f"the motor was turning at {plant_initial_speed_rpm:+.0f} rpm at t = 0 "
                      f"while the estimator ({name}) started at standstill (a flying start)")
    if limits.torque_limit is not None and len(result.load_torque) \
            and float(np.max(np.abs(result.load_torque))) > limits.torque_limit:
        causes.append(f"a load of up to {np.max(np.abs(result.load_torque)):.3g} N m, above "
                      f"the drive's torque limit of {limits.torque_limit:.3g} N m "
                      "(drive.limits.torque_limit)")
    if closes_loop and not spec.needs_true_speed and plant_motor.has_nameplate \
            and len(result.time):
        reference = abs(float(result.speed_reference_rpm[observed_row(result)]))
        if reference < LOW_SPEED_FRACTION * plant_motor.rated.speed:
            causes.append(f"operation near zero stator frequency (a reference of "
                          f"{reference:.0f} rpm where the failure was seen, below "
                          f"{LOW_SPEED_FRACTION:.0%} of rated speed), where a sensorless "
                          "estimator hardly observes the speed")
    if closes_loop:
        settings = ("its Q, R and P0 (the scenario's [ekf] table, imekf tune)"
                    if spec.covariance_size else
                    "its settings (the scenario's [estimator] table)")
        causes.append(f"the tuning of the estimator ({name}): {settings}")
    return causes


def failure_message(result: DriveResult, plant_motor: MotorParameters,
                    model_motor: MotorParameters | None = None,
                    plant_initial_speed_rpm: float = 0.0) -> str | None:
    """:func:`observed`, then the numbered :func:`likely_causes` (parameters as there);
    None when the run did not fail its reference."""
    text = observed(result)
    if text is None:
        return None
    causes = likely_causes(result, plant_motor, model_motor, plant_initial_speed_rpm)
    if not causes:
        return text
    return text + "; likely causes, most likely first: " + "; ".join(
        f"({k}) {cause}" for k, cause in enumerate(causes, start=1))
