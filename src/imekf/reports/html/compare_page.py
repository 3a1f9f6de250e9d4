"""The page of ``imekf compare``: verdict grids and sortable tables with verdict colours,
one each for the sensorless estimators and, apart, for those that read the measured
speed, and each scenario's traces per estimator on linked time axes.

Built from the compare folder's files (``comparison.json``, ``settings.json``
and ``traces/<scenario>/<estimator>.parquet``), so ``imekf report DIR`` rebuilds it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from imekf.io.atomic import atomic_write_text
from imekf.reports.compare_report import (
    COLUMNS,
    SENSORED_NOTE,
    _format,
    row_sensored,
    sensorless_and_sensored,
)
from imekf.reports.html import document as doc
from imekf.reports.html.envelope import COMPARE_MAX_POINTS
from imekf.reports.html.run_page import (
    ESTIMATED,
    REFERENCE,
    TRUE,
    Panel,
    Trace,
    linked_figure,
    panel_data,
)
from imekf.reports.html.sortable import sorted_rows, with_sort_menu

COMPARE_TRACE_COLUMNS = ("t", "speed_rpm", "speed_rpm_hat", "speed_reference_rpm")
"""Columns of the per-run traces a compare folder keeps (s, rpm)."""

_ESTIMATOR_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
                      "#e377c2", "#17becf")


def trace_path(folder: Path, scenario: str, estimator: str) -> Path:
    """Where a compare folder keeps one run's traces."""
    return Path(folder) / "traces" / scenario / f"{estimator}.parquet"


def table_figure(rows: Sequence[Mapping]):
    """The comparison as a plotly table, sortable by any column from its menu."""
    import plotly.graph_objects as go

    headings = [h for _, h, _ in COLUMNS]
    white = "#ffffff"

    def cells(order: Sequence[Mapping]):
        values = [[_format(r[k], f) for r in order] for k, _, f in COLUMNS]
        colour = [doc.VERDICT_COLOURS.get(r["verdict"], white) for r in order]
        fill = [colour if k in ("verdict", "scenario", "estimator") else [white] * len(order)
                for k, _, _ in COLUMNS]
        return values, fill

    values, fill = cells(rows)
    figure = go.Figure(go.Table(
        header=dict(values=[f"<b>{doc.escape(h)}</b>" for h in headings], fill_color="#eeeeee",
                    align="left", font=dict(size=11)),
        cells=dict(values=values, fill_color=fill, align="left", font=dict(size=11),
                   height=22)))
    buttons = []
    for key, heading, _ in COLUMNS:
        for descending in (False, True):
            v, f = cells(sorted_rows(rows, key, descending))
            buttons.append(dict(label=heading + (" (high first)" if descending else ""),
                                method="restyle",
                                args=[{"cells.values": [v], "cells.fill.color": [f]}, [0]]))
    return with_sort_menu(figure, buttons, len(rows))


