"""read_log: column layouts, formats, timing convention and every validation message."""

from __future__ import annotations

import dataclasses
import gzip
import math
import os

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from imekf.errors import InputDataError, ParameterError
from imekf.io.tables import write_table
from imekf.logs.reading import LoggedData, read_log

DT = 1e-4


def clarke(a, b, c):
    """Amplitude-invariant Clarke transform, written out for checking."""
    return (2 * a - b - c) / 3, (b - c) / math.sqrt(3)


def message(excinfo: pytest.ExceptionInfo[BaseException]) -> str:
    return str(excinfo.value)


# --------------------------------------------------------------------------- layouts


def test_alpha_beta_csv(logs):
    columns = logs.columns(20)
    path = logs.write()
    data = read_log(path)
    assert isinstance(data, LoggedData)
    assert data.n_samples == 20
    np.testing.assert_array_equal(data.time, columns["t"])
    np.testing.assert_array_equal(data.stator_voltage[:, 0], columns["u_alpha"])
    np.testing.assert_array_equal(data.stator_voltage[:, 1], columns["u_beta"])
    np.testing.assert_array_equal(data.stator_current[:, 0], columns["i_alpha"])
    np.testing.assert_array_equal(data.stator_current[:, 1], columns["i_beta"])
    np.testing.assert_array_equal(data.measured_speed_rpm, columns["speed_rpm"])
    for array in (data.stator_voltage, data.stator_current):
        assert array.shape == (20, 2)
        assert array.dtype == np.float64
        assert array.flags.c_contiguous
    assert data.sample_period == pytest.approx(DT, rel=1e-12)
    assert data.source == str(path)


def test_phase_csv_uses_clarke(logs):
    columns = logs.columns(20, layout="phase")
    data = read_log(logs.write(layout="phase"))
    u_alpha, u_beta = clarke(columns["u_a"], columns["u_b"], columns["u_c"])
    i_alpha, i_beta = clarke(columns["i_a"], columns["i_b"], columns["i_c"])
    np.testing.assert_allclose(data.stator_voltage, np.column_stack([u_alpha, u_beta]), atol=1e-12)
    np.testing.assert_allclose(data.stator_current, np.column_stack([i_alpha, i_beta]), atol=1e-12)
    # Amplitude invariant: a 300 V balanced set (plus zero sequence) gives |u| = 300 V.
    np.testing.assert_allclose(np.hypot(*data.stator_voltage.T), 300.0, rtol=1e-12)
    assert data.stator_voltage.flags.c_contiguous


def test_alpha_beta_preferred_when_both_sets_complete(logs):
    columns = logs.columns(20, layout="both")
    columns["u_a"] = columns["u_a"] + 1000.0  # phases inconsistent on purpose
    data = read_log(logs.write_cells(logs.cells(columns)))
    np.testing.assert_array_equal(data.stator_voltage[:, 0], columns["u_alpha"])


def test_names_stripped_extra_columns_ignored_any_order(logs):
    columns = logs.columns(12, speed=False)
    cells = logs.cells({"note": np.zeros(12), **dict(reversed(list(columns.items())))})
    header = [f"  {name} " for name in cells]
    data = read_log(logs.write_cells(cells, header=header))
    np.testing.assert_array_equal(data.stator_current[:, 1], columns["i_beta"])
    assert data.measured_speed_rpm is None


@pytest.mark.parametrize("suffix", [".parquet", ".pq"])
def test_parquet_same_as_csv(logs, suffix):
    columns = logs.columns(15)
    parquet = write_table(logs.directory / f"log{suffix}", columns)
    from_parquet = read_log(parquet)
    from_csv = read_log(logs.write(n=15))
    np.testing.assert_array_equal(from_parquet.stator_voltage, from_csv.stator_voltage)
    np.testing.assert_array_equal(from_parquet.stator_current, from_csv.stator_current)
    np.testing.assert_array_equal(from_parquet.time, from_csv.time)
    assert from_parquet.source.endswith(suffix)


