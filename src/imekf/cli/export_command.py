"""``imekf export-c``: the EKF as C for a drive's microcontroller."""

from __future__ import annotations

import argparse


def _cmd_export_c(args: argparse.Namespace) -> int:
    from imekf.errors import ParameterError
    from imekf.estimators.config_file import read_ekf_config
    from imekf.estimators.ekf import EkfConfig
    from imekf.estimators.filter_model import DISCRETIZATIONS
    from imekf.export.c_code import check_precision
    from imekf.export.export import check_output_folder, export_c
    from imekf.motor.motor_file import load_motor

    # every argument checked before the work starts
    try:
        check_precision(args.precision)
    except ParameterError as exc:
        raise ParameterError(f"--precision: {exc}") from None
    if args.discretization is not None and args.discretization not in DISCRETIZATIONS:
        raise ParameterError(f"--discretization must be one of {', '.join(DISCRETIZATIONS)}, "
                             f"got {args.discretization!r}")
    from pathlib import Path

    inputs = [args.config, args.motor if Path(args.motor).is_file() else None]
    check_output_folder(args.out, inputs)
    motor = load_motor(args.motor)
    config = read_ekf_config(args.config) if args.config else EkfConfig()
    if args.discretization is not None:
        config = config.with_changes(discretization=args.discretization)
    if motor.saturation is not None:
        import sys
        print(f"warning: {args.motor}: the motor has a saturation curve; the exported filter "
              "is the paper's constant-L_m EKF at the file's magnetizing_inductance "
              "(ekf-sat is not exported)", file=sys.stderr)
    try:
        report = export_c(motor, config, args.precision, args.out, inputs)
    except ParameterError as exc:  # a value of the motor or the settings the C cannot hold
        made_from = f"--motor {args.motor}" + (f", --config {args.config}" if args.config
                                                else "")
        raise ParameterError(f"{made_from}: {exc}") from None
    print(f"motor {motor.name}; " + "; ".join(report.summary_lines()[:1]))
    for line in report.summary_lines()[1:]:
        print(line)
    print("files: " + ", ".join(str(p) for p in report.files))
    print(f"build the example: make -C {args.out}  (or: cd {args.out} && gcc *.c -lm)")
    return 0


def register_export(sub) -> None:
    """Add the ``export-c`` parser to ``sub`` (an argparse sub-parsers action)."""
    p = sub.add_parser(
        "export-c",
        help="write the EKF as C99 for a microcontroller (motor and settings folded in)",
        description=(
            "Write imekf_ekf.h and imekf_ekf.c (C99, no dynamic memory, no globals, only "
            "math.h), an example main.c that runs a CSV log through the filter, and a "
            "Makefile. The motor constants and filter settings are folded in; the header "
            "comment prints them with the operation count, state size and stack use."),
    )
    p.add_argument("--motor", required=True, help="motor preset name or .toml file")
    p.add_argument("--config", metavar="EKF.toml", help="EKF settings ([ekf] table)")
    p.add_argument("--precision", default="float32", metavar="float32|float64",
                   help="working precision of the C (default float32)")
    p.add_argument("--discretization", metavar="zoh|euler",
                   help="filter model (default: the configuration's, zoh)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.set_defaults(handler=_cmd_export_c)
