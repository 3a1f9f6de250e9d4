"""The page of ``imekf identify``: the identified parameters with their intervals, the
motor file's T circuit, and per test its values and its measured against model current
(with the residual) on one zoomable time axis.

``MOTOR.html`` beside the motor file, named after it (several identifications can
share a folder), built from the files written beside it alone (``MOTOR.toml``,
``MOTOR-fits.json``, ``MOTOR-fits.parquet``), so ``imekf report MOTOR.toml`` rebuilds
it.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from imekf.io.atomic import atomic_write_text
from imekf.reports.html import document as doc
from imekf.reports.html.envelope import envelope_indices
from imekf.reports.identify_report import PARAMETER_LABELS, fits_paths, page_path

IDENTIFY_MAX_POINTS = 6000
"""Points per drawn trace of a test (min/max envelope beyond it; the fits are steps,
decays and sinusoids: 3,000 extremes draw them); ``imekf report --max-points`` changes it."""
AXIS_WORDS = {"dc": "along the test axis", "single-axis": "along the test axis",
              "no-load": "alpha", "running": "alpha"}
"""Which current a test's fit compares (standstill tests: along the axis of the test)."""


@dataclass(frozen=True)
class IdentifyFiles:
    """What the page of an identification is built from, checked.

    Attributes
    ----------
    document : dict
        ``MOTOR-fits.json``.
    traces : dict
        ``MOTOR-fits.parquet`` per test kind: ``t``, ``measured_a``, ``model_a``.
    motor : MotorParameters
        The motor file, loaded.
    motor_text : str
        The motor file as written.
    """

    document: dict
    traces: dict
    motor: object
    motor_text: str


def input_files(motor_file: Path) -> list[Path]:
    """Every file an identification's page is built from (for the output check)."""
    return [Path(motor_file), *fits_paths(motor_file)]


def read_identify_files(motor_file: Path) -> IdentifyFiles:
    """The motor file and the fits beside it, every value checked
    (:mod:`imekf.reports.html.result_files`); the motor file loaded as one."""
    from imekf.errors import InputDataError
    from imekf.motor.motor_file import load_motor
    from imekf.reports.html.folder_files import read_json, read_text
    from imekf.reports.html.result_files import check_fits_document, read_fit_traces

    motor_file = Path(motor_file)
    document_path, traces_path = fits_paths(motor_file)
    if not os.path.lexists(document_path):
        raise InputDataError(f"{motor_file}: no {document_path.name} beside it, so not a motor "
                             "file imekf identify wrote (its page is built from that file); "
                             "a folder of another command: give the folder")
    document = check_fits_document(read_json(document_path), str(document_path))
    kinds = [test["kind"] for test in document["tests"]]
    traces = read_fit_traces(traces_path, kinds) if os.path.lexists(traces_path) else {}
    text = read_text(motor_file)
    return IdentifyFiles(document, traces, load_motor(str(motor_file)), text)


def _shown(key: str, entry: Mapping) -> tuple[str, float, float | None, str]:
    """Symbol, value and half-width in the unit shown, and that unit."""
    label, scale, unit = PARAMETER_LABELS.get(key, (key, 1.0, entry.get("unit", "")))
    width = entry.get("half_width")
    return label, entry["value"] * scale, None if width is None else width * scale, unit


def estimate_rows(estimates: Mapping[str, Mapping], with_origin: bool) -> tuple[list, list]:
    """Rows (quantity, value, +-, unit, relative, [from test,] determined) and colours (red
    where poorly determined)."""
    rows, colours = [], []
    for key, entry in estimates.items():
        label, value, width, unit = _shown(key, entry)
        relative = (f"{100 * width / abs(value):.2g} %" if width is not None and value
                    else "not determined")
        good = entry["well_determined"] or key == "voltage_error"
        row = [label, value, "" if width is None else width, unit, relative]
        if with_origin:
            row.append(entry.get("origin", ""))
        row.append("well" if good else "POORLY DETERMINED")
        rows.append(row)
        colours.append(None if good else doc.VERDICT_COLOURS["failed"])
    return rows, colours


