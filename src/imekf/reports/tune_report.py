"""Figures and text of ``imekf tune``: the convergence plot and the validation table."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from imekf.reports.plotting import plt, save_figure

#: Columns of the validation table, in order, with their units.
VALIDATION_COLUMNS = (
    ("setting", ""), ("part", ""), ("scenario", ""), ("from_s", "s"), ("to_s", "s"),
    ("objective", "rpm or deg"),
    ("speed_rms_rpm", "rpm"), ("speed_max_rpm", "rpm"), ("speed_mean_rpm", "rpm"),
    ("mean_nis", "(2 if consistent)"), ("nis_above_95_share", "(0.05 if consistent)"),
    ("log_likelihood_per_sample", "nats"), ("flux_angle_rms_deg", "deg"), ("status", ""),
)


def plot_convergence(history: Sequence[dict], base_value: float, path: str | Path,
                     objective: str, title: str = "") -> Path:
    """Best objective per generation (and the best so far) against the default's.

    Parameters
    ----------
    history : sequence of dict
        Rows with ``generation``, ``best``, ``median``, ``best_so_far`` (objective units).
    base_value : float
        The default settings' objective on the same data.
    path : path
        PNG (or another figure format) to write.
    objective : str
        Axis label (name and unit).
    """
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    if history:
        g = np.array([row["generation"] for row in history])
        ax.plot(g, [row["median"] for row in history], color="0.6", lw=1,
                label="median of the generation")
        ax.plot(g, [row["best"] for row in history], "o", ms=3, color="tab:blue",
                label="best of the generation")
        ax.step(g, [row["best_so_far"] for row in history], where="post", color="tab:red",
                lw=2, label="best so far")
    ax.axhline(base_value, color="k", ls="--", lw=1, label=f"defaults ({base_value:.4g})")
    values = [v for row in history for v in (row["best"], row["median"])] + [base_value]
    finite = [v for v in values if np.isfinite(v) and v > 0]
    if finite and max(finite) / min(finite) > 20:
        ax.set_yscale("log")
    ax.set_xlabel("generation")
    ax.set_ylabel(objective)
    ax.set_title(title or "imekf tune: convergence")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def validation_text(rows: Sequence[dict]) -> str:
    """The validation table as aligned text for the terminal."""
    scenarios = any(row.get("scenario") for row in rows)
    head = ["setting", "part", *(["scenario"] if scenarios else []), "speed RMS",
            "speed max", "mean", "mean NIS", "NIS>5.99", "loglik/sample"]
    lines = ["  ".join(f"{h:>14}" for h in head)]
    for row in rows:
        if row.get("status", "ok") != "ok":
            where = "  ".join(f"{w:>14}" for w in [row["part"], *(
                [row.get("scenario", "")] if scenarios else [])])
            lines.append(f"{row['setting']:>14}  {where}  {row['status']}")
            continue
        where = [row["part"], *([row.get("scenario", "")] if scenarios else [])]
        cells = [row["setting"], *where, f"{row['speed_rms_rpm']:.3f} rpm",
                 f"{row['speed_max_rpm']:.2f} rpm", f"{row['speed_mean_rpm']:+.3f} rpm",
                 f"{row['mean_nis']:.3g}", f"{row['nis_above_95_share']:.3f}",
                 f"{row['log_likelihood_per_sample']:.4g}"]
        lines.append("  ".join(f"{c:>14}" for c in cells))
    return "\n".join(lines)
