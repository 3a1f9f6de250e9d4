"""The estimator registry: one workspace shape, an explicit branch per code, any estimator
over a record, and the general recursion of the variants equal to the paper's kernel."""

import numpy as np
import pytest
from numba import njit
from sim_data import loaded_steady_state_log

from imekf.errors import ParameterError
from imekf.estimators import ekf_kernel as kernel
from imekf.estimators.ekf import EkfConfig, run_ekf
from imekf.estimators.filter_model import ZOH, filter_constants, predict
from imekf.estimators.record import run_estimator
from imekf.estimators.registry import (
    LOOP_FAMILIES,
    REGISTRY,
    AnyEstimatorInLoop,
    EstimatorSettings,
    FluxModelInLoop,
    PaperEkfInLoop,
    SaturationEkfInLoop,
    UnscentedInLoop,
    VariantEkfInLoop,
    estimator_names,
    estimator_step,
    loop_estimator,
    loop_estimator_step,
    make_workspace,
)
from imekf.estimators.status import OK, UNKNOWN_ESTIMATOR
from imekf.motor.motor_file import load_motor

MOTOR = load_motor("motulator-2.2kw")
T = 1e-4


@pytest.fixture(scope="module")
def loaded_log():
    return loaded_steady_state_log(MOTOR, 0.5 * MOTOR.rated_torque, duration=1.0)


def _workspace(name, x0=(0.1, -0.2, 0.8, 0.1, 100.0)):
    return make_workspace(name, EkfConfig(), EstimatorSettings(), MOTOR, np.array(x0))


def _arrays(workspace) -> list[np.ndarray]:
    """Every array of a workspace, its named work arrays' included."""
    if isinstance(workspace, np.ndarray):
        return [workspace]
    return [a for part in workspace for a in _arrays(part)]


def test_every_workspace_is_sized_from_its_spec_and_typed_alike():
    """Sizes from the declaration (no ceiling), one Numba type for all: one loop compiles
    for every estimator."""
    import numba

    from imekf.estimators.ekf_kernel import kalman_views
    from imekf.estimators.registry import unscented_views

    types = set()
    for name, spec in REGISTRY.items():
        ws = _workspace(name)
        n, m = spec.covariance_states, spec.measurements
        assert ws.state.shape == (spec.state_length,), name
        assert spec.state_length >= spec.state_size + spec.memory
        assert ws.covariance.shape == ws.process_noise.shape == (n, n), name
        assert ws.measurement_noise.shape == (m, m) and ws.innovation.shape == (m,), name
        assert ws.work.shape == (spec.work_size,), name
        if spec.unscented:  # the weights in place: the mean weights sum to 1
            work = unscented_views(ws.work, n, m)
            assert work.buffers.sigmas.shape == (2 * n + 1, n) and work.spread[0] > 0
            assert work.weights_mean.sum() == pytest.approx(1.0, abs=1e-12)
            parts = [work.weights_mean, work.weights_covariance, work.spread, *work.buffers]
            assert sum(a.size for a in parts) == ws.work.size
        elif spec.covariance_size:  # views that tile the array, none overlapping
            work = kalman_views(ws.work, n, m, spec.state_length)
            assert work.gain.shape == (n, m) and work.predicted.shape == ws.state.shape
            assert sum(a.size for a in work) == ws.work.size
            for k, a in enumerate(work):
                a[...] = k + 1
            assert sorted(set(ws.work)) == list(range(1, len(work) + 1))
        else:
            assert spec.work_size == 0
        types.add(numba.typeof(ws))
    assert len(types) == 1, types
    assert REGISTRY["ekf-rs-rr"].covariance_states == 7
    assert REGISTRY["ekf-rr"].measurements == 3 and REGISTRY["mras"].state_length == 14


