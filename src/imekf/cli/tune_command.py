"""``imekf tune``: Q, R and P0 of the EKF found from a log with measured speed, validated
on the part of the log the search did not see. The engine is imported only when the
command runs."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from imekf.cli.argtypes import open_fraction, positive_int, positive_seconds
from imekf.cli.progress import WorkClock, log_line_due
from imekf.errors import ImekfError

OBJECTIVE_NAMES = ("speed_rms", "speed_max", "weighted", "flux_angle_rms")
"""The names of :data:`imekf.tune.objective.OBJECTIVES`, written out so that building the
parser imports no numerical code (tests/tune/test_tune_command.py holds them equal)."""


class GenerationProgress:
    """Progress of the search on stderr: live on a terminal, a line per 10 % otherwise
    (from :data:`imekf.cli.progress.QUIET_SECONDS` on); the time shown leaves out the
    time compiled (:class:`imekf.cli.progress.WorkClock`)."""

    def __init__(self, generations: int, base_value: float | None = None, stream=None):
        self.generations = max(generations, 1)
        self.stream = sys.stderr if stream is None else stream
        self.live = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._last_decile = -1
        self.clock = WorkClock()

    def __call__(self, row: dict) -> None:
        share = row["generation"] / self.generations
        text = (f"tune: generation {row['generation']}/{self.generations} "
                f"({row['evaluations']} evaluations, {self.clock.elapsed():.1f} s), "
                f"best {row['best_so_far']:.5g}")
        if self.live:
            end = "\n" if row["generation"] >= self.generations else ""
            self.stream.write(f"\r{text}{end}")
            self.stream.flush()
        elif log_line_due(self.clock.elapsed(), int(10 * share), self._last_decile):
            self._last_decile = int(10 * share)
            self.stream.write(text + "\n")
            self.stream.flush()


def _weights(text: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected W_RMS,W_MAX (two numbers), got {text!r}"
                                         ) from None
    if len(values) != 2:
        raise argparse.ArgumentTypeError(f"expected W_RMS,W_MAX (two numbers), got {text!r}")
    return values


def _file_input(ref) -> str | None:
    return str(ref) if ref is not None and Path(str(ref)).exists() else None


def _cmd_tune(args: argparse.Namespace) -> int:
    from imekf.cli.first_run import batch_in_background
    from imekf.estimators.config_file import read_ekf_config
    from imekf.estimators.ekf import EkfConfig
    from imekf.io.output_paths import Outputs
    from imekf.logs.reading import read_log
    from imekf.motor.motor_file import load_motor
    from imekf.tune import LogSource, Objective, check_search, tune_log

    if args.scenarios is not None:
        return _cmd_tune_scenarios(args)
    if args.log is None or args.motor is None:
        raise ImekfError("give --log FILE and --motor M (the log needs a speed_rpm column), "
                         "or --scenarios A,B,...")
    # everything that can be refused is refused before the work starts
    objective = Objective(args.objective, args.weights)
    if objective.name == "flux_angle_rms":
        raise ImekfError("--objective flux_angle_rms needs the true flux angle, which a log "
                         "does not have: tune on scenarios (--scenarios)")
    check_search(args.budget, args.population, args.time_limit, args.seed)
    log_name = Path(args.log).stem.removesuffix(".csv")
    out = Outputs([args.log, _file_input(args.motor), args.config]).folder(
        args.out if args.out is not None else f"imekf-tune-{log_name}", "--out",
        _written(args), own="ekf.toml")
    motor = load_motor(args.motor)
    base = read_ekf_config(args.config) if args.config else EkfConfig()
    log = read_log(args.log, time_unit=args.time_unit, voltage_timing=args.voltage_timing)
    if log.measured_speed_rpm is None:
        raise ImekfError(f"{args.log}: no speed_rpm column: imekf tune --log needs the "
                         "measured speed (mechanical rpm) to score the filter against")
    base = _at_period(base, log.sample_period, f"the log {args.log}", args.config)
    source = LogSource(motor, log.stator_voltage, log.stator_current, log.measured_speed_rpm,
                       log.sample_period, tune_fraction=args.tune_fraction,
                       source=log.source or str(args.log))
    print(f"tune: log {source.source} ({source.n_rows} rows at "
          f"{log.sample_period * 1e6:.4g} us), motor {motor.name}; tuning on the first "
          f"{100 * args.tune_fraction:.0f} % ({source.split} rows), validating on the rest")
    what = (f"the first {100 * args.tune_fraction:.0f} % of {source.source} "
            f"(motor {motor.name})")
    summary = {"log": source.source, "motor": motor.name, "rows": source.n_rows,
               "sample_period_s": log.sample_period, "tune_fraction": args.tune_fraction}
    lanes = batch_in_background()  # compiled in the background on the first run
    return _search_and_write(args, objective, out, what, summary,
                             lambda progress: tune_log(
                                 source, objective, base=base, budget=args.budget,
                                 population=args.population, time_limit=args.time_limit,
                                 seed=args.seed, progress=progress,
                                 nis_scaling=args.nis_scaling, lanes=lanes))


def _written(args: argparse.Namespace) -> tuple[str, ...]:
    """The files the command writes in its folder: the tuning's and the page."""
    from imekf.reports.tune_output import OUTPUT_FILES

    return OUTPUT_FILES + (("report.html",) if args.html else ())


