"""Sub-commands beyond ``motor``: each parses, calls the library, reports."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from imekf.cli.argtypes import (
    HelpFormatter,
    int_in,
    non_negative,
    positive_int,
    positive_seconds,
)
from imekf.cli.progress import Progress
from imekf.errors import ImekfError
from imekf.inverter.config import INVERTER_MODELS


class ListsAsWritten(HelpFormatter):
    """Help whose paragraphs are wrapped and whose text with line breaks (the list of
    estimators, :func:`estimators_text`) is kept as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if "\n" in text:
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


def _file_input(ref) -> str | None:
    """``ref`` when it names an existing file (an input to protect), else None (a preset)."""
    return str(ref) if ref is not None and Path(str(ref)).exists() else None


ESTIMATE_CSV_DIGITS = 8
"""Significant digits of each estimated column in a CSV estimate file, at the column's
largest magnitude within each batch of rows written
(:func:`imekf.reports.estimate_report.rounded_columns`), ``imekf estimate --digits``.
Relative resolution 1e-7 of the peak: a hundred to ten thousand times below the
estimates' own uncertainty (speed errors of about 1 rpm in 1500, flux errors of 0.1 to
1 %); half the text of the 17 digits of a float64, and the write phase 2.8 times
faster (0.30 against 0.84 s for 1.25 M rows; docs/performance.md, "imekf estimate").
The time column is written exactly; Parquet files hold the float64 values unrounded."""


def _warm_up_in_a_thread(motor, args: argparse.Namespace):
    """``while_opening`` of :func:`imekf.replay.estimate_log`: a thread that loads the
    precompiled library of ``imekf estimate`` (building it on the first run:
    :func:`imekf.cli.first_run.use_estimate_library`) and compiles (or loads from the
    cache) the loops it does not hold on a few synthetic samples, saying so on a first run
    (:func:`imekf.cli.first_run.compile_first`), while the log is opened; its ``join``."""
    import threading

    import numpy as np

    from imekf.cli.first_run import (
        WARM_UP_ROWS,
        compile_first,
        estimate_dispatchers,
        use_estimate_library,
    )
    from imekf.estimators.record import run_estimator
    from imekf.io import _csv_format

    def start(config):
        angle = np.arange(WARM_UP_ROWS) * 0.03
        voltage = 100.0 * np.column_stack((np.cos(angle), np.sin(angle)))
        current = np.roll(voltage, 1, axis=0) / 50.0

        def warm_up(precompiled: bool) -> None:
            if not precompiled:
                _csv_format.warm_up()
            run_estimator(motor, voltage, current, args.estimator, config)

        def load() -> None:
            precompiled = use_estimate_library()  # a wait is said, --no-progress or not
            if precompiled and args.estimator == "ekf":
                return  # nothing just in time to load
            # [record loop, formatter...]: with the library, only the record loop is left
            dispatchers = estimate_dispatchers(args.estimator)[:1 if precompiled else None]
            key = f"estimate-{args.estimator}{'-with-library' if precompiled else ''}"
            compile_first("estimate", key, lambda: warm_up(precompiled), dispatchers)

        thread = threading.Thread(target=load, name="imekf-warm-up")
        thread.start()
        return thread.join

    return start