def _grid(rows: Sequence[Mapping], table_id: str) -> str:
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    estimators = list(dict.fromkeys(r["estimator"] for r in rows))
    verdicts = {(r["scenario"], r["estimator"]): r["verdict"] for r in rows}
    out = [f'<table id="{table_id}"><thead><tr><th>scenario</th>'
           + "".join(f"<th>{doc.escape(e)}</th>" for e in estimators) + "</tr></thead><tbody>"]
    for s in scenarios:
        cells = []
        for e in estimators:
            v = verdicts.get((s, e), "")
            colour = doc.VERDICT_COLOURS.get(v, "#ffffff")
            cells.append(f'<td style="background:{colour}">{doc.escape(v)}</td>')
        out.append(f'<tr><td><a href="#scenario-{doc.escape(s)}">{doc.escape(s)}</a></td>'
                   + "".join(cells) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def verdict_grid(rows: Sequence[Mapping]) -> str:
    """Scenario x estimator verdicts as coloured HTML tables: the sensorless estimators'
    (``id="verdicts"``), then apart, under a heading of its own, those of the estimators
    that read the measured speed (``id="verdicts-sensored"``)."""
    sensorless, reads_speed = sensorless_and_sensored(list(rows))
    parts = []
    if sensorless:
        parts += ["<h3>Sensorless</h3>", _grid(sensorless, "verdicts")]
    if reads_speed:
        parts += [f"<h3>{doc.escape(SENSORED_NOTE[0].upper() + SENSORED_NOTE[1:])}</h3>",
                  _grid(reads_speed, "verdicts-sensored")]
    return "\n".join(parts)


def scenario_panels(estimators: Sequence[str], rows: Mapping[str, Mapping]) -> tuple:
    """One row per estimator (reference, true, its estimate), the sensorless ones first,
    then, marked, those that read the measured speed; then a row of the sensorless
    estimators' speed errors and, apart, one of the sensored ones'.

    The columns of estimator ``e`` are prefixed ``e/`` in the joined record."""
    def reads_speed(e: str) -> bool:
        return row_sensored({"estimator": e, **rows.get(e, {})})

    groups = (("sensorless", [e for e in estimators if not reads_speed(e)]),
              ("sensored: reads the measured speed", [e for e in estimators if reads_speed(e)]))
    panels = []
    for kind, names in groups:
        for e in names:
            verdict = rows.get(e, {}).get("verdict", "")
            panels.append(Panel(f"{e} ({kind}): speed ({verdict})", "rpm", (
                Trace("reference", f"{e}/speed_reference_rpm", REFERENCE),
                Trace("true", f"{e}/speed_rpm", TRUE),
                Trace("estimated", f"{e}/speed_rpm_hat", ESTIMATED))))
    for kind, names in groups:
        if names:
            panels.append(Panel(f"speed estimation error, estimated - true ({kind})", "rpm",
                                tuple(Trace(e, ("diff", f"{e}/speed_rpm_hat", f"{e}/speed_rpm"),
                                            {"color": _ESTIMATOR_COLOURS[
                                                estimators.index(e) % len(_ESTIMATOR_COLOURS)],
                                             "width": 1.0})
                                      for e in names)))
    return tuple(panels)


def joined_record(traces: Mapping[str, Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The runs of one scenario on one time axis (``estimator/column``), each padded with
    NaN to the longest (a diverged run is shorter)."""
    longest = max(traces.values(), key=lambda c: len(c["t"]))
    n = len(longest["t"])
    joined = {"t": np.asarray(longest["t"], dtype=np.float64)}
    for e, columns in traces.items():
        for key in COMPARE_TRACE_COLUMNS[1:]:
            column = np.full(n, np.nan)
            values = np.asarray(columns[key], dtype=np.float64)
            column[:len(values)] = values
            joined[f"{e}/{key}"] = column
    return joined


def compare_page(rows: Sequence[Mapping], settings: Mapping,
                 traces: Mapping[str, Mapping[str, Mapping[str, np.ndarray]]],
                 max_points: int = COMPARE_MAX_POINTS) -> str:
    """The HTML of the compare page; ``traces[scenario][estimator]`` holds the columns
    of :data:`COMPARE_TRACE_COLUMNS` (a scenario without traces shows none)."""
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    estimators = list(dict.fromkeys(r["estimator"] for r in rows))
    title = f"imekf compare: {len(scenarios)} scenarios x {len(estimators)} estimators"
    sensorless, reads_speed = sensorless_and_sensored(list(rows))
    body = [f"<h1>{doc.escape(title)}</h1>",
            "<h2>Verdicts</h2>", verdict_grid(rows),
            '<p class="note">ok: steady-state speed error and tracking within 1 % of rated '
            "speed (at low speed 10 % of the speed, never tighter than 0.2 % of rated), flux "
            "angle error RMS within 5 deg; biased: within 5 % and 30 deg; failed: worse; "
            "diverged: a non-finite estimate or covariance stopped the run.</p>",
            "<h2>Table</h2>",
            '<p class="note">Sort with the menu above each table (each column, low or high '
            "first; n/a last). The estimators that read the measured speed have a table of "
            "their own: they are not ranked with the sensorless ones.</p>"]
    if sensorless:
        body += ["<h3>Sensorless</h3>", doc.figure_div(table_figure(sensorless),
                                                       "comparison-table")]
    if reads_speed:
        body += [f"<h3>{doc.escape(SENSORED_NOTE[0].upper() + SENSORED_NOTE[1:])}</h3>",
                 doc.figure_div(table_figure(reads_speed), "comparison-table-sensored")]
    descriptions = {s["scenario"]: s for s in settings.get("scenarios", [])}
    by_cell = {(r["scenario"], r["estimator"]): r for r in rows}
    decimations = []
    for i, scenario in enumerate(scenarios):
        info = descriptions.get(scenario, {})
        body.append(f'<h2 id="scenario-{doc.escape(scenario)}">{doc.escape(scenario)}</h2>')
        if info.get("description"):
            body.append(f"<p>{doc.escape(info['description'])} (motor "
                        f"{doc.escape(info.get('motor', '?'))}, "
                        f"{doc.format_value(info.get('duration_s'))} s)</p>")
        runs = traces.get(scenario, {})
        if not runs:
            body.append('<p class="note">No traces of this scenario in the folder.</p>')
            continue
        names = [e for e in estimators if e in runs]
        cell_rows = {e: by_cell.get((scenario, e), {}) for e in names}
        data = panel_data(joined_record(runs), scenario_panels(names, cell_rows), max_points)
        decimations.append(data["decimation"])
        body.append(f'<p class="note">Decimation: {doc.escape(data["decimation"].describe())}'
                    "</p>")
        body.append(doc.figure_div(linked_figure(data, row_height=170), f"scenario-plot-{i}"))
    body += ["<h2>Settings</h2>", doc.settings_table(settings),
             '<p class="note">Rebuild this page from the folder: '
             "<code>imekf report DIR</code>. Files: comparison.csv, comparison.md, "
             "comparison.json, traces/SCENARIO/ESTIMATOR.parquet.</p>"]
    return doc.page(title, body)


def write_compare_page(folder: str | Path, max_points: int = COMPARE_MAX_POINTS) -> Path:
    """Build ``report.html`` of a compare folder from its files."""
    folder = Path(folder)
    rows, settings, traces = read_compare_folder(folder)
    path = folder / "report.html"
    atomic_write_text(path, compare_page(rows, settings, traces, max_points))
    return path


def read_compare_folder(folder: Path) -> tuple[list[dict], dict, dict]:
    """Rows, settings and the per-run traces of a compare folder, every value checked
    (:mod:`imekf.reports.html.folder_files`)."""
    from imekf.reports.html.folder_files import (
        check_compare_rows,
        check_compare_settings,
        check_same_time,
        read_json,
        read_traces,
    )

    comparison = folder / "comparison.json"
    rows = check_compare_rows(read_json(comparison), str(comparison), COLUMNS)
    for row in rows:
        row.setdefault("diverged", False)
    settings_path = folder / "settings.json"
    settings = check_compare_settings(read_json(settings_path), str(settings_path)) \
        if os.path.lexists(settings_path) else {}
    traces: dict[str, dict[str, dict]] = {}
    labels: dict[str, dict[str, str]] = {}
    for row in rows:
        path = trace_path(folder, row["scenario"], row["estimator"])
        if os.path.lexists(path):
            traces.setdefault(row["scenario"], {})[row["estimator"]] = read_traces(
                path, COMPARE_TRACE_COLUMNS)
            labels.setdefault(row["scenario"], {})[row["estimator"]] = str(path)
    for scenario, runs in traces.items():
        check_same_time(runs, labels[scenario])
    return rows, settings, traces


def input_files(folder: Path) -> list[Path]:
    """Every file a compare folder's page is built from (for the output check)."""
    files = [folder / "comparison.json", folder / "settings.json"]
    if (folder / "traces").is_dir():
        files += sorted(p for p in (folder / "traces").rglob("*") if not p.is_dir())
    return [p for p in files if os.path.lexists(p)]
