"""The shortcuts of the compiled step against the forms they replace.

- the 4-term ZOH series below ``ZOH_SHORT_SERIES_BOUND`` against the 6-term ones
  and cmath;
- the two scalar Joseph updates of ``sequential_correction`` (diagonal R) against
  the 2 x 2 update of ``correction`` and the textbook formula;
- the finiteness test from one sum against every non-finite entry;
- the ZOH model as 12 coefficients against the model (the loop that reuses them:
  ``test_zoh_reuse.py``);
- all of it in plain Python (``NUMBA_DISABLE_JIT=1``) against the compiled code.
"""

import cmath
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imekf.estimators import ekf_kernel as kernel
from imekf.estimators import filter_model as fm
from imekf.motor.motor_file import load_motor

MOTORS = {name: load_motor(name).pack() for name in ("paper-2.2kw", "motulator-2.2kw",
                                                     "simscape-4kw")}
H = np.hstack([np.eye(2), np.zeros((2, 3))])


# --- the short series ------------------------------------------------------------------

@pytest.mark.parametrize("angle", np.linspace(0, 2 * np.pi, 13))
def test_short_series_at_its_bound(angle):
    """At the bound (where they are least accurate) the 4-term series give the 6-term
    ones to 1e-17 of each value, and cmath to rounding."""
    T = 1e-4
    bound = fm.ZOH_SHORT_SERIES_BOUND
    z = bound * cmath.exp(1j * angle)  # (qT)^2
    theta = math.sqrt(bound) * math.cos(angle)
    assert fm._in_short_series_range(z / T**2 * (1 - 1e-12), theta * (1 - 1e-12), T)
    assert not fm._in_short_series_range(z / T**2 * (1 + 1e-12), 0.0, T)
    assert not fm._in_short_series_range(0.0, math.sqrt(bound) * (1 + 1e-12), T)
    short = fm._short_series_functions(z / T**2, theta, T)
    long = fm._series_functions(z / T**2, theta, T)
    for got, want in zip(short[0] + short[1], long[0] + long[1], strict=True):
        assert abs(got - want) <= 1e-17 * abs(want) + 1e-300
    s = cmath.sqrt(z)
    (ch_minus_1, g, _), (cos_m1, sin) = short
    # (cosh - 1 and cos - 1 from cmath and math lose up to 1.1e-16 to cancellation)
    assert abs(ch_minus_1 - (cmath.cosh(s) - 1)) < 3e-16
    assert abs(g - T * cmath.sinh(s) / s) < 3e-16 * T
    assert abs(cos_m1 - (math.cos(theta) - 1)) < 3e-16
    assert abs(sin - math.sin(theta)) < 3e-17


def test_the_record_loop_takes_the_short_series_at_rated_speed():
    """The loaded 2.2 kW motor at 100 us runs in the short series' range (what the
    benchmark measures), and 3000 rad/s does not."""
    constants = fm.filter_constants(MOTORS["motulator-2.2kw"], 1e-4)
    for w, expected in ((0.0, True), (314.0, True), (-314.0, True), (3000.0, False)):
        _, q2 = fm._q2(w, constants)
        assert fm._in_short_series_range(q2, 0.5 * w * 1e-4, 1e-4) == expected


# --- the scalar updates ----------------------------------------------------------------

def _random_covariance(rng, scale=1.0):
    B = rng.normal(size=(5, 5)) * rng.choice([1e-3, 1.0, 30.0], size=5)
    return scale * (B @ B.T + 1e-3 * np.eye(5))


def _textbook(x, P, z, R):
    S = H @ P @ H.T + R
    K = P @ H.T @ np.linalg.inv(S)
    IKH = np.eye(5) - K @ H
    return x + K @ (z - H @ x), IKH @ P @ IKH.T + K @ R @ K.T


