"""The speed process noise that follows the commanded acceleration: the scheduled
density against its formula and against the bandwidth it is derived from, the workspace
it lives in, the settings' validation, and a log (no reference) left unchanged."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imekf.errors import ImekfError, ParameterError
from imekf.estimators.config_file import ekf_config_from_mapping
from imekf.estimators.ekf import EkfConfig, speed_bandwidth
from imekf.estimators.record import run_estimator
from imekf.estimators.registry import EstimatorSettings, make_workspace
from imekf.estimators.speed_noise import (
    S_ACCELERATION,
    S_BASE,
    S_ETA,
    S_FLUX_FLOOR,
    S_LAG,
    schedule_speed_noise,
    scheduled_speed_noise,
)
from imekf.motor.motor_file import load_motor

MOTOR = load_motor("paper-2.2kw")


def eta_written_out(motor):
    ls, lr, lm = motor.stator_inductance, motor.rotor_inductance, motor.magnetizing_inductance
    return lm / ((1.0 - lm**2 / (ls * lr)) * ls * lr)  # not from motor/model.py


@settings(max_examples=200, deadline=None)
@given(base=st.floats(1e-3, 1e3), q_i=st.floats(1e-4, 1e2), a=st.floats(-1e5, 1e5),
       flux=st.floats(0.0, 2.0), lag=st.floats(1e-3, 1e2), floor=st.floats(1e-3, 1.0))
def test_the_schedule_is_its_formula(base, q_i, a, flux, lag, floor):
    eta = eta_written_out(MOTOR)
    got = scheduled_speed_noise(base, q_i, a, flux, eta, lag, floor)
    wanted = q_i * (abs(a) / (eta * max(flux, floor) * lag)) ** 2
    assert got == pytest.approx(max(base, wanted), rel=1e-12)
    assert got >= base
    if wanted <= base:
        assert got == base  # the very number: a constant-Q filter stays bit for bit


@pytest.mark.parametrize("flux", [0.1, 0.4, 0.82])
def test_the_scheduled_density_gives_the_lag_budget(flux):
    """At the scheduled q_w the bandwidth eta psi sqrt(q_w / q_i) makes the ramp lag
    a / bandwidth equal to the budget (the relation the rule is solved from)."""
    config = EkfConfig()
    lag = MOTOR.electrical_from_rpm(config.ramp_lag_budget_rpm)
    a = MOTOR.electrical_from_rpm(1500.0)  # 1500 rpm/s, electrical rad/s^2
    q_w = scheduled_speed_noise(config.process_noise_speed_density,
                                config.process_noise_current_density, a, flux,
                                eta_written_out(MOTOR), lag, config.ramp_flux_floor)
    assert q_w > config.process_noise_speed_density
    bandwidth = speed_bandwidth(MOTOR, flux, config.with_changes(
        process_noise_speed_density=q_w))
    assert a / bandwidth == pytest.approx(lag, rel=1e-9)


def test_the_flux_floor_bounds_it_at_zero_flux():
    args = (2500.0, 4.0, 300.0)
    eta = eta_written_out(MOTOR)
    at_zero = scheduled_speed_noise(*args, 0.0, eta, 0.4, 0.05)
    assert math.isfinite(at_zero)
    assert at_zero == scheduled_speed_noise(*args, 0.05, eta, 0.4, 0.05)


def test_the_workspace_carries_the_rule_for_the_random_walk_estimators_only():
    config = EkfConfig(sample_period=125e-6)
    for name, on in (("ekf", True), ("ekf-rr-sensorless", True), ("ekf-load", False),
                     ("ekf-rr", False), ("mras", False)):
        ws = make_workspace(name, config, EstimatorSettings(), MOTOR, np.zeros(5))
        assert ws.schedule[S_BASE] == ws.process_noise[4, 4]
        assert (ws.schedule[S_LAG] > 0) == on, name
    ws = make_workspace("ekf", config, EstimatorSettings(), MOTOR, np.zeros(5))
    assert ws.schedule[S_LAG] == pytest.approx(config.ramp_lag_budget_rpm * 2 * math.pi
                                               * MOTOR.pole_pairs / 60, rel=1e-12)
    assert ws.schedule[S_ETA] == pytest.approx(eta_written_out(MOTOR), rel=1e-12)
    assert ws.schedule[S_FLUX_FLOOR] == config.ramp_flux_floor
    off = make_workspace("ekf", config.with_changes(speed_noise_follows_acceleration=False),
                         EstimatorSettings(), MOTOR, np.zeros(5))
    assert off.schedule[S_LAG] == 0.0

    # one step's Q: raised by an acceleration, back to the very base number without
    ws.state[2], ws.state[3] = 0.3, 0.4  # |psi| = 0.5 Wb
    base = ws.process_noise[4, 4]
    ws.schedule[S_ACCELERATION] = -400.0
    schedule_speed_noise(ws.schedule, ws.process_noise, ws.state)
    assert ws.process_noise[4, 4] == pytest.approx(
        ws.process_noise[0, 0] * (400.0 / (ws.schedule[S_ETA] * 0.5 * ws.schedule[S_LAG])) ** 2)
    ws.schedule[S_ACCELERATION] = 0.0
    schedule_speed_noise(ws.schedule, ws.process_noise, ws.state)
    assert ws.process_noise[4, 4] == base
    off.schedule[S_ACCELERATION] = 400.0  # off: never touched
    schedule_speed_noise(off.schedule, off.process_noise, off.state)
    assert off.process_noise[4, 4] == base


def test_a_log_has_no_reference_so_its_estimate_does_not_change():
    rng = np.random.default_rng(3)
    n = 2000
    t = np.arange(n) * 1e-4
    voltage = np.column_stack([200 * np.cos(100 * t), 200 * np.sin(100 * t)])
    current = np.column_stack([3 * np.cos(100 * t - 0.5), 3 * np.sin(100 * t - 0.5)])
    current = current + 0.02 * rng.standard_normal((n, 2))
    on = run_estimator(MOTOR, voltage, current, "ekf", EkfConfig(sample_period=1e-4))
    off = run_estimator(MOTOR, voltage, current, "ekf", EkfConfig(
        sample_period=1e-4, speed_noise_follows_acceleration=False))
    assert np.array_equal(on.electrical_speed, off.electrical_speed)
    assert np.array_equal(on.covariance_diagonal, off.covariance_diagonal)


@pytest.mark.parametrize("key, value, message", [
    ("ramp_lag_budget_rpm", 0.0, "ramp_lag_budget_rpm must be in 0.01 .. 1000 rpm, got 0.0"),
    ("ramp_lag_budget_rpm", -2.0, "ramp_lag_budget_rpm must be in 0.01 .. 1000 rpm"),
    ("ramp_flux_floor", 50.0, "ramp_flux_floor must be in 0.0001 .. 10 Wb, got 50.0"),
    ("speed_noise_follows_acceleration", 1, "must be true or false, got 1"),
])
def test_bad_settings_name_the_key_the_value_and_the_range(key, value, message):
    with pytest.raises(ParameterError, match=message.replace(".", r"\.")):
        EkfConfig(**{key: value})
    with pytest.raises(ImekfError, match=r"f\.toml \[ekf\]: .*" + key):
        ekf_config_from_mapping({key: value}, "f.toml [ekf]")
