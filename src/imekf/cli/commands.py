"""Sub-commands beyond ``motor``: each parses, calls the library, reports."""

from __future__ import annotations

import argparse
from pathlib import Path

from imekf.cli.progress import Progress
from imekf.errors import ImekfError


def _cmd_estimate(args: argparse.Namespace) -> int:
    from imekf.estimators.config_file import read_ekf_config
    from imekf.estimators.ekf import EkfConfig
    from imekf.estimators.record import check_runs_on_a_log, run_estimator
    from imekf.io.logs import read_log
    from imekf.io.tables import write_table
    from imekf.motor.motor_file import load_motor
    from imekf.reports.estimate_report import estimate_columns, plot_estimate, summary_text

    check_runs_on_a_log(args.estimator)
    motor = load_motor(args.motor)
    config = read_ekf_config(args.config) if args.config else EkfConfig()
    log = read_log(args.input, sample_period=args.sample_period,
                   voltage_timing=args.voltage_timing)
    # the record's own sampling (checked against --sample-period when given) drives the
    # filter; an [ekf] sample_period that contradicts it is refused
    config = config.at_sample_period(log.sample_period, f"the log {args.input}")
    result = run_estimator(motor, log.stator_voltage, log.stator_current, args.estimator,
                           config, time=log.time,
                           progress=Progress("estimate") if args.progress else None)
    out = write_table(args.out, estimate_columns(result))
    print(f"estimator {args.estimator}; motor {motor.name}; log {log.source}")
    print(summary_text(result, log.measured_speed_rpm))
    print(f"estimates: {out}")
    if args.plot:
        fig = plot_estimate(result, args.plot, log.measured_speed_rpm,
                            title=f"{Path(args.input).name}, motor {motor.name}")
        print(f"plot: {fig}")
    return 0


def register(sub) -> None:
    """Add the sub-command parsers to ``sub`` (an argparse sub-parsers action)."""
    p = sub.add_parser(
        "estimate",
        help="run the speed and flux EKF (or another estimator) over a log of stator "
             "voltages and currents",
        description=(
            "Run the EKF (or --estimator) over a CSV or Parquet log with columns t and either "
            "u_alpha,u_beta,i_alpha,i_beta or u_a,u_b,u_c,i_a,i_b,i_c (V, A), "
            "optionally speed_rpm (measured, for comparison). Row k: currents sampled "
            "at t_k, voltage applied from t_k to t_k+1 (see --voltage-timing)."
        ),
    )
    p.add_argument("input", help="log file (.csv, .csv.gz, .parquet)")
    p.add_argument("--motor", required=True, help="motor preset name or .toml file")
    p.add_argument("--out", required=True, help="estimates to write (.csv or .parquet)")
    p.add_argument("--plot", metavar="FIG.png", help="plot estimated vs measured speed and flux")
    p.add_argument("--config", metavar="EKF.toml", help="EKF settings ([ekf] table)")
    p.add_argument("--estimator", default="ekf", metavar="NAME",
                   help="an estimator of imekf.estimators.registry that needs no true "
                        "speed (default ekf, the paper's; a wrong name lists the choices)")
    p.add_argument("--sample-period", type=float, metavar="S",
                   help="expected sample period in s (checked against the time column)")
    p.add_argument("--voltage-timing", choices=["applied-from", "applied-until"],
                   default="applied-from",
                   help="applied-from (default): the voltage in row k is applied from t_k "
                        "to t_k+1; applied-until: it is the one applied up to t_k")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="do not print progress")
    p.set_defaults(handler=_cmd_estimate)
    register_drive_commands(sub)
    register_compare(sub)


