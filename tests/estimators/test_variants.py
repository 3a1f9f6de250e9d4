"""EKF variants and flux-model estimators: Jacobians, open-loop behaviour."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sim_data import loaded_steady_state_log

from imekf.estimators.ekf import EkfConfig
from imekf.estimators.filter_model import filter_constants
from imekf.estimators.flux_models import CURRENT_MODEL, MRAS, flux_model_step
from imekf.estimators.registry import EstimatorSettings, make_workspace
from imekf.estimators.variants import (
    EKF_LOAD,
    EKF_RR,
    load_torque_predict,
    rotor_resistance_predict,
    variant_step,
)
from imekf.motor.motor_file import load_motor

PARAMS = load_motor("motulator-2.2kw").pack()
states6 = st.tuples(st.floats(-15, 15), st.floats(-15, 15), st.floats(-1.2, 1.2),
                    st.floats(-1.2, 1.2), st.floats(-600, 600), st.floats(0.5, 30))


@settings(max_examples=40, deadline=None)
@given(states6, st.tuples(st.floats(-300, 300), st.floats(-300, 300)),
       st.sampled_from(["load", "rr"]))
def test_variant_jacobians_equal_central_differences(x, u, which):
    T = 1e-4

    def fn(x, u_a, u_b, params, T, x_pred, F):
        if which == "load":
            load_torque_predict(x, u_a, u_b, params, filter_constants(params, T), T, x_pred, F)
        else:
            rotor_resistance_predict(x, u_a, u_b, params, T, x_pred, F, np.zeros(14))

    x = np.array(x)
    x_pred, F = np.zeros(6), np.zeros((6, 6))
    fn(x, *u, PARAMS, T, x_pred, F)
    J = np.zeros((6, 6))
    for j in range(6):
        h = 1e-5 * max(1.0, abs(x[j]))
        up, down = x.copy(), x.copy()
        up[j] += h
        down[j] -= h
        f_up, f_down = np.zeros(6), np.zeros(6)
        fn(up, *u, PARAMS, T, f_up, np.zeros((6, 6)))
        fn(down, *u, PARAMS, T, f_down, np.zeros((6, 6)))
        J[:, j] = (f_up - f_down) / (2 * h)
    scale = np.maximum(np.abs(F), 1e-3 * np.abs(F).max(axis=1, keepdims=True))
    np.testing.assert_array_less(np.abs(J - F), 1e-4 * scale + 1e-9)


@pytest.fixture(scope="module")
def hot_log():
    """The real motor's R_r is 1.5 x nominal, at rated load on a sinusoidal supply."""
    nominal = load_motor("motulator-2.2kw")
    hot = nominal.with_changes(rotor_resistance=1.5 * nominal.rotor_resistance)
    voltage, current, truth = loaded_steady_state_log(hot, hot.rated_torque, duration=1.5)
    return nominal, hot, voltage, current, truth


def _run(kind, nominal, voltage, current, truth):
    ekf = EkfConfig()
    name = {EKF_LOAD: "ekf-load", EKF_RR: "ekf-rr"}[kind]
    ws = make_workspace(name, ekf, EstimatorSettings(), nominal, np.zeros(5))
    params = nominal.pack()
    constants = filter_constants(params, 1e-4)
    for k in range(1, len(current)):
        status = variant_step(kind, ws, voltage[k - 1, 0], voltage[k - 1, 1], current[k, 0],
                              current[k, 1], truth[k, 4], params, constants, 1e-4)
        assert status == 0
    return ws.state


def test_rotor_resistance_ekf_with_speed_finds_the_hot_rotor(hot_log):
    nominal, hot, voltage, current, truth = hot_log
    x = _run(EKF_RR, nominal, voltage, current, truth)
    assert x[5] == pytest.approx(hot.rotor_resistance, rel=0.02)


def test_load_torque_ekf_finds_the_load(hot_log):
    nominal, hot, voltage, current, truth = hot_log
    loaded = loaded_steady_state_log(nominal, nominal.rated_torque, duration=1.0)
    x = _run(EKF_LOAD, nominal, *loaded)
    assert x[5] == pytest.approx(nominal.rated_torque, abs=0.02 * nominal.rated_torque)
    assert x[4] == pytest.approx(loaded[2][-1, 4], abs=0.5)


@pytest.mark.parametrize("kind", [MRAS, CURRENT_MODEL])
def test_flux_models_track_the_flux_and_speed(kind):
    motor = load_motor("motulator-2.2kw")
    voltage, current, truth = loaded_steady_state_log(motor, 0.5 * motor.rated_torque,
                                                      duration=1.5)
    x = np.zeros(14)
    x[4] = truth[0, 4] if kind == MRAS else 0.0
    gains = np.array([150.0, 9000.0, 5.0])
    angle_error = []
    for k in range(1, len(current)):
        assert flux_model_step(kind, x, voltage[k - 1, 0], voltage[k - 1, 1], current[k, 0],
                               current[k, 1], truth[k, 4], motor.pack(), 1e-4, gains) == 0
        angle_error.append(math.remainder(math.atan2(x[3], x[2])
                                          - math.atan2(truth[k, 3], truth[k, 2]), 2 * math.pi))
    assert abs(x[4] - truth[-1, 4]) < 0.01 * motor.rated_electrical_speed
    assert np.degrees(np.abs(angle_error[-2000:])).max() < 2.0
