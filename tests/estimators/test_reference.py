"""The reference filter (imekf.estimators.reference) and the compiled kernel against it.

The reference is checked first against references it did not produce (the motor
model's equations, a numerical ODE solution, finite differences); then
``run_ekf`` must give its numbers over a record, and the innovation diagnostics
must have the distribution they are meant to have.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from sim_data import loaded_steady_state_log

from imekf.estimators import reference as ref
from imekf.estimators.ekf import EkfConfig, run_ekf
from imekf.estimators.filter_model import ZOH, predict
from imekf.motor.model import electrical_derivatives
from imekf.motor.motor_file import load_motor

MOTORS = {name: load_motor(name) for name in ("paper-2.2kw", "motulator-2.2kw",
                                                "simscape-4kw")}
states = st.tuples(
    st.floats(-20, 20), st.floats(-20, 20), st.floats(-1.5, 1.5), st.floats(-1.5, 1.5),
    st.floats(-3000, 3000),
)
voltages = st.tuples(st.floats(-400, 400), st.floats(-400, 400))
T_SAMPLE = 100e-6
"""s, the sample period of the records below (that of tests/sim_data.py)."""


@settings(max_examples=60, deadline=None)
@given(states, voltages, st.sampled_from(sorted(MOTORS)))
def test_continuous_matrices_are_the_motor_model(x, u, name):
    """A_c x_e + B_c u, written a second time from the docstring, equals the
    plant's electrical_derivatives (motor/model.py)."""
    motor = MOTORS[name]
    A_c, B_c = ref.continuous_matrices(motor, x[4])
    expected = np.array(electrical_derivatives(*x, *u, motor.pack()))
    got = A_c @ np.array(x[:4]) + B_c @ np.array(u)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("name", sorted(MOTORS))
@pytest.mark.parametrize("T", [100e-6, 1e-3])
def test_zoh_reference_is_the_ode_solution_with_held_input(name, T):
    """expm of the augmented matrix against an adaptive Runge-Kutta solution of
    the continuous model (speed and voltage held) over one period."""
    motor = MOTORS[name]
    x = np.array([3.0, -2.0, 0.7, 0.4, 2500.0])
    u = np.array([250.0, -120.0])
    params = motor.pack()

    def rhs(_, x_e):
        return electrical_derivatives(*x_e, x[4], *u, params)

    solution = solve_ivp(rhs, (0.0, T), x[:4], method="DOP853", rtol=1e-13, atol=1e-13)
    got = ref.f(x, u, motor, T, "zoh")
    np.testing.assert_allclose(got[:4], solution.y[:, -1], rtol=1e-9, atol=1e-11)
    assert got[4] == x[4]
    euler = ref.f(x, u, motor, T, "euler")
    np.testing.assert_allclose(euler[:4], x[:4] + T * np.array(rhs(0.0, x[:4])), rtol=1e-14)


@settings(max_examples=40, deadline=None)
@given(states, voltages, st.sampled_from(sorted(MOTORS)), st.sampled_from([100e-6, 1e-3]),
       st.sampled_from(ref.DISCRETIZATIONS))
def test_complex_step_jacobian_equals_central_differences(x, u, name, T, discretization):
    motor = MOTORS[name]
    x = np.array(x)
    F = ref.jacobian(x, u, motor, T, discretization)
    differences = np.empty((5, 5))
    for j in range(5):
        h = 1e-6 * max(1.0, abs(x[j]))
        step = np.zeros(5)
        step[j] = h
        differences[:, j] = (ref.f(x + step, u, motor, T, discretization)
                             - ref.f(x - step, u, motor, T, discretization)) / (2 * h)
    scale = np.maximum(np.abs(F), 1e-3 * np.abs(F).max(axis=1, keepdims=True))
    np.testing.assert_array_less(np.abs(differences - F), 2e-5 * scale + 1e-10)
    np.testing.assert_array_equal(F[4], [0, 0, 0, 0, 1])


# --- the compiled kernel against the reference ------------------------------------------

@pytest.fixture(scope="module")
def record(loaded_motor):
    """0.15 s at rated load: the first rows are the convergence from zero speed."""
    voltage, current, _ = loaded_steady_state_log(loaded_motor, loaded_motor.rated_torque,
                                                  duration=0.15, settle=0.5)
    return voltage, current


def reference_run(motor, voltage, current, config):
    return ref.run(motor, voltage, current, config.process_noise,
                   config.measurement_covariance, config.initial_state,
                   config.initial_covariance_matrix, config.resolved_sample_period,
                   config.discretization)


