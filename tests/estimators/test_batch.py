"""Many filters at once: each member is run_ekf on its data; a divergence stays local."""

import numba
import numpy as np
import pytest
from sim_data import loaded_steady_state_log

from imekf.errors import ParameterError
from imekf.estimators import ekf_kernel as kernel
from imekf.estimators.batch import run_ekf_batch
from imekf.estimators.ekf import EkfConfig, run_ekf


@pytest.fixture(scope="module")
def logs(loaded_motor):
    """Two short records of the loaded motor (rated and half load), 1500 samples each."""
    out = []
    for seed, load in ((1, 1.0), (2, 0.5)):
        voltage, current, _ = loaded_steady_state_log(
            loaded_motor, load * loaded_motor.rated_torque, duration=0.15, settle=0.5, seed=seed)
        out.append((voltage, current))
    return out


def _final(result):
    return np.concatenate([result.stator_current[-1], result.rotor_flux[-1],
                           [result.electrical_speed[-1]]])


@pytest.mark.parametrize("discretization", ["euler", "zoh"])
def test_each_member_is_run_ekf(loaded_motor, logs, discretization):
    config = EkfConfig(discretization=discretization)
    motors = [loaded_motor, loaded_motor.with_changes(rotor_resistance=1.2 *
                                                      loaded_motor.rotor_resistance),
              loaded_motor.with_changes(stator_resistance=0.9 * loaded_motor.stator_resistance)]
    q = np.array([np.diag(config.process_noise), np.diag(config.process_noise),
                  np.diag(config.process_noise) * [1, 1, 4, 4, 0.25]])
    r = np.array([[0.05**2] * 2, [0.03**2] * 2, [0.05**2, 0.04**2]])
    voltage = np.stack([logs[0][0], logs[1][0], logs[0][0]])
    current = np.stack([logs[0][1], logs[1][1], logs[0][1]])
    batch = run_ekf_batch(motors, voltage, current, config, process_noise=q,
                          measurement_noise=r, keep_speed=True)
    assert (batch.status == kernel.OK).all() and (batch.divergence_index == -1).all()
    for f in range(3):
        T = config.resolved_sample_period
        member = config.with_changes(process_noise_current_density=q[f, 0] / T,
                                     process_noise_flux_density=q[f, 2] / T,
                                     process_noise_speed_density=q[f, 4] / T)
        if r[f, 0] != r[f, 1]:  # EkfConfig has one R entry: compare with the kernel directly
            reference = _run_sequence(motors[f], voltage[f], current[f], member,
                                      np.diag(r[f]))
            np.testing.assert_allclose(batch.speed[f], reference[:, 4], rtol=1e-12, atol=0)
            continue
        member = member.with_changes(measurement_noise=r[f, 0])
        expected = run_ekf(motors[f], voltage[f], current[f], member)
        np.testing.assert_allclose(batch.speed[f], expected.electrical_speed, rtol=1e-12,
                                   atol=0)
        np.testing.assert_allclose(batch.state[f], _final(expected), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(np.diag(batch.covariance[f]),
                                   expected.covariance_diagonal[-1], rtol=1e-12)


def _run_sequence(motor, voltage, current, config, R):
    n = len(current)
    states = np.empty((n, 5))
    status, _ = kernel.run_sequence(
        np.array(config.initial_state), config.initial_covariance_matrix, voltage, current,
        config.process_noise, R, motor.pack(), config.resolved_sample_period,
        config.discretization_code, 0, n, states, np.empty((n, 5)), np.empty((n, 2)), 0.0)
    assert status == kernel.OK
    return states


def test_a_shared_record_and_packed_parameters(loaded_motor, logs):
    voltage, current = logs[0]
    params = np.stack([loaded_motor.pack()] * 4)
    params[1:, 1] *= [0.8, 1.0, 1.25]  # rotor resistance sweep
    batch = run_ekf_batch(params, voltage, current, initial_state=np.zeros((4, 5)))
    assert batch.state.shape == (4, 5) and batch.covariance.shape == (4, 5, 5)
    assert batch.speed is None
    for f in (0, 3):
        motor = loaded_motor.with_changes(rotor_resistance=float(params[f, 1]))
        expected = run_ekf(motor, voltage, current)
        np.testing.assert_allclose(batch.state[f], _final(expected), rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(batch.state[0], batch.state[2])
    assert not np.array_equal(batch.state[0], batch.state[1])


def test_a_diverging_member_is_reported_and_the_others_are_untouched(loaded_motor, logs):
    voltage, current = logs[0]
    bad = current.copy()
    bad[700, 1] = np.nan
    batch = run_ekf_batch(loaded_motor, np.stack([voltage] * 3),
                          np.stack([current, bad, current]), keep_speed=True)
    np.testing.assert_array_equal(batch.status, [kernel.OK, kernel.NOT_FINITE, kernel.OK])
    np.testing.assert_array_equal(batch.divergence_index, [-1, 700, -1])
    np.testing.assert_array_equal(batch.diverged, [False, True, False])
    assert batch.messages()[1] == kernel.status_message(kernel.NOT_FINITE)
    expected = run_ekf(loaded_motor, voltage, current)
    for f in (0, 2):
        np.testing.assert_array_equal(batch.speed[f], expected.electrical_speed)
    np.testing.assert_array_equal(batch.speed[1, :700], expected.electrical_speed[:700])
    assert np.isnan(batch.speed[1, 700:]).all()


def test_threads_setting_is_restored(loaded_motor, logs):
    voltage, current = logs[0]
    before = numba.get_num_threads()
    one = run_ekf_batch(loaded_motor, voltage[:300], current[:300],
                        initial_state=np.zeros((8, 5)), threads=1)
    assert numba.get_num_threads() == before
    every = run_ekf_batch(loaded_motor, voltage[:300], current[:300],
                          initial_state=np.zeros((8, 5)))
    np.testing.assert_array_equal(one.state, every.state)


@pytest.mark.parametrize("kwargs, message", [
    ({"process_noise": [1.0, 1.0]}, "process_noise"),
    ({"process_noise": [[1.0] * 5] * 3, "measurement_noise": [[0.1, 0.1]] * 2}, "disagree"),
    ({"measurement_noise": -1.0}, "measurement_noise"),
    ({"initial_covariance": [1.0, 1.0, 1.0, 1.0, np.inf]}, "initial_covariance"),
])
def test_bad_settings_are_refused(loaded_motor, logs, kwargs, message):
    voltage, current = logs[0]
    with pytest.raises(ParameterError, match=message):
        run_ekf_batch(loaded_motor, voltage[:50], current[:50], **kwargs)


def test_bad_records_and_motors_are_refused(loaded_motor, logs):
    voltage, current = logs[0]
    with pytest.raises(ParameterError, match="stator_current"):
        run_ekf_batch(loaded_motor, voltage[:50], current[:50, 0])
    with pytest.raises(ParameterError, match="records differ"):
        run_ekf_batch(loaded_motor, voltage[:50], current[:40])
    with pytest.raises(ParameterError, match="packed"):
        run_ekf_batch(np.ones((2, 3)), voltage[:50], current[:50])
    bad = loaded_motor.pack()
    bad[4] = bad[2] * 2  # Lm above Ls
    with pytest.raises(ParameterError, match="packed"):
        run_ekf_batch(bad, voltage[:50], current[:50])
    with pytest.raises(ParameterError, match="motors"):
        run_ekf_batch("motor", voltage[:50], current[:50])


def test_without_lanes_each_filter_is_run_ekf_bit_for_bit(loaded_motor, logs):
    """``lanes=False`` runs a batch of more than one lane group filter by filter, each as
    :func:`run_ekf` does; the lanes round differently, within 1e-9 of the speed's range."""
    from imekf.estimators.batch_lanes import LANES

    config = EkfConfig()
    motors = [loaded_motor.with_changes(rotor_resistance=(1 + 0.02 * f)
                                        * loaded_motor.rotor_resistance)
              for f in range(LANES + 1)]
    voltage, current = logs[0]
    alone = run_ekf_batch(motors, voltage, current, config, keep_speed=True, lanes=False)
    lanes = run_ekf_batch(motors, voltage, current, config, keep_speed=True)
    for f in (0, LANES - 1, LANES):
        expected = run_ekf(motors[f], voltage, current, config).electrical_speed
        np.testing.assert_array_equal(alone.speed[f], expected)
        np.testing.assert_allclose(lanes.speed[f], expected, rtol=0,
                                   atol=1e-9 * np.ptp(expected))