def test_parquet_integer_and_numeric_string_columns(tmp_path):
    n = 12
    table = pa.table(
        {
            "t": pa.array(np.arange(n) * DT),
            "u_alpha": pa.array(np.arange(n, dtype=np.int32)),
            "u_beta": pa.array([f" {k}.5" for k in range(n)]),
            "i_alpha": pa.array(np.ones(n, dtype=np.float32)),
            "i_beta": pa.array(np.zeros(n)),
        }
    )
    pq.write_table(table, tmp_path / "log.parquet")
    data = read_log(tmp_path / "log.parquet")
    np.testing.assert_array_equal(data.stator_voltage[:, 0], np.arange(n))
    np.testing.assert_array_equal(data.stator_voltage[:, 1], np.arange(n) + 0.5)


def test_gzip_compressed_csv(logs):
    plain = logs.write()
    packed = logs.directory / "log.csv.gz"
    packed.write_bytes(gzip.compress(plain.read_bytes()))
    np.testing.assert_array_equal(read_log(packed).stator_voltage, read_log(plain).stator_voltage)


def test_200k_rows(logs):
    n = 200_000
    columns = logs.columns(n)
    data = read_log(write_table(logs.directory / "big.csv", columns, durable=False))
    assert data.n_samples == n
    np.testing.assert_array_equal(data.stator_current[:, 0], columns["i_alpha"])


# --------------------------------------------------------------------------- timing


def test_applied_until_shifts_voltage_one_row_earlier(logs):
    columns = logs.columns(20)
    path = logs.write()
    data = read_log(path, voltage_timing="applied-until")
    assert data.n_samples == 20  # every row keeps its currents
    np.testing.assert_array_equal(data.time, columns["t"])
    np.testing.assert_array_equal(data.stator_voltage[:-1, 0], columns["u_alpha"][1:])
    np.testing.assert_array_equal(data.stator_voltage[:-1, 1], columns["u_beta"][1:])
    np.testing.assert_array_equal(data.stator_voltage[-1], data.stator_voltage[-2])
    np.testing.assert_array_equal(data.stator_current[:, 0], columns["i_alpha"])
    np.testing.assert_array_equal(data.measured_speed_rpm, columns["speed_rpm"])
    assert data.stator_voltage.flags.c_contiguous
    default = read_log(path)
    assert default.n_samples == 20
    np.testing.assert_array_equal(default.stator_voltage[:, 0], columns["u_alpha"])


def test_applied_until_ignores_the_discarded_first_voltage(logs):
    cells = logs.cells(logs.columns(20))
    cells["u_alpha"][0] = "nan"  # applied before the first sample: unknown, discarded
    path = logs.write_cells(cells)
    assert read_log(path, voltage_timing="applied-until").n_samples == 20
    with pytest.raises(InputDataError, match=r"column 'u_alpha', data row 1 \(line 2\)"):
        read_log(path)


def test_unknown_voltage_timing(logs):
    with pytest.raises(ParameterError) as excinfo:
        read_log(logs.write(), voltage_timing="applied-at")
    assert "'applied-at'" in message(excinfo)
    assert "'applied-from'" in message(excinfo) and "'applied-until'" in message(excinfo)


@pytest.mark.parametrize(
    ("keyword", "value"),
    [
        ("sample_period", 0.0),
        ("sample_period", -1e-4),
        ("sample_period", float("nan")),
        ("time_tolerance", -1.0),
        ("time_tolerance", float("inf")),
        ("min_rows", 1),
        ("min_rows", 2.5),
    ],
)
def test_bad_arguments(logs, keyword, value):
    with pytest.raises(ParameterError, match=keyword):
        read_log(logs.write(), **{keyword: value})


# --------------------------------------------------------------------------- sampling


def test_sample_period_agreeing_is_returned(logs):
    path = logs.write()
    assert read_log(path, sample_period=1.0000001e-4).sample_period == 1.0000001e-4


def test_sample_period_disagreeing(logs):
    with pytest.raises(InputDataError) as excinfo:
        read_log(logs.write(), sample_period=2e-4)
    text = message(excinfo)
    assert "sample_period=0.0002 s" in text and "0.0001 s" in text and "column 't'" in text


def test_time_not_increasing(logs):
    cells = logs.cells(logs.columns(20))
    cells["t"][12] = cells["t"][11]  # data row 13 repeats row 12
    with pytest.raises(InputDataError) as excinfo:
        read_log(logs.write_cells(cells))
    text = message(excinfo)
    assert "column 't', data row 13 (line 14)" in text and "strictly increasing" in text