# The paper's figures (Fig. 3) set no numeric targets; these are the project's
# acceptance limits for the reproduction (issue "sensorless vector control ...").
REPRODUCE_LIMITS = {
    "flux_magnitude_ripple_percent": lambda v: ("< 1 %", v < 1.0),
    "flux_phase_shift_deg": lambda v: ("90 +- 1 deg", abs(v - 90.0) <= 1.0),
    "flux_estimation_error_percent": lambda v: ("< 2 %", v < 2.0),
    "speed_error_rms_rpm_steady": lambda v: ("< 3 rpm", v < 3.0),
    "speed_error_max_rpm_startup": lambda v: ("< 30 rpm", v < 30.0),
}

def _run_with_progress(scenario, label: str, progress: bool):
    from imekf.scenarios.scenario import run_scenario

    return run_scenario(scenario, progress=Progress(label) if progress else None,
                        raise_on_divergence=False)


def _print_files(files: dict) -> None:
    print("\nfiles:")
    for label, path in files.items():
        print(f"  {label:18} {path}")


def _report_divergence(result) -> None:
    if result.diverged:
        import sys

        print(f"warning: {result.divergence_message}; the outputs hold the run up to there",
              file=sys.stderr)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    import time

    from imekf.reports.run_report import assumptions, metrics_table, write_run
    from imekf.scenarios.scenario_file import load_scenario

    scenario = load_scenario("paper-startup")
    if args.euler:
        scenario = scenario.with_drive(ekf=scenario.drive.ekf.with_changes(
            discretization="euler"))
    start = time.perf_counter()
    result = _run_with_progress(scenario, "reproduce", args.progress)
    simulated = time.perf_counter() - start
    report = write_run(
        scenario, result, args.out, speed_plot_until=2.2,
        extra={"assumptions": assumptions(scenario, result),
               "simulation_wall_time_s": simulated},
    )
    print("imekf reproduce: the paper's experiment (Fig. 3), paper's motor, sensorless EKF")
    print("\n".join(assumptions(scenario, result)))
    print(f"\nsimulated {scenario.duration:g} s in {simulated:.2f} s; metrics "
          f"(steady state = last {scenario.steady_window:g} s):")
    print(metrics_table(report["metrics"], REPRODUCE_LIMITS))
    _report_divergence(result)
    _print_files(report["files"])
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    import time

    from imekf.reports.drive_report import windows
    from imekf.reports.run_report import metrics_table, write_run
    from imekf.scenarios.scenario_file import load_scenario

    if args.list or args.scenario is None:
        from imekf.scenarios.scenario_file import library_names, scenario_library_path

        if args.scenario is None and not args.list:
            raise ImekfError("give a scenario name or .toml file (imekf simulate --list)")
        for name in library_names():
            print(f"{name:16} {load_scenario(name).description}")
            print(f"{'':16} {scenario_library_path(name)}")
        return 0
    scenario = load_scenario(args.scenario)
    changes = {}
    if args.sensored:
        changes["sensorless"] = False
    if args.estimator is not None:
        changes["estimator"] = args.estimator
    if args.inverter is not None:
        changes["inverter"] = args.inverter
    if changes:
        scenario = scenario.with_drive(**changes)
    if args.duration:
        scenario = scenario.shortened(args.duration)
    start = time.perf_counter()
    result = _run_with_progress(scenario, "simulate", args.progress)
    wall = time.perf_counter() - start
    out = args.out or f"imekf-{scenario.name}"
    report = write_run(scenario, result, out)
    drive = result.config
    print(f"scenario {scenario.name}: {scenario.description}")
    print(f"estimator {drive.estimator} ({'sensorless' if drive.sensorless else 'sensored'}), "
          f"{drive.inverter} inverter, T = {drive.sample_period * 1e6:g} us")
    if len(result.time):
        startup, steady = windows(result, scenario.steady_window)
        T = drive.sample_period
        print(f"simulated {result.time[-1] + T:g} s in {wall:.2f} s (wall time); metrics "
              f"windows: start-up {startup.start * T:g} - {startup.stop * T:g} s (from the "
              f"first non-zero speed reference), steady {steady.start * T:g} - "
              f"{steady.stop * T:g} s (the last {scenario.steady_window:g} s)")
    print(metrics_table(report["metrics"]))
    _report_divergence(result)
    _print_files(report["files"])
    return 0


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
    p.set_defaults(handler=_cmd_reproduce)

    p = sub.add_parser("simulate", help="run a drive scenario (TOML file or shipped name)")
    p.add_argument("scenario", nargs="?", help="scenario .toml file or shipped name "
                                               "(see imekf simulate --list)")
    p.add_argument("--list", action="store_true",
                   help="list the shipped scenarios and where their files are (to copy)")
    p.add_argument("--out", metavar="DIR", help="output folder (default imekf-NAME)")
    p.add_argument("--sensored", action="store_true",
                   help="use the true flux angle and speed instead of the EKF")
    p.add_argument("--estimator", metavar="NAME",
                   help="estimator of imekf.estimators.registry instead of the scenario's "
                        "(a wrong name lists them)")
    p.add_argument("--inverter", choices=["averaged", "switched"],
                   help="inverter model instead of the scenario's")
    p.add_argument("--duration", type=float, metavar="S", help="cut the run to S seconds")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="do not print progress")
    p.set_defaults(handler=_cmd_simulate)


