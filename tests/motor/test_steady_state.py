"""The equivalent circuit against the published figures of the shipped motors
(docs/motors.md), and the dynamic model against the equivalent circuit."""

import math

import numpy as np
import pytest

from imekf.motor.plant import simulate_open_loop, sinusoidal_voltage
from imekf.motor.steady_state import (
    breakdown_point,
    consistency_report,
    operating_point,
    operating_point_at_speed,
    slip_for_torque,
)


@pytest.mark.parametrize(
    "speed, current, torque", [(1440, 3.07, 2.18), (1470, 2.88, 3.79)]
)
def test_paper_motor_circuit_table(paper_motor, speed, current, torque):
    op = operating_point_at_speed(paper_motor, speed, phase_voltage=220.0)
    assert op.stator_current_rms == pytest.approx(current, abs=0.015)
    assert op.torque == pytest.approx(torque, abs=0.03)


def test_paper_motor_breakdown_and_no_load(paper_motor):
    b = breakdown_point(paper_motor, phase_voltage=220.0)
    assert b.speed_rpm == pytest.approx(1486, abs=1)
    assert b.torque == pytest.approx(4.98, abs=0.05)
    assert b.stator_current_rms == pytest.approx(2.29, abs=0.015)
    assert operating_point(paper_motor, 0.0, 220.0).stator_current_rms == pytest.approx(
        0.76, abs=0.01
    )


def test_paper_motor_report_warns(paper_motor):
    report = consistency_report(paper_motor)
    assert not report.can_carry_rated_torque
    assert report.at_rated_torque is None
    assert any("cannot carry rated torque" in w for w in report.warnings)


def test_loaded_motor_is_consistent(loaded_motor):
    report = consistency_report(loaded_motor)
    assert report.warnings == ()
    at = report.at_rated_torque
    # docs/motors.md: 14.6 N m at about 1438 rpm, 4.8 A, pf 0.77
    assert at.speed_rpm == pytest.approx(1438, abs=2)
    assert at.stator_current_rms == pytest.approx(4.8, abs=0.05)
    assert at.power_factor == pytest.approx(0.77, abs=0.01)


def test_circuit_power_balance(loaded_motor):
    op = operating_point(loaded_motor, 0.04)
    losses = op.copper_losses
    assert op.input_power == pytest.approx(op.mechanical_power + losses, rel=1e-12)


def test_slip_for_torque_inverts(loaded_motor):
    s = slip_for_torque(loaded_motor, 10.0)
    assert operating_point(loaded_motor, s).torque == pytest.approx(10.0, rel=1e-9)


@pytest.mark.parametrize("motor_name, speed_rpm, duration",
                         [("loaded_motor", 1438.0, 1.5), ("loaded_motor", 900.0, 1.5),
                          ("paper_motor", 1470.0, 12.0)])
def test_locked_speed_matches_equivalent_circuit(request, motor_name, speed_rpm, duration):
    """Dynamic model at a fixed rotor speed settles to the circuit's current and torque."""
    motor = request.getfixturevalue(motor_name)
    T = 50e-6
    n = int(round(duration / T))
    v_phase = motor.rated.phase_voltage
    f = motor.rated.frequency
    voltage = sinusoidal_voltage(math.sqrt(2) * v_phase, f, n, T)
    result = simulate_open_loop(
        motor, voltage, T, locked_speed=motor.electrical_from_rpm(speed_rpm)
    )
    last_cycle = slice(-int(round(1 / f / T)), None)
    amplitude = np.hypot(*result.stator_current[last_cycle].T)
    torque = result.torque[last_cycle].mean()
    expected = operating_point_at_speed(motor, speed_rpm)
    assert amplitude.mean() == pytest.approx(math.sqrt(2) * expected.stator_current_rms, rel=5e-3)
    assert np.ptp(amplitude) / amplitude.mean() < 5e-3  # settled: a circle
    assert torque == pytest.approx(expected.torque, rel=5e-3)
    flux = np.hypot(*result.rotor_flux[last_cycle].T).mean()
    assert flux == pytest.approx(math.sqrt(2) * expected.rotor_flux_rms, rel=5e-3)


@pytest.mark.parametrize("preset", ["paper-2.2kw", "motulator-2.2kw", "simscape-4kw"])
@pytest.mark.parametrize("frequency", [5.0, 50.0, 120.0])
def test_breakdown_closed_form_matches_a_numerical_search(preset, frequency):
    """The closed-form slip of maximum torque against scipy's bounded search of the
    torque of :func:`operating_point` (a reference the closed form did not produce)."""
    from scipy.optimize import minimize_scalar

    from imekf.motor.motor_file import load_motor

    motor = load_motor(preset)
    b = breakdown_point(motor, phase_voltage=100.0, frequency=frequency)
    found = minimize_scalar(
        lambda s: -operating_point(motor, s, 100.0, frequency).torque,
        bounds=(1e-5, 1.0), method="bounded", options={"xatol": 1e-12})
    assert b.slip == pytest.approx(found.x, rel=1e-5)
    assert b.torque == pytest.approx(-found.fun, rel=1e-10)
    for s in (0.99 * b.slip, 1.01 * b.slip):  # a maximum, not just a stationary point
        assert operating_point(motor, s, 100.0, frequency).torque < b.torque
