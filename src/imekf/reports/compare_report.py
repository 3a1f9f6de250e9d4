"""Estimators side by side: per-cell metrics, the table (Markdown, CSV), figures."""

from __future__ import annotations

import math
from pathlib import Path

from imekf.metrics.compare import sensored
from imekf.scenarios.scenario import Scenario
from imekf.simulation.drive import DriveResult

COLUMNS = (
    ("scenario", "scenario", "{}"),
    ("estimator", "estimator", "{}"),
    ("verdict", "verdict", "{}"),
    ("speed_error_rms_rpm", "speed err RMS (rpm)", "{:.2f}"),
    ("speed_error_rms_percent", "RMS (% rated)", "{:.2f}"),
    ("speed_error_max_rpm", "speed err max (rpm)", "{:.1f}"),
    ("speed_error_max_percent", "max (% rated)", "{:.1f}"),
    ("speed_error_rms_rpm_steady", "steady RMS (rpm)", "{:.2f}"),
    ("speed_error_mean_rpm_steady", "steady mean (rpm)", "{:.2f}"),
    ("speed_tracking_error_rpm", "true - ref, steady (rpm)", "{:.2f}"),
    ("flux_angle_error_deg", "flux angle err RMS (deg)", "{:.2f}"),
    ("flux_magnitude_error_percent", "flux mag err (%)", "{:.2f}"),
    ("extra_error", "extra state err", "{}"),
    ("convergence_time_s", "converged at (s)", "{:.3f}"),
)
"""Table columns: key, heading, format."""


def _format(value, fmt: str) -> str:
    if isinstance(value, float) and math.isnan(value):
        return "n/a"
    if isinstance(value, bool):
        return "DIVERGED" if value else "no"
    return fmt.format(value)


def markdown_table(rows: list[dict]) -> str:
    """The grid as Markdown: the sensorless estimators' table, then (under a heading of
    its own) that of the estimators that read the encoder's speed."""
    header = ["| " + " | ".join(h for _, h, _ in COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    parts = []
    for title, group in (("Sensorless", [r for r in rows if not sensored(r["estimator"])]),
                         ("Sensored: these read the encoder's speed (a reference, not "
                          "comparable with the sensorless rows)",
                          [r for r in rows if sensored(r["estimator"])])):
        if group:
            lines = [f"{title}:", "", *header]
            lines += ["| " + " | ".join(_format(row[k], f) for k, _, f in COLUMNS) + " |"
                      for row in group]
            parts.append("\n".join(lines))
    return "\n\n".join(parts)


def csv_columns(rows: list[dict]) -> dict[str, list]:
    """The grid as columns for :func:`imekf.io.tables.write_table` (numbers stay numbers)."""
    keys = [k for k, _, _ in COLUMNS] + ["diverged", "divergence_message"]
    columns = {k: [row[k] if not isinstance(row[k], bool) else int(row[k]) for row in rows]
               for k in keys}
    columns["sensored"] = [int(sensored(row["estimator"])) for row in rows]
    return columns


def plot_scenario(scenario: Scenario, results: dict[str, DriveResult], path: str | Path) -> Path:
    """One panel per estimator: its estimated speed against the true speed of its run."""
    from imekf.reports.plotting import plt, save_figure

    n = len(results)
    fig, axes = plt.subplots(n, 1, figsize=(9, 1.9 * n + 1.0), sharex=True, squeeze=False)
    for ax, (name, result) in zip(axes[:, 0], results.items(), strict=True):
        t = result.time
        ax.plot(t, result.speed_reference_rpm, color="grey", ls=":", lw=0.8, label="reference")
        ax.plot(t, result.speed_rpm, color="k", lw=1.2, label="true")
        ax.plot(t, result.estimated_speed_rpm, color="tab:blue", lw=0.8, label="estimated")
        label = name + ("  (DIVERGED)" if result.diverged else "")
        ax.set_ylabel("rpm")
        ax.set_title(label, fontsize=9, loc="left")
        ax.grid(True, alpha=0.3)
        ax.set_xlim(0, scenario.duration)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(f"{scenario.name}: {scenario.description}", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)
