"""What a failed run says: what was observed (true speed against the reference, the
estimate against the true speed, where and when) and the likely causes from its own
settings, most likely first."""

import dataclasses

import numpy as np
import pytest
from drive_results import made_result

from imekf.metrics.failure import (
    departure,
    departure_band_rpm,
    failure_message,
    likely_causes,
    model_differences,
    observed,
)
from imekf.simulation.drive import DriveConfig, DriveResult

T = 1e-3  # s
N = 2_000  # 2 s
MOVING = 400  # the reference leaves zero at 0.4 s


def made_run(speed, estimate, reference=None, config=None, load=0.0, **fields) -> DriveResult:
    """A run of N rows from the given speeds (rpm); every other array zero."""
    given = {"time": np.arange(N) * T, "speed_rpm": np.asarray(speed, dtype=float),
             "estimated_speed_rpm": np.asarray(estimate, dtype=float),
             "speed_reference_rpm": (np.where(np.arange(N) >= MOVING, 1000.0, 0.0)
                                     if reference is None else np.asarray(reference, float)),
             "load_torque": np.full(N, load), "config": config or DriveConfig(sample_period=T)}
    return dataclasses.replace(made_result(N, given), **fields)


def backwards_runaway(config=None, estimate=None) -> DriveResult:
    """The true speed falls from 0 at 0.4 s by 4 rpm per ms (beyond -1500 rpm, the limit of
    a 1000 rpm reference, from 0.776 s); the estimate follows it to 0.5 s, then says
    +1000 rpm."""
    k = np.arange(N)
    speed = np.where(k >= MOVING, -4.0 * (k - MOVING), 0.0)
    if estimate is None:
        estimate = np.where(k >= 500, 1000.0, speed)
    return made_run(speed, estimate, config=config)


def test_a_runaway_is_told_with_the_reference_the_estimate_and_when(loaded_motor):
    run = backwards_runaway()
    assert run.runaway and run.runaway_limit_rpm == pytest.approx(1500.0)
    text = observed(run)
    assert text.startswith("the motor ran away: the true speed passed -1500 rpm")
    # -4 * 375 = -1500 at 0.775 s is not beyond the limit; -1504 at 0.776 s is
    assert "at t = 0.776 s (row 777, rows counted from 1)" in text
    assert "the reference was +1000 rpm, the true speed -1504 rpm and the estimate +1000 rpm" \
        in text
    assert "peaked at -6396 rpm at t = 1.999 s" in text
    # the band: 10 % of the largest reference, 100 rpm; the estimate leaves the truth at 0.5 s
    assert departure_band_rpm(run) == pytest.approx(100.0)
    assert departure(run) == 500
    assert "first left the true speed by more than 100 rpm at t = 0.5 s (row 501: estimate " \
           "+1000 rpm, true -400 rpm)" in text


def test_an_estimate_that_followed_the_motor_is_said_so():
    run = backwards_runaway(estimate=backwards_runaway().speed_rpm + 20.0)
    assert departure(run) is None
    assert "stayed within 100 rpm of the true speed throughout" in observed(run)


def test_the_magnetising_time_does_not_count_as_a_departure():
    """Before the reference leaves zero an estimate may wander (no flux yet, no speed
    used); the departure is looked for from the first non-zero reference on."""
    speed = np.zeros(N)
    estimate = np.where(np.arange(N) < MOVING, 500.0, 0.0)
    assert departure(made_run(speed, estimate)) is None


def test_a_stall_is_told_with_the_final_means():
    speed = np.where(np.arange(N) >= 1500, 50.0, 0.0)
    run = made_run(speed, speed - 90.0)
    assert run.failed_reference and not run.runaway
    text = observed(run)
    assert text.startswith("the true speed ended 950 rpm from its reference (mean distance "
                           "over the last 10% of the run, t = 1.8 - 1.999 s), more than 500 rpm")
    assert "reference +1000 rpm, true speed +50 rpm, estimate -40 rpm" in text


def test_a_trip_is_told_with_the_last_row():
    k = np.arange(N)
    run = made_run(np.where(k >= MOVING, 10.0, 0.0), np.where(k >= MOVING, 900.0, 0.0),
                   fault="overspeed trip at row 2000")
    text = observed(run)
    assert text.startswith("overspeed trip at row 2000; in the last row the reference was "
                           "+1000 rpm, the true speed +10 rpm and the estimate +900 rpm")


def test_a_run_that_met_its_reference_has_no_message(loaded_motor):
    speed = np.where(np.arange(N) >= MOVING, 1000.0, 0.0)
    run = made_run(speed, speed)
    assert observed(run) is None and failure_message(run, loaded_motor) is None


