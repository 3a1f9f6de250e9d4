"""Sub-commands beyond ``motor``: each parses, calls the library, reports."""

from __future__ import annotations

import argparse
from pathlib import Path

from imekf.cli.progress import Progress


def _cmd_estimate(args: argparse.Namespace) -> int:
    from imekf.estimators.ekf import EkfConfig, run_ekf
    from imekf.io.config_file import read_ekf_config
    from imekf.io.logs import read_log
    from imekf.io.motor_file import load_motor
    from imekf.io.tables import write_table
    from imekf.reports.estimate_report import estimate_columns, plot_estimate, summary_text

    motor = load_motor(args.motor)
    config = read_ekf_config(args.config) if args.config else EkfConfig()
    log = read_log(args.input, sample_period=args.sample_period,
                   voltage_timing=args.voltage_timing)
    # the record's own sampling (checked against --sample-period when given) drives the filter
    config = config.with_changes(sample_period=log.sample_period)
    result = run_ekf(motor, log.stator_voltage, log.stator_current, config, time=log.time,
                     progress=Progress("estimate") if args.progress else None)
    out = write_table(args.out, estimate_columns(result))
    print(f"motor {motor.name}; log {log.source}")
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
        help="run the speed and flux EKF over a log of stator voltages and currents",
        description=(
            "Run the EKF over a CSV or Parquet log with columns t and either "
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
    p.add_argument("--sample-period", type=float, metavar="S",
                   help="expected sample period in s (checked against the time column)")
    p.add_argument("--voltage-timing", choices=["applied-from", "applied-until"],
                   default="applied-from",
                   help="applied-from (default): the voltage in row k is applied from t_k "
                        "to t_k+1; applied-until: it is the one applied up to t_k")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="do not print progress")
    p.set_defaults(handler=_cmd_estimate)
