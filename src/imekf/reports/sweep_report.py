"""Figures and summary of a study's table (one row per run; see :mod:`imekf.sweep`).

Heat maps show each metric over the study's two main axes, the median over
everything else (other axes, Monte Carlo draws) of the runs that did not
diverge; the stability map shows the share of runs that failed or diverged in
each cell. With fewer than two main axes the figures are histograms (one axis:
the metric against it, every run a dot).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyarrow as pa

from imekf.reports.plotting import plt, save_figure

FAILED = ("failed", "diverged", "error")
"""Statuses counted as failures in the stability map."""


def _column(table: pa.Table, name: str) -> np.ndarray:
    values = table.column(name).to_pylist()
    return np.array([math.nan if v is None else v for v in values], dtype=object)


def _cells(table: pa.Table, axes: tuple[str, str]):
    x = table.column(axes[0]).to_pylist()
    y = table.column(axes[1]).to_pylist()
    xs = sorted(set(x), key=_key)
    ys = sorted(set(y), key=_key)
    return x, y, xs, ys


def _key(v):
    return (0, v, "") if isinstance(v, (int, float)) else (1, 0, str(v))


def _label(name: str, units: dict) -> str:
    unit = units.get(name, "")
    return f"{name} ({unit})" if unit else name


def heat_map(table: pa.Table, metric: str, axes: tuple[str, str], path: str | Path,
             units: dict | None = None, title: str = "") -> Path:
    """Median of ``metric`` per cell of the two axes, as a colour map (PNG)."""
    units = units or {}
    x, y, xs, ys = _cells(table, axes)
    values = table.column(metric).to_pylist()
    status = table.column("status").to_pylist()
    grid = np.full((len(ys), len(xs)), np.nan)
    for i, yv in enumerate(ys):
        for j, xv in enumerate(xs):
            cell = [v for a, b, v, s in zip(x, y, values, status, strict=True)
                    if a == xv and b == yv and v is not None and not math.isnan(v)
                    and s not in ("diverged", "error")]
            if cell:
                grid[i, j] = float(np.median(cell))
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
    _ticks(ax, xs, ys)
    ax.set_xlabel(_label(axes[0], units))
    ax.set_ylabel(_label(axes[1], units))
    bar = fig.colorbar(image, ax=ax)
    bar.set_label(metric)
    for i in range(len(ys)):
        for j in range(len(xs)):
            if len(xs) * len(ys) <= 200 and math.isfinite(grid[i, j]):
                ax.text(j, i, f"{grid[i, j]:.3g}", ha="center", va="center", fontsize=6,
                        color="white")
    ax.set_title(title or f"{metric} (median per cell; blank: diverged)")
    return save_figure(fig, path)


def _ticks(ax, xs, ys) -> None:
    step_x = max(1, len(xs) // 13)
    step_y = max(1, len(ys) // 13)
    ax.set_xticks(range(0, len(xs), step_x))
    ax.set_xticklabels([f"{v:g}" if isinstance(v, float) else str(v) for v in xs[::step_x]],
                       rotation=45)
    ax.set_yticks(range(0, len(ys), step_y))
    ax.set_yticklabels([f"{v:g}" if isinstance(v, float) else str(v) for v in ys[::step_y]])


def stability_map(table: pa.Table, axes: tuple[str, str], path: str | Path,
                  units: dict | None = None, title: str = "") -> Path:
    """Share of failed or diverged runs per cell of the two axes (PNG)."""
    units = units or {}
    x, y, xs, ys = _cells(table, axes)
    status = table.column("status").to_pylist()
    share = np.full((len(ys), len(xs)), np.nan)
    for i, yv in enumerate(ys):
        for j, xv in enumerate(xs):
            cell = [s for a, b, s in zip(x, y, status, strict=True) if a == xv and b == yv]
            if cell:
                share[i, j] = sum(s in FAILED for s in cell) / len(cell)
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    image = ax.imshow(share, origin="lower", aspect="auto", cmap="RdYlGn_r", vmin=0.0,
                      vmax=1.0)
    _ticks(ax, xs, ys)
    ax.set_xlabel(_label(axes[0], units))
    ax.set_ylabel(_label(axes[1], units))
    fig.colorbar(image, ax=ax).set_label("share of runs failed or diverged")
    ax.set_title(title or "stability map: where the drive fails")
    return save_figure(fig, path)


def histogram(table: pa.Table, metric: str, path: str | Path, axis: str | None = None,
              units: dict | None = None, title: str = "") -> Path:
    """Histogram of ``metric`` over the runs (or the metric against one axis)."""
    units = units or {}
    values = np.array([math.nan if v is None else v for v in table.column(metric).to_pylist()],
                      dtype=float)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ok = np.isfinite(values)
    if axis is None:
        if ok.any():
            ax.hist(values[ok], bins=min(40, max(5, int(ok.sum() ** 0.5))))
        ax.set_xlabel(metric)
        ax.set_ylabel("runs")
        median = float(np.median(values[ok])) if ok.any() else math.nan
        ax.set_title(title or f"{metric}: {ok.sum()} runs, median {median:.4g}")
    else:
        xs = table.column(axis).to_pylist()
        ax.plot([x for x, good in zip(xs, ok, strict=True) if good], values[ok], ".", alpha=0.6)
        ax.set_xlabel(_label(axis, units))
        ax.set_ylabel(metric)
        ax.set_title(title or metric)
    ax.grid(True, alpha=0.3)
    return save_figure(fig, path)


def status_counts(table: pa.Table) -> dict[str, int]:
    """Runs per status."""
    counts: dict[str, int] = {}
    for s in table.column("status").to_pylist():
        counts[s] = counts.get(s, 0) + 1
    return counts


def metric_summary(table: pa.Table, metrics) -> dict[str, dict[str, float]]:
    """Median, 5th and 95th percentile and count of each metric over runs that ran through."""
    out = {}
    for m in metrics:
        v = np.array([math.nan if x is None else x for x in table.column(m).to_pylist()],
                     dtype=float)
        v = v[np.isfinite(v)]
        if len(v):
            out[m] = {"runs": int(len(v)), "median": float(np.median(v)),
                      "p05": float(np.percentile(v, 5)), "p95": float(np.percentile(v, 95))}
        else:
            out[m] = {"runs": 0}
    return out


def write_figures(table: pa.Table, metrics, main_axes, folder: str | Path,
                  units: dict | None = None, study: str = "") -> list[Path]:
    """Every figure of a study: a heat map per metric and the stability map (or histograms)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    if table.num_rows == 0:
        return files
    prefix = f"{study}: " if study else ""
    if len(main_axes) >= 2:
        axes = (main_axes[0], main_axes[1])
        for m in metrics:
            files.append(heat_map(table, m, axes, folder / f"{m}.png", units,
                                  f"{prefix}{m}\n(median per cell; blank: none ran through)"))
        files.append(stability_map(table, axes, folder / "stability.png", units,
                                   f"{prefix}stability map (share failed or diverged)"))
    else:
        axis = main_axes[0] if main_axes else None
        for m in metrics:
            files.append(histogram(table, m, folder / f"{m}.png", axis, units))
        counts = status_counts(table)
        fig, ax = plt.subplots(figsize=(5.0, 3.2))
        names = list(counts)
        ax.bar(names, [counts[n] for n in names],
               color=["tab:green" if n == "ok" else "tab:red" for n in names])
        ax.set_ylabel("runs")
        ax.set_title(f"{prefix}runs per status")
        files.append(save_figure(fig, folder / "stability.png"))
    return files
