"""The lane (SIMD) path of run_ekf_batch: each member is run_ekf on its data, divergence local."""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from sim_data import loaded_steady_state_log

from imekf.estimators import ekf_kernel as kernel
from imekf.estimators.batch import run_ekf_batch
from imekf.estimators.batch_lanes import LANES
from imekf.estimators.ekf import EkfConfig
from imekf.estimators.filter_model import filter_constants, zoh_in_series_range

N_FILTERS = 2 * LANES + 3  # two groups of lanes and a remainder on the per-filter path


@pytest.fixture(scope="module")
def logs(loaded_motor):
    """Two records of the loaded motor (rated and half load), 600 samples each."""
    out = []
    for seed, load in ((1, 1.0), (2, 0.5)):
        voltage, current, _ = loaded_steady_state_log(
            loaded_motor, load * loaded_motor.rated_torque, duration=0.06, settle=0.5, seed=seed)
        out.append((voltage, current))
    return out


def _settings(motor, config, n_filters):
    """Per-filter motors, Q, R, x0 and P0, all different."""
    rng = np.random.default_rng(7)
    params = np.stack([motor.pack()] * n_filters)
    params[:, 0] *= rng.uniform(0.9, 1.1, n_filters)  # Rs
    params[:, 1] *= rng.uniform(0.8, 1.25, n_filters)  # Rr
    q = np.diag(config.process_noise) * rng.uniform(0.5, 2.0, (n_filters, 5))
    r = np.diag(config.measurement_covariance) * rng.uniform(0.5, 2.0, (n_filters, 2))
    x0 = np.zeros((n_filters, 5))
    x0[:, 4] = rng.uniform(-50.0, 50.0, n_filters)
    p0 = np.asarray(config.initial_covariance) * rng.uniform(0.5, 2.0, (n_filters, 5))
    return params, q, r, x0, p0


def _reference(params, q, r, x0, p0, voltage, current, config):
    """run_ekf's compiled loop (run_sequence) for one member: states and covariance diagonals."""
    n = len(current)
    states, diagonal = np.empty((n, 5)), np.empty((n, 5))
    P = np.diag(p0)
    status, index = kernel.run_sequence(
        x0.copy(), P, voltage, current, np.diag(q), np.diag(r), params,
        config.resolved_sample_period, config.discretization_code, 0, n, states, diagonal,
        np.empty((n, 2)), 0.0)
    return status, index, states, diagonal, P


# The lanes run the kernel's functions, but LLVM may fuse other multiply-adds in the
# vector loop than in the scalar one: equal to rounding, which the filter's start-up
# transient amplifies to a few 1e-12 of the speed scale.
AGREEMENT = 1e-10


def _assert_member(batch, f, reference):
    status, index, states, diagonal, P = reference
    assert batch.status[f] == status and batch.divergence_index[f] == index
    scale = np.abs(states).max(axis=0)
    np.testing.assert_array_less(np.abs(batch.speed[f] - states[:, 4]), AGREEMENT * scale[4])
    np.testing.assert_array_less(np.abs(batch.state[f] - states[-1]),
                                  AGREEMENT * scale + 1e-300)
    # each entry on the scale sqrt(P_ii P_jj) of its row and column (an entry far
    # below that scale carries the cancellation error of the sums that form it)
    scale = np.sqrt(np.outer(np.diag(P), np.diag(P)))
    np.testing.assert_array_less(np.abs(batch.covariance[f] - P), AGREEMENT * scale)
    np.testing.assert_array_equal(batch.covariance[f], batch.covariance[f].T)


@pytest.mark.parametrize("discretization", ["euler", "zoh"])
def test_each_lane_is_run_ekf(loaded_motor, logs, discretization):
    config = EkfConfig(discretization=discretization)
    params, q, r, x0, p0 = _settings(loaded_motor, config, N_FILTERS)
    records = [logs[f % 2] for f in range(N_FILTERS)]
    voltage = np.stack([v for v, _ in records])
    current = np.stack([c for _, c in records])
    batch = run_ekf_batch(params, voltage, current, config, process_noise=q,
                          measurement_noise=r, initial_state=x0, initial_covariance=p0,
                          keep_speed=True)
    assert (batch.status == kernel.OK).all()
    for f in range(N_FILTERS):
        _assert_member(batch, f, _reference(params[f], q[f], r[f], x0[f], p0[f], voltage[f],
                                            current[f], config))