def _cmd_estimate(args: argparse.Namespace) -> int:
    from imekf.estimators.config_file import read_ekf_config
    from imekf.estimators.ekf import EkfConfig
    from imekf.io.output_paths import Outputs
    from imekf.io.tables import TABLE_SUFFIXES
    from imekf.motor.motor_file import load_motor
    from imekf.replay import estimate_log
    from imekf.reports.estimate_report import plot_estimate

    outputs = Outputs([args.input, _file_input(args.motor), args.config, args.log_format])
    out = outputs.file(args.out, "--out", TABLE_SUFFIXES)
    plot = None
    if args.plot:  # matplotlib is loaded only when a figure is asked for
        from imekf.reports.plotting import FIGURE_SUFFIXES

        plot = outputs.file(args.plot, "--plot", FIGURE_SUFFIXES)
    page = (outputs.file(plot.with_suffix(".html"), "--plot (its page)", (".html",))
            if plot is not None and args.html else None)
    motor = load_motor(args.motor)
    config = read_ekf_config(args.config) if args.config else EkfConfig()
    log_format = None
    if args.log_format:
        from imekf.logs.log_format import read_log_format

        log_format = read_log_format(args.log_format)
    errors = {key: getattr(args, key) for key in VOLTAGE_ERROR_FLAGS
              if getattr(args, key) is not None}
    digits = args.digits if out.suffix.lower() == ".csv" else None  # Parquet: float64 as is
    run = estimate_log(
        args.input, out, motor, args.estimator, config, sample_period=args.sample_period,
        voltage_timing=args.voltage_timing, time_unit=args.time_unit,
        digits=None if digits == 17 else digits, keep=plot is not None,
        progress=Progress("estimate") if args.progress else None,
        config_source=f"{args.config} [ekf]" if args.config else None,
        while_opening=_warm_up_in_a_thread(motor, args), log_format=log_format,
        voltage_errors=errors, time_tolerance=args.time_tolerance)
    for line in run.notes:
        print(line, file=sys.stderr)
    print(f"estimator {args.estimator}; motor {motor.name}; log {run.source}")
    print(run.summary)
    print(f"estimates: {out}")
    if plot is not None:
        title = f"{Path(args.input).name}, motor {motor.name}, estimator {args.estimator}"
        try:
            fig = plot_estimate(run.result, plot, run.measured_speed_rpm, title=title)
        except (ImekfError, OSError) as exc:
            text = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            raise ImekfError(f"--plot {plot}: {text} (the estimates {out} were written "
                             "and are kept)") from None
        print(f"plot: {fig}")
        if args.html:
            from imekf.reports.html.estimate_page import write_estimate_page

            page = write_estimate_page(
                page, run.result, run.stator_current, run.measured_speed_rpm,
                {"log": str(args.input), "motor": motor.name, "estimates": str(out),
                 "voltage_timing": args.voltage_timing},
                run.summary, title)
            print(f"page: {page}")
    return 0


VOLTAGE_ERROR_FLAGS = {
    "dead_time": ("--dead-time", "S", "dead time of the inverter, s: taken out of the "
                  "voltage of logged duty cycles, u_dc T_d / T sign(i) per switching leg"),
    "current_sign_band": ("--current-sign-band", "A", "linear zone of the current sign of "
                          "the reconstruction, A (default 0.1, the closed loop's)"),
    "threshold_voltage": ("--threshold-voltage", "V", "device threshold voltage, V: "
                          "u_th sign(i) per phase"),
    "on_state_resistance": ("--on-state-resistance", "OHM", "device on-state resistance, "
                            "ohm: r_on i per phase"),
}
"""The flags of ``imekf estimate`` for the reconstruction of a duty-cycle log
(:class:`imekf.inverter.reconstruction.VoltageErrors`, keys of the ``[log]`` table)."""


def _add_no_html(p) -> None:
    p.add_argument("--no-html", dest="html", action="store_false",
                   help="do not write the interactive page report.html")


def _add_no_figures(p) -> None:
    p.add_argument("--no-figures", dest="figures", action="store_false",
                   help="do not draw the PNG figures (about 3 s a run; the traces, "
                        "metrics and page are written as ever)")


