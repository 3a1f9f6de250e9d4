"""Sweep heat maps: the cells' numbers readable at the saved size, or none."""

import numpy as np
import pyarrow as pa
import pytest

from imekf.reports import sweep_report


def grid_table(nx: int, ny: int) -> pa.Table:
    x, y = np.meshgrid(np.arange(nx, dtype=float), np.arange(ny, dtype=float))
    value = (x + 10 * y).ravel()
    status = ["ok"] * value.size
    status[0] = "diverged"  # one cell with no run that finished
    return pa.table({"a": x.ravel(), "b": y.ravel(), "m": value, "status": status})


def drawn(nx, ny):
    figures = []
    sweep_report.heat_map(grid_table(nx, ny), "m", ("a", "b"), "unused.png",
                          save=lambda fig, path: figures.append(fig) or path)
    (fig,) = figures
    return fig, [t for ax in fig.axes[:1] for t in ax.texts]


@pytest.mark.parametrize("nx, ny", [(5, 3), (12, 8)])
def test_numbers_are_at_least_10_px_high_where_they_are_drawn(nx, ny):
    fig, texts = drawn(nx, ny)
    assert len(texts) == nx * ny - 1  # every cell but the one with no finished run
    digit_px = texts[0].get_fontsize() * sweep_report.SAVE_DPI / 72 * 0.72
    assert digit_px >= 10
    # each number fits its cell at the saved size
    fig.canvas.draw()
    scale = sweep_report.SAVE_DPI / fig.dpi
    cell = fig.axes[0].get_window_extent().width * scale / nx
    widest = max(t.get_window_extent().width * scale for t in texts)
    assert widest <= cell


def test_cells_too_small_for_a_readable_number_get_none():
    _, texts = drawn(40, 30)
    assert texts == []

