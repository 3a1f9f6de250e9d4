"""Write a closed-loop run to a folder: traces, metrics, figures, and a terminal table."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

from imekf.estimators.registry import estimator_spec
from imekf.io.atomic import FileSet
from imekf.io.tables import write_table
from imekf.metrics.drive import (
    METRIC_LABELS,
    drive_metrics,
    window_metrics,
    window_slice,
    windows,
)
from imekf.metrics.extra_states import extra_states
from imekf.metrics.failure import failure_message
from imekf.motor.steady_state import consistency_report
from imekf.reports.drive_report import (
    drive_log,
    drive_mode,
    drive_traces,
    plot_extra_states,
    plot_flux_steady,
    plot_overview,
    plot_speed,
    trace_units,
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
        "model_motor": scenario.model.name,
        "plant_scaling": dict(scenario.plant_scaling),
        "duration_s": scenario.duration,
        "steady_window_s": scenario.steady_window,
        "windows_s": {w.name: [w.start, w.stop] for w in scenario.windows},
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
    ekf = config.estimator.ekf
    inv, sens, ctl, lim = config.inverter, config.sensing, config.controller, config.limits
    T = config.sample_period
    q_step = ekf.with_changes(sample_period=T).process_noise_per_step
    inverter = ("averaged SVM inverter" if inv.model == "averaged" else
                f"{inv.model} SVM inverter, {inv.dead_time * 1e6:g} us dead time")
    adc = ("no ADC quantisation" if sens.adc_bits is None else
           f"{sens.adc_bits}-bit current ADC over +-{sens.adc_full_scale:.3g} A")
    model = {"zoh": "zero-order-hold", "euler": "the paper's forward-Euler"}[ekf.discretization]
    speed = scenario.speed_reference
    corners = ", ".join(f"{v:g} rpm at {t:g} s" for t, v in zip(speed.times, speed.values,
                                                               strict=True))
    lines = [
        "Assumed (the paper gives the motor's circuit and nameplate only; each is a setting):",
        f"  rotor inertia {motor.inertia:g} kg m^2, friction {motor.friction:g} N m s/rad "
        f"(motor {motor.name})"
        + ("" if scenario.model_motor is None else
           f"; the controller and the estimator know motor {scenario.model.name}"),
        f"  sample/PWM period {T * 1e6:g} us, {inv.dc_link_voltage:g} V DC link, {inverter}",
        f"  {adc}, {sens.current_noise:g} A noise per phase, offsets "
        f"{sens.adc_offset[0]:g}/{sens.adc_offset[1]:g} A",
        f"  estimator {drive_mode(config, result.estimator_name)}, fed the "
        f"{sens.estimator_voltage} voltage; EKF "
        f"{model} model",
        f"       Q densities ({ekf.process_noise_current_density:.3g} A^2/s, "
        f"{ekf.process_noise_flux_density:.3g} Wb^2/s, "
        f"{ekf.process_noise_speed_density:.3g} (rad/s)^2/s), Q_k = q_c T per step = "
        f"diag({q_step[0]:.3g} A^2, {q_step[1]:.3g} Wb^2, {q_step[2]:.3g} (rad/s)^2), "
        f"R = {ekf.measurement_noise:.3g} A^2 per sample,",
        "       P0 = diag(" + ", ".join(f"{v:.3g}" for v in ekf.initial_covariance) + "); "
        + (f"speed Q follows the commanded acceleration (ramp lag budget "
           f"{ekf.ramp_lag_budget_rpm:g} rpm)" if ekf.speed_noise_follows_acceleration
           else "speed Q constant"),
        f"  flux reference {ctl.flux_reference:.4g} Wb, ramp {ctl.flux_ramp_time:g} s, "
        f"magnetising until {ctl.magnetizing_time:g} s",
        f"  speed reference corners: {corners}",
        f"  current loops {ctl.current_bandwidth / (2 * math.pi):g} Hz, speed loop "
        + (f"{ctl.speed_bandwidth / (2 * math.pi):g} Hz" if ctl.speed_kp is None else
           f"k_p {ctl.speed_kp:.4g} N m s/rad, k_i {ctl.speed_ki:.4g} N m/rad")
        + f", torque limit "
        f"{lim.torque_limit:.3g} N m{'' if lim.torque_limited else ' (off)'}, "
        f"current limit {lim.current_limit:.3g} A",
        f"  speed PI {ctl.speed_controller} form, acceleration feed-forward "
        f"{'on' if ctl.acceleration_feedforward else 'off'}; breakdown limit "
        + (f"{lim.breakdown_factor:g} x the breakdown slip" if lim.breakdown_factor > 0
           else "off")
        + f"; field weakening {'on' if ctl.field_weakening else 'off'}; "
        f"{inv.pwm_update} PWM update, carrier {config.resolved_carrier_frequency:g} Hz",
    ]
    warnings = consistency_report(motor).warnings
    lines += [f"Motor {motor.name}: {w}." for w in warnings]
    return lines


@dataclass(frozen=True)
class Limit:
    """An acceptance limit on one metric: ``lower <= value <= upper`` (either may be None).

    Attributes
    ----------
    text : str
        How the page and the terminal show it, e.g. ``"< 1 %"``.
    lower, upper : float or None
        Bounds, in the metric's unit.
    """

    text: str
    lower: float | None = None
    upper: float | None = None

    def __post_init__(self) -> None:
        if self.lower is None and self.upper is None:
            raise ValueError(f"limit {self.text!r} needs a lower or an upper bound")

    def met(self, value: float) -> bool:
        """True when ``value`` is finite and within the bounds."""
        if not math.isfinite(value):
            return False
        return (self.lower is None or value >= self.lower) and \
            (self.upper is None or value <= self.upper)

    def __call__(self, value: float) -> tuple[str, bool]:
        return self.text, self.met(value)


# The paper's figures (Fig. 3) set no numeric targets; these are the project's
# acceptance limits for the reproduction (docs/drive.md, "The paper's experiment").
REPRODUCE_LIMITS = {
    "flux_magnitude_ripple_percent": Limit("< 1 %", upper=1.0),
    "flux_phase_shift_deg": Limit("90 +- 1 deg", lower=89.0, upper=91.0),
    "flux_estimation_error_percent": Limit("< 2 %", upper=2.0),
    "speed_error_rms_rpm_steady": Limit("< 3 rpm", upper=3.0),
    "speed_error_max_rpm_startup": Limit("< 30 rpm", upper=30.0),
}
"""Acceptance limits of ``imekf reproduce`` (metric key to :class:`Limit`)."""


def limits_document(metrics: dict, limits: dict[str, Limit]) -> dict:
    """The limits and whether each is met, for ``metrics.json`` and the page."""
    return {key: {"text": limit.text, "lower": limit.lower, "upper": limit.upper,
                  "met": limit.met(metrics[key])}
            for key, limit in limits.items() if key in metrics}


RUN_FILES = {
    "traces": "traces.csv", "log": "log.csv", "flux": "flux_steady.png",
    "flux_with_truth": "flux_steady_with_truth.png", "speed": "speed.png",
    "speed_with_truth": "speed_with_truth.png", "overview": "overview.png",
    "extra_states": "extra_states.png", "metrics": "metrics.json", "report": "report.html",
}
"""The files :func:`write_run` writes into a run folder (label: name);
``extra_states.png`` only for an estimator with extra states. ``log.csv`` is what the
drive's processor saw (:func:`~imekf.reports.drive_report.drive_log`), for ``imekf
estimate`` and ``imekf tune --log``."""


def figure_title(scenario: Scenario, result: DriveResult) -> str:
    """``scenario: motor, sensorless (estimator)``: what the figures of a run say ran
    (:func:`~imekf.reports.drive_report.drive_mode`)."""
    return (f"{scenario.name}: {scenario.motor.name}, "
            f"{drive_mode(result.config, result.estimator_name)}")


def estimator_document(result: DriveResult) -> dict:
    """What ran, for ``metrics.json`` and the page (from the estimator's spec): ``name``,
    ``description``, ``reads_measured_speed`` (it needs the true speed: no sensorless
    result) and ``mode`` (:func:`~imekf.reports.drive_report.drive_mode`)."""
    spec = estimator_spec(result.config.estimator.name)
    description = spec.description
    if result.exported_c is not None:
        description = f"{description}, run as its exported C ({result.exported_c})"
    return {"name": result.estimator_name, "description": description,
            "reads_measured_speed": spec.needs_true_speed,
            "mode": drive_mode(result.config, result.estimator_name)}


def run_extra_states(scenario: Scenario, result: DriveResult) -> dict:
    """The extra states of a run by key (:func:`imekf.metrics.extra_states.extra_states`
    without the key): over the steady window, or the last row of a run that stopped."""
    if result.diverged or not len(result.time):
        window = slice(max(len(result.time) - 1, 0), None)
    else:
        window = windows(result, scenario.steady_window)[1]
    rated = scenario.motor.rated_torque if scenario.motor.has_nameplate else None
    return {e.pop("key"): e for e in extra_states(result, scenario.plant_motor, window,
                                                  rated)}


def run_window_metrics(scenario: Scenario, result: DriveResult) -> dict[str, dict]:
    """The metrics of each of the scenario's windows by name
    (:func:`imekf.metrics.drive.window_metrics`), with its ``start_s`` and ``stop_s``."""
    return {w.name: {"start_s": w.start, "stop_s": w.stop,
                     **window_metrics(result, window_slice(result, w.start, w.stop))}
            for w in scenario.windows}


def run_failure_message(scenario: Scenario, result: DriveResult) -> str | None:
    """:func:`imekf.metrics.failure.failure_message` of a scenario's run: what failed the
    reference and its likely causes from the scenario's settings; None if nothing did."""
    return failure_message(result, scenario.plant_motor, scenario.model,
                           scenario.plant_initial_speed_rpm)


def _write_logs(written, out: Path, result: DriveResult, log_formats: dict,
                files: dict) -> None:
    """The logs of ``log_formats`` (see :func:`write_run`) into the file set."""
    from imekf.logs.log_format import log_format_toml, logged_values
    from imekf.reports.drive_report import drive_log_quantities

    quantities = drive_log_quantities(result)
    for name, (fmt, wanted) in log_formats.items():
        path = out / f"log-{name}.csv"
        with written.writing(path) as temp:
            write_table(temp, logged_values({q: quantities[q] for q in wanted}, fmt))
        files[f"log {name}"] = path
        if fmt.channels:
            table = out / f"log-{name}.toml"
            written.write_text(table, log_format_toml(
                fmt, f"imekf estimate {path.name} --log-format {table.name} ..."))
            files[f"log {name} format"] = table


def write_run(scenario: Scenario, result: DriveResult, out_dir: str | Path,
              extra: dict | None = None, speed_plot_until: float | None = None,
              limits: dict[str, Limit] | None = None, html: bool = True,
              replace_folder: bool = False, log_formats: dict | None = None,
              figures: bool = True) -> dict:
    """Write ``traces.csv``, ``log.csv``, ``metrics.json``, the figures and ``report.html``
    of a run.

    The traces, figures and metrics are written together (all or none, see
    :class:`~imekf.io.atomic.FileSet`); the page, built from them, follows (a page
    that could not be written is rebuilt by ``imekf report``).

    Parameters
    ----------
    limits : dict of str to Limit, optional
        Acceptance limits, written with their verdicts to ``metrics.json``.
    html : bool
        Write the interactive page ``report.html`` (see docs/reports.md).
    replace_folder : bool
        The folder is the run's alone: an earlier folder there is replaced whole
        (:meth:`imekf.io.atomic.FileSet.folder`); else the run's files are replaced
        and other files kept.
    log_formats : dict, optional
        More logs to write beside ``log.csv``: ``{name: (LogFormat, quantities)}``
        (:func:`~imekf.reports.drive_report.simulated_log_format`), each as
        ``log-NAME.csv`` of those quantities, with ``log-NAME.toml``, the ``[log]`` table
        that reads it, when its format maps a column.
    figures : bool
        Draw the PNG figures (``flux``, ``speed``, ``overview``, ... of
        :data:`RUN_FILES`); without them the files are the traces, logs and metrics.

    Returns
    -------
    dict
        ``{"metrics": {...}, "files": {label: path}, "extra_states": {key: {...}},
        "failure_message": str or None, "windows": {name: {...}}}`` (the last three as
        ``metrics.json`` holds them: :func:`run_extra_states`, :func:`run_failure_message`,
        :func:`run_window_metrics`; no windows: empty).
    """
    from imekf.metrics.compare import cell_metrics

    out = Path(out_dir)
    metrics = drive_metrics(result, scenario.steady_window)
    title = figure_title(scenario, result)
    plant = scenario.plant_motor
    columns = drive_traces(result, plant_motor=plant)
    plots = {
        "flux": lambda path: plot_flux_steady(
            result, path, title=f"{title}: estimated rotor flux, steady state"),
        "flux_with_truth": lambda path: plot_flux_steady(
            result, path, with_truth=True, title=f"{title}: rotor flux, estimated and true"),
        "speed": lambda path: plot_speed(
            result, path, with_truth=False, t_max=speed_plot_until,
            title=f"{title}: estimated and measured speed"),
        "speed_with_truth": lambda path: plot_speed(
            result, path, with_truth=True, t_max=speed_plot_until,
            title=f"{title}: speed, estimated over true"),
        "overview": lambda path: plot_overview(result, path, title=title),
    }
    if result.extra_states:
        plots["extra_states"] = lambda path: plot_extra_states(
            result, path, plant, title=f"{title}: extra states, estimated and true")
    plots = plots if figures else {}
    document = {
        "metrics": metrics,
        "estimator": estimator_document(result),
        "diverged": result.diverged,
        "divergence_message": result.divergence_message,
        "fault": result.fault,
        "verdict": result.verdict,
        "runaway": result.runaway,
        "failed_reference": result.failed_reference,
        "final_speed_error_rpm": result.final_speed_error_rpm,
        "runaway_limit_rpm": result.runaway_limit_rpm,
        "failure_message": run_failure_message(scenario, result),
        "settings": scenario_settings(scenario, result),
        "trace_columns": trace_units(result, plant),
        "extra_states": run_extra_states(scenario, result),
    }
    if scenario.windows:
        document["windows"] = run_window_metrics(scenario, result)
    if limits:
        document["limits"] = limits_document(metrics, limits)
    if scenario.motor.has_nameplate:  # the verdict's bands are shares of rated speed
        cell = cell_metrics(scenario, result.config.estimator.name, result)
        document["assessment"] = {"verdict": cell["verdict"], "rule": ASSESSMENT_RULE}
    else:
        document["assessment"] = {"verdict": "n/a",
                                  "rule": "no verdict: the motor file has no nameplate, and "
                                          "the verdict's bands are shares of rated speed"}
    if extra:
        document.update(extra)
    document = _jsonable(document)
    files = {label: out / RUN_FILES[label] for label in ("traces", "log", *plots, "metrics")}
    with FileSet() as written:  # all the run's files, or none of them
        written.folder(out, replace=replace_folder)
        with written.writing(files["traces"]) as temp:
            write_table(temp, columns)
        with written.writing(files["log"]) as temp:
            write_table(temp, drive_log(result))
        if log_formats:
            _write_logs(written, out, result, log_formats, files)
        for label, plot in plots.items():
            with written.writing(files[label]) as temp:
                plot(temp)
        written.write_text(files["metrics"], json.dumps(document, indent=2, default=str))
    if html:  # the page lists the folder's files, so it comes once they are in place
        from imekf.reports.html import page_after_results
        from imekf.reports.html.run_page import write_run_page

        files["report"] = page_after_results(out, lambda: write_run_page(out, columns,
                                                                         document))
    return {"metrics": metrics, "files": files, "extra_states": document["extra_states"],
            "failure_message": document["failure_message"],
            "windows": document.get("windows", {})}


ASSESSMENT_RULE = ("ok: steady-state speed error and tracking within 1 % of rated speed (at "
                   "low speed 10 % of the speed, never tighter than 0.2 % of rated), flux "
                   "angle error RMS within 5 deg; biased: within 5 % and 30 deg; failed: "
                   "worse; diverged: the run stopped (reports/compare_report.py: verdict).")
"""The verdict rule, as the page states it."""



def extra_states_text(extra_states: dict) -> str:
    """The estimator's extra states (:func:`run_extra_states`): the final value (steady
    mean, or the last value of a run that stopped), the truth and the error, a line each."""
    lines = []
    for e in extra_states.values():
        start, end = e["window_s"] or (math.nan, math.nan)
        over = "steady mean" if end > start else f"at t = {end:.4g} s"
        final = "n/a" if e["final"] is None else f"{e['final']:.4g}"
        line = f"  {'estimated ' + e['symbol'] + ' (' + over + ')':46} {final:>10} " \
               f"{e['unit']:4}"
        if e["truth"] is not None and e["error"] is not None:
            line += f"  true {e['truth']:.4g} {e['unit']}, error {e['error']:+.2f} " \
                    f"{e['error_unit']}"
        lines.append(line)
    return "\n".join(lines)


WINDOW_COLUMNS = ("speed_error_rms_rpm", "speed_error_max_rpm", "speed_tracking_error_rpm",
                  "flux_angle_error_deg")
"""The numbers of each window that ``imekf simulate`` prints (metrics.json has them all)."""


def windows_table(windows: dict) -> str:
    """The scenario's windows (:func:`run_window_metrics`, as metrics.json holds them: a
    number of an empty window is None) as an aligned table of :data:`WINDOW_COLUMNS`."""
    heads = ("speed err RMS", "max", "tracking", "flux angle RMS")
    lines = [f"  {'window':20} {'from - to (s)':>15} " + " ".join(f"{h:>14}" for h in heads),
             f"  {'':20} {'':>15} " + " ".join(f"{u:>14}" for u in ("rpm", "rpm", "rpm", "deg"))]
    for name, numbers in windows.items():
        cells = ("-" if numbers[key] is None else f"{numbers[key]:.3f}"
                 for key in WINDOW_COLUMNS)
        span = f"{numbers['start_s']:g} - {numbers['stop_s']:g}"
        lines.append(f"  {name:20} {span:>15} " + " ".join(f"{c:>14}" for c in cells))
    return "\n".join(lines)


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
