"""The page of one closed-loop run (``reproduce``, ``simulate``): linked traces,
metrics with thresholds and verdicts, the settings that made the run.

The page is built from the run folder's own data (the columns of ``traces.csv``
and the document of ``metrics.json``), so ``imekf report RUN_DIR`` rebuilds it
from the files alone.
"""

from __future__ import annotations

import copy
import functools
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from imekf.errors import InputDataError, ParameterError
from imekf.io.atomic import atomic_write_text
from imekf.metrics.drive import METRIC_LABELS
from imekf.reports.html import document as doc
from imekf.reports.html.envelope import DEFAULT_MAX_POINTS, Decimation

REFERENCE = {"color": "#888888", "dash": "dot", "width": 1.2}
TRUE = {"color": "#111111", "width": 1.3}
ESTIMATED = {"color": "#1f77b4", "width": 1.0}
ERROR = {"color": "#d62728", "width": 1.0}
_PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd")


@dataclass(frozen=True)
class Trace:
    """One drawn line: ``source`` is a column name, ``("diff", a, b)`` (a - b, taken
    at full resolution before decimation) or ``("sqrt", a)``."""

    label: str
    source: str | tuple
    line: Mapping

    @property
    def columns(self) -> tuple[str, ...]:
        """The trace columns it needs."""
        return (self.source,) if isinstance(self.source, str) else tuple(self.source[1:])

    def values(self, columns: Mapping[str, np.ndarray]) -> np.ndarray:
        """Its values at full resolution."""
        if isinstance(self.source, str):
            return np.asarray(columns[self.source], dtype=np.float64)
        kind = self.source[0]
        a = np.asarray(columns[self.source[1]], dtype=np.float64)
        if kind == "diff":
            return a - np.asarray(columns[self.source[2]], dtype=np.float64)
        if kind == "sqrt":
            return np.sqrt(np.maximum(a, 0.0))
        raise ValueError(f"unknown trace kind {kind!r}")


@dataclass(frozen=True)
class Panel:
    """One row of linked plots."""

    title: str
    unit: str
    traces: tuple[Trace, ...]
    log: bool = False


RUN_PANELS = (
    Panel("speed", "rpm", (
        Trace("reference", "speed_reference_rpm", REFERENCE),
        Trace("true", "speed_rpm", TRUE),
        Trace("estimated", "speed_rpm_hat", ESTIMATED))),
    Panel("speed estimation error", "rpm", (
        Trace("estimated - true", ("diff", "speed_rpm_hat", "speed_rpm"), ERROR),)),
    Panel("rotor flux magnitude", "Wb", (
        Trace("reference psi*", "psi_reference", REFERENCE),
        Trace("true |psi_r|", "psi_magnitude", TRUE),
        Trace("estimated |psi_r|", "psi_magnitude_hat", ESTIMATED))),
    Panel("rotor flux alpha, beta", "Wb", (
        Trace("true psi_alpha", "psi_alpha", {"color": "#111111", "width": 1.0}),
        Trace("true psi_beta", "psi_beta", {"color": "#777777", "width": 1.0}),
        Trace("estimated psi_alpha", "psi_alpha_hat", {"color": "#1f77b4", "width": 1.0,
                                                      "dash": "dash"}),
        Trace("estimated psi_beta", "psi_beta_hat", {"color": "#ff7f0e", "width": 1.0,
                                                    "dash": "dash"}))),
    Panel("torque", "N m", (
        Trace("reference T*", "torque_reference", REFERENCE),
        Trace("electromagnetic (true)", "torque", TRUE),
        Trace("load", "load_torque", ERROR))),
    Panel("d-q currents (controller frame)", "A", (
        Trace("i_d", "i_d", {"color": "#1f77b4", "width": 1.0}),
        Trace("i_q", "i_q", {"color": "#ff7f0e", "width": 1.0}),
        Trace("i_d*", "i_d_reference", {"color": "#1f77b4", "width": 1.2, "dash": "dot"}),
        Trace("i_q*", "i_q_reference", {"color": "#ff7f0e", "width": 1.2, "dash": "dot"}))),
    Panel("estimator covariance: sqrt(P_ii)", "A, Wb, el. rad/s", tuple(
        Trace(label, ("sqrt", column), {"color": colour, "width": 1.0})
        for (label, column), colour in zip((
            ("sigma i_alpha (A)", "p_i_alpha"), ("sigma i_beta (A)", "p_i_beta"),
            ("sigma psi_alpha (Wb)", "p_psi_alpha"), ("sigma psi_beta (Wb)", "p_psi_beta"),
            ("sigma omega (el. rad/s)", "p_omega")), _PALETTE, strict=True)), log=True),
)
"""The linked rows of a run page and the traces columns they draw."""

