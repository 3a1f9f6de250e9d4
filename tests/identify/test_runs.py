"""The identification runs log what the plant did, in the log format's timing; their
levels, steps and ADC codes are what the documentation says, by hand."""

import math

import numpy as np
import pytest

from imekf.identify import runs
from imekf.identify.running import _simulate
from imekf.motor.motor_file import load_motor
from imekf.motor.plant import simulate_open_loop
from imekf.simulation.drive import DriveConfig
from imekf.simulation.drive_config import SensingConfig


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
                           config=DriveConfig(sensing=SensingConfig(current_noise=0.0,
                                                                    adc_bits=None)))
    replay = simulate_open_loop(motor, log.stator_voltage, log.sample_period)
    np.testing.assert_allclose(replay.stator_current[:-1], log.stator_current, atol=1e-6)


def test_dc_levels_settle_at_their_reference_and_at_ohms_law(motor):
    """No dead time, no noise, no ADC: each level settles at level x rated peak current
    along phase a (alpha), with u = R_s i once the rotor flux has settled (at standstill
    no EMF is left), as the steady state of the stator equation says."""
    peak = math.sqrt(2.0) * motor.rated.current
    log = runs.dc_test_log(motor, levels=(0.4, 0.8), hold=0.8, current_noise=0.0,
                           adc_bits=None)
    assert log.time.size == 2 * 8000 and log.sample_period == 1e-4
    for j, level in enumerate((0.4, 0.8)):
        tail = slice((j + 1) * 8000 - 200, (j + 1) * 8000)
        i, u = log.stator_current[tail], log.stator_voltage[tail]
        np.testing.assert_allclose(i[:, 0], level * peak, rtol=1e-4)
        np.testing.assert_allclose(i[:, 1], 0.0, atol=1e-9)
        np.testing.assert_allclose(u[:, 0] / i[:, 0], motor.stator_resistance, rtol=2e-3)
    # a given test current is the high level (1.0 / DEFAULT_TEST_CURRENT x it at level 1)
    log = runs.dc_test_log(motor, levels=(1.0,), hold=0.3, test_current=4.0,
                           current_noise=0.0, adc_bits=None)
    assert log.stator_current[-1, 0] == pytest.approx(4.0 / runs.DEFAULT_TEST_CURRENT,
                                                      rel=1e-3)


def test_standstill_steps_alternate_with_log_uniform_dwells():
    """The steps alternate high, low, high ... (starting with a step from zero to high),
    each held a dwell time between the two bounds, the dwells' logarithms uniform."""
    T, current = 1e-4, 5.0
    ref = runs.standstill_reference(400_000, T, current, levels=(0.3, 1.0),
                                    dwells=(0.001, 0.02), seed=3)
    assert ref.shape == (400_000, 2) and np.all(ref[:, 1] == 0.0)
    a = ref[:, 0]
    edges = np.flatnonzero(np.diff(a)) + 1
    starts = np.concatenate(([0], edges))
    values = a[starts]
    assert values[0] == 1.0 * current
    assert set(values[0::2]) == {1.0 * current} and set(values[1::2]) == {0.3 * current}
    lengths = np.diff(np.concatenate((starts, [a.size])))[:-1] * T  # the last is cut short
    assert lengths.min() >= 0.001 - T / 2 and lengths.max() <= 0.02 + T / 2
    logs = np.log(lengths)
    # uniform on [ln 0.001, ln 0.02]: mean at the middle, sd (ln 20) / sqrt(12)
    mid, sd = math.log(math.sqrt(0.001 * 0.02)), math.log(20.0) / math.sqrt(12.0)
    assert abs(np.mean(logs) - mid) < 4 * sd / math.sqrt(logs.size)
    assert np.std(logs) == pytest.approx(sd, rel=0.05)
    # the test's duration and current: n rows of the sample period, the high level x current
    log = runs.standstill_test_log(load_motor("motulator-2.2kw"), duration=0.25,
                                   test_current=3.0, current_noise=0.0, adc_bits=None)
    assert log.time.size == 2500 and log.time[-1] == pytest.approx(0.2499)


