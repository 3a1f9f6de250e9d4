"""The structured, allocation-free EKF kernel against a straightforward reference.

The reference below is the filter in its plainest form: general 5 x 5 products,
F P F^T + Q, K = P H^T S^-1, the Joseph form (I - K H) P (I - K H)^T + K R K^T,
a Cholesky check, and the ZOH model evaluated with ``cmath`` as in the module
docstring of :mod:`imekf.estimators.filter_model` (closed forms, no power
series). The kernel must give the same numbers to 1e-12 (relative to each
quantity's range).
"""

import cmath
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba.core.runtime import _nrt_python, rtsys
from sim_data import loaded_steady_state_log

from imekf.estimators import ekf_kernel as kernel
from imekf.estimators import filter_model as fm
from imekf.estimators.ekf import EkfConfig, ExtendedKalmanFilter, run_ekf
from imekf.motor.model import electrical_derivatives, model_coefficients
from imekf.motor.motor_file import load_motor
from imekf.motor.parameters import LM

MOTORS = {name: load_motor(name).pack() for name in ("paper-2.2kw", "motulator-2.2kw",
                                                     "simscape-4kw")}
H = np.hstack([np.eye(2), np.zeros((2, 3))])


# --- reference -------------------------------------------------------------------------

def reference_euler(x, u, params, T):
    d = electrical_derivatives(*x, *u, params)
    xi, eta, _, itr = model_coefficients(params)
    lm = params[LM]
    w, psi_ra, psi_rb = x[4], x[2], x[3]
    F = np.array([
        [1 - xi * T, 0, eta * T * itr, eta * T * w, eta * T * psi_rb],
        [0, 1 - xi * T, -eta * T * w, eta * T * itr, -eta * T * psi_ra],
        [lm * T * itr, 0, 1 - T * itr, -T * w, -T * psi_rb],
        [0, lm * T * itr, T * w, 1 - T * itr, T * psi_ra],
        [0, 0, 0, 0, 1.0],
    ])
    return np.append(x[:4] + T * np.array(d), x[4]), F


def _expm1(z):
    half_sin = math.sin(0.5 * z.imag)
    return complex(math.expm1(z.real) * math.cos(z.imag) - 2 * half_sin * half_sin,
                   math.exp(z.real) * math.sin(z.imag))


def reference_zoh(x, u, params, T):
    """The ZOH model in complex arithmetic with cmath's functions (closed forms only)."""
    xi, eta, b, itr = model_coefficients(params)
    lm = params[LM]
    w = x[4]
    i0, psi0, u = complex(x[0], x[1]), complex(x[2], x[3]), complex(*u)
    m11, m12, m21, m22 = complex(-xi), complex(eta * itr, -eta * w), complex(lm * itr), \
        complex(-itr, w)
    dm12, dm22 = complex(0, -eta), 1j
    s, h = 0.5 * (m11 + m22), 0.5 * (m11 - m22)
    q2 = h * h + m12 * m21
    q = cmath.sqrt(q2)
    ds, dh = 0.5 * dm22, -0.5 * dm22
    dq2 = 2 * h * dh + dm12 * m21
    e = cmath.exp(s * T)
    qT = q * T
    if abs(qT) < 1e-4:
        ch, g, dg_dq2 = 1 + 0.5 * qT * qT, T * (1 + qT * qT / 6), T**3 / 6
    else:
        ch, g = cmath.cosh(qT), cmath.sinh(qT) / q
        dg_dq2 = (T * ch - g) / (2 * q2)
    dch_dq2 = 0.5 * T * g
    p11, p12, p21, p22 = e * (ch + g * h), e * g * m12, e * g * m21, e * (ch - g * h)
    e_ch_minus_1 = 0.5 * (_expm1((s + q) * T) + _expm1((s - q) * T))
    det = m11 * m22 - m12 * m21
    w1 = (e_ch_minus_1 + e * g * h) * b * u
    w2 = p21 * b * u
    gu1, gu2 = (m22 * w1 - m12 * w2) / det, (-m21 * w1 + m11 * w2) / det
    i1, psi1 = p11 * i0 + p12 * psi0 + gu1, p21 * i0 + p22 * psi0 + gu2
    dch, dg = dch_dq2 * dq2, dg_dq2 * dq2
    dp11 = T * ds * p11 + e * (dch + dg * h + g * dh)
    dp12 = T * ds * p12 + e * (dg * m12 + g * dm12)
    dp21 = T * ds * p21 + e * (dg * m21)
    dp22 = T * ds * p22 + e * (dch - dg * h - g * dh)
    v1, v2 = dp11 * b * u - dm12 * gu2, dp21 * b * u - dm22 * gu2
    dgu1, dgu2 = (m22 * v1 - m12 * v2) / det, (-m21 * v1 + m11 * v2) / det
    di, dpsi = dp11 * i0 + dp12 * psi0 + dgu1, dp21 * i0 + dp22 * psi0 + dgu2

    def block(c):
        return np.array([[c.real, -c.imag], [c.imag, c.real]])

    F = np.zeros((5, 5))
    F[0:2, 0:2], F[0:2, 2:4], F[2:4, 0:2], F[2:4, 2:4] = block(p11), block(p12), block(p21), \
        block(p22)
    F[0:4, 4] = di.real, di.imag, dpsi.real, dpsi.imag
    F[4, 4] = 1.0
    return np.array([i1.real, i1.imag, psi1.real, psi1.imag, w]), F


