"""The estimate file's batches and the summary gathered batch by batch
(reports.estimate_report.estimate_batches, EstimateSummary)."""

from __future__ import annotations

import numpy as np
import pytest

from imekf.estimators.ekf import EkfConfig, run_ekf
from imekf.motor.motor_file import load_motor
from imekf.reports.estimate_report import (
    EstimateSummary,
    estimate_batches,
    estimate_columns,
    summary_text,
)


@pytest.fixture(scope="module")
def result():
    motor = load_motor("motulator-2.2kw")
    n = 3000
    t = np.arange(n) * 1e-4
    voltage = 300.0 * np.column_stack([np.cos(314.0 * t), np.sin(314.0 * t)])
    current = 5.0 * np.column_stack([np.cos(314.0 * t - 0.5), np.sin(314.0 * t - 0.5)])
    return run_ekf(motor, voltage, current, EkfConfig(sample_period=1e-4))


@pytest.mark.parametrize("digits", [None, 3, 8])
def test_batches_are_the_columns_cut_in_rows(result, digits):
    exact = estimate_columns(result)
    batches = list(estimate_batches(result, digits, rows=700))
    assert [len(b["t"]) for b in batches] == [700, 700, 700, 700, 200]
    for name, values in exact.items():
        joined = np.concatenate([b[name] for b in batches])
        if digits is None or name == "t":
            np.testing.assert_array_equal(joined, values)
            continue
        for k, batch in enumerate(batches):  # the resolution of each batch's own peak
            part = values[700 * k:700 * k + len(batch[name])]
            peak = np.max(np.abs(part))
            step = 10.0 ** (np.floor(np.log10(peak)) - digits + 1) if peak else 0.0
            assert np.max(np.abs(batch[name] - part)) <= 0.5 * step * (1 + 1e-9) + 1e-300


def _summary_reference(result, measured, skip=0.1):
    """The figures of the summary computed on whole arrays (not batch by batch)."""
    n = len(result.time)
    tail = slice(int(np.ceil(skip * n)), None)
    error = result.speed_rpm[tail] - measured[tail]
    return [f"{np.mean(result.speed_rpm[tail]):.2f}", f"{result.speed_rpm[-1]:.2f}",
            f"{np.mean(result.flux_magnitude[tail]):.4f}", f"{np.mean(result.nis[tail]):.3g}",
            f"{np.sum(result.log_likelihood):.6g}", f"{np.sqrt(np.mean(error**2)):.3f}",
            f"{np.max(np.abs(error)):.3f}", f"{np.mean(error):+.3f}",
            f"{result.time[tail.start]:.4g}"]


@pytest.mark.parametrize("rows", [1, 299, 300, 301, 3000])
def test_summary_in_batches_is_the_summary_of_the_whole(result, rows):
    measured = result.speed_rpm + np.sin(np.arange(len(result.time)))
    summary = EstimateSummary(len(result.time), measured)
    for columns in estimate_batches(result, rows=rows):
        summary.add(columns)
    text = summary.text(result.config)
    assert text == summary_text(result, measured)
    for figure in _summary_reference(result, measured):
        assert figure in text, (figure, text)


def test_summary_refuses_rows_beyond_the_record(result):
    from imekf.errors import ParameterError

    summary = EstimateSummary(len(result.time))
    summary.add(estimate_columns(result))
    with pytest.raises(ParameterError, match="more than"):
        summary.add(estimate_columns(result))
