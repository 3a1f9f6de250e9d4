"""The compiled CSV formatter (``write_table_batches``): with ``digits=N`` what it writes
reads back, bit for bit, as ``round_to_digits`` of the values, byte for byte the text of
a plain fixed-point reference (below); the exact columns and every column without
``digits`` are byte for byte the text of pyarrow's CSV writer."""

from __future__ import annotations

import io

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from imekf.io import tables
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


def test_batches_round_at_their_own_peak(tmp_path):
    rng = np.random.default_rng(3)
    parts = [rng.normal(size=50) * s for s in (1.0, 1000.0, 1e-5)]
    path = tmp_path / "x.csv"
    write_table_batches(path, [{"x": p} for p in parts], digits=6, durable=False)
    back = read_table(path)["x"]
    want = np.concatenate([round_to_digits(p, 6) for p in parts])
    np.testing.assert_array_equal(bits(back), bits(want))


@pytest.mark.parametrize("peak, digits, fixed", [
    (0.0225, 2, True), (1e7, 8, True), (1e10, 8, False), (1e-9, 8, True),
    (1e-12, 8, False),
])
def test_fixed_point_needs_17_places_and_integers_below_2_53(tmp_path, peak, digits, fixed):
    """The fixed-point path is taken when the place is 0 to 17 and rint(peak 10**d) is
    below 2**53; else the column goes through the exact path (seen in the text: 1e+10,
    where the fixed point would write 10000000000, or 1e-12 for 0.000000000001)."""
    path = tmp_path / "x.csv"
    x = np.array([peak, -peak / 3])
    write_table_batches(path, [{"x": x}], digits=digits, durable=False)
    text = path.read_text().splitlines()[1:]
    want = [_fixed_text(v, tables._rounding_place(x, digits)) for v in x]
    assert (text == want) is fixed
    np.testing.assert_array_equal(bits(read_table(path)["x"]), bits(round_to_digits(x, digits)))


# --------------------------------------------------------------------- exact text


def pyarrow_csv(columns: dict[str, np.ndarray]) -> bytes:
    """The reference: pyarrow's CSV writer (header as ``write_table_batches`` writes it)."""
    sink = io.BytesIO()
    sink.write((",".join(columns) + "\n").encode())
    table = pa.table({k: pa.array(v) for k, v in columns.items()})
    buffer = pa.BufferOutputStream()
    pacsv.write_csv(table, buffer, write_options=pacsv.WriteOptions(include_header=False))
    sink.write(buffer.getvalue().to_pybytes())
    return sink.getvalue()


def _fixed_text(x: float, d: int) -> str:
    """The fixed-point text of the formatter before (plain Python): rint(x 10**d) with
    the point d places from the right, trailing zeros dropped, "-" for a negative sign."""
    y = float(np.rint(x * 10.0**d))
    sign = "-" if np.signbit(y) else ""
    digits = str(int(abs(y))).rjust(d + 1, "0")
    whole, fraction = digits[:len(digits) - d], digits[len(digits) - d:].rstrip("0")
    return sign + whole + ("." + fraction if fraction else "")


def interesting_floats():
    """float64 of every kind: any bits; decimals of 1 to 17 digits at every decade and
    their neighbours (ties, boundaries); powers of two; near the notation limits."""
    any_bits = st.integers(0, 2**64 - 1).map(lambda b: float(np.uint64(b).view(np.float64)))
    decimal = st.builds(lambda i, e: float(f"{i}e{e}"), st.integers(-10**17, 10**17),
                        st.integers(-30, 20))
    neighbour = st.builds(lambda x, up: float(np.nextafter(x, np.inf if up else -np.inf)),
                          decimal, st.booleans())
    power = st.builds(lambda e, s: s * 2.0**e, st.integers(-1074, 1023), st.sampled_from([1, -1]))
    limits = st.sampled_from([1e-6, 9.999999999999999e-07, 1e-7, 1e10, 9999999999.999998,
                              9999999999.5, 1e-300, 5e-324, 1.7976931348623157e308, 0.0,
                              -0.0, np.nan, np.inf, -np.inf, 0.1 + 0.2, 3e-4, 2.0**53])
    return st.one_of(any_bits, decimal, neighbour, power, limits,
                     st.floats(width=64), st.floats(-1e10, 1e10))


