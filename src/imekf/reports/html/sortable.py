"""A table of many rows as a plotly table, sorted from a menu above it.

The page holds no JavaScript of its own: each entry of the menu carries the table's
cells in its order (a plotly ``restyle``), by any column, low or high values first (no
value last either way). A table of more rows than a page can carry in every order shows,
in each order, the first ``shown`` rows of all of them: the menu sorts every row, the
page shows the head of the order.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from imekf.reports.html import document as doc


@dataclass(frozen=True)
class Column:
    """One column of a sortable table.

    Attributes
    ----------
    key : str
        The rows' key.
    heading : str
        Its heading (with the unit).
    text : callable
        The cell's text of a value (default :func:`imekf.reports.html.document.format_value`).
    coloured : bool
        Whether the cell takes its row's colour.
    width : float
        Its width relative to the others'.
    """

    key: str
    heading: str
    text: Callable[[object], str] = doc.format_value
    coloured: bool = False
    width: float = 1.0


def sort_key(value) -> tuple:
    """Order of a cell: numbers, then text, then no value (None, NaN)."""
    if isinstance(value, bool):
        return (0, 0, float(value), "")
    if isinstance(value, (int, float)):
        return (0, 0, float(value), "") if math.isfinite(value) else (1, 0, 0.0, "")
    if value is None:
        return (1, 0, 0.0, "")
    return (0, 1, 0.0, str(value))


def sorted_rows(rows: Sequence[Mapping], key: str, descending: bool) -> list[Mapping]:
    """``rows`` by the values of ``key``, low or high first; rows without a value last."""
    with_value = [r for r in rows if sort_key(r.get(key))[0] == 0]
    without = [r for r in rows if sort_key(r.get(key))[0] == 1]
    return sorted(with_value, key=lambda r: sort_key(r.get(key)), reverse=descending) + without


def table_figure(rows: Sequence[Mapping], columns: Sequence[Column], shown: int,
                 colour: Callable[[Mapping], str | None] = lambda row: None):
    """The plotly table of ``rows`` (their first ``shown`` in each order) with its sort menu.

    Parameters
    ----------
    rows : sequence of mappings
        The rows, in the order first shown.
    columns : sequence of Column
        What is shown, in order.
    shown : int
        Rows shown in each order (at least 1).
    colour : callable
        A row's background colour for its ``coloured`` cells (None: white).
    """
    import plotly.graph_objects as go

    white = "#ffffff"

    def cells(order: Sequence[Mapping]):
        head = list(order)[:shown]
        values = [[c.text(r.get(c.key)) for r in head] for c in columns]
        tint = [colour(r) or white for r in head]
        fill = [tint if c.coloured else [white] * len(head) for c in columns]
        return values, fill

    values, fill = cells(rows)
    figure = go.Figure(go.Table(
        columnwidth=[c.width for c in columns],
        header=dict(values=[f"<b>{doc.escape(c.heading)}</b>" for c in columns],
                    fill_color="#eeeeee", align="left", font=dict(size=11)),
        cells=dict(values=values, fill_color=fill, align="left", font=dict(size=11),
                   height=22)))
    buttons = [dict(label="as listed", method="restyle",
                    args=[{"cells.values": [values], "cells.fill.color": [fill]}, [0]])]
    for column in columns:
        for descending in (False, True):
            v, f = cells(sorted_rows(rows, column.key, descending))
            buttons.append(dict(label=column.heading + (" (high first)" if descending else ""),
                                method="restyle",
                                args=[{"cells.values": [v], "cells.fill.color": [f]}, [0]]))
    return with_sort_menu(figure, buttons, min(len(rows), shown))


def with_sort_menu(figure, buttons: list[dict], rows: int):
    """``figure`` (a table) with its "sort by:" menu of ``buttons`` (each a restyle of the
    cells), tall enough for ``rows`` rows and the open menu's first dozen entries (it
    scrolls for the rest). Returns the figure."""
    figure.update_layout(
        updatemenus=[dict(buttons=buttons, direction="down", x=0.0, xanchor="left", y=1.0,
                          yanchor="bottom", showactive=True, active=0, pad=dict(b=4))],
        annotations=[dict(text="sort by:", x=0.0, xref="paper", y=1.0, yref="paper",
                          xanchor="right", yanchor="bottom", showarrow=False,
                          xshift=-6, yshift=8)],
        height=min(max(90 + 23 * (rows + 2), 500), 1400),
        margin=dict(l=70, r=10, t=50, b=10))
    return figure