def register(sub) -> None:
    """Add the sub-command parsers to ``sub`` (an argparse sub-parsers action)."""
    p = sub.add_parser(
        "estimate",
        help="run the speed and flux EKF (or another estimator) over a log of stator "
             "voltages and currents",
        description=(
            "Run the EKF (or --estimator) over a CSV or Parquet log with columns t and either "
            "a voltage (u_alpha,u_beta or u_a,u_b,u_c, V, or duty cycles d_a,d_b,d_c "
            "0..1 with u_dc, V) and a current (i_alpha,i_beta or i_a,i_b,i_c or two "
            "phases i_a,i_b, A), optionally speed_rpm (measured, for comparison); other "
            "names, scales, per-unit and ADC counts by --log-format. Row k: currents "
            "sampled at t_k, voltage applied from t_k to t_k+1 (see --voltage-timing)."
        ),
        epilog=lambda: estimators_text("estimate"),
        formatter_class=ListsAsWritten,
    )
    p.add_argument("input", help="log file (.csv, .csv.gz, .parquet)")
    p.add_argument("--motor", required=True, help="motor preset name or .toml file")
    p.add_argument("--out", required=True, help="estimates to write (.csv or .parquet)")
    p.add_argument("--plot", metavar="FIG.png", help="plot estimated vs measured speed and flux")
    p.add_argument("--config", metavar="EKF.toml", help="EKF settings ([ekf] table)")
    p.add_argument("--estimator", default="ekf", metavar="NAME",
                   help="a sensorless estimator (default ekf, the paper's; listed below)")
    p.add_argument("--sample-period", type=positive_seconds, metavar="S",
                   help="expected sample period in s (checked against the time column; "
                        "an [ekf] sample_period of --config is checked the same way)")
    p.add_argument("--time-unit", choices=["auto", "s", "ms", "us", "ns"], default="auto",
                   help="unit of the time column; auto (default): s, or ms/us/ns for UNIX "
                        "epoch time stamps recognised by their size (the unit assumed is "
                        "printed)")
    p.add_argument("--voltage-timing", choices=["applied-from", "applied-until"],
                   default="applied-from",
                   help="applied-from (default): the voltage in row k is applied from t_k "
                        "to t_k+1; applied-until: it is the one applied up to t_k")
    p.add_argument("--log-format", metavar="FORMAT.toml",
                   help="the log's column map and scaling: a [log] table (names, scale, "
                        "offset, unit V/A, pu or counts; see docs/estimator.md, \"Log "
                        "formats\"); without it i_a, i_b and d_a, d_b, d_c with u_dc are "
                        "recognised by name")
    for key, (flag, metavar, text) in VOLTAGE_ERROR_FLAGS.items():
        p.add_argument(flag, dest=key, type=non_negative, metavar=metavar,
                       help=text + " (duty-cycle logs only; over the [log] table's; "
                                   "default none)")
    p.add_argument("--time-tolerance", type=non_negative, metavar="REL",
                   help="jitter of the time steps accepted, as a share of the median step "
                        "(default 1e-3; at most 0.5): the samples are taken as uniform at "
                        "the mean step")
    p.add_argument("--digits", type=int_in(1, 17), default=ESTIMATE_CSV_DIGITS, metavar="N",
                   help="significant digits of the estimates in a CSV --out, at each "
                        "column's largest magnitude (default 8: a resolution of 1e-7 of "
                        "the peak; 17: every float64 exactly); the time column is written "
                        "exactly, Parquet always holds full float64")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="do not print progress")
    _add_no_html(p)
    p.set_defaults(handler=_cmd_estimate)
    register_drive_commands(sub)
    register_compare(sub)
    register_report(sub)
    from imekf.cli.export_command import register_export

    register_export(sub)
    from imekf.cli import identify_command  # its library imports are lazy, in the command

    identify_command.register(sub)


def _cmd_report(args: argparse.Namespace) -> int:
    from imekf.reports.html import rebuild_report

    print(f"page: {rebuild_report(args.run_dir, args.max_points)}")
    return 0


def register_report(sub) -> None:
    p = sub.add_parser(
        "report",
        help="(re)build the interactive page of a folder a command wrote (report.html), or "
             "of an identification (MOTOR.html)",
        description="Build RUN_DIR/report.html from the folder's files: traces.csv and "
                    "metrics.json of reproduce / simulate; comparison.json, settings.json "
                    "and traces/ of compare; study.json, results.parquet and summary.json of "
                    "sweep; ekf.toml, summary.json and history.csv of tune. Given the motor "
                    "file MOTOR.toml of identify, build MOTOR.html from it and "
                    "MOTOR-fits.json, MOTOR-fits.parquet beside it. E.g. for folders made "
                    "elsewhere (a cluster). Self-contained: opens offline, from the file.",
    )
    p.add_argument("run_dir", metavar="RUN_DIR", help="folder written by reproduce, simulate, "
                                                      "compare, sweep or tune, or the motor "
                                                      "file of identify")
    p.add_argument("--max-points", type=positive_int, metavar="N",
                   help="drawn points per trace (min/max envelope beyond it; default 20000 "
                        "for a run, 3000 for a compare folder, 6000 for an identification; "
                        "sweep and tune pages draw no traces)")
    p.set_defaults(handler=_cmd_report)


