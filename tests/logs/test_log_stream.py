"""open_log: a log read batch by batch equals the log read whole, bit for bit; errors
in a later batch name the row counted from the start of the file; blank lines, which
the line count before reading cannot tell from rows, are caught and counted again."""

from __future__ import annotations

import gzip

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from imekf.errors import InputDataError, ParameterError
from imekf.logs import reading as logs_io
from imekf.logs.reading import LogLengthChanged, open_log, read_log

ROWS = 50


def gathered(stream):
    parts = list(stream)
    speed = None if parts[0].measured_speed_rpm is None else np.concatenate(
        [p.measured_speed_rpm for p in parts])
    return (np.concatenate([p.time for p in parts]),
            np.concatenate([p.stator_voltage for p in parts]),
            np.concatenate([p.stator_current for p in parts]), speed, [len(p.time) for p in parts])


def assert_same(stream, whole):
    time, voltage, current, speed, sizes = gathered(stream)
    np.testing.assert_array_equal(time, whole.time)
    np.testing.assert_array_equal(voltage, whole.stator_voltage)
    np.testing.assert_array_equal(current, whole.stator_current)
    if whole.measured_speed_rpm is None:
        assert speed is None
    else:
        np.testing.assert_array_equal(speed, whole.measured_speed_rpm)
    assert stream.rows == len(whole.time)
    assert stream.sample_period == whole.sample_period  # bit for bit
    assert stream.time_unit_note == whole.time_unit_note
    return sizes


@pytest.mark.parametrize("batch", [2, 3, 7, 49, 50, 64])
@pytest.mark.parametrize("layout", ["alpha-beta", "phase"])
@pytest.mark.parametrize("timing", ["applied-from", "applied-until"])
def test_batches_equal_the_whole_log(logs, batch, layout, timing):
    path = logs.write(n=ROWS, layout=layout)
    whole = read_log(path, voltage_timing=timing)
    sizes = assert_same(open_log(path, voltage_timing=timing, batch_rows=batch), whole)
    assert sizes == [batch] * (ROWS // batch) + ([ROWS % batch] if ROWS % batch else [])


@pytest.mark.parametrize("unit, scale", [("ms", 1000), ("ns", 10**9)])
def test_epoch_time_stamps_read_exactly_across_batches(logs, unit, scale):
    columns = logs.columns(ROWS)
    cells = logs.cells(columns)
    base = int(1_700_000_000 * scale)
    if unit == "ms":  # 0.1 ms steps, written as decimals
        cells["t"] = [f"{base + k // 10}.{k % 10}" for k in range(ROWS)]
    else:  # 100,000 ns steps, written as integers
        cells["t"] = [f"{base + k * 100_000}" for k in range(ROWS)]
    path = logs.write_cells(cells)
    whole = read_log(path)
    assert "epoch" in whole.time_unit_note
    assert_same(open_log(path, batch_rows=6), whole)
    assert whole.sample_period == pytest.approx(1e-4, rel=1e-12)


def test_parquet_and_gzip_batches(logs, tmp_path):
    columns = logs.columns(ROWS)
    pq.write_table(pa.table(columns), tmp_path / "log.parquet", row_group_size=11)
    path = tmp_path / "log.parquet"
    assert_same(open_log(path, batch_rows=4), read_log(path))
    text = (logs.write(n=ROWS)).read_bytes()
    gz = tmp_path / "log.csv.gz"
    gz.write_bytes(gzip.compress(text))
    assert_same(open_log(gz, batch_rows=9), read_log(gz))


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(column=st.sampled_from(["t", "u_alpha", "i_beta", "speed_rpm"]),
       row=st.integers(1, ROWS), batch=st.integers(2, 20),
       token=st.sampled_from(["abc", "", "nan", "-inf", "1e300", "1;5"]))
def test_an_error_in_any_batch_names_its_row(logs, column, row, batch, token):
    if column == "speed_rpm" and token == "1e300":
        token = "x"  # a large measured speed is a number, not an error
    cells = logs.cells(logs.columns(ROWS))
    cells[column][row - 1] = token
    path = logs.write_cells(cells)
    with pytest.raises(InputDataError) as whole:
        read_log(path)
    with pytest.raises(InputDataError) as streamed:
        list(open_log(path, batch_rows=batch))
    assert str(streamed.value) == str(whole.value)
    words = "strictly increasing" if column == "t" and token == "1e300" else ""
    expected = row + 1 if words and row < ROWS else row
    assert f"data row {expected} (line {expected + 1})" in str(streamed.value)
    assert repr(column) in str(streamed.value)


@pytest.mark.parametrize("row", [8, 9, 15, 16])  # batches of 8: rows 1-8, 9-16, 17-24, ...
def test_time_checked_across_batch_boundaries(logs, row):
    columns = logs.columns(ROWS)
    back = columns["t"].copy()
    back[row - 1] = back[row - 2]  # repeats the previous row's stamp
    path = logs.write_cells(logs.cells({**columns, "t": back}))
    with pytest.raises(InputDataError, match=rf"data row {row} \(line {row + 1}\).*strictly"):
        list(open_log(path, batch_rows=8))
    uneven = columns["t"].copy()
    uneven[row - 1:] += 0.3e-4  # one step of 1.3 T
    path = logs.write_cells(logs.cells({**columns, "t": uneven}))
    with pytest.raises(InputDataError, match=rf"data row {row} \(line {row + 1}\).*uniformly"):
        list(open_log(path, batch_rows=8))


def test_the_first_batch_is_checked_on_opening(logs):
    cells = logs.cells(logs.columns(ROWS))
    cells["i_alpha"][2] = "x"
    path = logs.write_cells(cells)
    with pytest.raises(InputDataError, match="data row 3"):
        open_log(path, batch_rows=8)


def test_blank_lines_are_caught_and_counted_again(logs):
    path = logs.write(n=ROWS)
    whole = read_log(path)
    lines = path.read_text().splitlines()
    lines.insert(20, "")
    lines.append("")
    path.write_text("\n".join(lines) + "\n\n")
    stream = open_log(path, batch_rows=8)
    assert stream.rows > ROWS  # the line count
    with pytest.raises(LogLengthChanged) as changed:
        list(stream)
    assert changed.value.rows == ROWS
    again = stream.reopened(changed.value)
    assert_same(again, whole)


def test_a_stream_is_read_once_and_batch_rows_checked(logs):
    path = logs.write(n=ROWS)
    stream = open_log(path, batch_rows=8)
    list(stream)
    with pytest.raises(ParameterError, match="once"):
        list(stream)
    with pytest.raises(ParameterError, match="batch_rows"):
        open_log(path, batch_rows=1)


def test_read_log_validates_in_batches_of_batch_rows(logs, monkeypatch):
    path = logs.write(n=ROWS)
    whole = read_log(path)
    monkeypatch.setattr(logs_module(), "BATCH_ROWS", 6)
    again = read_log(path)
    np.testing.assert_array_equal(again.stator_current, whole.stator_current)
    assert again.sample_period == whole.sample_period


def logs_module():
    return logs_io