@settings(max_examples=200, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(values=st.lists(interesting_floats(), min_size=1, max_size=60))
def test_an_exact_column_is_pyarrows_text_byte_for_byte(tmp_path, values):
    """A column named in ``exact`` beside a fixed-point one, copied in as pyarrow's text."""
    x = np.array(values, dtype=np.float64)
    path = tmp_path / "x.csv"
    write_table_batches(path, [{"x": x, "y": np.full(len(x), 0.5)}], digits=8, exact=("x",),
                        durable=False)
    want = pyarrow_csv({"x": x}).decode().splitlines()[1:]
    assert want == pa.compute.cast(pa.array(x), pa.string()).to_pylist()
    assert path.read_text().splitlines()[1:] == [f"{text},0.5" for text in want]


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(values=hnp.arrays(np.float64, st.integers(1, 80), elements=interesting_floats()),
       digits=st.one_of(st.none(), st.integers(1, 17)), batch=st.integers(1, 30))
def test_files_are_byte_for_byte_the_reference(tmp_path, values, digits, batch):
    """Whole files, in batches: the exact columns (``t``, and every column without
    digits) as pyarrow's writer, the rounded ones as the formatter before."""
    n = len(values)
    columns = {"t": np.arange(n) * 1e-4 + 1700000000.0, "x": values,
               "y": values[::-1] * 1e-3, "k": np.arange(n, dtype=np.int64) * 3**30,
               "f": np.clip(values, -1e38, 1e38).astype(np.float32)}
    parts = [{k: v[s:s + batch] for k, v in columns.items()} for s in range(0, n, batch)]
    path = tmp_path / "x.csv"
    write_table_batches(path, parts, digits=digits, exact=("t",), durable=False)
    want = [pyarrow_csv(columns).decode().splitlines()[0]]
    for part in parts:
        shown = {k: pa.compute.cast(pa.array(v), pa.string()).to_pylist()
                 for k, v in part.items()}  # pyarrow's CSV text of numbers (tested above)
        for name in ("x", "y", "f"):
            array = part[name]
            place = None if digits is None else tables._rounding_place(
                array.astype(np.float64), digits)
            if place is None:
                continue
            peak = np.max(np.abs(array[np.isfinite(array)]), initial=0.0)
            if (np.isfinite(array).all() and 0 <= place <= 17
                    and float(peak) * 10.0**place < 2.0**53):
                shown[name] = [_fixed_text(v, place) for v in array.astype(np.float64)]
            else:
                shown[name] = pa.compute.cast(pa.array(np.round(array, place)),
                                              pa.string()).to_pylist()
        want += [",".join(row) for row in zip(*shown.values(), strict=True)]
    assert path.read_text().splitlines() == want


def test_decades_and_their_neighbours_are_pyarrows_text(tmp_path):
    """Every decade of the plain notation and beyond, and 40 floats on each side: the
    values whose nearest 15-digit decimal rounds up to the next decade."""
    steps = np.arange(-40, 41)
    x = np.concatenate([np.array([10.0**e]) + 0.0 for e in range(-9, 13)])
    near = np.concatenate([_neighbours(v, steps) for v in x])
    near = np.concatenate([near, -near, [9999999.999999998, 0.09999999999999999]])
    path = tmp_path / "x.csv"
    write_table_batches(path, [{"x": near}], durable=False)
    assert path.read_bytes() == pyarrow_csv({"x": near})


def _neighbours(x: float, steps: np.ndarray) -> np.ndarray:
    bits = np.array([x]).view(np.int64)[0] + steps
    return bits.view(np.float64)


def test_the_time_column_of_a_log_is_written_as_pyarrow_writes_it(tmp_path):
    t = np.arange(200_000) * 1e-4  # a third of these need 17 digits (3e-4 = 0.00030000000000000003)
    path = tmp_path / "t.csv"
    write_table_batches(path, [{"t": t}], digits=8, exact=("t",), durable=False)
    assert path.read_bytes() == pyarrow_csv({"t": t})
