"""The estimate file's batches (reports.estimate_report.estimate_batches)."""

from __future__ import annotations

import numpy as np
import pytest

from imekf.estimators.ekf import EkfConfig, run_ekf
from imekf.motor.motor_file import load_motor
from imekf.reports.estimate_report import estimate_batches, estimate_columns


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
    whole = estimate_columns(result, digits)
    batches = list(estimate_batches(result, digits, rows=700))
    assert [len(b["t"]) for b in batches] == [700, 700, 700, 700, 200]
    for name, values in whole.items():
        np.testing.assert_array_equal(np.concatenate([b[name] for b in batches]), values)
    if digits is not None:  # one resolution per column: that of its peak over all rows
        exact = estimate_columns(result)
        for name in ("speed_rpm_hat", "psi_magnitude_hat"):
            peak = np.max(np.abs(exact[name]))
            step = 10.0 ** (np.floor(np.log10(peak)) - digits + 1)
            assert np.max(np.abs(whole[name] - exact[name])) <= 0.5 * step * (1 + 1e-9)
            np.testing.assert_allclose(whole[name] / step, np.round(whole[name] / step),
                                       atol=1e-6)
