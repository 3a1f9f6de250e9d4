"""The HTML shell of the pages: plotly's JavaScript embedded once, tables, settings.

Everything a page shows is built here in Python; the only JavaScript on a page is
plotly's own bundle (from the installed ``plotly`` package, so a page works
offline, from a file) and the calls plotly writes to draw its figures.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Iterable, Mapping
from pathlib import Path

PLOT_CONFIG = {"displaylogo": False, "scrollZoom": True, "responsive": True}
"""plotly options of every figure: wheel zoom on, no plotly logo."""

VERDICT_COLOURS = {"ok": "#c8e6c9", "met": "#c8e6c9", "biased": "#fff3b0",
                   "failed": "#ffcdd2", "NOT MET": "#ffcdd2", "diverged": "#e1bee7"}
"""Background colour of a verdict (green ok, yellow biased, red failed, violet diverged)."""

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em 2em; color: #222; }
h1 { font-size: 1.4em; margin-bottom: 0.2em; }
h2 { font-size: 1.15em; margin-top: 1.6em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; }
th { background: #f3f3f3; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
.note { color: #555; font-size: 0.9em; max-width: 70em; }
.banner { background: #ffcdd2; padding: 0.5em 1em; border: 1px solid #e57373; }
code { background: #f5f5f5; padding: 0 0.2em; }
"""


def escape(value) -> str:
    """HTML-escaped text of a value."""
    return html.escape(str(value), quote=True)


def plotly_js() -> str:
    """plotly.js as shipped with the installed plotly package (embedded once per page)."""
    from plotly.offline import get_plotlyjs

    return get_plotlyjs()


def figure_div(figure, div_id: str) -> str:
    """A plotly figure as a ``<div>`` and its drawing call (no JavaScript bundle)."""
    import plotly.io as pio

    return pio.to_html(figure, include_plotlyjs=False, full_html=False, div_id=div_id,
                       config=PLOT_CONFIG, default_width="100%")


def page(title: str, body: Iterable[str]) -> str:
    """A complete self-contained page."""
    return "\n".join([
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{escape(title)}</title>",
        f"<style>{_STYLE}</style>",
        '<script type="text/javascript">' + plotly_js() + "</script>",
        "</head><body>",
        *body,
        "</body></html>",
    ])


def format_value(value) -> str:
    """Numbers with 4 significant digits (integers as they are), the rest as text."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return "n/a"
        return f"{value:.6g}" if abs(value) >= 1e-3 or value == 0 else f"{value:.4g}"
    return str(value)


def table(headings: list[str], rows: Iterable[list], colours: Iterable[str | None] = (),
          table_id: str = "") -> str:
    """An HTML table; ``colours`` gives a background per row's last cell; no
    ``headings``: no heading row."""
    colours = list(colours)
    out = [f'<table id="{escape(table_id)}">' if table_id else "<table>"]
    if headings:
        out.append("<thead><tr>" + "".join(f"<th>{escape(h)}</th>" for h in headings)
                   + "</tr></thead>")
    out.append("<tbody>")
    for i, row in enumerate(rows):
        cells = []
        for j, value in enumerate(row):
            numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
            style = ""
            if j == len(row) - 1 and i < len(colours) and colours[i]:
                style = f' style="background:{colours[i]}"'
            klass = ' class="num"' if numeric else ""
            cells.append(f"<td{klass}{style}>{escape(format_value(value))}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def flatten(settings: Mapping, prefix: str = "") -> list[tuple[str, object]]:
    """Nested settings as ``(dotted.key, value)`` pairs (lists kept whole)."""
    pairs: list[tuple[str, object]] = []
    for key, value in settings.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            pairs.extend(flatten(value, name + "."))
        else:
            pairs.append((name, value))
    return pairs


def settings_table(settings: Mapping) -> str:
    """The settings that made a run, one row per key."""
    rows = []
    for key, value in flatten(settings):
        text = json.dumps(value, default=str) if isinstance(value, (list, tuple, dict)) \
            else value
        rows.append([key, text])
    return table(["setting", "value"], rows, table_id="settings")


def file_links(folder: Path, names: Iterable[str]) -> str:
    """Relative links to the files of the run folder that exist."""
    items = [f'<li><a href="{escape(name)}">{escape(name)}</a></li>'
             for name in names if (folder / name).exists()]
    return "<ul>" + "".join(items) + "</ul>" if items else ""
