"""The contract for logs given to ``imekf estimate`` (CSV and Parquet).

Every bad log names the file, the column and the data row (rows counted from
1: the first row after the header is data row 1), exits 2 and writes nothing.
"""

from __future__ import annotations

import gzip

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from contract_check import assert_refused
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROWS = 30
COLUMNS = ["t", "u_alpha", "u_beta", "i_alpha", "i_beta", "speed_rpm"]


def good_rows() -> list[list[str]]:
    k = np.arange(ROWS)
    values = [k * 1e-4, 300 * np.cos(k * 0.03), 300 * np.sin(k * 0.03), 4 * np.cos(k * 0.03),
              4 * np.sin(k * 0.03), np.full(ROWS, 1400.0)]
    return [[repr(float(v[i])) for v in values] for i in range(ROWS)]


def csv_text(rows, header=COLUMNS, sep=",") -> str:
    return sep.join(header) + "\n" + "".join(sep.join(r) + "\n" for r in rows)


def estimate(log="log.csv") -> list[str]:
    return ["estimate", log, "--motor", "motulator-2.2kw", "--out", "e.csv", "--no-progress"]


def set_cell(row: int, column: str, token: str) -> list[list[str]]:
    """The good rows with data row ``row`` (from 1) of ``column`` replaced by ``token``."""
    rows = good_rows()
    rows[row - 1][COLUMNS.index(column)] = token
    return rows


BAD_TOKENS = ["abc", "1;5", "", "nan", "inf", "-inf", "1.2.3", "0x1F", "--1", "1e400"]


@pytest.mark.parametrize("column", COLUMNS)
@pytest.mark.parametrize("token", BAD_TOKENS)
def test_csv_bad_value_named_by_column_and_row(tmp_path, column, token):
    (tmp_path / "log.csv").write_text(csv_text(set_cell(7, column, token)))
    assert_refused(estimate(), tmp_path, ["log.csv", repr(column), "data row 7"],
                   "log: values")


@pytest.mark.parametrize("column", ["u_alpha", "u_beta", "i_alpha", "i_beta"])
@pytest.mark.parametrize("token", ["1e300", "-1e300", "2e5"])
def test_csv_absurd_voltage_or_current_named_not_a_divergence(tmp_path, column, token):
    (tmp_path / "log.csv").write_text(csv_text(set_cell(12, column, token)))
    line = assert_refused(estimate(), tmp_path, ["log.csv", repr(column), "data row 12"],
                          "log: values")
    assert "diverged" not in line


@pytest.mark.parametrize("row, token, words", [
    (5, "0.0003", ["data row 5", "strictly increasing"]),       # time goes back
    (6, "0.0004", ["data row 6", "strictly increasing"]),       # time repeats
    (9, "0.00085", ["data row 9", "uniformly sampled"]),
    (30, "1.0", ["data row 30", "uniformly sampled"]),
])
def test_csv_bad_time_column(tmp_path, row, token, words):
    (tmp_path / "log.csv").write_text(csv_text(set_cell(row, "t", token)))
    assert_refused(estimate(), tmp_path, ["log.csv", "'t'", *words], "log: time column")


@pytest.mark.parametrize("drop", COLUMNS[:5])
def test_csv_missing_column(tmp_path, drop):
    keep = [i for i, c in enumerate(COLUMNS) if c != drop]
    rows = [[r[i] for i in keep] for r in good_rows()]
    (tmp_path / "log.csv").write_text(csv_text(rows, [COLUMNS[i] for i in keep]))
    assert_refused(estimate(), tmp_path, ["log.csv", repr(drop)], "log: missing columns")


@pytest.mark.parametrize("header, word", [
    (["t", "u_alpha", "u_beta", "i_alpha", "i_alpha", "speed_rpm"], "i_beta"),
    (["t", "u_alpha", "u_beta", "i_alpha", "i_beta", "t"], "'t'"),
    (["time", "u_alpha", "u_beta", "i_alpha", "i_beta", "x"], "did you mean 'time'"),
    (["T", "U_alpha", "u_beta", "i_alpha", "i_beta", "x"], "'t'"),
    (["t", "u_a", "u_b", "i_a", "i_b", "i_c"], "u_c"),
])
def test_csv_wrong_or_duplicated_header(tmp_path, header, word):
    (tmp_path / "log.csv").write_text(csv_text(good_rows(), header))
    assert_refused(estimate(), tmp_path, ["log.csv", word], "log: missing columns")


@pytest.mark.parametrize("data, word", [
    (b"", "log.csv"),
    (",".join(COLUMNS).encode() + b"\n", "log.csv"),                     # header only
    (csv_text(good_rows()[:5]).encode(), "5 data rows"),                 # too few rows
    (csv_text(good_rows(), sep=";").encode(), "log.csv"),                # wrong separator
    (csv_text(good_rows()).encode("utf-16"), "log.csv"),
    (bytes(range(256)) * 8, "log.csv"),
    (b"\x89PNG\r\n\x1a\n" + b"\0" * 200, "log.csv"),
    (csv_text(good_rows()).encode()[:-40] + b"\xff\xfe,1,2\n", "log.csv"),
    (csv_text(good_rows()).replace("\n", "\n,,,,,,,\n", 1).encode(), "log.csv"),  # extra field
    (csv_text([r[:4] for r in good_rows()]).encode(), "log.csv"),        # short rows
    (csv_text(set_cell(7, "u_beta", "1,5")).encode(), "data row 7"),     # decimal comma
])
def test_csv_malformed_files(tmp_path, data, word):
    (tmp_path / "log.csv").write_bytes(data)
    assert_refused(estimate(), tmp_path, [word], "log: malformed files")


