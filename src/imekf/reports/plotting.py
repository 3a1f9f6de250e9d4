"""Matplotlib set-up shared by the reports: a non-interactive backend, long traces drawn
from their min/max envelope, and atomic saving."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.backend_bases import FigureCanvasBase  # noqa: E402
from matplotlib.layout_engine import PlaceHolderLayoutEngine  # noqa: E402

from imekf.io.atomic import atomic_write  # noqa: E402
from imekf.reports.min_max import envelope_indices  # noqa: E402

FIGURE_SUFFIXES = tuple(sorted("." + k for k in FigureCanvasBase.get_supported_filetypes()))
"""File suffixes matplotlib can save a figure as (``.png``, ``.pdf``, ``.svg``, ...)."""
DPI = 120
"""Pixels per inch of the saved figures (:func:`save_figure`)."""


def drawn_points(ax, t, y) -> tuple[np.ndarray, np.ndarray]:
    """The points of a trace that :func:`plot_trace` draws on ``ax``.

    A trace of eight samples or more per pixel column of the figure's width (at
    :data:`DPI`) is drawn from its min/max envelope
    (:func:`~imekf.reports.min_max.envelope_indices`) over buckets of at most half
    a column, each extreme at its own time, and its first and last samples: column by
    column the line spans what every sample would (a one-sample spike stays), in four
    points a column. Shorter traces, and a trace holding a NaN or an infinity (its gaps
    kept), are drawn as they are."""
    t = np.asarray(t)
    y = np.asarray(y)
    buckets = 2 * int(ax.figure.get_figwidth() * DPI)
    bucket = len(y) // buckets
    if bucket < 4 or len(t) != len(y) or not np.isfinite(y).all():
        return t, y
    index = np.unique(np.concatenate(([0], envelope_indices(y, bucket), [len(y) - 1])))
    return t[index], y[index]


def plot_trace(ax, t, y, *args, **kwargs):
    """``ax.plot(t, y, *args, **kwargs)`` of the points :func:`drawn_points` keeps."""
    return ax.plot(*drawn_points(ax, t, y), *args, **kwargs)


_CORNERS = ("upper right", "upper left", "lower left", "lower right")


def legend_in_quiet_corner(ax, headroom: float = 0.0, **kwargs):
    """``ax.legend(**kwargs)`` in the corner of ``ax`` where it covers the fewest points
    of the lines drawn, the first of upper right, upper left, lower left, lower right
    on a tie; ``headroom`` (a fraction of the y span) is added above the lines first,
    room for a legend over traces that fill the axes (waves).

    The legend's size is measured at the upper right and mirrored to the other corners,
    the points counted in axes coordinates (numpy, a few milliseconds an axes).
    Matplotlib's ``loc="best"`` also weighs line segments and the edges' midpoints, at
    about 20 ms an axes of four long traces, the time of drawing it."""
    if headroom:
        low, high = ax.get_ylim()
        ax.set_ylim(low, high + headroom * (high - low))
    legend = ax.legend(loc=_CORNERS[0], **kwargs)
    lines = [line.get_xydata() for line in ax.get_lines() if len(line.get_xydata())]
    if not lines:
        return legend
    to_axes = ax.transAxes.inverted()
    box = legend.get_window_extent(ax.figure.canvas.get_renderer()).transformed(to_axes)
    ax.get_xlim(), ax.get_ylim()  # the view limits, autoscaled to the lines
    x, y = (ax.transScale + ax.transLimits).transform(np.concatenate(lines)).T
    spans = {"right": (box.x0, box.x1), "left": (1.0 - box.x1, 1.0 - box.x0),
             "upper": (box.y0, box.y1), "lower": (1.0 - box.y1, 1.0 - box.y0)}
    covered = []
    for corner in _CORNERS:
        (y0, y1), (x0, x1) = (spans[side] for side in corner.split())
        covered.append(np.count_nonzero((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)))
    legend.set_loc(_CORNERS[int(np.argmin(covered))])
    return legend


def save_figure(fig, path: str | Path, dpi: int = DPI, laid_out: bool = False) -> Path:
    """Save a figure atomically (the format follows the suffix) and close it: whole when
    it is ``laid_out`` (its margins set), else trimmed to what is drawn
    (``bbox_inches="tight"``, which draws it twice: about 0.3 s more for a figure of ten
    panels)."""
    path = Path(path)
    if laid_out and isinstance(fig.get_layout_engine(), PlaceHolderLayoutEngine):
        fig.set_layout_engine(None)  # laid out once: nothing to lay out before the draw
    with atomic_write(path) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches=None if laid_out else "tight")
    plt.close(fig)
    return path


__all__ = ["DPI", "FIGURE_SUFFIXES", "drawn_points", "legend_in_quiet_corner", "plot_trace", "plt",
           "save_figure"]
