"""Estimators side by side: per-cell metrics, the table (Markdown, CSV), figures."""

from __future__ import annotations

import math
import textwrap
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


TITLE_WIDTH = 75
"""Characters per line of a scenario figure's title (it wraps; the legend is beside it)."""
SENSORED_NOTE = ("sensored: reads the measured speed (a reference, not comparable with "
                 "the sensorless estimators, and not ranked with them)")
"""How tables, figures and pages mark an estimator that needs the true speed."""


def row_sensored(row: dict) -> bool:
    """Whether a table row's estimator reads the measured speed: the row's ``sensored``
    (:func:`imekf.metrics.compare.cell_metrics`), else the registry's spec; False for a
    name the registry does not hold (a folder of another version)."""
    if isinstance(row.get("sensored"), bool):
        return row["sensored"]
    from imekf.errors import ImekfError

    try:
        return sensored(row["estimator"])
    except ImekfError:
        return False


def sensorless_and_sensored(rows: list[dict]) -> tuple[list[dict], list[dict]]:
    """The rows of the sensorless estimators, and apart those of the sensored ones
    (:func:`row_sensored`), each in the given order."""
    return ([r for r in rows if not row_sensored(r)], [r for r in rows if row_sensored(r)])


def markdown_table(rows: list[dict]) -> str:
    """The grid as Markdown: the sensorless estimators' table, then (under a heading of
    its own) that of the estimators that read the measured speed."""
    header = ["| " + " | ".join(h for _, h, _ in COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    parts = []
    sensorless, reads_speed = sensorless_and_sensored(rows)
    for title, group in (("Sensorless", sensorless),
                         (SENSORED_NOTE[0].upper() + SENSORED_NOTE[1:], reads_speed)):
        if group:
            lines = [f"{title}:", "", *header]
            lines += ["| " + " | ".join(_format(row[k], f) for k, _, f in COLUMNS) + " |"
                      for row in group]
            parts.append("\n".join(lines))
    return "\n\n".join(parts)


def csv_columns(rows: list[dict]) -> dict[str, list]:
    """The grid as columns for :func:`imekf.io.tables.write_table` (numbers stay numbers),
    with ``sensored`` (1: the estimator reads the measured speed)."""
    keys = [k for k, _, _ in COLUMNS] + ["diverged", "divergence_message"]
    columns = {k: [row[k] if not isinstance(row[k], bool) else int(row[k]) for row in rows]
               for k in keys}
    columns["sensored"] = [int(row_sensored(row)) for row in rows]
    return columns


def plot_scenario(scenario: Scenario, results: dict[str, DriveResult], path: str | Path) -> Path:
    """One panel per estimator: its estimated speed against the true speed of its run; the
    sensorless estimators first, then, marked, those that read the measured speed."""
    from imekf.reports.plotting import plot_trace, plt, save_figure

    order = ([e for e in results if not sensored(e)] + [e for e in results if sensored(e)])
    n = len(order)
    fig, axes = plt.subplots(n, 1, figsize=(9, 1.9 * n + 1.0), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], order, strict=True):
        result = results[name]
        t = result.time
        plot_trace(ax, t, result.speed_reference_rpm, color="grey", ls=":", lw=0.8,
                   label="reference")
        plot_trace(ax, t, result.speed_rpm, color="k", lw=1.2, label="true")
        plot_trace(ax, t, result.estimated_speed_rpm, color="tab:orange" if sensored(name)
                   else "tab:blue", lw=0.8, label="estimated")
        label = name + ("  (sensored: reads the measured speed, not ranked with the "
                        "sensorless)" if sensored(name) else "  (sensorless)") \
            + ("  DIVERGED" if result.diverged else "")
        ax.set_ylabel("rpm")
        ax.set_title(label, fontsize=9, loc="left")
        ax.grid(True, alpha=0.3)
        ax.set_xlim(0, scenario.duration)
    axes[-1, 0].set_xlabel("time (s)")
    # the legend in the figure's top margin, beside the title: no search for a free
    # corner among the traces' points (loc="best", 0.3 s a figure), none hidden
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="upper right", ncol=3,
               fontsize=8, frameon=False)
    title = textwrap.wrap(f"{scenario.name}: {scenario.description}", TITLE_WIDTH)
    fig.suptitle("\n".join(title), fontsize=10, x=0.01, ha="left")
    fig.tight_layout(rect=(0, 0, 1, 1 - (0.28 + 0.17 * len(title))
                           / fig.get_figheight()))
    return save_figure(fig, path, laid_out=True)