def motor_rows(motor) -> list[list]:
    """Rows (parameter, value, unit) of the motor file's T circuit and mechanics."""
    rows = [["stator_resistance", motor.stator_resistance, "ohm"],
            ["rotor_resistance", motor.rotor_resistance, "ohm"],
            ["stator_inductance", motor.stator_inductance * 1e3, "mH"],
            ["rotor_inductance", motor.rotor_inductance * 1e3, "mH"],
            ["magnetizing_inductance", motor.magnetizing_inductance * 1e3, "mH"],
            ["pole_pairs", motor.pole_pairs, ""],
            ["inertia", motor.inertia, "kg m^2"],
            ["friction", motor.friction, "N m s/rad"]]
    rows.append(["nameplate", "copied" if motor.has_nameplate else
                 "none (imekf motor skips the check)", ""])
    return rows


def _drawn(t: np.ndarray, values: np.ndarray, max_points: int) -> tuple[np.ndarray, np.ndarray]:
    """The points of a trace drawn: every sample, or each bucket's minimum and maximum in
    their order at their own times."""
    if t.size <= max_points:
        return t, values.astype(np.float32)
    bucket = math.ceil(t.size / (max_points // 2))
    index = envelope_indices(values, bucket)
    return t[index], values[index].astype(np.float32)


def fit_figure(kind: str, traces: Mapping[str, np.ndarray], max_points: int):
    """A test's measured and model current and the residual, on one time axis (markers for
    the DC test, whose fitted samples are the settled ends of its levels)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    t = traces["t"]
    measured, model = traces["measured_a"], traces["model_a"]
    mode = "markers" if kind == "dc" else "lines"
    figure = make_subplots(rows=2, cols=1, shared_xaxes=True, row_heights=[0.7, 0.3],
                           vertical_spacing=0.06,
                           subplot_titles=[f"current {AXIS_WORDS.get(kind, '')}: measured "
                                           "and model", "residual, measured - model"])
    for values, name, colour, row in ((measured, "measured", "#1f77b4", 1),
                                      (model, "model", "#ff7f0e", 1),
                                      (measured - model, "residual", "#d62728", 2)):
        x, y = _drawn(t, values, max_points)
        line = dict(color=colour, width=1.0, dash="dash" if name == "model" else None)
        figure.add_trace(go.Scatter(x=x, y=y, mode=mode, name=name, line=line,
                                    marker=dict(color=colour, size=3),
                                    hovertemplate="%{y:.5g} A<extra>" + name + "</extra>"),
                         row=row, col=1)
    figure.update_yaxes(title_text="A", row=1, col=1)
    figure.update_yaxes(title_text="A", row=2, col=1)
    figure.update_xaxes(title_text="time (s)", row=2, col=1)
    figure.update_layout(height=560, template="plotly_white", hovermode="x",
                         margin=dict(l=70, r=30, t=50, b=50))
    return figure


def identify_page(files: IdentifyFiles, motor_file: Path,
                  max_points: int = IDENTIFY_MAX_POINTS) -> str:
    """The HTML of an identification's page."""
    d = files.document
    motor_file = Path(motor_file)
    title = f"imekf identify: {d['name']} ({motor_file.name})"
    level = f"{100 * d['confidence']:.0f} %"
    body = [f"<h1>{doc.escape(title)}</h1>",
            f"<p>{len(d['tests'])} test logs: "
            + ", ".join(f"{doc.escape(t['kind'])} ({doc.escape(t['source'])})"
                        for t in d["tests"]) + ".</p>"]
    poor = d.get("poorly_determined") or []
    if poor:
        body.append('<p class="banner" id="poorly-determined">Poorly determined (interval wider '
                    f"than 10 %): {doc.escape(', '.join(poor))}; the logs do not pin them down, "
                    "the values are not precise.</p>")
    rows, colours = estimate_rows(d["identified"], with_origin=True)
    body += [f"<h2>Identified: the inverse-Gamma circuit ({level} intervals)</h2>",
             doc.table(["quantity", "value", "+-", "unit", "relative", "from test",
                        "determined"], rows, colours, table_id="identified"),
             f'<p class="note">{level} intervals from the residuals of each fit. The '
             "terminals determine four electrical parameters (R_s, L_sigma, R_R, L_M); the "
             "motor file's T circuit follows from them by the leakage split below.</p>",
             f"<h2>The motor file: T circuit, {doc.escape(d['split'])} split</h2>"]
    if d.get("split_description"):
        body.append(f'<p class="note">{doc.escape(d["split_description"])}.</p>')
    body += [doc.table(["parameter", "value", "unit"], motor_rows(files.motor),
                       table_id="motor"),
             f'<p class="note">Check it: <code>imekf motor {doc.escape(motor_file.name)}</code>; '
             f"use it: <code>imekf estimate LOG --motor {doc.escape(motor_file.name)} ...</code>."
             "</p>"]
    if d.get("notes"):
        body += ["<h3>Notes</h3>", "<ul>" + "".join(f"<li>{doc.escape(n)}</li>"
                                                  for n in d["notes"]) + "</ul>"]
    body.append("<h2>The tests</h2>")
    missing = []
    for k, test in enumerate(d["tests"]):
        kind = test["kind"]
        body.append(f'<h3 id="test-{doc.escape(kind)}">{doc.escape(kind)} test: '
                    f"{doc.escape(test['source'])}</h3>")
        body.append(f"<p>Residual RMS {test['residual_rms_a']:.4g} A.</p>")
        rows, colours = estimate_rows(test["parameters"], with_origin=False)
        body.append(doc.table(["quantity", "value", "+-", "unit", "relative", "determined"],
                              rows, colours, table_id=f"test-{kind}-values"))
        if test.get("notes"):
            body.append('<p class="note">' + doc.escape("; ".join(test["notes"])) + ".</p>")
        traces = files.traces.get(kind)
        if traces is None:
            missing.append(kind)
            continue
        n = traces["t"].size
        drawn = ("every sample drawn" if n <= max_points else
                 f"{n:,} samples drawn as the minimum and maximum of each bucket of "
                 f"{math.ceil(n / (max_points // 2))}, at their own times")
        body.append(f'<p class="note">{n:,} samples: {drawn}. Drag to zoom (both rows share '
                    "the time axis), double-click to reset.</p>")
        body.append(doc.figure_div(fit_figure(kind, traces, max_points), f"fit-plot-{k}"))
    if missing:
        body.append('<p class="note">Not drawn (no '
                    f"{doc.escape(fits_paths(motor_file)[1].name)}): the currents of "
                    + doc.escape(", ".join(missing)) + ".</p>")
    body += ["<h2>The motor file as written</h2>",
             '<pre id="motor-file">' + doc.escape(files.motor_text) + "</pre>"]
    folder = motor_file.parent
    stem = motor_file.stem
    names = [motor_file.name, *(f"{stem}-{t['kind']}.png" for t in d["tests"]),
             *(p.name for p in fits_paths(motor_file))]
    links = doc.file_links(folder, names)
    if links:
        body += ["<h2>Files of the identification</h2>", links]
    body.append('<p class="note">Rebuild this page: <code>imekf report '
                f"{doc.escape(motor_file.name)}</code>.</p>")
    return doc.page(title, body)


def write_identify_page(motor_file: str | Path, max_points: int = IDENTIFY_MAX_POINTS) -> Path:
    """Build ``MOTOR.html`` beside the motor file from the files there (atomically)."""
    motor_file = Path(motor_file)
    page = identify_page(read_identify_files(motor_file), motor_file, max_points)
    path = page_path(motor_file)
    atomic_write_text(path, page)
    return path
