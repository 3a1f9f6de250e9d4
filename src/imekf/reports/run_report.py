"""Write a closed-loop run to a folder: traces, metrics, figures, and a terminal table."""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from pathlib import Path

from imekf.io.atomic import atomic_write_text
from imekf.io.tables import write_table
from imekf.reports.drive_report import (
    TRACE_UNITS,
    drive_metrics,
    drive_traces,
    plot_flux_steady,
    plot_overview,
    plot_speed,
)
from imekf.scenarios.scenario import Scenario
from imekf.simulation.drive import DriveResult


def _jsonable(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def scenario_settings(scenario: Scenario, result: DriveResult) -> dict:
    """The settings that made a run, for the metrics file."""
    drive = asdict(result.config)
    return {
        "scenario": scenario.name,
        "description": scenario.description,
        "motor": scenario.motor.name,
        "plant_scaling": dict(scenario.plant_scaling),
        "duration_s": scenario.duration,
        "steady_window_s": scenario.steady_window,
        "speed_reference_rpm": {"times": list(scenario.speed_reference.times),
                                "values": list(scenario.speed_reference.values)},
        "load_torque_nm": {"times": list(scenario.load_torque.times),
                           "values": list(scenario.load_torque.values)},
        "drive": drive,
    }


RUN_FILES = {
    "traces": "traces.csv", "flux": "flux_steady.png",
    "flux_with_truth": "flux_steady_with_truth.png", "speed": "speed.png",
    "speed_with_truth": "speed_with_truth.png", "overview": "overview.png",
    "metrics": "metrics.json",
}
"""The files :func:`write_run` writes into a run folder (label: name)."""


def write_run(scenario: Scenario, result: DriveResult, out_dir: str | Path,
              extra: dict | None = None, speed_plot_until: float | None = None) -> dict:
    """Write ``traces.csv``, ``metrics.json`` and the figures of a run into ``out_dir``.

    Returns
    -------
    dict
        ``{"metrics": {...}, "files": {label: path}}``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    metrics = drive_metrics(result, scenario.steady_window)
    title = f"{scenario.name}: {scenario.motor.name}, " + (
        "sensorless (EKF)" if result.config.sensorless else "sensored")
    files = {
        "traces": write_table(out / RUN_FILES["traces"], drive_traces(result)),
        "flux": plot_flux_steady(result, out / RUN_FILES["flux"],
                                 title=f"{title}: estimated rotor flux, steady state"),
        "flux_with_truth": plot_flux_steady(result, out / RUN_FILES["flux_with_truth"],
                                            with_truth=True,
                                            title=f"{title}: rotor flux, estimated and true"),
        "speed": plot_speed(result, out / RUN_FILES["speed"], with_truth=False,
                            t_max=speed_plot_until,
                            title=f"{title}: estimated and measured speed"),
        "speed_with_truth": plot_speed(result, out / RUN_FILES["speed_with_truth"], with_truth=True,
                                       t_max=speed_plot_until,
                                       title=f"{title}: speed, estimated over true"),
        "overview": plot_overview(result, out / RUN_FILES["overview"], title=title),
    }
    document = {
        "metrics": metrics,
        "diverged": result.diverged,
        "divergence_message": result.divergence_message,
        "verdict": result.verdict,
        "runaway": result.runaway,
        "failed_reference": result.failed_reference,
        "final_speed_error_rpm": result.final_speed_error_rpm,
        "runaway_limit_rpm": result.runaway_limit_rpm,
        "runaway_message": result.runaway_message,
        "settings": scenario_settings(scenario, result),
        "trace_columns": TRACE_UNITS,
    }
    if extra:
        document.update(extra)
    files["metrics"] = out / RUN_FILES["metrics"]
    atomic_write_text(files["metrics"], json.dumps(_jsonable(document), indent=2, default=str))
    return {"metrics": metrics, "files": files}


METRIC_LABELS = {
    "flux_magnitude_ripple_percent": ("flux magnitude ripple (peak-peak / mean)", "%"),
    "flux_phase_shift_deg": ("psi_alpha to psi_beta phase shift", "deg"),
    "flux_estimation_error_percent": ("flux estimation error (RMS vector / |psi|)", "%"),
    "flux_angle_error_deg": ("flux angle error (RMS)", "deg"),
    "speed_error_rms_rpm_startup": ("speed estimation error RMS, start-up", "rpm"),
    "speed_error_max_rpm_startup": ("speed estimation error max, start-up", "rpm"),
    "speed_error_rms_rpm_steady": ("speed estimation error RMS, steady state", "rpm"),
    "steady_speed_rpm": ("steady-state speed (true)", "rpm"),
}


def metrics_table(metrics: dict, limits: dict | None = None) -> str:
    """The main metrics as an aligned table; ``limits`` adds a pass/fail column."""
    lines = []
    for key, (label, unit) in METRIC_LABELS.items():
        value = metrics[key]
        line = f"  {label:46} {value:10.3f} {unit:4}"
        if limits and key in limits:
            text, ok = limits[key](value)
            line += f"  {text:16} {'ok' if ok else 'NOT MET'}"
        lines.append(line)
    return "\n".join(lines)