def _run_with_progress(scenario, label: str, progress: bool, timed: bool = False,
                       c_estimator=None):
    """Run ``scenario`` after the compile step (said on a first run), with progress; with
    ``timed``, also the run's wall time in s (the compile not counted); ``c_estimator``:
    the exported C as the estimator (:func:`imekf.export.sil.c_builder`)."""
    import time

    from imekf.cli.first_run import (
        WARM_UP_ROWS,
        compile_first,
        drive_dispatchers,
        drive_loop_kind,
    )
    from imekf.scenarios.scenario import run_scenario

    warm_up = scenario.shortened(WARM_UP_ROWS * scenario.drive.sample_period)
    kind, signature_part = drive_loop_kind(scenario.drive.estimator.name,
                                           c_in_loop=c_estimator is not None)
    compile_first(kind, kind,
                  lambda: run_scenario(warm_up, raise_on_divergence=False,
                                       c_estimator=c_estimator),
                  drive_dispatchers(), signature_part=signature_part)  # --no-progress or not
    start = time.perf_counter()
    result = run_scenario(scenario, progress=Progress(label) if progress else None,
                          raise_on_divergence=False, c_estimator=c_estimator)
    return (result, time.perf_counter() - start) if timed else result


def _print_files(files: dict) -> None:
    print("\nfiles:")
    for label, path in files.items():
        print(f"  {label:18} {path}")


def _check_run_folder(path, inputs) -> Path:
    from imekf.io.output_paths import Outputs
    from imekf.reports.run_report import RUN_FILES

    return Outputs(inputs).folder(path, "--out", list(RUN_FILES.values()),
                                  own=RUN_FILES["metrics"])


def _shortened(scenario, duration: float):
    """The scenario cut to ``duration`` s (--duration), refusing one longer than the run."""
    if duration > scenario.duration:
        raise ImekfError(f"--duration {duration:g} s is longer than scenario {scenario.name}'s "
                         f"{scenario.duration:g} s; give at most that")
    try:
        return scenario.shortened(duration)
    except ImekfError as exc:
        raise ImekfError(f"--duration {duration:g}: {exc}") from None


def _runaway_status(result, report: dict) -> int:
    """Exit status 1 (with one line on stderr: what was observed, the likely causes) when
    the drive failed its reference (``report``: :func:`~imekf.reports.run_report.write_run`'s)."""
    if not result.failed_reference:
        return 0
    print(f"error: the run failed its reference: {report['failure_message']}", file=sys.stderr)
    return 1


def _report_divergence(result) -> None:
    if result.diverged:
        import sys

        print(f"warning: {result.divergence_message}; the outputs hold the run up to there",
              file=sys.stderr)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from imekf.reports.drive_report import drive_mode
    from imekf.reports.run_report import (
        REPRODUCE_LIMITS,
        assumptions,
        metrics_table,
        write_run,
    )
    from imekf.scenarios.scenario_file import load_scenario

    out = _check_run_folder(args.out, [])
    scenario = load_scenario("paper-startup")
    if args.euler:
        scenario = scenario.with_drive(estimator={"ekf": scenario.drive.estimator.ekf.with_changes(
            discretization="euler")})
    result, simulated = _run_with_progress(scenario, "reproduce", args.progress,
                                           timed=True)
    report = write_run(
        scenario, result, out, speed_plot_until=2.2, limits=REPRODUCE_LIMITS,
        extra={"assumptions": assumptions(scenario, result),
               "simulation_wall_time_s": simulated},
        html=args.html, replace_folder=True,
    )
    print(f"imekf reproduce: the paper's experiment (Fig. 3), motor {scenario.motor.name}, "
          f"{drive_mode(result.config)}")
    print("\n".join(assumptions(scenario, result)))
    print(f"\nsimulated {scenario.duration:g} s in {simulated:.2f} s; metrics "
          f"(steady state = last {scenario.steady_window:g} s):")
    print(metrics_table(report["metrics"], REPRODUCE_LIMITS))
    _report_divergence(result)
    _print_files(report["files"])
    return _runaway_status(result, report)


