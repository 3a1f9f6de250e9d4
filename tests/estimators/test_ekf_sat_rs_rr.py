"""``ekf-sat-rs-rr``: the saturation-aware model with R_s and R_r states, its prediction
and whole Jacobian against the independent reference (scipy's matrix exponential of the
machine at L_M(|psi^|) with the estimated resistances, differenced centrally), and
``ekf-rs-rr`` when the motor has no curve."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from jacobians import assert_matches_central_differences
from sim_data import loaded_steady_state_log

from imekf.estimators import reference
from imekf.estimators.ekf import EkfConfig
from imekf.estimators.record import run_estimator
from imekf.estimators.registry import REGISTRY
from imekf.estimators.variants import (
    EKF_SAT_RS_RR_LOAD,
    equation_of_motion,
    saturated_resistance_predict,
)
from imekf.motor.motor_file import load_motor

MOTOR = load_motor("motulator-2.2kw-saturated")
T = 1e-4
STATE_RANGES = ((-15, 15), (-15, 15), (-1.3, 1.3), (-1.3, 1.3), (-600, 600), (1.0, 10.0),
                (0.5, 8.0))
"""[i_sa, i_sb, psi_ra, psi_rb, omega_r, R_s, R_r] (A, Wb, electrical rad/s, ohm)."""
states7 = st.tuples(*(st.floats(*r) for r in STATE_RANGES))


def _reference_model(x, u):
    """The reference ZOH model of the linear machine at L_M(|psi|) of x, R_s = x[5],
    R_r = x[6]: the first five states of the prediction."""
    lm = MOTOR.saturation.inductance(float(np.hypot(x[2], x[3])))
    leakage = MOTOR.stator_inductance - MOTOR.magnetizing_inductance
    at = MOTOR.with_changes(saturation=None, magnetizing_inductance=lm, rotor_inductance=lm,
                            stator_inductance=leakage + lm, stator_resistance=x[5],
                            rotor_resistance=x[6])
    return reference.f(np.asarray(x[:5]), u, at, T, "zoh")


def _predict(x, u, params):
    x_pred, F = np.zeros(7), np.zeros((7, 7))
    saturated_resistance_predict(np.asarray(x, dtype=float), u[0], u[1], params, T, x_pred, F,
                                 np.zeros(14))
    return x_pred, F


@settings(max_examples=25, deadline=None)
@given(states7, st.tuples(st.floats(-300, 300), st.floats(-300, 300)))
def test_model_and_jacobian_equal_the_reference(x, u):
    x = np.array(x)
    x_pred, F = _predict(x, u, MOTOR.pack())
    np.testing.assert_allclose(x_pred[:5], _reference_model(x, u), rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(x_pred[5:], x[5:])  # random walks
    assert_matches_central_differences(F, lambda y: _reference_model(y, u), x)


def test_without_a_curve_it_is_ekf_rs_rr():
    """On a log of a motor without a saturation curve (``imekf estimate``'s record path)."""
    motor = load_motor("motulator-2.2kw")
    warm = motor.with_changes(stator_resistance=1.3 * motor.stator_resistance)
    voltage, current, truth = loaded_steady_state_log(warm, warm.rated_torque, duration=0.3)
    config = EkfConfig(sample_period=T, initial_state=tuple(truth[0]))
    plain, curved = (run_estimator(motor, voltage, current, name, config)
                     for name in ("ekf-rs-rr", "ekf-sat-rs-rr"))
    np.testing.assert_allclose(curved.electrical_speed, plain.electrical_speed, rtol=1e-7,
                               atol=1e-7)
    np.testing.assert_allclose(curved.rotor_flux, plain.rotor_flux, rtol=1e-7, atol=1e-7)
    for key, values in plain.extra_states.items():
        np.testing.assert_allclose(curved.extra_states[key], values, rtol=1e-7, atol=1e-7)


def test_registered_with_their_extra_states():
    load = REGISTRY["ekf-sat-rs-rr-load"]
    assert (load.state_size, load.covariance_size, load.needs_true_speed) == (8, 8, False)
    assert [e.key for e in load.extras] == ["stator_resistance", "rotor_resistance",
                                            "load_torque"]
    spec = REGISTRY["ekf-sat-rs-rr"]
    assert (spec.state_size, spec.covariance_size, spec.needs_true_speed) == (7, 7, False)
    assert [e.key for e in spec.extras][:2] == ["stator_resistance", "rotor_resistance"]


states8 = st.tuples(*(st.floats(*r) for r in (*STATE_RANGES, (-30, 30))))  # and T_L, N m


def _reference_with_mechanics(x, u):
    """:func:`_reference_model` with the speed's forward-Euler step of the equation of
    motion J/p d omega_r/dt = T_e - T_L - B omega_r / p, T_e = (3/2) p (psi_ra i_sb -
    psi_rb i_sa) (inverse-Gamma: L_m = L_r), the load torque x[7] held."""
    out = _reference_model(x, u)
    p, J, B = MOTOR.pole_pairs, MOTOR.inertia, MOTOR.friction
    torque = 1.5 * p * (x[2] * x[1] - x[3] * x[0])
    out[4] = x[4] + T * p / J * (torque - x[7] - B * x[4] / p)
    return out


@settings(max_examples=20, deadline=None)
@given(states8, st.tuples(st.floats(-300, 300), st.floats(-300, 300)))
def test_with_the_load_torque_model_and_jacobian_equal_the_reference(x, u):
    x = np.array(x)
    code = REGISTRY["ekf-sat-rs-rr-load"].code
    assert code == EKF_SAT_RS_RR_LOAD
    x_pred, F = np.zeros(8), np.zeros((8, 8))
    saturated_resistance_predict(x, u[0], u[1], MOTOR.pack(), T, x_pred, F, np.zeros(14))
    equation_of_motion(x, MOTOR.pack(), T, x_pred, F, 7)
    np.testing.assert_allclose(x_pred[:5], _reference_with_mechanics(x, u), rtol=1e-9,
                               atol=1e-9)
    np.testing.assert_array_equal(x_pred[5:], x[5:])
    assert_matches_central_differences(F, lambda y: _reference_with_mechanics(y, u), x)
