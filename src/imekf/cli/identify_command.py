"""``imekf identify``: test logs in, motor file out (parses, checks, calls, reports).

Every output (the motor file, the plot of each test, the fits beside the motor file and
its page) is checked before a log is read; the plots, the fits and the motor file are
written together, all or none (:class:`imekf.io.atomic.FileSet`); the page
``MOTOR.html`` comes after them (``imekf report MOTOR.toml`` builds it again).
"""

from __future__ import annotations

import argparse
import math
import os

from imekf.cli.argtypes import int_in
from imekf.errors import InputDataError

# Literal copies so that building the parser imports no library module; the tests
# check them against imekf.identify.checks.KINDS, imekf.identify.circuit and
# imekf.identify.session.MAX_POLE_PAIRS.
KINDS = ("dc", "single-axis", "no-load", "running")
LEAKAGE_SPLITS = ("equal", "inverse-gamma")
DEFAULT_LEAKAGE_SPLIT = "equal"
MAX_POLE_PAIRS = 1000

DESCRIPTION = (
    "Identify the motor's parameters from test logs (format of imekf estimate: t, "
    "u_alpha,u_beta,i_alpha,i_beta or phase columns, optional speed_rpm): a DC test "
    "(R_s, inverter voltage error), a single-axis standstill test (sigma L_s, R_R, tau_r), "
    "a no-load run (L_s, hence L_M; runs at three or more flux levels: the magnetising "
    "curve, with --split inverse-gamma) and/or a running log with speed_rpm. Writes a motor "
    "file with the inverse-Gamma parameters converted to a T circuit by a stated leakage "
    "split, and a plot of measured vs model current per test. See docs/identify.md."
)


