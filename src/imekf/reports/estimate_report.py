"""Reports of an estimation run over a log: output table, speed-error summary, plot."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from imekf.errors import ParameterError
from imekf.estimators.ekf import EstimateResult
from imekf.estimators.registry import ExtraState, estimator_spec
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


DIAGNOSTIC_COLUMNS = ("nis", "log_likelihood")
"""Innovation diagnostics per row, after the estimate when the filter has them
(:attr:`EstimateResult.nis`, dimensionless; :attr:`EstimateResult.log_likelihood`, of a
density in 1/A^2)."""


BATCH_ROWS = 1 << 18
"""Rows per batch of :func:`estimate_batches` (the estimate file is written batch by
batch: the whole table of estimates never exists at once)."""


def estimate_extras(result: EstimateResult) -> list[tuple[ExtraState, np.ndarray]]:
    """The estimate's extra states: each descriptor of its estimator with its values (its
    unit), in the order of the estimator's declaration; empty for one without any."""
    extras = estimator_spec(result.estimator).extras
    return list(zip(extras, result.extra_states.values(), strict=True))


def _columns(result: EstimateResult, rows: slice) -> dict[str, np.ndarray]:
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
    # an estimator's extra states with their unit in the name (ExtraState.column)
    for extra, values in estimate_extras(result):
        columns[f"{extra.column}_hat"] = values[rows]
    if result.nis is not None:
        columns["nis"] = result.nis[rows]
        columns["log_likelihood"] = result.log_likelihood[rows]
    return columns


def estimate_batches(result: EstimateResult, digits: int | None = None,
                     rows: int = BATCH_ROWS) -> Iterator[dict[str, np.ndarray]]:
    """The estimate as consecutive batches of named columns (:func:`estimate_columns`
    row by row), for :func:`imekf.io.tables.write_table_batches`.

    Parameters
    ----------
    result : EstimateResult
        The estimate.
    digits : int, optional
        Round every column but ``t`` to this many significant digits of the
        column's largest magnitude in the batch (:func:`rounded_columns`); None
        (default) keeps the float64 values as computed.
    rows : int, optional
        Rows per batch (:data:`BATCH_ROWS`).

    Yields
    ------
    dict of str to ndarray
        The columns of the next ``rows`` rows.
    """
    n = len(result.time)
    spans = [slice(start, min(start + rows, n)) for start in range(0, n, rows)] or [slice(0, 0)]
    for span in spans:
        yield rounded_columns(_columns(result, span), digits)


def rounded_columns(columns: dict[str, np.ndarray], digits: int | None
                    ) -> dict[str, np.ndarray]:
    """``columns`` with every one but ``t`` rounded to ``digits`` significant digits of
    its own largest magnitude (:func:`imekf.io.tables.round_to_digits`); as they are
    for None."""
    if digits is None:
        return columns
    from imekf.io.tables import round_to_digits

    return {name: values if name == "t" else round_to_digits(values, digits)
            for name, values in columns.items()}


def estimate_columns(result: EstimateResult, digits: int | None = None) -> dict[str, np.ndarray]:
    """The estimate as named columns, in the order of :data:`OUTPUT_COLUMNS`, then the
    extra states of an EKF variant (``<ExtraState.column>_hat``, the unit in the name:
    ``stator_resistance_ohm_hat``, ``load_torque_nm_hat``) and the innovation
    diagnostics (:data:`DIAGNOSTIC_COLUMNS`) when the result has them.

    Parameters
    ----------
    result : EstimateResult
        The estimate.
    digits : int, optional
        As :func:`estimate_batches`.
    """
    return next(estimate_batches(result, digits, rows=max(1, len(result.time))))


