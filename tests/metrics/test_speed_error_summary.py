"""The speed error of a filter over a log, after its start-up share: worked out by hand."""

import math

import numpy as np
import pytest

from imekf.metrics.estimate import speed_error_summary


def test_the_error_after_the_skipped_share_by_hand():
    """20 rows, 10 % skipped: rows 2 to 19 count. Estimated minus measured is +3, -3 in
    turn, but 4 on row 19 (the largest); the skipped rows hold 1000."""
    time = 0.5 * np.arange(20)
    measured = np.full(20, 600.0)
    error = np.where(np.arange(20) % 2 == 0, 3.0, -3.0)
    error[:2] = 1000.0
    error[19] = 4.0
    s = speed_error_summary(time, measured + error, measured, skip_fraction=0.1)
    counted = error[2:]
    assert s.rms_rpm == pytest.approx(math.sqrt(np.mean(counted**2)), rel=1e-12)
    assert s.rms_rpm == pytest.approx(math.sqrt((17 * 9 + 4**2) / 18), rel=1e-12)
    assert s.max_rpm == 4.0
    assert s.mean_rpm == pytest.approx((9 * 3 - 8 * 3 + 4) / 18, rel=1e-12)
    assert s.from_time == 1.0 and s.skipped_fraction == 0.1
    assert speed_error_summary(time, measured + error, measured) == s  # 10 % by default
    # the skip is rounded up: 10 % of 25 rows is 2.5, so 3 rows are skipped
    t25 = 0.1 * np.arange(25)
    e25 = np.zeros(25)
    e25[2] = 50.0
    s25 = speed_error_summary(t25, e25, np.zeros(25), 0.1)
    assert s25.max_rpm == 0.0 and s25.from_time == pytest.approx(0.3)
    # nothing skipped: the first row counts, a negative error's size is its maximum
    s0 = speed_error_summary(time, measured - np.arange(20), measured, 0.0)
    assert s0.max_rpm == 19.0 and s0.mean_rpm == -9.5 and s0.from_time == 0.0