def _cmd_simulate(args: argparse.Namespace) -> int:
    from imekf.estimators.c_in_loop import kernel_name
    from imekf.estimators.registry import estimator_spec
    from imekf.metrics.drive import windows
    from imekf.reports.drive_report import drive_mode
    from imekf.reports.run_report import (
        extra_states_text,
        metrics_table,
        windows_table,
        write_run,
    )
    from imekf.scenarios.scenario_file import load_scenario, scenario_input_files
    from imekf.simulation.recommended import RECOMMENDED, describe

    if args.list or args.scenario is None:
        from imekf.scenarios.scenario_file import library_names, scenario_library_path

        if args.scenario is None and not args.list:
            raise ImekfError("give a scenario name or .toml file (imekf simulate --list)")
        for name in library_names():
            print(f"{name:16} {load_scenario(name).description}")
            print(f"{'':16} {scenario_library_path(name)}")
        return 0
    c_estimator = _c_estimator(args.estimator)  # no compiler: exit 2 before any work
    scenario = load_scenario(args.scenario)
    formats = [ref for ref in args.log_format or [] if _file_input(ref)]
    out = _check_run_folder(args.out if args.out is not None else f"imekf-{scenario.name}",
                            [*scenario_input_files(args.scenario), *formats])
    recommended = args.estimator == RECOMMENDED or (args.estimator is None
                                                    and not scenario.estimator_given)
    settings = {}
    if args.estimator is not None and not recommended:
        settings["estimator"] = kernel_name(args.estimator)
    if args.inverter is not None:
        settings["inverter.model"] = args.inverter
    if settings:
        scenario = replace(scenario, drive=scenario.drive.with_settings(settings))
    if recommended:  # on the inverter as chosen; sensored below if asked
        scenario = scenario.recommended()
    if args.sensored:
        scenario = scenario.with_drive(sensing={"sensorless": False})
    if args.duration is not None:
        scenario = _shortened(scenario, args.duration)
    wanted = _simulated_formats(args.log_format or [])
    extra = {"configuration": describe(scenario.drive)} if recommended else None
    if c_estimator is not None:  # built (said if it takes long) before the compile step
        built = c_estimator(scenario.model, scenario.drive.resolve(scenario.model).estimator.ekf)
        extra = {"software_in_the_loop": {"estimator": args.estimator,
                                          "precision": built.precision,
                                          "library": str(built.library)}}
    result, wall = _run_with_progress(scenario, "simulate", args.progress, timed=True,
                                      c_estimator=c_estimator)
    log_formats = {name: make(result) for name, make in wanted.items()}
    report = write_run(scenario, result, out, html=args.html, replace_folder=True,
                       log_formats=log_formats, figures=args.figures, extra=extra)
    drive = result.config
    print(f"scenario {scenario.name}: {scenario.description}")
    described = estimator_spec(drive.estimator.name).description
    if recommended:
        described = f"{described}; {describe(drive)}"
    if c_estimator is not None:
        described = (f"{args.estimator}, the paper's EKF as its exported C "
                     f"({c_estimator.precision}, built with the system compiler, called each "
                     f"sample through ctypes; {built.library})")
    print(f"estimator {drive_mode(drive, result.estimator_name)}: {described}; "
          f"{drive.inverter.model} inverter, T = {drive.sample_period * 1e6:g} us")
    if len(result.time):
        startup, steady = windows(result, scenario.steady_window)
        T = drive.sample_period
        print(f"simulated {result.time[-1] + T:g} s in {wall:.2f} s (wall time, the compile "
              f"not counted); metrics "
              f"windows: start-up {startup.start * T:g} - {startup.stop * T:g} s (from the "
              f"first non-zero speed reference), steady {steady.start * T:g} - "
              f"{steady.stop * T:g} s (the last {scenario.steady_window:g} s)")
    print(metrics_table(report["metrics"]))
    if report["windows"]:
        print("metrics of the scenario's windows ([[scenario.windows]]):")
        print(windows_table(report["windows"]))
    if report["extra_states"]:
        print(extra_states_text(report["extra_states"]))
    _report_divergence(result)
    _print_files(report["files"])
    return _runaway_status(result, report)


