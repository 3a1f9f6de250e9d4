"""``ekf-lm``: the paper's model with L_M as a state, its prediction and whole Jacobian
against the independent reference (scipy's matrix exponential of the machine at
L_M = x[5], the leakages kept, differenced centrally), and L_M found on a log of a
motor whose L_M the model has wrong."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from jacobians import assert_matches_central_differences
from sim_data import loaded_steady_state_log

from imekf.estimators import reference
from imekf.estimators.ekf import EkfConfig
from imekf.estimators.record import run_estimator
from imekf.estimators.registry import REGISTRY
from imekf.estimators.variants import EKF_LM, MAGNETIZING_BOUNDS, magnetizing_predict
from imekf.motor.motor_file import load_motor

MOTOR = load_motor("motulator-2.2kw")
T = 1e-4
states6 = st.tuples(st.floats(-15, 15), st.floats(-15, 15), st.floats(-1.2, 1.2),
                    st.floats(-1.2, 1.2), st.floats(-600, 600), st.floats(0.12, 0.33))
"""[i_sa, i_sb, psi_ra, psi_rb, omega_r, L_M] (A, Wb, electrical rad/s, H); L_M within
MAGNETIZING_BOUNDS (0.5 to 1.5 of MOTOR's 0.224 H)."""


def _at(lm):
    """MOTOR with L_M = ``lm`` and its stator and rotor leakages kept."""
    return MOTOR.with_changes(
        magnetizing_inductance=lm,
        stator_inductance=MOTOR.stator_inductance - MOTOR.magnetizing_inductance + lm,
        rotor_inductance=MOTOR.rotor_inductance - MOTOR.magnetizing_inductance + lm)


def _reference_model(x, u):
    """The reference ZOH model at L_M = x[5]: the first five states of the prediction."""
    return reference.f(np.asarray(x[:5]), u, _at(x[5]), T, "zoh")


@settings(max_examples=25, deadline=None)
@given(states6, st.tuples(st.floats(-300, 300), st.floats(-300, 300)))
def test_model_and_jacobian_equal_the_reference(x, u):
    x = np.array(x)
    x_pred, F = np.zeros(6), np.zeros((6, 6))
    magnetizing_predict(x, u[0], u[1], MOTOR.pack(), T, x_pred, F, np.zeros(14))
    np.testing.assert_allclose(x_pred[:5], _reference_model(x, u), rtol=1e-9, atol=1e-9)
    assert x_pred[5] == x[5]  # a random walk
    assert_matches_central_differences(F, lambda y: _reference_model(y, u), x)


@pytest.mark.parametrize("bound", [0, 1])
def test_a_state_beyond_its_bounds_is_held_at_them(bound):
    limit = MAGNETIZING_BOUNDS[bound] * MOTOR.magnetizing_inductance
    x = np.array([3.0, -1.0, 0.8, 0.3, 150.0, limit * (0.5 if bound == 0 else 2.0)])
    x_pred, F = np.zeros(6), np.zeros((6, 6))
    magnetizing_predict(x, 20.0, 5.0, MOTOR.pack(), T, x_pred, F, np.zeros(14))
    assert x_pred[5] == pytest.approx(limit, rel=1e-15)
    at_limit = np.append(x[:5], limit)
    np.testing.assert_allclose(x_pred[:5], _reference_model(at_limit, (20.0, 5.0)), rtol=1e-9,
                               atol=1e-9)


def test_registered_with_its_extra_state():
    spec = REGISTRY["ekf-lm"]
    assert (spec.code, spec.state_size, spec.covariance_size) == (EKF_LM, 6, 6)
    assert not spec.needs_true_speed and spec.speed_random_walk
    assert [(e.key, e.unit) for e in spec.extras] == [("magnetizing_inductance", "H")]


@pytest.mark.parametrize("factor", [0.85, 1.15])
def test_a_wrong_magnetizing_inductance_is_found_and_the_speed_follows(factor):
    """Plant L_M 0.85 and 1.15 x the model's, rated load: the paper's EKF reads the
    misfit as slip (its speed off by more than 1 % of rated: 2.2 and 1.4 %), ``ekf-lm``
    finds L_M within 0.2 % and the speed within 0.1 % of rated (0.1 % and 0.04 %)."""
    plant = _at(factor * MOTOR.magnetizing_inductance)
    voltage, current, truth = loaded_steady_state_log(plant, plant.rated_torque, duration=1.5)
    config = EkfConfig(sample_period=T, initial_state=tuple(truth[0]))
    plain, adapted = (run_estimator(MOTOR, voltage, current, name, config)
                      for name in ("ekf", "ekf-lm"))
    rated = MOTOR.rated_electrical_speed
    assert abs(plain.electrical_speed[-1] - truth[-1, 4]) > 0.01 * rated
    assert adapted.electrical_speed[-1] == pytest.approx(truth[-1, 4], abs=0.001 * rated)
    assert adapted.extra_states["magnetizing_inductance"][-1] == pytest.approx(
        plant.magnetizing_inductance, rel=0.002)
