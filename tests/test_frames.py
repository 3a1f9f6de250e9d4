"""Tests of the Clarke/Park transforms and the vector limit."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imekf.errors import ParameterError
from imekf.frames import (
    clarke,
    inverse_clarke,
    inverse_park,
    limit_vector,
    park,
    polar,
)

values = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)
angles = st.floats(min_value=-20.0, max_value=20.0, allow_nan=False)
no_deadline = settings(deadline=None)


@no_deadline
@given(values, values)
def test_clarke_of_inverse_clarke_is_identity(alpha, beta):
    a, b, c = inverse_clarke(alpha, beta)
    assert a + b + c == pytest.approx(0.0, abs=1e-9)
    alpha2, beta2 = clarke(a, b, c)
    assert alpha2 == pytest.approx(alpha, abs=1e-9)
    assert beta2 == pytest.approx(beta, abs=1e-9)


@no_deadline
@given(values, values, values)
def test_inverse_clarke_of_clarke_removes_zero_sequence(a, b, c):
    zero = (a + b + c) / 3.0
    a2, b2, c2 = inverse_clarke(*clarke(a, b, c))
    assert a2 == pytest.approx(a - zero, abs=1e-9)
    assert b2 == pytest.approx(b - zero, abs=1e-9)
    assert c2 == pytest.approx(c - zero, abs=1e-9)


@no_deadline
@given(values, values, values, values)
def test_clarke_ignores_zero_sequence(a, b, c, zero):
    alpha, beta = clarke(a, b, c)
    alpha_z, beta_z = clarke(a + zero, b + zero, c + zero)
    assert alpha_z == pytest.approx(alpha, abs=1e-9)
    assert beta_z == pytest.approx(beta, abs=1e-9)


@no_deadline
@given(st.floats(min_value=0.0, max_value=1e3), angles)
def test_balanced_set_maps_to_circle_of_same_amplitude(amplitude, theta):
    a = amplitude * math.cos(theta)
    b = amplitude * math.cos(theta - 2.0 * math.pi / 3.0)
    c = amplitude * math.cos(theta + 2.0 * math.pi / 3.0)
    alpha, beta = clarke(a, b, c)
    assert alpha == pytest.approx(amplitude * math.cos(theta), abs=1e-9)
    assert beta == pytest.approx(amplitude * math.sin(theta), abs=1e-9)
    assert math.hypot(alpha, beta) == pytest.approx(amplitude, abs=1e-9)


@no_deadline
@given(values, values, angles)
def test_park_round_trip_and_magnitude(alpha, beta, theta):
    d, q = park(alpha, beta, theta)
    assert math.hypot(d, q) == pytest.approx(math.hypot(alpha, beta), abs=1e-9)
    alpha2, beta2 = inverse_park(d, q, theta)
    assert alpha2 == pytest.approx(alpha, abs=1e-9)
    assert beta2 == pytest.approx(beta, abs=1e-9)


def test_park_aligns_d_axis_with_vector_angle():
    d, q = park(2.0 * math.cos(0.7), 2.0 * math.sin(0.7), 0.7)
    assert d == pytest.approx(2.0)
    assert q == pytest.approx(0.0, abs=1e-12)


def test_transforms_on_arrays():
    rng = np.random.default_rng(1)
    a, b, c, theta = rng.uniform(-10.0, 10.0, size=(4, 50))
    alpha, beta = clarke(a, b, c)
    assert isinstance(alpha, np.ndarray) and alpha.shape == (50,)
    for k in range(50):
        alpha_k, beta_k = clarke(a[k], b[k], c[k])
        assert alpha[k] == pytest.approx(alpha_k, abs=1e-12)
        assert beta[k] == pytest.approx(beta_k, abs=1e-12)
    d, q = park(alpha, beta, theta)
    np.testing.assert_allclose(np.hypot(d, q), np.hypot(alpha, beta), atol=1e-12)
    alpha2, beta2 = inverse_park(d, q, theta)
    np.testing.assert_allclose(alpha2, alpha, atol=1e-12)
    np.testing.assert_allclose(beta2, beta, atol=1e-12)
    a2, b2, c2 = inverse_clarke(alpha2, beta2)
    zero = (a + b + c) / 3.0
    np.testing.assert_allclose(a2, a - zero, atol=1e-12)
    np.testing.assert_allclose(b2, b - zero, atol=1e-12)
    np.testing.assert_allclose(c2, c - zero, atol=1e-12)


@no_deadline
@given(values, values, st.floats(min_value=0.0, max_value=2e3))
def test_limit_vector(x, y, limit):
    x2, y2 = limit_vector(x, y, limit)
    magnitude = math.hypot(x, y)
    if magnitude <= limit:
        assert (x2, y2) == (x, y)
    else:
        assert math.hypot(x2, y2) == pytest.approx(limit, rel=1e-12, abs=1e-300)
        # same direction: parallel (zero cross product) and same orientation
        assert x * y2 - y * x2 == pytest.approx(0.0, abs=1e-9 * magnitude * limit + 1e-300)
        assert x * x2 + y * y2 >= 0.0


def test_limit_vector_rejects_negative_limit():
    with pytest.raises(ParameterError):
        limit_vector(1.0, 0.0, -1.0)


@given(st.floats(0.0, 1e3), st.floats(-np.pi, np.pi))
def test_polar_inverts_the_polar_form(magnitude, angle):
    vectors = np.array([[magnitude * np.cos(angle), magnitude * np.sin(angle)]])
    got_magnitude, got_angle = polar(vectors)
    assert got_magnitude[0] == pytest.approx(magnitude, rel=1e-12, abs=1e-12)
    if magnitude > 1e-6:
        assert np.cos(got_angle[0] - angle) == pytest.approx(1.0, abs=1e-9)