def extra_state_panels(document: Mapping) -> tuple[Panel, ...]:
    """A row per extra state of the run's estimator, from its descriptors in
    ``metrics.json`` (``extra_states``: symbol, unit, column): the truth (``<column>``)
    and the estimate (``<column>_hat``). An entry without ``column`` (a folder whose
    traces named the estimate ``<key>_hat``) is drawn under its key."""
    panels = []
    for key, entry in (document.get("extra_states") or {}).items():
        column = entry.get("column", key)
        symbol, unit = entry.get("symbol", key), entry.get("unit", "")
        panels.append(Panel(f"{symbol}: estimated and true", unit, (
            Trace(f"true {symbol}", column, TRUE),
            Trace(f"estimated {symbol}", f"{column}_hat", ESTIMATED))))
    return tuple(panels)


def run_panels(document: Mapping) -> tuple:
    """:data:`RUN_PANELS`, then the rows of the estimator's extra states
    (:func:`extra_state_panels`)."""
    return RUN_PANELS + extra_state_panels(document)


def panel_data(columns: Mapping[str, np.ndarray], panels=RUN_PANELS,
               max_points: int = DEFAULT_MAX_POINTS) -> dict:
    """What the page draws: each panel's traces, decimated.

    Returns
    -------
    dict
        ``decimation`` (:class:`Decimation`), ``panels`` (list of dicts with
        ``title``, ``unit``, ``log`` and ``traces``: ``label``, ``source``,
        ``line``, ``y`` the drawn float32 points), ``missing`` (labels of traces
        whose columns the record lacks, e.g. a folder written before they existed,
        or, on a log-scale panel, that hold no positive value).
    """
    if "t" not in columns:
        raise ParameterError("panel_data: the record has no time column 't'")
    decimation = Decimation.for_record(np.asarray(columns["t"]), max_points)
    out, missing = [], []
    for panel in panels:
        traces = []
        for trace in panel.traces:
            if not all(c in columns for c in trace.columns):
                missing.append(f"{panel.title}: {trace.label}")
                continue
            values = trace.values(columns)
            if panel.log and not np.any(values > 0):
                missing.append(f"{panel.title}: {trace.label} (no positive values: the "
                               "estimator has no covariance)")
                continue
            traces.append({"label": trace.label, "source": trace.source, "line": trace.line,
                           "y": decimation.apply(values)})
        if traces:
            out.append({"title": panel.title, "unit": panel.unit, "log": panel.log,
                        "traces": traces})
    return {"decimation": decimation, "panels": out, "missing": missing}


@functools.lru_cache(maxsize=16)
def _grid(titles: tuple[str, ...]) -> dict:
    """The layout of plotly's ``make_subplots`` of a row per title on one shared time
    axis (the axes, their domains, the rows' titles) as plain data, without a template."""
    from plotly.subplots import make_subplots

    n = len(titles)
    grid = make_subplots(rows=n, cols=1, shared_xaxes=True, vertical_spacing=0.035 if n > 3
                         else 0.08, subplot_titles=list(titles))
    layout = grid.layout.to_plotly_json()
    layout.pop("template", None)
    return layout


