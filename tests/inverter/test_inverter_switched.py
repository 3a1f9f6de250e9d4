"""Tests of the switched (carrier-comparison, dead-time) inverter model."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imekf.errors import ParameterError
from imekf.frames import clarke
from imekf.inverter.svm import (
    MAX_SWITCHED_SEGMENTS,
    average_voltage,
    switched_segments,
)

PERIOD = 1e-4  # s
U_DC = 560.0  # V

duties = st.floats(min_value=0.0, max_value=1.0)
currents = st.floats(min_value=-50.0, max_value=50.0)
no_deadline = settings(deadline=None)


def run(d, i, dead_time, u_dc=U_DC, period=PERIOD, length=MAX_SWITCHED_SEGMENTS):
    duration = np.full(length, np.nan)
    u_alpha = np.full(length, np.nan)
    u_beta = np.full(length, np.nan)
    n = switched_segments(*d, u_dc, dead_time, *i, period, duration, u_alpha, u_beta)
    return duration[:n], u_alpha[:n], u_beta[:n]


def time_average(duration, u_alpha, u_beta, period=PERIOD):
    return (
        float(np.sum(duration * u_alpha)) / period,
        float(np.sum(duration * u_beta)) / period,
    )


def inverter_vectors(u_dc):
    vectors = []
    for code in range(8):
        poles = [u_dc * ((code >> leg) & 1) for leg in range(3)]
        vectors.append(clarke(*poles))
    return vectors


@no_deadline
@given(st.tuples(duties, duties, duties), st.tuples(currents, currents, currents))
def test_without_dead_time_average_equals_duty_average(d, i):
    duration, u_alpha, u_beta = run(d, i, 0.0)
    avg_alpha, avg_beta = time_average(duration, u_alpha, u_beta)
    exp_alpha, exp_beta = average_voltage(*d, U_DC)
    assert avg_alpha == pytest.approx(exp_alpha, abs=1e-12 * U_DC)
    assert avg_beta == pytest.approx(exp_beta, abs=1e-12 * U_DC)


@no_deadline
@given(
    st.tuples(duties, duties, duties),
    st.tuples(currents, currents, currents),
    st.floats(min_value=0.0, max_value=0.2 * PERIOD),
)
def test_segments_partition_period_into_inverter_vectors(d, i, dead_time):
    duration, u_alpha, u_beta = run(d, i, dead_time)
    assert 1 <= len(duration) <= MAX_SWITCHED_SEGMENTS
    assert np.all(duration > 0.0)
    assert float(np.sum(duration)) == pytest.approx(PERIOD, rel=1e-12)
    vectors = inverter_vectors(U_DC)
    for alpha, beta in zip(u_alpha, u_beta, strict=True):
        magnitude = math.hypot(alpha, beta)
        assert magnitude == pytest.approx(0.0, abs=1e-9) or magnitude == pytest.approx(
            2.0 / 3.0 * U_DC
        )
        assert min(math.hypot(alpha - va, beta - vb) for va, vb in vectors) < 1e-9


@no_deadline
@given(
    st.tuples(*[st.floats(min_value=0.1, max_value=0.9)] * 3),
    st.tuples(*[st.sampled_from([-3.0, -0.1, 0.2, 7.0])] * 3),
    st.floats(min_value=0.0, max_value=0.04 * PERIOD),
)
def test_dead_time_error_matches_formula(d, i, dead_time):
    # No clipping in this range: pole-voltage error is -sign(i) * dead_time / T * u_dc.
    duration, u_alpha, u_beta = run(d, i, dead_time)
    avg_alpha, avg_beta = time_average(duration, u_alpha, u_beta)
    sign = [math.copysign(1.0, ix) for ix in i]
    effective = [dx - sx * dead_time / PERIOD for dx, sx in zip(d, sign, strict=True)]
    exp_alpha, exp_beta = average_voltage(*effective, U_DC)
    assert avg_alpha == pytest.approx(exp_alpha, abs=1e-9 * U_DC)
    assert avg_beta == pytest.approx(exp_beta, abs=1e-9 * U_DC)


def test_dead_time_clipping_and_zero_current():
    dead_time = 0.01 * PERIOD
    # i_a > 0 with a pulse shorter than the dead time: the pulse vanishes.
    # i_b < 0 with a long pulse: the delayed falling edge is clipped at the period end.
    # i_c = 0: ideal edges.
    d = (0.005, 0.995, 0.3)
    duration, u_alpha, u_beta = run(d, (1.0, -1.0, 0.0), dead_time)
    avg = time_average(duration, u_alpha, u_beta)
    effective = (0.0, 0.5 * (1.0 + 0.995), 0.3)
    assert avg == pytest.approx(average_voltage(*effective, U_DC), abs=1e-9 * U_DC)
    # legs at duty 0 or 1 do not switch and are unaffected by dead time
    d = (0.0, 1.0, 0.5)
    duration, u_alpha, u_beta = run(d, (1.0, -1.0, 1.0), dead_time)
    effective = (0.0, 1.0, 0.5 - dead_time / PERIOD)
    avg = time_average(duration, u_alpha, u_beta)
    assert avg == pytest.approx(average_voltage(*effective, U_DC), abs=1e-9 * U_DC)


def test_high_interval_is_centred_in_period():
    duration, u_alpha, u_beta = run((0.5, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
    np.testing.assert_allclose(duration, [0.25 * PERIOD, 0.5 * PERIOD, 0.25 * PERIOD])
    np.testing.assert_allclose(u_alpha, [0.0, 2.0 / 3.0 * U_DC, 0.0], atol=1e-12)
    np.testing.assert_allclose(u_beta, [0.0, 0.0, 0.0], atol=1e-12)


def test_rising_edge_delayed_for_positive_current():
    dead_time = 0.1 * PERIOD
    duration, u_alpha, _ = run((0.5, 0.0, 0.0), (2.0, 0.0, 0.0), dead_time)
    np.testing.assert_allclose(duration, [0.35 * PERIOD, 0.4 * PERIOD, 0.25 * PERIOD])
    duration, u_alpha, _ = run((0.5, 0.0, 0.0), (-2.0, 0.0, 0.0), dead_time)
    np.testing.assert_allclose(duration, [0.25 * PERIOD, 0.6 * PERIOD, 0.15 * PERIOD])


def test_invalid_arguments_are_rejected():
    args = ((0.5, 0.5, 0.5), (0.0, 0.0, 0.0))
    with pytest.raises(ParameterError, match="at least"):
        run(*args, 0.0, length=MAX_SWITCHED_SEGMENTS - 1)
    with pytest.raises(ParameterError, match="dead_time"):
        run(*args, -1e-6)
    with pytest.raises(ParameterError, match="period"):
        run(*args, 0.0, period=0.0)
    with pytest.raises(ParameterError, match="dc_link_voltage"):
        run(*args, 0.0, u_dc=-1.0)