def test_the_adc_quantises_to_its_documented_step(motor):
    """12 bits over +-2.5 x rated peak current: the logged phase-a current (alpha) is a
    whole number of codes of 5 x peak / 4096 A, and so is phase b's."""
    lsb = 2 * 2.5 * math.sqrt(2.0) * motor.rated.current / 4096
    ref = np.zeros((600, 2))
    ref[100:, 0] = 3.3
    ref[300:, 1] = -1.7
    log = runs.current_controlled_log(motor, ref, current_noise=0.0, adc_bits=12)
    a = log.stator_current[:, 0]
    b = -0.5 * a + math.sqrt(3.0) / 2.0 * log.stator_current[:, 1]  # inverse Clarke
    np.testing.assert_allclose(a / lsb, np.round(a / lsb), atol=1e-6)
    np.testing.assert_allclose(b / lsb, np.round(b / lsb), atol=1e-6)
    # and it follows the reference (the steps of 3.3 A and -1.7 A) to within a code
    assert abs(np.mean(a[-50:]) - 3.3) < lsb
    assert abs(np.mean(log.stator_current[-50:, 1]) + 1.7) < 2 * lsb
    exact = runs.current_controlled_log(motor, ref, current_noise=0.0, adc_bits=None)
    assert not np.allclose(exact.stator_current[:, 0] / lsb,
                           np.round(exact.stator_current[:, 0] / lsb), atol=1e-6)


def test_running_log_steps_the_load_at_60_percent(motor):
    """Start-up to 0.8 x rated speed, then 0.8 x rated torque at 60 % of the run (1.8 s of
    3 s): the measured speed dips after the step and the drive brings it back."""
    log = runs.running_log(motor)
    speed, t = log.measured_speed_rpm, log.time
    target = 0.8 * motor.rated.speed
    assert np.mean(speed[(t > 1.6) & (t < 1.79)]) == pytest.approx(target, rel=0.005)
    assert speed[(t > 1.8) & (t < 2.2)].min() < target - 5.0
    assert speed[(t > 1.75) & (t < 1.8)].min() > target - 2.0  # no dip before the step
    assert np.mean(speed[t > 2.8]) == pytest.approx(target, rel=0.005)


def test_compiled_loops_run_as_plain_python(motor):
    ref = runs.standstill_reference(300, 1e-4, 5.0)
    noise = np.zeros((300, 2))
    outputs = []
    for fn in (runs._current_controlled, runs._current_controlled.py_func):
        v, c = np.zeros((300, 2)), np.zeros((300, 2))
        fn(motor.pack(), ref, 1e-4, 566.0, 2e-6, 0.21, 1.0, 0.1, 40.0, 7000.0, noise, 0.0, 0.0,
           0.0, 5, v, c)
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


def test_the_adc_clips_at_its_end_codes(motor):
    """A 12-bit ADC has codes -2048 .. 2047 of 5 x peak / 4096 A each: a current beyond the
    range reads as the end code (the controller, blind to it, pushes on)."""
    lsb = 2 * 2.5 * math.sqrt(2.0) * motor.rated.current / 4096
    for sign, code in ((1.0, 2047), (-1.0, -2048)):
        ref = np.zeros((400, 2))
        ref[50:, 0] = sign * 3.0 * 2.5 * math.sqrt(2.0) * motor.rated.current
        log = runs.current_controlled_log(motor, ref, current_noise=0.0, adc_bits=12)
        a = log.stator_current[:, 0]
        assert (a.max() if sign > 0 else a.min()) == pytest.approx(code * lsb, rel=1e-12)


def test_the_default_steps_are_seeded():
    """The single-axis test's steps are the same every run (seed 1), another seed others."""
    a = runs.standstill_reference(20_000, 1e-4, 5.0)
    np.testing.assert_array_equal(a, runs.standstill_reference(20_000, 1e-4, 5.0, seed=1))
    assert not np.array_equal(a, runs.standstill_reference(20_000, 1e-4, 5.0, seed=2))