def linked_figure(data: dict, row_height: int = 230, title: str = ""):
    """One plotly figure, a row per panel, all rows on one zoomable time axis.

    The grid (:func:`_grid`) takes the traces, axis titles and legends as plain data and
    the figure is made from the whole at once (plotly checks a figure anew at each update:
    row by row updates cost several times more)."""
    import plotly.graph_objects as go

    panels = data["panels"]
    decimation: Decimation = data["decimation"]
    n = len(panels)
    layout = copy.deepcopy(_grid(tuple(p["title"] for p in panels)))
    traces = []
    for row, panel in enumerate(panels, start=1):
        suffix = "" if row == 1 else str(row)
        legend = f"legend{suffix}"
        for trace in panel["traces"]:
            traces.append({
                "type": "scatter", "y": trace["y"], "x0": decimation.start,
                "dx": decimation.step, "mode": "lines", "name": trace["label"],
                "line": dict(trace["line"]), "legend": legend,
                "hovertemplate": "%{y:.5g}<extra>" + doc.escape(trace["label"]) + "</extra>",
                "xaxis": f"x{suffix}", "yaxis": f"y{suffix}"})
        axis = layout[f"yaxis{suffix}"]
        axis["title"] = {"text": panel["unit"]}
        if panel["log"]:
            axis["type"] = "log"
        layout[legend] = dict(y=axis["domain"][1], yanchor="top", x=1.01, xanchor="left",
                              font=dict(size=10), tracegroupgap=2)
        layout[f"xaxis{suffix}"].update(showspikes=True, spikemode="across",
                                        spikethickness=1)
    layout[f"xaxis{'' if n == 1 else n}"]["title"] = {"text": "time (s)"}
    layout.update(height=row_height * n + 120, margin=dict(l=70, r=190, t=60, b=50),
                  hovermode="x", template="plotly_white")
    if title:
        layout["title"] = {"text": title}
    return go.Figure(data=traces, layout=layout)


def _window(columns: Mapping[str, np.ndarray], frequency: float | None,
            periods: float = 4.0, longest: float = 0.1) -> slice:
    """Rows of the last ``periods`` electrical periods (at most ``longest`` s)."""
    t = np.asarray(columns["t"])
    span = longest
    if frequency is not None and math.isfinite(frequency) and abs(frequency) > 0.5:
        span = min(longest, periods / abs(frequency))
    start = int(np.searchsorted(t, t[-1] - span))
    return slice(start, len(t))


def detail_data(columns: Mapping[str, np.ndarray], frequency: float | None) -> dict | None:
    """The steady-state flux window at full resolution (as the paper's Fig. 3 a, b)."""
    needed = ("t", "psi_alpha_hat", "psi_beta_hat")
    if not all(c in columns for c in needed) or len(columns["t"]) < 4:
        return None
    rows = _window(columns, frequency)
    window = {k: np.asarray(v)[rows] for k, v in columns.items()
              if np.asarray(v).dtype.kind == "f"}
    panels = (RUN_PANELS[3], RUN_PANELS[1])
    return panel_data(window, panels, max_points=len(window["t"]) + 1)


EVENT_HALF_WIDTH = 0.02
"""Half width of an event's full-resolution window, s (40 ms around a load step)."""
MAX_EVENTS = 4
"""Events drawn at full resolution on a run page (the first ones)."""