def _cmd_compare(args: argparse.Namespace) -> int:
    import json

    from imekf.estimators.registry import estimator_names, estimator_spec
    from imekf.io.atomic import atomic_write_text
    from imekf.io.tables import write_table
    from imekf.reports.compare_report import (
        cell_metrics,
        csv_columns,
        markdown_table,
        plot_scenario,
    )
    from imekf.scenarios.batch import run_scenarios
    from imekf.scenarios.scenario_file import library_names, load_scenario

    scenario_names = args.scenarios or library_names()
    estimators = args.estimators or estimator_names()
    for name in estimators:
        estimator_spec(name, "--estimators")
    scenarios = [load_scenario(name) for name in scenario_names]
    if args.duration:
        scenarios = [s.shortened(min(args.duration, s.duration)) for s in scenarios]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    total = len(scenarios) * len(estimators)
    progress = Progress("compare") if args.progress else None
    figures = []
    for i, scenario in enumerate(scenarios):
        runs = [scenario.with_drive(estimator=e, sensorless=True) for e in estimators]
        done = i * len(estimators)
        results = dict(zip(estimators, run_scenarios(
            runs, progress=(lambda f, d=done: progress((d + f * len(estimators)) / total))
            if progress else None), strict=True))
        rows.extend(cell_metrics(scenario, e, r) for e, r in results.items())
        figures.append(plot_scenario(scenario, results, out / f"{scenario.name}.png"))
    table = markdown_table(rows)
    write_table(out / "comparison.csv", csv_columns(rows))
    atomic_write_text(out / "comparison.md", table + "\n")
    atomic_write_text(out / "comparison.json", json.dumps(rows, indent=2, default=str))
    print(table)
    print(f"\ntable: {out / 'comparison.md'}, {out / 'comparison.csv'}")
    print("figures: " + ", ".join(str(f) for f in figures))
    return 0


def register_compare(sub) -> None:
    p = sub.add_parser(
        "compare",
        help="estimators side by side on the standard scenarios",
        description="Run every scenario with every estimator (each closing the loop) and "
                    "write a table (Markdown, CSV, JSON) and one figure per scenario.",
    )
    p.add_argument("--scenarios", nargs="+", metavar="NAME_OR_TOML",
                   help="scenario names or files (default: all shipped)")
    p.add_argument("--estimators", nargs="+", metavar="NAME",
                   help="estimators (default: every one in imekf.estimators.registry; "
                        "a wrong name lists them)")
    p.add_argument("--out", default="imekf-compare", metavar="DIR",
                   help="output folder (default imekf-compare)")
    p.add_argument("--duration", type=float, metavar="S",
                   help="cut every scenario to at most S seconds (quick look)")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="do not print progress")
    p.set_defaults(handler=_cmd_compare)