def test_time_decreasing(logs):
    cells = logs.cells(logs.columns(20))
    cells["t"][5] = "-1.0"
    with pytest.raises(InputDataError, match=r"column 't', data row 6 \(line 7\).*-1 s"):
        read_log(logs.write_cells(cells))


def test_not_uniformly_sampled(logs):
    columns = logs.columns(20)
    columns["t"][15:] += DT  # one step of 2*DT into data row 16
    with pytest.raises(InputDataError) as excinfo:
        read_log(logs.write_cells(logs.cells(columns)))
    text = message(excinfo)
    assert "column 't', data row 16 (line 17)" in text
    assert "time step 0.0002 s" in text and "expected 0.0001 s" in text
    assert "uniformly sampled" in text


def test_jitter_within_tolerance_is_accepted(logs):
    columns = logs.columns(20)
    columns["t"][7] += 1e-4 * DT
    assert read_log(logs.write_cells(logs.cells(columns))).n_samples == 20
    with pytest.raises(InputDataError, match="data row 8"):
        read_log(logs.write_cells(logs.cells(columns)), time_tolerance=1e-5)


# --------------------------------------------------------------------------- row count


def test_fewer_rows_than_min_rows(logs):
    with pytest.raises(InputDataError, match=r"only 9 data rows, at least 10 are required"):
        read_log(logs.write(n=9))
    assert read_log(logs.write(n=5), min_rows=5).n_samples == 5


def test_applied_until_keeps_the_row_count(logs):
    assert read_log(logs.write(n=10), voltage_timing="applied-until").n_samples == 10


def test_header_only(logs):
    path = logs.write_text("t,u_alpha,u_beta,i_alpha,i_beta\n")
    with pytest.raises(InputDataError, match="log.csv: no data rows"):
        read_log(path)


# --------------------------------------------------------------------------- files


def test_file_not_found(tmp_path):
    with pytest.raises(InputDataError, match="nothere.csv: file not found"):
        read_log(tmp_path / "nothere.csv")


def test_directory(tmp_path):
    with pytest.raises(InputDataError, match="is a directory"):
        read_log(tmp_path)


def test_empty_file(logs):
    with pytest.raises(InputDataError, match="log.csv: file is empty"):
        read_log(logs.write_text(""))


def test_blank_header_line(logs):
    with pytest.raises(InputDataError, match="log.csv: line 1: the header row is empty"):
        read_log(logs.write_text("\nt,u_alpha\n0,1\n"))


def test_not_text(logs):
    path = logs.directory / "log.csv"
    path.write_bytes(b"\xff\xfe\x00t\x00,\x00u\n")
    with pytest.raises(InputDataError, match="log.csv: line 1"):
        read_log(path)


def test_not_parquet(logs):
    path = logs.write_text("t,u_alpha\n0,1\n", name="log.parquet")
    with pytest.raises(InputDataError, match="log.parquet: cannot read as Parquet"):
        read_log(path)


@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root can read any file"
)
def test_unreadable(logs):
    path = logs.write()
    path.chmod(0)
    try:
        with pytest.raises(InputDataError, match="log.csv: cannot read the file"):
            read_log(path)
    finally:
        path.chmod(0o644)


# --------------------------------------------------------------------------- columns


def test_missing_column_near_miss(logs):
    cells = logs.cells(logs.columns(12))
    header = ["t", "u_alpha", "u_beta", "I_alpha", "i_beta", "speed_rpm"]
    with pytest.raises(InputDataError) as excinfo:
        read_log(logs.write_cells(cells, header=header))
    text = message(excinfo)
    assert "missing column 'i_alpha' (did you mean 'I_alpha'?)" in text
    assert "'u_beta'" not in text.split(";")[0]  # present columns are not reported missing


@pytest.mark.parametrize("extra, suggested", [(999, True), (1000, False)])
def test_a_near_miss_is_sought_among_at_most_1000_unused_header_names(tmp_path, extra, suggested):
    # a header of thousands of names is not a typo's: it is refused at once, with no
    # search for the near miss (at 100,000 names that search took seconds)
    header = ["t", "u_alpha", "u_beta", "I_alpha", "i_beta", *(f"c{k}" for k in range(extra))]
    path = tmp_path / "log.csv"
    path.write_text(",".join(header) + "\n" + ",".join(["0"] * len(header)) + "\n")
    with pytest.raises(InputDataError) as excinfo:
        read_log(path)
    assert ("did you mean 'I_alpha'?" in message(excinfo)) is suggested