class EstimateSummary:
    """The terminal summary of an estimate, gathered batch by batch (:meth:`add`), so that
    a record written in batches is summarised without keeping it.

    Parameters
    ----------
    rows : int
        Rows of the whole record.
    measured_rpm : array_like, shape (rows,), optional
        Measured speed, rpm, for the speed error.
    skip_fraction : float, optional
        Share of the record at its start left out of the means and the error.
    measured_in_batches : bool, optional
        The measured speed comes with each batch (:meth:`add`) instead.
    extras : tuple of ExtraState, optional
        The estimator's extra states (its spec's ``extras``): a line each, their mean
        over the same rows and their final value.
    """

    def __init__(self, rows: int, measured_rpm=None, skip_fraction: float = 0.1,
                 measured_in_batches: bool = False, extras: tuple[ExtraState, ...] = ()):
        self.rows = rows
        self.measured = None if measured_rpm is None else np.asarray(measured_rpm)
        self.has_measured = self.measured is not None or measured_in_batches
        self.skip_fraction = skip_fraction
        self.tail_start = int(np.ceil(skip_fraction * rows))
        self.seen = 0
        self.first_time = self.last_time = self.final_speed = math.nan
        self.from_time = math.nan
        self.sums = {"speed": 0.0, "flux": 0.0, "nis": 0.0, "ll": 0.0, "err": 0.0,
                     "err2": 0.0}
        self.max_error = 0.0
        self.has_nis = False
        self.extras = tuple(extras)
        self.extra_sums = {e.key: 0.0 for e in self.extras}
        self.extra_final = {e.key: math.nan for e in self.extras}

    def add(self, columns: dict[str, np.ndarray], measured_rpm=None) -> None:
        """The next batch's columns (:func:`estimate_batches`, unrounded), and its
        measured speed, rpm, when the summary was made with ``measured_in_batches``."""
        start, m = self.seen, len(columns["t"])
        if start + m > self.rows:
            raise ParameterError(f"EstimateSummary: {start + m} rows given, more than the "
                                 f"{self.rows} of the record")
        if m == 0:
            return
        if start == 0:
            self.first_time = float(columns["t"][0])
        self.last_time = float(columns["t"][-1])
        speed = columns["speed_rpm_hat"]
        self.final_speed = float(speed[-1])
        for e in self.extras:
            self.extra_final[e.key] = float(columns[f"{e.column}_hat"][-1])
        tail = slice(max(self.tail_start - start, 0), None)
        if self.tail_start - start < m:
            if self.tail_start >= start:
                self.from_time = float(columns["t"][self.tail_start - start])
            self.sums["speed"] += float(np.sum(speed[tail]))
            self.sums["flux"] += float(np.sum(columns["psi_magnitude_hat"][tail]))
            if "nis" in columns:
                self.sums["nis"] += float(np.sum(columns["nis"][tail]))
            for e in self.extras:
                self.extra_sums[e.key] += float(np.sum(columns[f"{e.column}_hat"][tail]))
            if self.has_measured:
                measured = (self.measured[start:start + m] if measured_rpm is None
                            else np.asarray(measured_rpm))
                error = speed[tail] - measured[tail]
                self.sums["err"] += float(np.sum(error))
                self.sums["err2"] += float(np.sum(error**2))
                self.max_error = max(self.max_error, float(np.max(np.abs(error))))
        if "nis" in columns:
            self.has_nis = True
            self.sums["ll"] += float(np.sum(columns["log_likelihood"]))
        self.seen += m

    def text(self, config) -> str:
        """A few lines for the terminal; ``config`` the estimator's :class:`EkfConfig`."""
        count = self.rows - self.tail_start
        share = f"{100 * (1 - self.skip_fraction):.0f} %"
        reuse = (f", its coefficients reused within {config.zoh_reuse_tolerance:g} rad/s "
                 "(ekf.zoh_reuse_tolerance, an approximation)"
                 if config.discretization == "zoh" and config.zoh_reuse_tolerance else "")
        lines = [
            f"samples {self.rows}, {self.last_time - self.first_time:.4g} s at "
            f"T = {config.resolved_sample_period * 1e6:.4g} us, "
            f"model '{config.discretization}'{reuse}",
            f"estimated speed: mean {self.sums['speed'] / count:.2f} rpm over the last "
            f"{share}, final {self.final_speed:.2f} rpm",
            f"estimated rotor flux magnitude: mean {self.sums['flux'] / count:.4f} Wb",
        ]
        lines += [f"estimated {e.symbol}: mean {self.extra_sums[e.key] / count:.4g} {e.unit} "
                  f"over the last {share}, final {self.extra_final[e.key]:.4g} {e.unit}"
                  for e in self.extras]
        if self.has_nis:
            lines.append(
                f"innovations: mean NIS {self.sums['nis'] / count:.3g} over the last "
                f"{share} (2 if the model, Q and R describe the data; "
                f"above: R or Q too small), log-likelihood {self.sums['ll']:.6g}"
            )
        if self.has_measured:
            lines.append(
                f"speed error vs speed_rpm after t = {self.from_time:.4g} s (first "
                f"{100 * self.skip_fraction:.0f} % skipped): "
                f"RMS {math.sqrt(self.sums['err2'] / count):.3f} rpm, "
                f"max {self.max_error:.3f} rpm, mean {self.sums['err'] / count:+.3f} rpm"
            )
        return "\n".join(lines)