def find_events(columns: Mapping[str, np.ndarray], half_width: float = EVENT_HALF_WIDTH,
                max_events: int = MAX_EVENTS) -> list[tuple[float, str]]:
    """Steps of the load torque or the speed reference: ``(time s, what)``.

    A step is a change between two samples larger than 5 % of the signal's
    largest magnitude; steps closer than two window widths count once.
    """
    t = np.asarray(columns["t"], dtype=np.float64)
    found: list[tuple[float, str]] = []
    for column, what in (("load_torque", "load step"), ("speed_reference_rpm",
                                                        "speed reference step")):
        if column not in columns or len(t) < 3:
            continue
        values = np.asarray(columns[column], dtype=np.float64)
        scale = np.nanmax(np.abs(values))
        if not (np.isfinite(scale) and scale > 0):
            continue
        steps = np.nonzero(np.abs(np.diff(values)) > 0.05 * scale)[0] + 1
        for k in steps:
            if all(abs(t[k] - other) > 2 * half_width for other, _ in found):
                before = values[max(0, int(np.searchsorted(t, t[k] - half_width)) - 1)]
                after = values[min(len(t) - 1, int(np.searchsorted(t, t[k] + half_width)))]
                found.append((float(t[k]), f"{what}, {before:.4g} -> {after:.4g}"))
    return sorted(found)[:max_events]


EVENT_PANELS = (RUN_PANELS[0], RUN_PANELS[1], RUN_PANELS[4], RUN_PANELS[5])
"""What an event window shows: speed, speed error, torque, d-q currents."""


def event_data(columns: Mapping[str, np.ndarray], time: float,
               half_width: float = EVENT_HALF_WIDTH) -> dict:
    """The rows within ``half_width`` of ``time``, at full resolution."""
    t = np.asarray(columns["t"])
    rows = slice(int(np.searchsorted(t, time - half_width)),
                 int(np.searchsorted(t, time + half_width)))
    window = {k: np.asarray(v)[rows] for k, v in columns.items()
              if np.asarray(v).dtype.kind == "f"}
    return panel_data(window, EVENT_PANELS, max_points=len(window["t"]) + 1)


METRIC_UNITS = {"percent": "%", "deg": "deg", "rpm": "rpm", "hz": "Hz", "wb": "Wb", "s": "s"}
"""Unit words in metric keys (``speed_error_max_rpm_steady``) and how the page shows them."""


def _label_and_unit(key: str) -> tuple[str, str]:
    words = key.split("_")
    units = [w for w in words[1:] if w in METRIC_UNITS]
    label = " ".join(w for i, w in enumerate(words) if i == 0 or w not in METRIC_UNITS)
    return label, METRIC_UNITS[units[-1]] if units else ""


def metrics_rows(document: Mapping) -> tuple[list[list], list[str | None]]:
    """Rows (metric, key, value, unit, threshold, verdict) and the verdict colours."""

    metrics = document.get("metrics", {})
    limits = document.get("limits", {}) or {}
    keys = list(METRIC_LABELS) + [k for k in metrics if k not in METRIC_LABELS]
    rows, colours = [], []
    for key in keys:
        if key not in metrics:
            continue
        label, unit = METRIC_LABELS.get(key) or _label_and_unit(key)
        limit = limits.get(key)
        value = metrics[key]
        if limit:
            verdict = "met" if limit["met"] else "NOT MET"
            rows.append([label, key, value, unit, limit["text"], verdict])
            colours.append(doc.VERDICT_COLOURS[verdict])
        else:
            rows.append([label, key, value, unit, "", ""])
            colours.append(None)
    return rows, colours


def extra_state_rows(document: Mapping) -> list[list]:
    """Rows (symbol, final, truth, unit, error with its unit, window) of the run's extra
    states (``metrics.json``'s ``extra_states``); the truth and error blank when unknown."""
    rows = []
    for key, entry in (document.get("extra_states") or {}).items():
        window = entry.get("window_s") or []
        over = ""
        if len(window) == 2:
            over = (f"mean of t = {window[0]:.4g} - {window[1]:.4g} s" if window[1] > window[0]
                    else f"t = {window[1]:.4g} s, the last row")
        error = entry.get("error")
        rows.append([entry.get("symbol", key), entry.get("final"),
                     "" if entry.get("truth") is None else entry["truth"],
                     entry.get("unit", ""),
                     "" if error is None else f"{error:+.3g} {entry.get('error_unit', '')}",
                     over])
    return rows


