"""The page of ``imekf estimate --plot``: the estimates over a logged record.

Written next to the figure (``FIG.html`` beside ``FIG.png``) from the estimator's
result, the record's measured currents and speed, and the settings.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict
from pathlib import Path

import numpy as np

from imekf.estimators.ekf import EstimateResult
from imekf.io.atomic import atomic_write_text
from imekf.reports.estimate_report import estimate_extras
from imekf.reports.html import document as doc
from imekf.reports.html.envelope import DEFAULT_MAX_POINTS
from imekf.reports.html.run_page import (
    ERROR,
    ESTIMATED,
    RUN_PANELS,
    TRUE,
    Panel,
    Trace,
    linked_figure,
    panel_data,
)

ESTIMATE_PANELS = (
    Panel("speed", "rpm", (
        Trace("measured", "speed_rpm", TRUE),
        Trace("estimated", "speed_rpm_hat", ESTIMATED))),
    Panel("speed error, estimated - measured", "rpm", (
        Trace("estimated - measured", ("diff", "speed_rpm_hat", "speed_rpm"), ERROR),)),
    Panel("estimated rotor flux magnitude", "Wb", (
        Trace("estimated |psi_r|", "psi_magnitude_hat", ESTIMATED),)),
    Panel("estimated rotor flux alpha, beta", "Wb", (
        Trace("psi_alpha", "psi_alpha_hat", {"color": "#1f77b4", "width": 1.0}),
        Trace("psi_beta", "psi_beta_hat", {"color": "#ff7f0e", "width": 1.0}))),
    Panel("stator current alpha", "A", (
        Trace("measured i_alpha", "i_alpha", TRUE),
        Trace("estimated i_alpha", "i_alpha_hat", ESTIMATED))),
    Panel("innovation (measured - predicted current)", "A", (
        Trace("alpha", "innovation_alpha", {"color": "#1f77b4", "width": 1.0}),
        Trace("beta", "innovation_beta", {"color": "#ff7f0e", "width": 1.0}))),
    RUN_PANELS[-1],
)
"""The linked rows of an estimate page (then :func:`extra_state_panels`)."""


def extra_state_panels(result: EstimateResult) -> tuple[Panel, ...]:
    """A row per extra state of the estimator (its ``<ExtraState.column>_hat`` column of
    :func:`estimate_record`), from its descriptors."""
    return tuple(Panel(f"{extra.symbol}: estimated by {result.estimator}", extra.unit, (
        Trace(f"estimated {extra.symbol}", f"{extra.column}_hat", ESTIMATED),))
        for extra, _ in estimate_extras(result))


def estimate_record(result: EstimateResult, measured_current: np.ndarray,
                    measured_rpm: np.ndarray | None) -> dict[str, np.ndarray]:
    """The columns the estimate page draws (s, rpm, Wb, A, covariance diagonal, then the
    extra states as ``<ExtraState.column>_hat``, their units)."""
    columns = {
        "t": result.time,
        "speed_rpm_hat": result.speed_rpm,
        "psi_magnitude_hat": result.flux_magnitude,
        "psi_alpha_hat": result.rotor_flux[:, 0],
        "psi_beta_hat": result.rotor_flux[:, 1],
        "i_alpha": np.asarray(measured_current)[:, 0],
        "i_alpha_hat": result.stator_current[:, 0],
        "innovation_alpha": result.innovation[:, 0],
        "innovation_beta": result.innovation[:, 1],
    }
    for k, name in enumerate(("p_i_alpha", "p_i_beta", "p_psi_alpha", "p_psi_beta",
                              "p_omega")):
        columns[name] = result.covariance_diagonal[:, k]
    if measured_rpm is not None:
        columns["speed_rpm"] = np.asarray(measured_rpm, dtype=np.float64)
    for extra, values in estimate_extras(result):
        columns[f"{extra.column}_hat"] = values
    return columns


def estimate_page(columns: Mapping[str, np.ndarray], settings: Mapping, summary: str,
                  title: str, max_points: int = DEFAULT_MAX_POINTS,
                  extra_panels: tuple[Panel, ...] = ()) -> str:
    """The HTML of an estimate page: :data:`ESTIMATE_PANELS`, then ``extra_panels``."""
    data = panel_data(columns, ESTIMATE_PANELS + tuple(extra_panels), max_points)
    body = [f"<h1>{doc.escape(title)}</h1>",
            "<h2>Summary</h2>", "<pre id=\"summary\">" + doc.escape(summary) + "</pre>",
            "<h2>Traces</h2>",
            '<p class="note">Drag to zoom (all rows share the time axis), double-click to '
            'reset. <b>Decimation:</b> <span id="decimation">'
            f'{doc.escape(data["decimation"].describe())}</span> Full resolution: the '
            "estimates file.</p>"]
    if data["missing"]:
        body.append('<p class="note">Not in this record: ' + doc.escape(
            "; ".join(data["missing"])) + ".</p>")
    body += [doc.figure_div(linked_figure(data), "traces-plot"),
             "<h2>Settings</h2>", doc.settings_table(settings)]
    return doc.page(title, body)


def write_estimate_page(path: str | Path, result: EstimateResult, measured_current: np.ndarray,
                        measured_rpm: np.ndarray | None, settings: Mapping, summary: str,
                        title: str) -> Path:
    """Write the estimate page to ``path`` (atomically) and return it."""
    path = Path(path)
    settings = dict(settings)
    settings.setdefault("estimator", result.estimator)
    settings["ekf"] = asdict(result.config)
    columns = estimate_record(result, measured_current, measured_rpm)
    atomic_write_text(path, estimate_page(columns, settings, summary, title,
                                          extra_panels=extra_state_panels(result)))
    return path
