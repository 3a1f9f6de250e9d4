"""The figures' long traces are drawn from their min/max envelope: the same picture in
fewer points, every spike kept; short traces and traces with gaps as they are. A legend
goes where it covers the fewest points."""

import numpy as np
import pytest

from imekf.reports.plotting import DPI, drawn_points, legend_in_quiet_corner, plot_trace, plt


def _axes(width_in: float = 2.0):
    fig, ax = plt.subplots(figsize=(width_in, 1.0))
    return fig, ax


def test_a_long_trace_keeps_its_extremes_its_spikes_and_its_ends():
    fig, ax = _axes()
    columns = int(2.0 * DPI)
    n = 40 * columns
    t = np.arange(n) * 1e-4
    y = np.sin(2 * np.pi * 3.0 * t)
    y[1234], y[5555] = 5.0, -4.0  # one-sample spikes
    drawn_t, drawn_y = drawn_points(ax, t, y)
    plt.close(fig)
    assert 2 * columns <= drawn_y.size <= 4 * columns + 2  # four points a pixel column
    assert drawn_t[0] == t[0] and drawn_t[-1] == t[-1]
    assert np.all(np.diff(drawn_t) > 0)
    assert drawn_t[np.argmax(drawn_y)] == t[1234] and drawn_y.max() == 5.0
    assert drawn_t[np.argmin(drawn_y)] == t[5555] and drawn_y.min() == -4.0
    # each point is a sample at its own time
    np.testing.assert_array_equal(drawn_y, y[np.searchsorted(t, drawn_t)])
    # every half column (20 samples) has its extremes drawn
    bucket = n // (2 * columns)
    for start in range(0, n - bucket, 97 * bucket):
        inside = (drawn_t >= t[start]) & (drawn_t <= t[start + bucket - 1])
        assert drawn_y[inside].max() == y[start:start + bucket].max()
        assert drawn_y[inside].min() == y[start:start + bucket].min()


def test_short_traces_and_traces_with_gaps_are_drawn_as_they_are():
    fig, ax = _axes()
    n = 8 * int(2.0 * DPI) - 1  # under eight samples a column
    t = np.arange(n) * 1e-4
    y = np.cos(t)
    short_t, short_y = drawn_points(ax, t, y)
    assert short_t is t or np.array_equal(short_t, t)
    np.testing.assert_array_equal(short_y, y)
    long_t = np.arange(10 * n) * 1e-4
    gap = np.ones(10 * n)
    gap[100] = np.nan
    np.testing.assert_array_equal(drawn_points(ax, long_t, gap)[0], long_t)
    (line,) = plot_trace(ax, long_t, np.sin(long_t), label="s")
    assert line.get_label() == "s" and line.get_xdata().size < long_t.size
    plt.close(fig)


def _covered_after_drawing(ax, legend, corner):
    """Points of the lines inside the legend's box, drawn at ``corner`` (the box read
    from the drawn figure, not from the function under test)."""
    legend.set_loc(corner)
    fig = ax.figure
    fig.canvas.draw()
    box = legend.get_window_extent()
    xy = np.concatenate([ax.transData.transform(line.get_xydata()) for line in ax.get_lines()])
    x, y = xy.T
    inside = (x >= box.x0) & (x <= box.x1) & (y >= box.y0) & (y <= box.y1)
    return int(np.count_nonzero(inside))


@pytest.mark.parametrize("busy", ["upper right", "upper left", "lower left", "lower right"])
def test_the_legend_goes_to_the_corner_with_the_fewest_points(busy):
    """Traces that fill one corner and half of the axes: the legend is put in a corner
    it covers the fewest points in, as the drawn figure measures it."""
    vertical, horizontal = busy.split()
    t = np.linspace(0.0, 1.0, 4001)
    rising = t if vertical == "upper" else 1.0 - t
    if horizontal == "left":
        rising = rising[::-1]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(t, rising, label="a diagonal to the busy corner")
    tail = t > 0.5 if horizontal == "right" else t < 0.5
    ax.plot(t[tail], np.full(tail.sum(), 1.0 if vertical == "upper" else 0.0),
            label="a trace along the busy side")
    legend = legend_in_quiet_corner(ax, fontsize=8)
    chosen = legend._loc  # matplotlib's code of the corner: 1 to 4
    counts = {corner: _covered_after_drawing(ax, legend, corner)
              for corner in ("upper right", "upper left", "lower left", "lower right")}
    plt.close(fig)
    codes = {"upper right": 1, "upper left": 2, "lower left": 3, "lower right": 4}
    (chosen_name,) = [c for c, code in codes.items() if code == chosen]
    assert chosen_name != busy
    assert counts[chosen_name] == min(counts.values()), counts


def test_headroom_puts_a_legend_over_waves_above_them():
    """Waves that fill the axes: with headroom the y span grows by that fraction above
    them and the legend, one row, covers none of their points."""
    t = np.linspace(0.0, 0.1, 2001)
    fig, ax = plt.subplots(figsize=(8, 2.5))
    ax.plot(t, np.sin(2 * np.pi * 50 * t), label="psi_alpha")
    ax.plot(t, np.cos(2 * np.pi * 50 * t), label="psi_beta")
    low, high = ax.get_ylim()
    legend = legend_in_quiet_corner(ax, headroom=0.3, ncol=2)
    assert ax.get_ylim() == pytest.approx((low, high + 0.3 * (high - low)))
    corner = {1: "upper right", 2: "upper left", 3: "lower left", 4: "lower right"}[legend._loc]
    assert corner.startswith("upper")
    assert _covered_after_drawing(ax, legend, corner) == 0
    plt.close(fig)
