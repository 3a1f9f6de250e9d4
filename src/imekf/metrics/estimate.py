"""The speed error of an estimate against a logged (measured) speed."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SpeedErrorSummary:
    """Estimated minus measured speed after a start-up share of the record is skipped.

    Attributes
    ----------
    rms_rpm, max_rpm : float
        RMS and maximum absolute error, rpm.
    mean_rpm : float
        Mean error (bias), rpm.
    skipped_fraction : float
        Share of the record left out at its start.
    from_time : float
        Time from which the error is taken, s.
    """

    rms_rpm: float
    max_rpm: float
    mean_rpm: float
    skipped_fraction: float
    from_time: float


def speed_error_summary(time, estimated_rpm, measured_rpm,
                        skip_fraction: float = 0.1) -> SpeedErrorSummary:
    """RMS, max and mean of estimated minus measured speed after ``skip_fraction``."""
    start = int(np.ceil(skip_fraction * len(time)))
    error = np.asarray(estimated_rpm)[start:] - np.asarray(measured_rpm)[start:]
    return SpeedErrorSummary(
        rms_rpm=float(np.sqrt(np.mean(error**2))),
        max_rpm=float(np.max(np.abs(error))),
        mean_rpm=float(np.mean(error)),
        skipped_fraction=skip_fraction,
        from_time=float(time[start]),
    )