def _c_estimator(name: str | None):
    """The exported C's builder for ``--estimator ekf-c`` / ``ekf-c32``
    (:func:`imekf.export.sil.c_builder`; the compiler found now, or ``error:``), else
    None."""
    from imekf.estimators.c_in_loop import C_IN_LOOP

    if name not in C_IN_LOOP:
        return None
    from imekf.export import sil

    sil.compiler()
    return sil.c_builder(name, announce=True)


def _simulated_formats(refs: list[str]) -> dict:
    """``--log-format`` of ``imekf simulate``: {name: result -> (LogFormat, quantities)},
    each checked before the run (a shipped name, or a TOML file whose [log] table maps a
    voltage and a current)."""
    from imekf.logs.log_format import read_log_format
    from imekf.logs.reading import CURRENT_LAYOUTS, VOLTAGE_LAYOUTS
    from imekf.reports.drive_report import SIMULATED_LOG_FORMATS, simulated_log_format

    wanted = {}
    for ref in refs:
        if ref in SIMULATED_LOG_FORMATS:
            wanted[ref] = lambda result, name=ref: simulated_log_format(name, result)
            continue
        if not ref.endswith(".toml"):
            raise ImekfError(f"--log-format {ref}: use {', '.join(SIMULATED_LOG_FORMATS)} or "
                             "a .toml file with a [log] table")
        fmt = read_log_format(ref)
        mapped = set(fmt.channels)
        layouts = [next((q for q in layouts.values() if mapped.issuperset(q)), None)
                   for layouts in (VOLTAGE_LAYOUTS, CURRENT_LAYOUTS)]
        if None in layouts:
            raise ImekfError(f"{fmt.source}: [log.columns] must map a voltage and a current "
                             "for imekf simulate to write (e.g. d_a, d_b, d_c, u_dc and "
                             "i_a, i_b)")
        quantities = ("t", *layouts[0], *layouts[1], "speed_rpm")
        wanted[Path(ref).stem] = lambda result, f=fmt, q=quantities: (f, q)
    return wanted


def register_drive_commands(sub) -> None:
    p = sub.add_parser(
        "reproduce",
        help="the paper's experiment: sensorless start-up of the paper's motor to 1500 rpm",
        description="Reproduce the paper's Fig. 3: magnetise, start from standstill to "
                    "1500 rpm (50 Hz), no load, sensorless EKF; write figures, traces and "
                    "metrics.",
    )
    p.add_argument("--out", default="imekf-reproduce", metavar="DIR",
                   help="output folder (default: imekf-reproduce)")
    p.add_argument("--euler", action="store_true",
                   help="use the paper's Euler filter model instead of the zero-order hold")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="do not print progress")
    _add_no_html(p)
    p.set_defaults(handler=_cmd_reproduce)

    p = sub.add_parser("simulate", help="run a drive scenario (TOML file or shipped name)",
                       epilog=lambda: estimators_text("simulate"),
                       formatter_class=ListsAsWritten)
    p.add_argument("scenario", nargs="?", help="scenario .toml file or shipped name "
                                               "(see imekf simulate --list)")
    p.add_argument("--list", action="store_true",
                   help="list the shipped scenarios and where their files are (to copy)")
    p.add_argument("--out", metavar="DIR", help="output folder (default imekf-NAME)")
    p.add_argument("--sensored", action="store_true",
                   help="the controller uses the true flux angle and speed instead of the "
                        "estimator's (which still runs, for its traces)")
    p.add_argument("--estimator", metavar="NAME",
                   help="estimator instead of the scenario's, or recommended (listed below "
                        "with what each needs; default: the scenario's [drive] estimator, "
                        "else recommended)")
    p.add_argument("--inverter", choices=list(INVERTER_MODELS),
                   help="inverter model instead of the scenario's")
    p.add_argument("--duration", type=positive_seconds, metavar="S",
                   help="cut the run to S seconds")
    p.add_argument("--log-format", action="append", metavar="NAME_OR_TOML",
                   help="also write the drive's log as log-NAME.csv in a format a drive "
                        "writes (with log-NAME.toml, the [log] table that reads it back): "
                        "phase-currents, duty, dsp, per-unit, or a .toml file with a [log] "
                        "table; repeatable")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="do not print progress")
    _add_no_html(p)
    _add_no_figures(p)
    p.set_defaults(handler=_cmd_simulate)


