"""The EKF against filterpy, and on data from the project's plant."""

import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter as FilterpyEKF
from sim_data import loaded_steady_state_log

from imekf.errors import DivergenceError, ParameterError
from imekf.estimators.ekf import EkfConfig, ExtendedKalmanFilter, run_ekf
from imekf.estimators.filter_model import euler_predict, zoh_predict


@pytest.fixture(scope="module")
def rated_load_log(loaded_motor):
    return loaded_steady_state_log(loaded_motor, loaded_motor.rated_torque, duration=1.0)


@pytest.mark.parametrize("discretization", ["euler", "zoh"])
def test_agrees_with_filterpy(loaded_motor, rated_load_log, discretization):
    """Same f, same Jacobian, same Q, R, P0, same data: filterpy's EKF to 1e-9."""
    voltage, current, _ = rated_load_log
    n = 800
    config = EkfConfig(discretization=discretization)
    ours = run_ekf(loaded_motor, voltage[:n], current[:n], config)

    params = loaded_motor.pack()
    model = zoh_predict if discretization == "zoh" else euler_predict
    T = config.sample_period
    fp = FilterpyEKF(dim_x=5, dim_z=2)
    fp.x = np.array(config.initial_state).reshape(5, 1)
    fp.P = config.initial_covariance_matrix
    fp.Q = config.process_noise
    fp.R = config.measurement_covariance
    C = np.hstack([np.eye(2), np.zeros((2, 3))])

    def hx(x):
        return C @ x

    def h_jacobian(x):
        return C

    expected = np.zeros((n, 5))
    fp.update(current[0].reshape(2, 1), h_jacobian, hx)  # correct x0 with y0, as run_ekf does
    expected[0] = fp.x.ravel()
    for k in range(1, n):
        x_pred, A = np.zeros(5), np.zeros((5, 5))
        model(fp.x.ravel().copy(), voltage[k - 1, 0], voltage[k - 1, 1], params, T, x_pred, A)
        fp.F = A
        fp.x = x_pred.reshape(5, 1)
        fp.P = A @ fp.P @ A.T + fp.Q  # filterpy's predict() with our model
        fp.update(current[k].reshape(2, 1), h_jacobian, hx)
        expected[k] = fp.x.ravel()
    got = np.column_stack([ours.stator_current, ours.rotor_flux, ours.electrical_speed])
    scale = np.abs(expected).max(axis=0)
    np.testing.assert_allclose(got / scale, expected / scale, rtol=0, atol=1e-9)


def test_converges_at_rated_load_from_zero_speed(loaded_motor, rated_load_log):
    """Within 0.5 % of rated speed in 0.3 s and stays; flux angle error under 1 degree."""
    voltage, current, truth = rated_load_log
    result = run_ekf(loaded_motor, voltage, current)
    T = result.config.sample_period
    rated = loaded_motor.rated_electrical_speed
    error = np.abs(result.electrical_speed - truth[:, 4]) / rated
    assert error[0] > 0.9  # it really started from zero speed
    after = int(0.3 / T)
    assert error[after:].max() < 0.005
    steady = slice(int(0.5 / T), None)
    true_angle = np.arctan2(truth[:, 3], truth[:, 2])
    angle_error = np.angle(np.exp(1j * (result.flux_angle - true_angle)))
    assert np.degrees(np.abs(angle_error[steady])).max() < 1.0
    true_magnitude = np.hypot(truth[:, 2], truth[:, 3])
    assert np.abs(result.flux_magnitude[steady] / true_magnitude[steady] - 1).max() < 0.01


def test_zoh_removes_the_euler_speed_bias(loaded_motor, rated_load_log):
    """The paper's Euler model biases the speed low; the ZOH model of the same
    equations removes the bias at the same Q and R (measured: about -3 % vs 0.00 %)."""
    voltage, current, truth = rated_load_log
    rated = loaded_motor.rated_electrical_speed
    steady = slice(6000, None)
    bias = {}
    for name in ("euler", "zoh"):
        result = run_ekf(loaded_motor, voltage, current, EkfConfig(discretization=name))
        bias[name] = np.mean(result.electrical_speed[steady] - truth[steady, 4]) / rated
    assert bias["euler"] < -0.01
    assert abs(bias["zoh"]) < 0.1 * abs(bias["euler"])
    assert abs(bias["zoh"]) < 5e-4


