"""The search space: per-second Q, per-step EKF entries, the box."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from imekf.errors import ParameterError
from imekf.estimators.ekf import EkfConfig
from imekf.tune import COORDINATES, SearchSpace


def test_zero_offsets_are_the_defaults():
    space = SearchSpace(sample_period=1e-4)
    config = space.config(np.zeros(7))
    base = EkfConfig()
    for name in ("process_noise_current_density", "process_noise_flux_density",
                 "process_noise_speed_density", "measurement_noise"):
        assert getattr(config, name) == pytest.approx(getattr(base, name), rel=1e-14)
    assert config.initial_covariance == pytest.approx(base.initial_covariance, rel=1e-14)
    assert config.sample_period == 1e-4


def test_q_is_tuned_per_second():
    # the default speed noise (0.5 rad/s)^2 per 100 us step is 2500 (rad/s)^2 per second;
    # at 200 us the same density is twice the per-step variance
    slow = SearchSpace(sample_period=2e-4)
    fast = SearchSpace(sample_period=1e-4)
    assert fast.base_values()[COORDINATES.index("q_speed")] == pytest.approx(2500.0)
    density = fast.values(np.zeros(7))
    offsets = np.log10(density / slow.base_values())
    assert slow.config(offsets).process_noise_per_step[2] == pytest.approx(0.5, rel=1e-12)
    assert slow.config(offsets).measurement_noise == pytest.approx(0.05**2)


@given(st.lists(st.floats(-3, 3), min_size=7, max_size=7))
def test_filter_arrays_follow_the_offsets(offsets):
    space = SearchSpace(sample_period=1e-4)
    q, r, p0 = space.filter_arrays(np.array([offsets]))
    v = space.base_values() * 10.0 ** np.array(offsets)
    assert q[0] == pytest.approx([v[0] * 1e-4, v[0] * 1e-4, v[1] * 1e-4, v[1] * 1e-4,
                                  v[2] * 1e-4])
    assert r[0] == pytest.approx([v[3], v[3]])
    assert p0[0] == pytest.approx([v[4], v[4], v[5], v[5], v[6]])


def test_box_and_bad_space():
    space = SearchSpace(decades_noise=2.0, decades_p0=1.0)
    assert list(space.upper) == [2.0] * 4 + [1.0] * 3
    assert list(space.lower) == [-2.0] * 4 + [-1.0] * 3
    with pytest.raises(ParameterError, match="sample_period"):
        SearchSpace(sample_period=0.0)


def test_base_values_are_the_configs_own():
    """Each coordinate's base value from its own entry of the base configuration (P0 of
    the first current, the first flux and the speed)."""
    base = EkfConfig(initial_covariance=(1.0, 2.0, 3.0, 4.0, 5.0), measurement_noise=7e-4,
                     process_noise_current_density=11.0, process_noise_flux_density=0.5,
                     process_noise_speed_density=900.0)
    space = SearchSpace(base=base, sample_period=1e-4)
    np.testing.assert_array_equal(space.base_values(), [11.0, 0.5, 900.0, 7e-4, 1.0, 3.0, 5.0])
    np.testing.assert_allclose(space.values(np.ones(7)), 10 * space.base_values(), rtol=1e-15)
