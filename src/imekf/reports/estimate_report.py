"""Reports of an estimation run over a log: output table, speed-error summary, plot."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from imekf.estimators.ekf import EkfResult
from imekf.estimators.registry import REGISTRY
from imekf.frames import polar

OUTPUT_COLUMNS = (
    "t",
    "i_alpha_hat",
    "i_beta_hat",
    "psi_alpha_hat",
    "psi_beta_hat",
    "psi_magnitude_hat",
    "psi_angle_hat",
    "omega_hat",
    "speed_rpm_hat",
)
"""Columns of the estimate file: s, A, A, Wb, Wb, Wb, rad, electrical rad/s, rpm."""


EXTRA_COLUMNS = {"load torque (N m)": "load_torque_hat",
                 "rotor resistance (ohm)": "rotor_resistance_hat"}
"""Column of an EKF variant's extra state (N m or ohm), after :data:`OUTPUT_COLUMNS`."""

DIAGNOSTIC_COLUMNS = ("nis", "log_likelihood")
"""Innovation diagnostics per row, after the estimate when the filter has them
(:attr:`EkfResult.nis`, dimensionless; :attr:`EkfResult.log_likelihood`, of a
density in 1/A^2)."""


BATCH_ROWS = 1 << 18
"""Rows per batch of :func:`estimate_batches` (the estimate file is written batch by
batch: the whole table of estimates never exists at once)."""


def _columns(result: EkfResult, rows: slice) -> dict[str, np.ndarray]:
    """Rows ``rows`` of the estimate as named columns (unrounded)."""
    flux = result.rotor_flux[rows]
    magnitude, angle = polar(flux)
    speed = result.electrical_speed[rows]
    columns = {
        "t": result.time[rows],
        "i_alpha_hat": result.stator_current[rows, 0],
        "i_beta_hat": result.stator_current[rows, 1],
        "psi_alpha_hat": flux[:, 0],
        "psi_beta_hat": flux[:, 1],
        "psi_magnitude_hat": magnitude,
        "psi_angle_hat": angle,
        "omega_hat": speed,
        "speed_rpm_hat": speed * (60.0 / (2.0 * math.pi * result.pole_pairs)),
    }
    if result.extra_state is not None:
        quantity = REGISTRY[result.estimator].extra_quantity
        columns[EXTRA_COLUMNS.get(quantity, "extra_state_hat")] = result.extra_state[rows]
    if result.nis is not None:
        columns["nis"] = result.nis[rows]
        columns["log_likelihood"] = result.log_likelihood[rows]
    return columns


def estimate_batches(result: EkfResult, digits: int | None = None,
                     rows: int = BATCH_ROWS) -> Iterator[dict[str, np.ndarray]]:
    """The estimate as consecutive batches of named columns (:func:`estimate_columns`
    row by row), for :func:`imekf.io.tables.write_table_batches`.

    Parameters
    ----------
    result : EkfResult
        The estimate.
    digits : int, optional
        Round every column but ``t`` to this many significant digits of the
        column's largest magnitude over the whole record
        (:func:`imekf.io.tables.round_to_digits`); None (default) keeps the float64
        values as computed.
    rows : int, optional
        Rows per batch (:data:`BATCH_ROWS`).

    Yields
    ------
    dict of str to ndarray
        The columns of the next ``rows`` rows.
    """
    n = len(result.time)
    spans = [slice(start, min(start + rows, n)) for start in range(0, n, rows)] or [slice(0, 0)]
    peaks: dict[str, float] = {}
    if digits is not None:  # one resolution per column, from its peak over all rows
        for span in spans:
            for name, values in _columns(result, span).items():
                finite = values[np.isfinite(values)]
                if finite.size:
                    peaks[name] = max(peaks.get(name, 0.0), float(np.max(np.abs(finite))))
    for span in spans:
        columns = _columns(result, span)
        if digits is not None:
            from imekf.io.tables import round_to_digits

            columns = {name: values if name == "t" else
                       round_to_digits(values, digits, peak=peaks.get(name, 0.0))
                       for name, values in columns.items()}
        yield columns


