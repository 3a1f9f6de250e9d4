"""A study's summary: runs per status, and each metric's median and 5th/95th percentiles
over the runs that have it, against NumPy on the same values."""

import math
from collections import Counter

import numpy as np
import pyarrow as pa
import pytest

from imekf.reports.sweep_report import metric_summary, status_counts


def table(seed=4, n=57):
    rng = np.random.default_rng(seed)
    status = rng.choice(["ok", "ok", "ok", "failed", "diverged", "error"], n).tolist()
    speed = rng.lognormal(1.0, 0.8, n)
    flux = rng.normal(2.0, 0.5, n)
    # runs without a metric: None (diverged, error) or NaN (a metric a run did not reach)
    speed_col = [None if s in ("diverged", "error") else float(v)
                 for s, v in zip(status, speed, strict=True)]
    flux_col = [math.nan if k % 5 == 0 else float(v) for k, v in enumerate(flux)]
    return pa.table({"run": list(range(n)), "status": status, "speed": speed_col,
                     "flux": flux_col, "none": [None] * n}), speed_col, flux_col, status


def test_percentiles_and_median_are_numpys_over_the_finite_values():
    t, speed, flux, _ = table()
    summary = metric_summary(t, ["speed", "flux", "none"])
    for name, column in (("speed", speed), ("flux", flux)):
        v = np.array([x for x in column if x is not None and math.isfinite(x)])
        assert summary[name] == {
            "runs": v.size,
            "median": pytest.approx(float(np.median(v)), rel=1e-15),
            "p05": pytest.approx(float(np.percentile(v, 5)), rel=1e-15),
            "p95": pytest.approx(float(np.percentile(v, 95)), rel=1e-15),
        }
        # a skewed metric: the 95th percentile well above the median, the 5th below
        assert summary[name]["p05"] < summary[name]["median"] < summary[name]["p95"]
    assert summary["none"] == {"runs": 0}
    assert list(summary) == ["speed", "flux", "none"]


def test_percentiles_of_a_known_ramp():
    """0, 1, ..., 100: the q-th percentile is q (linear interpolation), the median 50."""
    t = pa.table({"status": ["ok"] * 101, "m": [float(k) for k in range(101)]})
    assert metric_summary(t, ["m"])["m"] == {"runs": 101, "median": 50.0, "p05": 5.0,
                                             "p95": 95.0}


def test_status_counts_are_the_runs_per_status():
    t, _, _, status = table()
    assert status_counts(t) == dict(Counter(status))
    assert sum(status_counts(t).values()) == t.num_rows
    assert status_counts(pa.table({"status": ["ok", "ok", "failed"]})) == {"ok": 2,
                                                                          "failed": 1}