def test_codes_are_unique_and_each_has_its_own_branch():
    params = MOTOR.pack()
    constants = filter_constants(params, T)
    assert len({spec.code for spec in REGISTRY.values()}) == len(REGISTRY)
    for name, spec in REGISTRY.items():
        ws = _workspace(name)
        before = ws.state.copy()
        status = estimator_step(spec.code, ws, 10.0, -5.0, 0.1, -0.2, 100.0, params, constants,
                                T, ZOH)
        assert status == OK, name
        assert not np.array_equal(ws.state, before), f"{name}: the step changed nothing"
    unknown = max(spec.code for spec in REGISTRY.values()) + 1
    ws = _workspace("ekf")
    before = ws.state.copy()
    assert estimator_step(unknown, ws, 10.0, -5.0, 0.1, -0.2, 100.0, params, constants, T,
                          ZOH) == UNKNOWN_ESTIMATOR
    np.testing.assert_array_equal(ws.state, before)


def test_the_paper_filter_through_the_registry_is_the_kernel(loaded_log):
    """estimator_step's EKF branch on the oversized workspace = run_ekf to 1e-12."""
    voltage, current, _ = loaded_log
    config = EkfConfig()
    reference = run_ekf(MOTOR, voltage, current, config)
    ws = make_workspace("ekf", config, EstimatorSettings(), MOTOR, np.zeros(5))
    # run_ekf's row 0 is the initial state corrected with current 0
    kernel.measurement_update(ws.state, ws.covariance, current[0, 0], current[0, 1],
                              ws.measurement_noise, ws.innovation)
    params = MOTOR.pack()
    constants = filter_constants(params, T)
    speed = np.empty(len(current))
    speed[0] = ws.state[4]
    for k in range(1, len(current)):
        assert estimator_step(0, ws, voltage[k - 1, 0], voltage[k - 1, 1], current[k, 0],
                              current[k, 1], 0.0, params, constants, T, ZOH) == OK
        speed[k] = ws.state[4]
    np.testing.assert_allclose(speed, reference.electrical_speed, rtol=0, atol=1e-12 * 300)
    np.testing.assert_allclose(ws.state[2:4], reference.rotor_flux[-1], rtol=0, atol=1e-12)


def test_the_general_recursion_equals_the_paper_kernel():
    """covariance_predict + joseph_update with n = 5, C = [I2 0] give ekf_step's result."""
    rng = np.random.default_rng(3)
    params = MOTOR.pack()
    constants = filter_constants(params, T)
    config = EkfConfig()
    Q, R = config.process_noise, config.measurement_covariance
    for _ in range(20):
        x = rng.normal([0, 0, 0.5, 0.5, 100], [5, 5, 0.3, 0.3, 100])
        B = rng.normal(size=(5, 5)) * [0.1, 0.1, 0.01, 0.01, 5.0]
        P = B @ B.T + 1e-6 * np.eye(5)
        u_a, u_b, z_sa, z_sb = rng.normal(0, [100, 100, 5, 5])
        x_fast, P_fast = x.copy(), P.copy()
        assert kernel.ekf_step(x_fast, P_fast, u_a, u_b, z_sa, z_sb, Q, R, constants, T, ZOH,
                               np.zeros(2)) == OK
        x_general, P_general = np.zeros(5), P.copy()
        A = np.zeros((5, 5))
        predict(ZOH, x, u_a, u_b, params, T, x_general, A)
        work = kernel.kalman_work(5, 2)
        kernel.covariance_predict(5, A, P_general, Q, work)
        assert kernel.joseph_update(5, x_general, P_general, np.array([z_sa, z_sb]), (0, 1), 2,
                                    R, work, np.zeros(2)) == OK
        scale = np.sqrt(np.outer(np.diag(P_fast), np.diag(P_fast)))
        # the same arithmetic in another order (and fused multiply-adds in the kernel):
        # equal to rounding, measured on the scale of the state
        np.testing.assert_allclose(x_general, x_fast, rtol=0,
                                   atol=1e-11 * np.abs(x_fast).max())
        np.testing.assert_array_less(np.abs(P_general - P_fast), 1e-10 * scale)