def _assessment_html(document: Mapping) -> str:
    assessment = document.get("assessment")
    if not assessment:
        return ""
    verdict = assessment.get("verdict", "")
    colour = doc.VERDICT_COLOURS.get(verdict, "#eee")
    return (f'<p>Verdict (the rule of <code>imekf compare</code>): <span id="verdict" '
            f'style="background:{colour};padding:0.1em 0.6em">{doc.escape(verdict)}</span> '
            f'<span class="note">{doc.escape(assessment.get("rule", ""))}</span></p>')


def run_title(document: Mapping) -> str:
    """``scenario: motor, sensorless (estimator)``: the run's ``estimator`` entry's
    ``mode`` (:func:`imekf.reports.drive_report.drive_mode`), else from its settings."""
    settings = document.get("settings", {})
    mode = (document.get("estimator") or {}).get("mode")
    if mode:
        return f"{settings.get('scenario', 'run')}: {settings.get('motor', '?')}, {mode}"
    drive = settings.get("drive", {})
    estimator = drive.get("estimator", {})  # DriveConfig's groups, as the tables of [drive]
    sensing = drive.get("sensing", {})
    if not isinstance(estimator, Mapping):  # a file whose drive settings are one flat table
        estimator, sensing = {"name": estimator}, drive
    name = estimator.get("name", "ekf")
    mode = (f"sensorless ({name})" if sensing.get("sensorless", True)
            else f"sensored ({name} estimating)")
    return f"{settings.get('scenario', 'run')}: {settings.get('motor', '?')}, {mode}"


def run_page(columns: Mapping[str, np.ndarray], document: Mapping, folder: Path | None = None,
             max_points: int = DEFAULT_MAX_POINTS) -> str:
    """The HTML of a run page."""
    title = run_title(document)
    data = panel_data(columns, run_panels(document), max_points=max_points)
    body = [f"<h1>{doc.escape(title)}</h1>"]
    description = document.get("settings", {}).get("description")
    if description:
        body.append(f"<p>{doc.escape(description)}</p>")
    if document.get("diverged"):
        body.append(f'<p class="banner">The run stopped early: '
                    f'{doc.escape(document.get("divergence_message"))}. The traces hold the '
                    f"run up to there.</p>")
    if document.get("fault"):
        body.append(f'<p class="banner">{doc.escape(document["fault"])}. The traces hold the '
                    f"run up to there.</p>")
    if document.get("failed_reference") and document.get("failure_message"):
        body.append('<p class="banner" id="failure">The run failed its reference: '
                    f'{doc.escape(document["failure_message"])}.</p>')
    estimator = document.get("estimator") or {}
    if estimator.get("description"):
        body.append(f'<p>Estimator <code>{doc.escape(estimator.get("name", "?"))}</code>: '
                    f'{doc.escape(estimator["description"])}'
                    + (" (it reads the measured speed: not a sensorless result)"
                       if estimator.get("reads_measured_speed") else "") + ".</p>")
    rows, colours = metrics_rows(document)
    body += ["<h2>Metrics</h2>", _assessment_html(document),
             doc.table(["metric", "key", "value", "unit", "threshold", "verdict"], rows,
                       colours, table_id="metrics"),
             '<p class="note">Steady state: the last '
             f'{doc.escape(document.get("settings", {}).get("steady_window_s", "?"))} s; '
             "start-up: from the end of magnetising to the steady window.</p>"]
    extra_rows = extra_state_rows(document)
    if extra_rows:
        body += [f"<h2>Extra states of {doc.escape(estimator.get('name', 'the estimator'))}"
                 "</h2>",
                 doc.table(["state", "final", "true", "unit", "error", "over"], extra_rows,
                           table_id="extra-states")]
    body += ["<h2>Traces</h2>",
             '<p class="note">Drag to zoom (all rows share the time axis), double-click to '
             'reset, click a legend entry to hide a line. <b>Decimation:</b> '
             f'<span id="decimation">{doc.escape(data["decimation"].describe())}</span> '
             "Full resolution: <code>traces.csv</code> and the window below.</p>"]
    if data["missing"]:
        body.append('<p class="note">Not drawn (not in this folder\'s traces, e.g. written '
                    "by an older version, or nothing to draw): "
                    + doc.escape("; ".join(data["missing"])) + ".</p>")
    body.append(doc.figure_div(linked_figure(data), "traces-plot"))
    metrics = document.get("metrics", {})
    detail = detail_data(columns, metrics.get("electrical_frequency_hz"))
    if detail is not None:
        window = detail["decimation"]
        body += ["<h2>Steady-state window at full resolution</h2>",
                 f'<p class="note">The last {window.samples * window.sample_period * 1e3:.4g}'
                 f" ms ({window.samples} samples, no decimation).</p>",
                 doc.figure_div(linked_figure(detail, row_height=260), "detail-plot")]
    events = find_events(columns)
    if events:
        body += ["<h2>Events at full resolution</h2>",
                 f'<p class="note">{2 * EVENT_HALF_WIDTH * 1e3:.4g} ms around each step of '
                 "the load or the speed reference (the first "
                 f"{MAX_EVENTS} at most), every sample drawn.</p>"]
        for i, (time, what) in enumerate(events):
            body.append(f"<h3>t = {time:.4g} s: {doc.escape(what)}</h3>")
            body.append(doc.figure_div(linked_figure(event_data(columns, time),
                                                     row_height=190), f"event-plot-{i}"))
    settings = dict(document.get("settings", {}))
    body += ["<h2>Settings that made the run</h2>",
             '<p class="note">As the run resolved them, in SI units (s, V, A, Wb, N m, '
             "ohm, rad/s; covariances in their squares) unless the key names another "
             "(_rpm, _nm).</p>", doc.settings_table(settings)]
    if document.get("assumptions"):
        body.append("<h3>Assumptions</h3><pre>" + doc.escape(
            "\n".join(document["assumptions"])) + "</pre>")
    if folder is not None:
        links = doc.file_links(folder, sorted(
            p.name for p in folder.iterdir() if p.suffix in (".csv", ".json", ".png",
                                                          ".parquet")))
        if links:
            body += ["<h2>Files of the run</h2>", links]
    body.append('<p class="note">Rebuild this page from the folder: '
                "<code>imekf report RUN_DIR</code>.</p>")
    return doc.page(title, body)


