"""Min/max envelope decimation: extremes kept, bucket membership, order, sizes."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from imekf.reports.html.envelope import DEFAULT_MAX_POINTS, Decimation, envelope

finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)


@given(arrays(np.float64, st.integers(1, 400), elements=finite), st.integers(1, 40))
def test_envelope_keeps_each_buckets_extremes_in_their_order(values, bucket):
    out = envelope(values, bucket)
    count = math.ceil(len(values) / bucket)
    assert out.shape == (2 * count,)
    assert out.max() == values.max() and out.min() == values.min()
    for b in range(count):
        chunk = values[b * bucket:(b + 1) * bucket]
        first, second = out[2 * b], out[2 * b + 1]
        assert {first, second} == {chunk.min(), chunk.max()}
        # drawn in the order they occur in the bucket
        i_first = np.nonzero(chunk == first)[0][0]
        i_second = np.nonzero(chunk == second)[0][-1]
        assert i_first <= i_second


def test_bucket_of_one_is_the_record_itself():
    values = np.array([3.0, -1.0, 2.5])
    np.testing.assert_array_equal(envelope(values, 1)[0::2], values)
    np.testing.assert_array_equal(envelope(values, 1)[1::2], values)


def test_a_one_sample_spike_survives_the_decimation_of_a_35000_sample_run():
    t = np.arange(35_000) * 1e-4
    trace = np.sin(2 * np.pi * 50 * t)
    trace[12_345] = 40.0
    d = Decimation.for_record(t, DEFAULT_MAX_POINTS)
    assert d.bucket == 4 and d.points == 17_500 and d.points <= DEFAULT_MAX_POINTS
    drawn = d.apply(trace)
    assert drawn.dtype == np.float32 and len(drawn) == d.points
    peak = int(np.argmax(drawn))
    assert drawn[peak] == pytest.approx(40.0)
    # drawn within one bucket of its instant
    assert abs(d.start + peak * d.step - t[12_345]) <= d.bucket * d.sample_period
    # a plain every-4th-sample thinning would have lost it
    assert trace[::4].max() < 2.0
    assert "buckets of 4 samples" in d.describe() and "0.4 ms" in d.describe()


def test_nan_bucket_is_a_gap_not_a_value():
    values = np.array([1.0, np.nan, 3.0, 4.0, 5.0, 6.0])
    out = envelope(values, 2)
    assert np.isnan(out[:2]).all()
    np.testing.assert_array_equal(out[2:], [3.0, 4.0, 5.0, 6.0])


@given(st.integers(1, 100_000), st.integers(2, 30_000))
def test_decimation_stays_within_the_stated_maximum(samples, max_points):
    d = Decimation.for_record(np.arange(samples) * 1e-4, max_points)
    assert d.points <= max_points
    assert d.decimated == (samples > max_points)
    if d.decimated:  # the smallest bucket that fits
        smaller = d.bucket - 1
        assert smaller == 1 or 2 * math.ceil(samples / smaller) > max_points


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError):
        Decimation.for_record(np.arange(10.0), 1)
    with pytest.raises(ValueError):
        envelope(np.arange(3.0), 0)
    with pytest.raises(ValueError):
        Decimation(samples=3, bucket=1, sample_period=1.0, start=0.0).apply(np.arange(4.0))