def summary_text(result: EstimateResult, measured_rpm=None, skip_fraction: float = 0.1) -> str:
    """A few lines for the terminal (:class:`EstimateSummary` over the whole result)."""
    summary = EstimateSummary(len(result.time), measured_rpm, skip_fraction,
                              extras=estimator_spec(result.estimator).extras)
    for columns in estimate_batches(result):
        summary.add(columns)
    return summary.text(result.config)


def plot_estimate(result: EstimateResult, path: str | Path, measured_rpm=None,
                  title: str = "", zoom_duration: float = 0.1) -> Path:
    """Three panels: estimated (and measured) speed over the record, the estimated
    flux magnitude over the record, and the flux components over its last
    ``zoom_duration`` seconds at full resolution; then a panel per extra state of the
    estimator (R_s, R_r, load torque). Long records are drawn from their min/max envelope
    (:func:`~imekf.reports.plotting.plot_trace`: spikes kept) but for the zoom; every
    label names the estimator."""
    from imekf.reports.plotting import legend_in_quiet_corner, plot_trace, plt, save_figure

    t = result.time
    name = result.estimator
    extras = estimate_extras(result)
    fig, axes = plt.subplots(3 + len(extras), 1, figsize=(9, 8.5 + 2.4 * len(extras)))
    ax1, ax2, ax3 = axes[:3]
    if measured_rpm is not None:
        plot_trace(ax1, t, np.asarray(measured_rpm), color="k", lw=1.0, label="measured")
    plot_trace(ax1, t, result.speed_rpm, color="tab:blue", lw=1.0,
               label=f"estimated ({name})")
    ax1.set_ylabel("speed (rpm)")
    legend_in_quiet_corner(ax1)
    plot_trace(ax2, t, result.flux_magnitude, color="k", lw=1.0)
    ax2.set_ylabel(f"|psi_r| estimated by {name} (Wb)")
    ax2.set_xlabel("time (s)")
    zoom = result.time >= result.time[-1] - zoom_duration
    ax3.plot(result.time[zoom], result.rotor_flux[zoom, 0], label=f"psi_alpha ({name})")
    ax3.plot(result.time[zoom], result.rotor_flux[zoom, 1], label=f"psi_beta ({name})")
    ax3.set_ylabel("rotor flux estimated (Wb)")
    ax3.set_xlabel(f"time (s), last {zoom_duration:g} s")
    legend_in_quiet_corner(ax3, headroom=0.3, ncol=2)  # a band above the waves
    for ax, (extra, values) in zip(axes[3:], extras, strict=True):
        plot_trace(ax, t, values, color="tab:blue", lw=1.0,
                   label=f"estimated {extra.symbol} ({name})")
        ax.set_ylabel(f"{extra.symbol} ({extra.unit})")
        ax.set_xlabel("time (s)")
        legend_in_quiet_corner(ax)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    ax1.set_title(title or f"estimates of {name}")
    fig.tight_layout()
    return save_figure(fig, path, laid_out=True)