def test_step_api_equals_sequence(loaded_motor, rated_load_log):
    voltage, current, _ = rated_load_log
    n = 300
    whole = run_ekf(loaded_motor, voltage[:n], current[:n])
    ekf = ExtendedKalmanFilter(loaded_motor)
    ekf.correct(current[0])
    np.testing.assert_allclose(ekf.state, whole.stator_current[0].tolist() + [0, 0, 0])
    for k in range(1, n):
        state = ekf.step(voltage[k - 1], current[k])
    np.testing.assert_allclose(state[4], whole.electrical_speed[-1], rtol=1e-12)
    np.testing.assert_allclose(state[2:4], whole.rotor_flux[-1], rtol=1e-12)
    assert ekf.step_count == n - 1


def test_chunked_run_with_progress_equals_one_call(loaded_motor, rated_load_log, monkeypatch):
    from imekf.estimators import ekf as ekf_module

    voltage, current, _ = rated_load_log
    whole = run_ekf(loaded_motor, voltage, current)
    monkeypatch.setattr(ekf_module, "CHUNK_ROWS", 999)
    seen = []
    chunked = run_ekf(loaded_motor, voltage, current, progress=seen.append)
    np.testing.assert_array_equal(chunked.electrical_speed, whole.electrical_speed)
    np.testing.assert_array_equal(chunked.covariance_diagonal, whole.covariance_diagonal)
    assert len(seen) == -(-len(current) // 999) and seen[-1] == 1.0


def test_covariance_stays_symmetric_positive(loaded_motor, rated_load_log):
    voltage, current, _ = rated_load_log
    result = run_ekf(loaded_motor, voltage[:2000], current[:2000])
    assert (result.covariance_diagonal > 0).all()
    ekf = ExtendedKalmanFilter(loaded_motor)
    for k in range(1, 200):
        ekf.step(voltage[k - 1], current[k])
    np.testing.assert_array_equal(ekf.covariance, ekf.covariance.T)
    assert np.linalg.eigvalsh(ekf.covariance).min() > 0


def test_divergence_is_reported_with_index_and_time(loaded_motor, rated_load_log):
    voltage, current, _ = rated_load_log
    bad = current.copy()
    bad[1234, 0] = np.inf
    with pytest.raises(DivergenceError) as info:
        run_ekf(loaded_motor, voltage, bad)
    assert info.value.sample_index == 1234
    assert info.value.time == pytest.approx(1234e-4)
    # sample index 1234 (from 0) is row 1235 (rows counted from 1, as the log reader does)
    assert "row 1235 (rows counted from 1" in str(info.value)
    assert "t = 0.1234 s" in str(info.value)


def test_step_divergence_raises(loaded_motor):
    ekf = ExtendedKalmanFilter(loaded_motor)
    with pytest.raises(DivergenceError, match="step 1"):
        ekf.step([0.0, 0.0], [np.nan, 0.0])


@pytest.mark.parametrize("covariance", [
    np.eye(4), np.diag([1.0, 1.0, 1.0, 1.0, -1.0]), np.triu(np.ones((5, 5))),
    np.diag([1.0, np.nan, 1.0, 1.0, 1.0]),
])
def test_reset_rejects_a_covariance_that_is_not_one(loaded_motor, covariance):
    ekf = ExtendedKalmanFilter(loaded_motor)
    with pytest.raises(ParameterError, match="symmetric positive definite 5 x 5"):
        ekf.reset(covariance=covariance)
    with pytest.raises(ParameterError, match="state must be 5 finite numbers"):
        ekf.reset(state=[0.0, 0.0, 0.0])


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"sample_period": 0.0}, "sample_period"),
        ({"discretization": "rk4"}, "discretization"),
        ({"measurement_noise": -1.0}, "measurement_noise"),
        ({"process_noise_speed": float("nan")}, "process_noise_speed"),
        ({"initial_state": (0, 0, 0)}, "initial_state"),
        ({"initial_covariance": (1, 1, 1, 1, 0)}, "initial_covariance"),
    ],
)
def test_config_validation_names_the_field(changes, field):
    with pytest.raises(ParameterError, match=field):
        EkfConfig(**changes)
    with pytest.raises(ParameterError, match="unknown ekf setting"):
        EkfConfig().with_changes(sample_priod=1e-4)


def test_record_shape_errors(loaded_motor):
    with pytest.raises(ParameterError, match="stator_voltage has 3 rows, expected 4"):
        run_ekf(loaded_motor, np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ParameterError, match="stator_current must have shape"):
        run_ekf(loaded_motor, np.zeros((3, 2)), np.zeros(3))
