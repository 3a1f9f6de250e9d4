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



def cut_table(nx: int, ny: int, not_run: int) -> pa.Table:
    """The grid with its last ``not_run`` cells left out (a study cut by --limit), one
    cell whose run diverged and one whose run failed (lost control: it has a value)."""
    full = grid_table(nx, ny)
    status = full.column("status").to_pylist()
    status[nx + 1] = "failed"
    full = full.set_column(full.column_names.index("status"), "status", pa.array(status))
    return full.slice(0, nx * ny - not_run)


def maps(table):
    figures = []
    keep = lambda fig, path: figures.append(fig) or path  # noqa: E731
    sweep_report.heat_map(table, "m", ("a", "b"), "unused.png", save=keep)
    sweep_report.stability_map(table, ("a", "b"), "unused.png", save=keep)
    return figures


def notes(fig):
    return [t for t in fig.texts if t.get_gid() == sweep_report.NOTE_ID]


def test_empty_cells_are_said_in_words_under_the_map():
    heat, stability = maps(cut_table(6, 4, not_run=3))
    (note,) = notes(heat)
    assert note.get_text() == ("white: 3 cells not run; grey: 1 cell where no run finished "
                               "(diverged, error or no value)")
    (note,) = notes(stability)  # a diverged run is a share of 1 there, not an empty cell
    assert note.get_text() == "white: 3 cells not run"
    # the words at least as large as the cells' digits at the saved size
    assert note.get_fontsize() * sweep_report.SAVE_DPI / 72 * 0.72 >= 10


def test_the_cell_with_no_finished_run_is_drawn_grey_and_only_it():
    heat, _ = maps(cut_table(6, 4, not_run=3))
    base, grey = heat.axes[0].images
    mask = np.isfinite(grey.get_array().filled(np.nan))
    assert mask.sum() == 1 and mask[0, 0]  # the diverged run's cell (a = 0, b = 0)
    values = base.get_array().filled(np.nan)
    assert np.isnan(values[0, 0]) and np.isnan(values[3, 3:]).all()  # grey and white cells
    assert np.isfinite(values[1, 1])  # the failed run's value is its cell's median


def test_a_full_grid_has_no_note():
    heat, stability = maps(grid_table(5, 3).slice(1))  # the diverged cell's row left out
    assert [t.get_text() for t in notes(heat)] == ["white: 1 cell not run"]
    full = grid_table(5, 3)
    status = ["ok"] * full.num_rows
    ok = full.set_column(full.column_names.index("status"), "status", pa.array(status))
    heat, stability = maps(ok)
    assert notes(heat) == [] and notes(stability) == []
    assert sweep_report.empty_cells_note(0, 0) == ""


@pytest.mark.parametrize("dpi", [sweep_report.SAVE_DPI, 150])
def test_the_maps_are_saved_at_the_dpi_the_labels_are_sized_for(tmp_path, monkeypatch, dpi):
    from PIL import Image

    monkeypatch.setattr(sweep_report, "SAVE_DPI", dpi)
    for name, draw in (("m", lambda p: sweep_report.heat_map(grid_table(5, 3), "m",
                                                             ("a", "b"), p)),
                       ("s", lambda p: sweep_report.stability_map(grid_table(5, 3),
                                                                  ("a", "b"), p))):
        path = draw(tmp_path / f"{name}.png")
        assert Image.open(path).info["dpi"] == pytest.approx((dpi, dpi), abs=0.1)