def test_csv_gz_that_is_not_gzip(tmp_path):
    (tmp_path / "log.csv.gz").write_bytes(csv_text(good_rows()).encode())
    assert_refused(estimate("log.csv.gz"), tmp_path, ["log.csv.gz"], "log: malformed files")


def test_csv_gz_cut_off(tmp_path):
    data = gzip.compress(csv_text(good_rows()).encode())
    (tmp_path / "log.csv.gz").write_bytes(data[: len(data) // 2])
    assert_refused(estimate("log.csv.gz"), tmp_path, ["log.csv.gz"], "log: malformed files")


@pytest.mark.parametrize("name", ["nothere.csv", "folder", ""])
def test_log_path_missing_or_a_folder(tmp_path, name):
    (tmp_path / "folder").mkdir()
    assert_refused(estimate(name), tmp_path, [name] if name else ["error"], "log: paths")


def parquet(tmp_path, columns: dict, name="log.parquet"):
    pq.write_table(pa.table(columns), tmp_path / name)


def good_columns() -> dict:
    rows = good_rows()
    return {c: pa.array([float(r[i]) for r in rows]) for i, c in enumerate(COLUMNS)}


@pytest.mark.parametrize("column", COLUMNS)
def test_parquet_null_named_by_column_and_row(tmp_path, column):
    columns = good_columns()
    values = columns[column].to_pylist()
    values[10] = None
    columns[column] = pa.array(values, pa.float64())
    parquet(tmp_path, columns)
    assert_refused(estimate("log.parquet"), tmp_path, ["log.parquet", repr(column), "row 11"],
                   "log: values")


@pytest.mark.parametrize("column", ["u_alpha", "i_beta", "t"])
@pytest.mark.parametrize("kind", ["text", "bool", "absurd"])
def test_parquet_bad_types(tmp_path, column, kind):
    columns = good_columns()
    values = columns[column].to_pylist()
    if kind == "text":
        columns[column] = pa.array([str(v) for v in values[:3]] + ["x"] + [str(v) for v in
                                                                          values[4:]])
        words = ["row 4"]
    elif kind == "bool":
        columns[column] = pa.array([True] * ROWS)
        words = ["bool"]
    else:
        values[3] = 1e300 if column != "t" else values[3] + 1.0
        columns[column] = pa.array(values)
        words = ["row 4"] if column != "t" else ["row 5", "strictly increasing"]
    parquet(tmp_path, columns)
    assert_refused(estimate("log.parquet"), tmp_path, ["log.parquet", repr(column), *words],
                   "log: values")


def test_parquet_corrupt(tmp_path):
    (tmp_path / "log.parquet").write_bytes(b"PAR1" + b"\0" * 100)
    assert_refused(estimate("log.parquet"), tmp_path, ["log.parquet"], "log: malformed files")


def is_finite_number(token: str) -> bool:
    try:
        return np.isfinite(float(token))
    except ValueError:
        return False


@settings(max_examples=60, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(column=st.sampled_from(COLUMNS), row=st.integers(1, ROWS),
       token=st.one_of(st.sampled_from(BAD_TOKENS),
                       st.text(alphabet="abcxyz!?# ", min_size=1, max_size=5),
                       st.floats(min_value=1e6, max_value=1e307).map(repr)))
def test_csv_property_any_bad_cell_is_named_with_its_row(tmp_path_factory, column, row, token):
    folder = tmp_path_factory.mktemp("log")
    if column == "speed_rpm" and is_finite_number(token):
        token = "x"  # a large measured speed is a number, not an error
    (folder / "log.csv").write_text(csv_text(set_cell(row, column, token)))
    words = ["log.csv", repr(column), f"data row {row}"]
    if column == "t" and is_finite_number(token) and row < ROWS:
        # a time stamp far ahead: the next row is where time stops increasing
        words[-1] = f"data row {row + 1}"
    assert_refused(estimate(), folder, words, "log: values (generated)")


@pytest.mark.parametrize("data, words", [
    (("t," + ",".join(f"c{i}" for i in range(100_000)) + "\n0,1\n").encode(), ["'u_alpha'"]),
    ((csv_text(good_rows()[:4]) + "0.0004," + "1" * 5_000_000 + "\n").encode(),
     ["data row 5 (line 6)", "longer than"]),
    (("t,u_alpha," + "x" * 5_000_000 + "\n").encode(), ["line 1", "CSV header"]),
    (csv_text(good_rows()[:9]).encode(), ["9 data rows", "at least 10"]),
])
def test_csv_sizes(tmp_path, data, words):
    (tmp_path / "log.csv").write_bytes(data)
    assert_refused(estimate(), tmp_path, ["log.csv", *words], "log: sizes")


def test_csv_with_a_byte_order_mark_and_crlf_line_ends_is_read(tmp_path, monkeypatch):
    from contract_check import run_cli

    text = csv_text(good_rows()).replace("\n", "\r\n")
    (tmp_path / "log.csv").write_bytes(b"\xef\xbb\xbf" + text.encode())
    monkeypatch.chdir(tmp_path)
    status, out, err = run_cli(estimate())
    assert status == 0, err
    assert "samples 30" in out