@pytest.mark.parametrize("changes, first", [
    pytest.param({"inverter.model": "switched", "inverter.dead_time": 2e-6},
                 "the inverter's dead time of 2 us, not compensated: the estimator (ekf) is "
                 "given the commanded voltage", id="dead-time"),
    pytest.param({"sensing.adc_offset": (0.02, 0.0)}, "offsets (0.02, 0.0) A, not calibrated",
                 id="sensor-offsets"),
    pytest.param({"limits.torque_limit": 1.0}, "above the drive's torque limit of 1 N m",
                 id="load-above-the-limit"),
])
def test_the_first_cause_follows_the_settings(loaded_motor, changes, first):
    """One thing wrong in the settings: it comes first, the tuning last, and the model is
    not blamed when it is the motor's own."""
    config = DriveConfig(sample_period=T).with_settings(changes)
    run = dataclasses.replace(backwards_runaway(config), load_torque=np.full(N, 5.0))
    causes = likely_causes(run, loaded_motor)
    assert first in causes[0]
    assert len(causes) == 2 and causes[-1].startswith("the tuning of the estimator (ekf): its "
                                                      "Q, R and P0")
    assert not any("model of the motor" in c for c in causes)


def test_dead_time_compensated_or_none_is_no_cause(loaded_motor):
    for changes in ({"inverter.model": "switched", "inverter.dead_time": 2e-6,
                     "inverter.dead_time_compensation": True},
                    {"inverter.model": "switched", "inverter.dead_time": 0.0}):
        run = backwards_runaway(DriveConfig(sample_period=T).with_settings(changes))
        assert not any("dead time" in c for c in likely_causes(run, loaded_motor))


def test_the_causes_come_in_their_order(loaded_motor):
    """Dead time, offsets, the model, a flying start, the torque limit, a low reference,
    the tuning: each when the run has it."""
    config = DriveConfig(sample_period=T).with_settings({
        "inverter.model": "switched", "inverter.dead_time": 2e-6,
        "sensing.adc_offset": (0.02, -0.015), "limits.torque_limit": 1.0})
    k = np.arange(N)
    reference = np.where(k >= MOVING, 30.0, 0.0)  # 2 % of rated speed
    run = made_run(np.full(N, -100.0), np.zeros(N), reference=reference, config=config,
                   load=5.0)
    model = loaded_motor.with_changes(stator_resistance=5 * loaded_motor.stator_resistance)
    causes = likely_causes(run, loaded_motor, model, plant_initial_speed_rpm=600.0)
    assert [c.split(" ")[1] for c in causes] == [
        "inverter's", "current", "controller's", "motor", "load", "near", "tuning"]
    assert "R_s of the motor x 0.2 the model's" in causes[2]
    assert "+600 rpm at t = 0" in causes[3]
    assert "a reference of 30 rpm where the failure was seen" in causes[5]


def test_a_model_of_the_motor_is_blamed_by_what_differs(loaded_motor):
    m = loaded_motor
    model = m.with_changes(stator_resistance=5 * m.stator_resistance,
                           rotor_resistance=0.2 * m.rotor_resistance)
    differences = model_differences(m, model)
    assert differences == [
        f"R_s of the motor x 0.2 the model's ({m.stator_resistance:.4g} against "
        f"{5 * m.stator_resistance:.4g})",
        f"R_r of the motor x 5 the model's ({m.rotor_resistance:.4g} against "
        f"{0.2 * m.rotor_resistance:.4g})"]
    assert model_differences(m, m) == []
    message = failure_message(backwards_runaway(), m, model)
    assert "likely causes, most likely first: (1) the controller's and the estimator's (ekf) " \
           "model of the motor differs from the motor: R_s of the motor x 0.2" in message
    assert "(2) the tuning of the estimator (ekf)" in message


def test_a_sensored_drive_blames_the_controller_and_not_the_estimator(loaded_motor):
    config = DriveConfig(sample_period=T).with_changes(sensing={"sensorless": False})
    model = loaded_motor.with_changes(rotor_resistance=2 * loaded_motor.rotor_resistance)
    causes = likely_causes(backwards_runaway(config), loaded_motor, model)
    assert len(causes) == 1 and causes[0].startswith("the controller's model of the motor")


def test_an_estimator_without_a_covariance_is_tuned_by_its_settings(loaded_motor):
    config = DriveConfig(sample_period=T).with_changes(estimator={"name": "mras"})
    causes = likely_causes(backwards_runaway(config), loaded_motor)
    assert causes == ["the tuning of the estimator (mras): its settings (the scenario's "
                      "[estimator] table)"]