@pytest.mark.parametrize("seed", range(40))
def test_sequential_update_is_the_joint_update(seed):
    rng = np.random.default_rng(seed)
    P = _random_covariance(rng, scale=10.0 ** rng.uniform(-6, 3))
    x, z = rng.normal(size=5), rng.normal(size=2)
    r = (10.0 ** rng.uniform(-6, 0), 0.0, 10.0 ** rng.uniform(-6, 0))
    p = kernel.lower_triangle(P)
    xs, ps, es, oks = kernel.sequential_correction(tuple(x), p, *z, r)
    xj, pj, ej, okj = kernel.correction(tuple(x), p, *z, r)
    assert oks and okj and es == ej
    expected_x, expected_P = _textbook(x, P, z, np.array([[r[0], r[1]], [r[1], r[2]]]))
    # errors relative to the prior's size (the posterior is a difference; against a
    # 50-digit reference both updates are within 2.1e-14 of it over 200 such cases)
    scale = np.abs(P).max()
    for got_p in (ps, pj):
        got = np.zeros((5, 5))
        kernel.store_symmetric(got_p, got)
        np.testing.assert_allclose(got, 0.5 * (expected_P + expected_P.T), rtol=0,
                                   atol=1e-12 * scale)
    np.testing.assert_allclose(xs, xj, rtol=1e-10, atol=1e-10 * np.abs(xj).max())
    np.testing.assert_allclose(xs, expected_x, rtol=1e-10, atol=1e-10 * np.abs(xj).max())


def test_update_takes_the_joint_form_for_a_full_r():
    rng = np.random.default_rng(7)
    P = _random_covariance(rng)
    x, z = tuple(rng.normal(size=5)), tuple(rng.normal(size=2))
    r_full, r_diagonal = (0.01, 0.004, 0.02), (0.01, 0.0, 0.02)
    assert kernel.update(x, kernel.lower_triangle(P), *z, r_full) == kernel.correction(
        x, kernel.lower_triangle(P), *z, r_full)
    assert kernel.update(x, kernel.lower_triangle(P), *z, r_diagonal) == (
        kernel.sequential_correction(x, kernel.lower_triangle(P), *z, r_diagonal))
    R = np.array([[0.01, 0.004], [0.004, 0.02]])
    expected_x, _ = _textbook(np.array(x), P, np.array(z), R)
    got_x, got_P = np.array(x), P.copy()
    assert kernel.measurement_update(got_x, got_P, *z, R, np.zeros(2)) == kernel.OK
    np.testing.assert_allclose(got_x, expected_x, rtol=1e-12)


@pytest.mark.parametrize("r", [(-2.0, 0.0, -2.0), (1.0, 0.0, -50.0)])
def test_sequential_update_does_nothing_when_s_is_not_positive_definite(r):
    """The second pivot decides too: no half-applied update."""
    x, P = tuple(np.arange(5.0)), np.diag([1.0, 1.0, 0.1, 0.1, 10.0])
    p = kernel.lower_triangle(P)
    got_x, got_p, _, ok = kernel.sequential_correction(x, p, 0.5, 0.5, r)
    assert not ok
    assert got_x == x and got_p == p


# --- the finiteness test ---------------------------------------------------------------

@pytest.mark.parametrize("where", range(20))
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_every_non_finite_entry_is_found(where, value):
    values = list(np.linspace(-3.0, 5.0, 20))
    values[where] = value
    x, p = tuple(values[:5]), tuple(values[5:])
    assert not kernel._sum_is_finite(x + p)
    assert kernel.step_status(x, p, True) == kernel.NOT_FINITE
    if where >= 5:
        assert not kernel.covariance_is_positive_definite(p)


def test_opposite_infinities_and_large_finite_entries():
    values = [1.0] * 20
    values[3], values[11] = np.inf, -np.inf  # their sum is NaN: still found
    assert not kernel._sum_is_finite(tuple(values))
    assert kernel._sum_is_finite(tuple([1e300] * 10 + [-1e300] * 10))
    assert kernel._sum_is_finite(tuple(np.linspace(-1e306, 1e306, 20)))


# --- the ZOH coefficients and their reuse ----------------------------------------------

states = st.tuples(
    st.floats(-20, 20), st.floats(-20, 20), st.floats(-1.5, 1.5), st.floats(-1.5, 1.5),
    st.floats(-3000, 3000),
)


@settings(max_examples=60, deadline=None)
@given(states, st.floats(-400, 400), st.floats(-400, 400), st.sampled_from(sorted(MOTORS)),
       st.sampled_from([50e-6, 100e-6, 1e-3]))
