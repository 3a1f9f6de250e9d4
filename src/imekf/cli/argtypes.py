"""argparse types for the options of every command (a bad value is one named line), and
the help formatter of every parser."""

from __future__ import annotations

import argparse
import functools
import math
import shutil


@functools.cache
def _help_width() -> int:
    """The width argparse wraps help to: the terminal's less 2, asked once a process."""
    return shutil.get_terminal_size().columns - 2


class HelpFormatter(argparse.HelpFormatter):
    """argparse's formatter, the terminal's width asked once a process (argparse makes a
    formatter, and asks, for each of the parsers' arguments as they are added)."""

    def __init__(self, prog: str, indent_increment: int = 2, max_help_position: int = 24,
                 width: int | None = None) -> None:
        super().__init__(prog, indent_increment, max_help_position,
                         _help_width() if width is None else width)


def _number(text: str, kind, what: str):
    try:
        return kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None


def positive_int(text: str) -> int:
    """A whole number of at least 1 (counts: runs, workers, budgets)."""
    value = _number(text, int, "a whole number")
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: must be at least 1")
    return value


def int_in(low: int, high: int):
    """The type of a whole number from ``low`` to ``high``."""
    def check(text: str) -> int:
        value = _number(text, int, "a whole number")
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{text!r}: give {low} to {high}")
        return value
    return check


def positive_seconds(text: str) -> float:
    """A duration or period, s: a positive finite number."""
    value = _number(text, float, "a number of seconds")
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number of seconds")
    return value


def open_fraction(text: str) -> float:
    """A share strictly between 0 and 1."""
    value = _number(text, float, "a number")
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"{text!r}: must be between 0 and 1")
    return value


def non_negative(text: str) -> float:
    """A physical setting that may be zero: a finite number of at least 0."""
    value = _number(text, float, "a number")
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number of at least 0")
    return value
