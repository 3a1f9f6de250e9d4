"""The ``imekf`` command: argument parsing, progress and exit codes only.

Every command resolves its inputs, checks all its output paths
(:class:`imekf.io.output_paths.Outputs`) before the work starts, calls the
library and reports.

Exit status
-----------
0
    Done.
1
    The run completed but failed: a closed-loop drive ran away from its
    speed reference (:attr:`imekf.simulation.drive.DriveResult.runaway`).
2
    Bad input (a file, a key, a column, a flag, an output path) or a file
    system error: one line ``error: ...`` on stderr naming the file and the
    key, column or row; no traceback, no file written, no input changed.
130, 143
    Interrupted by SIGINT (Ctrl-C) or terminated by SIGTERM: temporary files
    are removed, earlier outputs are left as they were, one line on stderr.

Huge pages
----------
On Linux the ``imekf`` process opts out of transparent huge pages
(``prctl(PR_SET_THP_DISABLE)``, inherited by the processes it starts), unless the
environment sets ``IMEKF_HUGE_PAGES=1``. NumPy asks for huge pages for every array of
4 MB or more; where the kernel then compacts memory to find them
(``/sys/kernel/mm/transparent_hugepage/defrag`` = ``madvise``, a common default), the
first touch of fresh memory stalls: on the 2-core machine of ``docs/performance.md``,
600 MB of new array took 0.11 to 6.9 s with huge pages and 0.21 to 0.24 s without, and
``imekf estimate`` on 1.25 M rows 1.8 to 3.7 s against 1.4 to 1.5 s.

The error boundary (:func:`main`) turns imekf's own errors and the operating
system's (:class:`OSError`: a full disk, a permission, a name too long) into
that one line. Any other exception is a bug and keeps its traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import signal
import sys

from imekf import __version__
from imekf.cli.argtypes import HelpFormatter
from imekf.errors import ImekfError, Terminated


class _Parser(argparse.ArgumentParser):
    """argparse with the contract's one-line ``error: ...`` (exit 2) for a bad flag, and
    :class:`~imekf.cli.argtypes.HelpFormatter` unless another formatter is given."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):  # noqa: D401 -- argparse's hook
        self.exit(2, f"error: {self.prog}: {message} (see {self.prog} --help)\n")

    def format_help(self) -> str:
        """The help; an ``epilog`` given as a callable is made only now (it may import
        what building the parser must not)."""
        if callable(self.epilog):
            self.epilog = self.epilog()
        return super().format_help()


def _cmd_motor(args: argparse.Namespace) -> int:
    from imekf.motor.motor_file import load_motor, preset_names, preset_path
    from imekf.reports.motor_report import motor_report_text, plot_torque_speed

    if args.list:
        import shlex

        names = preset_names()
        print(f"{'preset':28} file (installed with imekf)")
        for name in names:
            print(f"{name:28} {preset_path(name)}")
        example = "motulator-2.2kw" if "motulator-2.2kw" in names else names[0]
        print("\nyour own motor: copy a preset's file, edit its values (SI units), and give "
              "its path where a motor is asked for:")
        print(f"  cp {shlex.quote(str(preset_path(example)))} my-motor.toml")
        print("  imekf motor my-motor.toml")
        print("  imekf estimate log.csv --motor my-motor.toml --out est.csv")
        print("or make one from test logs: imekf identify dc.csv single-axis.csv no-load.csv "
              "--out my-motor.toml")
        return 0
    if args.motor is None:
        raise ImekfError("give a motor preset name or a .toml file (presets: "
                         + ", ".join(preset_names()) + ")")
    from imekf.io.output_paths import Outputs

    outputs = Outputs([args.motor])
    plot = None
    if args.plot:  # matplotlib is loaded only when a figure is asked for
        from imekf.reports.plotting import FIGURE_SUFFIXES

        plot = outputs.file(args.plot, "--plot", FIGURE_SUFFIXES)
    motor = load_motor(args.motor)
    print(motor_report_text(motor))
    if plot is not None:
        print(f"torque-speed plot: {plot_torque_speed(motor, plot)}")
    return 0


