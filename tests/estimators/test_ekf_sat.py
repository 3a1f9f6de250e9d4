"""The saturation-aware EKF (``ekf-sat``): its model against the matrix exponential of the
saturated machine, its Jacobian against central differences, and the paper's EKF when the
motor has no curve."""

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st
from sim_data import loaded_steady_state_log

from imekf.estimators.ekf import EkfConfig
from imekf.estimators.filter_model import ZOH, filter_constants
from imekf.estimators.reference import continuous_matrices
from imekf.estimators.registry import REGISTRY, EstimatorSettings, estimator_step, make_workspace
from imekf.estimators.saturation import saturated_predict
from imekf.motor.motor_file import load_motor

MOTOR = load_motor("motulator-2.2kw-saturated")
PARAMS = MOTOR.pack()
T = 1e-4
states = st.tuples(st.floats(-15, 15), st.floats(-15, 15), st.floats(-1.3, 1.3),
                   st.floats(-1.3, 1.3), st.floats(-600, 600))
voltages = st.tuples(st.floats(-300, 300), st.floats(-300, 300))


def _predict(x, u, params=PARAMS):
    x_pred, F = np.zeros(5), np.zeros((5, 5))
    saturated_predict(np.array(x, dtype=float), u[0], u[1], params, T, x_pred, F, np.zeros(14))
    return x_pred, F


@settings(max_examples=30, deadline=None)
@given(states, voltages)
def test_prediction_is_the_exponential_of_the_saturated_machine(x, u):
    """x~ = exp(A_c T) x + int exp(A_c s) ds B_c u for the linear machine at
    L_M(|psi^|) (reference.py's own A_c, scipy's expm of the augmented matrix)."""
    flux = np.hypot(x[2], x[3])
    lm = MOTOR.saturation.inductance(flux)
    leakage = MOTOR.stator_inductance - MOTOR.magnetizing_inductance
    at = MOTOR.with_changes(saturation=None, magnetizing_inductance=lm, rotor_inductance=lm,
                            stator_inductance=leakage + lm)
    A_c, B_c = continuous_matrices(at, x[4])
    augmented = np.zeros((6, 6))
    augmented[:4, :4] = A_c
    augmented[:4, 4:] = B_c
    E = scipy.linalg.expm(augmented * T)
    expected = E[:4, :4] @ np.array(x[:4]) + E[:4, 4:] @ np.array(u)
    x_pred, _ = _predict(x, u)
    np.testing.assert_allclose(x_pred[:4], expected, rtol=1e-9, atol=1e-9)
    assert x_pred[4] == x[4]


@settings(max_examples=40, deadline=None)
@given(states, voltages)
def test_jacobian_equals_central_differences(x, u):
    x = np.array(x)
    _, F = _predict(x, u)
    J = np.zeros((5, 5))
    for j in range(5):
        h = 1e-5 * max(1.0, abs(x[j]))
        up, down = x.copy(), x.copy()
        up[j] += h
        down[j] -= h
        J[:, j] = (_predict(up, u)[0] - _predict(down, u)[0]) / (2 * h)
    scale = np.maximum(np.abs(F), 1e-3 * np.abs(F).max(axis=1, keepdims=True))
    np.testing.assert_array_less(np.abs(J - F), 1e-4 * scale + 1e-9)


def test_the_chain_rule_term_matters():
    """Above the knee the flux columns differ from the constant-L Jacobian: the
    finite-difference test above would catch a Jacobian without the curve's slope."""
    x = (3.0, -1.0, 1.0, 0.2, 300.0)
    _, F = _predict(x, (200.0, 50.0))
    local = np.zeros(14)
    from imekf.motor.model import saturated_parameters
    saturated_parameters(np.hypot(1.0, 0.2), PARAMS, local)
    from imekf.estimators.filter_model import model
    _, rows = model(ZOH, x, 200.0, 50.0, filter_constants(local, T), T)
    frozen = np.array(rows).reshape(4, 5)
    assert np.abs(F[:4, 2:4] - frozen[:, 2:4]).max() > 1e-3 * np.abs(frozen[:, 2:4]).max()


def test_without_a_curve_it_is_the_papers_ekf():
    motor = load_motor("motulator-2.2kw")
    params = motor.pack()
    voltage, current, truth = loaded_steady_state_log(motor, 7.0, 0.3)
    config = EkfConfig(sample_period=T)
    initial = truth[0]
    constants = filter_constants(params, T)
    out = {}
    for name in ("ekf", "ekf-sat"):
        ws = make_workspace(name, config, EstimatorSettings(), motor, initial)
        states = []
        for k in range(1, len(voltage)):
            status = estimator_step(REGISTRY[name].code, ws, *voltage[k - 1], *current[k],
                                    0.0, params, constants, T, ZOH)
            assert status == 0
            states.append(ws.state[:5].copy())
        out[name] = np.array(states)
    np.testing.assert_allclose(out["ekf-sat"], out["ekf"], rtol=1e-7, atol=1e-7)


def test_registered():
    spec = REGISTRY["ekf-sat"]
    assert spec.covariance_size == 5 and not spec.needs_true_speed
    assert spec.state_size == 5


@pytest.mark.parametrize("psi", [0.5, 0.95, 1.1])
def test_prediction_follows_the_curve_not_the_constant(psi):
    """At rated flux the two models agree; away from it they do not."""
    x = (2.0, 0.0, psi, 0.0, 300.0)
    x_pred, _ = _predict(x, (100.0, 20.0))
    constant = MOTOR.with_changes(saturation=None).pack()
    x_lin, _ = _predict(x, (100.0, 20.0), constant)
    gap = abs(x_pred[2] - x_lin[2])
    if psi == 0.95:
        assert gap < 1e-5
    else:
        assert gap > 1e-5


def test_on_a_log_of_the_saturated_motor_only_ekf_sat_is_unbiased():
    """Direct-on-line at 1.1 x rated voltage under half-rated load (the flux above rated):
    ``run_estimator`` (the path of ``imekf estimate --estimator``) over the log."""
    from imekf.estimators.record import run_estimator
    from imekf.motor.plant import simulate_open_loop, sinusoidal_voltage

    rated = MOTOR.rated
    n_settle, n = 15000, 5000
    voltage = sinusoidal_voltage(1.1 * np.sqrt(2) * rated.phase_voltage, rated.frequency,
                                 n_settle + n, T)
    plant = simulate_open_loop(MOTOR, voltage, T, load_torque=0.5 * MOTOR.rated_torque)
    rows = slice(n_settle, n_settle + n)
    truth = plant.states[rows]
    assert np.hypot(*truth[:, 2:4].T).mean() > 1.0  # above the rated 0.948 Wb
    rng = np.random.default_rng(3)
    current = truth[:, :2] + 0.02 * rng.standard_normal((n, 2))
    config = EkfConfig(sample_period=T, initial_state=tuple(truth[0]))
    bias = {}
    for name in ("ekf", "ekf-sat"):
        result = run_estimator(MOTOR, voltage[rows], current, name, config)
        error = MOTOR.rpm_from_electrical(result.electrical_speed[n // 2:] - truth[n // 2:, 4])
        bias[name] = error.mean()
    assert abs(bias["ekf-sat"]) < 2.0
    assert abs(bias["ekf"]) > 10.0
