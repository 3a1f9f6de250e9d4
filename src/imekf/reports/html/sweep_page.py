"""The page of ``imekf sweep``: the study, each metric's summary, interactive heat maps
of each metric over the study's main axes and a sortable table of its runs.

Built from the sweep folder's files alone (``study.json``, ``results.parquet`` and,
when there, ``summary.json`` and ``study.toml``), so ``imekf report DIR`` rebuilds it
and the page of a study cut short (``--limit``, Ctrl-C) shows the runs finished so far.
The numbers are those of :mod:`imekf.reports.sweep_report`, which draws the PNG maps:
the same medians per cell, the same white (not run) and grey (no run finished) cells.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from imekf.io.atomic import atomic_write_text
from imekf.reports.html import document as doc
from imekf.reports.html.sortable import Column, table_figure
from imekf.reports.sweep_report import (
    MAX_FACETS,
    UNFINISHED_GREY,
    CellMaps,
    empty_cells_note,
    facet_axis,
    failure_maps,
    median_maps,
    metric_summary,
    status_counts,
)

MAX_TABLE_ROWS = 250
"""Rows the table of runs shows in each order: a study of more runs shows, sorted by any
column, the first 250 of all its runs (the page carries the table once per order)."""
NUMBER_COLUMNS = 24
"""A map of at most this many columns in all its panels (and rows) writes each cell's
value in it (10 px digits fit a cell of a page some 1,300 px wide); a wider one says it on
hover only."""
MESSAGE_CHARACTERS = 120
"""A run's message is cut to this many characters in the table (results.parquet holds it
whole)."""
STATUS_COLOURS = {"ok": doc.VERDICT_COLOURS["ok"], "failed": doc.VERDICT_COLOURS["failed"],
                  "diverged": doc.VERDICT_COLOURS["diverged"], "error": "#e0e0e0"}
"""Background of a run's status in the table (green ok, red failed, violet diverged, grey
error)."""
GREY = "#{0:02x}{0:02x}{0:02x}".format(round(float(UNFINISHED_GREY) * 255))
"""The grey of a cell where no run finished, as in the PNG maps."""
FILES = ("results.parquet", "summary.json", "study.json", "study.toml")
"""The files of a sweep folder the page links to (and the figures)."""


@dataclass(frozen=True)
class SweepFolder:
    """What a sweep folder's page is built from, checked.

    Attributes
    ----------
    study : dict
        ``study.json``.
    table : pyarrow.Table
        ``results.parquet``, by run.
    summary : dict or None
        ``summary.json`` (None: not there, a study cut short before its first summary).
    study_text : str or None
        ``study.toml`` (the study file as given).
    """

    study: dict
    table: object
    summary: dict | None
    study_text: str | None


def input_files(folder: Path) -> list[Path]:
    """Every file a sweep folder's page is built from (for the output check)."""
    names = ("study.json", "results.parquet", "summary.json", "study.toml")
    return [folder / name for name in names if os.path.lexists(folder / name)]


def read_sweep_folder(folder: Path) -> SweepFolder:
    """The files of a sweep folder, every value checked
    (:mod:`imekf.reports.html.result_files`); ``results.parquet`` is required."""
    from imekf.errors import InputDataError
    from imekf.reports.html.folder_files import read_json, read_parquet, read_text
    from imekf.reports.html.result_files import (
        check_results,
        check_study_record,
        check_sweep_summary,
    )

    folder = Path(folder)
    record = folder / "study.json"
    study = check_study_record(read_json(record), str(record))
    results = folder / "results.parquet"
    if not os.path.lexists(results):
        raise InputDataError(f"{results}: file not found (no run of the study finished; "
                             f"imekf sweep STUDY --out {folder} --resume runs them)")
    table = check_results(read_parquet(results), str(results), study)
    summary_path = folder / "summary.json"
    summary = (check_sweep_summary(read_json(summary_path), str(summary_path), study)
               if os.path.lexists(summary_path) else None)
    toml = folder / "study.toml"
    text = read_text(toml) if os.path.lexists(toml) else None
    return SweepFolder(study, table, summary, text)