def reference_update(x, P, z, R):
    S = H @ P @ H.T + R
    K = P @ H.T @ np.linalg.inv(S)
    innovation = z - H @ x
    IKH = np.eye(5) - K @ H
    P = IKH @ P @ IKH.T + K @ R @ K.T
    return x + K @ innovation, 0.5 * (P + P.T), innovation


def reference_run(params, voltage, current, config):
    model = reference_zoh if config.discretization == "zoh" else reference_euler
    Q, R, T = config.process_noise, config.measurement_covariance, config.resolved_sample_period
    x, P = np.array(config.initial_state), config.initial_covariance_matrix
    rows = []
    for k in range(len(current)):
        if k > 0:
            x, F = model(x, voltage[k - 1], params, T)
            P = F @ P @ F.T + Q
        x, P, innovation = reference_update(x, P, current[k], R)
        np.linalg.cholesky(P)  # the health check of the reference
        rows.append(np.concatenate([x, np.diag(P), innovation]))
    return np.array(rows)


# --- tests -----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def short_log(loaded_motor):
    voltage, current, _ = loaded_steady_state_log(loaded_motor, loaded_motor.rated_torque,
                                                  duration=0.15, settle=0.5)
    return voltage, current


def _as_rows(result):
    return np.column_stack([result.stator_current, result.rotor_flux, result.electrical_speed,
                            result.covariance_diagonal, result.innovation])


@pytest.mark.parametrize("discretization", ["euler", "zoh"])
def test_run_ekf_equals_the_reference(loaded_motor, short_log, discretization):
    voltage, current = short_log
    config = EkfConfig(discretization=discretization)
    got = _as_rows(run_ekf(loaded_motor, voltage, current, config))
    expected = reference_run(loaded_motor.pack(), voltage, current, config)
    scale = np.abs(expected).max(axis=0)
    np.testing.assert_allclose(got / scale, expected / scale, rtol=0, atol=1e-12)


states = st.tuples(
    st.floats(-20, 20), st.floats(-20, 20), st.floats(-1.5, 1.5), st.floats(-1.5, 1.5),
    st.floats(-3000, 3000),
)
voltages = st.tuples(st.floats(-400, 400), st.floats(-400, 400))


@settings(max_examples=150, deadline=None)
@given(states, voltages, st.sampled_from(sorted(MOTORS)),
       st.sampled_from([1e-6, 50e-6, 100e-6, 1e-3]))
def test_zoh_model_equals_the_cmath_reference(x, u, motor, T):
    """Same numbers as the first implementation, on both sides of the series bound
    (at 1 ms and high speed |qT|^2 and (omega_r T / 2)^2 exceed it)."""
    params = MOTORS[motor]
    expected_x, expected_F = reference_zoh(np.array(x), u, params, T)
    x_pred, F = np.zeros(5), np.zeros((5, 5))
    fm.zoh_predict(np.array(x), *u, params, T, x_pred, F)
    np.testing.assert_allclose(x_pred, expected_x, rtol=1e-12,
                               atol=1e-12 * np.abs(expected_x).max())
    column_scale = np.abs(expected_F).max(axis=0)
    np.testing.assert_allclose(F / column_scale, expected_F / column_scale, rtol=0, atol=1e-12)


@pytest.mark.parametrize("functions", ["series", "closed form"])
@pytest.mark.parametrize("angle", np.linspace(0, 2 * np.pi, 13))
def test_zoh_functions_at_the_series_bound(functions, angle):
    """cosh(qT) - 1, sinh(qT)/q, its derivative, cos - 1 and sin at the bound of
    the power series (where they are least accurate), both ways, against cmath."""
    T = 1e-4
    z = fm.ZOH_SERIES_BOUND * cmath.exp(1j * angle)  # (qT)^2
    theta = math.sqrt(fm.ZOH_SERIES_BOUND) * math.cos(angle)
    assert fm._in_series_range(z / T**2 * (1 - 1e-12), theta * (1 - 1e-12), T)
    assert not fm._in_series_range(z / T**2 * (1 + 1e-12), 0.0, T)
    evaluate = fm._series_functions if functions == "series" else fm._closed_form_functions
    (ch_minus_1, g, dg_dq2), (cos_m1, sin) = evaluate(z / T**2, theta, T)
    s = cmath.sqrt(z)
    assert abs(ch_minus_1 - (cmath.cosh(s) - 1)) < 1e-15
    assert abs(g - T * cmath.sinh(s) / s) < 1e-15 * T
    # d/dz of sinh(sqrt z)/sqrt z = (cosh - sinh/sqrt z) / (2 z)
    expected = T**3 * (cmath.cosh(s) - cmath.sinh(s) / s) / (2 * z)
    assert abs(dg_dq2 - expected) < 1e-14 * T**3
    assert abs(cos_m1 - (math.cos(theta) - 1)) < 1e-16
    assert abs(sin - math.sin(theta)) < 1e-16


