"""The log contract again with the log read in batches of 7 rows: a bad value, a time
stamp or a null in a later batch is named with its row counted from the start of the
file, and nothing is written (``imekf estimate`` streams its log batch by batch)."""

from __future__ import annotations

import pytest
from test_contract_logs import (  # noqa: F401 -- collected again, with small batches
    test_csv_absurd_voltage_or_current_named_not_a_divergence,
    test_csv_bad_time_column,
    test_csv_bad_value_named_by_column_and_row,
    test_csv_property_any_bad_cell_is_named_with_its_row,
    test_csv_sizes,
    test_parquet_bad_types,
    test_parquet_null_named_by_column_and_row,
)

from imekf.logs import reading as logs


@pytest.fixture(autouse=True)
def _batches_of_seven_rows(monkeypatch):
    monkeypatch.setattr(logs, "BATCH_ROWS", 7)
