"""The UKF against filterpy's UnscentedKalmanFilter, its compiled loop against the same
code run as plain Python, its sigma points against hand-computed values, its tracking
against the EKF's on a record with a speed change, and its failure codes."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter
from numba.core.runtime import _nrt_python, rtsys
from sim_data import loaded_steady_state_log

import imekf
from imekf.errors import DivergenceError, ParameterError
from imekf.estimators import ukf
from imekf.estimators.ekf import EkfConfig, run_ekf
from imekf.estimators.filter_model import filter_constants, model
from imekf.estimators.status import INNOVATION_SINGULAR, NOT_FINITE, NOT_POSITIVE_DEFINITE, OK
from imekf.motor.motor_file import load_motor

T = 1e-4
N_ROWS = 3000
LOAD_STEP_ROW = 1000


@pytest.fixture(scope="module")
def load_step_log(loaded_motor):
    """3000 samples (0.3 s) of the 2.2 kW motor on its rated supply: no load for 0.1 s,
    then rated load, which pulls the speed down by about 60 rpm (a speed change)."""
    settle = 1.5
    n_settle = int(round(settle / T))
    load = np.zeros(n_settle + N_ROWS)
    load[n_settle + LOAD_STEP_ROW:] = loaded_motor.rated_torque
    return loaded_steady_state_log(loaded_motor, load, duration=N_ROWS * T, sample_period=T,
                                   settle=settle)


def _rpm(motor, electrical_speed):
    return np.asarray(electrical_speed) * 60.0 / (2.0 * math.pi * motor.pole_pairs)


def _states(result):
    return np.column_stack([result.stator_current, result.rotor_flux, result.electrical_speed])


def _filterpy_run(motor, voltage, current, config, settings):
    """filterpy's UKF over the record with the same f (the filter model called from
    Python), h, Q, R, x0, P0 and rows timed as run_ukf's (row 0: x0 corrected with
    current 0). Returns the states, covariance diagonals and residuals per row."""
    constants = filter_constants(motor.pack(), T)
    code = config.discretization_code

    def fx(x, dt, u):
        prediction, _ = model(code, tuple(float(v) for v in x), u[0], u[1], constants, dt)
        return np.array(prediction)

    def hx(x):
        return x[:2].copy()

    points = MerweScaledSigmaPoints(5, settings.alpha, settings.beta, settings.kappa)
    fp = UnscentedKalmanFilter(dim_x=5, dim_z=2, dt=T, hx=hx, fx=fx, points=points)
    fp.x = np.array(config.initial_state, dtype=float)
    fp.P = config.initial_covariance_matrix.copy()
    fp.Q = config.process_noise
    fp.R = config.measurement_covariance
    n = len(current)
    x, diag, y = np.zeros((n, 5)), np.zeros((n, 5)), np.zeros((n, 2))
    for k in range(n):
        if k > 0:
            fp.predict(u=voltage[k - 1])
        # The points the update passes through h: drawn from the prior. filterpy 2.0's
        # predict() already leaves these (this line changes nothing there); filterpy 1.4.5
        # leaves the propagated points, and row 0 has no prediction at all.
        fp.sigmas_f = points.sigma_points(fp.x, fp.P)
        fp.update(current[k])
        x[k], diag[k], y[k] = fp.x, np.diag(fp.P), fp.y
    return x, diag, y


@pytest.mark.parametrize("discretization", ["zoh", "euler"])
def test_equals_filterpy(loaded_motor, load_step_log, discretization):
    """Every state, over the whole record, within 1e-10 of that state's range over the run
    of filterpy's UnscentedKalmanFilter with MerweScaledSigmaPoints(5, alpha, beta, kappa);
    the covariance diagonal and the residual too. (Measured: the states within 3e-14 with
    ZOH and 6e-13 with Euler, the covariance diagonal and the residual within 4e-13 and
    8e-13; the two sum the same terms in different orders. At alpha = 1e-3 the states
    differ by up to 9e-9 and 4e-8: see UkfSettings.)"""
    voltage, current, truth = load_step_log
    rpm = _rpm(loaded_motor, truth[:, 4])
    assert rpm[:LOAD_STEP_ROW].mean() - rpm[-500:].mean() > 40.0  # the speed changes
    config = EkfConfig(sample_period=T, discretization=discretization)
    settings = ukf.UkfSettings()
    ours = ukf.run_ukf(loaded_motor, voltage, current, config, settings)
    x, diag, y = _filterpy_run(loaded_motor, voltage, current, config, settings)
    for name, got, expected in (("state", _states(ours), x),
                                ("covariance diagonal", ours.covariance_diagonal, diag),
                                ("residual", ours.innovation, y)):
        scale = expected.max(axis=0) - expected.min(axis=0)
        worst = np.abs(got - expected).max(axis=0) / scale
        assert worst.max() <= 1e-10, (name, worst)


_PLAIN_PYTHON = """
import json, sys
import numba
import numpy as np
assert numba.config.DISABLE_JIT
from imekf.estimators import ukf
from imekf.estimators.ekf import EkfConfig
from imekf.motor.motor_file import load_motor
data = np.load(sys.argv[1])
out = {}
for name in ("zoh", "euler"):
    result = ukf.run_ukf(load_motor("motulator-2.2kw"), data["voltage"], data["current"],
                         EkfConfig(sample_period=1e-4, discretization=name))
    out[name] = np.column_stack([result.stator_current, result.rotor_flux,
                                 result.electrical_speed, result.covariance_diagonal,
                                 result.innovation]).tolist()