def write_run_page(folder: str | Path, columns: Mapping[str, np.ndarray], document: Mapping,
                   max_points: int = DEFAULT_MAX_POINTS) -> Path:
    """Write ``report.html`` of a run folder (atomically) and return its path."""
    folder = Path(folder)
    path = folder / "report.html"
    atomic_write_text(path, run_page(columns, document, folder, max_points))
    return path


TRACES_FILES = ("traces.csv", "traces.parquet")
"""Where a run folder keeps its traces (the first that exists is read)."""


def traces_file(folder: Path) -> Path:
    """The traces file of a run folder (a link counts, even a dangling one)."""
    for name in TRACES_FILES:
        if os.path.lexists(folder / name):
            return folder / name
    raise InputDataError(f"{folder}: no traces.csv or traces.parquet beside metrics.json")


def drawn_columns(panels=RUN_PANELS) -> list[str]:
    """The trace columns the panels draw, in order."""
    return list(dict.fromkeys(c for panel in panels for trace in panel.traces
                              for c in trace.columns))


def read_run_folder(folder: Path) -> tuple[dict, dict]:
    """The traces columns and the metrics document of a run folder, every value checked
    (:mod:`imekf.reports.html.folder_files`)."""
    from imekf.reports.html.folder_files import check_run_document, read_json, read_traces

    metrics_path = folder / "metrics.json"
    document = check_run_document(read_json(metrics_path), str(metrics_path))
    columns = read_traces(traces_file(folder), ("t",), drawn_columns())
    return columns, document
