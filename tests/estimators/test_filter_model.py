"""Filter models against independent references: finite differences, scipy's expm,
and the reference filter (imekf.estimators.reference)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from imekf.estimators import reference
from imekf.estimators.filter_model import euler_predict, zoh_predict
from imekf.motor.model import electrical_derivatives
from imekf.motor.motor_file import load_motor

MOTOR_PARAMETERS = {name: load_motor(name) for name in ("paper-2.2kw", "motulator-2.2kw")}
MOTORS = {name: motor.pack() for name, motor in MOTOR_PARAMETERS.items()}

states = st.tuples(
    st.floats(-20, 20), st.floats(-20, 20), st.floats(-1.5, 1.5), st.floats(-1.5, 1.5),
    st.floats(-700, 700),
)
voltages = st.tuples(st.floats(-400, 400), st.floats(-400, 400))


def _finite_difference_jacobian(fn, x, u, params, T):
    J = np.zeros((5, 5))
    scratch = np.zeros((5, 5))
    for j in range(5):
        h = 1e-6 * max(1.0, abs(x[j]))
        up, down = x.copy(), x.copy()
        up[j] += h
        down[j] -= h
        f_up, f_down = np.zeros(5), np.zeros(5)
        fn(up, *u, params, T, f_up, scratch)
        fn(down, *u, params, T, f_down, scratch)
        J[:, j] = (f_up - f_down) / (2 * h)
    return J


@settings(max_examples=60, deadline=None)
@given(states, voltages, st.sampled_from(sorted(MOTORS)), st.sampled_from([50e-6, 100e-6, 1e-3]),
       st.sampled_from(["euler", "zoh"]))
def test_jacobian_equals_central_differences(x, u, motor, T, which):
    fn = euler_predict if which == "euler" else zoh_predict
    x = np.array(x)
    params = MOTORS[motor]
    x_pred, F = np.zeros(5), np.zeros((5, 5))
    fn(x, *u, params, T, x_pred, F)
    J = _finite_difference_jacobian(fn, x, u, params, T)
    scale = np.maximum(np.abs(F), 1e-3 * np.abs(F).max(axis=1, keepdims=True))
    np.testing.assert_array_less(np.abs(J - F), 2e-5 * scale + 1e-10)


def test_euler_jacobian_is_the_checked_matrix():
    """Spot entries of the Jacobian of docs/model.md (the paper misprints rows 2, 4, 5)."""
    params = MOTORS["motulator-2.2kw"]
    m = load_motor("motulator-2.2kw")
    T = 1e-4
    x = np.array([1.0, 2.0, 0.3, -0.6, 250.0])
    F = np.zeros((5, 5))
    euler_predict(x, 0.0, 0.0, params, T, np.zeros(5), F)
    sigma, tau_r = m.leakage_factor, m.rotor_time_constant
    eta = m.magnetizing_inductance / (sigma * m.stator_inductance * m.rotor_inductance)
    assert np.isclose(F[1, 3], +eta * T / tau_r)  # paper: minus
    assert np.isclose(F[1, 4], -eta * T * x[2])  # paper: psi_rb
    assert np.isclose(F[3, 3], 1 - T / tau_r)  # paper: -T/tau_r
    np.testing.assert_array_equal(F[4], [0, 0, 0, 0, 1])


@settings(max_examples=40, deadline=None)
@given(states, voltages, st.sampled_from(sorted(MOTORS)), st.sampled_from([100e-6, 1e-3]))
def test_zoh_equals_scipy_expm_of_the_continuous_model(x, u, motor, T):
    """Build the continuous matrices by probing electrical_derivatives, discretize with expm."""
    params = MOTORS[motor]
    w = x[4]
    Ac = np.zeros((4, 4))
    Bc = np.zeros((4, 2))
    for j in range(4):
        e = np.zeros(4)
        e[j] = 1.0
        Ac[:, j] = electrical_derivatives(*e, w, 0.0, 0.0, params)
    for j in range(2):
        v = np.zeros(2)
        v[j] = 1.0
        Bc[:, j] = electrical_derivatives(0.0, 0.0, 0.0, 0.0, w, *v, params)
    block = np.zeros((6, 6))
    block[:4, :4] = Ac
    block[:4, 4:] = Bc
    E = expm(block * T)
    expected = E[:4, :4] @ np.array(x[:4]) + E[:4, 4:] @ np.array(u)
    x_pred, F = np.zeros(5), np.zeros((5, 5))
    zoh_predict(np.array(x), *u, params, T, x_pred, F)
    tol = 1e-12 * (1 + np.abs(expected).max())
    np.testing.assert_allclose(x_pred[:4], expected, rtol=1e-10, atol=tol)
    np.testing.assert_allclose(F[:4, :4], E[:4, :4], rtol=1e-10, atol=1e-13)
    assert x_pred[4] == w


@settings(max_examples=40, deadline=None)
@given(states, voltages, st.sampled_from(sorted(MOTORS)), st.sampled_from([100e-6, 1e-3]),
       st.sampled_from(["euler", "zoh"]))
def test_models_equal_the_reference_filter(x, u, motor, T, which):
    """Prediction and Jacobian against :mod:`imekf.estimators.reference`, which
    writes the continuous model again as A_c(omega) x + B_c u (checked against
    the motor model in tests/estimators/test_reference.py), steps it by its own
    Euler step or scipy's expm, and differentiates by the complex step."""
    fn = euler_predict if which == "euler" else zoh_predict
    parameters = MOTOR_PARAMETERS[motor]
    x = np.array(x)
    x_pred, F = np.zeros(5), np.zeros((5, 5))
    fn(x, *u, parameters.pack(), T, x_pred, F)
    expected = reference.f(x, u, parameters, T, which)
    F_ref = reference.jacobian(x, u, parameters, T, which)
    np.testing.assert_allclose(x_pred, expected, rtol=1e-12,
                               atol=1e-12 * np.abs(expected).max())
    column_scale = np.abs(F_ref).max(axis=0)
    np.testing.assert_allclose(F / column_scale, F_ref / column_scale, rtol=0, atol=1e-12)