def test_the_ukf_through_the_registry_is_its_step(loaded_log):
    """The registry's UKF over a record (estimator_step in run_record, row 0 the initial
    state) = ukf_step called row by row with the weights of the settings' alpha, beta
    and kappa."""
    from imekf.estimators.ukf import UKF, UkfSettings, ukf_buffers, ukf_step

    voltage, current, _ = loaded_log
    voltage, current = voltage[:3000], current[:3000]
    config = EkfConfig()
    params = MOTOR.pack()
    constants = filter_constants(params, T)
    for settings in (EstimatorSettings(), EstimatorSettings(ukf_alpha=0.5, ukf_kappa=1.0)):
        ours = run_estimator(MOTOR, voltage, current, "ukf", config, settings=settings)
        Wm, Wc, spread = UkfSettings(settings.ukf_alpha, settings.ukf_beta,
                                     settings.ukf_kappa).weights(5)
        x, P = np.array(config.initial_state), config.initial_covariance_matrix.copy()
        buffers, innovation = ukf_buffers(5, 2), np.zeros(2)
        speed = [x[4]]
        for k in range(1, len(current)):
            assert ukf_step(x, P, *voltage[k - 1], *current[k], config.process_noise,
                            config.measurement_covariance, constants, T, ZOH, Wm, Wc, spread,
                            buffers, innovation) == OK
            speed.append(x[4])
        np.testing.assert_allclose(ours.electrical_speed, speed, rtol=0,
                                   atol=1e-12 * np.ptp(speed))
        np.testing.assert_allclose(ours.rotor_flux[-1], x[2:4], rtol=0, atol=1e-12)
    assert REGISTRY["ukf"].code == UKF
    with pytest.raises(ParameterError, match="kappa"):
        make_workspace("ukf", config, EstimatorSettings(ukf_kappa=-5.0), MOTOR, np.zeros(5))


def test_run_estimator_runs_each_sensorless_estimator_on_a_log(loaded_log):
    voltage, current, truth = loaded_log
    names = estimator_names(needs_true_speed=False)
    assert "ekf" in names and "mras" in names and "ekf-rr" not in names
    tail = slice(-2000, None)
    for name in names:
        # start each from the true initial speed and flux, as a log of a running drive allows
        config = EkfConfig(initial_state=tuple(truth[0]),
                           initial_covariance=(1.0, 1.0, 1e-3, 1e-3, 10.0))
        result = run_estimator(MOTOR, voltage, current, name, config)
        assert result.estimator == name
        error = result.electrical_speed[tail] - truth[tail, 4]
        # ekf-rr-sensorless trades speed for R_r (unobservable pair): it runs, but drifts;
        # so do the R_s-and-R_r filters on a log without the flux-reference injection
        drifting = ("ekf-rr-sensorless", "ekf-rs-rr", "ekf-sat-rs-rr", "ekf-sat-rs-rr-load")
        bound = 0.05 if name in drifting else 0.01
        assert np.abs(error).mean() < bound * MOTOR.rated_electrical_speed, name
        assert list(result.extra_states) == [e.key for e in REGISTRY[name].extras]
        if REGISTRY[name].covariance_size == 0:
            assert np.isnan(result.covariance_diagonal).all()
    load = run_estimator(MOTOR, voltage, current, "ekf-load",
                         EkfConfig(initial_state=tuple(truth[0])))
    assert load.extra_states["load_torque"][tail].mean() == pytest.approx(0.5 * MOTOR.rated_torque,
                                                          abs=0.05 * MOTOR.rated_torque)


@pytest.mark.parametrize("name", ["ekf-rr", "current-model", "kalman"])
def test_run_estimator_refuses_what_a_log_cannot_run(loaded_log, name):
    voltage, current, _ = loaded_log
    with pytest.raises(ParameterError, match="ekf-load"):
        run_estimator(MOTOR, voltage, current, name)