print(json.dumps(out))
"""


def test_compiled_loop_equals_plain_python(loaded_motor, load_step_log, tmp_path):
    """run_ukf (the compiled record loop) against the same code run as plain Python
    (NUMBA_DISABLE_JIT=1 in a subprocess), both models: equal to rounding (1e-12 of each
    output's range) over 300 rows, the first 300 (convergence from zero speed)."""
    voltage, current, _ = load_step_log
    n = 300
    record = tmp_path / "record.npz"
    np.savez(record, voltage=voltage[:n], current=current[:n])
    env = dict(os.environ, NUMBA_DISABLE_JIT="1",
               PYTHONPATH=str(Path(imekf.__file__).resolve().parents[1]))
    done = subprocess.run([sys.executable, "-c", _PLAIN_PYTHON, str(record)], env=env,
                          capture_output=True, text=True, timeout=300, check=True)
    plain = json.loads(done.stdout)
    for name in ("zoh", "euler"):
        compiled = ukf.run_ukf(loaded_motor, voltage[:n], current[:n],
                               EkfConfig(sample_period=T, discretization=name))
        got = np.column_stack([_states(compiled), compiled.covariance_diagonal,
                               compiled.innovation])
        expected = np.array(plain[name])
        scale = expected.max(axis=0) - expected.min(axis=0)
        assert (np.abs(got - expected).max(axis=0) / scale).max() <= 1e-12, name


def test_consecutive_ranges_continue_the_run(loaded_motor, load_step_log):
    """Two calls of run_ukf_sequence over [0, 1200) and [1200, 3000) give the rows of one
    call over [0, 3000), bit for bit (the same operations in the same order)."""
    voltage, current, _ = load_step_log
    config = EkfConfig(sample_period=T)
    Wm, Wc, spread = ukf.UkfSettings().weights()
    outputs = []
    for ranges in (((0, N_ROWS),), ((0, 1200), (1200, N_ROWS))):
        x = np.array(config.initial_state)
        P = config.initial_covariance_matrix.copy()
        buffers = ukf.ukf_buffers()
        rows = (np.zeros((N_ROWS, 5)), np.zeros((N_ROWS, 5)), np.zeros((N_ROWS, 2)))
        for start, stop in ranges:
            status, row = ukf.run_ukf_sequence(
                x, P, voltage, current, config.process_noise, config.measurement_covariance,
                loaded_motor.pack(), T, config.discretization_code, start, stop, Wm, Wc,
                spread, buffers, *rows)
            assert (status, row) == (OK, -1)
        outputs.append(np.hstack(rows))
    np.testing.assert_array_equal(outputs[0], outputs[1])


def test_sigma_points_and_weights_of_a_two_state_case():
    """n = 2, x = (1, -2), P = [[4, 2], [2, 5]].

    alpha = 1, beta = 2, kappa = 1: lambda = 1 (2 + 1) - 2 = 1, n + lambda = 3,
    Wm = (1/3, 1/6, 1/6, 1/6, 1/6), Wc_0 = 1/3 + 1 - 1 + 2 = 7/3; 3 P = [[12, 6], [6, 15]]
    has L = [[2 sqrt 3, 0], [sqrt 3, 2 sqrt 3]] (12 = (2 sqrt 3)^2, 6 = 2 sqrt 3 sqrt 3,
    15 = 3 + 12), so the points are x, x +- (2 sqrt 3, sqrt 3), x +- (0, 2 sqrt 3).
    alpha = 0.5, beta = 2, kappa = 0: lambda = 0.25 * 2 - 2 = -1.5, n + lambda = 0.5,
    Wm_0 = -3, Wc_0 = -3 + 1 - 0.25 + 2 = -0.25, Wm_i = Wc_i = 1 (a negative centre weight).
    """
    r3 = math.sqrt(3.0)
    x = np.array([1.0, -2.0])
    P = np.array([[4.0, 2.0], [2.0, 5.0]])
    buffers = ukf.ukf_buffers(2)
    assert buffers.sigmas.shape == (5, 2) and buffers.cholesky.shape == (2, 2)

    Wm, Wc, spread = ukf.UkfSettings(alpha=1.0, beta=2.0, kappa=1.0).weights(2)
    assert spread == 3.0
    np.testing.assert_allclose(Wm, [1 / 3, 1 / 6, 1 / 6, 1 / 6, 1 / 6], rtol=1e-15)
    np.testing.assert_allclose(Wc, [7 / 3, 1 / 6, 1 / 6, 1 / 6, 1 / 6], rtol=1e-15)
    assert ukf.sigma_points(x, P, spread, buffers.scaled_covariance, buffers.cholesky,
                            buffers.sigmas)
    expected = np.array([[1.0, -2.0],
                         [1.0 + 2 * r3, -2.0 + r3], [1.0, -2.0 + 2 * r3],
                         [1.0 - 2 * r3, -2.0 - r3], [1.0, -2.0 - 2 * r3]])
    np.testing.assert_allclose(buffers.sigmas, expected, rtol=0, atol=1e-14)
    # the points' unscented mean and covariance are x and P
    mean = np.zeros(2)
    covariance = np.zeros((2, 2))
    ukf.unscented_mean(buffers.sigmas, Wm, mean)
    ukf.unscented_covariance(buffers.sigmas, mean, Wc, np.zeros((2, 2)), covariance)
    np.testing.assert_allclose(mean, x, rtol=0, atol=1e-14)
    np.testing.assert_allclose(covariance, P, rtol=0, atol=1e-13)

    Wm, Wc, spread = ukf.UkfSettings(alpha=0.5, beta=2.0, kappa=0.0).weights(2)
    assert spread == 0.5
    np.testing.assert_allclose(Wm, [-3.0, 1.0, 1.0, 1.0, 1.0], rtol=1e-15)
    np.testing.assert_allclose(Wc, [-0.25, 1.0, 1.0, 1.0, 1.0], rtol=1e-15)
    assert ukf.sigma_points(x, P, spread, buffers.scaled_covariance, buffers.cholesky,
                            buffers.sigmas)
    ukf.unscented_mean(buffers.sigmas, Wm, mean)
    ukf.unscented_covariance(buffers.sigmas, mean, Wc, np.zeros((2, 2)), covariance)
    np.testing.assert_allclose(mean, x, rtol=0, atol=1e-14)
    np.testing.assert_allclose(covariance, P, rtol=0, atol=1e-13)


def test_tracks_the_speed_like_the_ekf(loaded_motor, load_step_log):
    """Started at zero speed, through the load step: over the last 20 ms (200 rows) the
    UKF's speed error has a mean and an RMS within 3 rpm, as the EKF's on the same data
    and settings has (measured: means +0.02 and -0.03 rpm, RMS 1.23 rpm for both), and
    its mean is within 1 rpm of the EKF's."""
    voltage, current, truth = load_step_log
    config = EkfConfig(sample_period=T)
    estimates = {"ukf": ukf.run_ukf(loaded_motor, voltage, current, config),
                 "ekf": run_ekf(loaded_motor, voltage, current, config)}
    true_rpm = _rpm(loaded_motor, truth[:, 4])
    error = {name: _rpm(loaded_motor, result.electrical_speed) - true_rpm
             for name, result in estimates.items()}
    assert abs(error["ukf"][0]) > 1000.0  # it started from zero, far from 1500 rpm
    end = {name: e[-200:] for name, e in error.items()}
    for name in ("ekf", "ukf"):  # the yardstick, then the UKF
        assert abs(end[name].mean()) < 3.0, name
        assert np.sqrt(np.mean(end[name] ** 2)) < 3.0, name
    assert abs(end["ukf"].mean() - end["ekf"].mean()) < 1.0


def _one_step(P, R=None, x=None):
    config = EkfConfig(sample_period=T)
    constants = filter_constants(load_motor("motulator-2.2kw").pack(), T)
    Wm, Wc, spread = ukf.UkfSettings().weights()
    x = np.array([1.0, -1.0, 0.5, 0.2, 100.0]) if x is None else x
    R = config.measurement_covariance if R is None else R
    innovation = np.full(2, 7.0)
    before = (x.copy(), P.copy())
    status = ukf.ukf_step(x, P, 10.0, -5.0, 1.1, -0.9, config.process_noise, R, constants, T,
                          config.discretization_code, Wm, Wc, spread, ukf.ukf_buffers(),
                          innovation)
    return status, before, (x, P), innovation


def test_a_covariance_without_cholesky_factor_gives_a_status():
    """An indefinite P: NOT_POSITIVE_DEFINITE, x, P and the innovation untouched; a NaN in
    P: NOT_FINITE; an R that makes S indefinite: INNOVATION_SINGULAR (the prediction
    left in x, P); an R that leaves S positive definite but not the posterior P:
    NOT_POSITIVE_DEFINITE with the posterior in x, P. No exception in any case."""
    indefinite = np.diag([1.0, 1.0, 0.1, -0.1, 100.0])
    status, before, after, innovation = _one_step(indefinite)
    assert status == NOT_POSITIVE_DEFINITE
    np.testing.assert_array_equal(after[0], before[0])
    np.testing.assert_array_equal(after[1], before[1])
    assert (innovation == 7.0).all()

    with_nan = np.diag([1.0, 1.0, 0.1, 0.1, 100.0])
    with_nan[4, 2] = with_nan[2, 4] = math.nan
    assert _one_step(with_nan)[0] == NOT_FINITE

    status, before, after, innovation = _one_step(np.diag([1.0, 1.0, 0.1, 0.1, 100.0]),
                                                  R=-10.0 * np.eye(2))
    assert status == INNOVATION_SINGULAR
    assert not np.array_equal(after[0], before[0])  # the prediction moved x
    assert (innovation == 7.0).all()

    # R = -0.5 I: S = (about 1) - 0.5 > 0, but the posterior current variance
    # p - p^2 / (p - 0.5) < 0: the posterior's own check
    status, before, after, innovation = _one_step(np.diag([1.0, 1.0, 0.1, 0.1, 100.0]),
                                                  R=-0.5 * np.eye(2))
    assert status == NOT_POSITIVE_DEFINITE
    assert after[1][0, 0] < 0.0 and (innovation != 7.0).all()  # the posterior is kept

    status, _, after, _ = _one_step(np.diag([1.0, 1.0, 0.1, 0.1, 100.0]))
    assert status == OK and np.all(np.linalg.eigvalsh(after[1]) > 0)


def test_run_ukf_reports_the_failing_row(loaded_motor, load_step_log):
    """A record whose current turns NaN at row 50 fails there, not before; an
    indefinite P0 fails at row 0 (the record loop returns the code and the row)."""
    voltage, current, _ = load_step_log
    bad = current[:100].copy()
    bad[50] = math.nan
    with pytest.raises(DivergenceError) as raised:
        ukf.run_ukf(loaded_motor, voltage[:100], bad, EkfConfig(sample_period=T))
    assert raised.value.sample_index == 50
    config = EkfConfig(sample_period=T)
    Wm, Wc, spread = ukf.UkfSettings().weights()
    P0 = np.diag([1.0, 1.0, -0.1, 0.1, 100.0])
    rows = (np.zeros((100, 5)), np.zeros((100, 5)), np.zeros((100, 2)))
    status, row = ukf.run_ukf_sequence(
        np.zeros(5), P0, voltage[:100], current[:100], config.process_noise,
        config.measurement_covariance, loaded_motor.pack(), T, config.discretization_code,
        0, 100, Wm, Wc, spread, ukf.ukf_buffers(), *rows)
    assert (status, row) == (NOT_POSITIVE_DEFINITE, 0)


def test_no_allocation_per_step(loaded_motor, load_step_log):
    """Numba's allocation count of a record loop does not grow with its length."""
    voltage, current, _ = load_step_log
    config = EkfConfig(sample_period=T)
    Wm, Wc, spread = ukf.UkfSettings().weights()

    def allocations(n):
        args = (np.array(config.initial_state), config.initial_covariance_matrix.copy(),
                voltage, current, config.process_noise, config.measurement_covariance,
                loaded_motor.pack(), T, config.discretization_code, 0, n, Wm, Wc, spread,
                ukf.ukf_buffers(), np.empty((n, 5)), np.empty((n, 5)), np.empty((n, 2)))
        before = rtsys.get_allocation_stats().alloc
        assert ukf.run_ukf_sequence(*args) == (OK, -1)
        return rtsys.get_allocation_stats().alloc - before

    ukf.run_ukf(loaded_motor, voltage[:10], current[:10], config)  # compiled
    was_enabled = _nrt_python.memsys_stats_enabled()
    _nrt_python.memsys_enable_stats()
    try:
        short, long = allocations(10), allocations(N_ROWS)
    finally:
        if not was_enabled:
            _nrt_python.memsys_disable_stats()
    assert long == short


@pytest.mark.parametrize("changes", [{"alpha": 0.0}, {"alpha": 1.5}, {"alpha": math.nan},
                                     {"beta": -1.0}, {"kappa": math.inf}, {"alpha": "1"},
                                     {"beta": True}])
def test_bad_settings_are_refused(changes):
    with pytest.raises(ParameterError):
        ukf.UkfSettings(**changes)


def test_kappa_needs_positive_n_plus_kappa():
    settings = ukf.UkfSettings(kappa=-5.0)
    with pytest.raises(ParameterError):
        settings.weights(5)
    assert settings.weights(6)[2] == pytest.approx(1.0)  # alpha^2 (6 - 5)