def test_missing_columns_listed(logs):
    columns = logs.columns(12)
    del columns["u_beta"], columns["i_beta"]
    with pytest.raises(InputDataError) as excinfo:
        read_log(logs.write_cells(logs.cells(columns)))
    text = message(excinfo)
    assert "missing columns 'u_beta', 'i_beta';" in text
    assert "did you mean" not in text  # 'u_alpha' is not offered for 'u_beta'


def test_missing_time_suggests_time_column(logs):
    cells = logs.cells(logs.columns(12))
    header = ["Time", *list(cells)[1:]]
    with pytest.raises(InputDataError, match=r"missing column 't' \(did you mean 'Time'\?\)"):
        read_log(logs.write_cells(cells, header=header))


def test_missing_phase_column_reports_phase_layout(logs):
    # (a log without i_c is read: two phase currents; without u_c it has no voltage)
    columns = logs.columns(12, layout="phase")
    columns["uc"] = columns.pop("u_c")
    with pytest.raises(InputDataError, match=r"missing column 'u_c' \(did you mean 'uc'\?\)"):
        read_log(logs.write_cells(logs.cells(columns)))


def test_semicolon_separated_hint(logs):
    path = logs.write_text("t;u_alpha;u_beta;i_alpha;i_beta\n0;1;2;3;4\n")
    with pytest.raises(InputDataError, match="separated by semicolons"):
        read_log(path)


def test_duplicate_column(logs):
    cells = logs.cells(logs.columns(12, speed=False))
    cells["copy"] = cells["i_alpha"]
    header = ["t", "u_alpha", "u_beta", "i_alpha", "i_beta", " i_alpha"]
    with pytest.raises(InputDataError, match=r"'i_alpha' appears 2 times \(columns 4, 6\)"):
        read_log(logs.write_cells(cells, header=header))


# --------------------------------------------------------------------------- values


def test_text_in_number_field(logs):
    cells = logs.cells(logs.columns(20))
    cells["i_alpha"][16] = "abc"
    with pytest.raises(InputDataError) as excinfo:
        read_log(logs.write_cells(cells))
    assert message(excinfo).endswith(
        "log.csv: column 'i_alpha', data row 17 (line 18): 'abc' is not a number"
    )


def test_text_in_number_field_after_blank_lines(logs):
    cells = logs.cells(logs.columns(20))
    cells["u_beta"][9] = "1.2.3"
    lines = logs.write_cells(cells).read_text().splitlines()
    lines[3:3] = ["", ""]  # blank lines are not rows, but they are lines
    path = logs.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputDataError, match=r"'u_beta', data row 10 \(line 13\): '1.2.3'"):
        read_log(path)


def test_empty_number_field(logs):
    cells = logs.cells(logs.columns(20))
    cells["t"][3] = ""
    with pytest.raises(InputDataError, match=r"column 't', data row 4 \(line 5\): value is empty"):
        read_log(logs.write_cells(cells))


def test_text_in_speed_column(logs):
    cells = logs.cells(logs.columns(20))
    cells["speed_rpm"][19] = "n/a"
    with pytest.raises(InputDataError, match=r"'speed_rpm', data row 20 \(line 21\): 'n/a'"):
        read_log(logs.write_cells(cells))


def test_wrong_number_of_fields(logs):
    lines = logs.write().read_text().splitlines()
    lines[8] = lines[8].rsplit(",", 1)[0]  # line 9 = data row 8 loses a field
    path = logs.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputDataError) as excinfo:
        read_log(path)
    assert "log.csv: data row 8 (line 9): 5 fields, but the header has 6 columns" in message(
        excinfo
    )


@pytest.mark.parametrize(("text", "shown"), [("nan", "NaN"), ("inf", "+inf"), ("-inf", "-inf")])
def test_non_finite_value(logs, text, shown):
    cells = logs.cells(logs.columns(20))
    cells["i_beta"][11] = text
    with pytest.raises(InputDataError) as excinfo:
        read_log(logs.write_cells(cells))
    assert f"column 'i_beta', data row 12 (line 13): value is {shown}" in message(excinfo)