@pytest.mark.parametrize("discretization", ["euler", "zoh"])
def test_run_ekf_equals_the_reference(loaded_motor, record, discretization):
    """x, diag P, y, NIS and log-likelihood at every row to 1e-12 of each
    quantity's range over the record.

    Both sides compute the same recursion in a different order of operations
    (tuples and structured products vs general NumPy products, a closed-form
    and power-series ZOH vs scipy's Pade expm, an analytic vs a complex-step
    Jacobian): each step differs by rounding (1e-16), which the filter carries
    through 1500 steps and a convergence transient where P shrinks by 10^6.
    Measured: at most 1.2e-14 (Euler) and 3e-14 (ZOH) of the range.
    """
    voltage, current = record
    config = EkfConfig(sample_period=T_SAMPLE, discretization=discretization)
    got = run_ekf(loaded_motor, voltage, current, config)
    expected = reference_run(loaded_motor, voltage, current, config)
    pairs = {
        "x": (np.column_stack([got.stator_current, got.rotor_flux, got.electrical_speed]),
              expected.x),
        "diag P": (got.covariance_diagonal, np.diagonal(expected.P, axis1=1, axis2=2)),
        "y": (got.innovation, expected.y),
        "NIS": (got.nis, expected.nis),
        "log-likelihood": (got.log_likelihood, expected.log_likelihood),
    }
    for name, (ours, theirs) in pairs.items():
        scale = np.abs(theirs).max(axis=0)
        np.testing.assert_allclose(ours / scale, theirs / scale, rtol=0, atol=1e-12,
                                   err_msg=name)


# --- innovation diagnostics ----------------------------------------------------------------

N_SAMPLES = 4000


@pytest.fixture(scope="module")
def consistent_data(loaded_motor):
    """Data of the filter's own ZOH model, process noise drawn from Q, measurement
    noise from R (EkfConfig defaults), a 300 V, 50 Hz rotating voltage."""
    config = EkfConfig(sample_period=T_SAMPLE)
    T, Q, R = config.resolved_sample_period, config.process_noise, config.measurement_covariance
    rng = np.random.default_rng(7)
    t = np.arange(N_SAMPLES) * T
    voltage = 300.0 * np.column_stack([np.cos(2 * np.pi * 50 * t), np.sin(2 * np.pi * 50 * t)])
    process_noise = rng.multivariate_normal(np.zeros(5), Q, size=N_SAMPLES)
    x = np.array([0.0, 0.0, 0.0, 0.0, 300.0])
    states = np.empty((N_SAMPLES, 5))
    x_next, F = np.empty(5), np.empty((5, 5))
    params = loaded_motor.pack()
    for k in range(N_SAMPLES):
        if k > 0:
            predict(ZOH, x, *voltage[k - 1], params, T, x_next, F)
            x = x_next + process_noise[k]
        states[k] = x
    current = states[:, :2] + rng.multivariate_normal(np.zeros(2), R, size=N_SAMPLES)
    start = config.with_changes(initial_state=tuple(states[0]),
                                initial_covariance=tuple(np.diag(Q)))
    return voltage, current, start


def test_nis_is_chi_square_with_two_degrees_of_freedom(loaded_motor, consistent_data):
    """With the data's own model, Q and R the NIS is chi-square(2): mean 2 and 5 %
    of the samples above 5.991. Over 4000 independent samples the mean has a
    standard deviation of sqrt(4/4000) = 0.032 and the share 0.0034; the bands
    are about 4.5 of these (measured: mean 2.02)."""
    voltage, current, config = consistent_data
    result = run_ekf(loaded_motor, voltage, current, config)
    assert abs(result.mean_nis - 2.0) < 0.15
    assert abs(np.mean(result.nis > 5.991) - 0.05) < 0.015
    np.testing.assert_allclose(result.total_log_likelihood, np.sum(result.log_likelihood))


@pytest.mark.parametrize("factor, low, high", [(10.0, 0.0, 0.6), (0.1, 6.0, np.inf)])
def test_nis_is_far_from_two_when_r_is_wrong_by_ten(loaded_motor, consistent_data, factor,
                                                    low, high):
    """R 10 times too large: the innovations are smaller than the filter expects
    (measured mean 0.34); 10 times too small: larger (10.3). The right R also
    has the larger log-likelihood."""
    voltage, current, config = consistent_data
    right = run_ekf(loaded_motor, voltage, current, config)
    wrong = run_ekf(loaded_motor, voltage, current,
                    config.with_changes(measurement_noise=factor * config.measurement_noise))
    assert low < wrong.mean_nis < high
    assert right.total_log_likelihood > wrong.total_log_likelihood + 1000.0
