"""The identification runs log what the plant did, in the log format's timing."""

import numpy as np
import pytest

from imekf.identify import runs
from imekf.identify.running import _simulate
from imekf.motor.motor_file import load_motor
from imekf.motor.plant import simulate_open_loop
from imekf.simulation.drive import DriveConfig


@pytest.fixture(scope="module")
def motor():
    return load_motor("motulator-2.2kw")


def test_standstill_log_voltage_drives_the_plant_to_the_logged_current(motor):
    """Row k's voltage, held over [t_k, t_k+1), takes the plant from row k's current to
    row k+1's (noise-free, no ADC): the log is in the "applied-from" timing."""
    log = runs.standstill_test_log(motor, duration=0.3, dwells=(0.002, 0.05),
                                   current_noise=0.0, adc_bits=None)
    replay = simulate_open_loop(motor, log.stator_voltage, log.sample_period)
    np.testing.assert_allclose(replay.stator_current[:-1], log.stator_current, atol=1e-9)


def test_drive_log_voltage_is_the_applied_one(motor):
    log = runs.no_load_log(motor, duration=0.8,
                           config=DriveConfig(current_noise=0.0, adc_bits=None))
    replay = simulate_open_loop(motor, log.stator_voltage, log.sample_period)
    np.testing.assert_allclose(replay.stator_current[:-1], log.stator_current, atol=1e-6)


def test_compiled_loops_run_as_plain_python(motor):
    ref = runs.standstill_reference(300, 1e-4, 5.0)
    noise = np.zeros((300, 2))
    outputs = []
    for fn in (runs._current_controlled, runs._current_controlled.py_func):
        v, c = np.zeros((300, 2)), np.zeros((300, 2))
        fn(motor.pack(), ref, 1e-4, 566.0, 2e-6, 40.0, 7000.0, noise, 0.0, 0.0, 0.0, 5, v, c)
        outputs.append(c)
    np.testing.assert_allclose(outputs[0], outputs[1], atol=1e-9)
    volt = np.column_stack((np.full(200, 50.0), np.zeros(200)))
    omega = np.full(200, 100.0)
    sims = []
    for fn in (_simulate, _simulate.py_func):
        out = np.zeros((200, 2))
        fn(volt, omega, np.zeros(2), 0.0, 0.0, 3.7, 2.1, 0.021, 0.224, 1e-4, out)
        sims.append(out)
    np.testing.assert_allclose(sims[0], sims[1], atol=1e-12)


def test_output_error_model_matches_the_plant(motor):
    """The running fit's exact per-period model against the RK4 plant (locked speed)."""
    from imekf.identify.circuit import InverseGamma
    from imekf.motor.plant import sinusoidal_voltage

    T = 1e-4
    v = sinusoidal_voltage(150.0, 30.0, 2000, T)
    omega = 150.0
    plant = simulate_open_loop(motor, v, T, locked_speed=omega)
    ig = InverseGamma.from_motor(motor)
    out = np.zeros((2000, 2))
    _simulate(v, np.full(2000, omega), np.zeros(2), 0.0, 0.0, ig.stator_resistance,
              ig.rotor_resistance, ig.leakage_inductance, ig.magnetizing_inductance, T, out)
    np.testing.assert_allclose(out, plant.stator_current[:-1], atol=1e-6)