def test_non_finite_phase_value_names_phase_column(logs):
    cells = logs.cells(logs.columns(20, layout="phase"))
    cells["u_c"][2] = "NaN"
    with pytest.raises(InputDataError, match=r"column 'u_c', data row 3 \(line 4\): value is NaN"):
        read_log(logs.write_cells(cells))


def test_parquet_null_value(tmp_path):
    n = 12
    values = [float(k) for k in range(n)]
    table = pa.table(
        {
            "t": pa.array(np.arange(n) * DT),
            "u_alpha": pa.array(values[:6] + [None] + values[7:]),
            "u_beta": values,
            "i_alpha": values,
            "i_beta": values,
        }
    )
    pq.write_table(table, tmp_path / "log.parquet")
    with pytest.raises(InputDataError, match=r"column 'u_alpha', row 7: value is missing"):
        read_log(tmp_path / "log.parquet")


def test_parquet_text_and_nan(tmp_path):
    n = 12
    good = pa.array(np.ones(n))
    texts = pa.array(["1"] * 4 + ["x1"] + ["1"] * (n - 5))
    pq.write_table(
        pa.table(
            {
                "t": np.arange(n) * DT,
                "u_alpha": good,
                "u_beta": texts,
                "i_alpha": good,
                "i_beta": good,
            }
        ),
        tmp_path / "text.parquet",
    )
    with pytest.raises(InputDataError, match=r"column 'u_beta', row 5: 'x1' is not a number"):
        read_log(tmp_path / "text.parquet")
    nan = np.ones(n)
    nan[9] = np.nan
    write_table(
        tmp_path / "nan.pq",
        {"t": np.arange(n) * DT, "u_alpha": nan, "u_beta": nan, "i_alpha": nan, "i_beta": nan},
    )
    with pytest.raises(InputDataError, match=r"column 'u_alpha', row 10: value is NaN"):
        read_log(tmp_path / "nan.pq")


# --------------------------------------------------------------------------- LoggedData


def test_logged_data_is_frozen_and_checks_shapes():
    n = 4
    data = LoggedData(
        time=np.arange(n) * DT,
        stator_voltage=np.zeros((n, 2), dtype=np.float32),
        stator_current=np.zeros((n, 2)),
        measured_speed_rpm=None,
        sample_period=DT,
    )
    assert data.stator_voltage.dtype == np.float64
    with pytest.raises(dataclasses.FrozenInstanceError):
        data.sample_period = 1.0  # type: ignore[misc]
    with pytest.raises(ParameterError, match="stator_current"):
        LoggedData(np.arange(n), np.zeros((n, 2)), np.zeros((n, 3)), None, DT)
    with pytest.raises(ParameterError, match="sample_period"):
        LoggedData(np.arange(n), np.zeros((n, 2)), np.zeros((n, 2)), None, 0.0)


def test_unreadable_reported_without_permission(logs, monkeypatch):
    path = logs.write()
    monkeypatch.setattr("imekf.io.csv_reading.os.access", lambda *args, **kwargs: False)
    with pytest.raises(InputDataError, match="log.csv: cannot read the file: permission denied"):
        read_log(path)


def test_missing_columns_choose_the_closer_layout(logs):
    path = logs.write_text("time,ua,ub,uc,ia,ib,ic\n0,1,2,3,4,5,6\n")
    with pytest.raises(InputDataError) as excinfo:
        read_log(path)
    text = message(excinfo)
    assert "'t' (did you mean 'time'?)" in text
    assert "'u_a' (did you mean 'ua'?)" in text and "'i_c' (did you mean 'ic'?)" in text


def test_parquet_non_numeric_type(tmp_path):
    n = 12
    ones = np.ones(n)
    columns = {"t": np.arange(n) * DT, "u_alpha": ones, "u_beta": ones, "i_alpha": ones}
    write_table(tmp_path / "log.parquet", {**columns, "i_beta": np.zeros(n, dtype=bool)})
    with pytest.raises(InputDataError, match="column 'i_beta': has type bool, expected numbers"):
        read_log(tmp_path / "log.parquet")


# --------------------------------------------------------------------------- epoch time stamps

EPOCH_S = 1_700_000_000


