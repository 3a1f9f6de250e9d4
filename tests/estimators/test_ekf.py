"""The EKF against filterpy (driven with the reference filter's model), and on data
from the project's plant."""

import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter as FilterpyEKF
from sim_data import loaded_steady_state_log

from imekf.errors import DivergenceError, ParameterError
from imekf.estimators import reference
from imekf.estimators.ekf import EkfConfig, ExtendedKalmanFilter, run_ekf


@pytest.fixture(scope="module")
def rated_load_log(loaded_motor):
    return loaded_steady_state_log(loaded_motor, loaded_motor.rated_torque, duration=1.0)


class _FilterpyMotorEKF(FilterpyEKF):
    """filterpy's EKF with the reference filter's model as its state transition.

    filterpy's ``predict()`` calls ``predict_x`` and then computes
    P = F P F^T + Q itself; ``update()`` computes S, K, the residual and the
    Joseph-form P. Only f and its Jacobian F come from outside, and they come
    from :mod:`imekf.estimators.reference` (derived from the continuous model,
    F by the complex step), not from imekf's ``filter_model``.
    """

    def __init__(self, motor, sample_period, discretization):
        super().__init__(dim_x=5, dim_z=2)
        self.motor, self.T, self.discretization = motor, sample_period, discretization

    def predict_x(self, u=0):
        self.x = reference.f(self.x.ravel(), u, self.motor, self.T,
                             self.discretization).reshape(5, 1)

    def predict_with(self, u):
        self.F = reference.jacobian(self.x.ravel(), u, self.motor, self.T, self.discretization)
        self.predict(u)


@pytest.mark.parametrize("discretization", ["euler", "zoh"])
def test_agrees_with_filterpy(loaded_motor, rated_load_log, discretization):
    """The whole filter (prediction, covariance prediction, update and the
    innovation diagnostics) against filterpy's ExtendedKalmanFilter given an
    independently written f and F, the same Q, R, P0 and data.

    Tolerance 1e-12 of each quantity's range: the two compute the same
    recursion by different operations (rounding of 1e-16 per step, carried over
    800 steps through the convergence from zero speed; measured at most 2.6e-14,
    the state of the Euler filter).
    """
    voltage, current, _ = rated_load_log
    n = 800
    config = EkfConfig(sample_period=1e-4, discretization=discretization)
    ours = run_ekf(loaded_motor, voltage[:n], current[:n], config)

    fp = _FilterpyMotorEKF(loaded_motor, config.resolved_sample_period, discretization)
    fp.x = np.array(config.initial_state).reshape(5, 1)
    fp.P = config.initial_covariance_matrix
    fp.Q = config.process_noise
    fp.R = config.measurement_covariance
    H = reference.H

    def hx(x):
        return H @ x

    def h_jacobian(x):
        return H

    expected = {name: np.zeros(shape) for name, shape in
                (("x", (n, 5)), ("diag P", (n, 5)), ("y", (n, 2)), ("NIS", n),
                 ("log-likelihood", n))}
    for k in range(n):
        if k > 0:
            fp.predict_with(voltage[k - 1])
        fp.update(current[k].reshape(2, 1), h_jacobian, hx)  # row 0: x0 corrected with y0
        expected["x"][k] = fp.x.ravel()
        expected["diag P"][k] = np.diag(fp.P)
        expected["y"][k] = fp.y.ravel()
        expected["NIS"][k] = fp.mahalanobis**2
        expected["log-likelihood"][k] = fp.log_likelihood
    got = {"x": np.column_stack([ours.stator_current, ours.rotor_flux, ours.electrical_speed]),
           "diag P": ours.covariance_diagonal, "y": ours.innovation, "NIS": ours.nis,
           "log-likelihood": ours.log_likelihood}
    for name, theirs in expected.items():
        scale = np.abs(theirs).max(axis=0)
        np.testing.assert_allclose(got[name] / scale, theirs / scale, rtol=0, atol=1e-12,
                                   err_msg=name)
    # the full covariance at the end, through the step API
    ekf = ExtendedKalmanFilter(loaded_motor, config)
    ekf.correct(current[0])
    for k in range(1, n):
        ekf.step(voltage[k - 1], current[k])
    scale = np.sqrt(np.outer(np.diag(fp.P), np.diag(fp.P)))
    np.testing.assert_allclose(ekf.covariance / scale, fp.P / scale, rtol=0, atol=1e-12)


def test_converges_at_rated_load_from_zero_speed(loaded_motor, rated_load_log):
    """Within 0.5 % of rated speed in 0.3 s and stays; flux angle error under 1 degree."""
    voltage, current, truth = rated_load_log
    result = run_ekf(loaded_motor, voltage, current)
    T = result.config.resolved_sample_period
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
    equations removes the bias at the same Q and R (measured on these data at the
    default Q: -7.8 % against +0.0006 % of rated speed)."""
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
        ({"process_noise_speed_density": float("nan")}, "process_noise_speed_density"),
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


def test_q_is_a_density_times_the_sample_period():
    """Q_k = q_c T: the defaults are the per-step values tuned at 100 us, unchanged there."""
    config = EkfConfig()
    assert config.resolved_sample_period == 100e-6
    assert np.allclose(np.diag(config.process_noise), [0.02**2, 0.02**2, 1e-4**2, 1e-4**2,
                                                        0.5**2], rtol=1e-12)
    at_200 = config.with_changes(sample_period=200e-6)
    assert np.allclose(at_200.process_noise, 2.0 * config.process_noise, rtol=1e-12)
    assert config.measurement_covariance[0, 0] == at_200.measurement_covariance[0, 0]


def test_random_walk_variance_grows_as_density_times_time():
    """The meaning of q_c: a random walk integrated from white noise of density q_c
    gains variance q_c t, whatever the step it is simulated with (independent check)."""
    rng = np.random.default_rng(3)
    q_c, duration = 2500.0, 0.05
    for dt in (100e-6, 200e-6):
        steps = int(round(duration / dt))
        walks = np.sum(rng.normal(0.0, np.sqrt(q_c * dt), (4000, steps)), axis=1)
        assert np.var(walks) == pytest.approx(q_c * duration, rel=0.08)
        q_step = EkfConfig(sample_period=dt).process_noise[4, 4]
        assert q_step * steps == pytest.approx(q_c * duration, rel=1e-12)


@pytest.mark.parametrize("key", ["process_noise_speed", "process_noise_current",
                                 "process_noise_flux"])
def test_per_step_keys_are_refused_with_the_density_named(key):
    density = key + "_density"
    from imekf.errors import ImekfError
    from imekf.estimators.config_file import ekf_config_from_mapping

    with pytest.raises(ParameterError, match=f"ekf.{key} \\(per step\\) is ambiguous.*{density}"):
        EkfConfig().with_changes(**{key: 0.25})
    with pytest.raises(ImekfError, match=f"e.toml \\[ekf\\]: ekf.{key} .*{density}"):
        ekf_config_from_mapping({key: 0.25}, "e.toml [ekf]")
    with pytest.raises(ImekfError, match="is 2500"):
        ekf_config_from_mapping({"process_noise_speed": 0.25}, "e.toml [ekf]")