def test_variant_q_densities_scale_with_the_sample_period(loaded_motor):
    from imekf.estimators.ekf import EkfConfig
    from imekf.estimators.registry import EstimatorSettings, make_workspace

    settings = EstimatorSettings()
    q = {}
    for T in (100e-6, 200e-6):
        for name in ("ekf-load", "ekf-rr"):
            ws = make_workspace(name, EkfConfig(sample_period=T), settings, loaded_motor,
                                np.zeros(5))
            q[name, T] = np.diag(ws.process_noise)[:6].copy()
    # at 100 us the per-step values tuned there
    assert q["ekf-load", 100e-6][4:6] == pytest.approx([0.05**2, 0.02**2], rel=1e-12)
    assert q["ekf-rr", 100e-6][5] == pytest.approx(1e-4**2, rel=1e-12)
    for name in ("ekf-load", "ekf-rr"):
        assert q[name, 200e-6] == pytest.approx(2.0 * q[name, 100e-6], rel=1e-12)


@njit(cache=True)
def _steps_in_a_loop(estimator, ws, voltage, current, params, constants):
    """loop_estimator_step as a compiled loop calls it."""
    for k in range(1, current.shape[0]):
        status = loop_estimator_step(estimator, ws, voltage[k - 1, 0], voltage[k - 1, 1],
                                     current[k, 0], current[k, 1], 100.0, params, constants,
                                     1e-4, 1)
        if status != 0:
            return status
    return 0


FAMILY_OF = {"ekf": PaperEkfInLoop, "ekf-rs-rr": VariantEkfInLoop, "ekf-load": VariantEkfInLoop,
             "mras": FluxModelInLoop, "current-model": FluxModelInLoop,
             "ekf-sat": SaturationEkfInLoop, "ukf": UnscentedInLoop}


def test_every_estimator_has_a_loop_family_of_its_own_kind():
    """Each registry code is in exactly one family, so that no run compiles the loop of
    every estimator; a code of none gets that loop."""
    codes = [code for _, family_codes, _ in LOOP_FAMILIES for code in family_codes]
    assert sorted(codes) == sorted(spec.code for spec in REGISTRY.values())
    assert isinstance(loop_estimator(999), AnyEstimatorInLoop)


@pytest.mark.parametrize("name", list(FAMILY_OF))
def test_the_loop_estimator_step_is_the_estimator_step_bit_for_bit(loaded_log, name):
    """Each family of estimators has a loop of its own (its step alone, chosen by the
    argument's type when the loop is compiled). It gives estimator_step's numbers,
    compiled and in plain Python."""
    voltage, current, _ = loaded_log
    voltage, current = voltage[:400], current[:400]
    code = REGISTRY[name].code
    estimator = loop_estimator(code)
    assert isinstance(estimator, FAMILY_OF[name])
    assert estimator.code == code
    params = MOTOR.pack()
    constants = filter_constants(params, T)
    reference = _workspace(name)
    for k in range(1, len(current)):
        assert estimator_step(code, reference, voltage[k - 1, 0], voltage[k - 1, 1],
                              current[k, 0], current[k, 1], 100.0, params, constants, T,
                              ZOH) == OK
    compiled = _workspace(name)
    assert _steps_in_a_loop(estimator, compiled, voltage, current, params, constants) == OK
    plain = _workspace(name)
    for k in range(1, len(current)):
        assert loop_estimator_step(estimator, plain, voltage[k - 1, 0], voltage[k - 1, 1],
                                   current[k, 0], current[k, 1], 100.0, params, constants, T,
                                   ZOH) == OK
    for ws in (compiled, plain):
        for a, b in zip(_arrays(ws), _arrays(reference), strict=True):
            assert np.array_equal(a, b, equal_nan=True), name