def _tick(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return f"{value:g}" if isinstance(value, float) else str(value)


def _label(name: str, units: Mapping) -> str:
    unit = units.get(name, "")
    return f"{name} ({unit})" if unit else name


def _shortened(values: Sequence, most: int = 12) -> str:
    shown = [_tick(v) for v in values]
    if len(shown) > most:
        shown = shown[:most // 2] + ["..."] + shown[-(most // 2):]
    return ", ".join(shown)


def study_rows(study: Mapping, facet: str | None) -> list[list]:
    """Rows (axis, unit, kind, values, role) of the study's axes."""
    units = study.get("units") or {}
    main = list(study["main_axes"])
    roles = {name: ("heat maps' x" if k == 0 else "heat maps' y") for k, name in enumerate(main)}
    if facet:
        roles[facet] = "one panel per value"
    rows = []
    for name, values in study["grid"].items():
        rows.append([name, units.get(name, ""), f"grid, {len(values)} values",
                     _shortened(values), roles.get(name, "")])
    for name, entry in study["monte_carlo"]["axes"].items():
        parameters = ", ".join(_tick(v) for v in entry["parameters"])
        rows.append([name, units.get(name, ""),
                     f"Monte Carlo, {study['monte_carlo']['count']} draws",
                     f"{entry['distribution']}({parameters})", roles.get(name, "")])
    return rows


def page_facet(study: Mapping, table) -> str | None:
    """The axis whose values split the maps into panels: the study's first axis besides
    the two main ones, if it has at most :data:`MAX_FACETS` values (a grid axis: in the
    study; a Monte Carlo axis: in the table)."""
    main = list(study["main_axes"])[:2]
    for name in [*study["grid"], *study["monte_carlo"]["axes"]]:
        if name in main:
            continue
        values = study["grid"].get(name)
        if values is None:
            return facet_axis([name], main, table)
        return name if len(set(values)) <= MAX_FACETS else None
    return None


def _hover_texts(maps: CellMaps, axes: tuple[str, str], panel: int, what: str) -> list[list]:
    """Per cell of a panel, what hovering it says: its place, then its value and runs (the
    ``what`` of :func:`map_figure`), ``not run``, or that none of its runs finished."""
    values, runs = maps.values[panel], maps.runs[panel]
    texts = []
    for i, y in enumerate(maps.ys):
        row = []
        for j, x in enumerate(maps.xs):
            where = f"{axes[0]} = {_tick(x)}, {axes[1]} = {_tick(y)}: "
            count = runs[i, j]
            if not math.isfinite(count):
                row.append(where + "not run")
            elif not math.isfinite(values[i, j]):
                row.append(where + f"{int(count)} runs, none finished (diverged, error or no "
                           "value)")
            else:
                row.append(where + what.format(value=values[i, j], runs=int(count)))
        texts.append(row)
    return texts


def map_figure(maps: CellMaps, axes: tuple[str, str], facet: str | None, units: Mapping,
               colorscale, zrange: tuple[float, float], bar_label: str, what: str,
               numbers: str | None):
    """A study's map as a plotly figure: one heat map per panel (a value of ``facet``),
    white cells not run, grey ones with runs of which none finished.

    Parameters
    ----------
    maps : CellMaps
        The cells (:func:`imekf.reports.sweep_report.median_maps` or ``failure_maps``).
    axes : (str, str)
        The main axes (x, y).
    facet : str or None
        The axis whose values are the panels.
    units : mapping
        Axis -> unit.
    colorscale : str or list
        plotly colour scale.
    zrange : (float, float)
        The colour scale's range.
    bar_label : str
        The colour bar's title.
    what : str
        A filled cell's hover text, ``{value}`` and ``{runs}`` replaced.
    numbers : str or None
        plotly's format of the number written in each cell (None: none written).
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    n = len(maps.facets)
    unit = units.get(facet, "") if facet else ""
    titles = [f"{facet} = {_tick(v)} {unit}".strip() for v in maps.facets] if facet else None
    grid = make_subplots(rows=1, cols=n, shared_yaxes=True, subplot_titles=titles,
                         horizontal_spacing=0.04 if n > 1 else 0.2)
    # the grid's layout and the traces as plain data, the figure made from the whole at
    # once (plotly checks a figure anew at each update)
    layout = grid.layout.to_plotly_json()
    layout.pop("template", None)
    xs = [_tick(v) for v in maps.xs]
    ys = [_tick(v) for v in maps.ys]
    write_numbers = (numbers is not None and len(xs) * n <= NUMBER_COLUMNS
                     and len(ys) <= NUMBER_COLUMNS)
    traces = []
    for k in range(n):
        suffix = "" if k == 0 else str(k + 1)
        on = {"xaxis": f"x{suffix}", "yaxis": f"y{suffix}"}
        z = np.where(np.isfinite(maps.values[k]), maps.values[k], np.nan)
        trace = dict(type="heatmap", z=z, x=xs, y=ys, colorscale=colorscale, zmin=zrange[0],
                     zmax=zrange[1], text=_hover_texts(maps, axes, k, what),
                     hovertemplate="%{text}<extra></extra>", hoverongaps=True,
                     showscale=k == 0, xgap=1, ygap=1,
                     colorbar=dict(title=dict(text=bar_label, side="right")), **on)
        if write_numbers:
            trace["texttemplate"] = "%{z:" + numbers + "}"
            trace["textfont"] = dict(size=10)
        traces.append(trace)
        unfinished = maps.unfinished[k]
        if unfinished.any():
            traces.append(dict(type="heatmap", z=np.where(unfinished, 1.0, np.nan), x=xs, y=ys,
                               colorscale=[[0, GREY], [1, GREY]], zmin=0, zmax=1,
                               showscale=False, hoverinfo="skip", xgap=1, ygap=1,
                               name="no run finished", **on))
        layout[f"xaxis{suffix}"].update(type="category",
                                        title={"text": _label(axes[0], units)})
    layout["yaxis"].update(type="category", title={"text": _label(axes[1], units)})
    layout.update(height=480, margin=dict(l=80, r=40, t=60, b=70), plot_bgcolor="#ffffff",
                  template="plotly_white")
    return go.Figure(data=traces, layout=layout)


def histogram_figure(table, metric: str, axis: str | None, units: Mapping):
    """A metric of a study with fewer than two main axes: its histogram over the runs, or
    (one main axis) the metric of every run against the axis."""
    import plotly.graph_objects as go

    values = np.array([math.nan if v is None else v for v in table.column(metric).to_pylist()],
                      dtype=float)
    ok = np.isfinite(values)
    if axis is None:
        figure = go.Figure(go.Histogram(x=values[ok], nbinsx=min(40, max(5, int(ok.sum() ** 0.5))),
                                        name=metric))
        figure.update_xaxes(title_text=metric)
        figure.update_yaxes(title_text="runs")
    else:
        xs = [x for x, good in zip(table.column(axis).to_pylist(), ok, strict=True) if good]
        runs = [r for r, good in zip(table.column("run").to_pylist(), ok, strict=True) if good]
        figure = go.Figure(go.Scatter(x=xs, y=values[ok], mode="markers", customdata=runs,
                                      hovertemplate="run %{customdata}: %{y:.5g}<extra></extra>",
                                      marker=dict(size=6, opacity=0.7)))
        figure.update_xaxes(title_text=_label(axis, units))
        figure.update_yaxes(title_text=metric)
    figure.update_layout(height=380, template="plotly_white", margin=dict(l=70, r=20, t=30,
                                                                           b=50))
    return figure


def status_figure(counts: Mapping[str, int]):
    """Runs per status as bars (green ok, red otherwise)."""
    import plotly.graph_objects as go

    names = list(counts)
    figure = go.Figure(go.Bar(x=names, y=[counts[n] for n in names],
                              marker_color=["#2ca02c" if n == "ok" else "#d62728"
                                            for n in names]))
    figure.update_yaxes(title_text="runs")
    figure.update_layout(height=300, template="plotly_white", margin=dict(l=70, r=20, t=30,
                                                                           b=40))
    return figure


def run_rows(table, study: Mapping) -> tuple[list[dict], list[Column]]:
    """The table's rows as dicts and the columns the page shows: run, the Monte Carlo draw
    (with draws), the axes, the status, the metrics, the message (cut to
    :data:`MESSAGE_CHARACTERS`)."""
    units = study.get("units") or {}
    axes = [*study["grid"], *study["monte_carlo"]["axes"]]
    columns = [Column("run", "run")]
    if "draw" in table.column_names and study["monte_carlo"]["count"] > 1:
        columns.append(Column("draw", "draw"))
    columns += [Column(a, _label(a, units)) for a in axes]
    columns.append(Column("status", "status", coloured=True))
    columns += [Column(m, m) for m in study["metrics"]]
    columns.append(Column("message", "message", width=3.0))
    keep = [c.key for c in columns]
    rows = table.select(keep).to_pylist()
    for row in rows:
        message = row.get("message") or ""
        if len(message) > MESSAGE_CHARACTERS:
            row["message"] = message[:MESSAGE_CHARACTERS - 3] + "..."
    return rows, columns


def _summary_rows(summary: Mapping[str, Mapping]) -> list[list]:
    rows = []
    for metric, entry in summary.items():
        rows.append([metric, entry["runs"], entry.get("median"), entry.get("p05"),
                     entry.get("p95")])
    return rows


def _session_html(data: SweepFolder) -> list[str]:
    summary = data.summary
    finished = data.table.num_rows
    if summary is None:
        return ['<p class="note" id="session">No summary.json: the last call of imekf sweep '
                "on this folder ended before its summary (Ctrl-C, a full disk); the page shows "
                "the runs of results.parquet.</p>"]
    session = summary["session"]
    parts = [f'<p class="note" id="session">The last call that finished computed '
             f'{session["runs"]} runs on {session["workers"]} workers '
             f'({doc.escape(session["where"])}, {session["chunk_runs"]} runs per chunk)']
    if session["runs"] and session.get("wall_s"):
        parts.append(f' in {session["wall_s"]:.4g} s ({doc.format_value(session["runs_per_s"])} '
                     "runs/s)")
    parts.append(".</p>")
    out = ["".join(parts)]
    if summary["runs_finished"] != finished:
        out.append(f'<p class="banner" id="summary-behind">summary.json counts '
                   f'{summary["runs_finished"]} finished runs, results.parquet holds {finished}: '
                   "a later call was cut short after its runs were kept; this page shows "
                   "results.parquet. <code>imekf sweep STUDY --out DIR "
                   "--resume</code> writes the summary.</p>")
    return out


def sweep_page(data: SweepFolder, folder: Path | None = None) -> str:
    """The HTML of a sweep folder's page."""
    study, table = data.study, data.table
    units = study.get("units") or {}
    title = f"imekf sweep: {study['name']}"
    main = list(study["main_axes"])
    facet = page_facet(study, table) if len(main) >= 2 else None
    counts = status_counts(table)
    finished = table.num_rows
    body = [f"<h1>{doc.escape(title)}</h1>"]
    if study.get("description"):
        body.append(f"<p>{doc.escape(study['description'])}</p>")
    share = 100.0 * finished / study["runs"]
    counts_text = ", ".join(f"{counts[s]} {s}" for s in sorted(counts))
    body += ["<h2>Study</h2>",
             f'<p id="runs"><b>{finished:,} of {study["runs"]:,} runs finished</b> '
             f"({share:.3g} %): {doc.escape(counts_text)}.</p>"]
    if finished < study["runs"]:
        body.append(f'<p class="note">{study["runs"] - finished:,} runs not run yet: '
                    "<code>imekf sweep STUDY --out DIR --resume</code> "
                    "continues the study (STUDY: its file or shipped name).</p>")
    facts = [["study hash", study["hash"]], ["runs", study["runs"]],
             ["metrics", ", ".join(study["metrics"])], ["main axes", ", ".join(main)]]
    if study.get("failure_tolerance_rpm") is not None:
        facts.append(["failure tolerance (rpm)", study["failure_tolerance_rpm"]])
    if study["monte_carlo"]["axes"]:
        facts.append(["Monte Carlo", f"{study['monte_carlo']['count']} draws per grid point, "
                                     f"seed {study['monte_carlo'].get('seed')}"])
    if study.get("imekf_version"):
        facts.append(["imekf version", study["imekf_version"]])
    body += [doc.table([], facts, table_id="study"),
             "<h3>Axes</h3>",
             doc.table(["axis", "unit", "kind", "values", "on the page"],
                       study_rows(study, facet), table_id="axes"),
             "<h3>Runs per status</h3>",
             doc.table(["status", "runs"], [[s, counts[s]] for s in sorted(counts)],
                       [STATUS_COLOURS.get(s) for s in sorted(counts)], table_id="statuses"),
             '<p class="note">ok: ran through within the tolerance; failed: ran through but '
             "lost control (the speed off the reference or the estimate off the true speed "
             "by more than the tolerance); diverged: the estimator or the plant blew up and "
             "the run stopped; error: the run's inputs were refused (its message says why)."
             "</p>",
             *_session_html(data)]
    summary = metric_summary(table, study["metrics"])
    body += ["<h2>Metrics</h2>",
             doc.table(["metric", "runs with a value", "median", "5th percentile",
                        "95th percentile"], _summary_rows(summary), table_id="metric-summary"),
             '<p class="note">Over every run with a finite value (of any status), as '
             "summary.json.</p>"]
    body += _maps_html(table, study, main, facet, units)
    rows, columns = run_rows(table, study)
    body += ["<h2>Runs</h2>",
             '<p class="note">Sort with the menu above the table (each column, low or high '
             "first; no value last).</p>"]
    if len(rows) > MAX_TABLE_ROWS:
        body.append(f'<p class="note" id="runs-capped">The table shows {MAX_TABLE_ROWS} of the '
                    f"{len(rows):,} runs: in each order, the first {MAX_TABLE_ROWS} of all of "
                    "them (sorted by the worst speed error high first, it shows the "
                    f"{MAX_TABLE_ROWS} worst runs). Every run: results.parquet.</p>")
    body.append(doc.figure_div(table_figure(rows, columns, MAX_TABLE_ROWS,
                                            lambda r: STATUS_COLOURS.get(r.get("status"))),
                               "runs-table"))
    if data.study_text is not None:
        body += ["<h2>The study file</h2>",
                 '<pre id="study-file">' + doc.escape(data.study_text) + "</pre>"]
    if folder is not None:
        names = list(FILES)
        figures = folder / "figures"
        if figures.is_dir():
            names += sorted(f"figures/{p.name}" for p in figures.glob("*.png"))
        links = doc.file_links(folder, names)
        if links:
            body += ["<h2>Files of the study</h2>", links]
    body.append('<p class="note">Rebuild this page from the folder: '
                "<code>imekf report DIR</code>.</p>")
    return doc.page(title, body)


def _maps_html(table, study: Mapping, main: list[str], facet: str | None,
               units: Mapping) -> list[str]:
    """The heat maps of each metric and the stability map, or (fewer than two main axes)
    each metric's histogram and the runs per status."""
    body = []
    if len(main) >= 2:
        axes = (main[0], main[1])
        body += ["<h2>Heat maps</h2>",
                 f'<p class="note">The median of each metric per cell of {doc.escape(axes[0])} '
                 f"and {doc.escape(axes[1])}, over everything else (other axes, Monte Carlo "
                 "draws) of the runs that did not diverge or stop with an error"
                 + (f"; one panel per value of {doc.escape(facet)}" if facet else "")
                 + ". White: not run; grey: runs of which none finished with a value. The "
                 "colour scale spans the 2nd to 98th percentile of the cells; hover a cell for "
                 "its value and runs, drag to zoom, double-click to reset.</p>"]
        for k, metric in enumerate(study["metrics"]):
            maps = median_maps(table, metric, axes, facet, study["grid"])
            note = empty_cells_note(maps.not_run, maps.none_finished)
            body.append(f'<h3 id="map-{doc.escape(metric)}">{doc.escape(metric)} (median per '
                        "cell)</h3>")
            if note:
                body.append(f'<p class="note">{doc.escape(note)}.</p>')
            body.append(doc.figure_div(map_figure(
                maps, axes, facet, units, "Viridis", maps.colour_range(), metric,
                "median {value:.5g} over {runs} runs", ".3g"), f"map-plot-{k}"))
        maps = failure_maps(table, axes, facet, study["grid"])
        note = empty_cells_note(maps.not_run)
        body.append('<h3 id="map-stability">Stability map: share of runs failed, diverged or '
                    "stopped with an error</h3>")
        if note:
            body.append(f'<p class="note">{doc.escape(note)}.</p>')
        body.append(doc.figure_div(map_figure(
            maps, axes, facet, units, "RdYlGn_r", (0.0, 1.0), "share failed",
            "{value:.0%} of {runs} runs failed", ".0%"), "map-plot-stability"))
        return body
    axis = main[0] if main else None
    body += ["<h2>Distributions</h2>",
             '<p class="note">The study has fewer than two main axes: each metric '
             + ("against " + doc.escape(axis) if axis else "as a histogram over the runs")
             + ", every run with a value.</p>"]
    for k, metric in enumerate(study["metrics"]):
        body += [f'<h3 id="map-{doc.escape(metric)}">{doc.escape(metric)}</h3>',
                 doc.figure_div(histogram_figure(table, metric, axis, units),
                                f"map-plot-{k}")]
    body += ["<h3>Runs per status</h3>",
             doc.figure_div(status_figure(status_counts(table)), "map-plot-stability")]
    return body


def write_sweep_page(folder: str | Path) -> Path:
    """Build ``report.html`` of a sweep folder from its files (atomically)."""
    folder = Path(folder)
    page = sweep_page(read_sweep_folder(folder), folder)
    path = folder / "report.html"
    atomic_write_text(path, page)
    return path
