"""The warm-motor EKFs (``ekf-rs``, ``ekf-rs-rr``): model and Jacobian against the
independent reference model, and the stator resistance found on a log."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from jacobians import assert_matches_central_differences
from sim_data import loaded_steady_state_log

from imekf.estimators import reference
from imekf.estimators.ekf import EkfConfig
from imekf.estimators.filter_model import filter_constants
from imekf.estimators.registry import REGISTRY, EstimatorSettings, make_workspace
from imekf.estimators.variants import EKF_RS, EKF_RS_RR, resistance_predict, variant_step
from imekf.motor.motor_file import load_motor

MOTOR = load_motor("motulator-2.2kw")
T = 1e-4
states7 = st.tuples(st.floats(-15, 15), st.floats(-15, 15), st.floats(-1.2, 1.2),
                    st.floats(-1.2, 1.2), st.floats(-600, 600), st.floats(1.0, 10.0),
                    st.floats(0.5, 8.0))


def _reference_model(x, u):
    """The reference (scipy expm) ZOH model with R_s = x[5], R_r = x[6]: the first 5
    states of the prediction."""
    motor = MOTOR.with_changes(stator_resistance=x[5], rotor_resistance=x[6])
    return reference.f(np.asarray(x[:5]), u, motor, T, "zoh")


@settings(max_examples=25, deadline=None)
@given(states7, st.tuples(st.floats(-300, 300), st.floats(-300, 300)))
def test_resistance_model_and_jacobian_equal_the_reference(x, u):
    x = np.array(x)
    x_pred, F = np.zeros(7), np.zeros((7, 7))
    resistance_predict(x, u[0], u[1], MOTOR.pack(), T, x_pred, F, np.zeros(14), 5, 6)
    expected = _reference_model(x, u)
    np.testing.assert_allclose(x_pred[:5], expected, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(x_pred[5:], x[5:])  # random walks
    assert_matches_central_differences(F, lambda y: _reference_model(y, u), x)


def test_stator_only_model_keeps_the_nominal_rotor_resistance():
    x = np.array([3.0, -2.0, 0.6, 0.5, 250.0, 4.5])
    x_pred, F = np.zeros(7), np.zeros((7, 7))
    resistance_predict(x, 200.0, -100.0, MOTOR.pack(), T, x_pred, F, np.zeros(14), 5, -1)
    full = np.append(x, MOTOR.rotor_resistance)
    np.testing.assert_allclose(x_pred[:5], _reference_model(full, (200.0, -100.0)),
                               rtol=1e-9, atol=1e-9)
    assert not F[:, 6].any() and not F[6].any()


def test_specs_describe_the_extra_states():
    assert REGISTRY["ekf-rs"].state_size == 6 and not REGISTRY["ekf-rs"].needs_true_speed
    spec = REGISTRY["ekf-rs-rr"]
    assert (spec.state_size, spec.covariance_size, spec.needs_true_speed) == (7, 7, False)
    assert [e.key for e in spec.extras][:2] == ["stator_resistance", "rotor_resistance"]
    ws = make_workspace("ekf-rs-rr", EkfConfig(sample_period=T), EstimatorSettings(), MOTOR,
                        np.zeros(5))
    assert ws.state[5] == MOTOR.stator_resistance and ws.state[6] == MOTOR.rotor_resistance


@pytest.mark.parametrize("name, kind", [("ekf-rs", EKF_RS), ("ekf-rs-rr", EKF_RS_RR)])
def test_warm_stator_found_on_a_loaded_log(name, kind):
    """Plant R_s 1.3 x nominal, rated load: in steady state R_s is observable from the
    currents alone (the stator impedance gives R_s and R_r / slip)."""
    warm = MOTOR.with_changes(stator_resistance=1.3 * MOTOR.stator_resistance)
    voltage, current, truth = loaded_steady_state_log(warm, warm.rated_torque, duration=1.5)
    ws = make_workspace(name, EkfConfig(sample_period=T), EstimatorSettings(), MOTOR,
                        truth[0])
    params = MOTOR.pack()
    constants = filter_constants(params, T)
    for k in range(1, len(current)):
        assert variant_step(kind, ws, voltage[k - 1, 0], voltage[k - 1, 1], current[k, 0],
                            current[k, 1], 0.0, params, constants, T) == 0
    assert ws.state[5] == pytest.approx(warm.stator_resistance, rel=0.02)
    if kind == EKF_RS:  # the rotor is nominal: the speed follows
        assert ws.state[4] == pytest.approx(truth[-1, 4], abs=0.005 * MOTOR.rated_electrical_speed)