def test_coefficients_give_the_model(x, u_a, u_b, motor, T):
    constants = fm.filter_constants(MOTORS[motor], T)
    expected_x, expected_rows = fm.zoh_model(x, u_a, u_b, constants, T)
    coefficients = fm.zoh_coefficients(x[4], constants, T)
    got_x, got_rows = fm.zoh_from_coefficients(x, u_a, u_b, constants[2], coefficients, 0.0)
    scale = max(abs(v) for v in expected_x) + 1.0
    np.testing.assert_allclose(got_x, expected_x, rtol=0, atol=1e-13 * scale)
    F, B = np.reshape(got_rows, (4, 5)), np.reshape(expected_rows, (4, 5))
    column_scale = np.abs(B).max(axis=0) + 1e-300
    np.testing.assert_allclose(F[:, :4] / column_scale[:4], B[:, :4] / column_scale[:4],
                               rtol=0, atol=1e-12)
    # near standstill both forms lose digits in the speed column's input part (against a
    # 40-digit mpmath exponential at x = 0, omega_r = 0: 1.5e-10 of its size for the model,
    # 2.2e-11 for the coefficients; 5e-16 at 290 rad/s)
    tolerance = 1e-12 if abs(x[4]) > 10.0 else 1e-9
    np.testing.assert_allclose(F[:, 4] / column_scale[4], B[:, 4] / column_scale[4], rtol=0,
                               atol=tolerance)


@pytest.mark.parametrize("delta", [-1.0, 0.3, 1.0])
def test_coefficients_moved_to_first_order(delta):
    """Phi from the coefficients at w - delta moved by delta: its error shrinks as delta^2
    (a quarter for half the step; zeroth order would give a half), the speed column's
    (not moved) as delta."""
    T, x = 1e-4, (3.0, -2.0, 0.8, 0.4, 290.0)
    constants = fm.filter_constants(MOTORS["motulator-2.2kw"], T)
    _, expected_rows = fm.zoh_model(x, 200.0, -50.0, constants, T)
    B = np.reshape(expected_rows, (4, 5))

    def errors(d):
        coefficients = fm.zoh_coefficients(x[4] - d, constants, T)
        _, rows = fm.zoh_from_coefficients(x, 200.0, -50.0, constants[2], coefficients, d)
        F = np.reshape(rows, (4, 5))
        return np.abs(F[:, :4] - B[:, :4]).max(), np.abs(F[:, 4] - B[:, 4]).max()

    (phi, column), (phi_half, column_half) = errors(delta), errors(0.5 * delta)
    assert 3.5 < phi / phi_half < 4.5
    assert 1.8 < column / column_half < 2.2
    # the sizes of docs/performance.md: 2.3e-7 of Phi (its entries up to 1.4) at 1 rad/s
    assert phi < 3e-7 * (delta * delta)
    assert column < 2 * T * abs(delta) * np.abs(B[:, 4]).max()  # about T |delta| of its size


# --- plain Python ------------------------------------------------------------------------

_SCRIPT = """
import json, sys
import numpy as np
sys.path.insert(0, {tests!r})
from sim_data import loaded_steady_state_log
from imekf.estimators import ekf_kernel as kernel
from imekf.estimators.ekf import EkfConfig
from imekf.motor.motor_file import load_motor
motor = load_motor("motulator-2.2kw")
voltage, current, _ = loaded_steady_state_log(motor, motor.rated_torque, duration=0.004,
                                              settle=0.05)
out = {{}}
for name in ("euler", "zoh"):
    config = EkfConfig(discretization=name)
    T, n = config.resolved_sample_period, len(current)
    args = (config.process_noise, config.measurement_covariance)
    results = []
    for tolerance in (0.0, 1.0):  # the exact step, the ZOH coefficients reused
        states = np.empty((n, 5))
        x, P = np.array(config.initial_state), config.initial_covariance_matrix.copy()
        kernel.run_sequence(x, P, voltage, current, *args, motor.pack(), T,
                            config.discretization_code, 0, n, states, np.empty((n, 5)),
                            np.empty((n, 2)), tolerance)
        results.append(states.tolist())
    out[name] = results
print(json.dumps(out))
"""


def test_plain_python_gives_the_compiled_numbers():
    tests = str(Path(__file__).resolve().parents[1])
    runs = {}
    for disable in ("0", "1"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=disable)
        done = subprocess.run([sys.executable, "-c", _SCRIPT.format(tests=tests)], env=env,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        runs[disable] = json.loads(done.stdout.strip().splitlines()[-1])
    for name in ("euler", "zoh"):
        for compiled, plain in zip(runs["0"][name], runs["1"][name], strict=True):
            compiled, plain = np.array(compiled), np.array(plain)
            scale = np.abs(compiled).max(axis=0)
            # fused multiply-adds in the compiled code only: equal to rounding
            np.testing.assert_allclose(plain / scale, compiled / scale, rtol=0, atol=1e-12)
