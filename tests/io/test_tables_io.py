"""write_table / read_table: CSV and Parquet round trips, validation, atomic writing."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from imekf.errors import InputDataError, ParameterError
from imekf.io.tables import read_table, write_table

SPECIAL = np.array(
    [
        0.0,
        -0.0,
        1.0,
        0.1,
        1 / 3,
        np.pi * 1e300,
        5e-324,
        2.2250738585072014e-308,
        -1e22,
        np.nan,
        np.inf,
        -np.inf,
        123456789.123456789,
        2.0**53 + 2,
    ]
)


def assert_bitwise_equal(actual: np.ndarray, expected: np.ndarray) -> None:
    """Identical float64 bits (signed zeros included); any NaN matches any NaN payload."""
    assert actual.dtype == np.float64
    nan = np.isnan(expected)
    np.testing.assert_array_equal(np.isnan(actual), nan)
    np.testing.assert_array_equal(actual[~nan].view(np.int64), expected[~nan].view(np.int64))


@pytest.mark.parametrize("name", ["table.csv", "table.parquet", "table.pq", "TABLE.CSV"])
def test_float_round_trip_is_exact(tmp_path, name):
    rng = np.random.default_rng(7)
    columns = {
        "special": SPECIAL,
        "random": rng.normal(scale=1e3, size=SPECIAL.size),
        "integral_floats": np.arange(SPECIAL.size, dtype=np.float64) - 3.0,
    }
    back = read_table(write_table(tmp_path / name, columns))
    assert list(back) == list(columns)
    for key, values in columns.items():
        assert_bitwise_equal(back[key], values)


@settings(max_examples=25, deadline=None)
@given(values=arrays(np.float64, st.integers(1, 30), elements=st.floats(width=64)))
def test_csv_float_round_trip_property(tmp_path_factory, values):
    path = tmp_path_factory.mktemp("prop") / "x.csv"
    back = read_table(write_table(path, {"x": values}, durable=False))
    assert_bitwise_equal(back["x"], values)


def test_csv_header_is_plain_and_quotes_only_when_needed(tmp_path):
    path = write_table(tmp_path / "t.csv", {"t": [0.0, 0.5], "a,b": [1.0, 2.0]})
    assert path.read_text().splitlines() == ['t,"a,b"', "0,1", "0.5,2"]
    assert list(read_table(path)) == ["t", "a,b"]


def test_csv_types(tmp_path):
    columns = {
        "n": np.arange(3, dtype=np.int64),
        "flag": np.array([True, False, True]),
        "label": np.array(["a", "b c", "d"]),
    }
    back = read_table(write_table(tmp_path / "t.csv", columns))
    assert back["n"].dtype == np.float64  # CSV has no types: numbers are float64
    np.testing.assert_array_equal(back["n"], [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(back["flag"], columns["flag"])
    assert list(back["label"]) == ["a", "b c", "d"]


def test_parquet_keeps_types(tmp_path):
    columns = {
        "n": np.arange(3, dtype=np.int32),
        "flag": np.array([True, False, True]),
        "x": np.array([0.5, 1.5, 2.5], dtype=np.float32),
    }
    back = read_table(write_table(tmp_path / "t.parquet", columns))
    for key, values in columns.items():
        assert back[key].dtype == values.dtype
        np.testing.assert_array_equal(back[key], values)
    assert pq.read_metadata(tmp_path / "t.parquet").num_rows == 3


def test_zero_rows(tmp_path):
    back = read_table(write_table(tmp_path / "empty.csv", {"a": np.array([]), "b": []}))
    assert back["a"].shape == (0,) and back["b"].shape == (0,)


def test_csv_column_turning_to_text_late_falls_back_to_inference(tmp_path):
    path = tmp_path / "late.csv"
    path.write_text("x,y\n" + "1.5,2\n" * 300_000 + "abc,3\n")  # past the first 1 MB block
    back = read_table(path)
    assert back["x"].dtype == object and back["x"][-1] == "abc"
    assert back["y"].dtype == np.float64


@pytest.mark.parametrize("name", ["t.txt", "t.json", "t"])
def test_unknown_suffix(tmp_path, name):
    with pytest.raises(ParameterError, match=r"unknown suffix.*'.csv', '.parquet', '.pq'"):
        write_table(tmp_path / name, {"a": [1.0]})
    (tmp_path / name).write_text("a\n1\n")
    with pytest.raises(InputDataError, match=r"unknown suffix.*'.csv', '.parquet', '.pq'"):
        read_table(tmp_path / name)


@pytest.mark.parametrize(
    ("columns", "pattern"),
    [
        ({}, "non-empty mapping"),
        ({"a": np.zeros((2, 2))}, r"column 'a' has shape \(2, 2\), expected 1-D"),
        ({"a": [1.0, 2.0], "b": [1.0]}, "column 'b' has 1 values but column 'a' has 2"),
        ({"": [1.0]}, "column name ''"),
        ({" a": [1.0]}, "whitespace"),
        ({"a\nb": [1.0]}, "line break"),
        ({"z": np.array([1j])}, "column 'z'.*cannot be stored"),
    ],
)
def test_bad_columns(tmp_path, columns, pattern):
    with pytest.raises(ParameterError, match=pattern):
        write_table(tmp_path / "t.csv", columns)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["t.csv", "t.parquet"])
def test_failed_write_keeps_old_file(tmp_path, monkeypatch, name):
    target = write_table(tmp_path / name, {"a": [1.0, 2.0]})
    old = target.read_bytes()

    def fail(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr("pyarrow.parquet.write_table", fail)  # imported when used
    monkeypatch.setattr("imekf.io.tables.pacsv.write_csv", fail)
    with pytest.raises(OSError, match="disk full"):
        write_table(target, {"a": [3.0, 4.0]})
    assert target.read_bytes() == old
    assert list(tmp_path.iterdir()) == [target]


def test_read_missing_file(tmp_path):
    with pytest.raises(InputDataError, match="none.parquet: file not found"):
        read_table(tmp_path / "none.parquet")


def test_read_duplicate_names(tmp_path):
    path = tmp_path / "dup.csv"
    path.write_text("a, b,b\n1,2,3\n")
    with pytest.raises(
        InputDataError, match=r"dup.csv: column 'b' appears 2 times \(columns 2, 3\)"
    ):
        read_table(path)


def test_read_bad_row(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("a,b\n1,2\n3,4\n5\n")
    with pytest.raises(InputDataError, match=r"bad.csv: data row 3 \(line 4\): 1 fields"):
        read_table(path)


def test_type_csv_cannot_hold(tmp_path):
    records = np.empty(2, dtype=object)
    records[:] = [{"x": 1}, {"x": 2}]
    with pytest.raises(ParameterError, match="t.csv: cannot write as csv"):
        write_table(tmp_path / "t.csv", {"records": records})
    assert list(tmp_path.iterdir()) == []


# --- round_to_digits: the precision of the estimate CSV ------------------------------

from imekf.io.tables import round_to_digits  # noqa: E402


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, st.integers(1, 40),
              elements=st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)),
       st.integers(1, 15), st.sampled_from([1e-9, 1.0, 1e6]))
def test_round_to_digits_error_and_text(tmp_path_factory, values, digits, scale):
    values = values * scale
    rounded = round_to_digits(values, digits)
    peak = np.max(np.abs(values))
    if peak == 0.0:
        np.testing.assert_array_equal(rounded, values)
        return
    exponent = int(np.floor(np.log10(peak)))
    if not -22 <= digits - 1 - exponent <= 22:  # documented: left unrounded
        np.testing.assert_array_equal(rounded, values)
        return
    resolution = 10.0 ** (exponent - digits + 1)
    assert np.all(np.abs(rounded - values) <= 0.5 * resolution * (1 + 1e-9) + 1e-12 * peak)
    path = tmp_path_factory.mktemp("r") / "r.csv"
    write_table(path, {"x": rounded})
    np.testing.assert_array_equal(read_table(path)["x"], rounded)  # reads back exactly
    # the shortest round-trip text carries no more than the digits asked for (plus the
    # digits above the peak's decade that a carry of the rounding can add)
    for text in path.read_text().split()[1:]:
        mantissa = text.lstrip("-").split("e")[0].replace(".", "").strip("0")
        assert len(mantissa) <= digits + 1, (text, digits)


def test_round_to_digits_keeps_non_finite_and_refuses_bad_digits():
    values = np.array([np.nan, 1.23456789, -np.inf, 0.5])
    rounded = round_to_digits(values, 3)
    np.testing.assert_array_equal(rounded, [np.nan, 1.23, -np.inf, 0.5])
    np.testing.assert_array_equal(round_to_digits(np.zeros(3), 3), np.zeros(3))
    np.testing.assert_array_equal(round_to_digits(np.arange(3), 1), np.arange(3))
    with pytest.raises(ParameterError):
        round_to_digits(values, 0)


# --- write_table_batches: a table written batch by batch ---------------------------

from imekf.io.tables import write_table_batches  # noqa: E402


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_batches_write_the_same_table(tmp_path, suffix):
    rng = np.random.default_rng(3)
    whole = {"t": np.arange(700_000) * 1e-4, "x": rng.standard_normal(700_000)}
    cuts = [0, 5, 300_000, 700_000]  # a tiny batch, then ones the threads cut in slices
    spans = zip(cuts[:-1], cuts[1:], strict=True)
    batches = ({k: v[a:b] for k, v in whole.items()} for a, b in spans)
    write_table_batches(tmp_path / f"b{suffix}", batches)
    write_table(tmp_path / f"w{suffix}", whole)
    got = read_table(tmp_path / f"b{suffix}")
    np.testing.assert_array_equal(got["t"], whole["t"])
    np.testing.assert_array_equal(got["x"], whole["x"])
    if suffix == ".csv":
        assert (tmp_path / "b.csv").read_bytes() == (tmp_path / "w.csv").read_bytes()


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_a_batch_that_differs_leaves_nothing(tmp_path, suffix):
    out = tmp_path / f"o{suffix}"
    out.write_text("old")
    batches = [{"a": np.zeros(3)}, {"b": np.zeros(3)}]
    with pytest.raises(ParameterError, match="batch 2 has columns"):
        write_table_batches(out, batches)
    assert out.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == [out.name]
    with pytest.raises(ParameterError, match="no batch"):
        write_table_batches(tmp_path / f"n{suffix}", [])
    assert not (tmp_path / f"n{suffix}").exists()


@pytest.mark.parametrize("suffix", ["csv", "parquet"])
def test_an_error_in_the_writing_threads_leaves_nothing(tmp_path, monkeypatch, suffix):
    from imekf.io import tables

    calls = []

    def broken(real, *args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise RuntimeError("formatting failed")
        return real(*args, **kwargs)

    if suffix == "csv":
        real = tables._FixedPoint.text
        monkeypatch.setattr(tables._FixedPoint, "text", lambda *a, **k: broken(real, *a, **k))
    else:
        import pyarrow.parquet as pq

        write = pq.ParquetWriter.write_table
        monkeypatch.setattr(pq.ParquetWriter, "write_table",
                            lambda self, table, **k: broken(write, self, table, **k))
    path = tmp_path / f"x.{suffix}"
    batches = [{"x": np.arange(10.0) + k} for k in range(5)]
    with pytest.raises(RuntimeError, match="formatting failed"):
        tables.write_table_batches(path, batches, digits=8 if suffix == "csv" else None,
                                   durable=False)
    assert list(tmp_path.iterdir()) == []
