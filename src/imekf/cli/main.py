"""The ``imekf`` command: argument parsing, progress and exit codes only.

Every command resolves its inputs, calls the library and reports. An
:class:`~imekf.errors.ImekfError` becomes one line ``error: ...`` on stderr
and exit status 2; no traceback reaches the user.
"""

from __future__ import annotations

import argparse
import sys

from imekf import __version__
from imekf.errors import ImekfError


def _cmd_motor(args: argparse.Namespace) -> int:
    from imekf.motor.motor_file import load_motor, preset_names
    from imekf.reports.motor_report import motor_report_text, plot_torque_speed

    if args.list:
        print("\n".join(preset_names()))
        return 0
    if args.motor is None:
        raise ImekfError("give a motor preset name or a .toml file (presets: "
                         + ", ".join(preset_names()) + ")")
    motor = load_motor(args.motor)
    print(motor_report_text(motor))
    if args.plot:
        print(f"torque-speed plot: {plot_torque_speed(motor, args.plot)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="imekf",
        description="Speed-sensorless induction-motor drives with an Extended Kalman Filter.",
    )
    parser.add_argument("--version", action="version", version=f"imekf {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("motor", help="motor parameters, derived values and nameplate check")
    p.add_argument("motor", nargs="?", help="preset name or motor .toml file")
    p.add_argument("--plot", metavar="FIG.png", help="write the torque-speed curve")
    p.add_argument("--list", action="store_true", help="list the shipped presets")
    p.set_defaults(handler=_cmd_motor)

    from imekf.cli import commands

    commands.register(sub)
    from imekf.cli import sweep_command

    sweep_command.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return int(args.handler(args) or 0)
    except ImekfError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into a reader that stopped (e.g. head)
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