def _at_period(config, period: float, source: str, config_file: str | None):
    """``config`` at the sample period of its data; a contradicting ``sample_period`` of
    the EKF file is refused naming that file."""
    from imekf.errors import ParameterError

    try:
        return config.at_sample_period(period, source)
    except ParameterError as exc:
        raise ParameterError(f"{config_file} [ekf]: {exc}" if config_file else str(exc)) \
            from None


def _names(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise ImekfError(f"no scenario names in {text!r}")
    return names


def _cmd_tune_scenarios(args: argparse.Namespace) -> int:
    from imekf.estimators.config_file import read_ekf_config
    from imekf.io.output_paths import Outputs
    from imekf.scenarios.scenario_file import library_names, load_scenario
    from imekf.tune import Objective, ScenarioSource, check_search, tune_scenarios

    if args.log is not None:
        raise ImekfError("give --log or --scenarios, not both")
    if args.motor is not None:
        raise ImekfError("--motor is for --log: each scenario names its own motor")
    objective = Objective(args.objective, args.weights)
    check_search(args.budget, args.population, args.time_limit, args.seed)
    tuning = _names(args.scenarios)
    held = _names(args.validate) if args.validate is not None else []
    files = [n for n in tuning + held if Path(n).exists()]
    out = Outputs([*files, args.config]).folder(
        args.out if args.out is not None else "imekf-tune-scenarios", "--out",
        _written(args), own="ekf.toml")
    tune_s = [load_scenario(n) for n in tuning]
    if args.validate is None:  # the other shipped scenarios the tuned settings can run
        periods = {s.drive.sample_period for s in tune_s}
        held_s = [s for s in (load_scenario(n) for n in library_names() if n not in tuning)
                  if s.drive.sample_period in periods]
    else:
        held_s = [load_scenario(n) for n in held]
    source = ScenarioSource(tune_s, held_s, scheduler=args.scheduler, workers=args.workers)
    base = None  # the first tuning scenario's own EKF settings
    if args.config:
        base = _at_period(read_ekf_config(args.config), source.sample_period,
                          "the scenarios' drives", args.config)
    where = args.scheduler or f"{args.workers or 'all'} local threads"
    print(f"tune: scenarios {', '.join(s.name for s in tune_s)} (closed loop, on {where}); "
          f"held out: {', '.join(s.name for s in held_s)}")
    what = "the scenarios " + ", ".join(s.name for s in tune_s)
    summary = {"scenarios": [s.name for s in tune_s], "held_out": [s.name for s in held_s],
               "sample_period_s": source.sample_period, "scheduler": args.scheduler}
    return _search_and_write(args, objective, out, what, summary,
                             lambda progress: tune_scenarios(
                                 source, objective, base=base, budget=args.budget,
                                 population=args.population, time_limit=args.time_limit,
                                 seed=args.seed, progress=progress,
                                 nis_scaling=args.nis_scaling))


def _search_and_write(args, objective, out: Path, what: str, summary: dict, tune) -> int:
    from imekf.reports.tune_output import write_outputs
    from imekf.reports.tune_report import validation_text

    generations = args.budget // args.population
    print(f"objective {objective.describe()}; CMA-ES, population {args.population}, "
          f"budget {args.budget} ({generations} generations), seed {args.seed}"
          + (f", time limit {args.time_limit:g} s" if args.time_limit else ""))
    started = time.perf_counter()
    progress = GenerationProgress(generations) if args.progress else None
    outcome = tune(progress)
    run = outcome.run
    if progress is not None and progress.live:
        sys.stderr.write("\n")
    signal_name = {"interrupted": "SIGINT", "terminated": "SIGTERM"}.get(run.stop_reason)
    if run.stopped_early:
        print(f"\nstopped early ({signal_name}) after {len(run.history)} generations: "
              "writing the best settings found so far", file=sys.stderr)
    note = {"budget": "the evaluation budget was used",
            "time-limit": f"the time limit of {args.time_limit} s was reached"}.get(
                run.stop_reason, f"CMA-ES stopped: {run.stop_reason}")
    if run.stopped_early:
        note = f"STOPPED EARLY ({signal_name}): the best found so far"
    improved = ("" if run.improved else
                "; no candidate beat the defaults on the tuning part, the defaults are kept")
    header = (f"imekf tune: EKF settings tuned on {what}\n"
              f"objective {objective.describe()}: defaults {run.base_value:.6g}, tuned "
              f"{run.best_value:.6g} on the tuning part\n"
              f"{run.evaluations} evaluations in {len(run.history)} generations, seed "
              f"{args.seed}; {note}{improved}\n"
              f"Q, R and P0 scaled together by {outcome.nis_scale:.6g} for a mean NIS of 2 "
              "on the tuning part (same estimates)\n"
              f"validation: see validation.csv beside this file")
    summary = {
        **summary, "objective": objective.name, "objective_weights": list(objective.weights),
        "optimizer": "CMA-ES (cma)", "population": args.population, "budget": args.budget,
        "seed": args.seed, "time_limit_s": args.time_limit, "stop_reason": run.stop_reason,
        "stopped_early": run.stopped_early, "evaluations": run.evaluations,
        "generations": len(run.history), "search_wall_s": run.wall_seconds,
        "objective_default": run.base_value, "objective_tuned": run.best_value,
        "improved": run.improved, "nis_scale": outcome.nis_scale,
        "tuned": {name: {"value": value, "unit": outcome.space_units[name], "base": base}
                  for (name, value), base in zip(outcome.per_second.items(),
                                                 outcome.space.base_values(), strict=True)},
        "box_decades": {"noise": outcome.space.decades_noise, "p0": outcome.space.decades_p0},
        "validation": outcome.validation,
    }
    paths = write_outputs(out, config=outcome.tuned_config, header=header,
                          per_second=outcome.per_second, validation=outcome.validation,
                          history=run.history, base_value=run.base_value,
                          objective_label=f"{objective.name} on the tuning part "
                                          f"({objective.unit})",
                          summary=summary, title=f"imekf tune: {what}, {objective.name}",
                          replace_folder=True)
    print(f"\n{note}; {run.evaluations} evaluations in {run.wall_seconds:.1f} s"
          f" (whole command {time.perf_counter() - started:.1f} s so far)")
    print(f"objective on the tuning part: defaults {run.base_value:.5g}, tuned "
          f"{run.best_value:.5g}{improved}")
    if outcome.nis_scale != 1.0:
        print(f"Q, R and P0 of the best candidate scaled together by {outcome.nis_scale:.4g} "
              "(mean NIS 2 on the tuning part; the estimates do not change)")
    print("tuned (Q per second): " + ", ".join(
        f"{k} {v:.4g} {outcome.space_units[k]}" for k, v in outcome.per_second.items()))
    print("\n" + validation_text(outcome.validation))
    print(f"\nEKF settings: {paths['ekf.toml']} (imekf estimate --config)")
    print(f"table: {paths['validation.csv']}; convergence: {paths['convergence.png']}; "
          f"history: {paths['history.csv']}; summary: {paths['summary.json']}")
    if args.html:  # the page after the results: if it fails, imekf report DIR builds it
        from imekf.reports.html import page_after_results
        from imekf.reports.html.tune_page import write_tune_page

        print(f"page: {page_after_results(out, lambda: write_tune_page(out))}")
    return {"interrupted": 130, "terminated": 143}.get(run.stop_reason, 0)


def register(sub) -> None:
    """Add the ``tune`` parser to ``sub`` (an argparse sub-parsers action)."""

    p = sub.add_parser(
        "tune",
        help="find the EKF's Q, R and P0 from a log with measured speed (CMA-ES), validated",
        description="Tune the EKF's diagonal Q (per second), R and P0 with CMA-ES on a log "
                    "with measured speed (the first part; a generation of candidates as one "
                    "batch of filters on all cores) or on closed-loop scenarios (through the "
                    "sweep engine, here or on Dask); score the defaults and the tuned "
                    "settings on the held-out rest of the log or held-out scenarios; write "
                    "an EKF TOML, the validation table and a convergence plot. Ctrl-C keeps "
                    "the best found so far.",
    )
    p.add_argument("--log", metavar="FILE", help="log (.csv, .csv.gz, .parquet) with a "
                                                 "speed_rpm column")
    p.add_argument("--motor", metavar="M", help="motor preset name or .toml file")
    p.add_argument("--scenarios", metavar="A,B,...",
                   help="tune on these scenarios in closed loop (shipped names or .toml files)")
    p.add_argument("--validate", metavar="D,E,...",
                   help="held-out scenarios (default: the other shipped scenarios at the "
                        "tuning scenarios' sample period)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the scenarios on a Dask distributed cluster")
    p.add_argument("--workers", type=positive_int, metavar="N",
                   help="local threads for the scenarios (default: one per core)")
    p.add_argument("--out", metavar="DIR",
                   help="output folder (default imekf-tune-LOG or imekf-tune-scenarios)")
    p.add_argument("--config", metavar="EKF.toml",
                   help="settings to start from and compare with (default: the defaults)")
    p.add_argument("--objective", default="speed_rms", choices=OBJECTIVE_NAMES,
                   help="what is minimised (default speed_rms)")
    p.add_argument("--weights", type=_weights, default=(1.0, 0.1), metavar="W_RMS,W_MAX",
                   help="weights of the weighted objective (default 1,0.1)")
    p.add_argument("--budget", type=positive_int, default=1600, metavar="N",
                   help="most candidates to score (default 1600 = 50 generations of 32)")
    p.add_argument("--population", type=positive_int, default=32, metavar="N",
                   help="candidates per generation (default 32)")
    p.add_argument("--time-limit", type=positive_seconds, metavar="S",
                   help="stop the search after about S seconds")
    p.add_argument("--seed", type=positive_int, default=1, help="seed of the search (default 1)")
    p.add_argument("--tune-fraction", type=open_fraction, default=0.7, metavar="F",
                   help="share of the log tuned on, from its start (default 0.7)")
    p.add_argument("--time-unit", choices=["auto", "s", "ms", "us", "ns"], default="auto",
                   help="unit of the log's t column (default: recognised)")
    p.add_argument("--voltage-timing", choices=["applied-from", "applied-until"],
                   default="applied-from",
                   help="row k's voltage applied from t_k (default) or up to t_k")
    p.add_argument("--no-nis-scaling", dest="nis_scaling", action="store_false",
                   help="write the best candidate as found (default: Q, R and P0 scaled "
                        "together to a mean NIS of 2 on the tuning part; same estimates)")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="do not print progress")
    p.add_argument("--no-html", dest="html", action="store_false",
                   help="do not write the interactive page report.html")
    p.set_defaults(handler=_cmd_tune)
