"""``imekf identify``: test logs in, motor file out (parses, checks, calls, reports)."""

from __future__ import annotations

import argparse
from pathlib import Path

from imekf.cli.argtypes import positive_int
from imekf.errors import InputDataError

# Literal copies so that building the parser imports no library module; the tests
# check them against imekf.identify.checks.KINDS and imekf.identify.circuit.
KINDS = ("dc", "single-axis", "no-load", "running")
LEAKAGE_SPLITS = ("equal", "inverse-gamma")
DEFAULT_LEAKAGE_SPLIT = "equal"

DESCRIPTION = (
    "Identify the motor's parameters from test logs (format of imekf estimate: t, "
    "u_alpha,u_beta,i_alpha,i_beta or phase columns, optional speed_rpm): a DC test "
    "(R_s, inverter voltage error), a single-axis standstill test (sigma L_s, R_R, tau_r), "
    "a no-load run (L_s, hence L_m) and/or a running log with speed_rpm. Writes a motor "
    "file with the inverse-Gamma parameters converted to a T circuit by a stated leakage "
    "split, and a plot of measured vs model current per test. See docs/identify.md."
)


def _check_out(path: Path, logs: list[str]) -> None:
    if path.suffix.lower() != ".toml":
        raise InputDataError(f"--out {path}: a motor file must end in .toml")
    if not path.parent.is_dir():
        raise InputDataError(f"--out {path}: folder {path.parent} does not exist")
    resolved = path.resolve()
    for log in logs:
        if Path(log).resolve() == resolved:
            raise InputDataError(f"--out {path} is one of the input logs; it would be "
                                 "overwritten")


def cmd_identify(args: argparse.Namespace) -> int:
    from imekf.identify.session import (
        can_give_mechanics,
        identify,
        log_kinds,
        needs_pole_pairs,
    )
    from imekf.io.atomic import atomic_write_text
    from imekf.io.logs import read_log
    from imekf.motor.motor_file import load_motor, motor_from_mapping
    from imekf.reports.identify_report import (
        identify_report_text,
        motor_file_text,
        plot_fit,
        plot_paths,
    )

    out = Path(args.out)
    _check_out(out, args.logs)
    if args.test and len(args.test) not in (1, len(args.logs)):
        raise InputDataError(f"--test given {len(args.test)} times for {len(args.logs)} logs: "
                             "give it once per log, in the same order")
    rated_motor = load_motor(args.rated) if args.rated else None
    notes = []
    inertia = args.inertia
    if args.inertia is not None and not args.inertia > 0:
        raise InputDataError(f"--inertia must be positive, got {args.inertia!r}")
    pole_pairs = args.pole_pairs
    if pole_pairs is None and rated_motor is not None:
        pole_pairs = rated_motor.pole_pairs
        notes.append(f"pole pairs {pole_pairs} copied from {args.rated}")
    if pole_pairs is not None and pole_pairs < 1:
        raise InputDataError(f"--pole-pairs must be a positive integer, got {pole_pairs}")
    rated = None if rated_motor is None else rated_motor.rated
    if rated_motor is not None and rated is None:
        raise InputDataError(f"--rated {args.rated}: that motor has no nameplate to copy")

    logs = [read_log(path, voltage_timing=args.voltage_timing) for path in args.logs]
    kinds = None if not args.test else (args.test * len(logs) if len(args.test) == 1
                                        else args.test)
    found = log_kinds(logs, kinds)
    if inertia is None and not any(k == "no-load" and can_give_mechanics(log)
                                   for k, log in zip(found, logs, strict=True)):
        if rated_motor is None:
            raise InputDataError("the inertia is not in these logs (a no-load run with "
                                 "speed_rpm and its start-up gives it): give --inertia KGM2 "
                                 "(or --rated MOTOR to copy that motor's)")
        inertia = rated_motor.inertia
        notes.append(f"inertia {inertia:g} kg m^2 copied from {args.rated}")
    if pole_pairs is None and needs_pole_pairs(found, logs):
        raise InputDataError("the pole pairs are not in the logs (no rotating log with a "
                             "speed_rpm column): give --pole-pairs N or --rated MOTOR")
    for path in plot_paths(out, found):
        if path.resolve() in {Path(p).resolve() for p in args.logs}:
            raise InputDataError(f"plot {path} would overwrite an input log")

    progress = (lambda what: print(f"fitting {what}", flush=True)) if args.progress else None
    result = identify(logs, found, pole_pairs=pole_pairs, inertia=inertia,
                      friction=args.friction, rated=rated, split=args.split,
                      name=args.name or out.stem, progress=progress)
    # the file must load as a motor file before it is written
    text = motor_file_text(result, tuple(notes))
    import tomllib

    motor_from_mapping(tomllib.loads(text), str(out))
    print(identify_report_text(result))
    for note in notes:
        print(f"note: {note}")
    if not args.no_plots:
        for fit, path in zip(result.fits, plot_paths(out, result.fits), strict=True):
            print(f"plot: {plot_fit(fit, path)}")
    atomic_write_text(out, text)
    print(f"motor file: {out} (check it: imekf motor {out})")
    return 0


def register(sub) -> None:
    """Add ``identify`` to the sub-command parsers ``sub``."""
    p = sub.add_parser("identify", help="motor parameters from test logs -> motor file",
                       description=DESCRIPTION)
    p.add_argument("logs", nargs="+", metavar="LOG", help="test logs (.csv, .parquet)")
    p.add_argument("--out", required=True, metavar="MOTOR.toml", help="motor file to write")
    p.add_argument("--test", action="append", choices=KINDS, metavar="KIND",
                   help=f"kind of each log, in order ({', '.join(KINDS)}); default: found "
                        "from the content")
    p.add_argument("--rated", metavar="MOTOR",
                   help="preset or motor file whose nameplate ([motor.rated]) is copied "
                        "(and pole pairs, inertia unless given)")
    p.add_argument("--pole-pairs", type=positive_int, metavar="N",
                   help="pole pairs (a rotating log with speed_rpm gives them)")
    p.add_argument("--inertia", type=float, metavar="KGM2",
                   help="rotor inertia, kg m^2 (default: from the start-up of a no-load "
                        "log with speed_rpm, else required)")
    p.add_argument("--friction", type=float, metavar="NMS",
                   help="viscous friction, N m s/rad (default: with the inertia, else 0)")
    p.add_argument("--split", choices=LEAKAGE_SPLITS, default=DEFAULT_LEAKAGE_SPLIT,
                   help="leakage split of the T circuit (default: equal, L_ls = L_lr)")
    p.add_argument("--name", help="motor name (default: the --out file's stem)")
    p.add_argument("--voltage-timing", choices=["applied-from", "applied-until"],
                   default="applied-from", help="as for imekf estimate")
    p.add_argument("--no-plots", action="store_true", help="do not write the plots")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="do not print which fit is running")
    p.set_defaults(handler=cmd_identify)