@functools.cache
def build_parser() -> argparse.ArgumentParser:
    """The ``imekf`` parser, built once a process: building it takes about 3 ms (10
    commands, 106 options; argparse looks its message catalogue up on disk for each
    text), which :func:`main` called again and again in one process (a notebook, the
    tests) would pay each time."""
    parser = _Parser(
        prog="imekf",
        description="Speed-sensorless induction-motor drives with an Extended Kalman Filter.",
    )
    parser.add_argument("--version", action="version", version=f"imekf {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser("motor", help="motor parameters, derived values and nameplate check")
    p.add_argument("motor", nargs="?", help="preset name or motor .toml file")
    p.add_argument("--plot", metavar="FIG.png", help="write the torque-speed curve")
    p.add_argument("--list", action="store_true", help="list the shipped presets")
    p.set_defaults(handler=_cmd_motor)

    from imekf.cli import commands

    commands.register(sub)
    from imekf.cli import sweep_command

    sweep_command.register(sub)
    from imekf.cli import tune_command

    tune_command.register(sub)
    return parser


def _os_error_text(exc: OSError) -> str:
    """``path: reason`` of an operating-system error (Python's wording left out)."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    names = [str(n) for n in (exc.filename, exc.filename2) if n is not None]
    return f"{' -> '.join(names)}: {reason}" if names else reason


def _on_sigterm(signum, frame):
    raise Terminated()


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """Make SIGTERM raise :class:`Terminated` (main thread only), restoring the old handler."""
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except (ValueError, OSError):  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


HUGE_PAGES_VARIABLE = "IMEKF_HUGE_PAGES"
"""Set to ``1`` to keep transparent huge pages in the ``imekf`` process (see above)."""

_PR_SET_THP_DISABLE = 41  # linux/prctl.h


def no_huge_pages() -> bool:
    """Opt this process (and those it starts) out of transparent huge pages, on Linux
    unless :data:`HUGE_PAGES_VARIABLE` is ``1``; return whether it was done."""
    if not sys.platform.startswith("linux") or os.environ.get(HUGE_PAGES_VARIABLE) == "1":
        return False
    try:
        import ctypes

        return ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_THP_DISABLE, 1, 0, 0, 0) == 0
    except (OSError, AttributeError):  # no libc prctl: nothing to do
        return False


def main(argv: list[str] | None = None) -> int:
    """Run the ``imekf`` command line; return the exit status (see the module docstring)."""
    no_huge_pages()
    from imekf.cli.first_run import watch_compiles

    watch_compiles()  # every compile that lasts is said, --no-progress or not
    parser = build_parser()
    with _sigterm_as_interrupt():
        try:
            args = parser.parse_args(argv)
            if args.command is None:
                parser.print_help()
                return 2
            return int(args.handler(args) or 0)
        except ImekfError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        except OSError as exc:
            if isinstance(exc, BrokenPipeError):  # piped into a reader that stopped (head)
                import os

                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
                return 0
            print(f"error: {_os_error_text(exc)}", file=sys.stderr)
            return 2
        except MemoryError:
            print("error: not enough memory for this run (try a shorter duration or log)",
                  file=sys.stderr)
            return 2
        except Terminated:
            print("error: terminated (SIGTERM); temporary files removed, earlier outputs "
                  "unchanged", file=sys.stderr)
            return 143
        except KeyboardInterrupt:
            print("error: interrupted; temporary files removed, earlier outputs unchanged",
                  file=sys.stderr)
            return 130


def entry() -> None:
    """The ``imekf`` program: :func:`main`, then exit with its status.

    Once :func:`main` has returned, its outcome is decided and written: SIGINT and
    SIGTERM are then held back, so that a signal arriving while the interpreter shuts
    down (joining threads, running exit handlers) cannot end the process by the signal
    itself instead of with that status.
    """
    status = main()
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    sys.exit(status)


if __name__ == "__main__":
    entry()