@settings(max_examples=40, deadline=None)
@given(states, voltages, st.sampled_from(sorted(MOTORS)))
def test_model_entry_points_agree(x, u, motor):
    params, T = MOTORS[motor], 1e-4
    x = np.array(x)
    constants = fm.filter_constants(params, T)
    assert constants[:4] == model_coefficients(params) and constants[4] == params[LM]
    expected_x, expected_F = reference_euler(x, u, params, T)
    for code, function in ((fm.EULER, fm.euler_predict), (fm.ZOH, fm.zoh_predict)):
        results = [(np.zeros(5), np.zeros((5, 5))), (np.zeros(5), np.zeros((5, 5)))]
        function(x, *u, params, T, *results[0])
        fm.predict(code, x, *u, params, T, *results[1])
        prediction, rows = fm.model(code, tuple(x), *u, constants, T)
        results.append((np.array(prediction), np.vstack([np.reshape(rows, (4, 5)),
                                                         [0, 0, 0, 0, 1.0]])))
        for xp, F in results:
            np.testing.assert_array_equal(xp, results[0][0])
            np.testing.assert_array_equal(F, results[0][1])
        if code == fm.EULER:
            np.testing.assert_array_equal(results[0][0], expected_x)
            np.testing.assert_array_equal(results[0][1], expected_F)


@pytest.mark.parametrize("discretization", ["euler", "zoh"])
def test_public_step_equals_the_sequence(loaded_motor, short_log, discretization):
    voltage, current = short_log
    n = 400
    config = EkfConfig(discretization=discretization)
    whole = run_ekf(loaded_motor, voltage[:n], current[:n], config)
    ekf = ExtendedKalmanFilter(loaded_motor, config)
    ekf.correct(current[0])
    for k in range(1, n):
        ekf.step(voltage[k - 1], current[k])
    # the same formulas compiled in two functions: LLVM may fuse a different set of
    # multiply-adds (fastmath "contract"), so equal to the last bits, not to the bit
    np.testing.assert_allclose(ekf.state[4], whole.electrical_speed[-1], rtol=1e-13)
    np.testing.assert_allclose(np.diag(ekf.covariance), whole.covariance_diagonal[-1],
                               rtol=1e-13)


def test_no_allocation_per_step(loaded_motor, short_log):
    """The number of Numba allocations of a run does not grow with its length."""
    voltage, current = short_log
    config = EkfConfig()
    run_ekf(loaded_motor, voltage[:10], current[:10], config)  # compiled

    def allocations(n):
        args = (np.zeros(5), config.initial_covariance_matrix, voltage, current,
                config.process_noise, config.measurement_covariance, loaded_motor.pack(),
                config.resolved_sample_period, config.discretization_code, 0, n, np.empty((n, 5)),
                np.empty((n, 5)), np.empty((n, 2)), 0.0)
        before = rtsys.get_allocation_stats().alloc
        status, _ = kernel.run_sequence(*args)
        assert status == kernel.OK
        return rtsys.get_allocation_stats().alloc - before

    was_enabled = _nrt_python.memsys_stats_enabled()
    _nrt_python.memsys_enable_stats()  # Numba's allocation counters (off by default)
    try:
        short, long = allocations(10), allocations(len(current))
    finally:
        if not was_enabled:
            _nrt_python.memsys_disable_stats()
    assert long == short < 50


def _random_symmetric(rng, kind):
    B = rng.normal(size=(5, 5)) * rng.choice([1e-4, 1.0, 100.0], size=5)
    P = B @ B.T
    if kind == "indefinite":
        w, V = np.linalg.eigh(P)
        w[rng.integers(5)] = -abs(w).max() * rng.uniform(1e-6, 1)
        P = V @ np.diag(w) @ V.T
    elif kind == "zero row":
        j = rng.integers(5)
        P[j, :] = P[:, j] = 0.0
    return 0.5 * (P + P.T)


