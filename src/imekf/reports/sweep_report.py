"""Figures and summary of a study's table (one row per run; see :mod:`imekf.sweep`).

Heat maps show each metric over the study's two main axes, the median over
everything else (other axes, Monte Carlo draws) of the runs that did not
diverge, one panel per value of a third axis with few values; the stability
map shows the share of runs that failed or diverged in each cell. With fewer
than two main axes the figures are histograms (one axis: the metric against
it, every run a dot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa

from imekf.reports.plotting import plt, save_figure

FAILED = ("failed", "diverged", "error")
"""Statuses counted as failures in the stability map."""


MAX_FACETS = 6
"""A third grid axis with at most this many values gets one panel per value."""


def _key(v):
    return (0, v, "") if isinstance(v, (int, float)) else (1, 0, str(v))


def _label(name: str, units: dict) -> str:
    unit = units.get(name, "")
    return f"{name} ({unit})" if unit else name


def _tick(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _grids(table: pa.Table, axes: tuple[str, str], facet: str | None, reduce,
           grid: dict | None = None):
    """Per panel (facet value), a (len(ys), len(xs)) array of ``reduce(rows of the cell)``.

    The cells are the values of each axis in the table, or, for an axis of ``grid``
    (axis -> the study's values), all the study's values."""
    x = table.column(axes[0]).to_pylist()
    y = table.column(axes[1]).to_pylist()
    f = table.column(facet).to_pylist() if facet else [None] * len(x)
    grid = grid or {}
    xs = sorted(set(grid.get(axes[0], x)), key=_key)
    ys = sorted(set(grid.get(axes[1], y)), key=_key)
    fs = sorted(set(grid.get(facet, f)), key=_key) if facet else [None]
    cells: dict = {}
    for k, key in enumerate(zip(f, x, y, strict=True)):
        cells.setdefault(key, []).append(k)
    panels = []
    for fv in fs:
        grid = np.full((len(ys), len(xs)), np.nan)
        for i, yv in enumerate(ys):
            for j, xv in enumerate(xs):
                rows = cells.get((fv, xv, yv))
                if rows:
                    grid[i, j] = reduce(rows)
        panels.append((fv, grid))
    return xs, ys, panels


SAVE_DPI = 120
"""Resolution the figures are saved at, dots per inch."""
CELL_DIGIT_PX = 10
"""Least height of a digit in a heat map's cells at the saved size, px."""
CELL_FONT_PT = math.ceil(2 * CELL_DIGIT_PX / 0.72 * 72 / SAVE_DPI) / 2
"""The cells' font size, pt: digits of DejaVu Sans stand 0.72 of the font size high,
so this gives at least :data:`CELL_DIGIT_PX` at :data:`SAVE_DPI`."""


def _save(fig, path: str | Path) -> Path:
    """Save at :data:`SAVE_DPI`, atomically, and close."""
    return save_figure(fig, path, dpi=SAVE_DPI)


def _plural(count: int, one: str, many: str) -> str:
    return f"{count} {one if count == 1 else many}"


NOTE_ID = "empty-cells"
"""The ``gid`` of the line under a map that says what its empty cells are."""
UNFINISHED_GREY = "0.78"
"""Fill of a heat map's cell whose runs all stopped without a value (matplotlib grey)."""


def empty_cells_note(not_run: int, none_finished: int = 0) -> str:
    """What the white and grey cells of a map are, in words, or "" when there are none.

    Parameters
    ----------
    not_run : int
        Cells with no run in the table (white: a study cut by ``--limit``, or one still
        running).
    none_finished : int
        Cells with runs, none of which finished with a value (grey: each diverged,
        stopped with an error, or gave no value of the metric).
    """
    parts = []
    if not_run:
        parts.append("white: " + _plural(not_run, "cell", "cells") + " not run")
    if none_finished:
        parts.append("grey: " + _plural(none_finished, "cell", "cells")
                     + " where no run finished (diverged, error or no value)")
    return "; ".join(parts)


def _cells_hold_numbers(fig, ax, columns: int, rows: int) -> bool:
    """Whether a cell at the saved size fits a number of the cells' font ("-0.12",
    5 characters about 0.6 of the font size wide, and a line of 1.4 of it)."""
    ax.apply_aspect()  # the axes' place, as a draw sets it
    box = ax.get_window_extent()
    scale = SAVE_DPI / fig.dpi
    font_px = CELL_FONT_PT * SAVE_DPI / 72
    return (box.width * scale / columns >= 5 * 0.6 * font_px
            and box.height * scale / rows >= 1.4 * font_px)


def _draw(panels, xs, ys, axes, facet, units, cmap, vmin, vmax, bar_label, title,
          annotate: bool, note: str = "", unfinished=None):
    """The panels' maps; ``unfinished``: per panel, a boolean grid of the cells drawn grey."""
    from matplotlib.colors import ListedColormap

    n = len(panels)
    fig, axs = plt.subplots(1, n, figsize=(5.2 * n + 1.0, 4.6), squeeze=False)
    image = None
    for k, (ax, (fv, grid)) in enumerate(zip(axs[0], panels, strict=True)):
        image = ax.imshow(grid, origin="lower", aspect="auto", cmap=cmap, vmin=vmin, vmax=vmax)
        if unfinished is not None and unfinished[k].any():
            ax.imshow(np.where(unfinished[k], 1.0, np.nan), origin="lower", aspect="auto",
                      cmap=ListedColormap([UNFINISHED_GREY]), vmin=0.0, vmax=1.0)
        step_x = max(1, len(xs) // 13)
        step_y = max(1, len(ys) // 13)
        ax.set_xticks(range(0, len(xs), step_x))
        ax.set_xticklabels([_tick(v) for v in xs[::step_x]], rotation=45)
        ax.set_yticks(range(0, len(ys), step_y))
        ax.set_yticklabels([_tick(v) for v in ys[::step_y]])
        ax.set_xlabel(_label(axes[0], units))
        ax.set_ylabel(_label(axes[1], units))
        if facet:
            unit = units.get(facet, "")
            ax.set_title(f"{facet} = {_tick(fv)} {unit}".strip())
        if annotate and _cells_hold_numbers(fig, ax, len(xs), len(ys)):
            for i in range(len(ys)):
                for j in range(len(xs)):
                    if math.isfinite(grid[i, j]):
                        ax.text(j, i, f"{grid[i, j]:.2g}", ha="center", va="center",
                                fontsize=CELL_FONT_PT, color="white")
    fig.colorbar(image, ax=list(axs[0])).set_label(bar_label)
    fig.suptitle(title)
    if note:  # below the axes' labels; the tight bounding box of the saved file takes it in
        fig.text(0.02, -0.02, note, ha="left", va="top", fontsize=CELL_FONT_PT,
                 gid=NOTE_ID)
    return fig


def facet_axis(study_axes, main_axes, table: pa.Table) -> str | None:
    """The axis that splits a study's maps into panels: the first of ``study_axes`` that
    is not a main axis, if it has at most :data:`MAX_FACETS` values in ``table``."""
    for name in study_axes:
        if name not in main_axes and name in table.column_names:
            if len(set(table.column(name).to_pylist())) <= MAX_FACETS:
                return name
            return None
    return None


@dataclass(frozen=True)
class CellMaps:
    """One value per cell of a study's two main axes, per panel (a value of the facet).

    Attributes
    ----------
    xs, ys : list
        The values of the first and the second axis, sorted (columns and rows).
    facets : list
        The facet's values, one per panel (``[None]`` without a facet).
    values : list of ndarray
        Per panel, (len(ys), len(xs)) values of the cells (NaN: none).
    runs : list of ndarray
        Per panel, the runs in each cell (NaN: no run in the table).
    """

    xs: list
    ys: list
    facets: list
    values: list
    runs: list

    @property
    def unfinished(self) -> list[np.ndarray]:
        """Per panel, the cells with runs but no value (none of their runs finished)."""
        return [np.isfinite(count) & np.isnan(grid)
                for count, grid in zip(self.runs, self.values, strict=True)]

    @property
    def not_run(self) -> int:
        """Cells of all panels with no run in the table."""
        return sum(int(np.isnan(count).sum()) for count in self.runs)

    @property
    def none_finished(self) -> int:
        """Cells of all panels whose runs all stopped without a value."""
        return sum(int(u.sum()) for u in self.unfinished)

    def colour_range(self) -> tuple[float, float]:
        """The colour scale of a metric's map: the 2nd to 98th percentile of the cells'
        values, so that one runaway cell does not flatten the rest (a span of 1 around
        a single value; 0 to 1 without values)."""
        finite = [g[np.isfinite(g)] for g in self.values]
        finite = np.concatenate(finite) if finite else np.array([])
        vmin, vmax = ((float(np.percentile(finite, 2)), float(np.percentile(finite, 98)))
                      if finite.size else (0.0, 1.0))
        if not vmax > vmin:
            vmin, vmax = vmin - 0.5, vmax + 0.5
        return vmin, vmax


def _maps(table: pa.Table, axes, facet, reduce, grid) -> CellMaps:
    xs, ys, panels = _grids(table, axes, facet, reduce, grid)
    _, _, runs = _grids(table, axes, facet, len, grid)
    return CellMaps(xs, ys, [fv for fv, _ in panels], [g for _, g in panels],
                    [count for _, count in runs])


def median_maps(table: pa.Table, metric: str, axes: tuple[str, str],
                facet: str | None = None, grid: dict | None = None) -> CellMaps:
    """The median of ``metric`` per cell over the runs that did not diverge or stop with
    an error and have a value (NaN counts as none).

    The cells are the values of each axis in the table, or, for an axis of ``grid``
    (axis -> the study's values: a study cut short has cells not run), all of them."""
    values = table.column(metric).to_pylist()
    status = table.column("status").to_pylist()

    def median(rows):
        cell = [values[k] for k in rows if values[k] is not None and not math.isnan(values[k])
                and status[k] not in ("diverged", "error")]
        return float(np.median(cell)) if cell else math.nan

    return _maps(table, axes, facet, median, grid)


def failure_maps(table: pa.Table, axes: tuple[str, str], facet: str | None = None,
                 grid: dict | None = None) -> CellMaps:
    """The share of runs per cell that failed, diverged or stopped with an error
    (:data:`FAILED`); cells as :func:`median_maps`."""
    status = table.column("status").to_pylist()
    return _maps(table, axes, facet,
                 lambda rows: sum(status[k] in FAILED for k in rows) / len(rows), grid)


def heat_map(table: pa.Table, metric: str, axes: tuple[str, str], path: str | Path,
             units: dict | None = None, title: str = "", facet: str | None = None,
             save=_save) -> Path:
    """Median of ``metric`` per cell of the two axes (over the runs that ran through),
    one panel per value of ``facet`` (PNG). A white cell: not run; a grey one: none of
    its runs finished with a value (diverged, error); a line under the map says how
    many of each (:func:`empty_cells_note`). The cells show their numbers where these fit at the
    saved size with digits :data:`CELL_DIGIT_PX` high."""
    maps = median_maps(table, metric, axes, facet)
    vmin, vmax = maps.colour_range()
    note = empty_cells_note(maps.not_run, maps.none_finished)
    panels = list(zip(maps.facets, maps.values, strict=True))
    fig = _draw(panels, maps.xs, maps.ys, axes, facet, units or {}, "viridis", vmin, vmax,
                metric, title or f"{metric} (median per cell)", annotate=True, note=note,
                unfinished=maps.unfinished)
    return save(fig, path)


def stability_map(table: pa.Table, axes: tuple[str, str], path: str | Path,
                  units: dict | None = None, title: str = "", facet: str | None = None,
                  save=_save) -> Path:
    """Share of failed or diverged runs per cell of the two axes, per ``facet`` (PNG); a
    white cell: not run (a line under the map says how many)."""
    maps = failure_maps(table, axes, facet)
    note = empty_cells_note(maps.not_run)
    panels = list(zip(maps.facets, maps.values, strict=True))
    fig = _draw(panels, maps.xs, maps.ys, axes, facet, units or {}, "RdYlGn_r", 0.0, 1.0,
                "share of runs failed or diverged",
                title or "stability map: where the drive fails", annotate=False, note=note)
    return save(fig, path)


def histogram(table: pa.Table, metric: str, path: str | Path, axis: str | None = None,
              units: dict | None = None, title: str = "", save=_save) -> Path:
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
    return save(fig, path)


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


def _saver(files):
    """``save(fig, path)``: atomically on its own, or as part of ``files`` (a FileSet)."""
    if files is None:
        return _save

    def save(fig, path: Path) -> Path:
        try:
            with files.writing(path) as tmp:
                fig.savefig(tmp, dpi=SAVE_DPI, bbox_inches="tight")
        finally:
            plt.close(fig)
        return Path(path)

    return save


def write_figures(table: pa.Table, metrics, main_axes, folder: str | Path,
                  units: dict | None = None, study: str = "",
                  axis_order=None, files=None) -> list[Path]:
    """Every figure of a study: a heat map per metric and the stability map (or histograms).

    ``axis_order`` (the study's axes): the first one besides the main axes, if it has at
    most :data:`MAX_FACETS` values, splits the maps into one panel per value. ``files``
    (an :class:`imekf.io.atomic.FileSet`): the figures are written as part of it (all
    of them or none, with the set's other files); else each atomically.
    """
    folder = Path(folder)
    if table.num_rows == 0:
        return []
    if files is None:
        folder.mkdir(parents=True, exist_ok=True)
    else:
        files.folder(folder)
    written = []
    save = _saver(files)
    prefix = f"{study}: " if study else ""
    if len(main_axes) >= 2:
        axes = (main_axes[0], main_axes[1])
        facet = facet_axis(axis_order or (), axes, table)
        for m in metrics:
            written.append(heat_map(table, m, axes, folder / f"{m}.png", units,
                                    f"{prefix}{m} (median per cell)", facet, save=save))
        written.append(stability_map(table, axes, folder / "stability.png", units,
                                     f"{prefix}stability map (share of runs failed or diverged)",
                                     facet, save=save))
    else:
        axis = main_axes[0] if main_axes else None
        for m in metrics:
            written.append(histogram(table, m, folder / f"{m}.png", axis, units, save=save))
        counts = status_counts(table)
        fig, ax = plt.subplots(figsize=(5.0, 3.2))
        names = list(counts)
        ax.bar(names, [counts[n] for n in names],
               color=["tab:green" if n == "ok" else "tab:red" for n in names])
        ax.set_ylabel("runs")
        ax.set_title(f"{prefix}runs per status")
        written.append(save(fig, folder / "stability.png"))
    return written