def _number(positive: bool):
    """argparse type of a finite number, positive or at least zero."""
    def check(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not (math.isfinite(value) and (value > 0 if positive else value >= 0)):
            raise argparse.ArgumentTypeError(
                f"{text!r}: must be a {'positive' if positive else 'non-negative'} finite "
                "number")
        return value
    return check


def _name(text: str) -> str:
    """argparse type of a motor name: printable text, not blank."""
    if not text.strip() or not text.isprintable():
        raise argparse.ArgumentTypeError(f"{text!r}: give a printable, non-blank name")
    return text


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def cmd_identify(args: argparse.Namespace) -> int:
    from imekf.io.output_paths import Outputs

    logs_given = list(args.logs)
    if args.test and len(args.test) != len(logs_given):
        times = "once" if len(args.test) == 1 else f"{len(args.test)} times"
        raise InputDataError(f"--test given {times} for {len(logs_given)} logs: give it once "
                             "per log, in the same order")
    for k, path in enumerate(logs_given):
        for other in logs_given[:k]:
            if _same_file(path, other):
                raise InputDataError(f"{path}: given twice (as {other} too); give each test's "
                                     "log once")
    rated_file = args.rated if args.rated and os.path.lexists(args.rated) else None
    outputs = Outputs([*logs_given, rated_file])
    out = outputs.file(args.out, "--out", (".toml",))
    from imekf.reports.identify_report import fits_paths, inverter_path, page_path, plot_paths

    # the plots of the kinds given, or of every kind a log could be found to be
    plot_kinds = [] if args.no_plots else list(dict.fromkeys(args.test or KINDS))
    plots = {kind: outputs.file(path, f"--out {args.out}: plot", (".png",))
             for kind, path in zip(plot_kinds, plot_paths(out, plot_kinds), strict=True)}
    fits_json, fits_table = fits_paths(out)
    outputs.file(fits_json, f"--out {args.out}: fits", (".json",))
    outputs.file(fits_table, f"--out {args.out}: fits", (".parquet",))
    inverter_file = outputs.file(inverter_path(out), f"--out {args.out}: inverter", (".toml",))
    page = outputs.file(page_path(out), f"--out {args.out}: page", (".html",)) \
        if args.html else None

    from imekf.logs.reading import read_log
    from imekf.motor.motor_file import load_motor

    rated_motor = load_motor(args.rated) if args.rated else None
    notes = []
    pole_pairs = args.pole_pairs
    if pole_pairs is None and rated_motor is not None:
        pole_pairs = rated_motor.pole_pairs
        notes.append(f"pole pairs {pole_pairs} copied from {args.rated}")
    rated = None if rated_motor is None else rated_motor.rated
    if rated_motor is not None and rated is None:
        raise InputDataError(f"--rated {args.rated}: that motor has no nameplate to copy")

    from imekf.identify.session import can_give_mechanics, identify, log_kinds, needs_pole_pairs

    logs = [read_log(path, voltage_timing=args.voltage_timing) for path in logs_given]
    found = log_kinds(logs, args.test)
    inertia = args.inertia
    if inertia is None and not any(k == "no-load" and can_give_mechanics(log)
                                   for k, log in zip(found, logs, strict=True)):
        if rated_motor is None:
            raise InputDataError(f"the inertia is not in the logs ({', '.join(logs_given)}: a "
                                 "no-load run with speed_rpm and its start-up gives it): give "
                                 "--inertia KGM2 (or --rated MOTOR to copy that motor's)")
        inertia = rated_motor.inertia
        notes.append(f"inertia {inertia:g} kg m^2 copied from {args.rated}")
    if pole_pairs is None and needs_pole_pairs(found, logs):
        raise InputDataError(f"the pole pairs are not in the logs ({', '.join(logs_given)}: "
                             "no rotating log with a speed_rpm column): give --pole-pairs N "
                             "or --rated MOTOR")

    progress = (lambda what: print(f"fitting {what}", flush=True)) if args.progress else None
    result = identify(logs, found, pole_pairs=pole_pairs, inertia=inertia,
                      friction=args.friction, rated=rated, split=args.split,
                      name=args.name or out.stem, progress=progress)
    from imekf.reports.identify_report import (
        fit_traces,
        fits_document,
        identify_report_text,
        inverter_file_text,
        motor_file_text,
        plot_fit,
    )

    text = motor_file_text(result, tuple(notes))
    _check_motor_text(text, out, logs_given)
    print(identify_report_text(result))
    for note in notes:
        print(f"note: {note}")

    import json

    from imekf.io.atomic import FileSet
    from imekf.io.tables import write_table

    written = []
    with FileSet() as files:
        for fit in result.fits if plots else ():
            with files.writing(plots[fit.kind]) as temporary:
                plot_fit(fit, temporary)
            written.append(plots[fit.kind])
        with files.writing(fits_table) as temporary:
            write_table(temporary, fit_traces(result))
        files.write_text(fits_json, json.dumps(fits_document(result, out, tuple(notes)),
                                               indent=2, allow_nan=False) + "\n")
        inverter_text = inverter_file_text(result)
        if inverter_text is not None:
            files.write_text(inverter_file, inverter_text)
        files.write_text(out, text)
    for path in written:
        print(f"plot: {path}")
    print(f"fits: {fits_json}, {fits_table}")
    if inverter_text is not None:
        print(f"inverter: {inverter_file} (its compensation settings, [drive.inverter])")
    elif _written_by_identify(inverter_file):  # an earlier run's: not this identification's
        inverter_file.unlink()
        print(f"inverter: {inverter_file} removed (an earlier run's; this DC test has fewer "
              "than 3 levels)")
    print(f"motor file: {out} (check it: imekf motor {out})")
    if page is not None:
        from imekf.reports.html import page_after_results
        from imekf.reports.html.identify_page import write_identify_page

        print(f"page: {page_after_results(out.parent, lambda: write_identify_page(out), out)}")
    return 0


def _written_by_identify(path: os.PathLike[str]) -> bool:
    """Whether ``path`` is an inverter file ``imekf identify`` wrote (its first line)."""
    from imekf.reports.identify_report import INVERTER_FILE_HEADER

    try:
        with open(path, encoding="utf-8", errors="replace") as file:
            return file.readline().startswith(INVERTER_FILE_HEADER)
    except OSError:
        return False


def _check_motor_text(text: str, out, logs: list[str]) -> None:
    """The motor file must load as one before anything is written."""
    import tomllib

    from imekf.errors import ImekfError
    from imekf.motor.motor_file import motor_from_mapping

    try:
        motor_from_mapping(tomllib.loads(text), str(out))
    except (ImekfError, tomllib.TOMLDecodeError) as exc:
        raise InputDataError(f"the motor identified from {', '.join(logs)} does not make a "
                             f"valid motor file ({exc}); nothing written") from None


def register(sub) -> None:
    """Add ``identify`` to the sub-command parsers ``sub``."""
    p = sub.add_parser("identify", help="motor parameters from test logs -> motor file",
                       description=DESCRIPTION)
    p.add_argument("logs", nargs="+", metavar="LOG", help="test logs (.csv, .parquet)")
    p.add_argument("--out", required=True, metavar="MOTOR.toml",
                   help="motor file to write (beside it the plots MOTOR-KIND.png, the fits "
                        "MOTOR-fits.json and MOTOR-fits.parquet, the page MOTOR.html)")
    p.add_argument("--test", action="append", choices=KINDS, metavar="KIND",
                   help=f"kind of each log, once per log in order ({', '.join(KINDS)}); "
                        "default: found from the content")
    p.add_argument("--rated", metavar="MOTOR",
                   help="preset or motor file whose nameplate ([motor.rated]) is copied "
                        "(and pole pairs, inertia unless given)")
    p.add_argument("--pole-pairs", type=int_in(1, MAX_POLE_PAIRS), metavar="N",
                   help="pole pairs (a rotating log with speed_rpm gives them)")
    p.add_argument("--inertia", type=_number(positive=True), metavar="KGM2",
                   help="rotor inertia, kg m^2 (default: from the start-up of a no-load "
                        "log with speed_rpm, else required)")
    p.add_argument("--friction", type=_number(positive=False), metavar="NMS",
                   help="viscous friction, N m s/rad, zero or more (default: with the "
                        "inertia, else 0)")
    p.add_argument("--split", choices=LEAKAGE_SPLITS, default=DEFAULT_LEAKAGE_SPLIT,
                   help="leakage split of the T circuit (default: equal, L_ls = L_lr)")
    p.add_argument("--name", type=_name, help="motor name (default: the --out file's stem)")
    p.add_argument("--voltage-timing", choices=["applied-from", "applied-until"],
                   default="applied-from", help="as for imekf estimate")
    p.add_argument("--no-plots", action="store_true", help="do not write the plots")
    p.add_argument("--no-html", dest="html", action="store_false",
                   help="do not write the interactive page MOTOR.html")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="do not print which fit is running")
    p.set_defaults(handler=cmd_identify)