def _cmd_compare(args: argparse.Namespace) -> int:
    import json
    from concurrent.futures import ThreadPoolExecutor

    from imekf.estimators.c_in_loop import C_IN_LOOP, kernel_name
    from imekf.estimators.registry import estimator_names, estimator_spec
    from imekf.io.atomic import FileSet
    from imekf.io.output_paths import Outputs
    from imekf.io.tables import write_table
    from imekf.metrics.compare import cell_metrics
    from imekf.reports.compare_report import csv_columns, markdown_table, plot_scenario
    from imekf.reports.drive_report import drive_traces
    from imekf.reports.html.compare_page import COMPARE_TRACE_COLUMNS, trace_path
    from imekf.reports.run_report import scenario_settings
    from imekf.scenarios.batch import run_scenarios
    from imekf.scenarios.scenario_file import library_names, load_scenario, scenario_input_files
    from imekf.simulation.recommended import RECOMMENDED

    scenario_names = args.scenarios or library_names()
    estimators = args.estimators or [*estimator_names(), RECOMMENDED]
    for name in estimators:
        if name not in C_IN_LOOP and name != RECOMMENDED:
            estimator_spec(name, f"--estimators {name}:")
    builders = {e: _c_estimator(e) for e in estimators}  # no compiler: exit 2 now
    scenarios = [load_scenario(name) for name in scenario_names]
    inputs = [path for name in scenario_names for path in scenario_input_files(name)]
    figure_names = [f"{s.name}.png" for s in scenarios]
    out = Outputs(inputs).folder(args.out, "--out", ["comparison.csv", "comparison.md",
                                                     "comparison.json", *figure_names],
                                 own="comparison.json")
    if args.duration is not None:
        scenarios = [_shortened(s, min(args.duration, s.duration)) for s in scenarios]
    rows = []
    total = len(scenarios) * len(estimators)
    progress = Progress("compare") if args.progress else None
    figures = []
    settings = {"estimators": estimators, "duration_cut_s": args.duration,
                "note": "drive.estimator in each scenario's settings is the first "
                        "estimator's; every run of a scenario differs only in it",
                "scenarios": []}
    def run(i: int) -> list:
        """Scenario i's runs, one per estimator, in the pool's threads."""
        sensorless = scenarios[i].with_drive(sensing={"sensorless": True})
        runs = [sensorless.with_estimator(kernel_name(e)) for e in estimators]
        done = i * len(estimators)
        return run_scenarios(
            runs, progress=(lambda f, d=done: progress((d + f * len(estimators)) / total))
            if progress else None, c_estimators=[builders[e] for e in estimators])

    with FileSet() as files, ThreadPoolExecutor(max_workers=1) as ahead:
        # the figure and traces of a scenario are drawn and written here while the next
        # scenario runs (its compiled loops release the GIL)
        files.folder(out, replace=True)
        pending = ahead.submit(run, 0)
        for i, scenario in enumerate(scenarios):
            results = dict(zip(estimators, pending.result(), strict=True))
            if i + 1 < len(scenarios):
                pending = ahead.submit(run, i + 1)
            rows.extend(cell_metrics(scenario, e, r) for e, r in results.items())
            if args.figures:
                figure = out / f"{scenario.name}.png"
                with files.writing(figure) as temp:
                    plot_scenario(scenario, results, temp)
                figures.append(figure)
            for e, r in results.items():
                columns = drive_traces(r)
                with files.writing(trace_path(out, scenario.name, e)) as temp:
                    write_table(temp, {k: columns[k] if k == "t" else columns[k].astype("float32")
                                       for k in COMPARE_TRACE_COLUMNS})
            settings["scenarios"].append(scenario_settings(scenario,
                                                           next(iter(results.values()))))
        table = markdown_table(rows)
        with files.writing(out / "comparison.csv") as temp:
            write_table(temp, csv_columns(rows))
        files.write_text(out / "comparison.md", table + "\n")
        files.write_text(out / "comparison.json", json.dumps(rows, indent=2, default=str))
        files.write_text(out / "settings.json", json.dumps(settings, indent=2, default=str))
    print(table)
    print(f"\ntable: {out / 'comparison.md'}, {out / 'comparison.csv'}")
    if figures:
        print("figures: " + ", ".join(str(f) for f in figures))
    print(f"traces: {out / 'traces'}")
    if args.html:
        from imekf.reports.html import page_after_results
        from imekf.reports.html.compare_page import write_compare_page

        print(f"page: {page_after_results(out, lambda: write_compare_page(out))}")
    return 0


