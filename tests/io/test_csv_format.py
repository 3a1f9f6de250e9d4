"""The compiled fixed-point CSV formatter (``write_table_batches(..., digits=N)``): what it
writes reads back, bit for bit, as ``round_to_digits`` of the values, with the exact
columns exact; non-finite values, tiny and huge peaks go through pyarrow's text."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from imekf.io import _csv_format
from imekf.io.tables import read_table, round_to_digits, write_table_batches


def bits(values):
    return np.asarray(values, dtype=np.float64).view(np.int64)


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(values=hnp.arrays(np.float64, st.integers(1, 40), elements=finite),
       scale=st.sampled_from([1.0, 1e-12, 1e-6, 1e-3, 1e3, 1e7, 1e9, 1e15, 1e25]),
       digits=st.integers(1, 17), special=st.sampled_from(["", "nan", "inf", "-0"]))
def test_read_back_is_round_to_digits_bit_for_bit(tmp_path, values, scale, digits, special):
    with np.errstate(over="ignore"):
        values = np.clip(values, -1e300, 1e300) * scale
    values = np.where(np.isfinite(values), values, 0.0)
    if special == "nan":
        values[len(values) // 2] = np.nan
    elif special == "inf":
        values[0] = -np.inf
    elif special == "-0":
        values[-1] = -0.0
    t = np.arange(len(values)) * 1e-4 + 1e-9 * np.pi
    path = tmp_path / "x.csv"
    write_table_batches(path, [{"t": t, "x": values, "k": np.arange(len(values))}],
                        digits=digits, exact=("t",), durable=False)
    back = read_table(path)
    np.testing.assert_array_equal(bits(back["t"]), bits(t))
    np.testing.assert_array_equal(bits(back["x"]), bits(round_to_digits(values, digits)))
    np.testing.assert_array_equal(back["k"], np.arange(len(values)))


def test_text_is_plain_fixed_point_without_trailing_zeros(tmp_path):
    path = tmp_path / "x.csv"
    x = np.array([1444.6, -0.00012, 0.0, -0.0, 3.0, 1e-7, -1500.0])
    write_table_batches(path, [{"x": x}], digits=8, durable=False)
    assert path.read_text().splitlines() == [
        "x", "1444.6", "-0.0001", "0", "-0", "3", "0", "-1500"]


def test_batches_round_at_their_own_peak_and_slices_join(tmp_path, monkeypatch):
    from imekf.io import tables

    monkeypatch.setattr(tables, "_CSV_SLICE_ROWS", 7)  # slices formatted by the pool
    rng = np.random.default_rng(3)
    parts = [rng.normal(size=50) * s for s in (1.0, 1000.0, 1e-5)]
    path = tmp_path / "x.csv"
    write_table_batches(path, [{"x": p} for p in parts], digits=6, durable=False)
    back = read_table(path)["x"]
    want = np.concatenate([round_to_digits(p, 6) for p in parts])
    np.testing.assert_array_equal(bits(back), bits(want))


@pytest.mark.parametrize("decimals, ok", [(0, True), (17, True), (18, False), (-1, False)])
def test_fixed_point_range(decimals, ok):
    assert _csv_format.fixed_point_ok(np.array([0.015, -0.0225]), decimals) is ok
    assert not _csv_format.fixed_point_ok(np.array([1.0, np.nan]), 2)
    assert not _csv_format.fixed_point_ok(np.array([1e10]), 7)  # 1e17 > 2**53
    assert _csv_format.finite_peak(np.array([np.inf, -3.0, np.nan, 2.0])) == 3.0