def estimate_columns(result: EkfResult, digits: int | None = None) -> dict[str, np.ndarray]:
    """The estimate as named columns, in the order of :data:`OUTPUT_COLUMNS`, then the
    extra state of an EKF variant (:data:`EXTRA_COLUMNS`) and the innovation diagnostics
    (:data:`DIAGNOSTIC_COLUMNS`) when the result has them.

    Parameters
    ----------
    result : EkfResult
        The estimate.
    digits : int, optional
        As :func:`estimate_batches`.
    """
    return next(estimate_batches(result, digits, rows=max(1, len(result.time))))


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


def summary_text(result: EkfResult, measured_rpm=None, skip_fraction: float = 0.1) -> str:
    """A few lines for the terminal."""
    n = len(result.time)
    tail = slice(int(np.ceil(skip_fraction * n)), None)
    lines = [
        f"samples {n}, {result.time[-1] - result.time[0]:.4g} s at "
        f"T = {result.config.resolved_sample_period * 1e6:.4g} us, "
        f"model '{result.config.discretization}'",
        f"estimated speed: mean {np.mean(result.speed_rpm[tail]):.2f} rpm over the last "
        f"{100 * (1 - skip_fraction):.0f} %, final {result.speed_rpm[-1]:.2f} rpm",
        f"estimated rotor flux magnitude: mean {np.mean(result.flux_magnitude[tail]):.4f} Wb",
    ]
    if result.nis is not None:
        lines.append(
            f"innovations: mean NIS {np.mean(result.nis[tail]):.3g} over the last "
            f"{100 * (1 - skip_fraction):.0f} % (2 if the model, Q and R describe the data; "
            f"above: R or Q too small), log-likelihood {result.total_log_likelihood:.6g}"
        )
    if measured_rpm is not None:
        s = speed_error_summary(result.time, result.speed_rpm, measured_rpm, skip_fraction)
        lines.append(
            f"speed error vs speed_rpm after t = {s.from_time:.4g} s (first "
            f"{100 * skip_fraction:.0f} % skipped): RMS {s.rms_rpm:.3f} rpm, "
            f"max {s.max_rpm:.3f} rpm, mean {s.mean_rpm:+.3f} rpm"
        )
    return "\n".join(lines)


MAX_PLOT_POINTS = 20_000


def _decimate(n: int) -> slice:
    return slice(None, None, max(1, n // MAX_PLOT_POINTS))


def plot_estimate(result: EkfResult, path: str | Path, measured_rpm=None,
                  title: str = "", zoom_duration: float = 0.1) -> Path:
    """Three panels: estimated (and measured) speed over the record, the estimated
    flux magnitude over the record, and the flux components over its last
    ``zoom_duration`` seconds at full resolution (long records are thinned to
    about :data:`MAX_PLOT_POINTS` points in the first two)."""
    from imekf.reports.plotting import plt, save_figure

    every = _decimate(len(result.time))
    t = result.time[every]
    fig, (ax1, ax2, ax3) = plt.subplots(3, 1, figsize=(9, 8.5))
    if measured_rpm is not None:
        ax1.plot(t, np.asarray(measured_rpm)[every], color="k", lw=1.0, label="measured")
    ax1.plot(t, result.speed_rpm[every], color="tab:blue", lw=1.0, label="estimated")
    ax1.set_ylabel("speed (rpm)")
    ax1.legend(loc="best")
    ax2.plot(t, result.flux_magnitude[every], color="k", lw=1.0)
    ax2.set_ylabel("|psi_r| estimated (Wb)")
    ax2.set_xlabel("time (s)")
    zoom = result.time >= result.time[-1] - zoom_duration
    ax3.plot(result.time[zoom], result.rotor_flux[zoom, 0], label="psi_alpha")
    ax3.plot(result.time[zoom], result.rotor_flux[zoom, 1], label="psi_beta")
    ax3.set_ylabel("rotor flux estimated (Wb)")
    ax3.set_xlabel(f"time (s), last {zoom_duration:g} s")
    ax3.legend(loc="upper right")
    for ax in (ax1, ax2, ax3):
        ax.grid(True, alpha=0.3)
    if title:
        ax1.set_title(title)
    fig.tight_layout()
    return save_figure(fig, path)