def estimators_text(where: str = "compare") -> str:
    """The estimators of the registry with what each needs, for ``--help``: the
    sensorless ones (stator voltages and currents), then the sensored ones (they need
    the measured speed: :attr:`EstimatorSpec.needs_true_speed
    <imekf.estimators.registry.EstimatorSpec.needs_true_speed>`), said for ``where``:
    ``"compare"``, ``"simulate"`` or ``"estimate"`` (which runs the sensorless ones
    only: a log's speed is for comparison)."""
    from imekf.estimators.registry import estimator_names, estimator_spec
    from imekf.simulation.recommended import RECOMMENDED_ESTIMATOR

    specs = [estimator_spec(name) for name in estimator_names()]
    apart = {"compare": "kept apart in the table, the verdicts, the figures and the page, "
                        "not ranked with the sensorless ones",
             "simulate": "the drive is then not sensorless",
             "estimate": "not runnable here: a log's speed_rpm is for comparison only"}[where]
    lines = ["estimators (imekf.estimators.registry):",
             "  sensorless (they need the stator voltages and currents only):"]
    lines += [f"    {s.name:20} {s.description}" for s in specs if not s.needs_true_speed]
    lines += [f"  sensored (they also need the measured speed; {apart}):"]
    lines += [f"    {s.name:20} {s.description}" for s in specs if s.needs_true_speed]
    if where != "estimate":
        lines += ["  the recommended sensorless configuration (imekf.simulation.recommended; "
                  "imekf simulate's default when the scenario names no estimator):",
                  f"    {'recommended':20} {RECOMMENDED_ESTIMATOR} with the flux injection, "
                  "dead-time compensation and the reconstructed voltage on a real inverter, "
                  "offsets calibrated"]
        lines += ["  the exported C in the loop (software in the loop; built with the system C "
                  "compiler, not in compare's default list):",
                  f"    {'ekf-c':20} ekf as the C of imekf export-c --precision float64",
                  f"    {'ekf-c32':20} ekf as the C of imekf export-c --precision float32"]
    return "\n".join(lines)


def register_compare(sub) -> None:
    p = sub.add_parser(
        "compare",
        help="estimators side by side on the standard scenarios",
        description="Run every scenario with every estimator (each closing the loop) and "
                    "write a table (Markdown, CSV, JSON) and one figure per scenario. "
                    "Estimators that read the encoder's speed are listed apart from the "
                    "sensorless ones.",
        epilog=estimators_text, formatter_class=ListsAsWritten,
    )
    p.add_argument("--scenarios", nargs="+", metavar="NAME_OR_TOML",
                   help="scenario names or files (default: all shipped)")
    p.add_argument("--estimators", nargs="+", metavar="NAME",
                   help="estimators (default: every one listed below but the exported C, "
                        "and recommended)")
    p.add_argument("--out", default="imekf-compare", metavar="DIR",
                   help="output folder (default imekf-compare)")
    p.add_argument("--duration", type=positive_seconds, metavar="S",
                   help="cut every scenario to at most S seconds (quick look)")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="do not print progress")
    _add_no_html(p)
    _add_no_figures(p)
    p.set_defaults(handler=_cmd_compare)
