"""Write a closed-loop run to a folder: traces, metrics, figures, and a terminal table."""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from pathlib import Path

from imekf.io.atomic import atomic_write_text
from imekf.io.tables import write_table
from imekf.motor.steady_state import consistency_report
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


def assumptions(scenario: Scenario, result: DriveResult) -> list[str]:
    """The values a run assumed, written from the resolved settings that made it.

    Lines for the terminal and the metrics file: the motor's mechanical values, timing
    and DC link, the sensors, the estimator (its filter model, Q, R and P0 as used), the
    flux reference, the speed reference and the loop bandwidths, then the motor file's
    consistency warnings (:func:`imekf.motor.steady_state.consistency_report`).
    """
    config = result.config
    motor = scenario.motor
    ekf = config.ekf
    T = config.sample_period
    q_step = ekf.with_changes(sample_period=T).process_noise_per_step
    inverter = (f"switched SVM inverter, {config.dead_time * 1e6:g} us dead time"
                if config.inverter == "switched" else "averaged SVM inverter")
    adc = ("no ADC quantisation" if config.adc_bits is None else
           f"{config.adc_bits}-bit current ADC over +-{config.adc_full_scale:.3g} A")
    model = {"zoh": "zero-order-hold", "euler": "the paper's forward-Euler"}[ekf.discretization]
    speed = scenario.speed_reference
    corners = ", ".join(f"{v:g} rpm at {t:g} s" for t, v in zip(speed.times, speed.values,
                                                               strict=True))
    lines = [
        "Assumed (the paper gives the motor's circuit and nameplate only; each is a setting):",
        f"  rotor inertia {motor.inertia:g} kg m^2, friction {motor.friction:g} N m s/rad "
        f"(motor {motor.name})",
        f"  sample/PWM period {T * 1e6:g} us, {config.dc_link_voltage:g} V DC link, {inverter}",
        f"  {adc}, {config.current_noise:g} A noise per phase, offsets "
        f"{config.adc_offset[0]:g}/{config.adc_offset[1]:g} A",
        f"  estimator {config.estimator} ({'sensorless' if config.sensorless else 'sensored'}), "
        f"fed the {config.estimator_voltage} voltage; EKF {model} model",
        f"       Q densities ({ekf.process_noise_current_density:.3g} A^2/s, "
        f"{ekf.process_noise_flux_density:.3g} Wb^2/s, "
        f"{ekf.process_noise_speed_density:.3g} (rad/s)^2/s), Q_k = q_c T per step = "
        f"diag({q_step[0]:.3g} A^2, {q_step[1]:.3g} Wb^2, {q_step[2]:.3g} (rad/s)^2), "
        f"R = {ekf.measurement_noise:.3g} A^2 per sample,",
        "       P0 = diag(" + ", ".join(f"{v:.3g}" for v in ekf.initial_covariance) + ")",
        f"  flux reference {config.flux_reference:.4g} Wb, ramp {config.flux_ramp_time:g} s, "
        f"magnetising until {config.magnetizing_time:g} s",
        f"  speed reference corners: {corners}",
        f"  current loops {config.current_bandwidth / (2 * math.pi):g} Hz, speed loop "
        f"{config.speed_bandwidth / (2 * math.pi):g} Hz, torque limit "
        f"{config.torque_limit:.3g} N m{'' if config.torque_limited else ' (off)'}, "
        f"current limit {config.current_limit:.3g} A",
        f"  speed PI {config.speed_controller} form, acceleration feed-forward "
        f"{'on' if config.acceleration_feedforward else 'off'}; breakdown limit "
        + (f"{config.breakdown_factor:g} x the breakdown slip" if config.breakdown_factor > 0
           else "off")
        + f"; field weakening {'on' if config.field_weakening else 'off'}; "
        f"{config.pwm_update} PWM update, carrier {config.resolved_carrier_frequency:g} Hz",
    ]
    warnings = consistency_report(motor).warnings
    lines += [f"Motor {motor.name}: {w}." for w in warnings]
    return lines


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
        "traces": write_table(out / "traces.csv", drive_traces(result)),
        "flux": plot_flux_steady(result, out / "flux_steady.png",
                                 title=f"{title}: estimated rotor flux, steady state"),
        "flux_with_truth": plot_flux_steady(result, out / "flux_steady_with_truth.png",
                                            with_truth=True,
                                            title=f"{title}: rotor flux, estimated and true"),
        "speed": plot_speed(result, out / "speed.png", with_truth=False, t_max=speed_plot_until,
                            title=f"{title}: estimated and measured speed"),
        "speed_with_truth": plot_speed(result, out / "speed_with_truth.png", with_truth=True,
                                       t_max=speed_plot_until,
                                       title=f"{title}: speed, estimated over true"),
        "overview": plot_overview(result, out / "overview.png", title=title),
    }
    document = {
        "metrics": metrics,
        "diverged": result.diverged,
        "divergence_message": result.divergence_message,
        "settings": scenario_settings(scenario, result),
        "trace_columns": TRACE_UNITS,
    }
    if extra:
        document.update(extra)
    files["metrics"] = out / "metrics.json"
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