@pytest.mark.parametrize("discretization", ["euler", "zoh"])
def test_a_diverging_lane_is_reported_and_the_others_are_untouched(loaded_motor, logs,
                                                                   discretization):
    config = EkfConfig(discretization=discretization)
    n_filters = LANES + 1
    params, q, r, x0, p0 = _settings(loaded_motor, config, n_filters)
    voltage, current = logs[0]
    voltages = np.stack([voltage] * n_filters)
    currents = np.stack([current] * n_filters)
    bad = 3  # a lane of the first group
    currents[bad, 400, 0] = np.nan
    currents[LANES, 500, 1] = np.nan  # and the member on the per-filter path
    batch = run_ekf_batch(params, voltages, currents, config, process_noise=q,
                          measurement_noise=r, initial_state=x0, initial_covariance=p0,
                          keep_speed=True)
    expected_status = np.full(n_filters, kernel.OK)
    expected_status[[bad, LANES]] = kernel.NOT_FINITE
    np.testing.assert_array_equal(batch.status, expected_status)
    expected_index = np.full(n_filters, -1)
    expected_index[bad], expected_index[LANES] = 400, 500
    np.testing.assert_array_equal(batch.divergence_index, expected_index)
    assert np.isnan(batch.speed[bad, 400:]).all() and np.isnan(batch.speed[LANES, 500:]).all()
    for f in range(n_filters):
        reference = _reference(params[f], q[f], r[f], x0[f], p0[f], voltages[f], currents[f],
                               config)
        if f in (bad, LANES):
            k = expected_index[f]
            states = reference[2]
            np.testing.assert_allclose(batch.speed[f, :k], states[:k, 4], rtol=AGREEMENT)
            assert np.isnan(batch.state[f, :2]).all()  # the state at the failing sample
            continue
        _assert_member(batch, f, reference)


def test_all_lanes_diverging_end_the_group(loaded_motor, logs):
    voltage, current = logs[0]
    bad = np.stack([current] * LANES)
    bad[np.arange(LANES), 100 + np.arange(LANES), 0] = np.nan  # lane l fails at sample 100 + l
    batch = run_ekf_batch(loaded_motor, np.stack([voltage] * LANES), bad, keep_speed=True)
    np.testing.assert_array_equal(batch.divergence_index, 100 + np.arange(LANES))
    assert (batch.status == kernel.NOT_FINITE).all()
    for f in range(LANES):
        assert np.isnan(batch.speed[f, 100 + f:]).all()
        assert np.isfinite(batch.speed[f, :100 + f]).all()


def test_lanes_run_uncompiled():
    """NUMBA_DISABLE_JIT=1: the lane path in plain Python gives the compiled numbers."""
    script = textwrap.dedent("""
        import json, sys
        import numpy as np
        sys.path.insert(0, "tests")
        from sim_data import loaded_steady_state_log
        from imekf.motor.motor_file import load_motor
        from imekf.estimators.ekf import EkfConfig
        from imekf.estimators.batch import run_ekf_batch
        from imekf.estimators.batch_lanes import LANES
        motor = load_motor("motulator-2.2kw")
        v, c, _ = loaded_steady_state_log(motor, motor.rated_torque, 0.002, settle=0.02)
        c = np.stack([c] * (LANES + 1))
        c[2, 10, 0] = np.nan
        x0 = np.zeros((LANES + 1, 5))
        x0[:, 4] = np.arange(LANES + 1)
        out = {}
        for d in ("euler", "zoh"):
            b = run_ekf_batch(motor, np.stack([v] * (LANES + 1)), c, EkfConfig(discretization=d),
                              initial_state=x0, keep_speed=True)
            out[d] = [np.nan_to_num(b.speed, nan=-1.0).tolist(), b.status.tolist(),
                      b.divergence_index.tolist()]
        print(json.dumps(out))
    """)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    runs = {}
    for jit in ("1", "0"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=jit)
        proc = subprocess.run([sys.executable, "-c", script], cwd=root, env=env,
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
        runs[jit] = json.loads(proc.stdout.strip().splitlines()[-1])
    for d in ("euler", "zoh"):
        plain, compiled = runs["1"][d], runs["0"][d]
        np.testing.assert_allclose(plain[0], compiled[0], rtol=1e-12, atol=1e-9)
        assert plain[1] == compiled[1] and plain[2] == compiled[2]
        assert compiled[1][2] == kernel.NOT_FINITE and compiled[2][2] == 10


def test_lanes_outside_the_zoh_series_range_use_the_closed_forms(loaded_motor):
    """At T = 2 ms the rated speed (301 electrical rad/s) puts (omega_r T / 2)^2 at
    0.09, beyond ZOH_SERIES_BOUND (1/16): the lanes must take the closed-form ZOH
    (zoh_model) there, and every member still equals run_ekf's loop. (With the
    Euler model or the series in that branch the members differ by percent.)"""
    T = 2e-3
    voltage, current, _ = loaded_steady_state_log(loaded_motor, 0.5 * loaded_motor.rated_torque,
                                                  duration=0.4, sample_period=T, settle=1.0)
    config = EkfConfig(sample_period=T, discretization="zoh")
    params, q, r, x0, p0 = _settings(loaded_motor, config, LANES)
    x0[:, 4] = 250.0  # near the speed: no start-up transient to amplify rounding
    batch = run_ekf_batch(params, voltage, current, config, process_noise=q,
                          measurement_noise=r, initial_state=x0, initial_covariance=p0,
                          keep_speed=True)
    assert (batch.status == kernel.OK).all()
    constants = filter_constants(params[0], T)
    outside = [not zoh_in_series_range(w, constants, T) for w in batch.speed[0]]
    assert np.mean(outside) > 0.9  # the fallback is what runs
    for f in range(LANES):
        _assert_member(batch, f, _reference(params[f], q[f], r[f], x0[f], p0[f], voltage,
                                            current, config))