@pytest.mark.parametrize("kind", ["definite", "indefinite", "zero row"])
def test_positive_definiteness_test_agrees_with_numpy(kind):
    rng = np.random.default_rng({"definite": 1, "indefinite": 2, "zero row": 3}[kind])
    checked = 0
    for _ in range(300):
        P = _random_symmetric(rng, kind)
        for n in (5, 3):  # the 5 x 5 LDL^T and the general Cholesky path
            block = np.ascontiguousarray(P[:n, :n])
            eigenvalues = np.linalg.eigvalsh(block)
            if abs(eigenvalues.min()) < 1e-9 * abs(eigenvalues).max():
                if kind != "zero row":
                    continue  # too close to singular to call
            expected = bool(eigenvalues.min() > 0) and kind != "zero row"
            if kind == "zero row" and n == 3:
                continue
            assert kernel.is_positive_definite(block) == expected
            checked += 1
    assert checked >= 300


@pytest.mark.parametrize("where", [(0, 0), (4, 4), (3, 1), (1, 3), (2, 2)])
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_health_check_finds_every_non_finite_entry(where, value):
    x, P = np.ones(5), np.diag([1.0, 2.0, 0.1, 0.1, 400.0])
    P[where] = value
    assert kernel.check_health(x, P) == kernel.NOT_FINITE
    if where[0] >= where[1]:  # the loops' check, for a mirrored P
        P[where[::-1]] = value
        assert kernel.step_status(tuple(x), kernel.lower_triangle(P), True) == kernel.NOT_FINITE
    x[2] = value
    assert kernel.check_health(x, np.eye(5)) == kernel.NOT_FINITE
    assert kernel.step_status(tuple(x), kernel.lower_triangle(np.eye(5)),
                              True) == kernel.NOT_FINITE


def test_health_check_codes():
    x = np.zeros(5)
    assert kernel.check_health(x, np.eye(5)) == kernel.OK
    assert kernel.step_status(tuple(x), kernel.lower_triangle(np.eye(5)), True) == kernel.OK
    assert (kernel.step_status(tuple(x), kernel.lower_triangle(np.eye(5)), False)
            == kernel.INNOVATION_SINGULAR)
    P = np.eye(5)
    P[4, 4] = -1e-9
    assert kernel.check_health(x, P) == kernel.NOT_POSITIVE_DEFINITE
    assert kernel.step_status(tuple(x), kernel.lower_triangle(P), True) == (
        kernel.NOT_POSITIVE_DEFINITE)


def test_positive_definiteness_over_the_range_of_a_covariance():
    """Variances from 1e-30 to 1e12 (any filter in SI units) are neither
    overflowed nor underflowed by the test's minors."""
    rng = np.random.default_rng(4)
    for scale in (1e-30, 1e-12, 1.0, 1e12):
        B = rng.normal(size=(5, 5))
        P = scale * (B @ B.T + 0.1 * np.eye(5))
        assert kernel.is_positive_definite(P)
        P[4, 4] = -P[4, 4]
        assert not kernel.is_positive_definite(P)


def test_singular_update_leaves_the_estimate_alone():
    x, P = np.arange(5.0), np.diag([1.0, 1.0, 0.1, 0.1, 10.0])
    R = -2.0 * np.eye(2)  # S = P[0:2, 0:2] + R is negative definite
    innovation = np.array([7.0, 8.0])
    x0, P0 = x.copy(), P.copy()
    status = kernel.measurement_update(x, P, 0.5, 0.5, R, innovation)
    assert status == kernel.INNOVATION_SINGULAR
    np.testing.assert_array_equal(x, x0)
    np.testing.assert_array_equal(P, P0)
    np.testing.assert_array_equal(innovation, [7.0, 8.0])


def test_update_reads_the_lower_triangle_and_matches_the_general_formula():
    rng = np.random.default_rng(5)
    B = rng.normal(size=(5, 5))
    P = B @ B.T + np.eye(5)
    P[0, 3] += 0.01  # an upper entry: not read, the matrix is taken as symmetric
    x, R = rng.normal(size=5), 0.01 * np.eye(2)
    z = rng.normal(size=2)
    symmetric = np.tril(P) + np.tril(P, -1).T
    S = H @ symmetric @ H.T + R
    K = symmetric @ H.T @ np.linalg.inv(S)
    IKH = np.eye(5) - K @ H
    expected = IKH @ symmetric @ IKH.T + K @ R @ K.T
    got_x, got_P = x.copy(), P.copy()
    kernel.measurement_update(got_x, got_P, *z, R, np.zeros(2))
    np.testing.assert_allclose(got_P, 0.5 * (expected + expected.T), rtol=1e-12, atol=1e-14)
    np.testing.assert_array_equal(got_P, got_P.T)
    np.testing.assert_allclose(got_x, x + K @ (z - H @ x), rtol=1e-12)