def _epoch_csv(path, stamps: list[str], n: int) -> None:
    columns = log_columns_for_epoch(n)
    lines = ["t,u_alpha,u_beta,i_alpha,i_beta"]
    for k in range(n):
        lines.append(",".join([stamps[k]] + [repr(float(columns[c][k]))
                                             for c in ("u_alpha", "u_beta", "i_alpha", "i_beta")]))
    path.write_text("\n".join(lines) + "\n")


def log_columns_for_epoch(n):
    angle = 2 * math.pi * 50.0 * np.arange(n) * DT
    return {"u_alpha": 300 * np.cos(angle), "u_beta": 300 * np.sin(angle),
            "i_alpha": 5 * np.cos(angle - 0.4), "i_beta": 5 * np.sin(angle - 0.4)}


@pytest.mark.parametrize("unit, stamp, words", [
    ("s", lambda k: f"{EPOCH_S + k // 10000}.{k % 10000:04d}", "epoch seconds"),
    ("ms", lambda k: f"{EPOCH_S * 1000 + k // 10}.{k % 10}", "epoch milliseconds"),
    ("us", lambda k: f"{EPOCH_S * 10**6 + 100 * k}", "epoch microseconds"),
    ("ns", lambda k: f"{EPOCH_S * 10**9 + 100_000 * k}", "epoch nanoseconds"),
])
def test_epoch_time_stamps_are_read_at_full_precision(tmp_path, unit, stamp, words):
    # At 1.7e9 s a float64 is good to 2.4e-7 s, 0.24 % of the 1e-4 s sample period:
    # read as floats these stamps fail the 1e-3 uniformity check.
    n = 25_000  # crosses whole seconds (and 9999 -> 10000 in the fraction)
    path = tmp_path / "epoch.csv"
    _epoch_csv(path, [stamp(k) for k in range(n)], n)
    data = read_log(path)
    assert data.sample_period == pytest.approx(DT, rel=1e-9)
    assert words in data.time_unit_note
    assert data.time[0] == pytest.approx(EPOCH_S, rel=1e-12)
    explicit = read_log(path, time_unit=unit)
    assert explicit.sample_period == pytest.approx(DT, rel=1e-9)


def test_epoch_nanoseconds_in_parquet_are_read_as_integers(tmp_path):
    n = 2000
    columns = log_columns_for_epoch(n)
    stamps = EPOCH_S * 10**9 + 100_000 * np.arange(n, dtype=np.int64)
    for t in (pa.array(stamps), pa.array(stamps).cast(pa.timestamp("ns"))):
        pq.write_table(pa.table({"t": t, **columns}), tmp_path / "e.parquet")
        data = read_log(tmp_path / "e.parquet")
        assert "nanoseconds" in data.time_unit_note
        assert data.sample_period == pytest.approx(DT, rel=1e-12)
        assert data.time[0] == pytest.approx(EPOCH_S, rel=1e-15)


def test_epoch_stamp_going_back_names_the_row(tmp_path):
    n = 50
    stamps = [f"{EPOCH_S}.{k:04d}" for k in range(n)]
    stamps[20] = stamps[19]
    _epoch_csv(tmp_path / "e.csv", stamps, n)
    with pytest.raises(InputDataError, match=r"data row 21 \(line 22\).*after the first row"):
        read_log(tmp_path / "e.csv")


def test_small_time_stamps_stay_seconds_without_a_note(logs):
    data = read_log(logs.write())
    assert data.time_unit_note == ""


def test_time_unit_scales_the_column(logs):
    columns = logs.columns(20)
    path = logs.write_cells(logs.cells({**columns, "t": columns["t"] * 1e6}))  # microseconds
    data = read_log(path, time_unit="us")
    assert data.sample_period == pytest.approx(DT, rel=1e-9)
    np.testing.assert_allclose(data.time, columns["t"], rtol=1e-12, atol=1e-15)
    assert "us" in data.time_unit_note


@pytest.mark.parametrize("column, value", [("u_alpha", 1e300), ("i_beta", -2e5)])
def test_absurd_voltage_or_current_is_named(logs, column, value):
    columns = logs.columns(20)
    columns[column][12] = value
    with pytest.raises(InputDataError, match=rf"column '{column}', data row 13 .*beyond any drive"):
        read_log(logs.write_cells(logs.cells(columns)))
